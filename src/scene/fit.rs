//! Transfer functions made from a colour map once the data's range is known: a preset or a
//! ParaView colour-map file, spread over the scene's `range` or, without one, over the
//! rendered field's range (ParaView's "rescale to data range"); opacity from explicit
//! points (data units), the map's own opacity points, a linear ramp, a list of opacities
//! evenly spaced over the range, or a named curve ([`OpacityPreset`], PyVista's names).
//!
//! With [`ColorScale::Log`] the colours and every opacity but explicit points are spread
//! over `log10` of the range: they are made over the position `u ∈ [0, 1]` and each piece
//! between two of those points is subdivided in the scalar until the piecewise-linear
//! transfer function is within [`LOG_TOLERANCE`] of the exact log mapping (see
//! [`to_log_scale`]).

use crate::base::colormap::{ColorMap, Domain};
use crate::base::error::{Error, Result};
use crate::base::text::num;
use crate::base::transfer::{ColorScale, OpacityModel, TransferFunction};

/// Where the opacity of a fitted transfer function comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum FitOpacity {
    /// `(s, a)` points in data units.
    Points(Vec<[f64; 2]>),
    /// Linear from the first opacity at the low end of the range to the second at the high
    /// end.
    Ramp([f64; 2]),
    /// The map's own opacity points (a ParaView file's `Points`), else [`DEFAULT_RAMP`].
    Map,
    /// Opacities `a_0 … a_n` at `n + 1` evenly spaced positions of the range (first at the
    /// low end, last at the high end), linear between them (PyVista's list form).
    Even(Vec<f64>),
    /// A named curve over the range, sampled within [`PRESET_TOLERANCE`].
    Preset(OpacityPreset),
}

/// The opacity curves of PyVista's `opacity_transfer_function` (pyvista/plotting/tools.py,
/// `_opacity_transfer_functions`), as functions of the position `x ∈ [0, 1]` in the range.
/// PyVista tabulates them in `n_colors` bytes (`x = i / (n − 1)`, values · 255 truncated to
/// integers); here they are the continuous functions behind those tables:
/// - `linear`: `a = x`;
/// - `geom`: NumPy's `geomspace(1e-6, 255)` / 255, `a = (1e-6 / 255)^(1 − x)`;
/// - `sigmoid_N` (`N` in 1…10, 15, 20): `a = 1 / (1 + exp(−N (2x − 1)))`; `sigmoid` is
///   `sigmoid_10`;
/// - `foreground`: 0 on the first of PyVista's default 256 colours (`x < 1/256`), 1 above;
/// - a name with `_r` (all but `foreground`): the curve reversed, `a(1 − x)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OpacityPreset {
    /// The shape.
    pub shape: PresetShape,
    /// High to low instead of low to high (`_r`).
    pub reversed: bool,
}

/// The shape of an [`OpacityPreset`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PresetShape {
    /// `a = x`.
    Linear,
    /// Geometric from 1e-6/255 to 1.
    Geom,
    /// A logistic curve of steepness `N` (`±N` at the ends of the range).
    Sigmoid(u8),
    /// 0 on the lowest 1/256 of the range, 1 above.
    Foreground,
}

/// The steepnesses of PyVista's numbered sigmoids.
pub const SIGMOID_STEEPNESS: [u8; 12] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 15, 20];

/// Largest difference between a preset's curve and the piecewise-linear opacity made from it
/// (opacity units; measured by the tests at 20001 positions).
pub const PRESET_TOLERANCE: f64 = 1e-3;

/// Largest difference (colour and opacity units) between a log-scale transfer function and
/// the exact log mapping of its points, besides the colour map's own sampling
/// ([`crate::base::colormap::MAX_RGB_ERROR`] in all).
pub const LOG_TOLERANCE: f64 = 0.5 / 255.0;

