"""Mesh from arrays, fields in the caller's order, errors with the library's messages."""

import numpy as np
import pytest

import tetcast
from conftest import cube_tets, scene_for, unit_tet


@pytest.mark.parametrize("pdtype", [np.float32, np.float64])
@pytest.mark.parametrize("tdtype", [np.int32, np.int64, np.uint64, np.uint32, np.int16])
def test_mesh_from_arrays_dtypes(pdtype, tdtype):
    pts, tets = cube_tets(3)
    m = tetcast.Mesh(pts.astype(pdtype), tets.astype(tdtype))
    assert m.num_points == len(pts) == 64
    assert m.num_tets == m.num_cells == len(tets) == 162
    lo, hi = m.bounds
    assert lo == (0.0, 0.0, 0.0) and hi == (1.0, 1.0, 1.0)
    r = m.report
    # Half of the Kuhn tets of cube_tets are given negatively oriented.
    assert r["inverted_fixed"] == 81 and r["zero_volume"] == 0 and r["convex"] is True
    assert r["total_volume"] == pytest.approx(1.0, abs=1e-12)
    assert m.fields == []


def test_strided_and_fortran_arrays_give_the_same_mesh():
    pts, tets = cube_tets(3, jitter=0.2)
    a = tetcast.Mesh(pts, tets)
    wide = np.zeros((len(pts), 6))
    wide[:, ::2] = pts  # every other column: strided
    b = tetcast.Mesh(wide[:, ::2], np.asfortranarray(tets))
    f = pts[:, 0] ** 2 + pts[:, 1]
    for m in (a, b):
        m.add_point_field("f", f)
    s = scene_for("f")
    assert np.array_equal(a.render(s), b.render(s))
    # Python lists work too.
    c = tetcast.Mesh(pts.tolist(), tets.tolist())
    c.add_point_field("f", f.tolist())
    assert np.array_equal(a.render(s), c.render(s))


def test_inverted_tets_are_fixed_and_counted():
    p, t = unit_tet()
    m = tetcast.Mesh(p, t[:, [0, 1, 3, 2]])
    assert m.report["inverted_fixed"] == 1
    assert m.report["warnings"] == ["1 inverted tets re-oriented"]


def err(exc, fn):
    with pytest.raises(exc) as e:
        fn()
    return str(e.value)


def test_shape_and_dtype_errors():
    p, t = unit_tet()
    assert err(ValueError, lambda: tetcast.Mesh(p[:, :2], t)) == (
        "points: expected an (N, 3) array, got shape (4, 2)"
    )
    assert err(ValueError, lambda: tetcast.Mesh(p.ravel(), t)) == (
        "points: expected an (N, 3) array, got shape (12,)"
    )
    assert err(ValueError, lambda: tetcast.Mesh(p, t[:, :3])) == (
        "tets: expected an (M, 4) array, got shape (1, 3)"
    )
    assert err(ValueError, lambda: tetcast.Mesh(p, t.astype(float))) == (
        "tets: expected an integer array of vertex ids, got dtype float64"
    )
    assert err(ValueError, lambda: tetcast.Mesh(p.astype(str), t)).startswith(
        "points: expected a real (float) array"
    )
    assert err(ValueError, lambda: tetcast.Mesh(p, np.zeros((0, 4), int))) == (
        "invalid mesh: the mesh has no tetrahedra"
    )


@pytest.mark.parametrize(
    "tets,dtype",
    [
        ([[0, 1, 2, 3], [0, 1, 2, 7]], np.int64),  # fits u32: the library's check
        ([[0, 1, 2, 3], [0, 1, 2, -1]], np.int64),  # negative: checked before converting
        ([[0, 1, 2, 3], [0, 1, 2, 2**40]], np.uint64),  # beyond u32
        ([[0, 1, 2, 3], [0, 1, 2, -1]], np.int8),
    ],
)
def test_ids_out_of_range(tets, dtype):
    p, _ = unit_tet()
    p = np.vstack([p, [[1, 1, 1]]])
    bad = np.array(tets, dtype=dtype)[1].tolist()
    msg = err(ValueError, lambda: tetcast.Mesh(p, np.array(tets, dtype=dtype)))
    assert msg == (
        "invalid mesh: 1 tets have vertex ids out of range (mesh has 5 points, valid ids 0..4), "
        f"first tet 1 = {bad}"
    )


