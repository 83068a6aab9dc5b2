//! The walker against the brute-force oracle (tests/common): convex and non-convex meshes,
//! perspective and orthographic cameras, cameras inside the mesh, and cameras aligned so that
//! rays pass exactly through vertices, along edges and inside face planes.

use crate::common;

use common::*;
use glam::DVec3;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::Mesh;

struct Case {
    pts: Vec<[f64; 3]>,
    tets: Vec<[u32; 4]>,
    field: Vec<f64>,
    cell: bool,
}

/// Render with the library and compare every pixel with the oracle. Returns (max abs
/// difference, pixels covered).
fn check(case: &Case, camera: &str, tol: f64, what: &str) -> (f64, usize) {
    check_sized(case, camera, (24, 20), tol, what)
}

fn check_sized(case: &Case, camera: &str, size: (u32, u32), tol: f64, what: &str) -> (f64, usize) {
    check_stats(case, camera, size, tol, what).0
}

fn check_stats(
    case: &Case,
    camera: &str,
    size: (u32, u32),
    tol: f64,
    what: &str,
) -> ((f64, usize), tetcast::traverse::TraceStats) {
    let mut mesh = Mesh::from_arrays(&case.pts, &case.tets).unwrap();
    mesh.sanity_check().unwrap();
    if case.cell {
        mesh.add_cell_field("s", 1, &case.field).unwrap();
    } else {
        mesh.add_point_field("s", 1, &case.field).unwrap();
    }
    let tf = test_tf();
    let scene = Scene::from_json_str(&scene_json(size.0, size.1, camera, "s", &tf, "")).unwrap();
    let out = render(&mesh, &scene, &RenderOptions::default()).unwrap();
    assert_eq!(out.stats.lost_rays, 0, "{what}: lost rays");
    let mut max = 0.0f64;
    let mut covered = 0;
    for r in 0..scene.height() {
        for c in 0..scene.width() {
            let ray = scene.camera.ray(r, c);
            let (ps, cs) = if case.cell {
                (None, Some(&case.field[..]))
            } else {
                (Some(&case.field[..]), None)
            };
            let want = oracle_pixel(&case.pts, &case.tets, ps, cs, &ray, &tf, 2e-4);
            let got = out.image.get(r, c);
            if want[3] > 1e-4 {
                covered += 1;
            }
            for k in 0..4 {
                let d = (got[k] as f64 - want[k]).abs();
                assert!(
                    d <= tol,
                    "{what}: pixel ({r},{c}) channel {k}: walker {} oracle {} (diff {d:e})",
                    got[k],
                    want[k]
                );
                max = max.max(d);
            }
        }
    }
    assert!(
        covered > 20,
        "{what}: only {covered} pixels cover the mesh: the test would prove nothing"
    );
    ((max, covered), out.stats)
}

fn ortho(eye: [f64; 3], target: [f64; 3], up: [f64; 3], height: f64) -> String {
    format!(
        r#"{{"projection":"orthographic","eye":{eye:?},"target":{target:?},"up":{up:?},"height":{height}}}"#
    )
}

fn persp(eye: [f64; 3], target: [f64; 3], up: [f64; 3], fov: f64) -> String {
    format!(
        r#"{{"projection":"perspective","eye":{eye:?},"target":{target:?},"up":{up:?},"fov_y_deg":{fov}}}"#
    )
}

fn cube_grid(n: usize) -> Case {
    let (pts, tets) = kuhn_grid((n, n, n), 1.0 / n as f64, DVec3::ZERO, |_, _, _| true);
    let field = lin_field(&pts);
    Case {
        pts,
        tets,
        field,
        cell: false,
    }
}

