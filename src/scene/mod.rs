//! A scene: image size and camera, field, transfer function, compositing and options.
//!
//! Made from a JSON scene file ([`Scene::from_file`], [`Scene::from_json_str`]; the schema is
//! [`mod@file`]) or in memory with [`SceneBuilder`] (what solvers and bindings use). Both check
//! the same rules ([`Scene::check`]); errors name the JSON path of what is wrong
//! (`camera.fov_y_deg`, `isosurfaces[2].opacity`), also for a scene built in memory. The
//! fields are public data: a scene changed after it was made is checked again by every
//! render.
//!
//! ```json
//! {
//!   "image": {"width": 64, "height": 48},
//!   "camera": {"projection": "perspective", "eye": [2,1,1], "target": [0,0,0], "up": [0,0,1], "fov_y_deg": 35},
//!   "field": "f",
//!   "transfer_function": {"points": [[0.0, 0.1,0.2,0.9, 0.0], [1.0, 1.0,0.2,0.1, 0.9]], "unit_distance": 0.1},
//!   "mode": "dvr",
//!   "background": [0, 0, 0, 1]
//! }
//! ```

pub mod auto;
pub mod camera_path;
pub mod figure;
pub mod file;
pub mod fit;
pub mod layers;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::base::camera::Camera;
pub use crate::base::clip::{ClipPlane, Clipping, CropBox, MAX_CLIP_PLANES};
pub use crate::base::context::{Boundary, BoundaryStyle, Context, Slice, MAX_SLICES};
use crate::base::error::{Error, Result};
use crate::base::text::num;
use crate::base::transfer::TransferFunction;
use crate::integrate::compositing::Compositing;
use crate::integrate::iso::{IsoSurface, MAX_ISOSURFACES};
use crate::integrate::shading::{Light, Shading};
use crate::mesh::Component;
use crate::surface::{Lighting, Surface};

use crate::base::camera::MAX_IMAGE_SIDE;
use crate::grid::Interpolation;

/// Most lights in `shading.lights` (each is evaluated at every shaded sample).
pub const MAX_LIGHTS: usize = crate::integrate::shading::MAX_LIGHTS;

/// The compositing mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Direct volume rendering (emission–absorption), optionally shaded, optionally with
    /// transparent isosurfaces.
    #[default]
    Dvr,
    /// Maximum intensity projection.
    Mip,
    /// Mean scalar over the length inside the mesh.
    Average,
    /// Attenuation image: `1 − exp(−∫κ dt)` as grey.
    Xray,
    /// Isosurfaces only (first hit, or transparent surfaces composited front to back).
    Iso,
}

/// Which processor renders a tet mesh (scene key `backend`, CLI `--backend`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    /// The CPU walk and integrators (default): every mode and option.
    #[default]
    Cpu,
    /// The GPU backend (`render::gpu`, built with the `gpu` feature): the same walk and
    /// exact integrators in compute shaders, in f32. A scene it does not draw yet, or no GPU
    /// adapter, is an error naming what is missing; it never falls back to the CPU.
    Gpu,
    /// The GPU when this build has it, an adapter is found and the scene is one it draws;
    /// the CPU otherwise.
    Auto,
}

/// Compositing order of DVR.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Order {
    /// Front to back (with early ray termination).
    #[default]
    FrontToBack,
    /// Back to front (the equivalence demonstration; no early termination).
    BackToFront,
}

/// How DVR integrates each ray.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Integrator {
    /// Exact per segment (default).
    #[default]
    Exact,
    /// A pre-integration table of the exact integral, one lookup per segment
    /// ([`crate::integrate::preint`]). Like the Riemann sum, it applies to unshaded DVR
    /// without isosurfaces on tet meshes, composited front to back; elsewhere the scene
    /// renders as with the exact integrator.
    Preintegrated {
        /// The table's resolution.
        resolution: crate::integrate::PreintResolution,
    },
    /// Riemann sum at a fixed step Δ (world units), samples at `(k + ½)Δ` from the origin.
    Riemann {
        /// Δ, world units.
        step: f64,
    },
}

/// How the image plane is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Sampling {
    /// One ray through every pixel centre (default).
    #[default]
    Full,
    /// Adaptive refinement (Levoy 1990): a coarse lattice of rays, refined where neighbouring
    /// samples differ, the rest interpolated (see `render::adaptive`).
    Adaptive(AdaptiveSampling),
}

