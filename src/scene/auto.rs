//! A first scene for data without a scene file: the camera frames the bounds (perspective,
//! a three-quarter view by default), the field is [`default_field`]'s (the file's active
//! scalars, else a varying point field that is not a tag; [`crate::mesh::CONSTANT_FIELD`]
//! for data without fields), the transfer function is a colour map over the
//! field's range with the opacity of [`default_opacity`], 512 × 512. [`default_scene_json`] writes it as a
//! scene file (what `tetcast scene MESH` prints), so the scene rendered and the scene saved
//! for editing are the same text.

use crate::mesh::CONSTANT_FIELD;
use glam::DVec3;
use serde_json::json;

use crate::base::error::{Error, Result};
use crate::base::text::{q, short};

/// The default image side (pixels).
pub const DEFAULT_SIZE: u32 = 512;

/// The colour map when none is asked for (ParaView's default).
pub const DEFAULT_COLORMAP: &str = "Cool to Warm";

/// The background (ParaView's default blue-grey), so that an image where nothing is
/// opaque is not black.
pub const DEFAULT_BACKGROUND: [f64; 3] = [0.32, 0.34, 0.43];

/// One field of the data, for choosing and for the range.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldSummary {
    /// The name.
    pub name: String,
    /// On points (else on cells).
    pub on_points: bool,
    /// Components per tuple.
    pub components: usize,
    /// Range of the values (of the magnitude for vectors), finite values only.
    pub range: Option<(f64, f64)>,
}

/// What the default scene is made from.
#[derive(Debug, Clone, PartialEq)]
pub struct DataSummary {
    /// Axis-aligned bounds, world units.
    pub bounds: (DVec3, DVec3),
    /// The fields, in the data's order.
    pub fields: Vec<FieldSummary>,
    /// The field the file declares active (VTK's `Scalars="…"`), when it is one of `fields`.
    pub active: Option<String>,
}

impl DataSummary {
    /// What the default scene needs to know of a mesh: its bounds, its fields (ranges of
    /// the magnitude) and the field the file declares active.
    pub fn of_mesh(mesh: &crate::mesh::Mesh) -> DataSummary {
        DataSummary {
            bounds: mesh.bounds(),
            active: mesh
                .active_scalars()
                .filter(|a| mesh.fields().iter().any(|f| f.name == *a))
                .map(str::to_string),
            fields: mesh
                .fields()
                .iter()
                .map(|f| FieldSummary {
                    name: f.name.clone(),
                    on_points: f.association == crate::mesh::Association::Point,
                    components: f.components,
                    range: f.range(crate::mesh::Component::Magnitude),
                })
                .collect(),
        }
    }

    /// What the default scene needs to know of a grid file (an unnamed array is `values`).
    pub fn of_grid(g: &crate::grid::GridData) -> DataSummary {
        DataSummary {
            bounds: g.geometry.bounds(),
            active: None,
            fields: g
                .arrays
                .iter()
                .map(|a| {
                    let mut r = (f64::INFINITY, f64::NEG_INFINITY);
                    for t in a.values.chunks(a.components.max(1)) {
                        let v = if t.len() == 1 {
                            t[0] as f64
                        } else {
                            t.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt()
                        };
                        if v.is_finite() {
                            r = (r.0.min(v), r.1.max(v));
                        }
                    }
                    FieldSummary {
                        name: if a.name.is_empty() {
                            "values".into()
                        } else {
                            a.name.clone()
                        },
                        on_points: true,
                        components: a.components,
                        range: (r.0 <= r.1).then_some(r),
                    }
                })
                .collect(),
        }
    }
}

/// Where the camera looks from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum View {
    /// A three-quarter view from the −y, +x, +z side, z up.
    #[default]
    Iso,
    /// Looking along +x (from the −x side), as ParaView's "+X" view button.
    PlusX,
    /// Looking along −x.
    MinusX,
    /// Looking along +y.
    PlusY,
    /// Looking along −y.
    MinusY,
    /// Looking along +z (from below), y up.
    PlusZ,
    /// Looking along −z (from above), y up.
    MinusZ,
}

