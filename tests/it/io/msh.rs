//! The Gmsh `.msh` reader: MSH 2.2 in ASCII and little- and big-endian binary, MSH 4.1 in
//! ASCII and binary, and a catalogue of broken inputs (each must give `Err(Error::Parse)`
//! naming the line or byte offset, never a panic): unknown element types, unknown node tags,
//! data for unknown tags, unsupported versions, huge claims, truncations, and random byte
//! mutations; views (time steps, same names, partial data, element-node data), sections
//! appended again (merged by tag), hexahedra and 10-node tets written by hand. Files
//! written by Gmsh itself are in `tests/gmsh_files.rs`.

use crate::common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::bin::Scratch;
use common::readers::*;
use tetcast::io::{gmsh, read_mesh, RawMesh};
use tetcast::Location;

fn pg(b: &[u8]) -> tetcast::Result<RawMesh> {
    gmsh::parse_msh(b, Path::new("m.msh"))
}

const MSH22: &str = r#"$MeshFormat
2.2 0 8
$EndMeshFormat
$PhysicalNames
1
3 1 "vol"
$EndPhysicalNames
$Nodes
5
10 0 0 0
20 1 0 0
30 0 1 0
40 0 0 1
7 1 1 1
$EndNodes
$Elements
4
1 15 2 0 1 10
2 2 2 0 1 10 20 30
3 4 2 1 1 10 20 30 40
5 4 3 1 1 0 20 30 40 7
$EndElements
$NodeData
1
"temperature"
1
0.0
3
0
1
5
10 1.0
20 2.0
30 3.0
40 4.0
7 5.0
$EndNodeData
$ElementData
1
"rho"
1
0.0
3
0
1
3
2 99
3 0.5
5 0.25
$EndElementData
"#;

