//! Moving a camera: a look-at description ([`LookAt`]: eye, target, up, projection, image
//! size) and the moves of ParaView's `vtkCamera` (`Azimuth`, `Elevation`, `Zoom`), so that
//! a view can be turned and orbited without writing a scene file.
//!
//! Conventions (as `vtkCamera`):
//! - the *view-up axis* is the given `up` vector (normalised, not orthogonalised against the
//!   viewing direction); it is never changed by the moves;
//! - [`LookAt::azimuth`] rotates the eye about the view-up axis through the target by the
//!   right-hand rule (positive degrees move the eye towards the camera's right);
//! - [`LookAt::elevation`] rotates the eye about the camera's right axis
//!   (`normalise(forward × up)`) through the target; positive degrees move the eye up. The
//!   *elevation* of a camera is the angle of `eye − target` above the plane orthogonal to
//!   up; a move that would bring it to ±[`MAX_ELEVATION_DEG`] or beyond (the view parallel
//!   to up, or over the pole, which turns the image upside down) is refused;
//! - [`LookAt::zoom`] by `f` divides the eye–target distance by `f` (perspective) or the
//!   orthographic image height by `f`.
//!
//! Azimuth and elevation commute (they change the two spherical angles of the eye about up),
//! up to rounding. Angles that are whole multiples of 90° use exact sines and cosines, and a
//! rotation by a multiple of 360° leaves the camera unchanged, so four turns of 90° about an
//! axis-aligned up give back the camera bit for bit.

use glam::DVec3;

use crate::base::camera::{Camera, Projection};
use crate::base::text::num;

/// The largest elevation (degrees above or below the plane orthogonal to up) a move may
/// reach: beyond it the viewing direction is (nearly) parallel to the up vector.
pub const MAX_ELEVATION_DEG: f64 = 89.999;

/// A camera given by where it is, what it looks at and which way is up, with its projection
/// and image size: what [`Camera::new`] is made from, kept so that the target (the centre
/// of the moves) is known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookAt {
    /// Eye position, world units.
    pub eye: DVec3,
    /// The point looked at (the centre of rotation), world units.
    pub target: DVec3,
    /// The view-up vector as given (any length but zero, not parallel to the view).
    pub up: DVec3,
    /// Projection and its parameter.
    pub projection: Projection,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

/// `sin` and `cos` of `deg` degrees, exact at whole multiples of 90°.
fn sin_cos_deg(deg: f64) -> (f64, f64) {
    let r = deg.rem_euclid(360.0);
    if r == 0.0 {
        (0.0, 1.0)
    } else if r == 90.0 {
        (1.0, 0.0)
    } else if r == 180.0 {
        (0.0, -1.0)
    } else if r == 270.0 {
        (-1.0, 0.0)
    } else {
        r.to_radians().sin_cos()
    }
}

/// `v` rotated by `deg` degrees about the unit axis `k` (Rodrigues' rotation formula).
fn rotate(v: DVec3, k: DVec3, deg: f64) -> DVec3 {
    let (s, c) = sin_cos_deg(deg);
    v * c + k.cross(v) * s + k * (k.dot(v) * (1.0 - c))
}

/// A unit vector along `v`, scaled first so that tiny or huge vectors keep their direction
/// (as [`Camera::new`] does); `None` for a zero or non-finite vector.
fn unit(v: DVec3) -> Option<DVec3> {
    let s = v.abs().max_element();
    if !(s > 0.0 && s.is_finite()) {
        return None;
    }
    Some((v / s).normalize())
}

impl LookAt {
    /// The camera this describes (validated by [`Camera::new`]).
    pub fn camera(&self) -> crate::base::error::Result<Camera> {
        Camera::new(
            self.eye,
            self.target,
            self.up,
            self.projection,
            self.width,
            self.height,
        )
    }

    /// The unit viewing direction and the unit view-up axis; an error (one line, naming no
    /// option) when the eye is at the target, up is zero, or up is parallel to the view.
    fn frame(&self) -> Result<(DVec3, DVec3), String> {
        let up = unit(self.up).ok_or("the up vector is zero")?;
        let f = self.target - self.eye;
        if f.length() <= 1e-300 || f.length() <= 1e-12 * self.eye.abs().max_element() {
            return Err("eye and target coincide: the viewing direction is undefined".into());
        }
        let f = f.normalize();
        if f.cross(up).length() < 1e-9 {
            return Err("the up vector is parallel to the viewing direction".into());
        }
        Ok((f, up))
    }

    /// The elevation of the eye (degrees): the angle of `eye − target` above the plane
    /// orthogonal to up, in [−90, 90].
    pub fn elevation_deg(&self) -> Result<f64, String> {
        let (f, up) = self.frame()?;
        Ok((-f).dot(up).clamp(-1.0, 1.0).asin().to_degrees())
    }

    /// The eye rotated by `deg` degrees about the view-up axis through the target.
    pub fn azimuth(&self, deg: f64) -> Result<LookAt, String> {
        if !deg.is_finite() {
            return Err(format!("azimuth {}: not a finite angle", num(deg)));
        }
        let (_, up) = self.frame()?;
        if deg.rem_euclid(360.0) == 0.0 {
            return Ok(*self);
        }
        Ok(LookAt {
            eye: self.target + rotate(self.eye - self.target, up, deg),
            ..*self
        })
    }

