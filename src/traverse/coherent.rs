//! Time coherence: the walks of a frame recorded once and replayed for other values of the
//! same field (a series whose topology and camera stay fixed).
//!
//! A walk's decisions (entries, exit faces, distances `t`, the interpolation weights of each
//! segment's end points) depend on the mesh's geometry and the rays only; the scalars `s0`,
//! `s1` are linear in the field's values with weights the walk computes. A recording sink
//! ([`Recording`]) keeps, per pushed segment, the exit distance, the tet, the weights and
//! which of the tet's points they weigh (one [`Rec`] of 40 bytes), plus a record where a
//! pass starts, where a segment is cut at `t = 0` or at the far limit, and where a pass
//! ends. [`replay`] evaluates the same IEEE expressions, in the same order, on the new
//! values, so every sink receives the segments the walk would give, bit for bit.
//!
//! The whole ray is recorded even when the recording frame's integrator stops early
//! (opacity saturated): the record does not depend on the field, and a later step that
//! sees through where the first one stopped still has its segments. The recording frame
//! walks each ray alone ([`Tracer::trace`]; the lane walk has no recording hooks) and to
//! its end.
//!
//! The record of one frame ([`WalkRecord`]) lives in the mesh's derived slot next to the
//! entry raster's frame cache, keyed by what changes the walk ([`WalkKey`]: the camera with
//! its image size, and whether the field is per point or per tet; the mesh's geometry and
//! topology never change once built, and a new mesh has its own slot; the eye's tet, when
//! the tracer located it, since rays then start there). Only frames whose rays are the
//! camera's pixel centres with nothing but the volume use it (the tile driver's batch path:
//! no clipping, occluders, outline, context or several rays per pixel), so the rays' far
//! limits are the camera's. A record holds one key per mesh: a new key replaces it.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use super::tracer::{Scalars, TraceScratch, TraceStats, Tracer};
use crate::base::camera::Camera;
use crate::base::ray::Ray;
use crate::integrate::{Flow, ScalarRecipe, Segment, SegmentSink};

/// Whether a render records and replays its walks ([`crate::render::RenderOptions`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WalkCaching {
    /// Record the second frame with the same key on the same mesh when its field values
    /// differ from the first's, and replay from the third on: a single render, or the same
    /// values rendered again (another mode, another transfer function), pays nothing; a
    /// series of renders after `Mesh::replace_field_values` reuses its walks (default).
    #[default]
    Auto,
    /// Record the first frame of a key (a series known to follow: the CLI's series render).
    Always,
    /// Never record nor replay.
    Off,
}

/// What a frame did with the walk cache (`RenderOutput::walk_cache`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WalkCacheUse {
    /// The cache was not asked for or not used (a first frame under
    /// [`WalkCaching::Auto`], a ray source that does not record).
    #[default]
    None,
    /// This frame's walks were recorded (`bytes` of records for `segments` segments).
    Recorded {
        /// Bytes held by the record.
        bytes: u64,
        /// Segments recorded.
        segments: u64,
    },
    /// This frame replayed a record instead of walking.
    Replayed {
        /// Bytes held by the record.
        bytes: u64,
        /// Segments in the record.
        segments: u64,
    },
    /// The record would exceed its memory limit (`limit` bytes): this frame and later ones
    /// with the same key walk again.
    OverBudget {
        /// The limit in bytes.
        limit: u64,
    },
    /// The frame cannot use a record (clipping, occluders, an outline, context, several
    /// rays per pixel, adaptive sampling or the surfaces compositor): it walked.
    NotApplicable,
}

/// What a record depends on besides the mesh (whose slot it lives in).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkKey {
    /// The camera, with its image size.
    pub camera: Camera,
    /// The field is per tet (the walk pushes the tet's value, no weights).
    pub cell_field: bool,
    /// The tet the rays from the eye start in, if the tracer located it
    /// ([`Tracer::with_origin`]; a tracer that did not walks the first pass otherwise).
    pub origin_tet: Option<u32>,
}

