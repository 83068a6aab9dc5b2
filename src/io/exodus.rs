//! Exodus II (`.e`, `.exo`, `.ex2`), the Sandia finite-element format, stored as netCDF-3
//! (classic or 64-bit offset; netCDF-4/HDF5 and CDF-5 files are refused with the `nccopy`
//! command that converts them). Names and layout follow the Exodus II manual (Schoof and
//! Yarberry, SAND92-2137, and its SEACAS successors). What is read:
//!
//! - **Nodes**: `coordx`, `coordy`, `coordz` (or one `coord` of shape `num_dim × num_nodes`);
//!   coordinates beyond `num_dim` are 0. Node and element number maps are ignored:
//!   connectivity refers to nodes by their 1-based position, as Exodus defines it.
//! - **Element blocks** `connect1` … `connect{num_el_blk}`, in that order, by their
//!   `elem_type` attribute (case-insensitive; a trailing node count, as in `HEX8`, must match
//!   `num_nod_per_el`) and node count: `TETRA`/`TET` with 4 or 10 nodes, `HEX`/`HEXAHEDRON`
//!   with 8, 20 or 27, `WEDGE` with 6 or 15, `PYRAMID`/`PYRA` with 5 or 13. Node order is
//!   converted to VTK's: for `HEX20`/`HEX27` Exodus numbers the four vertical mid-edge nodes
//!   (13–16) before the top ones (17–20), VTK the other way round; `WEDGE15` likewise (10–12
//!   vertical, 13–15 top); the `HEX27` face and centre nodes are reordered too (Exodus:
//!   centre, −z, +z, −x, +x, −y, +y; VTK: −x, +x, −y, +y, −z, +z, centre). `TETRA10`,
//!   `PYRAMID13` and the linear cells need no change. Blocks of lower dimension (`SHELL`,
//!   `QUAD`, `TRI`, `TRISHELL`, `NSIDED`, `BAR`, `BEAM`, `TRUSS`, `EDGE`, `ROD`, `LINE`,
//!   `SPHERE`, `CIRCLE`, `POINT`) are skipped and counted in [`RawMesh::skipped`]. Any other
//!   type (`NFACED` polyhedra, `HEXSHELL`, `TETRA14`, `WEDGE18`, …) is an error naming it.
//!   A block without elements may lack its `connect` variable.
//! - **Cell field `exodus:block`**: the block's id (`eb_prop1`, else its 1-based position)
//!   on every cell.
//! - **Time steps**: the records of `time_step`, their times from `time_whole`.
//!   [`ReadOptions::time_step`] picks one (default: the last); [`RawMesh::time_step`] says
//!   which. A file without steps has no variables to read.
//! - **Nodal variables** (`name_nod_var`; `vals_nod_var1` … or the older `vals_nod_var` of
//!   shape `time_step × num_nod_var × num_nodes`) become point fields; a variable with a
//!   trailing dimension `k` (as meshio writes vectors) gets `k` components.
//! - **Element variables** (`name_elem_var`; `vals_elem_var{v}eb{b}`) become cell fields. The
//!   truth table `elem_var_tab` says which blocks hold which variable (without it: those
//!   whose `vals` variable exists); cells of a block without the variable get NaN. A
//!   variable that no volume block holds is left out.
//! - Global variables, node and side sets, attributes, QA and info records are ignored.
//!   Names are the fixed-width character arrays up to their first NUL, trailing blanks
//!   removed; an empty name becomes `nodal_{i}` / `element_{i}` (1-based).
//!
//! Every count is checked against the file before anything is read (see `netcdf`), every
//! read against the memory budget, every node id against `num_nodes`.

use std::path::Path;

use super::netcdf::{fixed_text, NcFile};
use super::{CellKind, Cells, RawField, RawMesh, ReadOptions, StepInfo};
use crate::base::text::{q, short};
use crate::mesh::cells::vtk;
use crate::mesh::raw::Skipped;
use crate::{Error, Location, Result};

/// The name of the cell field holding each cell's block id.
pub const BLOCK_FIELD: &str = "exodus:block";

