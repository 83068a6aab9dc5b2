//! The grid marcher: step rule, masking, nearest vs trilinear, empty-space skipping (same
//! image bit for bit), every mode against the tet path, gradients, rotated grids.

use crate::common;

use common::{kuhn_grid_at, lin_field};
use glam::{DMat3, DVec3};
use tetcast::grid::compare::diff_images;
use tetcast::grid::march::{MarchOptions, Marcher};
use tetcast::grid::Interpolation;
use tetcast::grid::{
    resample_field, GridGeometry, GridGradients, ResampleOptions, Resolution, Volume,
};
use tetcast::integrate::composite::GradientField;
use tetcast::integrate::Recorder;
use tetcast::mesh::generate::{jittered_grid, GridSpec};
use tetcast::mesh::Component;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::traverse::{Ray, RaySource, TraceStats};
use tetcast::Mesh;

const RO: RenderOptions = RenderOptions {
    progress: None,
    cancel: None,
    depth: false,
    refined: None,
    depth_in: None,
    skipping: tetcast::render::Skipping::On,
    walk_cache: tetcast::render::WalkCaching::Auto,
    walk_cache_limit: None,
};

/// Kuhn cubes of side 1/n over [0,1]³ (vertex coordinates `i / n`), keeping the cubes
/// `keep(i, j, k)` chooses, with the point field `lin = x + 2y + 3z`.
fn kuhn(n: usize, keep: impl Fn(usize, usize, usize) -> bool) -> Mesh {
    let at = |i: usize| i as f64 / n as f64;
    let (pts, tets) = kuhn_grid_at((n, n, n), |i, j, k| [at(i), at(j), at(k)], keep);
    let mut m = Mesh::from_arrays(&pts, &tets).unwrap();
    m.add_point_field("lin", 1, &lin_field(&pts)).unwrap();
    m
}

fn scene(extra: &str, tf: &str) -> Scene {
    Scene::from_json_str(&format!(
        r#"{{"image":{{"width":32,"height":32}},
        "camera":{{"projection":"perspective","eye":[2.2,-1.6,1.9],"target":[0.5,0.5,0.5],"up":[0,0,1],"fov_y_deg":32}},
        "field":"lin","transfer_function":{tf},"early_termination":1.0{extra}}}"#
    ))
    .unwrap()
}

/// Zero opacity below 1, between 2.5 and 3.5 and above 5.5 of `lin ∈ [0, 6]`.
const GAPPY_TF: &str = r#"{"points":[[0,0.1,0.2,0.9,0],[1,0.1,0.2,0.9,0],[1.5,0.2,0.9,0.3,0.6],
    [2.5,0.9,0.8,0.1,0],[3.5,0.9,0.8,0.1,0],[4.5,1,0.3,0.1,0.8],[5.5,0.6,0.1,0.9,0],[6,0.6,0.1,0.9,0]],"unit_distance":0.4}"#;

/// Zero opacity below 2, between 3 and 3.6 and above 4.5: wide enough for whole macrocells.
const WIDE_GAPS_TF: &str = r#"{"points":[[0,0.1,0.2,0.9,0],[2,0.1,0.2,0.9,0],[2.5,0.2,0.9,0.3,0.6],
    [3,0.9,0.8,0.1,0],[3.6,0.9,0.8,0.1,0],[4.2,1,0.3,0.1,0.8],[4.5,0.6,0.1,0.9,0],[6,0.6,0.1,0.9,0]],"unit_distance":0.4}"#;

fn lin_volume(geo: GridGeometry) -> Volume {
    let d = geo.dims();
    let mut v = Vec::new();
    for k in 0..d[2] {
        for j in 0..d[1] {
            for i in 0..d[0] {
                let p = geo.point(i, j, k);
                v.push((p.x + 2.0 * p.y + 3.0 * p.z) as f32);
            }
        }
    }
    Volume::new(geo, "lin", v, None).unwrap()
}

fn unit_grid(n: usize) -> GridGeometry {
    GridGeometry::new(
        [n; 3],
        DVec3::ZERO,
        DVec3::splat(1.0 / (n - 1) as f64),
        DMat3::IDENTITY,
    )
    .unwrap()
}

