//! The distributed render (per-ray fragments of each rank's cells, composited in `t` order)
//! against the single-process render of the whole mesh: every mode, values and depth, on
//! non-convex meshes split into pieces a ray crosses in interleaved order (slabs, and tets
//! dealt to ranks at random), 1 to 8 ranks (threads of this process: `LocalRanks`), rays
//! exactly through the grid's vertices, edges and faces on the piece boundaries, clipping
//! with a cap, an opaque surface, a camera inside the mesh; errors on one rank reach all.

use crate::common;

use tetcast::distributed::partition::{slab_owners, split_by_owner};
use tetcast::distributed::{Distributed, LocalRanks};
use tetcast::render::{render, RenderOptions, RenderOutput};
use tetcast::scene::Scene;
use tetcast::Mesh;

fn mesh(name: &str) -> Mesh {
    let raw =
        tetcast::io::read_mesh(&common::bin::root().join(format!("meshes/{name}.vtu"))).unwrap();
    Mesh::from_raw_reordered(raw).unwrap().0
}

/// A committed scene at `size`², with `edit` applied to its JSON.
fn scene(path: &str, size: u32, edit: impl Fn(&mut serde_json::Value)) -> Scene {
    let p = common::bin::root().join(path);
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    v["image"] = serde_json::json!({"width": size, "height": size});
    edit(&mut v);
    tetcast::scene::file::from_json_str_in(&v.to_string(), p.parent()).unwrap()
}

fn no_et(v: &mut serde_json::Value) {
    v["early_termination"] = serde_json::json!(1.0);
}

/// Per-tet gradients instead of smooth (vertex) ones (the scenes' iso and shaded modes ask
/// for smooth ones: those are completed across ranks at piece boundaries; both are tested).
fn per_tet_gradients(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.remove("gradient");
            m.values_mut().for_each(per_tet_gradients);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(per_tet_gradients),
        _ => {}
    }
}

/// Tets dealt to `parts` ranks by a hash of their index: pieces of single tets, a ray
/// crosses the ranks in every order.
fn random_owners(n: usize, parts: u32, seed: u64) -> Vec<u32> {
    let mut r = common::Rng(seed);
    (0..n)
        .map(|_| (r.next_u64() % parts as u64) as u32)
        .collect()
}

fn distributed(
    pieces: &[Option<Mesh>],
    scene: &Scene,
    depth: bool,
) -> tetcast::Result<RenderOutput> {
    let outs = LocalRanks::run(pieces.len(), |c| {
        use tetcast::distributed::Communicator;
        let part = Distributed {
            comm: c,
            local: pieces[c.rank()].as_ref(),
        };
        render(
            &part,
            scene,
            &RenderOptions {
                depth,
                ..Default::default()
            },
        )
    });
    let mut first = None;
    for o in outs {
        let o = o?;
        if first.is_none() {
            first = Some(o.output.expect("rank 0 has the image"));
        }
    }
    Ok(first.unwrap())
}

/// Largest differences: colour (absolute), values and depth (relative to 1 + |x|); NaN
/// must be NaN in both.
struct Diff {
    rgba: f64,
    value: f64,
    depth: f64,
}

fn diff(a: &RenderOutput, b: &RenderOutput) -> Diff {
    let rgba = a
        .image
        .pixels
        .iter()
        .zip(&b.image.pixels)
        .flat_map(|(x, y)| (0..4).map(move |k| (x[k] as f64 - y[k] as f64).abs()))
        .fold(0.0, f64::max);
    let rel = |x: &Option<Vec<f32>>, y: &Option<Vec<f32>>, what: &str| -> f64 {
        match (x, y) {
            (None, None) => 0.0,
            (Some(x), Some(y)) => x
                .iter()
                .zip(y)
                .map(|(&p, &q)| {
                    assert_eq!(p.is_nan(), q.is_nan(), "{what}: NaN in one image only");
                    if p.is_nan() {
                        0.0
                    } else {
                        (p as f64 - q as f64).abs() / (1.0 + (p as f64).abs())
                    }
                })
                .fold(0.0, f64::max),
            _ => panic!("{what} in one render only"),
        }
    };
    Diff {
        rgba,
        value: rel(&a.values, &b.values, "values"),
        depth: rel(&a.depth, &b.depth, "depth"),
    }
}

