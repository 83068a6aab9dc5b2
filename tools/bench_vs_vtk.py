#!/usr/bin/env python3
"""tetcast vs VTK's unstructured-grid volume mappers: speed and image agreement.

For every mesh x image size this script, one process after the other (never in parallel):
  1. writes the tetcast scene with the peer's `to_tetcast_scene.py camera.json tf.json W H`
     (same camera, transfer function and `"opacity_model": "attenuation"` as VTK);
  2. times `tetcast bench MESH --scene S --frames N --json`;
  3. renders tetcast's image twice with `tetcast render ... --raw`: once as is (rays through
     pixel centres) and once on the grid of pixel corners (see "Sampling" below);
  4. runs the peer's `vtk_render.py` for each VTK mapper (bunyk, pt, resample-fp; zsweep with
     --zsweep) with the same camera, TF, size and --frames;
  5. compares the float RGBA images (tetcast vs bunyk, both samplings) and writes a side-by-side
     PNG (tetcast | bunyk | 4 x |dRGB|) into the work folder;
and then writes the markdown report (`--out`, default docs/performance.md) and the raw numbers
(`<work>/results.json`).

Sampling. tetcast casts rays through pixel centres; VTK's Bunyk mapper casts them through the
lower-left corner of each pixel (of VTK's bottom-up image). To compare like with like, tetcast
also renders a (W+1) x (H+1) image whose field of view is widened by (H+1)/H in tan(fov/2)
(for an orthographic camera, the height is scaled by (H+1)/H). Its pixel centres fall exactly on
the (W+1) x (H+1) pixel corners of the W x H image, so every corner sample is an exact ray, not
an interpolation: rows 1..H, columns 0..W-1 are the lower-left corners (row 0 = top), and the
other three corners are the other shifted windows. All five samplings (centre + 4 corners) are
compared with Bunyk, so the report shows which one matches.

Image metrics (own code, same definitions as the peer's compare.py): over the pixels covered by
either image (alpha > 1/255), mean |dRGB| (premultiplied, 0..1), RMSE, 99th percentile, max,
mean |dA|; plus the signed mean dA (tetcast - VTK), mean |dA| in a silhouette band (pixels whose
3x3 neighbourhood is partly covered in either image) and the number of pixels covered by only one
of the two images.

  python tools/bench_vs_vtk.py --quick                   # sphere_10k + torus_tw, 512, 2 frames
  python tools/bench_vs_vtk.py --peer-dir /scratch/peer --zsweep
  python tools/bench_vs_vtk.py --from-json target/bench_vs_vtk/results.json   # rewrite the report

Run it with a Python that has numpy (and, unless --vtk-python says otherwise, VTK: the peer's
scripts run with --vtk-python, default this interpreter). Relative paths are taken from the
current directory; the defaults are relative to the repository root. Hand-written notes between
the markers <!-- notes:begin --> and <!-- notes:end --> in an existing --out file are kept.
"""
import argparse
import datetime
import json
import math
import os
import platform
import re
import shlex
import struct
import subprocess
import sys
import tempfile
import time
import zlib

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_MESHES = ["sphere_10k", "torus_tw", "sphere_100k", "torus_100k", "sphere_1m"]
QUICK_MESHES = ["sphere_10k", "torus_tw"]
NOTES_BEGIN, NOTES_END = "<!-- notes:begin -->", "<!-- notes:end -->"
SAMPLINGS = ["centre", "LL", "UL", "UR", "LR"]  # LL = lower-left corner (Bunyk's)
# Row/column offset of each corner window inside the (H+1) x (W+1) corner-grid image (row 0 = top).
CORNER_WINDOW = {"UL": (0, 0), "UR": (0, 1), "LL": (1, 0), "LR": (1, 1)}


# ----------------------------------------------------------------------------- utilities
class Paths:
    """Turns this machine's absolute paths into the placeholders used in the report."""

    def __init__(self):
        self.subs = []  # (absolute prefix, placeholder), longest first

    def add(self, path, name):
        if path:
            self.subs.append((os.path.abspath(path), name))
            self.subs.sort(key=lambda x: -len(x[0]))

    def show(self, s):
        s = str(s)
        for prefix, name in self.subs:
            s = s.replace(prefix + os.sep, "" if name == "." else name + "/").replace(prefix, name)
        return s


def quote(arg):
    """shlex.quote, except that a leading $PLACEHOLDER stays expandable."""
    if arg.startswith("$"):
        head, _, rest = arg.partition("/")
        return head + ("/" + shlex.quote(rest) if rest else "") if _ else head
    return shlex.quote(arg)


def cmd_str(cmd, paths):
    return " ".join(quote(paths.show(c)) for c in cmd)


def cpu_busy_ticks():
    with open("/proc/stat") as fh:
        f = [int(x) for x in fh.readline().split()[1:]]
    # user nice system idle iowait irq softirq steal
    return f[0] + f[1] + f[2] + f[5] + f[6] + (f[7] if len(f) > 7 else 0)


def loadavg():
    with open("/proc/loadavg") as fh:
        return [float(x) for x in fh.read().split()[:3]]


WAIT_IDLE = dict(max_s=0.0, cores=0.3)


def wait_quiet():
    """Wait (at most WAIT_IDLE['max_s'] seconds) until the machine's busy CPU, sampled over 1 s,
    is below WAIT_IDLE['cores']. Returns the seconds waited."""
    if WAIT_IDLE["max_s"] <= 0:
        return 0.0
    hz = os.sysconf("SC_CLK_TCK")
    t0 = time.perf_counter()
    while True:
        b0 = cpu_busy_ticks()
        time.sleep(1.0)
        if (cpu_busy_ticks() - b0) / hz < WAIT_IDLE["cores"] or time.perf_counter() - t0 > WAIT_IDLE["max_s"]:
            return time.perf_counter() - t0


def run(cmd, timeout, cwd=None, env=None, measure=True):
    """Run one command; returns rc, stdout, stderr, wall/cpu seconds, peak RSS and the load put on
    the machine by everything else while it ran (in cores)."""
    hz = os.sysconf("SC_CLK_TCK")
    waited = wait_quiet() if measure else 0.0
    la = loadavg()
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        b0, t0 = cpu_busy_ticks(), time.perf_counter()
        p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=out, stderr=err, text=True)
        timed_out = False
        while True:
            pid, status, ru = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() - t0 > timeout:
                timed_out = True
                p.kill()
                pid, status, ru = os.wait4(p.pid, 0)
                break
            time.sleep(0.02)
        wall = time.perf_counter() - t0
        b1 = cpu_busy_ticks()
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        so, se = out.read(), err.read()
    cpu = ru.ru_utime + ru.ru_stime
    others = max(0.0, ((b1 - b0) / hz - cpu) / wall) if wall > 0 else 0.0
    return dict(rc=p.returncode, timed_out=timed_out, stdout=so, stderr=se, wall_s=wall, cpu_s=cpu,
                maxrss_bytes=ru.ru_maxrss * 1024, others_cores=others, loadavg_before=la, waited_s=waited)