/// One record of a walk: 40 bytes. `meta` holds the kind (bits 0–2), the local indices in
/// `tet` of the points the weights weigh (bits 3–8, two bits each) and flags.
#[derive(Debug, Clone, Copy)]
pub struct Rec {
    /// A distance: the segment's exit (raw, before the cut at the far limit), a start's
    /// entry, the far limit; a point start's fourth weight.
    t: f64,
    /// Weights of the scalar's points.
    w: [f64; 3],
    /// The tet whose points the weights weigh (a segment's cell).
    tet: u32,
    meta: u32,
}

/// Bytes per record.
pub const REC_BYTES: u64 = std::mem::size_of::<Rec>() as u64;

const K_SEG: u32 = 0;
const K_S0_BARY: u32 = 1;
const K_S0_FACE: u32 = 2;
const K_S0_LAMBDA: u32 = 3;
const K_S0_CELL: u32 = 4;
const K_TMAX: u32 = 5;
const K_PASS_END: u32 = 6;
const KIND: u32 = 7;
const CLIP0: u32 = 1 << 9;
const CLIPMAX: u32 = 1 << 10;
const S1_BARY: u32 = 1 << 11;

/// The records of one tile's rays, in the tile's ray order.
#[derive(Debug)]
struct TileRecord {
    recs: Vec<Rec>,
    /// End of each ray's records in `recs`.
    ends: Vec<usize>,
    /// The counters of the recording walk.
    stats: TraceStats,
}

/// The recorded walks of one frame, tile by tile.
#[derive(Debug)]
pub struct WalkRecord {
    key: WalkKey,
    tiles: Vec<OnceLock<TileRecord>>,
    bytes: AtomicU64,
    segments: AtomicU64,
    limit: u64,
    over_budget: AtomicBool,
    failed: AtomicBool,
}

impl WalkRecord {
    /// Bytes the record holds.
    pub fn bytes(&self) -> u64 {
        self.bytes.load(Ordering::Relaxed)
    }
    /// Segments recorded.
    pub fn segments(&self) -> u64 {
        self.segments.load(Ordering::Relaxed)
    }
    fn complete(&self) -> bool {
        !self.over_budget.load(Ordering::Relaxed)
            && !self.failed.load(Ordering::Relaxed)
            && self.tiles.iter().all(|t| t.get().is_some())
    }
}

/// A frame's use of the walk cache, from [`Tracer::walk_plan`] to [`Tracer::walk_done`].
#[derive(Debug, Clone)]
pub enum WalkPlan {
    /// Walk every ray.
    Walk,
    /// Walk and record.
    Record(Arc<WalkRecord>),
    /// Replay the record.
    Replay(Arc<WalkRecord>),
    /// Walk: a record for this key would not fit its limit (bytes).
    OverBudget(u64),
}

/// The state of a mesh's walk cache (its derived slot).
#[derive(Debug, Default)]
struct WalkSlot {
    state: Mutex<SlotState>,
}

#[derive(Debug, Default)]
enum SlotState {
    #[default]
    Empty,
    /// A frame with this key was rendered (not recorded), with field values of this hash.
    Seen(WalkKey, u64),
    /// A complete record.
    Ready(Arc<WalkRecord>),
    /// A record for this key did not fit its limit.
    OverBudget(WalkKey, u64),
}