#[test]
fn aligned_orthographic_rays_through_vertices_edges_and_faces() {
    // 4x4x4 cubes of side 0.25 on [0,1]^3, looked at along each axis with 7x7 pixel centres
    // at 0.125, 0.25, …, 0.875: exactly on interior grid vertices (the rays run along
    // vertical edges), on edge midpoints (rays inside face planes) and on face centres. The
    // outer boundary planes are avoided: there the oracle's closed half-spaces count a
    // grazing ray as inside, the walker's perturbation may put it outside (measure zero;
    // see `boundary_grazing_rays_take_one_side`).
    let case = cube_grid(4);
    for (eye, target, up) in [
        ([0.5, 0.5, 3.0], [0.5, 0.5, 0.0], [0.0, 1.0, 0.0]),
        ([0.5, 3.0, 0.5], [0.5, 0.0, 0.5], [0.0, 0.0, 1.0]),
        ([-2.0, 0.5, 0.5], [1.0, 0.5, 0.5], [0.0, 0.0, 1.0]),
        ([0.5, 0.5, 0.5], [0.5, 0.5, -1.0], [1.0, 0.0, 0.0]),
    ] {
        let (max, cov) = check_sized(
            &case,
            &ortho(eye, target, up, 0.875),
            (7, 7),
            1e-3,
            "aligned ortho",
        );
        assert_eq!(cov, 49);
        eprintln!("aligned ortho {eye:?}: max diff {max:e}, {cov} pixels");
    }
}

#[test]
fn boundary_grazing_rays_take_one_side() {
    // Rays exactly on the outer boundary (in a boundary face plane, along a boundary edge):
    // the walker integrates them as the ray just inside or just outside — never twice.
    let case = cube_grid(4);
    let mut mesh = Mesh::from_arrays(&case.pts, &case.tets).unwrap();
    mesh.add_point_field("s", 1, &case.field).unwrap();
    let tf = test_tf();
    let scene = Scene::from_json_str(&scene_json(
        9,
        9,
        &ortho([0.5, 0.5, 3.0], [0.5, 0.5, 0.0], [0.0, 1.0, 0.0], 1.125),
        "s",
        &tf,
        "",
    ))
    .unwrap();
    let out = render(&mesh, &scene, &RenderOptions::default()).unwrap();
    assert_eq!(out.stats.lost_rays, 0);
    let mut on_boundary = 0;
    for r in 0..9 {
        for c in 0..9 {
            let ray = scene.camera.ray(r, c);
            let got = out.image.get(r, c);
            let (x, y) = (ray.origin.x, ray.origin.y);
            let on = [x, y]
                .iter()
                .any(|v| v.abs() < 1e-12 || (v - 1.0).abs() < 1e-12)
                && (-1e-12..=1.0 + 1e-12).contains(&x)
                && (-1e-12..=1.0 + 1e-12).contains(&y);
            if !on {
                continue;
            }
            on_boundary += 1;
            // Just inside: move the origin 1e-9 towards the centre.
            let inward = (glam::DVec3::new(0.5, 0.5, ray.origin.z) - ray.origin).normalize() * 1e-9;
            let inside = tetcast::traverse::Ray {
                origin: ray.origin + inward,
                ..ray
            };
            let want_in = oracle_pixel(
                &case.pts,
                &case.tets,
                Some(&case.field),
                None,
                &inside,
                &tf,
                2e-4,
            );
            let d_in = (0..4)
                .map(|k| (got[k] as f64 - want_in[k]).abs())
                .fold(0.0, f64::max);
            let d_out = (0..4).map(|k| got[k].abs() as f64).fold(0.0, f64::max);
            assert!(
                d_in < 1e-3 || d_out < 1e-6,
                "pixel ({r},{c}) on the boundary: {got:?}, inside value {want_in:?}"
            );
        }
    }
    assert_eq!(on_boundary, 32);
}

#[test]
fn rays_along_the_main_diagonal_edges() {
    // Kuhn tets share the cube diagonals (1,1,1); a perspective camera on the diagonal has
    // its central rays run along chains of diagonal edges through vertices.
    let case = cube_grid(4);
    for eye in [[-1.0, -1.0, -1.0], [2.0, 2.0, 2.0], [-0.75, -0.75, -0.75]] {
        let (max, cov) = check(
            &case,
            &persp(eye, [0.5, 0.5, 0.5], [0.0, 0.0, 1.0], 50.0),
            1e-3,
            "diagonal",
        );
        eprintln!("diagonal {eye:?}: max diff {max:e}, {cov} pixels");
    }
}

