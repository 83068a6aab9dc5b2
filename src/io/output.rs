//! Writing output files without ever destroying anything — the one writer every output of
//! the library and the CLI goes through.
//!
//! Rules, checked for every output *before* anything is computed or written
//! ([`Outputs::add`]):
//! - an output may not be an input or another output: paths are compared by device and
//!   inode when the file exists (hard links and symbolic links are caught), by canonical
//!   path when it does not;
//! - a regular file (or a symbolic link to one) is replaced through a temporary file created
//!   beside it with `O_CREAT | O_EXCL` under a random name (a planted symbolic link cannot
//!   redirect the write), written, flushed to disk and renamed over the target; the
//!   symbolic link itself is kept and its target replaced. The new file keeps the old one's
//!   permission bits (and, where allowed, owner); a new file gets `0666` less the umask;
//! - a read-only target is refused unless `force`;
//! - a FIFO, a terminal or the null device is written directly (never renamed over); any
//!   other device, a directory, a socket or a dangling symbolic link is refused;
//! - several outputs are all-or-nothing: every temporary file is created when the output is
//!   added and filled by [`Outputs::write`]; only [`Outputs::commit`] renames them into
//!   place, after all of them were written. Dropping an [`Outputs`] without committing
//!   removes its temporary files, and [`remove_staged_files`] (called by the CLI's signal
//!   handler on SIGINT, SIGTERM and SIGHUP) removes those of the whole process.
//!
//! - every file the process has read is an input too, once [`record_reads`] is on (the CLI
//!   turns it on first thing): colour maps, scene files, surfaces and their `.mtl`
//!   libraries, depth images, pieces and steps are refused as outputs without being
//!   declared one by one, when the output is planned and again just before it is renamed
//!   into place;
//! - an output whose name the command derives itself ([`Outputs::add_implied`]: the pieces
//!   of a `.pvtu`, `compare`'s sibling images) is never written through a symbolic link;
//! - directories made for outputs ([`make_parent_dirs`]) and scratch directories
//!   ([`TempDir`]) go again when the command fails or is interrupted: nothing partial stays.
//!
//! Two processes writing the same output both succeed, each placing one complete file; the
//! later rename wins.

