//! Cross-validation of the grid path against the tet path: the same scene rendered by the
//! tet walker (exact integral) and by resample-and-march (Riemann sum on the grid).

use crate::common;

use common::bin::root;
use common::images::max_channel_diff_f64;
use glam::DVec3;
use tetcast::grid::compare::{diff_images, observed_order};
use tetcast::grid::{resample_field, ResampleOptions, Resolution};
use tetcast::mesh::generate::{jittered_grid, GridSpec};
use tetcast::mesh::Component;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::Mesh;

fn kuhn(n: usize, jitter: f64) -> Mesh {
    let raw = jittered_grid(&GridSpec {
        cells: [n; 3],
        origin: [0.0; 3],
        size: [1.0; 3],
        jitter,
        shuffle: true,
        seed: 7,
    })
    .unwrap();
    Mesh::from_raw(raw).unwrap()
}

fn scene(field: &str, tf: &str, size: u32, step: Option<f64>) -> Scene {
    let step = step.map_or(String::new(), |s| format!(r#","step":{s}"#));
    Scene::from_json_str(&format!(
        r#"{{"image":{{"width":{size},"height":{size}}},
        "camera":{{"projection":"perspective","eye":[2.2,-1.6,1.9],"target":[0.5,0.5,0.5],"up":[0,0,1],"fov_y_deg":32}},
        "field":"{field}","transfer_function":{tf},"early_termination":1.0{step}}}"#
    ))
    .unwrap()
}

/// Piecewise-linear TF on `lin = x + 2y + 3z ∈ [0, 6]`, with a zero-opacity band.
const LIN_TF: &str = r#"{"points":[[0,0.1,0.2,0.9,0.0],[1.5,0.2,0.9,0.3,0.6],[2.5,0.9,0.8,0.1,0.0],
    [3.5,0.9,0.8,0.1,0.0],[4.5,1.0,0.3,0.1,0.8],[6,0.6,0.1,0.9,0.3]],"unit_distance":0.4}"#;

/// Linear field on a Kuhn grid, resampled at exactly the tet vertices: trilinear
/// reconstruction is then exact, so the only difference is the Riemann sum (midpoint rule on
/// steps of 1e-3, error O(Δ²) ≈ 1e-7) and the f32 storage of the grid (≈ 1e-6). Tolerance
/// 1e-4 per channel; a step of 0.05 gives ≈ 1e-3.
#[test]
fn linear_field_on_kuhn_grid_matches_to_1e4() {
    let n = 6;
    let mesh = kuhn(n, 0.0);
    let opts = ResampleOptions::new(Resolution::Dims([n + 1; 3]));
    let (vol, rep) = resample_field(&mesh, "lin", Component::Magnitude, &opts).unwrap();
    assert_eq!(rep.inside, rep.points, "every grid point is a mesh vertex");
    // The grid reproduces the field at its points.
    for (i, &v) in vol.values().iter().enumerate() {
        let d = vol.geometry().dims();
        let p = vol
            .geometry()
            .point(i % d[0], (i / d[0]) % d[1], i / (d[0] * d[1]));
        assert!((v as f64 - (p.x + 2.0 * p.y + 3.0 * p.z)).abs() < 2e-6);
    }
    let sc = scene("lin", LIN_TF, 24, Some(1e-3));
    let tet = render(&mesh, &sc, &RenderOptions::default()).unwrap();
    let grid = tetcast::render::render(&vol, &sc, &RenderOptions::default()).unwrap();
    let covered = tet.image.pixels.iter().filter(|p| p[3] > 0.05).count();
    assert!(
        covered > 200,
        "the cube covers much of the image ({covered} px)"
    );
    let d = max_channel_diff_f64(&tet.image, &grid.image);
    println!("max per-channel difference at step 1e-3: {d:.3e}");
    assert!(
        d < 1e-4,
        "max per-channel difference {d:.3e} (tolerance 1e-4)"
    );
    // A coarse step gives a visible Riemann error, so the comparison can fail.
    let coarse = scene("lin", LIN_TF, 24, Some(0.05));
    let g2 = tetcast::render::render(&vol, &coarse, &RenderOptions::default()).unwrap();
    let d2 = max_channel_diff_f64(&tet.image, &g2.image);
    println!("at step 0.05: {d2:.3e}");
    assert!(d2 > 2e-4, "a 50x larger step must differ more ({d2:.3e})");
}

