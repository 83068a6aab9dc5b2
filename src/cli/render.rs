//! `tetcast render INPUT [--scene SCENE.json] -o OUT.png [--raw OUT.npy] …`
//!
//! INPUT is a mesh file, a regular grid, or a series (a `.pvd` collection, or a file with
//! time steps): with an output name holding `%d` / `%04d` (or `--steps`), every selected
//! step is rendered to its own files (the index is the step's 0-based position in the
//! series); each frame is written whole or not at all. Without `--scene`, the scene is
//! [`tetcast::scene::auto`]'s default for the data (`--field`, `--size`, `--view`,
//! `--colormap` choose). The camera options (`--eye`, `--azimuth`, `--orbit N`, …) and
//! animations (`-o OUT.gif`) are in [`super::camera`].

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

use super::camera::{Animation, CameraArgs, FramePlan, Frames};
use super::frames::{frame_path, has_pattern, parse_steps, StepRange};
use tetcast::orbit::LookAt;

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Mesh file (.vtu, .pvtu, .vtk, TetGen .node/.ele, .msh, .mesh/.meshb, .e/.exo), a
    /// series (.pvd, or a file with time steps), or a regular grid (.vti, .nrrd, .nhdr, .vtk
    /// STRUCTURED_POINTS) rendered by the grid marcher.
    pub(crate) mesh: PathBuf,
    /// Scene JSON (camera, field, transfer function, …); default: a view of the whole data
    /// with the first point field and a colour map (see `tetcast scene`).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Output image, composited over the scene's background; the format follows the
    /// extension: .png, .jpg/.jpeg, .tif/.tiff (8 bit), .exr (float, premultiplied). For a
    /// series, a name with %d or %04d (the step's position): frames/f_%04d.png; for
    /// --orbit, the frame's number. An animation of the frames (of --orbit, or of a
    /// series' steps): .gif, .apng, .mp4 (through ffmpeg).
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
    /// volume in front of it (see `docs/guide.md` for converting a z-buffer).
    #[arg(long, value_name = "D.npy")]
    depth_in: Option<PathBuf>,
    /// Override the image size, e.g. 1024x768 (at most 32768 per side).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Override the scene's field.
    #[arg(long, value_parser = super::parse_field)]
    field: Option<String>,
    /// The view: iso (three-quarter, the default), +x, -x, +y, -y, +z, -z (the direction
    /// the camera looks in). With --scene, it replaces the scene camera's direction and up,
    /// keeping its target and distance.
    #[arg(long, value_parser = View::parse, conflicts_with_all = ["eye", "up"], allow_hyphen_values = true)]
    view: Option<View>,
    /// Colour map: a preset name ("Viridis (matplotlib)", "Cool to Warm", …) or a ParaView
    /// colour-map .json; replaces the scene's colours (its opacities are kept).
    #[arg(long, value_parser = super::parse_colormap)]
    colormap: Option<String>,
    /// For files with several time steps: the step to render (0-based position; default
    /// the last).
    #[arg(long, value_name = "N", conflicts_with = "steps")]
    pub(crate) time_step: Option<usize>,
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
    pub(crate) weld: Option<f64>,
    /// Replace outputs even when they are read-only files.
    #[arg(long)]
    force: bool,
    /// Adaptive image sampling with tolerance TOL (0 to 1, default 0.01; replaces the
    /// scene's "sampling"): fewer rays, the pixels between them interpolated where
    /// neighbouring rays agree within TOL; 0 traces every pixel.
    #[arg(long, value_name = "TOL", num_args = 0..=1, default_missing_value = "0.01", value_parser = parse_tolerance)]
    pub(crate) adaptive: Option<f64>,
    /// Write the image after every refinement round, coarse first, replacing it in place (a
    /// viewer watching the file refreshes). With full sampling, every pixel is still traced.
    #[arg(long)]
    pub(crate) progressive: bool,
    /// Rays per pixel, a square (4, 9, 16, …; replaces the scene's "samples_per_pixel"):
    /// stratified over the pixel and averaged (anti-aliased edges, N times the rays).
    #[arg(long, value_name = "N", value_parser = parse_spp)]
    spp: Option<u32>,
    /// With --spp (or the scene's "samples_per_pixel"): box (the rays over the pixel, equal
    /// weights) or tent (over the pixel and half its neighbours, weighted towards the
    /// centre: smoother edges); replaces the scene's "pixel_filter".
    #[arg(long, value_name = "box|tent", value_parser = parse_filter)]
    pixel_filter: Option<tetcast::camera::PixelFilter>,
    /// Write .png outputs with 16 bits per channel (straight RGBA over the background).
    #[arg(long)]
    png16: bool,
    /// With an .exr output: also store the depth (channel "Z": the ray distance, or the
    /// view-space depth with --depth-view-z) and the mode's values (channel "values") in it.
    #[arg(long)]
    exr_channels: bool,
    /// Draw a colour legend (scalar bar) of the transfer function, titled TITLE (default:
    /// the scene's legend title, else the field's name); at the scene's legend position,
    /// else at the right.
    #[arg(long, value_name = "TITLE", num_args = 0..=1, default_missing_value = "")]
    legend: Option<String>,
    /// Draw the data's bounding box (12 lines, hidden where the volume in front is opaque).
    #[arg(long)]
    outline: bool,
    /// Draw an axes triad (X red, Y green, Z blue) in a corner.
    #[arg(long)]
    axes: bool,
    /// A clip plane keeping the side `(p − origin)·normal ≥ 0`: OX,OY,OZ,NX,NY,NZ (origin,
    /// then normal); repeatable (up to 6 with the scene's), added to the scene's planes.
    #[arg(long, value_name = "OX,OY,OZ,NX,NY,NZ", value_parser = parse_clip, allow_hyphen_values = true)]
    clip: Vec<tetcast::scene::ClipPlane>,
    /// A crop box keeping `min ≤ p ≤ max`: X0,Y0,Z0,X1,Y1,Z1 (replaces the scene's).
    #[arg(long, value_name = "X0,Y0,Z0,X1,Y1,Z1", value_parser = parse_crop, allow_hyphen_values = true)]
    crop: Option<tetcast::scene::CropBox>,
    /// Draw the cut face of the clip planes and crop box in the transfer function's colour.
    #[arg(long)]
    cap: bool,
    /// A title at the top of the image; for a series `{time}` (or `{time:.3}`) and `{step}`
    /// are replaced by each step's time and position, for --orbit `{frame}` by the frame's.
    #[arg(long, value_name = "TEXT")]
    title: Option<String>,
    #[command(flatten)]
    camera: CameraArgs,
}