impl View {
    /// Parses `iso`, `+x`, `-x`, `+y`, `-y`, `+z`, `-z` (case-insensitive).
    pub fn parse(s: &str) -> std::result::Result<View, String> {
        Ok(match s.trim().to_ascii_lowercase().as_str() {
            "iso" | "isometric" | "default" => View::Iso,
            "+x" | "x" => View::PlusX,
            "-x" => View::MinusX,
            "+y" | "y" => View::PlusY,
            "-y" => View::MinusY,
            "+z" | "z" => View::PlusZ,
            "-z" => View::MinusZ,
            _ => {
                return Err(format!(
                    "unknown view {}; expected iso, +x, -x, +y, -y, +z or -z",
                    q(s)
                ))
            }
        })
    }

    /// The direction the camera looks in and its up vector.
    fn directions(self) -> (DVec3, DVec3) {
        match self {
            View::Iso => (DVec3::new(-0.55, 0.75, -0.45).normalize(), DVec3::Z),
            View::PlusX => (DVec3::X, DVec3::Z),
            View::MinusX => (-DVec3::X, DVec3::Z),
            View::PlusY => (DVec3::Y, DVec3::Z),
            View::MinusY => (-DVec3::Y, DVec3::Z),
            View::PlusZ => (DVec3::Z, DVec3::Y),
            View::MinusZ => (-DVec3::Z, DVec3::Y),
        }
    }
}

/// The colour map of the default scene.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ColormapChoice {
    /// A preset by name ([`crate::base::colormap::PRESETS`]).
    Preset(String),
    /// A ParaView colour-map `.json` file (a path as the scene file would give it).
    File(String),
}

impl ColormapChoice {
    /// A name ending in `.json` is a file, anything else a preset name.
    pub fn parse(s: &str) -> ColormapChoice {
        if s.to_ascii_lowercase().ends_with(".json") {
            ColormapChoice::File(s.to_string())
        } else {
            ColormapChoice::Preset(s.to_string())
        }
    }
}

/// Choices for the default scene (all optional).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AutoOptions {
    /// The field (must exist); default: [`default_field`]'s.
    pub field: Option<String>,
    /// Image size; default 512 × 512.
    pub size: Option<(u32, u32)>,
    /// The view; default [`View::Iso`].
    pub view: View,
    /// The colour map; default [`DEFAULT_COLORMAP`].
    pub colormap: Option<ColormapChoice>,
}

/// The field the default scene renders (see the module documentation); an unknown
/// `--field` is an error listing the fields present.
pub fn choose_field<'a>(
    data: &'a DataSummary,
    asked: Option<&str>,
) -> Result<Option<&'a FieldSummary>> {
    if let Some(name) = asked {
        if name.is_empty() {
            return Err(Error::Field(format!(
                "the field name is empty; the data has {}",
                field_list(data)
            )));
        }
        return match data.fields.iter().find(|f| f.name == name) {
            Some(f) => Ok(Some(f)),
            None if name == CONSTANT_FIELD => Ok(None),
            None => Err(Error::Field(format!(
                "no field {}; the data has {}",
                q(name),
                field_list(data)
            ))),
        };
    }
    Ok(default_field(data).map(|c| c.field))
}

/// Names of arrays that tag cells or points (partitions, ghost levels, physical groups,
/// original ids) rather than measure something: the default field avoids them.
pub const TAG_FIELDS: &[&str] = &[
    "rank",
    "procid",
    "processorid",
    "vtkghosttype",
    "vtkoriginalcellids",
    "vtkoriginalpointids",
    "vtkvalidpointmask",
    "gmsh:physical",
    "gmsh:geometrical",
    "cellentityids",
    "materialids",
    "medit:ref",
    "globalids",
    "globalnodeid",
    "globalelementid",
    "global_ids",
    "partition",
    "blockid",
    "block_id",
    "element_id",
    "node_id",
    "ids",
];

/// Whether `name` is one of [`TAG_FIELDS`] (case-insensitive).
pub fn is_tag_field(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    TAG_FIELDS.contains(&n.as_str())
}

/// Why the default field was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldReason {
    /// The file declares it active (VTK's `Scalars="…"`, PyVista's active scalars).
    Active,
    /// The first point field that varies and is not a tag ([`TAG_FIELDS`]).
    VaryingPoint,
    /// The first cell field that varies and is not a tag.
    VaryingCell,
    /// No field varies (or all are tags): the first point field, else the first field.
    First,
}

/// The default field and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldChoice<'a> {
    /// The field.
    pub field: &'a FieldSummary,
    /// Why it was chosen.
    pub reason: FieldReason,
}

