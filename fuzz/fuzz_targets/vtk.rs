//! Fuzz target `vtk`: see `fuzz/harness.rs` (`harness::vtk`) and `fuzz/README.md`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::vtk(data));
