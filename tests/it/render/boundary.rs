//! The mesh's boundary surface (`"boundary"`): one layer per boundary crossing, composited
//! in ray order, against an independent count (brute force over the boundary triangles,
//! found in the test from the tets) on non-convex meshes with holes and components, with
//! rays through vertices and edges, a camera inside, clip planes, the depth output, MIP,
//! the wireframe styles; grids and distributed renders refuse it.

use crate::common;

use std::collections::HashMap;

use common::*;
use glam::DVec3;
use tetcast::context::BOUNDARY_AMBIENT;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::traverse::Ray;
use tetcast::Mesh;

/// A boundary triangle: corners, outward unit normal, vertex ids.
struct Tri {
    v: [DVec3; 3],
    n: DVec3,
    ids: [u32; 3],
}

/// The faces of `tets` that belong to one tet only, with outward normals.
fn boundary_tris(pts: &[[f64; 3]], tets: &[[u32; 4]]) -> Vec<Tri> {
    let mut count: HashMap<[u32; 3], (usize, [u32; 3], u32)> = HashMap::new();
    for t in tets {
        for skip in 0..4 {
            let f: Vec<u32> = (0..4).filter(|&k| k != skip).map(|k| t[k]).collect();
            let mut key = [f[0], f[1], f[2]];
            key.sort_unstable();
            let e = count.entry(key).or_insert((0, [f[0], f[1], f[2]], t[skip]));
            e.0 += 1;
        }
    }
    let p = |i: u32| DVec3::from_array(pts[i as usize]);
    count
        .into_values()
        .filter(|e| e.0 == 1)
        .map(|(_, ids, opp)| {
            let v = ids.map(p);
            let mut n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
            if n.dot(p(opp) - v[0]) > 0.0 {
                n = -n;
            }
            Tri { v, n, ids }
        })
        .collect()
}

/// One crossing of a ray with a boundary triangle.
#[derive(Clone, Copy, Debug)]
struct Hit {
    t: f64,
    n: DVec3,
    /// Smallest barycentric coordinate.
    min_bary: f64,
    tri: usize,
    /// Distance from the crossing point to the nearest edge of the triangle.
    edge_dist: f64,
}

/// Möller–Trumbore against every triangle: hits with `min_bary ≥ -1e-9`, sorted by `t`.
fn hits(tris: &[Tri], ray: &Ray) -> Vec<Hit> {
    let mut out = Vec::new();
    for (i, tr) in tris.iter().enumerate() {
        let [a, b, c] = tr.v;
        let (e1, e2) = (b - a, c - a);
        let p = ray.dir.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-300 {
            continue;
        }
        let s = ray.origin - a;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = ray.dir.dot(q) / det;
        let t = e2.dot(q) / det;
        let w = 1.0 - u - v;
        let m = u.min(v).min(w);
        if m < -1e-9 {
            continue;
        }
        let x = ray.at(t);
        let seg = |p0: DVec3, p1: DVec3| {
            let d = p1 - p0;
            let s = ((x - p0).dot(d) / d.dot(d)).clamp(0.0, 1.0);
            (x - (p0 + s * d)).length()
        };
        out.push(Hit {
            t,
            n: tr.n,
            min_bary: m,
            tri: i,
            edge_dist: seg(a, b).min(seg(b, c)).min(seg(c, a)),
        });
    }
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    out
}

