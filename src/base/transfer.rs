//! Transfer functions: scalar → colour and extinction.
//!
//! Control points `(s, r, g, b, a)` with non-decreasing `s` (equal `s` makes a step),
//! clamped outside `[s_first, s_last]`. The opacity `a` is converted to an extinction
//! coefficient κ (per world unit) at each control point:
//! - `OpacityModel::Slab` (default): `a` is the opacity of a slab of thickness
//!   `unit_distance`, `κ = −ln(1 − min(a, 1 − 1e−7)) / unit_distance`;
//! - `OpacityModel::Attenuation` (VTK's unstructured-grid mappers): `κ = a / unit_distance`.
//!
//! Between control points κ and rgb are linear in `s`.

use crate::base::error::{Error, Result};

/// How control-point opacities become extinction coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OpacityModel {
    /// `κ = −ln(1 − min(a, 1 − 1e−7)) / unit_distance` (opacity of a slab of unit thickness).
    #[default]
    Slab,
    /// `κ = a / unit_distance` (VTK's unstructured mappers).
    Attenuation,
}

/// One knot of the merged transfer function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Knot {
    /// Scalar value.
    pub s: f64,
    /// Linear RGB in [0, 1].
    pub rgb: [f64; 3],
    /// Extinction coefficient κ ≥ 0 (per world unit).
    pub kappa: f64,
    /// The control-point opacity `a` itself (piecewise linear in `s`; used by the MIP,
    /// average and isosurface modes, which map one scalar to `(a·rgb, a)`).
    pub alpha: f64,
}

/// A scalar range `[lo, hi)` on which a transfer function's extinction is zero (see
/// [`TransferFunction::transparent_ranges`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransparentRange {
    /// Lowest scalar of the range (may be −∞).
    pub lo: f64,
    /// First scalar above it, excluded (may be +∞).
    pub hi: f64,
}

impl TransparentRange {
    /// Whether every scalar in `[min, max]` lies in the range.
    #[inline]
    pub fn holds(&self, min: f64, max: f64) -> bool {
        self.lo <= min && max < self.hi
    }
}

/// A piecewise-linear transfer function in (rgb, κ). Knots are sorted by `s`; two knots
/// with the same `s` make a step.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    knots: Vec<Knot>,
    /// The linear pieces: `lins[0]` is the constant extension below the first knot,
    /// `lins[j]` (1 ≤ j < n) lies between knots j−1 and j, `lins[n]` is the constant
    /// extension above the last knot. A step (two knots at one scalar) gives a piece of zero
    /// width that lookups never select.
    lins: Vec<Lin>,
    /// What a NaN scalar maps to (ParaView's "NaN colour"); `None`: nothing (transparent).
    nan: Option<NanStyle>,
    /// How the colours were spread over the range (what the legend shows); the knots are
    /// piecewise linear in `s` either way.
    scale: ColorScale,
}

/// How a colour map is spread over its range `[lo, hi]`: evenly in the scalar, or evenly in
/// `log10` of the scalar (then `0 < lo`, and scalars ≤ 0 take the colour below the range).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorScale {
    /// Position `(s − lo) / (hi − lo)`.
    #[default]
    Linear,
    /// Position `(log10 s − log10 lo) / (log10 hi − log10 lo)`.
    Log,
}

impl ColorScale {
    /// The position in [0, 1] (unclamped) of scalar `s` on a scale over `[lo, hi]`; a log
    /// scale gives −∞ for `s ≤ 0` (below the range).
    pub fn position(self, s: f64, lo: f64, hi: f64) -> f64 {
        match self {
            ColorScale::Linear => (s - lo) / (hi - lo),
            ColorScale::Log if s <= 0.0 => f64::NEG_INFINITY,
            ColorScale::Log => (s / lo).log10() / (hi / lo).log10(),
        }
    }

