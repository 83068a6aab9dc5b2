//! Every committed mesh (TetGen, fTetWild with slivers, the VTK peer's files) rendered with
//! its own committed scene agrees with the brute-force oracle to 1e-3 per channel, with the
//! camera the scene gives and with the camera inside the mesh.

use crate::common;

use common::*;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::Mesh;

/// The scene's transfer function as oracle control points: colour and opacity points merged
/// on the union of their scalars (exact for the attenuation model, where κ is linear in a).
fn oracle_tf(scene: &serde_json::Value) -> OracleTf {
    let tf = &scene["transfer_function"];
    let pts = |k: &str| -> Vec<Vec<f64>> {
        tf[k]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                p.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect()
    };
    let (col, opa) = (pts("color"), pts("opacity"));
    let interp = |v: &[Vec<f64>], s: f64, k: usize| -> f64 {
        if s <= v[0][0] {
            return v[0][k];
        }
        for w in v.windows(2) {
            if s <= w[1][0] {
                return w[0][k] + (w[1][k] - w[0][k]) * (s - w[0][0]) / (w[1][0] - w[0][0]);
            }
        }
        v[v.len() - 1][k]
    };
    let mut xs: Vec<f64> = col.iter().chain(opa.iter()).map(|p| p[0]).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    assert_eq!(tf["opacity_model"], "attenuation");
    OracleTf {
        points: xs
            .iter()
            .map(|&s| {
                [
                    s,
                    interp(&col, s, 1),
                    interp(&col, s, 2),
                    interp(&col, s, 3),
                    interp(&opa, s, 1),
                ]
            })
            .collect(),
        unit: tf["unit_distance"].as_f64().unwrap(),
        attenuation: true,
    }
}

fn check(name: &str, camera: Option<&str>) {
    let raw = tetcast::io::read_mesh(format!("meshes/{name}.vtu").as_ref()).unwrap();
    let (pts, tets) = (raw.points.clone(), raw.cells.tets().unwrap().to_vec());
    let f = raw
        .point_fields
        .iter()
        .find(|f| f.name == "f")
        .unwrap()
        .values
        .clone();
    let mesh = Mesh::from_raw(raw).unwrap();
    let text = std::fs::read_to_string(format!("meshes/{name}.scene.json")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["image"] = serde_json::json!({"width": 20, "height": 16});
    json["early_termination"] = serde_json::json!(1.0);
    if let Some(c) = camera {
        json["camera"] = serde_json::from_str(c).unwrap();
    }
    let tf = oracle_tf(&json);
    let scene = Scene::from_json_str(&json.to_string()).unwrap();
    let out = render(&mesh, &scene, &RenderOptions::default()).unwrap();
    assert_eq!(out.stats.lost_rays, 0, "{name}");
    let mut max = 0.0f64;
    let mut covered = 0;
    for r in 0..16 {
        for c in 0..20 {
            let ray = scene.camera.ray(r, c);
            let want = oracle_pixel(&pts, &tets, Some(&f), None, &ray, &tf, 2e-4);
            let got = out.image.get(r, c);
            covered += (want[3] > 1e-3) as usize;
            for k in 0..4 {
                let d = (got[k] as f64 - want[k]).abs();
                max = max.max(d);
                assert!(
                    d <= 1e-3,
                    "{name} {camera:?}: pixel ({r},{c}) ch {k}: {} vs oracle {}",
                    got[k],
                    want[k]
                );
            }
        }
    }
    assert!(covered > 40, "{name}: {covered} pixels covered");
    eprintln!(
        "{name} {}: max |walker - oracle| = {max:.2e} over {covered} covered pixels",
        camera.map_or("scene camera", |_| "inside")
    );
}

const INSIDE: &str = r#"{"projection":"perspective","eye":[0.95,0.1,0.05],"target":[-1,0.3,0],"up":[0,0,1],"fov_y_deg":90}"#;

#[test]
fn sphere_5k() {
    check("sphere_5k", None);
    check("sphere_5k", Some(INSIDE));
}

#[test]
fn torus_8k() {
    check("torus_8k", None);
    check("torus_8k", Some(INSIDE));
}

#[test]
fn cavity() {
    check("cavity", None);
    check(
        "cavity",
        Some(
            r#"{"projection":"perspective","eye":[0.8,0.1,0.05],"target":[-1,0,0],"up":[0,0,1],"fov_y_deg":90}"#,
        ),
    );
}

#[test]
fn two_spheres() {
    check("two_spheres", None);
    check(
        "two_spheres",
        Some(
            r#"{"projection":"orthographic","eye":[-2,0.0,0.0],"target":[2,0,0],"up":[0,0,1],"height":1.2}"#,
        ),
    );
}

#[test]
fn torus_ftw_slivers() {
    check("torus_ftw", None);
    check("torus_ftw", Some(INSIDE));
}

#[test]
fn torus_tw_peer_slivers() {
    check("torus_tw", None);
    check("torus_tw", Some(INSIDE));
}

#[test]
fn sphere_10k_peer() {
    check("sphere_10k", None);
}
