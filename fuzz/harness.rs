//! What every fuzz target does with its input, shared by the cargo-fuzz targets
//! (`fuzz/fuzz_targets/*.rs`) and by the corpus replay test (`tests/fuzz_replay.rs`, which
//! includes this file with `#[path]`), so that the replay runs exactly what the fuzzer ran.
//!
//! Each function must return normally for every input. It panics (which the fuzzer reports
//! as a crash, and the replay test as a failure naming the file) when the library panics or
//! when an invariant that holds for *every* input is broken:
//! - every error's `Display` is one non-empty line of printable text (no control characters:
//!   input quoted in a message must be escaped) without "panicked" (unless the input holds
//!   the word, which a message may quote);
//! - a reader's error names the file (the path given to the parser);
//! - an accepted mesh with no inconsistently oriented interior faces passes `sanity_check`;
//! - every traced segment has finite `t0 <= t1` (`t0 >= 0`), finite scalars and a valid cell.
//!
//! With `TETCAST_FUZZ_STRICT=1` in the environment, `mesh_build` also asserts properties that
//! are expected but not guaranteed on arbitrary (degenerate, folded) meshes: no lost rays,
//! bit-exact contiguity of the segments of a pass, interpolated scalars within the range of
//! the tet's vertex values. Strict runs are for finding out, not for CI.

#![allow(dead_code)]

use std::path::Path;
use std::sync::OnceLock;

use glam::DVec3;
use tetcast::integrate::Recorder;
use tetcast::io::RawMesh;
use tetcast::traverse::{Ray, Scalars, TraceScratch, TraceStats, Tracer};
use tetcast::{Error, Mesh};

/// The path given to the parsers (only used in messages).
pub const VTU_PATH: &str = "fuzz-input.vtu";
pub const VTK_PATH: &str = "fuzz-input.vtk";
pub const NODE_PATH: &str = "fuzz-input.node";
pub const ELE_PATH: &str = "fuzz-input.ele";
pub const MSH_PATH: &str = "fuzz-input.msh";

fn strict() -> bool {
    static S: OnceLock<bool> = OnceLock::new();
    *S.get_or_init(|| std::env::var_os("TETCAST_FUZZ_STRICT").is_some_and(|v| v != "0"))
}

/// Asserts the shape of an error message: one non-empty line of printable text, no
/// "panicked" (unless `input` holds that word, which the message may quote).
pub fn check_message(e: &Error, input: &[u8]) -> String {
    let m = e.to_string();
    assert!(!m.trim().is_empty(), "empty error message: {e:?}");
    assert!(
        !m.chars().any(char::is_control),
        "error message is not one line of printable text: {m:?}"
    );
    let quoted = input
        .windows(8)
        .any(|w| w.eq_ignore_ascii_case(b"panicked"));
    assert!(
        quoted || !m.to_ascii_lowercase().contains("panicked"),
        "error message mentions a panic: {m:?}"
    );
    m
}

/// Asserts that a reader's error is well formed and names one of `paths`.
fn check_parse_error(e: &Error, paths: &[&str], input: &[u8]) {
    let m = check_message(e, input);
    assert!(
        paths.iter().any(|p| m.contains(p)),
        "reader error does not name the file ({paths:?}): {m:?}"
    );
}

/// Builds a mesh from a reader's output, plainly and in Morton order (what `tetcast render`
/// does); checks the error or the accepted mesh, and that both builds agree: the same error
/// message, or the same counts.
fn build(raw: RawMesh, input: &[u8]) {
    let reordered = Mesh::from_raw_reordered(raw.clone());
    match (Mesh::from_raw(raw), reordered) {
        (Ok(mesh), Ok((re, _))) => {
            check_mesh(&mesh);
            check_mesh(&re);
            let (a, b) = (mesh.report(), re.report());
            let counts = |m: &Mesh, r: &tetcast::mesh::MeshReport| {
                (
                    m.num_tets(),
                    m.points().len(),
                    m.adjacency().boundary.len(),
                    m.is_convex(),
                    r.inverted_fixed,
                    r.zero_volume,
                    r.unused_points,
                )
            };
            assert_eq!(
                counts(&mesh, a),
                counts(&re, b),
                "from_raw and from_raw_reordered disagree"
            );
        }
        (Err(e), Err(f)) => {
            let m = check_message(&e, input);
            assert_eq!(
                m,
                f.to_string(),
                "from_raw and from_raw_reordered give different errors"
            );
        }
        (Ok(_), Err(f)) => {
            panic!("from_raw accepted the mesh, from_raw_reordered rejected it: {f}")
        }
        (Err(e), Ok(_)) => {
            panic!("from_raw rejected the mesh ({e}), from_raw_reordered accepted it")
        }
    }
}

