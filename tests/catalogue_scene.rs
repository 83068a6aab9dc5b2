//! The error catalogue through the real binary, everything but the mesh files: bad paths
//! and extensions, bad scenes (unknown keys, bad values, bad JSON, invalid UTF-8, each named
//! by its JSON path and line), a field the mesh lacks, the committed sphere rendering
//! successfully, and a failed render keeping the existing output. Every error exits with
//! code 2 and prints exactly one line on stderr, starting with `tetcast: error:` and naming
//! the file and the place; "panicked" must appear nowhere. A failed render must not leave a
//! file at the output path nor touch an existing one. The shared machinery and the base
//! files are in `tests/common/catalogue.rs`.

mod common;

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
