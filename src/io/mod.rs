//! Mesh file readers and writers.
//!
//! [`load_mesh`] is the one call from a file to a mesh ready to render (read, weld,
//! reorder, errors naming the file, a field for a fieldless mesh); the command line and the
//! bindings use it. Beneath it, every reader produces a [`RawMesh`]: positions, cells of any
//! kind it reads (tets, hexahedra, wedges, pyramids, quadratic and polyhedral cells, each
//! with 0-based vertex ids in file order; [`crate::mesh::Mesh`] splits them into tets),
//! point/cell fields and what was skipped. Readers check the structure of the file (counts, encodings,
//! cell types, vertex ids in `0..n_points`) but not the geometry. Every malformed input gives
//! [`Error::Parse`] naming the file, the place (line, byte offset or XML
//! element) and what was expected; claimed sizes are checked against the data present before
//! anything is allocated.
//!
//! | format | reader | writer |
//! | --- | --- | --- |
//! | VTK XML `.vtu` | [`vtu::read_vtu`], [`vtu::parse_vtu`] | [`vtu::write_vtu`], [`vtu::to_vtu_bytes`] |
//! | VTK XML `.vts`, `.vtr` (as hexahedra) | [`structured::read_vts`], [`structured::read_vtr`], [`structured::parse_structured`] | — |
//! | VTK multi-block `.vtm` | [`vtm::read_vtm`] | — |
//! | legacy VTK `.vtk` | [`vtk_legacy::read_vtk`], [`vtk_legacy::parse_vtk`] | [`vtk_legacy::write_vtk`], [`vtk_legacy::to_vtk_bytes`] |
//! | TetGen `.node` + `.ele` | [`tetgen::read_tetgen`], [`tetgen::parse_tetgen`] | [`tetgen::write_tetgen`], [`tetgen::to_tetgen_bytes`] |
//! | Gmsh `.msh` (2.2, 4.1) | [`gmsh::read_msh`], [`gmsh::parse_msh`] | — |
//! | Exodus II `.e`, `.exo`, `.ex2` (netCDF-3) | [`exodus::read_exodus`], [`exodus::parse_exodus`] | — |
//! | Medit `.mesh` / `.meshb` (+ `.sol` / `.solb`) | [`medit::read_medit`], [`medit::parse_medit_with_sol`] | [`medit::to_meshb_bytes`] |
//!
//! [`read_mesh`] picks the reader from the file name.

pub(crate) mod binary;
pub mod collection;
pub mod exodus;
pub mod ghosts;
pub mod gmsh;
pub mod grids;
pub mod image_files;
pub mod load;
pub mod medit;
pub(crate) mod netcdf;
pub mod nrrd;
pub mod obj;
pub mod output;
pub mod series;
pub(crate) mod sniff;
pub mod stl;
pub mod structured;
pub mod tetgen;
pub mod text;
pub mod vti;
pub mod vtk_legacy;
pub mod vtk_points;
pub mod vtm;
pub mod vtp;
pub mod vtu;
mod vtu_data;
pub mod vtu_write;
#[doc(hidden)]
pub mod work;
mod xml;

pub use crate::mesh::raw::{CellKind, Cells, RawField, RawMesh, StepInfo};
pub use load::{load_mesh, mesh_from_raw, LoadNote, LoadOptions};

/// Read an opaque surface (a triangle mesh) for a scene's `surfaces`: Wavefront `.obj`
/// ([`obj::read_obj`], with its `.mtl` colours), `.stl` ([`stl::read_stl`], binary or
/// ASCII) or VTK XML PolyData `.vtp` ([`vtp::read_vtp`]), by the file name's extension.
pub fn read_surface(path: &Path) -> Result<crate::surface::TriangleMesh> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("obj") => obj::read_obj(path),
        Some("stl") => stl::read_stl(path),
        Some("vtp") => vtp::read_vtp(path),
        _ => Err(Error::Unsupported(format!(
            "{}: surfaces are read from .obj, .stl or .vtp files",
            crate::base::text::show_path(path)
        ))),
    }
}

/// How to read a mesh file.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// For files holding several time steps: which one (0-based position among the file's
    /// steps); `None` reads the last. A step past the end is an error naming the count.
    pub time_step: Option<usize>,
}

