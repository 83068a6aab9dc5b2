//! Integrators: consumers of ray segments ([`SegmentSink`]s), one file per scheme, and
//! [`compositing::Compositing`], the validated choice among them that builds the per-ray
//! integrator ([`compositing::PixelIntegrator`]) in one dispatch for every driver
//! ([`compositing::PixelSetup::with_integrator`]).
//!
//! - [`dvr::ExactDvr`]: the emission–absorption integral, exact per segment;
//! - [`preint::PreintDvr`]: the same integral from a pre-integration table, one lookup per
//!   segment;
//! - [`riemann::RiemannDvr`]: the textbook fixed-step Riemann sum (converges to the exact one);
//! - [`composite::Composite`]: shaded DVR and transparent isosurfaces (first hit);
//! - [`mip::Mip`], [`average::Average`], [`average::Xray`]: single-value modes;
//! - [`back_to_front::BackToFront`]: back-to-front compositing (equivalence check);
//! - [`skip::TransparentCells`]: the cells the exact integrator may skip;
//! - [`pass::Payload`], [`pass::PassState`]: an integrator's state after one pass of a ray,
//!   composable with the other passes (distributed fragments).

pub mod average;
pub mod back_to_front;
pub mod composite;
pub mod compositing;
pub mod dvr;
pub mod homogeneous;
pub mod iso;
pub mod mip;
pub mod pass;
pub mod preint;
pub(crate) mod riemann;
pub(crate) mod segment;
pub mod shading;
pub mod shadow;
pub mod skip;

pub use compositing::{Compositing, PixelIntegrator, PixelValue, Termination, WithIntegrator};
pub use dvr::ExactDvr;
pub use preint::{PreintDvr, PreintResolution, PreintTable};
pub use riemann::{RiemannDvr, MAX_SAMPLES_PER_RAY};
pub use segment::{Counter, Flow, Recorder, ScalarRecipe, Segment, SegmentSink};

/// Front-to-back accumulation state shared by the DVR integrators: premultiplied colour and
/// the transmittance of everything in front.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accum {
    /// Premultiplied colour `C` accumulated so far.
    pub color: [f64; 3],
    /// Transmittance `T` of what has been accumulated (`α = 1 − T`).
    pub transmittance: f64,
}

impl Default for Accum {
    fn default() -> Self {
        Accum {
            color: [0.0; 3],
            transmittance: 1.0,
        }
    }
}

impl Accum {
    /// Composite a slab with premultiplied colour `c` and transmittance `t` behind what is
    /// already accumulated (front to back): `C += T·c`, `T *= t`.
    #[inline(always)]
    pub fn add(&mut self, c: [f64; 3], t: f64) {
        let tr = self.transmittance;
        self.color[0] += tr * c[0];
        self.color[1] += tr * c[1];
        self.color[2] += tr * c[2];
        self.transmittance = tr * t;
    }
    /// Accumulated opacity `1 − T`.
    #[inline]
    pub fn alpha(&self) -> f64 {
        1.0 - self.transmittance
    }
    /// Premultiplied RGBA.
    pub fn rgba(&self) -> [f64; 4] {
        [self.color[0], self.color[1], self.color[2], self.alpha()]
    }
    /// True when the accumulated opacity reached `threshold` (< 1; `>= 1` never stops).
    #[inline]
    pub fn saturated(&self, threshold: f64) -> bool {
        threshold < 1.0 && self.alpha() >= threshold
    }
}
