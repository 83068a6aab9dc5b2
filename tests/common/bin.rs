//! Running the real `tetcast` binary: scratch directories, runs with a watchdog (in the
//! repository root, so committed meshes can be named by relative paths), and the contract of
//! a failed command (exit code 2, one line on stderr).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_tetcast");

/// The repository root (committed meshes and scenes are relative to it).
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A committed file, by its path in the repository.
pub fn repo(p: &str) -> String {
    root().join(p).to_string_lossy().into_owned()
}

/// A scratch directory under `target/tmp`, unique to this process and name, removed when
/// dropped.
pub struct Scratch(pub PathBuf);

/// The scratch directories in use in this process. The tests share one process, so two
/// tests giving one name would empty each other's directory: the second one fails instead.
static IN_USE: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

impl Scratch {
    /// A fresh, empty directory.
    pub fn new(name: &str) -> Scratch {
        let d = root()
            .join("target")
            .join("tmp")
            .join(format!("{name}-{}", std::process::id()));
        let fresh = IN_USE
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .insert(d.clone());
        assert!(
            fresh,
            "the scratch directory {name:?} is in use by another test"
        );
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("create the scratch directory");
        Scratch(d)
    }
    /// A path inside it.
    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
    /// The path inside it as a string (for arguments).
    pub fn arg(&self, name: &str) -> String {
        self.path(name).to_string_lossy().into_owned()
    }
    /// A sub-directory inside it (created if needed), e.g. one per case.
    pub fn dir(&self, name: &str) -> PathBuf {
        let d = self.0.join(name);
        std::fs::create_dir_all(&d).expect("create a sub-directory of the scratch directory");
        d
    }
    /// Names of the entries now in the directory, sorted.
    pub fn entries(&self) -> Vec<String> {
        list_dir(&self.0)
    }
}

/// Names of the entries now in `dir`, sorted (empty if it cannot be read).
pub fn list_dir(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|it| {
            it.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
        IN_USE
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .remove(&self.0);
    }
}

/// Run the binary in the repository root; a watchdog kills it after `limit` (a hang is a
/// failure, not a wait for ever; the limit is far above the expected time, so it is no
/// timing assertion). Stdout and stderr are drained while it runs.
pub fn run_limited(args: &[&str], limit: Duration) -> Output {
    use std::io::Read;
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run the tetcast binary");
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
            v
        })
    };
    let out_t = drain(Box::new(child.stdout.take().expect("stdout")));
    let err_t = drain(Box::new(child.stderr.take().expect("stderr")));
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(st)) => break st,
            Ok(None) if start.elapsed() > limit => {
                let _ = child.kill();
                let _ = child.wait();
                let err = err_t.join().unwrap_or_default();
                panic!(
                    "tetcast {args:?} did not finish within {limit:?}; stderr: {}",
                    String::from_utf8_lossy(&err)
                );
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => panic!("waiting for tetcast: {e}"),
        }
    };
    Output {
        status,
        stdout: out_t.join().unwrap_or_default(),
        stderr: err_t.join().unwrap_or_default(),
    }
}

/// Run the binary with a 120 s watchdog.
pub fn run(args: &[&str]) -> Output {
    run_limited(args, Duration::from_secs(120))
}

/// Run the binary with a 120 s watchdog; (exit code, or -1 if it has none; stdout; stderr).
pub fn run_text(args: &[&str]) -> (i32, String, String) {
    let out = run(args);
    (out.status.code().unwrap_or(-1), stdout(&out), stderr(&out))
}

/// Stdout as text.
pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Stderr as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The contract of a failed command: exit code 2, stderr exactly one line starting with
/// `tetcast: error: ` and containing every fragment, no "panicked". Returns the line.
pub fn expect_error(out: &Output, fragments: &[&str]) -> String {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "exit status; stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.lines().count(), 1, "one line expected: {err:?}");
    assert!(err.starts_with("tetcast: error: "), "{err}");
    for f in fragments {
        assert!(err.contains(f), "message lacks {f:?}: {err}");
    }
    err.trim_end().to_string()
}

/// The contract of a successful command: exit code 0.
pub fn expect_ok(out: &Output) {
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(out));
}
