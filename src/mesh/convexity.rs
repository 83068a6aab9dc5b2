//! Is the mesh convex? Then a ray enters it at most once, and the entry search can stop
//! after the first pass (and start from the previous pixel's entry face).
//!
//! A closed, connected polyhedral surface that is locally convex at every edge bounds a
//! convex body. So the mesh is convex when its boundary is a single closed surface in which
//! every edge joins exactly two faces (several components would have several surfaces), and
//! at every boundary edge the
//! far vertex of each face lies on the inner side of (or on) the other face's plane — decided
//! with the exact orientation predicate, up to a tolerance of 1e-12 of the mesh size (mesher
//! output puts Steiner points on flat facets with rounding, leaving dents of 1e-17): a
//! re-entry through such a dent, which the convex fast path would miss, is shorter than that.

use std::collections::HashMap;

use glam::DVec3;

use super::face_vertices;
use super::geometry::orientation;
use super::topology::Adjacency;

/// True when the mesh is (exactly) convex.
pub fn is_convex(points: &[DVec3], tets: &[[u32; 4]], adj: &Adjacency) -> bool {
    // Several tet components have separate boundary surfaces (caught below, by the
    // connectivity of the boundary surface), so the tets need not be traversed.
    if adj.boundary.is_empty() {
        return false;
    }
    // Boundary edge -> the (up to two) faces using it, with their third vertex.
    let mut edges: HashMap<(u32, u32), Vec<(usize, u32)>> =
        HashMap::with_capacity(adj.boundary.len() * 2);
    let faces: Vec<[u32; 3]> = adj
        .boundary
        .iter()
        .map(|b| face_vertices(&tets[b.tet() as usize], b.face()))
        .collect();
    for (fi, f) in faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b, c) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
            edges.entry((a.min(b), a.max(b))).or_default().push((fi, c));
        }
    }
    let p = |v: u32| points[v as usize];
    let (lo, hi) = super::geometry::bounds(points);
    let tol = 1e-12 * (hi - lo).length();
    for uses in edges.values() {
        if uses.len() != 2 {
            return false;
        }
        for (me, other) in [(uses[0], uses[1]), (uses[1], uses[0])] {
            let f = faces[me.0];
            // The far vertex of the other face must not be outside this face's plane.
            if orientation([p(f[0]), p(f[1]), p(f[2]), p(other.1)]) > 0 {
                let n = (p(f[1]) - p(f[0])).cross(p(f[2]) - p(f[0]));
                let d = n.dot(p(other.1) - p(f[0])) / n.length();
                if d.is_nan() || d > tol {
                    return false;
                }
            }
        }
    }
    // One closed surface: all boundary faces connected through edges.
    let mut parent: Vec<usize> = (0..faces.len()).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for uses in edges.values() {
        let (a, b) = (find(&mut parent, uses[0].0), find(&mut parent, uses[1].0));
        if a != b {
            parent[a] = b;
        }
    }
    let root = find(&mut parent, 0);
    (0..faces.len()).all(|i| find(&mut parent, i) == root)
}
