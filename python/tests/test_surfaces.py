"""Opaque surfaces in a scene given as JSON: a surface's path is relative to the current
directory (the scene has no file), an absolute path works from anywhere."""

import numpy as np
import pytest

import tetcast
from conftest import cube_tets, scene_for


def _triangle_obj(path):
    # A triangle across the view, between the eye and the unit cube (outside the mesh).
    eye = np.array([2.2, -1.6, 1.9])
    f = np.array([0.5, 0.5, 0.5]) - eye
    f /= np.linalg.norm(f)
    u = np.cross(f, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    v = np.cross(u, f)
    c = eye + 0.4 * f
    lines = []
    for a in np.radians([90.0, 210.0, 330.0]):
        p = c + 0.3 * (np.cos(a) * u + np.sin(a) * v)
        lines.append("v %.17g %.17g %.17g" % tuple(float(x) for x in p))
    path.write_text("\n".join(lines) + "\nf 1 2 3\n")


def _mesh():
    pts, tets = cube_tets(3)
    m = tetcast.Mesh(pts, tets)
    m.add_point_field("f", pts[:, 0])
    return m


def test_a_surface_in_front_of_the_volume_shows_its_colour(tmp_path):
    _triangle_obj(tmp_path / "tri.obj")
    m = _mesh()
    s = scene_for("f", size=32)
    plain = m.render(s)
    s["surfaces"] = [{"path": str(tmp_path / "tri.obj"), "color": [0.9, 0.2, 0.1], "lighting": "none"}]
    rgba = m.render(s)
    # The centre pixels look at the triangle, with nothing in front of it.
    assert np.allclose(rgba[15:17, 15:17], np.float32([0.9, 0.2, 0.1, 1.0]), atol=1e-7)
    # The corners miss it: the volume alone.
    assert np.array_equal(rgba[0, 0], plain[0, 0])


def test_a_relative_surface_path_is_relative_to_the_current_directory(tmp_path, monkeypatch):
    _triangle_obj(tmp_path / "tri.obj")
    m = _mesh()
    s = scene_for("f", size=16)
    s["surfaces"] = [{"path": "tri.obj", "lighting": "none"}]
    monkeypatch.chdir(tmp_path)
    assert m.render(s)[8, 8, 3] == 1.0
    monkeypatch.chdir(tmp_path.parent)
    with pytest.raises(ValueError) as e:
        m.render(s)
    assert "at surfaces[0].path: tri.obj: No such file" in str(e.value)
