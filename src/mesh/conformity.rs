//! Non-conforming interior faces: boundary faces (no neighbour through shared vertices)
//! that lie against another boundary face, as where neighbouring cells split their common
//! face differently (a square along the other diagonal, one big triangle against several
//! small ones). Rays leave the mesh through such a face and re-enter through the face
//! behind it.
//!
//! Two boundary faces `f` and `g` lie against each other when
//! - their outward unit normals are opposite within [`NORMAL_DOT`] (`n_f · n_g ≤ −0.99`,
//!   about 8°),
//! - each face's vertices lie within `PLANE_TOL × L` of the other's plane, `L` the longest
//!   edge of the two faces (so faces coplanar up to rounding, or slightly bent ones, count;
//!   an open gap wider than that does not), and
//! - their projections onto `f`'s plane overlap in area by more than [`AREA_TOL`] of the
//!   smaller face's area (faces that only touch along an edge or at a vertex do not count).
//!
//! Faces of flat tets take no part: a tet whose fourth vertex lies within `PLANE_TOL × L`
//! of the face's plane (`L` the face's longest edge) is flat at the tolerance, so its own
//! faces lie against each other and against the surface it is folded onto, and a ray
//! crosses it over no length (a zero-volume sliver on the boundary is no interface).
//!
//! Faces with an exact twin (the same three vertex coordinates, opposite normals: every
//! interior face of a mesh whose cells share no points) are settled first, one hash look-up
//! each. For the others the search is `O(n log n)` in the boundary faces: the faces are classed by the axis and
//! sign of their normal's largest component, with a box tree per class over the faces'
//! boxes (inflated by the plane tolerance); each face queries, in parallel, only the trees
//! of the classes that a normal within [`NORMAL_DOT`] of its opposite can fall in (on a
//! conforming mesh these faces lie far away, and most queries end at a tree's root).

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::topology::{FaceRef, FACE_VERTS};

/// Largest distance from a face's vertices to the other face's plane, relative to the
/// longest edge of the two faces.
pub const PLANE_TOL: f64 = 1e-2;

/// Largest `n_f · n_g` of the two outward unit normals (opposite within about 8°).
pub const NORMAL_DOT: f64 = -0.99;

/// Smallest overlap area, relative to the smaller face's area.
pub const AREA_TOL: f64 = 1e-6;

/// Faces per leaf of the box tree.
const LEAF: usize = 8;

/// One boundary face's geometry.
#[derive(Debug, Clone, Copy)]
struct Tri {
    p: [DVec3; 3],
    /// Outward unit normal (NaN for a face of zero area).
    n: DVec3,
    /// Longest edge.
    len: f64,
    /// Area (0 for a face of a flat tet, which takes no part).
    area: f64,
    /// Box inflated by `PLANE_TOL × len`.
    lo: DVec3,
    hi: DVec3,
}

impl Tri {
    /// The face `p` of a tet whose fourth vertex is `opposite`.
    fn new(p: [DVec3; 3], opposite: DVec3) -> Tri {
        let c = (p[1] - p[0]).cross(p[2] - p[0]);
        let area = 0.5 * c.length();
        let len = (p[1] - p[0])
            .length()
            .max((p[2] - p[1]).length())
            .max((p[0] - p[2]).length());
        let m = DVec3::splat(PLANE_TOL * len);
        let n = c / c.length();
        // A flat tet's faces are left out (see the module documentation).
        let flat = n.dot(opposite - p[0]).abs() <= PLANE_TOL * len;
        Tri {
            p,
            n,
            len,
            area: if flat { 0.0 } else { area },
            lo: p[0].min(p[1]).min(p[2]) - m,
            hi: p[0].max(p[1]).max(p[2]) + m,
        }
    }

    fn usable(&self) -> bool {
        self.area > 0.0 && self.n.is_finite() && self.len.is_finite()
    }

    /// The class of normal `n`: `2 × axis + (1 if negative)` of its largest component.
    fn class_of(n: DVec3) -> usize {
        let a = n.abs();
        let axis = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        2 * axis + usize::from(n[axis] < 0.0)
    }

