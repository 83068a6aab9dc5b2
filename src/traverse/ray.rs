//! Rays and the per-ray projection frame.

use glam::DVec3;

/// A ray: origin and unit direction in world coordinates. Distances `t` are world units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Where `t = 0`.
    pub origin: DVec3,
    /// Unit direction.
    pub dir: DVec3,
}

impl Ray {
    /// A ray from `origin` along `dir` (normalised here; `dir` must be non-zero and finite).
    pub fn new(origin: DVec3, dir: DVec3) -> Ray {
        Ray {
            origin,
            dir: dir.normalize(),
        }
    }
    /// The point at distance `t`.
    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + self.dir * t
    }
}

/// An orthonormal frame `(u, v, d)` with `u × v = d`, used to project vertices onto the plane
/// perpendicular to the ray: `(x, y)` in that plane, `z` the distance along the ray.
#[derive(Debug, Clone, Copy)]
pub struct RayFrame {
    pub(crate) o: DVec3,
    pub(crate) d: DVec3,
    pub(crate) u: DVec3,
    pub(crate) v: DVec3,
}

impl RayFrame {
    /// The frame of `ray`.
    pub fn new(ray: &Ray) -> RayFrame {
        let d = ray.dir;
        // Any unit vector perpendicular to d (Duff et al. 2017, "Building an orthonormal basis,
        // revisited"), then v = d × u so that u × v = d.
        let sign = 1f64.copysign(d.z);
        let a = -1.0 / (sign + d.z);
        let b = d.x * d.y * a;
        let u = DVec3::new(1.0 + sign * d.x * d.x * a, sign * b, -sign * d.x);
        let v = d.cross(u);
        RayFrame {
            o: ray.origin,
            d,
            u,
            v,
        }
    }
    /// Project a point: `[x, y, z]` with `z` the ray distance of its foot point.
    #[inline]
    pub fn project(&self, p: DVec3) -> [f64; 3] {
        let q = p - self.o;
        [q.dot(self.u), q.dot(self.v), q.dot(self.d)]
    }
}
