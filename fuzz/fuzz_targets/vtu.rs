//! Fuzz target `vtu`: see `fuzz/harness.rs` (`harness::vtu`) and `fuzz/README.md`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::vtu(data));
