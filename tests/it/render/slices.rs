//! Plane slices (`"slices"`): the colour of the exact linear field where the plane meets
//! the ray, the volume in front composited over it, planes on tet faces and vertices, rays
//! parallel to the plane, a camera on it, planes outside the mesh, several slices, slices
//! with clip planes, NaN, and the errors of bad keys.

use crate::common;

use common::*;
use glam::DVec3;
use tetcast::integrate::compositing::PixelSetup;
use tetcast::render::{render, shade_pixel, Occluders, RenderOptions};
use tetcast::scene::Scene;
use tetcast::traverse::{TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

/// The analytic field `f = a·x + b`.
const A: [f64; 3] = [0.8, -0.5, 1.1];
const B: f64 = 0.2;

fn f_at(p: DVec3) -> f64 {
    DVec3::from_array(A).dot(p) + B
}

/// A transparent transfer function (opacity 0) with colour varying over the field's range.
const CLEAR_TF: &str = r#"{"points": [[-1.0, 0.1, 0.2, 0.9, 0.0], [0.7, 0.9, 0.5, 0.1, 0.0],
    [1.4, 0.3, 0.9, 0.2, 0.0], [3.0, 1.0, 0.1, 0.6, 0.0]], "unit_distance": 0.5}"#;

/// An absorbing one, the same colours.
const THICK_TF: &str = r#"{"points": [[-1.0, 0.1, 0.2, 0.9, 0.2], [0.7, 0.9, 0.5, 0.1, 0.6],
    [1.4, 0.3, 0.9, 0.2, 0.3], [3.0, 1.0, 0.1, 0.6, 0.8]], "unit_distance": 0.5}"#;

/// The test cube: the mesh and the arrays it was made from.
struct Cube {
    mesh: Mesh,
    pts: Vec<[f64; 3]>,
    tets: Vec<[u32; 4]>,
    /// The cell field `c`, per tet.
    cells: Vec<f64>,
}

/// The unit cube as 4³ Kuhn cubes (planes `x, y, z = k/4` lie on tet faces) with `f` as
/// point field `f` and, as cell field `c`, a value distinct per tet.
fn cube() -> Cube {
    let (pts, tets) = kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |_, _, _| true);
    let f: Vec<f64> = pts.iter().map(|p| f_at(DVec3::from_array(*p))).collect();
    let cells: Vec<f64> = tets
        .iter()
        .map(|t| {
            let c = t
                .iter()
                .map(|&i| DVec3::from_array(pts[i as usize]))
                .sum::<DVec3>()
                / 4.0;
            10.0 * c.z + 3.0 * c.x + c.y
        })
        .collect();
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("f", 1, &f).unwrap();
    mesh.add_cell_field("c", 1, &cells).unwrap();
    Cube {
        mesh,
        pts,
        tets,
        cells,
    }
}

fn ortho_along(dir: DVec3, centre: DVec3, height: f64) -> String {
    let d = dir.normalize();
    let eye = centre - 3.0 * d;
    let up = if d.cross(DVec3::Y).length() > 0.1 {
        DVec3::Y
    } else {
        DVec3::X
    };
    format!(
        r#"{{"projection":"orthographic","eye":{:?},"target":{:?},"up":{:?},"height":{height}}}"#,
        eye.to_array(),
        centre.to_array(),
        up.to_array()
    )
}

fn scene(camera: &str, field: &str, tf: &str, extra: &str) -> Scene {
    Scene::from_json_str(&format!(
        r#"{{"image":{{"width":48,"height":40}},"camera":{camera},"field":"{field}",
        "transfer_function":{tf},"early_termination":1.0{extra}}}"#
    ))
    .unwrap()
}

fn slice_json(origin: DVec3, normal: DVec3) -> String {
    format!(
        r#"{{"origin":{:?},"normal":{:?}}}"#,
        origin.to_array(),
        normal.to_array()
    )
}

