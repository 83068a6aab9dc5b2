//! Rendering: the drivers that turn a scene into an image.
//!
//! - [`shade_ray`]: one ray through any [`RaySource`] into the per-ray integrator of the
//!   scene's [`Compositing`] — the seam every image driver uses;
//! - [`render_tiles`]: the tile driver (every pixel centre, in parallel over tiles);
//!   [`adaptive`]: adaptive image sampling;
//! - [`render`]: a whole frame of anything [`Renderable`] (a mesh, a prepared tracer, a
//!   regular grid, a mesh spread over ranks), with the checks it needs first
//!   ([`check_image_memory`], [`check_riemann_step`]); [`render_source`]: the same for any
//!   [`RaySource`];
//! - [`empty_image_diagnosis`]: why an image shows nothing;
//! - [`overlay`]: the figure's legend, axes triad and title drawn on the finished image
//!   (the outline is an occluder, [`occlusion::OutlineLines`]).

pub mod adaptive;
pub(crate) mod checks;
pub(crate) mod context;
pub(crate) mod diagnose;
pub(crate) mod frame;
#[cfg(feature = "gpu")]
pub mod gpu;
mod gradients;
pub mod iso_colors;
pub mod occlusion;
pub mod overlay;
pub(crate) mod shade;
pub mod shadows;
pub mod st_contours;
pub(crate) mod tiles;
pub(crate) mod volume;

use std::sync::atomic::AtomicBool;

pub use adaptive::{render_adaptive, with_sampler_levers, Refinement, SamplerLevers, SamplerTimes};
pub use checks::{check_image_memory, check_riemann_step, BYTES_PER_PIXEL};
pub use diagnose::empty_image_diagnosis;
pub use frame::Frame;
pub use occlusion::{BoundingBox, DepthImage, Occluders, Occlusion, OutlineLines};
pub use shade::{
    shade_pixel, shade_ray, shade_sample, sub_pixel, sub_pixel_filtered, RayProbe, SubPixel,
};
pub use tiles::{render_tiles, TILE};
pub use volume::march_options;

use crate::base::error::{Error, Result};
use crate::base::image::Image;
use crate::integrate::composite::GradientField;
use crate::integrate::compositing::{Compositing, PixelSetup};
use crate::mesh::gradient::{Gradients, MeshGradients};
use crate::mesh::{Association, Mesh};
use crate::scene::{Backend, Integrator, Sampling, Scene};
use crate::traverse::{RaySource, Scalars, TraceStats, Tracer};
pub use crate::traverse::{WalkCacheUse, WalkCaching};

/// Progress callback: `(done, total)` — tiles for the tile driver, rays traced and pixels
/// for adaptive sampling — called from worker threads.
pub type ProgressFn<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// Refinement callback: the image so far after each round of adaptive sampling (a coarse
/// image first), and the finished image; called on the thread that called the render.
pub type RefinedFn<'a> = &'a (dyn Fn(&Refinement) + Sync);

/// Options that are not part of the scene.
#[derive(Clone, Copy, Default)]
pub struct RenderOptions<'a> {
    /// Called after each finished tile.
    pub progress: Option<ProgressFn<'a>>,
    /// Checked before each tile; when set, rendering stops with [`Error::Cancelled`].
    pub cancel: Option<&'a AtomicBool>,
    /// Also produce the depth image (ray distance where opacity passes the scene's
    /// `depth_threshold`).
    pub depth: bool,
    /// Called with the image so far after each refinement round, and with the finished
    /// image (once, for a full render). Together with `"sampling"` adaptive (τ = 0 for the
    /// exact full image) this is a progressive render.
    pub refined: Option<RefinedFn<'a>>,
    /// Another renderer's opaque pass: per pixel the ray distance where rays end
    /// ([`DepthImage`]; the camera's size). The image is then the volume in front of it
    /// (transparent where nothing is in front), to be composited over that pass.
    pub depth_in: Option<&'a DepthImage>,
    /// Empty-space skipping ([`Skipping::On`] by default): cells (or grid bricks) whose
    /// values the transfer function makes transparent are crossed without integrating,
    /// where the compositing scheme allows it. The image is the same either way; `Off` is
    /// for measuring what skipping saves.
    pub skipping: Skipping,
    /// Whether the tile driver records a frame's walks and replays them in later frames of
    /// the same mesh, camera and field association, evaluating only the new field values
    /// ([`crate::traverse::coherent`]; default [`WalkCaching::Auto`]: recorded when a frame
    /// has the last frame's key and other field values, replayed from the next on). Images
    /// are the same bit for bit either way.
    pub walk_cache: WalkCaching,
    /// The most bytes a record of a frame's walks may hold (`None`: half the memory budget,
    /// [`crate::base::budget::max_memory`]); a record that would exceed it is dropped and
    /// the frames walk ([`WalkCacheUse::OverBudget`]).
    pub walk_cache_limit: Option<u64>,
}

