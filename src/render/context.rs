//! The boundary surface and plane slices of a scene's [`Context`], drawn with the volume in
//! depth order: a per-ray integrator ([`WithContext`]) around the scheme's, fed the ray's
//! segments (after the clipping) and the ray's boundary crossings.
//!
//! - **Boundary.** Every crossing of the ray with a boundary face of the mesh within the
//!   kept range (from the ray source, [`RaySource::boundary_crossings`]: the same exact
//!   crossing test that starts and ends the walk's passes, so re-entries of non-convex
//!   meshes, holes, several components and a camera inside are all met, and a ray through
//!   a vertex or edge crosses the surface once) is one layer: colour shaded by the face
//!   normal with a headlight ([`Boundary::layer`]), opacity `α`. The layer is composited
//!   before every segment that starts at or beyond its distance. Schemes with a depth order
//!   ([`PixelIntegrator::ORDERS_LAYERS`]: DVR front to back, Riemann, DVR with shading or
//!   isosurfaces, iso) take the layers in ray order, with early termination and the depth
//!   output counting them; MIP, average, X-ray and back-to-front DVR have none, and the
//!   layers (composited front to back among themselves) go over their pixel.
//! - **Slices.** The ray meets each plane at one distance (none when it is parallel to the
//!   plane or starts on it: a plane seen edge-on is not drawn); the first such distance
//!   inside a segment ends the ray: the segment is cut there, and the slice's colour is the
//!   transfer function's colour (opacity 1) of the segment's scalar there (the tet's linear
//!   interpolant, or its cell value), composited behind what the ray accumulated. A plane
//!   point in a gap between passes is outside the mesh: that slice draws nothing on this
//!   ray, which goes on. Where a plane lies on a face between two tets (within a rounding
//!   tolerance `1e-9·t`), the value is the tet on the side the normal points away from
//!   (point fields are continuous there; for cell fields this picks one side consistently).
//!   The slice is unlit, unless the scheme shades (the scene's `shading`, or the iso mode):
//!   then lit by the plane's normal with that shading.

use glam::DVec3;

use super::occlusion::composite_behind;
use crate::base::camera::{Camera, Projection};
use crate::base::context::{Boundary, Context, MAX_SLICES};
use crate::base::ray::Ray;
use crate::base::transfer::TransferFunction;
use crate::integrate::compositing::{Compositing, PixelIntegrator, PixelValue};
use crate::integrate::shading::Shading;
use crate::integrate::{Flow, Segment, SegmentSink};
use crate::traverse::{BoundaryCrossing, RaySource};

/// One slice plane's meeting with a ray.
#[derive(Debug, Clone, Copy, Default)]
struct SliceT {
    /// Ray distance.
    t: f64,
    /// On a face between two tets, take the one behind (the ray goes against the normal).
    behind: bool,
    /// The plane's unit normal.
    normal: DVec3,
}

/// Where a ray met a slice, and the scalar there.
#[derive(Debug, Clone, Copy)]
struct SliceHit {
    t: f64,
    value: f64,
    normal: DVec3,
}

/// What one ray needs of the context, planned before it is traced.
pub(crate) struct ContextPlan<'c> {
    boundary: Option<&'c Boundary>,
    /// The ray's boundary crossings in its kept range, sorted.
    crossings: Vec<BoundaryCrossing>,
    /// Pixel size at distance `t`: `px0 + px1·t` (world units).
    px0: f64,
    px1: f64,
    slices: [SliceT; MAX_SLICES],
    num_slices: usize,
    tf: &'c TransferFunction,
    shading: Option<&'c Shading>,
    dir: DVec3,
    /// The depth output is asked for (a slice's distance is the depth where the volume in
    /// front did not reach the threshold).
    depth: bool,
}

thread_local! {
    /// Each thread's crossing list (handed to one ray's plan and back).
    static CROSSINGS: std::cell::Cell<Vec<BoundaryCrossing>> = const { std::cell::Cell::new(Vec::new()) };
}

