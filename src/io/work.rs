//! A count of the steps the readers take on their input: bytes read from files, and the
//! probes of the lookups inside their loops (hash probes, comparisons, entries scanned).
//! Tests read an input of size N and one of size 2N and check that the count about
//! doubles; a reader whose lookups grow with the input would give four times as much.
//!
//! The count is per thread (a reader runs on the thread that calls it), so tests running
//! in parallel do not disturb each other.

use std::cell::Cell;

thread_local! {
    static WORK: Cell<u64> = const { Cell::new(0) };
}

/// Adds `n` steps to this thread's count.
pub(crate) fn add(n: u64) {
    WORK.with(|w| w.set(w.get().saturating_add(n)));
}

/// Adds one step to this thread's count.
pub(crate) fn step() {
    add(1);
}

/// The steps counted on this thread since the last [`reset`].
#[doc(hidden)]
pub fn count() -> u64 {
    WORK.with(Cell::get)
}

/// Sets this thread's count to 0.
#[doc(hidden)]
pub fn reset() {
    WORK.with(|w| w.set(0));
}

/// The steps `f` takes on this thread.
#[doc(hidden)]
pub fn measure<T>(f: impl FnOnce() -> T) -> (T, u64) {
    let before = count();
    let out = f();
    (out, count().saturating_sub(before))
}
