//! The real binary on committed meshes: render, info, bench, generate.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tetcast"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tetcast-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn npy_header(bytes: &[u8]) -> String {
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    String::from_utf8_lossy(&bytes[10..10 + len]).into_owned()
}

fn npy_f32(bytes: &[u8]) -> Vec<f32> {
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    bytes[10 + len..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

#[test]
fn render_every_committed_mesh() {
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
        let png = tmp(&format!("{m}.png"));
        let raw = tmp(&format!("{m}.npy"));
        let out = bin()
            .args([
                "render",
                &format!("meshes/{m}.vtu"),
                "--scene",
                &format!("meshes/{m}.scene.json"),
                "-o",
            ])
            .arg(&png)
            .arg("--raw")
            .arg(&raw)
            .args(["--size", "48x40", "--stats", "--quiet"])
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{m}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.contains(" 0 lost rays"), "{m}: {stdout}");
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        // IHDR width and height.
        assert_eq!(
            u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]),
            48
        );
        assert_eq!(
            u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]),
            40
        );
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
    let a = tmp("cav_vtu.npy");
    let b = tmp("cav_tg.npy");
    for (mesh, out) in [("meshes/cavity.vtu", &a), ("meshes/cavity.node", &b)] {
        let st = bin()
            .args(["render", mesh, "--scene", "meshes/cavity.scene.json", "-o"])
            .arg(tmp("cav.png"))
            .arg("--raw")
            .arg(out)
            .args(["--size", "32x32", "--quiet"])
            .status()
            .unwrap();
        assert!(st.success());
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn values_and_depth_outputs() {
    let v = tmp("mip_values.npy");
    let st = bin()
        .args([
            "render",
            "meshes/torus_8k.vtu",
            "--scene",
            "docs/scenes/torus_8k.mip.json",
            "-o",
        ])
        .arg(tmp("mip.png"))
        .arg("--values")
        .arg(&v)
        .args(["--size", "32x32", "--quiet"])
        .status()
        .unwrap();
    assert!(st.success());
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
    let d = tmp("depth.npy");
    let st = bin()
        .args([
            "render",
            "meshes/torus_8k.vtu",
            "--scene",
            "docs/scenes/torus_8k.iso.json",
            "-o",
        ])
        .arg(tmp("iso.png"))
        .arg("--depth")
        .arg(&d)
        .args(["--size", "32x32", "--quiet"])
        .status()
        .unwrap();
    assert!(st.success());
    let depth = npy_f32(&std::fs::read(&d).unwrap());
    let hit: Vec<f32> = depth.iter().copied().filter(|x| !x.is_nan()).collect();
    // The eye is about 4.26 from the centre of a torus of outer radius 1.4.
    assert!(
        !hit.is_empty() && hit.iter().all(|&t| (2.5..5.7).contains(&t)),
        "{hit:?}"
    );
    // --values with DVR is refused with exit code 2.
    let out = bin()
        .args([
            "render",
            "meshes/torus_8k.vtu",
            "--scene",
            "meshes/torus_8k.scene.json",
            "-o",
        ])
        .arg(tmp("x.png"))
        .arg("--values")
        .arg(tmp("x.npy"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--values"));
}

#[test]
fn info_reports_the_mesh() {
    let out = bin()
        .args(["info", "meshes/two_spheres.vtu", "--check"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    for want in [
        "tets        2980",
        "points      681",
        "components  2",
        "boundary    692 faces",
        "field       f (point, 1 comp.)",
        "all topological invariants hold",
    ] {
        assert!(s.contains(want), "missing '{want}' in:\n{s}");
    }
    let out = bin()
        .args(["info", "meshes/torus_tw.vtu"])
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("3 inverted (re-oriented)"), "{s}");
}

#[test]
fn bench_json_and_generate() {
    let out = bin()
        .args([
            "bench",
            "gen:3000",
            "--scene",
            "meshes/sphere_10k.scene.json",
            "--frames",
            "1",
            "--size",
            "24x24",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8_lossy(&out.stdout);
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
    let g = tmp("gen.vtu");
    let out = bin()
        .args(["generate", "--tets", "6000", "-o"])
        .arg(&g)
        .output()
        .unwrap();
    assert!(out.status.success());
    let info = bin().arg("info").arg(&g).arg("--check").output().unwrap();
    let s = String::from_utf8_lossy(&info.stdout);
    assert!(
        s.contains("tets        6000") && s.contains("all topological invariants hold"),
        "{s}"
    );
}
