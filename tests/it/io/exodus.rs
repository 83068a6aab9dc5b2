//! The Exodus II reader on files written here with the `netcdf3` crate (tests/common/exodus.rs):
//! the exact mesh of a model with a tet block, a skipped quad block and a hex block, two
//! time steps, nodal, element (with a hole in the truth table) and global variables; the
//! other layouts (one `coord`, one `vals_nod_var`, `float`, 64-bit offsets, no truth table);
//! names; the node order of every quadratic cell checked against its mid-edge nodes; a
//! rendering against the oracle; and the errors (missing coordinates, bad node ids, unknown
//! element types, time steps out of range, netCDF-4/HDF5 and CDF-5 files, broken headers,
//! huge claims, truncations, random mutations: never a panic).
//!
//! The error catalogue through the real binary, Exodus II files (written in the test by
//! tests/common/exodus.rs): truncated data and headers, missing coordinates, node ids out of
//! range, unknown or mismatched element types, netCDF-4/HDF5 and CDF-5 files, files that are
//! not netCDF, huge claims, and a hole in the truth table
//! (NaN values: `info` reports them, `render` of that field fails). Every case goes through
//! `tetcast info` and `tetcast render`: exit code 2, exactly one line on stderr starting with
//! `tetcast: error:`, naming the file and the place (variable or byte offset) and saying what
//! was expected; "panicked" nowhere; a failed render leaves no output file. A good file
//! renders.

use std::path::Path;

use crate::common;
use common::bin::{expect_ok, run, Scratch};
use common::catalogue::*;
use common::exodus::*;
use common::readers::*;
use common::{kuhn_grid_at, scene_json, test_tf};
use glam::{DMat3, DVec3};
use tetcast::io::exodus::{parse_exodus, read_exodus, BLOCK_FIELD};
use tetcast::io::{read_mesh, read_mesh_with, CellKind, RawMesh, ReadOptions, StepInfo};
use tetcast::mesh::cells::vtk;
use tetcast::Location;

const P: &str = "m.exo";

fn pe(b: &[u8]) -> tetcast::Result<RawMesh> {
    parse_exodus(b, Path::new(P), &ReadOptions::default())
}

fn pe_step(b: &[u8], step: usize) -> tetcast::Result<RawMesh> {
    parse_exodus(
        b,
        Path::new(P),
        &ReadOptions {
            time_step: Some(step),
        },
    )
}

fn field<'a>(fields: &'a [tetcast::io::RawField], name: &str) -> &'a [f64] {
    &fields
        .iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no field {name}"))
        .values
}

/// Values compared bit for bit (NaN included).
fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn the_sample_model_reads_exactly() {
    let ex = sample();
    let raw = pe(&ex.bytes()).unwrap();
    assert_eq!(raw.points, ex.coords);
    let cells: Vec<(CellKind, Vec<u32>)> = raw.cells.iter().map(|(k, i)| (k, i.to_vec())).collect();
    assert_eq!(
        cells,
        vec![
            (CellKind::Tetra, vec![4, 5, 6, 8]),
            (CellKind::Tetra, vec![4, 6, 7, 8]),
            (CellKind::Vtk(vtk::HEXAHEDRON), (0..8).collect()),
        ]
    );
    assert_eq!(raw.skipped.surfaces, 1);
    assert_eq!(raw.skipped.total(), 1);
    assert_eq!(
        raw.time_step,
        Some(StepInfo {
            index: 1,
            times: vec![0.0, 0.5]
        })
    );
    assert_eq!(raw.point_fields.len(), 1);
    assert_eq!(raw.point_fields[0].name, "temp");
    assert_eq!(raw.point_fields[0].components, 1);
    let want: Vec<f64> = (0..9).map(|i| temp(1, i)).collect();
    assert_eq!(raw.point_fields[0].values, want);
    let names: Vec<&str> = raw.cell_fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, [BLOCK_FIELD, "stress", "pressure"]);
    assert!(raw.cell_fields.iter().all(|f| f.components == 1));
    assert_eq!(field(&raw.cell_fields, BLOCK_FIELD), [10.0, 10.0, 30.0]);
    assert_eq!(field(&raw.cell_fields, "stress"), [11.0, 12.0, 13.0]);
    assert_eq!(
        bits(field(&raw.cell_fields, "pressure")),
        bits(&[-11.0, -12.0, f64::NAN])
    );
    // The mesh builds: 2 tets and the hex's 6 (the hole in "pressure" is reported, not fatal).
    let mesh = tetcast::Mesh::from_raw(raw).unwrap();
    assert_eq!(mesh.num_tets(), 8);
    assert_eq!(mesh.report().inconsistent_faces, 0);
    mesh.sanity_check().unwrap();
}

#[test]
fn a_time_step_is_picked_and_one_out_of_range_is_an_error() {
    let b = sample().bytes();
    let raw = pe_step(&b, 0).unwrap();
    assert_eq!(raw.time_step.as_ref().map(|s| s.index), Some(0));
    let want: Vec<f64> = (0..9).map(|i| temp(0, i)).collect();
    assert_eq!(raw.point_fields[0].values, want);
    assert_eq!(field(&raw.cell_fields, "stress"), [1.0, 2.0, 3.0]);
    assert_eq!(
        bits(field(&raw.cell_fields, "pressure")),
        bits(&[-1.0, -2.0, f64::NAN])
    );
    let (loc, m) = parse_err(pe_step(&b, 2));
    assert_eq!(loc, Location::None);
    assert_eq!(m, "m.exo: time step 2 asked for, but the file has 2 (0..1)");
    // Through the dispatch, from a file.
    let s = Scratch::new("exodus-step");
    let path = s.path("model.EXO");
    std::fs::write(&path, &b).unwrap();
    let opts = ReadOptions { time_step: Some(0) };
    assert_same(
        &read_mesh_with(&path, &opts).unwrap(),
        &pe_step(&b, 0).unwrap(),
    );
    let m = msg(read_mesh_with(&path, &ReadOptions { time_step: Some(7) }));
    assert_contains(
        &m,
        &["model.EXO", "time step 7 asked for, but the file has 2"],
    );
}