impl Tracer<'_> {
    /// The key of this tracer's frames for `camera`.
    fn walk_key(&self, camera: &Camera) -> WalkKey {
        WalkKey {
            camera: *camera,
            cell_field: matches!(self.scalars(), Scalars::Cell(_)),
            origin_tet: self.origin_tet_id(),
        }
    }

    /// How a frame of `camera`'s pixel centres, `tiles` tiles, uses the mesh's walk cache
    /// under `caching`, a record holding at most `limit` bytes.
    pub fn walk_plan(
        &self,
        camera: &Camera,
        caching: WalkCaching,
        tiles: usize,
        limit: u64,
    ) -> WalkPlan {
        if caching == WalkCaching::Off {
            return WalkPlan::Walk;
        }
        let key = self.walk_key(camera);
        let slot = self.mesh().derived(|_| WalkSlot::default());
        let mut st = match slot.state.lock() {
            Ok(s) => s,
            Err(p) => p.into_inner(),
        };
        let record = match &*st {
            SlotState::Ready(r) if r.key == key => return WalkPlan::Replay(r.clone()),
            SlotState::OverBudget(k, l) if *k == key && *l == limit => {
                return WalkPlan::OverBudget(*l)
            }
            _ if caching == WalkCaching::Always => true,
            SlotState::Seen(k, h) if *k == key => *h != values_hash(self.scalars()),
            _ => false,
        };
        if !record {
            *st = SlotState::Seen(key, values_hash(self.scalars()));
            return WalkPlan::Walk;
        }
        let each = std::mem::size_of::<OnceLock<TileRecord>>() as u64;
        if (tiles as u64).saturating_mul(each) > limit {
            *st = SlotState::OverBudget(key, limit);
            return WalkPlan::OverBudget(limit);
        }
        // The previous record goes now, before the new one grows.
        *st = SlotState::Empty;
        WalkPlan::Record(Arc::new(WalkRecord {
            key,
            tiles: (0..tiles).map(|_| OnceLock::new()).collect(),
            bytes: AtomicU64::new(tiles as u64 * each),
            segments: AtomicU64::new(0),
            limit,
            over_budget: AtomicBool::new(false),
            failed: AtomicBool::new(false),
        }))
    }

    /// End a frame's use of the cache (`complete`: every tile was traced): a complete
    /// record becomes the mesh's; says what the frame did.
    pub fn walk_done(&self, plan: &WalkPlan, complete: bool) -> WalkCacheUse {
        match plan {
            WalkPlan::Walk => WalkCacheUse::None,
            WalkPlan::OverBudget(limit) => WalkCacheUse::OverBudget { limit: *limit },
            WalkPlan::Replay(r) => WalkCacheUse::Replayed {
                bytes: r.bytes(),
                segments: r.segments(),
            },
            WalkPlan::Record(r) => {
                let slot = self.mesh().derived(|_| WalkSlot::default());
                let mut st = match slot.state.lock() {
                    Ok(s) => s,
                    Err(p) => p.into_inner(),
                };
                if r.over_budget.load(Ordering::Relaxed) {
                    *st = SlotState::OverBudget(r.key, r.limit);
                    return WalkCacheUse::OverBudget { limit: r.limit };
                }
                if complete && r.complete() {
                    *st = SlotState::Ready(r.clone());
                    return WalkCacheUse::Recorded {
                        bytes: r.bytes(),
                        segments: r.segments(),
                    };
                }
                *st = SlotState::Empty;
                WalkCacheUse::None
            }
        }
    }

    /// Trace tile `tile`'s rays (the camera's pixel centres, in the tile's order) into the
    /// sinks of the same index under `plan`: replayed from the record, walked and recorded,
    /// or walked ([`Tracer::trace_batch`]). Every sink receives the segments the walk gives.
    pub fn trace_tile<S: SegmentSink>(
        &self,
        plan: &WalkPlan,
        tile: usize,
        rays: &[Ray],
        sinks: &mut [S],
        scratch: &mut TraceScratch,
        stats: &mut TraceStats,
    ) {
        let n = rays.len().min(sinks.len());
        match plan {
            WalkPlan::Replay(r) => {
                if let Some(tr) = r.tiles.get(tile).and_then(OnceLock::get) {
                    if tr.ends.len() == n {
                        let mut at = 0;
                        for (end, sink) in tr.ends.iter().zip(sinks.iter_mut()) {
                            replay(self.mesh().tets(), self.scalars(), &tr.recs[at..*end], sink);
                            at = *end;
                        }
                        stats.merge(&tr.stats);
                        return;
                    }
                }
                self.trace_batch(rays, sinks, scratch, stats)
            }
            WalkPlan::Record(r) => {
                self.record_tile(r, tile, &rays[..n], &mut sinks[..n], scratch, stats)
            }
            WalkPlan::Walk | WalkPlan::OverBudget(_) => {
                self.trace_batch(rays, sinks, scratch, stats)
            }
        }
    }

    /// [`Tracer::trace_tile`] recording: each ray walked alone through a [`Recording`].
    fn record_tile<S: SegmentSink>(
        &self,
        r: &WalkRecord,
        tile: usize,
        rays: &[Ray],
        sinks: &mut [S],
        scratch: &mut TraceScratch,
        stats: &mut TraceStats,
    ) {
        let stopped = || r.over_budget.load(Ordering::Relaxed) || r.failed.load(Ordering::Relaxed);
        if stopped() {
            return self.trace_batch(rays, sinks, scratch, stats);
        }
        // The tile's records go into the thread's scratch (its capacity kept from tile to
        // tile), then into a vector of their exact size: no growth per tile.
        let mut recs = std::mem::take(&mut scratch.records);
        recs.clear();
        let mut ends = Vec::with_capacity(rays.len());
        let mut tstats = TraceStats::default();
        let mut segments = 0u64;
        let mut counted = 0usize;
        for i in 0..rays.len().min(sinks.len()) {
            let mut rec =
                Recording::new(&mut sinks[i], self.mesh().tets(), self.scalars(), &mut recs);
            self.trace(&rays[i], &mut rec, scratch, &mut tstats);
            let (failed, segs) = (rec.failed, rec.segments);
            segments += segs;
            if failed {
                r.failed.store(true, Ordering::Relaxed);
            }
            // What the tile's record will hold: its records and the ray's end.
            let grown =
                (recs.len() - counted) as u64 * REC_BYTES + std::mem::size_of::<usize>() as u64;
            counted = recs.len();
            let total = r.bytes.fetch_add(grown, Ordering::Relaxed) + grown;
            if total > r.limit {
                r.over_budget.store(true, Ordering::Relaxed);
            }
            ends.push(recs.len());
            if stopped() {
                // The rest of the tile walks as usual; the record is dropped.
                stats.merge(&tstats);
                scratch.records = recs;
                let rest = i + 1;
                return self.trace_batch(&rays[rest..], &mut sinks[rest..], scratch, stats);
            }
        }
        stats.merge(&tstats);
        let kept = recs.to_vec();
        scratch.records = recs;
        let recs = kept;
        r.segments.fetch_add(segments, Ordering::Relaxed);
        if let Some(slot) = r.tiles.get(tile) {
            let _ = slot.set(TileRecord {
                recs,
                ends,
                stats: tstats,
            });
        }
    }
}

