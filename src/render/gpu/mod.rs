//! The GPU backend (`"backend": "gpu"`; the `gpu` feature): the tet walk and the integrators
//! in a WGSL compute shader (`src/render/gpu/walk.wgsl`), one invocation per pixel, through wgpu (Vulkan, Metal or DX12; Mesa's lavapipe where
//! there is no GPU).
//!
//! **What runs there.** Per pixel centre: the camera ray, the clipping's kept range, the
//! boundary entry from the mesh's BVH over boundary faces (closest first, re-entries after
//! each exit, as the CPU's entry stream; a perspective eye inside the mesh starts its rays in
//! the tet the tracer located it in, a ray of an orthographic camera starting inside the
//! mesh's box walks from its first entry behind it), the Garrity walk through face adjacency, and on
//! each linear segment the scheme's exact integrator: exact DVR front to back (pieces
//! between transfer-function knots, the moment series or Gauss–Legendre for `P`, early
//! termination), MIP, average and X-ray, and the surfaces compositor without volume
//! shading (the iso mode; isosurfaces inside DVR): the shader finds each isosurface hit
//! (exact root of the linear scalar, in ray order) and integrates the volume between hits,
//! recording up to 4 hits per pass (later passes record the next ones of the rays that had
//! more); the hits are shaded and composited on the CPU (`SurfaceColors`, the CPU's
//! gradients and Blinn–Phong). The mode's value is mapped through the transfer function on
//! the CPU by the same function the CPU integrators use.
//!
//! **Watertight in f32.** Vertices are stored relative to the mesh's centre and projected
//! onto the plane perpendicular to the ray by one function, so a vertex gets the same
//! projection from every tet; every decision is the sign of an edge orientation evaluated
//! from the edge's lower vertex id to its higher one (negated the other way), so neighbours
//! agree exactly whatever the compiler fuses, and an exact zero is decided by the CPU's
//! symbolic perturbation. A step whose three f32 signs agree (which exact arithmetic never
//! gives: the ray passes within rounding of the new vertex) flips the smallest one and goes
//! on through a face of the same tet; it is counted with the perturbed decisions
//! ([`TraceStats::degenerate_resolved`]). Rays that fail (the step bound) are counted in
//! [`TraceStats::lost_rays`] as on the CPU.
//!
//! **Data.** The mesh's arrays (points as f32 `vec4`, tets, neighbours, BVH nodes and faces:
//! 16 + 32 bytes per tet and point, plus the BVH) are uploaded once per mesh and kept with
//! it; a frame uploads its scalars (4 bytes each), the camera and the transfer function, and
//! reads the image back in bands of rows (at most [`BAND_PIXELS`] pixels each), so the
//! image size is bounded by the host's budget only. An array larger than the adapter's
//! largest storage binding is an error naming both sizes.
//!
//! **Not on the GPU** (a one-line error naming the scene key; `"backend": "auto"` renders
//! these on the CPU): shading of the volume, isosurfaces coloured by a field, shadows, opaque surfaces,
//! the cap, more than one sample per pixel, adaptive sampling, back-to-front order, the
//! Riemann and pre-integrated integrators, the boundary surface and slices, the outline,
//! depth output and input, and NaN scalars.

use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

use glam::DVec3;

use super::{FigureData, RenderOptions, RenderOutput};
use crate::base::error::{Error, Result};
use crate::base::image::Image;
use crate::integrate::compositing::Compositing;
use crate::mesh::Mesh;
use crate::scene::{Integrator, Order, Sampling, Scene};
use crate::traverse::bvh::BoundaryBvh;
use crate::traverse::{Scalars, TraceStats, Tracer, WalkCacheUse};

/// The shader.
const SHADER: &str = include_str!("walk.wgsl");

/// Most transfer-function pieces (knots + 1) the shader's uniform table holds.
pub const MAX_TF_PIECES: usize = 1024;

/// Most pixels computed and read back per submission: a band of whole rows.
pub const BAND_PIXELS: u64 = 1 << 20;

/// The shader's workgroup side (8 × 8 invocations).
const WORKGROUP: u32 = 8;

/// Host bytes per pixel of a GPU frame at its peak: the colour and the counters read back
/// (16 + 16), the value (4), and for isosurfaces each pixel's compositing state and first
/// hit (32 + 8); charged to the memory budget before anything is allocated.
pub const HOST_BYTES_PER_PIXEL: u128 = 16 + 16 + 4 + 32 + 8;

/// Bytes of one transfer-function piece in the shader's table (three `vec4<f32>`).
const LIN_BYTES: usize = 48;

