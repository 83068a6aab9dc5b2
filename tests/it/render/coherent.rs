//! Time coherence: a frame's walks recorded once and replayed for later field values
//! (`tetcast::traverse::coherent`). Every replayed image must be the uncached image bit for
//! bit (non-convex torus, camera outside and inside, point and cell fields, DVR, MIP, iso,
//! early termination that stopped the recording frame's rays); every change that changes
//! the walk (camera, image size, clipping, association, topology) must not replay; a record
//! over its memory limit falls back to walking, reported.

use tetcast::render::{render, RenderOptions, RenderOutput, WalkCacheUse, WalkCaching};
use tetcast::scene::Scene;
use tetcast::Mesh;

const OUTSIDE: &str = r#"{"projection":"perspective","eye":[4.068,-3.39,2.712],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30}"#;
/// In the tube (radius 0.4 about the unit circle), looking along it: rays leave the tube
/// and enter it again.
const INSIDE: &str = r#"{"projection":"perspective","eye":[1.02,0.03,0.05],"target":[0.3,1.0,0.0],"up":[0,0,1],"fov_y_deg":70}"#;

/// The committed torus (non-convex) with its point field "f" and a cell field "c".
fn torus() -> Mesh {
    let raw = tetcast::io::read_mesh("meshes/torus_8k.vtu".as_ref()).unwrap();
    let mut mesh = Mesh::from_raw(raw).unwrap();
    assert!(!mesh.is_convex());
    let c = cell_values(&mesh, 0);
    mesh.add_cell_field("c", 1, &c).unwrap();
    mesh
}

/// Step `k` of a changing point field: the committed field, scaled and waved.
fn point_values(mesh: &Mesh, k: usize) -> Vec<f64> {
    let f = &mesh.field("f").unwrap().values;
    let p = mesh.points();
    f.iter()
        .zip(p)
        .map(|(v, x)| v * (1.0 + 0.15 * k as f64) + 0.2 * (3.0 * x.x + k as f64).sin())
        .collect()
}

/// Step `k` of a changing cell field: a wave over the tets' centroids.
fn cell_values(mesh: &Mesh, k: usize) -> Vec<f64> {
    let p = mesh.points();
    mesh.tets()
        .iter()
        .map(|t| {
            let c = t.iter().map(|&i| p[i as usize]).sum::<glam::DVec3>() / 4.0;
            0.55 + 0.45 * (2.0 * c.x - 1.5 * c.y + k as f64).sin()
        })
        .collect()
}

/// The torus scene at `w`×`h` with `camera`, field `field` and the keys of `extra`.
fn scene(w: u32, h: u32, camera: &str, field: &str, extra: serde_json::Value) -> Scene {
    let text = std::fs::read_to_string("meshes/torus_8k.scene.json").unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["image"] = serde_json::json!({"width": w, "height": h});
    json["camera"] = serde_json::from_str(camera).unwrap();
    json["field"] = serde_json::json!(field);
    for (k, v) in extra.as_object().unwrap() {
        json[k] = v.clone();
    }
    Scene::from_json_str(&json.to_string()).unwrap()
}

fn opts(caching: WalkCaching) -> RenderOptions<'static> {
    RenderOptions {
        walk_cache: caching,
        ..Default::default()
    }
}

fn draw(mesh: &Mesh, scene: &Scene, caching: WalkCaching) -> RenderOutput {
    let out = render(mesh, scene, &opts(caching)).unwrap();
    assert_eq!(out.stats.lost_rays, 0);
    out
}

/// Bit equality of two renders' pixels and values.
fn assert_same(a: &RenderOutput, b: &RenderOutput, what: &str) {
    assert_eq!(a.image.pixels.len(), b.image.pixels.len(), "{what}");
    let bits = |o: &RenderOutput| -> Vec<u32> {
        o.image
            .pixels
            .iter()
            .flat_map(|p| p.map(f32::to_bits))
            .chain(o.values.iter().flatten().map(|v| v.to_bits()))
            .collect()
    };
    let (x, y) = (bits(a), bits(b));
    let differ = x.iter().zip(&y).filter(|(p, q)| p != q).count();
    assert!(
        differ == 0 && x.len() == y.len(),
        "{what}: {differ} of {} words differ",
        x.len()
    );
}

