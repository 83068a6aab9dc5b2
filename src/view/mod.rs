//! The browser viewer (`tetcast view`): a mesh or a series served over HTTP to a page that
//! turns, cuts and recolours it, with the exact renderer behind every frame.
//!
//! [`Viewer::open`] loads the data and the starting scene; [`serve`] answers requests on a
//! listener with [`http`]'s bounded server. The HTTP contract (every body of an error is one
//! line of `text/plain`):
//!
//! | request | answer |
//! |---|---|
//! | `GET /` (and `/page.js`, `/page.css`) | the page, built into the binary (no file is served from disk) |
//! | `GET /api/scene` | the current scene: complete scene-file JSON ([`crate::scene::layers`] resolved), which `tetcast render MESH --scene S` renders to the same bytes as `GET /api/frame.png` |
//! | `PUT /api/scene` | replace it (a complete or partial scene over the automatic scene, as `--scene` takes); `200` with the resolved scene, `400` with the scene's one-line error; cancels the renders of the current scene in flight |
//! | `GET /api/frame.png` | the current scene's converged frame (the bytes `tetcast render -o x.png` writes) |
//! | `POST /api/frame.png` | the frame of the scene in the body (validated as `PUT` does, not stored): each request self-contained, so several pages can view at once |
//! | `?scale=N` (1 to 16), `?preview=1` (scale 4) | the same camera at `ceil(W/N) × ceil(H/N)` pixels, one ray per pixel, every pixel traced |
//! | `?step=K` | a series' step at position `K` (one of the selected steps; default the first) |
//! | `?client=ID` | a newer frame request with the same `ID` (default: none) cancels this one, which then answers `409` |
//! | `GET /api/steps` | `{"steps": [{"index", "time"}, …]}` (one step, index 0, for a mesh) |
//! | `GET /api/info` | what `tetcast info` reports, as JSON (with each field's range, of its magnitude and of each component) |
//! | `GET /api/presets`, `GET /api/colormap?preset=NAME` | the colour-map presets; 64 colours of one over its range (for the legend) |
//!
//! Frame responses carry `X-Tetcast-Frame-Ms` (render time, milliseconds), `X-Tetcast-Rays`,
//! `X-Tetcast-Width`, `X-Tetcast-Height` and `X-Tetcast-Step`.
//!
//! Errors: an unknown path is `404`, a method the path does not take `405`, a scene or
//! query the renderer refuses (bad JSON, an image over the memory budget, an unknown field)
//! `400`, a body over 1 MiB `413`, a frame cancelled by a newer request `409`.
//!
//! Security: only requests whose `Host` header names the bound address, `localhost`,
//! `127.0.0.1` or `[::1]` with the bound port are answered (`403` otherwise: a page of
//! another site reaching the server through a DNS name of its own is refused), and so is a
//! request with an `Origin` header of another site. A scene sent to the server may not name
//! files to read (`transfer_function.file`, `surfaces`) other than the starting scene's.

pub mod http;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use serde_json::{json, Value};

use crate::base::error::{Error, Location, Result};
use crate::image::ImageFormat;
use crate::io::series::Series;
use crate::io::{LoadNote, LoadOptions};
use crate::mesh::{Component, Mesh};
use crate::render::{render, RenderOptions};
use crate::scene::auto::{AutoOptions, DataSummary};
use crate::scene::layers::SceneEdit;
use crate::scene::Scene;
use crate::text::show_path;

use http::{Request, Response};

/// The page, its script and its style, built into the binary.
const PAGE_HTML: &str = include_str!("page.html");
const PAGE_JS: &str = include_str!("page.js");
const PAGE_CSS: &str = include_str!("page.css");

/// The largest `?scale=` divisor.
pub const MAX_SCALE: u32 = 16;

/// The divisor of `?preview=1`.
pub const PREVIEW_SCALE: u32 = 4;

/// Most meshes of a series' steps kept loaded at once.
const STEP_CACHE: usize = 3;

