// tetcast view: the page. Plain JavaScript, no library. It keeps a complete scene (the
// `--scene` schema, as GET /api/scene gives it), changes it from the controls, and asks the
// server for frames of it: POST /api/frame.png with the scene as the body, so that every
// request is self-contained (several tabs work at once). While the user drags, preview
// frames (?scale=N, N adapted so that one renders in about 60 ms) are asked for with at most
// one in flight;
// when the input stops, the scene is stored (PUT /api/scene) and the full frame is asked
// for. A newer request of this page (its ?client= id) cancels its older one on the server.
//
// Camera convention (docs/scene.md): forward = normalise(target − eye),
// right = normalise(forward × up), up' = right × forward; the image's row 0 is at the top.
"use strict";

const $ = (id) => document.getElementById(id);
const client = Math.random().toString(36).slice(2, 10);

// ---------------------------------------------------------------- vectors
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const len = (a) => Math.sqrt(dot(a, a));
const norm = (a) => { const l = len(a); return l > 0 ? mul(a, 1 / l) : a; };
// Rodrigues: `v` turned by `angle` radians about the unit `axis`.
function rotate(v, axis, angle) {
  const c = Math.cos(angle), s = Math.sin(angle);
  return add(add(mul(v, c), mul(cross(axis, v), s)), mul(axis, dot(axis, v) * (1 - c)));
}
// The camera's frame: forward, right, up' (docs/scene.md).
function frameOf(cam) {
  const f = norm(sub(cam.target, cam.eye));
  const r = norm(cross(f, cam.up));
  return { f, r, u: cross(r, f) };
}

// ---------------------------------------------------------------- state
const state = {
  scene: null,        // the scene the page shows
  initialCamera: null,
  info: null,
  steps: [],
  stepPos: 0,         // position in `steps`
  presets: [],
  colors: null,       // legend colours: [[r, g, b], …] evenly over the range
  frames: 0,          // frames shown
  fullFrames: 0,      // full (converged) frames shown
  lastFull: null,     // the last full frame, a Blob
  playing: false,
  // The preview's divisor of the image's sides (?scale=N), adapted so that a preview takes
  // about PREVIEW_MS to render: from 2 to 16.
  previewScale: 4,
};
const PREVIEW_MS = 60;
window.tetcast = state; // for scripts and tests

const clone = (x) => JSON.parse(JSON.stringify(x));
const fmt = (x) => (Math.abs(x) >= 1e4 || (Math.abs(x) < 1e-3 && x !== 0)) ? x.toExponential(3) : (+x.toPrecision(5)).toString();

function setStatus(text, error) {
  const s = $("status");
  s.textContent = text;
  s.classList.toggle("error", !!error);
}

// ---------------------------------------------------------------- requests
let seq = 0, shownSeq = -1, previewBusy = false, previewWanted = false, fullTimer = null;
let shownUrl = null, dragging = false, fullBusy = false;

function stepQuery() {
  return state.info && state.info.series ? "&step=" + state.steps[state.stepPos].index : "";
}

async function requestFrame(preview) {
  const my = ++seq;
  const url = "/api/frame.png?client=" + client + (preview ? "&scale=" + state.previewScale : "") + stepQuery();
  let r;
  try {
    r = await fetch(url, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(state.scene) });
  } catch (e) {
    setStatus("the viewer does not answer: " + e, true);
    return false;
  }
  if (r.status === 409) return false; // cancelled by our newer request
  if (!r.ok) {
    setStatus((await r.text()).trim(), true);
    return false;
  }
  const blob = await r.blob();
  if (my < shownSeq) return false; // a newer frame is already shown
  shownSeq = my;
  if (shownUrl) URL.revokeObjectURL(shownUrl);
  shownUrl = URL.createObjectURL(blob);
  $("frame").src = shownUrl;
  const ms = parseFloat(r.headers.get("X-Tetcast-Frame-Ms"));
  const rays = parseFloat(r.headers.get("X-Tetcast-Rays"));
  const w = r.headers.get("X-Tetcast-Width"), h = r.headers.get("X-Tetcast-Height");
  $("timing").textContent = `${preview ? "preview" : "full"} ${w}×${h}: ${ms.toFixed(1)} ms, ${(rays / (ms / 1e3) / 1e6).toFixed(2)} Mrays/s`;
  state.frames++;
  if (preview && isFinite(ms)) {
    // Render time goes with the number of pixels, 1/scale²: aim at PREVIEW_MS.
    const k = Math.sqrt(ms / PREVIEW_MS);
    if (k > 1.3 || k < 0.6) state.previewScale = Math.max(2, Math.min(16, Math.round(state.previewScale * k)));
  }
  if (!preview) {
    state.fullFrames++;
    state.lastFull = blob;
    setStatus("converged frame" + (state.info.series ? ` of step ${state.steps[state.stepPos].index}` : ""));
  } else {
    setStatus("preview…");
  }
  document.body.dataset.frames = state.frames;
  document.body.dataset.fullFrames = state.fullFrames;
  return true;
}

