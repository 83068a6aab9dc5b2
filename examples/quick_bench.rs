//! Render a generated jittered grid and print timings: `cargo run --release --example quick_bench -- 100000 512`.

use tetcast::generate::{jittered_grid, GridSpec};
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::Mesh;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let tets: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let size: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(512);
    let t0 = std::time::Instant::now();
    let raw = jittered_grid(&GridSpec::with_tets(tets));
    let t1 = std::time::Instant::now();
    let mesh = Mesh::from_raw(raw)?;
    let t2 = std::time::Instant::now();
    let scene = Scene::from_json_str(&format!(
        r#"{{"image":{{"width":{size},"height":{size}}},
        "camera":{{"projection":"perspective","eye":[3.6,-3.0,2.4],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30}},
        "field":"f","transfer_function":{{
        "color":[[0.00,0.10,0.10,0.60],[0.30,0.10,0.60,0.90],[0.55,0.20,0.90,0.30],[0.80,1.00,0.85,0.10],[1.20,1.00,0.15,0.05]],
        "opacity":[[0.00,0.00],[0.10,0.00],[0.40,0.15],[0.70,0.35],[1.20,0.90]],"unit_distance":0.35,"opacity_model":"attenuation"}}}}"#
    ))?;
    let out = render(&mesh, &scene, &RenderOptions::default())?;
    let s = out.stats;
    println!(
        "{} tets: generate {:.3}s build {:.3}s (adj {:.3}s bvh {:.3}s) render {:.3}s, {} rays, {} crossings, {:.1} ns/crossing (x threads), lost {}",
        mesh.num_tets(),
        (t1 - t0).as_secs_f64(),
        (t2 - t1).as_secs_f64(),
        mesh.report().adjacency_s,
        mesh.report().bvh_s,
        out.seconds,
        s.rays,
        s.crossings,
        out.seconds * 1e9 * rayon::current_num_threads() as f64 / s.crossings.max(1) as f64,
        s.lost_rays
    );
    Ok(())
}