/// Reads an Exodus II file; `opts.time_step` picks the step of its variables. Only the
/// header and the variables used are read from the file.
pub fn read_exodus(path: &Path, opts: &ReadOptions) -> Result<RawMesh> {
    read(NcFile::open(path)?, opts)
}

/// Reads an Exodus II file held in memory; `path` names it in messages.
pub fn parse_exodus(bytes: &[u8], path: &Path, opts: &ReadOptions) -> Result<RawMesh> {
    read(NcFile::from_bytes(bytes, path)?, opts)
}

/// For each VTK node of a HEX20, the Exodus node it is (0-based).
const HEX20: [usize; 20] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 16, 17, 18, 19, 12, 13, 14, 15,
];
/// For each VTK node of a HEX27, the Exodus node it is: the HEX20 part, then the face
/// centres −x, +x, −y, +y, −z, +z and the centre (Exodus: 20 centre, 21 −z, 22 +z, 23 −x,
/// 24 +x, 25 −y, 26 +y).
const HEX27: [usize; 27] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 16, 17, 18, 19, 12, 13, 14, 15, 23, 24, 25, 26, 21, 22,
    20,
];
/// For each VTK node of a WEDGE15, the Exodus node it is.
const WEDGE15: [usize; 15] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 13, 14, 9, 10, 11];

/// What a block becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BlockKind {
    /// Volume cells of this VTK type; `order[i]` is the Exodus node of VTK node `i` (empty:
    /// the same order).
    Volume { vtk: u8, order: &'static [usize] },
    /// Cells of this dimension (0, 1, 2), skipped.
    Skip(u8),
}

const SUPPORTED: &str = "TETRA (4 or 10 nodes), HEX (8, 20, 27), WEDGE (6, 15), PYRAMID (5, 13); \
     shell, quad, tri, bar, beam, truss and sphere blocks are skipped";

/// The kind of block of `elem_type` with `nodes` nodes per element.
fn classify(elem_type: &str, nodes: usize) -> std::result::Result<BlockKind, String> {
    let upper = elem_type.trim().to_ascii_uppercase();
    let family = upper.trim_end_matches(|c: char| c.is_ascii_digit());
    let suffix = &upper[family.len()..];
    let skip = match family {
        "SHELL" | "QUAD" | "TRI" | "TRIANGLE" | "TRISHELL" | "NSIDED" => Some(2),
        "BAR" | "BEAM" | "TRUSS" | "EDGE" | "ROD" | "LINE" => Some(1),
        "SPHERE" | "CIRCLE" | "POINT" => Some(0),
        _ => None,
    };
    if let Some(d) = skip {
        return Ok(BlockKind::Skip(d));
    }
    let volume = match family {
        "TETRA" | "TET" => "TETRA",
        "HEX" | "HEXAHEDRON" => "HEX",
        "WEDGE" => "WEDGE",
        "PYRAMID" | "PYRA" => "PYRAMID",
        "NFACED" => {
            return Err("elem_type \"NFACED\" (polyhedra) is not supported".into());
        }
        _ => {
            return Err(format!(
                "elem_type {} is not an element type this reader knows; supported: {SUPPORTED}",
                q(elem_type)
            ))
        }
    };
    if !suffix.is_empty() && suffix.parse::<usize>().ok() != Some(nodes) {
        return Err(format!(
            "elem_type {} does not match its {nodes} nodes per element (num_nod_per_el)",
            q(elem_type)
        ));
    }
    let none: &'static [usize] = &[];
    let (vtk, order) = match (volume, nodes) {
        ("TETRA", 4) => (vtk::TETRA, none),
        ("TETRA", 10) => (vtk::QUADRATIC_TETRA, none),
        ("HEX", 8) => (vtk::HEXAHEDRON, none),
        ("HEX", 20) => (vtk::QUADRATIC_HEXAHEDRON, &HEX20[..]),
        ("HEX", 27) => (vtk::TRIQUADRATIC_HEXAHEDRON, &HEX27[..]),
        ("WEDGE", 6) => (vtk::WEDGE, none),
        ("WEDGE", 15) => (vtk::QUADRATIC_WEDGE, &WEDGE15[..]),
        ("PYRAMID", 5) => (vtk::PYRAMID, none),
        ("PYRAMID", 13) => (vtk::QUADRATIC_PYRAMID, none),
        _ => {
            return Err(format!(
            "elem_type {} with {nodes} nodes per element is not supported; supported: {SUPPORTED}",
            q(elem_type)
        ))
        }
    };
    Ok(BlockKind::Volume { vtk, order })
}

