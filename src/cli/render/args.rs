//! `render`'s arguments as clap parses them, and the parsers of their values (each value
//! checked on its own; how they combine is checked in [`super::plan`]).

use std::path::PathBuf;

use clap::Args;
use tetcast::scene::auto::View;

use super::camera::CameraArgs;
use crate::cli::frames::{parse_steps, StepRange};

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Mesh file (.vtu, .pvtu, .vtk, TetGen .node/.ele, .msh, .mesh/.meshb, .e/.exo), a
    /// series (.pvd, or a file with time steps), or a regular grid (.vti, .nrrd, .nhdr, .vtk
    /// STRUCTURED_POINTS) rendered by the grid marcher.
    pub(crate) mesh: PathBuf,
    /// Scene JSON (camera, field, transfer function, …), complete or partial: the keys it
    /// gives replace the automatic scene's (a view of the whole data with the file's active
    /// scalars or its first varying point field and a colour map; see `tetcast scene`).
    #[arg(long)]
    pub(crate) scene: Option<PathBuf>,
    /// Output image, composited over the scene's background; the format follows the
    /// extension: .png, .jpg/.jpeg, .tif/.tiff (8 bit), .exr (float, premultiplied). For a
    /// series, a name with %d or %04d (the step's position): frames/f_%04d.png; for
    /// --orbit, the frame's number. An animation of the frames (of --orbit, or of a
    /// series' steps): .gif, .apng, .mp4 (through ffmpeg).
    #[arg(short, long)]
    pub(crate) output: PathBuf,
    /// Also write float32 .npy, shape (H, W, 4), premultiplied RGBA before the background.
    #[arg(long)]
    pub(crate) raw: Option<PathBuf>,
    /// Write the mode's quantity as float32 .npy (H, W): max scalar (mip), mean scalar
    /// (average), optical depth (xray), ray distance of the first surface hit (iso); NaN
    /// where the ray misses.
    #[arg(long)]
    pub(crate) values: Option<PathBuf>,
    /// Write float32 .npy (H, W) of the ray distance t where the accumulated opacity first
    /// passes the scene's `depth_threshold` (default 0.5); NaN where it never does.
    #[arg(long)]
    pub(crate) depth: Option<PathBuf>,
    /// With a series: for each pair of consecutive rendered steps, write the spatio-temporal
    /// distance image (the Wasserstein distance between the two steps' value distributions
    /// along each pixel's ray) as float32 .npy (H, W), named with the pair's first step
    /// (a %d pattern: st/d_%04d.npy); NaN where the volume covers the pixel in neither
    /// step, inf where in one. The scene's "st_contours" draws its contour lines.
    #[arg(long, value_name = "PATTERN")]
    pub(crate) st_contours: Option<PathBuf>,
    /// With --depth: write view-space depth (distance along the camera's forward axis)
    /// instead of the ray distance.
    #[arg(long, requires = "depth")]
    pub(crate) depth_view_z: bool,
    /// Another renderer's opaque pass: float32 .npy (H, W) of ray distances where rays end
    /// (row 0 at the top; NaN or inf: no limit), the image's size. The image is then the
    /// volume in front of it (see `docs/guide.md` for converting a z-buffer).
    #[arg(long, value_name = "D.npy")]
    pub(crate) depth_in: Option<PathBuf>,
    /// Override the image size, e.g. 1024x768 (at most 32768 per side).
    #[arg(long, value_parser = parse_size)]
    pub(crate) size: Option<(u32, u32)>,
    /// Override the scene's field.
    #[arg(long, value_parser = crate::cli::parse_field)]
    pub(crate) field: Option<String>,
    /// The view: iso (three-quarter, the default), +x, -x, +y, -y, +z, -z (the direction
    /// the camera looks in). With --scene, it replaces the scene camera's direction and up,
    /// keeping its target and distance.
    #[arg(long, value_parser = View::parse, conflicts_with_all = ["eye", "up"], allow_hyphen_values = true)]
    pub(crate) view: Option<View>,
    /// Colour map: a preset name ("Viridis (matplotlib)", "Cool to Warm", …) or a ParaView
    /// colour-map .json; replaces the scene's colours (its opacities are kept).
    #[arg(long, value_parser = crate::cli::parse_colormap)]
    pub(crate) colormap: Option<String>,
    /// For files with several time steps: the step to render (0-based position; default
    /// the last).
    #[arg(long, value_name = "N", conflicts_with = "steps")]
    pub(crate) time_step: Option<usize>,
    /// For a series: the steps to render, START:STOP[:STRIDE] (0-based, STOP excluded) or
    /// one step N; default all.
    #[arg(long, value_parser = parse_steps)]
    pub(crate) steps: Option<StepRange>,
    /// Worker threads, 1 to 1024 (default: all cores).
    #[arg(long, value_parser = crate::cli::parse_threads)]
    pub(crate) threads: Option<usize>,
    /// Print traversal statistics (rays, crossings, degenerate cases resolved, lost rays);
    /// for a series, the time per step.
    #[arg(long)]
    pub(crate) stats: bool,
    /// No progress bar or warnings.
    #[arg(short, long)]
    pub(crate) quiet: bool,
    /// Merge mesh vertices closer than EPS (world units) on load (duplicated vertices leave
    /// cracks that rays cross as boundaries).
    #[arg(long, value_name = "EPS")]
    pub(crate) weld: Option<f64>,
    /// Replace outputs even when they are read-only files.
    #[arg(long)]
    pub(crate) force: bool,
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
    pub(crate) spp: Option<u32>,
    /// With --spp (or the scene's "samples_per_pixel"): box (the rays over the pixel, equal
    /// weights) or tent (over the pixel and half its neighbours, weighted towards the
    /// centre: smoother edges); replaces the scene's "pixel_filter".
    #[arg(long, value_name = "box|tent", value_parser = parse_filter)]
    pub(crate) pixel_filter: Option<tetcast::camera::PixelFilter>,
    /// Write .png outputs with 16 bits per channel (straight RGBA over the background).
    #[arg(long)]
    pub(crate) png16: bool,
    /// With an .exr output: also store the depth (channel "Z": the ray distance, or the
    /// view-space depth with --depth-view-z) and the mode's values (channel "values") in it.
    #[arg(long)]
    pub(crate) exr_channels: bool,
    /// Draw a colour legend (scalar bar) of the transfer function, titled TITLE (default:
    /// the scene's legend title, else the field's name); at the scene's legend position,
    /// else at the right.
    #[arg(long, value_name = "TITLE", num_args = 0..=1, default_missing_value = "")]
    pub(crate) legend: Option<String>,
    /// Draw the data's bounding box (12 lines, hidden where the volume in front is opaque).
    #[arg(long)]
    pub(crate) outline: bool,
    /// Draw an axes triad (X red, Y green, Z blue) in a corner.
    #[arg(long)]
    pub(crate) axes: bool,
    /// A clip plane keeping the side `(p − origin)·normal ≥ 0`: OX,OY,OZ,NX,NY,NZ (origin,
    /// then normal); repeatable (up to 6 with the scene's), added to the scene's planes.
    #[arg(long, value_name = "OX,OY,OZ,NX,NY,NZ", value_parser = parse_clip, allow_hyphen_values = true)]
    pub(crate) clip: Vec<tetcast::scene::ClipPlane>,
    /// A crop box keeping `min ≤ p ≤ max`: X0,Y0,Z0,X1,Y1,Z1 (replaces the scene's).
    #[arg(long, value_name = "X0,Y0,Z0,X1,Y1,Z1", value_parser = parse_crop, allow_hyphen_values = true)]
    pub(crate) crop: Option<tetcast::scene::CropBox>,
    /// Draw the cut face of the clip planes and crop box in the transfer function's colour.
    #[arg(long)]
    pub(crate) cap: bool,
    /// A title at the top of the image; for a series `{time}` (or `{time:.3}`) and `{step}`
    /// are replaced by each step's time and position, for --orbit `{frame}` by the frame's.
    #[arg(long, value_name = "TEXT")]
    pub(crate) title: Option<String>,
    #[command(flatten)]
    pub(crate) scene_flags: crate::cli::scene_flags::SceneFlags,
    #[command(flatten)]
    pub(crate) camera: CameraArgs,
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
