//! Cameras make rays, nothing else.
//!
//! Frame: `forward = normalise(target − eye)`, `right = normalise(forward × up)`,
//! `up' = right × forward`. Pixel (row r, column c), row 0 at the top, is sampled at its
//! centre: `x = 2(c + ½)/W − 1`, `y = 1 − 2(r + ½)/H`.
//! - perspective: direction `normalise(forward + x·tan(fov/2)·(W/H)·right + y·tan(fov/2)·up')`
//!   from the eye (`fov` is the full vertical angle);
//! - orthographic: origin `eye + x·(height/2)(W/H)·right + y·(height/2)·up'`, direction
//!   `forward` (`height` is the world height of the whole image).

use glam::DVec3;

use crate::base::error::{Error, Result};
use crate::base::ray::COORD_MAX;

/// Largest accepted image side, pixels.
pub const MAX_IMAGE_SIDE: u32 = 32768;
use crate::base::ray::Ray;

/// The projection and its one parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// Perspective with the full vertical field of view in degrees, in (0, 180).
    Perspective {
        /// Full vertical angle, degrees.
        fov_y_deg: f64,
    },
    /// Orthographic with the world height of the image.
    Orthographic {
        /// World units.
        height: f64,
    },
}

/// How the rays of a pixel taking several are placed and weighted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PixelFilter {
    /// Uniform over the pixel, equal weights (default).
    #[default]
    Box,
    /// The tent `(1 − |x|)(1 − |y|)` over `[−1, 1]²` pixels about the pixel's centre
    /// (reaching into the neighbours), by filter importance sampling: the stratified
    /// positions are warped by the tent's inverse distribution, then averaged with equal
    /// weights (Ernst, Stamminger & Greiner, "Filter importance sampling", IEEE RT 2006).
    Tent,
}

/// A pinhole or orthographic camera for an image of `width × height` pixels. Made (and
/// checked) by [`Camera::new`]; the frame it derives is read through the getters, so it
/// cannot go out of step with the eye, target and projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Eye position (perspective centre; centre of the orthographic image plane).
    eye: DVec3,
    /// Unit viewing direction.
    forward: DVec3,
    /// Unit right vector.
    right: DVec3,
    /// Unit up vector, orthogonal to `forward` and `right`.
    up: DVec3,
    /// Projection.
    projection: Projection,
    /// Image width in pixels.
    width: u32,
    /// Image height in pixels.
    height: u32,
    /// `tan(fov/2)` for perspective (1 for orthographic), computed once.
    tan_half: f64,
    /// The point looked at, as given.
    target: DVec3,
}

