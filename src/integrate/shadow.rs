//! Self-shadowing of the volume: the emission at a point `x` is scaled by
//! `a + (1 − a)·T(x)`, `T(x) = exp(−∫₀^∞ κ(x − s·d̂) ds)` the transmittance from `x` toward a
//! directional light whose light travels along the unit vector `d̂`, `a` the ambient
//! fraction. Absorption along the primary ray is unchanged.
//!
//! This module holds the description ([`Shadows`]), the source of `T` an integrator asks
//! ([`ShadowField`]: `render::shadows` implements it by interpolating exact vertex
//! transmittances, or by a secondary walk per point), the optical-depth sink secondary walks
//! use ([`OpticalDepth`]) and the shadowed exact DVR integrator ([`ShadowedDvr`]).
//!
//! Along one piece (between transfer-function knots, inside one sub-interval of the
//! segment) the shadow factor is linear in `t`: the piece's emission is integrated exactly
//! by [`super::dvr::integrate_piece_scaled`].

use super::dvr::{for_each_piece_hint, integrate_piece_scaled, DepthProbe};
use super::skip::TransparentCells;
use super::{Accum, Flow, Segment, SegmentSink};
use crate::base::ray::Ray;
use crate::base::transfer::TransferFunction;
use glam::DVec3;

/// How `T` is found at a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShadowMethod {
    /// `T` at every mesh vertex by one exact secondary walk, interpolated linearly in each
    /// tet (cached per mesh, light direction, transfer function, field values and clipping).
    #[default]
    Vertex,
    /// `T` by a secondary walk from each sample point: the segment's ends and
    /// [`EXACT_SUBDIVISIONS`]` − 1` points between (linear between them).
    Exact,
}

/// Sub-intervals per segment of [`ShadowMethod::Exact`]: `T` is sampled exactly at their
/// ends and linear between, so the emission's error is below
/// `(Δt)²/8 · max|d²T/dt²|` times the piece's emitted colour, `Δt` a segment's length over
/// this number.
pub const EXACT_SUBDIVISIONS: usize = 2;

/// A scene's self-shadowing (the `shadows` key).
///
/// Without shading, the one light is `direction` and everything drawn (the volume's
/// emission, an isosurface's colour) is scaled by `ambient + (1 − ambient)·T`. With
/// shading, every directional light of the shading casts its own shadow (its diffuse and
/// specular terms are scaled by its `T`; the headlight casts none): `direction` is then
/// `None` and `ambient` unused (the shading's ambient term is never shadowed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shadows {
    /// Unit direction the light travels (world coordinates; the convention of a
    /// directional light of `shading.lights`); `None` with shading.
    pub direction: Option<DVec3>,
    /// Fraction of the emission kept in full shadow, in [0, 1] (default 0.2; unshaded
    /// scenes only).
    pub ambient: f64,
    /// How `T` is evaluated.
    pub method: ShadowMethod,
}

/// Where an integrator gets the light's transmittance `T` (in [0, 1]) at a point.
pub trait ShadowField: Sync {
    /// Sub-intervals per segment (`T` is evaluated at their ends and linear between).
    fn subdivisions(&self) -> usize;
    /// `T` at world point `p`, which lies in tet `cell` (or on its boundary).
    fn transmittance(&self, cell: u32, p: DVec3) -> f64;
}

/// One light's sources of `T` for the surfaces compositor: for the volume's emission
/// (the volume's extinction alone, linear per sub-interval as for [`ShadowedDvr`]) and at
/// an isosurface hit (the volume's extinction, when the volume is drawn, times
/// `1 − opacity` of every isosurface on the way: [`SurfaceOcclusion`]).
#[derive(Clone, Copy)]
pub struct LightShadow<'a> {
    /// `T` for the volume (`None`: the volume is not drawn).
    pub volume: Option<&'a dyn ShadowField>,
    /// `T` at isosurface hits (`None`: the scene has no isosurfaces).
    pub surface: Option<&'a dyn ShadowField>,
}

/// What the surfaces compositor ([`super::composite::Composite`]: shaded DVR, DVR with
/// isosurfaces, the iso mode) needs for shadows.
#[derive(Clone, Copy)]
pub struct SurfaceShadowSetup<'a> {
    /// Shaded: one entry per light of the shading, in its order (`None`: the headlight,
    /// which casts no shadow). Unshaded: one entry, the `shadows.direction` light.
    pub lights: &'a [Option<LightShadow<'a>>],
    /// `Some(a)`: unshaded, everything drawn is scaled by `a + (1 − a)·T` of `lights[0]`;
    /// `None`: shaded, each light's diffuse and specular terms by its own `T`.
    pub ambient: Option<f64>,
}

impl std::fmt::Debug for SurfaceShadowSetup<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SurfaceShadowSetup")
            .field("lights", &self.lights.len())
            .field("ambient", &self.ambient)
            .finish()
    }
}

