//! Rendering a scene: rays from the camera, traced through the mesh, integrated, in parallel
//! over 16×16 tiles with rayon. Output is deterministic (each pixel is computed on its own).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::image::Image;
use crate::integrate::{Accum, ExactDvr, RiemannDvr};
use crate::mesh::{Association, Mesh};
use crate::scene::{Integrator, Mode, Scene};
use crate::traverse::{Scalars, TraceScratch, TraceStats, Tracer};

/// Tile side in pixels.
pub const TILE: u32 = 16;

/// Progress callback: `(tiles done, tiles total)`, called from worker threads.
pub type ProgressFn<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// Options that are not part of the scene.
#[derive(Clone, Copy, Default)]
pub struct RenderOptions<'a> {
    /// Called after each finished tile.
    pub progress: Option<ProgressFn<'a>>,
    /// Checked before each tile; when set, rendering stops with [`Error::Cancelled`].
    pub cancel: Option<&'a AtomicBool>,
}

/// A rendered image and what it took.
#[derive(Debug, Clone)]
pub struct RenderOutput {
    /// Premultiplied RGBA, before the background.
    pub image: Image,
    /// Traversal counters over all rays.
    pub stats: TraceStats,
    /// Wall-clock seconds of the render (tracing and integration).
    pub seconds: f64,
}

/// The scalar values a scene selects from a mesh: `(association, one value per point/cell)`.
pub fn scene_scalars(mesh: &Mesh, scene: &Scene) -> Result<(Association, Vec<f64>)> {
    let f = mesh.field(&scene.field)?;
    Ok((f.association, f.scalars(scene.component)?))
}

/// Render `scene` on `mesh`.
pub fn render(mesh: &Mesh, scene: &Scene, opts: &RenderOptions) -> Result<RenderOutput> {
    let (assoc, values) = scene_scalars(mesh, scene)?;
    let scalars = match assoc {
        Association::Point => Scalars::Point(&values),
        Association::Cell => Scalars::Cell(&values),
    };
    let tracer = Tracer::new(mesh, scalars);
    render_with(&tracer, scene, opts)
}

/// Trace and integrate the ray of one pixel; premultiplied RGBA.
pub fn shade_pixel(tracer: &Tracer, scene: &Scene, row: u32, col: u32, scratch: &mut TraceScratch, stats: &mut TraceStats) -> [f64; 4] {
    let ray = scene.camera.ray(row, col);
    let tf = &scene.transfer_function;
    let acc: Accum = match (scene.mode, scene.integrator) {
        (Mode::Dvr, Integrator::Exact) => {
            let mut sink = ExactDvr::new(tf, scene.early_termination);
            tracer.trace(&ray, &mut sink, scratch, stats);
            sink.acc
        }
        (Mode::Dvr, Integrator::Riemann { step }) => {
            let mut sink = RiemannDvr::new(tf, step, scene.early_termination);
            tracer.trace(&ray, &mut sink, scratch, stats);
            sink.acc
        }
    };
    acc.rgba()
}

/// Render with a prepared tracer (reuse it across frames when only the camera changes).
pub fn render_with(tracer: &Tracer, scene: &Scene, opts: &RenderOptions) -> Result<RenderOutput> {
    let start = Instant::now();
    let (w, h) = (scene.width(), scene.height());
    let tx = w.div_ceil(TILE);
    let ty = h.div_ceil(TILE);
    let total = tx as u64 * ty as u64;
    let done = AtomicU64::new(0);
    let cancelled = AtomicBool::new(false);
    let tiles: Vec<(u32, Vec<[f32; 4]>, TraceStats)> = (0..tx * ty)
        .into_par_iter()
        .map_init(TraceScratch::default, |scratch, tile| {
            let mut stats = TraceStats::default();
            let (x0, y0) = ((tile % tx) * TILE, (tile / tx) * TILE);
            let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
            let mut px = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
            if opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                cancelled.store(true, Ordering::Relaxed);
                return (tile, px, stats);
            }
            for r in y0..y1 {
                for c in x0..x1 {
                    let p = shade_pixel(tracer, scene, r, c, scratch, &mut stats);
                    px.push(p.map(|x| x as f32));
                }
            }
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(cb) = opts.progress {
                cb(d, total);
            }
            (tile, px, stats)
        })
        .collect();
    if cancelled.load(Ordering::Relaxed) {
        return Err(Error::Cancelled);
    }
    let mut image = Image::new(w, h);
    let mut stats = TraceStats::default();
    for (tile, px, st) in tiles {
        stats.merge(&st);
        let (x0, y0) = ((tile % tx) * TILE, (tile / tx) * TILE);
        let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
        let mut i = 0;
        for r in y0..y1 {
            for c in x0..x1 {
                image.pixels[(r * w + c) as usize] = px[i];
                i += 1;
            }
        }
    }
    Ok(RenderOutput {
        image,
        stats,
        seconds: start.elapsed().as_secs_f64(),
    })
}
