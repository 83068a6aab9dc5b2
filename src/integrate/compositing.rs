//! The compositing schemes as one validated description ([`Compositing`]), and the per-ray
//! integrator it builds ([`PixelIntegrator`]): a [`SegmentSink`] with one way to finish a
//! pixel ([`PixelValue`]) and a statement of whether zero-extinction ranges may be skipped.
//!
//! **The one dispatch.** [`PixelSetup::with_integrator`] is the only place that goes from a
//! [`Compositing`] to its integrator: it builds the scheme's integrator and hands it, as its
//! concrete type, to a [`WithIntegrator`] (one monomorphised path per scheme, no dynamic
//! call per segment). Every driver goes through it: `render::shade_ray` (the tile and
//! adaptive drivers, the grid path) and the distributed fragment tracer and depth search
//! (`distributed::fragment`). The bound it gives (`PixelIntegrator + PassState + Clone`) is
//! what every driver needs, so a new scheme's integrator cannot lack any of it.
//!
//! A new scheme is a variant here (and its arm in each of the exhaustive matches of this
//! file), its integrator (one file in this folder, implementing [`SegmentSink`],
//! [`PixelIntegrator`] and [`super::pass::PassState`]), and its arm in
//! [`PixelSetup::with_integrator`].

use super::average::{Average, Xray};
use super::back_to_front::BackToFront;
use super::composite::{Composite, GradientField, ShadeCtx};
use super::dvr::DepthProbe;
use super::iso::IsoSurface;
use super::mip::Mip;
use super::pass::PassState;
use super::preint::{PreintDvr, PreintResolution, PreintTable};
use super::shading::Shading;
use super::{Flow, RiemannDvr, Segment, SegmentSink};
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
    /// Emission–absorption from a pre-integration table of the exact integral (one lookup
    /// per segment, [`super::preint`]), front to back; the ray stops when its opacity
    /// reaches `early_termination`. The table is built per frame by the driver
    /// ([`PixelSetup::preintegration`]).
    DvrPreintegrated {
        /// The table's resolution.
        resolution: PreintResolution,
        /// Opacity at which a ray stops.
        early_termination: f64,
    },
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
            | Compositing::DvrPreintegrated { .. }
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
        match self {
            Compositing::Surfaces { .. } => true,
            Compositing::Dvr { .. }
            | Compositing::DvrBackToFront
            | Compositing::DvrPreintegrated { .. }
            | Compositing::DvrRiemann { .. }
            | Compositing::Mip
            | Compositing::Average
            | Compositing::Xray => false,
        }
    }

    /// Whether the scheme has a per-pixel value besides colour (MIP: the maximum, average:
    /// the mean, X-ray: the optical depth, iso: the first hit's distance).
    pub fn has_values(&self) -> bool {
        match self {
            Compositing::Surfaces { volume, .. } => !volume,
            Compositing::Mip | Compositing::Average | Compositing::Xray => true,
            Compositing::Dvr { .. }
            | Compositing::DvrBackToFront
            | Compositing::DvrPreintegrated { .. }
            | Compositing::DvrRiemann { .. } => false,
        }
    }

    /// The smooth-gradient request of the volume's shading or of the isosurfaces' (vertex
    /// gradients interpolated).
    pub fn smooth_gradients(&self) -> bool {
        match self {
            Compositing::Surfaces {
                volume_shading,
                surface_shading,
                isosurfaces,
                ..
            } => {
                volume_shading.as_ref().is_some_and(|s| s.smooth)
                    || (!isosurfaces.is_empty() && surface_shading.smooth)
            }
            Compositing::Dvr { .. }
            | Compositing::DvrBackToFront
            | Compositing::DvrPreintegrated { .. }
            | Compositing::DvrRiemann { .. }
            | Compositing::Mip
            | Compositing::Average
            | Compositing::Xray => false,
        }
    }

    /// The opacity at which compositing stops (`1`: never; the schemes without early
    /// termination).
    pub fn early_termination(&self) -> f64 {
        match self {
            Compositing::Dvr { early_termination }
            | Compositing::DvrPreintegrated {
                early_termination, ..
            }
            | Compositing::DvrRiemann {
                early_termination, ..
            }
            | Compositing::Surfaces {
                early_termination, ..
            } => *early_termination,
            Compositing::DvrBackToFront
            | Compositing::Mip
            | Compositing::Average
            | Compositing::Xray => 1.0,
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
    /// Whether [`PixelIntegrator::layer`] composites surface layers in ray order (the
    /// front-to-back DVR schemes and the iso mode). Where it does not (MIP, average,
    /// X-ray, back-to-front DVR: no depth order to put a surface in), a driver composites
    /// the layers over the finished pixel instead.
    const ORDERS_LAYERS: bool = false;
    /// Composite a surface layer of premultiplied colour `rgba` at ray distance `t`, behind
    /// everything received so far (the mesh's boundary: `render::context`); `Stop` when the
    /// accumulated opacity reached the early-termination opacity. Does nothing unless
    /// [`PixelIntegrator::ORDERS_LAYERS`].
    #[inline]
    fn layer(&mut self, t: f64, rgba: [f64; 4]) -> Flow {
        let _ = (t, rgba);
        Flow::Continue
    }
    /// The pixel.
    fn finish(self) -> PixelValue;
    /// Make a copy of an integrator built for another ray this one's (a batch driver
    /// clones one integrator per ray). Nothing to do for the schemes that do not depend on
    /// the ray; the shadowed DVR integrator keeps the ray to place its sample points.
    #[inline]
    fn for_ray(&mut self, ray: &Ray) {
        let _ = ray;
    }
}

/// Composite layer `rgba` at `t` into `acc` (front to back), recording the depth.
#[inline]
fn add_layer(
    acc: &mut super::Accum,
    depth: Option<&mut DepthProbe>,
    early_termination: f64,
    t: f64,
    rgba: [f64; 4],
) -> Flow {
    if let Some(d) = depth {
        d.surface(acc.transmittance, rgba[3], t);
    }
    acc.add([rgba[0], rgba[1], rgba[2]], 1.0 - rgba[3]);
    if acc.saturated(early_termination) {
        Flow::Stop
    } else {
        Flow::Continue
    }
}

const NAN: f64 = f64::NAN;

/// The pre-integrated and the shadowed DVR integrators keep the same state
/// (`acc`, `depth`, `early_termination()`): one implementation for all, with the items a
/// scheme adds (the shadowed one keeps its ray) in braces after its type.
macro_rules! dvr_pixel_integrator {
    ($($t:ty { $($extra:item)* }),*) => {$(
        impl PixelIntegrator for $t {
            const SKIPS_TRANSPARENT: bool = true;
            const ORDERS_LAYERS: bool = true;
            #[inline]
            fn layer(&mut self, t: f64, rgba: [f64; 4]) -> Flow {
                let et = self.early_termination();
                add_layer(&mut self.acc, self.depth.as_mut(), et, t, rgba)
            }
            fn finish(self) -> PixelValue {
                PixelValue {
                    rgba: self.acc.rgba(),
                    value: NAN,
                    depth: self.depth.map_or(NAN, |d| d.t),
                }
            }
            $($extra)*
        }
    )*};
}

dvr_pixel_integrator!(
    PreintDvr<'_> {},
    super::shadow::ShadowedDvr<'_> {
        #[inline]
        fn for_ray(&mut self, ray: &Ray) {
            self.set_ray(*ray);
        }
    }
);