/// Whether a render skips empty space ([`RenderOptions::skipping`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Skipping {
    /// Skip what the transfer function makes transparent (default).
    #[default]
    On,
    /// Integrate every cell or step.
    Off,
}

/// A rendered image and what it took.
#[derive(Debug, Clone)]
pub struct RenderOutput {
    /// Premultiplied RGBA, before the background.
    pub image: Image,
    /// The mode's quantity per pixel (H×W, row 0 at the top): max scalar (MIP), mean scalar
    /// (average), optical depth (xray), ray distance of the first isosurface hit (iso);
    /// NaN where the ray misses. `None` for DVR. Where an opaque surface or the depth input
    /// ends the ray, of the part in front of it (NaN when no volume, or no isosurface, is in
    /// front).
    pub values: Option<Vec<f32>>,
    /// Ray distance where the accumulated opacity first passed the threshold (NaN where it
    /// never did; the occluder's distance where the volume in front of an opaque surface or
    /// the depth input never did), when asked for.
    pub depth: Option<Vec<f32>>,
    /// Traversal counters over all rays.
    pub stats: TraceStats,
    /// Wall-clock seconds of the render (tracing and integration).
    pub seconds: f64,
    /// Where an adaptive render's wall-clock time went (`None` for other image drivers).
    pub sampler: Option<SamplerTimes>,
    /// What the frame did with the record of its walks ([`RenderOptions::walk_cache`]).
    pub walk_cache: WalkCacheUse,
}

/// The scalars a scene selects from a mesh: one value per point or per tet.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneScalars {
    /// Point or cell values.
    pub association: Association,
    /// The values (NaN where the field is not finite, when the scene draws NaN).
    pub values: Vec<f64>,
}

impl SceneScalars {
    /// The values as the walk's scalars.
    pub fn scalars(&self) -> Scalars<'_> {
        match self.association {
            Association::Point => Scalars::Point(&self.values),
            Association::Cell => Scalars::Cell(&self.values),
        }
    }
}

/// The scalar values a scene selects from a mesh (its field and component), under the NaN
/// rule ([`check_non_finite`]): NaN or infinite values are an error naming the field unless
/// the scene sets `transfer_function.nan_color`; then they are all NaN, drawn in that
/// colour. Every render of a mesh (the command line with or without a scene, a series'
/// steps, a distributed render, the Python and C bindings) takes its scalars from here.
pub fn scene_scalars(mesh: &Mesh, scene: &Scene) -> Result<SceneScalars> {
    let f = mesh.field(&scene.field)?;
    let mut v = f.scalars(scene.component)?;
    if check_non_finite(f, &v, &scene.transfer_function)? {
        v.iter_mut()
            .filter(|x| !x.is_finite())
            .for_each(|x| *x = f64::NAN);
    }
    Ok(SceneScalars {
        association: f.association,
        values: v,
    })
}

/// The NaN rule for the `values` selected from field `f`: `Ok(false)` when all are finite;
/// `Ok(true)` when some are not and `tf` draws NaN (it has a NaN colour, which only the
/// scene's `transfer_function.nan_color` gives: a colour map's own NaN colour, of a preset
/// or of a ParaView file, does not); otherwise an error naming the field, the count and the
/// first such value, and `nan_color`.
pub fn check_non_finite(
    f: &crate::mesh::Field,
    values: &[f64],
    tf: &crate::base::transfer::TransferFunction,
) -> Result<bool> {
    let bad = values.iter().filter(|x| !x.is_finite()).count();
    if bad == 0 {
        return Ok(false);
    }
    if tf.nan_style().is_some() {
        return Ok(true);
    }
    let at = match f.non_finite {
        Some(nf) => format!(
            " (first at {} {} component {})",
            f.association, nf.first_tuple, nf.first_component
        ),
        None => String::new(),
    };
    Err(Error::Field(format!(
        "{} field '{}' has {bad} NaN or infinite values{at}; set \"transfer_function.nan_color\" in the scene to draw them (a colour map's own NaN colour is not used), or render another field",
        f.association,
        crate::base::text::short(&f.name)
    )))
}

