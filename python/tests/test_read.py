"""tetcast.read on the committed files, and renders equal to the command line's."""

import numpy as np
import pytest

import tetcast
from conftest import DATA, MESHES, load_json, run_cli

FILES = [
    (MESHES / "sphere_5k.vtu", 1179, 5109),
    (MESHES / "cavity.vtu", None, None),
    (MESHES / "cavity.ele", None, None),
    (MESHES / "two_spheres.vtu", None, None),
    (MESHES / "torus_8k.vtu", None, None),
    (DATA / "vtu" / "mixed_ascii.vtu", None, None),
    (DATA / "vtu" / "mixed_lz4.vtu", None, None),
    (DATA / "vtu" / "mixed_lzma.vtu", None, None),
    (DATA / "pvtu" / "box.pvtu", None, None),
    (DATA / "legacy" / "ug_ascii.vtk", None, None),
    (DATA / "legacy" / "ug_binary.vtk", None, None),
    (DATA / "gmsh" / "mixed_41.msh", None, None),
    (DATA / "gmsh" / "mixed_22_bin.msh", None, None),
    (DATA / "gmsh" / "pyramids13.msh", None, None),
    (DATA / "exodus" / "ioss_a.exo", None, None),
]


@pytest.mark.parametrize("path,points,tets", FILES, ids=lambda x: getattr(x, "name", None))
def test_read_committed_files(path, points, tets):
    m = tetcast.read(path)
    assert m.num_tets > 0 and m.num_points > 0
    if points is not None:
        assert (m.num_points, m.num_tets) == (points, tets)
    lo, hi = m.bounds
    assert all(a < b for a, b in zip(lo, hi))
    img = m.render(m.default_scene(size=(24, 24)))
    assert img.shape == (24, 24, 4) and img[..., 3].max() > 0
    for f in m.fields:
        v = m.field(f["name"], f["association"])
        n = m.num_points if f["association"] == "point" else m.num_cells
        assert v.shape == ((n,) if f["components"] == 1 else (n, f["components"]))


def test_read_mixed_cells_counts_and_pathlike():
    m = tetcast.read(str(DATA / "vtu" / "mixed_ascii.vtu"))
    assert m.num_tets > m.num_cells  # hexahedra, wedges, … split into tets


def test_read_errors(tmp_path):
    missing = tmp_path / "none.vtu"
    with pytest.raises(OSError) as e:
        tetcast.read(missing)
    assert str(e.value) == f"{missing}: No such file or directory (os error 2)"
    bad = tmp_path / "bad.vtu"
    bad.write_text("<VTKFile type='UnstructuredGrid'><UnstructuredGrid><Piece NumberOfPoints='1e12'")
    with pytest.raises(ValueError) as e:
        tetcast.read(bad)
    assert str(e.value).startswith(f"{bad}")
    # A directory is the operating system's error, whatever its name ends in.
    for d in [tmp_path, tmp_path / "dir.vtu"]:
        d.mkdir(exist_ok=True)
        with pytest.raises(IsADirectoryError) as e:
            tetcast.read(d)
        assert str(e.value) == f"{d}: is a directory"
    with pytest.raises(ValueError) as e:
        tetcast.read(tmp_path / "x.txt")
    assert "unknown mesh file type" in str(e.value)
    with pytest.raises(ValueError) as e:
        tetcast.read(MESHES / "sphere_5k.vtu", time_step=2)
    assert str(e.value).endswith("sphere_5k.vtu has no time steps")


def test_render_equals_cli_raw(tetcast_bin, tmp_path):
    """The same scene through the CLI's --raw and through the module: max |diff| <= 1e-6
    (the same code path: in practice bitwise)."""
    mesh = MESHES / "sphere_5k.vtu"
    scene_path = MESHES / "sphere_5k.scene.json"
    raw = tmp_path / "cli.npy"
    png = tmp_path / "cli.png"
    run_cli(tetcast_bin, "render", mesh, "--scene", scene_path, "-o", png, "--raw", raw, "-q")
    cli = np.load(raw)
    m = tetcast.read(mesh)
    scene = load_json(scene_path)
    img = m.render(scene)
    assert img.shape == cli.shape
    assert np.max(np.abs(img - cli)) <= 1e-6
    # to_png over the scene's background writes the CLI's PNG byte for byte.
    ours = tmp_path / "py.png"
    tetcast.to_png(ours, img, background=scene.get("background", (0, 0, 0, 1)))
    assert ours.read_bytes() == png.read_bytes()


def test_default_scene_equals_cli(tetcast_bin, tmp_path):
    """No scene: the module's default scene is the CLI's (tetcast scene), and so is the image."""
    mesh = MESHES / "torus_8k.vtu"
    raw = tmp_path / "cli.npy"
    run_cli(tetcast_bin, "render", mesh, "-o", tmp_path / "cli.png", "--raw", raw, "-q")
    m = tetcast.read(mesh)
    assert np.max(np.abs(m.render() - np.load(raw))) <= 1e-6
    cli_scene = tmp_path / "s.json"
    run_cli(tetcast_bin, "scene", mesh, "-o", cli_scene)
    assert m.default_scene() == load_json(cli_scene)


def test_read_time_steps():
    path = DATA / "gmsh" / "mixed_41.msh"
    first = tetcast.read(path, time_step=0)
    last = tetcast.read(path)
    assert first.time_step == (0, 2, 0.5) and last.time_step == (1, 2, 1.5)
    assert first.fields[0]["range"] == (0.0, 7.0) and last.fields[0]["range"] == (0.0, 14.0)
    # Step 0's values set on the last step's mesh: the same as reading step 0.
    last.set_field("f", first.field("f"))
    s = first.default_scene(size=(32, 32))
    assert np.array_equal(last.render(s), first.render(s))
    with pytest.raises(ValueError) as e:
        tetcast.read(path, time_step=5)
    assert str(e.value) == f"{path}: time step 5 asked for, but the file has 2 (0..1)"
