//! Adaptive image sampling (`"sampling": {"mode": "adaptive"}`) against the full render of
//! the same scene: at τ = 0 it is the full render bit for bit (every mode, values, depth,
//! grid marcher); the error falls with τ while the rays traced fall too; silhouettes, holes
//! and separate components are traced, not blurred; the progressive callback's rounds; the
//! scene keys' errors.

use crate::common;

use std::sync::Mutex;

use tetcast::render::{render, RenderOptions, RenderOutput};
use tetcast::scene::{AdaptiveSampling, Sampling, Scene};
use tetcast::Mesh;

fn mesh(name: &str) -> Mesh {
    let raw =
        tetcast::io::read_mesh(&common::bin::root().join(format!("meshes/{name}.vtu"))).unwrap();
    Mesh::from_raw_reordered(raw).unwrap().0
}

fn scene(path: &str, size: u32) -> Scene {
    let mut s = Scene::from_file(&common::bin::root().join(path)).unwrap();
    let c = s.camera;
    s.camera = tetcast::camera::Camera::new(
        c.eye(),
        c.eye() + c.forward(),
        c.up(),
        c.projection(),
        size,
        size,
    )
    .unwrap();
    s
}

fn adaptive(s: &Scene, tolerance: f64, initial_spacing: u32) -> Scene {
    let mut a = s.clone();
    a.sampling = Sampling::Adaptive(AdaptiveSampling {
        tolerance,
        initial_spacing,
    });
    a
}

fn opts(depth: bool) -> RenderOptions<'static> {
    RenderOptions {
        depth,
        ..RenderOptions::default()
    }
}

/// Per-pixel largest channel difference.
fn diffs(a: &RenderOutput, b: &RenderOutput) -> Vec<f32> {
    a.image
        .pixels
        .iter()
        .zip(&b.image.pixels)
        .map(|(x, y)| (0..4).map(|k| (x[k] - y[k]).abs()).fold(0.0, f32::max))
        .collect()
}

/// Mean, 99.9th percentile and max of the differences.
fn error_stats(mut d: Vec<f32>) -> [f64; 3] {
    let mean = d.iter().map(|&x| x as f64).sum::<f64>() / d.len() as f64;
    d.sort_by(f32::total_cmp);
    let p = d[((d.len() - 1) as f64 * 0.999) as usize] as f64;
    [mean, p, *d.last().unwrap() as f64]
}

fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

fn assert_identical(full: &RenderOutput, ad: &RenderOutput, what: &str) {
    let fa: Vec<f32> = full.image.pixels.iter().flatten().copied().collect();
    let fb: Vec<f32> = ad.image.pixels.iter().flatten().copied().collect();
    assert!(
        same_bits(&fa, &fb),
        "{what}: image differs from the full render"
    );
    match (&full.values, &ad.values) {
        (Some(x), Some(y)) => assert!(same_bits(x, y), "{what}: values differ"),
        (None, None) => {}
        _ => panic!("{what}: values present in one render only"),
    }
    match (&full.depth, &ad.depth) {
        (Some(x), Some(y)) => assert!(same_bits(x, y), "{what}: depth differs"),
        (None, None) => {}
        _ => panic!("{what}: depth present in one render only"),
    }
    assert_eq!(
        ad.stats.rays, full.stats.rays,
        "{what}: τ = 0 traces every pixel"
    );
    assert_eq!(
        ad.stats.crossings, full.stats.crossings,
        "{what}: crossings"
    );
}

#[test]
fn tolerance_zero_is_the_full_render_in_every_mode() {
    let m = mesh("torus_8k");
    for mode in ["dvr", "mip", "average", "xray", "iso", "shaded", "iso_dvr"] {
        let s = scene(&format!("docs/scenes/torus_8k.{mode}.json"), 101);
        let full = render(&m, &s, &opts(true)).unwrap();
        for spacing in [1, 5, 8] {
            let ad = render(&m, &adaptive(&s, 0.0, spacing), &opts(true)).unwrap();
            assert_identical(&full, &ad, &format!("{mode}, spacing {spacing}"));
            assert_eq!(ad.stats.pixels, 101 * 101);
        }
    }
}

