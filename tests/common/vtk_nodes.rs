//! Node orders of VTK's quadratic cells, as the VTK cell documentation gives them, for tests
//! that check readers' node orders (independent of `src/mesh/cells.rs`).

use tetcast::mesh::cells::vtk;

/// For each VTK quadratic kind: the number of corners, and (corner a, corner b) of each
/// mid-edge node after the corners, from the VTK cell documentation (the tests' own table,
/// independent of the library's).
pub fn mid_edges(t: u8) -> (usize, &'static [(usize, usize)]) {
    match t {
        vtk::QUADRATIC_HEXAHEDRON | vtk::TRIQUADRATIC_HEXAHEDRON => (
            8,
            &[
                (0, 1),
                (1, 2),
                (2, 3),
                (3, 0),
                (4, 5),
                (5, 6),
                (6, 7),
                (7, 4),
                (0, 4),
                (1, 5),
                (2, 6),
                (3, 7),
            ],
        ),
        vtk::QUADRATIC_WEDGE | vtk::BIQUADRATIC_QUADRATIC_WEDGE => (
            6,
            &[
                (0, 1),
                (1, 2),
                (2, 0),
                (3, 4),
                (4, 5),
                (5, 3),
                (0, 3),
                (1, 4),
                (2, 5),
            ],
        ),
        vtk::QUADRATIC_PYRAMID => (
            5,
            &[
                (0, 1),
                (1, 2),
                (2, 3),
                (3, 0),
                (0, 4),
                (1, 4),
                (2, 4),
                (3, 4),
            ],
        ),
        vtk::QUADRATIC_TETRA => (4, &[(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]),
        _ => (0, &[]),
    }
}
