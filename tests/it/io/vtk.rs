//! The legacy VTK `.vtk` reader and writer: round trips in ASCII and binary, hand-written
//! files (field data, metadata, lookup tables, tensors), the version 5.1 layout (offsets and
//! connectivity) in ASCII and big-endian binary, and a catalogue of broken inputs (each must
//! give `Err(Error::Parse)` naming the line or byte offset, never a panic): bad keywords,
//! counts and ids, truncated binary data, huge claims, and random byte mutations.

use crate::common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::bin::Scratch;
use common::readers::*;
use tetcast::io::{read_mesh, vtk_legacy, RawMesh};
use tetcast::Location;

fn pk(b: &[u8]) -> tetcast::Result<RawMesh> {
    vtk_legacy::parse_vtk(b, Path::new("mesh.vtk"))
}

#[test]
fn vtk_round_trip_ascii_and_binary() {
    for mesh in [cube(), grid(4)] {
        for binary in [false, true] {
            let b = vtk_legacy::to_vtk_bytes(&mesh, binary);
            assert_same(
                &mesh,
                &pk(&b).unwrap_or_else(|e| panic!("binary {binary}: {e}")),
            );
        }
    }
    let scratch = Scratch::new("io-vtk");
    let d = &scratch.0;
    let p = d.join("m.vtk");
    vtk_legacy::write_vtk(&p, &cube(), true).unwrap();
    assert_same(&cube(), &read_mesh(&p).unwrap());
    assert!(!d.join("m.vtk.tmp").exists());
}

const HAND_VTK: &str = "# vtk DataFile Version 2.0
two tets by hand
ASCII

DATASET UNSTRUCTURED_GRID
FIELD FieldData 1
TIME 1 1 double
0.5
POINTS 5 float
0 0 0 1 0 0 0 1 0
0 0 1 1 1 1
METADATA
INFORMATION 0

CELLS 2 10
4 0 1 2 3
4 1 2 3 4
CELL_TYPES 2
10
10
POINT_DATA 5
SCALARS temp%20C float
LOOKUP_TABLE my_table
1 2 3 4 5
VECTORS vel double
1 0 0 0 1 0 0 0 1 1 1 1 -1 -1 -1
LOOKUP_TABLE my_table 2
0 0 0 1 1 1 1 1
FIELD FieldData 2
pair 2 5 int
1 2 3 4 5 6 7 8 9 10
NULL_ARRAY
CELL_DATA 2
SCALARS id int 1
LOOKUP_TABLE default
7 8
TENSORS stress float
1 2 3 4 5 6 7 8 9
9 8 7 6 5 4 3 2 1
";

#[test]
fn vtk_hand_written_ascii() {
    let m = pk(HAND_VTK.as_bytes()).unwrap();
    assert_eq!(m.points.len(), 5);
    assert_eq!(m.points[4], [1.0, 1.0, 1.0]);
    assert_eq!(m.cells.tets().unwrap(), [[0, 1, 2, 3], [1, 2, 3, 4]]);
    let names: Vec<_> = m
        .point_fields
        .iter()
        .map(|f| (f.name.as_str(), f.components))
        .collect();
    assert_eq!(names, vec![("temp C", 1), ("vel", 3), ("pair", 2)]);
    assert_eq!(m.point_fields[2].values[9], 10.0);
    assert_eq!(m.cell_fields[0], field("id", 1, vec![7.0, 8.0]));
    assert_eq!(m.cell_fields[1].components, 9);
    assert_eq!(m.cell_fields[1].values[9], 9.0);
}

