//! The error catalogue through the real binary, everything but the mesh files: bad paths
//! and extensions, bad scenes (unknown keys, bad values, bad JSON, invalid UTF-8, each named
//! by its JSON path and line), a field the mesh lacks, the committed sphere rendering
//! successfully, and a failed render keeping the existing output. Every error exits with
//! code 2 and prints exactly one line on stderr, starting with `tetcast: error:` and naming
//! the file and the place; "panicked" must appear nowhere. A failed render must not leave a
//! file at the output path nor touch an existing one. The shared machinery and the base
//! files are in `tests/common/catalogue.rs`.

use crate::common;

use common::bin::{list_dir, repo, run, Scratch};
use common::catalogue::*;
use common::images::png_size;

#[test]
fn paths_and_extensions() {
    let scratch = Scratch::new("catalogue-paths");
    let dir = scratch.dir("paths");
    let mut failures = Vec::new();
    let missing = dir.join("missing.vtu");
    let out = run(&["info", missing.to_str().unwrap_or("")]);
    if let Err(e) = check_error(&out, &["missing.vtu", "No such file"]) {
        failures.push(format!("missing file: {e}"));
    }
    let stl = dir.join("mesh.stl");
    std::fs::write(&stl, TET_VTU).expect("write");
    let out = run(&["info", stl.to_str().unwrap_or("")]);
    if let Err(e) = check_error(
        &out,
        &["mesh.stl", "unknown mesh file type", "supported: .vtu"],
    ) {
        failures.push(format!("unknown extension: {e}"));
    }
    // A missing scene file, and an output in a directory that does not exist.
    let mesh = dir.join("tet.vtu");
    std::fs::write(&mesh, TET_VTU).expect("write");
    let scene = dir.join("tet.scene.json");
    std::fs::write(&scene, SCENE).expect("write");
    let out = run(&[
        "render",
        mesh.to_str().unwrap_or(""),
        "--scene",
        dir.join("nosuch.json").to_str().unwrap_or(""),
        "-o",
        dir.join("x.png").to_str().unwrap_or(""),
    ]);
    if let Err(e) = check_error(&out, &["nosuch.json", "No such file"]) {
        failures.push(format!("missing scene: {e}"));
    }
    let deep = dir.join("no").join("such").join("dir").join("out.png");
    let out = run(&[
        "render",
        mesh.to_str().unwrap_or(""),
        "--scene",
        scene.to_str().unwrap_or(""),
        "-o",
        deep.to_str().unwrap_or(""),
    ]);
    if let Err(e) = check_error(&out, &["out.png"]) {
        failures.push(format!("output in a missing directory: {e}"));
    }
    assert_no_failures(failures);
}

/// Runs `render` with a good mesh and each scene; returns the failures.
fn run_scene_cases(cases: &[(&str, Vec<u8>, Vec<&str>)]) -> Vec<String> {
    let scratch = Scratch::new("catalogue-scene");
    let dir = scratch.dir("scenes");
    let mesh = dir.join("tet.vtu");
    std::fs::write(&mesh, TET_VTU).expect("write the mesh");
    let mut failures = Vec::new();
    for (name, text, expect) in cases {
        let file = format!("{name}.json");
        let scene = dir.join(&file);
        std::fs::write(&scene, text).expect("write the scene");
        let png = dir.join(format!("{name}.png"));
        let out = run(&[
            "render",
            mesh.to_str().unwrap_or(""),
            "--scene",
            scene.to_str().unwrap_or(""),
            "-o",
            png.to_str().unwrap_or(""),
        ]);
        let mut all = vec![file.as_str()];
        all.extend(expect.iter().copied());
        if let Err(e) = check_error(&out, &all) {
            failures.push(format!("[scene/{name}] {e}"));
        }
        if png.exists() {
            failures.push(format!("[scene/{name}] render left {}", png.display()));
        }
    }
    failures
}