/// Pixel (`r`, `c`) in double precision, through the library's per-pixel seam.
fn pixel64(mesh: &Mesh, field: &str, scene: &Scene, r: u32, c: u32) -> [f64; 4] {
    assert_eq!(scene.field, field);
    let vals = tetcast::render::scene_scalars(mesh, scene).unwrap();
    let tracer = Tracer::new(mesh, vals.scalars()).unwrap();
    let comp = scene.compositing();
    let setup = PixelSetup {
        compositing: &comp,
        tf: &scene.transfer_function,
        grads: None,
        max_grad: 0.0,
        depth_threshold: None,
        clip: &scene.clipping,
        samples_per_pixel: 1,
        pixel_filter: Default::default(),
        transparent: None,
        preintegration: None,
        context: &scene.context,
        iso_colors: None,
        shadows: None,
        surface_shadows: None,
    };
    let shading = Default::default();
    let occ = Occluders::new(&[], &shading, None);
    let mut scratch = TraceScratch::default();
    let mut stats = TraceStats::default();
    shade_pixel(
        &tracer,
        &scene.camera,
        &setup,
        &occ,
        r,
        c,
        &mut scratch,
        &mut stats,
        None,
    )
    .rgba
}

/// Where the centre ray of pixel (`r`, `c`) meets the plane.
fn plane_point(scene: &Scene, r: u32, c: u32, origin: DVec3, n: DVec3) -> (f64, DVec3) {
    let ray = scene.camera.ray(r, c);
    let t = n.dot(origin - ray.origin) / n.dot(ray.dir);
    (t, ray.at(t))
}

fn inside_cube(p: DVec3, margin: f64) -> bool {
    p.cmpge(DVec3::splat(margin)).all() && p.cmple(DVec3::splat(1.0 - margin)).all()
}

fn tf_rgba(scene: &Scene, s: f64) -> [f64; 4] {
    let (rgb, _) = scene.transfer_function.color_opacity(s);
    [rgb[0], rgb[1], rgb[2], 1.0]
}

