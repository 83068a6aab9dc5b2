//! VTK XML UnstructuredGrid (`.vtu`) reader and writer.
//!
//! Reads what ParaView, VTK and meshio write: `VTKFile type="UnstructuredGrid"` of any
//! `version`, `byte_order` LittleEndian or BigEndian, `header_type` UInt32 (default) or UInt64,
//! no compressor or any of VTK's three (`vtkZLibDataCompressor`, `vtkLZ4DataCompressor`,
//! `vtkLZMADataCompressor`; see `io::vtu_data`), one or more `Piece`s (merged as the
//! pieces of a `.pvtu` are: exactly equal points welded, see [`super::collection`]),
//! DataArrays in `ascii`, `binary` (base64; header and data encoded as one stream or as two)
//! and `appended` format (raw or base64 `AppendedData`). Every VTK cell type is read into
//! the general cell list (`types`, `offsets`, `connectivity`; polyhedra with
//! `faces`/`faceoffsets` or VTK 9.4's `face_connectivity`, `face_offsets`,
//! `polyhedron_to_faces`, `polyhedron_offsets`); 3-D cells are split into tetrahedra when the mesh is built, 0-, 1-
//! and 2-D cells are skipped and counted. `PointData` and `CellData` arrays of any numeric type
//! become fields (`f64`); arrays of other types (String, Bit) are skipped. Unnamed arrays are
//! named `unnamed<k>`. With several pieces, only fields present in every piece with the same
//! number of components are kept. Ghost cells (`vtkGhostType`) are dropped, in every piece
//! ([`super::ghosts`]).

use std::path::Path;

use roxmltree::Node;

use super::binary;
use super::vtu_data::{array_type, read_f64, read_i64, read_i64_any, Ctx, Expect};
use super::{mul, RawField, RawMesh};
use crate::{Error, Location, Result};

pub use super::vtu_write::{
    to_vtu_bytes, to_vtu_bytes_with, write_vtu, VtuEncoding, VtuWriteOptions,
};

/// Reads a `.vtu` file. See [`parse_vtu`].
pub fn read_vtu(path: &Path) -> Result<RawMesh> {
    let bytes = binary::read_input(path, &super::sniff::VTK_XML)?;
    parse_vtu(&bytes, path)
}

/// Parses the bytes of a `.vtu` file; `path` is only used in error messages.
pub fn parse_vtu(bytes: &[u8], path: &Path) -> Result<RawMesh> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(Error::parse(path, Location::None, "empty file"));
    }
    let (head, appended) = super::xml::split_appended(bytes, path)?;
    let doc = super::xml::parse(&head, path)?;
    let root = doc.root_element();
    let el = |s: &str| Location::Element(s.to_string());
    let vtk_err = |m: String| Error::parse(path, el("VTKFile"), m);
    if root.tag_name().name() != "VTKFile" {
        return Err(Error::parse(
            path,
            el(root.tag_name().name()),
            format!(
                "the root element is <{}>, expected <VTKFile>",
                root.tag_name().name()
            ),
        ));
    }
    match root.attribute("type") {
        Some("UnstructuredGrid") => {}
        Some(t) => {
            return Err(vtk_err(format!(
                "type is {}; only UnstructuredGrid (.vtu) files are supported",
                crate::base::text::q(t)
            )))
        }
        None => {
            return Err(vtk_err(
                "no type attribute; expected type=\"UnstructuredGrid\"".into(),
            ))
        }
    }
    let ctx = Ctx::from_root(path, root, appended, bytes.len())?;
    let grid = child(root, "UnstructuredGrid")
        .ok_or_else(|| vtk_err("no <UnstructuredGrid> element".into()))?;
    let pieces: Vec<Node> = grid
        .children()
        .filter(|n| n.has_tag_name("Piece"))
        .collect();
    if let [one] = pieces.as_slice() {
        let mut m = read_piece(&ctx, *one, 0)?;
        super::ghosts::drop_ghosts(&mut m);
        super::settle_active_scalars(&mut m);
        return Ok(m);
    }
    // Several pieces: merged like the pieces of a `.pvtu` (ghosts dropped, equal points
    // welded).
    let mut merger = super::collection::Merger::default();
    for (p, piece) in pieces.into_iter().enumerate() {
        let mut m = read_piece(&ctx, piece, p)?;
        super::ghosts::drop_ghosts(&mut m);
        merger.add(m, path)?;
    }
    Ok(merger.finish())
}

