//! Criterion benchmarks of each stage of the pipeline, so that performance regressions show up:
//!
//! - `setup/…`: face adjacency alone, the whole `Mesh::from_arrays` (validation, orientation,
//!   adjacency, boundary BVH, convexity), `Mesh::from_raw_reordered` (the renderer's setup),
//!   the boundary BVH alone and the Morton reordering of a built mesh, on a
//!   generated jittered, shuffled Kuhn grid of about 100k tets (throughput: tets);
//! - `entry/…`: finding where camera rays enter the mesh, with the boundary BVH alone
//!   (`BoundaryBvh::first_entry`) and through `Tracer::trace` with a sink that stops at the
//!   first segment (the renderer's entry path: tile lists, convex hint, first step)
//!   (throughput: rays);
//! - `walk/…`: whole rays through `Tracer::trace` with a sink that only counts segments (the
//!   CLI's `--walk-only`) (throughput: tet crossings);
//! - `integrate/…`: `ExactDvr` replaying segments recorded from real rays, early termination
//!   off so every segment is integrated (throughput: segments);
//! - `frame/…`: `render` of a 128×128 image of `meshes/sphere_10k.vtu` with its scene, on all
//!   rayon threads and on one (throughput: rays).
//!
//! Everything but `frame/…` runs on one thread, so the numbers are per core. Meshes come from
//! `meshes/` or `tetcast::mesh::generate`; nothing is downloaded.
//!
//! `cargo bench --bench pipeline`, or with a filter: `cargo bench --bench pipeline -- walk/`.

use std::hint::black_box;
use std::ops::Range;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode, Throughput};
use tetcast::camera::Camera;
use tetcast::integrate::{Counter, ExactDvr, Flow, Recorder, Segment, SegmentSink};
use tetcast::mesh::build_adjacency;
use tetcast::mesh::generate::{jittered_grid, GridSpec};
use tetcast::mesh::Association;
use tetcast::render::{frame_tracer, render, scene_scalars, RenderOptions};
use tetcast::scene::Scene;
use tetcast::traverse::bvh::{BoundaryBvh, EntryQuery};
use tetcast::traverse::frame::RayFrame;
use tetcast::traverse::Ray;
use tetcast::traverse::{Scalars, TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

/// Image side (pixels) of every batch of camera rays.
const SIDE: u32 = 128;
/// About this many tets in the generated grid (26³ cubes · 6 = 105,456).
const GRID_TETS: usize = 100_000;

fn repo_path(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// A committed scene with its image resized to `side × side` (same camera).
fn scene_at(rel: &str, side: u32) -> Scene {
    let mut scene = Scene::from_file(&repo_path(rel)).expect("committed scene");
    let c = scene.camera;
    scene.camera = Camera::new(
        c.eye(),
        c.eye() + c.forward(),
        c.up(),
        c.projection(),
        side,
        side,
    )
    .expect("resized camera");
    scene
}

/// A mesh, the scene whose camera shoots the rays, and the scalars the scene selects.
struct Fixture {
    name: String,
    mesh: Mesh,
    scene: Scene,
    assoc: Association,
    values: Vec<f64>,
}

impl Fixture {
    /// Morton-reordered, as `tetcast render` and `tetcast bench` do.
    fn new(name: String, mesh: Mesh, scene: Scene) -> Fixture {
        let mesh = mesh.reordered().0;
        let s = scene_scalars(&mesh, &scene).expect("scene field");
        let (assoc, values) = (s.association, s.values);
        Fixture {
            name,
            mesh,
            scene,
            assoc,
            values,
        }
    }

    /// The generated grid, seen by the sphere_10k camera.
    fn grid() -> Fixture {
        let mesh = Mesh::from_raw(jittered_grid(&GridSpec::with_tets(GRID_TETS)).unwrap()).unwrap();
        let name = format!("grid_{}k", mesh.num_tets() / 1000);
        Fixture::new(name, mesh, scene_at("meshes/sphere_10k.scene.json", SIDE))
    }

    /// A committed mesh with its own scene.
    fn committed(stem: &str) -> Fixture {
        let raw = tetcast::io::read_mesh(&repo_path(&format!("meshes/{stem}.vtu"))).unwrap();
        let mesh = Mesh::from_raw(raw).unwrap();
        let scene = scene_at(&format!("meshes/{stem}.scene.json"), SIDE);
        Fixture::new(stem.to_string(), mesh, scene)
    }

    fn scalars(&self) -> Scalars<'_> {
        match self.assoc {
            Association::Point => Scalars::Point(&self.values),
            Association::Cell => Scalars::Cell(&self.values),
        }
    }

    /// The tracer the renderer uses for this camera (eye located, boundary faces binned).
    fn tracer(&self) -> Tracer<'_> {
        frame_tracer(&self.mesh, self.scalars(), &self.scene.camera).unwrap()
    }

    /// One ray per pixel, row-major.
    fn rays(&self) -> Vec<Ray> {
        let c = &self.scene.camera;
        (0..c.height())
            .flat_map(|r| (0..c.width()).map(move |col| c.ray(r, col)))
            .collect()
    }
}

