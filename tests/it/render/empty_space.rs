//! Empty-space skipping: the exact integrator drops the segments of cells whose whole
//! scalar range is transparent. Images with and without it must agree (the skipped
//! segments would have added nothing), on a non-convex mesh, with point and cell scalars,
//! a step in the transfer function at the end of a transparent range, and cells whose value
//! sits exactly on that step.

use crate::common;

use common::images::max_channel_diff;
use common::*;
use glam::DVec3;
use tetcast::integrate::SegmentSink;
use tetcast::render::{frame_tracer, render_source, scene_scalars, RenderOptions};
use tetcast::scene::Scene;
use tetcast::traverse::{Ray, RaySource, TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

/// The tracer without its cells' ranges: nothing is skipped.
struct NoSkip<'a>(&'a Tracer<'a>);

impl RaySource for NoSkip<'_> {
    type Scratch = TraceScratch;
    fn trace_ray<S: SegmentSink>(
        &self,
        ray: &Ray,
        sink: &mut S,
        scratch: &mut TraceScratch,
        stats: &mut TraceStats,
    ) {
        self.0.trace(ray, sink, scratch, stats)
    }
}

fn scene(json_tf: &str, field: &str, cam: &str) -> Scene {
    Scene::from_json_str(&format!(
        r#"{{"image":{{"width":40,"height":36}},"camera":{{{cam}}},"field":"{field}",
            "transfer_function":{json_tf},"early_termination":1.0}}"#
    ))
    .unwrap()
}

#[test]
fn skipping_changes_nothing() {
    // A 6×6×4 Kuhn grid with two columns removed (non-convex, holes).
    let keep = |i: usize, j: usize, _k: usize| !(i == 2 && j == 2 || i == 4 && j == 1);
    let (mut pts, tets) = kuhn_grid((6, 6, 4), 0.2, DVec3::new(-0.6, -0.6, -0.4), keep);
    jitter(
        &mut pts,
        DVec3::new(-0.6, -0.6, -0.4),
        DVec3::new(0.6, 0.6, 0.4),
        0.2,
        0.0,
        5,
    );
    let s = smooth_field(&pts);
    let (lo, hi) = s
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let at = |f: f64| lo + f * (hi - lo);
    let (a, b) = (at(0.3), at(0.6));
    // Per-cell values: the mean of its points, except every fifth cell exactly on the step
    // `b` (transparent just below it, opaque from it on) and every seventh inside (a, b).
    let cell: Vec<f64> = tets
        .iter()
        .enumerate()
        .map(|(i, t)| match (i % 5, i % 7) {
            (0, _) => b,
            (_, 0) => 0.5 * (a + b),
            _ => t.iter().map(|&v| s[v as usize]).sum::<f64>() / 4.0,
        })
        .collect();
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("s", 1, &s).unwrap();
    mesh.add_cell_field("c", 1, &cell).unwrap();
    // Transparent below `at(0.1)` and on [a, b); a step up at b; colour knots inside the
    // transparent ranges, so unskipped segments there are split and integrated to zero.
    let tf = format!(
        r#"{{"points":[[{l},0.2,0.4,1,0],[{p},0.9,0.1,0.1,0],[{q},0.3,0.9,0.2,0.4],
            [{a},0.1,0.5,0.9,0],[{m},1,1,0,0],[{b},0.4,0.4,0.4,0],[{b},1,0.3,0.1,0.8],
            [{h},0.2,0.2,1,0.3]],"unit_distance":0.15}}"#,
        l = lo,
        p = at(0.05),
        q = at(0.1) + 1e-9,
        a = a,
        m = at(0.45),
        b = b,
        h = hi
    );
    let cams = [
        r#""projection":"perspective","eye":[1.9,-1.4,1.2],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":35"#,
        // Rays along the grid's planes (through vertices, edges and faces).
        r#""projection":"orthographic","eye":[0,0,3],"target":[0,0,0],"up":[0,1,0],"height":1.4"#,
        // The eye inside the mesh.
        r#""projection":"perspective","eye":[0.05,0.02,0.01],"target":[1,0.3,0.2],"up":[0,0,1],"fov_y_deg":80"#,
    ];
    let opts = RenderOptions::default();
    let mut skipped_any = [false; 2];
    for cam in cams {
        for (k, field) in ["s", "c"].into_iter().enumerate() {
            let sc = scene(&tf, field, cam);
            let ss = scene_scalars(&mesh, &sc).unwrap();
            let tracer = frame_tracer(&mesh, ss.scalars(), &sc.camera).unwrap();
            let ranges = sc.transfer_function.transparent_ranges();
            assert_eq!(ranges.len(), 2, "{ranges:?}");
            let mask = tracer.transparent_cells(&ranges);
            let n = mask.as_ref().map_or(0, |m| m.count());
            skipped_any[k] |= n > mesh.num_tets() / 10;
            let with = render_source(&tracer, &Default::default(), &sc, &opts).unwrap();
            let without = render_source(&NoSkip(&tracer), &Default::default(), &sc, &opts).unwrap();
            let d = max_channel_diff(&with.image, &without.image);
            assert!(d <= 1e-12, "field {field}, camera {cam}: differs by {d}");
            let covered = without.image.pixels.iter().filter(|p| p[3] > 0.01).count();
            assert!(
                covered > 100,
                "field {field}: only {covered} pixels show anything"
            );
        }
    }
    assert_eq!(skipped_any, [true, true], "too few cells were skipped");
}