/// The exact integrator: as [`dvr_pixel_integrator`]'s, with its open homogeneous run closed
/// before a layer and before the pixel is read.
impl PixelIntegrator for super::ExactDvr<'_> {
    const SKIPS_TRANSPARENT: bool = true;
    const ORDERS_LAYERS: bool = true;
    #[inline]
    fn layer(&mut self, t: f64, rgba: [f64; 4]) -> Flow {
        self.layer_behind(t, rgba)
    }
    fn finish(mut self) -> PixelValue {
        let _ = self.close_run();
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
    const ORDERS_LAYERS: bool = true;
    #[inline]
    fn layer(&mut self, t: f64, rgba: [f64; 4]) -> Flow {
        let et = self.early_termination();
        add_layer(&mut self.acc, None, et, t, rgba)
    }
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
    const ORDERS_LAYERS: bool = true;
    #[inline]
    fn layer(&mut self, t: f64, rgba: [f64; 4]) -> Flow {
        let et = self.inner.early_termination();
        let c = &mut self.inner;
        add_layer(&mut c.acc, c.depth.as_mut(), et, t, rgba)
    }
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
    /// Cells the exact and pre-integrated DVR integrators skip (transparent over their
    /// scalar range; `None`: none known).
    pub transparent: Option<&'a super::skip::TransparentCells>,
    /// The pre-integration table of `tf` for [`Compositing::DvrPreintegrated`] (the drivers
    /// build it per frame; `None` for the other schemes, and a setup without one integrates
    /// that scheme with the exact integrator).
    pub preintegration: Option<&'a PreintTable>,
    /// The boundary surface and slices drawn with the volume (applied per ray by the
    /// drivers; [`crate::context::Context::NONE`]: none).
    pub context: &'a crate::base::context::Context,
    /// Colours of the isosurfaces coloured by another field (`None`: their own colours).
    pub iso_colors: Option<&'a dyn super::iso::IsoColors>,
    /// Self-shadowing of exact front-to-back DVR ([`Compositing::Dvr`]: its integrator is
    /// then [`super::shadow::ShadowedDvr`]); `None`: none.
    pub shadows: Option<super::shadow::ShadowSetup<'a>>,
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

    /// The exact front-to-back integrator. It does not merge homogeneous runs
    /// ([`super::ExactDvr::merge_runs`]; measured in docs/performance.md, "homogeneity
    /// acceleration": it did not pay).
    pub fn dvr(&self, early_termination: f64) -> super::ExactDvr<'a> {
        let mut s = super::ExactDvr::new(self.tf, early_termination);
        s.depth = self.probe();
        s.transparent = self.transparent;
        s
    }

    /// The shadowed exact front-to-back integrator for `ray`.
    pub fn shadowed(
        &self,
        shadow: super::shadow::ShadowSetup<'a>,
        ray: Ray,
        early_termination: f64,
    ) -> super::shadow::ShadowedDvr<'a> {
        let mut s = super::shadow::ShadowedDvr::new(self.tf, early_termination, shadow, ray);
        s.depth = self.probe();
        s.transparent = self.transparent;
        s
    }

    /// The pre-integrated front-to-back integrator with `table`.
    pub fn preint(&self, table: &'a PreintTable, early_termination: f64) -> PreintDvr<'a> {
        let mut s = PreintDvr::new(self.tf, table, early_termination);
        s.depth = self.probe();
        s.transparent = self.transparent;
        s
    }

    /// The one dispatch from the scheme to its per-ray integrator: build the integrator of
    /// `self.compositing` for `ray` and hand it to `user` as its concrete type (see the
    /// module documentation). With [`Termination::Scene`] the integrator stops at the
    /// scheme's early-termination opacity, with [`Termination::Off`] never (a distributed
    /// fragment: what lies in front on other ranks is not known). The exact DVR integrator
    /// skips `self.transparent` and every integrator with a depth probe records the depth at
    /// `self.depth_threshold`: a driver that wants neither clears them in its copy of the
    /// setup.
    #[inline(always)]
    pub fn with_integrator<U: WithIntegrator>(
        &self,
        ray: &Ray,
        termination: Termination,
        user: U,
    ) -> U::Output {
        let et = |early_termination: f64| match termination {
            Termination::Scene => early_termination,
            Termination::Off => 1.0,
        };
        let tf = self.tf;
        match self.compositing {
            Compositing::Dvr { early_termination } => match self.shadows {
                Some(sh) => user.with(self.shadowed(sh, *ray, et(*early_termination))),
                None => user.with(self.dvr(et(*early_termination))),
            },
            Compositing::DvrBackToFront => user.with(BackToFront::new(tf)),
            Compositing::DvrPreintegrated {
                early_termination, ..
            } => match self.preintegration {
                Some(t) => user.with(self.preint(t, et(*early_termination))),
                None => user.with(self.dvr(et(*early_termination))),
            },
            Compositing::DvrRiemann {
                step,
                early_termination,
            } => user.with(RiemannDvr::new(tf, *step, et(*early_termination))),
            Compositing::Surfaces {
                volume,
                volume_shading,
                surface_shading,
                isosurfaces,
                early_termination,
            } => user.with(self.surfaces(
                *ray,
                *volume,
                volume_shading,
                surface_shading,
                isosurfaces,
                et(*early_termination),
            )),
            Compositing::Mip => user.with(Mapped {
                tf,
                inner: Mip::default(),
            }),
            Compositing::Average => user.with(Mapped {
                tf,
                inner: Average::default(),
            }),
            Compositing::Xray => user.with(Xray::new(tf)),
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
        inner.iso_colors = self.iso_colors;
        SurfacesPixel {
            inner,
            iso_value: !volume,
        }
    }
}

/// Whether the integrator [`PixelSetup::with_integrator`] builds applies the scheme's early
/// ray termination.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// Stop at the scheme's opacity (`early_termination`).
    Scene,
    /// Never stop early.
    Off,
}

