//! The lane walk (`Tracer::trace_batch`: rays in SIMD lanes) against the one-by-one walk
//! (`Tracer::trace`): every ray's segments and pass ends bit for bit, and every counter, on
//! committed meshes (convex, non-convex, two components, slivers and zero-volume tets),
//! aligned cameras whose rays run exactly through vertices, along edges and inside face
//! planes, a camera inside the mesh, cell scalars, far limits and sinks that stop; for the
//! native (AVX2 where the CPU has it) and the portable code, in batches of several sizes (a
//! lane that finishes takes the next ray).

use crate::common::*;
use glam::DVec3;
use tetcast::camera::{Camera, Projection};
use tetcast::integrate::{Flow, Recorder, Segment, SegmentSink};
use tetcast::render::frame_tracer;
use tetcast::traverse::lanes::LaneIsa;
use tetcast::traverse::{Ray, Scalars, TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

/// Records segments and stops the ray after `stop_after` of them (`usize::MAX`: never).
#[derive(Debug, Clone, Default)]
struct Stopping {
    rec: Recorder,
    stop_after: usize,
}

impl SegmentSink for Stopping {
    fn segment(&mut self, seg: &Segment) -> Flow {
        self.rec.segment(seg);
        if self.rec.segments.len() >= self.stop_after {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
    fn pass_end(&mut self) {
        self.rec.pass_end()
    }
}

/// The sink of ray `i`: stops after a few segments on every third ray when `stopping`.
fn sink_for(i: usize, stopping: bool) -> Stopping {
    Stopping {
        rec: Recorder::default(),
        stop_after: if stopping && i % 3 == 1 {
            1 + i % 5
        } else {
            usize::MAX
        },
    }
}

/// Every pixel centre's ray of `camera`; with `far`, every other ray ends at that distance.
fn camera_rays(camera: &Camera, far: Option<f64>) -> Vec<Ray> {
    let mut rays = Vec::new();
    for r in 0..camera.height() {
        for c in 0..camera.width() {
            let mut ray = camera.ray(r, c);
            if let Some(t) = far {
                if (r + c) % 2 == 0 {
                    ray = ray.with_t_max(t);
                }
            }
            rays.push(ray);
        }
    }
    rays
}

/// Trace `rays` one by one and in lanes (both instruction sets, batch sizes 1, 7, 64 and
/// all): the same segments, pass ends and counters. Returns the counters.
fn compare(tracer: &Tracer, rays: &[Ray], stopping: bool, what: &str) -> TraceStats {
    let mut scratch = TraceScratch::default();
    let mut want_stats = TraceStats::default();
    let want: Vec<Stopping> = rays
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let mut s = sink_for(i, stopping);
            tracer.trace(r, &mut s, &mut scratch, &mut want_stats);
            s
        })
        .collect();
    for isa in [LaneIsa::Native, LaneIsa::Portable] {
        let t = tracer.clone().with_lane_isa(isa);
        assert!(t.lanes(), "lanes are the default");
        for batch in [1, 7, 64, rays.len()] {
            let mut scratch = TraceScratch::default();
            let mut stats = TraceStats::default();
            let mut got: Vec<Stopping> = (0..rays.len()).map(|i| sink_for(i, stopping)).collect();
            for (rs, ss) in rays.chunks(batch).zip(got.chunks_mut(batch)) {
                t.trace_batch(rs, ss, &mut scratch, &mut stats);
            }
            for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!(
                    g.rec.segments, w.rec.segments,
                    "{what} ({isa:?}, batch {batch}): ray {i}'s segments differ"
                );
                assert_eq!(
                    g.rec.pass_ends, w.rec.pass_ends,
                    "{what} ({isa:?}, batch {batch}): ray {i}'s pass ends differ"
                );
            }
            assert_eq!(
                stats, want_stats,
                "{what} ({isa:?}, batch {batch}): counters differ"
            );
        }
    }
    assert_eq!(want_stats.lost_rays, 0, "{what}: lost rays");
    want_stats
}

fn committed(name: &str) -> Mesh {
    let raw = tetcast::io::read_mesh(format!("meshes/{name}.vtu").as_ref()).unwrap();
    Mesh::from_raw(raw).unwrap()
}

fn point_values(mesh: &Mesh) -> Vec<f64> {
    mesh.points()
        .iter()
        .map(|p| p.x + 2.0 * p.y - 0.5 * p.z)
        .collect()
}

fn cell_values(mesh: &Mesh) -> Vec<f64> {
    (0..mesh.num_tets()).map(|t| (t % 17) as f64).collect()
}

