//! Shading one ray: the seam every image driver uses (the tile loop, and any other sampler:
//! adaptive refinement, image bands of a distributed render, sub-pixel jitter).

use super::context::{ContextPlan, WithContext};
use super::occlusion::{composite_behind, Occluders, Occlusion};
use crate::base::camera::Camera;
use crate::base::ray::Ray;
use crate::integrate::compositing::{
    PixelIntegrator, PixelSetup, PixelValue, Termination, WithIntegrator,
};
use crate::integrate::pass::PassState;
use crate::integrate::{Flow, Segment, SegmentSink};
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
        // One per pass: the count of a batch's rays ([`shade_batch_probed`]); a ray traced
        // alone has it set from the source's counter afterwards.
        self.probe.passes = self.probe.passes.saturating_add(1);
        self.inner.pass_end()
    }
}

impl<P: PixelIntegrator> PixelIntegrator for Probed<'_, P> {
    const SKIPS_TRANSPARENT: bool = P::SKIPS_TRANSPARENT;
    const ORDERS_LAYERS: bool = P::ORDERS_LAYERS;
    #[inline]
    fn layer(&mut self, t: f64, rgba: [f64; 4]) -> Flow {
        self.inner.layer(t, rgba)
    }
    fn finish(self) -> PixelValue {
        self.inner.finish()
    }
}

/// Shade pixel (`row`, `col`) of `camera`: one ray through its centre, or, with
/// `setup.samples_per_pixel` = m² > 1, m × m stratified rays (one at a fixed pseudo-random
/// place in each of m × m equal cells of the pixel, the same for every render) averaged with
/// equal weights (a box filter; with `setup.pixel_filter` tent, the same positions warped
/// onto the tent over the pixel and its neighbours, [`sub_pixel_filtered`]): premultiplied
/// colour averaged, the mode's value averaged over the rays that have one (NaN if none), the
/// depth the nearest. Each ray is shaded by [`shade_sample`]. `probe`, when given, records
/// what the first ray met.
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
    let n = setup.samples_per_pixel.max(1);
    if n == 1 {
        let at = SubPixel { x: 0.5, y: 0.5 };
        return shade_sample(
            src, camera, setup, occluders, row, col, at, scratch, stats, probe,
        );
    }
    let m = (n as f64).sqrt().round() as u32;
    let filter = setup.pixel_filter;
    let mut probe = probe;
    let mut rgba = [0.0f64; 4];
    let (mut value_sum, mut values) = (0.0f64, 0u32);
    let mut depth = f64::NAN;
    for k in 0..m * m {
        let at = sub_pixel_filtered(row, col, m, k, filter);
        let pr = if k == 0 { probe.as_deref_mut() } else { None };
        let p = shade_sample(
            src, camera, setup, occluders, row, col, at, scratch, stats, pr,
        );
        for (a, b) in rgba.iter_mut().zip(p.rgba) {
            *a += b;
        }
        if !p.value.is_nan() {
            value_sum += p.value;
            values += 1;
        }
        // The nearest depth (`f64::min` ignores a NaN: none yet, or none from this ray).
        depth = depth.min(p.depth);
    }
    let w = 1.0 / (m * m) as f64;
    PixelValue {
        rgba: rgba.map(|x| x * w),
        value: if values > 0 {
            value_sum / values as f64
        } else {
            f64::NAN
        },
        depth,
    }
}

/// A position inside a pixel: `x` from its left edge, `y` from its top edge, both in
/// `[0, 1)` (the centre is `(0.5, 0.5)`); the tent filter's positions reach from −½ to
/// 3⁄2 ([`sub_pixel_filtered`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubPixel {
    /// From the left edge, in pixels.
    pub x: f64,
    /// From the top edge, in pixels.
    pub y: f64,
}

/// Where ray `k` (`0 ≤ k < m²`) of pixel (`row`, `col`) goes when a pixel takes m × m
/// rays: cell (`k mod m`, `k div m`) of an m × m division of the pixel, at a fixed
/// pseudo-random place inside it (a hash of row, column and `k`: every render the same).
pub fn sub_pixel(row: u32, col: u32, m: u32, k: u32) -> SubPixel {
    let (i, j) = (k % m, k / m);
    let h = sub_pixel_hash(row, col, k);
    SubPixel {
        x: (i as f64 + ((h & 0xffff) as f64 + 0.5) / 65536.0) / m as f64,
        y: (j as f64 + ((h >> 16) as f64 + 0.5) / 65536.0) / m as f64,
    }
}

