//! Partial scenes and the scene flags through the real binary: a flag gives the same
//! image, bit for bit, as the same key in a scene file, and as the complete scene that
//! `tetcast scene` writes for the same arguments; the layer order (automatic < scene file <
//! flags < `--set`); the default field; the flags' errors.

use crate::common;

use common::bin::*;

const MESH: &str = "meshes/body_in_flow.vtu";

/// `render MESH` with `args` at a small size; the PNG and the float image's bytes.
fn render(s: &Scratch, name: &str, args: &[&str]) -> (Vec<u8>, Vec<u8>) {
    let png = s.arg(&format!("{name}.png"));
    let raw = s.arg(&format!("{name}.npy"));
    let mut all = vec![
        "render", MESH, "-q", "-o", &png, "--raw", &raw, "--size", "48x40",
    ];
    all.extend_from_slice(args);
    let mut full: Vec<String> = all.iter().map(|a| a.to_string()).collect();
    full[1] = repo(MESH);
    let refs: Vec<&str> = full.iter().map(String::as_str).collect();
    let out = run(&refs);
    expect_ok(&out);
    (
        std::fs::read(s.path(&format!("{name}.png"))).unwrap(),
        std::fs::read(s.path(&format!("{name}.npy"))).unwrap(),
    )
}

/// Every flag and the scene key it sets.
fn cases() -> Vec<(&'static str, Vec<&'static str>, &'static str)> {
    vec![
        ("mode", vec!["--mode", "mip"], r#"{"mode": "mip"}"#),
        (
            "range",
            vec!["--range", "0.2,1.2"],
            r#"{"transfer_function": {"range": [0.2, 1.2]}}"#,
        ),
        (
            "ramp",
            vec!["--opacity", "0.1,0.9"],
            r#"{"transfer_function": {"opacity_ramp": [0.1, 0.9]}}"#,
        ),
        (
            "background",
            vec!["--background", "#ff8000"],
            r#"{"background": [1.0, 0.5019607843137255, 0.0]}"#,
        ),
        (
            "unit",
            vec!["--unit-distance", "0.3"],
            r#"{"transfer_function": {"unit_distance": 0.3}}"#,
        ),
        ("shading", vec!["--shading"], r#"{"shading": {}}"#),
        (
            "iso",
            vec!["--mode", "iso", "--isovalue", "0.8", "--isovalue", "1.3"],
            r#"{"mode": "iso", "isosurfaces": [{"value": 0.8}, {"value": 1.3}]}"#,
        ),
        (
            "set",
            vec!["--set", "camera.fov_y_deg=45", "--set", "field=cp"],
            r#"{"camera": {"fov_y_deg": 45}, "field": "cp"}"#,
        ),
        (
            "ortho",
            vec!["--set", "camera.projection=orthographic"],
            r#"{"camera": {"projection": "orthographic"}}"#,
        ),
    ]
}

#[test]
fn a_flag_equals_its_key_in_a_scene_file_and_in_the_written_scene() {
    let s = Scratch::new("flags-equal");
    let (base_png, base_raw) = render(&s, "base", &[]);
    for (name, flags, key) in cases() {
        let file = s.arg(&format!("{name}.json"));
        std::fs::write(&file, key).unwrap();
        let (a_png, a_raw) = render(&s, &format!("{name}-flag"), &flags);
        let (b_png, b_raw) = render(&s, &format!("{name}-file"), &["--scene", &file]);
        assert!(a_raw == b_raw, "{name}: the flag and the scene file differ");
        assert!(a_png == b_png, "{name}: the PNGs differ");
        // The flag changes the picture (so the comparison tests something).
        assert!(
            a_raw != base_raw || a_png != base_png,
            "{name}: the flag changed nothing"
        );
        // `tetcast scene` with the same flags writes the complete scene of that render.
        let mut args = vec!["scene".to_string(), repo(MESH), "-q".into()];
        args.extend(["--size".into(), "48x40".into()]);
        args.extend(flags.iter().map(|f| f.to_string()));
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = run(&refs);
        expect_ok(&out);
        let complete = s.arg(&format!("{name}-complete.json"));
        std::fs::write(&complete, stdout(&out)).unwrap();
        let (c_png, c_raw) = render(&s, &format!("{name}-complete"), &["--scene", &complete]);
        assert!(
            c_raw == a_raw,
            "{name}: the written scene renders differently"
        );
        assert!(c_png == a_png, "{name}: the written scene's PNG differs");
    }
}

#[test]
fn layers_apply_in_order_automatic_file_flags_set() {
    let s = Scratch::new("flags-order");
    let file = s.arg("xray.json");
    std::fs::write(
        &file,
        r#"{"mode": "xray", "transfer_function": {"unit_distance": 0.5}}"#,
    )
    .unwrap();
    let scene = |extra: &[&str]| -> serde_json::Value {
        let m = repo(MESH);
        let mut args = vec!["scene", &m, "-q", "--scene", &file];
        args.extend_from_slice(extra);
        let out = run(&args);
        expect_ok(&out);
        serde_json::from_str(&stdout(&out)).unwrap()
    };
    let v = scene(&[]);
    assert_eq!(v["mode"], "xray");
    assert_eq!(v["transfer_function"]["unit_distance"], 0.5);
    // The automatic scene fills what the file leaves out.
    assert_eq!(v["transfer_function"]["preset"], "Cool to Warm");
    assert_eq!(v["field"], "speed");
    assert!(v["camera"]["eye"].is_array());
    let v = scene(&["--mode", "mip"]);
    assert_eq!(v["mode"], "mip");
    let v = scene(&["--mode", "mip", "--set", "mode=average"]);
    assert_eq!(v["mode"], "average");
    // null removes a key (RFC 7396): the default mode is DVR.
    let v = scene(&["--set", "mode=null"]);
    assert!(v.get("mode").is_none());
    // A field named by a layer gets its own range in the automatic transfer function.
    let v = scene(&["--field", "cp"]);
    let r = v["transfer_function"]["range"].as_array().unwrap();
    assert!((r[0].as_f64().unwrap() + 1.25).abs() < 1e-6, "{r:?}");
    // A colour map by name replaces the automatic one; control points replace the whole
    // automatic transfer function.
    let v = scene(&[
        "--set",
        r#"transfer_function={"points": [[0, 1, 1, 1, 0], [1, 1, 1, 1, 1]]}"#,
    ]);
    assert_eq!(
        v["transfer_function"],
        serde_json::json!({"points": [[0, 1, 1, 1, 0], [1, 1, 1, 1, 1]]})
    );
    // iso mode without a value: the middle of the range.
    let v = scene(&["--mode", "iso"]);
    let r = v["transfer_function"]["range"].as_array().unwrap();
    let mid = (r[0].as_f64().unwrap() + r[1].as_f64().unwrap()) / 2.0;
    assert_eq!(v["isovalue"].as_f64(), Some(mid));
    // An orthographic camera gets the automatic framing's height.
    let v = scene(&["--set", "camera.projection=orthographic"]);
    assert!(v["camera"].get("fov_y_deg").is_none());
    assert!(
        v["camera"]["height"].as_f64().unwrap() > 3.0,
        "{}",
        v["camera"]
    );
}

#[test]
fn the_default_field_skips_tags_and_says_what_it_chose() {
    use tetcast::io::vtu::{to_vtu_bytes, VtuEncoding};
    use tetcast::io::{read_mesh, RawField};
    let field = |name: &str, values: Vec<f64>| RawField {
        name: name.into(),
        components: 1,
        values,
    };
    let s = Scratch::new("flags-field");
    let mut raw = read_mesh(&common::bin::root().join("meshes/sphere_5k.vtu")).unwrap();
    let n = raw.points.len();
    let cells = raw.cells.len();
    let f = raw.point_fields.remove(0);
    raw.point_fields = vec![
        field("GlobalNodeId", (0..n).map(|i| i as f64).collect()),
        field("flat", vec![2.0; n]),
        f,
    ];
    raw.cell_fields = vec![field("rank", (0..cells).map(|i| (i % 4) as f64).collect())];
    let path = s.path("tagged.vtu");
    std::fs::write(&path, to_vtu_bytes(&raw, VtuEncoding::Ascii)).unwrap();
    let p = path.to_string_lossy().into_owned();
    let out = run(&["scene", &p]);
    expect_ok(&out);
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(v["field"], "f");
    let err = stderr(&out);
    assert!(err.contains("rendering field \"f\""), "{err}");
    assert!(err.contains("\"rank\" (cell)"), "{err}");
    // Named, no note.
    let out = run(&["scene", &p, "--field", "flat"]);
    expect_ok(&out);
    assert!(!stderr(&out).contains("note"), "{}", stderr(&out));
}

/// Files written by VTK and PyVista (`tools/structured_fixtures.py`) that declare active
/// scalars: `scene` and `render` take that field, as ParaView does, and say so.
#[test]
fn the_files_active_scalars_choose_the_field() {
    let s = Scratch::new("flags-active");
    for (file, want) in [
        ("tests/data/active/pyvista.vtu", "temp"),
        ("tests/data/active/pyvista.vts", "temp"),
        ("tests/data/active/point_second.vtu", "temp"),
        ("tests/data/active/legacy_point.vtk", "temp"),
        // The file declares a partition id active: the file decides.
        ("tests/data/active/cell_only.vtu", "rank"),
    ] {
        let p = repo(file);
        let out = run(&["scene", &p]);
        expect_ok(&out);
        let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
        assert_eq!(v["field"], want, "{file}");
        let err = stderr(&out);
        assert!(
            err.contains(&format!(
                "rendering field \"{want}\" (the file's active scalars)"
            )),
            "{file}: {err}"
        );
        // The render without a field is the render of that field, bit for bit.
        let (a, b, png) = (s.arg("a.npy"), s.arg("b.npy"), s.arg("x.png"));
        for (npy, extra) in [(&a, None), (&b, Some(want))] {
            let mut args = vec![
                "render", &p, "-q", "--size", "24x20", "-o", &png, "--raw", npy, "--force",
            ];
            if let Some(f) = extra {
                args.extend(["--field", f]);
            }
            expect_ok(&run(&args));
        }
        assert_eq!(
            std::fs::read(s.path("a.npy")).unwrap(),
            std::fs::read(s.path("b.npy")).unwrap(),
            "{file}"
        );
    }
}

#[test]
fn bad_flags_are_one_line_errors() {
    let s = Scratch::new("flags-bad");
    let m = repo(MESH);
    let o = s.arg("x.png");
    for (args, fragments) in [
        (vec!["--set", "noequals"], vec!["expected KEY=JSON"]),
        (vec!["--set", "a..b=1"], vec!["empty name"]),
        (vec!["--set", "mode=[1,"], vec!["not JSON"]),
        (vec!["--set", "nonsense=1"], vec!["nonsense"]),
        (vec!["--set", "mode=sideways"], vec!["mode", "sideways"]),
        (vec!["--set", "image.width.x=1"], vec!["not an object"]),
        (vec!["--set", "isosurfaces[3].value=1"], vec!["index 3"]),
        (vec!["--range", "2,1"], vec!["above the high end"]),
        (vec!["--range", "1"], vec!["LO,HI"]),
        (vec!["--opacity", "0,2"], vec!["give 0 to 1"]),
        (vec!["--background", "#12"], vec!["#RRGGBB"]),
        (vec!["--background", "1,2"], vec!["R,G,B"]),
        (vec!["--unit-distance", "0"], vec!["above 0"]),
        (vec!["--isovalue", "nan"], vec!["finite"]),
        (
            vec!["--mode", "mip", "--isovalue", "1"],
            vec!["isosurfaces"],
        ),
        (vec!["--field", "nope"], vec!["no field", "speed"]),
    ] {
        let mut all = vec!["render", &m, "-o", &o];
        all.extend_from_slice(&args);
        let out = run(&all);
        let msg = expect_error(&out, &fragments);
        assert_eq!(msg.trim().lines().count(), 1, "{args:?}: {msg}");
    }
    assert!(!s.path("x.png").exists());
    // Over a scene file, an error at a key a flag set names the flag, not the file; an
    // error at a key of the file names the file.
    let scene = s.path("partial.json");
    std::fs::write(&scene, r#"{"camera": {"fov_y_deg": 30}}"#).unwrap();
    let sc = scene.to_string_lossy().into_owned();
    let out = run(&[
        "render",
        &m,
        "-o",
        &o,
        "--scene",
        &sc,
        "--set",
        "camera.fov_y_deg=0",
    ]);
    let msg = expect_error(&out, &["--set camera.fov_y_deg=0", "at camera.fov_y_deg"]);
    assert!(!msg.contains("partial.json"), "{msg}");
    std::fs::write(
        &scene,
        r#"{"camera": {"fov_y_deg": 30}, "mode": "sideways"}"#,
    )
    .unwrap();
    let out = run(&[
        "render",
        &m,
        "-o",
        &o,
        "--scene",
        &sc,
        "--set",
        "camera.fov_y_deg=20",
    ]);
    let msg = expect_error(&out, &["partial.json", "at mode", "sideways"]);
    assert!(!msg.contains("--set"), "{msg}");
}

/// `--range` with explicit transfer-function points moves them linearly onto the range:
/// the image equals, bit for bit, the scene with the points written at their rescaled
/// positions (points at 0, 0.5, 1 onto [0.2, 1.2]: 0.2, 0.7, 1.2), for `points` and for
/// `color` + `opacity` points; a range points cannot be moved onto is a one-line error.
#[test]
fn range_rescales_explicit_points() {
    let s = Scratch::new("range_points");
    let write = |name: &str, text: &str| {
        let p = s.path(name);
        std::fs::write(&p, text).unwrap();
        p.to_string_lossy().into_owned()
    };
    let pairs = [
        (
            r#"{"field":"speed","transfer_function":{"points":[[0,0,0,1,0],[0.5,0,1,0,0.3],[1,1,0,0,0.8]]}}"#,
            r#"{"field":"speed","transfer_function":{"points":[[0.2,0,0,1,0],[0.7,0,1,0,0.3],[1.2,1,0,0,0.8]]}}"#,
        ),
        (
            r#"{"field":"speed","transfer_function":{"color":[[0,0,0,1],[1,1,0,0]],"opacity":[[0,0],[0.5,0.3],[1,0.8]]}}"#,
            r#"{"field":"speed","transfer_function":{"color":[[0.2,0,0,1],[1.2,1,0,0]],"opacity":[[0.2,0],[0.7,0.3],[1.2,0.8]]}}"#,
        ),
    ];
    for (k, (given, moved)) in pairs.iter().enumerate() {
        let a = write(&format!("given{k}.json"), given);
        let b = write(&format!("moved{k}.json"), moved);
        let ranged = render(&s, &format!("r{k}"), &["--scene", &a, "--range", "0.2,1.2"]);
        let written = render(&s, &format!("m{k}"), &["--scene", &b]);
        let plain = render(&s, &format!("p{k}"), &["--scene", &a]);
        assert!(
            ranged == written,
            "case {k}: --range equals the moved points"
        );
        assert!(ranged != plain, "case {k}: the range changes the picture");
    }
    let a = write("bad.json", pairs[0].0);
    // The flag itself refuses a decreasing range; an empty one reaches the points.
    for (bad, key) in [("1,1", "transfer_function.range"), ("2,1", "--range")] {
        let out = run(&[
            "render",
            &repo(MESH),
            "-q",
            "-o",
            &s.arg("bad.png"),
            "--scene",
            &a,
            "--range",
            bad,
        ]);
        expect_error(&out, &[key]);
    }
}

/// `--backend` / `"backend"`: `cpu` and `auto` give the CPU's bytes in a build without the
/// GPU backend; `gpu` is one error line naming the key (in a build with it, `.ci/gpu.sh`
/// runs `tests/gpu.rs`); a regular grid refuses `gpu` in every build.
#[test]
fn backend_flag() {
    let s = Scratch::new("backend_flag");
    let (cpu, cpu_raw) = render(&s, "cpu", &["--backend", "cpu"]);
    let (plain, plain_raw) = render(&s, "plain", &[]);
    assert_eq!((&cpu, &cpu_raw), (&plain, &plain_raw), "--backend cpu");
    let (key, key_raw) = render(&s, "key", &["--set", "backend=\"cpu\""]);
    assert_eq!((&key, &key_raw), (&plain, &plain_raw), "backend key");
    if !cfg!(feature = "gpu") {
        let (auto, auto_raw) = render(&s, "auto", &["--backend", "auto"]);
        assert_eq!((&auto, &auto_raw), (&plain, &plain_raw), "--backend auto");
        let png = s.arg("gpu.png");
        let out = run(&["render", &repo(MESH), "-q", "-o", &png, "--backend", "gpu"]);
        expect_error(&out, &["backend", "no GPU backend", "--features gpu"]);
        assert!(!s.path("gpu.png").exists(), "no output on error");
    }
    let png = s.arg("grid.png");
    let out = run(&[
        "render",
        &repo("tests/data/vtu/wavelet_lz4.vti"),
        "-q",
        "-o",
        &png,
        "--backend",
        "gpu",
    ]);
    expect_error(&out, &["backend", "regular grid"]);
    let out = run(&["render", &repo(MESH), "-q", "-o", &png, "--backend", "tpu"]);
    expect_error(&out, &["tpu"]);
}
