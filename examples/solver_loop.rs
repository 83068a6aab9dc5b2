//! A solver's view: hand over vertices, tets and a field in memory, then swap the field each
//! time step and render a frame, without files and without rebuilding the topology.
//!
//! `cargo run --release --example solver_loop` writes `solver_frame_*.png` in the current
//! directory.

use tetcast::mesh::generate::{jittered_grid, GridSpec};
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::Mesh;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The solver's arrays (here from the built-in generator; any f32/f64 arrays work).
    let raw = jittered_grid(&GridSpec::with_tets(50_000)).unwrap();
    let points: Vec<[f32; 3]> = raw.points.iter().map(|p| p.map(|x| x as f32)).collect();
    let tets: Vec<[u32; 4]> = raw.cells.tets().unwrap_or_default().to_vec();
    let mut mesh = Mesh::from_arrays(&points, &tets)?;
    let field = |step: usize| -> Vec<f32> {
        let phase = step as f32 * 0.6;
        points
            .iter()
            .map(|p| {
                0.55 + 0.5 * (3.0 * p[0] + phase).sin() * (2.0 * p[1]).cos() * (1.0 - p[2] * p[2])
            })
            .collect()
    };
    mesh.add_point_field("u", 1, &field(0))?;
    let scene = Scene::from_json_str(
        r#"{"image":{"width":256,"height":256},
            "camera":{"projection":"perspective","eye":[3.6,-3.0,2.4],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30},
            "field":"u",
            "transfer_function":{"points":[[0.0,0.1,0.2,0.8,0.0],[0.5,0.2,0.9,0.4,0.2],[1.1,1.0,0.3,0.1,0.9]],"unit_distance":0.3}}"#,
    )?;
    for step in 0..4 {
        if step > 0 {
            mesh.replace_field_values("u", &field(step))?; // topology and BVH are kept
        }
        let out = render(&mesh, &scene, &RenderOptions::default())?;
        let name = format!("solver_frame_{step}.png");
        out.image.write_png(name.as_ref(), scene.background)?;
        println!(
            "{name}: {:.3} s, {} crossings, {} lost rays",
            out.seconds, out.stats.crossings, out.stats.lost_rays
        );
    }
    Ok(())
}