/// The parameters of adaptive image sampling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveSampling {
    /// τ: largest difference, in any premultiplied RGBA channel (0–1), between the corners
    /// of a triangle of samples that is filled by interpolation (default 0.01). 0 traces
    /// every pixel (in rounds, coarse first: a progressive full render).
    pub tolerance: f64,
    /// Spacing of the first lattice of rays in pixels (default 8, at most
    /// [`MAX_INITIAL_SPACING`]); features smaller than this that fall between the first
    /// rays can be missed.
    pub initial_spacing: u32,
}

impl Default for AdaptiveSampling {
    fn default() -> Self {
        AdaptiveSampling {
            tolerance: 0.01,
            initial_spacing: 8,
        }
    }
}

/// Largest `sampling.initial_spacing`, in pixels.
pub const MAX_INITIAL_SPACING: u32 = 64;

/// A scene: what to draw and how. Made checked (from a file or [`SceneBuilder`]); every
/// render checks it again ([`Scene::check`]), so changing a field afterwards cannot get an
/// invalid scene drawn.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The camera, including the image size.
    pub camera: Camera,
    /// Name of the field to render.
    pub field: String,
    /// Component of a vector field (magnitude by default).
    pub component: Component,
    /// Transfer function.
    pub transfer_function: TransferFunction,
    /// Compositing mode.
    pub mode: Mode,
    /// Background RGBA (straight, not premultiplied) the images composite over.
    pub background: [f64; 4],
    /// Accumulated opacity at which a ray stops (default 0.999; 1.0 disables).
    pub early_termination: f64,
    /// DVR integrator.
    pub integrator: Integrator,
    /// Isosurfaces (iso mode, or composited with DVR).
    pub isosurfaces: Vec<IsoSurface>,
    /// Blinn–Phong shading of the volume (DVR) and surfaces; `None`: unshaded DVR, and
    /// default shading for isosurfaces.
    pub shading: Option<Shading>,
    /// DVR compositing order.
    pub order: Order,
    /// Opacity at which the depth output records the ray distance (default 0.5).
    pub depth_threshold: f64,
    /// Sampling distance Δ (world units): the Riemann integrator's step, and the grid
    /// marcher's (default there: half the smallest grid spacing).
    pub step: Option<f64>,
    /// Reconstruction of regular grids (trilinear by default).
    pub interpolation: Interpolation,
    /// How the image plane is sampled (every pixel by default).
    pub sampling: Sampling,
    /// A transfer function still to be fitted to the rendered field's range (a colour map
    /// without a range): [`Scene::fitted`] makes it; until then `transfer_function` is the
    /// map over [0, 1].
    pub fit: Option<fit::TfFit>,
    /// Opaque surfaces: every ray stops at the first one it hits (see the renderer's
    /// `Occluders`).
    pub surfaces: Vec<SceneSurface>,
    /// Clip planes, crop box and cap (nothing cut by default).
    pub clipping: Clipping,
    /// Rays per pixel, a square m² from 1 (default) to [`MAX_SAMPLES_PER_PIXEL`]:
    /// stratified, averaged with a box filter (anti-aliasing).
    pub samples_per_pixel: u32,
    /// Where a pixel's several rays go and how they are weighted (box by default).
    pub pixel_filter: crate::base::camera::PixelFilter,
    /// Legend, outline, axes triad and title (none by default; see [`figure`]).
    pub figure: figure::Figure,
    /// Key frames of the camera for an animation (`None` by default; see
    /// [`camera_path`]); a single render uses `camera`.
    pub camera_path: Option<camera_path::CameraPath>,
    /// The mesh's boundary surface and plane slices drawn with the volume (none by default;
    /// see [`crate::context`]).
    pub context: Context,
    /// Spatio-temporal contours of a series (`None` by default; see the renderer's
    /// `st_contours` module): drawn by the caller that renders the steps.
    pub st_contours: Option<StContours>,
    /// Self-shadowing of the volume by a directional light (`None` by default; see
    /// [`crate::integrate::shadow`]): unshaded exact front-to-back DVR of a tet mesh only.
    pub shadows: Option<crate::integrate::shadow::Shadows>,
    /// Which processor renders a tet mesh (the CPU by default).
    pub backend: Backend,
}

/// The settings of spatio-temporal contours (scene key `st_contours`).
#[derive(Debug, Clone, PartialEq)]
pub struct StContours {
    /// The lines: levels of the distance (field units), colour and width.
    pub style: ContourStyle,
    /// Atoms per ray's distribution (1 to [`MAX_ST_SAMPLES`]).
    pub samples: u32,
}

