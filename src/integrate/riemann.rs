//! The textbook Riemann-sum integrator: samples at fixed ray distances `t_k = (k + ½)Δ`
//! (`k ≥ 0`, measured from the ray origin), `α_k = 1 − exp(−κ(s_k)Δ)`, colour `rgb(s_k)·α_k`,
//! composited front to back. Converges to [`super::ExactDvr`] as `Δ → 0`.

use super::{Accum, Flow, Segment, SegmentSink};
use crate::base::transfer::TransferFunction;

/// Most samples one ray may take ([`RiemannDvr`] stops the ray there; renderers reject a
/// step that would need more inside the mesh's bounds).
pub const MAX_SAMPLES_PER_RAY: u64 = 10_000_000;

/// Fixed-step Riemann DVR. Sample `k` belongs to the segment with `t0 <= t_k < t1`.
#[derive(Debug, Clone)]
pub struct RiemannDvr<'a> {
    tf: &'a TransferFunction,
    step: f64,
    early_termination: f64,
    /// Samples taken so far (at most [`MAX_SAMPLES_PER_RAY`]).
    samples: u64,
    /// The accumulated colour and transmittance.
    pub acc: Accum,
}

impl<'a> RiemannDvr<'a> {
    /// The opacity at which the ray stops (`>= 1`: never).
    pub fn early_termination(&self) -> f64 {
        self.early_termination
    }
    /// `step` is Δ in world units (> 0).
    pub fn new(tf: &'a TransferFunction, step: f64, early_termination: f64) -> Self {
        RiemannDvr {
            tf,
            step,
            early_termination,
            samples: 0,
            acc: Accum::default(),
        }
    }
}

impl SegmentSink for RiemannDvr<'_> {
    fn segment(&mut self, seg: &Segment) -> Flow {
        let d = self.step;
        // Integer sample index: the loop advances even where `k + 1.0 == k` in floating
        // point, and the sample budget bounds it.
        let k0 = (seg.t0 / d - 0.5).ceil().max(0.0);
        if k0.is_nan() || k0 >= 9.0e15 {
            return Flow::Stop; // not representable: the scene check rejects such steps
        }
        let mut k = k0 as u64;
        loop {
            let t = (k as f64 + 0.5) * d;
            if t >= seg.t1 {
                return Flow::Continue;
            }
            self.samples += 1;
            if self.samples > MAX_SAMPLES_PER_RAY {
                return Flow::Stop;
            }
            if t >= seg.t0 {
                let (c, kappa) = self.tf.eval(seg.scalar_at(t));
                let a = -(-kappa * d).exp_m1();
                self.acc.add(c.map(|x| x * a), 1.0 - a);
                if self.acc.saturated(self.early_termination) {
                    return Flow::Stop;
                }
            }
            k += 1;
        }
    }
}
