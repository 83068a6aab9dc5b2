//! The scene file (JSON): its schema as serde structs (unknown keys are errors naming the
//! key; closed sets of names are enums), and the validation of each section into library
//! objects, with errors that name the JSON path. The rules that tie sections together are
//! the [`super::SceneBuilder`]'s, shared with scenes made in memory.

use std::path::Path;

use glam::DVec3;
use serde::Deserialize;

use super::fit::{self, FitOpacity, TfFit};
use super::{
    AdaptiveSampling, Clipping, Integrator, Interpolation, Mode, Order, Sampling, Scene,
    MAX_IMAGE_SIDE, MAX_LIGHTS,
};
use crate::base::camera::{Camera, Projection};
use crate::base::colormap;
use crate::base::error::{Error, Location, Result};
use crate::base::text::{num, one_line};
use crate::base::transfer::{OpacityModel, TransferFunction};
use crate::integrate::iso::{ColorBy, IsoSurface, MAX_ISOSURFACES};
use crate::integrate::shading::{Light, Shading};
use crate::mesh::Component;

/// `shadows.ambient` when not given.
pub const DEFAULT_SHADOW_AMBIENT: f64 = 0.2;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    image: ImageFile,
    camera: CameraFile,
    field: String,
    #[serde(default)]
    component: Option<ComponentFile>,
    transfer_function: TfFile,
    #[serde(default)]
    mode: Option<ModeName>,
    #[serde(default)]
    background: Option<Vec<f64>>,
    #[serde(default)]
    early_termination: Option<f64>,
    #[serde(default)]
    integrator: Option<IntegratorName>,
    #[serde(default)]
    step: Option<f64>,
    #[serde(default)]
    preintegration: Option<PreintFile>,
    #[serde(default)]
    isovalue: Option<IsoValueFile>,
    #[serde(default)]
    isosurfaces: Option<Vec<IsoFile>>,
    #[serde(default)]
    shading: Option<ShadingFile>,
    #[serde(default)]
    order: Option<OrderName>,
    #[serde(default)]
    depth_threshold: Option<f64>,
    #[serde(default)]
    interpolation: Option<InterpolationName>,
    #[serde(default)]
    sampling: Option<SamplingFile>,
    #[serde(default)]
    surfaces: Option<Vec<SurfaceFile>>,
    #[serde(default)]
    clip_planes: Option<Vec<ClipPlaneFile>>,
    #[serde(default)]
    crop_box: Option<CropBoxFile>,
    #[serde(default)]
    cap: Option<bool>,
    #[serde(default)]
    samples_per_pixel: Option<u32>,
    #[serde(default)]
    pixel_filter: Option<PixelFilterName>,
    #[serde(default)]
    camera_path: Option<CameraPathFile>,
    /// `true` or a [`LegendFile`].
    #[serde(default)]
    legend: Option<serde_json::Value>,
    /// `true` or an [`OutlineFile`].
    #[serde(default)]
    outline: Option<serde_json::Value>,
    #[serde(default)]
    axes: Option<bool>,
    #[serde(default)]
    title: Option<String>,
    /// `true` or a [`BoundaryFile`].
    #[serde(default)]
    boundary: Option<serde_json::Value>,
    #[serde(default)]
    slices: Option<Vec<SliceFile>>,
    #[serde(default)]
    st_contours: Option<StContoursFile>,
    #[serde(default)]
    shadows: Option<ShadowsFile>,
    #[serde(default)]
    backend: Option<BackendName>,
}

/// `st_contours`: spatio-temporal contour lines of a series.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StContoursFile {
    #[serde(default)]
    levels: Vec<f64>,
    #[serde(default)]
    color: Option<[f64; 3]>,
    #[serde(default)]
    width: Option<f64>,
    #[serde(default)]
    samples: Option<u32>,
}

/// `shadows`: the light's direction, the ambient fraction and the method.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShadowsFile {
    #[serde(default)]
    direction: Option<[f64; 3]>,
    #[serde(default)]
    ambient: Option<f64>,
    #[serde(default)]
    method: Option<ShadowMethodName>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum ShadowMethodName {
    Vertex,
    Exact,
}

/// `boundary` as an object (every key optional: [`crate::context::Boundary`]'s
/// defaults).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct BoundaryFile {
    #[serde(default)]
    opacity: Option<f64>,
    #[serde(default)]
    color: Option<[f64; 3]>,
    #[serde(default)]
    style: Option<BoundaryStyleName>,
    #[serde(default)]
    edge_width: Option<f64>,
    #[serde(default)]
    edge_color: Option<[f64; 3]>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum BoundaryStyleName {
    Surface,
    Wireframe,
    SurfaceWithEdges,
}

/// One entry of `slices`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SliceFile {
    origin: [f64; 3],
    normal: [f64; 3],
}

/// `boundary` and `slices` (ranges checked by the builder).
fn context(f: &SceneFile) -> Result<crate::base::context::Context> {
    use crate::base::context::{Boundary, BoundaryStyle, Context, Slice};
    let boundary = flag_or::<BoundaryFile>(&f.boundary, "boundary")?.map(|b| {
        let d = Boundary::default();
        Boundary {
            opacity: b.opacity.unwrap_or(d.opacity),
            color: b.color.unwrap_or(d.color),
            style: match b.style {
                None | Some(BoundaryStyleName::Surface) => BoundaryStyle::Surface,
                Some(BoundaryStyleName::Wireframe) => BoundaryStyle::Wireframe,
                Some(BoundaryStyleName::SurfaceWithEdges) => BoundaryStyle::SurfaceWithEdges,
            },
            edge_width: b.edge_width.unwrap_or(d.edge_width),
            edge_color: b.edge_color.unwrap_or(d.edge_color),
        }
    });
    let slices = f
        .slices
        .iter()
        .flatten()
        .map(|s| Slice {
            origin: DVec3::from_array(s.origin),
            normal: DVec3::from_array(s.normal),
        })
        .collect();
    Ok(Context { boundary, slices })
}

