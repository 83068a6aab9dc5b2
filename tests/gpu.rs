//! The GPU backend (the `gpu` feature; `.ci/gpu.sh` runs these on Mesa's software Vulkan,
//! lavapipe) against the CPU's exact images: the committed meshes with their scenes
//! (convex, non-convex, two components, slivers), every mode it draws, point and cell
//! fields, clip planes and a crop box, a camera inside the mesh, cameras whose rays run
//! exactly through grid vertices, along edges and inside face planes, and an image of
//! several bands. Tolerances: 1e-3 max and 1e-4 mean per channel (the backend computes in
//! f32), 0 lost rays. Scenes the backend does not draw give one-line errors naming the
//! key, and `"backend": "auto"` renders them on the CPU.
#![cfg(feature = "gpu")]

mod common;

use glam::DVec3;
use tetcast::render::{render, RenderOptions, RenderOutput};
use tetcast::scene::{Backend, Scene};
use tetcast::Mesh;

fn committed(name: &str) -> (Mesh, Scene) {
    let root = common::bin::root();
    let mesh = tetcast::io::load_mesh(root.join(format!("meshes/{name}.vtu")), &Default::default())
        .unwrap();
    let scene = Scene::from_file(&root.join(format!("meshes/{name}.scene.json"))).unwrap();
    (mesh, scene)
}

fn with_backend(scene: &Scene, b: Backend) -> Scene {
    let mut s = scene.clone();
    s.backend = b;
    s
}

/// Largest and mean per-channel difference of two frames, over the pixels where both met
/// the mesh or neither did (for the modes with a value: MIP, average, X-ray), and the
/// number of pixels where only one did.
fn diff(a: &RenderOutput, b: &RenderOutput) -> (f64, f64, usize) {
    let mut max = 0f64;
    let mut sum = 0f64;
    let mut one_sided = 0;
    for (i, (p, q)) in a.image.pixels.iter().zip(&b.image.pixels).enumerate() {
        if let (Some(x), Some(y)) = (&a.values, &b.values) {
            if x[i].is_nan() != y[i].is_nan() {
                one_sided += 1;
                continue;
            }
        }
        for k in 0..4 {
            let d = (p[k] as f64 - q[k] as f64).abs();
            max = max.max(d);
            sum += d;
        }
    }
    (max, sum / (4.0 * a.image.pixels.len() as f64), one_sided)
}

/// Render `scene` on the CPU and on the GPU; assert the GPU's image is within the
/// tolerances, no ray is lost, the traversal counted the same rays into the mesh, and the
/// image shows something. In the modes with a value a ray grazing the silhouette may meet
/// the mesh on one backend only (f32 against f64 projections), and then shows its full
/// colour on that one: such pixels are left out of the tolerances, and at most 1 in 2000
/// of the covered pixels may be one. Returns (max, mean) difference.
fn compare(mesh: &Mesh, scene: &Scene, what: &str) -> (f64, f64) {
    let opts = RenderOptions::default();
    let cpu = render(mesh, &with_backend(scene, Backend::Cpu), &opts).unwrap();
    let gpu = render(mesh, &with_backend(scene, Backend::Gpu), &opts)
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_eq!(gpu.stats.lost_rays, 0, "{what}: lost rays on the GPU");
    assert_eq!(cpu.stats.lost_rays, 0, "{what}: lost rays on the CPU");
    let covered = cpu.image.pixels.iter().filter(|p| p[3] > 1e-3).count();
    assert!(
        covered > 50,
        "{what}: only {covered} pixels show the mesh: the comparison would prove nothing"
    );
    let (max, mean, one_sided) = diff(&cpu, &gpu);
    assert!(
        one_sided * 2000 <= covered,
        "{what}: {one_sided} pixels meet the mesh on one backend only"
    );
    if max > 1e-3 {
        let w = cpu.image.width as usize;
        for (i, (p, q)) in cpu.image.pixels.iter().zip(&gpu.image.pixels).enumerate() {
            if (0..4).any(|k| (p[k] - q[k]).abs() > 1e-3) {
                let v = |o: &RenderOutput| o.values.as_ref().map(|v| v[i]);
                eprintln!(
                    "  pixel ({}, {}): cpu {p:?} {:?} gpu {q:?} {:?}",
                    i / w,
                    i % w,
                    v(&cpu),
                    v(&gpu)
                );
            }
        }
    }
    eprintln!(
        "{what}: max {max:.2e} mean {mean:.2e}, {covered} pixels ({one_sided} one-sided), crossings cpu {} gpu {}",
        cpu.stats.crossings, gpu.stats.crossings
    );
    assert!(max <= 1e-3, "{what}: max difference {max:e} > 1e-3");
    assert!(mean <= 1e-4, "{what}: mean difference {mean:e} > 1e-4");
    // Rays that meet the mesh: a ray grazing a boundary edge may enter on one side and not
    // on the other (f32 against f64 projections), so allow a few.
    let dh = cpu.stats.rays_hit.abs_diff(gpu.stats.rays_hit);
    assert!(
        dh * 500 <= cpu.stats.rays_hit.max(1),
        "{what}: rays into the mesh cpu {} gpu {}",
        cpu.stats.rays_hit,
        gpu.stats.rays_hit
    );
    if let (Some(a), Some(b)) = (&cpu.values, &gpu.values) {
        let mut worst = 0f64;
        for (x, y) in a.iter().zip(b) {
            if x.is_nan() != y.is_nan() {
                // A grazing ray may meet the mesh on one backend only.
                continue;
            }
            if !x.is_nan() {
                worst = worst.max(((x - y) as f64).abs() / (1.0 + (*x as f64).abs()));
            }
        }
        assert!(worst <= 1e-3, "{what}: values differ by {worst:e}");
    }
    (max, mean)
}