/// [`sub_pixel`] for `filter`: the box's position itself, or for the tent each coordinate
/// `u` moved to `½ + w(u)` with `w(u) = √(2u) − 1` below ½ and `1 − √(2 − 2u)` from ½ (the
/// inverse of the tent's distribution on [−1, 1]): positions in `[−½, 3⁄2)`, reaching
/// half-way into the neighbouring pixels' areas and beyond, with density `(1 − |x|)(1 − |y|)`
/// about the centre. The cells stay stratified (each maps to its own part of the tent).
pub fn sub_pixel_filtered(
    row: u32,
    col: u32,
    m: u32,
    k: u32,
    filter: crate::base::camera::PixelFilter,
) -> SubPixel {
    let at = sub_pixel(row, col, m, k);
    match filter {
        crate::base::camera::PixelFilter::Box => at,
        crate::base::camera::PixelFilter::Tent => SubPixel {
            x: 0.5 + tent_warp(at.x),
            y: 0.5 + tent_warp(at.y),
        },
    }
}

/// The inverse distribution function of the tent `1 − |x|` on [−1, 1] at `u ∈ [0, 1)`.
#[inline]
fn tent_warp(u: f64) -> f64 {
    if u < 0.5 {
        (2.0 * u).sqrt() - 1.0
    } else {
        1.0 - (2.0 - 2.0 * u).sqrt()
    }
}

/// 32 well-mixed bits for sub-sample `k` of pixel (`row`, `col`) (a fixed hash: renders
/// are reproducible).
#[inline]
fn sub_pixel_hash(row: u32, col: u32, k: u32) -> u32 {
    let mut x = (row as u64) << 40 ^ (col as u64) << 16 ^ k as u64;
    x ^= x >> 33;
    x = x.wrapping_mul(0xff51_afd7_ed55_8ccd);
    x ^= x >> 33;
    x = x.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    x ^= x >> 33;
    x as u32
}

/// Shade the ray through `at` in pixel (`row`, `col`) of `camera`: the clipping keeps one
/// range of it, the first occluder limits it, the volume in front is shaded by
/// [`shade_ray`], the cap or the occluder's colour is composited behind it, and where the
/// volume's opacity never reached the depth threshold the depth is theirs. `probe`, when
/// given, records what the ray met.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn shade_sample<Src: RaySource>(
    src: &Src,
    camera: &Camera,
    setup: &PixelSetup,
    occluders: &Occluders,
    row: u32,
    col: u32,
    at: SubPixel,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
    probe: Option<&mut RayProbe>,
) -> PixelValue {
    let mut own_probe = RayProbe::default();
    let probing = probe.is_some();
    let probe = match probe {
        Some(p) => {
            *p = RayProbe::default();
            p
        }
        None => &mut own_probe,
    };
    let (ray, clip, hit) = match plan_ray(camera, setup, occluders, row, col, at) {
        RayPlan::Removed => return empty_pixel(setup, stats, probe),
        RayPlan::Hidden(h) => {
            probe.occluder = h.id;
            let mut p = empty_pixel(setup, stats, probe);
            p.rgba = composite_behind(p.rgba, h.rgba);
            // An outline line in front of (or outside) the kept region: its distance.
            if h.id == Occlusion::OUTLINE && setup.depth_threshold.is_some() && p.depth.is_nan() {
                p.depth = h.t;
            }
            return p;
        }
        RayPlan::Trace(t) => {
            if let Some(h) = t.hit {
                probe.occluder = h.id;
            }
            (t.ray, t.clip, t.hit)
        }
    };
    let context = ContextPlan::new(
        setup.context,
        setup.compositing,
        setup.tf,
        setup.depth_threshold.is_some(),
        camera,
        src,
        &ray,
        clip.t_min,
    );
    let mut extras = Extras {
        probe,
        clip,
        context,
    };
    let clipped = extras.clip.t_min > 0.0;
    let mut p = match (probing, clipped) {
        (true, true) => {
            shade_ray_impl::<Src, true, true>(src, &ray, setup, scratch, stats, &mut extras)
        }
        (true, false) => {
            shade_ray_impl::<Src, true, false>(src, &ray, setup, scratch, stats, &mut extras)
        }
        (false, true) => {
            shade_ray_impl::<Src, false, true>(src, &ray, setup, scratch, stats, &mut extras)
        }
        (false, false) => {
            shade_ray_impl::<Src, false, false>(src, &ray, setup, scratch, stats, &mut extras)
        }
    };
    if let Some(s) = extras.clip.cap_scalar {
        // The cut face, opaque, in the transfer function's colour of the field there.
        let (rgb, _) = setup.tf.color_opacity(s);
        p.rgba = composite_behind(p.rgba, [rgb[0], rgb[1], rgb[2], 1.0]);
        if setup.depth_threshold.is_some() && p.depth.is_nan() {
            p.depth = extras.clip.t_min;
        }
        extras.probe.occluder = Occlusion::CAP;
        return p;
    }
    if let Some(h) = hit {
        p.rgba = composite_behind(p.rgba, h.rgba);
        if setup.depth_threshold.is_some() && p.depth.is_nan() {
            p.depth = h.t;
        }
    }
    p
}

