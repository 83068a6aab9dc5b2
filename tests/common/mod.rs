//! Shared test helpers: mesh generators, the tests' transfer function and the brute-force
//! oracle. The submodules hold the rest: `bin` (running the real binary, scratch
//! directories), `images` (PNG and `.npy` readers, image comparison), `readers` (meshes and
//! error helpers for the reader tests) and `catalogue` (the error catalogue through the
//! binary).
//!
//! The oracle is independent of the library's traversal and integration: it clips each ray
//! against every tet with closed half-spaces (so a ray inside a shared face plane yields two
//! overlapping intervals, which are merged), evaluates the scalar by barycentric coordinates
//! from volume ratios, and integrates the emission–absorption model with a fine midpoint
//! rule, using its own evaluation of the transfer-function control points.
#![allow(dead_code)]

pub mod bin;
pub mod catalogue;
pub mod exodus;
pub mod images;
pub mod nonconforming;
pub mod readers;
pub mod vtk_nodes;

use glam::DVec3;
use tetcast::traverse::Ray;

/// The axis orders of the six Kuhn tets of a cube (the library's table).
pub const KUHN_PERMS: [[usize; 3]; 6] = tetcast::mesh::generate::KUHN_PERMUTATIONS;

/// Vertices of a structured grid of `n.0 x n.1 x n.2` cubes of size `h` starting at `origin`,
/// each cube split into 6 tets around its main diagonal (Kuhn/Freudenthal). `keep(i, j, k)`
/// chooses the cubes that exist (non-convex shapes, holes, several components).
pub fn kuhn_grid(
    n: (usize, usize, usize),
    h: f64,
    origin: DVec3,
    keep: impl Fn(usize, usize, usize) -> bool,
) -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    kuhn_grid_at(
        n,
        |i, j, k| (origin + DVec3::new(i as f64, j as f64, k as f64) * h).to_array(),
        keep,
    )
}

/// The Kuhn grid of [`kuhn_grid`] with the coordinates of grid vertex `(i, j, k)` given by
/// `point` (for grids whose coordinates must be computed one particular way, e.g. `i / n`).
/// Tets are positively oriented (by [`orient`]).
pub fn kuhn_grid_at(
    n: (usize, usize, usize),
    point: impl Fn(usize, usize, usize) -> [f64; 3],
    keep: impl Fn(usize, usize, usize) -> bool,
) -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let (nx, ny, nz) = n;
    let vid = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
    let mut pts = Vec::new();
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                pts.push(point(i, j, k));
            }
        }
    }
    let mut tets = Vec::new();
    let perms = KUHN_PERMS;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                if !keep(i, j, k) {
                    continue;
                }
                for p in perms {
                    let mut c = [0usize; 3];
                    let mut ids = [vid(i, j, k); 4];
                    for (step, &axis) in p.iter().enumerate() {
                        c[axis] = 1;
                        ids[step + 1] = vid(i + c[0], j + c[1], k + c[2]);
                    }
                    tets.push(orient(&pts, ids));
                }
            }
        }
    }
    (pts, tets)
}

/// The linear field `x + 2y + 3z` at each point.
pub fn lin_field(pts: &[[f64; 3]]) -> Vec<f64> {
    pts.iter().map(|p| p[0] + 2.0 * p[1] + 3.0 * p[2]).collect()
}

/// A smooth non-linear field in about [0.5, 6.5] on the tests' small grids:
/// `3 + 2.5 sin(3x) cos(2y + 0.5) + z`.
pub fn smooth_field(pts: &[[f64; 3]]) -> Vec<f64> {
    pts.iter()
        .map(|p| 3.0 + 2.5 * (3.0 * p[0]).sin() * (2.0 * p[1] + 0.5).cos() + p[2])
        .collect()
}

/// Positive orientation (swap two vertices if needed).
pub fn orient(pts: &[[f64; 3]], mut t: [u32; 4]) -> [u32; 4] {
    let p = |i: usize| DVec3::from_array(pts[t[i] as usize]);
    if (p(1) - p(0)).dot((p(2) - p(0)).cross(p(3) - p(0))) < 0.0 {
        t.swap(2, 3);
    }
    t
}