impl Camera {
    /// Build and validate a camera. Errors use JSON paths under `camera.` (and `image.`).
    pub fn new(
        eye: DVec3,
        target: DVec3,
        up: DVec3,
        projection: Projection,
        width: u32,
        height: u32,
    ) -> Result<Camera> {
        if width == 0 || height == 0 {
            return Err(Error::scene(
                "image",
                format!("image size {width}x{height}: width and height must be at least 1"),
            ));
        }
        if width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
            return Err(Error::scene(
                "image",
                format!("image size {width}x{height}: at most {MAX_IMAGE_SIDE} pixels per side"),
            ));
        }
        for (name, v) in [("eye", eye), ("target", target), ("up", up)] {
            if !v.is_finite() {
                return Err(Error::scene(
                    format!("camera.{name}"),
                    "coordinates must be finite numbers",
                ));
            }
            if name != "up" && v.abs().max_element() > COORD_MAX {
                return Err(Error::scene(
                    format!("camera.{name}"),
                    format!(
                        "coordinate {} is outside the supported range ±{:.3e} (where the walk's exact tests hold)",
                        crate::base::text::num(v.abs().max_element()),
                        COORD_MAX
                    ),
                ));
            }
        }
        // Scale before normalising, so that tiny or huge vectors keep their direction.
        let up = up / up.abs().max_element().max(f64::MIN_POSITIVE);
        let f = target - eye;
        if f.length() <= 1e-300 || f.length() <= 1e-12 * eye.abs().max_element() {
            return Err(Error::scene(
                "camera.target",
                "eye and target coincide: the viewing direction is undefined",
            ));
        }
        let forward = f.normalize();
        if up.length() == 0.0 {
            return Err(Error::scene("camera.up", "up vector is zero"));
        }
        let r = forward.cross(up.normalize());
        if r.length() < 1e-9 {
            return Err(Error::scene(
                "camera.up",
                "up vector is parallel to the viewing direction",
            ));
        }
        let right = r.normalize();
        let up2 = right.cross(forward);
        match projection {
            Projection::Perspective { fov_y_deg } => {
                if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) {
                    return Err(Error::scene(
                        "camera.fov_y_deg",
                        format!(
                            "field of view {} must be in (0, 180) degrees",
                            crate::base::text::num(fov_y_deg)
                        ),
                    ));
                }
            }
            Projection::Orthographic { height } => {
                if !(height > 0.0 && height <= COORD_MAX) {
                    return Err(Error::scene(
                        "camera.height",
                        format!(
                            "orthographic height {} must be a positive number",
                            crate::base::text::num(height)
                        ),
                    ));
                }
            }
        }
        let tan_half = match projection {
            Projection::Perspective { fov_y_deg } => (fov_y_deg.to_radians() * 0.5).tan(),
            Projection::Orthographic { .. } => 1.0,
        };
        Ok(Camera {
            eye,
            forward,
            right,
            up: up2,
            projection,
            width,
            height,
            tan_half,
            target,
        })
    }

    /// Eye position (perspective centre; centre of the orthographic image plane).
    pub fn eye(&self) -> DVec3 {
        self.eye
    }
    /// Unit viewing direction, `normalise(target − eye)`.
    pub fn forward(&self) -> DVec3 {
        self.forward
    }
    /// Unit right vector, `normalise(forward × up)`.
    pub fn right(&self) -> DVec3 {
        self.right
    }
    /// Unit up vector of the image, `right × forward` (orthogonal to both).
    pub fn up(&self) -> DVec3 {
        self.up
    }
    /// The projection and its parameter.
    pub fn projection(&self) -> Projection {
        self.projection
    }
    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The point the camera looks at, as given to [`Camera::new`] (messages name it; the
    /// rays depend only on its direction from the eye).
    pub fn target(&self) -> DVec3 {
        self.target
    }

    /// The same camera (eye, target, up, projection) for an image of `width × height`.
    pub fn with_size(&self, width: u32, height: u32) -> Result<Camera> {
        Camera::new(
            self.eye,
            self.target,
            self.up,
            self.projection,
            width,
            height,
        )
    }

    /// The ray through normalised image coordinates `x, y ∈ [−1, 1]` (x right, y up).
    #[inline]
    pub fn ray_ndc(&self, x: f64, y: f64) -> Ray {
        let aspect = self.width as f64 / self.height as f64;
        match self.projection {
            Projection::Perspective { .. } => {
                let th = self.tan_half;
                let d = self.forward + self.right * (x * th * aspect) + self.up * (y * th);
                Ray::new(self.eye, d)
            }
            Projection::Orthographic { height } => {
                let h = 0.5 * height;
                Ray {
                    origin: self.eye + self.right * (x * h * aspect) + self.up * (y * h),
                    dir: self.forward,
                    t_max: f64::INFINITY,
                }
            }
        }
    }

    /// The ray through the centre of pixel (`row`, `col`), row 0 at the top.
    #[inline]
    pub fn ray(&self, row: u32, col: u32) -> Ray {
        self.ray_at(row, col, 0.5, 0.5)
    }

    /// The ray through the point (`fx`, `fy`) of pixel (`row`, `col`): `fx` from the
    /// pixel's left edge, `fy` from its top edge, in pixels (`0.5, 0.5` is the centre).
    #[inline]
    pub fn ray_at(&self, row: u32, col: u32, fx: f64, fy: f64) -> Ray {
        let x = 2.0 * (col as f64 + fx) / self.width as f64 - 1.0;
        let y = 1.0 - 2.0 * (row as f64 + fy) / self.height as f64;
        self.ray_ndc(x, y)
    }
}
