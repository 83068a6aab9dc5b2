//! A first picture without a scene file, `tetcast scene`, colour maps by name and from
//! ParaView files, and series (`.pvd`, frame patterns, `--steps`, `--time-step`), all through
//! the real binary.

use crate::common;

use std::path::Path;

use common::bin::*;
use common::images::png_rgba;
use tetcast::io::vtu::{to_vtu_bytes, VtuEncoding};
use tetcast::io::{read_mesh, RawField};

const MESH: &str = "meshes/sphere_5k.vtu";

/// Pixels that differ from the first (corner) pixel: the background.
fn covered(rgba: &[u8]) -> usize {
    let bg = &rgba[..4];
    rgba.chunks(4).filter(|p| *p != bg).count()
}

#[test]
fn render_without_a_scene_frames_the_whole_mesh() {
    let s = Scratch::new("first-default");
    let out = run(&["render", &repo(MESH), "-o", &s.arg("a.png"), "-q"]);
    expect_ok(&out);
    let (w, h, rgba) = png_rgba(&s.path("a.png"));
    assert_eq!((w, h), (512, 512));
    // The background is ParaView's (0.32, 0.34, 0.43).
    assert_eq!(&rgba[..3], &[82, 87, 110]);
    // The unit sphere fills a good part of the picture but does not touch the border.
    let n = covered(&rgba);
    assert!(
        n > 512 * 512 / 8 && n < 512 * 512 * 3 / 4,
        "{n} pixels covered"
    );
    let border = (0..512usize)
        .flat_map(|i| [(0, i), (511, i), (i, 0), (i, 511)])
        .filter(|&(r, c)| rgba[(r * 512 + c) * 4..][..4] != rgba[..4])
        .count();
    assert_eq!(border, 0, "the mesh touches the image border");
}

#[test]
fn scene_command_writes_the_default_scene() {
    let s = Scratch::new("first-scene");
    let out = run(&["scene", &repo(MESH)]);
    expect_ok(&out);
    let text = stdout(&out);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["field"], "f");
    assert_eq!(v["transfer_function"]["preset"], "Cool to Warm");
    let r = v["transfer_function"]["range"].as_array().unwrap();
    assert!((r[0].as_f64().unwrap() - 6.812713e-2).abs() < 1e-6, "{r:?}");
    assert!((r[1].as_f64().unwrap() - 1.057185).abs() < 1e-6, "{r:?}");
    std::fs::write(s.path("scene.json"), &text).unwrap();
    // Rendering with the written scene gives the very same picture as rendering without one.
    for (name, extra) in [("auto.png", None), ("file.png", Some(s.arg("scene.json")))] {
        let mut args = vec!["render", MESH, "-q", "--size", "96x80"];
        let o = s.arg(name);
        args.extend(["-o", o.as_str()]);
        if let Some(sc) = &extra {
            args.extend(["--scene", sc.as_str()]);
        }
        expect_ok(&run(&args));
    }
    let a = std::fs::read(s.path("auto.png")).unwrap();
    let b = std::fs::read(s.path("file.png")).unwrap();
    assert!(a == b, "the written scene renders differently");
    // -o writes a file; it must not replace the mesh.
    expect_ok(&run(&["scene", MESH, "-o", &s.arg("s2.json")]));
    assert_eq!(std::fs::read_to_string(s.path("s2.json")).unwrap(), text);
    let copy = s.path("m.vtu");
    std::fs::copy(repo(MESH), &copy).unwrap();
    let c = copy.to_string_lossy().into_owned();
    expect_error(&run(&["scene", &c, "-o", &c]), &["m.vtu"]);
    assert_eq!(
        std::fs::read(&copy).unwrap(),
        std::fs::read(repo(MESH)).unwrap()
    );
}