fn opts(step: f64) -> MarchOptions {
    MarchOptions {
        step,
        interpolation: Interpolation::Trilinear,
        skipping: false,
        brick: 8,
        linear: false,
    }
}

/// Steps start at the box entry (or 0 inside), have length Δ except the last (which ends at
/// the box exit), and sample at their midpoints.
#[test]
fn step_rule_box_entry_midpoints_and_short_last_step() {
    let vol = lin_volume(unit_grid(9));
    let m = Marcher::new(&vol, opts(0.07), None).unwrap();
    let ray = Ray::new(DVec3::new(-0.5, 0.3, 0.4), DVec3::new(1.0, 0.1, 0.05));
    let mut rec = Recorder::default();
    let mut st = TraceStats::default();
    m.trace_ray(&ray, &mut rec, &mut (), &mut st);
    let s = &rec.segments;
    let t_in = 0.5 / ray.dir.x;
    let t_out = 1.5 / ray.dir.x;
    assert!((s[0].t0 - t_in).abs() < 1e-12, "{} vs {t_in}", s[0].t0);
    assert!((s.last().unwrap().t1 - t_out).abs() < 1e-12);
    assert_eq!(s.len() as f64, ((t_out - t_in) / 0.07).ceil());
    for (k, g) in s.iter().enumerate() {
        if k + 1 < s.len() {
            assert!((g.t1 - g.t0 - 0.07).abs() < 1e-12);
            assert_eq!(g.t1, s[k + 1].t0, "contiguous");
        } else {
            assert!(g.t1 - g.t0 <= 0.07 + 1e-12);
        }
        let x = ray.at(0.5 * (g.t0 + g.t1));
        assert_eq!(g.s0, g.s1, "constant segments");
        assert!(
            (g.s0 - (x.x + 2.0 * x.y + 3.0 * x.z)).abs() < 1e-5,
            "midpoint sample"
        );
    }
    // An eye inside the box starts at t = 0.
    let inside = Ray::new(DVec3::new(0.5, 0.5, 0.5), DVec3::new(0.3, -0.2, 1.0));
    let mut rec = Recorder::default();
    m.trace_ray(&inside, &mut rec, &mut (), &mut st);
    assert_eq!(rec.segments[0].t0, 0.0);
    assert!((rec.segments[0].t1 - 0.07).abs() < 1e-15);
}

#[test]
fn skipping_changes_no_pixel() {
    // A resampled mesh with a notch (masked points) and a TF with zero-opacity bands.
    let mesh = kuhn(16, |i, j, _| !(i >= 8 && j >= 8));
    let (vol, _) = resample_field(
        &mesh,
        "lin",
        Component::Magnitude,
        &ResampleOptions::new(Resolution::Longest(41)),
    )
    .unwrap();
    let extras = [
        "",
        r#","interpolation":"nearest""#,
        r#","order":"back_to_front""#,
        r#","shading":{"gradient":"smooth"}"#,
        r#","mode":"mip""#,
        r#","mode":"average""#,
        r#","mode":"xray""#,
        r#","isosurfaces":[{"value":2.0,"opacity":0.5}]"#,
    ];
    for ex in extras {
        let mut sc = scene(ex, WIDE_GAPS_TF);
        sc.early_termination = 0.99;
        let on = tetcast::render::render(&vol, &sc, &RO).unwrap();
        let off = tetcast::render::render(
            &vol,
            &sc,
            &tetcast::render::RenderOptions {
                skipping: tetcast::render::Skipping::Off,
                ..RO
            },
        )
        .unwrap();
        assert!(
            on.image.pixels == off.image.pixels,
            "image differs with skipping ({ex})"
        );
        let same_values = match (&on.values, &off.values) {
            (Some(a), Some(b)) => a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
            (None, None) => true,
            _ => false,
        };
        assert!(same_values, "values differ with skipping ({ex})");
        if ex.is_empty() {
            assert!(
                on.stats.crossings < off.stats.crossings * 19 / 20,
                "skipping skipped little: {} vs {} samples",
                on.stats.crossings,
                off.stats.crossings
            );
        }
    }
}