/// How contour lines are drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct ContourStyle {
    /// Levels of the distance (field units) at which lines are drawn.
    pub levels: Vec<f64>,
    /// Line colour, linear RGB in [0, 1].
    pub color: [f64; 3],
    /// Line width in pixels (> 0).
    pub width: f64,
}

/// Default number of atoms per ray's value distribution.
pub const DEFAULT_ST_SAMPLES: u32 = 64;

/// Most atoms per ray's value distribution.
pub const MAX_ST_SAMPLES: u32 = 1024;

/// Most levels in `st_contours.levels`.
pub const MAX_ST_LEVELS: usize = 64;

/// Widest contour line, in pixels.
pub const MAX_ST_WIDTH: f64 = 32.0;

/// Largest `samples_per_pixel` (16 × 16 rays per pixel).
pub const MAX_SAMPLES_PER_PIXEL: u32 = 256;

/// Most entries in a scene's `surfaces`.
pub const MAX_SURFACES: usize = 256;

/// An opaque surface of a scene: loaded geometry (shared between clones of the scene) and
/// how it is coloured.
#[derive(Debug, Clone)]
pub struct SceneSurface {
    /// The triangles and their hierarchy.
    pub geometry: Arc<Surface>,
    /// Linear RGB in [0, 1]; `None`: the file's material colours, else
    /// [`crate::surface::DEFAULT_COLOR`].
    pub color: Option<[f64; 3]>,
    /// Flat colour or Blinn–Phong with the scene's lights.
    pub lighting: Lighting,
    /// The file it was read from (for the output checks and messages), if any.
    pub path: Option<PathBuf>,
}

impl SceneSurface {
    /// A surface made in memory, shaded, with the file's or the default colour.
    pub fn new(geometry: Arc<Surface>) -> SceneSurface {
        SceneSurface {
            geometry,
            color: None,
            lighting: Lighting::Shaded,
            path: None,
        }
    }
}

impl Scene {
    /// A builder for a scene made in memory: the camera (with the image size), the field's
    /// name and the transfer function; everything else has the scene file's defaults.
    /// [`SceneBuilder::build`] checks it by the scene file's rules.
    ///
    /// ```
    /// use tetcast::camera::{Camera, Projection};
    /// use tetcast::glam::DVec3;
    /// use tetcast::scene::{Mode, Scene};
    /// use tetcast::transfer::{OpacityModel, TransferFunction};
    ///
    /// let camera = Camera::new(DVec3::new(3.0, 2.0, 2.0), DVec3::ZERO, DVec3::Z,
    ///                          Projection::Orthographic { height: 2.5 }, 320, 240)?;
    /// let tf = TransferFunction::from_points(
    ///     &[[0.0, 0.2, 0.2, 1.0, 0.0], [1.0, 1.0, 0.3, 0.1, 1.0]], 1.0, OpacityModel::Slab,
    ///     "transfer_function")?;
    /// let scene = Scene::builder(camera, "temperature", tf.clone()).mode(Mode::Mip).build()?;
    /// assert_eq!((scene.width(), scene.height()), (320, 240));
    /// // The same rules as a scene file, with the same JSON paths in the message:
    /// let err = Scene::builder(camera, "temperature", tf).early_termination(0.0).build();
    /// assert!(err.unwrap_err().to_string().contains("early_termination"));
    /// # Ok::<(), tetcast::Error>(())
    /// ```
    pub fn builder(
        camera: Camera,
        field: impl Into<String>,
        transfer_function: TransferFunction,
    ) -> SceneBuilder {
        SceneBuilder {
            scene: Scene {
                camera,
                field: field.into(),
                component: Component::Magnitude,
                transfer_function,
                mode: Mode::Dvr,
                background: [0.0, 0.0, 0.0, 1.0],
                early_termination: 0.999,
                integrator: Integrator::Exact,
                isosurfaces: Vec::new(),
                shading: None,
                order: Order::FrontToBack,
                depth_threshold: 0.5,
                step: None,
                interpolation: Interpolation::Trilinear,
                sampling: Sampling::Full,
                fit: None,
                surfaces: Vec::new(),
                clipping: Clipping::default(),
                samples_per_pixel: 1,
                pixel_filter: crate::base::camera::PixelFilter::Box,
                figure: figure::Figure::default(),
                camera_path: None,
                context: Context::default(),
                st_contours: None,
                shadows: None,
                backend: Backend::Cpu,
            },
        }
    }

