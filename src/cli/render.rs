//! `tetcast render INPUT [--scene SCENE.json] -o OUT.png [--raw OUT.npy] …`
//!
//! INPUT is a mesh file, a regular grid, or a series (a `.pvd` collection, or a file with
//! time steps): with an output name holding `%d` / `%04d` (or `--steps`), every selected
//! step is rendered to its own files (the index is the step's 0-based position in the
//! series); each frame is written whole or not at all. Without `--scene`, the scene is
//! [`tetcast::scene::auto`]'s default for the data (`--field`, `--size`, `--view`,
//! `--colormap` choose).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use clap::Args;
use tetcast::io::output::Outputs;
use tetcast::io::series::{Series, StepBuild, StepMeshes};
use tetcast::render::{render, RenderOptions, RenderOutput};
use tetcast::scene::auto::{AutoOptions, ColormapChoice, DataSummary, FieldSummary, View};
use tetcast::scene::Scene;
use tetcast::{Error, Mesh, Result};

use super::frames::{frame_path, has_pattern, parse_steps, StepRange};

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Mesh file (.vtu, .pvtu, .vtk, TetGen .node/.ele, .msh, .mesh/.meshb, .e/.exo), a
    /// series (.pvd, or a file with time steps), or a regular grid (.vti, .nrrd, .nhdr, .vtk
    /// STRUCTURED_POINTS) rendered by the grid marcher.
    mesh: PathBuf,
    /// Scene JSON (camera, field, transfer function, …); default: a view of the whole data
    /// with the first point field and a colour map (see `tetcast scene`).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Output image, composited over the scene's background; the format follows the
    /// extension: .png, .jpg/.jpeg, .tif/.tiff (8 bit), .exr (float, premultiplied). For a
    /// series, a name with %d or %04d (the step's position): frames/f_%04d.png.
    #[arg(short, long)]
    output: PathBuf,
    /// Also write float32 .npy, shape (H, W, 4), premultiplied RGBA before the background.
    #[arg(long)]
    raw: Option<PathBuf>,
    /// Write the mode's quantity as float32 .npy (H, W): max scalar (mip), mean scalar
    /// (average), optical depth (xray), ray distance of the first surface hit (iso); NaN
    /// where the ray misses.
    #[arg(long)]
    values: Option<PathBuf>,
    /// Write float32 .npy (H, W) of the ray distance t where the accumulated opacity first
    /// passes the scene's `depth_threshold` (default 0.5); NaN where it never does.
    #[arg(long)]
    depth: Option<PathBuf>,
    /// With --depth: write view-space depth (distance along the camera's forward axis)
    /// instead of the ray distance.
    #[arg(long, requires = "depth")]
    depth_view_z: bool,
    /// Another renderer's opaque pass: float32 .npy (H, W) of ray distances where rays end
    /// (row 0 at the top; NaN or inf: no limit), the image's size. The image is then the
    /// volume in front of it (see the README for converting a z-buffer).
    #[arg(long, value_name = "D.npy")]
    depth_in: Option<PathBuf>,
    /// Override the image size, e.g. 1024x768 (at most 32768 per side).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Override the scene's field.
    #[arg(long)]
    field: Option<String>,
    /// The default scene's view: iso (three-quarter, the default), +x, -x, +y, -y, +z, -z
    /// (the direction the camera looks in).
    #[arg(long, value_parser = View::parse, conflicts_with = "scene", allow_hyphen_values = true)]
    view: Option<View>,
    /// Colour map: a preset name ("Viridis (matplotlib)", "Cool to Warm", …) or a ParaView
    /// colour-map .json; replaces the scene's colours (its opacities are kept).
    #[arg(long)]
    colormap: Option<String>,
    /// For files with several time steps: the step to render (0-based position; default
    /// the last).
    #[arg(long, value_name = "N", conflicts_with = "steps")]
    time_step: Option<usize>,
    /// For a series: the steps to render, START:STOP[:STRIDE] (0-based, STOP excluded) or
    /// one step N; default all.
    #[arg(long, value_parser = parse_steps)]
    steps: Option<StepRange>,
    /// Worker threads, 1 to 1024 (default: all cores).
    #[arg(long, value_parser = super::parse_threads)]
    threads: Option<usize>,
    /// Print traversal statistics (rays, crossings, degenerate cases resolved, lost rays);
    /// for a series, the time per step.
    #[arg(long)]
    stats: bool,
    /// No progress bar or warnings.
    #[arg(short, long)]
    quiet: bool,
    /// Merge mesh vertices closer than EPS (world units) on load (duplicated vertices leave
    /// cracks that rays cross as boundaries).
    #[arg(long, value_name = "EPS")]
    weld: Option<f64>,
    /// Replace outputs even when they are read-only files.
    #[arg(long)]
    force: bool,
    /// Adaptive image sampling with tolerance TOL (0 to 1, default 0.01; replaces the
    /// scene's "sampling"): fewer rays, the pixels between them interpolated where
    /// neighbouring rays agree within TOL; 0 traces every pixel.
    #[arg(long, value_name = "TOL", num_args = 0..=1, default_missing_value = "0.01", value_parser = parse_tolerance)]
    adaptive: Option<f64>,
    /// Write the image after every refinement round, coarse first, replacing it in place (a
    /// viewer watching the file refreshes). With full sampling, every pixel is still traced.
    #[arg(long)]
    progressive: bool,
    /// Rays per pixel, a square (4, 9, 16, …; replaces the scene's "samples_per_pixel"):
    /// stratified over the pixel and averaged (anti-aliased edges, N times the rays).
    #[arg(long, value_name = "N", value_parser = parse_spp)]
    spp: Option<u32>,
}