def test_nan_points_and_repeated_ids():
    p, t = unit_tet()
    q = p.copy()
    q[2, 0] = np.nan
    assert err(ValueError, lambda: tetcast.Mesh(q, t)) == (
        "invalid mesh: 1 points have NaN or infinite coordinates, first point 2 = (NaN, 1, 0)"
    )
    assert err(ValueError, lambda: tetcast.Mesh(p, [[0, 1, 1, 3]])) == (
        "invalid mesh: 1 tets repeat a vertex id, first tet 0 = [0, 1, 1, 3]"
    )


def test_field_errors():
    p, t = unit_tet()
    m = tetcast.Mesh(p, t)
    assert err(ValueError, lambda: m.add_point_field("f", [1, 2, 3])) == (
        "point field 'f': 3 values given, expected 4 points x 1 components = 4"
    )
    assert err(ValueError, lambda: m.add_cell_field("c", np.ones((2, 3)))) == (
        "cell field 'c': 6 values given, expected 1 cells x 3 components = 3"
    )
    assert err(ValueError, lambda: m.set_field("g", [1, 2, 3, 4])) == (
        "no field named 'g'; the mesh has no fields"
    )
    m.add_point_field("v", np.ones((4, 3)))
    assert err(ValueError, lambda: m.set_field("v", [1, 2, 3, 4])) == (
        "point field 'v' has 3 components, the new values have 1"
    )
    assert err(ValueError, lambda: m.set_field("g", [1, 2, 3, 4])) == (
        "no field named 'g'; the mesh has v (point, 3 comp.)"
    )
    assert err(ValueError, lambda: m.add_point_field("f", np.ones((4, 2, 2)))) == (
        "field 'f': expected an (N,) or (N, k) array, got shape (4, 2, 2)"
    )
    assert err(TypeError, lambda: m.add_point_field(3, [1, 2, 3, 4])).startswith("field name")


def test_non_finite_field_renders_only_with_nan_colour():
    p, t = unit_tet()
    m = tetcast.Mesh(p, t)
    m.add_point_field("f", [0.0, np.nan, 0.5, 1.0])
    s = scene_for("f", size=8)
    # Explicit points (with a preset, see test_default_scene_size_empty_field_and_the_nan_rule).
    s["transfer_function"] = {"points": [[0, 0, 0, 1, 0], [1, 1, 0, 0, 0.8]]}
    assert err(ValueError, lambda: m.render(s)).startswith(
        "point field 'f' has 1 NaN or infinite values (first at point 1 component 0)"
    )
    s["transfer_function"]["nan_color"] = [1, 0, 1, 1]
    assert m.render(s).shape == (8, 8, 4)


def test_fields_round_trip_in_caller_order():
    # Jittered points: the Morton order differs from the input order.
    pts, tets = cube_tets(5, jitter=0.3)
    rng = np.random.default_rng(7)
    perm = rng.permutation(len(tets))
    tets = tets[perm]
    m = tetcast.Mesh(pts, tets)
    f = rng.normal(size=len(pts))
    v = rng.normal(size=(len(pts), 3))
    c = rng.normal(size=len(tets)).astype(np.float32)
    m.add_point_field("f", f)
    m.add_point_field("v", v)
    m.add_cell_field("c", c)
    assert np.array_equal(m.field("f"), f)
    assert np.array_equal(m.field("v"), v)
    assert np.array_equal(m.field("c", "cell"), c.astype(np.float64))
    assert [(x["name"], x["association"], x["components"]) for x in m.fields] == [
        ("f", "point", 1),
        ("v", "point", 3),
        ("c", "cell", 1),
    ]
    assert m.fields[0]["range"] == (f.min(), f.max())
    m.set_field("f", 2 * f)
    assert np.array_equal(m.field("f"), 2 * f)