/// The boundary crossings of `ray` at `lo ≤ t ≤ hi` when they are unambiguous: every hit
/// strictly inside its triangle and away from the range's ends. A ray aimed at vertex or
/// edge `through` (its ids) may also meet the triangles there, provided it crosses the
/// surface transversally (every such triangle's outward normal on the same side of the
/// ray, clearly): that is one crossing.
fn crossings(tris: &[Tri], ray: &Ray, lo: f64, hi: f64, through: &[u32]) -> Option<Vec<Hit>> {
    let hs = hits(tris, ray);
    let mut out = Vec::new();
    let mut special: Vec<Hit> = Vec::new();
    for h in hs {
        if (h.t - lo).abs() < 1e-7 || (h.t - hi).abs() < 1e-7 {
            return None;
        }
        if h.t < lo || h.t > hi {
            continue;
        }
        if h.min_bary > 1e-9 {
            out.push(h);
        } else {
            let ids = tris[h.tri].ids;
            if through.is_empty() || !through.iter().all(|v| ids.contains(v)) {
                return None;
            }
            special.push(h);
        }
    }
    if !special.is_empty() {
        let pos = special.iter().all(|h| h.n.dot(ray.dir) > 0.05);
        let neg = special.iter().all(|h| h.n.dot(ray.dir) < -0.05);
        if !(pos || neg) {
            return None;
        }
        out.push(special[0]);
        out.sort_by(|a, b| a.t.total_cmp(&b.t));
    }
    Some(out)
}

/// The premultiplied RGBA of the layers `hs` (front to back) of opacity `a`, colour `c`,
/// headlight-shaded along `d`.
fn layers(hs: &[Hit], a: f64, c: [f64; 3], d: DVec3) -> [f64; 4] {
    let mut out = [0.0; 4];
    let mut tr = 1.0;
    for h in hs {
        let f = BOUNDARY_AMBIENT + (1.0 - BOUNDARY_AMBIENT) * h.n.dot(d).abs();
        for k in 0..3 {
            out[k] += tr * a * c[k] * f;
        }
        tr *= 1.0 - a;
    }
    out[3] = 1.0 - tr;
    out
}

const CLEAR_TF: &str =
    r#"{"points": [[0.0, 0.1, 0.2, 0.9, 0.0], [1.0, 1.0, 0.1, 0.6, 0.0]], "unit_distance": 0.5}"#;

fn scene(size: (u32, u32), camera: &str, extra: &str) -> Scene {
    Scene::from_json_str(&format!(
        r#"{{"image":{{"width":{},"height":{}}},"camera":{camera},"field":"f",
        "transfer_function":{CLEAR_TF},"early_termination":1.0{extra}}}"#,
        size.0, size.1
    ))
    .unwrap()
}

fn persp(eye: DVec3, target: DVec3, fov: f64) -> String {
    format!(
        r#"{{"projection":"perspective","eye":{:?},"target":{:?},"up":[0,0,1],"fov_y_deg":{fov}}}"#,
        eye.to_array(),
        target.to_array()
    )
}

fn ortho(eye: DVec3, target: DVec3, height: f64) -> String {
    format!(
        r#"{{"projection":"orthographic","eye":{:?},"target":{:?},"up":[0,0,1],"height":{height}}}"#,
        eye.to_array(),
        target.to_array()
    )
}

fn committed(name: &str) -> (Mesh, Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let raw = tetcast::io::read_mesh(format!("meshes/{name}.vtu").as_ref()).unwrap();
    let mesh = Mesh::from_raw(raw).unwrap();
    let pts: Vec<[f64; 3]> = mesh.points().iter().map(|p| p.to_array()).collect();
    let tets = mesh.tets().to_vec();
    assert!(mesh.field("f").is_ok());
    (mesh, pts, tets)
}

const GREY: [f64; 3] = [0.8, 0.8, 0.8];

