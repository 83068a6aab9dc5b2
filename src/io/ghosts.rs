//! VTK ghost cells and points (`vtkGhostType` arrays, the flags of VTK's
//! `vtkDataSetAttributes`): parallel writers repeat a layer of each neighbour's cells in
//! every piece, flagged as duplicates. Every VTK reader (`.vtu` pieces, legacy `.vtk`, and
//! through them `.pvtu` and `.pvd`) drops them here, so that each cell is rendered once.

use super::RawMesh;
use crate::mesh::raw::vertex_ids;

/// The name of VTK's ghost arrays (cell and point data).
pub const GHOST_ARRAY: &str = "vtkGhostType";

/// Cell flag: the cell is a copy of a cell another piece owns.
pub const DUPLICATE_CELL: u8 = 1;

/// Cell flag: the cell keeps the mesh connected but its values are not data (ParaView
/// does not show it).
pub const HIDDEN_CELL: u8 = 32;

/// Point flag: the point is blanked; structured grids (`.vts`, `.vtr`, `.vti` read as
/// meshes) do not show the cells that use it.
pub const HIDDEN_POINT: u8 = 2;

/// Cells with any of these flags are dropped.
const DROPPED_CELL: u8 = DUPLICATE_CELL | HIDDEN_CELL;

/// Drop the ghost cells of `m` (a cell `vtkGhostType` with [`DUPLICATE_CELL`] or
/// [`HIDDEN_CELL`]) with their cell data, counted in `m.skipped.ghosts`; then the points only
/// those cells used (points ghosts are, as `DUPLICATEPOINT`) with their point data. The
/// `vtkGhostType` arrays are not fields and are removed. A ghost array of the wrong length
/// (the reader has checked it) drops nothing.
pub(crate) fn drop_ghosts(m: &mut RawMesh) {
    m.point_fields.retain(|f| f.name != GHOST_ARRAY);
    let flags = m
        .cell_fields
        .iter()
        .find(|f| f.name == GHOST_ARRAY && f.components == 1)
        .map(|f| f.values.clone());
    m.cell_fields.retain(|f| f.name != GHOST_ARRAY);
    let Some(flags) = flags.filter(|f| f.len() == m.cells.len()) else {
        return;
    };
    let keep: Vec<bool> = flags
        .iter()
        .map(|&v| (v as i64 as u8) & DROPPED_CELL == 0)
        .collect();
    let dropped = keep.iter().filter(|&&k| !k).count();
    if dropped == 0 {
        return;
    }
    let kept: Vec<usize> = (0..keep.len()).filter(|&i| keep[i]).collect();
    for f in m.cell_fields.iter_mut() {
        f.values = super::keep_cells(&f.values, f.components, &kept);
    }
    let orphans = orphaned_points(m, &keep);
    m.cells.retain_indices(|i| keep[i]);
    m.skipped.ghosts += dropped;
    if orphans.iter().any(|&o| o) {
        remove_points(m, &orphans);
    }
}

/// For each point: whether cells dropped (`keep[c]` false) use it and no kept cell does.
fn orphaned_points(m: &RawMesh, keep: &[bool]) -> Vec<bool> {
    let n = m.points.len();
    let (mut by_kept, mut by_dropped) = (vec![false; n], vec![false; n]);
    for ((kind, ids), &k) in m.cells.iter().zip(keep) {
        let used = if k { &mut by_kept } else { &mut by_dropped };
        for v in vertex_ids(kind, ids) {
            if let Some(u) = used.get_mut(v as usize) {
                *u = true;
            }
        }
    }
    by_dropped
        .iter()
        .zip(&by_kept)
        .map(|(&d, &k)| d && !k)
        .collect()
}

/// Remove the points `remove` marks (no remaining cell uses them), renumbering the cells
/// and keeping the point data of the others.
fn remove_points(m: &mut RawMesh, remove: &[bool]) {
    let mut new_id = vec![u32::MAX; m.points.len()];
    let mut next = 0u32;
    for (i, id) in new_id.iter_mut().enumerate() {
        if !remove[i] {
            *id = next;
            next += 1;
        }
    }
    let kept: Vec<usize> = (0..remove.len()).filter(|&i| !remove[i]).collect();
    m.points = kept.iter().map(|&i| m.points[i]).collect();
    for f in m.point_fields.iter_mut() {
        f.values = super::keep_cells(&f.values, f.components, &kept);
    }
    m.cells
        .map_vertex_ids(|v| new_id.get(v as usize).copied().unwrap_or(v));
}

/// Blank (flag [`HIDDEN_CELL`] in the cell `vtkGhostType`, added when absent) every cell of
/// `m` using a point that the point `vtkGhostType` flags [`HIDDEN_POINT`], as VTK's
/// structured grids blank cells by their points; [`drop_ghosts`] then drops them. An array
/// of the wrong length (the reader has checked it) hides nothing.
pub(crate) fn hide_cells_of_hidden_points(m: &mut RawMesh) {
    let n = m.points.len();
    let mut hidden = vec![false; n];
    let mut any = false;
    for f in &m.point_fields {
        if f.name != GHOST_ARRAY || f.components != 1 || f.values.len() != n {
            continue;
        }
        for (h, &v) in hidden.iter_mut().zip(&f.values) {
            if (v as i64 as u8) & HIDDEN_POINT != 0 {
                *h = true;
                any = true;
            }
        }
    }
    if !any {
        return;
    }
    let nc = m.cells.len();
    let pos = m
        .cell_fields
        .iter()
        .position(|f| f.name == GHOST_ARRAY && f.components == 1 && f.values.len() == nc);
    let pos = match pos {
        Some(p) => p,
        None => {
            m.cell_fields.retain(|f| f.name != GHOST_ARRAY);
            m.cell_fields.push(super::RawField {
                name: GHOST_ARRAY.into(),
                components: 1,
                values: vec![0.0; nc],
            });
            m.cell_fields.len() - 1
        }
    };
    let flags = &mut m.cell_fields[pos].values;
    for (c, (kind, ids)) in m.cells.iter().enumerate() {
        if vertex_ids(kind, ids).any(|v| hidden.get(v as usize) == Some(&true)) {
            flags[c] = f64::from((flags[c] as i64 as u8) | HIDDEN_CELL);
        }
    }
}
