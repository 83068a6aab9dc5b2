//! What a scheme's integrator knows of one pass of a ray (an interval `[t_in, t_out]`), in a
//! form that composes exactly with the passes in front of and behind it ([`Payload`]), and
//! how an integrator resumes behind what lies in front ([`PassState`]). A distributed render
//! integrates each pass of a ray through one rank's cells on its own and composes the passes
//! of every rank (`distributed::compose`): premultiplied colour and transmittance by "over"
//! in `t` order, MIP by max, average by the sums of `∫s dt` and `∫dt`, X-ray by the sum of
//! optical depths, the first isosurface hit by the smallest distance.

use super::average::{Average, Xray};
use super::back_to_front::BackToFront;
use super::compositing::{Mapped, SurfacesPixel};
use super::mip::Mip;
use super::{ExactDvr, PreintDvr, RiemannDvr, SegmentSink};

/// What a scheme keeps of one pass (see the module documentation for how they compose).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Payload {
    /// DVR (exact, back to front, Riemann) and the surfaces mode: premultiplied colour, the
    /// pass's transmittance, and its first isosurface crossing (NaN: none).
    Colour {
        /// Premultiplied RGB of the pass.
        rgb: [f64; 3],
        /// Transmittance of the pass (`α = 1 − T`).
        transmittance: f64,
        /// Ray distance of the first isosurface crossing (NaN: none).
        first_hit: f64,
    },
    /// MIP: the largest scalar of the segments with numbers (−∞: none).
    Max {
        /// Largest scalar.
        max: f64,
        /// Whether a segment with numbers (no NaN) was seen.
        finite: bool,
    },
    /// Average: `∫ s dt` and `∫ dt` over the segments with numbers, and the first scalar
    /// seen (NaN: none; the value of a ray of total length zero).
    Mean {
        /// `∫ s dt`.
        integral: f64,
        /// `∫ dt`.
        length: f64,
        /// First scalar with a number.
        first: f64,
    },
    /// X-ray: the pass's optical depth `∫ κ dt`.
    OpticalDepth {
        /// Optical depth (dimensionless).
        depth: f64,
    },
    /// The ray ends here (`t_in == t_out`): an opaque surface (alpha 1), a depth input
    /// (transparent: alpha 0) or the cap of a clipped volume. Everything behind is dropped
    /// and this colour (premultiplied) composited behind what is in front. No integrator
    /// makes it: the driver adds it where the ray's plan ends the ray.
    End {
        /// Premultiplied RGBA.
        rgba: [f64; 4],
    },
}

/// An integrator whose state after one pass is a [`Payload`], and which can resume behind
/// the part of a ray in front of the pass (the depth search inside one pass).
pub trait PassState: SegmentSink {
    /// The state of the pass.
    fn payload(&self) -> Payload;
    /// Start as the part of a ray behind a part of transmittance `transmittance` (what
    /// other ranks hold in front), to find where the accumulated opacity passes the depth
    /// threshold. Returns whether the integrator finds a depth (its
    /// [`super::PixelIntegrator::finish`] reports one); `false`: it has none to find, and
    /// nothing needs tracing.
    fn resume_behind(&mut self, transmittance: f64) -> bool;
}

/// The pre-integrated and the shadowed DVR integrators: the same accumulator and depth probe.
macro_rules! dvr_pass_state {
    ($($t:ty),*) => {$(
        impl PassState for $t {
            fn payload(&self) -> Payload {
                Payload::Colour {
                    rgb: self.acc.color,
                    transmittance: self.acc.transmittance,
                    first_hit: f64::NAN,
                }
            }
            fn resume_behind(&mut self, transmittance: f64) -> bool {
                self.acc.transmittance = transmittance;
                self.depth.is_some()
            }
        }
    )*};
}

dvr_pass_state!(PreintDvr<'_>, super::shadow::ShadowedDvr<'_>);

/// The exact integrator: its open homogeneous run is part of the pass.
impl PassState for ExactDvr<'_> {
    fn payload(&self) -> Payload {
        let mut closed = self.clone();
        let _ = closed.close_run();
        Payload::Colour {
            rgb: closed.acc.color,
            transmittance: closed.acc.transmittance,
            first_hit: f64::NAN,
        }
    }
    fn resume_behind(&mut self, transmittance: f64) -> bool {
        self.set_transmittance(transmittance);
        self.depth.is_some()
    }
}

impl PassState for RiemannDvr<'_> {
    fn payload(&self) -> Payload {
        Payload::Colour {
            rgb: self.acc.color,
            transmittance: self.acc.transmittance,
            first_hit: f64::NAN,
        }
    }
    /// The Riemann sum records no depth.
    fn resume_behind(&mut self, _: f64) -> bool {
        false
    }
}

impl PassState for BackToFront<'_> {
    fn payload(&self) -> Payload {
        let c = self.rgba();
        Payload::Colour {
            rgb: [c[0], c[1], c[2]],
            transmittance: 1.0 - c[3],
            first_hit: f64::NAN,
        }
    }
    /// Back-to-front compositing records no depth.
    fn resume_behind(&mut self, _: f64) -> bool {
        false
    }
}

impl PassState for SurfacesPixel<'_> {
    fn payload(&self) -> Payload {
        Payload::Colour {
            rgb: self.inner.acc.color,
            transmittance: self.inner.acc.transmittance,
            first_hit: self.inner.first_hit,
        }
    }
    fn resume_behind(&mut self, transmittance: f64) -> bool {
        self.inner.acc.transmittance = transmittance;
        self.inner.depth.is_some()
    }
}

impl PassState for Mapped<'_, Mip> {
    fn payload(&self) -> Payload {
        Payload::Max {
            max: self.inner.max,
            finite: self.inner.finite,
        }
    }
    /// A single-value mode has no depth.
    fn resume_behind(&mut self, _: f64) -> bool {
        false
    }
}

impl PassState for Mapped<'_, Average> {
    fn payload(&self) -> Payload {
        Payload::Mean {
            integral: self.inner.integral,
            length: self.inner.length,
            first: self.inner.first.unwrap_or(f64::NAN),
        }
    }
    /// A single-value mode has no depth.
    fn resume_behind(&mut self, _: f64) -> bool {
        false
    }
}

impl PassState for Xray<'_> {
    fn payload(&self) -> Payload {
        Payload::OpticalDepth { depth: self.depth }
    }
    /// X-ray attenuation has no depth.
    fn resume_behind(&mut self, _: f64) -> bool {
        false
    }
}
