//! The tile driver: every pixel centre of the camera's image, in parallel over
//! [`TILE`]×[`TILE`] tiles with rayon, each pixel shaded by [`super::shade_pixel`]. Output is
//! deterministic (each pixel is computed on its own, in any order).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::frame::{Frame, PixelOut};
use super::{RenderOptions, RenderOutput};
use crate::base::error::{Error, Result};
use crate::base::image::Image;
use crate::traverse::{RaySource, TraceStats};

/// Tile side in pixels.
pub const TILE: u32 = 16;

/// Shade every pixel of the frame's image (row 0 at the top, pixel centres). `opts` gives
/// progress (tiles done, tiles total), cancellation and the depth image
/// (`frame.setup.depth_threshold` set); a refinement callback is called once, with the
/// finished image.
pub fn render_tiles<Src: RaySource>(
    frame: &Frame<Src>,
    opts: &RenderOptions,
) -> Result<RenderOutput> {
    let start = Instant::now();
    let Frame {
        src,
        camera,
        setup,
        occluders,
        values,
        ..
    } = *frame;
    let (w, h) = (camera.width(), camera.height());
    let tx = w.div_ceil(TILE);
    let ty = h.div_ceil(TILE);
    let total = tx as u64 * ty as u64;
    let done = AtomicU64::new(0);
    let cancelled = AtomicBool::new(false);
    // Pixel centres with nothing but the volume: a tile's rays are traced together (the
    // tet walker's SIMD lanes), bit for bit what `shade_pixel` gives one by one.
    let batch = super::shade::batch_applies(setup, occluders);
    // The walk cache: only pixel centres with nothing but the volume.
    let plan = if batch {
        let limit = opts
            .walk_cache_limit
            .unwrap_or_else(|| crate::base::budget::max_memory() / 2);
        src.walk_plan(camera, opts.walk_cache, (tx * ty) as usize, limit)
    } else {
        crate::traverse::WalkPlan::Walk
    };
    let tiles: Vec<(u32, Vec<PixelOut>, TraceStats)> = (0..tx * ty)
        .into_par_iter()
        .map_init(Src::Scratch::default, |scratch, tile| {
            let mut stats = TraceStats::default();
            let (x0, y0) = ((tile % tx) * TILE, (tile / tx) * TILE);
            let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
            let mut px = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
            if opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                cancelled.store(true, Ordering::Relaxed);
                return (tile, px, stats);
            }
            if batch {
                let mut rays = Vec::with_capacity(px.capacity());
                for r in y0..y1 {
                    for c in x0..x1 {
                        rays.push(camera.ray_at(r, c, 0.5, 0.5));
                    }
                }
                let mut vals = Vec::with_capacity(rays.len());
                super::shade::shade_batch(
                    src,
                    &plan,
                    tile as usize,
                    &rays,
                    setup,
                    scratch,
                    &mut stats,
                    &mut vals,
                );
                px.extend(vals.into_iter().map(PixelOut::from));
            } else {
                for r in y0..y1 {
                    for c in x0..x1 {
                        let p = super::shade_pixel(
                            src, camera, setup, occluders, r, c, scratch, &mut stats, None,
                        );
                        px.push(PixelOut::from(p));
                    }
                }
            }
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(cb) = opts.progress {
                cb(d, total);
            }
            (tile, px, stats)
        })
        .collect();
    let cancel = cancelled.load(Ordering::Relaxed);
    let walk_cache = if batch {
        src.walk_done(&plan, !cancel)
    } else if opts.walk_cache != crate::traverse::WalkCaching::Off {
        crate::traverse::WalkCacheUse::NotApplicable
    } else {
        crate::traverse::WalkCacheUse::None
    };
    if cancel {
        return Err(Error::Cancelled);
    }
    let n = w as usize * h as usize;
    let mut image = Image::new(w, h);
    let mut value_img = values.then(|| vec![f32::NAN; n]);
    let mut depth = opts.depth.then(|| vec![f32::NAN; n]);
    let mut stats = TraceStats::default();
    for (tile, px, st) in tiles {
        stats.merge(&st);
        let (x0, y0) = ((tile % tx) * TILE, (tile / tx) * TILE);
        let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
        let mut i = 0;
        for r in y0..y1 {
            for c in x0..x1 {
                let k = r as usize * w as usize + c as usize;
                let p = px[i];
                image.pixels[k] = p.rgba;
                if let Some(v) = value_img.as_mut() {
                    v[k] = p.value;
                }
                if let Some(d) = depth.as_mut() {
                    d[k] = p.depth;
                }
                i += 1;
            }
        }
    }
    stats.pixels = n as u64;
    if let Some(cb) = opts.refined {
        cb(&super::Refinement {
            round: 0,
            rays: stats.rays,
            image: &image,
            last: true,
        });
    }
    Ok(RenderOutput {
        image,
        values: value_img,
        depth,
        stats,
        seconds: start.elapsed().as_secs_f64(),
        sampler: None,
        walk_cache,
    })
}