def test_set_field_renders_like_a_fresh_mesh():
    pts, tets = cube_tets(5, jitter=0.3)
    f0 = pts[:, 0]
    f1 = np.sin(3 * pts[:, 1]) * 0.5 + 0.5
    c1 = np.linspace(0, 1, len(tets))
    m = tetcast.Mesh(pts, tets)
    m.add_point_field("f", f0)
    m.add_cell_field("c", np.zeros(len(tets)))
    s = scene_for("f")
    first = m.render(s)
    m.set_field("f", f1)
    m.set_field("c", c1)
    fresh = tetcast.Mesh(pts, tets)
    fresh.add_point_field("f", f1)
    fresh.add_cell_field("c", c1)
    assert np.array_equal(m.render(s), fresh.render(s))
    assert not np.array_equal(first, fresh.render(s))
    sc = scene_for("c")
    assert np.array_equal(m.render(sc), fresh.render(sc))
    # float32 values are the same as their float64 widening.
    m.set_field("f", f1.astype(np.float32))
    fresh.set_field("f", f1.astype(np.float32).astype(np.float64))
    assert np.array_equal(m.render(s), fresh.render(s))


def test_per_step_renders_reuse_the_walks_and_match_fresh_meshes():
    # A solver's loop: set_field, render, with one camera. From the third render on the
    # library replays the walks it recorded on the second; every image must still be a
    # fresh mesh's (which walks its rays) bit for bit, for point and cell fields.
    pts, tets = cube_tets(5, jitter=0.3)
    m = tetcast.Mesh(pts, tets)
    m.add_point_field("f", pts[:, 0])
    m.add_cell_field("c", np.zeros(len(tets)))
    for name in ("f", "c"):
        s = scene_for(name)
        images = []
        for k in range(5):
            f = np.sin(3 * pts[:, 1] + k) * 0.5 + 0.5
            c = np.cos(np.linspace(0, 3, len(tets)) + k) * 0.5 + 0.5
            m.set_field("f", f)
            m.set_field("c", c)
            fresh = tetcast.Mesh(pts, tets)
            fresh.add_point_field("f", f)
            fresh.add_cell_field("c", c)
            got = m.render(s)
            want = fresh.render(s)
            assert np.array_equal(got.view(np.uint32), want.view(np.uint32)), (name, k)
            images.append(got)
        assert not np.array_equal(images[0], images[4]), name


