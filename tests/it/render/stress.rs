//! Traversal under stress: huge translations, tiny scales, cracks from duplicated vertices,
//! non-conforming (T-junction) interfaces, tets touching only at a vertex or an edge, many
//! components, cameras exactly on faces, edges and vertices. Every case is compared with the
//! brute-force oracle or with an equivalent mesh, and must lose no ray.

use crate::common;

use common::images::max_channel_diff;
use common::*;
use glam::DVec3;
use tetcast::render::{render, RenderOptions, RenderOutput};
use tetcast::scene::Scene;
use tetcast::Mesh;

fn field(pts: &[[f64; 3]], shift: DVec3) -> Vec<f64> {
    pts.iter()
        .map(|p| {
            let q = DVec3::from_array(*p) - shift;
            3.0 + 2.0 * (3.0 * q.x).sin() * (2.0 * q.y + 0.5).cos() + q.z
        })
        .collect()
}

fn run(pts: &[[f64; 3]], tets: &[[u32; 4]], s: &[f64], scene: &str) -> (Scene, RenderOutput) {
    let mut mesh = Mesh::from_arrays(pts, tets).unwrap();
    mesh.add_point_field("s", 1, s).unwrap();
    let scene = Scene::from_json_str(scene).unwrap();
    let out = render(&mesh, &scene, &RenderOptions::default()).unwrap();
    assert_eq!(out.stats.lost_rays, 0);
    (scene, out)
}

fn against_oracle(
    pts: &[[f64; 3]],
    tets: &[[u32; 4]],
    s: &[f64],
    camera: &str,
    what: &str,
) -> RenderOutput {
    against_oracle_min(pts, tets, s, camera, what, 21)
}

fn against_oracle_min(
    pts: &[[f64; 3]],
    tets: &[[u32; 4]],
    s: &[f64],
    camera: &str,
    what: &str,
    min_covered: usize,
) -> RenderOutput {
    let t = test_tf_from(0.1);
    let (scene, out) = run(pts, tets, s, &scene_json(20, 16, camera, "s", &t, ""));
    let mut covered = 0;
    for r in 0..16 {
        for c in 0..20 {
            let want = oracle_pixel(pts, tets, Some(s), None, &scene.camera.ray(r, c), &t, 2e-4);
            let got = out.image.get(r, c);
            covered += (want[3] > 1e-3) as usize;
            for k in 0..4 {
                assert!(
                    (got[k] as f64 - want[k]).abs() <= 1e-3,
                    "{what}: ({r},{c}) ch {k}: {} vs {}",
                    got[k],
                    want[k]
                );
            }
        }
    }
    assert!(covered >= min_covered, "{what}: {covered} covered");
    out
}

fn persp(eye: DVec3, target: DVec3, fov: f64) -> String {
    format!(
        r#"{{"projection":"perspective","eye":{:?},"target":{:?},"up":[0,0,1],"fov_y_deg":{fov}}}"#,
        eye.to_array(),
        target.to_array()
    )
}

#[test]
fn translation_by_a_million_changes_nothing_but_noise() {
    let (mut pts, tets) = kuhn_grid((5, 5, 4), 0.2, DVec3::new(-0.5, -0.5, -0.4), |_, _, _| true);
    jitter(
        &mut pts,
        DVec3::new(-0.5, -0.5, -0.4),
        DVec3::new(0.5, 0.5, 0.4),
        0.2,
        0.3,
        4,
    );
    let s = field(&pts, DVec3::ZERO);
    let t = test_tf_from(0.1);
    let (_, a) = run(
        &pts,
        &tets,
        &s,
        &scene_json(
            24,
            20,
            &persp(DVec3::new(2.0, -1.5, 1.0), DVec3::ZERO, 45.0),
            "s",
            &t,
            "",
        ),
    );
    for shift in [DVec3::new(1e6, -2e6, 3e6), DVec3::new(-7.5e6, 0.0, 1e5)] {
        let moved: Vec<[f64; 3]> = pts
            .iter()
            .map(|p| (DVec3::from_array(*p) + shift).to_array())
            .collect();
        let cam = persp(DVec3::new(2.0, -1.5, 1.0) + shift, shift, 45.0);
        let (_, b) = run(&moved, &tets, &s, &scene_json(24, 20, &cam, "s", &t, ""));
        let max = max_channel_diff(&a.image, &b.image);
        assert!(max < 1e-5, "translation by {shift}: max change {max}");
    }
    // Features of 1e-3 at coordinates of 1e6: scale the mesh by 1e-3 and translate by 1e6;
    // unit_distance scales with the mesh so the optical depth is unchanged.
    let shift = DVec3::new(1e6, 1e6, -1e6);
    let small: Vec<[f64; 3]> = pts
        .iter()
        .map(|p| (DVec3::from_array(*p) * 1e-3 + shift).to_array())
        .collect();
    let ts = OracleTf {
        unit: t.unit * 1e-3,
        ..t.clone()
    };
    let cam = persp(DVec3::new(2.0, -1.5, 1.0) * 1e-3 + shift, shift, 45.0);
    let (_, c) = run(&small, &tets, &s, &scene_json(24, 20, &cam, "s", &ts, ""));
    let max = max_channel_diff(&a.image, &c.image);
    assert!(max < 1e-4, "scaled by 1e-3 at 1e6: max change {max}");
}

