//! The error catalogue through the real binary, TetGen `.node`/`.ele` pairs (given by
//! either file or by their base name): truncated files, wrong counts, nodes that do not
//! exist, NaN values, empty meshes, a 2-D file, quadratic tets, invalid UTF-8, huge claims
//! and a missing `.ele`. Every case goes through `tetcast info` and `tetcast render`: exit
//! code 2, exactly one line on stderr starting with `tetcast: error:`, naming the file it
//! is about and the place (line or byte offset) and saying what was expected; "panicked"
//! nowhere; a failed render leaves no output file. The shared machinery and the base files
//! are in `tests/common/catalogue.rs`.

use crate::common;

use common::catalogue::*;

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