#[test]
fn jittered_grid_perspective_and_orthographic() {
    let (mut pts, tets) = kuhn_grid((5, 4, 3), 0.25, DVec3::new(-0.6, -0.5, -0.4), |_, _, _| {
        true
    });
    jitter(
        &mut pts,
        DVec3::new(-0.6, -0.5, -0.4),
        DVec3::new(0.65, 0.5, 0.35),
        0.25,
        0.3,
        7,
    );
    let field = smooth_field(&pts);
    let case = Case {
        pts,
        tets,
        field,
        cell: false,
    };
    check(
        &case,
        &persp([2.0, -1.5, 1.2], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 45.0),
        1e-3,
        "jittered persp",
    );
    check(
        &case,
        &ortho([1.0, 2.0, -2.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 2.0),
        1e-3,
        "jittered ortho",
    );
}

#[test]
fn non_convex_holes_and_components() {
    // A ring (hole in the middle) of 5x5x2 cubes, plus a separate block: rays exit and
    // re-enter several times.
    let keep = |i: usize, j: usize, k: usize| {
        !(i == 2 && j == 2 || k == 1 && i == 0 && j > 2) || (i == 6 && j == 2)
    };
    let (pts, tets) = kuhn_grid((7, 5, 2), 0.25, DVec3::new(-0.8, -0.6, -0.25), |i, j, k| {
        keep(i, j, k) && (i < 5 || i == 6)
    });
    let field = smooth_field(&pts);
    let case = Case {
        pts,
        tets,
        field,
        cell: false,
    };
    let m = Mesh::from_arrays(&case.pts, &case.tets).unwrap();
    assert!(
        m.num_components() >= 2,
        "want several components, got {}",
        m.num_components()
    );
    check(
        &case,
        &persp([1.5, -2.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 50.0),
        1e-3,
        "non-convex persp",
    );
    // Aligned along x through the hole and the gap: rays exactly in face planes.
    check(
        &case,
        &ortho([-3.0, 0.025, 0.0], [0.0, 0.025, 0.0], [0.0, 0.0, 1.0], 2.5),
        1e-3,
        "non-convex aligned",
    );
    check(
        &case,
        &ortho([0.2, -0.1, 3.0], [0.2, -0.1, 0.0], [0.0, 1.0, 0.0], 2.5),
        1e-3,
        "non-convex top",
    );
}

#[test]
fn camera_inside_the_mesh() {
    let case = cube_grid(4);
    // Eye exactly on a grid vertex (0.5, 0.5, 0.5), inside a tet, and on a face.
    for eye in [[0.5, 0.5, 0.5], [0.31, 0.42, 0.57], [0.5, 0.3, 0.41]] {
        for target in [[0.5, 0.5, -3.0], [1.0, 0.9, 0.8], [-1.0, 0.2, 0.5]] {
            check(
                &case,
                &persp(eye, target, [0.0, 1.0, 0.3], 70.0),
                1e-3,
                "inside persp",
            );
        }
    }
    // Orthographic image plane cutting the mesh.
    check_sized(
        &case,
        &ortho([0.5, 0.5, 0.5], [0.5, 0.5, -1.0], [0.0, 1.0, 0.0], 0.875),
        (7, 7),
        1e-3,
        "ortho plane inside",
    );
    check(
        &case,
        &ortho([0.4, 0.55, 0.45], [1.4, 1.0, 0.0], [0.0, 0.0, 1.0], 1.5),
        1e-3,
        "ortho oblique inside",
    );
}

#[test]
fn cell_field_constant_per_tet() {
    let mut case = cube_grid(3);
    case.field = (0..case.tets.len()).map(|i| (i % 7) as f64 * 0.8).collect();
    case.cell = true;
    check(
        &case,
        &persp([2.0, -1.5, 1.7], [0.5, 0.5, 0.5], [0.0, 0.0, 1.0], 40.0),
        1e-3,
        "cell persp",
    );
    check(
        &case,
        &ortho([0.5, 0.5, 3.0], [0.5, 0.5, 0.0], [0.0, 1.0, 0.0], 1.6),
        1e-3,
        "cell aligned",
    );
}

#[test]
fn delaunay_prism_mesh_with_eye_on_vertices() {
    // An unstructured mesh (2-D Delaunay extruded in jittered layers); the eye sits exactly on
    // mesh vertices (interior and boundary) and rays aim at other vertices.
    let (pts, tets) = delaunay_prisms(40, 4, 0.25, 17);
    let field = smooth_field(&pts);
    let case = Case {
        pts: pts.clone(),
        tets,
        field,
        cell: false,
    };
    check(
        &case,
        &persp([2.0, -1.2, 1.5], [0.5, 0.5, 0.5], [0.0, 0.0, 1.0], 40.0),
        1e-3,
        "delaunay outside",
    );
    for (e, t) in [
        (pts.len() / 2, 3usize),
        (pts.len() / 3, pts.len() - 1),
        (5, pts.len() / 2),
    ] {
        check(
            &case,
            &persp(pts[e], pts[t], [0.0, 0.0, 1.0], 90.0),
            1e-3,
            "delaunay eye on a vertex",
        );
    }
}

/// A non-conforming mesh with the linear field (continuous across the unmatched faces, so
/// that a ray inside their plane has one value whichever side it takes).
fn nonconforming_case(m: &nonconforming::NonConforming) -> Case {
    Case {
        field: lin_field(&m.pts),
        pts: m.pts.clone(),
        tets: m.tets.clone(),
        cell: false,
    }
}

/// Full frames of a two-block box [0, 2] × [0, 1]² against the oracle: rays perpendicular
/// to the unmatched faces at x = 1 (pixel centres on their vertices and diagonals), oblique
/// perspective rays in both directions, and rays inside the plane x = 1.
fn check_two_blocks(m: &nonconforming::NonConforming, what: &str) {
    check_two_blocks_moved(m, glam::DMat3::IDENTITY, what);
}

fn check_two_blocks_moved(m: &nonconforming::NonConforming, rot: glam::DMat3, what: &str) {
    let mv = |p: [f64; 3]| (rot * DVec3::from_array(p)).to_array();
    let pts: Vec<[f64; 3]> = m.pts.iter().map(|&p| mv(p)).collect();
    let case = Case {
        field: lin_field(&pts),
        pts,
        tets: m.tets.clone(),
        cell: false,
    };
    let ortho = |e, t, u, h| ortho(mv(e), mv(t), mv(u), h);
    let persp = |e, t, u, h| persp(mv(e), mv(t), mv(u), h);
    let x = [0.0, 0.0, 1.0];
    let cams = [
        (ortho([-3.0, 0.5, 0.5], [1.0, 0.5, 0.5], x, 0.875), (7, 7)),
        (ortho([5.0, 0.5, 0.5], [1.0, 0.5, 0.5], x, 0.875), (7, 7)),
        (ortho([-3.0, 0.5, 0.5], [1.0, 0.5, 0.5], x, 1.3), (48, 40)),
        (ortho([1.0, -3.0, 0.5], [1.0, 0.0, 0.5], x, 0.875), (7, 7)),
        (persp([-1.5, -1.2, 1.8], [1.0, 0.5, 0.5], x, 45.0), (48, 40)),
        (persp([3.6, 1.9, -1.1], [1.0, 0.5, 0.5], x, 45.0), (48, 40)),
        (
            persp([1.0, 0.5, 4.0], [1.0, 0.5, 0.5], [0.0, 1.0, 0.0], 40.0),
            (33, 31),
        ),
    ];
    for (i, (cam, size)) in cams.into_iter().enumerate() {
        // Rays inside the plane x = 1 of a rotated (rounded) mesh graze faces that are bent
        // by rounding; measure zero, left out there.
        if (i == 3 || i == 6) && rot != glam::DMat3::IDENTITY {
            continue;
        }
        let ((max, cov), st) = check_stats(&case, &cam, size, 1e-3, what);
        eprintln!(
            "{what} {cam}: max diff {max:e}, {cov} pixels, {} passes for {} rays",
            st.passes, st.rays
        );
    }
}

#[test]
fn unmatched_diagonals_are_crossed_like_shared_faces() {
    for n in [1, 2] {
        check_two_blocks(
            &nonconforming::two_blocks_crossed_diagonals(n),
            "crossed diagonals",
        );
    }
}

#[test]
fn t_junction_is_crossed_like_a_shared_face() {
    check_two_blocks(&nonconforming::t_junction(), "t-junction");
}

#[test]
fn relayered_grid_is_crossed_like_a_conforming_one() {
    let case = nonconforming_case(&nonconforming::relayered_grid(4, 0.2, 11));
    let x = [0.0, 0.0, 1.0];
    for (cam, size) in [
        (ortho([-3.0, 0.5, 0.5], [0.0, 0.5, 0.5], x, 0.875), (7, 7)),
        (
            ortho([0.375, 0.5, 3.0], [0.375, 0.5, 0.0], [0.0, 1.0, 0.0], 0.625),
            (5, 5),
        ),
        (persp([-1.8, -1.1, 1.4], [0.5, 0.5, 0.5], x, 40.0), (48, 40)),
        (persp([2.4, 1.7, -0.9], [0.5, 0.5, 0.5], x, 40.0), (48, 40)),
    ] {
        let ((max, cov), st) = check_stats(&case, &cam, size, 1e-3, "relayered");
        eprintln!(
            "relayered {cam}: max diff {max:e}, {cov} pixels, {} passes for {} rays",
            st.passes, st.rays
        );
    }
}

#[test]
fn bent_unmatched_faces_are_crossed_like_shared_faces() {
    // The unmatched faces on x = 1/4, 1/2 bent apart: where the two sides overlap, the face
    // behind an exit lies in front of it; the ray must still go on in the cell behind.
    let case = nonconforming_case(&nonconforming::relayered_grid_bent(4, 0.02, 5));
    let x = [0.0, 0.0, 1.0];
    let mut wrong = Vec::new();
    for (cam, size) in [
        (
            ortho([-3.0, 0.45, 0.55], [0.0, 0.45, 0.55], x, 0.9),
            (24, 20),
        ),
        (persp([-1.8, -1.1, 1.4], [0.5, 0.5, 0.5], x, 40.0), (48, 40)),
        (persp([2.4, 1.7, -0.9], [0.5, 0.5, 0.5], x, 40.0), (48, 40)),
    ] {
        let ((max, cov), st) = check_stats(&case, &cam, size, 1e-3, "bent");
        assert!(st.reentries > 0, "bent {cam}: no ray re-entered");
        // The same frame with every entry from the BVH stream (no tile lists).
        let mut mesh = Mesh::from_arrays(&case.pts, &case.tets).unwrap();
        mesh.add_point_field("s", 1, &case.field).unwrap();
        let tf = test_tf();
        let scene = Scene::from_json_str(&scene_json(size.0, size.1, &cam, "s", &tf, "")).unwrap();
        let tracer =
            tetcast::traverse::Tracer::new(&mesh, tetcast::traverse::Scalars::Point(&case.field))
                .unwrap();
        let out = tetcast::render::render(&tracer, &scene, &RenderOptions::default()).unwrap();
        assert_eq!(out.stats.lost_rays, 0);
        let (d, off) = oracle_diff(
            &out.image,
            &scene,
            &case.pts,
            &case.tets,
            &case.field,
            &tf,
            1e-3,
        );
        eprintln!(
            "bent {cam}: max diff {max:e}, {cov} pixels, {} passes for {} rays; \
             BVH stream: max diff {d:e}, {off} pixels off",
            st.passes, st.rays
        );
        if off > 0 {
            wrong.push(format!("{cam}: max diff {d:e}, {off} pixels off"));
        }
    }
    assert!(wrong.is_empty(), "bent, BVH stream: {wrong:#?}");
}
