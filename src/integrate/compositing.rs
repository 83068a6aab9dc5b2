//! The compositing schemes as one validated description ([`Compositing`]), and the per-ray
//! integrator it builds ([`PixelIntegrator`]): a [`SegmentSink`] with one way to finish a
//! pixel ([`PixelValue`]) and a statement of whether zero-extinction ranges may be skipped.
//!
//! A new scheme is a variant here, its integrator (one file in this folder) and its arm in
//! [`crate::render::shade_ray`].

use super::composite::{Composite, GradientField, ShadeCtx};
use super::dvr::DepthProbe;
use super::iso::IsoSurface;
use super::shading::Shading;
use super::{Flow, Segment, SegmentSink};
use crate::base::ray::Ray;
use crate::base::transfer::TransferFunction;

/// How a ray's segments become a pixel. Each variant holds its parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum Compositing {
    /// Exact emission–absorption, front to back; the ray stops when its opacity reaches
    /// `early_termination` (`≥ 1`: never).
    Dvr {
        /// Opacity at which a ray stops.
        early_termination: f64,
    },
    /// Exact emission–absorption composited back to front (the equivalence check; no early
    /// termination).
    DvrBackToFront,
    /// The Riemann sum at fixed ray distances `(k + ½)·step`.
    DvrRiemann {
        /// Δ, world units (> 0).
        step: f64,
        /// Opacity at which a ray stops.
        early_termination: f64,
    },
    /// Exact DVR of the volume (when `volume`; else only surfaces: the iso mode), shaded with
    /// `volume_shading` when given, together with transparent isosurfaces shaded with
    /// `surface_shading`, each composited at its exact crossing.
    Surfaces {
        /// Integrate the volume between surfaces (DVR) or not (iso mode).
        volume: bool,
        /// Blinn–Phong shading of the volume.
        volume_shading: Option<Shading>,
        /// Blinn–Phong shading of the surfaces.
        surface_shading: Shading,
        /// The isosurfaces (at most [`super::iso::MAX_ISOSURFACES`]).
        isosurfaces: Vec<IsoSurface>,
        /// Opacity at which a ray stops.
        early_termination: f64,
    },
    /// Maximum intensity projection.
    Mip,
    /// Mean scalar over the length inside the data.
    Average,
    /// Attenuation `1 − exp(−∫κ dt)` as grey.
    Xray,
}

impl Compositing {
    /// Whether ranges where the transfer function's extinction is zero may be skipped
    /// without changing the result (empty-space skipping). False where every sample counts
    /// (MIP, average), where a ray must report whether it met the data (X-ray), or where
    /// surfaces can lie in transparent ranges.
    pub fn skips_transparent(&self) -> bool {
        match self {
            Compositing::Dvr { .. }
            | Compositing::DvrBackToFront
            | Compositing::DvrRiemann { .. } => true,
            Compositing::Surfaces {
                volume,
                isosurfaces,
                ..
            } => *volume && isosurfaces.is_empty(),
            Compositing::Mip | Compositing::Average | Compositing::Xray => false,
        }
    }

    /// Whether the scheme needs gradients of the field (shading or surfaces).
    pub fn needs_gradients(&self) -> bool {
        matches!(self, Compositing::Surfaces { .. })
    }

    /// Whether the scheme has a per-pixel value besides colour (MIP: the maximum, average:
    /// the mean, X-ray: the optical depth, iso: the first hit's distance).
    pub fn has_values(&self) -> bool {
        match self {
            Compositing::Surfaces { volume, .. } => !volume,
            Compositing::Mip | Compositing::Average | Compositing::Xray => true,
            _ => false,
        }
    }

    /// The smooth-gradient request of the volume's shading (vertex gradients interpolated).
    pub fn smooth_gradients(&self) -> bool {
        match self {
            Compositing::Surfaces { volume_shading, .. } => {
                volume_shading.as_ref().is_some_and(|s| s.smooth)
            }
            _ => false,
        }
    }
}

