#!/usr/bin/env python3
"""Adaptive image sampling against the full render: rays traced, frame time and error.

For each mesh (with its scene beside it: MESH.scene.json) and image size, runs
`tetcast bench MESH --scene S --size WxH --frames F --json` once with full sampling and once
per tolerance with `--adaptive TOL`, alternating, and prints a Markdown table: rays traced
(and the fraction of the pixels), crossings, median frame time and its ratio to the full
render's, and the error against the full render of the first frame (per pixel the largest
premultiplied-channel difference: mean, 99.9th percentile, max), plus the load average.

Usage (from the repository root; needs only the standard library):

    python3 tools/bench_adaptive.py MESH.vtu [MESH2.vtu ...] [--size 1024x1024]
        [--tolerances 0.002,0.01,0.03] [--frames 3] [--tetcast target/release/tetcast]
"""

import argparse
import json
import os
import subprocess
from pathlib import Path


def bench(tc, mesh, size, frames, tol):
    scene = str(Path(mesh).with_suffix("")) + ".scene.json"
    cmd = [tc, "bench", mesh, "--scene", scene, "--size", size, "--frames", str(frames), "--json"]
    if tol is not None:
        cmd += ["--adaptive", str(tol)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--size", default="1024x1024")
    ap.add_argument("--tolerances", default="0.002,0.01,0.03")
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--tetcast", default="target/release/tetcast")
    a = ap.parse_args()
    tols = [float(t) for t in a.tolerances.split(",")]
    print("| mesh | tets | sampling | rays | of pixels | crossings | frame s | × full | err mean | err 99.9 % | err max | load |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for mesh in a.meshes:
        full = bench(a.tetcast, mesh, a.size, a.frames, None)
        rows = [("full", full)]
        for t in tols:
            rows.append((f"adaptive τ = {t}", bench(a.tetcast, mesh, a.size, a.frames, t)))
        for name, r in rows:
            err = (
                f"{r['err_mean']:.1e} | {r['err_p999']:.1e} | {r['err_max']:.1e}"
                if "err_mean" in r
                else "0 | 0 | 0"
            )
            print(
                f"| {Path(mesh).stem} | {r['tets']} | {name} | {r['rays']} | "
                f"{100 * r['rays'] / r['pixels']:.1f} % | {r['crossings']} | {r['frame_s']:.3f} | "
                f"{r['frame_s'] / full['frame_s']:.2f} | {err} | {os.getloadavg()[0]:.2f} |"
            )


if __name__ == "__main__":
    main()