/// A driver's use of the scheme's per-ray integrator: [`PixelSetup::with_integrator`] calls
/// [`WithIntegrator::with`] with the integrator it built, as its concrete type.
pub trait WithIntegrator {
    /// What the use returns.
    type Output;
    /// Use `integrator` (a fresh one, for one ray or, cloned, for each pass of one).
    fn with<P: PixelIntegrator + PassState + Clone>(self, integrator: P) -> Self::Output;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::transfer::OpacityModel;

    fn tf() -> TransferFunction {
        TransferFunction::from_points(
            &[[0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0, 1.0]],
            1.0,
            OpacityModel::Attenuation,
            "tf",
        )
        .unwrap_or_else(|e| panic!("{e}"))
    }

    fn modes(et: f64) -> Vec<(Compositing, &'static str)> {
        vec![
            (
                Compositing::Dvr {
                    early_termination: et,
                },
                std::any::type_name::<super::super::ExactDvr>(),
            ),
            (
                Compositing::DvrBackToFront,
                std::any::type_name::<BackToFront>(),
            ),
            (
                Compositing::DvrRiemann {
                    step: 0.25,
                    early_termination: et,
                },
                std::any::type_name::<RiemannDvr>(),
            ),
            (
                Compositing::DvrPreintegrated {
                    resolution: PreintResolution::default(),
                    early_termination: et,
                },
                std::any::type_name::<PreintDvr>(),
            ),
            (
                Compositing::Surfaces {
                    volume: true,
                    volume_shading: None,
                    surface_shading: Shading::default(),
                    isosurfaces: Vec::new(),
                    early_termination: et,
                },
                std::any::type_name::<SurfacesPixel>(),
            ),
            (Compositing::Mip, std::any::type_name::<Mapped<Mip>>()),
            (
                Compositing::Average,
                std::any::type_name::<Mapped<Average>>(),
            ),
            (Compositing::Xray, std::any::type_name::<Xray>()),
        ]
    }