async function pumpPreview() {
  if (previewBusy || !previewWanted) return;
  previewWanted = false;
  previewBusy = true;
  await requestFrame(true);
  previewBusy = false;
  if (previewWanted) pumpPreview();
}

async function putScene() {
  const r = await fetch("/api/scene", { method: "PUT", headers: { "Content-Type": "application/json" }, body: JSON.stringify(state.scene) });
  if (!r.ok) {
    setStatus((await r.text()).trim(), true);
    return false;
  }
  return true;
}

async function full() {
  fullTimer = null;
  if (dragging) { fullTimer = setTimeout(full, 150); return; }
  fullBusy = true;
  if (await putScene()) await requestFrame(false);
  fullBusy = false;
}

// The scene changed: a preview now (one in flight at most), the full frame when input stops.
function changed() {
  previewWanted = true;
  pumpPreview();
  if (fullTimer) clearTimeout(fullTimer);
  fullTimer = setTimeout(full, 300);
}

// ---------------------------------------------------------------- camera
function orbit(dx, dy) {
  const cam = state.scene.camera;
  const { r, u } = frameOf(cam);
  const axisYaw = norm(cam.up);
  let off = sub(cam.eye, cam.target);
  const yaw = -dx * 0.008, pitch = -dy * 0.008;
  off = rotate(off, axisYaw, yaw);
  const r2 = rotate(r, axisYaw, yaw);
  let up2 = rotate(u, axisYaw, yaw);
  off = rotate(off, r2, pitch);
  up2 = rotate(up2, r2, pitch);
  cam.eye = add(cam.target, off);
  cam.up = up2;
}

// World units per displayed pixel at the target.
function worldPerPixel() {
  const cam = state.scene.camera, img = $("frame");
  // The image is fitted into its box keeping its aspect: its displayed height in pixels.
  const { width: w, height: h } = state.scene.image;
  const fit = Math.min((img.clientWidth || w) / w, (img.clientHeight || h) / h);
  const hPx = h * fit;
  if (cam.projection === "orthographic") return cam.height / hPx;
  const fov = (cam.fov_y_deg || 30) * Math.PI / 180;
  return 2 * len(sub(cam.eye, cam.target)) * Math.tan(fov / 2) / hPx;
}

function pan(dx, dy) {
  const cam = state.scene.camera;
  const { r, u } = frameOf(cam);
  const s = worldPerPixel();
  const d = add(mul(r, -dx * s), mul(u, dy * s));
  cam.eye = add(cam.eye, d);
  cam.target = add(cam.target, d);
}

function zoom(deltaY) {
  const cam = state.scene.camera;
  const k = Math.exp(Math.max(-200, Math.min(200, deltaY)) * 0.0015);
  if (cam.projection === "orthographic") cam.height *= k;
  else cam.eye = add(cam.target, mul(sub(cam.eye, cam.target), k));
}

function setupMouse() {
  const box = $("frame-box");
  let last = null, mode = null;
  box.addEventListener("contextmenu", (e) => e.preventDefault());
  box.addEventListener("pointerdown", (e) => {
    last = [e.clientX, e.clientY];
    mode = e.button === 2 || e.shiftKey ? "pan" : "orbit";
    dragging = true;
    box.classList.add("dragging");
    box.setPointerCapture(e.pointerId);
  });
  box.addEventListener("pointermove", (e) => {
    if (!last) return;
    const dx = e.clientX - last[0], dy = e.clientY - last[1];
    last = [e.clientX, e.clientY];
    if (dx === 0 && dy === 0) return;
    if (mode === "pan") pan(dx, dy); else orbit(dx, dy);
    changed();
  });
  const end = () => { last = null; dragging = false; box.classList.remove("dragging"); };
  box.addEventListener("pointerup", end);
  box.addEventListener("pointercancel", end);
  box.addEventListener("wheel", (e) => { e.preventDefault(); zoom(e.deltaY); changed(); }, { passive: false });
}

