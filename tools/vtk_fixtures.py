"""Writes the compressed VTK XML fixtures of tests/data/vtu/ with VTK's own writers (and meshio).

Run from the repository root with VTK 9.x and meshio installed:

    python tools/vtk_fixtures.py

Every file holds the same data, so the tests can check that each compressor and encoding
decodes to exactly what the uncompressed ASCII file holds:

- mixed_*.vtu: a 3 x 2 x 2 block of unit cubes: 4 hexahedra, 4 of the cubes split into 2
  wedges each, 4 into 5 tetrahedra (32 cells; meshio groups them by type), point field `lin` = x + 2y + 3z (linear, so
  any valid split into tetrahedra renders the same), point field `vel` (3 components) and
  cell field `cid` (0..31, Int32). Block size 256 bytes, so arrays span several blocks.
- wavelet_*.vti: vtkRTAnalyticSource, extent 0..5 x 0..4 x 0..3, point field RTData.
"""
import os
import sys

import numpy as np
import vtk
from vtk.util.numpy_support import numpy_to_vtk

OUT = os.path.join("tests", "data", "vtu")


def mixed_grid():
    nx, ny, nz = 3, 2, 2
    pid = lambda i, j, k: i + (nx + 1) * (j + (ny + 1) * k)
    pts = np.array(
        [[i, j, k] for k in range(nz + 1) for j in range(ny + 1) for i in range(nx + 1)],
        dtype=np.float64,
    )
    ug = vtk.vtkUnstructuredGrid()
    p = vtk.vtkPoints()
    p.SetData(numpy_to_vtk(pts, deep=True))
    ug.SetPoints(p)
    cube = 0
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                c = [pid(i, j, k), pid(i + 1, j, k), pid(i + 1, j + 1, k), pid(i, j + 1, k),
                     pid(i, j, k + 1), pid(i + 1, j, k + 1), pid(i + 1, j + 1, k + 1),
                     pid(i, j + 1, k + 1)]
                kind = cube % 3
                if kind == 0:
                    ug.InsertNextCell(vtk.VTK_HEXAHEDRON, 8, c)
                elif kind == 1:
                    ug.InsertNextCell(vtk.VTK_WEDGE, 6, [c[0], c[1], c[3], c[4], c[5], c[7]])
                    ug.InsertNextCell(vtk.VTK_WEDGE, 6, [c[1], c[2], c[3], c[5], c[6], c[7]])
                else:
                    for t in ([0, 1, 3, 4], [1, 2, 3, 6], [1, 4, 5, 6], [3, 4, 6, 7], [1, 3, 4, 6]):
                        ug.InsertNextCell(vtk.VTK_TETRA, 4, [c[t[0]], c[t[1]], c[t[2]], c[t[3]]])
                cube += 1
    lin = numpy_to_vtk(pts[:, 0] + 2 * pts[:, 1] + 3 * pts[:, 2], deep=True)
    lin.SetName("lin")
    ug.GetPointData().AddArray(lin)
    vel = numpy_to_vtk(np.sin(pts * [1.0, 2.0, 3.0]), deep=True)
    vel.SetName("vel")
    ug.GetPointData().AddArray(vel)
    cid = numpy_to_vtk(np.arange(ug.GetNumberOfCells(), dtype=np.int32), deep=True)
    cid.SetName("cid")
    ug.GetCellData().AddArray(cid)
    return ug


def write(writer, data, name, compressor, mode):
    writer.SetInputData(data)
    writer.SetFileName(os.path.join(OUT, name))
    if compressor is None:
        writer.SetCompressorTypeToNone()
    else:
        getattr(writer, "SetCompressorTypeTo" + compressor)()
        writer.SetBlockSize(256)
    getattr(writer, "SetDataModeTo" + mode)()
    if mode == "Appended":
        writer.EncodeAppendedDataOff()
    assert writer.Write() == 1, name


def main():
    os.makedirs(OUT, exist_ok=True)
    ug = mixed_grid()
    for name, comp, mode in [
        ("mixed_ascii.vtu", None, "Ascii"),
        ("mixed_lz4.vtu", "LZ4", "Appended"),
        ("mixed_lz4_binary.vtu", "LZ4", "Binary"),
        ("mixed_lzma.vtu", "LZMA", "Appended"),
        ("mixed_lzma_binary.vtu", "LZMA", "Binary"),
    ]:
        write(vtk.vtkXMLUnstructuredGridWriter(), ug, name, comp, mode)
    try:
        import meshio
    except ImportError:
        sys.exit("meshio is needed for mixed_lzma_meshio.vtu")
    m = meshio.read(os.path.join(OUT, "mixed_ascii.vtu"))
    meshio.write(os.path.join(OUT, "mixed_lzma_meshio.vtu"), m, binary=True, compression="lzma")

    src = vtk.vtkRTAnalyticSource()
    src.SetWholeExtent(0, 5, 0, 4, 0, 3)
    src.Update()
    img = src.GetOutput()
    for name, comp, mode in [
        ("wavelet_ascii.vti", None, "Ascii"),
        ("wavelet_lz4.vti", "LZ4", "Appended"),
        ("wavelet_lzma.vti", "LZMA", "Binary"),
    ]:
        write(vtk.vtkXMLImageDataWriter(), img, name, comp, mode)


if __name__ == "__main__":
    main()