/// Deterministic pseudo-random numbers (SplitMix64), so tests need no extra crates.
pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Move every interior vertex of a grid by up to `amount` (fraction of the spacing `h`) in
/// each axis; boundary vertices keep their coordinates on the box faces.
pub fn jitter(pts: &mut [[f64; 3]], lo: DVec3, hi: DVec3, h: f64, amount: f64, seed: u64) {
    let mut r = Rng(seed);
    for p in pts.iter_mut() {
        for a in 0..3 {
            let on_face = (p[a] - lo[a]).abs() < 1e-12 || (p[a] - hi[a]).abs() < 1e-12;
            let d = (r.f64() * 2.0 - 1.0) * amount * h;
            if !on_face {
                p[a] += d;
            }
        }
    }
}

/// A transfer function as raw control points (s, r, g, b, a), evaluated by the oracle itself.
#[derive(Clone, Debug)]
pub struct OracleTf {
    pub points: Vec<[f64; 5]>,
    pub unit: f64,
    pub attenuation: bool,
}

impl OracleTf {
    fn kappa_at(&self, a: f64) -> f64 {
        if self.attenuation {
            a / self.unit
        } else {
            -(1.0 - a.min(1.0 - 1e-7)).ln() / self.unit
        }
    }
    /// rgb and κ at s: κ and rgb linear between control points, clamped outside.
    pub fn eval(&self, s: f64) -> ([f64; 3], f64) {
        let p = &self.points;
        let n = p.len();
        let at = |i: usize| ([p[i][1], p[i][2], p[i][3]], self.kappa_at(p[i][4]));
        if s <= p[0][0] {
            return at(0);
        }
        if s >= p[n - 1][0] {
            return at(n - 1);
        }
        for i in 0..n - 1 {
            if s >= p[i][0] && s < p[i + 1][0] {
                let w = (s - p[i][0]) / (p[i + 1][0] - p[i][0]);
                let (c0, k0) = at(i);
                let (c1, k1) = at(i + 1);
                return (
                    [0, 1, 2].map(|k| c0[k] + (c1[k] - c0[k]) * w),
                    k0 + (k1 - k0) * w,
                );
            }
        }
        at(n - 1)
    }
}

/// The tests' transfer function over s in [0, 6]: four control points from blue to red,
/// opacity 0.05 at s = 0 rising to 0.95, slab opacity per unit distance 0.5.
pub fn test_tf() -> OracleTf {
    test_tf_from(0.05)
}

/// [`test_tf`] with the opacity `a0` at its first control point (s = 0).
pub fn test_tf_from(a0: f64) -> OracleTf {
    OracleTf {
        points: vec![
            [0.0, 0.1, 0.2, 0.9, a0],
            [1.5, 0.2, 0.9, 0.3, 0.4],
            [3.0, 1.0, 0.6, 0.1, 0.7],
            [6.0, 1.0, 0.1, 0.1, 0.95],
        ],
        unit: 0.5,
        attenuation: false,
    }
}

/// One interval of the ray inside one tet, from the oracle's clipping.
#[derive(Clone, Copy, Debug)]
pub struct Interval {
    pub t0: f64,
    pub t1: f64,
    pub s0: f64,
    pub s1: f64,
    pub tet: usize,
}

fn det3(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    a.dot(b.cross(c))
}

/// Barycentric interpolation of point values at p in tet (volume ratios).
fn interp(p: DVec3, v: [DVec3; 4], s: [f64; 4]) -> f64 {
    let vol = det3(v[1] - v[0], v[2] - v[0], v[3] - v[0]);
    let mut out = 0.0;
    for i in 0..4 {
        let mut w = v;
        w[i] = p;
        let l = det3(w[1] - w[0], w[2] - w[0], w[3] - w[0]) / vol;
        out += l * s[i];
    }
    out
}

