//! Medit meshes: `.mesh` (ASCII) and `.meshb` (binary), the Gamma Mesh Format of libMeshb
//! as MMG, Gmsh (`-format mesh`), meshio, FreeFEM and libMeshb write it, with the solution
//! file of the same base name beside it (`.sol` / `.solb`), when there is one.
//!
//! **ASCII** (`.mesh`, `.sol`): whitespace-separated keywords and numbers; a token starting
//! with `#` starts a comment to the end of the line. The file starts with
//! `MeshVersionFormatted` 1–4; keywords are matched without regard to case (and
//! `Hexaedra`, an old spelling, is `Hexahedra`); a count may be on the keyword's line or
//! the next (`Dimension 3` or `Dimension` / `3`). A file is binary when its first 4 bytes
//! are the integer 1 in either byte order, whatever its extension.
//!
//! **Binary** (`.meshb`, `.solb`): the integer 1 (its byte order is the file's), the
//! version, then keywords: a 32-bit code, the byte position of the next keyword and the data.
//! Version 1 stores reals in 32 bits, 2–4 in 64; versions 1–3 store integers and counts in
//! 32 bits, 4 in 64; positions are 32-bit in versions 1–2, 64-bit in 3–4. The dimension
//! and the solution type codes are 32-bit in every version. Every count is checked against
//! the bytes up to the next keyword's position before anything is allocated.
//!
//! **What is read.** `Dimension` must be 3 (a 2-D mesh is refused). `Vertices` (x, y, z,
//! ref) become the points. `Tetrahedra`, `Prisms`, `Pyramids`, `Hexahedra` (vertex ids
//! 1-based, then a ref) become cells in file order; `TetrahedraP2` become 10-node tets.
//! Element refs become the cell field `medit:ref` (the region ids), vertex refs the point
//! field `medit:vertex_ref`.
//! `Edges`, `Triangles`, `Quadrilaterals` and their high-order forms are skipped and
//! counted in [`RawMesh::skipped`]; other high-order volume cells (`HexahedraQ2`,
//! `PrismsP2`, …), `Polyhedra` and custom high-order node orderings are refused. Every
//! other keyword (`Corners`, `RequiredVertices`, `Ridges`, `Normals`, `Tangents`, …) is
//! skipped: by its count in ASCII (a keyword this reader does not know, up to the next one
//! it knows), by the next-keyword position in binary files. The file must end with `End`
//! (so that a file cut at a keyword boundary is not taken for a whole one); what follows
//! `End` is ignored.
//!
//! **Node orders.** Tetrahedra, pyramids (base 1-2-3-4, apex 5) and hexahedra (bottom
//! 1-2-3-4, top 5-6-7-8 above them) are in VTK's order, as Gmsh and meshio write them (and
//! as libMeshb orders the corners of its Q2 hexahedron). Prisms (triangles 1-2-3 and 4-5-6,
//! edges 1-4, 2-5, 3-6) are written by meshio in Gmsh's orientation (1-2-3 counter-clockwise
//! seen from 4-5-6); meshio turns such a prism into the VTK wedge `1 3 2 4 6 5`, and so does
//! this reader, so that these prisms split into positively oriented tets (a prism of the
//! other orientation is the same volume: its tets are re-oriented by the mesh).
//! `TetrahedraP2` has its mid-edge nodes on edges 1-2, 2-3, 3-1, 1-4, 2-4, 3-4, VTK's order,
//! as Gmsh writes it.
//!
//! **Solutions** (`.sol` / `.solb` beside the mesh): each solution of `SolAtVertices`
//! becomes a point field, each solution of `SolAtTetrahedra`, `SolAtPrisms`,
//! `SolAtPyramids` and `SolAtHexahedra` a cell field, with values in the order of the cells
//! of that kind in the mesh file; the `k`-th solutions of these keywords are one field, and
//! cells of a kind without values get NaN. Types 1 (scalar), 2 (vector), 3 (symmetric
//! tensor, as stored: m11 m21 m22 m31 m32 m33) and 4 (matrix) have 1, 3, 6 and 9
//! components. The file names no solution, so fields are named `sol0`, `sol1`, … (point
//! fields first). A count that does not match the mesh is an error naming both files.
//! MMG writes binary solutions with a newline byte after every line, which its
//! next-keyword positions do not count: when no keyword starts at the position given and
//! every line is followed by a newline byte, the lines are read that way.

use std::path::{Path, PathBuf};

use super::binary::{read_companion, read_input};
use super::{CellKind, Cells, RawField, RawMesh};
use crate::base::budget;
use crate::base::text::{q, show_path};
use crate::mesh::cells::vtk;
use crate::mesh::raw::Skipped;
use crate::{Error, Location, Result};

/// Reads a Medit mesh and the solution file beside it, if any ([`solution_file`]). See the
/// module documentation for what is read.
pub fn read_medit(path: &Path) -> Result<RawMesh> {
    let bytes = read_input(path, &super::sniff::MEDIT)?;
    match solution_file(path) {
        None => parse_medit(&bytes, path),
        Some(sol) => {
            let sol_bytes = read_companion(&sol)?;
            parse_medit_with_sol(
                &bytes,
                path,
                Some(SolInput {
                    bytes: &sol_bytes,
                    path: &sol,
                }),
            )
        }
    }
}

/// The solution file read with the mesh at `path` (`.sol` or `.solb` of the same base
/// name), when one exists.
pub fn solution_file(path: &Path) -> Option<PathBuf> {
    ["sol", "solb"]
        .iter()
        .map(|e| path.with_extension(e))
        .find(|p| p.is_file())
}

/// The bytes of a solution file and its path (for messages).
#[derive(Debug, Clone, Copy)]
pub struct SolInput<'a> {
    /// The whole file.
    pub bytes: &'a [u8],
    /// Its path, only used in messages.
    pub path: &'a Path,
}

/// Parses the bytes of a Medit mesh (ASCII or binary, told apart by the first 4 bytes);
/// `path` is only used in messages (and its extension `.meshb` makes a non-binary start an
/// error).
pub fn parse_medit(bytes: &[u8], path: &Path) -> Result<RawMesh> {
    parse_medit_with_sol(bytes, path, None)
}

/// Parses a Medit mesh and, when given, its solution file (see the module documentation).
pub fn parse_medit_with_sol(
    bytes: &[u8],
    path: &Path,
    sol: Option<SolInput<'_>>,
) -> Result<RawMesh> {
    let data = match open(bytes, path)? {
        Src::Ascii(mut r) => parse_mesh(&mut r)?,
        Src::Bin(mut r) => parse_mesh(&mut r)?,
    };
    let (mut point_fields, mut cell_fields) = (Vec::new(), Vec::new());
    if let Some(s) = sol {
        let blocks = match open(s.bytes, s.path)? {
            Src::Ascii(mut r) => parse_sol(&mut r)?,
            Src::Bin(mut r) => parse_sol(&mut r)?,
        };
        let f = solution_fields(blocks, &data, path, s.path)?;
        point_fields = f.point;
        cell_fields = f.cell;
    }
    point_fields.insert(0, ref_field(VERTEX_REF, data.point_refs));
    cell_fields.insert(0, ref_field(CELL_REF, data.cell_refs));
    Ok(RawMesh {
        points: data.points,
        cells: data.cells,
        point_fields,
        cell_fields,
        skipped: data.skipped,
        time_step: None,
        active_scalars: None,
    })
}

/// The cell field of the element refs.
pub const CELL_REF: &str = "medit:ref";
/// The point field of the vertex refs.
pub const VERTEX_REF: &str = "medit:vertex_ref";

fn ref_field(name: &str, values: Vec<f64>) -> RawField {
    RawField {
        name: name.into(),
        components: 1,
        values,
    }
}

// ---------------------------------------------------------------------------------------
// Keywords

