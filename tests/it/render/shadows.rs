//! Self-shadowing (`"shadows"`): closed forms (a slab of known extinction between the light
//! and an emitting block), secondary rays through vertices, edges and faces of Kuhn grids,
//! a non-convex mesh, vertex vs exact method, the ambient limit, the cache, the scene's
//! errors.

use crate::common;

use common::*;
use glam::DVec3;
use tetcast::camera::{Camera, Projection};
use tetcast::integrate::shadow::{ShadowMethod, Shadows};
use tetcast::render::shadows::{vertex_transmittance, vertex_transmittance_builds};
use tetcast::render::{render, RenderOptions, RenderOutput};
use tetcast::scene::Scene;
use tetcast::transfer::{OpacityModel, TransferFunction};
use tetcast::traverse::{Scalars, Tracer};
use tetcast::Mesh;

/// Extinction of the block (s = 0) and of the slab (s = 1), per unit length.
const KB: f64 = 0.3;
const K0: f64 = 0.4;
/// The block's colour.
const CB: [f64; 3] = [1.0, 0.5, 0.25];

/// Two components of a Kuhn grid of unit cells, `W × W` in x and y: the block (z in
/// [0, 1], s = 0) and, above a gap of one cell, the slab (z in [2, 4], s = 1).
fn block_and_slab() -> Mesh {
    let w = 4;
    let (pts, tets) = kuhn_grid((w, w, 4), 1.0, DVec3::ZERO, |_, _, k| k != 1);
    let s: Vec<f64> = pts
        .iter()
        .map(|p| if p[2] < 1.5 { 0.0 } else { 1.0 })
        .collect();
    let mut m = Mesh::from_arrays(&pts, &tets).unwrap();
    m.add_point_field("s", 1, &s).unwrap();
    m
}

/// κ = a (attenuation model, unit distance 1): the block KB with colour CB, the slab K0.
fn tf() -> TransferFunction {
    TransferFunction::from_points(
        &[[0.0, CB[0], CB[1], CB[2], KB], [1.0, 0.1, 0.9, 0.2, K0]],
        1.0,
        OpacityModel::Attenuation,
        "tf",
    )
    .unwrap()
}

/// Orthographic view along +x of the block's height band, 8 × 8 pixels.
fn side_camera() -> Camera {
    Camera::new(
        DVec3::new(-5.0, 2.0, 0.5),
        DVec3::new(2.0, 2.0, 0.5),
        DVec3::Z,
        Projection::Orthographic { height: 1.0 },
        8,
        8,
    )
    .unwrap()
}

fn scene(camera: Camera, tf: TransferFunction, shadows: Option<Shadows>) -> Scene {
    Scene::builder(camera, "s", tf)
        .early_termination(1.0)
        .shadows(shadows)
        .build()
        .unwrap()
}

fn shadows(direction: DVec3, ambient: f64, method: ShadowMethod) -> Option<Shadows> {
    Some(Shadows {
        direction: Some(direction),
        ambient,
        method,
    })
}

fn draw(mesh: &Mesh, sc: &Scene) -> RenderOutput {
    render(mesh, sc, &RenderOptions::default()).unwrap()
}