fn msh22_expected() -> RawMesh {
    RawMesh {
        points: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
        ],
        cells: tetcast::io::Cells::from_tets(vec![[0, 1, 2, 3], [1, 2, 3, 4]]),
        point_fields: vec![field("temperature", 1, vec![1.0, 2.0, 3.0, 4.0, 5.0])],
        cell_fields: vec![
            field("rho", 1, vec![0.5, 0.25]),
            field("gmsh:physical", 1, vec![1.0, 1.0]),
            field("gmsh:geometrical", 1, vec![1.0, 1.0]),
        ],
        skipped: tetcast::mesh::raw::Skipped {
            points: 1,
            lines: 0,
            surfaces: 1,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// The MSH22 mesh in MSH 2.2 binary, little- or big-endian.
fn msh22_binary_in(big: bool) -> Vec<u8> {
    let i32b = move |v: i32| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let f64b = move |v: f64| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let ints = move |b: &mut Vec<u8>, v: &[i32]| v.iter().for_each(|&x| b.extend(i32b(x)));
    let mut b = b"$MeshFormat\n2.2 1 8\n".to_vec();
    ints(&mut b, &[1]);
    b.extend(b"\n$EndMeshFormat\n$Nodes\n5\n");
    for (&tag, p) in [10, 20, 30, 40, 7].iter().zip(msh22_expected().points) {
        ints(&mut b, &[tag]);
        p.iter().for_each(|&x| b.extend(f64b(x)));
    }
    b.extend(b"\n$EndNodes\n$Elements\n4\n");
    ints(&mut b, &[15, 1, 2, 1, 0, 1, 10]);
    ints(&mut b, &[2, 1, 2, 2, 0, 1, 10, 20, 30]);
    ints(
        &mut b,
        &[4, 2, 2, 3, 1, 1, 10, 20, 30, 40, 5, 1, 1, 20, 30, 40, 7],
    );
    b.extend(b"\n$EndElements\n$NodeData\n1\n\"temperature\"\n1\n0.0\n3\n0\n1\n5\n");
    for (tag, v) in [(10, 1.0), (20, 2.0), (30, 3.0), (40, 4.0), (7, 5.0)] {
        ints(&mut b, &[tag]);
        b.extend(f64b(v));
    }
    b.extend(b"\n$EndNodeData\n$ElementData\n1\n\"rho\"\n1\n0.0\n3\n0\n1\n2\n");
    for (tag, v) in [(3, 0.5), (5, 0.25)] {
        ints(&mut b, &[tag]);
        b.extend(f64b(v));
    }
    b.extend(b"\n$EndElementData\n");
    b
}

fn msh22_binary() -> Vec<u8> {
    msh22_binary_in(false)
}

const MSH41: &str = "$MeshFormat
4.1 0 8
$EndMeshFormat
$Entities
1 0 0 1
1 0 0 0 0
1 0 0 0 1 1 1 0 0
$EndEntities
$Nodes
3 6 1 11
0 1 0 1
9
0 0 0
3 1 0 4
1
2
3
4
1 0 0
0 1 0
0 0 1
1 1 1
2 5 1 1
11
0.5 0.5 0 0.1 0.2
$EndNodes
$Elements
2 3 1 3
2 1 2 1
1 9 1 2
3 1 4 2
2 9 1 2 3
3 1 2 3 4
$EndElements
";

/// The MSH41 mesh in MSH 4.1 binary (little-endian, 8-byte size_t).
fn msh41_binary() -> Vec<u8> {
    let mut b = b"$MeshFormat\n4.1 1 8\n".to_vec();
    b.extend(1i32.to_le_bytes());
    b.extend(b"\n$EndMeshFormat\n$Nodes\n");
    let sz = |b: &mut Vec<u8>, v: &[u64]| v.iter().for_each(|x| b.extend(x.to_le_bytes()));
    let int = |b: &mut Vec<u8>, v: &[i32]| v.iter().for_each(|x| b.extend(x.to_le_bytes()));
    let dbl = |b: &mut Vec<u8>, v: &[f64]| v.iter().for_each(|x| b.extend(x.to_le_bytes()));
    sz(&mut b, &[2, 5, 1, 9]);
    int(&mut b, &[0, 1, 0]);
    sz(&mut b, &[1, 9]);
    dbl(&mut b, &[0.0, 0.0, 0.0]);
    int(&mut b, &[3, 1, 0]);
    sz(&mut b, &[4, 1, 2, 3, 4]);
    dbl(
        &mut b,
        &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0],
    );
    b.extend(b"\n$EndNodes\n$Elements\n");
    sz(&mut b, &[2, 3, 1, 3]);
    int(&mut b, &[2, 1, 2]);
    sz(&mut b, &[1, 1, 9, 1, 2]);
    int(&mut b, &[3, 1, 4]);
    sz(&mut b, &[2, 2, 9, 1, 2, 3, 3, 1, 2, 3, 4]);
    b.extend(b"\n$EndElements\n$NodeData\n1\n\"f\"\n1\n0.0\n3\n0\n1\n5\n");
    for (tag, v) in [(9, 0.0), (1, 1.0), (2, 2.0), (3, 3.0), (4, 4.0)] {
        int(&mut b, &[tag]);
        dbl(&mut b, &[v]);
    }
    b.extend(b"\n$EndNodeData\n");
    b
}

#[test]
fn gmsh_2_2_ascii_and_binary() {
    assert_same(&msh22_expected(), &pg(MSH22.as_bytes()).unwrap());
    assert_same(&msh22_expected(), &pg(&msh22_binary()).unwrap());
    // Big-endian binary is detected from the binary one after the format line.
    assert_same(&msh22_expected(), &pg(&msh22_binary_in(true)).unwrap());
    let mut bad = msh22_binary();
    bad[20] = 2;
    assert_contains(&msg(pg(&bad)), &["m.msh: byte 20: the binary integer 1"]);
    let scratch = Scratch::new("io-gmsh");
    let d = &scratch.0;
    let p = d.join("m.msh");
    std::fs::write(&p, MSH22).unwrap();
    assert_same(&msh22_expected(), &read_mesh(&p).unwrap());
}

#[test]
fn gmsh_4_1_ascii_and_binary() {
    let m = pg(MSH41.as_bytes()).unwrap();
    assert_eq!(m.points.len(), 6);
    assert_eq!(m.points[5], [0.5, 0.5, 0.0]);
    assert_eq!(m.cells.tets().unwrap(), [[0, 1, 2, 3], [1, 2, 3, 4]]);
    let b = pg(&msh41_binary()).unwrap();
    assert_eq!(b.points, m.points[..5].to_vec());
    assert_eq!(b.cells, m.cells);
    assert_eq!(
        b.point_fields,
        vec![field("f", 1, vec![0.0, 1.0, 2.0, 3.0, 4.0])]
    );
}

#[test]
fn gmsh_catalogue_of_broken_files() {
    let c = |from: &str, to: &str| {
        assert!(MSH22.contains(from), "{from}");
        MSH22.replacen(from, to, 1)
    };
    let cases: Vec<(String, Location, &[&str])> = vec![
        (
            c("4\n1 15", "5\n6 99 2 1 1 10\n1 15"),
            Location::Line(18),
            &["unknown Gmsh element type 99"],
        ),
        (
            c("1 1 10 20 30 40", "1 1 10 20 30 41"),
            Location::Line(20),
            &["element 3 uses node tag 41, which is not in $Nodes"],
        ),
        (
            c("7 1 1 1", "10 1 1 1"),
            Location::Line(14),
            &["node tag 10 appears twice"],
        ),
        (
            c("5 0.25\n", "6 0.25\n"),
            Location::Line(38),
            &["$ElementData \"rho\": no element with tag 6"],
        ),
        (
            c("2.2 0 8", "3.0 0 8"),
            Location::Line(2),
            &["MSH version 3.0 is not supported; expected 2.x, 4.0 or 4.1"],
        ),
        (
            c("10 1.0\n", "11 1.0\n"),
            Location::Line(23),
            &["$NodeData \"temperature\": no node with tag 11"],
        ),
        (
            c("5\n10 0 0 0", "6\n10 0 0 0"),
            Location::Line(15),
            &["expected a node tag, found \"$EndNodes\""],
        ),
        (
            c("$EndNodes", "$EndNode"),
            Location::Line(15),
            &["expected $EndNodes, found \"$EndNode\""],
        ),
        (
            c("$PhysicalNames\n1", "$Physical\n1"),
            Location::Line(4),
            &["section $Physical has no $EndPhysical"],
        ),
        (
            c("20 1 0 0", "20 1 0 x"),
            Location::Line(11),
            &["expected z, found \"x\""],
        ),
        (String::new(), Location::None, &["m.msh: empty file"]),
        (
            "$Nodes\n".into(),
            Location::Line(1),
            &["expected $MeshFormat"],
        ),
    ];
    for (text, loc, parts) in cases {
        let (l, m) = parse_err(pg(text.as_bytes()));
        assert!(m.starts_with("m.msh"), "{m}");
        assert_contains(&m, parts);
        assert_eq!(l, loc, "{m}");
    }
}

#[test]
fn gmsh_huge_claims_and_truncations() {
    let t = Instant::now();
    let big = MSH22.replacen("5\n10 0 0 0", "1000000000000\n10 0 0 0", 1);
    assert_contains(
        &msg(pg(big.as_bytes())),
        &["line 9: the number of nodes is 1000000000000, more than the file can hold"],
    );
    let mut b = msh41_binary();
    let at = b.windows(7).position(|w| w == b"$Nodes\n").unwrap() + 7;
    b[at + 8..at + 16].copy_from_slice(&1_000_000_000_000u64.to_le_bytes());
    let (loc, m) = parse_err(pg(&b));
    assert_eq!(loc, Location::Byte(at as u64 + 8));
    assert_contains(&m, &["the number of nodes is 1000000000000"]);
    assert!(t.elapsed() < Duration::from_secs(1));
    // Sections are optional, so a cut between sections leaves a valid file: count errors only.
    assert!(truncations(MSH22.as_bytes(), 0, pg) > 400);
    assert!(truncations(&msh22_binary(), 0, pg) > 500);
    assert!(truncations(&msh41_binary(), 0, pg) > 500);
}

// ---------------------------------------------------------------- random mutations

mod mutations {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(mutation_config())]

        #[test]
        fn gmsh_parser_never_panics(which in 0usize..4, e in edits()) {
            let files = [MSH22.as_bytes().to_vec(), msh22_binary(), MSH41.as_bytes().to_vec(), msh41_binary()];
            let _ = pg(&mutate(&files[which], &e));
        }
    }
}