    /// This scene with its transfer function fitted to `data`, the rendered field's range
    /// (see [`Scene::fit`]); borrowed unchanged when there is nothing to fit. Isosurfaces
    /// that were given no colour take the fitted transfer function's. A range of the data
    /// that a colour map cannot span is an error naming the field ([`fit::check_data_range`]).
    pub fn fitted(&self, data: Option<(f64, f64)>) -> Result<std::borrow::Cow<'_, Scene>> {
        let Some(f) = &self.fit else {
            return Ok(std::borrow::Cow::Borrowed(self));
        };
        if let (None, Some(r)) = (f.range, data) {
            fit::check_data_range(&self.field, r)?;
        }
        let mut s = self.clone();
        s.transfer_function = f.transfer_function(data, "transfer_function")?;
        for (iso, &from_tf) in s.isosurfaces.iter_mut().zip(&f.iso_colors_from_tf) {
            if from_tf {
                iso.color = s.transfer_function.color_opacity(iso.value).0;
            }
        }
        s.fit = None;
        Ok(std::borrow::Cow::Owned(s))
    }

    /// Read and validate a scene file; errors name the file.
    pub fn from_file(path: &Path) -> Result<Scene> {
        file::from_file(path)
    }

    /// Parse and validate a scene from JSON text.
    pub fn from_json_str(text: &str) -> Result<Scene> {
        file::from_json_str(text)
    }

    /// The compositing scheme this scene describes (validated when the scene was made).
    /// DVR with shading or isosurfaces is [`Compositing::Surfaces`] (exact), whatever the
    /// integrator.
    pub fn compositing(&self) -> Compositing {
        let et = self.early_termination;
        match self.mode {
            Mode::Dvr if self.shading.is_none() && self.isosurfaces.is_empty() => {
                match (self.integrator, self.order) {
                    (Integrator::Exact, Order::FrontToBack) => Compositing::Dvr {
                        early_termination: et,
                    },
                    (Integrator::Exact, Order::BackToFront) => Compositing::DvrBackToFront,
                    (Integrator::Preintegrated { resolution }, _) => {
                        Compositing::DvrPreintegrated {
                            resolution,
                            early_termination: et,
                        }
                    }
                    (Integrator::Riemann { step }, _) => Compositing::DvrRiemann {
                        step,
                        early_termination: et,
                    },
                }
            }
            Mode::Dvr | Mode::Iso => Compositing::Surfaces {
                volume: self.mode == Mode::Dvr,
                volume_shading: self.shading.clone(),
                // Without a shading section isosurfaces are shaded with smooth gradients.
                surface_shading: self.shading.clone().unwrap_or(Shading {
                    smooth: true,
                    ..Shading::default()
                }),
                isosurfaces: self.isosurfaces.clone(),
                early_termination: et,
            },
            Mode::Mip => Compositing::Mip,
            Mode::Average => Compositing::Average,
            Mode::Xray => Compositing::Xray,
        }
    }

    /// Check every rule a scene file's values obey (errors name the JSON path the value
    /// has in a scene file). A scene from a file or from [`SceneBuilder::build`] passes;
    /// its fields are plain data that a caller may change afterwards, so
    /// the renderer's `render` checks again before it draws (a few hundred nanoseconds).
    pub fn check(&self) -> Result<()> {
        check_options(self)?;
        check_combination(self)
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.camera.width()
    }
    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.camera.height()
    }
}

/// Builds a [`Scene`] in memory, checked by the same rules as a scene file
/// ([`SceneBuilder::build`]).
#[derive(Debug, Clone)]
pub struct SceneBuilder {
    scene: Scene,
}

