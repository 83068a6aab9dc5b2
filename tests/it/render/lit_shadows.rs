//! Shadows of shaded scenes and of isosurfaces: shaded DVR with several directional lights
//! and a headlight (closed form: a slab of known extinction above an emitting block),
//! shaded and unshaded isosurfaces shadowed by a transparent isosurface (closed form),
//! secondary rays to isosurface hits through vertices, edges and boundary faces, the
//! torus with DVR and isosurfaces.

use crate::common;

use common::*;
use glam::DVec3;
use tetcast::integrate::iso::IsoSurface;
use tetcast::integrate::shading::{Light, Shading};
use tetcast::render::shadows::{surface_transmittance_to_light, vertex_transmittance_builds};
use tetcast::render::{render, RenderOptions, RenderOutput};
use tetcast::scene::Scene;
use tetcast::traverse::{Scalars, TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

fn draw(mesh: &Mesh, sc: &Scene) -> RenderOutput {
    render(mesh, sc, &RenderOptions::default()).unwrap()
}

/// Blinn–Phong terms of one light by hand: `(I·max(n·L, 0), I·max(n·H, 0)^shininess)`,
/// `n` the unit normal facing the viewer, `l` the unit vector toward the light, `v = −d`.
fn terms(n: DVec3, l: DVec3, v: DVec3, intensity: f64, shininess: f64) -> (f64, f64) {
    let h = (l + v).normalize();
    (
        intensity * n.dot(l).max(0.0),
        intensity * n.dot(h).max(0.0).powf(shininess),
    )
}

/// Extinction of the block and of the slab; the block's colour.
const KB: f64 = 0.3;
const K0: f64 = 0.4;
const CB: [f64; 3] = [0.8, 0.5, 0.25];

/// A Kuhn grid of unit cells, 4 × 8 in x and y: the block (z in [0, 1]) with the linear
/// field `s = 0.05 y − 0.02 x` (in a flat piece of the transfer function: colour CB,
/// extinction KB) and, above a gap of one cell, the slab (z in [2, 4], s = 1, extinction K0).
fn lit_block() -> Mesh {
    let (pts, tets) = kuhn_grid((4, 8, 4), 1.0, DVec3::ZERO, |_, _, k| k != 1);
    let s: Vec<f64> = pts
        .iter()
        .map(|p| {
            if p[2] < 1.5 {
                0.05 * p[1] - 0.02 * p[0]
            } else {
                1.0
            }
        })
        .collect();
    let mut m = Mesh::from_arrays(&pts, &tets).unwrap();
    m.add_point_field("s", 1, &s).unwrap();
    m
}

/// Orthographic view along +x of the block's height band around y = 2 (8 × 8 pixels).
const SIDE: &str = r#""image":{"width":8,"height":8},
    "camera":{"projection":"orthographic","height":1,"eye":[-5,2,0.5],"target":[2,2,0.5],"up":[0,0,1]},
    "field":"s","early_termination":1,
    "transfer_function":{"points":[[-0.1,0.8,0.5,0.25,0.3],[0.5,0.8,0.5,0.25,0.3],[1,0.1,0.9,0.2,0.4]],"opacity_model":"attenuation","unit_distance":1}"#;

/// Shaded DVR lit by a headlight (intensity 0.5, no shadow) and two directional lights:
/// A travelling (0, −1, −1)/√2 and B straight down (intensity 0.5). Seen along x, the block
/// has constant colour, extinction, normal and light transmittances along each view ray, so
/// a pixel is `(CB·F + S)(1 − e^{−4 KB})`, `F = k_a + k_d Σ d_l T_l`, `S = k_s Σ s_l T_l`.
/// The secondary rays of a point at height z cross the block above it and the whole slab:
/// `T_A(z) = exp(−√2 (KB (1 − z) + 2 K0))`, `T_B(z) = exp(−KB (1 − z) − 2 K0)`. The exact
/// method samples them exactly (tolerance 2e-6: the image's f32); the vertex method
/// interpolates the exact vertex values linearly in each tet, which for a function of z on
/// unit cells is the line between z = 0 and z = 1 (tolerance 2e-6 too). Both lights' vertex
/// sets are built once and kept: a second frame builds none.
#[test]
fn shaded_dvr_shadows_match_the_closed_form() {
    let mesh = lit_block();
    let (ka, kd, ks) = (0.25, 0.6, 0.3);
    let g = DVec3::new(-0.02, 0.05, 0.0);
    let n = g.normalize();
    let v = DVec3::new(-1.0, 0.0, 0.0);
    assert!(n.dot(v) > 0.0, "the normal faces the viewer");
    let la = DVec3::new(0.0, 1.0, 1.0).normalize();
    let lb = DVec3::Z;
    let (da, sa) = terms(n, la, v, 1.0, 2.0);
    let (db, sb) = terms(n, lb, v, 0.5, 2.0);
    let (dh, sh) = terms(n, v, v, 0.5, 2.0);
    assert!(da > 0.1 && sb > 0.0 && dh > 0.1, "every light contributes");
    let ta = |z: f64| (-(2f64.sqrt()) * (KB * (1.0 - z) + 2.0 * K0)).exp();
    let tb = |z: f64| (-KB * (1.0 - z) - 2.0 * K0).exp();
    let lin = |f: &dyn Fn(f64) -> f64, z: f64| f(0.0) + (f(1.0) - f(0.0)) * z;
    for method in ["exact", "vertex"] {
        let text = format!(
            r#"{{{SIDE},"shading":{{"ambient":{ka},"diffuse":{kd},"specular":{ks},"shininess":2,"gradient":"cell",
            "lights":[{{"intensity":0.5}},{{"direction":[0,-1,-1]}},{{"direction":[0,0,-3],"intensity":0.5}}]}},
            "shadows":{{"method":"{method}"}}}}"#
        );
        let sc = Scene::from_json_str(&text).unwrap();
        let b0 = vertex_transmittance_builds(&mesh);
        let out = draw(&mesh, &sc);
        assert_eq!(out.stats.lost_rays, 0);
        let mut worst: f64 = 0.0;
        for row in 0..8 {
            for col in 0..8 {
                let z = sc.camera.ray(row, col).origin.z;
                let (t_a, t_b) = if method == "exact" {
                    (ta(z), tb(z))
                } else {
                    (lin(&ta, z), lin(&tb, z))
                };
                let f = ka + kd * (dh + da * t_a + db * t_b);
                let s = ks * (sh + sa * t_a + sb * t_b);
                let px = out.image.pixels[(row * 8 + col) as usize];
                for (k, &x) in px.iter().take(3).enumerate() {
                    let want = (CB[k] * f + s) * (1.0 - (-4.0 * KB).exp());
                    worst = worst.max((x as f64 - want).abs());
                }
            }
        }
        assert!(worst < 2e-6, "{method}: worst {worst}");
        let built = vertex_transmittance_builds(&mesh) - b0;
        let again = draw(&mesh, &sc);
        assert_eq!(again.image.pixels, out.image.pixels);
        if method == "vertex" {
            assert_eq!(built, 2, "one set per directional light");
            assert_eq!(vertex_transmittance_builds(&mesh) - b0, 2, "kept");
        } else {
            assert_eq!(built, 0, "the exact method builds no vertex set");
        }
    }
}

