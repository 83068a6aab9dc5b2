//! The TetGen `.node`/`.ele` reader and writer: round trips (vector fields as columns, cell
//! fields as region attributes), files found by any of their names, hand-written one-based
//! files with comments and attribute names from the header comment, and a catalogue of
//! broken inputs (each must give `Err(Error::Parse)` naming the file and line, never a
//! panic): bad indices, counts and headers, huge claims, truncations, and random byte
//! mutations.
//!
//! The error catalogue through the real binary, TetGen `.node`/`.ele` pairs (given by
//! either file or by their base name): truncated files, wrong counts, nodes that do not
//! exist, NaN values, empty meshes, a 2-D file, quadratic tets, invalid UTF-8, huge claims
//! and a missing `.ele`. Every case goes through `tetcast info` and `tetcast render`: exit
//! code 2, exactly one line on stderr starting with `tetcast: error:`, naming the file it
//! is about and the place (line or byte offset) and saying what was expected; "panicked"
//! nowhere; a failed render leaves no output file. The shared machinery and the base files
//! are in `tests/common/catalogue.rs`.

use std::path::Path;

use crate::common;
use common::bin::Scratch;
use common::catalogue::*;
use common::readers::*;
use tetcast::io::{read_mesh, tetgen, RawMesh};
use tetcast::{Error, Location};

fn pt(node: &str, ele: &str) -> tetcast::Result<RawMesh> {
    tetgen::parse_tetgen(
        node.as_bytes(),
        ele.as_bytes(),
        Path::new("m.node"),
        Path::new("m.ele"),
    )
}

/// The cube with scalar point fields (vector fields are written as columns) and one region.
fn tetgen_cube() -> RawMesh {
    let mut m = cube();
    m.point_fields.retain(|f| f.components == 1);
    m.point_fields.push(field(
        "g2",
        1,
        (0..8).map(|i| f64::from(i) * -1.5e-300).collect(),
    ));
    m.cell_fields.truncate(1);
    m
}

#[test]
fn tetgen_round_trip() {
    let mut g = grid(4);
    g.cell_fields[0].name = "region".into();
    for mesh in [tetgen_cube(), g] {
        let (node, ele) = tetgen::to_tetgen_bytes(&mesh);
        let back =
            tetgen::parse_tetgen(&node, &ele, Path::new("a.node"), Path::new("a.ele")).unwrap();
        assert_same(&mesh, &back);
    }
    // Vector fields become columns `<name>_<k>`; cell fields become region attributes.
    let (node, ele) = tetgen::to_tetgen_bytes(&cube());
    let back = tetgen::parse_tetgen(&node, &ele, Path::new("a.node"), Path::new("a.ele")).unwrap();
    let names: Vec<_> = back.point_fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        ["f", "v_0", "v_1", "v_2", "two_words_0", "two_words_1"]
    );
    assert_eq!(
        back.point_fields[2].values[1],
        cube().point_fields[1].values[4]
    );
    let cnames: Vec<_> = back.cell_fields.iter().map(|f| f.name.clone()).collect();
    assert_eq!(
        cnames[..3],
        ["region".to_string(), "region1".into(), "region2".into()]
    );
    assert_eq!(cnames.len(), 10);
}

#[test]
fn tetgen_files_by_any_name() {
    let scratch = Scratch::new("io-tetgen");
    let d = &scratch.0;
    let base = d.join("mesh.1");
    tetgen::write_tetgen(&base, &tetgen_cube()).unwrap();
    for p in [
        d.join("mesh.1"),
        d.join("mesh.1.node"),
        d.join("mesh.1.ele"),
        d.join("mesh.1.NODE"),
    ] {
        if p.extension().unwrap() == "NODE" {
            std::fs::rename(d.join("mesh.1.node"), d.join("mesh.1.NODE")).unwrap();
            std::fs::rename(d.join("mesh.1.ele"), d.join("mesh.1.ELE")).unwrap();
        }
        assert_same(
            &tetgen_cube(),
            &read_mesh(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
        );
    }
    assert!(!d.join("mesh.1.node.tmp").exists());
    let e = read_mesh(&d.join("nothing.node")).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e}");
}

