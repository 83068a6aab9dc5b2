//! `tetcast._native`: the Rust side of the Python module `tetcast`.
//!
//! The pure-Python package (`python/tetcast/__init__.py`) checks shapes and dtypes and hands
//! this module flat, contiguous arrays (`float64` coordinates and values, or `float32`
//! values; `uint32` tet ids; `uint8` VTK cell types; `int64` offsets and connectivity).
//! Everything else is checked here or by the library, which gives the one-line messages of
//! the command line: library errors become `OSError` (the operating system refused a file,
//! or an output path was refused) or `ValueError` (everything else), a cancelled render
//! `KeyboardInterrupt`. A panic (a bug) is caught and raised as `RuntimeError`.
//!
//! Fields are given and returned in the caller's order (the order of the points and cells the
//! mesh was built from), whatever the library's storage order: meshes are stored in Morton
//! order, as the command line stores them, and cells other than tets are split into tets.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;
use tetcast::mesh::CONSTANT_FIELD;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{
    PyFileNotFoundError, PyIsADirectoryError, PyKeyboardInterrupt, PyOSError, PyPermissionError,
    PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use tetcast::io::RawMesh;
use tetcast::mesh::raw::{CellKind, Cells, RawField};
use tetcast::mesh::{Association, Component};
use tetcast::render::{RenderOptions, RenderOutput};
use tetcast::scene::auto::{AutoOptions, ColormapChoice, DataSummary, FieldSummary, View};
use tetcast::scene::layers::{KeyPath, SceneEdit};
use tetcast::scene::Scene;
use tetcast::{Error, Mesh};

/// A library error as a Python exception with the library's one-line message.
fn py_err(e: Error) -> PyErr {
    match e {
        Error::Io { ref source, .. } => os_err(source.kind(), e.to_string()),
        Error::Output { .. } => PyOSError::new_err(e.to_string()),
        Error::Cancelled => PyKeyboardInterrupt::new_err("cancelled"),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// The `OSError` subclass Python raises for an operating system error of `kind` (a
/// directory given for a file: `IsADirectoryError`), with `msg`.
fn os_err(kind: std::io::ErrorKind, msg: String) -> PyErr {
    match kind {
        std::io::ErrorKind::IsADirectory => PyIsADirectoryError::new_err(msg),
        std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(msg),
        std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(msg),
        _ => PyOSError::new_err(msg),
    }
}

/// A `ValueError` with `msg`.
fn value_err(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// Runs `f`, turning a panic (a bug in the library) into a `RuntimeError`.
fn guarded<T>(f: impl FnOnce() -> Result<T, Error>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r.map_err(py_err),
        Err(p) => Err(panic_err(p)),
    }
}

fn panic_err(p: Box<dyn std::any::Any + Send>) -> PyErr {
    let what = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown".into());
    PyRuntimeError::new_err(format!(
        "internal error in tetcast (please report it): {}",
        tetcast::text::one_line(&what)
    ))
}

/// Flat values handed over by the Python side: `float64` or `float32`.
#[derive(FromPyObject)]
enum Values<'py> {
    F64(PyReadonlyArray1<'py, f64>),
    F32(PyReadonlyArray1<'py, f32>),
}

fn slice<'a, T: numpy::Element>(a: &'a PyReadonlyArray1<'_, T>) -> PyResult<&'a [T]> {
    a.as_slice()
        .map_err(|_| value_err("internal: the array is not contiguous"))
}

fn assoc_of(s: &str) -> PyResult<Association> {
    match s {
        "point" => Ok(Association::Point),
        "cell" => Ok(Association::Cell),
        _ => Err(value_err(format!(
            "association {}: expected \"point\" or \"cell\"",
            tetcast::text::q(s)
        ))),
    }
}

/// One layer given by the Python side over the scene: `(key, JSON value, what)`; an empty
/// key merges the value (a JSON object) over the scene, else the key path (`camera.eye`,
/// `transfer_function.range`) is set to the value. `what` names it in messages (`clim`).
type EditRow = (String, String, String);

/// The Python side's layers as the library's edits (at most
/// [`tetcast::scene::layers::MAX_EDITS`], checked by `resolve`).
fn edits_of(rows: &[EditRow]) -> Result<Vec<SceneEdit>, Error> {
    if rows.len() > tetcast::scene::layers::MAX_EDITS {
        return Err(Error::Unsupported(format!(
            "{} scene keywords: at most {}",
            rows.len(),
            tetcast::scene::layers::MAX_EDITS
        )));
    }
    rows.iter()
        .map(|(key, json, what)| {
            let value = json_of(json, Some(what))?;
            if key.is_empty() {
                return Ok(SceneEdit::Merge(value));
            }
            let key =
                KeyPath::parse(key).map_err(|m| Error::Unsupported(format!("{what}: {m}")))?;
            Ok(SceneEdit::Set {
                key,
                value,
                what: what.clone(),
            })
        })
        .collect()
}

/// JSON text of a scene (`what`: `None`) or of one layer, its syntax errors placed by
/// line and column as [`tetcast::scene::layers::resolve_text`] places them.
fn json_of(text: &str, what: Option<&str>) -> Result<serde_json::Value, Error> {
    serde_json::from_str(text).map_err(|e| Error::Scene {
        path: None,
        location: tetcast::Location::Element(format!(
            "{}line {}, column {}",
            what.map(|w| format!("{w}, ")).unwrap_or_default(),
            e.line(),
            e.column()
        )),
        message: tetcast::text::one_line(&e.to_string()),
    })
}

/// The field the last of `edits` naming one names (a string; `None` when none does).
fn named_field(edits: &[SceneEdit]) -> Option<&str> {
    edits.iter().rev().find_map(|e| match e {
        SceneEdit::Merge(v) => v.get("field").and_then(serde_json::Value::as_str),
        SceneEdit::Set { key, value, .. } if key.to_string() == "field" => value.as_str(),
        SceneEdit::Set { .. } => None,
    })
}

/// The automatic scene's choices the Python side gives: the image size (pixels) and the
/// view of the automatic camera.
fn auto_options(size: Option<(u32, u32)>, view: Option<&str>) -> PyResult<AutoOptions> {
    let view = match view {
        Some(v) => View::parse(v).map_err(value_err)?,
        None => View::default(),
    };
    if let Some((w, h)) = size {
        let max = tetcast::camera::MAX_IMAGE_SIDE;
        if w == 0 || h == 0 || w > max || h > max {
            return Err(value_err(format!(
                "size {w}x{h}: give 1 to {max} pixels per side"
            )));
        }
    }
    Ok(AutoOptions {
        field: None,
        size,
        view,
        colormap: None,
    })
}

/// One field for Python: `(name, "point" or "cell", components, range of the finite values
/// or of their magnitude)`; the Python side makes a dict of it.
type FieldRow = (String, String, usize, Option<(f64, f64)>);

/// A validated tetrahedral mesh (Morton-ordered storage; fields in the caller's order).
#[pyclass(module = "tetcast._native", name = "NativeMesh")]
struct NativeMesh {
    mesh: Mesh,
    /// What the reader or cell list skipped (lower-dimensional cells), in words.
    skipped: Option<String>,
    /// The time step a file's fields are from: (index, number of steps, time).
    time_step: Option<(usize, usize, f64)>,
}

impl NativeMesh {
    fn build(raw: RawMesh) -> Result<NativeMesh, Error> {
        let skipped = raw.skipped.describe();
        let time_step = raw.time_step.as_ref().map(|s| {
            (
                s.index,
                s.times.len(),
                s.times.get(s.index).copied().unwrap_or(f64::NAN),
            )
        });
        let (mesh, _) = Mesh::from_raw_reordered(raw)?;
        Ok(NativeMesh {
            mesh,
            skipped,
            time_step,
        })
    }

    fn summary(&self) -> DataSummary {
        DataSummary::of_mesh(&self.mesh)
    }

    /// The complete scene JSON of `json` (a partial scene, or `None`), with `edits` over
    /// it and the automatic scene of the mesh (made with `opts`) under it
    /// ([`tetcast::scene::layers::resolve`]); not yet validated. A field the layers name
    /// that the mesh lacks is the mesh's error (as a render of a complete scene gives it).
    fn resolved(
        &self,
        json: Option<&str>,
        edits: &[EditRow],
        opts: &AutoOptions,
    ) -> Result<serde_json::Value, Error> {
        let mut all = Vec::with_capacity(edits.len() + 1);
        if let Some(j) = json {
            all.push(SceneEdit::Merge(json_of(j, None)?));
        }
        all.extend(edits_of(edits)?);
        let named = named_field(&all);
        if let Some(name) = named {
            if !name.is_empty() && name != CONSTANT_FIELD {
                if let Err(e) = self.mesh.field(name) {
                    // The rest of the scene's errors first: the layers over the mesh's
                    // data with a stand-in field of that name, validated as a scene.
                    let mut data = self.summary();
                    data.fields.push(FieldSummary {
                        name: name.to_string(),
                        on_points: true,
                        components: 1,
                        range: Some((0.0, 1.0)),
                    });
                    let v = tetcast::scene::layers::resolve(&data, opts, &all)?;
                    tetcast::scene::file::from_value_in(v, None)?;
                    return Err(e);
                }
            }
        }
        tetcast::scene::layers::resolve(&self.summary(), opts, &all).map_err(|e| match e {
            // The field the scene names could not be chosen: the scene's error at "field".
            Error::Field(m) if named.is_some() => Error::scene("field", m),
            other => other,
        })
    }

    /// The scene of `json` (a partial scene over the mesh's automatic scene; the default
    /// scene when `None` and no edits), with `edits` over it.
    fn scene(
        &self,
        json: Option<&str>,
        edits: &[EditRow],
        opts: &AutoOptions,
    ) -> Result<Scene, Error> {
        if json.is_none() && edits.is_empty() {
            let j = tetcast::scene::auto::default_scene_json(&self.summary(), opts)?;
            return Scene::from_json_str(&j);
        }
        let v = self.resolved(json, edits, opts)?;
        tetcast::scene::file::from_value_in(v, None)
    }

    /// Render `scene` with the GIL released; Ctrl-C (a pending `KeyboardInterrupt`, or any
    /// other signal handler's exception) cancels the render and is raised. `progress`, when
    /// given, is called on this thread with `(image (H, W, 4) float32, round, last)` after
    /// each refinement round of adaptive sampling (and once with the finished image); an
    /// exception it raises cancels the render and is raised.
    fn render_scene(
        &self,
        py: Python<'_>,
        scene: &Scene,
        depth: bool,
        progress: Option<&Bound<'_, PyAny>>,
        depth_in: Option<&tetcast::render::DepthImage>,
    ) -> PyResult<RenderOutput> {
        // A mesh without fields renders its shape through the constant field, as the
        // command line does.
        let with_constant;
        let mesh = if scene.field == CONSTANT_FIELD && self.mesh.field(CONSTANT_FIELD).is_err() {
            let mut m = self.mesh.clone();
            let ones = vec![1.0f64; m.points().len()];
            m.add_point_field(CONSTANT_FIELD, 1, &ones)
                .map_err(py_err)?;
            with_constant = m;
            &with_constant
        } else {
            &self.mesh
        };
        let cancel = AtomicBool::new(false);
        let shared = (Mutex::new(Shared::default()), Condvar::new());
        let refined = |r: &tetcast::render::Refinement| {
            let (lock, cv) = &shared;
            let mut g = lock.lock().unwrap_or_else(|p| p.into_inner());
            g.rounds.push(RoundImage {
                round: r.round,
                last: r.last,
                height: r.image.height as usize,
                width: r.image.width as usize,
                rgba: r.image.pixels.iter().flatten().copied().collect(),
            });
            cv.notify_all();
        };
        let opts = RenderOptions {
            progress: None,
            cancel: Some(&cancel),
            depth,
            refined: progress
                .is_some()
                .then_some(&refined as &(dyn Fn(&tetcast::render::Refinement) + Sync)),
            depth_in,
            ..Default::default()
        };
        std::thread::scope(|s| {
            let worker = s.spawn(|| {
                let r = catch_unwind(AssertUnwindSafe(|| {
                    tetcast::render::render(mesh, scene, &opts)
                }));
                let (lock, cv) = &shared;
                lock.lock().unwrap_or_else(|p| p.into_inner()).done = true;
                cv.notify_all();
                r
            });
            loop {
                let (finished, rounds) = py.detach(|| {
                    let (lock, cv) = &shared;
                    let g = lock.lock().unwrap_or_else(|p| p.into_inner());
                    let (mut g, _) = cv
                        .wait_timeout_while(g, Duration::from_millis(50), |d| {
                            !d.done && d.rounds.is_empty()
                        })
                        .unwrap_or_else(|p| p.into_inner());
                    (g.done, std::mem::take(&mut g.rounds))
                });
                let mut failed = None;
                if let Some(cb) = progress {
                    for r in rounds {
                        let img = f32_array(py, r.rgba, &[r.height, r.width, 4])?;
                        if let Err(e) = cb.call1((img, r.round, r.last)) {
                            failed = Some(e);
                            break;
                        }
                    }
                }
                if failed.is_none() && finished {
                    break;
                }
                if let Some(e) = failed.or_else(|| py.check_signals().err()) {
                    cancel.store(true, Ordering::Relaxed);
                    let _ = py.detach(|| worker.join());
                    return Err(e);
                }
            }
            match py.detach(|| worker.join()) {
                Ok(Ok(r)) => r.map_err(py_err),
                Ok(Err(p)) | Err(p) => Err(panic_err(p)),
            }
        })
    }
}

/// What the render thread hands the Python thread: whether it finished, and the images of
/// the refinement rounds not yet given to the callback.
#[derive(Default)]
struct Shared {
    done: bool,
    rounds: Vec<RoundImage>,
}

/// One refinement round's image.
struct RoundImage {
    round: u32,
    last: bool,
    height: usize,
    width: usize,
    rgba: Vec<f32>,
}

/// A render as the dict `NativeMesh.render` returns: `rgba` (H, W, 4), `values` and
/// `depth` (H, W) when asked for and present, `background`, `seconds`, `rays`, `pixels`.
fn render_dict<'py>(
    py: Python<'py>,
    out: RenderOutput,
    scene: &Scene,
    values: bool,
    depth: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (h, w) = (out.image.height as usize, out.image.width as usize);
    let d = PyDict::new(py);
    let flat: Vec<f32> = out.image.pixels.iter().flatten().copied().collect();
    d.set_item("rgba", f32_array(py, flat, &[h, w, 4])?)?;
    if values {
        if let Some(v) = out.values {
            d.set_item("values", f32_array(py, v, &[h, w])?)?;
        }
    }
    if depth {
        if let Some(v) = out.depth {
            d.set_item("depth", f32_array(py, v, &[h, w])?)?;
        }
    }
    d.set_item("background", scene.background)?;
    d.set_item("seconds", out.seconds)?;
    d.set_item("rays", out.stats.rays)?;
    d.set_item("pixels", out.stats.pixels)?;
    Ok(d)
}

fn f32_array<'py>(py: Python<'py>, v: Vec<f32>, shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, v).reshape(shape)?.into_any())
}

