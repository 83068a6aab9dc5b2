//! VTK XML structured datasets read as meshes of hexahedra: `StructuredGrid` (`.vts`),
//! `RectilinearGrid` (`.vtr`) and, as a block of a `.vtm`, `ImageData` (`.vti`; read on its
//! own, a `.vti` is a regular grid for the grid marcher, [`super::vti`]).
//!
//! The XML, the `DataArray` encodings (ascii, binary, appended, compressed), byte order,
//! header type and budgets are those of the `.vtu` reader (`vtu_data`).
//! `WholeExtent="x0 x1 y0 y1 z0 z1"` (inclusive point indices) gives
//! `(x1-x0+1)(y1-y0+1)(z1-z0+1)` points, x fastest, and `(x1-x0)(y1-y0)(z1-z0)` cells, each
//! a hexahedron (VTK type 12, VTK's node order: `(i,j,k) (i+1,j,k) (i+1,j+1,k) (i,j+1,k)`,
//! then the same at `k+1`) split into tets when the mesh is built, like a `.vtu`'s. Every
//! `Piece` (its `Extent` inside the whole extent) is read with its points and its
//! `PointData` / `CellData` (one tuple per point / cell of the piece, in the same order);
//! several pieces are merged as the pieces of a `.pvtu` are (the points they share, equal
//! bit for bit, welded; fields kept when every piece has them, [`super::collection`]).
//!
//! Points: `StructuredGrid` gives them in `<Points>` (3 components); `RectilinearGrid` in
//! `<Coordinates>` as three arrays (x, y, z values of the piece's extent, in order);
//! `ImageData` by `Origin`, `Spacing` and `Direction` (point `(i, j, k)` of the extent at
//! `Origin + Direction · (Spacing ⊙ (i, j, k))`, as in [`super::vti`]).
//!
//! An extent flat along an axis (a 2-D grid) has no volume cells: an error for a file read
//! on its own, a skipped block in a `.vtm` ([`crate::mesh::raw::Skipped::blocks`]). Ghost
//! cells (`vtkGhostType`) are dropped as in every VTK reader ([`super::ghosts`]); cells
//! using blanked points (point `vtkGhostType` with `HIDDENPOINT`) are dropped with them. The point and cell counts are charged to the memory budget
//! before anything is allocated; coordinate arrays of the wrong length are errors naming
//! the file and the array. `Scalars=` of `<PointData>` / `<CellData>` gives the active
//! scalars ([`RawMesh::active_scalars`]).

use std::path::Path;

use glam::{DMat3, DVec3};
use roxmltree::Node;

use super::vti::{ext_dims, extent, numbers};
use super::vtu::{array_loc, arrays, child, count_attr, declared_active, read_fields};
use super::vtu_data::{read_f64, read_points, Ctx, Expect};
use super::{binary, RawMesh};
use crate::base::text::{q, show_path};
use crate::mesh::raw::{CellKind, Cells};
use crate::{Error, Location, Result};

/// VTK's hexahedron type number.
const HEXAHEDRON: u8 = 12;

/// The kinds of structured dataset read here (the `type` of the `<VTKFile>`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StructuredKind {
    /// `StructuredGrid` (`.vts`): points given one by one.
    Structured,
    /// `RectilinearGrid` (`.vtr`): points given by one coordinate array per axis.
    Rectilinear,
    /// `ImageData` (`.vti`): points given by origin, spacing and direction.
    Image,
}

impl StructuredKind {
    /// The `type` attribute and element name.
    pub fn vtk_name(self) -> &'static str {
        match self {
            StructuredKind::Structured => "StructuredGrid",
            StructuredKind::Rectilinear => "RectilinearGrid",
            StructuredKind::Image => "ImageData",
        }
    }

    fn from_vtk_name(t: &str) -> Option<StructuredKind> {
        [
            StructuredKind::Structured,
            StructuredKind::Rectilinear,
            StructuredKind::Image,
        ]
        .into_iter()
        .find(|k| k.vtk_name() == t)
    }
}

