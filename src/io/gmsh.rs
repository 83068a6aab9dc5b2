//! Gmsh `.msh` reader: MSH 2.x (ASCII and binary), 4.0 (ASCII, and binary with 8-byte
//! counts) and 4.1 (ASCII and binary).
//!
//! **Sections.** `$MeshFormat`, `$Entities` (4.x: the physical tags of volumes),
//! `$Nodes`, `$Elements`, `$NodeData`, `$ElementData` and `$ElementNodeData`; other sections
//! (`$PhysicalNames`, `$Periodic`, `$PartitionedEntities`, …) are skipped. Node and element
//! tags may be sparse; points are kept in file order. A second `$Nodes` or `$Elements`
//! section (what Gmsh writes when a view is saved with `PostProcessing.SaveMesh=1` into a
//! file that holds the mesh already) is merged by tag, as Gmsh does: a tag seen before
//! must come with the same coordinates (nodes) or the same type and nodes (elements).
//!
//! **Elements.** Every 3-D element becomes a cell with VTK's node order: tetrahedra (4),
//! hexahedra (5), prisms (6, VTK wedges), pyramids (7), 10-node tets (11), 20-node
//! hexahedra (17), 15-node prisms (18), 13-node pyramids (19), 27-node hexahedra (12, VTK's
//! triquadratic hexahedron), 18-node prisms (13, VTK's biquadratic-quadratic wedge), the
//! 14-node pyramid (14) by its first 13 nodes (VTK has no 14-node pyramid; its base centre
//! is left unused); higher-order tets and hexahedra (29, 30, 31, 92, 93) by their corners.
//! Every permutation was checked against the reference-element node coordinates of Gmsh
//! (`gmsh.model.mesh.getElementProperties`) and of VTK (`GetParametricCoords`). Points, lines,
//! triangles and quadrangles of any order (which Gmsh writes for boundaries) are skipped
//! and counted. Cell fields `gmsh:physical` (the first physical tag of the element: MSH 2's
//! first element tag, the volume entity's first physical tag from `$Entities` in 4.x; 0 for
//! none; only when the file has any) and `gmsh:geometrical` (the elementary entity tag).
//!
//! **Views.** Each data section is one time step of a view, named by its first string tag.
//! Sections of the same name and kind are the steps of one view (by their integer time-step
//! tag); a section whose step the view has already starts another view, which gets a
//! distinct name (`name (2)`), never overwriting the first. The file's time steps are the
//! distinct step tags of all its sections; [`super::ReadOptions::time_step`] picks one (by
//! position, default the last) and every view gives its section of the latest step not after
//! it, so a view written once (a static field) is present at every step.
//! [`RawMesh::time_step`] says which step was read when there are several. A view giving
//! values for only some nodes or elements is NaN elsewhere (an error only if that field is
//! rendered). `$ElementNodeData` becomes a point field: the mean, at each node, of the values
//! the elements give there. Data for skipped elements is ignored. In binary files, data
//! records are an `int` tag followed by `double` values.

use std::collections::HashMap;
use std::path::Path;

use super::binary::read_input;
use super::text::Cursor;
use super::{CellKind, Cells, RawField, RawMesh, ReadOptions, StepInfo};
use crate::base::text::{q, short};
use crate::mesh::cells::vtk;
use crate::mesh::raw::Skipped;
use crate::{Error, Location, Result};

/// Reads a Gmsh `.msh` file, the last time step of its views. See [`parse_msh_with`].
pub fn read_msh(path: &Path) -> Result<RawMesh> {
    read_msh_with(path, &ReadOptions::default())
}

/// Reads a Gmsh `.msh` file; `opts.time_step` picks the step of its views.
pub fn read_msh_with(path: &Path, opts: &ReadOptions) -> Result<RawMesh> {
    parse_msh_with(&read_input(path, &super::sniff::GMSH)?, path, opts)
}

/// Parses the bytes of a Gmsh `.msh` file (the last time step); `path` is only used in
/// messages.
pub fn parse_msh(bytes: &[u8], path: &Path) -> Result<RawMesh> {
    parse_msh_with(bytes, path, &ReadOptions::default())
}

/// A Gmsh element type: its node count, dimension, name, and for 3-D types the VTK cell it
/// becomes.
struct ElementType {
    nodes: usize,
    dim: u8,
    name: &'static str,
    /// The VTK type and, for each VTK node, the Gmsh node it is (`None` for the 0-, 1-
    /// and 2-D types).
    vtk: Option<(u8, &'static [usize])>,
}

const FIRST: [usize; 20] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19,
];
/// Gmsh's 10-node tet numbers its edges (0 1) (1 2) (2 0) (0 3) (2 3) (1 3); VTK's last two
/// are (1 3) (2 3).
const TET10: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 9, 8];
/// Gmsh's 20-node hexahedron numbers its edges (0 1) (0 3) (0 4) (1 2) (1 5) (2 3) (2 6)
/// (3 7) (4 5) (4 7) (5 6) (6 7); VTK's are (0 1) (1 2) (2 3) (3 0) (4 5) (5 6) (6 7)
/// (7 4) (0 4) (1 5) (2 6) (3 7).
const HEX20: [usize; 20] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 13, 9, 16, 18, 19, 17, 10, 12, 14, 15,
];
/// Gmsh's 27-node hexahedron: the 20-node one, then face centres z- y- x- x+ y+ z+ and
/// the centre; VTK's triquadratic hexahedron has x- x+ y- y+ z- z+.
const HEX27: [usize; 27] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 13, 9, 16, 18, 19, 17, 10, 12, 14, 15, 22, 23, 21, 24, 20, 25,
    26,
];
/// Gmsh's 18-node prism: the 15-node one, then the centres of the quadrangles
/// (0 1 4 3) (0 2 5 3) (1 2 5 4); VTK's order is (0 1 4 3) (1 2 5 4) (2 0 3 5).
const PRISM18: [usize; 18] = [0, 1, 2, 3, 4, 5, 6, 9, 7, 12, 14, 13, 8, 10, 11, 15, 17, 16];
/// Gmsh's 15-node prism: edges (0 1) (0 2) (0 3) (1 2) (1 4) (2 5) (3 4) (3 5) (4 5);
/// VTK's: (0 1) (1 2) (2 0) (3 4) (4 5) (5 3) (0 3) (1 4) (2 5).
const PRISM15: [usize; 15] = [0, 1, 2, 3, 4, 5, 6, 9, 7, 12, 14, 13, 8, 10, 11];
/// Gmsh's 13-node pyramid: edges (0 1) (0 3) (0 4) (1 2) (1 4) (2 3) (2 4) (3 4); VTK's:
/// (0 1) (1 2) (2 3) (3 0) (0 4) (1 4) (2 4) (3 4).
const PYRAMID13: [usize; 13] = [0, 1, 2, 3, 4, 5, 8, 10, 6, 7, 9, 11, 12];

