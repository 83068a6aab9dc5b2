//! Fragments: what one rank knows of a ray. Each pass of the ray through the rank's part of
//! the mesh is integrated on its own into a [`Fragment`] (`[t_in, t_out]` and the scheme's
//! state of that interval). The schemes' integrals over disjoint intervals compose exactly:
//! premultiplied colour and transmittance by "over" in `t` order, MIP by max, average by the
//! sums of `∫s dt` and `∫dt`, X-ray by the sum of optical depths, the first isosurface hit by
//! the smallest distance ([`super::compose`]).
//!
//! The producer is the renderer's own per-ray seam: the ray is planned by the same code as a
//! pixel's (clipping, occluders: `render::shade::plan_ray`), the walk is the same, and the
//! integrator is the scheme's from the same dispatch
//! ([`PixelSetup::with_integrator`]): each pass gets a fresh copy of it, early termination
//! off (what lies in front on other ranks is not known here). A pass's state is the
//! integrator's [`Payload`] ([`PassState`], in `integrate::pass`).

pub use crate::integrate::pass::{PassState, Payload};

use crate::base::transfer::TransferFunction;
use crate::integrate::compositing::{PixelIntegrator, PixelSetup, Termination, WithIntegrator};
use crate::integrate::{Flow, Segment, SegmentSink};
use crate::render::occlusion::Occluders;
use crate::render::shade::{plan_ray, ClipStart, Clipped, RayPlan};
use crate::render::SubPixel;
use crate::traverse::{RaySource, TraceStats};

/// One pass of a ray through one rank's cells, integrated; or the opaque end of the ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fragment {
    /// Ray distance where the pass starts (world units from the ray origin).
    pub t_in: f64,
    /// Ray distance where it ends (`≥ t_in`).
    pub t_out: f64,
    /// The scheme's state of the pass.
    pub payload: Payload,
}

/// Numbers per fragment on the wire ([`Fragment::to_words`]): 8 × 8 bytes.
pub const WIRE_WORDS: usize = 8;

impl Fragment {
    /// The fragment as [`WIRE_WORDS`] numbers: `t_in, t_out, kind, p0 … p4` with kind 0
    /// colour `[r, g, b, T, first_hit]`, 1 max `[max, finite]`, 2 mean `[integral, length,
    /// first]`, 3 optical depth `[depth]`, 4 end `[r, g, b, a]`.
    pub fn to_words(&self, out: &mut Vec<f64>) {
        let (kind, p) = match self.payload {
            Payload::Colour {
                rgb,
                transmittance,
                first_hit,
            } => (0.0, [rgb[0], rgb[1], rgb[2], transmittance, first_hit]),
            Payload::Max { max, finite } => (1.0, [max, finite as u8 as f64, 0.0, 0.0, 0.0]),
            Payload::Mean {
                integral,
                length,
                first,
            } => (2.0, [integral, length, first, 0.0, 0.0]),
            Payload::OpticalDepth { depth } => (3.0, [depth, 0.0, 0.0, 0.0, 0.0]),
            Payload::End { rgba } => (4.0, [rgba[0], rgba[1], rgba[2], rgba[3], 0.0]),
        };
        out.extend_from_slice(&[self.t_in, self.t_out, kind]);
        out.extend_from_slice(&p);
    }

    /// The fragment [`Fragment::to_words`] wrote (`None`: not one: an unknown kind).
    pub fn from_words(w: &[f64; WIRE_WORDS]) -> Option<Fragment> {
        let p = &w[3..];
        let payload = match w[2] as i64 {
            0 => Payload::Colour {
                rgb: [p[0], p[1], p[2]],
                transmittance: p[3],
                first_hit: p[4],
            },
            1 => Payload::Max {
                max: p[0],
                finite: p[1] != 0.0,
            },
            2 => Payload::Mean {
                integral: p[0],
                length: p[1],
                first: p[2],
            },
            3 => Payload::OpticalDepth { depth: p[0] },
            4 => Payload::End {
                rgba: [p[0], p[1], p[2], p[3]],
            },
            _ => return None,
        };
        Some(Fragment {
            t_in: w[0],
            t_out: w[1],
            payload,
        })
    }
}