/// A block as read.
struct Block {
    /// 1-based position (the `k` of `connect{k}`).
    index: usize,
    /// Number of elements.
    elements: usize,
    /// Kept (volume) or skipped.
    kept: bool,
}

fn file_err(nc: &NcFile, message: impl Into<String>) -> Error {
    Error::parse(nc.path(), Location::None, message)
}

/// The values of variable `name` have the right count, or an error.
fn expect_len(nc: &NcFile, name: &str, got: usize, want: usize, what: &str) -> Result<()> {
    if got == want {
        Ok(())
    } else {
        Err(nc.err(name, format!("has {got} values; expected {want} ({what})")))
    }
}

fn read(mut nc: NcFile, opts: &ReadOptions) -> Result<RawMesh> {
    let n_nodes = nc.dim("num_nodes").unwrap_or(0);
    if n_nodes == 0 {
        return Err(file_err(
            &nc,
            "no nodes (the dimension num_nodes is missing); is this an Exodus II file?",
        ));
    }
    if u32::try_from(n_nodes).is_err() {
        return Err(file_err(
            &nc,
            format!("{n_nodes} nodes do not fit 32-bit node ids"),
        ));
    }
    let points = coordinates(&mut nc, n_nodes)?;
    let mut raw = RawMesh {
        points,
        ..Default::default()
    };
    let (blocks, block_ids) = element_blocks(&mut nc, n_nodes, &mut raw.cells, &mut raw.skipped)?;
    raw.cell_fields.push(RawField {
        name: BLOCK_FIELD.into(),
        components: 1,
        values: block_ids,
    });
    // Time steps.
    let n_steps = if nc.is_unlimited("time_step") {
        nc.num_records()
    } else {
        0
    };
    let Some(step) = pick(&nc, n_steps, opts)? else {
        return Ok(raw);
    };
    let times = if nc.has_var("time_whole") {
        let t = nc.read_f64("time_whole")?;
        expect_len(&nc, "time_whole", t.len(), n_steps, "one per time step")?;
        t
    } else {
        (0..n_steps).map(|i| i as f64).collect()
    };
    raw.time_step = Some(StepInfo { index: step, times });
    raw.point_fields = nodal_variables(&mut nc, n_nodes, step)?;
    let cells = raw.cells.len();
    raw.cell_fields
        .extend(element_variables(&mut nc, &blocks, cells, step)?);
    Ok(raw)
}

/// The step to read among `n_steps`, `None` when there are none.
fn pick(nc: &NcFile, n_steps: usize, opts: &ReadOptions) -> Result<Option<usize>> {
    if n_steps == 0 {
        return match opts.time_step {
            Some(i) => Err(file_err(
                nc,
                format!("time step {i} asked for, but the file has no time steps"),
            )),
            None => Ok(None),
        };
    }
    opts.pick_step(n_steps)
        .map(Some)
        .map_err(|m| file_err(nc, m))
}