    /// The scalar at position `u` of a scale over `[lo, hi]` (the inverse of
    /// [`ColorScale::position`]).
    pub fn scalar(self, u: f64, lo: f64, hi: f64) -> f64 {
        match self {
            ColorScale::Linear => lo + (hi - lo) * u,
            ColorScale::Log => lo * (hi / lo).powf(u),
        }
    }
}

/// The colour and extinction of NaN scalars: a segment whose scalar is NaN at either end is
/// integrated as a constant medium of this colour and extinction; the single-value modes
/// show `(alpha·rgb, alpha)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NanStyle {
    /// Linear RGB in [0, 1].
    pub rgb: [f64; 3],
    /// Extinction κ (per world unit), from `alpha` by the transfer function's opacity model.
    pub kappa: f64,
    /// The control-point opacity in [0, 1].
    pub alpha: f64,
}

/// One linear piece of a transfer function: on `[lo, hi]`,
/// `κ(s) = k0 + dk·(s − lo)` and `rgb(s) = c0 + dc·(s − lo)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lin {
    /// Lower end (−∞ for the extension below the first knot).
    pub lo: f64,
    /// Upper end (+∞ for the extension above the last knot).
    pub hi: f64,
    /// κ at `lo` (or the constant).
    pub k0: f64,
    /// dκ/ds.
    pub dk: f64,
    /// rgb at `lo` (or the constant).
    pub c0: [f64; 3],
    /// d(rgb)/ds.
    pub dc: [f64; 3],
    /// Where `s − lo` is measured from (`lo`, or the knot for the infinite extensions).
    pub origin: f64,
}

impl Lin {
    /// κ and rgb at `s` (not clamped to the piece).
    #[inline(always)]
    pub fn at(&self, s: f64) -> ([f64; 3], f64) {
        let x = s - self.origin;
        (
            [
                self.c0[0] + self.dc[0] * x,
                self.c0[1] + self.dc[1] * x,
                self.c0[2] + self.dc[2] * x,
            ],
            (self.k0 + self.dk * x).max(0.0),
        )
    }
}

fn lins_of(k: &[Knot]) -> Vec<Lin> {
    let n = k.len();
    let constant = |kn: &Knot, lo: f64, hi: f64| Lin {
        lo,
        hi,
        k0: kn.kappa,
        dk: 0.0,
        c0: kn.rgb,
        dc: [0.0; 3],
        origin: kn.s,
    };
    let mut out = Vec::with_capacity(n + 1);
    out.push(constant(&k[0], f64::NEG_INFINITY, k[0].s));
    for w in k.windows(2) {
        let ds = w[1].s - w[0].s;
        let (dc, dk) = if ds > 0.0 {
            (
                [0, 1, 2].map(|c| (w[1].rgb[c] - w[0].rgb[c]) / ds),
                (w[1].kappa - w[0].kappa) / ds,
            )
        } else {
            ([0.0; 3], 0.0)
        };
        out.push(Lin {
            lo: w[0].s,
            hi: w[1].s,
            k0: w[0].kappa,
            dk,
            c0: w[0].rgb,
            dc,
            origin: w[0].s,
        });
    }
    out.push(constant(&k[n - 1], k[n - 1].s, f64::INFINITY));
    out
}

fn kappa_of(a: f64, model: OpacityModel, unit: f64) -> f64 {
    match model {
        OpacityModel::Slab => -(1.0 - a.min(1.0 - 1e-7)).ln() / unit,
        OpacityModel::Attenuation => a / unit,
    }
}

fn check_sorted(path: &str, s: &[f64]) -> Result<()> {
    if s.is_empty() {
        return Err(Error::scene(path, "needs at least one control point"));
    }
    for (i, w) in s.windows(2).enumerate() {
        if w[1] < w[0] {
            return Err(Error::scene(
                format!("{path}[{}]", i + 1),
                format!("scalar {} is smaller than the previous one ({}); control points must be sorted by scalar", crate::base::text::num(w[1]), crate::base::text::num(w[0])),
            ));
        }
    }
    Ok(())
}