/// One finished pixel: premultiplied RGBA, the scheme's value (NaN where it has none or the
/// ray missed), and the depth where the opacity passed the threshold (NaN where it did not,
/// or was not asked for).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelValue {
    /// Premultiplied RGBA.
    pub rgba: [f64; 4],
    /// The scheme's value.
    pub value: f64,
    /// Ray distance where the accumulated opacity first passed the depth threshold.
    pub depth: f64,
}

/// A per-ray integrator: consumes the ray's segments, then finishes the pixel.
pub trait PixelIntegrator: SegmentSink {
    /// Whether zero-extinction ranges may be skipped (see [`Compositing::skips_transparent`]).
    const SKIPS_TRANSPARENT: bool;
    /// The pixel.
    fn finish(self) -> PixelValue;
}

const NAN: f64 = f64::NAN;

impl PixelIntegrator for super::ExactDvr<'_> {
    const SKIPS_TRANSPARENT: bool = true;
    fn finish(self) -> PixelValue {
        PixelValue {
            rgba: self.acc.rgba(),
            value: NAN,
            depth: self.depth.map_or(NAN, |d| d.t),
        }
    }
}

impl PixelIntegrator for super::back_to_front::BackToFront<'_> {
    const SKIPS_TRANSPARENT: bool = true;
    fn finish(self) -> PixelValue {
        PixelValue {
            rgba: self.rgba(),
            value: NAN,
            depth: NAN,
        }
    }
}

impl PixelIntegrator for super::RiemannDvr<'_> {
    const SKIPS_TRANSPARENT: bool = true;
    fn finish(self) -> PixelValue {
        PixelValue {
            rgba: self.acc.rgba(),
            value: NAN,
            depth: NAN,
        }
    }
}

/// The surfaces compositor with the mode's value: the first hit's distance in iso mode.
#[derive(Debug, Clone)]
pub struct SurfacesPixel<'a> {
    /// The compositor.
    pub inner: Composite<'a>,
    /// Report the first hit as the value (iso mode).
    pub iso_value: bool,
}

impl SegmentSink for SurfacesPixel<'_> {
    #[inline]
    fn segment(&mut self, seg: &Segment) -> Flow {
        self.inner.segment(seg)
    }
    fn pass_end(&mut self) {
        self.inner.pass_end()
    }
}

impl PixelIntegrator for SurfacesPixel<'_> {
    const SKIPS_TRANSPARENT: bool = false;
    fn finish(self) -> PixelValue {
        PixelValue {
            rgba: self.inner.acc.rgba(),
            value: if self.iso_value {
                self.inner.first_hit
            } else {
                NAN
            },
            depth: self.inner.depth.map_or(NAN, |d| d.t),
        }
    }
}

/// A single-value scheme (MIP, average) mapped through the transfer function: `(a·rgb, a)`
/// of the value, the value itself reported.
#[derive(Debug, Clone)]
pub struct Mapped<'a, S> {
    /// The transfer function.
    pub tf: &'a TransferFunction,
    /// The single-value sink.
    pub inner: S,
}

impl<S: SegmentSink> SegmentSink for Mapped<'_, S> {
    #[inline]
    fn segment(&mut self, seg: &Segment) -> Flow {
        self.inner.segment(seg)
    }
    fn pass_end(&mut self) {
        self.inner.pass_end()
    }
}

impl PixelIntegrator for Mapped<'_, super::mip::Mip> {
    const SKIPS_TRANSPARENT: bool = false;
    fn finish(self) -> PixelValue {
        let v = self.inner.value();
        PixelValue {
            rgba: super::mip::mapped(self.tf, v),
            value: v.unwrap_or(NAN),
            depth: NAN,
        }
    }
}

impl PixelIntegrator for Mapped<'_, super::average::Average> {
    const SKIPS_TRANSPARENT: bool = false;
    fn finish(self) -> PixelValue {
        let v = self.inner.value();
        PixelValue {
            rgba: super::mip::mapped(self.tf, v),
            value: v.unwrap_or(NAN),
            depth: NAN,
        }
    }
}

