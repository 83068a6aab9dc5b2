//! Opaque surfaces and depth input against an independent reference: the brute-force
//! clip-every-tet oracle (tests/common) with each ray clipped at its first triangle hit,
//! found here by a Möller–Trumbore test over every triangle (not the library's BVH or its
//! watertight test), then the surface's colour composited behind, opaque. The mesh has a
//! hole holding a closed body (the CFD case); a second surface cuts through tets and the
//! mesh boundary, a third lies entirely outside the mesh.

use crate::common;

use std::path::Path;

use common::{clip_all, integrate, merge, scene_json, test_tf, Interval, OracleTf};
use glam::DVec3;
use tetcast::render::{render, DepthImage, RenderOptions};
use tetcast::scene::Scene;
use tetcast::traverse::Ray;
use tetcast::Mesh;

/// A triangle of the reference, with the colour its surface has.
struct RefTri {
    v: [DVec3; 3],
    color: [f64; 3],
    shaded: bool,
}

/// An octahedron refined `levels` times onto the sphere (centre `c`, radius `r`).
fn sphere(c: DVec3, r: f64, levels: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut pos = vec![
        DVec3::X,
        -DVec3::X,
        DVec3::Y,
        -DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
    ];
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut out = Vec::new();
        for t in &tris {
            let mut m = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
                m[k] = *mid.entry((a, b)).or_insert_with(|| {
                    pos.push((0.5 * (pos[a as usize] + pos[b as usize])).normalize());
                    (pos.len() - 1) as u32
                });
            }
            out.push([t[0], m[0], m[2]]);
            out.push([t[1], m[1], m[0]]);
            out.push([t[2], m[2], m[1]]);
            out.push([m[0], m[1], m[2]]);
        }
        tris = out;
    }
    (pos.into_iter().map(|p| c + p * r).collect(), tris)
}

