//! Pre-integrated DVR: one table lookup per segment instead of the closed form of
//! [`super::dvr`].
//!
//! **The table.** For a segment whose scalar goes linearly from `s_f` (front) to `s_b`
//! (back) over a length `L`, the exact emission–absorption integral of [`super::ExactDvr`]
//! gives a transmittance `T` and a premultiplied colour `C`. Both are tabulated from that
//! same exact integrator (colour, extinction, opacity model and unit distance of the
//! transfer function all enter through κ(s) and rgb(s)), in two parts:
//! - `K(s_f, s_b)`: the mean extinction over the scalar interval,
//!   `K = (1/(s_b − s_f)) ∫ κ ds` (κ(s_f) when `s_f = s_b`), so that the segment's optical
//!   depth is exactly `τ = L·K` and `T = e^{−τ}`: a 2-D table, interpolated bilinearly;
//! - `W(s_f, s_b, τ) = C / (1 − T)`: the opacity-weighted mean colour of the segment, which
//!   depends on the length only through its optical depth `τ`. A 3-D table over `s_f`,
//!   `s_b` and the depth coordinate `u = τ / (1 + τ) ∈ [0, 1]` (`u = 0`: the thin limit
//!   `∫ c κ ds / ∫ κ ds`; `u = 1`: the opaque limit, the colour where the segment's
//!   extinction starts), interpolated trilinearly.
//!
//! A lookup is `τ = L·K`, `α = 1 − e^{−τ}`, `C = α·W`, `T = 1 − α`. Indexing by optical
//! depth instead of length needs no bound on the segment length (any mesh, any clip) and
//! spends the table's resolution where the colour changes (`W` is smooth in `u` up to
//! `u = 1`, where it varies as `1/τ`); `C ≤ 1 − T` holds for every entry (`W` is a mean of
//! colours), so the lookup never creates energy.
//!
//! The scalar axes span the transfer function's knots `[lo, hi]` with `n` points each; the
//! depth axis has `m` points, `u_k = k/(m − 1)`. Parts of a segment outside `[lo, hi]` are
//! integrated in closed form with the transfer function's constant extension there (the
//! exact integrator's clamping), so only the part inside is looked up. NaN scalars take the
//! transfer function's NaN style, as in the exact integrator.
//!
//! **Error.** On the grid's scalars the table is the exact integral (up to f32 rounding,
//! 6e-8 relative); between them the error of bilinear interpolation: second order in the
//! spacing `Δs = (hi − lo)/(n − 1)` where the transfer function is smooth, first order in a
//! cell of the grid that a knot crosses (κ and rgb have a kink there). Along `u` the error
//! is second order in `1/(m − 1)` except in the last interval (the `1/τ` approach to the
//! opaque limit). The tests check a stated bound and that it shrinks with the resolution.
//!
//! Reference: K. Engel, M. Kraus, T. Ertl, "High-quality pre-integrated volume rendering
//! using hardware-accelerated pixel shading", Graphics Hardware 2001 (the `(s_f, s_b, L)`
//! table); S. Röttger, M. Kraus, T. Ertl, "Hardware-accelerated volume and isosurface
//! rendering based on cell-projection", IEEE Visualization 2000.

use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use super::dvr::{expm1_neg, for_each_piece, integrate_piece, DepthProbe, Piece};
use super::skip::TransparentCells;
use super::{Accum, Flow, Segment, SegmentSink};
use crate::base::error::{Error, Result};
use crate::base::transfer::TransferFunction;

/// The resolution of a pre-integration table: points along each scalar axis (front and
/// back) and along the optical-depth axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PreintResolution {
    /// Points on each scalar axis, spanning the transfer function's knots (2 to
    /// [`MAX_PREINT_SCALARS`]; default 128).
    pub scalars: u32,
    /// Points on the optical-depth axis `u = τ/(1 + τ)` (2 to [`MAX_PREINT_DEPTHS`];
    /// default 32).
    pub depths: u32,
}

impl Default for PreintResolution {
    fn default() -> Self {
        PreintResolution {
            scalars: 128,
            depths: 32,
        }
    }
}

/// Most points on a scalar axis of the table.
pub const MAX_PREINT_SCALARS: u32 = 1024;
/// Most points on the optical-depth axis of the table.
pub const MAX_PREINT_DEPTHS: u32 = 256;
/// Most bytes one table may take (64 MiB).
pub const MAX_PREINT_BYTES: u64 = 64 << 20;

