//! The uniform-grid path: readers and writer, the marcher, cross-validation with the tet
//! path, and `tetcast compare` / grid `tetcast render` through the binary.

mod compare;
mod cross;
mod files;
mod march;
