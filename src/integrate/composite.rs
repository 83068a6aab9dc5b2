//! The general front-to-back compositor: exact DVR of the volume (optionally shaded with
//! Blinn–Phong from the gradient) together with transparent, shaded isosurfaces, each
//! composited at its exact crossing. With the volume off it is the isosurface mode.
//!
//! Shading keeps the integral exact: with a per-tet gradient the shading factors are
//! constant along a segment, so the shaded emission `rgb·f + spec` is still linear in `t`.
//! With smooth (vertex) gradients the factors are taken at the midpoint of each piece
//! between isosurface crossings.
//!
//! Shadows ([`SurfaceShadowSetup`]): each light's transmittance `T` is linear along a
//! sub-interval (exact at its ends), so the shaded emission
//! `rgb·(k_a + k_d Σ d_l T_l) + k_s Σ s_l T_l` is a linear colour times a linear factor
//! plus a linear term, integrated exactly per piece ([`integrate_piece_lit`]); an
//! isosurface hit scales each light's terms by that light's `T` at the hit.

use glam::DVec3;

use super::dvr::{for_each_piece, integrate_piece, integrate_piece_lit, DepthProbe};
use super::iso::{crossing, IsoColors, IsoSurface, MAX_ISOSURFACES};
use super::shading::{Shading, MAX_LIGHTS};
use super::shadow::SurfaceShadowSetup;
use super::{Accum, Flow, Segment, SegmentSink};
use crate::base::ray::Ray;
use crate::base::transfer::TransferFunction;

/// A source of scalar gradients for shading: the tet mesh's (per tet or interpolated from
/// the vertices) or a regular grid's.
pub trait GradientField: Sync {
    /// The gradient at world point `x`, which lies in cell `cell` (the segment's cell).
    fn gradient_at(&self, cell: u32, x: DVec3) -> DVec3;
    /// The largest gradient magnitude (for gradient-magnitude modulation).
    fn max_magnitude(&self) -> f64;
}

/// What shading needs: parameters and gradients.
#[derive(Clone, Copy)]
pub struct ShadeCtx<'a> {
    /// Blinn–Phong parameters.
    pub shading: &'a Shading,
    /// Gradients of the rendered scalar.
    pub grads: &'a dyn GradientField,
    /// Largest gradient magnitude.
    pub max_grad: f64,
}

impl std::fmt::Debug for ShadeCtx<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShadeCtx")
            .field("shading", self.shading)
            .field("max_grad", &self.max_grad)
            .finish()
    }
}

/// The compositor for one ray.
#[derive(Debug, Clone)]
pub struct Composite<'a> {
    tf: &'a TransferFunction,
    early_termination: f64,
    volume: bool,
    volume_shading: Option<ShadeCtx<'a>>,
    surface_shading: Option<ShadeCtx<'a>>,
    isos: &'a [IsoSurface],
    last: [f64; MAX_ISOSURFACES],
    ray: Ray,
    /// Accumulated colour and transmittance.
    pub acc: Accum,
    /// Ray distance of the first isosurface crossing (NaN if none).
    pub first_hit: f64,
    /// Optional depth output.
    pub depth: Option<DepthProbe>,
    /// Colours of the isosurfaces coloured by another field (`None`: their own colours).
    pub iso_colors: Option<&'a dyn IsoColors>,
    /// Shadows of the volume and the isosurfaces (`None`: none).
    pub shadows: Option<SurfaceShadowSetup<'a>>,
    /// The last point the lights' `T` was evaluated at for the volume, and the values (a
    /// sub-interval starts where the one before it ended).
    last_t: Option<(DVec3, [f64; MAX_LIGHTS])>,
}

impl<'a> Composite<'a> {
    /// The opacity at which the ray stops (`>= 1`: never).
    pub fn early_termination(&self) -> f64 {
        self.early_termination
    }
    /// `volume`: integrate the volume (DVR) between surfaces; `volume_shading`: shade it;
    /// `surface_shading`: shade the isosurfaces (unshaded surfaces show their colour).
    pub fn new(
        tf: &'a TransferFunction,
        early_termination: f64,
        ray: Ray,
        volume: bool,
        volume_shading: Option<ShadeCtx<'a>>,
        surface_shading: Option<ShadeCtx<'a>>,
        isos: &'a [IsoSurface],
    ) -> Self {
        Composite {
            tf,
            early_termination,
            volume,
            volume_shading,
            surface_shading,
            isos: &isos[..isos.len().min(MAX_ISOSURFACES)],
            last: [f64::NAN; MAX_ISOSURFACES],
            ray,
            acc: Accum::default(),
            first_hit: f64::NAN,
            depth: None,
            iso_colors: None,
            shadows: None,
            last_t: None,
        }
    }

