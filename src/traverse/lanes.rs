//! Rays in lanes: a batch of independent rays walked together, one ray per lane of a
//! [`LANES`]-wide vector, in the SPMD style (each lane in its own tet, on its own pass).
//!
//! One lane step is the scalar walk's step ([`super::walk`]) written over `[f64; LANES]`
//! arrays: the new vertex's projection, the three orientation filters, the exit choice, the
//! rotation of the entry face and the exit point are the same IEEE operations in the same
//! order, so every lane computes bit for bit what the scalar step computes; the compiler
//! turns the loops into vector code, built twice and chosen when the program runs (AVX2 on
//! x86-64 when the CPU has it, the baseline otherwise; see [`lanes_isa`]). A lane whose
//! float filter cannot decide an orientation falls back, alone, to the exact predicate with
//! the same symbolic perturbation ([`orient_edge`]). What stays per lane is what depends on
//! the lane's ray alone: the segment pushed into its own sink, the exit face's neighbour,
//! the end of a pass. A lane whose ray ends takes the next ray of the batch, so the lanes
//! stay full.
//!
//! The contract ([`Tracer::trace_batch`]): each sink receives exactly the segments, and the
//! counters add up to exactly the [`TraceStats`], that [`Tracer::trace`] gives ray by ray.
//! Rays whose entries are found up front (the tile lists and convex meshes: the strategies
//! of nearly every camera ray from outside the mesh) walk in lanes; the others (a BVH stream
//! of re-entries, an origin inside the mesh) are traced one by one.

// The lane loops index several parallel arrays by lane (and by face vertex): the index is
// the point, not an iterator over one of them.
#![allow(clippy::needless_range_loop)]

use super::crossing::FaceHit;
use super::frame::RayFrame;
use super::predicates::orient_edge;
use super::tracer::{EntryStrategy, Scalars, TraceScratch, TraceStats, Tracer};
use super::walk::push_crossing;
use crate::base::ray::Ray;
use crate::integrate::{Flow, Segment, SegmentSink};
use crate::mesh::{FaceRef, BOUNDARY, FACE_VERTS};

/// Rays walked together by [`Tracer::trace_batch`]: 4 `f64` lanes are one AVX2 register;
/// 8 (two registers) keep two independent chains of arithmetic in flight.
pub const LANES: usize = 8;

/// Which code the lane walk's vector part runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LaneIsa {
    /// The CPU's vector unit where the walk has code for it (AVX2 on x86-64), else
    /// [`LaneIsa::Portable`] (default).
    #[default]
    Native,
    /// Plain arrays the compiler vectorises for the baseline instruction set (the reference
    /// the native code is tested against, and the code on other CPUs).
    Portable,
}

/// The instruction set [`LaneIsa::Native`] runs with on this CPU: `"avx2"` or `"portable"`.
pub fn lanes_isa() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if avx2::Avx2::detect().is_some() {
            return "avx2";
        }
    }
    "portable"
}

/// The vector part of a lane step ([`step_arith`]'s contract), in one instruction set.
trait LaneArith: Copy {
    fn step<const CELL: bool>(
        self,
        st: &mut Lanes,
        m: &LaneMesh<CELL>,
        out: &mut StepOut,
        stats: &mut TraceStats,
    );
}

/// [`step_arith`] on plain arrays.
#[derive(Clone, Copy)]
struct Portable;

impl LaneArith for Portable {
    #[inline(always)]
    fn step<const CELL: bool>(
        self,
        st: &mut Lanes,
        m: &LaneMesh<CELL>,
        out: &mut StepOut,
        stats: &mut TraceStats,
    ) {
        step_arith(st, m, out, stats)
    }
}

/// One ray of a batch: where its sink and entries are, and its walk's state between passes
/// (what [`super::tracer`]'s `Passes` keeps for a ray traced alone).
#[derive(Debug, Clone)]
pub(super) struct BatchRay {
    frame: RayFrame,
    t_max: f64,
    /// Its sink's index in the batch.
    sink: usize,
    /// Its next entry and the end of its entries in the batch's pool.
    next: usize,
    end: usize,
    /// The end of the passes walked so far.
    t_done: f64,
    /// The steps it may still take (shared by its passes).
    steps: u64,
    /// Whether a pass produced a segment.
    any: bool,
    /// Passes walked.
    passes: u64,
}

