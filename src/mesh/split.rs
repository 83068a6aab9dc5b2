//! From the input's cells to the mesh's tets, and back for fields: [`split_cells`] turns a
//! cell list into tets (with [`super::cells::tetrahedralize`]) and adds the points some
//! cells need; [`InputMap`] remembers what the input looked like, so that fields given on
//! the input's points and cells (a reader's, or a solver's next time step) become the
//! mesh's ([`super::Mesh::set_input_fields`]).

use std::sync::Arc;

use glam::DVec3;

use super::raw::{CellKind, Cells};
use super::{cells, geometry, MeshReport};
use crate::base::error::{Error, Result};

/// Points added inside cells: point `n + k` (after the input's `n`) sits at the mean of
/// the input points `ids[offsets[k]..offsets[k + 1]]`, with the mean of their values.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct AddedPoints {
    offsets: Vec<usize>,
    ids: Vec<u32>,
}

impl AddedPoints {
    fn new(lists: Vec<Vec<u32>>) -> AddedPoints {
        let mut offsets = Vec::with_capacity(lists.len() + 1);
        let mut ids = Vec::new();
        offsets.push(0);
        for l in lists {
            ids.extend(l);
            offsets.push(ids.len());
        }
        AddedPoints { offsets, ids }
    }

    /// How many points were added.
    pub(crate) fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    fn each(&self) -> impl Iterator<Item = &[u32]> + '_ {
        self.offsets.windows(2).map(|w| &self.ids[w[0]..w[1]])
    }

    /// Append the added points' values (means) to `values`, `c` per point, which holds the
    /// input points' values.
    pub(crate) fn extend_values(&self, values: &mut Vec<f64>, c: usize) {
        values.reserve(self.len() * c);
        for ids in self.each() {
            let w = 1.0 / ids.len() as f64;
            for k in 0..c {
                let v: f64 = ids.iter().map(|&i| values[i as usize * c + k]).sum();
                values.push(v * w);
            }
        }
    }
}

/// What the input looked like: its counts and the points the split added.
#[derive(Debug, Clone, Default)]
pub(crate) struct InputMap {
    /// Points of the input.
    pub(crate) n_points: usize,
    /// Cells of the input.
    pub(crate) n_cells: usize,
    /// Points the split added after the input's.
    pub(crate) added: Option<Arc<AddedPoints>>,
}

impl InputMap {
    /// The input of a mesh built from tets: every point and tet is the input's.
    pub(crate) fn of_tets(n_points: usize, n_tets: usize) -> InputMap {
        InputMap {
            n_points,
            n_cells: n_tets,
            added: None,
        }
    }
}

/// The tets of a cell list and what [`InputMap`] needs.
pub(crate) struct SplitCells {
    /// The tets (added points numbered after the input's).
    pub(crate) tets: Vec<[u32; 4]>,
    /// The input cell of each tet, when not all cells were tets.
    pub(crate) cell_of_tet: Option<Arc<Vec<u32>>>,
    /// The input's counts and the added points.
    pub(crate) input: InputMap,
    /// Points the input cells list but the tets do not use ([`MeshReport::unused_cell_nodes`]).
    pub(crate) unused_cell_nodes: usize,
}

impl SplitCells {
    /// Move the count of cell nodes the split left out from `unused_points` to
    /// `unused_cell_nodes`.
    pub(crate) fn correct(&self, report: &mut MeshReport) {
        report.unused_points = report.unused_points.saturating_sub(self.unused_cell_nodes);
        report.unused_cell_nodes = self.unused_cell_nodes;
    }
}

/// Split cells into tets ([`cells::tetrahedralize`]): the points added inside cells are
/// appended to `points`; the tets of non-tet cells are oriented positively (so that the
/// mesh's re-orientation count is about the input's own tets). `skipped` (the lower-
/// dimensional cells the reader left out) explains a mesh without volume cells.
pub(crate) fn split_cells(
    cells: Cells,
    points: &mut Vec<[f64; 3]>,
    skipped: &super::raw::Skipped,
) -> Result<SplitCells> {
    let n_cells = cells.len();
    if n_cells == 0 {
        if let Some(what) = skipped.describe_with_ghosts() {
            return Err(Error::Mesh(format!("the mesh has no volume cells: {what}")));
        }
    }
    let n_points = points.len();
    // Vertex ids must be in range before they index anything.
    if let Some((i, (_, ids))) = cells.iter().enumerate().find(|(_, (k, ids))| {
        *k != CellKind::Tetra && super::raw::vertex_ids(*k, ids).any(|v| v as usize >= n_points)
    }) {
        return Err(Error::Mesh(format!(
            "cell {i} has a vertex id out of range (the mesh has {n_points} points): {:?}",
            &ids[..ids.len().min(8)]
        )));
    }
    // Which points the cells list, and which cells are tets, before the cells go.
    let mixed = cells.tets().is_none();
    let mut referenced = Vec::new();
    let mut is_tet_cell = Vec::new();
    if mixed {
        referenced = vec![false; n_points];
        for (k, ids) in cells.iter() {
            for v in super::raw::vertex_ids(k, ids) {
                referenced[v as usize] = true;
            }
            is_tet_cell.push(k == CellKind::Tetra);
        }
    }
    let mut t = cells::tetrahedralize(cells, points)?;
    if t.tets.is_empty() && n_cells > 0 {
        return Err(Error::Mesh(format!(
            "none of the {n_cells} cells gives a tetrahedron: every one is degenerate (its nodes collapse onto fewer than 4 distinct points)"
        )));
    }
    let mut added = None;
    if !t.new_points.is_empty() {
        crate::base::budget::check_items(
            || format!("{} points added inside cells", t.new_points.len()),
            t.new_points.len() as u128,
            24 + 16,
        )?;
        let a = AddedPoints::new(std::mem::take(&mut t.new_points));
        for ids in a.each() {
            let w = 1.0 / ids.len() as f64;
            let mut p = [0.0; 3];
            for &v in ids {
                for k in 0..3 {
                    p[k] += points[v as usize][k] * w;
                }
            }
            points.push(p);
        }
        added = Some(Arc::new(a));
    }
    let mut unused_cell_nodes = 0;
    if mixed {
        if let Some(map) = &t.cell_of_tet {
            for (tet, &c) in t.tets.iter_mut().zip(map) {
                let p = tet.map(|v| DVec3::from_array(points[v as usize]));
                if !is_tet_cell[c as usize] && geometry::orientation(p) < 0 {
                    tet.swap(2, 3);
                }
            }
        }
        for tet in &t.tets {
            for &v in tet {
                if let Some(r) = referenced.get_mut(v as usize) {
                    *r = false;
                }
            }
        }
        unused_cell_nodes = referenced.iter().filter(|&&r| r).count();
    }
    Ok(SplitCells {
        tets: t.tets,
        cell_of_tet: t.cell_of_tet.map(Arc::new),
        input: InputMap {
            n_points,
            n_cells,
            added,
        },
        unused_cell_nodes,
    })
}