/// Skipping with small and odd macrocells, rays along grid planes (orthographic, pixel
/// centres on cell faces), an eye inside the volume, on a field that jumps between 0 and 1
/// from point to point (so that a sample wrongly skipped next to a transparent macrocell is
/// likely opaque): bit-identical images, fewer samples.
#[test]
fn skipping_is_exact_for_any_brick_and_degenerate_rays() {
    let geo = unit_grid(17);
    let mut state = 12345u64;
    let vals: Vec<f32> = (0..geo.num_points())
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            if (state >> 33) % 10 < 7 {
                0.0
            } else {
                1.0
            }
        })
        .collect();
    let vol = Volume::new(geo, "lin", vals, None).unwrap();
    let tf = r#"{"points":[[0,1,1,1,0],[0.2,1,1,1,0],[1,0.2,0.9,0.3,0.7]],"unit_distance":0.1}"#;
    let cams = [
        r#""projection":"perspective","eye":[2.2,-1.6,1.9],"target":[0.5,0.5,0.5],"up":[0,0,1],"fov_y_deg":32"#,
        // 32 px over height 2: pixel centres at x = (c + ½)/16 − ½, y likewise — and rays
        // through cell faces along x = const planes for the side view below.
        r#""projection":"orthographic","eye":[0.5,0.5,3],"target":[0.5,0.5,0],"up":[0,1,0],"height":2.0"#,
        r#""projection":"orthographic","eye":[3,0.5,0.5],"target":[0,0.5,0.5],"up":[0,0,1],"height":1.0"#,
        r#""projection":"perspective","eye":[0.6,0.55,0.45],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":90"#,
    ];
    for cam in cams {
        let sc = Scene::from_json_str(&format!(
            r#"{{"image":{{"width":32,"height":32}},"camera":{{{cam}}},"field":"lin","transfer_function":{tf},"early_termination":1.0}}"#
        ))
        .unwrap();
        for brick in [1, 2, 3] {
            for step in [1.0 / 40.0, 1.0 / 7.0] {
                let mut o = opts(step);
                o.brick = brick;
                let off = Marcher::new(&vol, o, Some(&sc.transfer_function)).unwrap();
                o.skipping = true;
                let on = Marcher::new(&vol, o, Some(&sc.transfer_function)).unwrap();
                let a =
                    tetcast::render::render_source(&off, &Default::default(), &sc, &RO).unwrap();
                let b = tetcast::render::render_source(&on, &Default::default(), &sc, &RO).unwrap();
                assert!(
                    a.image.pixels == b.image.pixels,
                    "brick {brick}, step {step}, camera {cam}"
                );
                if brick == 1 {
                    // (Larger bricks are rarely all zero: 0.7^27 for 3³ points.)
                    assert!(b.stats.crossings < a.stats.crossings, "nothing skipped");
                }
            }
        }
    }
}