/// The adapter the backend runs on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterInfo {
    /// The adapter's name (e.g. "NVIDIA H100", "llvmpipe (LLVM 15.0.6, 256 bits)").
    pub name: String,
    /// The graphics API (Vulkan, Metal, Dx12).
    pub backend: String,
    /// Discrete, integrated, virtual GPU or CPU (a software rasteriser).
    pub device_type: String,
    /// The driver and its version.
    pub driver: String,
}

/// The device, its queue and the compiled pipeline: opened once per process
/// ([`device`]).
pub struct GpuDevice {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    info: AdapterInfo,
    limits: wgpu::Limits,
    /// The first error the device reported outside an error scope (validation, lost
    /// device), taken by the frame that sees it.
    errors: Arc<Mutex<Option<String>>>,
}

impl GpuDevice {
    /// The adapter.
    pub fn info(&self) -> &AdapterInfo {
        &self.info
    }
    /// The largest storage buffer binding the device accepts (bytes).
    pub fn max_binding(&self) -> u64 {
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
    }
    fn take_error(&self) -> Option<String> {
        self.errors.lock().ok().and_then(|mut e| e.take())
    }
}

static DEVICE: OnceLock<std::result::Result<Arc<GpuDevice>, String>> = OnceLock::new();

/// The GPU device, opened on first use and shared by every later render: the adapter wgpu
/// prefers (high performance; `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` choose another), with
/// the adapter's own limits. An error when there is none, naming what was looked for.
pub fn device() -> Result<Arc<GpuDevice>> {
    match DEVICE.get_or_init(|| open().map(Arc::new)) {
        Ok(d) => Ok(d.clone()),
        Err(e) => Err(Error::Unsupported(e.clone())),
    }
}

fn open() -> std::result::Result<GpuDevice, String> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let opts = wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        force_fallback_adapter: false,
        compatible_surface: None,
        apply_limit_buckets: false,
    };
    let adapter = pollster::block_on(instance.request_adapter(&opts)).map_err(|e| {
        format!(
            "no GPU adapter found for the GPU backend (wgpu looked for Vulkan, Metal and DX12 adapters: {e}); on Linux without a GPU install Mesa's software Vulkan (mesa-vulkan-drivers), or render with \"backend\": \"cpu\""
        )
    })?;
    let ai = adapter.get_info();
    let info = AdapterInfo {
        name: ai.name.clone(),
        backend: format!("{:?}", ai.backend),
        device_type: format!("{:?}", ai.device_type),
        driver: format!("{} {}", ai.driver, ai.driver_info)
            .trim()
            .to_string(),
    };
    let mut limits = adapter.limits();
    // The shader uses 8 storage buffers and 2 uniform buffers per stage.
    if limits.max_storage_buffers_per_shader_stage < 8 {
        return Err(format!(
            "the GPU adapter '{}' binds {} storage buffers per shader stage; the GPU backend needs 8",
            info.name, limits.max_storage_buffers_per_shader_stage
        ));
    }
    if (limits.max_uniform_buffer_binding_size as usize) < MAX_TF_PIECES * LIN_BYTES {
        return Err(format!(
            "the GPU adapter '{}' binds uniform buffers of {} bytes; the GPU backend needs {}",
            info.name,
            limits.max_uniform_buffer_binding_size,
            MAX_TF_PIECES * LIN_BYTES
        ));
    }
    limits.max_compute_workgroups_per_dimension =
        limits.max_compute_workgroups_per_dimension.max(1);
    let desc = wgpu::DeviceDescriptor {
        label: Some("tetcast"),
        required_features: wgpu::Features::empty(),
        required_limits: limits.clone(),
        memory_hints: wgpu::MemoryHints::Performance,
        ..Default::default()
    };
    let (device, queue) = pollster::block_on(adapter.request_device(&desc))
        .map_err(|e| format!("the GPU adapter '{}' gave no device: {e}", info.name))?;
    let errors: Arc<Mutex<Option<String>>> = Arc::new(Mutex::new(None));
    let sink = errors.clone();
    device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
        if let Ok(mut slot) = sink.lock() {
            slot.get_or_insert_with(|| first_line(&e.to_string()));
        }
    }));
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("tetcast walk"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let entry = |binding: u32, ty: wgpu::BufferBindingType| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let read = wgpu::BufferBindingType::Storage { read_only: true };
    let write = wgpu::BufferBindingType::Storage { read_only: false };
    let uniform = wgpu::BufferBindingType::Uniform;
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("tetcast walk"),
        entries: &[
            entry(0, uniform),
            entry(1, uniform),
            entry(2, read),
            entry(3, read),
            entry(4, read),
            entry(5, read),
            entry(6, read),
            entry(7, read),
            entry(8, write),
            entry(9, write),
        ],
    });
    let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("tetcast walk"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("tetcast walk"),
        layout: Some(&pl),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(format!(
            "the GPU backend's shader did not compile on '{}': {}",
            info.name,
            first_line(&e.to_string())
        ));
    }
    Ok(GpuDevice {
        device,
        queue,
        pipeline,
        layout,
        info,
        limits,
        errors,
    })
}