fn check_unit(x: f64, path: &str, what: &str) -> Result<()> {
    if !(0.0..=1.0).contains(&x) {
        return Err(Error::scene(
            path,
            format!("{what} {} is outside [0, 1]", crate::base::text::num(x)),
        ));
    }
    Ok(())
}

/// A piecewise-linear function on points `(x_i, y_i)` (sorted, steps allowed), evaluated
/// with left (`right == false`) or right limits, clamped at the ends.
fn eval_pl(xs: &[f64], ys: &[f64], x: f64, right: bool) -> f64 {
    let n = xs.len();
    if x < xs[0] || (x == xs[0] && !right) {
        return ys[0];
    }
    if x > xs[n - 1] || (x == xs[n - 1] && right) {
        return ys[n - 1];
    }
    // First index with xs[i] > x (right limit) or >= x (left limit).
    let i = if right {
        xs.partition_point(|&v| v <= x)
    } else {
        xs.partition_point(|&v| v < x)
    };
    if i == 0 {
        return ys[0];
    }
    if i >= n {
        return ys[n - 1];
    }
    if !right && xs[i] == x {
        return ys[i];
    }
    if right && xs[i - 1] == x {
        return ys[i - 1];
    }
    let (x0, x1, y0, y1) = (xs[i - 1], xs[i], ys[i - 1], ys[i]);
    if x1 == x0 {
        return y1;
    }
    y0 + (y1 - y0) * ((x - x0) / (x1 - x0))
}

impl TransferFunction {
    /// From control points `(s, r, g, b, a)`. `path` is the JSON path used in errors.
    pub fn from_points(
        points: &[[f64; 5]],
        unit_distance: f64,
        model: OpacityModel,
        path: &str,
    ) -> Result<Self> {
        check_unit_distance(unit_distance, path)?;
        check_count(points.len(), &format!("{path}.points"))?;
        let s: Vec<f64> = points.iter().map(|p| p[0]).collect();
        check_finite(points.iter().flatten().copied(), &format!("{path}.points"))?;
        check_scalars(&s, &format!("{path}.points"))?;
        check_sorted(&format!("{path}.points"), &s)?;
        for (i, p) in points.iter().enumerate() {
            for (k, what) in [(1, "red"), (2, "green"), (3, "blue"), (4, "opacity")] {
                check_unit(p[k], &format!("{path}.points[{i}][{k}]"), what)?;
            }
        }
        let knots: Vec<Knot> = points
            .iter()
            .map(|p| Knot {
                s: p[0],
                rgb: [p[1], p[2], p[3]],
                kappa: kappa_of(p[4], model, unit_distance),
                alpha: p[4],
            })
            .collect();
        check_knots(&knots, path)?;
        Ok(TransferFunction {
            lins: lins_of(&knots),
            knots,
            nan: None,
            scale: ColorScale::Linear,
        })
    }

