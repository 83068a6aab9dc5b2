"""Run under mpirun by test_mpi4py.py: every rank builds the same jittered cube, keeps its
interleaved x-slabs, and calls tetcast.render_distributed with mpi4py's COMM_WORLD; rank 0
compares with the single-process render and prints the largest difference."""

import sys

import numpy as np
from mpi4py import MPI

import tetcast
from test_distributed import field, pieces, scene_for, cube_tets

comm = MPI.COMM_WORLD
rank, size = comm.Get_rank(), comm.Get_size()
points, tets = cube_tets(n=6, jitter=0.2, seed=3)
x = points[tets].mean(axis=1)[:, 0]
owners = (np.minimum((x * (2 * size + 1)).astype(int), 2 * size) % size).astype(int)
mine = pieces(points, tets, owners, size)[rank]
worst = 0.0
for mode, outputs in (("dvr", ["rgba", "depth"]), ("mip", ["rgba", "values"])):
    scene = scene_for("f", size=40)
    scene["early_termination"] = 1.0
    scene["mode"] = mode
    got = tetcast.render_distributed(comm, mine, scene, outputs)
    if rank == 0:
        whole = tetcast.Mesh(points, tets)
        whole.add_point_field("f", field(points))
        ref = whole.render(scene, outputs=outputs)
        assert ref["rgba"][..., 3].max() > 0.05, "empty reference"
        for o in outputs:
            a, b = ref[o], got[o]
            assert np.array_equal(np.isnan(a), np.isnan(b)), o
            worst = max(worst, float(np.nanmax(np.abs(a - b))))
    else:
        assert got is None
if rank == 0:
    print(f"max difference {worst:.3e} on {size} ranks")
    sys.exit(0 if worst <= 1e-5 else 1)