/// The first line of a (wgpu) message, trimmed.
fn first_line(s: &str) -> String {
    s.lines()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .unwrap_or("unknown error")
        .to_string()
}

/// What the GPU backend does not draw in `scene` (with `opts` and the frame's scalars): the
/// error naming the first such scene key, or `None` when it draws all of it. An image whose
/// frame would exceed the memory budget ([`HOST_BYTES_PER_PIXEL`]) is the budget's error.
pub fn unsupported(scene: &Scene, opts: &RenderOptions, scalars: Option<Scalars>) -> Option<Error> {
    let (w, h) = (scene.width(), scene.height());
    if let Err(e) = crate::base::budget::check_items(
        || format!("an image of {w}x{h} pixels on the GPU backend"),
        w as u128 * h as u128,
        HOST_BYTES_PER_PIXEL,
    ) {
        return Some(e);
    }
    let no = |key: &str, what: &str| {
        Some(Error::scene(
            key,
            format!("{what} is not drawn by the GPU backend yet (\"backend\": \"cpu\" or \"auto\" draws it)"),
        ))
    };
    if scene.shading.is_some() && scene.mode == crate::scene::Mode::Dvr {
        return no("shading", "shading of the volume");
    }
    if let Some(i) = scene.isosurfaces.iter().position(|i| i.color_by.is_some()) {
        return no(
            &format!("isosurfaces[{i}].color_by"),
            "colouring an isosurface by a field",
        );
    }
    if scene.shadows.is_some() {
        return no("shadows", "self-shadowing");
    }
    if !scene.surfaces.is_empty() {
        return no("surfaces", "an opaque surface");
    }
    if scene.clipping.cap {
        return no("cap", "the cap of a cut");
    }
    if scene.samples_per_pixel > 1 {
        return no("samples_per_pixel", "more than one ray per pixel");
    }
    if let Sampling::Adaptive(_) = scene.sampling {
        return no("sampling", "adaptive sampling");
    }
    if scene.order == Order::BackToFront {
        return no("order", "back-to-front compositing");
    }
    match scene.integrator {
        Integrator::Exact => {}
        Integrator::Riemann { .. } => return no("integrator", "the riemann integrator"),
        _ => return no("integrator", "the pre-integrated integrator"),
    }
    if let Some(key) = super::context_key(&scene.context) {
        return no(key, "the boundary surface or a slice");
    }
    if scene.figure.outline.is_some() {
        return no("outline", "the outline");
    }
    if opts.depth {
        return no("depth_threshold", "depth output");
    }
    if opts.depth_in.is_some() {
        return Some(Error::Unsupported(
            "a depth input is not taken by the GPU backend yet (render on the CPU)".into(),
        ));
    }
    if scene.transfer_function.lins().len() > MAX_TF_PIECES {
        return Some(Error::scene(
            "transfer_function",
            format!(
                "{} pieces: the GPU backend takes at most {} (knots + 1)",
                scene.transfer_function.lins().len(),
                MAX_TF_PIECES
            ),
        ));
    }
    let values = match scalars {
        Some(Scalars::Point(v) | Scalars::Cell(v)) => v,
        None => &[],
    };
    if let Some(i) = values.iter().position(|x| !x.is_finite()) {
        return Some(Error::scene(
            "transfer_function.nan_color",
            format!("NaN scalars (the first at {i}) are not drawn by the GPU backend yet (\"backend\": \"cpu\" draws them)"),
        ));
    }
    if let Some(i) = values.iter().position(|x| x.abs() > f32::MAX as f64) {
        return Some(Error::Field(format!(
            "the GPU backend computes in f32: scalar {i} is {:e}, beyond its range",
            values[i]
        )));
    }
    None
}

/// The mesh's arrays on the device, uploaded once per mesh (kept in [`Mesh::derived`]).
struct GpuMesh {
    /// The origin of the f32 coordinates (the mesh box's centre), world units.
    centre: DVec3,
    points: wgpu::Buffer,
    tets: wgpu::Buffer,
    nbrs: wgpu::Buffer,
    nodes: wgpu::Buffer,
    faces: wgpu::Buffer,
    n_nodes: u32,
    n_tets: u32,
    /// The box with a margin, relative to `centre`.
    box_lo: [f32; 3],
    box_hi: [f32; 3],
    /// The rounding slack of re-entries (world units).
    slack: f32,
    /// Re-entries may lie behind the last exit (non-conforming faces).
    reenter_behind: bool,
}

