//! The camera options of `render` through the real binary: absolute overrides equal a scene
//! file with that camera, the moves (azimuth, elevation, zoom) as `--print-camera` reports
//! them, `--orbit` frames equal individually rendered azimuths, animations (GIF, APNG; MP4
//! refused without ffmpeg), one-line errors for every bad value, and the output rules.

use crate::common;

use std::process::Command;

use common::bin::{expect_error, expect_ok, repo, run, stdout, Scratch, BIN};
use common::images::png_rgba;

const MESH: &str = "meshes/sphere_5k.vtu";

/// The committed sphere's scene at `w × h` with `camera` (a scene file's camera object).
fn scene_text(w: u32, h: u32, camera: &str) -> String {
    format!(
        r#"{{
  "image": {{"width": {w}, "height": {h}}},
  "camera": {camera},
  "field": "f",
  "transfer_function": {{
    "color":   [[0.00, 0.10, 0.10, 0.60], [0.30, 0.10, 0.60, 0.90], [0.55, 0.20, 0.90, 0.30], [0.80, 1.00, 0.85, 0.10], [1.20, 1.00, 0.15, 0.05]],
    "opacity": [[0.00, 0.00], [0.10, 0.00], [0.40, 0.15], [0.70, 0.35], [1.20, 0.90]],
    "unit_distance": 0.35,
    "opacity_model": "attenuation"
  }},
  "background": [0, 0, 0, 1]
}}"#
    )
}

const CAMERA: &str = r#"{"projection": "perspective", "eye": [2.916, -2.43, 1.944], "target": [0.1, 0, -0.05], "up": [0, 0, 1], "fov_y_deg": 30}"#;

/// Write the sphere scene with `camera` to `name` in `d`; its path.
fn write_scene(d: &Scratch, name: &str, w: u32, h: u32, camera: &str) -> String {
    std::fs::write(d.path(name), scene_text(w, h, camera)).unwrap();
    d.arg(name)
}

/// `render` of the sphere with `scene` and extra arguments (quiet).
fn render(scene: &str, extra: &[&str]) -> std::process::Output {
    let m = repo(MESH);
    let mut args = vec!["render", &m, "--scene", scene, "--quiet"];
    args.extend_from_slice(extra);
    run(&args)
}

/// The cameras printed by --print-camera, one JSON object per line.
fn printed(out: &std::process::Output) -> Vec<serde_json::Value> {
    expect_ok(out);
    stdout(out)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a camera object"))
        .collect()
}

fn vec3(c: &serde_json::Value, key: &str) -> [f64; 3] {
    let a = c[key].as_array().expect("an array");
    [0, 1, 2].map(|i| a[i].as_f64().unwrap())
}