fn image_of(rgba: &[f32], height: usize, width: usize) -> PyResult<tetcast::image::Image> {
    if height == 0
        || width == 0
        || height.checked_mul(width).and_then(|n| n.checked_mul(4)) != Some(rgba.len())
    {
        return Err(value_err(format!(
            "rgba: expected {height} x {width} x 4 values, got {}",
            rgba.len()
        )));
    }
    let (w, h) = (
        u32::try_from(width).map_err(|_| value_err("rgba: image too wide"))?,
        u32::try_from(height).map_err(|_| value_err("rgba: image too tall"))?,
    );
    Ok(tetcast::image::Image {
        width: w,
        height: h,
        pixels: rgba
            .chunks_exact(4)
            .map(|p| [p[0], p[1], p[2], p[3]])
            .collect(),
    })
}

fn check_background(bg: [f64; 4]) -> PyResult<[f64; 4]> {
    if bg.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)) {
        Ok(bg)
    } else {
        Err(value_err(format!(
            "background {bg:?}: expected 4 values from 0 to 1 (straight RGBA)"
        )))
    }
}

#[pymethods]
impl NativeMesh {
    /// A mesh of linear tets: `points` flat float64 (3 per point), `tets` flat uint32 (4 per
    /// tet, 0-based).
    #[staticmethod]
    fn from_tets(
        py: Python<'_>,
        points: PyReadonlyArray1<'_, f64>,
        tets: PyReadonlyArray1<'_, u32>,
    ) -> PyResult<NativeMesh> {
        let p = slice(&points)?;
        let t = slice(&tets)?;
        if p.len() % 3 != 0 || t.len() % 4 != 0 {
            return Err(value_err("internal: flat points or tets of a wrong length"));
        }
        let pts: Vec<[f64; 3]> = p.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let tts: Vec<[u32; 4]> = t
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect();
        py.detach(|| guarded(|| NativeMesh::build(RawMesh::from_tets(pts, tts))))
    }

