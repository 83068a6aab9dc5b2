//! Opaque triangle surfaces: the triangle mesh ([`TriangleMesh`]), its bounding-volume
//! hierarchy and the first hit of a ray ([`Surface::first_hit`]).
//!
//! The ray–triangle test is the watertight one of Woop, Benthin and Wald, "Watertight
//! Ray/Triangle Intersection", JCGT 2(1), 2013, evaluated in `f64`: each ray is sheared so
//! that it runs along its dominant axis, the triangle's vertices are transformed once per
//! vertex, and the three edge functions are 2-D cross products of those transformed
//! vertices. The edge function of an edge shared by two triangles is computed from the same
//! two transformed vertices in both (exactly negated when the orientation flips), so a ray
//! through a shared edge or vertex is inside (closed test: a zero edge function counts as
//! inside) at least one of them: rays never slip through a closed surface. Triangles are
//! two-sided.
//!
//! The hierarchy is a median split on the longest centroid axis with leaves of up to
//! [`LEAF_SIZE`] triangles; boxes are inflated by a small relative margin so that the slab
//! tests never reject a triangle the exact test would hit. A query keeps the nearest hit
//! and shortens the ray to it, visiting the nearer child first.

use glam::DVec3;

use crate::base::error::{Error, Result};
use crate::base::ray::{Ray, COORD_MAX};

/// Most triangles in one surface (ids are `u32`).
pub const MAX_TRIANGLES: usize = (u32::MAX / 2) as usize;

/// The colour of a surface whose scene entry and file give none (linear RGB).
pub const DEFAULT_COLOR: [f64; 3] = [0.8, 0.8, 0.8];

/// Most triangles per hierarchy leaf.
pub const LEAF_SIZE: usize = 4;

/// Bytes a triangle needs in memory with its hierarchy (ids, normals share, node share):
/// what [`crate::base::budget`] checks before a reader allocates.
pub const BYTES_PER_TRIANGLE: u128 = 12 + 24 + 64;

/// Bytes a vertex needs (position and normal).
pub const BYTES_PER_VERTEX: u128 = 48;

/// How a surface is coloured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Lighting {
    /// The flat colour.
    None,
    /// Blinn–Phong with the scene's lights ([`crate::integrate::shading::Shading`]) and the
    /// surface normal (interpolated vertex normals when the file has them, else the
    /// triangle's), turned towards the viewer.
    #[default]
    Shaded,
}

/// A triangle mesh: positions, triangles (counter-clockwise or not: surfaces are
/// two-sided), optional vertex normals and optional per-triangle colours.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions (world units).
    pub positions: Vec<DVec3>,
    /// Vertex ids of each triangle (0-based, into `positions`).
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex normals (same length as `positions`; need not be unit), when the file has
    /// them.
    pub normals: Option<Vec<DVec3>>,
    /// Per-triangle colour (linear RGB in [0, 1]), e.g. an OBJ material's diffuse colour;
    /// used where the scene gives no colour.
    pub colors: Option<Vec<[f64; 3]>>,
}

impl TriangleMesh {
    /// Check ids, coordinates and array lengths (the message says what is wrong, with the
    /// first offending index).
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.triangles.len() > MAX_TRIANGLES {
            return Err(format!(
                "{} triangles; at most {MAX_TRIANGLES}",
                self.triangles.len()
            ));
        }
        if self.positions.len() > u32::MAX as usize {
            return Err(format!(
                "{} vertices; at most 2^32 - 1",
                self.positions.len()
            ));
        }
        if let Some(i) = self
            .positions
            .iter()
            .position(|p| !(p.is_finite() && p.abs().max_element() <= COORD_MAX))
        {
            return Err(format!(
                "vertex {i} has a coordinate that is not finite or larger than 2^300"
            ));
        }
        let n = self.positions.len();
        if let Some((i, t)) = self
            .triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&v| v as usize >= n))
        {
            return Err(format!(
                "triangle {i} refers to vertex {} of {n}",
                t.iter().copied().max().unwrap_or(0)
            ));
        }
        if let Some(nr) = &self.normals {
            if nr.len() != n {
                return Err(format!("{} normals for {n} vertices", nr.len()));
            }
        }
        if let Some(c) = &self.colors {
            if c.len() != self.triangles.len() {
                return Err(format!(
                    "{} colours for {} triangles",
                    c.len(),
                    self.triangles.len()
                ));
            }
            if let Some(i) = c
                .iter()
                .position(|c| !c.iter().all(|x| (0.0..=1.0).contains(x)))
            {
                return Err(format!("the colour of triangle {i} is outside [0, 1]"));
            }
        }
        Ok(())
    }

    /// The three vertices of triangle `i`.
    #[inline]
    pub fn vertices(&self, i: usize) -> [DVec3; 3] {
        self.triangles[i].map(|v| self.positions[v as usize])
    }

    /// Axis-aligned bounds `(lo, hi)` of the vertices used by triangles (`None`: no
    /// triangles).
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for t in &self.triangles {
            for &v in t {
                let p = self.positions[v as usize];
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        (!self.triangles.is_empty()).then_some((lo, hi))
    }
}

