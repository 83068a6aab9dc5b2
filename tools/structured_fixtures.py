"""Writes the fixtures of tests/data/structured/ and tests/data/active/ with VTK's own writers
(and PyVista's save()).

Run from the repository root with vtk 9.x, numpy and pyvista installed (tools/requirements.txt):

    python tools/structured_fixtures.py

tests/data/structured/: one 3 x 2 x 2 grid of hexahedra on the non-uniform coordinates
x = 0 1 2.5 3, y = 0 0.5 2, z = 0 1 1.5, with point fields `lin` = x + 2y + 3z, `temp`
(active scalars, not the first array), `vel` (3 components) and cell field `cid` (Int32,
0..11), written as
- grid_ascii.vts (StructuredGrid, ascii), grid_zlib.vts (raw appended, zlib),
- grid_lz4.vtr (RectilinearGrid, inline base64, LZ4),
- grid_hex.vtu (the same as an UnstructuredGrid of VTK_HEXAHEDRON, through vtkAppendFilter),
- grid.vtm (vtkXMLMultiBlockDataWriter): block 0 the cells i = 0..2 as a .vts (Extent
  0 2 0 2 0 2), block 1 a nested block holding the cells i = 2..3 as a .vtr (Extent 2 3 0 2
  0 2), block 2 the grid's outer surface as a .vtp (a surface block: skipped). Its pieces
  lie in grid/.
- image.vti / image.vts / image.vtm: a 3 x 2 x 2 ImageData (origin 1 2 3, spacing 0.5 1 2),
  point field `lin`, as ImageData, as the StructuredGrid of the same points
  (vtkImageDataToPointSet) and as a multi-block of the .vti.
tests/data/active/: the active-scalars cases
- point_second.vtu: point arrays lin, temp (active); cell array cid (active too: the point
  declaration wins),
- cell_only.vtu: point array lin (no active scalars), cell arrays cid, rank (rank active),
- legacy_point.vtk (vtkUnstructuredGridWriter, active point scalars temp: SCALARS temp, the
  others as FIELD arrays), legacy_cell.vtk (active cell scalars rank only),
- pyvista.vtu, pyvista.vts: PyVista's save() of meshes whose active scalars are the second
  point array `temp`.
"""
import os

import numpy as np
import pyvista as pv
import vtk
from vtk.util.numpy_support import numpy_to_vtk

S = os.path.join("tests", "data", "structured")
A = os.path.join("tests", "data", "active")
X = np.array([0.0, 1.0, 2.5, 3.0])
Y = np.array([0.0, 0.5, 2.0])
Z = np.array([0.0, 1.0, 1.5])


def arr(values, name, comps=1):
    a = numpy_to_vtk(np.ascontiguousarray(values), deep=True)
    a.SetName(name)
    if comps > 1:
        a.SetNumberOfComponents(comps)
    return a


def fields(ds, pts, ncells):
    lin = pts[:, 0] + 2 * pts[:, 1] + 3 * pts[:, 2]
    temp = np.sin(pts[:, 0]) + pts[:, 1] * pts[:, 2]
    vel = np.cos(pts * [1.0, 2.0, 3.0])
    pd = ds.GetPointData()
    pd.AddArray(arr(lin, "lin"))
    pd.AddArray(arr(temp, "temp"))
    pd.AddArray(arr(vel, "vel"))
    pd.SetActiveScalars("temp")
    cd = ds.GetCellData()
    cd.AddArray(arr(np.arange(ncells, dtype=np.int32), "cid"))
    cd.SetActiveScalars("cid")


def points_of(xs, ys, zs):
    return np.array([[x, y, z] for z in zs for y in ys for x in xs], dtype=np.float64)


def structured():
    sg = vtk.vtkStructuredGrid()
    sg.SetDimensions(len(X), len(Y), len(Z))
    p = vtk.vtkPoints()
    pts = points_of(X, Y, Z)
    p.SetData(numpy_to_vtk(pts, deep=True))
    sg.SetPoints(p)
    fields(sg, pts, sg.GetNumberOfCells())
    return sg


def rectilinear():
    rg = vtk.vtkRectilinearGrid()
    rg.SetDimensions(len(X), len(Y), len(Z))
    rg.SetXCoordinates(numpy_to_vtk(X, deep=True))
    rg.SetYCoordinates(numpy_to_vtk(Y, deep=True))
    rg.SetZCoordinates(numpy_to_vtk(Z, deep=True))
    fields(rg, points_of(X, Y, Z), rg.GetNumberOfCells())
    return rg


def write(writer, data, path, mode="ascii", compressor=None, encode=True):
    writer.SetInputData(data)
    writer.SetFileName(path)
    if mode == "ascii":
        writer.SetDataModeToAscii()
    elif mode == "binary":
        writer.SetDataModeToBinary()
    else:
        writer.SetDataModeToAppended()
        writer.SetEncodeAppendedData(1 if encode else 0)
    if compressor == "zlib":
        writer.SetCompressorTypeToZLib()
    elif compressor == "lz4":
        writer.SetCompressorTypeToLZ4()
    else:
        writer.SetCompressorTypeToNone()
    assert writer.Write() == 1, path


