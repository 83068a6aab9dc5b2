//! Analytic cases: constant fields (α = 1 − exp(−κL)), steps in the transfer function,
//! linear fields with known integrals, Riemann convergence, early termination.

use crate::common;

use common::*;
use glam::DVec3;
use tetcast::integrate::{ExactDvr, RiemannDvr, SegmentSink};
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::transfer::{OpacityModel, TransferFunction};
use tetcast::traverse::{Ray, Scalars, TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

fn unit_cube(n: usize) -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    kuhn_grid((n, n, n), 1.0 / n as f64, DVec3::ZERO, |_, _, _| true)
}

fn trace_with<S: SegmentSink>(mesh: &Mesh, s: &[f64], ray: &Ray, sink: &mut S) -> TraceStats {
    let mut st = TraceStats::default();
    Tracer::new(mesh, Scalars::Point(s)).unwrap().trace(
        ray,
        sink,
        &mut TraceScratch::default(),
        &mut st,
    );
    st
}

#[test]
fn constant_field_opacity_is_one_minus_exp_kappa_l() {
    let (pts, tets) = unit_cube(3);
    let mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    let s = vec![0.5; pts.len()];
    for (a, model) in [
        (0.3, OpacityModel::Slab),
        (0.8, OpacityModel::Attenuation),
        (0.999, OpacityModel::Slab),
    ] {
        let tf = TransferFunction::from_points(
            &[[0.0, 0.2, 0.4, 0.6, a], [1.0, 0.2, 0.4, 0.6, a]],
            0.7,
            model,
            "tf",
        )
        .unwrap();
        let kappa = match model {
            OpacityModel::Slab => -(1.0f64 - a).ln() / 0.7,
            OpacityModel::Attenuation => a / 0.7,
        };
        // Rays along the axis (L = 1), along the main diagonal through vertices (L = √3) and
        // oblique (L from the slab test).
        let rays = [
            (Ray::new(DVec3::new(0.3, 0.4, -1.0), DVec3::Z), 1.0),
            (
                Ray::new(DVec3::new(1.0 / 3.0, 2.0 / 3.0, 2.0), -DVec3::Z),
                1.0,
            ),
            (Ray::new(DVec3::splat(-1.0), DVec3::ONE), 3f64.sqrt()),
            (
                Ray::new(DVec3::new(-0.5, 0.5, 0.5), DVec3::new(1.0, 0.2, -0.1)),
                1.0 * DVec3::new(1.0, 0.2, -0.1).length(),
            ),
        ];
        for (ray, l) in rays {
            let mut dvr = ExactDvr::new(&tf, 1.0);
            let st = trace_with(&mesh, &s, &ray, &mut dvr);
            assert_eq!(st.lost_rays, 0);
            let want = 1.0 - (-kappa * l).exp();
            let got = dvr.acc.alpha();
            assert!(
                (got - want).abs() < 1e-12,
                "alpha {got} vs {want} (a {a}, L {l})"
            );
            for (k, c) in [0.2, 0.4, 0.6].iter().enumerate() {
                assert!((dvr.acc.color[k] - c * want).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn step_in_the_transfer_function() {
    // s = x; κ = 0 below s = 0.6, κ = 2 above (a step: two points at s = 0.6). A ray along x
    // through the cube has α = 1 − exp(−2 · 0.4).
    let (pts, tets) = unit_cube(4);
    let mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    let s: Vec<f64> = pts.iter().map(|p| p[0]).collect();
    let tf = TransferFunction::from_points(
        &[
            [0.0, 1.0, 0.0, 0.0, 0.0],
            [0.6, 1.0, 0.0, 0.0, 0.0],
            [0.6, 0.0, 1.0, 0.0, 1.0],
            [1.0, 0.0, 1.0, 0.0, 1.0],
        ],
        0.5,
        OpacityModel::Attenuation,
        "tf",
    )
    .unwrap();
    for dir in [1.0, -1.0] {
        let ray = Ray::new(DVec3::new(0.5 - 1.5 * dir, 0.37, 0.61), DVec3::X * dir);
        let mut dvr = ExactDvr::new(&tf, 1.0);
        trace_with(&mesh, &s, &ray, &mut dvr);
        let want = 1.0 - (-0.8f64).exp();
        assert!(
            (dvr.acc.alpha() - want).abs() < 1e-12,
            "{} vs {want}",
            dvr.acc.alpha()
        );
        assert!(dvr.acc.color[0].abs() < 1e-15 && (dvr.acc.color[1] - want).abs() < 1e-12);
    }
}

#[test]
fn linear_extinction_closed_form() {
    // s = x along a ray in x over [0, 1]; κ(s) = 3s (attenuation, unit 1); colour constant
    // white: α = 1 − exp(−∫₀¹ 3x dx) = 1 − exp(−1.5). Colour ramp c(s) = s:
    // C = ∫ x · 3x · exp(−1.5 x²) dx = [from the integral] computed here by fine quadrature.
    let (pts, tets) = unit_cube(2);
    let mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    let s: Vec<f64> = pts.iter().map(|p| p[0]).collect();
    let tf = TransferFunction::from_points(
        &[[0.0, 0.0, 1.0, 0.0, 0.0], [1.0, 1.0, 1.0, 0.0, 1.0]],
        1.0 / 3.0,
        OpacityModel::Attenuation,
        "tf",
    )
    .unwrap();
    let ray = Ray::new(DVec3::new(-1.0, 0.3, 0.7), DVec3::X);
    let mut dvr = ExactDvr::new(&tf, 1.0);
    trace_with(&mesh, &s, &ray, &mut dvr);
    assert!((dvr.acc.alpha() - (1.0 - (-1.5f64).exp())).abs() < 1e-12);
    let n = 1_000_000;
    let mut c = 0.0;
    for i in 0..n {
        let x = (i as f64 + 0.5) / n as f64;
        c += x * 3.0 * x * (-1.5 * x * x).exp() / n as f64;
    }
    assert!(
        (dvr.acc.color[0] - c).abs() < 1e-9,
        "{} vs {c}",
        dvr.acc.color[0]
    );
    assert!((dvr.acc.color[1] - (1.0 - (-1.5f64).exp())).abs() < 1e-12);
}

#[test]
fn riemann_converges_to_exact() {
    let (mut pts, tets) = kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |_, _, _| true);
    jitter(&mut pts, DVec3::ZERO, DVec3::ONE, 0.25, 0.3, 5);
    let mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    let s: Vec<f64> = pts
        .iter()
        .map(|p| 1.0 + (4.0 * p[0]).sin() * (3.0 * p[1]).cos() + p[2])
        .collect();
    let tf = TransferFunction::from_points(
        &[
            [0.0, 0.1, 0.2, 0.9, 0.1],
            [1.0, 0.3, 0.9, 0.2, 0.6],
            [2.5, 1.0, 0.3, 0.1, 0.95],
        ],
        0.3,
        OpacityModel::Slab,
        "tf",
    )
    .unwrap();
    let mut r = Rng(3);
    let rays: Vec<Ray> = (0..50)
        .map(|_| {
            let o = DVec3::new(2.0, -1.5, 1.2);
            let t = DVec3::new(r.f64(), r.f64(), r.f64());
            Ray::new(o, t - o)
        })
        .collect();
    let mut errs = Vec::new();
    for step in [0.08, 0.04, 0.02, 0.01, 0.005] {
        let mut err = 0.0f64;
        // Mean absolute error over rays and channels (the max is dominated by where the
        // first sample falls relative to the boundary, which varies with the step).
        for ray in &rays {
            let mut a = ExactDvr::new(&tf, 1.0);
            let mut b = RiemannDvr::new(&tf, step, 1.0);
            trace_with(&mesh, &s, ray, &mut a);
            trace_with(&mesh, &s, ray, &mut b);
            for (x, y) in a.acc.rgba().iter().zip(b.acc.rgba()) {
                err += (x - y).abs() / (4.0 * rays.len() as f64);
            }
        }
        errs.push(err);
    }
    eprintln!("Riemann mean error by step 0.08..0.005: {errs:?}");
    for w in errs.windows(2) {
        assert!(
            w[1] < w[0] * 0.9,
            "error must shrink with the step: {errs:?}"
        );
    }
    // Observed order over the 16x step range at least 0.8.
    let order = (errs[0] / errs[4]).log2() / 4.0;
    assert!(
        order >= 0.8 && errs[4] < 1e-3,
        "order {order}, errors {errs:?}"
    );
}

#[test]
fn early_termination_stops_and_bounds_the_error() {
    let (pts, tets) = unit_cube(6);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("s", 1, &vec![1.0; pts.len()]).unwrap();
    let tf = OracleTf {
        points: vec![[0.0, 1.0, 1.0, 1.0, 0.9], [2.0, 1.0, 1.0, 1.0, 0.9]],
        unit: 0.1,
        attenuation: false,
    };
    let cam = r#"{"projection":"orthographic","eye":[0.5,0.5,3],"target":[0.5,0.5,0],"up":[0,1,0],"height":0.8}"#;
    let full = Scene::from_json_str(&scene_json(8, 8, cam, "s", &tf, "")).unwrap();
    let early = Scene::from_json_str(
        &scene_json(8, 8, cam, "s", &tf, "")
            .replace("\"early_termination\":1.0", "\"early_termination\":0.99"),
    )
    .unwrap();
    let a = render(&mesh, &full, &RenderOptions::default()).unwrap();
    let b = render(&mesh, &early, &RenderOptions::default()).unwrap();
    assert!(
        b.stats.crossings * 2 < a.stats.crossings,
        "{} vs {}",
        b.stats.crossings,
        a.stats.crossings
    );
    for (p, q) in a.image.pixels.iter().zip(&b.image.pixels) {
        assert!(q[3] >= 0.99 && (p[3] - q[3]).abs() <= 0.01);
    }
}

#[test]
fn render_is_deterministic() {
    let (mut pts, tets) = kuhn_grid((5, 5, 5), 0.2, DVec3::ZERO, |_, _, _| true);
    jitter(&mut pts, DVec3::ZERO, DVec3::ONE, 0.2, 0.3, 9);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    let s: Vec<f64> = pts.iter().map(|p| p[0] * 3.0 + p[1]).collect();
    mesh.add_point_field("s", 1, &s).unwrap();
    let tf = OracleTf {
        points: vec![[0.0, 0.0, 0.0, 1.0, 0.1], [4.0, 1.0, 0.0, 0.0, 0.8]],
        unit: 0.5,
        attenuation: false,
    };
    let scene = Scene::from_json_str(&scene_json(40, 30, r#"{"projection":"perspective","eye":[2,-1,1.5],"target":[0.5,0.5,0.5],"up":[0,0,1],"fov_y_deg":40}"#, "s", &tf, "")).unwrap();
    let a = render(&mesh, &scene, &RenderOptions::default()).unwrap();
    for _ in 0..3 {
        let b = render(&mesh, &scene, &RenderOptions::default()).unwrap();
        assert_eq!(a.image, b.image);
    }
}
