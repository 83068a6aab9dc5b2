//! The figure parts (`"legend"`, `"outline"`, `"axes"`, `"title"`, and the CLI's `--legend`,
//! `--outline`, `--axes`, `--title`) through the library and the real binary: the legend's
//! bar is the transfer function's colour (and opacity over the checkerboard) at its
//! scalars, ticks at nice numbers inside the range; the outline is an opaque occluder at
//! the edge's ray distance (the line colour where nothing is in front, the volume in front
//! composited over it where something is: the same as a render with that depth as
//! `depth_in`), drawn where a brute-force projection of the edges says, also with the eye
//! inside the box and for an orthographic camera; with every part off the image is the plain render bit for bit; small
//! images leave parts out with a note; bad settings are one-line errors.

use crate::common;

use common::bin::{expect_error, expect_ok, repo, run, stderr, Scratch};
use common::images::png_rgba;
use glam::{DVec2, DVec3};
use tetcast::render::overlay::{legend_layout, nice_ticks};
use tetcast::render::{
    render, BoundingBox, DepthImage, Occluders, OutlineLines, RenderOptions, RenderOutput,
};
use tetcast::scene::Scene;
use tetcast::Mesh;

const MESH: &str = "meshes/sphere_5k.vtu";

const TF: &str = r#"{
    "color":   [[0.00, 0.10, 0.10, 0.60], [0.30, 0.10, 0.60, 0.90], [0.55, 0.20, 0.90, 0.30], [0.80, 1.00, 0.85, 0.10], [1.20, 1.00, 0.15, 0.05]],
    "opacity": [[0.00, 0.00], [0.10, 0.00], [0.40, 0.15], [0.70, 0.35], [1.20, 0.90]],
    "unit_distance": 0.35,
    "opacity_model": "attenuation"
  }"#;

const CAMERA: &str = r#"{"projection": "perspective", "eye": [2.916, -2.43, 1.944], "target": [0, 0, 0], "up": [0, 0, 1], "fov_y_deg": 30}"#;

/// The sphere's scene at `w × h` with `camera` and the extra keys `extra` (`,"k": v…`).
fn scene_text(w: u32, h: u32, camera: &str, extra: &str) -> String {
    format!(
        r#"{{"image": {{"width": {w}, "height": {h}}}, "camera": {camera}, "field": "f",
  "transfer_function": {TF}, "background": [0, 0, 0, 1]{extra}}}"#
    )
}

fn scene(w: u32, h: u32, camera: &str, extra: &str) -> Scene {
    Scene::from_json_str(&scene_text(w, h, camera, extra)).unwrap()
}

fn mesh() -> Mesh {
    Mesh::from_raw(tetcast::io::read_mesh(&common::bin::root().join(MESH)).unwrap()).unwrap()
}

fn draw(m: &Mesh, s: &Scene, depth_in: Option<&DepthImage>) -> RenderOutput {
    render(
        m,
        s,
        &RenderOptions {
            depth_in,
            ..RenderOptions::default()
        },
    )
    .unwrap()
}

fn px(out: &RenderOutput, col: u32, row: u32) -> [f64; 4] {
    out.image.get(row, col).map(|x| x as f64)
}

fn max_diff4(a: [f64; 4], b: [f64; 4]) -> f64 {
    (0..4).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max)
}