fn max_diff(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

#[test]
fn overrides_equal_a_scene_file_with_that_camera() {
    let d = Scratch::new("camcli-override");
    let base = write_scene(&d, "base.json", 24, 20, CAMERA);
    // Absolute overrides.
    let out = render(
        &base,
        &[
            "--eye",
            "1.5,-3,2",
            "--target",
            "0.1,0,0",
            "--up",
            "0,0.2,1",
            "--fov",
            "40",
            "-o",
            &d.arg("a.png"),
            "--raw",
            &d.arg("a.npy"),
        ],
    );
    expect_ok(&out);
    let same = write_scene(
        &d,
        "same.json",
        24,
        20,
        r#"{"eye": [1.5, -3, 2], "target": [0.1, 0, 0], "up": [0, 0.2, 1], "fov_y_deg": 40}"#,
    );
    expect_ok(&render(
        &same,
        &["-o", &d.arg("b.png"), "--raw", &d.arg("b.npy")],
    ));
    let (a, b) = (
        std::fs::read(d.path("a.npy")).unwrap(),
        std::fs::read(d.path("b.npy")).unwrap(),
    );
    assert_eq!(a, b, "--eye/--target/--up/--fov differ from the scene file");
    // The printed camera of the moves, written into a scene file, renders the same image.
    let out = render(
        &base,
        &[
            "--azimuth",
            "37",
            "--elevation",
            "-20",
            "--zoom",
            "1.5",
            "--print-camera",
            "-o",
            &d.arg("c.png"),
            "--raw",
            &d.arg("c.npy"),
        ],
    );
    let cams = printed(&out);
    assert_eq!(cams.len(), 1);
    let moved = write_scene(&d, "moved.json", 24, 20, &cams[0].to_string());
    expect_ok(&render(
        &moved,
        &["-o", &d.arg("e.png"), "--raw", &d.arg("e.npy")],
    ));
    assert_eq!(
        std::fs::read(d.path("c.npy")).unwrap(),
        std::fs::read(d.path("e.npy")).unwrap(),
        "the moved camera differs from the scene file of its printed camera"
    );
    // The moves keep the target and up, zoom divides the distance.
    let c = &cams[0];
    assert_eq!(vec3(c, "target"), [0.1, 0.0, -0.05]);
    assert_eq!(vec3(c, "up"), [0.0, 0.0, 1.0]);
    let eye = vec3(c, "eye");
    let r = |e: [f64; 3]| ((e[0] - 0.1).powi(2) + e[1].powi(2) + (e[2] + 0.05).powi(2)).sqrt();
    let r0 = r([2.916, -2.43, 1.944]);
    assert!((r(eye) * 1.5 - r0).abs() < 1e-9, "{} vs {r0}", r(eye));
    // Elevation: from asin(1.994 / r0) down by 20°.
    let e0 = (1.994f64 / r0).asin().to_degrees();
    let e1 = ((eye[2] + 0.05) / r(eye)).asin().to_degrees();
    assert!(
        (e1 - (e0 - 20.0)).abs() < 1e-9,
        "elevation {e1}, want {}",
        e0 - 20.0
    );
    // Azimuth: the horizontal angle about +z grew by 37°.
    let h0 = (-2.43f64).atan2(2.816).to_degrees();
    let h1 = eye[1].atan2(eye[0] - 0.1).to_degrees();
    assert!((h1 - h0 - 37.0).abs() < 1e-9, "azimuth {h1} from {h0}");
}

#[test]
fn an_orthographic_zoom_divides_the_height() {
    let d = Scratch::new("camcli-ortho");
    let s = write_scene(
        &d,
        "o.json",
        16,
        16,
        r#"{"projection": "orthographic", "eye": [3, 0, 0], "target": [0, 0, 0], "up": [0, 0, 1], "height": 2.5}"#,
    );
    let out = render(
        &s,
        &["--zoom", "2", "--print-camera", "-o", &d.arg("o.png")],
    );
    let c = &printed(&out)[0];
    assert_eq!(c["projection"], "orthographic");
    assert_eq!(c["height"].as_f64(), Some(1.25));
    assert_eq!(vec3(c, "eye"), [3.0, 0.0, 0.0]);
    let out = render(&s, &["--fov", "30", "-o", &d.arg("p.png")]);
    expect_error(&out, &["--fov", "orthographic"]);
}

#[test]
fn four_quarter_turns_are_one_full_turn() {
    let d = Scratch::new("camcli-turns");
    let base = write_scene(&d, "base.json", 20, 20, CAMERA);
    let quarter = ["--azimuth", "90"];
    let four: Vec<&str> = quarter.iter().cycle().take(8).copied().collect();
    let four_png = d.arg("four.png");
    let mut args = four.clone();
    args.extend(["--print-camera", "-o", &four_png]);
    let four_cam = printed(&render(&base, &args))[0].clone();
    let full = printed(&render(
        &base,
        &[
            "--azimuth",
            "360",
            "--print-camera",
            "-o",
            &d.arg("full.png"),
        ],
    ))[0]
        .clone();
    let eye0 = [2.916, -2.43, 1.944];
    assert!(max_diff(vec3(&four_cam, "eye"), eye0) < 1e-6);
    assert!(max_diff(vec3(&full, "eye"), eye0) < 1e-6);
    assert!(max_diff(vec3(&four_cam, "eye"), vec3(&full, "eye")) < 1e-6);
    assert_eq!(
        png_rgba(&d.path("four.png")),
        png_rgba(&d.path("full.png")),
        "4 × 90° and 360° give different images"
    );
    // Chained: each turn from the scene file written from the previous printed camera, with
    // an up vector off the axes (no exact sines help).
    let mut cam = r#"{"eye": [2.916, -2.43, 1.944], "target": [0.1, 0.2, -0.05], "up": [0.1, -0.3, 1], "fov_y_deg": 30}"#.to_string();
    let start: serde_json::Value = serde_json::from_str(&cam).unwrap();
    for k in 0..4 {
        let s = write_scene(&d, &format!("chain{k}.json"), 8, 8, &cam);
        let c = printed(&render(
            &s,
            &[
                "--azimuth",
                "90",
                "--print-camera",
                "-o",
                &d.arg("chain.png"),
            ],
        ));
        cam = c[0].to_string();
    }
    let end: serde_json::Value = serde_json::from_str(&cam).unwrap();
    assert!(
        max_diff(vec3(&end, "eye"), vec3(&start, "eye")) < 1e-6,
        "{cam}"
    );
    let quarter_once = printed(&render(
        &write_scene(&d, "q.json", 8, 8, &start.to_string()),
        &["--azimuth", "90", "--print-camera", "-o", &d.arg("q.png")],
    ));
    assert!(max_diff(vec3(&quarter_once[0], "eye"), vec3(&start, "eye")) > 1.0);
}

#[test]
fn orbit_frames_equal_individual_azimuths() {
    let d = Scratch::new("camcli-orbit");
    let base = write_scene(&d, "base.json", 20, 16, CAMERA);
    let out = render(
        &base,
        &[
            "--orbit",
            "3",
            "--elevation",
            "15",
            "-o",
            &d.arg("frames/f_%04d.png"),
            "--raw",
            &d.arg("frames/r_%d.npy"),
            "--print-camera",
        ],
    );
    let cams = printed(&out);
    assert_eq!(cams.len(), 3);
    for (k, az) in ["0", "120", "240"].iter().enumerate() {
        let out = render(
            &base,
            &[
                "--azimuth",
                az,
                "--elevation",
                "15",
                "-o",
                &d.arg("one.png"),
                "--raw",
                &d.arg("one.npy"),
                "--print-camera",
            ],
        );
        assert_eq!(printed(&out)[0], cams[k], "camera of frame {k}");
        assert_eq!(
            std::fs::read(d.path(&format!("frames/r_{k}.npy"))).unwrap(),
            std::fs::read(d.path("one.npy")).unwrap(),
            "frame {k} differs from --azimuth {az}"
        );
        assert_eq!(
            png_rgba(&d.path(&format!("frames/f_{k:04}.png"))),
            png_rgba(&d.path("one.png"))
        );
    }
    let mut names = common::bin::list_dir(&d.path("frames"));
    names.sort();
    assert_eq!(
        names,
        [
            "f_0000.png",
            "f_0001.png",
            "f_0002.png",
            "r_0.npy",
            "r_1.npy",
            "r_2.npy"
        ]
    );
}

#[test]
fn animations_hold_every_frame() {
    use image::AnimationDecoder;
    let d = Scratch::new("camcli-anim");
    let base = write_scene(&d, "base.json", 18, 14, CAMERA);
    // GIF as -o: no frame files.
    expect_ok(&render(
        &base,
        &["--orbit", "5", "-o", &d.arg("o.gif"), "--fps", "10"],
    ));
    let f = std::fs::File::open(d.path("o.gif")).unwrap();
    let dec = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(f)).unwrap();
    let frames = dec.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 5);
    for fr in &frames {
        assert_eq!(fr.buffer().dimensions(), (18, 14));
        assert_eq!(fr.delay().numer_denom_ms(), (100, 1));
    }
    assert_eq!(
        d.entries(),
        ["base.json", "o.gif"],
        "only the animation is written"
    );
    // APNG next to the frame pattern: lossless, so its frames equal the PNG frames.
    expect_ok(&render(
        &base,
        &[
            "--orbit",
            "4",
            "-o",
            &d.arg("p/f_%d.png"),
            "--animate",
            &d.arg("p/a.apng"),
        ],
    ));
    let dec = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(d.path("p/a.apng")).unwrap(),
    ));
    let mut reader = dec.read_info().unwrap();
    let actl = reader.info().animation_control.expect("an acTL chunk");
    assert_eq!(actl.num_frames, 4);
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    for k in 0..4 {
        let info = reader.next_frame(&mut buf).unwrap();
        let fc = reader.info().frame_control.expect("an fcTL chunk");
        assert_eq!((fc.delay_num, fc.delay_den), (1000, 24000));
        let (w, h, px) = png_rgba(&d.path(&format!("p/f_{k}.png")));
        assert_eq!((info.width, info.height), (w, h));
        assert_eq!(&buf[..info.buffer_size()], &px[..], "APNG frame {k}");
    }
}

