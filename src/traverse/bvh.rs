//! Entry location: a bounding-volume hierarchy over the boundary faces.
//!
//! Built once per mesh (median split on the longest centroid axis, leaves of up to
//! [`LEAF_SIZE`] faces, O(n log n)). A query visits the boxes the ray's line meets within a
//! `t` range and runs the walk's own exact crossing test on each face, so entry decisions
//! agree with the walk's exit decisions bit for bit. Boxes are inflated by a small relative
//! margin so that floating-point slab tests never reject a face the ray touches.

use glam::DVec3;

use super::crossing::{face_crossing, FaceHit};
use super::frame::RayFrame;
use std::sync::Arc;

use crate::mesh::{FaceRef, Mesh, FACE_VERTS};

/// Maximum faces per leaf.
pub const LEAF_SIZE: usize = 4;

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Interior: index of the right child (the left one follows the node). Leaf: first face.
    index: u32,
    /// 0 for interior nodes, else the number of faces.
    count: u32,
}

/// One node of a [`BoundaryBvh`] ([`BoundaryBvh::flat_nodes`]): its box (world units,
/// inflated by the build's margin) and its link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatNode {
    /// The box's lower corner.
    pub lo: [f64; 3],
    /// The box's upper corner.
    pub hi: [f64; 3],
    /// Interior: the right child's index (the left child follows the node). Leaf: the
    /// first face.
    pub index: u32,
    /// 0 for interior nodes, else the number of faces.
    pub count: u32,
}

/// A BVH over boundary faces.
#[derive(Debug, Clone, Default)]
pub struct BoundaryBvh {
    nodes: Vec<Node>,
    faces: Vec<FaceRef>,
    /// Seconds the build took.
    pub build_s: f64,
}

impl BoundaryBvh {
    /// The BVH over `mesh`'s boundary faces: built the first time any tracer of the mesh
    /// asks for it, then shared (kept in [`Mesh::derived`]).
    pub fn of(mesh: &Mesh) -> Arc<BoundaryBvh> {
        mesh.derived(|m| BoundaryBvh::build(m.points(), m.tets(), &m.adjacency().boundary))
    }

    /// Build over `boundary` faces of `tets`.
    pub fn build(points: &[DVec3], tets: &[[u32; 4]], boundary: &[FaceRef]) -> BoundaryBvh {
        let t0 = std::time::Instant::now();
        if boundary.is_empty() {
            return BoundaryBvh::default();
        }
        let (mut glo, mut ghi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        let mut items: Vec<(FaceRef, DVec3, DVec3)> = boundary
            .iter()
            .map(|&f| {
                let t = &tets[f.tet() as usize];
                let l = FACE_VERTS[f.face()];
                let p = [
                    points[t[l[0]] as usize],
                    points[t[l[1]] as usize],
                    points[t[l[2]] as usize],
                ];
                let lo = p[0].min(p[1]).min(p[2]);
                let hi = p[0].max(p[1]).max(p[2]);
                glo = glo.min(lo);
                ghi = ghi.max(hi);
                (f, lo, hi)
            })
            .collect();
        // Inflate by a margin relative to the mesh size and to the coordinate magnitude.
        let margin = 1e-9 * (ghi - glo).length() + 1e-12 * glo.abs().max(ghi.abs()).max_element();
        for it in items.iter_mut() {
            it.1 -= DVec3::splat(margin);
            it.2 += DVec3::splat(margin);
        }
        let mut nodes = Vec::with_capacity(2 * items.len() / LEAF_SIZE + 1);
        build_rec(&mut items, 0, &mut nodes);
        BoundaryBvh {
            nodes,
            faces: items.iter().map(|i| i.0).collect(),
            build_s: t0.elapsed().as_secs_f64(),
        }
    }

    /// Bytes used by the structure.
    pub fn bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>() + self.faces.len() * 4
    }

    /// Number of nodes.
    pub fn num_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// The nodes in their stored order, as plain numbers (for uploading the hierarchy, the
    /// GPU backend): node 0 is the root; an interior node's left child follows it and
    /// `index` is its right child; a leaf's faces are `faces()[index..index + count]`.
    pub fn flat_nodes(&self) -> impl ExactSizeIterator<Item = FlatNode> + '_ {
        self.nodes.iter().map(|n| FlatNode {
            lo: n.lo,
            hi: n.hi,
            index: n.index,
            count: n.count,
        })
    }

    /// The boundary faces in leaf order.
    pub fn faces(&self) -> &[FaceRef] {
        &self.faces
    }

    /// Append to `hits` every boundary face crossed by the (perturbed) line of `frame` whose
    /// box meets the line within `[tmin, tmax]`. Hits outside the range may be included.
    /// Returns the number of faces tested.
    pub fn query(
        &self,
        frame: &RayFrame,
        points: &[DVec3],
        tets: &[[u32; 4]],
        tmin: f64,
        tmax: f64,
        hits: &mut Vec<FaceHit>,
    ) -> usize {
        if self.nodes.is_empty() {
            return 0;
        }
        let o = frame.o.to_array();
        let d = frame.d.to_array();
        let inv = [1.0 / d[0], 1.0 / d[1], 1.0 / d[2]];
        let mut stack = [0u32; 64];
        let mut sp = 1usize;
        let mut tested = 0;
        while sp > 0 {
            sp -= 1;
            let node = &self.nodes[stack[sp] as usize];
            if !slab(node, &o, &d, &inv, tmin, tmax) {
                continue;
            }
            if node.count > 0 {
                let first = node.index as usize;
                for &f in &self.faces[first..first + node.count as usize] {
                    tested += 1;
                    if let Some(h) = face_crossing(frame, points, tets, f) {
                        hits.push(h);
                    }
                }
            } else if sp + 2 <= stack.len() {
                let me = stack[sp];
                stack[sp] = node.index;
                stack[sp + 1] = me + 1;
                sp += 2;
            }
        }
        tested
    }
}

