"""The GIL is released while rendering, and Ctrl-C (SIGINT) stops a render."""

import os
import signal
import subprocess
import sys
import threading
import time

import tetcast
from conftest import MESHES, load_json


def test_gil_released_during_render():
    m = tetcast.read(MESHES / "sphere_5k.vtu")
    scene = load_json(MESHES / "sphere_5k.scene.json")
    # Enough work to take a while on a many-core machine too: a Riemann sum.
    scene["image"] = {"width": 384, "height": 384}
    scene["integrator"] = "riemann"
    scene["step"] = 5e-3
    m.render(dict(scene, image={"width": 8, "height": 8}))  # build the BVH first
    ticks = [0]
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks[0] += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    time.sleep(0.05)
    before = ticks[0]
    t0 = time.perf_counter()
    m.render(scene)
    seconds = time.perf_counter() - t0
    during = ticks[0] - before
    stop.set()
    t.join()
    # Holding the GIL, the counting thread would not run at all during the render.
    assert seconds > 0.05, f"render too fast to tell ({seconds:.3f} s)"
    assert during >= 10, f"{during} ticks in a {seconds:.3f} s render"
    print(f"{during} ticks in a {seconds:.3f} s render")


CHILD = r"""
import json, sys, time
import tetcast
m = tetcast.read(sys.argv[1])
scene = json.load(open(sys.argv[2]))
# Minutes of work on any machine (a Riemann sum with 10^4 samples per ray), cancelled
# within a tile's time (each tile checks the flag).
scene["image"] = {"width": 2048, "height": 2048}
scene["integrator"] = "riemann"
scene["step"] = 2e-4
print("started", flush=True)
t0 = time.perf_counter()
try:
    m.render(scene)
except KeyboardInterrupt:
    print(f"interrupted after {time.perf_counter() - t0:.2f} s", flush=True)
    sys.exit(3)
print(f"finished after {time.perf_counter() - t0:.2f} s", flush=True)
"""


def test_ctrl_c_cancels_render():
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(MESHES / "sphere_5k.vtu"), str(MESHES / "sphere_5k.scene.json")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert p.stdout.readline().strip() == "started"
        time.sleep(0.5)
        t0 = time.perf_counter()
        os.kill(p.pid, signal.SIGINT)
        out, err = p.communicate(timeout=10)
        waited = time.perf_counter() - t0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 3, f"rc {p.returncode}: {out} {err}"
    assert out.startswith("interrupted after"), out
    assert waited < 10