/// Six finite numbers separated by commas.
fn six(s: &str, what: &str) -> std::result::Result<[f64; 6], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 6 {
        return Err(format!(
            "'{}': expected {what} (six numbers separated by commas)",
            tetcast::text::short(s)
        ));
    }
    let mut out = [0.0; 6];
    for (o, p) in out.iter_mut().zip(&parts) {
        let v: f64 = p
            .trim()
            .parse()
            .map_err(|_| format!("'{}' is not a number", tetcast::text::short(p)))?;
        if let Some(problem) = tetcast::ray::coordinate_problem(v) {
            return Err(problem);
        }
        *o = v;
    }
    Ok(out)
}

fn parse_clip(s: &str) -> std::result::Result<tetcast::scene::ClipPlane, String> {
    let v = six(s, "OX,OY,OZ,NX,NY,NZ")?;
    let normal = glam::DVec3::new(v[3], v[4], v[5]);
    if normal == glam::DVec3::ZERO {
        return Err("the normal is zero".into());
    }
    Ok(tetcast::scene::ClipPlane {
        origin: glam::DVec3::new(v[0], v[1], v[2]),
        normal,
    })
}

fn parse_crop(s: &str) -> std::result::Result<tetcast::scene::CropBox, String> {
    let v = six(s, "X0,Y0,Z0,X1,Y1,Z1")?;
    if let Some(a) = (0..3).find(|&a| v[a] >= v[a + 3]) {
        return Err(format!(
            "the minimum {} must be below the maximum {} on axis {a}",
            tetcast::text::num(v[a]),
            tetcast::text::num(v[a + 3])
        ));
    }
    Ok(tetcast::scene::CropBox {
        min: glam::DVec3::new(v[0], v[1], v[2]),
        max: glam::DVec3::new(v[3], v[4], v[5]),
    })
}

fn parse_filter(s: &str) -> std::result::Result<tetcast::camera::PixelFilter, String> {
    match s {
        "box" => Ok(tetcast::camera::PixelFilter::Box),
        "tent" => Ok(tetcast::camera::PixelFilter::Tent),
        _ => Err(format!("'{}': give box or tent", tetcast::text::short(s))),
    }
}

