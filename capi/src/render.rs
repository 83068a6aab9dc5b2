//! Rendering a scene into the caller's buffer, image sizes, PNG files.

use std::ffi::{c_char, c_int, c_void};
use std::sync::atomic::{AtomicBool, Ordering};

use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;

use crate::mesh::{mesh_ref, tetcast_mesh};
use crate::{check_ptr, checked_len, guard, slice_of, str_of, Failure, TETCAST_ERR_TOO_SMALL};

/// The scene of a JSON argument.
unsafe fn scene_of(json: *const c_char) -> Result<Scene, Failure> {
    let text = unsafe { str_of(json, "scene_json")? };
    Ok(Scene::from_json_str(text)?)
}

/// The floats of a `width × height` RGBA image, when `bytes_per_pixel` for each of its
/// pixels fit the memory budget.
fn rgba_floats(width: u32, height: u32, bytes_per_pixel: u128) -> Result<usize, Failure> {
    let pixels = width as u128 * height as u128;
    tetcast::budget::check_items(
        || format!("an image of {width}x{height} pixels"),
        pixels,
        bytes_per_pixel,
    )?;
    checked_len::<f32>(pixels as usize, 4, "image")
}

/// Render `scene_json` (the scene file format of `tetcast render --scene`: image size,
/// camera, field, transfer function, mode, …) on the mesh into `rgba`, which holds
/// `rgba_len` floats.
///
/// Writes width × height × 4 floats (the scene's image size; `tetcast_scene_size` gives it
/// beforehand): premultiplied linear RGBA before the scene's background, row-major, row 0 at
/// the top, pixel (row, col) at `rgba[4 * (row * width + col)]`. Nothing else of the buffer
/// is touched. A buffer with fewer floats is `TETCAST_ERR_TOO_SMALL` (the message names the
/// size needed) and nothing is written. The image is the one `tetcast render --raw` writes
/// for the same mesh, field values and scene; a colour map without a `"range"` is fitted to
/// the field's current range, so give it one to keep the colours fixed over a time series.
///
/// Rendering runs on all cores (a rayon pool; the environment variable `RAYON_NUM_THREADS`
/// sets its size). Several threads may render the same mesh at once (the mesh is only read);
/// meanwhile no call may change it.
///
/// # Safety
/// `m` must be a live mesh, `scene_json` a NUL-terminated string, `rgba` must point to
/// `rgba_len` writable floats.
#[no_mangle]
pub unsafe extern "C" fn tetcast_render(
    m: *const tetcast_mesh,
    scene_json: *const c_char,
    rgba: *mut f32,
    rgba_len: usize,
) -> c_int {
    unsafe { tetcast_render_progressive(m, scene_json, rgba, rgba_len, None, std::ptr::null_mut()) }
}

/// Called by `tetcast_render_progressive` after each refinement round: `user` as given,
/// the image so far (`width × height × 4` premultiplied floats, row 0 at the top, valid only
/// during the call), the round (from 0) and whether it is the finished image. Return 0 to
/// go on; anything else stops the render, which then returns `TETCAST_ERR_CANCELLED` and
/// writes nothing (ignored for the finished image).
#[allow(non_camel_case_types)]
pub type tetcast_progress_fn = Option<
    unsafe extern "C" fn(
        user: *mut c_void,
        rgba: *const f32,
        width: u32,
        height: u32,
        round: u32,
        last: c_int,
    ) -> c_int,
>;

/// The caller's callback and its pointer, called only on the caller's thread (the render's
/// refinement callback runs there), so sharing the reference across the render's threads is
/// sound although the raw pointer is not `Sync`.
struct Progress {
    f: unsafe extern "C" fn(*mut c_void, *const f32, u32, u32, u32, c_int) -> c_int,
    user: *mut c_void,
}
// SAFETY: see the type's documentation: `f` and `user` are only used on the calling thread.
unsafe impl Sync for Progress {}