fn coordinates(nc: &mut NcFile, n: usize) -> Result<Vec<[f64; 3]>> {
    const AXES: [&str; 3] = ["coordx", "coordy", "coordz"];
    let num_dim = match nc.dim("num_dim") {
        Some(d @ 1..=3) => d,
        Some(d) => {
            return Err(file_err(
                nc,
                format!("the dimension num_dim is {d}; expected 1, 2 or 3"),
            ))
        }
        None if nc.has_var("coord") => nc.shape("coord").map_or(3, |s| s.0.len().clamp(1, 3)),
        None => AXES.iter().filter(|a| nc.has_var(a)).count().max(1),
    };
    // The coordinate variables hold `n` values each (so `n` is bounded by the file) before
    // the points are allocated.
    let combined = !nc.has_var("coordx") && nc.has_var("coord");
    if combined {
        let count = nc.count("coord");
        expect_len(
            nc,
            "coord",
            count,
            num_dim.saturating_mul(n),
            "num_dim × num_nodes",
        )?;
    } else if nc.has_var("coordx") {
        for name in AXES.iter().take(num_dim) {
            if !nc.has_var(name) {
                return Err(file_err(
                    nc,
                    format!("missing coordinates: no variable {name} (num_dim is {num_dim})"),
                ));
            }
            let count = nc.count(name);
            expect_len(nc, name, count, n, "num_nodes")?;
        }
    } else {
        return Err(file_err(
            nc,
            "no coordinates: expected the variables coordx, coordy, coordz (or coord)",
        ));
    }
    crate::base::budget::check_items(|| format!("{n} nodes"), n as u128, 24)?;
    let mut pts = vec![[0.0f64; 3]; n];
    if !combined {
        for (k, name) in AXES.iter().enumerate().take(num_dim) {
            let v = nc.read_f64(name)?;
            for (p, x) in pts.iter_mut().zip(v) {
                p[k] = x;
            }
        }
    } else {
        let v = nc.read_f64("coord")?;
        for (k, axis) in v.chunks_exact(n).enumerate() {
            for (p, &x) in pts.iter_mut().zip(axis) {
                p[k] = x;
            }
        }
    }
    Ok(pts)
}

/// Reads the element blocks into `cells` (volume blocks) and `skipped`; returns the blocks
/// and the block id of every kept cell.
fn element_blocks(
    nc: &mut NcFile,
    n_nodes: usize,
    cells: &mut Cells,
    skipped: &mut Skipped,
) -> Result<(Vec<Block>, Vec<f64>)> {
    let n_blk = nc.dim("num_el_blk").unwrap_or(0);
    let ids = if nc.has_var("eb_prop1") {
        let v = nc.read_ints("eb_prop1")?;
        expect_len(nc, "eb_prop1", v.len(), n_blk, "num_el_blk")?;
        Some(v)
    } else {
        None
    };
    // The blocks with a connectivity variable, in order (not a loop over a claimed count).
    let mut present = Vec::new();
    for name in nc.var_names() {
        let Some(k) = name
            .strip_prefix("connect")
            .and_then(|s| s.parse::<usize>().ok())
            .filter(|k| format!("connect{k}") == name)
        else {
            continue;
        };
        if k == 0 || k > n_blk {
            return Err(nc.err(
                &name,
                format!("is block {k}, but num_el_blk is {n_blk} (blocks 1..={n_blk})"),
            ));
        }
        present.push(k);
    }
    present.sort_unstable();
    for d in nc.dim_names() {
        let Some(k) = d
            .strip_prefix("num_el_in_blk")
            .and_then(|s| s.parse::<usize>().ok())
        else {
            continue;
        };
        if nc.dim(&d).unwrap_or(0) > 0 && present.binary_search(&k).is_err() {
            return Err(file_err(
                nc,
                format!(
                    "block {k} has {} elements ({}) but no variable connect{k}",
                    nc.dim(&d).unwrap_or(0),
                    short(&d)
                ),
            ));
        }
    }
    let mut blocks = Vec::with_capacity(present.len());
    let mut block_ids = Vec::new();
    for k in present {
        let name = format!("connect{k}");
        let shape = nc.shape(&name);
        let (n_el, n_per) = match shape {
            Some((s, false)) if s.len() == 2 => (s[0], s[1]),
            _ => {
                return Err(nc.err(
                    &name,
                    format!("expected the dimensions (num_el_in_blk{k}, num_nod_per_el{k})"),
                ))
            }
        };
        let elem_type = nc
            .attr_text(&name, "elem_type")
            .ok_or_else(|| nc.err(&name, "has no elem_type attribute"))?;
        let kind = classify(&elem_type, n_per).map_err(|m| nc.err(&name, m))?;
        let id = ids.as_ref().map_or(k as i64, |v| v[k - 1]);
        match kind {
            BlockKind::Skip(dim) => {
                match dim {
                    0 => skipped.points += n_el,
                    1 => skipped.lines += n_el,
                    _ => skipped.surfaces += n_el,
                }
                blocks.push(Block {
                    index: k,
                    elements: n_el,
                    kept: false,
                });
            }
            BlockKind::Volume { vtk, order } => {
                crate::base::budget::check_items(
                    || format!("block {k} ({n_el} elements of {n_per} nodes)"),
                    n_el as u128,
                    (n_per as u128) * 4 + 24,
                )?;
                let conn = nc.read_ints(&name)?;
                let mut ids = vec![0u32; n_per];
                for (e, c) in conn.chunks_exact(n_per).enumerate() {
                    for (i, slot) in ids.iter_mut().enumerate() {
                        let o = order.get(i).copied().unwrap_or(i);
                        let v = c[o];
                        if v < 1 || v as u64 > n_nodes as u64 {
                            return Err(nc.err(
                                &name,
                                format!(
                                    "element {} node {} has id {v}; node ids go from 1 to {n_nodes} (num_nodes)",
                                    e + 1,
                                    o + 1
                                ),
                            ));
                        }
                        *slot = (v - 1) as u32;
                    }
                    cells.push(CellKind::from_vtk(vtk), &ids);
                }
                block_ids.resize(block_ids.len() + n_el, id as f64);
                blocks.push(Block {
                    index: k,
                    elements: n_el,
                    kept: true,
                });
            }
        }
    }
    Ok((blocks, block_ids))
}