/// The upload of a mesh, or why it failed (cached either way: the same mesh fails the same
/// way on the same device).
struct MeshSlot(std::result::Result<GpuMesh, String>);

fn u32s_of_f32(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// `x − c` rounded to f32 towards −∞ (`down`) or +∞: a box stays around its f64 contents.
fn rounded(x: f64, c: f64, down: bool) -> f32 {
    let r = (x - c) as f32;
    if down && (r as f64) > x - c {
        r.next_down()
    } else if !down && (r as f64) < x - c {
        r.next_up()
    } else {
        r
    }
}

impl GpuMesh {
    fn upload(
        gpu: &GpuDevice,
        mesh: &Mesh,
        bvh: &BoundaryBvh,
    ) -> std::result::Result<GpuMesh, String> {
        let (lo, hi) = mesh.bounds();
        let centre = (lo + hi) * 0.5;
        let pts = mesh.points();
        let mut p = Vec::with_capacity(pts.len() * 4);
        let mut max_abs = 0f32;
        for q in pts {
            let r = (*q - centre).as_vec3();
            max_abs = max_abs.max(r.abs().max_element());
            p.extend_from_slice(&[r.x, r.y, r.z, 0.0]);
        }
        // Boxes: the BVH's f64 boxes rounded outwards, and widened by the rounding of the
        // f32 points (a few ulps of the largest coordinate).
        let m = 8.0 * f32::EPSILON * max_abs.max(f32::MIN_POSITIVE);
        let mut nodes: Vec<u32> = Vec::with_capacity(bvh.num_nodes().max(1) * 8);
        for n in bvh.flat_nodes() {
            for k in 0..3 {
                nodes.push((rounded(n.lo[k], centre[k], true) - m).to_bits());
            }
            nodes.push(n.index);
            for k in 0..3 {
                nodes.push((rounded(n.hi[k], centre[k], false) + m).to_bits());
            }
            nodes.push(n.count);
        }
        let n_nodes = (nodes.len() / 8) as u32;
        if nodes.is_empty() {
            nodes.resize(8, 0);
        }
        let mut faces: Vec<u32> = bvh.faces().iter().map(|f| f.0).collect();
        if faces.is_empty() {
            faces.push(0);
        }
        let tets: Vec<u32> = mesh.tets().iter().flatten().copied().collect();
        let nbrs: Vec<u32> = mesh
            .adjacency()
            .neighbors
            .iter()
            .flatten()
            .copied()
            .collect();
        let p = u32s_of_f32(&p);
        let limit = gpu.max_binding();
        let mut bytes = 0;
        for (what, len) in [
            ("points", p.len()),
            ("tets", tets.len()),
            ("neighbours", nbrs.len()),
            ("boundary hierarchy", nodes.len()),
        ] {
            let b = len as u64 * 4;
            if b > limit {
                return Err(format!(
                    "the mesh's {what} need {b} bytes on the GPU; the adapter '{}' binds at most {limit} bytes per buffer (render with \"backend\": \"cpu\")",
                    gpu.info.name
                ));
            }
            bytes += b;
        }
        let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let buf = |label: &str, data: &[u32]| storage(gpu, label, data);
        let mesh_bufs = (
            buf("points", &p),
            buf("tets", &tets),
            buf("neighbours", &nbrs),
            buf("bvh nodes", &nodes),
            buf("bvh faces", &faces),
        );
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(format!(
                "the mesh's {bytes} bytes do not fit on '{}': {}",
                gpu.info.name,
                first_line(&e.to_string())
            ));
        }
        let margin = |v: f64| v.abs() * 1e-6 + (hi - lo).length() * 1e-6;
        let (blo, bhi) = (lo - centre, hi - centre);
        Ok(GpuMesh {
            centre,
            points: mesh_bufs.0,
            tets: mesh_bufs.1,
            nbrs: mesh_bufs.2,
            nodes: mesh_bufs.3,
            faces: mesh_bufs.4,
            n_nodes,
            n_tets: mesh.num_tets() as u32,
            box_lo: [0, 1, 2].map(|k| (blo[k] - margin(blo[k])) as f32),
            box_hi: [0, 1, 2].map(|k| (bhi[k] + margin(bhi[k])) as f32),
            slack: (1e-9 * (hi - lo).length()) as f32,
            reenter_behind: mesh.report().nonconforming_faces > 0,
        })
    }
}

/// A read-only storage buffer holding `data`.
fn storage(gpu: &GpuDevice, label: &str, data: &[u32]) -> wgpu::Buffer {
    use wgpu::util::DeviceExt;
    gpu.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::cast_slice(data),
            usage: wgpu::BufferUsages::STORAGE,
        })
}

