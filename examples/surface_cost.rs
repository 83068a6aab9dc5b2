//! What opaque surfaces cost: the BVH build, the first-hit query per ray, and a frame with
//! and without the surfaces.
//!
//! `cargo run --release --example surface_cost -- MESH SCENE.json SURFACE.obj|.stl SIZE [FRAMES]`
//! (MESH: a mesh file or `gen:N`, a generated jittered grid of about N tets with the field
//! `f`). Prints one line per figure; frames (on all cores) alternate without and with the
//! surface, FRAMES times each (default 3) after one untimed round: the fastest and the median.

use std::path::Path;
use std::sync::Arc;

use tetcast::render::{render, RenderOptions};
use tetcast::scene::{Scene, SceneSurface};
use tetcast::surface::Surface;
use tetcast::Mesh;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 5 {
        return Err("usage: surface_cost MESH SCENE.json SURFACE SIZE [FRAMES]".into());
    }
    let size: u32 = a[4].parse()?;
    let frames: usize = a.get(5).map(|s| s.parse()).transpose()?.unwrap_or(3);
    let mesh = match a[1].strip_prefix("gen:") {
        Some(n) => Mesh::from_raw(tetcast::mesh::generate::jittered_grid(
            &tetcast::mesh::generate::GridSpec::with_tets(n.parse()?),
        )?)?,
        None => Mesh::from_raw_reordered(tetcast::io::read_mesh(Path::new(&a[1]))?)?.0,
    };
    let mut scene = Scene::from_file(Path::new(&a[2]))?;
    let c = scene.camera;
    scene.camera = tetcast::camera::Camera::new(
        c.eye(),
        c.eye() + c.forward(),
        c.up(),
        c.projection(),
        size,
        size,
    )?;
    let tri = tetcast::io::read_surface(Path::new(&a[3]))?;
    let surface = Arc::new(Surface::new(tri)?);
    println!(
        "mesh {} tets; surface {} triangles, BVH build {:.2} ms",
        mesh.tets().len(),
        surface.triangle_count(),
        surface.build_s * 1e3
    );
    // The rays alone, then the query, one thread, every pixel's ray: the fastest of 3.
    let (mut rays_s, mut q, mut hits) = (f64::INFINITY, f64::INFINITY, 0u64);
    for _ in 0..3 {
        let t0 = std::time::Instant::now();
        let mut sum = 0.0;
        for r in 0..size {
            for col in 0..size {
                sum += scene.camera.ray(r, col).dir.x;
            }
        }
        std::hint::black_box(sum);
        rays_s = rays_s.min(t0.elapsed().as_secs_f64());
        let t0 = std::time::Instant::now();
        hits = 0;
        for r in 0..size {
            for col in 0..size {
                let ray = scene.camera.ray(r, col);
                hits += u64::from(surface.first_hit(&ray, f64::INFINITY).is_some());
            }
        }
        q = q.min(t0.elapsed().as_secs_f64());
    }
    let rays = (size as f64) * (size as f64);
    println!(
        "first-hit query: {:.1} ns per ray (1 thread; making the ray: {:.1} ns), {} of {} rays hit",
        (q - rays_s) / rays * 1e9,
        rays_s / rays * 1e9,
        hits,
        rays
    );
    // Frames without and with the surface, alternating (so that a busy machine slows both
    // alike): the fastest and the median of each.
    let mut times = [Vec::new(), Vec::new()];
    for round in 0..=frames {
        for (k, with) in [false, true].into_iter().enumerate() {
            scene.surfaces = if with {
                vec![SceneSurface::new(surface.clone())]
            } else {
                Vec::new()
            };
            let s = render(&mesh, &scene, &RenderOptions::default())?.seconds;
            if round > 0 {
                times[k].push(s); // the first round is untimed
            }
        }
    }
    let fastest = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let [without, with] = times;
    println!(
        "{size}x{size} frame, fastest (median) of {frames}: without surfaces {:.3} s ({:.3}), {:.0} ns per ray; with {:.3} s ({:.3}), {:.0} ns per ray",
        fastest(&without),
        median(without.clone()),
        fastest(&without) / rays * 1e9,
        fastest(&with),
        median(with.clone()),
        fastest(&with) / rays * 1e9
    );
    Ok(())
}
