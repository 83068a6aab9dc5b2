//! Cells into tets: the one place a cell kind is decomposed. A new kind is one arm of
//! `decompose`.
//!
//! **Conforming by construction.** Every polygonal face is triangulated by a rule that
//! depends only on its vertex ids, so the two cells sharing a face split it the same way:
//! a face is fanned from its smallest global vertex id (for a quad: the diagonal through its
//! smallest id, the rule of Dompierre et al. 1999, "How to subdivide pyramids, prisms and
//! hexahedra into tetrahedra"). A linear cell is then split by *pulling* its smallest-id
//! vertex `v`: one tet from `v` to every triangle of every face that does not contain `v`.
//! The faces that contain `v` are fanned from `v` by the cells on both sides (it is their
//! smallest id too), so the split conforms; for a convex cell the tets tile it exactly (no
//! Steiner point is ever needed): a hexahedron gives 6 tets, a wedge 3, a pyramid 2, a
//! pentagonal or hexagonal prism and a polyhedron one tet per face triangle not at `v`.
//! Tets with a repeated vertex (degenerate cells with collapsed nodes) are dropped.
//!
//! **Quadratic cells.** A 10-node tet becomes its 8 linear sub-tets (4 at the corners, the
//! inner octahedron split along its shortest diagonal). The 20-node hexahedron, 15-node
//! wedge and 13-node pyramid (and the 27-, 24-, 18- and 19-node ones by their first 20,
//! 20, 15, 13 nodes) keep their mid-edge nodes: each face is cut into its corner triangles and its
//! inner polygon of mid-edge nodes (fanned from its smallest id), and every face triangle
//! is joined to one new point per cell, at the mean of the cell's mid-edge nodes with their
//! mean value. Lagrange and Bézier cells give their corners (linear: their edge-node order
//! changed between VTK versions, so only the corners are unambiguous); the exception is the
//! order-2 Lagrange tetrahedron, which is a 10-node tet. The 12-node wedge gives its corners.
//!
//! Node orders are VTK's (readers of other formats convert).

use super::raw::{CellKind, Cells};
use crate::base::error::{Error, Result};

/// The tets of a cell list, for each tet the input cell it came from (`None` when every
/// cell is one tet, so tet `i` is cell `i`), and the points added inside cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Tetrahedralization {
    /// Tets, 4 vertex ids each (new points numbered after the input's).
    pub tets: Vec<[u32; 4]>,
    /// Input cell of each tet, when the cells were not all tets.
    pub cell_of_tet: Option<Vec<u32>>,
    /// Points added inside cells, each at the mean of these input points (position and
    /// values); point `n_points + k` is `new_points[k]`.
    pub new_points: Vec<Vec<u32>>,
}

/// VTK cell type numbers.
pub mod vtk {
    /// Vertex.
    pub const VERTEX: u8 = 1;
    /// Tetrahedron.
    pub const TETRA: u8 = 10;
    /// Voxel (axis-aligned hexahedron, lexicographic node order).
    pub const VOXEL: u8 = 11;
    /// Hexahedron.
    pub const HEXAHEDRON: u8 = 12;
    /// Wedge (triangular prism).
    pub const WEDGE: u8 = 13;
    /// Pyramid.
    pub const PYRAMID: u8 = 14;
    /// Pentagonal prism.
    pub const PENTAGONAL_PRISM: u8 = 15;
    /// Hexagonal prism.
    pub const HEXAGONAL_PRISM: u8 = 16;
    /// 10-node tetrahedron.
    pub const QUADRATIC_TETRA: u8 = 24;
    /// 20-node hexahedron.
    pub const QUADRATIC_HEXAHEDRON: u8 = 25;
    /// 15-node wedge.
    pub const QUADRATIC_WEDGE: u8 = 26;
    /// 13-node pyramid.
    pub const QUADRATIC_PYRAMID: u8 = 27;
    /// 27-node hexahedron.
    pub const TRIQUADRATIC_HEXAHEDRON: u8 = 29;
    /// 18-node wedge.
    pub const BIQUADRATIC_QUADRATIC_WEDGE: u8 = 32;
    /// 24-node hexahedron.
    pub const BIQUADRATIC_QUADRATIC_HEXAHEDRON: u8 = 33;
    /// 12-node wedge (mid-edge nodes on the triangles only).
    pub const QUADRATIC_LINEAR_WEDGE: u8 = 31;
    /// 19-node pyramid.
    pub const TRIQUADRATIC_PYRAMID: u8 = 37;
    /// Polyhedron: its ids are a face stream `n_faces, (n, ids…)…`.
    pub const POLYHEDRON: u8 = 42;
    /// Lagrange tetrahedron.
    pub const LAGRANGE_TETRAHEDRON: u8 = 71;
    /// Lagrange hexahedron.
    pub const LAGRANGE_HEXAHEDRON: u8 = 72;
    /// Lagrange wedge.
    pub const LAGRANGE_WEDGE: u8 = 73;
    /// Lagrange pyramid.
    pub const LAGRANGE_PYRAMID: u8 = 74;
    /// Bézier tetrahedron.
    pub const BEZIER_TETRAHEDRON: u8 = 78;
    /// Bézier hexahedron.
    pub const BEZIER_HEXAHEDRON: u8 = 79;
    /// Bézier wedge.
    pub const BEZIER_WEDGE: u8 = 80;
    /// Bézier pyramid.
    pub const BEZIER_PYRAMID: u8 = 81;
}

