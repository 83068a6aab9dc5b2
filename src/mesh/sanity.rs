//! `Mesh::sanity_check`: every topological invariant, checked from scratch.

use std::collections::HashMap;

use super::{face_vertices, geometry, topology::face_key, FaceRef, Mesh, BOUNDARY};

pub(super) fn check(m: &Mesh) -> Result<(), String> {
    let tets = m.tets();
    let adj = m.adjacency();
    if adj.neighbors.len() != tets.len() {
        return Err(format!(
            "{} neighbour records for {} tets",
            adj.neighbors.len(),
            tets.len()
        ));
    }
    let mut n_boundary = 0usize;
    for (t, nbs) in adj.neighbors.iter().enumerate() {
        for (f, &nb) in nbs.iter().enumerate() {
            if nb == BOUNDARY {
                n_boundary += 1;
                if adj
                    .boundary
                    .binary_search(&FaceRef::new(t as u32, f))
                    .is_err()
                {
                    return Err(format!(
                        "face {f} of tet {t} has no neighbour but is not in the boundary list"
                    ));
                }
                continue;
            }
            let (u, g) = (FaceRef(nb).tet() as usize, FaceRef(nb).face());
            if u >= tets.len() {
                return Err(format!("tet {t} face {f}: neighbour {u} out of range"));
            }
            if adj.neighbors[u][g] != FaceRef::new(t as u32, f).0 {
                return Err(format!(
                    "link tet {t} face {f} -> tet {u} face {g} is not symmetric"
                ));
            }
            if face_key(&tets[t], f) != face_key(&tets[u], g) {
                return Err(format!(
                    "tet {t} face {f} and tet {u} face {g} do not have the same vertices"
                ));
            }
            let a = face_vertices(&tets[t], f);
            let b = face_vertices(&tets[u], g);
            let reversed = [b[0], b[2], b[1]];
            if !(a == reversed
                || a == [reversed[1], reversed[2], reversed[0]]
                || a == [reversed[2], reversed[0], reversed[1]])
            {
                // Allowed only where the report counted it (folded input).
                if m.report().inconsistent_faces == 0 {
                    return Err(format!(
                        "tets {t} and {u} induce the same orientation on their shared face"
                    ));
                }
            }
        }
    }
    if n_boundary != adj.boundary.len() {
        return Err(format!(
            "{} faces without neighbour but {} in the boundary list",
            n_boundary,
            adj.boundary.len()
        ));
    }
    // Closed boundary: every edge of the boundary surface is used by an even number of
    // boundary faces, with as many in each direction.
    let mut edges: HashMap<(u32, u32), i64> = HashMap::new();
    for b in &adj.boundary {
        let v = face_vertices(&tets[b.tet() as usize], b.face());
        for k in 0..3 {
            let (a, c) = (v[k], v[(k + 1) % 3]);
            let e = edges.entry((a.min(c), a.max(c))).or_insert(0);
            *e += if a < c { 1 } else { -1 };
        }
    }
    if let Some((e, c)) = edges.iter().find(|(_, c)| **c != 0) {
        return Err(format!(
            "boundary surface is not closed at edge {:?} (net use {c})",
            e
        ));
    }
    for (t, tet) in tets.iter().enumerate() {
        if geometry::orientation(tet.map(|v| m.points()[v as usize])) < 0 {
            return Err(format!("tet {t} is negatively oriented"));
        }
    }
    Ok(())
}
