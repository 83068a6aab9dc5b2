//! The walk of one pass: from an entry face, tet to tet through face adjacency, pushing
//! segments, until the ray leaves through a boundary face, reaches its far limit, or the
//! sink says stop. One step is `WalkState::step` and a pass the loop over it: a state
//! machine, so that a driver may also step several walks in turn (two rays in lock-step
//! were measured, and did not pay: `docs/performance.md`, "performance II").

use super::crossing::FaceHit;
use super::frame::RayFrame;
use super::predicates::orient_edge;
use super::tracer::{Scalars, TraceStats, Tracer};
use crate::integrate::{Flow, ScalarRecipe, Segment, SegmentSink};
use crate::mesh::{FaceRef, BOUNDARY, FACE_VERTS};

/// How one pass ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassEnd {
    /// `Stop` when the sink stopped the ray, the far limit was reached or the walk failed;
    /// `Continue` when the ray left the mesh through a boundary face.
    pub flow: Flow,
    /// The distance where the pass ended.
    pub t_end: f64,
    /// Whether any part of the pass lay at `t ≥ 0` (a segment was produced).
    pub hit: bool,
}

/// One pass to walk: where it starts, its limits, and where its segments go.
pub(super) struct PassArgs<'a, S> {
    /// The ray's projection frame.
    pub frame: &'a RayFrame,
    /// The boundary entry the pass starts from.
    pub hit: &'a FaceHit,
    /// Segments end no earlier than `max(t_floor, 0)`.
    pub t_floor: f64,
    /// The far limit.
    pub t_max: f64,
    /// The sink of the ray's segments.
    pub sink: &'a mut S,
    /// The steps the ray may still take (decremented).
    pub steps_left: &'a mut u64,
}

impl Tracer<'_> {
    /// Walk one pass from boundary entry `a.hit`, producing segments with
    /// `max(t_floor, 0) ≤ t ≤ t_max` (the one crossing `t_max` clipped there, after which
    /// the ray stops).
    ///
    /// The state carried from tet to tet is the entry face only: its three vertices (id,
    /// projection, scalar) in a cyclic order whose three directed edges all have the sign
    /// `sigma`, and those edges' raw orientations. In the next tet only the vertex opposite
    /// the entry face is new: with `q_i = sigma · sign(w → v_i)` the ray leaves through the
    /// face opposite `v0` iff `q2 < 0 < q1`, opposite `v1` iff `q0 < 0 < q2`, opposite `v2`
    /// iff `q1 < 0 < q0` (exactly one holds; Platis & Theoharis 2003 use the same decision
    /// with Plücker coordinates).
    pub(super) fn walk<S: SegmentSink>(&self, a: PassArgs<S>, stats: &mut TraceStats) -> PassEnd {
        // One loop per kind of field, so that the step does not test it.
        match self.scalars() {
            Scalars::Point(s) => self.walk_with::<S, false>(a, stats, s),
            Scalars::Cell(c) => self.walk_with::<S, true>(a, stats, c),
        }
    }

    /// [`Self::walk`] for point scalars (`CELL == false`) or cell scalars.
    fn walk_with<S: SegmentSink, const CELL: bool>(
        &self,
        a: PassArgs<S>,
        stats: &mut TraceStats,
        values: &[f64],
    ) -> PassEnd {
        let mesh = self.mesh();
        let m = WalkMesh::<CELL> {
            points: mesh.points(),
            tets: mesh.tets(),
            nbrs: &mesh.adjacency().neighbors,
            values,
        };
        let mut st = WalkState::start(&m, a.hit, a.t_floor, *a.steps_left);
        a.sink.walk_start(&if CELL {
            ScalarRecipe::Cell
        } else {
            ScalarRecipe::Bary {
                ids: [st.v[0].id, st.v[1].id, st.v[2].id],
                w: a.hit.bary,
            }
        });
        let end = loop {
            if let Some(e) = st.step(&m, a.frame, a.t_max, a.sink) {
                break e;
            }
        };
        st.finish(a.steps_left, stats, end)
    }
}

/// The arrays a walk step reads (the scalar walk's and the lane walk's).
pub(super) struct WalkMesh<'m, const CELL: bool> {
    pub(super) points: &'m [glam::DVec3],
    pub(super) tets: &'m [[u32; 4]],
    pub(super) nbrs: &'m [[u32; 4]],
    /// Scalars per point, or per tet when `CELL`.
    pub(super) values: &'m [f64],
}

impl<const CELL: bool> WalkMesh<'_, CELL> {
    #[inline(always)]
    pub(super) fn point_scalar(&self, id: u32) -> f64 {
        if CELL {
            0.0
        } else {
            self.values.get(id as usize).copied().unwrap_or(0.0)
        }
    }
    #[inline(always)]
    pub(super) fn cell_scalar(&self, t: u32) -> f64 {
        self.values.get(t as usize).copied().unwrap_or(0.0)
    }
}