impl PreintResolution {
    /// The table's size in bytes: `n²·m` colours of 3 f32 and `n²` extinctions of one f32.
    pub fn bytes(&self) -> u64 {
        let n = self.scalars as u64;
        n * n * (self.depths as u64 * 12 + 4)
    }

    /// Check the ranges and the byte budget; errors name `path` (the scene's
    /// `"preintegration"`) and the key.
    pub fn check(&self, path: &str) -> Result<()> {
        if !(2..=MAX_PREINT_SCALARS).contains(&self.scalars) {
            return Err(Error::scene(
                format!("{path}.scalars"),
                format!(
                    "{} must be 2 to {MAX_PREINT_SCALARS} (points on each scalar axis)",
                    self.scalars
                ),
            ));
        }
        if !(2..=MAX_PREINT_DEPTHS).contains(&self.depths) {
            return Err(Error::scene(
                format!("{path}.depths"),
                format!(
                    "{} must be 2 to {MAX_PREINT_DEPTHS} (points on the optical-depth axis)",
                    self.depths
                ),
            ));
        }
        let b = self.bytes();
        if b > MAX_PREINT_BYTES {
            return Err(Error::scene(
                path,
                format!(
                    "{}² × {} entries take {:.1} MiB, more than the {} MiB a table may take: lower 'scalars' or 'depths'",
                    self.scalars,
                    self.depths,
                    b as f64 / (1 << 20) as f64,
                    MAX_PREINT_BYTES >> 20
                ),
            ));
        }
        Ok(())
    }
}

/// A segment's integral stops once the transmittance in front is below this (what lies
/// behind moves the colour by less than that, far below the table's f32 rounding).
const OPAQUE_T: f64 = 1e-9;

/// [`integrate_piece`] to the table's precision (absolute error about 1e-9, below the
/// f32 rounding of 6e-8): the exact integrator itself below optical depth 0.5, above it
/// 4-point Gauss–Legendre on sub-intervals of optical depth ≤ 1 (relative error
/// `(4!)⁴/(9·(8!)³) ≈ 6e-10` per sub-interval of the exponential) and nothing beyond
/// optical depth 20 (`e^{−20} = 2e-9`). Fewer exponentials than the renderer's quadrature
/// (which aims at 1e-10), which matters at the opaque end of the depth axis.
fn table_piece(h: f64, ka: f64, kb: f64, ca: [f64; 3], cb: [f64; 3]) -> ([f64; 3], f64) {
    let a = ka * h;
    let b = 0.5 * (kb - ka) * h;
    let tau = a + b;
    let m = ka.max(kb) * h;
    if m <= 0.5 || ca == cb {
        return integrate_piece(h, ka, kb, ca, cb);
    }
    // Gauss–Legendre nodes and weights on [0, 1].
    const X: [f64; 4] = [
        0.069_431_844_202_973_7,
        0.330_009_478_207_571_9,
        0.669_990_521_792_428_1,
        0.930_568_155_797_026_3,
    ];
    const W: [f64; 4] = [
        0.173_927_422_568_726_9,
        0.326_072_577_431_273_1,
        0.326_072_577_431_273_1,
        0.173_927_422_568_726_9,
    ];
    let n = (m.ceil() as usize).clamp(1, 4096);
    let w = 1.0 / n as f64;
    let mut p = 0.0;
    for j in 0..n {
        let x0 = j as f64 * w;
        if a * x0 + b * x0 * x0 > 20.0 {
            p += 1.0 - x0;
            break;
        }
        for k in 0..4 {
            let x = x0 + X[k] * w;
            p += W[k] * w * -(-(a * x + b * x * x)).exp_m1();
        }
    }
    let em = expm1_neg(tau);
    let (o, t) = (-em, 1.0 + em);
    let q = (o - p).max(0.0);
    (
        [
            ca[0] * p + cb[0] * q,
            ca[1] * p + cb[1] * q,
            ca[2] * p + cb[2] * q,
        ],
        t,
    )
}

