//! The format-neutral data every mesh source produces (readers, the generator, solvers
//! handing over arrays) before validation: points, a general cell list and fields.

/// A field as read from a file, before validation. `values.len() == n * components`
/// where `n` is the number of points (point data) or cells (cell data); values are stored
/// tuple by tuple (x0 y0 z0 x1 y1 z1 …).
#[derive(Debug, Clone, PartialEq)]
pub struct RawField {
    /// The name as given in the file (TetGen attributes: see the TetGen reader).
    pub name: String,
    /// Number of components per tuple (1 for scalars, 3 for vectors, …).
    pub components: usize,
    /// The values, `n * components` of them.
    pub values: Vec<f64>,
}

/// The kind of a cell, with VTK's numbering and node order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellKind {
    /// Linear tetrahedron (VTK type 10), 4 vertices.
    Tetra,
    /// Any other VTK cell type, kept with its number; [`super::cells::tetrahedralize`] says
    /// which ones it can split into tets.
    Vtk(u8),
}

impl CellKind {
    /// The kind of VTK cell type `t`.
    pub fn from_vtk(t: u8) -> CellKind {
        match t {
            10 => CellKind::Tetra,
            t => CellKind::Vtk(t),
        }
    }
    /// The VTK cell type number.
    pub fn vtk_type(self) -> u8 {
        match self {
            CellKind::Tetra => 10,
            CellKind::Vtk(t) => t,
        }
    }
    /// VTK's name of the cell type, where known.
    pub fn name(self) -> Option<&'static str> {
        vtk_cell_name(self.vtk_type() as i64)
    }
}

/// The name of a VTK cell type, where known.
pub fn vtk_cell_name(t: i64) -> Option<&'static str> {
    Some(match t {
        0 => "empty cell",
        1 => "vertex",
        2 => "poly-vertex",
        3 => "line",
        4 => "poly-line",
        5 => "triangle",
        6 => "triangle strip",
        7 => "polygon",
        8 => "pixel",
        9 => "quad",
        10 => "tetra",
        11 => "voxel",
        12 => "hexahedron",
        13 => "wedge",
        14 => "pyramid",
        15 => "pentagonal prism",
        16 => "hexagonal prism",
        21 => "quadratic edge",
        22 => "quadratic triangle",
        23 => "quadratic quad",
        24 => "quadratic tetra",
        25 => "quadratic hexahedron",
        26 => "quadratic wedge",
        27 => "quadratic pyramid",
        28 => "biquadratic quad",
        29 => "triquadratic hexahedron",
        30 => "quadratic linear quad",
        31 => "quadratic linear wedge",
        32 => "biquadratic quadratic wedge",
        33 => "biquadratic quadratic hexahedron",
        34 => "biquadratic triangle",
        35 => "cubic line",
        36 => "quadratic polygon",
        37 => "triquadratic pyramid",
        42 => "polyhedron",
        68 => "Lagrange curve",
        69 => "Lagrange triangle",
        70 => "Lagrange quadrilateral",
        71 => "Lagrange tetrahedron",
        72 => "Lagrange hexahedron",
        73 => "Lagrange wedge",
        74 => "Lagrange pyramid",
        75 => "Bezier curve",
        76 => "Bezier triangle",
        77 => "Bezier quadrilateral",
        78 => "Bezier tetrahedron",
        79 => "Bezier hexahedron",
        80 => "Bezier wedge",
        81 => "Bezier pyramid",
        _ => return None,
    })
}

/// A number of cells of one kind ([`Cells::kind_counts`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KindCount {
    /// The kind.
    pub kind: CellKind,
    /// How many.
    pub count: usize,
}

/// The cells of a raw mesh in file order: a kind and the vertex ids (0-based, VTK's node
/// order) of each. A list of linear tets only (the common case) is stored as tets, with no
/// per-cell overhead.
#[derive(Debug, Clone, PartialEq)]
pub struct Cells {
    store: Store,
}

#[derive(Debug, Clone, PartialEq)]
enum Store {
    Tets(Vec<[u32; 4]>),
    Mixed {
        kinds: Vec<CellKind>,
        /// `ids[offsets[i]..offsets[i + 1]]` are cell `i`'s vertices.
        offsets: Vec<usize>,
        ids: Vec<u32>,
    },
}

impl Default for Cells {
    fn default() -> Self {
        Cells::from_tets(Vec::new())
    }
}