impl SceneBuilder {
    /// The component of a vector field (default: the magnitude).
    pub fn component(mut self, c: Component) -> Self {
        self.scene.component = c;
        self
    }
    /// The compositing mode (default DVR).
    pub fn mode(mut self, m: Mode) -> Self {
        self.scene.mode = m;
        self
    }
    /// Background RGBA, straight (default opaque black).
    pub fn background(mut self, rgba: [f64; 4]) -> Self {
        self.scene.background = rgba;
        self
    }
    /// Opacity at which rays stop (default 0.999; 1 disables).
    pub fn early_termination(mut self, a: f64) -> Self {
        self.scene.early_termination = a;
        self
    }
    /// The DVR integrator (default exact).
    pub fn integrator(mut self, i: Integrator) -> Self {
        self.scene.integrator = i;
        if let Integrator::Riemann { step } = i {
            self.scene.step = Some(step);
        }
        self
    }
    /// Isosurfaces (iso mode, or transparent surfaces with DVR).
    pub fn isosurfaces(mut self, s: Vec<IsoSurface>) -> Self {
        self.scene.isosurfaces = s;
        self
    }
    /// Which processor renders a tet mesh (default [`Backend::Cpu`]).
    pub fn backend(mut self, b: Backend) -> Self {
        self.scene.backend = b;
        self
    }
    /// Self-shadowing (default none); the direction is normalised here (a zero or
    /// non-finite one is an error of [`SceneBuilder::build`]).
    pub fn shadows(mut self, s: Option<crate::integrate::shadow::Shadows>) -> Self {
        self.scene.shadows = s.map(|mut s| {
            if let Some(d) = s.direction.as_mut() {
                let len = d.length();
                if len > 0.0 && len.is_finite() {
                    *d /= len;
                }
            }
            s
        });
        self
    }
    /// Blinn–Phong shading.
    pub fn shading(mut self, s: Option<Shading>) -> Self {
        self.scene.shading = s;
        self
    }
    /// DVR compositing order (default front to back).
    pub fn order(mut self, o: Order) -> Self {
        self.scene.order = o;
        self
    }
    /// Opacity threshold of the depth output (default 0.5).
    pub fn depth_threshold(mut self, a: f64) -> Self {
        self.scene.depth_threshold = a;
        self
    }
    /// Sampling distance Δ of the grid marcher (and the Riemann integrator).
    pub fn step(mut self, s: Option<f64>) -> Self {
        self.scene.step = s;
        self
    }
    /// Reconstruction of regular grids.
    pub fn interpolation(mut self, i: Interpolation) -> Self {
        self.scene.interpolation = i;
        self
    }

    /// How the image plane is sampled (default: every pixel).
    pub fn sampling(mut self, s: Sampling) -> Self {
        self.scene.sampling = s;
        self
    }

    /// Rays per pixel (a square: 1, 4, 9, 16, …; default 1).
    pub fn samples_per_pixel(mut self, n: u32) -> Self {
        self.scene.samples_per_pixel = n;
        self
    }

    /// Clip planes, a crop box and the cap (see [`Clipping`]).
    pub fn clipping(mut self, c: Clipping) -> Self {
        self.scene.clipping = c;
        self
    }

    /// The pixel filter of several rays per pixel (box or tent).
    pub fn pixel_filter(mut self, f: crate::base::camera::PixelFilter) -> Self {
        self.scene.pixel_filter = f;
        self
    }

    /// Key frames of the camera (see [`camera_path::CameraPath`]).
    pub fn camera_path(mut self, p: Option<camera_path::CameraPath>) -> Self {
        self.scene.camera_path = p;
        self
    }

    /// Legend, outline, axes triad and title (see [`figure::Figure`]).
    pub fn figure(mut self, f: figure::Figure) -> Self {
        self.scene.figure = f;
        self
    }

    /// The mesh's boundary surface drawn with the volume (`None`: not drawn; see
    /// [`Boundary`]).
    pub fn boundary(mut self, b: Option<Boundary>) -> Self {
        self.scene.context.boundary = b;
        self
    }

    /// Plane slices drawn with the volume (at most [`MAX_SLICES`]; see [`Slice`]).
    pub fn slices(mut self, s: Vec<Slice>) -> Self {
        self.scene.context.slices = s;
        self
    }

    /// Spatio-temporal contours of a series (see [`StContours`]).
    pub fn st_contours(mut self, c: Option<StContours>) -> Self {
        self.scene.st_contours = c;
        self
    }

    /// Opaque surfaces (rays stop at the first one they hit).
    pub fn surfaces(mut self, s: Vec<SceneSurface>) -> Self {
        self.scene.surfaces = s;
        self
    }

    /// Check the scene (every rule of the scene file that is not about its syntax; errors
    /// name the JSON path the value has in a scene file) and return it.
    pub fn build(self) -> Result<Scene> {
        self.scene.check()?;
        Ok(self.scene)
    }
}