/// Invariants of every accepted mesh.
fn check_mesh(mesh: &Mesh) {
    let r = mesh.report();
    assert!(mesh.num_tets() > 0, "a mesh without tets was accepted");
    if r.inconsistent_faces == 0 {
        if let Err(e) = mesh.sanity_check() {
            panic!(
                "sanity check failed on a mesh without inconsistent faces: {e} \
                 ({} points, {} tets, {} zero-volume)",
                mesh.points().len(),
                mesh.num_tets(),
                r.zero_volume
            );
        }
    }
    for w in r.warnings() {
        assert!(
            !w.chars().any(char::is_control),
            "warning is not one line: {w:?}"
        );
    }
}

/// `parse_vtu`, then `Mesh::from_raw`.
pub fn vtu(data: &[u8]) {
    match tetcast::io::vtu::parse_vtu(data, Path::new(VTU_PATH)) {
        Ok(raw) => build(raw, data),
        Err(e) => check_parse_error(&e, &[VTU_PATH], data),
    }
}

/// `parse_vtk`, then `Mesh::from_raw`.
pub fn vtk(data: &[u8]) {
    match tetcast::io::vtk_legacy::parse_vtk(data, Path::new(VTK_PATH)) {
        Ok(raw) => build(raw, data),
        Err(e) => check_parse_error(&e, &[VTK_PATH], data),
    }
}

/// Splits a TetGen input into the `.node` and `.ele` parts: at the first 0x00 byte, else at
/// the first line `@@ele`, else all of it is the `.node` part and the `.ele` part is empty.
pub fn split_tetgen(data: &[u8]) -> (&[u8], &[u8]) {
    if let Some(i) = data.iter().position(|&b| b == 0) {
        return (&data[..i], &data[i + 1..]);
    }
    const MARK: &[u8] = b"\n@@ele\n";
    if let Some(i) = data.windows(MARK.len()).position(|w| w == MARK) {
        return (&data[..i + 1], &data[i + MARK.len()..]);
    }
    (data, &[])
}

/// `parse_tetgen` on the two parts of the input (see [`split_tetgen`]), then
/// `Mesh::from_raw`.
pub fn tetgen(data: &[u8]) {
    let (node, ele) = split_tetgen(data);
    match tetcast::io::tetgen::parse_tetgen(node, ele, Path::new(NODE_PATH), Path::new(ELE_PATH)) {
        Ok(raw) => build(raw, data),
        Err(e) => check_parse_error(&e, &[NODE_PATH, ELE_PATH], data),
    }
}

/// `parse_msh`, then `Mesh::from_raw`.
pub fn msh(data: &[u8]) {
    match tetcast::io::gmsh::parse_msh(data, Path::new(MSH_PATH)) {
        Ok(raw) => build(raw, data),
        Err(e) => check_parse_error(&e, &[MSH_PATH], data),
    }
}

/// `Scene::from_json_str` on UTF-8 input (other input is ignored).
pub fn scene(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match tetcast::scene::Scene::from_json_str(text) {
        Ok(s) => {
            assert!(
                s.width() >= 1 && s.height() >= 1,
                "accepted a 0-pixel image"
            );
            let c = &s.camera;
            let ray = c.ray(s.height() / 2, s.width() / 2);
            assert!(
                ray.origin.is_finite() && ray.dir.is_finite(),
                "accepted camera gives a non-finite ray: {ray:?}"
            );
        }
        Err(e) => {
            check_message(&e, data);
        }
    }
}

/// A reader of fuzz bytes that yields 0 once the input is used up.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }
    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// A small mesh described by fuzz bytes (see [`mesh_build`]).
pub struct Arrays {
    pub points: Vec<[f64; 3]>,
    pub tets: Vec<[u32; 4]>,
    pub values: Vec<f64>,
    pub cell_field: bool,
    pub f32_coords: bool,
}

