//! Rays, and the range of world coordinates the library supports.

use glam::DVec3;

/// Largest coordinate magnitude accepted, 2^300 (about 2.0e90): with larger values the
/// products inside the exact predicates could overflow.
pub const COORD_MAX: f64 = 2.037035976334486e90;
/// Smallest non-zero coordinate magnitude accepted, 2^-300 (about 4.9e-91): with smaller
/// values the products inside the exact predicates could underflow.
pub const COORD_MIN: f64 = 4.909093465297727e-91;

/// What is wrong with coordinate `x` of a point given as input, if anything: not finite,
/// or outside ±[`COORD_MAX`] (the message says the limit, as the camera's does).
pub fn coordinate_problem(x: f64) -> Option<String> {
    if !x.is_finite() {
        return Some(format!(
            "coordinate {} is not a finite number",
            crate::base::text::num(x)
        ));
    }
    (x.abs() > COORD_MAX).then(|| {
        format!(
            "coordinate {} is outside the supported range ±{COORD_MAX:.3e}",
            crate::base::text::num(x)
        )
    })
}

/// A ray: origin, unit direction and far limit in world coordinates. Distances `t` are world
/// units from the origin; a ray covers `0 ≤ t ≤ t_max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Where `t = 0`.
    pub origin: DVec3,
    /// Unit direction.
    pub dir: DVec3,
    /// Far limit (world units, `> 0`; `f64::INFINITY` by default): ray sources produce no
    /// segment beyond it and clip the one that crosses it (an opaque surface or a depth
    /// buffer ends the ray there).
    pub t_max: f64,
}

impl Ray {
    /// A ray from `origin` along `dir` (normalised here; `dir` must be non-zero and finite),
    /// without a far limit.
    pub fn new(origin: DVec3, dir: DVec3) -> Ray {
        Ray {
            origin,
            dir: dir.normalize(),
            t_max: f64::INFINITY,
        }
    }
    /// The same ray ending at `t_max` (world units).
    pub fn with_t_max(self, t_max: f64) -> Ray {
        Ray { t_max, ..self }
    }
    /// The point at distance `t`.
    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + self.dir * t
    }
}