/// A hash of the field's values (their bits), telling a frame of new values from the same
/// values rendered again.
fn values_hash(scalars: Scalars) -> u64 {
    let v = match scalars {
        Scalars::Point(v) | Scalars::Cell(v) => v,
    };
    v.iter().fold(v.len() as u64, |h, x| {
        (h ^ x.to_bits())
            .wrapping_mul(0x100_0000_01b3)
            .rotate_left(29)
    })
}

/// Local index in `tet`'s points of each of `ids` (2 bits each, from bit 3); `None` when
/// one is not a point of the tet.
fn local_bits(tets: &[[u32; 4]], tet: u32, ids: &[u32]) -> Option<u32> {
    let pts = tets.get(tet as usize)?;
    let mut bits = 0;
    for (k, id) in ids.iter().enumerate() {
        let l = pts.iter().position(|p| p == id)? as u32;
        bits |= l << (3 + 2 * k);
    }
    Some(bits)
}

/// A pending crossing: pushed or not, the recorder learns at the next event.
#[derive(Clone, Copy)]
struct Pending {
    raw: Segment,
    s1: ScalarRecipe,
    t_max: f64,
    s0: ScalarRecipe,
    s0_tet: u32,
}

/// A sink that records the walk pushed into it ([`Rec`]s) and forwards the segments to
/// `inner` until `inner` says stop (then one more `pass_end`, as the walk would call it);
/// it never stops the walk itself. `failed` is set when a segment did not come as the
/// walker pushes them, or when the replay of a record does not give the segment pushed
/// (checked on the recording frame's own field).
pub struct Recording<'r, S> {
    inner: &'r mut S,
    tets: &'r [[u32; 4]],
    scalars: Scalars<'r>,
    out: &'r mut Vec<Rec>,
    forwarding: bool,
    pass_end_owed: bool,
    s0: Option<(ScalarRecipe, Option<u32>)>,
    need_s0: bool,
    pending: Option<Pending>,
    replay: ReplayState,
    /// A record could not be made (the record must not be used).
    pub failed: bool,
    /// Segments recorded.
    pub segments: u64,
}