impl<'c> ContextPlan<'c> {
    /// The plan of `ray` (its far limit set) kept from `t_min` on; `None` when the context
    /// is empty.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new<Src: RaySource>(
        ctx: &'c Context,
        compositing: &'c Compositing,
        tf: &'c TransferFunction,
        depth: bool,
        camera: &Camera,
        src: &Src,
        ray: &Ray,
        t_min: f64,
    ) -> Option<ContextPlan<'c>> {
        // A boundary of opacity 0 draws nothing: the plain path.
        let boundary = ctx.boundary.as_ref().filter(|b| b.opacity > 0.0);
        if boundary.is_none() && ctx.slices.is_empty() {
            return None;
        }
        let mut crossings = CROSSINGS.with(|c| c.take());
        crossings.clear();
        if boundary.is_some() {
            src.boundary_crossings(ray, t_min, ray.t_max, &mut crossings);
        }
        let (px0, px1) = match camera.projection() {
            Projection::Orthographic { height } => (height / camera.height() as f64, 0.0),
            Projection::Perspective { fov_y_deg } => (
                0.0,
                2.0 * (0.5 * fov_y_deg.to_radians()).tan() / camera.height() as f64,
            ),
        };
        let mut slices = [SliceT::default(); MAX_SLICES];
        let mut n = 0;
        for s in ctx.slices.iter().take(MAX_SLICES) {
            let normal = s.normal.normalize_or_zero();
            let num = normal.dot(s.origin - ray.origin);
            let den = normal.dot(ray.dir);
            // On the plane (up to rounding) or parallel to it: seen edge-on.
            let scale = s.origin.abs().max(ray.origin.abs()).max_element();
            if num.abs() <= 1e-12 * scale || den == 0.0 {
                continue;
            }
            let t = num / den;
            if t.is_finite() && t >= t_min && t <= ray.t_max {
                slices[n] = SliceT {
                    t,
                    behind: den < 0.0,
                    normal,
                };
                n += 1;
            }
        }
        slices[..n].sort_unstable_by(|a, b| a.t.total_cmp(&b.t));
        let shading = match compositing {
            Compositing::Surfaces {
                volume: true,
                volume_shading,
                ..
            } => volume_shading.as_ref(),
            Compositing::Surfaces {
                volume: false,
                surface_shading,
                ..
            } => Some(surface_shading),
            _ => None,
        };
        Some(ContextPlan {
            boundary,
            crossings,
            px0,
            px1,
            slices,
            num_slices: n,
            tf,
            shading,
            dir: ray.dir,
            depth,
        })
    }
}

/// The scheme's per-ray integrator `P` with the context of one ray: boundary layers
/// composited in ray order, the ray ended at the first slice it meets inside the mesh.
pub(crate) struct WithContext<'c, P> {
    pub(crate) inner: P,
    plan: ContextPlan<'c>,
    /// The next boundary crossing to composite.
    next_layer: usize,
    /// The next slice to look for.
    next_slice: usize,
    /// A slice met at the end of a segment, waiting for the tet behind the face.
    pending: Option<SliceHit>,
    /// The slice that ended the ray.
    hit: Option<SliceHit>,
    /// The scheme stopped the ray (early termination).
    stopped: bool,
    /// Layers for schemes without a depth order (composited over their pixel).
    over: crate::integrate::Accum,
}

impl<'c, P: PixelIntegrator> WithContext<'c, P> {
    pub(crate) fn new(inner: P, plan: ContextPlan<'c>) -> Self {
        WithContext {
            inner,
            plan,
            next_layer: 0,
            next_slice: 0,
            pending: None,
            hit: None,
            stopped: false,
            over: Default::default(),
        }
    }

    /// Composite the boundary layers at `t ≤ upto` not yet composited.
    fn layers_upto(&mut self, upto: f64) -> Flow {
        let Some(b) = self.plan.boundary else {
            return Flow::Continue;
        };
        while let Some(c) = self.plan.crossings.get(self.next_layer) {
            if c.t > upto {
                break;
            }
            self.next_layer += 1;
            let on_edge = b.draws_edges()
                && c.edge_distance() <= b.edge_width * (self.plan.px0 + self.plan.px1 * c.t);
            let Some(rgba) = b.layer(c.normal, self.plan.dir, on_edge) else {
                continue;
            };
            if P::ORDERS_LAYERS {
                if self.inner.layer(c.t, rgba) == Flow::Stop {
                    self.stopped = true;
                    return Flow::Stop;
                }
            } else {
                self.over.add([rgba[0], rgba[1], rgba[2]], 1.0 - rgba[3]);
            }
        }
        Flow::Continue
    }

