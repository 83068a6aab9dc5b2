//! `tetcast info MESH`

use std::path::PathBuf;

use clap::Args;
use tetcast::mesh::Component;

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Mesh file (.vtu, .vtk, TetGen .node/.ele).
    mesh: PathBuf,
    /// Also run the full topological sanity check.
    #[arg(long)]
    check: bool,
}

pub fn run(a: InfoArgs) -> tetcast::Result<()> {
    let t0 = std::time::Instant::now();
    let mesh = super::load_mesh(&a.mesh)?;
    let load_s = t0.elapsed().as_secs_f64();
    let r = mesh.report();
    let (lo, hi) = mesh.bounds();
    println!("file        {}", a.mesh.display());
    println!("points      {}", mesh.points().len());
    println!("tets        {}", mesh.num_tets());
    println!("boundary    {} faces", mesh.adjacency().boundary.len());
    println!("components  {}", mesh.num_components());
    println!(
        "bounds      [{:.6}, {:.6}] x [{:.6}, {:.6}] x [{:.6}, {:.6}]",
        lo.x, hi.x, lo.y, hi.y, lo.z, hi.z
    );
    println!(
        "volume      total {:.6e}, per tet min {:.3e} max {:.3e}",
        r.total_volume, r.volume_range.0, r.volume_range.1
    );
    for f in mesh.fields() {
        let (a0, a1) = f
            .range(Component::Magnitude)
            .unwrap_or((f64::NAN, f64::NAN));
        let what = if f.components == 1 {
            "range"
        } else {
            "magnitude range"
        };
        println!(
            "field       {} ({}, {} comp.): {what} [{a0:.6e}, {a1:.6e}]",
            f.name, f.association, f.components
        );
    }
    println!("quality     {} inverted (re-oriented), {} zero-volume, {} near-zero-volume, {} inconsistent faces, {} unused points",
        r.inverted_fixed, r.zero_volume, r.near_zero_volume, r.inconsistent_faces, r.unused_points);
    for w in r.warnings() {
        println!("warning     {w}");
    }
    let pts = mesh.points().len() * 24;
    let tets = mesh.num_tets() * 16;
    let adj = mesh.num_tets() * 16 + mesh.adjacency().boundary.len() * 4;
    let bvh = mesh.boundary_bvh().bytes();
    let fields: usize = mesh.fields().iter().map(|f| f.values.len() * 8).sum();
    let total = pts + tets + adj + bvh + fields;
    println!(
        "memory      {:.2} MB: points {pts} B, tets {tets} B, adjacency {adj} B, boundary BVH {bvh} B, fields {fields} B ({:.1} B per tet)",
        total as f64 / 1e6,
        total as f64 / mesh.num_tets() as f64
    );
    println!(
        "setup       load+build {load_s:.3} s (validate {:.3} s, adjacency {:.3} s, BVH {:.3} s)",
        r.validate_s, r.adjacency_s, r.bvh_s
    );
    if a.check {
        match mesh.sanity_check() {
            Ok(()) => println!("check       all topological invariants hold"),
            Err(e) => {
                return Err(tetcast::Error::Mesh(format!(
                    "{}: sanity check failed: {e}",
                    a.mesh.display()
                )))
            }
        }
    }
    Ok(())
}
