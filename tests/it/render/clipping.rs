//! Clip planes, the crop box and the cap against the brute-force oracle: every tet clipped
//! against the ray, the intervals then clipped against each kept half-space on its own (the
//! signed distance is linear along an interval), integrated by the midpoint rule; the cap is
//! the transfer function's colour of the oracle's field at the cut. Non-convex mesh (a hole),
//! planes and box faces lying exactly on tet faces and through vertices, oblique planes,
//! cameras in the kept region, in the removed one and inside the hole.

use crate::common;

use common::{clip_all, integrate, merge, scene_json, test_tf, Interval, OracleTf};
use glam::DVec3;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::traverse::Ray;

use common::HoledGrid as Case;

fn case() -> Case {
    common::holed_grid()
}

/// A kept half-space `(p − o)·n ≥ 0`.
#[derive(Clone, Copy)]
struct Half {
    o: DVec3,
    n: DVec3,
}

fn halves(planes: &[([f64; 3], [f64; 3])], bx: Option<([f64; 3], [f64; 3])>) -> Vec<Half> {
    let mut v: Vec<Half> = planes
        .iter()
        .map(|(o, n)| Half {
            o: DVec3::from(*o),
            n: DVec3::from(*n),
        })
        .collect();
    if let Some((lo, hi)) = bx {
        for k in 0..3 {
            let mut e = DVec3::ZERO;
            e[k] = 1.0;
            v.push(Half {
                o: DVec3::from(lo),
                n: e,
            });
            v.push(Half {
                o: DVec3::from(hi),
                n: -e,
            });
        }
    }
    v
}

/// The oracle's intervals restricted to the kept region, each clipped against every half
/// on its own; and where the kept part of the ray begins (`None`: nothing kept).
fn clip_to(iv: &[Interval], ray: &Ray, hs: &[Half]) -> Vec<Interval> {
    let mut out = Vec::new();
    for i in iv {
        let (mut a, mut b) = (i.t0, i.t1);
        for h in hs {
            let g = |t: f64| (ray.at(t) - h.o).dot(h.n);
            let (ga, gb) = (g(a), g(b));
            if ga < 0.0 && gb < 0.0 {
                a = b;
                break;
            }
            if ga < 0.0 {
                a += (b - a) * (-ga / (gb - ga));
            } else if gb < 0.0 {
                b = a + (b - a) * (ga / (ga - gb));
            }
        }
        if b > a {
            let s = |t: f64| i.s0 + (i.s1 - i.s0) * ((t - i.t0) / (i.t1 - i.t0));
            out.push(Interval {
                t0: a,
                t1: b,
                s0: s(a),
                s1: s(b),
                tet: i.tet,
            });
        }
    }
    out
}

/// Where the ray enters the kept region, by bisection-free reasoning on each half: the
/// largest entry distance of the halves the ray enters (0 if it starts inside all).
fn kept_entry(ray: &Ray, hs: &[Half]) -> f64 {
    let mut t = 0.0f64;
    for h in hs {
        let d = ray.dir.dot(h.n);
        if d > 0.0 {
            t = t.max((h.o - ray.origin).dot(h.n) / d);
        }
    }
    t
}