/// The shader's mode number of a compositing scheme, with its early termination.
fn mode_of(c: &Compositing) -> Option<(u32, f64)> {
    match c {
        Compositing::Dvr { early_termination } => Some((0, *early_termination)),
        Compositing::Mip => Some((1, 1.0)),
        Compositing::Average => Some((2, 1.0)),
        Compositing::Xray => Some((3, 1.0)),
        Compositing::Surfaces {
            volume,
            volume_shading,
            early_termination,
            ..
        } if !*volume || volume_shading.is_none() => Some((4, *early_termination)),
        _ => None,
    }
}

/// Isosurface hits a pass records per pixel (the shader's `HITS`).
const HITS: u64 = 4;

/// Most passes over a band of the isosurfaces mode: at most `HITS × MAX_SURFACE_PASSES`
/// hits per ray before it saturates.
const MAX_SURFACE_PASSES: u32 = 1024;

/// The CPU's part of the surfaces compositor (mode 4): the shader finds the hits (distance,
/// tet, isosurface) and the volume between them; the hits are shaded here with the CPU's
/// gradients and Blinn–Phong (`integrate::composite`'s surface colour) and composited in
/// ray order.
struct SurfaceColors<'a> {
    mesh: &'a Mesh,
    grads: crate::mesh::gradient::Gradients,
    shading: &'a crate::integrate::shading::Shading,
    isos: &'a [crate::integrate::iso::IsoSurface],
    camera: &'a crate::camera::Camera,
    acc: Vec<crate::integrate::Accum>,
    first_hit: Vec<f64>,
}

impl SurfaceColors<'_> {
    /// Composite the window of pixel `i` (row, col): `slots` as the shader wrote them,
    /// `kept` hits, and the volume after them unless the ray `overflowed` the window.
    fn window(&mut self, i: usize, slots: &[[f32; 4]], kept: usize, overflowed: bool) {
        let w = self.camera.width() as usize;
        let ray = self.camera.ray((i / w) as u32, (i % w) as u32);
        let h = HITS as usize;
        let acc = &mut self.acc[i];
        for (k, vol) in slots.iter().enumerate().take(kept.min(h)) {
            acc.add([vol[0], vol[1], vol[2]].map(f64::from), vol[3] as f64);
            let hit = slots[h + 1 + k];
            let t = hit[0] as f64;
            let tet = hit[1].to_bits();
            let Some(iso) = self.isos.get(hit[2].to_bits() as usize) else {
                continue;
            };
            if self.first_hit[i].is_nan() {
                self.first_hit[i] = t;
            }
            let x = ray.at(t);
            let g = self.grads.at(self.mesh, tet, x);
            let (f, sp) = self.shading.factors(g, ray.dir);
            let op = iso.opacity;
            acc.add(iso.color.map(|c| (c * f + sp) * op), 1.0 - op);
        }
        if !overflowed {
            let vol = slots[kept.min(h)];
            acc.add([vol[0], vol[1], vol[2]].map(f64::from), vol[3] as f64);
        }
    }
}

