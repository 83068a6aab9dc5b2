//! Rendering a scene into the caller's buffer, image sizes, PNG files.

use std::ffi::{c_char, c_int, c_void};
use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec3;
use tetcast::mesh::CONSTANT_FIELD;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::auto::{AutoOptions, DataSummary, FieldSummary};
use tetcast::scene::Scene;
use tetcast::{Error, Mesh};

use crate::mesh::{mesh_ref, tetcast_mesh};
use crate::{check_ptr, checked_len, guard, slice_of, str_of, Failure, TETCAST_ERR_TOO_SMALL};

/// The `"field"` a scene's JSON text names (`None` when it names none or is no JSON: the
/// resolution then reports the text's own error).
fn named_field(text: &str) -> Option<String> {
    let v: serde_json::Value = serde_json::from_str(text).ok()?;
    v.get("field")?.as_str().map(str::to_string)
}

/// The scene of a JSON argument: a complete or partial scene over the automatic scene of
/// `mesh` ([`tetcast::scene::layers::resolve_text`]). Without a mesh (the functions that
/// only read the image size or the background, which do not depend on the data), over the
/// automatic scene of a unit cube that has the field the scene names.
unsafe fn scene_of(json: *const c_char, mesh: Option<&Mesh>) -> Result<Scene, Failure> {
    let text = unsafe { str_of(json, "scene_json")? };
    let named = named_field(text);
    let summary = match mesh {
        Some(m) => {
            if let Some(name) = named.as_deref() {
                // A field the mesh lacks is the mesh's error, as for a complete scene, once
                // the rest of the scene is known to be valid (its errors come first).
                if !name.is_empty() && name != CONSTANT_FIELD {
                    if let Err(e) = m.field(name) {
                        unsafe { scene_of(json, None)? };
                        return Err(e.into());
                    }
                }
            }
            DataSummary::of_mesh(m)
        }
        None => DataSummary {
            bounds: (DVec3::ZERO, DVec3::ONE),
            fields: named
                .iter()
                .filter(|n| !n.is_empty() && n.as_str() != CONSTANT_FIELD)
                .map(|n| FieldSummary {
                    name: n.clone(),
                    on_points: true,
                    components: 1,
                    range: Some((0.0, 1.0)),
                })
                .collect(),
            active: None,
        },
    };
    let v = tetcast::scene::layers::resolve_text(&summary, &AutoOptions::default(), text).map_err(
        |e| match e {
            // The field the scene names could not be chosen: the scene's error at "field".
            Error::Field(m) if named.is_some() => Error::scene("field", m),
            other => other,
        },
    )?;
    Ok(tetcast::scene::file::from_value_in(v, None)?)
}

/// `mesh` itself, or, when the scene renders [`CONSTANT_FIELD`] (the automatic scene of a
/// mesh without fields) and the mesh has no such field, a copy with it (1 at every point),
/// as the command line renders the shape of such a mesh.
fn with_scene_field<'a>(
    mesh: &'a Mesh,
    scene: &Scene,
    copy: &'a mut Option<Mesh>,
) -> Result<&'a Mesh, Failure> {
    if scene.field != CONSTANT_FIELD || mesh.field(CONSTANT_FIELD).is_ok() {
        return Ok(mesh);
    }
    let mut m = mesh.clone();
    let ones = vec![1.0f64; m.points().len()];
    m.add_point_field(CONSTANT_FIELD, 1, &ones)?;
    Ok(copy.insert(m))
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
/// The scene may be partial: the keys it leaves out come from the mesh's automatic scene
/// (`tetcast_default_scene` at 512 × 512, as `tetcast render --scene` completes a scene
/// file; `"{}"` renders the automatic scene itself). Optional keys left out come from
/// it too (`transfer_function.unit_distance`: the automatic scene's, not 1).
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
        let scene = unsafe { scene_of(scene_json, Some(mesh))? };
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
        let mut copy = None;
        let mesh = with_scene_field(mesh, &scene, &mut copy)?;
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
/// buffer of `tetcast_render`: width × height × 4 floats. A partial scene without
/// `"image"` has the automatic scene's 512 × 512 (the size does not depend on the mesh).
/// The scene is checked as `tetcast_render` checks it, except against a mesh's fields (a
/// scene error here is the same error there).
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
        let scene = unsafe { scene_of(scene_json, None)? };
        unsafe {
            *width = scene.width();
            *height = scene.height();
        }
        Ok(())
    })
}

/// The background of a scene (its `"background"`; for a partial scene without one, the
/// automatic scene's, ParaView's blue-grey), as straight linear RGBA in [0, 1] written to
/// `rgba[0..4]` (alpha 1 when the scene gives RGB): what to pass to `tetcast_write_png` to
/// composite an image over the scene's background. The scene is checked as by
/// `tetcast_scene_size`.
///
/// # Safety
/// `scene_json` must be a NUL-terminated string; `rgba` must point to 4 writable floats.
#[no_mangle]
pub unsafe extern "C" fn tetcast_scene_background(
    scene_json: *const c_char,
    rgba: *mut f32,
) -> c_int {
    guard(|| {
        check_ptr(rgba, "rgba")?;
        let scene = unsafe { scene_of(scene_json, None)? };
        let out = unsafe { std::slice::from_raw_parts_mut(rgba, 4) };
        for (o, b) in out.iter_mut().zip(scene.background) {
            *o = b as f32;
        }
        Ok(())
    })
}

/// Write an image from `tetcast_render` (width × height × 4 premultiplied floats, row 0 at
/// the top) as an 8-bit RGBA PNG to `path`, composited over `background` (straight RGBA in
/// [0, 1]; NULL means opaque black; for the scene's own background use
/// `tetcast_write_png_scene`), whatever the path's extension. Linear values, no gamma. The
/// file is written whole or not at all (a temporary file renamed into place).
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
        let bg = if background.is_null() {
            [0.0, 0.0, 0.0, 1.0]
        } else {
            let b = unsafe { slice_of(background, 4, "background")? };
            [b[0] as f64, b[1] as f64, b[2] as f64, b[3] as f64]
        };
        unsafe { write_png(path, rgba, width, height, bg) }
    })
}

/// `tetcast_write_png` over the background of the scene the image was rendered with:
/// `scene_json` complete or partial (its `"background"`, else the automatic scene's,
/// ParaView's blue-grey), checked as by `tetcast_scene_size`.
///
/// # Safety
/// `path` and `scene_json` must be NUL-terminated strings, `rgba` must point to
/// `width * height * 4` floats.
#[no_mangle]
pub unsafe extern "C" fn tetcast_write_png_scene(
    path: *const c_char,
    rgba: *const f32,
    width: u32,
    height: u32,
    scene_json: *const c_char,
) -> c_int {
    guard(|| {
        let scene = unsafe { scene_of(scene_json, None)? };
        unsafe { write_png(path, rgba, width, height, scene.background) }
    })
}

/// The body of the PNG writers: `bg` straight RGBA, checked to lie in [0, 1].
unsafe fn write_png(
    path: *const c_char,
    rgba: *const f32,
    width: u32,
    height: u32,
    bg: [f64; 4],
) -> Result<(), Failure> {
    let path = std::path::Path::new(unsafe { str_of(path, "path")? });
    if width == 0 || height == 0 {
        return Err(Failure::invalid(format!(
            "image {width}x{height}: width and height must be at least 1"
        )));
    }
    // The float copy, the 8-bit copy and the encoded file.
    let n = rgba_floats(width, height, 16 + 4 + 4)?;
    let px = unsafe { slice_of(rgba, n, "rgba")? };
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
}