    /// A mesh of VTK cells (VTK 9 layout: `offsets` has one entry more than `celltypes`),
    /// with fields: lists of `(name, flat float64 values, components)`.
    #[staticmethod]
    fn from_cells(
        py: Python<'_>,
        points: PyReadonlyArray1<'_, f64>,
        celltypes: PyReadonlyArray1<'_, u8>,
        offsets: PyReadonlyArray1<'_, i64>,
        connectivity: PyReadonlyArray1<'_, i64>,
        point_fields: Vec<(String, PyReadonlyArray1<'_, f64>, usize)>,
        cell_fields: Vec<(String, PyReadonlyArray1<'_, f64>, usize)>,
    ) -> PyResult<NativeMesh> {
        let p = slice(&points)?;
        let types = slice(&celltypes)?;
        let offs = slice(&offsets)?;
        let conn = slice(&connectivity)?;
        if p.len() % 3 != 0 {
            return Err(value_err("internal: flat points of a wrong length"));
        }
        let n_points = p.len() / 3;
        let mut raw = RawMesh {
            points: p.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            ..RawMesh::default()
        };
        let kept = vtk_cells(types, offs, conn, n_points, &mut raw)?;
        for (name, v, k) in &point_fields {
            raw.point_fields.push(RawField {
                name: name.clone(),
                components: *k,
                values: slice(v)?.to_vec(),
            });
        }
        for (name, v, k) in &cell_fields {
            let vals = slice(v)?;
            let k1 = (*k).max(1);
            if vals.len() != types.len() * k1 {
                return Err(py_err(Error::Field(format!(
                    "cell field '{}': {} values given, expected {} cells x {k} components = {}",
                    tetcast::text::one_line(name),
                    vals.len(),
                    types.len(),
                    types.len() * k1
                ))));
            }
            let values = match &kept {
                None => vals.to_vec(),
                Some(kept) => kept
                    .iter()
                    .flat_map(|&c| vals[c * k1..(c + 1) * k1].iter().copied())
                    .collect(),
            };
            raw.cell_fields.push(RawField {
                name: name.clone(),
                components: *k,
                values,
            });
        }
        py.detach(|| guarded(|| NativeMesh::build(raw)))
    }

    /// Add or replace a field given in the caller's order (`values` flat, `components` per
    /// tuple).
    fn set_input_field(
        &mut self,
        name: &str,
        association: &str,
        components: usize,
        values: Values<'_>,
    ) -> PyResult<()> {
        let assoc = assoc_of(association)?;
        let mesh = &mut self.mesh;
        match &values {
            Values::F64(a) => {
                let v = slice(a)?;
                guarded(|| mesh.set_input_field(name, assoc, components, v))
            }
            Values::F32(a) => {
                let v = slice(a)?;
                guarded(|| mesh.set_input_field(name, assoc, components, v))
            }
        }
    }

    /// `(association, components)` of the field `name` (a point field first), or the
    /// library's error listing the fields present.
    fn field_info(&self, name: &str) -> PyResult<(String, usize)> {
        let f = self.mesh.field(name).map_err(py_err)?;
        Ok((f.association.to_string(), f.components))
    }

    /// The values of field `name` of `association` in the caller's order, flat float64
    /// (NaN for a cell that became no tet).
    fn field_values<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        association: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let assoc = assoc_of(association)?;
        let f = self
            .mesh
            .fields()
            .iter()
            .find(|f| f.name == name && f.association == assoc)
            .ok_or_else(|| {
                py_err(self.mesh.field(name).err().unwrap_or(Error::Field(format!(
                    "no {assoc} field named '{}'",
                    tetcast::text::one_line(name)
                ))))
            })?;
        let counts = self.mesh.input_counts();
        let k = f.components.max(1);
        let (n, stored) = match assoc {
            Association::Point => (counts.points, self.mesh.points().len()),
            Association::Cell => (counts.cells, self.mesh.num_tets()),
        };
        let mut out = vec![f64::NAN; n * k];
        for s in 0..stored {
            let i = match assoc {
                Association::Point => self.mesh.input_point(s as u32),
                Association::Cell => self.mesh.input_cell(s as u32),
            } as usize;
            if i < n {
                out[i * k..(i + 1) * k].copy_from_slice(&f.values[s * k..(s + 1) * k]);
            }
        }
        Ok(PyArray1::from_vec(py, out))
    }

    /// The fields: `(name, association, components, range or None)` (range of the
    /// magnitude for vectors, finite values only).
    fn fields(&self) -> Vec<FieldRow> {
        self.mesh
            .fields()
            .iter()
            .map(|f| {
                (
                    f.name.clone(),
                    f.association.to_string(),
                    f.components,
                    f.range(Component::Magnitude),
                )
            })
            .collect()
    }

    /// Points and cells of the caller's input, points the split added, and tets.
    fn counts(&self) -> (usize, usize, usize, usize) {
        let c = self.mesh.input_counts();
        (c.points, c.cells, c.added_points, self.mesh.num_tets())
    }

    /// Axis-aligned bounds `((xmin, ymin, zmin), (xmax, ymax, zmax))`.
    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let (lo, hi) = self.mesh.bounds();
        (lo.to_array(), hi.to_array())
    }

