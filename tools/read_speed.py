#!/usr/bin/env python3
"""Reading speed of tetcast's mesh readers against VTK's (and meshio's), every encoding.

Makes one mesh with `tetcast generate --tets N` and writes it again in every encoding:
.vtu ascii, binary (inline base64), appended raw, appended raw + zlib, appended base64,
appended raw + LZ4, appended raw + LZMA (vtkXMLUnstructuredGridWriter, UInt64 headers);
legacy .vtk ASCII and BINARY (vtkUnstructuredGridWriter); .msh 4.1 ASCII and binary
(meshio); Exodus II .exo (meshio, netCDF-3 64-bit offset, since tetcast reads netCDF-3 only).

Times (wall, median of --runs, warm page cache):
- tetcast: the `read_s` of `tetcast bench FILE --scene S --size 1x1 --frames 0 --no-reorder
  --json` (`tetcast::io::read_mesh` alone, a process per run);
- VTK: a fresh vtkXMLUnstructuredGridReader / vtkUnstructuredGridReader / vtkExodusIIReader,
  `Update()`, in this process;
- meshio: `meshio.read` for .msh and .exo (and for every file with --meshio-all).

Usage (from the repository root, with a Python that has vtk, meshio, netCDF4 and numpy):

    python tools/read_speed.py --workdir DIR [--tets 1600000] [--runs 5] [--slow-runs 3]
        [--only NAME ...] [--tetcast target/release/tetcast] [--json OUT.json] [--reuse]
"""

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import vtk

# name, file name, how to write, slow (fewer runs)
XML = {
    "vtu ascii": dict(mode="ascii", comp=None, slow=True),
    "vtu binary (base64)": dict(mode="binary", comp=None),
    "vtu appended raw": dict(mode="appended", encode=False, comp=None),
    "vtu appended raw+zlib": dict(mode="appended", encode=False, comp="zlib"),
    "vtu appended base64": dict(mode="appended", encode=True, comp=None),
    "vtu appended LZ4": dict(mode="appended", encode=False, comp="lz4"),
    "vtu appended LZMA": dict(mode="appended", encode=False, comp="lzma"),
}
LEGACY = {"vtk legacy ASCII": dict(binary=False, slow=True), "vtk legacy BINARY": dict(binary=True)}
MSH = {"msh 4.1 ASCII": dict(binary=False, slow=True), "msh 4.1 binary": dict(binary=True)}
EXO = {"exodus (netCDF-3)": dict()}


def fname(name):
    ext = {"vtu": ".vtu", "vtk": ".vtk", "msh": ".msh", "exodus": ".exo"}[name.split()[0]]
    stem = name.replace(" ", "_").replace("(", "").replace(")", "").replace("+", "_").replace("-", "")
    return stem + ext


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"failed ({p.returncode}): {' '.join(map(str, cmd))}\n{p.stderr}")
    return p.stdout


def read_xml(path):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def write_xml(ug, path, mode, comp, encode=False):
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(str(path))
    w.SetInputData(ug)
    w.SetHeaderTypeToUInt64()
    {"ascii": w.SetDataModeToAscii, "binary": w.SetDataModeToBinary,
     "appended": w.SetDataModeToAppended}[mode]()
    if mode == "appended":
        w.SetEncodeAppendedData(encode)
    {None: w.SetCompressorTypeToNone, "zlib": w.SetCompressorTypeToZLib,
     "lz4": w.SetCompressorTypeToLZ4, "lzma": w.SetCompressorTypeToLZMA}[comp]()
    if not w.Write():
        sys.exit(f"VTK could not write {path}")


def write_legacy(ug, path, binary):
    w = vtk.vtkUnstructuredGridWriter()
    w.SetFileName(str(path))
    w.SetInputData(ug)
    w.SetFileTypeToBinary() if binary else w.SetFileTypeToASCII()
    if not w.Write():
        sys.exit(f"VTK could not write {path}")


def to_meshio(ug):
    import meshio
    from vtk.util.numpy_support import vtk_to_numpy
    pts = vtk_to_numpy(ug.GetPoints().GetData()).astype(np.float64)
    conn = vtk_to_numpy(ug.GetCells().GetConnectivityArray()).reshape(-1, 4)
    pd = ug.GetPointData()
    point_data = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)).astype(np.float64)
                  for i in range(pd.GetNumberOfArrays())}
    return meshio.Mesh(pts, [("tetra", conn.astype(np.int64))], point_data=point_data)


def write_msh(m, path, binary):
    import meshio
    if not binary:
        # meshio 5.3.5 writes ASCII $NodeData values with repr(): under numpy 2 that is
        # "np.float64(0.5)"; Python floats (an object array) give "0.5".
        m = meshio.Mesh(m.points, m.cells, point_data={
            k: np.array(v.tolist(), dtype=object) for k, v in m.point_data.items()})
    meshio.write(str(path), m, file_format="gmsh", binary=binary)


