//! The render plan: the parsed arguments checked together, before anything is rendered —
//! what is rendered (one step or a grid in one or more frames, or the steps of a series),
//! from which inputs, to which outputs (every frame's, and the animation's).

use std::path::{Path, PathBuf};

use tetcast::image::ImageFormat;
use tetcast::io::series::Series;
use tetcast::text::show_path;
use tetcast::{Error, Result};

use super::animation::{self, AnimKind, Animation};
use super::camera::CameraArgs;
use super::scene::{load_file_scene, FileScene};
use super::RenderArgs;
use crate::cli::frames::{frame_path, has_pattern};

/// What the command renders, its inputs and outputs, all checked.
pub(super) struct Plan<'a> {
    /// The arguments as parsed (the flags are read from them as they are).
    pub args: &'a RenderArgs,
    /// One step or a series.
    pub what: What,
    /// `--orbit N`, or the frames of the scene's camera path.
    pub orbit: Option<usize>,
    /// The animation file, if any.
    pub animation: Option<Animation>,
    /// `-o` itself is the animation (no image file per frame).
    pub output_is_animation: bool,
    /// Every frame's outputs, in the order rendered.
    pub frames: Vec<FramePaths>,
    /// The files read, which no output may replace.
    pub inputs: Vec<PathBuf>,
    /// The scene file's scene, if one is given.
    pub file_scene: Option<FileScene>,
    /// The format of `-o`'s images (`--png16` applied); `None` when `-o` is the animation.
    pub format: Option<ImageFormat>,
    /// `--exr-channels` on an `.exr` output: the depth and the values go in it too.
    pub exr_extra: bool,
    /// The frames' outputs go to directories made as needed (frames/f_%04d.png).
    pub make_dirs: bool,
    /// What the progress bar counts.
    pub counting: Counting,
}

/// What is rendered.
pub(super) enum What {
    /// One step of the input (`--time-step`, default the last) or a grid, in
    /// `Plan::frames.len()` frames: one, or the frames of `--orbit` or of a camera path.
    Still,
    /// The selected steps of a series (0-based positions), one frame each.
    Series { series: Series, steps: Vec<usize> },
}

/// What the progress bar counts (on a terminal, without `--quiet`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Counting {
    /// The tiles of the one frame.
    Tiles,
    /// The frames of an orbit or a camera path.
    Frames,
    /// The steps of a series.
    Steps,
}

impl Counting {
    /// The word the bar shows after the count; `None` when it counts tiles (shown by the
    /// render's own progress).
    pub(super) fn unit(self) -> Option<&'static str> {
        match self {
            Counting::Tiles => None,
            Counting::Frames => Some("frames"),
            Counting::Steps => Some("steps"),
        }
    }
}

/// The outputs of one frame.
pub(super) struct FramePaths {
    /// `None` when `-o` is an animation (the frame is kept, not written on its own).
    pub image: Option<PathBuf>,
    pub raw: Option<PathBuf>,
    pub values: Option<PathBuf>,
    pub depth: Option<PathBuf>,
    /// `--st-contours`'s distance of the previous frame's step and this one's (named with
    /// the previous step's number; `None` on the first frame).
    pub st: Option<PathBuf>,
}

impl FramePaths {
    /// The outputs of frame `index` (the frame's number, or the step's position).
    fn of(
        a: &RenderArgs,
        output_is_animation: bool,
        index: usize,
        previous: Option<usize>,
    ) -> Result<FramePaths> {
        let p = |o: &Option<PathBuf>| o.as_deref().map(|p| frame_path(p, index)).transpose();
        Ok(FramePaths {
            image: if output_is_animation {
                None
            } else {
                Some(frame_path(&a.output, index)?)
            },
            raw: p(&a.raw)?,
            values: p(&a.values)?,
            depth: p(&a.depth)?,
            st: match (&a.st_contours, previous) {
                (Some(o), Some(i)) => Some(frame_path(o, i)?),
                _ => None,
            },
        })
    }

