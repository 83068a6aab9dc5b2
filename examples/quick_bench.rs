//! Trace a generated jittered grid sequentially (one thread) and print timings; for
//! instruction counts under callgrind. `cargo run --release --example quick_bench -- TETS SIZE walk|dvr`

use tetcast::integrate::{Counter, ExactDvr};
use tetcast::mesh::generate::{jittered_grid, GridSpec};
use tetcast::scene::Scene;
use tetcast::traverse::{Scalars, TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let tets: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let size: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(256);
    let mode = args.get(3).cloned().unwrap_or_else(|| "dvr".into());
    let mesh = Mesh::from_raw(jittered_grid(&GridSpec::with_tets(tets)).unwrap())?;
    let scene = Scene::from_json_str(&format!(
        r#"{{"image":{{"width":{size},"height":{size}}},
        "camera":{{"projection":"perspective","eye":[3.6,-3.0,2.4],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30}},
        "field":"f","transfer_function":{{
        "color":[[0.00,0.10,0.10,0.60],[0.30,0.10,0.60,0.90],[0.55,0.20,0.90,0.30],[0.80,1.00,0.85,0.10],[1.20,1.00,0.15,0.05]],
        "opacity":[[0.00,0.00],[0.10,0.00],[0.40,0.15],[0.70,0.35],[1.20,0.90]],"unit_distance":0.35,"opacity_model":"attenuation"}}}}"#
    ))?;
    let f = mesh.field("f")?.values.clone();
    let tr = Tracer::new(&mesh, Scalars::Point(&f)).unwrap();
    let mut st = TraceStats::default();
    let mut sc = TraceScratch::default();
    let mut sum = 0.0;
    let t = std::time::Instant::now();
    for r in 0..size {
        for c in 0..size {
            let ray = scene.camera.ray(r, c);
            if mode == "walk" {
                let mut k = Counter::default();
                tr.trace(&ray, &mut k, &mut sc, &mut st);
                sum += k.segments as f64;
            } else {
                let mut k = ExactDvr::new(&scene.transfer_function, scene.early_termination);
                tr.trace(&ray, &mut k, &mut sc, &mut st);
                sum += k.acc.alpha();
            }
        }
    }
    let s = t.elapsed().as_secs_f64();
    println!(
        "{} tets, {mode}: {:.3}s, {} crossings, {:.1} ns/crossing (1 thread), checksum {sum:.6}",
        mesh.num_tets(),
        s,
        st.crossings,
        s * 1e9 / st.crossings as f64
    );
    Ok(())
}