#[test]
fn tolerance_zero_is_the_full_render_on_the_grid_marcher() {
    let m = mesh("sphere_5k");
    let s = scene("meshes/sphere_5k.scene.json", 64);
    let (vol, _) = tetcast::grid::resample_field(
        &m,
        &s.field,
        s.component,
        &tetcast::grid::ResampleOptions::new(tetcast::grid::Resolution::Longest(24)),
    )
    .unwrap();
    let full = tetcast::render::render(&vol, &s, &opts(false)).unwrap();
    let ad = tetcast::render::render(&vol, &adaptive(&s, 0.0, 8), &opts(false)).unwrap();
    assert_identical(&full, &ad, "grid marcher");
    let coarse = tetcast::render::render(&vol, &adaptive(&s, 0.01, 8), &opts(false)).unwrap();
    assert!(coarse.stats.rays < full.stats.rays);
    let [mean, _, _] = error_stats(diffs(&full, &coarse));
    assert!(mean <= 1e-3, "grid marcher τ = 0.01: mean error {mean}");
}

/// The error against the full render falls as τ falls, the rays traced rise, and the
/// error stays well inside τ: mean ≤ τ/10, 99.9th percentile ≤ τ (committed meshes: convex,
/// non-convex with a hole, two components; camera inside the mesh).
#[test]
fn error_falls_with_tolerance() {
    for (name, scene_path) in [
        ("sphere_10k", "meshes/sphere_10k.scene.json"),
        ("torus_8k", "meshes/torus_8k.scene.json"),
        ("two_spheres", "meshes/two_spheres.scene.json"),
        ("cavity", "meshes/cavity.scene.json"),
        ("torus_8k", "docs/scenes/torus_8k.shaded.json"),
    ] {
        let m = mesh(name);
        let s = scene(scene_path, 320);
        let full = render(&m, &s, &opts(false)).unwrap();
        let mut last_err = f64::INFINITY;
        let mut last_rays = u64::MAX;
        for tol in [0.002, 0.01, 0.03].into_iter().rev() {
            let ad = render(&m, &adaptive(&s, tol, 8), &opts(false)).unwrap();
            let [mean, p999, max] = error_stats(diffs(&full, &ad));
            eprintln!(
                "{name} {scene_path} τ {tol}: rays {} of {} ({:.1} %), mean {mean:.2e}, 99.9 % {p999:.2e}, max {max:.2e}",
                ad.stats.rays,
                ad.stats.pixels,
                100.0 * ad.stats.rays as f64 / ad.stats.pixels as f64
            );
            assert_eq!(ad.stats.pixels, 320 * 320);
            assert_eq!(ad.stats.lost_rays, 0);
            assert!(mean <= tol / 10.0, "{name} τ {tol}: mean error {mean}");
            assert!(p999 <= tol, "{name} τ {tol}: 99.9th percentile {p999}");
            assert!(mean <= last_err, "{name}: error rose as τ fell to {tol}");
            assert!(
                ad.stats.rays >= last_rays || last_rays == u64::MAX,
                "{name}: rays fell as τ fell to {tol}"
            );
            assert!(
                ad.stats.rays < full.stats.rays,
                "{name} τ {tol}: no rays saved"
            );
            last_err = mean;
            last_rays = ad.stats.rays;
        }
    }
}

/// Hit or miss is never interpolated across a silhouette: wherever the full render's ray
/// enters the mesh and its neighbour's does not (the outline, the torus' hole, the gap
/// between two components), the adaptive render traced that pixel, so the maps of rays
/// that miss (MIP value NaN) are equal, even at τ = 1 where colour never refines.
#[test]
fn silhouettes_and_holes_are_traced() {
    use tetcast::scene::Mode;
    for (name, scene_path) in [
        ("torus_8k", "docs/scenes/torus_8k.mip.json"),
        ("two_spheres", "meshes/two_spheres.scene.json"),
        ("cavity", "meshes/cavity.scene.json"),
    ] {
        let m = mesh(name);
        let mut s = scene(scene_path, 256);
        s.mode = Mode::Mip;
        let full = render(&m, &s, &opts(false)).unwrap();
        let ad = render(&m, &adaptive(&s, 1.0, 8), &opts(false)).unwrap();
        let miss = |o: &RenderOutput| -> Vec<bool> {
            o.values
                .as_ref()
                .unwrap()
                .iter()
                .map(|v| v.is_nan())
                .collect()
        };
        let (mf, ma) = (miss(&full), miss(&ad));
        assert!(
            mf.iter().any(|&x| x) && mf.iter().any(|&x| !x),
            "{name}: an outline in view"
        );
        let wrong = mf.iter().zip(&ma).filter(|(a, b)| a != b).count();
        assert_eq!(wrong, 0, "{name}: {wrong} pixels hit in one render only");
        assert!(
            ad.stats.rays < full.stats.rays / 2,
            "{name}: τ = 1 traced {} rays",
            ad.stats.rays
        );
    }
}