    /// Whether a unit normal within [`NORMAL_DOT`] of `d` can fall in class `c`: its
    /// components differ from `d`'s by at most `|d' − d| ≤ √(2 − 2 NORMAL_DOT)`, so its
    /// signed component on `c`'s axis can be the largest only if `d`'s is within twice
    /// that of the largest of the others.
    fn class_near(d: DVec3, c: usize) -> bool {
        let eps = (2.0 + 2.0 * NORMAL_DOT).sqrt();
        let (axis, sign) = (c / 2, if c.is_multiple_of(2) { 1.0 } else { -1.0 });
        let others = (0..3)
            .filter(|&b| b != axis)
            .map(|b| d[b].abs())
            .fold(0.0, f64::max);
        sign * d[axis] >= others - 2.0 * eps
    }
}

/// A node of the box tree: its box and either two children or a range of faces.
#[derive(Debug, Clone, Copy)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: first index into the tree's face order; interior: the right child.
    index: u32,
    /// Faces in a leaf, 0 for an interior node (its left child follows it).
    count: u32,
}

/// A bounding-box tree over face boxes (median split on the longest centroid axis).
struct BoxTree {
    nodes: Vec<Node>,
    order: Vec<u32>,
}

impl BoxTree {
    /// The tree over the usable faces `i` for which `keep(i)` holds.
    fn build(tris: &[Tri], keep: impl Fn(usize) -> bool) -> BoxTree {
        let mut order: Vec<u32> = (0..tris.len() as u32)
            .filter(|&i| tris[i as usize].usable() && keep(i as usize))
            .collect();
        let mut nodes = Vec::with_capacity(2 * order.len() / LEAF + 1);
        if !order.is_empty() {
            Self::split(tris, &mut order, 0, &mut nodes);
        }
        BoxTree { nodes, order }
    }

    fn split(tris: &[Tri], items: &mut [u32], offset: usize, nodes: &mut Vec<Node>) {
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        let (mut clo, mut chi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for &i in items.iter() {
            let t = &tris[i as usize];
            lo = lo.min(t.lo);
            hi = hi.max(t.hi);
            let c = (t.lo + t.hi) * 0.5;
            clo = clo.min(c);
            chi = chi.max(c);
        }
        let me = nodes.len();
        nodes.push(Node {
            lo,
            hi,
            index: offset as u32,
            count: items.len() as u32,
        });
        if items.len() <= LEAF {
            return;
        }
        let ext = chi - clo;
        let axis = super::geometry::longest_axis(ext);
        let mid = items.len() / 2;
        let key = |i: &u32| {
            let t = &tris[*i as usize];
            t.lo[axis] + t.hi[axis]
        };
        items.select_nth_unstable_by(mid, |a, b| key(a).total_cmp(&key(b)));
        let (left, right) = items.split_at_mut(mid);
        Self::split(tris, left, offset, nodes);
        let r = nodes.len();
        Self::split(tris, right, offset + mid, nodes);
        nodes[me].index = r as u32;
        nodes[me].count = 0;
    }

    /// Call `visit` with every face whose box overlaps `[lo, hi]` until it returns true;
    /// true when it did.
    fn any_overlapping(&self, lo: DVec3, hi: DVec3, mut visit: impl FnMut(u32) -> bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let mut stack = vec![0u32];
        while let Some(ni) = stack.pop() {
            let n = &self.nodes[ni as usize];
            if n.lo.cmpgt(hi).any() || n.hi.cmplt(lo).any() {
                continue;
            }
            if n.count > 0 {
                let first = n.index as usize;
                for &f in &self.order[first..first + n.count as usize] {
                    if visit(f) {
                        return true;
                    }
                }
            } else {
                stack.push(n.index);
                stack.push(ni + 1);
            }
        }
        false
    }
}

/// True when faces `f` and `g` lie against each other (see the module documentation).
fn against(f: &Tri, g: &Tri) -> bool {
    if f.n.dot(g.n) > NORMAL_DOT {
        return false;
    }
    let tol = PLANE_TOL * f.len.max(g.len);
    let near = |a: &Tri, b: &Tri| b.p.iter().all(|&q| a.n.dot(q - a.p[0]).abs() <= tol);
    if !(near(f, g) && near(g, f)) {
        return false;
    }
    // Overlap in f's plane: f counter-clockwise in the basis (u, v), v = n × u.
    let u = (f.p[1] - f.p[0]).normalize();
    let v = f.n.cross(u);
    let to2 = |q: DVec3| DVec2::new(u.dot(q - f.p[0]), v.dot(q - f.p[0]));
    let a = f.p.map(to2);
    // A triangle clipped by 3 half-planes: at most 6 vertices.
    let mut poly = [DVec2::ZERO; 8];
    let mut len = 3;
    for (k, &q) in g.p.iter().enumerate() {
        poly[k] = to2(q);
    }
    for k in 0..3 {
        let mut out = [DVec2::ZERO; 8];
        len = clip_half_plane(&poly[..len], a[k], a[(k + 1) % 3], &mut out);
        poly = out;
        if len < 3 {
            return false;
        }
    }
    polygon_area(&poly[..len]) > AREA_TOL * f.area.min(g.area)
}

/// The part of polygon `poly` on the left of the directed line `a → b` into `out` (room
/// for one vertex more than `poly`); returns its number of vertices.
fn clip_half_plane(poly: &[DVec2], a: DVec2, b: DVec2, out: &mut [DVec2]) -> usize {
    let side = |p: DVec2| (b - a).perp_dot(p - a);
    let mut len = 0;
    let mut push = |p: DVec2| {
        out[len] = p;
        len += 1;
    };
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        let (sp, sq) = (side(p), side(q));
        if sp >= 0.0 {
            push(p);
        }
        if (sp >= 0.0) != (sq >= 0.0) {
            push(p + (q - p) * (sp / (sp - sq)));
        }
    }
    len
}