const NODE: &str = "# sphere_10k: x y z f   (0-based)
# (this comment does not name columns)

4  3  2  1   # header
1  0.0 0.0 0.0   10  -1   1
2  1.0 0.0 0.0   20  -2   0
# a comment between points
3  0.0 1.0 0.0   30  -3   1

4  0.0 0.0 1.0   40  -4   0
";

const ELE: &str = "# tets
1 4 1
1   1 2 3 4   7.5
";

#[test]
fn tetgen_hand_written_one_based() {
    let m = pt(NODE, ELE).unwrap();
    assert_eq!(
        m.points,
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0]
        ]
    );
    assert_eq!(m.cells.tets().unwrap(), [[0, 1, 2, 3]]);
    // Two attributes but the comment names one: default names.
    assert_eq!(
        m.point_fields,
        vec![
            field("attr0", 1, vec![10.0, 20.0, 30.0, 40.0]),
            field("attr1", 1, vec![-1.0, -2.0, -3.0, -4.0])
        ]
    );
    assert_eq!(m.cell_fields, vec![field("region", 1, vec![7.5])]);
    // With one attribute the comment's name `f` is used.
    let one = NODE
        .replace("4  3  2  1", "4 3 1 0")
        .replace("  -1   1", "")
        .replace("  -2   0", "")
        .replace("  -3   1", "")
        .replace("  -4   0", "");
    let m = pt(&one, ELE).unwrap();
    assert_eq!(
        m.point_fields,
        vec![field("f", 1, vec![10.0, 20.0, 30.0, 40.0])]
    );
    // Two names in a comment naming two attributes.
    let two = format!("# x y z temp p_2\n{}", NODE);
    assert_eq!(pt(&two, ELE).unwrap().point_fields[1].name, "p_2");
    // Header with only two numbers, 0-based.
    let m = pt("2 3\n0 1 2 3\n1 4 5 6\n", "0 4\n").unwrap();
    assert_eq!((m.points.len(), m.cells.len()), (2, 0));
}