// ---------------------------------------------------------------- transfer function
// The editor works on two forms: a preset with `range` and opacity points in data units,
// or the scene's own colours (`color`: [[s, r, g, b], …]) with opacity points.
function tfRange() {
  const tf = state.scene.transfer_function;
  if (tf.range) return tf.range.slice();
  if (tf.color) return [tf.color[0][0], tf.color[tf.color.length - 1][0]];
  return [0, 1];
}

// Bring the scene's transfer function to one of the editor's forms.
function normaliseTf() {
  const tf = state.scene.transfer_function;
  if (tf.points) {
    tf.color = tf.points.map((p) => [p[0], p[1], p[2], p[3]]);
    tf.opacity = tf.points.map((p) => [p[0], p[4]]);
    delete tf.points;
  }
  const [lo, hi] = tfRange();
  let op = tf.opacity;
  if (tf.opacity_ramp) {
    op = [[lo, tf.opacity_ramp[0]], [hi, tf.opacity_ramp[1]]];
    delete tf.opacity_ramp;
  } else if (Array.isArray(op) && op.length && typeof op[0] === "number") {
    op = op.map((a, i) => [lo + (hi - lo) * i / (op.length - 1), a]);
  } else if (!Array.isArray(op)) {
    op = null; // a named opacity stays as it is until the curve is edited
  }
  if (op) tf.opacity = op;
}

function opacityPoints() {
  const tf = state.scene.transfer_function;
  if (Array.isArray(tf.opacity)) return tf.opacity;
  const [lo, hi] = tfRange();
  return [[lo, 0], [hi, 1]];
}

// New range: the colour points (own colours) and opacity points keep their place in it.
function setRange(lo, hi) {
  if (!(isFinite(lo) && isFinite(hi)) || hi <= lo) { setStatus("the range needs min < max", true); return; }
  const tf = state.scene.transfer_function;
  const [a, b] = tfRange();
  const map = (s) => lo + (s - a) / (b - a || 1) * (hi - lo);
  if (Array.isArray(tf.opacity)) tf.opacity = tf.opacity.map((p) => [map(p[0]), p[1]]);
  if (tf.color) tf.color = tf.color.map((p) => [map(p[0]), p[1], p[2], p[3]]);
  else tf.range = [lo, hi];
  if (typeof state.scene.isovalue === "number") state.scene.isovalue = Math.min(hi, Math.max(lo, state.scene.isovalue));
  syncControls();
  changed();
}

async function loadLegend() {
  const tf = state.scene.transfer_function;
  if (tf.preset) {
    const r = await fetch("/api/colormap?preset=" + encodeURIComponent(tf.preset));
    state.colors = r.ok ? (await r.json()).colors : null;
  } else if (tf.color) {
    const pts = tf.color, [lo, hi] = tfRange();
    state.colors = [];
    for (let i = 0; i < 64; i++) {
      const s = lo + (hi - lo) * i / 63;
      let j = 0;
      while (j < pts.length - 1 && pts[j + 1][0] < s) j++;
      const p = pts[j], q = pts[Math.min(j + 1, pts.length - 1)];
      const w = q[0] > p[0] ? Math.min(1, Math.max(0, (s - p[0]) / (q[0] - p[0]))) : 0;
      state.colors.push([1, 2, 3].map((k) => p[k] + (q[k] - p[k]) * w));
    }
  } else {
    state.colors = null;
  }
  drawTf();
}

const TF_STRIP = 18;
function tfGeom() {
  const c = $("tf");
  return { c, w: c.width, h: c.height - TF_STRIP - 4 };
}

