//! Homogeneity along rays: how many of the pieces an exact DVR integrator composites have a
//! constant colour and extinction (`κa == κb`, `ca == cb`: a cell field, a flat band of the
//! transfer function, the NaN style), and how many continue a run of such pieces with the same
//! values — what merging runs into one closed form `T = exp(−κ·ΣL)`, `C = c·(1 − T)` could
//! save. The exact integrator already takes a constant piece in closed form (no moment
//! series), so a merge saves only the exponential's polynomial and one compositing step per
//! piece; `docs/performance.md` has the measurement (it did not pay, and is not done).
//!
//! [`HomogeneityCount`] is a [`SegmentSink`] that only counts, as [`super::ExactDvr`] would see
//! the pieces (transparent pieces skipped, the ray stopped where the accumulated opacity
//! reaches the early-termination opacity); `tetcast bench --json` reports its totals.

use super::dvr::for_each_piece_hint;
use super::{Flow, Segment, SegmentSink};
use crate::base::transfer::TransferFunction;

/// Counts of one ray or, [`HomogeneityTotals::add`]ed, of a frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct HomogeneityTotals {
    /// Pieces with extinction somewhere (`κ > 0` at an end), the ones an integrator
    /// composites.
    pub pieces: u64,
    /// Of those, pieces of constant colour and extinction.
    pub homogeneous: u64,
    /// Of those, pieces whose colour and extinction equal the previous piece's in the same
    /// pass (they would join its run).
    pub continuing: u64,
    /// Runs: maximal sequences of homogeneous pieces with equal values (a single piece is a
    /// run of one).
    pub runs: u64,
}

impl HomogeneityTotals {
    /// Add `o`'s counts.
    pub fn add(&mut self, o: &HomogeneityTotals) {
        self.pieces += o.pieces;
        self.homogeneous += o.homogeneous;
        self.continuing += o.continuing;
        self.runs += o.runs;
    }
}

/// The counting sink of one ray (see the module documentation).
#[derive(Debug, Clone)]
pub struct HomogeneityCount<'a> {
    tf: &'a TransferFunction,
    /// Optical depth at which the ray stops (`−ln(1 − α*)`; ∞: never).
    stop_tau: f64,
    tau: f64,
    hint: usize,
    /// The values of the open run (κ, colour), if the last piece was homogeneous.
    open: Option<(f64, [f64; 3])>,
    /// The counts so far.
    pub totals: HomogeneityTotals,
}

impl<'a> HomogeneityCount<'a> {
    /// A counter for one ray through `tf`, stopping at `early_termination` opacity (`≥ 1`:
    /// never).
    pub fn new(tf: &'a TransferFunction, early_termination: f64) -> Self {
        let stop_tau = if early_termination < 1.0 {
            -(1.0 - early_termination.max(0.0)).ln()
        } else {
            f64::INFINITY
        };
        HomogeneityCount {
            tf,
            stop_tau,
            tau: 0.0,
            hint: 0,
            open: None,
            totals: HomogeneityTotals::default(),
        }
    }
}

impl SegmentSink for HomogeneityCount<'_> {
    fn segment(&mut self, seg: &Segment) -> Flow {
        let mut stop = false;
        let tf = self.tf;
        let mut hint = self.hint;
        for_each_piece_hint(tf, seg, &mut hint, |p| {
            if p.ka == 0.0 && p.kb == 0.0 {
                // Transparent: composited by nobody; a run may go on across it.
                return true;
            }
            let t = &mut self.totals;
            t.pieces += 1;
            if p.ka == p.kb && p.ca == p.cb {
                t.homogeneous += 1;
                if self.open == Some((p.ka, p.ca)) {
                    t.continuing += 1;
                } else {
                    t.runs += 1;
                    self.open = Some((p.ka, p.ca));
                }
            } else {
                self.open = None;
            }
            self.tau += 0.5 * (p.ka + p.kb) * p.h;
            stop = self.tau >= self.stop_tau;
            !stop
        });
        self.hint = hint;
        if stop {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
    fn pass_end(&mut self) {
        self.open = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::transfer::OpacityModel;

    /// Flat κ = 1 below s = 0.5 (colour red), a ramp above: segments inside the flat band
    /// are homogeneous and continue one run; a segment across the knot splits into a
    /// homogeneous piece and a ramp; a pass end closes the run.
    #[test]
    fn counts_runs_of_equal_constant_pieces() {
        let tf = TransferFunction::from_points(
            &[
                [0.0, 1.0, 0.0, 0.0, 1.0],
                [0.5, 1.0, 0.0, 0.0, 1.0],
                [1.0, 0.0, 0.0, 1.0, 0.8],
            ],
            1.0,
            OpacityModel::Attenuation,
            "tf",
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let seg = |t0: f64, s0: f64, s1: f64| Segment {
            t0,
            t1: t0 + 0.01,
            s0,
            s1,
            cell: 0,
        };
        let mut c = HomogeneityCount::new(&tf, 1.0);
        for k in 0..3 {
            c.segment(&seg(0.01 * k as f64, 0.1, 0.2));
        }
        c.segment(&seg(0.03, 0.4, 0.8));
        c.pass_end();
        c.segment(&seg(0.05, 0.1, 0.1));
        let t = c.totals;
        assert_eq!(
            t,
            HomogeneityTotals {
                pieces: 6,
                homogeneous: 5,
                continuing: 3,
                runs: 2,
            }
        );
        // Early termination at opacity 0.5 (τ = ln 2): κ = 1 over 0.01 per segment stops
        // the ray at the 70th segment.
        let mut e = HomogeneityCount::new(&tf, 0.5);
        let mut n = 0;
        while e.segment(&seg(0.01 * n as f64, 0.2, 0.2)) == Flow::Continue {
            n += 1;
        }
        assert_eq!(n + 1, (2f64.ln() / 0.01).ceil() as usize);
    }
}
