//! Saying why an image shows nothing.

use glam::DVec3;

use super::RenderOutput;
use crate::scene::{Mode, Scene};

/// Why a finished image shows nothing, if it does: no ray met the data (then where the
/// data lie relative to the camera), or every pixel is transparent although rays met it
/// (then the field's range against the transfer function's visible ranges, or the
/// isovalues against the range). `bounds` and `field_range` describe the rendered data.
/// `None` when the image shows something.
pub fn empty_image_diagnosis(
    out: &RenderOutput,
    scene: &Scene,
    bounds: (DVec3, DVec3),
    field_range: Option<(f64, f64)>,
) -> Option<String> {
    use crate::base::text::num;
    let (lo, hi) = bounds;
    let cam = &scene.camera;
    let fmt_v = |v: DVec3| format!("({}, {}, {})", num(v.x), num(v.y), num(v.z));
    if out.stats.rays_hit == 0 {
        let corners: Vec<DVec3> = (0..8)
            .map(|i| {
                DVec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        let centre = (lo + hi) * 0.5;
        let where_ = if corners
            .iter()
            .all(|c| (*c - cam.eye()).dot(cam.forward()) <= 0.0)
        {
            "it lies behind the camera".to_string()
        } else {
            match cam.projection() {
                crate::base::camera::Projection::Perspective { fov_y_deg } => {
                    let d = (centre - cam.eye()).normalize_or_zero();
                    let off = d.dot(cam.forward()).clamp(-1.0, 1.0).acos().to_degrees();
                    format!(
                        "its centre is {off:.1}° off the view axis (the vertical field of view is {fov_y_deg}°)"
                    )
                }
                crate::base::camera::Projection::Orthographic { height } => {
                    let q = centre - cam.eye();
                    let off = (q - cam.forward() * q.dot(cam.forward())).length();
                    format!(
                        "its centre is {} from the view axis (the image is {} high)",
                        num(off),
                        num(height)
                    )
                }
            }
        };
        return Some(format!(
            "no ray hit the data: the camera at {} looking at {} does not see the bounds {} – {}; {where_}",
            fmt_v(cam.eye()),
            fmt_v(cam.target()),
            fmt_v(lo),
            fmt_v(hi)
        ));
    }
    if out.image.pixels.iter().any(|p| p[3] > 0.0) {
        return None;
    }
    let field = crate::base::text::short(&scene.field);
    let range = field_range.map_or("no finite values".to_string(), |(a, b)| {
        format!("[{}, {}]", num(a), num(b))
    });
    let isos = &scene.isosurfaces;
    if scene.mode == Mode::Iso || (!isos.is_empty() && scene.mode == Mode::Dvr) {
        let values: Vec<String> = isos.iter().map(|i| num(i.value)).collect();
        return Some(format!(
            "the image is transparent: field '{field}' ranges over {range}; the isovalues {} are not met, or the surfaces are transparent",
            values.join(", ")
        ));
    }
    let vis = scene.transfer_function.visible_ranges();
    let vis_s = if vis.is_empty() {
        "nowhere".to_string()
    } else {
        vis.iter()
            .map(|(a, b)| format!("[{}, {}]", num(*a), num(*b)))
            .collect::<Vec<_>>()
            .join(" ∪ ")
    };
    Some(format!(
        "the image is transparent: field '{field}' ranges over {range}, and the transfer function's opacity is non-zero only on {vis_s}"
    ))
}