    /// Every output of the frame.
    pub(super) fn all(&self) -> Vec<&Path> {
        let mut v: Vec<&Path> = self.image.as_deref().into_iter().collect();
        v.extend(self.raw.as_deref());
        v.extend(self.values.as_deref());
        v.extend(self.depth.as_deref());
        v.extend(self.st.as_deref());
        v
    }
}

/// The frames and the animation the camera options and `-o` ask for.
struct CameraPlan {
    orbit: Option<usize>,
    animation: Option<Animation>,
    output_is_animation: bool,
}

impl<'a> Plan<'a> {
    /// Check the arguments together (before anything but the scene file is read) and plan
    /// the frames; `distributed`: under mpirun with several ranks.
    pub(super) fn new(a: &'a RenderArgs, distributed: bool) -> Result<Plan<'a>> {
        let mut cam = camera_plan(&a.camera, &a.output)?;
        let path_frames = camera_path_frames(a, &mut cam)?;
        let grid_input = tetcast::io::grids::is_grid_path(&a.mesh);
        // One step in `n` frames (`Some(n)`), or a series (`None`).
        let frames = frame_count(a, &cam, path_frames, grid_input);
        if distributed {
            crate::cli::distributed::check_args(
                a,
                frames.is_none() || grid_input,
                cam.orbit.is_some() || cam.animation.is_some(),
            )?;
        }
        if grid_input && (frames.is_none() || a.time_step.is_some()) {
            return Err(Error::Unsupported(format!(
                "{} is a regular grid: it has no time steps",
                show_path(&a.mesh)
            )));
        }
        // Output formats and the scene file are checked before anything is read.
        let format = image_format(a, cam.output_is_animation)?;
        if let Some(n) = frames.filter(|&n| n > 1) {
            check_frame_names(a, cam.output_is_animation, n, path_frames.is_some())?;
        }
        let file_scene = file_scene(a, &cam, frames)?;
        let mut inputs = inputs(a, file_scene.as_ref());
        let what = match frames {
            Some(_) => What::Still,
            None => open_series(a, &mut inputs)?,
        };
        let indices: Vec<usize> = match (&what, frames) {
            (What::Series { steps, .. }, _) => steps.clone(),
            (What::Still, n) => (0..n.unwrap_or(1)).collect(),
        };
        if a.st_contours.is_some() && !matches!(what, What::Series { .. }) {
            return Err(Error::Unsupported(format!(
                "--st-contours compares consecutive steps of a series: {} is rendered as one step here (give --steps, or leave --orbit and --time-step out)",
                show_path(&a.mesh)
            )));
        }
        if let (Some(o), What::Series { .. }) = (&a.st_contours, &what) {
            let pairs = indices.len().saturating_sub(1);
            if pairs == 0 {
                return Err(Error::Unsupported(format!(
                    "--st-contours compares consecutive steps: the selection of {} has {} step{}",
                    show_path(&a.mesh),
                    indices.len(),
                    if indices.len() == 1 { "" } else { "s" }
                )));
            }
            if pairs > 1 && !has_pattern(o) {
                return Err(Error::Unsupported(format!(
                    "--st-contours writes one file per pair of consecutive steps ({pairs} pairs), all of which would be written to {}: give a name with %d or %04d (st/d_%04d.npy)",
                    show_path(o)
                )));
            }
        }
        let paths = indices
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                let previous = k.checked_sub(1).map(|j| indices[j]);
                FramePaths::of(a, cam.output_is_animation, i, previous)
            })
            .collect::<Result<Vec<_>>>()?;
        let counting = match (&what, paths.len()) {
            (What::Series { .. }, _) => Counting::Steps,
            (What::Still, 1) => Counting::Tiles,
            (What::Still, _) => Counting::Frames,
        };
        Ok(Plan {
            args: a,
            make_dirs: matches!(what, What::Series { .. }) || cam.orbit.is_some(),
            what,
            orbit: cam.orbit,
            animation: cam.animation,
            output_is_animation: cam.output_is_animation,
            frames: paths,
            inputs,
            file_scene,
            exr_extra: a.exr_channels && format == Some(ImageFormat::Exr),
            format,
            counting,
        })
    }
}