/// Interprets fuzz bytes as a small mesh:
/// - byte 0: number of points, 4 + b % 13; byte 1: number of tets, 1 + b % 16;
/// - byte 2: flags: bits 0-2 scale 2^(k-3); bit 3 coordinates on a coarse 0..4 grid (many
///   exactly coplanar or collinear points) instead of i8/4; bit 4 cell field instead of point
///   field; bit 5 f32 coordinates; bit 6 "glue" mode (each tet after the first is built on a
///   boundary face of the mesh so far, with a new or existing apex: mostly valid meshes)
///   instead of free mode (4 distinct ids per tet); bit 7 invalid data allowed (raw ids, which
///   may repeat or be out of range; NaN/Inf from the value bytes 0x80 / 0x7f);
/// - then 3 bytes per point, 4 bytes per tet (free mode) or 2 (glue mode), 1 byte per value.
///
/// The remaining bytes describe rays (see [`rays`]).
fn arrays(r: &mut Bytes) -> Arrays {
    let np = 4 + r.u8() as usize % 13;
    let nt = 1 + r.u8() as usize % 16;
    let flags = r.u8();
    let scale = 2f64.powi(i32::from(flags & 7) - 3);
    let coarse = flags & 8 != 0;
    let cell_field = flags & 16 != 0;
    let f32_coords = flags & 32 != 0;
    let glue = flags & 64 != 0;
    let invalid = flags & 128 != 0;
    let coord = |b: u8| {
        if coarse {
            f64::from(b % 5) * scale
        } else {
            f64::from(b as i8) / 4.0 * scale
        }
    };
    let mut points: Vec<[f64; 3]> = Vec::with_capacity(np);
    let mut tets: Vec<[u32; 4]> = Vec::with_capacity(nt);
    if glue {
        // The first tet uses points 0..4; later tets a boundary face and an apex.
        for _ in 0..4 {
            points.push([coord(r.u8()), coord(r.u8()), coord(r.u8())]);
        }
        tets.push([0, 1, 2, 3]);
        let mut faces: Vec<([u32; 3], u32)> = Vec::new();
        let key = |mut f: [u32; 3]| {
            f.sort_unstable();
            f
        };
        let add_faces = |faces: &mut Vec<([u32; 3], u32)>, t: [u32; 4]| {
            for skip in 0..4 {
                let mut f = [0u32; 3];
                let mut k = 0;
                for (i, &v) in t.iter().enumerate() {
                    if i != skip {
                        f[k] = v;
                        k += 1;
                    }
                }
                let f = key(f);
                match faces.iter_mut().find(|(g, _)| *g == f) {
                    Some(e) => e.1 += 1,
                    None => faces.push((f, 1)),
                }
            }
        };
        add_faces(&mut faces, [0, 1, 2, 3]);
        for _ in 1..nt {
            let open: Vec<[u32; 3]> = faces.iter().filter(|e| e.1 == 1).map(|e| e.0).collect();
            if open.is_empty() {
                break;
            }
            let f = open[r.u8() as usize % open.len()];
            let how = r.u8();
            let apex = if how & 1 == 0 && points.len() < np {
                // A new point: reflected through the face (from the tet that owns it) or
                // from the bytes.
                let p = if how & 2 == 0 {
                    let c = f.map(|v| DVec3::from_array(points[v as usize]));
                    let centre = (c[0] + c[1] + c[2]) / 3.0;
                    let owner = tets.iter().find(|t| f.iter().all(|v| t.contains(v)));
                    let opp = owner
                        .and_then(|t| t.iter().find(|v| !f.contains(v)))
                        .map(|&v| DVec3::from_array(points[v as usize]))
                        .unwrap_or(centre + DVec3::ONE);
                    let k = f64::from(1 + (how >> 2) % 4) / 2.0;
                    let mut p = centre + (centre - opp) * k;
                    if how & 64 != 0 {
                        // Snap to a grid: exact degeneracies.
                        p = (p * 4.0 / scale).round() * scale / 4.0;
                    }
                    p.to_array()
                } else {
                    [coord(r.u8()), coord(r.u8()), coord(r.u8())]
                };
                points.push(p);
                (points.len() - 1) as u32
            } else {
                let others: Vec<u32> = (0..points.len() as u32)
                    .filter(|v| !f.contains(v))
                    .collect();
                if others.is_empty() {
                    break;
                }
                others[r.u8() as usize % others.len()]
            };
            let t = [f[0], f[1], f[2], apex];
            add_faces(&mut faces, t);
            tets.push(t);
        }
        while points.len() < np && invalid {
            points.push([coord(r.u8()), coord(r.u8()), coord(r.u8())]);
        }
    } else {
        for _ in 0..np {
            points.push([coord(r.u8()), coord(r.u8()), coord(r.u8())]);
        }
        for _ in 0..nt {
            let t = if invalid {
                [0; 4].map(|_| u32::from(r.u8()) % (np as u32 + 2))
            } else {
                let mut pool: Vec<u32> = (0..np as u32).collect();
                [0; 4].map(|_| pool.remove(r.u8() as usize % pool.len()))
            };
            tets.push(t);
        }
    }
    let n_values = if cell_field { tets.len() } else { points.len() };
    let values = (0..n_values)
        .map(|_| match r.u8() {
            0x80 if invalid => f64::NAN,
            0x7f if invalid => f64::INFINITY,
            b => f64::from(b as i8) / 16.0,
        })
        .collect();
    Arrays {
        points,
        tets,
        values,
        cell_field,
        f32_coords,
    }
}