/// What the clipping and the occluders leave of one ray before it is traced.
pub(crate) enum RayPlan {
    /// The clipping removed the whole ray: nothing shows.
    Removed,
    /// An occluder (a depth input, an outline line) in front of the kept range, or an
    /// outline line on a ray the clipping removed, hides the volume.
    Hidden(Occlusion),
    /// Trace the ray.
    Trace(TracePlan),
}

/// A ray to trace: its far limit at the kept range's end or the first occluder.
pub(crate) struct TracePlan {
    /// The ray through the sample, `t_max` set.
    pub ray: Ray,
    /// Where the kept range starts (segments before it are dropped) and whether a cap is
    /// looked for there.
    pub clip: ClipStart,
    /// The occluder that ends the ray, to be composited behind the volume.
    pub hit: Option<Occlusion>,
}

/// The ray through `at` in pixel (`row`, `col`), cut to the clipping's kept range and
/// limited at the first occluder in it: the one place where both are applied, for every
/// driver (pixels and distributed fragments).
#[inline]
pub(crate) fn plan_ray(
    camera: &Camera,
    setup: &PixelSetup,
    occluders: &Occluders,
    row: u32,
    col: u32,
    at: SubPixel,
) -> RayPlan {
    let mut ray = camera.ray_at(row, col, at.x, at.y);
    // The outline is not clipped: its lines show wherever the volume in front lets them.
    let line = occluders.outline_hit(&ray, col as f64 + at.x, row as f64 + at.y);
    // Clipping: the ray keeps one range [t0, t1] (the kept region is convex).
    let mut clip = ClipStart::NONE;
    if !setup.clip.is_empty() {
        match setup.clip.kept(&ray) {
            None => return line.map_or(RayPlan::Removed, RayPlan::Hidden),
            Some(k) => {
                ray.t_max = k.t1;
                clip.t_min = k.t0;
                clip.cap = setup.clip.cap && k.cut;
            }
        }
    }
    let mut hit = if occluders.is_empty() {
        None
    } else {
        occluders.first_hit_from(&ray, row, col, clip.t_min)
    };
    if let Some(l) = line {
        if hit.is_none_or(|h| l.t < h.t) {
            hit = Some(l);
        }
    }
    if let Some(h) = hit {
        if h.t <= clip.t_min {
            // A depth input or a line in front of the kept region: nothing of the volume
            // shows.
            return RayPlan::Hidden(h);
        }
        // An occluder beyond the clipped far end (the outline, a depth input) shows
        // through the kept part alone.
        ray = ray.with_t_max(h.t.min(ray.t_max));
    }
    RayPlan::Trace(TracePlan { ray, clip, hit })
}

/// A ray source with nothing in it: a ray that the clipping removed entirely.
struct NoVolume;

impl RaySource for NoVolume {
    type Scratch = ();
    fn trace_ray<S: SegmentSink>(&self, _: &Ray, _: &mut S, _: &mut (), _: &mut TraceStats) {}
}

/// The pixel of a ray that meets nothing (the scheme's empty value), counted as a ray.
fn empty_pixel(setup: &PixelSetup, stats: &mut TraceStats, probe: &mut RayProbe) -> PixelValue {
    stats.rays += 1;
    let mut extras = Extras {
        probe,
        clip: ClipStart::NONE,
        context: None,
    };
    let ray = Ray::new(glam::DVec3::ZERO, glam::DVec3::X);
    shade_ray_impl::<NoVolume, false, false>(&NoVolume, &ray, setup, &mut (), stats, &mut extras)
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
    let mut probe = RayProbe::default();
    let mut extras = Extras {
        probe: &mut probe,
        clip: ClipStart::NONE,
        context: None,
    };
    shade_ray_impl::<Src, false, false>(src, ray, setup, scratch, stats, &mut extras)
}

