//! `mesh::quality`: the report on raw meshes (including ones `render` rejects), and welding.

use crate::common;

use common::*;
use glam::DVec3;
use tetcast::io::{RawField, RawMesh};
use tetcast::mesh::quality::{analyze, weld};
use tetcast::Mesh;

fn raw(pts: Vec<[f64; 3]>, tets: Vec<[u32; 4]>) -> RawMesh {
    let f = pts.iter().map(|p| p[0] + p[1]).collect();
    RawMesh {
        points: pts,
        cells: tets.into(),
        point_fields: vec![RawField {
            name: "f".into(),
            components: 1,
            values: f,
        }],
        cell_fields: vec![],
        ..Default::default()
    }
}

#[test]
fn cracked_grid_is_reported_and_welded() {
    let (pts, tets) = kuhn_grid((2, 2, 2), 0.5, DVec3::ZERO, |_, _, _| true);
    // Duplicate the 9 vertices on x = 0.5 for the tets on the right.
    let mut p2 = pts.clone();
    let mut map = std::collections::HashMap::new();
    let t2: Vec<[u32; 4]> = tets
        .iter()
        .map(|t| {
            let right = t.iter().map(|&v| pts[v as usize][0]).sum::<f64>() > 2.0;
            t.map(|v| {
                if right && pts[v as usize][0] == 0.5 {
                    *map.entry(v).or_insert_with(|| {
                        p2.push(pts[v as usize]);
                        (p2.len() - 1) as u32
                    })
                } else {
                    v
                }
            })
        })
        .collect();
    let mut r = raw(p2, t2);
    let q = analyze(&r);
    assert_eq!(q.duplicate_points, 9);
    assert_eq!(q.boundary_components, 2);
    assert_eq!(q.open_edges, 0);
    assert_eq!(Mesh::from_raw(r.clone()).unwrap().num_components(), 2);
    let w = weld(&mut r, 1e-9).unwrap();
    assert_eq!((w.merged, w.dropped_tets), (9, 0));
    let m = Mesh::from_raw(r.clone()).unwrap();
    assert_eq!(m.num_components(), 1);
    m.sanity_check().unwrap();
    let q = analyze(&r);
    assert_eq!((q.duplicate_points, q.boundary_components), (0, 1));
    // The 9 welded copies are now unused.
    assert_eq!(q.unused_points, 9, "{q:?}");
}

#[test]
fn what_render_rejects_is_reported() {
    let pts = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [0.2, 0.2, 2.0],
        [f64::NAN, 0.0, 0.0],
    ];
    let r = raw(
        pts,
        vec![
            [0, 1, 2, 3],
            [0, 2, 1, 4],
            [1, 0, 2, 5],
            [0, 1, 2, 9],
            [0, 0, 1, 2],
        ],
    );
    let q = analyze(&r);
    assert_eq!(q.non_manifold_faces.0, 1);
    assert_eq!(q.non_manifold_faces.1, Some([0, 1, 2]));
    assert_eq!(q.bad_indices, (1, Some(3)));
    assert_eq!(q.repeated_ids, (1, Some(4)));
    assert_eq!(q.non_finite_points, (1, Some(6)));
    assert_eq!(q.inverted, 1, "tet 2 is given negatively oriented");
    // Three tets on one face: the boundary surface without that face is not closed.
    assert!(q.open_edges > 0);
    assert!(Mesh::from_raw(r).is_err());
}

#[test]
fn radius_ratio_histogram() {
    // A regular tet has ratio 1; a flat one 0.
    let s = 1.0 / 2f64.sqrt();
    let r = raw(
        vec![
            [1.0, 0.0, -s],
            [-1.0, 0.0, -s],
            [0.0, 1.0, s],
            [0.0, -1.0, s],
            [5.0, 0.0, 0.0],
            [6.0, 0.0, 0.0],
            [5.0, 1.0, 0.0],
            [5.3, 0.3, 1e-4],
        ],
        vec![[0, 1, 2, 3], [4, 5, 6, 7]],
    );
    let q = analyze(&r);
    assert_eq!(q.ratio_histogram.iter().sum::<usize>(), 2);
    assert_eq!(q.ratio_histogram[6], 1, "{:?}", q.ratio_histogram);
    // A cap of height 1e-4 over a unit triangle: r_in ~ 1e-4, r_circ ~ 1e4, ratio ~ 1e-8.
    assert_eq!(q.ratio_histogram[0], 1, "{:?}", q.ratio_histogram);
    assert!(
        q.min_ratio.0 < 1e-6 && q.min_ratio.0 > 0.0 && q.min_ratio.1 == 1,
        "{:?}",
        q.min_ratio
    );
    // Collinear-ish: exactly flat.
    let f = raw(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ],
        vec![[0, 1, 2, 3]],
    );
    let q = analyze(&f);
    assert_eq!(
        (q.zero_volume, q.ratio_histogram[0], q.min_ratio.0),
        (1, 1, 0.0)
    );
}

