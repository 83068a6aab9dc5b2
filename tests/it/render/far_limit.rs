//! The far limit of a ray (`Ray::t_max`), honoured by both ray sources: the segments of a
//! limited ray are exactly the unlimited ray's segments that start before the limit, the
//! last one clipped at it (scalar interpolated), and nothing after. Checked on a non-convex
//! mesh for every entry strategy (tile lists, BVH stream, convex hint, origin tet, whole
//! line) and on the grid marcher.

use crate::common;

use glam::DVec3;
use tetcast::grid::march::{MarchOptions, Marcher};
use tetcast::grid::{resample_field, Interpolation, ResampleOptions, Resolution};
use tetcast::integrate::{Recorder, Segment};
use tetcast::mesh::Component;
use tetcast::render::frame_tracer;
use tetcast::scene::Scene;
use tetcast::traverse::{Ray, RaySource, Scalars, TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

fn load(name: &str) -> Mesh {
    let raw =
        tetcast::io::read_mesh(&common::bin::root().join(format!("meshes/{name}.vtu"))).unwrap();
    Mesh::from_raw_reordered(raw).unwrap().0
}

fn record<S: RaySource>(src: &S, ray: &Ray, scratch: &mut S::Scratch) -> Recorder {
    let mut rec = Recorder::default();
    let mut st = TraceStats::default();
    src.trace_ray(ray, &mut rec, scratch, &mut st);
    assert_eq!(st.lost_rays, 0);
    rec
}

/// The limited ray's segments against the unlimited one's, as the module docs say.
fn check_clipped(full: &[Segment], cut: &[Segment], t_max: f64, what: &str) {
    let expect: Vec<&Segment> = full.iter().filter(|s| s.t0 < t_max).collect();
    assert_eq!(
        cut.len(),
        expect.len(),
        "{what}: segment count at t_max {t_max}"
    );
    for (i, (c, f)) in cut.iter().zip(&expect).enumerate() {
        if f.t1 < t_max {
            assert_eq!(c, *f, "{what}: segment {i} before the limit changed");
        } else {
            assert_eq!(
                (c.t0, c.s0, c.cell),
                (f.t0, f.s0, f.cell),
                "{what}: clipped start"
            );
            assert_eq!(c.t1, t_max, "{what}: the last segment ends at the limit");
            let want = f.scalar_at(t_max);
            assert!(
                (c.s1 - want).abs() <= 1e-12 * (1.0 + want.abs()),
                "{what}: scalar at the limit {} vs {want}",
                c.s1
            );
        }
    }
    assert!(
        cut.iter().all(|s| s.t1 <= t_max),
        "{what}: a segment passes the limit"
    );
}

/// For each ray, several limits: before the data, inside each segment's span, beyond.
fn limits(full: &[Segment]) -> Vec<f64> {
    let mut l = vec![1e-9];
    for (i, s) in full.iter().enumerate().step_by(3) {
        l.push(0.5 * (s.t0 + s.t1));
        if i % 2 == 0 {
            l.push(s.t1); // exactly on a crossing
        }
    }
    if let Some(last) = full.last() {
        l.push(last.t1 + 1.0);
    }
    l
}

#[test]
fn the_walker_stops_at_the_far_limit_for_every_entry_strategy() {
    let mesh = load("torus_8k");
    let f = mesh.field("f").unwrap().values.clone();
    let cams = [
        // Outside a non-convex mesh: tile lists for the camera's own rays.
        r#"{"projection":"perspective","eye":[4.068,-3.39,2.712],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30}"#,
        // Orthographic, the image plane cutting the mesh (whole-line strategy).
        r#"{"projection":"orthographic","eye":[0.2,0.1,0.05],"target":[1,0.3,0.1],"up":[0,0,1],"height":3}"#,
        // Eye inside the mesh (origin-tet strategy), pointing along the ring.
        r#"{"projection":"perspective","eye":[1.0,0.0,0.0],"target":[1.0,1.0,0.1],"up":[0,0,1],"fov_y_deg":70}"#,
    ];
    let mut checked = 0;
    for cam in cams {
        let scene = Scene::from_json_str(&format!(
            r#"{{"image":{{"width":12,"height":10}},"camera":{cam},"field":"f","transfer_function":{{"points":[[0,0,0,1,0.2],[1,1,0,0,0.9]]}}}}"#
        ))
        .unwrap();
        let framed = frame_tracer(&mesh, Scalars::Point(&f), &scene.camera).unwrap();
        let plain = Tracer::new(&mesh, Scalars::Point(&f)).unwrap(); // BVH stream
        let mut sc = TraceScratch::default();
        for r in 0..10 {
            for c in 0..12 {
                let ray = scene.camera.ray(r, c);
                for (name, tr) in [("framed", &framed), ("plain", &plain)] {
                    let full = record(tr, &ray, &mut sc);
                    for t_max in limits(&full.segments) {
                        let cut = record(tr, &ray.with_t_max(t_max), &mut sc);
                        check_clipped(&full.segments, &cut.segments, t_max, name);
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(checked > 1000, "{checked} limited rays");
    // A convex mesh (single entry through the previous pixel's face).
    let sphere = load("sphere_5k");
    assert!(sphere.is_convex());
    let s = sphere.field("f").unwrap().values.clone();
    let tr = Tracer::new(&sphere, Scalars::Point(&s)).unwrap();
    let mut sc = TraceScratch::default();
    for k in 0..40 {
        let a = k as f64 * 0.157;
        let ray = Ray::new(
            DVec3::new(3.0 * a.cos(), 3.0 * a.sin(), 0.3),
            DVec3::new(-a.cos(), -a.sin(), -0.1 + 0.005 * k as f64),
        );
        let full = record(&tr, &ray, &mut sc);
        for t_max in limits(&full.segments) {
            let cut = record(&tr, &ray.with_t_max(t_max), &mut sc);
            check_clipped(&full.segments, &cut.segments, t_max, "convex");
        }
    }
}

#[test]
fn the_grid_marcher_stops_at_the_far_limit() {
    let mesh = load("sphere_5k");
    let (vol, _) = resample_field(
        &mesh,
        "f",
        Component::Magnitude,
        &ResampleOptions::new(Resolution::Longest(24)),
    )
    .unwrap();
    for linear in [false, true] {
        let m = Marcher::new(
            &vol,
            MarchOptions {
                step: 0.04,
                interpolation: Interpolation::Trilinear,
                skipping: false,
                brick: 8,
                linear,
            },
            None,
        )
        .unwrap();
        for k in 0..20 {
            let a = k as f64 * 0.31;
            let ray = Ray::new(
                DVec3::new(2.5 * a.cos(), 2.5 * a.sin(), 0.2),
                DVec3::new(-a.cos(), -a.sin(), 0.0),
            );
            let full = record(&m, &ray, &mut ());
            assert!(!full.segments.is_empty());
            for t_max in limits(&full.segments) {
                let cut = record(&m, &ray.with_t_max(t_max), &mut ());
                // The march steps restart from the same entry, so the steps before the
                // limit are the same; the one crossing it is shortened (and, joining
                // midpoints, the linear segment before it).
                let n = cut.segments.len();
                assert!(cut.segments.iter().all(|s| s.t1 <= t_max));
                let same = n.saturating_sub(if linear { 2 } else { 1 });
                for (c, f) in cut.segments.iter().zip(&full.segments).take(same) {
                    assert_eq!(c, f, "linear {linear}: a step before the limit changed");
                }
            }
        }
    }
}