// ---------------------------------------------------------------- views and merged sections

/// A `$NodeData` section in MSH 2.2 ASCII: `name`, time `t`, step `step`, one component.
fn node_data(name: &str, t: f64, step: i64, values: &[(i64, f64)]) -> String {
    let mut s = format!(
        "$NodeData\n1\n\"{name}\"\n1\n{t}\n3\n{step}\n1\n{}\n",
        values.len()
    );
    for (tag, v) in values {
        s += &format!("{tag} {v}\n");
    }
    s + "$EndNodeData\n"
}

#[test]
fn gmsh_views_time_steps_names_and_partial_data() {
    let all = |k: f64| {
        [
            (10, k),
            (20, 2.0 * k),
            (30, 3.0 * k),
            (40, 4.0 * k),
            (7, 5.0 * k),
        ]
    };
    let mut text = MSH22.to_string();
    // "temperature" (step 0 in MSH22) gets steps 1 and 2; then a second view of the same
    // name starts again at step 0; "p" gives values on two nodes only.
    text += &node_data("temperature", 0.25, 1, &all(10.0));
    text += &node_data("temperature", 0.5, 2, &all(100.0));
    text += &node_data("temperature", 0.0, 0, &all(-1.0));
    text += &node_data("p", 0.0, 0, &[(20, 7.0), (40, 8.0)]);
    // Element-node data on the two tets (Gmsh node order), and on the skipped triangle.
    text += "$ElementNodeData\n1\n\"e\"\n1\n0.0\n3\n0\n1\n3\n\
             3 4 1 2 3 4\n5 4 10 20 30 40\n2 3 9 9 9\n$EndElementNodeData\n";
    let m = pg(text.as_bytes()).unwrap();
    let names: Vec<&str> = m.point_fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["temperature", "temperature (2)", "p", "e"]);
    // Steps 0, 1, 2: the last is read by default.
    assert_eq!(
        m.time_step,
        Some(tetcast::io::StepInfo {
            index: 2,
            times: vec![0.0, 0.25, 0.5]
        })
    );
    assert_eq!(
        m.point_fields[0].values,
        [100.0, 200.0, 300.0, 400.0, 500.0]
    );
    // The second view has only step 0: it holds its value at later steps.
    assert_eq!(m.point_fields[1].values, [-1.0, -2.0, -3.0, -4.0, -5.0]);
    let p = &m.point_fields[2].values;
    assert!(p[0].is_nan() && p[2].is_nan() && p[4].is_nan());
    assert_eq!((p[1], p[3]), (7.0, 8.0));
    // Node 10 (point 0) is in tet 3 only; nodes 20, 30, 40 in both: the mean; node 7 in tet 5.
    assert_eq!(m.point_fields[3].values, [1.0, 6.0, 11.5, 17.0, 40.0]);
    // The element data "rho" (step 0) holds too.
    assert_eq!(m.cell_fields[0].values, [0.5, 0.25]);
    // Step 1 by position.
    let m1 = gmsh::parse_msh_with(
        text.as_bytes(),
        Path::new("m.msh"),
        &tetcast::io::ReadOptions { time_step: Some(1) },
    )
    .unwrap();
    assert_eq!(m1.point_fields[0].values, [10.0, 20.0, 30.0, 40.0, 50.0]);
    // A partial view renders as a clear error only when it is the field rendered.
    let mesh = tetcast::Mesh::from_raw(m).unwrap();
    let f = mesh.field("p").unwrap();
    assert_eq!(f.non_finite.map(|n| n.count), Some(3));
}