/// The dimension of a VTK cell type (0 points, 1 lines, 2 surfaces, 3 volumes), `None` for
/// unknown types.
pub fn vtk_dimension(t: u8) -> Option<u8> {
    Some(match t {
        0 => 0,
        1 | 2 => 0,
        3 | 4 | 21 | 35 | 68 | 75 => 1,
        5..=9 | 22 | 23 | 28 | 30 | 34 | 36 | 69 | 70 | 76 | 77 => 2,
        10..=16 | 24..=27 | 29 | 31..=33 | 37 | 42 | 71..=74 | 78..=81 => 3,
        _ => return None,
    })
}

/// The number of vertices of a VTK cell type that has a fixed number (`None` for the
/// kinds of any size: polygons, poly-lines, polyhedra, Lagrange and Bézier cells, and for
/// unknown types).
pub fn vtk_vertex_count(t: u8) -> Option<usize> {
    Some(match t {
        1 => 1,
        3 => 2,
        5 => 3,
        8 | 9 => 4,
        10 => 4,
        11 | 12 => 8,
        13 => 6,
        14 => 5,
        15 => 10,
        16 => 12,
        21 => 3,
        22 => 6,
        23 => 8,
        24 => 10,
        25 => 20,
        26 => 15,
        27 => 13,
        28 => 9,
        29 => 27,
        30 => 7,
        31 => 12,
        32 => 18,
        33 => 24,
        34 => 6,
        35 => 4,
        36 => 7,
        37 => 19,
        _ => return None,
    })
}

/// Split `cells` into tets (see the module documentation). `points` gives the positions
/// (for the 10-node tet's diagonal); cells of a kind without a decomposition are an error
/// naming the kind, their count and the first one.
pub fn tetrahedralize(cells: Cells, points: &[[f64; 3]]) -> Result<Tetrahedralization> {
    if let Some(t) = cells.tets() {
        return Ok(Tetrahedralization {
            tets: t.to_vec(),
            cell_of_tet: None,
            new_points: Vec::new(),
        });
    }
    // A polyhedron of a few faces with many vertices each gives many tets: the most the
    // cells can give is charged before any is made.
    let bound: u128 = cells.iter().map(|(k, ids)| max_tets(k, ids) as u128).sum();
    crate::base::budget::check_items(
        || {
            format!(
                "splitting {} cells into up to {bound} tetrahedra",
                cells.len()
            )
        },
        bound,
        TET_BYTES,
    )?;
    let capacity = (cells.len() * 6).min(bound as usize);
    let mut tets = Vec::with_capacity(capacity);
    let mut cell_of_tet = Vec::with_capacity(capacity);
    let mut new_points = Vec::new();
    let mut unknown: Option<(usize, CellKind, usize, usize)> = None;
    let n_points = points.len() as u32;
    for (i, (kind, ids)) in cells.iter().enumerate() {
        let before = tets.len();
        let mut out = Out {
            tets: &mut tets,
            new_points: &mut new_points,
            n_points,
        };
        if !decompose(kind, ids, points, &mut out) {
            match &mut unknown {
                Some((_, _, _, n)) => *n += 1,
                None => unknown = Some((i, kind, ids.len(), 1)),
            }
            continue;
        }
        cell_of_tet.extend(std::iter::repeat_n(i as u32, tets.len() - before));
    }
    if let Some((first, kind, nv, n)) = unknown {
        let name = kind.name().map(|n| format!(" ({n})")).unwrap_or_default();
        return Err(Error::Mesh(format!(
            "{n} cells cannot be split into tetrahedra (an unsupported kind or a wrong vertex count), first cell {first}: VTK type {}{name} with {nv} vertices",
            kind.vtk_type()
        )));
    }
    Ok(Tetrahedralization {
        tets,
        cell_of_tet: Some(cell_of_tet),
        new_points,
    })
}