impl ReadOptions {
    /// The step to read among `count` (`count > 0`): the one asked for, else the last; an
    /// error message when it is out of range.
    pub fn pick_step(&self, count: usize) -> std::result::Result<usize, String> {
        match self.time_step {
            None => Ok(count.saturating_sub(1)),
            Some(i) if i < count => Ok(i),
            Some(i) => Err(format!(
                "time step {i} asked for, but the file has {count} (0..{})",
                count.saturating_sub(1)
            )),
        }
    }
}

use std::path::Path;

use crate::{Error, Location, Result};

/// Reads a mesh with the default [`ReadOptions`]. See [`read_mesh_with`].
pub fn read_mesh(path: &Path) -> Result<RawMesh> {
    read_mesh_with(path, &ReadOptions::default())
}

/// Reads a mesh, choosing the reader from the extension (compared without regard to case)
/// by the table [`MESH_FORMATS`]: `.vtu` (VTK XML UnstructuredGrid), `.pvtu` (its pieces,
/// merged), `.vts` / `.vtr` (VTK XML StructuredGrid / RectilinearGrid, as hexahedra),
/// `.vtm` (VTK multi-block, its blocks merged), `.pvd` (one step of the collection:
/// `opts.time_step`, default the last), `.vtk` (legacy VTK), `.node` or `.ele` (TetGen; both
/// files are read), `.msh` (Gmsh 2.2 / 4.0 / 4.1), `.mesh` / `.meshb` (Medit, with a `.sol` /
/// `.solb` beside it), `.e` / `.exo` / `.ex2` (Exodus II). A path with any other extension,
/// or none, is read as a TetGen base name when `<path>.node` exists (so `mesh` and `mesh.1`
/// work). Otherwise the error ([`Error::Parse`] with [`Location::None`]) lists the supported
/// extensions ([`supported_mesh_types`]). `opts.time_step` picks the step of files holding
/// several.
pub fn read_mesh_with(path: &Path, opts: &ReadOptions) -> Result<RawMesh> {
    refuse_directory(path)?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let format = ext
        .as_deref()
        .and_then(|e| MESH_FORMATS.iter().find(|f| f.extensions.contains(&e)));
    match format {
        Some(f) => (f.read)(path, opts),
        None if tetgen::tetgen_paths(path).0.is_file() => tetgen::read_tetgen(path),
        None => Err(Error::parse(
            path,
            Location::None,
            format!(
                "unknown mesh file type; supported: {}",
                supported_mesh_types()
            ),
        )),
    }
}

/// One mesh file type [`read_mesh_with`] reads.
#[derive(Debug, Clone, Copy)]
pub struct MeshFormat {
    /// The file name extensions, lower case, without the dot.
    pub extensions: &'static [&'static str],
    /// What the files are, for messages ("VTK XML UnstructuredGrid").
    pub description: &'static str,
    /// The reader.
    pub read: fn(&Path, &ReadOptions) -> Result<RawMesh>,
}

/// The mesh file types [`read_mesh_with`] reads, in the order its messages list them: the
/// one table both the dispatch and [`supported_mesh_types`] use.
pub const MESH_FORMATS: &[MeshFormat] = &[
    MeshFormat {
        extensions: &["vtu"],
        description: "VTK XML UnstructuredGrid",
        read: |p, _| vtu::read_vtu(p),
    },
    MeshFormat {
        extensions: &["pvtu"],
        description: "its parallel pieces",
        read: |p, _| collection::read_pvtu(p),
    },
    MeshFormat {
        extensions: &["vts"],
        description: "VTK XML StructuredGrid",
        read: |p, _| structured::read_vts(p),
    },
    MeshFormat {
        extensions: &["vtr"],
        description: "VTK XML RectilinearGrid",
        read: |p, _| structured::read_vtr(p),
    },
    MeshFormat {
        extensions: &["vtm"],
        description: "VTK multi-block",
        read: |p, _| vtm::read_vtm(p),
    },
    MeshFormat {
        extensions: &["pvd"],
        description: "ParaView collection",
        read: read_pvd_step,
    },
    MeshFormat {
        extensions: &["vtk"],
        description: "legacy VTK",
        read: |p, _| vtk_legacy::read_vtk(p),
    },
    MeshFormat {
        extensions: &["node", "ele"],
        description: "TetGen, or their base name without extension",
        read: |p, _| tetgen::read_tetgen(p),
    },
    MeshFormat {
        extensions: &["msh"],
        description: "Gmsh 2.2, 4.0, 4.1",
        read: gmsh::read_msh_with,
    },
    MeshFormat {
        extensions: &["mesh", "meshb"],
        description: "Medit",
        read: |p, _| medit::read_medit(p),
    },
    MeshFormat {
        extensions: &["e", "exo", "ex2"],
        description: "Exodus II",
        read: exodus::read_exodus,
    },
];

