//! Ray traversal of the tet mesh (Garrity's walk): a ray → front-to-back
//! [`Segment`](crate::integrate::Segment)s pushed into any
//! [`SegmentSink`].
//!
//! - [`frame`]: the per-ray projection frame;
//! - [`predicates`]: the exact, symbolically perturbed orientation test all decisions use;
//! - [`crossing`]: the ray–face crossing test, shared by the entry search and the walk;
//! - [`bvh`]: the boundary-face BVH (the entry aggregate), built once per mesh;
//! - [`raster`]: boundary faces binned per image tile, once per frame;
//! - [`tracer`]: the entry strategies and the driver that walks a ray's passes;
//! - [`walk`]: the walk of one pass through face adjacency;
//! - [`lanes`]: a batch of rays walked together in SIMD lanes, bit for bit the same walk.
//!
//! How consistency is guaranteed: every vertex is projected onto the plane perpendicular to
//! the ray (coordinates computed the same way wherever the vertex is met). The ray is the
//! origin of that plane, perturbed symbolically by `(ε, ε²)`. Whether the ray crosses a face
//! depends only on the signs of the three edge orientations (exact predicates, plus the
//! perturbation when one is exactly zero), so both tets sharing a face agree on it. For any
//! four projected points, a generic point lies in exactly 0 or 2 of the 4 triangles, so every
//! tet the ray enters has exactly one other crossed face: the walk cannot leak or branch,
//! it visits each tet at most once per ray, and it ends on a boundary face.

pub mod bvh;
pub mod coherent;
pub mod crossing;
pub mod frame;
pub mod lanes;
pub mod predicates;
pub mod raster;
pub mod tracer;
pub mod walk;

pub use crate::base::ray::Ray;
pub use coherent::{WalkCacheUse, WalkCaching, WalkPlan};
pub use tracer::{EntryStrategy, Scalars, TraceScratch, TraceStats, Tracer};

use crate::base::transfer::TransparentRange;
use crate::integrate::skip::TransparentCells;
use crate::integrate::SegmentSink;

/// Anything that turns a ray into segments pushed front to back into a sink: the tet walker
/// ([`Tracer`]) and the uniform-grid marcher. Both honour the ray's far limit `t_max`. The
/// renderer and the integrators are shared.
pub trait RaySource: Sync {
    /// Per-thread scratch memory.
    type Scratch: Default + Send;
    /// Whether a scene's context (`crate::base::context`: the boundary surface and slices)
    /// can be drawn with this source's rays: its segments are exact linear pieces of cells
    /// and it gives its boundary crossings ([`RaySource::boundary_crossings`]). False by
    /// default; the tet walker's is true.
    const DRAWS_CONTEXT: bool = false;
    /// Push the segments of `ray` (with `0 ≤ t ≤ ray.t_max`) into `sink` until it says stop.
    fn trace_ray<S: SegmentSink>(
        &self,
        ray: &Ray,
        sink: &mut S,
        scratch: &mut Self::Scratch,
        stats: &mut TraceStats,
    );
    /// Trace each of `rays` into the sink of the same index, as [`RaySource::trace_ray`]
    /// does one by one (the default); a source may walk them together, provided every sink
    /// receives the same segments and `stats` the same counters (the tet walker's SIMD
    /// lanes: [`lanes`]). Rays beyond the end of `sinks` are not traced.
    fn trace_batch<S: SegmentSink>(
        &self,
        rays: &[Ray],
        sinks: &mut [S],
        scratch: &mut Self::Scratch,
        stats: &mut TraceStats,
    ) {
        for (r, s) in rays.iter().zip(sinks.iter_mut()) {
            self.trace_ray(r, s, scratch, stats);
        }
    }
    /// How a frame of `camera`'s pixel centres (`tiles` tiles of the tile driver) uses a
    /// record of its walks ([`coherent`]), under `caching`, the record holding at most
    /// `limit` bytes. [`WalkPlan::Walk`] by default (a source that does not record).
    fn walk_plan(
        &self,
        camera: &crate::base::camera::Camera,
        caching: WalkCaching,
        tiles: usize,
        limit: u64,
    ) -> WalkPlan {
        let _ = (camera, caching, tiles, limit);
        WalkPlan::Walk
    }
    /// Trace tile `tile`'s rays into the sinks of the same index under `plan` (replayed,
    /// recorded or walked): every sink receives the segments [`RaySource::trace_batch`]
    /// gives (the default).
    #[allow(clippy::too_many_arguments)]
    fn trace_tile<S: SegmentSink>(
        &self,
        plan: &WalkPlan,
        tile: usize,
        rays: &[Ray],
        sinks: &mut [S],
        scratch: &mut Self::Scratch,
        stats: &mut TraceStats,
    ) {
        let _ = (plan, tile);
        self.trace_batch(rays, sinks, scratch, stats)
    }
    /// End a frame's `plan` (`complete`: every tile traced) and say what it did.
    fn walk_done(&self, plan: &WalkPlan, complete: bool) -> WalkCacheUse {
        let _ = (plan, complete);
        WalkCacheUse::None
    }
    /// The cells (numbered as in this source's segments) whose whole scalar range lies in
    /// one of `ranges`, for the exact integrator to skip; `None` when there are none or the
    /// source does not know its cells' ranges (the default).
    fn transparent_cells(&self, ranges: &[TransparentRange]) -> Option<TransparentCells> {
        let _ = ranges;
        None
    }
    /// Every crossing of `ray` with the source's boundary surface at `t_lo ≤ t ≤ t_hi`,
    /// sorted by `t`, into `out` (cleared first); `false` when the source has no boundary
    /// surface to draw (the default: a grid, a caller's source).
    fn boundary_crossings(
        &self,
        ray: &Ray,
        t_lo: f64,
        t_hi: f64,
        out: &mut Vec<BoundaryCrossing>,
    ) -> bool {
        let _ = (ray, t_lo, t_hi);
        out.clear();
        false
    }
}