/// Bytes of one tet of a split: its 4 vertex ids and its cell.
const TET_BYTES: u128 = 16 + 4;

/// The most tets [`decompose`] makes of one cell (0 for kinds it cannot split): a fixed
/// number per kind, and for a polyhedron one per triangle of its fanned faces.
fn max_tets(kind: CellKind, ids: &[u32]) -> usize {
    use vtk::*;
    match kind.vtk_type() {
        TETRA => 1,
        HEXAHEDRON | VOXEL | LAGRANGE_HEXAHEDRON | BEZIER_HEXAHEDRON => 6,
        WEDGE | QUADRATIC_LINEAR_WEDGE | LAGRANGE_WEDGE | BEZIER_WEDGE => 3,
        PYRAMID | LAGRANGE_PYRAMID | BEZIER_PYRAMID => 2,
        PENTAGONAL_PRISM => 16,
        HEXAGONAL_PRISM => 20,
        QUADRATIC_TETRA | LAGRANGE_TETRAHEDRON | BEZIER_TETRAHEDRON => 8,
        QUADRATIC_HEXAHEDRON | TRIQUADRATIC_HEXAHEDRON | BIQUADRATIC_QUADRATIC_HEXAHEDRON => 36,
        QUADRATIC_WEDGE | BIQUADRATIC_QUADRATIC_WEDGE => 26,
        QUADRATIC_PYRAMID | TRIQUADRATIC_PYRAMID => 22,
        POLYHEDRON => polyhedron_triangles(ids),
        _ => 0,
    }
}

/// The triangles of the faces of a polyhedron face stream `n_faces, (n, ids…)…` (a stream
/// that does not parse counts what it holds).
fn polyhedron_triangles(stream: &[u32]) -> usize {
    let mut rest = stream.get(1..).unwrap_or(&[]);
    let mut n = 0usize;
    while let Some((&k, r)) = rest.split_first() {
        let k = (k as usize).min(r.len());
        n += k.saturating_sub(2);
        rest = &r[k..];
    }
    n
}

/// Where one cell's tets go.
struct Out<'a> {
    tets: &'a mut Vec<[u32; 4]>,
    new_points: &'a mut Vec<Vec<u32>>,
    n_points: u32,
}

impl Out<'_> {
    /// Add a tet unless it repeats a vertex.
    fn tet(&mut self, t: [u32; 4]) {
        if (0..4).all(|i| (i + 1..4).all(|j| t[i] != t[j])) {
            self.tets.push(t);
        }
    }
    /// Add a point inside the cell at the mean of `ids`; its id.
    fn point(&mut self, ids: Vec<u32>) -> u32 {
        self.new_points.push(ids);
        self.n_points + self.new_points.len() as u32 - 1
    }
}

const HEX_FACES: [&[usize]; 6] = [
    &[0, 4, 7, 3],
    &[1, 2, 6, 5],
    &[0, 1, 5, 4],
    &[3, 7, 6, 2],
    &[0, 3, 2, 1],
    &[4, 5, 6, 7],
];
const WEDGE_FACES: [&[usize]; 5] = [
    &[0, 1, 2],
    &[3, 5, 4],
    &[0, 3, 4, 1],
    &[1, 4, 5, 2],
    &[2, 5, 3, 0],
];
const PYRAMID_FACES: [&[usize]; 5] = [
    &[0, 3, 2, 1],
    &[0, 1, 4],
    &[1, 2, 4],
    &[2, 3, 4],
    &[3, 0, 4],
];