    /// From ParaView's split form: colour points `(s, r, g, b)` and opacity points `(s, a)`,
    /// each piecewise linear on its own points (κ linear between opacity points).
    pub fn from_split(
        color: &[[f64; 4]],
        opacity: &[[f64; 2]],
        unit_distance: f64,
        model: OpacityModel,
        path: &str,
    ) -> Result<Self> {
        check_unit_distance(unit_distance, path)?;
        check_count(color.len(), &format!("{path}.color"))?;
        check_count(opacity.len(), &format!("{path}.opacity"))?;
        check_finite(color.iter().flatten().copied(), &format!("{path}.color"))?;
        check_finite(
            opacity.iter().flatten().copied(),
            &format!("{path}.opacity"),
        )?;
        let cs: Vec<f64> = color.iter().map(|p| p[0]).collect();
        let os: Vec<f64> = opacity.iter().map(|p| p[0]).collect();
        check_scalars(&cs, &format!("{path}.color"))?;
        check_scalars(&os, &format!("{path}.opacity"))?;
        check_sorted(&format!("{path}.color"), &cs)?;
        check_sorted(&format!("{path}.opacity"), &os)?;
        for (i, p) in color.iter().enumerate() {
            for (k, what) in [(1, "red"), (2, "green"), (3, "blue")] {
                check_unit(p[k], &format!("{path}.color[{i}][{k}]"), what)?;
            }
        }
        for (i, p) in opacity.iter().enumerate() {
            check_unit(p[1], &format!("{path}.opacity[{i}][1]"), "opacity")?;
        }
        let kap: Vec<f64> = opacity
            .iter()
            .map(|p| kappa_of(p[1], model, unit_distance))
            .collect();
        let alp: Vec<f64> = opacity.iter().map(|p| p[1]).collect();
        let chan: Vec<Vec<f64>> = (1..4)
            .map(|k| color.iter().map(|p| p[k]).collect())
            .collect();
        // Union of breakpoints; at each, emit the left limit and, where any function jumps,
        // the right limit too.
        let mut xs: Vec<f64> = cs.iter().chain(os.iter()).copied().collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        let mut knots = Vec::with_capacity(xs.len() + 2);
        for &x in &xs {
            let at = |right: bool| Knot {
                s: x,
                rgb: [0, 1, 2].map(|k| eval_pl(&cs, &chan[k], x, right)),
                kappa: eval_pl(&os, &kap, x, right),
                alpha: eval_pl(&os, &alp, x, right),
            };
            let (l, r) = (at(false), at(true));
            knots.push(l);
            if r != l {
                knots.push(r);
            }
        }
        check_knots(&knots, path)?;
        Ok(TransferFunction {
            lins: lins_of(&knots),
            knots,
            nan: None,
            scale: ColorScale::Linear,
        })
    }

    /// The same extinction and opacity with other colours: `color` gives the rgb at each
    /// scalar of `color_s` (sorted), which become knots too (κ and `a` interpolated there,
    /// so they are unchanged as functions of the scalar), and at the existing knots.
    /// `path` names the source in errors.
    pub fn recolored(
        &self,
        color_s: &[f64],
        color: impl Fn(f64) -> [f64; 3],
        path: &str,
    ) -> Result<TransferFunction> {
        let mut knots: Vec<Knot> = Vec::with_capacity(self.knots.len() + color_s.len());
        let (lo, hi) = self.range();
        let mut extra = color_s
            .iter()
            .copied()
            .filter(|s| *s > lo && *s < hi)
            .peekable();
        for (i, k) in self.knots.iter().enumerate() {
            while let Some(s) = extra.next_if(|&s| s < k.s) {
                // Inside the piece between knots i-1 and i (steps have no inside).
                let prev = &self.knots[i.saturating_sub(1)];
                let w = if k.s > prev.s {
                    (s - prev.s) / (k.s - prev.s)
                } else {
                    0.0
                };
                knots.push(Knot {
                    s,
                    rgb: color(s),
                    kappa: prev.kappa + (k.kappa - prev.kappa) * w,
                    alpha: prev.alpha + (k.alpha - prev.alpha) * w,
                });
            }
            knots.push(Knot {
                rgb: color(k.s),
                ..*k
            });
        }
        check_count(knots.len(), path)?;
        for k in &knots {
            for (c, x) in k.rgb.iter().enumerate() {
                check_unit(*x, &format!("{path}: colour {c} at {}", k.s), "value")?;
            }
        }
        check_knots(&knots, path)?;
        Ok(TransferFunction {
            lins: lins_of(&knots),
            knots,
            nan: self.nan,
            scale: self.scale,
        })
    }

    /// How the colours are spread over the range (the legend's scale).
    pub fn scale(&self) -> ColorScale {
        self.scale
    }