#[test]
fn other_layouts_read_the_same() {
    let base = pe(&sample().bytes()).unwrap();
    let mut variants = Vec::new();
    let mut e = sample();
    e.combined_coords = true;
    variants.push(("coord", e));
    let mut e = sample();
    e.combined_nodal = true;
    variants.push(("vals_nod_var", e));
    let mut e = sample();
    e.single = true; // every value of the model is exact in f32
    variants.push(("float", e));
    let mut e = sample();
    e.version = netcdf3::Version::Offset64Bit;
    variants.push(("64-bit offset", e));
    let mut e = sample();
    e.truth_table = false;
    variants.push(("no truth table", e));
    let mut e = sample();
    e.globals.clear();
    variants.push(("no globals", e));
    for (what, e) in variants {
        let raw = pe(&e.bytes()).unwrap_or_else(|err| panic!("{what}: {err}"));
        assert_same(&raw, &base);
        assert_eq!(raw.skipped, base.skipped, "{what}");
        assert_eq!(raw.time_step, base.time_step, "{what}");
    }
    // From a file through the dispatch (.e and .ex2 too).
    let s = Scratch::new("exodus-layouts");
    for name in ["a.e", "b.ex2", "c.exo"] {
        let p = s.path(name);
        std::fs::write(&p, sample().bytes()).unwrap();
        assert_same(&read_mesh(&p).unwrap(), &base);
        assert_same(&read_exodus(&p, &ReadOptions::default()).unwrap(), &base);
    }
}

#[test]
fn without_time_steps_and_variables_the_block_id_is_the_only_field() {
    let mut e = sample();
    e.times.clear();
    e.nodal.clear();
    e.elem.clear();
    e.globals.clear();
    let b = e.bytes();
    let raw = pe(&b).unwrap();
    assert_eq!(raw.time_step, None);
    assert!(raw.point_fields.is_empty());
    assert_eq!(raw.cell_fields.len(), 1);
    assert_eq!(field(&raw.cell_fields, BLOCK_FIELD), [10.0, 10.0, 30.0]);
    let m = msg(pe_step(&b, 0));
    assert_eq!(
        m,
        "m.exo: time step 0 asked for, but the file has no time steps"
    );
    // Variables declared, but no step written: nothing to read.
    let mut e = sample();
    e.times.clear();
    for v in &mut e.nodal {
        v.1.clear();
    }
    for v in &mut e.elem {
        for b in v.per_block.iter_mut().flatten() {
            b.clear();
        }
    }
    e.globals.clear();
    let raw = pe(&e.bytes()).unwrap();
    assert_eq!(raw.time_step, None);
    assert!(raw.point_fields.is_empty());
    assert_eq!(raw.cell_fields.len(), 1);
    // Without eb_prop1, blocks are numbered 1, 2, 3.
    let mut nc = sample().to_nc();
    nc.remove_var("eb_prop1");
    let raw = pe(&nc.to_bytes()).unwrap();
    assert_eq!(field(&raw.cell_fields, BLOCK_FIELD), [1.0, 1.0, 3.0]);
}

#[test]
fn names_stop_at_the_first_nul_and_lose_trailing_blanks() {
    let mut nc = sample().to_nc();
    let mut names = b"temp  \0garbage".to_vec();
    names.resize(33, b'x');
    nc.var_mut("name_nod_var").data = Data::Chars(names);
    let mut names = name_array(&["", "p"], 33);
    names[34] = b' ';
    nc.var_mut("name_elem_var").data = Data::Chars(names);
    let raw = pe(&nc.to_bytes()).unwrap();
    assert_eq!(raw.point_fields[0].name, "temp");
    let names: Vec<&str> = raw.cell_fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, [BLOCK_FIELD, "element_1", "p"]);
    // Without name arrays.
    let mut nc = sample().to_nc();
    nc.remove_var("name_nod_var");
    nc.remove_var("name_elem_var");
    let raw = pe(&nc.to_bytes()).unwrap();
    assert_eq!(raw.point_fields[0].name, "nodal_1");
    let names: Vec<&str> = raw.cell_fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, [BLOCK_FIELD, "element_1", "element_2"]);
}

#[test]
fn an_element_variable_on_no_volume_block_is_left_out() {
    let mut e = sample();
    e.elem[1].per_block = vec![None, Some(vec![vec![1.0], vec![2.0]]), None];
    let raw = pe(&e.bytes()).unwrap();
    let names: Vec<&str> = raw.cell_fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, [BLOCK_FIELD, "stress"]);
}

#[test]
fn vector_nodal_variables_as_meshio_writes_them() {
    // meshio writes a point-data array of shape (n, 3) as vals_nod_var{k} (time_step,
    // dim_nod_var{k}0, dim_nod_var{k}1).
    let mut nc = sample().to_nc();
    nc.dim("dim_nod_var00", 9);
    nc.dim("dim_nod_var01", 3);
    let v: Vec<f64> = (0..27).map(f64::from).collect();
    let mut two = v.clone();
    two.extend(v.iter().map(|x| x + 0.5));
    *nc.var_mut("vals_nod_var1") = NcVar {
        name: "vals_nod_var1".into(),
        dims: vec![
            "time_step".into(),
            "dim_nod_var00".into(),
            "dim_nod_var01".into(),
        ],
        data: Data::F64(two),
        attrs: vec![],
    };
    let raw = pe(&nc.to_bytes()).unwrap();
    assert_eq!(raw.point_fields[0].components, 3);
    let want: Vec<f64> = v.iter().map(|x| x + 0.5).collect();
    assert_eq!(raw.point_fields[0].values, want);
}

