//! Compositing modes against the brute-force oracle and analytic cases: MIP, average,
//! X-ray, first-hit isosurfaces with Blinn–Phong shading, back-to-front equivalence, depth.

use crate::common;

use common::images::max_channel_diff;
use common::*;
use glam::DVec3;
use tetcast::mesh::gradient::Gradients;
use tetcast::render::{render, RenderOptions, RenderOutput};
use tetcast::scene::Scene;
use tetcast::Mesh;

/// Oracle colour/opacity of a single scalar: TF colour and opacity `a` linear between points.
fn oracle_mapped(t: &OracleTf, s: f64) -> [f64; 4] {
    let p = &t.points;
    let n = p.len();
    let at = |i: usize| [p[i][1], p[i][2], p[i][3], p[i][4]];
    let v = if s <= p[0][0] {
        at(0)
    } else if s >= p[n - 1][0] {
        at(n - 1)
    } else {
        let i = (0..n - 1)
            .find(|&i| s >= p[i][0] && s < p[i + 1][0])
            .unwrap();
        let w = (s - p[i][0]) / (p[i + 1][0] - p[i][0]);
        let (a, b) = (at(i), at(i + 1));
        [0, 1, 2, 3].map(|k| a[k] + (b[k] - a[k]) * w)
    };
    [v[0] * v[3], v[1] * v[3], v[2] * v[3], v[3]]
}

struct Setup {
    pts: Vec<[f64; 3]>,
    tets: Vec<[u32; 4]>,
    s: Vec<f64>,
    mesh: Mesh,
}

fn setup(non_convex: bool) -> Setup {
    let keep =
        move |i: usize, j: usize, _k: usize| !non_convex || !(i == 2 && j == 2 || i == 4 && j == 0);
    let (mut pts, tets) = kuhn_grid((5, 5, 3), 0.25, DVec3::new(-0.6, -0.6, -0.4), keep);
    jitter(
        &mut pts,
        DVec3::new(-0.6, -0.6, -0.4),
        DVec3::new(0.65, 0.65, 0.35),
        0.25,
        if non_convex { 0.0 } else { 0.3 },
        3,
    );
    let s = smooth_field(&pts);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("s", 1, &s).unwrap();
    Setup { pts, tets, s, mesh }
}

