"""Partial scenes and the keyword API: tetcast.render(mesh, scalars=, cmap=, clim=, ...)
gives the image of the equivalent complete scene dict, bit for bit; a partial dict is the
automatic scene with its keys merged over it; default_scene's size; PyVista's active
scalars decide the default field."""

import copy

import numpy as np
import pytest

import tetcast
from conftest import cube_tets


def err(exc, fn):
    with pytest.raises(exc) as e:
        fn()
    msg = str(e.value)
    assert "\n" not in msg and msg, msg
    return msg


def two_field_mesh():
    pts, tets = cube_tets(4, jitter=0.2)
    m = tetcast.Mesh(pts, tets)
    m.add_point_field("f", pts[:, 2])
    m.add_point_field("g", np.sin(3 * pts[:, 0]) * 0.5 + 0.5)
    return m


def same(a, b):
    """Equal bit for bit (NaN included), same shape and dtype."""
    assert a.shape == b.shape and a.dtype == b.dtype
    assert np.array_equal(a.view(np.uint32), b.view(np.uint32))


def test_keywords_equal_the_equivalent_scene_dict():
    m = two_field_mesh()
    full = m.default_scene(field="g", size=(40, 30))
    tf = full["transfer_function"]
    tf.pop("file", None)
    tf.pop("points", None)
    tf.pop("color", None)
    tf.pop("opacity", None)
    tf.update(preset="Viridis (matplotlib)", range=[0.2, 0.8], opacity_ramp=[0.1, 0.7])
    full["background"] = [1.0, 1.0, 1.0]
    full["camera"].update(eye=[2.5, -1.5, 2.0], target=[0.5, 0.5, 0.5], up=[0.0, 0.0, 1.0])
    want = m.render(full)
    assert want.shape == (30, 40, 4) and want[..., 3].max() > 0.05
    kw = dict(
        scalars="g",
        cmap="Viridis (matplotlib)",
        clim=(0.2, 0.8),
        opacity=(0.1, 0.7),
        size=(40, 30),
        background="white",
    )
    # The camera as a dict of keys and as PyVista's camera_position.
    for camera in [
        {"eye": [2.5, -1.5, 2.0], "target": [0.5, 0.5, 0.5], "up": [0, 0, 1]},
        [(2.5, -1.5, 2.0), (0.5, 0.5, 0.5), (0.0, 0.0, 1.0)],
    ]:
        same(tetcast.render(m, camera=camera, **kw), want)
        same(m.render(camera=camera, **kw), want)
    # Mesh.scene gives the complete scene the keywords make; it renders the same.
    resolved = m.scene(camera=camera, **kw)
    assert resolved["field"] == "g" and resolved["background"] == [1.0, 1.0, 1.0]
    assert resolved["transfer_function"]["range"] == [0.2, 0.8]
    same(m.render(resolved), want)
    # One opacity is a flat ramp; mode and the PNG of the keywords.
    flat = copy.deepcopy(full)
    flat["transfer_function"]["opacity_ramp"] = [0.3, 0.3]
    flat["mode"] = "mip"
    kw.update(opacity=0.3, mode="mip", camera=camera)
    same(tetcast.render(m, **kw), m.render(flat))
    assert m.png(**kw) == m.png(flat)


def test_a_partial_dict_is_the_automatic_scene_with_its_keys():
    m = two_field_mesh()
    auto = m.default_scene()
    assert auto["field"] == "f" and auto["image"] == {"width": 512, "height": 512}
    part = {"field": "g", "image": {"width": 48, "height": 36}, "mode": "mip"}
    full = m.default_scene(field="g")
    full.update(image={"width": 48, "height": 36}, mode="mip")
    same(m.render(part), m.render(full))
    same(tetcast.render(m, scene=part), m.render(full))
    # Keywords go over the partial scene: size over its image, clim over the range.
    full2 = copy.deepcopy(full)
    full2["image"] = {"width": 20, "height": 20}
    full2["camera"] = m.default_scene(field="g", size=20)["camera"]
    full2["transfer_function"]["range"] = [0.0, 0.5]
    same(tetcast.render(m, scene=part, size=20, clim=[0, 0.5]), m.render(full2))
    # The empty dict is the automatic scene; JSON text works as a dict does.
    small = {"image": {"width": 24, "height": 24}}
    a = m.default_scene()
    a["image"] = small["image"]
    same(m.render(small), m.render(a))
    same(m.render('{"image": {"width": 24, "height": 24}}'), m.render(a))
    # A key set to null removes it (RFC 7396).
    assert "background" not in m.scene({"background": None})
    assert m.scene({})["background"] == auto["background"]


