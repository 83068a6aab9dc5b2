//! # tetcast-c — the C ABI of tetcast
//!
//! Build a tetrahedral mesh from the caller's arrays (or read one from a file), attach and
//! swap fields in the caller's numbering, and render a scene (JSON, the same file format as
//! `tetcast render --scene`) into a float RGBA buffer the caller owns. The header is
//! `include/tetcast.h`, generated from this crate by cbindgen (`tests/header.rs` checks that
//! the committed one is current).
//!
//! Conventions of every function:
//! - the return value is [`TETCAST_OK`] (0) or one of the `TETCAST_ERR_*` codes, and
//!   [`tetcast_last_error`] then gives a one-line message (UTF-8) on the calling thread;
//! - a NULL or misaligned pointer is an error ([`TETCAST_ERR_NULL`] /
//!   [`TETCAST_ERR_INVALID`]), never a crash; counts are checked for overflow and against the
//!   memory budget before anything is allocated; strings must be NUL-terminated UTF-8;
//! - no Rust panic crosses the boundary: one would be reported as [`TETCAST_ERR_PANIC`];
//! - nothing keeps a caller's pointer after the call returns: arrays are copied.
//!
//! Units and conventions are the library's: coordinates in the mesh's own units, images
//! row-major with row 0 at the top, colours linear and premultiplied by opacity.

#![warn(missing_docs)]

use std::cell::RefCell;
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

mod mesh;
mod render;

pub use mesh::*;
pub use render::*;

/// Success.
pub const TETCAST_OK: c_int = 0;
/// A required pointer argument was NULL.
pub const TETCAST_ERR_NULL: c_int = 1;
/// Invalid input: a malformed mesh, scene or file, a field of the wrong length or shape, an
/// unknown field, a misaligned pointer, a string that is not UTF-8.
pub const TETCAST_ERR_INVALID: c_int = 2;
/// The operating system refused to read or write a file.
pub const TETCAST_ERR_IO: c_int = 3;
/// The caller's output buffer is too small; the message names the size needed.
pub const TETCAST_ERR_TOO_SMALL: c_int = 4;
/// An internal error (a Rust panic) was caught; please report it with the message.
pub const TETCAST_ERR_PANIC: c_int = 5;
/// The operation was cancelled.
pub const TETCAST_ERR_CANCELLED: c_int = 6;
/// A size (mesh, image, field) does not fit the memory budget (the memory available) or a
/// fixed limit; nothing was allocated.
pub const TETCAST_ERR_TOO_LARGE: c_int = 7;

/// A failure on its way to the caller: the code and the one-line message.
#[doc(hidden)]
#[derive(Debug)]
pub struct Failure {
    /// One of the `TETCAST_ERR_*` codes.
    pub code: c_int,
    /// One line.
    pub message: String,
}

impl Failure {
    /// A failure with `code` and `message`.
    pub fn new(code: c_int, message: impl Into<String>) -> Failure {
        Failure {
            code,
            message: message.into(),
        }
    }
    /// An invalid-argument failure.
    pub fn invalid(message: impl Into<String>) -> Failure {
        Failure::new(TETCAST_ERR_INVALID, message)
    }
}

impl From<tetcast::Error> for Failure {
    fn from(e: tetcast::Error) -> Failure {
        use tetcast::Error as E;
        let code = match &e {
            E::Io { .. } | E::Output { .. } => TETCAST_ERR_IO,
            E::Cancelled => TETCAST_ERR_CANCELLED,
            E::TooLarge(_) => TETCAST_ERR_TOO_LARGE,
            _ => TETCAST_ERR_INVALID,
        };
        Failure::new(code, e.to_string())
    }
}

/// The result of a function body.
pub(crate) type Outcome = Result<(), Failure>;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(message: &str) {
    // One line, no NUL (a C string ends at the first one).
    let clean: String = message
        .chars()
        .map(|c| match c {
            '\0' => '?',
            '\n' | '\r' => ' ',
            c => c,
        })
        .collect();
    let c = CString::new(clean).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// Run one function body: clears the thread's last error, catches a panic, turns a failure
/// into its code and records its message.
#[doc(hidden)]
pub fn guard(body: impl FnOnce() -> Outcome) -> c_int {
    set_last_error("");
    let failure = match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => return TETCAST_OK,
        Ok(Err(f)) => f,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown cause".into());
            Failure::new(
                TETCAST_ERR_PANIC,
                format!("internal error in tetcast (please report it): {what}"),
            )
        }
    };
    set_last_error(&failure.message);
    failure.code
}

/// The message of the last failed call on the calling thread: one line of UTF-8, or `""`
/// when the last call succeeded (every other function clears it on entry).
///
/// The string belongs to the library and stays valid until the next call of a `tetcast_`
/// function on the same thread; copy it to keep it. Each thread has its own message, so
/// threads never see each other's errors. Never NULL.
#[no_mangle]
pub extern "C" fn tetcast_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// Check a pointer argument for NULL and alignment.
pub(crate) fn check_ptr<T>(p: *const T, what: &str) -> Outcome {
    if p.is_null() {
        return Err(Failure::new(TETCAST_ERR_NULL, format!("{what} is NULL")));
    }
    if !p.is_aligned() {
        return Err(Failure::invalid(format!(
            "{what} is not aligned to {} bytes",
            std::mem::align_of::<T>()
        )));
    }
    Ok(())
}

/// `n × k` elements of `T` as a byte count that a slice can have, or an error naming `what`.
pub(crate) fn checked_len<T>(n: usize, k: usize, what: &str) -> Result<usize, Failure> {
    let too_large = || {
        Failure::new(
            TETCAST_ERR_TOO_LARGE,
            format!("{what}: {n} x {k} values do not fit in memory"),
        )
    };
    let len = n.checked_mul(k).ok_or_else(too_large)?;
    let bytes = len
        .checked_mul(std::mem::size_of::<T>())
        .ok_or_else(too_large)?;
    if bytes > isize::MAX as usize {
        return Err(too_large());
    }
    Ok(len)
}

/// The caller's array `p[0 .. len]`, after the NULL and alignment checks.
///
/// # Safety
/// `p` must point to `len` readable values of `T` (what the C caller promised).
pub(crate) unsafe fn slice_of<'a, T>(
    p: *const T,
    len: usize,
    what: &str,
) -> Result<&'a [T], Failure> {
    check_ptr(p, what)?;
    Ok(unsafe { std::slice::from_raw_parts(p, len) })
}

/// A NUL-terminated UTF-8 string argument.
///
/// # Safety
/// `p` must be NULL or point to a NUL-terminated string.
pub(crate) unsafe fn str_of<'a>(p: *const c_char, what: &str) -> Result<&'a str, Failure> {
    if p.is_null() {
        return Err(Failure::new(TETCAST_ERR_NULL, format!("{what} is NULL")));
    }
    let c = unsafe { CStr::from_ptr(p) };
    c.to_str().map_err(|e| {
        Failure::invalid(format!(
            "{what} is not UTF-8 (invalid byte at offset {})",
            e.valid_up_to()
        ))
    })
}
