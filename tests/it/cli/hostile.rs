//! Hostile and careless input: every size an input controls is checked against a budget
//! before it is allocated or looped over, nothing hangs, every message is one short,
//! printable line, and renders that show nothing say why. Each case is one of the attacks
//! or mistakes that were found to break the tool (see the robustness table in `docs/testing.md`).

use crate::common;

use std::io::Write as _;
use std::time::Duration;

use common::bin::{expect_error, expect_ok, repo, run_limited, stderr, Scratch};
use glam::DVec3;
use tetcast::integrate::ExactDvr;
use tetcast::render::{frame_tracer, render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::traverse::{Scalars, TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

/// Watchdog for commands that used to hang or run for minutes (they take well under a
/// second now).
const HANG: Duration = Duration::from_secs(60);

const SCENE_5K: &str = "meshes/sphere_5k.scene.json";
const MESH_5K: &str = "meshes/sphere_5k.vtu";

fn scene_with(camera: &str, w: u32, h: u32, extra: &str) -> String {
    format!(
        r#"{{"image":{{"width":{w},"height":{h}}},"camera":{camera},"field":"f",
        "transfer_function":{{"points":[[0,0.1,0.2,0.9,0.0],[0.5,0.9,0.2,0.1,0.3],[1.2,1,1,0,0.9]],"unit_distance":0.2}}{extra}}}"#
    )
}

fn cube(tets: usize) -> Mesh {
    let raw =
        tetcast::mesh::generate::jittered_grid(&tetcast::mesh::generate::GridSpec::with_tets(tets))
            .unwrap();
    Mesh::from_raw_reordered(raw).unwrap().0
}

// --- The entry raster -----------------------------------------------------------------

/// Trace every pixel with the frame's tracer (tile lists) and with a plain one (BVH): the
/// images must be identical; returns (faces tested per ray with the lists, with the BVH).
fn raster_vs_bvh(mesh: &Mesh, scene: &Scene) -> (f64, f64) {
    let f = mesh.field("f").unwrap().values.clone();
    let plain = Tracer::new(mesh, Scalars::Point(&f)).unwrap();
    let framed = frame_tracer(mesh, Scalars::Point(&f), &scene.camera).unwrap();
    let (mut s1, mut s2) = (TraceStats::default(), TraceStats::default());
    let (mut a, mut b) = (TraceScratch::default(), TraceScratch::default());
    for r in 0..scene.height() {
        for c in 0..scene.width() {
            let ray = scene.camera.ray(r, c);
            let mut x = ExactDvr::new(&scene.transfer_function, 1.0);
            let mut y = ExactDvr::new(&scene.transfer_function, 1.0);
            plain.trace(&ray, &mut x, &mut a, &mut s1);
            framed.trace(&ray, &mut y, &mut b, &mut s2);
            assert_eq!(x.acc.rgba(), y.acc.rgba(), "pixel ({r}, {c})");
        }
    }
    assert_eq!(s1.crossings, s2.crossings);
    let rays = (scene.width() * scene.height()) as f64;
    (s2.faces_tested as f64 / rays, s1.faces_tested as f64 / rays)
}

#[test]
fn close_up_views_test_a_bounded_number_of_faces_per_ray() {
    // Seen from just outside one side, most boundary faces have a vertex behind the eye
    // plane; they used to go into every tile (8.8 s per frame at 400 k tets instead of
    // 0.33 s). Clipped against the view frustum, each ray tests about what it tests from afar.
    let mesh = cube(50_000);
    let bf = mesh.adjacency().boundary.len() as f64;
    for cam in [
        r#"{"projection":"perspective","eye":[0,-1.3,0],"target":[1,-0.8,0],"up":[0,0,1],"fov_y_deg":60}"#,
        r#"{"projection":"perspective","eye":[0,-1.01,0.3],"target":[0.3,0,0.2],"up":[0,0,1],"fov_y_deg":100}"#,
        r#"{"projection":"perspective","eye":[0,-3,0],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30}"#,
    ] {
        let scene = Scene::from_json_str(&scene_with(cam, 80, 40, "")).unwrap();
        let (lists, bvh) = raster_vs_bvh(&mesh, &scene);
        assert!(
            lists < 40.0 && lists < 0.01 * bf,
            "{cam}: {lists:.1} faces per ray with the tile lists ({bvh:.1} with the BVH, {bf} boundary faces)"
        );
    }
}

#[test]
fn a_camera_looking_away_tests_no_face() {
    // 1 M tets at 256² used to take 103 s to draw nothing (2.4·10⁹ face tests).
    let mesh = cube(20_000);
    let cam = r#"{"projection":"perspective","eye":[0,-3,0],"target":[0,-6,0],"up":[0,0,1],"fov_y_deg":40}"#;
    let scene = Scene::from_json_str(&scene_with(cam, 64, 64, "")).unwrap();
    let out = render(&mesh, &scene, &RenderOptions::default()).unwrap();
    assert_eq!(out.stats.rays_hit, 0);
    assert_eq!(out.stats.faces_tested, 0);
}

