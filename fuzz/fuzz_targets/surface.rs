//! Fuzz target `surface`: see `fuzz/harness.rs` (`harness::surface`) and `fuzz/README.md`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::surface(data));