/// What [`render`] draws: a tet [`Mesh`], a [`Tracer`] prepared for one (reuse it across
/// frames when only the camera changes), a regular grid ([`crate::grid::Volume`]), or a
/// mesh spread over ranks ([`crate::distributed::Distributed`]).
pub trait Renderable {
    /// What a render gives: a [`RenderOutput`], or for a distributed render each rank's
    /// share of it.
    type Output;
    /// Render `scene` (already checked by [`render`]) with `opts`.
    fn render_checked(&self, scene: &Scene, opts: &RenderOptions) -> Result<Self::Output>;
}

/// Render `scene` on `data` (see [`Renderable`]): the one entry of every render. The scene
/// is checked first ([`Scene::check`]). A transfer function still to be fitted
/// ([`Scene::fit`]) is fitted to the range of the scene's field; the scene's figure is
/// drawn (the outline of the data's box by the rays, the legend, axes and title on the
/// finished image, [`overlay::apply`]).
///
/// ```
/// use tetcast::{Mesh, camera::{Camera, Projection}};
/// use tetcast::transfer::{OpacityModel, TransferFunction};
/// use tetcast::render::{render, RenderOptions};
/// use tetcast::scene::Scene;
/// use tetcast::glam::DVec3;
///
/// let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
/// let mut mesh = Mesh::from_arrays(&points, &[[0, 1, 2, 3]])?;
/// mesh.add_point_field("f", 1, &[0.0, 1.0, 0.5, 0.2])?;
/// let camera = Camera::new(DVec3::splat(2.0), DVec3::ZERO, DVec3::Z,
///                          Projection::Perspective { fov_y_deg: 40.0 }, 32, 24)?;
/// // (s, r, g, b, a) control points; opacity per unit distance 0.5 of the mesh's units
/// let points = [[0.0, 0.0, 0.0, 1.0, 0.0], [1.0, 1.0, 0.0, 0.0, 0.8]];
/// let tf = TransferFunction::from_points(&points, 0.5, OpacityModel::Slab, "transfer_function")?;
/// let scene = Scene::builder(camera, "f", tf).build()?;
/// let out = render(&mesh, &scene, &RenderOptions::default())?;
/// assert_eq!((out.image.width, out.image.height), (32, 24));
/// assert!(out.image.pixels.iter().any(|p| p[3] > 0.0)); // the tet is in view
/// # Ok::<(), tetcast::Error>(())
/// ```
pub fn render<D: Renderable + ?Sized>(
    data: &D,
    scene: &Scene,
    opts: &RenderOptions,
) -> Result<D::Output> {
    scene.check()?;
    data.render_checked(scene, opts)
}

impl Renderable for Mesh {
    type Output = RenderOutput;
    fn render_checked(&self, scene: &Scene, opts: &RenderOptions) -> Result<RenderOutput> {
        let s = scene_scalars(self, scene)?;
        let tracer = frame_tracer(self, s.scalars(), &scene.camera)?;
        tracer.render_checked(scene, opts)
    }
}

impl Renderable for Tracer<'_> {
    type Output = RenderOutput;
    fn render_checked(&self, scene: &Scene, opts: &RenderOptions) -> Result<RenderOutput> {
        if on_gpu(scene, opts, self.scalars())? {
            return gpu_frame(self, scene, opts);
        }
        let figure = FigureData::of_mesh(self.mesh(), scene);
        let over = FrameOverrides {
            figure: Some(&figure),
            ..Default::default()
        };
        prepare_frame(self, scene, opts, &over, |frame, scene| {
            drive(frame, scene, opts, &figure)
        })
    }
}