/// Duplicate the vertices on the plane x = x0 for the cubes with i >= i0: a crack that looks
/// closed but is not connected.
fn crack(
    pts: &mut Vec<[f64; 3]>,
    tets: &mut [[u32; 4]],
    x0: f64,
    right_of: impl Fn(&[u32; 4], &[[f64; 3]]) -> bool,
) -> usize {
    let n0 = pts.len();
    let mut map = std::collections::HashMap::new();
    let snapshot = pts.clone();
    for t in tets.iter_mut() {
        if !right_of(t, &snapshot) {
            continue;
        }
        for v in t.iter_mut() {
            if (snapshot[*v as usize][0] - x0).abs() < 1e-12 {
                let id = *map.entry(*v).or_insert_with(|| {
                    pts.push(snapshot[*v as usize]);
                    (pts.len() - 1) as u32
                });
                *v = id;
            }
        }
    }
    pts.len() - n0
}

#[test]
fn duplicated_vertices_crack_renders_like_the_welded_mesh() {
    let (pts, tets) = kuhn_grid(
        (4, 4, 3),
        0.25,
        DVec3::new(-0.5, -0.5, -0.375),
        |_, _, _| true,
    );
    let s = field(&pts, DVec3::ZERO);
    let (mut p2, mut t2) = (pts.clone(), tets.clone());
    let added = crack(&mut p2, &mut t2, 0.0, |t, p| {
        t.iter().map(|&v| p[v as usize][0]).sum::<f64>() > 0.0
    });
    assert_eq!(added, 5 * 4);
    let s2: Vec<f64> = p2.iter().map(|p| field(&[*p], DVec3::ZERO)[0]).collect();
    let m2 = Mesh::from_arrays(&p2, &t2).unwrap();
    assert_eq!(m2.num_components(), 2);
    let t = test_tf_from(0.1);
    for cam in [
        persp(DVec3::new(2.0, -1.5, 1.0), DVec3::ZERO, 45.0),
        persp(DVec3::new(-1.8, 0.3, 0.2), DVec3::new(1.0, 0.0, 0.0), 40.0),
    ] {
        let (_, a) = run(&pts, &tets, &s, &scene_json(24, 20, &cam, "s", &t, ""));
        let (_, b) = run(&p2, &t2, &s2, &scene_json(24, 20, &cam, "s", &t, ""));
        // Rays leave through the crack face and re-enter: more passes than rays.
        assert!(
            b.stats.passes > a.stats.passes,
            "{} vs {}",
            b.stats.passes,
            a.stats.passes
        );
        let max = max_channel_diff(&a.image, &b.image);
        assert!(max < 1e-5, "crack changes the image by {max}");
    }
    // A ray lying exactly in the crack plane.
    against_oracle(
        &p2,
        &t2,
        &s2,
        r#"{"projection":"orthographic","eye":[0.0,0.0,2.0],"target":[0.0,0.0,0.0],"up":[0,1,0],"height":0.9}"#,
        "crack plane",
    );
}

#[test]
fn non_conforming_t_junction_interface() {
    // Left block: 1x2x2 cubes of 0.5 on [-0.5,0]x[-0.5,0.5]^2. Right block: 2x4x4 cubes of 0.25
    // on [0,0.5]x[-0.5,0.5]^2. On x = 0 the right side has hanging vertices.
    let (pl, tl) = kuhn_grid((1, 2, 2), 0.5, DVec3::new(-0.5, -0.5, -0.5), |_, _, _| true);
    let (pr, tr) = kuhn_grid((2, 4, 4), 0.25, DVec3::new(0.0, -0.5, -0.5), |_, _, _| true);
    let mut pts = pl.clone();
    let off = pts.len() as u32;
    pts.extend(pr);
    let mut tets = tl;
    tets.extend(tr.iter().map(|t| t.map(|v| v + off)));
    let s = field(&pts, DVec3::ZERO);
    let m = Mesh::from_arrays(&pts, &tets).unwrap();
    assert_eq!(m.num_components(), 2);
    m.sanity_check().unwrap();
    against_oracle(
        &pts,
        &tets,
        &s,
        &persp(DVec3::new(-1.8, -0.9, 0.7), DVec3::new(0.2, 0.0, 0.0), 40.0),
        "t-junction oblique",
    );
    against_oracle(
        &pts,
        &tets,
        &s,
        &persp(DVec3::new(-2.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0), 40.0),
        "t-junction along x",
    );
    against_oracle(
        &pts,
        &tets,
        &s,
        r#"{"projection":"orthographic","eye":[0.0,0.125,2.0],"target":[0.0,0.125,0.0],"up":[0,1,0],"height":1.2}"#,
        "t-junction in the interface plane",
    );
}