use std::fs::{File, Metadata, OpenOptions};
use std::io::Write;
use std::os::unix::fs::{FileTypeExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::base::error::{Error, Result};

/// Temporary files of this process not yet renamed into place.
static STAGED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Directories this process made that go if it fails or is interrupted, in the order made.
static DIRS: Mutex<Vec<MadeDir>> = Mutex::new(Vec::new());

/// A directory registered for cleanup.
#[derive(Debug, Clone, PartialEq, Eq)]
struct MadeDir {
    path: PathBuf,
    /// A scratch directory ([`TempDir`]): removed with everything in it. Otherwise a
    /// directory made for outputs: removed only while empty, so complete outputs stay.
    scratch: bool,
}

/// Files read by this process (device and inode → the path it was read as); `None` until
/// [`record_reads`].
static READS: Mutex<Option<std::collections::HashMap<(u64, u64), PathBuf>>> = Mutex::new(None);

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Remove every temporary output file of this process that was not committed, then the
/// directories it made for outputs that are still empty and its scratch directories (for
/// signal handlers: safe to call from any thread; returns how many files and directories
/// were removed).
pub fn remove_staged_files() -> usize {
    let files = std::mem::take(&mut *lock(&STAGED));
    let dirs = std::mem::take(&mut *lock(&DIRS));
    let mut n = files
        .iter()
        .filter(|p| std::fs::remove_file(p).is_ok())
        .count();
    // Newest first: a directory made inside another goes before it.
    for d in dirs.iter().rev() {
        let gone = if d.scratch {
            std::fs::remove_dir_all(&d.path)
        } else {
            std::fs::remove_dir(&d.path)
        };
        n += usize::from(gone.is_ok());
    }
    n
}

/// From now on, note every file the library reads (by device and inode), so that no
/// output of this process can replace it (see the module documentation). For programs
/// whose every output must leave their inputs alone, as the CLI; idempotent.
pub fn record_reads() {
    lock(&READS).get_or_insert_with(Default::default);
}

/// Note that the file at `path` is an input of this process (a no-op unless
/// [`record_reads`] is on, or when the file does not exist). Readers call it for every
/// file they open; a program reading files by other means calls it too.
pub fn note_read(path: &Path) {
    if let Ok(m) = std::fs::metadata(path) {
        note_read_meta(path, &m);
    }
}

/// [`note_read`] with the metadata of the opened file (no second look-up by name).
pub(crate) fn note_read_meta(path: &Path, m: &Metadata) {
    if let Some(log) = lock(&READS).as_mut() {
        log.entry((m.dev(), m.ino()))
            .or_insert_with(|| path.to_path_buf());
    }
}

/// The path a file of identity `id` was read as, if this process read it.
fn read_as(id: &Identity) -> Option<PathBuf> {
    let Identity::Inode(dev, ino) = id else {
        return None;
    };
    lock(&READS).as_ref()?.get(&(*dev, *ino)).cloned()
}

fn register(p: &Path) {
    lock(&STAGED).push(p.to_path_buf());
}

fn unregister(p: &Path) {
    lock(&STAGED).retain(|q| q != p);
}

fn register_dir(d: &MadeDir) {
    lock(&DIRS).push(d.clone());
}

fn unregister_dir(d: &MadeDir) {
    lock(&DIRS).retain(|q| q != d);
}

/// A scratch directory of this process: made with mode `0700` under the system's temporary
/// directory with a random name (`mkdir` fails on an existing name, so nothing planted
/// there is used), removed with its contents when dropped or when the process is
/// interrupted ([`remove_staged_files`]).
#[derive(Debug)]
pub struct TempDir {
    dir: MadeDir,
}

impl TempDir {
    /// A new, empty directory named `<prefix>-<pid>-<random>` in `std::env::temp_dir()`.
    pub fn new(prefix: &str) -> Result<TempDir> {
        use std::os::unix::fs::DirBuilderExt;
        let base = std::env::temp_dir();
        for _ in 0..64 {
            let path = base.join(format!(
                "{prefix}-{}-{:016x}",
                std::process::id(),
                random_u64()
            ));
            let dir = MadeDir {
                path,
                scratch: true,
            };
            // Registered before it exists, so that an interruption in between leaves nothing.
            register_dir(&dir);
            match std::fs::DirBuilder::new().mode(0o700).create(&dir.path) {
                Ok(()) => return Ok(TempDir { dir }),
                Err(e) => {
                    unregister_dir(&dir);
                    if e.kind() != std::io::ErrorKind::AlreadyExists {
                        return Err(io_err(&base, e));
                    }
                }
            }
        }
        Err(err(
            &base,
            "could not find a free name for a temporary directory",
        ))
    }

    /// Where it is.
    pub fn path(&self) -> &Path {
        &self.dir.path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir.path);
        unregister_dir(&self.dir);
    }
}

/// The directories [`make_parent_dirs`] made. Dropped without [`MadeDirs::keep`] (the
/// command failed), it removes those that are still empty, newest first; the process's
/// signal cleanup does the same.
#[derive(Debug, Default)]
#[must_use = "dropping it removes the directories it made"]
pub struct MadeDirs {
    dirs: Vec<MadeDir>,
}

impl MadeDirs {
    /// How many directories were made.
    pub fn len(&self) -> usize {
        self.dirs.len()
    }

    /// Whether none was made.
    pub fn is_empty(&self) -> bool {
        self.dirs.is_empty()
    }

    /// The command succeeded: the directories stay.
    pub fn keep(mut self) {
        for d in std::mem::take(&mut self.dirs) {
            unregister_dir(&d);
        }
    }
}

impl Drop for MadeDirs {
    fn drop(&mut self) {
        for d in self.dirs.iter().rev() {
            let _ = std::fs::remove_dir(&d.path);
            unregister_dir(d);
        }
    }
}