/// The field a scene renders when none is asked for, as ParaView chooses: the file's
/// active scalars, else the first point field that varies and is not a tag
/// ([`TAG_FIELDS`]: partition ids, ghost levels, physical groups), else such a cell field,
/// else the first point field, else the first field; `None` when the data has no fields.
pub fn default_field(data: &DataSummary) -> Option<FieldChoice<'_>> {
    let pick = |field, reason| Some(FieldChoice { field, reason });
    if let Some(f) = data
        .active
        .as_deref()
        .and_then(|a| data.fields.iter().find(|f| f.name == a))
    {
        return pick(f, FieldReason::Active);
    }
    let varies = |f: &&FieldSummary| f.range.is_some_and(|(a, b)| a < b) && !is_tag_field(&f.name);
    if let Some(f) = data.fields.iter().filter(|f| f.on_points).find(varies) {
        return pick(f, FieldReason::VaryingPoint);
    }
    if let Some(f) = data.fields.iter().filter(|f| !f.on_points).find(varies) {
        return pick(f, FieldReason::VaryingCell);
    }
    data.fields
        .iter()
        .find(|f| f.on_points)
        .or_else(|| data.fields.first())
        .and_then(|f| pick(f, FieldReason::First))
}

/// A one-line note on the default field when the data has several: which was chosen, why,
/// and the others (`None` with fewer than two fields).
pub fn field_note(data: &DataSummary) -> Option<String> {
    if data.fields.len() < 2 {
        return None;
    }
    let c = default_field(data)?;
    let why = match c.reason {
        FieldReason::Active => "the file's active scalars",
        FieldReason::VaryingPoint => "the first point field that varies",
        FieldReason::VaryingCell => "the first cell field that varies (no point field does)",
        FieldReason::First => "no field varies",
    };
    let others = DataSummary {
        bounds: data.bounds,
        fields: data
            .fields
            .iter()
            .filter(|f| f.name != c.field.name)
            .cloned()
            .collect(),
        active: None,
    };
    Some(format!(
        "rendering field {} ({why}); also {}; choose with --field",
        q(&short(&c.field.name)),
        field_list(&others)
    ))
}

