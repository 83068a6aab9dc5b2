//! Exact emission–absorption integration of linear segments.
//!
//! Along a segment the scalar is linear in `t`; the segment is split where it crosses
//! transfer-function knots, so on each piece κ(t) and rgb(t) are linear in `t`:
//! `κ(x) = κa + (κb − κa) x`, `c(x) = ca + (cb − ca) x`, `x = t/h ∈ [0, 1]`.
//! With `E(x) = h(κa x + (κb − κa) x²/2)` the optical depth from the piece start, `τ = E(1)`:
//! - transmittance `T = exp(−τ)` (exact);
//! - colour `C = ∫ c κ e^{−E} dt`. Integrating by parts (`κ e^{−E} = −d/dt e^{−E}`):
//!   `C = ca·P + cb·Q`, `P = ∫₀¹ (1 − e^{−E(x)}) dx`, `Q = ∫₀¹ (e^{−E(x)} − e^{−τ}) dx`,
//!   `P + Q = 1 − T`. This is the Williams–Max closed form rearranged so that both terms are
//!   non-negative (no cancellation for thin segments); `P` and `Q` are integrals of smooth
//!   functions, evaluated with 3-point Gauss–Legendre on sub-intervals of optical depth
//!   ≤ 0.25 (relative error about 1e-10), or below optical depth 0.1 from their moment series.
//!   Constant colour needs no quadrature: `C = c(1 − T)`.
//!
//! Reference: P. L. Williams, N. Max, "A volume density optical model", 1992 VolVis;
//! N. Max, "Optical models for direct volume rendering", IEEE TVCG 1(2), 1995.

use super::skip::TransparentCells;
use super::{Accum, Flow, Segment, SegmentSink};
use crate::base::transfer::TransferFunction;

const GL_X: [f64; 3] = [0.112_701_665_379_258_31, 0.5, 0.887_298_334_620_741_7];
const GL_W: [f64; 3] = [5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0];

/// Premultiplied colour and transmittance of one linear piece of length `h` with extinction
/// `ka → kb` and colour `ca → cb`.
#[inline(always)]
pub fn integrate_piece(h: f64, ka: f64, kb: f64, ca: [f64; 3], cb: [f64; 3]) -> ([f64; 3], f64) {
    let a = ka * h;
    let b = 0.5 * (kb - ka) * h;
    let tau = a + b;
    let em = expm1_neg(tau);
    let (o, t) = (-em, 1.0 + em);
    if ca == cb {
        return ([ca[0] * o, ca[1] * o, ca[2] * o], t);
    }
    let (p, q) = pq(a, b, tau, o, ka.max(kb) * h);
    // Written out rather than `[0, 1, 2].map(..)`, which the inliner may leave as a call.
    (
        [
            ca[0] * p + cb[0] * q,
            ca[1] * p + cb[1] * q,
            ca[2] * p + cb[2] * q,
        ],
        t,
    )
}

/// `exp(−x) − 1` for `x ≥ 0`: a Taylor polynomial below 0.125 (degree 10, truncation below
/// 0.125¹¹/11! ≈ 3e-18, i.e. at rounding level), `f64::exp_m1` above.
#[inline(always)]
pub fn expm1_neg(x: f64) -> f64 {
    if x < 0.125 {
        let y = -x;
        // Σ_{n=1..10} yⁿ/n! = y·Σ_{n=0..9} yⁿ/(n+1)!, the inner sum in Estrin's scheme (pairs,
        // then y², y⁴, y⁸): 4 dependent multiply-adds instead of Horner's 10.
        const C: [f64; 10] = [
            1.0,
            0.5,
            1.0 / 6.0,
            1.0 / 24.0,
            1.0 / 120.0,
            1.0 / 720.0,
            1.0 / 5_040.0,
            1.0 / 40_320.0,
            1.0 / 362_880.0,
            1.0 / 3_628_800.0,
        ];
        let y2 = y * y;
        let y4 = y2 * y2;
        let y8 = y4 * y4;
        let a0 = C[0] + C[1] * y;
        let a1 = C[2] + C[3] * y;
        let a2 = C[4] + C[5] * y;
        let a3 = C[6] + C[7] * y;
        let a4 = C[8] + C[9] * y;
        let b0 = a0 + a1 * y2;
        let b1 = a2 + a3 * y2;
        (b0 + b1 * y4 + a4 * y8) * y
    } else {
        (-x).exp_m1()
    }
}