/// A pre-integration table of one transfer function (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct PreintTable {
    /// The transfer function it tabulates (the cache's key).
    tf: TransferFunction,
    res: PreintResolution,
    /// Lowest knot scalar.
    lo: f64,
    /// Highest knot scalar.
    hi: f64,
    /// `(n − 1)/(hi − lo)` (0 when `hi = lo`).
    inv_ds: f64,
    /// `K[i·n + j]`, per world unit (f32).
    kappa: Vec<f32>,
    /// `W[((i·n + j)·m + k)·3 + c]` (f32).
    color: Vec<f32>,
    /// Colour and κ below `lo` (the constant extension).
    below: ([f64; 3], f64),
    /// Colour and κ above `hi`.
    above: ([f64; 3], f64),
}

/// The exact integral of the segment `s_f → s_b` at unit length, as the table needs it.
struct Pair {
    /// The pieces at unit length (fractions of the segment).
    pieces: Vec<Piece>,
    /// Optical depth at unit length: `K`.
    k: f64,
}

impl Pair {
    fn new(tf: &TransferFunction, sf: f64, sb: f64) -> Pair {
        let seg = Segment {
            t0: 0.0,
            t1: 1.0,
            s0: sf,
            s1: sb,
            cell: 0,
        };
        let mut pieces = Vec::new();
        for_each_piece(tf, &seg, |p| {
            pieces.push(p);
            true
        });
        let k = pieces.iter().map(|p| 0.5 * (p.ka + p.kb) * p.h).sum();
        Pair { pieces, k }
    }

    /// `W` at optical depth `tau` (> 0, finite): `C/(1 − T)` of the exact integrator with
    /// the segment scaled to length `tau / K`.
    fn mean_color(&self, tau: f64) -> [f64; 3] {
        let len = tau / self.k;
        let mut acc = Accum::default();
        for p in &self.pieces {
            if p.ka == 0.0 && p.kb == 0.0 {
                continue;
            }
            let (c, t) = table_piece(p.h * len, p.ka, p.kb, p.ca, p.cb);
            acc.add(c, t);
            if acc.transmittance < OPAQUE_T {
                break;
            }
        }
        let a = acc.alpha();
        acc.color.map(|x| (x / a).clamp(0.0, 1.0))
    }

    /// The thin limit `∫ c κ dx / ∫ κ dx` (closed form per linear piece).
    fn thin_color(&self) -> [f64; 3] {
        let mut c = [0.0; 3];
        for p in &self.pieces {
            for (ch, x) in c.iter_mut().enumerate() {
                *x += p.h
                    * (p.ca[ch] * (p.ka / 3.0 + p.kb / 6.0) + p.cb[ch] * (p.ka / 6.0 + p.kb / 3.0));
            }
        }
        c.map(|x| (x / self.k).clamp(0.0, 1.0))
    }

    /// The opaque limit: the colour where the extinction starts.
    fn opaque_color(&self) -> [f64; 3] {
        self.pieces
            .iter()
            .find(|p| p.ka > 0.0 || p.kb > 0.0)
            .map_or([0.0; 3], |p| p.ca)
    }
}

impl PreintTable {
    /// The table of `tf` at `res` (checked first: errors name `path`, the scene's
    /// `"preintegration"`). Built in parallel; each entry is the exact integrator's.
    pub fn build(tf: &TransferFunction, res: PreintResolution, path: &str) -> Result<PreintTable> {
        res.check(path)?;
        let (lo, hi) = tf.range();
        let n = res.scalars as usize;
        let m = res.depths as usize;
        let ds = (hi - lo) / (n - 1) as f64;
        let inv_ds = if hi > lo {
            (n - 1) as f64 / (hi - lo)
        } else {
            0.0
        };
        let s_of = |i: usize| if i + 1 == n { hi } else { lo + i as f64 * ds };
        let rows: Vec<(Vec<f32>, Vec<f32>)> = (0..n)
            .into_par_iter()
            .map(|i| {
                let mut kap = Vec::with_capacity(n);
                let mut col = Vec::with_capacity(n * m * 3);
                for j in 0..n {
                    let pair = Pair::new(tf, s_of(i), s_of(j));
                    kap.push(pair.k as f32);
                    if pair.k <= 0.0 {
                        col.extend(std::iter::repeat_n(0.0f32, m * 3));
                        continue;
                    }
                    for k in 0..m {
                        let c = if k == 0 {
                            pair.thin_color()
                        } else if k + 1 == m {
                            pair.opaque_color()
                        } else {
                            let u = k as f64 / (m - 1) as f64;
                            pair.mean_color(u / (1.0 - u))
                        };
                        col.extend(c.map(|x| x as f32));
                    }
                }
                (kap, col)
            })
            .collect();
        let mut kappa = Vec::with_capacity(n * n);
        let mut color = Vec::with_capacity(n * n * m * 3);
        for (k, c) in rows {
            kappa.extend(k);
            color.extend(c);
        }
        let lins = tf.lins();
        let (first, last) = (&lins[0], &lins[lins.len() - 1]);
        Ok(PreintTable {
            tf: tf.clone(),
            res,
            lo,
            hi,
            inv_ds,
            kappa,
            color,
            below: first.at(lo),
            above: last.at(hi),
        })
    }

