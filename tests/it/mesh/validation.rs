//! Bad in-memory meshes and bad scenes give clear errors (never panics); degenerate and
//! inverted tets are accepted, counted and walked through.

use crate::common;

use common::*;
use glam::DVec3;
use tetcast::integrate::Recorder;
use tetcast::scene::Scene;
use tetcast::traverse::{Ray, Scalars, TraceScratch, TraceStats, Tracer};
use tetcast::Mesh;

fn tet() -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    (
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        vec![[0, 1, 2, 3]],
    )
}

#[test]
fn mesh_errors_name_count_and_first_ids() {
    let (p, _) = tet();
    let e = Mesh::from_arrays(&p, &[[0, 1, 2, 3], [0, 1, 2, 7], [0, 9, 2, 3]])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("2 tets") && e.contains("first tet 1") && e.contains("out of range"),
        "{e}"
    );
    let mut q = p.clone();
    q[2][1] = f64::NAN;
    q[3][0] = f64::INFINITY;
    let e = Mesh::from_arrays(&q, &[[0, 1, 2, 3]])
        .unwrap_err()
        .to_string();
    assert!(e.contains("2 points") && e.contains("first point 2"), "{e}");
    let e = Mesh::from_arrays(&p, &[[0, 1, 1, 3]])
        .unwrap_err()
        .to_string();
    assert!(e.contains("repeat") && e.contains("first tet 0"), "{e}");
    let e = Mesh::from_arrays::<f64>(&p, &[]).unwrap_err().to_string();
    assert!(e.contains("no tetrahedra"), "{e}");
    // Three tets on one face.
    let p5 = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [0.2, 0.2, 2.0],
    ];
    let e = Mesh::from_arrays(&p5, &[[0, 1, 2, 3], [0, 2, 1, 4], [0, 1, 2, 5]])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("1 faces are shared by three or more tets")
            && e.contains("[0, 1, 2]")
            && e.contains("tets [0, 1, 2]"),
        "{e}"
    );
}