def last_json_line(text):
    for line in reversed(text.splitlines()):
        line = line.strip()
        if line.startswith("{"):
            try:
                return json.loads(line)
            except json.JSONDecodeError:
                continue
    return None


ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def tail(text, n=600):
    text = ANSI.sub("", text).strip()
    return text[-n:] if len(text) > n else text


def write_png(path, rgb8):
    """Minimal RGB8 PNG writer (stdlib zlib)."""
    h, w, _ = rgb8.shape
    raw = b"".join(b"\x00" + rgb8[r].tobytes() for r in range(h))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    with open(path, "wb") as fh:
        fh.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                 + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def to8(rgb):
    return np.clip(np.rint(np.asarray(rgb, np.float64) * 255.0), 0, 255).astype(np.uint8)


# ----------------------------------------------------------------------------- image metrics
def neighbourhood_mixed(cov):
    """True where the 3x3 neighbourhood of a boolean image holds both values."""
    p = np.pad(cov, 1, mode="edge")
    h, w = cov.shape
    stack = [p[1 + dr:1 + dr + h, 1 + dc:1 + dc + w] for dr in (-1, 0, 1) for dc in (-1, 0, 1)]
    s = np.sum(stack, axis=0)
    return (s > 0) & (s < 9)


def metrics(t, v):
    """t = tetcast, v = VTK; float RGBA (H, W, 4), premultiplied, row 0 at the top."""
    t = np.asarray(t, np.float64)
    v = np.asarray(v, np.float64)
    if t.shape != v.shape:
        return dict(error=f"shape mismatch {t.shape} vs {v.shape}")
    ct, cv = t[..., 3] > 1 / 255, v[..., 3] > 1 / 255
    cov = ct | cv
    d = np.abs(t[..., :3] - v[..., :3])[cov]
    da = (t[..., 3] - v[..., 3])[cov]
    edge = neighbourhood_mixed(ct) | neighbourhood_mixed(cv)
    if d.size == 0:
        return dict(covered=0)
    return dict(
        covered=int(cov.sum()), mean=float(d.mean()), rmse=float(np.sqrt((d ** 2).mean())),
        p99=float(np.percentile(d, 99)), max=float(d.max()), alpha_mean=float(np.abs(da).mean()),
        alpha_signed=float(da.mean()),
        rgb_signed=[float(x) for x in (t[..., :3] - v[..., :3])[cov].mean(axis=0)],
        edge_pixels=int(edge.sum()),
        edge_alpha_mean=float(np.abs(t[..., 3] - v[..., 3])[edge].mean()) if edge.any() else float("nan"),
        only_one=int((ct ^ cv).sum()), only_tetcast=int((ct & ~cv).sum()), only_vtk=int((cv & ~ct).sum()),
        # pixels that VTK leaves (almost) empty although tetcast finds real opacity there: holes
        vtk_holes=int(((t[..., 3] > 0.05) & (v[..., 3] < 0.5 * t[..., 3] - 0.02)).sum()),
        mean_A_tetcast=float(t[..., 3].mean()), mean_A_vtk=float(v[..., 3].mean()),
        mean_rgb_tetcast=[float(x) for x in t[..., :3].mean(axis=(0, 1))],
        mean_rgb_vtk=[float(x) for x in v[..., :3].mean(axis=(0, 1))])


def sampled(centre_img, corner_img, which):
    if which == "centre":
        return centre_img
    r0, c0 = CORNER_WINDOW[which]
    h, w = centre_img.shape[:2]
    return corner_img[r0:r0 + h, c0:c0 + w]


# ----------------------------------------------------------------------------- scenes
def union_tf(tf):
    """The same transfer function with the colour function given at every opacity breakpoint too.

    VTK's unstructured integrators (vtkPartialPreIntegrationTransferFunction::GetTransferFunction,
    and the linear integrator's equivalent) collect the colour control points but, from the opacity
    function, only its first point (the loop over the opacity points stops at the start of its
    range), and then interpolate opacity linearly between the collected points. Opacity breakpoints
    that are not colour breakpoints are thereby lost. Sampling the (RGB, piecewise-linear) colour
    function at the union of both sets of breakpoints gives VTK an identical function that it reads
    correctly."""
    if tf.get("color_space", "RGB").upper() != "RGB":
        return None
    col = np.asarray(tf["color"], float)
    opa = np.asarray(tf["opacity"], float)
    xs = np.unique(np.concatenate([col[:, 0], opa[:, 0]]))
    out = dict(tf)
    out["comment"] = ("tf.json with the colour function sampled at the union of the colour and opacity "
                      "breakpoints (the same function; written by tools/bench_vs_vtk.py)")
    out["color"] = [[float(x)] + [float(np.interp(x, col[:, 0], col[:, k])) for k in (1, 2, 3)] for x in xs]
    return out


def corner_scene(scene):
    """The scene whose (W+1) x (H+1) pixel centres are the pixel corners of the W x H scene."""
    s = json.loads(json.dumps(scene))
    w, h = s["image"]["width"], s["image"]["height"]
    s["image"] = {"width": w + 1, "height": h + 1}
    cam = s["camera"]
    k = (h + 1) / h
    if cam.get("projection", "perspective") == "perspective":
        th = math.tan(math.radians(float(cam["fov_y_deg"])) / 2.0) * k
        cam["fov_y_deg"] = math.degrees(2.0 * math.atan(th))
    else:
        cam["height"] = float(cam["height"]) * k
    return s


