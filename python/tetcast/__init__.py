"""tetcast: direct volume rendering of tetrahedral meshes by ray casting.

A thin layer over the Rust library (``tetcast._native``): build a :class:`Mesh` from
NumPy arrays (or read one with :func:`read`, or convert a PyVista grid with
:func:`from_pyvista`), give it fields in your own point and cell order, and render it
with a scene (a dict or JSON text in the format of tetcast's scene files, complete or
partial: the keys it leaves out come from the mesh's automatic scene) and keywords in the
manner of PyVista's ``add_volume`` (:func:`render`: ``scalars``, ``cmap``, ``clim``,
``opacity``, ...), each one scene key over the scene. Images are ``(H, W, 4)`` float32 arrays of premultiplied
linear RGBA, row 0 at the top; :func:`to_png` composites one over a background and
writes it.

Errors carry the command line's one-line messages: ``OSError`` when a file cannot be
read or written, ``ValueError`` for bad data, shapes, scenes and fields.
"""

from __future__ import annotations

import json as _json
import os as _os
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as _np

from . import _native

__all__ = [
    "Mesh",
    "render",
    "default_scene",
    "read",
    "from_pyvista",
    "to_png",
    "encode_png",
    "show",
    "colormaps",
    "has_gpu",
    "render_distributed",
    "MAX_IMAGE_SIDE",
    "CONSTANT_FIELD",
]

#: The largest image side a scene may ask for (pixels).
MAX_IMAGE_SIDE: int = _native.MAX_IMAGE_SIDE
#: The field the default scene renders when a mesh has none (1 everywhere: the shape).
CONSTANT_FIELD: str = _native.CONSTANT_FIELD

_OUTPUTS = ("rgba", "values", "depth")
_MODES = ("dvr", "mip", "average", "xray", "iso")
_BACKENDS = ("cpu", "gpu", "auto")
_U32_MAX = 2**32 - 1


def _points_array(points: Any) -> _np.ndarray:
    """``points`` as a contiguous float64 ``(N, 3)`` array (any strides and real dtype)."""
    a = _np.asarray(points)
    if a.dtype == object or not (
        _np.issubdtype(a.dtype, _np.floating) or _np.issubdtype(a.dtype, _np.integer)
    ):
        raise ValueError(f"points: expected a real (float) array, got dtype {a.dtype}")
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"points: expected an (N, 3) array, got shape {a.shape}")
    if a.shape[0] > _U32_MAX - 1:
        raise ValueError(f"invalid mesh: {a.shape[0]} points: at most {_U32_MAX - 1} are supported")
    return _np.ascontiguousarray(a, dtype=_np.float64)


def _check_ids(ids: _np.ndarray, n_points: int, what: str) -> None:
    """Refuse ids that do not fit 0..n_points-1 when they do not fit uint32 either (the
    library checks the rest, with the same message)."""
    if ids.size == 0:
        return
    lo, hi = int(ids.min()), int(ids.max())
    if lo >= 0 and hi <= _U32_MAX:
        return
    rows = ids.reshape(ids.shape[0], -1)
    bad = _np.flatnonzero(((rows < 0) | (rows >= n_points)).any(axis=1))
    first = int(bad[0])
    ids_s = "[" + ", ".join(str(int(v)) for v in rows[first]) + "]"
    raise ValueError(
        f"invalid mesh: {bad.size} {what} have vertex ids out of range (mesh has {n_points} "
        f"points, valid ids 0..{max(n_points - 1, 0)}), first {what[:-1]} {first} = {ids_s}"
    )


def _tets_array(tets: Any, n_points: int) -> _np.ndarray:
    """``tets`` as a contiguous uint32 ``(M, 4)`` array; ids of any integer dtype."""
    a = _np.asarray(tets)
    if not _np.issubdtype(a.dtype, _np.integer):
        raise ValueError(f"tets: expected an integer array of vertex ids, got dtype {a.dtype}")
    if a.ndim != 2 or a.shape[1] != 4:
        raise ValueError(f"tets: expected an (M, 4) array, got shape {a.shape}")
    _check_ids(a, n_points, "tets")
    return _np.ascontiguousarray(a, dtype=_np.uint32)


def _values_array(name: str, values: Any) -> Tuple[_np.ndarray, int]:
    """Field ``values`` ((N,) or (N, k)) as flat contiguous float32/float64 and k."""
    if not isinstance(name, str):
        raise TypeError(f"field name: expected str, got {type(name).__name__}")
    a = _np.asarray(values)
    if a.dtype == object or not (
        _np.issubdtype(a.dtype, _np.floating)
        or _np.issubdtype(a.dtype, _np.integer)
        or a.dtype == _np.bool_
    ):
        raise ValueError(f"field '{name}': expected real values, got dtype {a.dtype}")
    if a.ndim == 1:
        k = 1
    elif a.ndim == 2:
        k = a.shape[1]
    else:
        raise ValueError(f"field '{name}': expected an (N,) or (N, k) array, got shape {a.shape}")
    if a.dtype not in (_np.float32, _np.float64):
        a = a.astype(_np.float64)
    return _np.ascontiguousarray(a).reshape(-1), k


def _scene_json(scene: Union[None, str, Mapping[str, Any]]) -> Optional[str]:
    if scene is None or isinstance(scene, str):
        return scene
    if isinstance(scene, Mapping):
        return _json.dumps(scene)
    raise TypeError(f"scene: expected a dict, JSON text or None, got {type(scene).__name__}")


class _SizeError(ValueError, TypeError):
    """A bad image size: a ``ValueError`` (and, as before, a ``TypeError``)."""