/// One crossing of a ray with a boundary face of the mesh (a face with no neighbour).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryCrossing {
    /// Ray distance of the crossing.
    pub t: f64,
    /// The face's unit normal (world; either orientation).
    pub normal: glam::DVec3,
    /// The face's corners (world units).
    pub corners: [glam::DVec3; 3],
    /// Barycentric weights of the crossing point for `corners` (sum 1; from the exact
    /// crossing test, so a ray through a vertex or an edge crosses exactly one of the faces
    /// there per sheet of the surface).
    pub bary: [f64; 3],
}

impl BoundaryCrossing {
    /// The distance (world units) from the crossing point to the nearest edge of its face:
    /// `min_i λ_i · h_i`, `h_i` the triangle's height over the edge opposite corner `i`.
    pub fn edge_distance(&self) -> f64 {
        let [a, b, c] = self.corners;
        let twice_area = (b - a).cross(c - a).length();
        let edges = [(c - b).length(), (a - c).length(), (b - a).length()];
        (0..3)
            .map(|i| {
                if edges[i] > 0.0 {
                    self.bary[i].max(0.0) * twice_area / edges[i]
                } else {
                    0.0
                }
            })
            .fold(f64::INFINITY, f64::min)
    }
}

thread_local! {
    /// The face hits of [`Tracer`]'s boundary crossings (reused between rays).
    static BOUNDARY_HITS: std::cell::RefCell<Vec<crossing::FaceHit>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

impl RaySource for Tracer<'_> {
    type Scratch = TraceScratch;
    const DRAWS_CONTEXT: bool = true;
    fn trace_ray<S: SegmentSink>(
        &self,
        ray: &Ray,
        sink: &mut S,
        scratch: &mut TraceScratch,
        stats: &mut TraceStats,
    ) {
        self.trace(ray, sink, scratch, stats)
    }
    fn trace_batch<S: SegmentSink>(
        &self,
        rays: &[Ray],
        sinks: &mut [S],
        scratch: &mut TraceScratch,
        stats: &mut TraceStats,
    ) {
        Tracer::trace_batch(self, rays, sinks, scratch, stats)
    }
    fn walk_plan(
        &self,
        camera: &crate::base::camera::Camera,
        caching: WalkCaching,
        tiles: usize,
        limit: u64,
    ) -> WalkPlan {
        Tracer::walk_plan(self, camera, caching, tiles, limit)
    }
    fn trace_tile<S: SegmentSink>(
        &self,
        plan: &WalkPlan,
        tile: usize,
        rays: &[Ray],
        sinks: &mut [S],
        scratch: &mut TraceScratch,
        stats: &mut TraceStats,
    ) {
        Tracer::trace_tile(self, plan, tile, rays, sinks, scratch, stats)
    }
    fn walk_done(&self, plan: &WalkPlan, complete: bool) -> WalkCacheUse {
        Tracer::walk_done(self, plan, complete)
    }
    fn transparent_cells(&self, ranges: &[TransparentRange]) -> Option<TransparentCells> {
        let mesh = self.mesh();
        let tets = mesh.tets();
        match self.scalars() {
            Scalars::Point(s) => TransparentCells::build(tets.len(), ranges, |c| {
                let v = tets[c].map(|i| s[i as usize]);
                if v.iter().any(|x| x.is_nan()) {
                    return (f64::NAN, f64::NAN);
                }
                (
                    v[0].min(v[1]).min(v[2].min(v[3])),
                    v[0].max(v[1]).max(v[2].max(v[3])),
                )
            }),
            Scalars::Cell(s) => TransparentCells::build(tets.len(), ranges, |c| (s[c], s[c])),
        }
    }
    /// The crossings of the ray's (perturbed) line with the boundary faces, from the
    /// boundary BVH and the exact crossing test the walk uses: each pass of the walk starts
    /// and ends at one of them.
    fn boundary_crossings(
        &self,
        ray: &Ray,
        t_lo: f64,
        t_hi: f64,
        out: &mut Vec<BoundaryCrossing>,
    ) -> bool {
        out.clear();
        let mesh = self.mesh();
        let frame = frame::RayFrame::new(ray);
        BOUNDARY_HITS.with(|h| {
            let mut hits = h.borrow_mut();
            hits.clear();
            self.bvh()
                .query(&frame, mesh.points(), mesh.tets(), t_lo, t_hi, &mut hits);
            for h in hits.iter().filter(|h| h.t >= t_lo && h.t <= t_hi) {
                let ids = mesh.tets()[h.face.tet() as usize];
                let l = crate::mesh::FACE_VERTS[h.face.face()];
                let corners = l.map(|k| mesh.points()[ids[k] as usize]);
                let n = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
                out.push(BoundaryCrossing {
                    t: h.t,
                    normal: n.normalize_or_zero(),
                    corners,
                    bary: h.bary,
                });
            }
        });
        out.sort_unstable_by(|a, b| a.t.total_cmp(&b.t));
        true
    }
}