/// Render steps 0..4 of a changing field with the cache (recorded on step 0) and without;
/// returns the uncached outputs.
fn steps(
    mesh: &mut Mesh,
    scene: &Scene,
    field: &str,
    values: impl Fn(&Mesh, usize) -> Vec<f64>,
    what: &str,
) -> Vec<RenderOutput> {
    let mut plain = Vec::new();
    for k in 0..4 {
        let v = values(mesh, k);
        mesh.replace_field_values(field, &v).unwrap();
        let cached = draw(mesh, scene, WalkCaching::Always);
        let want = draw(mesh, scene, WalkCaching::Off);
        assert_eq!(want.walk_cache, WalkCacheUse::None);
        match (k, cached.walk_cache) {
            (0, WalkCacheUse::Recorded { bytes, segments }) => {
                assert!(
                    segments > 0 && bytes >= segments * 40,
                    "{what}: {bytes} {segments}"
                )
            }
            (1.., WalkCacheUse::Replayed { .. }) => {}
            (_, u) => panic!("{what}: step {k}: {u:?}"),
        }
        assert_same(&cached, &want, &format!("{what}, step {k}"));
        plain.push(want);
    }
    // The field did change the image.
    assert_ne!(plain[0].image.pixels, plain[3].image.pixels, "{what}");
    plain
}

#[test]
fn replayed_steps_are_the_walked_images_bit_for_bit() {
    let modes = [
        ("dvr", serde_json::json!({})),
        ("mip", serde_json::json!({"mode": "mip"})),
        ("iso", serde_json::json!({"mode": "iso", "isovalue": 0.5})),
        (
            "dvr preintegrated",
            serde_json::json!({"integrator": "preintegrated"}),
        ),
    ];
    for cam in [OUTSIDE, INSIDE] {
        for (name, extra) in &modes {
            let mut mesh = torus();
            let s = scene(48, 40, cam, "f", extra.clone());
            steps(
                &mut mesh,
                &s,
                "f",
                point_values,
                &format!("point {name} {cam}"),
            );
        }
        let mut mesh = torus();
        let s = scene(48, 40, cam, "c", serde_json::json!({}));
        steps(&mut mesh, &s, "c", cell_values, &format!("cell dvr {cam}"));
        let mut mesh = torus();
        let s = scene(48, 40, cam, "c", serde_json::json!({"mode": "mip"}));
        steps(&mut mesh, &s, "c", cell_values, &format!("cell mip {cam}"));
    }
}

#[test]
fn a_later_step_sees_past_where_the_recording_frame_stopped() {
    // Step 0 is nearly opaque: its rays stop early (early termination at 0.9). Later steps
    // are nearly transparent: their rays go on past the recording frame's stops.
    let opaque = |m: &Mesh, k: usize| -> Vec<f64> {
        let f = &m.field("f").unwrap().values;
        let scale = if k == 0 { 1.0 } else { 0.12 };
        f.iter().map(|v| v * scale + 0.05 * k as f64).collect()
    };
    let tf = serde_json::json!({
        "color": [[0.0, 0.2, 0.4, 0.9], [1.2, 1.0, 0.5, 0.1]],
        "opacity": [[0.0, 0.0], [0.1, 0.0], [0.3, 0.95], [1.2, 1.0]],
        "unit_distance": 0.05
    });
    for cam in [OUTSIDE, INSIDE] {
        let mut mesh = torus();
        let s = scene(
            40,
            32,
            cam,
            "f",
            serde_json::json!({"transfer_function": tf, "early_termination": 0.9}),
        );
        let plain = steps(
            &mut mesh,
            &s,
            "f",
            opaque,
            &format!("early termination {cam}"),
        );
        // The uncached walks of the later steps cross more tets than the first's.
        assert!(
            plain[1].stats.crossings > plain[0].stats.crossings * 3 / 2,
            "{cam}: {} vs {}",
            plain[1].stats.crossings,
            plain[0].stats.crossings
        );
    }
}

/// Render with the cache after a step recorded with `base`; the use must be `want`.
fn after(mesh: &Mesh, base: &Scene, changed: &Scene, want: fn(&WalkCacheUse) -> bool, what: &str) {
    draw(mesh, base, WalkCaching::Always);
    assert!(matches!(
        draw(mesh, base, WalkCaching::Always).walk_cache,
        WalkCacheUse::Replayed { .. }
    ));
    let got = draw(mesh, changed, WalkCaching::Always);
    assert!(want(&got.walk_cache), "{what}: {:?}", got.walk_cache);
    assert_same(&got, &draw(mesh, changed, WalkCaching::Off), what);
}