fn json_planes(
    planes: &[([f64; 3], [f64; 3])],
    bx: Option<([f64; 3], [f64; 3])>,
    cap: bool,
) -> String {
    let mut s = String::new();
    if !planes.is_empty() {
        let p: Vec<String> = planes
            .iter()
            .map(|(o, n)| format!(r#"{{"origin":{o:?},"normal":{n:?}}}"#))
            .collect();
        s += &format!(r#","clip_planes":[{}]"#, p.join(","));
    }
    if let Some((lo, hi)) = bx {
        s += &format!(r#","crop_box":{{"min":{lo:?},"max":{hi:?}}}"#);
    }
    if cap {
        s += r#","cap":true"#;
    }
    s
}

/// The cap's colour: the oracle transfer function's rgb at `s`, opaque.
fn cap_rgba(tf: &OracleTf, s: f64) -> [f64; 4] {
    let (rgb, _) = tf.eval(s);
    [rgb[0], rgb[1], rgb[2], 1.0]
}

const CAMS: [&str; 4] = [
    r#"{"projection":"perspective","eye":[4.2,-2.9,2.6],"target":[1,1,0.8],"up":[0,0,1],"fov_y_deg":36}"#,
    r#"{"projection":"orthographic","eye":[1.05,-3.5,1.02],"target":[1.05,1,1.02],"up":[0,0,1],"height":3.4}"#,
    // Inside the hole.
    r#"{"projection":"perspective","eye":[1.0,0.72,0.75],"target":[1.9,1.9,1.4],"up":[0,0,1],"fov_y_deg":80}"#,
    // Inside the mesh, on the side the first case's plane removes.
    r#"{"projection":"perspective","eye":[0.3,0.25,1.2],"target":[1.6,1.5,0.9],"up":[0,0,1],"fov_y_deg":70}"#,
];

type Planes = Vec<([f64; 3], [f64; 3])>;
/// A crop box's corners.
type BoxSpec = Option<([f64; 3], [f64; 3])>;

/// A test cut: its name, planes (origin, normal) and box.
struct Cut(&'static str, Planes, BoxSpec);

fn cuts() -> Vec<Cut> {
    vec![
        // An oblique plane.
        Cut("oblique", vec![([1.0, 0.9, 1.1], [0.7, 0.4, -0.2])], None),
        // On the grid's faces exactly (x = 2/3 is a layer of tet faces and vertices).
        Cut(
            "on faces",
            vec![([2.0 / 3.0, 0.0, 0.0], [1.0, 0.0, 0.0])],
            None,
        ),
        // Through vertices diagonally (x + y = 2 holds on grid vertices and edges).
        Cut("diagonal", vec![([1.0, 1.0, 0.0], [-1.0, -1.0, 0.0])], None),
        // Three planes, a wedge.
        Cut(
            "three",
            vec![
                ([0.2, 0.0, 0.0], [1.0, 0.1, 0.0]),
                ([0.0, 1.8, 0.0], [0.0, -1.0, 0.2]),
                ([0.0, 0.0, 0.3], [0.1, 0.1, 1.0]),
            ],
            None,
        ),
        // A crop box with faces on grid layers, and one cutting through cells.
        Cut(
            "box on faces",
            vec![],
            Some(([1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0], [5.0 / 3.0, 2.0, 1.0])),
        ),
        Cut(
            "box",
            vec![],
            Some(([0.27, 0.41, -0.5], [1.73, 1.58, 1.37])),
        ),
        Cut(
            "box and plane",
            vec![([1.0, 1.0, 1.0], [0.0, 1.0, 1.0])],
            Some(([0.1, 0.1, 0.1], [1.9, 1.9, 1.9])),
        ),
    ]
}

#[test]
fn dvr_clipped_matches_the_oracle() {
    let c = case();
    let tf = test_tf();
    for Cut(name, planes, bx) in cuts() {
        let hs = halves(&planes, bx);
        let mut seen = 0;
        for cam in CAMS {
            let json = scene_json(36, 28, cam, "f", &tf, &json_planes(&planes, bx, false));
            let scene = Scene::from_json_str(&json).unwrap();
            let out = render(&c.mesh, &scene, &RenderOptions::default()).unwrap();
            assert_eq!(out.stats.lost_rays, 0);
            let mut worst = 0.0f64;
            for r in 0..scene.height() {
                for col in 0..scene.width() {
                    let ray = scene.camera.ray(r, col);
                    let iv = clip_to(
                        &merge(&clip_all(&c.pts, &c.tets, Some(&c.s), None, &ray)),
                        &ray,
                        &hs,
                    );
                    seen += usize::from(!iv.is_empty());
                    let want = integrate(&iv, &tf, 2e-4);
                    let g = out.image.get(r, col);
                    for k in 0..4 {
                        worst = worst.max((f64::from(g[k]) - want[k]).abs());
                    }
                }
            }
            assert!(worst < 1e-5, "{name}, {cam}: max difference {worst}");
            assert!(
                seen > 50,
                "{name}, {cam}: only {seen} rays see the kept volume"
            );
        }
    }
}

#[test]
fn the_cap_shows_the_field_on_the_cut() {
    let c = case();
    let tf = test_tf();
    let mut total_caps = 0;
    for Cut(name, planes, bx) in cuts() {
        let hs = halves(&planes, bx);
        for cam in CAMS {
            let json = scene_json(36, 28, cam, "f", &tf, &json_planes(&planes, bx, true));
            let scene = Scene::from_json_str(&json).unwrap();
            let out = render(
                &c.mesh,
                &scene,
                &RenderOptions {
                    depth: true,
                    ..RenderOptions::default()
                },
            )
            .unwrap();
            let (mut worst, mut caps, mut skipped) = (0.0f64, 0, 0);
            for r in 0..scene.height() {
                for col in 0..scene.width() {
                    let ray = scene.camera.ray(r, col);
                    let all = merge(&clip_all(&c.pts, &c.tets, Some(&c.s), None, &ray));
                    let kept = clip_to(&all, &ray, &hs);
                    let t_cut = kept_entry(&ray, &hs);
                    // The cut is inside the mesh when an interval of the ray covers it.
                    let at_cut = all.iter().find(|i| i.t0 <= t_cut && t_cut < i.t1);
                    // On the mesh's boundary (the ends of the union of the intervals; tet
                    // faces inside the mesh do not count).
                    let near_boundary = all.iter().enumerate().any(|(k, i)| {
                        let starts = k == 0 || (all[k - 1].t1 - i.t0).abs() > 1e-12;
                        let ends = k + 1 == all.len() || (all[k + 1].t0 - i.t1).abs() > 1e-12;
                        (starts && (i.t0 - t_cut).abs() < 1e-9)
                            || (ends && (i.t1 - t_cut).abs() < 1e-9)
                    });
                    if t_cut > 0.0 && near_boundary {
                        skipped += 1; // the cut on the mesh's boundary: either answer is right
                        continue;
                    }
                    let g = out.image.get(r, col);
                    let want = match at_cut {
                        Some(i) if t_cut > 0.0 && !kept.is_empty() => {
                            caps += 1;
                            let s = i.s0 + (i.s1 - i.s0) * ((t_cut - i.t0) / (i.t1 - i.t0));
                            let d = out.depth.as_ref().unwrap()[(r * scene.width() + col) as usize];
                            assert!(
                                (f64::from(d) - t_cut).abs() < 1e-5 * (1.0 + t_cut),
                                "{name}: cap depth {d} vs {t_cut}"
                            );
                            cap_rgba(&tf, s)
                        }
                        _ => integrate(&kept, &tf, 2e-4),
                    };
                    for k in 0..4 {
                        worst = worst.max((f64::from(g[k]) - want[k]).abs());
                    }
                }
            }
            assert!(worst < 1e-5, "{name}, {cam}: max difference {worst}");
            // Cuts lying on the mesh boundary (the hole's wall at x = 2/3) are skipped.
            assert!(
                skipped < 36 * 28 / 4,
                "{name}, {cam}: {skipped} pixels skipped"
            );
            eprintln!("{name}: {caps} cap pixels, {skipped} skipped");
            total_caps += caps;
        }
    }
    assert!(total_caps > 2000, "only {total_caps} pixels show a cap");
}

/// MIP, average and X-ray values of the clipped ray, and iso's first hit in the kept part.
#[test]
fn modes_see_only_the_kept_region() {
    let c = case();
    let tf = test_tf();
    let (planes, bx) = (
        vec![([1.0, 0.9, 1.1], [0.7, 0.4, -0.2])],
        Some(([0.27, 0.41, -0.5], [1.73, 1.9, 1.87])),
    );
    let hs = halves(&planes, bx);
    for mode in ["mip", "average", "xray", "iso"] {
        let extra = format!(
            r#","mode":"{mode}"{}{}"#,
            if mode == "iso" {
                r#","isovalue":1.4"#
            } else {
                ""
            },
            json_planes(&planes, bx, false)
        );
        for cam in CAMS {
            let scene = Scene::from_json_str(&scene_json(30, 24, cam, "f", &tf, &extra)).unwrap();
            let out = render(&c.mesh, &scene, &RenderOptions::default()).unwrap();
            let values = out.values.as_ref().unwrap();
            let mut worst = 0.0f64;
            for r in 0..scene.height() {
                for col in 0..scene.width() {
                    let ray = scene.camera.ray(r, col);
                    let iv = clip_to(
                        &merge(&clip_all(&c.pts, &c.tets, Some(&c.s), None, &ray)),
                        &ray,
                        &hs,
                    );
                    let want = match mode {
                        "mip" => iv.iter().map(|i| i.s0.max(i.s1)).fold(f64::NAN, f64::max),
                        "average" => {
                            let l: f64 = iv.iter().map(|i| i.t1 - i.t0).sum();
                            let m: f64 =
                                iv.iter().map(|i| 0.5 * (i.s0 + i.s1) * (i.t1 - i.t0)).sum();
                            if l > 0.0 {
                                m / l
                            } else {
                                f64::NAN
                            }
                        }
                        "xray" => iv
                            .iter()
                            .map(|i| {
                                let n = 200;
                                (0..n)
                                    .map(|k| {
                                        let s =
                                            i.s0 + (i.s1 - i.s0) * ((k as f64 + 0.5) / n as f64);
                                        tf.eval(s).1 * (i.t1 - i.t0) / n as f64
                                    })
                                    .sum::<f64>()
                            })
                            .sum::<f64>(),
                        _ => iv
                            .iter()
                            .find_map(|i| {
                                let (a, b) = (i.s0 - 1.4, i.s1 - 1.4);
                                (a * b <= 0.0 && a != b)
                                    .then(|| i.t0 + (i.t1 - i.t0) * (a / (a - b)))
                            })
                            .unwrap_or(f64::NAN),
                    };
                    let got = f64::from(values[(r * scene.width() + col) as usize]);
                    if mode == "xray" && iv.is_empty() {
                        continue; // optical depth 0 or NaN where nothing is kept
                    }
                    if want.is_nan() || got.is_nan() {
                        assert!(
                            want.is_nan() && got.is_nan(),
                            "{mode} {cam} ({r},{col}): {got} vs {want}"
                        );
                        continue;
                    }
                    let tol = if mode == "xray" { 1e-4 } else { 1e-6 };
                    worst = worst.max((got - want).abs() / (1.0 + want.abs()));
                    assert!(worst < tol, "{mode}, {cam} ({r},{col}): {got} vs {want}");
                }
            }
        }
    }
}

/// A plane keeping everything changes nothing (bit for bit); one removing everything
/// leaves an empty image; adaptive sampling at τ = 0 with clipping is the full render; the
/// grid marcher is clipped too.
#[test]
fn trivial_cuts_adaptive_and_the_grid_marcher() {
    let c = case();
    let tf = test_tf();
    let cam = CAMS[0];
    let plain = Scene::from_json_str(&scene_json(40, 30, cam, "f", &tf, "")).unwrap();
    let base = render(&c.mesh, &plain, &RenderOptions::default()).unwrap();
    let all = Scene::from_json_str(&scene_json(
        40,
        30,
        cam,
        "f",
        &tf,
        &json_planes(&[([-5.0, 0.0, 0.0], [1.0, 0.0, 0.0])], None, true),
    ))
    .unwrap();
    let out = render(&c.mesh, &all, &RenderOptions::default()).unwrap();
    assert_eq!(
        out.image.pixels, base.image.pixels,
        "a plane behind the eye and the mesh keeps all"
    );
    let none = Scene::from_json_str(&scene_json(
        40,
        30,
        cam,
        "f",
        &tf,
        &json_planes(&[([5.0, 0.0, 0.0], [1.0, 0.0, 0.0])], None, false),
    ))
    .unwrap();
    let out = render(&c.mesh, &none, &RenderOptions::default()).unwrap();
    assert!(out.image.pixels.iter().all(|p| *p == [0.0; 4]));
    let planes = vec![([1.0, 0.9, 1.1], [0.7, 0.4, -0.2])];
    let mut cut = Scene::from_json_str(&scene_json(
        40,
        30,
        cam,
        "f",
        &tf,
        &json_planes(&planes, None, true),
    ))
    .unwrap();
    let full = render(&c.mesh, &cut, &RenderOptions::default()).unwrap();
    cut.sampling = tetcast::scene::Sampling::Adaptive(tetcast::scene::AdaptiveSampling {
        tolerance: 0.0,
        initial_spacing: 4,
    });
    let ad = render(&c.mesh, &cut, &RenderOptions::default()).unwrap();
    assert_eq!(ad.image.pixels, full.image.pixels);
    // The grid marcher: a plane that removes half the volume gives the same image as the
    // volume whose removed half is made transparent (the marcher's samples there dropped).
    let (vol, _) = tetcast::grid::resample_field(
        &c.mesh,
        "f",
        tetcast::mesh::Component::Magnitude,
        &tetcast::grid::ResampleOptions::new(tetcast::grid::Resolution::Longest(25)),
    )
    .unwrap();
    let g_plain = tetcast::render::render(&vol, &plain, &RenderOptions::default()).unwrap();
    let g_all = tetcast::render::render(&vol, &all, &RenderOptions::default()).unwrap();
    assert_eq!(g_plain.image.pixels, g_all.image.pixels);
    let g_none = tetcast::render::render(&vol, &none, &RenderOptions::default()).unwrap();
    assert!(g_none.image.pixels.iter().all(|p| *p == [0.0; 4]));
    let g_cut = tetcast::render::render(&vol, &cut, &RenderOptions::default()).unwrap();
    let differs = g_cut
        .image
        .pixels
        .iter()
        .zip(&g_plain.image.pixels)
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differs > 100,
        "the cut changed {differs} pixels of the grid render"
    );
}

#[test]
fn scene_errors() {
    let tf = test_tf();
    let cam = CAMS[0];
    let bad = |extra: &str| -> String {
        Scene::from_json_str(&scene_json(8, 8, cam, "f", &tf, extra))
            .unwrap_err()
            .to_string()
    };
    let seven: Vec<String> = (0..7)
        .map(|i| format!(r#"{{"origin":[{i},0,0],"normal":[1,0,0]}}"#))
        .collect();
    for (extra, frag) in [
        (
            format!(r#","clip_planes":[{}]"#, seven.join(",")),
            "at most 6",
        ),
        (
            r#","clip_planes":[{"origin":[0,0,0],"normal":[0,0,0]}]"#.to_string(),
            "clip_planes[0].normal",
        ),
        (
            r#","clip_planes":[{"origin":[0,0,0],"normal":[1,0,0],"keep":"both"}]"#.to_string(),
            "keep",
        ),
        (
            r#","clip_planes":[{"origin":[0,0],"normal":[1,0,0]}]"#.to_string(),
            "clip_planes",
        ),
        (
            r#","clip_planes":[{"origin":[1e308,1e308,0],"normal":[1e300,1,0]}]"#.to_string(),
            "clip_planes[0]",
        ),
        (
            r#","crop_box":{"min":[0,0,0],"max":[1,0,1]}"#.to_string(),
            "min[1]",
        ),
        (r#","crop_box":{"min":[0,0,0]}"#.to_string(), "max"),
        (r#","cap":true"#.to_string(), "cap"),
    ] {
        let e = bad(&extra);
        assert!(e.contains(frag), "{extra}: {e}");
        assert!(!e.contains('\n'), "{extra}: one line: {e}");
    }
}