    /// What validation found, as a dict.
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.mesh.report();
        let d = PyDict::new(py);
        d.set_item("inverted_fixed", r.inverted_fixed)?;
        d.set_item("zero_volume", r.zero_volume)?;
        d.set_item("near_zero_volume", r.near_zero_volume)?;
        d.set_item("first_degenerate", r.first_degenerate)?;
        d.set_item("inconsistent_faces", r.inconsistent_faces)?;
        d.set_item("unused_points", r.unused_points)?;
        d.set_item("unused_cell_nodes", r.unused_cell_nodes)?;
        d.set_item("volume_range", r.volume_range)?;
        d.set_item("total_volume", r.total_volume)?;
        d.set_item("convex", self.mesh.is_convex())?;
        d.set_item("skipped", self.skipped.clone())?;
        d.set_item("warnings", r.warnings())?;
        d.set_item(
            "setup_seconds",
            r.validate_s + r.adjacency_s + r.convexity_s + r.reorder_s,
        )?;
        Ok(d)
    }

    /// `(index, number of steps, time)` of the time step a file's fields are from.
    fn time_step(&self) -> Option<(usize, usize, f64)> {
        self.time_step
    }

    /// The default scene as scene-file JSON.
    #[pyo3(signature = (field=None, size=None, view=None, colormap=None))]
    fn default_scene(
        &self,
        field: Option<String>,
        size: Option<(u32, u32)>,
        view: Option<&str>,
        colormap: Option<&str>,
    ) -> PyResult<String> {
        let opts = AutoOptions {
            field,
            colormap: colormap.map(ColormapChoice::parse),
            ..auto_options(size, view)?
        };
        guarded(|| tetcast::scene::auto::default_scene_json(&self.summary(), &opts))
    }

    /// The complete scene (JSON text) of a partial scene `scene_json` with the layers
    /// `edits` over it and the mesh's automatic scene (of `size`, `view`) under it,
    /// validated as a render validates it.
    #[pyo3(signature = (scene_json=None, edits=Vec::new(), size=None, view=None))]
    fn resolve_scene(
        &self,
        scene_json: Option<&str>,
        edits: Vec<EditRow>,
        size: Option<(u32, u32)>,
        view: Option<&str>,
    ) -> PyResult<String> {
        let opts = auto_options(size, view)?;
        guarded(|| {
            let v = self.resolved(scene_json, &edits, &opts)?;
            tetcast::scene::file::from_value_in(v.clone(), None)?;
            serde_json::to_string_pretty(&v)
                .map_err(|e| Error::Unsupported(format!("the scene as JSON: {e}")))
        })
    }

    /// The field the input declared as its active scalars (the default field), if any.
    fn active_scalars(&self) -> Option<String> {
        self.mesh.active_scalars().map(str::to_string)
    }

    /// Make `name` the active scalars (the field the automatic scene renders), or clear it
    /// with `None`; a name that is no field of the mesh is an error listing the fields.
    #[pyo3(signature = (name))]
    fn set_active_scalars(&mut self, name: Option<&str>) -> PyResult<()> {
        if let Some(n) = name {
            self.mesh.field(n).map_err(py_err)?;
        }
        self.mesh.set_active_scalars(name.map(str::to_string));
        Ok(())
    }

    /// Render: a dict with `rgba` (flat float32, H×W×4), `values` and `depth` (flat
    /// float32, H×W) when asked for, `height`, `width`, `background`, `seconds`, `rays`
    /// (traced) and `pixels`. `progress(image, round, last)` is called after each
    /// refinement round (see `render_scene`).
    /// `scene_json` is a partial scene over the mesh's automatic scene (of `size`, `view`),
    /// `edits` layers over it (see `resolve_scene`).
    #[pyo3(signature = (scene_json=None, values=false, depth=false, progress=None, depth_in=None, edits=Vec::new(), size=None, view=None))]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        &self,
        py: Python<'py>,
        scene_json: Option<&str>,
        values: bool,
        depth: bool,
        progress: Option<&Bound<'py, PyAny>>,
        depth_in: Option<PyReadonlyArray1<'py, f32>>,
        edits: Vec<EditRow>,
        size: Option<(u32, u32)>,
        view: Option<&str>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let opts = auto_options(size, view)?;
        let scene = guarded(|| self.scene(scene_json, &edits, &opts))?;
        if values && scene.mode == tetcast::scene::Mode::Dvr {
            return Err(value_err(
                "scene at mode: the \"values\" output needs mode mip, average, xray or iso (for DVR use \"depth\")",
            ));
        }
        // Another renderer's opaque pass: ray distances, the image's size (row 0 at the top).
        let depth_image = match &depth_in {
            Some(a) => {
                let t = a.as_slice()?.to_vec();
                Some(
                    tetcast::render::DepthImage::new(scene.width(), scene.height(), t)
                        .map_err(|m| value_err(format!("depth_in: {m}")))?,
                )
            }
            None => None,
        };
        let out = self.render_scene(py, &scene, depth, progress, depth_image.as_ref())?;
        render_dict(py, out, &scene, values, depth)
    }

    /// PNG bytes of a render of the scene (a partial scene with `edits` over it, as
    /// `render`; the default scene when `None`), composited over the scene's background.
    #[pyo3(signature = (scene_json=None, edits=Vec::new(), size=None, view=None))]
    fn png<'py>(
        &self,
        py: Python<'py>,
        scene_json: Option<&str>,
        edits: Vec<EditRow>,
        size: Option<(u32, u32)>,
        view: Option<&str>,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let opts = auto_options(size, view)?;
        let scene = guarded(|| self.scene(scene_json, &edits, &opts))?;
        let out = self.render_scene(py, &scene, false, None, None)?;
        let bytes = guarded(|| {
            out.image
                .encode(tetcast::image::ImageFormat::Png, scene.background)
        })?;
        Ok(PyBytes::new(py, &bytes))
    }
}