fn obj_text(pos: &[DVec3], tris: &[[u32; 3]]) -> String {
    let mut s = String::from("# test surface\no body\n");
    for p in pos {
        s += &format!("v {:?} {:?} {:?}\n", p.x, p.y, p.z);
    }
    for t in tris {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

/// Möller–Trumbore, two-sided: the distance where `ray` meets the triangle (t > 0) and
/// the smallest barycentric weight (how close to an edge).
fn mt(ray: &Ray, v: &[DVec3; 3]) -> Option<(f64, f64)> {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let p = ray.dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-14 {
        return None;
    }
    let s = ray.origin - v[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let w = ray.dir.dot(q) / det;
    if u < 0.0 || w < 0.0 || u + w > 1.0 {
        return None;
    }
    let t = e2.dot(q) / det;
    (t > 0.0).then_some((t, u.min(w).min(1.0 - u - w)))
}

/// The first triangle hit: (t, index, smallest weight).
fn first_tri(ray: &Ray, tris: &[RefTri]) -> Option<(f64, usize, f64)> {
    let mut best: Option<(f64, usize, f64)> = None;
    for (i, tr) in tris.iter().enumerate() {
        if let Some((t, m)) = mt(ray, &tr.v) {
            if best.is_none_or(|b| t < b.0) {
                best = Some((t, i, m));
            }
        }
    }
    best
}

/// The oracle's intervals clipped at `t_hit` (the scalar interpolated at the cut).
fn clip_at(iv: &[Interval], t_hit: f64) -> Vec<Interval> {
    iv.iter()
        .filter(|i| i.t0 < t_hit)
        .map(|i| {
            let mut c = *i;
            if c.t1 > t_hit {
                c.s1 = i.s0 + (i.s1 - i.s0) * (t_hit - i.t0) / (i.t1 - i.t0);
                c.t1 = t_hit;
            }
            c
        })
        .collect()
}

/// The reference colour of a surface hit: flat, or Blinn–Phong with the default headlight
/// (ambient 0.3, diffuse 0.7, specular 0.2, shininess 32; with L = V the half vector is V).
fn surface_rgb(tr: &RefTri, ray: &Ray) -> [f64; 3] {
    if !tr.shaded {
        return tr.color;
    }
    let n = (tr.v[1] - tr.v[0]).cross(tr.v[2] - tr.v[0]).normalize();
    let c = n.dot(ray.dir).abs();
    tr.color
        .map(|x| (x * (0.3 + 0.7 * c) + 0.2 * c.powf(32.0)).clamp(0.0, 1.0))
}

struct Case {
    pts: Vec<[f64; 3]>,
    tets: Vec<[u32; 4]>,
    s: Vec<f64>,
    mesh: Mesh,
    tris: Vec<RefTri>,
    surfaces_json: String,
    _dir: common::bin::Scratch,
}

/// The grid [0, 2]³ (6³ Kuhn cubes) without its middle 2³ cubes (a hole [2/3, 4/3]³), the
/// smooth field; a sphere (r 0.3) in the hole, a triangle through the mesh's side, one
/// outside it, written as OBJ and STL files.
fn case(name: &str, shaded: bool) -> Case {
    let (pts, tets) = common::kuhn_grid((6, 6, 6), 1.0 / 3.0, DVec3::ZERO, |i, j, k| {
        !((2..4).contains(&i) && (2..4).contains(&j) && (2..4).contains(&k))
    });
    let s = common::smooth_field(&pts);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("f", 1, &s).unwrap();
    let dir = common::bin::Scratch::new(&format!("surfaces-{name}-{shaded}"));
    let (sp, st) = sphere(DVec3::splat(1.0), 0.3, 2);
    std::fs::write(dir.path("body.obj"), obj_text(&sp, &st)).unwrap();
    // Through tets and out of the mesh's +x side; its vertices are not on tet faces.
    let cut = [
        DVec3::new(1.45, 0.13, 0.21),
        DVec3::new(2.61, 1.07, 0.97),
        DVec3::new(1.52, 1.93, 1.84),
    ];
    std::fs::write(dir.path("cut.obj"), obj_text(&cut, &[[0, 1, 2]])).unwrap();
    // Entirely outside the mesh (below it, seen by the camera).
    let out = [
        DVec3::new(-0.9, -0.4, -0.35),
        DVec3::new(1.2, -1.1, -0.3),
        DVec3::new(0.1, 1.3, -0.4),
    ];
    std::fs::write(dir.path("outside.stl"), ascii_stl(&out)).unwrap();
    let colors = [[0.9, 0.8, 0.2], [0.2, 0.7, 0.9], [0.5, 0.9, 0.4]];
    let mut tris = Vec::new();
    for t in &st {
        tris.push(RefTri {
            v: t.map(|i| sp[i as usize]),
            color: colors[0],
            shaded,
        });
    }
    tris.push(RefTri {
        v: cut,
        color: colors[1],
        shaded,
    });
    tris.push(RefTri {
        v: out,
        color: colors[2],
        shaded,
    });
    let lighting = if shaded { "shaded" } else { "none" };
    let entries: Vec<String> = ["body.obj", "cut.obj", "outside.stl"]
        .iter()
        .zip(colors)
        .map(|(f, c)| {
            format!(
                r#"{{"path":{:?},"color":[{},{},{}],"lighting":"{lighting}"}}"#,
                dir.arg(f),
                c[0],
                c[1],
                c[2]
            )
        })
        .collect();
    Case {
        pts,
        tets,
        s,
        mesh,
        tris,
        surfaces_json: format!(r#","surfaces":[{}]"#, entries.join(",")),
        _dir: dir,
    }
}

fn ascii_stl(v: &[DVec3; 3]) -> String {
    let mut s = String::from("solid outside\n  facet normal 0 0 1\n    outer loop\n");
    for p in v {
        s += &format!("      vertex {:?} {:?} {:?}\n", p.x, p.y, p.z);
    }
    s + "    endloop\n  endfacet\nendsolid outside\n"
}

const CAMS: [&str; 3] = [
    r#"{"projection":"perspective","eye":[4.2,-2.9,2.6],"target":[1,1,0.8],"up":[0,0,1],"fov_y_deg":36}"#,
    r#"{"projection":"orthographic","eye":[1.05,-3.5,1.02],"target":[1.05,1,1.02],"up":[0,0,1],"height":3.4}"#,
    // From inside the hole, next to the body: rays start in empty space inside the mesh.
    r#"{"projection":"perspective","eye":[1.0,0.72,0.75],"target":[1.9,1.9,1.4],"up":[0,0,1],"fov_y_deg":80}"#,
];

/// Largest difference between the rendered image and the oracle over pixels whose first
/// triangle hit is not within 1e-7 (barycentric) of an edge; the pixels skipped, and the
/// pixels showing a surface.
fn compare(
    c: &Case,
    scene: &Scene,
    tf: &OracleTf,
    got: &tetcast::image::Image,
) -> (f64, usize, usize) {
    let (mut worst, mut skipped, mut on_surface) = (0.0f64, 0, 0);
    for r in 0..scene.height() {
        for col in 0..scene.width() {
            let ray = scene.camera.ray(r, col);
            let iv = merge(&clip_all(&c.pts, &c.tets, Some(&c.s), None, &ray));
            let hit = first_tri(&ray, &c.tris);
            let want = match hit {
                Some((_, _, m)) if m < 1e-7 => {
                    skipped += 1;
                    continue;
                }
                Some((t, i, _)) => {
                    on_surface += 1;
                    let front = integrate(&clip_at(&iv, t), tf, 2e-4);
                    let rgb = surface_rgb(&c.tris[i], &ray);
                    let k = 1.0 - front[3];
                    [
                        front[0] + k * rgb[0],
                        front[1] + k * rgb[1],
                        front[2] + k * rgb[2],
                        1.0,
                    ]
                }
                None => integrate(&iv, tf, 2e-4),
            };
            let g = got.get(r, col);
            for k in 0..4 {
                worst = worst.max((f64::from(g[k]) - want[k]).abs());
            }
        }
    }
    (worst, skipped, on_surface)
}

#[test]
fn dvr_with_surfaces_matches_the_clipped_oracle() {
    let tf = test_tf();
    for shaded in [false, true] {
        let c = case("c1", shaded);
        for cam in CAMS {
            let scene =
                Scene::from_json_str(&scene_json(40, 30, cam, "f", &tf, &c.surfaces_json)).unwrap();
            assert_eq!(scene.surfaces.len(), 3);
            let out = render(&c.mesh, &scene, &RenderOptions::default()).unwrap();
            assert_eq!(out.stats.lost_rays, 0);
            let (worst, skipped, on) = compare(&c, &scene, &tf, &out.image);
            eprintln!("shaded {shaded}: worst {worst:.2e}, skipped {skipped}, on {on}");
            assert!(
                worst < 1e-5,
                "shaded {shaded}, {cam}: max difference {worst}"
            );
            assert!(skipped < 8, "{skipped} pixels next to edges");
            assert!(on > 80, "only {on} pixels show a surface ({cam})");
        }
    }
}

#[test]
fn the_grid_marcher_stops_at_surfaces_too() {
    use tetcast::grid::{resample_field, ResampleOptions, Resolution};
    use tetcast::integrate::compositing::PixelSetup;
    use tetcast::render::shade_ray;
    let c = case("c2", false);
    let tf = test_tf();
    let cam = CAMS[0];
    let scene = Scene::from_json_str(&scene_json(40, 30, cam, "f", &tf, &c.surfaces_json)).unwrap();
    let opts = ResampleOptions::new(Resolution::Longest(13));
    let (vol, _) =
        resample_field(&c.mesh, "f", tetcast::mesh::Component::Magnitude, &opts).unwrap();
    let out = tetcast::render::render(
        &vol,
        &scene,
        &tetcast::render::RenderOptions {
            skipping: tetcast::render::Skipping::Off,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    // Each pixel: the marcher's own ray limited at the brute-force hit, the colour behind.
    let sc = scene.fitted(vol.range()).unwrap().into_owned();
    let comp = sc.compositing();
    let marcher = tetcast::grid::march::Marcher::new(
        &vol,
        tetcast::render::march_options(&vol, &sc, false),
        None,
    )
    .unwrap();
    let setup = PixelSetup {
        compositing: &comp,
        tf: &sc.transfer_function,
        grads: None,
        max_grad: 0.0,
        depth_threshold: None,
        clip: &sc.clipping,
        samples_per_pixel: 1,
        pixel_filter: tetcast::camera::PixelFilter::Box,
        transparent: None,
        preintegration: None,
        context: &sc.context,
        iso_colors: None,
        shadows: None,
        surface_shadows: None,
    };
    let mut hits = 0;
    for r in 0..scene.height() {
        for col in 0..scene.width() {
            let ray = scene.camera.ray(r, col);
            let (lim, rgb) = match first_tri(&ray, &c.tris) {
                Some((_, _, m)) if m < 1e-7 => continue,
                Some((t, i, _)) => {
                    hits += 1;
                    (ray.with_t_max(t), Some(c.tris[i].color))
                }
                None => (ray, None),
            };
            let mut st = tetcast::traverse::TraceStats::default();
            let p = shade_ray(&marcher, &lim, &setup, &mut (), &mut st);
            let mut want = p.rgba;
            if let Some(rgb) = rgb {
                let k = 1.0 - want[3];
                want = [
                    want[0] + k * rgb[0],
                    want[1] + k * rgb[1],
                    want[2] + k * rgb[2],
                    1.0,
                ];
            }
            let g = out.image.get(r, col);
            for k in 0..4 {
                assert!(
                    (f64::from(g[k]) - want[k]).abs() < 1e-6,
                    "pixel {r},{col}: {g:?} vs {want:?}"
                );
            }
        }
    }
    assert!(hits > 40);
}

/// The oracle's mode values on the clipped intervals.
fn mip(iv: &[Interval]) -> f64 {
    iv.iter().map(|i| i.s0.max(i.s1)).fold(f64::NAN, f64::max)
}

fn average(iv: &[Interval]) -> f64 {
    let len: f64 = iv.iter().map(|i| i.t1 - i.t0).sum();
    let int: f64 = iv.iter().map(|i| 0.5 * (i.s0 + i.s1) * (i.t1 - i.t0)).sum();
    if len > 0.0 {
        int / len
    } else {
        f64::NAN
    }
}

fn first_iso(iv: &[Interval], v: f64) -> f64 {
    for i in iv {
        if (i.s0 - v) * (i.s1 - v) <= 0.0 && i.s0 != i.s1 {
            return i.t0 + (v - i.s0) / (i.s1 - i.s0) * (i.t1 - i.t0);
        }
    }
    f64::NAN
}

#[test]
fn mip_average_and_iso_values_stop_at_the_surface() {
    let c = case("c3", false);
    let tf = test_tf();
    for (mode, extra) in [
        ("mip", r#","mode":"mip""#),
        ("average", r#","mode":"average""#),
        ("iso", r#","mode":"iso","isovalue":4.2"#),
    ] {
        for cam in &CAMS[..2] {
            let scene = Scene::from_json_str(&scene_json(
                24,
                18,
                cam,
                "f",
                &tf,
                &format!("{extra}{}", c.surfaces_json),
            ))
            .unwrap();
            let out = render(&c.mesh, &scene, &RenderOptions::default()).unwrap();
            let vals = out.values.as_ref().unwrap();
            let (mut checked, mut nan_before_surface) = (0, 0);
            for r in 0..scene.height() {
                for col in 0..scene.width() {
                    let ray = scene.camera.ray(r, col);
                    let iv = merge(&clip_all(&c.pts, &c.tets, Some(&c.s), None, &ray));
                    let (iv, hit) = match first_tri(&ray, &c.tris) {
                        Some((_, _, m)) if m < 1e-7 => continue,
                        Some((t, i, _)) => (clip_at(&iv, t), Some(i)),
                        None => (iv, None),
                    };
                    let want = match mode {
                        "mip" => mip(&iv),
                        "average" => average(&iv),
                        _ => first_iso(&iv, 4.2),
                    };
                    let got = vals[(r * scene.width() + col) as usize] as f64;
                    if want.is_nan() {
                        assert!(
                            got.is_nan(),
                            "{mode} {r},{col}: {got} where the oracle has none"
                        );
                        nan_before_surface += usize::from(hit.is_some());
                    } else {
                        let tol = 1e-5 * (1.0 + want.abs());
                        assert!(
                            (got - want).abs() < tol,
                            "{mode} {r},{col}: {got} vs {want}"
                        );
                    }
                    checked += 1;
                }
            }
            assert!(checked > 300, "{mode}: {checked}");
            if mode != "average" {
                // Rays that hit a surface before any volume: no value.
                assert!(
                    nan_before_surface > 0 || cam.contains("orthographic"),
                    "{mode}"
                );
            }
        }
    }
}

#[test]
fn depth_output_is_the_surface_where_the_volume_stays_transparent() {
    let c = case("c4", false);
    // Faint volume: opacity 0.02 per unit distance everywhere.
    let tf = OracleTf {
        points: vec![[0.0, 0.2, 0.3, 0.9, 0.02], [6.0, 0.9, 0.2, 0.1, 0.02]],
        unit: 1.0,
        attenuation: false,
    };
    let scene =
        Scene::from_json_str(&scene_json(40, 30, CAMS[0], "f", &tf, &c.surfaces_json)).unwrap();
    let out = render(
        &c.mesh,
        &scene,
        &RenderOptions {
            depth: true,
            ..Default::default()
        },
    )
    .unwrap();
    let d = out.depth.unwrap();
    let mut n = 0;
    for r in 0..scene.height() {
        for col in 0..scene.width() {
            let ray = scene.camera.ray(r, col);
            let got = d[(r * scene.width() + col) as usize];
            match first_tri(&ray, &c.tris) {
                Some((_, _, m)) if m < 1e-7 => {}
                Some((t, _, _)) => {
                    assert!(
                        ((got as f64) - t).abs() < 1e-5 * t,
                        "{r},{col}: {got} vs {t}"
                    );
                    n += 1;
                }
                None => assert!(got.is_nan(), "{r},{col}: depth {got} without a surface"),
            }
        }
    }
    assert!(n > 60);
}

/// Distances to the plane x + y = 2.3 along each ray (NaN where it is behind or parallel),
/// with a band of pixels left unlimited (+inf).
fn plane_depth(scene: &Scene) -> Vec<f32> {
    let n = DVec3::new(1.0, 1.0, 0.0);
    let mut v = Vec::new();
    for r in 0..scene.height() {
        for col in 0..scene.width() {
            let ray = scene.camera.ray(r, col);
            let t = (2.3 - n.dot(ray.origin)) / n.dot(ray.dir);
            v.push(if col < 3 {
                f32::INFINITY
            } else if t > 0.0 {
                t as f32
            } else {
                f32::NAN
            });
        }
    }
    v
}

#[test]
fn depth_input_ends_rays_transparently() {
    let c = case("c5", false);
    let tf = test_tf();
    for cam in &CAMS[..2] {
        let scene = Scene::from_json_str(&scene_json(26, 20, cam, "f", &tf, "")).unwrap();
        let t = plane_depth(&scene);
        let depth = DepthImage::new(scene.width(), scene.height(), t.clone()).unwrap();
        let out = render(
            &c.mesh,
            &scene,
            &RenderOptions {
                depth_in: Some(&depth),
                ..Default::default()
            },
        )
        .unwrap();
        let mut worst = 0.0f64;
        let mut limited = 0;
        for r in 0..scene.height() {
            for col in 0..scene.width() {
                let ray = scene.camera.ray(r, col);
                let mut iv = merge(&clip_all(&c.pts, &c.tets, Some(&c.s), None, &ray));
                let tk = t[(r * scene.width() + col) as usize];
                if tk.is_finite() {
                    // The distance as the renderer sees it (the f32 of the file).
                    iv = clip_at(&iv, tk as f64);
                    limited += 1;
                }
                let want = integrate(&iv, &tf, 2e-4);
                let g = out.image.get(r, col);
                for k in 0..4 {
                    worst = worst.max((f64::from(g[k]) - want[k]).abs());
                }
            }
        }
        assert!(worst < 1e-3, "{cam}: max difference {worst}");
        assert!(limited > 200);
    }
    // With surfaces: the nearer of the two ends the ray.
    let scene =
        Scene::from_json_str(&scene_json(26, 20, CAMS[0], "f", &tf, &c.surfaces_json)).unwrap();
    let t = plane_depth(&scene);
    let depth = DepthImage::new(26, 20, t.clone()).unwrap();
    let out = render(
        &c.mesh,
        &scene,
        &RenderOptions {
            depth_in: Some(&depth),
            ..Default::default()
        },
    )
    .unwrap();
    let (mut by_surface, mut by_depth) = (0, 0);
    for r in 0..20 {
        for col in 0..26 {
            let ray = scene.camera.ray(r, col);
            let iv = merge(&clip_all(&c.pts, &c.tets, Some(&c.s), None, &ray));
            let tk = t[(r * 26 + col) as usize] as f64;
            let hit = first_tri(&ray, &c.tris);
            if hit.is_some_and(|h| h.2 < 1e-7) {
                continue;
            }
            let want = match hit {
                Some((th, i, _)) if tk.is_nan() || th <= tk => {
                    by_surface += 1;
                    let f = integrate(&clip_at(&iv, th), &tf, 2e-4);
                    let rgb = c.tris[i].color;
                    let k = 1.0 - f[3];
                    [f[0] + k * rgb[0], f[1] + k * rgb[1], f[2] + k * rgb[2], 1.0]
                }
                _ if tk.is_finite() => {
                    by_depth += 1;
                    integrate(&clip_at(&iv, tk), &tf, 2e-4)
                }
                _ => integrate(&iv, &tf, 2e-4),
            };
            let g = out.image.get(r, col);
            for k in 0..4 {
                assert!(
                    (f64::from(g[k]) - want[k]).abs() < 1e-3,
                    "{r},{col}: {g:?} vs {want:?}"
                );
            }
        }
    }
    assert!(by_surface > 10 && by_depth > 10, "{by_surface} {by_depth}");
}

#[test]
fn depth_input_of_the_wrong_size_is_an_error() {
    let c = case("c6", false);
    let scene = Scene::from_json_str(&scene_json(8, 6, CAMS[0], "f", &test_tf(), "")).unwrap();
    let d = DepthImage::new(6, 8, vec![1.0; 48]).unwrap();
    let e = render(
        &c.mesh,
        &scene,
        &RenderOptions {
            depth_in: Some(&d),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("the depth input is 6x8, the image 8x6"), "{e}");
    let e = DepthImage::new(2, 2, vec![1.0, -0.5, f32::NAN, f32::INFINITY]).unwrap_err();
    assert!(e.contains("depth -0.5 at row 0, column 1"), "{e}");
    assert!(DepthImage::new(2, 2, vec![1.0, 0.0, 2.0, 2.0]).is_err());
    assert!(DepthImage::new(2, 2, vec![f32::NEG_INFINITY; 4]).is_err());
    assert!(DepthImage::new(2, 2, vec![1.0; 3]).is_err());
}

fn npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend((h.len() as u16).to_le_bytes());
    b.extend(h.as_bytes());
    b.extend(data);
    b
}

#[test]
fn the_cli_takes_a_depth_input() {
    use common::bin::{expect_error, expect_ok, run, Scratch};
    let d = Scratch::new("depth-in");
    let c = case("c7", false);
    let tf = test_tf();
    let json = scene_json(26, 20, CAMS[0], "f", &tf, &c.surfaces_json);
    let scene = Scene::from_json_str(&json).unwrap();
    std::fs::write(d.path("scene.json"), &json).unwrap();
    tetcast::io::vtu::write_vtu(
        &d.path("m.vtu"),
        &mesh_raw(&c),
        tetcast::io::vtu::VtuEncoding::Binary { zlib: false },
    )
    .unwrap();
    let t = plane_depth(&scene);
    std::fs::write(
        d.path("d.npy"),
        tetcast::image::npy_bytes_f32(&[20, 26], &t),
    )
    .unwrap();
    let out = run(&[
        "render",
        &d.arg("m.vtu"),
        "--scene",
        &d.arg("scene.json"),
        "-o",
        &d.arg("o.png"),
        "--raw",
        &d.arg("o.npy"),
        "--depth-in",
        &d.arg("d.npy"),
        "-q",
    ]);
    expect_ok(&out);
    let raw = common::images::npy_f32(&std::fs::read(d.path("o.npy")).unwrap());
    let depth = DepthImage::new(26, 20, t).unwrap();
    let lib = render(
        &c.mesh,
        &scene,
        &RenderOptions {
            depth_in: Some(&depth),
            ..Default::default()
        },
    )
    .unwrap();
    let want: Vec<f32> = lib.image.pixels.iter().flatten().copied().collect();
    assert_eq!(raw, want, "the CLI's image is the library's");
    // Errors: one line each.
    let bad: [(&str, Vec<u8>, &[&str]); 5] = [
        (
            "size.npy",
            tetcast::image::npy_bytes_f32(&[10, 26], &[1.0; 260]),
            &[
                "size.npy",
                "--depth-in is 26x10 (width x height), the image is 26x20",
            ],
        ),
        (
            "f8.npy",
            npy("<f8", "(20, 26)", &[0u8; 20 * 26 * 8]),
            &["f8.npy", "dtype '<f8': a depth image must be float32"],
        ),
        (
            "shape.npy",
            npy("<f4", "(20, 26, 1)", &[0u8; 20 * 26 * 4]),
            &[
                "shape.npy",
                "shape (20, 26, 1): a depth image is (height, width)",
            ],
        ),
        (
            "neg.npy",
            tetcast::image::npy_bytes_f32(&[20, 26], &[-1.0; 520]),
            &[
                "neg.npy",
                "depth -1 at row 0, column 0: distances must be > 0",
            ],
        ),
        (
            "short.npy",
            npy("<f4", "(20, 26)", &[0u8; 100]),
            &[
                "short.npy",
                "shape (20, 26) needs 2080 bytes of data, the file has 100",
            ],
        ),
    ];
    for (name, bytes, frags) in bad {
        std::fs::write(d.path(name), bytes).unwrap();
        let out = run(&[
            "render",
            &d.arg("m.vtu"),
            "--scene",
            &d.arg("scene.json"),
            "-o",
            &d.arg("e.png"),
            "--depth-in",
            &d.arg(name),
        ]);
        expect_error(&out, frags);
    }
}

fn mesh_raw(c: &Case) -> tetcast::io::RawMesh {
    tetcast::io::RawMesh {
        points: c.pts.clone(),
        cells: tetcast::io::Cells::from_tets(c.tets.clone()),
        point_fields: vec![tetcast::io::RawField {
            name: "f".into(),
            components: 1,
            values: c.s.clone(),
        }],
        cell_fields: Vec::new(),
        skipped: Default::default(),
        time_step: None,
        active_scalars: None,
    }
}

#[test]
fn scene_errors_name_the_surface() {
    let d = common::bin::Scratch::new("surface-errors");
    std::fs::write(d.path("tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let tf = test_tf();
    let cam = CAMS[0];
    let err = |surfaces: &str| {
        Scene::from_json_str(&scene_json(
            8,
            8,
            cam,
            "f",
            &tf,
            &format!(r#","surfaces":{surfaces}"#),
        ))
        .unwrap_err()
        .to_string()
    };
    let ok = d.arg("tri.obj");
    let e = err(&format!(
        r#"[{{"path":{ok:?}}},{{"path":{ok:?},"color":[0.1,0.2,1.5]}}]"#
    ));
    assert_eq!(e, "scene: at surfaces[1].color[2]: 1.5 is outside [0, 1]");
    let e = err(&format!(r#"[{{"path":{ok:?},"color":[0.1,"x",0.2]}}]"#));
    assert!(e.starts_with("scene: at surfaces[0].color[1]: "), "{e}");
    let e = err(&format!(r#"[{{"path":{ok:?},"lighting":"phong"}}]"#));
    assert!(
        e.contains("surfaces[0].lighting") && e.contains("\"none\" or \"shaded\""),
        "{e}"
    );
    let e = err(&format!(r#"[{{"path":{ok:?},"colour":[1,1,1]}}]"#));
    assert!(e.contains("surfaces[0]") && e.contains("colour"), "{e}");
    let e = err(r#"[{"path":"no/such/file.obj"}]"#);
    assert!(
        e.starts_with("scene: at surfaces[0].path: no/such/file.obj: "),
        "{e}"
    );
    let e = err(&format!(r#"[{{"path":{:?}}}]"#, d.arg("tri.ply")));
    assert!(
        e.contains("surfaces[0].path") && e.contains(".obj, .stl or .vtp"),
        "{e}"
    );
    // A scene file: relative to its folder; errors name the scene file too.
    std::fs::write(
        d.path("s.json"),
        scene_json(
            8,
            8,
            cam,
            "f",
            &tf,
            r#","surfaces":[{"path":"tri.obj","color":[2,0,0]}]"#,
        ),
    )
    .unwrap();
    let e = Scene::from_file(&d.path("s.json")).unwrap_err().to_string();
    assert!(
        e.ends_with("s.json: scene: at surfaces[0].color[0]: 2 is outside [0, 1]"),
        "{e}"
    );
    std::fs::write(
        d.path("s.json"),
        scene_json(8, 8, cam, "f", &tf, r#","surfaces":[{"path":"tri.obj"}]"#),
    )
    .unwrap();
    let s = Scene::from_file(&d.path("s.json")).unwrap();
    assert_eq!(s.surfaces[0].geometry.triangle_count(), 1);
    // A scene given as text: relative to the current directory (the tests run in the
    // repository root, where target/tmp/… is).
    let rel = d
        .path("tri.obj")
        .strip_prefix(common::bin::root())
        .unwrap()
        .to_string_lossy()
        .into_owned();
    let s = Scene::from_json_str(&scene_json(
        8,
        8,
        cam,
        "f",
        &tf,
        &format!(r#","surfaces":[{{"path":{rel:?}}}]"#),
    ))
    .unwrap();
    assert_eq!(s.surfaces.len(), 1);
    // A malformed file: the reader's one-line error naming the file.
    std::fs::write(
        d.path("bad.stl"),
        "solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 zero\n",
    )
    .unwrap();
    let e = err(&format!(r#"[{{"path":{:?}}}]"#, d.arg("bad.stl")));
    assert!(
        e.ends_with(
            "bad.stl: line 4: vertex: value 2 is \"zero\", not a number of the expected type"
        ),
        "{e}"
    );
    assert!(!e.contains('\n'));
}

#[test]
fn obj_materials_give_the_colour_when_the_scene_has_none() {
    let d = common::bin::Scratch::new("surface-mtl");
    std::fs::write(
        d.path("m.mtl"),
        "# materials\nnewmtl red\nKd 0.9 0.1 0.1\nnewmtl plain\nNs 10\n",
    )
    .unwrap();
    std::fs::write(
        d.path("two.obj"),
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n\
         o a\nusemtl red\nf 1//1 2//2 3//3\no b\nusemtl plain\nf 2//2 4//4 3//3\n",
    )
    .unwrap();
    let m = tetcast::io::obj::read_obj(&d.path("two.obj")).unwrap();
    assert_eq!(m.triangles.len(), 2);
    assert_eq!(
        m.colors,
        Some(vec![[0.9, 0.1, 0.1], tetcast::surface::DEFAULT_COLOR])
    );
    assert!(m.normals.is_some());
    // Quads and polygons are fanned into triangles.
    std::fs::write(
        d.path("quad.obj"),
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\nf 1 2 3 4 5\n",
    )
    .unwrap();
    assert_eq!(
        tetcast::io::obj::read_obj(&d.path("quad.obj"))
            .unwrap()
            .triangles
            .len(),
        3
    );
    // MTL errors name the MTL file and line.
    std::fs::write(d.path("m.mtl"), "newmtl red\nKd 0.9 0.1\n").unwrap();
    let e = tetcast::io::obj::read_obj(&d.path("two.obj"))
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with("m.mtl: line 2: 'Kd' needs 3 numbers (r g b), found 2"),
        "{e}"
    );
    std::fs::write(d.path("m.mtl"), "Kd 1 1 1\n").unwrap();
    let e = tetcast::io::obj::read_obj(&d.path("two.obj"))
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with("m.mtl: line 1: 'Kd' before any 'newmtl'"),
        "{e}"
    );
    std::fs::remove_file(d.path("m.mtl")).unwrap();
    let e = tetcast::io::obj::read_obj(&d.path("two.obj"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("m.mtl"), "{e}");
    // Bad OBJ: a face index past the vertices.
    std::fs::write(d.path("bad.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 9\n").unwrap();
    let e = tetcast::io::obj::read_obj(&d.path("bad.obj"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.obj") && !e.contains('\n'), "{e}");
}

#[test]
fn binary_stl_is_read_and_checked_against_its_size() {
    let tri = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5]];
    let mut b = vec![b's', b'o', b'l', b'i', b'd'];
    b.resize(80, b' ');
    b.extend(2u32.to_le_bytes());
    for k in 0..2 {
        b.extend([0u8; 12]);
        for v in tri {
            for x in v {
                b.extend((x + k as f32).to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    let p = Path::new("b.stl");
    let m = tetcast::io::stl::parse_stl(&b, p).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [3, 4, 5]]);
    assert_eq!(m.positions[5], DVec3::new(1.0, 2.0, 1.5));
    // A header claiming far more triangles than the bytes hold: refused before allocating.
    let mut big = b.clone();
    big[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
    big[0] = b'x';
    let e = tetcast::io::stl::parse_stl(&big, p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("claims 4294967295 triangles"), "{e}");
    let e = tetcast::io::stl::parse_stl(b"abc", p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("84-byte header"), "{e}");
}

mod never_panic {
    use super::*;
    use common::readers::{edits, mutate, mutation_config};
    use proptest::prelude::*;

    const OBJ: &[u8] = b"mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 1\nvt 0 0\nvn 0 0 1\no a\nusemtl red\nf 1/1/1 2/1/1 3/1/1\nf -1 -2 -3\ng b\nf 1 2 3 4\nl 1 2\n";
    const MTL: &[u8] = b"newmtl red\nKd 0.5 0.5 0.5\nKa 1 1 1\n";
    const STL: &[u8] = b"solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid s\n";

    proptest! {
        #![proptest_config(mutation_config())]
        #[test]
        fn mutated_obj_mtl_and_stl_never_panic(e in edits(), which in 0u8..3) {
            let p = Path::new("x");
            match which {
                0 => {
                    let b = mutate(OBJ, &e);
                    let _ = tetcast::io::obj::parse_obj(&b, p, &|_| Ok((MTL.to_vec(), p.into())));
                }
                1 => {
                    let m = mutate(MTL, &e);
                    let _ = tetcast::io::obj::parse_obj(OBJ, p, &|_| Ok((m.clone(), p.into())));
                }
                _ => {
                    let b = mutate(STL, &e);
                    if let Err(err) = tetcast::io::stl::parse_stl(&b, p) {
                        prop_assert!(!err.to_string().contains('\n'));
                    }
                }
            }
        }
    }
}

#[test]
fn vtk_polydata_files_are_read_in_every_encoding() {
    use std::collections::{BTreeSet, HashMap};
    let dir = common::bin::root().join("tests/data/surfaces");
    // A triangle as the sorted float32 bit patterns of its three vertices (the files hold
    // float32; orientation ignored).
    let key = |m: &tetcast::surface::TriangleMesh, t: [u32; 3]| {
        let mut v = t.map(|i| {
            m.positions[i as usize]
                .to_array()
                .map(|x| (x as f32).to_bits())
        });
        v.sort();
        v
    };
    let mut sets = Vec::new();
    for name in ["sphere.vtp", "sphere_ascii.vtp", "sphere_strips.vtp"] {
        let m = tetcast::io::read_surface(&dir.join(name)).unwrap();
        assert_eq!(m.triangles.len(), 64, "{name}");
        for p in &m.positions {
            assert!((p.length() - 0.5).abs() < 1e-6, "{name}: {p}");
        }
        let n = m.normals.as_ref().expect("point normals");
        for (p, nr) in m.positions.iter().zip(n) {
            assert!(
                (*nr - *p * 2.0).length() < 1e-6,
                "{name}: normal {nr} at {p}"
            );
        }
        // Closed: every edge in exactly two triangles.
        let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        assert!(edges.values().all(|&c| c == 2), "{name}: not closed");
        let set: BTreeSet<_> = m.triangles.iter().map(|&t| key(&m, t)).collect();
        assert_eq!(set.len(), 64);
        sets.push(set);
    }
    assert!(sets[0] == sets[1], "ascii: other triangles");
    assert!(sets[0] == sets[2], "strips: other triangles");
    // Errors name the file and the element.
    let p = Path::new("s.vtp");
    let e = tetcast::io::vtp::parse_vtp(
        br#"<VTKFile type="UnstructuredGrid"><UnstructuredGrid/></VTKFile>"#,
        p,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("s.vtp") && e.contains("must be PolyData"), "{e}");
    let bad = br#"<VTKFile type="PolyData"><PolyData><Piece NumberOfPoints="3" NumberOfPolys="1">
      <Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0</DataArray></Points>
      <Polys><DataArray type="Int64" Name="connectivity" format="ascii">0 1 7</DataArray>
      <DataArray type="Int64" Name="offsets" format="ascii">3</DataArray></Polys></Piece></PolyData></VTKFile>"#;
    let e = tetcast::io::vtp::parse_vtp(bad, p).unwrap_err().to_string();
    assert!(
        e.contains("Piece 0 / Polys") && e.contains("cell 0 refers to point 7 of 3"),
        "{e}"
    );
    let src = std::fs::read(dir.join("sphere_strips.vtp")).unwrap();
    proptest::test_runner::TestRunner::new(common::readers::mutation_config())
        .run(&common::readers::edits(), |e| {
            let b = common::readers::mutate(&src, &e);
            if let Err(err) = tetcast::io::vtp::parse_vtp(&b, p) {
                proptest::prop_assert!(!err.to_string().contains('\n'));
            }
            Ok(())
        })
        .unwrap();
}