/// What [`Viewer::open`] loads.
pub struct ViewerOptions<'a> {
    /// The mesh file or series (a `.pvd`, or with `steps`, a file with time steps).
    pub input: PathBuf,
    /// A scene file (complete or partial) over the automatic scene.
    pub scene: Option<PathBuf>,
    /// For a series: the selected steps (0-based positions) from the series' length; `None`
    /// selects all. An `Err` is the message of a selection that does not fit.
    pub steps: Option<StepSelect<'a>>,
    /// Called with the notes of loading (skipped cells, welding, the time step read).
    pub on_note: Option<crate::io::load::NoteFn<'a>>,
    /// Threads of each frame's render (`None`: one per core). Every request renders on
    /// threads of its own, so that frames of several pages share the cores instead of
    /// waiting for each other.
    pub threads: Option<usize>,
}

/// A series' steps chosen from its number of steps.
pub type StepSelect<'a> = &'a (dyn Fn(usize) -> std::result::Result<Vec<usize>, String> + Sync);

/// The data shown.
enum Data {
    /// One mesh (with its time step's time and position when the file has steps).
    Still {
        mesh: Arc<Mesh>,
        step: Option<StepTime>,
    },
    /// The selected steps of a series, read when shown.
    Series {
        series: Series,
        steps: Vec<usize>,
        /// The most recently shown steps' meshes besides step 0, newest last.
        cache: Mutex<Vec<CachedStep>>,
        /// Step 0, which fixes the scene (a colour map without a range is fitted to the
        /// field's range on it, as `render` of a series does).
        mesh0: Arc<Mesh>,
    },
}

/// A step's time and its position in the series.
#[derive(Debug, Clone, Copy)]
struct StepTime {
    time: f64,
    index: usize,
}

/// A loaded step of a series.
struct CachedStep {
    index: usize,
    mesh: Arc<Mesh>,
}

/// A render in flight.
struct Inflight {
    id: u64,
    /// The `?client=` of the request.
    client: String,
    /// Whether it renders the stored scene (a `PUT` cancels it).
    stored: bool,
    cancel: Arc<AtomicBool>,
}

/// The viewer's data and state: everything the requests share.
pub struct Viewer {
    input: PathBuf,
    data: Data,
    /// The data the automatic scene is made for (the mesh, or a series' step 0).
    summary: DataSummary,
    /// The directory relative paths of scenes are relative to (the scene file's, else the
    /// current one).
    scene_dir: Option<PathBuf>,
    /// The starting scene's file-naming keys (`transfer_function.file`, `surfaces`).
    file_keys: FileKeys,
    /// The current scene, resolved.
    scene: Mutex<Value>,
    inflight: Mutex<Vec<Inflight>>,
    next_id: AtomicU64,
    info: Value,
    /// Threads of each render.
    threads: usize,
}

/// The keys of a scene that name files.
#[derive(Debug, Clone, PartialEq)]
struct FileKeys {
    tf_file: Option<Value>,
    surfaces: Option<Value>,
}

impl FileKeys {
    fn of(v: &Value) -> FileKeys {
        FileKeys {
            tf_file: v.pointer("/transfer_function/file").cloned(),
            surfaces: v.get("surfaces").cloned(),
        }
    }
}

/// A rendered frame.
struct Frame {
    png: Vec<u8>,
    seconds: f64,
    rays: u64,
    width: u32,
    height: u32,
    step: usize,
}

/// Whether a request renders the stored scene or the one in its body.
#[derive(Clone, Copy, PartialEq, Eq)]
enum SceneSource {
    Stored,
    Body,
}