/// Smooth field (`f`, sum of Gaussians) on a convex jittered unstructured mesh: the mean
/// absolute error of resample-and-march against the exact tet path decreases with the grid
/// spacing h (step h/2); the observed order over three resolutions is at least 0.8.
#[test]
fn smooth_field_converges_with_order_at_least_0_8() {
    let mesh = kuhn(10, 0.3);
    let tf = r#"{"color":[[0,0.1,0.1,0.6],[0.3,0.1,0.6,0.9],[0.55,0.2,0.9,0.3],[0.8,1,0.85,0.1],[1.2,1,0.15,0.05]],
        "opacity":[[0,0.05],[0.4,0.3],[0.7,0.5],[1.2,0.9]],"unit_distance":0.35,"opacity_model":"attenuation"}"#;
    let sc = scene("f", tf, 48, None);
    let tet = render(&mesh, &sc, &RenderOptions::default()).unwrap();
    let mut rows = Vec::new();
    for n in [9usize, 17, 33] {
        let opts = ResampleOptions::new(Resolution::Longest(n));
        let (vol, _) = resample_field(&mesh, "f", Component::Magnitude, &opts).unwrap();
        let h = vol.geometry().spacing().max_element();
        let g = tetcast::render::render(&vol, &sc, &RenderOptions::default()).unwrap();
        let d = diff_images(&tet.image, &g.image, 1.0 / 255.0).unwrap();
        rows.push((n, h, d.mean_abs[4], d.rmse[4]));
    }
    for r in &rows {
        println!(
            "N {:3}  h {:.4}  mean {:.3e}  rmse {:.3e}",
            r.0, r.1, r.2, r.3
        );
    }
    let o1 = observed_order(rows[0].1, rows[0].2, rows[1].1, rows[1].2);
    let o2 = observed_order(rows[1].1, rows[1].2, rows[2].1, rows[2].2);
    let all = observed_order(rows[0].1, rows[0].2, rows[2].1, rows[2].2);
    println!("orders {o1:.2} {o2:.2}, overall {all:.2}");
    assert!(
        rows[0].2 > rows[1].2 && rows[1].2 > rows[2].2,
        "error decreases: {rows:?}"
    );
    assert!(
        all >= 0.8,
        "observed order {all:.2} over three resolutions (>= 0.8)"
    );
}

#[test]
fn grid_box_is_the_mesh_bounds() {
    let mesh = kuhn(4, 0.2);
    let (vol, _) = resample_field(
        &mesh,
        "f",
        Component::Magnitude,
        &ResampleOptions::new(Resolution::Longest(11)),
    )
    .unwrap();
    let (lo, hi) = vol.geometry().bounds();
    assert!((lo - DVec3::ZERO).length() < 1e-12 && (hi - DVec3::ONE).length() < 1e-12);
    assert_eq!(vol.geometry().dims(), [11, 11, 11]);
}

fn load(name: &str) -> (Mesh, Scene) {
    let dir = root().join("meshes");
    let raw = tetcast::io::read_mesh(&dir.join(format!("{name}.vtu"))).unwrap();
    let mesh = Mesh::from_raw(raw).unwrap();
    let mut sc = Scene::from_file(&dir.join(format!("{name}.scene.json"))).unwrap();
    let c = sc.camera;
    sc.camera = tetcast::camera::Camera::new(
        c.eye(),
        c.eye() + c.forward(),
        c.up(),
        c.projection(),
        64,
        64,
    )
    .unwrap();
    sc.early_termination = 1.0;
    (mesh, sc)
}

/// (N, h, max, RMSE, mean) of resample-and-march against the tet path, N points along the
/// longest side, step h/2.
fn table(mesh: &Mesh, sc: &Scene, ns: &[usize]) -> Vec<(usize, f64, f64, f64, f64)> {
    let tet = render(mesh, sc, &RenderOptions::default()).unwrap();
    ns.iter()
        .map(|&n| {
            let opts = ResampleOptions::new(Resolution::Longest(n));
            let (vol, _) = resample_field(mesh, &sc.field, sc.component, &opts).unwrap();
            let g = tetcast::render::render(&vol, sc, &RenderOptions::default()).unwrap();
            let d = diff_images(&tet.image, &g.image, 1.0 / 255.0).unwrap();
            let h = vol.geometry().spacing().max_element();
            (n, h, d.max_abs[4], d.rmse[4], d.mean_abs[4])
        })
        .collect()
}

fn print_table(name: &str, rows: &[(usize, f64, f64, f64, f64)]) {
    println!("{name} (64x64 image)\n| N | h | max | RMSE | mean | order (mean) |");
    for (i, r) in rows.iter().enumerate() {
        let o = if i == 0 {
            f64::NAN
        } else {
            observed_order(rows[i - 1].1, rows[i - 1].4, r.1, r.4)
        };
        println!(
            "| {} | {:.4} | {:.3e} | {:.3e} | {:.3e} | {o:.2} |",
            r.0, r.1, r.2, r.3, r.4
        );
    }
}

/// The committed convex TetGen sphere: the mean absolute error decreases and the observed
/// order over three resolutions is at least 0.8 (the masked band at the hull makes it first
/// order).
#[test]
fn sphere_5k_converges() {
    let (mesh, sc) = load("sphere_5k");
    let rows = table(&mesh, &sc, &[24, 48, 96]);
    print_table("sphere_5k", &rows);
    assert!(rows[0].4 > rows[1].4 && rows[1].4 > rows[2].4, "{rows:?}");
    let o = observed_order(rows[0].1, rows[0].4, rows[2].1, rows[2].4);
    assert!(o >= 0.8, "observed order {o:.2} (>= 0.8)");
}

/// The non-convex torus: the table is information (the silhouette band converges more
/// slowly); only sanity is asserted (errors finite, the finest mean error below 1%).
#[test]
fn torus_8k_table() {
    let (mesh, sc) = load("torus_8k");
    let rows = table(&mesh, &sc, &[24, 48, 96]);
    print_table("torus_8k", &rows);
    assert!(rows.iter().all(|r| r.2.is_finite() && r.3.is_finite()));
    assert!(rows[2].4 < 0.01, "{rows:?}");
}