fn element_type(t: i64) -> Option<ElementType> {
    let e = |nodes, dim, name| ElementType {
        nodes,
        dim,
        name,
        vtk: None,
    };
    let v = |nodes, name, ty: u8, order: &'static [usize]| ElementType {
        nodes,
        dim: 3,
        name,
        vtk: Some((ty, order)),
    };
    Some(match t {
        1 => e(2, 1, "line"),
        2 => e(3, 2, "triangle"),
        3 => e(4, 2, "quadrangle"),
        4 => v(4, "tetrahedron", vtk::TETRA, &FIRST[..4]),
        5 => v(8, "hexahedron", vtk::HEXAHEDRON, &FIRST[..8]),
        6 => v(6, "prism", vtk::WEDGE, &FIRST[..6]),
        7 => v(5, "pyramid", vtk::PYRAMID, &FIRST[..5]),
        8 => e(3, 1, "3-node line"),
        9 => e(6, 2, "6-node triangle"),
        10 => e(9, 2, "9-node quadrangle"),
        11 => v(10, "10-node tetrahedron", vtk::QUADRATIC_TETRA, &TET10),
        12 => v(
            27,
            "27-node hexahedron",
            vtk::TRIQUADRATIC_HEXAHEDRON,
            &HEX27,
        ),
        13 => v(
            18,
            "18-node prism",
            vtk::BIQUADRATIC_QUADRATIC_WEDGE,
            &PRISM18,
        ),
        14 => v(14, "14-node pyramid", vtk::QUADRATIC_PYRAMID, &PYRAMID13),
        15 => e(1, 0, "point"),
        16 => e(8, 2, "8-node quadrangle"),
        17 => v(20, "20-node hexahedron", vtk::QUADRATIC_HEXAHEDRON, &HEX20),
        18 => v(15, "15-node prism", vtk::QUADRATIC_WEDGE, &PRISM15),
        19 => v(13, "13-node pyramid", vtk::QUADRATIC_PYRAMID, &PYRAMID13),
        20 => e(9, 2, "9-node triangle"),
        21 => e(10, 2, "10-node triangle"),
        22 => e(12, 2, "12-node triangle"),
        23 => e(15, 2, "15-node triangle"),
        24 => e(15, 2, "15-node incomplete triangle"),
        25 => e(21, 2, "21-node triangle"),
        26 => e(4, 1, "4-node line"),
        27 => e(5, 1, "5-node line"),
        28 => e(6, 1, "6-node line"),
        29 => v(20, "20-node tetrahedron", vtk::TETRA, &FIRST[..4]),
        30 => v(35, "35-node tetrahedron", vtk::TETRA, &FIRST[..4]),
        31 => v(56, "56-node tetrahedron", vtk::TETRA, &FIRST[..4]),
        36 => e(16, 2, "16-node quadrangle"),
        37 => e(25, 2, "25-node quadrangle"),
        38 => e(36, 2, "36-node quadrangle"),
        92 => v(64, "64-node hexahedron", vtk::HEXAHEDRON, &FIRST[..8]),
        93 => v(125, "125-node hexahedron", vtk::HEXAHEDRON, &FIRST[..8]),
        _ => return None,
    })
}

/// A place in the file kept for a later message.
#[derive(Debug, Clone, Copy)]
struct Place(u64, bool);

impl Place {
    fn of(l: &Location) -> Place {
        match *l {
            Location::Byte(b) => Place(b, true),
            Location::Line(l) => Place(l as u64, false),
            _ => Place(0, false),
        }
    }
    fn loc(self) -> Location {
        if self.1 {
            Location::Byte(self.0)
        } else {
            Location::Line(self.0 as usize)
        }
    }
}

/// A 3-D element: its tag, Gmsh type, where its node tags start in `Msh::vol_nodes`, its
/// tags and where it was read.
struct Volume {
    tag: i64,
    ty: i64,
    first: usize,
    /// MSH 2's physical tag (4.x: from the entity).
    physical: Option<i64>,
    /// The elementary entity tag.
    entity: Option<i64>,
    place: Place,
}

/// What a data section is defined on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum On {
    Nodes,
    Elements,
    ElementNodes,
}

impl On {
    fn section(self) -> &'static str {
        match self {
            On::Nodes => "NodeData",
            On::Elements => "ElementData",
            On::ElementNodes => "ElementNodeData",
        }
    }
}

/// One data section: a time step of a view.
struct Section {
    name: String,
    on: On,
    step: i64,
    time: Option<f64>,
    components: usize,
    /// The node or element tag of each record.
    tags: Vec<i64>,
    /// `ElementNodeData`: the number of nodes of each record.
    counts: Vec<usize>,
    values: Vec<f64>,
    place: Place,
}

/// Node or element tags to indices: a dense table for the tags `0..len` (Gmsh numbers
/// its entities 1, 2, … as a rule) and a hash map for the rest (negative, sparse or huge
/// tags). The table grows only while it stays within twice the entries plus 4096 slots,
/// so its memory is bounded by what the file holds, whatever tags it claims.
#[derive(Default)]
struct TagMap {
    dense: Vec<u32>,
    sparse: HashMap<i64, u32>,
    len: usize,
}

