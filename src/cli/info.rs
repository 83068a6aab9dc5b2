//! `tetcast info MESH`

use std::path::PathBuf;

use clap::Args;
use tetcast::mesh::Component;

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Mesh file (as `render` takes), a series (.pvd: its steps are listed), or a regular
    /// grid (.vti, .nrrd, .nhdr, .vtk STRUCTURED_POINTS).
    mesh: PathBuf,
    /// For files with several time steps: the step described (0-based; default the last).
    #[arg(long, value_name = "N")]
    time_step: Option<usize>,
    /// Quality report (radius ratios, duplicates, non-manifold faces, open boundary, …) and
    /// the full topological sanity check; reports meshes that `render` rejects too.
    #[arg(long)]
    check: bool,
    /// Merge vertices closer than EPS (world units) on load.
    #[arg(long, value_name = "EPS")]
    weld: Option<f64>,
}

/// A number as `info` prints times, coordinates and bounds: rounded to 7 significant
/// digits (about `f32` precision), then in the shortest form that gives that back
/// (`0.3`, not `0.30000000000000004`; `1e300`, not 301 digits).
pub(crate) fn sig(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return tetcast::text::num(x);
    }
    let rounded: f64 = format!("{x:.6e}").parse().unwrap_or(x);
    tetcast::text::num(rounded)
}

/// A point as `(x, y, z)` with [`sig`].
fn point(p: [f64; 3]) -> String {
    format!("({}, {}, {})", sig(p[0]), sig(p[1]), sig(p[2]))
}

/// Bounds as `[x0, x1] x [y0, y1] x [z0, z1]` with [`sig`].
fn bounds(lo: [f64; 3], hi: [f64; 3]) -> String {
    format!(
        "[{}, {}] x [{}, {}] x [{}, {}]",
        sig(lo[0]),
        sig(hi[0]),
        sig(lo[1]),
        sig(hi[1]),
        sig(lo[2]),
        sig(hi[2])
    )
}

/// Steps of a series listed one a line: the first [`LIST_HEAD`], then a count of the rest.
const LIST_HEAD: usize = 10;

/// Files listed on a step's line: the first [`FILES_HEAD`], then a count of the rest.
const FILES_HEAD: usize = 3;

/// `items` joined by `, `: the first `head`, then `… and N more` when there are more.
fn summarise(items: impl ExactSizeIterator<Item = String>, head: usize) -> String {
    let n = items.len();
    let mut shown: Vec<String> = items.take(head).collect();
    if n > head {
        shown.push(format!("… and {} more", n - head));
    }
    shown.join(", ")
}

/// The steps of a `.pvd` series: a count, then the first steps one a line (each with its
/// first files and a count of its parts), then how many are left out.
fn print_series(entries: &[tetcast::io::collection::CollectionStep]) {
    let parts: usize = entries.iter().map(|e| e.files.len()).sum();
    outln!("series      {} steps, {parts} files", entries.len());
    for (i, e) in entries.iter().enumerate().take(LIST_HEAD) {
        let files = summarise(
            e.files.iter().map(|f| tetcast::text::show_path(f)),
            FILES_HEAD,
        );
        let count = if e.files.len() > 1 {
            format!(" ({} parts)", e.files.len())
        } else {
            String::new()
        };
        outln!("  step {i:<5} t = {:<12} {files}{count}", sig(e.time));
    }
    if entries.len() > LIST_HEAD {
        outln!("  … and {} more steps", entries.len() - LIST_HEAD);
    }
}