/// Per-thread memory of [`Tracer::trace_batch`], reused between batches.
#[derive(Debug, Default)]
pub(super) struct BatchScratch {
    pool: Vec<FaceHit>,
    rays: Vec<BatchRay>,
}

/// The walk state of every lane, one array per quantity (the layout the vector code reads).
/// The entry face's vertices `v[j]` are in the cyclic order of sign `sigma`, as in the scalar
/// walk; an idle lane (`ray[l] == IDLE`) keeps a valid tet so that its loads stay in bounds.
#[repr(align(64))]
struct Lanes {
    ray: [usize; LANES],
    tet: [u32; LANES],
    fin: [usize; LANES],
    vx: [[f64; LANES]; 3],
    vy: [[f64; LANES]; 3],
    vz: [[f64; LANES]; 3],
    vs: [[f64; LANES]; 3],
    vid: [[u32; LANES]; 3],
    raw: [[f64; LANES]; 3],
    sigma: [f64; LANES],
    t_in: [f64; LANES],
    s_in: [f64; LANES],
    any: [bool; LANES],
    steps: [u64; LANES],
    /// The lanes' ray frames: origin, `u`, `v`, `d` (components).
    o: [[f64; LANES]; 3],
    u: [[f64; LANES]; 3],
    v: [[f64; LANES]; 3],
    d: [[f64; LANES]; 3],
    t_max: [f64; LANES],
}

const IDLE: usize = usize::MAX;

/// What the vector part of a step found for each lane.
struct StepOut {
    /// The exit was found (one of the three faces other than the entry).
    valid: [bool; LANES],
    /// The id of the entry-face vertex opposite the exit face.
    vk_id: [u32; LANES],
    /// The exit distance, at least the entry distance.
    t_out: [f64; LANES],
    /// The scalar at the exit point (point scalars).
    s_face: [f64; LANES],
}

// The arrays a step reads are the scalar walk's.
use super::walk::WalkMesh as LaneMesh;

impl Tracer<'_> {
    /// Trace each of `rays` into the sink of the same index, as [`Tracer::trace`] would one
    /// by one: every sink receives the same segments, bit for bit, and `stats` the same
    /// counters; the rays whose entries are known up front walk together in SIMD lanes
    /// (module documentation). `sinks` shorter than `rays`: the rays without a sink are
    /// not traced.
    pub fn trace_batch<S: SegmentSink>(
        &self,
        rays: &[Ray],
        sinks: &mut [S],
        scratch: &mut TraceScratch,
        stats: &mut TraceStats,
    ) {
        let n = rays.len().min(sinks.len());
        if n < 2 || !self.lanes() {
            for (r, s) in rays.iter().zip(sinks.iter_mut()) {
                self.trace(r, s, scratch, stats);
            }
            return;
        }
        let (rays, sinks) = (&rays[..n], &mut sinks[..n]);
        #[cfg(target_arch = "x86_64")]
        {
            if let (LaneIsa::Native, Some(isa)) = (self.lane_isa(), avx2::Avx2::detect()) {
                return self.batch_body(isa, rays, sinks, scratch, stats);
            }
        }
        self.batch_body(Portable, rays, sinks, scratch, stats);
    }

    /// The batch: entries up front for the rays whose strategy finds them so (the others
    /// traced at once, alone), then the lane walk over those rays' passes.
    #[inline(always)]
    fn batch_body<S: SegmentSink, A: LaneArith>(
        &self,
        isa: A,
        rays: &[Ray],
        sinks: &mut [S],
        scratch: &mut TraceScratch,
        stats: &mut TraceStats,
    ) {
        let mut batch = std::mem::take(&mut scratch.batch);
        batch.pool.clear();
        batch.rays.clear();
        let steps = self.mesh().num_tets() as u64 + 8;
        for (i, ray) in rays.iter().enumerate() {
            let tile = match self.strategy(ray) {
                EntryStrategy::TileList(c) => Some(c),
                EntryStrategy::Convex => None,
                _ => {
                    self.trace(ray, &mut sinks[i], scratch, stats);
                    continue;
                }
            };
            stats.rays += 1;
            let frame = RayFrame::new(ray);
            self.entries(
                tile,
                &frame,
                ray.t_max,
                &mut scratch.hits,
                &mut scratch.last_entry,
                stats,
            );
            if scratch.hits.is_empty() {
                continue;
            }
            let start = batch.pool.len();
            batch.pool.extend_from_slice(&scratch.hits);
            batch.rays.push(BatchRay {
                frame,
                t_max: ray.t_max,
                sink: i,
                next: start,
                end: batch.pool.len(),
                t_done: f64::NEG_INFINITY,
                steps,
                any: false,
                passes: 0,
            });
        }
        if !batch.rays.is_empty() {
            let mesh = self.mesh();
            match self.scalars() {
                Scalars::Point(values) => {
                    let m = LaneMesh::<false> {
                        points: mesh.points(),
                        tets: mesh.tets(),
                        nbrs: &mesh.adjacency().neighbors,
                        values,
                    };
                    walk_lanes(isa, &m, &mut batch, sinks, stats);
                }
                Scalars::Cell(values) => {
                    let m = LaneMesh::<true> {
                        points: mesh.points(),
                        tets: mesh.tets(),
                        nbrs: &mesh.adjacency().neighbors,
                        values,
                    };
                    walk_lanes(isa, &m, &mut batch, sinks, stats);
                }
            }
        }
        scratch.batch = batch;
    }
}