/// Whether the scene's backend puts this frame of a tet mesh on the GPU: never for
/// [`Backend::Cpu`]; for [`Backend::Gpu`] always, or the error saying why it cannot (no GPU
/// backend in this build, no adapter, a scene key it does not draw yet); for
/// [`Backend::Auto`] when it can.
fn on_gpu(scene: &Scene, opts: &RenderOptions, scalars: Scalars) -> Result<bool> {
    #[cfg(feature = "gpu")]
    {
        match scene.backend {
            Backend::Cpu => Ok(false),
            Backend::Gpu => match gpu::unsupported(scene, opts, Some(scalars)) {
                Some(e) => Err(e),
                None => gpu::device().map(|_| true),
            },
            Backend::Auto => {
                Ok(gpu::unsupported(scene, opts, Some(scalars)).is_none() && gpu::device().is_ok())
            }
        }
    }
    #[cfg(not(feature = "gpu"))]
    {
        let _ = (opts, scalars);
        match scene.backend {
            Backend::Cpu | Backend::Auto => Ok(false),
            Backend::Gpu => Err(no_gpu_build()),
        }
    }
}

/// The error of `"backend": "gpu"` in a build without the GPU backend.
#[cfg(not(feature = "gpu"))]
fn no_gpu_build() -> Error {
    Error::scene(
        "backend",
        "this build of tetcast has no GPU backend: build it with `--features gpu` (or render with \"backend\": \"cpu\")",
    )
}

/// The error of `"backend": "gpu"` for data other than a tet mesh (`what`); `auto` renders
/// it on the CPU.
pub(crate) fn require_cpu(scene: &Scene, what: &str) -> Result<()> {
    match scene.backend {
        Backend::Gpu => Err(Error::scene(
            "backend",
            format!("the GPU backend renders tetrahedral meshes on one machine, not {what}: use \"cpu\" or \"auto\""),
        )),
        Backend::Cpu | Backend::Auto => Ok(()),
    }
}

/// `scene` with a transfer function still to be fitted fitted to the range of the tracer's
/// mesh's field (borrowed unchanged when there is nothing to fit).
fn fitted_to<'s>(tracer: &Tracer, scene: &'s Scene) -> Result<std::borrow::Cow<'s, Scene>> {
    let range = scene.fit.as_ref().and_then(|_| {
        tracer
            .mesh()
            .field(&scene.field)
            .ok()
            .and_then(|f| f.range(scene.component))
    });
    scene.fitted(range)
}

/// A frame on the GPU, with the scene's transfer function fitted as on the CPU.
#[cfg(feature = "gpu")]
fn gpu_frame(tracer: &Tracer, scene: &Scene, opts: &RenderOptions) -> Result<RenderOutput> {
    let scene = &*fitted_to(tracer, scene)?;
    gpu::render(tracer, scene, opts)
}

#[cfg(not(feature = "gpu"))]
fn gpu_frame(_: &Tracer, _: &Scene, _: &RenderOptions) -> Result<RenderOutput> {
    Err(no_gpu_build())
}

/// A tracer prepared for one frame of `camera`: the perspective eye located in its tet (rays
/// start there when it is inside the mesh) and the boundary faces binned per image tile for
/// the entry search. Both are per-frame work (O(n) and O(boundary faces)), done once for a
/// run of frames with the same camera on the same mesh ([`Tracer::for_camera`]: a series
/// swapping fields); the images are the same as with a plain [`Tracer::new`].
pub fn frame_tracer<'a>(
    mesh: &'a Mesh,
    scalars: Scalars<'a>,
    camera: &crate::base::camera::Camera,
) -> Result<Tracer<'a>> {
    Ok(Tracer::new(mesh, scalars)?.for_camera(camera))
}

/// What a figure needs to know of the data beyond the scene: the box its outline draws and
/// the legend's default title.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FigureData {
    /// The data's bounding box (`None`: no outline).
    pub bounds: Option<BoundingBox>,
    /// The legend's default title ([`overlay::field_label`]); `None`: the field's name.
    pub label: Option<String>,
}

impl FigureData {
    /// What the figure of `scene` needs of `mesh` (nothing when the scene has no figure).
    pub fn of_mesh(mesh: &Mesh, scene: &Scene) -> FigureData {
        if scene.figure == crate::scene::figure::Figure::default() {
            return FigureData::default();
        }
        let (min, max) = mesh.bounds();
        let components = mesh.field(&scene.field).ok().map(|f| f.components);
        FigureData {
            bounds: Some(BoundingBox { min, max }),
            label: Some(overlay::field_label(
                &scene.field,
                scene.component,
                components,
            )),
        }
    }
}