/// Render `scene` (checked and fitted) of the tracer's mesh and scalars on the GPU; the
/// caller (`render::on_gpu`) has found nothing in it that [`unsupported`] refuses.
pub(crate) fn render(tracer: &Tracer, scene: &Scene, opts: &RenderOptions) -> Result<RenderOutput> {
    let t0 = Instant::now();

    let compositing = scene.compositing();
    let Some((mode, et)) = mode_of(&compositing) else {
        return Err(Error::scene(
            "mode",
            "this compositing is not drawn by the GPU backend yet",
        ));
    };
    let gpu = device()?;
    let mesh = tracer.mesh();
    let mut surfaces = match (&compositing, tracer.scalars()) {
        (
            Compositing::Surfaces {
                surface_shading,
                isosurfaces,
                ..
            },
            Scalars::Point(s),
        ) => Some(SurfaceColors {
            mesh,
            grads: crate::mesh::gradient::Gradients::compute(mesh, s, surface_shading.smooth),
            shading: surface_shading,
            isos: isosurfaces,
            camera: &scene.camera,
            acc: vec![Default::default(); scene.width() as usize * scene.height() as usize],
            first_hit: vec![f64::NAN; scene.width() as usize * scene.height() as usize],
        }),
        (Compositing::Surfaces { .. }, Scalars::Cell(_)) => {
            return Err(Error::Field(format!(
                "field '{}' is a cell field (constant per tet): isosurfaces and shading need a point field",
                crate::base::text::short(&scene.field)
            )))
        }
        _ => None,
    };
    let (isos, volume) = match &compositing {
        Compositing::Surfaces {
            isosurfaces,
            volume,
            ..
        } => (isosurfaces.as_slice(), *volume),
        _ => (&[][..], false),
    };
    let slot = mesh.derived(|m| MeshSlot(GpuMesh::upload(&gpu, m, tracer.bvh())));
    let gm = slot.0.as_ref().map_err(|e| Error::TooLarge(e.clone()))?;
    let (values, cell) = match tracer.scalars() {
        Scalars::Point(v) => (v, 0u32),
        Scalars::Cell(v) => (v, 1u32),
    };
    let scal: Vec<u32> = if values.is_empty() {
        vec![0]
    } else {
        values.iter().map(|&v| (v as f32).to_bits()).collect()
    };
    if scal.len() as u64 * 4 > gpu.max_binding() {
        return Err(Error::TooLarge(format!(
            "the field's {} values need {} bytes on the GPU; the adapter '{}' binds at most {} bytes per buffer",
            values.len(),
            values.len() * 4,
            gpu.info.name,
            gpu.max_binding()
        )));
    }
    let cam = &scene.camera;
    let (width, height) = (cam.width(), cam.height());
    let rel = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32, 0.0];
    let (ortho, cam_x) = match cam.projection() {
        crate::camera::Projection::Perspective { fov_y_deg } => {
            (0u32, (0.5 * fov_y_deg.to_radians()).tan())
        }
        crate::camera::Projection::Orthographic { height } => (1u32, 0.5 * height),
    };
    let c = gm.centre;
    let clip = &scene.clipping;
    let mut plane_o = [[0f32; 4]; 6];
    let mut plane_n = [[0f32; 4]; 6];
    for (i, p) in clip.planes.iter().take(6).enumerate() {
        plane_o[i] = rel(p.origin - c);
        plane_n[i] = rel(p.normal);
    }
    let (crop, crop_lo, crop_hi) = match &clip.crop_box {
        Some(b) => (1u32, rel(b.min - c), rel(b.max - c)),
        None => (0, [0.0; 4], [0.0; 4]),
    };
    let et = if et < 1.0 { et } else { 2.0 };
    // The tet the tracer located the perspective eye in (rays start there), if it did.
    let origin_tet = match cam.projection() {
        crate::camera::Projection::Perspective { .. } => tracer.origin_tet_at(cam.eye()),
        crate::camera::Projection::Orthographic { .. } => None,
    }
    .unwrap_or(crate::mesh::BOUNDARY);
    let params = |row0: u32, first_hit: u32| -> Vec<u32> {
        let mut w: Vec<u32> = Vec::with_capacity(172);
        let mut f4 = |v: [f32; 4]| w.extend(v.map(f32::to_bits));
        f4(rel(cam.eye() - c));
        f4(rel(cam.forward()));
        f4(rel(cam.right()));
        f4(rel(cam.up()));
        f4([
            cam_x as f32,
            (width as f64 / height as f64) as f32,
            gm.slack,
            0.0,
        ]);
        w.extend([width, height, ortho, mode]);
        w.extend([
            gm.n_tets,
            scene.transfer_function.lins().len() as u32,
            cell,
            clip.planes.len().min(6) as u32,
        ]);
        w.extend([gm.reenter_behind as u32, crop, gm.n_nodes, row0]);
        w.extend([(et as f32).to_bits(), 0, 0, 0]);
        w.extend([gm.n_tets.saturating_add(8), origin_tet, 0, 0]);
        let b = |v: [f32; 3]| [v[0].to_bits(), v[1].to_bits(), v[2].to_bits(), 0];
        w.extend(b(gm.box_lo));
        w.extend(b(gm.box_hi));
        for p in plane_o.iter().chain(plane_n.iter()) {
            w.extend(p.map(f32::to_bits));
        }
        w.extend(crop_lo.map(f32::to_bits));
        w.extend(crop_hi.map(f32::to_bits));
        for k in 0..crate::integrate::iso::MAX_ISOSURFACES {
            let (v, op) = isos.get(k).map_or((0.0, 0.0), |i| (i.value, i.opacity));
            w.extend([(v as f32).to_bits(), (op as f32).to_bits(), 0, 0]);
        }
        w.extend([isos.len() as u32, volume as u32, first_hit, 0]);
        w
    };
    let tf = tf_table(&scene.transfer_function);
    let dev = &gpu.device;
    let scope = dev.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let param_buf = dev.create_buffer(&wgpu::BufferDescriptor {
        label: Some("params"),
        size: (params(0, 0).len() * 4) as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let tf_buf = {
        use wgpu::util::DeviceExt;
        dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("transfer function"),
            contents: bytemuck::cast_slice(&tf),
            usage: wgpu::BufferUsages::UNIFORM,
        })
    };
    let scal_buf = storage(&gpu, "scalars", &scal);
    // Slots of 16 bytes per pixel in the colour buffer: 1, or the surfaces' windows.
    let slots = if mode == 4 { 2 * HITS + 1 } else { 1 };
    let rows_per_band = (BAND_PIXELS / (width as u64 * slots)).clamp(1, height as u64) as u32;
    let band_px = rows_per_band as u64 * width as u64;
    let out_buf = |label: &str, size: u64, usage: wgpu::BufferUsages| {
        dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage,
            mapped_at_creation: false,
        })
    };
    let storage_out = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC;
    let readback = wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST;
    let rgba_buf = out_buf("rgba", band_px * 16 * slots, storage_out);
    let aux_buf = out_buf("aux", band_px * 16, storage_out);
    let rgba_read = out_buf("rgba readback", band_px * 16 * slots, readback);
    let aux_read = out_buf("aux readback", band_px * 16, readback);
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(Error::TooLarge(format!(
            "the frame's buffers do not fit on '{}': {}",
            gpu.info.name,
            first_line(&e.to_string())
        )));
    }
    let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("tetcast walk"),
        layout: &gpu.layout,
        entries: &[
            (0, &param_buf),
            (1, &tf_buf),
            (2, &gm.points),
            (3, &gm.tets),
            (4, &gm.nbrs),
            (5, &scal_buf),
            (6, &gm.nodes),
            (7, &gm.faces),
            (8, &rgba_buf),
            (9, &aux_buf),
        ]
        .map(|(binding, b)| wgpu::BindGroupEntry {
            binding,
            resource: b.as_entire_binding(),
        }),
    });
    let n = width as usize * height as usize;
    let mut rgba: Vec<[f32; 4]> = vec![[0.0; 4]; n];
    let mut aux: Vec<[u32; 4]> = vec![[0; 4]; n];
    let bands = height.div_ceil(rows_per_band);
    let mut window: Vec<[f32; 4]> = Vec::new();
    let mut pass_aux: Vec<[u32; 4]> = Vec::new();
    for band in 0..bands {
        let row0 = band * rows_per_band;
        let rows = rows_per_band.min(height - row0);
        let px = rows as u64 * width as u64;
        let start = row0 as usize * width as usize;
        // The isosurfaces' passes: each records the next HITS hits of the rays that had
        // more (the first pass of every ray).
        for pass in 0..MAX_SURFACE_PASSES {
            if opts
                .cancel
                .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
            {
                return Err(Error::Cancelled);
            }
            let first = pass * HITS as u32;
            gpu.queue
                .write_buffer(&param_buf, 0, bytemuck::cast_slice(&params(row0, first)));
            let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("tetcast band"),
            });
            {
                let mut cp = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("tetcast walk"),
                    timestamp_writes: None,
                });
                cp.set_pipeline(&gpu.pipeline);
                cp.set_bind_group(0, &bind, &[]);
                cp.dispatch_workgroups(width.div_ceil(WORKGROUP), rows.div_ceil(WORKGROUP), 1);
            }
            enc.copy_buffer_to_buffer(&rgba_buf, 0, &rgba_read, 0, px * 16 * slots);
            enc.copy_buffer_to_buffer(&aux_buf, 0, &aux_read, 0, px * 16);
            gpu.queue.submit([enc.finish()]);
            let band = start..start + px as usize;
            let Some(sc) = surfaces.as_mut() else {
                // One slot per pixel: straight into the image and the counters.
                read_back(&gpu, &rgba_read, px, |bytes| {
                    rgba[band.clone()].copy_from_slice(bytemuck::cast_slice(bytes));
                })?;
                read_back(&gpu, &aux_read, px, |bytes| {
                    aux[band.clone()].copy_from_slice(bytemuck::cast_slice(bytes));
                })?;
                break;
            };
            read_back(&gpu, &rgba_read, px * slots, |bytes| {
                window.clear();
                window.extend_from_slice(bytemuck::cast_slice::<u8, [f32; 4]>(bytes));
            })?;
            read_back(&gpu, &aux_read, px, |bytes| {
                pass_aux.clear();
                pass_aux.extend_from_slice(bytemuck::cast_slice::<u8, [u32; 4]>(bytes));
            })?;
            if pass == 0 {
                // The traversal's counters are the first pass's (later ones walk again).
                aux[band.clone()].copy_from_slice(&pass_aux);
            }
            let mut more = false;
            let s = slots as usize;
            for (j, a) in pass_aux.iter().enumerate() {
                let i = start + j;
                // Pixels this pass went on with: all in the first, the overflowed after.
                let active = pass == 0 || aux[i][2] & 8 != 0;
                if !active {
                    continue;
                }
                let overflowed = a[2] & 8 != 0;
                let kept = a[0] as usize;
                sc.window(i, &window[j * s..(j + 1) * s], kept, overflowed);
                // The overflow bit decides the next pass (kept in `aux` for it).
                aux[i][2] = (aux[i][2] & !8) | (a[2] & 8);
                more |= overflowed;
            }
            if !more {
                break;
            }
            if pass + 1 == MAX_SURFACE_PASSES {
                return Err(Error::TooLarge(format!(
                    "a ray meets more than {} isosurface crossings before it is opaque; the GPU backend stops there (render on the CPU)",
                    HITS * MAX_SURFACE_PASSES as u64
                )));
            }
        }
        if let Some(p) = opts.progress {
            p(band as u64 + 1, bands as u64);
        }
    }
    if let Some(e) = gpu.take_error() {
        return Err(Error::Unsupported(format!("the GPU backend failed: {e}")));
    }
    let tf = &scene.transfer_function;
    let mut stats = TraceStats {
        rays: n as u64,
        pixels: n as u64,
        ..Default::default()
    };
    let has_values = matches!(mode, 1..=3) || (mode == 4 && !volume);
    let mut vals = has_values.then(|| vec![f32::NAN; n]);
    for (i, a) in aux.iter().enumerate() {
        let hit = a[2] & 1 == 1;
        let passes = (a[2] >> 8) as u64;
        stats.crossings += a[1] as u64;
        stats.rays_hit += (a[2] >> 2 & 1) as u64;
        stats.lost_rays += (a[2] >> 1 & 1) as u64;
        stats.passes += passes;
        stats.reentries += passes.saturating_sub(1);
        stats.degenerate_resolved += a[3] as u64;
        let v = f32::from_bits(a[0]);
        if let (Some(vs), true) = (vals.as_mut(), hit) {
            vs[i] = v;
        }
        if mode == 1 || mode == 2 {
            let m = crate::integrate::mip::mapped(tf, hit.then_some(v as f64));
            rgba[i] = m.map(|x| x as f32);
        }
        if let Some(sc) = &surfaces {
            rgba[i] = sc.acc[i].rgba().map(|x| x as f32);
            if let Some(vs) = vals.as_mut() {
                vs[i] = sc.first_hit[i] as f32;
            }
        }
    }
    let mut image = Image {
        width,
        height,
        pixels: rgba,
    };
    if scene.figure.has_overlay() {
        let label = FigureData::of_mesh(mesh, scene)
            .label
            .unwrap_or_else(|| super::overlay::field_label(&scene.field, scene.component, None));
        super::overlay::apply(&mut image, scene, &label);
    }
    Ok(RenderOutput {
        image,
        values: vals,
        depth: None,
        stats,
        seconds: t0.elapsed().as_secs_f64(),
        sampler: None,
        walk_cache: WalkCacheUse::None,
    })
}