function drawTf() {
  const { c, w, h } = tfGeom();
  const g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  const cols = state.colors || [[0.5, 0.5, 0.5]];
  for (let i = 0; i < w; i++) {
    const k = Math.min(cols.length - 1, Math.floor(i / w * cols.length));
    const [r, gg, b] = cols[k].map((v) => Math.round(255 * Math.min(1, Math.max(0, v))));
    g.fillStyle = `rgb(${r},${gg},${b})`;
    g.fillRect(i, c.height - TF_STRIP, 1, TF_STRIP);
  }
  const [lo, hi] = tfRange();
  const pts = opacityPoints();
  const xy = (p) => [(p[0] - lo) / (hi - lo) * w, (1 - p[1]) * h + 2];
  g.strokeStyle = "#eee";
  g.lineWidth = 1.5;
  g.beginPath();
  pts.forEach((p, i) => { const [x, y] = xy(p); if (i) g.lineTo(x, y); else g.moveTo(x, y); });
  g.stroke();
  g.fillStyle = "#fff";
  for (const p of pts) { const [x, y] = xy(p); g.fillRect(x - 3, y - 3, 6, 6); }
  $("legend-lo").textContent = fmt(lo);
  $("legend-hi").textContent = fmt(hi);
}

function setupTfEditor() {
  const c = $("tf");
  let drag = -1;
  const toData = (e) => {
    const rect = c.getBoundingClientRect();
    const { w, h } = tfGeom();
    const x = (e.clientX - rect.left) * c.width / rect.width, y = (e.clientY - rect.top) * c.height / rect.height;
    const [lo, hi] = tfRange();
    return [lo + Math.min(1, Math.max(0, x / w)) * (hi - lo), Math.min(1, Math.max(0, 1 - (y - 2) / h))];
  };
  const nearest = (d) => {
    const [lo, hi] = tfRange();
    let best = -1, bd = 0.05;
    opacityPoints().forEach((p, i) => {
      const dd = Math.hypot((p[0] - d[0]) / (hi - lo), p[1] - d[1]);
      if (dd < bd) { bd = dd; best = i; }
    });
    return best;
  };
  const own = () => { // the curve as points of the scene's own
    const tf = state.scene.transfer_function;
    tf.opacity = opacityPoints().map((p) => p.slice());
    return tf.opacity;
  };
  c.addEventListener("pointerdown", (e) => {
    const d = toData(e), i = nearest(d);
    if (e.shiftKey) {
      const pts = own();
      if (i >= 0 && pts.length > 2) { pts.splice(i, 1); drawTf(); changed(); }
      return;
    }
    drag = i;
    if (drag >= 0) { own(); c.setPointerCapture(e.pointerId); dragging = true; }
  });
  c.addEventListener("pointermove", (e) => {
    if (drag < 0) return;
    const pts = state.scene.transfer_function.opacity, d = toData(e);
    const lo = drag > 0 ? pts[drag - 1][0] : -Infinity, hi = drag < pts.length - 1 ? pts[drag + 1][0] : Infinity;
    pts[drag] = [Math.min(hi, Math.max(lo, d[0])), d[1]];
    if (drag === 0 || drag === pts.length - 1) pts[drag][0] = drag === 0 ? Math.min(pts[0][0], hi) : Math.max(pts[drag][0], lo);
    drawTf();
    changed();
  });
  const end = () => { drag = -1; dragging = false; };
  c.addEventListener("pointerup", end);
  c.addEventListener("pointercancel", end);
  c.addEventListener("dblclick", (e) => {
    const d = toData(e), pts = own();
    let k = pts.findIndex((p) => p[0] > d[0]);
    if (k < 0) k = pts.length;
    pts.splice(k, 0, d);
    drawTf();
    changed();
  });
}

// ---------------------------------------------------------------- controls
function fieldInfo() {
  return (state.info.fields || []).find((f) => f.name === state.scene.field);
}

// The data range of the field's rendered component (its magnitude by default).
function dataRange() {
  const fi = fieldInfo();
  if (!fi) return null;
  const c = state.scene.component;
  const r = typeof c === "number" && fi.component_ranges && fi.component_ranges[c] ? fi.component_ranges[c] : fi.range;
  if (!r || r[0] === null || r[1] === null) return null;
  return [r[0], r[1] > r[0] ? r[1] : r[0] + 1];
}

function fillSelect(sel, items, value) {
  sel.innerHTML = "";
  for (const [v, label] of items) {
    const o = document.createElement("option");
    o.value = v;
    o.textContent = label;
    sel.appendChild(o);
  }
  sel.value = value;
}