/// The frame of `scene` on `tracer` as [`Renderable`] for a tracer prepares it (transfer function
/// fitted to the field's range, the Riemann step checked, gradients, occluders, the
/// outline's box as an occluder), handed to `f` with the fitted scene; `over` replaces
/// what a distributed render computes over all ranks.
pub(crate) fn prepare_frame<R>(
    tracer: &Tracer,
    scene: &Scene,
    opts: &RenderOptions,
    over: &FrameOverrides,
    f: impl FnOnce(&Frame<'_, Tracer<'_>>, &Scene) -> Result<R>,
) -> Result<R> {
    let scene = &*fitted_to(tracer, scene)?;
    if let Integrator::Riemann { step } = scene.integrator {
        let (lo, hi) = tracer.mesh().bounds();
        check_riemann_step(step, lo, hi, &scene.camera)?;
    }
    let compositing = scene.compositing();
    let computed;
    let grads = match (compositing.needs_gradients(), tracer.scalars()) {
        (false, _) => None,
        (true, Scalars::Point(s)) => match over.gradients {
            Some(g) => Some(g),
            None => {
                computed = Gradients::compute(tracer.mesh(), s, compositing.smooth_gradients());
                Some(&computed)
            }
        },
        (true, Scalars::Cell(_)) => {
            return Err(Error::Field(format!(
                "field '{}' is a cell field (constant per tet): isosurfaces and shading need a point field",
                crate::base::text::short(&scene.field)
            )))
        }
    };
    let bound = grads.map(|g| MeshGradients::new(tracer.mesh(), g));
    let iso_colors = iso_colors::MeshIsoColors::new(
        tracer.mesh(),
        &scene.transfer_function,
        &scene.isosurfaces,
    )?;
    let regions = match scene.sampling {
        Sampling::Adaptive(_) => Some(
            tracer
                .mesh()
                .derived(|m| crate::mesh::topology::component_labels(&m.adjacency().neighbors)),
        ),
        Sampling::Full => None,
    };
    // Self-shadowing: each light's transmittance at the vertices (cached in the mesh) or by
    // secondary walks per sample point, and at isosurface hits.
    let frame_shadows = match &scene.shadows {
        None => None,
        Some(sh) => {
            let (lights, volume, isosurfaces): (_, _, &[_]) = match &compositing {
                Compositing::Surfaces {
                    volume,
                    isosurfaces,
                    ..
                } => (
                    scene.shading.as_ref().map(|s| s.lights.as_slice()),
                    *volume,
                    isosurfaces,
                ),
                _ => (None, true, &[]),
            };
            Some(shadows::FrameShadows::new(
                tracer,
                shadows::ShadowScene {
                    shadows: sh,
                    tf: &scene.transfer_function,
                    clip: &scene.clipping,
                    lights,
                    volume,
                    isosurfaces,
                },
            )?)
        }
    };
    let shadow_lights = frame_shadows.as_ref().map(|f| f.lights());
    let lost = || frame_shadows.as_ref().map_or(0, |f| f.lost_rays());
    let shadow = match (&frame_shadows, &shadow_lights) {
        (Some(f), Some(l)) => Some(ShadowSources {
            lights: l,
            ambient: f.ambient(),
            lost: &lost,
        }),
        _ => None,
    };
    let no_figure = FigureData::default();
    frame_source(
        tracer,
        over.figure.unwrap_or(&no_figure),
        shadow,
        bound.as_ref().map(|b| b as &dyn GradientField),
        iso_colors
            .as_ref()
            .map(|c| c as &dyn crate::integrate::iso::IsoColors),
        regions.as_ref().map(|r| r.labels.as_slice()),
        scene,
        &compositing,
        opts,
        over.max_grad,
        f,
    )
}

/// The scene key of the first context part `ctx` asks for (`boundary`, `slices`), if any.
pub(crate) fn context_key(ctx: &crate::base::context::Context) -> Option<&'static str> {
    if ctx.boundary.is_some() {
        Some("boundary")
    } else if !ctx.slices.is_empty() {
        Some("slices")
    } else {
        None
    }
}