/// Rays for a mesh: 4 bytes each (at most 16 rays), or a fixed set when no bytes are left.
/// Kinds (first byte % 4): an axis-aligned ray exactly through a vertex; a ray through the
/// midpoint of an edge (axis-aligned or diagonal); a ray starting inside a tet (at its
/// centroid); a ray with origin and direction from the bytes.
fn rays(r: &mut Bytes, points: &[DVec3], tets: &[[u32; 4]], lo: DVec3, hi: DVec3) -> Vec<Ray> {
    let extent = (hi - lo).max_element().max(1.0);
    let far = (2.0 * extent + 1.0).ceil() + lo.abs().max(hi.abs()).max_element().ceil();
    let axes = [
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
        DVec3::NEG_X,
        DVec3::NEG_Y,
        DVec3::NEG_Z,
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(1.0, -1.0, 1.0),
    ];
    let np = points.len();
    let mut out = Vec::new();
    if r.is_empty() {
        for (i, p) in points.iter().enumerate().take(6) {
            let d = axes[i % 6];
            out.push(Ray::new(*p - d * far, d));
        }
        let c = tets[0].map(|v| points[v as usize]);
        let centre = (c[0] + c[1] + c[2] + c[3]) / 4.0;
        out.push(Ray::new(centre, DVec3::new(0.3, -0.2, 0.9)));
        out.push(Ray::new(centre - DVec3::X * far, DVec3::X));
        return out;
    }
    while !r.is_empty() && out.len() < 16 {
        let kind = r.u8();
        let (a, b, c) = (r.u8(), r.u8(), r.u8());
        let ray = match kind % 4 {
            0 => {
                let d = axes[(a % 6) as usize];
                Ray::new(points[b as usize % np] - d * far, d)
            }
            1 => {
                let d = axes[(a % 8) as usize];
                let m = (points[b as usize % np] + points[c as usize % np]) / 2.0;
                Ray::new(m - d * far, d)
            }
            2 => {
                let t = tets[b as usize % tets.len()].map(|v| points[v as usize]);
                let centre = (t[0] + t[1] + t[2] + t[3]) / 4.0;
                let d = axes[(a % 8) as usize];
                let d = if c & 1 == 0 {
                    d
                } else {
                    d + DVec3::new(0.25, 0.5, -0.125)
                };
                Ray::new(centre, d)
            }
            _ => {
                let o = DVec3::new(
                    f64::from(a as i8) / 8.0,
                    f64::from(b as i8) / 8.0,
                    f64::from(c as i8) / 8.0,
                ) * extent;
                let (x, y, z) = (r.u8() as i8, r.u8() as i8, r.u8() as i8);
                let d = DVec3::new(f64::from(x), f64::from(y), f64::from(z));
                if d == DVec3::ZERO {
                    continue;
                }
                Ray::new(o, d)
            }
        };
        out.push(ray);
    }
    out
}

