//! `tetcast render MESH --scene SCENE.json -o OUT.png [--raw OUT.npy]`

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Mutex;

use clap::Args;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Mesh file (.vtu, .vtk, TetGen .node/.ele), or a regular grid (.vti, .nrrd, .nhdr,
    /// .vtk STRUCTURED_POINTS) rendered by the grid marcher.
    mesh: PathBuf,
    /// Scene JSON (camera, field, transfer function, …).
    #[arg(long)]
    scene: PathBuf,
    /// Output PNG (composited over the scene's background).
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
    /// Override the image size, e.g. 1024x768.
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Override the scene's field.
    #[arg(long)]
    field: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print traversal statistics (rays, crossings, degenerate cases resolved, lost rays).
    #[arg(long)]
    stats: bool,
    /// No progress bar or warnings.
    #[arg(short, long)]
    quiet: bool,
    /// Merge mesh vertices closer than EPS (world units) on load (duplicated vertices leave
    /// cracks that rays cross as boundaries).
    #[arg(long, value_name = "EPS")]
    weld: Option<f64>,
}

pub(crate) fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (a, b) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}': expected WIDTHxHEIGHT, e.g. 512x512"))?;
    let w: u32 = a
        .trim()
        .parse()
        .map_err(|_| format!("'{a}' is not a width"))?;
    let h: u32 = b
        .trim()
        .parse()
        .map_err(|_| format!("'{b}' is not a height"))?;
    if w == 0 || h == 0 {
        return Err("width and height must be at least 1".into());
    }
    Ok((w, h))
}

pub fn run(a: RenderArgs) -> tetcast::Result<()> {
    if let Some(t) = a.threads {
        // Only fails if a global pool exists already; then the existing one is used.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(t.max(1))
            .build_global();
    }
    let mut scene = Scene::from_file(&a.scene)?;
    if let Some((w, h)) = a.size {
        let c = scene.camera;
        scene.camera =
            tetcast::camera::Camera::new(c.eye, c.eye + c.forward, c.up, c.projection, w, h)?;
    }
    if let Some(f) = a.field {
        scene.field = f;
    }
    let t0 = std::time::Instant::now();
    // Regular grids (.vti, .nrrd, .nhdr, .vtk STRUCTURED_POINTS) go through the grid marcher.
    let grid = if tetcast::grid::is_grid_path(&a.mesh) {
        Some(tetcast::grid::load_volume(
            &a.mesh,
            &scene.field,
            scene.component,
        )?)
    } else {
        None
    };
    let mesh = match grid {
        Some(_) => None,
        // Morton order for the walk's memory locality (images are unchanged).
        None => Some(super::load_mesh_reordered(&a.mesh, a.weld, a.quiet)?),
    };
    let load_s = t0.elapsed().as_secs_f64();
    if !a.quiet {
        for w in mesh.iter().flat_map(|m| m.report().warnings()) {
            errln!("tetcast: warning: {}: {w}", a.mesh.display());
        }
    }
    let show_bar = !a.quiet && std::io::stderr().is_terminal();
    let bar = Mutex::new(None::<indicatif::ProgressBar>);
    let progress = |done: u64, total: u64| {
        if let Ok(mut b) = bar.lock() {
            let pb = b.get_or_insert_with(|| {
                let pb = indicatif::ProgressBar::new(total);
                pb.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{bar:40} {pos}/{len} tiles {elapsed}/{duration}",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                pb
            });
            pb.set_position(done);
        }
    };
    if a.values.is_some() && scene.mode == tetcast::scene::Mode::Dvr {
        return Err(tetcast::Error::Scene {
            path: Some(a.scene.clone()),
            location: tetcast::Location::JsonPath("mode".into()),
            message: "--values needs mode mip, average, xray or iso (for DVR use --depth)".into(),
        });
    }
    let opts = RenderOptions {
        progress: if show_bar { Some(&progress) } else { None },
        cancel: None,
        depth: a.depth.is_some(),
    };
    let out = match (&grid, &mesh) {
        (Some(v), _) => tetcast::grid::render_volume(v, &scene, &opts, true)?,
        (None, Some(m)) => render(m, &scene, &opts).map_err(|e| match e {
            // A field the mesh lacks (or of the wrong kind) is the scene's `field` key.
            tetcast::Error::Field(msg) => tetcast::Error::Scene {
                path: Some(a.scene.clone()),
                location: tetcast::Location::JsonPath("field".into()),
                message: format!("{}: {msg}", a.mesh.display()),
            },
            other => other,
        })?,
        (None, None) => return Err(tetcast::Error::Unsupported("nothing to render".into())),
    };
    if let Ok(mut b) = bar.lock() {
        if let Some(pb) = b.take() {
            pb.finish_and_clear();
        }
    }
    out.image.write_png(&a.output, scene.background)?;
    if let Some(raw) = &a.raw {
        out.image.write_npy(raw)?;
    }
    let shape = [scene.height() as usize, scene.width() as usize];
    if let (Some(p), Some(v)) = (&a.values, &out.values) {
        tetcast::image::write_npy_f32(p, &shape, v)?;
    }
    if let (Some(p), Some(d)) = (&a.depth, &out.depth) {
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
        tetcast::image::write_npy_f32(p, &shape, &d)?;
    }
    if a.stats {
        let s = &out.stats;
        outln!(
            "load {:.3} s, render {:.3} s, {} rays ({} hit), {} crossings, {} passes ({} re-entries), {} boundary faces tested, {} degenerate cases resolved, {} lost rays",
            load_s, out.seconds, s.rays, s.rays_hit, s.crossings, s.passes, s.reentries, s.faces_tested, s.degenerate_resolved, s.lost_rays
        );
    }
    Ok(())
}
