//! The tracer: one ray → its passes through the mesh, each walked by [`super::walk`].
//!
//! Where the passes start is an [`EntryStrategy`], chosen per ray from what the tracer
//! knows (the frame's tile lists, convexity, whether the origin may be inside):
//! - [`EntryStrategy::TileList`]: the ray's tile lists its candidate faces; all are tested
//!   and the entering crossings walked in `(t, face)` order (on a convex mesh the previous
//!   ray's entry face is tried first: when the ray enters through it, it is the only entry);
//! - [`EntryStrategy::Convex`]: a convex mesh is entered at most once; the previous ray's
//!   entry face is tried first, then the BVH;
//! - [`EntryStrategy::Stream`]: entries from the BVH one at a time, closest first, each beyond
//!   the previous pass's end (non-convex meshes, holes, components);
//! - [`EntryStrategy::OriginTet`]: the origin lies strictly inside a known tet (the
//!   perspective eye): start there, then stream the re-entries;
//! - [`EntryStrategy::Line`]: the origin may be inside: every boundary crossing of the ray's
//!   line, walking the pass that contains the origin from its entry behind it.
//!
//! One driver ([`Tracer::trace`]) walks the passes any strategy yields, so counting, the far
//! limit and stopping are written once.

use glam::DVec3;

use super::bvh::{BoundaryBvh, EntryQuery};
use super::crossing::{face_crossing, FaceHit};
use super::frame::RayFrame;
use super::raster::EntryRaster;
use super::walk::{PassArgs, PassEnd};
use crate::base::error::{Error, Result};
use crate::base::ray::Ray;
use crate::integrate::{Flow, ScalarRecipe, Segment, SegmentSink};
use crate::mesh::{FaceRef, Mesh, BOUNDARY, FACE_VERTS};

/// The scalar the walk interpolates: one value per vertex (linear in each tet) or per tet.
#[derive(Debug, Clone, Copy)]
pub enum Scalars<'a> {
    /// One value per mesh point.
    Point(&'a [f64]),
    /// One value per tet (the mesh's tet order).
    Cell(&'a [f64]),
}

/// Counters for one or many traced rays. `lost_rays` must be 0 on a valid mesh.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TraceStats {
    /// Rays traced.
    pub rays: u64,
    /// Rays that entered the mesh at least once (within `0 ≤ t ≤ t_max`).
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
    /// A rendered frame's counters include its secondary (shadow) rays lost.
    pub lost_rays: u64,
    /// Re-entries: passes after a ray's first (it left the mesh and the entry search found
    /// where it comes back: non-convex meshes, holes, components, cracks).
    pub reentries: u64,
    /// Rays that started in the tet containing their origin (camera inside the mesh).
    pub origin_starts: u64,
    /// Pixels of the image the rays were traced for (set by the image driver: equal to
    /// `rays` when every pixel is traced, more with adaptive sampling).
    pub pixels: u64,
}

impl TraceStats {
    /// How many counters a [`TraceStats`] has.
    pub const COUNTERS: usize = 10;

    /// Every counter, in field order. The destructuring names every field: a new counter
    /// does not compile until it is listed here (and so summed, sent and received).
    pub fn counters(&self) -> [u64; Self::COUNTERS] {
        let TraceStats {
            rays,
            rays_hit,
            crossings,
            passes,
            faces_tested,
            degenerate_resolved,
            lost_rays,
            reentries,
            origin_starts,
            pixels,
        } = *self;
        [
            rays,
            rays_hit,
            crossings,
            passes,
            faces_tested,
            degenerate_resolved,
            lost_rays,
            reentries,
            origin_starts,
            pixels,
        ]
    }

    /// The counters [`TraceStats::counters`] gave.
    pub fn from_counters(c: [u64; Self::COUNTERS]) -> TraceStats {
        let [rays, rays_hit, crossings, passes, faces_tested, degenerate_resolved, lost_rays, reentries, origin_starts, pixels] =
            c;
        TraceStats {
            rays,
            rays_hit,
            crossings,
            passes,
            faces_tested,
            degenerate_resolved,
            lost_rays,
            reentries,
            origin_starts,
            pixels,
        }
    }

