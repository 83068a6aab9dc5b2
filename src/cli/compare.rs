//! `tetcast compare MESH --scene S (--grid N | --spacing h | --sweep[=N,N,…]) [--step Δ]
//! [-o diff.png] [--tol T] [--size WxH]`: the tet path against resample-and-march.
//!
//! Both renders use the same scene (camera, transfer function, optical model, mode), with
//! early ray termination turned off on both so that the difference measured is the
//! discretisation's. The tet path integrates exactly; the grid path resamples the scene's
//! field onto a grid over the mesh's bounds and marches it (step Δ: `--step`, else the
//! scene's `step`, else half the smallest spacing; in a sweep always half the spacing).

use std::path::{Path, PathBuf};

use clap::Args;
use tetcast::grid::compare::{diff_images, false_colour, observed_order, ImageDiff};
use tetcast::grid::{resample_field, ResampleOptions, ResampleReport, Resolution, Volume};
use tetcast::image::ImageFormat;
use tetcast::io::output::{OutputId, Outputs};
use tetcast::render::{render, RenderOptions, RenderOutput};
use tetcast::scene::Scene;
use tetcast::{Error, Mesh, Result};

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Mesh file (.vtu, .vtk, TetGen .node/.ele, .msh).
    mesh: PathBuf,
    /// Scene JSON (camera, field, transfer function, …).
    #[arg(long)]
    scene: PathBuf,
    /// Grid points along the longest side of the mesh's bounds (others proportional).
    #[arg(long, conflicts_with_all = ["spacing", "sweep"])]
    grid: Option<usize>,
    /// Grid spacing h in world units (each side gets round(L/h) + 1 points).
    #[arg(long, conflicts_with = "sweep")]
    spacing: Option<f64>,
    /// Run a series of resolutions (points along the longest side; step = half the spacing)
    /// and print a markdown table with the observed convergence orders.
    #[arg(long, num_args = 0..=1, default_missing_value = "32,64,128,256", value_delimiter = ',')]
    sweep: Option<Vec<usize>>,
    /// Marching step Δ (world units).
    #[arg(long, conflicts_with = "sweep")]
    step: Option<f64>,
    /// Difference image (false colour); the two renders go to `<stem>_tet.png` and
    /// `<stem>_grid.png` beside it (in a sweep `<stem>_grid_N<n>.png` and `<stem>_N<n>.png`).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Threshold for the fraction of pixels that differ (per channel, premultiplied RGBA).
    #[arg(long, default_value_t = 1.0 / 255.0)]
    tol: f64,
    /// Override the image size, e.g. 256x256.
    #[arg(long, value_parser = super::render::parse_size)]
    size: Option<(u32, u32)>,
    /// Override the scene's field.
    #[arg(long, value_parser = super::parse_field)]
    field: Option<String>,
    /// Also write the resampled grid as VTK XML ImageData (.vti) for ParaView.
    #[arg(long, conflicts_with = "sweep")]
    vti: Option<PathBuf>,
    /// Turn empty-space skipping off (same image; for timing).
    #[arg(long)]
    no_skip: bool,
    /// Worker threads, 1 to 1024 (default: all cores).
    #[arg(long, value_parser = super::parse_threads)]
    threads: Option<usize>,
    /// Replace outputs even when they are read-only files.
    #[arg(long)]
    force: bool,
}

/// One grid-path run.
struct Row {
    vol: Volume,
    rep: ResampleReport,
    step: f64,
    out: RenderOutput,
    diff: ImageDiff,
}

fn sibling(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map_or_else(|| "compare".into(), |s| s.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}{suffix}.png"))
}

fn run_grid(
    mesh: &Mesh,
    scene: &Scene,
    tet: &RenderOutput,
    res: Resolution,
    step: Option<f64>,
    tol: f64,
    skip: bool,
) -> Result<Row> {
    let (vol, rep) = resample_field(
        mesh,
        &scene.field,
        scene.component,
        &ResampleOptions::new(res),
    )?;
    let mut sc = scene.clone();
    if step.is_some() {
        sc.step = step;
    }
    let step = sc
        .step
        .unwrap_or_else(|| tetcast::grid::march::default_step(&vol));
    let skipping = if skip {
        tetcast::render::Skipping::On
    } else {
        tetcast::render::Skipping::Off
    };
    let opts = RenderOptions {
        skipping,
        ..Default::default()
    };
    let out = tetcast::render::render(&vol, &sc, &opts)?;
    let diff = diff_images(&tet.image, &out.image, tol)?;
    Ok(Row {
        vol,
        rep,
        step,
        out,
        diff,
    })
}