    /// The table of `tf` at `res`, from a one-entry cache shared by every render of the
    /// process (an animation or a session that keeps its transfer function builds its
    /// table once); built and cached when the last table was of another function or
    /// resolution. Errors as [`PreintTable::build`].
    pub fn cached(
        tf: &TransferFunction,
        res: PreintResolution,
        path: &str,
    ) -> Result<Arc<PreintTable>> {
        static LAST: Mutex<Option<Arc<PreintTable>>> = Mutex::new(None);
        let hit = LAST
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .as_ref()
            .filter(|t| t.res == res && t.tf == *tf)
            .cloned();
        if let Some(t) = hit {
            return Ok(t);
        }
        let t = Arc::new(PreintTable::build(tf, res, path)?);
        *LAST.lock().unwrap_or_else(|e| e.into_inner()) = Some(t.clone());
        Ok(t)
    }

    /// The resolution.
    pub fn resolution(&self) -> PreintResolution {
        self.res
    }

    /// Bytes held by the table.
    pub fn bytes(&self) -> u64 {
        ((self.kappa.len() + self.color.len()) * 4) as u64
    }

    /// The scalar range `[lo, hi]` the table spans (the transfer function's knots).
    pub fn range(&self) -> (f64, f64) {
        (self.lo, self.hi)
    }

    /// Premultiplied colour and transmittance of a segment of length `len` (≥ 0) whose
    /// scalar goes linearly from `sf` to `sb`, both in `[lo, hi]`.
    #[inline(always)]
    pub fn lookup(&self, sf: f64, sb: f64, len: f64) -> ([f64; 3], f64) {
        let n = self.res.scalars as usize;
        // Truncation, not `floor` (a libm call without SSE4.1): the coordinates are ≥ 0.
        let xf = ((sf - self.lo) * self.inv_ds).max(0.0);
        let xb = ((sb - self.lo) * self.inv_ds).max(0.0);
        let i = (xf as usize).min(n - 2);
        let j = (xb as usize).min(n - 2);
        let (wx, wy) = (xf - i as f64, xb - j as f64);
        let r0 = i * n + j;
        let r1 = r0 + n;
        let kap = &self.kappa;
        let k0 = kap[r0] as f64 + wy * (kap[r0 + 1] as f64 - kap[r0] as f64);
        let k1 = kap[r1] as f64 + wy * (kap[r1 + 1] as f64 - kap[r1] as f64);
        let tau = (k0 + wx * (k1 - k0)) * len;
        if tau.is_nan() || tau <= 0.0 {
            return ([0.0; 3], 1.0);
        }
        let em = expm1_neg(tau);
        let alpha = -em;
        let m = self.res.depths as usize;
        let z = tau / (1.0 + tau) * (m - 1) as f64;
        let k = (z as usize).min(m - 2);
        let wz = z - k as f64;
        let col = &self.color;
        // The four (s_f, s_b) corners, each two depth points (6 consecutive f32).
        let at = |r: usize| {
            let b = (r * m + k) * 3;
            let e = &col[b..b + 6];
            [
                e[0] as f64 + wz * (e[3] as f64 - e[0] as f64),
                e[1] as f64 + wz * (e[4] as f64 - e[1] as f64),
                e[2] as f64 + wz * (e[5] as f64 - e[2] as f64),
            ]
        };
        let (c00, c01, c10, c11) = (at(r0), at(r0 + 1), at(r1), at(r1 + 1));
        let mut c = [0.0; 3];
        for ch in 0..3 {
            let a = c00[ch] + wy * (c01[ch] - c00[ch]);
            let b = c10[ch] + wy * (c11[ch] - c10[ch]);
            c[ch] = (a + wx * (b - a)) * alpha;
        }
        (c, 1.0 + em)
    }