/// The names of the variables in character array `var` (`None` when it is missing).
fn names(nc: &mut NcFile, var: &str, n: usize) -> Result<Option<Vec<String>>> {
    if !nc.has_var(var) {
        return Ok(None);
    }
    let width = match nc.shape(var) {
        Some((s, false)) if s.len() == 2 && s[0] == n && s[1] > 0 => s[1],
        _ => {
            return Err(nc.err(
                var,
                format!("expected {n} names (dimensions (number of variables, len_name))"),
            ))
        }
    };
    let b = nc.read_chars(var)?;
    Ok(Some(b.chunks_exact(width).map(fixed_text).collect()))
}

/// The name of variable `i` (0-based): from `names`, else `{prefix}_{i + 1}`.
fn name_of(names: &Option<Vec<String>>, i: usize, prefix: &str) -> String {
    names
        .as_ref()
        .and_then(|v| v.get(i))
        .filter(|s| !s.is_empty())
        .cloned()
        .unwrap_or_else(|| format!("{prefix}_{}", i + 1))
}

/// A record variable's values per step: its shape without the record dimension.
fn record_shape(nc: &NcFile, var: &str) -> Result<Vec<usize>> {
    match nc.shape(var) {
        Some((s, true)) => Ok(s),
        Some(_) => Err(nc.err(
            var,
            "is not a time-step variable (its first dimension is not time_step)",
        )),
        None => Err(nc.err(var, "is missing")),
    }
}