/// What a caller puts into a frame instead of what [`prepare_frame`] would compute or
/// leave out: the figure's data (the outline), and for a distributed render the gradients
/// (vertex gradients completed across ranks) and their largest magnitude over all ranks.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct FrameOverrides<'a> {
    /// The figure's data (`None`: no outline).
    pub figure: Option<&'a FigureData>,
    /// Replaces the gradients' largest magnitude.
    pub max_grad: Option<f64>,
    /// The gradients to use (`None`: computed from the frame's scalars).
    pub gradients: Option<&'a Gradients>,
}

/// What a [`RaySource`] brings to [`render_source`] besides its rays; the default is
/// nothing (no gradients, one region, no outline).
#[derive(Clone, Copy, Default)]
pub struct SourceData<'a> {
    /// The field's gradients: needed when the scheme shades or has surfaces.
    pub gradients: Option<&'a dyn GradientField>,
    /// Each cell's region, for adaptive sampling (`None`: one region).
    pub regions: Option<&'a [u32]>,
    /// What the scene's figure needs of the data: its box for the outline (drawn by the
    /// rays, an occluder) and the legend's title.
    pub figure: Option<&'a FigureData>,
}

/// The lower-level entry: render any [`RaySource`] (a tet walker, a grid marcher, or a
/// caller's own) with the scene's compositing and camera, through the scene's image driver
/// (the tile driver, or adaptive sampling); the scene's figure is drawn
/// ([`overlay::apply`]; the refinement callback's images are without it). The scene is
/// checked first; its transfer function is used as it is (not fitted).
pub fn render_source<Src: RaySource>(
    src: &Src,
    data: &SourceData,
    scene: &Scene,
    opts: &RenderOptions,
) -> Result<RenderOutput> {
    scene.check()?;
    let no_figure = FigureData::default();
    let figure = data.figure.unwrap_or(&no_figure);
    frame_source(
        src,
        figure,
        None,
        data.gradients,
        None,
        data.regions,
        scene,
        &scene.compositing(),
        opts,
        None,
        |frame, scene| drive(frame, scene, opts, figure),
    )
}

/// The frame's image driver: the tile loop, or adaptive sampling; then the figure's
/// overlay.
fn drive<Src: RaySource>(
    frame: &Frame<'_, Src>,
    scene: &Scene,
    opts: &RenderOptions,
    figure: &FigureData,
) -> Result<RenderOutput> {
    let mut out = match &scene.sampling {
        Sampling::Full => render_tiles(frame, opts),
        Sampling::Adaptive(a) => render_adaptive(frame, a, opts),
    }?;
    if let Some(lost) = frame.secondary_lost {
        out.stats.lost_rays += lost();
    }
    if scene.figure.has_overlay() {
        let label = figure
            .label
            .clone()
            .unwrap_or_else(|| overlay::field_label(&scene.field, scene.component, None));
        overlay::apply(&mut out.image, scene, &label);
    }
    Ok(out)
}

/// A frame's shadow sources, per light ([`shadows::FrameShadows`]).
#[derive(Clone, Copy)]
struct ShadowSources<'a> {
    lights: &'a [Option<crate::integrate::shadow::LightShadow<'a>>],
    ambient: Option<f64>,
    /// Secondary rays lost so far.
    lost: &'a (dyn Fn() -> u64 + Sync),
}