/// Stops at the first segment (entry location plus one step).
struct First;
impl SegmentSink for First {
    fn segment(&mut self, _: &Segment) -> Flow {
        Flow::Stop
    }
}

/// Trace every ray with a fresh `Counter` sink and one scratch, as one render thread does.
fn walk_all(tracer: &Tracer, rays: &[Ray]) -> TraceStats {
    let mut scratch = TraceScratch::default();
    let mut stats = TraceStats::default();
    for ray in rays {
        let mut sink = Counter::default();
        tracer.trace(ray, &mut sink, &mut scratch, &mut stats);
        black_box(sink.segments);
    }
    stats
}

fn setup(c: &mut Criterion) {
    let raw = jittered_grid(&GridSpec::with_tets(GRID_TETS)).unwrap();
    let n = raw.cells.len();
    let name = format!("grid_{}k", n / 1000);
    let mut g = c.benchmark_group("setup");
    g.sampling_mode(SamplingMode::Flat);
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function(format!("adjacency/{name}"), |b| {
        b.iter_with_large_drop(|| {
            build_adjacency(black_box(raw.cells.tets().unwrap())).expect("manifold")
        })
    });
    g.bench_function(format!("from_arrays/{name}"), |b| {
        b.iter_with_large_drop(|| {
            Mesh::from_arrays(black_box(&raw.points), black_box(raw.cells.tets().unwrap()))
                .expect("valid mesh")
        })
    });
    // What `tetcast render` does: checks, Morton order, then validation and adjacency.
    g.bench_function(format!("from_raw_reordered/{name}"), |b| {
        b.iter_batched(
            || raw.clone(),
            |r| Mesh::from_raw_reordered(r).expect("valid mesh"),
            criterion::BatchSize::LargeInput,
        )
    });
    let mesh = Mesh::from_raw(raw.clone()).expect("valid mesh");
    let boundary = &mesh.adjacency().boundary;
    g.bench_function(format!("boundary_bvh/{name}"), |b| {
        b.iter_with_large_drop(|| BoundaryBvh::build(mesh.points(), mesh.tets(), boundary))
    });
    g.bench_function(format!("morton_reorder/{name}"), |b| {
        b.iter_with_large_drop(|| black_box(&mesh).reordered())
    });
    g.finish();
}

fn entry(c: &mut Criterion) {
    let mut g = c.benchmark_group("entry");
    g.sampling_mode(SamplingMode::Flat);
    for fx in [Fixture::grid(), Fixture::committed("torus_8k")] {
        let rays = fx.rays();
        let tracer = fx.tracer();
        let mut stats = TraceStats::default();
        let mut scratch = TraceScratch::default();
        for ray in &rays {
            tracer.trace(ray, &mut First, &mut scratch, &mut stats);
        }
        let bvh = tetcast::traverse::bvh::BoundaryBvh::of(&fx.mesh);
        let (points, tets) = (fx.mesh.points(), fx.mesh.tets());
        let q = EntryQuery {
            t_lo: 0.0,
            t_hi: f64::INFINITY,
            after: None,
        };
        let (mut bvh_hits, mut bvh_tested) = (0u64, 0usize);
        for ray in &rays {
            let e = bvh.first_entry(&RayFrame::new(ray), points, tets, &q);
            let (hit, tested) = (e.hit, e.tested);
            bvh_hits += hit.is_some() as u64;
            bvh_tested += tested;
        }
        let per_ray = |n: f64| n / rays.len() as f64;
        eprintln!(
            "entry/{}: {} tets, {} boundary faces, {} rays; BVH: {} hit, {:.1} faces tested per \
             ray; tracer: {} hit, {:.1} faces tested per ray",
            fx.name,
            fx.mesh.num_tets(),
            fx.mesh.adjacency().boundary.len(),
            rays.len(),
            bvh_hits,
            per_ray(bvh_tested as f64),
            stats.rays_hit,
            per_ray(stats.faces_tested as f64),
        );
        g.throughput(Throughput::Elements(rays.len() as u64));
        g.bench_function(format!("bvh_first_entry/{}", fx.name), |b| {
            b.iter(|| {
                let mut found = 0u64;
                for ray in &rays {
                    let frame = RayFrame::new(ray);
                    let hit = bvh.first_entry(&frame, points, tets, &q).hit;
                    found += hit.is_some() as u64;
                }
                found
            })
        });
        g.bench_function(format!("first_segment/{}", fx.name), |b| {
            b.iter(|| {
                let mut scratch = TraceScratch::default();
                let mut stats = TraceStats::default();
                for ray in &rays {
                    tracer.trace(ray, &mut First, &mut scratch, &mut stats);
                }
                stats.rays_hit
            })
        });
    }
    g.finish();
}

