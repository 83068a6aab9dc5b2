//! Cutting into the volume: clip planes and a crop box restrict every ray to the part of
//! it inside the kept region, an intersection of half-spaces (convex), so each ray keeps
//! one parameter range `[t0, t1]` and its segments are clipped to it exactly.

use glam::DVec3;

use super::ray::Ray;

/// Most clip planes in a scene.
pub const MAX_CLIP_PLANES: usize = 6;

/// A plane keeping the half-space where `(p − origin) · normal ≥ 0` (world units; `normal`
/// need not be of unit length, only non-zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipPlane {
    /// A point of the plane.
    pub origin: DVec3,
    /// Points into the kept side.
    pub normal: DVec3,
}

/// An axis-aligned box keeping `min ≤ p ≤ max` (world units, componentwise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CropBox {
    /// Lower corner.
    pub min: DVec3,
    /// Upper corner.
    pub max: DVec3,
}

/// A scene's clipping: the kept region is inside every plane's kept half-space and the
/// crop box; `cap` draws the cut faces.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Clipping {
    /// Clip planes (at most [`MAX_CLIP_PLANES`]).
    pub planes: Vec<ClipPlane>,
    /// The crop box.
    pub crop_box: Option<CropBox>,
    /// Draw the cut face: where a ray enters the kept region through a plane or a box face
    /// inside the mesh, it ends there on an opaque surface coloured by the transfer
    /// function's colour of the field at that point (flat, unshaded).
    pub cap: bool,
}

/// The part of a ray inside the kept region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeptRange {
    /// Where the ray enters the kept region (`≥ 0`).
    pub t0: f64,
    /// Where it leaves it (`≤ ray.t_max`; may be infinite).
    pub t1: f64,
    /// Whether `t0` is on a cut (a plane or box face), not the ray's origin.
    pub cut: bool,
}

impl Clipping {
    /// No planes and no box: nothing is cut.
    pub fn is_empty(&self) -> bool {
        self.planes.is_empty() && self.crop_box.is_none()
    }

    /// The part of `ray` (over `0 ≤ t ≤ ray.t_max`) in the kept region; `None` when there
    /// is none or it has zero length.
    pub fn kept(&self, ray: &Ray) -> Option<KeptRange> {
        let mut r = KeptRange {
            t0: 0.0,
            t1: ray.t_max,
            cut: false,
        };
        // A half-space `a + b t ≥ 0` along the ray.
        let mut keep = |a: f64, b: f64| -> bool {
            if b > 0.0 {
                let t = -a / b;
                if t > r.t0 {
                    r.t0 = t;
                    r.cut = true;
                }
            } else if b < 0.0 {
                r.t1 = r.t1.min(-a / b);
            } else if a < 0.0 {
                return false;
            }
            true
        };
        for p in &self.planes {
            if !keep((ray.origin - p.origin).dot(p.normal), ray.dir.dot(p.normal)) {
                return None;
            }
        }
        if let Some(b) = &self.crop_box {
            for k in 0..3 {
                let (o, d) = (ray.origin[k], ray.dir[k]);
                if !keep(o - b.min[k], d) || !keep(b.max[k] - o, -d) {
                    return None;
                }
            }
        }
        (r.t0 < r.t1).then_some(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f64; 3], d: [f64; 3]) -> Ray {
        Ray::new(DVec3::from(o), DVec3::from(d))
    }

    #[test]
    fn planes_and_box() {
        let c = Clipping {
            planes: vec![ClipPlane {
                origin: DVec3::new(0.5, 0.0, 0.0),
                normal: DVec3::new(2.0, 0.0, 0.0),
            }],
            crop_box: None,
            cap: false,
        };
        // From x = -1 along +x: kept from x = 0.5 on, a cut.
        let k = c.kept(&ray([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0])).unwrap();
        assert_eq!((k.t0, k.t1, k.cut), (1.5, f64::INFINITY, true));
        // From inside the kept side, looking back: kept until the plane, no cut.
        let k = c.kept(&ray([2.0, 0.0, 0.0], [-1.0, 0.0, 0.0])).unwrap();
        assert_eq!((k.t0, k.t1, k.cut), (0.0, 1.5, false));
        // Parallel to the plane, on the removed side: nothing.
        assert!(c.kept(&ray([0.0, 0.0, 0.0], [0.0, 1.0, 0.0])).is_none());
        // Parallel, on the plane itself: kept (≥ 0).
        assert!(c.kept(&ray([0.5, 0.0, 0.0], [0.0, 1.0, 0.0])).is_some());
        let b = Clipping {
            planes: vec![],
            crop_box: Some(CropBox {
                min: DVec3::splat(-1.0),
                max: DVec3::splat(1.0),
            }),
            cap: true,
        };
        let k = b.kept(&ray([-3.0, 0.0, 0.0], [1.0, 0.0, 0.0])).unwrap();
        assert_eq!((k.t0, k.t1, k.cut), (2.0, 4.0, true));
        assert!(b.kept(&ray([-3.0, 2.0, 0.0], [1.0, 0.0, 0.0])).is_none());
        // Through an edge of the box exactly: a zero-length range is none.
        assert!(b
            .kept(&ray([-3.0, 1.0, 1.0], [1.0, 0.0, 0.0]))
            .is_some_and(|k| k.t1 > k.t0));
        assert!(b.kept(&ray([-3.0, -3.0, 0.0], [1.0, 1.0, 0.0])).is_some());
        // The far limit.
        let k = b
            .kept(&ray([-3.0, 0.0, 0.0], [1.0, 0.0, 0.0]).with_t_max(3.0))
            .unwrap();
        assert_eq!(k.t1, 3.0);
        assert!(b
            .kept(&ray([-3.0, 0.0, 0.0], [1.0, 0.0, 0.0]).with_t_max(1.5))
            .is_none());
    }
}