/// The active scalars `node`'s `point_section` / `cell_section` children declare
/// (`Scalars="name"`), the point data's first, kept only when `mesh` has a field of that
/// name (as VTK, which leaves no active scalars when the name matches no array).
pub(crate) fn declared_active(
    node: Node,
    point_section: &str,
    cell_section: &str,
    mesh: &RawMesh,
) -> Option<String> {
    for (section, fields) in [
        (point_section, &mesh.point_fields),
        (cell_section, &mesh.cell_fields),
    ] {
        let declared = child(node, section).and_then(|s| s.attribute("Scalars"));
        if let Some(name) = declared.filter(|n| fields.iter().any(|f| f.name == *n)) {
            return Some(name.to_string());
        }
    }
    None
}

pub(crate) fn child<'a, 'i>(n: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(name))
}

pub(crate) fn arrays<'a, 'i>(n: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children().filter(|c| c.has_tag_name("DataArray"))
}

pub(crate) fn array_loc(piece: usize, section: &str, node: Node) -> String {
    match node.attribute("Name") {
        Some(name) => format!(
            "Piece {piece} / {section} / DataArray {}",
            crate::base::text::q(name)
        ),
        None => format!("Piece {piece} / {section} / DataArray"),
    }
}

pub(crate) fn count_attr(
    ctx: &Ctx,
    node: Node,
    loc: &str,
    name: &str,
    default: Option<usize>,
) -> Result<usize> {
    match (node.attribute(name), default) {
        (None, Some(d)) => Ok(d),
        (v, _) => v.and_then(|s| s.trim().parse().ok()).ok_or_else(|| {
            Error::parse(
                ctx.path,
                Location::Element(loc.to_string()),
                format!(
                    "{name} is {}, expected a non-negative integer",
                    v.map_or("missing".to_string(), crate::base::text::q)
                ),
            )
        }),
    }
}