# ----------------------------------------------------------------------------- the run
def measure(a, paths, meta):
    work = a.work
    os.makedirs(os.path.join(work, "scenes"), exist_ok=True)
    os.makedirs(os.path.join(work, "img"), exist_ok=True)
    os.makedirs(os.path.join(work, "vtk"), exist_ok=True)
    res_path = os.path.join(work, "results.json")
    rows = []
    env = dict(os.environ)
    env.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    cam = os.path.join(a.peer_dir, "camera.json")
    tf = os.path.join(a.peer_dir, "tf.json")
    tfu = None
    if a.union_tf:
        with open(tf) as fh:
            u = union_tf(json.load(fh))
        if u is None:
            print("tf.json is not in RGB colour space: no union-TF runs", flush=True)
        else:
            tfu = os.path.join(work, "tf_union.json")
            with open(tfu, "w") as fh:
                json.dump(u, fh, indent=1)
    meta["tf_union"] = paths.show(tfu) if tfu else None
    mappers = list(a.mappers)
    if a.zsweep and "zsweep" not in mappers:
        mappers.insert(1, "zsweep")
    meta["mappers"] = mappers

    def save():
        with open(res_path, "w") as fh:
            json.dump(dict(meta=meta, rows=rows), fh, indent=1)

    def log(msg):
        print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)

    for name in a.meshes:
        mesh = name if name.endswith(".vtu") else os.path.join(a.mesh_dir, name + ".vtu")
        mname = os.path.splitext(os.path.basename(mesh))[0]
        if not os.path.exists(mesh):
            log(f"{mname}: {paths.show(mesh)} missing; skipped (make it with the peer's make_meshes.py --only {mname})")
            rows.append(dict(kind="skipped", mesh_name=mname, reason=f"{paths.show(mesh)} not found"))
            save()
            continue
        for size in a.sizes:
            W = H = int(size)
            tag = f"{mname}_{W}x{H}"
            base = dict(mesh_name=mname, width=W, height=H)
            # 1. scenes
            scene_p = os.path.join(work, "scenes", f"scene_{W}x{H}.json")
            cscene_p = os.path.join(work, "scenes", f"scene_{W}x{H}_corners.json")
            cmd = [a.vtk_python, os.path.join(a.peer_dir, "to_tetcast_scene.py"), cam, tf, str(W), str(H)]
            r = run(cmd, a.timeout, cwd=work, env=env, measure=False)
            if r["rc"] != 0:
                log(f"{tag}: to_tetcast_scene.py failed: {tail(r['stderr'])}")
                rows.append(dict(base, kind="error", tool="to_tetcast_scene", cmd=cmd_str(cmd, paths),
                                 error=paths.show(tail(r["stderr"]))))
                save()
                continue
            scene = json.loads(r["stdout"])
            with open(scene_p, "w") as fh:
                json.dump(scene, fh, indent=1)
            with open(cscene_p, "w") as fh:
                json.dump(corner_scene(scene), fh, indent=1)
            scene_cmd = cmd_str(cmd, paths) + " > " + paths.show(scene_p)
            thr = ["--threads", str(a.threads)] if a.threads else []

            # 2. tetcast bench
            cmd = [a.tetcast, "bench", mesh, "--scene", scene_p, "--frames", str(a.frames), "--json"] + thr
            log(f"{tag}: tetcast bench")
            r = run(cmd, a.timeout, cwd=REPO)
            j = last_json_line(r["stdout"]) if r["rc"] == 0 else None
            row = dict(base, kind="tetcast", tool="tetcast bench", cmd=cmd_str(cmd, paths), scene_cmd=scene_cmd,
                       wall_s=r["wall_s"], maxrss_bytes=r["maxrss_bytes"], others_cores=r["others_cores"], waited_s=r["waited_s"],
                       loadavg_before=r["loadavg_before"])
            if j is None:
                row["error"] = paths.show("timeout" if r["timed_out"] else tail(r["stderr"] or r["stdout"]))
                log(f"{tag}: tetcast bench FAILED: {row['error']}")
            else:
                j["mesh"] = paths.show(j.get("mesh", ""))
                row["bench"] = j
                log(f"{tag}: tetcast frame {j['frame_s']:.4f} s, setup {j['setup_s']:.3f} s")
            rows.append(row)
            save()

            # 3. tetcast images: pixel centres, and the pixel-corner grid
            imgs = {}
            for which, sp in (("centre", scene_p), ("corners", cscene_p)):
                pre = os.path.join(work, "img", f"{tag}_tetcast_{which}")
                cmd = [a.tetcast, "render", mesh, "--scene", sp, "-o", pre + ".png", "--raw", pre + ".npy",
                       "--stats"] + thr
                r = run(cmd, a.timeout, cwd=REPO, measure=False)
                row = dict(base, kind="tetcast_render", sampling=which, tool="tetcast render", cmd=cmd_str(cmd, paths),
                           wall_s=r["wall_s"], maxrss_bytes=r["maxrss_bytes"], others_cores=r["others_cores"], waited_s=r["waited_s"],
                           loadavg_before=r["loadavg_before"], stats=r["stdout"].strip()[-400:],
                           warnings=paths.show(tail(r["stderr"], 800)), png=paths.show(pre + ".png"),
                           npy=paths.show(pre + ".npy"))
                if r["rc"] != 0 or not os.path.exists(pre + ".npy"):
                    row["error"] = paths.show("timeout" if r["timed_out"] else tail(r["stderr"] or r["stdout"]))
                    log(f"{tag}: tetcast render ({which}) FAILED: {row['error']}")
                else:
                    imgs[which] = np.load(pre + ".npy")
                rows.append(row)
                save()

            # 4. VTK, one mapper after the other
            vtk_imgs = {}
            for m in mappers:
                pre = os.path.join(work, "vtk", f"{mname}_{m}_{W}x{H}")
                cmd = [a.vtk_python, os.path.join(a.peer_dir, "vtk_render.py"), mesh, "--mapper", m,
                       "--size", str(W), str(H), "--camera", cam, "--tf", tf, "--frames", str(a.frames),
                       "--out", pre] + thr
                log(f"{tag}: VTK {m}")
                r = run(cmd, a.timeout, cwd=work, env=env)
                j = last_json_line(r["stdout"]) if r["rc"] == 0 else None
                row = dict(base, kind="vtk", mapper=m, tool="vtk_render.py", cmd=cmd_str(cmd, paths),
                           wall_s=r["wall_s"], maxrss_bytes=r["maxrss_bytes"], others_cores=r["others_cores"], waited_s=r["waited_s"],
                           loadavg_before=r["loadavg_before"],
                           warnings=paths.show(tail(r["stderr"], 800)))
                if j is None:
                    row["error"] = paths.show(f"timeout after {a.timeout:.0f} s" if r["timed_out"]
                                              else tail(r["stderr"] or r["stdout"]))
                    log(f"{tag}: VTK {m} FAILED: {row['error']}")
                else:
                    for k in ("mesh", "png", "npy"):
                        if k in j:
                            j[k] = paths.show(j[k])
                    row["vtk"] = j
                    if os.path.exists(pre + ".npy"):
                        vtk_imgs[m] = np.load(pre + ".npy")
                    log(f"{tag}: VTK {m} frame {j['frame_s_median']:.3f} s, setup {j['setup_s']:.2f} s")
                rows.append(row)
                save()

            # 4b. the exact mappers again (image only, no timed frames) with the union TF
            for m in [x for x in ("bunyk", "zsweep") if x in mappers] if tfu else []:
                pre = os.path.join(work, "vtk", f"{mname}_{m}_{W}x{H}_uniontf")
                cmd = [a.vtk_python, os.path.join(a.peer_dir, "vtk_render.py"), mesh, "--mapper", m,
                       "--size", str(W), str(H), "--camera", cam, "--tf", tfu, "--frames", "0",
                       "--out", pre] + thr
                log(f"{tag}: VTK {m}, union TF (image only)")
                r = run(cmd, a.timeout, cwd=work, env=env, measure=False)
                j = last_json_line(r["stdout"]) if r["rc"] == 0 else None
                row = dict(base, kind="vtk_union", mapper=m, tool="vtk_render.py", cmd=cmd_str(cmd, paths),
                           wall_s=r["wall_s"], loadavg_before=r["loadavg_before"], others_cores=r["others_cores"])
                if j is None or not os.path.exists(pre + ".npy"):
                    row["error"] = paths.show(f"timeout after {a.timeout:.0f} s" if r["timed_out"]
                                              else tail(r["stderr"] or r["stdout"]))
                    log(f"{tag}: VTK {m} union TF FAILED: {row['error']}")
                else:
                    row["setup_s"] = j.get("setup_s")
                    row["alpha_mean"] = j.get("alpha_mean")
                    vtk_imgs[m + "+utf"] = np.load(pre + ".npy")
                rows.append(row)
                save()

            # 5. agreement + side-by-side image
            if "centre" in imgs and "corners" in imgs:
                c, g = imgs["centre"], imgs["corners"]
                for ref in [m for m in ("bunyk", "bunyk+utf", "zsweep", "zsweep+utf", "pt", "resample-fp")
                            if m in vtk_imgs]:
                    for which in SAMPLINGS:
                        mt = metrics(sampled(c, g, which), vtk_imgs[ref])
                        rows.append(dict(base, kind="accuracy", ref=ref, sampling=which, **mt))
                for x, y in (("zsweep", "bunyk"), ("zsweep+utf", "bunyk+utf"), ("bunyk+utf", "bunyk"),
                             ("pt", "bunyk+utf"), ("resample-fp", "bunyk+utf")):
                    if x in vtk_imgs and y in vtk_imgs:
                        rows.append(dict(base, kind="vtk_vs_vtk", a=x, b=y, **metrics(vtk_imgs[x], vtk_imgs[y])))
                if "bunyk" in vtk_imgs:
                    ll = sampled(c, g, "LL")
                    b = vtk_imgs["bunyk"]
                    bu = vtk_imgs.get("bunyk+utf", b)
                    diff = np.clip(4.0 * np.abs(ll[..., :3] - bu[..., :3]).max(axis=2, keepdims=True), 0, 1)
                    sep = np.full((H, 4, 3), 255, np.uint8)
                    side = np.concatenate([to8(c[..., :3]), sep, to8(b[..., :3]), sep, to8(bu[..., :3]), sep,
                                           to8(np.repeat(diff, 3, axis=2))], axis=1)
                    sp = os.path.join(work, "img", f"{tag}_tetcast_bunyk_diff.png")
                    write_png(sp, side)
                    rows.append(dict(base, kind="side_by_side", png=paths.show(sp)))
                save()
    return rows