fn check(whole: &Mesh, owners: &[u32], parts: u32, s: &Scene, depth: bool, what: &str) -> Diff {
    let pieces = split_by_owner(whole, owners, parts).unwrap();
    let single = render(
        whole,
        s,
        &RenderOptions {
            depth,
            ..Default::default()
        },
    )
    .unwrap();
    let d = distributed(&pieces, s, depth).unwrap();
    let e = diff(&single, &d);
    assert!(
        e.rgba <= 1e-5 && e.value <= 1e-5 && e.depth <= 1e-5,
        "{what}: rgba {:.2e}, values {:.2e}, depth {:.2e} (limit 1e-5)",
        e.rgba,
        e.value,
        e.depth
    );
    assert!(
        single.image.pixels.iter().any(|p| p[3] > 0.05),
        "{what}: the reference image is empty (the test would prove nothing)"
    );
    e
}

#[test]
fn every_mode_equals_the_single_process_render() {
    let m = mesh("torus_8k");
    let slabs = slab_owners(&m, 0, 7, 3);
    let random = random_owners(m.num_tets(), 4, 7);
    let mut worst: f64 = 0.0;
    for mode in ["dvr", "mip", "average", "xray", "iso", "iso_dvr", "shaded"] {
        let s = scene(&format!("docs/scenes/torus_8k.{mode}.json"), 48, no_et);
        let flat = scene(&format!("docs/scenes/torus_8k.{mode}.json"), 48, |v| {
            no_et(v);
            per_tet_gradients(v);
        });
        check(
            &m,
            &random,
            4,
            &flat,
            false,
            &format!("{mode} (per-tet gradients), random on 4 ranks"),
        );
        let depth = matches!(mode, "dvr" | "iso_dvr" | "shaded");
        let a = check(
            &m,
            &slabs,
            3,
            &s,
            depth,
            &format!("{mode}, 7 slabs on 3 ranks"),
        );
        let b = check(
            &m,
            &random,
            4,
            &s,
            depth,
            &format!("{mode}, random on 4 ranks"),
        );
        worst = worst.max(a.rgba).max(b.rgba).max(a.value).max(b.value);
    }
    eprintln!("every mode: worst difference {worst:.2e}");
}

#[test]
fn one_to_eight_ranks_on_non_convex_meshes() {
    for name in ["two_spheres", "cavity"] {
        let m = mesh(name);
        let s = scene(&format!("meshes/{name}.scene.json"), 40, no_et);
        for parts in 1..=8u32 {
            let o = slab_owners(&m, 1, 2 * parts + 1, parts);
            check(
                &m,
                &o,
                parts,
                &s,
                true,
                &format!("{name}: slabs on {parts} ranks"),
            );
        }
        let o = random_owners(m.num_tets(), 8, 3);
        check(&m, &o, 8, &s, true, &format!("{name}: random on 8 ranks"));
    }
}

/// A Kuhn grid with a hole, seen along its axes by an orthographic camera whose rays pass
/// exactly through grid vertices, edges and faces, cut into slabs on grid planes: rays run
/// inside the faces between pieces.
#[test]
fn rays_on_vertices_edges_and_piece_faces() {
    let (pts, tets) = common::kuhn_grid((6, 6, 6), 1.0 / 6.0, glam::DVec3::ZERO, |i, j, k| {
        !((2..4).contains(&i) && (2..4).contains(&j)) || k < 2
    });
    let mut m = Mesh::from_arrays(&pts, &tets).unwrap();
    let f = common::smooth_field(&pts);
    m.set_input_field("f", tetcast::mesh::Association::Point, 1, &f)
        .unwrap();
    let tf = common::test_tf();
    for (cam, axis) in [
        (
            r#"{"projection":"orthographic","eye":[0.5,0.5,3],"target":[0.5,0.5,0],"up":[0,1,0],"height":1.0}"#,
            0,
        ),
        (
            r#"{"projection":"orthographic","eye":[0.5,-3,0.5],"target":[0.5,0,0.5],"up":[0,0,1],"height":1.0}"#,
            1,
        ),
        (
            r#"{"projection":"perspective","eye":[0.5,0.5,0.6],"target":[0.9,0.1,0.1],"up":[0,0,1],"fov_y_deg":70}"#,
            2,
        ),
    ] {
        // 13 × 13 pixels over a height of 1: centres every 1/13 ... use 7 for vertices.
        for size in [7u32, 13] {
            let text = common::scene_json(size, size, cam, "f", &tf, "");
            let s = tetcast::scene::file::from_json_str(&text).unwrap();
            for parts in [2u32, 3] {
                let o = slab_owners(&m, axis, 6, parts);
                check(
                    &m,
                    &o,
                    parts,
                    &s,
                    true,
                    &format!("grid, camera {axis}, {size}², {parts} ranks"),
                );
            }
        }
    }
}