impl<'r, S: SegmentSink> Recording<'r, S> {
    /// A recorder appending to `out`, forwarding to `inner`.
    pub fn new(
        inner: &'r mut S,
        tets: &'r [[u32; 4]],
        scalars: Scalars<'r>,
        out: &'r mut Vec<Rec>,
    ) -> Self {
        Recording {
            inner,
            tets,
            scalars,
            out,
            forwarding: true,
            pass_end_owed: false,
            s0: None,
            need_s0: true,
            pending: None,
            replay: ReplayState::default(),
            failed: false,
            segments: 0,
        }
    }

    fn push(&mut self, rec: Rec) {
        self.out.push(rec);
    }

    /// The start record of `p`'s `s0` (its raw `t0`).
    fn start_rec(&mut self, p: &Pending) -> Option<Rec> {
        let t = p.raw.t0;
        Some(match p.s0 {
            ScalarRecipe::Bary { ids, w } => Rec {
                t,
                w,
                tet: p.s0_tet,
                meta: K_S0_BARY | local_bits(self.tets, p.s0_tet, &ids)?,
            },
            ScalarRecipe::Face { ids, w } => Rec {
                t,
                w,
                tet: p.s0_tet,
                meta: K_S0_FACE | local_bits(self.tets, p.s0_tet, &ids)?,
            },
            ScalarRecipe::Lambda { ids, w } => {
                // A point inside the tet: the walk starts there at t = 0 with the tet's
                // points in their order.
                if t != 0.0 || self.tets.get(p.s0_tet as usize) != Some(&ids) {
                    return None;
                }
                Rec {
                    t: w[3],
                    w: [w[0], w[1], w[2]],
                    tet: p.s0_tet,
                    meta: K_S0_LAMBDA,
                }
            }
            ScalarRecipe::Cell => Rec {
                t,
                w: [0.0; 3],
                tet: p.s0_tet,
                meta: K_S0_CELL,
            },
        })
    }

    /// Record the pushed segment `seg` of crossing `p`; `false` when it cannot be.
    fn record(&mut self, p: Pending, seg: &Segment) -> bool {
        if self.need_s0 {
            let Some(r) = self.start_rec(&p) else {
                return false;
            };
            self.push(r);
            self.replay.start(self.tets, self.scalars, &r);
            self.need_s0 = false;
        }
        let mut meta = K_SEG;
        let (w, bits) = match p.s1 {
            ScalarRecipe::Face { ids, w } => (w, local_bits(self.tets, p.raw.cell, &ids)),
            ScalarRecipe::Bary { ids, w } => {
                meta |= S1_BARY;
                (w, local_bits(self.tets, p.raw.cell, &ids))
            }
            ScalarRecipe::Cell => ([0.0; 3], Some(0)),
            // The walk never ends a segment inside a tet.
            ScalarRecipe::Lambda { .. } => ([0.0; 3], None),
        };
        let Some(bits) = bits else {
            return false;
        };
        meta |= bits;
        if p.raw.t0 < 0.0 {
            meta |= CLIP0;
        }
        let clipmax = p.raw.t1 >= p.t_max;
        if clipmax {
            meta |= CLIPMAX;
        }
        let r = Rec {
            t: p.raw.t1,
            w,
            tet: p.raw.cell,
            meta,
        };
        self.push(r);
        let t_max = clipmax.then_some(p.t_max);
        if clipmax {
            self.push(Rec {
                t: p.t_max,
                w: [0.0; 3],
                tet: 0,
                meta: K_TMAX,
            });
        }
        self.segments += 1;
        // The replay of what was just recorded, on this frame's field, must give `seg`.
        let again = self.replay.segment(self.tets, self.scalars, &r, t_max);
        same_bits(&again, seg)
    }
}

