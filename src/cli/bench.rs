//! `tetcast bench MESH --scene S [--frames N] [--threads T] [--json]`: setup times, median
//! frame time with the camera orbiting 0.5° per frame, rays/s, crossings, ns per crossing
//! per thread, bytes per tet, peak RSS. `MESH` may be `gen:N` for a generated jittered,
//! shuffled grid of about N tets (no file needed).

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use glam::{DQuat, DVec3};
use rayon::prelude::*;
use tetcast::camera::Camera;
use tetcast::integrate::homogeneous::{HomogeneityCount, HomogeneityTotals};
use tetcast::integrate::Counter;
use tetcast::render::{render, scene_scalars, RenderOptions};
use tetcast::traverse::{TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Mesh file, or `gen:N` for a generated jittered grid of about N tets.
    mesh: String,
    /// Scene JSON.
    #[arg(long)]
    scene: PathBuf,
    /// Timed frames (after one warm-up frame).
    #[arg(long, default_value_t = 5)]
    frames: usize,
    /// Worker threads, 1 to 1024 (default: all cores).
    #[arg(long, value_parser = super::parse_threads)]
    threads: Option<usize>,
    /// Override the image size, e.g. 1024x1024.
    #[arg(long, value_parser = super::render::parse_size)]
    size: Option<(u32, u32)>,
    /// Measure the walk alone (a trivial integrator that only counts segments).
    #[arg(long)]
    walk_only: bool,
    /// Walk the rays one by one (the reference walk) instead of together in SIMD lanes.
    #[arg(long)]
    scalar_walk: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Keep the file's storage order (default: Morton-reorder points and tets at setup).
    #[arg(long)]
    no_reorder: bool,
    /// Plain per-ray entry search (no per-frame eye location or tile binning of boundary
    /// faces), to measure what those save.
    #[arg(long)]
    plain: bool,
    /// Adaptive image sampling with tolerance TOL (default 0.01; replaces the scene's
    /// "sampling"); `rays` then counts the rays traced, `pixels` the image's pixels.
    #[arg(long, value_name = "TOL", num_args = 0..=1, default_missing_value = "0.01", value_parser = super::render::parse_tolerance)]
    adaptive: Option<f64>,
    /// The adaptive sampler's cost savings to use: `all` (default), `none`, or a
    /// comma-separated list of them (`leaf`: the last level's samples not inserted; `lanes`:
    /// each chunk of a round's rays traced together in SIMD lanes), to
    /// measure what each saves.
    #[arg(long, value_name = "LIST", default_value = "all", value_parser = parse_levers)]
    sampler_levers: tetcast::render::SamplerLevers,
    /// Which processor renders (replaces the scene's "backend"): cpu, gpu (the GPU backend;
    /// `ns_per_crossing` is then of the whole device, and the first, untimed frame uploads
    /// the mesh), auto.
    #[arg(long, value_enum)]
    backend: Option<super::scene_flags::BackendFlag>,
}

/// The GPU adapter's name when the bench runs on the GPU (`None` on the CPU); the error of
/// a build without the GPU backend or of a machine without an adapter.
fn gpu_adapter(on_gpu: bool) -> tetcast::Result<Option<String>> {
    if !on_gpu {
        return Ok(None);
    }
    #[cfg(feature = "gpu")]
    {
        let d = tetcast::render::gpu::device()?;
        let i = d.info();
        Ok(Some(format!(
            "{} ({}, {}, {})",
            i.name, i.backend, i.device_type, i.driver
        )))
    }
    #[cfg(not(feature = "gpu"))]
    {
        Err(tetcast::Error::scene(
            "backend",
            "this build of tetcast has no GPU backend: build it with `--features gpu`",
        ))
    }
}

/// `--sampler-levers`: `all`, `none`, or a comma-separated list of savings (`leaf`, `lanes`).
fn parse_levers(s: &str) -> std::result::Result<tetcast::render::SamplerLevers, String> {
    use tetcast::render::SamplerLevers;
    match s {
        "all" => return Ok(SamplerLevers::ALL),
        "none" => return Ok(SamplerLevers::NONE),
        _ => {}
    }
    let mut l = SamplerLevers::NONE;
    for w in s.split(',') {
        match w.trim() {
            "leaf" => l.leaf_last_level = true,
            "lanes" => l.lanes = true,
            other => {
                return Err(format!(
                    "unknown sampler lever '{}' (expected all, none, leaf or lanes)",
                    tetcast::text::short(other)
                ))
            }
        }
    }
    Ok(l)
}

fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The difference of an image from the full render's: per pixel the largest channel
/// difference, its mean, 99.9th percentile and maximum.
struct ErrorStats {
    mean: f64,
    p999: f64,
    max: f64,
    /// Seconds of the full render.
    full_s: f64,
}

impl ErrorStats {
    fn of(a: &tetcast::image::Image, full: &tetcast::image::Image, full_s: f64) -> ErrorStats {
        let mut d: Vec<f32> = a
            .pixels
            .iter()
            .zip(&full.pixels)
            .map(|(x, y)| (0..4).map(|k| (x[k] - y[k]).abs()).fold(0.0, f32::max))
            .collect();
        let mean = d.iter().map(|&x| x as f64).sum::<f64>() / d.len().max(1) as f64;
        d.sort_by(f32::total_cmp);
        let at = |q: f64| {
            d.get(((d.len().max(1) - 1) as f64 * q) as usize)
                .map_or(0.0, |&x| x as f64)
        };
        ErrorStats {
            mean,
            p999: at(0.999),
            max: at(1.0),
            full_s,
        }
    }
}

/// The camera orbited by `deg` degrees about the up axis through the target.
fn orbit(c: &Camera, target_dist: f64, deg: f64) -> tetcast::Result<Camera> {
    let target = c.eye() + c.forward() * target_dist;
    let q = DQuat::from_axis_angle(c.up(), deg.to_radians());
    let eye = target + q * (c.eye() - target);
    Camera::new(eye, target, c.up(), c.projection(), c.width(), c.height())
}

/// The separate, untimed counting pass of exact front-to-back DVR: every pixel centre's ray of
/// `scene`'s camera through `tracer`, its pieces counted as the exact integrator with `tf` and
/// the scene's early termination would composite them (no clipping, context or depth).
fn count_homogeneity(
    tracer: &Tracer,
    scene: &tetcast::scene::Scene,
    tf: &tetcast::transfer::TransferFunction,
) -> HomogeneityTotals {
    let (w, h) = (scene.width(), scene.height());
    let proto = HomogeneityCount::new(tf, scene.early_termination);
    (0..h)
        .into_par_iter()
        .map(|row| {
            let mut st = TraceStats::default();
            let mut sc = TraceScratch::default();
            let rays: Vec<_> = (0..w).map(|c| scene.camera.ray(row, c)).collect();
            let mut k = vec![proto.clone(); rays.len()];
            tracer.trace_batch(&rays, &mut k, &mut sc, &mut st);
            let mut out = HomogeneityTotals::default();
            for c in &k {
                out.add(&c.totals);
            }
            out
        })
        .reduce(HomogeneityTotals::default, |mut x, y| {
            x.add(&y);
            x
        })
}

