//! The pre-integrated integrator (`"integrator": "preintegrated"`) against the exact one:
//! committed meshes with their scenes (point scalars, cell scalars, scalars beyond the
//! transfer function's range, early termination, depth, the distributed render), an
//! analytic constant medium, the error bound and its decrease with the table's
//! resolution, and the scene key's errors.

use crate::common;

use tetcast::distributed::partition::slab_owners;
use tetcast::distributed::partition::split_by_owner;
use tetcast::distributed::{Distributed, LocalRanks};
use tetcast::render::{render, RenderOptions, RenderOutput};
use tetcast::scene::Scene;
use tetcast::Mesh;

fn mesh(name: &str) -> Mesh {
    let raw =
        tetcast::io::read_mesh(&common::bin::root().join(format!("meshes/{name}.vtu"))).unwrap();
    Mesh::from_raw_reordered(raw).unwrap().0
}

fn scene_json(name: &str, size: u32) -> serde_json::Value {
    let p = common::bin::root().join(format!("meshes/{name}.scene.json"));
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    v["image"] = serde_json::json!({"width": size, "height": size});
    v
}

fn preint(mut v: serde_json::Value, scalars: u32, depths: u32) -> Scene {
    v["integrator"] = serde_json::json!("preintegrated");
    v["preintegration"] = serde_json::json!({"scalars": scalars, "depths": depths});
    Scene::from_json_str(&v.to_string()).unwrap()
}

/// Per pixel the largest premultiplied RGBA channel difference: (max, mean over pixels
/// covered by either image).
fn errors(a: &RenderOutput, b: &RenderOutput) -> (f64, f64) {
    let mut max: f64 = 0.0;
    let (mut sum, mut n) = (0.0, 0usize);
    for (x, y) in a.image.pixels.iter().zip(&b.image.pixels) {
        let d = (0..4)
            .map(|k| (x[k] as f64 - y[k] as f64).abs())
            .fold(0.0, f64::max);
        if x[3] > 1.0 / 255.0 || y[3] > 1.0 / 255.0 {
            max = max.max(d);
            sum += d;
            n += 1;
        }
    }
    assert!(
        n > 100,
        "the images are nearly empty: the comparison proves nothing"
    );
    (max, sum / n as f64)
}

fn opts(depth: bool) -> RenderOptions<'static> {
    RenderOptions {
        depth,
        ..Default::default()
    }
}

/// Committed meshes with their scenes (the VTK peer's transfer function: 8 merged knots,
/// attenuation model): the error against the exact integrator is within the stated bound
/// (per pixel, the largest premultiplied channel: max 2e-3, mean 1e-4 at the default
/// 128 × 32; max 0.02, mean 2e-3 at 32 × 8; measured 4e-4 / 3.5e-5 and 6e-3 / 6.7e-4) and
/// the mean shrinks at least fourfold from 32 × 8 to 128 × 32 (measured 13–19×).
#[test]
fn preintegrated_matches_exact_on_committed_meshes() {
    for name in ["sphere_5k", "torus_8k", "torus_tw"] {
        let m = mesh(name);
        let v = scene_json(name, 64);
        let exact = render(
            &m,
            &Scene::from_json_str(&v.to_string()).unwrap(),
            &opts(true),
        )
        .unwrap();
        let coarse = render(&m, &preint(v.clone(), 32, 8), &opts(true)).unwrap();
        let fine = render(&m, &preint(v.clone(), 128, 32), &opts(true)).unwrap();
        let (cmax, cmean) = errors(&coarse, &exact);
        let (fmax, fmean) = errors(&fine, &exact);
        eprintln!(
            "{name}: 32x8 max {cmax:.2e} mean {cmean:.2e}; 128x32 max {fmax:.2e} mean {fmean:.2e}"
        );
        assert!(cmax < 0.02 && cmean < 2e-3, "{name} 32x8: {cmax} {cmean}");
        assert!(fmax < 2e-3 && fmean < 1e-4, "{name} 128x32: {fmax} {fmean}");
        assert!(fmean < 0.25 * cmean, "{name}: {fmean} vs {cmean}");
        // Depth: the same crossing segment, found exactly; within a segment's length.
        let (de, df) = (exact.depth.unwrap(), fine.depth.unwrap());
        let mut worst: f64 = 0.0;
        let mut both = 0;
        for (a, b) in de.iter().zip(&df) {
            if a.is_nan() || b.is_nan() {
                continue;
            }
            both += 1;
            worst = worst.max((a - b).abs() as f64);
        }
        assert!(both > 50, "{name}: too few depths");
        assert!(worst < 0.1, "{name}: depth differs by {worst}");
    }
}