/// Bit equality of two segments.
fn same_bits(a: &Segment, b: &Segment) -> bool {
    a.t0.to_bits() == b.t0.to_bits()
        && a.t1.to_bits() == b.t1.to_bits()
        && a.s0.to_bits() == b.s0.to_bits()
        && a.s1.to_bits() == b.s1.to_bits()
        && a.cell == b.cell
}

impl<S: SegmentSink> SegmentSink for Recording<'_, S> {
    fn segment(&mut self, seg: &Segment) -> Flow {
        match self.pending.take() {
            Some(p) => {
                if !self.record(p, seg) {
                    self.failed = true;
                }
            }
            None => self.failed = true,
        }
        if self.forwarding && self.inner.segment(seg) == Flow::Stop {
            self.forwarding = false;
            self.pass_end_owed = true;
        }
        Flow::Continue
    }

    fn pass_end(&mut self) {
        self.pending = None;
        self.need_s0 = true;
        self.s0 = None;
        self.push(Rec {
            t: 0.0,
            w: [0.0; 3],
            tet: 0,
            meta: K_PASS_END,
        });
        if self.forwarding {
            self.inner.pass_end();
        } else if self.pass_end_owed {
            self.pass_end_owed = false;
            self.inner.pass_end();
        }
    }

    fn walk_start(&mut self, s_in: &ScalarRecipe) {
        self.pending = None;
        self.s0 = Some((*s_in, None));
        self.need_s0 = true;
    }

    fn walk_crossing(&mut self, raw: &Segment, s1: &ScalarRecipe, t_max: f64) {
        if self.pending.take().is_some() {
            // The crossing before was not pushed (behind the origin): the next pushed
            // segment's start is recorded.
            self.need_s0 = true;
        }
        let Some((s0, s0_tet)) = self.s0 else {
            self.failed = true;
            return;
        };
        self.pending = Some(Pending {
            raw: *raw,
            s1: *s1,
            t_max,
            s0,
            s0_tet: s0_tet.unwrap_or(raw.cell),
        });
        self.s0 = Some((*s1, Some(raw.cell)));
    }
}

/// The replay's state between records: the previous segment's raw exit and scalar.
#[derive(Debug, Clone, Copy, Default)]
struct ReplayState {
    t: f64,
    s: f64,
}

/// The value at point `id` (0 beyond the field, as the walk reads it).
#[inline(always)]
fn pv(s: &[f64], id: u32) -> f64 {
    s.get(id as usize).copied().unwrap_or(0.0)
}

/// The points of `tet` that `meta`'s local indices name.
#[inline(always)]
fn ids_of(tets: &[[u32; 4]], tet: u32, meta: u32) -> [u32; 3] {
    let pts = tets.get(tet as usize).copied().unwrap_or([0; 4]);
    [0, 1, 2].map(|k| pts[((meta >> (3 + 2 * k)) & 3) as usize])
}

/// The walk's exit-face scalar (`super::walk`'s step).
#[inline(always)]
fn face_value(s: &[f64], ids: [u32; 3], wt: [f64; 3]) -> f64 {
    let sum = wt[0] + wt[1] + wt[2];
    let (a, b, c) = (pv(s, ids[0]), pv(s, ids[1]), pv(s, ids[2]));
    if sum > 0.0 && sum.is_finite() {
        let inv = 1.0 / sum;
        (wt[0] * a + wt[1] * b + wt[2] * c) * inv
    } else {
        (a + b + c) / 3.0
    }
}