/// Below this optical depth `P` comes from its moment series (truncation error < τ⁷/5040,
/// at most 2e-11 at τ = 0.1).
pub const SERIES_TAU: f64 = 0.1;

/// Below this optical depth the series stops after `n = 4` (truncation error < τ⁵/120,
/// at most 2e-11 here, the same bound as the full series at [`SERIES_TAU`]).
pub const SHORT_SERIES_TAU: f64 = 0.019;

/// `P` of the module docs for `E(x) = a x + b x²` from its moment series, truncated after
/// the term `n = N` (4 or 6):
/// `P = ∫₀¹ (1 − e^{−E}) dx = Σ_{n≥1} (−1)^{n+1} m_n / n!`,
/// `m_n = ∫₀¹ (a x + b x²)^n dx = Σ_j C(n, j) a^{n−j} b^j / (n + j + 1)`, `0 ≤ E ≤ τ`.
/// An alternating series of decreasing terms for `τ < 1`: the truncation error is below
/// the first term left out, `τ^{N+1}/(N+1)!`. Regrouped as `P = Σ_j b^j Q_j(a)`, each
/// `Q_j` in Horner form with the coefficients `(−1)^{n+1} C(n, j) / (n! (n + j + 1))`,
/// `n = j + k`; the `N = 4` polynomials are the `N = 6` ones cut after `n = 4`.
#[inline(always)]
fn series_p<const N: usize>(a: f64, b: f64) -> f64 {
    if N == 4 {
        let q0 = a
            * (0.5
                + a * (-0.16666666666666666
                    + a * (0.041666666666666664 + a * -0.008333333333333333)));
        let q1 = 0.3333333333333333 + a * (-0.25 + a * (0.1 + a * -0.027777777777777776));
        let q2 = -0.1 + a * (0.08333333333333333 + a * -0.03571428571428571);
        let q3 = 0.023809523809523808 + a * -0.020833333333333332;
        let q4 = -0.004629629629629629;
        return q0 + b * (q1 + b * (q2 + b * (q3 + b * q4)));
    }
    let q0 = a
        * (0.5
            + a * (-0.16666666666666666
                + a * (0.041666666666666664
                    + a * (-0.008333333333333333
                        + a * (0.001388888888888889 + a * -0.0001984126984126984)))));
    let q1 = 0.3333333333333333
        + a * (-0.25
            + a * (0.1
                + a * (-0.027777777777777776
                    + a * (0.005952380952380952 + a * -0.0010416666666666667))));
    let q2 = -0.1
        + a * (0.08333333333333333
            + a * (-0.03571428571428571 + a * (0.010416666666666666 + a * -0.0023148148148148147)));
    let q3 = 0.023809523809523808
        + a * (-0.020833333333333332 + a * (0.009259259259259259 + a * -0.002777777777777778));
    let q4 = -0.004629629629629629 + a * (0.004166666666666667 + a * -0.001893939393939394);
    let q5 = 0.0007575757575757576 + a * -0.0006944444444444445;
    let q6 = -0.00010683760683760684;
    q0 + b * (q1 + b * (q2 + b * (q3 + b * (q4 + b * (q5 + b * q6)))))
}

/// `P` and `Q` of the module docs for `E(x) = a x + b x²`, `τ = a + b`, maximum rate `m`,
/// `opacity = 1 − e^{−τ}`. Only `P` is computed; `Q = opacity − P` (its absolute error is
/// then a rounding of `opacity`, about 1e-16, which is what the colour needs).
#[inline(always)]
fn pq(a: f64, b: f64, tau: f64, opacity: f64, m: f64) -> (f64, f64) {
    let p = if tau <= SHORT_SERIES_TAU && m <= 2.0 * SHORT_SERIES_TAU {
        series_p::<4>(a, b)
    } else if tau <= SERIES_TAU && m <= 2.0 * SERIES_TAU {
        series_p::<6>(a, b)
    } else {
        quadrature_p(a, b, m)
    };
    (p, (opacity - p).max(0.0))
}