// ------------------------------------------------------------------ quadratic node orders

/// Exodus nodes of a quadratic cell (1-based), from the Exodus II manual: mid-edge nodes
/// and, for HEX27, face and centre nodes, each the mean of these corner nodes.
fn exodus_means(elem_type: &str) -> (usize, Vec<(usize, Vec<usize>)>) {
    let edges = |e: &[(usize, usize)], first: usize| -> Vec<(usize, Vec<usize>)> {
        e.iter()
            .enumerate()
            .map(|(i, &(a, b))| (first + i, vec![a, b]))
            .collect()
    };
    match elem_type {
        "TETRA10" => (
            4,
            edges(&[(1, 2), (2, 3), (3, 1), (1, 4), (2, 4), (3, 4)], 5),
        ),
        "PYRAMID13" => (
            5,
            edges(
                &[
                    (1, 2),
                    (2, 3),
                    (3, 4),
                    (4, 1),
                    (1, 5),
                    (2, 5),
                    (3, 5),
                    (4, 5),
                ],
                6,
            ),
        ),
        "WEDGE15" => (
            6,
            edges(
                &[
                    (1, 2),
                    (2, 3),
                    (3, 1),
                    (1, 4),
                    (2, 5),
                    (3, 6),
                    (4, 5),
                    (5, 6),
                    (6, 4),
                ],
                7,
            ),
        ),
        "HEX20" | "HEX27" => {
            let mut m = edges(
                &[
                    (1, 2),
                    (2, 3),
                    (3, 4),
                    (4, 1),
                    (1, 5),
                    (2, 6),
                    (3, 7),
                    (4, 8),
                    (5, 6),
                    (6, 7),
                    (7, 8),
                    (8, 5),
                ],
                9,
            );
            if elem_type == "HEX27" {
                m.push((21, (1..=8).collect()));
                for (i, f) in [
                    [1, 2, 3, 4],
                    [5, 6, 7, 8],
                    [1, 4, 8, 5],
                    [2, 3, 7, 6],
                    [1, 2, 6, 5],
                    [3, 4, 8, 7],
                ]
                .iter()
                .enumerate()
                {
                    m.push((22 + i, f.to_vec()));
                }
            }
            (8, m)
        }
        _ => unreachable!(),
    }
}

/// The same relations in VTK's numbering (0-based), from the VTK cell documentation.
fn vtk_means(t: u8) -> Vec<(usize, Vec<usize>)> {
    let (nc, e) = common::vtk_nodes::mid_edges(t);
    let edges: Vec<(usize, Vec<usize>)> = e
        .iter()
        .enumerate()
        .map(|(i, &(a, b))| (nc + i, vec![a, b]))
        .collect();
    match t {
        vtk::QUADRATIC_TETRA
        | vtk::QUADRATIC_PYRAMID
        | vtk::QUADRATIC_WEDGE
        | vtk::QUADRATIC_HEXAHEDRON => edges,
        vtk::TRIQUADRATIC_HEXAHEDRON => {
            let mut m = edges;
            for (i, f) in [
                [0, 3, 7, 4],
                [1, 2, 6, 5],
                [0, 1, 5, 4],
                [3, 2, 6, 7],
                [0, 1, 2, 3],
                [4, 5, 6, 7],
            ]
            .iter()
            .enumerate()
            {
                m.push((20 + i, f.to_vec()));
            }
            m.push((26, (0..8).collect()));
            m
        }
        _ => unreachable!(),
    }
}

fn mean(p: &[[f64; 3]], ids: impl Iterator<Item = usize>) -> [f64; 3] {
    let mut s = [0.0; 3];
    let mut n = 0.0;
    for i in ids {
        for k in 0..3 {
            s[k] += p[i][k];
        }
        n += 1.0;
    }
    s.map(|x| x / n)
}

#[test]
fn quadratic_cells_come_out_in_vtk_node_order() {
    // Corners in general position (no two edges share a midpoint), of each shape.
    let corners = |n: usize| -> Vec<[f64; 3]> {
        let base: Vec<[f64; 3]> = match n {
            4 => vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]],
            5 => vec![
                [0., 0., 0.],
                [1., 0., 0.],
                [1., 1., 0.],
                [0., 1., 0.],
                [0.5, 0.5, 1.],
            ],
            6 => vec![
                [0., 0., 0.],
                [1., 0., 0.],
                [0., 1., 0.],
                [0., 0., 1.],
                [1., 0., 1.],
                [0., 1., 1.],
            ],
            _ => (0..8)
                .map(|i| {
                    let (x, y) = [(0., 0.), (1., 0.), (1., 1.), (0., 1.)][i % 4];
                    [x, y, (i / 4) as f64]
                })
                .collect(),
        };
        base.iter()
            .enumerate()
            .map(|(i, p)| {
                let w = i as f64;
                [
                    p[0] + 0.013 * w * w,
                    p[1] - 0.007 * w,
                    p[2] + 0.011 * (w * 1.7).sin(),
                ]
            })
            .collect()
    };
    for (et, t, n) in [
        ("TETRA10", vtk::QUADRATIC_TETRA, 10),
        ("PYRAMID13", vtk::QUADRATIC_PYRAMID, 13),
        ("WEDGE15", vtk::QUADRATIC_WEDGE, 15),
        ("HEX20", vtk::QUADRATIC_HEXAHEDRON, 20),
        ("HEX27", vtk::TRIQUADRATIC_HEXAHEDRON, 27),
    ] {
        let (nc, rel) = exodus_means(et);
        let mut p = corners(nc);
        p.resize(n, [0.0; 3]);
        for (m, ids) in &rel {
            p[m - 1] = mean(&p, ids.iter().map(|i| i - 1));
        }
        // Nodes stored in reverse, so ids and positions differ.
        let coords: Vec<[f64; 3]> = p.iter().rev().copied().collect();
        let conn: Vec<i32> = (0..n).map(|i| (n - i) as i32).collect();
        let mut e = sample();
        e.coords = coords;
        e.blocks = vec![ExoBlock::new(et, 1, n, conn)];
        e.nodal.clear();
        e.elem.clear();
        let raw = pe(&e.bytes()).unwrap_or_else(|err| panic!("{et}: {err}"));
        let (kind, ids) = raw.cells.get(0).unwrap();
        assert_eq!(kind, CellKind::Vtk(t), "{et}");
        let q: Vec<[f64; 3]> = ids.iter().map(|&i| raw.points[i as usize]).collect();
        // The corners keep their order; every higher node is the mean VTK says.
        assert_eq!(&q[..nc], &p[..nc], "{et}");
        for (m, corner_ids) in vtk_means(t) {
            let want = mean(&q, corner_ids.iter().copied());
            let d = (0..3)
                .map(|k| (q[m][k] - want[k]).abs())
                .fold(0.0, f64::max);
            assert!(
                d < 1e-12,
                "{et}: VTK node {m} is off the mean of {corner_ids:?} by {d}"
            );
        }
    }
}