/// A boundary entry's scalar (`super::walk`'s start, the origin tet's exit).
#[inline(always)]
fn bary_value(s: &[f64], ids: [u32; 3], w: [f64; 3]) -> f64 {
    w[0] * pv(s, ids[0]) + w[1] * pv(s, ids[1]) + w[2] * pv(s, ids[2])
}

impl ReplayState {
    /// Apply a start record.
    #[inline(always)]
    fn start(&mut self, tets: &[[u32; 4]], scalars: Scalars, r: &Rec) {
        match scalars {
            Scalars::Point(s) => {
                let kind = r.meta & KIND;
                if kind == K_S0_LAMBDA {
                    let ids = tets.get(r.tet as usize).copied().unwrap_or([0; 4]);
                    let lambda = [r.w[0], r.w[1], r.w[2], r.t];
                    self.s = (0..4).map(|i| lambda[i] * pv(s, ids[i])).sum::<f64>();
                    self.t = 0.0;
                    return;
                }
                let ids = ids_of(tets, r.tet, r.meta);
                self.s = if kind == K_S0_FACE {
                    face_value(s, ids, r.w)
                } else {
                    bary_value(s, ids, r.w)
                };
                self.t = r.t;
            }
            Scalars::Cell(_) => {
                self.s = 0.0;
                self.t = if r.meta & KIND == K_S0_LAMBDA {
                    0.0
                } else {
                    r.t
                };
            }
        }
    }

    /// The segment of segment record `r` (cut at the far limit `t_max` when given), as
    /// the walk pushes it.
    #[inline(always)]
    fn segment(
        &mut self,
        tets: &[[u32; 4]],
        scalars: Scalars,
        r: &Rec,
        t_max: Option<f64>,
    ) -> Segment {
        let (s0, s1) = match scalars {
            Scalars::Point(s) => {
                let ids = ids_of(tets, r.tet, r.meta);
                let s1 = if r.meta & S1_BARY != 0 {
                    bary_value(s, ids, r.w)
                } else {
                    face_value(s, ids, r.w)
                };
                (self.s, s1)
            }
            Scalars::Cell(c) => {
                let v = c.get(r.tet as usize).copied().unwrap_or(0.0);
                (v, v)
            }
        };
        let mut seg = Segment {
            t0: self.t,
            t1: r.t,
            s0,
            s1,
            cell: r.tet,
        };
        self.t = r.t;
        self.s = s1;
        if r.meta & CLIP0 != 0 {
            seg.s0 = seg.scalar_at(0.0);
            seg.t0 = 0.0;
        }
        if let Some(t_max) = t_max {
            seg.s1 = seg.scalar_at(t_max);
            seg.t1 = t_max;
        }
        seg
    }
}

/// Push one ray's recorded segments, evaluated on `scalars`, into `sink`, as the walk
/// pushes them: the passes' ends where they were, and after the sink says stop one more
/// `pass_end` and nothing else.
pub fn replay<S: SegmentSink>(tets: &[[u32; 4]], scalars: Scalars, recs: &[Rec], sink: &mut S) {
    let mut st = ReplayState::default();
    let mut i = 0;
    while i < recs.len() {
        let r = &recs[i];
        i += 1;
        match r.meta & KIND {
            K_SEG => {
                let t_max = if r.meta & CLIPMAX != 0 {
                    let t = recs.get(i).map_or(f64::INFINITY, |n| n.t);
                    i += 1;
                    Some(t)
                } else {
                    None
                };
                let seg = st.segment(tets, scalars, r, t_max);
                if sink.segment(&seg) == Flow::Stop {
                    sink.pass_end();
                    return;
                }
            }
            K_PASS_END => sink.pass_end(),
            K_TMAX => {}
            _ => st.start(tets, scalars, r),
        }
    }
}
