//! Face adjacency: face `i` of a tet is the face opposite its vertex `i`.
//!
//! Built in O(n) ([`build_adjacency`]): a counting sort of the faces by their smallest vertex
//! id, then a small sort inside each bucket, buckets in parallel with rayon. A face that
//! occurs once is a boundary face, twice an interior face; three or more is an error (a
//! non-manifold face).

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
    /// Every such face (sorted vertex ids) with all the tets around it (ascending), in
    /// ascending order of the face; `first_*` is its first entry.
    pub all: Vec<([u32; 3], Vec<u32>)>,
}

/// The sorted vertex ids of face `f` of `tet`.
#[inline]
pub fn face_key(tet: &[u32; 4], f: usize) -> [u32; 3] {
    let v = FACE_VERTS[f];
    let mut k = [tet[v[0]], tet[v[1]], tet[v[2]]];
    k.sort_unstable();
    k
}

/// What one chunk of buckets found: paired faces, boundary faces, and non-manifold faces
/// (sorted vertex ids, the tets around them).
struct BucketResult {
    pairs: Vec<(u32, u32)>,
    boundary: Vec<FaceRef>,
    bad: Vec<([u32; 3], Vec<u32>)>,
}

/// Build the face adjacency of `tets` (vertex ids must be valid and distinct in each tet).
///
/// O(n): a counting sort of the 4n faces by their smallest vertex id, then, inside each bucket
/// (the few faces around one vertex), a small sort by the two other ids to pair faces up.
/// Buckets are processed in parallel.
pub fn build_adjacency(tets: &[[u32; 4]]) -> Result<Adjacency, NonManifold> {
    let nv = tets
        .iter()
        .flat_map(|t| t.iter())
        .copied()
        .max()
        .map_or(0, |m| m as usize + 1);
    // Counting sort of faces by smallest vertex.
    let mut start = vec![0u32; nv + 1];
    for t in tets {
        for f in 0..4 {
            let k = face_key(t, f);
            start[k[0] as usize + 1] += 1;
        }
    }
    for i in 0..nv {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut faces = vec![0u32; tets.len() * 4];
    for (ti, t) in tets.iter().enumerate() {
        for f in 0..4 {
            let k = face_key(t, f);
            let slot = &mut fill[k[0] as usize];
            faces[*slot as usize] = FaceRef::new(ti as u32, f).0;
            *slot += 1;
        }
    }
    // Pair faces within each bucket; buckets in parallel chunks.
    let chunk = (nv / (rayon::current_num_threads() * 8)).max(1024);
    let bucket_ranges: Vec<(usize, usize)> = (0..nv)
        .step_by(chunk)
        .map(|b| (b, (b + chunk).min(nv)))
        .collect();
    let results: Vec<BucketResult> = bucket_ranges
        .par_iter()
        .map(|&(b0, b1)| {
            let mut pairs = Vec::new();
            let mut boundary = Vec::new();
            let mut bad = Vec::new();
            let mut local: Vec<(u64, u32)> = Vec::new();
            for b in b0..b1 {
                let (lo, hi) = (start[b] as usize, start[b + 1] as usize);
                local.clear();
                for &fr in &faces[lo..hi] {
                    let r = FaceRef(fr);
                    let k = face_key(&tets[r.tet() as usize], r.face());
                    local.push(((k[1] as u64) << 32 | k[2] as u64, fr));
                }
                local.sort_unstable();
                let mut i = 0;
                while i < local.len() {
                    let mut j = i + 1;
                    while j < local.len() && local[j].0 == local[i].0 {
                        j += 1;
                    }
                    match j - i {
                        1 => boundary.push(FaceRef(local[i].1)),
                        2 => pairs.push((local[i].1, local[i + 1].1)),
                        _ => {
                            let key = [b as u32, (local[i].0 >> 32) as u32, local[i].0 as u32];
                            let around = local[i..j].iter().map(|x| FaceRef(x.1).tet()).collect();
                            bad.push((key, around));
                        }
                    }
                    i = j;
                }
            }
            BucketResult {
                pairs,
                boundary,
                bad,
            }
        })
        .collect();
    let all: Vec<([u32; 3], Vec<u32>)> =
        results.iter().flat_map(|r| r.bad.iter().cloned()).collect();
    if let Some((first_face, mut first_tets)) = all.first().cloned() {
        first_tets.truncate(8);
        return Err(NonManifold {
            faces: all.len(),
            first_tets,
            first_face,
            all,
        });
    }
    let mut neighbors = vec![[BOUNDARY; 4]; tets.len()];
    let mut boundary = Vec::new();
    for r in results {
        for (a, b) in r.pairs {
            let (a, b) = (FaceRef(a), FaceRef(b));
            neighbors[a.tet() as usize][a.face()] = b.0;
            neighbors[b.tet() as usize][b.face()] = a.0;
        }
        boundary.extend(r.boundary);
    }
    boundary.sort_unstable();
    Ok(Adjacency {
        neighbors,
        boundary,
    })
}

/// Number of connected components (tets connected through shared faces).
pub fn count_components(neighbors: &[[u32; 4]]) -> usize {
    component_labels(neighbors).count as usize
}

/// Each tet's connected component (tets connected through shared faces).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ComponentLabels {
    /// The component of each tet, numbered from 0 in order of their smallest tet id.
    pub labels: Vec<u32>,
    /// Number of components.
    pub count: u32,
}

/// Label the connected components of a face adjacency (depth-first, O(tets)).
pub fn component_labels(neighbors: &[[u32; 4]]) -> ComponentLabels {
    let n = neighbors.len();
    let mut labels = vec![u32::MAX; n];
    let mut stack = Vec::new();
    let mut count = 0u32;
    for start in 0..n {
        if labels[start] != u32::MAX {
            continue;
        }
        labels[start] = count;
        stack.push(start);
        while let Some(t) = stack.pop() {
            for &nb in &neighbors[t] {
                if nb != BOUNDARY {
                    let u = FaceRef(nb).tet() as usize;
                    if labels[u] == u32::MAX {
                        labels[u] = count;
                        stack.push(u);
                    }
                }
            }
        }
        count += 1;
    }
    ComponentLabels { labels, count }
}