/// Walk every pass of the batch's rays in lanes.
#[inline(always)]
fn walk_lanes<S: SegmentSink, A: LaneArith, const CELL: bool>(
    isa: A,
    m: &LaneMesh<CELL>,
    batch: &mut BatchScratch,
    sinks: &mut [S],
    stats: &mut TraceStats,
) {
    let BatchScratch { pool, rays } = batch;
    let mut st = Lanes::idle();
    let mut queue = 0usize;
    let mut out = StepOut {
        valid: [false; LANES],
        vk_id: [0; LANES],
        t_out: [0.0; LANES],
        s_face: [0.0; LANES],
    };
    loop {
        // Fill the idle lanes with the next rays.
        let mut active = 0;
        for l in 0..LANES {
            if st.ray[l] == IDLE && queue < rays.len() {
                st.ray[l] = queue;
                start_pass(&mut st, l, m, &mut rays[queue], pool, stats);
                queue += 1;
            }
            active += (st.ray[l] != IDLE) as usize;
        }
        if active == 0 {
            break;
        }
        // A lane out of steps ends its pass as lost before it moves (the scalar walk's
        // first check).
        for l in 0..LANES {
            if st.ray[l] != IDLE {
                if st.steps[l] == 0 {
                    stats.lost_rays += 1;
                    let t = st.t_in[l];
                    end_pass(&mut st, l, m, Flow::Stop, t, rays, pool, sinks, stats);
                } else {
                    st.steps[l] -= 1;
                }
            }
        }
        isa.step(&mut st, m, &mut out, stats);
        for l in 0..LANES {
            if st.ray[l] != IDLE {
                step_tail(&mut st, l, m, &out, rays, pool, sinks, stats);
            }
        }
    }
}

impl Lanes {
    /// Every lane idle, on tet 0.
    fn idle() -> Lanes {
        Lanes {
            ray: [IDLE; LANES],
            tet: [0; LANES],
            fin: [0; LANES],
            vx: [[0.0; LANES]; 3],
            vy: [[0.0; LANES]; 3],
            vz: [[0.0; LANES]; 3],
            vs: [[0.0; LANES]; 3],
            vid: [[0; LANES]; 3],
            raw: [[0.0; LANES]; 3],
            sigma: [1.0; LANES],
            t_in: [0.0; LANES],
            s_in: [0.0; LANES],
            any: [false; LANES],
            steps: [0; LANES],
            o: [[0.0; LANES]; 3],
            u: [[0.0; LANES]; 3],
            v: [[0.0; LANES]; 3],
            d: [[0.0; LANES]; 3],
            t_max: [0.0; LANES],
        }
    }
}