function syncControls() {
  const sc = state.scene, tf = sc.transfer_function;
  fillSelect($("field"), (state.info.fields || []).map((f) => [f.name, `${f.name} (${f.association})`]), sc.field);
  const fi = fieldInfo();
  const nc = fi ? fi.components : 1;
  $("component-label").hidden = nc <= 1;
  const comps = [["magnitude", "magnitude"]];
  for (let i = 0; i < nc; i++) comps.push([String(i), String(i)]);
  fillSelect($("component"), comps, sc.component === undefined ? "magnitude" : String(sc.component));
  $("mode").value = sc.mode || "dvr";
  const [lo, hi] = tfRange();
  $("iso-label").hidden = (sc.mode || "dvr") !== "iso";
  const iso = $("isovalue");
  iso.min = lo; iso.max = hi; iso.step = (hi - lo) / 200 || "any";
  if (typeof sc.isovalue === "number") iso.value = sc.isovalue;
  $("isovalue-out").textContent = typeof sc.isovalue === "number" ? fmt(sc.isovalue) : "";
  $("shading").checked = !!sc.shading;
  $("shadows").checked = !!sc.shadows;
  const presets = state.presets.map((p) => [p, p]);
  if (!tf.preset) presets.unshift(["", "(the scene's colours)"]);
  fillSelect($("preset"), presets, tf.preset || "");
  $("range-min").value = fmt(lo);
  $("range-max").value = fmt(hi);
  syncClips();
  drawTf();
}

const AXES = ["x", "y", "z"];
function buildClips() {
  const box = $("clips");
  const { min, max } = state.info.bounds;
  AXES.forEach((a, k) => {
    const row = document.createElement("div");
    row.className = "clip";
    row.innerHTML = `<label><input type="checkbox" id="clip-${a}"> ${a}</label>` +
      `<input type="range" id="clip-${a}-at" min="${min[k]}" max="${max[k]}" step="${(max[k] - min[k]) / 200}" value="${(min[k] + max[k]) / 2}">` +
      `<label title="keep the other side"><input type="checkbox" id="clip-${a}-flip"> flip</label>`;
    box.appendChild(row);
    for (const id of [`clip-${a}`, `clip-${a}-at`, `clip-${a}-flip`]) $(id).addEventListener("input", clipsChanged);
  });
}

function syncClips() {
  const planes = state.scene.clip_planes || [];
  AXES.forEach((a, k) => {
    const p = planes.find((q) => q.normal.every((v, i) => (i === k) === (v !== 0)));
    $(`clip-${a}`).checked = !!p;
    if (p) { $(`clip-${a}-at`).value = p.origin[k]; $(`clip-${a}-flip`).checked = p.normal[k] < 0; }
  });
}

function clipsChanged() {
  const { min, max } = state.info.bounds;
  const c = [0, 1, 2].map((k) => (min[k] + max[k]) / 2);
  const planes = [];
  AXES.forEach((a, k) => {
    if (!$(`clip-${a}`).checked) return;
    const origin = c.slice();
    origin[k] = parseFloat($(`clip-${a}-at`).value);
    const normal = [0, 0, 0];
    normal[k] = $(`clip-${a}-flip`).checked ? -1 : 1;
    planes.push({ origin, normal });
  });
  if (planes.length) state.scene.clip_planes = planes; else delete state.scene.clip_planes;
  if (!planes.length) delete state.scene.cap;
  changed();
}