/// Map `buf`'s first `px` pixels (16 bytes each), hand them to `f`, unmap.
fn read_back(gpu: &GpuDevice, buf: &wgpu::Buffer, px: u64, f: impl FnOnce(&[u8])) -> Result<()> {
    let slice = buf.slice(0..px * 16);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::Unsupported(format!("the GPU backend failed: {e}")))?;
    match rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(Error::Unsupported(format!("the GPU backend failed: {e}"))),
        Err(_) => {
            return Err(Error::Unsupported(
                "the GPU backend failed: no readback".into(),
            ))
        }
    }
    {
        let view = slice
            .get_mapped_range()
            .map_err(|e| Error::Unsupported(format!("the GPU backend failed: {e}")))?;
        f(&view);
    }
    buf.unmap();
    Ok(())
}

/// The transfer function's pieces as the shader's table: per piece `(lo, hi, origin, k0)`,
/// `(c0, dk)`, `(dc, 0)`; infinite ends replaced by ±3e38 (the shader's "beyond every
/// scalar"), the table padded to [`MAX_TF_PIECES`].
fn tf_table(tf: &crate::base::transfer::TransferFunction) -> Vec<u32> {
    let big = 3.0e38f64;
    let fin = |x: f64| x.clamp(-big, big) as f32;
    let mut w = Vec::with_capacity(MAX_TF_PIECES * 12);
    for l in tf.lins() {
        for v in [
            fin(l.lo),
            fin(l.hi),
            fin(l.origin),
            fin(l.k0),
            fin(l.c0[0]),
            fin(l.c0[1]),
            fin(l.c0[2]),
            fin(l.dk),
            fin(l.dc[0]),
            fin(l.dc[1]),
            fin(l.dc[2]),
            0.0,
        ] {
            w.push(v.to_bits());
        }
    }
    w.resize(MAX_TF_PIECES * 12, 0);
    w
}
