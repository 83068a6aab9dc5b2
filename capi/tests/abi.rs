//! The C ABI called as C calls it: NULL pointers, lying counts, too-small buffers, bad
//! scenes, wrong field lengths, per-thread messages, caught panics, and images equal bit for
//! bit to the Rust API's.

use std::ffi::{c_char, CStr, CString};
use std::ptr::{null, null_mut};

use tetcast::mesh::Association;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast_c::*;

/// The thread's last message.
fn last() -> String {
    unsafe { CStr::from_ptr(tetcast_last_error()) }
        .to_str()
        .unwrap()
        .to_string()
}

fn c(s: &str) -> CString {
    CString::new(s).unwrap()
}

/// A code and the message that came with it, which must be one non-empty line.
fn failed(rc: i32) -> (i32, String) {
    let m = last();
    assert_ne!(rc, TETCAST_OK, "expected a failure");
    assert!(!m.is_empty() && !m.contains('\n'), "bad message {m:?}");
    (rc, m)
}

fn assert_contains(m: &str, part: &str) {
    assert!(m.contains(part), "message {m:?} lacks {part:?}");
}

/// An `n`³ grid of cubes over [-1, 1]³, 6 positive tets per cube (the solver example's).
struct Grid {
    points: Vec<f64>,
    tets: Vec<u32>,
}

fn grid(n: usize) -> Grid {
    let m = n + 1;
    let id = |i: usize, j: usize, k: usize| (i + m * (j + m * k)) as u32;
    let mut points = Vec::new();
    for k in 0..m {
        for j in 0..m {
            for i in 0..m {
                for x in [i, j, k] {
                    points.push(-1.0 + 2.0 * x as f64 / n as f64);
                }
            }
        }
    }
    let perms = [
        [0, 1, 2],
        [1, 2, 0],
        [2, 0, 1],
        [0, 2, 1],
        [2, 1, 0],
        [1, 0, 2],
    ];
    let mut tets = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                for (s, p) in perms.iter().enumerate() {
                    let mut c = [i, j, k];
                    let mut v = [id(i, j, k), 0, 0, 0];
                    for a in 0..3 {
                        c[p[a]] += 1;
                        v[a + 1] = id(c[0], c[1], c[2]);
                    }
                    if s >= 3 {
                        v.swap(2, 3);
                    }
                    tets.extend(v);
                }
            }
        }
    }
    Grid { points, tets }
}

/// A smooth field on the grid's points.
fn field_of(g: &Grid, shift: f64) -> Vec<f64> {
    g.points
        .chunks(3)
        .map(|p| (1.0 - (p[0] - shift).powi(2) - p[1] * p[1] - 0.5 * p[2] * p[2]).max(0.0))
        .collect()
}

const SCENE: &str = r#"{"image":{"width":40,"height":30},
  "camera":{"projection":"perspective","eye":[3.2,-2.6,2.2],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":40},
  "field":"T","transfer_function":{"color":[[0,0,0,1],[1,1,0.5,0]],"opacity":[[0,0],[1,0.9]],"unit_distance":0.3}}"#;

/// A mesh made through the ABI (must succeed).
fn new_mesh(g: &Grid) -> *mut tetcast_mesh {
    let mut m = null_mut();
    let rc = unsafe {
        tetcast_mesh_new(
            g.points.as_ptr(),
            g.points.len() / 3,
            g.tets.as_ptr(),
            g.tets.len() / 4,
            &mut m,
        )
    };
    assert_eq!(rc, TETCAST_OK, "{}", last());
    assert!(!m.is_null());
    m
}

fn add_point(m: *mut tetcast_mesh, name: &str, v: &[f64]) -> i32 {
    unsafe { tetcast_mesh_add_point_field(m, c(name).as_ptr(), v.as_ptr(), v.len()) }
}

/// Render through the ABI into a fresh buffer.
fn c_render(m: *const tetcast_mesh, scene: &str) -> Vec<f32> {
    let (mut w, mut h) = (0, 0);
    let s = c(scene);
    assert_eq!(
        unsafe { tetcast_scene_size(s.as_ptr(), &mut w, &mut h) },
        0,
        "{}",
        last()
    );
    let mut buf = vec![f32::NAN; (w * h * 4) as usize];
    let rc = unsafe { tetcast_render(m, s.as_ptr(), buf.as_mut_ptr(), buf.len()) };
    assert_eq!(rc, TETCAST_OK, "{}", last());
    buf
}

