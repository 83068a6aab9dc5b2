//! The error catalogue through the real binary, legacy VTK `.vtk` files (ASCII and
//! binary): truncated, wrong counts, ids out of range, NaN values, non-tet cells, empty
//! meshes, invalid UTF-8, huge claims and datasets other than UNSTRUCTURED_GRID. Every case
//! goes through `tetcast info` and `tetcast render`: exit code 2, exactly one line on stderr
//! starting with `tetcast: error:`, naming the file and the place (line or byte offset) and
//! saying what was expected; "panicked" nowhere; a failed render leaves no output file.
//! The shared machinery and the base files are in `tests/common/catalogue.rs`.

use crate::common;

use common::catalogue::*;

#[test]
fn vtk_errors() {
    let b = TET_VTK;
    let binary = tetcast::io::vtk_legacy::to_vtk_bytes(&one_tet(), true);
    let cases = vec![
        case(
            "truncated",
            "truncated.vtk",
            first_lines(b, 8),
            &["line 9", "POINTS: expected 12 values"],
        ),
        case(
            "truncated-binary",
            "truncated-binary.vtk",
            binary[..95 + 40].to_vec(),
            &[
                "byte 95",
                "POINTS needs 96 bytes of binary data but only 40 remain",
            ],
        ),
        case(
            "wrong-count",
            "count.vtk",
            edit(b, "CELLS 1 5", "CELLS 2 10"),
            &["line 12", "CELLS", "\"CELL_TYPES\""],
        ),
        case(
            "index-out-of-range",
            "range.vtk",
            edit(b, "4 0 1 2 3", "4 0 1 2 9"),
            &["line 10", "id 9, outside 0..4"],
        ),
        case(
            "negative-index",
            "negative.vtk",
            edit(b, "4 0 1 2 3", "4 0 -1 2 3"),
            &["line 10", "id -1, outside 0..4"],
        ),
        case(
            "nan-coordinate",
            "nan.vtk",
            edit(b, "\n0 1 0\n", "\n0 nan 0\n"),
            &["first point 2", "NaN"],
        ),
        nan_case(case(
            "nan-field",
            "nanfield.vtk",
            edit(b, "0 1 0.5 0.25", "0 1 NaN 0.25"),
            &["point field 'f'", "first at point 2"],
        )),
        case(
            "hexahedron",
            "hex.vtk",
            edit(b, "\n10\n", "\n12\n"),
            &["line 12", "type 12 (hexahedron)"],
        ),
        case(
            "negative-count",
            "negcount.vtk",
            edit(b, "POINTS 4 double", "POINTS -4 double"),
            &["line 5", "expected the number of points, found \"-4\""],
        ),
        case(
            "empty-mesh",
            "empty.vtk",
            edit(
                b,
                "CELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n",
                "CELLS 0 0\nCELL_TYPES 0\n",
            ),
            &["no tetrahedra"],
        ),
        case(
            "invalid-utf8",
            "utf8.vtk",
            [&b.as_bytes()[..31], b"\xff", &b.as_bytes()[31..]].concat(),
            &["byte 31", "UTF-8"],
        ),
        case(
            "huge-claim",
            "huge.vtk",
            edit(b, "POINTS 4 double", "POINTS 1000000000000 double"),
            &["line 10", "POINTS: value 12 is \"CELLS\""],
        ),
        case(
            "not-unstructured",
            "grid.vtk",
            edit(b, "UNSTRUCTURED_GRID", "POLYDATA"),
            &["line 4", "only UNSTRUCTURED_GRID"],
        ),
    ];
    assert_no_failures(run_mesh_cases("vtk", cases));
}