/// Put ray `r`'s next pass into lane `l` (the scalar walk's `WalkState::start`).
#[inline(always)]
fn start_pass<const CELL: bool>(
    st: &mut Lanes,
    l: usize,
    m: &LaneMesh<CELL>,
    r: &mut BatchRay,
    pool: &[FaceHit],
    stats: &mut TraceStats,
) {
    let h = &pool[r.next];
    r.next += 1;
    r.passes += 1;
    stats.passes += 1;
    let tet = h.face.tet();
    let fin = h.face.face();
    let ids = m.tets[tet as usize];
    let lv = FACE_VERTS[fin];
    for k in 0..3 {
        let id = ids[lv[k]];
        st.vid[k][l] = id;
        st.vx[k][l] = h.proj[k][0];
        st.vy[k][l] = h.proj[k][1];
        st.vz[k][l] = h.proj[k][2];
        st.vs[k][l] = m.point_scalar(id);
        st.raw[k][l] = h.raw[k];
    }
    st.s_in[l] = if CELL {
        m.cell_scalar(tet)
    } else {
        h.bary[0] * st.vs[0][l] + h.bary[1] * st.vs[1][l] + h.bary[2] * st.vs[2][l]
    };
    st.tet[l] = tet;
    st.fin[l] = fin;
    st.sigma[l] = h.sign as f64;
    st.t_in[l] = h.t.max(r.t_done);
    st.any[l] = false;
    st.steps[l] = r.steps;
    let f = &r.frame;
    for c in 0..3 {
        st.o[c][l] = f.o[c];
        st.u[c][l] = f.u[c];
        st.v[c][l] = f.v[c];
        st.d[c][l] = f.d[c];
    }
    st.t_max[l] = r.t_max;
}

/// End lane `l`'s pass with `flow` at `t_end` (the scalar tracer's `pass` and
/// `walk_sorted`): the ray's next pass goes into the same lane; a finished ray leaves it
/// idle, and is counted.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn end_pass<S: SegmentSink, const CELL: bool>(
    st: &mut Lanes,
    l: usize,
    m: &LaneMesh<CELL>,
    flow: Flow,
    t_end: f64,
    rays: &mut [BatchRay],
    pool: &[FaceHit],
    sinks: &mut [S],
    stats: &mut TraceStats,
) {
    let r = &mut rays[st.ray[l]];
    r.steps = st.steps[l];
    r.any |= st.any[l];
    sinks[r.sink].pass_end();
    r.t_done = r.t_done.max(t_end);
    if flow == Flow::Continue && r.next < r.end {
        start_pass(st, l, m, r, pool, stats);
        return;
    }
    if r.any {
        stats.rays_hit += 1;
    }
    stats.reentries += r.passes.saturating_sub(1);
    st.ray[l] = IDLE;
}