/// A Kuhn grid of [0, 4]³ (unit cells) with s = z.
fn z_grid() -> Mesh {
    let (pts, tets) = kuhn_grid((4, 4, 4), 1.0, DVec3::ZERO, |_, _, _| true);
    let s: Vec<f64> = pts.iter().map(|p| p[2]).collect();
    let mut m = Mesh::from_arrays(&pts, &tets).unwrap();
    m.add_point_field("s", 1, &s).unwrap();
    m
}

const CA: [f64; 3] = [0.6, 0.4, 0.2];
const CBB: [f64; 3] = [0.2, 0.5, 0.7];
const OP_A: f64 = 0.5;

/// Iso mode seen from above: surface A at z = 3 (opacity 0.5) over the opaque surface B at
/// z = 1, the light travelling (−1, 0, −1)/√2 (toward the light: +x, +z).
fn iso_scene(extra: &str) -> Scene {
    let text = format!(
        r#"{{"image":{{"width":12,"height":12}},
        "camera":{{"projection":"orthographic","height":3,"eye":[2,2,6],"target":[2,2,0],"up":[0,1,0]}},
        "field":"s","mode":"iso",
        "transfer_function":{{"points":[[0,1,1,1,0.5],[4,1,1,1,0.5]],"opacity_model":"attenuation","unit_distance":1}},
        "isosurfaces":[{{"value":3,"color":[0.6,0.4,0.2],"opacity":{OP_A}}},{{"value":1,"color":[0.2,0.5,0.7],"opacity":1}}]{extra}}}"#
    );
    Scene::from_json_str(&text).unwrap()
}