impl Cells {
    /// How many cells of each kind, in order of first appearance.
    pub fn kind_counts(&self) -> Vec<KindCount> {
        let mut out: Vec<KindCount> = Vec::new();
        match &self.store {
            Store::Tets(t) if t.is_empty() => {}
            Store::Tets(t) => out.push(KindCount {
                kind: CellKind::Tetra,
                count: t.len(),
            }),
            Store::Mixed { kinds, .. } => {
                for &k in kinds {
                    match out.iter_mut().find(|c| c.kind == k) {
                        Some(c) => c.count += 1,
                        None => out.push(KindCount { kind: k, count: 1 }),
                    }
                }
            }
        }
        out
    }
    /// A list of linear tets.
    pub fn from_tets(tets: Vec<[u32; 4]>) -> Cells {
        Cells {
            store: Store::Tets(tets),
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        match &self.store {
            Store::Tets(t) => t.len(),
            Store::Mixed { kinds, .. } => kinds.len(),
        }
    }

    /// True when there are no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Append a cell.
    pub fn push(&mut self, kind: CellKind, ids: &[u32]) {
        if let (Store::Tets(t), CellKind::Tetra, [a, b, c, d]) = (&mut self.store, kind, ids) {
            t.push([*a, *b, *c, *d]);
            return;
        }
        self.make_mixed();
        if let Store::Mixed {
            kinds,
            offsets,
            ids: all,
        } = &mut self.store
        {
            kinds.push(kind);
            all.extend_from_slice(ids);
            offsets.push(all.len());
        }
    }

    fn make_mixed(&mut self) {
        if let Store::Tets(t) = &mut self.store {
            let t = std::mem::take(t);
            let mut offsets = Vec::with_capacity(t.len() + 1);
            offsets.push(0);
            offsets.extend((1..=t.len()).map(|i| 4 * i));
            self.store = Store::Mixed {
                kinds: vec![CellKind::Tetra; t.len()],
                offsets,
                ids: t.into_iter().flatten().collect(),
            };
        }
    }

    /// Cell `i`: its kind and vertex ids.
    pub fn get(&self, i: usize) -> Option<(CellKind, &[u32])> {
        match &self.store {
            Store::Tets(t) => t.get(i).map(|c| (CellKind::Tetra, &c[..])),
            Store::Mixed {
                kinds,
                offsets,
                ids,
            } => Some((*kinds.get(i)?, ids.get(offsets[i]..offsets[i + 1])?)),
        }
    }

    /// Every cell in order.
    pub fn iter(&self) -> impl Iterator<Item = (CellKind, &[u32])> + '_ {
        (0..self.len()).filter_map(move |i| self.get(i))
    }

    /// The cells as linear tets, when every cell is one.
    pub fn tets(&self) -> Option<&[[u32; 4]]> {
        match &self.store {
            Store::Tets(t) => Some(t),
            Store::Mixed { .. } => None,
        }
    }

    /// The tet list for editing, when every cell is a linear tet.
    pub fn tets_mut(&mut self) -> Option<&mut Vec<[u32; 4]>> {
        match &mut self.store {
            Store::Tets(t) => Some(t),
            Store::Mixed { .. } => None,
        }
    }

    /// All vertex ids of all cells (for range checks and welding).
    pub fn ids_mut(&mut self) -> &mut [u32] {
        match &mut self.store {
            Store::Tets(t) => t.as_flattened_mut(),
            Store::Mixed { ids, .. } => ids,
        }
    }

    /// Keep the cells for which `keep(i)` is true (in order).
    pub fn retain_indices(&mut self, keep: impl Fn(usize) -> bool) {
        match &mut self.store {
            Store::Tets(t) => {
                let mut i = 0;
                t.retain(|_| {
                    i += 1;
                    keep(i - 1)
                });
            }
            Store::Mixed { .. } => {
                let old = std::mem::take(self);
                for (i, (k, ids)) in old.iter().enumerate() {
                    if keep(i) {
                        self.push(k, ids);
                    }
                }
            }
        }
    }
}

impl Cells {
    /// Replace every vertex id `v` by `f(v)` (a polyhedron's face stream keeps its counts).
    pub fn map_vertex_ids(&mut self, f: impl Fn(u32) -> u32) {
        match &mut self.store {
            Store::Tets(t) => {
                for v in t.as_flattened_mut() {
                    *v = f(*v);
                }
            }
            Store::Mixed {
                kinds,
                offsets,
                ids,
            } => {
                for (c, kind) in kinds.iter().enumerate() {
                    let Some(cell) = ids.get_mut(offsets[c]..offsets[c + 1]) else {
                        continue;
                    };
                    if kind.vtk_type() != POLYHEDRON {
                        cell.iter_mut().for_each(|v| *v = f(*v));
                        continue;
                    }
                    // n_faces, (n, ids…)…
                    let mut i = 1;
                    while i < cell.len() {
                        let n = cell[i] as usize;
                        let end = (i + 1).saturating_add(n).min(cell.len());
                        cell[i + 1..end].iter_mut().for_each(|v| *v = f(*v));
                        i = end;
                    }
                }
            }
        }
    }
}

/// VTK's polyhedron type number (its ids are a face stream).
const POLYHEDRON: u8 = 42;