/// VTK's voxel node order as a hexahedron.
const VOXEL_AS_HEX: [usize; 8] = [0, 1, 3, 2, 4, 5, 7, 6];

/// Mid-edge node of each edge `(a, b)` of the quadratic kinds, in VTK's order.
const QHEX_EDGES: [(usize, usize); 12] = [
    (0, 1),
    (1, 2),
    (2, 3),
    (3, 0),
    (4, 5),
    (5, 6),
    (6, 7),
    (7, 4),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];
const QWEDGE_EDGES: [(usize, usize); 9] = [
    (0, 1),
    (1, 2),
    (2, 0),
    (3, 4),
    (4, 5),
    (5, 3),
    (0, 3),
    (1, 4),
    (2, 5),
];
const QPYRAMID_EDGES: [(usize, usize); 8] = [
    (0, 1),
    (1, 2),
    (2, 3),
    (3, 0),
    (0, 4),
    (1, 4),
    (2, 4),
    (3, 4),
];

/// Append the tets of one cell; false when the kind (or its vertex count) has no
/// decomposition.
fn decompose(kind: CellKind, ids: &[u32], points: &[[f64; 3]], out: &mut Out) -> bool {
    use vtk::*;
    let t = kind.vtk_type();
    let n = ids.len();
    match (t, n) {
        (TETRA, 4) => {
            out.tet([ids[0], ids[1], ids[2], ids[3]]);
            true
        }
        (HEXAHEDRON, 8) => pull(ids, &HEX_FACES, out),
        (VOXEL, 8) => {
            let h = VOXEL_AS_HEX.map(|k| ids[k]);
            pull(&h, &HEX_FACES, out)
        }
        (WEDGE, 6) => pull(ids, &WEDGE_FACES, out),
        (PYRAMID, 5) => pull(ids, &PYRAMID_FACES, out),
        (PENTAGONAL_PRISM, 10) | (HEXAGONAL_PRISM, 12) => {
            let m = n / 2;
            let bottom: Vec<usize> = (0..m).collect();
            let top: Vec<usize> = (m..n).rev().collect();
            let sides: Vec<Vec<usize>> = (0..m)
                .map(|i| vec![i, (i + 1) % m, m + (i + 1) % m, m + i])
                .collect();
            let mut faces: Vec<&[usize]> = vec![&bottom, &top];
            faces.extend(sides.iter().map(|s| s.as_slice()));
            pull(ids, &faces, out)
        }
        (QUADRATIC_TETRA, 10) | (LAGRANGE_TETRAHEDRON, 10) => {
            tet10(ids, points, out);
            true
        }
        (QUADRATIC_HEXAHEDRON, 20)
        | (TRIQUADRATIC_HEXAHEDRON, 27)
        | (BIQUADRATIC_QUADRATIC_HEXAHEDRON, 24) => {
            quadratic(&ids[..20], &HEX_FACES, &QHEX_EDGES, out);
            true
        }
        (QUADRATIC_WEDGE, 15) | (BIQUADRATIC_QUADRATIC_WEDGE, 18) => {
            quadratic(&ids[..15], &WEDGE_FACES, &QWEDGE_EDGES, out);
            true
        }
        (QUADRATIC_PYRAMID, 13) | (TRIQUADRATIC_PYRAMID, 19) => {
            quadratic(&ids[..13], &PYRAMID_FACES, &QPYRAMID_EDGES, out);
            true
        }
        (QUADRATIC_LINEAR_WEDGE, 12) => pull(&ids[..6], &WEDGE_FACES, out),
        (LAGRANGE_TETRAHEDRON | BEZIER_TETRAHEDRON, n) if n >= 4 => {
            out.tet([ids[0], ids[1], ids[2], ids[3]]);
            true
        }
        (LAGRANGE_HEXAHEDRON | BEZIER_HEXAHEDRON, n) if n >= 8 => pull(&ids[..8], &HEX_FACES, out),
        (LAGRANGE_WEDGE | BEZIER_WEDGE, n) if n >= 6 => pull(&ids[..6], &WEDGE_FACES, out),
        (LAGRANGE_PYRAMID | BEZIER_PYRAMID, n) if n >= 5 => pull(&ids[..5], &PYRAMID_FACES, out),
        (POLYHEDRON, _) => polyhedron(ids, out),
        _ => false,
    }
}