    /// Like [`PreintTable::lookup`] for any finite scalars: the parts of the segment below
    /// `lo` or above `hi` are constant media of the transfer function's extensions (closed
    /// form), the part inside is looked up. `f(c, t)` gets each part in ray order until it
    /// returns false.
    #[inline(always)]
    pub fn segment_parts(
        &self,
        sf: f64,
        sb: f64,
        len: f64,
        mut f: impl FnMut([f64; 3], f64) -> bool,
    ) {
        let (lo, hi) = (self.lo, self.hi);
        if sf >= lo && sf <= hi && sb >= lo && sb <= hi {
            let (c, t) = self.lookup(sf, sb, len);
            f(c, t);
            return;
        }
        self.clamped_parts(sf, sb, len, f)
    }

    /// [`PreintTable::segment_parts`] for a segment reaching outside `[lo, hi]` (kept out
    /// of line: the lookup inlines into the walk).
    #[inline(never)]
    fn clamped_parts(&self, sf: f64, sb: f64, len: f64, mut f: impl FnMut([f64; 3], f64) -> bool) {
        let (lo, hi) = (self.lo, self.hi);
        let constant = |(rgb, k): ([f64; 3], f64), h: f64| {
            let em = expm1_neg(k * h);
            (rgb.map(|x| -x * em), 1.0 + em)
        };
        // Fractions of the segment where the scalar passes lo and hi (in ray order).
        let ds = sb - sf;
        let x_at = |s: f64| {
            let x = (s - sf) / ds;
            if x.is_nan() {
                0.0
            } else {
                x.clamp(0.0, 1.0)
            }
        };
        let (xa, xb) = if ds >= 0.0 {
            (x_at(lo), x_at(hi))
        } else {
            (x_at(hi), x_at(lo))
        };
        // [0, xa): the side sf is on (below when rising), [xa, xb]: inside, (xb, 1]: the
        // other side.
        let (first, last) = if ds >= 0.0 {
            (self.below, self.above)
        } else {
            (self.above, self.below)
        };
        if xa > 0.0 {
            let (c, t) = constant(first, xa * len);
            if !f(c, t) {
                return;
            }
        }
        if xb > xa {
            let s0 = (sf + xa * ds).clamp(lo, hi);
            let s1 = (sf + xb * ds).clamp(lo, hi);
            let (c, t) = self.lookup(s0, s1, (xb - xa) * len);
            if !f(c, t) {
                return;
            }
        }
        if xb < 1.0 {
            let (c, t) = constant(last, (1.0 - xb) * len);
            f(c, t);
        }
    }
}

/// The pre-integrated DVR integrator: a [`SegmentSink`] compositing front to back one
/// table lookup per segment, with early ray termination at `early_termination` (`>= 1`
/// disables), the same empty-space skipping and NaN handling as [`super::ExactDvr`]. The
/// depth output (when asked for) is found by replaying, with the exact integrator, the one
/// segment in which the accumulated opacity passes the threshold.
#[derive(Debug, Clone)]
pub struct PreintDvr<'a> {
    tf: &'a TransferFunction,
    table: &'a PreintTable,
    early_termination: f64,
    /// The accumulated colour and transmittance.
    pub acc: Accum,
    /// Optional depth output.
    pub depth: Option<DepthProbe>,
    /// Cells whose segments are dropped unseen (transparent over their scalar range).
    pub transparent: Option<&'a TransparentCells>,
}

impl<'a> PreintDvr<'a> {
    /// A fresh integrator for one ray; `table` must be `tf`'s.
    pub fn new(tf: &'a TransferFunction, table: &'a PreintTable, early_termination: f64) -> Self {
        PreintDvr {
            tf,
            table,
            early_termination,
            acc: Accum::default(),
            depth: None,
            transparent: None,
        }
    }
    /// The opacity at which the ray stops (`>= 1`: never).
    pub fn early_termination(&self) -> f64 {
        self.early_termination
    }

    /// Find the depth inside `seg` (the accumulated transmittance before it `acc_t`) with
    /// the exact pieces; the segment's end when the exact integral does not pass the
    /// threshold there (the table's opacity differs slightly).
    #[inline(never)]
    fn find_depth(&mut self, seg: &Segment, acc_t: f64) {
        let Some(d) = self.depth.as_mut() else {
            return;
        };
        let mut t_acc = acc_t;
        for_each_piece(self.tf, seg, |p| {
            let (_, pt) = integrate_piece(p.h, p.ka, p.kb, p.ca, p.cb);
            d.piece(t_acc, &p, pt);
            t_acc *= pt;
            d.t.is_nan()
        });
        if d.t.is_nan() {
            d.t = seg.t1;
        }
    }