impl TagMap {
    /// No entry in `dense`.
    const ABSENT: u32 = u32::MAX;

    fn get(&self, tag: i64) -> Option<u32> {
        if let Some(&i) = usize::try_from(tag).ok().and_then(|t| self.dense.get(t)) {
            if i != Self::ABSENT {
                return Some(i);
            }
        }
        if self.sparse.is_empty() {
            None
        } else {
            self.sparse.get(&tag).copied()
        }
    }

    fn contains(&self, tag: i64) -> bool {
        self.get(tag).is_some()
    }

    /// Inserts `tag → v` unless `tag` is present; whether it was absent.
    fn insert(&mut self, tag: i64, v: u32) -> bool {
        if self.contains(tag) {
            return false;
        }
        self.len += 1;
        let limit = self.len.saturating_mul(2).saturating_add(4096);
        match usize::try_from(tag).ok().filter(|_| v != Self::ABSENT) {
            Some(t) if t < self.dense.len() => self.dense[t] = v,
            Some(t) if t < limit => {
                let grown = t
                    .saturating_add(1)
                    .max(self.dense.len().saturating_mul(2))
                    .min(limit);
                self.dense.resize(grown, Self::ABSENT);
                self.dense[t] = v;
            }
            _ => {
                self.sparse.insert(tag, v);
            }
        }
        true
    }
}

/// A set of tags (a [`TagMap`] without values).
#[derive(Default)]
struct TagSet(TagMap);

impl TagSet {
    /// Adds `tag`; whether it was absent.
    fn insert(&mut self, tag: i64) -> bool {
        self.0.insert(tag, 0)
    }

    fn contains(&self, tag: i64) -> bool {
        self.0.contains(tag)
    }
}

struct Msh<'a> {
    c: Cursor<'a>,
    /// 0 for MSH 2, 40 for 4.0, 41 for 4.1.
    version: u8,
    binary: bool,
    big: bool,
    size_t: usize,
    points: Vec<[f64; 3]>,
    node_index: TagMap,
    vols: Vec<Volume>,
    vol_nodes: Vec<i64>,
    vol_index: TagMap,
    /// Tags of skipped (lower-dimensional) elements.
    low_tags: TagSet,
    skipped: Skipped,
    /// First physical tag of each volume entity (4.x `$Entities`).
    volume_physical: HashMap<i64, i64>,
    /// Whether `$Entities` gave any volume a physical tag.
    any_physical: bool,
    sections: Vec<Section>,
}

impl<'a> Msh<'a> {
    fn v4(&self) -> bool {
        self.version >= 40
    }

    fn bin(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        self.c.take(n, what)
    }

    fn int(&mut self, what: &str) -> Result<i64> {
        if self.binary {
            let b = self.bin(4, what)?;
            let a: [u8; 4] = b.try_into().unwrap_or([0; 4]);
            Ok(i64::from(if self.big {
                i32::from_be_bytes(a)
            } else {
                i32::from_le_bytes(a)
            }))
        } else {
            self.c.parse(what)
        }
    }

    /// A `size_t` (4.1) or `unsigned long` (4.0) in 4.x binary files, an ASCII integer
    /// otherwise.
    fn size(&mut self, what: &str) -> Result<i64> {
        if self.binary && self.v4() {
            let n = if self.version == 40 { 8 } else { self.size_t };
            let b = self.bin(n, what)?;
            let v = if b.len() == 8 {
                let a: [u8; 8] = b.try_into().unwrap_or([0; 8]);
                if self.big {
                    u64::from_be_bytes(a)
                } else {
                    u64::from_le_bytes(a)
                }
            } else {
                let a: [u8; 4] = b.try_into().unwrap_or([0; 4]);
                u64::from(if self.big {
                    u32::from_be_bytes(a)
                } else {
                    u32::from_le_bytes(a)
                })
            };
            i64::try_from(v).map_err(|_| self.c.err(format!("{what}: {v} is too large")))
        } else if self.binary {
            self.int(what)
        } else {
            self.c.parse(what)
        }
    }

    /// A tag: `int` in binary 4.0 files, like a count otherwise.
    fn tag(&mut self, what: &str) -> Result<i64> {
        if self.version == 40 {
            self.int(what)
        } else {
            self.size(what)
        }
    }

    fn float(&mut self, what: &str) -> Result<f64> {
        if self.binary {
            let b = self.bin(8, what)?;
            let a: [u8; 8] = b.try_into().unwrap_or([0; 8]);
            Ok(if self.big {
                f64::from_be_bytes(a)
            } else {
                f64::from_le_bytes(a)
            })
        } else {
            self.c.parse(what)
        }
    }

    /// A count, checked to be non-negative and at most `bytes_each` per item of the data left.
    fn count(&mut self, v: i64, what: &str, min_bytes_each: usize) -> Result<usize> {
        if v < 0 {
            return Err(self
                .c
                .err(format!("{what} is {v}; expected a non-negative count")));
        }
        usize::try_from(v)
            .ok()
            .filter(|&n| n.saturating_mul(min_bytes_each) <= self.c.rest().len())
            .ok_or_else(|| {
                self.c
                    .err(format!("{what} is {v}, more than the file can hold"))
            })
    }

    /// An ASCII count at the start of a section (ASCII even in binary files).
    fn header_count(&mut self, what: &str) -> Result<i64> {
        let v: i64 = self.c.parse(what)?;
        if self.binary {
            self.c.end_line();
        }
        Ok(v)
    }

    fn end(&mut self, name: &str) -> Result<()> {
        let want = format!("$End{name}");
        match self.c.token()? {
            Some(t) if t == want => Ok(()),
            Some(t) => Err(self.c.err(format!("expected {want}, found {}", q(t)))),
            None => Err(self
                .c
                .err_here(format!("expected {want}, found the end of the file"))),
        }
    }

