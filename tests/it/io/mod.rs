//! The mesh readers and writers, one module per format: reader and writer tests, files
//! written by other tools (`tests/data/`), and the format's error catalogue through the
//! real binary (`common::catalogue`).

mod catalogue_exodus;
mod catalogue_medit;
mod catalogue_msh;
mod catalogue_tetgen;
mod catalogue_vtk;
mod catalogue_vtu;
mod collections;
mod committed;
mod exodus;
mod gmsh_files;
mod medit;
mod msh;
mod tetgen;
mod vtk;
mod vtk_files;
mod vtu;
mod vtu_compressors;