#[test]
fn scene_errors() {
    let s = SCENE;
    let cam =
        r#""eye": [3, 0.5, 0.4], "target": [0.25, 0.25, 0.25], "up": [0, 0, 1], "fov_y_deg": 30"#;
    let cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        (
            "unknown-key",
            edit(
                s,
                "\"field\": \"f\",",
                "\"field\": \"f\", \"colour\": [1, 0, 0],",
            ),
            vec![
                "at colour",
                "unknown field `colour`",
                "expected one of",
                "line 4",
            ],
        ),
        (
            "unknown-nested-key",
            edit(s, "\"fov_y_deg\": 30", "\"fov_y_deg\": 30, \"zoom\": 2"),
            vec!["at camera.zoom", "unknown field `zoom`"],
        ),
        (
            "zero-image",
            edit(s, "\"width\": 16", "\"width\": 0"),
            vec!["at image", "width and height must be at least 1"],
        ),
        (
            "negative-image",
            edit(s, "\"height\": 16", "\"height\": -16"),
            vec!["at image.height", "line 2"],
        ),
        (
            "fov-0",
            edit(s, "\"fov_y_deg\": 30", "\"fov_y_deg\": 0"),
            vec!["at camera.fov_y_deg", "(0, 180)"],
        ),
        (
            "fov-180",
            edit(s, "\"fov_y_deg\": 30", "\"fov_y_deg\": 180"),
            vec!["at camera.fov_y_deg", "(0, 180)"],
        ),
        (
            "eye-equals-target",
            edit(
                s,
                cam,
                r#""eye": [1, 1, 1], "target": [1, 1, 1], "up": [0, 0, 1]"#,
            ),
            vec!["at camera.target", "eye and target coincide"],
        ),
        (
            "up-parallel",
            edit(
                s,
                cam,
                r#""eye": [0, 0, 3], "target": [0, 0, 0], "up": [0, 0, -2]"#,
            ),
            vec!["at camera.up", "parallel to the viewing direction"],
        ),
        (
            "unsorted-tf",
            edit(
                s,
                "[[0, 0, 0, 1, 0], [1, 1, 0, 0, 0.8]]",
                "[[1, 0, 0, 1, 0], [0, 1, 0, 0, 0.8]]",
            ),
            vec!["at transfer_function.points[1]", "sorted"],
        ),
        (
            "empty-tf",
            edit(s, "[[0, 0, 0, 1, 0], [1, 1, 0, 0, 0.8]]", "[]"),
            vec!["at transfer_function.points", "at least one control point"],
        ),
        (
            "bad-json",
            edit(s, "\"field\": \"f\",", "\"field\": \"f\""),
            vec!["line 5", "expected `,` or `}`"],
        ),
        (
            "truncated-json",
            first_lines(s, 3),
            vec!["line 4, column 0", "EOF while parsing"],
        ),
        (
            "wrong-type",
            edit(s, "\"width\": 16", "\"width\": \"sixteen\""),
            vec!["at image.width", "invalid type", "line 2"],
        ),
        (
            "invalid-utf8",
            [&s.as_bytes()[..10], b"\xff", &s.as_bytes()[10..]].concat(),
            vec!["byte 10", "UTF-8"],
        ),
        (
            "short-eye",
            edit(s, "\"eye\": [3, 0.5, 0.4]", "\"eye\": [3, 0.5]"),
            vec!["at camera.eye", "invalid length 2", "line 3"],
        ),
        (
            "surface-missing",
            edit(
                s,
                "\"field\": \"f\",",
                "\"field\": \"f\", \"surfaces\": [{\"path\": \"nosuch.obj\"}],",
            ),
            vec!["at surfaces[0].path", "nosuch.obj", "No such file"],
        ),
        (
            "surface-extension",
            edit(
                s,
                "\"field\": \"f\",",
                "\"field\": \"f\", \"surfaces\": [{\"path\": \"body.ply\"}],",
            ),
            vec!["at surfaces[0].path", "body.ply", ".obj, .stl or .vtp"],
        ),
        (
            "surface-lighting",
            edit(
                s,
                "\"field\": \"f\",",
                "\"field\": \"f\", \"surfaces\": [{\"path\": \"b.obj\", \"lighting\": \"phong\"}],",
            ),
            vec![
                "at surfaces[0].lighting",
                "unknown lighting 'phong'",
                "\"none\" or \"shaded\"",
            ],
        ),
    ];
    assert_no_failures(run_scene_cases(&cases));
}

