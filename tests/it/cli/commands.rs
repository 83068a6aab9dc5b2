//! The real binary on committed meshes: render, info, bench, generate.

use crate::common;

use common::bin::{expect_ok, run, stderr, stdout, Scratch};
use common::images::{npy_f32, npy_header, png_size};

#[test]
fn render_every_committed_mesh() {
    let d = Scratch::new("cli-render");
    let meshes = [
        "sphere_5k",
        "torus_8k",
        "cavity",
        "two_spheres",
        "torus_ftw",
        "torus_tw",
        "sphere_10k",
    ];
    for m in meshes {
        let png = d.arg(&format!("{m}.png"));
        let raw = d.arg(&format!("{m}.npy"));
        let out = run(&[
            "render",
            &format!("meshes/{m}.vtu"),
            "--scene",
            &format!("meshes/{m}.scene.json"),
            "-o",
            &png,
            "--raw",
            &raw,
            "--size",
            "48x40",
            "--stats",
            "--quiet",
        ]);
        let stdout = stdout(&out);
        assert!(out.status.success(), "{m}: {}", stderr(&out));
        assert!(stdout.contains(" 0 lost rays"), "{m}: {stdout}");
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        // IHDR width and height.
        assert_eq!(png_size(&bytes), Some((48, 40)), "{m}: not a 48x40 PNG");
        let npy = std::fs::read(&raw).unwrap();
        assert!(
            npy_header(&npy).contains("'shape': (40, 48, 4)"),
            "{}",
            npy_header(&npy)
        );
        let px = npy_f32(&npy);
        assert_eq!(px.len(), 40 * 48 * 4);
        let covered = px.chunks(4).filter(|p| p[3] > 0.01).count();
        assert!(covered > 200, "{m}: only {covered} pixels covered");
        assert!(px
            .iter()
            .all(|v| v.is_finite() && *v >= 0.0 && *v <= 1.0 + 1e-6));
    }
}