/// What a structured file holds.
#[derive(Debug, Clone, PartialEq)]
pub enum StructuredData {
    /// A mesh of hexahedra.
    Volume(RawMesh),
    /// A 2-D (or 1-D, 0-D) extent: no volume cells. The `WholeExtent` is given.
    Flat([i64; 6]),
}

/// Reads a `.vts` (StructuredGrid) file as a mesh of hexahedra (see the module docs).
pub fn read_vts(path: &Path) -> Result<RawMesh> {
    read_kind(path, StructuredKind::Structured)
}

/// Reads a `.vtr` (RectilinearGrid) file as a mesh of hexahedra (see the module docs).
pub fn read_vtr(path: &Path) -> Result<RawMesh> {
    read_kind(path, StructuredKind::Rectilinear)
}

fn read_kind(path: &Path, want: StructuredKind) -> Result<RawMesh> {
    let bytes = binary::read_input(path, &super::sniff::VTK_XML)?;
    match parse_structured(&bytes, path, Some(want))? {
        StructuredData::Volume(m) => Ok(m),
        StructuredData::Flat(e) => Err(flat_error(path, &e)),
    }
}

/// The error for a file whose extent has no volume cells.
fn flat_error(path: &Path, e: &[i64; 6]) -> Error {
    Error::parse(
        path,
        Location::Element("WholeExtent".into()),
        format!(
            "WholeExtent {} {} {} {} {} {} is flat (a 2-D grid): it has no volume cells to render",
            e[0], e[1], e[2], e[3], e[4], e[5]
        ),
    )
}

/// Reads a structured file of any of the three kinds (a `.vtm` block).
pub(crate) fn read_structured(path: &Path) -> Result<StructuredData> {
    let bytes = binary::read_input(path, &super::sniff::VTK_XML)?;
    parse_structured(&bytes, path, None)
}

/// Parses the bytes of a structured VTK XML file; `want` (when given) is the kind the file
/// name promises; `path` is only used in messages.
pub fn parse_structured(
    bytes: &[u8],
    path: &Path,
    want: Option<StructuredKind>,
) -> Result<StructuredData> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(Error::parse(path, Location::None, "empty file"));
    }
    let (head, appended) = super::xml::split_appended(bytes, path)?;
    let doc = super::xml::parse(&head, path)?;
    let root = doc.root_element();
    let vtk_err = |m: String| Error::parse(path, Location::Element("VTKFile".into()), m);
    if root.tag_name().name() != "VTKFile" {
        return Err(Error::parse(
            path,
            Location::Element(root.tag_name().name().to_string()),
            format!(
                "the root element is <{}>, expected <VTKFile>",
                root.tag_name().name()
            ),
        ));
    }
    let expected = match want {
        Some(k) => format!("\"{}\"", k.vtk_name()),
        None => "StructuredGrid, RectilinearGrid or ImageData".to_string(),
    };
    let kind = root
        .attribute("type")
        .and_then(StructuredKind::from_vtk_name)
        .filter(|k| want.is_none_or(|w| w == *k))
        .ok_or_else(|| {
            vtk_err(format!(
                "type is {}; expected {expected}",
                root.attribute("type").map_or("missing".to_string(), q)
            ))
        })?;
    let ctx = Ctx::from_root(path, root, appended, bytes.len())?;
    let name = kind.vtk_name();
    let grid = child(root, name).ok_or_else(|| vtk_err(format!("no <{name}> element")))?;
    let whole = extent(grid, "WholeExtent", path, name)?;
    if ext_dims(&whole).contains(&1) {
        return Ok(StructuredData::Flat(whole));
    }
    let placement = match kind {
        StructuredKind::Image => Some(ImagePlacement::of(grid, path)?),
        _ => None,
    };
    let pieces: Vec<Node> = grid
        .children()
        .filter(|n| n.has_tag_name("Piece"))
        .collect();
    if pieces.is_empty() {
        return Err(Error::parse(
            path,
            Location::Element(name.into()),
            "no <Piece> element",
        ));
    }
    let reader = PieceReader {
        ctx: &ctx,
        kind,
        whole,
        placement,
    };
    if let [one] = pieces.as_slice() {
        return Ok(StructuredData::Volume(reader.read(*one, 0)?));
    }
    let mut merger = super::collection::Merger::default();
    for (p, piece) in pieces.into_iter().enumerate() {
        merger.add(reader.read(piece, p)?, path)?;
    }
    Ok(StructuredData::Volume(merger.finish()))
}

