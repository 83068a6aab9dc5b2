//! Outputs never destroy anything (through the real binary): devices and symbolic links are
//! not renamed over, inputs and other outputs are refused, temporary files are created
//! safely and never left behind, permissions are kept, several outputs are all-or-nothing,
//! concurrent writers both tell the truth, and the image format follows the extension.

use crate::common;

use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::process::{Command, Stdio};
use std::time::Duration;

use common::bin::{expect_error, expect_ok, repo, run, stderr, Scratch, BIN};
use common::images::{is_png, npy_f32, png_rgba};

const MESH: &str = "meshes/sphere_5k.vtu";
const SCENE: &str = "meshes/sphere_5k.scene.json";

/// `render` of the committed sphere at 16×16 with extra arguments.
fn render(extra: &[&str]) -> std::process::Output {
    let (m, s) = (repo(MESH), repo(SCENE));
    let mut args = vec!["render", &m, "--scene", &s, "--size", "16x16", "--quiet"];
    args.extend_from_slice(extra);
    run(&args)
}

fn no_temporaries(dir: &Scratch) {
    let left: Vec<String> = dir
        .entries()
        .into_iter()
        .filter(|n| n.ends_with(".tmp") || n.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left behind: {left:?}");
}

#[test]
fn devices_are_written_not_replaced() {
    // /dev/null stays the null device (as root, a rename would replace it with a file).
    let out = render(&["-o", "/dev/null", "--raw", "/dev/null"]);
    expect_ok(&out);
    let m = std::fs::metadata("/dev/null").unwrap();
    assert!(m.file_type().is_char_device(), "/dev/null was replaced");
    // /dev/stdout: the PNG arrives on the pipe, the symbolic link stays.
    let out = render(&["-o", "/dev/stdout"]);
    expect_ok(&out);
    assert!(is_png(&out.stdout), "no PNG on stdout");
    let l = std::fs::symlink_metadata("/dev/stdout").unwrap();
    assert!(
        l.file_type().is_symlink(),
        "/dev/stdout is no longer a link"
    );
}

#[test]
fn a_symbolic_link_keeps_pointing_at_its_replaced_target() {
    let d = Scratch::new("outputs-link");
    std::fs::write(d.path("real.png"), b"old").unwrap();
    std::os::unix::fs::symlink(d.path("real.png"), d.path("link.png")).unwrap();
    expect_ok(&render(&["-o", &d.arg("link.png")]));
    assert!(std::fs::symlink_metadata(d.path("link.png"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(is_png(&std::fs::read(d.path("real.png")).unwrap()));
    // A dangling link is refused (nothing is created at its target).
    std::os::unix::fs::symlink(d.path("nowhere.png"), d.path("dangling.png")).unwrap();
    expect_error(
        &render(&["-o", &d.arg("dangling.png")]),
        &["dangling.png", "link"],
    );
    assert!(!d.path("nowhere.png").exists());
    no_temporaries(&d);
}

#[test]
fn an_output_may_not_be_an_input_or_another_output() {
    let d = Scratch::new("outputs-inputs");
    let mesh = d.path("m.vtu");
    let scene = d.path("s.json");
    std::fs::copy(repo(MESH), &mesh).unwrap();
    std::fs::copy(repo(SCENE), &scene).unwrap();
    let mesh_bytes = std::fs::read(&mesh).unwrap();
    let scene_bytes = std::fs::read(&scene).unwrap();
    let (m, s) = (d.arg("m.vtu"), d.arg("s.json"));
    let base = ["render", m.as_str(), "--scene", s.as_str(), "--size", "8x8"];
    let with = |extra: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        run(&a)
    };
    // -o is the mesh, the scene, a hard link to the mesh, a link to the scene.
    std::fs::hard_link(&mesh, d.path("hard.png")).unwrap();
    std::os::unix::fs::symlink(&scene, d.path("soft.png")).unwrap();
    for (o, what) in [
        (m.clone(), "input"),
        (s.clone(), "input"),
        (d.arg("hard.png"), "input"),
        (d.arg("soft.png"), "input"),
        (format!("{}/./m.vtu", d.0.display()), "input"),
    ] {
        let out = with(&["-o", &o]);
        expect_error(&out, &[what]);
    }
    // --raw X -o X, and two spellings of one new file.
    expect_error(
        &with(&["-o", &d.arg("x.png"), "--raw", &d.arg("x.png")]),
        &["another output"],
    );
    let dotted = format!("{}/./y.png", d.0.display());
    expect_error(
        &with(&["-o", &d.arg("y.png"), "--depth", &dotted]),
        &["another output"],
    );
    assert_eq!(
        std::fs::read(&mesh).unwrap(),
        mesh_bytes,
        "the mesh changed"
    );
    assert_eq!(
        std::fs::read(&scene).unwrap(),
        scene_bytes,
        "the scene changed"
    );
    assert!(!d.path("x.png").exists() && !d.path("y.png").exists());
    // TetGen: the .ele is an input too when the .node is named.
    let (node, ele) = (repo("meshes/cavity.node"), repo("meshes/cavity.ele"));
    std::fs::copy(&node, d.path("c.node")).unwrap();
    std::fs::copy(&ele, d.path("c.ele")).unwrap();
    let out = run(&[
        "render",
        &d.arg("c.node"),
        "--scene",
        &repo("meshes/cavity.scene.json"),
        "-o",
        &d.arg("c.ele"),
    ]);
    expect_error(&out, &["input"]);
    assert_eq!(
        std::fs::read(d.path("c.ele")).unwrap(),
        std::fs::read(&ele).unwrap()
    );
    no_temporaries(&d);
}

#[test]
fn planted_links_at_old_temporary_names_are_not_followed() {
    // The mesh writer used `<out>.tmp`, the image writer `.<name>.tmp<pid>`: a link planted
    // there redirected the write into another file.
    let d = Scratch::new("outputs-planted");
    std::fs::write(d.path("victim"), b"precious").unwrap();
    std::os::unix::fs::symlink(d.path("victim"), d.path("g.vtu.tmp")).unwrap();
    for pid in 0..64 {
        let _ = std::os::unix::fs::symlink(d.path("victim"), d.path(&format!(".o.png.tmp{pid}")));
    }
    expect_ok(&run(&["generate", "--tets", "48", "-o", &d.arg("g.vtu")]));
    expect_ok(&render(&["-o", &d.arg("o.png")]));
    assert_eq!(std::fs::read(d.path("victim")).unwrap(), b"precious");
    assert!(std::fs::symlink_metadata(d.path("g.vtu.tmp"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::read(d.path("g.vtu"))
        .unwrap()
        .starts_with(b"<?xml"));
}

#[test]
fn permissions_are_kept_and_read_only_files_need_force() {
    let d = Scratch::new("outputs-perms");
    let p = d.path("private.png");
    std::fs::write(&p, b"old").unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
    expect_ok(&render(&["-o", &d.arg("private.png")]));
    assert_eq!(std::fs::metadata(&p).unwrap().mode() & 0o7777, 0o600);
    assert!(is_png(&std::fs::read(&p).unwrap()));
    // A new file gets 0666 less the umask.
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "umask 027; exec '{BIN}' render '{}' --scene '{}' --size 8x8 -o '{}'",
            repo(MESH),
            repo(SCENE),
            d.arg("new.png")
        ))
        .output()
        .unwrap();
    expect_ok(&out);
    assert_eq!(
        std::fs::metadata(d.path("new.png")).unwrap().mode() & 0o777,
        0o640
    );
    // Read-only: refused (unchanged) unless --force; replaced and still read-only with it.
    let ro = d.path("ro.png");
    std::fs::write(&ro, b"keep").unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o444)).unwrap();
    expect_error(
        &render(&["-o", &d.arg("ro.png")]),
        &["read-only", "--force"],
    );
    assert_eq!(std::fs::read(&ro).unwrap(), b"keep");
    expect_ok(&render(&["-o", &d.arg("ro.png"), "--force"]));
    assert!(is_png(&std::fs::read(&ro).unwrap()));
    assert_eq!(std::fs::metadata(&ro).unwrap().mode() & 0o777, 0o444);
    no_temporaries(&d);
}

#[test]
fn one_failing_output_changes_none_of_them() {
    let d = Scratch::new("outputs-atomic");
    std::fs::write(d.path("good.png"), b"old image").unwrap();
    std::fs::write(d.path("good.npy"), b"old raw").unwrap();
    let out = render(&[
        "-o",
        &d.arg("good.png"),
        "--raw",
        &d.arg("good.npy"),
        "--depth",
        &d.arg("missing/depth.npy"),
    ]);
    expect_error(&out, &["missing", "does not exist"]);
    assert_eq!(std::fs::read(d.path("good.png")).unwrap(), b"old image");
    assert_eq!(std::fs::read(d.path("good.npy")).unwrap(), b"old raw");
    // An output that is a directory, or a device other than the null device.
    std::fs::create_dir(d.path("dir.png")).unwrap();
    expect_error(&render(&["-o", &d.arg("dir.png")]), &["directory"]);
    let zero = render(&["-o", &d.arg("good.png"), "--raw", "/dev/zero"]);
    expect_error(&zero, &["device"]);
    assert_eq!(std::fs::read(d.path("good.png")).unwrap(), b"old image");
    no_temporaries(&d);
}

#[test]
fn a_terminating_signal_leaves_no_temporary_file() {
    let d = Scratch::new("outputs-signal");
    // A render long enough to be caught mid-way; its temporary files exist from the start.
    let mut child = Command::new(BIN)
        .args([
            "render",
            &repo("meshes/sphere_10k.vtu"),
            "--scene",
            &repo("meshes/sphere_10k.scene.json"),
            "--size",
            "3000x3000",
            "--threads",
            "1",
            "--quiet",
            "-o",
            &d.arg("big.png"),
            "--raw",
            &d.arg("big.npy"),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut seen = false;
    for _ in 0..4000 {
        if d.entries().iter().any(|n| n.ends_with(".tmp")) {
            seen = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(seen, "no temporary file appeared");
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(128 + 15), "exit code after SIGTERM");
    no_temporaries(&d);
    assert!(!d.path("big.png").exists() && !d.path("big.npy").exists());
}

#[test]
fn concurrent_writers_both_tell_the_truth() {
    let d = Scratch::new("outputs-race");
    // Big enough that the two writes overlap (the old shared `<out>.tmp` name made one of
    // them fail with "No such file" after the other renamed it away).
    for round in 0..3 {
        let spawn = |tets: &str| {
            Command::new(BIN)
                .args(["generate", "--tets", tets, "-o", &d.arg("same.vtu")])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (a, b) = (spawn("300000"), spawn("400000"));
        let (oa, ob) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
        assert!(oa.status.success(), "round {round}: {}", stderr(&oa));
        assert!(ob.status.success(), "round {round}: {}", stderr(&ob));
        // Whichever rename came last, the file is one whole mesh.
        let raw = tetcast::io::read_mesh(&d.path("same.vtu")).unwrap();
        let n = raw.cells.len();
        let sizes =
            [300000usize, 400000].map(|t| 6 * ((t as f64 / 6.0).cbrt().round() as usize).pow(3));
        assert!(sizes.contains(&n), "{n} tets, expected one of {sizes:?}");
        no_temporaries(&d);
    }
}

#[test]
fn the_image_format_follows_the_extension() {
    let d = Scratch::new("outputs-formats");
    for (name, magic) in [
        ("a.png", &b"\x89PNG"[..]),
        ("a.jpg", &b"\xff\xd8\xff"[..]),
        ("a.JPEG", &b"\xff\xd8\xff"[..]),
        ("a.tif", &b"II*\0"[..]),
        ("a.exr", &b"\x76\x2f\x31\x01"[..]),
    ] {
        expect_ok(&render(&["-o", &d.arg(name)]));
        let b = std::fs::read(d.path(name)).unwrap();
        assert!(b.starts_with(magic), "{name}: {:?}", &b[..4]);
    }
    let out = render(&["-o", &d.arg("a.xyz")]);
    expect_error(&out, &["a.xyz", ".png", ".jpg", ".exr"]);
    assert!(!d.path("a.xyz").exists());
}

#[test]
fn transparent_backgrounds_store_straight_colour() {
    let d = Scratch::new("outputs-alpha");
    let scene = std::fs::read_to_string(repo(SCENE)).unwrap();
    let v: serde_json::Value = serde_json::from_str(&scene).unwrap();
    let mut v = v;
    v["background"] = serde_json::json!([0, 0, 0, 0]);
    std::fs::write(d.path("s.json"), v.to_string()).unwrap();
    let out = run(&[
        "render",
        &repo(MESH),
        "--scene",
        &d.arg("s.json"),
        "--size",
        "24x24",
        "-o",
        &d.arg("a.png"),
        "--raw",
        &d.arg("a.npy"),
    ]);
    expect_ok(&out);
    let (_, _, px) = png_rgba(&d.path("a.png"));
    let raw = std::fs::read(d.path("a.npy")).unwrap();
    let floats = npy_f32(&raw);
    assert_eq!(floats.len(), px.len(), "one RGBA float per PNG byte");
    let mut checked = 0;
    for (i, p) in floats.chunks_exact(4).enumerate() {
        let a = p[3] as f64;
        let got = &px[4 * i..4 * i + 4];
        assert_eq!(got[3], (a * 255.0).round() as u8);
        if a > 0.05 {
            for c in 0..3 {
                let want = (p[c] as f64 / a).clamp(0.0, 1.0) * 255.0;
                assert!(
                    (got[c] as f64 - want).abs() <= 0.5 + 1e-6,
                    "pixel {i} channel {c}: {} vs straight {want}",
                    got[c]
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 20, "too few visible pixels ({checked})");
}

/// A one-entry ParaView colour map.
const COLORMAP: &str = r#"[{"Name": "two", "RGBPoints": [0, 0, 0, 1, 1, 1, 0, 0]}]"#;

/// Every file a command reads is an input, declared or not: a colour map, a scene's
/// transfer-function file, a surface and its material library, a depth image.
#[test]
fn files_read_but_not_named_as_inputs_are_inputs_too() {
    let d = Scratch::new("outputs-read");
    std::fs::write(d.path("cm.json"), COLORMAP).unwrap();
    std::fs::write(
        d.path("tf.json"),
        r#"{"image": {"width": 16, "height": 16},
            "camera": {"eye": [3, -2, 2], "target": [0, 0, 0], "up": [0, 0, 1], "fov_y_deg": 40},
            "field": "f",
            "transfer_function": {"file": "cm.json", "range": [0, 1.1], "opacity_ramp": [0, 0.6]},
            "surfaces": [{"path": "tri.obj"}]}"#,
    )
    .unwrap();
    std::fs::write(d.path("tri.mtl"), "newmtl red\nKd 1 0 0\n").unwrap();
    std::fs::write(
        d.path("tri.obj"),
        "mtllib tri.mtl\nusemtl red\nv 2 2 2\nv 2.1 2 2\nv 2 2.1 2\nf 1 2 3\n",
    )
    .unwrap();
    let originals: Vec<(String, Vec<u8>)> = ["cm.json", "tf.json", "tri.mtl", "tri.obj"]
        .iter()
        .map(|n| (n.to_string(), std::fs::read(d.path(n)).unwrap()))
        .collect();
    let m = repo(MESH);
    let scene = d.arg("tf.json");
    let base = ["render", m.as_str(), "--scene", &scene, "--quiet"];
    // A good render first: the scene is valid, so a refusal below is the output rule.
    let png = d.arg("ok.png");
    expect_ok(&run(&[&base[..], &["-o", &png]].concat()));
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--raw".into(), d.arg("cm.json")], "cm.json"),
        (vec!["--depth".into(), d.arg("tri.mtl")], "tri.mtl"),
        (vec!["--raw".into(), d.arg("tri.obj")], "tri.obj"),
    ];
    for (extra, name) in &cases {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(["-o", &png]);
        args.extend(extra.iter().map(|s| s.as_str()));
        let out = run(&args);
        expect_error(&out, &[name, "is an input of this command"]);
    }
    // `scene` reads the colour map it is given.
    let out = run(&[
        "scene",
        &m,
        "--colormap",
        &d.arg("cm.json"),
        "-o",
        &d.arg("cm.json"),
    ]);
    expect_error(&out, &["cm.json", "is an input of this command"]);
    // A hard link to a file read is the same file.
    std::fs::hard_link(d.path("tri.mtl"), d.path("link.mtl")).unwrap();
    let out = run(&[&base[..], &["-o", &png, "--raw", &d.arg("link.mtl")]].concat());
    expect_error(&out, &["link.mtl", "is an input of this command"]);
    for (n, bytes) in &originals {
        assert_eq!(&std::fs::read(d.path(n)).unwrap(), bytes, "{n} changed");
    }
    no_temporaries(&d);
}

/// Names a command derives itself (a `.pvtu`'s pieces, `compare`'s sibling images) are
/// never written through a symbolic link, and nothing else is written either.
#[test]
fn implied_outputs_never_follow_links() {
    let d = Scratch::new("outputs-implied");
    let outside = d.dir("outside");
    std::fs::write(outside.join("precious"), "keep me").unwrap();
    let inside = d.dir("out");
    std::os::unix::fs::symlink(outside.join("precious"), inside.join("m_1.vtu")).unwrap();
    let pieces = |name: &str| {
        let o = inside.join(name).to_string_lossy().into_owned();
        run(&["generate", "--tets", "600", "--pieces", "2", "-o", &o])
    };
    expect_error(&pieces("m.pvtu"), &["m_1.vtu", "symbolic link"]);
    assert_eq!(
        std::fs::read_to_string(outside.join("precious")).unwrap(),
        "keep me"
    );
    assert_eq!(common::bin::list_dir(&inside), ["m_1.vtu"]);
    // The named output itself may be a link (the user chose it): its target is replaced.
    std::fs::remove_file(inside.join("m_1.vtu")).unwrap();
    std::os::unix::fs::symlink(outside.join("precious"), inside.join("named.pvtu")).unwrap();
    expect_ok(&pieces("named.pvtu"));
    assert!(std::fs::read_to_string(outside.join("precious"))
        .unwrap()
        .contains("PUnstructuredGrid"));
    // compare's `_tet` image beside its output.
    std::os::unix::fs::symlink(outside.join("precious"), d.path("c_tet.png")).unwrap();
    let before = std::fs::read(outside.join("precious")).unwrap();
    let out = run(&[
        "compare",
        &repo(MESH),
        "--scene",
        &repo(SCENE),
        "--size",
        "8x8",
        "--grid",
        "8",
        "-o",
        &d.arg("c.png"),
    ]);
    expect_error(&out, &["c_tet.png", "symbolic link"]);
    assert_eq!(std::fs::read(outside.join("precious")).unwrap(), before);
    assert!(!d.path("c.png").exists());
}

/// A run that fails after making the directories of its frames removes them again (while
/// they hold nothing), and so does one that is interrupted.
#[test]
fn a_failed_run_leaves_no_directory_it_made() {
    let d = Scratch::new("outputs-dirs");
    let frames = d.arg("new/deeper/f_%02d.png");
    // The frames collide with their own raw outputs: refused after the directories exist.
    let out = render(&["--orbit", "3", "-o", &frames, "--raw", &frames]);
    expect_error(&out, &["f_00.png", "another output"]);
    assert!(!d.path("new").exists(), "{:?}", d.entries());
    // A directory that existed before stays.
    std::fs::create_dir(d.path("old")).unwrap();
    let frames = d.arg("old/sub/f_%02d.png");
    let out = render(&["--orbit", "2", "-o", &frames, "--raw", &frames]);
    expect_error(&out, &["f_00.png", "another output"]);
    assert_eq!(d.entries(), ["old"]);
    assert!(common::bin::list_dir(&d.path("old")).is_empty());
    // A good run keeps them, with its frames.
    expect_ok(&render(&["--orbit", "2", "-o", &frames]));
    assert_eq!(
        common::bin::list_dir(&d.path("old/sub")),
        ["f_00.png", "f_01.png"]
    );
}