/// The volume cells read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Vol {
    Tet,
    Prism,
    Pyramid,
    Hex,
    Tet10,
}

impl Vol {
    const ALL: [Vol; 5] = [Vol::Tet, Vol::Prism, Vol::Pyramid, Vol::Hex, Vol::Tet10];

    fn nodes(self) -> usize {
        match self {
            Vol::Tet => 4,
            Vol::Prism => 6,
            Vol::Pyramid => 5,
            Vol::Hex => 8,
            Vol::Tet10 => 10,
        }
    }
    /// Medit's node order to VTK's (and back: the map is its own inverse): prisms have
    /// their triangles' orientation reversed, the other cells are in VTK's order.
    fn reorder(self, ids: &mut [u32]) {
        if self == Vol::Prism && ids.len() == 6 {
            ids.swap(1, 2);
            ids.swap(4, 5);
        }
    }
    /// The VTK cell type.
    fn vtk(self) -> u8 {
        match self {
            Vol::Tet => vtk::TETRA,
            Vol::Prism => vtk::WEDGE,
            Vol::Pyramid => vtk::PYRAMID,
            Vol::Hex => vtk::HEXAHEDRON,
            Vol::Tet10 => vtk::QUADRATIC_TETRA,
        }
    }
    fn slot(self) -> usize {
        self as usize
    }
    fn noun(self) -> &'static str {
        match self {
            Vol::Tet => "tetrahedron",
            Vol::Prism => "prism",
            Vol::Pyramid => "pyramid",
            Vol::Hex => "hexahedron",
            Vol::Tet10 => "P2 tetrahedron",
        }
    }
    fn plural(self) -> &'static str {
        match self {
            Vol::Tet => "tetrahedra",
            Vol::Prism => "prisms",
            Vol::Pyramid => "pyramids",
            Vol::Hex => "hexahedra",
            Vol::Tet10 => "P2 tetrahedra",
        }
    }
}

/// What a solution keyword gives values for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum On {
    Vertices,
    Cells(Vol),
}

/// What the reader does with a keyword.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Version,
    Dimension,
    Vertices,
    End,
    Volume(Vol),
    /// Volume cells that are not read (high-order, polyhedra).
    Refused,
    /// 0-, 1- or 2-D cells, counted.
    Lower(u8),
    Sol(On),
    /// High-order node orderings: they would change the node order of high-order cells.
    Ordering,
    Skip,
}

/// The data layout of a keyword.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    /// No count: one line of `ints` integers and `reals` reals.
    Info { ints: u16, reals: u16 },
    /// A count, then that many lines of `ints` integers and `reals` reals.
    Lines { ints: u16, reals: u16 },
    /// A count, the number of solution types, the types, then the values.
    Sol,
    /// A count, then that many lines of text (strings of 256 bytes in binary files), each
    /// with `ints` integers after the string.
    Text { ints: u16 },
    /// Anything else (variable-length lines, strings, high-order solutions).
    Other,
}

#[derive(Debug)]
struct Spec {
    /// The binary keyword code (0: known by name only).
    code: i64,
    name: &'static str,
    layout: Layout,
    role: Role,
    /// The layout has `Dimension` reals (here always 3).
    dim: bool,
}

const fn k(code: i64, name: &'static str, layout: Layout, role: Role) -> Spec {
    Spec {
        code,
        name,
        layout,
        role,
        dim: false,
    }
}
const fn kd(code: i64, name: &'static str, layout: Layout, role: Role) -> Spec {
    Spec {
        code,
        name,
        layout,
        role,
        dim: true,
    }
}
const fn li(ints: u16) -> Layout {
    Layout::Lines { ints, reals: 0 }
}
const fn lr(ints: u16, reals: u16) -> Layout {
    Layout::Lines { ints, reals }
}
const SOL: Layout = Layout::Sol;
const OTHER: Layout = Layout::Other;
const SKIP: Role = Role::Skip;
const fn info(ints: u16, reals: u16) -> Layout {
    Layout::Info { ints, reals }
}