/// Where an `ImageData`'s points lie.
#[derive(Clone, Copy)]
struct ImagePlacement {
    origin: DVec3,
    spacing: DVec3,
    direction: DMat3,
}

impl ImagePlacement {
    fn of(img: Node, path: &Path) -> Result<ImagePlacement> {
        let origin = numbers::<3>(img, "Origin", path, "ImageData")?.unwrap_or([0.0; 3]);
        let spacing = numbers::<3>(img, "Spacing", path, "ImageData")?.unwrap_or([1.0; 3]);
        let direction = match numbers::<9>(img, "Direction", path, "ImageData")? {
            None => DMat3::IDENTITY,
            Some(d) => DMat3::from_cols_array(&d).transpose(), // row-major in the file
        };
        Ok(ImagePlacement {
            origin: DVec3::from_array(origin),
            spacing: DVec3::from_array(spacing),
            direction,
        })
    }

    /// Point `(i, j, k)` of the extent (absolute indices).
    fn point(&self, i: i64, j: i64, k: i64) -> [f64; 3] {
        let ijk = DVec3::new(i as f64, j as f64, k as f64);
        (self.origin + self.direction * (self.spacing * ijk)).to_array()
    }
}

/// Bytes charged per point (position, a point-data map entry while merging) and per
/// hexahedron (kind, offset, 8 ids) before a piece is built.
const POINT_BYTES: u128 = 24 + 24;
const HEX_BYTES: u128 = 2 + 8 + 8 * 4;

struct PieceReader<'c, 'a> {
    ctx: &'c Ctx<'a>,
    kind: StructuredKind,
    whole: [i64; 6],
    placement: Option<ImagePlacement>,
}

impl PieceReader<'_, '_> {
    fn err(&self, loc: &str, m: String) -> Error {
        Error::parse(self.ctx.path, Location::Element(loc.to_string()), m)
    }

    fn read(&self, piece: Node, p: usize) -> Result<RawMesh> {
        let path = self.ctx.path;
        let ploc = format!("Piece {p}");
        let e = extent(piece, "Extent", path, &ploc)?;
        let w = self.whole;
        if (0..3).any(|a| e[2 * a] < w[2 * a] || e[2 * a + 1] > w[2 * a + 1]) {
            return Err(self.err(
                &ploc,
                format!("Extent {e:?} is not inside WholeExtent {w:?}"),
            ));
        }
        let d = ext_dims(&e);
        // Counts in u128: three axes of up to 2^32 points each cannot overflow it.
        let n_points = d.iter().map(|&n| n as u128).product::<u128>();
        let n_cells = d.iter().map(|&n| n as u128 - 1).product::<u128>();
        crate::base::budget::check(
            || {
                format!(
                    "{}: {ploc}: Extent of {}x{}x{} points ({n_points} points, {n_cells} hexahedra)",
                    show_path(path),
                    d[0],
                    d[1],
                    d[2]
                )
            },
            n_points * POINT_BYTES + n_cells * HEX_BYTES,
        )?;
        if n_points > u32::MAX as u128 {
            return Err(self.err(
                &ploc,
                format!("{n_points} points: vertex ids must fit in 32 bits"),
            ));
        }
        let (n_points, n_cells) = (n_points as usize, n_cells as usize);
        let mut mesh = RawMesh {
            points: self.points(piece, p, &e, n_points)?,
            cells: hexahedra(d),
            ..RawMesh::default()
        };
        mesh.point_fields = read_fields(self.ctx, piece, p, "PointData", n_points)?;
        mesh.cell_fields = read_fields(self.ctx, piece, p, "CellData", n_cells)?;
        mesh.active_scalars = declared_active(piece, "PointData", "CellData", &mesh);
        super::ghosts::hide_cells_of_hidden_points(&mut mesh);
        super::ghosts::drop_ghosts(&mut mesh);
        super::settle_active_scalars(&mut mesh);
        Ok(mesh)
    }