/// The secondary ray from a point of B at x crosses A at x + 2: inside the mesh (A's
/// shadow, `T = 1 − 0.5`) for x < 2, outside it (no shadow) for x > 2; A itself is lit.
/// Shaded (a directional light and a headlight of intensity 0.5, n = +z): a pixel is
/// `OP_A·shade(CA, 1) + (1 − OP_A)·shade(CB, T)`,
/// `shade(c, T) = c (k_a + k_d (d_h + d T)) + k_s (s_h + s T)`. Unshaded (the default smooth
/// headlight: factor 1, specular 0.2): `shade(c, T) = (c + 0.2)(a + (1 − a) T)`. Tolerance
/// 1e-6 (f32), both methods. Where T = 1 the shaded pixels equal the unshadowed image's.
#[test]
fn isosurface_shadows_match_the_closed_form() {
    let mesh = z_grid();
    let (ka, kd, ks) = (0.3, 0.6, 0.25);
    let n = DVec3::Z;
    let v = DVec3::Z;
    let l = DVec3::new(1.0, 0.0, 1.0).normalize();
    let (d, s) = terms(n, l, v, 1.0, 1.0);
    let (dh, sh) = terms(n, v, v, 0.5, 1.0);
    let shading = format!(
        r#","shading":{{"ambient":{ka},"diffuse":{kd},"specular":{ks},"shininess":1,
        "lights":[{{"direction":[-1,0,-1]}},{{"intensity":0.5}}]}}"#
    );
    let plain = draw(&mesh, &iso_scene(&shading));
    let a = 0.25;
    for method in ["vertex", "exact"] {
        let shaded = iso_scene(&format!(r#"{shading},"shadows":{{"method":"{method}"}}"#));
        let unshaded = iso_scene(&format!(
            r#","shadows":{{"direction":[-1,0,-1],"ambient":{a},"method":"{method}"}}"#
        ));
        for (sc, is_shaded) in [(&shaded, true), (&unshaded, false)] {
            let out = draw(&mesh, sc);
            assert_eq!(out.stats.lost_rays, 0);
            let shade = |c: f64, t: f64| {
                if is_shaded {
                    c * (ka + kd * (dh + d * t)) + ks * (sh + s * t)
                } else {
                    (c + 0.2) * (a + (1.0 - a) * t)
                }
            };
            let (mut worst, mut dark) = (0.0f64, 0);
            for row in 0..12 {
                for col in 0..12 {
                    let x = sc.camera.ray(row, col).origin.x;
                    let t = if x < 2.0 { 1.0 - OP_A } else { 1.0 };
                    let i = (row * 12 + col) as usize;
                    let px = out.image.pixels[i];
                    for k in 0..3 {
                        let want = OP_A * shade(CA[k], 1.0) + (1.0 - OP_A) * shade(CBB[k], t);
                        worst = worst.max((px[k] as f64 - want).abs());
                    }
                    if t < 1.0 {
                        dark += 1;
                    } else if is_shaded {
                        assert_eq!(px, plain.image.pixels[i], "unshadowed pixel");
                    }
                }
            }
            assert!(dark >= 48, "{dark} pixels in A's shadow");
            assert!(worst < 1e-6, "{method} shaded {is_shaded}: worst {worst}");
        }
    }
}

/// Secondary rays to isosurface hits along grid lines: from every vertex of B (z = 1) with
/// the light straight down (the path runs up an edge, through the vertex of A at z = 3, in
/// the boundary faces' planes for vertices on the sides) and along the cube's diagonal
/// (through vertices, away from the shadow's edge x = 2 or y = 2). A is crossed once (one
/// factor 0.5, not two, where the crossing is a vertex shared by segments), B (the point's
/// own surface) not at all, and the volume's extinction κ = 0.5 counts over the path:
/// `T = 0.5^[A crossed]·exp(−κ ℓ)` (tolerance 1e-9: the end point moves 1e-10 of the
/// way into its tet).
#[test]
fn surface_secondary_rays_through_vertices_edges_and_faces() {
    let mesh = z_grid();
    let s: Vec<f64> = mesh.points().iter().map(|p| p.z).collect();
    let tracer = Tracer::new(&mesh, Scalars::Point(&s)).unwrap();
    let sc = iso_scene("");
    let tf = &sc.transfer_function;
    let kappa = 0.5;
    let isos = &sc.isosurfaces;
    let clip = Default::default();
    // A tet holding each vertex.
    let mut tet_of = vec![u32::MAX; mesh.points().len()];
    for (t, tet) in mesh.tets().iter().enumerate() {
        for &v in tet {
            if tet_of[v as usize] == u32::MAX {
                tet_of[v as usize] = t as u32;
            }
        }
    }
    let dirs = [DVec3::new(0.0, 0.0, -1.0), DVec3::new(-1.0, -1.0, -1.0)];
    let (mut checked, mut worst) = (0, 0.0f64);
    for d in dirs {
        let up = -d.normalize();
        for (i, p) in mesh.points().iter().enumerate() {
            if p.z != 1.0 || (d.x != 0.0 && (p.x == 2.0 || p.y == 2.0)) {
                continue;
            }
            // Length inside [0, 4]³ toward the light, and whether it reaches z = 3 inside.
            let mut l = f64::INFINITY;
            for k in 0..3 {
                if up[k] > 0.0 {
                    l = l.min((4.0 - p[k]) / up[k]);
                }
            }
            let crosses_a = p.z + l * up.z > 3.0;
            for (volume, k) in [(false, 0.0), (true, kappa)] {
                let mut scratch = TraceScratch::default();
                let mut stats = TraceStats::default();
                let t = surface_transmittance_to_light(
                    &tracer,
                    volume.then_some(tf),
                    isos,
                    &clip,
                    d,
                    *p,
                    tet_of[i],
                    &mut scratch,
                    &mut stats,
                );
                assert_eq!(stats.lost_rays, 0);
                let want = if crosses_a { 0.5 } else { 1.0 } * (-k * l).exp();
                if (t - want).abs() > 1e-9 {
                    eprintln!("{d} {p} volume {volume}: {t} want {want}");
                }
                worst = worst.max((t - want).abs());
                checked += 1;
            }
        }
    }
    assert!(checked >= 60, "{checked}");
    assert!(worst < 1e-9, "worst {worst}");
}

/// The torus (non-convex) with shaded DVR and transparent isosurfaces, lit by a
/// directional light: no lost rays, finite images in [0, 1], the vertex and exact methods
/// within 0.05 of each other (the volume's T interpolated vs sampled; the surfaces' T is a
/// walk per hit in both), and darker than without shadows.
#[test]
fn torus_shaded_dvr_and_isosurfaces_cast_shadows() {
    let raw = tetcast::io::read_mesh(&bin::root().join("meshes/torus_8k.vtu")).unwrap();
    let mesh = Mesh::from_raw(raw).unwrap();
    let mut sc = Scene::from_file(&bin::root().join("meshes/torus_8k.scene.json")).unwrap();
    sc.camera = sc.camera.with_size(40, 32).unwrap();
    let range = mesh.field(&sc.field).unwrap().range(sc.component).unwrap();
    let mut base = sc.clone();
    base.shading = Some(Shading {
        lights: vec![
            Light::Directional {
                direction: DVec3::new(1.0, 0.2, -0.5).normalize(),
                intensity: 1.0,
            },
            Light::Headlight { intensity: 0.3 },
        ],
        ..Shading::default()
    });
    base.isosurfaces = vec![IsoSurface {
        value: 0.5 * (range.0 + range.1),
        color: [0.9, 0.9, 0.9],
        opacity: 0.4,
        color_by: None,
    }];
    let plain = draw(&mesh, &base);
    let mut images = Vec::new();
    for method in [
        tetcast::integrate::shadow::ShadowMethod::Vertex,
        tetcast::integrate::shadow::ShadowMethod::Exact,
    ] {
        let mut s = base.clone();
        s.shadows = Some(tetcast::integrate::shadow::Shadows {
            direction: None,
            ambient: 0.2,
            method,
        });
        let out = draw(&mesh, &s);
        assert_eq!(out.stats.lost_rays, 0);
        assert!(out.image.pixels.iter().all(|p| p
            .iter()
            .all(|x| x.is_finite() && (0.0..=1.0 + 1e-6).contains(x))));
        images.push(out);
    }
    let d = common::images::max_channel_diff_f64(&images[0].image, &images[1].image);
    eprintln!("torus shaded vertex vs exact: max channel difference {d}");
    assert!(d < 0.05, "vertex vs exact: {d}");
    let sum = |o: &RenderOutput| o.image.pixels.iter().map(|p| p[0] as f64).sum::<f64>();
    assert!(sum(&images[0]) < 0.99 * sum(&plain));
}