fn nodal_variables(nc: &mut NcFile, n_nodes: usize, step: usize) -> Result<Vec<RawField>> {
    let n = nc.dim("num_nod_var").unwrap_or(0);
    if n == 0 {
        return Ok(Vec::new());
    }
    let names = names(nc, "name_nod_var", n)?;
    let mut out = Vec::new();
    if !nc.has_var("vals_nod_var1") && nc.has_var("vals_nod_var") {
        let var = "vals_nod_var";
        let s = record_shape(nc, var)?;
        if s != [n, n_nodes] {
            return Err(nc.err(
                var,
                "expected the dimensions (time_step, num_nod_var, num_nodes)",
            ));
        }
        let all = nc.read_record_f64(var, step)?;
        for (i, v) in all.chunks_exact(n_nodes).enumerate() {
            out.push(RawField {
                name: name_of(&names, i, "nodal"),
                components: 1,
                values: v.to_vec(),
            });
        }
        return Ok(out);
    }
    for i in 0..n {
        let var = format!("vals_nod_var{}", i + 1);
        if !nc.has_var(&var) {
            return Err(file_err(
                nc,
                format!(
                    "nodal variable {} ({}) has no values: no variable {var} (num_nod_var is {n})",
                    i + 1,
                    q(&name_of(&names, i, "nodal"))
                ),
            ));
        }
        let s = record_shape(nc, &var)?;
        let components = match s[..] {
            [m] if m == n_nodes => 1,
            [m, k] if m == n_nodes && k > 0 => k,
            _ => {
                return Err(nc.err(
                    &var,
                    format!(
                        "expected the dimensions (time_step, num_nodes) with num_nodes = {n_nodes}"
                    ),
                ))
            }
        };
        let values = nc.read_record_f64(&var, step)?;
        out.push(RawField {
            name: name_of(&names, i, "nodal"),
            components,
            values,
        });
    }
    Ok(out)
}

/// A kept block and where its cells start among the kept cells.
struct KeptBlock<'b> {
    block: &'b Block,
    start: usize,
}

/// `vals_elem_var{v}eb{b}` as (v, b), both 1-based, when `name` is exactly that.
fn elem_var_name(name: &str) -> Option<(usize, usize)> {
    let rest = name.strip_prefix("vals_elem_var")?;
    let (v, b) = rest.split_once("eb")?;
    let (v, b) = (v.parse::<usize>().ok()?, b.parse::<usize>().ok()?);
    (format!("vals_elem_var{v}eb{b}") == name).then_some((v, b))
}

/// For each element variable (0-based), the kept blocks holding it, in block order: from
/// the truth table, else from the `vals_elem_var{v}eb{b}` variables present. Linear in
/// the table or in the variables.
fn holders<'b>(
    nc: &NcFile,
    kept: &[KeptBlock<'b>],
    table: Option<&[i64]>,
    n: usize,
) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new(); n];
    match table {
        Some(t) => {
            for (k, kb) in kept.iter().enumerate() {
                for (v, slot) in out.iter_mut().enumerate() {
                    super::work::step();
                    if t[(kb.block.index - 1) * n + v] != 0 {
                        slot.push(k);
                    }
                }
            }
        }
        None => {
            let by_index: std::collections::HashMap<usize, usize> = kept
                .iter()
                .enumerate()
                .map(|(k, kb)| (kb.block.index, k))
                .collect();
            for name in nc.var_names() {
                super::work::step();
                let Some((v, b)) = elem_var_name(&name) else {
                    continue;
                };
                if let (Some(slot), Some(&k)) = (out.get_mut(v.wrapping_sub(1)), by_index.get(&b)) {
                    slot.push(k);
                }
            }
            for slot in &mut out {
                slot.sort_unstable();
                slot.dedup();
            }
        }
    }
    out
}