/// Unsigned area of a simple polygon.
fn polygon_area(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    let twice: f64 = (0..n).map(|i| poly[i].perp_dot(poly[(i + 1) % n])).sum();
    0.5 * twice.abs()
}

/// Which faces have an exact twin: another usable face with the same three vertex
/// coordinates (bit for bit) and an opposite normal, as every interior face of a mesh whose
/// cells do not share points (cell-by-cell solver output) has. They lie against each other
/// by definition, and against nothing else (the cells on the two sides fill that part of
/// the face's plane), so the box trees leave them out: they hold only the faces that are
/// not so plain.
fn exact_twins(tris: &[Tri]) -> Vec<bool> {
    type Key = [[u64; 3]; 3];
    let key = |t: &Tri| -> Key {
        let mut k = t.p.map(|v| v.to_array().map(f64::to_bits));
        k.sort_unstable();
        k
    };
    // Sorted by key, equal keys are neighbours.
    let mut keyed: Vec<(Key, u32)> = tris
        .par_iter()
        .enumerate()
        .filter(|(_, t)| t.usable())
        .map(|(i, t)| (key(t), i as u32))
        .collect();
    keyed.par_sort_unstable();
    let mut twin = vec![false; tris.len()];
    for run in keyed.chunk_by(|a, b| a.0 == b.0) {
        if let [(_, a), (_, b)] = run {
            let (a, b) = (*a as usize, *b as usize);
            if tris[a].n.dot(tris[b].n) <= NORMAL_DOT {
                twin[a] = true;
                twin[b] = true;
            }
        }
    }
    twin
}

/// The boundary faces of `tets` (listed in `boundary`, oriented outwards as the mesh
/// stores them) that lie against another boundary face, in the order of `boundary`.
pub fn nonconforming_faces(
    points: &[DVec3],
    tets: &[[u32; 4]],
    boundary: &[FaceRef],
) -> Vec<FaceRef> {
    let tris: Vec<Tri> = boundary
        .par_iter()
        .map(|b| {
            let t = &tets[b.tet() as usize];
            let opposite = points[t[b.face()] as usize];
            Tri::new(
                FACE_VERTS[b.face()].map(|k| points[t[k] as usize]),
                opposite,
            )
        })
        .collect();
    let twins = exact_twins(&tris);
    let trees: Vec<BoxTree> = (0..6)
        .into_par_iter()
        .map(|c| BoxTree::build(&tris, |i| !twins[i] && Tri::class_of(tris[i].n) == c))
        .collect();
    (0..tris.len())
        .into_par_iter()
        .filter(|&i| {
            let f = &tris[i];
            twins[i]
                || f.usable()
                    && trees.iter().enumerate().any(|(c, tree)| {
                        Tri::class_near(-f.n, c)
                            && tree.any_overlapping(f.lo, f.hi, |j| {
                                j as usize != i && against(f, &tris[j as usize])
                            })
                    })
        })
        .map(|i| boundary[i])
        .collect()
}
