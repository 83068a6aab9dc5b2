//! Homogeneous runs of the exact integrator (`ExactDvr::merge_runs`, what `tetcast bench`
//! counts): consecutive pieces of one constant colour and extinction composited as one
//! closed-form term. Against the piece-by-piece integrator on committed meshes (cell fields
//! and flat transfer-function bands, several passes and components, the lane walk, early
//! termination), and against the closed form of two slabs on a Kuhn grid with a cell field.

use crate::common;

use common::*;
use glam::DVec3;
use tetcast::integrate::ExactDvr;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::transfer::{OpacityModel, TransferFunction};
use tetcast::traverse::{Ray, Scalars, TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

/// The largest channel difference between two premultiplied RGBA values.
fn max_diff(a: [f64; 4], b: [f64; 4]) -> f64 {
    (0..4).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max)
}

/// Flat bands: `points` of `(s_lo, s_hi, r, g, b, a)`, each band one constant colour and
/// opacity (a step between bands).
fn banded(bands: &[[f64; 6]], unit: f64) -> TransferFunction {
    let mut pts = Vec::new();
    for b in bands {
        pts.push([b[0], b[2], b[3], b[4], b[5]]);
        pts.push([b[1], b[2], b[3], b[4], b[5]]);
    }
    TransferFunction::from_points(&pts, unit, OpacityModel::Attenuation, "tf").unwrap()
}