/// The vector part of a step, for every lane (idle ones compute on their stale, valid
/// state and are ignored): the new vertex, the three orientations (undecided lanes
/// decided exactly, alone), the exit face, the rotated entry face and the exit point.
#[inline(always)]
fn step_arith<const CELL: bool>(
    st: &mut Lanes,
    m: &LaneMesh<CELL>,
    out: &mut StepOut,
    stats: &mut TraceStats,
) {
    let mut wid = [0u32; LANES];
    let mut px = [0.0; LANES];
    let mut py = [0.0; LANES];
    let mut pz = [0.0; LANES];
    let mut ws = [0.0; LANES];
    for l in 0..LANES {
        let id = m.tets[st.tet[l] as usize][st.fin[l]];
        wid[l] = id;
        let p = m.points[id as usize];
        px[l] = p.x;
        py[l] = p.y;
        pz[l] = p.z;
        ws[l] = m.point_scalar(id);
    }
    // The projection, as `RayFrame::project` computes it (glam's dot: (x·x + y·y) + z·z).
    let mut wx = [0.0; LANES];
    let mut wy = [0.0; LANES];
    let mut wz = [0.0; LANES];
    for l in 0..LANES {
        let qx = px[l] - st.o[0][l];
        let qy = py[l] - st.o[1][l];
        let qz = pz[l] - st.o[2][l];
        wx[l] = qx * st.u[0][l] + qy * st.u[1][l] + qz * st.u[2][l];
        wy[l] = qx * st.v[0][l] + qy * st.v[1][l] + qz * st.v[2][l];
        wz[l] = qx * st.d[0][l] + qy * st.d[1][l] + qz * st.d[2][l];
    }
    // Directed edges w → v_k: the float filter of `orient_edge`; 0 = undecided.
    let mut rw = [[0.0; LANES]; 3];
    let mut sg = [[0.0f64; LANES]; 3];
    let mut undecided = false;
    for k in 0..3 {
        for l in 0..LANES {
            let p1 = wx[l] * st.vy[k][l];
            let p2 = wy[l] * st.vx[k][l];
            let det = p1 - p2;
            let bound = 3.330_669_073_875_472e-16 * (p1.abs() + p2.abs());
            rw[k][l] = det;
            let s = if det > bound {
                1.0
            } else if det < -bound {
                -1.0
            } else {
                0.0
            };
            sg[k][l] = s;
            undecided |= s == 0.0;
        }
    }
    if undecided {
        let active = st.ray.map(|r| r != IDLE);
        for k in 0..3 {
            for l in 0..LANES {
                if sg[k][l] == 0.0 && active[l] {
                    let e = orient_edge([wx[l], wy[l]], [st.vx[k][l], st.vy[k][l]]);
                    stats.degenerate_resolved += e.perturbed as u64;
                    rw[k][l] = e.value;
                    sg[k][l] = e.sign as f64;
                }
            }
        }
    }
    // The exit decision and the rotation of the entry face, branch-free (selects), one
    // simple loop per quantity so that each becomes vector code.
    let mut m0 = [false; LANES];
    let mut m1 = [false; LANES];
    let mut m2 = [false; LANES];
    for l in 0..LANES {
        let sigma = st.sigma[l];
        let q0 = sg[0][l] * sigma;
        let q1 = sg[1][l] * sigma;
        let q2 = sg[2][l] * sigma;
        // The exit face is opposite v[k]: k = 0 iff q2 < 0 < q1, 1 iff q0 < 0 < q2, 2 iff
        // q1 < 0 < q0; the first that holds (exactly one on a valid step).
        let c0 = (q2 < 0.0) & (q1 > 0.0);
        let c1 = (q0 < 0.0) & (q2 > 0.0);
        let c2 = (q1 < 0.0) & (q0 > 0.0);
        m0[l] = c0;
        m1[l] = c1 & !c0;
        m2[l] = c2 & !c0 & !c1;
        out.valid[l] = c0 | c1 | c2;
    }
    for l in 0..LANES {
        out.vk_id[l] = if m0[l] {
            st.vid[0][l]
        } else if m1[l] {
            st.vid[1][l]
        } else {
            st.vid[2][l]
        };
    }
    // The exit face in the cyclic order (w, v[k+1], v[k+2]): w takes v[k]'s place;
    // raw[k] = rw[k+1] (w → v[k+1]), raw[k+2] = −rw[k+2] (v[k+2] → w).
    let mk = [m0, m1, m2];
    for j in 0..3 {
        let nj = (j + 1) % 3;
        for l in 0..LANES {
            let kept = if mk[nj][l] { -rw[j][l] } else { st.raw[j][l] };
            st.raw[j][l] = if mk[j][l] { rw[nj][l] } else { kept };
            st.vx[j][l] = if mk[j][l] { wx[l] } else { st.vx[j][l] };
            st.vy[j][l] = if mk[j][l] { wy[l] } else { st.vy[j][l] };
            st.vz[j][l] = if mk[j][l] { wz[l] } else { st.vz[j][l] };
            st.vs[j][l] = if mk[j][l] { ws[l] } else { st.vs[j][l] };
            st.vid[j][l] = if mk[j][l] { wid[l] } else { st.vid[j][l] };
        }
    }
    // Barycentric weight of vertex i: the raw orientation of the edge opposite it,
    // raw[i + 1]; summed in the scalar walk's order (k, k + 1, k + 2).
    let mut wv = [[0.0; LANES]; 3];
    for i in 0..3 {
        for l in 0..LANES {
            wv[i][l] = (st.sigma[l] * st.raw[(i + 1) % 3][l]).max(0.0);
        }
    }
    // x[k], x[k + 1], x[k + 2] for each lane's k.
    #[inline(always)]
    fn rot(x: &[[f64; LANES]; 3], m1: &[bool; LANES], m2: &[bool; LANES]) -> [[f64; LANES]; 3] {
        let mut r = [[0.0; LANES]; 3];
        for i in 0..3 {
            for l in 0..LANES {
                let a = x[i][l];
                let b = x[(i + 1) % 3][l];
                let c = x[(i + 2) % 3][l];
                r[i][l] = if m1[l] {
                    b
                } else if m2[l] {
                    c
                } else {
                    a
                };
            }
        }
        r
    }
    let wr = rot(&wv, &m1, &m2);
    let zr = rot(&st.vz, &m1, &m2);
    let sr = rot(&st.vs, &m1, &m2);
    for l in 0..LANES {
        let sum = wr[0][l] + wr[1][l] + wr[2][l];
        let inv = 1.0 / sum;
        let t_w = (wr[0][l] * zr[0][l] + wr[1][l] * zr[1][l] + wr[2][l] * zr[2][l]) * inv;
        let s_w = (wr[0][l] * sr[0][l] + wr[1][l] * sr[1][l] + wr[2][l] * sr[2][l]) * inv;
        let t_c = (zr[0][l] + zr[1][l] + zr[2][l]) / 3.0;
        let s_c = (sr[0][l] + sr[1][l] + sr[2][l]) / 3.0;
        let weighted = (sum > 0.0) & sum.is_finite();
        let t_face = if weighted { t_w } else { t_c };
        out.t_out[l] = t_face.max(st.t_in[l]);
        out.s_face[l] = if weighted { s_w } else { s_c };
    }
}