/// Push the segment of one tet crossing (`seg`, from the entry to the exit distance) into
/// `sink`, cut at `t = 0` and at the far limit `t_max`: nothing when it lies wholly behind
/// the origin; `Some(t_end)` when the pass ends here (the far limit reached, or the sink said
/// stop), `None` when it goes on. `any` is set when a segment was pushed. The scalar walk and
/// the lane walk ([`super::lanes`]) both push through it.
#[inline(always)]
pub(super) fn push_crossing<S: SegmentSink>(
    mut seg: Segment,
    t_max: f64,
    sink: &mut S,
    any: &mut bool,
) -> Option<f64> {
    let t_out = seg.t1;
    // Not `t_out < 0.0`: a NaN distance pushes nothing either.
    let ahead = t_out >= 0.0;
    if !ahead {
        return None;
    }
    if seg.t0 < 0.0 {
        seg.s0 = seg.scalar_at(0.0);
        seg.t0 = 0.0;
    }
    if t_out >= t_max {
        // The far limit: clip, and the ray ends here (no segment starts at or beyond it).
        if seg.t0 < t_max {
            seg.s1 = seg.scalar_at(t_max);
            seg.t1 = t_max;
            *any = true;
            sink.segment(&seg);
        }
        return Some(t_max);
    }
    *any = true;
    (sink.segment(&seg) == Flow::Stop).then_some(t_out)
}

/// How a step ended the pass: the flow and the distance where it ended.
#[derive(Clone, Copy)]
struct StepEnd {
    flow: Flow,
    t_end: f64,
}

/// A pass's walk between two steps: the current tet and the face it was entered through
/// (its vertices in the cyclic order of sign `sigma` and the raw orientations of its
/// edges), where the current segment starts, and the counters (kept here, in registers or
/// the stack, and written back once).
struct WalkState {
    tet: u32,
    fin: usize,
    v: [FaceVertex; 3],
    raw: [f64; 3],
    sigma: i8,
    t_in: f64,
    s_in: f64,
    any: bool,
    steps: u64,
    degenerate_resolved: u64,
    crossings: u64,
    lost: u64,
}

impl WalkState {
    /// The state at boundary entry `h`, segments starting no earlier than `t_floor`.
    #[inline(always)]
    fn start<const CELL: bool>(m: &WalkMesh<CELL>, h: &FaceHit, t_floor: f64, steps: u64) -> Self {
        let tet = h.face.tet();
        let fin = h.face.face();
        let ids = m.tets[tet as usize];
        let l = FACE_VERTS[fin];
        let v = [0, 1, 2].map(|k| FaceVertex {
            id: ids[l[k]],
            p: h.proj[k],
            s: m.point_scalar(ids[l[k]]),
        });
        let s_in = if CELL {
            m.cell_scalar(tet)
        } else {
            h.bary[0] * v[0].s + h.bary[1] * v[1].s + h.bary[2] * v[2].s
        };
        WalkState {
            tet,
            fin,
            v,
            raw: h.raw,
            sigma: h.sign,
            t_in: h.t.max(t_floor),
            s_in,
            any: false,
            steps,
            degenerate_resolved: 0,
            crossings: 0,
            lost: 0,
        }
    }

    /// Write the counters back and say how the pass ended.
    #[inline(always)]
    fn finish(&self, steps_left: &mut u64, stats: &mut TraceStats, e: StepEnd) -> PassEnd {
        *steps_left = self.steps;
        stats.degenerate_resolved += self.degenerate_resolved;
        stats.crossings += self.crossings;
        stats.lost_rays += self.lost;
        PassEnd {
            flow: e.flow,
            t_end: e.t_end,
            hit: self.any,
        }
    }