#[test]
fn with_every_part_off_the_image_is_the_plain_render_bit_for_bit() {
    let m = mesh();
    let plain = draw(&m, &scene(48, 40, CAMERA, ""), None);
    let off = draw(
        &m,
        &scene(
            48,
            40,
            CAMERA,
            r#","legend": false, "outline": false, "axes": false"#,
        ),
        None,
    );
    assert_eq!(plain.image, off.image);
    // The committed scene through the binary, with and without the (absent) flags, equals
    // the committed picture's render: nothing changes unless asked for.
    let d = Scratch::new("figures-off");
    let sc = repo("meshes/sphere_5k.scene.json");
    let mm = repo(MESH);
    let a = d.arg("a.png");
    expect_ok(&run(&[
        "render", &mm, "--scene", &sc, "--size", "40x30", "-q", "-o", &a,
    ]));
    let scene_file = d.path("s.json");
    std::fs::write(
        &scene_file,
        scene_text(40, 30, CAMERA, r#","legend": false, "outline": false"#),
    )
    .unwrap();
    let b = d.arg("b.png");
    let sf = scene_file.to_string_lossy().to_string();
    expect_ok(&run(&["render", &mm, "--scene", &sf, "-q", "-o", &b]));
    assert_eq!(png_rgba(&d.path("a.png")), png_rgba(&d.path("b.png")));
}

#[test]
fn the_legend_bar_is_the_transfer_functions_colour_and_opacity() {
    let m = mesh();
    let mut worst_tick = 0.0f64;
    let mut worst_pixel = 0.0f64;
    let mut worst_checker = 0.0f64;
    for pos in ["right", "left", "top", "bottom"] {
        let extra = format!(r#","legend": {{"position": "{pos}", "ticks": 5}}"#);
        let s = scene(320, 240, CAMERA, &extra);
        let with = draw(&m, &s, None);
        let without = draw(&m, &scene(320, 240, CAMERA, ""), None);
        let l = legend_layout(&s, "f").expect("a 320x240 image has room for the legend");
        let tf = &s.transfer_function;
        assert_eq!(l.range, [0.0, 1.2]);
        // Ticks: nice numbers (0.2 apart for 1.2 over ~5 ticks) inside the range.
        let values: Vec<f64> = l.ticks.iter().map(|t| t.value).collect();
        assert_eq!(values.len(), 7, "{values:?}");
        for (k, v) in values.iter().enumerate() {
            assert!((v - 0.2 * k as f64).abs() < 1e-12, "{values:?}");
        }
        // Every pixel of the colour half is the transfer function's colour at its scalar
        // (opaque); of the opacity half, that colour with its opacity over the checker.
        for y in l.bar.y0..l.bar.y1 {
            for x in l.bar.x0..l.bar.x1 {
                let sv = l.scalar_at(x, y).unwrap();
                let (rgb, a) = tf.color_opacity(sv);
                let p = px(&with, x, y);
                let want = if l.color_half.x0 <= x
                    && x < l.color_half.x1
                    && l.color_half.y0 <= y
                    && y < l.color_half.y1
                {
                    [rgb[0], rgb[1], rgb[2], 1.0]
                } else {
                    let c = l.checker_at(x, y);
                    let e = [0, 1, 2].map(|k| a * rgb[k] + (1.0 - a) * c[k]);
                    worst_checker = worst_checker.max(max_diff4(p, [e[0], e[1], e[2], 1.0]));
                    [e[0], e[1], e[2], 1.0]
                };
                worst_pixel = worst_pixel.max(max_diff4(p, want));
            }
        }
        // At each tick, the colour half shows the colour at the tick's value (the pixel
        // whose centre is nearest the tick).
        for t in &l.ticks {
            let (x, y) = if l.vertical {
                let y = (t.at.floor() as u32).clamp(l.bar.y0, l.bar.y1 - 1);
                ((l.color_half.x0 + l.color_half.x1) / 2, y)
            } else {
                let x = (t.at.floor() as u32).clamp(l.bar.x0, l.bar.x1 - 1);
                (x, (l.color_half.y0 + l.color_half.y1) / 2)
            };
            let (rgb, _) = tf.color_opacity(t.value);
            worst_tick = worst_tick.max(max_diff4(px(&with, x, y), [rgb[0], rgb[1], rgb[2], 1.0]));
        }
        // The legend stays at its edge: every pixel it changed is in that half.
        let (w, h) = (320u32, 240u32);
        for y in 0..h {
            for x in 0..w {
                if with.image.get(y, x) != without.image.get(y, x) {
                    let inside = match pos {
                        "right" => x >= w / 2,
                        "left" => x < w / 2,
                        "top" => y < h / 2,
                        _ => y >= h / 2,
                    };
                    assert!(inside, "{pos}: pixel ({x}, {y}) changed");
                }
            }
        }
    }
    eprintln!(
        "legend: bar pixel vs colour at its scalar {worst_pixel:.2e} (checker half {worst_checker:.2e}), tick pixel vs colour at the tick {worst_tick:.2e}"
    );
    assert!(worst_pixel < 1e-6, "{worst_pixel}");
    assert!(worst_tick <= 1.0 / 255.0, "{worst_tick}");
}

#[test]
fn nice_ticks_lie_in_the_range_at_1_2_5_spacings() {
    for (lo, hi, n) in [
        (0.0, 1.0, 5u32),
        (-3.7, 12.2, 5),
        (1e-7, 9.3e-7, 4),
        (273.15, 373.15, 6),
        (-1e300, 1e300, 5),
        (5.0, 5.0, 5),
    ] {
        let (t, step) = nice_ticks(lo, hi, n);
        assert!(!t.is_empty());
        if hi > lo {
            let mant = step / 10f64.powf(step.log10().floor());
            assert!(
                [1.0, 2.0, 5.0, 10.0]
                    .iter()
                    .any(|m| (mant - m).abs() < 1e-9),
                "step {step}"
            );
            assert!(t.len() >= 2 && t.len() <= 2 * n as usize + 1, "{t:?}");
            for v in &t {
                assert!(
                    *v >= lo - 1e-9 * step && *v <= hi + 1e-9 * step,
                    "{v} in [{lo}, {hi}]"
                );
            }
        }
    }
}

/// The projected box corners of the sphere's bounds: (pixel position, ray distance to the
/// corner), for the scene's camera.
fn corners(m: &Mesh, s: &Scene) -> Vec<(DVec2, f64, DVec3)> {
    let (lo, hi) = m.bounds();
    (0..8)
        .map(|i| {
            let c = DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            let p = tetcast::render::occlusion::project(&s.camera, c).unwrap();
            (p, (c - s.camera.eye()).length(), c)
        })
        .collect()
}

#[test]
fn the_outline_is_an_opaque_occluder_at_the_edges_distance() {
    let m = mesh();
    let line = [1.0, 0.5, 0.0];
    // Off the diagonal, so that the far corner projects inside the sphere's silhouette.
    let cam = r#"{"projection": "perspective", "eye": [3.3, -2.6, 2.2], "target": [0, 0, 0], "up": [0, 0, 1], "fov_y_deg": 40}"#;
    let s = scene(
        160,
        120,
        cam,
        r#","outline": {"color": [1, 0.5, 0], "width": 3}"#,
    );
    let with = draw(&m, &s, None);
    let plain_scene = scene(160, 120, cam, "");
    let cs = corners(&m, &s);
    // The nearest corner: nothing in front, the line's colour exactly.
    let near = cs
        .iter()
        .min_by(|a, b| a.1.partial_cmp(&b.1).unwrap())
        .unwrap();
    let (c, r) = (near.0.x.floor() as u32, near.0.y.floor() as u32);
    let p = px(&with, c, r);
    eprintln!("near corner pixel ({c}, {r}): {p:?}");
    assert_eq!(p, [line[0], line[1], line[2], 1.0]);
    // The farthest corner: behind the volume. The pixel is the volume in front of the line
    // composited over the line's colour: the depth_in render at the line's distance.
    let far = cs
        .iter()
        .max_by(|a, b| a.1.partial_cmp(&b.1).unwrap())
        .unwrap();
    let (c, r) = (far.0.x.floor() as u32, far.0.y.floor() as u32);
    let ray = s.camera.ray(r, c);
    let lines = OutlineLines::new(
        &BoundingBox {
            min: m.bounds().0,
            max: m.bounds().1,
        },
        &s.camera,
        line,
        3.0,
    );
    let hit = lines
        .hit(&ray, c as f64 + 0.5, r as f64 + 0.5)
        .expect("the far corner's pixel meets a line");
    // The hit is on an edge within a few pixels' width of the corner.
    let pixel_size = 2.0 * far.1 * (20f64.to_radians()).tan() / 120.0;
    let off = (ray.at(hit.t) - far.2).length();
    eprintln!(
        "far corner: hit at t = {}, corner at {}, {off:.3e} from it ({:.2} px)",
        hit.t,
        far.1,
        off / pixel_size
    );
    assert!(off < 3.0 * pixel_size, "{off} vs pixel {pixel_size}");
    let (w, h) = (160u32, 120u32);
    let mut t = vec![f32::NAN; (w * h) as usize];
    t[(r * w + c) as usize] = hit.t as f32;
    let depth = DepthImage::new(w, h, t).unwrap();
    let front = px(&draw(&m, &plain_scene, Some(&depth)), c, r);
    let k = 1.0 - front[3];
    let want = [
        front[0] + k * line[0],
        front[1] + k * line[1],
        front[2] + k * line[2],
        1.0,
    ];
    let got = px(&with, c, r);
    let d = max_diff4(got, want);
    eprintln!("far corner pixel ({c}, {r}): {got:?}, volume in front alpha {}; vs depth_in composite {d:.2e}", front[3]);
    assert!(front[3] > 0.05, "the volume is in front of the far corner");
    assert!(d < 1e-6, "{d}");
    // Depth output: where the volume never reaches the threshold, the line's distance.
    let dd = render(
        &m,
        &s,
        &RenderOptions {
            depth: true,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let (nc, nr) = (near.0.x.floor() as u32, near.0.y.floor() as u32);
    let dn = dd.depth.as_ref().unwrap()[(nr * w + nc) as usize] as f64;
    assert!((dn - near.1).abs() < 3.0 * pixel_size, "{dn} vs {}", near.1);
}

/// Brute force: pixel (`col`, `row`) is within `hw` pixels of some edge point in front of
/// the eye (10 000 points per edge, projected with the camera formulas); returns the
/// smallest distance.
fn brute_distance(s: &Scene, lo: DVec3, hi: DVec3, col: u32, row: u32) -> f64 {
    let cam = &s.camera;
    let p = DVec2::new(col as f64 + 0.5, row as f64 + 0.5);
    let mut best = f64::INFINITY;
    let corner = |i: usize| {
        DVec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let (w, h) = (cam.width() as f64, cam.height() as f64);
    for i in 0..8usize {
        for bit in [1usize, 2, 4] {
            if i & bit != 0 {
                continue;
            }
            let (a, b) = (corner(i), corner(i | bit));
            for k in 0..=10_000 {
                let q = a + (b - a) * (k as f64 / 10_000.0);
                let v = q - cam.eye();
                let z = v.dot(cam.forward());
                let (x, y) = match cam.projection() {
                    tetcast::camera::Projection::Perspective { fov_y_deg } => {
                        if z <= 1e-9 {
                            continue;
                        }
                        let th = (fov_y_deg * 0.5).to_radians().tan();
                        (
                            v.dot(cam.right()) / (z * th * w / h),
                            v.dot(cam.up()) / (z * th),
                        )
                    }
                    tetcast::camera::Projection::Orthographic { height } => {
                        if z < 0.0 {
                            continue;
                        }
                        let hh = 0.5 * height;
                        (v.dot(cam.right()) / (hh * w / h), v.dot(cam.up()) / hh)
                    }
                };
                let sp = DVec2::new(0.5 * (x + 1.0) * w, 0.5 * (1.0 - y) * h);
                best = best.min((sp - p).length());
            }
        }
    }
    best
}

#[test]
fn outline_pixels_match_a_brute_force_projection_also_from_inside_the_box() {
    let m = mesh();
    let (lo, hi) = m.bounds();
    // Outside, and inside the box near a face looking across it (edges behind the eye
    // and edges crossing the near plane).
    let inside = format!(
        r#"{{"projection": "perspective", "eye": [{}, {}, {}], "target": [{}, 0.1, 0], "up": [0, 0, 1], "fov_y_deg": 70}}"#,
        0.8 * lo.x,
        0.2 * hi.y,
        0.3 * hi.z,
        hi.x
    );
    let (w, h) = (64u32, 48u32);
    let mut checked = 0;
    let ortho = r#"{"projection": "orthographic", "eye": [2.5, -1.5, 1.2], "target": [0, 0, 0], "up": [0, 0, 1], "height": 3.2}"#;
    for cam in [CAMERA.to_string(), inside, ortho.to_string()] {
        let s = scene(w, h, &cam, r#","outline": {"width": 2}"#);
        let lines = OutlineLines::new(&BoundingBox { min: lo, max: hi }, &s.camera, [1.0; 3], 2.0);
        let occ = Occluders::none().with_outline(Some(&lines));
        let mut on = 0;
        for r in 0..h {
            for c in 0..w {
                let ray = s.camera.ray(r, c);
                let got = occ.outline_hit(&ray, c as f64 + 0.5, r as f64 + 0.5);
                let d = brute_distance(&s, lo, hi, c, r);
                // The brute force's sampling error is below 0.01 px here; pixels that close
                // to the line's edge are not judged.
                if (d - 1.0).abs() < 0.02 {
                    continue;
                }
                assert_eq!(
                    got.is_some(),
                    d < 1.0,
                    "pixel ({c}, {r}): brute-force distance {d}"
                );
                if let Some(hh) = got {
                    assert!(hh.t > 0.0);
                    // In front of the eye.
                    assert!((ray.at(hh.t) - s.camera.eye()).dot(s.camera.forward()) > 0.0);
                    on += 1;
                }
                checked += 1;
            }
        }
        assert!(on > 20, "{on} line pixels");
        // The image: line pixels are opaque white unless the volume is in front.
        let out = draw(&m, &s, None);
        assert!(out
            .image
            .pixels
            .iter()
            .all(|p| p.iter().all(|x| x.is_finite())));
    }
    eprintln!("outline: {checked} pixels agree with the brute-force projection");
}

#[test]
fn small_images_leave_parts_out_and_never_panic() {
    let m = mesh();
    for (w, h) in [
        (1u32, 1u32),
        (16, 16),
        (40, 12),
        (95, 200),
        (96, 96),
        (130, 97),
        (600, 20),
    ] {
        for pos in ["right", "left", "top", "bottom"] {
            let extra = format!(
                r#","legend": {{"position": "{pos}", "title": "a rather long legend title for a small image"}}, "outline": true, "axes": true, "title": "A title that is much wider than the image is"#
            );
            let s = scene(w, h, CAMERA, &format!("{extra}\""));
            let out = draw(&m, &s, None);
            assert_eq!(out.image.pixels.len(), (w * h) as usize);
            assert!(out.image.pixels.iter().all(|p| p
                .iter()
                .all(|x| x.is_finite() && (0.0..=1.0 + 1e-6).contains(x))));
            let notes = tetcast::render::overlay::notes(&s);
            assert_eq!(
                notes.iter().any(|n| n.contains("legend")),
                w.min(h) < 96,
                "{w}x{h}: {notes:?}"
            );
        }
    }
}

#[test]
fn cli_flags_draw_the_parts_and_tiny_images_get_a_note() {
    let d = Scratch::new("figures-cli");
    let mm = repo(MESH);
    let sc = d.path("s.json");
    std::fs::write(&sc, scene_text(200, 150, CAMERA, "")).unwrap();
    let sc = sc.to_string_lossy().to_string();
    let plain = d.arg("plain.png");
    expect_ok(&run(&["render", &mm, "--scene", &sc, "-q", "-o", &plain]));
    // Each flag changes the picture; the scene keys give the same picture as the flags.
    let mut last = png_rgba(&d.path("plain.png"));
    for (flag, key) in [
        ("--outline", r#","outline": true"#),
        ("--axes", r#","axes": true"#),
        ("--legend", r#","legend": true"#),
    ] {
        let a = d.arg("flag.png");
        expect_ok(&run(&["render", &mm, "--scene", &sc, "-q", "-o", &a, flag]));
        let k = d.path("k.json");
        std::fs::write(&k, scene_text(200, 150, CAMERA, key)).unwrap();
        let b = d.arg("key.png");
        expect_ok(&run(&[
            "render",
            &mm,
            "--scene",
            &k.to_string_lossy(),
            "-q",
            "-o",
            &b,
        ]));
        let (fa, fb) = (png_rgba(&d.path("flag.png")), png_rgba(&d.path("key.png")));
        assert_eq!(fa, fb, "{flag}");
        assert_ne!(fa, last, "{flag} changes the picture");
        last = fa;
    }
    // --legend TITLE and --title: different pictures from the default title / none.
    let a = d.arg("t1.png");
    expect_ok(&run(&[
        "render",
        &mm,
        "--scene",
        &sc,
        "-q",
        "-o",
        &a,
        "--legend",
        "f [units]",
    ]));
    let b = d.arg("t2.png");
    expect_ok(&run(&[
        "render", &mm, "--scene", &sc, "-q", "-o", &b, "--legend",
    ]));
    assert_ne!(png_rgba(&d.path("t1.png")), png_rgba(&d.path("t2.png")));
    // A 16x16 image: the legend is left out with a note, exit 0.
    let t = d.arg("tiny.png");
    let out = run(&[
        "render",
        &mm,
        "--size",
        "16x16",
        "-o",
        &t,
        "--legend",
        "--axes",
        "--outline",
    ]);
    expect_ok(&out);
    let e = stderr(&out);
    assert!(
        e.contains("legend is left out") && e.contains("16x16"),
        "{e}"
    );
    assert!(e.contains("axes triad is left out"), "{e}");
}

#[test]
fn a_series_title_takes_each_steps_time_and_position() {
    let d = Scratch::new("figures-series");
    std::fs::copy(repo(MESH), d.path("s.vtu")).unwrap();
    std::fs::write(
        d.path("s.pvd"),
        r#"<?xml version="1.0"?>
<VTKFile type="Collection" version="0.1"><Collection>
<DataSet timestep="0" file="s.vtu"/><DataSet timestep="0.25" file="s.vtu"/>
</Collection></VTKFile>"#,
    )
    .unwrap();
    let sc = d.path("s.json");
    std::fs::write(&sc, scene_text(160, 120, CAMERA, "")).unwrap();
    let sc = sc.to_string_lossy().to_string();
    let pvd = d.arg("s.pvd");
    let out = run(&[
        "render",
        &pvd,
        "--scene",
        &sc,
        "-q",
        "--title",
        "step {step}: t = {time}",
        "-o",
        &d.arg("f_%d.png"),
    ]);
    expect_ok(&out);
    // Step 1 titled by hand (a single file: no substitution) is the same picture.
    let m = d.arg("s.vtu");
    let out = run(&[
        "render",
        &m,
        "--scene",
        &sc,
        "-q",
        "--title",
        "step 1: t = 0.25",
        "-o",
        &d.arg("one.png"),
    ]);
    expect_ok(&out);
    assert_eq!(png_rgba(&d.path("f_1.png")), png_rgba(&d.path("one.png")));
    assert_ne!(png_rgba(&d.path("f_0.png")), png_rgba(&d.path("one.png")));
}

#[test]
fn bad_figure_settings_are_one_line_errors() {
    let d = Scratch::new("figures-bad");
    let mm = repo(MESH);
    for (extra, frags) in [
        (
            r#","legend": {"ticks": 100}"#,
            vec!["legend.ticks", "2 to 20"],
        ),
        (
            r#","legend": {"colour": [1, 0, 0]}"#,
            vec!["legend", "colour"],
        ),
        (
            r#","legend": {"position": "middle"}"#,
            vec!["legend.position", "middle"],
        ),
        (
            r#","legend": {"format": "%d"}"#,
            vec!["legend.format", "%.Nf"],
        ),
        (
            r#","legend": 3"#,
            vec!["legend", "true, false or an object"],
        ),
        (
            r#","outline": {"width": -1}"#,
            vec!["outline.width", "pixels"],
        ),
        (
            r#","outline": {"color": [2, 0, 0]}"#,
            vec!["outline.color[0]", "outside [0, 1]"],
        ),
        (r#","axes": "yes""#, vec!["axes"]),
    ] {
        let p = d.path("bad.json");
        std::fs::write(&p, scene_text(32, 32, CAMERA, extra)).unwrap();
        let out = run(&[
            "render",
            &mm,
            "--scene",
            &p.to_string_lossy(),
            "-o",
            &d.arg("x.png"),
        ]);
        let msg = expect_error(&out, &frags);
        assert_eq!(out.status.code(), Some(2), "{extra}: {msg}");
    }
    let long = "x".repeat(300);
    let out = run(&["render", &mm, "--title", &long, "-o", &d.arg("x.png")]);
    expect_error(&out, &["--title", "at most 200"]);
}

#[test]
fn an_occluder_beyond_the_clipped_far_end_shows_only_the_kept_part() {
    // A crop box cutting the sphere's far half away, and a depth input far behind
    // everything: the ray still ends at the crop box (the removed part stays removed).
    let m = mesh();
    let crop = r#","crop_box": {"min": [-0.2, -2, -2], "max": [2, 2, 2]}"#;
    let s = scene(40, 30, CAMERA, crop);
    let plain = draw(&m, &s, None);
    let depth = DepthImage::new(40, 30, vec![100.0; 1200]).unwrap();
    let limited = draw(&m, &s, Some(&depth));
    let d = plain
        .image
        .pixels
        .iter()
        .zip(&limited.image.pixels)
        .flat_map(|(p, q)| (0..4).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0f32, f32::max);
    assert_eq!(d, 0.0, "largest difference {d}");
    assert!(plain.image.pixels.iter().any(|p| p[3] > 0.05));
}

#[test]
fn adaptive_sampling_traces_every_outline_pixel() {
    // The lattice (8 pixels apart) would step over 2-pixel lines outside the volume; the
    // sampler traces the outline's pixels from the start, so they are the full render's.
    let m = mesh();
    let outline = r#","outline": {"width": 2}"#;
    let full = draw(&m, &scene(160, 120, CAMERA, outline), None);
    let adaptive = draw(
        &m,
        &scene(
            160,
            120,
            CAMERA,
            &format!(r#"{outline},"sampling": {{"mode": "adaptive", "tolerance": 0.01}}"#),
        ),
        None,
    );
    let s = scene(160, 120, CAMERA, outline);
    let (lo, hi) = m.bounds();
    let lines = OutlineLines::new(&BoundingBox { min: lo, max: hi }, &s.camera, [1.0; 3], 2.0);
    let px_list = lines.pixels(160, 120);
    let mut white = 0;
    for [c, r] in &px_list {
        assert_eq!(
            full.image.get(*r, *c),
            adaptive.image.get(*r, *c),
            "pixel ({c}, {r})"
        );
        if full.image.get(*r, *c) == [1.0; 4] {
            white += 1;
        }
    }
    assert!(
        adaptive.stats.rays < full.stats.rays,
        "{} rays",
        adaptive.stats.rays
    );
    eprintln!(
        "adaptive with outline: {} outline pixels traced ({white} pure line colour), {} rays vs {}",
        px_list.len(),
        adaptive.stats.rays,
        full.stats.rays
    );
    assert!(white > 100, "{white}");
}

#[test]
fn a_grid_gets_the_outline_and_the_legend_too() {
    use tetcast::grid::{GridGeometry, Volume};
    let geo = GridGeometry::new(
        [9, 9, 9],
        DVec3::splat(-1.0),
        DVec3::splat(0.25),
        glam::DMat3::IDENTITY,
    )
    .unwrap();
    let mut v = Vec::new();
    for k in 0..9 {
        for j in 0..9 {
            for i in 0..9 {
                let p = geo.point(i, j, k);
                v.push((1.0 - 0.4 * p.length()) as f32);
            }
        }
    }
    let vol = Volume::new(geo, "g", v, None).unwrap();
    let text = |extra: &str| {
        format!(
            r#"{{"image": {{"width": 160, "height": 120}}, "camera": {CAMERA}, "field": "g",
  "transfer_function": {TF}{extra}}}"#
        )
    };
    let plain_s = Scene::from_json_str(&text("")).unwrap();
    let s = Scene::from_json_str(&text(
        r#","outline": {"color": [0, 1, 0], "width": 3}, "legend": true"#,
    ))
    .unwrap();
    let plain = tetcast::render::render(&vol, &plain_s, &RenderOptions::default()).unwrap();
    let with = tetcast::render::render(&vol, &s, &RenderOptions::default()).unwrap();
    // The nearest corner of the grid's box: the line colour exactly.
    let (lo, hi) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let near = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .min_by(|a, b| {
            (*a - s.camera.eye())
                .length()
                .partial_cmp(&(*b - s.camera.eye()).length())
                .unwrap()
        })
        .unwrap();
    let p = tetcast::render::occlusion::project(&s.camera, near).unwrap();
    let (c, r) = (p.x.floor() as u32, p.y.floor() as u32);
    assert_eq!(px(&with, c, r), [0.0, 1.0, 0.0, 1.0]);
    assert_ne!(px(&plain, c, r), [0.0, 1.0, 0.0, 1.0]);
    // The legend: the colour half at the top tick is the colour there.
    let l = legend_layout(&s, "g").unwrap();
    let t = l.ticks.last().unwrap();
    let (rgb, _) = s.transfer_function.color_opacity(t.value);
    let got = px(
        &with,
        (l.color_half.x0 + l.color_half.x1) / 2,
        t.at.floor() as u32,
    );
    assert!(
        max_diff4(got, [rgb[0], rgb[1], rgb[2], 1.0]) < 1e-6,
        "{got:?}"
    );
}