/// The per-lane part of a step (the scalar walk's, after the exit decision): the segment
/// into the lane's sink, then the neighbour through the exit face, or the end of the pass.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn step_tail<S: SegmentSink, const CELL: bool>(
    st: &mut Lanes,
    l: usize,
    m: &LaneMesh<CELL>,
    out: &StepOut,
    rays: &mut [BatchRay],
    pool: &[FaceHit],
    sinks: &mut [S],
    stats: &mut TraceStats,
) {
    let t_in = st.t_in[l];
    if !out.valid[l] {
        stats.lost_rays += 1;
        end_pass(st, l, m, Flow::Stop, t_in, rays, pool, sinks, stats);
        return;
    }
    let tet = st.tet[l];
    let t_out = out.t_out[l];
    let (s0, s1) = if CELL {
        (m.cell_scalar(tet), m.cell_scalar(tet))
    } else {
        (st.s_in[l], out.s_face[l])
    };
    stats.crossings += 1;
    let seg = Segment {
        t0: t_in,
        t1: t_out,
        s0,
        s1,
        cell: tet,
    };
    let sink = &mut sinks[rays[st.ray[l]].sink];
    if let Some(t_end) = push_crossing(seg, st.t_max[l], sink, &mut st.any[l]) {
        end_pass(st, l, m, Flow::Stop, t_end, rays, pool, sinks, stats);
        return;
    }
    let ids = m.tets[tet as usize];
    let vk_id = out.vk_id[l];
    let f = (ids[1] == vk_id) as usize
        | ((ids[2] == vk_id) as usize) << 1
        | ((ids[3] == vk_id) as usize * 3);
    if ids[f] != vk_id {
        stats.lost_rays += 1;
        end_pass(st, l, m, Flow::Stop, t_out, rays, pool, sinks, stats);
        return;
    }
    let nb = m.nbrs[tet as usize][f];
    if nb == BOUNDARY {
        end_pass(st, l, m, Flow::Continue, t_out, rays, pool, sinks, stats);
        return;
    }
    let next = FaceRef(nb);
    st.tet[l] = next.tet();
    st.fin[l] = next.face();
    st.t_in[l] = t_out;
    st.s_in[l] = s1;
}

