//! From a file to a renderable [`Mesh`] in one call: read ([`super::read_mesh_with`]),
//! optionally weld, reorder, name the file in errors, give a fieldless mesh a field.
//!
//! This is what the command line, the Python module and the C ABI do with a mesh file, so
//! that [`load_mesh`] → [`crate::render::render`] → [`crate::image::Image::npy_bytes`] gives
//! the bytes of `tetcast render --raw` for the same file and scene.

use std::path::Path;

use crate::base::error::{Error, Result};
use crate::base::text::show_path;
use crate::mesh::raw::{RawMesh, StepInfo};
use crate::mesh::Mesh;

/// What [`load_mesh`] tells its caller along the way (the command line prints these as
/// notes; `--quiet` drops them). Its [`Display`](std::fmt::Display) is the note's text
/// without the file name.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum LoadNote<'a> {
    /// Points closer than `eps` were merged ([`LoadOptions::weld`]).
    Welded {
        /// The welding distance, in the mesh's units.
        eps: f64,
        /// Points merged into an earlier one.
        merged: usize,
        /// Tets dropped because welding collapsed them.
        dropped_tets: usize,
    },
    /// Cells the renderer does not draw (lower-dimensional cells, ghosts), described.
    Skipped(&'a str),
    /// The file holds several time steps; this one was read.
    TimeStep(&'a StepInfo),
}

impl std::fmt::Display for LoadNote<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            LoadNote::Welded {
                eps,
                merged,
                dropped_tets,
            } => write!(
                f,
                "welded {merged} points (eps {eps:e}), dropped {dropped_tets} collapsed tets"
            ),
            LoadNote::Skipped(s) => f.write_str(s),
            LoadNote::TimeStep(s) => write!(
                f,
                "time step {} of {} (t = {})",
                s.index,
                s.times.len(),
                crate::base::text::num(s.times.get(s.index).copied().unwrap_or(0.0))
            ),
        }
    }
}

/// A callback for [`LoadNote`]s, called on the loading thread.
pub type NoteFn<'a> = &'a (dyn Fn(&LoadNote<'_>) + Sync);

/// How [`load_mesh`] turns a file into a mesh. The default is what `tetcast render` does
/// without flags: the last time step, no welding, Morton order, no notes.
#[derive(Clone, Copy, Default)]
pub struct LoadOptions<'a> {
    /// For files holding several time steps: which one (0-based); `None` reads the last.
    /// A step past the end, or a step above 0 of a file without steps, is an error.
    pub time_step: Option<usize>,
    /// Merge points closer than this distance (mesh units) before building the mesh
    /// ([`crate::mesh::quality::weld`]): for meshes whose parts were written with their own
    /// copies of shared points.
    pub weld: Option<f64>,
    /// Keep the file's order of points and tets (cell ids in segments are then the
    /// file's). By default both are put in Morton order ([`Mesh::from_raw_reordered`]):
    /// the walk then touches memory in order; images are the same.
    pub keep_order: bool,
    /// Called with what was welded, skipped and which time step was read.
    pub on_note: Option<NoteFn<'a>>,
}

impl std::fmt::Debug for LoadOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LoadOptions")
            .field("time_step", &self.time_step)
            .field("weld", &self.weld)
            .field("keep_order", &self.keep_order)
            .field("on_note", &self.on_note.map(|_| "Fn"))
            .finish()
    }
}

/// Load the mesh file at `path` (every format [`super::read_mesh_with`] reads) ready to
/// render: welded if asked, in Morton order unless `keep_order`, and with the point field
/// [`crate::mesh::CONSTANT_FIELD`] (1 everywhere) when the file has no fields, so
/// that its shape can be drawn. Mesh, field and size errors name the file.
///
/// ```
/// use tetcast::io::{load_mesh, LoadOptions};
/// use tetcast::render::{render, RenderOptions};
/// use tetcast::scene::Scene;
/// # let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes");
///
/// let mesh = load_mesh(dir.join("sphere_5k.vtu"), &LoadOptions::default())?;
/// let scene = Scene::from_file(&dir.join("sphere_5k.scene.json"))?;
/// let out = render(&mesh, &scene, &RenderOptions::default())?;
/// let npy = out.image.npy_bytes(); // the bytes `tetcast render --raw` writes
/// # assert_eq!(npy.len(), 128 + 4 * 4 * scene.width() as usize * scene.height() as usize);
/// # Ok::<(), tetcast::Error>(())
/// ```
pub fn load_mesh(path: impl AsRef<Path>, opts: &LoadOptions) -> Result<Mesh> {
    let path = path.as_ref();
    let read = super::ReadOptions {
        time_step: opts.time_step,
    };
    let raw = super::read_mesh_with(path, &read)?;
    if let Some(i) = opts.time_step.filter(|&i| i > 0) {
        if raw.time_step.is_none() {
            return Err(Error::Unsupported(format!(
                "time step {i}: {} has no time steps",
                show_path(path)
            )));
        }
    }
    mesh_from_raw(raw, path, opts)
}

/// The second half of [`load_mesh`], for a raw mesh read some other way (a step of a
/// series, a piece): weld, reorder, name `source` in errors, add the constant field to a
/// fieldless mesh; the notes as [`load_mesh`] gives them.
pub fn mesh_from_raw(mut raw: RawMesh, source: &Path, opts: &LoadOptions) -> Result<Mesh> {
    let note = |n: LoadNote<'_>| {
        if let Some(f) = opts.on_note {
            f(&n);
        }
    };
    if let Some(eps) = opts.weld {
        let w = crate::mesh::quality::weld(&mut raw, eps)?;
        note(LoadNote::Welded {
            eps,
            merged: w.merged,
            dropped_tets: w.dropped_tets,
        });
    }
    let skipped = raw.skipped.describe();
    let step = raw.time_step.take();
    let built = if opts.keep_order {
        Mesh::from_raw(raw)
    } else {
        Mesh::from_raw_reordered(raw).map(|(m, _)| m)
    };
    let mut mesh = built.map_err(|e| with_path(e, source))?;
    if let Some(s) = &skipped {
        note(LoadNote::Skipped(s));
    }
    if let Some(s) = &step {
        note(LoadNote::TimeStep(s));
    }
    if mesh.fields().is_empty() {
        let ones = vec![1.0f64; mesh.points().len()];
        mesh.add_point_field(crate::mesh::CONSTANT_FIELD, 1, &ones)?;
    }
    Ok(mesh)
}

/// `e` with the file it came from in front, for mesh, field and size errors that do not
/// name it already (the other kinds name their file themselves).
pub fn with_path(e: Error, path: &Path) -> Error {
    let shown = show_path(path);
    match e {
        Error::Mesh(m) if !m.starts_with(&shown) => Error::Mesh(format!("{shown}: {m}")),
        Error::Field(m) if !m.starts_with(&shown) => Error::Field(format!("{shown}: {m}")),
        Error::TooLarge(m) if !m.contains(&shown) => Error::TooLarge(format!("{shown}: {m}")),
        other => other,
    }
}
