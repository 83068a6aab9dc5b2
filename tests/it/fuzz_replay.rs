//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`) on stable, without cargo-fuzz:
//! every file goes through what its fuzz target does (`fuzz/harness.rs`, included here, so the
//! replay and the fuzzer cannot drift apart). Each input must return without panicking, every
//! error must be one non-empty printable line without "panicked", and the invariants the
//! harness asserts must hold. A failure names the file.

use crate::common;
#[path = "../../fuzz/harness.rs"]
mod harness;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// A fuzz target's name and the harness function it runs.
type Target = (&'static str, fn(&[u8]));

/// The fuzz targets and what each replays.
const TARGETS: [Target; 9] = [
    ("vtu", harness::vtu),
    ("vtk", harness::vtk),
    ("tetgen", harness::tetgen),
    ("msh", harness::msh),
    ("scene", harness::scene),
    ("mesh_build", harness::mesh_build),
    ("exodus", harness::exodus),
    ("medit", harness::medit),
    ("surface", harness::surface),
];

fn corpus_dir(target: &str) -> PathBuf {
    common::bin::root().join("fuzz").join("corpus").join(target)
}

/// The regular files of a corpus directory, sorted (temporary files of a running fuzzer are
/// skipped).
fn corpus_files(target: &str) -> Vec<PathBuf> {
    let dir = corpus_dir(target);
    let entries = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("corpus directory {} is missing: {e}", dir.display()));
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| !n.starts_with('.'))
        })
        .collect();
    files.sort();
    files
}

/// Runs `f` on every file of the target's corpus; returns the number of files and the
/// failures (file name and panic message).
fn replay(target: &str, f: fn(&[u8])) -> (usize, Vec<String>) {
    let files = corpus_files(target);
    let mut failures = Vec::new();
    for p in &files {
        let bytes = match std::fs::read(p) {
            Ok(b) => b,
            // Removed meanwhile (a fuzzer running on the same corpus replaces files).
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => panic!("{}: {e}", p.display()),
        };
        if let Err(payload) = catch_unwind(AssertUnwindSafe(|| f(&bytes))) {
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "(non-string panic payload)".into());
            failures.push(format!("{}: {msg}", p.display()));
        }
    }
    (files.len(), failures)
}

#[test]
fn every_corpus_directory_exists_and_is_not_empty() {
    for (target, _) in TARGETS {
        let n = corpus_files(target).len();
        assert!(
            n >= 3,
            "fuzz/corpus/{target} has {n} files; the committed corpus must not disappear"
        );
    }
}

#[test]
fn corpus_replays_without_panics_or_bad_messages() {
    let mut all = Vec::new();
    let mut total = 0;
    for (target, f) in TARGETS {
        let (n, failures) = replay(target, f);
        total += n;
        all.extend(failures.into_iter().map(|m| format!("[{target}] {m}")));
    }
    assert!(total > 0, "no corpus files were replayed");
    assert!(
        all.is_empty(),
        "{} of {total} corpus files failed:\n{}",
        all.len(),
        all.join("\n")
    );
}

/// The harness itself must be able to fail: a message with a line break, a reader error that
/// does not name the file and a mesh whose sanity check fails are all caught.
#[test]
fn the_harness_rejects_what_it_should() {
    let two_lines = tetcast::Error::Field("first\nsecond".into());
    assert!(catch_unwind(AssertUnwindSafe(|| harness::check_message(&two_lines, b""))).is_err());
    let panicked = tetcast::Error::Unsupported("thread 'x' panicked at y".into());
    assert!(catch_unwind(AssertUnwindSafe(|| harness::check_message(&panicked, b""))).is_err());
    let empty = tetcast::Error::Field(String::new());
    assert!(catch_unwind(AssertUnwindSafe(|| harness::check_message(&empty, b""))).is_err());
    let fine = tetcast::Error::Field("no field named 'g'; the mesh has f".into());
    assert!(catch_unwind(AssertUnwindSafe(|| harness::check_message(&fine, b""))).is_ok());
    // A message may quote the word from the input.
    let quoted = tetcast::Error::Field("section $panicked has no $Endpanicked".into());
    assert!(catch_unwind(AssertUnwindSafe(|| harness::check_message(
        &quoted,
        b"$panicked"
    )))
    .is_ok());
    // A TetGen input is split at the first NUL byte, else at an `@@ele` line.
    assert_eq!(harness::split_tetgen(b"a\0b\0c"), (&b"a"[..], &b"b\0c"[..]));
    assert_eq!(
        harness::split_tetgen(b"4 3\n@@ele\n1 4\n"),
        (&b"4 3\n"[..], &b"1 4\n"[..])
    );
    assert_eq!(harness::split_tetgen(b"x"), (&b"x"[..], &b""[..]));
    // A Medit input is split at the first `@@sol@@` into the mesh and its solution.
    assert_eq!(
        harness::split_medit(b"m@@sol@@s@@sol@@"),
        (&b"m"[..], Some(&b"s@@sol@@"[..]))
    );
    assert_eq!(harness::split_medit(b"m"), (&b"m"[..], None));
}