fn print_quality(q: &tetcast::mesh::quality::QualityReport) {
    use tetcast::mesh::quality::RATIO_BINS;
    outln!("check       {} points, {} tets", q.points, q.tets);
    let first =
        |x: &(usize, Option<usize>)| x.1.map(|i| format!(", first {i}")).unwrap_or_default();
    outln!(
        "  indices out of range    {}{}",
        q.bad_indices.0,
        first(&q.bad_indices)
    );
    outln!(
        "  repeated vertex ids     {}{}",
        q.repeated_ids.0,
        first(&q.repeated_ids)
    );
    outln!(
        "  non-finite points       {}{}",
        q.non_finite_points.0,
        first(&q.non_finite_points)
    );
    for (name, n) in &q.non_finite_values {
        outln!("  non-finite values       {n} in field '{name}'");
    }
    outln!("  inverted tets           {}", q.inverted);
    outln!("  zero-volume tets        {}", q.zero_volume);
    outln!(
        "  duplicate points        {} (exactly coincident; --weld EPS merges near ones)",
        q.duplicate_points
    );
    outln!(
        "  non-manifold faces      {}{}",
        q.non_manifold_faces.0,
        q.non_manifold_faces
            .1
            .map(|f| format!(", first {f:?}"))
            .unwrap_or_default()
    );
    outln!(
        "  boundary faces          {}, {} surface components, {} open edges",
        q.boundary_faces,
        q.boundary_components,
        q.open_edges
    );
    outln!("  unused points           {}", q.unused_points);
    outln!(
        "  radius ratio (3 r_in / r_circ, 1 = regular): min {:.3e} (tet {})",
        q.min_ratio.0,
        q.min_ratio.1
    );
    let mut lo = 0.0;
    for (i, &hi) in RATIO_BINS.iter().enumerate() {
        outln!(
            "    [{lo:<6}, {:<6})  {}",
            if i + 1 == RATIO_BINS.len() { 1.0 } else { hi },
            q.ratio_histogram[i]
        );
        lo = hi;
    }
}

/// `info` of a regular grid: geometry and arrays.
fn grid_info(a: &InfoArgs) -> tetcast::Result<()> {
    let t0 = std::time::Instant::now();
    let g = tetcast::io::grids::read_grid(&a.mesh)?;
    let load_s = t0.elapsed().as_secs_f64();
    let geo = &g.geometry;
    let [nx, ny, nz] = geo.dims();
    let (lo, hi) = geo.bounds();
    let sp = geo.spacing();
    let o = geo.origin();
    outln!("file        {}", tetcast::text::show_path(&a.mesh));
    outln!(
        "grid        {nx} x {ny} x {nz} points ({} cells)",
        (nx - 1) * (ny - 1) * (nz - 1)
    );
    outln!("origin      {}", point(o.to_array()));
    outln!("spacing     {}", point(sp.to_array()));
    outln!("bounds      {}", bounds(lo.to_array(), hi.to_array()));
    let summary = tetcast::scene::auto::DataSummary::of_grid(&g);
    for (arr, f) in g.arrays.iter().zip(&summary.fields) {
        let (r0, r1) = f.range.unwrap_or((f64::NAN, f64::NAN));
        let nan = arr.values.iter().filter(|v| !v.is_finite()).count();
        outln!(
            "field       {} (point, {} comp.): {} [{r0:.6e}, {r1:.6e}]{}",
            tetcast::text::short(&f.name),
            arr.components,
            if arr.components == 1 {
                "range"
            } else {
                "magnitude range"
            },
            if nan > 0 {
                format!(", {nan} NaN or infinite values")
            } else {
                String::new()
            }
        );
    }
    if let Some(v) = &g.valid {
        let n = v.iter().filter(|&&b| !b).count();
        outln!(
            "mask        {n} of {} points invalid (vtkValidPointMask)",
            v.len()
        );
    }
    let bytes: usize = g.arrays.iter().map(|a| a.values.len() * 4).sum();
    outln!(
        "memory      {:.2} MB of arrays (float32)",
        bytes as f64 / 1e6
    );
    outln!("setup       load {load_s:.3} s");
    Ok(())
}