/// The sink of a secondary walk to an isosurface hit: the transmittance toward the light
/// through the volume (when it is drawn: the optical depth of `tf` exactly per piece, as
/// [`OpticalDepth`]) and through every isosurface crossed on the way (`1 − opacity`
/// each), over the kept range `[t_lo, t_hi]`. Crossings within `end_gap` of `t_hi` are
/// the hit's own surface and do not count; a crossing at a segment end shared by two
/// segments counts once. It stops once `T` is below `e^{−60}`.
#[derive(Debug, Clone)]
pub struct SurfaceOcclusion<'a> {
    depth: Option<OpticalDepth<'a>>,
    isos: &'a [super::iso::IsoSurface],
    last: [f64; super::iso::MAX_ISOSURFACES],
    t_lo: f64,
    t_hi: f64,
    end_gap: f64,
    /// Product of `1 − opacity` of the surfaces crossed so far.
    pub surfaces: f64,
}

impl<'a> SurfaceOcclusion<'a> {
    /// A sink over `[t_lo, t_hi]`; `tf`: the volume's transfer function when the volume is
    /// drawn (`None`: only the surfaces shadow).
    pub fn new(
        tf: Option<&'a TransferFunction>,
        isos: &'a [super::iso::IsoSurface],
        t_lo: f64,
        t_hi: f64,
        end_gap: f64,
    ) -> Self {
        SurfaceOcclusion {
            depth: tf.map(|tf| OpticalDepth::new(tf, t_lo, t_hi)),
            isos: &isos[..isos.len().min(super::iso::MAX_ISOSURFACES)],
            last: [f64::NAN; super::iso::MAX_ISOSURFACES],
            t_lo,
            t_hi,
            end_gap,
            surfaces: 1.0,
        }
    }
    /// The transmittance found, in [0, 1].
    pub fn transmittance(&self) -> f64 {
        let v = self.depth.as_ref().map_or(1.0, |d| d.transmittance());
        (v * self.surfaces).clamp(0.0, 1.0)
    }
}

impl SegmentSink for SurfaceOcclusion<'_> {
    fn segment(&mut self, seg: &Segment) -> Flow {
        if seg.t0 >= self.t_hi {
            return Flow::Stop;
        }
        for (i, iso) in self.isos.iter().enumerate() {
            if let Some(t) = super::iso::crossing(seg, iso.value) {
                let inside = t >= self.t_lo && t < self.t_hi - self.end_gap;
                if inside && t != self.last[i] {
                    self.surfaces *= 1.0 - iso.opacity.clamp(0.0, 1.0);
                }
                self.last[i] = t;
            }
        }
        if let Some(d) = self.depth.as_mut() {
            // Its own stop (past the range, or opaque) is decided below with the surfaces.
            let _ = d.segment(seg);
        }
        let dark = self.surfaces <= 0.0 || self.transmittance() < (-OpticalDepth::OPAQUE).exp();
        if dark || seg.t1 >= self.t_hi {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// What a shadowed integrator needs: the source of `T` and the ambient fraction.
#[derive(Clone, Copy)]
pub struct ShadowSetup<'a> {
    /// The source of `T`.
    pub field: &'a dyn ShadowField,
    /// Fraction of the emission kept in full shadow.
    pub ambient: f64,
}

impl std::fmt::Debug for ShadowSetup<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShadowSetup")
            .field("ambient", &self.ambient)
            .finish()
    }
}

/// A sink summing the optical depth `∫κ dt` of the segments it receives over the ray range
/// `[t_lo, t_hi]` (the clipping's kept range of a secondary ray), exactly per piece
/// (κ is linear on each: `h (κa + κb)/2`). It stops the walk once the optical depth passes
/// [`OpticalDepth::OPAQUE`].
#[derive(Debug, Clone)]
pub struct OpticalDepth<'a> {
    tf: &'a TransferFunction,
    t_lo: f64,
    t_hi: f64,
    /// The optical depth so far.
    pub tau: f64,
    hint: usize,
}

impl<'a> OpticalDepth<'a> {
    /// Past this optical depth the walk stops: `T < 1e-26`.
    pub const OPAQUE: f64 = 60.0;
    /// A sink counting `tf`'s extinction over `[t_lo, t_hi]`.
    pub fn new(tf: &'a TransferFunction, t_lo: f64, t_hi: f64) -> Self {
        OpticalDepth {
            tf,
            t_lo,
            t_hi,
            tau: 0.0,
            hint: 0,
        }
    }
    /// `exp(−τ)`.
    pub fn transmittance(&self) -> f64 {
        (-self.tau).exp()
    }
}

