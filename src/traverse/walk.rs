//! The walk: from an entry face, tet to tet through face adjacency, pushing segments.

use glam::DVec3;

use super::bvh::{barycentric, FaceHit};
use super::predicates::orient_edge;
use super::ray::{Ray, RayFrame};
use crate::integrate::{Flow, Segment, SegmentSink};
use crate::mesh::{FaceRef, Mesh, BOUNDARY, FACE_VERTS};

/// The scalar the walk interpolates: one value per vertex (linear in each tet) or per tet.
#[derive(Debug, Clone, Copy)]
pub enum Scalars<'a> {
    /// One value per mesh point.
    Point(&'a [f64]),
    /// One value per tet (input order).
    Cell(&'a [f64]),
}

/// Counters for one or many traced rays. `lost_rays` must be 0 on a valid mesh.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TraceStats {
    /// Rays traced.
    pub rays: u64,
    /// Rays that entered the mesh at least once (within `t >= 0`).
    pub rays_hit: u64,
    /// Tet crossings (segments produced, including zero-length ones).
    pub crossings: u64,
    /// Passes through the mesh (one per entry; several on non-convex meshes).
    pub passes: u64,
    /// Boundary faces tested by the entry search.
    pub faces_tested: u64,
    /// Exact-zero orientations resolved by the symbolic perturbation (rays through vertices,
    /// along edges or inside face planes).
    pub degenerate_resolved: u64,
    /// Rays whose walk failed (no exit face found, or the step bound hit). 0 on valid meshes.
    pub lost_rays: u64,
}

impl TraceStats {
    /// Add another set of counters.
    pub fn merge(&mut self, o: &TraceStats) {
        self.rays += o.rays;
        self.rays_hit += o.rays_hit;
        self.crossings += o.crossings;
        self.passes += o.passes;
        self.faces_tested += o.faces_tested;
        self.degenerate_resolved += o.degenerate_resolved;
        self.lost_rays += o.lost_rays;
    }
}

/// Per-thread scratch memory, reused between rays.
#[derive(Debug, Default)]
pub struct TraceScratch {
    hits: Vec<FaceHit>,
}

/// Traces rays through a mesh with one choice of scalar.
#[derive(Debug, Clone, Copy)]
pub struct Tracer<'a> {
    mesh: &'a Mesh,
    scalars: Scalars<'a>,
    /// Inflated mesh bounds: an origin outside them cannot be inside the mesh.
    lo: DVec3,
    hi: DVec3,
}

#[derive(Clone, Copy)]
struct Vtx {
    id: u32,
    p: [f64; 3],
}

