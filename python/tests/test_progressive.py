"""Adaptive sampling and the progressive callback through the Python module."""

import numpy as np
import pytest

import tetcast
from conftest import cube_tets, scene_for


def _mesh():
    pts, tets = cube_tets(6, jitter=0.2)
    m = tetcast.Mesh(pts, tets)
    m.add_point_field("f", np.sin(3 * pts[:, 0]) * 0.5 + pts[:, 1] * 0.5)
    return m


@pytest.mark.parametrize("tolerance", [0.0, 0.01])
def test_progress_rounds_end_with_the_returned_image(tolerance):
    m = _mesh()
    s = scene_for("f", size=96)
    s["sampling"] = {"mode": "adaptive", "tolerance": tolerance, "initial_spacing": 8}
    seen = []

    def progress(img, rnd, last):
        assert img.shape == (96, 96, 4) and img.dtype == np.float32
        seen.append((rnd, last, img.copy()))

    out = m.render(s, progress=progress)
    assert len(seen) >= 3
    assert [r for r, _, _ in seen] == sorted(r for r, _, _ in seen)
    assert [last for _, last, _ in seen] == [False] * (len(seen) - 1) + [True]
    assert np.array_equal(seen[-1][2], out)
    full = m.render(scene_for("f", size=96))
    if tolerance == 0.0:
        assert np.array_equal(out, full), "tolerance 0 is the full render"
    else:
        assert np.abs(out - full).max(axis=2).mean() <= tolerance / 10


def test_progress_exception_stops_the_render():
    m = _mesh()
    s = scene_for("f", size=96)
    s["sampling"] = {"mode": "adaptive", "tolerance": 0.0}
    calls = []

    def progress(img, rnd, last):
        calls.append(rnd)
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        m.render(s, progress=progress)
    assert calls == [0]
    with pytest.raises(TypeError, match="progress"):
        m.render(s, progress=3)


def test_rays_and_pixels_are_reported():
    m = _mesh()
    s = scene_for("f", size=64)
    s["sampling"] = {"mode": "adaptive", "tolerance": 0.05}
    r = m._m.render(tetcast._scene_json(s), False, False, None)
    assert r["pixels"] == 64 * 64 and 0 < r["rays"] < r["pixels"]


def test_depth_input_ends_rays_transparently():
    m = _mesh()
    s = scene_for("f", size=48)
    full = m.render(s, outputs=["rgba", "depth"])
    # A depth input far behind everything changes nothing; one at half the depth of the
    # nearest volume leaves nothing visible; one inside the volume makes it fainter.
    far = np.full((48, 48), 1e6, dtype=np.float32)
    assert np.array_equal(m.render(s, depth_in=far), full["rgba"])
    near = np.full((48, 48), 1e-3, dtype=np.float64)
    assert np.all(m.render(s, depth_in=near) == 0)
    t = np.nanmin(full["depth"])
    mid = np.where(np.isnan(full["depth"]), np.inf, full["depth"]).astype(np.float32)
    out = m.render(s, depth_in=mid)
    assert out[..., 3].sum() < full["rgba"][..., 3].sum() and t > 0
    with pytest.raises(ValueError, match="depth_in"):
        m.render(s, depth_in=np.ones((47, 48), dtype=np.float32))
    with pytest.raises(ValueError, match="depth_in"):
        m.render(s, depth_in=np.ones(48 * 48, dtype=np.float32))
    with pytest.raises(ValueError, match="depth_in"):
        m.render(s, depth_in=-np.ones((48, 48), dtype=np.float32))
