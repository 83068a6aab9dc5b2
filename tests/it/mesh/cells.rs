//! Meshes of other cells (hexahedra, voxels, wedges, pyramids, prisms, polyhedra, 10-node
//! tets, 20-node hexahedra, mixtures, lower-dimensional cells among them) render like the
//! same volume split into tets independently: with a linear field every valid split gives
//! the same image, so the brute-force oracle on a Kuhn split of the same grid is the
//! reference. The splits conform (no crack: every interior face is shared by exactly two
//! tets, the boundary has two triangles per boundary quad) and survive a `.vtu` round trip
//! of the general cell list.

use crate::common;

use common::{kuhn_grid_at, oracle_pixel, scene_json, test_tf};
use glam::{DMat3, DVec3};
use tetcast::io::{CellKind, Cells, RawField, RawMesh};
use tetcast::mesh::cells::vtk;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::Mesh;

/// An affine map of the unit box: faces stay planar, so any split of a hexahedron is the
/// same volume.
fn affine(p: DVec3) -> DVec3 {
    let m = DMat3::from_cols(
        DVec3::new(1.1, 0.15, -0.05),
        DVec3::new(-0.1, 0.9, 0.2),
        DVec3::new(0.05, -0.2, 1.0),
    );
    m * p + DVec3::new(-0.5, -0.4, -0.45)
}

const N: usize = 3;

/// Grid point (i, j, k) of the N³-cube grid, with ids scrambled so that the smallest-id
/// corner of a cell is anywhere.
fn vid(i: usize, j: usize, k: usize) -> u32 {
    let lin = (i + (N + 1) * (j + (N + 1) * k)) as u32;
    let n = ((N + 1) * (N + 1) * (N + 1)) as u32;
    (lin * 37 + 11) % n // 37 is coprime with 64
}

fn points() -> Vec<[f64; 3]> {
    let n = (N + 1) * (N + 1) * (N + 1);
    let mut p = vec![[0.0; 3]; n];
    for k in 0..=N {
        for j in 0..=N {
            for i in 0..=N {
                let x = DVec3::new(i as f64, j as f64, k as f64) / N as f64;
                p[vid(i, j, k) as usize] = affine(x).to_array();
            }
        }
    }
    p
}

fn lin(p: &[f64; 3]) -> f64 {
    1.2 + 1.5 * p[0] - 1.0 * p[1] + 0.8 * p[2]
}

/// The 8 corners of cube (i, j, k) in VTK hexahedron order.
fn hex(i: usize, j: usize, k: usize) -> [u32; 8] {
    [
        vid(i, j, k),
        vid(i + 1, j, k),
        vid(i + 1, j + 1, k),
        vid(i, j + 1, k),
        vid(i, j, k + 1),
        vid(i + 1, j, k + 1),
        vid(i + 1, j + 1, k + 1),
        vid(i, j + 1, k + 1),
    ]
}

/// The cells of cube (i, j, k) for a given style.
fn cube_cells(
    style: &str,
    i: usize,
    j: usize,
    k: usize,
    cells: &mut Cells,
    extra: &mut Vec<[f64; 3]>,
    base: u32,
) {
    let h = hex(i, j, k);
    match style {
        "hex" => cells.push(CellKind::Vtk(vtk::HEXAHEDRON), &h),
        "voxel" => cells.push(
            CellKind::Vtk(vtk::VOXEL),
            &[h[0], h[1], h[3], h[2], h[4], h[5], h[7], h[6]],
        ),
        "wedge" => {
            // Two wedges split along the diagonal plane through edges 0-4 and 2-6.
            cells.push(
                CellKind::Vtk(vtk::WEDGE),
                &[h[0], h[1], h[2], h[4], h[5], h[6]],
            );
            cells.push(
                CellKind::Vtk(vtk::WEDGE),
                &[h[0], h[2], h[3], h[4], h[6], h[7]],
            );
        }
        "pyramid" => {
            // Six pyramids from the cube's centre to its faces.
            let c = base + extra.len() as u32;
            let pts = points();
            let mut m = [0.0; 3];
            for v in h {
                for a in 0..3 {
                    m[a] += pts[v as usize][a] / 8.0;
                }
            }
            extra.push(m);
            for f in [
                [0, 3, 2, 1],
                [4, 5, 6, 7],
                [0, 1, 5, 4],
                [1, 2, 6, 5],
                [2, 3, 7, 6],
                [3, 0, 4, 7],
            ] {
                cells.push(
                    CellKind::Vtk(vtk::PYRAMID),
                    &[h[f[0]], h[f[1]], h[f[2]], h[f[3]], c],
                );
            }
        }
        "polyhedron" => {
            let faces: [[usize; 4]; 6] = [
                [0, 4, 7, 3],
                [1, 2, 6, 5],
                [0, 1, 5, 4],
                [3, 7, 6, 2],
                [0, 3, 2, 1],
                [4, 5, 6, 7],
            ];
            let mut s = vec![6u32];
            for f in faces {
                s.push(4);
                s.extend(f.iter().map(|&l| h[l]));
            }
            cells.push(CellKind::Vtk(vtk::POLYHEDRON), &s);
        }
        "mixed" => {
            // Cells that present whole quads on the cube's faces (a wedge pair cuts the top
            // and bottom faces into triangles, which a hexahedron beside it would not match:
            // such a mesh is not conforming, whatever the split).
            let styles = ["hex", "pyramid", "voxel", "polyhedron"];
            let pick = styles[(i + 2 * j + 3 * k) % styles.len()];
            cube_cells(pick, i, j, k, cells, extra, base);
        }
        _ => unreachable!(),
    }
}

