//! Opacity presets (PyVista's names), the two-value ramp, the list of evenly spaced
//! opacities, and the log colour scale.
//!
//! Oracles: PyVista's published tables (pyvista/plotting/tools.py,
//! `_opacity_transfer_functions`: `n` bytes at `x = i / (n − 1)`, `255·curve` truncated to an
//! integer), recomputed here from their formulas, and a few values worked by hand; the log
//! scale against a fine midpoint Riemann sum of the emission–absorption integral whose
//! colour and extinction are the *linear-scale* transfer function of the same map evaluated
//! at `log10 s` (the definition of the scale, independent of the subdivision the library
//! uses).

use crate::common;
use glam::DVec3;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::fit::{OpacityPreset, PRESET_TOLERANCE};
use tetcast::scene::Scene;
use tetcast::Mesh;

/// A fitted scene's transfer function over the range [10, 20] with `tf` (the JSON members
/// after `range`).
fn fitted_tf(tf: &str) -> tetcast::transfer::TransferFunction {
    let json = format!(
        r#"{{"image": {{"width": 4, "height": 4}},
        "camera": {{"projection": "orthographic", "eye": [0, 0, -3], "target": [0, 0, 0],
                   "up": [0, 1, 0], "height": 2}},
        "field": "f", "transfer_function": {{"preset": "Cool to Warm", "range": [10, 20]{tf}}}}}"#
    );
    let sc = Scene::from_json_str(&json).unwrap();
    sc.fitted(None).unwrap().transfer_function.clone()
}

/// PyVista's byte table of a preset (the formulas of `_opacity_transfer_functions`), `n`
/// entries.
fn pyvista_table(name: &str, n: usize) -> Vec<u8> {
    let x = |i: usize| i as f64 / (n - 1) as f64;
    let (base, rev) = match name.strip_suffix("_r") {
        Some(b) => (b, true),
        None => (name, false),
    };
    let mut t: Vec<u8> = (0..n)
        .map(|i| {
            let v = match base {
                // np.linspace(0, 255, n, dtype=uint8): truncation.
                "linear" => 255.0 * x(i),
                // np.geomspace(1e-6, 255, n, dtype=uint8).
                "geom" => 1e-6 * (255.0f64 / 1e-6).powf(x(i)),
                "foreground" => {
                    if i == 0 {
                        0.0
                    } else {
                        255.0
                    }
                }
                s => {
                    let a: f64 = match s {
                        "sigmoid" => 10.0,
                        _ => s.strip_prefix("sigmoid_").unwrap().parse().unwrap(),
                    };
                    let z = -a + 2.0 * a * x(i);
                    255.0 / (1.0 + (-z).exp())
                }
            };
            // Guard against rounding of exact integers (linear at i = n − 1 is 255).
            (v + 1e-9).floor().clamp(0.0, 255.0) as u8
        })
        .collect();
    if rev {
        t.reverse();
    }
    t
}

