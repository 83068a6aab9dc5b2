//! The error catalogue through the real binary, Gmsh `.msh` files: truncated, wrong
//! counts, node tags that do not exist, non-tet elements, NaN values, empty meshes, huge
//! claims, invalid UTF-8 and unsupported versions. Every case goes through `tetcast info`
//! and `tetcast render`: exit code 2, exactly one line on stderr starting with
//! `tetcast: error:`, naming the file and the place (line or byte offset) and saying what
//! was expected; "panicked" nowhere; a failed render leaves no output file. The shared
//! machinery and the base files are in `tests/common/catalogue.rs`.

mod common;

use common::catalogue::*;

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