impl Viewer {
    /// Load `opts.input` and its starting scene (the scene file over the automatic scene,
    /// checked as `tetcast render --scene` checks it). Grids are refused.
    pub fn open(opts: &ViewerOptions) -> Result<Viewer> {
        let input = opts.input.clone();
        if crate::io::grids::is_grid_path(&input) {
            return Err(Error::Unsupported(format!(
                "{} is a regular grid: the viewer shows tetrahedral meshes and series",
                show_path(&input)
            )));
        }
        let file = opts
            .scene
            .as_deref()
            .map(|p| -> Result<(PathBuf, Value)> {
                let text = crate::scene::file::read_text(p)?;
                Ok((p.to_path_buf(), crate::scene::file::parse_json(p, &text)?))
            })
            .transpose()?;
        let scene_dir = opts.scene.as_deref().map(|p| {
            p.parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(Path::new("."))
                .to_path_buf()
        });
        let series_input = crate::io::collection::is_pvd(&input) || opts.steps.is_some();
        let load = LoadOptions {
            on_note: opts.on_note,
            ..Default::default()
        };
        let (data, summary) = if series_input {
            let series = Series::open(&input)?;
            let steps = match opts.steps {
                Some(select) => select(series.len()).map_err(Error::Unsupported)?,
                None => (0..series.len()).collect(),
            };
            if steps.is_empty() {
                return Err(Error::Unsupported(format!(
                    "the selection of steps of {} is empty",
                    show_path(&input)
                )));
            }
            let mesh0 = Arc::new(crate::io::mesh_from_raw(series.read(0)?, &input, &load)?);
            let summary = DataSummary::of_mesh(&mesh0);
            let cache = Vec::new();
            let data = Data::Series {
                series,
                steps,
                cache: Mutex::new(cache),
                mesh0,
            };
            (data, summary)
        } else {
            let step = Mutex::new(None);
            let on_note = |n: &LoadNote<'_>| {
                if let LoadNote::TimeStep(s) = n {
                    let time = s.times.get(s.index).copied().unwrap_or(0.0);
                    *step.lock().unwrap_or_else(|e| e.into_inner()) = Some(StepTime {
                        time,
                        index: s.index,
                    });
                }
                if let Some(f) = opts.on_note {
                    f(n);
                }
            };
            let load = LoadOptions {
                on_note: Some(&on_note),
                ..Default::default()
            };
            let mesh = crate::io::load_mesh(&input, &load)?;
            let step = step.into_inner().unwrap_or_else(|e| e.into_inner());
            let summary = DataSummary::of_mesh(&mesh);
            let data = Data::Still {
                mesh: Arc::new(mesh),
                step,
            };
            (data, summary)
        };
        let edits: Vec<SceneEdit> = file.iter().map(|f| SceneEdit::Merge(f.1.clone())).collect();
        let in_file = |e: Error| match &file {
            Some((p, _)) => e.with_scene_path(p),
            None => e,
        };
        let v = crate::scene::layers::resolve(&summary, &AutoOptions::default(), &edits)
            .map_err(in_file)?;
        let mut viewer = Viewer {
            info: Value::Null,
            input,
            data,
            summary,
            scene_dir,
            file_keys: FileKeys::of(&v),
            scene: Mutex::new(Value::Null),
            inflight: Mutex::new(Vec::new()),
            next_id: AtomicU64::new(0),
            threads: opts
                .threads
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
                .clamp(1, 1024),
        };
        let scene = viewer.scene_of(&v).map_err(in_file)?;
        crate::render::check_image_memory(scene.width(), scene.height())?;
        viewer.info = viewer.info_json()?;
        viewer.scene = Mutex::new(v);
        Ok(viewer)
    }

    /// The input's path.
    pub fn input(&self) -> &Path {
        &self.input
    }

    /// The current scene (complete, resolved scene-file JSON).
    pub fn scene(&self) -> Value {
        self.scene.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// A scene sent by a request (JSON text, complete or partial) resolved over the
    /// automatic scene and checked; the file-naming keys must be the starting scene's.
    fn resolve_body(&self, body: &[u8]) -> Result<Value> {
        let text = std::str::from_utf8(body).map_err(|e| Error::Scene {
            path: None,
            location: Location::Byte(e.valid_up_to() as u64),
            message: "the scene is not valid UTF-8".into(),
        })?;
        let patch: Value = serde_json::from_str(text).map_err(|e| Error::Scene {
            path: None,
            location: Location::Element(format!("line {}, column {}", e.line(), e.column())),
            message: crate::text::one_line(&crate::scene::file::strip_position(&e.to_string())),
        })?;
        if !patch.is_object() {
            return Err(Error::scene(
                "(top level)",
                "a scene is a JSON object ({\"camera\": …, \"field\": …})",
            ));
        }
        let v = crate::scene::layers::resolve(
            &self.summary,
            &AutoOptions::default(),
            &[SceneEdit::Merge(patch)],
        )?;
        let keys = FileKeys::of(&v);
        if keys.tf_file != self.file_keys.tf_file {
            return Err(Error::scene(
                "transfer_function.file",
                "the viewer reads no file a request names: give the colour map as a preset or points (or keep the starting scene's file)",
            ));
        }
        if keys.surfaces != self.file_keys.surfaces {
            return Err(Error::scene(
                "surfaces",
                "the viewer reads no file a request names: the surfaces are the starting scene's",
            ));
        }
        let scene = self.scene_of(&v)?;
        crate::render::check_image_memory(scene.width(), scene.height())?;
        self.mesh(None)?
            .0
            .field(&scene.field)
            .map_err(|e| field_error(&self.input, e))?;
        Ok(v)
    }

    /// The scene of a resolved scene value, as `tetcast render --scene` makes it from a file
    /// holding that value: resolved again over the automatic scene (a resolved scene
    /// resolves to itself), validated, its figure and clipping checked.
    fn scene_of(&self, v: &Value) -> Result<Scene> {
        let again = crate::scene::layers::resolve(
            &self.summary,
            &AutoOptions::default(),
            &[SceneEdit::Merge(v.clone())],
        )?;
        let scene = crate::scene::file::from_value_in(again, self.scene_dir.as_deref())?;
        crate::scene::figure::check(&scene.figure)?;
        crate::scene::check_clipping(&scene.clipping)?;
        Ok(scene)
    }

    /// The mesh of step position `step` (a series' selected step; 0 for a mesh).
    fn mesh(&self, step: Option<usize>) -> Result<(Arc<Mesh>, Option<StepTime>, usize)> {
        match &self.data {
            Data::Still { mesh, step: s } => match step {
                None => Ok((Arc::clone(mesh), *s, s.map_or(0, |s| s.index))),
                Some(k) if Some(k) == s.map(|s| s.index) || (s.is_none() && k == 0) => {
                    Ok((Arc::clone(mesh), *s, k))
                }
                Some(k) => Err(Error::Unsupported(format!(
                    "step {k}: {} is shown as one step (open a series, a .pvd, or give --steps)",
                    show_path(&self.input)
                ))),
            },
            Data::Series {
                series,
                steps,
                cache,
                mesh0,
            } => {
                let k = step.unwrap_or(steps[0]);
                if !steps.contains(&k) {
                    return Err(Error::Unsupported(format!(
                        "step {k} is not one of the {} selected steps of {} (GET /api/steps lists them)",
                        steps.len(),
                        show_path(&self.input)
                    )));
                }
                let time = StepTime {
                    time: series.times().get(k).copied().unwrap_or(0.0),
                    index: k,
                };
                if k == 0 {
                    return Ok((Arc::clone(mesh0), Some(time), k));
                }
                {
                    let mut c = cache.lock().unwrap_or_else(|e| e.into_inner());
                    if let Some(i) = c.iter().position(|s| s.index == k) {
                        let s = c.remove(i);
                        let m = Arc::clone(&s.mesh);
                        c.push(s);
                        return Ok((m, Some(time), k));
                    }
                }
                // Read outside the lock: other steps are served meanwhile.
                let mesh = Arc::new(crate::io::mesh_from_raw(
                    series.read(k)?,
                    &self.input,
                    &LoadOptions::default(),
                )?);
                let mut c = cache.lock().unwrap_or_else(|e| e.into_inner());
                if !c.iter().any(|s| s.index == k) {
                    c.push(CachedStep {
                        index: k,
                        mesh: Arc::clone(&mesh),
                    });
                }
                while c.len() > STEP_CACHE {
                    c.remove(0);
                }
                Ok((mesh, Some(time), k))
            }
        }
    }

    /// Render `v` (a resolved scene) at step `step`, `scale` times smaller per side; a newer
    /// request may set `cancel`.
    fn frame(
        &self,
        v: &Value,
        step: Option<usize>,
        scale: u32,
        cancel: &AtomicBool,
    ) -> Result<Frame> {
        let mut scene = self.scene_of(v)?;
        let (mesh, time, index) = self.mesh(step)?;
        if let Data::Series { mesh0, .. } = &self.data {
            // The scene of a series is fixed by its step 0, as `render` of a series does.
            let range0 = mesh0
                .field(&scene.field)
                .ok()
                .and_then(|f| f.range(scene.component));
            scene = scene.fitted(range0)?.into_owned();
        }
        if let Some(t) = &scene.figure.title {
            scene.figure.title = Some(crate::scene::figure::substitute(
                t,
                time.map(|s| s.time),
                time.map(|s| s.index),
                None,
            ));
        }
        if scale > 1 {
            let w = scene.width().div_ceil(scale);
            let h = scene.height().div_ceil(scale);
            scene.camera = scene.camera.with_size(w, h)?;
            scene.samples_per_pixel = 1;
            scene.sampling = crate::scene::Sampling::Full;
        }
        crate::render::check_image_memory(scene.width(), scene.height())?;
        let opts = RenderOptions {
            cancel: Some(cancel),
            ..Default::default()
        };
        // A pool of its own: a render on the shared pool would wait for every tile of a
        // render of another page queued before it.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads)
            .build()
            .map_err(|e| Error::Unsupported(format!("cannot start the render's threads: {e}")))?;
        let out = pool
            .install(|| render(&*mesh, &scene, &opts))
            .map_err(|e| field_error(&self.input, e))?;
        let png = out.image.encode(ImageFormat::Png, scene.background)?;
        Ok(Frame {
            png,
            seconds: out.seconds,
            rays: out.stats.rays,
            width: scene.width(),
            height: scene.height(),
            step: index,
        })
    }

    /// `tetcast info` as JSON: the mesh (a series' step 0) and the series' steps.
    fn info_json(&self) -> Result<Value> {
        let (mesh, time, _) = match &self.data {
            Data::Still { mesh, step } => (Arc::clone(mesh), *step, 0),
            Data::Series { .. } => self.mesh(None)?,
        };
        let r = mesh.report();
        let (lo, hi) = mesh.bounds();
        let fields: Vec<Value> = mesh
            .fields()
            .iter()
            .map(|f| {
                let range = |c| {
                    f.range(c)
                        .map(|(a, b): (f64, f64)| json!([finite(a), finite(b)]))
                };
                let per_component: Vec<Value> = if f.components > 1 {
                    (0..f.components.min(16))
                        .map(|i| range(Component::Index(i)).unwrap_or(Value::Null))
                        .collect()
                } else {
                    Vec::new()
                };
                json!({
                    "name": f.name,
                    "association": f.association.to_string(),
                    "components": f.components,
                    "range": range(Component::Magnitude),
                    "component_ranges": per_component,
                    "non_finite": f.non_finite.map_or(0, |n| n.count),
                })
            })
            .collect();
        let steps = self.steps_json();
        Ok(json!({
            "file": show_path(&self.input),
            "points": mesh.points().len(),
            "tets": mesh.num_tets(),
            "boundary_faces": mesh.adjacency().boundary.len(),
            "components": mesh.num_components(),
            "bounds": {"min": lo.to_array().map(finite), "max": hi.to_array().map(finite)},
            "volume": {
                "total": finite(r.total_volume),
                "min_tet": finite(r.volume_range.0),
                "max_tet": finite(r.volume_range.1),
            },
            "fields": fields,
            "quality": {
                "inverted_fixed": r.inverted_fixed,
                "zero_volume": r.zero_volume,
                "near_zero_volume": r.near_zero_volume,
                "inconsistent_faces": r.inconsistent_faces,
                "unused_points": r.unused_points,
                "nonconforming_faces": r.nonconforming_faces,
                "warnings": r.warnings(),
            },
            "time_step": time.map(|s| json!({"index": s.index, "time": finite(s.time)})),
            "series": matches!(self.data, Data::Series { .. }),
            "steps": steps["steps"],
        }))
    }

    /// The selected steps with their times.
    fn steps_json(&self) -> Value {
        let list: Vec<Value> = match &self.data {
            Data::Still { step, .. } => vec![json!({
                "index": step.map_or(0, |s| s.index),
                "time": finite(step.map_or(0.0, |s| s.time)),
            })],
            Data::Series { series, steps, .. } => steps
                .iter()
                .map(|&i| json!({"index": i, "time": finite(series.times().get(i).copied().unwrap_or(0.0))}))
                .collect(),
        };
        json!({ "steps": list })
    }

    /// Whether `host` (a `Host` header) names this server: `localhost`, `127.0.0.1`,
    /// `[::1]` or `bound`'s address, with `bound`'s port or none.
    fn host_allowed(host: &str, bound: std::net::SocketAddr) -> bool {
        let host = host.trim().to_ascii_lowercase();
        let (name, port) = match host.rsplit_once(':') {
            Some((n, p)) if !n.is_empty() && !p.contains(']') => {
                (n.to_string(), Some(p.to_string()))
            }
            _ => (host.clone(), None),
        };
        if port.is_some_and(|p| p != bound.port().to_string()) {
            return false;
        }
        let ip = match bound.ip() {
            std::net::IpAddr::V4(a) => a.to_string(),
            std::net::IpAddr::V6(a) => format!("[{a}]"),
        };
        name == "localhost" || name == "127.0.0.1" || name == "[::1]" || name == ip
    }

    /// Answer one request (`bound`: the listener's address, for the `Host` check).
    pub fn handle(&self, req: &Request, bound: std::net::SocketAddr) -> Response {
        if !req
            .host
            .as_deref()
            .is_some_and(|h| Viewer::host_allowed(h, bound))
        {
            return Response::text(
                403,
                "the Host header must name this server (localhost or its address and port)",
            );
        }
        if let Some(o) = &req.origin {
            let origin_host = o
                .strip_prefix("http://")
                .filter(|h| !h.contains('/'))
                .unwrap_or("");
            if !Viewer::host_allowed(origin_host, bound) || origin_host.is_empty() {
                return Response::text(403, "requests from other sites are refused");
            }
        }
        let m = req.method.as_str();
        let allow = |methods: &str| {
            Response::text(405, &format!("{} {}: use {methods}", m, req.path))
                .with_header("Allow", methods.to_string())
        };
        match req.path.as_str() {
            "/" | "/index.html" => match m {
                "GET" => Response::bytes("text/html; charset=utf-8", PAGE_HTML.as_bytes().to_vec()),
                _ => allow("GET"),
            },
            "/page.js" => match m {
                "GET" => Response::bytes(
                    "text/javascript; charset=utf-8",
                    PAGE_JS.as_bytes().to_vec(),
                ),
                _ => allow("GET"),
            },
            "/page.css" => match m {
                "GET" => Response::bytes("text/css; charset=utf-8", PAGE_CSS.as_bytes().to_vec()),
                _ => allow("GET"),
            },
            "/api/scene" => match m {
                "GET" => Response::json(&self.scene()),
                "PUT" => match self.resolve_body(&req.body) {
                    Ok(v) => {
                        *self.scene.lock().unwrap_or_else(|e| e.into_inner()) = v.clone();
                        self.cancel_where(|f| f.stored);
                        Response::json(&v)
                    }
                    Err(e) => error_response(&e),
                },
                _ => allow("GET, PUT"),
            },
            "/api/frame.png" => match m {
                "GET" => self.frame_response(req, SceneSource::Stored),
                "POST" => self.frame_response(req, SceneSource::Body),
                _ => allow("GET, POST"),
            },
            "/api/steps" => match m {
                "GET" => Response::json(&self.steps_json()),
                _ => allow("GET"),
            },
            "/api/info" => match m {
                "GET" => Response::json(&self.info),
                _ => allow("GET"),
            },
            "/api/presets" => match m {
                "GET" => Response::json(&json!({ "presets": crate::colormap::PRESETS })),
                _ => allow("GET"),
            },
            "/api/colormap" => match m {
                "GET" => colormap_response(req.query_value("preset").unwrap_or("")),
                _ => allow("GET"),
            },
            p => Response::text(404, &format!("{}: no such page", crate::text::short(p))),
        }
    }

    /// Set the cancel flag of the renders in flight that `pred` picks.
    fn cancel_where(&self, pred: impl Fn(&Inflight) -> bool) {
        let list = self.inflight.lock().unwrap_or_else(|e| e.into_inner());
        for f in list.iter().filter(|f| pred(f)) {
            f.cancel.store(true, Ordering::Relaxed);
        }
    }

    /// A frame request: its query read, the renders it supersedes cancelled, the frame.
    fn frame_response(&self, req: &Request, source: SceneSource) -> Response {
        let scale = match (req.query_value("scale"), req.query_value("preview")) {
            (Some(s), _) => match s.parse::<u32>() {
                Ok(n) if (1..=MAX_SCALE).contains(&n) => n,
                _ => {
                    return Response::text(
                        400,
                        &format!(
                            "scale={}: give a divisor of the image's sides from 1 to {MAX_SCALE}",
                            crate::text::short(s)
                        ),
                    )
                }
            },
            (None, Some("1" | "true")) => PREVIEW_SCALE,
            (None, Some("0" | "false") | None) => 1,
            (None, Some(p)) => {
                return Response::text(
                    400,
                    &format!("preview={}: give 1 or 0", crate::text::short(p)),
                )
            }
        };
        let step = match req.query_value("step") {
            None => None,
            Some(s) => match s.parse::<usize>() {
                Ok(k) => Some(k),
                Err(_) => {
                    return Response::text(
                        400,
                        &format!("step={}: give a step's index", crate::text::short(s)),
                    )
                }
            },
        };
        let v = match source {
            SceneSource::Stored => self.scene(),
            SceneSource::Body => match self.resolve_body(&req.body) {
                Ok(v) => v,
                Err(e) => return error_response(&e),
            },
        };
        let client = req.query_value("client").unwrap_or("").to_string();
        let cancel = Arc::new(AtomicBool::new(false));
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        {
            let mut list = self.inflight.lock().unwrap_or_else(|e| e.into_inner());
            for f in list.iter().filter(|f| f.client == client) {
                f.cancel.store(true, Ordering::Relaxed);
            }
            list.push(Inflight {
                id,
                client,
                stored: source == SceneSource::Stored,
                cancel: Arc::clone(&cancel),
            });
        }
        let r = self.frame(&v, step, scale, &cancel);
        self.inflight
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .retain(|f| f.id != id);
        match r {
            Ok(f) => Response::bytes("image/png", f.png)
                .with_header("X-Tetcast-Frame-Ms", format!("{:.3}", f.seconds * 1e3))
                .with_header("X-Tetcast-Rays", f.rays.to_string())
                .with_header("X-Tetcast-Width", f.width.to_string())
                .with_header("X-Tetcast-Height", f.height.to_string())
                .with_header("X-Tetcast-Step", f.step.to_string()),
            Err(e) => error_response(&e),
        }
    }
}

