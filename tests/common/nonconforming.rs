//! Non-conforming meshes: neighbouring cells whose shared faces are triangulated
//! differently on each side, so that those faces are boundary faces of the mesh lying
//! against each other. Each generator states how many such faces it makes.

use std::collections::HashMap;

use glam::DVec3;

use super::{kuhn_grid, orient, Rng};

/// A generated mesh and its number of unmatched interior faces (the faces on both sides).
pub struct NonConforming {
    pub pts: Vec<[f64; 3]>,
    pub tets: Vec<[u32; 4]>,
    /// Boundary faces that lie against a boundary face of the other side.
    pub unmatched: usize,
}

/// Merge points at exactly the same position (the lowest id is kept).
pub fn weld_exact(pts: &[[f64; 3]], tets: &[[u32; 4]]) -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let mut ids: HashMap<[u64; 3], u32> = HashMap::new();
    let mut out = Vec::new();
    let map: Vec<u32> = pts
        .iter()
        .map(|p| {
            *ids.entry(p.map(f64::to_bits)).or_insert_with(|| {
                out.push(*p);
                (out.len() - 1) as u32
            })
        })
        .collect();
    let t = tets.iter().map(|t| t.map(|v| map[v as usize])).collect();
    (out, t)
}

/// Two parts side by side, their points welded where they coincide.
fn join(
    a: (Vec<[f64; 3]>, Vec<[u32; 4]>),
    b: (Vec<[f64; 3]>, Vec<[u32; 4]>),
) -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let (mut pts, mut tets) = a;
    let off = pts.len() as u32;
    pts.extend(&b.0);
    tets.extend(b.1.iter().map(|t| orient(&pts, t.map(|v| v + off))));
    weld_exact(&pts, &tets)
}

/// Case (a): the box [0, 2] × [0, 1]² as two blocks of `n³` Kuhn cubes meeting at x = 1;
/// the right block is the left one mirrored in x and y, so every square of the shared face
/// is split along the other diagonal on each side: `4 n²` unmatched faces.
pub fn two_blocks_crossed_diagonals(n: usize) -> NonConforming {
    let h = 1.0 / n as f64;
    let a = kuhn_grid((n, n, n), h, DVec3::ZERO, |_, _, _| true);
    let mut b = kuhn_grid((n, n, n), h, DVec3::ZERO, |_, _, _| true);
    for p in b.0.iter_mut() {
        *p = [2.0 - p[0], 1.0 - p[1], p[2]];
    }
    let (pts, tets) = join(a, b);
    NonConforming {
        pts,
        tets,
        unmatched: 4 * n * n,
    }
}

/// Case (b): a T-junction: the unit cube as 6 Kuhn tets against the block [1, 2] × [0, 1]²
/// of 2³ Kuhn cubes (mirrored in x): each of the 2 big triangles on x = 1 lies against 4
/// small ones: 10 unmatched faces.
pub fn t_junction() -> NonConforming {
    let a = kuhn_grid((1, 1, 1), 1.0, DVec3::ZERO, |_, _, _| true);
    let mut b = kuhn_grid((2, 2, 2), 0.5, DVec3::ZERO, |_, _, _| true);
    for p in b.0.iter_mut() {
        p[0] = 2.0 - p[0];
    }
    let (pts, tets) = join(a, b);
    NonConforming {
        pts,
        tets,
        unmatched: 10,
    }
}

/// [`relayered_grid`] without jitter in y and z, its interior points on the planes
/// x = 1/n, 2/n moved in x by up to `bend` of the spacing: the unmatched faces there are
/// bent apart (the two sides overlap or leave a gap), still `8 n²` of them.
pub fn relayered_grid_bent(n: usize, bend: f64, seed: u64) -> NonConforming {
    let mut m = relayered_grid(n, 0.0, seed);
    let h = 1.0 / n as f64;
    let mut r = Rng(seed);
    for p in m.pts.iter_mut() {
        let inner = (1..3).all(|a| p[a] > 1e-12 && p[a] < 1.0 - 1e-12);
        if inner && (1..3).any(|k| (p[0] - k as f64 * h).abs() < 1e-12) {
            p[0] += (r.f64() * 2.0 - 1.0) * bend * h;
        }
    }
    for t in m.tets.iter_mut() {
        *t = orient(&m.pts, *t);
    }
    m
}

/// Case (c): a grid of `n³` cubes on [0, 1]³ whose layer `1/n ≤ x ≤ 2/n` is split around
/// the other diagonal (mirrored in y within each cube), with the interior points jittered
/// in y and z by up to `jit` of the spacing (x kept, so the faces on the planes x = 1/n,
/// 2/n stay exactly planar): `8 n²` unmatched faces (2 per square, both sides, 2 planes).
pub fn relayered_grid(n: usize, jit: f64, seed: u64) -> NonConforming {
    assert!(n >= 3);
    let h = 1.0 / n as f64;
    let vid = |i: usize, j: usize, k: usize| (i + (n + 1) * (j + (n + 1) * k)) as u32;
    let mut pts = Vec::new();
    let mut r = Rng(seed);
    for k in 0..=n {
        for j in 0..=n {
            for i in 0..=n {
                let mut p = [i as f64 * h, j as f64 * h, k as f64 * h];
                for (a, idx) in [(1, j), (2, k)] {
                    let d = (r.f64() * 2.0 - 1.0) * jit * h;
                    if idx > 0 && idx < n {
                        p[a] += d;
                    }
                }
                pts.push(p);
            }
        }
    }
    let perms = super::KUHN_PERMS;
    let mut tets = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let flip = i == 1;
                for p in perms {
                    let mut c = [0usize; 3];
                    let corner = |c: [usize; 3]| {
                        let cy = if flip { 1 - c[1] } else { c[1] };
                        vid(i + c[0], j + cy, k + c[2])
                    };
                    let mut ids = [corner(c); 4];
                    for (step, &axis) in p.iter().enumerate() {
                        c[axis] = 1;
                        ids[step + 1] = corner(c);
                    }
                    tets.push(orient(&pts, ids));
                }
            }
        }
    }
    NonConforming {
        pts,
        tets,
        unmatched: 8 * n * n,
    }
}