#[test]
fn a_series_animates_its_steps() {
    use image::AnimationDecoder;
    let d = Scratch::new("camcli-series");
    std::fs::copy(repo(MESH), d.path("s.vtu")).unwrap();
    std::fs::write(
        d.path("s.pvd"),
        r#"<?xml version="1.0"?>
<VTKFile type="Collection" version="0.1"><Collection>
<DataSet timestep="0" file="s.vtu"/><DataSet timestep="1" file="s.vtu"/><DataSet timestep="2" file="s.vtu"/>
</Collection></VTKFile>"#,
    )
    .unwrap();
    let base = write_scene(&d, "base.json", 12, 12, CAMERA);
    let pvd = d.arg("s.pvd");
    let out = run(&[
        "render",
        &pvd,
        "--scene",
        &base,
        "--quiet",
        "-o",
        &d.arg("s.gif"),
    ]);
    expect_ok(&out);
    let f = std::fs::File::open(d.path("s.gif")).unwrap();
    let dec = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(f)).unwrap();
    assert_eq!(dec.into_frames().collect_frames().unwrap().len(), 3);
    // An orbit of a series without --steps turns about one step.
    let out = run(&[
        "render",
        &pvd,
        "--scene",
        &base,
        "--quiet",
        "--orbit",
        "2",
        "-o",
        &d.arg("o_%d.png"),
    ]);
    expect_ok(&out);
    assert!(d.path("o_1.png").exists() && !d.path("o_2.png").exists());
    // With --steps the camera turns 360/N degrees per step while the steps run: frame k
    // (step k) is the orbit's frame k of that step (the steps are the same mesh here).
    let out = run(&[
        "render",
        &pvd,
        "--scene",
        &base,
        "--quiet",
        "--orbit",
        "3",
        "--steps",
        "0:3",
        "-o",
        &d.arg("x_%d.png"),
    ]);
    expect_ok(&out);
    let out = run(&[
        "render",
        &pvd,
        "--scene",
        &base,
        "--quiet",
        "--orbit",
        "3",
        "-o",
        &d.arg("y_%d.png"),
    ]);
    expect_ok(&out);
    for k in 0..3 {
        let x = png_rgba(&d.path(&format!("x_{k}.png")));
        let y = png_rgba(&d.path(&format!("y_{k}.png")));
        assert!(x == y, "series frame {k} differs from orbit frame {k}");
    }
    let a = png_rgba(&d.path("x_0.png"));
    let b = png_rgba(&d.path("x_1.png"));
    assert!(a != b, "the camera turned between steps");
}

