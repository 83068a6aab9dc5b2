//! Fuzz target `scene`: see `fuzz/harness.rs` (`harness::scene`) and `fuzz/README.md`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::scene(data));
