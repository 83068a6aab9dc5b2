//! `--exr-channels`: the `.exr` output carries the depth (channel "Z") and the mode's values
//! (channel "values") beside R, G, B, A, equal to the `--depth` / `--values` arrays bit for
//! bit (NaN included), and its colour channels equal those of a plain `.exr`; refused for
//! other formats.

use crate::common;

use std::path::Path;

use common::bin::{run, run_text, Scratch};

/// Every channel of an EXR file, by name.
fn channels(p: &Path) -> Vec<(String, Vec<f32>)> {
    let img = exr::prelude::read_all_flat_layers_from_file(p).unwrap();
    let layer = &img.layer_data[0];
    layer
        .channel_data
        .list
        .iter()
        .map(|c| {
            let v: Vec<f32> = c.sample_data.values_as_f32().collect();
            (c.name.to_string(), v)
        })
        .collect()
}

fn npy(p: &Path) -> Vec<f32> {
    common::images::npy_f32(&std::fs::read(p).unwrap())
}

fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn depth_and_values_go_into_the_exr() {
    let dir = Scratch::new("exr_channels");
    let mesh = common::bin::repo("meshes/torus_8k.vtu");
    for (scene, flag, name) in [
        ("docs/scenes/torus_8k.dvr.json", "--depth", "Z"),
        ("docs/scenes/torus_8k.mip.json", "--values", "values"),
    ] {
        let scene = common::bin::repo(scene);
        let (exr, plain, arr) = (dir.arg("a.exr"), dir.arg("plain.exr"), dir.arg("a.npy"));
        let o = run(&[
            "render",
            &mesh,
            "--scene",
            &scene,
            "--size",
            "40x30",
            "-o",
            &exr,
            flag,
            &arr,
            "--exr-channels",
            "--force",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let o = run(&[
            "render", &mesh, "--scene", &scene, "--size", "40x30", "-o", &plain, "--force",
        ]);
        assert!(o.status.success());
        let ch = channels(Path::new(&exr));
        let names: Vec<&str> = ch.iter().map(|c| c.0.as_str()).collect();
        for n in ["R", "G", "B", "A", name] {
            assert!(names.contains(&n), "{n} missing from {names:?}");
        }
        let extra = &ch.iter().find(|c| c.0 == name).unwrap().1;
        let want = npy(Path::new(&arr));
        assert_eq!(extra.len(), 40 * 30);
        assert!(same_bits(extra, &want), "{name} differs from {flag}");
        assert!(want.iter().any(|x| x.is_nan()) && want.iter().any(|x| x.is_finite()));
        let base = channels(Path::new(&plain));
        for c in ["R", "G", "B", "A"] {
            let x = &ch.iter().find(|k| k.0 == c).unwrap().1;
            let y = &base.iter().find(|k| k.0 == c).unwrap().1;
            assert!(same_bits(x, y), "channel {c} differs from the plain .exr");
        }
    }
    // Without --depth: the depth is still computed for the EXR.
    let (exr, scene) = (
        dir.arg("b.exr"),
        common::bin::repo("docs/scenes/torus_8k.dvr.json"),
    );
    let o = run(&[
        "render",
        &mesh,
        "--scene",
        &scene,
        "--size",
        "16x16",
        "-o",
        &exr,
        "--exr-channels",
        "--force",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(channels(Path::new(&exr)).iter().any(|c| c.0 == "Z"));
    // Refused for other outputs, before anything is written.
    let png = dir.arg("c.png");
    let (code, _, err) = run_text(&["render", &mesh, "-o", &png, "--exr-channels"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--exr-channels") && err.lines().count() == 1,
        "{err}"
    );
    assert!(!Path::new(&png).exists());
}