/// The fields of `data` for messages: `'f' (point), 'rho' (cell)`, or "no fields".
pub fn field_list(data: &DataSummary) -> String {
    if data.fields.is_empty() {
        return "no fields".into();
    }
    data.fields
        .iter()
        .map(|f| {
            format!(
                "{} ({}{})",
                q(&short(&f.name)),
                if f.on_points { "point" } else { "cell" },
                if f.components > 1 {
                    format!(", {} components", f.components)
                } else {
                    String::new()
                }
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// How many evenly spaced opacities [`default_opacity`] gives.
pub const DEFAULT_OPACITY_POINTS: usize = 17;

/// The faint opacity every value of the range keeps in the default scene (per
/// `unit_distance`, a quarter of the bounds' diagonal): the extent of the data shows as a
/// light haze (about 11% along the whole diagonal) without hiding what is behind.
pub const DEFAULT_OPACITY_FLOOR: f64 = 0.03;

/// The default scene's opacity: [`DEFAULT_OPACITY_POINTS`] values evenly spaced over the
/// field's range (the scene key `"opacity": [a0, …]`), `a(x) = max(floor, (1e-6/255)^(1 − x))`
/// at the position `x ∈ [0, 1]` in the range: PyVista's `geom` curve
/// ([`crate::scene::fit::PresetShape::Geom`]) over the faint [`DEFAULT_OPACITY_FLOOR`].
/// Everything below about 80% of the range is nearly transparent and the field's highest
/// values are opaque, so a field whose bulk ("free stream") lies below the top of its range
/// shows its high-valued structures instead of a fog of the bulk value (ParaView's default,
/// a linear ramp from 0 to 1, gives the bulk value most of the opacity). It depends on the
/// range only: a field whose bulk is its maximum shows that bulk (give an opacity, e.g.
/// `"opacity": "geom_r"`).
pub fn default_opacity() -> Vec<f64> {
    let n = DEFAULT_OPACITY_POINTS;
    let geom = super::fit::OpacityPreset {
        shape: super::fit::PresetShape::Geom,
        reversed: false,
    };
    (0..n)
        .map(|i| {
            let a = geom
                .at(i as f64 / (n - 1) as f64)
                .max(DEFAULT_OPACITY_FLOOR);
            // Rounded so that the scene file reads well.
            (a * 1e4).round() / 1e4
        })
        .collect()
}

/// The colour names the CLI's `--background` and Python's `background=` take, linear RGB
/// in [0, 1]: `white`, `black`, `grey` (`gray`), `paraview` ([`DEFAULT_BACKGROUND`]).
pub const COLOR_NAMES: &[(&str, [f64; 3])] = &[
    ("white", [1.0, 1.0, 1.0]),
    ("black", [0.0, 0.0, 0.0]),
    ("grey", [0.5, 0.5, 0.5]),
    ("gray", [0.5, 0.5, 0.5]),
    ("paraview", DEFAULT_BACKGROUND),
];

/// A colour given as text: one of [`COLOR_NAMES`] (case and surrounding spaces not
/// significant) or `#RRGGBB` (each channel `/ 255`), as linear RGB in [0, 1]; `None` for any
/// other text (numbers are the caller's to parse); `Some(Err)` for a malformed `#…`.
pub fn color_from_text(text: &str) -> Option<std::result::Result<[f64; 3], String>> {
    let t = text.trim();
    let lower = t.to_ascii_lowercase();
    if let Some((_, c)) = COLOR_NAMES.iter().find(|(n, _)| *n == lower) {
        return Some(Ok(*c));
    }
    let hex = t.strip_prefix('#')?;
    if hex.len() != 6 || !hex.chars().all(|c| c.is_ascii_hexdigit()) {
        return Some(Err(format!("'{}': a hex colour is #RRGGBB", short(text))));
    }
    let channel =
        |i: usize| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).map(|v| v as f64 / 255.0);
    Some(match (channel(0), channel(1), channel(2)) {
        (Ok(r), Ok(g), Ok(b)) => Ok([r, g, b]),
        _ => Err(format!("'{}': a hex colour is #RRGGBB", short(text))),
    })
}

/// The default scene as scene-file JSON (pretty-printed).
pub fn default_scene_json(data: &DataSummary, opts: &AutoOptions) -> Result<String> {
    let (lo, hi) = data.bounds;
    if !(lo.is_finite() && hi.is_finite()) || (hi - lo).min_element() < 0.0 {
        return Err(Error::Unsupported("the data has no finite bounds".into()));
    }
    let field = choose_field(data, opts.field.as_deref())?;
    let (name, range) = match field {
        Some(f) => (f.name.clone(), f.range.unwrap_or((0.0, 1.0))),
        None => (CONSTANT_FIELD.to_string(), (0.0, 1.0)),
    };
    // The range written into the scene is the data's: a range too wide is the field's fault.
    crate::scene::fit::check_data_range(&name, range)?;
    let (w, h) = opts.size.unwrap_or((DEFAULT_SIZE, DEFAULT_SIZE));
    let center = (lo + hi) * 0.5;
    let diag = (hi - lo).length().max(f64::MIN_POSITIVE.sqrt());
    let fov_y: f64 = 30.0;
    // The narrower of the two fields of view must hold the bounding sphere.
    let aspect = w as f64 / h as f64;
    let half = (fov_y.to_radians() / 2.0)
        .tan()
        .min((fov_y.to_radians() / 2.0).tan() * aspect);
    let dist = 0.5 * diag / half.atan().sin() * 1.05;
    let (dir, up) = opts.view.directions();
    let eye = center - dir * dist;
    let mut tf = json!({
        "range": [range.0, range.1],
        "opacity": default_opacity(),
        "unit_distance": diag / 4.0,
    });
    match &opts.colormap {
        None => tf["preset"] = json!(DEFAULT_COLORMAP),
        Some(ColormapChoice::Preset(p)) => {
            if crate::base::colormap::preset(p).is_none() {
                return Err(Error::Unsupported(
                    crate::base::colormap::unknown_preset_message(p),
                ));
            }
            tf["preset"] = json!(p)
        }
        Some(ColormapChoice::File(f)) => tf["file"] = json!(f),
    }
    if field.is_none() {
        // A constant field: one colour, the shape by its thickness.
        tf["range"] = json!([0.0, 2.0]);
        tf["opacity"] = json!([0.3, 0.3]);
    }
    let scene = json!({
        "image": {"width": w, "height": h},
        "camera": {
            "projection": "perspective",
            "eye": eye.to_array(),
            "target": center.to_array(),
            "up": up.to_array(),
            "fov_y_deg": fov_y,
        },
        "field": name,
        "transfer_function": tf,
        "background": DEFAULT_BACKGROUND,
    });
    serde_json::to_string_pretty(&scene)
        .map_err(|e| Error::Unsupported(format!("cannot write the scene: {e}")))
}