#[test]
fn any_change_of_the_walk_is_not_replayed() {
    let mut mesh = torus();
    let base = scene(40, 32, OUTSIDE, "f", serde_json::json!({}));
    let recorded = |u: &WalkCacheUse| matches!(u, WalkCacheUse::Recorded { .. });
    // The camera moves a little.
    let moved = r#"{"projection":"perspective","eye":[4.068,-3.39,2.7125],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30}"#;
    let other = scene(40, 32, moved, "f", serde_json::json!({}));
    after(&mesh, &base, &other, recorded, "camera");
    // Its field of view.
    let wider = scene(
        40,
        32,
        &OUTSIDE.replace("30}", "31}"),
        "f",
        serde_json::json!({}),
    );
    after(&mesh, &base, &wider, recorded, "fov");
    // The image size.
    after(
        &mesh,
        &base,
        &scene(41, 32, OUTSIDE, "f", serde_json::json!({})),
        recorded,
        "size",
    );
    // A clip plane: not replayed (the cache does not apply).
    let clipped = scene(
        40,
        32,
        OUTSIDE,
        "f",
        serde_json::json!({"clip_planes": [{"origin": [0.2, 0, 0], "normal": [1, 0, 0]}]}),
    );
    after(
        &mesh,
        &base,
        &clipped,
        |u| *u == WalkCacheUse::NotApplicable,
        "clip",
    );
    // The association: a cell field with the same camera.
    let cell = scene(40, 32, OUTSIDE, "c", serde_json::json!({}));
    after(&mesh, &base, &cell, recorded, "association");
    // Several rays per pixel: walked.
    let spp = scene(
        40,
        32,
        OUTSIDE,
        "f",
        serde_json::json!({"samples_per_pixel": 4}),
    );
    after(
        &mesh,
        &base,
        &spp,
        |u| *u == WalkCacheUse::NotApplicable,
        "spp",
    );
    // The topology: another mesh (half the tets) keeps nothing of this one's record, even
    // with the same camera and the field's values.
    draw(&mesh, &base, WalkCaching::Always);
    let half: Vec<[u32; 4]> = mesh.tets().iter().step_by(2).copied().collect();
    let pts: Vec<[f64; 3]> = mesh.points().iter().map(|p| p.to_array()).collect();
    let mut other = Mesh::from_arrays(&pts, &half).unwrap();
    let f = mesh.field("f").unwrap().values.clone();
    other.add_point_field("f", 1, &f).unwrap();
    let got = draw(&other, &base, WalkCaching::Always);
    assert!(recorded(&got.walk_cache), "topology: {:?}", got.walk_cache);
    assert_same(&got, &draw(&other, &base, WalkCaching::Off), "topology");
    // And the first mesh, back with its camera, replays its own record again once made.
    let got = new_step(&mut mesh, 2, &base, WalkCaching::Always, "back");
    assert!(
        matches!(got.walk_cache, WalkCacheUse::Replayed { .. }),
        "{:?}",
        got.walk_cache
    );
}

/// Step `k`'s values swapped into `mesh`, drawn under `caching`, checked equal to the walked
/// frame (`what` names the case), returned.
fn new_step(
    mesh: &mut Mesh,
    k: usize,
    s: &Scene,
    caching: WalkCaching,
    what: &str,
) -> RenderOutput {
    let v = point_values(mesh, k);
    mesh.replace_field_values("f", &v).unwrap();
    let got = draw(mesh, s, caching);
    assert_same(&got, &draw(mesh, s, WalkCaching::Off), what);
    got
}

#[test]
fn automatic_caching_records_the_second_step_and_replays_the_third() {
    let mut mesh = torus();
    let s = scene(40, 32, INSIDE, "f", serde_json::json!({}));
    // The same values rendered again (another look at one step) record nothing: those
    // frames walk, with their own counters.
    for _ in 0..3 {
        assert_eq!(
            draw(&mesh, &s, WalkCaching::Auto).walk_cache,
            WalkCacheUse::None
        );
    }
    let uses: Vec<_> = (0..4)
        .map(|k| new_step(&mut mesh, k, &s, WalkCaching::Auto, &format!("step {k}")).walk_cache)
        .collect();
    // The first new values after those frames record; the steps after replay.
    assert!(matches!(uses[0], WalkCacheUse::Recorded { .. }), "{uses:?}");
    assert!(matches!(uses[1], WalkCacheUse::Replayed { .. }), "{uses:?}");
    assert!(matches!(uses[2], WalkCacheUse::Replayed { .. }), "{uses:?}");
    assert!(matches!(uses[3], WalkCacheUse::Replayed { .. }), "{uses:?}");
    // A new camera is a first frame again: nothing recorded until its values change.
    let other = scene(40, 32, OUTSIDE, "f", serde_json::json!({}));
    assert_eq!(
        draw(&mesh, &other, WalkCaching::Auto).walk_cache,
        WalkCacheUse::None
    );
    let got = new_step(&mut mesh, 5, &other, WalkCaching::Auto, "other camera");
    assert!(
        matches!(got.walk_cache, WalkCacheUse::Recorded { .. }),
        "{:?}",
        got.walk_cache
    );
}

