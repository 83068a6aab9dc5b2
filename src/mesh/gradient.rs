//! Gradients of point fields: constant per tet (exact for the linear interpolant) and
//! per vertex (volume-weighted average of the incident tets), for shading.

use glam::DVec3;
use rayon::prelude::*;

use super::Mesh;

/// Per-tet gradients of a point scalar, and optionally vertex gradients.
#[derive(Debug, Clone, Default)]
pub struct Gradients {
    /// One gradient per tet (zero for tets of zero volume).
    pub cell: Vec<DVec3>,
    /// One gradient per vertex, when smooth shading is asked for.
    pub vertex: Option<Vec<DVec3>>,
}

/// A vertex's volume-weighted sum of its tets' gradients and the sum of the weights.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VertexSum {
    /// `Σ |V_t|·∇s_t`.
    pub weighted: DVec3,
    /// `Σ |V_t|`.
    pub weight: f64,
}

/// Sums to add to one vertex's own (see [`Gradients::from_sums`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AddedSum {
    /// The vertex.
    pub vertex: u32,
    /// What to add.
    pub sum: VertexSum,
}

/// The gradient of the linear function taking values `s` at the 4 points `p`:
/// `g = (Δs₁ (e₂×e₃) + Δs₂ (e₃×e₁) + Δs₃ (e₁×e₂)) / det`, `e_i = p_i − p₀`.
/// Zero when the tet is (numerically) flat.
pub fn tet_gradient(p: [DVec3; 4], s: [f64; 4]) -> DVec3 {
    let (e1, e2, e3) = (p[1] - p[0], p[2] - p[0], p[3] - p[0]);
    let c23 = e2.cross(e3);
    let det = e1.dot(c23);
    let scale = e1.length() * e2.length() * e3.length();
    if det.abs() <= 1e-14 * scale || det == 0.0 {
        return DVec3::ZERO;
    }
    (c23 * (s[1] - s[0]) + e3.cross(e1) * (s[2] - s[0]) + e1.cross(e2) * (s[3] - s[0])) / det
}

/// Barycentric coordinates of `x` in the tet `p` (sum to 1); `None` for a flat tet.
pub fn barycentric(p: [DVec3; 4], x: DVec3) -> Option<[f64; 4]> {
    let (e1, e2, e3) = (p[1] - p[0], p[2] - p[0], p[3] - p[0]);
    let det = e1.dot(e2.cross(e3));
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let q = x - p[0];
    let l1 = q.dot(e2.cross(e3)) / det;
    let l2 = e1.dot(q.cross(e3)) / det;
    let l3 = e1.dot(e2.cross(q)) / det;
    Some([1.0 - l1 - l2 - l3, l1, l2, l3])
}

impl Gradients {
    /// Compute per-tet gradients of `s` (one value per point), and vertex gradients if `smooth`.
    pub fn compute(mesh: &Mesh, s: &[f64], smooth: bool) -> Gradients {
        let cell = Self::cells(mesh, s);
        let sums = smooth.then(|| Self::vertex_sums(mesh, &cell));
        Self::from_sums(cell, sums, &[])
    }

    /// The per-tet gradients of `s` (one value per point).
    pub fn cells(mesh: &Mesh, s: &[f64]) -> Vec<DVec3> {
        mesh.tets()
            .par_iter()
            .map(|t| {
                tet_gradient(
                    t.map(|v| mesh.points()[v as usize]),
                    t.map(|v| s[v as usize]),
                )
            })
            .collect()
    }

    /// Each vertex's sums `Σ |V_t|·∇s_t` and `Σ |V_t|` over its tets (`|V_t|` six times
    /// the volume), from the per-tet gradients `cell`: a vertex gradient is their ratio.
    pub fn vertex_sums(mesh: &Mesh, cell: &[DVec3]) -> Vec<VertexSum> {
        let mut sums = vec![VertexSum::default(); mesh.points().len()];
        for (t, g) in mesh.tets().iter().zip(cell) {
            let vol = super::geometry::volume6(t.map(|v| mesh.points()[v as usize])).abs();
            for &v in t {
                sums[v as usize].weighted += *g * vol;
                sums[v as usize].weight += vol;
            }
        }
        sums
    }

    /// The gradients of per-tet gradients `cell` and, when given, the vertices' sums
    /// ([`Gradients::vertex_sums`] of `cell`) with `extra` sums added before the division:
    /// the tets of other ranks around a vertex on a piece boundary (a distributed render),
    /// so that its gradient is the whole mesh's. `sums: None`: no vertex gradients.
    pub fn from_sums(
        cell: Vec<DVec3>,
        sums: Option<Vec<VertexSum>>,
        extra: &[AddedSum],
    ) -> Gradients {
        let vertex = sums.map(|mut sums| {
            for a in extra {
                if let Some(s) = sums.get_mut(a.vertex as usize) {
                    s.weighted += a.sum.weighted;
                    s.weight += a.sum.weight;
                }
            }
            sums.iter()
                .map(|x| {
                    if x.weight > 0.0 {
                        x.weighted / x.weight
                    } else {
                        DVec3::ZERO
                    }
                })
                .collect()
        });
        Gradients { cell, vertex }
    }

    /// The gradient at point `x` inside tet `tet`: the tet's constant gradient, or the
    /// barycentric interpolation of the vertex gradients when they were computed.
    pub fn at(&self, mesh: &Mesh, tet: u32, x: DVec3) -> DVec3 {
        match &self.vertex {
            None => self.cell[tet as usize],
            Some(vg) => {
                let ids = mesh.tets()[tet as usize];
                match barycentric(mesh.tet_points(tet), x) {
                    Some(l) => (0..4)
                        .map(|i| vg[ids[i] as usize] * l[i].clamp(0.0, 1.0))
                        .sum::<DVec3>(),
                    None => self.cell[tet as usize],
                }
            }
        }
    }
}

/// The gradients of a mesh's point scalar, bound to the mesh (the integrators' gradient
/// field, through `crate::render`).
#[derive(Debug, Clone, Copy)]
pub struct MeshGradients<'a> {
    /// The mesh.
    pub mesh: &'a Mesh,
    /// Its gradients.
    pub grads: &'a Gradients,
    /// Largest per-tet gradient magnitude.
    pub max: f64,
}

impl<'a> MeshGradients<'a> {
    /// Bind `grads` to `mesh`.
    pub fn new(mesh: &'a Mesh, grads: &'a Gradients) -> Self {
        let max = grads.cell.iter().map(|v| v.length()).fold(0.0, f64::max);
        MeshGradients { mesh, grads, max }
    }
}

impl MeshGradients<'_> {
    /// The gradient at world point `x` in tet `cell`.
    pub fn at(&self, cell: u32, x: DVec3) -> DVec3 {
        self.grads.at(self.mesh, cell, x)
    }
}