    #[inline(always)]
    fn add(&mut self, c: [f64; 3], t: f64) -> Flow {
        self.acc.add(c, t);
        if self.acc.saturated(self.early_termination) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

impl SegmentSink for PreintDvr<'_> {
    #[inline(always)]
    fn segment(&mut self, seg: &Segment) -> Flow {
        if self.transparent.is_some_and(|m| m.contains(seg.cell)) {
            return Flow::Continue;
        }
        let len = seg.t1 - seg.t0;
        if len.is_nan() || len <= 0.0 {
            return Flow::Continue;
        }
        let acc_t = self.acc.transmittance;
        let flow = if seg.s0.is_nan() || seg.s1.is_nan() {
            match self.tf.nan_style() {
                Some(n) if n.kappa > 0.0 => {
                    let em = expm1_neg(n.kappa * len);
                    self.add(n.rgb.map(|x| -x * em), 1.0 + em)
                }
                _ => Flow::Continue,
            }
        } else {
            let mut flow = Flow::Continue;
            let table = self.table;
            table.segment_parts(seg.s0, seg.s1, len, |c, t| {
                flow = self.add(c, t);
                flow == Flow::Continue
            });
            flow
        };
        if let Some(d) = &self.depth {
            if d.t.is_nan() && self.acc.alpha() >= d.threshold {
                self.find_depth(seg, acc_t);
            }
        }
        flow
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::transfer::OpacityModel;
    use crate::integrate::ExactDvr;

    fn tf() -> TransferFunction {
        TransferFunction::from_points(
            &[
                [0.0, 0.1, 0.1, 0.6, 0.0],
                [0.3, 0.1, 0.6, 0.9, 0.2],
                [0.55, 0.2, 0.9, 0.3, 0.05],
                [0.8, 1.0, 0.85, 0.1, 0.6],
                [1.2, 1.0, 0.15, 0.05, 0.9],
            ],
            0.35,
            OpacityModel::Attenuation,
            "tf",
        )
        .unwrap()
    }

    fn exact(tf: &TransferFunction, sf: f64, sb: f64, len: f64) -> [f64; 4] {
        let mut d = ExactDvr::new(tf, 1.0);
        d.segment(&Segment {
            t0: 0.0,
            t1: len,
            s0: sf,
            s1: sb,
            cell: 0,
        });
        d.acc.rgba()
    }

    fn preint(table: &PreintTable, tf: &TransferFunction, sf: f64, sb: f64, len: f64) -> [f64; 4] {
        let mut d = PreintDvr::new(tf, table, 1.0);
        d.segment(&Segment {
            t0: 0.0,
            t1: len,
            s0: sf,
            s1: sb,
            cell: 0,
        });
        d.acc.rgba()
    }

    fn max_diff(a: [f64; 4], b: [f64; 4]) -> f64 {
        (0..4).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
    }

    /// On grid scalars the lookup is the exact integral at the depth points, to f32.
    #[test]
    fn grid_points_are_exact() {
        let tf = tf();
        let res = PreintResolution {
            scalars: 13,
            depths: 9,
        };
        let t = PreintTable::build(&tf, res, "preintegration").unwrap();
        let ds = 1.2 / 12.0;
        for i in 0..13 {
            for j in 0..13 {
                let (sf, sb) = (i as f64 * ds, j as f64 * ds);
                let pair = Pair::new(&tf, sf, sb);
                if pair.k == 0.0 {
                    assert_eq!(preint(&t, &tf, sf, sb, 1.0), [0.0; 4]);
                    continue;
                }
                for k in 1..8 {
                    let u = k as f64 / 8.0;
                    let len = u / (1.0 - u) / pair.k;
                    let d = max_diff(exact(&tf, sf, sb, len), preint(&t, &tf, sf, sb, len));
                    assert!(d < 1e-6, "{sf} {sb} {len}: {d}");
                }
            }
        }
    }

    /// Off the grid the error is bounded and shrinks with the resolution.
    #[test]
    fn error_shrinks_with_resolution() {
        let tf = tf();
        let worst = |n: u32, m: u32| {
            let t = PreintTable::build(
                &tf,
                PreintResolution {
                    scalars: n,
                    depths: m,
                },
                "p",
            )
            .unwrap();
            let mut e: f64 = 0.0;
            // Scalars off the grid, lengths from thin to opaque.
            for a in 0..37 {
                for b in 0..37 {
                    let (sf, sb) = (a as f64 * 0.0331, b as f64 * 0.0329);
                    for len in [0.01, 0.1, 0.5, 2.0, 10.0] {
                        e = e.max(max_diff(
                            exact(&tf, sf, sb, len),
                            preint(&t, &tf, sf, sb, len),
                        ));
                    }
                }
            }
            e
        };
        let (e32, e64, e256) = (worst(32, 16), worst(64, 32), worst(256, 64));
        // Stated bound: 1.5/(n − 1) in any premultiplied channel (first order at kinks).
        assert!(e32 < 1.5 / 31.0, "{e32}");
        assert!(e64 < 1.5 / 63.0, "{e64}");
        assert!(e256 < 1.5 / 255.0, "{e256}");
        assert!(e64 < 0.7 * e32 && e256 < 0.5 * e64, "{e32} {e64} {e256}");
    }

    /// Prints the largest error off the grid for a few resolutions (run with --ignored
    /// --nocapture; the figures of the docs).
    #[test]
    #[ignore]
    fn print_error_by_resolution() {
        let tf = tf();
        for (n, m) in [
            (64, 16),
            (64, 32),
            (128, 8),
            (128, 16),
            (128, 32),
            (128, 64),
            (256, 16),
            (256, 32),
        ] {
            let t0 = std::time::Instant::now();
            let t = PreintTable::build(
                &tf,
                PreintResolution {
                    scalars: n,
                    depths: m,
                },
                "p",
            )
            .unwrap();
            let bt = t0.elapsed().as_secs_f64();
            let (mut e, mut sum, mut cnt): (f64, f64, f64) = (0.0, 0.0, 0.0);
            for a in 0..61 {
                for b in 0..61 {
                    let (sf, sb) = (a as f64 * 0.01971, b as f64 * 0.01967);
                    for len in [0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0] {
                        let d = max_diff(exact(&tf, sf, sb, len), preint(&t, &tf, sf, sb, len));
                        e = e.max(d);
                        sum += d;
                        cnt += 1.0;
                    }
                }
            }
            println!(
                "n {n} m {m}: max {e:.2e} mean {:.2e} build {:.1} ms {} bytes",
                sum / cnt,
                bt * 1e3,
                t.bytes()
            );
        }
    }

    /// Outside the knots the transfer function is clamped, as in the exact integrator;
    /// zero length is nothing; cell scalars (front = back) on the grid are exact.
    #[test]
    fn clamping_zero_length_and_constant() {
        let tf = tf();
        let t = PreintTable::build(&tf, PreintResolution::default(), "p").unwrap();
        for &(sf, sb, len) in &[
            (-1.0, -0.5, 1.0),
            (2.0, 3.0, 0.7),
            (-1.0, 2.0, 1.5),
            (2.0, -1.0, 1.5),
            (0.6, 5.0, 0.3),
            (-3.0, 0.6, 0.3),
        ] {
            let d = max_diff(exact(&tf, sf, sb, len), preint(&t, &tf, sf, sb, len));
            assert!(d < 2e-3, "{sf} {sb} {len}: {d}");
        }
        assert_eq!(preint(&t, &tf, 0.5, 0.9, 0.0), [0.0, 0.0, 0.0, 0.0]);
        let s = 1.2 * 40.0 / 127.0;
        let d = max_diff(exact(&tf, s, s, 0.8), preint(&t, &tf, s, s, 0.8));
        assert!(d < 1e-6, "{d}");
    }

    #[test]
    fn resolution_checks() {
        let tf = tf();
        let e = |s, d| {
            PreintTable::build(
                &tf,
                PreintResolution {
                    scalars: s,
                    depths: d,
                },
                "preintegration",
            )
            .unwrap_err()
            .to_string()
        };
        assert!(e(1, 32).contains("preintegration.scalars"), "{}", e(1, 32));
        assert!(e(2000, 32).contains("preintegration.scalars"));
        assert!(e(64, 1).contains("preintegration.depths"));
        assert!(e(64, 300).contains("preintegration.depths"));
        let big = e(1024, 256);
        assert!(
            big.contains("preintegration") && big.contains("MiB"),
            "{big}"
        );
        assert!(!big.contains('\n'));
    }
}