/// A sink that integrates each pass with a fresh integrator from `make` and pushes one
/// fragment per pass that received a segment.
struct Passes<'o, P, F> {
    make: F,
    current: Option<P>,
    t_in: f64,
    t_out: f64,
    out: &'o mut Vec<Fragment>,
}

impl<P: PassState, F: FnMut() -> P> Passes<'_, P, F> {
    fn flush(&mut self) {
        if let Some(p) = self.current.take() {
            self.out.push(Fragment {
                t_in: self.t_in,
                t_out: self.t_out,
                payload: p.payload(),
            });
        }
    }
}

impl<P: PassState, F: FnMut() -> P> SegmentSink for Passes<'_, P, F> {
    #[inline]
    fn segment(&mut self, seg: &Segment) -> Flow {
        let p = match &mut self.current {
            Some(p) => p,
            None => {
                self.t_in = seg.t0;
                self.current.insert((self.make)())
            }
        };
        self.t_out = seg.t1;
        p.segment(seg)
    }
    fn pass_end(&mut self) {
        self.flush();
    }
}

/// The fragments of one planned ray: the use of the dispatch by the fragment tracer (a
/// fresh copy of the integrator per pass).
struct TracePasses<'r, Src: RaySource> {
    src: &'r Src,
    job: &'r mut TraceJob,
    scratch: &'r mut Src::Scratch,
    stats: &'r mut TraceStats,
    out: &'r mut Vec<Fragment>,
}

impl<Src: RaySource> WithIntegrator for TracePasses<'_, Src> {
    type Output = ();

    #[inline]
    fn with<P: PixelIntegrator + PassState + Clone>(self, fresh: P) {
        trace_with(
            self.src,
            self.job,
            || fresh.clone(),
            self.scratch,
            self.stats,
            self.out,
        )
    }
}

/// Trace the planned ray, one fragment per pass, each pass integrated by `make()`.
fn trace_with<Src: RaySource, P: PassState>(
    src: &Src,
    plan: &mut TraceJob,
    make: impl FnMut() -> P,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
    out: &mut Vec<Fragment>,
) {
    let mut passes = Passes {
        make,
        current: None,
        t_in: 0.0,
        t_out: 0.0,
        out,
    };
    if plan.clip.t_min > 0.0 || plan.clip.cap {
        let mut c = Clipped {
            inner: passes,
            state: &mut plan.clip,
        };
        src.trace_ray(&plan.ray, &mut c, scratch, stats);
        c.inner.flush();
    } else {
        src.trace_ray(&plan.ray, &mut passes, scratch, stats);
        passes.flush();
    }
}

/// A planned ray and its clipping state.
struct TraceJob {
    ray: crate::base::ray::Ray,
    clip: ClipStart,
}

/// Append the fragments of the ray through the centre of pixel (`row`, `col`) to `out`, in
/// increasing `t`: one per pass through `src`, then the ray's opaque end when
/// `report_end` (one rank reports the occluders and caps that all ranks see: surfaces and
/// the depth input are the same on every rank; a cap is reported by the rank whose cells
/// hold the cut point, whatever `report_end`).
#[allow(clippy::too_many_arguments)]
pub fn trace_fragments<Src: RaySource>(
    src: &Src,
    camera: &crate::base::camera::Camera,
    setup: &PixelSetup,
    occluders: &Occluders,
    row: u32,
    col: u32,
    report_end: bool,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
    out: &mut Vec<Fragment>,
) {
    let at = SubPixel { x: 0.5, y: 0.5 };
    // A traced ray is counted by the ray source; one that is not traced, here (as a
    // pixel's: `render::shade_sample`).
    let plan = match plan_ray(camera, setup, occluders, row, col, at) {
        RayPlan::Removed => {
            stats.rays += 1;
            return;
        }
        RayPlan::Hidden(h) => {
            stats.rays += 1;
            if report_end {
                out.push(end(h.t, h.rgba));
            }
            return;
        }
        RayPlan::Trace(p) => p,
    };
    let mut job = TraceJob {
        ray: plan.ray,
        clip: plan.clip,
    };
    // Each pass starts from a copy of the fresh integrator: no depth probe (the depth is
    // searched for in a second round, `depth_in_fragment`), no skipped cells.
    let mut fresh = *setup;
    fresh.depth_threshold = None;
    fresh.transparent = None;
    let ray = job.ray;
    fresh.with_integrator(
        &ray,
        Termination::Off,
        TracePasses {
            src,
            job: &mut job,
            scratch,
            stats,
            out,
        },
    );
    if out.last().is_some_and(|f| f.t_out > job.ray.t_max) {
        // Not expected (the walk stops at the far limit); kept as a guard of the order.
        if let Some(f) = out.last_mut() {
            f.t_out = job.ray.t_max;
        }
    }
    if let Some(s) = job.clip.cap_scalar {
        let tf: &TransferFunction = setup.tf;
        let (rgb, _) = tf.color_opacity(s);
        out.push(end(job.clip.t_min, [rgb[0], rgb[1], rgb[2], 1.0]));
    } else if let (Some(h), true) = (plan.hit, report_end) {
        out.push(end(h.t, h.rgba));
    }
}

