//! Space-filling-curve reordering: points sorted along a Morton (Z-order) curve, tets by
//! their lowest-ranked vertex (so in the same order), so that tets close in space are close
//! in memory and a walk touches few cache lines. Vertex order inside each tet is kept, so the
//! face adjacency is remapped, not rebuilt (by [`Mesh::reordered`]) or built once on the
//! ordered arrays (by [`Mesh::from_raw_reordered`]). Fields are permuted with their points or
//! cells.

use glam::DVec3;
use rayon::prelude::*;

use std::time::Instant;

use super::field::{Association, Field};
use super::geometry;
use super::raw::RawMesh;
use super::topology::{FaceRef, BOUNDARY};
use super::Mesh;
use crate::base::error::Result;

/// Spread the low 21 bits of `x` so that they occupy every third bit.
#[inline]
fn spread(mut x: u64) -> u64 {
    x &= 0x1f_ffff;
    x = (x | x << 32) & 0x1f00000000ffff;
    x = (x | x << 16) & 0x1f0000ff0000ff;
    x = (x | x << 8) & 0x100f00f00f00f00f;
    x = (x | x << 4) & 0x10c30c30c30c30c3;
    x = (x | x << 2) & 0x1249249249249249;
    x
}

/// The 63-bit Morton code of `p` inside the box `[lo, lo + 1/inv]`.
#[inline]
fn morton(p: DVec3, lo: DVec3, inv: DVec3) -> u64 {
    let q = ((p - lo) * inv).clamp(DVec3::ZERO, DVec3::splat(1.0)) * 2_097_151.0;
    spread(q.x as u64) | spread(q.y as u64) << 1 | spread(q.z as u64) << 2
}

/// The permutations applied by [`Mesh::reordered`]: `new_of_old[old] = new` for points and
/// tets, and the inverses.
#[derive(Debug, Clone, Default)]
pub struct Reordering {
    /// New id of each input point.
    pub point_new_of_old: Vec<u32>,
    /// New id of each input tet.
    pub tet_new_of_old: Vec<u32>,
    /// Input id of each new tet.
    pub tet_old_of_new: Vec<u32>,
    /// Input id of each new point.
    pub point_old_of_new: Vec<u32>,
}

impl Reordering {
    /// `self` applied after `first`: the permutations from `first`'s input to `self`'s
    /// output.
    pub fn after(&self, first: &Reordering) -> Reordering {
        let compose = |outer: &[u32], inner: &[u32]| -> Vec<u32> {
            outer.iter().map(|&i| inner[i as usize]).collect()
        };
        let tet_old_of_new = compose(&self.tet_old_of_new, &first.tet_old_of_new);
        let point_old_of_new = compose(&self.point_old_of_new, &first.point_old_of_new);
        Reordering {
            point_new_of_old: inverse(&point_old_of_new),
            tet_new_of_old: inverse(&tet_old_of_new),
            tet_old_of_new,
            point_old_of_new,
        }
    }

    /// Point values given in input order (tuples of `components`) in the reordered mesh's
    /// order: what [`Mesh::add_point_field`] and [`Mesh::replace_field_values`] need on a
    /// reordered mesh (a solver keeps its own numbering and converts each time step). A
    /// length that does not fit is returned unpermuted, so the field call reports it.
    pub fn point_values<R: super::Real>(&self, values: &[R], components: usize) -> Vec<f64> {
        scatter(values, components, &self.point_new_of_old)
    }
    /// Cell values given in input tet order, in the reordered mesh's order (see
    /// [`Reordering::point_values`]).
    pub fn cell_values<R: super::Real>(&self, values: &[R], components: usize) -> Vec<f64> {
        scatter(values, components, &self.tet_new_of_old)
    }
}

/// `out[new] = values[old]` for tuples of `c` values; unpermuted when the length is wrong.
fn scatter<R: super::Real>(values: &[R], c: usize, new_of_old: &[u32]) -> Vec<f64> {
    let mut out: Vec<f64> = values.iter().map(|v| v.to_f64()).collect();
    if c == 0 || new_of_old.len().checked_mul(c) != Some(values.len()) {
        return out;
    }
    for (old, &new) in new_of_old.iter().enumerate() {
        let (o, n) = (old * c, new as usize * c);
        for k in 0..c {
            if let (Some(x), Some(v)) = (out.get_mut(n + k), values.get(o + k)) {
                *x = v.to_f64();
            }
        }
    }
    out
}