    /// Adds a node; `fresh` holds the tags of this section (a repeat there is an error, a
    /// repeat of an earlier section must have the same coordinates).
    fn add_node(&mut self, tag: i64, p: [f64; 3], fresh: &mut TagSet) -> Result<()> {
        if !fresh.insert(tag) {
            return Err(self.c.err(format!("node tag {tag} appears twice")));
        }
        if let Some(i) = self.node_index.get(tag) {
            let old = self.points[i as usize];
            if old != p {
                return Err(self.c.err(format!(
                    "node tag {tag} appears again with other coordinates ({}, {}, {} before)",
                    old[0], old[1], old[2]
                )));
            }
            return Ok(());
        }
        let idx = u32::try_from(self.points.len()).map_err(|_| self.c.err("too many nodes"))?;
        self.node_index.insert(tag, idx);
        self.points.push(p);
        Ok(())
    }

    fn nodes(&mut self) -> Result<()> {
        let min = if self.binary { 28 } else { 8 };
        let mut fresh = TagSet::default();
        if !self.v4() {
            let v = self.header_count("the number of nodes")?;
            let n = self.count(v, "the number of nodes", min)?;
            self.points.reserve(n);
            for _ in 0..n {
                let tag = self.int("a node tag")?;
                let p = [self.float("x")?, self.float("y")?, self.float("z")?];
                self.add_node(tag, p, &mut fresh)?;
            }
            return self.end("Nodes");
        }
        let blocks = self.size("the number of node blocks")?;
        let blocks = self.count(blocks, "the number of node blocks", 4)?;
        let total = self.size("the number of nodes")?;
        let total = self.count(total, "the number of nodes", min)?;
        if self.version == 41 {
            self.size("the minimum node tag")?;
            self.size("the maximum node tag")?;
        }
        self.points.reserve(total);
        let mut seen = 0usize;
        for _ in 0..blocks {
            let (dim, parametric, nb) = if self.version == 41 {
                let dim = self.int("an entity dimension")?;
                self.int("an entity tag")?;
                (
                    dim,
                    self.int("the parametric flag")?,
                    self.size("the number of nodes in the block")?,
                )
            } else {
                self.int("an entity tag")?;
                let dim = self.int("an entity dimension")?;
                (
                    dim,
                    self.int("the parametric flag")?,
                    self.size("the number of nodes in the block")?,
                )
            };
            let nb = self.count(nb, "the number of nodes in the block", min)?;
            let extra = if parametric != 0 {
                usize::try_from(dim).unwrap_or(0).min(3)
            } else {
                0
            };
            if self.version == 41 {
                let mut tags = Vec::with_capacity(nb);
                for _ in 0..nb {
                    tags.push(self.size("a node tag")?);
                }
                for tag in tags {
                    let p = [self.float("x")?, self.float("y")?, self.float("z")?];
                    for _ in 0..extra {
                        self.float("a parametric coordinate")?;
                    }
                    self.add_node(tag, p, &mut fresh)?;
                }
            } else {
                for _ in 0..nb {
                    let tag = self.int("a node tag")?;
                    let p = [self.float("x")?, self.float("y")?, self.float("z")?];
                    for _ in 0..extra {
                        self.float("a parametric coordinate")?;
                    }
                    self.add_node(tag, p, &mut fresh)?;
                }
            }
            seen += nb;
        }
        if seen != total {
            return Err(self.c.err(format!(
                "the node blocks hold {seen} nodes, the header says {total}"
            )));
        }
        self.end("Nodes")
    }

    /// One element with its node tags (Gmsh order) and tags.
    #[allow(clippy::too_many_arguments)]
    fn element(
        &mut self,
        tag: i64,
        ty: &ElementType,
        ty_num: i64,
        nodes: &[i64],
        physical: Option<i64>,
        entity: Option<i64>,
        loc: Location,
        fresh: &mut TagSet,
    ) -> Result<()> {
        if !fresh.insert(tag) {
            return Err(Error::parse(
                self.c.path,
                loc,
                format!("element tag {tag} appears twice"),
            ));
        }
        if ty.vtk.is_none() {
            if self.low_tags.insert(tag) {
                self.skipped.add(ty.dim);
            }
            return Ok(());
        }
        if let Some(i) = self.vol_index.get(tag) {
            let v = &self.vols[i as usize];
            let same =
                v.ty == ty_num && self.vol_nodes.get(v.first..v.first + nodes.len()) == Some(nodes);
            if same {
                return Ok(());
            }
            return Err(Error::parse(
                self.c.path,
                loc,
                format!("element tag {tag} appears again with another type or other nodes"),
            ));
        }
        let idx = u32::try_from(self.vols.len()).map_err(|_| self.c.err("too many elements"))?;
        self.vol_index.insert(tag, idx);
        self.vols.push(Volume {
            tag,
            ty: ty_num,
            first: self.vol_nodes.len(),
            physical,
            entity,
            place: Place::of(&loc),
        });
        self.vol_nodes.extend_from_slice(nodes);
        Ok(())
    }

    fn kind(&self, ty: i64, loc: &Location) -> Result<ElementType> {
        element_type(ty).ok_or_else(|| {
            Error::parse(
                self.c.path,
                loc.clone(),
                format!("unknown Gmsh element type {ty}"),
            )
        })
    }