def main():
    os.makedirs(S, exist_ok=True)
    os.makedirs(A, exist_ok=True)
    sg = structured()
    rg = rectilinear()
    write(vtk.vtkXMLStructuredGridWriter(), sg, os.path.join(S, "grid_ascii.vts"))
    write(vtk.vtkXMLStructuredGridWriter(), sg, os.path.join(S, "grid_zlib.vts"),
          "appended", "zlib", encode=False)
    write(vtk.vtkXMLRectilinearGridWriter(), rg, os.path.join(S, "grid_lz4.vtr"), "binary", "lz4")
    app = vtk.vtkAppendFilter()
    app.AddInputData(sg)
    app.Update()
    ug = app.GetOutput()
    assert all(ug.GetCellType(c) == vtk.VTK_HEXAHEDRON for c in range(ug.GetNumberOfCells()))
    write(vtk.vtkXMLUnstructuredGridWriter(), ug, os.path.join(S, "grid_hex.vtu"))

    # The multi-block: two halves sharing the face i = 2, and a surface.
    left = vtk.vtkExtractGrid()
    left.SetInputData(sg)
    left.SetVOI(0, 2, 0, 2, 0, 2)
    left.Update()
    right = vtk.vtkExtractRectilinearGrid()
    right.SetInputData(rg)
    right.SetVOI(2, 3, 0, 2, 0, 2)
    right.Update()
    surf = vtk.vtkGeometryFilter()
    surf.SetInputData(sg)
    surf.Update()
    mb = vtk.vtkMultiBlockDataSet()
    mb.SetBlock(0, left.GetOutput())
    inner = vtk.vtkMultiBlockDataSet()
    inner.SetBlock(0, right.GetOutput())
    mb.SetBlock(1, inner)
    mb.SetBlock(2, surf.GetOutput())
    w = vtk.vtkXMLMultiBlockDataWriter()
    w.SetInputData(mb)
    w.SetFileName(os.path.join(S, "grid.vtm"))
    w.SetDataModeToAscii()
    assert w.Write() == 1

    # ImageData, as itself, as a StructuredGrid and inside a multi-block.
    img = vtk.vtkImageData()
    img.SetDimensions(4, 3, 3)
    img.SetOrigin(1.0, 2.0, 3.0)
    img.SetSpacing(0.5, 1.0, 2.0)
    ipts = np.array([img.GetPoint(i) for i in range(img.GetNumberOfPoints())])
    img.GetPointData().AddArray(arr(ipts[:, 0] + 2 * ipts[:, 1] + 3 * ipts[:, 2], "lin"))
    write(vtk.vtkXMLImageDataWriter(), img, os.path.join(S, "image.vti"))
    conv = vtk.vtkImageDataToPointSet()
    conv.SetInputData(img)
    conv.Update()
    write(vtk.vtkXMLStructuredGridWriter(), conv.GetOutput(), os.path.join(S, "image.vts"))
    mb = vtk.vtkMultiBlockDataSet()
    mb.SetBlock(0, img)
    w = vtk.vtkXMLMultiBlockDataWriter()
    w.SetInputData(mb)
    w.SetFileName(os.path.join(S, "image.vtm"))
    w.SetDataModeToAscii()
    assert w.Write() == 1

    # Active scalars.
    ug2 = vtk.vtkUnstructuredGrid()
    ug2.DeepCopy(ug)
    write(vtk.vtkXMLUnstructuredGridWriter(), ug2, os.path.join(A, "point_second.vtu"))
    ug3 = vtk.vtkUnstructuredGrid()
    ug3.DeepCopy(ug)
    ug3.GetPointData().Initialize()
    pts = np.array([ug3.GetPoint(i) for i in range(ug3.GetNumberOfPoints())])
    ug3.GetPointData().AddArray(arr(pts[:, 0], "lin"))
    ug3.GetCellData().AddArray(arr(np.arange(12, dtype=np.float64) * 0.5, "rank"))
    ug3.GetCellData().SetActiveScalars("rank")
    write(vtk.vtkXMLUnstructuredGridWriter(), ug3, os.path.join(A, "cell_only.vtu"))
    for name, data in [("legacy_point.vtk", ug2), ("legacy_cell.vtk", ug3)]:
        lw = vtk.vtkUnstructuredGridWriter()
        lw.SetInputData(data)
        lw.SetFileName(os.path.join(A, name))
        lw.SetFileTypeToASCII()
        assert lw.Write() == 1

    pm = pv.UnstructuredGrid(ug)
    pm = pm.copy()
    pm.clear_data()
    p = pm.points
    pm.point_data["lin"] = p[:, 0] + 2 * p[:, 1] + 3 * p[:, 2]
    pm.point_data["temp"] = np.sin(p[:, 0])
    pm.set_active_scalars("temp")
    pm.save(os.path.join(A, "pyvista.vtu"), binary=False)
    xx, yy, zz = np.meshgrid(X, Y, Z, indexing="ij")
    ps = pv.StructuredGrid(xx, yy, zz)
    q = ps.points
    ps.point_data["lin"] = q[:, 0] + 2 * q[:, 1] + 3 * q[:, 2]
    ps.point_data["temp"] = np.sin(q[:, 0])
    ps.set_active_scalars("temp")
    ps.save(os.path.join(A, "pyvista.vts"), binary=True)


if __name__ == "__main__":
    main()