impl OpacityPreset {
    /// Every name, in the order messages list them.
    pub fn names() -> Vec<String> {
        let mut out: Vec<String> = vec!["linear".into(), "geom".into(), "sigmoid".into()];
        out.extend(SIGMOID_STEEPNESS.iter().map(|n| format!("sigmoid_{n}")));
        let r: Vec<String> = out.iter().map(|n| format!("{n}_r")).collect();
        out.extend(r);
        out.push("foreground".into());
        out
    }

    /// Parses a name (exactly as PyVista spells it); an unknown name is an error listing
    /// the names.
    pub fn parse(name: &str) -> std::result::Result<OpacityPreset, String> {
        let (base, reversed) = match name.strip_suffix("_r") {
            Some(b) if b != "foreground" => (b, true),
            _ => (name, false),
        };
        let shape = match base {
            "linear" => Some(PresetShape::Linear),
            "geom" => Some(PresetShape::Geom),
            "sigmoid" => Some(PresetShape::Sigmoid(10)),
            "foreground" if !reversed => Some(PresetShape::Foreground),
            _ => base
                .strip_prefix("sigmoid_")
                .and_then(|n| n.parse::<u8>().ok())
                .filter(|n| SIGMOID_STEEPNESS.contains(n))
                .map(PresetShape::Sigmoid),
        };
        shape
            .map(|shape| OpacityPreset { shape, reversed })
            .ok_or_else(|| {
                format!(
                    "unknown opacity {}; the presets are {}",
                    crate::base::text::q(name),
                    OpacityPreset::names().join(", ")
                )
            })
    }

    /// The name, as [`OpacityPreset::parse`] reads it.
    pub fn name(&self) -> String {
        let base = match self.shape {
            PresetShape::Linear => "linear".to_string(),
            PresetShape::Geom => "geom".to_string(),
            PresetShape::Sigmoid(10) => "sigmoid".to_string(),
            PresetShape::Sigmoid(n) => format!("sigmoid_{n}"),
            PresetShape::Foreground => "foreground".to_string(),
        };
        if self.reversed {
            base + "_r"
        } else {
            base
        }
    }

    /// The exact curve at position `x ∈ [0, 1]` of the range (clamped outside).
    pub fn at(&self, x: f64) -> f64 {
        let x = x.clamp(0.0, 1.0);
        let x = if self.reversed { 1.0 - x } else { x };
        match self.shape {
            PresetShape::Linear => x,
            PresetShape::Geom => (1e-6f64 / 255.0).powf(1.0 - x),
            PresetShape::Sigmoid(n) => 1.0 / (1.0 + (-(n as f64) * (2.0 * x - 1.0)).exp()),
            PresetShape::Foreground => {
                if x < FOREGROUND_EDGE {
                    0.0
                } else {
                    1.0
                }
            }
        }
    }

    /// Opacity points `[x, a]` over positions `x ∈ [0, 1]`, piecewise linear within
    /// [`PRESET_TOLERANCE`] of [`OpacityPreset::at`] (the foreground step exactly, as a
    /// jump).
    pub fn points(&self) -> Vec<[f64; 2]> {
        if self.shape == PresetShape::Foreground {
            let e = FOREGROUND_EDGE;
            return vec![[0.0, 0.0], [e, 0.0], [e, 1.0], [1.0, 1.0]];
        }
        let f = |x: f64| [self.at(x)];
        sample_curve(0.0, 1.0, &f, 0.25 * PRESET_TOLERANCE)
            .into_iter()
            .map(|(x, a)| [x, a[0]])
            .collect()
    }
}

/// Where `foreground` turns opaque: the first of PyVista's default 256 colours is
/// transparent.
const FOREGROUND_EDGE: f64 = 1.0 / 256.0;

/// Most points one sampled curve gets.
const MAX_CURVE_POINTS: usize = 1024;

