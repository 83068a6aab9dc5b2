//! Files written by Gmsh 4.15 itself (`tests/data/gmsh/`, made by the scripts in
//! `tools/gmsh_fixtures.py`): hexahedra + prisms in MSH 2.2 / 4.0 / 4.1, ASCII and binary, a
//! view `f = x + 2y + 3z` at t = 0.5 and `2f` at t = 1.5 appended with the mesh again (the
//! default `PostProcessing.SaveMesh=1`: a second `$MeshFormat`, `$Nodes`, `$Elements`),
//! physical groups 11 and 12; the same at order 2 (20-node hexahedra + 15-node prisms, and
//! 27-node hexahedra + 18-node prisms); a cube of 6 pyramids and of 6 13-node pyramids with
//! `g = 1 - x + 4y - 2z`. Checked: every version reads to the same mesh, the volume, the
//! physical tags, the time steps, the node order (every VTK mid-edge node is the midpoint of
//! its VTK edge), and the rendered image against the brute-force oracle on an independent
//! Kuhn split of the same box (with a linear field every valid split gives the same image).

use crate::common;

use std::path::{Path, PathBuf};

use common::{kuhn_grid_at, scene_json, test_tf};
use tetcast::io::{read_mesh, read_mesh_with, RawMesh, ReadOptions, StepInfo};
use tetcast::mesh::cells::vtk;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::Mesh;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/gmsh")
        .join(name)
}

fn f(p: &[f64; 3]) -> f64 {
    p[0] + 2.0 * p[1] + 3.0 * p[2]
}

fn g(p: &[f64; 3]) -> f64 {
    1.0 - p[0] + 4.0 * p[1] - 2.0 * p[2]
}

fn field<'a>(m: &'a RawMesh, name: &str) -> &'a [f64] {
    &m.point_fields
        .iter()
        .chain(&m.cell_fields)
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no field {name}"))
        .values
}

/// Every mid-edge node sits at the midpoint of its VTK edge; face centres of the
/// triquadratic hexahedron at their face's centre.
fn check_node_order(m: &RawMesh, what: &str) -> usize {
    let mut checked = 0;
    for (kind, ids) in m.cells.iter() {
        let (nc, edges) = common::vtk_nodes::mid_edges(kind.vtk_type());
        for (k, &(a, b)) in edges.iter().enumerate() {
            let pa = m.points[ids[a] as usize];
            let pb = m.points[ids[b] as usize];
            let mid = m.points[ids[nc + k] as usize];
            for c in 0..3 {
                assert!(
                    (mid[c] - 0.5 * (pa[c] + pb[c])).abs() < 1e-12,
                    "{what}: {kind:?} node {} is not the midpoint of ({a} {b})",
                    nc + k
                );
            }
            checked += 1;
        }
        if kind.vtk_type() == vtk::TRIQUADRATIC_HEXAHEDRON {
            // x- x+ y- y+ z- z+ face centres, then the centre.
            let faces: [[usize; 4]; 6] = [
                [0, 3, 7, 4],
                [1, 2, 6, 5],
                [0, 1, 5, 4],
                [3, 2, 6, 7],
                [0, 1, 2, 3],
                [4, 5, 6, 7],
            ];
            for (k, face) in faces.iter().enumerate() {
                let c = face.iter().fold([0.0; 3], |acc, &v| {
                    let p = m.points[ids[v] as usize];
                    [
                        acc[0] + p[0] / 4.0,
                        acc[1] + p[1] / 4.0,
                        acc[2] + p[2] / 4.0,
                    ]
                });
                let p = m.points[ids[20 + k] as usize];
                for d in 0..3 {
                    assert!((p[d] - c[d]).abs() < 1e-12, "{what}: face centre {k}");
                }
            }
        }
    }
    checked
}