/// Make the missing parent directories of `paths` (`frames/run1/f_0001.png` makes `frames`
/// and `frames/run1` where they do not exist), one level at a time, each registered for
/// removal if the command fails or is interrupted.
pub fn make_parent_dirs<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Result<MadeDirs> {
    let mut made = MadeDirs::default();
    for p in paths {
        let Some(parent) = p.parent().filter(|d| !d.as_os_str().is_empty()) else {
            continue;
        };
        // The missing ancestors, outermost first.
        let missing: Vec<&Path> = parent
            .ancestors()
            .take_while(|d| !d.as_os_str().is_empty() && std::fs::symlink_metadata(d).is_err())
            .collect();
        for d in missing.into_iter().rev() {
            let dir = MadeDir {
                path: d.to_path_buf(),
                scratch: false,
            };
            register_dir(&dir);
            match std::fs::create_dir(d) {
                Ok(()) => made.dirs.push(dir),
                Err(e) => {
                    unregister_dir(&dir);
                    if e.kind() != std::io::ErrorKind::AlreadyExists {
                        return Err(io_err(d, e));
                    }
                }
            }
        }
    }
    Ok(made)
}

/// What identifies a file: device and inode when it exists, else its canonical path.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Identity {
    Inode(u64, u64),
    Path(PathBuf),
}

/// Where an output goes.
#[derive(Debug)]
enum Target {
    /// A regular file (existing or not) at `path` (symbolic links resolved), replaced through
    /// the temporary file `temp`.
    File {
        path: PathBuf,
        temp: Staged,
        written: bool,
    },
    /// A FIFO, terminal or the null device, written directly at commit.
    Stream {
        path: PathBuf,
        data: Option<Vec<u8>>,
    },
}

/// A temporary file beside its target; removed on drop unless persisted.
#[derive(Debug)]
struct Staged {
    path: PathBuf,
    file: Option<File>,
}

impl Drop for Staged {
    fn drop(&mut self) {
        if self.file.is_some() {
            let _ = std::fs::remove_file(&self.path);
            unregister(&self.path);
        }
    }
}

/// The handle of one planned output (see [`Outputs::add`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputId(usize);

/// A set of outputs written all-or-nothing. See the module documentation.
#[derive(Debug, Default)]
pub struct Outputs {
    force: bool,
    inputs: Vec<(PathBuf, Identity)>,
    outputs: Vec<(PathBuf, Identity, Target)>,
}

fn err(path: &Path, message: impl Into<String>) -> Error {
    Error::Output {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn input_err(path: &Path, input: &Path) -> Error {
    err(
        path,
        format!(
            "is an input of this command ({}); refusing to overwrite it",
            crate::base::text::show_path(input)
        ),
    )
}

fn io_err(path: &Path, e: std::io::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source: e,
    }
}

/// The identity of an existing file, or of a new one at its canonical path.
fn identity(path: &Path, meta: Option<&Metadata>) -> Identity {
    match meta {
        Some(m) => Identity::Inode(m.dev(), m.ino()),
        None => Identity::Path(canonical_new(path).unwrap_or_else(|| path.to_path_buf())),
    }
}

/// The canonical path of a file that does not exist yet: canonical parent + name.
fn canonical_new(path: &Path) -> Option<PathBuf> {
    let name = path.file_name()?;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Some(parent.canonicalize().ok()?.join(name))
}

fn is_null_device(m: &Metadata) -> bool {
    std::fs::metadata("/dev/null")
        .is_ok_and(|n| n.file_type().is_char_device() && n.rdev() == m.rdev())
}

/// A random 64-bit number (the standard library's per-process random hash keys, plus a
/// counter and the clock), for temporary names.
fn random_u64() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed));
    h.write_u32(std::process::id());
    if let Ok(d) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
        h.write_u128(d.as_nanos());
    }
    h.finish()
}

/// Create a temporary file beside `target` (same directory, so the rename is atomic), with
/// `O_EXCL` under a random name, registered for signal cleanup.
fn stage(target: &Path, existing: Option<&Metadata>) -> Result<Staged> {
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    // Keep the temporary name short enough for any file system (255 bytes).
    let short: String = name.chars().take(100).collect();
    let mode = existing.map_or(0o666, |m| m.mode() & 0o7777);
    for _ in 0..64 {
        let tmp = dir.join(format!(".{short}.{:016x}.tmp", random_u64()));
        register(&tmp);
        match OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(mode)
            .open(&tmp)
        {
            Ok(file) => {
                if let Some(m) = existing {
                    // The umask applied at creation: give the old file's bits exactly.
                    let _ = file.set_permissions(std::fs::Permissions::from_mode(mode));
                    let _ = std::os::unix::fs::fchown(&file, Some(m.uid()), Some(m.gid()));
                }
                return Ok(Staged {
                    path: tmp,
                    file: Some(file),
                });
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                unregister(&tmp);
                continue;
            }
            Err(e) => {
                unregister(&tmp);
                return Err(Error::Output {
                    path: target.to_path_buf(),
                    message: format!("cannot create a file in its directory ({e})"),
                });
            }
        }
    }
    Err(err(
        target,
        "could not find a free temporary name beside it",
    ))
}

