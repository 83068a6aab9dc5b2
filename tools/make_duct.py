#!/usr/bin/env python3
"""Writes meshes/duct.vtu: flow through a straight rectangular duct past a square obstacle,
a free-stream-dominated field for judging default transfer functions (docs/draft-tf.md).

    python3 tools/make_duct.py [OUTDIR]   # default: meshes/ ; standard library only

Mesh: the box [-2, 4] x [-0.75, 0.75] x [-0.5, 0.5] as 48 x 12 x 8 cubes of side 0.125, minus
the cubes of the obstacle [-0.25, 0.25] x [-0.25, 0.25] x [-0.5, 0.5] (a square cylinder from
floor to ceiling, so the mesh has a through hole), each cube split into the 6 Kuhn tets
around its diagonal (conforming), every tet oriented det[p1-p0, p2-p0, p3-p0] > 0.

Point field `speed`: an analytic model of the flow, not a solution of the flow equations,
with free stream speed 1 filling most of the duct:
  speed = bl(dy) * bl(dz) * (1 + accel - wake - front)
  bl(d)  = tanh(d / 0.06), d the distance to the nearest wall of that pair (boundary layers);
  accel  = 0.35 exp(-x^2 / 0.09) * (1 - exp(-(|y| - 0.25)^2 / 0.02)) for |y| > 0.25 (the flow
           speeds up beside the obstacle), 0 elsewhere;
  wake   = 0.85 (s0 / s) exp(-y^2 / (2 s^2)) for x > 0.25, s = 0.12 + 0.08 (x - 0.25),
           s0 = 0.12 (a velocity deficit behind the obstacle that widens and recovers);
  front  = 0.9 exp(-(-0.25 - x) / 0.15) exp(-y^2 / 0.03) for x < -0.25 (the stagnation region);
clamped to >= 0. VTU: binary, zlib, header UInt32, points Float64, connectivity / offsets
Int64, types UInt8, field Float64. Deterministic (byte-identical reruns).
"""
import base64
import math
import os
import struct
import sys
import zlib

H = 0.125
NX, NY, NZ = 48, 12, 8
X0, Y0, Z0 = -2.0, -0.75, -0.5
OBST = (-0.25, 0.25, -0.25, 0.25)

out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "meshes")


def pid(i, j, k):
    return (k * (NY + 1) + j) * (NX + 1) + i


points = []
for k in range(NZ + 1):
    for j in range(NY + 1):
        for i in range(NX + 1):
            points.append((X0 + i * H, Y0 + j * H, Z0 + k * H))

# The 6 Kuhn tets of the unit cube: paths from corner 000 to 111 through the permutations.
PERMS = [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]


def det(a, b, c, d):
    u = [b[n] - a[n] for n in range(3)]
    v = [c[n] - a[n] for n in range(3)]
    w = [d[n] - a[n] for n in range(3)]
    return (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
            + u[2] * (v[0] * w[1] - v[1] * w[0]))


tets = []
for k in range(NZ):
    for j in range(NY):
        for i in range(NX):
            cx, cy = X0 + (i + 0.5) * H, Y0 + (j + 0.5) * H
            if OBST[0] < cx < OBST[1] and OBST[2] < cy < OBST[3]:
                continue
            for p in PERMS:
                c = [0, 0, 0]
                vs = [pid(i, j, k)]
                for axis in p:
                    c[axis] += 1
                    vs.append(pid(i + c[0], j + c[1], k + c[2]))
                if det(*[points[v] for v in vs]) < 0:
                    vs[2], vs[3] = vs[3], vs[2]
                tets.append(vs)

used = sorted({v for t in tets for v in t})
remap = {v: n for n, v in enumerate(used)}
points = [points[v] for v in used]
tets = [[remap[v] for v in t] for t in tets]


def bl(d):
    return math.tanh(max(d, 0.0) / 0.06)


def speed(x, y, z):
    dy = 0.75 - abs(y)
    dz = 0.5 - abs(z)
    accel = 0.0
    if abs(y) > 0.25:
        accel = 0.35 * math.exp(-x * x / 0.09) * (1.0 - math.exp(-((abs(y) - 0.25) ** 2) / 0.02))
    wake = 0.0
    if x > 0.25:
        s = 0.12 + 0.08 * (x - 0.25)
        wake = 0.85 * (0.12 / s) * math.exp(-y * y / (2 * s * s))
    front = 0.0
    if x < -0.25:
        front = 0.9 * math.exp(-(-0.25 - x) / 0.15) * math.exp(-y * y / 0.03)
    return max(0.0, bl(dy) * bl(dz) * (1.0 + accel - wake - front))


sp = [speed(*p) for p in points]


def data_array(kind, name, fmt, values, ncomp=1):
    raw = struct.pack("<%d%s" % (len(values), fmt), *values)
    comp = zlib.compress(raw, 9)
    header = struct.pack("<4I", 1, len(raw), len(raw), len(comp))
    text = base64.b64encode(header).decode() + base64.b64encode(comp).decode()
    nc = f' NumberOfComponents="{ncomp}"' if ncomp > 1 else ""
    return (f'        <DataArray type="{kind}" Name="{name}"{nc} format="binary">\n'
            f"          {text}\n        </DataArray>\n")


flat_pts = [c for p in points for c in p]
conn = [v for t in tets for v in t]
offs = [4 * (n + 1) for n in range(len(tets))]
types = [10] * len(tets)
xml = ('<?xml version="1.0"?>\n'
       '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
       'header_type="UInt32" compressor="vtkZLibDataCompressor">\n'
       "  <UnstructuredGrid>\n"
       f'    <Piece NumberOfPoints="{len(points)}" NumberOfCells="{len(tets)}">\n'
       "      <Points>\n" + data_array("Float64", "Points", "d", flat_pts, 3) + "      </Points>\n"
       "      <Cells>\n"
       + data_array("Int64", "connectivity", "q", conn)
       + data_array("Int64", "offsets", "q", offs)
       + data_array("UInt8", "types", "B", types)
       + "      </Cells>\n"
       '      <PointData Scalars="speed">\n'
       + data_array("Float64", "speed", "d", sp)
       + "      </PointData>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n")
path = os.path.join(out, "duct.vtu")
with open(path, "w") as fh:
    fh.write(xml)
print(f"{path}: {len(tets)} tets, {len(points)} points, speed in [{min(sp):.4f}, {max(sp):.4f}],"
      f" {os.path.getsize(path)} bytes")