    /// The integrator's type name, and the flow after one opaque segment.
    struct Probe(Segment);

    impl WithIntegrator for Probe {
        type Output = (&'static str, Flow);
        fn with<P: PixelIntegrator + PassState + Clone>(self, mut p: P) -> Self::Output {
            (std::any::type_name::<P>(), p.segment(&self.0))
        }
    }

    #[test]
    fn one_dispatch_gives_each_mode_its_integrator_and_termination() {
        let tf = tf();
        let clip = crate::base::clip::Clipping::default();
        let ray = Ray::new(glam::DVec3::ZERO, glam::DVec3::X);
        // Optical depth 50: opaque.
        let seg = Segment {
            t0: 0.0,
            t1: 50.0,
            s0: 1.0,
            s1: 1.0,
            cell: 0,
        };
        let built = PreintTable::build(&tf, PreintResolution::default(), "p").unwrap();
        for (c, name) in modes(0.5) {
            let table = matches!(c, Compositing::DvrPreintegrated { .. }).then_some(&built);
            let setup = PixelSetup {
                compositing: &c,
                tf: &tf,
                grads: None,
                max_grad: 0.0,
                depth_threshold: None,
                clip: &clip,
                samples_per_pixel: 1,
                pixel_filter: Default::default(),
                transparent: None,
                preintegration: table,
                context: &crate::base::context::Context::NONE,
                iso_colors: None,
                shadows: None,
            };
            for termination in [Termination::Scene, Termination::Off] {
                let (ty, flow) = setup.with_integrator(&ray, termination, Probe(seg));
                assert_eq!(ty, name, "{c:?}");
                let stops = termination == Termination::Scene && c.early_termination() < 1.0;
                assert_eq!(flow == Flow::Stop, stops, "{c:?} {termination:?}");
            }
        }
    }
}