fn fmt_dims(v: &Volume) -> String {
    let d = v.geometry().dims();
    format!("{}x{}x{}", d[0], d[1], d[2])
}

/// The files `compare` writes, planned before any work (see [`tetcast::io::output`]).
struct Planned {
    outs: Outputs,
    tet: Option<OutputId>,
    grid: Option<OutputId>,
    diff: Option<OutputId>,
    vti: Option<OutputId>,
    /// Per sweep resolution: (grid image, difference image).
    sweep: Vec<(OutputId, OutputId)>,
}

fn plan(a: &CompareArgs, sweep: &[usize]) -> Result<Planned> {
    let mut outs = Outputs::new(a.force);
    for p in tetcast::io::input_files(&a.mesh) {
        outs.input(&p);
    }
    outs.input(&a.scene);
    let mut p = Planned {
        tet: None,
        grid: None,
        diff: None,
        vti: None,
        sweep: Vec::new(),
        outs,
    };
    if let Some(o) = &a.output {
        tetcast::image::ImageFormat::from_path(o)?;
        p.tet = Some(p.outs.add_implied(&sibling(o, "_tet"))?);
        if sweep.is_empty() {
            p.grid = Some(p.outs.add_implied(&sibling(o, "_grid"))?);
            p.diff = Some(p.outs.add(o)?);
        }
        for n in sweep {
            let g = p.outs.add_implied(&sibling(o, &format!("_grid_N{n}")))?;
            let d = p.outs.add_implied(&sibling(o, &format!("_N{n}")))?;
            p.sweep.push((g, d));
        }
    }
    if let Some(v) = &a.vti {
        p.vti = Some(p.outs.add(v)?);
    }
    Ok(p)
}

pub fn run(a: CompareArgs) -> Result<()> {
    super::use_threads(a.threads);
    let mut scene = super::render::load_scene(&a.scene, a.size, a.field.clone())?;
    scene.early_termination = 1.0;
    if !(a.tol >= 0.0 && a.tol.is_finite()) {
        return Err(Error::Unsupported(format!(
            "--tol {}: must be a non-negative number",
            a.tol
        )));
    }
    if let Some(s) = a.step {
        if !(s > 0.0 && s.is_finite()) {
            return Err(Error::Unsupported(format!(
                "--step {s}: must be a positive number"
            )));
        }
    }
    // Check the resolution before the (slow) renders.
    let res = match (a.grid, a.spacing, &a.sweep) {
        (_, _, Some(list)) => {
            if list.is_empty() || list.iter().any(|&n| n < 2) {
                return Err(Error::Unsupported(
                    "--sweep: resolutions must be integers >= 2".into(),
                ));
            }
            None
        }
        (Some(n), None, None) => Some(Resolution::Longest(n)),
        (None, Some(hs), None) => Some(Resolution::Spacing(hs)),
        _ => {
            return Err(Error::Unsupported(
                "compare needs one of --grid N, --spacing h or --sweep".into(),
            ))
        }
    };
    let mut planned = plan(&a, a.sweep.as_deref().unwrap_or(&[]))?;
    let mesh = tetcast::io::load_mesh(&a.mesh, &Default::default())?;
    if let Some(r) = res {
        let (lo, hi) = mesh.bounds();
        tetcast::grid::resample::grid_for_box(lo, hi, r)?;
    }
    let tet = render(&mesh, &scene, &RenderOptions::default())?;
    let skip = !a.no_skip;
    let (w, h) = (scene.width(), scene.height());
    outln!("mesh {}: {} tets; image {w}x{h}; tet path {:.3} s (exact integral, early termination off on both paths)", a.mesh.display(), mesh.num_tets(), tet.seconds);
    let Some(res) = res else {
        let list = a.sweep.clone().unwrap_or_default();
        sweep(&a, &mut planned, &mesh, &scene, &tet, &list, skip)?;
        return planned.outs.commit();
    };
    let row = run_grid(&mesh, &scene, &tet, res, a.step, a.tol, skip)?;
    let r = &row.rep;
    outln!(
        "grid {} (spacing {:.5}), step {:.5}; resampled {} points ({} inside) in {:.3} s = {:.3e} points/s; grid path {:.3} s",
        fmt_dims(&row.vol), row.vol.geometry().spacing().max_element(), row.step, r.points, r.inside, r.seconds, r.points_per_second, row.out.seconds
    );
    print!("{}", row.diff.table());
    let o = &mut planned.outs;
    if let Some(id) = planned.vti {
        o.write(
            id,
            &tetcast::io::vti::to_vti_bytes(
                &row.vol,
                &tetcast::io::vtu::VtuWriteOptions::new(tetcast::io::vtu::VtuEncoding::Binary {
                    zlib: true,
                }),
            ),
        )?;
    }
    if let (Some(t), Some(g), Some(d), Some(path)) =
        (planned.tet, planned.grid, planned.diff, &a.output)
    {
        o.write(t, &tet.image.encode(ImageFormat::Png, scene.background)?)?;
        o.write(
            g,
            &row.out.image.encode(ImageFormat::Png, scene.background)?,
        )?;
        let scale = row.diff.max_abs[4].max(row.diff.tol).max(1e-12);
        let fmt = ImageFormat::from_path(path)?;
        o.write(
            d,
            &false_colour(&tet.image, &row.out.image, scale).encode(fmt, [0.0, 0.0, 0.0, 1.0])?,
        )?;
        outln!(
            "difference image {} (black 0 .. white {scale:.3e}, largest channel difference per pixel)",
            tetcast::text::show_path(path)
        );
    }
    planned.outs.commit()
}