    fn elements(&mut self) -> Result<()> {
        let mut fresh = TagSet::default();
        let mut nodes = Vec::new();
        if !self.v4() {
            let v = self.header_count("the number of elements")?;
            let n = self.count(v, "the number of elements", 8)?;
            let mut done = 0;
            while done < n {
                let (ty, follow, ntags) = if self.binary {
                    let ty = self.int("an element type")?;
                    let f = self.int("a number of elements")?;
                    let f = self.count(f, "a number of elements", 4)?;
                    if f == 0 {
                        return Err(self.c.err("an element block of 0 elements"));
                    }
                    (ty, f.min(n - done), self.int("a number of tags")?)
                } else {
                    (0, 1, 0)
                };
                for _ in 0..follow {
                    let tag = self.int("an element tag")?;
                    let loc = self.c.tok_loc();
                    let (ty, ntags) = if self.binary {
                        (ty, ntags)
                    } else {
                        (self.int("an element type")?, self.int("a number of tags")?)
                    };
                    let ntags = self.count(ntags, "the number of tags", 2)?;
                    let mut tags = [None, None];
                    for k in 0..ntags {
                        let t = self.int("an element tag value")?;
                        if let Some(s) = tags.get_mut(k) {
                            *s = Some(t);
                        }
                    }
                    let kind = self.kind(ty, &loc)?;
                    nodes.clear();
                    for _ in 0..kind.nodes {
                        nodes.push(self.int("a node tag")?);
                    }
                    self.element(tag, &kind, ty, &nodes, tags[0], tags[1], loc, &mut fresh)?;
                }
                done += follow;
            }
            return self.end("Elements");
        }
        let blocks = self.size("the number of element blocks")?;
        let blocks = self.count(blocks, "the number of element blocks", 4)?;
        let total = self.size("the number of elements")?;
        let total = self.count(total, "the number of elements", 4)?;
        if self.version == 41 {
            self.size("the minimum element tag")?;
            self.size("the maximum element tag")?;
        }
        let mut seen = 0usize;
        for _ in 0..blocks {
            let (entity, ty) = if self.version == 41 {
                self.int("an entity dimension")?;
                let e = self.int("an entity tag")?;
                (e, self.int("an element type")?)
            } else {
                let e = self.int("an entity tag")?;
                self.int("an entity dimension")?;
                (e, self.int("an element type")?)
            };
            let loc = self.c.tok_loc();
            let kind = self.kind(ty, &loc)?;
            let nb = self.size("the number of elements in the block")?;
            let nb = self.count(nb, "the number of elements in the block", 4)?;
            let physical = self.volume_physical.get(&entity).copied();
            for _ in 0..nb {
                let tag = self.tag("an element tag")?;
                let loc = self.c.tok_loc();
                nodes.clear();
                for _ in 0..kind.nodes {
                    nodes.push(self.tag("a node tag")?);
                }
                let physical = physical.or(self.any_physical.then_some(0));
                self.element(
                    tag,
                    &kind,
                    ty,
                    &nodes,
                    physical,
                    Some(entity),
                    loc,
                    &mut fresh,
                )?;
            }
            seen += nb;
        }
        if seen != total {
            return Err(self.c.err(format!(
                "the element blocks hold {seen} elements, the header says {total}"
            )));
        }
        self.end("Elements")
    }

    /// 4.x `$Entities`: the first physical tag of every volume.
    fn entities(&mut self) -> Result<()> {
        let mut n = [0usize; 4];
        for (d, slot) in n.iter_mut().enumerate() {
            let v = self.size(["points", "curves", "surfaces", "volumes"][d])?;
            *slot = self.count(v, "a number of entities", 4)?;
        }
        for (dim, &count) in n.iter().enumerate() {
            for _ in 0..count {
                let tag = self.int("an entity tag")?;
                let coords = if dim == 0 && self.version == 41 { 3 } else { 6 };
                for _ in 0..coords {
                    self.float("a bounding box coordinate")?;
                }
                let np = self.size("a number of physical tags")?;
                let np = self.count(np, "the number of physical tags", 2)?;
                for k in 0..np {
                    let p = self.int("a physical tag")?;
                    if dim == 3 && k == 0 {
                        self.volume_physical.insert(tag, p);
                        self.any_physical = true;
                    }
                }
                if dim > 0 {
                    let nb = self.size("a number of bounding entities")?;
                    let nb = self.count(nb, "the number of bounding entities", 2)?;
                    for _ in 0..nb {
                        self.int("a bounding entity tag")?;
                    }
                }
            }
        }
        self.end("Entities")
    }

    /// A `$NodeData`, `$ElementData` or `$ElementNodeData` section.
    fn data(&mut self, on: On) -> Result<()> {
        let section = on.section();
        let place = Place::of(&self.c.tok_loc());
        let nstr: i64 = self.c.parse("the number of string tags")?;
        let nstr = self.count(nstr, "the number of string tags", 1)?;
        self.c.end_line();
        let mut name = None;
        for _ in 0..nstr {
            let l = self
                .c
                .line()?
                .ok_or_else(|| self.c.err_here("expected a string tag"))?;
            let l = l.trim();
            let l = l
                .strip_prefix('"')
                .and_then(|s| s.strip_suffix('"'))
                .unwrap_or(l);
            name.get_or_insert_with(|| l.to_string());
        }
        let nreal: i64 = self.c.parse("the number of real tags")?;
        let nreal = self.count(nreal, "the number of real tags", 1)?;
        let mut time = None;
        for _ in 0..nreal {
            let t = self.c.parse::<f64>("a real tag")?;
            time.get_or_insert(t);
        }
        let nint: i64 = self.c.parse("the number of integer tags")?;
        let nint = self.count(nint, "the number of integer tags", 1)?;
        let mut ints = Vec::new();
        for _ in 0..nint {
            ints.push(self.c.parse::<i64>("an integer tag")?);
        }
        if self.binary {
            self.c.end_line();
        }
        let (Some(&step), Some(&nc), Some(&n)) = (ints.first(), ints.get(1), ints.get(2)) else {
            return Err(self.c.err(format!(
                "${section} needs at least 3 integer tags (time step, components, count)"
            )));
        };
        let nc = usize::try_from(nc)
            .ok()
            .filter(|&k| k > 0 && k <= 1 << 16)
            .ok_or_else(|| self.c.err(format!("${section}: {nc} components")))?;
        let (per, tag_bytes) = if self.binary { (8, 4) } else { (2, 2) };
        let n = self.count(n, "the number of values", tag_bytes + per * nc)?;
        let mut s = Section {
            name: name.unwrap_or_else(|| format!("view{}", self.sections.len())),
            on,
            step,
            time,
            components: nc,
            tags: Vec::with_capacity(n),
            counts: Vec::new(),
            values: Vec::with_capacity(n * nc),
            place,
        };
        for _ in 0..n {
            s.tags.push(self.int("a tag")?);
            let k = if on == On::ElementNodes {
                let k = self.int("a number of nodes per element")?;
                let k = self.count(k, "the number of nodes per element", per * nc)?;
                s.counts.push(k);
                k
            } else {
                1
            };
            for _ in 0..k * nc {
                s.values.push(self.float("a value")?);
            }
        }
        self.sections.push(s);
        self.end(section)
    }

