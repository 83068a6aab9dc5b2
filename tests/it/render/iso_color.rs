//! Isosurfaces coloured by another field (`color_by`): on an analytic case (the surface
//! `f = x = 0.5` of a cube, coloured by the linear `g = y + 2z` or by a cell field) the
//! colour at each hit is the transfer function's at the second field's value there; bad
//! input is an error naming the JSON path; isosurfaces shade with smooth gradients by
//! default.

use crate::common;
use glam::DVec3;
use tetcast::integrate::compositing::{Compositing, PixelSetup};
use tetcast::mesh::gradient::{Gradients, MeshGradients};
use tetcast::render::iso_colors::MeshIsoColors;
use tetcast::render::{render, shade_ray, RenderOptions};
use tetcast::scene::Scene;
use tetcast::traverse::{Scalars, TraceStats, Tracer};
use tetcast::Mesh;

/// The unit cube as 3×3×3 Kuhn cubes with `f = x`, `g = y + 2z` (points) and `j` = the
/// index along y of each tet's cube (cells).
fn cube() -> Mesh {
    let (pts, tets) = common::kuhn_grid((3, 3, 3), 1.0 / 3.0, DVec3::ZERO, |_, _, _| true);
    let mut m = Mesh::from_arrays(&pts, &tets).unwrap();
    let f: Vec<f64> = pts.iter().map(|p| p[0]).collect();
    let g: Vec<f64> = pts.iter().map(|p| p[1] + 2.0 * p[2]).collect();
    let j: Vec<f64> = tets
        .iter()
        .map(|t| {
            let cy = t.iter().map(|&v| pts[v as usize][1]).sum::<f64>() / 4.0;
            (3.0 * cy).floor()
        })
        .collect();
    m.add_point_field("f", 1, &f).unwrap();
    m.add_point_field("g", 1, &g).unwrap();
    m.add_cell_field("j", 1, &j).unwrap();
    m
}

/// An iso scene looking along +x at the cube, unlit (ambient 1) so that a pixel is the
/// surface's colour; `iso` is the `isovalue` JSON.
fn scene(iso: &str, shading: &str) -> String {
    format!(
        r#"{{"image": {{"width": 20, "height": 20}},
        "camera": {{"projection": "orthographic", "eye": [-2, 0.5, 0.5], "target": [0.5, 0.5, 0.5],
                   "up": [0, 0, 1], "height": 0.9}},
        "field": "f", "mode": "iso", "isovalue": {iso},
        "transfer_function": {{"points": [[0, 0, 0, 0, 1], [3, 1, 0.5, 0.25, 1]]}},
        "shading": {shading},
        "background": [0, 0, 0, 0]}}"#
    )
}

const UNLIT: &str = r#"{"ambient": 1, "diffuse": 0, "specular": 0}"#;

/// The transfer function's colour at `s` (linear from black at 0 to (1, 0.5, 0.25) at 3).
fn tf_color(s: f64) -> [f64; 3] {
    let w = (s / 3.0).clamp(0.0, 1.0);
    [w, 0.5 * w, 0.25 * w]
}