/// The rendered image of `mesh` against the oracle on a Kuhn split of the box
/// `[0, sx] x [0, 1] x [0, 1]` with the linear field `lin`.
fn check_render(mesh: &Mesh, field: &str, sx: f64, lin: fn(&[f64; 3]) -> f64, what: &str) {
    let n = 4;
    let (kp, kt) = kuhn_grid_at(
        (2 * n, n, n),
        |i, j, k| {
            [
                sx * i as f64 / (2 * n) as f64,
                j as f64 / n as f64,
                k as f64 / n as f64,
            ]
        },
        |_, _, _| true,
    );
    let ks: Vec<f64> = kp.iter().map(lin).collect();
    let tf = test_tf();
    let cams = [
        format!(
            r#"{{"projection":"perspective","eye":[{},-2.4,1.9],"target":[{},0.5,0.5],"up":[0,0,1],"fov_y_deg":40}}"#,
            sx * 1.3,
            sx / 2.0
        ),
        // Along grid lines: rays through vertices, edges and faces of the cells.
        format!(
            r#"{{"projection":"orthographic","eye":[{},0.5,5],"target":[{},0.5,0],"up":[0,1,0],"height":1.5}}"#,
            sx / 2.0,
            sx / 2.0
        ),
        // Inside.
        r#"{"projection":"perspective","eye":[0.3,0.4,0.6],"target":[1,0.5,0.5],"up":[0,0,1],"fov_y_deg":70}"#.to_string(),
    ];
    for cam in &cams {
        let scene = Scene::from_json_str(&scene_json(16, 12, cam, field, &tf, "")).unwrap();
        let out = render(mesh, &scene, &RenderOptions::default()).unwrap();
        assert_eq!(out.stats.lost_rays, 0, "{what}");
        let worst = common::max_oracle_diff(&out.image, &scene, &kp, &kt, &ks, &tf);
        assert!(worst < 1e-3, "{what} {cam}: max difference {worst}");
    }
}

/// Scale the point fields into the test transfer function's range [0, 6].
fn scale(m: &mut RawMesh, k: f64) {
    for f in m.point_fields.iter_mut() {
        for v in f.values.iter_mut() {
            *v *= k;
        }
    }
}

#[test]
fn every_msh_version_reads_the_same_hexahedra_and_prisms() {
    let base = read_mesh(&data("mixed_41.msh")).unwrap();
    assert_eq!(base.cells.len(), 8 + 28);
    let kinds = base.cells.kind_counts();
    assert_eq!(kinds.len(), 2);
    assert_eq!(
        (kinds[0].kind.vtk_type(), kinds[0].count),
        (vtk::HEXAHEDRON, 8)
    );
    assert_eq!((kinds[1].kind.vtk_type(), kinds[1].count), (vtk::WEDGE, 28));
    for name in [
        "mixed_41_bin.msh",
        "mixed_40.msh",
        "mixed_22.msh",
        "mixed_22_bin.msh",
    ] {
        let m = read_mesh(&data(name)).unwrap();
        // ASCII files print 16 digits: the same points within 1e-15 relative.
        assert_eq!(m.points.len(), base.points.len(), "{name}");
        for (a, b) in m.points.iter().zip(&base.points) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() < 1e-14, "{name}: {a:?} {b:?}");
            }
        }
        assert_eq!(m.cells, base.cells, "{name}");
        let (fa, fb) = (field(&m, "f"), field(&base, "f"));
        assert_eq!(fa.len(), fb.len());
        for (a, b) in fa.iter().zip(fb) {
            assert!((a - b).abs() < 1e-13, "{name}: f {a} {b}");
        }
        assert_eq!(field(&m, "gmsh:physical"), field(&base, "gmsh:physical"));
        assert_eq!(m.time_step, base.time_step, "{name}");
        // With physical groups Gmsh saves only their elements: no boundary quads here.
        assert_eq!(m.skipped, base.skipped, "{name}");
        assert_eq!(m.skipped.total(), 0, "{name}");
    }
    // Physical groups: 11 on the hexahedra, 12 on the prisms.
    let phys = field(&base, "gmsh:physical");
    for (i, (kind, _)) in base.cells.iter().enumerate() {
        let want = if kind.vtk_type() == vtk::HEXAHEDRON {
            11.0
        } else {
            12.0
        };
        assert_eq!(phys[i], want);
    }
    let mesh = Mesh::from_raw(base).unwrap();
    assert!((mesh.report().total_volume - 2.0).abs() < 1e-12);
    assert_eq!(mesh.report().inverted_fixed, 0);
    assert_eq!(mesh.report().unused_points, 0);
    mesh.sanity_check().unwrap();
    assert_eq!(mesh.report().inconsistent_faces, 0);
    // The box's boundary: the hexahedra's 4 + 4 + 4 + 4 + 4 outer quads and the prisms'
    // faces, all split conformingly (no interior face left unmatched).
    assert_eq!(mesh.num_components(), 1);
}