#[test]
fn overrides_change_what_they_say() {
    let s = Scratch::new("first-overrides");
    let render = |name: &str, extra: &[&str]| {
        let o = s.arg(name);
        let mut args = vec!["render", MESH, "-q", "--size", "64x48", "-o", o.as_str()];
        args.extend(extra);
        expect_ok(&run(&args));
        png_rgba(&s.path(name))
    };
    let (w, h, iso) = render("iso.png", &[]);
    assert_eq!((w, h), (64, 48));
    let (_, _, px) = render("px.png", &["--view", "+x"]);
    let (_, _, mx) = render("mx.png", &["--view", "-x"]);
    let (_, _, vir) = render("vir.png", &["--colormap", "Viridis (matplotlib)"]);
    let (_, _, lin) = render("lin.png", &["--field", "lin"]);
    assert!(iso != px && px != mx && iso != vir && iso != lin);
    // Seen along +x and along -x, the field f (not symmetric) gives different pictures of
    // the same silhouette (a sphere): equal coverage, different colours.
    let d = covered(&px) as i64 - covered(&mx) as i64;
    assert!(
        d.abs() < 64,
        "coverage {} vs {}",
        covered(&px),
        covered(&mx)
    );
    // --colormap Grayscale: every covered pixel is grey over the bluish background (R and G
    // within the background's 5 levels); Cool to Warm is not.
    let (_, _, gray) = render("gray.png", &["--colormap", "Grayscale"]);
    let max_rg = |p: &[u8]| {
        let bg = &p[..4];
        p.chunks(4)
            .filter(|q| *q != bg)
            .map(|q| (i32::from(q[0]) - i32::from(q[1])).abs())
            .max()
            .unwrap()
    };
    assert!(max_rg(&gray) <= 6, "{}", max_rg(&gray));
    assert!(max_rg(&iso) > 30, "{}", max_rg(&iso));
}

#[test]
fn mistakes_get_helpful_messages() {
    let s = Scratch::new("first-mistakes");
    let o = s.arg("x.png");
    let e = expect_error(
        &run(&["render", MESH, "-o", &o, "--field", "nope"]),
        &["nope", "lin", "cellid_mod7"],
    );
    assert!(
        e.contains("\"f\"") || e.contains(" f,") || e.contains(" f "),
        "{e}"
    );
    // A near miss gets the nearest name, anything else the list of names.
    expect_error(
        &run(&["render", MESH, "-o", &o, "--colormap", "Viridiss"]),
        &["--colormap", "Viridiss", "did you mean \"viridis\""],
    );
    expect_error(
        &run(&["render", MESH, "-o", &o, "--colormap", "Sunset9000"]),
        &["--colormap", "Sunset9000", "Cool to Warm", "Turbo"],
    );
    expect_error(
        &run(&["render", MESH, "-o", &o, "--view", "sideways"]),
        &["sideways", "+x", "iso"],
    );
    assert!(!s.path("x.png").exists());
}

