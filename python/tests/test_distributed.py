"""tetcast.render_distributed: a mesh cut into pieces a ray crosses in interleaved order,
rendered by ranks that are threads with a communicator object (the protocol an mpi4py
communicator is wrapped in), equals the single-process render; a rank without cells; an
error on one rank is an error on all."""

import threading

import numpy as np
import pytest

import tetcast
from conftest import cube_tets, scene_for


class _Hub:
    """Mailboxes and a barrier shared by the thread ranks."""

    def __init__(self, n):
        self.n = n
        self.barrier = threading.Barrier(n, timeout=60)
        self.mail = [[None] * n for _ in range(n)]


class ThreadComm:
    """One rank's collectives over the hub (alltoall, gather, allreduce_max/sum)."""

    def __init__(self, hub, rank):
        self.hub, self.rank, self.size = hub, rank, hub.n

    def _post(self, parts):
        for to, p in enumerate(parts):
            self.hub.mail[to][self.rank] = p
        self.hub.barrier.wait()
        got = list(self.hub.mail[self.rank])
        self.hub.barrier.wait()
        return got

    def alltoall(self, parts):
        return self._post(list(parts))

    def gather(self, a):
        parts = [None] * self.size
        parts[0] = np.asarray(a)
        got = self._post(parts)
        return got if self.rank == 0 else None

    def allreduce_max(self, a):
        return np.max(np.stack(self._post([np.asarray(a)] * self.size)), axis=0)

    def allreduce_sum(self, a):
        return np.sum(np.stack(self._post([np.asarray(a)] * self.size)), axis=0)


def field(p):
    return 0.5 + 0.4 * np.sin(3 * p[:, 0]) * np.cos(2 * p[:, 1] + 0.5) + 0.1 * p[:, 2]


def pieces(points, tets, owners, parts):
    out = []
    for r in range(parts):
        sel = tets[owners == r]
        if len(sel) == 0:
            out.append(None)
            continue
        used, local = np.unique(sel, return_inverse=True)
        m = tetcast.Mesh(points[used], local.reshape(-1, 4))
        m.add_point_field("f", field(points[used]))
        out.append(m)
    return out


def run_ranks(meshes, scene, outputs):
    hub = _Hub(len(meshes))
    results = [None] * len(meshes)

    def rank(r):
        try:
            results[r] = tetcast.render_distributed(ThreadComm(hub, r), meshes[r], scene, outputs)
        except Exception as e:  # noqa: BLE001 - reported per rank
            results[r] = e

    threads = [threading.Thread(target=rank, args=(r,)) for r in range(len(meshes))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    return results


def setup(parts, slabs, empty_rank=None):
    points, tets = cube_tets(n=6, jitter=0.2, seed=3)
    whole = tetcast.Mesh(points, tets)
    whole.add_point_field("f", field(points))
    x = points[tets].mean(axis=1)[:, 0]
    owners = (np.minimum((x * slabs).astype(int), slabs - 1) % parts).astype(int)
    if empty_rank is not None:
        owners[owners == empty_rank] = (empty_rank + 1) % parts
    return whole, pieces(points, tets, owners, parts)


@pytest.mark.parametrize("mode", ["dvr", "mip"])
def test_equals_the_single_process_render(mode):
    whole, meshes = setup(parts=3, slabs=7)
    # Every key given: render_distributed takes the scene as given, Mesh.render over the
    # automatic scene (whose unit_distance would otherwise differ from the default 1).
    scene = scene_for("f", size=40, unit_distance=1.0)
    scene["early_termination"] = 1.0
    scene["mode"] = mode
    outputs = ["rgba", "depth"] if mode == "dvr" else ["rgba", "values"]
    ref = whole.render(scene, outputs=outputs)
    got = run_ranks(meshes, scene, outputs)
    for r, g in enumerate(got):
        assert not isinstance(g, Exception), f"rank {r}: {g}"
    assert got[1] is None and got[2] is None
    assert ref["rgba"][..., 3].max() > 0.05, "empty reference image"
    for o in outputs:
        a, b = ref[o], got[0][o]
        assert np.array_equal(np.isnan(a), np.isnan(b)), o
        d = np.nanmax(np.abs(a - b)) if np.isfinite(a).any() else 0.0
        assert d <= 1e-5, f"{mode} {o}: {d:.2e}"


def test_a_rank_without_cells():
    whole, meshes = setup(parts=4, slabs=8, empty_rank=2)
    assert meshes[2] is None
    # Every key given: render_distributed takes the scene as given, Mesh.render over the
    # automatic scene (whose unit_distance would otherwise differ from the default 1).
    scene = scene_for("f", size=32, unit_distance=1.0)
    scene["early_termination"] = 1.0
    ref = whole.render(scene)
    got = run_ranks(meshes, scene, None)
    assert not any(isinstance(g, Exception) for g in got), got
    assert np.max(np.abs(ref - got[0])) <= 1e-5


def test_an_error_on_one_rank_is_an_error_on_all():
    whole, meshes = setup(parts=3, slabs=5)
    # Rank 1's piece lacks the scene's field.
    pts, tts = cube_tets(n=2)
    meshes[1] = tetcast.Mesh(pts, tts)
    meshes[1].add_point_field("other", np.zeros(len(pts)))
    scene = scene_for("f", size=16)
    got = run_ranks(meshes, scene, None)
    assert all(isinstance(g, ValueError) for g in got), got
    assert str(got[0]).startswith("rank 1: "), str(got[0])
    with pytest.raises(ValueError, match="needs a scene"):
        tetcast.render_distributed(ThreadComm(_Hub(1), 0), whole, None)