# ----------------------------------------------------------------------------- report
def f(x, fmt="{:.3f}"):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return fmt.format(x)


def machine_info():
    info = dict(nproc=os.cpu_count(), kernel=platform.release(), python=platform.python_version(),
                numpy=np.__version__)
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in out.splitlines():
            k, _, v = line.partition(":")
            if k.strip() in ("Model name", "Hypervisor vendor", "Thread(s) per core", "L2 cache", "L3 cache"):
                info[k.strip()] = v.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        with open("/proc/meminfo") as fh:
            info["mem_total_gib"] = int(fh.readline().split()[1]) / 1024 ** 2
    except OSError:
        pass
    try:
        with open("/etc/os-release") as fh:
            for line in fh:
                if line.startswith("PRETTY_NAME="):
                    info["os"] = line.split("=", 1)[1].strip().strip('"')
    except OSError:
        pass
    return info


def git_info():
    def g(*args):
        try:
            p = subprocess.run(["git", "-C", REPO, *args], capture_output=True, text=True, timeout=20)
            return p.stdout.strip() if p.returncode == 0 else None
        except (OSError, subprocess.SubprocessError):
            return None
    st = g("status", "--porcelain", "--untracked-files=no", "--", "src", "Cargo.toml", "Cargo.lock")
    un = g("status", "--porcelain", "--", "src")
    return dict(commit=g("rev-parse", "HEAD"), subject=g("log", "-1", "--format=%s"),
                dirty_src=bool(st) or bool(un), dirty_files=len((un or "").splitlines()))


