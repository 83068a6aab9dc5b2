//! Invariants of the walk (Open VKL style interval tests rather than pictures), as seeded
//! property tests: segments contiguous bit-exactly, lengths summing to the chord of the
//! convex hull, no tet visited twice, scalars within their tet's vertex range, and the same
//! result for the mesh with shuffled tet order and rotated vertex order within tets.

use crate::common;

use common::*;
use glam::DVec3;
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngSeed};
use tetcast::integrate::{Recorder, Segment};
use tetcast::traverse::{Ray, Scalars, TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x7e7ca57),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..Config::default()
    }
}

const LO: DVec3 = DVec3::new(-1.0, -0.75, -0.5);
const N: (usize, usize, usize) = (4, 3, 2);
const H: f64 = 0.5;

fn hi() -> DVec3 {
    LO + DVec3::new(N.0 as f64, N.1 as f64, N.2 as f64) * H
}

fn grid(jit: f64, seed: u64) -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let (mut pts, tets) = kuhn_grid(N, H, LO, |_, _, _| true);
    jitter(&mut pts, LO, hi(), H, jit, seed);
    (pts, tets)
}

fn trace(mesh: &Mesh, s: &[f64], ray: &Ray) -> (Recorder, TraceStats) {
    let tracer = Tracer::new(mesh, Scalars::Point(s)).unwrap();
    let mut rec = Recorder::default();
    let mut st = TraceStats::default();
    tracer.trace(ray, &mut rec, &mut TraceScratch::default(), &mut st);
    (rec, st)
}

