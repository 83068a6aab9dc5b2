//! Morton reordering changes memory order, not images.

use crate::common;

use common::images::assert_same_image;
use tetcast::mesh::generate::{jittered_grid, GridSpec};
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::Mesh;

#[test]
fn reordered_mesh_renders_the_same_image() {
    let mut spec = GridSpec::with_tets(20_000);
    spec.shuffle = true;
    let mesh = Mesh::from_raw(jittered_grid(&spec).unwrap()).unwrap();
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
        assert!(assert_same_image(&mesh, &re, &scene, cam) > 0.1);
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
    let plain = Tracer::new(&mesh, Scalars::Point(&f)).unwrap();
    let binned = Tracer::new(&mesh, Scalars::Point(&f))
        .unwrap()
        .with_camera(&scene.camera);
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

#[test]
fn from_raw_reordered_equals_from_raw_then_reordered() {
    // A shuffled grid with a point field, a 3-component cell field and a few inverted tets.
    let mut spec = GridSpec::with_tets(12_000);
    spec.shuffle = true;
    let mut raw = jittered_grid(&spec).unwrap();
    for t in raw.cells.tets_mut().unwrap().iter_mut().step_by(7) {
        t.swap(0, 1);
    }
    let n = raw.cells.len();
    raw.cell_fields.push(tetcast::io::RawField {
        name: "c3".into(),
        components: 3,
        values: (0..n * 3).map(|i| i as f64).collect(),
    });
    let a = Mesh::from_raw(raw.clone()).unwrap();
    let (b, perm) = Mesh::from_raw_reordered(raw).unwrap();
    b.sanity_check().unwrap();
    assert_eq!(a.report().inverted_fixed, b.report().inverted_fixed);
    assert_eq!(a.report().inverted_fixed, n.div_ceil(7));
    assert_eq!(a.adjacency().boundary.len(), b.adjacency().boundary.len());
    assert_eq!(a.is_convex(), b.is_convex());
    // Same geometry per tet, fields follow their points and cells.
    let (fa, fb) = (a.field("f").unwrap(), b.field("f").unwrap());
    let (ca, cb) = (a.field("c3").unwrap(), b.field("c3").unwrap());
    for (old, &new) in perm.tet_new_of_old.iter().enumerate() {
        let mut pa = a.tet_points(old as u32);
        let mut pb = b.tet_points(new);
        let key = |p: &glam::DVec3| (p.x, p.y, p.z);
        pa.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
        pb.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
        assert_eq!(pa, pb, "tet {old}");
        let (o, w) = (old * 3, new as usize * 3);
        assert_eq!(ca.values[o..o + 3], cb.values[w..w + 3]);
    }
    for (old, &new) in perm.point_new_of_old.iter().enumerate() {
        assert_eq!(fa.values[old], fb.values[new as usize]);
    }
    // A solver's input-order values, converted for the reordered mesh.
    assert_eq!(perm.point_values(&fa.values, 1), fb.values);
    assert_eq!(perm.cell_values(&ca.values, 3), cb.values);
    let short = perm.cell_values(&ca.values[1..], 3);
    assert_eq!(short, ca.values[1..]);
    // Neighbours are close in memory.
    let mean_gap = |m: &Mesh| {
        let nb = &m.adjacency().neighbors;
        let (s, c) = nb
            .iter()
            .enumerate()
            .flat_map(|(t, x)| x.iter().map(move |&v| (t, v)))
            .filter(|&(_, v)| v != tetcast::mesh::BOUNDARY)
            .fold((0.0, 0.0), |(s, c), (t, v)| {
                (s + ((v >> 2) as f64 - t as f64).abs(), c + 1.0)
            });
        s / c
    };
    assert!(mean_gap(&b) * 10.0 < mean_gap(&a));
    let scene = Scene::from_json_str(
        r#"{"image":{"width":40,"height":32},"camera":{"projection":"perspective","eye":[3.6,-3.0,2.4],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30},"field":"f","transfer_function":{"points":[[0,0,0,1,0],[0.5,0,1,0,0.4],[1.1,1,0,0,0.9]],"unit_distance":0.3}}"#,
    )
    .unwrap();
    assert!(assert_same_image(&a, &b, &scene, "grid") > 0.1);
}

#[test]
fn from_raw_reordered_errors_name_input_ids() {
    use tetcast::io::{RawField, RawMesh};
    // Three tets on one face, listed among valid tets far away so that reordering moves them.
    let mut spec = GridSpec::with_tets(3_000);
    spec.shuffle = true;
    let mut raw = jittered_grid(&spec).unwrap();
    let base = raw.points.len() as u32;
    raw.points.extend([
        [10.0, 0.0, 0.0],
        [11.0, 0.0, 0.0],
        [10.0, 1.0, 0.0],
        [10.0, 0.0, 1.0],
        [10.0, 0.0, -1.0],
        [10.2, 0.2, 2.0],
    ]);
    let b = base;
    let bad = [
        [b, b + 1, b + 2, b + 3],
        [b, b + 2, b + 1, b + 4],
        [b, b + 1, b + 2, b + 5],
    ];
    for (k, t) in bad.into_iter().enumerate() {
        raw.cells.tets_mut().unwrap().insert(17 + 100 * k, t);
    }
    let plain = Mesh::from_raw(raw.clone()).unwrap_err().to_string();
    let re = Mesh::from_raw_reordered(raw.clone())
        .unwrap_err()
        .to_string();
    assert_eq!(plain, re);
    // (The cell field now has 3 values too few: the mesh error comes first, as in from_raw.)
    assert!(re.contains("tets [17, 117, 217]"), "{re}");
    assert!(
        re.contains(&format!("[{}, {}, {}]", b, b + 1, b + 2)),
        "{re}"
    );
    // Input checks and field checks name input ids too.
    let mut r2 = raw.clone();
    r2.cells.tets_mut().unwrap().truncate(16);
    r2.cells.tets_mut().unwrap().push([0, 1, 1, 2]);
    let e = Mesh::from_raw_reordered(r2).unwrap_err().to_string();
    assert!(e.contains("first tet 16"), "{e}");
    let mut r3 = RawMesh {
        cells: tetcast::io::Cells::from_tets(raw.cells.tets().unwrap()[..16].to_vec()),
        cell_fields: Vec::new(),
        point_fields: Vec::new(),
        ..raw.clone()
    };
    let mut vals = vec![0.0; r3.points.len()];
    vals[5] = f64::NAN;
    r3.point_fields.push(RawField {
        name: "g".into(),
        components: 1,
        values: vals,
    });
    // A NaN in a field is stored (it is an error only when that field is rendered), and
    // both builds report it at the input id.
    let (m, _) = Mesh::from_raw_reordered(r3.clone()).unwrap();
    let nf = m.field("g").unwrap().non_finite.unwrap();
    assert_eq!((nf.count, nf.first_tuple), (1, 5));
    let plain = Mesh::from_raw(r3).unwrap();
    assert_eq!(plain.field("g").unwrap().non_finite, Some(nf));
}

#[test]
fn several_non_manifold_faces_report_the_same_first_face() {
    // Two triples of tets on one face each. Set B has the smaller input ids but lies where
    // Morton order puts it last, so the reordered build meets set A first and must still
    // report B's face, as the plain build does.
    let mut spec = GridSpec::with_tets(2_000);
    spec.shuffle = true;
    let mut raw = jittered_grid(&spec).unwrap();
    raw.point_fields.clear();
    raw.cell_fields.clear();
    let fan = |x: f64| {
        [
            [x, 0.0, 0.0],
            [x + 1.0, 0.0, 0.0],
            [x, 1.0, 0.0],
            [x, 0.0, 1.0],
            [x, 0.0, -1.0],
            [x + 0.2, 0.2, 2.0],
        ]
    };
    let b = raw.points.len() as u32;
    raw.points.extend(fan(20.0)); // set B: ids b .. b+5
    raw.points.extend(fan(-20.0)); // set A: ids b+6 .. b+11
    for base in [b + 6, b] {
        raw.cells.tets_mut().unwrap().extend([
            [base, base + 1, base + 2, base + 3],
            [base, base + 2, base + 1, base + 4],
            [base, base + 1, base + 2, base + 5],
        ]);
    }
    let n = raw.cells.len() as u32;
    let plain = Mesh::from_raw(raw.clone()).unwrap_err().to_string();
    let re = Mesh::from_raw_reordered(raw).unwrap_err().to_string();
    assert_eq!(plain, re);
    assert!(
        re.contains("2 faces are shared by three or more tets"),
        "{re}"
    );
    assert!(
        re.contains(&format!("[{}, {}, {}]", b, b + 1, b + 2)),
        "{re}"
    );
    assert!(
        re.contains(&format!("tets [{}, {}, {}]", n - 3, n - 2, n - 1)),
        "{re}"
    );
}

#[test]
fn flat_tets_render_the_same_in_morton_order() {
    // A square ABCD between apexes E (above) and F (below), split along AC above and BD
    // below: the exactly flat tet ABCD joins the two triangulations of the square. Its
    // orientation comes from its neighbours, in an order that depends on storage; the image
    // must not. 27 copies (with other diagonals too), stored in a scrambled order.
    let mut points: Vec<[f64; 3]> = Vec::new();
    let mut tets: Vec<[u32; 4]> = Vec::new();
    for k in 0..27u32 {
        let o = [
            (k % 3) as f64 * 2.5,
            ((k / 3) % 3) as f64 * 2.5,
            (k / 9) as f64 * 2.5,
        ];
        let b = points.len() as u32;
        for p in [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.4, 0.6, 1.0],
            [0.6, 0.3, -1.0],
        ] {
            points.push([o[0] + p[0], o[1] + p[1], o[2] + p[2]]);
        }
        let (a, bb, c, d, e, f) = (b, b + 1, b + 2, b + 3, b + 4, b + 5);
        let mut t = vec![
            [a, bb, c, e],
            [a, c, d, e],
            [a, bb, d, f],
            [bb, c, d, f],
            [a, bb, c, d],
        ];
        if k % 2 == 1 {
            t[4] = [bb, a, d, c]; // the flat tet listed with the other vertex order
        }
        t.rotate_left((k % 5) as usize);
        tets.extend(t);
    }
    let n = tets.len();
    let perm: Vec<usize> = (0..n).map(|i| (i * 37) % n).collect();
    let tets: Vec<[u32; 4]> = perm.iter().map(|&i| tets[i]).collect();
    let values: Vec<f64> = points
        .iter()
        .map(|p| 0.1 * (p[0] + 2.0 * p[1] + 3.0 * p[2]) + 0.5)
        .collect();
    let raw = tetcast::io::RawMesh {
        points,
        cells: tets.into(),
        point_fields: vec![tetcast::io::RawField {
            name: "f".into(),
            components: 1,
            values,
        }],
        cell_fields: Vec::new(),
        ..Default::default()
    };
    let a = Mesh::from_raw(raw.clone()).unwrap();
    let (b, _) = Mesh::from_raw_reordered(raw).unwrap();
    assert_eq!(a.report().zero_volume, 27);
    assert_eq!(b.report().zero_volume, 27);
    assert!(!a.is_convex() && !b.is_convex());
    for cam in [
        r#"{"projection":"perspective","eye":[12,-9,7],"target":[3,3,2.5],"up":[0,0,1],"fov_y_deg":40}"#,
        // Rays inside the squares' planes z = 0, 2.5, 5.
        r#"{"projection":"orthographic","eye":[3,-10,2.5],"target":[3,3,2.5],"up":[0,0,1],"height":8}"#,
    ] {
        let scene = Scene::from_json_str(&format!(
            r#"{{"image":{{"width":64,"height":48}},"camera":{cam},"field":"f","transfer_function":{{"points":[[0,0,0,1,0.2],[0.8,0,1,0,0.4],[1.6,1,0,0,0.9]],"unit_distance":1.0}}}}"#
        ))
        .unwrap();
        assert!(assert_same_image(&a, &b, &scene, cam) > 0.05);
    }
}

#[test]
fn sliver_meshes_render_the_same_in_morton_order() {
    // fTetWild meshes with hundreds of near-zero-volume slivers (and 3 inverted tets).
    for name in ["torus_tw", "torus_ftw"] {
        let raw = tetcast::io::read_mesh(format!("meshes/{name}.vtu").as_ref()).unwrap();
        let a = Mesh::from_raw(raw.clone()).unwrap();
        let (b, _) = Mesh::from_raw_reordered(raw).unwrap();
        assert!(a.report().near_zero_volume > 200, "{name}");
        assert_eq!(a.report().near_zero_volume, b.report().near_zero_volume);
        assert_eq!(a.report().inconsistent_faces, 0);
        assert_eq!(b.report().inconsistent_faces, 0);
        let text = std::fs::read_to_string(format!("meshes/{name}.scene.json")).unwrap();
        let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
        json["image"] = serde_json::json!({"width": 96, "height": 72});
        let scene = Scene::from_json_str(&json.to_string()).unwrap();
        assert!(assert_same_image(&a, &b, &scene, name) > 0.05);
    }
}
