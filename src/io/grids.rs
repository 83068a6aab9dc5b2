//! Regular-grid files by name: which paths are grids, and reading them.

use std::path::Path;

use crate::base::error::{Error, Location, Result};
use crate::grid::{GridData, Volume};

/// True when `path` names a regular-grid file: `.vti`, `.nrrd`, `.nhdr`, or a legacy `.vtk`
/// whose header says `DATASET STRUCTURED_POINTS` (extensions compared without case).
pub fn is_grid_path(path: &Path) -> bool {
    match ext_of(path).as_deref() {
        Some("vti" | "nrrd" | "nhdr") => true,
        // Only a regular file is peeked at: a pipe would lose what is read.
        Some("vtk") if std::fs::metadata(path).is_ok_and(|m| m.is_file()) => {
            use std::io::Read;
            let mut head = Vec::new();
            std::fs::File::open(path)
                .and_then(|f| f.take(4096).read_to_end(&mut head))
                .is_ok_and(|_| super::vtk_points::is_structured_points(&head))
        }
        _ => false,
    }
}

fn ext_of(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
}

/// Read a regular-grid file, choosing the reader from the extension: `.vti`
/// ([`crate::io::vti`]), `.nrrd`/`.nhdr` ([`crate::io::nrrd`]), `.vtk` `STRUCTURED_POINTS`
/// ([`super::vtk_points`]).
pub fn read_grid(path: &Path) -> Result<GridData> {
    super::refuse_directory(path)?;
    match ext_of(path).as_deref() {
        Some("vti") => super::vti::read_vti(path),
        Some("nrrd" | "nhdr") => super::nrrd::read_nrrd(path),
        Some("vtk") => super::vtk_points::read_structured_points(path),
        _ => Err(Error::parse(
            path,
            Location::None,
            "unknown grid file type; supported: .vti (VTK XML ImageData), .nrrd/.nhdr (NRRD), \
             .vtk (legacy STRUCTURED_POINTS)",
        )),
    }
}

/// Read a grid file and select the scene's field and component as a [`Volume`]; errors name
/// the file.
pub fn load_volume(path: &Path, field: &str, component: crate::mesh::Component) -> Result<Volume> {
    read_grid(path)?
        .volume(field, component)
        .map_err(|e| match e {
            Error::Field(m) => Error::Field(format!("{}: {m}", crate::base::text::show_path(path))),
            other => other,
        })
}
