//! The integration tests, in one test binary (every test binary links the whole crate, so
//! one binary is linked once). One module per area:
//!
//! - `io`: the mesh readers and writers, one module per format (`msh`, `vtu`, `vtk`, `medit`,
//!   `tetgen`, `exodus`) holding its reader tests, its files written by other tools and its
//!   error catalogue through the binary; `collections` (`.pvtu`, `.pvd`); `committed` (the
//!   repository's meshes and the dispatch by extension);
//! - `mesh`: cells other than tets, quality and welding, reordering, input-order fields,
//!   validation;
//! - `render`: the walker, its modes and options against the brute-force oracle, analytic
//!   cases, property tests, stress cases, the distributed render on threads;
//! - `grid`: the uniform-grid path;
//! - `cli`: the real binary (`tetcast` as a child process);
//! - `fuzz_replay`: the committed fuzz corpus through `fuzz/harness.rs`.
//!
//! The shared helpers are `tests/common/`. The tests share one process and run on parallel
//! threads: none of them changes the process's environment, working directory, signal
//! handlers, rayon pool or memory budget (what needs that runs the binary as a child), and
//! every scratch directory has a name of its own (`common::bin::Scratch`).

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod fuzz_replay;
mod grid;
mod io;
mod mesh;
mod render;