def _short(v: Any) -> str:
    """``repr(v)`` on one line, at most 60 characters."""
    r = " ".join(repr(v).split())
    return r if len(r) <= 60 else r[:57] + "..."


def _number(v: Any, what: str) -> float:
    """``v`` as a finite float (not a bool), else a ValueError naming ``what``."""
    if isinstance(v, (bool, _np.bool_)) or not isinstance(v, (int, float, _np.integer, _np.floating)):
        raise ValueError(f"{what}: expected a number, got {_short(v)}")
    x = float(v)
    if not _np.isfinite(x):
        raise ValueError(f"{what}: expected a finite number, got {_short(v)}")
    return x


def _numbers(v: Any, n: Optional[int], what: str, expected: str) -> List[float]:
    """``v`` as a list of finite floats (``n`` of them when given)."""
    if isinstance(v, (str, bytes, Mapping)) or not hasattr(v, "__len__"):
        raise ValueError(f"{what}: expected {expected}, got {_short(v)}")
    vals = list(v)
    if n is not None and len(vals) != n:
        raise ValueError(f"{what}: expected {expected}, got {_short(v)}")
    return [_number(x, what) for x in vals]


def _unit(x: float, what: str) -> float:
    if not 0.0 <= x <= 1.0:
        raise ValueError(f"{what}: {x:g} is not in [0, 1]")
    return x


def _set(key: str, value: Any, what: str) -> Tuple[str, str, str]:
    """One layer: set scene key ``key`` (a key path) to ``value``."""
    return (key, _json.dumps(value, allow_nan=False), what)


def _merge(value: Mapping[str, Any], what: str) -> Tuple[str, str, str]:
    """One layer: merge the partial scene ``value`` over the scene."""
    try:
        text = _json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{what}: not JSON: {' '.join(str(e).split())}") from None
    return ("", text, what)


def _camera_edit(camera: Any) -> Tuple[str, str, str]:
    """``camera``: a dict of scene camera keys, or a PyVista camera position
    (position, focal_point, view_up)."""
    if isinstance(camera, Mapping):
        return _merge({"camera": dict(camera)}, "camera")
    triple = camera
    if all(hasattr(camera, a) for a in ("position", "focal_point", "viewup")):
        triple = (camera.position, camera.focal_point, camera.viewup)
    want = "a dict of camera keys or (position, focal_point, view_up), each 3 numbers"
    if isinstance(triple, str):
        raise ValueError(f"camera: expected {want} (a named view is view='iso', '+x', ...), got {_short(camera)}")
    if isinstance(triple, bytes) or not hasattr(triple, "__len__") or len(triple) != 3:
        raise ValueError(f"camera: expected {want}, got {_short(camera)}")
    eye, target, up = (_numbers(x, 3, "camera", want) for x in triple)
    return _merge({"camera": {"eye": eye, "target": target, "up": up}}, "camera")


def _background_value(bg: Any) -> List[float]:
    """A background colour: a name, #RRGGBB, or 3 or 4 values in [0, 1]."""
    if isinstance(bg, str):
        # The names and #RRGGBB of the command line's --background, from the library.
        try:
            c = _native.color_from_text(bg)
        except ValueError as e:
            raise ValueError(f"background: {e}") from None
        if c is not None:
            return list(c)
        raise ValueError(
            f"background: {_short(bg)}: give (r, g, b) or (r, g, b, a) from 0 to 1, #RRGGBB, "
            "or white, black, grey, paraview"
        )
    v = _numbers(bg, None, "background", "(r, g, b) or (r, g, b, a) from 0 to 1, #RRGGBB or a name")
    if len(v) not in (3, 4):
        raise ValueError(f"background: expected 3 or 4 values from 0 to 1, got {len(v)}")
    return [_unit(x, "background") for x in v]