#[test]
fn tetgen_catalogue_of_broken_files() {
    let n = |from: &str, to: &str| {
        assert!(NODE.contains(from), "{from}");
        NODE.replacen(from, to, 1)
    };
    let e = |from: &str, to: &str| {
        assert!(ELE.contains(from), "{from}");
        ELE.replacen(from, to, 1)
    };
    let cases: Vec<(String, String, &str, Location, &[&str])> = vec![
        (
            n("3  0.0 1.0", "4  0.0 1.0"),
            ELE.into(),
            "m.node",
            Location::Line(8),
            &["point index 4, expected 3 (indices must be consecutive from 1)"],
        ),
        (
            n("1  0.0 0.0 0.0", "2  0.0 0.0 0.0"),
            ELE.into(),
            "m.node",
            Location::Line(5),
            &["first point index is 2; expected 0 or 1"],
        ),
        (
            n("4  3  2  1", "5  3  2  1"),
            ELE.into(),
            "m.node",
            Location::Line(10),
            &["expected 5 points, the file ends after 4"],
        ),
        (
            n("4  3  2  1", "3  3  2  1"),
            ELE.into(),
            "m.node",
            Location::Line(10),
            &["unexpected data after the 3 points"],
        ),
        (
            n("4  3  2  1", "4  2  2  1"),
            ELE.into(),
            "m.node",
            Location::Line(4),
            &["dimension is 2"],
        ),
        (
            n("4  3  2  1", "4  3  2  2"),
            ELE.into(),
            "m.node",
            Location::Line(4),
            &["expected a header"],
        ),
        (
            n("4  3  2  1", "4  3  3  1"),
            ELE.into(),
            "m.node",
            Location::Line(5),
            &["point line has 7 values, expected 8"],
        ),
        (
            n("20  -2", "20  x"),
            ELE.into(),
            "m.node",
            Location::Line(6),
            &["expected an attribute value, found \"x\""],
        ),
        (
            n("4  3  2  1", "-4  3  2  1"),
            ELE.into(),
            "m.node",
            Location::Line(4),
            &["expected the number of points, found \"-4\""],
        ),
        (
            NODE.into(),
            e("1   1 2 3 4", "1   1 2 3 5"),
            "m.ele",
            Location::Line(3),
            &["tetrahedron 1: node 5 does not exist (the .node file has nodes 1..=4)"],
        ),
        (
            NODE.into(),
            e("1   1 2 3 4", "1   0 2 3 4"),
            "m.ele",
            Location::Line(3),
            &["node 0 does not exist"],
        ),
        (
            NODE.into(),
            e("1   1 2 3 4", "1   -1 2 3 4"),
            "m.ele",
            Location::Line(3),
            &["node -1 does not exist"],
        ),
        (
            NODE.into(),
            e("1 4 1", "1 10 1"),
            "m.ele",
            Location::Line(2),
            &["10-node (quadratic) tetrahedra are not supported"],
        ),
        (
            NODE.into(),
            e("1 4 1", "1 4 0"),
            "m.ele",
            Location::Line(3),
            &["tetrahedron line has 6 values, expected 5"],
        ),
        (
            NODE.into(),
            e("1 4 1", "2 4 1"),
            "m.ele",
            Location::Line(3),
            &["expected 2 tetrahedra, the file ends after 1"],
        ),
        (
            NODE.into(),
            e("1   1 2", "5   1 2"),
            "m.ele",
            Location::Line(3),
            &["first tetrahedron index is 5"],
        ),
        (
            NODE.into(),
            "# nothing\n".into(),
            "m.ele",
            Location::None,
            &["empty .ele file"],
        ),
        (
            String::new(),
            ELE.into(),
            "m.node",
            Location::None,
            &["m.node: empty .node file"],
        ),
    ];
    for (node, ele, file, loc, parts) in cases {
        let (l, m) = parse_err(pt(&node, &ele));
        assert!(m.starts_with(file), "{m}");
        assert_contains(&m, parts);
        assert_eq!(l, loc, "{m}");
    }
    // Invalid UTF-8 names the byte offset in the right file.
    let mut b = ELE.as_bytes().to_vec();
    b[3] = 0xfe;
    let r = tetgen::parse_tetgen(NODE.as_bytes(), &b, Path::new("m.node"), Path::new("m.ele"));
    let (l, m) = parse_err(r);
    assert_eq!(l, Location::Byte(3));
    assert!(m.starts_with("m.ele: byte 3:"), "{m}");
}

#[test]
fn tetgen_huge_claims_and_truncations() {
    let m = msg(pt("1000000000000 3 0 0\n0 0 0 0\n", "0 4 0\n"));
    assert_contains(&m, &["line 1: the header claims 1000000000000 points"]);
    let m = msg(pt("0 3 1000000000000 0\n", "0 4 0\n"));
    assert_contains(&m, &["1000000000000 attributes"]);
    let m = msg(pt(NODE, "1000000000000 4 0\n"));
    assert_contains(
        &m,
        &["m.ele: line 1: the header claims 1000000000000 tetrahedra"],
    );
    let (node, ele) = tetgen::to_tetgen_bytes(&grid(3));
    let e = |b: &[u8]| tetgen::parse_tetgen(b, &ele, Path::new("a.node"), Path::new("a.ele"));
    assert!(truncations(&node, 0, e) > 600);
    let n = |b: &[u8]| tetgen::parse_tetgen(&node, b, Path::new("a.node"), Path::new("a.ele"));
    assert!(truncations(&ele, 0, n) > 600);
}

// ---------------------------------------------------------------- random mutations

mod mutations {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(mutation_config())]

        #[test]
        fn tetgen_parser_never_panics(which in 0usize..2, e in edits()) {
            let (node, ele) = tetgen::to_tetgen_bytes(&tetgen_cube());
            let p = (Path::new("a.node"), Path::new("a.ele"));
            let _ = if which == 0 {
                tetgen::parse_tetgen(&mutate(&node, &e), &ele, p.0, p.1)
            } else {
                tetgen::parse_tetgen(&node, &mutate(&ele, &e), p.0, p.1)
            };
            let _ = pt(&String::from_utf8_lossy(&mutate(NODE.as_bytes(), &e)), ELE);
        }
    }
}