/// Clip the ray against every tet (closed half-spaces), keep positive-length parts at t >= 0,
/// sorted by t0. `cell` gives one value per tet instead of per point.
pub fn clip_all(
    points: &[[f64; 3]],
    tets: &[[u32; 4]],
    point_s: Option<&[f64]>,
    cell_s: Option<&[f64]>,
    ray: &Ray,
) -> Vec<Interval> {
    let (o, d) = (ray.origin, ray.dir);
    let mut out = Vec::new();
    for (ti, t) in tets.iter().enumerate() {
        let v = t.map(|i| DVec3::from_array(points[i as usize]));
        let vol = det3(v[1] - v[0], v[2] - v[0], v[3] - v[0]);
        if vol.abs() < 1e-300 {
            continue;
        }
        let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
        let mut empty = false;
        for i in 0..4 {
            let f: Vec<DVec3> = (0..4).filter(|&j| j != i).map(|j| v[j]).collect();
            let mut n = (f[1] - f[0]).cross(f[2] - f[0]);
            if n.dot(v[i] - f[0]) < 0.0 {
                n = -n;
            }
            // inside: n . (o + t d - f0) >= 0
            let a = n.dot(o - f[0]);
            let b = n.dot(d);
            if b == 0.0 {
                if a < 0.0 {
                    empty = true;
                }
            } else if b > 0.0 {
                lo = lo.max(-a / b);
            } else {
                hi = hi.min(-a / b);
            }
        }
        if empty || hi.is_nan() || hi <= lo {
            continue;
        }
        let (s0, s1) = match (point_s, cell_s) {
            (Some(ps), _) => {
                let s = t.map(|i| ps[i as usize]);
                (interp(ray.at(lo), v, s), interp(ray.at(hi), v, s))
            }
            (None, Some(cs)) => (cs[ti], cs[ti]),
            _ => (0.0, 0.0),
        };
        out.push(Interval {
            t0: lo,
            t1: hi,
            s0,
            s1,
            tet: ti,
        });
    }
    out.sort_by(|a, b| a.t0.total_cmp(&b.t0));
    out
}

/// Merge overlapping intervals (a ray inside a shared face plane is inside both tets).
pub fn merge(iv: &[Interval]) -> Vec<Interval> {
    let mut out: Vec<Interval> = Vec::new();
    let mut end = f64::NEG_INFINITY;
    for i in iv {
        let a = i.t0.max(end);
        if i.t1 > a {
            let l = i.t1 - i.t0;
            let s_at = |t: f64| i.s0 + (i.s1 - i.s0) * ((t - i.t0) / l);
            out.push(Interval {
                t0: a,
                t1: i.t1,
                s0: s_at(a),
                s1: i.s1,
                tet: i.tet,
            });
            end = i.t1;
        }
    }
    out
}

/// Emission–absorption by the midpoint rule with steps of at most `h`: premultiplied RGBA.
pub fn integrate(iv: &[Interval], tf: &OracleTf, h: f64) -> [f64; 4] {
    let mut c = [0.0; 3];
    let mut tr = 1.0f64;
    for i in iv {
        let l = i.t1 - i.t0;
        let n = (l / h).ceil().max(1.0) as usize;
        let dt = l / n as f64;
        for k in 0..n {
            let x = (k as f64 + 0.5) / n as f64;
            let s = i.s0 + (i.s1 - i.s0) * x;
            let (rgb, kap) = tf.eval(s);
            let a = 1.0 - (-kap * dt).exp();
            for j in 0..3 {
                c[j] += tr * rgb[j] * a;
            }
            tr *= 1.0 - a;
        }
    }
    [c[0], c[1], c[2], 1.0 - tr]
}

/// Largest per-channel difference between a rendered image and the oracle (point scalars
/// `s` on `points`/`tets`, midpoint step 2e-4) over every pixel of `scene`.
pub fn max_oracle_diff(
    image: &tetcast::image::Image,
    scene: &tetcast::scene::Scene,
    points: &[[f64; 3]],
    tets: &[[u32; 4]],
    s: &[f64],
    tf: &OracleTf,
) -> f64 {
    oracle_diff(image, scene, points, tets, s, tf, f64::INFINITY).0
}

/// [`max_oracle_diff`] and the number of pixels with a channel off by more than `tol`.
pub fn oracle_diff(
    image: &tetcast::image::Image,
    scene: &tetcast::scene::Scene,
    points: &[[f64; 3]],
    tets: &[[u32; 4]],
    s: &[f64],
    tf: &OracleTf,
    tol: f64,
) -> (f64, usize) {
    let mut worst: f64 = 0.0;
    let mut off = 0;
    for r in 0..scene.height() {
        for c in 0..scene.width() {
            let want = oracle_pixel(
                points,
                tets,
                Some(s),
                None,
                &scene.camera.ray(r, c),
                tf,
                2e-4,
            );
            let got = image.get(r, c);
            let d = (0..4)
                .map(|k| (f64::from(got[k]) - want[k]).abs())
                .fold(0.0, f64::max);
            worst = worst.max(d);
            off += usize::from(d > tol);
        }
    }
    (worst, off)
}

/// The oracle's pixel: clip, merge, integrate.
pub fn oracle_pixel(
    points: &[[f64; 3]],
    tets: &[[u32; 4]],
    point_s: Option<&[f64]>,
    cell_s: Option<&[f64]>,
    ray: &Ray,
    tf: &OracleTf,
    h: f64,
) -> [f64; 4] {
    let iv = merge(&clip_all(points, tets, point_s, cell_s, ray));
    integrate(&iv, tf, h)
}

