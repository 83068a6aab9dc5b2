#!/usr/bin/env python3
"""Hexahedra into tets: tetcast's split against VTK's vtkDataSetTriangleFilter.

Builds a structured N x N x N grid of VTK_HEXAHEDRON cells on [0,1]^3 (points jittered by
+-J of the spacing, seed 1), with the point fields f = x*y*z + sin(3x) and lin = x + 2y + 3z,
written as .vtu (appended raw, no compression) by VTK. Then, for each jitter given:

- tetcast: `tetcast info HEX.vtu` (tets, points, "load+build" = read + split + setup),
  `tetcast bench HEX.vtu --scene S` (ns per crossing);
- VTK: vtkXMLUnstructuredGridReader, then vtkDataSetTriangleFilter (TetrahedraOnlyOn), timed
  separately; its output is written as TET.vtu;
- both files rendered by tetcast with the same scene (same range), --raw .npy, for f and lin;
  mean and max |dRGBA| between the two images.

Usage (from the repository root, with a Python that has vtk and numpy):

    python tools/split_vs_vtk.py --workdir DIR [--n 60] [--jitter 0.2 0.0] [--runs 5]
        [--threads 1] [--tetcast target/release/tetcast] [--json OUT.json]

Prints a Markdown table and (with --json) writes every number.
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
from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray, vtk_to_numpy


def hex_grid(n, jitter, seed=1):
    """Points ((n+1)^3, 3) and hexahedra (n^3, 8) in VTK order on [0,1]^3."""
    h = 1.0 / n
    g = np.arange(n + 1) * h
    z, y, x = np.meshgrid(g, g, g, indexing="ij")  # x fastest
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    if jitter > 0:
        rng = np.random.default_rng(seed)
        pts = pts + rng.uniform(-jitter * h, jitter * h, size=pts.shape)
    m = n + 1
    i, j, k = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    i, j, k = i.ravel(), j.ravel(), k.ravel()

    def pid(a, b, c):
        return a + m * (b + m * c)

    hexes = np.stack(
        [
            pid(i, j, k), pid(i + 1, j, k), pid(i + 1, j + 1, k), pid(i, j + 1, k),
            pid(i, j, k + 1), pid(i + 1, j, k + 1), pid(i + 1, j + 1, k + 1), pid(i, j + 1, k + 1),
        ],
        axis=1,
    )
    return pts, hexes


def fields(pts):
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    return {"f": x * y * z + np.sin(3 * x), "lin": x + 2 * y + 3 * z}


def to_vtk(pts, hexes, cell_type):
    ug = vtk.vtkUnstructuredGrid()
    p = vtk.vtkPoints()
    p.SetData(numpy_to_vtk(np.ascontiguousarray(pts), deep=True))
    ug.SetPoints(p)
    k = hexes.shape[1]
    conn = np.hstack([np.full((len(hexes), 1), k), hexes]).astype(np.int64).ravel()
    ca = vtk.vtkCellArray()
    ca.ImportLegacyFormat(numpy_to_vtkIdTypeArray(conn, deep=True))
    ug.SetCells(cell_type, ca)
    for name, v in fields(pts).items():
        a = numpy_to_vtk(np.ascontiguousarray(v), deep=True)
        a.SetName(name)
        ug.GetPointData().AddArray(a)
    return ug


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


def read_vtu(path):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"failed ({p.returncode}): {' '.join(map(str, cmd))}\n{p.stderr}")
    return p.stdout


def info_numbers(tetcast, path):
    out = run([tetcast, "info", str(path)])
    d = {}
    for line in out.splitlines():
        w = line.split()
        if not w:
            continue
        if w[0] == "tets":
            d["tets"] = int(w[1])
        elif w[0] == "points":
            d["points"] = int(w[1])
        elif w[0] == "setup" and w[1] == "load+build":
            d["load_build_s"] = float(w[2])
    return d


def med(xs):
    return statistics.median(xs)


def compare(a, b):
    d = np.abs(np.load(a).astype(np.float64) - np.load(b).astype(np.float64))
    return {"mean": float(d.mean()), "max": float(d.max()),
            "pixels_over_1e-3": int((d.max(axis=-1) > 1e-3).sum())}


def one_jitter(args, jitter, wd):
    tag = f"j{jitter:g}".replace(".", "p")
    hex_path = wd / f"hex{args.n}_{tag}.vtu"
    tet_path = wd / f"hex{args.n}_{tag}_vtktets.vtu"
    pts, hexes = hex_grid(args.n, jitter)
    write_vtu(to_vtk(pts, hexes, vtk.VTK_HEXAHEDRON), hex_path)
    res = {"jitter": jitter, "n": args.n, "hexes": len(hexes), "points": len(pts),
           "hex_file_bytes": hex_path.stat().st_size}

    # tetcast: read + split + setup
    infos = [info_numbers(args.tetcast, hex_path) for _ in range(args.runs)]
    res["tetcast"] = {"tets": infos[0]["tets"], "points": infos[0]["points"],
                      "load_build_s": med([i["load_build_s"] for i in infos]),
                      "load_build_all": [i["load_build_s"] for i in infos]}
    # VTK: read, then the filter
    reads, filt = [], []
    out = None
    for _ in range(args.runs):
        t = time.perf_counter()
        ug = read_vtu(hex_path)
        reads.append(time.perf_counter() - t)
        f = vtk.vtkDataSetTriangleFilter()
        f.SetInputData(ug)
        f.TetrahedraOnlyOn()
        t = time.perf_counter()
        f.Update()
        filt.append(time.perf_counter() - t)
        out = f.GetOutput()
    types = vtk_to_numpy(out.GetCellTypes()) if out.GetNumberOfCells() else np.array([])
    res["vtk"] = {"read_s": med(reads), "filter_s": med(filt), "filter_all": filt,
                  "tets": int(out.GetNumberOfCells()), "points": int(out.GetNumberOfPoints()),
                  "all_tetra": bool((types == vtk.VTK_TETRA).all())}
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(str(tet_path))
    w.SetInputData(out)
    w.SetDataModeToAppended()
    w.EncodeAppendedDataOff()
    w.SetCompressorTypeToNone()
    w.SetHeaderTypeToUInt64()
    w.Write()
    res["tetcast_on_vtk_tets"] = info_numbers(args.tetcast, tet_path)

    # renders: same scene (range from f / lin on the hex file), both meshes
    res["images"] = {}
    for field in ("f", "lin"):
        scene = wd / f"scene_{tag}_{field}.json"
        run([args.tetcast, "scene", str(hex_path), "--size", args.size, "--field", field,
             "-o", str(scene), "--force"])
        s = json.loads(scene.read_text())
        v = fields(pts)[field]
        s["transfer_function"]["range"] = [float(v.min()), float(v.max())]
        scene.write_text(json.dumps(s, indent=1))
        raws = {}
        for name, mesh in (("hex", hex_path), ("vtktets", tet_path)):
            png = wd / f"{tag}_{field}_{name}.png"
            npy = wd / f"{tag}_{field}_{name}.npy"
            run([args.tetcast, "render", str(mesh), "--scene", str(scene), "-o", str(png),
                 "--raw", str(npy), "--force"])
            raws[name] = npy
        res["images"][field] = compare(raws["hex"], raws["vtktets"])
        if field == "f":
            b = [json.loads(run([args.tetcast, "bench", str(mesh), "--scene", str(scene),
                                 "--frames", "3", "--threads", str(args.threads), "--json"]))
                 for mesh in (hex_path, tet_path) for _ in range(3)]
            res["bench"] = {
                "hex": {"ns_per_crossing": med([x["ns_per_crossing"] for x in b[:3]]),
                        "frame_s": med([x["frame_s"] for x in b[:3]]),
                        "crossings": b[0]["crossings"], "threads": b[0]["threads"]},
                "vtktets": {"ns_per_crossing": med([x["ns_per_crossing"] for x in b[3:]]),
                            "frame_s": med([x["frame_s"] for x in b[3:]]),
                            "crossings": b[3]["crossings"]},
            }
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workdir", type=Path, required=True, help="folder for the generated files")
    ap.add_argument("--n", type=int, default=60, help="cells per axis (default 60)")
    ap.add_argument("--jitter", type=float, nargs="+", default=[0.2, 0.0],
                    help="point jitter, fraction of the spacing (default 0.2 0.0)")
    ap.add_argument("--runs", type=int, default=5, help="timed runs, median (default 5)")
    ap.add_argument("--size", default="512x512")
    ap.add_argument("--threads", type=int, default=1, help="tetcast bench threads (default 1)")
    ap.add_argument("--tetcast", default="target/release/tetcast")
    ap.add_argument("--json", type=Path, help="write all numbers here")
    args = ap.parse_args()
    args.workdir.mkdir(parents=True, exist_ok=True)
    load = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else []
    results = {"vtk": vtk.vtkVersion.GetVTKVersion(), "load_before": load, "runs": []}
    for j in args.jitter:
        results["runs"].append(one_jitter(args, j, args.workdir))
    results["load_after"] = Path("/proc/loadavg").read_text().split()[:3] if load else []
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    print(f"VTK {results['vtk']}, load before {' '.join(load)}, after {' '.join(results['load_after'])}")
    print("| jitter | hexes | tetcast tets (per hex) | added points | tetcast load+build s | VTK read s | VTK filter s | VTK tets (per hex) | VTK added points | ns/crossing hex / VTK tets | f mean / max dRGBA | lin mean / max dRGBA |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in results["runs"]:
        t, v, im, b = r["tetcast"], r["vtk"], r["images"], r["bench"]
        print(f"| {r['jitter']:g} | {r['hexes']} | {t['tets']} ({t['tets']/r['hexes']:.2f}) | "
              f"{t['points']-r['points']} | {t['load_build_s']:.3f} | {v['read_s']:.3f} | {v['filter_s']:.3f} | "
              f"{v['tets']} ({v['tets']/r['hexes']:.2f}) | {v['points']-r['points']} | "
              f"{b['hex']['ns_per_crossing']:.1f} / {b['vtktets']['ns_per_crossing']:.1f} | "
              f"{im['f']['mean']:.2e} / {im['f']['max']:.2e} | {im['lin']['mean']:.2e} / {im['lin']['max']:.2e} |")


if __name__ == "__main__":
    main()