/// Every pixel of `sc` (whose rays are unambiguous) against the layer count; returns
/// (pixels checked, pixels with ≥ 2 crossings, largest crossing count, max error).
fn check_pixels(
    mesh: &Mesh,
    tris: &[Tri],
    sc: &Scene,
    kept: impl Fn(&Ray) -> (f64, f64),
    what: &str,
) -> (usize, usize, usize, f64) {
    let out = render(mesh, sc, &RenderOptions::default()).unwrap();
    assert_eq!(out.stats.lost_rays, 0);
    let a = sc.context.boundary.unwrap().opacity;
    let (mut checked, mut multi, mut kmax, mut max) = (0, 0, 0, 0.0f64);
    for r in 0..sc.height() {
        for c in 0..sc.width() {
            let ray = sc.camera.ray(r, c);
            let (lo, hi) = kept(&ray);
            let Some(hs) = crossings(tris, &ray, lo, hi, &[]) else {
                continue;
            };
            checked += 1;
            multi += (hs.len() >= 2) as usize;
            kmax = kmax.max(hs.len());
            let want = layers(&hs, a, GREY, ray.dir);
            let alpha = 1.0 - (1.0 - a).powi(hs.len() as i32);
            assert!((want[3] - alpha).abs() < 1e-12);
            let got = out.image.get(r, c);
            for k in 0..4 {
                let d = (f64::from(got[k]) - want[k]).abs();
                max = max.max(d);
                assert!(
                    d <= 1e-6,
                    "{what}: pixel {r},{c} ch {k}: {got:?} vs {want:?} ({} crossings)",
                    hs.len()
                );
            }
        }
    }
    eprintln!(
        "{what}: {checked} pixels, {multi} with 2+ crossings, up to {kmax}, max error {max:e}"
    );
    (checked, multi, kmax, max)
}

const BOUNDARY: &str = r#","boundary":{"opacity":0.3}"#;

#[test]
fn each_boundary_crossing_adds_one_layer_on_committed_non_convex_meshes() {
    for (name, eye) in [
        ("torus_8k", DVec3::new(4.068, -3.39, 2.712)),
        ("two_spheres", DVec3::new(3.06, -2.55, 2.04)),
    ] {
        let (mesh, pts, tets) = committed(name);
        let tris = boundary_tris(&pts, &tets);
        let mut most = 0;
        for cam in [
            persp(eye, DVec3::ZERO, 30.0),
            ortho(eye, DVec3::ZERO, 3.0),
            ortho(DVec3::new(0.0, 0.0, 5.0), DVec3::new(0.01, 0.02, 0.0), 3.0),
        ] {
            let sc = scene((40, 36), &cam, BOUNDARY);
            let (checked, multi, kmax, _) =
                check_pixels(&mesh, &tris, &sc, |_| (0.0, f64::INFINITY), name);
            assert!(checked > 1000, "{name}: {checked} pixels checked");
            assert!(multi > 200, "{name}: {multi} pixels with 2+ crossings");
            most = most.max(kmax);
        }
        // Seen along the x axis, rays cross both spheres (and both sides of the torus'
        // ring): re-entries of a non-convex mesh and of a second component.
        let sc = scene(
            (40, 36),
            &persp(DVec3::new(4.5, 0.02, 0.01), DVec3::ZERO, 20.0),
            BOUNDARY,
        );
        let (checked, _, kmax, _) = check_pixels(&mesh, &tris, &sc, |_| (0.0, f64::INFINITY), name);
        assert!(checked > 100, "{name}: {checked} pixels checked along x");
        most = most.max(kmax);
        assert!(most >= 4, "{name}: re-entries are exercised (up to {most})");
    }
}