/// The mesh's scene at 64×48 with `field` and `tf`.
fn scene_of(name: &str, field: &str, tf: &TransferFunction, et: f64) -> Scene {
    let text = std::fs::read_to_string(format!("meshes/{name}.scene.json")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["image"] = serde_json::json!({"width": 64, "height": 48});
    json["field"] = serde_json::json!(field);
    let mut scene = Scene::from_json_str(&json.to_string()).unwrap();
    scene.transfer_function = tf.clone();
    scene.early_termination = et;
    scene
}

#[test]
fn runs_match_the_piece_by_piece_integrator_on_committed_meshes() {
    // Cell field cellid_mod7 (0..6) in two bands of different colour and extinction, and a
    // third band of the second's extinction but another colour (a run must not cross it);
    // the point field f in six flat bands. Convex, non-convex (several passes) and two
    // components (a pass end between them).
    let cell_tf = banded(
        &[
            [-0.5, 2.5, 1.0, 0.2, 0.1, 0.6],
            [2.5, 4.5, 0.1, 0.9, 0.3, 0.9],
            [4.5, 6.5, 0.2, 0.3, 1.0, 0.9],
        ],
        0.35,
    );
    let point_tf = banded(
        &[
            [0.0, 0.2, 0.1, 0.1, 0.6, 0.0],
            [0.2, 0.4, 0.1, 0.6, 0.9, 0.15],
            [0.4, 0.6, 0.2, 0.9, 0.3, 0.3],
            [0.6, 0.8, 1.0, 0.85, 0.1, 0.3],
            [0.8, 1.0, 1.0, 0.5, 0.1, 0.6],
            [1.0, 1.3, 1.0, 0.15, 0.05, 0.9],
        ],
        0.35,
    );
    for name in ["sphere_5k", "torus_8k", "two_spheres"] {
        let raw = tetcast::io::read_mesh(format!("meshes/{name}.vtu").as_ref()).unwrap();
        let mesh = Mesh::from_raw(raw).unwrap();
        for (field, tf) in [("cellid_mod7", &cell_tf), ("f", &point_tf)] {
            let values = mesh.field(field).unwrap().values.clone();
            let scalars = if field == "f" {
                Scalars::Point(&values)
            } else {
                Scalars::Cell(&values)
            };
            for et in [0.99, 0.6, 1.0] {
                let scene = scene_of(name, field, tf, et);
                let tracer = Tracer::new(&mesh, scalars)
                    .unwrap()
                    .with_camera(&scene.camera);
                let image = render(&mesh, &scene, &RenderOptions::default()).unwrap();
                let (w, h) = (scene.width(), scene.height());
                let (mut merged, mut homogeneous, mut passes, mut hit) = (0, 0, 0, 0);
                let mut sc = TraceScratch::default();
                for r in 0..h {
                    // The merged integrator through the lane walk, a row at a time.
                    let rays: Vec<Ray> = (0..w).map(|c| scene.camera.ray(r, c)).collect();
                    let mut proto = ExactDvr::new(tf, et);
                    proto.merge_runs = true;
                    let mut sinks = vec![proto; rays.len()];
                    let mut st = TraceStats::default();
                    tracer.trace_batch(&rays, &mut sinks, &mut sc, &mut st);
                    passes += st.passes;
                    hit += st.rays_hit;
                    for (c, (ray, m)) in rays.iter().zip(sinks.iter_mut()).enumerate() {
                        let mut plain = ExactDvr::new(tf, et);
                        tracer.trace(ray, &mut plain, &mut sc, &mut TraceStats::default());
                        let _ = m.close_run();
                        let d = max_diff(plain.acc.rgba(), m.acc.rgba());
                        assert!(d <= 1e-12, "{name} {field} et {et} ({r},{c}): {d:e}");
                        // The renderer's image (float32) agrees with both.
                        let p = image.image.get(r, c as u32);
                        let q = plain.acc.rgba();
                        for k in 0..4 {
                            assert!(
                                (p[k] as f64 - q[k]).abs() <= 1e-6,
                                "{name} {field} ({r},{c}): {p:?} vs {q:?}"
                            );
                        }
                        merged += m.run_counts.merged;
                        homogeneous += m.run_counts.homogeneous;
                        assert_eq!(plain.run_counts.homogeneous, 0);
                    }
                }
                assert!(
                    merged > 0 && merged < homogeneous,
                    "{name} {field}: {merged} of {homogeneous} merged"
                );
                if name == "torus_8k" {
                    // Rays of several passes among them.
                    assert!(passes > hit, "{name}: {passes} passes, {hit} rays hit");
                }
            }
        }
    }
}

#[test]
fn cell_field_slabs_are_the_closed_form() {
    // A unit cube of Kuhn tets; cell value 0.2 where the tet's centroid has x < 0.5, 0.8
    // elsewhere; flat red of κ 1.5 over [0, 0.5], flat green of κ 4 over [0.5, 1]. A ray
    // crossing x ∈ [0, 1] with chord factor q = |d| / d_x crosses two slabs of length q/2:
    // T = exp(−(1.5 + 4)·q/2), C = (1 − T₁, T₁(1 − T₂), 0).
    let (pts, tets) = kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |_, _, _| true);
    let mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    let cells: Vec<f64> = tets
        .iter()
        .map(|t| {
            let x: f64 = t.iter().map(|&i| pts[i as usize][0]).sum::<f64>() / 4.0;
            if x < 0.5 {
                0.2
            } else {
                0.8
            }
        })
        .collect();
    let tf = banded(
        &[
            [0.0, 0.5, 1.0, 0.0, 0.0, 0.375],
            [0.5, 1.0, 0.0, 1.0, 0.0, 1.0],
        ],
        0.25,
    );
    let tracer = Tracer::new(&mesh, Scalars::Cell(&cells)).unwrap();
    let rays = [
        Ray::new(DVec3::new(-1.0, 0.37, 0.61), DVec3::X),
        Ray::new(DVec3::new(-0.5, 0.4, 0.6), DVec3::new(1.0, 0.2, -0.1)),
        Ray::new(DVec3::new(-0.25, 0.13, 0.2), DVec3::new(1.0, 0.5, 0.5)),
    ];
    for ray in rays {
        let d = ray.dir;
        let q = d.length() / d.x;
        let (t1, t2) = ((-1.5 * q / 2.0).exp(), (-4.0 * q / 2.0).exp());
        let want = [1.0 - t1, t1 * (1.0 - t2), 0.0, 1.0 - t1 * t2];
        let mut m = ExactDvr::new(&tf, 1.0);
        m.merge_runs = true;
        let mut st = TraceStats::default();
        tracer.trace(&ray, &mut m, &mut TraceScratch::default(), &mut st);
        assert_eq!(st.lost_rays, 0);
        let _ = m.close_run();
        let got = m.acc.rgba();
        assert!(max_diff(got, want) < 1e-12, "{got:?} vs {want:?}");
        // Two runs (one per slab), everything else merged into them.
        assert_eq!(m.run_counts.runs, 2, "{:?}", m.run_counts);
        assert_eq!(m.run_counts.merged + 2, m.run_counts.homogeneous);
        assert!(m.run_counts.homogeneous >= 4);
    }
    // The same ray into an integrator that is not told to merge: the same result to rounding.
    let mut p = ExactDvr::new(&tf, 1.0);
    tracer.trace(
        &rays[1],
        &mut p,
        &mut TraceScratch::default(),
        &mut TraceStats::default(),
    );
    let mut m = ExactDvr::new(&tf, 1.0);
    m.merge_runs = true;
    tracer.trace(
        &rays[1],
        &mut m,
        &mut TraceScratch::default(),
        &mut TraceStats::default(),
    );
    let _ = m.close_run();
    assert!(max_diff(p.acc.rgba(), m.acc.rgba()) < 1e-15);
}
