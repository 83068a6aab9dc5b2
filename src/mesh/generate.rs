//! Synthetic meshes that need no files or Python: jittered structured tet grids of any size
//! with analytic fields, optionally stored in shuffled order (solver output is not ordered
//! for us). Used by `tetcast generate`, the benchmarks and tests.

use super::raw::{RawField, RawMesh};

/// Parameters of [`jittered_grid`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    /// Cubes along x, y, z; each cube is split into 6 tets (Kuhn), so `6·nx·ny·nz` tets.
    pub cells: [usize; 3],
    /// Lower corner of the box (world units).
    pub origin: [f64; 3],
    /// Box size (world units).
    pub size: [f64; 3],
    /// Interior vertices move by up to this fraction of the cell size per axis. Below 1/6
    /// every tet stays positive: the signed volume is affine in each coordinate, so its
    /// minimum over the jitter box is at a corner, and there it is `(1 − 6·jitter)` times the
    /// unjittered volume (checked over all 4096 corners of each of the 6 Kuhn tets). Above,
    /// some tets can invert and the grid fold (0.25 folds 15 tets of a million).
    pub jitter: f64,
    /// Shuffle the storage order of vertices and tets, and rotate vertex order in tets.
    pub shuffle: bool,
    /// Seed of the deterministic generator.
    pub seed: u64,
}

impl GridSpec {
    /// A cube grid on [-1, 1]³ with about `tets` tets.
    pub fn with_tets(tets: usize) -> GridSpec {
        let n = ((tets as f64 / 6.0).cbrt().round() as usize).max(1);
        GridSpec {
            cells: [n; 3],
            origin: [-1.0; 3],
            size: [2.0; 3],
            jitter: 0.15,
            shuffle: true,
            seed: 1,
        }
    }
}

/// SplitMix64: small, deterministic, good enough for jitter and shuffles.
#[derive(Debug, Clone)]
pub struct SplitMix(pub u64);

impl SplitMix {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Fisher–Yates shuffle.
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            v.swap(i, (self.next_u64() % (i as u64 + 1)) as usize);
        }
    }
}

/// The analytic field of the test meshes and the VTK peer: a sum of four Gaussians,
/// `f(x) = Σ w_i exp(−|x − c_i|² / (2 s_i²))`, range about [0, 1.1] on the unit ball.
pub fn gaussians(p: [f64; 3]) -> f64 {
    const G: [([f64; 3], f64, f64); 4] = [
        ([0.8, 0.0, 0.0], 1.0, 0.3),
        ([0.0, 0.8, 0.1], 0.8, 0.25),
        ([-0.6, -0.5, -0.1], 0.9, 0.35),
        ([0.0, 0.0, 0.0], 0.5, 0.5),
    ];
    G.iter()
        .map(|(c, w, s)| {
            let d2 = (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2);
            w * (-d2 / (2.0 * s * s)).exp()
        })
        .sum()
}

/// Most tets [`jittered_grid`] makes (the mesh's limit, 2³⁰ − 1).
pub const MAX_GENERATED_TETS: u128 = (1 << 30) - 1;

/// The axis orders of the six Kuhn (Freudenthal) tets of a cube: tet `p` walks from the
/// corner at the cube's origin to the opposite one along axes `p[0]`, `p[1]`, `p[2]`.
pub const KUHN_PERMUTATIONS: [[usize; 3]; 6] = [
    [0, 1, 2],
    [0, 2, 1],
    [1, 0, 2],
    [1, 2, 0],
    [2, 0, 1],
    [2, 1, 0],
];