/// The keywords of the Gamma Mesh Format (libMeshb 7) with their codes and line layouts.
const SPECS: &[Spec] = &[
    k(1, "MeshVersionFormatted", info(1, 0), Role::Version),
    k(3, "Dimension", info(1, 0), Role::Dimension),
    kd(4, "Vertices", lr(1, 3), Role::Vertices),
    k(5, "Edges", li(3), Role::Lower(1)),
    k(6, "Triangles", li(4), Role::Lower(2)),
    k(7, "Quadrilaterals", li(5), Role::Lower(2)),
    k(8, "Tetrahedra", li(5), Role::Volume(Vol::Tet)),
    k(9, "Prisms", li(7), Role::Volume(Vol::Prism)),
    k(10, "Hexahedra", li(9), Role::Volume(Vol::Hex)),
    k(13, "Corners", li(1), SKIP),
    k(14, "Ridges", li(1), SKIP),
    k(15, "RequiredVertices", li(1), SKIP),
    k(16, "RequiredEdges", li(1), SKIP),
    k(17, "RequiredTriangles", li(1), SKIP),
    k(18, "RequiredQuadrilaterals", li(1), SKIP),
    k(19, "TangentAtEdgeVertices", li(3), SKIP),
    k(20, "NormalAtVertices", li(2), SKIP),
    k(21, "NormalAtTriangleVertices", li(3), SKIP),
    k(22, "NormalAtQuadrilateralVertices", li(4), SKIP),
    k(23, "AngleOfCornerBound", info(0, 1), SKIP),
    k(24, "TrianglesP2", li(7), Role::Lower(2)),
    k(25, "EdgesP2", li(4), Role::Lower(1)),
    k(26, "SolAtPyramids", SOL, Role::Sol(On::Cells(Vol::Pyramid))),
    k(27, "QuadrilateralsQ2", li(10), Role::Lower(2)),
    k(28, "ISolAtPyramids", li(5), SKIP),
    k(29, "SubDomainFromGeom", li(3), SKIP),
    k(30, "TetrahedraP2", li(11), Role::Volume(Vol::Tet10)),
    k(31, "Fault_NearTri", li(1), SKIP),
    k(32, "Fault_Inter", li(1), SKIP),
    k(33, "HexahedraQ2", li(28), Role::Refused),
    k(34, "ExtraVerticesAtEdges", OTHER, SKIP),
    k(35, "ExtraVerticesAtTriangles", OTHER, SKIP),
    k(36, "ExtraVerticesAtQuadrilaterals", OTHER, SKIP),
    k(37, "ExtraVerticesAtTetrahedra", OTHER, SKIP),
    k(38, "ExtraVerticesAtPrisms", OTHER, SKIP),
    k(39, "ExtraVerticesAtHexahedra", OTHER, SKIP),
    k(40, "VerticesOnGeometricVertices", li(2), SKIP),
    k(41, "VerticesOnGeometricEdges", lr(2, 2), SKIP),
    k(42, "VerticesOnGeometricTriangles", lr(2, 3), SKIP),
    k(43, "VerticesOnGeometricQuadrilaterals", lr(2, 3), SKIP),
    k(44, "EdgesOnGeometricEdges", li(2), SKIP),
    k(45, "Fault_FreeEdge", li(1), SKIP),
    k(46, "Polyhedra", li(33), Role::Refused),
    k(47, "Polygons", info(9, 0), SKIP),
    k(48, "Fault_Overlap", li(1), SKIP),
    k(49, "Pyramids", li(6), Role::Volume(Vol::Pyramid)),
    kd(50, "BoundingBox", info(0, 6), SKIP),
    k(52, "PrivateTable", li(1), SKIP),
    k(53, "Fault_BadShape", li(1), SKIP),
    k(54, "End", info(0, 0), Role::End),
    k(55, "TrianglesOnGeometricTriangles", li(2), SKIP),
    k(56, "TrianglesOnGeometricQuadrilaterals", li(2), SKIP),
    k(57, "QuadrilateralsOnGeometricTriangles", li(2), SKIP),
    k(58, "QuadrilateralsOnGeometricQuadrilaterals", li(2), SKIP),
    kd(59, "Tangents", lr(0, 3), SKIP),
    kd(60, "Normals", lr(0, 3), SKIP),
    k(61, "TangentAtVertices", li(2), SKIP),
    k(62, "SolAtVertices", SOL, Role::Sol(On::Vertices)),
    k(63, "SolAtEdges", SOL, SKIP),
    k(64, "SolAtTriangles", SOL, SKIP),
    k(65, "SolAtQuadrilaterals", SOL, SKIP),
    k(66, "SolAtTetrahedra", SOL, Role::Sol(On::Cells(Vol::Tet))),
    k(67, "SolAtPrisms", SOL, Role::Sol(On::Cells(Vol::Prism))),
    k(68, "SolAtHexahedra", SOL, Role::Sol(On::Cells(Vol::Hex))),
    k(69, "DSolAtVertices", SOL, SKIP),
    k(70, "ISolAtVertices", li(1), SKIP),
    k(71, "ISolAtEdges", li(2), SKIP),
    k(72, "ISolAtTriangles", li(3), SKIP),
    k(73, "ISolAtQuadrilaterals", li(4), SKIP),
    k(74, "ISolAtTetrahedra", li(4), SKIP),
    k(75, "ISolAtPrisms", li(6), SKIP),
    k(76, "ISolAtHexahedra", li(8), SKIP),
    k(77, "Iterations", info(1, 0), SKIP),
    k(78, "Time", info(0, 1), SKIP),
    k(79, "Fault_SmallTri", li(1), SKIP),
    k(80, "CoarseHexahedra", li(1), SKIP),
    k(81, "Comments", Layout::Text { ints: 0 }, SKIP),
    k(82, "PeriodicVertices", li(2), SKIP),
    k(83, "PeriodicEdges", li(2), SKIP),
    k(84, "PeriodicTriangles", li(2), SKIP),
    k(85, "PeriodicQuadrilaterals", li(2), SKIP),
    k(86, "PrismsP2", li(19), Role::Refused),
    k(87, "PyramidsP2", li(15), Role::Refused),
    k(88, "QuadrilateralsQ3", li(17), Role::Lower(2)),
    k(89, "QuadrilateralsQ4", li(26), Role::Lower(2)),
    k(90, "TrianglesP3", li(11), Role::Lower(2)),
    k(91, "TrianglesP4", li(16), Role::Lower(2)),
    k(92, "EdgesP3", li(5), Role::Lower(1)),
    k(93, "EdgesP4", li(6), Role::Lower(1)),
    k(94, "IRefGroups", Layout::Text { ints: 3 }, SKIP),
    k(95, "DRefGroups", li(3), SKIP),
    k(96, "TetrahedraP3", li(21), Role::Refused),
    k(97, "TetrahedraP4", li(36), Role::Refused),
    k(98, "HexahedraQ3", li(65), Role::Refused),
    k(99, "HexahedraQ4", li(126), Role::Refused),
    k(100, "PyramidsP3", li(31), Role::Refused),
    k(101, "PyramidsP4", li(56), Role::Refused),
    k(102, "PrismsP3", li(41), Role::Refused),
    k(103, "PrismsP4", li(76), Role::Refused),
    k(125, "BezierBasis", info(1, 0), SKIP),
    // Known by name only: the node orderings of high-order cells (Bezier indices).
    k(0, "TetrahedraP2Ordering", li(4), Role::Ordering),
    k(0, "EdgesP2Ordering", li(1), SKIP),
    k(0, "TrianglesP2Ordering", li(3), SKIP),
    k(0, "QuadrilateralsQ2Ordering", li(2), SKIP),
];

/// The old spelling of `Hexahedra` (Dobrzynski's MMG files).
const HEXAEDRA: &str = "Hexaedra";

fn spec_by_name(word: &[u8]) -> Option<&'static Spec> {
    if word.eq_ignore_ascii_case(HEXAEDRA.as_bytes()) {
        return SPECS.iter().find(|s| s.code == 10);
    }
    SPECS
        .iter()
        .find(|s| s.name.as_bytes().eq_ignore_ascii_case(word))
}

fn spec_by_code(code: i64) -> Option<&'static Spec> {
    if code == 0 {
        return None;
    }
    SPECS.iter().find(|s| s.code == code)
}

/// A place in a file, for messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Place {
    Line(usize),
    Byte(usize),
}

impl Place {
    fn loc(self) -> Location {
        match self {
            Place::Line(l) => Location::Line(l),
            Place::Byte(b) => Location::Byte(b as u64),
        }
    }
}

/// A keyword as found in the file.
#[derive(Debug, Clone, Copy)]
struct Kw<'a> {
    spec: Option<&'static Spec>,
    /// The word (ASCII) or empty (binary).
    word: &'a [u8],
    /// The code (binary) or 0.
    code: i64,
    place: Place,
    /// Binary: the position of the next keyword (0: none given).
    next: usize,
}

impl Kw<'_> {
    fn name(&self) -> String {
        match self.spec {
            Some(s) => s.name.to_string(),
            None if self.word.is_empty() => format!("keyword code {}", self.code),
            None => q(&String::from_utf8_lossy(self.word)),
        }
    }
}

/// Why a value could not be read.
#[derive(Debug)]
enum Bad {
    /// The data ends (the file, or the keyword's data before the next keyword's position).
    End,
    /// A token that is not a number of the kind expected.
    Token(String),
}

impl Bad {
    fn found(&self, binary: bool) -> String {
        match self {
            Bad::End if binary => "the end of the keyword's data".into(),
            Bad::End => "the end of the file".into(),
            Bad::Token(t) => q(t),
        }
    }
}

type Val<T> = std::result::Result<T, Bad>;

