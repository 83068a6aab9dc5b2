//! The library's distributed render, measured: a mesh split into N pieces (by slabs a ray
//! crosses in interleaved order, by contiguous blocks of the Morton-ordered tets, or tet by
//! tet at random), rendered by N ranks that are threads of this process
//! (`distributed::LocalRanks`; with MPI the same call takes `distributed::mpi::MpiComm`),
//! compared with the single-process render; prints fragments, bytes per pixel and each
//! rank's times.
//!
//! `cargo run --release --example distributed -- MESH SCENE RANKS [slabs|blocks|random] [SIZE]`

use tetcast::distributed::partition::{slab_owners, split_by_owner};
use tetcast::distributed::{Communicator, Distributed, LocalRanks};
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::Mesh;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        return Err("usage: distributed MESH SCENE RANKS [slabs|blocks|random] [SIZE]".into());
    }
    let raw = tetcast::io::read_mesh(std::path::Path::new(&args[1]))?;
    let (mesh, _) = Mesh::from_raw_reordered(raw)?;
    let mut scene = Scene::from_file(std::path::Path::new(&args[2]))?;
    let ranks: u32 = args[3].parse()?;
    let how = args.get(4).map(String::as_str).unwrap_or("slabs");
    if let Some(size) = args.get(5).and_then(|s| s.parse::<u32>().ok()) {
        let c = scene.camera;
        scene.camera = tetcast::camera::Camera::new(
            c.eye(),
            c.eye() + c.forward(),
            c.up(),
            c.projection(),
            size,
            size,
        )?;
    }
    let n = mesh.num_tets();
    let owners: Vec<u32> = match how {
        "slabs" => slab_owners(&mesh, 0, 2 * ranks + 1, ranks),
        "blocks" => (0..n)
            .map(|t| (t as u64 * ranks as u64 / n as u64) as u32)
            .collect(),
        _ => {
            let mut x = 0x9E37_79B9_7F4A_7C15u64;
            (0..n)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    (x % ranks as u64) as u32
                })
                .collect()
        }
    };
    let pieces = split_by_owner(&mesh, &owners, ranks)?;
    let t = std::time::Instant::now();
    let single = render(&mesh, &scene, &RenderOptions::default())?;
    let single_s = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let outs = LocalRanks::run(ranks as usize, |c| {
        let part = Distributed {
            comm: c,
            local: pieces[c.rank()].as_ref(),
        };
        render(&part, &scene, &RenderOptions::default())
    });
    let dist_s = t.elapsed().as_secs_f64();
    let mut image = None;
    let (w, h) = (scene.width() as f64, scene.height() as f64);
    println!(
        "{} tets, {}x{} pixels, {ranks} ranks ({how}); single process {single_s:.3} s, distributed {dist_s:.3} s",
        n,
        scene.width(),
        scene.height()
    );
    println!(
        "rank  tets  fragments  bytes/pixel  trace_s  exchange_s  composite_s  gather_s  sent_MB"
    );
    let mut frags = 0;
    for (r, o) in outs.into_iter().enumerate() {
        let o = o?;
        let t = o.times;
        frags += t.fragments;
        println!(
            "{r:4}  {:6}  {:9}  {:11.1}  {:7.3}  {:10.3}  {:11.3}  {:8.3}  {:7.2}",
            pieces[r].as_ref().map_or(0, |p| p.num_tets()),
            t.fragments,
            t.fragments as f64 * tetcast::distributed::FRAGMENT_BYTES as f64 / (w * h),
            t.trace_s,
            t.exchange_s,
            t.composite_s,
            t.gather_s,
            t.bytes_sent as f64 / 1e6
        );
        if o.output.is_some() {
            image = o.output;
        }
    }
    let image = image.ok_or("no image on rank 0")?;
    let diff = single
        .image
        .pixels
        .iter()
        .zip(&image.image.pixels)
        .flat_map(|(a, b)| (0..4).map(move |k| (a[k] - b[k]).abs()))
        .fold(0.0f32, f32::max);
    let hit = single
        .image
        .pixels
        .iter()
        .filter(|p| p[3] > 0.0)
        .count()
        .max(1);
    println!(
        "crossings: single process {}, distributed {} (all ranks; early termination is applied after compositing)",
        single.stats.crossings, image.stats.crossings
    );
    println!(
        "fragments {frags} ({:.2} per pixel, {:.2} per covered pixel; {} bytes each); largest difference from the single-process image {diff:.2e}",
        frags as f64 / (w * h),
        frags as f64 / hit as f64,
        tetcast::distributed::FRAGMENT_BYTES
    );
    Ok(())
}