/// The vector part of a lane step in AVX2 intrinsics, 4 lanes per register: the same IEEE
/// operations in the same order as [`step_arith`] (no fused multiply-add), so both give the
/// same bits.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{orient_edge, LaneArith, LaneMesh, Lanes, StepOut, TraceStats, IDLE, LANES};
    use bytemuck::cast;
    use std::arch::x86_64::*;

    /// Proof that the CPU has AVX2: made only by [`Avx2::detect`].
    #[derive(Clone, Copy)]
    pub(super) struct Avx2(());

    impl Avx2 {
        /// `Some` when the CPU has AVX2.
        pub(super) fn detect() -> Option<Avx2> {
            std::arch::is_x86_feature_detected!("avx2").then_some(Avx2(()))
        }
    }

    impl LaneArith for Avx2 {
        #[inline(always)]
        fn step<const CELL: bool>(
            self,
            st: &mut Lanes,
            m: &LaneMesh<CELL>,
            out: &mut StepOut,
            stats: &mut TraceStats,
        ) {
            // SAFETY: an `Avx2` exists only when the CPU has AVX2 (`Avx2::detect`), and
            // `step` is safe code compiled with AVX2 enabled.
            #[allow(unsafe_code)]
            unsafe {
                step(st, m, out, stats)
            }
        }
    }

    #[target_feature(enable = "avx2")]
    fn step<const CELL: bool>(
        st: &mut Lanes,
        m: &LaneMesh<CELL>,
        out: &mut StepOut,
        stats: &mut TraceStats,
    ) {
        const { assert!(LANES == 4 || LANES == 8) };
        pack::<CELL, 0>(st, m, out, stats);
        if LANES == 8 {
            pack::<CELL, 4>(st, m, out, stats);
        }
    }

    #[inline(always)]
    fn ld(a: &[f64; LANES], b: usize) -> __m256d {
        let mut x = [0.0; 4];
        x.copy_from_slice(&a[b..b + 4]);
        cast(x)
    }

    #[inline(always)]
    fn put(a: &mut [f64; LANES], b: usize, v: __m256d) {
        let x: [f64; 4] = cast(v);
        a[b..b + 4].copy_from_slice(&x);
    }

    /// Lanes `b..b + 4`.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn pack<const CELL: bool, const B: usize>(
        st: &mut Lanes,
        m: &LaneMesh<CELL>,
        out: &mut StepOut,
        stats: &mut TraceStats,
    ) {
        let b = B;
        let mut wid = [0u32; 4];
        let (mut px, mut py, mut pz, mut ws) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
        for i in 0..4 {
            let l = b + i;
            let id = m.tets[st.tet[l] as usize][st.fin[l] & 3];
            wid[i] = id;
            let p = m.points[id as usize];
            px[i] = p.x;
            py[i] = p.y;
            pz[i] = p.z;
            ws[i] = m.point_scalar(id);
        }
        let (px, py, pz, ws): (__m256d, __m256d, __m256d, __m256d) =
            (cast(px), cast(py), cast(pz), cast(ws));
        let add = |a, c| _mm256_add_pd(a, c);
        let mul = |a, c| _mm256_mul_pd(a, c);
        let qx = _mm256_sub_pd(px, ld(&st.o[0], b));
        let qy = _mm256_sub_pd(py, ld(&st.o[1], b));
        let qz = _mm256_sub_pd(pz, ld(&st.o[2], b));
        let dot = |a: &[[f64; LANES]; 3]| {
            add(
                add(mul(qx, ld(&a[0], b)), mul(qy, ld(&a[1], b))),
                mul(qz, ld(&a[2], b)),
            )
        };
        let wx = dot(&st.u);
        let wy = dot(&st.v);
        let wz = dot(&st.d);
        let zero = _mm256_setzero_pd();
        let sign = _mm256_set1_pd(-0.0);
        let one = _mm256_set1_pd(1.0);
        let neg = |a| _mm256_xor_pd(a, sign);
        let abs = |a| _mm256_andnot_pd(sign, a);
        let eps = _mm256_set1_pd(3.330_669_073_875_472e-16);
        let mut rw = [zero; 3];
        let mut sg = [zero; 3];
        let mut undecided = 0;
        for k in 0..3 {
            let p1 = mul(wx, ld(&st.vy[k], b));
            let p2 = mul(wy, ld(&st.vx[k], b));
            let det = _mm256_sub_pd(p1, p2);
            let bound = mul(eps, add(abs(p1), abs(p2)));
            let pos = _mm256_cmp_pd::<_CMP_GT_OQ>(det, bound);
            let ngt = _mm256_cmp_pd::<_CMP_LT_OQ>(det, neg(bound));
            rw[k] = det;
            sg[k] = _mm256_or_pd(_mm256_and_pd(pos, one), _mm256_and_pd(ngt, neg(one)));
            undecided |= !_mm256_movemask_pd(_mm256_or_pd(pos, ngt)) & 0xf;
        }
        let mut active = 0;
        for i in 0..4 {
            active |= ((st.ray[b + i] != IDLE) as i32) << i;
        }
        if undecided & active != 0 {
            let (xs, ys): ([f64; 4], [f64; 4]) = (cast(wx), cast(wy));
            for k in 0..3 {
                let (mut r, mut g): ([f64; 4], [f64; 4]) = (cast(rw[k]), cast(sg[k]));
                for i in 0..4 {
                    let l = b + i;
                    if g[i] == 0.0 && (active >> i) & 1 == 1 {
                        let e = orient_edge([xs[i], ys[i]], [st.vx[k][l], st.vy[k][l]]);
                        stats.degenerate_resolved += e.perturbed as u64;
                        r[i] = e.value;
                        g[i] = e.sign as f64;
                    }
                }
                rw[k] = cast(r);
                sg[k] = cast(g);
            }
        }
        let sigma = ld(&st.sigma, b);
        let q = [mul(sg[0], sigma), mul(sg[1], sigma), mul(sg[2], sigma)];
        let lt0 = |a| _mm256_cmp_pd::<_CMP_LT_OQ>(a, zero);
        let gt0 = |a| _mm256_cmp_pd::<_CMP_GT_OQ>(a, zero);
        let c0 = _mm256_and_pd(lt0(q[2]), gt0(q[1]));
        let c1 = _mm256_and_pd(lt0(q[0]), gt0(q[2]));
        let c2 = _mm256_and_pd(lt0(q[1]), gt0(q[0]));
        let m0 = c0;
        let m1 = _mm256_andnot_pd(c0, c1);
        let m2 = _mm256_andnot_pd(_mm256_or_pd(c0, c1), c2);
        let mk = [m0, m1, m2];
        let (b0, b1, b2) = (
            _mm256_movemask_pd(m0),
            _mm256_movemask_pd(m1),
            _mm256_movemask_pd(m2),
        );
        for i in 0..4 {
            let l = b + i;
            let k = if (b0 >> i) & 1 == 1 {
                0
            } else if (b1 >> i) & 1 == 1 {
                1
            } else {
                2
            };
            let valid = ((b0 | b1 | b2) >> i) & 1 == 1;
            out.valid[l] = valid;
            out.vk_id[l] = st.vid[k][l];
            if valid {
                st.vid[k][l] = wid[i];
            }
        }
        let blend = |a, c, msk| _mm256_blendv_pd(a, c, msk);
        // raw[k] = rw[k+1], raw[k+2] = −rw[k+2]; w takes v[k]'s place.
        for j in 0..3 {
            let nj = (j + 1) % 3;
            let kept = blend(ld(&st.raw[j], b), neg(rw[j]), mk[nj]);
            let x = blend(kept, rw[nj], mk[j]);
            put(&mut st.raw[j], b, x);
            let x = blend(ld(&st.vx[j], b), wx, mk[j]);
            put(&mut st.vx[j], b, x);
            let x = blend(ld(&st.vy[j], b), wy, mk[j]);
            put(&mut st.vy[j], b, x);
            let x = blend(ld(&st.vz[j], b), wz, mk[j]);
            put(&mut st.vz[j], b, x);
            let x = blend(ld(&st.vs[j], b), ws, mk[j]);
            put(&mut st.vs[j], b, x);
        }
        let wv = [
            _mm256_max_pd(mul(sigma, ld(&st.raw[1], b)), zero),
            _mm256_max_pd(mul(sigma, ld(&st.raw[2], b)), zero),
            _mm256_max_pd(mul(sigma, ld(&st.raw[0], b)), zero),
        ];
        let rot = |x: [__m256d; 3]| {
            [
                blend(blend(x[0], x[1], m1), x[2], m2),
                blend(blend(x[1], x[2], m1), x[0], m2),
                blend(blend(x[2], x[0], m1), x[1], m2),
            ]
        };
        let wr = rot(wv);
        let zr = rot([ld(&st.vz[0], b), ld(&st.vz[1], b), ld(&st.vz[2], b)]);
        let sr = rot([ld(&st.vs[0], b), ld(&st.vs[1], b), ld(&st.vs[2], b)]);
        let sum = add(add(wr[0], wr[1]), wr[2]);
        let inv = _mm256_div_pd(one, sum);
        let t_w = mul(
            add(add(mul(wr[0], zr[0]), mul(wr[1], zr[1])), mul(wr[2], zr[2])),
            inv,
        );
        let s_w = mul(
            add(add(mul(wr[0], sr[0]), mul(wr[1], sr[1])), mul(wr[2], sr[2])),
            inv,
        );
        let three = _mm256_set1_pd(3.0);
        let t_c = _mm256_div_pd(add(add(zr[0], zr[1]), zr[2]), three);
        let s_c = _mm256_div_pd(add(add(sr[0], sr[1]), sr[2]), three);
        let weighted = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GT_OQ>(sum, zero),
            _mm256_cmp_pd::<_CMP_LT_OQ>(sum, _mm256_set1_pd(f64::INFINITY)),
        );
        let t_face = blend(t_c, t_w, weighted);
        // f64::max(t_face, t_in): t_in where t_face is NaN (maxpd returns its second
        // operand when either is NaN).
        put(&mut out.t_out, b, _mm256_max_pd(t_face, ld(&st.t_in, b)));
        put(&mut out.s_face, b, blend(s_c, s_w, weighted));
    }
}