/// The vertex ids a cell of `kind` with ids `ids` uses (a polyhedron's face stream
/// `n_faces, (n, ids…)…` holds counts too, which are left out).
pub(crate) fn vertex_ids(kind: CellKind, ids: &[u32]) -> Box<dyn Iterator<Item = u32> + '_> {
    if kind.vtk_type() != POLYHEDRON {
        return Box::new(ids.iter().copied());
    }
    let mut out = Vec::new();
    let mut i = 1;
    while i < ids.len() {
        let n = ids[i] as usize;
        out.extend(ids.iter().skip(i + 1).take(n).copied());
        i = i.saturating_add(n + 1);
    }
    Box::new(out.into_iter())
}

impl From<Vec<[u32; 4]>> for Cells {
    fn from(t: Vec<[u32; 4]>) -> Self {
        Cells::from_tets(t)
    }
}

/// Cells a reader left out because they are not volumes (Gmsh and VTK files carry the
/// boundary's triangles, lines and points beside the volume cells).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Skipped {
    /// 0-D cells (vertices).
    pub points: usize,
    /// 1-D cells (lines).
    pub lines: usize,
    /// 2-D cells (triangles, quads, polygons).
    pub surfaces: usize,
    /// Ghost cells: VTK cells flagged in `vtkGhostType` as duplicates of another piece's
    /// cells or as hidden ([`crate::io::ghosts`]).
    pub ghosts: usize,
}

impl Skipped {
    /// Count one cell of dimension `dim` (0, 1 or 2).
    pub fn add(&mut self, dim: u8) {
        match dim {
            0 => self.points += 1,
            1 => self.lines += 1,
            _ => self.surfaces += 1,
        }
    }
    /// Add another count.
    pub fn merge(&mut self, o: &Skipped) {
        self.points += o.points;
        self.lines += o.lines;
        self.surfaces += o.surfaces;
        self.ghosts += o.ghosts;
    }
    /// All lower-dimensional cells (ghosts are not counted: they are volumes, left out
    /// because another piece has them).
    pub fn total(&self) -> usize {
        self.points + self.lines + self.surfaces
    }
    /// [`Skipped::describe`] followed by the ghost cells dropped, `None` when neither.
    pub fn describe_with_ghosts(&self) -> Option<String> {
        let ghosts = (self.ghosts > 0).then(|| {
            format!(
                "dropped {} ghost cell{} (vtkGhostType)",
                self.ghosts,
                if self.ghosts == 1 { "" } else { "s" }
            )
        });
        match (self.describe(), ghosts) {
            (Some(a), Some(b)) => Some(format!("{a}; {b}")),
            (a, b) => a.or(b),
        }
    }
    /// A line for a warning, `None` when nothing was skipped.
    pub fn describe(&self) -> Option<String> {
        let parts: Vec<String> = [
            (self.surfaces, "surface"),
            (self.lines, "line"),
            (self.points, "point"),
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, w)| format!("{n} {w} cell{}", if *n == 1 { "" } else { "s" }))
        .collect();
        (!parts.is_empty()).then(|| {
            format!(
                "skipped {} (only volume cells are rendered)",
                parts.join(", ")
            )
        })
    }
}

/// A mesh as read from a file (or handed over by a solver): positions, cells (0-based
/// vertex ids, in file order, not yet re-oriented) and fields. Readers check the structure
/// of the file (counts, encodings, cell types) but not the geometry; `Mesh::from_raw`
/// decomposes the cells into tets ([`super::cells`]) and validates the rest.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawMesh {
    /// Vertex positions in world units.
    pub points: Vec<[f64; 3]>,
    /// The cells.
    pub cells: Cells,
    /// Fields defined on points (linear inside each tet).
    pub point_fields: Vec<RawField>,
    /// Fields defined on cells (constant per cell, inherited by its tets), one tuple per
    /// cell of `cells`.
    pub cell_fields: Vec<RawField>,
    /// Cells the reader left out (not volumes), with their cell data.
    pub skipped: Skipped,
    /// For files holding several time steps (Gmsh views, Exodus II variables): which one the
    /// fields are from. `None` for files without time steps.
    pub time_step: Option<StepInfo>,
    /// The field the file declares as its active scalars (VTK: `<PointData Scalars=…>` /
    /// `<CellData Scalars=…>`, legacy `SCALARS`; PyVista's `active_scalars_name`), the
    /// point data's when both are declared; `None` when the file declares none. Readers
    /// keep the name only when a field of that name was read.
    pub active_scalars: Option<String>,
}

/// The time step a reader took the fields from, among those of the file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepInfo {
    /// The step read, 0-based, `< times.len()`.
    pub index: usize,
    /// The time of every step of the file, in the file's units and order (the step number
    /// when the file gives no time).
    pub times: Vec<f64>,
}

impl RawMesh {
    /// A raw mesh of linear tets without fields.
    pub fn from_tets(points: Vec<[f64; 3]>, tets: Vec<[u32; 4]>) -> RawMesh {
        RawMesh {
            points,
            cells: Cells::from_tets(tets),
            ..RawMesh::default()
        }
    }
}