/// The chord of the box [LO, hi] along the ray, for t >= 0.
fn box_chord(ray: &Ray) -> f64 {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for k in 0..3 {
        let (o, d) = (ray.origin[k], ray.dir[k]);
        if d == 0.0 {
            if o < LO[k] || o > hi()[k] {
                return 0.0;
            }
            continue;
        }
        let a = (LO[k] - o) / d;
        let b = (hi()[k] - o) / d;
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    (t1 - t0).max(0.0)
}

/// Rays: origins on a sphere around the box or inside it, directions towards random points;
/// a third of them snapped to the grid (through vertices, along edges, in face planes).
fn ray_strategy() -> impl Strategy<Value = (Ray, bool)> {
    (
        0u8..3,
        prop::array::uniform3(-1.0f64..1.0),
        prop::array::uniform3(-1.0f64..1.0),
        any::<bool>(),
    )
        .prop_map(|(kind, a, b, inside)| {
            let c = (LO + hi()) * 0.5;
            let half = (hi() - LO) * 0.5;
            let target = c + DVec3::from_array(b) * half * 1.2;
            match kind {
                0 => {
                    let o = if inside {
                        c + DVec3::from_array(a) * half * 0.9
                    } else {
                        c + DVec3::from_array(a).normalize_or(DVec3::X) * 4.0
                    };
                    (Ray::new(o, target - o), inside)
                }
                1 => {
                    // Axis-aligned ray through grid lines: snap the cross coordinates to multiples of H/2.
                    let axis = ((a[0] + 1.0) * 1.5) as usize % 3;
                    let mut o = DVec3::from_array(b) * half * 0.9 + c;
                    for k in 0..3 {
                        o[k] = LO[k] + ((o[k] - LO[k]) / (H * 0.5)).round() * (H * 0.5);
                    }
                    o[axis] = LO[axis] - 1.0;
                    let mut d = DVec3::ZERO;
                    d[axis] = 1.0;
                    (
                        Ray {
                            origin: o,
                            dir: d,
                            t_max: f64::INFINITY,
                        },
                        false,
                    )
                }
                _ => {
                    // Through two grid vertices (rays along edges, diagonals, or through vertices).
                    let snap = |v: DVec3| {
                        let mut o = v;
                        for k in 0..3 {
                            o[k] = LO[k]
                                + ((o[k] - LO[k]) / H)
                                    .round()
                                    .clamp(0.0, [N.0, N.1, N.2][k] as f64)
                                    * H;
                        }
                        o
                    };
                    let p = snap(c + DVec3::from_array(a) * half);
                    let q = snap(target);
                    let dir = if (q - p).length() > 0.0 {
                        q - p
                    } else {
                        DVec3::new(1.0, 1.0, 1.0)
                    };
                    (Ray::new(p - dir.normalize() * 5.0, dir), false)
                }
            }
        })
}

fn check_segments(segs: &[Segment], pass_ends: &[usize], mesh: &Mesh, s: &[f64]) {
    let mut start = 0;
    for &end in pass_ends {
        for k in start + 1..end {
            assert_eq!(
                segs[k].t0.to_bits(),
                segs[k - 1].t1.to_bits(),
                "segments {k} and {} not contiguous",
                k - 1
            );
        }
        start = end;
    }
    for g in segs {
        assert!(g.t1 >= g.t0 && g.t0 >= 0.0);
        let t = mesh.tets()[g.cell as usize];
        let (lo, hi) = t
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(s[v as usize]), b.max(s[v as usize]))
            });
        let eps = 1e-9 * (1.0 + lo.abs().max(hi.abs()));
        assert!(
            g.s0 >= lo - eps && g.s0 <= hi + eps && g.s1 >= lo - eps && g.s1 <= hi + eps,
            "scalar outside its tet's range"
        );
    }
}

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn walk_invariants_on_jittered_grids((ray, _inside) in ray_strategy(), jit in 0.0f64..0.35, seed in 0u64..4) {
        // Jitter 0 keeps the grid exact (degenerate alignments); > 0 moves interior vertices.
        let (pts, tets) = grid(if seed == 0 { 0.0 } else { jit }, seed);
        let mesh = Mesh::from_arrays(&pts, &tets).unwrap();
        let s = lin(&pts);
        let (rec, st) = trace(&mesh, &s, &ray);
        prop_assert_eq!(st.lost_rays, 0);
        check_segments(&rec.segments, &rec.pass_ends, &mesh, &s);
        // Convex mesh: at most one pass, no tet twice, total length = chord.
        prop_assert!(rec.pass_ends.len() <= 1, "{} passes on a convex mesh", rec.pass_ends.len());
        let mut seen: Vec<u32> = rec.segments.iter().map(|g| g.cell).collect();
        seen.sort_unstable();
        let n = seen.len();
        seen.dedup();
        prop_assert_eq!(seen.len(), n, "a tet was visited twice");
        let total: f64 = rec.segments.iter().map(|g| g.length()).sum();
        let chord = box_chord(&ray);
        // A ray lying in a boundary plane grazes the hull: measure zero, the perturbation
        // puts it inside (length = chord) or outside (length 0).
        let grazing = (0..3).any(|k| ray.dir[k] == 0.0 && (ray.origin[k] == LO[k] || ray.origin[k] == hi()[k]));
        let ok = (total - chord).abs() <= 1e-9 * (1.0 + chord) || (grazing && total == 0.0);
        prop_assert!(ok, "length {} vs chord {}", total, chord);
    }

    #[test]
    fn shuffled_and_rotated_mesh_gives_the_same_segments((ray, _inside) in ray_strategy(), seed in 0u64..1000) {
        let (pts, tets) = grid(0.25, 3);
        let mesh = Mesh::from_arrays(&pts, &tets).unwrap();
        let s = lin(&pts);
        // Shuffle tets and rotate vertex order (even permutations keep the orientation).
        let mut r = Rng(seed);
        let mut perm: Vec<usize> = (0..tets.len()).collect();
        for i in (1..perm.len()).rev() {
            perm.swap(i, (r.next_u64() % (i as u64 + 1)) as usize);
        }
        let even = [[0, 1, 2, 3], [1, 2, 0, 3], [2, 0, 1, 3], [0, 2, 3, 1], [1, 0, 3, 2], [3, 2, 1, 0]];
        let tets2: Vec<[u32; 4]> = perm.iter().map(|&i| { let p = even[(r.next_u64() % 6) as usize]; p.map(|k| tets[i][k]) }).collect();
        let mesh2 = Mesh::from_arrays(&pts, &tets2).unwrap();
        let (a, _) = trace(&mesh, &s, &ray);
        let (b, _) = trace(&mesh2, &s, &ray);
        prop_assert_eq!(a.segments.len(), b.segments.len());
        for (x, y) in a.segments.iter().zip(&b.segments) {
            prop_assert_eq!(tets[x.cell as usize].iter().copied().collect::<std::collections::BTreeSet<_>>(),
                            tets2[y.cell as usize].iter().copied().collect::<std::collections::BTreeSet<_>>());
            prop_assert!((x.t0 - y.t0).abs() < 1e-12 && (x.t1 - y.t1).abs() < 1e-12);
            prop_assert!((x.s0 - y.s0).abs() < 1e-9 && (x.s1 - y.s1).abs() < 1e-9);
        }
    }
}