/// The light from straight above (travelling −z): at height z in the block, the secondary
/// ray crosses the block above z, the gap, and the slab (L = 2):
/// `T(z) = exp(−KB (1 − z) − K0 L)`, constant along the view rays (along x), so a pixel is
/// `CB (1 − e^{−KB W}) (a + (1 − a) T(z))`. The exact method samples T exactly along a
/// view ray (tolerance 2e-6: the image's f32 storage); the vertex method interpolates the
/// exact vertex values linearly in z, which is the closed form with T linear between
/// z = 0 and z = 1 (tolerance 2e-6 too). A light along −y misses the slab: only the block
/// shadows itself, `T = exp(−KB (W − y))` (exact method, 2e-6; vertex method within the
/// linear interpolation's bound KB²/8 of T).
#[test]
fn slab_between_light_and_block_matches_the_closed_form() {
    let mesh = block_and_slab();
    let cam = side_camera();
    let a = 0.25;
    let w = 4.0;
    let emit = |k: usize, t: f64| CB[k] * (1.0 - (-KB * w).exp()) * (a + (1.0 - a) * t);
    let down = DVec3::new(0.0, 0.0, -1.0);
    let t_exact = |z: f64| (-KB * (1.0 - z) - K0 * 2.0).exp();
    let t_vertex = |z: f64| {
        let (t0, t1) = (t_exact(0.0), t_exact(1.0));
        t0 + (t1 - t0) * z
    };
    for (method, t_of) in [
        (ShadowMethod::Exact, &t_exact as &dyn Fn(f64) -> f64),
        (ShadowMethod::Vertex, &t_vertex),
    ] {
        let out = draw(&mesh, &scene(cam, tf(), shadows(down, a, method)));
        assert_eq!(out.stats.lost_rays, 0);
        let mut worst: f64 = 0.0;
        for row in 0..8 {
            for col in 0..8 {
                let ray = cam.ray(row, col);
                let z = ray.origin.z;
                let px = out.image.pixels[(row * 8 + col) as usize];
                for (k, &x) in px.iter().take(3).enumerate() {
                    let want = emit(k, t_of(z));
                    worst = worst.max((x as f64 - want).abs());
                }
            }
        }
        assert!(worst < 2e-6, "{method:?}: worst {worst}");
    }
    // The light along −y: the slab is not on the way.
    let side = DVec3::new(0.0, -1.0, 0.0);
    for (method, tol) in [
        (ShadowMethod::Exact, 2e-6),
        (ShadowMethod::Vertex, KB * KB / 8.0 * (1.0 - a)),
    ] {
        let out = draw(&mesh, &scene(cam, tf(), shadows(side, a, method)));
        let mut worst: f64 = 0.0;
        for row in 0..8 {
            for col in 0..8 {
                let y = cam.ray(row, col).origin.y;
                let px = out.image.pixels[(row * 8 + col) as usize];
                for (k, &x) in px.iter().take(3).enumerate() {
                    let want = emit(k, (-KB * (w - y)).exp());
                    worst = worst.max((x as f64 - want).abs());
                }
            }
        }
        assert!(worst < tol, "{method:?}: worst {worst} (bound {tol})");
    }
}

/// `ambient = 1`: the shadow factor is 1 everywhere, the image is the unshadowed one (the
/// same pieces through the same closed form: equal to 1e-12).
#[test]
fn ambient_one_is_the_unshadowed_image() {
    let mesh = block_and_slab();
    let cam = Camera::new(
        DVec3::new(-4.0, -3.0, 6.0),
        DVec3::new(2.0, 2.0, 2.0),
        DVec3::Z,
        Projection::Perspective { fov_y_deg: 40.0 },
        24,
        20,
    )
    .unwrap();
    let plain = draw(&mesh, &scene(cam, tf(), None));
    for method in [ShadowMethod::Vertex, ShadowMethod::Exact] {
        let lit = draw(
            &mesh,
            &scene(cam, tf(), shadows(DVec3::new(0.3, 0.2, -1.0), 1.0, method)),
        );
        let d = plain
            .image
            .pixels
            .iter()
            .zip(&lit.image.pixels)
            .flat_map(|(p, q)| (0..4).map(move |k| (p[k] as f64 - q[k] as f64).abs()))
            .fold(0.0, f64::max);
        assert!(d <= 1e-12, "{method:?}: {d}");
        assert!(plain.image.pixels.iter().any(|p| p[3] > 0.1));
    }
    // With ambient < 1 the block is darker.
    let dark = draw(
        &mesh,
        &scene(
            cam,
            tf(),
            shadows(DVec3::new(0.3, 0.2, -1.0), 0.2, ShadowMethod::Vertex),
        ),
    );
    let sum = |o: &RenderOutput| o.image.pixels.iter().map(|p| p[0] as f64).sum::<f64>();
    assert!(sum(&dark) < 0.95 * sum(&plain));
}

