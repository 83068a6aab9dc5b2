//! The scene of the frames: the scene file's, else the default for the data; the command's
//! overrides (image size, field, colour map, sampling, figure, clipping) and the camera
//! options applied.

use std::path::Path;

use tetcast::orbit::LookAt;
use tetcast::scene::auto::{AutoOptions, ColormapChoice, DataSummary, View};
use tetcast::scene::layers::SceneEdit;
use tetcast::scene::Scene;
use tetcast::{Error, Mesh, Result};

use super::RenderArgs;

/// The scene of a command that takes a complete scene file (`bench`, `compare`), with its
/// overrides: the image size and the field.
pub(crate) fn load_scene(
    path: &std::path::Path,
    size: Option<(u32, u32)>,
    field: Option<String>,
) -> Result<Scene> {
    with_overrides(Scene::from_file(path)?, path, size, field)
}

/// [`load_scene`] of a scene file already read (a pipe such as `/dev/stdin` reads once).
pub(crate) fn load_file_scene(
    file: &FileScene,
    size: Option<(u32, u32)>,
    field: Option<String>,
) -> Result<Scene> {
    let scene = tetcast::scene::file::from_json_str_in(&file.text, Some(&file.dir))
        .map_err(|e| e.with_scene_path(&file.path))?;
    with_overrides(scene, &file.path, size, field)
}

/// The size and field overrides of a complete scene.
fn with_overrides(
    mut scene: Scene,
    path: &std::path::Path,
    size: Option<(u32, u32)>,
    field: Option<String>,
) -> Result<Scene> {
    if let Some((w, h)) = size {
        scene.camera = scene
            .camera
            .with_size(w, h)
            .map_err(|e| e.with_scene_path(path))?;
    }
    if let Some(f) = field {
        scene.field = f;
    }
    Ok(scene)
}

/// The scene of the data: the automatic scene (with `--size`, `--view`, `--colormap`), the
/// scene file over it, the scene flags over that ([`tetcast::scene::layers`]); its camera as
/// eye, target and up; the note on the default field when no layer names one.
pub(crate) fn layered_scene(
    file: Option<&FileScene>,
    flags: &SceneChoices,
    data: &DataSummary,
    quiet: bool,
) -> Result<(Scene, LookAt, serde_json::Value)> {
    let opts = AutoOptions {
        field: None,
        size: flags.size,
        view: flags.view.unwrap_or_default(),
        colormap: flags.colormap.map(ColormapChoice::parse),
    };
    // An unknown preset is the option's error (a file is checked when the scene is read).
    if let Some(ColormapChoice::Preset(p)) = &opts.colormap {
        colormap_preset(p)?;
    }
    let mut edits = Vec::new();
    if let Some(f) = file {
        edits.push(SceneEdit::Merge(f.json.clone()));
    }
    edits.extend(flags.flags.edits(flags.field, flags.size));
    // An error at a key a flag gave names the flag; else the scene file.
    let in_file = |e: Error| {
        let culprit = match &e {
            Error::Scene {
                location: tetcast::Location::JsonPath(at),
                ..
            } => tetcast::scene::layers::which_edit(&edits, at).map(|i| &edits[i]),
            _ => None,
        };
        match (culprit, e) {
            (
                Some(SceneEdit::Set { what, .. }),
                Error::Scene {
                    location, message, ..
                },
            ) => Error::Scene {
                path: None,
                location: tetcast::Location::None,
                message: format!("{what}: {location}: {message}"),
            },
            (_, e) => match file {
                Some(f) => e.with_scene_path(&f.path),
                None => e,
            },
        }
    };
    let v = tetcast::scene::layers::resolve(data, &opts, &edits).map_err(in_file)?;
    if !quiet && v.get("field").is_some() && !names_field(&edits) {
        if let Some(n) = tetcast::scene::auto::field_note(data) {
            crate::cli::note(format!("tetcast: note: {n}"));
        }
    }
    let dir = file.map(|f| f.dir.clone());
    let scene = tetcast::scene::file::from_value_in(v.clone(), dir.as_deref()).map_err(in_file)?;
    let look = super::camera::look_at_of_value(
        &v,
        scene.width(),
        scene.height(),
        scene.camera.projection(),
    )
    .map_err(in_file)?;
    Ok((scene, look, v))
}

/// Whether any edit names the field.
fn names_field(edits: &[SceneEdit]) -> bool {
    edits.iter().any(|e| match e {
        SceneEdit::Merge(m) => m.get("field").is_some(),
        SceneEdit::Set { key, .. } => key.to_string() == "field",
    })
}

