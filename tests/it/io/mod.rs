//! The mesh readers and writers, one module per format: reader and writer tests, files
//! written by other tools (`tests/data/`), and the format's error catalogue through the
//! real binary (`common::catalogue`).

mod collections;
mod committed;
mod exodus;
mod medit;
mod msh;
mod structured;
mod tetgen;
mod vtk;
mod vtu;