impl SegmentSink for OpticalDepth<'_> {
    fn segment(&mut self, seg: &Segment) -> Flow {
        let (t0, t1) = (seg.t0.max(self.t_lo), seg.t1.min(self.t_hi));
        let overlaps = t1 > t0;
        if !overlaps {
            return if seg.t0 >= self.t_hi {
                Flow::Stop
            } else {
                Flow::Continue
            };
        }
        let mut s = *seg;
        if t0 != seg.t0 || t1 != seg.t1 {
            let len = seg.t1 - seg.t0;
            let at = |t: f64| seg.s0 + (seg.s1 - seg.s0) * ((t - seg.t0) / len);
            s = Segment {
                t0,
                t1,
                s0: at(t0),
                s1: at(t1),
                cell: seg.cell,
            };
        }
        let mut tau = self.tau;
        for_each_piece_hint(self.tf, &s, &mut self.hint, |p| {
            tau += 0.5 * (p.ka + p.kb) * p.h;
            true
        });
        self.tau = tau;
        if tau > Self::OPAQUE {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// The exact front-to-back DVR integrator with the emission scaled by the shadow factor
/// `a + (1 − a)·T` (see the module documentation); early ray termination, depth probe and
/// transparent-cell skipping as [`super::ExactDvr`].
#[derive(Clone)]
pub struct ShadowedDvr<'a> {
    tf: &'a TransferFunction,
    early_termination: f64,
    shadow: ShadowSetup<'a>,
    ray: Ray,
    /// The accumulated colour and transmittance.
    pub acc: Accum,
    /// Optional depth output.
    pub depth: Option<DepthProbe>,
    /// Cells whose segments are dropped unseen (transparent over their scalar range).
    pub transparent: Option<&'a TransparentCells>,
    hint: usize,
    /// The last point `T` was evaluated at and its value (a segment starts where the one
    /// before it ended, and `T` is continuous).
    last: Option<(DVec3, f64)>,
}

impl std::fmt::Debug for ShadowedDvr<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShadowedDvr")
            .field("acc", &self.acc)
            .field("shadow", &self.shadow)
            .finish()
    }
}

impl<'a> ShadowedDvr<'a> {
    /// A fresh integrator for `ray`.
    pub fn new(
        tf: &'a TransferFunction,
        early_termination: f64,
        shadow: ShadowSetup<'a>,
        ray: Ray,
    ) -> Self {
        ShadowedDvr {
            tf,
            early_termination,
            shadow,
            ray,
            acc: Accum::default(),
            depth: None,
            transparent: None,
            hint: 0,
            last: None,
        }
    }

    /// The opacity at which the ray stops (`>= 1`: never).
    pub fn early_termination(&self) -> f64 {
        self.early_termination
    }

    /// Integrate along `ray` from now on (the sample points are `ray.at(t)`).
    pub fn set_ray(&mut self, ray: Ray) {
        self.ray = ray;
        self.last = None;
    }

    /// `T` at ray distance `t` in `cell`.
    fn t_at(&mut self, cell: u32, t: f64) -> f64 {
        let p = self.ray.at(t);
        if let Some((q, v)) = self.last {
            if q == p {
                return v;
            }
        }
        let v = self.shadow.field.transmittance(cell, p).clamp(0.0, 1.0);
        self.last = Some((p, v));
        v
    }
}

impl SegmentSink for ShadowedDvr<'_> {
    fn segment(&mut self, seg: &Segment) -> Flow {
        if self.transparent.is_some_and(|m| m.contains(seg.cell)) {
            return Flow::Continue;
        }
        let len = seg.t1 - seg.t0;
        if len.is_nan() || len <= 0.0 {
            return Flow::Continue;
        }
        let n = self.shadow.field.subdivisions().max(1);
        let a = self.shadow.ambient;
        let tf = self.tf;
        let mut hint = self.hint;
        let mut flow = Flow::Continue;
        for k in 0..n {
            let u0 = k as f64 / n as f64;
            let u1 = (k + 1) as f64 / n as f64;
            let ta = seg.t0 + len * u0;
            let tb = if k + 1 == n {
                seg.t1
            } else {
                seg.t0 + len * u1
            };
            let s_at = |u: f64| {
                if seg.s0 == seg.s1 {
                    seg.s0
                } else {
                    seg.s0 + (seg.s1 - seg.s0) * u
                }
            };
            let sub = Segment {
                t0: ta,
                t1: tb,
                s0: if k == 0 { seg.s0 } else { s_at(u0) },
                s1: if k + 1 == n { seg.s1 } else { s_at(u1) },
                cell: seg.cell,
            };
            // T at the sub-interval's ends, evaluated when a piece first emits.
            let mut ends: Option<(f64, f64)> = None;
            let w = tb - ta;
            for_each_piece_hint(tf, &sub, &mut hint, |p| {
                if p.ka == 0.0 && p.kb == 0.0 {
                    return true;
                }
                let (tra, trb) = match ends {
                    Some(e) => e,
                    None => {
                        let e = (self.t_at(seg.cell, ta), self.t_at(seg.cell, tb));
                        ends = Some(e);
                        e
                    }
                };
                let lin = |t: f64| {
                    let x = if w > 0.0 {
                        ((t - ta) / w).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let tr = tra + (trb - tra) * x;
                    a + (1.0 - a) * tr
                };
                let (fa, fb) = (lin(p.t), lin(p.t + p.h));
                let (c, t) = integrate_piece_scaled(p.h, p.ka, p.kb, p.ca, p.cb, fa, fb);
                if let Some(d) = self.depth.as_mut() {
                    d.piece(self.acc.transmittance, &p, t);
                }
                self.acc.add(c, t);
                if self.acc.saturated(self.early_termination) {
                    flow = Flow::Stop;
                    return false;
                }
                true
            });
            if flow == Flow::Stop {
                break;
            }
        }
        self.hint = hint;
        flow
    }
}