/// `Mesh::from_arrays` + `add_point_field` (or `add_cell_field`) on a small mesh described by
/// the bytes (see [`arrays`]); on success `sanity_check` and a few rays traced with
/// [`Tracer`] into a [`Recorder`].
pub fn mesh_build(data: &[u8]) {
    let mut r = Bytes(data);
    let a = arrays(&mut r);
    // The same arrays through the reader path, plain and reordered (differential check).
    let field = vec![tetcast::io::RawField {
        name: "f".into(),
        components: 1,
        values: a.values.clone(),
    }];
    let (point_fields, cell_fields) = if a.cell_field {
        (Vec::new(), field)
    } else {
        (field, Vec::new())
    };
    build(
        RawMesh {
            points: a.points.clone(),
            cells: tetcast::io::Cells::from_tets(a.tets.clone()),
            point_fields,
            cell_fields,
            ..Default::default()
        },
        data,
    );
    let built = if a.f32_coords {
        let p32: Vec<[f32; 3]> = a.points.iter().map(|p| p.map(|x| x as f32)).collect();
        Mesh::from_arrays(&p32, &a.tets)
    } else {
        Mesh::from_arrays(&a.points, &a.tets)
    };
    let mut mesh = match built {
        Ok(m) => m,
        Err(e) => {
            check_message(&e, data);
            return;
        }
    };
    let added = if a.cell_field {
        mesh.add_cell_field("f", 1, &a.values)
    } else {
        mesh.add_point_field("f", 1, &a.values)
    };
    if let Err(e) = added {
        check_message(&e, data);
        return;
    }
    check_mesh(&mesh);
    let field = match mesh.field("f") {
        Ok(f) => f.values.clone(),
        Err(e) => panic!("the field just added is missing: {e}"),
    };
    let scalars = if a.cell_field {
        Scalars::Cell(&field)
    } else {
        Scalars::Point(&field)
    };
    let (lo, hi) = mesh.bounds();
    let rays = rays(&mut r, mesh.points(), mesh.tets(), lo, hi);
    let tracer = match Tracer::new(&mesh, scalars) {
        Ok(t) => t,
        Err(e) => panic!("a field of the mesh's own length was refused: {e}"),
    };
    let mut scratch = TraceScratch::default();
    let clean = mesh.report().inconsistent_faces == 0;
    for ray in &rays {
        let mut rec = Recorder::default();
        let mut stats = TraceStats::default();
        tracer.trace(ray, &mut rec, &mut scratch, &mut stats);
        check_segments(&mesh, &field, a.cell_field, ray, &rec, &stats, clean);
    }
}