/// Ranges of the scalar options and of every isosurface, light and colour.
fn check_options(s: &Scene) -> Result<()> {
    if s.field.is_empty() {
        return Err(Error::scene(
            "field",
            "the field name is empty: give the name of a field of the data",
        ));
    }
    for (i, x) in s.background.iter().enumerate() {
        if !(0.0..=1.0).contains(x) {
            return Err(Error::scene(
                format!("background[{i}]"),
                format!("{} is outside [0, 1]", num(*x)),
            ));
        }
    }
    let et = s.early_termination;
    if !(et > 0.0 && et <= 1.0) {
        return Err(Error::scene(
            "early_termination",
            format!(
                "{} must be in (0, 1] (1 disables early termination)",
                num(et)
            ),
        ));
    }
    let d = s.depth_threshold;
    if !(d > 0.0 && d < 1.0) {
        return Err(Error::scene(
            "depth_threshold",
            format!("{} must be in (0, 1)", num(d)),
        ));
    }
    if let Some(st) = s.step {
        if !(st > 0.0 && st.is_finite()) {
            return Err(Error::scene(
                "step",
                format!("{} must be a positive number (world units)", num(st)),
            ));
        }
    }
    if let Integrator::Riemann { step } = s.integrator {
        if !(step > 0.0 && step.is_finite()) {
            return Err(Error::scene(
                "step",
                format!("{} must be a positive number (world units)", num(step)),
            ));
        }
    }
    if let Integrator::Preintegrated { resolution } = s.integrator {
        resolution.check("preintegration")?;
    }
    if s.isosurfaces.len() > MAX_ISOSURFACES {
        return Err(Error::scene(
            "isosurfaces",
            format!("at most {MAX_ISOSURFACES} isosurfaces"),
        ));
    }
    for (i, iso) in s.isosurfaces.iter().enumerate() {
        let p = format!("isosurfaces[{i}]");
        if !iso.value.is_finite() {
            return Err(Error::scene(
                format!("{p}.value"),
                "must be a finite number",
            ));
        }
        for (k, x) in iso.color.iter().enumerate() {
            if !(0.0..=1.0).contains(x) {
                return Err(Error::scene(
                    format!("{p}.color[{k}]"),
                    format!("{} is outside [0, 1]", num(*x)),
                ));
            }
        }
        if !(0.0..=1.0).contains(&iso.opacity) {
            return Err(Error::scene(
                format!("{p}.opacity"),
                format!("{} is outside [0, 1]", num(iso.opacity)),
            ));
        }
    }
    if let Some(sh) = &s.shading {
        file::check_shading(sh)?;
    }
    if let Sampling::Adaptive(a) = s.sampling {
        if !(0.0..=1.0).contains(&a.tolerance) {
            return Err(Error::scene(
                "sampling.tolerance",
                format!("{} is outside [0, 1]", num(a.tolerance)),
            ));
        }
        if !(1..=MAX_INITIAL_SPACING).contains(&a.initial_spacing) {
            return Err(Error::scene(
                "sampling.initial_spacing",
                format!(
                    "{} must be 1 to {MAX_INITIAL_SPACING} pixels",
                    a.initial_spacing
                ),
            ));
        }
    }
    if let Some(sh) = &s.shadows {
        check_shadows(sh)?;
    }
    check_surfaces(s)?;
    check_clipping(&s.clipping)?;
    check_context(&s.context)?;
    if let Some(c) = &s.st_contours {
        check_st_contours(c)?;
    }
    figure::check(&s.figure)?;
    if let Some(p) = &s.camera_path {
        camera_path::check(p, &s.camera)?;
    }
    let n = s.samples_per_pixel;
    let m = (n as f64).sqrt().round() as u32;
    if !(1..=MAX_SAMPLES_PER_PIXEL).contains(&n) || m * m != n {
        return Err(Error::scene(
            "samples_per_pixel",
            format!("{n}: give a square from 1 to {MAX_SAMPLES_PER_PIXEL} (1, 4, 9, 16, …)"),
        ));
    }
    Ok(())
}