/// What the parsing needs of a file: ASCII and binary files give the same things.
trait Gmf<'a> {
    fn path(&self) -> &'a Path;
    fn binary(&self) -> bool;
    /// The next keyword; `None` at the end of the file.
    fn keyword(&mut self) -> Result<Option<Kw<'a>>>;
    /// The place of the last value read (or where the read failed).
    fn place(&self) -> Place;
    /// An integer of the file's size (vertex ids, refs).
    fn int(&mut self) -> Val<i64>;
    /// A real of the file's size.
    fn real(&mut self) -> Val<f64>;
    /// A count of lines (the integer size of the file).
    fn count_word(&mut self) -> Val<i64>;
    /// A 32-bit integer (dimension, solution types).
    fn word(&mut self) -> Val<i64>;
    /// Whether `n` lines of `ints` integers, `reals` reals and `words` 32-bit words fit in
    /// what is left of the keyword's data, and how many bytes are left.
    fn fits(&self, n: u128, ints: u128, reals: u128, words: u128) -> (bool, usize);
    /// Skips `n` values (`ints` integers then `reals` reals per line); ASCII values must be
    /// numbers.
    fn skip_values(&mut self, n: u128, ints: u128, reals: u128) -> Val<()>;
    /// Skips `n` lines of text (ASCII: the rest of the current line, then `n` lines) or
    /// strings of 256 bytes followed by `ints` integers (binary).
    fn skip_text(&mut self, n: usize, ints: u16) -> Val<()>;
    /// Whether the keyword's data can be skipped without reading it (a binary next-keyword
    /// position).
    fn can_jump(&self, kw: &Kw<'a>) -> bool;
    /// Skips a keyword whose layout is not known: to the next known keyword (ASCII) or to
    /// the next keyword's position (binary).
    fn skip_unknown(&mut self, kw: &Kw<'a>) -> Result<()>;
    /// Done with the keyword's data: a binary file moves to the next keyword's position.
    fn finish(&mut self, kw: &Kw<'a>) -> Result<()>;
    /// Binary files: whether a solution keyword of `count` lines of `reals` reals, whose
    /// data starts here, is laid out as MMG writes it: a newline byte after every line, which
    /// its next-keyword position does not count (so no keyword starts there). Then `kw`'s
    /// next position is moved past the newlines.
    fn mmg_lines(&mut self, _kw: &mut Kw<'a>, _count: usize, _reals: usize) -> bool {
        false
    }
    /// Skips the newline byte after a line of MMG's binary solutions.
    fn newline(&mut self) -> Val<()> {
        Ok(())
    }
}

fn err_at(path: &Path, place: Place, msg: impl Into<String>) -> Error {
    Error::parse(path, place.loc(), msg)
}

/// The error for a value that could not be read: `ctx` names the keyword and the line.
fn bad<'a, R: Gmf<'a>>(r: &R, ctx: &str, what: &str, b: Bad) -> Error {
    err_at(
        r.path(),
        r.place(),
        format!("{ctx}: expected {what}, found {}", b.found(r.binary())),
    )
}

// ---------------------------------------------------------------------------------------
// ASCII files

struct Ascii<'a> {
    b: &'a [u8],
    pos: usize,
    line: usize,
    tok_line: usize,
    /// No keyword has been read yet.
    first: bool,
    path: &'a Path,
}

impl<'a> Ascii<'a> {
    fn skip_ws(&mut self) {
        while let Some(&c) = self.b.get(self.pos) {
            match c {
                b'\n' => {
                    self.line += 1;
                    self.pos += 1;
                }
                b'#' => {
                    // A comment: to the end of the line (the line break is read above).
                    let rest = self.b.get(self.pos..).unwrap_or(&[]);
                    self.pos += rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len());
                }
                c if c.is_ascii_whitespace() => self.pos += 1,
                _ => break,
            }
        }
    }

    fn tok(&mut self) -> Option<&'a [u8]> {
        self.skip_ws();
        self.tok_line = self.line;
        let start = self.pos;
        while self
            .b
            .get(self.pos)
            .is_some_and(|c| !c.is_ascii_whitespace())
        {
            self.pos += 1;
        }
        (self.pos > start).then(|| self.b.get(start..self.pos).unwrap_or(&[]))
    }

    fn num<T: std::str::FromStr>(&mut self) -> Val<T> {
        let t = self.tok().ok_or(Bad::End)?;
        std::str::from_utf8(t)
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| Bad::Token(String::from_utf8_lossy(t).into_owned()))
    }
}

/// A real as written in a text file, also with a Fortran exponent (`1.5D+03`).
fn parse_real(t: &[u8]) -> Option<f64> {
    let s = std::str::from_utf8(t).ok()?;
    s.parse().ok().or_else(|| {
        s.contains(['d', 'D'])
            .then(|| s.replace(['d', 'D'], "e").parse().ok())
            .flatten()
    })
}

impl<'a> Gmf<'a> for Ascii<'a> {
    fn path(&self) -> &'a Path {
        self.path
    }
    fn binary(&self) -> bool {
        false
    }
    fn keyword(&mut self) -> Result<Option<Kw<'a>>> {
        let first = std::mem::replace(&mut self.first, false);
        let Some(t) = self.tok() else {
            if first {
                return Err(err_at(self.path, Place::Line(self.line), "empty file"));
            }
            return Ok(None);
        };
        let place = Place::Line(self.tok_line);
        if first && spec_by_name(t).is_none_or(|s| s.role != Role::Version) {
            return Err(err_at(
                self.path,
                place,
                format!(
                    "not a Medit file: expected MeshVersionFormatted first, found {}",
                    q(&String::from_utf8_lossy(t))
                ),
            ));
        }
        if !t.first().is_some_and(|c| c.is_ascii_alphabetic()) {
            return Err(err_at(
                self.path,
                place,
                format!(
                    "expected a keyword, found {} (is a count too small?)",
                    q(&String::from_utf8_lossy(t))
                ),
            ));
        }
        Ok(Some(Kw {
            spec: spec_by_name(t),
            word: t,
            code: 0,
            place,
            next: 0,
        }))
    }
    fn place(&self) -> Place {
        Place::Line(self.tok_line)
    }
    fn int(&mut self) -> Val<i64> {
        self.num()
    }
    fn real(&mut self) -> Val<f64> {
        let t = self.tok().ok_or(Bad::End)?;
        parse_real(t).ok_or_else(|| Bad::Token(String::from_utf8_lossy(t).into_owned()))
    }
    fn count_word(&mut self) -> Val<i64> {
        self.num()
    }
    fn word(&mut self) -> Val<i64> {
        self.num()
    }
    fn fits(&self, n: u128, ints: u128, reals: u128, words: u128) -> (bool, usize) {
        // Each value takes at least one character and a separator.
        let left = self.b.len().saturating_sub(self.pos);
        let need = n.saturating_mul(ints + reals + words).saturating_mul(2);
        (need <= left as u128 + 1, left)
    }
    fn skip_values(&mut self, n: u128, ints: u128, reals: u128) -> Val<()> {
        for _ in 0..n.saturating_mul(ints + reals) {
            let t = self.tok().ok_or(Bad::End)?;
            if parse_real(t).is_none() {
                return Err(Bad::Token(String::from_utf8_lossy(t).into_owned()));
            }
        }
        Ok(())
    }
    fn skip_text(&mut self, n: usize, _ints: u16) -> Val<()> {
        for _ in 0..=n {
            let rest = self.b.get(self.pos..).unwrap_or(&[]);
            let Some(i) = rest.iter().position(|&c| c == b'\n') else {
                return Err(Bad::End);
            };
            self.pos += i + 1;
            self.line += 1;
        }
        Ok(())
    }
    fn can_jump(&self, _: &Kw<'a>) -> bool {
        false
    }
    fn skip_unknown(&mut self, _: &Kw<'a>) -> Result<()> {
        loop {
            let (pos, line) = (self.pos, self.line);
            let Some(t) = self.tok() else {
                return Ok(());
            };
            if t.first().is_some_and(|c| c.is_ascii_alphabetic()) && spec_by_name(t).is_some() {
                self.pos = pos;
                self.line = line;
                return Ok(());
            }
        }
    }
    fn finish(&mut self, _: &Kw<'a>) -> Result<()> {
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// Binary files

struct Bin<'a> {
    b: &'a [u8],
    pos: usize,
    /// Where the last value read started.
    last: usize,
    /// The end of the current keyword's data.
    limit: usize,
    big: bool,
    ver: i64,
    path: &'a Path,
}

impl<'a> Bin<'a> {
    fn int_size(&self) -> usize {
        if self.ver >= 4 {
            8
        } else {
            4
        }
    }
    fn real_size(&self) -> usize {
        if self.ver == 1 {
            4
        } else {
            8
        }
    }
    fn pos_size(&self) -> usize {
        if self.ver >= 3 {
            8
        } else {
            4
        }
    }
    fn take(&mut self, n: usize) -> Val<&'a [u8]> {
        self.last = self.pos;
        let end = self.pos.checked_add(n).filter(|&e| e <= self.limit);
        let b = end.and_then(|e| self.b.get(self.pos..e)).ok_or(Bad::End)?;
        self.pos += n;
        Ok(b)
    }
    fn signed(&mut self, n: usize) -> Val<i64> {
        let b = self.take(n)?;
        Ok(if n == 8 {
            let a: [u8; 8] = b.try_into().unwrap_or([0; 8]);
            if self.big {
                i64::from_be_bytes(a)
            } else {
                i64::from_le_bytes(a)
            }
        } else {
            let a: [u8; 4] = b.try_into().unwrap_or([0; 4]);
            i64::from(if self.big {
                i32::from_be_bytes(a)
            } else {
                i32::from_le_bytes(a)
            })
        })
    }
}