/// Checks every pixel: the library's f64 colour (each pixel's ray through the frame's
/// integrator) within 1e-9 of `want(hit)`, and the rendered f32 image within 1e-6 of it.
fn check(mesh: &Mesh, json: &str, want: impl Fn(DVec3) -> Option<[f64; 3]>) -> usize {
    let sc = Scene::from_json_str(json).unwrap();
    let out = render(mesh, &sc, &RenderOptions::default()).unwrap();
    let s: Vec<f64> = mesh.points().iter().map(|p| p.x).collect();
    let tracer = Tracer::new(mesh, Scalars::Point(&s)).unwrap();
    let comp = sc.compositing();
    assert!(matches!(comp, Compositing::Surfaces { .. }));
    let grads = Gradients::compute(mesh, &s, comp.smooth_gradients());
    let bound = MeshGradients::new(mesh, &grads);
    let colors = MeshIsoColors::new(mesh, &sc.transfer_function, &sc.isosurfaces)
        .unwrap()
        .expect("a surface coloured by a field");
    let setup = PixelSetup {
        compositing: &comp,
        tf: &sc.transfer_function,
        grads: Some(&bound),
        max_grad: 1.0,
        depth_threshold: None,
        clip: &sc.clipping,
        samples_per_pixel: 1,
        pixel_filter: tetcast::camera::PixelFilter::Box,
        transparent: None,
        preintegration: None,
        context: &sc.context,
        iso_colors: Some(&colors),
        shadows: None,
        surface_shadows: None,
    };
    let mut checked = 0;
    for row in 0..sc.height() {
        for col in 0..sc.width() {
            let ray = sc.camera.ray(row, col);
            let t = (0.5 - ray.origin.x) / ray.dir.x;
            let hit = ray.at(t);
            let inside = (0.0..=1.0).contains(&hit.y) && (0.0..=1.0).contains(&hit.z);
            let Some(rgb) = want(hit).filter(|_| inside) else {
                continue;
            };
            let mut scratch = Default::default();
            let p = shade_ray(
                &tracer,
                &ray,
                &setup,
                &mut scratch,
                &mut TraceStats::default(),
            );
            let img = out.image.get(row, col);
            for k in 0..3 {
                assert!(
                    (p.rgba[k] - rgb[k]).abs() <= 1e-9,
                    "pixel ({row}, {col}) channel {k}: {} vs {} (hit {hit})",
                    p.rgba[k],
                    rgb[k]
                );
                assert!(
                    (img[k] as f64 - rgb[k]).abs() <= 1e-6,
                    "image ({row}, {col}) channel {k}: {} vs {}",
                    img[k],
                    rgb[k]
                );
            }
            assert!((p.rgba[3] - 1.0).abs() <= 1e-12);
            checked += 1;
        }
    }
    checked
}