/// The triangles of face polygon `f` (global ids): a fan from its smallest id.
fn fan(f: &[u32], tris: &mut Vec<[u32; 3]>) {
    let Some(k) = (0..f.len()).min_by_key(|&i| f[i]) else {
        return;
    };
    let n = f.len();
    for j in 1..n.saturating_sub(1) {
        tris.push([f[k], f[(k + j) % n], f[(k + j + 1) % n]]);
    }
}

/// Pull the cell's smallest-id vertex over the faces that do not contain it (local faces
/// `faces` over `ids`).
fn pull(ids: &[u32], faces: &[&[usize]], out: &mut Out) -> bool {
    let faces: Vec<Vec<u32>> = faces
        .iter()
        .map(|f| f.iter().map(|&l| ids[l]).collect())
        .collect();
    pull_global(ids, &faces, out)
}

/// [`pull`] with faces as global ids.
fn pull_global(ids: &[u32], faces: &[Vec<u32>], out: &mut Out) -> bool {
    let Some(&apex) = ids.iter().min() else {
        return false;
    };
    let mut tris = Vec::new();
    for f in faces {
        if f.contains(&apex) {
            continue;
        }
        tris.clear();
        fan(f, &mut tris);
        for t in &tris {
            out.tet([apex, t[0], t[1], t[2]]);
        }
    }
    true
}

/// A VTK polyhedron: `ids` is its face stream `n_faces, (n, ids…)…`.
fn polyhedron(stream: &[u32], out: &mut Out) -> bool {
    let Some((&nf, mut rest)) = stream.split_first() else {
        return false;
    };
    let mut faces = Vec::with_capacity(nf as usize);
    for _ in 0..nf {
        let Some((&k, r)) = rest.split_first() else {
            return false;
        };
        let k = k as usize;
        if k < 3 || r.len() < k {
            return false;
        }
        faces.push(r[..k].to_vec());
        rest = &r[k..];
    }
    if !rest.is_empty() || faces.len() < 4 {
        return false;
    }
    let mut ids: Vec<u32> = faces.iter().flatten().copied().collect();
    ids.sort_unstable();
    ids.dedup();
    pull_global(&ids, &faces, out)
}