/// Clip planes (finite, non-zero normals, at most [`MAX_CLIP_PLANES`]), the crop box
/// (finite, `min < max` on every axis) and the cap (needs something to cut).
pub fn check_clipping(c: &Clipping) -> Result<()> {
    if c.planes.len() > MAX_CLIP_PLANES {
        return Err(Error::scene(
            "clip_planes",
            format!("{} planes; at most {MAX_CLIP_PLANES}", c.planes.len()),
        ));
    }
    let problem = |v: glam::DVec3| {
        v.to_array()
            .into_iter()
            .find_map(crate::base::ray::coordinate_problem)
    };
    for (i, p) in c.planes.iter().enumerate() {
        if let Some(m) = problem(p.origin) {
            return Err(Error::scene(format!("clip_planes[{i}].origin"), m));
        }
        if let Some(m) = problem(p.normal) {
            return Err(Error::scene(format!("clip_planes[{i}].normal"), m));
        }
        if p.normal == glam::DVec3::ZERO {
            return Err(Error::scene(
                format!("clip_planes[{i}].normal"),
                "must be a finite, non-zero vector",
            ));
        }
    }
    if let Some(b) = &c.crop_box {
        for (k, v) in [("min", b.min), ("max", b.max)] {
            if let Some(m) = problem(v) {
                return Err(Error::scene(format!("crop_box.{k}"), m));
            }
        }
        if let Some(a) = (0..3).find(|&a| b.min[a] >= b.max[a]) {
            return Err(Error::scene(
                "crop_box",
                format!(
                    "min[{a}] = {} must be below max[{a}] = {}",
                    num(b.min[a]),
                    num(b.max[a])
                ),
            ));
        }
    }
    if c.cap && c.is_empty() {
        return Err(Error::scene(
            "cap",
            "\"cap\" needs \"clip_planes\" or \"crop_box\" (there is no cut face to draw)",
        ));
    }
    Ok(())
}

/// The checks of `st_contours`: finite levels (at most [`MAX_ST_LEVELS`]), a colour in
/// [0, 1], a width in (0, [`MAX_ST_WIDTH`]] pixels, 1 to [`MAX_ST_SAMPLES`] atoms.
pub fn check_st_contours(c: &StContours) -> Result<()> {
    let st = &c.style;
    if st.levels.len() > MAX_ST_LEVELS {
        return Err(Error::scene(
            "st_contours.levels",
            format!("at most {MAX_ST_LEVELS} levels, not {}", st.levels.len()),
        ));
    }
    if let Some((i, v)) = st.levels.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::scene(
            format!("st_contours.levels[{i}]"),
            format!("must be a finite number, not {v}"),
        ));
    }
    if st.color.iter().any(|v| !(0.0..=1.0).contains(v)) {
        return Err(Error::scene(
            "st_contours.color",
            "must be three numbers in [0, 1] (linear RGB)",
        ));
    }
    if !(st.width > 0.0 && st.width <= MAX_ST_WIDTH) {
        return Err(Error::scene(
            "st_contours.width",
            format!("must be in (0, {MAX_ST_WIDTH}] pixels, not {}", st.width),
        ));
    }
    if c.samples == 0 || c.samples > MAX_ST_SAMPLES {
        return Err(Error::scene(
            "st_contours.samples",
            format!("must be 1 to {MAX_ST_SAMPLES}, not {}", c.samples),
        ));
    }
    Ok(())
}

/// The boundary's opacity, colours and edge width (`boundary.*`), and the slices (at most
/// [`MAX_SLICES`], finite origins, finite non-zero normals: `slices[i].*`).
pub fn check_context(c: &Context) -> Result<()> {
    use crate::base::context::MAX_EDGE_WIDTH;
    if let Some(b) = &c.boundary {
        if !(0.0..=1.0).contains(&b.opacity) {
            return Err(Error::scene(
                "boundary.opacity",
                format!("{} is outside [0, 1]", num(b.opacity)),
            ));
        }
        for (key, rgb) in [("color", b.color), ("edge_color", b.edge_color)] {
            for (k, x) in rgb.iter().enumerate() {
                if !(0.0..=1.0).contains(x) {
                    return Err(Error::scene(
                        format!("boundary.{key}[{k}]"),
                        format!("{} is outside [0, 1]", num(*x)),
                    ));
                }
            }
        }
        if !(b.edge_width > 0.0 && b.edge_width <= MAX_EDGE_WIDTH) {
            return Err(Error::scene(
                "boundary.edge_width",
                format!(
                    "{} must be in (0, {}] pixels",
                    num(b.edge_width),
                    num(MAX_EDGE_WIDTH)
                ),
            ));
        }
    }
    if c.slices.len() > MAX_SLICES {
        return Err(Error::scene(
            "slices",
            format!("{} slices; at most {MAX_SLICES}", c.slices.len()),
        ));
    }
    let problem = |v: glam::DVec3| {
        v.to_array()
            .into_iter()
            .find_map(crate::base::ray::coordinate_problem)
    };
    for (i, p) in c.slices.iter().enumerate() {
        if let Some(m) = problem(p.origin) {
            return Err(Error::scene(format!("slices[{i}].origin"), m));
        }
        if let Some(m) = problem(p.normal) {
            return Err(Error::scene(format!("slices[{i}].normal"), m));
        }
        if p.normal == glam::DVec3::ZERO {
            return Err(Error::scene(
                format!("slices[{i}].normal"),
                "must be a finite, non-zero vector",
            ));
        }
    }
    Ok(())
}