#[test]
fn files_written_by_vtk_read_in_vtk_node_order() {
    // tests/data/exodus/README.md says how they were made.
    let dir = common::bin::root().join("tests/data/exodus");
    for (file, kinds) in [
        (
            "ioss_a.exo",
            [(vtk::QUADRATIC_TETRA, 12), (vtk::QUADRATIC_PYRAMID, 6)],
        ),
        (
            "ioss_b.exo",
            [(vtk::QUADRATIC_WEDGE, 2), (vtk::TRIQUADRATIC_HEXAHEDRON, 1)],
        ),
        (
            "ioss_c.exo",
            [(vtk::QUADRATIC_HEXAHEDRON, 1), (vtk::HEXAHEDRON, 1)],
        ),
    ] {
        let raw = read_mesh(&dir.join(file)).unwrap_or_else(|e| panic!("{e}"));
        let counts: Vec<(u8, usize)> = raw
            .cells
            .kind_counts()
            .iter()
            .map(|k| (k.kind.vtk_type(), k.count))
            .collect();
        assert_eq!(counts, kinds, "{file}");
        for (kind, ids) in raw.cells.iter() {
            let t = kind.vtk_type();
            if t == vtk::HEXAHEDRON {
                continue;
            }
            let q: Vec<[f64; 3]> = ids.iter().map(|&i| raw.points[i as usize]).collect();
            for (m, corner_ids) in vtk_means(t) {
                let want = mean(&q, corner_ids.iter().copied());
                let d = (0..3)
                    .map(|k| (q[m][k] - want[k]).abs())
                    .fold(0.0, f64::max);
                assert!(
                    d < 1e-12,
                    "{file} type {t}: VTK node {m} is off the mean of {corner_ids:?} by {d}"
                );
            }
        }
        let f = field(&raw.point_fields, "f");
        for (p, v) in raw.points.iter().zip(f) {
            assert!(
                (1.0 + p[0] + 2.0 * p[1] + 3.0 * p[2] - v).abs() < 1e-12,
                "{file}"
            );
        }
        let (n0, n1) = (kinds[0].1, kinds[1].1);
        let want_g: Vec<f64> = (0..n0)
            .map(|i| i as f64)
            .chain((0..n1).map(|i| 10.0 + i as f64))
            .collect();
        assert_eq!(field(&raw.cell_fields, "g"), want_g, "{file}");
        let want_b: Vec<f64> = std::iter::repeat_n(1.0, n0)
            .chain(std::iter::repeat_n(2.0, n1))
            .collect();
        assert_eq!(field(&raw.cell_fields, BLOCK_FIELD), want_b, "{file}");
        assert_eq!(
            raw.time_step.as_ref().map(|s| s.times.len()),
            Some(1),
            "{file}"
        );
        let mesh = tetcast::Mesh::from_raw(raw).unwrap();
        mesh.sanity_check().unwrap();
        assert_eq!(mesh.report().inconsistent_faces, 0, "{file}");
    }
}

#[test]
fn a_file_of_surface_blocks_only_has_no_cells() {
    let mut e = sample();
    e.blocks.retain(|b| b.elem_type == "QUAD4");
    e.elem.clear();
    let raw = pe(&e.bytes()).unwrap();
    assert!(raw.cells.is_empty());
    assert_eq!(raw.skipped.surfaces, 1);
    assert_eq!(raw.cell_fields[0].values, Vec::<f64>::new());
    let e = tetcast::Mesh::from_raw(raw).unwrap_err().to_string();
    assert_contains(&e, &["no volume cells", "skipped 1 surface cell"]);
}

// ------------------------------------------------------------------ rendering

const N: usize = 2;

fn affine(p: DVec3) -> DVec3 {
    let m = DMat3::from_cols(
        DVec3::new(1.1, 0.15, -0.05),
        DVec3::new(-0.1, 0.9, 0.2),
        DVec3::new(0.05, -0.2, 1.0),
    );
    m * p + DVec3::new(-0.5, -0.4, -0.45)
}

fn lin(p: &[f64; 3]) -> f64 {
    1.2 + 1.5 * p[0] - 1.0 * p[1] + 0.8 * p[2]
}