#[test]
fn vtk_version_5_1_layout_ascii_and_binary() {
    let ascii = "# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 double\n0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\n\
CELLS 3 8\nOFFSETS vtktypeint64\n0 4 8\nCONNECTIVITY vtktypeint64\n0 1 2 3 4 3 2 1\nCELL_TYPES 2\n10\n10\n";
    let m = pk(ascii.as_bytes()).unwrap();
    assert_eq!(m.cells.tets().unwrap(), [[0, 1, 2, 3], [4, 3, 2, 1]]);
    // The same in binary (big-endian), built by hand.
    let mut b = b"# vtk DataFile Version 5.1\nvtk output\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 float\n".to_vec();
    for v in [0f32, 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1., 1., 1., 1.] {
        b.extend(v.to_be_bytes());
    }
    b.extend(b"\nCELLS 3 8\nOFFSETS vtktypeint64\n");
    for v in [0i64, 4, 8] {
        b.extend(v.to_be_bytes());
    }
    b.extend(b"\nCONNECTIVITY vtktypeint64\n");
    for v in [0i64, 1, 2, 3, 4, 3, 2, 1] {
        b.extend(v.to_be_bytes());
    }
    b.extend(b"\nCELL_TYPES 2\n");
    for v in [10i32, 10] {
        b.extend(v.to_be_bytes());
    }
    b.extend(b"\nCELL_DATA 2\nSCALARS c unsigned_char\nLOOKUP_TABLE default\n\x07\x0a\nMETADATA\nINFORMATION 1\nNAME x\n\n");
    let m2 = pk(&b).unwrap();
    assert_eq!(m2.cells, m.cells);
    assert_eq!(m2.points, m.points);
    assert_eq!(m2.cell_fields, vec![field("c", 1, vec![7.0, 10.0])]);
    // A bad offset list.
    let bad = ascii.replace("0 4 8\n", "0 4 7\n");
    assert_contains(
        &msg(pk(bad.as_bytes())),
        &["mesh.vtk: line 8: OFFSETS must start at 0, not decrease and end at 8"],
    );
}

fn vtk_case(from: &str, to: &str) -> Vec<u8> {
    assert!(HAND_VTK.contains(from), "{from}");
    HAND_VTK.replacen(from, to, 1).into_bytes()
}

#[test]
fn vtk_catalogue_of_broken_files() {
    let cases: Vec<(Vec<u8>, Location, &[&str])> = vec![
        (
            vtk_case("UNSTRUCTURED_GRID", "POLYDATA"),
            Location::Line(5),
            &["DATASET is \"POLYDATA\"; only UNSTRUCTURED_GRID"],
        ),
        (
            vtk_case("10\n10\n", "10\n12\n"),
            Location::Line(18),
            &["cell 1 has 4 vertices (offsets 4..8), but VTK type 12 (hexahedron) has 8"],
        ),
        (
            vtk_case("4 1 2 3 4", "3 1 2 3 4"),
            Location::Line(15),
            &["cells use 9 values but CELLS says 10"],
        ),
        (
            vtk_case(
                "CELLS 2 10\n4 0 1 2 3\n4 1 2 3 4",
                "CELLS 2 10\n3 0 1 2\n5 3 1 2 3 4",
            ),
            Location::Line(15),
            &["cell 0 has 3 vertices"],
        ),
        (
            vtk_case("4 1 2 3 4", "4 1 2 3 5"),
            Location::Line(15),
            &["cell 1 vertex 3 has id 5, outside 0..5"],
        ),
        (
            vtk_case("4 1 2 3 4", "4 1 2 3 -1"),
            Location::Line(15),
            &["has id -1"],
        ),
        (
            vtk_case("4 1 2 3 4", "4 1 2 3 x"),
            Location::Line(17),
            &["CELLS: value 9 is \"x\""],
        ),
        (
            vtk_case("POINTS 5 float", "POINTS 5 half"),
            Location::Line(9),
            &["unknown or unsupported data type \"half\""],
        ),
        (
            vtk_case("POINTS 5 float", "POINTS 6 float"),
            Location::Line(12),
            &["POINTS: value 15 is \"METADATA\""],
        ),
        (
            vtk_case("POINT_DATA 5", "POINT_DATA 4"),
            Location::Line(21),
            &["POINT_DATA 4, but the file has 5 points"],
        ),
        (
            vtk_case("CELL_TYPES 2", "CELL_TYPES 1"),
            Location::Line(20),
            &["unknown keyword \"10\""],
        ),
        (
            vtk_case("pair 2 5 int", "pair 2 4 int"),
            Location::Line(30),
            &["\"pair\" has 4 tuples, expected 5"],
        ),
        (
            vtk_case("ASCII", "TEXT"),
            Location::Line(3),
            &["expected ASCII or BINARY"],
        ),
        (
            vtk_case("# vtk DataFile", "# vtc DataFile"),
            Location::Line(1),
            &["not a legacy VTK file"],
        ),
        (
            vtk_case("TENSORS stress float", "TENSOR stress float"),
            Location::Line(37),
            &["unknown keyword \"TENSOR\""],
        ),
        (
            vtk_case("9 8 7 6 5 4 3 2 1\n", "9 8 7\n"),
            Location::Line(40),
            &["TENSORS: expected 18 values, the file ends after 12"],
        ),
        (b"".to_vec(), Location::None, &["mesh.vtk: empty file"]),
    ];
    for (bytes, loc, parts) in cases {
        let (l, m) = parse_err(pk(&bytes));
        assert_contains(&m, parts);
        assert_eq!(l, loc, "{m}");
    }
    // Invalid UTF-8 in an ASCII file names the byte offset.
    let mut b = HAND_VTK.as_bytes().to_vec();
    let at = HAND_VTK.find("vel").unwrap();
    b[at] = 0xc3;
    assert_eq!(parse_err(pk(&b)).0, Location::Byte(at as u64));
}