def test_default_scene_size_int_or_pair():
    m = two_field_mesh()
    assert tetcast.default_scene(m)["image"] == {"width": 512, "height": 512}
    assert tetcast.default_scene(m, 64)["image"] == {"width": 64, "height": 64}
    assert tetcast.default_scene(m, size=(64, 32))["image"] == {"width": 64, "height": 32}
    assert tetcast.default_scene(m, np.int32(16))["image"] == {"width": 16, "height": 16}
    assert tetcast.default_scene(m, 64) == m.default_scene(size=64)
    for bad in [0, (0, 4), (4, tetcast.MAX_IMAGE_SIDE + 1), -3]:
        assert "pixels per side" in err(ValueError, lambda: tetcast.default_scene(m, bad))
    for bad in ["64", (1, 2, 3), 2.5, True]:
        assert "[width, height]" in err(ValueError, lambda: tetcast.default_scene(m, bad))
    assert "expected a tetcast.Mesh" in err(TypeError, lambda: tetcast.default_scene(3))


def test_active_scalars_decide_the_default_field():
    m = two_field_mesh()
    assert m.active_scalars is None and m.default_scene()["field"] == "f"
    m.set_active_scalars("g")
    assert m.active_scalars == "g" and m.default_scene()["field"] == "g"
    same(m.render({"image": {"width": 16, "height": 16}}), m.render(m.default_scene(field="g", size=16)))
    assert "no field named 'nope'" in err(ValueError, lambda: m.set_active_scalars("nope"))
    m.set_active_scalars(None)
    assert m.active_scalars is None and m.default_scene()["field"] == "f"


def test_bad_keywords_are_one_line_value_errors():
    m = two_field_mesh()
    cases = [
        (dict(scalars="nope"), "nope"),
        (dict(scalars=3), "scalars"),
        (dict(cmap=""), "cmap"),
        (dict(cmap="No Such Map"), "No Such Map"),
        (dict(clim=(1, 0)), "clim"),
        (dict(clim=(0, float("nan"))), "clim"),
        (dict(clim=3), "clim"),
        (dict(opacity=1.5), "opacity"),
        (dict(opacity=(0, 1, 2)), "opacity"),
        (dict(mode="sideways"), "mode"),
        (dict(camera="iso"), "camera"),
        (dict(camera=[(1, 2), (0, 0, 0), (0, 0, 1)]), "camera"),
        (dict(background="mauve"), "background"),
        (dict(background=(1, 2, 0)), "background"),
        (dict(size=(0, 10)), "size"),
        (dict(unit_distance=0), "unit_distance"),
        (dict(isovalue=[]), "isovalue"),
        (dict(shading="yes"), "shading"),
        (dict(view="up"), "view"),
        (dict(backend="tpu"), "backend"),
    ]
    for kw, part in cases:
        msg = err(ValueError, lambda: tetcast.render(m, **{"size": 8, **kw}))
        assert part in msg, (kw, msg)
    assert "unknown keyword 'colour'" in err(TypeError, lambda: m.png(colour="red"))
    assert "expected a tetcast.Mesh" in err(TypeError, lambda: tetcast.render([1, 2]))


def test_from_pyvista_takes_the_active_scalars():
    pv = pytest.importorskip("pyvista", reason="pyvista is not installed (python/ci.sh installs it)")
    pts, tets = cube_tets(3)
    cells = np.hstack([np.full((len(tets), 1), 4), tets]).ravel()
    types = np.full(len(tets), pv.CellType.TETRA, dtype=np.uint8)
    grid = pv.UnstructuredGrid(cells, types, pts)
    grid.point_data["a"] = pts[:, 0]
    grid.point_data["b"] = pts[:, 1] * pts[:, 2]
    grid.cell_data["c"] = np.linspace(0, 1, len(tets))
    grid.set_active_scalars("b", preference="point")
    assert grid.active_scalars_name == "b"
    m = tetcast.from_pyvista(grid)
    assert m.active_scalars == "b" and m.default_scene()["field"] == "b"
    scene = {"image": {"width": 24, "height": 24}}
    # (A square image: the automatic camera of 24 x 24 is that of the 512 x 512 scene.)
    same(tetcast.render(grid, scene=scene), m.render(m.default_scene(field="b", size=24)))
    # Cell data active: the cell field.
    grid.set_active_scalars("c", preference="cell")
    assert tetcast.from_pyvista(grid).default_scene()["field"] == "c"
    # A scene or keyword naming a field wins over the active scalars.
    same(tetcast.render(grid, scalars="a", size=16), m.render(m.default_scene(field="a", size=16)))


def test_backend_keyword():
    """backend= sets the scene's "backend": cpu and auto give the CPU's image bit for bit in
    a module built without the GPU backend; gpu is a one-line error naming the key."""
    m = two_field_mesh()
    base = tetcast.render(m, size=16)
    same(tetcast.render(m, size=16, backend="cpu"), base)
    same(m.render(size=16, backend="CPU"), base)
    assert m.scene(size=16, backend="auto")["backend"] == "auto"
    if not tetcast.has_gpu():
        same(tetcast.render(m, size=16, backend="auto"), base)
        msg = err(ValueError, lambda: tetcast.render(m, size=16, backend="gpu"))
        assert "backend" in msg and "--features gpu" in msg, msg