#[test]
fn clipping_cap_surfaces_and_an_inside_camera() {
    let m = mesh("body_in_flow");
    let o = random_owners(m.num_tets(), 3, 11);
    let s = scene("meshes/body_in_flow.scene.json", 48, no_et);
    check(&m, &o, 3, &s, true, "an opaque surface");
    let s = scene("meshes/body_in_flow.scene.json", 48, |v| {
        no_et(v);
        v["clip_planes"] =
            serde_json::json!([{"origin": [0.05, 0.0, 0.0], "normal": [0.3, 1.0, 0.2]}]);
        v["cap"] = serde_json::json!(true);
    });
    check(&m, &o, 3, &s, true, "a clip plane with a cap and a surface");
    let t = mesh("torus_8k");
    let o = slab_owners(&t, 0, 9, 4);
    let s = scene("meshes/torus_8k.scene.json", 40, |v| {
        no_et(v);
        v["camera"] = serde_json::json!({"projection": "perspective", "eye": [1.0, 0.0, 0.0],
            "target": [0.0, 1.0, 0.0], "up": [0, 0, 1], "fov_y_deg": 80});
    });
    check(&t, &o, 4, &s, true, "a camera inside the torus");
}

/// With early termination on, each rank integrates its whole part and compositing stops
/// after the fragment that passed the threshold: the difference is at most 1 − threshold.
#[test]
fn early_termination_after_compositing_is_bounded() {
    let m = mesh("sphere_5k");
    let s = scene("meshes/sphere_5k.scene.json", 40, |v| {
        v["early_termination"] = serde_json::json!(0.95);
        v["transfer_function"]["unit_distance"] = serde_json::json!(0.05);
    });
    let pieces = split_by_owner(&m, &slab_owners(&m, 0, 5, 3), 3).unwrap();
    let single = render(&m, &s, &RenderOptions::default()).unwrap();
    let d = distributed(&pieces, &s, false).unwrap();
    let e = diff(&single, &d);
    assert!(
        e.rgba <= 0.05 + 1e-6,
        "difference {:.3e} over 1 − 0.95",
        e.rgba
    );
    let saturated = single.image.pixels.iter().filter(|p| p[3] >= 0.95).count();
    assert!(
        saturated > 50,
        "{saturated} saturated pixels: the test needs some"
    );
}

