//! Face adjacency: face `i` of a tet is the face opposite its vertex `i`.
//!
//! Built by sorting packed face keys (three sorted vertex ids in a `u128`), O(n log n),
//! in parallel with rayon. A face key that occurs once is a boundary face, twice an interior
//! face; three or more is an error (a non-manifold face).

use rayon::prelude::*;

/// Local vertex indices of face `i` (opposite vertex `i`), ordered so that for a positively
/// oriented tet the face's normal by the right-hand rule points out of the tet.
pub const FACE_VERTS: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// Marker for "no neighbour" (a boundary face) in [`Adjacency::neighbors`].
pub const BOUNDARY: u32 = u32::MAX;

/// A reference to face `face` (0..4) of tet `tet`, packed as `tet << 2 | face`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FaceRef(pub u32);

impl FaceRef {
    /// Pack a tet id (< 2^30) and a local face index.
    #[inline]
    pub fn new(tet: u32, face: usize) -> Self {
        FaceRef(tet << 2 | face as u32)
    }
    /// The tet id.
    #[inline]
    pub fn tet(self) -> u32 {
        self.0 >> 2
    }
    /// The local face index 0..4.
    #[inline]
    pub fn face(self) -> usize {
        (self.0 & 3) as usize
    }
}

/// Face adjacency of a tet mesh.
#[derive(Debug, Clone, Default)]
pub struct Adjacency {
    /// `neighbors[t][i]` is the packed [`FaceRef`] (neighbour tet and the index of the shared
    /// face *in the neighbour*) across face `i` of tet `t`, or [`BOUNDARY`].
    pub neighbors: Vec<[u32; 4]>,
    /// Every boundary face, sorted.
    pub boundary: Vec<FaceRef>,
}

/// Faces found shared by three or more tets.
#[derive(Debug, Clone)]
pub struct NonManifold {
    /// Number of such faces.
    pub faces: usize,
    /// The tets around the first one (up to 8).
    pub first_tets: Vec<u32>,
    /// The first face's sorted vertex ids.
    pub first_face: [u32; 3],
}

/// The sorted vertex ids of face `f` of `tet`.
#[inline]
pub fn face_key(tet: &[u32; 4], f: usize) -> [u32; 3] {
    let v = FACE_VERTS[f];
    let mut k = [tet[v[0]], tet[v[1]], tet[v[2]]];
    k.sort_unstable();
    k
}

#[inline]
fn pack(k: [u32; 3]) -> u128 {
    (k[0] as u128) << 64 | (k[1] as u128) << 32 | k[2] as u128
}

/// Build the face adjacency of `tets` (vertex ids must be valid and distinct in each tet).
pub fn build_adjacency(tets: &[[u32; 4]]) -> Result<Adjacency, NonManifold> {
    let mut keys: Vec<(u128, u32)> = tets
        .par_iter()
        .enumerate()
        .flat_map_iter(|(t, tet)| {
            (0..4).map(move |f| (pack(face_key(tet, f)), FaceRef::new(t as u32, f).0))
        })
        .collect();
    keys.par_sort_unstable();
    let mut neighbors = vec![[BOUNDARY; 4]; tets.len()];
    let mut boundary = Vec::new();
    let mut bad = 0usize;
    let mut first_bad: Option<(usize, usize)> = None;
    let mut i = 0;
    while i < keys.len() {
        let mut j = i + 1;
        while j < keys.len() && keys[j].0 == keys[i].0 {
            j += 1;
        }
        match j - i {
            1 => boundary.push(FaceRef(keys[i].1)),
            2 => {
                let (a, b) = (FaceRef(keys[i].1), FaceRef(keys[i + 1].1));
                neighbors[a.tet() as usize][a.face()] = b.0;
                neighbors[b.tet() as usize][b.face()] = a.0;
            }
            _ => {
                bad += 1;
                if first_bad.is_none() {
                    first_bad = Some((i, j));
                }
            }
        }
        i = j;
    }
    if let Some((i, j)) = first_bad {
        let k = keys[i].0;
        return Err(NonManifold {
            faces: bad,
            first_tets: keys[i..j]
                .iter()
                .take(8)
                .map(|x| FaceRef(x.1).tet())
                .collect(),
            first_face: [(k >> 64) as u32, (k >> 32) as u32, k as u32],
        });
    }
    boundary.sort_unstable();
    Ok(Adjacency {
        neighbors,
        boundary,
    })
}

/// Number of connected components (tets connected through shared faces).
pub fn count_components(neighbors: &[[u32; 4]]) -> usize {
    let n = neighbors.len();
    let mut seen = vec![false; n];
    let mut stack = Vec::new();
    let mut comps = 0;
    for start in 0..n {
        if seen[start] {
            continue;
        }
        comps += 1;
        seen[start] = true;
        stack.push(start);
        while let Some(t) = stack.pop() {
            for &nb in &neighbors[t] {
                if nb != BOUNDARY {
                    let u = FaceRef(nb).tet() as usize;
                    if !seen[u] {
                        seen[u] = true;
                        stack.push(u);
                    }
                }
            }
        }
    }
    comps
}