impl<'a> Tracer<'a> {
    /// A tracer over `mesh` interpolating `scalars` (lengths must match the mesh).
    pub fn new(mesh: &'a Mesh, scalars: Scalars<'a>) -> Tracer<'a> {
        let (lo, hi) = mesh.bounds();
        let m = 1e-6 * (hi - lo).length() + 1e-12 * lo.abs().max(hi.abs()).max_element();
        Tracer {
            mesh,
            scalars,
            lo: lo - DVec3::splat(m),
            hi: hi + DVec3::splat(m),
        }
    }

    /// The mesh traced.
    pub fn mesh(&self) -> &'a Mesh {
        self.mesh
    }

    /// The scalars interpolated.
    pub fn scalars(&self) -> Scalars<'a> {
        self.scalars
    }

    /// Trace one ray, pushing its segments (with `t >= 0`) into `sink` front to back, until
    /// the ray leaves the mesh for the last time or the sink says stop.
    pub fn trace<S: SegmentSink>(
        &self,
        ray: &Ray,
        sink: &mut S,
        scratch: &mut TraceScratch,
        stats: &mut TraceStats,
    ) {
        stats.rays += 1;
        let frame = RayFrame::new(ray);
        let o = ray.origin;
        let inside_box = o.cmpge(self.lo).all() && o.cmple(self.hi).all();
        let mesh = self.mesh;
        let hits = &mut scratch.hits;
        hits.clear();
        let tmin = if inside_box { f64::NEG_INFINITY } else { 0.0 };
        stats.faces_tested += mesh.boundary_bvh().query(
            &frame,
            mesh.points(),
            mesh.tets(),
            tmin,
            f64::INFINITY,
            hits,
        ) as u64;
        if hits.is_empty() {
            return;
        }
        hits.sort_unstable_by(|a, b| {
            a.t.total_cmp(&b.t)
                .then(a.entering.cmp(&b.entering))
                .then(a.face.cmp(&b.face))
        });
        // A pass that starts behind the origin and has not ended there contains the origin.
        let neg_entries = hits.iter().filter(|h| h.entering && h.t < 0.0).count();
        let neg_exits = hits.iter().filter(|h| !h.entering && h.t < 0.0).count();
        let straddle = if neg_entries > neg_exits {
            hits.iter().rposition(|h| h.entering && h.t < 0.0)
        } else {
            None
        };
        let mut t_done = f64::NEG_INFINITY;
        let mut any = false;
        let step_bound = mesh.num_tets() as u64 + 8;
        let mut steps_left = step_bound;
        let n = hits.len();
        for i in 0..n {
            let h = hits[i];
            if !h.entering || (h.t < 0.0 && Some(i) != straddle) {
                continue;
            }
            stats.passes += 1;
            let (flow, t_end, hit) = self.walk(&frame, &h, t_done, sink, stats, &mut steps_left);
            any |= hit;
            sink.pass_end();
            t_done = t_done.max(t_end);
            if flow == Flow::Stop {
                break;
            }
        }
        if any {
            stats.rays_hit += 1;
        }
    }

    /// Walk one pass from boundary entry `h`. Returns the flow, the distance where the pass
    /// ended and whether any part of it lay at `t >= 0`.
    fn walk<S: SegmentSink>(
        &self,
        frame: &RayFrame,
        h: &FaceHit,
        t_floor: f64,
        sink: &mut S,
        stats: &mut TraceStats,
        steps_left: &mut u64,
    ) -> (Flow, f64, bool) {
        let mesh = self.mesh;
        let points = mesh.points();
        let tets = mesh.tets();
        let nbrs = &mesh.adjacency().neighbors;
        let mut tet = h.face.tet();
        let mut fin = h.face.face();
        let ids = tets[tet as usize];
        let mut v: [Vtx; 4] = [0, 1, 2, 3].map(|i| Vtx {
            id: ids[i],
            p: frame.project(points[ids[i] as usize]),
        });
        let mut t_in = h.t.max(t_floor);
        let mut s_in = match self.scalars {
            Scalars::Point(s) => {
                let l = FACE_VERTS[fin];
                h.bary[0] * s[v[l[0]].id as usize]
                    + h.bary[1] * s[v[l[1]].id as usize]
                    + h.bary[2] * s[v[l[2]].id as usize]
            }
            Scalars::Cell(c) => c[tet as usize],
        };
        let mut any = false;
        loop {
            if *steps_left == 0 {
                stats.lost_rays += 1;
                return (Flow::Stop, t_in, any);
            }
            *steps_left -= 1;
            // Orientation of every directed edge i -> j of the tet.
            let mut raw = [[0f64; 4]; 4];
            let mut sg = [[0i8; 4]; 4];
            for i in 0..4 {
                for j in i + 1..4 {
                    let (r, s, degenerate) =
                        orient_edge([v[i].p[0], v[i].p[1]], [v[j].p[0], v[j].p[1]]);
                    stats.degenerate_resolved += degenerate as u64;
                    raw[i][j] = r;
                    raw[j][i] = -r;
                    sg[i][j] = s;
                    sg[j][i] = -s;
                }
            }
            let mut exit = None;
            for f in 0..4 {
                if f == fin {
                    continue;
                }
                let [a, b, c] = FACE_VERTS[f];
                let s = sg[a][b];
                if s != 0 && s == sg[b][c] && s == sg[c][a] {
                    exit = Some((f, s));
                    break;
                }
            }
            let Some((f, s)) = exit else {
                stats.lost_rays += 1;
                return (Flow::Stop, t_in, any);
            };
            let [a, b, c] = FACE_VERTS[f];
            let w = barycentric(s, raw[b][c], raw[c][a], raw[a][b]);
            let t_face = w[0] * v[a].p[2] + w[1] * v[b].p[2] + w[2] * v[c].p[2];
            let t_out = t_face.max(t_in);
            let (s0, s1) = match self.scalars {
                Scalars::Point(sc) => (
                    s_in,
                    w[0] * sc[v[a].id as usize]
                        + w[1] * sc[v[b].id as usize]
                        + w[2] * sc[v[c].id as usize],
                ),
                Scalars::Cell(cv) => (cv[tet as usize], cv[tet as usize]),
            };
            stats.crossings += 1;
            if t_out >= 0.0 {
                let mut seg = Segment {
                    t0: t_in,
                    t1: t_out,
                    s0,
                    s1,
                    cell: tet,
                };
                if seg.t0 < 0.0 {
                    seg.s0 = seg.scalar_at(0.0);
                    seg.t0 = 0.0;
                }
                any = true;
                if sink.segment(&seg) == Flow::Stop {
                    return (Flow::Stop, t_out, any);
                }
            }
            let nb = nbrs[tet as usize][f];
            if nb == BOUNDARY {
                return (Flow::Continue, t_out, any);
            }
            let next = FaceRef(nb);
            let ntet = next.tet();
            let nfin = next.face();
            let nids = tets[ntet as usize];
            let mut nv = [v[0]; 4];
            for k in 0..4 {
                let id = nids[k];
                nv[k] = if k == nfin {
                    Vtx {
                        id,
                        p: frame.project(points[id as usize]),
                    }
                } else {
                    // One of the three shared vertices: reuse its projection.
                    match [v[a], v[b], v[c]].into_iter().find(|x| x.id == id) {
                        Some(x) => x,
                        None => Vtx {
                            id,
                            p: frame.project(points[id as usize]),
                        },
                    }
                };
            }
            v = nv;
            tet = ntet;
            fin = nfin;
            t_in = t_out;
            s_in = s1;
        }
    }
}