fn sweep(
    a: &CompareArgs,
    planned: &mut Planned,
    mesh: &Mesh,
    scene: &Scene,
    tet: &RenderOutput,
    list: &[usize],
    skip: bool,
) -> Result<()> {
    if let Some(t) = planned.tet {
        planned
            .outs
            .write(t, &tet.image.encode(ImageFormat::Png, scene.background)?)?;
    }
    outln!();
    outln!("| N | grid | h | Δ | max abs | RMSE | mean abs | PSNR dB | px > tol | order max | order RMSE | order mean | resample s | points/s | march s |");
    outln!("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut prev: Option<(f64, ImageDiff)> = None;
    for (i, &n) in list.iter().enumerate() {
        let mut sc = scene.clone();
        sc.step = None; // half the spacing
        let row = run_grid(mesh, &sc, tet, Resolution::Longest(n), None, a.tol, skip)?;
        let h = row.vol.geometry().spacing().max_element();
        let d = &row.diff;
        let ord = |f: fn(&ImageDiff) -> f64| {
            prev.as_ref().map_or("—".to_string(), |(hp, dp)| {
                format!("{:.2}", observed_order(*hp, f(dp), h, f(d)))
            })
        };
        outln!(
            "| {n} | {} | {h:.4} | {:.4} | {:.3e} | {:.3e} | {:.3e} | {:.1} | {:.2}% | {} | {} | {} | {:.2} | {:.2e} | {:.2} |",
            fmt_dims(&row.vol), row.step, d.max_abs[4], d.rmse[4], d.mean_abs[4], d.psnr[4], 100.0 * d.frac_above[4],
            ord(|x| x.max_abs[4]), ord(|x| x.rmse[4]), ord(|x| x.mean_abs[4]),
            row.rep.seconds, row.rep.points_per_second, row.out.seconds
        );
        if let Some(&(g, dd)) = planned.sweep.get(i) {
            let o = &mut planned.outs;
            o.write(
                g,
                &row.out.image.encode(ImageFormat::Png, scene.background)?,
            )?;
            let scale = d.max_abs[4].max(d.tol).max(1e-12);
            o.write(
                dd,
                &false_colour(&tet.image, &row.out.image, scale)
                    .encode(ImageFormat::Png, [0.0, 0.0, 0.0, 1.0])?,
            )?;
        }
        prev = Some((h, row.diff));
    }
    outln!();
    outln!("errors over all four premultiplied RGBA channels in [0, 1]; order = log(e1/e2) / log(h1/h2) between successive rows (log2 of the error ratio per halving of h)");
    Ok(())
}
