//! The `tetcast compare` and grid `tetcast render` commands, run as the real binary.

use crate::common;

use common::bin::{run_text, Scratch};

/// The numbers of the metrics table's row for `channel`.
fn row(stdout: &str, channel: &str) -> Vec<f64> {
    let line = stdout
        .lines()
        .find(|l| l.split_whitespace().next() == Some(channel))
        .unwrap_or_else(|| panic!("no {channel} row in\n{stdout}"));
    line.split_whitespace()
        .skip(1)
        .map(|t| t.trim_end_matches('%').parse::<f64>().unwrap())
        .collect()
}

#[test]
fn compare_torus_prints_metrics_and_writes_images() {
    let dir = Scratch::new("grid-cli-compare");
    let d = dir.path("d.png");
    let ds = d.to_str().unwrap();
    let (code, out, err) = run_text(&[
        "compare",
        "meshes/torus_8k.vtu",
        "--scene",
        "meshes/torus_8k.scene.json",
        "--grid",
        "32",
        "--size",
        "64x64",
        "-o",
        ds,
    ]);
    assert_eq!(code, 0, "stderr: {err}");
    assert!(
        out.contains("RMSE") && out.contains("PSNR") && out.contains("points/s"),
        "{out}"
    );
    for c in ["R", "G", "B", "A"] {
        let r = row(&out, c);
        assert_eq!(r.len(), 5, "{c}: RMSE, max, mean, PSNR, fraction");
        assert!(
            r[0] > 0.0 && r[0] < 0.2 && r[1] >= r[0] && r[3] > 10.0,
            "{c}: {r:?}"
        );
    }
    let all = row(&out, "all");
    // PSNR = −20 log10(RMSE).
    assert!((all[3] + 20.0 * all[0].log10()).abs() < 0.01, "{all:?}");
    for f in ["d.png", "d_tet.png", "d_grid.png"] {
        let p = dir.path(f);
        assert!(
            std::fs::metadata(&p)
                .map(|m| m.len() > 100)
                .unwrap_or(false),
            "{f} written"
        );
    }
}

#[test]
fn compare_sweep_prints_a_table_with_orders() {
    let (code, out, err) = run_text(&[
        "compare",
        "meshes/sphere_5k.vtu",
        "--scene",
        "meshes/sphere_5k.scene.json",
        "--sweep=12,24,48",
        "--size",
        "48x48",
    ]);
    assert_eq!(code, 0, "stderr: {err}");
    let rows: Vec<&str> = out
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| N"))
        .collect();
    assert_eq!(rows.len(), 3, "{out}");
    // Column 12 is the order of the mean error: '—' first, then numbers near 1.
    let order: Vec<&str> = rows
        .iter()
        .map(|r| r.split('|').nth(12).unwrap().trim())
        .collect();
    assert_eq!(order[0], "—");
    for o in &order[1..] {
        let v: f64 = o.parse().unwrap();
        assert!(v > 0.5 && v < 3.0, "order {v} in\n{out}");
    }
}

#[test]
fn render_grid_files_and_errors() {
    let dir = Scratch::new("grid-cli-render");
    // Resample through compare --vti, then render the .vti natively.
    let vti = dir.path("g.vti");
    let (code, _, err) = run_text(&[
        "compare",
        "meshes/sphere_5k.vtu",
        "--scene",
        "meshes/sphere_5k.scene.json",
        "--grid",
        "24",
        "--size",
        "32x32",
        "--vti",
        vti.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let png = dir.path("g.png");
    let (code, _, err) = run_text(&[
        "render",
        vti.to_str().unwrap(),
        "--scene",
        "meshes/sphere_5k.scene.json",
        "--size",
        "32x32",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::metadata(&png).unwrap().len() > 100);
    // A NRRD whose field name differs from the scene's: accepted (NRRD arrays are unnamed).
    let nrrd = dir.path("g.nrrd");
    let mut b = b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\nspacings: 0.5 0.5 0.5\naxis mins: -0.75 -0.75 -0.75\n\n".to_vec();
    b.extend((0..64u8).map(|i| i * 3));
    std::fs::write(&nrrd, &b).unwrap();
    let (code, _, err) = run_text(&[
        "render",
        nrrd.to_str().unwrap(),
        "--scene",
        "meshes/sphere_5k.scene.json",
        "--size",
        "16x16",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    // A truncated one: exit 2, one line naming the file.
    std::fs::write(&nrrd, &b[..b.len() - 5]).unwrap();
    let (code, _, err) = run_text(&[
        "render",
        nrrd.to_str().unwrap(),
        "--scene",
        "meshes/sphere_5k.scene.json",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("g.nrrd") && err.contains("truncated"), "{err}");
    // A .vti without the scene's field.
    let (code, _, err) = run_text(&[
        "render",
        vti.to_str().unwrap(),
        "--scene",
        "meshes/sphere_5k.scene.json",
        "--field",
        "nope",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("g.vti") && err.contains("no point array named 'nope'"),
        "{err}"
    );
}