    /// The same function, its colours said to be spread on `scale` (the legend follows it;
    /// the knots are unchanged).
    pub fn with_scale(mut self, scale: ColorScale) -> Self {
        self.scale = scale;
        self
    }

    /// The knots, sorted by scalar.
    pub fn knots(&self) -> &[Knot] {
        &self.knots
    }

    /// The same function with NaN scalars drawn in `rgb` with control-point opacity
    /// `alpha` (converted to κ like a control point). `path` is the JSON path for errors.
    pub fn with_nan_color(
        mut self,
        rgb: [f64; 3],
        alpha: f64,
        unit_distance: f64,
        model: OpacityModel,
        path: &str,
    ) -> Result<Self> {
        for (k, x) in rgb.iter().chain([&alpha]).enumerate() {
            check_unit(*x, &format!("{path}[{k}]"), "value")?;
        }
        self.nan = Some(NanStyle {
            rgb,
            kappa: kappa_of(alpha, model, unit_distance),
            alpha,
        });
        Ok(self)
    }

    /// What NaN scalars map to, if anything.
    pub fn nan_style(&self) -> Option<NanStyle> {
        self.nan
    }

    /// Colour and κ at scalar `s` (right limit at a step; the NaN style, or nothing, for a
    /// NaN).
    pub fn eval(&self, s: f64) -> ([f64; 3], f64) {
        if s.is_nan() {
            return self.nan.map_or(([0.0; 3], 0.0), |n| (n.rgb, n.kappa));
        }
        self.lins[self.lin_right(s)].at(s)
    }

    /// The scalar ranges where the opacity is not zero (a step counts on its side), merged,
    /// in increasing order. Empty when the whole function is transparent.
    pub fn visible_ranges(&self) -> Vec<(f64, f64)> {
        let k = &self.knots;
        let n = k.len();
        let mut out: Vec<(f64, f64)> = Vec::new();
        let mut push = |a: f64, b: f64| match out.last_mut() {
            Some(last) if last.1 >= a => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        };
        if k[0].alpha > 0.0 {
            push(f64::NEG_INFINITY, k[0].s);
        }
        for w in k.windows(2) {
            if w[0].alpha > 0.0 || w[1].alpha > 0.0 {
                push(w[0].s, w[1].s);
            }
        }
        if k[n - 1].alpha > 0.0 {
            push(k[n - 1].s, f64::INFINITY);
        }
        out
    }

    /// The linear pieces (see the field docs: extension, inner pieces, extension).
    pub fn lins(&self) -> &[Lin] {
        &self.lins
    }

    /// Index of the piece containing `s` approached from below (right limit at a knot):
    /// the number of knots with `knot.s <= s`.
    #[inline]
    pub fn lin_right(&self, s: f64) -> usize {
        self.knots.partition_point(|k| k.s <= s)
    }

    /// The scalar ranges where the extinction is zero, sorted and disjoint: each
    /// `[lo, hi)` is a maximal run of pieces with κ = 0 at both ends (so throughout, κ being
    /// linear in a piece and clamped at 0). A segment whose scalars all lie in one range
    /// absorbs and emits nothing. `hi` is excluded: at a knot the value is the right limit,
    /// which may be a step up. Infinite extensions count only when constant.
    pub fn transparent_ranges(&self) -> Vec<TransparentRange> {
        let zero_at = |l: &Lin, s: f64| {
            if s.is_infinite() {
                l.dk == 0.0 && l.k0 <= 0.0
            } else {
                l.at(s).1 == 0.0
            }
        };
        let mut out: Vec<TransparentRange> = Vec::new();
        for l in &self.lins {
            if !(l.lo < l.hi && zero_at(l, l.lo) && zero_at(l, l.hi)) {
                continue;
            }
            match out.last_mut() {
                Some(r) if r.hi == l.lo => r.hi = l.hi,
                _ => out.push(TransparentRange { lo: l.lo, hi: l.hi }),
            }
        }
        out
    }