def _keyword_layers(
    scalars: Any = None,
    cmap: Any = None,
    clim: Any = None,
    opacity: Any = None,
    mode: Any = None,
    camera: Any = None,
    size: Any = None,
    background: Any = None,
    isovalue: Any = None,
    shading: Any = None,
    unit_distance: Any = None,
    backend: Any = None,
) -> Tuple[List[Tuple[str, str, str]], Optional[Tuple[int, int]]]:
    """The layers of the keywords (in the order of the command line's flags) and the image
    size for the automatic scene."""
    e: List[Tuple[str, str, str]] = []
    if mode is not None:
        m = mode.strip().lower() if isinstance(mode, str) else None
        if m not in _MODES:
            raise ValueError(f"mode: {_short(mode)}: expected one of {', '.join(_MODES)}")
        e.append(_set("mode", m, "mode"))
    if isovalue is not None:
        if isinstance(isovalue, (list, tuple, _np.ndarray)):
            vals = _numbers(isovalue, None, "isovalue", "a number or a list of numbers")
            if not vals:
                raise ValueError("isovalue: the list is empty; give at least one value")
        else:
            vals = [_number(isovalue, "isovalue")]
        e.append(_set("isosurfaces", [{"value": v} for v in vals], "isovalue"))
        e.append(_set("isovalue", None, "isovalue"))
    if clim is not None:
        lo, hi = _numbers(clim, 2, "clim", "(low, high), two numbers")
        if lo > hi:
            raise ValueError(f"clim: the low end {lo:g} is above the high end {hi:g}")
        e.append(_set("transfer_function.range", [lo, hi], "clim"))
    if opacity is not None:
        if isinstance(opacity, str):
            if not opacity.strip():
                raise ValueError("opacity: give a preset name (linear, sigmoid, ...) or (a0, a1)")
            e.append(_set("transfer_function.opacity", opacity.strip(), "opacity"))
        else:
            want = "a preset name (linear, sigmoid, ...), one opacity or (a0, a1) from 0 to 1"
            if isinstance(opacity, (list, tuple, _np.ndarray)):
                ramp = _numbers(opacity, 2, "opacity", want)
            else:
                a = _number(opacity, "opacity")
                ramp = [a, a]
            e.append(_set("transfer_function.opacity_ramp", [_unit(a, "opacity") for a in ramp], "opacity"))
    if background is not None:
        e.append(_set("background", _background_value(background), "background"))
    if unit_distance is not None:
        d = _number(unit_distance, "unit_distance")
        if d <= 0:
            raise ValueError(f"unit_distance: {d:g}: give a distance above 0")
        e.append(_set("transfer_function.unit_distance", d, "unit_distance"))
    if shading is not None:
        if shading is True:
            e.append(_merge({"shading": {}}, "shading"))
        elif shading is False:
            e.append(_set("shading", None, "shading"))
        elif isinstance(shading, Mapping):
            e.append(_merge({"shading": dict(shading)}, "shading"))
        else:
            raise ValueError(f"shading: expected True, False or a dict of shading keys, got {_short(shading)}")
    if camera is not None:
        e.append(_camera_edit(camera))
    if cmap is not None:
        if not isinstance(cmap, str) or not cmap.strip():
            raise ValueError(
                f"cmap: expected a colour map name (see tetcast.colormaps()) or a ParaView .json file, got {_short(cmap)}"
            )
        key = "file" if cmap.lower().endswith(".json") else "preset"
        e.append(_set(f"transfer_function.{key}", cmap, "cmap"))
    if backend is not None:
        b = backend.strip().lower() if isinstance(backend, str) else None
        if b not in _BACKENDS:
            raise ValueError(f"backend: {_short(backend)}: expected one of {', '.join(_BACKENDS)}")
        e.append(_set("backend", b, "backend"))
    if scalars is not None:
        if not isinstance(scalars, str):
            raise ValueError(f"scalars: expected a field name (str), got {_short(scalars)}")
        e.append(_set("field", scalars, "scalars"))
    wh = None
    if size is not None:
        wh = _checked_size(size)
        e.append(_set("image.width", wh[0], "size"))
        e.append(_set("image.height", wh[1], "size"))
    return e, wh


def _checked_size(size: Any) -> Tuple[int, int]:
    """:func:`_image_size` within 1 to MAX_IMAGE_SIDE pixels per side."""
    w, h = _image_size(size)
    if min(w, h) < 1 or max(w, h) > MAX_IMAGE_SIDE:
        raise _SizeError(f"size {w}x{h}: give 1 to {MAX_IMAGE_SIDE} pixels per side")
    return (w, h)


def _view(view: Any) -> Optional[str]:
    if view is not None and not isinstance(view, str):
        raise ValueError(f"view: expected iso, +x, -x, +y, -y, +z or -z, got {_short(view)}")
    return view


def _outputs(outputs: Optional[Iterable[str]]) -> Tuple[str, ...]:
    want = ("rgba",) if outputs is None else ((outputs,) if isinstance(outputs, str) else tuple(outputs))
    for o in want:
        if o not in _OUTPUTS:
            raise ValueError(f"outputs: unknown output {o!r}; expected rgba, values or depth")
    return want