/// Cell scalars (front = back on every segment) on a transfer function over the cell
/// values, and scalars beyond the transfer function's range (the scenes' field reaches
/// past its last knot where the table is clamped like the exact integrator).
#[test]
fn cell_scalars_and_clamping() {
    let m = mesh("sphere_5k");
    let mut v = scene_json("sphere_5k", 64);
    v["field"] = serde_json::json!("cellid_mod7");
    v["transfer_function"] = serde_json::json!({
        "color": [[0, 0.1, 0.2, 0.9], [3, 0.9, 0.8, 0.1], [6, 1.0, 0.1, 0.1]],
        "opacity": [[0, 0.05], [2.5, 0.6], [6, 0.2]],
        "unit_distance": 0.5,
        "opacity_model": "attenuation"
    });
    v["early_termination"] = serde_json::json!(1.0);
    let exact = render(
        &m,
        &Scene::from_json_str(&v.to_string()).unwrap(),
        &opts(false),
    )
    .unwrap();
    // The cell values 0..6 sit on the grid of 7 scalars (spacing 1): exact to f32.
    let on_grid = render(&m, &preint(v.clone(), 7, 32), &opts(false)).unwrap();
    let (gmax, _) = errors(&on_grid, &exact);
    assert!(gmax < 1e-4, "cell values on the grid: {gmax}");
    // Clamping: a transfer function over [0.2, 0.7] of a field reaching 0..1.2.
    let mut v = scene_json("torus_8k", 64);
    v["transfer_function"] = serde_json::json!({
        "color": [[0.2, 0.1, 0.2, 0.9], [0.7, 0.9, 0.8, 0.1]],
        "opacity": [[0.2, 0.3], [0.7, 0.8]],
        "unit_distance": 0.5,
        "opacity_model": "attenuation"
    });
    let m = mesh("torus_8k");
    let exact = render(
        &m,
        &Scene::from_json_str(&v.to_string()).unwrap(),
        &opts(false),
    )
    .unwrap();
    let pre = render(&m, &preint(v, 128, 32), &opts(false)).unwrap();
    let (max, mean) = errors(&pre, &exact);
    eprintln!("clamped: max {max:.2e} mean {mean:.2e}");
    // Two knots, everything linear inside: the interpolation is nearly exact (measured
    // 2.4e-6); the clamped parts are closed forms.
    assert!(max < 1e-4 && mean < 1e-5, "clamped: {max} {mean}");
}

/// A constant medium in a unit cube (κ from the attenuation model at a scalar between the
/// table's grid points, the transfer function linear there): `α = 1 − e^{−κL}` along the
/// axis, to the table's interpolation error of a linear function (exact in `K`; the colour
/// is the knot colour, exact too).
#[test]
fn analytic_constant_medium() {
    let n = 3;
    let (pts, tets) =
        common::kuhn_grid((n, n, n), 1.0 / n as f64, glam::DVec3::ZERO, |_, _, _| true);
    let mut mesh = Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("c", 1, &vec![0.437; pts.len()])
        .unwrap();
    let v = serde_json::json!({
        "image": {"width": 8, "height": 8},
        "camera": {"projection": "orthographic", "eye": [0.5, 0.5, -2.0], "target": [0.5, 0.5, 0.5],
                   "up": [0, 1, 0], "height": 0.5},
        "field": "c",
        "transfer_function": {"points": [[0, 0.3, 0.6, 0.9, 0.0], [1, 0.3, 0.6, 0.9, 1.0]],
                              "unit_distance": 0.5, "opacity_model": "attenuation"},
        "early_termination": 1.0
    });
    let s = preint(v, 16, 8);
    let out = render(&mesh, &s, &opts(false)).unwrap();
    // Attenuation: κ = a / unit_distance = 0.437 / 0.5.
    let kappa: f64 = 2.0 * 0.437;
    let alpha = 1.0 - (-kappa).exp();
    for p in &out.image.pixels {
        assert!((p[3] as f64 - alpha).abs() < 1e-5, "{} vs {alpha}", p[3]);
        assert!(
            (p[0] as f64 - 0.3 * alpha).abs() < 1e-5,
            "{} vs {}",
            p[0],
            0.3 * alpha
        );
    }
}