pub fn run(a: InfoArgs) -> tetcast::Result<()> {
    if tetcast::io::grids::is_grid_path(&a.mesh) {
        return grid_info(&a);
    }
    let t0 = std::time::Instant::now();
    let opts = tetcast::io::ReadOptions {
        time_step: a.time_step,
    };
    let mut raw = tetcast::io::read_mesh_with(&a.mesh, &opts)?;
    let steps = raw.time_step.clone();
    if tetcast::io::collection::is_pvd(&a.mesh) {
        print_series(&tetcast::io::collection::read_pvd(&a.mesh)?);
    }
    if let Some(eps) = a.weld {
        let w = tetcast::mesh::quality::weld(&mut raw, eps)?;
        outln!(
            "weld        {} points merged (eps {eps:e}), {} collapsed tets dropped",
            w.merged,
            w.dropped_tets
        );
    }
    if a.check {
        print_quality(&tetcast::mesh::quality::analyze(&raw));
    }
    let kinds = raw.cells.kind_counts();
    let skipped = raw.skipped.describe_with_ghosts();
    let mesh = match tetcast::Mesh::from_raw(raw) {
        Ok(m) => m,
        Err(e) if a.check => {
            outln!("render      rejects this mesh: {e}");
            return Ok(());
        }
        Err(e) => return Err(tetcast::io::load::with_path(e, &a.mesh)),
    };
    let load_s = t0.elapsed().as_secs_f64();
    let r = mesh.report();
    let (lo, hi) = mesh.bounds();
    outln!("file        {}", tetcast::text::show_path(&a.mesh));
    if let Some(s) = &steps {
        outln!(
            "time steps  {} (t = {}); fields of step {} (t = {})",
            s.times.len(),
            summarise(s.times.iter().map(|&t| sig(t)), LIST_HEAD),
            s.index,
            sig(s.times.get(s.index).copied().unwrap_or(0.0))
        );
    } else if let Some(i) = a.time_step.filter(|&i| i > 0) {
        return Err(tetcast::Error::Unsupported(format!(
            "--time-step {i}: {} has no time steps",
            tetcast::text::show_path(&a.mesh)
        )));
    }
    outln!("points      {}", mesh.points().len());
    if kinds
        .iter()
        .any(|k| k.kind != tetcast::mesh::raw::CellKind::Tetra)
        || skipped.is_some()
    {
        let list: Vec<String> = kinds
            .iter()
            .map(|k| {
                let t = k.kind.vtk_type();
                let name = k
                    .kind
                    .name()
                    .map_or(format!("VTK type {t}"), str::to_string);
                format!("{} {name}", k.count)
            })
            .collect();
        outln!(
            "cells       {}{}",
            list.join(", "),
            skipped.map_or(String::new(), |s| format!("; {s}"))
        );
    }
    outln!("tets        {}", mesh.num_tets());
    outln!("boundary    {} faces", mesh.adjacency().boundary.len());
    outln!("components  {}", mesh.num_components());
    outln!("bounds      {}", bounds(lo.to_array(), hi.to_array()));
    outln!(
        "volume      total {:.6e}, per tet min {:.3e} max {:.3e}",
        r.total_volume,
        r.volume_range.0,
        r.volume_range.1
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
        let nan = f.non_finite.map_or(String::new(), |n| {
            format!(
                ", {} NaN or infinite values (first at {} {})",
                n.count, f.association, n.first_tuple
            )
        });
        outln!(
            "field       {} ({}, {} comp.): {what} [{a0:.6e}, {a1:.6e}]{nan}",
            tetcast::text::short(&f.name),
            f.association,
            f.components
        );
    }
    outln!("quality     {} inverted (re-oriented), {} zero-volume, {} near-zero-volume, {} inconsistent faces, {} unused points",
        r.inverted_fixed, r.zero_volume, r.near_zero_volume, r.inconsistent_faces, r.unused_points);
    for w in r.warnings() {
        outln!("warning     {w}");
    }
    outln!(
        "conformity  {} non-conforming interior faces",
        r.nonconforming_faces
    );
    let pts = mesh.points().len() * 24;
    let tets = mesh.num_tets() * 16;
    let adj = mesh.num_tets() * 16 + mesh.adjacency().boundary.len() * 4;
    let index = tetcast::traverse::bvh::BoundaryBvh::of(&mesh);
    let bvh = index.bytes();
    let fields: usize = mesh.fields().iter().map(|f| f.values.len() * 8).sum();
    let total = pts + tets + adj + bvh + fields;
    outln!(
        "memory      {:.2} MB: points {pts} B, tets {tets} B, adjacency {adj} B, boundary BVH {bvh} B, fields {fields} B ({:.1} B per tet)",
        total as f64 / 1e6,
        total as f64 / mesh.num_tets() as f64
    );
    outln!(
        "setup       load+build {load_s:.3} s (validate {:.3} s, adjacency {:.3} s, BVH {:.3} s)",
        r.validate_s,
        r.adjacency_s,
        index.build_s + r.convexity_s
    );
    if a.check {
        match mesh.sanity_check() {
            Ok(()) => outln!("check       all topological invariants hold"),
            Err(e) => {
                return Err(tetcast::Error::Mesh(format!(
                    "{}: sanity check failed: {e}",
                    tetcast::text::show_path(&a.mesh)
                )))
            }
        }
    }
    Ok(())
}