// --------------------------------------------- the error catalogue through the real binary

#[test]
fn tetgen_errors() {
    let (n, e) = (TET_NODE, TET_ELE);
    let node = || n.as_bytes().to_vec();
    let ele = || e.as_bytes().to_vec();
    let cases = vec![
        tetgen_case(
            "truncated-node",
            first_lines(n, 4),
            ele(),
            "t.node",
            &[
                "t.node",
                "line 4",
                "expected 4 points, the file ends after 2",
            ],
        ),
        tetgen_case(
            "truncated-ele",
            node(),
            b"3 4 0 # three tetrahedra claimed, two given\n0 0 1 2 3\n1 0 1 2 3\n".to_vec(),
            "t.ele",
            &[
                "t.ele",
                "line 3",
                "expected 3 tetrahedra, the file ends after 2",
            ],
        ),
        tetgen_case(
            "wrong-count",
            b"5 3 1 0\n0 0 0 0 0\n1 1 0 0 1\n2 0 1 0 0.5\n3 0 0 1 0.25\n".to_vec(),
            ele(),
            "t.node",
            &[
                "t.node",
                "line 5",
                "expected 5 points, the file ends after 4",
            ],
        ),
        tetgen_case(
            "index-out-of-range",
            node(),
            edit(e, "0 0 1 2 3", "0 0 1 2 4"),
            "t.ele",
            &["t.ele", "line 2", "node 4 does not exist", "nodes 0..=3"],
        ),
        tetgen_case(
            "negative-index",
            node(),
            edit(e, "0 0 1 2 3", "0 0 1 -2 3"),
            "t",
            &["t.ele", "line 2", "node -2 does not exist"],
        ),
        tetgen_case(
            "nan-coordinate",
            edit(n, "2 0 1 0 0.5", "2 0 nan 0 0.5"),
            ele(),
            "t.ele",
            &["t.ele", "first point 2", "NaN"],
        ),
        nan_case(tetgen_case(
            "nan-attribute",
            edit(n, "2 0 1 0 0.5", "2 0 1 0 NaN"),
            ele(),
            "t.node",
            &["t.node", "point field 'f'", "first at point 2"],
        )),
        tetgen_case(
            "zero-points",
            b"0 3 1 0\n".to_vec(),
            ele(),
            "t.ele",
            &[
                "t.ele",
                "line 2",
                "node 0 does not exist (the .node file has no nodes)",
            ],
        ),
        tetgen_case(
            "zero-tets",
            node(),
            b"0 4 0\n".to_vec(),
            "t.node",
            &["t.node", "no tetrahedra"],
        ),
        tetgen_case(
            "negative-count",
            edit(n, "4 3 1 0", "-4 3 1 0"),
            ele(),
            "t.node",
            &[
                "t.node",
                "line 2",
                "expected the number of points, found \"-4\"",
            ],
        ),
        tetgen_case(
            "dimension-2",
            edit(n, "4 3 1 0", "4 2 1 0"),
            ele(),
            "t.node",
            &["t.node", "line 2", "dimension is 2"],
        ),
        tetgen_case(
            "quadratic-tets",
            node(),
            b"1 10 0\n0 0 1 2 3 0 1 2 3 0 1\n".to_vec(),
            "t.ele",
            &["t.ele", "line 1", "10-node (quadratic)"],
        ),
        tetgen_case(
            "invalid-utf8",
            [&n.as_bytes()[..20], b"\xff", &n.as_bytes()[20..]].concat(),
            ele(),
            "t.node",
            &["t.node", "byte 20", "UTF-8"],
        ),
        tetgen_case(
            "huge-claim",
            edit(n, "4 3 1 0", "1000000000000 3 1 0"),
            ele(),
            "t.node",
            &["t.node", "line 2", "more than the file can hold"],
        ),
        MeshCase {
            name: "missing-ele",
            files: vec![("t.node", node())],
            arg: "t.node",
            expect: vec!["t.ele"],
            info_ok: false,
        },
    ];
    assert_no_failures(run_mesh_cases("tetgen", cases));
}