/// The [`Frame`] of `scene` for `src` (see [`render_source`]), handed to `f`; `figure`
/// gives the outline's box (an occluder).
#[allow(clippy::too_many_arguments)]
fn frame_source<Src: RaySource, R>(
    src: &Src,
    figure: &FigureData,
    shadows: Option<ShadowSources<'_>>,
    grads: Option<&dyn GradientField>,
    iso_colors: Option<&dyn crate::integrate::iso::IsoColors>,
    regions: Option<&[u32]>,
    scene: &Scene,
    compositing: &Compositing,
    opts: &RenderOptions,
    max_grad: Option<f64>,
    f: impl FnOnce(&Frame<'_, Src>, &Scene) -> Result<R>,
) -> Result<R> {
    if shadows.is_none() && scene.shadows.is_some() {
        return Err(Error::scene(
            "shadows",
            "shadows are cast through tetrahedral meshes only (not this data source)",
        ));
    }
    if grads.is_none() && compositing.needs_gradients() {
        return Err(Error::Unsupported(
            "shading and isosurfaces need gradients of the field".into(),
        ));
    }
    if let (None, Some(i)) = (
        iso_colors,
        scene.isosurfaces.iter().position(|i| i.color_by.is_some()),
    ) {
        return Err(Error::scene(
            format!("isosurfaces[{i}].color_by"),
            "colouring an isosurface by another field needs a tet mesh's fields (not this data source)",
        ));
    }
    check_image_memory(scene.width(), scene.height())?;
    if !Src::DRAWS_CONTEXT {
        if let Some(key) = context_key(&scene.context) {
            return Err(Error::scene(
                key,
                "the boundary surface and slices are drawn for tetrahedral meshes only (this data is not one)",
            ));
        }
    }
    // Empty-space skipping: only the exact DVR integrator uses it (the other schemes see
    // every segment, and the surfaces' volume is shaded).
    let tf = &scene.transfer_function;
    let transparent = match (compositing, opts.skipping) {
        (Compositing::Dvr { .. } | Compositing::DvrPreintegrated { .. }, Skipping::On) => {
            src.transparent_cells(&tf.transparent_ranges())
        }
        (Compositing::Dvr { .. } | Compositing::DvrPreintegrated { .. }, Skipping::Off)
        | (
            Compositing::DvrBackToFront
            | Compositing::DvrRiemann { .. }
            | Compositing::Surfaces { .. }
            | Compositing::Mip
            | Compositing::Average
            | Compositing::Xray,
            _,
        ) => None,
    };
    // The pre-integration table of this frame's transfer function (cached between frames).
    let table = match compositing {
        Compositing::DvrPreintegrated { resolution, .. } => Some(
            crate::integrate::PreintTable::cached(tf, *resolution, "preintegration")?,
        ),
        _ => None,
    };
    let setup = PixelSetup {
        compositing,
        tf: &scene.transfer_function,
        grads,
        max_grad: max_grad.unwrap_or_else(|| grads.map_or(0.0, |g| g.max_magnitude())),
        depth_threshold: opts.depth.then_some(scene.depth_threshold),
        clip: &scene.clipping,
        samples_per_pixel: scene.samples_per_pixel,
        pixel_filter: scene.pixel_filter,
        transparent: transparent.as_ref(),
        preintegration: table.as_deref(),
        context: &scene.context,
        iso_colors,
        shadows: shadows.and_then(|s| {
            // Unshaded DVR without isosurfaces: the shadowed exact integrator.
            let l = s.lights.first().copied().flatten()?;
            Some(crate::integrate::shadow::ShadowSetup {
                field: l.volume?,
                ambient: s.ambient?,
            })
        }),
        surface_shadows: shadows.map(|s| crate::integrate::shadow::SurfaceShadowSetup {
            lights: s.lights,
            ambient: s.ambient,
        }),
    };
    // Opaque surfaces and the depth input (see `occlusion`): every ray ends at the first.
    if let Some(d) = opts.depth_in {
        if (d.width, d.height) != (scene.width(), scene.height()) {
            return Err(Error::Unsupported(format!(
                "the depth input is {}x{}, the image {}x{}: they must be the same size",
                d.width,
                d.height,
                scene.width(),
                scene.height()
            )));
        }
    }
    let surface_shading = scene.shading.clone().unwrap_or_default();
    let outline = match (&scene.figure.outline, &figure.bounds) {
        (Some(o), Some(b)) => Some(OutlineLines::new(
            b,
            &scene.camera,
            o.color
                .unwrap_or_else(|| crate::scene::figure::contrast_color(scene.background)),
            o.width
                .unwrap_or_else(|| (scene.width().min(scene.height()) as f64 / 400.0).max(1.0)),
        )),
        _ => None,
    };
    let occluders = Occluders::new(&scene.surfaces, &surface_shading, opts.depth_in)
        .with_outline(outline.as_ref());
    let frame = Frame {
        src,
        camera: &scene.camera,
        setup: &setup,
        occluders: &occluders,
        regions,
        values: compositing.has_values(),
        secondary_lost: shadows.map(|s| s.lost),
    };
    f(&frame, scene)
}