fn read_piece(ctx: &Ctx, piece: Node, p: usize) -> Result<RawMesh> {
    let ploc = format!("Piece {p}");
    let perr = |loc: &str, m: String| Error::parse(ctx.path, Location::Element(loc.to_string()), m);
    let n_points = count_attr(ctx, piece, &ploc, "NumberOfPoints", None)?;
    let n_cells = count_attr(ctx, piece, &ploc, "NumberOfCells", None)?;
    let mut mesh = RawMesh::default();

    let pts = child(piece, "Points").and_then(|n| arrays(n).next());
    match pts {
        None if n_points > 0 => return Err(perr(&ploc, "no <Points> DataArray".into())),
        None => {}
        Some(node) => {
            let loc = array_loc(p, "Points", node);
            let nc = count_attr(ctx, node, &loc, "NumberOfComponents", Some(1))?;
            if nc != 3 {
                return Err(perr(
                    &loc,
                    format!("NumberOfComponents is {nc}, expected 3"),
                ));
            }
            let v = super::vtu_data::read_points(ctx, node, &loc, n_points)?;
            mesh.points = super::triples(&v);
        }
    }

    let mut kept = None;
    if n_cells > 0 {
        let cells =
            child(piece, "Cells").ok_or_else(|| perr(&ploc, "no <Cells> element".into()))?;
        let named = |name: &str| {
            arrays(cells)
                .find(|a| a.attribute("Name") == Some(name))
                .ok_or_else(|| perr(&format!("{ploc} / Cells"), format!("no DataArray {name:?}")))
        };
        let node = named("types")?;
        let loc = array_loc(p, "Cells", node);
        let desc = format!("{n_cells} (NumberOfCells)");
        let types = read_i64(
            ctx,
            node,
            &loc,
            &Expect {
                counts: &[n_cells],
                desc: &desc,
            },
        )?;
        let types_loc = loc;

        let node = named("offsets")?;
        let loc = array_loc(p, "Cells", node);
        let offsets = super::vtu_data::read_offsets(ctx, node, &loc, n_cells, "NumberOfCells")?;
        super::check_cell_sizes(&types, &offsets).map_err(|e| {
            perr(
                if e.array == super::CellArray::Types {
                    &types_loc
                } else {
                    &loc
                },
                e.message,
            )
        })?;
        let total = offsets.last().copied().unwrap_or(0);
        let n_conn = usize::try_from(total).map_err(|_| {
            perr(
                &loc,
                format!("the last offset is {total}, not a connectivity size"),
            )
        })?;

        let node = named("connectivity")?;
        let conn_loc = array_loc(p, "Cells", node);
        let desc = format!("{n_conn} (the last offset)");
        let conn = read_i64(
            ctx,
            node,
            &conn_loc,
            &Expect {
                counts: &[n_conn],
                desc: &desc,
            },
        )?;
        let poly = if types.contains(&(crate::mesh::cells::vtk::POLYHEDRON as i64)) {
            Some(polyhedron_faces(ctx, cells, p, n_cells)?)
        } else {
            None
        };
        let c =
            super::vtk_cells(&types, &offsets, &conn, poly.as_ref(), n_points, 0).map_err(|e| {
                let at = match e.array {
                    super::CellArray::Types => &types_loc,
                    super::CellArray::Offsets => &loc,
                    super::CellArray::Connectivity => &conn_loc,
                };
                perr(at, e.message)
            })?;
        mesh.cells = c.cells;
        mesh.skipped = c.skipped;
        kept = c.kept;
    }

    mesh.point_fields = read_fields(ctx, piece, p, "PointData", n_points)?;
    mesh.cell_fields = read_fields(ctx, piece, p, "CellData", n_cells)?;
    if let Some(k) = &kept {
        for f in mesh.cell_fields.iter_mut() {
            f.values = super::keep_cells(&f.values, f.components, k);
        }
    }
    mesh.active_scalars = declared_active(piece, "PointData", "CellData", &mesh);
    Ok(mesh)
}

pub(crate) fn read_fields(
    ctx: &Ctx,
    piece: Node,
    p: usize,
    section: &str,
    n: usize,
) -> Result<Vec<RawField>> {
    let mut fields = Vec::new();
    let Some(sec) = child(piece, section) else {
        return Ok(fields);
    };
    for (k, node) in arrays(sec).enumerate() {
        if array_type(node).is_none() {
            continue;
        }
        let loc = array_loc(p, section, node);
        let nc = count_attr(ctx, node, &loc, "NumberOfComponents", Some(1))?;
        if nc == 0 {
            return Err(Error::parse(
                ctx.path,
                Location::Element(loc),
                "NumberOfComponents is 0",
            ));
        }
        let what = if section == "PointData" {
            "NumberOfPoints"
        } else {
            "NumberOfCells"
        };
        let count = mul(n, nc, what)
            .map_err(|m| Error::parse(ctx.path, Location::Element(loc.clone()), m))?;
        let desc = format!("{count} ({what} {n} × {nc} components)");
        let values = read_f64(
            ctx,
            node,
            &loc,
            &Expect {
                counts: &[count],
                desc: &desc,
            },
        )?;
        let name = node
            .attribute("Name")
            .map_or_else(|| format!("unnamed{k}"), str::to_string);
        fields.push(RawField {
            name,
            components: nc,
            values,
        });
    }
    Ok(fields)
}