fn parse_spp(s: &str) -> std::result::Result<u32, String> {
    let max = tetcast::scene::MAX_SAMPLES_PER_PIXEL;
    let n: u32 = s.trim().parse().map_err(|_| {
        format!(
            "'{}' is not a number of rays",
            tetcast::base::text::short(s)
        )
    })?;
    let m = (n as f64).sqrt().round() as u32;
    if n == 0 || n > max || m * m != n {
        return Err(format!(
            "{n}: give a square from 1 to {max} (1, 4, 9, 16, …)"
        ));
    }
    Ok(n)
}

pub(crate) fn parse_tolerance(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| {
        format!(
            "'{}' is not a tolerance (a number from 0 to 1)",
            tetcast::base::text::short(s)
        )
    })?;
    if !(0.0..=1.0).contains(&v) {
        return Err(format!(
            "tolerance {}: give 0 to 1 (a difference of premultiplied colour)",
            tetcast::base::text::num(v)
        ));
    }
    Ok(v)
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

pub(crate) fn parse_size(s: &str) -> std::result::Result<(u32, u32), String> {
    let q = tetcast::base::text::short(s);
    let (a, b) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{q}': expected WIDTHxHEIGHT, e.g. 512x512"))?;
    let side = |t: &str, what: &str| -> std::result::Result<u32, String> {
        let v: u64 = t
            .trim()
            .parse()
            .map_err(|_| format!("'{}' is not a {what}", tetcast::base::text::short(t)))?;
        if v == 0 || v > tetcast::scene::MAX_IMAGE_SIDE as u64 {
            return Err(format!(
                "{what} {v}: give 1 to {} pixels",
                tetcast::scene::MAX_IMAGE_SIDE
            ));
        }
        Ok(v as u32)
    };
    Ok((side(a, "width")?, side(b, "height")?))
}

/// The scene of a command with its overrides: the image size and the field.
pub(crate) fn load_scene(
    path: &std::path::Path,
    size: Option<(u32, u32)>,
    field: Option<String>,
) -> Result<Scene> {
    let mut scene = Scene::from_file(path)?;
    if let Some((w, h)) = size {
        let c = scene.camera;
        scene.camera =
            tetcast::camera::Camera::new(c.eye, c.eye + c.forward, c.up, c.projection, w, h)
                .map_err(|e| e.with_scene_path(path))?;
    }
    if let Some(f) = field {
        scene.field = f;
    }
    Ok(scene)
}