#[test]
fn huge_images_bin_without_overflow() {
    // At 6000² (and sphere_5k at 32768²) the entry count wrapped its u32 and indexing
    // panicked. The raster never allocates the image: build it alone at 32768².
    let raw = tetcast::io::read_mesh(&common::bin::root().join(MESH_5K)).unwrap();
    let mesh = Mesh::from_raw(raw).unwrap();
    for cam in [
        r#"{"projection":"perspective","eye":[0,-1.05,0.1],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":120}"#,
        r#"{"projection":"perspective","eye":[2,2,2],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30}"#,
        r#"{"projection":"orthographic","eye":[3,0,0],"target":[0,0,0],"up":[0,0,1],"height":2.2}"#,
    ] {
        let scene = Scene::from_json_str(&scene_with(cam, 32768, 32768, "")).unwrap();
        if let Some(r) = tetcast::traverse::raster::EntryRaster::build(&mesh, &scene.camera) {
            let limit = tetcast::traverse::raster::max_entries(mesh.adjacency().boundary.len());
            assert!(
                r.entries() as u64 <= limit,
                "{cam}: {} entries",
                r.entries()
            );
        }
    }
}

// --- Sizes against the budget ---------------------------------------------------------

#[test]
fn image_size_threads_and_generated_sizes_are_bounded() {
    let (m, s) = (repo(MESH_5K), repo(SCENE_5K));
    let o = Scratch::new("hostile-sizes");
    let png = o.arg("x.png");
    let base = [
        "render",
        m.as_str(),
        "--scene",
        s.as_str(),
        "-o",
        png.as_str(),
    ];
    let with = |extra: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        run_limited(&a, HANG)
    };
    expect_error(&with(&["--size", "100000x100000"]), &["100000", "32768"]);
    expect_error(&with(&["--size", "1048576x1048576"]), &["32768"]);
    expect_error(
        &with(&["--size", "30000x30000", "--max-memory", "2G"]),
        &["30000x30000", "memory budget", "--max-memory"],
    );
    expect_error(&with(&["--threads", "100000"]), &["100000", "1024"]);
    expect_error(&with(&["--threads", "0"]), &["threads"]);
    expect_error(&with(&["--max-memory", "lots"]), &["lots", "size"]);
    // A scene asking for 32768² on a machine without the memory.
    let mut big: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&s).unwrap()).unwrap();
    big["image"] = serde_json::json!({"width": 32768, "height": 32768});
    std::fs::write(o.path("big.json"), big.to_string()).unwrap();
    let out = run_limited(
        &[
            "render",
            &m,
            "--scene",
            &o.arg("big.json"),
            "-o",
            &png,
            "--max-memory",
            "8G",
        ],
        HANG,
    );
    expect_error(&out, &["memory budget"]);
    assert!(!o.path("x.png").exists());
    expect_error(
        &run_limited(
            &["generate", "--tets", "100000000000", "-o", &o.arg("g.vtu")],
            HANG,
        ),
        &["tets"],
    );
    expect_error(
        &run_limited(
            &[
                "generate",
                "--tets",
                "90000000",
                "-o",
                &o.arg("g.vtu"),
                "--max-memory",
                "1G",
            ],
            HANG,
        ),
        &["memory budget"],
    );
    expect_error(
        &run_limited(
            &[
                "compare",
                &m,
                "--scene",
                &s,
                "--grid",
                "1290",
                "--max-memory",
                "8G",
            ],
            HANG,
        ),
        &["1290", "memory budget"],
    );
    expect_error(
        &run_limited(&["bench", "gen:100000000000", "--scene", &s], HANG),
        &["tets"],
    );
}