/// Build the cells of a VTK 9 cell list into `raw`: volume cells kept, 0-, 1- and 2-D cells
/// skipped and counted, polyhedra and unknown types refused, ids checked against the
/// points. Returns the kept cells' indices when some were skipped.
fn vtk_cells(
    types: &[u8],
    offsets: &[i64],
    conn: &[i64],
    n_points: usize,
    raw: &mut RawMesh,
) -> PyResult<Option<Vec<usize>>> {
    use tetcast::mesh::cells::{vtk, vtk_dimension, vtk_vertex_count};
    if offsets.len() != types.len() + 1 {
        return Err(value_err(format!(
            "cells: {} offsets for {} cell types; expected {} (VTK 9 layout, starting with 0)",
            offsets.len(),
            types.len(),
            types.len() + 1
        )));
    }
    if offsets.first() != Some(&0) || offsets.last().copied() != Some(conn.len() as i64) {
        return Err(value_err(format!(
            "cells: offsets must start at 0 and end at the connectivity's length {} (they run from {} to {})",
            conn.len(),
            offsets.first().copied().unwrap_or(0),
            offsets.last().copied().unwrap_or(0)
        )));
    }
    let mut cells = Cells::default();
    let mut kept = Vec::with_capacity(types.len());
    let mut ids: Vec<u32> = Vec::new();
    for (c, &t) in types.iter().enumerate() {
        let (a, b) = (offsets[c], offsets[c + 1]);
        if a > b || b > conn.len() as i64 {
            return Err(value_err(format!(
                "cell {c}: offsets {a} to {b} do not fit the connectivity of {} ids (offsets must not decrease)",
                conn.len()
            )));
        }
        let Some(dim) = vtk_dimension(t) else {
            return Err(value_err(format!("cell {c} has unknown VTK type {t}")));
        };
        if dim < 3 {
            raw.skipped.add(dim);
            continue;
        }
        if t == vtk::POLYHEDRON {
            return Err(value_err(format!(
                "cell {c} is a polyhedron (VTK type 42): polyhedra are not supported from arrays; write the grid to a .vtu file and use tetcast.read"
            )));
        }
        let seg = &conn[a as usize..b as usize];
        if let Some(n) = vtk_vertex_count(t) {
            if seg.len() != n {
                return Err(value_err(format!(
                    "cell {c} ({}) has {} vertex ids, expected {n}",
                    CellKind::from_vtk(t).name().unwrap_or("cell"),
                    seg.len()
                )));
            }
        }
        ids.clear();
        for (k, &v) in seg.iter().enumerate() {
            match usize::try_from(v).ok().filter(|&i| i < n_points) {
                Some(i) => ids.push(i as u32),
                None => {
                    return Err(value_err(format!(
                    "cell {c} vertex {k} has id {v}, outside 0..{n_points} (the number of points)"
                )))
                }
            }
        }
        cells.push(CellKind::from_vtk(t), &ids);
        kept.push(c);
    }
    raw.cells = cells;
    Ok((kept.len() != types.len()).then_some(kept))
}