/// What the test keeps of each refinement round: round, rays, last, image.
type Round = (u32, u64, bool, Vec<[f32; 4]>);

#[test]
fn progressive_rounds_end_with_the_returned_image() {
    let m = mesh("torus_8k");
    let s = scene("meshes/torus_8k.scene.json", 128);
    for tol in [0.0, 0.01] {
        let rounds: Mutex<Vec<Round>> = Mutex::new(Vec::new());
        let cb = |r: &tetcast::render::Refinement| {
            rounds
                .lock()
                .unwrap()
                .push((r.round, r.rays, r.last, r.image.pixels.clone()));
        };
        let o = RenderOptions {
            refined: Some(&cb),
            ..RenderOptions::default()
        };
        let out = render(&m, &adaptive(&s, tol, 8), &o).unwrap();
        let r = rounds.into_inner().unwrap();
        assert!(r.len() >= 3, "τ {tol}: {} rounds", r.len());
        for w in r.windows(2) {
            assert!(
                w[1].0 > w[0].0 && w[1].1 > w[0].1,
                "τ {tol}: rounds and rays increase"
            );
        }
        assert!(r.iter().rev().skip(1).all(|x| !x.2) && r.last().unwrap().2);
        assert_eq!(r.last().unwrap().1, out.stats.rays);
        assert_eq!(r.last().unwrap().3, out.image.pixels);
        // The first image is a coarse version of the last one: nearer to it than an empty
        // image is.
        let mean_diff = |a: &[[f32; 4]]| {
            let d: Vec<f32> = a
                .iter()
                .zip(&out.image.pixels)
                .map(|(x, y)| (0..4).map(|k| (x[k] - y[k]).abs()).fold(0.0, f32::max))
                .collect();
            error_stats(d)[0]
        };
        let first = mean_diff(&r[0].3);
        let empty = mean_diff(&vec![[0.0; 4]; out.image.pixels.len()]);
        assert!(
            first < 0.5 * empty,
            "τ {tol}: first round's mean difference {first}, an empty image's {empty}"
        );
    }
}

#[test]
fn tiny_and_odd_images() {
    let m = mesh("sphere_5k");
    for (w, h) in [
        (1, 1),
        (1, 40),
        (40, 1),
        (2, 2),
        (3, 97),
        (65, 66),
        (129, 7),
    ] {
        let mut s = scene("meshes/sphere_5k.scene.json", 8);
        let c = s.camera;
        s.camera = tetcast::camera::Camera::new(
            c.eye(),
            c.eye() + c.forward(),
            c.up(),
            c.projection(),
            w,
            h,
        )
        .unwrap();
        let full = render(&m, &s, &opts(true)).unwrap();
        let ad = render(&m, &adaptive(&s, 0.0, 8), &opts(true)).unwrap();
        assert_identical(&full, &ad, &format!("{w}x{h}"));
        let ad = render(&m, &adaptive(&s, 0.05, 3), &opts(true)).unwrap();
        assert_eq!(ad.image.pixels.len(), (w * h) as usize);
        assert!(ad.image.pixels.iter().flatten().all(|x| x.is_finite()));
        let [mean, _, _] = error_stats(diffs(&full, &ad));
        assert!(mean <= 0.005, "{w}x{h}: mean error {mean}");
    }
}