#[test]
fn field_errors() {
    let (p, t) = tet();
    let mut m = Mesh::from_arrays(&p, &t).unwrap();
    let e = m
        .add_point_field("f", 1, &[1.0, 2.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("2 values given, expected 4"), "{e}");
    // Non-finite values are stored and reported (an error only when rendered).
    m.add_point_field("f", 1, &[1.0, f64::NAN, 2.0, f64::INFINITY])
        .unwrap();
    let nf = m.field("f").unwrap().non_finite.unwrap();
    assert_eq!((nf.count, nf.first_tuple), (2, 1));
    assert_eq!(
        m.field("f")
            .unwrap()
            .range(tetcast::mesh::Component::Magnitude),
        Some((1.0, 2.0))
    );
    m.add_point_field("f", 1, &[1.0f32, 2.0, 3.0, 4.0]).unwrap();
    assert_eq!(m.field("f").unwrap().non_finite, None);
    m.add_cell_field("c", 3, &[1.0, 2.0, 2.0]).unwrap();
    let e = m.field("nope").unwrap_err().to_string();
    assert!(
        e.contains("no field named 'nope'")
            && e.contains("f (point, 1 comp.)")
            && e.contains("c (cell, 3 comp.)"),
        "{e}"
    );
    assert_eq!(
        m.field("c")
            .unwrap()
            .scalars(tetcast::mesh::Component::Magnitude)
            .unwrap(),
        vec![3.0]
    );
    let e = m
        .field("c")
        .unwrap()
        .scalars(tetcast::mesh::Component::Index(3))
        .unwrap_err()
        .to_string();
    assert!(e.contains("3 components"), "{e}");
    // Replace values without rebuilding.
    m.replace_field_values("f", &[5.0, 6.0, 7.0, 8.0]).unwrap();
    assert_eq!(m.field("f").unwrap().values, vec![5.0, 6.0, 7.0, 8.0]);
    assert!(m.replace_field_values("f", &[1.0]).is_err());
}

#[test]
fn inverted_tets_are_reoriented_and_counted() {
    let (pts, mut tets) = kuhn_grid((3, 3, 3), 1.0 / 3.0, DVec3::ZERO, |_, _, _| true);
    for t in tets.iter_mut().step_by(3) {
        t.swap(0, 1);
    }
    let m = Mesh::from_arrays(&pts, &tets).unwrap();
    assert_eq!(m.report().inverted_fixed, tets.len().div_ceil(3));
    m.sanity_check().unwrap();
}

#[test]
fn flat_and_sliver_tets_are_kept_and_walked_through() {
    // The star of the centre vertex of a 2x2x2 Kuhn grid is the whole (convex) grid: moving
    // that vertex to 1e-12 from the face x = 1 keeps every tet positive but makes the tets
    // whose opposite face lies on x = 1 slivers of volume ~1e-13.
    let (mut pts, tets) = kuhn_grid((2, 2, 2), 0.5, DVec3::ZERO, |_, _, _| true);
    assert_eq!(pts[13], [0.5, 0.5, 0.5]);
    pts[13] = [1.0 - 1e-12, 0.6, 0.57];
    let m = Mesh::from_arrays(&pts, &tets).unwrap();
    m.sanity_check().unwrap();
    assert!(m.report().near_zero_volume >= 2, "{:?}", m.report());
    assert_eq!(m.report().inverted_fixed, 0);
    let s: Vec<f64> = pts.iter().map(|p| p[0] + p[1] * 2.0).collect();
    let tr = Tracer::new(&m, Scalars::Point(&s)).unwrap();
    let mut r = Rng(5);
    for _ in 0..500 {
        let o = DVec3::new(r.f64() * 3.0 - 1.0, -1.0, r.f64() * 3.0 - 1.0);
        let ray = Ray::new(o, DVec3::new(0.8 + 0.2 * r.f64(), r.f64(), r.f64()) - o);
        let mut rec = Recorder::default();
        let mut st = TraceStats::default();
        tr.trace(&ray, &mut rec, &mut TraceScratch::default(), &mut st);
        assert_eq!(st.lost_rays, 0);
        let total: f64 = rec.segments.iter().map(|g| g.length()).sum();
        let want: f64 = merge(&clip_all(&pts, &tets, Some(&s), None, &ray))
            .iter()
            .map(|i| i.t1 - i.t0)
            .sum();
        assert!((total - want).abs() < 1e-9);
    }
}

#[test]
fn exactly_flat_tets_in_the_topology() {
    // A double pyramid over the unit square split through the base centre: no flat tets.
    let pts = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.5, 0.5, 0.0],  // centre of the base, on the base plane
        [0.5, 0.5, 1.0],  // apex
        [0.5, 0.5, -1.0], // bottom apex
    ];
    let mut tets = vec![];
    for (a, b) in [(0u32, 1u32), (1, 2), (2, 3), (3, 0)] {
        tets.push(orient(&pts, [a, b, 4, 5]));
        tets.push(orient(&pts, [a, b, 4, 6]));
    }
    let m = Mesh::from_arrays(&pts, &tets).unwrap();
    assert_eq!(m.report().zero_volume, 0);
    m.sanity_check().unwrap();
    // Now a genuinely flat tet: four coplanar points on z = 0, with tets above and below it.
    let pts2 = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.3, 0.3, 0.0],
        [0.3, 0.3, 1.0],
        [0.3, 0.3, -1.0],
    ];
    // flat: (0,1,2,3) with 3 inside triangle 012. Above: tets (0,1,3,4),(1,2,3,4),(2,0,3,4) share
    // the faces of the flat tet's "upper" side (0,1,3),(1,2,3),(2,0,3); below: (0,1,2,5).
    let tets2 = vec![
        orient(&pts2, [0, 1, 3, 4]),
        orient(&pts2, [1, 2, 3, 4]),
        orient(&pts2, [2, 0, 3, 4]),
        [0, 1, 2, 3],
        orient(&pts2, [0, 1, 2, 5]),
    ];
    let m2 = Mesh::from_arrays(&pts2, &tets2).unwrap();
    assert_eq!(m2.report().zero_volume, 1);
    m2.sanity_check().unwrap();
    let s: Vec<f64> = pts2.iter().map(|p| p[2] + 1.0).collect();
    let tr = Tracer::new(&m2, Scalars::Point(&s)).unwrap();
    let mut r = Rng(2);
    for k in 0..300 {
        let o = DVec3::new(
            r.f64() * 0.6,
            r.f64() * 0.6,
            if k % 2 == 0 { 2.0 } else { -2.0 },
        );
        let ray = Ray::new(
            o,
            DVec3::new(0.3, 0.3, 0.0) + DVec3::new(r.f64() - 0.5, r.f64() - 0.5, 0.0) * 0.4 - o,
        );
        let mut rec = Recorder::default();
        let mut st = TraceStats::default();
        tr.trace(&ray, &mut rec, &mut TraceScratch::default(), &mut st);
        assert_eq!(st.lost_rays, 0);
        let total: f64 = rec.segments.iter().map(|g| g.length()).sum();
        let want: f64 = merge(&clip_all(&pts2, &tets2, Some(&s), None, &ray))
            .iter()
            .map(|i| i.t1 - i.t0)
            .sum();
        assert!((total - want).abs() < 1e-9, "{total} vs {want}");
    }
}