/// A jittered structured tet grid with point fields `f` ([`gaussians`]) and
/// `lin = x + 2y + 3z`, and cell field `cellid_mod7`. Errors (before allocating) when the
/// grid would have more than [`MAX_GENERATED_TETS`] tets or not fit the memory budget.
pub fn jittered_grid(spec: &GridSpec) -> crate::Result<RawMesh> {
    let [nx, ny, nz] = spec.cells.map(|n| n.max(1));
    let cubes = nx as u128 * ny as u128 * nz as u128;
    let npts = (nx as u128 + 1) * (ny as u128 + 1) * (nz as u128 + 1);
    if 6 * cubes > MAX_GENERATED_TETS {
        return Err(crate::Error::TooLarge(format!(
            "a grid of {nx}x{ny}x{nz} cubes has {} tets; at most {MAX_GENERATED_TETS} are supported",
            6 * cubes
        )));
    }
    // Points (position, 2 fields, permutation), tets (ids, cell field), with the copies a
    // shuffle makes.
    crate::base::budget::check(
        || format!("a generated grid of {} tets", 6 * cubes),
        npts * 72 + 6 * cubes * 40,
    )?;
    let h = [
        spec.size[0] / nx as f64,
        spec.size[1] / ny as f64,
        spec.size[2] / nz as f64,
    ];
    let mut rng = SplitMix(spec.seed);
    let vid = |i: usize, j: usize, k: usize| i + (nx + 1) * (j + (ny + 1) * k);
    let mut points = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                let idx = [i, j, k];
                let n = [nx, ny, nz];
                let mut p = [0.0; 3];
                for a in 0..3 {
                    let jit = if idx[a] > 0 && idx[a] < n[a] {
                        (rng.f64() * 2.0 - 1.0) * spec.jitter * h[a]
                    } else {
                        0.0
                    };
                    p[a] = spec.origin[a] + idx[a] as f64 * h[a] + jit;
                }
                points.push(p);
            }
        }
    }
    let perms = KUHN_PERMUTATIONS;
    let mut tets = Vec::with_capacity(6 * nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                for (pi, p) in perms.iter().enumerate() {
                    let mut c = [0usize; 3];
                    let mut t = [vid(i, j, k) as u32; 4];
                    for (s, &axis) in p.iter().enumerate() {
                        c[axis] = 1;
                        t[s + 1] = vid(i + c[0], j + c[1], k + c[2]) as u32;
                    }
                    // Odd permutations of the axes give negatively oriented tets.
                    if matches!(pi, 1 | 2 | 5) {
                        t.swap(2, 3);
                    }
                    tets.push(t);
                }
            }
        }
    }
    if spec.shuffle {
        let mut perm: Vec<u32> = (0..points.len() as u32).collect();
        rng.shuffle(&mut perm);
        let mut new_points = vec![[0.0; 3]; points.len()];
        for (old, &new) in perm.iter().enumerate() {
            new_points[new as usize] = points[old];
        }
        points = new_points;
        for t in tets.iter_mut() {
            *t = t.map(|v| perm[v as usize]);
            // Even rotation of the vertex order keeps the orientation.
            let r = (rng.next_u64() % 3) as usize;
            let (a, b, c) = (t[1], t[2], t[3]);
            *t = match r {
                0 => [t[0], a, b, c],
                1 => [t[0], b, c, a],
                _ => [t[0], c, a, b],
            };
        }
        rng.shuffle(&mut tets);
    }
    let f: Vec<f64> = points.iter().map(|p| gaussians(*p)).collect();
    let lin: Vec<f64> = points
        .iter()
        .map(|p| p[0] + 2.0 * p[1] + 3.0 * p[2])
        .collect();
    let cid: Vec<f64> = (0..tets.len()).map(|i| (i % 7) as f64).collect();
    Ok(RawMesh {
        points,
        cells: tets.into(),
        point_fields: vec![
            RawField {
                name: "f".into(),
                components: 1,
                values: f,
            },
            RawField {
                name: "lin".into(),
                components: 1,
                values: lin,
            },
        ],
        cell_fields: vec![RawField {
            name: "cellid_mod7".into(),
            components: 1,
            values: cid,
        }],
        ..Default::default()
    })
}