/// Read a mesh file (every format the command line reads).
#[pyfunction]
#[pyo3(signature = (path, time_step=None))]
fn read(
    py: Python<'_>,
    path: std::path::PathBuf,
    time_step: Option<usize>,
) -> PyResult<NativeMesh> {
    py.detach(|| {
        guarded(|| {
            // The command line's load: notes are kept for the summary.
            let skipped = std::sync::Mutex::new(None);
            let step = std::sync::Mutex::new(None);
            let on_note = |n: &tetcast::io::LoadNote<'_>| match n {
                tetcast::io::LoadNote::Skipped(s) => {
                    *skipped.lock().unwrap_or_else(|e| e.into_inner()) = Some(s.to_string())
                }
                tetcast::io::LoadNote::TimeStep(s) => {
                    *step.lock().unwrap_or_else(|e| e.into_inner()) = Some((
                        s.index,
                        s.times.len(),
                        s.times.get(s.index).copied().unwrap_or(f64::NAN),
                    ))
                }
                _ => {}
            };
            let opts = tetcast::io::LoadOptions {
                time_step,
                on_note: Some(&on_note),
                ..Default::default()
            };
            let mesh = tetcast::io::load_mesh(&path, &opts)?;
            Ok(NativeMesh {
                mesh,
                skipped: skipped.into_inner().unwrap_or_else(|e| e.into_inner()),
                time_step: step.into_inner().unwrap_or_else(|e| e.into_inner()),
            })
        })
    })
}