/// The command's choices that shape the scene, besides the scene file.
pub(crate) struct SceneChoices<'a> {
    pub flags: &'a crate::cli::scene_flags::SceneFlags,
    pub field: Option<&'a str>,
    pub size: Option<(u32, u32)>,
    pub view: Option<View>,
    pub colormap: Option<&'a str>,
}

impl<'a> SceneChoices<'a> {
    /// `render`'s.
    pub(crate) fn of(a: &'a RenderArgs) -> SceneChoices<'a> {
        SceneChoices {
            flags: &a.scene_flags,
            field: a.field.as_deref(),
            size: a.size,
            view: a.view,
            colormap: a.colormap.as_deref(),
        }
    }
}

/// The preset `--colormap` names; an unknown name lists the known ones.
fn colormap_preset(p: &str) -> Result<tetcast::colormap::ColorMap> {
    tetcast::colormap::preset(p).ok_or_else(|| {
        Error::Unsupported(format!(
            "--colormap: {}",
            tetcast::colormap::unknown_preset_message(p)
        ))
    })
}

/// `--colormap` on a scene file's scene: the map's colours over the range of the scene's
/// transfer function; its extinction and opacities are kept.
fn recolor(scene: &mut Scene, colormap: &str) -> Result<()> {
    let map = match ColormapChoice::parse(colormap) {
        ColormapChoice::Preset(p) => colormap_preset(&p)?,
        ColormapChoice::File(f) => tetcast::scene::file::load_colormap_file(Path::new(&f))
            .map_err(|m| Error::Unsupported(format!("--colormap: {m}")))?,
    };
    if let Some(fit) = scene.fit.as_mut() {
        // A colour map still to be fitted to the data: swap the map.
        fit.map = map;
        return Ok(());
    }
    let (lo, hi) = scene.transfer_function.range();
    let map = match map.domain {
        tetcast::colormap::Domain::Data => map
            .rescaled(lo, hi)
            .map_err(|m| Error::Unsupported(format!("--colormap: {m}")))?,
        tetcast::colormap::Domain::Unit => map,
    };
    let pts = map
        .color_points(lo, hi)
        .map_err(|m| Error::Unsupported(format!("--colormap: {m}")))?;
    let xs: Vec<f64> = pts.iter().map(|p| p[0]).collect();
    let color = |s: f64| {
        // Linear between the colour points, as the transfer function will be.
        let i = pts.partition_point(|p| p[0] <= s);
        match (i.checked_sub(1).and_then(|j| pts.get(j)), pts.get(i)) {
            (Some(a), Some(b)) if b[0] > a[0] => {
                let w = (s - a[0]) / (b[0] - a[0]);
                [0, 1, 2].map(|k| a[k + 1] + (b[k + 1] - a[k + 1]) * w)
            }
            (Some(a), _) => [a[1], a[2], a[3]],
            (None, Some(b)) => [b[1], b[2], b[3]],
            (None, None) => [1.0; 3],
        }
    };
    scene.transfer_function = scene
        .transfer_function
        .recolored(&xs, color, "--colormap")?;
    Ok(())
}

/// The scene's sampling with the command's `--adaptive` and `--progressive` applied.
pub(crate) fn sampling_override(scene: &mut Scene, adaptive: Option<f64>, progressive: bool) {
    use tetcast::scene::{AdaptiveSampling, Sampling};
    if let Some(t) = adaptive {
        let spacing = match scene.sampling {
            Sampling::Adaptive(a) => a.initial_spacing,
            Sampling::Full => AdaptiveSampling::default().initial_spacing,
        };
        scene.sampling = Sampling::Adaptive(AdaptiveSampling {
            tolerance: t,
            initial_spacing: spacing,
        });
    }
    if progressive && scene.sampling == Sampling::Full {
        scene.sampling = Sampling::Adaptive(AdaptiveSampling {
            tolerance: 0.0,
            ..AdaptiveSampling::default()
        });
    }
}

/// A scene file as read: complete or partial JSON, and the folder its relative paths are
/// relative to.
pub(crate) struct FileScene {
    pub path: std::path::PathBuf,
    pub dir: std::path::PathBuf,
    pub json: serde_json::Value,
    /// The file's text (errors of a complete scene give the line).
    pub text: String,
}

impl FileScene {
    /// Read `path` (JSON syntax checked; the keys when the scene is resolved).
    pub(crate) fn read(path: &Path) -> Result<FileScene> {
        let text = tetcast::scene::file::read_text(path)?;
        let json = tetcast::scene::file::parse_json(path, &text)?;
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."))
            .to_path_buf();
        Ok(FileScene {
            path: path.to_path_buf(),
            dir,
            json,
            text,
        })
    }