#[test]
fn gmsh_appended_sections_merge_by_tag() {
    // What Gmsh writes when a view is saved with its mesh into the mesh file: the whole
    // file again (its own $MeshFormat) with the data.
    let again = MSH22
        .replace("$NodeData", "$Junk")
        .replace("$EndNodeData", "$EndJunk")
        .replace("$ElementData", "$Junk2")
        .replace("$EndElementData", "$EndJunk2");
    let text = format!("{MSH22}{again}");
    assert_same(&msh22_expected(), &pg(text.as_bytes()).unwrap());
    // A node tag seen before with other coordinates is refused, naming both.
    let moved = again.replace("20 1 0 0", "20 1 0 0.5");
    let (loc, m) = parse_err(pg(format!("{MSH22}{moved}").as_bytes()));
    assert_eq!(loc, Location::Line(50 + 11));
    assert_contains(
        &m,
        &["node tag 20 appears again with other coordinates (1, 0, 0 before)"],
    );
    // An element tag seen before with other nodes, too.
    let other = again.replace("3 4 2 1 1 10 20 30 40", "3 4 2 1 1 10 20 30 7");
    assert_contains(
        &msg(pg(format!("{MSH22}{other}").as_bytes())),
        &["element tag 3 appears again with another type or other nodes"],
    );
    // A binary part after an ASCII one.
    let bin = msh22_binary();
    let data_at = bin.windows(9).position(|w| w == b"$NodeData").unwrap();
    let mixed = [MSH22.as_bytes(), &bin[..data_at]].concat();
    assert_same(&msh22_expected(), &pg(&mixed).unwrap());
}

#[test]
fn gmsh_hexahedra_and_ten_node_tets_by_hand() {
    let text = MSH22.replacen(
        "4\n1 15",
        "6\n6 5 2 1 1 10 20 30 40 7 10 20 30\n8 11 2 1 1 10 20 30 40 7 10 20 30 40 7\n1 15",
        1,
    );
    let m = pg(text.as_bytes()).unwrap();
    let kinds: Vec<u8> = m.cells.iter().map(|(k, _)| k.vtk_type()).collect();
    assert_eq!(kinds, [12, 24, 10, 10]);
    // Gmsh's 10-node tet lists edge (2 3) before (1 3); VTK the other way round.
    let (_, ids) = m.cells.get(1).unwrap();
    assert_eq!(ids, [0, 1, 2, 3, 4, 0, 1, 2, 4, 3]);
}