#[test]
fn an_isosurface_coloured_by_a_linear_field_shows_its_exact_value() {
    let mesh = cube();
    let json = scene(r#"{"value": 0.5, "color_by": "g"}"#, UNLIT);
    // g's data range is [0, 3], the transfer function's too: the colour at g itself.
    let n = check(&mesh, &json, |x| Some(tf_color(x.y + 2.0 * x.z)));
    assert!(n >= 300, "{n} pixels checked");
    // A colour range: [0, 6] spread over [0, 3], the colour at g / 2.
    let json = scene(
        r#"{"value": 0.5, "color_by": "g", "color_range": [0, 6]}"#,
        UNLIT,
    );
    let n = check(&mesh, &json, |x| Some(tf_color(0.5 * (x.y + 2.0 * x.z))));
    assert!(n >= 300, "{n} pixels checked");
}

#[test]
fn an_isosurface_coloured_by_a_cell_field_shows_the_cell_s_value() {
    let mesh = cube();
    // j in {0, 1, 2} spread over [0, 3] by the range [0, 2]: the colour at 1.5 j.
    let json = scene(r#"{"value": 0.5, "color_by": "j"}"#, UNLIT);
    let n = check(&mesh, &json, |x| {
        let u = 3.0 * x.y;
        // Away from the cube faces between two values of j.
        ((u - u.round()).abs() > 1e-6).then(|| tf_color(1.5 * u.floor().min(2.0)))
    });
    assert!(n >= 300, "{n} pixels checked");
}

#[test]
fn the_isosurfaces_list_takes_color_by_too() {
    let mesh = cube();
    let json = scene("null", UNLIT).replace(
        r#""isovalue": null"#,
        r#""isosurfaces": [{"value": 0.5, "color_by": "g"}]"#,
    );
    let n = check(&mesh, &json, |x| Some(tf_color(x.y + 2.0 * x.z)));
    assert!(n >= 300);
}

#[test]
fn bad_color_by_input_is_an_error_naming_the_json_path() {
    let mesh = cube();
    let sc = Scene::from_json_str(&scene(r#"{"value": 0.5, "color_by": "nope"}"#, UNLIT)).unwrap();
    let e = render(&mesh, &sc, &RenderOptions::default())
        .unwrap_err()
        .to_string();
    for want in ["isosurfaces[0].color_by", "'nope'", "g (point", "j (cell"] {
        assert!(e.contains(want), "{e}: no {want}");
    }
    assert_eq!(e.lines().count(), 1, "{e}");
    let cases = [
        (
            r#"{"value": 0.5, "color_range": [0, 1]}"#,
            "isovalue.color_range",
        ),
        (
            r#"{"value": 0.5, "color_by": "g", "color_range": [1, 1]}"#,
            "isovalue.color_range",
        ),
        (
            r#"{"value": 0.5, "color_by": "g", "color": [1, 0, 0]}"#,
            "not both",
        ),
        (r#"{"value": 0.5, "color_by": ""}"#, "isovalue.color_by"),
    ];
    for (iso, want) in cases {
        let e = Scene::from_json_str(&scene(iso, UNLIT))
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{iso}: {e}");
    }
    // The object form of `isovalue` is iso mode's, as the number is.
    let e = Scene::from_json_str(
        &scene(r#"{"value": 0.5, "color_by": "g"}"#, UNLIT).replace(r#""iso""#, r#""dvr""#),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("isovalue"), "{e}");
}

#[test]
fn isosurfaces_shade_with_smooth_gradients_unless_the_scene_says_otherwise() {
    let smooth = |json: &str| {
        Scene::from_json_str(json)
            .unwrap()
            .compositing()
            .smooth_gradients()
    };
    // No shading section, or one without a gradient: smooth.
    let no_shading = scene("0.5", "null").replace(r#""shading": null,"#, "");
    assert!(smooth(&no_shading));
    assert!(smooth(&scene("0.5", r#"{"ambient": 0.2}"#)));
    // An explicit gradient chooses.
    assert!(!smooth(&scene("0.5", r#"{"gradient": "cell"}"#)));
    assert!(smooth(&scene("0.5", r#"{"gradient": "smooth"}"#)));
    // Shaded DVR without isosurfaces keeps per-tet gradients by default.
    let dvr = scene("0.5", r#"{"ambient": 0.2}"#)
        .replace(r#""mode": "iso", "isovalue": 0.5,"#, r#""mode": "dvr","#);
    assert!(!smooth(&dvr), "{dvr}");
}

/// The cube [-1, 1]³ as 10×10×10 Kuhn cubes with `f = |x|` (distance from the origin) at the
/// points: its isosurfaces are spheres, the analytic normal `x / |x|`.
fn ball_field() -> (Mesh, Vec<f64>) {
    let (pts, tets) = common::kuhn_grid((10, 10, 10), 0.2, DVec3::splat(-1.0), |_, _, _| true);
    let f: Vec<f64> = pts.iter().map(|p| DVec3::from_array(*p).length()).collect();
    let mut m = Mesh::from_arrays(&pts, &tets).unwrap();
    m.add_point_field("f", 1, &f).unwrap();
    (m, f)
}

/// Angles (degrees) between the analytic normal of `f = |x| = 0.65` and the smooth and the
/// flat (per-tet) gradient at one point of the isosurface in every tet it crosses: the
/// mean of the edge crossings of the linear interpolant, which lies on the tet's iso plane.
fn normal_angles(mesh: &Mesh, f: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let smooth = Gradients::compute(mesh, f, true);
    let v = 0.65;
    let (mut a_smooth, mut a_flat) = (Vec::new(), Vec::new());
    for (t, ids) in mesh.tets().iter().enumerate() {
        let p = mesh.tet_points(t as u32);
        let s = ids.map(|i| f[i as usize]);
        let mut cross = Vec::new();
        for a in 0..4 {
            for b in a + 1..4 {
                if (s[a] - v) * (s[b] - v) < 0.0 {
                    let w = (v - s[a]) / (s[b] - s[a]);
                    cross.push(p[a] + (p[b] - p[a]) * w);
                }
            }
        }
        if cross.is_empty() {
            continue;
        }
        let x = cross.iter().copied().sum::<DVec3>() / cross.len() as f64;
        let exact = x.normalize();
        let angle = |g: DVec3| {
            g.normalize()
                .dot(exact)
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees()
        };
        a_smooth.push(angle(smooth.at(mesh, t as u32, x)));
        a_flat.push(angle(smooth.cell[t]));
    }
    (a_smooth, a_flat)
}

#[test]
fn smooth_isosurface_normals_are_closer_to_the_analytic_normal_than_flat_ones() {
    let (mesh, f) = ball_field();
    let (smooth, flat) = normal_angles(&mesh, &f);
    assert!(smooth.len() > 500, "{} crossed tets", smooth.len());
    let mean = |a: &[f64]| a.iter().sum::<f64>() / a.len() as f64;
    let max = |a: &[f64]| a.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "|x| = 0.65 on h = 0.2: smooth normals mean {:.2}° max {:.2}°, flat mean {:.2}° max {:.2}°",
        mean(&smooth),
        max(&smooth),
        mean(&flat),
        max(&flat)
    );
    // Measured: smooth mean 1.25° (max 2.1°), flat 6.4° (max 15.1°) (h = 0.2 against a
    // radius of 0.65).
    assert!(
        mean(&smooth) < 0.6 * mean(&flat),
        "{} vs {}",
        mean(&smooth),
        mean(&flat)
    );
    assert!(max(&smooth) < max(&flat));
    assert!(mean(&smooth) < 2.0, "{}", mean(&smooth));

    // The render shades with them by default: a headlit diffuse surface's brightness is
    // |n·d|, so the default image is closer to the analytic sphere than "gradient": "cell".
    let json = |shading: &str| {
        format!(
            r#"{{"image": {{"width": 40, "height": 40}},
            "camera": {{"projection": "orthographic", "eye": [0, 0, -3], "target": [0, 0, 0],
                       "up": [0, 1, 0], "height": 1.6}},
            "field": "f", "mode": "iso", "isovalue": 0.65,
            "transfer_function": {{"points": [[0, 1, 1, 1, 1], [2, 1, 1, 1, 1]]}},
            {shading} "background": [0, 0, 0, 0]}}"#
        )
    };
    let error = |shading: &str| {
        let sc = Scene::from_json_str(&json(shading)).unwrap();
        let img = render(&mesh, &sc, &RenderOptions::default()).unwrap().image;
        let (mut sum, mut n) = (0.0, 0);
        for r in 0..sc.height() {
            for c in 0..sc.width() {
                let ray = sc.camera.ray(r, c);
                let q = DVec3::new(ray.origin.x, ray.origin.y, 0.0);
                // Pixels well inside the silhouette of the sphere of radius 0.65.
                if q.length() > 0.55 {
                    continue;
                }
                let nz = (1.0 - (q.length() / 0.65).powi(2)).sqrt();
                sum += (f64::from(img.get(r, c)[0]) - nz).abs();
                n += 1;
            }
        }
        sum / n as f64
    };
    let lit = r#""diffuse": 1, "ambient": 0, "specular": 0"#;
    let by_default = error(&format!(r#""shading": {{{lit}}},"#));
    let flat = error(&format!(r#""shading": {{{lit}, "gradient": "cell"}},"#));
    eprintln!("mean |brightness − |n·d||: smooth {by_default:.4}, flat {flat:.4}");
    assert!(by_default < 0.6 * flat, "{by_default} vs {flat}");
}
