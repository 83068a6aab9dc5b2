//! Fuzz target `msh`: see `fuzz/harness.rs` (`harness::msh`) and `fuzz/README.md`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::msh(data));