#[test]
fn an_error_on_one_rank_is_an_error_on_all() {
    let m = mesh("sphere_5k");
    let s = scene("meshes/sphere_5k.scene.json", 16, no_et);
    let mut pieces = split_by_owner(&m, &slab_owners(&m, 0, 3, 3), 3).unwrap();
    // Rank 2's piece lacks the field.
    if let Some(p) = pieces[2].as_mut() {
        let n = p.input_counts().points;
        p.set_input_field("other", tetcast::mesh::Association::Point, 1, &vec![0.0; n])
            .unwrap();
    }
    let pieces2: Vec<Option<Mesh>> = pieces
        .into_iter()
        .enumerate()
        .map(|(i, p)| {
            if i == 2 {
                let p = p.unwrap();
                let pts: Vec<[f64; 3]> = p.points().iter().map(|x| x.to_array()).collect();
                Some(Mesh::from_arrays(&pts, p.tets()).unwrap())
            } else {
                p
            }
        })
        .collect();
    let outs = LocalRanks::run(3, |c| {
        use tetcast::distributed::Communicator;
        let part = Distributed {
            comm: c,
            local: pieces2[c.rank()].as_ref(),
        };
        render(&part, &s, &Default::default())
    });
    for (rank, o) in outs.iter().enumerate() {
        let e = o
            .as_ref()
            .err()
            .unwrap_or_else(|| panic!("rank {rank} succeeded"));
        let msg = e.to_string();
        if rank == 0 {
            assert!(msg.starts_with("rank 2: "), "rank 0 reports rank 2: {msg}");
            assert!(msg.contains('f'), "{msg}");
        }
        assert!(!msg.contains('\n'), "one line: {msg}");
    }
    // Several rays per pixel are refused on every rank.
    let mut s4 = s.clone();
    s4.samples_per_pixel = 4;
    let outs = LocalRanks::run(2, |c| {
        use tetcast::distributed::Communicator;
        let p = if c.rank() == 0 { Some(&m) } else { None };
        render(&Distributed { comm: c, local: p }, &s4, &Default::default())
    });
    assert!(outs.iter().all(|o| o.is_err()));
}

/// `tetcast generate --pieces N` writes N slab pieces and a `.pvtu`; read back, the pieces
/// render as the one-file grid of the same seed (within 1e-5), through the output rules.
#[test]
fn generate_writes_pieces_that_render_as_the_whole() {
    let dir = common::bin::Scratch::new("gen_pieces");
    let one = dir.arg("g.vtu");
    let many = dir.arg("g.pvtu");
    for (out, extra) in [(&one, None), (&many, Some("3"))] {
        let mut args = vec!["generate", "--tets", "3000", "-o", out.as_str()];
        if let Some(n) = extra {
            args.extend(["--pieces", n]);
        }
        let o = common::bin::run(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for k in 0..3 {
        assert!(dir.path(&format!("g_{k}.vtu")).exists(), "piece {k}");
    }
    let mut raws = Vec::new();
    for (p, png) in [(&one, "a.npy"), (&many, "b.npy")] {
        let o = common::bin::run(&[
            "render",
            p,
            "--size",
            "48x48",
            "-o",
            &dir.arg("x.png"),
            "--raw",
            &dir.arg(png),
            "--force",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        raws.push(common::images::npy_f32(
            &std::fs::read(dir.path(png)).unwrap(),
        ));
    }
    let d = raws[0]
        .iter()
        .zip(&raws[1])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(d <= 1e-5, "pieces differ from the whole by {d:.2e}");
    assert!(
        raws[0].iter().skip(3).step_by(4).any(|&a| a > 0.05),
        "empty image"
    );
    // Refused: --pieces without .pvtu, .pvtu without --pieces; a piece that would replace
    // an input is refused by the output rules.
    let (code, _, err) = common::bin::run_text(&[
        "generate",
        "--tets",
        "100",
        "--pieces",
        "2",
        "-o",
        &dir.arg("y.vtu"),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--pieces writes a .pvtu"), "{err}");
    let (code, _, _) =
        common::bin::run_text(&["generate", "--tets", "100", "-o", &dir.arg("y.pvtu")]);
    assert_eq!(code, 2);
    // A read-only piece is not replaced without --force, and then nothing is written.
    let before: Vec<Vec<u8>> = (0..3)
        .map(|k| std::fs::read(dir.path(&format!("g_{k}.vtu"))).unwrap())
        .collect();
    let p0 = dir.path("g_0.vtu");
    let mut perm = std::fs::metadata(&p0).unwrap().permissions();
    perm.set_readonly(true);
    std::fs::set_permissions(&p0, perm).unwrap();
    let (code, _, err) =
        common::bin::run_text(&["generate", "--tets", "200", "--pieces", "3", "-o", &many]);
    assert_eq!(code, 2, "a read-only piece: {err}");
    for (k, b) in before.iter().enumerate() {
        let now = std::fs::read(dir.path(&format!("g_{k}.vtu"))).unwrap();
        assert!(&now == b, "piece {k} replaced");
    }
}