/// `P` by 3-point Gauss–Legendre on sub-intervals of optical depth ≤ 0.25 (relative error
/// about 1e-10).
#[inline(never)]
fn quadrature_p(a: f64, b: f64, m: f64) -> f64 {
    let n = ((m / 0.25).ceil() as usize).clamp(1, 4096);
    let w = 1.0 / n as f64;
    let mut p = 0.0;
    for j in 0..n {
        let x0 = j as f64 * w;
        let e0 = a * x0 + b * x0 * x0;
        if e0 > 46.0 {
            // e^{-E} < 1e-20 from here on: P gains the rest of the width.
            p += 1.0 - x0;
            break;
        }
        for k in 0..3 {
            let x = x0 + GL_X[k] * w;
            let e = a * x + b * x * x;
            p += GL_W[k] * w * -(-e).exp_m1();
        }
    }
    p
}

/// Premultiplied colour and transmittance of one linear piece whose emission is also scaled
/// by a factor linear along it, `f(x) = fa + (fb − fa) x` (the shadow factor of
/// [`super::shadow`]): `C = ∫₀¹ c(x) f(x) κ(x) h e^{−E(x)} dx`. With the moments
/// `M_k = ∫₀¹ x^k κ h e^{−E} dx` (integrating by parts, `M₀ = 1 − T`, `M₁ = Q`,
/// `M₂ = 1 − T − 2R`, `R = ∫₀¹ x (1 − e^{−E}) dx`) and `c·f` quadratic in `x`:
/// `C = ca·fa·M₀ + (ca·(fb − fa) + (cb − ca)·fa)·M₁ + (cb − ca)(fb − fa)·M₂`, exact up to
/// the evaluation of `P` and `R` (the same series and quadrature as [`integrate_piece`],
/// with the same accuracy). `fa = fb = 1` gives [`integrate_piece`] exactly.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn integrate_piece_scaled(
    h: f64,
    ka: f64,
    kb: f64,
    ca: [f64; 3],
    cb: [f64; 3],
    fa: f64,
    fb: f64,
) -> ([f64; 3], f64) {
    if fa == fb {
        let (c, t) = integrate_piece(h, ka, kb, ca, cb);
        return ([c[0] * fa, c[1] * fa, c[2] * fa], t);
    }
    let a = ka * h;
    let b = 0.5 * (kb - ka) * h;
    let tau = a + b;
    let em = expm1_neg(tau);
    let (o, t) = (-em, 1.0 + em);
    let m = ka.max(kb) * h;
    let df = fb - fa;
    let series = tau <= SERIES_TAU && m <= 2.0 * SERIES_TAU;
    let (p, r) = if series {
        (series_p::<6>(a, b), series_r(a, b))
    } else {
        quadrature_pr(a, b, m)
    };
    let q = (o - p).max(0.0);
    if ca == cb {
        let w = fa * o + df * q;
        return ([ca[0] * w, ca[1] * w, ca[2] * w], t);
    }
    let m2 = (o - 2.0 * r).max(0.0);
    let mut c = [0.0; 3];
    for k in 0..3 {
        let dc = cb[k] - ca[k];
        c[k] = ca[k] * fa * o + (ca[k] * df + dc * fa) * q + dc * df * m2;
    }
    (c, t)
}

/// [`integrate_piece_scaled`] with a colour-independent emission added, linear along the
/// piece, `s(x) = sa + (sb − sa) x` (the shadowed specular term of shaded DVR):
/// `C = ∫₀¹ (c(x) f(x) + s(x)) κ(x) h e^{−E(x)} dx`, the added part `sa·M₀ + (sb − sa)·M₁`
/// from the same moments. `sa = sb = 0` is [`integrate_piece_scaled`] exactly.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn integrate_piece_lit(
    h: f64,
    ka: f64,
    kb: f64,
    ca: [f64; 3],
    cb: [f64; 3],
    fa: f64,
    fb: f64,
    sa: f64,
    sb: f64,
) -> ([f64; 3], f64) {
    if sa == 0.0 && sb == 0.0 {
        return integrate_piece_scaled(h, ka, kb, ca, cb, fa, fb);
    }
    let a = ka * h;
    let b = 0.5 * (kb - ka) * h;
    let tau = a + b;
    let em = expm1_neg(tau);
    let (o, t) = (-em, 1.0 + em);
    let m = ka.max(kb) * h;
    let series = tau <= SERIES_TAU && m <= 2.0 * SERIES_TAU;
    let (p, r) = if series {
        (series_p::<6>(a, b), series_r(a, b))
    } else {
        quadrature_pr(a, b, m)
    };
    let q = (o - p).max(0.0);
    let m2 = (o - 2.0 * r).max(0.0);
    let (df, added) = (fb - fa, sa * o + (sb - sa) * q);
    let mut c = [0.0; 3];
    for k in 0..3 {
        let dc = cb[k] - ca[k];
        c[k] = ca[k] * fa * o + (ca[k] * df + dc * fa) * q + dc * df * m2 + added;
    }
    (c, t)
}