/// The polyhedron face streams of a piece's cells, from VTK's `faces` + `faceoffsets`
/// (before VTK 9.4: per cell, the end of its stream in `faces`, −1 for other cells) or
/// `face_connectivity` + `face_offsets` + `polyhedron_to_faces` + `polyhedron_offsets` (VTK
/// 9.4 and later). The 9.4 arrays share faces between cells, so the streams can be far longer
/// than the file: their total length is computed and charged to the memory budget before
/// any stream is built.
fn polyhedron_faces(ctx: &Ctx, cells: Node, p: usize, n_cells: usize) -> Result<super::PolyFaces> {
    let find = |name: &str| arrays(cells).find(|a| a.attribute("Name") == Some(name));
    let whole = |node: Node, what: &str| -> Result<Vec<i64>> {
        let loc = array_loc(p, "Cells", node);
        // Any length: checked against the other arrays below.
        read_i64_any(ctx, node, &loc, what)
    };
    let err =
        |m: String| Error::parse(ctx.path, Location::Element(format!("Piece {p} / Cells")), m);
    if let (Some(f), Some(o)) = (find("faces"), find("faceoffsets")) {
        let faces = whole(f, "faces")?;
        let offs = whole(o, "faceoffsets")?;
        if offs.len() != n_cells {
            return Err(err(format!(
                "{} faceoffsets for {n_cells} cells",
                offs.len()
            )));
        }
        // The streams are consecutive, disjoint ranges of `faces`: at most its length.
        charge_streams(ctx, p, n_cells, faces.len() as u128)?;
        let mut out = vec![Vec::new(); n_cells];
        let mut start = 0usize;
        for (c, &e) in offs.iter().enumerate() {
            if e < 0 {
                continue;
            }
            let e = usize::try_from(e)
                .ok()
                .filter(|&e| e >= start && e <= faces.len());
            let Some(e) = e else {
                return Err(err(format!(
                    "cell {c}: faceoffset does not fit the {} faces values",
                    faces.len()
                )));
            };
            out[c] = faces[start..e].to_vec();
            start = e;
        }
        return Ok(out);
    }
    let (Some(fc), Some(fo), Some(pf), Some(po)) = (
        find("face_connectivity"),
        find("face_offsets"),
        find("polyhedron_to_faces"),
        find("polyhedron_offsets"),
    ) else {
        return Err(err("polyhedra need faces + faceoffsets (or face_connectivity, face_offsets, polyhedron_to_faces and polyhedron_offsets)".into()));
    };
    let tables = FaceTables::new(
        whole(fc, "face_connectivity")?,
        whole(fo, "face_offsets")?,
        whole(pf, "polyhedron_to_faces")?,
        whole(po, "polyhedron_offsets")?,
    )
    .map_err(err)?;
    // Every range checked and the expanded length summed before anything is built.
    let mut total = 0u128;
    for c in 0..n_cells {
        total += tables.stream_len(c).map_err(err)?;
    }
    charge_streams(ctx, p, n_cells, total)?;
    let mut out = vec![Vec::new(); n_cells];
    for (c, slot) in out.iter_mut().enumerate() {
        let faces = tables.cell_faces(c).map_err(err)?;
        if faces.is_empty() {
            continue;
        }
        slot.push(faces.len() as i64);
        for &f in faces {
            let ids = tables.face(f);
            slot.push(ids.len() as i64);
            slot.extend_from_slice(ids);
        }
    }
    Ok(out)
}

/// Bytes per value of an expanded face stream: the `i64` read here and the `u32` the cell
/// list keeps of it.
const STREAM_VALUE_BYTES: u128 = 8 + 4;

/// Charge `values` face-stream values (and one empty stream per cell) to the memory budget.
fn charge_streams(ctx: &Ctx, p: usize, n_cells: usize, values: u128) -> Result<()> {
    crate::base::budget::check(
        || {
            format!(
                "{}: Piece {p} / Cells: the polyhedron face streams ({values} values)",
                crate::base::text::show_path(ctx.path)
            )
        },
        values * STREAM_VALUE_BYTES + n_cells as u128 * 24,
    )
}