#[test]
fn the_scene_is_checked_against_its_size_too() {
    let (m, s) = (repo(MESH_5K), repo(SCENE_5K));
    let o = Scratch::new("hostile-scene");
    let text = std::fs::read_to_string(&s).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let write = |name: &str, f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = v.clone();
        f(&mut v);
        std::fs::write(o.path(name), v.to_string()).unwrap();
        o.arg(name)
    };
    let render = |scene: &str| {
        run_limited(
            &["render", &m, "--scene", scene, "-o", &o.arg("x.png")],
            HANG,
        )
    };
    // Riemann step 1e-300: `k += 1.0` stopped changing past 2⁵³ and the loop never ended.
    let sc = write("riemann.json", &|v| {
        v["integrator"] = "riemann".into();
        v["step"] = 1e-300.into();
    });
    expect_error(&render(&sc), &["step", "too small"]);
    // A million transfer-function points, 100 000 lights.
    let sc = write("tf.json", &|v| {
        let pts: Vec<serde_json::Value> = (0..1_000_000)
            .map(|i| serde_json::json!([i as f64 * 1e-6, 0.5, 0.5, 0.5, 0.1]))
            .collect();
        v["transfer_function"] = serde_json::json!({ "points": pts });
    });
    expect_error(&render(&sc), &["transfer_function.points", "4096"]);
    let sc = write("lights.json", &|v| {
        let l: Vec<serde_json::Value> = (0..100_000)
            .map(|_| serde_json::json!({"intensity": 0.1}))
            .collect();
        v["shading"] = serde_json::json!({ "lights": l });
    });
    expect_error(&render(&sc), &["shading.lights", "16"]);
    // Eye and target far out: NaN camera vectors, an empty image and exit 0 before.
    for (name, eye) in [("e200", 1e200), ("e308", 1e308)] {
        let sc = write(&format!("{name}.json"), &|v| {
            v["camera"]["eye"] = serde_json::json!([eye, eye, eye]);
        });
        let e = expect_error(&render(&sc), &["camera.eye", "supported range"]);
        assert!(!e.contains("parallel"), "{e}");
        assert!(e.len() < 300, "{e}");
    }
    let sc = write("target.json", &|v| {
        v["camera"]["target"] = serde_json::json!([-1e308, 0, 0]);
    });
    expect_error(&render(&sc), &["camera.target"]);
    // A transfer function spanning ±1e308 rendered transparent.
    let sc = write("span.json", &|v| {
        v["transfer_function"] =
            serde_json::json!({"points": [[-1e308, 0, 0, 1, 0.5], [1e308, 1, 0, 0, 0.5]]});
    });
    expect_error(&render(&sc), &["transfer_function.points", "1e300"]);
    let sc = write("close.json", &|v| {
        v["transfer_function"] =
            serde_json::json!({"points": [[0, 0, 0, 1, 0], [1e-320, 1, 0, 0, 1]]});
    });
    expect_error(&render(&sc), &["transfer_function", "too close"]);
}