proptest! {
    #![proptest_config(config(120))]

    /// Random Delaunay-like meshes: the box [0,1]² × [0,0.6], so the chord is known.
    #[test]
    fn walk_invariants_on_delaunay_prism_meshes(seed in 0u64..10_000, a in prop::array::uniform3(0.0f64..1.0), b in prop::array::uniform3(0.0f64..1.0), inside in any::<bool>()) {
        let (pts, tets) = delaunay_prisms(25, 3, 0.2, seed);
        let mesh = Mesh::from_arrays(&pts, &tets).unwrap();
        mesh.sanity_check().unwrap();
        prop_assert_eq!(mesh.report().inverted_fixed, 0);
        let s = lin(&pts);
        let (lo, hi) = (DVec3::ZERO, DVec3::new(1.0, 1.0, 0.6));
        let c = (lo + hi) * 0.5;
        let o = if inside { lo + DVec3::from_array(a) * (hi - lo) } else { c + (DVec3::from_array(a) - 0.5).normalize_or(DVec3::X) * 3.0 };
        let target = lo + DVec3::from_array(b) * (hi - lo);
        let ray = Ray::new(o, target - o);
        let (rec, st) = trace(&mesh, &s, &ray);
        prop_assert_eq!(st.lost_rays, 0);
        check_segments(&rec.segments, &rec.pass_ends, &mesh, &s);
        prop_assert!(rec.pass_ends.len() <= 1);
        let mut seen: Vec<u32> = rec.segments.iter().map(|g| g.cell).collect();
        seen.sort_unstable();
        let n = seen.len();
        seen.dedup();
        prop_assert_eq!(seen.len(), n, "a tet was visited twice");
        // Chord of the box along the ray, t >= 0.
        let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
        for k in 0..3 {
            let (oo, d) = (ray.origin[k], ray.dir[k]);
            if d == 0.0 { continue; }
            let (p, q) = ((lo[k] - oo) / d, (hi[k] - oo) / d);
            t0 = t0.max(p.min(q));
            t1 = t1.min(p.max(q));
        }
        let chord = (t1 - t0).max(0.0);
        let total: f64 = rec.segments.iter().map(|g| g.length()).sum();
        prop_assert!((total - chord).abs() <= 1e-9 * (1.0 + chord), "length {} vs chord {}", total, chord);
    }
}

fn lin(pts: &[[f64; 3]]) -> Vec<f64> {
    pts.iter().map(|p| p[0] - 2.0 * p[1] + 0.5 * p[2]).collect()
}

#[test]
fn adjacency_invariants_on_grids_and_holes() {
    for (n, keep) in [((3, 3, 3), 0u8), ((5, 5, 2), 1), ((6, 2, 2), 2)] {
        let (pts, tets) = kuhn_grid(n, 0.3, DVec3::ZERO, |i, j, _k| match keep {
            0 => true,
            1 => !(i == 2 && j == 2),
            _ => i != 3,
        });
        let mesh = Mesh::from_arrays(&pts, &tets).unwrap();
        mesh.sanity_check().unwrap();
        // Every interior face shared by exactly two tets: count the faces.
        let interior: usize = mesh
            .adjacency()
            .neighbors
            .iter()
            .flatten()
            .filter(|&&x| x != tetcast::mesh::BOUNDARY)
            .count();
        assert_eq!(interior % 2, 0);
        assert_eq!(interior + mesh.adjacency().boundary.len(), 4 * tets.len());
        let comps = mesh.num_components();
        assert_eq!(comps, if keep == 2 { 2 } else { 1 });
    }
}

#[test]
fn non_convex_passes_cover_the_mesh_exactly() {
    // Ring-shaped mesh: a ray through the hole exits and re-enters; total length equals the
    // sum of the oracle's merged intervals.
    let (pts, tets) = kuhn_grid((5, 5, 1), 0.2, DVec3::new(-0.5, -0.5, 0.0), |i, j, _| {
        !(i == 2 && j == 2)
    });
    let mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    let s = lin(&pts);
    let mut r = Rng(11);
    for _ in 0..400 {
        let o = DVec3::new(r.f64() * 4.0 - 2.0, -2.0, r.f64() * 0.4 - 0.1);
        let tgt = DVec3::new(r.f64() - 0.5, r.f64() - 0.5, r.f64() * 0.2);
        let ray = Ray::new(o, tgt - o);
        let (rec, st) = trace(&mesh, &s, &ray);
        assert_eq!(st.lost_rays, 0);
        check_segments(&rec.segments, &rec.pass_ends, &mesh, &s);
        let total: f64 = rec.segments.iter().map(|g| g.length()).sum();
        let want: f64 = merge(&clip_all(&pts, &tets, Some(&s), None, &ray))
            .iter()
            .map(|i| i.t1 - i.t0)
            .sum();
        assert!(
            (total - want).abs() < 1e-9,
            "length {total} vs oracle {want}"
        );
    }
}