/// An N³ grid of 20-node hexahedra (shared mid-edge nodes) in two blocks (one per half in
/// z), nodes numbered in a scrambled order, a QUAD4 block on the bottom face, the linear
/// field `lin` as nodal variable "f".
fn hex20_grid() -> Exodus {
    let mut pts: Vec<[f64; 3]> = Vec::new();
    let mut index = std::collections::HashMap::new();
    // Nodes keyed by doubled grid coordinates (mid-edge nodes at odd positions).
    let mut node = |k: [usize; 3], pts: &mut Vec<[f64; 3]>| -> i32 {
        *index.entry(k).or_insert_with(|| {
            let x = DVec3::new(k[0] as f64, k[1] as f64, k[2] as f64) / (2 * N) as f64;
            pts.push(affine(x).to_array());
            pts.len() as i32
        })
    };
    let corner = [
        [0, 0, 0],
        [1, 0, 0],
        [1, 1, 0],
        [0, 1, 0],
        [0, 0, 1],
        [1, 0, 1],
        [1, 1, 1],
        [0, 1, 1],
    ];
    let exo_edges = [
        (0, 1),
        (1, 2),
        (2, 3),
        (3, 0),
        (0, 4),
        (1, 5),
        (2, 6),
        (3, 7),
        (4, 5),
        (5, 6),
        (6, 7),
        (7, 4),
    ];
    let mut blocks = vec![
        ExoBlock::new("HEX20", 5, 20, vec![]),
        ExoBlock::new("HEX", 6, 20, vec![]),
    ];
    let mut quads = Vec::new();
    for k in 0..N {
        for j in 0..N {
            for i in 0..N {
                let c = |v: usize| {
                    [
                        2 * (i + corner[v][0]),
                        2 * (j + corner[v][1]),
                        2 * (k + corner[v][2]),
                    ]
                };
                let mut ids: Vec<i32> = (0..8).map(|v| node(c(v), &mut pts)).collect();
                for (a, b) in exo_edges {
                    let (x, y) = (c(a), c(b));
                    ids.push(node(
                        [(x[0] + y[0]) / 2, (x[1] + y[1]) / 2, (x[2] + y[2]) / 2],
                        &mut pts,
                    ));
                }
                if k == 0 {
                    quads.extend([ids[0], ids[3], ids[2], ids[1]]);
                }
                blocks[usize::from(k >= N / 2)].conn.extend(ids);
            }
        }
    }
    blocks.insert(1, ExoBlock::new("SHELL4", 7, 4, quads));
    // Scramble the node numbering: position p holds node perm[p].
    let n = pts.len();
    let perm: Vec<usize> = (0..n).map(|p| (p * 17 + 5) % n).collect();
    assert!(!n.is_multiple_of(17));
    let mut coords = vec![[0.0; 3]; n];
    let mut new_id = vec![0i32; n];
    for (p, &old) in perm.iter().enumerate() {
        coords[p] = pts[old];
        new_id[old] = p as i32 + 1;
    }
    for b in &mut blocks {
        for v in &mut b.conn {
            *v = new_id[*v as usize - 1];
        }
    }
    let f: Vec<f64> = coords.iter().map(lin).collect();
    let mut e = sample();
    e.coords = coords;
    e.blocks = blocks;
    e.times = vec![3.0];
    e.nodal = vec![("f".into(), vec![f])];
    e.elem.clear();
    e.globals.clear();
    e
}

#[test]
fn a_hex20_grid_renders_like_its_volume() {
    let raw = pe(&hex20_grid().bytes()).unwrap();
    assert_eq!(raw.cells.len(), N * N * N);
    assert_eq!(raw.skipped.surfaces, N * N);
    let blocks = field(&raw.cell_fields, BLOCK_FIELD).to_vec();
    assert_eq!(blocks, [5.0, 5.0, 5.0, 5.0, 6.0, 6.0, 6.0, 6.0]);
    let mesh = tetcast::Mesh::from_raw(raw).unwrap();
    mesh.sanity_check().unwrap();
    assert_eq!(mesh.report().inconsistent_faces, 0);
    assert_eq!(mesh.num_components(), 1);
    let (kp, kt) = kuhn_grid_at(
        (N, N, N),
        |i, j, k| affine(DVec3::new(i as f64, j as f64, k as f64) / N as f64).to_array(),
        |_, _, _| true,
    );
    let ks: Vec<f64> = kp.iter().map(lin).collect();
    let tf = test_tf();
    for cam in [
        r#"{"projection":"perspective","eye":[2.1,-1.7,1.4],"target":[0.05,0.02,0.0],"up":[0,0,1],"fov_y_deg":38}"#,
        r#"{"projection":"orthographic","eye":[0.0,-2.5,0.3],"target":[0.0,0.0,0.0],"up":[0,0,1],"height":2.2}"#,
    ] {
        let scene =
            tetcast::scene::Scene::from_json_str(&scene_json(14, 11, cam, "f", &tf, "")).unwrap();
        let out =
            tetcast::render::render(&mesh, &scene, &tetcast::render::RenderOptions::default())
                .unwrap();
        assert_eq!(out.stats.lost_rays, 0);
        let worst = common::max_oracle_diff(&out.image, &scene, &kp, &kt, &ks, &tf);
        assert!(worst < 1e-3, "{cam}: max difference {worst}");
    }
}

// ------------------------------------------------------------------ errors

fn err_of(nc: &Nc) -> (Location, String) {
    parse_err(pe(&nc.to_bytes()))
}

#[test]
fn missing_coordinates_are_named() {
    let mut nc = sample().to_nc();
    nc.remove_var("coordy");
    let (_, m) = err_of(&nc);
    assert_eq!(
        m,
        "m.exo: missing coordinates: no variable coordy (num_dim is 3)"
    );
    let mut nc = sample().to_nc();
    for v in ["coordx", "coordy", "coordz"] {
        nc.remove_var(v);
    }
    let (_, m) = err_of(&nc);
    assert_eq!(
        m,
        "m.exo: no coordinates: expected the variables coordx, coordy, coordz (or coord)"
    );
    // num_nodes missing: not an Exodus file.
    let mut nc = sample().to_nc();
    nc.dims.retain(|d| d.0 != "num_nodes");
    nc.vars.retain(|v| !v.dims.iter().any(|d| d == "num_nodes"));
    let (_, m) = err_of(&nc);
    assert_contains(&m, &["no nodes (the dimension num_nodes is missing)"]);
    // A 2-D file: z is 0.
    let mut e = sample();
    e.num_dim = 2;
    e.coords = e.coords.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let raw = pe(&e.bytes()).unwrap();
    assert!(raw.points.iter().all(|p| p[2] == 0.0));
}