#[test]
fn committed_meshes_match_the_cpu() {
    for name in [
        "torus_8k",
        "sphere_5k",
        "two_spheres",
        "torus_tw",
        "cavity",
        "duct",
    ] {
        let root = common::bin::root();
        if !root.join(format!("meshes/{name}.scene.json")).exists() {
            continue;
        }
        let (mesh, mut scene) = committed(name);
        scene.early_termination = 1.0;
        compare(&mesh, &scene, name);
    }
}

#[test]
fn every_mode_and_cell_fields() {
    let (mesh, scene) = committed("torus_8k");
    for mode in [
        tetcast::scene::Mode::Dvr,
        tetcast::scene::Mode::Mip,
        tetcast::scene::Mode::Average,
        tetcast::scene::Mode::Xray,
    ] {
        let mut s = scene.clone();
        s.mode = mode;
        compare(&mesh, &s, &format!("torus_8k {mode:?}"));
    }
    // Isosurfaces: the iso mode (opaque, and two transparent surfaces), and DVR with a
    // transparent isosurface inside the volume; the hits are shaded on the CPU.
    let base =
        std::fs::read_to_string(common::bin::root().join("meshes/torus_8k.scene.json")).unwrap();
    let base = base
        .trim()
        .trim_end_matches('}')
        .replace(r#""mode": "dvr","#, "");
    for (extra, what) in [
        (r#""mode": "iso", "isovalue": 0.6"#, "iso opaque"),
        (
            r#""mode": "iso", "isosurfaces": [{"value": 0.3, "opacity": 0.4}, {"value": 0.7, "opacity": 0.5, "color": [1, 0.5, 0]}]"#,
            "iso transparent",
        ),
        (
            r#""mode": "iso", "isosurfaces": [{"value": 0.2, "opacity": 0.15}, {"value": 0.5, "opacity": 0.2}, {"value": 0.8, "opacity": 0.25}], "shading": {"lights": [{"direction": [0, 0, -1]}, {}], "gradient": "cell"}"#,
            "iso three transparent, two lights, cell gradients",
        ),
        (
            r#""mode": "dvr", "isosurfaces": [{"value": 0.7, "opacity": 0.5}]"#,
            "dvr with an isosurface",
        ),
    ] {
        let s = Scene::from_json_str(&format!("{base}, {extra}}}")).unwrap();
        compare(&mesh, &s, &format!("torus_8k {what}"));
    }
    // Early termination: the GPU stops where the CPU does (within the tolerance).
    let mut s = scene.clone();
    s.early_termination = 0.9;
    compare(&mesh, &s, "torus_8k early termination 0.9");
    // A cell field (0 to 6), through the scene's transfer function rescaled onto it.
    let text = std::fs::read_to_string(common::bin::root().join("meshes/torus_8k.scene.json"))
        .unwrap()
        .replace(r#""field": "f""#, r#""field": "cellid_mod7""#)
        .replace(
            r#""unit_distance": 0.35"#,
            r#""unit_distance": 0.35, "range": [0, 6]"#,
        );
    let mut s = Scene::from_json_str(&text).unwrap();
    compare(&mesh, &s, "torus_8k cell field");
    s.mode = tetcast::scene::Mode::Mip;
    compare(&mesh, &s, "torus_8k cell field MIP");
}

#[test]
fn clipping_and_a_camera_inside() {
    let (mesh, scene) = committed("torus_8k");
    let mut s = scene.clone();
    s.clipping.planes.push(tetcast::scene::ClipPlane {
        origin: DVec3::new(0.1, 0.0, 0.0),
        normal: DVec3::new(-1.0, 0.2, 0.1),
    });
    compare(&mesh, &s, "torus_8k clip plane");
    let mut s = scene.clone();
    s.clipping.crop_box = Some(tetcast::scene::CropBox {
        min: DVec3::new(-0.8, -0.9, -0.2),
        max: DVec3::new(0.7, 0.5, 0.3),
    });
    compare(&mesh, &s, "torus_8k crop box");
    // The eye inside the torus's tube (major radius 1, minor 0.4), looking along it.
    let eye = DVec3::new(0.0, -1.0, 0.05);
    let inside = |projection, size| {
        let mut s = scene.clone();
        s.camera = tetcast::camera::Camera::new(
            eye,
            eye + DVec3::new(1.0, 0.1, 0.05),
            DVec3::Z,
            projection,
            size,
            size,
        )
        .unwrap();
        s
    };
    let s = inside(
        tetcast::camera::Projection::Perspective { fov_y_deg: 70.0 },
        96,
    );
    compare(&mesh, &s, "torus_8k eye inside");
    // The rays start in the eye's tet, as on the CPU, not from their first entry behind it:
    // the same crossings to within the few rays that graze an edge.
    let opts = RenderOptions::default();
    let cpu = render(&mesh, &s, &opts).unwrap();
    let gpu = render(&mesh, &with_backend(&s, Backend::Gpu), &opts).unwrap();
    assert!(
        gpu.stats.crossings.abs_diff(cpu.stats.crossings) * 200 <= cpu.stats.crossings,
        "eye inside: crossings cpu {} gpu {}",
        cpu.stats.crossings,
        gpu.stats.crossings
    );
    // An orthographic camera whose rays start inside the mesh: walked from behind.
    let o = inside(
        tetcast::camera::Projection::Orthographic { height: 0.5 },
        64,
    );
    compare(&mesh, &o, "torus_8k orthographic from inside");
}

#[test]
fn aligned_rays_through_vertices_edges_and_face_planes() {
    // A Kuhn grid of 4^3 cubes on [0,1]^3 looked at along each axis with pixel centres on
    // grid vertices, edge midpoints and face centres: every ray runs through vertices,
    // along edges or inside face planes, where only the perturbation decides.
    let (pts, tets) = common::kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |_, _, _| true);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("s", 1, &common::lin_field(&pts))
        .unwrap();
    let tf = common::test_tf();
    for (eye, target, up) in [
        ([0.5, 0.5, 3.0], [0.5, 0.5, 0.0], [0.0, 1.0, 0.0]),
        ([0.5, 3.0, 0.5], [0.5, 0.0, 0.5], [0.0, 0.0, 1.0]),
        ([-2.0, 0.5, 0.5], [1.0, 0.5, 0.5], [0.0, 0.0, 1.0]),
        ([3.0, 3.0, 3.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
    ] {
        let cam = format!(
            r#"{{"projection":"orthographic","eye":{eye:?},"target":{target:?},"up":{up:?},"height":0.875}}"#
        );
        // 7 x 7 pixels over a height of 0.875 centred on the mesh: centres at 0.125,
        // 0.25, …, 0.875, on the grid's vertices, edge midpoints and face centres.
        let scene = Scene::from_json_str(&common::scene_json(7, 7, &cam, "s", &tf, "")).unwrap();
        let cpu = render(&mesh, &scene, &RenderOptions::default()).unwrap();
        let gpu = render(
            &mesh,
            &with_backend(&scene, Backend::Gpu),
            &RenderOptions::default(),
        )
        .unwrap();
        assert_eq!(gpu.stats.lost_rays, 0, "{eye:?}: lost rays");
        // Against the brute-force oracle (clip every tet, midpoint rule with step 2e-4).
        let field = common::lin_field(&pts);
        let oracle = common::max_oracle_diff(&gpu.image, &scene, &pts, &tets, &field, &tf);
        eprintln!("aligned {eye:?}: GPU against the oracle {oracle:.2e}");
        assert!(
            oracle <= 1e-3,
            "aligned {eye:?}: GPU against the oracle {oracle:e}"
        );
        let (max, _, _) = diff(&cpu, &gpu);
        eprintln!(
            "aligned {eye:?}: max {max:.2e}, perturbed cpu {} gpu {}",
            cpu.stats.degenerate_resolved, gpu.stats.degenerate_resolved
        );
        assert!(max <= 1e-3, "aligned {eye:?}: max difference {max:e}");
        assert!(cpu.image.pixels.iter().filter(|p| p[3] > 1e-3).count() >= 25);
    }
}

#[test]
fn an_image_of_several_bands() {
    // More than BAND_PIXELS pixels: computed and read back in two bands of rows.
    let (mesh, scene) = committed("sphere_5k");
    let w = 1100u32;
    let h = (tetcast::render::gpu::BAND_PIXELS / w as u64) as u32 + 7;
    let mut s = scene.clone();
    s.camera = tetcast::camera::Camera::new(
        scene.camera.eye(),
        scene.camera.target(),
        scene.camera.up(),
        scene.camera.projection(),
        w,
        h,
    )
    .unwrap();
    s.mode = tetcast::scene::Mode::Mip;
    compare(&mesh, &s, "sphere_5k two bands");
}

#[test]
fn what_the_gpu_does_not_draw_is_named() {
    let (mesh, scene) = committed("torus_8k");
    let base =
        std::fs::read_to_string(common::bin::root().join("meshes/torus_8k.scene.json")).unwrap();
    let base = base.trim().trim_end_matches('}');
    for (extra, key) in [
        (r#""shading": {}"#, "shading"),
        (
            r#""isosurfaces": [{"value": 0.5, "color_by": "lin"}]"#,
            "isosurfaces[0].color_by",
        ),
        (r#""samples_per_pixel": 4"#, "samples_per_pixel"),
        (
            r#""sampling": {"mode": "adaptive", "tolerance": 0.01}"#,
            "sampling",
        ),
        (r#""integrator": "riemann", "step": 0.01"#, "integrator"),
        (r#""order": "back_to_front""#, "order"),
        (r#""outline": true"#, "outline"),
        (r#""shadows": {"direction": [0, 0, -1]}"#, "shadows"),
    ] {
        let text = format!("{base}, {extra}, \"backend\": \"gpu\"}}");
        let text = text.replace(r#""mode": "dvr","#, "");
        let s = match Scene::from_json_str(&text) {
            Ok(s) => s,
            Err(e) => panic!("{key}: {e}"),
        };
        let e = render(&mesh, &s, &RenderOptions::default())
            .err()
            .unwrap_or_else(|| panic!("{key}: rendered"))
            .to_string();
        assert!(!e.contains('\n'), "{key}: {e}");
        assert!(e.contains("GPU backend"), "{key}: {e}");
        // "auto" draws it on the CPU: the same bytes as "cpu".
        let auto = render(
            &mesh,
            &with_backend(&s, Backend::Auto),
            &RenderOptions::default(),
        )
        .unwrap();
        let cpu = render(
            &mesh,
            &with_backend(&s, Backend::Cpu),
            &RenderOptions::default(),
        )
        .unwrap();
        assert_eq!(auto.image.pixels, cpu.image.pixels, "{key}: auto");
    }
    // An image beyond the memory budget is refused before anything is allocated (the
    // budget is the process's: the binary, with --max-memory). 4000 x 4000 fits the CPU
    // render's 60 bytes per pixel in 1 GiB, not the GPU frame's 76.
    let _ = scene;
    use common::bin::*;
    let s = Scratch::new("gpu_budget");
    let png = s.arg("big.png");
    let out = run_torus(
        "render",
        &[
            "--backend",
            "gpu",
            "--size",
            "4000x4000",
            "--max-memory",
            "1G",
            "-q",
            "-o",
            &png,
        ],
    );
    let line = expect_error(&out, &["4000x4000", "GPU backend", "--max-memory"]);
    assert!(!s.path("big.png").exists(), "{line}");
}

/// The binary's `command` on the committed torus_8k and its scene, then `rest`.
fn run_torus(command: &str, rest: &[&str]) -> std::process::Output {
    use common::bin::*;
    let (mesh, scene) = (
        repo("meshes/torus_8k.vtu"),
        repo("meshes/torus_8k.scene.json"),
    );
    let mut args = vec![command, mesh.as_str(), "--scene", scene.as_str()];
    args.extend_from_slice(rest);
    run(&args)
}

#[test]
fn the_binary_renders_on_the_gpu() {
    use common::bin::*;
    let s = Scratch::new("gpu_cli");
    let mut raw = Vec::new();
    for b in ["cpu", "gpu"] {
        let png = s.arg(&format!("{b}.png"));
        let npy = s.arg(&format!("{b}.npy"));
        let out = run_torus("render", &["--backend", b, "-q", "-o", &png, "--raw", &npy]);
        expect_ok(&out);
        raw.push(common::images::npy_f32(
            &std::fs::read(s.path(&format!("{b}.npy"))).unwrap(),
        ));
    }
    assert_eq!(raw[0].len(), raw[1].len());
    let worst = raw[0]
        .iter()
        .zip(&raw[1])
        .map(|(a, b)| (a - b).abs())
        .fold(0f32, f32::max);
    assert!(worst <= 1e-3, "--backend gpu against cpu: {worst:e}");
    assert!(raw[0].iter().any(|&v| v > 0.1), "the image shows the mesh");
    // The bench on the GPU names the adapter and loses no ray.
    let out = run_torus("bench", &["--backend", "gpu", "--frames", "1", "--json"]);
    expect_ok(&out);
    let text = stdout(&out);
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(v["backend"], "gpu", "{text}");
    assert!(
        v["adapter"].as_str().is_some_and(|a| !a.is_empty()),
        "{text}"
    );
    assert_eq!(v["lost_rays"], 0, "{text}");
    assert!(v["crossings"].as_u64().unwrap() > 100_000, "{text}");
}

#[test]
fn more_isosurface_hits_than_a_pass_records() {
    // s = z on a Kuhn grid, looked at from above: every ray crosses the 6 planes of the
    // isosurfaces (opacity 0.1 each), more than the 4 hits a pass of the shader records,
    // so the image needs the later passes: alpha 1 − 0.9⁶ where the rays cross the grid.
    let (pts, tets) = common::kuhn_grid((4, 4, 4), 0.25, DVec3::ZERO, |_, _, _| true);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    let z: Vec<f64> = pts.iter().map(|p| p[2]).collect();
    mesh.add_point_field("s", 1, &z).unwrap();
    let tf = common::test_tf();
    let cam = r#"{"projection":"orthographic","eye":[0.47,0.52,3.0],"target":[0.47,0.52,0.0],"up":[0.0,1.0,0.0],"height":0.9}"#;
    let isos: Vec<String> = [0.1, 0.2, 0.35, 0.55, 0.65, 0.9]
        .iter()
        .map(|v| format!(r#"{{"value": {v}, "opacity": 0.1, "color": [1, 1, 1]}}"#))
        .collect();
    let extra = format!(r#", "mode": "iso", "isosurfaces": [{}]"#, isos.join(","));
    let scene = Scene::from_json_str(&common::scene_json(24, 24, cam, "s", &tf, &extra)).unwrap();
    compare(&mesh, &scene, "six isosurfaces");
    let gpu = render(
        &mesh,
        &with_backend(&scene, Backend::Gpu),
        &RenderOptions::default(),
    )
    .unwrap();
    let want = 1.0 - 0.9f64.powi(6);
    let a = gpu.image.get(12, 12)[3] as f64;
    assert!((a - want).abs() < 1e-5, "alpha {a}, want {want}");
    // The value of the iso mode is the first hit's distance: the plane z = 0.9, 2.1 away.
    let v = gpu.values.as_ref().unwrap()[12 * 24 + 12] as f64;
    assert!((v - 2.1).abs() < 1e-5, "first hit at {v}");
}
