//! Gradients of a grid scalar for shading: central differences at the grid points
//! (one-sided at the box faces and next to masked points, zero where both neighbours along
//! an axis are masked), interpolated trilinearly between points (masked corners left out,
//! weights renormalised), mapped to world space by `∇ₓf = A⁻ᵀ ∇ᵢⱼₖf` with
//! `A = direction · diag(spacing)`.

use glam::{DMat3, DVec3};
use rayon::prelude::*;

use super::volume::Volume;
use crate::integrate::composite::GradientField;

/// Per-point world-space gradients of a volume (a [`GradientField`]).
#[derive(Debug, Clone)]
pub struct GridGradients<'a> {
    vol: &'a Volume,
    /// World-space gradient per point (zero at masked points), `f32` to halve the memory.
    grads: Vec<[f32; 3]>,
    max: f64,
}

impl<'a> GridGradients<'a> {
    /// Compute the point gradients of `vol` (parallel over z-slices).
    pub fn new(vol: &'a Volume) -> GridGradients<'a> {
        let g = vol.geometry();
        let d = g.dims();
        let v = vol.values();
        let it: DMat3 = g.inverse_axes().transpose();
        let slice = d[0] * d[1];
        let mut grads = vec![[0.0f32; 3]; v.len()];
        grads
            .par_chunks_mut(slice)
            .enumerate()
            .for_each(|(k, out)| {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let n = g.linear(i, j, k);
                        if v[n].is_nan() {
                            continue;
                        }
                        let idx = [i, j, k];
                        let stride = [1, d[0], slice];
                        let mut gi = DVec3::ZERO;
                        for a in 0..3 {
                            let c = v[n] as f64;
                            let up = (idx[a] + 1 < d[a])
                                .then(|| v[n + stride[a]] as f64)
                                .filter(|x| !x.is_nan());
                            let dn = (idx[a] > 0)
                                .then(|| v[n - stride[a]] as f64)
                                .filter(|x| !x.is_nan());
                            gi[a] = match (dn, up) {
                                (Some(l), Some(r)) => 0.5 * (r - l),
                                (None, Some(r)) => r - c,
                                (Some(l), None) => c - l,
                                (None, None) => 0.0,
                            };
                        }
                        let w = it * gi;
                        out[i + d[0] * j] = [w.x as f32, w.y as f32, w.z as f32];
                    }
                }
            });
        let max = grads
            .par_iter()
            .map(|g| DVec3::new(g[0] as f64, g[1] as f64, g[2] as f64).length())
            .reduce(|| 0.0, f64::max);
        GridGradients { vol, grads, max }
    }

    /// The world gradient stored at point `n` (linear index).
    pub fn at_point(&self, n: usize) -> DVec3 {
        let g = self.grads[n];
        DVec3::new(g[0] as f64, g[1] as f64, g[2] as f64)
    }
}

impl GradientField for GridGradients<'_> {
    fn gradient_at(&self, _cell: u32, x: DVec3) -> DVec3 {
        let vol = self.vol;
        let geo = vol.geometry();
        let (c, f) = vol.locate(geo.world_to_index(x));
        let mut acc = DVec3::ZERO;
        let mut wsum = 0.0;
        for corner in 0..8 {
            let o = [corner & 1, (corner >> 1) & 1, (corner >> 2) & 1];
            let n = geo.linear(c[0] + o[0], c[1] + o[1], c[2] + o[2]);
            if vol.values()[n].is_nan() {
                continue;
            }
            let w: f64 = (0..3)
                .map(|a| if o[a] == 1 { f[a] } else { 1.0 - f[a] })
                .product();
            acc += self.at_point(n) * w;
            wsum += w;
        }
        if wsum > 0.0 {
            acc / wsum
        } else {
            DVec3::ZERO
        }
    }
    fn max_magnitude(&self) -> f64 {
        self.max
    }
}
