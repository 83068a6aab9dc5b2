"""The viewer in a real browser: headless Chromium (Debian's `chromium`) driven by Playwright.

Run by `.ci/browser.sh` (which installs what it needs); by hand:
`TETCAST_BIN=target/release/tetcast target/browser-venv/bin/python -m pytest tests/browser -q`.

The page is loaded from `tetcast view` on a free port; the test waits for the first converged
frame, drags to orbit (the stored scene's camera changes and a new frame arrives), changes the
colour-map preset (the image changes), saves the scene and renders it with the command line
(the same bytes as the server's frame), and takes a screenshot (target/browser/viewer.png, or
the path in TETCAST_SCREENSHOT relative to the repository: docs/img/viewer.png).
"""

import base64
import json
import os
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import pytest
from playwright.sync_api import sync_playwright

ROOT = Path(__file__).resolve().parents[2]
BIN = os.environ.get("TETCAST_BIN", str(ROOT / "target" / "release" / "tetcast"))
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
MESH = "meshes/torus_8k.vtu"
SCENE = "meshes/torus_8k.scene.json"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@pytest.fixture()
def server():
    p = subprocess.Popen(
        [BIN, "view", MESH, "--scene", SCENE, "--port", "0"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = p.stdout.readline().strip()
        assert line.startswith("http://127.0.0.1:") and line.endswith("/"), line
        yield line
    finally:
        p.terminate()
        try:
            assert p.wait(timeout=30) == 0
        finally:
            if p.poll() is None:
                p.kill()


def get(url):
    with urllib.request.urlopen(url, timeout=120) as r:
        return r.read()


def wait_for(page, expr, timeout_s=60):
    page.wait_for_function(expr, timeout=timeout_s * 1000)


def last_full(page):
    """The bytes of the last converged frame the page shows."""
    b64 = page.evaluate(
        """async () => {
            const b = new Uint8Array(await window.tetcast.lastFull.arrayBuffer());
            let s = ""; for (const x of b) s += String.fromCharCode(x);
            return btoa(s);
        }"""
    )
    return base64.b64decode(b64)


def full_frames(page):
    return page.evaluate("window.tetcast.fullFrames")


def test_view_in_a_browser(server, tmp_path):
    with sync_playwright() as pw:
        profile = tempfile.mkdtemp(prefix="tetcast-chromium-", dir=tmp_path)
        ctx = pw.chromium.launch_persistent_context(
            profile,
            executable_path=CHROMIUM,
            headless=True,
            args=ARGS,
            accept_downloads=True,
            # Playwright evaluates its waits with eval(), which the page's policy forbids.
            bypass_csp=True,
            viewport={"width": 1100, "height": 640},
        )
        try:
            page = ctx.new_page()
            errors = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(server)
            wait_for(page, "window.tetcast && window.tetcast.fullFrames >= 1")
            first = last_full(page)
            assert first[:8] == b"\x89PNG\r\n\x1a\n"
            scene0 = json.loads(get(server + "api/scene"))

            # Orbit: drag across the image.
            box = page.locator("#frame-box").bounding_box()
            x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
            n = full_frames(page)
            page.mouse.move(x, y)
            page.mouse.down()
            for k in range(1, 11):
                page.mouse.move(x + 12 * k, y + 4 * k)
                time.sleep(0.03)
            page.mouse.up()
            wait_for(page, f"window.tetcast.fullFrames > {n}")
            deadline = time.time() + 30
            while True:
                scene1 = json.loads(get(server + "api/scene"))
                if scene1["camera"]["eye"] != scene0["camera"]["eye"] or time.time() > deadline:
                    break
                time.sleep(0.1)
            assert scene1["camera"]["eye"] != scene0["camera"]["eye"], "the drag did not turn the camera"
            orbited = last_full(page)
            assert orbited != first, "no new frame after the drag"

            # A preset: the image changes.
            n = full_frames(page)
            page.select_option("#preset", "Inferno (matplotlib)")
            wait_for(page, f"window.tetcast.fullFrames > {n}")
            recoloured = last_full(page)
            assert recoloured != orbited, "the preset did not change the image"

            # Save the scene; the command line renders it to the server's bytes.
            with page.expect_download() as d:
                page.click("#save-scene")
            saved = tmp_path / "scene.json"
            d.value.save_as(saved)
            out = tmp_path / "cli.png"
            subprocess.run(
                [BIN, "render", MESH, "--scene", str(saved), "-o", str(out), "-q"],
                cwd=ROOT,
                check=True,
            )
            cli = out.read_bytes()
            assert cli == get(server + "api/frame.png"), "GET /api/frame.png differs from the CLI's render of the saved scene"
            assert cli == recoloured, "the page's frame differs from the CLI's render of the saved scene"

            assert errors == [], errors
            # The screenshot (docs/img/viewer.png is made with TETCAST_SCREENSHOT=docs/img/viewer.png).
            shot = ROOT / os.environ.get("TETCAST_SCREENSHOT", "target/browser/viewer.png")
            shot.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(shot))
            assert shot.stat().st_size < 300_000, shot.stat().st_size
        finally:
            ctx.close()