fn check_segments(
    mesh: &Mesh,
    field: &[f64],
    cell_field: bool,
    ray: &Ray,
    rec: &Recorder,
    stats: &TraceStats,
    clean: bool,
) {
    let nt = mesh.num_tets();
    // Fields may hold NaN or infinite values (stored, refused only when rendered without a
    // NaN colour): then the scalars may be NaN too, never the distances.
    let finite_field = field.iter().all(|v| v.is_finite());
    for s in &rec.segments {
        assert!(
            s.t0.is_finite() && s.t1.is_finite(),
            "non-finite segment {s:?} on {ray:?}"
        );
        assert!(
            !finite_field || (s.s0.is_finite() && s.s1.is_finite()),
            "non-finite scalar of a finite field {s:?} on {ray:?}"
        );
        assert!(
            0.0 <= s.t0 && s.t0 <= s.t1,
            "bad segment interval {s:?} on {ray:?}"
        );
        assert!((s.cell as usize) < nt, "segment cell out of range {s:?}");
    }
    let mut prev = 0;
    for &e in &rec.pass_ends {
        assert!(
            prev <= e && e <= rec.segments.len(),
            "bad pass ends {:?}",
            rec.pass_ends
        );
        prev = e;
    }
    if !strict() {
        return;
    }
    if clean {
        assert_eq!(
            stats.lost_rays, 0,
            "lost ray {ray:?} on a mesh without inconsistent faces"
        );
    }
    let mut start = 0;
    for &e in &rec.pass_ends {
        for w in rec.segments[start..e].windows(2) {
            assert!(
                w[1].t0 == w[0].t1,
                "segments of one pass are not contiguous: {:?} then {:?} on {ray:?}",
                w[0],
                w[1]
            );
        }
        start = e;
    }
    for s in &rec.segments {
        let (lo, hi) = if cell_field {
            (field[s.cell as usize], field[s.cell as usize])
        } else {
            let v = mesh.tets()[s.cell as usize].map(|i| field[i as usize]);
            (
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        if !(lo.is_finite() && hi.is_finite()) {
            continue;
        }
        let tol = 1e-9 * (1.0 + lo.abs().max(hi.abs()));
        for x in [s.s0, s.s1] {
            assert!(
                x >= lo - tol && x <= hi + tol,
                "scalar {x} outside the tet's range [{lo}, {hi}] in {s:?} on {ray:?}"
            );
        }
    }
}

/// The path given to the Exodus II parser.
pub const EXODUS_PATH: &str = "fuzz-input.exo";

/// `parse_exodus` at the last time step and at the first, then `Mesh::from_raw`.
pub fn exodus(data: &[u8]) {
    for time_step in [None, Some(0)] {
        let opts = tetcast::io::ReadOptions { time_step };
        match tetcast::io::exodus::parse_exodus(data, Path::new(EXODUS_PATH), &opts) {
            Ok(raw) => build(raw, data),
            Err(e) => check_parse_error(&e, &[EXODUS_PATH], data),
        }
    }
}

/// The paths given to the Medit parser (only used in messages).
pub const MEDIT_PATH: &str = "fuzz-input.mesh";
pub const SOL_PATH: &str = "fuzz-input.sol";

/// The mark that splits a `medit` input into the mesh and its solution file.
pub const SOL_MARK: &[u8] = b"@@sol@@";

/// Splits a Medit input at the first [`SOL_MARK`]: the mesh before it and the solution
/// after it; without the mark all of it is the mesh and there is no solution.
pub fn split_medit(data: &[u8]) -> (&[u8], Option<&[u8]>) {
    match data.windows(SOL_MARK.len()).position(|w| w == SOL_MARK) {
        Some(i) => (&data[..i], Some(&data[i + SOL_MARK.len()..])),
        None => (data, None),
    }
}

/// `parse_medit_with_sol` on the two parts of the input (see [`split_medit`]; each part is
/// ASCII or binary by its first 4 bytes), then `Mesh::from_raw`.
pub fn medit(data: &[u8]) {
    let (mesh, sol) = split_medit(data);
    let sol = sol.map(|bytes| tetcast::io::medit::SolInput {
        bytes,
        path: Path::new(SOL_PATH),
    });
    match tetcast::io::medit::parse_medit_with_sol(mesh, Path::new(MEDIT_PATH), sol) {
        Ok(raw) => build(raw, data),
        Err(e) => check_parse_error(&e, &[MEDIT_PATH, SOL_PATH], data),
    }
}

/// The paths given to the surface parsers (only used in messages).
pub const OBJ_PATH: &str = "fuzz-input.obj";
pub const MTL_PATH: &str = "fuzz-input.mtl";
pub const STL_PATH: &str = "fuzz-input.stl";
pub const VTP_PATH: &str = "fuzz-input.vtp";

/// The mark that splits a `surface` input into an OBJ file and the MTL file its `mtllib`
/// lines read.
pub const MTL_MARK: &[u8] = b"@@mtl@@";

/// Checks an accepted surface: the hierarchy builds, and its first hit of a few rays equals
/// the brute force's (same distance and triangle).
fn check_surface(m: tetcast::surface::TriangleMesh) {
    let s = tetcast::surface::Surface::new(m).expect("a validated surface builds");
    let Some((lo, hi)) = s.mesh().bounds() else {
        return;
    };
    let c = 0.5 * (lo + hi);
    let r = (hi - lo).length().max(1e-300);
    for d in [
        DVec3::new(1.0, 0.3, 0.2),
        DVec3::new(-0.2, 1.0, 0.4),
        DVec3::new(0.1, -0.3, -1.0),
    ] {
        if !(c.is_finite() && (c - d * r).is_finite()) {
            continue;
        }
        let ray = Ray::new(c - d * (2.0 * r), d);
        let a = s.first_hit(&ray, f64::INFINITY).map(|h| (h.t, h.triangle));
        let b = s
            .brute_force(&ray, f64::INFINITY)
            .map(|h| (h.t, h.triangle));
        assert_eq!(a, b, "BVH and brute force disagree on {ray:?}");
    }
}

/// The three surface readers on the input: `parse_obj` on the part before [`MTL_MARK`]
/// (its `mtllib` files read as the part after it), `parse_stl` and `parse_vtp` on all of it;
/// each accepted surface goes through [`check_surface`].
pub fn surface(data: &[u8]) {
    let (obj, mtl) = match data.windows(MTL_MARK.len()).position(|w| w == MTL_MARK) {
        Some(i) => (&data[..i], &data[i + MTL_MARK.len()..]),
        None => (data, &[][..]),
    };
    let loader = |_: &str| Ok((mtl.to_vec(), Path::new(MTL_PATH).to_path_buf()));
    match tetcast::io::obj::parse_obj(obj, Path::new(OBJ_PATH), &loader) {
        Ok(m) => check_surface(m),
        Err(e) => check_parse_error(&e, &[OBJ_PATH, MTL_PATH], data),
    }
    match tetcast::io::stl::parse_stl(data, Path::new(STL_PATH)) {
        Ok(m) => check_surface(m),
        Err(e) => check_parse_error(&e, &[STL_PATH], data),
    }
    match tetcast::io::vtp::parse_vtp(data, Path::new(VTP_PATH)) {
        Ok(m) => check_surface(m),
        Err(e) => check_parse_error(&e, &[VTP_PATH], data),
    }
}