/// Whether [`shade_batch`] shades pixel centres of `camera` as [`shade_pixel`] does: one
/// ray per pixel, no occluder, outline, clipping or context (the surfaces compositor,
/// whose integrator depends on the ray, is built per ray there; the others are given their
/// ray by [`PixelIntegrator::for_ray`]).
pub(crate) fn batch_applies(setup: &PixelSetup, occluders: &Occluders) -> bool {
    setup.samples_per_pixel <= 1
        && occluders.is_empty()
        && occluders.outline().is_none()
        && setup.clip.is_empty()
        && setup.context.is_empty()
}

/// Shade `rays` (pixel centres of tile `tile`, when [`batch_applies`]) with one integrator
/// each, traced together ([`RaySource::trace_tile`]: the tet walker's SIMD lanes, or the
/// frame's record of its walks under `plan`), into `out` (cleared first): the same values
/// [`shade_pixel`] gives ray by ray, bit for bit.
#[allow(clippy::too_many_arguments)]
pub(crate) fn shade_batch<Src: RaySource>(
    src: &Src,
    plan: &crate::traverse::WalkPlan,
    tile: usize,
    rays: &[Ray],
    setup: &PixelSetup,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
    out: &mut Vec<PixelValue>,
) {
    out.clear();
    let Some(first) = rays.first() else {
        return;
    };
    if is_surfaces(setup) {
        // The surfaces compositor depends on its ray: one built per ray.
        let mut sinks: Vec<_> = rays.iter().filter_map(|r| surfaces_for(setup, r)).collect();
        src.trace_tile(plan, tile, rays, &mut sinks, scratch, stats);
        out.extend(sinks.into_iter().map(|s| s.finish()));
        return;
    }
    setup.with_integrator(
        first,
        Termination::Scene,
        ShadeBatch {
            src,
            plan,
            tile,
            rays,
            scratch,
            stats,
            out,
        },
    )
}

/// The rays of a batch traced into copies of the scheme's integrator, each made its ray's
/// ([`PixelIntegrator::for_ray`]).
struct ShadeBatch<'r, Src: RaySource> {
    src: &'r Src,
    /// The frame's use of the walk cache, and the tile's index.
    plan: &'r crate::traverse::WalkPlan,
    tile: usize,
    rays: &'r [Ray],
    scratch: &'r mut Src::Scratch,
    stats: &'r mut TraceStats,
    out: &'r mut Vec<PixelValue>,
}

impl<Src: RaySource> WithIntegrator for ShadeBatch<'_, Src> {
    type Output = ();

    #[inline(always)]
    fn with<P: PixelIntegrator + PassState + Clone>(self, p: P) {
        let mut sinks: Vec<P> = self
            .rays
            .iter()
            .map(|r| {
                let mut q = p.clone();
                q.for_ray(r);
                q
            })
            .collect();
        self.src.trace_tile(
            self.plan,
            self.tile,
            self.rays,
            &mut sinks,
            self.scratch,
            self.stats,
        );
        self.out.extend(sinks.into_iter().map(|s| s.finish()));
    }
}

/// Whether the scheme is the surfaces compositor, whose integrator depends on its ray.
fn is_surfaces(setup: &PixelSetup) -> bool {
    matches!(
        setup.compositing,
        crate::integrate::Compositing::Surfaces { .. }
    )
}

/// The surfaces compositor's integrator for `ray`, as `PixelSetup::with_integrator` builds
/// it (`None`: the scheme is another).
fn surfaces_for<'a>(
    setup: &PixelSetup<'a>,
    ray: &Ray,
) -> Option<crate::integrate::compositing::SurfacesPixel<'a>> {
    match setup.compositing {
        crate::integrate::Compositing::Surfaces {
            volume,
            volume_shading,
            surface_shading,
            isosurfaces,
            early_termination,
        } => Some(setup.surfaces(
            *ray,
            *volume,
            volume_shading,
            surface_shading,
            isosurfaces,
            *early_termination,
        )),
        _ => None,
    }
}