#[test]
fn node_ids_outside_the_nodes_are_named() {
    for (bad, shown) in [(10, "10"), (0, "0"), (-3, "-3")] {
        let mut e = sample();
        e.blocks[2].conn[5] = bad;
        let (loc, m) = parse_err(pe(&e.bytes()));
        assert_eq!(loc, Location::Element("variable connect3".into()));
        assert_eq!(
            m,
            format!("m.exo: variable connect3: element 1 node 6 has id {shown}; node ids go from 1 to 9 (num_nodes)")
        );
    }
    // In a HEX20, the node is named in Exodus numbering.
    let mut e = hex20_grid();
    let c = &mut e.blocks[0].conn;
    c[20 + 13] = 100_000;
    let m = msg(pe(&e.bytes()));
    assert_contains(&m, &["variable connect1: element 2 node 14 has id 100000"]);
}

#[test]
fn element_types_that_are_not_volumes_we_know_are_errors() {
    for (et, parts) in [
        ("FOO", &["variable connect1: elem_type \"FOO\" is not an element type this reader knows; supported: TETRA"][..]),
        ("HEX8", &["elem_type \"HEX8\" does not match its 4 nodes per element"][..]),
        ("TETRA14", &["elem_type \"TETRA14\" does not match its 4 nodes"][..]),
        ("NFACED", &["\"NFACED\" (polyhedra) is not supported"][..]),
        ("TRI\n3", &["elem_type \"TRI\\n3\" is not"][..]),
    ] {
        let mut e = sample();
        e.blocks[0].elem_type = et.into();
        let m = msg(pe(&e.bytes()));
        assert_contains(&m, parts);
    }
    let mut e = sample();
    e.blocks[0] = ExoBlock::new("WEDGE", 10, 12, (1..=9).chain(1..=3).collect());
    e.elem.clear();
    let m = msg(pe(&e.bytes()));
    assert_contains(
        &m,
        &["elem_type \"WEDGE\" with 12 nodes per element is not supported"],
    );
    let mut nc = sample().to_nc();
    nc.var_mut("connect1").attrs.clear();
    assert_eq!(
        err_of(&nc).1,
        "m.exo: variable connect1: has no elem_type attribute"
    );
    // Lowercase, spaces and other spellings are fine.
    let mut e = sample();
    e.blocks[0].elem_type = " tet ".into();
    e.blocks[2].elem_type = "hexahedron".into();
    e.blocks[1].elem_type = "SHELL".into();
    assert_same(&pe(&e.bytes()).unwrap(), &pe(&sample().bytes()).unwrap());
}

#[test]
fn inconsistent_blocks_and_variables_are_named() {
    // A block with elements but no connectivity.
    let mut nc = sample().to_nc();
    nc.remove_var("connect2");
    assert_eq!(
        err_of(&nc).1,
        "m.exo: block 2 has 1 elements (num_el_in_blk2) but no variable connect2"
    );
    // A block number beyond num_el_blk.
    let mut nc = sample().to_nc();
    nc.var_mut("connect3").name = "connect4".into();
    let (loc, m) = err_of(&nc);
    assert_eq!(loc, Location::Element("variable connect4".into()));
    assert_contains(&m, &["is block 4, but num_el_blk is 3"]);
    // The truth table promises a variable that is not there.
    let mut nc = sample().to_nc();
    nc.remove_var("vals_elem_var2eb1");
    assert_eq!(
        err_of(&nc).1,
        "m.exo: elem_var_tab gives block 1 element variable 2 (\"pressure\"), but there is no variable vals_elem_var2eb1"
    );
    // A nodal variable without values.
    let mut nc = sample().to_nc();
    nc.remove_var("vals_nod_var1");
    assert_contains(
        &err_of(&nc).1,
        &["nodal variable 1 (\"temp\") has no values: no variable vals_nod_var1"],
    );
    // Coordinates as characters.
    let mut nc = sample().to_nc();
    nc.var_mut("coordz").data = Data::Chars(vec![b'a'; 9]);
    assert_eq!(
        err_of(&nc).1,
        "m.exo: variable coordz: holds characters; expected numbers"
    );
    // Connectivity as floats.
    let mut nc = sample().to_nc();
    nc.var_mut("connect1").data = Data::F64(vec![1.0; 8]);
    assert_eq!(
        err_of(&nc).1,
        "m.exo: variable connect1: holds floating-point values; expected integers"
    );
    // eb_prop1 of the wrong length.
    let mut nc = sample().to_nc();
    nc.dim("two", 2);
    *nc.var_mut("eb_prop1") = NcVar {
        name: "eb_prop1".into(),
        dims: vec!["two".into()],
        data: Data::I32(vec![1, 2]),
        attrs: vec![],
    };
    assert_eq!(
        err_of(&nc).1,
        "m.exo: variable eb_prop1: has 2 values; expected 3 (num_el_blk)"
    );
}