/// The next entry along a ray after a previous one, in the order of `(t, face)`.
#[derive(Debug, Clone, Copy)]
pub struct EntryQuery {
    /// Entries with `t` below this are ignored (the end of the previous pass minus a slack).
    pub t_lo: f64,
    /// Entries with `t` above this are ignored (the ray's far limit).
    pub t_hi: f64,
    /// The previous entry `(t, face)`: only entries after it in `(t, face)` order count.
    pub after: Option<(f64, FaceRef)>,
}

impl BoundaryBvh {
    /// The first boundary face through which the ray enters the mesh at or after `q`
    /// (closest-first traversal, pruned by the best distance found).
    pub fn first_entry(
        &self,
        frame: &RayFrame,
        points: &[DVec3],
        tets: &[[u32; 4]],
        q: &EntryQuery,
    ) -> EntryFound {
        if self.nodes.is_empty() {
            return EntryFound {
                hit: None,
                tested: 0,
            };
        }
        let o = frame.o.to_array();
        let d = frame.d.to_array();
        let inv = [1.0 / d[0], 1.0 / d[1], 1.0 / d[2]];
        let mut best: Option<FaceHit> = None;
        // Boxes beyond the far limit cannot hold an entry that counts.
        let mut best_t = q.t_hi;
        let mut stack = [(0u32, 0f64); 64];
        let mut sp = 1usize;
        let mut tested = 0;
        let t_lo = q.t_lo.max(0.0);
        while sp > 0 {
            sp -= 1;
            let (ni, tnear) = stack[sp];
            if tnear > best_t {
                continue;
            }
            let node = &self.nodes[ni as usize];
            if node.count > 0 {
                let first = node.index as usize;
                for &f in &self.faces[first..first + node.count as usize] {
                    tested += 1;
                    let Some(h) = face_crossing(frame, points, tets, f) else {
                        continue;
                    };
                    if !h.entering || h.t < t_lo || h.t > q.t_hi {
                        continue;
                    }
                    if let Some((pt, pf)) = q.after {
                        if h.t < pt || (h.t == pt && h.face <= pf) {
                            continue;
                        }
                    }
                    if h.t < best_t || (h.t == best_t && best.is_none_or(|b| h.face < b.face)) {
                        best_t = h.t;
                        best = Some(h);
                    }
                }
                continue;
            }
            let (l, r) = (ni + 1, node.index);
            let tl = slab_t(&self.nodes[l as usize], &o, &d, &inv, t_lo, best_t);
            let tr = slab_t(&self.nodes[r as usize], &o, &d, &inv, t_lo, best_t);
            // Push the farther child first so the nearer is visited next.
            let mut push = |n: u32, t: Option<f64>| {
                if let Some(t) = t {
                    if sp < stack.len() {
                        stack[sp] = (n, t);
                        sp += 1;
                    }
                }
            };
            match (tl, tr) {
                (Some(a), Some(b)) if a <= b => {
                    push(r, tr);
                    push(l, tl);
                }
                _ => {
                    push(l, tl);
                    push(r, tr);
                }
            }
        }
        EntryFound { hit: best, tested }
    }
}

/// The answer of [`BoundaryBvh::first_entry`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EntryFound {
    /// The entry, if the ray enters the mesh (again).
    pub hit: Option<FaceHit>,
    /// Boundary faces tested to find it.
    pub tested: usize,
}

/// Entry distance of the line into the node's box within `[tmin, tmax]`, if it meets it.
fn slab_t(
    n: &Node,
    o: &[f64; 3],
    d: &[f64; 3],
    inv: &[f64; 3],
    tmin: f64,
    tmax: f64,
) -> Option<f64> {
    let (mut t0, mut t1) = (tmin, tmax);
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k] < n.lo[k] || o[k] > n.hi[k] {
                return None;
            }
        } else {
            let a = (n.lo[k] - o[k]) * inv[k];
            let b = (n.hi[k] - o[k]) * inv[k];
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
            if t0 > t1 {
                return None;
            }
        }
    }
    Some(t0)
}

fn slab(n: &Node, o: &[f64; 3], d: &[f64; 3], inv: &[f64; 3], tmin: f64, tmax: f64) -> bool {
    let (mut t0, mut t1) = (tmin, tmax);
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k] < n.lo[k] || o[k] > n.hi[k] {
                return false;
            }
        } else {
            let a = (n.lo[k] - o[k]) * inv[k];
            let b = (n.hi[k] - o[k]) * inv[k];
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

fn build_rec(items: &mut [(FaceRef, DVec3, DVec3)], offset: usize, nodes: &mut Vec<Node>) {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let (mut clo, mut chi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for it in items.iter() {
        lo = lo.min(it.1);
        hi = hi.max(it.2);
        let c = (it.1 + it.2) * 0.5;
        clo = clo.min(c);
        chi = chi.max(c);
    }
    let me = nodes.len();
    nodes.push(Node {
        lo: lo.to_array(),
        hi: hi.to_array(),
        index: offset as u32,
        count: items.len() as u32,
    });
    if items.len() <= LEAF_SIZE {
        return;
    }
    let ext = chi - clo;
    let axis = crate::mesh::geometry::longest_axis(ext);
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| {
        let ca = a.1[axis] + a.2[axis];
        let cb = b.1[axis] + b.2[axis];
        ca.total_cmp(&cb)
    });
    let (left, right) = items.split_at_mut(mid);
    build_rec(left, offset, nodes);
    let r = nodes.len();
    build_rec(right, offset + mid, nodes);
    nodes[me].index = r as u32;
    nodes[me].count = 0;
}
