//! The per-frame preparation (the eye's tet, the entry raster) kept for the last camera of a
//! mesh (`Tracer::for_camera`): reused while the camera stays (a series swapping fields),
//! redone when it moves, and the images bit for bit those of a tracer prepared afresh.

use crate::common::*;
use glam::DVec3;
use tetcast::render::{frame_tracer, render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::traverse::{Scalars, Tracer};
use tetcast::Mesh;

fn scene(camera: &str) -> Scene {
    Scene::from_json_str(&scene_json(32, 24, camera, "s", &test_tf(), "")).unwrap()
}

/// A tracer prepared without the cache, as `frame_tracer` prepared before it existed.
fn fresh<'a>(mesh: &'a Mesh, s: &'a [f64], scene: &Scene) -> Tracer<'a> {
    Tracer::new(mesh, Scalars::Point(s))
        .unwrap()
        .with_origin(scene.camera.eye())
        .with_camera(&scene.camera)
}

#[test]
fn a_fixed_camera_prepares_once_and_draws_the_same() {
    // A non-convex grid (a hole) with the perspective eye inside it.
    let (pts, tets) = kuhn_grid((6, 5, 4), 0.25, DVec3::ZERO, |i, j, _| {
        !(2..4).contains(&i) || !(2..3).contains(&j)
    });
    let field = lin_field(&pts);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("s", 1, &field).unwrap();
    let inside = r#"{"projection":"perspective","eye":[0.3,0.33,0.6],"target":[1.2,1.0,0.5],"up":[0,0,1],"fov_y_deg":80}"#;
    let outside = r#"{"projection":"perspective","eye":[3.0,-2.0,2.5],"target":[0.75,0.6,0.5],"up":[0,0,1],"fov_y_deg":40}"#;
    let (a, b) = (scene(inside), scene(outside));
    let field2: Vec<f64> = field.iter().map(|v| 0.5 + 0.5 * v.sin()).collect();

    let t = frame_tracer(&mesh, Scalars::Point(&field), &a.camera).unwrap();
    assert!(!t.prepared_from_cache(), "a new mesh has no preparation");
    let first = render(&t, &a, &RenderOptions::default()).unwrap();
    assert!(
        first.stats.origin_starts > 0,
        "the eye is inside: rays start in its tet: {:?}",
        first.stats
    );

    // Same camera, other scalars (a time step): prepared once, the image is a fresh one's.
    let t = frame_tracer(&mesh, Scalars::Point(&field2), &a.camera).unwrap();
    assert!(t.prepared_from_cache());
    let cached = render(&t, &a, &RenderOptions::default()).unwrap();
    let want = render(&fresh(&mesh, &field2, &a), &a, &RenderOptions::default()).unwrap();
    assert_eq!(cached.image.pixels, want.image.pixels);
    assert_eq!(cached.stats, want.stats);

    // The camera moves: prepared again, and right.
    let t = frame_tracer(&mesh, Scalars::Point(&field), &b.camera).unwrap();
    assert!(!t.prepared_from_cache());
    let moved = render(&t, &b, &RenderOptions::default()).unwrap();
    let want = render(&fresh(&mesh, &field, &b), &b, &RenderOptions::default()).unwrap();
    assert_eq!(moved.image.pixels, want.image.pixels);
    assert_eq!(moved.stats, want.stats);
    assert_eq!(moved.stats.origin_starts, 0);

    // A field swapped in place (what a series and the bindings do) keeps the preparation;
    // the library's render of the mesh uses it.
    mesh.set_input_field("s", tetcast::mesh::Association::Point, 1, &field2)
        .unwrap();
    assert!(frame_tracer(&mesh, Scalars::Point(&field2), &b.camera)
        .unwrap()
        .prepared_from_cache());
    let swapped = render(&mesh, &b, &RenderOptions::default()).unwrap();
    let want = render(&fresh(&mesh, &field2, &b), &b, &RenderOptions::default()).unwrap();
    assert_eq!(swapped.image.pixels, want.image.pixels);
    // A clone shares it; the camera of another size is another camera.
    let clone = mesh.clone();
    assert!(frame_tracer(&clone, Scalars::Point(&field2), &b.camera)
        .unwrap()
        .prepared_from_cache());
    let mut c = b.clone();
    c.camera = tetcast::camera::Camera::new(
        c.camera.eye(),
        c.camera.eye() + c.camera.forward(),
        c.camera.up(),
        c.camera.projection(),
        33,
        24,
    )
    .unwrap();
    assert!(!frame_tracer(&mesh, Scalars::Point(&field2), &c.camera)
        .unwrap()
        .prepared_from_cache());
}