#[test]
fn scene_files_take_presets_paraview_files_ranges_and_ramps() {
    let s = Scratch::new("first-presets");
    let scene = |tf: &str| {
        format!(
            r#"{{"camera": {{"eye": [0, -5, 0], "target": [0, 0, 0], "up": [0, 0, 1]}},
               "image": {{"width": 48, "height": 48}}, "field": "lin",
               "transfer_function": {tf}}}"#
        )
    };
    let go = |name: &str, tf: &str| {
        let sc = s.path(&format!("{name}.json"));
        std::fs::write(&sc, scene(tf)).unwrap();
        let out = run(&[
            "render",
            MESH,
            "-q",
            "--scene",
            &sc.to_string_lossy(),
            "-o",
            &s.arg(&format!("{name}.png")),
        ]);
        (out, s.path(&format!("{name}.png")))
    };
    for p in [
        "Cool to Warm",
        "Viridis (matplotlib)",
        "Inferno (matplotlib)",
        "Plasma (matplotlib)",
        "Jet",
        "Rainbow Uniform",
        "Turbo",
        "Grayscale",
        "Blue Orange (divergent)",
    ] {
        let (out, _) = go("p", &format!(r#"{{"preset": "{p}"}}"#));
        expect_ok(&out);
    }
    // Grayscale: every covered pixel is grey.
    let (out, png) = go(
        "gray",
        r#"{"preset": "Grayscale", "opacity_ramp": [0.5, 0.5]}"#,
    );
    expect_ok(&out);
    let (_, _, g) = png_rgba(&png);
    let bg = g[..4].to_vec();
    let mut n = 0;
    for q in g.chunks(4).filter(|q| **q != *bg) {
        n += 1;
        // Composited over a bluish background: R and G stay within a few levels.
        assert!((i32::from(q[0]) - i32::from(q[1])).abs() <= 6, "{q:?}");
    }
    assert!(n > 100, "{n}");
    // A range fixes the colours: a narrower range saturates more pixels.
    let (o1, p1) = go("r1", r#"{"preset": "Jet", "range": [-4, 4]}"#);
    let (o2, p2) = go("r2", r#"{"preset": "Jet", "range": [-0.5, 0.5]}"#);
    expect_ok(&o1);
    expect_ok(&o2);
    assert!(std::fs::read(p1).unwrap() != std::fs::read(p2).unwrap());
    // A ParaView colour-map file, relative to the scene file's directory.
    std::fs::write(
        s.path("map.json"),
        r#"[{"Name": "mine", "ColorSpace": "RGB",
             "RGBPoints": [0, 1, 0, 0, 1, 0, 0, 1],
             "Points": [0, 0.2, 0.5, 0, 1, 0.2, 0.5, 0]}]"#,
    )
    .unwrap();
    let (out, png) = go("file", r#"{"file": "map.json", "use_file_range": false}"#);
    expect_ok(&out);
    let (_, _, f) = png_rgba(&png);
    let bg = f[..4].to_vec();
    // Red to blue: no green beyond the background's.
    for q in f.chunks(4).filter(|q| **q != *bg) {
        assert!(q[1] <= bg[1], "{q:?}");
    }
    // Errors: an unknown preset gets the nearest name or the list of names; a missing file
    // names it; a bad ramp.
    let (out, _) = go("bad1", r#"{"preset": "Virdis"}"#);
    expect_error(
        &out,
        &[
            "transfer_function.preset",
            "Virdis",
            "did you mean \"viridis\"",
        ],
    );
    let (out, _) = go("bad1b", r#"{"preset": "Sunset9000"}"#);
    expect_error(
        &out,
        &[
            "transfer_function.preset",
            "Sunset9000",
            "Viridis (matplotlib)",
        ],
    );
    let (out, _) = go("bad2", r#"{"file": "none.json"}"#);
    expect_error(&out, &["none.json"]);
    let (out, _) = go("bad3", r#"{"preset": "Jet", "opacity_ramp": [0.5]}"#);
    expect_error(&out, &["opacity_ramp"]);
    let (out, _) = go("bad4", r#"{"preset": "Jet", "range": [2, 1]}"#);
    expect_error(&out, &["range"]);
}

/// A three-step `.pvd` next to its pieces: steps 0 and 1 share points and cells (different
/// fields), step 2 is another mesh.
fn write_series(dir: &Path) {
    let base = read_mesh(repo(MESH).as_ref()).unwrap();
    let mut files = Vec::new();
    for k in 0..3 {
        let mut m = if k == 2 {
            read_mesh(repo("meshes/torus_8k.vtu").as_ref()).unwrap()
        } else {
            base.clone()
        };
        let vals: Vec<f64> = m
            .points
            .iter()
            .map(|p| p[0] * (k as f64 + 1.0) + p[2])
            .collect();
        m.point_fields = vec![RawField {
            name: "u".into(),
            components: 1,
            values: vals,
        }];
        m.cell_fields.clear();
        let name = format!("s_{k}.vtu");
        std::fs::write(
            dir.join(&name),
            to_vtu_bytes(&m, VtuEncoding::AppendedRaw { zlib: true }),
        )
        .unwrap();
        files.push(name);
    }
    let mut pvd = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (k, f) in files.iter().enumerate() {
        pvd += &format!(
            "<DataSet timestep=\"{}\" part=\"0\" file=\"{f}\"/>\n",
            0.5 * k as f64
        );
    }
    pvd += "</Collection>\n</VTKFile>\n";
    std::fs::write(dir.join("s.pvd"), pvd).unwrap();
}

#[test]
fn series_render_every_step_to_a_pattern() {
    let s = Scratch::new("first-series");
    write_series(&s.0);
    let pvd = s.arg("s.pvd");
    // info lists the steps and their times.
    let (code, out, err) = run_text(&["info", &pvd]);
    assert_eq!(code, 0, "{err}");
    for t in ["s_0.vtu", "s_1.vtu", "s_2.vtu", "3 steps"] {
        assert!(out.contains(t), "info lacks {t:?}:\n{out}");
    }
    let pat = s.arg("frames/f_%02d.png");
    let out = run(&["render", &pvd, "--size", "40x40", "-o", &pat, "--stats"]);
    expect_ok(&out);
    assert_eq!(
        list_dir(&s.path("frames")),
        ["f_00.png", "f_01.png", "f_02.png"]
    );
    let err = stderr(&out);
    assert!(
        err.contains("rendered 3 steps") && err.contains("2 meshes built, 1 field swaps"),
        "{err}"
    );
    let text = stdout(&out);
    assert!(
        text.contains("step 1 (t = 0.5)") && text.contains("field swap"),
        "{text}"
    );
    let f: Vec<Vec<u8>> = (0..3)
        .map(|k| std::fs::read(s.path(&format!("frames/f_{k:02}.png"))).unwrap())
        .collect();
    assert!(f[0] != f[1] && f[1] != f[2]);
    // --steps picks; the index in the name is the position in the collection; step 0 fixes
    // the scene whichever steps are chosen, so the frames are the same.
    let pat2 = s.arg("sel/g_%d.png");
    let out = run(&[
        "render", &pvd, "-q", "--size", "40x40", "-o", &pat2, "--steps", "1:3",
    ]);
    expect_ok(&out);
    assert_eq!(list_dir(&s.path("sel")), ["g_1.png", "g_2.png"]);
    assert!(std::fs::read(s.path("sel/g_1.png")).unwrap() == f[1]);
    assert!(std::fs::read(s.path("sel/g_2.png")).unwrap() == f[2]);
    // With the scene written out (its range fixed), one step by --time-step to a plain name
    // is that frame too; the default is the last step.
    let sc = s.arg("s.json");
    expect_ok(&run(&["scene", &pvd, "--size", "40x40", "-o", &sc]));
    let pat3 = s.arg("withscene/h_%d.png");
    expect_ok(&run(&["render", &pvd, "-q", "--scene", &sc, "-o", &pat3]));
    let h = |k: usize| std::fs::read(s.path(&format!("withscene/h_{k}.png"))).unwrap();
    let one = s.arg("one.png");
    expect_ok(&run(&[
        "render",
        &pvd,
        "-q",
        "--scene",
        &sc,
        "-o",
        &one,
        "--time-step",
        "1",
    ]));
    assert!(std::fs::read(&one).unwrap() == h(1));
    let last = s.arg("last.png");
    expect_ok(&run(&["render", &pvd, "-q", "--scene", &sc, "-o", &last]));
    assert!(std::fs::read(&last).unwrap() == h(2));
    assert!(h(0) != h(1));
    // Several steps to one name, a step out of range, a bad slice.
    expect_error(
        &run(&["render", &pvd, "-o", &s.arg("x.png"), "--steps", "0:2"]),
        &["2 steps would all be written to", "%04d"],
    );
    expect_error(
        &run(&["render", &pvd, "-o", &s.arg("x.png"), "--time-step", "3"]),
        &["3"],
    );
    expect_error(
        &run(&["render", &pvd, "-o", &pat, "--steps", "a:b"]),
        &["--steps"],
    );
    assert!(!s.path("x.png").exists());
}

#[test]
fn info_describes_regular_grids_and_files_with_time_steps() {
    let (code, out, err) = run_text(&["info", &repo("tests/data/vtu/wavelet_lzma.vti")]);
    assert_eq!(code, 0, "{err}");
    for t in ["6 x 5 x 4", "RTData"] {
        assert!(out.contains(t), "info lacks {t:?}:\n{out}");
    }
    let (code, out, err) = run_text(&["info", &repo("tests/data/gmsh/mixed_41.msh")]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("time step"), "{out}");
    assert!(
        out.contains("hexahedron") || out.contains("hexahedra"),
        "{out}"
    );
}