class Mesh:
    """A validated tetrahedral mesh with fields, ready to render.

    ``Mesh(points, tets)``: ``points`` an ``(N, 3)`` float array (float32 or float64, any
    strides), ``tets`` an ``(M, 4)`` integer array of 0-based vertex ids (any integer
    dtype). Validated as the command line validates files: ids out of range, repeated ids
    in a tet, NaN or infinite coordinates and faces shared by three or more tets raise
    ``ValueError``; inverted tets are re-oriented and counted in :attr:`report`.

    Fields are given and returned in *your* order of points and cells, whatever order the
    mesh is stored in (Morton order, for speed) and however non-tet cells were split.
    """

    __slots__ = ("_m",)

    def __init__(self, points: Any, tets: Any) -> None:
        p = _points_array(points)
        t = _tets_array(tets, p.shape[0])
        self._m = _native.NativeMesh.from_tets(p.reshape(-1), t.reshape(-1))

    @classmethod
    def _wrap(cls, native: Any) -> "Mesh":
        m = cls.__new__(cls)
        m._m = native
        return m

    # Fields -----------------------------------------------------------------------------

    def add_point_field(self, name: str, values: Any) -> None:
        """Add (or replace) a point field: ``values`` of shape ``(num_points,)`` or
        ``(num_points, k)``, in the order of the points the mesh was built from."""
        v, k = _values_array(name, values)
        self._m.set_input_field(name, "point", k, v)

    def add_cell_field(self, name: str, values: Any) -> None:
        """Add (or replace) a cell field: ``values`` of shape ``(num_cells,)`` or
        ``(num_cells, k)``, in the order of the cells the mesh was built from (for a mesh
        of tets, the tets)."""
        v, k = _values_array(name, values)
        self._m.set_input_field(name, "cell", k, v)

    def set_field(self, name: str, values: Any) -> None:
        """Replace the values of the existing field ``name`` (a point field when there are
        both): same association and number of components. The topology and acceleration
        structures are kept, so this is the call for each step of a simulation."""
        v, k = _values_array(name, values)
        assoc, comps = self._m.field_info(name)
        if k != comps:
            raise ValueError(
                f"{assoc} field '{name}' has {comps} component{'s' if comps != 1 else ''}, "
                f"the new values have {k}"
            )
        self._m.set_input_field(name, assoc, comps, v)

    def field(self, name: str, association: Optional[str] = None) -> _np.ndarray:
        """The values of field ``name`` in your order: shape ``(n,)`` or ``(n, k)``,
        float64. ``association`` ("point" or "cell") picks one when both exist (default:
        the point field). Cells that became no tet read NaN."""
        if association is None:
            association, k = self._m.field_info(name)
        else:
            k = next(
                (f[2] for f in self._m.fields() if f[0] == name and f[1] == association), 1
            )
        v = self._m.field_values(name, association)
        return v if k == 1 else v.reshape(-1, k)

    @property
    def fields(self) -> List[Dict[str, Any]]:
        """The fields: dicts with ``name``, ``association`` ("point" or "cell"),
        ``components`` and ``range`` ((min, max) of the finite values, of the magnitude
        for vectors; None when there is none)."""
        return [
            {"name": n, "association": a, "components": k, "range": r}
            for (n, a, k, r) in self._m.fields()
        ]

    # Sizes and validation ---------------------------------------------------------------

    @property
    def num_points(self) -> int:
        """Points the mesh was built from (point fields have this many tuples)."""
        return self._m.counts()[0]

    @property
    def num_cells(self) -> int:
        """Cells the mesh was built from (cell fields have this many tuples); the tets for
        a mesh of tets."""
        return self._m.counts()[1]

    @property
    def num_tets(self) -> int:
        """Tets after splitting the cells (equal to :attr:`num_cells` for a mesh of tets)."""
        return self._m.counts()[3]

    @property
    def bounds(self) -> Tuple[Tuple[float, float, float], Tuple[float, float, float]]:
        """Axis-aligned bounds ``((xmin, ymin, zmin), (xmax, ymax, zmax))``."""
        lo, hi = self._m.bounds()
        return tuple(lo), tuple(hi)

    @property
    def report(self) -> Dict[str, Any]:
        """What validation found: ``inverted_fixed``, ``zero_volume``,
        ``near_zero_volume``, ``first_degenerate``, ``inconsistent_faces``,
        ``unused_points``, ``unused_cell_nodes``, ``volume_range``, ``total_volume``,
        ``convex``, ``skipped`` (lower-dimensional cells left out, in words, or None),
        ``warnings`` (the command line's warning lines) and ``setup_seconds``."""
        return self._m.report()

    @property
    def time_step(self) -> Optional[Tuple[int, int, float]]:
        """For a file with time steps: ``(index, number of steps, time)`` of the step the
        fields are from; None otherwise."""
        return self._m.time_step()

    # Scenes and rendering ---------------------------------------------------------------

    def default_scene(
        self,
        field: Optional[str] = None,
        size: Union[None, int, Tuple[int, int]] = None,
        view: Optional[str] = None,
        colormap: Optional[str] = None,
    ) -> Dict[str, Any]:
        """The scene ``tetcast scene`` would write for this mesh, as a dict: a perspective
        view framing the bounds (``view``: "iso", "+x", "-x", "+y", "-y", "+z", "-z"), the
        first point field (or ``field``), a colour map over its range (``colormap``: a
        preset name, see :func:`colormaps`, or a ParaView .json file) with an opacity
        ramp, ``size`` = (width, height) or one int for a square image, default 512 x 512
        (anything else, or a side outside 1 to :data:`MAX_IMAGE_SIDE`, is a ``ValueError``).
        The field is the mesh's active scalars (:attr:`active_scalars`) when it has one."""
        if size is not None:
            size = _checked_size(size)
        return _json.loads(self._m.default_scene(field, size, view, colormap))

    def scene(
        self,
        scene: Union[None, str, Mapping[str, Any]] = None,
        *,
        scalars: Optional[str] = None,
        cmap: Optional[str] = None,
        clim: Optional[Sequence[float]] = None,
        opacity: Any = None,
        mode: Optional[str] = None,
        camera: Any = None,
        size: Union[None, int, Tuple[int, int]] = None,
        background: Any = None,
        isovalue: Any = None,
        shading: Any = None,
        unit_distance: Optional[float] = None,
        view: Optional[str] = None,
        backend: Optional[str] = None,
    ) -> Dict[str, Any]:
        """The complete scene :meth:`render` renders for these arguments, as a dict: the
        mesh's automatic scene (of ``size`` and ``view``), the partial scene ``scene`` over
        it, then each keyword's scene key (see :func:`render`). Validated as a render
        validates it (``ValueError``)."""
        edits, wh = _keyword_layers(
            scalars, cmap, clim, opacity, mode, camera, size, background, isovalue, shading, unit_distance, backend
        )
        return _json.loads(self._m.resolve_scene(_scene_json(scene), edits, wh, _view(view)))

    def render(
        self,
        scene: Union[None, str, Mapping[str, Any]] = None,
        outputs: Optional[Iterable[str]] = None,
        progress: Optional[Callable[[_np.ndarray, int, bool], Any]] = None,
        depth_in: Any = None,
        *,
        scalars: Optional[str] = None,
        cmap: Optional[str] = None,
        clim: Optional[Sequence[float]] = None,
        opacity: Any = None,
        mode: Optional[str] = None,
        camera: Any = None,
        size: Union[None, int, Tuple[int, int]] = None,
        background: Any = None,
        isovalue: Any = None,
        shading: Any = None,
        unit_distance: Optional[float] = None,
        view: Optional[str] = None,
        backend: Optional[str] = None,
    ) -> Union[_np.ndarray, Dict[str, _np.ndarray]]:
        """Render the mesh.

        ``scene``: a dict or JSON text in the scene-file format, complete or partial (the
        keys it leaves out come from the mesh's automatic scene, :meth:`default_scene`, as
        for ``tetcast render --scene``), or None for :meth:`default_scene`. The keywords
        ``scalars``, ``cmap``, ``clim``, ``opacity``, ``mode``, ``camera``, ``size``,
        ``background``, ``isovalue``, ``shading``, ``unit_distance`` and ``view`` set one
        scene key each over ``scene`` (see :func:`render`; :meth:`scene` gives the complete
        scene). Returns the ``(H, W, 4)`` float32 image (premultiplied
        linear RGBA before the scene's background, row 0 at the top). With ``outputs``,
        a sequence of "rgba", "values" (the mode's quantity for mip, average, xray and
        iso: ``(H, W)`` float32, NaN where the ray misses) and "depth" (``(H, W)`` float32
        ray distance where opacity first passes the scene's ``depth_threshold``, NaN
        where it never does), returns a dict of those arrays.

        ``progress``: called as ``progress(image, round, last)`` on this thread with the
        ``(H, W, 4)`` image so far after each refinement round of adaptive sampling
        (``"sampling": {"mode": "adaptive", ...}`` in the scene; tolerance 0 traces every
        pixel, coarse first), and once with the finished image (``last`` true). An exception
        it raises stops the render and is raised. In Jupyter::

            from IPython.display import Image, display
            h = display(None, display_id=True)
            mesh.render(scene, progress=lambda img, r, last: h.update(Image(tetcast.encode_png(img))))

        ``depth_in``: another renderer's opaque pass, an ``(H, W)`` array of ray distances
        (the scene's image size, row 0 at the top; NaN or +inf: nothing there). Rays end
        there transparently: the image is the volume in front, to composite over that pass
        (the README says how to convert a VTK z-buffer).

        The GIL is released while rendering; Ctrl-C stops the render and raises
        ``KeyboardInterrupt``.
        """
        want = _outputs(outputs)
        edits, wh = _keyword_layers(
            scalars, cmap, clim, opacity, mode, camera, size, background, isovalue, shading, unit_distance, backend
        )
        view = _view(view)
        if progress is not None and not callable(progress):
            raise TypeError("progress: expected a callable progress(image, round, last)")
        d = None
        if depth_in is not None:
            d = _np.asarray(depth_in, dtype=_np.float32)
            if d.ndim != 2:
                raise ValueError(f"depth_in: expected an (H, W) array, got shape {d.shape}")
            d = _np.ascontiguousarray(d).reshape(-1)
        r = self._m.render(
            _scene_json(scene), "values" in want, "depth" in want, progress, d, edits, wh, view
        )
        if outputs is None:
            return r["rgba"]
        return {o: r[o] for o in want}

    def _repr_png_(self) -> bytes:
        """PNG bytes of the default scene, over its background (Jupyter's display hook)."""
        return self._m.png(None)

    def png(self, scene: Union[None, str, Mapping[str, Any]] = None, **keywords: Any) -> bytes:
        """PNG bytes of a render of ``scene`` (a complete or partial scene; the default
        scene when None) with the scene keywords of :meth:`render` (``cmap=``, ``clim=``,
        ...), composited over the scene's background."""
        view = _view(keywords.pop("view", None))
        unknown = sorted(set(keywords) - set(_KEYWORDS))
        if unknown:
            raise TypeError(f"png: unknown keyword {unknown[0]!r}")
        edits, wh = _keyword_layers(**keywords)
        return self._m.png(_scene_json(scene), edits, wh, view)

    @property
    def active_scalars(self) -> Optional[str]:
        """The field marked active (the file's ``Scalars=``, PyVista's active scalars, or
        :meth:`set_active_scalars`): the field the automatic scene renders; None when none
        is."""
        return self._m.active_scalars()

    def set_active_scalars(self, name: Optional[str]) -> None:
        """Mark field ``name`` active, so that the automatic scene (and a scene without
        ``"field"``) renders it; None clears the mark. A name that is no field of the mesh
        is a ``ValueError`` listing the fields."""
        if name is not None and not isinstance(name, str):
            raise ValueError(f"active scalars: expected a field name (str) or None, got {_short(name)}")
        self._m.set_active_scalars(name)

    def __repr__(self) -> str:
        names = ", ".join(f["name"] for f in self.fields) or "no fields"
        return f"<tetcast.Mesh {self.num_points} points, {self.num_tets} tets, fields: {names}>"