    /// Add another set of counters (every one of them, [`TraceStats::counters`]).
    pub fn merge(&mut self, o: &TraceStats) {
        let (mut a, b) = (self.counters(), o.counters());
        a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        *self = TraceStats::from_counters(a);
    }
}

/// Per-thread scratch memory, reused between rays.
#[derive(Debug, Default)]
pub struct TraceScratch {
    pub(super) hits: Vec<FaceHit>,
    /// The entry face of the previous ray traced with this scratch (coherence hint for
    /// convex meshes).
    pub(super) last_entry: Option<FaceRef>,
    /// The lane walk's batch ([`Tracer::trace_batch`]).
    pub(super) batch: super::lanes::BatchScratch,
    /// A tile's walk records while they are made ([`super::coherent`]).
    pub(super) records: Vec<super::coherent::Rec>,
}

/// A point known to lie strictly inside a tet (the perspective eye), with that tet and the
/// point's barycentric coordinates in it.
#[derive(Debug, Clone, Copy)]
struct OriginTet {
    point: DVec3,
    tet: u32,
    lambda: [f64; 4],
}

/// How the passes of one ray are found (see the module documentation).
#[derive(Debug, Clone, Copy)]
pub enum EntryStrategy<'r> {
    /// The candidate faces of the ray's image tile.
    TileList(&'r [FaceRef]),
    /// A convex mesh, origin outside: at most one entry.
    Convex,
    /// Entries from the BVH one at a time, closest first.
    Stream,
    /// Start in the tet strictly containing the origin, then stream the re-entries.
    OriginTet,
    /// Every boundary crossing of the ray's line; the pass containing the origin is walked
    /// from its entry behind it.
    Line,
}

/// Where one pass starts: the entry crossing, and the distance below which its segments
/// are not produced (the end of the passes walked before, or 0).
#[derive(Debug, Clone, Copy)]
struct PassStart {
    hit: FaceHit,
    t_floor: f64,
}

/// The state of one ray's passes: where segments go, the far limit, the steps left (the
/// walk's bound, shared by all passes) and whether any pass produced a segment.
struct Passes<'f, 's, S> {
    frame: &'f RayFrame,
    t_max: f64,
    sink: &'s mut S,
    steps: u64,
    any: bool,
    /// Passes walked.
    passes: u64,
}

impl<'f, 's, S: SegmentSink> Passes<'f, 's, S> {
    /// The state before the first pass of `ray` (steps bounded by the tet count).
    fn new(frame: &'f RayFrame, ray: &Ray, sink: &'s mut S, tets: usize) -> Self {
        Passes {
            frame,
            t_max: ray.t_max,
            sink,
            steps: tets as u64 + 8,
            any: false,
            passes: 0,
        }
    }

    /// The ray's counters, once its passes are walked (`started_inside`: it started in
    /// the origin's tet, already counted as a hit).
    fn count(&self, started_inside: bool, stats: &mut TraceStats) {
        if self.any && !started_inside {
            stats.rays_hit += 1;
        }
        stats.reentries += self.passes.saturating_sub(1);
    }
}

/// Traces rays through a mesh with one choice of scalar.
#[derive(Debug, Clone)]
pub struct Tracer<'a> {
    mesh: &'a Mesh,
    scalars: Scalars<'a>,
    bvh: std::sync::Arc<BoundaryBvh>,
    /// Inflated mesh bounds: an origin outside them cannot be inside the mesh.
    lo: DVec3,
    hi: DVec3,
    /// Rounding slack for "the next entry lies beyond the last exit" (world units).
    slack: f64,
    /// The mesh has boundary faces lying against each other (non-conforming faces): a
    /// ray may re-enter behind such a face before the point where it left (the two sides'
    /// faces bent apart), so the stream of entries does not skip ahead to the exit.
    reenter_behind: bool,
    origin_tet: Option<OriginTet>,
    /// Boundary faces binned by image tile for the frame's camera.
    raster: Option<std::sync::Arc<EntryRaster>>,
    /// Whether [`Tracer::trace_batch`] walks rays in SIMD lanes (default) or one by one.
    lanes: bool,
    /// The lane walk's instruction set.
    lane_isa: super::lanes::LaneIsa,
    /// The per-frame preparation came from the mesh's cache ([`Tracer::for_camera`]).
    from_cache: bool,
}

