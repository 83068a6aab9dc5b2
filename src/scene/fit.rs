//! Transfer functions made from a colour map once the data's range is known: a preset or a
//! ParaView colour-map file, spread over the scene's `range` or, without one, over the
//! rendered field's range (ParaView's "rescale to data range"); opacity from explicit
//! points (data units), the map's own opacity points, or a linear ramp.

use crate::base::colormap::{ColorMap, Domain};
use crate::base::error::{Error, Result};
use crate::base::text::num;
use crate::base::transfer::{OpacityModel, TransferFunction};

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
    /// The scene's `nan_color` (colour and opacity), if it sets one; the map's own NaN
    /// colour is not used (see [`crate::render::check_non_finite`]).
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
            (None, None) => (0.0, 1.0),
        };
        let map = if self.map.domain == Domain::Data && !self.use_map_range {
            self.map.rescaled(lo, hi).map_err(msg)?
        } else {
            self.map.clone()
        };
        let color = map.color_points(lo, hi).map_err(msg)?;
        let opacity = match &self.opacity {
            FitOpacity::Points(p) => p.clone(),
            FitOpacity::Ramp([a0, a1]) => ramp(lo, hi, *a0, *a1),
            FitOpacity::Map => match map.opacity_points(lo, hi).map_err(msg)? {
                Some(p) => p,
                None => ramp(lo, hi, DEFAULT_RAMP[0], DEFAULT_RAMP[1]),
            },
        };
        let tf =
            TransferFunction::from_split(&color, &opacity, self.unit_distance, self.model, path)?;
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
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1e-6 } else { lo.abs() * 1e-6 };
        (lo - d, hi + d)
    };
    vec![[lo, a0], [hi, a1]]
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