def _image_size(size: Any) -> Tuple[int, int]:
    """``size`` as (width, height): an int is a square image; else two ints."""
    if isinstance(size, (int, _np.integer)) and not isinstance(size, bool):
        return (int(size), int(size))
    if isinstance(size, (str, bytes)):
        parts = None
    else:
        try:
            parts = list(size)
        except TypeError:
            parts = None
    if parts is None or len(parts) != 2:
        raise _SizeError(
            f"size: expected [width, height] or one int for a square image, got {_short(size)}"
        )
    def whole(p: Any) -> bool:
        if isinstance(p, (bool, _np.bool_)):
            return False
        if isinstance(p, (int, _np.integer)):
            return True
        return isinstance(p, (float, _np.floating)) and float(p).is_integer()

    if not all(whole(p) for p in parts):
        raise _SizeError(f"size: expected [width, height] as two ints, got {_short(size)}")
    return (int(parts[0]), int(parts[1]))


#: The scene keywords of :func:`render` (besides ``view``).
_KEYWORDS = (
    "scalars",
    "cmap",
    "clim",
    "opacity",
    "mode",
    "camera",
    "size",
    "background",
    "isovalue",
    "shading",
    "unit_distance",
)


def _as_mesh(mesh: Any) -> "Mesh":
    """``mesh`` as a :class:`Mesh`: itself, :func:`read` of a path, or :func:`from_pyvista`
    of a PyVista (or VTK) grid."""
    if isinstance(mesh, Mesh):
        return mesh
    if isinstance(mesh, (str, _os.PathLike)):
        return read(mesh)
    if type(mesh).__module__.split(".")[0] in ("pyvista", "vtkmodules", "vtk"):
        return from_pyvista(mesh)
    raise TypeError(
        f"mesh: expected a tetcast.Mesh, a PyVista grid or a file path, got {type(mesh).__name__}"
    )


