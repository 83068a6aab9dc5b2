"""Shared fixtures: the repository's committed meshes and the CLI binary (TETCAST_BIN)."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
MESHES = REPO / "meshes"
DATA = REPO / "tests" / "data"


def unit_tet():
    """One positively oriented tet and its points."""
    points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
    return points, np.array([[0, 1, 2, 3]])


def cube_tets(n=4, jitter=0.0, seed=1):
    """A cube of n^3 lattice cells, each split into 6 tets (conforming), optionally with
    interior points jittered; points (N, 3) float64 and tets (M, 4) int64."""
    g = np.arange(n + 1, dtype=np.float64) / n
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    if jitter:
        rng = np.random.default_rng(seed)
        inner = np.all((pts > 0) & (pts < 1), axis=1)
        pts[inner] += rng.uniform(-jitter, jitter, size=(inner.sum(), 3)) / n
    idx = lambda i, j, k: (i * (n + 1) + j) * (n + 1) + k  # noqa: E731
    tets = []
    for i in range(n):
        for j in range(n):
            for k in range(n):
                c = [idx(i + a, j + b, k + d) for a in (0, 1) for b in (0, 1) for d in (0, 1)]
                # Kuhn split along the diagonal c[0]-c[7]: 6 tets through the 3! paths.
                for a, b in ((4, 6), (4, 5), (2, 6), (2, 3), (1, 5), (1, 3)):
                    tets.append([c[0], c[a], c[b], c[7]])
    return pts, np.array(tets, dtype=np.int64)


def scene_for(field, size=64, **tf):
    """A small scene looking at the unit cube, colour map over [0, 1]."""
    tfd = {"preset": "Viridis (matplotlib)", "range": [0.0, 1.0], "opacity_ramp": [0.1, 0.8]}
    tfd.update(tf)
    return {
        "image": {"width": size, "height": size},
        "camera": {
            "projection": "perspective",
            "eye": [2.2, -1.6, 1.9],
            "target": [0.5, 0.5, 0.5],
            "up": [0, 0, 1],
            "fov_y_deg": 35,
        },
        "field": field,
        "transfer_function": tfd,
    }


@pytest.fixture(scope="session")
def tetcast_bin():
    """The CLI binary from TETCAST_BIN (python/ci.sh sets it); skipped without it."""
    b = os.environ.get("TETCAST_BIN")
    if not b:
        pytest.skip("TETCAST_BIN is not set: no CLI binary to compare with (python/ci.sh sets it)")
    if not Path(b).is_file():
        pytest.fail(f"TETCAST_BIN={b} is not a file")
    return b


def run_cli(binary, *args):
    r = subprocess.run([binary, *map(str, args)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return r


def load_json(p):
    return json.loads(Path(p).read_text())