/// Where a ray meets a triangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleHit {
    /// Ray distance (world units, `> 0`).
    pub t: f64,
    /// The triangle's index in [`TriangleMesh::triangles`].
    pub triangle: u32,
    /// Barycentric weights of the triangle's three vertices (sum 1, each in [0, 1]).
    pub weights: [f64; 3],
}

/// A ray prepared for the watertight test: the dominant axis `kz`, the other two `kx`,
/// `ky` (swapped to keep the winding when the ray runs towards −kz), and the shear.
#[derive(Debug, Clone, Copy)]
pub struct ShearedRay {
    origin: DVec3,
    k: [usize; 3],
    shear: [f64; 3],
}

impl ShearedRay {
    /// Prepare `ray` (its direction must be non-zero and finite).
    pub fn new(ray: &Ray) -> ShearedRay {
        let d = ray.dir;
        let a = d.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        ShearedRay {
            origin: ray.origin,
            k: [kx, ky, kz],
            shear: [d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]],
        }
    }

    /// The watertight test against triangle `(a, b, c)`: the distance and the barycentric
    /// weights when the ray meets it at `0 < t ≤ t_max` (edges and vertices included).
    #[inline]
    pub fn intersect(&self, v: [DVec3; 3], t_max: f64) -> Option<(f64, [f64; 3])> {
        let [kx, ky, kz] = self.k;
        let [sx, sy, sz] = self.shear;
        let a = v[0] - self.origin;
        let b = v[1] - self.origin;
        let c = v[2] - self.origin;
        let ax = a[kx] - sx * a[kz];
        let ay = a[ky] - sy * a[kz];
        let bx = b[kx] - sx * b[kz];
        let by = b[ky] - sy * b[kz];
        let cx = c[kx] - sx * c[kz];
        let cy = c[ky] - sy * c[kz];
        let u = cx * by - cy * bx;
        let w_v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || w_v < 0.0 || w < 0.0) && (u > 0.0 || w_v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + w_v + w;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let t = (u * sz * a[kz] + w_v * sz * b[kz] + w * sz * c[kz]) / det;
        if !(t > 0.0 && t <= t_max) {
            return None;
        }
        Some((t, [u / det, w_v / det, w / det]))
    }
}

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Interior: index of the right child (the left one follows the node). Leaf: first
    /// entry of `order`.
    index: u32,
    /// 0 for interior nodes, else the number of triangles.
    count: u32,
}

/// A triangle mesh with its hierarchy: what a scene's surface shares (`Arc`) between
/// frames.
#[derive(Debug, Clone, Default)]
pub struct Surface {
    mesh: TriangleMesh,
    nodes: Vec<Node>,
    /// Triangle ids in leaf order.
    order: Vec<u32>,
    /// Seconds the hierarchy's build took.
    pub build_s: f64,
}