def default_scene(
    mesh: Any,
    size: Union[int, Tuple[int, int]] = 512,
    field: Optional[str] = None,
    view: Optional[str] = None,
    colormap: Optional[str] = None,
) -> Dict[str, Any]:
    """The automatic scene of ``mesh`` (a :class:`Mesh`, a PyVista grid, or a mesh file's
    path) as a dict: :meth:`Mesh.default_scene`. ``size``: one int for a square image or
    ``(width, height)``, pixels, each 1 to :data:`MAX_IMAGE_SIDE` (default 512 x 512)."""
    return _as_mesh(mesh).default_scene(field=field, size=size, view=view, colormap=colormap)


def render(
    mesh: Any,
    scalars: Optional[str] = None,
    cmap: Optional[str] = None,
    clim: Optional[Sequence[float]] = None,
    opacity: Any = None,
    mode: Optional[str] = None,
    camera: Any = None,
    size: Union[None, int, Tuple[int, int]] = None,
    background: Any = None,
    isovalue: Any = None,
    shading: Any = None,
    scene: Union[None, str, Mapping[str, Any]] = None,
    *,
    unit_distance: Optional[float] = None,
    view: Optional[str] = None,
    backend: Optional[str] = None,
    outputs: Optional[Iterable[str]] = None,
    progress: Optional[Callable[[_np.ndarray, int, bool], Any]] = None,
    depth_in: Any = None,
) -> Union[_np.ndarray, Dict[str, _np.ndarray]]:
    """Render ``mesh`` (a :class:`Mesh`, a PyVista grid, or a mesh file's path) with
    keywords in the manner of PyVista's ``add_volume``; returns what :meth:`Mesh.render`
    returns (the ``(H, W, 4)`` float32 premultiplied image, or a dict with ``outputs``).

    The scene is the mesh's automatic scene (:meth:`Mesh.default_scene`), then ``scene``
    (a partial or complete scene, dict or JSON text) over it, then each keyword's key over
    that, as the command line's flags set them:

    - ``scalars``: the field's name (``"field"``; default the active scalars, else the
      first varying point field);
    - ``cmap``: a colour map preset (:func:`colormaps`; ``"transfer_function.preset"``) or
      a ParaView ``.json`` file (``"transfer_function.file"``);
    - ``clim``: ``(low, high)`` data values the colour map spans
      (``"transfer_function.range"``; default the field's range);
    - ``opacity``: a preset name (``"linear"``, ``"sigmoid"``, ...;
      ``"transfer_function.opacity"``), or ``(a0, a1)`` from the low end to the high, or
      one opacity for all values (``"transfer_function.opacity_ramp"``), 0 to 1;
    - ``mode``: ``"dvr"``, ``"mip"``, ``"average"``, ``"xray"`` or ``"iso"`` (``"mode"``);
    - ``camera``: a dict of camera keys merged over the camera (``eye``, ``target``,
      ``up``, ``fov_y_deg``, ...), or PyVista's ``camera_position`` ``(position,
      focal_point, view_up)`` (``"camera.eye"``, ``.target``, ``.up``), world units;
    - ``size``: ``(width, height)`` pixels, or one int for a square image
      (``"image.width"``, ``"image.height"``; the automatic camera frames that size);
    - ``background``: ``(r, g, b[, a])`` from 0 to 1, ``"#RRGGBB"``, or ``"white"``,
      ``"black"``, ``"grey"``, ``"paraview"`` (``"background"``);
    - ``isovalue``: a value or a list (``"isosurfaces"``, replacing the scene's list;
      opaque surfaces in mode ``"iso"``, surfaces in the volume in ``"dvr"``);
    - ``shading``: True (gradient shading with a headlight: ``"shading": {}`` merged),
      False (none) or a dict of shading keys;
    - ``unit_distance``: the distance over which an opacity holds, world units
      (``"transfer_function.unit_distance"``);
    - ``view``: the automatic camera's direction (``"iso"``, ``"+x"``, ... ``"-z"``);
    - ``backend``: ``"cpu"`` (default), ``"gpu"`` (the GPU backend, in a module built with
      the ``gpu`` feature; an error naming what is missing when there is no adapter or the
      scene uses what it does not draw yet) or ``"auto"`` (``"backend"``).

    A bad keyword value is a ``ValueError`` with one line naming the keyword; ``outputs``,
    ``progress`` and ``depth_in`` are :meth:`Mesh.render`'s."""
    return _as_mesh(mesh).render(
        scene,
        outputs,
        progress,
        depth_in,
        scalars=scalars,
        cmap=cmap,
        clim=clim,
        opacity=opacity,
        mode=mode,
        camera=camera,
        size=size,
        background=background,
        isovalue=isovalue,
        shading=shading,
        unit_distance=unit_distance,
        backend=backend,
        view=view,
    )


