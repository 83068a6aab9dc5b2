//! `tetcast render` under `mpirun` (the `mpi` feature): each rank reads its share of the
//! mesh, the scene is made from the data summarised over all ranks, the library's
//! distributed render composites the fragments, and rank 0 writes the outputs through the
//! same output rules as a single process.
//!
//! A `.pvtu` is shared by pieces, balanced by the cell counts in the pieces' headers
//! (largest first, each to the rank with the fewest cells so far); any other mesh file is
//! read by every rank, which keeps one contiguous block of its (Morton-ordered) tets.

use tetcast::distributed::partition::split_by_owner;
use tetcast::distributed::{agree, Communicator};
use tetcast::scene::auto::{DataSummary, FieldSummary};
use tetcast::{Error, Mesh, Result};

use super::render::RenderArgs;

/// Set on ranks other than 0: their errors are rank 0's to print.
pub(crate) static QUIET_ERRORS: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(false);

/// Set on ranks other than 0 of a distributed render: their notes and printed cameras are
/// rank 0's to print.
static NOT_ROOT: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Mark this process as a rank other than 0.
pub(crate) fn set_not_root() {
    NOT_ROOT.store(true, std::sync::atomic::Ordering::Relaxed);
}

/// Whether this process is a rank other than 0 of a distributed render.
pub(crate) fn not_root() -> bool {
    NOT_ROOT.load(std::sync::atomic::Ordering::Relaxed)
}

/// Whether this process was started by an MPI launcher (Open MPI, MPICH/Hydra, PMIx).
pub(crate) fn launched_by_mpi() -> bool {
    [
        "OMPI_COMM_WORLD_SIZE",
        "PMI_SIZE",
        "PMIX_RANK",
        "MPI_LOCALNRANKS",
    ]
    .iter()
    .any(|k| std::env::var_os(k).is_some())
}

/// MPI, initialised when the process was started by `mpirun` and the `mpi` feature is on.
#[cfg(feature = "mpi")]
pub(crate) fn init() -> Option<mpi::environment::Universe> {
    if launched_by_mpi() {
        mpi::initialize()
    } else {
        None
    }
}

/// The options a distributed render refuses (one line each).
pub(crate) fn check_args(a: &RenderArgs, series: bool, orbit: bool) -> Result<()> {
    let refuse = |what: &str| {
        Err(Error::Unsupported(format!(
            "{what} under mpirun: a distributed render makes one image of one step"
        )))
    };
    if series {
        return refuse("a series (--steps, a .pvd, an output pattern or an animation)");
    }
    if orbit {
        return refuse("--orbit");
    }
    if a.progressive || a.adaptive.is_some() {
        return refuse("--adaptive/--progressive");
    }
    if a.weld.is_some() {
        return refuse("--weld");
    }
    Ok(())
}

/// This rank's cells of `a.mesh` (`None`: none), read by every rank at once; a failure on
/// one rank is a failure on all.
pub(crate) fn read_share(a: &RenderArgs, comm: &dyn Communicator) -> Result<Option<Mesh>> {
    let r = read_share_local(a, comm.rank(), comm.size());
    agree(comm, r)
}

fn read_share_local(a: &RenderArgs, rank: usize, size: usize) -> Result<Option<Mesh>> {
    let opts = tetcast::io::LoadOptions {
        time_step: a.time_step,
        ..Default::default()
    };
    let path = &a.mesh;
    let is_pvtu = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("pvtu"));
    if is_pvtu {
        let pieces = tetcast::io::collection::pvtu_pieces(path)?;
        let owner = balance(&pieces.iter().map(|p| p.cells).collect::<Vec<_>>(), size);
        if !owner.contains(&rank) {
            return Ok(None);
        }
        let raw = tetcast::io::collection::read_pvtu_pieces(path, |i| owner[i] == rank)?;
        let (mesh, _) = Mesh::from_raw_reordered(raw)?;
        return Ok(Some(mesh));
    }
    let mesh = tetcast::io::load_mesh(path, &opts)?;
    let n = mesh.num_tets();
    let block = |t: usize| ((t as u128 * size as u128) / n.max(1) as u128) as u32;
    let owners: Vec<u32> = (0..n).map(block).collect();
    if !owners.contains(&(rank as u32)) {
        return Ok(None);
    }
    let mut parts = split_by_owner(&mesh, &owners, size as u32)?;
    Ok(parts.swap_remove(rank))
}

/// Pieces to ranks: largest first, each to the rank with the fewest cells so far (ties:
/// the lower rank). Returns each piece's rank.
pub(crate) fn balance(cells: &[u64], ranks: usize) -> Vec<usize> {
    let ranks = ranks.max(1);
    let mut order: Vec<usize> = (0..cells.len()).collect();
    order.sort_by(|&a, &b| cells[b].cmp(&cells[a]).then(a.cmp(&b)));
    let mut load = vec![0u64; ranks];
    let mut owner = vec![0usize; cells.len()];
    for i in order {
        let r = (0..ranks).min_by_key(|&r| (load[r], r)).unwrap_or(0);
        owner[i] = r;
        load[r] += cells[i].max(1);
    }
    owner
}