fn run(m: &Mesh, json: &str) -> (Scene, RenderOutput) {
    let scene = Scene::from_json_str(json).unwrap();
    let out = render(
        m,
        &scene,
        &RenderOptions {
            depth: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(out.stats.lost_rays, 0);
    (scene, out)
}

const CAMS: [&str; 3] = [
    r#"{"projection":"perspective","eye":[2.0,-1.6,1.3],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":45}"#,
    r#"{"projection":"orthographic","eye":[0.025,0.025,3],"target":[0.025,0.025,0],"up":[0,1,0],"height":1.5}"#,
    r#"{"projection":"perspective","eye":[0.1,0.05,0.0],"target":[1,0.3,0.2],"up":[0,0,1],"fov_y_deg":80}"#,
];

#[test]
fn mip_average_xray_match_the_oracle() {
    for nc in [false, true] {
        let st = setup(nc);
        let t = test_tf();
        for cam in CAMS {
            for mode in ["mip", "average", "xray"] {
                let json = scene_json(20, 16, cam, "s", &t, &format!(r#","mode":"{mode}""#));
                let (scene, out) = run(&st.mesh, &json);
                let vals = out.values.as_ref().unwrap();
                let mut covered = 0;
                for r in 0..16 {
                    for c in 0..20 {
                        let ray = scene.camera.ray(r, c);
                        let iv = merge(&clip_all(&st.pts, &st.tets, Some(&st.s), None, &ray));
                        let k = (r * 20 + c) as usize;
                        let got_v = vals[k] as f64;
                        let got = out.image.get(r, c);
                        if iv.is_empty() {
                            assert!(
                                got_v.is_nan() && got == [0.0; 4],
                                "{mode}: miss expected at ({r},{c}), got {got_v}"
                            );
                            continue;
                        }
                        covered += 1;
                        let (want_v, want) = match mode {
                            "mip" => {
                                let m = iv
                                    .iter()
                                    .map(|i| i.s0.max(i.s1))
                                    .fold(f64::NEG_INFINITY, f64::max);
                                (m, oracle_mapped(&t, m))
                            }
                            "average" => {
                                let l: f64 = iv.iter().map(|i| i.t1 - i.t0).sum();
                                let a = iv
                                    .iter()
                                    .map(|i| 0.5 * (i.s0 + i.s1) * (i.t1 - i.t0))
                                    .sum::<f64>()
                                    / l;
                                (a, oracle_mapped(&t, a))
                            }
                            _ => {
                                let mut tau = 0.0;
                                for i in &iv {
                                    let n = 400;
                                    for q in 0..n {
                                        let s = i.s0 + (i.s1 - i.s0) * (q as f64 + 0.5) / n as f64;
                                        tau += t.eval(s).1 * (i.t1 - i.t0) / n as f64;
                                    }
                                }
                                let a = 1.0 - (-tau).exp();
                                (tau, [a, a, a, a])
                            }
                        };
                        assert!(
                            (got_v - want_v).abs() < 1e-4 * (1.0 + want_v.abs()),
                            "{mode} value at ({r},{c}): {got_v} vs {want_v}"
                        );
                        for k in 0..4 {
                            assert!(
                                (got[k] as f64 - want[k]).abs() < 1e-4,
                                "{mode} pixel ({r},{c}) ch {k}: {} vs {}",
                                got[k],
                                want[k]
                            );
                        }
                    }
                }
                assert!(covered > 30, "{mode}: {covered} pixels covered");
            }
        }
    }
}

#[test]
fn iso_first_hit_matches_the_oracle() {
    for nc in [false, true] {
        let st = setup(nc);
        let t = test_tf();
        for cam in CAMS {
            let v = 3.4;
            let json = scene_json(
                20,
                16,
                cam,
                "s",
                &t,
                &format!(r#","mode":"iso","isovalue":{v}"#),
            );
            let (scene, out) = run(&st.mesh, &json);
            let vals = out.values.as_ref().unwrap();
            let mut hits = 0;
            for r in 0..16 {
                for c in 0..20 {
                    let ray = scene.camera.ray(r, c);
                    let iv = merge(&clip_all(&st.pts, &st.tets, Some(&st.s), None, &ray));
                    let mut want = f64::NAN;
                    for i in &iv {
                        if (i.s0 - v) * (i.s1 - v) <= 0.0 && i.s0 != i.s1 {
                            want = i.t0 + (v - i.s0) / (i.s1 - i.s0) * (i.t1 - i.t0);
                            break;
                        }
                    }
                    let got = vals[(r * 20 + c) as usize] as f64;
                    if want.is_nan() {
                        assert!(got.is_nan(), "iso: no hit expected at ({r},{c}), got {got}");
                    } else {
                        hits += 1;
                        assert!(
                            (got - want).abs() < 1e-5,
                            "iso t at ({r},{c}): {got} vs {want}"
                        );
                        assert!((out.image.get(r, c)[3] - 1.0).abs() < 1e-6);
                        // The depth output of an opaque surface is its distance.
                        assert!(
                            (out.depth.as_ref().unwrap()[(r * 20 + c) as usize] as f64 - want)
                                .abs()
                                < 1e-5
                        );
                    }
                }
            }
            assert!(hits > 20, "{hits} hits");
        }
    }
}

#[test]
fn analytic_linear_field_along_x() {
    // s = x on [0,1]^3, viewed along +x: MIP = 1, average = 0.5, iso at v hits x = v at
    // t = v - x_eye, and the gradient is exactly (1, 0, 0).
    let (pts, tets) = kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |_, _, _| true);
    let s: Vec<f64> = pts.iter().map(|p| p[0]).collect();
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("s", 1, &s).unwrap();
    let t = OracleTf {
        points: vec![[0.0, 1.0, 1.0, 1.0, 0.5], [1.0, 1.0, 1.0, 1.0, 0.5]],
        unit: 1.0,
        attenuation: false,
    };
    let cam = r#"{"projection":"orthographic","eye":[-2,0.5,0.5],"target":[1,0.5,0.5],"up":[0,0,1],"height":0.8}"#;
    let (_, mip) = run(&mesh, &scene_json(8, 8, cam, "s", &t, r#","mode":"mip""#));
    let (_, avg) = run(
        &mesh,
        &scene_json(8, 8, cam, "s", &t, r#","mode":"average""#),
    );
    let (_, iso) = run(
        &mesh,
        &scene_json(8, 8, cam, "s", &t, r#","mode":"iso","isovalue":0.3"#),
    );
    for k in 0..64 {
        assert_eq!(mip.values.as_ref().unwrap()[k], 1.0);
        assert!((avg.values.as_ref().unwrap()[k] - 0.5).abs() < 1e-12);
        assert!((iso.values.as_ref().unwrap()[k] as f64 - 2.3).abs() < 1e-6);
    }
    let g = Gradients::compute(&mesh, &s, true);
    for v in g.cell.iter().chain(g.vertex.as_ref().unwrap()) {
        assert!((*v - DVec3::X).length() < 1e-12, "{v}");
    }
    // A jittered grid with a linear field: per-tet gradients still exact.
    let (mut p2, t2) = kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |_, _, _| true);
    jitter(&mut p2, DVec3::ZERO, DVec3::ONE, 0.25, 0.3, 1);
    let m2 = Mesh::from_arrays(&p2, &t2).unwrap();
    let s2: Vec<f64> = p2.iter().map(|p| p[0] - 2.0 * p[1] + 3.0 * p[2]).collect();
    for v in Gradients::compute(&m2, &s2, false).cell {
        assert!((v - DVec3::new(1.0, -2.0, 3.0)).length() < 1e-9);
    }
}

#[test]
fn plane_isosurface_shading_matches_blinn_phong() {
    // s = x + y: the isosurface is the plane x + y = v with normal (1,1,0)/√2. Viewed along
    // +x with a headlight (L = V = (−1,0,0)), n·L = n·H = 1/√2 for the viewer-facing normal.
    let (pts, tets) = kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |_, _, _| true);
    let s: Vec<f64> = pts.iter().map(|p| p[0] + p[1]).collect();
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("s", 1, &s).unwrap();
    let t = OracleTf {
        points: vec![[0.0, 0.5, 0.5, 0.5, 1.0], [2.0, 0.5, 0.5, 0.5, 1.0]],
        unit: 1.0,
        attenuation: false,
    };
    let (ka, kd, ks, sh) = (0.1, 0.6, 0.3, 8.0);
    for gradient in ["cell", "smooth"] {
        let extra = format!(
            r#","mode":"iso","isosurfaces":[{{"value":1.0,"color":[0.8,0.4,0.2],"opacity":1}}],"shading":{{"ambient":{ka},"diffuse":{kd},"specular":{ks},"shininess":{sh},"gradient":"{gradient}"}}"#
        );
        let cam = r#"{"projection":"orthographic","eye":[-2,0.5,0.5],"target":[1,0.5,0.5],"up":[0,0,1],"height":0.8}"#;
        let (_, out) = run(&mesh, &scene_json(8, 8, cam, "s", &t, &extra));
        let c = 0.5f64.sqrt();
        let want = [0.8, 0.4, 0.2].map(|x| x * (ka + kd * c) + ks * c.powf(sh));
        for p in &out.image.pixels {
            for k in 0..3 {
                assert!(
                    (p[k] as f64 - want[k]).abs() < 1e-6,
                    "{gradient}: {p:?} vs {want:?}"
                );
            }
            assert_eq!(p[3], 1.0);
        }
    }
}

#[test]
fn transparent_isosurfaces_with_dvr() {
    // Two transparent surfaces composited with the volume: compare with the oracle by
    // splitting the merged intervals at the crossings.
    let st = setup(true);
    let t = test_tf();
    let cam = CAMS[0];
    let extra = r#","isosurfaces":[{"value":2.5,"color":[1,0,0],"opacity":0.3},{"value":4.0,"color":[0,0,1],"opacity":0.5}],"shading":{"ambient":1.0,"diffuse":0.0,"specular":0.0}"#;
    let (scene, out) = run(&st.mesh, &scene_json(20, 16, cam, "s", &t, extra));
    let mut checked = 0;
    for r in 0..16 {
        for c in 0..20 {
            let ray = scene.camera.ray(r, c);
            let iv = merge(&clip_all(&st.pts, &st.tets, Some(&st.s), None, &ray));
            // Oracle: midpoint rule; surfaces composited where s crosses them inside an interval.
            let (mut col, mut tr) = ([0.0f64; 3], 1.0f64);
            for i in &iv {
                let n = ((i.t1 - i.t0) / 2e-4).ceil().max(1.0) as usize;
                let dt = (i.t1 - i.t0) / n as f64;
                for q in 0..n {
                    let sa = i.s0 + (i.s1 - i.s0) * q as f64 / n as f64;
                    let sb = i.s0 + (i.s1 - i.s0) * (q + 1) as f64 / n as f64;
                    let sm = 0.5 * (sa + sb);
                    for (v, rgb, op) in [(2.5, [1.0, 0.0, 0.0], 0.3), (4.0, [0.0, 0.0, 1.0], 0.5)] {
                        if (sa - v) * (sb - v) < 0.0 && (sa < v) != (sm < v) {
                            for k in 0..3 {
                                col[k] += tr * rgb[k] * op;
                            }
                            tr *= 1.0 - op;
                        }
                    }
                    let (rgb, kap) = t.eval(sm);
                    let a = 1.0 - (-kap * dt).exp();
                    for k in 0..3 {
                        col[k] += tr * rgb[k] * a;
                    }
                    tr *= 1.0 - a;
                    for (v, rgb, op) in [(2.5, [1.0, 0.0, 0.0], 0.3), (4.0, [0.0, 0.0, 1.0], 0.5)] {
                        if (sa - v) * (sb - v) < 0.0 && (sa < v) == (sm < v) {
                            for k in 0..3 {
                                col[k] += tr * rgb[k] * op;
                            }
                            tr *= 1.0 - op;
                        }
                    }
                }
            }
            let got = out.image.get(r, c);
            for k in 0..3 {
                assert!(
                    (got[k] as f64 - col[k]).abs() < 2e-3,
                    "({r},{c}) ch {k}: {} vs {}",
                    got[k],
                    col[k]
                );
            }
            assert!((got[3] as f64 - (1.0 - tr)).abs() < 2e-3);
            checked += 1;
        }
    }
    assert_eq!(checked, 320);
}

#[test]
fn back_to_front_equals_front_to_back() {
    for nc in [false, true] {
        let st = setup(nc);
        let t = test_tf();
        for cam in CAMS {
            let (_, a) = run(&st.mesh, &scene_json(20, 16, cam, "s", &t, ""));
            let (_, b) = run(
                &st.mesh,
                &scene_json(20, 16, cam, "s", &t, r#","order":"back_to_front""#),
            );
            let max = max_channel_diff(&a.image, &b.image);
            assert!(max <= 1e-5, "max diff {max}");
            assert!(a.image.pixels.iter().any(|p| p[3] > 0.1));
        }
    }
}

#[test]
fn depth_of_constant_medium() {
    // κ constant: α(t) = 1 − exp(−κ (t − t_entry)), so α = 0.5 at t_entry + ln 2 / κ.
    let (pts, tets) = kuhn_grid((2, 2, 2), 0.5, DVec3::ZERO, |_, _, _| true);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("s", 1, &vec![1.0; pts.len()]).unwrap();
    let t = OracleTf {
        points: vec![[0.0, 1.0, 1.0, 1.0, 0.9], [2.0, 1.0, 1.0, 1.0, 0.9]],
        unit: 1.0,
        attenuation: true,
    };
    let cam = r#"{"projection":"orthographic","eye":[0.5,0.5,3],"target":[0.5,0.5,0],"up":[0,1,0],"height":0.5}"#;
    let (_, out) = run(&mesh, &scene_json(4, 4, cam, "s", &t, ""));
    let want = 2.0 + 2f64.ln() / 0.9;
    for d in out.depth.unwrap() {
        assert!((d as f64 - want).abs() < 1e-6, "{d} vs {want}");
    }
}

#[test]
fn mode_errors() {
    let (pts, tets) = kuhn_grid((1, 1, 1), 1.0, DVec3::ZERO, |_, _, _| true);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_cell_field("c", 1, &[1.0; 6]).unwrap();
    let t = test_tf();
    let scene = Scene::from_json_str(&scene_json(
        4,
        4,
        CAMS[0],
        "c",
        &t,
        r#","mode":"iso","isovalue":1"#,
    ))
    .unwrap();
    let e = render(&mesh, &scene, &RenderOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("cell field") && e.contains("point field"), "{e}");
    for (extra, want) in [
        (r#","mode":"iso""#, "needs 'isovalue'"),
        (r#","isovalue":1"#, "isovalue"),
        (r#","mode":"mip","shading":{}"#, "shading"),
        (r#","order":"back_to_front","shading":{}"#, "order"),
        (
            r#","mode":"iso","isosurfaces":[{"value":1,"opacity":2}]"#,
            "isosurfaces[0].opacity",
        ),
        (r#","shading":{"gradient":"wobbly"}"#, "shading.gradient"),
        (
            r#","shading":{"lights":[{"direction":[0,0,0]}]}"#,
            "shading.lights[0].direction",
        ),
        (r#","depth_threshold":1.0"#, "depth_threshold"),
    ] {
        let e = Scene::from_json_str(&scene_json(4, 4, CAMS[0], "c", &t, extra))
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "expected '{want}' in {e}");
    }
    // MIP on a cell field: the largest cell value crossed.
    let mut m2 = Mesh::from_arrays(&pts, &tets).unwrap();
    m2.add_cell_field("c", 1, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
        .unwrap();
    let (_, out) = run(
        &m2,
        &scene_json(
            6,
            6,
            r#"{"projection":"orthographic","eye":[0.5,0.5,3],"target":[0.5,0.5,0],"up":[0,1,0],"height":0.9}"#,
            "c",
            &t,
            r#","mode":"mip""#,
        ),
    );
    let v = out.values.unwrap();
    assert!(v.iter().all(|x| [1.0, 2.0, 3.0, 4.0, 5.0, 6.0].contains(x)));
    assert!(v.iter().any(|&x| x != v[0]));
}