    /// The node indices of volume `v` in VTK order.
    fn cell_ids(&self, v: &Volume, out: &mut Vec<u32>) -> Result<()> {
        let ty = element_type(v.ty).and_then(|t| t.vtk.map(|x| (t.nodes, x.1)));
        let (n, order) = ty.unwrap_or((0, &[]));
        let nodes = self.vol_nodes.get(v.first..v.first + n).unwrap_or(&[]);
        out.clear();
        for &k in order {
            let tag = nodes.get(k).copied().unwrap_or(-1);
            let i = self.node_index.get(tag).ok_or_else(|| {
                Error::parse(
                    self.c.path,
                    v.place.loc(),
                    format!(
                        "element {} uses node tag {tag}, which is not in $Nodes",
                        v.tag
                    ),
                )
            })?;
            out.push(i);
        }
        Ok(())
    }

    /// The field of one section: point values (`Nodes`, `ElementNodes`) or one tuple per
    /// volume element.
    fn field(&self, s: &Section, name: String) -> Result<RawField> {
        let nc = s.components;
        let err = |m: String| Error::parse(self.c.path, s.place.loc(), m);
        let unknown = |what: &str, tag: i64| {
            err(format!(
                "${} {}: no {what} with tag {tag}",
                s.on.section(),
                q(&s.name)
            ))
        };
        let values = match s.on {
            On::Nodes => {
                let mut v = vec![f64::NAN; self.points.len() * nc];
                for (r, &tag) in s.tags.iter().enumerate() {
                    let i = self
                        .node_index
                        .get(tag)
                        .ok_or_else(|| unknown("node", tag))? as usize;
                    v[i * nc..(i + 1) * nc].copy_from_slice(&s.values[r * nc..(r + 1) * nc]);
                }
                v
            }
            On::Elements => {
                let mut v = vec![f64::NAN; self.vols.len() * nc];
                for (r, &tag) in s.tags.iter().enumerate() {
                    match self.vol_index.get(tag) {
                        Some(i) => {
                            let i = i as usize;
                            v[i * nc..(i + 1) * nc]
                                .copy_from_slice(&s.values[r * nc..(r + 1) * nc]);
                        }
                        None if self.low_tags.contains(tag) => {}
                        None => return Err(unknown("element", tag)),
                    }
                }
                v
            }
            On::ElementNodes => {
                let mut sum = vec![0.0; self.points.len() * nc];
                let mut hits = vec![0u32; self.points.len()];
                let mut at = 0;
                for (&tag, &k) in s.tags.iter().zip(&s.counts) {
                    let vals = &s.values[at..at + k * nc];
                    at += k * nc;
                    let Some(i) = self.vol_index.get(tag) else {
                        if self.low_tags.contains(tag) {
                            continue;
                        }
                        return Err(unknown("element", tag));
                    };
                    let v = &self.vols[i as usize];
                    let (nn, kind) = element_type(v.ty).map_or((0, ""), |t| (t.nodes, t.name));
                    if k > nn {
                        return Err(err(format!(
                            "$ElementNodeData {}: element {tag} ({}) has {nn} nodes, the data gives {k}",
                            q(&s.name),
                            kind
                        )));
                    }
                    for (j, &node) in self.vol_nodes[v.first..v.first + k].iter().enumerate() {
                        if let Some(p) = self.node_index.get(node) {
                            let p = p as usize;
                            hits[p] += 1;
                            for c in 0..nc {
                                sum[p * nc + c] += vals[j * nc + c];
                            }
                        }
                    }
                }
                for (p, &h) in hits.iter().enumerate() {
                    for c in 0..nc {
                        sum[p * nc + c] = if h == 0 {
                            f64::NAN
                        } else {
                            sum[p * nc + c] / f64::from(h)
                        };
                    }
                }
                sum
            }
        };
        Ok(RawField {
            name,
            components: nc,
            values,
        })
    }
}

/// A view: the sections that are its time steps, sorted by step.
struct View {
    name: String,
    on: On,
    sections: Vec<usize>,
}

/// The views started by sections of one name and kind, and which steps each holds.
#[derive(Default)]
struct ViewGroup {
    /// Positions in the list of all views, in the order they were started.
    views: Vec<usize>,
    /// For `(step, k)` where the group's view `k` holds `step`: a view below `k` that may
    /// lack it (`None`: none does). Followed (and shortened) to find the latest view
    /// without a step, so that finding it costs about one probe however many views hold
    /// the step already.
    below: HashMap<(i64, usize), Option<usize>>,
}

impl ViewGroup {
    /// The latest view of the group (its position `k`) without a section of `step`.
    fn latest_without(&mut self, step: i64) -> Option<usize> {
        let mut at = self.views.len().checked_sub(1)?;
        let mut passed = Vec::new();
        let found = loop {
            super::work::step();
            match self.below.get(&(step, at)) {
                None => break Some(at),
                Some(None) => break None,
                Some(&Some(b)) => {
                    passed.push(at);
                    at = b;
                }
            }
        };
        for k in passed {
            self.below.insert((step, k), found);
        }
        found
    }

    /// Records that view `k` holds `step`.
    fn hold(&mut self, k: usize, step: i64) {
        self.below.insert((step, k), k.checked_sub(1));
    }
}