/// The data summary over all ranks: bounds and each field's range reduced; the fields are
/// the first rank-with-cells' (every piece of a `.pvtu` declares the same arrays).
pub(crate) fn global_summary(comm: &dyn Communicator, local: Option<&Mesh>) -> Result<DataSummary> {
    let mine = local.map(tetcast::scene::auto::DataSummary::of_mesh);
    // The fields of the lowest rank that has cells.
    let first = tetcast::distributed::lowest_rank_with_cells(comm, mine.is_some())?;
    let count = comm.max(&[mine.as_ref().map_or(-1.0, |m| m.fields.len() as f64)])?[0];
    let fields_ok = mine.as_ref().is_none_or(|m| m.fields.len() as f64 == count);
    agree(
        comm,
        if fields_ok {
            Ok(())
        } else {
            Err(Error::Unsupported(
                "the ranks' pieces have different fields".into(),
            ))
        },
    )?;
    let n = count as usize;
    // Bounds and ranges as maxima of (−lo, hi).
    let mut v = vec![f64::NEG_INFINITY; 6 + 2 * n];
    if let Some(m) = &mine {
        let (lo, hi) = m.bounds;
        for k in 0..3 {
            v[k] = -lo[k];
            v[3 + k] = hi[k];
        }
        for (i, f) in m.fields.iter().enumerate() {
            if let Some((a, b)) = f.range {
                v[6 + 2 * i] = -a;
                v[7 + 2 * i] = b;
            }
        }
    }
    let g = comm.max(&v)?;
    // The field names and kinds from the first rank with cells, sent to everyone as bytes.
    let names = if comm.rank() == first {
        mine.as_ref().map(describe).unwrap_or_default()
    } else {
        Vec::new()
    };
    let names = broadcast_from(comm, first, names)?;
    let described: Vec<Described> = undescribe(&names).into_iter().take(n).collect();
    let active = described.iter().find(|d| d.active).map(|d| d.name.clone());
    let fields = described
        .into_iter()
        .enumerate()
        .map(|(i, d)| {
            let (a, b) = (-g[6 + 2 * i], g[7 + 2 * i]);
            FieldSummary {
                name: d.name,
                on_points: d.on_points,
                components: d.components,
                range: (a <= b).then_some((a, b)),
            }
        })
        .collect();
    Ok(DataSummary {
        bounds: (
            glam::DVec3::new(-g[0], -g[1], -g[2]),
            glam::DVec3::new(g[3], g[4], g[5]),
        ),
        fields,
        active,
    })
}

/// Field names, kinds and components as words: per field, `on_points, components,
/// active, len, bytes…`.
fn describe(s: &DataSummary) -> Vec<f64> {
    let mut w = Vec::new();
    for f in &s.fields {
        w.push(f.on_points as u8 as f64);
        w.push(f.components as f64);
        w.push((s.active.as_deref() == Some(f.name.as_str())) as u8 as f64);
        w.push(f.name.len() as f64);
        w.extend(f.name.bytes().map(|b| b as f64));
    }
    w
}

/// One field of [`describe`]'s words.
struct Described {
    name: String,
    on_points: bool,
    components: usize,
    active: bool,
}

fn undescribe(w: &[f64]) -> Vec<Described> {
    let mut out = Vec::new();
    let mut i = 0;
    while i + 4 <= w.len() {
        let (p, c, active, len) = (
            w[i] != 0.0,
            w[i + 1] as usize,
            w[i + 2] != 0.0,
            w[i + 3] as usize,
        );
        i += 4;
        let end = (i + len).min(w.len());
        let bytes: Vec<u8> = w[i..end].iter().map(|&b| b as u8).collect();
        i = end;
        out.push(Described {
            name: String::from_utf8_lossy(&bytes).into_owned(),
            on_points: p,
            components: c,
            active,
        });
    }
    out
}

/// `data` of rank `from`, on every rank (an exchange in which only `from` sends).
fn broadcast_from(comm: &dyn Communicator, from: usize, data: Vec<f64>) -> Result<Vec<f64>> {
    let send: Vec<Vec<f64>> = (0..comm.size())
        .map(|_| {
            if comm.rank() == from {
                data.clone()
            } else {
                Vec::new()
            }
        })
        .collect();
    let mut got = comm.exchange(send)?;
    Ok(std::mem::take(&mut got[from]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_are_balanced_by_cells() {
        let owner = balance(&[10, 50, 30, 30, 5], 2);
        let mut load = [0u64; 2];
        for (i, &c) in [10u64, 50, 30, 30, 5].iter().enumerate() {
            load[owner[i]] += c;
        }
        assert_eq!(owner[1], 0, "the largest piece first, to rank 0");
        assert!(load[0].abs_diff(load[1]) <= 10, "{load:?}");
        assert_eq!(balance(&[1, 1], 4), vec![0, 1]);
    }
}