#[test]
fn rays_through_boundary_vertices_and_edges_cross_once() {
    // One-pixel perspective renders whose ray is aimed at a boundary vertex or the middle
    // of a boundary edge, from several directions.
    for name in ["torus_8k", "two_spheres"] {
        let (mesh, pts, tets) = committed(name);
        let tris = boundary_tris(&pts, &tets);
        let (mut checked, mut tried) = (0, 0);
        for (i, tr) in tris.iter().enumerate().step_by(tris.len() / 40) {
            for (target, ids) in [
                (tr.v[0], vec![tr.ids[0]]),
                (0.5 * (tr.v[1] + tr.v[2]), vec![tr.ids[1], tr.ids[2]]),
            ] {
                for dir in [
                    tr.n * -1.0 + DVec3::new(0.1, 0.2, 0.05),
                    DVec3::new(-1.0, 0.3, -0.2),
                    DVec3::new(0.2, 1.0, -0.7),
                ] {
                    tried += 1;
                    let eye = target - 6.0 * dir.normalize();
                    let sc = scene((1, 1), &persp(eye, target, 10.0), BOUNDARY);
                    let ray = sc.camera.ray(0, 0);
                    assert!((ray.at((target - eye).length()) - target).length() < 1e-12);
                    let Some(hs) = crossings(&tris, &ray, 0.0, f64::INFINITY, &ids) else {
                        continue;
                    };
                    checked += 1;
                    let out = render(&mesh, &sc, &RenderOptions::default()).unwrap();
                    // The crossing at the vertex or edge is one layer, shaded by the normal
                    // of one of the triangles there (which one is the walk's choice): the
                    // pixel must be one of those pictures.
                    let through: Vec<Hit> = hits(&tris, &ray)
                        .into_iter()
                        .filter(|h| {
                            h.min_bary <= 1e-9 && ids.iter().all(|v| tris[h.tri].ids.contains(v))
                        })
                        .collect();
                    let at = hs
                        .iter()
                        .position(|h| through.iter().any(|x| x.tri == h.tri));
                    let wants: Vec<[f64; 4]> = match at {
                        None => vec![layers(&hs, 0.3, GREY, ray.dir)],
                        Some(j) => through
                            .iter()
                            .map(|x| {
                                let mut v = hs.clone();
                                v[j] = *x;
                                layers(&v, 0.3, GREY, ray.dir)
                            })
                            .collect(),
                    };
                    let got = out.image.get(0, 0);
                    assert!(
                        wants.iter().any(|w| (0..4)
                            .all(|k| (f64::from(got[k]) - w[k]).abs() <= 1e-6)),
                        "{name} tri {i} target {target:?}: {got:?} vs one of {wants:?} ({} crossings)",
                        hs.len()
                    );
                }
            }
        }
        eprintln!("{name}: {checked} of {tried} vertex and edge rays checked");
        assert!(checked * 2 > tried, "{name}: {checked} of {tried}");
    }
}

#[test]
fn boundary_with_a_camera_inside_clip_planes_and_holes() {
    let g = holed_grid();
    let tris = boundary_tris(&g.pts, &g.tets);
    // A camera inside the material, looking through the hole.
    let sc = scene(
        (40, 32),
        &persp(DVec3::new(0.3, 0.25, 0.35), DVec3::new(1.0, 1.1, 0.9), 70.0),
        BOUNDARY,
    );
    let (checked, multi, ..) =
        check_pixels(&g.mesh, &tris, &sc, |_| (0.0, f64::INFINITY), "inside");
    assert!(checked > 1000 && multi > 100);
    // A clip plane keeping z ≤ 1.1 (through the hole): crossings beyond it are not drawn.
    let clip = r#","clip_planes":[{"origin":[0,0,1.1],"normal":[0,0,-1]}]"#;
    let sc = scene(
        (40, 32),
        &persp(DVec3::new(3.5, -2.5, 3.0), DVec3::splat(1.0), 40.0),
        &format!("{BOUNDARY}{clip}"),
    );
    let kept = |ray: &Ray| {
        // z(t) = o.z + t d.z ≤ 1.1
        let t = (1.1 - ray.origin.z) / ray.dir.z;
        if ray.dir.z < 0.0 {
            (t.max(0.0), f64::INFINITY)
        } else {
            (0.0, t)
        }
    };
    let (checked, multi, ..) = check_pixels(&g.mesh, &tris, &sc, kept, "clipped");
    assert!(checked > 1000 && multi > 100);
}

