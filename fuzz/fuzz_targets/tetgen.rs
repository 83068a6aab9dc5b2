//! Fuzz target `tetgen`: see `fuzz/harness.rs` (`harness::tetgen`) and `fuzz/README.md`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::tetgen(data));
