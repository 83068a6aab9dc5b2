//! The scene keys people change most, as flags of `render` and `scene`: each flag is a
//! [`SceneEdit::Set`] of one scene key, applied over the scene file (or the automatic
//! scene) in this order — the flags below as listed, then `--field`, `--size`, then every
//! `--set` in the order given — so a flag and the same key in a scene file give the same
//! scene.

use clap::{Args, ValueEnum};
use serde_json::{json, Value};
use tetcast::scene::layers::{KeyPath, SceneEdit};
use tetcast::text::{num, short};

/// The compositing modes, as the scene's `mode` names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum ModeFlag {
    Dvr,
    Mip,
    Average,
    Xray,
    Iso,
}

impl ModeFlag {
    fn name(self) -> &'static str {
        match self {
            ModeFlag::Dvr => "dvr",
            ModeFlag::Mip => "mip",
            ModeFlag::Average => "average",
            ModeFlag::Xray => "xray",
            ModeFlag::Iso => "iso",
        }
    }
}

/// The processors, as the scene's `backend` names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum BackendFlag {
    Cpu,
    Gpu,
    Auto,
}

impl BackendFlag {
    /// The library's value.
    pub(crate) fn backend(self) -> tetcast::scene::Backend {
        match self {
            BackendFlag::Cpu => tetcast::scene::Backend::Cpu,
            BackendFlag::Gpu => tetcast::scene::Backend::Gpu,
            BackendFlag::Auto => tetcast::scene::Backend::Auto,
        }
    }
    fn name(self) -> &'static str {
        match self {
            BackendFlag::Cpu => "cpu",
            BackendFlag::Gpu => "gpu",
            BackendFlag::Auto => "auto",
        }
    }
}

/// `--background`: RGB or RGBA, 0 to 1.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Color(pub Vec<f64>);

/// `--opacity`: a preset's name or a ramp.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum OpacityFlag {
    /// `transfer_function.opacity`: a preset name (`sigmoid`, `linear_r`, …).
    Preset(String),
    /// `transfer_function.opacity_ramp`: from `a0` at the low end to `a1` at the high.
    Ramp([f64; 2]),
}