def read(path: Union[str, "_os.PathLike[str]"], time_step: Optional[int] = None) -> Mesh:
    """Read a mesh file, any format the command line reads (.vtu, .pvtu, .pvd, .vtk,
    TetGen .node/.ele, Gmsh .msh, Medit .mesh/.meshb, Exodus .e/.exo, ...). ``time_step``:
    for files with several, the 0-based step (default the last). Stored in Morton order,
    as the command line stores it; fields keep the file's order of points and cells."""
    if time_step is not None:
        time_step = int(time_step)
        if time_step < 0:
            raise ValueError(f"time_step {time_step}: expected 0 or more")
    return Mesh._wrap(_native.read(_os.fspath(path), time_step))


def _rgba_array(rgba: Any) -> _np.ndarray:
    a = _np.asarray(rgba)
    if a.ndim != 3 or a.shape[2] != 4:
        raise ValueError(f"rgba: expected an (H, W, 4) array, got shape {a.shape}")
    if not _np.issubdtype(a.dtype, _np.floating):
        raise ValueError(f"rgba: expected float values (premultiplied, 0 to 1), got dtype {a.dtype}")
    return _np.ascontiguousarray(a, dtype=_np.float32)


def _background(bg: Sequence[float]) -> Tuple[float, float, float, float]:
    b = tuple(float(x) for x in bg)
    if len(b) == 3:
        b = b + (1.0,)
    if len(b) != 4:
        raise ValueError(f"background: expected 3 or 4 values (straight RGB(A)), got {len(b)}")
    return b  # type: ignore[return-value]


def to_png(
    path: Union[str, "_os.PathLike[str]"],
    rgba: Any,
    background: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
) -> None:
    """Composite ``rgba`` (``(H, W, 4)`` premultiplied, as :meth:`Mesh.render` returns)
    over ``background`` (straight RGB or RGBA, 0 to 1) and write it. The format follows
    the extension (.png; also .jpg, .tif, .exr). The file is replaced atomically (a
    temporary file beside it, renamed); directories and read-only files are refused."""
    a = _rgba_array(rgba)
    h, w = a.shape[:2]
    _native.write_image(_os.fspath(path), a.reshape(-1), h, w, _background(background))


def encode_png(rgba: Any, background: Sequence[float] = (0.0, 0.0, 0.0, 1.0)) -> bytes:
    """The PNG bytes :func:`to_png` would write."""
    a = _rgba_array(rgba)
    h, w = a.shape[:2]
    return _native.encode_png(a.reshape(-1), h, w, _background(background))


def show(rgba: Any, background: Sequence[float] = (0.32, 0.34, 0.43, 1.0)) -> None:
    """Show an image: inline in Jupyter/IPython, else in a matplotlib window."""
    data = encode_png(rgba, background)
    try:
        from IPython import get_ipython  # type: ignore
        from IPython.display import Image, display  # type: ignore

        if get_ipython() is not None:
            display(Image(data=data))
            return
    except ImportError:
        pass
    try:
        import io

        import matplotlib.image as mpimg  # type: ignore
        import matplotlib.pyplot as plt  # type: ignore
    except ImportError as e:
        raise RuntimeError("tetcast.show needs IPython or matplotlib") from e
    plt.imshow(mpimg.imread(io.BytesIO(data), format="png"))
    plt.axis("off")
    plt.show()


def has_gpu() -> bool:
    """Whether this module was built with the GPU backend (``maturin build --features gpu``),
    which ``backend="gpu"`` needs; whether a GPU adapter is there shows at the first render."""
    return bool(_native.has_gpu())


def colormaps() -> List[str]:
    """The colour-map preset names (``transfer_function.preset`` of a scene)."""
    return list(_native.colormaps())


def _pv_arrays(data: Any, n: int, kind: str) -> List[Tuple[str, _np.ndarray, int]]:
    out = []
    for name in data.keys():
        a = _np.asarray(data[name])
        if a.dtype.kind not in "fiub" or a.ndim not in (1, 2) or a.shape[0] != n:
            continue  # strings, or not one tuple per point/cell (VTK field data)
        k = 1 if a.ndim == 1 else a.shape[1]
        out.append((str(name), _np.ascontiguousarray(a, dtype=_np.float64).reshape(-1), k))
    return out


def from_pyvista(grid: Any) -> Mesh:
    """A mesh of a ``pyvista.UnstructuredGrid`` (or a VTK ``vtkUnstructuredGrid``, wrapped
    with ``pyvista.wrap``), with its ``point_data`` and ``cell_data`` arrays as fields.
    Every linear, quadratic and higher-order volume cell VTK knows is split into tets as
    :func:`read` splits them; points, lines and surface cells are skipped (counted in
    ``report["skipped"]``); polyhedra are refused. Arrays that are not numeric, one tuple
    per point/cell, are left out. The grid's active scalars (``grid.active_scalars_name``)
    becomes the mesh's :attr:`Mesh.active_scalars`: the field rendered by default."""
    try:
        import pyvista as pv  # type: ignore
    except ImportError as e:  # pragma: no cover
        raise ImportError("tetcast.from_pyvista needs pyvista (pip install pyvista)") from e
    if not isinstance(grid, pv.DataSet):
        grid = pv.wrap(grid)
    if not isinstance(grid, pv.UnstructuredGrid):
        try:
            grid = grid.cast_to_unstructured_grid()
        except AttributeError as e:
            raise ValueError(
                f"from_pyvista: expected an UnstructuredGrid, got {type(grid).__name__}"
            ) from e
    points = _points_array(grid.points)
    n_points = points.shape[0]
    types = _np.ascontiguousarray(grid.celltypes, dtype=_np.uint8)
    # PyVista >= 0.45 names the VTK 9 offsets cell_offsets (offset before).
    offs = grid.cell_offsets if hasattr(type(grid), "cell_offsets") else grid.offset
    offsets = _np.ascontiguousarray(offs, dtype=_np.int64)
    conn = _np.ascontiguousarray(grid.cell_connectivity, dtype=_np.int64)
    pf = _pv_arrays(grid.point_data, n_points, "point")
    cf = _pv_arrays(grid.cell_data, types.shape[0], "cell")
    native = _native.NativeMesh.from_cells(points.reshape(-1), types, offsets, conn, pf, cf)
    # PyVista's active scalars (point data first, as PyVista looks them up) become the
    # mesh's: the field the automatic scene renders. An array left out above is skipped.
    active = getattr(grid, "active_scalars_name", None)
    if not isinstance(active, str):
        for data in (grid.point_data, grid.cell_data):
            active = getattr(data, "active_scalars_name", None)
            if isinstance(active, str):
                break
    if isinstance(active, str) and any(f[0] == active for f in pf + cf):
        native.set_active_scalars(active)
    return Mesh._wrap(native)