    /// Pass `seg` cut at `t` (its part in front of a slice) to the scheme.
    fn front_part(&mut self, seg: &Segment, t: f64) {
        if t > seg.t0 {
            let cut = Segment {
                t1: t,
                s1: seg.scalar_at(t),
                ..*seg
            };
            if self.inner.segment(&cut) == Flow::Stop {
                self.stopped = true;
            }
        }
    }

    /// The slice's premultiplied colour (opaque).
    fn slice_rgba(&self, h: &SliceHit) -> [f64; 4] {
        let (rgb, _) = self.plan.tf.color_opacity(h.value);
        let rgb = match self.plan.shading {
            None => rgb,
            Some(s) => {
                let (f, spec) = s.factors(h.normal, self.plan.dir);
                rgb.map(|c| (c * f + spec).min(1.0))
            }
        };
        [rgb[0], rgb[1], rgb[2], 1.0]
    }
}

impl<P: PixelIntegrator> SegmentSink for WithContext<'_, P> {
    #[inline]
    fn segment(&mut self, seg: &Segment) -> Flow {
        if self.hit.is_some() {
            return Flow::Stop;
        }
        if let Some(p) = self.pending.take() {
            // The tet behind the face the slice lies on, when the walk goes on into it.
            let tol = 1e-9 * p.t.abs();
            self.hit = Some(if seg.t0 <= p.t + tol {
                SliceHit {
                    value: seg.scalar_at(p.t.clamp(seg.t0, seg.t1)),
                    ..p
                }
            } else {
                p
            });
            return Flow::Stop;
        }
        if self.layers_upto(seg.t0) == Flow::Stop {
            return Flow::Stop;
        }
        while self.next_slice < self.plan.num_slices {
            let s = self.plan.slices[self.next_slice];
            let tol = 1e-9 * s.t.abs();
            if s.t < seg.t0 - tol {
                // In a gap between passes: outside the mesh.
                self.next_slice += 1;
                continue;
            }
            if s.t > seg.t1 + tol {
                break;
            }
            let t = s.t.clamp(seg.t0, seg.t1);
            let hit = SliceHit {
                t: s.t,
                value: seg.scalar_at(t),
                normal: s.normal,
            };
            self.front_part(seg, t);
            if self.stopped {
                return Flow::Stop;
            }
            if s.behind && s.t >= seg.t1 - tol {
                self.pending = Some(hit);
                return Flow::Continue;
            }
            self.hit = Some(hit);
            return Flow::Stop;
        }
        let f = self.inner.segment(seg);
        if f == Flow::Stop {
            self.stopped = true;
        }
        f
    }
    #[inline]
    fn pass_end(&mut self) {
        if let Some(p) = self.pending.take() {
            self.hit = Some(p);
        }
        self.inner.pass_end()
    }
}

impl<P: PixelIntegrator> PixelIntegrator for WithContext<'_, P> {
    const SKIPS_TRANSPARENT: bool = P::SKIPS_TRANSPARENT;
    const ORDERS_LAYERS: bool = P::ORDERS_LAYERS;
    fn layer(&mut self, t: f64, rgba: [f64; 4]) -> Flow {
        self.inner.layer(t, rgba)
    }
    fn finish(mut self) -> PixelValue {
        if let Some(p) = self.pending.take() {
            self.hit = Some(p);
        }
        if !self.stopped {
            let upto = self.hit.map_or(f64::INFINITY, |h| h.t);
            self.layers_upto(upto);
        }
        let hit = self.hit;
        let slice = hit.map(|h| self.slice_rgba(&h));
        let crossings = std::mem::take(&mut self.plan.crossings);
        CROSSINGS.with(|c| c.set(crossings));
        let over = self.over;
        let mut p = self.inner.finish();
        if let (Some(h), Some(rgba)) = (hit, slice) {
            p.rgba = composite_behind(p.rgba, rgba);
            if self.plan.depth && p.depth.is_nan() {
                p.depth = h.t;
            }
        }
        if !P::ORDERS_LAYERS && over.transmittance < 1.0 {
            let front = over.rgba();
            p.rgba = composite_behind(front, p.rgba);
        }
        p
    }
}