#[derive(Debug, Clone, Default, Args)]
pub(crate) struct SceneFlags {
    /// Compositing mode (the scene's "mode"): dvr (emission-absorption), mip (maximum),
    /// average, xray (optical depth), iso (opaque isosurfaces; --isovalue, default the middle
    /// of the colour range).
    #[arg(long, value_enum)]
    pub(crate) mode: Option<ModeFlag>,
    /// An isosurface at value V (repeatable; the scene's "isosurfaces", replacing its
    /// list): opaque surfaces in iso mode, surfaces inside the volume in dvr.
    #[arg(long, value_name = "V", value_parser = parse_finite, allow_hyphen_values = true)]
    pub(crate) isovalue: Vec<f64>,
    /// The colour map's data range LO,HI ("transfer_function.range"; default: the field's
    /// range).
    #[arg(long, value_name = "LO,HI", value_parser = parse_range, allow_hyphen_values = true)]
    pub(crate) range: Option<[f64; 2]>,
    /// Opacity: a preset (linear, linear_r, geom, geom_r, sigmoid, sigmoid_r, …;
    /// "transfer_function.opacity") or a ramp A0,A1 from the low end of the range to the high
    /// ("transfer_function.opacity_ramp").
    #[arg(long, value_name = "PRESET|A0,A1", value_parser = parse_opacity)]
    pub(crate) opacity: Option<OpacityFlag>,
    /// Background ("background"): R,G,B or R,G,B,A (0 to 1), #RRGGBB, or white, black,
    /// grey, paraview.
    #[arg(long, value_name = "COLOR", value_parser = parse_color)]
    pub(crate) background: Option<Color>,
    /// The distance over which an opacity holds, world units
    /// ("transfer_function.unit_distance"; ParaView's "Scalar Opacity Unit Distance").
    #[arg(long, value_name = "D", value_parser = parse_positive)]
    pub(crate) unit_distance: Option<f64>,
    /// Gradient shading with a headlight ("shading": the scene's, else the defaults).
    #[arg(long)]
    pub(crate) shading: bool,
    /// Draw the mesh boundary as a translucent surface of opacity OPACITY (default 0.2;
    /// "boundary").
    #[arg(long, value_name = "OPACITY", num_args = 0..=1, default_missing_value = "0.2", value_parser = parse_unit)]
    pub(crate) boundary: Option<f64>,
    /// A plane slice of the field, opaque in the transfer function's colours: OX,OY,OZ,NX,NY,NZ
    /// (origin, then normal); repeatable ("slices", replacing the scene's list).
    #[arg(long, value_name = "OX,OY,OZ,NX,NY,NZ", value_parser = parse_slice, allow_hyphen_values = true)]
    pub(crate) slice: Vec<[f64; 6]>,
    /// Which processor renders a tet mesh (the scene's "backend"): cpu (default; every
    /// option), gpu (the GPU backend, built with `--features gpu`: an error when there is no
    /// adapter or the scene uses what it does not draw yet), auto (the GPU when it can,
    /// else the CPU).
    #[arg(long, value_enum)]
    pub(crate) backend: Option<BackendFlag>,
    /// Set any scene key: KEY=JSON, e.g. camera.fov_y_deg=40, mode=mip,
    /// isosurfaces[0].color=[1,0,0], legend='{"position": "bottom"}' (repeatable; after the
    /// other flags, in the order given; a value that is not JSON is a string).
    #[arg(long = "set", value_name = "KEY=JSON", value_parser = SceneEdit::parse_set)]
    pub(crate) set: Vec<SceneEdit>,
}

/// A [`SceneEdit::Set`] of `key` (a literal path) to `value`, called `what` in messages.
fn set(key: &str, value: Value, what: String) -> SceneEdit {
    SceneEdit::Set {
        key: KeyPath::parse(key).expect("a literal key path"),
        value,
        what,
    }
}

impl SceneFlags {
    /// The edits of the flags, then `--field` and `--size` (given by the command), then
    /// `--set`.
    pub(crate) fn edits(&self, field: Option<&str>, size: Option<(u32, u32)>) -> Vec<SceneEdit> {
        let mut e = Vec::new();
        if let Some(m) = self.mode {
            e.push(set("mode", json!(m.name()), format!("--mode {}", m.name())));
        }
        if !self.isovalue.is_empty() {
            let list: Vec<Value> = self.isovalue.iter().map(|v| json!({"value": v})).collect();
            e.push(set("isosurfaces", Value::Array(list), "--isovalue".into()));
            // An iso scene's single surface would be drawn besides: the flags replace it.
            e.push(set("isovalue", Value::Null, "--isovalue".into()));
        }
        if let Some(r) = self.range {
            e.push(set("transfer_function.range", json!(r), "--range".into()));
        }
        match &self.opacity {
            Some(OpacityFlag::Preset(p)) => e.push(set(
                "transfer_function.opacity",
                json!(p),
                format!("--opacity {}", short(p)),
            )),
            Some(OpacityFlag::Ramp(r)) => e.push(set(
                "transfer_function.opacity_ramp",
                json!(r),
                "--opacity".into(),
            )),
            None => {}
        }
        if let Some(b) = &self.background {
            e.push(set("background", json!(b.0), "--background".into()));
        }
        if let Some(d) = self.unit_distance {
            e.push(set(
                "transfer_function.unit_distance",
                json!(d),
                "--unit-distance".into(),
            ));
        }
        if self.shading {
            // An object merged over the scene's shading: its settings are kept.
            e.push(SceneEdit::Merge(json!({"shading": {}})));
        }
        if let Some(a) = self.boundary {
            e.push(set("boundary.opacity", json!(a), "--boundary".into()));
        }
        if !self.slice.is_empty() {
            let list: Vec<Value> = self
                .slice
                .iter()
                .map(|s| json!({"origin": [s[0], s[1], s[2]], "normal": [s[3], s[4], s[5]]}))
                .collect();
            e.push(set("slices", Value::Array(list), "--slice".into()));
        }
        if let Some(b) = self.backend {
            e.push(set(
                "backend",
                json!(b.name()),
                format!("--backend {}", b.name()),
            ));
        }
        if let Some(f) = field {
            e.push(set("field", json!(f), format!("--field {}", short(f))));
        }
        if let Some((w, h)) = size {
            e.push(set("image.width", json!(w), "--size".into()));
            e.push(set("image.height", json!(h), "--size".into()));
        }
        e.extend(self.set.iter().cloned());
        e
    }
}