function setupControls() {
  $("field").addEventListener("change", () => {
    state.scene.field = $("field").value;
    delete state.scene.component;
    const r = dataRange();
    if (r) setRange(r[0], r[1]);
    else { syncControls(); changed(); }
  });
  $("component").addEventListener("change", () => {
    const v = $("component").value;
    state.scene.component = v === "magnitude" ? "magnitude" : parseInt(v, 10);
    const r = dataRange();
    if (r) setRange(r[0], r[1]);
    else changed();
  });
  $("mode").addEventListener("change", () => {
    const m = $("mode").value;
    state.scene.mode = m;
    if (m === "iso") {
      const [lo, hi] = tfRange();
      if (typeof state.scene.isovalue !== "number") state.scene.isovalue = (lo + hi) / 2;
    } else {
      delete state.scene.isovalue;
    }
    if (m !== "dvr" && m !== "iso") { // shading and shadows are DVR's and iso's only
      delete state.scene.shadows;
      delete state.scene.shading;
    }
    syncControls();
    changed();
  });
  $("isovalue").addEventListener("input", () => {
    state.scene.isovalue = parseFloat($("isovalue").value);
    $("isovalue-out").textContent = fmt(state.scene.isovalue);
    changed();
  });
  // Shading alone: a headlight. Shadows alone: `shadows.direction`, a light from the upper
  // left of the current view. Both: that light is the shading's (directional) light, which
  // casts the shadows. Either turns a mode other than DVR and iso into DVR.
  const lighting = () => {
    const shade = $("shading").checked, shadow = $("shadows").checked;
    const { f, r, u } = frameOf(state.scene.camera);
    const light = norm(add(add(f, mul(u, -0.6)), mul(r, 0.3)));
    if ((shade || shadow) && state.scene.mode !== "iso") state.scene.mode = "dvr";
    if (shade && shadow) {
      state.scene.shading = { lights: [{ direction: light }] };
      state.scene.shadows = {};
    } else if (shade) {
      if (!state.scene.shading || state.scene.shadows) state.scene.shading = {};
      delete state.scene.shadows;
    } else if (shadow) {
      delete state.scene.shading;
      state.scene.shadows = { direction: light };
    } else {
      delete state.scene.shading;
      delete state.scene.shadows;
    }
    syncControls();
    changed();
  };
  $("shading").addEventListener("change", lighting);
  $("shadows").addEventListener("change", lighting);
  $("preset").addEventListener("change", () => {
    const name = $("preset").value;
    if (!name) return;
    const tf = state.scene.transfer_function;
    const range = tfRange();
    tf.opacity = opacityPoints().map((p) => p.slice());
    delete tf.color; delete tf.points; delete tf.file;
    tf.preset = name;
    tf.range = range;
    syncControls();
    loadLegend();
    changed();
  });
  const range = () => setRange(parseFloat($("range-min").value), parseFloat($("range-max").value));
  $("range-min").addEventListener("change", range);
  $("range-max").addEventListener("change", range);
  $("range-data").addEventListener("click", () => {
    const r = dataRange();
    if (r) setRange(r[0], r[1]);
  });
  $("reset").addEventListener("click", () => { state.scene.camera = clone(state.initialCamera); changed(); });
  $("save-png").addEventListener("click", () => {
    if (state.lastFull) download(state.lastFull, "tetcast-view.png");
  });
  $("save-scene").addEventListener("click", () => {
    const blob = new Blob([JSON.stringify(state.scene, null, 2) + "\n"], { type: "application/json" });
    download(blob, "scene.json");
    if (state.info.series) setStatus(`saved: render it with tetcast render SERIES --scene scene.json --time-step ${state.steps[state.stepPos].index} -o x.png`);
  });
  $("step").addEventListener("input", () => { state.stepPos = parseInt($("step").value, 10); stepLabel(); changed(); });
  $("play").addEventListener("click", () => {
    state.playing = !state.playing;
    $("play").textContent = state.playing ? "⏸" : "▶";
    if (state.playing) play();
  });
}

async function play() {
  while (state.playing) {
    state.stepPos = (state.stepPos + 1) % state.steps.length;
    $("step").value = state.stepPos;
    stepLabel();
    const t0 = performance.now();
    await requestFrame(false);
    const wait = 150 - (performance.now() - t0);
    if (wait > 0) await new Promise((r) => setTimeout(r, wait));
  }
}

function stepLabel() {
  const s = state.steps[state.stepPos];
  $("step-label").textContent = `step ${s.index}, t = ${fmt(s.time)}`;
}

function download(blob, name) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

// ---------------------------------------------------------------- start
async function start() {
  try {
    const [scene, info, steps, presets] = await Promise.all(
      ["/api/scene", "/api/info", "/api/steps", "/api/presets"].map((u) => fetch(u).then((r) => {
        if (!r.ok) throw new Error(u + ": " + r.status);
        return r.json();
      })));
    state.scene = scene;
    state.info = info;
    state.steps = steps.steps;
    state.presets = presets.presets;
  } catch (e) {
    setStatus("cannot load the viewer's state: " + e, true);
    return;
  }
  state.initialCamera = clone(state.scene.camera);
  normaliseTf();
  $("file").textContent = state.info.file;
  if (state.info.series && state.steps.length > 1) {
    $("time-row").hidden = false;
    $("step").max = state.steps.length - 1;
    stepLabel();
  }
  buildClips();
  setupMouse();
  setupTfEditor();
  setupControls();
  syncControls();
  loadLegend();
  await full();
}

start();