/// What the default scene needs to know of a mesh.
pub(crate) fn mesh_summary(mesh: &Mesh) -> DataSummary {
    DataSummary {
        bounds: mesh.bounds(),
        fields: mesh
            .fields()
            .iter()
            .map(|f| FieldSummary {
                name: f.name.clone(),
                on_points: f.association == tetcast::mesh::Association::Point,
                components: f.components,
                range: f.range(tetcast::mesh::Component::Magnitude),
            })
            .collect(),
    }
}

/// What the default scene needs to know of a grid file.
pub(crate) fn grid_summary(g: &tetcast::grid::GridData) -> DataSummary {
    DataSummary {
        bounds: g.geometry.bounds(),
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

/// The default scene for `data` with the command's choices.
pub(crate) fn auto_scene(
    data: &DataSummary,
    field: Option<&str>,
    size: Option<(u32, u32)>,
    view: Option<View>,
    colormap: Option<&str>,
) -> Result<Scene> {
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
    Scene::from_json_str(&json)
}

/// The preset `--colormap` names; an unknown name lists the known ones.
fn colormap_preset(p: &str) -> Result<tetcast::base::colormap::ColorMap> {
    tetcast::base::colormap::preset(p).ok_or_else(|| {
        Error::Unsupported(format!(
            "--colormap: unknown colour map {}; known: {}",
            tetcast::base::text::q(p),
            tetcast::base::colormap::PRESETS.join(", ")
        ))
    })
}

/// `--colormap` on a scene file's scene: the map's colours over the range of the scene's
/// transfer function; its extinction and opacities are kept.
pub(crate) fn recolor(scene: &mut Scene, colormap: &str) -> Result<()> {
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
        tetcast::base::colormap::Domain::Data => map
            .rescaled(lo, hi)
            .map_err(|m| Error::Unsupported(format!("--colormap: {m}")))?,
        tetcast::base::colormap::Domain::Unit => map,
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

/// The outputs of one frame.
struct FramePaths {
    image: PathBuf,
    raw: Option<PathBuf>,
    values: Option<PathBuf>,
    depth: Option<PathBuf>,
}

impl FramePaths {
    fn of(a: &RenderArgs, index: usize) -> Result<FramePaths> {
        let p = |o: &Option<PathBuf>| o.as_deref().map(|p| frame_path(p, index)).transpose();
        Ok(FramePaths {
            image: frame_path(&a.output, index)?,
            raw: p(&a.raw)?,
            values: p(&a.values)?,
            depth: p(&a.depth)?,
        })
    }
    fn all(&self) -> Vec<&Path> {
        let mut v = vec![self.image.as_path()];
        v.extend(self.raw.as_deref());
        v.extend(self.values.as_deref());
        v.extend(self.depth.as_deref());
        v
    }
}

/// The progress bar over tiles (one frame) or steps (a series), on a terminal only.
struct Progress {
    bar: Mutex<Option<indicatif::ProgressBar>>,
    show: bool,
}

impl Progress {
    fn new(quiet: bool) -> Progress {
        Progress {
            bar: Mutex::new(None),
            show: !quiet && std::io::stderr().is_terminal(),
        }
    }
    fn set(&self, done: u64, total: u64, what: &str) {
        if !self.show {
            return;
        }
        if let Ok(mut b) = self.bar.lock() {
            let pb = b.get_or_insert_with(|| {
                let pb = indicatif::ProgressBar::new(total);
                let t = format!("{{bar:40}} {{pos}}/{{len}} {what} {{elapsed}}/{{duration}}");
                pb.set_style(
                    indicatif::ProgressStyle::with_template(&t)
                        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                pb
            });
            pb.set_position(done);
        }
    }
    fn finish(&self) {
        if let Ok(mut b) = self.bar.lock() {
            if let Some(pb) = b.take() {
                pb.finish_and_clear();
            }
        }
    }
}

/// What a frame renders.
enum Data<'a> {
    Mesh(&'a Mesh),
    Grid(&'a tetcast::grid::Volume),
}

/// Render one frame and write its outputs (all or none).
fn render_frame(
    a: &RenderArgs,
    data: Data,
    scene: &Scene,
    paths: &FramePaths,
    inputs: &[PathBuf],
    progress: Option<&(dyn Fn(u64, u64) + Sync)>,
) -> Result<RenderOutput> {
    let format = tetcast::image::ImageFormat::from_path(&paths.image)?;
    let mut outs = Outputs::new(a.force);
    for p in inputs {
        outs.input(p);
    }
    let out_id = outs.add(&paths.image)?;
    let raw_id = paths.raw.as_deref().map(|p| outs.add(p)).transpose()?;
    let values_id = paths.values.as_deref().map(|p| outs.add(p)).transpose()?;
    let depth_id = paths.depth.as_deref().map(|p| outs.add(p)).transpose()?;
    tetcast::render::check_image_memory(scene.width(), scene.height())?;
    // --progressive: each round's image is written on its own (the same checks as every
    // output), before the final set of outputs.
    let round_error: std::sync::Mutex<Option<Error>> = std::sync::Mutex::new(None);
    let write_round = |r: &tetcast::render::Refinement| {
        if r.last {
            return;
        }
        let put = || -> Result<()> {
            let mut o = Outputs::new(a.force);
            for p in inputs {
                o.input(p);
            }
            let id = o.add(&paths.image)?;
            o.write(id, &r.image.encode(format, scene.background)?)?;
            o.commit()
        };
        let mut e = round_error.lock().unwrap_or_else(|p| p.into_inner());
        if e.is_none() {
            if let Err(err) = put() {
                *e = Some(err);
            }
        }
    };
    let depth_in = a
        .depth_in
        .as_deref()
        .map(tetcast::render::DepthImage::read)
        .transpose()?;
    if let (Some(d), Some(p)) = (&depth_in, &a.depth_in) {
        if (d.width, d.height) != (scene.width(), scene.height()) {
            return Err(Error::parse(
                p,
                tetcast::Location::None,
                format!(
                    "--depth-in is {}x{} (width x height), the image is {}x{}",
                    d.width,
                    d.height,
                    scene.width(),
                    scene.height()
                ),
            ));
        }
    }
    let opts = RenderOptions {
        progress,
        cancel: None,
        depth: paths.depth.is_some(),
        refined: a
            .progressive
            .then_some(&write_round as &(dyn Fn(&tetcast::render::Refinement) + Sync)),
        depth_in: depth_in.as_ref(),
    };
    let (out, bounds, field_range) = match data {
        Data::Grid(v) => (
            tetcast::render::render_volume(v, scene, &opts, true)?,
            v.geometry().bounds(),
            v.range(),
        ),
        Data::Mesh(m) => (
            render(m, scene, &opts).map_err(|e| match e {
                // A field the mesh lacks (or of the wrong kind) is the scene's `field` key.
                Error::Field(msg) => Error::Scene {
                    path: a.scene.clone(),
                    location: tetcast::Location::JsonPath("field".into()),
                    message: format!("{}: {msg}", tetcast::base::text::show_path(&a.mesh)),
                },
                other => other,
            })?,
            m.bounds(),
            m.field(&scene.field)
                .ok()
                .and_then(|f| f.range(scene.component)),
        ),
    };
    if let Some(e) = round_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    if !a.quiet {
        if let Some(w) = tetcast::render::empty_image_diagnosis(&out, scene, bounds, field_range) {
            super::note(format!("tetcast: warning: {w}"));
        }
    }
    outs.write(out_id, &out.image.encode(format, scene.background)?)?;
    if let Some(id) = raw_id {
        outs.write(id, &out.image.npy_bytes())?;
    }
    let shape = [scene.height() as usize, scene.width() as usize];
    if let (Some(id), Some(v)) = (values_id, &out.values) {
        outs.write(id, &tetcast::image::npy_bytes_f32(&shape, v))?;
    }
    if let (Some(id), Some(d)) = (depth_id, &out.depth) {
        let mut d = d.clone();
        if a.depth_view_z {
            let cam = &scene.camera;
            for r in 0..scene.height() {
                for c in 0..scene.width() {
                    let k = (r * scene.width() + c) as usize;
                    d[k] *= cam.ray(r, c).dir.dot(cam.forward) as f32;
                }
            }
        }
        outs.write(id, &tetcast::image::npy_bytes_f32(&shape, &d))?;
    }
    outs.commit()?;
    Ok(out)
}

/// The scene for a frame: the scene file's (read once), else the default for the data;
/// `--colormap` applied.
fn frame_scene(a: &RenderArgs, file_scene: &Option<Scene>, data: &DataSummary) -> Result<Scene> {
    let mut scene = match file_scene {
        Some(s) => s.clone(),
        None => auto_scene(
            data,
            a.field.as_deref(),
            a.size,
            a.view,
            a.colormap.as_deref(),
        )?,
    };
    if file_scene.is_some() {
        if let Some(c) = &a.colormap {
            recolor(&mut scene, c)?;
        }
    }
    if let Some(n) = a.spp {
        scene.samples_per_pixel = n;
    }
    sampling_override(&mut scene, a.adaptive, a.progressive);
    Ok(scene)
}

fn print_stats(load_s: f64, out: &RenderOutput) {
    let s = &out.stats;
    outln!(
        "load {:.3} s, render {:.3} s, {} pixels, {} rays ({} hit), {} crossings, {} passes ({} re-entries), {} boundary faces tested, {} degenerate cases resolved, {} lost rays",
        load_s, out.seconds, s.pixels, s.rays, s.rays_hit, s.crossings, s.passes, s.reentries, s.faces_tested, s.degenerate_resolved, s.lost_rays
    );
}

pub fn run(a: RenderArgs) -> Result<()> {
    super::use_threads(a.threads);
    let grid_input = tetcast::io::grids::is_grid_path(&a.mesh);
    let outputs = [
        Some(&a.output),
        a.raw.as_ref(),
        a.values.as_ref(),
        a.depth.as_ref(),
    ];
    let patterned = outputs.iter().flatten().any(|p| has_pattern(p));
    // A series is rendered frame by frame when the outputs are patterns or steps are
    // chosen; otherwise one step (--time-step, default the last) is rendered.
    let series_mode = a.steps.is_some() || patterned;
    if grid_input && (series_mode || a.time_step.is_some()) {
        return Err(Error::Unsupported(format!(
            "{} is a regular grid: it has no time steps",
            tetcast::base::text::show_path(&a.mesh)
        )));
    }
    // Output formats and the scene file are checked before anything is read.
    tetcast::image::ImageFormat::from_path(&a.output)?;
    let file_scene = a
        .scene
        .as_deref()
        .map(|p| load_scene(p, a.size, a.field.clone()))
        .transpose()?;
    if let Some(s) = &file_scene {
        if a.values.is_some() && s.mode == tetcast::scene::Mode::Dvr {
            return Err(Error::Scene {
                path: a.scene.clone(),
                location: tetcast::Location::JsonPath("mode".into()),
                message: "--values needs mode mip, average, xray or iso (for DVR use --depth)"
                    .into(),
            });
        }
        tetcast::render::check_image_memory(s.width(), s.height())?;
    }
    let mut inputs: Vec<PathBuf> = tetcast::io::input_files(&a.mesh);
    inputs.extend(a.scene.clone());
    inputs.extend(a.depth_in.clone());
    if let Some(s) = &file_scene {
        inputs.extend(s.surfaces.iter().filter_map(|sf| sf.path.clone()));
    }
    if series_mode {
        return run_series(&a, file_scene, inputs);
    }
    // One frame: check its outputs now (they must not be inputs or each other).
    let paths = FramePaths::of(&a, 0)?;
    {
        let mut outs = Outputs::new(a.force);
        for p in &inputs {
            outs.input(p);
        }
        for p in paths.all() {
            outs.add(p)?;
        }
        drop(outs); // nothing written: the temporary files go
    }
    let t0 = std::time::Instant::now();
    let progress = Progress::new(a.quiet);
    let tiles = |done: u64, total: u64| progress.set(done, total, "tiles");
    let out = if grid_input {
        let g = tetcast::io::grids::read_grid(&a.mesh)?;
        let scene = frame_scene(&a, &file_scene, &grid_summary(&g))?;
        let vol = g
            .volume(&scene.field, scene.component)
            .map_err(|e| match e {
                Error::Field(m) => {
                    Error::Field(format!("{}: {m}", tetcast::base::text::show_path(&a.mesh)))
                }
                other => other,
            })?;
        let load_s = t0.elapsed().as_secs_f64();
        let out = render_frame(&a, Data::Grid(&vol), &scene, &paths, &inputs, Some(&tiles))?;
        (load_s, out)
    } else {
        let opts = tetcast::io::ReadOptions {
            time_step: a.time_step,
        };
        let raw = super::read_raw(&a.mesh, a.weld, a.quiet, &opts)?;
        let step_note = raw.time_step.clone();
        let mesh = super::build_mesh(raw, &a.mesh, a.quiet)?;
        let load_s = t0.elapsed().as_secs_f64();
        if !a.quiet {
            if let Some(s) = &step_note {
                super::note(format!(
                    "tetcast: {}: time step {} of {} (t = {})",
                    tetcast::base::text::show_path(&a.mesh),
                    s.index,
                    s.times.len(),
                    tetcast::base::text::num(s.times.get(s.index).copied().unwrap_or(0.0))
                ));
            } else if let Some(i) = a.time_step.filter(|&i| i > 0) {
                return Err(Error::Unsupported(format!(
                    "--time-step {i}: {} has no time steps",
                    tetcast::base::text::show_path(&a.mesh)
                )));
            }
            for w in mesh.report().warnings() {
                super::note(format!(
                    "tetcast: warning: {}: {w}",
                    tetcast::base::text::show_path(&a.mesh)
                ));
            }
        }
        let scene = frame_scene(&a, &file_scene, &mesh_summary(&mesh))?;
        let out = render_frame(&a, Data::Mesh(&mesh), &scene, &paths, &inputs, Some(&tiles))?;
        (load_s, out)
    };
    progress.finish();
    if a.stats {
        print_stats(out.0, &out.1);
    }
    Ok(())
}

/// The scene of every frame of a series, from its step 0: the camera frames that step's
/// bounds and a colour map without a `range` is fitted to that step's field range, so colours
/// mean the same in every frame.
fn series_scene(a: &RenderArgs, file_scene: &Option<Scene>, step0: &Mesh) -> Result<Scene> {
    let s = frame_scene(a, file_scene, &mesh_summary(step0))?;
    let range = step0
        .field(&s.field)
        .ok()
        .and_then(|f| f.range(s.component));
    Ok(s.fitted(range)?.into_owned())
}

/// Render the selected steps of a series, one frame each.
fn run_series(a: &RenderArgs, file_scene: Option<Scene>, mut inputs: Vec<PathBuf>) -> Result<()> {
    let series = Series::open(&a.mesh)?;
    let sel = match &a.steps {
        Some(r) => r.select(series.len()).map_err(Error::Unsupported)?,
        None => (0..series.len()).collect(),
    };
    for &i in &sel {
        inputs.extend(
            series
                .files(i)
                .iter()
                .flat_map(|f| tetcast::io::input_files(f)),
        );
    }
    // Every frame's outputs are checked now: not inputs, not another frame's.
    let frames: Vec<FramePaths> = sel
        .iter()
        .map(|&i| FramePaths::of(a, i))
        .collect::<Result<_>>()?;
    // Frames go to directories made as needed (frames/f_%04d.png).
    for f in &frames {
        for p in f.all() {
            if let Some(d) = p
                .parent()
                .filter(|d| !d.as_os_str().is_empty() && !d.exists())
            {
                std::fs::create_dir_all(d).map_err(|e| Error::Io {
                    path: d.to_path_buf(),
                    source: e,
                })?;
            }
        }
    }
    {
        let mut outs = Outputs::new(a.force);
        for p in &inputs {
            outs.input(p);
        }
        for f in &frames {
            for p in f.all() {
                outs.add(p).map_err(|e| {
                    if sel.len() > 1 && !has_pattern(&a.output) {
                        Error::Unsupported(format!(
                            "{} steps would all be written to {}: give an output name with %d or %04d (frames/f_%04d.png), or --time-step N for one step",
                            sel.len(),
                            tetcast::base::text::show_path(&a.output)
                        ))
                    } else {
                        e
                    }
                })?;
            }
        }
        drop(outs); // nothing written: the temporary files go
    }
    let progress = Progress::new(a.quiet);
    let weld = a.weld;
    let quiet = a.quiet;
    let input = a.mesh.clone();
    let mut meshes = StepMeshes::new(|mut raw: tetcast::io::RawMesh| {
        if let Some(eps) = weld {
            tetcast::mesh::quality::weld(&mut raw, eps)?;
        }
        super::build_mesh(raw, &input, quiet)
    });
    // Step 0 of the series fixes the scene whichever steps are selected, so that a frame is
    // the same in every selection (a re-render of some frames matches the others).
    let mut scene: Option<Scene> = None;
    if sel.first().is_some_and(|&i| i != 0) {
        let (mesh, _) = meshes.next(series.read(0)?)?;
        scene = Some(series_scene(a, &file_scene, mesh)?);
    }
    let (mut read_s, mut setup_s, mut render_s) = (0.0, 0.0, 0.0);
    let (mut built, mut swapped) = (0usize, 0usize);
    for (k, (&i, paths)) in sel.iter().zip(&frames).enumerate() {
        progress.set(k as u64, sel.len() as u64, "steps");
        let t0 = std::time::Instant::now();
        let raw = series.read(i)?;
        let t1 = std::time::Instant::now();
        // With --weld the points change on load: always a full build.
        if weld.is_some() {
            meshes.forget();
        }
        let (mesh, how) = meshes.next(raw)?;
        match how {
            StepBuild::Built => built += 1,
            StepBuild::FieldsSwapped => swapped += 1,
        }
        let t2 = std::time::Instant::now();
        let sc = match &scene {
            Some(s) => s.clone(),
            None => {
                let s = series_scene(a, &file_scene, mesh)?;
                scene = Some(s.clone());
                s
            }
        };
        let out = render_frame(a, Data::Mesh(mesh), &sc, paths, &inputs, None)?;
        read_s += (t1 - t0).as_secs_f64();
        setup_s += (t2 - t1).as_secs_f64();
        render_s += out.seconds;
        if a.stats {
            outln!(
                "step {i} (t = {}): read {:.3} s, {} {:.3} s, render {:.3} s, {} crossings, {} lost rays",
                tetcast::base::text::num(series.times()[i]),
                (t1 - t0).as_secs_f64(),
                if how == StepBuild::Built { "build" } else { "field swap" },
                (t2 - t1).as_secs_f64(),
                out.seconds,
                out.stats.crossings,
                out.stats.lost_rays
            );
        }
    }
    progress.finish();
    if !a.quiet {
        let n = sel.len() as f64;
        super::note(format!(
            "tetcast: rendered {} steps of {} to {}: {built} meshes built, {swapped} field swaps; per step read {:.3} s, setup {:.3} s, render {:.3} s",
            sel.len(),
            tetcast::base::text::show_path(&a.mesh),
            tetcast::base::text::show_path(&a.output),
            read_s / n,
            setup_s / n,
            render_s / n
        ));
    }
    Ok(())
}