#[test]
fn nearest_and_trilinear_differ() {
    let vol = lin_volume(unit_grid(5));
    let p = DVec3::new(1.4, 2.6, 0.5);
    let tri = vol.sample_index(p, Interpolation::Trilinear);
    let near = vol.sample_index(p, Interpolation::Nearest);
    let world = |i: f64, j: f64, k: f64| (i + 2.0 * j + 3.0 * k) * 0.25;
    assert!((tri - world(1.4, 2.6, 0.5)).abs() < 1e-6);
    assert!(
        (near - world(1.0, 3.0, 1.0)).abs() < 1e-6,
        "nearest point (1, 3, 1): {near}"
    );
    let tri_sc = scene("", GAPPY_TF);
    let near_sc = scene(r#","interpolation":"nearest""#, GAPPY_TF);
    let a = tetcast::render::render(&vol, &tri_sc, &RO).unwrap();
    let b = tetcast::render::render(&vol, &near_sc, &RO).unwrap();
    let d = diff_images(&a.image, &b.image, 1e-3).unwrap();
    assert!(
        d.max_abs[4] > 0.02,
        "nearest vs trilinear max difference {}",
        d.max_abs[4]
    );
}

#[test]
fn masked_points_and_rays_through_them_stay_empty() {
    let n = 8;
    let mesh = kuhn(n, |i, j, _| !(i >= n / 2 && j >= n / 2));
    let (vol, rep) = resample_field(
        &mesh,
        "lin",
        Component::Magnitude,
        &ResampleOptions::new(Resolution::Dims([n + 1; 3])),
    )
    .unwrap();
    // Points strictly inside the notch: i, j in n/2+1..=n, every k.
    let masked = (n / 2) * (n / 2) * (n + 1);
    assert_eq!(rep.points - rep.inside, masked);
    let g = vol.geometry();
    assert!(
        !vol.is_valid(g.linear(n, n, 3)),
        "corner of the notch is outside"
    );
    assert!(
        vol.is_valid(g.linear(n / 2, n, 3)),
        "a point on the notch's face is inside"
    );
    assert!(vol.values()[g.linear(n, n, 3)].is_nan(), "masked, not zero");
    // Look straight down: rays through the notch meet only masked cells.
    let tf = r#"{"points":[[0,1,1,1,0.5],[6,1,1,1,0.5]]}"#;
    let sc = Scene::from_json_str(&format!(
        r#"{{"image":{{"width":16,"height":16}},"camera":{{"projection":"orthographic","eye":[0.5,0.5,3],
        "target":[0.5,0.5,0],"up":[0,1,0],"height":1.0}},"field":"lin","transfer_function":{tf}}}"#
    ))
    .unwrap();
    for skip in [true, false] {
        let out = tetcast::render::render(
            &vol,
            &sc,
            &tetcast::render::RenderOptions {
                skipping: if skip {
                    tetcast::render::Skipping::On
                } else {
                    tetcast::render::Skipping::Off
                },
                ..RO
            },
        )
        .unwrap();
        // Column c covers x = (c + ½)/16, row r covers y = 1 − (r + ½)/16.
        let notch = out.image.get(3, 12); // x ≈ 0.78, y ≈ 0.78
        let body = out.image.get(12, 3); // x ≈ 0.22, y ≈ 0.22
        assert_eq!(notch[3], 0.0, "alpha through the notch");
        assert!(body[3] > 0.3, "alpha through the body {}", body[3]);
    }
}

