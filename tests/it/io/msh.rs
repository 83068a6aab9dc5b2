//! The Gmsh `.msh` reader: MSH 2.2 in ASCII and little- and big-endian binary, MSH 4.1 in
//! ASCII and binary, and a catalogue of broken inputs (each must give `Err(Error::Parse)`
//! naming the line or byte offset, never a panic): unknown element types, unknown node tags,
//! data for unknown tags, unsupported versions, huge claims, truncations, and random byte
//! mutations; views (time steps, same names, partial data, element-node data), sections
//! appended again (merged by tag), hexahedra and 10-node tets written by hand.
//!
//! The error catalogue through the real binary, Gmsh `.msh` files: truncated, wrong
//! counts, node tags that do not exist, non-tet elements, NaN values, empty meshes, huge
//! claims, invalid UTF-8 and unsupported versions. Every case goes through `tetcast info`
//! and `tetcast render`: exit code 2, exactly one line on stderr starting with
//! `tetcast: error:`, naming the file and the place (line or byte offset) and saying what
//! was expected; "panicked" nowhere; a failed render leaves no output file. The shared
//! machinery and the base files are in `tests/common/catalogue.rs`.
//!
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

use std::path::{Path, PathBuf};

use crate::common;
use common::bin::Scratch;
use common::catalogue::*;
use common::readers::*;
use common::{kuhn_grid_at, scene_json, test_tf};
use tetcast::io::{gmsh, read_mesh, read_mesh_with, RawMesh, ReadOptions, StepInfo};
use tetcast::mesh::cells::vtk;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::{Location, Mesh};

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

// --------------------------------------------- the error catalogue through the real binary

#[test]
fn msh_errors() {
    let b = TET_MSH;
    let cases = vec![
        case(
            "truncated",
            "truncated.msh",
            first_lines(b, 7),
            &["line 5", "the number of nodes is 4"],
        ),
        case(
            "truncated-after-nodes",
            "cut.msh",
            first_lines(b, 12),
            &[
                "line 12",
                "the number of elements is 1, more than the file can hold",
            ],
        ),
        case(
            "wrong-count",
            "count.msh",
            edit(b, "$Elements\n1\n", "$Elements\n2\n"),
            &["line 14", "expected an element tag, found \"$EndElements\""],
        ),
        case(
            "index-out-of-range",
            "range.msh",
            edit(b, "1 4 2 0 1 1 2 3 4", "1 4 2 0 1 1 2 3 5"),
            &["line 13", "element 1", "node tag 5, which is not in $Nodes"],
        ),
        case(
            "negative-index",
            "negative.msh",
            edit(b, "1 4 2 0 1 1 2 3 4", "1 4 2 0 1 1 2 -3 4"),
            &["element 1", "node tag -3"],
        ),
        case(
            "hexahedron",
            "hex.msh",
            edit(b, "1 4 2 0 1 1 2 3 4", "1 5 2 0 1 1 2 3 4 1 2 3 9"),
            &[
                "line 13",
                "element 1 uses node tag 9, which is not in $Nodes",
            ],
        ),
        case(
            "nan-coordinate",
            "nan.msh",
            edit(b, "3 0 1 0", "3 0 nan 0"),
            &["first point 2", "NaN"],
        ),
        nan_case(case(
            "nan-field",
            "nanfield.msh",
            edit(b, "3 0.5", "3 nan"),
            &["point field 'f'", "first at point 2"],
        )),
        case(
            "negative-count",
            "negcount.msh",
            edit(b, "$Nodes\n4\n", "$Nodes\n-4\n"),
            &[
                "line 5",
                "the number of nodes is -4; expected a non-negative count",
            ],
        ),
        case(
            "zero-nodes",
            "zero.msh",
            edit(
                b,
                "$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n",
                "$Nodes\n0\n",
            ),
            &[
                "line 9",
                "element 1 uses node tag 1, which is not in $Nodes",
            ],
        ),
        case(
            "empty-mesh",
            "empty.msh",
            edit(b, "1 4 2 0 1 1 2 3 4", "1 2 2 0 1 1 2 3"),
            &["no volume cells", "skipped 1 surface cell"],
        ),
        case(
            "huge-claim",
            "huge.msh",
            edit(b, "$Nodes\n4\n", "$Nodes\n1000000000000\n"),
            &["line 5", "1000000000000, more than the file can hold"],
        ),
        case(
            "invalid-utf8",
            "utf8.msh",
            [&b.as_bytes()[..45], b"\xff", &b.as_bytes()[45..]].concat(),
            &["byte 45", "UTF-8"],
        ),
        case(
            "version",
            "v3.msh",
            edit(b, "2.2 0 8", "3.0 0 8"),
            &["line 2", "MSH version 3.0 is not supported"],
        ),
    ];
    assert_no_failures(run_mesh_cases("msh", cases));
}