/// A communicator whose collectives are a Python object's methods (`rank`, `size`,
/// `alltoall(list of arrays) -> list`, `gather(array) -> list or None`,
/// `allreduce_max(array)`, `allreduce_sum(array)`; `tetcast.render_distributed` wraps an
/// mpi4py communicator in one). Each call takes the GIL; the render between them runs
/// without it.
struct PyComm {
    obj: Py<PyAny>,
    rank: usize,
    size: usize,
}

/// A failure of the Python communicator, as the library's error.
fn comm_err(what: &str, e: PyErr) -> Error {
    Error::Unsupported(format!(
        "the communicator's {what} failed: {}",
        tetcast::text::one_line(&e.to_string())
    ))
}

fn words_of(v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(a) = v.extract::<PyReadonlyArray1<'_, f64>>() {
        return Ok(a.as_array().to_vec());
    }
    v.extract::<Vec<f64>>()
}

impl tetcast::distributed::Communicator for PyComm {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.size
    }
    fn exchange(&self, send: Vec<Vec<f64>>) -> Result<Vec<Vec<f64>>, Error> {
        Python::attach(|py| -> PyResult<Vec<Vec<f64>>> {
            let parts: Vec<Bound<'_, PyArray1<f64>>> = send
                .into_iter()
                .map(|v| PyArray1::from_vec(py, v))
                .collect();
            let got = self.obj.bind(py).call_method1("alltoall", (parts,))?;
            let got: Vec<Bound<'_, PyAny>> = got.extract()?;
            got.iter().map(words_of).collect()
        })
        .map_err(|e| comm_err("alltoall", e))
    }
    fn gather(&self, data: Vec<f64>) -> Result<Vec<Vec<f64>>, Error> {
        Python::attach(|py| -> PyResult<Vec<Vec<f64>>> {
            let got = self
                .obj
                .bind(py)
                .call_method1("gather", (PyArray1::from_vec(py, data),))?;
            if got.is_none() {
                return Ok(Vec::new());
            }
            let got: Vec<Bound<'_, PyAny>> = got.extract()?;
            got.iter().map(words_of).collect()
        })
        .map_err(|e| comm_err("gather", e))
    }
    fn max(&self, v: &[f64]) -> Result<Vec<f64>, Error> {
        Python::attach(|py| -> PyResult<Vec<f64>> {
            let r = self
                .obj
                .bind(py)
                .call_method1("allreduce_max", (PyArray1::from_slice(py, v),))?;
            words_of(&r)
        })
        .map_err(|e| comm_err("allreduce_max", e))
    }
    fn sum(&self, v: &[f64]) -> Result<Vec<f64>, Error> {
        Python::attach(|py| -> PyResult<Vec<f64>> {
            let r = self
                .obj
                .bind(py)
                .call_method1("allreduce_sum", (PyArray1::from_slice(py, v),))?;
            words_of(&r)
        })
        .map_err(|e| comm_err("allreduce_sum", e))
    }
}