/// A scene naming a field the mesh lacks: the message lists the fields that exist.
#[test]
fn wrong_field_lists_the_fields() {
    let scratch = Scratch::new("catalogue-field");
    let dir = scratch.dir("field");
    let mesh = dir.join("tet.vtu");
    std::fs::write(&mesh, TET_VTU).expect("write the mesh");
    let scene = dir.join("temperature.scene.json");
    std::fs::write(
        &scene,
        edit(SCENE, "\"field\": \"f\"", "\"field\": \"temperature\""),
    )
    .expect("write");
    let png = dir.join("out.png");
    let args = [
        "render",
        mesh.to_str().unwrap_or(""),
        "--scene",
        scene.to_str().unwrap_or(""),
        "-o",
        png.to_str().unwrap_or(""),
    ];
    let out = run(&args);
    let r = check_error(
        &out,
        &[
            "no field named 'temperature'",
            "the mesh has f (point, 1 comp.)",
        ],
    );
    assert_no_failures(r.err().into_iter().collect());
    assert!(!png.exists(), "a failed render left {}", png.display());
    // `--field` overrides the scene's field and is checked the same way.
    let mut with_flag = args.to_vec();
    with_flag.extend(["--field", "pressure"]);
    let out = run(&with_flag);
    let r = check_error(
        &out,
        &[
            "no field named 'pressure'",
            "the mesh has f (point, 1 comp.)",
        ],
    );
    assert_no_failures(r.err().into_iter().collect());
}

/// The message for a missing field names the scene file, the JSON path `field` and the mesh,
/// like every other scene error.
#[test]
fn wrong_field_names_the_scene_file_and_json_path() {
    let scratch = Scratch::new("catalogue-field-strict");
    let dir = scratch.dir("field");
    let mesh = dir.join("tet.vtu");
    std::fs::write(&mesh, TET_VTU).expect("write the mesh");
    let scene = dir.join("temperature.scene.json");
    std::fs::write(
        &scene,
        edit(SCENE, "\"field\": \"f\"", "\"field\": \"temperature\""),
    )
    .expect("write");
    let out = run(&[
        "render",
        mesh.to_str().unwrap_or(""),
        "--scene",
        scene.to_str().unwrap_or(""),
        "-o",
        dir.join("out.png").to_str().unwrap_or(""),
    ]);
    let r = check_error(
        &out,
        &[
            "temperature.scene.json",
            "at field",
            "the mesh has f (point, 1 comp.)",
        ],
    );
    assert_no_failures(r.err().into_iter().collect());
}