/// A scene JSON string for tests.
pub fn scene_json(w: u32, h: u32, camera: &str, field: &str, tf: &OracleTf, extra: &str) -> String {
    let pts: Vec<String> = tf
        .points
        .iter()
        .map(|p| format!("[{},{},{},{},{}]", p[0], p[1], p[2], p[3], p[4]))
        .collect();
    format!(
        r#"{{"image":{{"width":{w},"height":{h}}},"camera":{camera},"field":"{field}",
        "transfer_function":{{"points":[{}],"unit_distance":{},"opacity_model":"{}"}},
        "early_termination":1.0{extra}}}"#,
        pts.join(","),
        tf.unit,
        if tf.attenuation {
            "attenuation"
        } else {
            "slab"
        }
    )
}

/// A "Delaunay-like" unstructured tet mesh of the box [0,1]² × [0, layers·dz]: a 2-D Delaunay
/// triangulation (spade) of the 4 corners, random boundary points and random interior points,
/// extruded into `layers` prism layers; interior layer heights are jittered per vertex, and
/// each prism is split into 3 tets with the diagonal of every side quad running from the
/// lower-id bottom vertex to the higher-id top vertex (so neighbouring prisms conform).
pub fn delaunay_prisms(
    n_interior: usize,
    layers: usize,
    dz: f64,
    seed: u64,
) -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    use spade::{DelaunayTriangulation, Point2, Triangulation};
    let mut r = Rng(seed);
    let mut pts2: Vec<[f64; 2]> = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    for k in 0..8 {
        let u = 0.05 + 0.9 * r.f64();
        pts2.push(match k % 4 {
            0 => [u, 0.0],
            1 => [1.0, u],
            2 => [u, 1.0],
            _ => [0.0, u],
        });
    }
    for _ in 0..n_interior {
        pts2.push([0.02 + 0.96 * r.f64(), 0.02 + 0.96 * r.f64()]);
    }
    let mut dt: DelaunayTriangulation<Point2<f64>> = DelaunayTriangulation::new();
    let mut handle_to_id = std::collections::HashMap::new();
    for (i, p) in pts2.iter().enumerate() {
        if let Ok(h) = dt.insert(Point2::new(p[0], p[1])) {
            handle_to_id.entry(h.index()).or_insert(i);
        }
    }
    let n2 = pts2.len();
    let mut pts = Vec::with_capacity(n2 * (layers + 1));
    for l in 0..=layers {
        for p in &pts2 {
            let jit = if l == 0 || l == layers {
                0.0
            } else {
                (r.f64() - 0.5) * 0.6 * dz
            };
            pts.push([p[0], p[1], l as f64 * dz + jit]);
        }
    }
    let mut tets = Vec::new();
    for f in dt.inner_faces() {
        let vs = f.vertices().map(|v| handle_to_id[&v.fix().index()] as u32);
        let mut t = vs;
        t.sort_unstable();
        let [a, b, c] = t;
        for l in 0..layers as u32 {
            let (lo, hi) = (l * n2 as u32, (l + 1) * n2 as u32);
            for tet in [
                [a + lo, b + lo, c + lo, c + hi],
                [a + lo, b + lo, b + hi, c + hi],
                [a + lo, a + hi, b + hi, c + hi],
            ] {
                tets.push(orient(&pts, tet));
            }
        }
    }
    (pts, tets)
}

/// A non-convex mesh with an outer and an inner boundary: the grid [0, 2]³ of 6³ Kuhn cubes
/// without its middle 2³ cubes (a hole [2/3, 4/3]³), with the smooth field as point field
/// `f`.
pub struct HoledGrid {
    pub pts: Vec<[f64; 3]>,
    pub tets: Vec<[u32; 4]>,
    pub s: Vec<f64>,
    pub mesh: tetcast::Mesh,
}

/// See [`HoledGrid`].
pub fn holed_grid() -> HoledGrid {
    let (pts, tets) = kuhn_grid((6, 6, 6), 1.0 / 3.0, DVec3::ZERO, |i, j, k| {
        !((2..4).contains(&i) && (2..4).contains(&j) && (2..4).contains(&k))
    });
    let s = smooth_field(&pts);
    let mut mesh = tetcast::Mesh::from_arrays(&pts, &tets).unwrap();
    mesh.add_point_field("f", 1, &s).unwrap();
    HoledGrid { pts, tets, s, mesh }
}