impl PixelIntegrator for super::average::Xray<'_> {
    const SKIPS_TRANSPARENT: bool = false;
    fn finish(self) -> PixelValue {
        PixelValue {
            rgba: self.rgba(),
            value: if self.hit { self.depth } else { NAN },
            depth: NAN,
        }
    }
}

/// What every per-ray integrator of a frame shares: the scheme, the transfer function,
/// gradients for shading, and the depth threshold when depth is asked for.
#[derive(Clone, Copy)]
pub struct PixelSetup<'a> {
    /// The scheme.
    pub compositing: &'a Compositing,
    /// The transfer function.
    pub tf: &'a TransferFunction,
    /// Gradients of the field (needed by [`Compositing::Surfaces`]).
    pub grads: Option<&'a dyn GradientField>,
    /// Largest gradient magnitude (for gradient-magnitude modulation).
    pub max_grad: f64,
    /// Record the depth where the opacity first passes this threshold.
    pub depth_threshold: Option<f64>,
    /// The scene's clip planes, crop box and cap (applied per ray by the drivers).
    pub clip: &'a crate::base::clip::Clipping,
    /// Rays per pixel, a square m² (1: the pixel centre; see `render::shade_pixel`).
    pub samples_per_pixel: u32,
    /// Where those rays go and how they are weighted (box or tent).
    pub pixel_filter: crate::base::camera::PixelFilter,
    /// Cells the exact DVR integrator skips (transparent over their scalar range; `None`:
    /// none known).
    pub transparent: Option<&'a super::skip::TransparentCells>,
}

impl std::fmt::Debug for PixelSetup<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PixelSetup")
            .field("compositing", self.compositing)
            .field("max_grad", &self.max_grad)
            .field("depth_threshold", &self.depth_threshold)
            .finish()
    }
}

impl<'a> PixelSetup<'a> {
    fn shade_ctx(&self, s: &'a Shading) -> Option<ShadeCtx<'a>> {
        self.grads.map(|g| ShadeCtx {
            shading: s,
            grads: g,
            max_grad: self.max_grad,
        })
    }

    fn probe(&self) -> Option<DepthProbe> {
        self.depth_threshold.map(DepthProbe::new)
    }

    /// The exact front-to-back integrator.
    pub fn dvr(&self, early_termination: f64) -> super::ExactDvr<'a> {
        let mut s = super::ExactDvr::new(self.tf, early_termination);
        s.depth = self.probe();
        s.transparent = self.transparent;
        s
    }

    /// The surfaces compositor of the scheme for `ray` (`None` when the scheme is not
    /// [`Compositing::Surfaces`]), stopping at opacity `early_termination`.
    pub fn surfaces_of(&self, ray: Ray, early_termination: f64) -> Option<SurfacesPixel<'a>> {
        match self.compositing {
            Compositing::Surfaces {
                volume,
                volume_shading,
                surface_shading,
                isosurfaces,
                ..
            } => Some(self.surfaces(
                ray,
                *volume,
                volume_shading,
                surface_shading,
                isosurfaces,
                early_termination,
            )),
            _ => None,
        }
    }

    /// The surfaces compositor for `ray`.
    #[allow(clippy::too_many_arguments)]
    pub fn surfaces(
        &self,
        ray: Ray,
        volume: bool,
        volume_shading: &'a Option<Shading>,
        surface_shading: &'a Shading,
        isosurfaces: &'a [IsoSurface],
        early_termination: f64,
    ) -> SurfacesPixel<'a> {
        let vol = volume_shading.as_ref().and_then(|s| self.shade_ctx(s));
        let mut inner = Composite::new(
            self.tf,
            early_termination,
            ray,
            volume,
            vol,
            self.shade_ctx(surface_shading),
            isosurfaces,
        );
        inner.depth = self.probe();
        SurfacesPixel {
            inner,
            iso_value: !volume,
        }
    }
}