/// The distributed render (fragments of each rank's cells) with the pre-integrated
/// integrator equals the single-process one.
#[test]
fn distributed_equals_single_process() {
    let m = mesh("torus_8k");
    let s = preint(scene_json("torus_8k", 48), 64, 16);
    let owners = slab_owners(&m, 0, 3, 3);
    let pieces = split_by_owner(&m, &owners, 3).unwrap();
    let single = render(&m, &s, &opts(false)).unwrap();
    let outs = LocalRanks::run(pieces.len(), |c| {
        use tetcast::distributed::Communicator;
        let part = Distributed {
            comm: c,
            local: pieces[c.rank()].as_ref(),
        };
        render(&part, &s, &opts(false))
    });
    let d = outs
        .into_iter()
        .map(|o| o.unwrap())
        .find_map(|o| o.output)
        .unwrap();
    let worst = single
        .image
        .pixels
        .iter()
        .zip(&d.image.pixels)
        .flat_map(|(x, y)| (0..4).map(move |k| (x[k] - y[k]).abs()))
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "{worst}");
    assert!(single.image.pixels.iter().any(|p| p[3] > 0.05));
}

/// One-line errors naming the key.
#[test]
fn scene_key_errors() {
    let base = scene_json("sphere_5k", 16);
    let err = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = base.clone();
        edit(&mut v);
        let e = Scene::from_json_str(&v.to_string())
            .unwrap_err()
            .to_string();
        assert!(!e.contains('\n'), "{e}");
        e
    };
    let e = err(&|v| {
        v["integrator"] = serde_json::json!("preintegrated");
        v["preintegration"] = serde_json::json!({"scalars": 1});
    });
    assert!(e.contains("preintegration.scalars"), "{e}");
    let e = err(&|v| {
        v["integrator"] = serde_json::json!("preintegrated");
        v["preintegration"] = serde_json::json!({"depths": 100000});
    });
    assert!(e.contains("preintegration.depths"), "{e}");
    let e = err(&|v| {
        v["integrator"] = serde_json::json!("preintegrated");
        v["preintegration"] = serde_json::json!({"scalars": 1024, "depths": 256});
    });
    assert!(e.contains("preintegration") && e.contains("MiB"), "{e}");
    let e = err(&|v| v["preintegration"] = serde_json::json!({"scalars": 64}));
    assert!(
        e.contains("preintegration") && e.contains("preintegrated"),
        "{e}"
    );
    let e = err(&|v| {
        v["integrator"] = serde_json::json!("preintegrated");
        v["preintegration"] = serde_json::json!({"scalar": 64});
    });
    assert!(e.contains("scalar"), "{e}");
    // Defaults.
    let mut v = base.clone();
    v["integrator"] = serde_json::json!("preintegrated");
    let s = Scene::from_json_str(&v.to_string()).unwrap();
    assert_eq!(
        s.integrator,
        tetcast::scene::Integrator::Preintegrated {
            resolution: tetcast::integrate::PreintResolution::default()
        }
    );
}

/// Modes other than unshaded DVR ignore the integrator, as they do the Riemann sum: the
/// same image as with the exact one.
#[test]
fn other_modes_ignore_it() {
    let m = mesh("sphere_5k");
    for mode in ["mip", "xray", "average"] {
        let mut v = scene_json("sphere_5k", 24);
        v["mode"] = serde_json::json!(mode);
        let a = render(
            &m,
            &Scene::from_json_str(&v.to_string()).unwrap(),
            &opts(false),
        )
        .unwrap();
        let b = render(&m, &preint(v, 64, 16), &opts(false)).unwrap();
        assert_eq!(a.image.pixels, b.image.pixels, "{mode}");
    }
}

/// The adaptive sampler builds the same per-ray integrator: at tolerance 0 (every pixel
/// traced) its image is the full render's with the table, not the exact integrator's
/// (which differs by ~1e-4 here, well above the 1e-6 allowed).
#[test]
fn adaptive_sampling_uses_the_table() {
    let m = mesh("sphere_5k");
    let v = scene_json("sphere_5k", 48);
    let full = render(&m, &preint(v.clone(), 32, 8), &opts(false)).unwrap();
    let mut a = v.clone();
    a["sampling"] = serde_json::json!({"mode": "adaptive", "tolerance": 0.0});
    let adaptive = render(&m, &preint(a, 32, 8), &opts(false)).unwrap();
    let exact = render(
        &m,
        &Scene::from_json_str(&v.to_string()).unwrap(),
        &opts(false),
    )
    .unwrap();
    let worst = |x: &RenderOutput, y: &RenderOutput| {
        x.image
            .pixels
            .iter()
            .zip(&y.image.pixels)
            .flat_map(|(p, q)| (0..4).map(move |k| (p[k] - q[k]).abs()))
            .fold(0.0f32, f32::max)
    };
    assert!(
        worst(&adaptive, &full) < 1e-6,
        "{}",
        worst(&adaptive, &full)
    );
    assert!(
        worst(&exact, &full) > 1e-5,
        "the comparison would prove nothing"
    );
}
