//! Spatio-temporal contours (`render::st_contours`): the two exact properties of the
//! distance (an unchanged field gives 0; with an extinction independent of the value, a
//! field shifted by δ gives |δ| on every covered pixel), on a non-convex mesh, with the eye
//! inside, clipped, for point and cell fields; the distance against an independent fine
//! quadrature of the ray's weighted values; the scene key's checks; the command line's
//! `--st-contours` files and lines.

use crate::common::bin::{expect_error, expect_ok, repo, run, Scratch};
use crate::common::images::{npy_f32, npy_header, png_rgba};
use crate::common::*;
use glam::DVec3;
use tetcast::integrate::{Recorder, SegmentSink};
use tetcast::render::st_contours::{st_distance, value_distributions};
use tetcast::scene::Scene;
use tetcast::traverse::{RaySource, Scalars, TraceStats, Tracer};
use tetcast::Mesh;

const OUTSIDE: &str = r#"{"projection":"perspective","eye":[3.0,-2.0,2.5],"target":[0.75,0.6,0.5],"up":[0,0,1],"fov_y_deg":40}"#;
const INSIDE: &str = r#"{"projection":"perspective","eye":[0.3,0.33,0.6],"target":[1.2,1.0,0.5],"up":[0,0,1],"fov_y_deg":80}"#;

/// Opacity 0.3 at every value (colour varies): the extinction does not depend on the value.
fn flat_opacity_tf() -> OracleTf {
    OracleTf {
        points: vec![
            [-10.0, 0.2, 0.3, 0.9, 0.3],
            [3.0, 0.9, 0.9, 0.2, 0.3],
            [10.0, 0.9, 0.5, 0.1, 0.3],
        ],
        unit: 0.5,
        attenuation: false,
    }
}

/// A Kuhn grid with a hole through it (non-convex; some rays pass through the hole).
fn holed() -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    kuhn_grid((6, 5, 4), 0.25, DVec3::ZERO, |i, j, _| {
        !(2..4).contains(&i) || !(2..3).contains(&j)
    })
}

fn scene(camera: &str, tf: &OracleTf, field: &str, extra: &str) -> Scene {
    Scene::from_json_str(&scene_json(40, 32, camera, field, tf, extra)).unwrap()
}

fn mesh_with(pts: &[[f64; 3]], tets: &[[u32; 4]], point: &[f64], cell: &[f64]) -> Mesh {
    let mut m = Mesh::from_arrays(pts, tets).unwrap();
    m.add_point_field("p", 1, point).unwrap();
    m.add_cell_field("c", 1, cell).unwrap();
    m
}

/// Checks the two exact properties for `field` of the scene's camera and clipping.
fn check_properties(camera: &str, field: &str, extra: &str) {
    let (pts, tets) = holed();
    let f = lin_field(&pts);
    let fc: Vec<f64> = (0..tets.len())
        .map(|i| 1.0 + (i as f64 * 0.37).sin())
        .collect();
    let delta = 0.37;
    let a = mesh_with(&pts, &tets, &f, &fc);
    let shifted: Vec<f64> = f.iter().map(|v| v + delta).collect();
    let shifted_c: Vec<f64> = fc.iter().map(|v| v + delta).collect();
    let b = mesh_with(&pts, &tets, &shifted, &shifted_c);
    let sc = scene(camera, &flat_opacity_tf(), field, extra);
    let da = value_distributions(&a, &sc, 48).unwrap();
    let da2 = value_distributions(&a, &sc, 48).unwrap();
    let db = value_distributions(&b, &sc, 48).unwrap();
    assert_eq!(da.stats.lost_rays, 0);
    let same = st_distance(&da, &da2).unwrap();
    let moved = st_distance(&da, &db).unwrap();
    let (mut covered, mut empty) = (0, 0);
    for (i, (&z, &d)) in same.iter().zip(&moved).enumerate() {
        if z.is_nan() {
            empty += 1;
            assert!(
                d.is_nan(),
                "pixel {i}: covered in the shifted step only ({d})"
            );
            continue;
        }
        covered += 1;
        assert_eq!(z, 0.0, "pixel {i}: the same field gives distance {z}");
        assert!(
            (d as f64 - delta).abs() < 1e-5,
            "pixel {i}: a shift by {delta} gives distance {d}"
        );
    }
    assert!(covered > 200, "{covered} covered pixels");
    if camera == OUTSIDE {
        assert!(
            empty > 50,
            "{empty} empty pixels (around the mesh, the hole)"
        );
    }
}