/// The frames and the animation asked for with output `output`; errors for conflicting
/// options (before anything is read).
fn camera_plan(c: &CameraArgs, output: &Path) -> Result<CameraPlan> {
    let out_kind = AnimKind::of(output);
    if let (Some(_), Some(a)) = (out_kind, &c.animate) {
        return Err(Error::Unsupported(format!(
            "--animate {}: -o {} is already an animation; give -o a frame pattern (frames/f_%04d.png) or leave --animate out",
            show_path(a),
            show_path(output)
        )));
    }
    if let Some(a) = &c.animate {
        if AnimKind::of(a).is_none() {
            return Err(Error::Unsupported(format!(
                "--animate {}: the animation must end with .gif, .apng or .mp4",
                show_path(a)
            )));
        }
        if !has_pattern(output) {
            return Err(Error::Unsupported(format!(
                "--animate {} goes with a frame pattern: -o {} has no %d or %04d (or give -o {} alone)",
                show_path(a),
                show_path(output),
                show_path(a)
            )));
        }
    }
    let path = c.animate.clone().or(out_kind.map(|_| output.to_path_buf()));
    let animation = path.map(|p| Animation {
        kind: AnimKind::of(&p).unwrap_or(AnimKind::Gif),
        path: p,
        fps: c.fps.unwrap_or(24.0),
    });
    if c.fps.is_some() && animation.is_none() {
        return Err(Error::Unsupported(
            "--fps is for animations: give -o OUT.gif|.apng|.mp4 or --animate OUT".into(),
        ));
    }
    if let Some(a) = &animation {
        animation::check_encoder(a)?;
    }
    Ok(CameraPlan {
        orbit: c.orbit,
        output_is_animation: out_kind.is_some(),
        animation,
    })
}

/// A scene's camera path renders its frames as an orbit does: its number of frames (peeked
/// at here; the scene is checked in full later), which become `cam`'s orbit; the options
/// that would also set the frames' cameras are refused.
fn camera_path_frames(a: &RenderArgs, cam: &mut CameraPlan) -> Result<Option<usize>> {
    let Some(n) = a.scene.as_deref().and_then(peek_path_frames) else {
        return Ok(None);
    };
    let refuse = |what: &str| {
        Err(Error::Unsupported(format!(
            "{what} with a scene's \"camera_path\" (which sets every frame's camera, {n} frames): leave one out"
        )))
    };
    if cam.orbit.is_some() {
        return refuse("--orbit");
    }
    if a.camera.changes() || a.view.is_some() {
        return refuse("camera options (--eye, --azimuth, --view, …)");
    }
    if a.steps.is_some() {
        return refuse("--steps");
    }
    cam.orbit = Some(n);
    Ok(Some(n))
}

/// The number of frames of the one step rendered, or `None` for a series. A series is
/// rendered frame by frame when the outputs are patterns, steps are chosen or the frames
/// make an animation; otherwise one step (--time-step, default the last) is rendered, in
/// one frame or in the frames of an orbit. A grid has no steps: an animation of it is one
/// frame unless it orbits. `--orbit N` with `--steps`: the camera turns 360/N degrees per
/// step while time runs.
fn frame_count(
    a: &RenderArgs,
    cam: &CameraPlan,
    path_frames: Option<usize>,
    grid_input: bool,
) -> Option<usize> {
    let outputs = [
        Some(&a.output),
        a.raw.as_ref(),
        a.values.as_ref(),
        a.depth.as_ref(),
        a.st_contours.as_ref(),
    ];
    let patterned = outputs.iter().flatten().any(|p| has_pattern(p));
    let orbit_series = cam.orbit.is_some() && a.steps.is_some() && path_frames.is_none();
    let frames_mode =
        (cam.orbit.is_some() && !orbit_series) || (grid_input && cam.animation.is_some());
    let series_mode = !frames_mode && (a.steps.is_some() || patterned || cam.animation.is_some());
    (!series_mode).then(|| cam.orbit.unwrap_or(1))
}