/// `R = ∫₀¹ x (1 − e^{−E(x)}) dx` for `E(x) = a x + b x²` from its moment series
/// `R = Σ_{n≥1} (−1)^{n+1}/n! Σ_j C(n, j) a^{n−j} b^j / (n + j + 2)`, cut after `n = 6`
/// (alternating with decreasing terms for `τ < 1`: truncation below `τ⁷/(2·7!)`, at most
/// 1e-11 at [`SERIES_TAU`]); regrouped as `Σ_j b^j R_j(a)`, each `R_j` in Horner form with
/// the coefficients `(−1)^{n+1} C(n, j) / (n! (n + j + 2))`, `n = j + k`.
#[inline(always)]
fn series_r(a: f64, b: f64) -> f64 {
    let r0 = a
        * (0.3333333333333333
            + a * (-0.125
                + a * (0.03333333333333333
                    + a * (-0.006944444444444444
                        + a * (0.0011904761904761906 + a * -0.00017361111111111112)))));
    let r1 = 0.25
        + a * (-0.2
            + a * (0.08333333333333333
                + a * (-0.023809523809523808
                    + a * (0.005208333333333333 + a * -0.000925925925925926))));
    let r2 = -0.08333333333333333
        + a * (0.07142857142857142
            + a * (-0.03125 + a * (0.009259259259259259 + a * -0.0020833333333333333)));
    let r3 = 0.020833333333333332
        + a * (-0.018518518518518517 + a * (0.008333333333333333 + a * -0.0025252525252525255));
    let r4 = -0.004166666666666667 + a * (0.003787878787878788 + a * -0.001736111111111111);
    let r5 = 0.0006944444444444445 + a * -0.000641025641025641;
    let r6 = -9.92063492063492e-05;
    r0 + b * (r1 + b * (r2 + b * (r3 + b * (r4 + b * (r5 + b * r6)))))
}

/// `P` and `R` (see [`series_r`]) by 3-point Gauss–Legendre on sub-intervals of optical
/// depth ≤ 0.25, as [`quadrature_p`] (the same exponentials for both).
#[inline(never)]
fn quadrature_pr(a: f64, b: f64, m: f64) -> (f64, f64) {
    let n = ((m / 0.25).ceil() as usize).clamp(1, 4096);
    let w = 1.0 / n as f64;
    let (mut p, mut r) = (0.0, 0.0);
    for j in 0..n {
        let x0 = j as f64 * w;
        let e0 = a * x0 + b * x0 * x0;
        if e0 > 46.0 {
            p += 1.0 - x0;
            r += 0.5 * (1.0 - x0 * x0);
            break;
        }
        for k in 0..3 {
            let x = x0 + GL_X[k] * w;
            let e = a * x + b * x * x;
            let g = GL_W[k] * w * -(-e).exp_m1();
            p += g;
            r += g * x;
        }
    }
    (p, r)
}

/// Records the ray distance where the accumulated opacity first reaches a threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthProbe {
    /// Opacity threshold in (0, 1).
    pub threshold: f64,
    /// The distance found, NaN until then.
    pub t: f64,
}