fn scene_err(json: &str) -> String {
    Scene::from_json_str(json).unwrap_err().to_string()
}

const GOOD: &str = r#"{"image":{"width":8,"height":6},"camera":{"projection":"perspective","eye":[2,1,1],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":35},"field":"f","transfer_function":{"points":[[0,0,0,1,0],[1,1,0,0,0.9]],"unit_distance":0.1},"mode":"dvr","background":[0,0,0,1]}"#;

#[test]
fn scene_errors_name_the_json_path() {
    Scene::from_json_str(GOOD).unwrap();
    let cases = [
        (
            GOOD.replace("\"mode\"", "\"colour\":1,\"mode\""),
            "unknown field `colour`",
        ),
        (GOOD.replace("\"width\":8", "\"width\":0"), "image"),
        (
            GOOD.replace("\"fov_y_deg\":35", "\"fov_y_deg\":0"),
            "camera.fov_y_deg",
        ),
        (
            GOOD.replace("\"fov_y_deg\":35", "\"fov_y_deg\":180"),
            "camera.fov_y_deg",
        ),
        (
            GOOD.replace("\"eye\":[2,1,1]", "\"eye\":[0,0,0]"),
            "eye and target coincide",
        ),
        (GOOD.replace("\"up\":[0,0,1]", "\"up\":[2,1,1]"), "parallel"),
        (
            GOOD.replace("[[0,0,0,1,0],[1,1,0,0,0.9]]", "[[1,0,0,1,0],[0,1,0,0,0.9]]"),
            "transfer_function.points[1]",
        ),
        (
            GOOD.replace("[[0,0,0,1,0],[1,1,0,0,0.9]]", "[]"),
            "at least one control point",
        ),
        (
            GOOD.replace("\"unit_distance\":0.1", "\"unit_distance\":-1"),
            "transfer_function.unit_distance",
        ),
        (GOOD.replace("\"dvr\"", "\"fancy\""), "unknown mode"),
        (
            GOOD.replace("\"perspective\"", "\"fisheye\""),
            "camera.projection",
        ),
        (GOOD.replace("[0,0,0,1]", "[0,0,2,1]"), "background[2]"),
        (
            GOOD.replace("\"width\":8", "\"width\":\"8\""),
            "image.width",
        ),
        (GOOD.replace("[2,1,1]", "[2,1]"), "camera.eye"),
        (
            GOOD.replace("\"mode\":\"dvr\"", "\"early_termination\":1.5"),
            "early_termination",
        ),
        (GOOD[..40].to_string(), "line 1"),
    ];
    for (json, want) in cases {
        let e = scene_err(&json);
        assert!(e.contains(want), "expected '{want}' in: {e}");
    }
}

