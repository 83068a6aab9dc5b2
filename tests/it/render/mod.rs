//! Rendering tet meshes: the walker and every mode and option against the brute-force
//! oracle (`tests/common`), analytic cases, property tests of the walk, stress cases, the
//! distributed render on ranks that are threads, scenes built in memory.

mod adaptive;
mod analytic;
mod antialias;
mod boundary;
mod clipping;
mod coherent;
mod committed_oracle;
mod distributed;
mod empty_space;
mod far_limit;
mod frame_cache;
mod homogeneous;
mod invariants;
mod iso_color;
mod lanes;
mod modes;
mod opacity_presets;
mod preintegrated;
mod scene_builder;
mod shadows;
mod slices;
mod st_contours;
mod stress;
mod surfaces;
mod walker_oracle;