/// The format of `-o`'s images (`None`: `-o` is an animation); `--exr-channels` needs an
/// `.exr` output.
fn image_format(a: &RenderArgs, output_is_animation: bool) -> Result<Option<ImageFormat>> {
    let format = if output_is_animation {
        None
    } else {
        Some(ImageFormat::from_path(&a.output)?)
    };
    if a.exr_channels && format != Some(ImageFormat::Exr) {
        return Err(Error::Unsupported(format!(
            "--exr-channels stores depth and values in an .exr output; -o {} is not one",
            show_path(&a.output)
        )));
    }
    Ok(format.map(|f| match f {
        ImageFormat::Png if a.png16 => ImageFormat::Png16,
        other => other,
    }))
}

/// `n` frames of one step: each output must be a pattern (or `-o` an animation), or all
/// frames would go to one file.
fn check_frame_names(
    a: &RenderArgs,
    output_is_animation: bool,
    n: usize,
    camera_path: bool,
) -> Result<()> {
    let mut named = vec![("--raw", a.raw.as_ref()), ("--values", a.values.as_ref())];
    named.push(("--depth", a.depth.as_ref()));
    named.push(("--st-contours", a.st_contours.as_ref()));
    if !output_is_animation {
        named.insert(0, ("-o", Some(&a.output)));
    }
    for (flag, p) in named {
        if let Some(p) = p.filter(|p| !has_pattern(p)) {
            let what = if camera_path {
                "the scene's camera_path".to_string()
            } else {
                format!("--orbit {n}")
            };
            return Err(Error::Unsupported(format!(
                "{what} renders {n} frames, all of which would be written to {flag} {}: give a name with %d or %04d (frames/f_%04d.png){}",
                show_path(p),
                if flag == "-o" { ", or an animation (.gif, .apng, .mp4)" } else { "" }
            )));
        }
    }
    Ok(())
}

/// The scene file, read; a complete one is also checked on its own now (keys, the outputs it
/// allows, the memory its image needs), before the data is read.
fn file_scene(
    a: &RenderArgs,
    cam: &CameraPlan,
    frames: Option<usize>,
) -> Result<Option<FileScene>> {
    let Some(p) = a.scene.as_deref() else {
        return Ok(None);
    };
    let file = FileScene::read(p)?;
    if file.is_complete() {
        let scene = load_file_scene(&file, a.size, a.field.clone())?;
        super::scene::check_outputs(a, &scene, Some(&file))?;
        if cam.animation.is_some() {
            animation::check_frames_memory(frames.unwrap_or(1), scene.width(), scene.height())?;
        }
    }
    Ok(Some(file))
}

/// The files the command reads (before a series' steps): the mesh's, the scene file, the
/// depth image, the scene's surfaces.
fn inputs(a: &RenderArgs, file_scene: Option<&FileScene>) -> Vec<PathBuf> {
    let mut inputs: Vec<PathBuf> = tetcast::io::input_files(&a.mesh);
    inputs.extend(a.scene.clone());
    inputs.extend(a.depth_in.clone());
    if let Some(s) = file_scene {
        inputs.extend(s.surface_paths());
    }
    inputs
}

/// The series and its selected steps (`--steps`, default all), whose files are inputs.
fn open_series(a: &RenderArgs, inputs: &mut Vec<PathBuf>) -> Result<What> {
    let series = Series::open(&a.mesh)?;
    let steps = match &a.steps {
        Some(r) => r.select(series.len()).map_err(Error::Unsupported)?,
        None => (0..series.len()).collect(),
    };
    for &i in &steps {
        inputs.extend(
            series
                .files(i)
                .iter()
                .flat_map(|f| tetcast::io::input_files(f)),
        );
    }
    Ok(What::Series { series, steps })
}

/// The number of frames of a scene file's `camera_path` (its last key's frame + 1), read
/// without checking the rest; `None` when it has none or cannot be read (the scene's own
/// checks then say why).
fn peek_path_frames(path: &Path) -> Option<usize> {
    let meta = std::fs::metadata(path).ok()?;
    // Only regular files (a pipe would be consumed), of a size the budget allows.
    if !meta.is_file() || tetcast::budget::check(String::new, meta.len() as u128).is_err() {
        return None;
    }
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let last = v.get("camera_path")?.get("keys")?.as_array()?.last()?;
    let f = last.get("frame")?.as_u64()?;
    usize::try_from(f).ok()?.checked_add(1)
}