pub fn run(a: BenchArgs) -> tetcast::Result<()> {
    super::use_threads(a.threads);
    let threads = rayon::current_num_threads();
    let mut scene = super::render::load_scene(&a.scene, a.size, None)?;
    super::render::sampling_override(&mut scene, a.adaptive, false);
    if let Some(b) = a.backend {
        scene.backend = b.backend();
    }
    let on_gpu = scene.backend == tetcast::scene::Backend::Gpu;
    let adapter = gpu_adapter(on_gpu)?;
    let t0 = Instant::now();
    let raw = match a.mesh.strip_prefix("gen:") {
        Some(n) => {
            let n: usize = n.parse().map_err(|_| {
                tetcast::Error::Unsupported(format!(
                    "'{}': expected gen:N with N a number of tets",
                    tetcast::text::short(&a.mesh)
                ))
            })?;
            tetcast::mesh::generate::jittered_grid(&tetcast::mesh::generate::GridSpec::with_tets(
                n,
            ))?
        }
        None => tetcast::io::read_mesh(std::path::Path::new(&a.mesh))?,
    };
    let read_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let mesh = if a.no_reorder {
        Mesh::from_raw(raw)?
    } else {
        Mesh::from_raw_reordered(raw)?.0
    };
    // The boundary BVH is built on first use; build it here so setup includes it.
    let bvh = tetcast::traverse::bvh::BoundaryBvh::of(&mesh);
    let build_s = t1.elapsed().as_secs_f64();
    let bvh_s = bvh.build_s + mesh.report().convexity_s;
    let r = mesh.report().clone();
    let reorder_s = r.reorder_s;
    let selected = scene_scalars(&mesh, &scene)?;
    let values = &selected.values;
    let scalars = selected.scalars();
    let tracer = Tracer::new(&mesh, scalars)?;
    let (lo, hi) = mesh.bounds();
    let centre = (lo + hi) * 0.5;
    let dist = (centre - scene.camera.eye())
        .dot(scene.camera.forward())
        .max(1e-9);
    let ropts = RenderOptions::default();
    let render = |t: &Tracer, s: &tetcast::scene::Scene, o: &RenderOptions| {
        tetcast::render::with_sampler_levers(a.sampler_levers, || render(t, s, o))
    };
    let mut times = Vec::new();
    let mut prepare = Vec::new();
    let mut stats = TraceStats::default();
    // Adaptive sampling: per frame, where the time went.
    let mut sampler: Vec<tetcast::render::SamplerTimes> = Vec::new();
    for f in 0..=a.frames {
        let mut s = scene.clone();
        s.camera = orbit(&scene.camera, dist, 0.5 * f as f64)?;
        let t = Instant::now();
        // Per-frame preparation (eye location, tile binning) is part of the frame time (the
        // camera moves every frame: never from the mesh's cache).
        let frame_tr = if a.plain {
            tracer.clone()
        } else {
            tetcast::render::frame_tracer(&mesh, scalars, &s.camera)?
        }
        .with_lanes(!a.scalar_walk);
        if f > 0 {
            prepare.push(t.elapsed().as_secs_f64());
        }
        let tracer = &frame_tr;
        let st = if a.walk_only {
            let (w, h) = (s.width(), s.height());
            (0..h)
                .into_par_iter()
                .map(|row| {
                    let mut st = TraceStats::default();
                    let mut sc = TraceScratch::default();
                    let rays: Vec<_> = (0..w).map(|c| s.camera.ray(row, c)).collect();
                    let mut k = vec![Counter::default(); rays.len()];
                    tracer.trace_batch(&rays, &mut k, &mut sc, &mut st);
                    st
                })
                .reduce(TraceStats::default, |mut x, y| {
                    x.merge(&y);
                    x
                })
        } else {
            let out = render(tracer, &s, &ropts)?;
            if f > 0 {
                sampler.extend(out.sampler);
            }
            out.stats
        };
        let dt = t.elapsed().as_secs_f64();
        if f > 0 {
            times.push(dt);
            stats.merge(&st);
        }
    }
    times.sort_by(f64::total_cmp);
    prepare.sort_by(f64::total_cmp);
    let prepare_s = prepare.get(prepare.len() / 2).copied().unwrap_or(f64::NAN);
    let frame_s = if times.is_empty() {
        f64::NAN
    } else {
        times[times.len() / 2]
    };
    let frames = a.frames.max(1) as f64;
    let pixels = scene.width() as u64 * scene.height() as u64;
    let rays = if a.walk_only {
        pixels as f64
    } else {
        stats.rays as f64 / frames
    };
    let crossings = stats.crossings as f64 / frames;
    // Per CPU thread; on the GPU of the whole device.
    let workers = if on_gpu { 1.0 } else { threads as f64 };
    let ns_per_crossing = frame_s * workers * 1e9 / crossings.max(1.0);
    let n = mesh.num_tets() as f64;
    let walk_bytes = mesh.points().len() * 24 + mesh.num_tets() * 32 + values.len() * 8;
    let bvh_bytes = bvh.bytes();
    let bytes_per_tet = (walk_bytes + bvh_bytes) as f64 / n;
    let rss = peak_rss_bytes().unwrap_or(0);
    // Adaptive sampling: its error against the full render of the first frame's camera.
    let err = match (a.walk_only, scene.sampling) {
        (false, tetcast::scene::Sampling::Adaptive(_)) => {
            let tr = tetcast::render::frame_tracer(&mesh, scalars, &scene.camera)?;
            let ad = render(&tr, &scene, &ropts)?;
            let mut full = scene.clone();
            full.sampling = tetcast::scene::Sampling::Full;
            let t = Instant::now();
            let f = render(&tr, &full, &RenderOptions::default())?;
            Some(ErrorStats::of(
                &ad.image,
                &f.image,
                t.elapsed().as_secs_f64(),
            ))
        }
        _ => None,
    };
    // The pre-integration table (built per frame inside the frame time too): its build
    // time alone, median of 5, and its size.
    let preint = match scene.compositing() {
        tetcast::integrate::Compositing::DvrPreintegrated { resolution, .. } => {
            let mut t = Vec::new();
            let mut bytes = 0;
            for _ in 0..5 {
                let t0 = Instant::now();
                let table = tetcast::integrate::PreintTable::build(
                    &scene.transfer_function,
                    resolution,
                    "preintegration",
                )?;
                t.push(t0.elapsed().as_secs_f64());
                bytes = table.bytes();
            }
            t.sort_by(f64::total_cmp);
            Some((t[2], bytes))
        }
        _ => None,
    };
    // Self-shadowing by the vertex method: the vertex transmittances' build (in the first,
    // untimed frame; the timed frames reuse them), its time, rays and lost rays (of the
    // first directional light with shading).
    // With shading, the first directional light's set.
    let light = scene.shadows.as_ref().and_then(|sh| {
        sh.direction.or_else(|| {
            scene
                .shading
                .as_ref()?
                .lights
                .iter()
                .find_map(|l| match *l {
                    tetcast::integrate::shading::Light::Directional { direction, .. } => {
                        Some(direction)
                    }
                    tetcast::integrate::shading::Light::Headlight { .. } => None,
                })
        })
    });
    let shadow_json = match (&scene.shadows, light, a.walk_only) {
        // Only DVR draws the volume and uses the vertex sets (the iso mode's shadows are
        // walks per hit).
        (Some(sh), Some(direction), false)
            if sh.method == tetcast::integrate::shadow::ShadowMethod::Vertex
                && scene.mode == tetcast::scene::Mode::Dvr =>
        {
            let range = mesh
                .field(&scene.field)
                .ok()
                .and_then(|f| f.range(scene.component));
            let fitted = scene.fitted(range)?;
            let vt = tetcast::render::shadows::vertex_transmittance(
                &tracer,
                &fitted.transfer_function,
                direction,
                &fitted.clipping,
            )?;
            format!(
                ",\"shadow_build_s\":{:.6},\"shadow_rays\":{},\"shadow_lost_rays\":{}",
                vt.seconds, vt.stats.rays, vt.stats.lost_rays
            )
        }
        _ => String::new(),
    };
    // Homogeneous pieces of exact front-to-back DVR: a separate, untimed pass with the first
    // frame's camera.
    let homog = match (scene.compositing(), a.walk_only || on_gpu, &scene.shadows) {
        (tetcast::integrate::Compositing::Dvr { .. }, false, None) => {
            let range = mesh
                .field(&scene.field)
                .ok()
                .and_then(|f| f.range(scene.component));
            let fitted = scene.fitted(range)?;
            let tr = tetcast::render::frame_tracer(&mesh, scalars, &scene.camera)?
                .with_lanes(!a.scalar_walk);
            Some(count_homogeneity(&tr, &scene, &fitted.transfer_function))
        }
        _ => None,
    };
    let share = |n: u64, of: u64| n as f64 / of.max(1) as f64;
    let homog_json = homog.as_ref().map_or(String::new(), |h| {
        format!(
            ",\"homogeneous_share\":{:.6},\"continuing_share\":{:.6},\"homogeneous_runs\":{},\"integrated_pieces\":{}",
            share(h.homogeneous, h.pieces),
            share(h.continuing, h.pieces),
            h.runs,
            h.pieces
        )
    });
    let preint_json = preint.map_or(String::new(), |(s, b)| {
        format!(",\"preint_build_s\":{s:.6},\"preint_bytes\":{b}")
    });
    let err_json = err.as_ref().map_or(String::new(), |e| {
        format!(
            ",\"err_mean\":{:.3e},\"err_p999\":{:.3e},\"err_max\":{:.3e},\"full_frame_s\":{:.6}",
            e.mean, e.p999, e.max, e.full_s
        )
    });
    // The sampler's times: the frames' means.
    let sampler_json = if sampler.is_empty() {
        String::new()
    } else {
        let k = sampler.len() as f64;
        let mean =
            |f: fn(&tetcast::render::SamplerTimes) -> f64| sampler.iter().map(f).sum::<f64>() / k;
        format!(
            ",\"sampler_trace_s\":{:.6},\"sampler_triangulate_s\":{:.6},\"sampler_serial_s\":{:.6},\"sampler_fill_s\":{:.6},\"sampler_rounds\":{:.1},\"sampler_insertions\":{:.0},\"sampler_batched_rays\":{:.0}",
            mean(|x| x.trace_s),
            mean(|x| x.triangulate_s),
            mean(|x| x.serial_s),
            mean(|x| x.fill_s),
            mean(|x| x.rounds as f64),
            mean(|x| x.insertions as f64),
            mean(|x| x.batched_rays as f64),
        )
    };
    let gpu_json = adapter.as_ref().map_or(String::new(), |n| {
        format!(",\"backend\":\"gpu\",\"adapter\":{n:?}")
    });
    if a.json {
        outln!(
            "{{\"mesh\":{:?},\"tets\":{},\"points\":{},\"boundary_faces\":{},\"image\":[{},{}],\"pixels\":{},\"rays\":{},\"crossings\":{},\"read_s\":{:.6},\"setup_s\":{:.6},\"validate_s\":{:.6},\"adjacency_s\":{:.6},\"bvh_s\":{:.6},\"reorder_s\":{:.6},\"frame_s\":{:.6},\"prepare_s\":{:.6},\"frames\":{},\"mrays_s\":{:.4},\"ns_per_crossing\":{:.3},\"bytes_per_tet\":{:.2},\"total_bytes\":{},\"peak_rss_bytes\":{},\"threads\":{},\"lost_rays\":{},\"degenerate_resolved\":{},\"walk_only\":{},\"lanes\":{:?}{homog_json}{preint_json}{shadow_json}{err_json}{sampler_json}{gpu_json}}}",
            a.mesh, mesh.num_tets(), mesh.points().len(), mesh.adjacency().boundary.len(), scene.width(), scene.height(),
            pixels, rays as u64, crossings as u64, read_s, build_s, r.validate_s, r.adjacency_s, bvh_s, reorder_s, frame_s, prepare_s, a.frames,
            rays / frame_s / 1e6, ns_per_crossing, bytes_per_tet, walk_bytes + bvh_bytes, rss, threads, stats.lost_rays,
            stats.degenerate_resolved, a.walk_only, if a.scalar_walk {"off"} else {tetcast::traverse::lanes::lanes_isa()}
        );
    } else {
        outln!(
            "mesh            {} ({} tets, {} points, {} boundary faces)",
            a.mesh,
            mesh.num_tets(),
            mesh.points().len(),
            mesh.adjacency().boundary.len()
        );
        if let Some(n) = &adapter {
            outln!("backend         gpu: {n}");
        }
        outln!("read            {read_s:.3} s");
        outln!(
            "setup           {build_s:.3} s (validate {:.3} s, adjacency {:.3} s, boundary BVH {:.3} s, Morton reorder {reorder_s:.3} s)",
            r.validate_s, r.adjacency_s, bvh_s
        );
        outln!(
            "frame           {frame_s:.4} s median of {} ({}x{}, {threads} threads{})",
            a.frames,
            scene.width(),
            scene.height(),
            if a.walk_only { ", walk only" } else { "" }
        );
        outln!(
            "prepare         {prepare_s:.4} s of each frame (the eye's tet, entry tiles: once while a camera stays)"
        );
        if rays as u64 != pixels {
            outln!(
                "rays            {:.0} per frame for {pixels} pixels ({:.1} %)",
                rays,
                100.0 * rays / pixels as f64
            );
        }
        outln!("rays/s          {:.3} M", rays / frame_s / 1e6);
        if let Some((s, b)) = preint {
            outln!(
                "preintegration  table built in {:.2} ms, {:.2} MiB (inside each frame's time too)",
                s * 1e3,
                b as f64 / (1 << 20) as f64
            );
        }
        outln!(
            "crossings       {crossings:.0} per frame ({:.1} per ray)",
            crossings / rays
        );
        outln!("ns/crossing     {ns_per_crossing:.1} per thread");
        outln!(
            "bytes/tet       {bytes_per_tet:.1} ({} B walk structures + {} B BVH)",
            walk_bytes,
            bvh_bytes
        );
        outln!("peak RSS        {:.1} MB", rss as f64 / 1e6);
        outln!("lost rays       {}", stats.lost_rays);
        if let Some(h) = &homog {
            outln!(
                "homogeneous     {:.1} % of the {} pieces composited (first frame) have constant colour and extinction; {:.1} % continue a run of equal ones ({} runs)",
                100.0 * share(h.homogeneous, h.pieces),
                h.pieces,
                100.0 * share(h.continuing, h.pieces),
                h.runs
            );
        }
        if let Some(e) = &err {
            outln!(
                "vs full render  mean {:.2e}, 99.9th percentile {:.2e}, max {:.2e} (largest channel difference per pixel; full frame {:.4} s)",
                e.mean, e.p999, e.max, e.full_s
            );
        }
        if !sampler.is_empty() {
            let k = sampler.len() as f64;
            let mean = |f: fn(&tetcast::render::SamplerTimes) -> f64| {
                sampler.iter().map(f).sum::<f64>() / k
            };
            outln!(
                "sampler         trace {:.4} s, triangulate {:.4} s, serial {:.4} s, fill {:.4} s (mean per frame; {:.1} rounds, {:.0} insertions, {:.0} rays in batches)",
                mean(|x| x.trace_s),
                mean(|x| x.triangulate_s),
                mean(|x| x.serial_s),
                mean(|x| x.fill_s),
                mean(|x| x.rounds as f64),
                mean(|x| x.insertions as f64),
                mean(|x| x.batched_rays as f64)
            );
        }
    }
    let _ = DVec3::ZERO;
    Ok(())
}
