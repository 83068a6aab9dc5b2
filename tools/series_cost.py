#!/usr/bin/env python3
"""Per-step cost of a .pvd series: field swap (same points and cells) against full rebuild.

Makes a mesh with `tetcast generate --tets N`, then two series of S steps each, written as
.vtu (appended raw, no compression) by VTK, with a .pvd each:

- `same/series.pvd`: every step has the same points and cells, the point field `f` changes
  (f_k = sin(3x + 0.3k) + y*z); tetcast builds step 0 and swaps the fields of the others;
- `moved/series.pvd`: the points move a little every step (p + 1e-3 * k * (sin 5y, sin 5z,
  sin 5x) times the spacing scale), so every step is a full build.

Each series is rendered R times by `tetcast render SERIES.pvd -o frames/f_%02d.png --size
256x256 --stats --force`; the per-step `--stats` lines and the final summary note are parsed
and the medians over the runs are printed.

Usage (from the repository root, with a Python that has vtk and numpy):

    python tools/series_cost.py --workdir DIR [--tets 1000000] [--steps 10] [--runs 3]
        [--tetcast target/release/tetcast] [--json OUT.json]
"""

import argparse
import json
import re
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np
import vtk
from vtk.util.numpy_support import numpy_to_vtk, vtk_to_numpy

STEP = re.compile(
    r"step (\d+) \(t = [^)]*\): read ([\d.]+) s, (build|field swap) ([\d.]+) s, render ([\d.]+) s")
SUMMARY = re.compile(
    r"(\d+) meshes built, (\d+) field swaps; per step read ([\d.]+) s, setup ([\d.]+) s, render ([\d.]+) s")


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"failed ({p.returncode}): {' '.join(map(str, cmd))}\n{p.stderr}")
    return p


def read_vtu(path):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def write_vtu(ug, path):
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(str(path))
    w.SetInputData(ug)
    w.SetDataModeToAppended()
    w.EncodeAppendedDataOff()
    w.SetCompressorTypeToNone()
    w.SetHeaderTypeToUInt64()
    if not w.Write():
        sys.exit(f"VTK could not write {path}")


def write_pvd(path, files):
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">', "<Collection>"]
    lines += [f'<DataSet timestep="{k}" part="0" file="{f}"/>' for k, f in enumerate(files)]
    lines += ["</Collection>", "</VTKFile>", ""]
    path.write_text("\n".join(lines))


def make_series(base, folder, steps, moved):
    folder.mkdir(parents=True, exist_ok=True)
    pts0 = vtk_to_numpy(base.GetPoints().GetData()).astype(np.float64)
    scale = float((pts0.max(0) - pts0.min(0)).max())
    files = []
    for k in range(steps):
        ug = vtk.vtkUnstructuredGrid()
        ug.ShallowCopy(base)
        pts = pts0
        if moved:
            d = np.stack([np.sin(5 * pts0[:, 1]), np.sin(5 * pts0[:, 2]), np.sin(5 * pts0[:, 0])], 1)
            pts = pts0 + 1e-3 * k * scale * d
            p = vtk.vtkPoints()
            p.SetData(numpy_to_vtk(np.ascontiguousarray(pts), deep=True))
            ug.SetPoints(p)
        pd = vtk.vtkPointData()
        ug.GetPointData().ShallowCopy(pd)
        ug.GetCellData().ShallowCopy(vtk.vtkCellData())
        x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
        a = numpy_to_vtk(np.ascontiguousarray(np.sin(3 * x + 0.3 * k) + y * z), deep=True)
        a.SetName("f")
        ug.GetPointData().AddArray(a)
        name = f"step_{k:02d}.vtu"
        write_vtu(ug, folder / name)
        files.append(name)
    write_pvd(folder / "series.pvd", files)
    return folder / "series.pvd"


def render(tetcast, pvd, size):
    frames = pvd.parent / "frames"
    p = run([tetcast, "render", str(pvd), "-o", str(frames / "f_%02d.png"), "--size", size,
             "--stats", "--force"])
    steps = [dict(step=int(m[1]), read=float(m[2]), how=m[3], setup=float(m[4]), render=float(m[5]))
             for m in STEP.finditer(p.stdout + p.stderr)]
    m = SUMMARY.search(p.stderr + p.stdout)
    if not m or not steps:
        sys.exit(f"no --stats lines / summary in the output of {pvd}:\n{p.stdout}\n{p.stderr}")
    summary = dict(built=int(m[1]), swapped=int(m[2]), read=float(m[3]), setup=float(m[4]),
                   render=float(m[5]))
    return {"steps": steps, "summary": summary}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workdir", type=Path, required=True)
    ap.add_argument("--tets", type=int, default=1_000_000)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--size", default="256x256")
    ap.add_argument("--tetcast", default="target/release/tetcast")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--reuse", action="store_true", help="keep the series already in --workdir")
    args = ap.parse_args()
    wd = args.workdir
    wd.mkdir(parents=True, exist_ok=True)
    base_path = wd / "base.vtu"
    pvds = {"same": wd / "same" / "series.pvd", "moved": wd / "moved" / "series.pvd"}
    if not (args.reuse and all(p.exists() for p in pvds.values())):
        run([args.tetcast, "generate", "--tets", str(args.tets), "-o", str(base_path), "--force"])
        base = read_vtu(base_path)
        for name, p in pvds.items():
            make_series(base, p.parent, args.steps, moved=(name == "moved"))
    base = read_vtu(base_path)
    res = {"tets": int(base.GetNumberOfCells()), "points": int(base.GetNumberOfPoints()),
           "step_file_bytes": (pvds["same"].parent / "step_00.vtu").stat().st_size,
           "load_before": Path("/proc/loadavg").read_text().split()[:3], "series": {}}
    for name, pvd in pvds.items():
        res["series"][name] = [render(args.tetcast, pvd, args.size) for _ in range(args.runs)]
    res["load_after"] = Path("/proc/loadavg").read_text().split()[:3]
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))
    med = statistics.median
    print(f"{res['tets']} tets, {res['points']} points, step file {res['step_file_bytes']/1e6:.1f} MB; "
          f"load before {' '.join(res['load_before'])}, after {' '.join(res['load_after'])}")
    print("| series | built / swapped | step 0 read / build / render s | steps 1.. read s | steps 1.. setup s (how) | steps 1.. render s | summary per step read / setup / render s |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for name, runs in res["series"].items():
        s0 = [r["steps"][0] for r in runs]
        rest = [st for r in runs for st in r["steps"][1:]]
        hows = sorted({st["how"] for st in rest})
        sm = [r["summary"] for r in runs]
        print(f"| {name} | {sm[0]['built']} / {sm[0]['swapped']} | "
              f"{med([s['read'] for s in s0]):.3f} / {med([s['setup'] for s in s0]):.3f} / {med([s['render'] for s in s0]):.3f} | "
              f"{med([s['read'] for s in rest]):.3f} | {med([s['setup'] for s in rest]):.3f} ({', '.join(hows)}) | "
              f"{med([s['render'] for s in rest]):.3f} | "
              f"{med([s['read'] for s in sm]):.3f} / {med([s['setup'] for s in sm]):.3f} / {med([s['render'] for s in sm]):.3f} |")


if __name__ == "__main__":
    main()
