//! Space-filling-curve reordering: a copy of the mesh with points and tets sorted along a
//! Morton (Z-order) curve, so that tets close in space are close in memory and a walk touches
//! few cache lines. Vertex order inside each tet is kept, so the face adjacency is remapped,
//! not rebuilt. Fields are permuted with their points or cells.

use glam::DVec3;
use rayon::prelude::*;

use super::field::Association;
use super::topology::{FaceRef, BOUNDARY};
use super::Mesh;
use crate::traverse::bvh::BoundaryBvh;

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
}

impl Mesh {
    /// A copy with points and tets in Morton order of their positions (tet centroids), the
    /// adjacency and fields permuted accordingly, and the boundary BVH rebuilt. The images it
    /// renders are the same; it walks faster on meshes stored in a scattered order. Also
    /// returns the permutations (to map segment cell ids back to input tet ids).
    pub fn reordered(&self) -> (Mesh, Reordering) {
        let (lo, hi) = self.bounds;
        let ext = (hi - lo).max(DVec3::splat(1e-300));
        let inv = DVec3::ONE / ext;
        let pts = &self.points;
        let mut porder: Vec<(u64, u32)> = pts
            .par_iter()
            .enumerate()
            .map(|(i, p)| (morton(*p, lo, inv), i as u32))
            .collect();
        porder.par_sort_unstable();
        let mut point_new_of_old = vec![0u32; pts.len()];
        for (new, &(_, old)) in porder.iter().enumerate() {
            point_new_of_old[old as usize] = new as u32;
        }
        let mut torder: Vec<(u64, u32)> = self
            .tets
            .par_iter()
            .enumerate()
            .map(|(i, t)| {
                let c = t.iter().map(|&v| pts[v as usize]).sum::<DVec3>() * 0.25;
                (morton(c, lo, inv), i as u32)
            })
            .collect();
        torder.par_sort_unstable();
        let tet_old_of_new: Vec<u32> = torder.iter().map(|&(_, i)| i).collect();
        let mut tet_new_of_old = vec![0u32; self.tets.len()];
        for (new, &old) in tet_old_of_new.iter().enumerate() {
            tet_new_of_old[old as usize] = new as u32;
        }
        let points: Vec<DVec3> = porder.iter().map(|&(_, old)| pts[old as usize]).collect();
        let tets: Vec<[u32; 4]> = tet_old_of_new
            .iter()
            .map(|&old| self.tets[old as usize].map(|v| point_new_of_old[v as usize]))
            .collect();
        let remap = |nb: u32| {
            if nb == BOUNDARY {
                BOUNDARY
            } else {
                let r = FaceRef(nb);
                FaceRef::new(tet_new_of_old[r.tet() as usize], r.face()).0
            }
        };
        let neighbors: Vec<[u32; 4]> = tet_old_of_new
            .iter()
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
                let mut g = f.clone();
                let c = f.components;
                match f.association {
                    Association::Point => {
                        for (new, &(_, old)) in porder.iter().enumerate() {
                            g.values[new * c..(new + 1) * c].copy_from_slice(
                                &f.values[old as usize * c..(old as usize + 1) * c],
                            );
                        }
                    }
                    Association::Cell => {
                        for (new, &old) in tet_old_of_new.iter().enumerate() {
                            g.values[new * c..(new + 1) * c].copy_from_slice(
                                &f.values[old as usize * c..(old as usize + 1) * c],
                            );
                        }
                    }
                }
                g
            })
            .collect();
        let bvh = BoundaryBvh::build(&points, &tets, &boundary);
        let mesh = Mesh {
            points,
            tets,
            adjacency: super::Adjacency {
                neighbors,
                boundary,
            },
            fields,
            bvh,
            report: self.report.clone(),
            bounds: self.bounds,
            convex: self.convex,
        };
        (
            mesh,
            Reordering {
                point_new_of_old,
                tet_new_of_old,
                tet_old_of_new,
            },
        )
    }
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