#[test]
fn split_transfer_function_and_orthographic_scene() {
    let j = GOOD.replace(
        r#""points":[[0,0,0,1,0],[1,1,0,0,0.9]]"#,
        r#""color":[[0,0,0,1],[1,1,0,0]],"opacity":[[0,0],[0.5,0.2],[1,0.9]],"opacity_model":"attenuation""#,
    );
    let s = Scene::from_json_str(&j).unwrap();
    assert_eq!(s.transfer_function.knots().len(), 3);
    let o = GOOD
        .replace(
            r#""projection":"perspective""#,
            r#""projection":"orthographic""#,
        )
        .replace(r#""fov_y_deg":35"#, r#""height":2.0"#);
    let s = Scene::from_json_str(&o).unwrap();
    let r = s.camera.ray(0, 0);
    assert!((r.dir.length() - 1.0).abs() < 1e-12);
    // Top-left pixel centre: x = -7/8, y = 5/6 of the half extents.
    let off = r.origin - DVec3::new(2.0, 1.0, 1.0);
    let (hx, hy) = (1.0 * 8.0 / 6.0, 1.0);
    assert!((off.dot(s.camera.right()) - (-7.0 / 8.0) * hx).abs() < 1e-12);
    assert!((off.dot(s.camera.up()) - (5.0 / 6.0) * hy).abs() < 1e-12);
}

#[test]
fn perspective_pixel_rays_follow_the_contract() {
    let s = Scene::from_json_str(GOOD).unwrap();
    let c = &s.camera;
    let th = (35f64.to_radians() / 2.0).tan();
    for (r, col) in [(0u32, 0u32), (5, 7), (2, 3)] {
        let x = 2.0 * (col as f64 + 0.5) / 8.0 - 1.0;
        let y = 1.0 - 2.0 * (r as f64 + 0.5) / 6.0;
        let want = (c.forward() + c.right() * (x * th * 8.0 / 6.0) + c.up() * (y * th)).normalize();
        let ray = c.ray(r, col);
        assert!((ray.dir - want).length() < 1e-14);
        assert_eq!(ray.origin, DVec3::new(2.0, 1.0, 1.0));
    }
    // right = forward x up, up' = right x forward.
    let f = (DVec3::ZERO - DVec3::new(2.0, 1.0, 1.0)).normalize();
    assert!((c.right() - f.cross(DVec3::Z).normalize()).length() < 1e-14);
}

#[test]
fn convexity_is_detected_exactly() {
    for (name, convex) in [
        ("sphere_5k", true),
        ("sphere_10k", true),
        ("torus_8k", false),
        ("cavity", false),
        ("two_spheres", false),
        ("torus_tw", false),
    ] {
        let m =
            Mesh::from_raw(tetcast::io::read_mesh(format!("meshes/{name}.vtu").as_ref()).unwrap())
                .unwrap();
        assert_eq!(m.is_convex(), convex, "{name}");
    }
    // A box grid is convex (coplanar boundary faces count as convex); with a notch it is not.
    let (p, t) = kuhn_grid((3, 3, 2), 0.5, DVec3::ZERO, |_, _, _| true);
    assert!(Mesh::from_arrays(&p, &t).unwrap().is_convex());
    let (p, t) = kuhn_grid((3, 3, 2), 0.5, DVec3::ZERO, |i, j, k| {
        !(i == 2 && j == 2 && k == 1)
    });
    assert!(!Mesh::from_arrays(&p, &t).unwrap().is_convex());
}