/// The mesh formats [`read_mesh_with`] takes, for messages: `.vtu (VTK XML
/// UnstructuredGrid), .pvtu (its parallel pieces), …`, from [`MESH_FORMATS`].
pub fn supported_mesh_types() -> String {
    MESH_FORMATS
        .iter()
        .map(|f| {
            let exts: Vec<String> = f.extensions.iter().map(|e| format!(".{e}")).collect();
            format!("{} ({})", exts.join("/"), f.description)
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// One step of a `.pvd` collection: `opts.time_step`, default the last.
fn read_pvd_step(path: &Path, opts: &ReadOptions) -> Result<RawMesh> {
    let steps = collection::read_pvd(path)?;
    let i = opts
        .pick_step(steps.len())
        .map_err(|e| Error::parse(path, Location::None, e))?;
    let mut raw = collection::read_step(&steps[i], &ReadOptions::default())?;
    raw.time_step = Some(StepInfo {
        index: i,
        times: steps.iter().map(|s| s.time).collect(),
    });
    Ok(raw)
}

/// A directory given where a file is read is the operating system's kind of error
/// ([`std::io::ErrorKind::IsADirectory`], "is a directory"), whatever its name ends in.
pub fn refuse_directory(path: &Path) -> Result<()> {
    if path.is_dir() {
        return Err(Error::Io {
            path: path.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory"),
        });
    }
    Ok(())
}

/// Every file a read of `path` opens: the path itself, both files of a TetGen pair, the
/// detached data file of a NRRD header. For callers that must not write over an input.
pub fn input_files(path: &Path) -> Vec<std::path::PathBuf> {
    let mut out = vec![path.to_path_buf()];
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        // A pipe is not read twice (nor opened before its reader); it names no files.
        return out;
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("node" | "ele") => {
            let (n, e) = tetgen::tetgen_paths(path);
            out.extend([n, e]);
        }
        Some("nhdr" | "nrrd") => out.extend(nrrd::detached_data_file(path)),
        Some("mesh" | "meshb") => out.extend(medit::solution_file(path)),
        Some("pvtu" | "pvd") => out.extend(collection::referenced_files(path)),
        Some("vtm") => out.extend(vtm::referenced_files(path)),
        Some("vtu" | "vts" | "vtr" | "vtk" | "msh" | "vti" | "e" | "exo" | "ex2") => {}
        _ => {
            let (n, e) = tetgen::tetgen_paths(path);
            if n.is_file() {
                out.extend([n, e]);
            }
        }
    }
    out
}

/// Polyhedron faces of a VTK dataset: for each cell, its face stream `n_faces, (n, ids…)…`
/// (empty for cells that are not polyhedra).
pub(crate) type PolyFaces = Vec<Vec<i64>>;

/// The cells a VTK file describes, as read: volume cells kept in order, lower-dimensional
/// ones counted, and which input cells the kept ones are (for their cell data).
pub(crate) struct VtkCells {
    pub(crate) cells: Cells,
    /// Input index of each kept cell; `None` when every cell was kept.
    pub(crate) kept: Option<Vec<usize>>,
    pub(crate) skipped: crate::mesh::raw::Skipped,
}

/// Which array of a VTK cell list a problem is blamed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum CellArray {
    /// The cell types.
    Types,
    /// The offsets (cell sizes).
    Offsets,
    /// The vertex ids.
    Connectivity,
}

/// A problem with a VTK cell list and the array to blame.
#[derive(Debug, Clone)]
pub(crate) struct CellsError {
    /// Where the reader should point.
    pub(crate) array: CellArray,
    /// One line, naming the cell.
    pub(crate) message: String,
}

impl CellsError {
    fn new(array: CellArray, message: String) -> CellsError {
        CellsError { array, message }
    }
}

/// Check that `ends` (the end offset of each cell, as in [`vtk_cells`]) never decrease and
/// give every cell of a fixed-size type its number of vertices, before the connectivity is
/// read. A wrong size is blamed on the types when every cell has the same size (the
/// offsets look deliberate), else on the offsets.
pub(crate) fn check_cell_sizes(types: &[i64], ends: &[i64]) -> std::result::Result<(), CellsError> {
    if types.len() != ends.len() {
        return Err(CellsError::new(
            CellArray::Offsets,
            format!("{} cell types but {} offsets", types.len(), ends.len()),
        ));
    }
    let mut start = 0i64;
    let first = ends.first().copied().unwrap_or(0);
    for (c, (&t, &end)) in types.iter().zip(ends).enumerate() {
        if end < start {
            return Err(CellsError::new(
                CellArray::Offsets,
                format!("cell {c}: offset {end} is below the previous offset {start}"),
            ));
        }
        let n = end - start;
        let want = u8::try_from(t)
            .ok()
            .and_then(crate::mesh::cells::vtk_vertex_count);
        if let Some(want) = want.filter(|&w| w as i64 != n) {
            let uniform = ends
                .iter()
                .enumerate()
                .all(|(i, &e)| e == first.saturating_mul(i as i64 + 1));
            let name = crate::mesh::raw::vtk_cell_name(t).unwrap_or("cell");
            return Err(CellsError::new(
                if uniform {
                    CellArray::Types
                } else {
                    CellArray::Offsets
                },
                format!(
                    "cell {c} has {n} vertices (offsets {start}..{end}), but VTK type {t} ({name}) has {want}"
                ),
            ));
        }
        start = end;
    }
    Ok(())
}

/// Build the cells of a VTK file from `types` (one per cell), `ends` (the end offset of each
/// cell's ids in `conn`, as VTK XML `offsets` and legacy 5.1 `OFFSETS` minus the leading 0)
/// and `conn`; `poly` gives polyhedron face streams. Volume cells are kept, 0-, 1- and 2-D
/// cells skipped and counted, unknown types refused. Sizes are checked as by
/// [`check_cell_sizes`]; vertex ids against `n_points`, then offset by `base`. Messages
/// name the cell.
pub(crate) fn vtk_cells(
    types: &[i64],
    ends: &[i64],
    conn: &[i64],
    poly: Option<&PolyFaces>,
    n_points: usize,
    base: usize,
) -> std::result::Result<VtkCells, CellsError> {
    use crate::mesh::cells::{vtk, vtk_dimension};
    check_cell_sizes(types, ends)?;
    if ends.last().is_some_and(|&e| e as u64 != conn.len() as u64) {
        return Err(CellsError::new(
            CellArray::Connectivity,
            format!(
                "{} vertex ids, but the last offset is {}",
                conn.len(),
                ends.last().copied().unwrap_or(0)
            ),
        ));
    }
    let conn_err = |m: String| CellsError::new(CellArray::Connectivity, m);
    let id = |c: usize, k: usize, v: i64| -> std::result::Result<u32, CellsError> {
        let ok = usize::try_from(v).ok().filter(|&i| i < n_points);
        match ok.and_then(|i| u32::try_from(i + base).ok()) {
            Some(g) => Ok(g),
            None if ok.is_some() => Err(conn_err(format!(
                "cell {c}: vertex id {v} does not fit in 32 bits"
            ))),
            None => Err(conn_err(format!(
                "cell {c} vertex {k} has id {v}, outside 0..{n_points} (the number of points)"
            ))),
        }
    };
    let mut out = VtkCells {
        cells: Cells::default(),
        kept: None,
        skipped: Default::default(),
    };
    if types.iter().all(|&t| t == vtk::TETRA as i64) {
        let mut tets = Vec::with_capacity(types.len());
        for (c, q) in conn.chunks_exact(4).enumerate() {
            tets.push([
                id(c, 0, q[0])?,
                id(c, 1, q[1])?,
                id(c, 2, q[2])?,
                id(c, 3, q[3])?,
            ]);
        }
        out.cells = Cells::from_tets(tets);
        return Ok(out);
    }
    let mut kept = Vec::new();
    let mut start = 0i64;
    let mut ids = Vec::new();
    for (c, (&t, &end)) in types.iter().zip(ends).enumerate() {
        let range = usize::try_from(start)
            .ok()
            .zip(usize::try_from(end).ok())
            .filter(|(a, b)| a <= b && *b <= conn.len());
        let Some((a, b)) = range else {
            return Err(conn_err(format!(
                "cell {c}: offset {end} does not fit the connectivity of {} ids (previous offset {start})",
                conn.len()
            )));
        };
        start = end;
        let ty = u8::try_from(t).ok();
        let dim = ty.and_then(vtk_dimension);
        let Some(dim) = dim else {
            return Err(CellsError::new(
                CellArray::Types,
                format!("cell {c} has unknown VTK type {t}"),
            ));
        };
        if dim < 3 {
            out.skipped.add(dim);
            continue;
        }
        let ty = ty.unwrap_or(0);
        ids.clear();
        if ty == vtk::POLYHEDRON {
            let stream = poly
                .and_then(|p| p.get(c))
                .filter(|s| !s.is_empty())
                .ok_or_else(|| {
                    conn_err(format!(
                        "cell {c} is a polyhedron but the file gives no faces for it"
                    ))
                })?;
            // n_faces, (n, ids…)…: convert the ids, keep the counts.
            let mut i = 0;
            let nf = *stream.first().unwrap_or(&0);
            ids.push(u32::try_from(nf).map_err(|_| conn_err(format!("cell {c}: {nf} faces")))?);
            i += 1;
            for _ in 0..nf {
                let n = stream.get(i).copied().unwrap_or(-1);
                let nu = usize::try_from(n)
                    .ok()
                    .filter(|&n| i + 1 + n <= stream.len())
                    .ok_or_else(|| {
                        conn_err(format!(
                            "cell {c}: a face of {n} vertices does not fit its face stream"
                        ))
                    })?;
                ids.push(nu as u32);
                for k in 0..nu {
                    ids.push(id(c, k, stream[i + 1 + k])?);
                }
                i += 1 + nu;
            }
        } else {
            for (k, &v) in conn[a..b].iter().enumerate() {
                ids.push(id(c, k, v)?);
            }
        }
        out.cells
            .push(crate::mesh::raw::CellKind::from_vtk(ty), &ids);
        kept.push(c);
    }
    if kept.len() != types.len() {
        out.kept = Some(kept);
    }
    Ok(out)
}

/// The tuples of a cell field `values` (`components` each) of the cells in `kept`.
pub(crate) fn keep_cells(values: &[f64], components: usize, kept: &[usize]) -> Vec<f64> {
    let c = components.max(1);
    kept.iter()
        .flat_map(|&i| {
            values
                .get(i * c..(i + 1) * c)
                .unwrap_or(&[])
                .iter()
                .copied()
        })
        .collect()
}

/// Clear `m.active_scalars` when no field of `m` has that name (VTK keeps no active
/// scalars when the `Scalars=` attribute names an array the data does not hold).
pub(crate) fn settle_active_scalars(m: &mut RawMesh) {
    let known = m.active_scalars.as_deref().is_some_and(|a| {
        m.point_fields
            .iter()
            .chain(&m.cell_fields)
            .any(|f| f.name == a)
    });
    if !known {
        m.active_scalars = None;
    }
}

/// `a * b`, or a message saying the count is too large.
pub(crate) fn mul(a: usize, b: usize, what: &str) -> std::result::Result<usize, String> {
    a.checked_mul(b)
        .ok_or_else(|| format!("{what}: {a} × {b} is too large"))
}

/// Groups a flat coordinate list into points (a trailing partial triple is dropped; callers
/// check the length first).
pub(crate) fn triples(v: &[f64]) -> Vec<[f64; 3]> {
    v.chunks_exact(3)
        .filter_map(|c| <[f64; 3]>::try_from(c).ok())
        .collect()
}