#[test]
fn tetgen_and_vtu_give_the_same_image() {
    let d = Scratch::new("cli-tetgen-vtu");
    let a = d.arg("cav_vtu.npy");
    let b = d.arg("cav_tg.npy");
    for (mesh, out) in [("meshes/cavity.vtu", &a), ("meshes/cavity.node", &b)] {
        expect_ok(&run(&[
            "render",
            mesh,
            "--scene",
            "meshes/cavity.scene.json",
            "-o",
            &d.arg("cav.png"),
            "--raw",
            out,
            "--size",
            "32x32",
            "--quiet",
        ]));
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn values_and_depth_outputs() {
    let d = Scratch::new("cli-values-depth");
    let v = d.arg("mip_values.npy");
    expect_ok(&run(&[
        "render",
        "meshes/torus_8k.vtu",
        "--scene",
        "docs/scenes/torus_8k.mip.json",
        "-o",
        &d.arg("mip.png"),
        "--values",
        &v,
        "--size",
        "32x32",
        "--quiet",
    ]));
    let vals = npy_f32(&std::fs::read(&v).unwrap());
    assert_eq!(vals.len(), 32 * 32);
    let hit: Vec<f32> = vals.iter().copied().filter(|x| !x.is_nan()).collect();
    assert!(
        hit.len() > 100 && hit.len() < 1024,
        "the torus covers part of the image: {}",
        hit.len()
    );
    // Within the field range of torus_8k (tetcast info: [1.012883e-2, 1.106401e0]).
    assert!(hit.iter().all(|&x| (0.0101..=1.10641).contains(&x)));
    let depth_npy = d.arg("depth.npy");
    expect_ok(&run(&[
        "render",
        "meshes/torus_8k.vtu",
        "--scene",
        "docs/scenes/torus_8k.iso.json",
        "-o",
        &d.arg("iso.png"),
        "--depth",
        &depth_npy,
        "--size",
        "32x32",
        "--quiet",
    ]));
    let depth = npy_f32(&std::fs::read(&depth_npy).unwrap());
    let hit: Vec<f32> = depth.iter().copied().filter(|x| !x.is_nan()).collect();
    // The eye is about 4.26 from the centre of a torus of outer radius 1.4.
    assert!(
        !hit.is_empty() && hit.iter().all(|&t| (2.5..5.7).contains(&t)),
        "{hit:?}"
    );
    // --values with DVR is refused with exit code 2.
    let out = run(&[
        "render",
        "meshes/torus_8k.vtu",
        "--scene",
        "meshes/torus_8k.scene.json",
        "-o",
        &d.arg("x.png"),
        "--values",
        &d.arg("x.npy"),
    ]);
    let e = common::bin::expect_error(&out, &["--values", "at mode"]);
    assert!(
        !d.path("x.png").exists() && !d.path("x.npy").exists(),
        "{e}"
    );
}

#[test]
fn info_reports_the_mesh() {
    let out = run(&["info", "meshes/two_spheres.vtu", "--check"]);
    assert!(out.status.success());
    let s = stdout(&out);
    for want in [
        "tets        2980",
        "points      681",
        "components  2",
        "boundary    692 faces",
        "field       f (point, 1 comp.)",
        "conformity  0 non-conforming interior faces",
        "all topological invariants hold",
    ] {
        assert!(s.contains(want), "missing '{want}' in:\n{s}");
    }
    let out = run(&["info", "meshes/torus_tw.vtu"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let s = stdout(&out);
    assert!(s.contains("3 inverted (re-oriented)"), "{s}");
}

/// A legacy VTK file of the two-block box whose shared face is split along crossed
/// diagonals (4 unmatched faces), with the point field `f`.
fn write_crossed_diagonals(path: &std::path::Path) {
    let m = common::nonconforming::two_blocks_crossed_diagonals(1);
    let mut t =
        String::from("# vtk DataFile Version 3.0\ncrossed\nASCII\nDATASET UNSTRUCTURED_GRID\n");
    t += &format!("POINTS {} double\n", m.pts.len());
    for p in &m.pts {
        t += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    t += &format!("CELLS {} {}\n", m.tets.len(), 5 * m.tets.len());
    for c in &m.tets {
        t += &format!("4 {} {} {} {}\n", c[0], c[1], c[2], c[3]);
    }
    t += &format!("CELL_TYPES {}\n", m.tets.len());
    t += &"10\n".repeat(m.tets.len());
    t += &format!(
        "POINT_DATA {}\nSCALARS f double 1\nLOOKUP_TABLE default\n",
        m.pts.len()
    );
    for p in &m.pts {
        t += &format!("{}\n", p[0] + p[1]);
    }
    std::fs::write(path, t).unwrap();
}

#[test]
fn non_conforming_mesh_is_noted_by_render_and_info() {
    let d = Scratch::new("cli-nonconforming");
    let vtk = d.path("crossed.vtk");
    write_crossed_diagonals(&vtk);
    let vtk = vtk.to_str().unwrap().to_string();
    let png = d.arg("crossed.png");
    let out = run(&["render", &vtk, "-o", &png, "--size", "32x24", "--stats"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let e = stderr(&out);
    assert!(
        e.contains("note: ") && e.contains("4 interior faces are not shared by their neighbours"),
        "{e}"
    );
    assert!(stdout(&out).contains(" 0 lost rays"), "{}", stdout(&out));
    let out = run(&["info", &vtk]);
    assert!(out.status.success(), "{}", stderr(&out));
    let s = stdout(&out);
    assert!(
        s.contains("conformity  4 non-conforming interior faces"),
        "{s}"
    );
}

#[test]
fn bench_json_and_generate() {
    let out = run(&[
        "bench",
        "gen:3000",
        "--scene",
        "meshes/sphere_10k.scene.json",
        "--frames",
        "1",
        "--size",
        "24x24",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let s = stdout(&out);
    let v: serde_json::Value = serde_json::from_str(s.trim()).unwrap();
    for k in [
        "tets",
        "rays",
        "crossings",
        "setup_s",
        "frame_s",
        "ns_per_crossing",
        "bytes_per_tet",
        "threads",
        "lost_rays",
    ] {
        assert!(v.get(k).is_some(), "missing {k} in {s}");
    }
    assert_eq!(v["lost_rays"], 0);
    assert_eq!(v["rays"], 576);
    assert!(
        v.get("sampler_trace_s").is_none(),
        "no sampler split for full sampling"
    );
    let d = Scratch::new("cli-generate");
    let g = d.arg("gen.vtu");
    let out = run(&["generate", "--tets", "6000", "-o", &g]);
    assert!(out.status.success(), "{}", stderr(&out));
    let info = run(&["info", &g, "--check"]);
    assert!(info.status.success(), "{}", stderr(&info));
    let s = stdout(&info);
    assert!(
        s.contains("tets        6000") && s.contains("all topological invariants hold"),
        "{s}"
    );
}

/// `bench --adaptive --json` carries the sampler's split of the frame (the phases add up to
/// no more than the frame, within timer noise), the same rays and error with every
/// `--sampler-levers` choice that keeps the image, and a one-line error for an unknown one.
#[test]
fn bench_adaptive_sampler_split() {
    let bench = |levers: &str| {
        let out = run(&[
            "bench",
            "meshes/torus_8k.vtu",
            "--scene",
            "meshes/torus_8k.scene.json",
            "--frames",
            "1",
            "--size",
            "96x96",
            "--json",
            "--adaptive",
            "0.01",
            "--sampler-levers",
            levers,
        ]);
        assert!(out.status.success(), "{levers}: {}", stderr(&out));
        let s = stdout(&out);
        let v: serde_json::Value = serde_json::from_str(s.trim()).unwrap();
        v
    };
    let none = bench("none");
    let leaf = bench("leaf");
    let all = bench("all");
    for v in [&none, &leaf, &all] {
        let f = |k: &str| {
            v[k].as_f64()
                .unwrap_or_else(|| panic!("missing {k} in {v}"))
        };
        let phases = f("sampler_trace_s")
            + f("sampler_triangulate_s")
            + f("sampler_serial_s")
            + f("sampler_fill_s");
        assert!(phases > 0.0 && phases <= f("frame_s") * 1.05 + 1e-3, "{v}");
        assert!(
            f("sampler_rounds") >= 3.0 && f("sampler_insertions") > 0.0,
            "{v}"
        );
    }
    assert_eq!(leaf["rays"], all["rays"]);
    assert_eq!(leaf["err_mean"], all["err_mean"]);
    assert!(all["sampler_insertions"].as_f64() < none["sampler_insertions"].as_f64());
    let out = run(&[
        "bench",
        "meshes/torus_8k.vtu",
        "--scene",
        "meshes/torus_8k.scene.json",
        "--adaptive",
        "--sampler-levers",
        "fast",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let e = stderr(&out);
    assert!(e.contains("unknown sampler lever 'fast'"), "{e}");
}

/// `bench --json` counts the homogeneous pieces of exact DVR in a separate pass: every
/// composited piece of a cell field is homogeneous (constant per tet), some continue a run of
/// equal cells; a point field varying in every tet has almost none.
#[test]
fn bench_counts_homogeneous_pieces() {
    let d = Scratch::new("cli-bench-homog");
    let scene =
        std::fs::read_to_string(common::bin::root().join("meshes/torus_8k.scene.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&scene).unwrap();
    let mut shares = |field: &str| {
        v["field"] = serde_json::Value::String(field.into());
        let p = d.path(&format!("{field}.json"));
        std::fs::write(&p, v.to_string()).unwrap();
        let out = run(&[
            "bench",
            "meshes/torus_8k.vtu",
            "--scene",
            p.to_str().unwrap(),
            "--frames",
            "1",
            "--size",
            "32x32",
            "--json",
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let j: serde_json::Value = serde_json::from_str(stdout(&out).trim()).unwrap();
        let f = |k: &str| {
            j[k].as_f64()
                .unwrap_or_else(|| panic!("missing {k} in {j}"))
        };
        assert!(f("integrated_pieces") > 100.0, "{j}");
        (f("homogeneous_share"), f("continuing_share"))
    };
    let (cell, cell_cont) = shares("cellid_mod7");
    assert_eq!(cell, 1.0, "every piece of a cell field is constant");
    assert!(cell_cont > 0.0 && cell_cont < 1.0, "{cell_cont}");
    let (point, _) = shares("f");
    assert!(point < 0.05, "{point}");
}