#[test]
fn mp4_without_ffmpeg_is_one_line() {
    let d = Scratch::new("camcli-mp4");
    let base = write_scene(&d, "base.json", 8, 8, CAMERA);
    let empty = d.dir("bin");
    let m = repo(MESH);
    let out = Command::new(BIN)
        .args(["render", &m, "--scene", &base, "--orbit", "2", "-o"])
        .arg(d.path("o.mp4"))
        .env("PATH", &empty)
        .output()
        .unwrap();
    expect_error(&out, &["ffmpeg", "PATH"]);
    assert!(!d.path("o.mp4").exists());
}

/// A stand-in `ffmpeg` (a shell script) in `dir`: it writes to its last argument how many
/// frames it found beside its `-i` pattern and the frame rate it was given, or fails.
fn fake_ffmpeg(dir: &std::path::Path, fail: bool) {
    use std::os::unix::fs::PermissionsExt;
    let body = if fail {
        "echo \"Unknown encoder 'libx264'\" >&2\necho second line >&2\nexit 1\n".to_string()
    } else {
        r#"prev=""; input=""; rate=""
for a in "$@"; do
  if [ "$prev" = "-i" ]; then input="$a"; fi
  if [ "$prev" = "-framerate" ]; then rate="$a"; fi
  prev="$a"; last="$a"
done
n=$(ls "$(dirname "$input")" | grep -c '^f_[0-9]*\.png$')
echo "fake mp4: $n frames at $rate fps" > "$last"
"#
        .to_string()
    };
    let p = dir.join("ffmpeg");
    std::fs::write(&p, format!("#!/bin/sh\n{body}")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn mp4_goes_through_ffmpeg_in_a_temporary_directory() {
    let d = Scratch::new("camcli-ffmpeg");
    let base = write_scene(&d, "base.json", 8, 6, CAMERA);
    let m = repo(MESH);
    let tmp = d.dir("tmp");
    for fail in [false, true] {
        let bin = d.dir(if fail { "bad" } else { "good" });
        fake_ffmpeg(&bin, fail);
        let path = format!("{}:/usr/bin:/bin", bin.display());
        let out = Command::new(BIN)
            .args(["render", &m, "--scene", &base, "--quiet", "--orbit", "3"])
            .args(["--fps", "12", "-o"])
            .arg(d.path("o.mp4"))
            .env("PATH", &path)
            .env("TMPDIR", &tmp)
            .output()
            .unwrap();
        if fail {
            expect_error(&out, &["o.mp4", "ffmpeg failed", "Unknown encoder"]);
        } else {
            expect_ok(&out);
            assert_eq!(
                std::fs::read_to_string(d.path("o.mp4")).unwrap(),
                "fake mp4: 3 frames at 12 fps\n"
            );
            std::fs::remove_file(d.path("o.mp4")).unwrap();
        }
        assert!(!d.path("o.mp4").exists() || !fail);
        assert!(
            common::bin::list_dir(&tmp).is_empty(),
            "temporary frames left: {:?}",
            common::bin::list_dir(&tmp)
        );
    }
}

#[test]
fn kept_frames_are_budgeted_first() {
    let d = Scratch::new("camcli-budget");
    let base = write_scene(&d, "base.json", 256, 256, CAMERA);
    let m = repo(MESH);
    let out = run(&[
        "--max-memory",
        "5M",
        "render",
        &m,
        "--scene",
        &base,
        "--orbit",
        "1000",
        "-o",
        &d.arg("o.gif"),
    ]);
    expect_error(
        &out,
        &["too large", "1000 animation frames of 256x256", "262.1 MB"],
    );
    assert_eq!(d.entries(), ["base.json"]);
}

#[test]
fn bad_values_are_one_line_errors() {
    let d = Scratch::new("camcli-bad");
    let base = write_scene(&d, "base.json", 8, 8, CAMERA);
    let png = d.arg("x.png");
    let pat = d.arg("f_%d.png");
    let gif = d.arg("x.gif");
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec!["--eye", "1,2", "-o", &png], vec!["--eye", "X,Y,Z"]),
        (
            vec!["--eye", "nan,0,0", "-o", &png],
            vec!["--eye", "finite"],
        ),
        (
            vec!["--target", "1,inf,0", "-o", &png],
            vec!["--target", "finite"],
        ),
        (
            vec!["--eye", "1e300,0,0", "-o", &png],
            vec!["--eye", "range"],
        ),
        (vec!["--up", "0,0,0", "-o", &png], vec!["--up", "zero"]),
        (
            vec!["--up", "2.816,-2.43,1.994", "-o", &png],
            vec!["--up", "parallel"],
        ),
        (
            vec!["--eye", "0.1,0,-0.05", "-o", &png],
            vec!["--eye", "coincide"],
        ),
        (vec!["--fov", "0", "-o", &png], vec!["--fov", "(0, 180)"]),
        (vec!["--fov", "180", "-o", &png], vec!["--fov", "(0, 180)"]),
        (vec!["--fov", "-5", "-o", &png], vec!["--fov", "(0, 180)"]),
        (
            vec!["--zoom", "0", "-o", &png],
            vec!["--zoom", "greater than 0"],
        ),
        (
            vec!["--zoom", "-2", "-o", &png],
            vec!["--zoom", "greater than 0"],
        ),
        (
            vec!["--orbit", "-3", "-o", &pat],
            vec!["--orbit", "number of frames"],
        ),
        (vec!["--zoom", "nan", "-o", &png], vec!["--zoom", "finite"]),
        (
            vec!["--azimuth", "inf", "-o", &png],
            vec!["--azimuth", "finite"],
        ),
        (
            vec!["--azimuth", "x", "-o", &png],
            vec!["--azimuth", "angle"],
        ),
        (
            vec!["--elevation", "80", "-o", &png],
            vec!["--elevation 80", "89.999"],
        ),
        (
            vec!["--elevation", "-120", "-o", &png],
            vec!["--elevation -120", "pole"],
        ),
        (
            vec!["--elevation", "40", "--elevation", "40", "-o", &png],
            vec!["--elevation 40", "89.999"],
        ),
        (
            vec!["--orbit", "0", "-o", &pat],
            vec!["--orbit", "1 to 100000"],
        ),
        (
            vec!["--orbit", "100001", "-o", &pat],
            vec!["--orbit", "1 to 100000"],
        ),
        (vec!["--orbit", "4", "-o", &png], vec!["--orbit 4", "%d"]),
        (
            vec!["--orbit", "4", "-o", &pat, "--raw", &png],
            vec!["--raw", "%d"],
        ),
        (
            vec!["--animate", &gif, "-o", &gif],
            vec!["--animate", "already"],
        ),
        (
            vec!["--animate", &png, "-o", &pat],
            vec!["--animate", ".gif"],
        ),
        (
            vec!["--animate", &gif, "-o", &png],
            vec!["--animate", "pattern"],
        ),
        (vec!["--fps", "0", "-o", &gif], vec!["--fps", "more than 0"]),
        (vec!["--fps", "24", "-o", &png], vec!["--fps", "animations"]),
        (
            vec!["--view", "+x", "--eye", "1,1,1", "-o", &png],
            vec!["--view", "--eye"],
        ),
    ];
    for (args, fragments) in cases {
        let out = render(&base, &args);
        let line = expect_error(&out, &fragments);
        eprintln!("{line}");
        assert_eq!(d.entries(), ["base.json"], "{args:?} wrote something");
    }
}