impl Outputs {
    /// An empty set; `force` allows replacing read-only files.
    pub fn new(force: bool) -> Outputs {
        Outputs {
            force,
            ..Outputs::default()
        }
    }

    /// Declare an input file: no output may be it. Paths that do not exist are ignored.
    pub fn input(&mut self, path: &Path) {
        if let Ok(m) = std::fs::metadata(path) {
            self.inputs
                .push((path.to_path_buf(), identity(path, Some(&m))));
        }
    }

    /// Plan an output at `path`: validate it (see the module documentation) and, for a
    /// regular file, create its temporary file now, so that an unwritable place fails
    /// before any work is done.
    pub fn add(&mut self, path: &Path) -> Result<OutputId> {
        if path.as_os_str().is_empty() {
            return Err(err(path, "empty output path"));
        }
        let link = std::fs::symlink_metadata(path);
        let meta = match &link {
            Ok(l) if l.file_type().is_symlink() => match std::fs::metadata(path) {
                Ok(m) => Some(m),
                Err(_) => {
                    return Err(err(
                        path,
                        "is a symbolic link to nothing; refusing to create its target",
                    ))
                }
            },
            Ok(m) => Some(m.clone()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(err(path, format!("cannot inspect it ({e})"))),
        };
        let id = identity(path, meta.as_ref());
        let input = self
            .inputs
            .iter()
            .find(|(_, i)| *i == id)
            .map(|(p, _)| p.clone())
            .or_else(|| read_as(&id));
        if let Some(inp) = input {
            return Err(input_err(path, &inp));
        }
        let null = meta.as_ref().is_some_and(is_null_device);
        if !null {
            if let Some((other, _, _)) = self.outputs.iter().find(|(_, i, _)| *i == id) {
                return Err(err(
                    path,
                    format!(
                        "is also another output of this command ({}); give each output its own file",
                        crate::base::text::show_path(other)
                    ),
                ));
            }
        }
        let target = match &meta {
            None => {
                let parent = match path.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p,
                    _ => Path::new("."),
                };
                match std::fs::metadata(parent) {
                    Ok(m) if m.is_dir() => {}
                    Ok(_) => return Err(err(path, "its parent is not a directory")),
                    Err(_) => {
                        return Err(err(
                            path,
                            format!(
                                "the directory {} does not exist",
                                crate::base::text::show_path(parent)
                            ),
                        ))
                    }
                }
                Target::File {
                    path: path.to_path_buf(),
                    temp: stage(path, None)?,
                    written: false,
                }
            }
            Some(m) => {
                let ft = m.file_type();
                if m.is_dir() {
                    return Err(err(path, "is a directory"));
                } else if m.is_file() {
                    if m.mode() & 0o222 == 0 && !self.force {
                        return Err(err(
                            path,
                            "is read-only; refusing to replace it (use --force to replace it anyway)",
                        ));
                    }
                    // Replace the link's target, keeping the link.
                    let real = if link.as_ref().is_ok_and(|l| l.file_type().is_symlink()) {
                        path.canonicalize().map_err(|e| io_err(path, e))?
                    } else {
                        path.to_path_buf()
                    };
                    let temp = stage(&real, Some(m))?;
                    Target::File {
                        path: real,
                        temp,
                        written: false,
                    }
                } else if ft.is_fifo() || null || (ft.is_char_device() && is_terminal(path)) {
                    Target::Stream {
                        path: path.to_path_buf(),
                        data: None,
                    }
                } else if ft.is_block_device() || ft.is_char_device() {
                    return Err(err(path, "is a device; refusing to write into it"));
                } else {
                    return Err(err(path, "is not a regular file, FIFO or terminal"));
                }
            }
        };
        self.outputs.push((path.to_path_buf(), id, target));
        Ok(OutputId(self.outputs.len() - 1))
    }

