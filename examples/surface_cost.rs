//! What opaque surfaces cost: the BVH build, the first-hit query per ray, and a frame with
//! and without the surfaces.
//!
//! `cargo run --release --example surface_cost -- MESH SCENE.json SURFACE.obj|.stl SIZE [FRAMES]`
//! (MESH: a mesh file or `gen:N`, a generated jittered grid of about N tets with the field
//! `f`). Prints one line per figure; frames are medians of FRAMES (default 3) after one
//! untimed frame, on all cores.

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
        Some(n) => Mesh::from_raw(tetcast::generate::jittered_grid(
            &tetcast::generate::GridSpec::with_tets(n.parse()?),
        )?)?,
        None => Mesh::from_raw_reordered(tetcast::io::read_mesh(Path::new(&a[1]))?)?.0,
    };
    let mut scene = Scene::from_file(Path::new(&a[2]))?;
    let c = scene.camera;
    scene.camera =
        tetcast::camera::Camera::new(c.eye, c.eye + c.forward, c.up, c.projection, size, size)?;
    let tri = tetcast::io::read_surface(Path::new(&a[3]))?;
    let surface = Arc::new(Surface::new(tri)?);
    println!(
        "mesh {} tets; surface {} triangles, BVH build {:.2} ms",
        mesh.tets().len(),
        surface.triangle_count(),
        surface.build_s * 1e3
    );
    // The rays alone, then the query, one thread, every pixel's ray.
    let t0 = std::time::Instant::now();
    let mut sum = 0.0;
    for r in 0..size {
        for col in 0..size {
            sum += scene.camera.ray(r, col).dir.x;
        }
    }
    let rays_s = t0.elapsed().as_secs_f64();
    let t0 = std::time::Instant::now();
    let mut hits = 0u64;
    for r in 0..size {
        for col in 0..size {
            let ray = scene.camera.ray(r, col);
            hits += u64::from(surface.first_hit(&ray, f64::INFINITY).is_some());
        }
    }
    let q = t0.elapsed().as_secs_f64();
    let rays = (size as f64) * (size as f64);
    println!(
        "first-hit query: {:.1} ns per ray (1 thread; making the ray: {:.1} ns), {} of {} rays hit",
        (q - rays_s) / rays * 1e9,
        rays_s / rays * 1e9 + sum * 0.0,
        hits,
        rays
    );
    let mut timed = |with: bool| -> Result<f64, Box<dyn std::error::Error>> {
        scene.surfaces = if with {
            vec![SceneSurface::new(surface.clone())]
        } else {
            Vec::new()
        };
        render(&mesh, &scene, &RenderOptions::default())?;
        let mut v = Vec::new();
        for _ in 0..frames {
            v.push(render(&mesh, &scene, &RenderOptions::default())?.seconds);
        }
        Ok(median(v))
    };
    let without = timed(false)?;
    let with = timed(true)?;
    println!(
        "{size}x{size} frame: without surfaces {:.3} s ({:.0} ns per ray), with {:.3} s ({:.0} ns per ray)",
        without,
        without / rays * 1e9,
        with,
        with / rays * 1e9
    );
    Ok(())
}