impl<'a> Gmf<'a> for Bin<'a> {
    fn path(&self) -> &'a Path {
        self.path
    }
    fn binary(&self) -> bool {
        true
    }
    fn keyword(&mut self) -> Result<Option<Kw<'a>>> {
        self.limit = self.b.len();
        if self.pos >= self.b.len() {
            self.last = self.b.len();
            return Ok(None);
        }
        let at = self.pos;
        let left = self.b.len() - at;
        let code = self.signed(4).map_err(|_| {
            err_at(
                self.path,
                Place::Byte(at),
                format!("{left} stray bytes where a keyword code (4 bytes) was expected"),
            )
        })?;
        let spec = spec_by_code(code);
        let mut kw = Kw {
            spec,
            word: &[],
            code,
            place: Place::Byte(at),
            next: 0,
        };
        if spec.is_some_and(|s| s.role == Role::End) {
            // The position after End (0) is not needed.
            return Ok(Some(kw));
        }
        let ps = self.pos_size();
        let next = self.signed(ps).map_err(|_| {
            err_at(
                self.path,
                Place::Byte(self.pos),
                format!(
                    "{}: the file ends before the position of the next keyword ({ps} bytes)",
                    kw.name()
                ),
            )
        })?;
        if next != 0 {
            let ok = usize::try_from(next)
                .ok()
                .filter(|&n| n >= self.pos && n <= self.b.len());
            let Some(n) = ok else {
                return Err(err_at(
                    self.path,
                    Place::Byte(self.last),
                    format!(
                        "{}: the next keyword's position {next} is outside {}..={} (from here to the end of the file)",
                        kw.name(),
                        self.pos,
                        self.b.len()
                    ),
                ));
            };
            kw.next = n;
            self.limit = n;
        }
        Ok(Some(kw))
    }
    fn place(&self) -> Place {
        Place::Byte(self.last)
    }
    fn int(&mut self) -> Val<i64> {
        self.signed(self.int_size())
    }
    fn real(&mut self) -> Val<f64> {
        let n = self.real_size();
        let b = self.take(n)?;
        Ok(super::binary::value_f64(
            b,
            if n == 4 {
                super::binary::Scalar::F32
            } else {
                super::binary::Scalar::F64
            },
            self.big,
        ))
    }
    fn count_word(&mut self) -> Val<i64> {
        self.signed(self.int_size())
    }
    fn word(&mut self) -> Val<i64> {
        self.signed(4)
    }
    fn fits(&self, n: u128, ints: u128, reals: u128, words: u128) -> (bool, usize) {
        let left = self.limit.saturating_sub(self.pos);
        let each = ints * self.int_size() as u128 + reals * self.real_size() as u128 + words * 4;
        (n.saturating_mul(each) <= left as u128, left)
    }
    fn skip_values(&mut self, n: u128, ints: u128, reals: u128) -> Val<()> {
        let each = ints * self.int_size() as u128 + reals * self.real_size() as u128;
        let bytes = usize::try_from(n.saturating_mul(each)).map_err(|_| Bad::End)?;
        self.take(bytes).map(|_| ())
    }
    fn skip_text(&mut self, n: usize, ints: u16) -> Val<()> {
        let each = 256 + usize::from(ints) * self.int_size();
        self.take(n.checked_mul(each).ok_or(Bad::End)?).map(|_| ())
    }
    fn can_jump(&self, kw: &Kw<'a>) -> bool {
        kw.next != 0
    }
    fn skip_unknown(&mut self, kw: &Kw<'a>) -> Result<()> {
        if kw.next == 0 {
            return Err(err_at(
                self.path,
                kw.place,
                format!(
                    "{} gives no position of the next keyword (0), so its data cannot be skipped",
                    kw.name()
                ),
            ));
        }
        Ok(())
    }
    fn finish(&mut self, kw: &Kw<'a>) -> Result<()> {
        if kw.next != 0 {
            self.pos = kw.next;
        }
        self.limit = self.b.len();
        Ok(())
    }
    fn mmg_lines(&mut self, kw: &mut Kw<'a>, count: usize, reals: usize) -> bool {
        let line = reals * self.real_size();
        if kw.next == 0 || count == 0 || line == 0 {
            return false;
        }
        // A known keyword at the next position: the file is consistent as it is.
        let code = self
            .b
            .get(kw.next..kw.next + 4)
            .and_then(|c| <[u8; 4]>::try_from(c).ok())
            .map(|c| {
                i64::from(if self.big {
                    i32::from_be_bytes(c)
                } else {
                    i32::from_le_bytes(c)
                })
            });
        if code.and_then(spec_by_code).is_some() {
            return false;
        }
        let step = line + 1;
        let end = count
            .checked_mul(step)
            .and_then(|n| n.checked_add(self.pos))
            .filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return false;
        };
        let start = self.pos;
        if !(0..count).all(|i| self.b.get(start + i * step + line) == Some(&b'\n')) {
            return false;
        }
        kw.next = end;
        self.limit = end;
        true
    }
    fn newline(&mut self) -> Val<()> {
        self.take(1).map(|_| ())
    }
}

// ---------------------------------------------------------------------------------------
// Opening a file