/// Names given to views so far: each distinct, `name (2)`, `name (3)`, … for repeats.
#[derive(Default)]
struct ViewNames {
    taken: std::collections::HashSet<String>,
    /// The last suffix tried for each name.
    suffix: HashMap<String, usize>,
}

impl ViewNames {
    /// A name not given yet: `base`, else `base (k)` with the least free `k` from 2 (each
    /// `k` is tried at most once per base).
    fn give(&mut self, base: &str) -> String {
        super::work::step();
        let mut name = base.to_string();
        if self.taken.contains(&name) {
            let k = self.suffix.entry(base.to_string()).or_insert(1);
            loop {
                super::work::step();
                *k += 1;
                name = format!("{base} ({k})");
                if !self.taken.contains(&name) {
                    break;
                }
            }
        }
        self.taken.insert(name.clone());
        name
    }
}

/// Group the sections into views (see the module documentation): a section goes to the
/// latest view of its name and kind that lacks its step, else starts a view.
fn views(sections: &[Section]) -> Vec<View> {
    let mut views: Vec<View> = Vec::new();
    let mut groups: HashMap<(On, &str), ViewGroup> = HashMap::new();
    let mut names = ViewNames::default();
    for (i, s) in sections.iter().enumerate() {
        let g = groups.entry((s.on, s.name.as_str())).or_default();
        let k = match g.latest_without(s.step) {
            Some(k) => {
                views[g.views[k]].sections.push(i);
                k
            }
            None => {
                g.views.push(views.len());
                views.push(View {
                    name: names.give(&s.name),
                    on: s.on,
                    sections: vec![i],
                });
                g.views.len() - 1
            }
        };
        g.hold(k, s.step);
    }
    for v in &mut views {
        v.sections.sort_by_key(|&j| sections[j].step);
    }
    views
}

/// Parses the bytes of a Gmsh `.msh` file; `path` is only used in error messages;
/// `opts.time_step` picks the step of the views.
pub fn parse_msh_with(bytes: &[u8], path: &Path, opts: &ReadOptions) -> Result<RawMesh> {
    let mut c = Cursor::new(bytes, path);
    match c.token()? {
        Some("$MeshFormat") => {}
        None => return Err(Error::parse(path, Location::None, "empty file")),
        Some(_) => return Err(c.err("not a Gmsh file: expected $MeshFormat")),
    }
    let f = format(&mut c)?;
    let mut m = Msh {
        c,
        version: f.version,
        binary: f.binary,
        big: f.big,
        size_t: f.size_t,
        points: Vec::new(),
        node_index: TagMap::default(),
        vols: Vec::new(),
        vol_nodes: Vec::new(),
        vol_index: TagMap::default(),
        low_tags: TagSet::default(),
        skipped: Skipped::default(),
        volume_physical: HashMap::new(),
        any_physical: false,
        sections: Vec::new(),
    };
    m.end("MeshFormat")?;
    let mut nodes_seen = false;
    while let Some(sec) = m.c.token()? {
        if m.binary {
            // Binary data starts on the line after the section name.
            m.c.end_line();
        }
        match sec {
            "$MeshFormat" => {
                // A second header: Gmsh appends a whole file when it saves a view with
                // its mesh into a file that exists; it may switch ASCII / binary.
                if m.binary {
                    m.c.byte_locs = false;
                }
                let f = format(&mut m.c)?;
                m.version = f.version;
                m.binary = f.binary;
                m.big = f.big;
                m.size_t = f.size_t;
                m.end("MeshFormat")?;
            }
            "$Nodes" => {
                nodes_seen = true;
                m.nodes()?;
            }
            "$Elements" => m.elements()?,
            "$Entities" if m.v4() => m.entities()?,
            "$NodeData" => m.data(On::Nodes)?,
            "$ElementData" => m.data(On::Elements)?,
            "$ElementNodeData" => m.data(On::ElementNodes)?,
            s if s.starts_with('$') => {
                let end = format!("$End{}", s.get(1..).unwrap_or(""));
                let at = find_word(m.c.rest(), end.as_bytes()).ok_or_else(|| {
                    m.c.err(format!("section {} has no {}", short(s), short(&end)))
                })?;
                m.c.take(at + end.len(), s)?;
            }
            s => {
                return Err(m.c.err(format!(
                    "expected a section name starting with $, found {}",
                    q(s)
                )))
            }
        }
    }
    if !nodes_seen {
        return Err(Error::parse(path, Location::None, "no $Nodes section"));
    }
    finish(m, opts)
}