/// VTK 9.4's polyhedron arrays: faces (`face_connectivity` cut by `face_offsets`) and, per
/// cell, the faces it is made of (`polyhedron_to_faces` cut by `polyhedron_offsets`). Offsets
/// may come with a leading 0 (one more than the items) or without. Every face number of
/// `polyhedron_to_faces` must name a face.
struct FaceTables {
    face_connectivity: Vec<i64>,
    face_offsets: Vec<i64>,
    polyhedron_to_faces: Vec<i64>,
    polyhedron_offsets: Vec<i64>,
    /// `stream_prefix[j]`: the stream values that faces `polyhedron_to_faces[..j]` expand to
    /// (each face its size and its ids), so that a cell's stream length costs no loop.
    stream_prefix: Vec<u128>,
}

impl FaceTables {
    /// The tables, with every face number of `polyhedron_to_faces` checked.
    fn new(
        face_connectivity: Vec<i64>,
        face_offsets: Vec<i64>,
        polyhedron_to_faces: Vec<i64>,
        polyhedron_offsets: Vec<i64>,
    ) -> std::result::Result<FaceTables, String> {
        let mut stream_prefix = Vec::with_capacity(polyhedron_to_faces.len() + 1);
        let mut sum = 0u128;
        stream_prefix.push(sum);
        for (j, &f) in polyhedron_to_faces.iter().enumerate() {
            let len = usize::try_from(f)
                .ok()
                .and_then(|f| Self::span(&face_offsets, f))
                .filter(|&(_, y)| y <= face_connectivity.len())
                .map(|(x, y)| y - x)
                .ok_or_else(|| {
                    format!("polyhedron_to_faces value {j} is face {f}, which does not fit face_offsets")
                })?;
            sum += 1 + len as u128;
            stream_prefix.push(sum);
        }
        Ok(FaceTables {
            face_connectivity,
            face_offsets,
            polyhedron_to_faces,
            polyhedron_offsets,
            stream_prefix,
        })
    }

    /// Item `i`'s range `a..b` of offsets `v` (`None`: no such item, or a decreasing range).
    fn span(v: &[i64], i: usize) -> Option<(usize, usize)> {
        let (a, b) = if v.first() == Some(&0) && v.len() > i + 1 {
            (v[i], v[i + 1])
        } else {
            (if i == 0 { 0 } else { *v.get(i - 1)? }, *v.get(i)?)
        };
        let (a, b) = (usize::try_from(a).ok()?, usize::try_from(b).ok()?);
        (a <= b).then_some((a, b))
    }

    /// The range of `polyhedron_to_faces` holding cell `c`'s faces (empty when the offsets
    /// give it none).
    fn cell_range(&self, c: usize) -> std::result::Result<(usize, usize), String> {
        let Some((a, b)) = Self::span(&self.polyhedron_offsets, c) else {
            return Ok((0, 0));
        };
        if b > self.polyhedron_to_faces.len() {
            return Err(format!(
                "cell {c}: polyhedron_offsets do not fit polyhedron_to_faces"
            ));
        }
        Ok((a, b))
    }

    /// The face numbers of cell `c` (empty when the offsets give it none).
    fn cell_faces(&self, c: usize) -> std::result::Result<&[i64], String> {
        let (a, b) = self.cell_range(c)?;
        Ok(&self.polyhedron_to_faces[a..b])
    }

    /// The vertex ids of face `f`, one of `polyhedron_to_faces` (checked by [`Self::new`]).
    fn face(&self, f: i64) -> &[i64] {
        usize::try_from(f)
            .ok()
            .and_then(|f| Self::span(&self.face_offsets, f))
            .and_then(|(x, y)| self.face_connectivity.get(x..y))
            .unwrap_or(&[])
    }

    /// The length of cell `c`'s face stream `n_faces, (n, ids…)…` (0 for none).
    fn stream_len(&self, c: usize) -> std::result::Result<u128, String> {
        let (a, b) = self.cell_range(c)?;
        if a == b {
            return Ok(0);
        }
        Ok(1 + self.stream_prefix[b] - self.stream_prefix[a])
    }
}