/// The single-value modes on a linear field agree with the tet path: average exactly (the
/// midpoint rule is exact for linear integrands), MIP within half a step of the largest
/// value, X-ray optical depth to 1e-4, the first isosurface hit within a step.
#[test]
fn modes_agree_with_the_tet_path() {
    let n = 6;
    let mesh = kuhn(n, |_, _, _| true);
    let (vol, _) = resample_field(
        &mesh,
        "lin",
        Component::Magnitude,
        &ResampleOptions::new(Resolution::Dims([n + 1; 3])),
    )
    .unwrap();
    let step = 2e-3;
    let grad = 14f64.sqrt();
    for (mode, tol) in [
        ("mip", step * grad),
        ("average", 1e-5),
        ("xray", 1e-4),
        ("iso", 2.0 * step),
    ] {
        let extra = if mode == "iso" {
            format!(r#","mode":"iso","isovalue":3.1,"step":{step}"#)
        } else {
            format!(r#","mode":"{mode}","step":{step}"#)
        };
        let sc = scene(&extra, GAPPY_TF);
        let tet = render(&mesh, &sc, &RO).unwrap();
        let grid = tetcast::render::render(&vol, &sc, &RO).unwrap();
        let (a, b) = (tet.values.unwrap(), grid.values.unwrap());
        let mut worst: f64 = 0.0;
        let (mut both, mut mismatch) = (0, 0);
        for (x, y) in a.iter().zip(&b) {
            if x.is_nan() != y.is_nan() {
                mismatch += 1;
            } else if !x.is_nan() {
                worst = worst.max((x - y).abs() as f64);
                both += 1;
            }
        }
        // A surface crossed within half a step of the box face is missed by the grid path
        // (constant first half step): allow 1% of the pixels to disagree on hit/miss in iso
        // mode, none in the others.
        let allowed = if mode == "iso" { a.len() / 100 } else { 0 };
        assert!(
            mismatch <= allowed,
            "{mode}: {mismatch} pixels disagree on hit/miss"
        );
        let (na, nb) = (
            a.iter().filter(|x| !x.is_nan()).count(),
            b.iter().filter(|x| !x.is_nan()).count(),
        );
        // The isosurface lin = 3.1 is seen by about 60 of the 1024 rays.
        let need = if mode == "iso" { 40 } else { 300 };
        assert!(
            both > need,
            "{mode}: {both} pixels hit ({na} tet, {nb} grid)"
        );
        assert!(
            worst <= tol,
            "{mode}: worst difference {worst:.3e} (tolerance {tol:.1e})"
        );
    }
}

#[test]
fn gradients_and_shaded_dvr() {
    let vol = lin_volume(unit_grid(7));
    let g = GridGradients::new(&vol);
    for x in [
        DVec3::new(0.1, 0.2, 0.3),
        DVec3::new(0.99, 0.01, 0.5),
        DVec3::ZERO,
    ] {
        let v = g.gradient_at(0, x);
        assert!((v - DVec3::new(1.0, 2.0, 3.0)).length() < 1e-5, "{v}");
    }
    assert!((g.max_magnitude() - 14f64.sqrt()).abs() < 1e-5);
    // Shaded DVR: the tet path's per-tet gradient is also (1, 2, 3).
    let mesh = kuhn(6, |_, _, _| true);
    let sc = scene(r#","shading":{},"step":1e-3"#, GAPPY_TF);
    let tet = render(&mesh, &sc, &RO).unwrap();
    let grid = tetcast::render::render(&vol, &sc, &RO).unwrap();
    let d = diff_images(&tet.image, &grid.image, 1e-4).unwrap();
    assert!(
        d.max_abs[4] < 1e-4,
        "shaded DVR max difference {:.3e}",
        d.max_abs[4]
    );
}

/// A grid rotated by 30° about z: world sampling reproduces a linear field, and the
/// marched length of a ray equals its chord through the rotated box.
#[test]
fn rotated_grid() {
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let dir = DMat3::from_cols(DVec3::new(c, s, 0.0), DVec3::new(-s, c, 0.0), DVec3::Z);
    let geo = GridGeometry::new(
        [5, 6, 7],
        DVec3::new(1.0, -2.0, 0.5),
        DVec3::new(0.5, 0.25, 0.2),
        dir,
    )
    .unwrap();
    let vol = lin_volume(geo);
    let x = geo.index_to_world(DVec3::new(1.3, 2.7, 4.1));
    let v = vol.sample_world(x, Interpolation::Trilinear);
    assert!((v - (x.x + 2.0 * x.y + 3.0 * x.z)).abs() < 1e-5);
    assert!(vol
        .sample_world(
            geo.index_to_world(DVec3::new(4.5, 1.0, 1.0)),
            Interpolation::Trilinear
        )
        .is_nan());
    let m = Marcher::new(&vol, opts(0.01), None).unwrap();
    let ray = Ray::new(DVec3::new(-3.0, 0.1, 1.1), DVec3::new(1.0, -0.3, 0.05));
    let mut rec = Recorder::default();
    m.trace_ray(&ray, &mut rec, &mut (), &mut TraceStats::default());
    // Chord by a slab test in the grid's own frame (local = dirᵀ(x − origin), box sizes).
    let o = dir.transpose() * (ray.origin - geo.origin());
    let d = dir.transpose() * ray.dir;
    let size = DVec3::new(2.0, 1.25, 1.2);
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        let (u, w) = (-o[a] / d[a], (size[a] - o[a]) / d[a]);
        t0 = t0.max(u.min(w));
        t1 = t1.min(u.max(w));
    }
    assert!(t1 > t0 + 0.5, "the ray crosses the box");
    let segs = &rec.segments;
    assert!((segs[0].t0 - t0).abs() < 1e-9 && (segs.last().unwrap().t1 - t1).abs() < 1e-9);
}

#[test]
fn jittered_cell_field_resamples_to_tet_values() {
    let raw = jittered_grid(&GridSpec {
        cells: [3; 3],
        origin: [0.0; 3],
        size: [1.0; 3],
        jitter: 0.2,
        shuffle: false,
        seed: 3,
    })
    .unwrap();
    let mesh = Mesh::from_raw(raw).unwrap();
    let (vol, rep) = resample_field(
        &mesh,
        "cellid_mod7",
        Component::Magnitude,
        &ResampleOptions::new(Resolution::Longest(13)),
    )
    .unwrap();
    assert_eq!(rep.inside, rep.points, "a box mesh covers its bounds");
    assert!(rep.points_per_second > 0.0 && rep.tests >= rep.points as u64);
    assert!(vol
        .values()
        .iter()
        .all(|v| v.fract() == 0.0 && (0.0..7.0).contains(v)));
}