/// The number of surfaces and their colours.
fn check_surfaces(s: &Scene) -> Result<()> {
    if s.surfaces.len() > MAX_SURFACES {
        return Err(Error::scene(
            "surfaces",
            format!("{} surfaces; at most {MAX_SURFACES}", s.surfaces.len()),
        ));
    }
    for (i, sf) in s.surfaces.iter().enumerate() {
        for (k, x) in sf.color.iter().flatten().enumerate() {
            if !(0.0..=1.0).contains(x) {
                return Err(Error::scene(
                    format!("surfaces[{i}].color[{k}]"),
                    format!("{} is outside [0, 1]", num(*x)),
                ));
            }
        }
    }
    Ok(())
}

/// The ranges of `shadows`: a finite, non-zero direction (when given) and an ambient
/// fraction in [0, 1].
pub fn check_shadows(sh: &crate::integrate::shadow::Shadows) -> Result<()> {
    let d = sh.direction.unwrap_or(glam::DVec3::Z);
    let len = d.length();
    if !(d.is_finite() && len > 0.0 && len.is_finite()) {
        return Err(Error::scene(
            "shadows.direction",
            format!(
                "[{}, {}, {}] must be a finite, non-zero vector (the direction the light travels)",
                num(d.x),
                num(d.y),
                num(d.z)
            ),
        ));
    }
    if !(0.0..=1.0).contains(&sh.ambient) {
        return Err(Error::scene(
            "shadows.ambient",
            format!("{} is outside [0, 1]", num(sh.ambient)),
        ));
    }
    Ok(())
}

/// Where shadows are cast: DVR (exact, front to back) and the iso mode; the light is
/// `shadows.direction` without shading and the shading's directional lights with it.
fn check_shadow_combination(s: &Scene, sh: &crate::integrate::shadow::Shadows) -> Result<()> {
    let why = if !matches!(s.mode, Mode::Dvr | Mode::Iso) {
        Some("the \"dvr\" and \"iso\" modes")
    } else if s.mode == Mode::Dvr && s.integrator != Integrator::Exact {
        Some("DVR with the exact integrator")
    } else if s.order != Order::FrontToBack {
        Some("front-to-back compositing")
    } else {
        None
    };
    if let Some(why) = why {
        return Err(Error::scene(
            "shadows",
            format!("shadows are cast in {why} only"),
        ));
    }
    match (&s.shading, sh.direction) {
        (None, None) => Err(Error::scene(
            "shadows.direction",
            "is needed without \"shading\" (the direction the light travels)",
        )),
        (Some(_), Some(_)) => Err(Error::scene(
            "shadows.direction",
            "with \"shading\" the directional lights of shading.lights cast the shadows: omit it",
        )),
        (Some(shading), None)
            if !shading
                .lights
                .iter()
                .any(|l| matches!(l, Light::Directional { .. })) =>
        {
            Err(Error::scene(
                "shadows",
                "with \"shading\" shadows are cast by its directional lights, and shading.lights has none (the headlight casts no visible shadow)",
            ))
        }
        _ => Ok(()),
    }
}

/// The rules that tie options to the mode.
fn check_combination(s: &Scene) -> Result<()> {
    if s.mode == Mode::Iso && s.isosurfaces.is_empty() {
        return Err(Error::scene(
            "isovalue",
            "\"mode\": \"iso\" needs 'isovalue' or 'isosurfaces'",
        ));
    }
    if !s.isosurfaces.is_empty() && !matches!(s.mode, Mode::Iso | Mode::Dvr) {
        return Err(Error::scene(
            "isosurfaces",
            "isosurfaces apply to the \"iso\" and \"dvr\" modes",
        ));
    }
    if s.shading.is_some() && !matches!(s.mode, Mode::Dvr | Mode::Iso) && s.surfaces.is_empty() {
        return Err(Error::scene(
            "shading",
            "shading applies to the \"dvr\" and \"iso\" modes (and to surfaces)",
        ));
    }
    if let Some(sh) = &s.shadows {
        check_shadow_combination(s, sh)?;
    }
    if s.order == Order::BackToFront
        && (s.mode != Mode::Dvr || s.shading.is_some() || !s.isosurfaces.is_empty())
    {
        return Err(Error::scene(
            "order",
            "back_to_front is available for unshaded DVR without isosurfaces",
        ));
    }
    Ok(())
}