/// The 10-node tet: corner tets and the octahedron of mid-edge nodes split along its
/// shortest diagonal.
fn tet10(ids: &[u32], points: &[[f64; 3]], out: &mut Out) {
    let c = |k: usize| ids[k];
    // Mid-edge nodes: 4 (0,1), 5 (1,2), 6 (2,0), 7 (0,3), 8 (1,3), 9 (2,3).
    out.tet([c(0), c(4), c(6), c(7)]);
    out.tet([c(4), c(1), c(5), c(8)]);
    out.tet([c(6), c(5), c(2), c(9)]);
    out.tet([c(7), c(8), c(9), c(3)]);
    // Opposite pairs and the cycle of the other four around each.
    let choices: [((usize, usize), [usize; 4]); 3] = [
        ((4, 9), [5, 6, 7, 8]),
        ((5, 7), [4, 6, 9, 8]),
        ((6, 8), [4, 5, 9, 7]),
    ];
    let len2 = |a: usize, b: usize| {
        let (p, q) = (points.get(ids[a] as usize), points.get(ids[b] as usize));
        match (p, q) {
            (Some(p), Some(q)) => (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>(),
            _ => f64::INFINITY,
        }
    };
    let best = choices
        .iter()
        .min_by(|x, y| len2(x.0 .0, x.0 .1).total_cmp(&len2(y.0 .0, y.0 .1)))
        .unwrap_or(&choices[0]);
    let ((a, b), ring) = *best;
    for i in 0..4 {
        out.tet([c(a), c(b), c(ring[i]), c(ring[(i + 1) % 4])]);
    }
}

/// A quadratic cell with mid-edge nodes (`ids[corners..]` in the order of `edges`): face
/// triangles joined to a new point at the mean of the mid-edge nodes.
fn quadratic(ids: &[u32], faces: &[&[usize]], edges: &[(usize, usize)], out: &mut Out) {
    let corners = ids.len() - edges.len();
    let mid = |a: usize, b: usize| -> u32 {
        let k = edges
            .iter()
            .position(|&(x, y)| (x, y) == (a, b) || (x, y) == (b, a))
            .unwrap_or(0);
        ids[corners + k]
    };
    let centre = out.point(ids[corners..].to_vec());
    let mut tris = Vec::new();
    for f in faces {
        let m = f.len();
        let mids: Vec<u32> = (0..m).map(|i| mid(f[i], f[(i + 1) % m])).collect();
        tris.clear();
        for i in 0..m {
            tris.push([mids[(i + m - 1) % m], ids[f[i]], mids[i]]);
        }
        fan(&mids, &mut tris);
        for t in &tris {
            out.tet([centre, t[0], t[1], t[2]]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vol6(p: &[[f64; 3]], t: [u32; 4]) -> f64 {
        let v = |i: usize| glam::DVec3::from_array(p[t[i] as usize]);
        (v(1) - v(0)).dot((v(2) - v(0)).cross(v(3) - v(0)))
    }

    /// A unit cube's corners in VTK hexahedron order, with ids permuted so that every
    /// choice of smallest corner and of diagonals occurs over the permutations.
    fn cube() -> Vec<[f64; 3]> {
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
            [0.0, 1.0, 1.0],
        ]
    }

    #[test]
    fn hexahedra_split_into_six_tets_of_the_cell_s_volume_for_any_ids() {
        // Relabel the cube's corners by every rotation of a few id permutations: the split
        // always fills the unit volume with 6 positive-volume (after orientation) tets.
        let base = cube();
        let mut perm: Vec<u32> = (0..8).collect();
        for round in 0..40u32 {
            perm.rotate_left((round % 7 + 1) as usize);
            perm.swap((round % 8) as usize, ((round * 3 + 1) % 8) as usize);
            // Point `perm[k]` is corner k.
            let mut pts = vec![[0.0; 3]; 8];
            for k in 0..8 {
                pts[perm[k] as usize] = base[k];
            }
            let mut c = Cells::default();
            c.push(CellKind::Vtk(vtk::HEXAHEDRON), &perm);
            let t = tetrahedralize(c, &pts).unwrap();
            assert_eq!(t.tets.len(), 6);
            let total: f64 = t.tets.iter().map(|&x| vol6(&pts, x).abs() / 6.0).sum();
            assert!((total - 1.0).abs() < 1e-12, "{perm:?}: volume {total}");
            assert!(t.tets.iter().all(|&x| vol6(&pts, x).abs() > 1e-9));
        }
    }

    #[test]
    fn wedges_pyramids_voxels_and_prisms_fill_their_volume() {
        let cube = cube();
        let cases: Vec<(u8, Vec<u32>, f64, usize)> = vec![
            (vtk::WEDGE, vec![0, 1, 3, 4, 5, 7], 0.5, 3),
            (vtk::PYRAMID, vec![0, 1, 2, 3, 6], 1.0 / 3.0, 2),
            (vtk::VOXEL, vec![0, 1, 3, 2, 4, 5, 7, 6], 1.0, 6),
        ];
        for (t, ids, v, n) in cases {
            let mut c = Cells::default();
            c.push(CellKind::Vtk(t), &ids);
            let s = tetrahedralize(c, &cube).unwrap();
            assert_eq!(s.tets.len(), n, "type {t}");
            let total: f64 = s.tets.iter().map(|&x| vol6(&cube, x).abs() / 6.0).sum();
            assert!((total - v).abs() < 1e-12, "type {t}: {total} vs {v}");
        }
        // A hexagonal prism: 2 hexagons of 4 triangles, 6 quads; pulled from vertex 0.
        let mut pts = Vec::new();
        for z in [0.0, 1.0] {
            for k in 0..6 {
                let a = k as f64 * std::f64::consts::PI / 3.0;
                pts.push([a.cos(), a.sin(), z]);
            }
        }
        let mut c = Cells::default();
        c.push(
            CellKind::Vtk(vtk::HEXAGONAL_PRISM),
            &(0..12).collect::<Vec<u32>>(),
        );
        let s = tetrahedralize(c, &pts).unwrap();
        let total: f64 = s.tets.iter().map(|&x| vol6(&pts, x).abs() / 6.0).sum();
        let area = 1.5 * 3f64.sqrt();
        assert!((total - area).abs() < 1e-12, "{total} vs {area}");
    }

    #[test]
    fn quadratic_cells_keep_their_mid_edge_nodes() {
        // A 10-node tet on the unit corner tet: 8 tets of 1/48 each.
        let mut pts: Vec<[f64; 3]> = vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]];
        let mid = |a: [f64; 3], b: [f64; 3]| {
            [
                0.5 * (a[0] + b[0]),
                0.5 * (a[1] + b[1]),
                0.5 * (a[2] + b[2]),
            ]
        };
        for (a, b) in [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)] {
            pts.push(mid(pts[a], pts[b]));
        }
        let mut c = Cells::default();
        c.push(
            CellKind::Vtk(vtk::QUADRATIC_TETRA),
            &(0..10).collect::<Vec<u32>>(),
        );
        let s = tetrahedralize(c, &pts).unwrap();
        assert_eq!(s.tets.len(), 8);
        for &t in &s.tets {
            assert!((vol6(&pts, t).abs() - 1.0 / 8.0).abs() < 1e-12);
        }
        // A 20-node cube: 36 tets around one new point, volume 1.
        let mut p = cube();
        let corners = p.clone();
        for (a, b) in QHEX_EDGES {
            p.push(mid(corners[a], corners[b]));
        }
        let mut c = Cells::default();
        c.push(
            CellKind::Vtk(vtk::QUADRATIC_HEXAHEDRON),
            &(0..20).collect::<Vec<u32>>(),
        );
        let s = tetrahedralize(c, &p).unwrap();
        assert_eq!(s.new_points, vec![(8..20).collect::<Vec<u32>>()]);
        p.push([0.5, 0.5, 0.5]);
        assert_eq!(s.tets.len(), 36);
        let total: f64 = s.tets.iter().map(|&x| vol6(&p, x).abs() / 6.0).sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
    }

    #[test]
    fn a_quad_face_is_split_alike_from_both_sides() {
        // Two hexahedra sharing the face 1-2-6-5 of the first, listed in different orders.
        let mut p = cube();
        p.extend([
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [2.0, 1.0, 1.0],
            [2.0, 0.0, 1.0],
        ]);
        let mut c = Cells::default();
        c.push(CellKind::Vtk(vtk::HEXAHEDRON), &[4, 5, 6, 7, 0, 1, 2, 3]);
        c.push(CellKind::Vtk(vtk::HEXAHEDRON), &[1, 8, 9, 2, 5, 11, 10, 6]);
        let s = tetrahedralize(c, &p).unwrap();
        // Each shared face triangle appears once from each side.
        let mut faces = std::collections::HashMap::new();
        for t in &s.tets {
            for f in [
                [t[1], t[2], t[3]],
                [t[0], t[2], t[3]],
                [t[0], t[1], t[3]],
                [t[0], t[1], t[2]],
            ] {
                let mut k = f;
                k.sort_unstable();
                *faces.entry(k).or_insert(0) += 1;
            }
        }
        let on_plane = |k: &[u32; 3]| k.iter().all(|&v| (p[v as usize][0] - 1.0).abs() < 1e-12);
        let shared: Vec<_> = faces.iter().filter(|(k, _)| on_plane(k)).collect();
        assert_eq!(shared.len(), 2, "{shared:?}");
        assert!(shared.iter().all(|(_, &n)| n == 2), "{shared:?}");
    }

    #[test]
    fn tets_pass_through_and_unknown_kinds_are_named() {
        let t = tetrahedralize(Cells::from_tets(vec![[0, 1, 2, 3]]), &[]).unwrap();
        assert_eq!((t.tets, t.cell_of_tet), (vec![[0, 1, 2, 3]], None));
        let mut c = Cells::default();
        c.push(CellKind::Tetra, &[0, 1, 2, 3]);
        c.push(CellKind::Vtk(vtk::HEXAHEDRON), &[0, 1, 2, 3, 4, 5, 6]);
        c.push(CellKind::Vtk(99), &[0, 1, 2, 3]);
        let e = tetrahedralize(c, &cube()).unwrap_err().to_string();
        assert!(
            e.contains("2 cells cannot")
                && e.contains("first cell 1: VTK type 12 (hexahedron) with 7 vertices"),
            "{e}"
        );
    }
}