impl Mesh {
    /// A copy with points in Morton order and tets ordered by their lowest-ranked vertex, the
    /// adjacency and fields permuted accordingly. The images it renders are the same; it
    /// walks faster on meshes stored in a scattered order. Also returns the permutations
    /// from this mesh's ids (the copy keeps the composition with any earlier reordering, so
    /// [`Mesh::input_cell`] still names the input's ids).
    pub fn reordered(&self) -> (Mesh, Reordering) {
        let (perm, point_old_of_new) = morton_orders(&self.points, &self.tets, self.bounds);
        let (tet_new_of_old, tet_old_of_new) = (&perm.tet_new_of_old, &perm.tet_old_of_new);
        let (points, tets) = permute(&self.points, &self.tets, &perm, &point_old_of_new);
        let remap = |nb: u32| {
            if nb == BOUNDARY {
                BOUNDARY
            } else {
                let r = FaceRef(nb);
                FaceRef::new(tet_new_of_old[r.tet() as usize], r.face()).0
            }
        };
        let neighbors: Vec<[u32; 4]> = tet_old_of_new
            .par_iter()
            .map(|&old| self.adjacency.neighbors[old as usize].map(remap))
            .collect();
        let mut boundary: Vec<FaceRef> = self
            .adjacency
            .boundary
            .iter()
            .map(|b| FaceRef::new(tet_new_of_old[b.tet() as usize], b.face()))
            .collect();
        boundary.sort_unstable();
        let fields = self
            .fields
            .iter()
            .map(|f| {
                let order = match f.association {
                    Association::Point => &point_old_of_new,
                    Association::Cell => tet_old_of_new,
                };
                Field {
                    name: f.name.clone(),
                    association: f.association,
                    components: f.components,
                    values: gather(&f.values, f.components, order),
                    non_finite: f.non_finite,
                }
            })
            .collect();
        let stored = match &self.reordering {
            Some(first) => perm.after(first),
            None => perm.clone(),
        };
        let mesh = Mesh {
            points,
            tets,
            adjacency: super::Adjacency {
                neighbors,
                boundary,
            },
            fields,
            report: self.report.clone(),
            bounds: self.bounds,
            convex: self.convex,
            reordering: Some(std::sync::Arc::new(stored)),
            cell_of_tet: self.cell_of_tet.clone(),
            input: self.input.clone(),
            active_scalars: self.active_scalars.clone(),
            derived: std::sync::Arc::default(),
        };
        (mesh, perm)
    }

    /// [`Mesh::from_raw`] followed by [`Mesh::reordered`], in one go and faster: the input
    /// checks run first (messages name input ids), then points and tets are put in Morton
    /// order and validation, orientation and adjacency run on the ordered arrays, where
    /// they touch memory in order (see docs/performance.md for the times).
    /// Messages and [`MeshReport::first_degenerate`](super::MeshReport) name input ids;
    /// the raw mesh's fields (in input order) are permuted with their points or cells.
    /// Segment cell ids and fields added later are in the new order: convert input-order
    /// values with [`Reordering::point_values`] / [`Reordering::cell_values`].
    pub fn from_raw_reordered(raw: RawMesh) -> Result<(Mesh, Reordering)> {
        let t0 = Instant::now();
        let RawMesh {
            mut points,
            cells,
            point_fields,
            cell_fields,
            skipped,
            active_scalars,
            ..
        } = raw;
        let mut split = super::split::split_cells(cells, &mut points, &skipped)?;
        let tets = std::mem::take(&mut split.tets);
        let points: Vec<DVec3> = points.par_iter().map(|p| DVec3::from_array(*p)).collect();
        Mesh::check_input(&points, &tets)?;
        let check_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let bounds = geometry::bounds(&points);
        let (perm, point_old_of_new) = morton_orders(&points, &tets, bounds);
        let (new_points, new_tets) = permute(&points, &tets, &perm, &point_old_of_new);
        drop((points, tets));
        let reorder_s = t1.elapsed().as_secs_f64();
        let mut mesh = Mesh::build_checked(
            new_points,
            new_tets,
            Instant::now(),
            Some((&perm.tet_old_of_new, &point_old_of_new)),
        )?;
        mesh.report.validate_s += check_s;
        mesh.report.reorder_s = reorder_s;
        split.correct(&mut mesh.report);
        mesh.reordering = Some(std::sync::Arc::new(perm.clone()));
        mesh.cell_of_tet = split.cell_of_tet.take();
        mesh.input = split.input;
        mesh.active_scalars = active_scalars;
        // Fields are checked in input order (messages name input ids), after the mesh, as
        // `from_raw` does.
        mesh.set_input_fields(point_fields, cell_fields)?;
        Ok((mesh, perm))
    }
}