#[test]
fn tets_touching_at_a_vertex_or_an_edge() {
    // Two cubes of a 2x2x2 grid on the diagonal (touch at the centre vertex), and two that
    // share only an edge. Rays straight through the shared vertex and along the shared edge.
    let (pv, tv) = kuhn_grid((2, 2, 2), 0.5, DVec3::ZERO, |i, j, k| {
        (i, j, k) == (0, 0, 0) || (i, j, k) == (1, 1, 1)
    });
    let sv = field(&pv, DVec3::ZERO);
    let mv = Mesh::from_arrays(&pv, &tv).unwrap();
    assert_eq!(mv.num_components(), 2);
    against_oracle(
        &pv,
        &tv,
        &sv,
        &persp(DVec3::new(-1.0, -1.0, -1.0), DVec3::splat(0.5), 30.0),
        "vertex-touching, diagonal view",
    );
    against_oracle(
        &pv,
        &tv,
        &sv,
        &persp(DVec3::new(2.0, -0.7, 0.4), DVec3::splat(0.5), 45.0),
        "vertex-touching, oblique",
    );
    let (pe, te) = kuhn_grid((2, 2, 1), 0.5, DVec3::ZERO, |i, j, _| {
        (i, j) == (0, 0) || (i, j) == (1, 1)
    });
    let se = field(&pe, DVec3::ZERO);
    against_oracle(
        &pe,
        &te,
        &se,
        r#"{"projection":"orthographic","eye":[0.5,0.5,2.0],"target":[0.5,0.5,0.0],"up":[0,1,0],"height":1.1}"#,
        "edge-touching, along the edge",
    );
    against_oracle(
        &pe,
        &te,
        &se,
        &persp(
            DVec3::new(-1.0, -1.0, 0.25),
            DVec3::new(0.5, 0.5, 0.25),
            40.0,
        ),
        "edge-touching, through the edge",
    );
}

#[test]
fn many_components() {
    // 27 separate cubes (every other cell of a 5x5x5 grid).
    let (pts, tets) = kuhn_grid((5, 5, 5), 0.2, DVec3::splat(-0.5), |i, j, k| {
        i % 2 == 0 && j % 2 == 0 && k % 2 == 0
    });
    let m = Mesh::from_arrays(&pts, &tets).unwrap();
    assert_eq!(m.num_components(), 27);
    let s = field(&pts, DVec3::ZERO);
    let out = against_oracle(
        &pts,
        &tets,
        &s,
        &persp(DVec3::new(2.0, -1.3, 1.1), DVec3::ZERO, 40.0),
        "27 components",
    );
    assert!(
        out.stats.passes > out.stats.rays_hit + 20,
        "passes {} rays hit {}",
        out.stats.passes,
        out.stats.rays_hit
    );
    against_oracle(
        &pts,
        &tets,
        &s,
        r#"{"projection":"orthographic","eye":[-2,-0.3,-0.3],"target":[0,-0.3,-0.3],"up":[0,0,1],"height":1.2}"#,
        "27 components, aligned",
    );
}

#[test]
fn camera_exactly_on_a_face_an_edge_a_vertex() {
    let (pts, tets) = kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |_, _, _| true);
    let s = field(&pts, DVec3::ZERO);
    let targets = [
        DVec3::new(0.9, 0.8, 0.7),
        DVec3::new(-1.0, 0.4, 0.4),
        DVec3::new(0.6, 0.45, -2.0),
    ];
    for eye in [
        DVec3::new(0.5, 0.5, 0.3),   // on an interior vertical edge
        DVec3::new(0.3, 0.5, 0.6),   // on an interior face plane
        DVec3::new(0.25, 0.75, 0.5), // on an interior vertex
        DVec3::new(0.3, 0.4, 0.0),   // on the boundary face z = 0
        DVec3::new(0.0, 0.0, 0.0),   // on a corner of the hull
        DVec3::new(1.0, 0.5, 0.6),   // on the boundary face x = 1
    ] {
        for t in targets {
            // Looking out of the mesh from its boundary may see little or nothing; the oracle
            // comparison still holds. Looking at a point inside, most pixels are covered.
            let inside = t.cmpge(DVec3::ZERO).all() && t.cmple(DVec3::ONE).all();
            against_oracle_min(
                &pts,
                &tets,
                &s,
                &persp(eye, t, 100.0),
                &format!("eye {eye} -> {t}"),
                if inside { 100 } else { 0 },
            );
        }
    }
}