    /// [`Self::lin_right`], trying `hint` first (along a ray the scalar changes little, so the
    /// previous piece is usually right).
    #[inline]
    pub fn lin_right_hint(&self, s: f64, hint: usize) -> usize {
        match self.lins.get(hint) {
            Some(l) if l.lo <= s && s < l.hi => hint,
            _ => self.lin_right(s),
        }
    }

    /// [`Self::lin_left`], trying `hint` first.
    #[inline]
    pub fn lin_left_hint(&self, s: f64, hint: usize) -> usize {
        match self.lins.get(hint) {
            Some(l) if l.lo < s && s <= l.hi => hint,
            _ => self.lin_left(s),
        }
    }

    /// Index of the piece containing `s` approached from above (left limit at a knot):
    /// the number of knots with `knot.s < s`.
    #[inline]
    pub fn lin_left(&self, s: f64) -> usize {
        self.knots.partition_point(|k| k.s < s)
    }

    /// Colour and opacity `a` at scalar `s` (right limit at a step), `a` in [0, 1]: what the
    /// single-scalar modes (MIP, average, isosurface) show.
    pub fn color_opacity(&self, s: f64) -> ([f64; 3], f64) {
        if s.is_nan() {
            return self.nan.map_or(([0.0; 3], 0.0), |n| (n.rgb, n.alpha));
        }
        let k = &self.knots;
        let j = self.lin_right(s);
        if j == 0 {
            return (k[0].rgb, k[0].alpha.clamp(0.0, 1.0));
        }
        let i = j - 1;
        if i + 1 >= k.len() {
            let l = k[k.len() - 1];
            return (l.rgb, l.alpha.clamp(0.0, 1.0));
        }
        let (a, b) = (k[i], k[i + 1]);
        let w = if b.s > a.s {
            ((s - a.s) / (b.s - a.s)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        (
            [0, 1, 2].map(|c| a.rgb[c] + (b.rgb[c] - a.rgb[c]) * w),
            (a.alpha + (b.alpha - a.alpha) * w).clamp(0.0, 1.0),
        )
    }

    /// The smallest and largest knot scalar.
    pub fn range(&self) -> (f64, f64) {
        (self.knots[0].s, self.knots[self.knots.len() - 1].s)
    }
}

/// Most control points in one transfer function (each list of the split form counts on its
/// own). Every segment is split at the knots it crosses, so the work per ray grows with
/// the number of knots; ParaView's presets have at most a few hundred.
pub const MAX_TF_POINTS: usize = 4096;

/// Largest scalar magnitude of a control point: differences of scalars must stay finite.
pub const MAX_TF_SCALAR: f64 = 1e300;

fn check_count(n: usize, path: &str) -> Result<()> {
    if n > MAX_TF_POINTS {
        return Err(Error::scene(
            path,
            format!("{n} control points; at most {MAX_TF_POINTS} are supported"),
        ));
    }
    Ok(())
}

fn check_scalars(s: &[f64], path: &str) -> Result<()> {
    if let Some((i, x)) = s.iter().enumerate().find(|(_, x)| x.abs() > MAX_TF_SCALAR) {
        return Err(Error::scene(
            format!("{path}[{i}][0]"),
            format!(
                "scalar {} is outside ±{MAX_TF_SCALAR:e} (differences of scalars must stay finite)",
                crate::base::text::num(*x)
            ),
        ));
    }
    Ok(())
}

/// Every knot's κ finite, and every slope between knots finite (two control points whose
/// scalars differ by less than their change of colour or opacity can represent).
fn check_knots(k: &[Knot], path: &str) -> Result<()> {
    if let Some(kn) = k.iter().find(|kn| !kn.kappa.is_finite()) {
        return Err(Error::scene(
            format!("{path}.unit_distance"),
            format!(
                "is too small: the extinction at scalar {} overflows",
                crate::base::text::num(kn.s)
            ),
        ));
    }
    for w in k.windows(2) {
        let ds = w[1].s - w[0].s;
        if ds > 0.0 {
            let dk = (w[1].kappa - w[0].kappa) / ds;
            let dc = (0..3).map(|c| (w[1].rgb[c] - w[0].rgb[c]) / ds);
            if !dk.is_finite() || dc.clone().any(|x| !x.is_finite()) {
                return Err(Error::scene(
                    path,
                    format!(
                        "control points at scalars {} and {} are too close for their change of colour or opacity; give them equal scalars for a step",
                        crate::base::text::num(w[0].s),
                        crate::base::text::num(w[1].s)
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn check_unit_distance(u: f64, path: &str) -> Result<()> {
    if !(u.is_finite() && u > 0.0) {
        return Err(Error::scene(
            format!("{path}.unit_distance"),
            format!(
                "must be a positive number, got {}",
                crate::base::text::num(u)
            ),
        ));
    }
    Ok(())
}

fn check_finite(vals: impl Iterator<Item = f64>, path: &str) -> Result<()> {
    for v in vals {
        if !v.is_finite() {
            return Err(Error::scene(
                path,
                format!("non-finite value {}", crate::base::text::num(v)),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slab_and_attenuation() {
        let tf = TransferFunction::from_points(
            &[[0.0, 1.0, 0.0, 0.0, 0.5]],
            2.0,
            OpacityModel::Slab,
            "tf",
        )
        .unwrap();
        assert!((tf.eval(0.3).1 - (2f64).ln() / 2.0).abs() < 1e-15);
        let tf = TransferFunction::from_points(
            &[[0.0, 1.0, 0.0, 0.0, 0.5]],
            2.0,
            OpacityModel::Attenuation,
            "tf",
        )
        .unwrap();
        assert_eq!(tf.eval(-4.0).1, 0.25);
        let tf = TransferFunction::from_points(
            &[[0.0, 1.0, 0.0, 0.0, 1.0]],
            1.0,
            OpacityModel::Slab,
            "tf",
        )
        .unwrap();
        assert!((tf.eval(0.0).1 - 1e7f64.ln()).abs() < 1e-6);
    }

    #[test]
    fn split_form_merges_exactly() {
        let color = [[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]];
        let opacity = [[0.5, 0.0], [0.5, 1.0], [2.0, 1.0]];
        let tf =
            TransferFunction::from_split(&color, &opacity, 1.0, OpacityModel::Attenuation, "tf")
                .unwrap();
        // Knots at 0, 0.5 (left), 0.5 (right), 1, 2.
        let s: Vec<f64> = tf.knots().iter().map(|k| k.s).collect();
        assert_eq!(s, vec![0.0, 0.5, 0.5, 1.0, 2.0]);
        assert_eq!(tf.eval(0.25), ([0.25; 3], 0.0));
        assert_eq!(tf.eval(0.75), ([0.75; 3], 1.0));
        assert_eq!(tf.eval(1.5), ([1.0; 3], 1.0));
        assert_eq!(tf.eval(0.5).1, 1.0);
    }

    #[test]
    fn errors() {
        assert!(TransferFunction::from_points(&[], 1.0, OpacityModel::Slab, "tf").is_err());
        let e = TransferFunction::from_points(
            &[[1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0]],
            1.0,
            OpacityModel::Slab,
            "tf",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("tf.points[1]"), "{e}");
        assert!(TransferFunction::from_points(
            &[[0.0, 0.0, 0.0, 0.0, 0.0]],
            0.0,
            OpacityModel::Slab,
            "tf"
        )
        .is_err());
        assert!(TransferFunction::from_points(
            &[[0.0, 0.0, 0.0, 0.0, 1.5]],
            1.0,
            OpacityModel::Slab,
            "tf"
        )
        .is_err());
    }
}
