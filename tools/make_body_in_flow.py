#!/usr/bin/env python3
"""Writes meshes/body_in_flow.{vtu,obj,scene.json}: a sphere in the hole of a channel mesh
with the potential flow around it (the README's surfaces picture).

    /path/to/venv/bin/python tools/make_body_in_flow.py [OUTDIR]   # default: meshes/

Mesh: Gmsh (OpenCASCADE) box [-2.5, 2.5] x [-1.5, 1.5] x [-1.2, 1.2] minus the ball of radius
R = 0.5 at the origin, tetrahedra of size 0.07 at the ball rising to 0.4 at 1.6 from it.
Fields (points): `speed` = |v| and `cp` = 1 - |v|^2 of the potential flow past a sphere with
unit free stream along +x, v = (1 + R^3 / (2 r^3)) x_hat - 3 R^3 x / (2 r^5) r_vec
(|v| = 1.5 at the equator, 0 at the stagnation points). The OBJ is a UV sphere of radius R
(48 x 24 quads split into triangles, poles fanned) with unit vertex normals: it fills the
hole, its finer faces crossing the mesh's coarser boundary faces.
"""
import json
import math
import os
import sys

import gmsh
import meshio
import numpy as np

R = 0.5
out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "meshes")

gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.model.add("body_in_flow")
occ = gmsh.model.occ
box = occ.addBox(-2.5, -1.5, -1.2, 5.0, 3.0, 2.4)
ball = occ.addSphere(0, 0, 0, R)
occ.cut([(3, box)], [(3, ball)])
occ.synchronize()
ball_faces = [s[1] for s in gmsh.model.getBoundary(gmsh.model.getEntities(3), oriented=False)
              if abs(gmsh.model.occ.getMass(2, s[1]) - 4 * math.pi * R * R) < 1e-3]
dist = gmsh.model.mesh.field.add("Distance")
gmsh.model.mesh.field.setNumbers(dist, "SurfacesList", ball_faces)
thr = gmsh.model.mesh.field.add("Threshold")
gmsh.model.mesh.field.setNumber(thr, "InField", dist)
gmsh.model.mesh.field.setNumber(thr, "SizeMin", 0.07)
gmsh.model.mesh.field.setNumber(thr, "SizeMax", 0.4)
gmsh.model.mesh.field.setNumber(thr, "DistMin", 0.0)
gmsh.model.mesh.field.setNumber(thr, "DistMax", 1.6)
gmsh.model.mesh.field.setAsBackgroundMesh(thr)
gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
gmsh.option.setNumber("Mesh.RandomSeed", 1)
gmsh.option.setNumber("General.NumThreads", 1)
gmsh.model.mesh.generate(3)
tags, coords, _ = gmsh.model.mesh.getNodes()
xyz = np.asarray(coords).reshape(-1, 3)
index = {int(t): i for i, t in enumerate(tags)}
etypes, _, enodes = gmsh.model.mesh.getElements(3)
tets = np.array([index[int(n)] for n in enodes[list(etypes).index(4)]], dtype=np.int64).reshape(-1, 4)
gmsh.finalize()

# Only the points the tets use, oriented det > 0.
used = np.unique(tets)
remap = -np.ones(len(xyz), dtype=np.int64)
remap[used] = np.arange(len(used))
xyz = xyz[used]
tets = remap[tets]
d = np.einsum("ij,ij->i", xyz[tets[:, 1]] - xyz[tets[:, 0]],
              np.cross(xyz[tets[:, 2]] - xyz[tets[:, 0]], xyz[tets[:, 3]] - xyz[tets[:, 0]]))
tets[d < 0] = tets[d < 0][:, [0, 1, 3, 2]]

r = np.linalg.norm(xyz, axis=1)
x = xyz[:, 0]
v = (1 + R**3 / (2 * r**3))[:, None] * np.array([1.0, 0, 0]) - (3 * R**3 * x / (2 * r**5))[:, None] * xyz
speed = np.linalg.norm(v, axis=1)
m = meshio.Mesh(xyz, [("tetra", tets)], point_data={"speed": speed, "cp": 1 - speed**2})
meshio.write(os.path.join(out, "body_in_flow.vtu"), m, binary=True, compression="zlib")

# The UV sphere.
nu, nv = 48, 24
lines = ["# UV sphere, radius 0.5 (tools/make_body_in_flow.py)", "o sphere"]
verts = [(0.0, 0.0, R)]
for j in range(1, nv):
    th = math.pi * j / nv
    for i in range(nu):
        ph = 2 * math.pi * i / nu
        verts.append((R * math.sin(th) * math.cos(ph), R * math.sin(th) * math.sin(ph), R * math.cos(th)))
verts.append((0.0, 0.0, -R))
for p in verts:
    lines.append("v %.6f %.6f %.6f" % p)
for p in verts:
    lines.append("vn %.6f %.6f %.6f" % tuple(c / R for c in p))
ring = lambda j, i: 2 + (j - 1) * nu + (i % nu)  # 1-based id of ring j (1..nv-1), column i
faces = []
for i in range(nu):
    faces.append((1, ring(1, i), ring(1, i + 1)))
    faces.append((len(verts), ring(nv - 1, i + 1), ring(nv - 1, i)))
for j in range(1, nv - 1):
    for i in range(nu):
        a, b, c, e = ring(j, i), ring(j, i + 1), ring(j + 1, i + 1), ring(j + 1, i)
        faces += [(a, e, c), (a, c, b)]
for f in faces:
    lines.append("f %d//%d %d//%d %d//%d" % (f[0], f[0], f[1], f[1], f[2], f[2]))
with open(os.path.join(out, "body_in_flow.obj"), "w") as fh:
    fh.write("\n".join(lines) + "\n")

scene = {
    "image": {"width": 640, "height": 400},
    "camera": {"projection": "perspective", "eye": [3.2, -4.4, 2.6], "target": [0.1, 0, -0.1],
               "up": [0, 0, 1], "fov_y_deg": 19},
    "field": "speed",
    "transfer_function": {
        "color": [[0.0, 0.05, 0.25, 0.9], [0.6, 0.2, 0.6, 1.0], [1.0, 0.9, 0.9, 0.9],
                  [1.25, 1.0, 0.7, 0.2], [1.5, 0.9, 0.1, 0.05]],
        "opacity": [[0.0, 0.9], [0.7, 0.35], [0.93, 0.0], [1.07, 0.0], [1.3, 0.4], [1.5, 0.9]],
        "unit_distance": 0.25,
    },
    "mode": "dvr",
    "background": [0.08, 0.08, 0.1, 1],
    "surfaces": [{"path": "body_in_flow.obj", "color": [0.75, 0.75, 0.78], "lighting": "shaded"}],
}
with open(os.path.join(out, "body_in_flow.scene.json"), "w") as fh:
    json.dump(scene, fh, indent=1)
    fh.write("\n")
print(f"{len(tets)} tets, {len(xyz)} points, {len(faces)} triangles")
