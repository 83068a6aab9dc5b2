//! The orientation predicate of the walk, exact and symbolically perturbed.

/// Orientation of the directed edge `a -> b` (projected 2-D points) with respect to the
/// projected ray, which sits at the origin perturbed to `(ε, ε²)`.
///
/// Returns the floating-point value `a.x*b.y - a.y*b.x` (twice the signed area of the
/// triangle (a, b, origin); used for barycentric weights) and its sign, decided exactly
/// (fast filter, then Shewchuk's adaptive `orient2d`). When the exact value is zero the
/// perturbation decides: the sign of `a.y - b.y`, then of `b.x - a.x`; it is 0 only when
/// `a == b` (an edge parallel to the ray). The result is antisymmetric:
/// `orient_edge(b, a) == (-v, -s)`, which is what makes neighbouring tets agree.
#[inline]
pub fn orient_edge(a: [f64; 2], b: [f64; 2]) -> (f64, i8, bool) {
    let p1 = a[0] * b[1];
    let p2 = a[1] * b[0];
    let det = p1 - p2;
    // Shewchuk's ccwerrboundA = (3 + 16 eps) eps.
    let bound = 3.330_669_073_875_472e-16 * (p1.abs() + p2.abs());
    if det > bound {
        return (det, 1, false);
    }
    if det < -bound {
        return (det, -1, false);
    }
    let exact = robust::orient2d(
        robust::Coord { x: a[0], y: a[1] },
        robust::Coord { x: b[0], y: b[1] },
        robust::Coord { x: 0.0, y: 0.0 },
    );
    if exact > 0.0 {
        (det, 1, false)
    } else if exact < 0.0 {
        (det, -1, false)
    } else {
        // Symbolic perturbation of the origin to (ε, ε²).
        let s = if a[1] != b[1] {
            if a[1] > b[1] {
                1
            } else {
                -1
            }
        } else if b[0] > a[0] {
            1
        } else if b[0] < a[0] {
            -1
        } else {
            0
        };
        (0.0, s, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn antisymmetric_and_perturbed() {
        let pts = [
            [0.0, 0.0],
            [1.0, 0.0],
            [0.0, 1.0],
            [-1.0, -1.0],
            [2.0, 2.0],
            [1e-300, 3.0],
            [0.1, 0.3],
        ];
        for a in pts {
            for b in pts {
                let (v1, s1, _) = orient_edge(a, b);
                let (v2, s2, _) = orient_edge(b, a);
                assert_eq!(v1, -v2);
                assert_eq!(s1, -s2);
                assert_eq!(s1 == 0, a == b);
            }
        }
        // Collinear with the origin: the perturbation decides.
        assert_eq!(orient_edge([1.0, 1.0], [2.0, 2.0]).1, -1);
        assert_eq!(orient_edge([-1.0, 0.0], [1.0, 0.0]).1, 1);
        // Near-degenerate input: the filter must defer to the exact predicate.
        let (a, b) = ([0.1, 0.3], [0.3, 0.9000000000000001]);
        let exact = robust::orient2d(
            robust::Coord { x: a[0], y: a[1] },
            robust::Coord { x: b[0], y: b[1] },
            robust::Coord { x: 0.0, y: 0.0 },
        );
        assert!(exact != 0.0);
        assert_eq!(orient_edge(a, b).1 as f64, exact.signum());
    }
}