#[test]
fn time_steps_default_to_the_last_and_can_be_chosen() {
    let p = data("mixed_41.msh");
    let last = read_mesh(&p).unwrap();
    assert_eq!(
        last.time_step,
        Some(StepInfo {
            index: 1,
            times: vec![0.5, 1.5]
        })
    );
    for (pt, v) in last.points.iter().zip(field(&last, "f")) {
        assert!((v - 2.0 * f(pt)).abs() < 1e-12);
    }
    let first = read_mesh_with(&p, &ReadOptions { time_step: Some(0) }).unwrap();
    assert_eq!(first.time_step.as_ref().map(|s| s.index), Some(0));
    for (pt, v) in first.points.iter().zip(field(&first, "f")) {
        assert!((v - f(pt)).abs() < 1e-12);
    }
    let e = read_mesh_with(&p, &ReadOptions { time_step: Some(2) }).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}: time step 2 asked for, but the file has 2 (0..1)",
            p.display()
        )
    );
    // A file without time steps has only step 0.
    let e = read_mesh_with(&data("pyramids.msh"), &ReadOptions { time_step: Some(1) }).unwrap_err();
    assert!(e.to_string().contains("the file has no time steps"), "{e}");
    assert!(read_mesh_with(&data("pyramids.msh"), &ReadOptions { time_step: Some(0) }).is_ok());
}

#[test]
fn quadratic_cells_keep_gmsh_node_order_right() {
    for (name, hex, wedge, nodes) in [
        (
            "serendipity_41_bin.msh",
            vtk::QUADRATIC_HEXAHEDRON,
            vtk::QUADRATIC_WEDGE,
            20,
        ),
        (
            "lagrange2_41.msh",
            vtk::TRIQUADRATIC_HEXAHEDRON,
            vtk::BIQUADRATIC_QUADRATIC_WEDGE,
            27,
        ),
    ] {
        let m = read_mesh(&data(name)).unwrap();
        let kinds = m.cells.kind_counts();
        assert_eq!(kinds[0].kind.vtk_type(), hex, "{name}");
        assert_eq!(kinds[1].kind.vtk_type(), wedge, "{name}");
        assert_eq!(m.cells.get(0).unwrap().1.len(), nodes);
        // 8 hexahedra x 12 edges + 28 prisms x 9 edges.
        assert_eq!(check_node_order(&m, name), 8 * 12 + 28 * 9, "{name}");
        let mut m = m;
        scale(&mut m, 1.0 / 2.5);
        let mesh = Mesh::from_raw(m).unwrap();
        assert!((mesh.report().total_volume - 2.0).abs() < 1e-12, "{name}");
        assert_eq!(mesh.report().unused_points, 0, "{name}");
        assert_eq!(mesh.report().inconsistent_faces, 0, "{name}");
        mesh.sanity_check().unwrap();
        // The field is linear: the points added inside cells carry exact values.
        let fv = &mesh.field("f").unwrap().values;
        for (p, v) in mesh.points().iter().zip(fv) {
            assert!((v - 2.0 * f(&p.to_array()) / 2.5).abs() < 1e-9, "{name}");
        }
        check_render(&mesh, "f", 2.0, |p| 2.0 * f(p) / 2.5, name);
    }
    for name in ["pyramids.msh", "pyramids13.msh"] {
        let m = read_mesh(&data(name)).unwrap();
        if name == "pyramids13.msh" {
            assert_eq!(check_node_order(&m, name), 6 * 8);
        }
        let mesh = Mesh::from_raw(m).unwrap();
        assert!((mesh.report().total_volume - 1.0).abs() < 1e-12, "{name}");
        mesh.sanity_check().unwrap();
        // Boundary: each of the 6 faces is one pyramid base, 2 triangles (13-node
        // pyramids: 4 corner triangles and the 2 of the mid-edge quad).
        let per_face = if name == "pyramids.msh" { 2 } else { 6 };
        assert_eq!(mesh.adjacency().boundary.len(), 6 * per_face, "{name}");
        check_render(&mesh, "g", 1.0, g, name);
    }
}

#[test]
fn hexahedra_and_prisms_from_gmsh_render_like_their_volume() {
    let mut m = read_mesh(&data("mixed_41.msh")).unwrap();
    scale(&mut m, 1.0 / 2.5);
    let mesh = Mesh::from_raw(m).unwrap();
    check_render(&mesh, "f", 2.0, |p| 2.0 * f(p) / 2.5, "mixed_41");
}