#[test]
fn netcdf4_cdf5_and_other_files_are_refused_with_a_hint() {
    let mut b = b"\x89HDF\r\n\x1a\n".to_vec();
    b.resize(600, 0);
    let m = msg(pe(&b));
    assert_eq!(
        m,
        "m.exo: this is a netCDF-4 (HDF5) file; only netCDF-3 (classic or 64-bit offset) Exodus II files are read: convert it with `nccopy -k classic m.exo out.exo`"
    );
    // After a 512-byte user block.
    let mut b = vec![0u8; 512];
    b.extend(b"\x89HDF\r\n\x1a\n");
    assert_contains(&msg(pe(&b)), &["netCDF-4 (HDF5)"]);
    let mut b = sample().bytes();
    b[3] = 5;
    assert_contains(
        &msg(pe(&b)),
        &["CDF-5 (64-bit data) netCDF", "nccopy -k classic"],
    );
    for junk in [&b""[..], b"CDF", b"$MeshFormat\n", b"CDF\x03\0\0\0\0"] {
        let (loc, m) = parse_err(pe(junk));
        assert_eq!(loc, Location::Byte(0), "{junk:?}");
        assert_contains(&m, &["m.exo: byte 0: "]);
    }
    let m = msg(pe(b"CDF\x03\0\0\0\0"));
    assert_contains(
        &m,
        &["not a netCDF-3 file (expected the signature CDF\\x01 or CDF\\x02)"],
    );
    let s = Scratch::new("exodus-dir");
    let d = s.dir("d.exo");
    // A directory is an I/O error (Python's IsADirectoryError), whatever its name ends in.
    match read_mesh(&d) {
        Err(e @ tetcast::Error::Io { .. }) => assert_contains(&e.to_string(), &["is a directory"]),
        other => panic!("expected an I/O error, got {other:?}"),
    }
}

#[test]
fn broken_headers_give_byte_offsets() {
    let good = sample().bytes();
    // The number of dimensions (byte 12) claims 2³¹ − 1.
    let mut b = good.clone();
    b[12..16].copy_from_slice(&0x7fff_ffffu32.to_be_bytes());
    let (loc, m) = parse_err(pe(&b));
    assert_eq!(loc, Location::Byte(12));
    assert_contains(
        &m,
        &["the number of dimensions is 2147483647, more than the"],
    );
    // A dimension's length made huge: its variables claim more than the file holds.
    let at = good.windows(9).position(|w| w == b"num_nodes").unwrap();
    let mut b = good.clone();
    b[at + 12..at + 16].copy_from_slice(&0x7fff_ffffu32.to_be_bytes());
    let m = msg(pe(&b));
    assert_contains(&m, &["variable \"", "claims more bytes than the file's"]);
    // A name that is not UTF-8.
    let mut b = good.clone();
    b[at] = 0xff;
    let (loc, m) = parse_err(pe(&b));
    assert_eq!(loc, Location::Byte(at as u64));
    assert_contains(&m, &["is not UTF-8"]);
    // A wrong list tag.
    let mut b = good.clone();
    b[11] = 0x0B;
    let (loc, m) = parse_err(pe(&b));
    assert_eq!(loc, Location::Byte(8));
    assert_contains(
        &m,
        &["expected the dimension list (tag 0xa, or zero when absent), found 0xb"],
    );
}

#[test]
fn truncated_files_always_fail_and_never_panic() {
    for e in [sample(), hex20_grid()] {
        let b = e.bytes();
        let errs = truncations(&b, b.len(), pe);
        assert!(errs > 0);
    }
    // Cut inside the offset of the last variable of the header.
    let b = sample().bytes();
    let last = b
        .windows(17)
        .position(|w| w == b"vals_elem_var2eb2")
        .unwrap();
    let (loc, m) = parse_err(pe(&b[..last + 50]));
    assert_eq!(loc, Location::Byte(last as u64 + 48), "{m}");
    assert_contains(
        &m,
        &["the file ends inside the netCDF header (reading a variable offset"],
    );
    let b = sample().bytes();
    let m = msg(pe(&b[..b.len() - 8]));
    assert_contains(
        &m,
        &["goes past the end of the file", "the file is truncated"],
    );
}

#[test]
fn absurd_sizes_fail_fast() {
    // A claimed unlimited record count far beyond the data.
    let mut b = sample().bytes();
    b[4..8].copy_from_slice(&0x7fff_fff0u32.to_be_bytes());
    let m = msg(pe(&b));
    assert_contains(&m, &["2147483632 records", "the file is truncated"]);
}

mod mutations {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(mutation_config())]
        #[test]
        fn the_exodus_reader_never_panics(which in 0usize..2, e in edits()) {
            let base = if which == 0 { sample().bytes() } else { hex20_grid().bytes() };
            let b = mutate(&base, &e);
            match pe(&b) {
                Ok(raw) => { let _ = tetcast::Mesh::from_raw(raw); }
                Err(err) => {
                    let m = err.to_string();
                    prop_assert!(!m.contains('\n') && !m.chars().any(char::is_control), "{m:?}");
                    prop_assert!(m.contains(P) || matches!(err, tetcast::Error::TooLarge(_)), "{m}");
                }
            }
        }
    }
}

/// Writes the fuzz seeds: `cargo test --release --test it -- --ignored write_fuzz_seeds`.
#[test]
#[ignore]
fn write_fuzz_seeds() {
    let dir = common::bin::root().join("fuzz/corpus/exodus");
    std::fs::create_dir_all(&dir).unwrap();
    let mut e = sample();
    e.version = netcdf3::Version::Offset64Bit;
    e.combined_coords = true;
    e.combined_nodal = true;
    let mut small = sample();
    small.times.clear();
    small.nodal.clear();
    small.elem.clear();
    small.globals.clear();
    for (name, b) in [
        ("seed-sample", sample().bytes()),
        ("seed-hex20-grid", hex20_grid().bytes()),
        ("seed-64bit-combined", e.bytes()),
        ("seed-no-steps", small.bytes()),
    ] {
        std::fs::write(dir.join(name), b).unwrap();
    }
}

// --------------------------------------------- the error catalogue through the real binary

/// The sample model without its quad block (`render` would warn about it on stderr) and
/// with an element variable "f" that the hex block lacks, so the tests' scene (field "f")
/// picks it.
fn with_f_hole() -> Vec<u8> {
    let mut e = sample();
    e.blocks.remove(1);
    e.elem = vec![ElemVar {
        name: "f".into(),
        per_block: vec![Some(vec![vec![1.0, 2.0], vec![3.0, 4.0]]), None],
    }];
    e.bytes()
}

