//! Exact geometric predicates on the mesh's `f64` coordinates.

use glam::DVec3;

pub use crate::base::ray::{COORD_MAX, COORD_MIN};

/// Whether every coordinate is 0 or has a magnitude in `[COORD_MIN, COORD_MAX]`, the range
/// where [`orientation`] is exact (Shewchuk's predicates are exact only when no product
/// overflows or underflows). Coordinates that are NaN or infinite are outside it.
pub fn in_exact_range(p: DVec3) -> bool {
    p.to_array()
        .iter()
        .all(|&x| x == 0.0 || (COORD_MIN..=COORD_MAX).contains(&x.abs()))
}

/// Sign of the signed volume `det[p1-p0, p2-p0, p3-p0]`, evaluated exactly
/// (Shewchuk's adaptive predicate from the `robust` crate). `+1` is the VTK_TETRA
/// ("positive") orientation, `0` a tet of exactly zero volume.
pub fn orientation(p: [DVec3; 4]) -> i8 {
    let c = |v: DVec3| robust::Coord3D {
        x: v.x,
        y: v.y,
        z: v.z,
    };
    // robust::orient3d(a, b, c, d) = det[a-d, b-d, c-d] = -det[p1-p0, p2-p0, p3-p0].
    let o = robust::orient3d(c(p[0]), c(p[1]), c(p[2]), c(p[3]));
    if o < 0.0 {
        1
    } else if o > 0.0 {
        -1
    } else {
        0
    }
}

/// Six times the signed volume, in floating point (not exact; for measures, not decisions).
pub fn volume6(p: [DVec3; 4]) -> f64 {
    (p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0]))
}

/// Length of the longest of the six edges.
pub fn longest_edge(p: [DVec3; 4]) -> f64 {
    let mut m: f64 = 0.0;
    for i in 0..4 {
        for j in i + 1..4 {
            m = m.max(p[i].distance(p[j]));
        }
    }
    m
}

/// Axis-aligned bounds of a set of points; `(+inf, -inf)` for an empty set.
pub fn bounds(points: &[DVec3]) -> (DVec3, DVec3) {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    (lo, hi)
}

/// The axis (0 = x, 1 = y, 2 = z) of the largest component of `extent` (ties go to the
/// earlier axis): where a box tree cuts a node.
pub fn longest_axis(extent: DVec3) -> usize {
    if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    }
}