fn parse_spp(s: &str) -> std::result::Result<u32, String> {
    let max = tetcast::scene::MAX_SAMPLES_PER_PIXEL;
    let n: u32 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{}' is not a number of rays", tetcast::text::short(s)))?;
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
            tetcast::text::short(s)
        )
    })?;
    if !(0.0..=1.0).contains(&v) {
        return Err(format!(
            "tolerance {}: give 0 to 1 (a difference of premultiplied colour)",
            tetcast::text::num(v)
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
    let q = tetcast::text::short(s);
    let (a, b) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{q}': expected WIDTHxHEIGHT, e.g. 512x512"))?;
    let side = |t: &str, what: &str| -> std::result::Result<u32, String> {
        let v: u64 = t
            .trim()
            .parse()
            .map_err(|_| format!("'{}' is not a {what}", tetcast::text::short(t)))?;
        if v == 0 || v > tetcast::camera::MAX_IMAGE_SIDE as u64 {
            return Err(format!(
                "{what} {v}: give 1 to {} pixels",
                tetcast::camera::MAX_IMAGE_SIDE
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

/// The default scene for `data` with the command's choices, and its camera as eye, target
/// and up.
pub(crate) fn auto_scene(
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

/// The outputs of one frame.
struct FramePaths {
    /// `None` when `-o` is an animation (the frame is kept, not written on its own).
    image: Option<PathBuf>,
    raw: Option<PathBuf>,
    values: Option<PathBuf>,
    depth: Option<PathBuf>,
}

impl FramePaths {
    fn of(a: &RenderArgs, plan: &FramePlan, index: usize) -> Result<FramePaths> {
        let p = |o: &Option<PathBuf>| o.as_deref().map(|p| frame_path(p, index)).transpose();
        Ok(FramePaths {
            image: if plan.output_is_animation {
                None
            } else {
                Some(frame_path(&a.output, index)?)
            },
            raw: p(&a.raw)?,
            values: p(&a.values)?,
            depth: p(&a.depth)?,
        })
    }
    fn all(&self) -> Vec<&Path> {
        let mut v: Vec<&Path> = self.image.as_deref().into_iter().collect();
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
#[derive(Clone, Copy)]
enum Data<'a> {
    Mesh(&'a Mesh),
    Grid(&'a tetcast::grid::Volume),
    /// This rank's cells of a mesh spread over MPI ranks, with the whole mesh's bounds and
    /// the scene field's range.
    Distributed {
        comm: &'a dyn tetcast::distributed::Communicator,
        local: Option<&'a Mesh>,
        bounds: (glam::DVec3, glam::DVec3),
        range: Option<(f64, f64)>,
    },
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
    if let Data::Distributed {
        comm, local: cells, ..
    } = data
    {
        if comm.rank() != 0 {
            // Rank 0 writes the outputs; the other ranks take part in the render.
            let depth_in = a
                .depth_in
                .as_deref()
                .map(tetcast::render::DepthImage::read)
                .transpose()?;
            let o = RenderOptions {
                depth: paths.depth.is_some(),
                depth_in: depth_in.as_ref(),
                ..Default::default()
            };
            tetcast::distributed::render_distributed(comm, cells, scene, &o)?;
            return Ok(RenderOutput {
                image: tetcast::image::Image::new(0, 0),
                values: None,
                depth: None,
                stats: Default::default(),
                seconds: 0.0,
            });
        }
    }
    let format = paths
        .image
        .as_deref()
        .map(tetcast::image::ImageFormat::from_path)
        .transpose()?
        .map(|f| match f {
            tetcast::image::ImageFormat::Png if a.png16 => tetcast::image::ImageFormat::Png16,
            other => other,
        });
    let exr_extra = a.exr_channels && format == Some(tetcast::image::ImageFormat::Exr);
    let mut outs = Outputs::new(a.force);
    for p in inputs {
        outs.input(p);
    }
    let out_id = paths.image.as_deref().map(|p| outs.add(p)).transpose()?;
    let raw_id = paths.raw.as_deref().map(|p| outs.add(p)).transpose()?;
    let values_id = paths.values.as_deref().map(|p| outs.add(p)).transpose()?;
    let depth_id = paths.depth.as_deref().map(|p| outs.add(p)).transpose()?;
    tetcast::render::check_image_memory(scene.width(), scene.height())?;
    // --progressive: each round's image is written on its own (the same checks as every
    // output), before the final set of outputs.
    let round_error: std::sync::Mutex<Option<Error>> = std::sync::Mutex::new(None);
    let write_round = |r: &tetcast::render::Refinement| {
        let (Some(image), Some(format)) = (&paths.image, format) else {
            return;
        };
        if r.last {
            return;
        }
        let put = || -> Result<()> {
            let mut o = Outputs::new(a.force);
            for p in inputs {
                o.input(p);
            }
            let id = o.add(image)?;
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
        depth: paths.depth.is_some() || exr_extra,
        refined: a
            .progressive
            .then_some(&write_round as &(dyn Fn(&tetcast::render::Refinement) + Sync)),
        depth_in: depth_in.as_ref(),
        ..Default::default()
    };
    let (out, bounds, field_range) = match data {
        Data::Grid(v) => (
            tetcast::render::render_volume(v, scene, &opts, true)?,
            v.geometry().bounds(),
            v.range(),
        ),
        Data::Distributed {
            comm,
            local: cells,
            bounds,
            range,
        } => {
            let d = tetcast::distributed::render_distributed(comm, cells, scene, &opts)?;
            if a.stats {
                let px = scene.width() as f64 * scene.height() as f64;
                for (r, t) in d.ranks.iter().enumerate() {
                    outln!(
                        "rank {r}: trace {:.3} s, exchange {:.3} s, composite {:.3} s, depth {:.3} s, gather {:.3} s, {} fragments ({:.1} bytes per pixel), {:.2} MB sent",
                        t.trace_s,
                        t.exchange_s,
                        t.composite_s,
                        t.depth_s,
                        t.gather_s,
                        t.fragments,
                        t.fragments as f64 * tetcast::distributed::FRAGMENT_BYTES as f64 / px,
                        t.bytes_sent as f64 / 1e6
                    );
                }
            }
            let mut out = d.output.ok_or_else(|| {
                Error::Unsupported("rank 0 received no image from the distributed render".into())
            })?;
            // The legend, axes and title on rank 0's image (of the transfer function fitted
            // as the ranks fitted it); the outline is not an occluder of the fragments.
            if scene.figure.has_overlay() {
                let fitted = scene.fitted(range)?;
                let label =
                    tetcast::render::overlay::field_label(&scene.field, scene.component, None);
                tetcast::render::overlay::apply(&mut out.image, &fitted, &label);
            }
            if scene.figure.outline.is_some() && !a.quiet {
                super::note("tetcast: note: a distributed render does not draw the outline".into());
            }
            (out, bounds, range)
        }
        Data::Mesh(m) => (
            render(m, scene, &opts).map_err(|e| match e {
                // A field the mesh lacks (or of the wrong kind) is the scene's `field` key.
                Error::Field(msg) => Error::Scene {
                    path: a.scene.clone(),
                    location: tetcast::Location::JsonPath("field".into()),
                    message: format!("{}: {msg}", tetcast::text::show_path(&a.mesh)),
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
    // The depth as written: ray distances, or view-space depth with --depth-view-z.
    let depth_out = out.depth.as_ref().map(|d| {
        let mut d = d.clone();
        if a.depth_view_z {
            let cam = &scene.camera;
            for r in 0..scene.height() {
                for c in 0..scene.width() {
                    let k = (r * scene.width() + c) as usize;
                    d[k] *= cam.ray(r, c).dir.dot(cam.forward()) as f32;
                }
            }
        }
        d
    });
    if let (Some(id), Some(format)) = (out_id, format) {
        let bytes = if exr_extra {
            let mut ch = Vec::new();
            if let Some(d) = &depth_out {
                ch.push(tetcast::image::ExrChannel {
                    name: "Z",
                    values: d,
                });
            }
            if let Some(v) = &out.values {
                ch.push(tetcast::image::ExrChannel {
                    name: "values",
                    values: v,
                });
            }
            out.image.encode_exr_with(scene.background, &ch)?
        } else {
            out.image.encode(format, scene.background)?
        };
        outs.write(id, &bytes)?;
    }
    if let Some(id) = raw_id {
        outs.write(id, &out.image.npy_bytes())?;
    }
    let shape = [scene.height() as usize, scene.width() as usize];
    if let (Some(id), Some(v)) = (values_id, &out.values) {
        outs.write(id, &tetcast::image::npy_bytes_f32(&shape, v))?;
    }
    if let (Some(id), Some(d)) = (depth_id, &depth_out) {
        outs.write(id, &tetcast::image::npy_bytes_f32(&shape, d))?;
    }
    outs.commit()?;
    Ok(out)
}

/// A scene file's scene and its camera as eye, target and up (read from the file a second
/// time, and only when a camera option needs the target, so that a scene given through a
/// pipe still works without them).
struct FileScene {
    scene: Scene,
    look: Option<LookAt>,
}

/// A frame's scene before the camera options, and its camera as eye, target and up (`None`
/// when no option needs it).
struct Framed {
    scene: Scene,
    look: Option<LookAt>,
    /// From a scene file (so `--view` applies to it here).
    from_file: bool,
}

/// The scene for a frame: the scene file's (read once), else the default for the data;
/// `--colormap` applied.
fn frame_scene(
    a: &RenderArgs,
    file_scene: &Option<FileScene>,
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

/// Say which parts of the figure the image is too small for (unless --quiet).
fn figure_notes(a: &RenderArgs, scene: &Scene) {
    if a.quiet {
        return;
    }
    for n in tetcast::render::overlay::notes(scene) {
        super::note(format!("tetcast: note: {n}"));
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
fn titled(mut scene: Scene, time: Option<f64>, step: Option<usize>, frame: Option<usize>) -> Scene {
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
        if a.camera.print() && !super::distributed::not_root() {
            outln!("{}", super::camera::camera_json(&look));
        }
    } else if a.camera.print() && !super::distributed::not_root() {
        outln!("{}", super::camera::camera_json(&base));
    }
    Ok(scene)
}

fn print_stats(load_s: f64, out: &RenderOutput) {
    let s = &out.stats;
    outln!(
        "load {:.3} s, render {:.3} s, {} pixels, {} rays ({} hit), {} crossings, {} passes ({} re-entries), {} boundary faces tested, {} degenerate cases resolved, {} lost rays",
        load_s, out.seconds, s.pixels, s.rays, s.rays_hit, s.crossings, s.passes, s.reentries, s.faces_tested, s.degenerate_resolved, s.lost_rays
    );
}

/// The number of ranks an MPI launcher started (1 when not started by one, or unknown).
fn mpi_ranks() -> u64 {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"]
        .iter()
        .find_map(|k| std::env::var(k).ok()?.parse().ok())
        .unwrap_or(1)
}

pub fn run(a: RenderArgs) -> Result<()> {
    super::use_threads(a.threads);
    // Under mpirun with more than one rank (the `mpi` feature): a distributed render.
    #[cfg(feature = "mpi")]
    let universe = super::distributed::init();
    #[cfg(feature = "mpi")]
    let mpi_world = universe
        .as_ref()
        .map(|u| tetcast::distributed::mpi::MpiComm::new(u.world()));
    #[cfg(feature = "mpi")]
    let world: Option<&dyn tetcast::distributed::Communicator> = mpi_world
        .as_ref()
        .filter(|c| tetcast::distributed::Communicator::size(*c) > 1)
        .map(|c| c as &dyn tetcast::distributed::Communicator);
    #[cfg(not(feature = "mpi"))]
    let world: Option<&dyn tetcast::distributed::Communicator> = None;
    if world.is_none() && super::distributed::launched_by_mpi() && mpi_ranks() > 1 {
        return Err(Error::Unsupported(
            "started by mpirun with several ranks, but this tetcast was built without the `mpi` feature (cargo build --release --features mpi); every rank would write the same outputs".into(),
        ));
    }
    if world.is_some_and(|w| w.rank() != 0) {
        super::distributed::set_not_root();
    }
    let r = run_in(a, world);
    if let (Some(w), Err(e)) = (world, &r) {
        // Printed before MPI is finalised (the ranks wait for each other there), so that
        // mpirun does not end rank 0 first; the other ranks print nothing.
        if w.rank() == 0 {
            super::note_error(e);
        }
        super::distributed::QUIET_ERRORS.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    r
}

fn run_in(a: RenderArgs, world: Option<&dyn tetcast::distributed::Communicator>) -> Result<()> {
    let grid_input = tetcast::io::grids::is_grid_path(&a.mesh);
    let outputs = [
        Some(&a.output),
        a.raw.as_ref(),
        a.values.as_ref(),
        a.depth.as_ref(),
    ];
    let patterned = outputs.iter().flatten().any(|p| has_pattern(p));
    let mut plan = a.camera.plan(&a.output)?;
    // A scene's camera path renders its frames as an orbit does (peeked at here; the scene
    // is checked in full below).
    let path_frames = a.scene.as_deref().and_then(peek_path_frames);
    if let Some(n) = path_frames {
        let refuse = |what: &str| {
            Err(Error::Unsupported(format!(
                "{what} with a scene's \"camera_path\" (which sets every frame's camera, {n} frames): leave one out"
            )))
        };
        if plan.orbit.is_some() {
            return refuse("--orbit");
        }
        if a.camera.changes() || a.view.is_some() {
            return refuse("camera options (--eye, --azimuth, --view, …)");
        }
        if a.steps.is_some() {
            return refuse("--steps");
        }
        plan.orbit = Some(n);
    }
    // `--orbit N` with `--steps`: the camera turns 360/N degrees per step while time runs.
    let orbit_series = plan.orbit.is_some() && a.steps.is_some() && path_frames.is_none();
    // A series is rendered frame by frame when the outputs are patterns, steps are chosen
    // or the frames make an animation; otherwise one step (--time-step, default the last)
    // is rendered, in one frame or in the frames of an orbit. A grid has no steps: an
    // animation of it is one frame unless it orbits.
    let frames_mode =
        (plan.orbit.is_some() && !orbit_series) || (grid_input && plan.animation.is_some());
    let series_mode = !frames_mode && (a.steps.is_some() || patterned || plan.animation.is_some());
    if world.is_some() {
        super::distributed::check_args(
            &a,
            series_mode || grid_input,
            plan.orbit.is_some() || plan.animation.is_some(),
        )?;
    }
    if grid_input && (series_mode || a.time_step.is_some()) {
        return Err(Error::Unsupported(format!(
            "{} is a regular grid: it has no time steps",
            tetcast::text::show_path(&a.mesh)
        )));
    }
    // Output formats and the scene file are checked before anything is read.
    if !plan.output_is_animation {
        tetcast::image::ImageFormat::from_path(&a.output)?;
    }
    if a.exr_channels
        && (plan.output_is_animation
            || tetcast::image::ImageFormat::from_path(&a.output)?
                != tetcast::image::ImageFormat::Exr)
    {
        return Err(Error::Unsupported(format!(
            "--exr-channels stores depth and values in an .exr output; -o {} is not one",
            tetcast::text::show_path(&a.output)
        )));
    }
    let frames = if series_mode {
        None
    } else {
        Some(plan.orbit.unwrap_or(1))
    };
    if let Some(n) = frames.filter(|&n| n > 1) {
        let mut named = vec![("--raw", a.raw.as_ref()), ("--values", a.values.as_ref())];
        named.push(("--depth", a.depth.as_ref()));
        if !plan.output_is_animation {
            named.insert(0, ("-o", Some(&a.output)));
        }
        for (flag, p) in named {
            if let Some(p) = p.filter(|p| !has_pattern(p)) {
                let what = if path_frames.is_some() {
                    "the scene's camera_path".to_string()
                } else {
                    format!("--orbit {n}")
                };
                return Err(Error::Unsupported(format!(
                    "{what} renders {n} frames, all of which would be written to {flag} {}: give a name with %d or %04d (frames/f_%04d.png){}",
                    tetcast::text::show_path(p),
                    if flag == "-o" { ", or an animation (.gif, .apng, .mp4)" } else { "" }
                )));
            }
        }
    }
    let file_scene = a
        .scene
        .as_deref()
        .map(|p| -> Result<FileScene> {
            let scene = load_scene(p, a.size, a.field.clone())?;
            let needed =
                a.camera.changes() || a.camera.print() || plan.orbit.is_some() || a.view.is_some();
            let look = needed
                .then(|| super::camera::look_at_of_file(p, &scene))
                .transpose()?;
            Ok(FileScene { scene, look })
        })
        .transpose()?;
    if let Some(FileScene { scene: s, .. }) = &file_scene {
        if a.values.is_some() && s.mode == tetcast::scene::Mode::Dvr {
            return Err(Error::Scene {
                path: a.scene.clone(),
                location: tetcast::Location::JsonPath("mode".into()),
                message: "--values needs mode mip, average, xray or iso (for DVR use --depth)"
                    .into(),
            });
        }
        tetcast::render::check_image_memory(s.width(), s.height())?;
        if plan.animation.is_some() {
            super::camera::check_frames_memory(frames.unwrap_or(1), s.width(), s.height())?;
        }
    }
    let mut inputs: Vec<PathBuf> = tetcast::io::input_files(&a.mesh);
    inputs.extend(a.scene.clone());
    inputs.extend(a.depth_in.clone());
    if let Some(s) = &file_scene {
        inputs.extend(s.scene.surfaces.iter().filter_map(|sf| sf.path.clone()));
    }
    match frames {
        None => run_series(&a, &plan, file_scene, inputs),
        Some(n) => run_frames(&a, &plan, file_scene, inputs, n, world),
    }
}

/// Make the directories of every frame's outputs (frames/f_%04d.png); they go again,
/// while empty, unless the run succeeds ([`tetcast::io::output::MadeDirs::keep`]).
fn make_dirs(
    frames: &[FramePaths],
    animation: Option<&Animation>,
) -> Result<tetcast::io::output::MadeDirs> {
    let anim = animation.map(|x| x.path.as_path());
    tetcast::io::output::make_parent_dirs(frames.iter().flat_map(|f| f.all()).chain(anim))
}

/// Encode the kept frames and write the animation (checked with the other outputs before
/// anything was rendered; checked again now, as every output is).
fn write_animation(
    a: &RenderArgs,
    anim: &Animation,
    frames: Frames,
    inputs: &[PathBuf],
) -> Result<()> {
    let bytes = super::camera::encode(anim, frames)?;
    let mut outs = Outputs::new(a.force);
    for p in inputs {
        outs.input(p);
    }
    let id = outs.add(&anim.path)?;
    outs.write(id, &bytes)?;
    outs.commit()
}

/// One step (or a grid) rendered in `n` frames: one frame, or the frames of `--orbit n`
/// (frame k at azimuth k·360/n), written each to its files and/or kept for the animation.
fn run_frames(
    a: &RenderArgs,
    plan: &FramePlan,
    file_scene: Option<FileScene>,
    inputs: Vec<PathBuf>,
    n: usize,
    world: Option<&dyn tetcast::distributed::Communicator>,
) -> Result<()> {
    let paths: Vec<FramePaths> = (0..n)
        .map(|k| FramePaths::of(a, plan, k))
        .collect::<Result<_>>()?;
    let dirs = if plan.orbit.is_some() {
        make_dirs(&paths, plan.animation.as_ref())?
    } else {
        tetcast::io::output::MadeDirs::default()
    };
    let root = world.is_none_or(|w| w.rank() == 0);
    // Every frame's outputs are checked now: not inputs, not each other, nor the animation.
    if root {
        let mut outs = Outputs::new(a.force);
        for p in &inputs {
            outs.input(p);
        }
        for p in paths.iter().flat_map(|f| f.all()) {
            outs.add(p)?;
        }
        if let Some(anim) = &plan.animation {
            outs.add(&anim.path)?;
        }
        drop(outs); // nothing written: the temporary files go
    }
    let t0 = std::time::Instant::now();
    let progress = Progress::new(a.quiet);
    let tiles = |done: u64, total: u64| progress.set(done, total, "tiles");
    let tiles = (n == 1).then_some(&tiles as &(dyn Fn(u64, u64) + Sync));
    let grid;
    let mesh;
    let mut step_of: Option<(f64, usize)> = None;
    let cells;
    let (data, framed) = if let Some(w) = world {
        cells = super::distributed::read_share(a, w)?;
        let summary = super::distributed::global_summary(w, cells.as_ref())?;
        let framed = frame_scene(a, &file_scene, &summary)?;
        let range = summary
            .fields
            .iter()
            .find(|f| f.name == framed.scene.field)
            .and_then(|f| f.range);
        let data = Data::Distributed {
            comm: w,
            local: cells.as_ref(),
            bounds: summary.bounds,
            range,
        };
        (data, framed)
    } else if tetcast::io::grids::is_grid_path(&a.mesh) {
        let g = tetcast::io::grids::read_grid(&a.mesh)?;
        let framed = frame_scene(a, &file_scene, &grid_summary(&g))?;
        grid = g
            .volume(&framed.scene.field, framed.scene.component)
            .map_err(|e| match e {
                Error::Field(m) => {
                    Error::Field(format!("{}: {m}", tetcast::text::show_path(&a.mesh)))
                }
                other => other,
            })?;
        (Data::Grid(&grid), framed)
    } else {
        let opts = tetcast::io::ReadOptions {
            time_step: a.time_step,
        };
        let raw = super::read_raw(&a.mesh, a.weld, a.quiet, &opts)?;
        let step_note = raw.time_step.clone();
        step_of = step_note
            .as_ref()
            .map(|s| (s.times.get(s.index).copied().unwrap_or(0.0), s.index));
        mesh = super::build_mesh(raw, &a.mesh, a.quiet)?;
        if !a.quiet {
            if let Some(s) = &step_note {
                super::note(format!(
                    "tetcast: {}: time step {} of {} (t = {})",
                    tetcast::text::show_path(&a.mesh),
                    s.index,
                    s.times.len(),
                    tetcast::text::num(s.times.get(s.index).copied().unwrap_or(0.0))
                ));
            } else if let Some(i) = a.time_step.filter(|&i| i > 0) {
                return Err(Error::Unsupported(format!(
                    "--time-step {i}: {} has no time steps",
                    tetcast::text::show_path(&a.mesh)
                )));
            }
            for w in mesh.report().warnings() {
                super::note(format!(
                    "tetcast: warning: {}: {w}",
                    tetcast::text::show_path(&a.mesh)
                ));
            }
            for n in mesh.report().notes() {
                let path = tetcast::text::show_path(&a.mesh);
                super::note(format!("tetcast: note: {path}: {n}"));
            }
        }
        let framed = frame_scene(a, &file_scene, &mesh_summary(&mesh))?;
        (Data::Mesh(&mesh), framed)
    };
    let load_s = t0.elapsed().as_secs_f64();
    figure_notes(a, &framed.scene);
    let (w, h) = (framed.scene.width(), framed.scene.height());
    let mut kept = Frames {
        width: w,
        height: h,
        rgba: Vec::new(),
    };
    if plan.animation.is_some() {
        super::camera::check_frames_memory(n, w, h)?;
    }
    let mut last = None;
    for (k, p) in paths.iter().enumerate() {
        if n > 1 {
            progress.set(k as u64, n as u64, "frames");
        }
        let extra = match (plan.orbit, &framed.scene.camera_path) {
            (Some(_), None) => k as f64 * 360.0 / n as f64,
            _ => 0.0,
        };
        let posed_scene = match &framed.scene.camera_path {
            Some(path) => {
                let mut s = framed.scene.clone();
                s.camera = path.camera_at(k, &s.camera)?;
                s
            }
            None => posed(a, &framed, extra)?,
        };
        let scene = titled(
            posed_scene,
            step_of.map(|s| s.0),
            step_of.map(|s| s.1),
            plan.orbit.map(|_| k),
        );
        let out = render_frame(a, data, &scene, p, &inputs, tiles)?;
        if plan.animation.is_some() {
            kept.rgba.push(out.image.to_rgba8(scene.background));
        }
        last = Some(out);
    }
    progress.finish();
    if let Some(anim) = &plan.animation {
        write_animation(a, anim, kept, &inputs)?;
    }
    if let (true, true, Some(out)) = (a.stats, root, &last) {
        print_stats(load_s, out);
    }
    dirs.keep();
    Ok(())
}

/// The scene of every frame of a series, from its step 0: the camera frames that step's
/// bounds and a colour map without a `range` is fitted to that step's field range, so colours
/// mean the same in every frame.
fn series_scene(
    a: &RenderArgs,
    file_scene: &Option<FileScene>,
    step0: &Mesh,
) -> Result<SeriesScene> {
    let framed = frame_scene(a, file_scene, &mesh_summary(step0))?;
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
struct SeriesScene {
    framed: Framed,
    range: Option<(f64, f64)>,
}

impl SeriesScene {
    /// The scene of a frame turned by `extra_azimuth` degrees (`--orbit` over the steps).
    fn at(&self, a: &RenderArgs, extra_azimuth: f64) -> Result<Scene> {
        Ok(posed(a, &self.framed, extra_azimuth)?
            .fitted(self.range)?
            .into_owned())
    }
}

/// Render the selected steps of a series, one frame each.
fn run_series(
    a: &RenderArgs,
    plan: &FramePlan,
    file_scene: Option<FileScene>,
    mut inputs: Vec<PathBuf>,
) -> Result<()> {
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
        .map(|&i| FramePaths::of(a, plan, i))
        .collect::<Result<_>>()?;
    // Frames go to directories made as needed (frames/f_%04d.png).
    let dirs = make_dirs(&frames, plan.animation.as_ref())?;
    {
        let mut outs = Outputs::new(a.force);
        for p in &inputs {
            outs.input(p);
        }
        let anim = plan.animation.as_ref().map(|x| x.path.as_path());
        for p in frames.iter().flat_map(|f| f.all()).chain(anim) {
            outs.add(p).map_err(|e| {
                if sel.len() > 1 && !has_pattern(&a.output) && !plan.output_is_animation {
                    Error::Unsupported(format!(
                        "{} steps would all be written to {}: give an output name with %d or %04d (frames/f_%04d.png), an animation (.gif, .apng, .mp4), or --time-step N for one step",
                        sel.len(),
                        tetcast::text::show_path(&a.output)
                    ))
                } else {
                    e
                }
            })?;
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
    let mut scene: Option<SeriesScene> = None;
    if sel.first().is_some_and(|&i| i != 0) {
        let (mesh, _) = meshes.next(series.read(0)?)?;
        scene = Some(series_scene(a, &file_scene, mesh)?);
    }
    let mut kept: Option<Frames> = None;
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
        if scene.is_none() {
            scene = Some(series_scene(a, &file_scene, mesh)?);
        }
        let turn = plan.orbit.map_or(0.0, |n| k as f64 * 360.0 / n as f64);
        let sc = match &scene {
            Some(s) => s.at(a, turn)?,
            None => {
                return Err(Error::Unsupported(
                    "internal: no scene for the series".into(),
                ))
            }
        };
        if k == 0 {
            figure_notes(a, &sc);
        }
        let sc = titled(sc, series.times().get(i).copied(), Some(i), None);
        if plan.animation.is_some() && kept.is_none() {
            super::camera::check_frames_memory(sel.len(), sc.width(), sc.height())?;
            kept = Some(Frames {
                width: sc.width(),
                height: sc.height(),
                rgba: Vec::new(),
            });
        }
        let out = render_frame(a, Data::Mesh(mesh), &sc, paths, &inputs, None)?;
        if let Some(f) = kept.as_mut() {
            f.rgba.push(out.image.to_rgba8(sc.background));
        }
        read_s += (t1 - t0).as_secs_f64();
        setup_s += (t2 - t1).as_secs_f64();
        render_s += out.seconds;
        if a.stats {
            outln!(
                "step {i} (t = {}): read {:.3} s, {} {:.3} s, render {:.3} s, {} crossings, {} lost rays",
                tetcast::text::num(series.times()[i]),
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
    if let (Some(anim), Some(f)) = (&plan.animation, kept) {
        write_animation(a, anim, f, &inputs)?;
    }
    if !a.quiet {
        let n = sel.len() as f64;
        super::note(format!(
            "tetcast: rendered {} steps of {} to {}: {built} meshes built, {swapped} field swaps; per step read {:.3} s, setup {:.3} s, render {:.3} s",
            sel.len(),
            tetcast::text::show_path(&a.mesh),
            tetcast::text::show_path(&a.output),
            read_s / n,
            setup_s / n,
            render_s / n
        ));
    }
    dirs.keep();
    Ok(())
}
