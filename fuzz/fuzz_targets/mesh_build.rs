//! Fuzz target `mesh_build`: see `fuzz/harness.rs` (`harness::mesh_build`) and `fuzz/README.md`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::mesh_build(data));