fn walk(c: &mut Criterion) {
    let mut g = c.benchmark_group("walk");
    g.sampling_mode(SamplingMode::Flat);
    for fx in [Fixture::grid(), Fixture::committed("torus_8k")] {
        let rays = fx.rays();
        let tracer = fx.tracer();
        let stats = walk_all(&tracer, &rays);
        assert_eq!(stats.lost_rays, 0, "lost rays on {}", fx.name);
        eprintln!(
            "walk/{}: {} rays, {} crossings ({:.1} per ray), {} passes",
            fx.name,
            rays.len(),
            stats.crossings,
            stats.crossings as f64 / rays.len() as f64,
            stats.passes
        );
        g.throughput(Throughput::Elements(stats.crossings));
        g.bench_function(format!("count_sink/{}", fx.name), |b| {
            b.iter(|| walk_all(&tracer, &rays).crossings)
        });
    }
    g.finish();
}

/// Segments of many rays, recorded once, with where each ray's passes end.
struct Recorded {
    segments: Vec<Segment>,
    /// Per ray: its range in `segments` and the (global) indices where its passes end.
    rays: Vec<(Range<usize>, Vec<usize>)>,
}

fn record(fx: &Fixture) -> Recorded {
    let tracer = fx.tracer();
    let mut scratch = TraceScratch::default();
    let mut stats = TraceStats::default();
    let mut out = Recorded {
        segments: Vec::new(),
        rays: Vec::new(),
    };
    for ray in fx.rays() {
        let mut rec = Recorder::default();
        tracer.trace(&ray, &mut rec, &mut scratch, &mut stats);
        let base = out.segments.len();
        out.segments.extend_from_slice(&rec.segments);
        let ends = rec.pass_ends.iter().map(|e| base + e).collect();
        out.rays.push((base..out.segments.len(), ends));
    }
    assert_eq!(stats.lost_rays, 0, "lost rays on {}", fx.name);
    out
}

fn integrate(c: &mut Criterion) {
    let fx = Fixture::committed("sphere_10k");
    let rec = record(&fx);
    let tf = &fx.scene.transfer_function;
    eprintln!(
        "integrate/{}: {} rays, {} segments",
        fx.name,
        rec.rays.len(),
        rec.segments.len()
    );
    let mut g = c.benchmark_group("integrate");
    g.sampling_mode(SamplingMode::Flat);
    g.throughput(Throughput::Elements(rec.segments.len() as u64));
    g.bench_function(format!("exact_dvr/{}", fx.name), |b| {
        b.iter(|| {
            let mut alpha = 0.0;
            for (range, ends) in &rec.rays {
                // Early termination off: every recorded segment is integrated.
                let mut dvr = ExactDvr::new(tf, 1.0);
                let mut ends = ends.iter().peekable();
                for i in range.clone() {
                    dvr.segment(&rec.segments[i]);
                    while ends.next_if(|&&e| e == i + 1).is_some() {
                        dvr.pass_end();
                    }
                }
                alpha += dvr.acc.alpha();
            }
            alpha
        })
    });
    g.finish();
}

fn frame(c: &mut Criterion) {
    let fx = Fixture::committed("sphere_10k");
    let opts = RenderOptions::default();
    let out = render(&fx.mesh, &fx.scene, &opts).expect("render");
    assert_eq!(out.stats.lost_rays, 0);
    let pixels = u64::from(fx.scene.width()) * u64::from(fx.scene.height());
    let mut g = c.benchmark_group("frame");
    g.sampling_mode(SamplingMode::Flat);
    g.throughput(Throughput::Elements(pixels));
    let id = format!("render/{}_{SIDE}x{SIDE}", fx.name);
    let threads = rayon::current_num_threads();
    g.bench_function(format!("{id}/threads_{threads}"), |b| {
        b.iter_with_large_drop(|| render(&fx.mesh, &fx.scene, &opts).expect("render"))
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    g.bench_function(format!("{id}/threads_1"), |b| {
        b.iter_with_large_drop(|| {
            one.install(|| render(&fx.mesh, &fx.scene, &opts).expect("render"))
        })
    });
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .without_plots()
}

criterion_group! {
    name = benches;
    config = config();
    targets = setup, entry, walk, integrate, frame
}
criterion_main!(benches);