    /// Plan an output whose name the command derived (a `.pvtu`'s pieces beside it,
    /// `compare`'s `_tet` and `_grid` images): as [`Outputs::add`], and a symbolic link at
    /// that name is refused, so that a link planted there cannot send the write elsewhere.
    pub fn add_implied(&mut self, path: &Path) -> Result<OutputId> {
        if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(err(
                path,
                "is a symbolic link; this command names that file itself and never writes through a link (remove the link or choose another output name)",
            ));
        }
        self.add(path)
    }

    /// Write the whole content of output `id` (into its temporary file, flushed to disk; a
    /// stream's bytes are kept until [`Outputs::commit`]).
    pub fn write(&mut self, id: OutputId, bytes: &[u8]) -> Result<()> {
        let Some((given, _, target)) = self.outputs.get_mut(id.0) else {
            return Err(Error::Unsupported("unknown output id".into()));
        };
        match target {
            Target::File { temp, written, .. } => {
                let Some(f) = temp.file.as_mut() else {
                    return Err(err(given, "written twice"));
                };
                f.set_len(0)
                    .and_then(|_| f.write_all(bytes))
                    .and_then(|_| f.sync_all())
                    .map_err(|e| io_err(given, e))?;
                *written = true;
            }
            Target::Stream { data, .. } => *data = Some(bytes.to_vec()),
        }
        Ok(())
    }

    /// Put every output in place: rename each temporary file over its target, then write
    /// the streams. Fails (changing nothing) if an output was planned but not written.
    pub fn commit(mut self) -> Result<()> {
        for (given, _, t) in &self.outputs {
            let done = match t {
                Target::File { written, .. } => *written,
                Target::Stream { data, .. } => data.is_some(),
            };
            if !done {
                return Err(err(
                    given,
                    "planned but never written (nothing was changed)",
                ));
            }
        }
        // A file read since the output was planned (a depth image, a surface's material
        // library) is as much an input as one declared.
        for (given, _, t) in &self.outputs {
            if let Target::File { path, .. } = t {
                let now = std::fs::metadata(path).ok();
                if let Some(inp) = now.and_then(|m| read_as(&identity(path, Some(&m)))) {
                    return Err(input_err(given, &inp));
                }
            }
        }
        for (given, _, t) in self.outputs.iter_mut() {
            if let Target::File { path, temp, .. } = t {
                std::fs::rename(&temp.path, &*path).map_err(|e| io_err(given, e))?;
                temp.file = None; // persisted: nothing to remove
                unregister(&temp.path);
                if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
                    // Make the rename durable (best effort).
                    let _ = File::open(dir).and_then(|d| d.sync_all());
                }
            }
        }
        for (given, _, t) in &self.outputs {
            if let Target::Stream { path, data } = t {
                let bytes = data.as_deref().unwrap_or(&[]);
                OpenOptions::new()
                    .write(true)
                    .open(path)
                    .and_then(|mut f| f.write_all(bytes))
                    .map_err(|e| io_err(given, e))?;
            }
        }
        Ok(())
    }
}

fn is_terminal(path: &Path) -> bool {
    use std::io::IsTerminal;
    OpenOptions::new()
        .write(true)
        .open(path)
        .is_ok_and(|f| f.is_terminal())
}

/// Write one file by the rules of the module documentation (no inputs known, read-only
/// targets refused).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut o = Outputs::new(false);
    let id = o.add(path)?;
    o.write(id, bytes)?;
    o.commit()
}

/// Write several files all-or-nothing whose names the caller derived (TetGen's `.node` and
/// `.ele` from one base name), each planned as by [`Outputs::add_implied`].
pub fn write_files(files: &[(&Path, &[u8])]) -> Result<()> {
    let mut o = Outputs::new(false);
    let ids: Vec<OutputId> = files
        .iter()
        .map(|(p, _)| o.add_implied(p))
        .collect::<Result<_>>()?;
    for (id, (_, b)) in ids.into_iter().zip(files) {
        o.write(id, b)?;
    }
    o.commit()
}
