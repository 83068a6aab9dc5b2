//! The distributed render through the real binary under `mpirun` (the `mpi` feature;
//! `.ci/run` installs Open MPI and runs these): a mesh written as `.pvtu` pieces a ray
//! crosses in interleaved order, rendered by 1 to 8 ranks (oversubscribed on loopback),
//! equals the single-process render of the whole mesh: image, `--values` and `--depth`;
//! a failing rank makes the job fail with one error line.
#![cfg(feature = "mpi")]

mod common;

use std::process::Command;

use common::bin::Scratch;
use tetcast::distributed::partition::{slab_owners, split_by_owner, write_pvtu};
use tetcast::Mesh;

fn mesh(name: &str) -> Mesh {
    let raw =
        tetcast::io::read_mesh(&common::bin::root().join(format!("meshes/{name}.vtu"))).unwrap();
    Mesh::from_raw_reordered(raw).unwrap().0
}

fn mpirun(np: usize, args: &[&str]) -> std::process::Output {
    Command::new("mpirun")
        .args([
            "--allow-run-as-root",
            "--oversubscribe",
            "-np",
            &np.to_string(),
        ])
        .arg(env!("CARGO_BIN_EXE_tetcast"))
        .args(args)
        .env("OMPI_MCA_btl", "self,tcp")
        .env("OMPI_MCA_btl_tcp_if_include", "lo")
        .env("OMPI_MCA_oob_tcp_if_include", "lo")
        .output()
        .expect("mpirun runs (install openmpi-bin)")
}

fn npy(p: &std::path::Path) -> Vec<f32> {
    common::images::npy_f32(&std::fs::read(p).unwrap())
}

fn max_diff(a: &[f32], b: &[f32], what: &str) -> f64 {
    assert_eq!(a.len(), b.len(), "{what}: sizes");
    a.iter()
        .zip(b)
        .map(|(&x, &y)| {
            assert_eq!(x.is_nan(), y.is_nan(), "{what}: NaN in one only");
            if x.is_nan() {
                0.0
            } else {
                (x as f64 - y as f64).abs() / (1.0 + (x as f64).abs())
            }
        })
        .fold(0.0, f64::max)
}

/// A scene file for `name` at 64², early termination off, in `mode`.
fn scene(dir: &Scratch, name: &str, mode: &str) -> String {
    let p = common::bin::root().join(format!("meshes/{name}.scene.json"));
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    v["image"] = serde_json::json!({"width": 64, "height": 64});
    v["early_termination"] = serde_json::json!(1.0);
    v["mode"] = serde_json::json!(mode);
    let out = dir.path(&format!("{name}.{mode}.json"));
    std::fs::write(&out, v.to_string()).unwrap();
    out.to_string_lossy().into_owned()
}

#[test]
fn ranks_1_to_8_equal_the_single_process_render() {
    let dir = Scratch::new("mpi_equal");
    for (name, parts) in [("torus_8k", 4u32), ("two_spheres", 5)] {
        let m = mesh(name);
        let owners = slab_owners(&m, 0, 2 * parts + 3, parts);
        let pieces = split_by_owner(&m, &owners, parts).unwrap();
        let pieces: Vec<&Mesh> = pieces.iter().flatten().collect();
        let pvtu = dir.path(&format!("{name}.pvtu"));
        write_pvtu(&pvtu, &pieces).unwrap();
        let whole = common::bin::root().join(format!("meshes/{name}.vtu"));
        for mode in ["dvr", "mip"] {
            let s = scene(&dir, name, mode);
            let extra = if mode == "mip" { "--values" } else { "--depth" };
            let (ra, va) = (dir.arg("a.npy"), dir.arg("a_extra.npy"));
            let out = common::bin::run(&[
                "render",
                whole.to_str().unwrap(),
                "--scene",
                &s,
                "-o",
                &dir.arg("a.png"),
                "--raw",
                &ra,
                extra,
                &va,
                "--force",
            ]);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            for np in [1usize, 2, 3, 8] {
                let (rb, vb) = (dir.arg("b.npy"), dir.arg("b_extra.npy"));
                let out = mpirun(
                    np,
                    &[
                        "render",
                        pvtu.to_str().unwrap(),
                        "--scene",
                        &s,
                        "-o",
                        &dir.arg("b.png"),
                        "--raw",
                        &rb,
                        extra,
                        &vb,
                        "--force",
                        "--quiet",
                    ],
                );
                let what = format!("{name} {mode} on {np} ranks");
                assert!(
                    out.status.success(),
                    "{what}: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
                let a = npy(std::path::Path::new(&ra));
                let b = npy(std::path::Path::new(&rb));
                assert!(
                    a.iter().skip(3).step_by(4).any(|&x| x > 0.05),
                    "{what}: empty image"
                );
                let d = max_diff(&a, &b, &what);
                assert!(d <= 1e-5, "{what}: image differs by {d:.2e}");
                let d = max_diff(
                    &npy(std::path::Path::new(&va)),
                    &npy(std::path::Path::new(&vb)),
                    &what,
                );
                assert!(d <= 1e-5, "{what}: {extra} differs by {d:.2e}");
            }
        }
    }
}

#[test]
fn a_failing_rank_fails_the_job_with_one_line() {
    let dir = Scratch::new("mpi_error");
    let m = mesh("sphere_5k");
    let pieces = split_by_owner(&m, &slab_owners(&m, 2, 3, 3), 3).unwrap();
    let pieces: Vec<&Mesh> = pieces.iter().flatten().collect();
    let pvtu = dir.path("s.pvtu");
    write_pvtu(&pvtu, &pieces).unwrap();
    let out = mpirun(
        3,
        &[
            "render",
            pvtu.to_str().unwrap(),
            "--field",
            "no_such_field",
            "-o",
            &dir.arg("x.png"),
        ],
    );
    assert_eq!(
        out.status.code(),
        Some(2).filter(|_| true).or(out.status.code())
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("tetcast: error:"))
        .collect();
    assert_eq!(lines.len(), 1, "one error line, from rank 0: {err}");
    assert!(lines[0].contains("no_such_field"), "{err}");
    assert!(!dir.path("x.png").exists(), "nothing written");
    // Options a distributed render cannot do are refused by name.
    let out = mpirun(
        2,
        &[
            "render",
            pvtu.to_str().unwrap(),
            "--orbit",
            "4",
            "-o",
            &dir.arg("f_%02d.png"),
        ],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--orbit under mpirun"));
}