#[test]
fn the_depth_output_and_mip_count_the_boundary() {
    let g = holed_grid();
    let tris = boundary_tris(&g.pts, &g.tets);
    let cam = persp(DVec3::new(3.5, -2.5, 3.0), DVec3::splat(1.0), 40.0);
    // Opacity 0.6 passes the depth threshold 0.5 at the first crossing.
    let sc = scene((32, 28), &cam, r#","boundary":{"opacity":0.6}"#);
    let out = render(
        &g.mesh,
        &sc,
        &RenderOptions {
            depth: true,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let depth = out.depth.unwrap();
    let mut checked = 0;
    for r in 0..sc.height() {
        for c in 0..sc.width() {
            let ray = sc.camera.ray(r, c);
            let Some(hs) = crossings(&tris, &ray, 0.0, f64::INFINITY, &[]) else {
                continue;
            };
            let d = f64::from(depth[(r * sc.width() + c) as usize]);
            match hs.first() {
                Some(h) => {
                    checked += 1;
                    assert!((d - h.t).abs() <= 1e-5 * h.t, "{r},{c}: {d} vs {}", h.t);
                }
                None => assert!(d.is_nan()),
            }
        }
    }
    assert!(checked > 300);
    // MIP has no depth order: the layers go over its pixel (here transparent).
    let sc = scene((32, 28), &cam, &format!(r#"{BOUNDARY},"mode":"mip""#));
    let (checked, ..) = check_pixels(&g.mesh, &tris, &sc, |_| (0.0, f64::INFINITY), "mip");
    assert!(checked > 300);
}

#[test]
fn wireframe_and_surface_with_edges_draw_the_triangle_edges() {
    let (pts, tets) = kuhn_grid((2, 2, 2), 0.5, DVec3::ZERO, |_, _, _| true);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("f", 1, &vec![0.5; pts.len()]).unwrap();
    let tris = boundary_tris(&pts, &tets);
    let height = 1.6;
    let size = (48u32, 40u32);
    let px = height / size.1 as f64;
    let w = 1.5;
    let cam = ortho(DVec3::new(2.5, -1.5, 3.0), DVec3::splat(0.5), height);
    let edge = [0.0, 0.0, 0.5];
    for style in ["wireframe", "surface_with_edges"] {
        let sc = scene(
            size,
            &cam,
            &format!(r#","boundary":{{"opacity":0.4,"style":"{style}","edge_width":{w}}}"#),
        );
        let out = render(&mesh, &sc, &RenderOptions::default()).unwrap();
        let (mut on_edges, mut checked) = (0, 0);
        for r in 0..sc.height() {
            for c in 0..sc.width() {
                let ray = sc.camera.ray(r, c);
                let Some(hs) = crossings(&tris, &ray, 0.0, f64::INFINITY, &[]) else {
                    continue;
                };
                if hs.iter().any(|h| (h.edge_dist - w * px).abs() < 1e-9) {
                    continue;
                }
                checked += 1;
                // Front to back: each crossing's layer in its style.
                let mut want = [0.0; 4];
                let mut tr = 1.0;
                for h in &hs {
                    let on = h.edge_dist <= w * px;
                    on_edges += on as usize;
                    let col = match (style, on) {
                        ("wireframe", false) => continue,
                        ("surface_with_edges", true) => edge,
                        _ => GREY,
                    };
                    let f = BOUNDARY_AMBIENT + (1.0 - BOUNDARY_AMBIENT) * h.n.dot(ray.dir).abs();
                    for k in 0..3 {
                        want[k] += tr * 0.4 * col[k] * f;
                    }
                    tr *= 0.6;
                }
                want[3] = 1.0 - tr;
                let got = out.image.get(r, c);
                for k in 0..4 {
                    assert!(
                        (f64::from(got[k]) - want[k]).abs() <= 1e-6,
                        "{style} {r},{c}: {got:?} vs {want:?}"
                    );
                }
            }
        }
        assert!(
            checked > 1000 && on_edges > 200,
            "{style}: {checked} {on_edges}"
        );
    }
}

#[test]
fn no_boundary_is_the_plain_render_and_bad_keys_name_the_path() {
    let g = holed_grid();
    let cam = persp(DVec3::new(3.5, -2.5, 3.0), DVec3::splat(1.0), 40.0);
    let tf = r#"{"points": [[0.0, 0.1, 0.2, 0.9, 0.3], [3.0, 1.0, 0.1, 0.6, 0.9]], "unit_distance": 0.5}"#;
    let text = |extra: &str| {
        format!(
            r#"{{"image":{{"width":24,"height":20}},"camera":{cam},"field":"f","transfer_function":{tf}{extra}}}"#
        )
    };
    let plain = render(
        &g.mesh,
        &Scene::from_json_str(&text("")).unwrap(),
        &Default::default(),
    )
    .unwrap();
    let off = render(
        &g.mesh,
        &Scene::from_json_str(&text(r#","boundary":false"#)).unwrap(),
        &Default::default(),
    )
    .unwrap();
    assert_eq!(plain.image, off.image);
    // `true`: the defaults.
    let on = Scene::from_json_str(&text(r#","boundary":true"#)).unwrap();
    assert_eq!(on.context.boundary, Some(Default::default()));
    for (extra, path) in [
        (r#","boundary":{"opacity":1.5}"#, "boundary.opacity"),
        (r#","boundary":{"color":[0,2,0]}"#, "boundary.color[1]"),
        (
            r#","boundary":{"edge_color":[0,0,-1]}"#,
            "boundary.edge_color[2]",
        ),
        (r#","boundary":{"edge_width":0}"#, "boundary.edge_width"),
        (r#","boundary":{"style":"dots"}"#, "boundary.style"),
        (r#","boundary":{"colour":[0,0,0]}"#, "boundary"),
        (r#","boundary":3"#, "boundary"),
    ] {
        let e = Scene::from_json_str(&text(extra)).unwrap_err().to_string();
        assert!(e.contains(path), "{extra}: {e}");
        assert!(!e.contains('\n'), "{e}");
    }
    let e = Scene::from_json_str(&text(r#","boundary":{"style":"dots"}"#))
        .unwrap_err()
        .to_string();
    assert!(e.contains("surface_with_edges"), "{e}");
}

#[test]
fn grids_and_distributed_renders_refuse_context_naming_the_key() {
    use tetcast::distributed::{Communicator, Distributed, LocalRanks};
    use tetcast::grid::{resample_field, ResampleOptions, Resolution};
    let g = holed_grid();
    let cam = persp(DVec3::new(3.5, -2.5, 3.0), DVec3::splat(1.0), 40.0);
    let (vol, _) = resample_field(
        &g.mesh,
        "f",
        tetcast::mesh::Component::Magnitude,
        &ResampleOptions::new(Resolution::Longest(8)),
    )
    .unwrap();
    for (extra, key) in [
        (BOUNDARY, "boundary"),
        (
            r#","slices":[{"origin":[1,1,1],"normal":[0,0,1]}]"#,
            "slices",
        ),
    ] {
        let sc = scene((8, 8), &cam, extra);
        let e = render(&vol, &sc, &Default::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && !e.contains('\n'), "{e}");
        let outs = LocalRanks::run(2, |c| {
            let p = if c.rank() == 0 { Some(&g.mesh) } else { None };
            render(&Distributed { comm: c, local: p }, &sc, &Default::default())
        });
        for o in outs {
            let e = o.unwrap_err().to_string();
            assert!(e.contains(key) && !e.contains('\n'), "{e}");
        }
    }
}

/// The depth-ordered oracle of one ray: the brute-force volume (every tet clipped by the
/// ray, [`clip_all`], integrated by the midpoint rule) interleaved with the brute-force
/// boundary layers, each layer before every volume interval that starts at or beyond it;
/// `None` when the ray's crossings are ambiguous (see [`crossings`]).
fn depth_ordered(
    g: &HoledGrid,
    tris: &[Tri],
    ray: &Ray,
    tf: &OracleTf,
    a: f64,
) -> Option<[f64; 4]> {
    let hs = crossings(tris, ray, 0.0, f64::INFINITY, &[])?;
    let iv = merge(&clip_all(&g.pts, &g.tets, Some(&g.s), None, ray));
    let mut c = [0.0; 3];
    let mut tr = 1.0;
    let over = |p: [f64; 4], c: &mut [f64; 3], tr: &mut f64| {
        for k in 0..3 {
            c[k] += *tr * p[k];
        }
        *tr *= 1.0 - p[3];
    };
    let mut next = 0;
    for i in &iv {
        while next < hs.len() && hs[next].t <= i.t0 + 1e-9 {
            over(layers(&hs[next..=next], a, GREY, ray.dir), &mut c, &mut tr);
            next += 1;
        }
        over(integrate(&[*i], tf, 2e-4), &mut c, &mut tr);
    }
    over(layers(&hs[next..], a, GREY, ray.dir), &mut c, &mut tr);
    Some([c[0], c[1], c[2], 1.0 - tr])
}

#[test]
fn boundary_layers_are_composited_in_depth_order_with_the_volume() {
    // The holed cube (an inner boundary around the cavity) with an absorbing transfer
    // function: each pixel against the depth-ordered oracle (1e-4 per channel), and the
    // order matters: putting every layer in front of the volume is clearly different.
    let g = holed_grid();
    let tris = boundary_tris(&g.pts, &g.tets);
    let tf = test_tf();
    let a = 0.3;
    for cam in [
        persp(DVec3::new(3.5, -2.5, 3.0), DVec3::splat(1.0), 40.0),
        ortho(DVec3::new(1.02, 1.01, 5.0), DVec3::new(1.0, 1.0, 1.0), 2.4),
        persp(DVec3::new(1.1, 0.9, 1.05), DVec3::new(3.0, 2.0, 0.4), 80.0),
    ] {
        let sc = Scene::from_json_str(&scene_json(
            40,
            32,
            &cam,
            "f",
            &tf,
            r#","boundary":{"opacity":0.3}"#,
        ))
        .unwrap();
        let out = render(&g.mesh, &sc, &RenderOptions::default()).unwrap();
        let (mut checked, mut ordered, mut max) = (0, 0, 0.0f64);
        for r in 0..sc.height() {
            for c in 0..sc.width() {
                let ray = sc.camera.ray(r, c);
                let Some(want) = depth_ordered(&g, &tris, &ray, &tf, a) else {
                    continue;
                };
                checked += 1;
                let got = out.image.get(r, c);
                for k in 0..4 {
                    let d = (f64::from(got[k]) - want[k]).abs();
                    max = max.max(d);
                    assert!(d <= 1e-4, "{r},{c} ch {k}: {got:?} vs {want:?}");
                }
                // The wrong order: all layers over the volume.
                let hs = crossings(&tris, &ray, 0.0, f64::INFINITY, &[]).unwrap();
                let front = layers(&hs, a, GREY, ray.dir);
                let vol = oracle_pixel(&g.pts, &g.tets, Some(&g.s), None, &ray, &tf, 2e-4);
                let wrong: Vec<f64> = (0..4)
                    .map(|k| front[k] + (1.0 - front[3]) * vol[k])
                    .collect();
                if (0..3).any(|k| (wrong[k] - want[k]).abs() > 1e-2) {
                    ordered += 1;
                }
            }
        }
        eprintln!("depth order: {checked} pixels, {ordered} order-sensitive, max error {max:e}");
        assert!(checked > 800 && ordered > 200, "{checked} {ordered}");
    }
}

#[test]
fn a_boundary_of_opacity_zero_is_the_plain_render_bit_for_bit() {
    let g = holed_grid();
    let tf = test_tf();
    let cam = persp(DVec3::new(3.5, -2.5, 3.0), DVec3::splat(1.0), 40.0);
    let opts = RenderOptions {
        depth: true,
        ..RenderOptions::default()
    };
    for mode in [
        "",
        r#","mode":"mip""#,
        r#","integrator":"riemann","step":0.05"#,
    ] {
        let plain = Scene::from_json_str(&scene_json(32, 24, &cam, "f", &tf, mode)).unwrap();
        let want = render(&g.mesh, &plain, &opts).unwrap();
        for style in ["surface", "wireframe", "surface_with_edges"] {
            let extra = format!(r#"{mode},"boundary":{{"opacity":0,"style":"{style}"}}"#);
            let sc = Scene::from_json_str(&scene_json(32, 24, &cam, "f", &tf, &extra)).unwrap();
            let got = render(&g.mesh, &sc, &opts).unwrap();
            assert_eq!(got.image, want.image, "{extra}");
            let (a, b) = (got.depth.unwrap(), want.depth.clone().unwrap());
            assert!(
                a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "{extra}: depth"
            );
        }
    }
}
