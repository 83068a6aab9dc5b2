//! A camera path: key frames of the camera, interpolated for every frame between them.
//!
//! ```json
//! "camera_path": {
//!   "interpolation": "spline",
//!   "keys": [
//!     {"frame": 0,  "eye": [3, 0, 1], "target": [0, 0, 0], "up": [0, 0, 1]},
//!     {"frame": 24, "eye": [0, 3, 1], "target": [0, 0, 0], "up": [0, 0, 1], "fov_y_deg": 25},
//!     {"frame": 48, "eye": [-3, 0, 2], "target": [0, 0, 0.5], "up": [0, 0, 1]}
//!   ]
//! }
//! ```
//!
//! Frame `f` between keys `i` and `i + 1` has `u = (f − fᵢ)/(fᵢ₊₁ − fᵢ)`. The eye and the
//! target follow a uniform Catmull–Rom spline through the keys (`"spline"`, the default;
//! the end keys repeated at the ends) or straight lines (`"linear"`); the up vector, the
//! field of view (perspective) or the height (orthographic) are linear in `u` (a key
//! without them takes the scene camera's). At a key's frame the camera is the key's.

use glam::DVec3;

use crate::base::camera::{Camera, Projection};
use crate::base::error::{Error, Result};

/// Most key frames in a path.
pub const MAX_KEYS: usize = 1000;
/// Most frames a path may span (its last key's frame + 1).
pub const MAX_FRAMES: usize = 100_000;

/// One key frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraKey {
    /// The frame number it holds at (0-based; the first key's is 0).
    pub frame: usize,
    /// Eye position, world units.
    pub eye: DVec3,
    /// Target, world units.
    pub target: DVec3,
    /// Up vector (any length but zero).
    pub up: DVec3,
    /// Full vertical field of view, degrees (perspective); `None`: the scene camera's.
    pub fov_y_deg: Option<f64>,
    /// World height of the image (orthographic); `None`: the scene camera's.
    pub height: Option<f64>,
}

/// How eye and target move between keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PathInterpolation {
    /// A uniform Catmull–Rom spline through the keys (default).
    #[default]
    Spline,
    /// Straight lines between keys.
    Linear,
}

/// Key frames and how to go between them.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraPath {
    /// At least two, frames strictly increasing from 0.
    pub keys: Vec<CameraKey>,
    /// Eye and target interpolation.
    pub interpolation: PathInterpolation,
}

impl CameraPath {
    /// The number of frames: the last key's frame + 1.
    pub fn frames(&self) -> usize {
        self.keys.last().map_or(0, |k| k.frame + 1)
    }

