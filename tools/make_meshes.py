#!/usr/bin/env python3
"""Build, check and describe the test meshes of tetcast.

Every mesh lies in meshes/ (or --outdir) as
  <name>.vtu         VTK XML UnstructuredGrid (meshio, binary, zlib, header UInt32)
  <name>.scene.json  a tetcast scene (camera fitted to the mesh, transfer function on "f")
and, for the two smallest meshes only, TetGen ASCII files with 0-based indices:
  <name>.node        "# <name>: x y z f lin" then "<n> 3 2 0" then "i x y z f lin"
  <name>.ele         "# <name>: v0 v1 v2 v3 cellid_mod7" then "<m> 4 1" then "i v0 v1 v2 v3 c"

Fields of the generated meshes (the two meshes copied from the VTK peer only have "f"):
  point "f"            sum of four Gaussians, see GAUSSIANS
  point "lin"          x + 2y + 3z (linear, so any linear interpolation of it is exact)
  cell  "cellid_mod7"  (cell index mod 7) as Float64, cell index in the written order

Every tet is written with positive orientation, det[p1-p0, p2-p0, p3-p0] > 0 (VTK_TETRA),
decided with an exact (rational) determinant where the float one is too small to trust;
a tet whose exact determinant is 0 (fTetWild slivers) cannot be oriented and is kept as is.
Points that no tet uses are dropped.

After building, the script checks every mesh found in the output folder (reading the files
back), prints a summary, and rewrites <outdir>/manifest.json and <outdir>/README.md.

The big benchmark meshes (sphere_100k, torus_100k, sphere_1m: the VTK peer's recipes for
`tetcast bench` and tools/bench_vs_vtk.py) are not committed. They are built only when named
or with --big, never by the default run or --all, and only into a folder outside meshes/
(--outdir, e.g. target/big-meshes); that folder gets its own README.md and manifest.json.

Usage (from anywhere; paths are relative to the repository root by default):
  python tools/make_meshes.py                    # all TetGen meshes + the copied peer meshes
  python tools/make_meshes.py --only cavity      # one mesh (repeatable / several names)
  python tools/make_meshes.py --only torus_ftw   # fTetWild: NOT reproducible, overwrites the shipped one
  python tools/make_meshes.py --check-only       # only check the files and rewrite README/manifest
  python tools/make_meshes.py --big --outdir target/big-meshes          # the 3 big meshes (minutes)
  python tools/make_meshes.py --only sphere_100k --outdir target/big-meshes
  python tools/make_meshes.py --check-only --outdir target/big-meshes   # check that folder only
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUTDIR = REPO_ROOT / "meshes"
# shared/ lies beside the repository (../shared relative to the repo root)
DEFAULT_PEER_DIR = REPO_ROOT.parent / "shared" / "peer"

# --------------------------------------------------------------------------------------------
# Fields
GAUSSIANS = [
    # (centre, weight, sigma)
    ((0.8, 0.0, 0.0), 1.0, 0.30),
    ((0.0, 0.8, 0.1), 0.8, 0.25),
    ((-0.6, -0.5, -0.1), 0.9, 0.35),
    ((0.0, 0.0, 0.0), 0.5, 0.50),
]


def field_f(pts: np.ndarray) -> np.ndarray:
    out = np.zeros(len(pts), dtype=np.float64)
    for centre, weight, sigma in GAUSSIANS:
        r2 = ((pts - np.asarray(centre, dtype=np.float64)) ** 2).sum(axis=1)
        out += weight * np.exp(-r2 / (2.0 * sigma * sigma))
    return out


def field_lin(pts: np.ndarray) -> np.ndarray:
    return pts[:, 0] + 2.0 * pts[:, 1] + 3.0 * pts[:, 2]


# --------------------------------------------------------------------------------------------
# Closed triangulated surfaces (outward normals, although TetGen's -p does not need them)
def icosphere(subdivisions: int, radius: float = 1.0, centre=(0.0, 0.0, 0.0)):
    """Icosahedron, each triangle split in 4 `subdivisions` times, projected on the sphere."""
    g = (1.0 + np.sqrt(5.0)) / 2.0
    verts = np.array([[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0],
                      [0, -1, g], [0, 1, g], [0, -1, -g], [0, 1, -g],
                      [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]], dtype=np.float64)
    tris = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
                     [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
                     [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
                     [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    verts /= np.linalg.norm(verts, axis=1, keepdims=True)
    for _ in range(subdivisions):
        # one new vertex per unique edge
        e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
        e.sort(axis=1)
        uniq, inv = np.unique(e, axis=0, return_inverse=True)
        mids = verts[uniq[:, 0]] + verts[uniq[:, 1]]
        mids /= np.linalg.norm(mids, axis=1, keepdims=True)
        m = inv.reshape(3, -1) + len(verts)  # m[0]=mid(v0,v1), m[1]=mid(v1,v2), m[2]=mid(v2,v0)
        a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
        tris = np.concatenate([
            np.stack([a, m[0], m[2]], 1), np.stack([b, m[1], m[0]], 1),
            np.stack([c, m[2], m[1]], 1), np.stack([m[0], m[1], m[2]], 1)])
        verts = np.concatenate([verts, mids])
    return verts * radius + np.asarray(centre, dtype=np.float64), tris


def torus_surface(n_ring: int, n_tube: int, R: float = 1.0, r: float = 0.4):
    """Torus around the z axis: n_ring segments around the ring, n_tube around the tube."""
    i, j = np.meshgrid(np.arange(n_ring), np.arange(n_tube), indexing="ij")
    u = 2.0 * np.pi * i / n_ring
    v = 2.0 * np.pi * j / n_tube
    rho = R + r * np.cos(v)
    pts = np.stack([rho * np.cos(u), rho * np.sin(u), r * np.sin(v)], axis=-1).reshape(-1, 3)

    def vid(a, b):
        return (a % n_ring) * n_tube + (b % n_tube)

    p00, p10, p11, p01 = vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)
    tris = np.concatenate([np.stack([p00, p10, p11], -1).reshape(-1, 3),
                           np.stack([p00, p11, p01], -1).reshape(-1, 3)])
    return pts, tris.astype(np.int64)


def cube_surface(n: int, half: float = 1.0):
    """Surface of [-half, half]^3, each face an n x n grid of squares split in 2 triangles.
    Vertices are keyed by integer lattice coordinates, so the faces share them exactly."""
    key_to_id: dict[tuple[int, int, int], int] = {}
    keys: list[tuple[int, int, int]] = []
    tris: list[tuple[int, int, int]] = []

    def vid(k):
        if k not in key_to_id:
            key_to_id[k] = len(keys)
            keys.append(k)
        return key_to_id[k]

    for axis in range(3):
        a1, a2 = (axis + 1) % 3, (axis + 2) % 3  # (a1, a2, axis) is right-handed
        for side in (0, n):
            for s in range(n):
                for t in range(n):
                    q = []
                    for ds, dt in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        k = [0, 0, 0]
                        k[axis], k[a1], k[a2] = side, s + ds, t + dt
                        q.append(vid(tuple(k)))
                    if side == 0:  # outward normal is -axis: reverse the winding
                        q = q[::-1]
                    tris.append((q[0], q[1], q[2]))
                    tris.append((q[0], q[2], q[3]))
    pts = -half + 2.0 * half * np.asarray(keys, dtype=np.float64) / n
    return pts, np.asarray(tris, dtype=np.int64)


# --------------------------------------------------------------------------------------------
# Exact orientation
def _exact_det(p0, p1, p2, p3) -> Fraction:
    u = [Fraction(float(p1[k])) - Fraction(float(p0[k])) for k in range(3)]
    v = [Fraction(float(p2[k])) - Fraction(float(p0[k])) for k in range(3)]
    w = [Fraction(float(p3[k])) - Fraction(float(p0[k])) for k in range(3)]
    return (u[0] * (v[1] * w[2] - v[2] * w[1])
            - u[1] * (v[0] * w[2] - v[2] * w[0])
            + u[2] * (v[0] * w[1] - v[1] * w[0]))


def orient_sign(pts, i0, i1, i2, i3):
    """Sign of det[p1-p0, p2-p0, p3-p0] for index arrays, exact where the float value is
    small relative to |p1-p0||p2-p0||p3-p0| (1e-12, far above the float error bound)."""
    p0 = pts[i0]
    u, v, w = pts[i1] - p0, pts[i2] - p0, pts[i3] - p0
    det = np.einsum("ij,ij->i", np.cross(u, v), w)
    mag = np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1) * np.linalg.norm(w, axis=1)
    sign = np.sign(det).astype(np.int64)
    unsure = np.nonzero(np.abs(det) <= 1e-12 * mag)[0]
    for k in unsure:
        d = _exact_det(pts[i0[k]], pts[i1[k]], pts[i2[k]], pts[i3[k]])
        sign[k] = (d > 0) - (d < 0)
    return sign, det, len(unsure)


def clean_mesh(pts, tets):
    """Drop unused points and orient every tet positively (odd permutation where needed)."""
    pts = np.asarray(pts, dtype=np.float64)
    tets = np.asarray(tets, dtype=np.int64)
    used = np.unique(tets)
    remap = np.full(len(pts), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    pts, tets = pts[used], remap[tets]
    sign, _, _ = orient_sign(pts, tets[:, 0], tets[:, 1], tets[:, 2], tets[:, 3])
    neg = sign < 0
    tets = tets.copy()
    tets[neg, 2], tets[neg, 3] = tets[neg, 3].copy(), tets[neg, 2].copy()
    info = dict(points_dropped=int(len(remap) - len(used)), tets_flipped=int(neg.sum()),
                tets_exactly_flat=int((sign == 0).sum()))
    return pts, tets, info


# --------------------------------------------------------------------------------------------
# Writers
def write_vtu(path: Path, pts, tets, point_data, cell_data):
    import meshio

    mesh = meshio.Mesh(pts, [("tetra", tets)], point_data=point_data,
                       cell_data={k: [v] for k, v in cell_data.items()})
    meshio.write(str(path), mesh, file_format="vtu", binary=True, compression="zlib")


def write_node_ele(base: Path, name: str, pts, tets, f, lin, cid):
    with open(f"{base}.node", "w") as fh:
        fh.write(f"# {name}: x y z f lin\n")
        fh.write(f"{len(pts)} 3 2 0\n")
        for i, row in enumerate(np.column_stack([pts, f, lin]).tolist()):
            fh.write(f"{i} " + " ".join(repr(x) for x in row) + "\n")
    with open(f"{base}.ele", "w") as fh:
        fh.write(f"# {name}: v0 v1 v2 v3 cellid_mod7  (0-based, det[p1-p0,p2-p0,p3-p0] > 0)\n")
        fh.write(f"{len(tets)} 4 1\n")
        for i, (t, c) in enumerate(zip(tets.tolist(), cid.tolist())):
            fh.write(f"{i} {t[0]} {t[1]} {t[2]} {t[3]} {int(c)}\n")


def read_node_ele(base: Path):
    with open(f"{base}.node") as fh:
        names = fh.readline().split(":", 1)[1].split()[3:]
        n, dim, nattr, nmark = map(int, fh.readline().split())
        rows = np.loadtxt(fh, ndmin=2)
    assert rows.shape == (n, 1 + dim + nattr + nmark) and dim == 3 and len(names) == nattr
    assert (rows[:, 0] == np.arange(n)).all()
    pts = rows[:, 1:4]
    attrs = {nm: rows[:, 4 + k] for k, nm in enumerate(names)}
    with open(f"{base}.ele") as fh:
        fh.readline()
        m, npt, nattr_e = map(int, fh.readline().split())
        rows = np.loadtxt(fh, ndmin=2, dtype=np.int64)
    assert rows.shape == (m, 1 + npt + nattr_e) and npt == 4
    return pts, rows[:, 1:5], attrs, rows[:, 5:]


# --------------------------------------------------------------------------------------------
# Generators. Each returns (points, tets, parameters-dict).
def tetgen_mesh(v, f, holes=(), **switches):
    import tetgen

    params = dict(plc=True, quality=True, minratio=1.5, fixedvolume=True)
    params.update(switches)
    tg = tetgen.TetGen(np.asarray(v, np.float64), np.asarray(f, np.int32))
    for h in holes:
        tg.add_hole([float(x) for x in h])
    nodes, elems, *_ = tg.tetrahedralize(quiet=True, **params)
    params["holes"] = [list(map(float, h)) for h in holes]
    return nodes, elems, params


def gen_sphere_5k():
    v, f = icosphere(3)
    nodes, elems, p = tetgen_mesh(v, f, maxvolume=1.6e-3)
    return nodes, elems, dict(surface=f"icosphere, 3 subdivisions, radius 1 ({len(f)} triangles)", tetgen=p)


def gen_torus_8k():
    v, f = torus_surface(48, 16)
    nodes, elems, p = tetgen_mesh(v, f, maxvolume=7e-4)
    return nodes, elems, dict(surface=f"torus R=1 r=0.4, 48 x 16 grid ({len(f)} triangles)", tetgen=p)


def gen_cavity():
    vc, fc = cube_surface(8)
    vs, fs = icosphere(2, radius=0.5)
    v = np.concatenate([vc, vs])
    f = np.concatenate([fc, fs + len(vc)])
    nodes, elems, p = tetgen_mesh(v, f, holes=[(0.0, 0.0, 0.0)], maxvolume=3e-3)
    return nodes, elems, dict(
        surface=f"cube [-1,1]^3, 8 x 8 squares per face ({len(fc)} triangles) + icosphere, "
                f"2 subdivisions, radius 0.5 ({len(fs)} triangles), hole point (0,0,0)",
        tetgen=p)


def gen_two_spheres():
    va, fa = icosphere(2, radius=0.5, centre=(-0.7, 0.0, 0.0))
    vb, fb = icosphere(2, radius=0.5, centre=(0.7, 0.0, 0.0))
    v = np.concatenate([va, vb])
    f = np.concatenate([fa, fb + len(va)])
    nodes, elems, p = tetgen_mesh(v, f, maxvolume=6e-4)
    return nodes, elems, dict(
        surface=f"2 icospheres, 2 subdivisions, radius 0.5, centres (+-0.7,0,0) ({len(f)} triangles)",
        tetgen=p)


# Big benchmark meshes: the VTK peer's recipes (SPHERE_TARGETS / TORUS_TETGEN_TARGETS in
# shared/peer/make_meshes.py), same TetGen switches: -pq1.5a<maxvolume> plus a Steiner point cap
# (-S) far above TetGen's default of 100000, which would stop sphere_1m at about 630k tets.
BIG_STEINERLEFT = 100_000_000


def gen_sphere_big(subdivisions: int, maxvolume: float):
    v, f = icosphere(subdivisions)
    nodes, elems, p = tetgen_mesh(v, f, maxvolume=maxvolume, steinerleft=BIG_STEINERLEFT)
    return nodes, elems, dict(
        surface=f"icosphere, {subdivisions} subdivisions, radius 1 ({len(f)} triangles)", tetgen=p)


def gen_sphere_100k():
    return gen_sphere_big(4, 7.5e-5)


def gen_sphere_1m():
    return gen_sphere_big(5, 7.5e-6)


def gen_torus_100k():
    v, f = torus_surface(96, 32)
    nodes, elems, p = tetgen_mesh(v, f, maxvolume=6e-5, steinerleft=BIG_STEINERLEFT)
    return nodes, elems, dict(surface=f"torus R=1 r=0.4, 96 x 32 grid ({len(f)} triangles)", tetgen=p)


FTW_PARAMS = dict(edge_length_abs=0.065, optimize=False)


def gen_torus_ftw():
    import pytetwild

    v, f = torus_surface(64, 22)
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)  # fTetWild writes __tracked_surface.stl into the working directory
        try:
            nodes, tets = pytetwild.tetrahedralize(v, f.astype(np.int32), quiet=True, **FTW_PARAMS)
        finally:
            os.chdir(cwd)
    return nodes, tets, dict(surface=f"torus R=1 r=0.4, 64 x 22 grid ({len(f)} triangles)",
                             pytetwild=dict(FTW_PARAMS))


# --------------------------------------------------------------------------------------------
# Catalogue
PEER_CAMERA_EYE = [3.6, -3.0, 2.4]
DEFAULT_TF = {
    "color": [[0.00, 0.10, 0.10, 0.60], [0.30, 0.10, 0.60, 0.90], [0.55, 0.20, 0.90, 0.30],
              [0.80, 1.00, 0.85, 0.10], [1.20, 1.00, 0.15, 0.05]],
    "opacity": [[0.00, 0.00], [0.10, 0.00], [0.40, 0.15], [0.70, 0.35], [1.20, 0.90]],
    "unit_distance": 0.35,
    "opacity_model": "attenuation",
}
# For the cube with a cavity: f is below 0.1 near the cube's corners (transparent with the
# default TF), and the cavity is where f would be highest. A floor of opacity everywhere makes
# the cube a glowing block whose brightness follows the path length through material, so the
# cavity shows as a darker, sharply bounded disc; the f-dependent part keeps the colours.
CAVITY_TF = {
    "color": DEFAULT_TF["color"],
    "opacity": [[0.00, 0.10], [0.30, 0.14], [0.60, 0.30], [1.20, 0.60]],
    "unit_distance": 0.35,
    "opacity_model": "attenuation",
}

MESHES = {
    "sphere_5k": dict(gen=gen_sphere_5k, shape="unit sphere", convex=True, generator="TetGen",
                      deterministic=True, node_ele=False),
    "torus_8k": dict(gen=gen_torus_8k, shape="torus R=1, r=0.4 (genus 1)", convex=False,
                     generator="TetGen", deterministic=True, node_ele=False),
    "cavity": dict(gen=gen_cavity, shape="cube [-1,1]^3 with a spherical cavity r=0.5 (void)",
                   convex=False, generator="TetGen (hole point)", deterministic=True,
                   node_ele=True, tf=CAVITY_TF),
    "two_spheres": dict(gen=gen_two_spheres, shape="2 disjoint spheres r=0.5 at (+-0.7,0,0)",
                        convex=False, generator="TetGen", deterministic=True, node_ele=True),
    "torus_ftw": dict(gen=gen_torus_ftw, shape="torus R=1, r=0.4, slivers", convex=False,
                      generator="fTetWild (pytetwild, optimize=False)", deterministic=False,
                      node_ele=False, explicit=True),
    "torus_tw": dict(copy="meshes/torus_tw.vtu", shape="torus R=1, r=0.4, slivers", convex=False,
                     generator="fTetWild (VTK peer's file, copied as is)", deterministic=False,
                     node_ele=False, peer_camera=True),
    "sphere_10k": dict(copy="meshes/sphere_10k.vtu", shape="unit sphere", convex=True,
                       generator="TetGen (VTK peer's file, copied as is)", deterministic=True,
                       node_ele=False, peer_camera=True),
    # big benchmark meshes: not committed, never in meshes/ (see BIG_MESHES); the peer's camera,
    # as the bench and tools/bench_vs_vtk.py use
    "sphere_100k": dict(gen=gen_sphere_100k, shape="unit sphere", convex=True, generator="TetGen",
                        deterministic=True, node_ele=False, big=True, peer_camera=True),
    "torus_100k": dict(gen=gen_torus_100k, shape="torus R=1, r=0.4 (genus 1)", convex=False,
                       generator="TetGen", deterministic=True, node_ele=False, big=True,
                       peer_camera=True),
    "sphere_1m": dict(gen=gen_sphere_1m, shape="unit sphere", convex=True, generator="TetGen",
                      deterministic=True, node_ele=False, big=True, peer_camera=True),
}
BIG_MESHES = [n for n, s in MESHES.items() if s.get("big")]
BIG_OUTDIR_HINT = "target/big-meshes"


# --------------------------------------------------------------------------------------------
# Scene
def fit_eye(pts, fill=0.9, fov_deg=30.0):
    """Eye on the ray through PEER_CAMERA_EYE, at the distance where the mesh's projection just
    reaches `fill` of the half image (square image, vertical fov = horizontal fov)."""
    d = np.asarray(PEER_CAMERA_EYE, float)
    d /= np.linalg.norm(d)
    up = np.array([0.0, 0.0, 1.0])
    right = np.cross(-d, up)
    right /= np.linalg.norm(right)
    cam_up = np.cross(right, -d)
    t = np.tan(np.radians(fov_deg) / 2.0)

    def extent(dist):
        rel = pts - d * dist
        depth = rel @ -d
        return max(np.abs(rel @ right / depth).max(), np.abs(rel @ cam_up / depth).max()) / t

    lo, hi = np.linalg.norm(pts, axis=1).max() * 1.01, 100.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if extent(mid) > fill else (lo, mid)
    scale = np.ceil(hi / np.linalg.norm(PEER_CAMERA_EYE) * 100.0) / 100.0
    eye = [round(x * scale, 4) for x in PEER_CAMERA_EYE]
    return eye, extent(np.linalg.norm(eye))


def scene_json(eye, tf):
    return {
        "image": {"width": 256, "height": 256},
        "camera": {"projection": "perspective", "eye": eye, "target": [0, 0, 0], "up": [0, 0, 1],
                   "fov_y_deg": 30},
        "field": "f",
        "transfer_function": tf,
        "mode": "dvr",
        "background": [0, 0, 0, 1],
    }


def dump_scene(path: Path, scene):
    """JSON with one control point per line, as in the contract."""
    tf = scene["transfer_function"]
    row = lambda r: "[" + ", ".join(f"{x:.2f}" for x in r) + "]"
    lines = [
        "{",
        f'  "image": {json.dumps(scene["image"])},',
        f'  "camera": {json.dumps(scene["camera"])},',
        f'  "field": {json.dumps(scene["field"])},',
        '  "transfer_function": {',
        '    "color":   [' + ", ".join(row(r) for r in tf["color"]) + "],",
        '    "opacity": [' + ", ".join(row(r) for r in tf["opacity"]) + "],",
        f'    "unit_distance": {tf["unit_distance"]},',
        f'    "opacity_model": {json.dumps(tf["opacity_model"])}',
        "  },",
        f'  "mode": {json.dumps(scene["mode"])},',
        f'  "background": {json.dumps(scene["background"])}',
        "}",
    ]
    text = "\n".join(lines) + "\n"
    assert json.loads(text) == json.loads(json.dumps(scene)), "scene serialisation mismatch"
    path.write_text(text)


# --------------------------------------------------------------------------------------------
# Checks
class DSU:
    def __init__(self, n):
        self.p = list(range(n))

    def find(self, a):
        p = self.p
        while p[a] != a:
            p[a] = p[p[a]]
            a = p[a]
        return a

    def union(self, a, b):
        a, b = self.find(a), self.find(b)
        if a != b:
            self.p[max(a, b)] = min(a, b)

    def count(self):
        return len({self.find(i) for i in range(len(self.p))})


TET_FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])  # face k is opposite vertex k


def check_mesh(pts, tets):
    n_t = len(tets)
    s = {"points": int(len(pts)), "tets": int(n_t)}
    s["unused_points"] = int(len(pts) - len(np.unique(tets)))
    sign, det, n_exact = orient_sign(pts, tets[:, 0], tets[:, 1], tets[:, 2], tets[:, 3])
    vol = det / 6.0
    s["negative_tets"] = int((sign < 0).sum())
    s["zero_tets_exact"] = int((sign == 0).sum())
    s["zero_tets_float"] = int((vol == 0.0).sum())
    s["min_volume"] = float(vol.min())
    s["max_volume"] = float(vol.max())
    s["total_volume"] = float(vol.sum())
    s["tets_vol_lt_1e-9"] = int((vol < 1e-9).sum())
    s["tets_vol_lt_1e-12"] = int((vol < 1e-12).sum())
    s["exact_orientation_tests"] = n_exact
    odd = np.nonzero((sign <= 0) | (vol <= 0.0))[0]
    s["odd_tets"] = [dict(index=int(k), float_volume=float(vol[k]),
                          exact_volume=float(_exact_det(*pts[tets[k]]) / 6))
                     for k in odd[:20]]

    # faces: sort the 3 vertex ids, group equal faces
    fv = tets[:, TET_FACES].reshape(-1, 3)
    owner = np.repeat(np.arange(n_t), 4)
    opp = tets[:, [0, 1, 2, 3]].reshape(-1)
    key = np.sort(fv, axis=1)
    uniq, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    s["faces"] = int(len(uniq))
    s["boundary_faces"] = int((cnt == 1).sum())
    s["interior_faces"] = int((cnt == 2).sum())
    s["faces_shared_by_more_than_2"] = int((cnt > 2).sum())
    s["conforming"] = bool((cnt <= 2).all())
    assert 4 * n_t == s["boundary_faces"] + 2 * s["interior_faces"] + int(cnt[cnt > 2].sum())

    # interior faces: the two opposite vertices must lie on opposite sides
    order = np.argsort(inv, kind="stable")
    ic = cnt[inv[order]]
    pair = order[ic == 2].reshape(-1, 2)
    fa = fv[pair[:, 0]]
    sa, _, _ = orient_sign(pts, fa[:, 0], fa[:, 1], fa[:, 2], opp[pair[:, 0]])
    sb, _, _ = orient_sign(pts, fa[:, 0], fa[:, 1], fa[:, 2], opp[pair[:, 1]])
    s["folded_interior_faces"] = int(((sa * sb) > 0).sum())
    s["interior_faces_touching_flat_tet"] = int(((sa * sb) == 0).sum())

    dsu = DSU(n_t)
    for a, b in zip(owner[pair[:, 0]].tolist(), owner[pair[:, 1]].tolist()):
        dsu.union(a, b)
    s["components"] = dsu.count()

    # boundary surface: closed 2-manifold? Euler characteristic, components
    bsel = order[ic == 1]
    bf = fv[bsel]
    e = np.sort(np.concatenate([bf[:, [0, 1]], bf[:, [1, 2]], bf[:, [2, 0]]]), axis=1)
    ue, einv, ecnt = np.unique(e, axis=0, return_inverse=True, return_counts=True)
    s["boundary_edges_not_shared_by_2_faces"] = int((ecnt != 2).sum())
    s["boundary_euler_characteristic"] = int(len(np.unique(bf)) - len(ue) + len(bf))
    einv = einv.reshape(3, -1)
    bdsu = DSU(len(bf))
    eorder = np.argsort(einv.reshape(-1), kind="stable")
    efaces = np.tile(np.arange(len(bf)), 3)[eorder]
    ekeys = einv.reshape(-1)[eorder]
    for k in range(1, len(ekeys)):
        if ekeys[k] == ekeys[k - 1]:
            bdsu.union(int(efaces[k]), int(efaces[k - 1]))
    s["boundary_surfaces"] = bdsu.count()
    s["bounds"] = [[float(x) for x in pts.min(0)], [float(x) for x in pts.max(0)]]
    return s


def load_vtu(path: Path):
    import meshio

    m = meshio.read(str(path))
    tets = m.cells_dict["tetra"].astype(np.int64)
    assert len(m.cells) == 1, f"{path}: more than one cell block"
    cell = {k: v[0] for k, v in m.cell_data.items()}
    return np.asarray(m.points, np.float64), tets, dict(m.point_data), cell


def check_file(outdir: Path, name: str):
    path = outdir / f"{name}.vtu"
    pts, tets, pdata, cdata = load_vtu(path)
    s = check_mesh(pts, tets)
    s["point_fields"] = sorted(pdata)
    s["cell_fields"] = sorted(cdata)
    if "f" in pdata:
        s["f_range"] = [float(pdata["f"].min()), float(pdata["f"].max())]
        s["f_max_abs_error_vs_analytic"] = float(np.abs(pdata["f"] - field_f(pts)).max())
    if "lin" in pdata:
        s["lin_max_abs_error"] = float(np.abs(pdata["lin"] - field_lin(pts)).max())
    if "cellid_mod7" in cdata:
        assert (cdata["cellid_mod7"] == np.arange(len(tets)) % 7).all()
        assert cdata["cellid_mod7"].dtype == np.float64
    s["files"] = {}
    for ext in (".vtu", ".node", ".ele", ".scene.json"):
        p = outdir / f"{name}{ext}"
        if p.exists():
            s["files"][p.name] = p.stat().st_size
    if (outdir / f"{name}.node").exists():
        npts, ntets, attrs, eattr = read_node_ele(outdir / name)
        assert np.array_equal(npts, pts) and np.array_equal(ntets, tets), f"{name}: .node/.ele differ from .vtu"
        for k, a in attrs.items():
            assert np.array_equal(a, pdata[k]), f"{name}.node: attribute {k} differs"
        assert np.array_equal(eattr[:, 0], np.arange(len(tets)) % 7)
    return s


def print_summary(name, s):
    print(f"[{name}] points {s['points']}, tets {s['tets']}, boundary faces {s['boundary_faces']}, "
          f"components {s['components']}, boundary surfaces {s['boundary_surfaces']} "
          f"(chi {s['boundary_euler_characteristic']}), conforming {s['conforming']}, "
          f"folded faces {s['folded_interior_faces']}")
    print(f"[{name}] volume {s['total_volume']:.6f}, min tet vol {s['min_volume']:.3e}, "
          f"<1e-9: {s['tets_vol_lt_1e-9']}, <1e-12: {s['tets_vol_lt_1e-12']}, "
          f"==0: {s['zero_tets_float']} (exact 0: {s['zero_tets_exact']}), negative: {s['negative_tets']}, "
          f"unused points {s['unused_points']}, fields {s['point_fields']} / {s['cell_fields']}", flush=True)


# --------------------------------------------------------------------------------------------
# Build
def build(outdir: Path, name: str, peer_dir: Path):
    spec = MESHES[name]
    t0 = time.time()
    meta = {}
    if "copy" in spec:
        src = peer_dir / spec["copy"]
        if not src.exists():
            raise SystemExit(f"{src} not found: pass --peer-dir (the VTK peer's folder)")
        shutil.copyfile(src, outdir / f"{name}.vtu")
        meta["source"] = "VTK peer: shared/peer/" + spec["copy"]
    else:
        nodes, tets, meta = spec["gen"]()
        pts, tets, info = clean_mesh(nodes, tets)
        meta.update(info)
        f, lin = field_f(pts), field_lin(pts)
        cid = (np.arange(len(tets)) % 7).astype(np.float64)
        write_vtu(outdir / f"{name}.vtu", pts, tets, {"f": f, "lin": lin}, {"cellid_mod7": cid})
        base = outdir / name
        if spec["node_ele"]:
            write_node_ele(base, name, pts, tets, f, lin, cid)
        else:
            for ext in (".node", ".ele"):
                Path(f"{base}{ext}").unlink(missing_ok=True)
    meta["build_seconds"] = round(time.time() - t0, 2)
    # the scene
    pts, *_ = load_vtu(outdir / f"{name}.vtu")
    if spec.get("peer_camera"):
        eye = list(PEER_CAMERA_EYE)
    else:
        eye, _ = fit_eye(pts)
    dump_scene(outdir / f"{name}.scene.json", scene_json(eye, spec.get("tf", DEFAULT_TF)))
    print(f"[{name}] built in {meta['build_seconds']} s", flush=True)
    return meta


def camera_fill(pts, eye):
    d = -np.asarray(eye, float)
    dist = np.linalg.norm(d)
    d /= dist
    right = np.cross(d, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, d)
    rel = pts - np.asarray(eye, float)
    depth = rel @ d
    t = np.tan(np.radians(15.0))
    return float(max(np.abs(rel @ right / depth).max(), np.abs(rel @ up / depth).max()) / t)


def human(n):
    if n >= 1024 * 1024:
        return f"{n / 1024 / 1024:.1f} MiB"
    return f"{n / 1024:.0f} KiB" if n >= 1024 else f"{n} B"


def folder_label(outdir: Path) -> str:
    """How the docs name the output folder: relative to the repository root when inside it."""
    try:
        return outdir.resolve().relative_to(REPO_ROOT).as_posix() + "/"
    except ValueError:
        return outdir.resolve().as_posix() + "/"


def and_list(names) -> str:
    names = [f"`{n}`" for n in names]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def write_docs(outdir: Path, stats: dict, metas: dict):
    """Rewrite <outdir>/manifest.json and <outdir>/README.md, describing the meshes of `stats`
    (those found in outdir). For meshes/ the text is the committed one; any other folder gets a
    description of what it holds, and meshes/ is not touched."""
    default = outdir.resolve() == DEFAULT_OUTDIR.resolve()
    label = folder_label(outdir)
    outarg = "" if default else f" --outdir {label.rstrip('/')}"
    manifest = {"gaussians": GAUSSIANS, "meshes": {}}
    old = {}
    if (outdir / "manifest.json").exists():
        old = json.loads((outdir / "manifest.json").read_text()).get("meshes", {})
    for name, s in stats.items():
        spec = MESHES[name]
        entry = dict(shape=spec["shape"], generator=spec["generator"], convex=spec["convex"],
                     deterministic=spec["deterministic"])
        entry["parameters"] = metas.get(name) or old.get(name, {}).get("parameters", {})
        if not spec.get("big"):  # the big meshes keep their build time (not committed anyway)
            entry["parameters"].pop("build_seconds", None)
        entry.update(s)
        manifest["meshes"][name] = entry
    (outdir / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")

    big = [n for n in stats if MESHES[n].get("big")]
    copied = [n for n in stats if "copy" in MESHES[n]]
    total = sum(sum(s["files"].values()) for s in stats.values())
    total += (outdir / "manifest.json").stat().st_size
    L = []
    if default:
        L.append("# Test meshes for tetcast\n")
    else:
        L.append(f"# Meshes for tetcast in `{label}`\n")
    L.append("Generated by `tools/make_meshes.py` (see `tools/README.md`); this file and `manifest.json` "
             "(every number below, plus bounds and generator parameters, machine-readable) are rewritten "
             "by that script from the files themselves.\n")
    if not default:
        L.append(f"This folder is not committed: it was written by `tools/make_meshes.py{outarg}`, and this "
                 "file describes only the meshes in it (the committed test meshes are described in "
                 "`meshes/README.md`)."
                 + (f" {and_list(big)} {'is a big benchmark mesh' if len(big) == 1 else 'are the big benchmark meshes'} "
                    "(the VTK peer's recipes), for `tetcast bench` and "
                    f"`tools/bench_vs_vtk.py --mesh-dir {label.rstrip('/')}`; "
                    "`tools/make_meshes.py` never writes them into `meshes/`." if big else "") + "\n")
    L.append("Conventions: in the generated meshes every tet has `det[p1-p0, p2-p0, p3-p0] > 0` "
             "(VTK_TETRA orientation), decided with an exact rational determinant for slivers (a tet whose "
             "exact determinant is 0 could not be oriented; the *flat* column counts them). "
             + ("The copied `torus_tw.vtu` is kept byte for byte as the peer wrote it, and the peer oriented "
                "by the float determinant: see the *negative* column. " if "torus_tw" in stats else "")
             + "No unused points; "
             "`.vtu` is VTK XML UnstructuredGrid, binary, zlib-compressed, `header_type=\"UInt32\"`, "
             "points Float64; `connectivity`, `offsets` and `types` all Int64 (meshio writes `types` as Int64, "
             "not UInt8); fields Float64; one `tetra` block. Each binary DataArray is the base64 of the "
             "zlib block header (UInt32 words: nblocks, block size, last block size, compressed sizes) "
             "followed by a separate base64 string of the compressed blocks (VTK's convention: the first "
             "8 characters give nblocks, and the header takes 4*ceil((12 + 4*nblocks)/3) characters). Everything is centred at the origin.\n")
    only_f = sorted(n for n in copied if "lin" not in stats[n]["point_fields"])
    L.append((f"Fields (the copied peer meshes {', '.join(f'`{n}`' for n in only_f)} have only `f`):\n"
              if only_f else "Fields:\n"))
    L.append("- point `f` = sum_i w_i exp(-|x-c_i|^2 / (2 s_i^2)) with (c, w, s) = ((0.8,0,0), 1.0, 0.3), "
             "((0,0.8,0.1), 0.8, 0.25), ((-0.6,-0.5,-0.1), 0.9, 0.35), ((0,0,0), 0.5, 0.5); "
             "the same function as the VTK peer's, evaluated at the points.")
    L.append("- point `lin` = x + 2y + 3z (linear: any linear interpolation of it inside a tet is exact).")
    L.append("- cell `cellid_mod7` = (cell index mod 7) as Float64, cell index in the written order.\n")
    with_node = [n for n, s in stats.items() if f"{n}.node" in s["files"]]
    if with_node:
        L.append(f"`.node`/`.ele` (TetGen ASCII, 0-based, only for {and_list(with_node)}): the first line "
                 "of `.node` is `# NAME: x y z f lin` (attribute names after x y z), then `<n> 3 2 0`, then "
                 "`i x y z f lin` with shortest round-trip floats (`repr`), bit-identical to the `.vtu`. "
                 "`.ele`: `# NAME: v0 v1 v2 v3 cellid_mod7 ...`, then `<m> 4 1`, then `i v0 v1 v2 v3 c` "
                 "(one integer tet attribute = cellid_mod7).\n")
    L.append("## Files\n")
    L.append("| name | shape | generator | tets | points | fields (point / cell) | convex | reproducible | files (size) |")
    L.append("|---|---|---|---:|---:|---|---|---|---|")
    for name, s in stats.items():
        spec = MESHES[name]
        files = ", ".join(f"`{k}` ({human(v)})" for k, v in s["files"].items())
        L.append(f"| `{name}` | {spec['shape']} | {spec['generator']} | {s['tets']} | {s['points']} | "
                 f"{', '.join(s['point_fields'])} / {', '.join(s['cell_fields']) or '-'} | "
                 f"{'yes' if spec['convex'] else 'no'} | "
                 f"{'yes (byte-identical rerun)' if spec['deterministic'] and 'copy' not in spec else ('no: shipped' if not spec['deterministic'] else 'copied')} | {files} |")
    L.append(f"\nTotal size of `{label}`: about {total / 1024 / 1024:.2f} MiB.\n")
    L.append(f"## Checks (`python tools/make_meshes.py --check-only{outarg}`)\n")
    L.append("Volumes from the float determinant / 6. *flat* = exact determinant 0 (rational arithmetic). "
             "*folded* = interior faces whose two opposite vertices lie strictly on the same side "
             "(tangled mesh). *χ* = Euler characteristic of the boundary surface (2 per sphere, 0 per torus).\n")
    L.append("| name | points | tets | boundary faces | interior faces | faces in >2 tets | components | "
             "boundary surfaces (χ) | total volume | min tet volume | vol < 1e-9 | vol < 1e-12 | vol == 0 | flat (exact) | negative | folded | camera fill |")
    L.append("|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, s in stats.items():
        L.append(f"| `{name}` | {s['points']} | {s['tets']} | {s['boundary_faces']} | {s['interior_faces']} | "
                 f"{s['faces_shared_by_more_than_2']} | {s['components']} | {s['boundary_surfaces']} "
                 f"({s['boundary_euler_characteristic']}) | {s['total_volume']:.4f} | {s['min_volume']:.3e} | "
                 f"{s['tets_vol_lt_1e-9']} | {s['tets_vol_lt_1e-12']} | {s['zero_tets_float']} | "
                 f"{s['zero_tets_exact']} | {s['negative_tets']} | {s['folded_interior_faces']} | "
                 f"{s['camera_fill']:.2f} |")
    for name, s in stats.items():
        if s["odd_tets"]:
            L.append(f"\n`{name}`: tets whose float volume is <= 0 or whose exact orientation is not "
                     "positive (index: float volume / exact volume): "
                     + ", ".join(f"{t['index']}: {t['float_volume']:.3g} / {t['exact_volume']:.3g}"
                                 for t in s["odd_tets"]) + ".")
    L.append("\n*camera fill*: the largest |x| or |y| of the mesh's projection in the scene's camera, as a "
             "fraction of the half image (1.0 = touches the border).\n")
    shapes = [MESHES[n]["shape"] for n in stats]
    exact = []
    if "unit sphere" in shapes:
        exact.append("unit sphere 4.18879 (the inscribed icosphere polyhedron is smaller)")
    if any(sh.startswith("torus") for sh in shapes):
        exact.append("torus 2π²Rr² = 3.15827")
    if "cavity" in stats:
        exact.append("cube with cavity 8 − 0.52360 = 7.47640")
    if "two_spheres" in stats:
        exact.append("two spheres 1.04720")
    if exact:
        L.append("Exact volumes for comparison: " + ", ".join(exact) + ".\n")
    L.append("## Scenes\n")
    peer = sorted(n for n in stats if MESHES[n].get("peer_camera"))
    fitted = [n for n in stats if not MESHES[n].get("peer_camera")]
    if fitted or not stats:
        eye_text = ("eye on the ray through (3.6, -3.0, 2.4) (the VTK peer's `camera.json`) at the distance "
                    "where the mesh fills about 90% of the half image"
                    + (f"; {and_list(peer)} keep{'s' if len(peer) == 1 else ''} the peer's "
                       "eye (3.6, -3.0, 2.4) exactly, for comparisons with VTK" if peer else "") + ".")
    else:
        eye_text = ("eye (3.6, -3.0, 2.4) exactly (the VTK peer's `camera.json`, the camera "
                    "`tools/bench_vs_vtk.py` uses), for comparisons with VTK.")
    L.append("`<name>.scene.json` is a tetcast scene: 256 x 256, perspective, fov_y 30°, target the origin, "
             f"up +z, {eye_text} Transfer function: the peer's `tf.json` "
             "on `f` with `\"opacity_model\": \"attenuation\"` (tau = opacity / unit_distance)"
             + (", except `cavity`, whose opacity has a floor of 0.10 (0.10 at f=0, 0.14 at 0.3, 0.30 at 0.6, 0.60 at 1.2) "
                "so that the whole cube glows with a brightness that follows the path length through material, "
                "and the void shows as a darker disc" if "cavity" in stats else "") + ".\n")
    L.append("| name | eye |")
    L.append("|---|---|")
    for name in stats:
        sc = json.loads((outdir / f"{name}.scene.json").read_text())
        L.append(f"| `{name}` | {sc['camera']['eye']} |")
    L.append("\n## Regenerating\n")
    if default:
        L.append("```sh\npython3 -m venv .venv && .venv/bin/pip install -r tools/requirements.txt\n"
                 ".venv/bin/python tools/make_meshes.py                  # TetGen meshes + copies of the peer's files\n"
                 ".venv/bin/python tools/make_meshes.py --only torus_ftw # fTetWild: a different mesh each run\n"
                 "```\n")
        L.append("TetGen meshes (`sphere_5k`, `torus_8k`, `cavity`, `two_spheres`) are deterministic: a rerun "
                 "with the pinned versions rewrites byte-identical files. fTetWild meshes (`torus_ftw`, "
                 "`torus_tw`) are not: the tet count changes from run to run, so they are shipped, and the "
                 "default run does not touch `torus_ftw`. `sphere_10k.vtu` and `torus_tw.vtu` are copied "
                 "byte for byte from the VTK peer (`shared/peer/meshes/`, `--peer-dir` to point elsewhere).\n")
    else:
        cmd = (" --big" if big and set(BIG_MESHES) <= set(stats) and len(big) == len(stats)
               else " --only " + " ".join(stats)) if stats else ""
        L.append("```sh\npython3 -m venv .venv && .venv/bin/pip install -r tools/requirements.txt\n"
                 f".venv/bin/python tools/make_meshes.py{cmd}{outarg}\n```\n")
        det = [n for n in stats if MESHES[n]["deterministic"] and "copy" not in MESHES[n]]
        if det:
            L.append(f"TetGen meshes ({and_list(det)}) are deterministic: a rerun with the pinned versions "
                     "rewrites byte-identical files.\n")
    L.append("Generator parameters (also in `manifest.json`):\n")
    for name in stats:
        p = manifest["meshes"][name]["parameters"]
        if "copy" in MESHES[name]:
            continue
        L.append(f"- `{name}`: {p.get('surface', '?')}; "
                 + (f"TetGen {json.dumps(p['tetgen'])}" if "tetgen" in p else f"pytetwild {json.dumps(p.get('pytetwild'))}")
                 + (f"; built (mesher, orientation, writing) in {p['build_seconds']} s"
                    if MESHES[name].get("big") and "build_seconds" in p else ""))
    (outdir / "README.md").write_text("\n".join(L) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--outdir", type=Path, default=DEFAULT_OUTDIR,
                    help="output folder (default: meshes/ at the repository root)")
    ap.add_argument("--only", nargs="+", action="extend", metavar="NAME", choices=list(MESHES),
                    help=f"build only these ({', '.join(MESHES)})")
    ap.add_argument("--all", action="store_true",
                    help="build everything for meshes/, fTetWild included (not the big meshes)")
    ap.add_argument("--big", action="store_true",
                    help=f"build the big benchmark meshes ({', '.join(BIG_MESHES)}; minutes) "
                         f"into --outdir, which must not be meshes/ (e.g. {BIG_OUTDIR_HINT})")
    ap.add_argument("--check-only", action="store_true", help="build nothing, check the files")
    ap.add_argument("--peer-dir", type=Path, default=DEFAULT_PEER_DIR,
                    help="the VTK peer's folder with meshes/torus_tw.vtu, meshes/sphere_10k.vtu "
                         "(default: ../shared/peer from the repository root)")
    a = ap.parse_args()
    outdir = a.outdir.resolve()
    if a.check_only:
        names = []
    else:
        if a.only:
            names = list(a.only)
        elif a.big and not a.all:
            names = []
        else:
            names = [n for n, s in MESHES.items()
                     if not s.get("big") and (a.all or not s.get("explicit"))]
        if a.big:
            names += BIG_MESHES
        names = list(dict.fromkeys(names))
    big = [n for n in names if MESHES[n].get("big")]
    default_dir = DEFAULT_OUTDIR.resolve()
    if big and (outdir == default_dir or default_dir in outdir.parents):
        print(f"make_meshes.py: refusing to write {', '.join(big)} into {outdir}: the big "
              f"benchmark meshes are not committed and must not go into meshes/. Pass --outdir, "
              f"e.g. --outdir {BIG_OUTDIR_HINT}", file=sys.stderr)
        return 2
    outdir.mkdir(parents=True, exist_ok=True)
    metas = {}
    for name in names:
        metas[name] = build(outdir, name, a.peer_dir)
    stats = {}
    for name in MESHES:
        if (outdir / f"{name}.vtu").exists():
            s = check_file(outdir, name)
            sc = json.loads((outdir / f"{name}.scene.json").read_text())
            pts, *_ = load_vtu(outdir / f"{name}.vtu")
            s["camera_fill"] = camera_fill(pts, sc["camera"]["eye"])
            print_summary(name, s)
            stats[name] = s
    write_docs(outdir, stats, metas)
    print(f"wrote {outdir / 'README.md'} and {outdir / 'manifest.json'}")


if __name__ == "__main__":
    sys.exit(main())