#[test]
fn an_unchanged_field_gives_zero_and_a_shift_its_size() {
    check_properties(OUTSIDE, "p", "");
    check_properties(OUTSIDE, "c", "");
    check_properties(INSIDE, "p", "");
    check_properties(
        OUTSIDE,
        "p",
        r#","clip_planes":[{"origin":[0.7,0.6,0.5],"normal":[1,0.2,0]}]"#,
    );
}

#[test]
fn a_value_dependent_opacity_does_not_shift_the_distance() {
    // The property needs an extinction independent of the value: with the test transfer
    // function (opacity rising with the value) the same shift moves the weights, and the
    // distance differs from δ somewhere (the check above can fail).
    let (pts, tets) = holed();
    let f = lin_field(&pts);
    let fc = vec![1.0; tets.len()];
    let a = mesh_with(&pts, &tets, &f, &fc);
    let shifted: Vec<f64> = f.iter().map(|v| v + 0.37).collect();
    let b = mesh_with(&pts, &tets, &shifted, &fc);
    let sc = scene(OUTSIDE, &test_tf(), "p", "");
    let d = st_distance(
        &value_distributions(&a, &sc, 48).unwrap(),
        &value_distributions(&b, &sc, 48).unwrap(),
    )
    .unwrap();
    let off = d
        .iter()
        .filter(|x| x.is_finite() && (**x as f64 - 0.37).abs() > 1e-3)
        .count();
    assert!(off > 20, "{off} pixels differ from the shift");
}

/// The distance of a field from the zero field is the ray's mass-weighted mean |s|: that
/// mean by a fine midpoint rule along the recorded segments (weights κ·T), independent of
/// the atoms' inversion of the mass.
#[test]
fn the_distance_from_zero_is_the_weighted_mean_value() {
    let (pts, tets) = holed();
    let f: Vec<f64> = smooth_field(&pts);
    let a = mesh_with(&pts, &tets, &vec![0.0; pts.len()], &vec![0.0; tets.len()]);
    let b = mesh_with(&pts, &tets, &f, &vec![0.0; tets.len()]);
    let tf = flat_opacity_tf();
    let sc = scene(OUTSIDE, &tf, "p", "");
    let n = 1024;
    let d = st_distance(
        &value_distributions(&a, &sc, n).unwrap(),
        &value_distributions(&b, &sc, n).unwrap(),
    )
    .unwrap();
    // Opacity 0.3 per unit distance 0.5 (slab model): κ = −ln(0.7)/0.5.
    let kappa = -(0.7f64).ln() / 0.5;
    let tracer = Tracer::new(&b, Scalars::Point(&f)).unwrap();
    let mut checked = 0;
    for (row, col) in [(16, 20), (10, 14), (20, 26), (5, 20), (26, 12), (14, 30)] {
        let ray = sc.camera.ray_at(row, col, 0.5, 0.5);
        let mut rec = Recorder::default();
        let mut scratch = Default::default();
        tracer.trace_ray(&ray, &mut rec, &mut scratch, &mut TraceStats::default());
        rec.pass_end();
        let (mut t_acc, mut mass, mut moment) = (1.0f64, 0.0f64, 0.0f64);
        for s in &rec.segments {
            let k = 400;
            let dt = s.length() / k as f64;
            for j in 0..k {
                let t = s.t0 + (j as f64 + 0.5) * dt;
                let dm = t_acc * (1.0 - (-kappa * dt).exp());
                t_acc *= (-kappa * dt).exp();
                mass += dm;
                moment += dm * s.scalar_at(t).abs();
            }
        }
        let got = d[(row * 40 + col) as usize] as f64;
        if mass == 0.0 {
            assert!(got.is_nan(), "({row}, {col}) misses the mesh: {got}");
            continue;
        }
        let want = moment / mass;
        assert!(
            (got - want).abs() < 2e-3 * want.max(1.0),
            "({row}, {col}): {got} vs the quadrature's {want}"
        );
        checked += 1;
    }
    assert!(checked >= 4, "{checked} pixels checked");
}