fn element_variables(
    nc: &mut NcFile,
    blocks: &[Block],
    n_cells: usize,
    step: usize,
) -> Result<Vec<RawField>> {
    let n = nc.dim("num_elem_var").unwrap_or(0);
    if n == 0 {
        return Ok(Vec::new());
    }
    let n_blk = nc.dim("num_el_blk").unwrap_or(0);
    let names = names(nc, "name_elem_var", n)?;
    let table = if nc.has_var("elem_var_tab") {
        let t = nc.read_ints("elem_var_tab")?;
        expect_len(
            nc,
            "elem_var_tab",
            t.len(),
            n_blk.saturating_mul(n),
            "num_el_blk × num_elem_var",
        )?;
        Some(t)
    } else {
        None
    };
    if names.is_none() && table.is_none() && n > nc.num_vars() {
        return Err(file_err(
            nc,
            format!(
                "num_elem_var is {n}, but the file has only {} variables and no name_elem_var",
                nc.num_vars()
            ),
        ));
    }
    let mut kept = Vec::new();
    let mut start = 0;
    for b in blocks.iter().filter(|b| b.kept) {
        kept.push(KeptBlock { block: b, start });
        start += b.elements;
    }
    if kept.is_empty() {
        return Ok(Vec::new());
    }
    // One list per variable (with `num_el_blk` 0 the empty table bounds nothing).
    crate::base::budget::check_items(|| format!("{n} element variables"), n as u128, 24)?;
    let holders = holders(nc, &kept, table.as_deref(), n);
    let mut out = Vec::new();
    for (v, held) in holders.iter().enumerate() {
        if held.is_empty() {
            continue;
        }
        crate::base::budget::check_items(
            || format!("element variable {}", v + 1),
            n_cells as u128,
            8,
        )?;
        let mut values = vec![f64::NAN; n_cells];
        for kb in held.iter().map(|&k| &kept[k]) {
            let b = kb.block;
            let var = format!("vals_elem_var{}eb{}", v + 1, b.index);
            if !nc.has_var(&var) {
                return Err(file_err(
                    nc,
                    format!(
                        "elem_var_tab gives block {} element variable {} ({}), but there is no variable {var}",
                        b.index,
                        v + 1,
                        q(&name_of(&names, v, "element"))
                    ),
                ));
            }
            let s = record_shape(nc, &var)?;
            if s != [b.elements] {
                return Err(nc.err(
                    &var,
                    format!(
                        "expected the dimensions (time_step, num_el_in_blk{}) with {} elements",
                        b.index, b.elements
                    ),
                ));
            }
            let x = nc.read_record_f64(&var, step)?;
            values[kb.start..kb.start + b.elements].copy_from_slice(&x);
        }
        out.push(RawField {
            name: name_of(&names, v, "element"),
            components: 1,
            values,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_types_map_to_vtk_cells_or_are_skipped() {
        let vol = |t: &str, n| match classify(t, n) {
            Ok(BlockKind::Volume { vtk, .. }) => vtk,
            other => panic!("{t} {n}: {other:?}"),
        };
        assert_eq!(vol("TETRA", 4), vtk::TETRA);
        assert_eq!(vol("tet4", 4), vtk::TETRA);
        assert_eq!(vol("TETRA", 10), vtk::QUADRATIC_TETRA);
        assert_eq!(vol("TET10", 10), vtk::QUADRATIC_TETRA);
        assert_eq!(vol("HEX", 8), vtk::HEXAHEDRON);
        assert_eq!(vol("HEXAHEDRON", 8), vtk::HEXAHEDRON);
        assert_eq!(vol("HEX20", 20), vtk::QUADRATIC_HEXAHEDRON);
        assert_eq!(vol("HEX27", 27), vtk::TRIQUADRATIC_HEXAHEDRON);
        assert_eq!(vol("WEDGE", 6), vtk::WEDGE);
        assert_eq!(vol("WEDGE15", 15), vtk::QUADRATIC_WEDGE);
        assert_eq!(vol("PYRAMID5", 5), vtk::PYRAMID);
        assert_eq!(vol("PYRAMID13", 13), vtk::QUADRATIC_PYRAMID);
        for (t, d) in [
            ("SHELL4", 2),
            ("QUAD", 2),
            ("TRI3", 2),
            ("BAR2", 1),
            ("SPHERE", 0),
        ] {
            assert_eq!(classify(t, 4), Ok(BlockKind::Skip(d)), "{t}");
        }
        assert!(classify("HEX8", 20)
            .unwrap_err()
            .contains("does not match its 20 nodes"));
        assert!(classify("TETRA14", 14)
            .unwrap_err()
            .contains("not supported"));
        assert!(classify("FOO", 4)
            .unwrap_err()
            .contains("\"FOO\" is not an element type"));
        assert!(classify("NFACED", 0).unwrap_err().contains("polyhedra"));
    }

    #[test]
    fn the_orders_are_permutations() {
        for o in [&HEX20[..], &HEX27[..], &WEDGE15[..]] {
            let mut s = o.to_vec();
            s.sort_unstable();
            assert_eq!(s, (0..o.len()).collect::<Vec<_>>());
        }
    }
}