    /// Cross the current tet: find the exit face, push the segment, move to the neighbour.
    /// `Some` when the pass ends (boundary, far limit, the sink's stop, or a failure).
    #[inline(always)]
    fn step<S: SegmentSink, const CELL: bool>(
        &mut self,
        m: &WalkMesh<CELL>,
        frame: &RayFrame,
        t_max: f64,
        sink: &mut S,
    ) -> Option<StepEnd> {
        let stop = |t_end| {
            Some(StepEnd {
                flow: Flow::Stop,
                t_end,
            })
        };
        if self.steps == 0 {
            self.lost += 1;
            return stop(self.t_in);
        }
        self.steps -= 1;
        let tet = self.tet;
        let ids = m.tets[tet as usize];
        // Loaded here, before the exit face is known, so that a cache miss on it overlaps
        // the projection and the orientations.
        let nrow = m.nbrs[tet as usize];
        let wid = ids[self.fin];
        let wp = frame.project(m.points[wid as usize]);
        let w = FaceVertex {
            id: wid,
            p: wp,
            s: m.point_scalar(wid),
        };
        let sigma = self.sigma;
        let v = &mut self.v;
        let raw = &mut self.raw;
        // Directed edges w -> v_i.
        let mut rw = [0.0; 3];
        let mut q = [0i8; 3];
        for k in 0..3 {
            let e = orient_edge([wp[0], wp[1]], [v[k].p[0], v[k].p[1]]);
            self.degenerate_resolved += e.perturbed as u64;
            rw[k] = e.value;
            q[k] = e.sign * sigma;
        }
        // Exit face opposite v[k]: the new face in cyclic order (v[k+1], v[k+2], w) with
        // edges v[k+1]→v[k+2] (old), v[k+2]→w = −(w→v[k+2]), w→v[k+1].
        // Branch-free: which face is the exit is unpredictable from step to step.
        let code = ((q[2] < 0) & (q[1] > 0)) as u32
            | (((q[0] < 0) & (q[2] > 0)) as u32) << 1
            | (((q[1] < 0) & (q[0] > 0)) as u32) << 2;
        if code == 0 {
            self.lost += 1;
            return stop(self.t_in);
        }
        let k = code.trailing_zeros() as usize;
        const NEXT: [usize; 3] = [1, 2, 0];
        const PREV: [usize; 3] = [2, 0, 1];
        let (k1, k2) = (NEXT[k], PREV[k]);
        // The exit face in the cyclic order (w, v[k1], v[k2]): w takes v[k]'s place.
        // Its edges: w→v[k1] (rw[k1]), v[k1]→v[k2] (raw[k1]), v[k2]→w (−rw[k2]).
        let vk_id = v[k].id;
        v[k] = w;
        raw[k] = rw[k1];
        raw[k2] = -rw[k2];
        // Barycentric weight of vertex i is the raw orientation of the opposite edge
        // (unnormalised here: one division for the distance and the scalar together).
        let sg = sigma as f64;
        let (i0, i1, i2) = (k, k1, k2);
        let wt = [
            (sg * raw[k1]).max(0.0),
            (sg * raw[k2]).max(0.0),
            (sg * raw[k]).max(0.0),
        ];
        let sum = wt[0] + wt[1] + wt[2];
        let (t_face, s_face) = if sum > 0.0 && sum.is_finite() {
            let inv = 1.0 / sum;
            (
                (wt[0] * v[i0].p[2] + wt[1] * v[i1].p[2] + wt[2] * v[i2].p[2]) * inv,
                (wt[0] * v[i0].s + wt[1] * v[i1].s + wt[2] * v[i2].s) * inv,
            )
        } else {
            (
                (v[i0].p[2] + v[i1].p[2] + v[i2].p[2]) / 3.0,
                (v[i0].s + v[i1].s + v[i2].s) / 3.0,
            )
        };
        let t_in = self.t_in;
        let t_out = t_face.max(t_in);
        let (s0, s1) = if CELL {
            (m.cell_scalar(tet), m.cell_scalar(tet))
        } else {
            (self.s_in, s_face)
        };
        self.crossings += 1;
        let seg = Segment {
            t0: t_in,
            t1: t_out,
            s0,
            s1,
            cell: tet,
        };
        sink.walk_crossing(
            &seg,
            &if CELL {
                ScalarRecipe::Cell
            } else {
                ScalarRecipe::Face {
                    ids: [v[i0].id, v[i1].id, v[i2].id],
                    w: wt,
                }
            },
            t_max,
        );
        if let Some(t_end) = push_crossing(seg, t_max, sink, &mut self.any) {
            return stop(t_end);
        }
        // Local index of the exit face = local index of the vertex opposite it (v[k]).
        let f = (ids[1] == vk_id) as usize
            | ((ids[2] == vk_id) as usize) << 1
            | ((ids[3] == vk_id) as usize * 3);
        if ids[f] != vk_id {
            self.lost += 1;
            return stop(t_out);
        }
        let nb = nrow[f];
        if nb == BOUNDARY {
            return Some(StepEnd {
                flow: Flow::Continue,
                t_end: t_out,
            });
        }
        let next = FaceRef(nb);
        self.tet = next.tet();
        self.fin = next.face();
        self.t_in = t_out;
        self.s_in = s1;
        None
    }
}

/// A vertex of the current entry face: id, projection `[x, y, z]` and scalar.
#[derive(Clone, Copy)]
struct FaceVertex {
    id: u32,
    p: [f64; 3],
    s: f64,
}
