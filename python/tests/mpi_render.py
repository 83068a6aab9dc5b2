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
def fail(message):
    # The other ranks wait in the next collective: end the whole job, not only rank 0.
    print(message, flush=True)
    comm.Abort(1)


for mode, outputs in (("dvr", ["rgba", "depth"]), ("mip", ["rgba", "values"])):
    scene = scene_for("f", size=40)
    scene["early_termination"] = 1.0
    scene["mode"] = mode
    # render_distributed takes its scene as given (unit_distance 1 when absent); Mesh.render
    # layers a partial scene over the automatic one (diag / 4): give it, so both agree.
    scene["transfer_function"]["unit_distance"] = 1.0
    got = tetcast.render_distributed(comm, mine, scene, outputs)
    if rank == 0:
        whole = tetcast.Mesh(points, tets)
        whole.add_point_field("f", field(points))
        ref = whole.render(scene, outputs=outputs)
        if not ref["rgba"][..., 3].max() > 0.05:
            fail("empty reference")
        for o in outputs:
            a, b = ref[o], got[o]
            if not np.array_equal(np.isnan(a), np.isnan(b)):
                fail(f"{mode} {o}: the NaN pixels differ")
            worst = max(worst, float(np.nanmax(np.abs(a - b))))
    else:
        assert got is None
if rank == 0:
    print(f"max difference {worst:.3e} on {size} ranks")
    sys.exit(0 if worst <= 1e-5 else 1)