enum Src<'a> {
    Ascii(Ascii<'a>),
    Bin(Bin<'a>),
}

fn open<'a>(bytes: &'a [u8], path: &'a Path) -> Result<Src<'a>> {
    let head: Option<[u8; 4]> = bytes.get(..4).and_then(|h| h.try_into().ok());
    let big = match head {
        Some(h) if i32::from_le_bytes(h) == 1 => Some(false),
        Some(h) if i32::from_be_bytes(h) == 1 => Some(true),
        _ => None,
    };
    let Some(big) = big else {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        if matches!(ext.as_deref(), Some("meshb" | "solb")) {
            return Err(err_at(
                path,
                Place::Byte(0),
                "not a binary Medit file: the first 4 bytes are not the integer 1 in either byte order",
            ));
        }
        return Ok(Src::Ascii(Ascii {
            b: bytes,
            pos: 0,
            line: 1,
            tok_line: 1,
            first: true,
            path,
        }));
    };
    let mut r = Bin {
        b: bytes,
        pos: 4,
        last: 4,
        limit: bytes.len(),
        big,
        ver: 1,
        path,
    };
    let ver = r.signed(4).map_err(|_| {
        err_at(
            path,
            Place::Byte(4),
            "the file ends before the version (4 bytes after the byte-order word)",
        )
    })?;
    if !(1..=4).contains(&ver) {
        return Err(err_at(
            path,
            Place::Byte(4),
            format!("binary version {ver}; expected 1, 2, 3 or 4"),
        ));
    }
    r.ver = ver;
    Ok(Src::Bin(r))
}

// ---------------------------------------------------------------------------------------
// The parts every file starts with, and skipping

/// Reads the keywords common to meshes and solutions: the version and the dimension.
/// Returns true when the keyword was one of them.
fn header<'a, R: Gmf<'a>>(r: &mut R, kw: &Kw<'a>, dim: &mut Option<i64>) -> Result<bool> {
    let Some(spec) = kw.spec else {
        return Ok(false);
    };
    match spec.role {
        Role::Version if !r.binary() => {
            let v = r
                .int()
                .map_err(|b| bad(r, spec.name, "the version (1 to 4)", b))?;
            if !(1..=4).contains(&v) {
                return Err(err_at(
                    r.path(),
                    r.place(),
                    format!("MeshVersionFormatted {v}; expected 1, 2, 3 or 4"),
                ));
            }
            Ok(true)
        }
        Role::Dimension => {
            let d = r
                .word()
                .map_err(|b| bad(r, spec.name, "the dimension (3)", b))?;
            match d {
                3 => {}
                2 => {
                    return Err(err_at(
                        r.path(),
                        r.place(),
                        "Dimension 2: this is a 2-D mesh; only 3-D meshes (Dimension 3) can be rendered",
                    ))
                }
                d => {
                    return Err(err_at(
                        r.path(),
                        r.place(),
                        format!("Dimension {d}; expected 3"),
                    ))
                }
            }
            if dim.is_some() {
                return Err(err_at(r.path(), kw.place, "a second Dimension keyword"));
            }
            *dim = Some(d);
            Ok(true)
        }
        _ => Ok(false),
    }
}

fn need_dim<'a, R: Gmf<'a>>(r: &R, kw: &Kw<'a>, dim: Option<i64>) -> Result<()> {
    match dim {
        Some(_) => Ok(()),
        None => Err(err_at(
            r.path(),
            kw.place,
            format!("{} before Dimension", kw.name()),
        )),
    }
}

/// Reads a line count and checks that `n` lines of the given sizes fit the data left.
fn count<'a, R: Gmf<'a>>(r: &mut R, kw: &Kw<'a>, ints: u16, reals: u16) -> Result<usize> {
    let name = kw.name();
    let v = r
        .count_word()
        .map_err(|b| bad(r, &name, "the number of lines", b))?;
    if v < 0 {
        return Err(err_at(
            r.path(),
            r.place(),
            format!("{name}: the number of lines is {v}"),
        ));
    }
    let (ok, left) = r.fits(v as u128, u128::from(ints), u128::from(reals), 0);
    let n = usize::try_from(v).ok().filter(|_| ok);
    n.ok_or_else(|| {
        err_at(
            r.path(),
            r.place(),
            format!(
                "{name}: {v} lines of {} cannot fit in the {left} bytes left",
                layout_words(ints, reals)
            ),
        )
    })
}

fn plural(n: usize, w: &str) -> String {
    format!("{n} {w}{}", if n == 1 { "" } else { "s" })
}

fn layout_words(ints: u16, reals: u16) -> String {
    let plural = |n: u16, w: &str| plural(usize::from(n), w);
    match (ints, reals) {
        (i, 0) => plural(i, "integer"),
        (0, r) => plural(r, "real"),
        (i, r) => format!("{} and {}", plural(r, "real"), plural(i, "integer")),
    }
}

/// A solution keyword's header: the line count and the number of components of each
/// solution.
struct SolHeader {
    count: usize,
    comps: Vec<usize>,
}

/// The most solutions one keyword may hold (libMeshb's limit).
const MAX_TYPES: i64 = 1000;

fn sol_header<'a, R: Gmf<'a>>(r: &mut R, kw: &Kw<'a>) -> Result<SolHeader> {
    let name = kw.name();
    let n = r
        .count_word()
        .map_err(|b| bad(r, &name, "the number of lines", b))?;
    if n < 0 {
        return Err(err_at(
            r.path(),
            r.place(),
            format!("{name}: the number of lines is {n}"),
        ));
    }
    let nt = r
        .word()
        .map_err(|b| bad(r, &name, "the number of solutions", b))?;
    if !(0..=MAX_TYPES).contains(&nt) || !r.fits(nt as u128, 0, 0, 1).0 {
        return Err(err_at(
            r.path(),
            r.place(),
            format!("{name}: {nt} solutions per line; expected 0 to {MAX_TYPES}, one type each"),
        ));
    }
    let mut comps = Vec::new();
    for i in 0..nt {
        let t = r.word().map_err(|b| {
            bad(
                r,
                &name,
                &format!("the type of solution {} (1 to 4)", i + 1),
                b,
            )
        })?;
        comps.push(match t {
            1 => 1,
            2 => 3,
            3 => 6,
            4 => 9,
            t => {
                return Err(err_at(
                    r.path(),
                    r.place(),
                    format!(
                        "{name}: solution {} has type {t}; expected 1 (scalar), 2 (vector), 3 (symmetric tensor) or 4 (matrix)",
                        i + 1
                    ),
                ))
            }
        });
    }
    let total: usize = comps.iter().sum();
    let (ok, left) = r.fits(n as u128, 0, total as u128, 0);
    let count = usize::try_from(n).ok().filter(|_| ok).ok_or_else(|| {
        err_at(
            r.path(),
            r.place(),
            format!(
                "{name}: {n} lines of {} cannot fit in the {left} bytes left",
                plural(total, "real")
            ),
        )
    })?;
    Ok(SolHeader { count, comps })
}

/// Skips the data of a keyword that is not used.
fn skip_block<'a, R: Gmf<'a>>(r: &mut R, kw: &Kw<'a>, dim: Option<i64>) -> Result<()> {
    if r.can_jump(kw) {
        return Ok(());
    }
    let Some(spec) = kw.spec else {
        return r.skip_unknown(kw);
    };
    if spec.dim {
        need_dim(r, kw, dim)?;
    }
    let name = spec.name;
    match spec.layout {
        Layout::Info { ints, reals } => r
            .skip_values(1, u128::from(ints), u128::from(reals))
            .map_err(|b| bad(r, name, "a number", b)),
        Layout::Lines { ints, reals } => {
            let n = count(r, kw, ints, reals)?;
            r.skip_values(n as u128, u128::from(ints), u128::from(reals))
                .map_err(|b| bad(r, name, "a number", b))
        }
        Layout::Sol => {
            let h = sol_header(r, kw)?;
            let total: usize = h.comps.iter().sum();
            r.skip_values(h.count as u128, 0, total as u128)
                .map_err(|b| bad(r, name, "a number", b))
        }
        Layout::Text { ints } => {
            let n = count(r, kw, 0, 0)?;
            r.skip_text(n, ints)
                .map_err(|b| bad(r, name, &format!("{n} lines of text"), b))
        }
        Layout::Other => r.skip_unknown(kw),
    }
}

fn no_end<'a, R: Gmf<'a>>(r: &R) -> Error {
    err_at(
        r.path(),
        r.place(),
        "the file ends without End (the last keyword of a Medit file): it may be truncated",
    )
}

// ---------------------------------------------------------------------------------------
// Meshes

/// A block of cells read before the vertices: its ids are checked at the end.
struct Pending {
    first: usize,
    count: usize,
    vol: Vol,
    place: Place,
}

#[derive(Default)]
struct MeshData {
    points: Vec<[f64; 3]>,
    point_refs: Vec<f64>,
    cells: Cells,
    cell_refs: Vec<f64>,
    /// For each kind of cell ([`Vol::slot`]), the index of each of its cells in `cells`.
    by_kind: [Vec<usize>; 5],
    skipped: Skipped,
    pending: Vec<Pending>,
    vertices_seen: bool,
}

fn parse_mesh<'a, R: Gmf<'a>>(r: &mut R) -> Result<MeshData> {
    let mut d = MeshData::default();
    let mut dim = None;
    loop {
        let Some(kw) = r.keyword()? else {
            return Err(no_end(r));
        };
        if header(r, &kw, &mut dim)? {
            r.finish(&kw)?;
            continue;
        }
        let role = kw.spec.map_or(Role::Skip, |s| s.role);
        match role {
            Role::End => break,
            Role::Vertices => {
                need_dim(r, &kw, dim)?;
                vertices(r, &kw, &mut d)?;
            }
            Role::Volume(v) => cells(r, &kw, v, &mut d)?,
            Role::Refused => {
                return Err(err_at(
                    r.path(),
                    kw.place,
                    format!(
                        "{} are not supported (only Tetrahedra, TetrahedraP2, Prisms, Pyramids and Hexahedra are read)",
                        kw.name()
                    ),
                ))
            }
            Role::Ordering => {
                return Err(err_at(
                    r.path(),
                    kw.place,
                    format!(
                        "{}: custom node orderings of high-order cells are not supported",
                        kw.name()
                    ),
                ))
            }
            Role::Lower(k) => {
                let (ints, reals) = match kw.spec.map(|s| s.layout) {
                    Some(Layout::Lines { ints, reals }) => (ints, reals),
                    _ => (0, 0),
                };
                let n = count(r, &kw, ints, reals)?;
                if !r.can_jump(&kw) {
                    r.skip_values(n as u128, u128::from(ints), u128::from(reals))
                        .map_err(|b| bad(r, &kw.name(), "a number", b))?;
                }
                match k {
                    0 => d.skipped.points += n,
                    1 => d.skipped.lines += n,
                    _ => d.skipped.surfaces += n,
                }
            }
            _ => skip_block(r, &kw, dim)?,
        }
        r.finish(&kw)?;
    }
    if !d.vertices_seen {
        return Err(Error::parse(
            r.path(),
            Location::None,
            "no Vertices keyword: the file has no points",
        ));
    }
    check_pending(r.path(), &d)?;
    Ok(d)
}

fn vertices<'a, R: Gmf<'a>>(r: &mut R, kw: &Kw<'a>, d: &mut MeshData) -> Result<()> {
    if d.vertices_seen {
        return Err(err_at(r.path(), kw.place, "a second Vertices keyword"));
    }
    d.vertices_seen = true;
    let n = count(r, kw, 1, 3)?;
    budget::check_items(|| format!("{n} Medit vertices"), n as u128, 32)?;
    d.points.reserve_exact(n);
    d.point_refs.reserve_exact(n);
    for i in 1..=n {
        let mut p = [0.0; 3];
        for (a, x) in p.iter_mut().enumerate() {
            *x = r
                .real()
                .map_err(|b| bad(r, &format!("Vertices: vertex {i}"), ["x", "y", "z"][a], b))?;
        }
        let rf = r.int().map_err(|b| {
            bad(
                r,
                &format!("Vertices: vertex {i}"),
                "its ref (an integer)",
                b,
            )
        })?;
        d.points.push(p);
        d.point_refs.push(rf as f64);
    }
    Ok(())
}

fn cells<'a, R: Gmf<'a>>(r: &mut R, kw: &Kw<'a>, v: Vol, d: &mut MeshData) -> Result<()> {
    let nodes = v.nodes();
    let n = count(r, kw, nodes as u16 + 1, 0)?;
    budget::check_items(
        || format!("{n} Medit {}", v.plural()),
        n as u128,
        nodes as u128 * 4 + 40,
    )?;
    let name = kw.name();
    let known = d.vertices_seen.then_some(d.points.len());
    let first = d.cells.len();
    let mut ids = Vec::with_capacity(nodes);
    d.cell_refs.reserve(n);
    d.by_kind[v.slot()].reserve(n);
    for e in 1..=n {
        ids.clear();
        for j in 0..nodes {
            let id = r.int().map_err(|b| {
                bad(
                    r,
                    &format!("{name}: {} {e}", v.noun()),
                    &format!("vertex id {} of {nodes}", j + 1),
                    b,
                )
            })?;
            let limit = known.unwrap_or(u32::MAX as usize);
            if id < 1 || id as u64 > limit as u64 {
                let range = match known {
                    Some(np) => format!("outside 1..={np} (the file's vertices)"),
                    None => "not a vertex id (1-based)".to_string(),
                };
                return Err(err_at(
                    r.path(),
                    r.place(),
                    format!("{name}: {} {e} has vertex id {id}, {range}", v.noun()),
                ));
            }
            ids.push((id - 1) as u32);
        }
        let rf = r.int().map_err(|b| {
            bad(
                r,
                &format!("{name}: {} {e}", v.noun()),
                "its ref (an integer)",
                b,
            )
        })?;
        v.reorder(&mut ids);
        d.by_kind[v.slot()].push(d.cells.len());
        d.cells.push(CellKind::from_vtk(v.vtk()), &ids);
        d.cell_refs.push(rf as f64);
    }
    if known.is_none() && n > 0 {
        d.pending.push(Pending {
            first,
            count: n,
            vol: v,
            place: kw.place,
        });
    }
    Ok(())
}

/// Checks the ids of the cells read before the vertices.
fn check_pending(path: &Path, d: &MeshData) -> Result<()> {
    let np = d.points.len();
    for p in &d.pending {
        for e in 0..p.count {
            let Some((_, ids)) = d.cells.get(p.first + e) else {
                continue;
            };
            if let Some(&bad) = ids.iter().find(|&&i| i as usize >= np) {
                return Err(err_at(
                    path,
                    p.place,
                    format!(
                        "{} {} of the block here has vertex id {}, outside 1..={np} (the file's vertices)",
                        p.vol.noun(),
                        e + 1,
                        u64::from(bad) + 1
                    ),
                ));
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Solutions

struct SolBlock {
    on: On,
    name: &'static str,
    place: Place,
    count: usize,
    comps: Vec<usize>,
    /// `count` lines of `sum(comps)` values.
    values: Vec<f64>,
}

fn parse_sol<'a, R: Gmf<'a>>(r: &mut R) -> Result<Vec<SolBlock>> {
    let mut out: Vec<SolBlock> = Vec::new();
    let mut dim = None;
    loop {
        let Some(mut kw) = r.keyword()? else {
            return Err(no_end(r));
        };
        if header(r, &kw, &mut dim)? {
            r.finish(&kw)?;
            continue;
        }
        let spec = kw.spec;
        match spec.map(|s| (s.role, s.layout, s.name)) {
            Some((Role::End, _, _)) => break,
            Some((role, Layout::Sol, name)) => {
                need_dim(r, &kw, dim)?;
                let on = match role {
                    Role::Sol(on) => Some(on),
                    _ => None,
                };
                if on.is_some() && out.iter().any(|b| Some(b.on) == on) {
                    return Err(err_at(
                        r.path(),
                        kw.place,
                        format!("a second {name} keyword"),
                    ));
                }
                let h = sol_header(r, &kw)?;
                let total: usize = h.comps.iter().sum();
                let mmg = r.mmg_lines(&mut kw, h.count, total);
                let n = h.count.saturating_mul(total);
                if on.is_some() {
                    budget::check_items(|| format!("{name}: {n} values"), n as u128, 8)?;
                }
                let mut values = Vec::with_capacity(if on.is_some() { n } else { 0 });
                for i in 0..h.count {
                    let line = |r: &R, b| bad(r, &format!("{name}: line {}", i + 1), "a real", b);
                    if on.is_some() {
                        for _ in 0..total {
                            let x = r.real().map_err(|b| line(r, b))?;
                            values.push(x);
                        }
                    } else {
                        r.skip_values(1, 0, total as u128).map_err(|b| line(r, b))?;
                    }
                    if mmg {
                        r.newline().map_err(|b| line(r, b))?;
                    }
                }
                if let Some(on) = on {
                    out.push(SolBlock {
                        on,
                        name,
                        place: kw.place,
                        count: h.count,
                        comps: h.comps,
                        values,
                    });
                }
            }
            _ => skip_block(r, &kw, dim)?,
        }
        r.finish(&kw)?;
    }
    Ok(out)
}

struct SolFields {
    point: Vec<RawField>,
    cell: Vec<RawField>,
}

/// The fields of the solution blocks, checked against the mesh (`mesh` and `sol` name the
/// files in messages).
fn solution_fields(
    blocks: Vec<SolBlock>,
    d: &MeshData,
    mesh: &Path,
    sol: &Path,
) -> Result<SolFields> {
    let mut out = SolFields {
        point: Vec::new(),
        cell: Vec::new(),
    };
    let np = d.points.len();
    for b in blocks.iter().filter(|b| b.on == On::Vertices) {
        if b.count != np {
            return Err(err_at(
                sol,
                b.place,
                format!(
                    "{} has {} lines, but the mesh {} has {np} vertices",
                    b.name,
                    b.count,
                    show_path(mesh)
                ),
            ));
        }
        out.point.extend(split(b, np));
    }
    let cell_blocks: Vec<&SolBlock> = blocks
        .iter()
        .filter(|b| matches!(b.on, On::Cells(_)))
        .collect();
    for b in &cell_blocks {
        let On::Cells(v) = b.on else { continue };
        let have = d.by_kind[v.slot()].len();
        if b.count != have {
            return Err(err_at(
                sol,
                b.place,
                format!(
                    "{} has {} lines, but the mesh {} has {have} {}",
                    b.name,
                    b.count,
                    show_path(mesh),
                    v.plural()
                ),
            ));
        }
    }
    let n_fields = cell_blocks.iter().map(|b| b.comps.len()).max().unwrap_or(0);
    let nc = d.cells.len();
    for f in 0..n_fields {
        let mut comps = None;
        for b in &cell_blocks {
            let Some(&c) = b.comps.get(f) else { continue };
            match comps {
                None => comps = Some((c, b.name)),
                Some((c0, name0)) if c0 != c => {
                    return Err(err_at(
                        sol,
                        b.place,
                        format!(
                        "{}: solution {} has {c} components, but solution {} of {name0} has {c0}",
                        b.name,
                        f + 1,
                        f + 1
                    ),
                    ))
                }
                Some(_) => {}
            }
        }
        let c = comps.map_or(1, |x| x.0);
        budget::check_items(
            || format!("a cell field of {nc} cells × {c}"),
            nc as u128 * c as u128,
            8,
        )?;
        let mut values = vec![f64::NAN; nc * c];
        for b in &cell_blocks {
            let On::Cells(v) = b.on else { continue };
            if b.comps.get(f).is_none() {
                continue;
            }
            let off: usize = b.comps.iter().take(f).sum();
            let total: usize = b.comps.iter().sum();
            for (j, &cell) in d.by_kind[v.slot()].iter().enumerate() {
                let src = b.values.get(j * total + off..j * total + off + c);
                let dst = values.get_mut(cell * c..cell * c + c);
                if let (Some(s), Some(t)) = (src, dst) {
                    t.copy_from_slice(s);
                }
            }
        }
        out.cell.push(RawField {
            name: String::new(),
            components: c,
            values,
        });
    }
    for (i, f) in out.point.iter_mut().chain(out.cell.iter_mut()).enumerate() {
        f.name = format!("sol{i}");
    }
    Ok(out)
}

/// The fields of one block, `n` tuples each (one per line).
fn split(b: &SolBlock, n: usize) -> Vec<RawField> {
    let total: usize = b.comps.iter().sum();
    let mut off = 0;
    let mut out = Vec::new();
    for &c in &b.comps {
        let mut values = Vec::with_capacity(n * c);
        for line in 0..n {
            values.extend_from_slice(
                b.values
                    .get(line * total + off..line * total + off + c)
                    .unwrap_or(&[]),
            );
        }
        out.push(RawField {
            name: String::new(),
            components: c,
            values,
        });
        off += c;
    }
    out
}

// ---------------------------------------------------------------------------------------
// Writing (binary), for tests and fuzz seeds

/// The bytes of a binary Medit file (`.meshb`, little-endian) of `mesh`, in binary version
/// `version` (clamped to 1..=4: 1 stores 32-bit reals, 4 64-bit integers): `Dimension` 3,
/// `Vertices` with the refs of the point field `medit:vertex_ref` (0 without it), then the
/// tetrahedra, prisms (VTK wedges), pyramids, hexahedra and 10-node tets, one keyword each,
/// in the order of their first cell, with the refs of the cell field `medit:ref`. Other
/// cells and fields are left out; cells come back grouped by kind.
pub fn to_meshb_bytes(mesh: &RawMesh, version: u32) -> Vec<u8> {
    let ver = version.clamp(1, 4);
    let mut w = Writer {
        out: Vec::new(),
        ver,
    };
    let refs = |fields: &[RawField], name: &str| {
        fields
            .iter()
            .find(|f| f.name == name && f.components == 1)
            .map(|f| f.values.clone())
    };
    let prefs = refs(&mesh.point_fields, VERTEX_REF);
    let crefs = refs(&mesh.cell_fields, CELL_REF);
    w.i32(1);
    w.i32(ver as i32);
    let at = w.keyword(3);
    w.i32(3);
    w.patch(at);
    let at = w.keyword(4);
    w.int(mesh.points.len() as i64);
    for (i, p) in mesh.points.iter().enumerate() {
        for &x in p {
            w.real(x);
        }
        w.int(
            prefs
                .as_ref()
                .and_then(|r| r.get(i))
                .map_or(0, |&r| r as i64),
        );
    }
    w.patch(at);
    let mut order: Vec<Vol> = Vec::new();
    for (kind, _) in mesh.cells.iter() {
        if let Some(v) = Vol::ALL
            .into_iter()
            .find(|v| v.vtk() == kind.vtk_type())
            .filter(|v| !order.contains(v))
        {
            order.push(v);
        }
    }
    for v in order {
        let code = match v {
            Vol::Tet => 8,
            Vol::Prism => 9,
            Vol::Pyramid => 49,
            Vol::Hex => 10,
            Vol::Tet10 => 30,
        };
        let mine: Vec<usize> = (0..mesh.cells.len())
            .filter(|&i| {
                mesh.cells
                    .get(i)
                    .is_some_and(|(k, ids)| k.vtk_type() == v.vtk() && ids.len() == v.nodes())
            })
            .collect();
        let at = w.keyword(code);
        w.int(mine.len() as i64);
        for i in mine {
            if let Some((_, ids)) = mesh.cells.get(i) {
                let mut ids = ids.to_vec();
                v.reorder(&mut ids);
                for id in ids {
                    w.int(i64::from(id) + 1);
                }
            }
            w.int(
                crefs
                    .as_ref()
                    .and_then(|r| r.get(i))
                    .map_or(0, |&r| r as i64),
            );
        }
        w.patch(at);
    }
    w.i32(54);
    w.pos(0);
    w.out
}

struct Writer {
    out: Vec<u8>,
    ver: u32,
}

impl Writer {
    fn i32(&mut self, v: i32) {
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    fn int(&mut self, v: i64) {
        if self.ver >= 4 {
            self.out.extend_from_slice(&v.to_le_bytes());
        } else {
            self.i32(v as i32);
        }
    }
    fn real(&mut self, v: f64) {
        if self.ver == 1 {
            self.out.extend_from_slice(&(v as f32).to_le_bytes());
        } else {
            self.out.extend_from_slice(&v.to_le_bytes());
        }
    }
    fn pos(&mut self, v: u64) {
        if self.ver >= 3 {
            self.out.extend_from_slice(&v.to_le_bytes());
        } else {
            self.i32(v as i32);
        }
    }
    /// Writes a keyword code and a place-holder position; returns where the position is.
    fn keyword(&mut self, code: i32) -> usize {
        self.i32(code);
        let at = self.out.len();
        self.pos(0);
        at
    }
    /// Sets the position at `at` to the end of what is written so far.
    fn patch(&mut self, at: usize) {
        let end = self.out.len() as u64;
        let bytes: Vec<u8> = if self.ver >= 3 {
            end.to_le_bytes().to_vec()
        } else {
            (end as u32).to_le_bytes().to_vec()
        };
        if let Some(dst) = self.out.get_mut(at..at + bytes.len()) {
            dst.copy_from_slice(&bytes);
        }
    }
}