/// The committed sphere renders: exit 0, nothing on stderr, a 32×32 PNG at the output path.
#[test]
fn committed_sphere_renders() {
    let scratch = Scratch::new("catalogue-ok");
    let png = scratch.dir("ok").join("sphere.png");
    let out = run(&[
        "render",
        &repo("meshes/sphere_5k.vtu"),
        "--scene",
        &repo("meshes/sphere_5k.scene.json"),
        "--size",
        "32x32",
        "-q",
        "-o",
        png.to_str().unwrap_or(""),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {stderr}");
    assert!(stderr.is_empty(), "{stderr}");
    let bytes = std::fs::read(&png).expect("the PNG was written");
    assert_eq!(png_size(&bytes), Some((32, 32)), "not a 32x32 PNG");
}

/// A failed render leaves an existing file at the output path unchanged, and leaves no
/// temporary file behind.
#[test]
fn failed_render_keeps_the_existing_output() {
    let scratch = Scratch::new("catalogue-keep");
    let dir = scratch.dir("keep");
    let png = dir.join("out.png");
    let out = run(&[
        "render",
        &repo("meshes/sphere_5k.vtu"),
        "--scene",
        &repo("meshes/sphere_5k.scene.json"),
        "--size",
        "32x32",
        "-q",
        "-o",
        png.to_str().unwrap_or(""),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let good = std::fs::read(&png).expect("the good PNG");
    assert!(png_size(&good).is_some());
    std::fs::write(dir.join("bad.vtu"), first_lines(TET_VTU, 9)).expect("write");
    std::fs::write(
        dir.join("bad.scene.json"),
        edit(SCENE, "\"fov_y_deg\": 30", "\"fov_y_deg\": 0"),
    )
    .expect("write");
    std::fs::write(dir.join("good.scene.json"), SCENE).expect("write");
    std::fs::write(
        dir.join("nofield.scene.json"),
        edit(SCENE, "\"field\": \"f\"", "\"field\": \"nosuch\""),
    )
    .expect("write");
    std::fs::write(dir.join("tet.vtu"), TET_VTU).expect("write");
    let attempts: [(&str, &str, &str); 3] = [
        ("bad.vtu", "good.scene.json", "bad.vtu"),
        ("tet.vtu", "bad.scene.json", "bad.scene.json"),
        ("sphere", "nofield.scene.json", "no field named 'nosuch'"),
    ];
    let before = list_dir(&dir);
    let mut failures = Vec::new();
    for (mesh, scene, expect) in attempts {
        let mesh = if mesh == "sphere" {
            repo("meshes/sphere_5k.vtu")
        } else {
            dir.join(mesh).to_string_lossy().into_owned()
        };
        let out = run(&[
            "render",
            &mesh,
            "--scene",
            dir.join(scene).to_str().unwrap_or(""),
            "-o",
            png.to_str().unwrap_or(""),
        ]);
        if let Err(e) = check_error(&out, &[expect]) {
            failures.push(format!("{mesh} + {scene}: {e}"));
        }
        if std::fs::read(&png).ok().as_deref() != Some(&good[..]) {
            failures.push(format!("{mesh} + {scene}: the existing output was changed"));
        }
    }
    if list_dir(&dir) != before {
        failures.push(format!(
            "files appeared: {:?} -> {:?}",
            before,
            list_dir(&dir)
        ));
    }
    assert_no_failures(failures);
}

// --- The NaN rule ------------------------------------------------------------------------

/// The fragments of the NaN rule's message for the base tet with a NaN at point 1.
const NAN_RULE: &[&str] = &["field 'f'", "1 NaN or infinite", "point 1", "nan_color"];

/// The base scene with a colour-map preset instead of control points.
fn preset_scene(preset: &str, extra_tf: &str) -> String {
    String::from_utf8(edit(
        SCENE,
        r#""points": [[0, 0, 0, 1, 0], [1, 1, 0, 0, 0.8]]"#,
        &format!(r#""preset": "{preset}"{extra_tf}"#),
    ))
    .expect("UTF-8")
}

/// The base scene in `mode` (with an isovalue for iso).
fn scene_in_mode(base: &str, mode: &str) -> Vec<u8> {
    let iso = if mode == "iso" {
        r#""isovalue": 0.3, "#
    } else {
        ""
    };
    edit(
        base,
        r#""image""#,
        &format!(r#""mode": "{mode}", {iso}"image""#),
    )
}

/// A ParaView colour-map file that declares a NaN colour (as every map ParaView exports
/// does).
const MAP_WITH_NAN_COLOR: &str = r#"[{"Name": "mine", "ColorSpace": "RGB", "NanColor": [0, 1, 0], "RGBPoints": [0, 0, 0, 1, 1, 1, 0, 0]}]"#;

#[test]
fn nan_values_are_an_error_on_every_path_unless_the_scene_sets_nan_color() {
    let scratch = Scratch::new("catalogue-nan");
    let dir = scratch.dir("nan");
    let mesh = dir.join("nan.vtu");
    std::fs::write(&mesh, edit(TET_VTU, "0 1 0.5 0.25", "0 nan 0.5 0.25")).expect("write");
    std::fs::write(dir.join("good.vtu"), TET_VTU).expect("write");
    std::fs::write(dir.join("map.json"), MAP_WITH_NAN_COLOR).expect("write");
    std::fs::write(
        dir.join("series.pvd"),
        r#"<?xml version="1.0"?>
<VTKFile type="Collection" version="0.1">
  <Collection>
    <DataSet timestep="0" file="good.vtu"/>
    <DataSet timestep="1" file="nan.vtu"/>
  </Collection>
</VTKFile>
"#,
    )
    .expect("write");
    let viridis = preset_scene("viridis", "");
    let mut scenes: Vec<(String, Vec<u8>)> = vec![
        ("preset".into(), viridis.clone().into_bytes()),
        ("points".into(), SCENE.as_bytes().to_vec()),
        (
            "file".into(),
            edit(
                SCENE,
                r#""points": [[0, 0, 0, 1, 0], [1, 1, 0, 0, 0.8]]"#,
                r#""file": "map.json""#,
            ),
        ),
    ];
    for mode in ["mip", "average", "xray", "iso"] {
        scenes.push((format!("preset-{mode}"), scene_in_mode(&viridis, mode)));
    }
    let arg = |p: &std::path::Path| p.to_string_lossy().into_owned();
    let png = arg(&dir.join("out.png"));
    let mesh_arg = arg(&mesh);
    let mut runs: Vec<(String, Vec<String>)> = vec![
        ("auto".into(), vec![]),
        (
            "auto --colormap viridis".into(),
            vec!["--colormap".into(), "viridis".into()],
        ),
        (
            "auto --colormap map.json".into(),
            vec!["--colormap".into(), arg(&dir.join("map.json"))],
        ),
    ];
    for (name, text) in &scenes {
        let p = dir.join(format!("{name}.json"));
        std::fs::write(&p, text).expect("write the scene");
        runs.push((format!("scene {name}"), vec!["--scene".into(), arg(&p)]));
    }
    runs.push((
        "scene preset --colormap \"Cool to Warm\"".into(),
        vec![
            "--scene".into(),
            arg(&dir.join("preset.json")),
            "--colormap".into(),
            "Cool to Warm".into(),
        ],
    ));
    let mut failures = Vec::new();
    for (name, extra) in &runs {
        let mut args: Vec<&str> = vec!["render", &mesh_arg, "--size", "8x8", "-o", &png];
        args.extend(extra.iter().map(String::as_str));
        if let Err(e) = check_error(&run(&args), NAN_RULE) {
            failures.push(format!("[{name}] {e}"));
        }
        if dir.join("out.png").exists() {
            failures.push(format!("[{name}] the render wrote its output"));
        }
    }
    // A series: the step with the NaN stops it (step 0 is written before).
    let frames = arg(&dir.join("f_%d.png"));
    let out = run(&[
        "render",
        &arg(&dir.join("series.pvd")),
        "--scene",
        &arg(&dir.join("preset.json")),
        "-o",
        &frames,
    ]);
    if let Err(e) = check_error(&out, NAN_RULE) {
        failures.push(format!("[series] {e}"));
    }
    assert_no_failures(failures);
}

#[test]
fn the_scenes_nan_color_draws_nan_in_that_colour() {
    let scratch = Scratch::new("catalogue-nan-color");
    let dir = scratch.dir("nan");
    let mesh = dir.join("nan.vtu");
    std::fs::write(&mesh, edit(TET_VTU, "0 1 0.5 0.25", "0 nan 0.5 0.25")).expect("write");
    let scene = dir.join("red.json");
    std::fs::write(
        &scene,
        preset_scene("viridis", r#", "nan_color": [1, 0, 0]"#),
    )
    .expect("write");
    let raw = dir.join("red.npy");
    let out = run(&[
        "render",
        mesh.to_str().unwrap_or(""),
        "--scene",
        scene.to_str().unwrap_or(""),
        "-q",
        "-o",
        dir.join("red.png").to_str().unwrap_or(""),
        "--raw",
        raw.to_str().unwrap_or(""),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Every value of the one tet is interpolated from the NaN vertex: the whole tet is the
    // NaN colour, premultiplied (red = alpha, no green or blue).
    let px = common::images::npy_f32(&std::fs::read(&raw).expect("the .npy was written"));
    let hit: Vec<&[f32]> = px.chunks_exact(4).filter(|p| p[3] > 0.0).collect();
    assert!(!hit.is_empty(), "nothing drawn");
    for p in hit {
        assert!(
            (p[0] - p[3]).abs() <= 1e-6 && p[1] == 0.0 && p[2] == 0.0,
            "pixel {p:?} is not the NaN colour (1, 0, 0)"
        );
    }
}

#[test]
fn a_distributed_render_follows_the_nan_rule() {
    use tetcast::distributed::{Communicator, Distributed, LocalRanks};
    let p = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let mut m = tetcast::Mesh::from_arrays(&p, &[[0, 1, 2, 3]]).unwrap();
    m.add_point_field("f", 1, &[0.0, f64::NAN, 0.5, 0.25])
        .unwrap();
    let scene = tetcast::scene::Scene::from_json_str(&preset_scene("viridis", "")).unwrap();
    let outs = LocalRanks::run(2, |c| {
        let part = Distributed {
            comm: c,
            local: (c.rank() == 0).then_some(&m),
        };
        tetcast::render::render(&part, &scene, &tetcast::render::RenderOptions::default())
            .map(|_| ())
    });
    let e = outs[0].as_ref().expect_err("rank 0 fails").to_string();
    for f in NAN_RULE {
        assert!(e.contains(f), "message lacks {f:?}: {e}");
    }
    assert!(outs[1].is_err(), "rank 1 fails too");
}

// --- Messages that name what the user gave -----------------------------------------------

#[test]
fn messages_name_what_was_given() {
    let scratch = Scratch::new("catalogue-messages");
    let dir = scratch.dir("messages");
    let mesh = dir.join("tet.vtu");
    std::fs::write(&mesh, TET_VTU).expect("write");
    let huge = dir.join("huge.vtu");
    std::fs::write(&huge, edit(TET_VTU, "0 1 0.5 0.25", "0 1e305 0.5 0.25")).expect("write");
    let arg = |p: &std::path::Path| p.to_string_lossy().into_owned();
    let scene_file = |name: &str, text: Vec<u8>| {
        let p = dir.join(format!("{name}.json"));
        std::fs::write(&p, text).expect("write the scene");
        arg(&p)
    };
    let typo = scene_file("typo", preset_scene("viridiss", "").into_bytes());
    let empty_field = scene_file(
        "empty_field",
        edit(SCENE, r#""field": "f""#, r#""field": """#),
    );
    let far_crop = scene_file(
        "far_crop",
        edit(
            SCENE,
            r#""field": "f""#,
            r#""crop_box": {"min": [0, 0, 0], "max": [1e308, 1, 1]}, "field": "f""#,
        ),
    );
    let preset = scene_file("preset", preset_scene("viridis", "").into_bytes());
    let (m, h) = (arg(&mesh), arg(&huge));
    let png = arg(&dir.join("out.png"));
    let a_dir = format!("{}/", arg(&scratch.dir("a_directory")));
    let limit = "outside the supported range ±2.037e90";
    let cases: Vec<(&str, Vec<&str>, Vec<&str>)> = vec![
        (
            "--colormap typo",
            vec!["render", &m, "--colormap", "viridiss", "-o", &png],
            vec!["unknown colour map \"viridiss\"; did you mean \"viridis\"?"],
        ),
        (
            "scene preset typo",
            vec!["render", &m, "--scene", &typo, "-o", &png],
            vec![
                "typo.json",
                "at transfer_function.preset",
                "did you mean \"viridis\"?",
            ],
        ),
        (
            "--field \"\"",
            vec!["render", &m, "--field", "", "-o", &png],
            vec!["field name is empty"],
        ),
        (
            "scene field \"\"",
            vec!["render", &m, "--scene", &empty_field, "-o", &png],
            vec!["empty_field.json", "at field", "field name is empty"],
        ),
        (
            "render a directory",
            vec!["render", &a_dir, "-o", &png],
            vec!["a_directory/: is a directory"],
        ),
        (
            "--crop 1e308",
            vec!["render", &m, "--crop", "1e308,0,0,1e309,1,1", "-o", &png],
            vec!["--crop", "1e308", limit],
        ),
        (
            "scene crop_box 1e308",
            vec!["render", &m, "--scene", &far_crop, "-o", &png],
            vec!["at crop_box.max", "1e308", limit],
        ),
        (
            "huge values, auto",
            vec!["render", &h, "-o", &png],
            vec!["field \"f\"", "1e305", "±1e300"],
        ),
        (
            "huge values, preset",
            vec!["render", &h, "--scene", &preset, "-o", &png],
            vec!["field \"f\"", "1e305", "±1e300"],
        ),
        (
            "%Nd overflow",
            vec!["render", &m, "-o", "f_%99999999999999999999d.png"],
            vec!["f_%99999999999999999999d.png", "more than 32"],
        ),
        (
            "%Nd above 32",
            vec!["render", &m, "-o", "f_%033d.png"],
            vec!["f_%033d.png", "more than 32"],
        ),
    ];
    let mut failures = Vec::new();
    for (name, args, fragments) in &cases {
        let out = run(args);
        match check_error(&out, fragments) {
            Ok(line)
                if line.contains("unsupported: --colormap")
                    || line.contains("at transfer_function.range") =>
            {
                failures.push(format!("[{name}] blames something else: {line}"))
            }
            Ok(_) => {}
            Err(e) => failures.push(format!("[{name}] {e}")),
        }
    }
    if list_dir(&dir).iter().any(|f| f.ends_with(".png"))
        || list_dir(common::bin::root())
            .iter()
            .any(|f| f.starts_with("f_"))
    {
        failures.push("a failed render wrote an image".into());
    }
    assert_no_failures(failures);
}

#[test]
fn the_no_hit_warning_names_the_target_given() {
    let scratch = Scratch::new("catalogue-no-hit");
    let dir = scratch.dir("no-hit");
    let mesh = dir.join("tet.vtu");
    std::fs::write(&mesh, TET_VTU).expect("write");
    // Looking away from the tet, at a point 10 units from the eye.
    let scene = dir.join("away.json");
    std::fs::write(
        &scene,
        edit(
            SCENE,
            r#""eye": [3, 0.5, 0.4], "target": [0.25, 0.25, 0.25]"#,
            r#""eye": [30, 0.5, 0.4], "target": [40, 0.25, 0.25]"#,
        ),
    )
    .expect("write");
    for size in [None, Some("9x9")] {
        let png = dir.join("away.png").to_string_lossy().into_owned();
        let mut args = vec![
            "render",
            mesh.to_str().unwrap_or(""),
            "--scene",
            scene.to_str().unwrap_or(""),
            "-o",
            &png,
        ];
        if let Some(s) = size {
            args.extend(["--size", s]);
        }
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{err}");
        assert!(
            err.contains("no ray hit the data") && err.contains("looking at (40, 0.25, 0.25)"),
            "size {size:?}: {err}"
        );
    }
}