    /// The eye rotated by `deg` degrees about the camera's right axis through the target
    /// (positive: up); refused when the elevation would reach ±[`MAX_ELEVATION_DEG`].
    pub fn elevation(&self, deg: f64) -> Result<LookAt, String> {
        if !deg.is_finite() {
            return Err(format!("elevation {}: not a finite angle", num(deg)));
        }
        let (f, up) = self.frame()?;
        let now = self.elevation_deg()?;
        let then = now + deg;
        if then.abs() >= MAX_ELEVATION_DEG {
            return Err(format!(
                "elevation {} from the camera's {}° would put the eye at {}° above the plane orthogonal to up (the view along the up vector, or over the pole); the result must stay within ±{}°",
                num(deg),
                num((now * 1e6).round() / 1e6),
                num((then * 1e6).round() / 1e6),
                num(MAX_ELEVATION_DEG)
            ));
        }
        if deg == 0.0 {
            return Ok(*self);
        }
        let right = f.cross(up).normalize();
        Ok(LookAt {
            eye: self.target + rotate(self.eye - self.target, -right, deg),
            ..*self
        })
    }

    /// Closer by `factor` (> 0): the eye–target distance divided by it (perspective), or
    /// the orthographic height divided by it.
    pub fn zoom(&self, factor: f64) -> Result<LookAt, String> {
        if !(factor > 0.0 && factor.is_finite()) {
            return Err(format!("zoom {}: give a positive factor", num(factor)));
        }
        if factor == 1.0 {
            return Ok(*self);
        }
        Ok(match self.projection {
            Projection::Perspective { .. } => LookAt {
                eye: self.target + (self.eye - self.target) / factor,
                ..*self
            },
            Projection::Orthographic { height } => LookAt {
                projection: Projection::Orthographic {
                    height: height / factor,
                },
                ..*self
            },
        })
    }

    /// Looking along `direction` with `up`, keeping the target and the eye–target distance.
    pub fn looking(&self, direction: DVec3, up: DVec3) -> Result<LookAt, String> {
        let d = unit(direction).ok_or("the viewing direction is zero")?;
        let dist = (self.eye - self.target).length();
        Ok(LookAt {
            eye: self.target - d * dist,
            up,
            ..*self
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> LookAt {
        LookAt {
            eye: DVec3::new(2.916, -2.43, 1.944),
            target: DVec3::new(0.1, 0.2, -0.3),
            up: DVec3::new(0.0, 0.1, 1.0),
            projection: Projection::Perspective { fov_y_deg: 30.0 },
            width: 8,
            height: 8,
        }
    }

    #[test]
    fn four_quarter_turns_are_a_full_turn() {
        let c = cam();
        let mut d = c;
        for _ in 0..4 {
            d = d.azimuth(90.0).unwrap();
        }
        assert!((d.eye - c.eye).length() < 1e-12, "{:?} {:?}", d.eye, c.eye);
        assert_eq!(c.azimuth(360.0).unwrap(), c);
        assert_eq!(c.azimuth(-720.0).unwrap(), c);
    }

    #[test]
    fn azimuth_keeps_distance_and_elevation() {
        let c = cam();
        let d = c.azimuth(37.0).unwrap();
        let r = |l: &LookAt| (l.eye - l.target).length();
        assert!((r(&d) - r(&c)).abs() < 1e-12);
        let e0 = c.elevation_deg().unwrap();
        assert!((d.elevation_deg().unwrap() - e0).abs() < 1e-9);
        // Positive azimuth moves the eye towards the camera's right.
        let cc = c.camera().unwrap();
        assert!((d.eye - c.eye).dot(cc.right()) > 0.0);
    }

    #[test]
    fn elevation_adds_and_stops_at_the_pole() {
        let c = cam();
        let e0 = c.elevation_deg().unwrap();
        let d = c.elevation(20.0).unwrap();
        assert!((d.elevation_deg().unwrap() - (e0 + 20.0)).abs() < 1e-9);
        assert!(d.eye.z > c.eye.z);
        assert!(c.elevation(90.0 - e0).is_err());
        assert!(c.elevation(-90.0 - e0).is_err());
        assert!(c.elevation(89.0 - e0).is_ok());
        // Commutes with azimuth.
        let a = c.azimuth(50.0).unwrap().elevation(-30.0).unwrap();
        let b = c.elevation(-30.0).unwrap().azimuth(50.0).unwrap();
        assert!((a.eye - b.eye).length() < 1e-12);
    }

    #[test]
    fn zoom_and_errors() {
        let c = cam();
        let z = c.zoom(2.0).unwrap();
        assert!(((z.eye - z.target).length() * 2.0 - (c.eye - c.target).length()).abs() < 1e-12);
        let o = LookAt {
            projection: Projection::Orthographic { height: 3.0 },
            ..c
        };
        assert_eq!(
            o.zoom(4.0).unwrap().projection,
            Projection::Orthographic { height: 0.75 }
        );
        assert!(c.zoom(0.0).is_err());
        assert!(c.zoom(-1.0).is_err());
        assert!(c.azimuth(f64::NAN).is_err());
        let parallel = LookAt {
            up: c.target - c.eye,
            ..c
        };
        assert!(parallel.azimuth(10.0).is_err());
        let zero = LookAt {
            up: DVec3::ZERO,
            ..c
        };
        assert!(zero.elevation(10.0).is_err());
    }
}