#[test]
fn vtu_arrays_sharing_one_zlib_block_are_refused() {
    // Every appended array pointing at one zlib block inflated it again: a 30 KB file took
    // 2.9 GB. Offsets may not repeat, and the whole file's decoded size is bounded.
    use flate2::write::ZlibEncoder;
    let n = 400_000usize; // points: 3.2 MB of f64 per scalar array
    let zblock = |len: usize| {
        let mut enc = ZlibEncoder::new(Vec::new(), flate2::Compression::best());
        enc.write_all(&vec![0u8; len]).unwrap();
        let block = enc.finish().unwrap();
        let mut a = Vec::new();
        for v in [1u32, len as u32, len as u32, block.len() as u32] {
            a.extend_from_slice(&v.to_le_bytes());
        }
        a.extend_from_slice(&block);
        a
    };
    let mut appended = zblock(n * 8);
    let points_at = appended.len();
    appended.extend(zblock(n * 24));
    let arrays: String = (0..40)
        .map(|k| format!(r#"<DataArray type="Float64" Name="a{k}" format="appended" offset="0"/>"#))
        .collect();
    let xml = format!(
        r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" compressor="vtkZLibDataCompressor">
<UnstructuredGrid><Piece NumberOfPoints="{n}" NumberOfCells="0">
<Points><DataArray type="Float64" NumberOfComponents="3" format="appended" offset="{points_at}"/></Points>
<PointData>{arrays}</PointData>
</Piece></UnstructuredGrid>
<AppendedData encoding="raw">_"#
    );
    let o = Scratch::new("hostile-vtu");
    let mut bytes = xml.into_bytes();
    bytes.extend_from_slice(&appended);
    bytes.extend_from_slice(b"</AppendedData></VTKFile>");
    assert!(bytes.len() < 40_000, "{} bytes", bytes.len());
    std::fs::write(o.path("bomb.vtu"), &bytes).unwrap();
    let e = expect_error(
        &run_limited(&["info", &o.arg("bomb.vtu")], HANG),
        &["bomb.vtu"],
    );
    assert!(e.contains("offset 0 is used by another array"), "{e}");
    // One big but honest array still counts against the budget as 64-bit values.
    let xml = format!(
        r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" compressor="vtkZLibDataCompressor">
<UnstructuredGrid><Piece NumberOfPoints="{n}" NumberOfCells="0">
<Points><DataArray type="Float64" NumberOfComponents="3" format="appended" offset="{points_at}"/></Points>
<PointData><DataArray type="Float64" Name="a" format="appended" offset="0"/></PointData>
</Piece></UnstructuredGrid>
<AppendedData encoding="raw">_"#
    );
    let mut bytes = xml.into_bytes();
    bytes.extend_from_slice(&appended);
    bytes.extend_from_slice(b"</AppendedData></VTKFile>");
    std::fs::write(o.path("big.vtu"), &bytes).unwrap();
    expect_error(
        &run_limited(&["info", &o.arg("big.vtu"), "--max-memory", "1M"], HANG),
        &["big.vtu", "memory budget"],
    );
}

#[test]
fn deep_xml_is_refused_before_parsing() {
    // 20 000 nested elements overflowed the stack in roxmltree's recursive parser.
    let o = Scratch::new("hostile-xml");
    for ext in ["vtu", "vti"] {
        let kind = if ext == "vtu" {
            "UnstructuredGrid"
        } else {
            "ImageData"
        };
        let text = format!(
            r#"<?xml version="1.0"?><VTKFile type="{kind}">{}{}</VTKFile>"#,
            "<a>".repeat(20_000),
            "</a>".repeat(20_000)
        );
        let p = o.path(&format!("deep.{ext}"));
        std::fs::write(&p, text).unwrap();
        let cmd = if ext == "vtu" { "info" } else { "render" };
        let ps = p.to_string_lossy().into_owned();
        let s = repo(SCENE_5K);
        let out = if cmd == "info" {
            run_limited(&["info", &ps], HANG)
        } else {
            run_limited(&["render", &ps, "--scene", &s, "-o", &o.arg("x.png")], HANG)
        };
        expect_error(&out, &[&format!("deep.{ext}"), "nested more than 64"]);
    }
}

/// A 2×2×2 float NRRD header for detached data.
fn nhdr(data_file: &str, encoding: &str) -> String {
    format!(
        "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nencoding: {encoding}\nendian: little\ndata file: {data_file}\n\n"
    )
}

#[test]
fn nrrd_data_is_bounded_and_stays_beside_its_header() {
    let o = Scratch::new("hostile-nrrd");
    let s = repo(SCENE_5K);
    let render = |p: &str| run_limited(&["render", p, "--scene", &s, "-o", &o.arg("x.png")], HANG);
    // data file: /dev/zero was read without end; ../../etc/hostname was followed anywhere.
    for (name, target) in [
        ("zero", "/dev/zero"),
        ("escape", "../../../../../../etc/hostname"),
    ] {
        std::fs::write(o.path(&format!("{name}.nhdr")), nhdr(target, "raw")).unwrap();
        expect_error(
            &render(&o.arg(&format!("{name}.nhdr"))),
            &["outside the header's directory"],
        );
    }
    // A link beside the header that points at a device, and a FIFO: not regular files.
    std::os::unix::fs::symlink("/dev/zero", o.path("zlink.raw")).unwrap();
    std::fs::write(o.path("zlink.nhdr"), nhdr("zlink.raw", "raw")).unwrap();
    expect_error(
        &render(&o.arg("zlink.nhdr")),
        &["outside the header's directory"],
    );
    let fifo = o.path("pipe.raw");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    std::fs::write(o.path("pipe.nhdr"), nhdr("pipe.raw", "raw")).unwrap();
    expect_error(&render(&o.arg("pipe.nhdr")), &["not a regular file"]);
    // A detached file too small for the header's sizes fails before it is read.
    std::fs::write(o.path("small.raw"), [0u8; 7]).unwrap();
    std::fs::write(o.path("small.nhdr"), nhdr("small.raw", "raw")).unwrap();
    expect_error(&render(&o.arg("small.nhdr")), &["small.raw", "32 bytes"]);
    // gzip: a header asking for 17 GB from a small stream fails before allocating.
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    enc.write_all(&[0u8; 4096]).unwrap();
    let gz = enc.finish().unwrap();
    let mut f = b"NRRD0004\ntype: double\ndimension: 3\nsizes: 600 600 600\nencoding: gzip\nendian: little\n\n".to_vec();
    f.extend_from_slice(&gz);
    std::fs::write(o.path("bomb.nrrd"), f).unwrap();
    let out = run_limited(
        &[
            "render",
            &o.arg("bomb.nrrd"),
            "--scene",
            &s,
            "-o",
            &o.arg("x.png"),
            "--max-memory",
            "8G",
        ],
        HANG,
    );
    expect_error(&out, &["bomb.nrrd", "gzip"]);
    // And the volume's size against the budget, naming the file.
    let out = run_limited(
        &[
            "render",
            &o.arg("bomb.nrrd"),
            "--scene",
            &s,
            "-o",
            &o.arg("x.png"),
            "--max-memory",
            "1G",
        ],
        HANG,
    );
    expect_error(&out, &["bomb.nrrd", "memory budget"]);
    // A good detached file beside its header still works, and it is an input: -o may not
    // overwrite it.
    std::fs::write(o.path("ok.raw"), [0u8; 32]).unwrap();
    std::fs::write(o.path("ok.nhdr"), nhdr("ok.raw", "raw")).unwrap();
    let out = run_limited(
        &[
            "render",
            &o.arg("ok.nhdr"),
            "--scene",
            &s,
            "--size",
            "8x8",
            "-o",
            &o.arg("ok.png"),
        ],
        HANG,
    );
    expect_ok(&out);
    let out = run_limited(
        &[
            "render",
            &o.arg("ok.nhdr"),
            "--scene",
            &s,
            "-o",
            &o.arg("y.png"),
            "--raw",
            &o.arg("ok.raw"),
        ],
        HANG,
    );
    expect_error(&out, &["input"]);
    assert_eq!(std::fs::read(o.path("ok.raw")).unwrap(), [0u8; 32]);
}

#[test]
fn inputs_that_are_not_files_are_read_with_a_limit() {
    let o = Scratch::new("hostile-stream");
    // A stream that starts like its format is read up to the limit.
    let head = b"<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\">\n";
    let fifo = mkfifo(&o, "endless.vtu");
    std::thread::spawn(move || {
        let Ok(mut f) = std::fs::OpenOptions::new().write(true).open(&fifo) else {
            return;
        };
        let _ = f.write_all(head);
        let zeros = vec![b' '; 1 << 20];
        while f.write_all(&zeros).is_ok() {}
    });
    expect_error(
        &run_limited(
            &["info", &o.arg("endless.vtu"), "--max-memory", "64M"],
            HANG,
        ),
        &["not a regular file", "save it to a file first"],
    );
}

/// A FIFO named `name` in `o` (no writer: opening it to read would block for ever).
/// `render` of the committed 5k sphere with the scene `scene` of `o`, under the watchdog.
fn render_sphere_with(o: &Scratch, scene: &str) -> std::process::Output {
    let (m, s, x) = (repo(MESH_5K), o.arg(scene), o.arg("x.png"));
    run_limited(&["render", &m, "--scene", &s, "-o", &x], HANG)
}

fn mkfifo(o: &Scratch, name: &str) -> std::path::PathBuf {
    let p = o.path(name);
    let ok = std::process::Command::new("mkfifo")
        .arg(&p)
        .status()
        .unwrap()
        .success();
    assert!(ok, "mkfifo {}", p.display());
    p
}

#[test]
fn files_named_by_other_files_must_be_regular_files() {
    // Each of these blocked for ever opening a FIFO without a writer, or read a device
    // without end.
    let o = Scratch::new("hostile-fifo");
    let quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n";
    mkfifo(&o, "pipe.obj");
    mkfifo(&o, "pipe.mtl");
    std::fs::write(o.path("fifo-mtl.obj"), format!("mtllib pipe.mtl\n{quad}")).unwrap();
    std::fs::write(o.path("zero-mtl.obj"), format!("mtllib /dev/zero\n{quad}")).unwrap();
    let cam = r#"{"projection":"perspective","eye":[0,-4,0],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":40}"#;
    for surface in ["pipe.obj", "fifo-mtl.obj", "zero-mtl.obj"] {
        let extra = format!(r#","surfaces":[{{"path":"{surface}"}}]"#);
        std::fs::write(o.path("s.json"), scene_with(cam, 16, 16, &extra)).unwrap();
        let out = render_sphere_with(&o, "s.json");
        let e = expect_error(&out, &["not a regular file"]);
        assert!(
            e.contains("FIFO") || e.contains("character device"),
            "{surface}: {e}"
        );
    }
    // The other file of a TetGen pair.
    std::fs::write(
        o.path("m.node"),
        "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n",
    )
    .unwrap();
    mkfifo(&o, "m.ele");
    expect_error(
        &run_limited(&["info", &o.arg("m.node")], HANG),
        &["m.ele", "is a FIFO (pipe), not a regular file"],
    );
    // An Exodus file is read by seeking: a FIFO is refused before it is opened.
    mkfifo(&o, "m.exo");
    expect_error(
        &run_limited(&["info", &o.arg("m.exo")], HANG),
        &["m.exo", "not a regular file"],
    );
}

#[test]
fn devices_as_inputs_fail_on_their_first_bytes() {
    // /dev/zero as a .msh and /dev/urandom as a .vtk were read up to 2 GB before failing.
    let o = Scratch::new("hostile-devices");
    let cases = [
        ("zero.msh", "/dev/zero", "does not start like a Gmsh file"),
        (
            "random.vtk",
            "/dev/urandom",
            "does not start like a legacy VTK file",
        ),
        (
            "zero.vtu",
            "/dev/zero",
            "does not start like a VTK XML file",
        ),
        (
            "random.mesh",
            "/dev/urandom",
            "does not start like a Medit file",
        ),
        ("zero.nrrd", "/dev/zero", "does not start like a NRRD file"),
    ];
    for (name, device, what) in cases {
        std::os::unix::fs::symlink(device, o.path(name)).unwrap();
        expect_error(
            &run_limited(&["info", &o.arg(name)], HANG),
            &[
                name,
                what,
                "character device",
                "only its first 65536 bytes were read",
            ],
        );
    }
    std::os::unix::fs::symlink("/dev/zero", o.path("zero.json")).unwrap();
    expect_error(
        &render_sphere_with(&o, "zero.json"),
        &["zero.json", "does not start like a JSON scene"],
    );
}

#[test]
fn a_pipe_that_starts_like_its_format_is_read() {
    // Process substitution and /dev/stdin stay inputs: the sniffed start is kept.
    let o = Scratch::new("hostile-pipe");
    let fifo = mkfifo(&o, "in.vtu");
    let bytes = std::fs::read(repo(MESH_5K)).unwrap();
    std::thread::spawn(move || {
        if let Ok(mut f) = std::fs::OpenOptions::new().write(true).open(&fifo) {
            let _ = f.write_all(&bytes);
        }
    });
    let out = run_limited(&["info", &o.arg("in.vtu")], HANG);
    expect_ok(&out);
    assert!(
        common::bin::stdout(&out).contains("5109"),
        "{}",
        common::bin::stdout(&out)
    );
}

#[test]
fn quadratic_inputs_finish() {
    let o = Scratch::new("hostile-quadratic");
    // TetGen column names: a comment naming 250 000 attributes was checked pairwise.
    let k = 250_000;
    let mut node = String::from("# x y z");
    for i in 0..k {
        node.push_str(&format!(" n{i}"));
    }
    node.push_str(&format!("\n4 3 {k} 0\n"));
    for (i, p) in [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
        .iter()
        .enumerate()
    {
        node.push_str(&format!("{i} {} {} {}", p[0], p[1], p[2]));
        for _ in 0..k {
            node.push_str(" 0");
        }
        node.push('\n');
    }
    std::fs::write(o.path("t.node"), node).unwrap();
    std::fs::write(o.path("t.ele"), "1 4 0\n0 0 1 2 3\n").unwrap();
    let out = run_limited(&["info", &o.arg("t.node")], HANG);
    expect_ok(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("n249999"));
    // 200 000 empty pieces before a real one: the vertex-id base was summed per piece.
    let mut vtu =
        String::from(r#"<?xml version="1.0"?><VTKFile type="UnstructuredGrid"><UnstructuredGrid>"#);
    for _ in 0..200_000 {
        vtu.push_str(r#"<Piece NumberOfPoints="0" NumberOfCells="0"/>"#);
    }
    vtu.push_str(
        r#"<Piece NumberOfPoints="4" NumberOfCells="1"><Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points><Cells><DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3</DataArray><DataArray type="Int32" Name="offsets" format="ascii">4</DataArray><DataArray type="UInt8" Name="types" format="ascii">10</DataArray></Cells></Piece></UnstructuredGrid></VTKFile>"#,
    );
    std::fs::write(o.path("pieces.vtu"), vtu).unwrap();
    expect_ok(&run_limited(&["info", &o.arg("pieces.vtu")], HANG));
    // --weld 1e-300 saturated the hash-cell index (every point in one cell).
    let g = o.arg("g.vtu");
    expect_ok(&run_limited(
        &["generate", "--tets", "20000", "-o", &g],
        HANG,
    ));
    expect_error(
        &run_limited(&["info", &g, "--weld", "1e-300"], HANG),
        &["weld distance", "too small"],
    );
    expect_ok(&run_limited(&["info", &g, "--weld", "1e-9"], HANG));
}

// --- Messages -------------------------------------------------------------------------

#[test]
fn messages_are_short_printable_lines() {
    let o = Scratch::new("hostile-messages");
    // A 10 MB token is quoted shortened, not whole.
    let token = "x".repeat(10_000_000);
    std::fs::write(o.path("long.node"), format!("4 3 0 0\n0 {token} 0 0\n")).unwrap();
    std::fs::write(o.path("long.ele"), "1 4 0\n0 0 1 2 3\n").unwrap();
    let e = expect_error(
        &run_limited(&["info", &o.arg("long.node")], HANG),
        &["long.node"],
    );
    assert!(e.len() < 400, "{} characters", e.len());
    // A path with a newline and an ANSI escape is escaped.
    let weird = o.path("bad\nname\u{1b}[31m.vtu");
    std::fs::write(&weird, "not xml").unwrap();
    let out = run_limited(&["info", &weird.to_string_lossy()], HANG);
    let e = expect_error(&out, &["bad\\nname"]);
    assert!(!e.contains('\u{1b}'), "{e:?}");
    // A coordinate of 1e300 is printed as 1e300, not 301 digits.
    std::fs::write(
        o.path("far.node"),
        "4 3 0 0\n0 1e300 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n",
    )
    .unwrap();
    std::fs::write(o.path("far.ele"), "1 4 0\n0 0 1 2 3\n").unwrap();
    let e = expect_error(
        &run_limited(&["info", &o.arg("far.node")], HANG),
        &["1e300"],
    );
    assert!(e.len() < 400, "{e}");
    // Missing arguments are named, typos get a hint, on one line.
    let m = repo(MESH_5K);
    let e = expect_error(&run_limited(&["render", &m], HANG), &["--output"]);
    assert!(e.contains("required"), "{e}");
    let e = expect_error(&run_limited(&["compare", &m], HANG), &["--scene"]);
    assert!(e.contains("required"), "{e}");
    expect_error(
        &run_limited(&["render", &m, "--scen", "x.json", "-o", "x.png"], HANG),
        &["--scen", "--scene"],
    );
}

#[test]
fn renders_that_show_nothing_say_why() {
    let o = Scratch::new("hostile-empty");
    let m = repo(MESH_5K);
    let away = scene_with(
        r#"{"projection":"perspective","eye":[0,-3,0],"target":[0,-6,0],"up":[0,0,1],"fov_y_deg":40}"#,
        16,
        16,
        "",
    );
    std::fs::write(o.path("away.json"), away).unwrap();
    let out = run_limited(
        &[
            "render",
            &m,
            "--scene",
            &o.arg("away.json"),
            "-o",
            &o.arg("a.png"),
        ],
        HANG,
    );
    expect_ok(&out);
    let e = stderr(&out);
    assert!(
        e.contains("no ray hit") && e.contains("behind the camera"),
        "{e}"
    );
    let aside = scene_with(
        r#"{"projection":"perspective","eye":[0,-3,0],"target":[5,-3,0],"up":[0,0,1],"fov_y_deg":20}"#,
        16,
        16,
        "",
    );
    std::fs::write(o.path("aside.json"), aside).unwrap();
    let out = run_limited(
        &[
            "render",
            &m,
            "--scene",
            &o.arg("aside.json"),
            "-o",
            &o.arg("b.png"),
        ],
        HANG,
    );
    expect_ok(&out);
    assert!(
        stderr(&out).contains("off the view axis"),
        "{}",
        stderr(&out)
    );
    // The field's range lies where the transfer function is transparent.
    let cam = r#"{"projection":"perspective","eye":[3,1,1],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":40}"#;
    let clear = format!(
        r#"{{"image":{{"width":16,"height":16}},"camera":{cam},"field":"f","transfer_function":{{"points":[[5,1,1,1,0],[6,1,1,1,1]]}}}}"#
    );
    std::fs::write(o.path("clear.json"), clear).unwrap();
    let out = run_limited(
        &[
            "render",
            &m,
            "--scene",
            &o.arg("clear.json"),
            "-o",
            &o.arg("c.png"),
        ],
        HANG,
    );
    expect_ok(&out);
    let e = stderr(&out);
    assert!(
        e.contains("transparent") && e.contains("ranges over") && e.contains("[5, inf]"),
        "{e}"
    );
    // --quiet silences it; a visible render says nothing.
    let out = run_limited(
        &[
            "render",
            &m,
            "--scene",
            &o.arg("clear.json"),
            "-o",
            &o.arg("c.png"),
            "--quiet",
        ],
        HANG,
    );
    assert!(stderr(&out).is_empty());
    let out = run_limited(
        &[
            "render",
            &m,
            "--scene",
            &repo(SCENE_5K),
            "-o",
            &o.arg("d.png"),
        ],
        HANG,
    );
    assert!(stderr(&out).is_empty(), "{}", stderr(&out));
}

// --- NaN fields -----------------------------------------------------------------------

/// One tet (0,0,0) (1,0,0) (0,1,0) (0,0,1) with a good field `f` and a field `g` with a NaN.
fn nan_tet() -> Mesh {
    let p = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let mut m = Mesh::from_arrays(&p, &[[0, 1, 2, 3]]).unwrap();
    m.add_point_field("f", 1, &[0.5; 4]).unwrap();
    m.add_point_field("g", 1, &[0.5, f64::NAN, 0.5, 0.5])
        .unwrap();
    m
}

#[test]
fn a_nan_in_one_field_does_not_stop_another_and_draws_in_the_nan_colour() {
    let m = nan_tet();
    // Orthographic rays along +x through (x, 0.2, 0.3): chord 1 − 0.2 − 0.3 = 0.5.
    let cam = r#"{"projection":"orthographic","eye":[-1,0.2,0.3],"target":[0,0.2,0.3],"up":[0,0,1],"height":0.001}"#;
    let base = |field: &str, nan: &str| {
        format!(
            r#"{{"image":{{"width":1,"height":1}},"camera":{cam},"field":"{field}","transfer_function":{{"points":[[0,1,1,1,0.3],[1,1,1,1,0.3]],"opacity_model":"attenuation"{nan}}}}}"#
        )
    };
    let ok = render(
        &m,
        &Scene::from_json_str(&base("f", "")).unwrap(),
        &RenderOptions::default(),
    )
    .unwrap();
    let a = ok.image.get(0, 0)[3] as f64;
    assert!((a - (1.0 - (-0.3f64 * 0.5).exp())).abs() < 1e-6, "{a}");
    let e = render(
        &m,
        &Scene::from_json_str(&base("g", "")).unwrap(),
        &RenderOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("field 'g'") && e.contains("point 1") && e.contains("nan_color"),
        "{e}"
    );
    // With a NaN colour of opacity 0.8 (attenuation: κ = 0.8) the tet is that medium.
    let s = Scene::from_json_str(&base("g", r#","nan_color":[1,0,0,0.8]"#)).unwrap();
    let out = render(&m, &s, &RenderOptions::default()).unwrap();
    let p = out.image.get(0, 0);
    let want = 1.0 - (-0.8f64 * 0.5).exp();
    assert!((p[3] as f64 - want).abs() < 1e-6, "{p:?} vs {want}");
    assert!(
        (p[0] as f64 - want).abs() < 1e-6 && p[1] == 0.0 && p[2] == 0.0,
        "{p:?}"
    );
    // MIP and average of a ray meeting only NaN show the NaN colour, value NaN.
    for mode in ["mip", "average"] {
        let text = base("g", r#","nan_color":[0,1,0,0.5]"#).replacen(
            "{\"image\"",
            &format!("{{\"mode\":\"{mode}\",\"image\""),
            1,
        );
        let out = render(
            &m,
            &Scene::from_json_str(&text).unwrap(),
            &RenderOptions::default(),
        )
        .unwrap();
        assert_eq!(out.image.get(0, 0), [0.0, 0.5, 0.0, 0.5], "{mode}");
        assert!(out.values.unwrap()[0].is_nan(), "{mode}");
    }
}

#[test]
fn the_tracer_refuses_scalars_of_the_wrong_length() {
    let m = nan_tet();
    assert!(Tracer::new(&m, Scalars::Point(&[])).is_err());
    assert!(Tracer::new(&m, Scalars::Cell(&[1.0, 2.0])).is_err());
    assert!(Tracer::new(&m, Scalars::Point(&[1.0; 4])).is_ok());
    let _ = DVec3::ZERO;
}

/// A `.vtu` of `cells` polyhedra in VTK 9.4's arrays where every even cell lists one face of
/// `ids` vertex ids `refs` times (the odd cells list none): the face streams expand to about
/// `cells / 2 × refs × ids` values, from a file of a few kB (the two long arrays are
/// zlib-compressed zeros).
fn polyhedron_bomb(cells: usize, refs: usize, ids: usize) -> Vec<u8> {
    use flate2::write::ZlibEncoder;
    let zeros = |n: usize| {
        let len = n * 4;
        let mut enc = ZlibEncoder::new(Vec::new(), flate2::Compression::best());
        enc.write_all(&vec![0u8; len]).unwrap();
        let block = enc.finish().unwrap();
        let mut a = Vec::new();
        for v in [1u32, len as u32, len as u32, block.len() as u32] {
            a.extend_from_slice(&v.to_le_bytes());
        }
        a.extend_from_slice(&block);
        a
    };
    let mut appended = zeros(ids);
    let refs_at = appended.len();
    appended.extend(zeros(refs));
    let list = |f: &dyn Fn(usize) -> String, n: usize| -> String {
        (0..n).map(f).collect::<Vec<_>>().join(" ")
    };
    let types = list(&|_| "42".into(), cells);
    let offsets = list(&|c| (4 * (c + 1)).to_string(), cells);
    let conn = list(&|_| "0 1 2 3".into(), cells);
    let poly_offsets = list(
        &|k| {
            if k % 2 == 0 {
                "0".into()
            } else {
                refs.to_string()
            }
        },
        cells + 1,
    );
    let xml = format!(
        r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" compressor="vtkZLibDataCompressor">
<UnstructuredGrid><Piece NumberOfPoints="4" NumberOfCells="{cells}">
<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>
<Cells>
<DataArray type="Int32" Name="connectivity" format="ascii">{conn}</DataArray>
<DataArray type="Int32" Name="offsets" format="ascii">{offsets}</DataArray>
<DataArray type="UInt8" Name="types" format="ascii">{types}</DataArray>
<DataArray type="Int32" Name="face_connectivity" format="appended" offset="0"/>
<DataArray type="Int32" Name="face_offsets" format="ascii">0 {ids}</DataArray>
<DataArray type="Int32" Name="polyhedron_to_faces" format="appended" offset="{refs_at}"/>
<DataArray type="Int32" Name="polyhedron_offsets" format="ascii">{poly_offsets}</DataArray>
</Cells>
</Piece></UnstructuredGrid>
<AppendedData encoding="raw">_"#
    );
    let mut bytes = xml.into_bytes();
    bytes.extend_from_slice(&appended);
    bytes.extend_from_slice(b"</AppendedData></VTKFile>");
    bytes
}

#[test]
fn polyhedron_face_streams_are_charged_before_they_are_built() {
    // One face of 300 k ids listed 300 k times by each of 32 cells: 2.9e12 stream values
    // (35 TB) from a file of a few kB, which aborted the process allocating.
    let o = Scratch::new("hostile-polyhedra");
    let bomb = polyhedron_bomb(64, 300_000, 300_000);
    assert!(bomb.len() < 8_000, "{} bytes", bomb.len());
    std::fs::write(o.path("bomb.vtu"), &bomb).unwrap();
    let file = o.arg("bomb.vtu");
    for budget in [&["--max-memory", "64M"][..], &[]] {
        let mut args = vec!["info", file.as_str()];
        args.extend_from_slice(budget);
        expect_error(
            &run_limited(&args, HANG),
            &[
                "bomb.vtu",
                "Piece 0 / Cells",
                "polyhedron face streams",
                "memory budget",
            ],
        );
    }
    // Streams that fit (1 M values, 12 MB) but whose split does not: one tet per face
    // triangle, 998 k of them at 20 bytes.
    std::fs::write(o.path("split.vtu"), polyhedron_bomb(1, 1000, 1000)).unwrap();
    expect_error(
        &run_limited(&["info", &o.arg("split.vtu"), "--max-memory", "16M"], HANG),
        &["split.vtu", "tetrahedra", "memory budget"],
    );
}