/// `camera_path`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraPathFile {
    #[serde(default)]
    interpolation: Option<PathInterpolationName>,
    keys: Vec<CameraKeyFile>,
}

/// One entry of `camera_path.keys`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraKeyFile {
    frame: usize,
    eye: [f64; 3],
    target: [f64; 3],
    up: [f64; 3],
    #[serde(default)]
    fov_y_deg: Option<f64>,
    #[serde(default)]
    height: Option<f64>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum PathInterpolationName {
    Spline,
    Linear,
}

/// `camera_path` (checked by the builder; coordinates finite here).
fn camera_path(f: &CameraPathFile) -> Result<super::camera_path::CameraPath> {
    use super::camera_path::{CameraKey, CameraPath, PathInterpolation, MAX_KEYS};
    if f.keys.len() > MAX_KEYS {
        return Err(Error::scene(
            "camera_path.keys",
            format!("{} keys: give 2 to {MAX_KEYS}", f.keys.len()),
        ));
    }
    let mut keys = Vec::with_capacity(f.keys.len());
    for (i, k) in f.keys.iter().enumerate() {
        let at = |name: &str| format!("camera_path.keys[{i}].{name}");
        keys.push(CameraKey {
            frame: k.frame,
            eye: finite3(k.eye, &at("eye"))?,
            target: finite3(k.target, &at("target"))?,
            up: finite3(k.up, &at("up"))?,
            fov_y_deg: k.fov_y_deg,
            height: k.height,
        });
    }
    Ok(CameraPath {
        keys,
        interpolation: match f.interpolation {
            None | Some(PathInterpolationName::Spline) => PathInterpolation::Spline,
            Some(PathInterpolationName::Linear) => PathInterpolation::Linear,
        },
    })
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum PixelFilterName {
    Box,
    Tent,
}

/// `legend` as an object.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct LegendFile {
    #[serde(default)]
    position: Option<LegendPositionName>,
    #[serde(default)]
    title: Option<String>,
    #[serde(default)]
    ticks: Option<u32>,
    #[serde(default)]
    format: Option<String>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum LegendPositionName {
    Right,
    Left,
    Top,
    Bottom,
}

/// `outline` as an object.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutlineFile {
    #[serde(default)]
    color: Option<[f64; 3]>,
    #[serde(default)]
    width: Option<f64>,
}

/// A key that is `true`/`false` or an object of settings: `None` for `false`, the
/// defaults for `true`, else the object (its errors at `key`).
fn flag_or<T: serde::de::DeserializeOwned + Default>(
    v: &Option<serde_json::Value>,
    key: &str,
) -> Result<Option<T>> {
    match v {
        None | Some(serde_json::Value::Bool(false)) => Ok(None),
        Some(serde_json::Value::Bool(true)) => Ok(Some(T::default())),
        Some(o @ serde_json::Value::Object(_)) => {
            let t: T = serde_path_to_error::deserialize(o.clone()).map_err(|e| {
                let at = e.path().to_string();
                let path = if at == "." {
                    key.to_string()
                } else {
                    format!("{key}.{}", one_line(&at))
                };
                let msg = friendly(&path, &one_line(&e.into_inner().to_string()));
                Error::scene(path, msg)
            })?;
            Ok(Some(t))
        }
        Some(_) => Err(Error::scene(key, "expected true, false or an object")),
    }
}

/// `legend`, `outline`, `axes` and `title`.
fn figure(f: &SceneFile) -> Result<super::figure::Figure> {
    use super::figure::{Figure, Legend, LegendPosition, Outline, TickFormat};
    let legend = flag_or::<LegendFile>(&f.legend, "legend")?
        .map(|l| -> Result<Legend> {
            Ok(Legend {
                position: match l.position {
                    None | Some(LegendPositionName::Right) => LegendPosition::Right,
                    Some(LegendPositionName::Left) => LegendPosition::Left,
                    Some(LegendPositionName::Top) => LegendPosition::Top,
                    Some(LegendPositionName::Bottom) => LegendPosition::Bottom,
                },
                title: l.title,
                ticks: l.ticks,
                format: match &l.format {
                    None => TickFormat::Auto,
                    Some(s) => {
                        TickFormat::parse(s).map_err(|m| Error::scene("legend.format", m))?
                    }
                },
            })
        })
        .transpose()?;
    let outline = flag_or::<OutlineFile>(&f.outline, "outline")?.map(|o| Outline {
        color: o.color,
        width: o.width,
    });
    Ok(Figure {
        legend,
        outline,
        axes: f.axes.unwrap_or(false),
        title: f.title.clone(),
    })
}

/// One entry of `clip_planes`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ClipPlaneFile {
    origin: [f64; 3],
    normal: [f64; 3],
}

/// `crop_box`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CropBoxFile {
    min: [f64; 3],
    max: [f64; 3],
}

/// One entry of `surfaces`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SurfaceFile {
    path: String,
    #[serde(default)]
    color: Option<[f64; 3]>,
    #[serde(default)]
    lighting: Option<LightingName>,
}

/// `"sampling": {"mode": "adaptive", "tolerance": τ, "initial_spacing": n}`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SamplingFile {
    mode: SamplingModeName,
    #[serde(default)]
    tolerance: Option<f64>,
    #[serde(default)]
    initial_spacing: Option<u32>,
}

