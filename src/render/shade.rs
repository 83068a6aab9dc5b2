//! Shading one ray: the seam every image driver uses (the tile loop, and any other sampler:
//! adaptive refinement, image bands of a distributed render, sub-pixel jitter).

use super::occlusion::{composite_behind, Occluders};
use crate::base::camera::Camera;
use crate::base::ray::Ray;
use crate::integrate::average::{Average, Xray};
use crate::integrate::back_to_front::BackToFront;
use crate::integrate::compositing::{Compositing, Mapped, PixelIntegrator, PixelSetup, PixelValue};
use crate::integrate::mip::Mip;
use crate::integrate::{Flow, RiemannDvr, Segment, SegmentSink};
use crate::traverse::{RaySource, TraceStats};

/// What a ray met, beyond its pixel: what an image sampler compares between neighbouring
/// rays to find silhouettes, holes and depth jumps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayProbe {
    /// The first cell the integrator received a segment in (`u32::MAX`: none; integrators
    /// that skip transparent ranges see the first cell of non-zero extinction).
    pub first_cell: u32,
    /// Ray distance where that segment starts (NaN: none).
    pub first_t: f64,
    /// Passes through the mesh (entries, whether or not anything visible was met: the
    /// ray source's count).
    pub passes: u32,
    /// The occluder that ended the ray ([`super::Occlusion::id`]; `u32::MAX`: none).
    pub occluder: u32,
}

impl Default for RayProbe {
    fn default() -> Self {
        RayProbe {
            first_cell: u32::MAX,
            first_t: f64::NAN,
            passes: 0,
            occluder: u32::MAX,
        }
    }
}

impl RayProbe {
    /// Whether the ray entered the mesh (within its far limit).
    pub fn hit(&self) -> bool {
        self.passes > 0
    }
}

/// A per-ray integrator that also fills a [`RayProbe`].
struct Probed<'p, P> {
    inner: P,
    probe: &'p mut RayProbe,
}

impl<P: PixelIntegrator> SegmentSink for Probed<'_, P> {
    #[inline(always)]
    fn segment(&mut self, seg: &Segment) -> Flow {
        if self.probe.first_cell == u32::MAX {
            self.probe.first_cell = seg.cell;
            self.probe.first_t = seg.t0;
        }
        self.inner.segment(seg)
    }
    #[inline]
    fn pass_end(&mut self) {
        self.inner.pass_end()
    }
}

impl<P: PixelIntegrator> PixelIntegrator for Probed<'_, P> {
    const SKIPS_TRANSPARENT: bool = P::SKIPS_TRANSPARENT;
    fn finish(self) -> PixelValue {
        self.inner.finish()
    }
}

/// Shade the ray through the centre of pixel (`row`, `col`) of `camera`: the first occluder
/// limits the ray, the volume in front is shaded by [`shade_ray`], the occluder's colour is
/// composited behind it, and where the volume's opacity never reached the depth threshold
/// the depth is the occluder's distance. `probe`, when given, records what the ray met.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn shade_pixel<Src: RaySource>(
    src: &Src,
    camera: &Camera,
    setup: &PixelSetup,
    occluders: &Occluders,
    row: u32,
    col: u32,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
    probe: Option<&mut RayProbe>,
) -> PixelValue {
    let mut ray = camera.ray(row, col);
    let hit = if occluders.is_empty() {
        None
    } else {
        occluders.first_hit(&ray, row, col)
    };
    if let Some(h) = hit {
        ray = ray.with_t_max(h.t);
    }
    let mut p = match probe {
        Some(pr) => {
            *pr = RayProbe::default();
            if let Some(h) = hit {
                pr.occluder = h.id;
            }
            shade_ray_impl::<Src, true>(src, &ray, setup, scratch, stats, pr)
        }
        None => {
            shade_ray_impl::<Src, false>(src, &ray, setup, scratch, stats, &mut RayProbe::default())
        }
    };
    if let Some(h) = hit {
        p.rgba = composite_behind(p.rgba, h.rgba);
        if setup.depth_threshold.is_some() && p.depth.is_nan() {
            p.depth = h.t;
        }
    }
    p
}

/// Trace `ray` through `src` into the per-ray integrator `setup` describes, and finish the
/// pixel. Static dispatch: one monomorphised trace per scheme.
#[inline]
pub fn shade_ray<Src: RaySource>(
    src: &Src,
    ray: &Ray,
    setup: &PixelSetup,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
) -> PixelValue {
    shade_ray_impl::<Src, false>(src, ray, setup, scratch, stats, &mut RayProbe::default())
}

/// [`shade_ray`], also filling `probe` when `PROBE` (a separate monomorphisation, so the
/// plain path pays nothing).
#[inline]
fn shade_ray_impl<Src: RaySource, const PROBE: bool>(
    src: &Src,
    ray: &Ray,
    setup: &PixelSetup,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
    probe: &mut RayProbe,
) -> PixelValue {
    #[inline(always)]
    fn run<Src: RaySource, P: PixelIntegrator, const PROBE: bool>(
        src: &Src,
        ray: &Ray,
        mut p: P,
        scratch: &mut Src::Scratch,
        stats: &mut TraceStats,
        probe: &mut RayProbe,
    ) -> PixelValue {
        if PROBE {
            let passes = stats.passes;
            let mut w = Probed { inner: p, probe };
            src.trace_ray(ray, &mut w, scratch, stats);
            w.probe.passes = (stats.passes - passes).min(u32::MAX as u64) as u32;
            w.finish()
        } else {
            src.trace_ray(ray, &mut p, scratch, stats);
            p.finish()
        }
    }
    let tf = setup.tf;
    match setup.compositing {
        Compositing::Dvr { early_termination } => run::<Src, _, PROBE>(
            src,
            ray,
            setup.dvr(*early_termination),
            scratch,
            stats,
            probe,
        ),
        Compositing::DvrBackToFront => {
            run::<Src, _, PROBE>(src, ray, BackToFront::new(tf), scratch, stats, probe)
        }
        Compositing::DvrRiemann {
            step,
            early_termination,
        } => run::<Src, _, PROBE>(
            src,
            ray,
            RiemannDvr::new(tf, *step, *early_termination),
            scratch,
            stats,
            probe,
        ),
        Compositing::Surfaces {
            volume,
            volume_shading,
            surface_shading,
            isosurfaces,
            early_termination,
        } => {
            let p = setup.surfaces(
                *ray,
                *volume,
                volume_shading,
                surface_shading,
                isosurfaces,
                *early_termination,
            );
            run::<Src, _, PROBE>(src, ray, p, scratch, stats, probe)
        }
        Compositing::Mip => {
            let p = Mapped {
                tf,
                inner: Mip::default(),
            };
            run::<Src, _, PROBE>(src, ray, p, scratch, stats, probe)
        }
        Compositing::Average => {
            let p = Mapped {
                tf,
                inner: Average::default(),
            };
            run::<Src, _, PROBE>(src, ray, p, scratch, stats, probe)
        }
        Compositing::Xray => run::<Src, _, PROBE>(src, ray, Xray::new(tf), scratch, stats, probe),
    }
}