impl DepthProbe {
    /// A probe for `threshold`.
    pub fn new(threshold: f64) -> Self {
        DepthProbe {
            threshold,
            t: f64::NAN,
        }
    }
    /// Called before compositing a piece with accumulated transmittance `acc_t`: finds the
    /// exact distance inside the piece where `1 − acc_t·e^{−E(x)}` reaches the threshold.
    #[inline]
    pub fn piece(&mut self, acc_t: f64, p: &Piece, piece_t: f64) {
        if !self.t.is_nan() || 1.0 - acc_t * piece_t < self.threshold {
            return;
        }
        // Optical depth needed from the piece start: E(x) = a x + b x² = τ*.
        let target = (acc_t / (1.0 - self.threshold)).ln().max(0.0);
        let a = p.ka * p.h;
        let b = 0.5 * (p.kb - p.ka) * p.h;
        let disc = (a * a + 4.0 * b * target).max(0.0);
        let denom = a + disc.sqrt();
        let x = if denom > 0.0 {
            (2.0 * target / denom).clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.t = p.t + x * p.h;
    }
    /// Called when a surface of opacity `op` is composited at `t`.
    #[inline]
    pub fn surface(&mut self, acc_t_before: f64, op: f64, t: f64) {
        if self.t.is_nan() && 1.0 - acc_t_before * (1.0 - op) >= self.threshold {
            self.t = t;
        }
    }
}

/// The exact DVR integrator: a [`SegmentSink`] compositing front to back, with early ray
/// termination when the accumulated opacity reaches `early_termination` (`>= 1` disables).
#[derive(Debug, Clone)]
pub struct ExactDvr<'a> {
    tf: &'a TransferFunction,
    early_termination: f64,
    /// The accumulated colour and transmittance.
    pub acc: Accum,
    /// Optional depth output.
    pub depth: Option<DepthProbe>,
    /// Cells whose segments are dropped unseen (transparent over their scalar range).
    pub transparent: Option<&'a TransparentCells>,
    hint: usize,
}

impl<'a> ExactDvr<'a> {
    /// The opacity at which the ray stops (`>= 1`: never).
    pub fn early_termination(&self) -> f64 {
        self.early_termination
    }
    /// A fresh integrator for one ray.
    pub fn new(tf: &'a TransferFunction, early_termination: f64) -> Self {
        ExactDvr {
            tf,
            early_termination,
            acc: Accum::default(),
            depth: None,
            transparent: None,
            hint: 0,
        }
    }
}

/// One linear piece of a segment between transfer-function knots: it starts at ray distance
/// `t`, has length `h`, extinction `ka → kb` and colour `ca → cb`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    /// Ray distance where the piece starts.
    pub t: f64,
    /// Length (> 0).
    pub h: f64,
    /// κ at the start.
    pub ka: f64,
    /// κ at the end.
    pub kb: f64,
    /// Colour at the start.
    pub ca: [f64; 3],
    /// Colour at the end.
    pub cb: [f64; 3],
}

/// Calls `f(piece)` for each piece of `seg` between transfer-function knots, in ray order,
/// until `f` returns false. Pieces of zero length are skipped. A segment with a NaN scalar
/// at either end is one constant piece of the transfer function's NaN style (none without
/// one).
#[inline]
pub fn for_each_piece(tf: &TransferFunction, seg: &Segment, f: impl FnMut(Piece) -> bool) {
    let mut hint = 0;
    for_each_piece_hint(tf, seg, &mut hint, f)
}

/// [`for_each_piece`] with a piece-index hint carried from segment to segment.
#[inline(always)]
pub fn for_each_piece_hint(
    tf: &TransferFunction,
    seg: &Segment,
    hint: &mut usize,
    mut f: impl FnMut(Piece) -> bool,
) {
    let len = seg.t1 - seg.t0;
    if len.is_nan() || len <= 0.0 {
        return;
    }
    let (s0, s1) = (seg.s0, seg.s1);
    if s0.is_nan() || s1.is_nan() {
        if let Some(n) = tf.nan_style() {
            f(Piece {
                t: seg.t0,
                h: len,
                ka: n.kappa,
                kb: n.kappa,
                ca: n.rgb,
                cb: n.rgb,
            });
        }
        return;
    }
    let lins = tf.lins();
    if s0 == s1 {
        *hint = tf.lin_right_hint(s0, *hint);
        let (c, k) = lins[*hint].at(s0);
        f(Piece {
            t: seg.t0,
            h: len,
            ka: k,
            kb: k,
            ca: c,
            cb: c,
        });
        return;
    }
    let up = s1 > s0;
    // Right limits going up, left limits going down, so steps are crossed, not entered.
    // The hint (the previous segment's last piece) is usually right; the next piece is
    // usually the neighbour. The `_hint` lookups check and fall back to a search.
    let mut j = if up {
        tf.lin_right_hint(s0, *hint)
    } else {
        tf.lin_left_hint(s0, *hint)
    };
    let ds = s1 - s0;
    let mut s = s0;
    let mut t = 0.0;
    for _ in 0..lins.len() + 1 {
        let lin = &lins[j];
        let end = if up { lin.hi.min(s1) } else { lin.lo.max(s1) };
        let last = end == s1;
        let t_end = if last {
            len
        } else {
            ((end - s0) / ds * len).clamp(t, len)
        };
        let h = t_end - t;
        if h > 0.0 {
            let (ca, ka) = lin.at(s);
            let (cb, kb) = lin.at(end);
            if !f(Piece {
                t: seg.t0 + t,
                h,
                ka,
                kb,
                ca,
                cb,
            }) {
                return;
            }
        }
        if last {
            *hint = j;
            return;
        }
        s = end;
        t = t_end;
        j = if up {
            tf.lin_right_hint(s, j + 1)
        } else {
            tf.lin_left_hint(s, j.wrapping_sub(1))
        };
    }
}

