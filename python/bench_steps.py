"""Per-step cost on a big mesh: python python/bench_steps.py MESH.vtu (needs pyvista).

Render alone, set_field alone, set_field + render, and rebuilding the Mesh + render, at
512 x 512, median of 5 (the numbers of README.md 'Per-step cost')."""
import statistics, sys, time
import numpy as np
import pyvista as pv
import tetcast

path = sys.argv[1]
grid = pv.read(path)
points = np.asarray(grid.points, dtype=np.float64)
tets = np.asarray(grid.cell_connectivity).reshape(-1, 4)
print(f"{len(points)} points, {len(tets)} tets")
x = points[:, 0]
def field(step):
    return np.sin(4 * x + 0.3 * step) * np.exp(-0.05 * step)

t0 = time.perf_counter()
m = tetcast.Mesh(points, tets)
m.add_point_field("u", field(0))
print(f"first build {time.perf_counter() - t0:.3f} s")
scene = m.default_scene(field="u", size=(512, 512))
scene["transfer_function"]["range"] = [-1, 1]
m.render(scene)  # warm: BVH, etc.

def med(fn, n=5):
    ts = []
    for i in range(n):
        t = time.perf_counter(); fn(i); ts.append(time.perf_counter() - t)
    return statistics.median(ts), ts

vals = [field(i + 1) for i in range(5)]
r_render, _ = med(lambda i: m.render(scene))
def step_set(i):
    m.set_field("u", vals[i]); m.render(scene)
r_set, _ = med(step_set)
def only_set(i):
    m.set_field("u", vals[i])
r_only_set, _ = med(only_set)
def rebuild(i):
    mm = tetcast.Mesh(points, tets); mm.add_point_field("u", vals[i]); mm.render(scene)
r_rebuild, _ = med(rebuild)
print(f"render alone       {r_render*1000:8.1f} ms")
print(f"set_field alone    {r_only_set*1000:8.1f} ms")
print(f"set_field + render {r_set*1000:8.1f} ms")
print(f"rebuild + render   {r_rebuild*1000:8.1f} ms")