/// Every pixel whose ray meets the plane inside the cube shows the transfer function's
/// colour of the analytic value there (1e-9 in double precision, the f32 image to its
/// rounding), every other pixel nothing. Returns the pixels on the slice.
fn check_analytic(mesh: &Mesh, origin: DVec3, n: DVec3, view: DVec3) -> usize {
    let cam = ortho_along(view, DVec3::splat(0.5), 1.9);
    let sc = scene(
        &cam,
        "f",
        CLEAR_TF,
        &format!(r#","slices":[{}]"#, slice_json(origin, n)),
    );
    let out = render(mesh, &sc, &RenderOptions::default()).unwrap();
    let mut on = 0;
    let mut max = 0.0f64;
    for r in 0..sc.height() {
        for c in 0..sc.width() {
            let (_, p) = plane_point(&sc, r, c, origin, n);
            let got32 = out.image.get(r, c);
            if inside_cube(p, 1e-9) {
                on += 1;
                let want = tf_rgba(&sc, f_at(p));
                let got = pixel64(mesh, "f", &sc, r, c);
                for k in 0..4 {
                    let d = (got[k] - want[k]).abs();
                    max = max.max(d);
                    assert!(d <= 1e-9, "pixel {r},{c} ch {k}: {got:?} vs {want:?}");
                    assert!((f64::from(got32[k]) - want[k]).abs() <= 1e-6);
                }
            } else if !inside_cube(p, -1e-9) {
                assert_eq!(got32, [0.0; 4], "pixel {r},{c} outside: {got32:?}");
            }
        }
    }
    eprintln!("slice {n:?} seen along {view:?}: {on} pixels, max error {max:e}");
    on
}

#[test]
fn slice_colour_is_the_transfer_function_of_the_exact_linear_field() {
    let Cube { mesh, .. } = cube();
    let o = DVec3::new(0.45, 0.52, 0.48);
    // Oblique plane, seen along its normal, both ways, and obliquely.
    let n = DVec3::new(0.3, 0.2, 1.0);
    assert!(check_analytic(&mesh, o, n, -n) > 300);
    assert!(check_analytic(&mesh, o, n, n) > 300);
    assert!(check_analytic(&mesh, o, n, DVec3::new(-0.4, 0.3, -1.0)) > 300);
    // On tet faces and through vertices: z = 1/2 and x = 1/4 of the Kuhn grid.
    // Each also seen obliquely (about 20° off its normal).
    for (o, n, oblique) in [
        (
            DVec3::new(0.3, 0.1, 0.5),
            DVec3::Z,
            DVec3::new(-0.2, 0.3, -1.0),
        ),
        (
            DVec3::new(0.25, 0.7, 0.2),
            DVec3::X,
            DVec3::new(-1.0, 0.3, -0.2),
        ),
        (
            DVec3::new(0.25, 0.7, 0.2),
            -DVec3::X,
            DVec3::new(1.0, 0.3, -0.2),
        ),
    ] {
        assert!(check_analytic(&mesh, o, n, -n) > 300);
        assert!(check_analytic(&mesh, o, n, n) > 300);
        assert!(check_analytic(&mesh, o, n, oblique) > 300);
    }
}

/// The cell value of the tet containing `p` on the side of the plane the normal points
/// away from; `None` when `p` lies on a face or edge between such tets of different values
/// (either is right there).
fn cell_behind(
    pts: &[[f64; 3]],
    tets: &[[u32; 4]],
    cells: &[f64],
    p: DVec3,
    n: DVec3,
) -> Option<f64> {
    let mut found: Option<f64> = None;
    for (i, t) in tets.iter().enumerate() {
        let v = t.map(|k| DVec3::from_array(pts[k as usize]));
        let centroid = (v[0] + v[1] + v[2] + v[3]) / 4.0;
        if n.dot(centroid - p) >= 0.0 {
            continue;
        }
        let Some(l) = barycentric(v, p) else { continue };
        if l.iter().all(|&x| x >= -1e-9) {
            match found {
                Some(f) if f != cells[i] => return None,
                _ => found = Some(cells[i]),
            }
        }
    }
    found
}

fn barycentric(v: [DVec3; 4], p: DVec3) -> Option<[f64; 4]> {
    let m = glam::DMat3::from_cols(v[1] - v[0], v[2] - v[0], v[3] - v[0]);
    let det = m.determinant();
    if det.abs() < 1e-300 {
        return None;
    }
    let x = m.inverse() * (p - v[0]);
    Some([1.0 - x.x - x.y - x.z, x.x, x.y, x.z])
}

#[test]
fn a_cell_field_on_a_plane_through_tet_faces_shows_the_cell_behind_the_normal() {
    // z = 1/2 lies on tet faces: the value is the cell below (the normal points up), seen
    // from above, from below and obliquely.
    let Cube {
        mesh,
        pts,
        tets,
        cells,
    } = cube();
    for (o, n) in [
        (DVec3::new(0.3, 0.1, 0.5), DVec3::Z),
        (DVec3::new(0.3, 0.1, 0.5), -DVec3::Z),
    ] {
        for view in [-DVec3::Z, DVec3::Z, DVec3::new(0.3, -0.2, -1.0)] {
            let cam = ortho_along(view, DVec3::splat(0.5), 1.9);
            let sc = scene(
                &cam,
                "c",
                r#"{"points": [[0.0, 0.1, 0.2, 0.9, 0.0], [7.0, 0.9, 0.5, 0.1, 0.0], [14.0, 1.0, 0.1, 0.6, 0.0]], "unit_distance": 0.5}"#,
                &format!(r#","slices":[{}]"#, slice_json(o, n)),
            );
            let out = render(&mesh, &sc, &RenderOptions::default()).unwrap();
            let mut checked = 0;
            for r in 0..sc.height() {
                for c in 0..sc.width() {
                    let (_, p) = plane_point(&sc, r, c, o, n);
                    if !inside_cube(p, 1e-6) {
                        continue;
                    }
                    let Some(v) = cell_behind(&pts, &tets, &cells, p, n) else {
                        continue;
                    };
                    let want = tf_rgba(&sc, v);
                    let got = out.image.get(r, c);
                    for k in 0..4 {
                        assert!(
                            (f64::from(got[k]) - want[k]).abs() <= 1e-6,
                            "normal {n:?} view {view:?} pixel {r},{c}: {got:?} vs {want:?} (cell {v})"
                        );
                    }
                    checked += 1;
                }
            }
            assert!(checked > 300, "{checked} pixels checked");
        }
    }
}

#[test]
fn the_volume_in_front_of_a_slice_is_composited_over_it() {
    // The volume-only render of the near part (a clip plane keeping the camera's side of
    // the slice) composited over the slice's colour.
    let Cube { mesh, .. } = cube();
    let o = DVec3::new(0.5, 0.5, 0.55);
    for (n, view) in [
        (DVec3::Z, -DVec3::Z),
        (DVec3::new(0.2, -0.3, 1.0), DVec3::new(-0.1, 0.25, -1.0)),
        (-DVec3::Z, -DVec3::Z),
    ] {
        let cam = ortho_along(view, DVec3::splat(0.5), 0.7);
        let sliced = scene(
            &cam,
            "f",
            THICK_TF,
            &format!(r#","slices":[{}]"#, slice_json(o, n)),
        );
        // Keep the side the camera is on.
        let keep = if n.dot(view) < 0.0 { n } else { -n };
        let near = scene(
            &cam,
            "f",
            THICK_TF,
            &format!(r#","clip_planes":[{}]"#, slice_json(o, keep)),
        );
        let mut max = 0.0f64;
        for r in 0..sliced.height() {
            for c in 0..sliced.width() {
                let (_, p) = plane_point(&sliced, r, c, o, n);
                assert!(inside_cube(p, 1e-3), "the view covers the slice");
                let front = pixel64(&mesh, "f", &near, r, c);
                let s = tf_rgba(&sliced, f_at(p));
                let k = 1.0 - front[3];
                let want = [0, 1, 2, 3].map(|i| front[i] + k * s[i]);
                let got = pixel64(&mesh, "f", &sliced, r, c);
                for i in 0..4 {
                    let d = (got[i] - want[i]).abs();
                    max = max.max(d);
                    assert!(d <= 1e-9, "pixel {r},{c}: {got:?} vs {want:?}");
                }
                assert!(front[3] > 0.05, "the volume in front shows");
            }
        }
        eprintln!("volume over slice {n:?}: max error {max:e}");
    }
}

/// The image of `extra` equals the one without context, bit for bit.
fn same_as_plain(mesh: &Mesh, cam: &str, tf: &str, extra: &str) {
    let plain = render(mesh, &scene(cam, "f", tf, ""), &RenderOptions::default()).unwrap();
    let with = render(mesh, &scene(cam, "f", tf, extra), &RenderOptions::default()).unwrap();
    assert_eq!(plain.image, with.image, "{extra}");
}

#[test]
fn slices_seen_edge_on_or_missing_the_mesh_draw_nothing() {
    let Cube { mesh, .. } = cube();
    let ortho_x = ortho_along(DVec3::X, DVec3::splat(0.5), 1.5);
    // Parallel to the rays.
    same_as_plain(
        &mesh,
        &ortho_x,
        THICK_TF,
        r#","slices":[{"origin":[0.5,0.5,0.5],"normal":[0,0,1]}]"#,
    );
    // A perspective eye on the plane.
    let persp = r#"{"projection":"perspective","eye":[0.5,-2.0,0.5],"target":[0.5,0.5,0.5],"up":[0,0,1],"fov_y_deg":40}"#;
    same_as_plain(
        &mesh,
        persp,
        THICK_TF,
        r#","slices":[{"origin":[0.1,0.3,0.5],"normal":[0,0,2]}]"#,
    );
    // Outside the bounds, and behind the camera.
    same_as_plain(
        &mesh,
        &ortho_x,
        THICK_TF,
        r#","slices":[{"origin":[0.5,3.0,0.5],"normal":[0,1,0]}]"#,
    );
    same_as_plain(
        &mesh,
        &ortho_x,
        THICK_TF,
        r#","slices":[{"origin":[-5.0,0.0,0.0],"normal":[1,0,0]}]"#,
    );
    // Absent and empty context are the same render.
    same_as_plain(
        &mesh,
        &ortho_x,
        THICK_TF,
        r#","slices":[],"boundary":false"#,
    );
}

#[test]
fn a_slice_point_outside_the_mesh_lets_the_ray_go_on() {
    // Two blocks with a gap 0.5 < x < 0.75; the plane x = 0.6 lies in the gap: seen along
    // x every ray meets it outside the mesh, goes on and shows both blocks.
    let (pts, tets) = kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |i, _, _| i != 2);
    let f: Vec<f64> = pts.iter().map(|p| f_at(DVec3::from_array(*p))).collect();
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("f", 1, &f).unwrap();
    let cam = ortho_along(DVec3::new(-1.0, 0.0, 0.0), DVec3::splat(0.5), 1.5);
    same_as_plain(
        &mesh,
        &cam,
        THICK_TF,
        r#","slices":[{"origin":[0.6,0.5,0.5],"normal":[1,0,0]}]"#,
    );
    // Seen obliquely, the plane meets some rays in the gap, others inside the far block.
    let o = DVec3::new(0.6, 0.5, 0.5);
    let view = DVec3::new(-1.0, 0.0, -0.8);
    let cam = ortho_along(view, DVec3::splat(0.5), 1.5);
    let sc = scene(
        &cam,
        "f",
        CLEAR_TF,
        &format!(r#","slices":[{}]"#, slice_json(o, DVec3::X)),
    );
    let out = render(&mesh, &sc, &RenderOptions::default()).unwrap();
    let (mut drawn, mut missed) = (0, 0);
    for r in 0..sc.height() {
        for c in 0..sc.width() {
            let (_, p) = plane_point(&sc, r, c, o, DVec3::X);
            let got = out.image.get(r, c);
            // The plane x = 0.6 is never inside the mesh: nothing is drawn anywhere.
            assert_eq!(got[3], 0.0, "pixel {r},{c} at {p:?}");
            if inside_cube(p, 0.0) {
                missed += 1;
            } else {
                drawn += 1;
            }
        }
    }
    assert!(missed > 100 && drawn > 0);
}

#[test]
fn several_slices_and_clip_planes() {
    let Cube { mesh, .. } = cube();
    let view = DVec3::new(0.1, -0.2, -1.0);
    let cam = ortho_along(view, DVec3::splat(0.5), 0.8);
    let o1 = DVec3::new(0.5, 0.5, 0.3);
    let o2 = DVec3::new(0.5, 0.5, 0.7);
    let two = format!("{},{}", slice_json(o1, DVec3::Z), slice_json(o2, DVec3::Z));
    // The nearer slice (z = 0.7) wins, in either order.
    for list in [
        two.clone(),
        format!("{},{}", slice_json(o2, DVec3::Z), slice_json(o1, DVec3::Z)),
    ] {
        let sc = scene(&cam, "f", CLEAR_TF, &format!(r#","slices":[{list}]"#));
        let out = render(&mesh, &sc, &RenderOptions::default()).unwrap();
        for r in 0..sc.height() {
            for c in 0..sc.width() {
                let (_, p) = plane_point(&sc, r, c, o2, DVec3::Z);
                let want = tf_rgba(&sc, f_at(p));
                let got = out.image.get(r, c);
                for k in 0..4 {
                    assert!((f64::from(got[k]) - want[k]).abs() <= 1e-6);
                }
            }
        }
    }
    // A clip plane keeping z ≤ 0.6 removes the nearer slice: the far one shows. One keeping
    // x ≤ 0.5 as well removes the slice's part beyond it.
    let clip = r#","clip_planes":[{"origin":[0,0,0.6],"normal":[0,0,-1]},{"origin":[0.5,0,0],"normal":[-1,0,0]}]"#;
    let sc = scene(&cam, "f", CLEAR_TF, &format!(r#","slices":[{two}]{clip}"#));
    let out = render(&mesh, &sc, &RenderOptions::default()).unwrap();
    let (mut shown, mut cut) = (0, 0);
    for r in 0..sc.height() {
        for c in 0..sc.width() {
            let (_, p) = plane_point(&sc, r, c, o1, DVec3::Z);
            let got = out.image.get(r, c);
            if p.x < 0.5 - 1e-9 {
                shown += 1;
                let want = tf_rgba(&sc, f_at(p));
                for k in 0..4 {
                    assert!((f64::from(got[k]) - want[k]).abs() <= 1e-6, "{r},{c}");
                }
            } else if p.x > 0.5 + 1e-9 {
                cut += 1;
                assert_eq!(got, [0.0; 4], "{r},{c}: the clipped part of the slice");
            }
        }
    }
    assert!(shown > 100 && cut > 100);
}

#[test]
fn a_slice_through_nan_values_takes_the_nan_colour() {
    let (pts, tets) = kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |_, _, _| true);
    // NaN on the vertices with x > 0.6.
    let f: Vec<f64> = pts
        .iter()
        .map(|p| {
            if p[0] > 0.6 {
                f64::NAN
            } else {
                f_at(DVec3::from_array(*p))
            }
        })
        .collect();
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("f", 1, &f).unwrap();
    let tf = r#"{"points": [[-1.0, 0.1, 0.2, 0.9, 0.0], [3.0, 1.0, 0.1, 0.6, 0.0]], "unit_distance": 0.5, "nan_color": [0.0, 1.0, 0.0, 0.0]}"#;
    let o = DVec3::new(0.5, 0.5, 0.55);
    let cam = ortho_along(-DVec3::Z, DVec3::splat(0.5), 0.9);
    let sc = scene(
        &cam,
        "f",
        tf,
        &format!(r#","slices":[{}]"#, slice_json(o, DVec3::Z)),
    );
    let out = render(&mesh, &sc, &RenderOptions::default()).unwrap();
    let (mut nan, mut fine) = (0, 0);
    for r in 0..sc.height() {
        for c in 0..sc.width() {
            let (_, p) = plane_point(&sc, r, c, o, DVec3::Z);
            let got = out.image.get(r, c);
            if !inside_cube(p, 1e-9) {
                // The view is wider than the cube: beside it the ray misses.
                continue;
            }
            if p.x > 0.75 + 1e-6 {
                nan += 1;
                assert_eq!(got, [0.0, 1.0, 0.0, 1.0], "{r},{c}");
            } else if p.x < 0.5 - 1e-6 {
                fine += 1;
                let want = tf_rgba(&sc, f_at(p));
                for k in 0..4 {
                    assert!((f64::from(got[k]) - want[k]).abs() <= 1e-6);
                }
            }
        }
    }
    assert!(nan > 30 && fine > 30);
}

#[test]
fn the_depth_of_a_slice_is_its_distance() {
    let Cube { mesh, .. } = cube();
    let o = DVec3::new(0.5, 0.5, 0.55);
    let cam = ortho_along(-DVec3::Z, DVec3::splat(0.5), 0.9);
    let sc = scene(
        &cam,
        "f",
        CLEAR_TF,
        &format!(r#","slices":[{}]"#, slice_json(o, DVec3::Z)),
    );
    let out = render(
        &mesh,
        &sc,
        &RenderOptions {
            depth: true,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let depth = out.depth.unwrap();
    for r in 0..sc.height() {
        for c in 0..sc.width() {
            let (t, p) = plane_point(&sc, r, c, o, DVec3::Z);
            let d = depth[(r * sc.width() + c) as usize];
            if inside_cube(p, 1e-9) {
                assert!((f64::from(d) - t).abs() <= 1e-5 * t, "{r},{c}: {d} vs {t}");
            } else if !inside_cube(p, -1e-9) {
                assert!(d.is_nan(), "{r},{c}: beside the cube, depth {d}");
            }
        }
    }
}

#[test]
fn bad_slices_name_the_json_path() {
    let cam = ortho_along(-DVec3::Z, DVec3::splat(0.5), 0.9);
    let err = |extra: &str| {
        Scene::from_json_str(&format!(
            r#"{{"image":{{"width":8,"height":8}},"camera":{cam},"field":"f",
            "transfer_function":{CLEAR_TF}{extra}}}"#
        ))
        .unwrap_err()
        .to_string()
    };
    let cases = [
        (
            r#","slices":[{"origin":[0,0,0],"normal":[0,0,1]},{"origin":[0,0,0],"normal":[0,0,0]}]"#,
            "slices[1].normal",
        ),
        (
            r#","slices":[{"origin":[1e300,0,0],"normal":[0,0,1]}]"#,
            "slices[0].origin",
        ),
        (r#","slices":[{"origin":[0,0,0]}]"#, "slices[0]"),
        (
            r#","slices":[{"origin":[0,0,0],"normal":[0,0,1],"colour":1}]"#,
            "slices[0]",
        ),
        (r#","slices":{"origin":[0,0,0]}"#, "slices"),
    ];
    for (extra, path) in cases {
        let e = err(extra);
        assert!(e.contains(path), "{extra}: {e}");
        assert!(!e.contains('\n'), "{e}");
    }
    let seven = [r#"{"origin":[0,0,0],"normal":[0,0,1]}"#; 7].join(",");
    let e = err(&format!(r#","slices":[{seven}]"#));
    assert!(e.contains("slices") && e.contains("at most 6"), "{e}");
}