    /// The piece's points, x fastest.
    fn points(&self, piece: Node, p: usize, e: &[i64; 6], n: usize) -> Result<Vec<[f64; 3]>> {
        let d = ext_dims(e);
        match self.kind {
            StructuredKind::Structured => {
                let node = child(piece, "Points")
                    .and_then(|n| arrays(n).next())
                    .ok_or_else(|| {
                        self.err(&format!("Piece {p}"), "no <Points> DataArray".into())
                    })?;
                let loc = array_loc(p, "Points", node);
                let nc = count_attr(self.ctx, node, &loc, "NumberOfComponents", Some(1))?;
                if nc != 3 {
                    return Err(self.err(&loc, format!("NumberOfComponents is {nc}, expected 3")));
                }
                let v = read_points(self.ctx, node, &loc, n)?;
                Ok(super::triples(&v))
            }
            StructuredKind::Rectilinear => {
                let coords = child(piece, "Coordinates").ok_or_else(|| {
                    self.err(&format!("Piece {p}"), "no <Coordinates> element".into())
                })?;
                let nodes: Vec<Node> = arrays(coords).collect();
                let [x, y, z] = nodes.as_slice() else {
                    return Err(self.err(
                        &format!("Piece {p} / Coordinates"),
                        format!(
                            "{} DataArrays, expected 3 (the x, y and z coordinates)",
                            nodes.len()
                        ),
                    ));
                };
                let mut axes = Vec::with_capacity(3);
                for (a, node) in [x, y, z].into_iter().enumerate() {
                    let loc = array_loc(p, "Coordinates", *node);
                    let desc = format!(
                        "{} (the points of Extent {}..{} along {})",
                        d[a],
                        e[2 * a],
                        e[2 * a + 1],
                        ["x", "y", "z"][a]
                    );
                    axes.push(read_f64(
                        self.ctx,
                        *node,
                        &loc,
                        &Expect {
                            counts: &[d[a]],
                            desc: &desc,
                        },
                    )?);
                }
                let mut pts = Vec::with_capacity(n);
                for &zk in &axes[2] {
                    for &yj in &axes[1] {
                        pts.extend(axes[0].iter().map(|&xi| [xi, yj, zk]));
                    }
                }
                Ok(pts)
            }
            StructuredKind::Image => {
                let Some(pl) = self.placement else {
                    return Ok(Vec::new());
                };
                let mut pts = Vec::with_capacity(n);
                for k in e[4]..=e[5] {
                    for j in e[2]..=e[3] {
                        pts.extend((e[0]..=e[1]).map(|i| pl.point(i, j, k)));
                    }
                }
                Ok(pts)
            }
        }
    }
}

/// The hexahedra of a block of `d` points (every `d[a] >= 2`), in VTK's cell order (x
/// fastest) and node order.
fn hexahedra(d: [usize; 3]) -> Cells {
    let mut cells = Cells::default();
    let id = |i: usize, j: usize, k: usize| (i + d[0] * (j + d[1] * k)) as u32;
    for k in 0..d[2] - 1 {
        for j in 0..d[1] - 1 {
            for i in 0..d[0] - 1 {
                let ids = [
                    id(i, j, k),
                    id(i + 1, j, k),
                    id(i + 1, j + 1, k),
                    id(i, j + 1, k),
                    id(i, j, k + 1),
                    id(i + 1, j, k + 1),
                    id(i + 1, j + 1, k + 1),
                    id(i, j + 1, k + 1),
                ];
                cells.push(CellKind::Vtk(HEXAHEDRON), &ids);
            }
        }
    }
    cells
}