#[test]
fn a_record_over_its_limit_falls_back_to_walking() {
    let mut mesh = torus();
    let s = scene(40, 32, OUTSIDE, "f", serde_json::json!({}));
    let tiny = RenderOptions {
        walk_cache: WalkCaching::Always,
        walk_cache_limit: Some(20_000),
        ..Default::default()
    };
    for k in 0..3 {
        let v = point_values(&mesh, k);
        mesh.replace_field_values("f", &v).unwrap();
        let got = render(&mesh, &s, &tiny).unwrap();
        assert_eq!(
            got.walk_cache,
            WalkCacheUse::OverBudget { limit: 20_000 },
            "step {k}"
        );
        assert_same(
            &got,
            &draw(&mesh, &s, WalkCaching::Off),
            &format!("step {k}"),
        );
    }
    // A limit that fits records.
    let roomy = RenderOptions {
        walk_cache_limit: Some(1 << 30),
        ..tiny
    };
    let got = render(&mesh, &s, &roomy).unwrap();
    assert!(
        matches!(got.walk_cache, WalkCacheUse::Recorded { .. }),
        "{:?}",
        got.walk_cache
    );
}

/// The command line: a series of 4 steps records step 0's walks and replays the others
/// (`--stats` says which), each frame byte for byte the frame of that step rendered alone
/// (walked); a selection of 3 steps walks every step.
#[test]
fn a_series_of_four_steps_records_once_and_draws_what_walking_draws() {
    use crate::common::bin::{expect_ok, repo, run, stdout, Scratch};
    use crate::common::images::png_rgba;
    let d = Scratch::new("coherent-cli");
    let raw = tetcast::io::read_mesh(std::path::Path::new(&repo("meshes/sphere_5k.vtu"))).unwrap();
    let enc = tetcast::io::vtu_write::VtuEncoding::Ascii;
    let mut list = String::new();
    for k in 0..4 {
        let mut step = raw.clone();
        for (i, v) in step.point_fields[0].values.iter_mut().enumerate() {
            *v = *v * (1.0 + 0.1 * k as f64) + 0.05 * ((i % 7) as f64) * k as f64;
        }
        tetcast::io::vtu_write::write_vtu(&d.path(&format!("s{k}.vtu")), &step, enc).unwrap();
        list.push_str(&format!("<DataSet timestep=\"{k}\" file=\"s{k}.vtu\"/>\n"));
    }
    std::fs::write(
        d.path("s.pvd"),
        format!("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\"><Collection>\n{list}</Collection></VTKFile>\n"),
    )
    .unwrap();
    let scene = repo("meshes/sphere_5k.scene.json");
    let pvd = d.arg("s.pvd");
    let out = run(&[
        "render",
        &pvd,
        "--scene",
        &scene,
        "--stats",
        "-q",
        "-o",
        &d.arg("f_%d.png"),
    ]);
    expect_ok(&out);
    let text = stdout(&out);
    assert_eq!(text.matches("walks recorded").count(), 1, "{text}");
    assert_eq!(text.matches("walks replayed").count(), 3, "{text}");
    for k in 0..4 {
        let one = run(&[
            "render",
            &pvd,
            "--scene",
            &scene,
            "-q",
            "--steps",
            &k.to_string(),
            "-o",
            &d.arg("g_%d.png"),
        ]);
        expect_ok(&one);
        assert_eq!(
            png_rgba(&d.path(&format!("f_{k}.png"))),
            png_rgba(&d.path(&format!("g_{k}.png"))),
            "step {k}"
        );
    }
    let out = run(&[
        "render",
        &pvd,
        "--scene",
        &scene,
        "--stats",
        "-q",
        "--steps",
        "0:3",
        "-o",
        &d.arg("h_%d.png"),
    ]);
    expect_ok(&out);
    assert!(!stdout(&out).contains("walks"), "{}", stdout(&out));
}