/// A constant field on a Kuhn grid of the unit cube, the light along axes and the cube's
/// main diagonal: every secondary ray runs along edges of the grid through vertices, and
/// ends on a vertex (rays from vertices on the cube's faces run inside the face planes: the
/// value seen from inside the mesh is wanted). T at vertex p is `exp(−κ ℓ(p))`, ℓ the length
/// inside the cube from p toward the light; no ray is lost (tolerance 1e-9: the end point is
/// moved 1e-10 of the way to its tet's centroid).
#[test]
fn secondary_rays_through_vertices_edges_and_faces() {
    let n = 5;
    let (pts, tets) = kuhn_grid((n, n, n), 1.0 / n as f64, DVec3::ZERO, |_, _, _| true);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    let s = vec![0.5; pts.len()];
    mesh.add_point_field("s", 1, &s).unwrap();
    let kappa = 0.7;
    let tf = TransferFunction::from_points(
        &[[0.0, 1.0, 1.0, 1.0, kappa], [1.0, 1.0, 1.0, 1.0, kappa]],
        1.0,
        OpacityModel::Attenuation,
        "tf",
    )
    .unwrap();
    let tracer = Tracer::new(&mesh, Scalars::Point(&s)).unwrap();
    let dirs = [
        DVec3::new(0.0, 0.0, -1.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(-1.0, -1.0, -1.0).normalize(),
        DVec3::new(1.0, 1.0, 1.0).normalize(),
        DVec3::new(1.0, 1.0, 0.0).normalize(),
    ];
    for d in dirs {
        let vt = vertex_transmittance(&tracer, &tf, d, &Default::default()).unwrap();
        assert_eq!(vt.stats.lost_rays, 0, "{d}");
        assert_eq!(vt.stats.rays, pts.len() as u64);
        let mut worst: f64 = 0.0;
        for (p, &t) in pts.iter().zip(&vt.values) {
            let p = DVec3::from_array(*p);
            // Length inside [0,1]³ from p along −d (toward the light).
            let mut l = f64::INFINITY;
            for k in 0..3 {
                let step = -d[k];
                if step > 0.0 {
                    l = l.min((1.0 - p[k]) / step);
                } else if step < 0.0 {
                    l = l.min(p[k] / -step);
                }
            }
            let want = (-kappa * l).exp();
            assert!((0.0..=1.0).contains(&t));
            worst = worst.max((t - want).abs());
        }
        assert!(worst < 1e-9, "{d}: worst {worst}");
    }
}

fn committed(name: &str) -> (Mesh, Scene) {
    let raw = tetcast::io::read_mesh(&bin::root().join(format!("meshes/{name}.vtu"))).unwrap();
    let mesh = Mesh::from_raw(raw).unwrap();
    let sc = Scene::from_file(&bin::root().join(format!("meshes/{name}.scene.json"))).unwrap();
    (mesh, sc)
}

/// The torus (non-convex: secondary rays leave it and come back) with the light along an
/// axis: no lost rays, T in [0, 1], finite images; the vertex and exact methods agree to
/// within 0.03 per channel (the vertex method interpolates T linearly across a tet, the
/// exact one samples it at two sub-intervals per segment; measured 0.016), and the
/// shadowed image is darker than the unshadowed one.
#[test]
fn torus_vertex_and_exact_agree_without_lost_rays() {
    let (mesh, base) = committed("torus_8k");
    let mut sc = base.clone();
    sc.camera = sc.camera.with_size(40, 32).unwrap();
    sc.shading = None;
    sc.isosurfaces.clear();
    let plain = draw(&mesh, &sc);
    let mut images = Vec::new();
    for method in [ShadowMethod::Vertex, ShadowMethod::Exact] {
        let mut s = sc.clone();
        s.shadows = shadows(DVec3::X, 0.1, method);
        let out = draw(&mesh, &s);
        assert_eq!(out.stats.lost_rays, 0);
        assert!(out.image.pixels.iter().all(|p| p
            .iter()
            .all(|x| x.is_finite() && (0.0..=1.0 + 1e-6).contains(x))));
        images.push(out);
    }
    let field = tetcast::render::scene_scalars(&mesh, &sc).unwrap();
    let tracer = Tracer::new(&mesh, field.scalars()).unwrap();
    let fitted = sc
        .fitted(mesh.field(&sc.field).unwrap().range(sc.component))
        .unwrap();
    let vt =
        vertex_transmittance(&tracer, &fitted.transfer_function, DVec3::X, &sc.clipping).unwrap();
    assert_eq!(vt.stats.lost_rays, 0);
    assert!(vt.stats.reentries > 0, "secondary rays re-enter the torus");
    assert!(vt.values.iter().all(|t| (0.0..=1.0).contains(t)));
    assert!(
        vt.values.iter().any(|&t| t < 0.9),
        "some vertices are in shadow"
    );
    let d = common::images::max_channel_diff_f64(&images[0].image, &images[1].image);
    eprintln!("torus vertex vs exact: max channel difference {d}");
    assert!(d < 0.03, "vertex vs exact: {d}");
    let sum = |o: &RenderOutput| o.image.pixels.iter().map(|p| p[0] as f64).sum::<f64>();
    assert!(sum(&images[0]) < sum(&plain));
}

/// The vertex transmittances are built once per light, transfer function, field values and
/// clipping: a second frame and another camera reuse them, a field swap rebuilds.
#[test]
fn vertex_transmittance_is_cached_until_the_field_changes() {
    let mut mesh = block_and_slab();
    let sh = shadows(DVec3::new(0.0, 0.0, -1.0), 0.2, ShadowMethod::Vertex);
    let sc = scene(side_camera(), tf(), sh);
    let b0 = vertex_transmittance_builds(&mesh);
    let first = draw(&mesh, &sc);
    assert_eq!(vertex_transmittance_builds(&mesh), b0 + 1);
    let again = draw(&mesh, &sc);
    assert_eq!(vertex_transmittance_builds(&mesh), b0 + 1, "second frame");
    assert_eq!(first.image.pixels, again.image.pixels);
    let mut orbit = sc.clone();
    orbit.camera = Camera::new(
        DVec3::new(2.0, -6.0, 0.5),
        DVec3::new(2.0, 2.0, 0.5),
        DVec3::Z,
        Projection::Orthographic { height: 1.0 },
        8,
        8,
    )
    .unwrap();
    draw(&mesh, &orbit);
    assert_eq!(vertex_transmittance_builds(&mesh), b0 + 1, "another camera");
    // Another light direction rebuilds.
    let mut turned = sc.clone();
    turned.shadows = shadows(DVec3::new(0.0, -1.0, 0.0), 0.2, ShadowMethod::Vertex);
    draw(&mesh, &turned);
    assert_eq!(vertex_transmittance_builds(&mesh), b0 + 2, "another light");
    // A field swap: the slab becomes transparent-ish (s = 0.5 everywhere above).
    let s: Vec<f64> = mesh
        .points()
        .iter()
        .map(|p| if p.z < 1.5 { 0.0 } else { 0.5 })
        .collect();
    mesh.replace_field_values("s", &s).unwrap();
    let swapped = draw(&mesh, &sc);
    assert_eq!(vertex_transmittance_builds(&mesh), b0 + 3, "field swap");
    assert_ne!(first.image.pixels, swapped.image.pixels);
}

/// The scene's errors (with and without shading): one line each, naming the key; the
/// combinations that are allowed.
#[test]
fn shadow_scene_errors_are_one_line() {
    let base = r#"{"image":{"width":8,"height":8},
        "camera":{"eye":[3,0,0],"target":[0,0,0],"up":[0,0,1]},
        "field":"s","transfer_function":{"points":[[0,1,1,1,0.5],[1,1,1,1,0.5]]}"#;
    let cases = [
        (r#","shadows":{"direction":[0,0,0]}"#, "shadows.direction"),
        (
            r#","shadows":{"direction":[0,0,-1],"ambient":1.5}"#,
            "shadows.ambient",
        ),
        (
            r#","shadows":{"direction":[0,0,-1],"ambient":-0.1}"#,
            "shadows.ambient",
        ),
        (
            r#","shadows":{"direction":[0,0,-1],"method":"fast"}"#,
            "fast",
        ),
        (r#","shadows":{"direction":[0,0,-1],"colour":1}"#, "colour"),
        (r#","shadows":{"ambient":0.5}"#, "direction"),
        (
            r#","shadows":{"direction":[0,0,-1]},"mode":"mip""#,
            "shadows",
        ),
        (
            r#","shadows":{"direction":[0,0,-1]},"shading":{}"#,
            "shadows",
        ),
        (
            r#","shadows":{"direction":[0,0,-1]},"integrator":"riemann","step":0.1"#,
            "shadows",
        ),
        (
            r#","shadows":{"direction":[0,0,-1]},"shading":{"lights":[{"direction":[0,0,-1]}]}"#,
            "shadows.direction",
        ),
        (
            r#","shadows":{"ambient":0.3},"shading":{"lights":[{"direction":[0,0,-1]}]}"#,
            "shadows.ambient",
        ),
        (r#","shadows":{},"shading":{}"#, "headlight"),
        (r#","shadows":{}"#, "shadows.direction"),
        (
            r#","shadows":{"direction":[0,0,-1]},"mode":"average""#,
            "shadows",
        ),
    ];
    for (extra, want) in cases {
        let text = format!("{base}{extra}}}");
        let e = Scene::from_json_str(&text).unwrap_err().to_string();
        assert!(e.contains(want), "{extra}: {e}");
        assert!(!e.contains('\n'), "{extra}: one line: {e}");
    }
    for ok in [
        r#","shadows":{},"shading":{"lights":[{"direction":[0,0,-1]},{}]}"#,
        r#","shadows":{"direction":[0,0,-1]},"mode":"iso","isovalue":0.5"#,
        r#","shadows":{"direction":[0,0,-1]},"isosurfaces":[{"value":0.5,"color":[1,0,0],"opacity":0.5}]"#,
    ] {
        let text = format!("{base}{ok}}}");
        if let Err(e) = Scene::from_json_str(&text) {
            panic!("{ok}: {e}");
        }
    }
    let ok = Scene::from_json_str(&format!(
        r#"{base},"shadows":{{"direction":[0,0,-2],"method":"exact"}}}}"#
    ))
    .unwrap();
    let sh = ok.shadows.unwrap();
    assert_eq!(sh.direction, Some(DVec3::new(0.0, 0.0, -1.0)), "normalised");
    assert_eq!((sh.ambient, sh.method), (0.2, ShadowMethod::Exact));
    // The builder checks the same.
    let cam = side_camera();
    let e = Scene::builder(cam, "s", tf())
        .shadows(shadows(
            DVec3::new(f64::NAN, 0.0, 1.0),
            0.2,
            ShadowMethod::Vertex,
        ))
        .build()
        .unwrap_err()
        .to_string();
    assert!(e.contains("shadows.direction") && !e.contains('\n'), "{e}");
}

/// Where shadows cannot be cast: a regular grid (no tet walk) and a distributed render
/// (the light's path crosses other ranks' cells) refuse with one line naming `shadows`.
#[test]
fn shadows_refused_on_grids_and_distributed_renders() {
    use tetcast::distributed::{Distributed, LocalRanks};
    use tetcast::grid::{resample_field, ResampleOptions, Resolution};
    let mesh = block_and_slab();
    let sc = scene(
        side_camera(),
        tf(),
        shadows(DVec3::new(0.0, 0.0, -1.0), 0.2, ShadowMethod::Vertex),
    );
    let opts = ResampleOptions::new(Resolution::Dims([5, 5, 5]));
    let (vol, _) = resample_field(&mesh, "s", tetcast::mesh::Component::Magnitude, &opts).unwrap();
    let e = render(&vol, &sc, &RenderOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("shadows") && !e.contains('\n'), "{e}");
    let outs = LocalRanks::run(2, |c| {
        use tetcast::distributed::Communicator;
        let p = if c.rank() == 0 { Some(&mesh) } else { None };
        render(&Distributed { comm: c, local: p }, &sc, &Default::default())
    });
    for o in outs {
        let e = match o {
            Ok(_) => panic!("a distributed render with shadows is refused"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("shadows") && !e.contains('\n'), "{e}");
    }
}

/// A cell field: T per vertex is still defined (the secondary walk integrates the constant
/// value of each tet): the block-and-slab closed form holds with the field on the tets.
#[test]
fn cell_field_casts_shadows() {
    let w = 4;
    let (pts, tets) = kuhn_grid((w, w, 4), 1.0, DVec3::ZERO, |_, _, k| k != 1);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    let s: Vec<f64> = (0..mesh.num_tets() as u32)
        .map(|t| {
            let z = mesh.tet_points(t).iter().map(|p| p.z).sum::<f64>() / 4.0;
            if z < 1.5 {
                0.0
            } else {
                1.0
            }
        })
        .collect();
    mesh.add_cell_field("s", 1, &s).unwrap();
    let cam = side_camera();
    let a = 0.25;
    let out = draw(
        &mesh,
        &scene(
            cam,
            tf(),
            shadows(DVec3::new(0.0, 0.0, -1.0), a, ShadowMethod::Exact),
        ),
    );
    let mut worst: f64 = 0.0;
    for row in 0..8 {
        for col in 0..8 {
            let z = cam.ray(row, col).origin.z;
            let t = (-KB * (1.0 - z) - K0 * 2.0).exp();
            let px = out.image.pixels[(row * 8 + col) as usize];
            for k in 0..3 {
                let want = CB[k] * (1.0 - (-KB * 4.0).exp()) * (a + (1.0 - a) * t);
                worst = worst.max((px[k] as f64 - want).abs());
            }
        }
    }
    assert!(worst < 2e-6, "worst {worst}");
}

/// Clipped-away material casts no shadow: with the slab clipped off (the plane z = 1.5
/// keeping z ≤ 1.5) the block is shadowed by itself only, `T(z) = exp(−KB (1 − z))`
/// (exact method, tolerance 2e-6); the vertex transmittances are rebuilt for the clipping.
#[test]
fn clipped_material_casts_no_shadow() {
    let mesh = block_and_slab();
    let cam = side_camera();
    let a = 0.25;
    let down = DVec3::new(0.0, 0.0, -1.0);
    for method in [ShadowMethod::Exact, ShadowMethod::Vertex] {
        let mut sc = scene(cam, tf(), shadows(down, a, method));
        sc.clipping = tetcast::scene::Clipping {
            planes: vec![tetcast::scene::ClipPlane {
                origin: DVec3::new(0.0, 0.0, 1.5),
                normal: DVec3::new(0.0, 0.0, -1.0),
            }],
            ..Default::default()
        };
        let out = draw(&mesh, &sc);
        let t_vertex = |z: f64| {
            let (t0, t1) = ((-KB).exp(), 1.0);
            t0 + (t1 - t0) * z
        };
        let mut worst: f64 = 0.0;
        for row in 0..8 {
            for col in 0..8 {
                let z = cam.ray(row, col).origin.z;
                let t = match method {
                    ShadowMethod::Exact => (-KB * (1.0 - z)).exp(),
                    ShadowMethod::Vertex => t_vertex(z),
                };
                let px = out.image.pixels[(row * 8 + col) as usize];
                for (k, &x) in px.iter().take(3).enumerate() {
                    let want = CB[k] * (1.0 - (-KB * 4.0).exp()) * (a + (1.0 - a) * t);
                    worst = worst.max((x as f64 - want).abs());
                }
            }
        }
        assert!(worst < 2e-6, "{method:?}: worst {worst}");
    }
}