/// [`shade_batch`] for rays anywhere in the image (an image sampler's scattered pixel
/// centres; the caller checks [`batch_applies`]), each ray's [`RayProbe`] filled: `out` and
/// `probes` (both cleared first) get, in the rays' order, the values and probes
/// [`shade_pixel`] gives ray by ray, bit for bit.
pub(crate) fn shade_batch_probed<Src: RaySource>(
    src: &Src,
    rays: &[Ray],
    setup: &PixelSetup,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
    out: &mut Vec<PixelValue>,
    probes: &mut Vec<RayProbe>,
) {
    out.clear();
    probes.clear();
    let Some(first) = rays.first() else {
        return;
    };
    probes.resize(rays.len(), RayProbe::default());
    if is_surfaces(setup) {
        let mut sinks: Vec<_> = rays
            .iter()
            .zip(probes.iter_mut())
            .filter_map(|(r, probe)| {
                Some(Probed {
                    inner: surfaces_for(setup, r)?,
                    probe,
                })
            })
            .collect();
        src.trace_batch(rays, &mut sinks, scratch, stats);
        out.extend(sinks.into_iter().map(|s| s.finish()));
        return;
    }
    setup.with_integrator(
        first,
        Termination::Scene,
        ShadeBatchProbed {
            src,
            rays,
            scratch,
            stats,
            out,
            probes,
        },
    );
}

/// [`ShadeBatch`] with each ray's integrator wrapped in its [`Probed`].
struct ShadeBatchProbed<'r, Src: RaySource> {
    src: &'r Src,
    rays: &'r [Ray],
    scratch: &'r mut Src::Scratch,
    stats: &'r mut TraceStats,
    out: &'r mut Vec<PixelValue>,
    probes: &'r mut [RayProbe],
}

impl<Src: RaySource> WithIntegrator for ShadeBatchProbed<'_, Src> {
    type Output = ();

    #[inline(always)]
    fn with<P: PixelIntegrator + PassState + Clone>(self, p: P) {
        let mut sinks: Vec<Probed<P>> = self
            .rays
            .iter()
            .zip(self.probes.iter_mut())
            .map(|(r, probe)| {
                let mut q = p.clone();
                q.for_ray(r);
                Probed { inner: q, probe }
            })
            .collect();
        self.src
            .trace_batch(self.rays, &mut sinks, self.scratch, self.stats);
        self.out.extend(sinks.into_iter().map(|s| s.finish()));
    }
}

/// The per-ray state a driver adds to the integrator: the probe (filled when `PROBE`) and
/// the clipped start of the ray (used when `CLIP`).
struct Extras<'p> {
    probe: &'p mut RayProbe,
    clip: ClipStart,
    /// The ray's boundary layers and slices (`None`: no context, the plain path).
    context: Option<ContextPlan<'p>>,
}

/// Where a clipped ray starts, and the cap found there.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ClipStart {
    /// Segments before this distance are dropped, the one across it is cut there.
    pub(crate) t_min: f64,
    /// Look for a cap at `t_min` (it is on a cut).
    pub(crate) cap: bool,
    /// The field's value at `t_min` when the cut is inside the mesh and `cap` is set (the
    /// ray then ended there).
    pub(crate) cap_scalar: Option<f64>,
    /// A segment past `t_min` was seen.
    pub(crate) started: bool,
}

impl ClipStart {
    pub(crate) const NONE: ClipStart = ClipStart {
        t_min: 0.0,
        cap: false,
        cap_scalar: None,
        started: false,
    };
}

/// A per-ray integrator that sees only the part of the ray from `t_min` on (a clip plane
/// or crop box in front), and finds the cap.
pub(crate) struct Clipped<'c, P> {
    pub(crate) inner: P,
    pub(crate) state: &'c mut ClipStart,
}

impl<P: SegmentSink> SegmentSink for Clipped<'_, P> {
    #[inline(always)]
    fn segment(&mut self, seg: &Segment) -> Flow {
        let t_min = self.state.t_min;
        if seg.t1 <= t_min {
            return Flow::Continue;
        }
        if !self.state.started {
            self.state.started = true;
            if self.state.cap && seg.t0 <= t_min {
                self.state.cap_scalar = Some(seg.scalar_at(t_min));
                return Flow::Stop;
            }
        }
        if seg.t0 < t_min {
            let cut = Segment {
                t0: t_min,
                s0: seg.scalar_at(t_min),
                ..*seg
            };
            return self.inner.segment(&cut);
        }
        self.inner.segment(seg)
    }
    #[inline]
    fn pass_end(&mut self) {
        self.inner.pass_end()
    }
}