/// The last camera's per-frame preparation of a mesh ([`Tracer::for_camera`]), kept in the
/// mesh's derived structures (its geometry never changes).
#[derive(Debug, Default)]
struct FrameCache {
    last: std::sync::Mutex<Option<FramePrep>>,
}

/// What [`Tracer::for_camera`] prepares for one camera.
#[derive(Debug, Clone)]
struct FramePrep {
    camera: crate::base::camera::Camera,
    origin_tet: Option<OriginTet>,
    raster: Option<std::sync::Arc<EntryRaster>>,
}

impl<'a> Tracer<'a> {
    /// A tracer over `mesh` interpolating `scalars`: one value per point
    /// ([`Scalars::Point`]) or per tet ([`Scalars::Cell`]); any other length is an error.
    /// The mesh's boundary BVH is built on the first call for a mesh, then shared.
    pub fn new(mesh: &'a Mesh, scalars: Scalars<'a>) -> Result<Tracer<'a>> {
        let (kind, have, want) = match scalars {
            Scalars::Point(s) => ("point", s.len(), mesh.points().len()),
            Scalars::Cell(s) => ("cell", s.len(), mesh.num_tets()),
        };
        if have != want {
            return Err(Error::Field(format!(
                "{have} {kind} scalars given, the mesh has {want} {kind}s"
            )));
        }
        let (lo, hi) = mesh.bounds();
        let m = 1e-6 * (hi - lo).length() + 1e-12 * lo.abs().max(hi.abs()).max_element();
        Ok(Tracer {
            mesh,
            scalars,
            bvh: BoundaryBvh::of(mesh),
            lo: lo - DVec3::splat(m),
            hi: hi + DVec3::splat(m),
            slack: 1e-9 * (hi - lo).length(),
            reenter_behind: mesh.report().nonconforming_faces > 0,
            origin_tet: None,
            raster: None,
            lanes: true,
            lane_isa: super::lanes::LaneIsa::Native,
            from_cache: false,
        })
    }

    /// Locate `origin` (e.g. a perspective eye shared by all rays) in the mesh, so that rays
    /// starting there begin in the tet containing it instead of walking in from behind. Only
    /// a point strictly inside a tet (all barycentric coordinates above 1e-9) is used; on a
    /// face, edge or vertex the rays fall back to walking from their entry behind the origin.
    /// Brute force over all tets (O(n), in parallel): once per frame.
    pub fn with_origin(mut self, origin: DVec3) -> Self {
        use rayon::prelude::*;
        let inside = origin.cmpge(self.lo).all() && origin.cmple(self.hi).all();
        if !inside {
            return self;
        }
        let mesh = self.mesh;
        self.origin_tet = (0..mesh.num_tets() as u32)
            .into_par_iter()
            .filter_map(|t| {
                let l = crate::mesh::gradient::barycentric(mesh.tet_points(t), origin)?;
                (l.iter().all(|&x| x > 1e-9)).then_some((t, l))
            })
            .min_by_key(|(t, _)| *t)
            .map(|(tet, lambda)| OriginTet {
                point: origin,
                tet,
                lambda,
            });
        self
    }

    /// [`Tracer::with_origin`] (the eye of a perspective `camera`) and
    /// [`Tracer::with_camera`]: the per-frame preparation of `camera`'s rays. Both depend on
    /// the mesh's geometry and the camera only, never on the scalars, so the mesh keeps the
    /// last camera's preparation: a series or any run of frames with the same camera on the
    /// same mesh (or its clones) prepares once ([`Tracer::prepared_from_cache`]).
    pub fn for_camera(mut self, camera: &crate::base::camera::Camera) -> Self {
        let cache = self.mesh.derived(|_| FrameCache::default());
        let mut last = match cache.last.lock() {
            Ok(l) => l,
            Err(p) => p.into_inner(),
        };
        if let Some(prep) = last.as_ref().filter(|p| p.camera == *camera) {
            self.origin_tet = prep.origin_tet;
            self.raster = prep.raster.clone();
            self.from_cache = true;
            return self;
        }
        if let crate::base::camera::Projection::Perspective { .. } = camera.projection() {
            self = self.with_origin(camera.eye());
        }
        self = self.with_camera(camera);
        *last = Some(FramePrep {
            camera: *camera,
            origin_tet: self.origin_tet,
            raster: self.raster.clone(),
        });
        self
    }

    /// The tet containing the origin that rays from there start in ([`Tracer::with_origin`]).
    pub(super) fn origin_tet_id(&self) -> Option<u32> {
        self.origin_tet.map(|o| o.tet)
    }

    /// The tet strictly containing `point` when it is the origin this tracer located
    /// ([`Tracer::with_origin`], [`Tracer::for_camera`]'s perspective eye): the tet rays from
    /// there start in. `None` for another point, or when the origin lies outside the mesh
    /// or on a face, edge or vertex (then rays from it find their passes along their line).
    pub fn origin_tet_at(&self, point: DVec3) -> Option<u32> {
        self.origin_tet.filter(|o| o.point == point).map(|o| o.tet)
    }

    /// Whether [`Tracer::for_camera`] found its camera's preparation in the mesh's cache.
    pub fn prepared_from_cache(&self) -> bool {
        self.from_cache
    }

    /// Bin the boundary faces for `camera` (once per frame), so that its rays find their entry
    /// faces in a short per-tile list instead of the BVH. Rays that are not this camera's
    /// (or fall outside the image) still use the BVH; results are identical either way.
    pub fn with_camera(mut self, camera: &crate::base::camera::Camera) -> Self {
        self.raster = EntryRaster::build(self.mesh, camera).map(std::sync::Arc::new);
        self
    }

    /// Whether [`Tracer::trace_batch`] walks its rays together in SIMD lanes (`true`, the
    /// default) or one by one with [`Tracer::trace`] (the reference: both give the same
    /// segments and counters).
    pub fn with_lanes(mut self, lanes: bool) -> Self {
        self.lanes = lanes;
        self
    }

    /// Whether [`Tracer::trace_batch`] uses lanes ([`Tracer::with_lanes`]).
    pub fn lanes(&self) -> bool {
        self.lanes
    }

    /// The instruction set of the lane walk (default [`super::lanes::LaneIsa::Native`]).
    pub fn with_lane_isa(mut self, isa: super::lanes::LaneIsa) -> Self {
        self.lane_isa = isa;
        self
    }

    /// The lane walk's instruction set ([`Tracer::with_lane_isa`]).
    pub fn lane_isa(&self) -> super::lanes::LaneIsa {
        self.lane_isa
    }

    /// The mesh traced.
    pub fn mesh(&self) -> &'a Mesh {
        self.mesh
    }

    /// The scalars interpolated.
    pub fn scalars(&self) -> Scalars<'a> {
        self.scalars
    }

    /// The mesh's boundary BVH.
    pub fn bvh(&self) -> &BoundaryBvh {
        &self.bvh
    }

    /// The strategy that finds `ray`'s passes.
    pub fn strategy(&self, ray: &Ray) -> EntryStrategy<'_> {
        let o = ray.origin;
        let inside_box = o.cmpge(self.lo).all() && o.cmple(self.hi).all();
        if !inside_box {
            if let Some(c) = self.raster.as_ref().and_then(|r| r.candidates(ray)) {
                return EntryStrategy::TileList(c);
            }
            if self.mesh.is_convex() {
                return EntryStrategy::Convex;
            }
            return EntryStrategy::Stream;
        }
        match self.origin_tet {
            Some(ot) if ot.point == o => EntryStrategy::OriginTet,
            _ => EntryStrategy::Line,
        }
    }

    /// Trace one ray, pushing its segments (with `0 ≤ t ≤ ray.t_max`) into `sink` front to
    /// back, until the ray leaves the mesh for the last time, reaches its far limit, or the
    /// sink says stop.
    pub fn trace<S: SegmentSink>(
        &self,
        ray: &Ray,
        sink: &mut S,
        scratch: &mut TraceScratch,
        stats: &mut TraceStats,
    ) {
        stats.rays += 1;
        let frame = RayFrame::new(ray);
        let mut w = Passes::new(&frame, ray, sink, self.mesh.num_tets());
        let mut started_inside = false;
        match self.strategy(ray) {
            s @ (EntryStrategy::TileList(_) | EntryStrategy::Convex) => {
                // The tile's candidates, or none: a convex mesh's single entry from the BVH.
                let tile = match s {
                    EntryStrategy::TileList(c) => Some(c),
                    _ => None,
                };
                let hits = &mut scratch.hits;
                self.entries(
                    tile,
                    &frame,
                    ray.t_max,
                    hits,
                    &mut scratch.last_entry,
                    stats,
                );
                self.walk_sorted(hits, |_, _| true, &mut w, stats);
            }
            EntryStrategy::Stream => {
                let q = EntryQuery {
                    t_lo: 0.0,
                    t_hi: ray.t_max,
                    after: None,
                };
                self.stream(q, f64::NEG_INFINITY, &mut w, stats);
            }
            EntryStrategy::OriginTet => {
                let done = self
                    .origin_tet
                    .and_then(|ot| self.start_in_origin_tet(ot, &mut w, stats));
                match done {
                    Some(None) => {}
                    Some(Some(t_end)) => {
                        // Re-entries beyond the end of this pass (or anywhere ahead of the
                        // origin where faces lie against each other).
                        let t_lo = if self.reenter_behind {
                            0.0
                        } else {
                            t_end - self.slack
                        };
                        let q = EntryQuery {
                            t_lo,
                            t_hi: ray.t_max,
                            after: None,
                        };
                        self.stream(q, t_end, &mut w, stats);
                    }
                    None => self.line(scratch, &mut w, stats),
                }
                // A ray started in the origin's tet is counted as a hit there.
                started_inside = done.is_some();
            }
            EntryStrategy::Line => self.line(scratch, &mut w, stats),
        }
        w.count(started_inside, stats);
    }

    /// The entries of a ray whose strategy finds them up front into `hits`, sorted by
    /// `(t, face)`: the entering crossings at `0 ≤ t ≤ t_max` among the faces of its
    /// tile (`Some`: [`EntryStrategy::TileList`]), or a convex mesh's single entry (`None`:
    /// [`EntryStrategy::Convex`]).
    pub(super) fn entries(
        &self,
        tile: Option<&[FaceRef]>,
        frame: &RayFrame,
        t_max: f64,
        hits: &mut Vec<FaceHit>,
        last_entry: &mut Option<FaceRef>,
        stats: &mut TraceStats,
    ) {
        hits.clear();
        match tile {
            Some(cands) => {
                let convex = self.mesh.is_convex();
                if convex {
                    if let Some(h) = self.hinted_entry(frame, t_max, *last_entry, stats) {
                        hits.push(h);
                        return;
                    }
                }
                for &f in cands {
                    if let Some(h) = face_crossing(frame, self.mesh.points(), self.mesh.tets(), f) {
                        if h.entering && h.t >= 0.0 && h.t <= t_max {
                            hits.push(h);
                        }
                    }
                }
                stats.faces_tested += cands.len() as u64;
                hits.sort_unstable_by(|a, b| a.t.total_cmp(&b.t).then(a.face.cmp(&b.face)));
                if let (true, Some(h)) = (convex, hits.first()) {
                    *last_entry = Some(h.face);
                }
            }
            None => hits.extend(self.convex_entry(frame, t_max, last_entry, stats)),
        }
    }

    /// Walk one pass and end it.
    fn pass<S: SegmentSink>(
        &self,
        w: &mut Passes<'_, '_, S>,
        start: PassStart,
        stats: &mut TraceStats,
    ) -> PassEnd {
        stats.passes += 1;
        w.passes += 1;
        let a = PassArgs {
            frame: w.frame,
            hit: &start.hit,
            t_floor: start.t_floor,
            t_max: w.t_max,
            sink: w.sink,
            steps_left: &mut w.steps,
        };
        let end = self.walk(a, stats);
        w.any |= end.hit;
        w.sink.pass_end();
        end
    }

    /// Walk the sorted entries `hits` for which `keep(index, hit)` holds, in order, each
    /// pass starting no earlier than the end of the passes before.
    fn walk_sorted<S: SegmentSink>(
        &self,
        hits: &[FaceHit],
        keep: impl Fn(usize, &FaceHit) -> bool,
        w: &mut Passes<'_, '_, S>,
        stats: &mut TraceStats,
    ) {
        let mut t_done = f64::NEG_INFINITY;
        for (i, h) in hits.iter().enumerate() {
            if !keep(i, h) {
                continue;
            }
            let start = PassStart {
                hit: *h,
                t_floor: t_done,
            };
            let end = self.pass(w, start, stats);
            t_done = t_done.max(end.t_end);
            if end.flow == Flow::Stop {
                break;
            }
        }
    }

    /// The single entry of a convex mesh: the previous ray's entry face when the ray
    /// enters through it ([`Self::hinted_entry`]), else the BVH's first entry.
    fn convex_entry(
        &self,
        frame: &RayFrame,
        t_max: f64,
        last_entry: &mut Option<FaceRef>,
        stats: &mut TraceStats,
    ) -> Option<FaceHit> {
        let mesh = self.mesh;
        let h = self
            .hinted_entry(frame, t_max, *last_entry, stats)
            .or_else(|| {
                let q = EntryQuery {
                    t_lo: 0.0,
                    t_hi: t_max,
                    after: None,
                };
                let e = self.bvh.first_entry(frame, mesh.points(), mesh.tets(), &q);
                stats.faces_tested += e.tested as u64;
                e.hit
            });
        if let Some(h) = h {
            *last_entry = Some(h.face);
        }
        h
    }

    /// On a convex mesh, the entry through face `last` (the previous ray's entry) when the
    /// ray enters through it at `0 ≤ t ≤ t_max`: the exact crossing test makes any entering
    /// crossing *the* entry, and neighbouring rays mostly share it.
    fn hinted_entry(
        &self,
        frame: &RayFrame,
        t_max: f64,
        last: Option<FaceRef>,
        stats: &mut TraceStats,
    ) -> Option<FaceHit> {
        let mesh = self.mesh;
        let f = last?;
        stats.faces_tested += 1;
        face_crossing(frame, mesh.points(), mesh.tets(), f)
            .filter(|h| h.entering && h.t >= 0.0 && h.t <= t_max)
    }

    /// Walk entries found one at a time by the BVH from `q` on; on a mesh with
    /// non-conforming faces each pass starts no earlier than `t_done` and the end of the
    /// passes before. Each next entry lies beyond
    /// the previous pass's end (up to rounding: a small slack, plus the strict `(t, face)`
    /// order, which also guarantees termination); on a mesh with non-conforming faces only
    /// beyond the previous entry in `(t, face)` order, as the tile lists' entries are walked
    /// ([`Self::walk_sorted`]): the face behind an exit may lie in front of it.
    fn stream<S: SegmentSink>(
        &self,
        mut q: EntryQuery,
        mut t_done: f64,
        w: &mut Passes<'_, '_, S>,
        stats: &mut TraceStats,
    ) {
        let mesh = self.mesh;
        loop {
            let e = self
                .bvh
                .first_entry(w.frame, mesh.points(), mesh.tets(), &q);
            stats.faces_tested += e.tested as u64;
            let Some(h) = e.hit else { break };
            // On a conforming mesh the entry lies beyond the passes before (up to the slack),
            // and the pass starts where it enters, as it always has.
            let t_floor = if self.reenter_behind { t_done } else { 0.0 };
            let end = self.pass(w, PassStart { hit: h, t_floor }, stats);
            if end.flow == Flow::Stop {
                break;
            }
            t_done = t_done.max(end.t_end);
            let t_lo = if self.reenter_behind {
                h.t
            } else {
                end.t_end - self.slack
            };
            q = EntryQuery {
                t_lo,
                t_hi: q.t_hi,
                after: Some((h.t, h.face)),
            };
        }
    }

    /// Every boundary crossing of the ray's line, sorted; the entries at `t ≥ 0` are walked
    /// in order, and so is the pass straddling the origin (an entry behind it not yet
    /// matched by an exit), clipped at `t = 0`.
    fn line<S: SegmentSink>(
        &self,
        scratch: &mut TraceScratch,
        w: &mut Passes<'_, '_, S>,
        stats: &mut TraceStats,
    ) {
        let (frame, t_max) = (w.frame, w.t_max);
        let mesh = self.mesh;
        let hits = &mut scratch.hits;
        hits.clear();
        stats.faces_tested += self.bvh.query(
            frame,
            mesh.points(),
            mesh.tets(),
            f64::NEG_INFINITY,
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
        let keep = |i: usize, h: &FaceHit| {
            h.entering && (h.t >= 0.0 || Some(i) == straddle) && h.t <= t_max
        };
        self.walk_sorted(hits, keep, w, stats);
    }

    /// Start in tet `ot.tet`, which strictly contains the ray origin: the perturbed ray
    /// crosses two of its faces, one behind (t < 0) and one ahead; produce the segment up to
    /// the one ahead and walk on from the neighbour through it. `Some(Some(t_end))`: the
    /// pass ended at `t_end` and re-entries may follow; `Some(None)`: the ray is finished;
    /// `None`: the configuration is not the expected one (the caller falls back to
    /// [`EntryStrategy::Line`]).
    fn start_in_origin_tet<S: SegmentSink>(
        &self,
        ot: OriginTet,
        w: &mut Passes<'_, '_, S>,
        stats: &mut TraceStats,
    ) -> Option<Option<f64>> {
        let (frame, t_max) = (w.frame, w.t_max);
        let sink = &mut *w.sink;
        let mesh = self.mesh;
        let t0 = ot.tet;
        let ids = mesh.tets()[t0 as usize];
        let mut best: Option<FaceHit> = None;
        let mut crossed = 0;
        for f in 0..4 {
            if let Some(h) = face_crossing(frame, mesh.points(), mesh.tets(), FaceRef::new(t0, f)) {
                crossed += 1;
                match best {
                    Some(b) if b.t >= h.t => {}
                    _ => best = Some(h),
                }
            }
        }
        let exit = best?;
        if crossed != 2 || exit.t < 0.0 {
            return None;
        }
        stats.passes += 1;
        w.passes += 1;
        stats.origin_starts += 1;
        let l = FACE_VERTS[exit.face.face()];
        let lambda = ot.lambda;
        let (s0, s1) = match self.scalars {
            Scalars::Point(s) => (
                (0..4).map(|i| lambda[i] * s[ids[i] as usize]).sum::<f64>(),
                exit.bary[0] * s[ids[l[0]] as usize]
                    + exit.bary[1] * s[ids[l[1]] as usize]
                    + exit.bary[2] * s[ids[l[2]] as usize],
            ),
            Scalars::Cell(c) => (c[t0 as usize], c[t0 as usize]),
        };
        stats.crossings += 1;
        stats.rays_hit += 1;
        let mut seg = Segment {
            t0: 0.0,
            t1: exit.t,
            s0,
            s1,
            cell: t0,
        };
        let (start, exit_recipe) = match self.scalars {
            Scalars::Point(_) => (
                ScalarRecipe::Lambda { ids, w: lambda },
                ScalarRecipe::Bary {
                    ids: l.map(|k| ids[k]),
                    w: exit.bary,
                },
            ),
            Scalars::Cell(_) => (ScalarRecipe::Cell, ScalarRecipe::Cell),
        };
        sink.walk_start(&start);
        sink.walk_crossing(&seg, &exit_recipe, t_max);
        if seg.t1 >= t_max {
            // The far limit lies inside the origin's tet.
            seg.s1 = seg.scalar_at(t_max);
            seg.t1 = t_max;
            sink.segment(&seg);
            sink.pass_end();
            return Some(None);
        }
        if sink.segment(&seg) == Flow::Stop {
            sink.pass_end();
            return Some(None);
        }
        // Continue into the neighbour through the exit face: the same face seen from there.
        let nb = mesh.adjacency().neighbors[t0 as usize][exit.face.face()];
        let mut t_end = exit.t;
        if nb != BOUNDARY {
            let h = exit.seen_from(FaceRef(nb), &ids, mesh.tets())?;
            let a = PassArgs {
                frame,
                hit: &h,
                t_floor: exit.t,
                t_max,
                sink,
                steps_left: &mut w.steps,
            };
            let end = self.walk(a, stats);
            t_end = end.t_end;
            if end.flow == Flow::Stop {
                sink.pass_end();
                return Some(None);
            }
        }
        sink.pass_end();
        Some(Some(t_end))
    }
}