/// Morton orders of points and tets (centroids) inside `bounds`: the permutations and the
/// point order `point_old_of_new`.
fn morton_orders(
    pts: &[DVec3],
    tets: &[[u32; 4]],
    (lo, hi): (DVec3, DVec3),
) -> (Reordering, Vec<u32>) {
    let ext = (hi - lo).max(DVec3::splat(1e-300));
    let inv = DVec3::ONE / ext;
    let mut porder: Vec<(u64, u32)> = pts
        .par_iter()
        .enumerate()
        .map(|(i, p)| (morton(*p, lo, inv), i as u32))
        .collect();
    porder.par_sort_unstable();
    let point_old_of_new: Vec<u32> = porder.into_par_iter().map(|(_, i)| i).collect();
    let point_new_of_old = inverse(&point_old_of_new);
    // Tets in the order of their lowest-ranked vertex (ties in input order): the rank table
    // is small and read in cache, where tet centroids would gather 4 scattered points per
    // tet (10 M shuffled tets: 1.5 s for the centroids' codes alone).
    let mut torder: Vec<u64> = tets
        .par_iter()
        .enumerate()
        .map(|(i, t)| {
            let r = t
                .iter()
                .map(|&v| point_new_of_old[v as usize])
                .min()
                .unwrap_or(0);
            (r as u64) << 32 | i as u64
        })
        .collect();
    torder.par_sort_unstable();
    let tet_old_of_new: Vec<u32> = torder.into_par_iter().map(|k| k as u32).collect();
    let perm = Reordering {
        point_new_of_old,
        tet_new_of_old: inverse(&tet_old_of_new),
        tet_old_of_new,
        point_old_of_new: point_old_of_new.clone(),
    };
    (perm, point_old_of_new)
}

/// The inverse permutation.
fn inverse(old_of_new: &[u32]) -> Vec<u32> {
    let mut new_of_old = vec![0u32; old_of_new.len()];
    for (new, &old) in old_of_new.iter().enumerate() {
        new_of_old[old as usize] = new as u32;
    }
    new_of_old
}

/// Points and tets in the new order, tets renumbered to the new point ids.
fn permute(
    pts: &[DVec3],
    tets: &[[u32; 4]],
    perm: &Reordering,
    point_old_of_new: &[u32],
) -> (Vec<DVec3>, Vec<[u32; 4]>) {
    let points = point_old_of_new
        .par_iter()
        .map(|&old| pts[old as usize])
        .collect();
    let tets = perm
        .tet_old_of_new
        .par_iter()
        .map(|&old| tets[old as usize].map(|v| perm.point_new_of_old[v as usize]))
        .collect();
    (points, tets)
}

/// Tuples of `components` values in the order `old_of_new`.
pub(crate) fn gather(values: &[f64], components: usize, old_of_new: &[u32]) -> Vec<f64> {
    let c = components;
    let mut out = vec![0.0; old_of_new.len() * c];
    out.par_chunks_mut(c.max(1))
        .zip(old_of_new.par_iter())
        .for_each(|(dst, &old)| {
            dst.copy_from_slice(&values[old as usize * c..(old as usize + 1) * c])
        });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_orders_octants() {
        let (lo, inv) = (DVec3::ZERO, DVec3::ONE);
        assert!(
            morton(DVec3::new(0.1, 0.1, 0.1), lo, inv) < morton(DVec3::new(0.9, 0.1, 0.1), lo, inv)
        );
        assert!(
            morton(DVec3::new(0.9, 0.1, 0.1), lo, inv) < morton(DVec3::new(0.1, 0.9, 0.1), lo, inv)
        );
        assert!(
            morton(DVec3::new(0.9, 0.9, 0.1), lo, inv) < morton(DVec3::new(0.1, 0.1, 0.9), lo, inv)
        );
        assert_eq!(spread(0b111), 0b1001001);
    }
}