    /// The camera of `frame` (clamped to the last), with the image size and projection kind
    /// of `base` (the scene camera). An interpolated camera that is not valid (eye on the
    /// target, up along the view) is an error naming the frame.
    pub fn camera_at(&self, frame: usize, base: &Camera) -> Result<Camera> {
        let n = self.keys.len();
        if n == 0 {
            return Ok(*base);
        }
        let frame = frame.min(self.frames().saturating_sub(1));
        let i = self
            .keys
            .partition_point(|k| k.frame <= frame)
            .saturating_sub(1)
            .min(n.saturating_sub(2));
        let (a, b) = (&self.keys[i], &self.keys[(i + 1).min(n - 1)]);
        let u = if b.frame > a.frame {
            ((frame as f64 - a.frame as f64) / (b.frame - a.frame) as f64).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let key = |j: isize| &self.keys[j.clamp(0, n as isize - 1) as usize];
        let (ii, p) = (i as isize, &self.interpolation);
        let curve = |f: fn(&CameraKey) -> DVec3| match p {
            PathInterpolation::Linear => f(a).lerp(f(b), u),
            PathInterpolation::Spline => catmull_rom(
                f(key(ii - 1)),
                f(key(ii)),
                f(key(ii + 1)),
                f(key(ii + 2)),
                u,
            ),
        };
        let (eye, target) = if u == 0.0 {
            (a.eye, a.target)
        } else if u == 1.0 {
            (b.eye, b.target)
        } else {
            (curve(|k| k.eye), curve(|k| k.target))
        };
        let scale = |v: DVec3| v / v.abs().max_element().max(f64::MIN_POSITIVE);
        let up = scale(a.up).lerp(scale(b.up), u);
        let lin = |x: Option<f64>, y: Option<f64>, d: f64| {
            let (x, y) = (x.unwrap_or(d), y.unwrap_or(d));
            x + (y - x) * u
        };
        let projection = match base.projection() {
            Projection::Perspective { fov_y_deg } => Projection::Perspective {
                fov_y_deg: lin(a.fov_y_deg, b.fov_y_deg, fov_y_deg),
            },
            Projection::Orthographic { height } => Projection::Orthographic {
                height: lin(a.height, b.height, height),
            },
        };
        Camera::new(eye, target, up, projection, base.width(), base.height()).map_err(|e| match e {
            Error::Scene { message, .. } => {
                Error::scene("camera_path", format!("frame {frame}: {message}"))
            }
            other => other,
        })
    }
}

/// The uniform Catmull–Rom spline through `p1` (u = 0) and `p2` (u = 1), with neighbours
/// `p0` and `p3`.
fn catmull_rom(p0: DVec3, p1: DVec3, p2: DVec3, p3: DVec3, u: f64) -> DVec3 {
    let (u2, u3) = (u * u, u * u * u);
    0.5 * (2.0 * p1
        + (p2 - p0) * u
        + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * u2
        + (3.0 * p1 - p0 - 3.0 * p2 + p3) * u3)
}

/// Check a path against the scene camera `base`: 2 to [`MAX_KEYS`] keys, frames strictly
/// increasing from 0 up to [`MAX_FRAMES`] − 1, every key a valid camera.
pub(super) fn check(p: &CameraPath, base: &Camera) -> Result<()> {
    let n = p.keys.len();
    if !(2..=MAX_KEYS).contains(&n) {
        return Err(Error::scene(
            "camera_path.keys",
            format!("{n} keys: give 2 to {MAX_KEYS}"),
        ));
    }
    if p.keys[0].frame != 0 {
        return Err(Error::scene(
            "camera_path.keys[0].frame",
            format!("{}: the first key is frame 0", p.keys[0].frame),
        ));
    }
    for (i, w) in p.keys.windows(2).enumerate() {
        if w[1].frame <= w[0].frame {
            return Err(Error::scene(
                format!("camera_path.keys[{}].frame", i + 1),
                format!(
                    "{} after {}: frames must increase from key to key",
                    w[1].frame, w[0].frame
                ),
            ));
        }
    }
    if p.frames() > MAX_FRAMES {
        return Err(Error::scene(
            format!("camera_path.keys[{}].frame", n - 1),
            format!("{}: at most {} frames", p.keys[n - 1].frame, MAX_FRAMES),
        ));
    }
    for (i, k) in p.keys.iter().enumerate() {
        let at = format!("camera_path.keys[{i}]");
        match base.projection() {
            Projection::Perspective { .. } if k.height.is_some() => {
                return Err(Error::scene(
                    format!("{at}.height"),
                    "'height' is for orthographic cameras; perspective uses 'fov_y_deg'",
                ))
            }
            Projection::Orthographic { .. } if k.fov_y_deg.is_some() => {
                return Err(Error::scene(
                    format!("{at}.fov_y_deg"),
                    "'fov_y_deg' is for perspective cameras; orthographic uses 'height'",
                ))
            }
            _ => {}
        }
        p.camera_at(k.frame, base).map_err(|e| match e {
            Error::Scene { message, .. } => Error::scene(
                &at,
                message
                    .split_once(": ")
                    .map_or(message.clone(), |(_, m)| m.to_string()),
            ),
            other => other,
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(frame: usize, eye: [f64; 3]) -> CameraKey {
        CameraKey {
            frame,
            eye: DVec3::from(eye),
            target: DVec3::ZERO,
            up: DVec3::Z,
            fov_y_deg: None,
            height: None,
        }
    }

    #[test]
    fn keys_hold_and_frames_between_move_smoothly() {
        let base = Camera::new(
            DVec3::new(3.0, 0.0, 0.0),
            DVec3::ZERO,
            DVec3::Z,
            Projection::Perspective { fov_y_deg: 30.0 },
            8,
            8,
        )
        .unwrap();
        for interpolation in [PathInterpolation::Spline, PathInterpolation::Linear] {
            let mut k2 = key(10, [0.0, 3.0, 0.0]);
            k2.fov_y_deg = Some(50.0);
            let p = CameraPath {
                keys: vec![key(0, [3.0, 0.0, 0.0]), k2, key(30, [-3.0, 0.0, 1.0])],
                interpolation,
            };
            check(&p, &base).unwrap();
            assert_eq!(p.frames(), 31);
            assert_eq!(
                p.camera_at(10, &base).unwrap().eye(),
                DVec3::new(0.0, 3.0, 0.0)
            );
            let c5 = p.camera_at(5, &base).unwrap();
            assert_eq!(c5.projection(), Projection::Perspective { fov_y_deg: 40.0 });
            if interpolation == PathInterpolation::Linear {
                assert!((c5.eye() - DVec3::new(1.5, 1.5, 0.0)).length() < 1e-12);
            }
            // Steps between frames stay small (no jumps at the keys).
            let mut last = p.camera_at(0, &base).unwrap().eye();
            for f in 1..=30 {
                let e = p.camera_at(f, &base).unwrap().eye();
                assert!((e - last).length() < 0.6, "frame {f}");
                last = e;
            }
        }
        let bad = CameraPath {
            keys: vec![key(0, [3.0, 0.0, 0.0]), key(0, [0.0, 3.0, 0.0])],
            interpolation: PathInterpolation::Linear,
        };
        assert!(check(&bad, &base)
            .unwrap_err()
            .to_string()
            .contains("increase"));
    }
}