/// A camera looking at `mesh`'s centre from direction `dir`, framing its bounds.
fn camera_at(mesh: &Mesh, dir: DVec3, perspective: bool, w: u32, h: u32) -> Camera {
    let (lo, hi) = mesh.bounds();
    let c = (lo + hi) * 0.5;
    let r = (hi - lo).length() * 0.5;
    let up = if dir.normalize().z.abs() > 0.9 {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let projection = if perspective {
        Projection::Perspective { fov_y_deg: 40.0 }
    } else {
        Projection::Orthographic { height: 2.2 * r }
    };
    Camera::new(c + dir.normalize() * 3.5 * r, c, up, projection, w, h).unwrap()
}

#[test]
fn lanes_equal_the_scalar_walk_on_committed_meshes() {
    let mut crossings = 0;
    for name in ["sphere_5k", "torus_8k", "two_spheres", "torus_tw", "cavity"] {
        let mesh = committed(name);
        let pv = point_values(&mesh);
        let cv = cell_values(&mesh);
        for (dir, persp) in [
            (DVec3::new(1.0, 0.3, 0.4), true),
            (DVec3::new(-0.2, 1.0, 0.1), false),
            (DVec3::new(0.0, 0.0, 1.0), false),
        ] {
            let camera = camera_at(&mesh, dir, persp, 40, 32);
            for (scalars, kind) in [(Scalars::Point(&pv), "point"), (Scalars::Cell(&cv), "cell")] {
                let tracer = frame_tracer(&mesh, scalars, &camera).unwrap();
                let (lo, hi) = mesh.bounds();
                let far = (camera.eye() - (lo + hi) * 0.5).length();
                for (rays, stopping) in [
                    (camera_rays(&camera, None), false),
                    (camera_rays(&camera, Some(far)), true),
                ] {
                    let what = format!("{name}, {kind} scalars, camera {dir}");
                    let st = compare(&tracer, &rays, stopping, &what);
                    crossings += st.crossings;
                }
            }
        }
    }
    assert!(
        crossings > 100_000,
        "{crossings} crossings: too few to prove anything"
    );
}

#[test]
fn lanes_equal_the_scalar_walk_on_rays_through_vertices_edges_and_faces() {
    // 4×4×4 Kuhn cubes of side 0.25, looked at along each axis with pixel centres exactly on
    // grid vertices (rays along edges), edge midpoints (in face planes) and face centres.
    let (pts, tets) = kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |_, _, _| true);
    let field = lin_field(&pts);
    let mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    let mut degenerate = 0;
    for (eye, target, up) in [
        ([0.5, 0.5, 3.0], [0.5, 0.5, 0.0], [0.0, 1.0, 0.0]),
        ([0.5, 3.0, 0.5], [0.5, 0.0, 0.5], [0.0, 0.0, 1.0]),
        ([-2.0, 0.5, 0.5], [1.0, 0.5, 0.5], [0.0, 0.0, 1.0]),
        ([3.0, 3.0, 3.0], [0.5, 0.5, 0.5], [0.0, 0.0, 1.0]),
    ] {
        let camera = Camera::new(
            DVec3::from(eye),
            DVec3::from(target),
            DVec3::from(up),
            Projection::Orthographic { height: 0.875 },
            7,
            7,
        )
        .unwrap();
        let tracer = frame_tracer(&mesh, Scalars::Point(&field), &camera).unwrap();
        let rays = camera_rays(&camera, None);
        let st = compare(&tracer, &rays, false, &format!("aligned grid, eye {eye:?}"));
        degenerate += st.degenerate_resolved;
    }
    assert!(
        degenerate > 100,
        "only {degenerate} perturbed decisions: the rays are not aligned"
    );
}

#[test]
fn lanes_equal_the_scalar_walk_with_the_camera_inside() {
    // A perspective eye inside the mesh (rays start in the eye's tet, one by one) and an
    // orthographic camera whose rays start inside (every boundary crossing of the line):
    // both mix with lane rays in one batch.
    let mesh = committed("torus_8k");
    let pv = point_values(&mesh);
    let (lo, hi) = mesh.bounds();
    // A point inside the torus's tube: the centroid of tet 0.
    let inside = mesh.tet_points(0).iter().fold(DVec3::ZERO, |a, p| a + *p) / 4.0;
    let c = (lo + hi) * 0.5;
    for projection in [
        Projection::Perspective { fov_y_deg: 70.0 },
        Projection::Orthographic {
            height: (hi - lo).length(),
        },
    ] {
        let camera = Camera::new(inside, c, DVec3::Z, projection, 24, 20).unwrap();
        let tracer = frame_tracer(&mesh, Scalars::Point(&pv), &camera).unwrap();
        let rays = camera_rays(&camera, None);
        let st = compare(&tracer, &rays, true, "camera inside torus_8k");
        assert!(st.rays_hit > 0);
    }
}