fn raw_of(style: &str) -> RawMesh {
    let mut points = points();
    let base = points.len() as u32;
    let mut extra = Vec::new();
    let mut cells = Cells::default();
    for k in 0..N {
        for j in 0..N {
            for i in 0..N {
                cube_cells(style, i, j, k, &mut cells, &mut extra, base);
            }
        }
    }
    points.extend(extra);
    let f: Vec<f64> = points.iter().map(lin).collect();
    let cellid: Vec<f64> = (0..cells.len()).map(|c| c as f64).collect();
    RawMesh {
        point_fields: vec![RawField {
            name: "f".into(),
            components: 1,
            values: f,
        }],
        cell_fields: vec![RawField {
            name: "cellid".into(),
            components: 1,
            values: cellid,
        }],
        points,
        cells,
        ..RawMesh::default()
    }
}

/// The same volume as an independent Kuhn split (6 tets per cube), for the oracle.
fn kuhn() -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    kuhn_grid_at(
        (N, N, N),
        |i, j, k| affine(DVec3::new(i as f64, j as f64, k as f64) / N as f64).to_array(),
        |_, _, _| true,
    )
}

fn cameras() -> Vec<String> {
    vec![
        r#"{"projection":"perspective","eye":[2.1,-1.7,1.4],"target":[0.05,0.02,0.0],"up":[0,0,1],"fov_y_deg":38}"#.into(),
        r#"{"projection":"orthographic","eye":[0.0,-2.5,0.3],"target":[0.0,0.0,0.0],"up":[0,0,1],"height":2.2}"#.into(),
        // Inside the volume.
        r#"{"projection":"perspective","eye":[0.05,0.0,0.02],"target":[1,0.3,0.2],"up":[0,0,1],"fov_y_deg":80}"#.into(),
    ]
}

fn check_against_oracle(style: &str) {
    let raw = raw_of(style);
    let n_cells = raw.cells.len();
    let mesh = Mesh::from_raw(raw.clone()).unwrap();
    mesh.sanity_check()
        .unwrap_or_else(|e| panic!("{style}: {e}"));
    assert_eq!(mesh.report().inconsistent_faces, 0, "{style}");
    // Conforming: the boundary is two triangles per boundary quad of the box.
    assert_eq!(
        mesh.adjacency().boundary.len(),
        2 * 6 * N * N,
        "{style}: boundary faces"
    );
    assert_eq!(mesh.num_components(), 1, "{style}");
    // Each tet knows its input cell, and the cell field follows it.
    let cid = mesh.field("cellid").unwrap();
    for t in 0..mesh.num_tets() as u32 {
        assert_eq!(cid.values[t as usize], mesh.input_cell(t) as f64, "{style}");
        assert!((mesh.input_cell(t) as usize) < n_cells);
    }
    let (kp, kt) = kuhn();
    let ks: Vec<f64> = kp.iter().map(lin).collect();
    let tf = test_tf();
    for cam in cameras() {
        let scene = Scene::from_json_str(&scene_json(14, 11, &cam, "f", &tf, "")).unwrap();
        let out = render(&mesh, &scene, &RenderOptions::default()).unwrap();
        assert_eq!(out.stats.lost_rays, 0, "{style}");
        let worst = common::max_oracle_diff(&out.image, &scene, &kp, &kt, &ks, &tf);
        assert!(worst < 1e-3, "{style} {cam}: max difference {worst}");
    }
    // The general cell list survives a .vtu round trip (every encoding of the cells).
    let bytes = tetcast::io::vtu::to_vtu_bytes(
        &raw,
        tetcast::io::vtu::VtuEncoding::AppendedRaw { zlib: true },
    );
    let back = tetcast::io::vtu::parse_vtu(&bytes, "x.vtu".as_ref()).unwrap();
    assert_eq!(back.cells, raw.cells, "{style}: .vtu round trip");
    let vtk_bytes = tetcast::io::vtk_legacy::to_vtk_bytes(&raw, true);
    if style != "polyhedron" && style != "mixed" {
        let back = tetcast::io::vtk_legacy::parse_vtk(&vtk_bytes, "x.vtk".as_ref()).unwrap();
        assert_eq!(back.cells, raw.cells, "{style}: .vtk round trip");
    }
}

