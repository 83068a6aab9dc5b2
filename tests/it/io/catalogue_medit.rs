//! The error catalogue through the real binary, Medit `.mesh` / `.meshb` files and the
//! `.sol` beside them: truncated (ASCII and binary), wrong counts, vertex ids out of range,
//! NaN coordinates, 2-D meshes, unsupported cells, empty meshes, huge claims, files that
//! are not Medit files, bad binary versions and solutions that do not fit the mesh. Every
//! case goes through `tetcast info` and `tetcast render`: exit code 2, exactly one line on
//! stderr starting with `tetcast: error:`, naming the file and the place (line or byte
//! offset) and saying what was expected; "panicked" nowhere; a failed render leaves no
//! output file. The shared machinery is in `tests/common/catalogue.rs`.

use crate::common;

use common::catalogue::*;

/// One tetrahedron; line numbers in the cases refer to this text.
const TET_MESH: &str = "MeshVersionFormatted 2
Dimension 3
Vertices
4
0 0 0 0
1 0 0 0
0 1 0 0
0 0 1 0
Tetrahedra
1
1 2 3 4 1
End
";

#[test]
fn medit_errors() {
    let b = TET_MESH;
    let raw = tetcast::io::medit::parse_medit(b.as_bytes(), "t.mesh".as_ref()).unwrap();
    // Version 2: Dimension 8..20, Vertices 20..144 (position at 24), Tetrahedra 144..176.
    let binary = tetcast::io::medit::to_meshb_bytes(&raw, 2);
    assert_eq!(binary.len(), 184);
    let mut bad_version = binary.clone();
    bad_version[4] = 7;
    let bad_sol = "MeshVersionFormatted 2\nDimension 3\nSolAtVertices\n3\n1 1\n0\n1\n2\nEnd\n";
    let cases = vec![
        case(
            "truncated",
            "truncated.mesh",
            first_lines(b, 8),
            &["line 9", "the file ends without End"],
        ),
        case(
            "truncated-binary",
            "truncated.meshb",
            binary[..100].to_vec(),
            &[
                "byte 24",
                "Vertices: the next keyword's position 144 is outside 28..=100",
            ],
        ),
        case(
            "wrong-count",
            "count.mesh",
            edit(b, "Vertices\n4\n", "Vertices\n5\n"),
            &[
                "line 9",
                "Vertices: vertex 5: expected x, found \"Tetrahedra\"",
            ],
        ),
        case(
            "count-too-small",
            "small.mesh",
            edit(b, "Vertices\n4\n", "Vertices\n3\n"),
            &["line 8", "expected a keyword, found \"0\""],
        ),
        case(
            "index-out-of-range",
            "range.mesh",
            edit(b, "1 2 3 4 1", "1 2 3 9 1"),
            &["line 11", "tetrahedron 1 has vertex id 9, outside 1..=4"],
        ),
        case(
            "negative-index",
            "negative.mesh",
            edit(b, "1 2 3 4 1", "1 -2 3 4 1"),
            &["line 11", "tetrahedron 1 has vertex id -2"],
        ),
        case(
            "nan-coordinate",
            "nan.mesh",
            edit(b, "\n0 1 0 0\n", "\n0 nan 0 0\n"),
            &["first point 2", "NaN"],
        ),
        case(
            "two-dimensional",
            "flat.mesh",
            edit(b, "Dimension 3", "Dimension 2"),
            &["line 2", "Dimension 2: this is a 2-D mesh"],
        ),
        case(
            "high-order-hexahedra",
            "q2.mesh",
            edit(b, "Tetrahedra\n1\n1 2 3 4 1", "HexahedraQ2\n0"),
            &["line 9", "HexahedraQ2 are not supported"],
        ),
        case(
            "empty-mesh",
            "empty.mesh",
            edit(b, "Tetrahedra\n1\n1 2 3 4 1", "Tetrahedra\n0"),
            &["no tetrahedra"],
        ),
        case(
            "huge-claim",
            "huge.mesh",
            edit(b, "Vertices\n4\n", "Vertices\n1000000000000\n"),
            &[
                "line 4",
                "1000000000000 lines of 3 reals and 1 integer cannot fit",
            ],
        ),
        case(
            "huge-claim-binary",
            "huge.meshb",
            {
                let mut x = binary.clone();
                x[28..32].copy_from_slice(&2_000_000_000i32.to_le_bytes());
                x
            },
            &[
                "byte 28",
                "2000000000 lines of 3 reals and 1 integer cannot fit",
            ],
        ),
        case(
            "not-medit",
            "other.mesh",
            b"solid cube\nfacet normal 0 0 1\n".to_vec(),
            &["line 1", "not a Medit file: expected MeshVersionFormatted"],
        ),
        case(
            "not-binary",
            "text.meshb",
            b.as_bytes().to_vec(),
            &["byte 0", "not a binary Medit file"],
        ),
        case(
            "bad-binary-version",
            "version.meshb",
            bad_version,
            &["byte 4", "binary version 7; expected 1, 2, 3 or 4"],
        ),
        MeshCase {
            name: "solution-count",
            files: vec![
                ("t.mesh", b.as_bytes().to_vec()),
                ("t.sol", bad_sol.as_bytes().to_vec()),
            ],
            arg: "t.mesh",
            expect: vec![
                "t.sol: line 3",
                "SolAtVertices has 3 lines, but the mesh",
                "t.mesh has 4 vertices",
            ],
            info_ok: false,
        },
    ];
    assert_no_failures(run_mesh_cases("medit", cases));
}