/// The distributed render (see `tetcast.render_distributed`): this rank's `mesh` (None:
/// no cells), the scene's JSON, through the communicator object `comm`. A dict as
/// `NativeMesh.render`'s on rank 0, None on the others.
#[pyfunction]
#[pyo3(signature = (comm, mesh, scene_json, values=false, depth=false))]
fn render_distributed<'py>(
    py: Python<'py>,
    comm: Bound<'py, PyAny>,
    mesh: Option<PyRef<'py, NativeMesh>>,
    scene_json: &str,
    values: bool,
    depth: bool,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let rank: usize = comm.getattr("rank")?.extract()?;
    let size: usize = comm.getattr("size")?.extract()?;
    if size == 0 || rank >= size {
        return Err(value_err(format!(
            "comm: rank {rank} of {size} ranks: expected 0 <= rank < size"
        )));
    }
    let scene = guarded(|| Scene::from_json_str(scene_json))?;
    let pc = PyComm {
        obj: comm.unbind(),
        rank,
        size,
    };
    let local = mesh.as_ref().map(|m| &m.mesh);
    let opts = RenderOptions {
        depth,
        ..Default::default()
    };
    let out = py.detach(|| {
        guarded(|| {
            let part = tetcast::distributed::Distributed { comm: &pc, local };
            tetcast::render::render(&part, &scene, &opts)
        })
    })?;
    let Some(out) = out.output else {
        return Ok(None);
    };
    render_dict(py, out, &scene, values, depth).map(Some)
}

/// Write an image file (format from the extension: .png, .jpg, .tif, .exr) of `rgba`
/// (flat float32 premultiplied, `height` × `width` × 4), composited over `background`.
#[pyfunction]
fn write_image(
    py: Python<'_>,
    path: std::path::PathBuf,
    rgba: PyReadonlyArray1<'_, f32>,
    height: usize,
    width: usize,
    background: [f64; 4],
) -> PyResult<()> {
    let bg = check_background(background)?;
    let img = image_of(slice(&rgba)?, height, width)?;
    // An unknown extension is a bad argument (ValueError), not a refused file.
    let format =
        tetcast::image::ImageFormat::from_path(&path).map_err(|e| value_err(e.to_string()))?;
    py.detach(|| {
        guarded(|| {
            let bytes = img.encode(format, bg)?;
            tetcast::io::output::write_file(&path, &bytes)
        })
    })
}

/// PNG bytes of `rgba` (as [`write_image`]).
#[pyfunction]
fn encode_png<'py>(
    py: Python<'py>,
    rgba: PyReadonlyArray1<'_, f32>,
    height: usize,
    width: usize,
    background: [f64; 4],
) -> PyResult<Bound<'py, PyBytes>> {
    let bg = check_background(background)?;
    let img = image_of(slice(&rgba)?, height, width)?;
    let bytes = guarded(|| img.encode(tetcast::image::ImageFormat::Png, bg))?;
    Ok(PyBytes::new(py, &bytes))
}

/// Check a scene (JSON text) without rendering; the library's message when it is invalid.
#[pyfunction]
fn check_scene(json: &str) -> PyResult<()> {
    guarded(|| Scene::from_json_str(json)).map(|_| ())
}

/// The colour-map presets.
#[pyfunction]
fn colormaps() -> Vec<String> {
    tetcast::colormap::PRESETS
        .iter()
        .map(|s| s.to_string())
        .collect()
}

/// A colour name or `#RRGGBB` as RGB in [0, 1] (the library's `color_from_text`); None for
/// other text.
#[pyfunction]
fn color_from_text(text: &str) -> PyResult<Option<[f64; 3]>> {
    match tetcast::scene::auto::color_from_text(text) {
        None => Ok(None),
        Some(Ok(c)) => Ok(Some(c)),
        Some(Err(m)) => Err(pyo3::exceptions::PyValueError::new_err(m)),
    }
}

/// Whether this module was built with the library's GPU backend (the `gpu` feature).
#[pyfunction]
fn has_gpu() -> bool {
    cfg!(feature = "gpu")
}

/// The Rust side of `tetcast`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeMesh>()?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(write_image, m)?)?;
    m.add_function(wrap_pyfunction!(encode_png, m)?)?;
    m.add_function(wrap_pyfunction!(check_scene, m)?)?;
    m.add_function(wrap_pyfunction!(colormaps, m)?)?;
    m.add_function(wrap_pyfunction!(has_gpu, m)?)?;
    m.add_function(wrap_pyfunction!(color_from_text, m)?)?;
    m.add_function(wrap_pyfunction!(render_distributed, m)?)?;
    m.add("MAX_IMAGE_SIDE", tetcast::camera::MAX_IMAGE_SIDE)?;
    m.add("CONSTANT_FIELD", CONSTANT_FIELD)?;
    m.add(
        "DEFAULT_BACKGROUND",
        tetcast::scene::auto::DEFAULT_BACKGROUND.to_vec(),
    )?;
    Ok(())
}