/// `"preintegration": {"scalars": n, "depths": m}` (the pre-integrated integrator's table).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PreintFile {
    #[serde(default)]
    scalars: Option<u32>,
    #[serde(default)]
    depths: Option<u32>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum LightingName {
    None,
    Shaded,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum SamplingModeName {
    Full,
    Adaptive,
}

fn sampling(f: &Option<SamplingFile>) -> Result<Sampling> {
    let Some(f) = f else {
        return Ok(Sampling::Full);
    };
    match f.mode {
        SamplingModeName::Full => {
            if f.tolerance.is_some() || f.initial_spacing.is_some() {
                return Err(Error::scene(
                    "sampling",
                    "'tolerance' and 'initial_spacing' apply to \"mode\": \"adaptive\"",
                ));
            }
            Ok(Sampling::Full)
        }
        SamplingModeName::Adaptive => {
            let d = AdaptiveSampling::default();
            Ok(Sampling::Adaptive(AdaptiveSampling {
                tolerance: f.tolerance.unwrap_or(d.tolerance),
                initial_spacing: f.initial_spacing.unwrap_or(d.initial_spacing),
            }))
        }
    }
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum ModeName {
    Dvr,
    Mip,
    Average,
    Xray,
    Iso,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum IntegratorName {
    Exact,
    Preintegrated,
    Riemann,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum BackendName {
    Cpu,
    Gpu,
    Auto,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum OrderName {
    FrontToBack,
    BackToFront,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum InterpolationName {
    Trilinear,
    Nearest,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum ProjectionName {
    Perspective,
    Orthographic,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum OpacityModelName {
    Slab,
    Attenuation,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum GradientName {
    Cell,
    Smooth,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct IsoFile {
    value: f64,
    #[serde(default)]
    color: Option<[f64; 3]>,
    #[serde(default)]
    opacity: Option<f64>,
    #[serde(default)]
    color_by: Option<String>,
    #[serde(default)]
    color_range: Option<[f64; 2]>,
}

/// `isovalue`: a number, or an object as an entry of `isosurfaces` (to colour iso mode's
/// surface by another field).
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum IsoValueFile {
    Value(f64),
    Surface(IsoFile),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShadingFile {
    #[serde(default)]
    ambient: Option<f64>,
    #[serde(default)]
    diffuse: Option<f64>,
    #[serde(default)]
    specular: Option<f64>,
    #[serde(default)]
    shininess: Option<f64>,
    #[serde(default)]
    gradient: Option<GradientName>,
    #[serde(default)]
    gradient_modulation: Option<bool>,
    #[serde(default)]
    lights: Option<Vec<LightFile>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LightFile {
    #[serde(default)]
    direction: Option<[f64; 3]>,
    #[serde(default)]
    intensity: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ImageFile {
    width: u32,
    height: u32,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    /// Default: perspective.
    #[serde(default)]
    projection: Option<ProjectionName>,
    eye: [f64; 3],
    target: [f64; 3],
    up: [f64; 3],
    #[serde(default)]
    fov_y_deg: Option<f64>,
    #[serde(default)]
    height: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum ComponentFile {
    Index(usize),
    Name(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TfFile {
    #[serde(default)]
    points: Option<Vec<[f64; 5]>>,
    #[serde(default)]
    color: Option<Vec<[f64; 4]>>,
    #[serde(default)]
    opacity: Option<OpacityFile>,
    #[serde(default)]
    unit_distance: Option<f64>,
    #[serde(default)]
    opacity_model: Option<OpacityModelName>,
    #[serde(default)]
    nan_color: Option<Vec<f64>>,
    #[serde(default)]
    preset: Option<String>,
    #[serde(default)]
    file: Option<String>,
    #[serde(default)]
    range: Option<[f64; 2]>,
    #[serde(default)]
    opacity_ramp: Option<[f64; 2]>,
    #[serde(default)]
    use_file_range: Option<bool>,
    #[serde(default)]
    scale: Option<ScaleName>,
}

/// `transfer_function.opacity`: points `[[s, a], …]`, opacities evenly spaced over the
/// range `[a0, …, an]` (with a colour map), or a preset name (with a colour map).
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum OpacityFile {
    Points(Vec<[f64; 2]>),
    Even(Vec<f64>),
    Preset(String),
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum ScaleName {
    Linear,
    Log,
}

/// Read and validate a scene file; errors name the file.
pub fn from_file(path: &Path) -> Result<Scene> {
    let bytes = crate::io::binary::read_input(path, &crate::io::sniff::JSON_OBJECT)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        Error::parse(
            path,
            Location::Byte(e.valid_up_to() as u64),
            "scene file is not valid UTF-8",
        )
    })?;
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    from_json_str_in(text, Some(dir.unwrap_or(Path::new(".")))).map_err(|e| e.with_scene_path(path))
}

/// Read a scene file as JSON, complete or partial (see [`super::layers`]): its size
/// budgeted, UTF-8, an object; errors name the file (and the line and column of a syntax
/// error).
pub fn read_json(path: &Path) -> Result<serde_json::Value> {
    parse_json(path, &read_text(path)?)
}

/// A scene file's text (its size budgeted, UTF-8), read once: a pipe such as `/dev/stdin`
/// cannot be read twice, so [`parse_json`] and [`from_json_str_in`] take the text.
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = crate::io::binary::read_input(path, &crate::io::sniff::JSON_OBJECT)?;
    String::from_utf8(bytes).map_err(|e| {
        Error::parse(
            path,
            Location::Byte(e.utf8_error().valid_up_to() as u64),
            "scene file is not valid UTF-8",
        )
    })
}

/// [`read_json`] of text already read from `path` (named in errors).
pub fn parse_json(path: &Path, text: &str) -> Result<serde_json::Value> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| Error::Scene {
        path: Some(path.to_path_buf()),
        location: Location::Element(format!("line {}, column {}", e.line(), e.column())),
        message: one_line(&strip_position(&e.to_string())),
    })?;
    if !v.is_object() {
        return Err(Error::Scene {
            path: Some(path.to_path_buf()),
            location: Location::JsonPath("(top level)".into()),
            message: "a scene is a JSON object ({\"camera\": …, \"field\": …})".into(),
        });
    }
    Ok(v)
}

/// Validate a scene given as a JSON value (a resolved [`super::layers`] scene):
/// [`from_json_str_in`] without line and column in messages (the value has no text).
pub fn from_value_in(v: serde_json::Value, dir: Option<&Path>) -> Result<Scene> {
    let raw: SceneFile = serde_path_to_error::deserialize(v).map_err(|e| {
        let path = one_line(&e.path().to_string());
        let msg = friendly(&path, &one_line(&e.into_inner().to_string()));
        let location = match path.as_str() {
            "." | "?" => Location::JsonPath("(top level)".into()),
            _ => Location::JsonPath(path),
        };
        Error::Scene {
            path: None,
            location,
            message: msg,
        }
    })?;
    raw.validate(dir)
}

/// Parse and validate a scene from JSON text.
pub fn from_json_str(text: &str) -> Result<Scene> {
    from_json_str_in(text, None)
}

/// [`from_json_str`] with the directory that `transfer_function.file` is relative to
/// (`None`: the current directory).
pub fn from_json_str_in(text: &str, dir: Option<&Path>) -> Result<Scene> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let raw: SceneFile = serde_path_to_error::deserialize(de).map_err(|e| {
        // Keys and values quoted from the input may hold control characters.
        let path = one_line(&e.path().to_string());
        let inner = e.into_inner();
        let msg = friendly(&path, &one_line(&strip_position(&inner.to_string())));
        let (line, column) = (inner.line(), inner.column());
        let (location, message) = match path.as_str() {
            // No JSON path is known (syntax errors before the first key): the place is
            // the line and column.
            "?" => (
                Location::Element(format!("line {line}, column {column}")),
                msg,
            ),
            "." => (
                Location::JsonPath("(top level)".into()),
                format!("{msg} (line {line}, column {column})"),
            ),
            _ => (
                Location::JsonPath(path),
                format!("{msg} (line {line}, column {column})"),
            ),
        };
        Error::Scene {
            path: None,
            location,
            message,
        }
    })?;
    raw.validate(dir)
}

pub(crate) fn strip_position(s: &str) -> String {
    match s.rfind(" at line ") {
        Some(i) => s[..i].to_string(),
        None => s.to_string(),
    }
}

/// serde's "unknown variant `x`, expected one of `a`, `b`" for a closed set of names, said
/// as the scene's key: "unknown mode 'x' (expected "a" or "b")"; other messages as they are.
fn friendly(path: &str, msg: &str) -> String {
    let Some(rest) = msg.strip_prefix("unknown variant `") else {
        return msg.to_string();
    };
    let Some((value, expected)) = rest.split_once("`, expected ") else {
        return msg.to_string();
    };
    // The names are the backtick-quoted words: "`a`", "`a` or `b`", "one of `a`, `b`, `c`".
    let names: Vec<String> = expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(|n| format!("\"{n}\""))
        .collect();
    let list = match names.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, init)) => format!("{} or {last}", init.join(", ")),
        None => String::new(),
    };
    let key = path.rsplit('.').next().unwrap_or(path).replace('_', " ");
    format!(
        "unknown {key} '{}' (expected {list})",
        crate::base::text::short(value)
    )
}

fn finite3(v: [f64; 3], path: &str) -> Result<DVec3> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(DVec3::from_array(v))
    } else {
        Err(Error::scene(path, "coordinates must be finite numbers"))
    }
}

/// `image` and `camera`.
fn camera(image: &ImageFile, c: &CameraFile) -> Result<Camera> {
    let (w, h) = (image.width, image.height);
    if w == 0 || h == 0 {
        return Err(Error::scene(
            "image",
            format!("image size {w}x{h}: width and height must be at least 1"),
        ));
    }
    if w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(Error::scene(
            "image",
            format!("image size {w}x{h}: at most {MAX_IMAGE_SIDE} pixels per side"),
        ));
    }
    let projection = match c.projection.unwrap_or(ProjectionName::Perspective) {
        ProjectionName::Perspective => {
            if c.height.is_some() {
                return Err(Error::scene(
                    "camera.height",
                    "'height' is for orthographic cameras; perspective uses 'fov_y_deg'",
                ));
            }
            Projection::Perspective {
                fov_y_deg: c.fov_y_deg.unwrap_or(30.0),
            }
        }
        ProjectionName::Orthographic => {
            if c.fov_y_deg.is_some() {
                return Err(Error::scene(
                    "camera.fov_y_deg",
                    "'fov_y_deg' is for perspective cameras; orthographic uses 'height'",
                ));
            }
            Projection::Orthographic {
                height: c.height.ok_or_else(|| {
                    Error::scene(
                        "camera.height",
                        "orthographic cameras need 'height' (world height of the image)",
                    )
                })?,
            }
        }
    };
    Camera::new(
        finite3(c.eye, "camera.eye")?,
        finite3(c.target, "camera.target")?,
        finite3(c.up, "camera.up")?,
        projection,
        w,
        h,
    )
}

/// `component`.
fn component(c: &Option<ComponentFile>) -> Result<Component> {
    match c {
        None => Ok(Component::Magnitude),
        Some(ComponentFile::Index(i)) => Ok(Component::Index(*i)),
        Some(ComponentFile::Name(n)) if n == "magnitude" => Ok(Component::Magnitude),
        Some(ComponentFile::Name(n)) => Err(Error::scene(
            "component",
            format!(
                "unknown component '{}' (expected \"magnitude\" or 0, 1, 2, …)",
                crate::base::text::short(n)
            ),
        )),
    }
}

/// `transfer_function`: the transfer function, and for a colour map without a `range` the
/// fit that makes it from the data's range (the transfer function is then the map over
/// [0, 1]).
fn transfer_function(t: &TfFile, dir: Option<&Path>) -> Result<(TransferFunction, Option<TfFit>)> {
    let unit = t.unit_distance.unwrap_or(1.0);
    let model = match t.opacity_model {
        None | Some(OpacityModelName::Slab) => OpacityModel::Slab,
        Some(OpacityModelName::Attenuation) => OpacityModel::Attenuation,
    };
    let path = "transfer_function";
    let nan = match &t.nan_color {
        None => None,
        Some(c) if c.len() == 3 || c.len() == 4 => {
            Some(([c[0], c[1], c[2]], c.get(3).copied().unwrap_or(1.0)))
        }
        Some(c) => {
            return Err(Error::scene(
                "transfer_function.nan_color",
                format!("expected 3 or 4 numbers (RGB or RGBA), got {}", c.len()),
            ))
        }
    };
    if t.preset.is_some() || t.file.is_some() {
        return fitted_tf(t, dir, unit, model, nan);
    }
    for (given, key) in [
        (t.opacity_ramp.is_some(), "opacity_ramp"),
        (t.use_file_range.is_some(), "use_file_range"),
        (t.scale.is_some(), "scale"),
    ] {
        if given {
            return Err(Error::scene(
                format!("{path}.{key}"),
                "applies to a colour map ('preset' or 'file')",
            ));
        }
    }
    // `range` with explicit points rescales their positions onto it (ParaView's "Rescale
    // to Custom Range" of a colour map with control points).
    let mut points = t.points.clone();
    let mut color = t.color.clone();
    let mut opacity = t.opacity.clone();
    if let Some(r) = t.range {
        let mut xs: Vec<&mut f64> = Vec::new();
        xs.extend(points.iter_mut().flatten().map(|p| &mut p[0]));
        xs.extend(color.iter_mut().flatten().map(|p| &mut p[0]));
        if let Some(OpacityFile::Points(o)) = opacity.as_mut() {
            xs.extend(o.iter_mut().map(|p| &mut p[0]));
        }
        rescale_positions(r, xs)?;
    }
    let tf = match (&points, &color, &opacity) {
        (Some(p), None, None) => TransferFunction::from_points(p, unit, model, path)?,
        (None, Some(c), Some(OpacityFile::Points(o))) => {
            TransferFunction::from_split(c, o, unit, model, path)?
        }
        (None, Some(_), Some(_)) => {
            return Err(Error::scene(
                "transfer_function.opacity",
                "with 'color' points the opacity is points [[s, a], …]; a preset name or a list of opacities applies to a colour map ('preset' or 'file')",
            ));
        }
        (Some(_), _, _) => {
            return Err(Error::scene(
                path,
                "give either 'points' or 'color' + 'opacity', not both",
            ));
        }
        _ => {
            return Err(Error::scene(
                path,
                "needs 'points' ([[s, r, g, b, a], …]), both 'color' ([[s, r, g, b], …]) and 'opacity' ([[s, a], …]), or a colour map ('preset': \"Viridis\", or 'file': a ParaView colour-map .json)",
            ))
        }
    };
    let tf = match nan {
        None => tf,
        Some((rgb, a)) => tf.with_nan_color(rgb, a, unit, model, "transfer_function.nan_color")?,
    };
    Ok((tf, None))
}

/// Move the positions `xs` linearly from their own span `[min, max]` onto `range`
/// (`transfer_function.range` with explicit points): the lowest lands on `range[0]`, the
/// highest on `range[1]` exactly. Errors: a range that is not finite or not increasing, or
/// points that span no interval. Positions that are not finite are left for the transfer
/// function's own check.
fn rescale_positions(range: [f64; 2], xs: Vec<&mut f64>) -> Result<()> {
    let [lo, hi] = range;
    if !(lo.is_finite() && hi.is_finite() && lo < hi && lo.abs() <= 1e300 && hi.abs() <= 1e300) {
        return Err(Error::scene(
            "transfer_function.range",
            format!(
                "[{}, {}] must be finite with low < high (it rescales the points onto it)",
                num(lo),
                num(hi)
            ),
        ));
    }
    let finite = xs.iter().map(|x| **x).filter(|x| x.is_finite());
    let (x0, x1) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    // No finite position (x0 = +∞) or a single one: no span.
    if x0.is_nan() || x1.is_nan() || x0 >= x1 {
        return Err(Error::scene(
            "transfer_function.range",
            "the points span no interval to rescale onto the range",
        ));
    }
    let k = (hi - lo) / (x1 - x0);
    for x in xs {
        if !x.is_finite() {
            continue;
        }
        *x = if *x == x0 {
            lo
        } else if *x == x1 {
            hi
        } else {
            (lo + (*x - x0) * k).clamp(lo, hi)
        };
    }
    Ok(())
}

/// A transfer function from a colour map: `preset` (a name) or `file` (ParaView's
/// exported colour-map JSON, relative to the scene file), `range`, `opacity` (data units)
/// or `opacity_ramp`.
fn fitted_tf(
    t: &TfFile,
    dir: Option<&Path>,
    unit: f64,
    model: OpacityModel,
    nan: Option<([f64; 3], f64)>,
) -> Result<(TransferFunction, Option<TfFit>)> {
    let path = "transfer_function";
    if t.points.is_some() || t.color.is_some() {
        return Err(Error::scene(
            path,
            "give a colour map ('preset' or 'file') or control points ('points', 'color'), not both",
        ));
    }
    let map = match (&t.preset, &t.file) {
        (Some(_), Some(_)) => {
            return Err(Error::scene(path, "give 'preset' or 'file', not both"));
        }
        (Some(name), None) => colormap::preset(name).ok_or_else(|| {
            Error::scene(
                "transfer_function.preset",
                colormap::unknown_preset_message(name),
            )
        })?,
        (None, Some(f)) => {
            let p = dir.unwrap_or(Path::new(".")).join(f);
            load_colormap_file(&p).map_err(|m| Error::scene("transfer_function.file", m))?
        }
        (None, None) => return Err(Error::scene(path, "no colour map given")),
    };
    let range = match t.range {
        None => None,
        Some([lo, hi])
            if lo.is_finite()
                && hi.is_finite()
                && lo <= hi
                && lo.abs() <= 1e300
                && hi.abs() <= 1e300 =>
        {
            Some((lo, hi))
        }
        Some([lo, hi]) => {
            return Err(Error::scene(
                "transfer_function.range",
                format!("[{}, {}] must be finite with low <= high", num(lo), num(hi)),
            ))
        }
    };
    let opacity = match (&t.opacity, t.opacity_ramp) {
        (Some(_), Some(_)) => {
            return Err(Error::scene(
                path,
                "give 'opacity' or 'opacity_ramp', not both",
            ))
        }
        (Some(OpacityFile::Points(o)), None) => FitOpacity::Points(o.clone()),
        (Some(OpacityFile::Even(a)), None) => {
            fit::check_even(a, "transfer_function.opacity")?;
            FitOpacity::Even(a.clone())
        }
        (Some(OpacityFile::Preset(name)), None) => FitOpacity::Preset(
            fit::OpacityPreset::parse(name)
                .map_err(|m| Error::scene("transfer_function.opacity", m))?,
        ),
        (None, Some(r)) => {
            fit::check_ramp(r, "transfer_function.opacity_ramp")?;
            FitOpacity::Ramp(r)
        }
        (None, None) => FitOpacity::Map,
    };
    // Only the scene's own `nan_color` draws NaN (see the renderer's `scene_scalars`): a
    // preset's or a file's NaN colour does not.
    let fit = TfFit {
        map,
        range,
        use_map_range: t.use_file_range.unwrap_or(false),
        opacity,
        unit_distance: unit,
        model,
        scale: match t.scale {
            None | Some(ScaleName::Linear) => crate::base::transfer::ColorScale::Linear,
            Some(ScaleName::Log) => crate::base::transfer::ColorScale::Log,
        },
        nan_color: nan,
        iso_colors_from_tf: Vec::new(),
    };
    // Checked now (with the range, or over [0, 1]); made again for the data's range.
    let tf = fit.transfer_function(None, path)?;
    if range.is_some() || fit.use_map_range {
        Ok((tf, None))
    } else {
        Ok((tf, Some(fit)))
    }
}

/// Reads a ParaView colour-map `.json` (its first map); the message says what is wrong.
pub fn load_colormap_file(p: &Path) -> std::result::Result<colormap::ColorMap, String> {
    let shown = crate::base::text::show_path(p);
    let meta = std::fs::metadata(p).map_err(|e| format!("{shown}: {e}"))?;
    if !meta.is_file() {
        return Err(format!("{shown} is not a regular file"));
    }
    if meta.len() > colormap::MAX_JSON_BYTES as u64 {
        return Err(format!(
            "{shown}: {} bytes, more than a colour map may have ({})",
            meta.len(),
            colormap::MAX_JSON_BYTES
        ));
    }
    crate::io::output::note_read(p);
    let text = std::fs::read_to_string(p).map_err(|e| format!("{shown}: {e}"))?;
    colormap::from_paraview_json(&text, None).map_err(|m| format!("{shown}: {m}"))
}

/// `isovalue` (iso mode's single opaque surface: a number, or an object like an entry of
/// `isosurfaces`) and `isosurfaces`; colours default to the transfer function's at the
/// value, or come from another field (`color_by`, over its data range or `color_range`).
fn isosurfaces(f: &SceneFile, mode: Mode, tf: &TransferFunction) -> Result<Vec<IsoSurface>> {
    let mut out = Vec::new();
    if let Some(v) = &f.isovalue {
        if mode != Mode::Iso {
            return Err(Error::scene(
                "isovalue",
                "'isovalue' applies to \"mode\": \"iso\"; use 'isosurfaces' to add surfaces to DVR",
            ));
        }
        match v {
            IsoValueFile::Value(v) => {
                if !v.is_finite() {
                    return Err(Error::scene("isovalue", "must be a finite number"));
                }
                out.push(IsoSurface {
                    value: *v,
                    color: tf.color_opacity(*v).0,
                    opacity: 1.0,
                    color_by: None,
                });
            }
            IsoValueFile::Surface(iso) => out.push(iso_surface(iso, "isovalue", tf)?),
        }
    }
    let Some(list) = &f.isosurfaces else {
        return Ok(out);
    };
    if list.len() + out.len() > MAX_ISOSURFACES {
        return Err(Error::scene(
            "isosurfaces",
            format!("at most {MAX_ISOSURFACES} isosurfaces"),
        ));
    }
    for (i, iso) in list.iter().enumerate() {
        out.push(iso_surface(iso, &format!("isosurfaces[{i}]"), tf)?);
    }
    Ok(out)
}

/// One isosurface of the file at JSON path `path`.
fn iso_surface(iso: &IsoFile, path: &str, tf: &TransferFunction) -> Result<IsoSurface> {
    if !iso.value.is_finite() {
        return Err(Error::scene(
            format!("{path}.value"),
            "must be a finite number",
        ));
    }
    let color_by = match (&iso.color_by, iso.color_range) {
        (None, Some(_)) => {
            return Err(Error::scene(
                format!("{path}.color_range"),
                "applies with 'color_by' (the field whose values it spreads over the colours)",
            ))
        }
        (None, None) => None,
        (Some(_), _) if iso.color.is_some() => {
            return Err(Error::scene(path, "give 'color' or 'color_by', not both"))
        }
        (Some(name), range) => {
            if name.is_empty() {
                return Err(Error::scene(
                    format!("{path}.color_by"),
                    "the field name is empty: give the name of a field of the data",
                ));
            }
            if let Some([lo, hi]) = range {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(Error::scene(
                        format!("{path}.color_range"),
                        format!("[{}, {}] must be finite with low < high", num(lo), num(hi)),
                    ));
                }
            }
            Some(ColorBy {
                field: name.clone(),
                range,
            })
        }
    };
    Ok(IsoSurface {
        value: iso.value,
        color: iso.color.unwrap_or_else(|| tf.color_opacity(iso.value).0),
        opacity: iso.opacity.unwrap_or(1.0),
        color_by,
    })
}

/// `shading`; without `gradient`, smooth (vertex) gradients when the scene has isosurfaces
/// (`has_isos`, as ParaView's Contour filter computes point normals), per-tet otherwise.
fn shading(sf: &ShadingFile, has_isos: bool) -> Result<Shading> {
    let d = Shading::default();
    let lights = match &sf.lights {
        None => d.lights.clone(),
        Some(ls) if ls.is_empty() => {
            return Err(Error::scene(
                "shading.lights",
                "needs at least one light (omit it for a headlight)",
            ))
        }
        Some(ls) if ls.len() > MAX_LIGHTS => {
            return Err(Error::scene(
                "shading.lights",
                format!("{} lights; at most {MAX_LIGHTS} are supported", ls.len()),
            ))
        }
        Some(ls) => {
            let mut out = Vec::new();
            for (i, l) in ls.iter().enumerate() {
                let intensity = l.intensity.unwrap_or(1.0);
                out.push(match l.direction {
                    None => Light::Headlight { intensity },
                    Some(dir) => {
                        let v = DVec3::from_array(dir);
                        if !(v.is_finite() && v.length() > 0.0) {
                            return Err(Error::scene(
                                format!("shading.lights[{i}].direction"),
                                "must be a non-zero vector",
                            ));
                        }
                        Light::Directional {
                            direction: v.normalize(),
                            intensity,
                        }
                    }
                });
            }
            out
        }
    };
    let s = Shading {
        ambient: sf.ambient.unwrap_or(d.ambient),
        diffuse: sf.diffuse.unwrap_or(d.diffuse),
        specular: sf.specular.unwrap_or(d.specular),
        shininess: sf.shininess.unwrap_or(d.shininess),
        lights,
        smooth: match sf.gradient {
            Some(GradientName::Smooth) => true,
            Some(GradientName::Cell) => false,
            None => has_isos,
        },
        gradient_modulation: sf.gradient_modulation.unwrap_or(false),
    };
    check_shading(&s)?;
    Ok(s)
}

/// The ranges of a shading description (coefficients and light intensities non-negative
/// and finite; at most [`MAX_LIGHTS`] lights).
pub(super) fn check_shading(s: &Shading) -> Result<()> {
    for (name, x) in [
        ("ambient", s.ambient),
        ("diffuse", s.diffuse),
        ("specular", s.specular),
        ("shininess", s.shininess),
    ] {
        if !(x.is_finite() && x >= 0.0) {
            return Err(Error::scene(
                format!("shading.{name}"),
                format!("{} must be a non-negative number", num(x)),
            ));
        }
    }
    if s.lights.len() > MAX_LIGHTS {
        return Err(Error::scene(
            "shading.lights",
            format!(
                "{} lights; at most {MAX_LIGHTS} are supported",
                s.lights.len()
            ),
        ));
    }
    for (i, l) in s.lights.iter().enumerate() {
        let intensity = match l {
            Light::Headlight { intensity } | Light::Directional { intensity, .. } => *intensity,
        };
        if !(intensity.is_finite() && intensity >= 0.0) {
            return Err(Error::scene(
                format!("shading.lights[{i}].intensity"),
                "must be a non-negative number",
            ));
        }
    }
    Ok(())
}

/// `background`: RGB or RGBA.
fn background(b: &Option<Vec<f64>>) -> Result<[f64; 4]> {
    match b {
        None => Ok([0.0, 0.0, 0.0, 1.0]),
        Some(b) if b.len() == 3 || b.len() == 4 => {
            let mut out = [0.0, 0.0, 0.0, 1.0];
            out[..b.len()].copy_from_slice(b);
            Ok(out)
        }
        Some(b) => Err(Error::scene(
            "background",
            format!("expected 3 or 4 numbers (RGB or RGBA), got {}", b.len()),
        )),
    }
}

impl SceneFile {
    fn validate(self, dir: Option<&Path>) -> Result<Scene> {
        let camera = camera(&self.image, &self.camera)?;
        let component = component(&self.component)?;
        let (tf, mut fit) = transfer_function(&self.transfer_function, dir)?;
        let mode = match self.mode {
            None | Some(ModeName::Dvr) => Mode::Dvr,
            Some(ModeName::Mip) => Mode::Mip,
            Some(ModeName::Average) => Mode::Average,
            Some(ModeName::Xray) => Mode::Xray,
            Some(ModeName::Iso) => Mode::Iso,
        };
        let isos = isosurfaces(&self, mode, &tf)?;
        if let Some(f) = fit.as_mut() {
            let mut from_tf = Vec::new();
            match &self.isovalue {
                None => {}
                Some(IsoValueFile::Value(_)) => from_tf.push(true),
                Some(IsoValueFile::Surface(iso)) => from_tf.push(iso.color.is_none()),
            }
            for iso in self.isosurfaces.iter().flatten() {
                from_tf.push(iso.color.is_none());
            }
            f.iso_colors_from_tf = from_tf;
        }
        let has_isos = !isos.is_empty();
        let shading = self
            .shading
            .as_ref()
            .map(|s| shading(s, has_isos))
            .transpose()?;
        if self.preintegration.is_some()
            && !matches!(self.integrator, Some(IntegratorName::Preintegrated))
        {
            return Err(Error::scene(
                "preintegration",
                "the table's resolution applies to \"integrator\": \"preintegrated\"",
            ));
        }
        let integrator = match self.integrator {
            None | Some(IntegratorName::Exact) => Integrator::Exact,
            Some(IntegratorName::Preintegrated) => {
                let d = crate::integrate::PreintResolution::default();
                let f = self.preintegration.as_ref();
                Integrator::Preintegrated {
                    resolution: crate::integrate::PreintResolution {
                        scalars: f.and_then(|f| f.scalars).unwrap_or(d.scalars),
                        depths: f.and_then(|f| f.depths).unwrap_or(d.depths),
                    },
                }
            }
            Some(IntegratorName::Riemann) => Integrator::Riemann {
                step: self.step.ok_or_else(|| {
                    Error::scene("step", "the riemann integrator needs 'step' (world units)")
                })?,
            },
        };
        let fig = figure(&self)?;
        let ctx = context(&self)?;
        let path = self.camera_path.as_ref().map(camera_path).transpose()?;
        let mut b = Scene::builder(camera, self.field, tf)
            .component(component)
            .mode(mode)
            .background(background(&self.background)?)
            .integrator(integrator)
            .isosurfaces(isos)
            .shading(shading)
            .order(match self.order {
                None | Some(OrderName::FrontToBack) => Order::FrontToBack,
                Some(OrderName::BackToFront) => Order::BackToFront,
            })
            .step(self.step)
            .interpolation(match self.interpolation {
                None | Some(InterpolationName::Trilinear) => Interpolation::Trilinear,
                Some(InterpolationName::Nearest) => Interpolation::Nearest,
            })
            .sampling(sampling(&self.sampling)?)
            .backend(match self.backend {
                None | Some(BackendName::Cpu) => super::Backend::Cpu,
                Some(BackendName::Gpu) => super::Backend::Gpu,
                Some(BackendName::Auto) => super::Backend::Auto,
            });
        if let Some(e) = self.early_termination {
            b = b.early_termination(e);
        }
        if let Some(d) = self.depth_threshold {
            b = b.depth_threshold(d);
        }
        if let Some(list) = &self.surfaces {
            b = b.surfaces(surfaces(list, dir)?);
        }
        b = b.clipping(Clipping {
            planes: self
                .clip_planes
                .iter()
                .flatten()
                .map(|p| super::ClipPlane {
                    origin: DVec3::from_array(p.origin),
                    normal: DVec3::from_array(p.normal),
                })
                .collect(),
            crop_box: self.crop_box.as_ref().map(|c| super::CropBox {
                min: DVec3::from_array(c.min),
                max: DVec3::from_array(c.max),
            }),
            cap: self.cap.unwrap_or(false),
        });
        if let Some(n) = self.samples_per_pixel {
            b = b.samples_per_pixel(n);
        }
        b = b.figure(fig).camera_path(path);
        b = b.boundary(ctx.boundary).slices(ctx.slices);
        b = b.st_contours(self.st_contours.as_ref().map(|c| super::StContours {
            style: super::ContourStyle {
                levels: c.levels.clone(),
                color: c.color.unwrap_or([1.0, 1.0, 1.0]),
                width: c.width.unwrap_or(1.5),
            },
            samples: c.samples.unwrap_or(super::DEFAULT_ST_SAMPLES),
        }));
        if let Some(PixelFilterName::Tent) = self.pixel_filter {
            b = b.pixel_filter(crate::base::camera::PixelFilter::Tent);
        }
        if self.shading.is_some() && self.shadows.as_ref().is_some_and(|s| s.ambient.is_some()) {
            return Err(Error::scene(
                "shadows.ambient",
                "with \"shading\" the part no shadow reaches is shading.ambient: omit it",
            ));
        }
        b = b.shadows(
            self.shadows
                .as_ref()
                .map(|s| crate::integrate::shadow::Shadows {
                    direction: s.direction.map(DVec3::from_array),
                    ambient: s.ambient.unwrap_or(DEFAULT_SHADOW_AMBIENT),
                    method: match s.method {
                        None | Some(ShadowMethodName::Vertex) => {
                            crate::integrate::shadow::ShadowMethod::Vertex
                        }
                        Some(ShadowMethodName::Exact) => {
                            crate::integrate::shadow::ShadowMethod::Exact
                        }
                    },
                }),
        );
        let mut scene = b.build()?;
        scene.fit = fit;
        Ok(scene)
    }
}

/// `surfaces`: each file read (relative to `dir`, the scene file's folder; the current
/// directory for a scene given as text) and its hierarchy built. A file that cannot be
/// opened or has an unknown extension is an error at `surfaces[i].path`; a malformed file
/// is the reader's error (naming the file and the place in it).
fn surfaces(list: &[SurfaceFile], dir: Option<&Path>) -> Result<Vec<super::SceneSurface>> {
    if list.len() > super::MAX_SURFACES {
        return Err(Error::scene(
            "surfaces",
            format!("{} surfaces; at most {}", list.len(), super::MAX_SURFACES),
        ));
    }
    let mut out = Vec::with_capacity(list.len());
    for (i, sf) in list.iter().enumerate() {
        let at = format!("surfaces[{i}].path");
        if sf.path.is_empty() {
            return Err(Error::scene(at, "must name a .obj, .stl or .vtp file"));
        }
        let p = match dir {
            Some(d) => d.join(&sf.path),
            None => std::path::PathBuf::from(&sf.path),
        };
        let mesh = crate::io::read_surface(&p).map_err(|e| match e {
            Error::Io { .. } | Error::Unsupported(_) => Error::scene(&at, one_line(&e.to_string())),
            other => other,
        })?;
        let geometry = crate::surface::Surface::new(mesh).map_err(|e| match e {
            Error::Mesh(m) => {
                Error::scene(&at, format!("{}: {m}", crate::base::text::show_path(&p)))
            }
            other => other,
        })?;
        out.push(super::SceneSurface {
            geometry: std::sync::Arc::new(geometry),
            color: sf.color,
            lighting: match sf.lighting {
                None | Some(LightingName::Shaded) => crate::surface::Lighting::Shaded,
                Some(LightingName::None) => crate::surface::Lighting::None,
            },
            path: Some(p),
        });
    }
    Ok(out)
}