#[test]
fn exodus_errors() {
    let good = sample().bytes();
    let last = good
        .windows(17)
        .position(|w| w == b"vals_elem_var2eb2")
        .unwrap();
    let at_nodes = good.windows(9).position(|w| w == b"num_nodes").unwrap();
    let mut huge = good.clone();
    huge[at_nodes + 12..at_nodes + 16].copy_from_slice(&0x7fff_ffffu32.to_be_bytes());
    let mut many_dims = good.clone();
    many_dims[12..16].copy_from_slice(&0x7fff_ffffu32.to_be_bytes());
    let mut no_y = sample().to_nc();
    no_y.remove_var("coordy");
    let mut bad_id = sample();
    bad_id.blocks[2].conn[5] = 10;
    let mut foo = sample();
    foo.blocks[0].elem_type = "FOO".into();
    let mut hex8 = sample();
    hex8.blocks[2].elem_type = "HEX20".into();
    let mut hdf5 = b"\x89HDF\r\n\x1a\n".to_vec();
    hdf5.resize(4096, 0);
    let mut cdf5 = good.clone();
    cdf5[3] = 5;
    let cases = vec![
        case(
            "truncated-data",
            "cut.exo",
            good[..good.len() - 8].to_vec(),
            &["byte ", "goes past the end of the file", "the file is truncated"],
        ),
        case(
            "truncated-header",
            "cuthead.exo",
            good[..last + 50].to_vec(),
            &[
                Box::leak(format!("byte {}", last + 48).into_boxed_str()),
                "the file ends inside the netCDF header",
            ],
        ),
        case(
            "missing-coordinates",
            "noy.exo",
            no_y.to_bytes(),
            &["missing coordinates: no variable coordy (num_dim is 3)"],
        ),
        case(
            "node-id-out-of-range",
            "id.exo",
            bad_id.bytes(),
            &["variable connect3: element 1 node 6 has id 10; node ids go from 1 to 9 (num_nodes)"],
        ),
        case(
            "unknown-element-type",
            "foo.exo",
            foo.bytes(),
            &["variable connect1: elem_type \"FOO\" is not an element type this reader knows"],
        ),
        case(
            "element-type-node-count",
            "hex.exo",
            hex8.bytes(),
            &["variable connect3: elem_type \"HEX20\" does not match its 8 nodes per element"],
        ),
        case(
            "netcdf4-hdf5",
            "h5.exo",
            hdf5,
            &["netCDF-4 (HDF5)", "nccopy -k classic"],
        ),
        case("cdf5", "cdf5.exo", cdf5, &["CDF-5", "nccopy -k classic"]),
        case(
            "not-netcdf",
            "text.e",
            TET_MSH.as_bytes().to_vec(),
            &["byte 0", "not a netCDF-3 file"],
        ),
        case(
            "huge-dimension",
            "huge.ex2",
            huge,
            &["variable \"coordx\" claims more bytes than the file's"],
        ),
        case(
            "huge-count",
            "count.exo",
            many_dims,
            &["byte 12", "the number of dimensions is 2147483647, more than the"],
        ),
        nan_case(case(
            "truth-table-hole",
            "hole.exo",
            with_f_hole(),
            &["cell field 'f'"],
        )),
    ];
    assert_no_failures(run_mesh_cases("exodus", cases));
}

#[test]
fn a_good_exodus_file_renders() {
    let s = Scratch::new("catalogue-exodus-good");
    let mut e = sample();
    e.nodal[0].0 = "f".into();
    std::fs::write(s.path("good.exo"), e.bytes()).unwrap();
    std::fs::write(s.path("scene.json"), SCENE).unwrap();
    let out = run(&["info", &s.arg("good.exo")]);
    expect_ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("cells       2 tetra, 1 hexahedron; skipped 1 surface cell"),
        "{text}"
    );
    assert!(
        text.contains("field       exodus:block (cell, 1 comp.)"),
        "{text}"
    );
    let out = run(&[
        "render",
        &s.arg("good.exo"),
        "--scene",
        &s.arg("scene.json"),
        "-o",
        &s.arg("out.png"),
    ]);
    expect_ok(&out);
    assert!(s.path("out.png").is_file());
}

/// The sample model with a text attribute of `bytes` bytes on `coordx` (a long header).
fn with_long_attribute(bytes: usize) -> Vec<u8> {
    let mut nc = sample().to_nc();
    nc.var_mut("coordx")
        .attrs
        .push(("note".into(), "x".repeat(bytes)));
    nc.to_bytes()
}

#[test]
fn a_long_header_costs_linear_work() {
    // The header is walked once and its variables looked up in hash maps: twice the
    // header, about twice the work (bytes walked and read, lookups). The netCDF reader used
    // before parsed the header again for every 1 KiB (quadratic: 52 s for 4 MB).
    let read = |b: &[u8]| {
        let (m, w) = tetcast::io::work::measure(|| {
            tetcast::io::exodus::parse_exodus(
                b,
                std::path::Path::new("long.exo"),
                &Default::default(),
            )
        });
        (m.unwrap(), w)
    };
    let (small, w1) = read(&with_long_attribute(200_000));
    let (large, w2) = read(&with_long_attribute(400_000));
    assert_eq!(small.points.len(), 9);
    assert_eq!(large.cells.len(), small.cells.len());
    let ratio = w2 as f64 / w1 as f64;
    assert!(ratio <= 2.2, "work {w1} then {w2}: ratio {ratio:.2}");
}

#[test]
fn an_eight_megabyte_attribute_finishes() {
    // 52 s for a 4 MB attribute before (quadratic; 8 MB: about 200 s); the watchdog of
    // `run` bounds it.
    let s = Scratch::new("catalogue-exodus-long");
    std::fs::write(s.path("long.exo"), with_long_attribute(8 << 20)).unwrap();
    let out = run(&["info", &s.arg("long.exo")]);
    expect_ok(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("field       temp (point, 1 comp.)"));
}
