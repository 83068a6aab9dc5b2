//! What ray traversal produces and integrators consume.

/// One piece of a ray inside one cell, where the scalar is linear in `t`.
///
/// `t0 <= t1` are ray distances (world units, from the ray origin, `t0 >= 0`); `s0`, `s1`
/// are the scalar values at those distances (equal for cell fields). Within one pass through
/// the mesh, consecutive segments are contiguous: `next.t0 == prev.t1` bit-exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Ray distance where the segment starts.
    pub t0: f64,
    /// Ray distance where it ends.
    pub t1: f64,
    /// Scalar at `t0`.
    pub s0: f64,
    /// Scalar at `t1`.
    pub s1: f64,
    /// The cell (tet id for the walker; linear cell index for the grid path).
    pub cell: u32,
}

impl Segment {
    /// Length `t1 - t0`.
    #[inline]
    pub fn length(&self) -> f64 {
        self.t1 - self.t0
    }
    /// The scalar at distance `t` (linear between the endpoints).
    #[inline]
    pub fn scalar_at(&self, t: f64) -> f64 {
        let l = self.t1 - self.t0;
        if l <= 0.0 {
            self.s0
        } else {
            self.s0 + (self.s1 - self.s0) * ((t - self.t0) / l)
        }
    }
}

/// Whether the producer should go on after a segment (the ripgrep-style `Sink` contract:
/// an integrator returns `Stop` on early ray termination).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Keep producing segments.
    Continue,
    /// Stop this ray.
    Stop,
}

/// A consumer of ray segments, pushed front to back (in increasing `t`).
pub trait SegmentSink {
    /// Consume one segment.
    fn segment(&mut self, seg: &Segment) -> Flow;
    /// The ray left the mesh (end of a pass; more passes may follow on non-convex meshes).
    fn pass_end(&mut self) {}
    /// The tet walker starts a pass (or a walk from a tet's neighbour) with the scalar at
    /// its first point computed as `s_in` says: what a sink recording the walk keeps so that
    /// the same segments can be made again for other field values. Nothing by default.
    #[inline(always)]
    fn walk_start(&mut self, s_in: &ScalarRecipe) {
        let _ = s_in;
    }
    /// The tet walker crossed a tet: `raw` is the crossing before it is cut at `t = 0` and
    /// at the far limit `t_max` (it is then pushed with [`SegmentSink::segment`], or not at
    /// all when it lies behind the origin), its `s1` computed as `s1` says. Nothing by
    /// default.
    #[inline(always)]
    fn walk_crossing(&mut self, raw: &Segment, s1: &ScalarRecipe, t_max: f64) {
        let _ = (raw, s1, t_max);
    }
}

/// How the tet walker computed one scalar from the field's values (`s[i]`: the value at
/// point `i`; `c[t]`: at tet `t`), so that the same IEEE operations in the same order give
/// the same bits for other values of the field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScalarRecipe {
    /// A face's exit point: with `sum = w[0] + w[1] + w[2]`, when `sum > 0` and finite
    /// `(w[0]·s[ids[0]] + w[1]·s[ids[1]] + w[2]·s[ids[2]]) · (1 / sum)`, else
    /// `(s[ids[0]] + s[ids[1]] + s[ids[2]]) / 3`.
    Face {
        /// Point ids, in the order of the sum.
        ids: [u32; 3],
        /// Unnormalised barycentric weights.
        w: [f64; 3],
    },
    /// A boundary entry (or an exit seen from the origin's tet):
    /// `w[0]·s[ids[0]] + w[1]·s[ids[1]] + w[2]·s[ids[2]]`.
    Bary {
        /// Point ids, in the order of the sum.
        ids: [u32; 3],
        /// Barycentric weights (sum 1).
        w: [f64; 3],
    },
    /// A point inside a tet: `Σ_i w[i]·s[ids[i]]` summed as `Iterator::sum` sums.
    Lambda {
        /// The tet's point ids.
        ids: [u32; 4],
        /// Barycentric weights.
        w: [f64; 4],
    },
    /// A cell field: the value of the segment's tet.
    Cell,
}

/// A sink that only counts the segments it receives (the walk alone: `tetcast bench
/// --walk-only`, benchmarks).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counter {
    /// Segments received.
    pub segments: u64,
}

impl SegmentSink for Counter {
    #[inline]
    fn segment(&mut self, _: &Segment) -> Flow {
        self.segments += 1;
        Flow::Continue
    }
}

/// A sink that records every segment (tests, debugging, `tetcast` tools).
#[derive(Debug, Clone, Default)]
pub struct Recorder {
    /// The segments received, in order.
    pub segments: Vec<Segment>,
    /// Index into `segments` where each pass ended.
    pub pass_ends: Vec<usize>,
}

impl SegmentSink for Recorder {
    fn segment(&mut self, seg: &Segment) -> Flow {
        self.segments.push(*seg);
        Flow::Continue
    }
    fn pass_end(&mut self) {
        self.pass_ends.push(self.segments.len());
    }
}