/// The non-conforming faces found on `pts`/`tets`: the report's count, checked against the
/// list.
fn nonconforming(pts: &[[f64; 3]], tets: &[[u32; 4]]) -> usize {
    let m = Mesh::from_arrays(pts, tets).unwrap();
    let n = m.report().nonconforming_faces;
    assert_eq!(m.nonconforming_faces().len(), n);
    if n > 0 {
        assert!(
            !m.is_convex(),
            "a mesh with non-conforming faces is not convex"
        );
        assert_eq!(m.report().notes().len(), 1);
    } else {
        assert!(m.report().notes().is_empty());
    }
    n
}

#[test]
fn non_conforming_faces_are_counted_exactly() {
    use common::nonconforming::*;
    for m in [
        two_blocks_crossed_diagonals(1),
        two_blocks_crossed_diagonals(3),
        t_junction(),
        relayered_grid(4, 0.2, 11),
        relayered_grid(5, 0.0, 3),
    ] {
        assert_eq!(nonconforming(&m.pts, &m.tets), m.unmatched);
    }
    assert_eq!(two_blocks_crossed_diagonals(1).unmatched, 4);
    // Slightly bent unmatched faces (within the plane tolerance) still count.
    let bent = relayered_grid_bent(4, 0.003, 5);
    assert_eq!(nonconforming(&bent.pts, &bent.tets), bent.unmatched);
}

#[test]
fn conforming_meshes_have_no_non_conforming_faces() {
    let (pts, tets) = kuhn_grid((4, 3, 2), 0.5, DVec3::ZERO, |_, _, _| true);
    assert_eq!(nonconforming(&pts, &tets), 0);
    let (mut pts, tets) = kuhn_grid((5, 4, 3), 0.25, DVec3::ZERO, |_, _, _| true);
    jitter(
        &mut pts,
        DVec3::ZERO,
        DVec3::new(1.25, 1.0, 0.75),
        0.25,
        0.3,
        7,
    );
    assert_eq!(nonconforming(&pts, &tets), 0);
    let h = holed_grid();
    assert_eq!(nonconforming(&h.pts, &h.tets), 0);
    // Faces meeting at an edge or across a gap wider than the tolerance do not count.
    let (pts, tets) = kuhn_grid((5, 2, 2), 0.5, DVec3::ZERO, |i, _, _| i != 2);
    assert_eq!(nonconforming(&pts, &tets), 0);
    let (pts, tets) = delaunay_prisms(30, 3, 0.3, 4);
    assert_eq!(nonconforming(&pts, &tets), 0);
}

#[test]
fn flat_slivers_on_the_boundary_are_no_interface() {
    // The unit cube, with a flat tet on its side x = 0: one boundary triangle of that side
    // and a point inside the other one. The flat tet's faces lie against each other and its
    // face over the other triangle against that triangle, within any tolerance.
    let (mut pts, mut tets) = kuhn_grid((1, 1, 1), 1.0, DVec3::ZERO, |_, _, _| true);
    let m = Mesh::from_arrays(&pts, &tets).unwrap();
    let on_side: Vec<[u32; 3]> = m
        .adjacency()
        .boundary
        .iter()
        .map(|f| tetcast::mesh::FACE_VERTS[f.face()].map(|k| m.tets()[f.tet() as usize][k]))
        .filter(|f| f.iter().all(|&v| pts[v as usize][0] == 0.0))
        .collect();
    assert_eq!(on_side.len(), 2);
    let [a, b] = [on_side[0], on_side[1]];
    let mut d = [0.0; 3];
    for v in b {
        for k in 0..3 {
            d[k] += pts[v as usize][k] / 3.0;
        }
    }
    pts.push(d);
    tets.push([a[0], a[1], a[2], (pts.len() - 1) as u32]);
    let m = Mesh::from_arrays(&pts, &tets).unwrap();
    assert_eq!(m.report().zero_volume, 1);
    assert_eq!(m.adjacency().boundary.len(), 12 - 1 + 3);
    assert_eq!(nonconforming(&pts, &tets), 0);

    // The same in a file: fTetWild's torus has such a sliver folded onto its surface.
    let raw = tetcast::io::read_mesh(&common::bin::root().join("meshes/torus_tw.vtu")).unwrap();
    let m = Mesh::from_raw(raw).unwrap();
    assert!(m.report().near_zero_volume + m.report().zero_volume > 0);
    let pts: Vec<[f64; 3]> = m.points().iter().map(|p| p.to_array()).collect();
    assert_eq!(nonconforming(&pts, m.tets()), 0);
}

#[test]
fn cells_that_share_no_points_have_every_interior_face_counted() {
    // Cell-by-cell output: each tet on its own four points. Every interior face has an
    // exact twin; the welded mesh says how many faces are interior.
    let (pts, tets) = kuhn_grid((3, 3, 2), 0.5, DVec3::ZERO, |_, _, _| true);
    let welded = Mesh::from_arrays(&pts, &tets).unwrap();
    let interior = 4 * tets.len() - welded.adjacency().boundary.len();
    let loose_pts: Vec<[f64; 3]> = tets
        .iter()
        .flat_map(|t| t.map(|v| pts[v as usize]))
        .collect();
    let loose: Vec<[u32; 4]> = (0..tets.len() as u32)
        .map(|i| [4 * i, 4 * i + 1, 4 * i + 2, 4 * i + 3])
        .collect();
    assert!(interior > 0);
    assert_eq!(nonconforming(&loose_pts, &loose), interior);
}