#[test]
fn every_preset_matches_pyvista_s_table_within_one_byte() {
    let names = OpacityPreset::names();
    for want in [
        "linear",
        "linear_r",
        "geom",
        "geom_r",
        "sigmoid",
        "sigmoid_r",
        "sigmoid_1",
        "sigmoid_10_r",
        "sigmoid_15",
        "sigmoid_20_r",
        "foreground",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} missing from {names:?}"
        );
    }
    let n = 256;
    let mut worst: f64 = 0.0;
    for name in &names {
        let tf = fitted_tf(&format!(r#", "opacity": "{name}""#));
        let table = pyvista_table(name, n);
        for (i, &b) in table.iter().enumerate() {
            // The byte's own cell of values (truncation) widened by the sampling tolerance.
            // Foreground's step is between the first two of PyVista's 256 colours, where
            // VTK's table would place it: checked at the table's points only.
            let s = 10.0 + 10.0 * i as f64 / (n - 1) as f64;
            let a = tf.color_opacity(s).1;
            let lo = f64::from(b) / 255.0 - PRESET_TOLERANCE;
            let hi = (f64::from(b) + 1.0) / 255.0 + PRESET_TOLERANCE;
            assert!(
                (lo..=hi).contains(&a),
                "{name} at entry {i}: {a} not in [{lo}, {hi}] (table byte {b})"
            );
            worst = worst.max((a - (f64::from(b) + 0.5) / 255.0).abs());
        }
    }
    // Every opacity within 1.5 bytes of the middle of PyVista's byte.
    assert!(worst <= 1.5 / 255.0, "{worst}");
}

#[test]
fn preset_values_worked_by_hand() {
    // (name, position in the range, opacity, tolerance).
    let cases = [
        ("linear", 0.25, 0.25, 1e-12),
        ("linear_r", 0.25, 0.75, 1e-12),
        // geom: (1e-6/255)^(1 − x): 1 at the top, sqrt(1e-6/255) = 6.262e-5 at the middle.
        ("geom", 1.0, 1.0, 1e-12),
        ("geom", 0.5, 6.262e-5, PRESET_TOLERANCE),
        ("geom_r", 0.0, 1.0, 1e-12),
        // sigmoid_1 at the low end: 1 / (1 + e) = 0.268941.
        ("sigmoid_1", 0.0, 0.268_941, 1e-6),
        ("sigmoid_1_r", 1.0, 0.268_941, 1e-6),
        // sigmoid (= sigmoid_10) at 0.6: 1 / (1 + e^-2) = 0.880797.
        ("sigmoid", 0.6, 0.880_797, PRESET_TOLERANCE),
        ("sigmoid_10", 0.6, 0.880_797, PRESET_TOLERANCE),
        ("sigmoid_5", 0.5, 0.5, 1e-12),
        ("sigmoid_r", 0.4, 0.880_797, PRESET_TOLERANCE),
        ("foreground", 0.0, 0.0, 0.0),
        ("foreground", 0.01, 1.0, 0.0),
    ];
    for (name, x, want, tol) in cases {
        let tf = fitted_tf(&format!(r#", "opacity": "{name}""#));
        let a = tf.color_opacity(10.0 + 10.0 * x).1;
        assert!((a - want).abs() <= tol, "{name} at {x}: {a} vs {want}");
        let p = OpacityPreset::parse(name).unwrap();
        assert_eq!(
            p.name(),
            if name == "sigmoid_10" {
                "sigmoid"
            } else {
                name
            }
        );
        assert!(
            (p.at(x) - want).abs() <= tol.max(1e-12),
            "{name}: exact {}",
            p.at(x)
        );
    }
}

#[test]
fn preset_sampling_stays_within_its_tolerance_everywhere() {
    for name in OpacityPreset::names() {
        let p = OpacityPreset::parse(&name).unwrap();
        if name == "foreground" {
            continue;
        }
        let tf = fitted_tf(&format!(r#", "opacity": "{name}""#));
        let worst = (0..=20000)
            .map(|i| {
                let x = i as f64 / 20000.0;
                (tf.color_opacity(10.0 + 10.0 * x).1 - p.at(x)).abs()
            })
            .fold(0.0, f64::max);
        assert!(worst <= PRESET_TOLERANCE, "{name}: {worst}");
        assert!(
            tf.knots().len() <= 1100,
            "{name}: {} knots",
            tf.knots().len()
        );
    }
}

#[test]
fn a_ramp_and_a_list_of_opacities_span_the_range() {
    let tf = fitted_tf(r#", "opacity_ramp": [0.2, 0.8]"#);
    for (s, want) in [
        (5.0, 0.2),
        (10.0, 0.2),
        (12.5, 0.35),
        (15.0, 0.5),
        (20.0, 0.8),
        (30.0, 0.8),
    ] {
        let a = tf.color_opacity(s).1;
        assert!((a - want).abs() <= 1e-12, "ramp at {s}: {a}");
    }
    // Four opacities at 10, 13.33, 16.67, 20, linear between.
    let tf = fitted_tf(r#", "opacity": [0, 0.9, 0.3, 0.6]"#);
    for (s, want) in [
        (10.0, 0.0),
        (10.0 + 10.0 / 3.0, 0.9),
        (10.0 + 5.0 / 3.0, 0.45),
        (15.0, 0.6),
        (20.0, 0.6),
    ] {
        let a = tf.color_opacity(s).1;
        assert!((a - want).abs() <= 1e-9, "list at {s}: {a} vs {want}");
    }
}

#[test]
fn bad_opacity_input_is_a_one_line_error() {
    let base = |tf: &str| {
        format!(
            r#"{{"image": {{"width": 4, "height": 4}},
            "camera": {{"projection": "orthographic", "eye": [0, 0, -3], "target": [0, 0, 0],
                       "up": [0, 1, 0], "height": 2}},
            "field": "f", "transfer_function": {{{tf}}}}}"#
        )
    };
    let cases = [
        (
            r#""preset": "Cool to Warm", "opacity": "sigmoid_11""#,
            &[
                "transfer_function.opacity",
                "sigmoid_11",
                "sigmoid_15",
                "linear_r",
                "foreground",
            ][..],
        ),
        (
            r#""preset": "Cool to Warm", "opacity": "foreground_r""#,
            &["transfer_function.opacity", "foreground_r"][..],
        ),
        (
            r#""preset": "Cool to Warm", "opacity": [0.5]"#,
            &["transfer_function.opacity", "at least two"][..],
        ),
        (
            r#""preset": "Cool to Warm", "opacity": [0.5, 1.5]"#,
            &["transfer_function.opacity[1]", "outside [0, 1]"][..],
        ),
        (
            r#""preset": "Cool to Warm", "opacity": "linear", "opacity_ramp": [0, 1]"#,
            &["not both"][..],
        ),
        (
            r#""color": [[0, 1, 1, 1], [1, 0, 0, 0]], "opacity": "linear""#,
            &["transfer_function.opacity", "colour map"][..],
        ),
        (
            r#""preset": "Cool to Warm", "scale": "log", "range": [0, 10]"#,
            &["transfer_function.range", "log"][..],
        ),
        (r#""preset": "Cool to Warm", "scale": "ln""#, &["scale"][..]),
    ];
    for (tf, want) in cases {
        let e = Scene::from_json_str(&base(tf))
            .and_then(|s| s.fitted(Some((1.0, 2.0))).map(|s| s.into_owned()))
            .unwrap_err()
            .to_string();
        for w in want {
            assert!(e.contains(w), "{tf}: {e}: no {w}");
        }
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    // A log scale over the field's range reaching 0 names the key and the range.
    let sc = Scene::from_json_str(&base(r#""preset": "Cool to Warm", "scale": "log""#)).unwrap();
    let e = sc.fitted(Some((0.0, 5.0))).unwrap_err().to_string();
    assert!(
        e.contains("transfer_function.scale") && e.contains("[0, 5]"),
        "{e}"
    );
}

/// A test mesh with the arrays it was made from (for the oracle's own ray clipping).
struct Decades {
    pts: Vec<[f64; 3]>,
    tets: Vec<[u32; 4]>,
    s: Vec<f64>,
    mesh: Mesh,
}

/// The unit cube as 6×6×6 Kuhn cubes with the linear field `s = 1 + 999 x` (three decades).
fn decades() -> Decades {
    let (pts, tets) = common::kuhn_grid((6, 6, 6), 1.0 / 6.0, DVec3::ZERO, |_, _, _| true);
    let s: Vec<f64> = pts.iter().map(|p| 1.0 + 999.0 * p[0]).collect();
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("s", 1, &s).unwrap();
    Decades { pts, tets, s, mesh }
}

fn decade_scene(tf: &str) -> String {
    format!(
        r#"{{"image": {{"width": 24, "height": 18}},
        "camera": {{"projection": "perspective", "eye": [-1.2, -1.9, 1.7], "target": [0.5, 0.5, 0.5],
                   "up": [0, 0, 1], "fov_y_deg": 24}},
        "field": "s", "early_termination": 1.0,
        "transfer_function": {{"preset": "Cool to Warm", "unit_distance": 0.5{tf}}}}}"#
    )
}

#[test]
fn a_log_scale_matches_a_riemann_sum_of_the_log_mapped_function() {
    let Decades { pts, tets, s, mesh } = decades();
    // The oracle's function: the same map and opacity over [0, 3] = log10 of [1, 1000].
    for (opacity, model) in [
        (r#""opacity_ramp": [0.05, 0.9]"#, "attenuation"),
        (r#""opacity": "sigmoid_5""#, "slab"),
    ] {
        let extra = format!(r#", {opacity}, "opacity_model": "{model}", "range": "#);
        let log = Scene::from_json_str(&decade_scene(&format!(
            r#"{extra}[1, 1000], "scale": "log""#
        )))
        .unwrap();
        let lin = Scene::from_json_str(&decade_scene(&format!("{extra}[0, 3]"))).unwrap();
        let lin_tf = lin.fitted(None).unwrap().transfer_function.clone();
        let img = render(&mesh, &log, &RenderOptions::default())
            .unwrap()
            .image;
        let mut worst: f64 = 0.0;
        let mut seen = 0;
        for r in 0..log.height() {
            for c in 0..log.width() {
                let ray = log.camera.ray(r, c);
                let iv = common::merge(&common::clip_all(&pts, &tets, Some(&s), None, &ray));
                // Midpoint rule, steps of at most 2e-4.
                let (mut rgb, mut tr) = ([0.0f64; 3], 1.0f64);
                for i in &iv {
                    let n = ((i.t1 - i.t0) / 2e-4).ceil().max(1.0) as usize;
                    let dt = (i.t1 - i.t0) / n as f64;
                    for k in 0..n {
                        let w = (k as f64 + 0.5) / n as f64;
                        let v = i.s0 + (i.s1 - i.s0) * w;
                        let (col, kappa) = lin_tf.eval(v.log10());
                        let a = 1.0 - (-kappa * dt).exp();
                        for j in 0..3 {
                            rgb[j] += tr * col[j] * a;
                        }
                        tr *= 1.0 - a;
                    }
                }
                let want = [rgb[0], rgb[1], rgb[2], 1.0 - tr];
                let got = img.get(r, c);
                let d = (0..4)
                    .map(|k| (f64::from(got[k]) - want[k]).abs())
                    .fold(0.0, f64::max);
                worst = worst.max(d);
                seen += usize::from(!iv.is_empty());
            }
        }
        assert!(seen > 200, "{seen} rays hit");
        // The subdivision keeps colours and opacities within 0.5/255 of the exact log
        // mapping; integrated along a ray that is at most ~2/255 in a channel.
        assert!(
            worst <= 2.0 / 255.0,
            "{opacity}: worst channel difference {worst}"
        );
        eprintln!("log scale, {opacity}: worst channel difference {worst:.2e}");
    }
}

#[test]
fn on_a_log_scale_values_at_or_below_zero_take_the_low_end() {
    let sc = Scene::from_json_str(&decade_scene(
        r#", "opacity_ramp": [0.25, 1], "range": [1, 100], "scale": "log""#,
    ))
    .unwrap();
    let tf = sc
        .fitted(Some((-5.0, 100.0)))
        .unwrap()
        .transfer_function
        .clone();
    let low = tf.color_opacity(1.0);
    for s in [0.5, 0.0, -3.0] {
        assert_eq!(tf.color_opacity(s), low, "at {s}");
    }
    // Halfway in log10 (s = 10) is halfway in the opacity.
    assert!((tf.color_opacity(10.0).1 - 0.625).abs() <= 0.5 / 255.0);
    assert_eq!(tf.scale(), tetcast::transfer::ColorScale::Log);
}

#[test]
fn a_log_scale_legend_has_decade_ticks_evenly_spaced_and_shows_log_spaced_values() {
    use tetcast::render::overlay::{legend_layout, log_ticks};
    let json = |scale: &str| {
        format!(
            r#"{{"image": {{"width": 320, "height": 240}},
            "camera": {{"projection": "orthographic", "eye": [0, 0, -3], "target": [0, 0, 0],
                       "up": [0, 1, 0], "height": 2}},
            "field": "s", "legend": {{"position": "right"}},
            "transfer_function": {{"preset": "Viridis (matplotlib)", "range": [1, 1000]{scale}}}}}"#
        )
    };
    let sc = Scene::from_json_str(&json(r#", "scale": "log""#)).unwrap();
    let l = legend_layout(&sc, "s").expect("room for the legend");
    assert!(l.log && l.vertical);
    let values: Vec<f64> = l.ticks.iter().map(|t| t.value).collect();
    assert_eq!(values, vec![1.0, 10.0, 100.0, 1000.0]);
    // Decades evenly spaced along the bar (each placed on its pixel's centre: within 1 px).
    let len = f64::from(l.bar.y1 - l.bar.y0);
    for (k, t) in l.ticks.iter().enumerate() {
        let want = f64::from(l.bar.y1) - len * k as f64 / 3.0;
        assert!((t.at - want).abs() <= 1.0, "tick {k} at {} vs {want}", t.at);
    }
    // Every pixel shows the value whose log10 is linear along the bar, within a pixel.
    let x = (l.color_half.x0 + l.color_half.x1) / 2;
    for y in l.bar.y0..l.bar.y1 {
        let s = l.scalar_at(x, y).unwrap();
        let want = 3.0 * (f64::from(l.bar.y1) - (f64::from(y) + 0.5)) / len;
        assert!((s.log10() - want).abs() <= 3.0 / len, "row {y}: {s}");
    }
    // A linear scale over the same range keeps linear ticks.
    let lin = Scene::from_json_str(&json("")).unwrap();
    let l = legend_layout(&lin, "s").unwrap();
    assert!(!l.log);
    assert!(l.ticks.iter().any(|t| t.value == 200.0), "{:?}", l.ticks);
    // Fewer than two decades: 1, 2 and 5 times them.
    assert_eq!(log_ticks(3.0, 60.0), vec![5.0, 10.0, 20.0, 50.0]);
    assert_eq!(log_ticks(0.5, 200.0), vec![1.0, 10.0, 100.0]);
}