fn end(t: f64, rgba: [f64; 4]) -> Fragment {
    Fragment {
        t_in: t,
        t_out: t,
        payload: Payload::End { rgba },
    }
}

/// Where, between `t_in` and `t_out` of the ray through the centre of pixel (`row`,
/// `col`), the accumulated opacity reaches `setup.depth_threshold`, given the transmittance
/// `transmittance_before` of everything in front of `t_in` (on every rank): the fragment's
/// rank traces that part of the ray again with the exact integrator's depth probe. NaN when
/// it is not reached there, or the scheme has no depth (MIP, average, X-ray, back to front,
/// Riemann).
#[allow(clippy::too_many_arguments)]
pub fn depth_in_fragment<Src: RaySource>(
    src: &Src,
    camera: &crate::base::camera::Camera,
    setup: &PixelSetup,
    occluders: &Occluders,
    row: u32,
    col: u32,
    span: DepthSpan,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
) -> f64 {
    let Some(threshold) = setup.depth_threshold else {
        return f64::NAN;
    };
    let at = SubPixel { x: 0.5, y: 0.5 };
    let RayPlan::Trace(plan) = plan_ray(camera, setup, occluders, row, col, at) else {
        return f64::NAN;
    };
    let mut clip = ClipStart::NONE;
    clip.t_min = span.t_in;
    let ray = plan.ray.with_t_max(span.t_out.min(plan.ray.t_max));
    let mut with_depth = *setup;
    with_depth.depth_threshold = Some(threshold);
    with_depth.transparent = None;
    with_depth.with_integrator(
        &ray,
        Termination::Off,
        DepthBehind {
            src,
            ray: &ray,
            clip: &mut clip,
            transmittance_before: span.transmittance_before,
            scratch,
            stats,
        },
    )
}

/// The depth inside one fragment: the use of the dispatch by the depth round.
struct DepthBehind<'r, Src: RaySource> {
    src: &'r Src,
    ray: &'r crate::base::ray::Ray,
    clip: &'r mut ClipStart,
    transmittance_before: f64,
    scratch: &'r mut Src::Scratch,
    stats: &'r mut TraceStats,
}

impl<Src: RaySource> WithIntegrator for DepthBehind<'_, Src> {
    type Output = f64;

    fn with<P: PixelIntegrator + PassState + Clone>(self, mut p: P) -> f64 {
        if !p.resume_behind(self.transmittance_before) {
            return f64::NAN;
        }
        let mut c = Clipped {
            inner: p,
            state: self.clip,
        };
        self.src
            .trace_ray(self.ray, &mut c, self.scratch, self.stats);
        c.inner.finish().depth
    }
}

/// The part of a ray to search for the depth: one fragment's interval and the
/// transmittance in front of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthSpan {
    /// Start of the fragment (ray distance).
    pub t_in: f64,
    /// End of the fragment.
    pub t_out: f64,
    /// Transmittance of everything in front of `t_in`.
    pub transmittance_before: f64,
}