def report(data, out_path, paths):
    meta, rows = data["meta"], data["rows"]
    mi, gi = meta["machine"], meta["git"]
    vt = [r for r in rows if r.get("kind") == "vtk" and "vtk" in r]
    tc = {(r["mesh_name"], r["width"]): r for r in rows if r.get("kind") == "tetcast"}
    vk = {(r["mesh_name"], r["width"], r["mapper"]): r for r in rows if r.get("kind") == "vtk"}
    acc = [r for r in rows if r.get("kind") == "accuracy" and "mean" in r]
    keys = []
    for r in rows:
        k = (r.get("mesh_name"), r.get("width"))
        if r.get("kind") in ("tetcast", "vtk") and k not in keys:
            keys.append(k)
    mappers = meta.get("mappers", [])
    v0 = vt[0]["vtk"] if vt else {}
    L = []
    A = L.append
    A("# Performance: tetcast vs VTK's unstructured-grid volume mappers")
    A("")
    A(f"Generated by `tools/bench_vs_vtk.py` on {meta['started']} (finished {meta.get('finished', '?')}). "
      "Do not edit the tables by hand: rerun the script (or `--from-json` to rewrite this file from "
      "the saved numbers). Only the notes section at the end is kept across reruns.")
    A("")
    A("```sh")
    A(meta["command"])
    A("```")
    A("")
    A("Placeholders in the commands: `$PEER` is the `--peer-dir` folder (a scratch copy of "
      "`../shared/peer`, where the peer's `make_meshes.py` wrote the meshes), `$MESHES` the `--mesh-dir` "
      "folder when it is not `$PEER/meshes`, `$VTK_PYTHON` the Python of a virtual environment with the "
      "peer's packages (`vtk==9.7.*`, numpy, ...), `$WORK` the work folder when it is outside the repository. "
      "Other paths are relative to the repository root.")
    A("")
    A("## Machine and versions")
    A("")
    A(f"- CPU: {mi.get('Model name', '?')}, `nproc` = {mi.get('nproc')}, "
      f"{mi.get('Thread(s) per core', '?')} thread(s) per core, hypervisor {mi.get('Hypervisor vendor', 'none')}; "
      f"{f(mi.get('mem_total_gib'), '{:.0f}')} GiB RAM; {mi.get('os', '?')}, Linux {mi.get('kernel')}.")
    A(f"- tetcast: `{meta.get('tetcast_version', '?')}`, git commit `{(gi.get('commit') or '?')[:12]}` "
      f"(\"{gi.get('subject') or '?'}\")"
      + (f", **built from a working tree with uncommitted changes under src/** ({gi.get('dirty_files')} "
         "changed or new files), so the commit alone does not reproduce the binary" if gi.get("dirty_src") else "")
      + f". Binary `{meta.get('tetcast_shown')}` (`cargo build --release`), modified "
      f"{meta.get('tetcast_mtime', '?')}, sha256 `{(meta.get('tetcast_sha256') or '?')[:16]}`; the run used a copy "
      f"of it taken at the start (`{meta.get('tetcast_snapshot', '?')}`), so rebuilds during the run did not "
      "change it.")
    if v0:
        A(f"- VTK {v0.get('vtk_version')} (PyPI wheel), render window `{v0.get('render_window')}`, OpenGL "
          f"`{v0.get('gl_renderer')}`, vtkSMPTools backend `{v0.get('smp_backend')}`. Python {mi.get('python')}, "
          f"numpy {mi.get('numpy')}.")
    thr = sorted({str(r['bench']['threads']) for r in rows if r.get('kind') == 'tetcast' and 'bench' in r})
    A(f"- Threads: tetcast {', '.join(thr) or '?'} (rayon, all cores); bunyk and resample-fp: vtkMultiThreader "
      "(VTK default = cores); zsweep: 1; pt: Mesa llvmpipe (default = cores).")
    A(f"- Frames: {meta['frames']} timed frames after one untimed first frame, for both; the camera orbits "
      "0.5 degrees per frame about the view-up axis (tetcast: through the mesh centre; VTK: `Azimuth`, about "
      "the focal point, which is the mesh centre here).")
    A("")
    # ---- load
    # Busy = other processes took CPU during the measurement. The 1-min load average is not used:
    # it lags by minutes and counts the previous measurement's own process.
    busy = [r for r in rows if r.get("kind") in ("tetcast", "vtk") and r.get("others_cores", 0) > 0.25]
    allm = [r for r in rows if r.get("kind") in ("tetcast", "vtk")]
    mx = max((r.get("others_cores", 0) for r in allm), default=0)
    A("### Machine load")
    A("")
    A(f"Before the run: load average {' '.join(f(x, '{:.2f}') for x in meta['loadavg_start'])} "
      f"(1, 5, 15 min); after: {' '.join(f(x, '{:.2f}') for x in meta.get('loadavg_end', [float('nan')] * 3))}. "
      "For every measurement the tables give the 1-minute load average just before it started (`load`) and "
      "the CPU that *other* processes used while it ran (`others`, in cores: busy CPU time of the whole "
      "machine from /proc/stat minus the measured process's own CPU time, divided by its wall time)."
      + (f" With `--wait-idle {meta['wait_idle'][0]:g}`, each measurement first waited (up to that many seconds) "
         f"for the machine's busy CPU to fall below {meta['wait_idle'][1]:g} cores over 1 s; the total wait was "
         f"{sum(r.get('waited_s', 0) for r in rows):.0f} s, and {sum(1 for r in rows if r.get('waited_s', 0) >= meta['wait_idle'][0])} "
         "measurements started busy after the full wait." if meta.get("wait_idle", [0])[0] else ""))
    A("")
    if busy:
        A(f"**The machine was busy** during {len(busy)} of {len(allm)} measurements (others > 0.25 cores; "
          f"the worst: {mx:.2f} of {mi.get('nproc')} cores used by other processes). Other "
          "engineers' builds, tests and fuzzers share these cores, so those timings are pessimistic for "
          "whichever program was measured; compare rows with similar `others` values.")
    else:
        A(f"The machine was quiet: other processes used at most {mx:.2f} cores during any measurement "
          "(the `load` column lags by minutes and includes the previous measurement's own process).")
    A("")
    A("## Commands")
    A("")
    A("Per mesh and size, in this order, each a separate process with a timeout, never two at once "
      "(the exact command lines for every figure are in the appendix):")
    A("")
    A("```sh")
    A("$VTK_PYTHON $PEER/to_tetcast_scene.py $PEER/camera.json $PEER/tf.json W H > scene_WxH.json")
    A("target/release/tetcast bench MESH.vtu --scene scene_WxH.json --frames N --json")
    A("target/release/tetcast render MESH.vtu --scene scene_WxH.json -o t.png --raw t.npy --stats")
    A("target/release/tetcast render MESH.vtu --scene scene_WxH_corners.json -o c.png --raw c.npy --stats")
    A("$VTK_PYTHON $PEER/vtk_render.py MESH.vtu --mapper M --size W H --camera $PEER/camera.json "
      "--tf $PEER/tf.json --frames N --out PREFIX     # M = " + ", ".join(mappers))
    A("```")
    A("")
    A("What the columns mean:")
    A("")
    A("- **tetcast setup s**: `Mesh::from_raw` (validation, adjacency, boundary BVH), *without* reading the file "
      "(`read s`, separate) and without any frame. **VTK setup s**: mapper construction plus the first "
      "`Render()` + glFinish, i.e. it *includes one frame* (and for resample-fp the single-threaded 128^3 "
      "resampling); reading the .vtu is separate there too. So the setup columns are not like for like; "
      "**first image s** puts them on one footing: tetcast read + setup + one frame (median), VTK read + setup.")
    A("- **frame s**: median of the timed frames. **Mrays/s** = W*H / frame s / 1e6 (every pixel counts, hit "
      "or not). **speed-up** = VTK frame s / tetcast frame s (or first image s), > 1 means tetcast is faster.")
    A("- **ns/crossing/thread** = frame s x threads / tet crossings per frame. **bytes/tet**: tetcast's walk "
      "structures + BVH per tet, as `tetcast bench` counts them. **peak RSS**: tetcast's VmHWM from `bench`; "
      "for VTK the child's `ru_maxrss` (Python + VTK + mesh + image). **lost rays**: rays the walk gave up on.")
    A("")
    A("## Speed")
    A("")
    meshes = []
    for (mn, w) in keys:
        if mn not in meshes:
            meshes.append(mn)
    for mn in meshes:
        ks = [k for k in keys if k[0] == mn]
        tets = next((tc[k]["bench"]["tets"] for k in ks if k in tc and "bench" in tc[k]), None)
        A(f"### {mn} ({tets if tets is not None else '?'} tets)")
        A("")
        A("| image | renderer | read s | setup s | frame s | Mrays/s | first image s | speed-up (frame) | "
          "speed-up (first image) | peak RSS MB | load | others |")
        A("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for k in ks:
            t = tc.get(k)
            tb = t.get("bench") if t else None
            t_first = (tb["read_s"] + tb["setup_s"] + tb["frame_s"]) if tb else None
            if tb:
                A(f"| {k[1]}x{k[1]} | **tetcast** | {tb['read_s']:.3f} | {tb['setup_s']:.3f} | {tb['frame_s']:.4f} | "
                  f"{tb['mrays_s']:.3f} | {t_first:.3f} | 1 | 1 | {tb['peak_rss_bytes'] / 1e6:.0f} | "
                  f"{t['loadavg_before'][0]:.2f} | {t['others_cores']:.2f} |")
            elif t:
                A(f"| {k[1]}x{k[1]} | **tetcast** | FAILED: {str(t.get('error', '')).splitlines()[-1][:80]} "
                  "| | | | | | | | | |")
            for m in mappers:
                r = vk.get((k[0], k[1], m))
                if r is None:
                    continue
                if "vtk" not in r:
                    A(f"| {k[1]}x{k[1]} | VTK {m} | FAILED: {str(r.get('error', '')).splitlines()[-1][:80]} "
                      "| | | | | | | | | |")
                    continue
                v = r["vtk"]
                v_first = v["read_s"] + v["setup_s"]
                su = v["frame_s_median"] / tb["frame_s"] if tb else None
                sf = v_first / t_first if tb else None
                A(f"| {k[1]}x{k[1]} | VTK {m} | {v['read_s']:.3f} | {v['setup_s']:.2f} | {v['frame_s_median']:.3f} | "
                  f"{v['Mrays_s']:.3f} | {v_first:.2f} | {f(su, '{:.1f}')}x | {f(sf, '{:.1f}')}x | "
                  f"{r['maxrss_bytes'] / 1e6:.0f} | {r['loadavg_before'][0]:.2f} | {r['others_cores']:.2f} |")
        A("")
    A("### tetcast details")
    A("")
    A("| mesh | tets | image | frame s | Mrays/s | crossings/ray | ns/crossing/thread | bytes/tet | peak RSS MB | "
      "lost rays | degenerate resolved | threads |")
    A("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for k in keys:
        t = tc.get(k)
        if not t or "bench" not in t:
            continue
        b = t["bench"]
        A(f"| {k[0]} | {b['tets']} | {k[1]}x{k[1]} | {b['frame_s']:.4f} | {b['mrays_s']:.3f} | "
          f"{b['crossings'] / max(b['rays'], 1):.2f} | {b['ns_per_crossing']:.1f} | {b['bytes_per_tet']:.1f} | "
          f"{b['peak_rss_bytes'] / 1e6:.1f} | {b['lost_rays']} | {b['degenerate_resolved']} | {b['threads']} |")
    A("")
    A("### Summary: seconds per frame and tetcast's speed-up")
    A("")
    A("| mesh | image | tetcast | " + " | ".join(f"VTK {m}" for m in mappers) + " | "
      + " | ".join(f"vs {m}" for m in mappers) + " |")
    A("|---|---|---:|" + "---:|" * (2 * len(mappers)))
    for k in keys:
        t = tc.get(k)
        tf_ = t["bench"]["frame_s"] if t and "bench" in t else None
        cells, ratios = [], []
        for m in mappers:
            r = vk.get((k[0], k[1], m))
            vf = r["vtk"]["frame_s_median"] if r and "vtk" in r else None
            cells.append(f(vf))
            ratios.append(f"{vf / tf_:.1f}x" if vf and tf_ else "n/a")
        A(f"| {k[0]} | {k[1]}x{k[1]} | {f(tf_, '{:.4f}')} | " + " | ".join(cells) + " | " + " | ".join(ratios) + " |")
    A("")
    # ---- accuracy
    refname = {"bunyk": "bunyk, tf.json", "bunyk+utf": "bunyk, union TF", "zsweep": "zsweep, tf.json",
               "zsweep+utf": "zsweep, union TF", "pt": "pt", "resample-fp": "resample-fp"}

    def get(k, ref, s):
        return next((x for x in acc if (x["mesh_name"], x["width"]) == k and x["ref"] == ref
                     and x["sampling"] == s), None)

    A("## Accuracy: tetcast vs VTK")
    A("")
    A("Float RGBA images (premultiplied RGB over black, 0..1; VTK's are 8-bit, so differences below about "
      "2/255 = 0.008 are quantisation). Statistics over the pixels covered by either image (alpha > 1/255).")
    A("")
    A("- **Sampling.** *centre*: tetcast's own image (rays through pixel centres). *LL corner*: tetcast sampled "
      "at the lower-left corner of every pixel, which is where Bunyk casts its rays: tetcast renders a "
      "(W+1)x(H+1) image with tan(fov/2) scaled by (H+1)/H, whose pixel centres are exactly the pixel corners of "
      "the WxH image, and the WxH window of lower-left corners is cut out of it. Every sample is an exact ray, "
      "no interpolation. The other three corners are the other windows; the sampling table below compares all "
      "five, so the claim that Bunyk uses lower-left corners is measured, not assumed.")
    A("- **Transfer function.** *tf.json*: VTK given the peer's `tf.json` as is (what every timing above used). "
      "*union TF*: the same function, with its colour part written out at the union of the colour and opacity "
      f"breakpoints (`{meta.get('tf_union') or 'n/a'}`, image-only runs with `--frames 0`). The two are "
      "mathematically identical and tetcast's scene is the same for both (the peer's `to_tetcast_scene.py` "
      "merges the breakpoints already), but VTK's unstructured integrators only use the *colour* breakpoints "
      "(plus the first opacity point and the data range ends) and interpolate opacity linearly between them: "
      "in `vtkPartialPreIntegrationTransferFunction::GetTransferFunction` (VTK's "
      "`Rendering/Volume/vtkUnstructuredGridPartialPreIntegration.cxx`) the loop over the opacity points stops "
      "at `function_range[0]`, i.e. after the first point. tf.json's opacity breakpoints 0.1, 0.4 and 0.7 are "
      "not colour breakpoints, so with tf.json Bunyk and zsweep render the chords of a convex opacity "
      "function: too opaque everywhere (e.g. opacity 0.014 instead of 0 at s = 0.1). The union-TF rows are "
      "therefore the fair accuracy comparison; the tf.json rows show what a user of VTK gets.")
    A("- `signed dA` = mean(A_tetcast - A_vtk) over covered pixels; `edge dA` = mean |dA| over the silhouette "
      "band (3x3 neighbourhood partly covered in either image); `only one` = pixels covered by one image "
      "only; `holes` = pixels where tetcast has alpha > 0.05 and VTK less than half of it (Bunyk's missing "
      "blocks on torus_tw).")
    A("")
    A("### tetcast vs Bunyk")
    A("")
    A("| mesh | image | VTK TF | tetcast sampling | mean abs dRGB | RMSE | p99 | max | mean abs dA | signed dA | "
      "edge dA | only one | holes | mean A tetcast | mean A bunyk |")
    A("|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for k in keys:
        for ref, tfl in (("bunyk", "tf.json"), ("bunyk+utf", "union")):
            for s, label in (("centre", "centre"), ("LL", "LL corner")):
                r = get(k, ref, s)
                if r is None:
                    continue
                A(f"| {k[0]} | {k[1]}x{k[1]} | {tfl} | {label} | {r['mean']:.4f} | {r['rmse']:.4f} | {r['p99']:.4f} | "
                  f"{r['max']:.4f} | {r['alpha_mean']:.4f} | {r['alpha_signed']:+.4f} | {r['edge_alpha_mean']:.4f} | "
                  f"{r['only_one']} | {r['vtk_holes']} | {r['mean_A_tetcast']:.4f} | {r['mean_A_vtk']:.4f} |")
    A("")
    A("### Brightness")
    A("")
    A("Mean premultiplied RGB and alpha over the whole image, tetcast (LL corner) / Bunyk.")
    A("")
    A("| mesh | image | tetcast R G B | bunyk tf.json R G B | ratio R G B | ratio A | bunyk union R G B | "
      "ratio R G B | ratio A |")
    A("|---|---|---|---|---|---:|---|---|---:|")

    def ratios(r):
        tr, vr = r["mean_rgb_tetcast"], r["mean_rgb_vtk"]
        return (" ".join(f"{x:.4f}" for x in vr), " ".join(f(a_ / b_ if b_ else None) for a_, b_ in zip(tr, vr)),
                f(r["mean_A_tetcast"] / r["mean_A_vtk"] if r["mean_A_vtk"] else None))
    for k in keys:
        r, ru = get(k, "bunyk", "LL"), get(k, "bunyk+utf", "LL")
        if r is None:
            continue
        cells = " | ".join(ratios(r))
        cu = " | ".join(ratios(ru)) if ru else "n/a | n/a | n/a"
        A(f"| {k[0]} | {k[1]}x{k[1]} | {' '.join(f'{x:.4f}' for x in r['mean_rgb_tetcast'])} | {cells} | {cu} |")
    A("")
    A("### Which sample position matches VTK's exact mappers")
    A("")
    A("tetcast sampled at the pixel centre and at each of the four pixel corners, against Bunyk and zsweep: "
      "mean |dRGB| / edge-band mean |dA| / pixels covered by one image only. The smallest numbers show where "
      "VTK's rays go; the union-TF rows are the telling ones (with tf.json the TF error dominates).")
    A("")
    A("| mesh | image | VTK | " + " | ".join(SAMPLINGS) + " |")
    A("|---|---|---|" + "---|" * len(SAMPLINGS))
    for k in keys:
        for ref in ("bunyk+utf", "bunyk", "zsweep+utf", "zsweep"):
            cells = []
            for s in SAMPLINGS:
                r = get(k, ref, s)
                cells.append(f"{r['mean']:.4f} / {r['edge_alpha_mean']:.4f} / {r['only_one']}" if r else "n/a")
            if any(c != "n/a" for c in cells):
                best = min(SAMPLINGS, key=lambda s_: get(k, ref, s_)["mean"] if get(k, ref, s_) else 9)
                cells = [f"**{c}**" if s_ == best else c for c, s_ in zip(cells, SAMPLINGS)]
                A(f"| {k[0]} | {k[1]}x{k[1]} | {refname[ref]} | " + " | ".join(cells) + " |")
    A("")
    vv = [r for r in rows if r.get("kind") == "vtk_vs_vtk" and "mean" in r]
    if vv:
        A("### VTK against itself (baselines)")
        A("")
        A("| mesh | image | A vs B | mean abs dRGB | p99 | max | mean abs dA | signed dA (A - B) |")
        A("|---|---|---|---:|---:|---:|---:|---:|")
        for r in vv:
            A(f"| {r['mesh_name']} | {r['width']}x{r['height']} | {refname[r['a']]} vs {refname[r['b']]} | "
              f"{r['mean']:.4f} | {r['p99']:.4f} | {r['max']:.4f} | {r['alpha_mean']:.4f} | {r['alpha_signed']:+.4f} |")
        A("")
    other = [x for x in ("pt", "resample-fp") if any(r["ref"] == x for r in acc)]
    if other:
        A("### tetcast vs the approximate VTK paths (for context)")
        A("")
        A("tetcast centre sampling. pt approximates each tet's integral, resample-fp works on 128^3 voxels; "
          "neither has the TF-breakpoint problem (pt builds its own table, resample-fp samples the TF at 256 "
          "points).")
        A("")
        A("| mesh | image | VTK | mean abs dRGB | p99 | mean abs dA | signed dA | mean A tetcast | mean A VTK |")
        A("|---|---|---|---:|---:|---:|---:|---:|---:|")
        for k in keys:
            for ref in other:
                r = get(k, ref, "centre")
                if r:
                    A(f"| {k[0]} | {k[1]}x{k[1]} | {ref} | {r['mean']:.4f} | {r['p99']:.4f} | {r['alpha_mean']:.4f} | "
                      f"{r['alpha_signed']:+.4f} | {r['mean_A_tetcast']:.4f} | {r['mean_A_vtk']:.4f} |")
        A("")
    sbs = [r for r in rows if r.get("kind") == "side_by_side"]
    if sbs:
        A("Side-by-side images (tetcast centre | Bunyk tf.json | Bunyk union TF | 4 x max-channel |dRGB| of "
          "LL-corner tetcast vs Bunyk union TF), in the work folder, not committed:")
        A("")
        for r in sbs:
            A(f"- {r['mesh_name']} {r['width']}x{r['height']}: `{r['png']}`")
        A("")
    # ---- failures and warnings
    errs = [r for r in rows if "error" in r or r.get("kind") == "skipped"]
    if errs:
        A("## Failures and skipped measurements")
        A("")
        for r in errs:
            A(f"- {r.get('mesh_name')} {r.get('width', '')}: {r.get('tool', r.get('kind'))} "
              f"{r.get('mapper', '')}: {str(r.get('error', r.get('reason', ''))).splitlines()[-1][:200]}")
        A("")
    warn = [r for r in rows if r.get("kind") in ("vtk", "tetcast_render") and r.get("warnings")]
    if warn:
        A("## Warnings printed by the renderers")
        A("")
        seen = set()
        for r in warn:
            w = ANSI.sub("", r["warnings"]).strip().splitlines()
            key = (r["mesh_name"], r.get("mapper", "tetcast"), w[-1][:80] if w else "")
            if key in seen:
                continue
            seen.add(key)
            A(f"- {r['mesh_name']} {r['width']}, {r.get('mapper', 'tetcast ' + r.get('sampling', ''))}: "
              f"`{w[-1][:200] if w else ''}`" + (f" ({len(w)} lines)" if len(w) > 1 else ""))
        A("")
    # ---- notes (kept)
    A("## Notes")
    A("")
    A(NOTES_BEGIN)
    A(data.get("notes") or "(hand-written observations go here; the script keeps this block when it rewrites the file)")
    A(NOTES_END)
    A("")
    # ---- appendix
    A("## Appendix: the command behind every figure")
    A("")
    for k in keys:
        A(f"**{k[0]} {k[1]}x{k[1]}**")
        A("")
        A("```sh")
        t = tc.get(k)
        if t:
            A(t.get("scene_cmd", ""))
        for r in rows:
            if (r.get("mesh_name"), r.get("width")) == k and r.get("kind") in ("tetcast", "tetcast_render", "vtk",
                                                                                  "vtk_union"):
                A(r["cmd"])
        A("```")
        A("")
    text = "\n".join(L)
    os.makedirs(os.path.dirname(os.path.abspath(out_path)), exist_ok=True)
    with open(out_path, "w") as fh:
        fh.write(text)


def old_notes(path):
    try:
        with open(path) as fh:
            s = fh.read()
    except OSError:
        return None
    i, j = s.find(NOTES_BEGIN), s.find(NOTES_END)
    if i < 0 or j < i:
        return None
    return s[i + len(NOTES_BEGIN):j].strip("\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--peer-dir", default=os.path.join(REPO, "..", "shared", "peer"),
                    help="the VTK peer folder (default ../shared/peer from the repository root)")
    ap.add_argument("--mesh-dir", default=None, help="where the .vtu meshes are (default PEER/meshes)")
    ap.add_argument("--meshes", nargs="+", default=None,
                    help=f"mesh names in --mesh-dir, or .vtu paths (default {' '.join(DEFAULT_MESHES)})")
    ap.add_argument("--sizes", nargs="+", type=int, default=None, help="square image sizes (default 512 1024)")
    ap.add_argument("--frames", type=int, default=None, help="timed frames per measurement (default 3)")
    ap.add_argument("--quick", action="store_true", help="sphere_10k and torus_tw at 512 only, 2 frames")
    ap.add_argument("--zsweep", action="store_true", help="also run VTK's zsweep mapper (slow, single thread)")
    ap.add_argument("--no-union-tf", dest="union_tf", action="store_false",
                    help="skip the extra image-only bunyk/zsweep runs with the union-breakpoint TF")
    ap.add_argument("--mappers", nargs="+", default=["bunyk", "pt", "resample-fp"], help="VTK mappers")
    ap.add_argument("--threads", type=int, default=0, help="threads for tetcast and bunyk/resample-fp (0 = default)")
    ap.add_argument("--tetcast", default=os.path.join(REPO, "target", "release", "tetcast"))
    ap.add_argument("--vtk-python", default=sys.executable, help="Python with vtk for the peer's scripts")
    ap.add_argument("--timeout", type=float, default=1800, help="seconds per subprocess")
    ap.add_argument("--wait-idle", type=float, default=0.0, metavar="S",
                    help="before each measurement wait up to S seconds for the machine to go quiet (default 0: don't)")
    ap.add_argument("--idle-cores", type=float, default=0.3,
                    help="'quiet' for --wait-idle: busy CPU below this many cores over 1 s (default 0.3)")
    ap.add_argument("--work", default=os.path.join(REPO, "target", "bench_vs_vtk"),
                    help="folder for scenes, images and results.json (default target/bench_vs_vtk)")
    ap.add_argument("--out", default=os.path.join(REPO, "docs", "performance.md"))
    ap.add_argument("--from-json", default=None, help="only rewrite --out from a saved results.json")
    a = ap.parse_args()

    a.peer_dir = os.path.abspath(a.peer_dir)
    a.mesh_dir = os.path.abspath(a.mesh_dir or os.path.join(a.peer_dir, "meshes"))
    a.work = os.path.abspath(a.work)
    a.tetcast = os.path.abspath(a.tetcast)
    a.vtk_python = os.path.abspath(a.vtk_python) if os.sep in a.vtk_python else a.vtk_python
    if a.quick:
        a.meshes = a.meshes or QUICK_MESHES
        a.sizes = a.sizes or [512]
        a.frames = a.frames or 2
    a.meshes = a.meshes or DEFAULT_MESHES
    a.sizes = a.sizes or [512, 1024]
    a.frames = a.frames or 3

    paths = Paths()
    if os.path.isabs(a.vtk_python):
        paths.add(a.vtk_python, "$VTK_PYTHON")
    paths.add(a.mesh_dir, "$MESHES" if a.mesh_dir != os.path.join(a.peer_dir, "meshes") else "$PEER/meshes")
    paths.add(a.peer_dir, "$PEER")
    if not a.work.startswith(REPO + os.sep):
        paths.add(a.work, "$WORK")
    paths.add(REPO, ".")

    if a.from_json:
        with open(a.from_json) as fh:
            data = json.load(fh)
        data["notes"] = old_notes(a.out)
        report(data, a.out, paths)
        print(paths.show(os.path.abspath(a.out)))
        return

    for p, what in ((a.tetcast, "tetcast binary (cargo build --release)"),
                    (os.path.join(a.peer_dir, "vtk_render.py"), "peer's vtk_render.py (--peer-dir)")):
        if not os.path.exists(p):
            raise SystemExit(f"missing {what}: {p}")
    os.makedirs(a.work, exist_ok=True)
    WAIT_IDLE["max_s"], WAIT_IDLE["cores"] = a.wait_idle, a.idle_cores
    # Snapshot the binary: other people's `cargo build` during a long run must not swap it under us.
    import hashlib
    import shutil
    snap = os.path.join(a.work, "tetcast-snapshot")
    shown_bin = paths.show(a.tetcast)
    bin_mtime = datetime.datetime.fromtimestamp(os.path.getmtime(a.tetcast)).astimezone().isoformat(
        timespec="seconds")
    shutil.copy2(a.tetcast, snap)
    with open(snap, "rb") as fh:
        bin_sha = hashlib.sha256(fh.read()).hexdigest()
    a.tetcast = snap
    argv = [paths.show(os.path.abspath(sys.argv[0]))] + [paths.show(x) for x in sys.argv[1:]]
    shown_py = paths.show(sys.executable) if os.path.isabs(sys.executable) else sys.executable
    ver = run([a.tetcast, "--version"], 60, measure=False)
    meta = dict(
        started=datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        command=" ".join([shown_py if shown_py.startswith("$") else "python3"] + [quote(x) for x in argv]),
        machine=machine_info(), git=git_info(), loadavg_start=loadavg(), frames=a.frames,
        tetcast_version=ver["stdout"].strip(), tetcast_shown=shown_bin, tetcast_mtime=bin_mtime,
        tetcast_sha256=bin_sha, tetcast_snapshot=paths.show(snap), wait_idle=[a.wait_idle, a.idle_cores],
        meshes=a.meshes, sizes=a.sizes)
    print(f"load average at start: {meta['loadavg_start']}", flush=True)
    rows = measure(a, paths, meta)
    meta["finished"] = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    meta["loadavg_end"] = loadavg()
    data = dict(meta=meta, rows=rows)
    with open(os.path.join(a.work, "results.json"), "w") as fh:
        json.dump(data, fh, indent=1)
    data["notes"] = old_notes(a.out)
    report(data, a.out, paths)
    print(f"wrote {paths.show(os.path.abspath(a.out))} and {paths.show(os.path.join(a.work, 'results.json'))}")


if __name__ == "__main__":
    main()
