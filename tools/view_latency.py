"""Time the viewer's frames through its HTTP API (standard library only).

    python3 tools/view_latency.py TETCAST MESH SCENE [--runs 5] [--scale 4]

Starts `TETCAST view MESH --scene SCENE --port 0`, warms it up with one full frame, then
times `--runs` preview frames (POST /api/frame.png?scale=N, the camera turned 2 degrees about
the target's vertical between frames, as a drag does) and `--runs` converged frames (GET
/api/frame.png after a PUT of a turned camera), each as the wall time of the HTTP request on
this machine and as the render time the server reports (X-Tetcast-Frame-Ms). Prints one JSON
line with the minimum and median of each.
"""

import argparse
import json
import math
import statistics
import subprocess
import time
import urllib.request


def request(url, method="GET", body=None):
    req = urllib.request.Request(url, data=body, method=method)
    t0 = time.perf_counter()
    with urllib.request.urlopen(req, timeout=600) as r:
        data = r.read()
        ms = float(r.headers.get("X-Tetcast-Frame-Ms", "nan"))
    return (time.perf_counter() - t0) * 1e3, ms, data


def turned(scene, degrees):
    """The scene with its eye turned about the target around the camera's up vector."""
    s = json.loads(json.dumps(scene))
    cam = s["camera"]
    e = [a - b for a, b in zip(cam["eye"], cam["target"])]
    k = cam["up"]
    n = math.sqrt(sum(x * x for x in k))
    k = [x / n for x in k]
    a = math.radians(degrees)
    c, si = math.cos(a), math.sin(a)
    kxe = [k[1] * e[2] - k[2] * e[1], k[2] * e[0] - k[0] * e[2], k[0] * e[1] - k[1] * e[0]]
    kde = sum(x * y for x, y in zip(k, e))
    r = [e[i] * c + kxe[i] * si + k[i] * kde * (1 - c) for i in range(3)]
    cam["eye"] = [t + x for t, x in zip(cam["target"], r)]
    return s


def summary(xs):
    return {"min": round(min(xs), 1), "median": round(statistics.median(xs), 1)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("tetcast")
    ap.add_argument("mesh")
    ap.add_argument("scene")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--scale", type=int, default=4)
    a = ap.parse_args()
    p = subprocess.Popen([a.tetcast, "view", a.mesh, "--scene", a.scene, "--port", "0"],
                         stdout=subprocess.PIPE, text=True)
    try:
        t0 = time.perf_counter()
        url = p.stdout.readline().strip()
        load_s = time.perf_counter() - t0
        scene = json.loads(request(url + "api/scene")[2])
        first_wall, first_ms, _ = request(url + "api/frame.png")
        prev_wall, prev_ms, full_wall, full_ms = [], [], [], []
        for i in range(a.runs):
            body = json.dumps(turned(scene, 2.0 * (i + 1))).encode()
            w, ms, _ = request(url + f"api/frame.png?scale={a.scale}", "POST", body)
            prev_wall.append(w)
            prev_ms.append(ms)
        for i in range(a.runs):
            request(url + "api/scene", "PUT", json.dumps(turned(scene, -3.0 * (i + 1))).encode())
            w, ms, _ = request(url + "api/frame.png")
            full_wall.append(w)
            full_ms.append(ms)
        w, h = scene["image"]["width"], scene["image"]["height"]
        print(json.dumps({
            "mesh": a.mesh, "size": f"{w}x{h}",
            "preview_size": f"{-(-w // a.scale)}x{-(-h // a.scale)}",
            "startup_s": round(load_s, 2),
            "first_frame": {"wall_ms": round(first_wall, 1), "render_ms": round(first_ms, 1)},
            "preview": {"wall_ms": summary(prev_wall), "render_ms": summary(prev_ms)},
            "full": {"wall_ms": summary(full_wall), "render_ms": summary(full_ms)},
        }))
    finally:
        p.terminate()
        p.wait(timeout=30)


if __name__ == "__main__":
    main()