#[test]
fn scene_keys() {
    let base =
        std::fs::read_to_string(common::bin::root().join("meshes/sphere_5k.scene.json")).unwrap();
    let with = |sampling: &str| {
        let t = base.trim_end().trim_end_matches('}');
        format!("{t}, \"sampling\": {sampling}}}")
    };
    let s = Scene::from_json_str(&with(
        r#"{"mode": "adaptive", "tolerance": 0.02, "initial_spacing": 4}"#,
    ))
    .unwrap();
    assert_eq!(
        s.sampling,
        Sampling::Adaptive(AdaptiveSampling {
            tolerance: 0.02,
            initial_spacing: 4
        })
    );
    let s = Scene::from_json_str(&with(r#"{"mode": "adaptive"}"#)).unwrap();
    assert_eq!(s.sampling, Sampling::Adaptive(AdaptiveSampling::default()));
    assert_eq!(
        Scene::from_json_str(&base).unwrap().sampling,
        Sampling::Full
    );
    for (bad, frag) in [
        (
            r#"{"mode": "adaptive", "tolerance": -0.1}"#,
            "sampling.tolerance",
        ),
        (
            r#"{"mode": "adaptive", "tolerance": 1.5}"#,
            "sampling.tolerance",
        ),
        (
            r#"{"mode": "adaptive", "initial_spacing": 0}"#,
            "sampling.initial_spacing",
        ),
        (
            r#"{"mode": "adaptive", "initial_spacing": 65}"#,
            "sampling.initial_spacing",
        ),
        (r#"{"mode": "full", "tolerance": 0.1}"#, "sampling"),
        (r#"{"mode": "sparse"}"#, "sampling"),
        (r#"{"mode": "adaptive", "tol": 0.1}"#, "tol"),
    ] {
        let e = Scene::from_json_str(&with(bad)).unwrap_err().to_string();
        assert!(e.contains(frag), "{bad}: {e}");
        assert!(!e.contains('\n'), "{bad}: one line: {e}");
    }
    let b = Scene::builder(
        Scene::from_json_str(&base).unwrap().camera,
        "f",
        Scene::from_json_str(&base).unwrap().transfer_function,
    )
    .sampling(Sampling::Adaptive(AdaptiveSampling {
        tolerance: f64::NAN,
        initial_spacing: 8,
    }))
    .build();
    assert!(b.unwrap_err().to_string().contains("sampling.tolerance"));
}

#[test]
fn cli_adaptive_and_progressive() {
    let dir = common::bin::Scratch::new("adaptive_cli");
    let mesh = common::bin::repo("meshes/torus_8k.vtu");
    let sc = common::bin::repo("meshes/torus_8k.scene.json");
    let (code, out, err) = common::bin::run_text(&[
        "render",
        &mesh,
        "--scene",
        &sc,
        "-o",
        &dir.arg("a.png"),
        "--adaptive",
        "--stats",
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    let line = out.lines().find(|l| l.contains("pixels")).unwrap();
    let rays: u64 = line
        .split(", ")
        .find(|p| p.ends_with(" hit)"))
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(line.contains("65536 pixels") && rays < 65536, "{line}");
    let (code, _, err) = common::bin::run_text(&[
        "render",
        &mesh,
        "--scene",
        &sc,
        "-o",
        &dir.arg("p.png"),
        "--progressive",
        "-q",
        "--raw",
        &dir.arg("p.npy"),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = common::bin::run_text(&[
        "render",
        &mesh,
        "--scene",
        &sc,
        "-o",
        &dir.arg("f.png"),
        "-q",
        "--raw",
        &dir.arg("f.npy"),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read(dir.path("p.npy")).unwrap(),
        std::fs::read(dir.path("f.npy")).unwrap(),
        "--progressive with full sampling is the full render"
    );
    assert_eq!(
        dir.entries(),
        vec!["a.png", "f.npy", "f.png", "p.npy", "p.png"]
    );
    for bad in ["-0.5", "2", "x"] {
        let (code, _, err) = common::bin::run_text(&[
            "render",
            &mesh,
            "--scene",
            &sc,
            "-o",
            &dir.arg("b.png"),
            &format!("--adaptive={bad}"),
        ]);
        assert_eq!(code, 2);
        assert!(err.contains("tolerance"), "{bad}: {err}");
    }
}

mod random_scenes {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

        /// Any image size, spacing and tolerance, and cameras outside, grazing and inside
        /// the non-convex torus: no panic, every pixel finite, traced pixels exactly the
        /// full render's, τ = 0 the full render. (No error bound: a torus seen between
        /// the first lattice's rays of a tiny image is missed, as documented.)
        #[test]
        fn adaptive_is_sound_on_random_views(
            w in 1u32..90, h in 1u32..90, spacing in 1u32..20, tol in 0.0f64..0.2,
            az in 0.0f64..360.0, el in -80.0f64..80.0, dist in 0.3f64..8.0,
        ) {
            let m = mesh("torus_8k");
            let mut s = scene("meshes/torus_8k.scene.json", 8);
            let (a, e) = (az.to_radians(), el.to_radians());
            let eye = glam::DVec3::new(dist * e.cos() * a.cos(), dist * e.cos() * a.sin(), dist * e.sin());
            s.camera = tetcast::camera::Camera::new(eye, glam::DVec3::ZERO, glam::DVec3::Z, s.camera.projection(), w, h).unwrap();
            let full = render(&m, &s, &opts(true)).unwrap();
            let zero = render(&m, &adaptive(&s, 0.0, spacing), &opts(true)).unwrap();
            assert_identical(&full, &zero, "τ = 0");
            let ad = render(&m, &adaptive(&s, tol, spacing), &opts(true)).unwrap();
            prop_assert!(ad.image.pixels.iter().flatten().all(|x| x.is_finite()));
            prop_assert_eq!(ad.stats.pixels, (w * h) as u64);
            prop_assert_eq!(ad.stats.lost_rays, 0);
            prop_assert!(ad.stats.rays <= full.stats.rays);
            // Each traced pixel (one ray each) is the full render's, bit for bit.
            let equal = ad.image.pixels.iter().zip(&full.image.pixels)
                .filter(|(x, y)| x.iter().zip(y.iter()).all(|(p, q)| p.to_bits() == q.to_bits()))
                .count() as u64;
            prop_assert!(equal >= ad.stats.rays, "{} pixels equal the full render, {} traced", equal, ad.stats.rays);
        }
    }
}

/// With an opaque surface (the body in the flow): τ = 0 is the full render, and the
/// surface's outline is traced, not blurred: at τ = 1 the pixels where the ray ends on the
/// body (opaque: alpha 1) are the same as the full render's; the error stays small.
#[test]
fn surface_outlines_are_traced() {
    let m = mesh("body_in_flow");
    let mut s = scene("meshes/body_in_flow.scene.json", 200);
    assert_eq!(s.surfaces.len(), 1);
    let full = render(&m, &s, &opts(true)).unwrap();
    let zero = render(&m, &adaptive(&s, 0.0, 8), &opts(true)).unwrap();
    assert_identical(&full, &zero, "body in flow, τ = 0");
    let ad = render(&m, &adaptive(&s, 1.0, 8), &opts(false)).unwrap();
    let body = |o: &RenderOutput| -> Vec<bool> {
        o.image.pixels.iter().map(|p| p[3] >= 0.999_999).collect()
    };
    let (bf, ba) = (body(&full), body(&ad));
    let n = bf.iter().filter(|&&x| x).count();
    assert!(n > 1000, "the body covers {n} pixels");
    let wrong = bf.iter().zip(&ba).filter(|(a, b)| a != b).count();
    assert_eq!(wrong, 0, "{wrong} pixels on the body in one render only");
    s.sampling = Sampling::Adaptive(AdaptiveSampling::default());
    let ad = render(&m, &s, &opts(false)).unwrap();
    let [mean, p999, _] = error_stats(diffs(&full, &ad));
    assert!(
        mean <= 1e-3 && p999 <= 0.01,
        "τ = 0.01: mean {mean}, 99.9 % {p999}"
    );
    assert!(ad.stats.rays < full.stats.rays, "{} rays", ad.stats.rays);
}

/// The sampler's cost savings ([`tetcast::render::SamplerLevers`]) against the sampler
/// without them, on the committed meshes at 320² and τ = 0.002, 0.01, 0.03: tracing the last level as
/// leaves (not inserted) traces at most 5 % more rays, inserts fewer samples, and its error
/// against the full render is no worse than 1.25× (mean, 99.9th percentile) and 1.5× (max)
/// the sampler's without it, plus 1e-4, and stays inside the τ bounds of
/// `error_falls_with_tolerance`.
#[test]
fn sampler_levers_keep_the_image() {
    use tetcast::render::SamplerLevers;
    for (name, scene_path) in [
        ("sphere_10k", "meshes/sphere_10k.scene.json"),
        ("torus_8k", "meshes/torus_8k.scene.json"),
        ("two_spheres", "meshes/two_spheres.scene.json"),
        ("torus_8k", "docs/scenes/torus_8k.shaded.json"),
    ] {
        let m = mesh(name);
        let s = scene(scene_path, 320);
        let full = render(&m, &s, &opts(false)).unwrap();
        for tol in [0.002, 0.01, 0.03] {
            let with = |levers: SamplerLevers| {
                tetcast::render::with_sampler_levers(levers, || {
                    render(&m, &adaptive(&s, tol, 8), &opts(true))
                })
                .unwrap()
            };
            let none = with(SamplerLevers::NONE);
            let all = with(SamplerLevers::ALL);
            let leaf = with(SamplerLevers {
                leaf_last_level: true,
                lanes: false,
            });
            let lanes = with(SamplerLevers {
                leaf_last_level: false,
                lanes: true,
            });
            // Rays traced together in SIMD lanes give the samples the one-by-one walk gives.
            assert_identical_adaptive(&leaf, &all, &format!("{name} τ {tol}: lanes, leaves"));
            assert_identical_adaptive(&lanes, &none, &format!("{name} τ {tol}: lanes"));
            let batched = |o: &RenderOutput| o.sampler.unwrap().batched_rays;
            assert_eq!(batched(&none) + batched(&leaf), 0, "{name} τ {tol}");
            // Every ray goes in a batch where the full render traces its tiles together.
            let batches = full.walk_cache != tetcast::traverse::WalkCacheUse::NotApplicable;
            eprintln!("{name} {scene_path}: batches {batches}");
            for o in [&all, &lanes] {
                let want = if batches { o.stats.rays } else { 0 };
                assert_eq!(batched(o), want, "{name} {scene_path} τ {tol}: batched");
            }
            let [m0, p0, x0] = error_stats(diffs(&full, &none));
            let [m1, p1, x1] = error_stats(diffs(&full, &all));
            let (i0, i1) = (
                none.sampler.unwrap().insertions,
                all.sampler.unwrap().insertions,
            );
            eprintln!(
                "{name} {scene_path} τ {tol}: rays {} → {}, insertions {i0} → {i1}, mean {m0:.2e} → {m1:.2e}, 99.9 % {p0:.2e} → {p1:.2e}, max {x0:.2e} → {x1:.2e}",
                none.stats.rays, all.stats.rays
            );
            assert!(
                all.stats.rays as f64 <= 1.05 * none.stats.rays as f64,
                "{name} τ {tol}: rays {} → {}",
                none.stats.rays,
                all.stats.rays
            );
            assert!(i1 < i0, "{name} τ {tol}: insertions {i0} → {i1}");
            assert!(m1 <= 1.25 * m0 + 1e-4, "{name} τ {tol}: mean {m0} → {m1}");
            assert!(p1 <= 1.25 * p0 + 1e-4, "{name} τ {tol}: 99.9 % {p0} → {p1}");
            assert!(x1 <= 1.5 * x0 + 1e-4, "{name} τ {tol}: max {x0} → {x1}");
            assert!(m1 <= tol / 10.0 && p1 <= tol, "{name} τ {tol}: {m1}, {p1}");
        }
    }
}

/// Two adaptive renders with the same rays and the same image, values and depth, bit for
/// bit.
fn assert_identical_adaptive(a: &RenderOutput, b: &RenderOutput, what: &str) {
    assert_eq!(a.stats.rays, b.stats.rays, "{what}: rays");
    let fa: Vec<f32> = a.image.pixels.iter().flatten().copied().collect();
    let fb: Vec<f32> = b.image.pixels.iter().flatten().copied().collect();
    assert!(same_bits(&fa, &fb), "{what}: image differs");
    match (&a.depth, &b.depth) {
        (Some(x), Some(y)) => assert!(same_bits(x, y), "{what}: depth differs"),
        (None, None) => {}
        _ => panic!("{what}: depth present in one render only"),
    }
}