impl ExactDvr<'_> {
    /// The piece the whole segment lies in, when that is the hinted piece (the common case:
    /// along a ray the scalar changes little from tet to tet). `None` when the segment is
    /// empty, spans a knot, or the hint is wrong. For a non-constant segment both endpoints
    /// may sit on the piece's ends (the open interval between them lies inside, and the
    /// values at the ends are the limits from inside, which is what the general splitter
    /// takes); a constant one must satisfy `lo <= s < hi`, as `lin_right` would.
    #[inline(always)]
    fn single_piece(&self, seg: &Segment) -> Option<Piece> {
        let lin = self.tf.lins().get(self.hint)?;
        let (lo, hi) = if seg.s0 <= seg.s1 {
            (seg.s0, seg.s1)
        } else {
            (seg.s1, seg.s0)
        };
        let h = seg.t1 - seg.t0;
        let inside = lin.lo <= lo && (hi < lin.hi || (lo < hi && hi <= lin.hi));
        // `h > 0.0` is false for NaN too.
        if !(inside && h > 0.0) {
            return None;
        }
        let (ca, ka) = lin.at(seg.s0);
        let (cb, kb) = lin.at(seg.s1);
        Some(Piece {
            t: seg.t0,
            h,
            ka,
            kb,
            ca,
            cb,
        })
    }

    /// Composite one piece; `Stop` once saturated.
    #[inline(always)]
    fn piece(&mut self, p: &Piece) -> Flow {
        if p.ka == 0.0 && p.kb == 0.0 {
            // Fully transparent piece: nothing is emitted or absorbed.
            return Flow::Continue;
        }
        let (c, t) = integrate_piece(p.h, p.ka, p.kb, p.ca, p.cb);
        if let Some(d) = self.depth.as_mut() {
            d.piece(self.acc.transmittance, p, t);
        }
        self.acc.add(c, t);
        if self.acc.saturated(self.early_termination) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }

    /// The general case: split `seg` at transfer-function knots (kept out of line so that
    /// the single-piece path inlines into the walk).
    #[inline(never)]
    fn split_segment(&mut self, seg: &Segment) -> Flow {
        let mut flow = Flow::Continue;
        let tf = self.tf;
        let mut hint = self.hint;
        for_each_piece_hint(tf, seg, &mut hint, |p| {
            flow = self.piece(&p);
            flow == Flow::Continue
        });
        self.hint = hint;
        flow
    }
}