#[test]
fn bad_st_contours_settings_are_one_line_errors() {
    let tf = test_tf();
    for (extra, frag) in [
        (r#","st_contours":{"levels":[1, "x"]}"#, "st_contours"),
        (r#","st_contours":{"width":0}"#, "st_contours.width"),
        (r#","st_contours":{"color":[2,0,0]}"#, "st_contours.color"),
        (r#","st_contours":{"samples":0}"#, "st_contours.samples"),
        (
            r#","st_contours":{"samples":100000}"#,
            "st_contours.samples",
        ),
        (r#","st_contours":{"level":[1]}"#, "level"),
    ] {
        let e = Scene::from_json_str(&scene_json(8, 8, OUTSIDE, "p", &tf, extra))
            .unwrap_err()
            .to_string();
        assert!(e.contains(frag), "{extra}: {e}");
        assert!(!e.contains('\n'), "{e}");
    }
}

/// A series of three steps of the committed sphere (the second the first plus a shift
/// growing with x, the third the same as the second): `--st-contours` writes the distance
/// of each pair under the pair's first step, and the scene's lines are drawn on the frame
/// that ends the pair.
#[test]
fn the_command_line_writes_each_pairs_distance_and_draws_its_lines() {
    let d = Scratch::new("st-contours");
    let raw = tetcast::io::read_mesh(std::path::Path::new(&repo("meshes/sphere_5k.vtu"))).unwrap();
    let field = raw.point_fields[0].name.clone();
    let delta = 0.1;
    let mut shifted = raw.clone();
    let comps = shifted.point_fields[0].components;
    for (i, v) in shifted.point_fields[0].values.iter_mut().enumerate() {
        let x = raw.points[i / comps][0];
        *v += delta * (x + 1.0).clamp(0.0, 2.0) / 2.0;
    }
    let enc = tetcast::io::vtu_write::VtuEncoding::Ascii;
    tetcast::io::vtu_write::write_vtu(&d.path("a.vtu"), &raw, enc).unwrap();
    tetcast::io::vtu_write::write_vtu(&d.path("b.vtu"), &shifted, enc).unwrap();
    std::fs::write(
        d.path("s.pvd"),
        r#"<?xml version="1.0"?>
<VTKFile type="Collection" version="0.1"><Collection>
<DataSet timestep="0" file="a.vtu"/><DataSet timestep="1" file="b.vtu"/><DataSet timestep="2" file="b.vtu"/>
</Collection></VTKFile>"#,
    )
    .unwrap();
    let camera = r#"{"projection":"perspective","eye":[2.916,-2.43,1.944],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30}"#;
    let tf = r#"{"points":[[-5,0.1,0.2,0.9,0.4],[5,0.9,0.3,0.1,0.4]],"unit_distance":0.5}"#;
    let scene = |extra: &str| {
        format!(
            r#"{{"image":{{"width":64,"height":48}},"camera":{camera},"field":"{field}","transfer_function":{tf}{extra}}}"#
        )
    };
    std::fs::write(d.path("plain.json"), scene("")).unwrap();
    std::fs::write(
        d.path("lines.json"),
        scene(r#","st_contours":{"levels":[0.05],"color":[1,0,0],"width":2}"#),
    )
    .unwrap();
    let pvd = d.arg("s.pvd");
    let out = run(&[
        "render",
        &pvd,
        "--scene",
        &d.arg("plain.json"),
        "-q",
        "-o",
        &d.arg("p_%d.png"),
        "--st-contours",
        &d.arg("d_%d.npy"),
    ]);
    expect_ok(&out);
    let files = d.entries();
    assert!(files.contains(&"d_0.npy".to_string()), "{files:?}");
    assert!(files.contains(&"d_1.npy".to_string()), "{files:?}");
    assert!(!files.contains(&"d_2.npy".to_string()), "{files:?}");
    let bytes = std::fs::read(d.path("d_0.npy")).unwrap();
    assert!(
        npy_header(&bytes).contains("(48, 64)"),
        "{}",
        npy_header(&bytes)
    );
    let d0 = npy_f32(&bytes);
    let d1 = npy_f32(&std::fs::read(d.path("d_1.npy")).unwrap());
    let covered = d0.iter().filter(|x| !x.is_nan()).count();
    assert!(covered > 500, "{covered}");
    let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
    for (a, b) in d0.iter().zip(&d1) {
        if a.is_nan() {
            assert!(b.is_nan());
            continue;
        }
        // The shift lies in [0, δ] everywhere, so does the distance (a shift of every
        // atom by at most δ moves the sorted atoms by at most δ).
        assert!(*a >= 0.0 && *a as f64 <= delta + 1e-6, "{a}");
        (lo, hi) = (lo.min(*a), hi.max(*a));
        assert_eq!(*b, 0.0, "the last two steps are the same");
    }
    assert!(
        lo < 0.04 && hi > 0.06,
        "the distance spans the level: [{lo}, {hi}]"
    );
    let out = run(&[
        "render",
        &pvd,
        "--scene",
        &d.arg("lines.json"),
        "-q",
        "-o",
        &d.arg("l_%d.png"),
    ]);
    expect_ok(&out);
    // Frame 0 ends no pair, frame 2 a pair of distance 0: no lines; frame 1 has them.
    assert_eq!(png_rgba(&d.path("l_0.png")), png_rgba(&d.path("p_0.png")));
    assert_eq!(png_rgba(&d.path("l_2.png")), png_rgba(&d.path("p_2.png")));
    let (l1, p1) = (
        png_rgba(&d.path("l_1.png")).2,
        png_rgba(&d.path("p_1.png")).2,
    );
    let red = l1
        .chunks(4)
        .zip(p1.chunks(4))
        .filter(|(l, p)| l != p && l[0] > 200 && l[1] < 60)
        .count();
    assert!(red > 20, "{red} pixels of the red line");

    // One step: --st-contours is refused.
    let e = expect_error(
        &run(&[
            "render",
            &d.arg("a.vtu"),
            "--scene",
            &d.arg("plain.json"),
            "-o",
            &d.arg("one.png"),
            "--st-contours",
            &d.arg("x.npy"),
        ]),
        &["--st-contours", "series"],
    );
    assert!(!e.trim().contains('\n'), "{e}");
    // One step of the series selected, or one name for several pairs: refused before any
    // work, nothing written.
    let (scene, one_png, one_npy) = (
        d.arg("plain.json"),
        d.arg("one_%d.png"),
        d.arg("one_%d.npy"),
    );
    let (two_png, same) = (d.arg("two_%d.png"), d.arg("same.npy"));
    for (args, frags) in [
        (
            vec!["-o", &one_png, "--steps", "1", "--st-contours", &one_npy],
            vec!["--st-contours", "1 step"],
        ),
        (
            vec!["-o", &two_png, "--st-contours", &same],
            vec!["--st-contours", "2 pairs", "%d"],
        ),
    ] {
        let mut all = vec!["render", &pvd, "--scene", &scene];
        all.extend(args);
        expect_error(&run(&all), &frags);
    }
    let files = d.entries();
    assert!(
        !files
            .iter()
            .any(|f| f.starts_with("one_") || f.starts_with("two_") || f == "same.npy"),
        "{files:?}"
    );
}