fn parse_finite(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{}' is not a number", short(s)))?;
    if !v.is_finite() {
        return Err(format!("{}: give a finite number", short(s)));
    }
    Ok(v)
}

fn parse_positive(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v <= 0.0 {
        return Err(format!("{}: give a distance above 0", num(v)));
    }
    Ok(v)
}

fn parse_unit(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if !(0.0..=1.0).contains(&v) {
        return Err(format!("{}: give an opacity from 0 to 1", num(v)));
    }
    Ok(v)
}

/// Numbers separated by commas, `n` of them.
fn numbers(s: &str, n: usize, what: &str) -> Result<Vec<f64>, String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != n {
        return Err(format!(
            "'{}': expected {what} ({n} numbers separated by commas)",
            short(s)
        ));
    }
    parts.iter().map(|p| parse_finite(p)).collect()
}

fn parse_range(s: &str) -> Result<[f64; 2], String> {
    let v = numbers(s, 2, "LO,HI")?;
    if v[0] > v[1] {
        return Err(format!(
            "the low end {} is above the high end {}",
            num(v[0]),
            num(v[1])
        ));
    }
    Ok([v[0], v[1]])
}

fn parse_opacity(s: &str) -> Result<OpacityFlag, String> {
    if s.contains(',') {
        let v = numbers(s, 2, "A0,A1")?;
        if let Some(a) = v.iter().find(|a| !(0.0..=1.0).contains(*a)) {
            return Err(format!("opacity {}: give 0 to 1", num(*a)));
        }
        return Ok(OpacityFlag::Ramp([v[0], v[1]]));
    }
    let name = s.trim();
    if name.is_empty() {
        return Err("give an opacity preset (linear, sigmoid, …) or A0,A1".into());
    }
    Ok(OpacityFlag::Preset(name.to_string()))
}

fn parse_color(s: &str) -> Result<Color, String> {
    color_channels(s).map(Color)
}

fn color_channels(s: &str) -> Result<Vec<f64>, String> {
    if let Some(c) = tetcast::scene::auto::color_from_text(s) {
        return c.map(|c| c.to_vec());
    }
    let t = s.trim();
    let n = t.split(',').count();
    if n != 3 && n != 4 {
        return Err(format!(
            "'{}': give R,G,B or R,G,B,A (0 to 1), #RRGGBB, or white, black, grey, paraview",
            short(s)
        ));
    }
    let v = numbers(t, n, "R,G,B[,A]")?;
    if let Some(x) = v.iter().find(|x| !(0.0..=1.0).contains(*x)) {
        return Err(format!("{}: colour channels are 0 to 1", num(*x)));
    }
    Ok(v)
}

fn parse_slice(s: &str) -> Result<[f64; 6], String> {
    let v = numbers(s, 6, "OX,OY,OZ,NX,NY,NZ")?;
    if v[3] == 0.0 && v[4] == 0.0 && v[5] == 0.0 {
        return Err("the normal is zero".into());
    }
    Ok([v[0], v[1], v[2], v[3], v[4], v[5]])
}
