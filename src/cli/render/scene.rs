//! The scene of the frames: the scene file's, else the default for the data; the command's
//! overrides (image size, field, colour map, sampling, figure, clipping) and the camera
//! options applied.

use std::path::Path;

use tetcast::orbit::LookAt;
use tetcast::scene::auto::{AutoOptions, ColormapChoice, DataSummary, View};
use tetcast::scene::Scene;
use tetcast::{Error, Mesh, Result};

use super::RenderArgs;

/// The scene of a command with its overrides: the image size and the field.
pub(crate) fn load_scene(
    path: &std::path::Path,
    size: Option<(u32, u32)>,
    field: Option<String>,
) -> Result<Scene> {
    let mut scene = Scene::from_file(path)?;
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

/// The default scene for `data` with the command's choices, and its camera as eye, target
/// and up.
fn auto_scene(
    data: &DataSummary,
    field: Option<&str>,
    size: Option<(u32, u32)>,
    view: Option<View>,
    colormap: Option<&str>,
) -> Result<(Scene, LookAt)> {
    let opts = AutoOptions {
        field: field.map(str::to_string),
        size,
        view: view.unwrap_or_default(),
        colormap: colormap.map(ColormapChoice::parse),
    };
    // An unknown preset is the option's error (a file is checked when the scene is read).
    if let Some(ColormapChoice::Preset(p)) = &opts.colormap {
        colormap_preset(p)?;
    }
    let json = tetcast::scene::auto::default_scene_json(data, &opts)?;
    let scene = Scene::from_json_str(&json)?;
    let look = super::camera::look_at_of_json(
        &json,
        scene.width(),
        scene.height(),
        scene.camera.projection(),
    )?;
    Ok((scene, look))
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

/// A scene file's scene and its camera as eye, target and up (read from the file a second
/// time, and only when a camera option needs the target, so that a scene given through a
/// pipe still works without them).
pub(super) struct FileScene {
    pub scene: Scene,
    pub look: Option<LookAt>,
}

/// A frame's scene before the camera options, and its camera as eye, target and up (`None`
/// when no option needs it).
pub(super) struct Framed {
    pub scene: Scene,
    look: Option<LookAt>,
    /// From a scene file (so `--view` applies to it here).
    from_file: bool,
}

/// The scene for a frame: the scene file's (read once), else the default for the data;
/// `--colormap` applied.
pub(super) fn frame_scene(
    a: &RenderArgs,
    file_scene: Option<&FileScene>,
    data: &DataSummary,
) -> Result<Framed> {
    let (mut scene, look) = match file_scene {
        Some(f) => (f.scene.clone(), f.look),
        None => {
            let (s, l) = auto_scene(
                data,
                a.field.as_deref(),
                a.size,
                a.view,
                a.colormap.as_deref(),
            )?;
            (s, Some(l))
        }
    };
    if file_scene.is_some() {
        if let Some(c) = &a.colormap {
            recolor(&mut scene, c)?;
        }
    }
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
        look,
        from_file: file_scene.is_some(),
    })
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