/// Trace `ray` into `sink` (the scheme's integrator, clipped and probed as the driver asks)
/// with the ray's context around it ([`WithContext`]), and finish the pixel: a separate
/// path, so that rays without context pay nothing for it.
#[inline(never)]
fn trace_in_context<Src: RaySource, P: PixelIntegrator>(
    src: &Src,
    ray: &Ray,
    sink: P,
    plan: ContextPlan<'_>,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
) -> PixelValue {
    let mut w = WithContext::new(sink, plan);
    src.trace_ray(ray, &mut w, scratch, stats);
    w.finish()
}

impl<P: PixelIntegrator> PixelIntegrator for Clipped<'_, P> {
    const SKIPS_TRANSPARENT: bool = P::SKIPS_TRANSPARENT;
    const ORDERS_LAYERS: bool = P::ORDERS_LAYERS;
    #[inline]
    fn layer(&mut self, t: f64, rgba: [f64; 4]) -> Flow {
        self.inner.layer(t, rgba)
    }
    fn finish(self) -> PixelValue {
        self.inner.finish()
    }
}

/// [`shade_ray`], also filling the probe when `PROBE` and clipping the ray's start when
/// `CLIP` (separate monomorphisations, so the plain path pays nothing). The integrator is the
/// scheme's, from the one dispatch ([`PixelSetup::with_integrator`]).
#[inline]
fn shade_ray_impl<Src: RaySource, const PROBE: bool, const CLIP: bool>(
    src: &Src,
    ray: &Ray,
    setup: &PixelSetup,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
    extras: &mut Extras,
) -> PixelValue {
    setup.with_integrator(
        ray,
        Termination::Scene,
        ShadeRay::<Src, PROBE, CLIP> {
            src,
            ray,
            scratch,
            stats,
            extras,
        },
    )
}

/// One ray traced into the scheme's integrator and its pixel finished: the use of the
/// dispatch by the image drivers.
struct ShadeRay<'r, 'x, 'p, Src: RaySource, const PROBE: bool, const CLIP: bool> {
    src: &'r Src,
    ray: &'r Ray,
    scratch: &'r mut Src::Scratch,
    stats: &'r mut TraceStats,
    extras: &'x mut Extras<'p>,
}

impl<Src: RaySource, const PROBE: bool, const CLIP: bool> WithIntegrator
    for ShadeRay<'_, '_, '_, Src, PROBE, CLIP>
{
    type Output = PixelValue;

    #[inline(always)]
    fn with<P: PixelIntegrator + PassState + Clone>(self, mut p: P) -> PixelValue {
        let ShadeRay {
            src,
            ray,
            scratch,
            stats,
            extras,
        } = self;
        let passes = stats.passes;
        let context = extras.context.take();
        let v = match (PROBE, CLIP) {
            (false, false) => {
                if let Some(plan) = context {
                    return trace_in_context(src, ray, p, plan, scratch, stats);
                }
                src.trace_ray(ray, &mut p, scratch, stats);
                p.finish()
            }
            (true, false) => {
                let mut w = Probed {
                    inner: p,
                    probe: extras.probe,
                };
                if let Some(plan) = context {
                    let v = trace_in_context(src, ray, w, plan, scratch, stats);
                    extras.probe.passes = (stats.passes - passes).min(u32::MAX as u64) as u32;
                    return v;
                }
                src.trace_ray(ray, &mut w, scratch, stats);
                w.finish()
            }
            (false, true) => {
                let mut c = Clipped {
                    inner: p,
                    state: &mut extras.clip,
                };
                if let Some(plan) = context {
                    return trace_in_context(src, ray, c, plan, scratch, stats);
                }
                src.trace_ray(ray, &mut c, scratch, stats);
                c.inner.finish()
            }
            (true, true) => {
                let mut c = Clipped {
                    inner: Probed {
                        inner: p,
                        probe: extras.probe,
                    },
                    state: &mut extras.clip,
                };
                if let Some(plan) = context {
                    let v = trace_in_context(src, ray, c, plan, scratch, stats);
                    extras.probe.passes = (stats.passes - passes).min(u32::MAX as u64) as u32;
                    return v;
                }
                src.trace_ray(ray, &mut c, scratch, stats);
                c.inner.finish()
            }
        };
        if PROBE {
            extras.probe.passes = (stats.passes - passes).min(u32::MAX as u64) as u32;
        }
        v
    }
}