/// A field the mesh lacks (or of the wrong kind) is the scene's `field` key, as `render`
/// says it.
fn field_error(input: &Path, e: Error) -> Error {
    match e {
        Error::Field(msg) => Error::Scene {
            path: None,
            location: Location::JsonPath("field".into()),
            message: format!("{}: {msg}", show_path(input)),
        },
        other => other,
    }
}

/// An error as a one-line `text/plain` response: `409` when cancelled, `500` for the
/// system's errors (files that cannot be read), `400` for everything a request controls.
fn error_response(e: &Error) -> Response {
    let status = match e {
        Error::Cancelled => 409,
        Error::Io { .. } | Error::Parse { .. } | Error::Mesh(_) => 500,
        _ => 400,
    };
    let text = match e {
        Error::Cancelled => "cancelled by a newer request".to_string(),
        e => e.to_string(),
    };
    Response::text(status, &text)
}

/// `GET /api/colormap?preset=NAME`: 64 colours evenly over the map's range.
fn colormap_response(name: &str) -> Response {
    let Some(map) = crate::colormap::preset(name) else {
        return Response::text(400, &crate::colormap::unknown_preset_message(name));
    };
    let [a, b] = map.x_range();
    let colors: Vec<Value> = (0..64)
        .map(|i| {
            let x = a + (b - a) * i as f64 / 63.0;
            json!(map.eval(x).map(finite))
        })
        .collect();
    Response::json(&json!({ "preset": name, "colors": colors }))
}