/// Build the raw mesh: cells in VTK order, the fields of the chosen step, the tag fields.
fn finish(m: Msh, opts: &ReadOptions) -> Result<RawMesh> {
    let path = m.c.path;
    let mut cells = Cells::default();
    let all_tets = m.vols.iter().all(|v| v.ty == 4);
    let mut ids = Vec::new();
    if all_tets {
        let mut tets = Vec::with_capacity(m.vols.len());
        for v in &m.vols {
            m.cell_ids(v, &mut ids)?;
            tets.push([ids[0], ids[1], ids[2], ids[3]]);
        }
        cells = Cells::from_tets(tets);
    } else {
        for v in &m.vols {
            m.cell_ids(v, &mut ids)?;
            let t = element_type(v.ty).and_then(|t| t.vtk).map_or(0, |x| x.0);
            cells.push(CellKind::from_vtk(t), &ids);
        }
    }
    // Time steps: the distinct step tags of all sections.
    let mut steps: Vec<i64> = m.sections.iter().map(|s| s.step).collect();
    steps.sort_unstable();
    steps.dedup();
    let (chosen, time_step) = if steps.len() > 1 {
        let i = opts
            .pick_step(steps.len())
            .map_err(|e| Error::parse(path, Location::None, e))?;
        // The time of a step: that of its first section.
        let mut first_time: HashMap<i64, Option<f64>> = HashMap::new();
        for s in &m.sections {
            super::work::step();
            first_time.entry(s.step).or_insert(s.time);
        }
        let times = steps
            .iter()
            .map(|&st| {
                super::work::step();
                first_time.get(&st).copied().flatten().unwrap_or(st as f64)
            })
            .collect();
        (steps[i], Some(StepInfo { index: i, times }))
    } else {
        if let Some(i) = opts.time_step.filter(|&i| i > 0) {
            return Err(Error::parse(
                path,
                Location::None,
                format!("time step {i} asked for, but the file has no time steps"),
            ));
        }
        (steps.first().copied().unwrap_or(0), None)
    };
    let mut point_fields = Vec::new();
    let mut cell_fields = Vec::new();
    for v in views(&m.sections) {
        let pick = v
            .sections
            .iter()
            .rev()
            .find(|&&j| m.sections[j].step <= chosen)
            .copied();
        let f = match pick {
            Some(j) => m.field(&m.sections[j], v.name)?,
            None => {
                // The view starts after the chosen step: no values yet.
                let s = &m.sections[v.sections[0]];
                let n = if v.on == On::Elements {
                    m.vols.len()
                } else {
                    m.points.len()
                };
                RawField {
                    name: v.name,
                    components: s.components,
                    values: vec![f64::NAN; n * s.components],
                }
            }
        };
        if v.on == On::Elements {
            cell_fields.push(f);
        } else {
            point_fields.push(f);
        }
    }
    if m.vols.iter().any(|v| v.physical.is_some()) {
        cell_fields.push(RawField {
            name: "gmsh:physical".into(),
            components: 1,
            values: m
                .vols
                .iter()
                .map(|v| v.physical.unwrap_or(0) as f64)
                .collect(),
        });
    }
    if m.vols.iter().any(|v| v.entity.is_some()) {
        cell_fields.push(RawField {
            name: "gmsh:geometrical".into(),
            components: 1,
            values: m
                .vols
                .iter()
                .map(|v| v.entity.unwrap_or(0) as f64)
                .collect(),
        });
    }
    Ok(RawMesh {
        points: m.points,
        cells,
        point_fields,
        cell_fields,
        skipped: m.skipped,
        time_step,
        active_scalars: None,
    })
}

/// The `$MeshFormat` header after its keyword.
struct Format {
    version: u8,
    binary: bool,
    big: bool,
    size_t: usize,
}

/// Reads a `$MeshFormat` header (version, file type, data size, and in binary files the
/// integer 1 that gives the byte order), leaving the cursor before `$EndMeshFormat`.
fn format(c: &mut Cursor) -> Result<Format> {
    let ver = c.expect("the format version")?;
    let version = match ver {
        "2" | "2.0" | "2.1" | "2.2" => 0,
        "4" | "4.0" => 40,
        "4.1" => 41,
        v => {
            return Err(c.err(format!(
                "MSH version {} is not supported; expected 2.x, 4.0 or 4.1",
                short(v)
            )))
        }
    };
    let binary = match c.parse::<i64>("the file type (0 ASCII, 1 binary)")? {
        0 => false,
        1 => true,
        t => return Err(c.err(format!("file type {t}; expected 0 (ASCII) or 1 (binary)"))),
    };
    let ds: usize = c.parse("the data size")?;
    if !(ds == 8 || (version == 41 && ds == 4)) {
        return Err(c.err(format!("data size {ds}; expected 8")));
    }
    let mut big = false;
    if binary {
        c.end_line();
        c.byte_locs = true;
        let one = c.take(4, "the binary one")?;
        let a: [u8; 4] = one.try_into().unwrap_or([0; 4]);
        big = match (i32::from_le_bytes(a), i32::from_be_bytes(a)) {
            (1, _) => false,
            (_, 1) => true,
            _ => {
                return Err(c.err(
                    "the binary integer 1 after the format line is not 1 in either byte order",
                ))
            }
        };
    }
    // (ASCII parts are checked token by token: a later part may be binary.)
    Ok(Format {
        version,
        binary,
        big,
        size_t: ds,
    })
}

/// The position of `word` in `hay` where it is followed by whitespace or the end.
fn find_word(hay: &[u8], word: &[u8]) -> Option<usize> {
    let mut from = 0;
    while let Some(i) = hay.get(from..).and_then(|h| super::text::find(h, word)) {
        let at = from + i;
        if hay
            .get(at + word.len())
            .is_none_or(|c| c.is_ascii_whitespace())
        {
            return Some(at);
        }
        from = at + 1;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::{TagMap, TagSet};

    #[test]
    fn tag_maps_keep_dense_sparse_negative_and_huge_tags() {
        let mut m = TagMap::default();
        // A huge tag first (sparse), then dense ones whose table grows over 5000.
        assert!(m.insert(1 << 40, 7));
        assert!(m.insert(-3, 8));
        assert!(m.insert(5000, 9));
        for t in 1..=6000i64 {
            if t != 5000 {
                assert!(m.insert(t, t as u32 + 100));
            }
        }
        assert!(!m.insert(5000, 1), "a repeat is refused");
        assert!(!m.insert(1 << 40, 1));
        assert_eq!(m.get(1 << 40), Some(7));
        assert_eq!(m.get(-3), Some(8));
        assert_eq!(m.get(5000), Some(9));
        assert_eq!(m.get(1), Some(101));
        assert_eq!(m.get(6000), Some(6100));
        assert_eq!(m.get(0), None);
        assert_eq!(m.get(6001), None);
        assert_eq!(m.get(i64::MIN), None);
        assert!(m.dense.len() <= 2 * m.len + 4096);
        // u32::MAX cannot be a dense entry: it goes to the map.
        assert!(m.insert(7000, u32::MAX));
        assert_eq!(m.get(7000), Some(u32::MAX));
        let mut s = TagSet::default();
        assert!(s.insert(2) && s.insert(-2) && !s.insert(2));
        assert!(s.contains(-2) && !s.contains(3));
    }
}