#[test]
fn hexahedra_render_like_their_volume() {
    check_against_oracle("hex");
}

#[test]
fn voxels_render_like_their_volume() {
    check_against_oracle("voxel");
}

#[test]
fn wedges_render_like_their_volume() {
    check_against_oracle("wedge");
}

#[test]
fn pyramids_render_like_their_volume() {
    check_against_oracle("pyramid");
}

#[test]
fn polyhedra_render_like_their_volume() {
    check_against_oracle("polyhedron");
}

#[test]
fn a_mixture_of_cells_conforms_and_renders_like_its_volume() {
    check_against_oracle("mixed");
}

/// Kuhn tets with their mid-edge nodes (VTK order 4: 0-1, 5: 1-2, 6: 2-0, 7: 0-3, 8: 1-3,
/// 9: 2-3), shared between neighbours.
#[test]
fn ten_node_tets_use_their_mid_edge_nodes() {
    let (mut p, tets) = kuhn();
    let mut mids = std::collections::HashMap::new();
    let mut cells = Cells::default();
    for t in &tets {
        let mut ids = t.to_vec();
        for (a, b) in [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)] {
            let key = (t[a].min(t[b]), t[a].max(t[b]));
            let id = *mids.entry(key).or_insert_with(|| {
                let (x, y) = (p[t[a] as usize], p[t[b] as usize]);
                p.push([
                    0.5 * (x[0] + y[0]),
                    0.5 * (x[1] + y[1]),
                    0.5 * (x[2] + y[2]),
                ]);
                p.len() as u32 - 1
            });
            ids.push(id);
        }
        cells.push(CellKind::Vtk(vtk::QUADRATIC_TETRA), &ids);
    }
    let f: Vec<f64> = p.iter().map(lin).collect();
    let raw = RawMesh {
        point_fields: vec![RawField {
            name: "f".into(),
            components: 1,
            values: f,
        }],
        points: p,
        cells,
        ..RawMesh::default()
    };
    let mesh = Mesh::from_raw(raw).unwrap();
    assert_eq!(mesh.num_tets(), 8 * tets.len());
    assert_eq!(mesh.adjacency().boundary.len(), 4 * 2 * 6 * N * N);
    mesh.sanity_check().unwrap();
    let (kp, kt) = kuhn();
    let ks: Vec<f64> = kp.iter().map(lin).collect();
    let tf = test_tf();
    let cam = &cameras()[0];
    let scene = Scene::from_json_str(&scene_json(12, 10, cam, "f", &tf, "")).unwrap();
    let out = render(&mesh, &scene, &RenderOptions::default()).unwrap();
    for r in 0..10 {
        for c in 0..12 {
            let want = oracle_pixel(
                &kp,
                &kt,
                Some(&ks),
                None,
                &scene.camera.ray(r, c),
                &tf,
                2e-4,
            );
            let got = out.image.get(r, c);
            for k in 0..4 {
                assert!(
                    (got[k] as f64 - want[k]).abs() < 1e-3,
                    "({r},{c}): {got:?} vs {want:?}"
                );
            }
        }
    }
}