#[test]
fn view_with_a_scene_file_keeps_target_and_distance() {
    let d = Scratch::new("camcli-view");
    let base = write_scene(&d, "base.json", 8, 8, CAMERA);
    let c = &printed(&render(
        &base,
        &["--view", "+x", "--print-camera", "-o", &d.arg("v.png")],
    ))[0];
    let r0 = (2.816f64.powi(2) + 2.43f64.powi(2) + 1.994f64.powi(2)).sqrt();
    let eye = vec3(c, "eye");
    assert!(max_diff(eye, [0.1 - r0, 0.0, -0.05]) < 1e-12, "{eye:?}");
    assert_eq!(vec3(c, "target"), [0.1, 0.0, -0.05]);
    assert_eq!(vec3(c, "up"), [0.0, 0.0, 1.0]);
    // Without a scene the default camera moves too (and prints the same way).
    let m = repo(MESH);
    let out = run(&[
        "render",
        &m,
        "--size",
        "8x8",
        "--quiet",
        "--view",
        "-z",
        "--elevation",
        "-10",
        "--print-camera",
        "-o",
        &d.arg("w.png"),
    ]);
    let c = &printed(&out)[0];
    assert_eq!(vec3(c, "up"), [0.0, 1.0, 0.0]);
}

#[test]
fn orbit_outputs_never_replace_inputs() {
    let d = Scratch::new("camcli-outputs");
    std::fs::copy(repo(MESH), d.path("m.vtu")).unwrap();
    // A frame name that is (a hard link to) the input mesh.
    std::fs::hard_link(d.path("m.vtu"), d.path("f_0002.png")).unwrap();
    let before = std::fs::read(d.path("m.vtu")).unwrap();
    let base = write_scene(&d, "base.json", 8, 8, CAMERA);
    let m = d.arg("m.vtu");
    let out = run(&[
        "render",
        &m,
        "--scene",
        &base,
        "--orbit",
        "4",
        "-o",
        &d.arg("f_%04d.png"),
    ]);
    expect_error(&out, &["f_0002.png", "input"]);
    assert_eq!(std::fs::read(d.path("m.vtu")).unwrap(), before);
    assert_eq!(d.entries(), ["base.json", "f_0002.png", "m.vtu"]);
    // The animation may not be an input either, nor one of the frames.
    std::fs::hard_link(d.path("m.vtu"), d.path("a.gif")).unwrap();
    let out = run(&[
        "render",
        &m,
        "--scene",
        &base,
        "--orbit",
        "2",
        "-o",
        &d.arg("g_%d.png"),
        "--animate",
        &d.arg("a.gif"),
    ]);
    expect_error(&out, &["a.gif", "input"]);
    assert_eq!(std::fs::read(d.path("m.vtu")).unwrap(), before);
    let out = run(&[
        "render",
        &m,
        "--scene",
        &base,
        "--orbit",
        "2",
        "-o",
        &d.arg("g_%d.png"),
        "--raw",
        &d.arg("g_%d.png"),
    ]);
    expect_error(&out, &["g_0.png"]);
    assert_eq!(d.entries(), ["a.gif", "base.json", "f_0002.png", "m.vtu"]);
}

