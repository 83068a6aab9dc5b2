//! Checks a render makes before it starts: the memory its image needs, and a Riemann step
//! the rays can take.

use glam::DVec3;

use crate::base::camera::Camera;
use crate::base::error::{Error, Result};
use crate::integrate::riemann::MAX_SAMPLES_PER_RAY;

/// Check that the Riemann integrator's step `step` is usable for rays of `camera` through a
/// box `[lo, hi]`: at most [`MAX_SAMPLES_PER_RAY`] samples inside it, and sample distances
/// from the ray origin exactly representable.
pub fn check_riemann_step(step: f64, lo: DVec3, hi: DVec3, camera: &Camera) -> Result<()> {
    let diag = (hi - lo).length();
    let mut far: f64 = 0.0;
    for i in 0..8 {
        let c = DVec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        far = far.max((c - camera.eye()).length());
    }
    if let crate::base::camera::Projection::Orthographic { height } = camera.projection() {
        far += height * (1.0 + camera.width() as f64 / camera.height() as f64);
    }
    if diag / step > MAX_SAMPLES_PER_RAY as f64 || far / step > 2f64.powi(50) {
        return Err(Error::scene(
            "step",
            format!(
                "step {} is too small for a mesh of diagonal {} seen from distance {}: a ray would take more than {MAX_SAMPLES_PER_RAY} samples (the step must be at least {})",
                crate::base::text::num(step),
                crate::base::text::num(diag),
                crate::base::text::num(far),
                crate::base::text::num((diag / MAX_SAMPLES_PER_RAY as f64).max(far / 2f64.powi(50)))
            ),
        ));
    }
    Ok(())
}

/// Bytes a render of `w × h` pixels holds at its peak (per-tile results, the image, values
/// and depth, the 8-bit copy and the encoded file), checked against the memory budget.
pub fn check_image_memory(w: u32, h: u32) -> Result<()> {
    crate::base::budget::check_items(
        || format!("an image of {w}x{h} pixels"),
        w as u128 * h as u128,
        BYTES_PER_PIXEL,
    )
}

/// Peak bytes per pixel of a render (see [`check_image_memory`]).
pub const BYTES_PER_PIXEL: u128 = 24 + 16 + 4 + 4 + 4 + 8;