/// Points `(x, f(x))` on `[a, b]`, both ends included, such that the chord of each piece is
/// within `tol` of `f` at its quarter points (each piece halved until it is, or until it is
/// 1e-9 of `[a, b]` or the points reach [`MAX_CURVE_POINTS`]). For the smooth curves
/// here the chord error is largest near the middle of a piece, so the bound holds between
/// the quarter points too, up to the curvature's change across a piece (the tests measure
/// it).
fn sample_curve<const N: usize>(
    a: f64,
    b: f64,
    f: &dyn Fn(f64) -> [f64; N],
    tol: f64,
) -> Vec<(f64, [f64; N])> {
    let mut out = vec![(a, f(a))];
    // A stack of pieces still to check, the leftmost on top.
    let mut todo = vec![(a, f(a), b, f(b))];
    let min = (b - a).abs() * 1e-9;
    while let Some((x0, y0, x1, y1)) = todo.pop() {
        let worst = [0.25, 0.5, 0.75]
            .iter()
            .map(|w| {
                let x = x0 + (x1 - x0) * w;
                let y = f(x);
                (0..N)
                    .map(|k| (y0[k] + (y1[k] - y0[k]) * w - y[k]).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        let room = out.len() + todo.len() + 2 <= MAX_CURVE_POINTS;
        if worst > tol && (x1 - x0) > min && room {
            let xm = 0.5 * (x0 + x1);
            let ym = f(xm);
            todo.push((xm, ym, x1, y1));
            todo.push((x0, y0, xm, ym));
        } else {
            out.push((x1, y1));
        }
    }
    out
}

/// Points `[u, v…]` over positions `u ∈ [0, 1]` of a log scale on `[lo, hi]` (`0 < lo <
/// hi`) as points `[s, v…]` in the scalar: each point at `s = lo·(hi/lo)^u`, and each piece
/// between two points subdivided so that the values, linear in `s`, stay within
/// [`LOG_TOLERANCE`] of their exact values, linear in `u` (a step, two points at one `u`,
/// stays a step).
pub fn to_log_scale<const K: usize>(points: &[[f64; K]], lo: f64, hi: f64) -> Vec<[f64; K]> {
    let scale = ColorScale::Log;
    let mut out: Vec<[f64; K]> = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let mut q = *p;
        q[0] = scale.scalar(p[0].clamp(0.0, 1.0), lo, hi);
        if i > 0 {
            let prev = points[i - 1];
            if p[0] > prev[0] {
                let s0 = scale.scalar(prev[0].clamp(0.0, 1.0), lo, hi);
                let exact = |s: f64| -> [f64; K] {
                    let u = scale.position(s, lo, hi);
                    let w = ((u - prev[0]) / (p[0] - prev[0])).clamp(0.0, 1.0);
                    let mut v = [0.0; K];
                    for k in 1..K {
                        v[k] = prev[k] + (p[k] - prev[k]) * w;
                    }
                    v
                };
                let pieces = sample_curve(s0, q[0], &exact, 0.5 * LOG_TOLERANCE);
                for (s, mut v) in pieces.into_iter().skip(1) {
                    v[0] = s;
                    out.push(v);
                }
                if let Some(last) = out.last_mut() {
                    *last = q;
                }
                continue;
            }
        }
        out.push(q);
    }
    out
}

/// A transfer function to be made from a colour map (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct TfFit {
    /// The colour map (normalized for presets, in data units for ParaView files).
    pub map: ColorMap,
    /// The range the map is spread over; `None`: the rendered field's range.
    pub range: Option<(f64, f64)>,
    /// Keep a data-valued map's own values (no rescaling to `range` or the data's).
    pub use_map_range: bool,
    /// The opacity.
    pub opacity: FitOpacity,
    /// Unit distance of the opacities (world units).
    pub unit_distance: f64,
    /// The opacity model.
    pub model: OpacityModel,
    /// How the colours (and every opacity but points) are spread over the range.
    pub scale: ColorScale,
    /// The scene's `nan_color` (colour and opacity), if it sets one; the map's own NaN
    /// colour is not used (see the renderer's `check_non_finite`).
    pub nan_color: Option<([f64; 3], f64)>,
    /// Which isosurfaces take their colour from the transfer function (those given none).
    pub iso_colors_from_tf: Vec<bool>,
}

impl TfFit {
    /// The transfer function over `data` (the rendered field's range; used when `range` is
    /// `None`). `path` names the scene section in messages.
    pub fn transfer_function(
        &self,
        data: Option<(f64, f64)>,
        path: &str,
    ) -> Result<TransferFunction> {
        let msg = |m: String| Error::scene(path, m);
        let (lo, hi) = match (self.range, data) {
            (Some(r), _) => r,
            (None, Some(r)) => r,
            (None, None) if self.scale == ColorScale::Log => (1.0, 10.0),
            (None, None) => (0.0, 1.0),
        };
        let tf = match self.scale {
            ColorScale::Linear => {
                let map = if self.map.domain == Domain::Data && !self.use_map_range {
                    self.map.rescaled(lo, hi).map_err(msg)?
                } else {
                    self.map.clone()
                };
                let color = map.color_points(lo, hi).map_err(msg)?;
                let (wlo, whi) = widened(lo, hi);
                let spread = |p: Vec<[f64; 2]>| -> Vec<[f64; 2]> {
                    p.into_iter()
                        .map(|[x, a]| [wlo + (whi - wlo) * x, a])
                        .collect()
                };
                let opacity = match &self.opacity {
                    FitOpacity::Points(p) => p.clone(),
                    FitOpacity::Ramp([a0, a1]) => ramp(lo, hi, *a0, *a1),
                    FitOpacity::Map => match map.opacity_points(lo, hi).map_err(msg)? {
                        Some(p) => p,
                        None => ramp(lo, hi, DEFAULT_RAMP[0], DEFAULT_RAMP[1]),
                    },
                    FitOpacity::Even(a) => spread(even_points(a)),
                    FitOpacity::Preset(p) => spread(p.points()),
                };
                TransferFunction::from_split(
                    &color,
                    &opacity,
                    self.unit_distance,
                    self.model,
                    path,
                )?
            }
            ColorScale::Log => self.log_tf(lo, hi, data, path)?,
        };
        match self.nan_color {
            None => Ok(tf),
            Some((rgb, a)) => tf.with_nan_color(
                rgb,
                a,
                self.unit_distance,
                self.model,
                &format!("{path}.nan_color"),
            ),
        }
    }

    /// The transfer function of a log scale over `[lo, hi]` (see the module documentation).
    fn log_tf(
        &self,
        lo: f64,
        hi: f64,
        data: Option<(f64, f64)>,
        path: &str,
    ) -> Result<TransferFunction> {
        let msg = |m: String| Error::scene(path, m);
        let (lo, hi) = if self.use_map_range {
            let [a, b] = self.map.x_range();
            (a, b)
        } else {
            (lo, hi)
        };
        if lo.is_nan() || lo <= 0.0 {
            return Err(match (self.range, data, self.use_map_range) {
                (None, Some(_), false) => Error::scene(
                    format!("{path}.scale"),
                    format!(
                        "the field's range [{}, {}] reaches 0 or below and a log scale needs values > 0: give \"{path}.range\": [low, high] with 0 < low (values <= 0 then take the colour below the range), or \"scale\": \"linear\"",
                        num(lo),
                        num(hi)
                    ),
                ),
                (_, _, true) => Error::scene(
                    format!("{path}.use_file_range"),
                    format!(
                        "the colour map's range [{}, {}] reaches 0 or below; a log scale needs a range > 0",
                        num(lo),
                        num(hi)
                    ),
                ),
                _ => Error::scene(
                    format!("{path}.range"),
                    format!(
                        "[{}, {}]: a log scale needs a range > 0: give [low, high] with 0 < low (values <= 0 then take the colour below the range), or \"scale\": \"linear\"",
                        num(lo),
                        num(hi)
                    ),
                ),
            });
        }
        let hi = if hi > lo { hi } else { lo * (1.0 + 1e-9) };
        let map = if self.map.domain == Domain::Data {
            self.map.rescaled(0.0, 1.0).map_err(msg)?
        } else {
            self.map.clone()
        };
        let color = to_log_scale(&map.color_points(0.0, 1.0).map_err(msg)?, lo, hi);
        let opacity = match &self.opacity {
            FitOpacity::Points(p) => p.clone(),
            FitOpacity::Ramp([a0, a1]) => to_log_scale(&[[0.0, *a0], [1.0, *a1]], lo, hi),
            FitOpacity::Map => match map.opacity_points(0.0, 1.0).map_err(msg)? {
                Some(p) => to_log_scale(&p, lo, hi),
                None => to_log_scale(&[[0.0, DEFAULT_RAMP[0]], [1.0, DEFAULT_RAMP[1]]], lo, hi),
            },
            FitOpacity::Even(a) => to_log_scale(&even_points(a), lo, hi),
            FitOpacity::Preset(p) => to_log_scale(&p.points(), lo, hi),
        };
        Ok(
            TransferFunction::from_split(&color, &opacity, self.unit_distance, self.model, path)?
                .with_scale(ColorScale::Log),
        )
    }
}

/// `[x, a]` points at `x = i / n` for opacities `a_0 … a_n`.
fn even_points(a: &[f64]) -> Vec<[f64; 2]> {
    let n = a.len().saturating_sub(1).max(1) as f64;
    a.iter()
        .enumerate()
        .map(|(i, &v)| [i as f64 / n, v])
        .collect()
}

/// Checks a list of evenly spaced opacities: at least two, each in [0, 1].
pub(crate) fn check_even(a: &[f64], path: &str) -> Result<()> {
    if a.len() < 2 {
        return Err(Error::scene(
            path,
            "a list of opacities needs at least two (the low and the high end of the range)",
        ));
    }
    if a.len() > crate::base::transfer::MAX_TF_POINTS {
        return Err(Error::scene(
            path,
            format!(
                "{} opacities; at most {}",
                a.len(),
                crate::base::transfer::MAX_TF_POINTS
            ),
        ));
    }
    for (i, v) in a.iter().enumerate() {
        if !(0.0..=1.0).contains(v) {
            return Err(Error::scene(
                format!("{path}[{i}]"),
                format!("{} is outside [0, 1]", num(*v)),
            ));
        }
    }
    Ok(())
}

/// Checks that a colour map can be spread over `range`, the values of field `field`: an
/// error names the field, its value furthest out and the supported range
/// (±[`crate::base::colormap::MAX_MAP_VALUE`]), since the range came from the data, not
/// from the scene.
pub fn check_data_range(field: &str, range: (f64, f64)) -> Result<()> {
    let max = crate::base::colormap::MAX_MAP_VALUE;
    let (lo, hi) = range;
    let worst = if lo.abs() > hi.abs() { lo } else { hi };
    if worst.is_finite() && worst.abs() <= max {
        return Ok(());
    }
    Err(Error::Field(format!(
        "field {} has the value {}, outside the range a colour map spans (±{}); give the scene a \"transfer_function.range\" or control points (\"points\")",
        crate::base::text::q(field),
        num(worst),
        num(max)
    )))
}

/// The opacity ramp when none is given: transparent at the low end, opaque at the high.
pub const DEFAULT_RAMP: [f64; 2] = [0.0, 1.0];

/// Two opacity points from `a0` at `lo` to `a1` at `hi` (`lo == hi` widened as ParaView
/// does).
fn ramp(lo: f64, hi: f64, a0: f64, a1: f64) -> Vec<[f64; 2]> {
    let (lo, hi) = widened(lo, hi);
    vec![[lo, a0], [hi, a1]]
}

/// `[lo, hi]`, an empty range widened as ParaView does.
fn widened(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1e-6 } else { lo.abs() * 1e-6 };
        (lo - d, hi + d)
    }
}

/// Checks an opacity ramp.
pub(crate) fn check_ramp(r: [f64; 2], path: &str) -> Result<()> {
    for (i, a) in r.iter().enumerate() {
        if !(0.0..=1.0).contains(a) {
            return Err(Error::scene(
                format!("{path}[{i}]"),
                format!("{} is outside [0, 1]", num(*a)),
            ));
        }
    }
    Ok(())
}