def _from_arrays(
    points: Any,
    celltypes: Any,
    offsets: Any,
    connectivity: Any,
    point_fields: Optional[Mapping[str, Any]] = None,
    cell_fields: Optional[Mapping[str, Any]] = None,
) -> Mesh:
    """A mesh of a VTK 9 cell list (``offsets`` one longer than ``celltypes``, starting at
    0) with fields given as dicts of (N,) or (N, k) arrays."""
    p = _points_array(points)
    types = _np.asarray(celltypes)
    if types.ndim != 1 or not _np.issubdtype(types.dtype, _np.integer):
        raise ValueError("celltypes: expected a 1-D integer array")
    if types.size and (int(types.min()) < 0 or int(types.max()) > 255):
        bad = int(_np.flatnonzero((types < 0) | (types > 255))[0])
        raise ValueError(f"cell {bad} has unknown VTK type {int(types[bad])}")

    def fields(d: Optional[Mapping[str, Any]]) -> List[Tuple[str, _np.ndarray, int]]:
        out = []
        for name, values in (d or {}).items():
            v, k = _values_array(name, values)
            out.append((name, _np.ascontiguousarray(v, dtype=_np.float64), k))
        return out

    native = _native.NativeMesh.from_cells(
        p.reshape(-1),
        _np.ascontiguousarray(types, dtype=_np.uint8),
        _np.ascontiguousarray(offsets, dtype=_np.int64).reshape(-1),
        _np.ascontiguousarray(connectivity, dtype=_np.int64).reshape(-1),
        fields(point_fields),
        fields(cell_fields),
    )
    return Mesh._wrap(native)


class _Mpi4pyComm:
    """An mpi4py communicator as the collectives :func:`render_distributed` calls."""

    def __init__(self, comm: Any) -> None:
        from mpi4py import MPI  # only when an mpi4py communicator is given

        self._c = comm
        self._max = MPI.MAX
        self._sum = MPI.SUM
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()

    def alltoall(self, parts: List[_np.ndarray]) -> List[_np.ndarray]:
        return self._c.alltoall(parts)

    def gather(self, a: _np.ndarray) -> Optional[List[_np.ndarray]]:
        return self._c.gather(a, root=0)

    def _reduce(self, a: _np.ndarray, op: Any) -> _np.ndarray:
        a = _np.ascontiguousarray(a, dtype=_np.float64)
        out = _np.empty_like(a)
        self._c.Allreduce(a, out, op=op)
        return out

    def allreduce_max(self, a: _np.ndarray) -> _np.ndarray:
        return self._reduce(a, self._max)

    def allreduce_sum(self, a: _np.ndarray) -> _np.ndarray:
        return self._reduce(a, self._sum)


def render_distributed(
    comm: Any,
    mesh: Optional[Mesh],
    scene: Union[str, Mapping[str, Any]],
    outputs: Optional[Iterable[str]] = None,
) -> Union[None, _np.ndarray, Dict[str, _np.ndarray]]:
    """Render a mesh spread over ranks, exactly: every rank integrates each ray through its
    own cells and the per-ray fragments are composited in depth order, so rank 0's image
    equals :meth:`Mesh.render` of the whole mesh for any partition (see the README's
    "Distributed rendering").

    Collective: every rank calls it with the same ``scene`` (a dict or JSON text; required,
    since the default scene would depend on each rank's cells). The scene is taken as
    given: keys it leaves out take the scene format's defaults, not the automatic scene's
    as in :meth:`Mesh.render` (give every key to render the same image both ways). ``mesh``: this rank's cells
    (ghost cells excluded), or None when it holds none. ``comm``: an mpi4py communicator
    (``MPI.COMM_WORLD``), or any object with ``rank``, ``size``, ``alltoall(list of
    float64 arrays) -> list``, ``gather(array) -> list on rank 0, None elsewhere``,
    ``allreduce_max(array)`` and ``allreduce_sum(array)``. Returns what
    :meth:`Mesh.render` returns on rank 0 (``outputs`` "rgba", "values", "depth") and
    None on the other ranks. An error on any rank raises ``ValueError`` on every rank.
    """
    if scene is None:
        raise ValueError("scene: a distributed render needs a scene (the default one depends on the whole mesh)")
    want = _outputs(outputs)
    if hasattr(comm, "Get_rank") and hasattr(comm, "Allreduce"):
        comm = _Mpi4pyComm(comm)
    native = None if mesh is None else mesh._m
    r = _native.render_distributed(comm, native, _scene_json(scene), "values" in want, "depth" in want)
    if r is None:
        return None
    if outputs is None:
        return r["rgba"]
    return {o: r[o] for o in want}
