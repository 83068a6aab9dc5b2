//! `tetcast generate --tets N -o out.vtu`: a jittered structured tet grid with point fields
//! `f` (the peer's Gaussians) and `lin`, cell field `cellid_mod7`; shuffled storage order.

use std::path::PathBuf;

use clap::Args;
use tetcast::io::vtu::{to_vtu_bytes, VtuEncoding};
use tetcast::mesh::generate::{jittered_grid, GridSpec};

#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// About this many tets (6 per grid cube).
    #[arg(long)]
    tets: usize,
    /// Output .vtu (binary, zlib-compressed).
    #[arg(short, long)]
    output: PathBuf,
    /// Interior vertex jitter as a fraction of the cell size, per axis (< 0.5; below 1/6 no
    /// tet can invert, above some may and the grid folds).
    #[arg(long, default_value_t = 0.15)]
    jitter: f64,
    /// Keep the structured storage order (default: shuffled, like solver output).
    #[arg(long)]
    ordered: bool,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write N pieces (slabs along x, each a `.vtu` beside the output) and a `.pvtu` listing
    /// them, as a partitioned solver writes; `-o` must then end in `.pvtu`.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=4096))]
    pieces: Option<u32>,
    /// Replace the output even when it is a read-only file.
    #[arg(long)]
    force: bool,
}

pub fn run(a: GenerateArgs) -> tetcast::Result<()> {
    if !(0.0..0.5).contains(&a.jitter) {
        return Err(tetcast::Error::Unsupported(format!(
            "--jitter {} must be in [0, 0.5)",
            tetcast::text::num(a.jitter)
        )));
    }
    let pvtu = a
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("pvtu"));
    if a.pieces.is_some() != pvtu {
        return Err(tetcast::Error::Unsupported(format!(
            "{}: --pieces writes a .pvtu (with its pieces), and a .pvtu needs --pieces",
            tetcast::text::show_path(&a.output)
        )));
    }
    let mut outs = tetcast::io::output::Outputs::new(a.force);
    let id = outs.add(&a.output)?;
    let mut spec = GridSpec::with_tets(a.tets.max(6));
    spec.jitter = a.jitter;
    spec.shuffle = !a.ordered;
    spec.seed = a.seed;
    let raw = jittered_grid(&spec)?;
    if let Some(n) = a.pieces {
        return write_pieces(a, raw, n, outs, id);
    }
    outs.write(
        id,
        &to_vtu_bytes(&raw, VtuEncoding::AppendedRaw { zlib: true }),
    )?;
    outs.commit()?;
    outln!(
        "{}: {} points, {} tets",
        tetcast::text::show_path(&a.output),
        raw.points.len(),
        raw.cells.len()
    );
    Ok(())
}

/// The grid cut into `n` slabs along x, written as pieces and a `.pvtu` (all checked by
/// the output rules first, written together).
fn write_pieces(
    a: GenerateArgs,
    raw: tetcast::mesh::raw::RawMesh,
    n: u32,
    mut outs: tetcast::io::output::Outputs,
    id: tetcast::io::output::OutputId,
) -> tetcast::Result<()> {
    use tetcast::distributed::partition::{pvtu_files, slab_owners, split_by_owner};
    let mesh = tetcast::Mesh::from_raw(raw)?;
    let owners = slab_owners(&mesh, 0, n, n);
    let pieces = split_by_owner(&mesh, &owners, n)?;
    let pieces: Vec<&tetcast::Mesh> = pieces.iter().flatten().collect();
    let files = pvtu_files(&a.output, &pieces)?;
    let mut ids = Vec::with_capacity(files.len());
    for f in &files[..files.len() - 1] {
        ids.push(outs.add_implied(&f.path)?);
    }
    ids.push(id);
    for (f, id) in files.iter().zip(ids) {
        outs.write(id, &f.bytes)?;
    }
    outs.commit()?;
    outln!(
        "{}: {} pieces, {} points, {} tets",
        tetcast::text::show_path(&a.output),
        pieces.len(),
        mesh.points().len(),
        mesh.num_tets()
    );
    Ok(())
}
