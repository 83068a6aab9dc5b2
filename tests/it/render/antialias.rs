//! Several rays per pixel (`"samples_per_pixel"`): each pixel is the box-filtered mean of
//! the brute-force oracle over the same sub-pixel rays; 1 is the plain render bit for bit;
//! edges converge as the count grows; bad counts are one-line errors.

use crate::common;

use common::{oracle_pixel, scene_json, test_tf};
use tetcast::camera::PixelFilter;
use tetcast::render::{render, sub_pixel, sub_pixel_filtered, RenderOptions, RenderOutput};
use tetcast::scene::Scene;

const CAM: &str = r#"{"projection":"perspective","eye":[4.2,-2.9,2.6],"target":[1,1,0.8],"up":[0,0,1],"fov_y_deg":36}"#;

use common::HoledGrid as Case;

fn case() -> Case {
    common::holed_grid()
}

fn run(c: &Case, w: u32, h: u32, spp: u32) -> (Scene, RenderOutput) {
    let tf = test_tf();
    let extra = format!(r#","samples_per_pixel":{spp}"#);
    let scene = Scene::from_json_str(&scene_json(w, h, CAM, "f", &tf, &extra)).unwrap();
    let out = render(
        &c.mesh,
        &scene,
        &RenderOptions {
            depth: true,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    (scene, out)
}

#[test]
fn pixels_are_the_mean_of_the_oracle_over_the_sub_pixel_rays() {
    let c = case();
    let tf = test_tf();
    for (spp, w, h) in [(4u32, 24, 18), (9, 24, 18), (4, 64, 48)] {
        let (scene, out) = run(&c, w, h, spp);
        assert_eq!(out.stats.rays, (w * h * spp) as u64);
        let m = (spp as f64).sqrt() as u32;
        let mut worst = 0.0f64;
        for r in 0..scene.height() {
            for col in 0..scene.width() {
                let mut want = [0.0; 4];
                for k in 0..spp {
                    let at = sub_pixel(r, col, m, k);
                    assert!((0.0..1.0).contains(&at.x) && (0.0..1.0).contains(&at.y));
                    // Stratified: ray k lies in cell (k mod m, k div m).
                    assert_eq!(
                        ((at.x * m as f64) as u32, (at.y * m as f64) as u32),
                        (k % m, k / m)
                    );
                    let ray = scene.camera.ray_at(r, col, at.x, at.y);
                    let p = oracle_pixel(&c.pts, &c.tets, Some(&c.s), None, &ray, &tf, 2e-4);
                    for ch in 0..4 {
                        want[ch] += p[ch] / spp as f64;
                    }
                }
                let g = out.image.get(r, col);
                for ch in 0..4 {
                    worst = worst.max((f64::from(g[ch]) - want[ch]).abs());
                }
            }
        }
        assert!(worst < 1e-5, "{spp} rays per pixel: max difference {worst}");
    }
}

#[test]
fn one_ray_is_the_plain_render_and_edges_converge() {
    let c = case();
    let tf = test_tf();
    let plain = Scene::from_json_str(&scene_json(64, 48, CAM, "f", &tf, "")).unwrap();
    let p = render(&c.mesh, &plain, &RenderOptions::default()).unwrap();
    let (_, one) = run(&c, 64, 48, 1);
    assert_eq!(p.image.pixels, one.image.pixels);
    // Against 256 rays per pixel, the error on the silhouettes (pixels whose 3×3
    // neighbourhood in the reference spans an opacity range over 0.3) falls with the count.
    let (_, reference) = run(&c, 64, 48, 256);
    let (w, h) = (64usize, 48usize);
    let alpha = |r: usize, c: usize| reference.image.pixels[r * w + c][3];
    let edges: Vec<usize> = (0..w * h)
        .filter(|&k| {
            let (r, c) = (k / w, k % w);
            let mut lo = f32::INFINITY;
            let mut hi = f32::NEG_INFINITY;
            for rr in r.saturating_sub(1)..(r + 2).min(h) {
                for cc in c.saturating_sub(1)..(c + 2).min(w) {
                    lo = lo.min(alpha(rr, cc));
                    hi = hi.max(alpha(rr, cc));
                }
            }
            hi - lo > 0.3
        })
        .collect();
    assert!(edges.len() > 100, "{} edge pixels", edges.len());
    let err = |o: &RenderOutput| -> f64 {
        edges
            .iter()
            .map(|&k| {
                let (a, b) = (o.image.pixels[k], reference.image.pixels[k]);
                (0..4)
                    .map(|ch| (a[ch] - b[ch]).abs() as f64)
                    .fold(0.0, f64::max)
            })
            .sum::<f64>()
            / edges.len() as f64
    };
    let mut errors = Vec::new();
    for spp in [1u32, 4, 16, 64] {
        let (_, o) = run(&c, 64, 48, spp);
        let e = err(&o);
        eprintln!(
            "{spp} rays per pixel: mean error on {} edge pixels against 256: {e:.3e}",
            edges.len()
        );
        if let Some(&last) = errors.last() {
            assert!(e < last, "{spp}: error {e} did not fall (was {last})");
        }
        errors.push(e);
    }
    assert!(
        errors[2] < 0.25 * errors[0],
        "16 rays: {} vs 1 ray: {}",
        errors[2],
        errors[0]
    );
}

#[test]
fn tent_pixels_are_the_mean_of_the_oracle_over_the_warped_rays() {
    let c = case();
    let tf = test_tf();
    let (w, h) = (24u32, 18u32);
    for spp in [4u32, 16] {
        let extra = format!(r#","samples_per_pixel":{spp},"pixel_filter":"tent""#);
        let scene = Scene::from_json_str(&scene_json(w, h, CAM, "f", &tf, &extra)).unwrap();
        let out = render(&c.mesh, &scene, &RenderOptions::default()).unwrap();
        let (_, boxed) = run(&c, w, h, spp);
        let m = (spp as f64).sqrt() as u32;
        let (mut worst, mut box_diff) = (0.0f64, 0.0f64);
        let mut spread = 0.0f64;
        for r in 0..h {
            for col in 0..w {
                let mut want = [0.0; 4];
                for k in 0..spp {
                    let at = sub_pixel_filtered(r, col, m, k, PixelFilter::Tent);
                    let b = sub_pixel(r, col, m, k);
                    // The warp keeps each ray on its side of the centre, within ±1 pixel.
                    for (t, u) in [(at.x, b.x), (at.y, b.y)] {
                        assert!((-0.5..1.5).contains(&t), "{t}");
                        assert_eq!(t < 0.5, u < 0.5);
                        spread = spread.max((t - 0.5).abs());
                    }
                    let ray = scene.camera.ray_at(r, col, at.x, at.y);
                    let p = oracle_pixel(&c.pts, &c.tets, Some(&c.s), None, &ray, &tf, 2e-4);
                    for ch in 0..4 {
                        want[ch] += p[ch] / spp as f64;
                    }
                }
                let g = out.image.get(r, col);
                let gb = boxed.image.get(r, col);
                for ch in 0..4 {
                    worst = worst.max((f64::from(g[ch]) - want[ch]).abs());
                    box_diff = box_diff.max((g[ch] - gb[ch]).abs() as f64);
                }
            }
        }
        eprintln!(
            "tent, {spp} rays: max difference from the oracle {worst:.2e}, from the box filter {box_diff:.2e}, rays up to {spread:.3} px from the centre"
        );
        assert!(worst < 1e-5, "{spp} rays per pixel: max difference {worst}");
        assert!(box_diff > 1e-2, "the tent differs from the box: {box_diff}");
        assert!(
            spread > 0.5,
            "the tent reaches into the neighbours: {spread}"
        );
    }
    // One ray per pixel: the centre, whatever the filter.
    let extra = r#","pixel_filter":"tent""#;
    let scene = Scene::from_json_str(&scene_json(w, h, CAM, "f", &tf, extra)).unwrap();
    let one = render(&c.mesh, &scene, &RenderOptions::default()).unwrap();
    let (_, plain) = run(&c, w, h, 1);
    assert_eq!(one.image.pixels, plain.image.pixels);
}

#[test]
fn bad_counts_are_errors() {
    let tf = test_tf();
    for n in ["0", "3", "8", "257", "1024"] {
        let extra = format!(r#","samples_per_pixel":{n}"#);
        let e = Scene::from_json_str(&scene_json(8, 8, CAM, "f", &tf, &extra))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("samples_per_pixel") && !e.contains('\n'),
            "{n}: {e}"
        );
    }
    let e = Scene::from_json_str(&scene_json(
        8,
        8,
        CAM,
        "f",
        &tf,
        r#","samples_per_pixel":-1"#,
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("samples_per_pixel"), "{e}");
    let mesh = common::bin::repo("meshes/torus_8k.vtu");
    let sc = common::bin::repo("meshes/torus_8k.scene.json");
    let dir = common::bin::Scratch::new("spp_cli");
    for bad in ["3", "0", "x"] {
        let (code, _, err) = common::bin::run_text(&[
            "render",
            &mesh,
            "--scene",
            &sc,
            "-o",
            &dir.arg("a.png"),
            "--spp",
            bad,
        ]);
        assert_eq!(code, 2, "{bad}");
        assert!(
            err.contains("spp") && err.trim().lines().count() == 1,
            "{bad}: {err}"
        );
    }
    let (code, out, err) = common::bin::run_text(&[
        "render",
        &mesh,
        "--scene",
        &sc,
        "-o",
        &dir.arg("a.png"),
        "--spp",
        "4",
        "--stats",
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("65536 pixels, 262144 rays"), "{out}");
}
