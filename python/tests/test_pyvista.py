"""tetcast.from_pyvista: a grid of hexahedra, tets and a triangle renders like the same grid
written by PyVista to a .vtu and read with tetcast.read (bitwise)."""

import numpy as np
import pytest

import tetcast
from conftest import DATA

pv = pytest.importorskip("pyvista", reason="pyvista is not installed (python/ci.sh installs it)")


def mixed_grid():
    """2x2x2 hexahedra in [0,1]^3, a cube of 6 tets in [1.5,2.5]x[0,1]x[0,1], one triangle;
    a point field and a cell field (with a value for the triangle, which is skipped)."""
    g = np.arange(3) / 2.0
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    hp = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    idx = lambda i, j, k: (i * 3 + j) * 3 + k  # noqa: E731
    cells, types = [], []
    for i in range(2):
        for j in range(2):
            for k in range(2):
                # VTK hexahedron: bottom face counter-clockwise, then the top face.
                c = [idx(i, j, k), idx(i + 1, j, k), idx(i + 1, j + 1, k), idx(i, j + 1, k)]
                c += [v + 1 for v in c]
                cells += [8] + c
                types.append(pv.CellType.HEXAHEDRON)
    cube = np.array([[a, b, d] for a in (0, 1) for b in (0, 1) for d in (0, 1)], float)
    cp = cube + [1.5, 0, 0]
    base = len(hp)
    for a, b in ((4, 6), (4, 5), (2, 6), (2, 3), (1, 5), (1, 3)):
        cells += [4, base + 0, base + a, base + b, base + 7]
        types.append(pv.CellType.TETRA)
    cells += [3, 0, 1, 3]
    types.append(pv.CellType.TRIANGLE)
    points = np.vstack([hp, cp])
    grid = pv.UnstructuredGrid(np.array(cells), np.array(types, dtype=np.uint8), points)
    grid.point_data["f"] = np.sin(3 * points[:, 0]) * points[:, 1] + points[:, 2]
    grid.point_data["vec"] = points * [1.0, -2.0, 0.5]
    grid.cell_data["c"] = np.arange(grid.n_cells, dtype=np.float64)
    grid.cell_data["id32"] = np.arange(grid.n_cells, dtype=np.int32)
    return grid


SCENE = {
    "image": {"width": 64, "height": 48},
    "camera": {
        "projection": "perspective",
        "eye": [1.2, -3.5, 2.4],
        "target": [1.25, 0.5, 0.5],
        "up": [0, 0, 1],
        "fov_y_deg": 45,
    },
    "field": "f",
    "transfer_function": {"preset": "Viridis (matplotlib)", "opacity_ramp": [0.1, 0.9]},
}


def test_from_pyvista_equals_read_of_written_vtu(tmp_path):
    grid = mixed_grid()
    m = tetcast.from_pyvista(grid)
    assert m.num_points == 35 and m.num_cells == 14  # the triangle is skipped
    assert m.report["skipped"] is not None and "1" in m.report["skipped"]
    assert {f["name"] for f in m.fields} == {"f", "vec", "c", "id32"}
    path = tmp_path / "g.vtu"
    grid.save(path)
    r = tetcast.read(path)
    assert (r.num_points, r.num_cells, r.num_tets) == (m.num_points, m.num_cells, m.num_tets)
    for scene in (SCENE, dict(SCENE, field="c"), dict(SCENE, field="vec")):
        assert np.array_equal(m.render(scene), r.render(scene))
    # Cell field values in the caller's order of the kept cells (the triangle dropped).
    assert np.array_equal(m.field("c", "cell"), np.arange(14, dtype=np.float64))
    assert np.array_equal(m.field("f"), np.asarray(grid.point_data["f"]))
    # And a plain vtkUnstructuredGrid (wrapped by from_pyvista).
    from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid

    plain = vtkUnstructuredGrid()
    plain.DeepCopy(grid)
    assert not isinstance(plain, pv.DataSet)
    v = tetcast.from_pyvista(plain)
    assert np.array_equal(v.render(SCENE), m.render(SCENE))


def test_from_pyvista_of_a_read_file_equals_read():
    path = DATA / "vtu" / "mixed_ascii.vtu"
    grid = pv.read(path)
    m = tetcast.from_pyvista(grid)
    r = tetcast.read(path)
    assert (m.num_points, m.num_cells, m.num_tets) == (r.num_points, r.num_cells, r.num_tets)
    s = r.default_scene(size=(40, 40))
    assert np.array_equal(m.render(s), r.render(s))


def test_from_arrays_errors():
    pts = np.zeros((4, 3))
    with pytest.raises(ValueError) as e:
        tetcast._from_arrays(pts, [10], [0, 4], [0, 1, 2, 9])
    assert str(e.value) == "cell 0 vertex 3 has id 9, outside 0..4 (the number of points)"
    with pytest.raises(ValueError) as e:
        tetcast._from_arrays(pts, [12], [0, 4], [0, 1, 2, 3])
    assert str(e.value) == "cell 0 (hexahedron) has 4 vertex ids, expected 8"
    with pytest.raises(ValueError) as e:
        tetcast._from_arrays(pts, [42], [0, 4], [0, 1, 2, 3])
    assert str(e.value).startswith("cell 0 is a polyhedron (VTK type 42)")
    with pytest.raises(ValueError) as e:
        tetcast._from_arrays(pts, [99], [0, 4], [0, 1, 2, 3])
    assert str(e.value) == "cell 0 has unknown VTK type 99"
    with pytest.raises(ValueError) as e:
        tetcast._from_arrays(pts, [10], [0, 5], [0, 1, 2, 3])
    assert str(e.value).startswith("cells: offsets must start at 0 and end at")
    with pytest.raises(ValueError) as e:
        tetcast._from_arrays(pts, [10, 10], [0, 4], [0, 1, 2, 3])
    assert str(e.value).startswith("cells: 2 offsets for 2 cell types")
    with pytest.raises(ValueError) as e:
        tetcast._from_arrays(pts, [10, 10], [0, 9, 4], [0, 1, 2, 3])
    assert str(e.value) == (
        "cell 0: offsets 0 to 9 do not fit the connectivity of 4 ids (offsets must not decrease)"
    )
    with pytest.raises(ValueError) as e:
        tetcast._from_arrays(pts, [5, 10], [0, -3, 4], [0, 1, 2, 3])
    assert str(e.value).startswith("cell 0: offsets 0 to -3 do not fit")
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    with pytest.raises(ValueError) as e:
        tetcast._from_arrays(p, [10], [0, 4], [0, 1, 2, 3], cell_fields={"c": [1, 2]})
    assert str(e.value) == "cell field 'c': 2 values given, expected 1 cells x 1 components = 1"
    m = tetcast._from_arrays(p, [10], [0, 4], [0, 1, 2, 3], point_fields={"f": [0, 1, 2, 3]})
    assert m.num_tets == 1 and m.fields[0]["range"] == (0.0, 3.0)
