#!/usr/bin/env python3
"""Writes the PolyData fixtures of tests/data/surfaces/ with VTK's own writer (vtk 9.7):

    $VENV/bin/python tools/vtp_fixtures.py tests/data/surfaces

sphere.vtp: vtkSphereSource (radius 0.5, theta 8, phi 6: 64 triangles, point normals),
appended raw zlib-compressed (VTK's default). sphere_strips.vtp: the same triangles made into
triangle strips by vtkStripper, inline binary, no compressor. sphere_ascii.vtp: the same as
sphere.vtp in ascii. Prints the triangle count (64) the tests expect.
"""
import os
import sys

import vtk

out = sys.argv[1]
src = vtk.vtkSphereSource()
src.SetRadius(0.5)
src.SetThetaResolution(8)
src.SetPhiResolution(6)
src.Update()
print("triangles:", src.GetOutput().GetNumberOfPolys())


def write(data, name, mode, compress):
    w = vtk.vtkXMLPolyDataWriter()
    w.SetFileName(os.path.join(out, name))
    w.SetInputData(data)
    {"appended": w.SetDataModeToAppended, "binary": w.SetDataModeToBinary, "ascii": w.SetDataModeToAscii}[mode]()
    if not compress:
        w.SetCompressorTypeToNone()
    w.Write()


write(src.GetOutput(), "sphere.vtp", "appended", True)
write(src.GetOutput(), "sphere_ascii.vtp", "ascii", False)
st = vtk.vtkStripper()
st.SetInputData(src.GetOutput())
st.Update()
print("strips:", st.GetOutput().GetNumberOfStrips(), "polys left:", st.GetOutput().GetNumberOfPolys())
write(st.GetOutput(), "sphere_strips.vtp", "binary", False)
