#!/usr/bin/env python3
"""Checks the README's z-buffer conversion (ParaView/VTK window z in [0, 1] -> tetcast ray
distances for --depth-in) against tetcast itself.

    $VENV/bin/python tools/zbuffer_to_depth.py persp|parallel      # in a scratch folder
    tetcast render meshes/sphere_5k.vtu --scene s.json -o o.png --depth tc_t.npy   # (absolute path to the mesh)

VTK renders a sphere (vtkSphereSource r = 0.5, triangulated, multisampling off) off screen,
reads its z-buffer, converts it to ray distances with the README's formula and saves
vtk_t.npy; it also writes the same triangles as s.obj and a scene s.json with the same camera
and a transparent volume, so tetcast's --depth is the surface's distance. Compare vtk_t.npy
with tc_t.npy (2026-12-16, VTK 9.7.2 llvmpipe, 160x120: interior pixels agree to 5.8e-7
relative in perspective and 1.7e-7 in parallel projection; with VTK's default multisampling
the z-buffer is resolved from the samples and differs by up to 0.5 %).
"""
import numpy as np, vtk, json, sys
W, H = 160, 120
parallel = sys.argv[1] == "parallel"
eye = [3.2, -4.4, 2.6]; target = [0.1, 0, -0.1]; fov = 30.0; height = 1.6
ren = vtk.vtkRenderer(); win = vtk.vtkRenderWindow(); win.SetOffScreenRendering(1); win.AddRenderer(ren); win.SetSize(W, H); win.SetMultiSamples(0)
src = vtk.vtkSphereSource(); src.SetRadius(0.5); src.SetThetaResolution(48); src.SetPhiResolution(24)
tri = vtk.vtkTriangleFilter(); tri.SetInputConnection(src.GetOutputPort())
m = vtk.vtkPolyDataMapper(); m.SetInputConnection(tri.GetOutputPort()); a = vtk.vtkActor(); a.SetMapper(m); ren.AddActor(a)
cam = ren.GetActiveCamera(); cam.SetPosition(*eye); cam.SetFocalPoint(*target); cam.SetViewUp(0, 0, 1); cam.SetViewAngle(fov)
if parallel: cam.ParallelProjectionOn(); cam.SetParallelScale(height / 2)
cam.SetClippingRange(2.0, 9.0)
win.Render()
zf = vtk.vtkFloatArray(); win.GetZbufferData(0, 0, W - 1, H - 1, zf)
z = np.array([zf.GetValue(i) for i in range(W * H)], dtype=np.float64).reshape(H, W)[::-1]
n, f = cam.GetClippingRange()
if parallel:
    t = n + z * (f - n)
else:
    d = n * f / (f - z * (f - n))
    x = 2 * (np.arange(W) + 0.5) / W - 1; y = 1 - 2 * (np.arange(H) + 0.5) / H
    k = np.tan(np.radians(fov) / 2)
    t = d * np.sqrt(1 + (x[None, :] * k * W / H) ** 2 + (y[:, None] * k) ** 2)
t[z >= 1] = np.inf
np.save("vtk_t.npy", t.astype(np.float32))
# the same sphere as OBJ (VTK's own triangles) and a tetcast scene on a tiny mesh
tri.Update(); pd = tri.GetOutput()
with open("s.obj", "w") as fh:
    for i in range(pd.GetNumberOfPoints()): fh.write("v %r %r %r\n" % pd.GetPoint(i))
    for c in range(pd.GetNumberOfCells()):
        ids = pd.GetCell(c).GetPointIds(); fh.write("f %d %d %d\n" % tuple(ids.GetId(j) + 1 for j in range(3)))
camj = {"projection": "orthographic", "eye": eye, "target": target, "up": [0, 0, 1], "height": height} if parallel else {"projection": "perspective", "eye": eye, "target": target, "up": [0, 0, 1], "fov_y_deg": fov}
json.dump({"image": {"width": W, "height": H}, "camera": camj, "field": "f",
           "transfer_function": {"points": [[0, 0, 0, 0, 0], [1, 0, 0, 0, 0]]}, "surfaces": [{"path": "s.obj"}]}, open("s.json", "w"))