impl SegmentSink for ExactDvr<'_> {
    #[inline(always)]
    fn segment(&mut self, seg: &Segment) -> Flow {
        if self.transparent.is_some_and(|m| m.contains(seg.cell)) {
            return Flow::Continue;
        }
        match self.single_piece(seg) {
            Some(p) => self.piece(&p),
            None => self.split_segment(seg),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute-force reference: fine midpoint rule on the continuous integral.
    fn reference(h: f64, ka: f64, kb: f64, ca: [f64; 3], cb: [f64; 3]) -> ([f64; 3], f64) {
        let n = 200_000;
        let dt = h / n as f64;
        let mut tau = 0.0;
        let mut c = [0.0; 3];
        for i in 0..n {
            let x = (i as f64 + 0.5) / n as f64;
            let k = ka + (kb - ka) * x;
            let tm = (-(tau + 0.5 * k * dt)).exp();
            for j in 0..3 {
                c[j] += (ca[j] + (cb[j] - ca[j]) * x) * k * tm * dt;
            }
            tau += k * dt;
        }
        (c, (-tau).exp())
    }

    #[test]
    fn piece_matches_reference() {
        for &(h, ka, kb) in &[
            (1.0, 0.0, 3.0),
            (0.01, 2.0, 0.0),
            (5.0, 10.0, 0.1),
            (0.3, 1e-6, 2e-6),
            (2.0, 40.0, 40.0),
        ] {
            let (ca, cb) = ([1.0, 0.2, 0.0], [0.0, 0.7, 1.0]);
            let (c, t) = integrate_piece(h, ka, kb, ca, cb);
            let (rc, rt) = reference(h, ka, kb, ca, cb);
            assert!((t - rt).abs() < 1e-9, "T {t} vs {rt}");
            for k in 0..3 {
                assert!(
                    (c[k] - rc[k]).abs() < 1e-7 * (1.0 + rc[k]),
                    "C {c:?} vs {rc:?} for {h} {ka} {kb}"
                );
            }
            // Energy: C <= max colour * (1 - T).
            assert!(c.iter().all(|&x| x <= (1.0 - t) + 1e-12));
        }
    }

    #[test]
    fn series_and_quadrature_agree() {
        // Just below and above the series threshold, both branches match the reference.
        for &(h, ka, kb) in &[
            (0.099, 1.0, 0.0),
            (0.05, 0.0, 3.99),
            (0.1, 0.5, 1.5),
            (0.02, 4.9, 0.1),
            (0.101, 1.0, 0.99),
            (0.018, 1.0, 1.0),
            (0.01, 0.0, 3.7),
            (0.019, 2.0, 0.0),
        ] {
            let (ca, cb) = ([1.0, 0.0, 0.5], [0.0, 1.0, 0.5]);
            let (c, _) = integrate_piece(h, ka, kb, ca, cb);
            let (rc, _) = reference(h, ka, kb, ca, cb);
            for k in 0..3 {
                // Series truncation bound: τ⁷/5040 ≤ 2e-11 at τ = 0.1.
                assert!(
                    (c[k] - rc[k]).abs() < 1e-10,
                    "{h} {ka} {kb}: {c:?} vs {rc:?}"
                );
            }
        }
    }

    #[test]
    fn short_series_within_its_bound() {
        // At and below the short series' threshold, cutting after n = 4 moves P by less
        // than the stated bound τ⁵/120 ≤ 2e-11.
        for &(a, b) in &[
            (0.019, 0.0),
            (0.0, 0.019),
            (0.038, -0.019),
            (0.01, 0.009),
            (0.002, 0.0001),
        ] {
            let tau: f64 = a + b;
            let (p4, p6) = (series_p::<4>(a, b), series_p::<6>(a, b));
            let bound = tau.powi(5) / 120.0;
            assert!((p4 - p6).abs() <= bound, "{a} {b}: {p4} vs {p6}");
            assert!(bound <= 2.1e-11);
        }
    }

    #[test]
    fn fast_expm1_matches_libm() {
        for i in 0..=2000 {
            let x = i as f64 * 1e-4;
            let (a, b) = (expm1_neg(x), (-x).exp_m1());
            assert!(
                (a - b).abs() <= 2.0 * f64::EPSILON * b.abs(),
                "{x}: {a} vs {b}"
            );
        }
    }

    /// Brute-force reference of the scaled piece: midpoint rule.
    #[allow(clippy::too_many_arguments)]
    fn reference_scaled(
        h: f64,
        ka: f64,
        kb: f64,
        ca: [f64; 3],
        cb: [f64; 3],
        fa: f64,
        fb: f64,
    ) -> [f64; 3] {
        let n = 200_000;
        let dt = h / n as f64;
        let mut tau = 0.0;
        let mut c = [0.0; 3];
        for i in 0..n {
            let x = (i as f64 + 0.5) / n as f64;
            let k = ka + (kb - ka) * x;
            let f = fa + (fb - fa) * x;
            let tm = (-(tau + 0.5 * k * dt)).exp();
            for j in 0..3 {
                c[j] += (ca[j] + (cb[j] - ca[j]) * x) * f * k * tm * dt;
            }
            tau += k * dt;
        }
        c
    }

    #[test]
    fn scaled_piece_matches_reference() {
        // Series branch (thin), quadrature branch, the early break (opaque), constant colour.
        for &(h, ka, kb, fa, fb) in &[
            (0.05, 0.0, 3.0, 0.2, 1.0),
            (0.01, 1.0, 1.0, 1.0, 0.3),
            (0.09, 2.0, 0.1, 0.0, 1.0),
            (1.0, 0.0, 3.0, 0.9, 0.1),
            (5.0, 10.0, 0.1, 0.5, 0.6),
            (2.0, 40.0, 40.0, 0.0, 1.0),
            (0.3, 1e-6, 2e-6, 1.0, 0.0),
        ] {
            for (ca, cb) in [
                ([1.0, 0.2, 0.0], [0.0, 0.7, 1.0]),
                ([0.4, 0.4, 0.4], [0.4, 0.4, 0.4]),
            ] {
                let (c, t) = integrate_piece_scaled(h, ka, kb, ca, cb, fa, fb);
                let rc = reference_scaled(h, ka, kb, ca, cb, fa, fb);
                let (_, rt) = reference(h, ka, kb, ca, cb);
                assert!((t - rt).abs() < 1e-9, "T {t} vs {rt}");
                for k in 0..3 {
                    // The midpoint reference is good to about 1e-9 here; the closed form
                    // to 1e-10.
                    assert!(
                        (c[k] - rc[k]).abs() < 1e-8 * (1.0 + rc[k]),
                        "C {c:?} vs {rc:?} for {h} {ka} {kb} {fa} {fb}"
                    );
                }
            }
        }
        // A constant factor is the plain piece scaled.
        let (c1, t1) = integrate_piece(0.7, 0.3, 2.0, [1.0, 0.0, 0.5], [0.0, 1.0, 0.5]);
        let (c2, t2) =
            integrate_piece_scaled(0.7, 0.3, 2.0, [1.0, 0.0, 0.5], [0.0, 1.0, 0.5], 1.0, 1.0);
        assert_eq!((c1, t1), (c2, t2));
    }

    /// The piece with an added linear emission against the midpoint rule: `c·f + s` is the
    /// reference of colour `c·f` plus that of a grey `s` (both through `reference_scaled`),
    /// on the series, quadrature and opaque branches; no added part is the scaled piece.
    #[test]
    fn lit_piece_matches_reference() {
        for &(h, ka, kb, fa, fb, sa, sb) in &[
            (0.05, 0.0, 3.0, 0.2, 1.0, 0.1, 0.4),
            (1.0, 0.0, 3.0, 0.9, 0.1, 0.3, 0.0),
            (5.0, 10.0, 0.1, 0.5, 0.6, 0.0, 0.2),
            (2.0, 40.0, 40.0, 0.0, 1.0, 0.5, 0.5),
        ] {
            let (ca, cb) = ([1.0, 0.2, 0.0], [0.0, 0.7, 1.0]);
            let (c, t) = integrate_piece_lit(h, ka, kb, ca, cb, fa, fb, sa, sb);
            let rc = reference_scaled(h, ka, kb, ca, cb, fa, fb);
            let rs = reference_scaled(h, ka, kb, [1.0; 3], [1.0; 3], sa, sb);
            let (_, rt) = reference(h, ka, kb, ca, cb);
            assert!((t - rt).abs() < 1e-9, "T {t} vs {rt}");
            for k in 0..3 {
                let want = rc[k] + rs[k];
                assert!(
                    (c[k] - want).abs() < 1e-8 * (1.0 + want),
                    "C {c:?} vs {want} for {h} {ka} {kb}"
                );
            }
            let plain = integrate_piece_lit(h, ka, kb, ca, cb, fa, fb, 0.0, 0.0);
            assert_eq!(plain, integrate_piece_scaled(h, ka, kb, ca, cb, fa, fb));
        }
    }

    #[test]
    fn constant_is_closed_form() {
        let (c, t) = integrate_piece(2.0, 0.7, 0.7, [0.5; 3], [0.5; 3]);
        assert!((t - (-1.4f64).exp()).abs() < 1e-15);
        assert!((c[0] - 0.5 * (1.0 - (-1.4f64).exp())).abs() < 1e-15);
    }
}