    /// Every light's `T` for the volume at ray distance `t` in `cell` (1 for a light
    /// without a shadow).
    fn volume_t(&mut self, sh: &SurfaceShadowSetup<'a>, cell: u32, t: f64) -> [f64; MAX_LIGHTS] {
        let p = self.ray.at(t);
        if let Some((q, v)) = self.last_t {
            if q == p {
                return v;
            }
        }
        let mut v = [1.0; MAX_LIGHTS];
        for (slot, l) in v.iter_mut().zip(sh.lights) {
            if let Some(f) = l.and_then(|l| l.volume) {
                *slot = f.transmittance(cell, p).clamp(0.0, 1.0);
            }
        }
        self.last_t = Some((p, v));
        v
    }

    /// The shadowed volume on `sub` (see the module documentation): `sh.lights`' volume
    /// fields sampled at the ends of each of their sub-intervals, linear between.
    fn volume_shadowed(&mut self, sub: &Segment, sh: SurfaceShadowSetup<'a>) -> bool {
        let (a, b) = (sub.t0, sub.t1);
        // The shading's terms at the midpoint (constant along a per-tet gradient).
        let lit = self.volume_shading.map(|ctx| {
            let g: DVec3 = ctx.grads.gradient_at(sub.cell, self.ray.at(0.5 * (a + b)));
            let m = if ctx.shading.gradient_modulation && ctx.max_grad > 0.0 {
                (g.length() / ctx.max_grad).min(1.0)
            } else {
                1.0
            };
            (ctx.shading, ctx.shading.terms(g, self.ray.dir), m)
        });
        let m = lit.map_or(1.0, |l| l.2);
        let n = sh
            .lights
            .iter()
            .flatten()
            .filter_map(|l| l.volume)
            .map(|f| f.subdivisions())
            .max()
            .unwrap_or(1)
            .max(1);
        let len = b - a;
        let tf = self.tf;
        let et = self.early_termination;
        for k in 0..n {
            let (u0, u1) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
            let ta = if k == 0 { a } else { a + len * u0 };
            let tb = if k + 1 == n { b } else { a + len * u1 };
            let part = Segment {
                t0: ta,
                t1: tb,
                s0: if k == 0 { sub.s0 } else { sub.scalar_at(ta) },
                s1: if k + 1 == n {
                    sub.s1
                } else {
                    sub.scalar_at(tb)
                },
                cell: sub.cell,
            };
            let w = tb - ta;
            let mut ends: Option<([f64; MAX_LIGHTS], [f64; MAX_LIGHTS])> = None;
            let mut stop = false;
            for_each_piece(tf, &part, |p| {
                if p.ka == 0.0 && p.kb == 0.0 {
                    return true;
                }
                let (tra, trb) = match ends {
                    Some(e) => e,
                    None => {
                        let e = (
                            self.volume_t(&sh, sub.cell, ta),
                            self.volume_t(&sh, sub.cell, tb),
                        );
                        ends = Some(e);
                        e
                    }
                };
                let x_of = |t: f64| {
                    if w > 0.0 {
                        ((t - ta) / w).clamp(0.0, 1.0)
                    } else {
                        0.0
                    }
                };
                // The colour factor and the added specular at a piece end.
                let at = |x: f64| -> (f64, f64) {
                    let tl = |l: usize| tra[l] + (trb[l] - tra[l]) * x;
                    match lit {
                        Some((shading, terms, _)) => shading.lit_factors(&terms, tl),
                        None => {
                            let amb = sh.ambient.unwrap_or(1.0);
                            (amb + (1.0 - amb) * tl(0), 0.0)
                        }
                    }
                };
                let (fa, sa) = at(x_of(p.t));
                let (fb, sb) = at(x_of(p.t + p.h));
                let (ka, kb) = (p.ka * m, p.kb * m);
                let (c, t) = integrate_piece_lit(p.h, ka, kb, p.ca, p.cb, fa, fb, sa, sb);
                if let Some(d) = self.depth.as_mut() {
                    let mut q = p;
                    q.ka = ka;
                    q.kb = kb;
                    d.piece(self.acc.transmittance, &q, t);
                }
                self.acc.add(c, t);
                stop = self.acc.saturated(et);
                !stop
            });
            if stop {
                return true;
            }
        }
        false
    }

    /// Light `l`'s `T` at an isosurface hit `x` in `cell` (1 without a shadow).
    fn surface_t(sh: &SurfaceShadowSetup<'_>, l: usize, cell: u32, x: DVec3) -> f64 {
        sh.lights
            .get(l)
            .copied()
            .flatten()
            .and_then(|l| l.surface)
            .map_or(1.0, |f| f.transmittance(cell, x).clamp(0.0, 1.0))
    }