impl Surface {
    /// Validate `mesh` and build its hierarchy (O(n log n)). The message of an error says
    /// what is wrong with the mesh.
    pub fn new(mesh: TriangleMesh) -> Result<Surface> {
        mesh.validate()
            .map_err(|m| Error::Mesh(format!("surface: {m}")))?;
        crate::base::budget::check_items(
            || format!("a surface of {} triangles", mesh.triangles.len()),
            mesh.triangles.len() as u128,
            BYTES_PER_TRIANGLE,
        )?;
        let t0 = std::time::Instant::now();
        let mut items: Vec<Item> = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let p = t.map(|v| mesh.positions[v as usize]);
                let lo = p[0].min(p[1]).min(p[2]);
                let hi = p[0].max(p[1]).max(p[2]);
                Item {
                    id: i as u32,
                    lo,
                    hi,
                    c: 0.5 * (lo + hi),
                }
            })
            .collect();
        let mut nodes = Vec::with_capacity(2 * items.len() / LEAF_SIZE + 1);
        if !items.is_empty() {
            let (glo, ghi) = items.iter().fold(
                (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                |(l, h), it| (l.min(it.lo), h.max(it.hi)),
            );
            let margin =
                1e-9 * (ghi - glo).length() + 1e-12 * glo.abs().max(ghi.abs()).max_element();
            for it in items.iter_mut() {
                it.lo -= DVec3::splat(margin);
                it.hi += DVec3::splat(margin);
            }
            build(&mut items, &mut nodes);
        }
        Ok(Surface {
            order: items.iter().map(|i| i.id).collect(),
            mesh,
            nodes,
            build_s: t0.elapsed().as_secs_f64(),
        })
    }

    /// The triangle mesh.
    pub fn mesh(&self) -> &TriangleMesh {
        &self.mesh
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.mesh.triangles.len()
    }

    /// The nearest triangle `ray` meets at `0 < t ≤ min(ray.t_max, t_max)`.
    pub fn first_hit(&self, ray: &Ray, t_max: f64) -> Option<TriangleHit> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best_t = ray.t_max.min(t_max);
        let o = ray.origin.to_array();
        let inv = [1.0 / ray.dir.x, 1.0 / ray.dir.y, 1.0 / ray.dir.z];
        // Most rays of a frame miss a surface's box: nothing else is computed for them.
        slab(&self.nodes[0], &o, &inv, best_t)?;
        let sr = ShearedRay::new(ray);
        let mut best: Option<TriangleHit> = None;
        // Far children still to visit, with their entry distances (skipped when a nearer
        // hit is found meanwhile).
        let mut stack = [(0u32, 0.0f64); 96];
        let mut sp = 0usize;
        let mut node = 0u32;
        loop {
            let n = &self.nodes[node as usize];
            if n.count > 0 {
                let first = n.index as usize;
                for &tri in &self.order[first..first + n.count as usize] {
                    if let Some((t, w)) = sr.intersect(self.mesh.vertices(tri as usize), best_t) {
                        // Equal distances: the lower id, whatever the visiting order.
                        let better = match best {
                            Some(b) => t < b.t || (t == b.t && tri < b.triangle),
                            None => true,
                        };
                        if better {
                            best_t = t;
                            best = Some(TriangleHit {
                                t,
                                triangle: tri,
                                weights: w,
                            });
                        }
                    }
                }
            } else {
                let l = node + 1;
                let r = n.index;
                let tl = slab(&self.nodes[l as usize], &o, &inv, best_t);
                let tr = slab(&self.nodes[r as usize], &o, &inv, best_t);
                match (tl, tr) {
                    (Some(a), Some(b)) => {
                        let (near, far, t_far) = if a <= b { (l, r, b) } else { (r, l, a) };
                        if sp == stack.len() {
                            // Deeper than any median-split tree of u32 ids (at most 32
                            // levels): cannot happen, but stay correct.
                            return self.brute_force(ray, t_max);
                        }
                        stack[sp] = (far, t_far);
                        sp += 1;
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = l;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = r;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            loop {
                if sp == 0 {
                    return best;
                }
                sp -= 1;
                let (n, t_entry) = stack[sp];
                if t_entry <= best_t {
                    node = n;
                    break;
                }
            }
        }
    }

    /// [`Surface::first_hit`] by testing every triangle (for checks).
    pub fn brute_force(&self, ray: &Ray, t_max: f64) -> Option<TriangleHit> {
        let sr = ShearedRay::new(ray);
        let mut best: Option<TriangleHit> = None;
        let mut best_t = ray.t_max.min(t_max);
        for i in 0..self.mesh.triangles.len() {
            if let Some((t, w)) = sr.intersect(self.mesh.vertices(i), best_t) {
                if best.is_none_or(|b| t < b.t) {
                    best_t = t;
                    best = Some(TriangleHit {
                        t,
                        triangle: i as u32,
                        weights: w,
                    });
                }
            }
        }
        best
    }

    /// The unit normal at a hit for shading: the interpolated vertex normal where the mesh
    /// has normals (and it is not zero), else the triangle's geometric normal; zero for a
    /// degenerate triangle without normals.
    pub fn normal_at(&self, hit: &TriangleHit) -> DVec3 {
        let tri = self.mesh.triangles[hit.triangle as usize];
        if let Some(nr) = &self.mesh.normals {
            let n = nr[tri[0] as usize] * hit.weights[0]
                + nr[tri[1] as usize] * hit.weights[1]
                + nr[tri[2] as usize] * hit.weights[2];
            let n = n.normalize_or_zero();
            if n != DVec3::ZERO {
                return n;
            }
        }
        let [a, b, c] = self.mesh.vertices(hit.triangle as usize);
        (b - a).cross(c - a).normalize_or_zero()
    }
}

struct Item {
    id: u32,
    lo: DVec3,
    hi: DVec3,
    c: DVec3,
}

fn build(items: &mut [Item], nodes: &mut Vec<Node>) {
    // Iterative over an explicit stack of (range, parent slot) so that no input can
    // overflow the call stack.
    struct Job {
        start: usize,
        end: usize,
        parent: Option<usize>,
    }
    let mut jobs = vec![Job {
        start: 0,
        end: items.len(),
        parent: None,
    }];
    while let Some(j) = jobs.pop() {
        let slice = &mut items[j.start..j.end];
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        let (mut clo, mut chi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for it in slice.iter() {
            lo = lo.min(it.lo);
            hi = hi.max(it.hi);
            clo = clo.min(it.c);
            chi = chi.max(it.c);
        }
        let me = nodes.len();
        if let Some(p) = j.parent {
            nodes[p].index = me as u32;
        }
        let n = slice.len();
        if n <= LEAF_SIZE {
            nodes.push(Node {
                lo: lo.to_array(),
                hi: hi.to_array(),
                index: j.start as u32,
                count: n as u32,
            });
            continue;
        }
        let ext = chi - clo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = n / 2;
        slice.select_nth_unstable_by(mid, |a, b| a.c[axis].total_cmp(&b.c[axis]));
        nodes.push(Node {
            lo: lo.to_array(),
            hi: hi.to_array(),
            index: 0,
            count: 0,
        });
        // The left child is built next (it follows the node); the right one records its
        // index in this node when it is made.
        jobs.push(Job {
            start: j.start + mid,
            end: j.end,
            parent: Some(me),
        });
        jobs.push(Job {
            start: j.start,
            end: j.start + mid,
            parent: None,
        });
    }
}

/// Entry distance of the ray into `n`'s box within `[0, t_max]` (`None`: missed).
#[inline]
fn slab(n: &Node, o: &[f64; 3], inv: &[f64; 3], t_max: f64) -> Option<f64> {
    let mut t0 = 0.0f64;
    let mut t1 = t_max;
    for k in 0..3 {
        let a = (n.lo[k] - o[k]) * inv[k];
        let b = (n.hi[k] - o[k]) * inv[k];
        let (near, far) = if a <= b { (a, b) } else { (b, a) };
        // NaN (origin on a plane of a box the ray runs parallel to) leaves the range as
        // it is: the boxes are inflated, so the triangles inside are strictly inside.
        if near > t0 {
            t0 = near;
        }
        if far < t1 {
            t1 = far;
        }
    }
    (t0 <= t1).then_some(t0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_mesh() -> TriangleMesh {
        // The unit square in z = 0 split along its diagonal (0,0)-(1,1), and a fan of four
        // triangles around (2, 0.5) next to it.
        let p = |x: f64, y: f64| DVec3::new(x, y, 0.0);
        TriangleMesh {
            positions: vec![
                p(0.0, 0.0),
                p(1.0, 0.0),
                p(1.0, 1.0),
                p(0.0, 1.0),
                p(2.0, 0.5),
                p(3.0, 0.0),
                p(3.0, 1.0),
            ],
            triangles: vec![
                [0, 1, 2],
                [0, 2, 3],
                [1, 4, 2],
                [1, 5, 4],
                [5, 6, 4],
                [6, 2, 4],
            ],
            normals: None,
            colors: None,
        }
    }

    #[test]
    fn rays_through_shared_edges_and_vertices_hit() {
        let s = Surface::new(quad_mesh()).unwrap();
        let m = s.mesh().clone();
        let down = DVec3::new(0.0, 0.0, -1.0);
        // Exactly through the diagonal, the shared vertices and the fan's centre, from
        // above and below, straight and slanted.
        let targets = [
            DVec3::new(0.5, 0.5, 0.0),
            DVec3::new(0.25, 0.25, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(1.0, 0.5, 0.0),
            DVec3::new(2.0, 0.5, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(3.0, 0.5, 0.0),
        ];
        // Interior points (the diagonal, an edge shared by the square and the fan, the
        // fan's centre) from any direction; points on the mesh's border only straight on
        // (a slanted ray computed through them may pass just outside, a true miss).
        let interior = [true, true, false, true, true, false, false];
        for (p, inside) in targets.into_iter().zip(interior) {
            let dirs = [
                down,
                -down,
                DVec3::new(0.3, 0.1, -1.0).normalize(),
                DVec3::new(-0.7, 0.2, 0.5).normalize(),
            ];
            for dir in &dirs[..if inside { 4 } else { 2 }] {
                let dir = *dir;
                let ray = Ray::new(p - dir * 2.0, dir);
                let h = s.first_hit(&ray, f64::INFINITY);
                let h = h.unwrap_or_else(|| panic!("ray to {p} along {dir} slipped through"));
                assert!((h.t - 2.0).abs() < 1e-12, "t {} for {p}", h.t);
                // Brute force over all triangles agrees.
                assert_eq!(s.brute_force(&ray, f64::INFINITY), Some(h));
                let sr = ShearedRay::new(&ray);
                let n = (0..m.triangles.len())
                    .filter(|&i| sr.intersect(m.vertices(i), f64::INFINITY).is_some())
                    .count();
                assert!(n >= 1);
            }
        }
        // Just outside the square's corner: a miss.
        let ray = Ray::new(DVec3::new(-1e-9, -1e-9, 1.0), down);
        assert!(s.first_hit(&ray, f64::INFINITY).is_none());
    }

    /// An octahedron refined twice and pushed onto the unit sphere: a closed surface.
    fn sphere() -> TriangleMesh {
        let mut pos = vec![
            DVec3::X,
            -DVec3::X,
            DVec3::Y,
            -DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
        ];
        let mut tris: Vec<[u32; 3]> = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        for _ in 0..3 {
            let mut mid = std::collections::HashMap::new();
            let mut out = Vec::new();
            for t in &tris {
                let mut m = [0u32; 3];
                for k in 0..3 {
                    let (a, b) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
                    m[k] = *mid.entry((a, b)).or_insert_with(|| {
                        pos.push((0.5 * (pos[a as usize] + pos[b as usize])).normalize());
                        (pos.len() - 1) as u32
                    });
                }
                out.push([t[0], m[0], m[2]]);
                out.push([t[1], m[1], m[0]]);
                out.push([t[2], m[2], m[1]]);
                out.push([m[0], m[1], m[2]]);
            }
            tris = out;
        }
        TriangleMesh {
            positions: pos,
            triangles: tris,
            normals: None,
            colors: None,
        }
    }

    #[test]
    fn rays_at_every_vertex_and_edge_of_a_closed_surface_hit_it() {
        let s = Surface::new(sphere()).unwrap();
        let m = s.mesh();
        let eye = DVec3::new(3.1, -2.3, 1.7);
        let mut aimed = Vec::new();
        for t in &m.triangles {
            for k in 0..3 {
                let a = m.positions[t[k] as usize];
                let b = m.positions[t[(k + 1) % 3] as usize];
                aimed.push(a);
                aimed.push(0.5 * (a + b));
                aimed.push(a + (b - a) / 3.0);
            }
        }
        let mut from_outside = 0;
        for p in aimed {
            // From the centre out through the point: always inside the closed surface.
            let ray = Ray::new(DVec3::ZERO, p);
            assert!(
                s.first_hit(&ray, f64::INFINITY).is_some(),
                "ray {ray:?} slipped through"
            );
            // From outside towards a point facing the eye (not near the silhouette,
            // where a rounded direction may truly miss).
            if (p - eye).normalize().dot(p.normalize()) < -0.2 {
                let ray = Ray::new(eye, p - eye);
                let h = s.first_hit(&ray, f64::INFINITY);
                let h = h.unwrap_or_else(|| panic!("ray {ray:?} slipped through"));
                assert!((h.t - (p - eye).length()).abs() < 1e-9);
                from_outside += 1;
            }
        }
        assert!(from_outside > 1000, "{from_outside}");
    }

    #[test]
    fn the_hierarchy_finds_the_brute_force_first_hit() {
        let s = Surface::new(sphere()).unwrap();
        let m = s.mesh();
        let mut x = 0x9e3779b97f4a7c15u64;
        let mut rnd = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..2000 {
            let o = DVec3::new(rnd(), rnd(), rnd()) * 2.5;
            let d = DVec3::new(rnd(), rnd(), rnd());
            if d.length() < 1e-3 {
                continue;
            }
            let ray = Ray::new(o, d);
            let sr = ShearedRay::new(&ray);
            let mut want: Option<(f64, u32)> = None;
            for i in 0..m.triangles.len() {
                if let Some((t, _)) = sr.intersect(m.vertices(i), f64::INFINITY) {
                    if want.is_none_or(|(wt, wi)| t < wt || (t == wt && (i as u32) < wi)) {
                        want = Some((t, i as u32));
                    }
                }
            }
            let got = s.first_hit(&ray, f64::INFINITY).map(|h| (h.t, h.triangle));
            assert_eq!(got, want, "ray {ray:?}");
            // A limit before the hit hides it.
            if let Some((t, _)) = want {
                assert!(s.first_hit(&ray, t * 0.999).is_none());
            }
        }
    }

    #[test]
    fn shading_normals_interpolate_the_vertex_normals() {
        let mut m = TriangleMesh {
            positions: vec![DVec3::ZERO, DVec3::X, DVec3::Y],
            triangles: vec![[0, 1, 2]],
            normals: Some(vec![
                DVec3::Z,
                DVec3::new(1.0, 0.0, 1.0),
                DVec3::new(0.0, 2.0, 2.0),
            ]),
            colors: None,
        };
        let s = Surface::new(m.clone()).unwrap();
        let ray = Ray::new(DVec3::new(0.25, 0.5, 1.0), -DVec3::Z);
        let h = s.first_hit(&ray, f64::INFINITY).unwrap();
        assert_eq!(h.t, 1.0);
        let w = h.weights;
        assert!(
            (w[0] - 0.25).abs() < 1e-15
                && (w[1] - 0.25).abs() < 1e-15
                && (w[2] - 0.5).abs() < 1e-15
        );
        let want =
            (DVec3::Z * 0.25 + DVec3::new(1.0, 0.0, 1.0) * 0.25 + DVec3::new(0.0, 2.0, 2.0) * 0.5)
                .normalize();
        assert!((s.normal_at(&h) - want).length() < 1e-15);
        // Zero normals (an OBJ object without `vn`): the triangle's own normal.
        m.normals = Some(vec![DVec3::ZERO; 3]);
        let s = Surface::new(m).unwrap();
        assert_eq!(s.normal_at(&h), DVec3::Z);
    }

    #[test]
    fn bad_meshes_are_refused_with_a_reason() {
        let mut m = quad_mesh();
        m.triangles.push([0, 1, 7]);
        let e = Surface::new(m).unwrap_err().to_string();
        assert!(e.contains("triangle 6 refers to vertex 7 of 7"), "{e}");
        let mut m = quad_mesh();
        m.positions[2].x = f64::NAN;
        assert!(Surface::new(m)
            .unwrap_err()
            .to_string()
            .contains("vertex 2"));
        let mut m = quad_mesh();
        m.normals = Some(vec![DVec3::Z]);
        assert!(Surface::new(m)
            .unwrap_err()
            .to_string()
            .contains("1 normals for 7 vertices"));
        // No triangles: nothing is ever hit.
        let s = Surface::new(TriangleMesh::default()).unwrap();
        assert!(s
            .first_hit(&Ray::new(DVec3::ZERO, DVec3::X), f64::INFINITY)
            .is_none());
    }
}
