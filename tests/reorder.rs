//! Morton reordering changes memory order, not images.

use tetcast::generate::{jittered_grid, GridSpec};
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::Mesh;

#[test]
fn reordered_mesh_renders_the_same_image() {
    let mut spec = GridSpec::with_tets(20_000);
    spec.shuffle = true;
    let mesh = Mesh::from_raw(jittered_grid(&spec)).unwrap();
    let (re, perm) = mesh.reordered();
    re.sanity_check().unwrap();
    assert_eq!(re.num_tets(), mesh.num_tets());
    assert_eq!(
        re.adjacency().boundary.len(),
        mesh.adjacency().boundary.len()
    );
    // The permutations are inverse to each other and map tets to the same vertex positions.
    for (old, &new) in perm.tet_new_of_old.iter().enumerate() {
        assert_eq!(perm.tet_old_of_new[new as usize] as usize, old);
        assert_eq!(re.tet_points(new), mesh.tet_points(old as u32));
    }
    // Neighbouring tets are closer in memory after reordering.
    let gap = |m: &Mesh| -> f64 {
        let n = &m.adjacency().neighbors;
        let (mut s, mut c) = (0.0, 0.0);
        for (t, nb) in n.iter().enumerate() {
            for &x in nb {
                if x != tetcast::mesh::BOUNDARY {
                    s += ((x >> 2) as f64 - t as f64).abs();
                    c += 1.0;
                }
            }
        }
        s / c
    };
    let (g0, g1) = (gap(&mesh), gap(&re));
    assert!(g1 * 10.0 < g0, "mean neighbour id distance {g0} -> {g1}");
    for cam in [
        r#"{"projection":"perspective","eye":[3.6,-3.0,2.4],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30}"#,
        r#"{"projection":"perspective","eye":[0.1,0.2,0.05],"target":[1,0,0],"up":[0,0,1],"fov_y_deg":80}"#,
    ] {
        let scene = Scene::from_json_str(&format!(
            r#"{{"image":{{"width":40,"height":32}},"camera":{cam},"field":"f","transfer_function":{{"points":[[0,0,0,1,0],[0.5,0,1,0,0.4],[1.1,1,0,0,0.9]],"unit_distance":0.3}}}}"#
        ))
        .unwrap();
        let a = render(&mesh, &scene, &RenderOptions::default()).unwrap();
        let b = render(&re, &scene, &RenderOptions::default()).unwrap();
        assert_eq!(b.stats.lost_rays, 0);
        assert_eq!(a.stats.crossings, b.stats.crossings);
        let max = a
            .image
            .pixels
            .iter()
            .zip(&b.image.pixels)
            .flat_map(|(p, q)| (0..4).map(move |k| (p[k] - q[k]).abs()))
            .fold(0.0f32, f32::max);
        assert!(max <= 1e-6, "reordering changed the image by {max}");
        assert!(a.image.pixels.iter().any(|p| p[3] > 0.1));
    }
}

#[test]
fn tile_binned_entry_search_gives_identical_images() {
    // A non-convex mesh: render() bins boundary faces per tile; tracing the same rays with a
    // plain Tracer (BVH entry search) must give the same image bit for bit.
    use tetcast::integrate::ExactDvr;
    use tetcast::traverse::{Scalars, TraceScratch, TraceStats, Tracer};
    let raw = tetcast::io::read_mesh("meshes/torus_8k.vtu".as_ref()).unwrap();
    let mesh = Mesh::from_raw(raw).unwrap();
    assert!(!mesh.is_convex());
    let text = std::fs::read_to_string("meshes/torus_8k.scene.json").unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["image"] = serde_json::json!({"width": 64, "height": 48});
    let scene = Scene::from_json_str(&json.to_string()).unwrap();
    let a = render(&mesh, &scene, &RenderOptions::default()).unwrap();
    let f = mesh.field("f").unwrap().values.clone();
    let plain = Tracer::new(&mesh, Scalars::Point(&f));
    let binned = Tracer::new(&mesh, Scalars::Point(&f)).with_camera(&scene.camera);
    let (mut s1, mut s2) = (TraceStats::default(), TraceStats::default());
    let mut sc = TraceScratch::default();
    for r in 0..48 {
        for c in 0..64 {
            let ray = scene.camera.ray(r, c);
            let mut x = ExactDvr::new(&scene.transfer_function, scene.early_termination);
            let mut y = ExactDvr::new(&scene.transfer_function, scene.early_termination);
            plain.trace(&ray, &mut x, &mut sc, &mut s1);
            binned.trace(&ray, &mut y, &mut sc, &mut s2);
            assert_eq!(x.acc.rgba(), y.acc.rgba(), "pixel ({r},{c})");
            let p = a.image.get(r, c);
            assert_eq!(p, y.acc.rgba().map(|v| v as f32));
        }
    }
    assert_eq!(s1.crossings, s2.crossings);
    // Even at this small size (faces of about a pixel) the tile lists test barely more faces
    // than the BVH, with no tree to traverse.
    assert!(
        s2.faces_tested * 2 < s1.faces_tested * 3,
        "binned {} vs BVH {} faces tested",
        s2.faces_tested,
        s1.faces_tested
    );
}
