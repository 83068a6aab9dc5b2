//! Mesh readers (temporary stub until the readers land).
pub mod raw;
pub use raw::{RawField, RawMesh};
/// Read a mesh file.
pub fn read_mesh(path: &std::path::Path) -> crate::Result<RawMesh> {
    Err(crate::Error::Unsupported(format!(
        "no reader yet for {}",
        path.display()
    )))
}