    /// Whether the file names every key a scene needs (so it can be checked on its own,
    /// before the data is read).
    pub(crate) fn is_complete(&self) -> bool {
        let j = &self.json;
        [
            "/image/width",
            "/image/height",
            "/camera/eye",
            "/camera/target",
            "/camera/up",
            "/field",
            "/transfer_function",
        ]
        .iter()
        .all(|p| j.pointer(p).is_some())
    }

    /// Whether the file's transfer function gives its own colours (so `--colormap`
    /// recolours it).
    fn gives_colors(&self) -> bool {
        let tf = self.json.get("transfer_function");
        ["points", "color", "preset", "file"]
            .iter()
            .any(|k| tf.and_then(|t| t.get(*k)).is_some())
    }

    /// The surface files the scene names (inputs no output may replace).
    pub(crate) fn surface_paths(&self) -> Vec<std::path::PathBuf> {
        self.json
            .get("surfaces")
            .and_then(|s| s.as_array())
            .into_iter()
            .flatten()
            .filter_map(|s| s.get("path")?.as_str())
            .map(|p| self.dir.join(p))
            .collect()
    }
}

/// A frame's scene before the camera options, and its camera as eye, target and up.
pub(super) struct Framed {
    pub scene: Scene,
    look: Option<LookAt>,
    /// From a scene file (so `--view` applies to it here).
    from_file: bool,
}

/// The scene for a frame: [`layered_scene`], `--colormap` recolouring a scene file's own
/// colours, and the overrides that act on the scene itself; checked against the outputs
/// (`--values` needs a mode that has values) and the memory budget.
pub(super) fn frame_scene(
    a: &RenderArgs,
    file_scene: Option<&FileScene>,
    data: &DataSummary,
) -> Result<Framed> {
    let (mut scene, look, _) = layered_scene(file_scene, &SceneChoices::of(a), data, a.quiet)?;
    if let Some(f) = file_scene {
        if f.gives_colors() {
            if let Some(c) = &a.colormap {
                recolor(&mut scene, c)?;
            }
        }
    }
    check_outputs(a, &scene, file_scene)?;
    if let Some(n) = a.spp {
        scene.samples_per_pixel = n;
    }
    if let Some(f) = a.pixel_filter {
        scene.pixel_filter = f;
    }
    sampling_override(&mut scene, a.adaptive, a.progressive);
    figure_override(&mut scene, a)?;
    clip_override(&mut scene, a)?;
    Ok(Framed {
        scene,
        look: Some(look),
        from_file: file_scene.is_some(),
    })
}

/// `--values` needs a mode with values; the image must fit the memory budget.
pub(super) fn check_outputs(a: &RenderArgs, scene: &Scene, file: Option<&FileScene>) -> Result<()> {
    if a.values.is_some() && scene.mode == tetcast::scene::Mode::Dvr {
        return Err(Error::Scene {
            path: file.map(|f| f.path.clone()),
            location: tetcast::Location::JsonPath("mode".into()),
            message: "--values needs mode mip, average, xray or iso (for DVR use --depth)".into(),
        });
    }
    tetcast::render::check_image_memory(scene.width(), scene.height())
}

/// `--legend`, `--outline`, `--axes` and `--title` on the scene's figure (checked by the
/// scene's rules).
fn figure_override(scene: &mut Scene, a: &RenderArgs) -> Result<()> {
    use tetcast::scene::figure::{Legend, Outline};
    let f = &mut scene.figure;
    if let Some(t) = &a.legend {
        let l = f.legend.get_or_insert_with(Legend::default);
        if !t.is_empty() {
            l.title = Some(t.clone());
        }
    }
    if a.outline && f.outline.is_none() {
        f.outline = Some(Outline::default());
    }
    f.axes |= a.axes;
    if let Some(t) = &a.title {
        f.title = Some(t.clone());
    }
    tetcast::scene::figure::check(f).map_err(|e| match e {
        Error::Scene {
            message, location, ..
        } => Error::Unsupported(format!(
            "--{}: {message}",
            match location {
                tetcast::Location::JsonPath(p) if p.starts_with("legend") => "legend",
                _ => "title",
            }
        )),
        other => other,
    })
}

/// Say which parts of the figure the image is too small for (unless --quiet).
pub(super) fn figure_notes(a: &RenderArgs, scene: &Scene) {
    if a.quiet {
        return;
    }
    for n in tetcast::render::overlay::notes(scene) {
        crate::cli::note(format!("tetcast: note: {n}"));
    }
}

/// `--clip`, `--crop` and `--cap` on the scene's clipping (checked by the scene's rules).
fn clip_override(scene: &mut Scene, a: &RenderArgs) -> Result<()> {
    let c = &mut scene.clipping;
    c.planes.extend(a.clip.iter().copied());
    if let Some(b) = a.crop {
        c.crop_box = Some(b);
    }
    c.cap |= a.cap;
    // The parsers checked each value: what is left is the number of planes and a cap
    // with nothing to cut.
    tetcast::scene::check_clipping(c).map_err(|e| match e {
        Error::Scene { message, .. } if message.contains("\"cap\" needs") => Error::Unsupported(
            "--cap needs --clip or --crop (or the scene's \"clip_planes\" or \"crop_box\"): there is no cut face to draw".into(),
        ),
        Error::Scene { message, .. } => Error::Unsupported(format!("--clip: {message}")),
        other => other,
    })
}

/// The scene's title with `{time}`, `{step}` and `{frame}` replaced (see
/// [`tetcast::scene::figure::substitute`]).
pub(super) fn titled(
    mut scene: Scene,
    time: Option<f64>,
    step: Option<usize>,
    frame: Option<usize>,
) -> Scene {
    if let Some(t) = &scene.figure.title {
        scene.figure.title = Some(tetcast::scene::figure::substitute(t, time, step, frame));
    }
    scene
}

/// The scene of one frame: the camera options applied, and `extra_azimuth` (degrees, an
/// orbit frame's); the camera printed with --print-camera. Without camera options the
/// scene's camera is kept as it is.
fn posed(a: &RenderArgs, f: &Framed, extra_azimuth: f64) -> Result<Scene> {
    let view = a.view.filter(|_| f.from_file);
    let mut scene = f.scene.clone();
    let Some(base) = f.look else {
        return Ok(scene);
    };
    if a.camera.changes() || view.is_some() || extra_azimuth != 0.0 {
        let look = a.camera.apply(base, view, extra_azimuth)?;
        scene.camera = look.camera()?;
        if a.camera.print() && !crate::cli::distributed::not_root() {
            outln!("{}", super::camera::camera_json(&look));
        }
    } else if a.camera.print() && !crate::cli::distributed::not_root() {
        outln!("{}", super::camera::camera_json(&base));
    }
    Ok(scene)
}

impl Framed {
    /// The scene of frame `k` of one step's `n` frames (before its title): the camera of the
    /// scene's camera path at `k`, else the camera options, turned by k·360/n for `orbit`.
    pub(super) fn still_frame(
        &self,
        a: &RenderArgs,
        k: usize,
        n: usize,
        orbit: bool,
    ) -> Result<Scene> {
        match &self.scene.camera_path {
            Some(path) => {
                let mut s = self.scene.clone();
                s.camera = path.camera_at(k, &s.camera)?;
                Ok(s)
            }
            None => {
                let extra = if orbit {
                    k as f64 * 360.0 / n as f64
                } else {
                    0.0
                };
                posed(a, self, extra)
            }
        }
    }
}

/// The scene of every frame of a series, from its step 0: the camera frames that step's
/// bounds and a colour map without a `range` is fitted to that step's field range, so colours
/// mean the same in every frame.
pub(super) fn series_scene(
    a: &RenderArgs,
    file_scene: Option<&FileScene>,
    step0: &Mesh,
) -> Result<SeriesScene> {
    let framed = frame_scene(a, file_scene, &DataSummary::of_mesh(step0))?;
    let range = step0
        .field(&framed.scene.field)
        .ok()
        .and_then(|f| f.range(framed.scene.component));
    let s = SeriesScene { framed, range };
    s.at(a, 0.0)?; // the camera options' errors now, before any step is rendered
    Ok(s)
}

/// A series' scene as its step 0 fixes it: the frame before the camera options, and the
/// field's range on step 0.
pub(super) struct SeriesScene {
    framed: Framed,
    range: Option<(f64, f64)>,
}

impl SeriesScene {
    /// The scene of a frame turned by `extra_azimuth` degrees (`--orbit` over the steps).
    pub(super) fn at(&self, a: &RenderArgs, extra_azimuth: f64) -> Result<Scene> {
        Ok(posed(a, &self.framed, extra_azimuth)?
            .fitted(self.range)?
            .into_owned())
    }
}