#[test]
fn twenty_node_hexahedra_add_a_point_per_cell() {
    let mut raw = raw_of("hex");
    let mut mids = std::collections::HashMap::new();
    let hexes: Vec<Vec<u32>> = raw.cells.iter().map(|(_, ids)| ids.to_vec()).collect();
    let mut cells = Cells::default();
    let (_, edges) = common::vtk_nodes::mid_edges(tetcast::mesh::cells::vtk::QUADRATIC_HEXAHEDRON);
    for h in &hexes {
        let mut ids = h.clone();
        for &(a, b) in edges {
            let key = (h[a].min(h[b]), h[a].max(h[b]));
            let p = &mut raw.points;
            let id = *mids.entry(key).or_insert_with(|| {
                let (x, y) = (p[h[a] as usize], p[h[b] as usize]);
                p.push([
                    0.5 * (x[0] + y[0]),
                    0.5 * (x[1] + y[1]),
                    0.5 * (x[2] + y[2]),
                ]);
                p.len() as u32 - 1
            });
            ids.push(id);
        }
        cells.push(CellKind::Vtk(vtk::QUADRATIC_HEXAHEDRON), &ids);
    }
    raw.cells = cells;
    raw.point_fields[0].values = raw.points.iter().map(lin).collect();
    let n_points = raw.points.len();
    let mesh = Mesh::from_raw(raw).unwrap();
    // One new point per cell, at the centre, with the (linear) field's value there.
    assert_eq!(mesh.points().len(), n_points + N * N * N);
    let f = &mesh.field("f").unwrap().values;
    for (x, v) in mesh.points().iter().zip(f).skip(n_points) {
        assert!((v - lin(&x.to_array())).abs() < 1e-12);
    }
    assert_eq!(mesh.num_tets(), 36 * N * N * N);
    mesh.sanity_check().unwrap();
    assert_eq!(mesh.report().inconsistent_faces, 0);
}

#[test]
fn lower_dimensional_cells_are_skipped_with_their_cell_data() {
    // Tets of a Kuhn grid with the boundary triangles and a few lines and points among them,
    // as Gmsh and meshio write them.
    let (p, tets) = kuhn();
    let mut types = Vec::new();
    let mut ends = Vec::new();
    let mut conn: Vec<i64> = Vec::new();
    let mut cell_values = Vec::new();
    for (i, t) in tets.iter().enumerate() {
        if i % 5 == 0 {
            types.push(5i64); // triangle
            conn.extend([t[0], t[1], t[2]].map(i64::from));
            ends.push(conn.len() as i64);
            cell_values.push(-1.0);
        }
        if i % 11 == 0 {
            types.push(3); // line
            conn.extend([t[0], t[1]].map(i64::from));
            ends.push(conn.len() as i64);
            cell_values.push(-2.0);
            types.push(1); // vertex
            conn.push(i64::from(t[3]));
            ends.push(conn.len() as i64);
            cell_values.push(-3.0);
        }
        types.push(10);
        conn.extend(t.map(i64::from));
        ends.push(conn.len() as i64);
        cell_values.push(i as f64);
    }
    let n = types.len();
    let join = |v: &[i64]| {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    };
    let pts: Vec<String> = p
        .iter()
        .map(|q| format!("{} {} {}", q[0], q[1], q[2]))
        .collect();
    let cv: Vec<String> = cell_values.iter().map(|v| v.to_string()).collect();
    let xml = format!(
        r#"<?xml version="1.0"?><VTKFile type="UnstructuredGrid"><UnstructuredGrid><Piece NumberOfPoints="{}" NumberOfCells="{n}">
<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">{}</DataArray></Points>
<Cells><DataArray type="Int64" Name="connectivity" format="ascii">{}</DataArray>
<DataArray type="Int64" Name="offsets" format="ascii">{}</DataArray>
<DataArray type="UInt8" Name="types" format="ascii">{}</DataArray></Cells>
<CellData><DataArray type="Float64" Name="c" format="ascii">{}</DataArray></CellData>
</Piece></UnstructuredGrid></VTKFile>"#,
        p.len(),
        pts.join(" "),
        join(&conn),
        join(&ends),
        join(&types),
        cv.join(" ")
    );
    let raw = tetcast::io::vtu::parse_vtu(xml.as_bytes(), "x.vtu".as_ref()).unwrap();
    assert_eq!(raw.cells.len(), tets.len());
    assert_eq!(raw.cells.tets().unwrap(), &tets[..]);
    let skipped = raw.skipped;
    assert_eq!(skipped.surfaces, tets.len().div_ceil(5));
    assert_eq!(skipped.lines, tets.len().div_ceil(11));
    assert_eq!(skipped.points, tets.len().div_ceil(11));
    assert!(skipped.describe().unwrap().contains("surface cells"));
    let want: Vec<f64> = (0..tets.len()).map(|i| i as f64).collect();
    assert_eq!(
        raw.cell_fields[0].values, want,
        "cell data of skipped cells dropped"
    );
}