/// Render through the Rust API: the mesh built as the ABI builds it, the field set after.
fn rust_render(g: &Grid, name: &str, values: &[f64], scene: &str) -> Vec<f32> {
    let pts = g.points.chunks(3).map(|p| [p[0], p[1], p[2]]).collect();
    let tets = g.tets.chunks(4).map(|t| [t[0], t[1], t[2], t[3]]).collect();
    let raw = tetcast::io::RawMesh::from_tets(pts, tets);
    let (mut mesh, _) = tetcast::Mesh::from_raw_reordered(raw).unwrap();
    mesh.set_input_field(name, Association::Point, 1, values)
        .unwrap();
    let out = render(
        &mesh,
        &Scene::from_json_str(scene).unwrap(),
        &RenderOptions::default(),
    )
    .unwrap();
    out.image.pixels.iter().flatten().copied().collect()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn render_equals_the_rust_api_bit_for_bit() {
    let g = grid(5);
    let m = new_mesh(&g);
    let t = field_of(&g, 0.2);
    assert_eq!(add_point(m, "T", &t), 0, "{}", last());
    let img = c_render(m, SCENE);
    assert_eq!(img.len(), 40 * 30 * 4);
    assert!(img.iter().any(|&x| x > 0.01), "the image is empty");
    assert_eq!(bits(&img), bits(&rust_render(&g, "T", &t, SCENE)));
    unsafe { tetcast_mesh_free(m) };
}

#[test]
fn set_field_renders_as_a_fresh_mesh_with_those_values() {
    let g = grid(5);
    let m = new_mesh(&g);
    assert_eq!(add_point(m, "T", &field_of(&g, 0.2)), 0);
    let _ = c_render(m, SCENE);
    for shift in [-0.3, 0.4] {
        let t2 = field_of(&g, shift);
        let rc = unsafe { tetcast_mesh_set_field(m, c("T").as_ptr(), t2.as_ptr(), t2.len()) };
        assert_eq!(rc, 0, "{}", last());
        assert_eq!(
            bits(&c_render(m, SCENE)),
            bits(&rust_render(&g, "T", &t2, SCENE))
        );
    }
    // Single precision: the same values as f32, widened exactly.
    let t3: Vec<f32> = field_of(&g, 0.1).iter().map(|&x| x as f32).collect();
    let rc = unsafe { tetcast_mesh_set_field_f32(m, c("T").as_ptr(), t3.as_ptr(), t3.len()) };
    assert_eq!(rc, 0, "{}", last());
    let t3d: Vec<f64> = t3.iter().map(|&x| x as f64).collect();
    assert_eq!(
        bits(&c_render(m, SCENE)),
        bits(&rust_render(&g, "T", &t3d, SCENE))
    );
    unsafe { tetcast_mesh_free(m) };
}

#[test]
fn per_step_renders_reuse_the_walks_and_match_fresh_meshes() {
    // A solver's loop through the ABI: set the field, render, with one camera. From the
    // third render on the library replays the walks it recorded on the second; every image
    // must still be a fresh mesh's bit for bit.
    let g = grid(5);
    let m = new_mesh(&g);
    assert_eq!(add_point(m, "T", &field_of(&g, 0.0)), 0);
    let mut images = Vec::new();
    for k in 0..5 {
        let t = field_of(&g, -0.4 + 0.2 * k as f64);
        let rc = unsafe { tetcast_mesh_set_field(m, c("T").as_ptr(), t.as_ptr(), t.len()) };
        assert_eq!(rc, 0, "{}", last());
        let img = c_render(m, SCENE);
        assert_eq!(
            bits(&img),
            bits(&rust_render(&g, "T", &t, SCENE)),
            "step {k}"
        );
        images.push(img);
    }
    assert_ne!(bits(&images[0]), bits(&images[4]));
    unsafe { tetcast_mesh_free(m) };
}

#[test]
fn points_come_back_in_the_callers_order() {
    let g = grid(3);
    let m = new_mesh(&g);
    let mut xyz = vec![f64::NAN; g.points.len() + 1];
    assert_eq!(
        unsafe { tetcast_mesh_points(m, xyz.as_mut_ptr(), xyz.len()) },
        0,
        "{}",
        last()
    );
    assert_eq!(&xyz[..g.points.len()], &g.points[..]);
    assert!(xyz[g.points.len()].is_nan(), "wrote past the points");
    let (rc, msg) = failed(unsafe { tetcast_mesh_points(m, xyz.as_mut_ptr(), 5) });
    assert_eq!(rc, TETCAST_ERR_TOO_SMALL);
    assert_eq!(
        msg,
        "the buffer holds 5 doubles; the mesh's 64 points need 192 (64 x 3)"
    );
    assert_eq!(
        failed(unsafe { tetcast_mesh_points(m, null_mut(), 192) }).0,
        TETCAST_ERR_NULL
    );
    unsafe { tetcast_mesh_free(m) };
}

#[test]
fn f32_points_give_the_same_mesh() {
    let g = grid(3);
    let p32: Vec<f32> = g.points.iter().map(|&x| x as f32).collect();
    let mut m = null_mut();
    let rc = unsafe {
        tetcast_mesh_new_f32(
            p32.as_ptr(),
            p32.len() / 3,
            g.tets.as_ptr(),
            g.tets.len() / 4,
            &mut m,
        )
    };
    assert_eq!(rc, 0, "{}", last());
    let t = field_of(&g, 0.0);
    assert_eq!(add_point(m, "T", &t), 0);
    // The grid's coordinates are multiples of 2/3: not exact in f32, so compare with the
    // Rust API on the widened f32 coordinates.
    let g64 = Grid {
        points: p32.iter().map(|&x| x as f64).collect(),
        tets: g.tets.clone(),
    };
    assert_eq!(
        bits(&c_render(m, SCENE)),
        bits(&rust_render(&g64, "T", &t, SCENE))
    );
    unsafe { tetcast_mesh_free(m) };
}

#[test]
fn read_renders_as_the_library_and_cli_do() {
    let dir = env!("CARGO_MANIFEST_DIR");
    let path = format!("{dir}/../meshes/sphere_5k.vtu");
    let scene = std::fs::read_to_string(format!("{dir}/../meshes/sphere_5k.scene.json")).unwrap();
    let mut m = null_mut();
    assert_eq!(
        unsafe { tetcast_mesh_read(c(&path).as_ptr(), &mut m) },
        0,
        "{}",
        last()
    );
    let (mut np, mut nc, mut nt) = (0, 0, 0);
    unsafe {
        assert_eq!(tetcast_mesh_num_points(m, &mut np), 0);
        assert_eq!(tetcast_mesh_num_cells(m, &mut nc), 0);
        assert_eq!(tetcast_mesh_num_tets(m, &mut nt), 0);
    }
    assert_eq!((np, nc, nt), (1179, 5109, 5109));
    let mut xyz = vec![f64::NAN; 3 * np];
    assert_eq!(
        unsafe { tetcast_mesh_points(m, xyz.as_mut_ptr(), xyz.len()) },
        0,
        "{}",
        last()
    );
    let img = c_render(m, &scene);
    let raw = tetcast::io::read_mesh(std::path::Path::new(&path)).unwrap();
    let (mesh, _) = tetcast::Mesh::from_raw_reordered(raw).unwrap();
    let out = render(
        &mesh,
        &Scene::from_json_str(&scene).unwrap(),
        &RenderOptions::default(),
    )
    .unwrap();
    let want: Vec<f32> = out.image.pixels.iter().flatten().copied().collect();
    assert_eq!(bits(&img), bits(&want));
    // The points come back in the file's order.
    let raw = tetcast::io::read_mesh(std::path::Path::new(&path)).unwrap();
    let file: Vec<f64> = raw.points.iter().flatten().copied().collect();
    assert_eq!(xyz, file);
    // The file's field replaced in the file's point order: a shifted copy of "lin".
    let lin = mesh.field("lin").unwrap();
    assert_eq!(lin.values.len(), 1179);
    unsafe { tetcast_mesh_free(m) };
}

#[test]
fn cells_of_a_file_are_split_but_fields_stay_per_cell() {
    let dir = std::env::temp_dir().join(format!("tetcast_c_hex_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("hex.vtk");
    let mut s = String::from(
        "# vtk DataFile Version 3.0\nhex\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 double\n",
    );
    for (x, y, z) in [
        (0, 0, 0),
        (1, 0, 0),
        (1, 1, 0),
        (0, 1, 0),
        (0, 0, 1),
        (1, 0, 1),
        (1, 1, 1),
        (0, 1, 1),
    ] {
        s += &format!("{x} {y} {z}\n");
    }
    s += "CELLS 1 9\n8 0 1 2 3 4 5 6 7\nCELL_TYPES 1\n12\n";
    std::fs::write(&path, s).unwrap();
    let mut m = null_mut();
    let p = c(path.to_str().unwrap());
    assert_eq!(
        unsafe { tetcast_mesh_read(p.as_ptr(), &mut m) },
        0,
        "{}",
        last()
    );
    let (mut nc, mut nt) = (0, 0);
    unsafe {
        tetcast_mesh_num_cells(m, &mut nc);
        tetcast_mesh_num_tets(m, &mut nt);
    }
    assert_eq!(nc, 1);
    assert!(nt >= 5, "{nt} tets");
    let mut xyz = [0f64; 24];
    assert_eq!(
        unsafe { tetcast_mesh_points(m, xyz.as_mut_ptr(), 24) },
        0,
        "{}",
        last()
    );
    assert_eq!(&xyz[18..], &[1.0, 1.0, 1.0, 0.0, 1.0, 1.0]);
    let v = [2.5];
    assert_eq!(
        unsafe { tetcast_mesh_add_cell_field(m, c("k").as_ptr(), v.as_ptr(), 1) },
        0,
        "{}",
        last()
    );
    let (rc, msg) =
        failed(unsafe { tetcast_mesh_add_cell_field(m, c("k").as_ptr(), v.as_ptr(), nt) });
    assert_eq!(rc, TETCAST_ERR_INVALID);
    assert_contains(
        &msg,
        &format!("{nt} values given, the mesh's 1 cells x 1 component need 1"),
    );
    unsafe { tetcast_mesh_free(m) };
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn null_pointers_are_errors() {
    let g = grid(1);
    let mut m = null_mut();
    let (np, nt) = (g.points.len() / 3, g.tets.len() / 4);
    unsafe {
        let (rc, msg) = failed(tetcast_mesh_new(null(), np, g.tets.as_ptr(), nt, &mut m));
        assert_eq!((rc, msg.as_str()), (TETCAST_ERR_NULL, "points is NULL"));
        let (rc, msg) = failed(tetcast_mesh_new(g.points.as_ptr(), np, null(), nt, &mut m));
        assert_eq!((rc, msg.as_str()), (TETCAST_ERR_NULL, "tets is NULL"));
        assert!(m.is_null());
        let (rc, msg) = failed(tetcast_mesh_new(
            g.points.as_ptr(),
            np,
            g.tets.as_ptr(),
            nt,
            null_mut(),
        ));
        assert_eq!((rc, msg.as_str()), (TETCAST_ERR_NULL, "out is NULL"));
        let (rc, _) = failed(tetcast_mesh_new_f32(
            null(),
            np,
            g.tets.as_ptr(),
            nt,
            &mut m,
        ));
        assert_eq!(rc, TETCAST_ERR_NULL);
        let (rc, msg) = failed(tetcast_mesh_read(null(), &mut m));
        assert_eq!((rc, msg.as_str()), (TETCAST_ERR_NULL, "path is NULL"));
        let p = c("x.vtu");
        assert_eq!(
            failed(tetcast_mesh_read(p.as_ptr(), null_mut())).0,
            TETCAST_ERR_NULL
        );

        let m = new_mesh(&g);
        let t = vec![0.5; np];
        let name = c("T");
        let (rc, msg) = failed(tetcast_mesh_add_point_field(
            null_mut(),
            name.as_ptr(),
            t.as_ptr(),
            np,
        ));
        assert_eq!((rc, msg.as_str()), (TETCAST_ERR_NULL, "mesh is NULL"));
        let (rc, msg) = failed(tetcast_mesh_add_point_field(m, null(), t.as_ptr(), np));
        assert_eq!((rc, msg.as_str()), (TETCAST_ERR_NULL, "field name is NULL"));
        let (rc, msg) = failed(tetcast_mesh_add_point_field(m, name.as_ptr(), null(), np));
        assert_eq!((rc, msg.as_str()), (TETCAST_ERR_NULL, "values is NULL"));
        assert_eq!(
            failed(tetcast_mesh_set_field(
                null_mut(),
                name.as_ptr(),
                t.as_ptr(),
                np
            ))
            .0,
            TETCAST_ERR_NULL
        );
        assert_eq!(
            failed(tetcast_mesh_add_cell_field_components(
                m,
                null(),
                t.as_ptr(),
                6,
                1
            ))
            .0,
            TETCAST_ERR_NULL
        );
        assert_eq!(add_point(m, "T", &t), 0);

        let s = c(SCENE);
        let mut buf = vec![0f32; 40 * 30 * 4];
        assert_eq!(
            failed(tetcast_render(
                null(),
                s.as_ptr(),
                buf.as_mut_ptr(),
                buf.len()
            ))
            .0,
            TETCAST_ERR_NULL
        );
        let (rc, msg) = failed(tetcast_render(m, null(), buf.as_mut_ptr(), buf.len()));
        assert_eq!((rc, msg.as_str()), (TETCAST_ERR_NULL, "scene_json is NULL"));
        let (rc, msg) = failed(tetcast_render(m, s.as_ptr(), null_mut(), buf.len()));
        assert_eq!((rc, msg.as_str()), (TETCAST_ERR_NULL, "rgba is NULL"));
        let mut w = 0;
        assert_eq!(
            failed(tetcast_scene_size(s.as_ptr(), &mut w, null_mut())).0,
            TETCAST_ERR_NULL
        );
        assert_eq!(
            failed(tetcast_scene_size(null(), &mut w, &mut w.clone())).0,
            TETCAST_ERR_NULL
        );
        let mut n = 0;
        assert_eq!(
            failed(tetcast_mesh_num_points(null(), &mut n)).0,
            TETCAST_ERR_NULL
        );
        assert_eq!(
            failed(tetcast_mesh_num_tets(m, null_mut())).0,
            TETCAST_ERR_NULL
        );
        assert_eq!(
            failed(tetcast_write_png(null(), buf.as_ptr(), 40, 30, null())).0,
            TETCAST_ERR_NULL
        );
        let out = c("/nonexistent-dir-tetcast/x.png");
        assert_eq!(
            failed(tetcast_write_png(out.as_ptr(), null(), 40, 30, null())).0,
            TETCAST_ERR_NULL
        );
        tetcast_mesh_free(m);
        tetcast_mesh_free(null_mut());
    }
}

#[test]
fn lying_counts_fail_before_reading_or_allocating() {
    // A budget smaller than the huge image below whatever the machine (the other tests of
    // this binary need far less).
    tetcast::budget::set_max_memory(Some(1 << 30));
    let g = grid(1);
    let mut m = null_mut();
    unsafe {
        // 2^31 points claimed over an array of 8: the memory budget refuses first.
        let (rc, msg) = failed(tetcast_mesh_new(
            g.points.as_ptr(),
            1 << 31,
            g.tets.as_ptr(),
            6,
            &mut m,
        ));
        assert_eq!(rc, TETCAST_ERR_TOO_LARGE);
        assert_contains(&msg, "2147483648 points");
        // n × 3 and n × 4 overflow.
        let (rc, msg) = failed(tetcast_mesh_new(
            g.points.as_ptr(),
            8,
            g.tets.as_ptr(),
            usize::MAX / 3,
            &mut m,
        ));
        assert_eq!(rc, TETCAST_ERR_TOO_LARGE);
        assert_contains(&msg, "tets: ");
        let (rc, msg) = failed(tetcast_mesh_new(
            g.points.as_ptr(),
            usize::MAX / 2,
            g.tets.as_ptr(),
            6,
            &mut m,
        ));
        assert_eq!(rc, TETCAST_ERR_INVALID);
        assert_contains(&msg, "at most 4294967294 are supported");
        // Ids out of range and no tets: the library's messages.
        let bad: Vec<u32> = g.tets.iter().map(|&i| if i == 7 { 9 } else { i }).collect();
        let (rc, msg) = failed(tetcast_mesh_new(
            g.points.as_ptr(),
            8,
            bad.as_ptr(),
            6,
            &mut m,
        ));
        assert_eq!(rc, TETCAST_ERR_INVALID);
        assert_contains(&msg, "invalid mesh");
        assert_eq!(
            failed(tetcast_mesh_new(
                g.points.as_ptr(),
                8,
                g.tets.as_ptr(),
                0,
                &mut m
            ))
            .0,
            TETCAST_ERR_INVALID
        );
        let mut nan = g.points.clone();
        nan[4] = f64::NAN;
        let (_, msg) = failed(tetcast_mesh_new(
            nan.as_ptr(),
            8,
            g.tets.as_ptr(),
            6,
            &mut m,
        ));
        assert_contains(&msg, "NaN or infinite coordinates, first point 1");
        assert!(m.is_null());
        // Misaligned arrays are refused, not read.
        let words = [0f64; 8 * 3 + 1];
        let odd = (words.as_ptr() as *const u8).add(1) as *const f64;
        let (rc, msg) = failed(tetcast_mesh_new(odd, 8, g.tets.as_ptr(), 6, &mut m));
        assert_eq!(rc, TETCAST_ERR_INVALID);
        assert_contains(&msg, "points is not aligned to 8 bytes");
        // A huge image is refused before rendering or writing.
        let mm = new_mesh(&g);
        assert_eq!(add_point(mm, "T", &[0.5; 8]), 0);
        let big = c(&SCENE
            .replace("\"width\":40", "\"width\":30000")
            .replace("\"height\":30", "\"height\":30000"));
        let mut buf = vec![0f32; 4];
        let rc = tetcast_render(mm, big.as_ptr(), buf.as_mut_ptr(), usize::MAX);
        assert!(
            rc == TETCAST_ERR_TOO_LARGE || rc == TETCAST_ERR_INVALID,
            "{rc}: {}",
            last()
        );
        let out = c("/nonexistent-dir-tetcast/x.png");
        let rc = tetcast_write_png(out.as_ptr(), buf.as_ptr(), 1 << 31, 1 << 31, null());
        assert_eq!(failed(rc).0, TETCAST_ERR_TOO_LARGE);
        let rc = tetcast_write_png(out.as_ptr(), buf.as_ptr(), 20000, 20000, null());
        assert_contains(&failed(rc).1, "an image of 20000x20000 pixels needs");
        tetcast_mesh_free(mm);
    }
}

#[test]
fn too_small_buffer_names_the_size_and_writes_nothing() {
    let g = grid(2);
    let m = new_mesh(&g);
    assert_eq!(add_point(m, "T", &field_of(&g, 0.0)), 0);
    let s = c(SCENE);
    let mut buf = vec![-7.0f32; 40 * 30 * 4];
    let rc = unsafe { tetcast_render(m, s.as_ptr(), buf.as_mut_ptr(), 40 * 30 * 4 - 1) };
    let (rc, msg) = failed(rc);
    assert_eq!(rc, TETCAST_ERR_TOO_SMALL);
    assert_eq!(
        msg,
        "the buffer holds 4799 floats; the scene's 40x30 image needs 4800 (40 x 30 x 4)"
    );
    assert!(buf.iter().all(|&x| x == -7.0));
    // A larger buffer: only the image's floats are written.
    let mut big = vec![-7.0f32; 40 * 30 * 4 + 10];
    assert_eq!(
        unsafe { tetcast_render(m, s.as_ptr(), big.as_mut_ptr(), big.len()) },
        0
    );
    assert!(big[4800..].iter().all(|&x| x == -7.0));
    assert!(big[..4800].iter().all(|&x| x != -7.0));
    unsafe { tetcast_mesh_free(m) };
}

#[test]
fn bad_scenes_and_fields_are_one_line_errors() {
    let g = grid(2);
    let m = new_mesh(&g);
    let np = g.points.len() / 3;
    let nt = g.tets.len() / 4;
    let mut buf = vec![0f32; 40 * 30 * 4];
    unsafe {
        for (json, part) in [
            ("{", "scene"),
            // Not an object (a partial scene is an object; its missing keys are the mesh's).
            ("[1,2]", "scene"),
            (
                &*SCENE.replace("\"fov_y_deg\":40", "\"fov_y_deg\":\"x\""),
                "camera",
            ),
        ] {
            let s = c(json);
            let (rc, msg) = failed(tetcast_render(m, s.as_ptr(), buf.as_mut_ptr(), buf.len()));
            assert_eq!(rc, TETCAST_ERR_INVALID, "{msg}");
            assert_contains(&msg, part);
            let (mut w, mut h) = (0, 0);
            assert_eq!(
                failed(tetcast_scene_size(s.as_ptr(), &mut w, &mut h)).0,
                TETCAST_ERR_INVALID
            );
        }
        // The scene's field does not exist yet.
        let s = c(SCENE);
        let (rc, msg) = failed(tetcast_render(m, s.as_ptr(), buf.as_mut_ptr(), buf.len()));
        assert_eq!(rc, TETCAST_ERR_INVALID);
        assert_eq!(msg, "no field named 'T'; the mesh has no fields");

        let t = field_of(&g, 0.0);
        let name = c("T");
        let (rc, msg) = failed(tetcast_mesh_add_point_field(
            m,
            name.as_ptr(),
            t.as_ptr(),
            np - 1,
        ));
        assert_eq!(rc, TETCAST_ERR_INVALID);
        assert_eq!(
            msg,
            "point field 'T': 26 values given, the mesh's 27 points x 1 component need 27"
        );
        let (_, msg) = failed(tetcast_mesh_add_point_field_components(
            m,
            name.as_ptr(),
            t.as_ptr(),
            np,
            3,
        ));
        assert_contains(
            &msg,
            "27 values given, the mesh's 27 points x 3 components need 81",
        );
        let (_, msg) = failed(tetcast_mesh_add_point_field_components(
            m,
            name.as_ptr(),
            t.as_ptr(),
            np,
            0,
        ));
        assert_contains(&msg, "components must be at least 1");
        let (_, msg) = failed(tetcast_mesh_add_point_field_components(
            m,
            name.as_ptr(),
            t.as_ptr(),
            np,
            usize::MAX,
        ));
        assert_contains(&msg, "need more than memory holds");
        let (_, msg) = failed(tetcast_mesh_add_cell_field(
            m,
            name.as_ptr(),
            t.as_ptr(),
            np,
        ));
        assert_contains(
            &msg,
            &format!("cell field 'T': 27 values given, the mesh's {nt} cells"),
        );
        let empty = c("");
        assert_eq!(
            failed(tetcast_mesh_add_point_field(
                m,
                empty.as_ptr(),
                t.as_ptr(),
                np
            ))
            .1,
            "the field name is empty"
        );
        let (rc, msg) = failed(tetcast_mesh_set_field(m, name.as_ptr(), t.as_ptr(), np));
        assert_eq!(rc, TETCAST_ERR_INVALID);
        assert_eq!(msg, "no field named 'T'; the mesh has no fields");

        assert_eq!(
            tetcast_mesh_add_point_field(m, name.as_ptr(), t.as_ptr(), np),
            0
        );
        let cells = vec![1.0; nt * 2];
        assert_eq!(
            tetcast_mesh_add_cell_field_components(m, c("v").as_ptr(), cells.as_ptr(), nt * 2, 2),
            0
        );
        let (_, msg) = failed(tetcast_mesh_set_field(
            m,
            c("v").as_ptr(),
            cells.as_ptr(),
            nt,
        ));
        assert_contains(
            &msg,
            &format!(
                "cell field 'v': {nt} values given, the mesh's {nt} cells x 2 components need {}",
                nt * 2
            ),
        );
        let (_, msg) = failed(tetcast_mesh_set_field(
            m,
            c("w").as_ptr(),
            cells.as_ptr(),
            nt,
        ));
        assert_eq!(
            msg,
            "no field named 'w'; the mesh has T (point, 1 comp.), v (cell, 2 comp.)"
        );
        // Non-finite values are stored, and rendering them names the field.
        let mut bad = t.clone();
        bad[5] = f64::INFINITY;
        assert_eq!(
            tetcast_mesh_set_field(m, name.as_ptr(), bad.as_ptr(), np),
            0,
            "{}",
            last()
        );
        let (rc, msg) = failed(tetcast_render(m, s.as_ptr(), buf.as_mut_ptr(), buf.len()));
        assert_eq!(rc, TETCAST_ERR_INVALID);
        assert_contains(
            &msg,
            "point field 'T' has 1 NaN or infinite values (first at point 5 component 0)",
        );
        // Not UTF-8.
        let latin1 = CString::new(vec![b'T', 0xe9]).unwrap();
        let (rc, msg) = failed(tetcast_mesh_set_field(m, latin1.as_ptr(), t.as_ptr(), np));
        assert_eq!(
            (rc, msg.as_str()),
            (
                TETCAST_ERR_INVALID,
                "field name is not UTF-8 (invalid byte at offset 1)"
            )
        );
        let mut out = null_mut();
        let (rc, msg) = failed(tetcast_mesh_read(latin1.as_ptr(), &mut out));
        assert_eq!(
            (rc, msg.as_str()),
            (
                TETCAST_ERR_INVALID,
                "path is not UTF-8 (invalid byte at offset 1)"
            )
        );
        tetcast_mesh_free(m);
    }
}

#[test]
fn file_errors_name_the_file() {
    let mut m = null_mut();
    let p = c("/nonexistent-dir-tetcast/mesh.vtu");
    let (rc, msg) = failed(unsafe { tetcast_mesh_read(p.as_ptr(), &mut m) });
    assert_eq!(rc, TETCAST_ERR_IO);
    assert_contains(&msg, "/nonexistent-dir-tetcast/mesh.vtu");
    let dir = std::env::temp_dir().join(format!("tetcast_c_bad_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.vtk");
    std::fs::write(&bad, "# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 1000000000000 double\n0 0 0\n").unwrap();
    let p = c(bad.to_str().unwrap());
    let (rc, msg) = failed(unsafe { tetcast_mesh_read(p.as_ptr(), &mut m) });
    assert!(
        rc == TETCAST_ERR_INVALID || rc == TETCAST_ERR_TOO_LARGE,
        "{rc}"
    );
    assert_contains(&msg, "bad.vtk");
    assert!(m.is_null());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn png_is_written_and_bad_backgrounds_refused() {
    let dir = std::env::temp_dir().join(format!("tetcast_c_png_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("f.png");
    let p = c(path.to_str().unwrap());
    let rgba = [0.5f32, 0.25, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0];
    unsafe {
        assert_eq!(
            tetcast_write_png(p.as_ptr(), rgba.as_ptr(), 2, 1, null()),
            0,
            "{}",
            last()
        );
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let bg = [0.0f32, 0.0, 1.0, 1.0];
        assert_eq!(
            tetcast_write_png(p.as_ptr(), rgba.as_ptr(), 2, 1, bg.as_ptr()),
            0
        );
        let bad = [0.0f32, 2.0, 0.0, 1.0];
        let (rc, msg) = failed(tetcast_write_png(
            p.as_ptr(),
            rgba.as_ptr(),
            2,
            1,
            bad.as_ptr(),
        ));
        assert_eq!(
            (rc, msg.as_str()),
            (TETCAST_ERR_INVALID, "background[1] = 2 is not in [0, 1]")
        );
        let (rc, _) = failed(tetcast_write_png(p.as_ptr(), rgba.as_ptr(), 0, 1, null()));
        assert_eq!(rc, TETCAST_ERR_INVALID);
        // Over a scene's background: the file of the explicit background, byte for byte
        // (a partial scene without one: the automatic scene's).
        let q = c(dir.join("g.png").to_str().unwrap());
        let d = tetcast::scene::auto::DEFAULT_BACKGROUND;
        for (scene, want) in [
            (r#"{"background":[1,0,0.5]}"#, [1.0f32, 0.0, 0.5, 1.0]),
            ("{}", [d[0] as f32, d[1] as f32, d[2] as f32, 1.0]),
        ] {
            let s = c(scene);
            assert_eq!(
                tetcast_write_png_scene(q.as_ptr(), rgba.as_ptr(), 2, 1, s.as_ptr()),
                0,
                "{}",
                last()
            );
            assert_eq!(
                tetcast_write_png(p.as_ptr(), rgba.as_ptr(), 2, 1, want.as_ptr()),
                0
            );
            assert_eq!(
                std::fs::read(dir.join("g.png")).unwrap(),
                std::fs::read(&path).unwrap(),
                "{scene}"
            );
        }
        let bad = c(r#"{"background":"mauve"}"#);
        let (rc, msg) = failed(tetcast_write_png_scene(
            q.as_ptr(),
            rgba.as_ptr(),
            2,
            1,
            bad.as_ptr(),
        ));
        assert_eq!(rc, TETCAST_ERR_INVALID, "{msg}");
        assert_eq!(
            failed(tetcast_write_png_scene(
                q.as_ptr(),
                rgba.as_ptr(),
                2,
                1,
                null()
            ))
            .0,
            TETCAST_ERR_NULL
        );
        let nowhere = c("/nonexistent-dir-tetcast/f.png");
        assert_eq!(
            failed(tetcast_write_png(
                nowhere.as_ptr(),
                rgba.as_ptr(),
                2,
                1,
                null()
            ))
            .0,
            TETCAST_ERR_IO
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn last_error_is_per_thread_and_cleared_by_the_next_call() {
    let mut m = null_mut();
    assert_ne!(unsafe { tetcast_mesh_read(null(), &mut m) }, 0);
    assert_eq!(last(), "path is NULL");
    // Reading the message is not a call that clears it.
    assert_eq!(last(), "path is NULL");
    let other = std::thread::spawn(|| {
        let before = last();
        let mut w = 0;
        let s = c("{");
        let rc = unsafe { tetcast_scene_size(s.as_ptr(), &mut w, &mut w.clone()) };
        (before, rc, last())
    })
    .join()
    .unwrap();
    assert_eq!(other.0, "", "a new thread starts without a message");
    assert_eq!(other.1, TETCAST_ERR_INVALID);
    assert_contains(&other.2, "scene");
    assert_eq!(
        last(),
        "path is NULL",
        "another thread's failure changed this one's"
    );
    let s = c(SCENE);
    let (mut w, mut h) = (0, 0);
    assert_eq!(unsafe { tetcast_scene_size(s.as_ptr(), &mut w, &mut h) }, 0);
    assert_eq!((w, h), (40, 30));
    assert_eq!(last(), "", "a successful call clears the message");
}

#[test]
fn panics_are_caught_and_reported() {
    let rc = guard(|| panic!("boom {}", 7));
    assert_eq!(rc, TETCAST_ERR_PANIC);
    assert_eq!(
        last(),
        "internal error in tetcast (please report it): boom 7"
    );
    assert_eq!(guard(|| std::panic::panic_any(3u8)), TETCAST_ERR_PANIC);
    assert_contains(&last(), "unknown cause");
    assert_eq!(guard(|| Ok(())), TETCAST_OK);
    assert_eq!(last(), "");
}

/// Random tets over random points (ids in and out of range, repeated, NaN coordinates):
/// every call returns OK or an error code with a message, never a panic.
#[test]
fn random_inputs_never_panic() {
    let mut state = 0x9e3779b97f4a7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut ok = 0;
    for _ in 0..300 {
        let np = 4 + (next() % 12) as usize;
        let nt = (next() % 10) as usize;
        let mut pts: Vec<f64> = (0..np * 3).map(|_| (next() % 5) as f64 * 0.5).collect();
        if next() % 10 == 0 {
            pts[0] = f64::NAN;
        }
        let tets: Vec<u32> = (0..nt * 4)
            .map(|_| (next() % (np as u64 + 2)) as u32)
            .collect();
        let mut m = null_mut();
        let rc = unsafe { tetcast_mesh_new(pts.as_ptr(), np, tets.as_ptr(), nt, &mut m) };
        assert_ne!(rc, TETCAST_ERR_PANIC, "{}", last());
        if rc != 0 {
            assert!(m.is_null() && !last().is_empty());
            continue;
        }
        ok += 1;
        let f: Vec<f64> = (0..np).map(|_| (next() % 7) as f64 / 6.0).collect();
        assert_eq!(add_point(m, "T", &f), 0, "{}", last());
        let mut buf = vec![0f32; 40 * 30 * 4];
        let s = c(SCENE);
        let rc = unsafe { tetcast_render(m, s.as_ptr(), buf.as_mut_ptr(), buf.len()) };
        assert!(rc == 0 || rc == TETCAST_ERR_INVALID, "{rc}: {}", last());
        unsafe { tetcast_mesh_free(m) };
    }
    assert!(ok > 5, "only {ok} random meshes were valid");
}

/// The type a C caller sees for strings.
#[test]
fn last_error_is_never_null() {
    let p: *const c_char = tetcast_last_error();
    assert!(!p.is_null());
}

/// A mesh pointer shared by threads that only read it (what the header allows).
#[derive(Clone, Copy)]
struct Shared(*const tetcast_mesh);
unsafe impl Send for Shared {}
unsafe impl Sync for Shared {}

#[test]
fn threads_render_one_mesh_at_once() {
    let g = grid(4);
    let m = new_mesh(&g);
    assert_eq!(add_point(m, "T", &field_of(&g, 0.1)), 0);
    let want = bits(&c_render(m, SCENE));
    let shared = Shared(m);
    let images: Vec<Vec<u32>> = (0..4)
        .map(|_| {
            std::thread::spawn(move || {
                let s = shared;
                let first = bits(&c_render(s.0, SCENE));
                for _ in 0..2 {
                    assert_eq!(bits(&c_render(s.0, SCENE)), first);
                }
                first
            })
        })
        .collect::<Vec<_>>()
        .into_iter()
        .map(|h| h.join().unwrap())
        .collect();
    for img in images {
        assert_eq!(img, want);
    }
    unsafe { tetcast_mesh_free(m) };
}

/// What the progress callback of the test records: each round's number, whether it is the
/// last, and its image; `stop_at` makes it return 1 at that round.
struct Rounds {
    seen: Vec<(u32, bool, Vec<f32>)>,
    stop_at: Option<u32>,
}

unsafe extern "C" fn record_round(
    user: *mut std::ffi::c_void,
    rgba: *const f32,
    width: u32,
    height: u32,
    round: u32,
    last: i32,
) -> i32 {
    let r = unsafe { &mut *(user as *mut Rounds) };
    let px = unsafe { std::slice::from_raw_parts(rgba, (width * height * 4) as usize) };
    r.seen.push((round, last != 0, px.to_vec()));
    i32::from(r.stop_at == Some(round))
}

#[test]
fn progressive_rounds_end_with_the_final_image_and_can_stop_it() {
    let g = grid(6);
    let m = new_mesh(&g);
    assert_eq!(add_point(m, "T", &field_of(&g, 0.0)), 0);
    let full = c_render(m, SCENE);
    let adaptive = SCENE.replacen(
        "\"field\"",
        "\"sampling\":{\"mode\":\"adaptive\",\"tolerance\":0,\"initial_spacing\":8},\"field\"",
        1,
    );
    let s = c(&adaptive);
    let mut buf = vec![f32::NAN; full.len()];
    let mut r = Rounds {
        seen: Vec::new(),
        stop_at: None,
    };
    let rc = unsafe {
        tetcast_render_progressive(
            m,
            s.as_ptr(),
            buf.as_mut_ptr(),
            buf.len(),
            Some(record_round),
            &mut r as *mut Rounds as *mut std::ffi::c_void,
        )
    };
    assert_eq!(rc, TETCAST_OK, "{}", last());
    assert_eq!(bits(&buf), bits(&full), "tolerance 0 is the full render");
    assert!(r.seen.len() >= 3, "{} rounds", r.seen.len());
    let rounds: Vec<u32> = r.seen.iter().map(|x| x.0).collect();
    assert!(rounds.windows(2).all(|w| w[1] > w[0]), "{rounds:?}");
    assert!(r.seen.last().unwrap().1 && r.seen.iter().rev().skip(1).all(|x| !x.1));
    assert_eq!(bits(&r.seen.last().unwrap().2), bits(&full));
    // Stopping at round 0: cancelled, nothing written.
    let mut buf = vec![-1.0f32; full.len()];
    let mut r = Rounds {
        seen: Vec::new(),
        stop_at: Some(0),
    };
    let rc = unsafe {
        tetcast_render_progressive(
            m,
            s.as_ptr(),
            buf.as_mut_ptr(),
            buf.len(),
            Some(record_round),
            &mut r as *mut Rounds as *mut std::ffi::c_void,
        )
    };
    let (rc, msg) = failed(rc);
    assert_eq!(rc, TETCAST_ERR_CANCELLED, "{msg}");
    assert_eq!(r.seen.len(), 1);
    assert!(
        buf.iter().all(|&x| x == -1.0),
        "a cancelled render writes nothing"
    );
    // Without a callback it is tetcast_render.
    let mut buf = vec![f32::NAN; full.len()];
    let rc = unsafe {
        tetcast_render_progressive(m, s.as_ptr(), buf.as_mut_ptr(), buf.len(), None, null_mut())
    };
    assert_eq!(rc, TETCAST_OK, "{}", last());
    assert_eq!(bits(&buf), bits(&full));
    unsafe { tetcast_mesh_free(m) };
}

/// A `.vtu` of `cells` polyhedra in VTK 9.4's arrays (ASCII) where every even cell lists one
/// face of `ids` vertex ids `refs` times: the face streams expand to about
/// `cells / 2 × refs × ids` values.
fn polyhedron_bomb(cells: usize, refs: usize, ids: usize) -> String {
    let list = |n: usize, f: &dyn Fn(usize) -> String| -> String {
        (0..n).map(f).collect::<Vec<_>>().join(" ")
    };
    let arr = |ty: &str, name: &str, values: String| {
        format!("<DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">{values}</DataArray>\n")
    };
    let mut xml = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\">\n\
         <UnstructuredGrid><Piece NumberOfPoints=\"4\" NumberOfCells=\"{cells}\">\n\
         <Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\
         0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>\n<Cells>\n"
    );
    xml += &arr("Int32", "connectivity", list(cells, &|_| "0 1 2 3".into()));
    xml += &arr(
        "Int32",
        "offsets",
        list(cells, &|c| (4 * c + 4).to_string()),
    );
    xml += &arr("UInt8", "types", list(cells, &|_| "42".into()));
    xml += &arr("Int32", "face_connectivity", list(ids, &|_| "0".into()));
    xml += &arr("Int32", "face_offsets", format!("0 {ids}"));
    xml += &arr("Int32", "polyhedron_to_faces", list(refs, &|_| "0".into()));
    let po = list(cells + 1, &|k| {
        if k % 2 == 0 {
            "0".into()
        } else {
            refs.to_string()
        }
    });
    xml += &arr("Int32", "polyhedron_offsets", po);
    xml + "</Cells>\n</Piece></UnstructuredGrid>\n</VTKFile>\n"
}

#[test]
fn polyhedron_face_streams_over_the_budget_are_an_error_not_an_abort() {
    // 2000 cells × 20 k faces × 20 k ids: 8e11 stream values (about 10 TB) from 170 kB.
    let dir = std::env::temp_dir().join(format!("tetcast_c_poly_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bomb.vtu");
    std::fs::write(&path, polyhedron_bomb(4000, 20_000, 20_000)).unwrap();
    let mut m = null_mut();
    let p = c(path.to_str().unwrap());
    let (rc, msg) = failed(unsafe { tetcast_mesh_read(p.as_ptr(), &mut m) });
    assert_eq!(rc, TETCAST_ERR_TOO_LARGE, "{msg}");
    assert_contains(&msg, "bomb.vtu");
    assert_contains(&msg, "polyhedron face streams");
    assert!(m.is_null());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `tetcast_mesh_read` of `path` on another thread: its code and message, or `None` when it
/// has not returned within a minute (a hang is a failure, not a wait for ever).
fn read_with_watchdog(path: &str) -> Option<(i32, String)> {
    let p = c(path);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut m = null_mut();
        let rc = unsafe { tetcast_mesh_read(p.as_ptr(), &mut m) };
        let out = failed(rc);
        if !m.is_null() {
            unsafe { tetcast_mesh_free(m) };
        }
        let _ = tx.send(out);
    });
    rx.recv_timeout(std::time::Duration::from_secs(60)).ok()
}

#[test]
fn fifos_and_devices_are_errors_not_hangs() {
    let dir = std::env::temp_dir().join(format!("tetcast_c_fifo_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A TetGen pair whose .ele is a FIFO nobody writes: opening it would block.
    std::fs::write(
        dir.join("m.node"),
        "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n",
    )
    .unwrap();
    let ok = std::process::Command::new("mkfifo")
        .arg(dir.join("m.ele"))
        .status()
        .unwrap();
    assert!(ok.success());
    let (rc, msg) = read_with_watchdog(dir.join("m.node").to_str().unwrap())
        .expect("reading a TetGen pair whose .ele is a FIFO hung");
    assert_ne!(rc, TETCAST_OK, "{msg}");
    assert_contains(&msg, "m.ele");
    assert_contains(&msg, "not a regular file");
    // /dev/zero named as a Gmsh file: refused on its first bytes.
    std::os::unix::fs::symlink("/dev/zero", dir.join("zero.msh")).unwrap();
    let (rc, msg) = read_with_watchdog(dir.join("zero.msh").to_str().unwrap())
        .expect("reading /dev/zero as a .msh hung");
    assert_ne!(rc, 0);
    assert_contains(&msg, "does not start like a Gmsh file");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The automatic scene through the ABI: the size asked with a NULL buffer, then the text.
fn c_default_scene(m: *const tetcast_mesh, w: u32, h: u32, field: Option<&str>) -> String {
    let f = field.map(c);
    let fp = f.as_ref().map_or(null(), |f| f.as_ptr());
    let mut need = 0usize;
    unsafe {
        let (rc, msg) = failed(tetcast_default_scene(m, w, h, fp, null_mut(), 0, &mut need));
        assert_eq!(rc, TETCAST_ERR_TOO_SMALL, "{msg}");
        assert!(need > 2, "{need}");
        assert_contains(&msg, &format!("needs {need} bytes"));
        let mut buf = vec![b'#' as c_char; need];
        let mut again = 0usize;
        let rc = tetcast_default_scene(m, w, h, fp, buf.as_mut_ptr(), need, &mut again);
        assert_eq!(rc, TETCAST_OK, "{}", last());
        assert_eq!(again, need);
        CStr::from_ptr(buf.as_ptr()).to_str().unwrap().to_string()
    }
}

#[test]
fn default_scene_is_the_librarys_automatic_scene() {
    let g = grid(3);
    let m = new_mesh(&g);
    let t = field_of(&g, 0.1);
    assert_eq!(add_point(m, "T", &t), 0, "{}", last());
    let text = c_default_scene(m, 40, 30, None);
    // The Rust API's automatic scene of the same mesh, text for text.
    let pts = g.points.chunks(3).map(|p| [p[0], p[1], p[2]]).collect();
    let tets = g.tets.chunks(4).map(|t| [t[0], t[1], t[2], t[3]]).collect();
    let (mut mesh, _) =
        tetcast::Mesh::from_raw_reordered(tetcast::io::RawMesh::from_tets(pts, tets)).unwrap();
    mesh.set_input_field("T", Association::Point, 1, &t)
        .unwrap();
    let opts = tetcast::scene::auto::AutoOptions {
        size: Some((40, 30)),
        ..Default::default()
    };
    let rust = tetcast::scene::auto::default_scene_json(
        &tetcast::scene::auto::DataSummary::of_mesh(&mesh),
        &opts,
    )
    .unwrap();
    assert_eq!(text, rust);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["image"]["width"], 40);
    assert_eq!(v["image"]["height"], 30);
    assert_eq!(v["field"], "T");
    // It renders as given, bit for bit as the Rust API renders it.
    assert_eq!(
        bits(&c_render(m, &text)),
        bits(&rust_render(&g, "T", &t, &text))
    );
    // 0 x 0: 512 x 512.
    let v: serde_json::Value = serde_json::from_str(&c_default_scene(m, 0, 0, None)).unwrap();
    assert_eq!(
        (v["image"]["width"].clone(), v["image"]["height"].clone()),
        (512.into(), 512.into())
    );
    // A field by name; the mesh's second field.
    assert_eq!(add_point(m, "U", &field_of(&g, -0.3)), 0, "{}", last());
    let v: serde_json::Value = serde_json::from_str(&c_default_scene(m, 8, 8, Some("U"))).unwrap();
    assert_eq!(v["field"], "U");
    unsafe {
        let mut buf = vec![0 as c_char; 1 << 16];
        for (w, h) in [(0, 5), (5, 0), (40000, 4), (4, u32::MAX)] {
            let (rc, msg) = failed(tetcast_default_scene(
                m,
                w,
                h,
                null(),
                buf.as_mut_ptr(),
                buf.len(),
                null_mut(),
            ));
            assert_eq!(rc, TETCAST_ERR_INVALID, "{msg}");
            assert_contains(&msg, &format!("image {w}x{h}"));
        }
        let nope = c("nope");
        let (rc, msg) = failed(tetcast_default_scene(
            m,
            8,
            8,
            nope.as_ptr(),
            buf.as_mut_ptr(),
            buf.len(),
            null_mut(),
        ));
        assert_eq!(rc, TETCAST_ERR_INVALID, "{msg}");
        assert_contains(&msg, "nope");
        assert_contains(&msg, "T");
        assert_eq!(
            failed(tetcast_default_scene(
                null(),
                8,
                8,
                null(),
                buf.as_mut_ptr(),
                buf.len(),
                null_mut()
            ))
            .0,
            TETCAST_ERR_NULL
        );
        assert_eq!(
            failed(tetcast_default_scene(
                m,
                8,
                8,
                null(),
                null_mut(),
                10,
                null_mut()
            ))
            .0,
            TETCAST_ERR_NULL
        );
        // A buffer one byte short: an error, nothing written.
        let mut need = 0;
        let _ = tetcast_default_scene(m, 8, 8, null(), null_mut(), 0, &mut need);
        let mut short = vec![b'#' as c_char; need - 1];
        let (rc, _) = failed(tetcast_default_scene(
            m,
            8,
            8,
            null(),
            short.as_mut_ptr(),
            short.len(),
            null_mut(),
        ));
        assert_eq!(rc, TETCAST_ERR_TOO_SMALL);
        assert!(short.iter().all(|&b| b == b'#' as c_char));
        tetcast_mesh_free(m);
    }
}

#[test]
fn bounds_are_the_points_extent() {
    let mut g = grid(2);
    // Stretch z to [-1, 3], shift x to [0.5, 2.5]: the bounds, exactly.
    for p in g.points.chunks_mut(3) {
        p[0] += 1.5;
        p[2] = 2.0 * p[2] + 1.0;
    }
    let m = new_mesh(&g);
    let (mut lo, mut hi) = ([f64::NAN; 3], [f64::NAN; 3]);
    unsafe {
        assert_eq!(
            tetcast_mesh_bounds(m, lo.as_mut_ptr(), hi.as_mut_ptr()),
            0,
            "{}",
            last()
        );
        assert_eq!(lo, [0.5, -1.0, -1.0]);
        assert_eq!(hi, [2.5, 1.0, 3.0]);
        assert_eq!(
            failed(tetcast_mesh_bounds(m, null_mut(), hi.as_mut_ptr())).0,
            TETCAST_ERR_NULL
        );
        assert_eq!(
            failed(tetcast_mesh_bounds(m, lo.as_mut_ptr(), null_mut())).0,
            TETCAST_ERR_NULL
        );
        assert_eq!(
            failed(tetcast_mesh_bounds(
                null(),
                lo.as_mut_ptr(),
                hi.as_mut_ptr()
            ))
            .0,
            TETCAST_ERR_NULL
        );
        tetcast_mesh_free(m);
    }
}

/// `over` merged into `base` (RFC 7396, as the library's partial scenes merge).
fn merged(base: &str, over: &str) -> String {
    fn merge(a: &mut serde_json::Value, b: &serde_json::Value) {
        match (a, b) {
            (serde_json::Value::Object(a), serde_json::Value::Object(b)) => {
                for (k, v) in b {
                    if v.is_null() {
                        a.remove(k);
                    } else {
                        merge(a.entry(k.clone()).or_insert(serde_json::Value::Null), v);
                    }
                }
            }
            (a, b) => *a = b.clone(),
        }
    }
    let mut a: serde_json::Value = serde_json::from_str(base).unwrap();
    merge(&mut a, &serde_json::from_str(over).unwrap());
    a.to_string()
}

#[test]
fn partial_scenes_render_over_the_automatic_scene() {
    let g = grid(4);
    let m = new_mesh(&g);
    let t = field_of(&g, 0.2);
    assert_eq!(add_point(m, "T", &t), 0, "{}", last());
    let auto = c_default_scene(m, 512, 512, None);
    // A partial scene is the automatic scene at 512 x 512 (whatever size the partial scene
    // gives: its camera framed for a square image, as `tetcast render --scene` does) with
    // the partial scene's keys merged over it.
    let small = r#"{"image":{"width":40,"height":30}}"#;
    for over in [
        small,
        r#"{"image":{"width":40,"height":30},"transfer_function":{"range":[0.1,0.6]}}"#,
        r#"{"image":{"width":24,"height":20},"mode":"mip","background":[1,1,1]}"#,
        r#"{"image":{"width":24,"height":20},"camera":{"eye":[3,1,2]}}"#,
    ] {
        let full = merged(&auto, over);
        let img = c_render(m, over);
        assert!(img.iter().any(|&x| x > 0.01), "{over}: the image is empty");
        assert_eq!(bits(&img), bits(&rust_render(&g, "T", &t, &full)), "{over}");
    }
    // The background of a partial scene: the automatic one, else its own; alpha 1 for RGB.
    let mut bg = [f32::NAN; 4];
    unsafe {
        let s = c(small);
        assert_eq!(
            tetcast_scene_background(s.as_ptr(), bg.as_mut_ptr()),
            0,
            "{}",
            last()
        );
        let d = tetcast::scene::auto::DEFAULT_BACKGROUND;
        assert_eq!(bg, [d[0] as f32, d[1] as f32, d[2] as f32, 1.0]);
        let s = c(r#"{"background":[1,0,0.5,0.25]}"#);
        assert_eq!(
            tetcast_scene_background(s.as_ptr(), bg.as_mut_ptr()),
            0,
            "{}",
            last()
        );
        assert_eq!(bg, [1.0, 0.0, 0.5, 0.25]);
        let s = c(r#"{"background":[1,0,0.5]}"#);
        assert_eq!(
            tetcast_scene_background(s.as_ptr(), bg.as_mut_ptr()),
            0,
            "{}",
            last()
        );
        assert_eq!(bg, [1.0, 0.0, 0.5, 1.0]);
        assert_eq!(
            failed(tetcast_scene_background(s.as_ptr(), null_mut())).0,
            TETCAST_ERR_NULL
        );
        let bad = c(r#"{"background":"mauve"}"#);
        let (rc, msg) = failed(tetcast_scene_background(bad.as_ptr(), bg.as_mut_ptr()));
        assert_eq!(rc, TETCAST_ERR_INVALID, "{msg}");
        assert_contains(&msg, "background");
        // Errors of a partial scene: not an object, a field the mesh lacks, a bad key.
        let mut buf = vec![0f32; 512 * 512 * 4];
        for (json, part) in [
            ("[1,2]", "scene"),
            (r#"{"field":"nope"}"#, "nope"),
            (r#"{"field":3}"#, "field"),
            (r#"{"mode":"sideways"}"#, "mode"),
        ] {
            let s = c(json);
            let (rc, msg) = failed(tetcast_render(m, s.as_ptr(), buf.as_mut_ptr(), buf.len()));
            assert_eq!(rc, TETCAST_ERR_INVALID, "{json}: {msg}");
            assert_contains(&msg, part);
        }
        tetcast_mesh_free(m);
    }
}

#[test]
fn a_mesh_without_fields_renders_its_shape() {
    let g = grid(2);
    let m = new_mesh(&g);
    let text = c_default_scene(m, 24, 20, None);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["field"], tetcast::mesh::CONSTANT_FIELD);
    let img = c_render(m, r#"{"image":{"width":24,"height":20}}"#);
    assert!(img.iter().any(|&x| x > 0.01), "the image is empty");
    let ones = vec![1.0; g.points.len() / 3];
    assert_eq!(
        bits(&img),
        bits(&rust_render(
            &g,
            tetcast::mesh::CONSTANT_FIELD,
            &ones,
            &text
        ))
    );
    unsafe { tetcast_mesh_free(m) };
}