#[test]
fn a_piped_scene_works_with_and_without_camera_options() {
    // The scene is read once (a pipe cannot be read twice), camera options included.
    use std::io::Write;
    let d = Scratch::new("camcli-pipe");
    let m = repo(MESH);
    let text = scene_text(8, 8, CAMERA);
    let mut pictures = Vec::new();
    for (extra, png) in [(&[][..], "p.png"), (&["--azimuth", "40"][..], "q.png")] {
        let mut child = Command::new(BIN)
            .args(["render", &m, "--scene", "/dev/stdin", "--quiet", "-o"])
            .arg(d.path(png))
            .args(extra)
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        child
            .stdin
            .take()
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
        let out = child.wait_with_output().unwrap();
        expect_ok(&out);
        pictures.push(std::fs::read(d.path(png)).unwrap());
    }
    assert_ne!(pictures[0], pictures[1], "--azimuth moved the camera");
}

/// The sphere scene at `w × h` with `camera` and the extra keys `extra` (`,"k": v…`).
fn scene_with(w: u32, h: u32, camera: &str, extra: &str) -> String {
    let s = scene_text(w, h, camera);
    let end = s.rfind('}').unwrap();
    format!("{}{extra}\n}}", &s[..end])
}

#[test]
fn a_camera_path_holds_its_keys_and_moves_between_them() {
    let d = Scratch::new("camcli-path");
    let keys = [
        (0, "[2.9, -2.4, 1.9]", "[0, 0, 0]", ""),
        (4, "[0.5, 3.5, 1.0]", "[0.1, 0, 0]", r#", "fov_y_deg": 40"#),
        (8, "[-3, 0.5, 2.5]", "[0, 0, 0.2]", ""),
    ];
    let list: Vec<String> = keys
        .iter()
        .map(|(f, e, t, x)| {
            format!(r#"{{"frame": {f}, "eye": {e}, "target": {t}, "up": [0, 0, 1]{x}}}"#)
        })
        .collect();
    for interp in ["spline", "linear"] {
        let path = format!(
            r#","camera_path": {{"interpolation": "{interp}", "keys": [{}]}}"#,
            list.join(", ")
        );
        std::fs::write(d.path("p.json"), scene_with(20, 16, CAMERA, &path)).unwrap();
        let out = render(
            &d.arg("p.json"),
            &["-o", &d.arg(&format!("{interp}_%d.png"))],
        );
        expect_ok(&out);
        assert!(d.path(&format!("{interp}_8.png")).exists());
        assert!(!d.path(&format!("{interp}_9.png")).exists());
        // At a key's frame, the key's camera exactly: the same picture as a scene with it.
        for (f, e, t, x) in keys {
            let cam = format!(
                r#"{{"projection": "perspective", "eye": {e}, "target": {t}, "up": [0, 0, 1]{}}}"#,
                if x.is_empty() {
                    r#", "fov_y_deg": 30"#
                } else {
                    x
                }
            );
            let one = write_scene(&d, "one.json", 20, 16, &cam);
            expect_ok(&render(&one, &["-o", &d.arg("one.png")]));
            assert_eq!(
                png_rgba(&d.path(&format!("{interp}_{f}.png"))),
                png_rgba(&d.path("one.png")),
                "{interp}: frame {f}"
            );
        }
        // Between keys the camera moves: neighbouring frames differ.
        assert_ne!(
            png_rgba(&d.path(&format!("{interp}_1.png"))),
            png_rgba(&d.path(&format!("{interp}_2.png")))
        );
    }
    // The spline and the lines agree at the keys and differ between them.
    assert_ne!(
        png_rgba(&d.path("spline_2.png")),
        png_rgba(&d.path("linear_2.png"))
    );
    // Conflicts and bad paths are one-line errors.
    let p = d.arg("p.json");
    expect_error(
        &render(&p, &["--orbit", "3", "-o", &d.arg("o_%d.png")]),
        &["--orbit", "camera_path"],
    );
    expect_error(
        &render(&p, &["--azimuth", "10", "-o", &d.arg("o_%d.png")]),
        &["camera options", "camera_path"],
    );
    expect_error(
        &render(&p, &["-o", &d.arg("one.png")]),
        &["camera_path", "9 frames", "%d"],
    );
    for (keys, frags) in [
        (
            r#"[{"frame": 0, "eye": [3, 0, 0], "target": [0, 0, 0], "up": [0, 0, 1]}]"#,
            vec!["camera_path.keys", "2 to"],
        ),
        (
            r#"[{"frame": 1, "eye": [3, 0, 0], "target": [0, 0, 0], "up": [0, 0, 1]}, {"frame": 2, "eye": [0, 3, 0], "target": [0, 0, 0], "up": [0, 0, 1]}]"#,
            vec!["keys[0].frame", "frame 0"],
        ),
        (
            r#"[{"frame": 0, "eye": [3, 0, 0], "target": [0, 0, 0], "up": [0, 0, 1]}, {"frame": 0, "eye": [0, 3, 0], "target": [0, 0, 0], "up": [0, 0, 1]}]"#,
            vec!["keys[1].frame", "increase"],
        ),
        (
            r#"[{"frame": 0, "eye": [3, 0, 0], "target": [0, 0, 0], "up": [1, 0, 0]}, {"frame": 2, "eye": [0, 3, 0], "target": [0, 0, 0], "up": [0, 0, 1]}]"#,
            vec!["keys[0]", "parallel"],
        ),
        (
            r#"[{"frame": 0, "eye": [3, 0, 0], "target": [0, 0, 0], "up": [0, 0, 1], "zoom": 2}, {"frame": 2, "eye": [0, 3, 0], "target": [0, 0, 0], "up": [0, 0, 1]}]"#,
            vec!["zoom"],
        ),
    ] {
        std::fs::write(
            d.path("bad.json"),
            scene_with(
                8,
                8,
                CAMERA,
                &format!(r#","camera_path": {{"keys": {keys}}}"#),
            ),
        )
        .unwrap();
        expect_error(
            &render(&d.arg("bad.json"), &["-o", &d.arg("b_%d.png")]),
            &frags,
        );
    }
}

/// The sphere with a transfer function whose top 5 % is an opaque magenta, the rest a
/// faint blue-green ramp: a colour few pixels have, far from all the others.
fn rare_colour_scene(d: &Scratch) -> String {
    std::fs::write(
        d.path("rare.json"),
        format!(
            r#"{{"image": {{"width": 48, "height": 40}}, "camera": {CAMERA}, "field": "f",
  "transfer_function": {{
    "color": [[0.0, 0.0, 0.2, 0.3], [0.99, 0.1, 0.9, 0.6], [1.0, 1.0, 0.0, 1.0], [1.06, 1.0, 0.0, 1.0]],
    "opacity": [[0.0, 0.05], [0.99, 0.3], [1.0, 1.0], [1.06, 1.0]],
    "unit_distance": 0.35}},
  "background": [1, 1, 1, 1]}}"#
        ),
    )
    .unwrap();
    d.arg("rare.json")
}

#[test]
fn gif_frames_show_every_pixel_the_png_frames_show() {
    use image::AnimationDecoder;
    let d = Scratch::new("camcli-gif-rare");
    let scene = rare_colour_scene(&d);
    expect_ok(&render(&scene, &["--orbit", "6", "-o", &d.arg("o.gif")]));
    expect_ok(&render(&scene, &["--orbit", "6", "-o", &d.arg("f_%d.png")]));
    let f = std::fs::File::open(d.path("o.gif")).unwrap();
    let gif = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(f))
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap();
    assert_eq!(gif.len(), 6);
    let mut magenta = 0;
    for (k, g) in gif.iter().enumerate() {
        let png = image::open(d.path(&format!("f_{k}.png")))
            .unwrap()
            .to_rgba8();
        let mut worst = 0u8;
        for (a, b) in g.buffer().pixels().zip(png.pixels()) {
            let e = (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap();
            worst = worst.max(e);
            magenta += usize::from(b[0] > 200 && b[1] < 60 && b[2] > 200);
        }
        // Within the palette's error: 256 colours over this frame's colours.
        assert!(worst <= 16, "frame {k}: a pixel is off by {worst} of 255");
    }
    assert!(
        magenta > 0,
        "the scene shows no magenta pixel: it tests nothing"
    );
    // The scene is a hard one: the image crate's sampled NeuQuant palette misses by more.
    let mut worst = 0u8;
    for k in 0..6 {
        let png = image::open(d.path(&format!("f_{k}.png")))
            .unwrap()
            .to_rgba8();
        let mut buf = Vec::new();
        {
            let mut enc = image::codecs::gif::GifEncoder::new_with_speed(&mut buf, 10);
            enc.encode_frame(image::Frame::new(png.clone())).unwrap();
        }
        let dec = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(buf)).unwrap();
        let fr = dec.into_frames().collect_frames().unwrap();
        for (a, b) in fr[0].buffer().pixels().zip(png.pixels()) {
            worst = worst.max((0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap());
        }
    }
    assert!(
        worst > 16,
        "NeuQuant is off by {worst} only: the scene tests nothing"
    );
}

#[test]
fn an_interrupted_mp4_encode_leaves_no_frame_behind() {
    use std::os::unix::fs::PermissionsExt;
    let d = Scratch::new("camcli-mp4-int");
    let base = write_scene(&d, "base.json", 8, 6, CAMERA);
    let bin = d.dir("bin");
    let tmp = d.dir("tmp");
    // An ffmpeg that takes its time.
    std::fs::write(bin.join("ffmpeg"), "#!/bin/sh\nexec sleep 5\n").unwrap();
    std::fs::set_permissions(bin.join("ffmpeg"), std::fs::Permissions::from_mode(0o755)).unwrap();
    let mut child = Command::new(BIN)
        .args([
            "render",
            &repo(MESH),
            "--scene",
            &base,
            "--quiet",
            "--orbit",
            "3",
        ])
        .arg("-o")
        .arg(d.path("o.mp4"))
        .env("PATH", format!("{}:/usr/bin:/bin", bin.display()))
        .env("TMPDIR", &tmp)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the frames are in the temporary directory (ffmpeg is then running).
    let mut seen = false;
    for _ in 0..3000 {
        let dirs = common::bin::list_dir(&tmp);
        if dirs
            .iter()
            .any(|n| common::bin::list_dir(&tmp.join(n)).len() >= 3)
        {
            seen = true;
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(seen, "no temporary frames appeared");
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    assert_eq!(child.wait().unwrap().code(), Some(128 + 2));
    assert!(
        common::bin::list_dir(&tmp).is_empty(),
        "left behind: {:?}",
        common::bin::list_dir(&tmp)
    );
    assert!(!d.path("o.mp4").exists());
}