def test_render_outputs_and_default_scene():
    pts, tets = cube_tets(4)
    m = tetcast.Mesh(pts, tets)
    # No fields: the default scene shows the shape through the constant field.
    img = m.render()
    assert img.shape == (512, 512, 4) and img.dtype == np.float32
    assert img[256, 256, 3] > 0.1 and img[0, 0, 3] == 0.0
    assert m.fields == []
    m.add_point_field("f", pts[:, 2])
    d = m.default_scene(size=(40, 30), view="+x", colormap="Viridis (matplotlib)")
    assert d["image"] == {"width": 40, "height": 30} and d["field"] == "f"
    assert d["transfer_function"]["range"] == [0.0, 1.0]
    # The default opacity is faint in the middle of the range (about 0.07 across the cube at
    # f = 0.5): a low depth threshold makes the hit's depth finite.
    d["depth_threshold"] = 0.01
    out = m.render(d, outputs=("rgba", "depth"))
    assert set(out) == {"rgba", "depth"}
    assert out["rgba"].shape == (30, 40, 4) and out["depth"].shape == (30, 40)
    assert np.isnan(out["depth"][0, 0]) and np.isfinite(out["depth"][15, 20])
    # Scene given as JSON text or dict: the same image.
    import json

    assert np.array_equal(m.render(json.dumps(d)), out["rgba"])
    mip = dict(d, mode="mip")
    v = m.render(mip, outputs=["values"])["values"]
    assert v.shape == (30, 40) and np.nanmax(v) <= 1.0 and np.nanmin(v) >= 0.0
    assert err(ValueError, lambda: m.render(d, outputs=["values"])).endswith(
        '"values" output needs mode mip, average, xray or iso (for DVR use "depth")'
    )
    assert err(ValueError, lambda: m.render(d, outputs=["colour"])).startswith(
        "outputs: unknown output 'colour'"
    )
    assert err(ValueError, lambda: m.render('{"image": 3}')).startswith("scene: at image:")
    assert err(ValueError, lambda: m.default_scene(field="nope")) == (
        'no field "nope"; the data has "f" (point)'
    )
    assert err(ValueError, lambda: m.default_scene(view="up"))== (
        'unknown view "up"; expected iso, +x, -x, +y, -y, +z or -z'
    )
    assert err(ValueError, lambda: m.render(dict(d, field="g"))).startswith(
        "no field named 'g'; the mesh has f (point, 1 comp.)"
    )
    assert m._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Cool to Warm" in tetcast.colormaps()


def test_to_png(tmp_path):
    p, t = unit_tet()
    m = tetcast.Mesh(p, t)
    m.add_point_field("f", [0, 0.3, 0.6, 1.0])
    img = m.render(scene_for("f", size=16))
    out = tmp_path / "a.png"
    tetcast.to_png(out, img, background=(0.2, 0.3, 0.4))
    data = out.read_bytes()
    assert data == tetcast.encode_png(img, (0.2, 0.3, 0.4, 1.0))
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert err(OSError, lambda: tetcast.to_png(tmp_path, img)) == f"{tmp_path}: is a directory"
    assert err(ValueError, lambda: tetcast.to_png(tmp_path / "b.png", img[..., :3])) == (
        "rgba: expected an (H, W, 4) array, got shape (16, 16, 3)"
    )
    assert err(ValueError, lambda: tetcast.to_png(tmp_path / "b.bmp", img)).endswith(
        "unknown image type; the extension must be .png, .jpg/.jpeg, .tif/.tiff or .exr"
    )
    assert not (tmp_path / "b.bmp").exists()


def test_default_scene_size_empty_field_and_the_nan_rule():
    pts, tets = cube_tets(2)
    m = tetcast.Mesh(pts, tets)
    m.add_point_field("f", pts[:, 2])
    # One int is a square image; anything but [width, height] says so.
    assert m.default_scene(size=48)["image"] == {"width": 48, "height": 48}
    assert m.default_scene(size=np.int64(20))["image"] == {"width": 20, "height": 20}
    assert m.default_scene(size=[40, 30])["image"] == {"width": 40, "height": 30}
    for bad in ["512", (1, 2, 3), 5.5, ("a", 3)]:
        assert "[width, height]" in err(TypeError, lambda: m.default_scene(size=bad))
    # An empty field name is refused, in the default scene and in a scene.
    assert "field name is empty" in err(ValueError, lambda: m.default_scene(field=""))
    assert "at field: the field name is empty" in err(
        ValueError, lambda: m.render(scene_for("", size=8))
    )
    # NaN values: an error naming the field and nan_color with a preset (which has a NaN
    # colour of its own) and with the default scene; the scene's nan_color draws them.
    g = pts[:, 2].copy()
    g[0] = np.nan
    m.add_point_field("g", g)
    for scene in [scene_for("g", size=8), m.default_scene(field="g", size=8)]:
        e = err(ValueError, lambda: m.render(scene))
        assert "field 'g' has 1 NaN or infinite values" in e and "nan_color" in e, e
    img = m.render(scene_for("g", size=8, nan_color=[1, 0, 0]))
    assert img[..., 3].max() > 0