/// `tetcast_render` with progressive images: with `"sampling": {"mode": "adaptive", …}` in
/// the scene (tolerance 0 traces every pixel, coarse first), `progress` is called on this
/// thread with the image after each refinement round and once with the finished image (for
/// full sampling: once, finished). `progress` may be NULL (then this is `tetcast_render`).
/// The final image is written into `rgba` as `tetcast_render` writes it.
///
/// # Safety
/// As `tetcast_render`; `progress`, when not NULL, must be callable with `user`.
#[no_mangle]
pub unsafe extern "C" fn tetcast_render_progressive(
    m: *const tetcast_mesh,
    scene_json: *const c_char,
    rgba: *mut f32,
    rgba_len: usize,
    progress: tetcast_progress_fn,
    user: *mut c_void,
) -> c_int {
    guard(|| {
        let mesh = unsafe { mesh_ref(m)? };
        let scene = unsafe { scene_of(scene_json)? };
        check_ptr(rgba, "rgba")?;
        let (w, h) = (scene.width(), scene.height());
        // The render's own peak (the caller's buffer is not allocated here).
        let need = rgba_floats(w, h, tetcast::render::BYTES_PER_PIXEL)?;
        if rgba_len < need {
            return Err(Failure::new(
                TETCAST_ERR_TOO_SMALL,
                format!(
                    "the buffer holds {rgba_len} floats; the scene's {w}x{h} image needs {need} ({w} x {h} x 4)"
                ),
            ));
        }
        let cancel = AtomicBool::new(false);
        let cb = progress.map(|f| Progress { f, user });
        let refined = |r: &tetcast::render::Refinement| {
            let Some(p) = &cb else { return };
            if cancel.load(Ordering::Relaxed) {
                return;
            }
            let flat: &[f32] = r.image.pixels.as_flattened();
            // SAFETY: the caller's callback with its own pointer, on this thread.
            let rc = unsafe {
                (p.f)(
                    p.user,
                    flat.as_ptr(),
                    r.image.width,
                    r.image.height,
                    r.round,
                    r.last as c_int,
                )
            };
            if rc != 0 && !r.last {
                cancel.store(true, Ordering::Relaxed);
            }
        };
        let opts = RenderOptions {
            cancel: Some(&cancel),
            refined: cb
                .is_some()
                .then_some(&refined as &(dyn Fn(&tetcast::render::Refinement) + Sync)),
            ..RenderOptions::default()
        };
        let out = render(mesh, &scene, &opts)?;
        if cancel.load(Ordering::Relaxed) {
            return Err(tetcast::Error::Cancelled.into());
        }
        let dst = unsafe { std::slice::from_raw_parts_mut(rgba, need) };
        for (d, p) in dst.chunks_exact_mut(4).zip(&out.image.pixels) {
            d.copy_from_slice(p);
        }
        Ok(())
    })
}

/// The image size of a scene (its `"image": {"width", "height"}`), in pixels, to size the
/// buffer of `tetcast_render`: width × height × 4 floats. The scene is checked as
/// `tetcast_render` checks it (a scene error here is the same error there).
///
/// # Safety
/// `scene_json` must be a NUL-terminated string; `width` and `height` writable.
#[no_mangle]
pub unsafe extern "C" fn tetcast_scene_size(
    scene_json: *const c_char,
    width: *mut u32,
    height: *mut u32,
) -> c_int {
    guard(|| {
        check_ptr(width, "width")?;
        check_ptr(height, "height")?;
        let scene = unsafe { scene_of(scene_json)? };
        unsafe {
            *width = scene.width();
            *height = scene.height();
        }
        Ok(())
    })
}

/// Write an image from `tetcast_render` (width × height × 4 premultiplied floats, row 0 at
/// the top) as an 8-bit RGBA PNG to `path`, composited over `background` (straight RGBA in
/// [0, 1]; NULL means opaque black), whatever the path's extension. Linear values, no
/// gamma. The file is written whole or not at all (a temporary file renamed into place).
///
/// # Safety
/// `path` must be a NUL-terminated string, `rgba` must point to `width * height * 4`
/// floats, `background` must be NULL or point to 4 floats.
#[no_mangle]
pub unsafe extern "C" fn tetcast_write_png(
    path: *const c_char,
    rgba: *const f32,
    width: u32,
    height: u32,
    background: *const f32,
) -> c_int {
    guard(|| {
        let path = std::path::Path::new(unsafe { str_of(path, "path")? });
        if width == 0 || height == 0 {
            return Err(Failure::invalid(format!(
                "image {width}x{height}: width and height must be at least 1"
            )));
        }
        // The float copy, the 8-bit copy and the encoded file.
        let n = rgba_floats(width, height, 16 + 4 + 4)?;
        let px = unsafe { slice_of(rgba, n, "rgba")? };
        let bg = if background.is_null() {
            [0.0, 0.0, 0.0, 1.0]
        } else {
            let b = unsafe { slice_of(background, 4, "background")? };
            [b[0] as f64, b[1] as f64, b[2] as f64, b[3] as f64]
        };
        if let Some(i) = bg.iter().position(|v| !(0.0..=1.0).contains(v)) {
            return Err(Failure::invalid(format!(
                "background[{i}] = {} is not in [0, 1]",
                bg[i]
            )));
        }
        let image = tetcast::image::Image {
            width,
            height,
            pixels: px
                .chunks_exact(4)
                .map(|c| [c[0], c[1], c[2], c[3]])
                .collect(),
        };
        image.write_png(path, bg)?;
        Ok(())
    })
}