def write_exo(m, path):
    """meshio's Exodus writer, but into netCDF-3 64-bit offset (meshio's default is netCDF-4,
    which tetcast refuses); a dimension of length 0 (meshio's `num_node_sets` without node
    sets) would be a second unlimited one there, so it is left out; the connectivity is int32."""
    import meshio
    import netCDF4
    orig = netCDF4.Dataset

    class Netcdf3(orig):
        def __init__(self, filename, mode="r", **kw):
            if mode == "w":
                kw.setdefault("format", "NETCDF3_64BIT_OFFSET")
            super().__init__(filename, mode, **kw)

        def createDimension(self, name, size=None):
            if size == 0:
                return None
            return super().createDimension(name, size)

    # netCDF-3 has no 64-bit integers: the connectivity goes as int32.
    m = meshio.Mesh(m.points, [(c.type, c.data.astype(np.int32)) for c in m.cells],
                    point_data=m.point_data)
    netCDF4.Dataset = Netcdf3
    try:
        meshio.write(str(path), m, file_format="exodus")
    finally:
        netCDF4.Dataset = orig


def vtk_read(name, path):
    kind = name.split()[0]
    if kind == "vtu":
        r = vtk.vtkXMLUnstructuredGridReader()
    elif kind == "vtk":
        r = vtk.vtkUnstructuredGridReader()
        r.ReadAllScalarsOn()
    elif kind == "exodus":
        r = vtk.vtkExodusIIReader()
    else:
        return None
    r.SetFileName(str(path))
    if kind == "exodus":
        r.UpdateInformation()
        r.SetAllArrayStatus(vtk.vtkExodusIIReader.NODAL, 1)
    t = time.perf_counter()
    r.Update()
    dt = time.perf_counter() - t
    out = r.GetOutput()
    if kind == "exodus":
        out = out.GetBlock(0).GetBlock(0)
    return dt, int(out.GetNumberOfCells())


def meshio_read(path):
    import meshio
    t = time.perf_counter()
    m = meshio.read(str(path))
    return time.perf_counter() - t, sum(len(c.data) for c in m.cells)


def tetcast_read(tetcast, path, scene):
    out = run([tetcast, "bench", str(path), "--scene", str(scene), "--size", "1x1", "--frames", "0",
               "--no-reorder", "--json"])
    d = json.loads(out)
    return d["read_s"], d["tets"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workdir", type=Path, required=True)
    ap.add_argument("--tets", type=int, default=1_600_000)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--slow-runs", type=int, default=3, help="runs for the ASCII files")
    ap.add_argument("--only", nargs="+", help="encodings to time (names as in the table)")
    ap.add_argument("--tetcast", default="target/release/tetcast")
    ap.add_argument("--no-vtk", action="store_true", help="time tetcast only")
    ap.add_argument("--meshio-all", action="store_true", help="meshio on every file, not only .msh/.exo")
    ap.add_argument("--reuse", action="store_true", help="keep files already in --workdir")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    wd = args.workdir
    wd.mkdir(parents=True, exist_ok=True)
    base = wd / "base.vtu"
    if not (args.reuse and base.exists()):
        run([args.tetcast, "generate", "--tets", str(args.tets), "-o", str(base), "--force"])
    ug = None
    mio = None
    files = {}
    for table in (XML, LEGACY, MSH, EXO):
        for name, spec in table.items():
            if args.only and name not in args.only:
                continue
            p = wd / fname(name)
            files[name] = (p, spec.get("slow", False))
            if args.reuse and p.exists():
                continue
            ug = ug or read_xml(base)
            if table is XML:
                write_xml(ug, p, spec["mode"], spec["comp"], spec.get("encode", False))
            elif table is LEGACY:
                write_legacy(ug, p, spec["binary"])
            else:
                mio = mio or to_meshio(ug)
                write_msh(mio, p, spec["binary"]) if table is MSH else write_exo(mio, p)
    scene = wd / "scene.json"
    run([args.tetcast, "scene", str(base), "--size", "1x1", "-o", str(scene), "--force"])
    res = {"load_before": Path("/proc/loadavg").read_text().split()[:3], "vtk": vtk.vtkVersion.GetVTKVersion(),
           "files": {}}
    for name, (p, slow) in files.items():
        n = args.slow_runs if slow else args.runs
        r = {"file": p.name, "bytes": p.stat().st_size, "runs": n}
        t = [tetcast_read(args.tetcast, p, scene) for _ in range(n)]
        r["tetcast_s"], r["tetcast_tets"] = statistics.median(x[0] for x in t), t[0][1]
        r["tetcast_all"] = [x[0] for x in t]
        if not args.no_vtk:
            v = [vtk_read(name, p) for _ in range(n)]
            if v[0] is not None:
                r["vtk_s"], r["vtk_cells"] = statistics.median(x[0] for x in v), v[0][1]
            if name.split()[0] in ("msh", "exodus") or args.meshio_all:
                m = [meshio_read(p) for _ in range(n)]
                r["meshio_s"], r["meshio_cells"] = statistics.median(x[0] for x in m), m[0][1]
        res["files"][name] = r
        print(f"{name}: {r}", file=sys.stderr, flush=True)
    res["load_after"] = Path("/proc/loadavg").read_text().split()[:3]
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))
    print(f"VTK {res['vtk']}; load before {' '.join(res['load_before'])}, after {' '.join(res['load_after'])}")
    print("| encoding | file MB | tetcast s | VTK s | meshio s | VTK / tetcast | meshio / tetcast |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, r in res["files"].items():
        tc = r["tetcast_s"]
        v, m = r.get("vtk_s"), r.get("meshio_s")
        f = lambda x: "–" if x is None else f"{x:.3f}"
        g = lambda x: "–" if x is None else f"{x / tc:.1f}x"
        print(f"| {name} | {r['bytes']/1e6:.1f} | {tc:.3f} | {f(v)} | {f(m)} | {g(v)} | {g(m)} |")


if __name__ == "__main__":
    main()