/// `x`, or `null` where it is not finite (JSON has no NaN).
fn finite(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// Serve `viewer` on `listener` with `limits` (threads and sizes); returns only when the
/// listener fails.
pub fn serve(
    viewer: Arc<Viewer>,
    listener: std::net::TcpListener,
    limits: http::Limits,
) -> std::io::Result<()> {
    let bound = listener.local_addr()?;
    let handler: Arc<http::Handler> = Arc::new(move |req: &Request| viewer.handle(req, bound));
    http::serve(listener, limits, handler)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_check() {
        let bound: std::net::SocketAddr = "127.0.0.1:8123".parse().unwrap();
        assert!(Viewer::host_allowed("127.0.0.1:8123", bound));
        assert!(Viewer::host_allowed("localhost:8123", bound));
        assert!(Viewer::host_allowed("LOCALHOST", bound));
        assert!(Viewer::host_allowed("[::1]:8123", bound));
        assert!(!Viewer::host_allowed("127.0.0.1:8124", bound));
        assert!(!Viewer::host_allowed("evil.example:8123", bound));
        assert!(!Viewer::host_allowed("localhost.evil.example:8123", bound));
        assert!(!Viewer::host_allowed("", bound));
        let any: std::net::SocketAddr = "0.0.0.0:80".parse().unwrap();
        assert!(Viewer::host_allowed("0.0.0.0:80", any));
        assert!(!Viewer::host_allowed("10.1.2.3:80", any));
    }
}