#[test]
fn vtk_binary_errors_use_byte_offsets() {
    let b = vtk_legacy::to_vtk_bytes(&cube(), true);
    let cut = 200;
    let (loc, m) = parse_err(pk(&b[..cut]));
    assert!(matches!(loc, Location::Byte(_)), "{m}");
    assert_contains(&m, &["POINTS needs 192 bytes of binary data but only"]);
    // A cut can leave a valid file (points only, or fewer fields), so only count the errors.
    assert!(truncations(&b, 0, pk) > 600);
    assert!(truncations(&vtk_legacy::to_vtk_bytes(&grid(3), false), 0, pk) > 600);
    // A CELL_TYPES value of 12 in binary.
    let s = b.windows(12).position(|w| w == b"CELL_TYPES 5").unwrap() + 13;
    let mut t = b.clone();
    t[s + 3] = 12;
    let (loc, m) = parse_err(pk(&t));
    assert_eq!(loc, Location::Byte((s - 13) as u64));
    assert_contains(
        &m,
        &["cell 0 has 4 vertices (offsets 0..4), but VTK type 12 (hexahedron) has 8"],
    );
}

#[test]
fn vtk_huge_claims_fail_fast() {
    let t = Instant::now();
    let m = msg(pk(&vtk_case(
        "POINTS 5 float",
        "POINTS 1000000000000 float",
    )));
    assert_contains(&m, &["POINTS: value 15 is \"METADATA\""]);
    let mut b = b"# vtk DataFile Version 3.0\nx\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 1000000000000 double\n".to_vec();
    b.extend([0u8; 100]);
    assert_contains(
        &msg(pk(&b)),
        &["POINTS needs 24000000000000 bytes of binary data but only 100 remain"],
    );
    let m = msg(pk(&vtk_case("CELLS 2 10", "CELLS 2000000000000 10")));
    assert_contains(&m, &["cell 2 has vertex count"]);
    let m = msg(pk(&vtk_case("CELLS 2 10", "CELLS 2 10000000000000")));
    assert_contains(&m, &["line 18: CELLS: value 10 is \"CELL_TYPES\""]);
    let m = msg(pk(b"# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 1000000000000 float\n1 2 3"));
    assert_contains(
        &m,
        &["line 6: POINTS: expected 3000000000000 values, the file ends after 3"],
    );
    assert!(t.elapsed() < Duration::from_secs(2));
}

// ---------------------------------------------------------------- random mutations

mod mutations {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(mutation_config())]

        #[test]
        fn vtk_parser_never_panics(which in 0usize..3, e in edits()) {
            let files = [vtk_legacy::to_vtk_bytes(&cube(), false), vtk_legacy::to_vtk_bytes(&cube(), true), HAND_VTK.as_bytes().to_vec()];
            let _ = pk(&mutate(&files[which], &e));
        }
    }
}