/// `TET_MSH` (one view "f") followed by `views` more `$NodeData` sections named "f", all
/// of time step 0: every one starts a view of its own ("f (2)", "f (3)", …).
fn many_views(views: usize) -> String {
    let mut s = TET_MSH.to_string();
    for k in 0..views {
        s += &format!(
            "$NodeData\n1\n\"f\"\n1\n0.0\n3\n0\n1\n4\n1 {k}\n2 1.0\n3 0.5\n4 0.25\n$EndNodeData\n"
        );
    }
    s
}

/// The work (lookups and bytes read, `tetcast::io::work`) of parsing `text`.
fn msh_work(text: &str) -> (tetcast::io::RawMesh, u64) {
    let (m, w) = tetcast::io::work::measure(|| {
        tetcast::io::gmsh::parse_msh(text.as_bytes(), std::path::Path::new("v.msh"))
    });
    (m.unwrap(), w)
}

#[test]
fn views_of_one_name_cost_linear_work() {
    // Grouping sections into views looked through every view, and naming the k-th
    // "f (k)" tried every suffix against every view: cubic in the number of sections. Now
    // each section is a few hash probes: twice the views, about twice the work (quadratic
    // would be 4 times, cubic 8).
    let (small, w1) = msh_work(&many_views(1000));
    let (large, w2) = msh_work(&many_views(2000));
    assert_eq!(small.point_fields.len(), 1001);
    assert_eq!(large.point_fields.len(), 2001);
    let names: Vec<&str> = large.point_fields[..3]
        .iter()
        .map(|f| f.name.as_str())
        .collect();
    assert_eq!(names, ["f", "f (2)", "f (3)"]);
    assert_eq!(large.point_fields[2000].name, "f (2001)");
    assert_eq!(large.point_fields[2000].values[0], 1999.0);
    let ratio = w2 as f64 / w1 as f64;
    assert!(ratio <= 2.2, "work {w1} then {w2}: ratio {ratio:.2}");
}

#[test]
fn eight_thousand_views_finish() {
    // 8000 views took 100 s or more before (4000: 25 s); the watchdog of `run` bounds it.
    let s = common::bin::Scratch::new("msh-many-views");
    std::fs::write(s.path("v.msh"), many_views(8000)).unwrap();
    let out = common::bin::run(&["info", &s.arg("v.msh")]);
    common::bin::expect_ok(&out);
    assert!(common::bin::stdout(&out).contains("field       f (8001) (point, 1 comp.)"));
}

// ------------------------------------------------------------------- files written by Gmsh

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

fn field_values<'a>(m: &'a RawMesh, name: &str) -> &'a [f64] {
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
        let (fa, fb) = (field_values(&m, "f"), field_values(&base, "f"));
        assert_eq!(fa.len(), fb.len());
        for (a, b) in fa.iter().zip(fb) {
            assert!((a - b).abs() < 1e-13, "{name}: f {a} {b}");
        }
        assert_eq!(
            field_values(&m, "gmsh:physical"),
            field_values(&base, "gmsh:physical")
        );
        assert_eq!(m.time_step, base.time_step, "{name}");
        // With physical groups Gmsh saves only their elements: no boundary quads here.
        assert_eq!(m.skipped, base.skipped, "{name}");
        assert_eq!(m.skipped.total(), 0, "{name}");
    }
    // Physical groups: 11 on the hexahedra, 12 on the prisms.
    let phys = field_values(&base, "gmsh:physical");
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
    for (pt, v) in last.points.iter().zip(field_values(&last, "f")) {
        assert!((v - 2.0 * f(pt)).abs() < 1e-12);
    }
    let first = read_mesh_with(&p, &ReadOptions { time_step: Some(0) }).unwrap();
    assert_eq!(first.time_step.as_ref().map(|s| s.index), Some(0));
    for (pt, v) in first.points.iter().zip(field_values(&first, "f")) {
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