    fn factors(&self, ctx: &ShadeCtx, cell: u32, t: f64) -> (f64, f64, f64) {
        let g: DVec3 = ctx.grads.gradient_at(cell, self.ray.at(t));
        let (f, sp) = ctx.shading.factors(g, self.ray.dir);
        let m = if ctx.shading.gradient_modulation && ctx.max_grad > 0.0 {
            (g.length() / ctx.max_grad).min(1.0)
        } else {
            1.0
        };
        (f, sp, m)
    }

    /// Integrate the volume on `[a, b]` of `seg`.
    fn volume_part(&mut self, seg: &Segment, a: f64, b: f64) -> bool {
        if b.is_nan() || b <= a || !self.volume {
            return false;
        }
        let sub = Segment {
            t0: a,
            t1: b,
            s0: seg.scalar_at(a),
            s1: if b == seg.t1 {
                seg.s1
            } else {
                seg.scalar_at(b)
            },
            cell: seg.cell,
        };
        if let Some(sh) = self.shadows {
            return self.volume_shadowed(&sub, sh);
        }
        let (f, sp, m) = match self.volume_shading {
            Some(ctx) => self.factors(&ctx, seg.cell, 0.5 * (a + b)),
            None => (1.0, 0.0, 1.0),
        };
        let acc = &mut self.acc;
        let depth = &mut self.depth;
        let et = self.early_termination;
        let mut stop = false;
        for_each_piece(self.tf, &sub, |p| {
            let ca = p.ca.map(|c| c * f + sp);
            let cb = p.cb.map(|c| c * f + sp);
            let (c, t) = integrate_piece(p.h, p.ka * m, p.kb * m, ca, cb);
            if let Some(d) = depth.as_mut() {
                let mut q = p;
                q.ka *= m;
                q.kb *= m;
                d.piece(acc.transmittance, &q, t);
            }
            acc.add(c, t);
            stop = acc.saturated(et);
            !stop
        });
        stop
    }

    fn surface(&mut self, i: usize, cell: u32, t: f64) -> bool {
        let iso = &self.isos[i];
        let color = match (&iso.color_by, self.iso_colors) {
            (Some(_), Some(c)) => c.color(i, cell, self.ray.at(t)).unwrap_or(iso.color),
            _ => iso.color,
        };
        if self.first_hit.is_nan() {
            self.first_hit = t;
        }
        let x = self.ray.at(t);
        let (f, sp) = match (self.surface_shading, self.shadows) {
            // Shaded shadows: each light's terms scaled by its T at the hit.
            (Some(ctx), Some(sh)) if sh.ambient.is_none() => {
                let g: DVec3 = ctx.grads.gradient_at(cell, x);
                let terms = ctx.shading.terms(g, self.ray.dir);
                ctx.shading
                    .lit_factors(&terms, |l| Self::surface_t(&sh, l, cell, x))
            }
            (Some(ctx), _) => {
                let (f, sp, _) = self.factors(&ctx, cell, t);
                (f, sp)
            }
            (None, _) => (1.0, 0.0),
        };
        // Unshaded shadows: the surface's colour scaled by a + (1 − a)·T.
        let lit = match self.shadows {
            Some(sh) => match sh.ambient {
                Some(a) => a + (1.0 - a) * Self::surface_t(&sh, 0, cell, x),
                None => 1.0,
            },
            None => 1.0,
        };
        let op = iso.opacity;
        let c = color.map(|x| (x * f + sp) * lit * op);
        if let Some(d) = self.depth.as_mut() {
            d.surface(self.acc.transmittance, op, t);
        }
        self.acc.add(c, 1.0 - op);
        self.acc.saturated(self.early_termination)
    }
}

impl SegmentSink for Composite<'_> {
    fn segment(&mut self, seg: &Segment) -> Flow {
        // Crossings in this segment, sorted by distance.
        let mut hits: [(f64, usize); MAX_ISOSURFACES] = [(0.0, 0); MAX_ISOSURFACES];
        let mut n = 0;
        for (i, iso) in self.isos.iter().enumerate() {
            if let Some(t) = crossing(seg, iso.value) {
                if t != self.last[i] {
                    hits[n] = (t, i);
                    n += 1;
                }
            }
        }
        let hits = &mut hits[..n];
        hits.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut t = seg.t0;
        for &(th, i) in hits.iter() {
            if self.volume_part(seg, t, th) {
                return Flow::Stop;
            }
            t = t.max(th);
            self.last[i] = th;
            if self.surface(i, seg.cell, th) {
                return Flow::Stop;
            }
        }
        if self.volume_part(seg, t, seg.t1) {
            return Flow::Stop;
        }
        Flow::Continue
    }
}
