//! The tetrahedral mesh: positions, tets, fields, face adjacency and boundary (the entry
//! structures over the boundary are built by `traverse` on first use, [`Derived`]).
//!
//! [`Mesh::from_arrays`] validates on arrival: indices out of range, repeated vertex ids in a
//! tet, NaN/Inf coordinates and faces shared by three or more tets are errors naming the
//! count and the first offending ids. Inverted tets are re-oriented (vertices 2 and 3
//! swapped) and counted. Zero- and near-zero-volume tets are kept, counted and reported in
//! [`MeshReport`]; the walk passes through them correctly.

pub mod cells;
pub mod conformity;
mod convexity;
pub(crate) mod field;
pub mod generate;
pub mod geometry;
pub mod gradient;
pub mod quality;
pub mod raw;
pub mod reorder;
mod sanity;
mod split;
pub(crate) mod topology;

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use crate::base::error::{Error, Result};
use crate::base::text::num;
pub use field::{Association, Component, Field, NonFinite};

/// The input a mesh was built from, in counts ([`Mesh::input_counts`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputCounts {
    /// Points of the input (fields on points have this many tuples).
    pub points: usize,
    /// Cells of the input (fields on cells have this many tuples).
    pub cells: usize,
    /// Points the split added inside cells (after the input's).
    pub added_points: usize,
}
use raw::RawMesh;
use reorder::Reordering;
pub use topology::{
    build_adjacency, component_labels, count_components, face_key, Adjacency, ComponentLabels,
    FaceRef, NonManifold, BOUNDARY, FACE_VERTS,
};

/// A coordinate or field value type accepted by the in-memory builders (`f32` or `f64`).
pub trait Real: Copy + Send + Sync {
    /// Widen to `f64`.
    fn to_f64(self) -> f64;
}
impl Real for f32 {
    fn to_f64(self) -> f64 {
        self as f64
    }
}
impl Real for f64 {
    fn to_f64(self) -> f64 {
        self
    }
}

/// Relative threshold for "near-zero volume": `|V| < NEAR_ZERO_REL * mean |V|`.
pub const NEAR_ZERO_REL: f64 = 1e-6;

/// What validation found and fixed, and how long setup took.
#[derive(Debug, Clone, Default)]
pub struct MeshReport {
    /// Tets given with negative orientation, re-oriented on load.
    pub inverted_fixed: usize,
    /// Tets of exactly zero volume (exact predicate). Kept in the topology.
    pub zero_volume: usize,
    /// Tets with `0 < |V| < NEAR_ZERO_REL * mean |V|` (slivers). Kept in the topology.
    pub near_zero_volume: usize,
    /// First zero- or near-zero-volume tet (smallest input id), if any.
    pub first_degenerate: Option<u32>,
    /// Interior faces whose two tets induce the same orientation on it (folded or
    /// overlapping cells); 0 on a valid mesh.
    pub inconsistent_faces: usize,
    /// Points used by no tet (and by no input cell: see `unused_cell_nodes`).
    pub unused_points: usize,
    /// Points that input cells list but their tets do not use: the face and centre nodes
    /// of 27-node hexahedra, 18-node wedges and the like, and the inner nodes of Lagrange
    /// cells, which the piecewise-linear split leaves out. Expected; no warning.
    pub unused_cell_nodes: usize,
    /// Smallest and largest tet volume (world units³).
    pub volume_range: (f64, f64),
    /// Sum of tet volumes.
    pub total_volume: f64,
    /// Seconds spent validating and orienting.
    pub validate_s: f64,
    /// Seconds spent building the face adjacency.
    pub adjacency_s: f64,
    /// Boundary faces lying against another boundary face (see [`conformity`]): interior
    /// faces that the cells on their two sides split differently (a non-conforming mesh).
    /// Rays leave the mesh through each and re-enter through the face behind it, as
    /// through a gap; 0 on a conforming mesh.
    pub nonconforming_faces: usize,
    /// Seconds spent looking for non-conforming faces.
    pub conformity_s: f64,
    /// Seconds spent testing convexity.
    pub convexity_s: f64,
    /// Seconds spent putting points and tets in Morton order
    /// ([`Mesh::from_raw_reordered`]; 0 otherwise).
    pub reorder_s: f64,
}

impl MeshReport {
    /// Human-readable warnings (empty when the mesh is clean).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.inverted_fixed > 0 {
            w.push(format!("{} inverted tets re-oriented", self.inverted_fixed));
        }
        if self.zero_volume + self.near_zero_volume > 0 {
            w.push(format!(
                "{} zero-volume and {} near-zero-volume tets (|V| < {:e} x mean volume), first tet {}; kept, rays pass through them",
                self.zero_volume,
                self.near_zero_volume,
                NEAR_ZERO_REL,
                self.first_degenerate.unwrap_or(0)
            ));
        }
        if self.inconsistent_faces > 0 {
            w.push(format!(
                "{} interior faces have inconsistently oriented tets on both sides (folded or overlapping cells)",
                self.inconsistent_faces
            ));
        }
        if self.unused_points > 0 {
            w.push(format!("{} points are used by no tet", self.unused_points));
        }
        w
    }

    /// Remarks on what the mesh is that change nothing in how it renders (empty when there
    /// are none): its non-conforming faces.
    pub fn notes(&self) -> Vec<String> {
        let mut n = Vec::new();
        if self.nonconforming_faces > 0 {
            n.push(format!(
                "{} interior faces are not shared by their neighbours (non-conforming mesh: the cells on either side split them differently); rays cross them as gaps",
                self.nonconforming_faces
            ));
        }
        n
    }
}

/// The point field (1 everywhere) that [`crate::io::load_mesh`] gives a mesh without fields,
/// and the field a default scene names then, so that the shape still shows.
pub const CONSTANT_FIELD: &str = "constant";

/// A validated tetrahedral mesh: points, tets, face adjacency, fields, what validation
/// found, and the ids the input gave its points and cells. Acceleration structures for
/// rays are not its business: [`crate::traverse`] builds them on first use and keeps them
/// in [`Mesh::derived`].
#[derive(Debug, Clone)]
pub struct Mesh {
    points: Vec<DVec3>,
    tets: Vec<[u32; 4]>,
    adjacency: Adjacency,
    fields: Vec<Field>,
    report: MeshReport,
    bounds: (DVec3, DVec3),
    convex: bool,
    /// The Morton reordering, when the mesh was stored reordered.
    reordering: Option<Arc<Reordering>>,
    /// Input cell of each tet (in input tet order), when the input's cells were not all tets.
    cell_of_tet: Option<Arc<Vec<u32>>>,
    /// The input's counts and the points added inside cells.
    input: split::InputMap,
    /// The field the input declared as its active scalars ([`Mesh::active_scalars`]).
    active_scalars: Option<String>,
    derived: Arc<Derived>,
}

/// Structures that other modules derive from a mesh's topology (the entry BVH of
/// [`crate::traverse`]): built on first use, one per type, and shared by clones of the mesh.
/// The mesh knows neither their types nor how to build them; its topology never changes
/// after construction, so they never go stale (fields may change: nothing here depends on
/// them).
#[derive(Default)]
pub struct Derived {
    slots: std::sync::Mutex<Vec<Arc<dyn std::any::Any + Send + Sync>>>,
}

impl std::fmt::Debug for Derived {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.slots.lock().map_or(0, |s| s.len());
        write!(f, "Derived({n} structures)")
    }
}

impl Mesh {
    /// Build a mesh from in-memory arrays (`f32` or `f64` coordinates, 0-based vertex ids).
    /// Validates, orients (either vertex order is accepted) and builds the face adjacency;
    /// the entry structures the walk needs are built on first use. No fields yet: add them
    /// with [`Mesh::add_point_field`] / [`Mesh::add_cell_field`] (replace one with the same
    /// name to swap a time step's values).
    ///
    /// ```
    /// use tetcast::Mesh;
    /// // Two tets sharing the face (1, 2, 3).
    /// let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0],
    ///               [1.0, 1.0, 1.0]];
    /// let mut mesh = Mesh::from_arrays(&points, &[[0, 1, 2, 3], [1, 2, 3, 4]])?;
    /// assert_eq!(mesh.adjacency().boundary.len(), 6); // 8 faces, one shared
    /// mesh.add_cell_field("pressure", 1, &[1.5, 2.5])?;
    /// assert!(Mesh::from_arrays(&points, &[[0, 1, 2, 9]]).is_err()); // vertex 9 is missing
    /// # Ok::<(), tetcast::Error>(())
    /// ```
    pub fn from_arrays<R: Real>(points: &[[R; 3]], tets: &[[u32; 4]]) -> Result<Mesh> {
        let pts: Vec<DVec3> = points
            .par_iter()
            .map(|p| DVec3::new(p[0].to_f64(), p[1].to_f64(), p[2].to_f64()))
            .collect();
        Self::build(pts, tets.to_vec())
    }

    /// Build a mesh from a reader's output, with its fields: cells are split into tets
    /// ([`cells::tetrahedralize`]; each tet inherits its cell's data), then validated.
    pub fn from_raw(raw: RawMesh) -> Result<Mesh> {
        let RawMesh {
            mut points,
            cells,
            point_fields,
            cell_fields,
            skipped,
            active_scalars,
            ..
        } = raw;
        let mut split = split::split_cells(cells, &mut points, &skipped)?;
        let pts = points.iter().map(|p| DVec3::from_array(*p)).collect();
        let mut mesh = Self::build(pts, std::mem::take(&mut split.tets))?;
        split.correct(&mut mesh.report);
        mesh.cell_of_tet = split.cell_of_tet.take();
        mesh.input = split.input;
        mesh.active_scalars = active_scalars;
        mesh.set_input_fields(point_fields, cell_fields)?;
        Ok(mesh)
    }

    /// Replace every field by fields given on the input's points and cells, as a reader
    /// gives them for the points and cells this mesh was built from (the next time step of
    /// a simulation, a series): values of points added inside cells are the means of their
    /// points', cell values go to every tet of the cell, and the mesh's reordering (if any)
    /// is applied. Topology and derived structures are kept. Lengths are checked against
    /// the input's counts; non-finite values are reported in input ids.
    pub fn set_input_fields(
        &mut self,
        point_fields: Vec<raw::RawField>,
        cell_fields: Vec<raw::RawField>,
    ) -> Result<()> {
        let mut pf = Vec::with_capacity(point_fields.len());
        let mut point_reports = Vec::with_capacity(point_fields.len());
        for f in point_fields {
            let (f, r) = self.to_mesh_order(f, Association::Point)?;
            pf.push(f);
            point_reports.push(r);
        }
        let mut cf = Vec::with_capacity(cell_fields.len());
        let mut cell_reports = Vec::with_capacity(cell_fields.len());
        for f in cell_fields {
            let (f, r) = self.to_mesh_order(f, Association::Cell)?;
            cf.push(f);
            cell_reports.push(r);
        }
        self.fields.clear();
        self.add_fields(pf, Association::Point, Some(point_reports))?;
        self.add_fields(cf, Association::Cell, Some(cell_reports))
    }

    /// Add or replace one field given on the input's points or cells (`values.len()` = input
    /// points or cells × `components`, in the input's order, as the caller built the mesh),
    /// mapped like [`Mesh::set_input_fields`] maps them; the other fields are kept. This is
    /// the call for bindings and solvers that keep their own numbering: it is right whether
    /// or not the mesh was reordered or split. Topology and derived structures are kept.
    pub fn set_input_field<R: Real>(
        &mut self,
        name: &str,
        association: Association,
        components: usize,
        values: &[R],
    ) -> Result<()> {
        let f = raw::RawField {
            name: name.to_string(),
            components,
            values: values.iter().map(|v| v.to_f64()).collect(),
        };
        let (f, report) = self.to_mesh_order(f, association)?;
        self.add_fields(vec![f], association, Some(vec![report]))
    }

    /// A field in input order → mesh order (added points' means, cells to their tets, the
    /// reordering), with its non-finite report in input ids.
    fn to_mesh_order(
        &self,
        mut f: raw::RawField,
        assoc: Association,
    ) -> Result<(raw::RawField, Option<NonFinite>)> {
        let count = match assoc {
            Association::Point => self.input.n_points,
            Association::Cell => self.input.n_cells,
        };
        let report = field::check_values(&f.name, assoc, count, f.components, &f.values)?;
        // A cell value goes to each of its cell's tets, a point value also to the points
        // added inside cells: the field can grow well past its input size.
        let tuples = match assoc {
            Association::Point => self.points.len(),
            Association::Cell => self.tets.len(),
        };
        crate::base::budget::check_items(
            || {
                format!(
                    "{assoc} field {} on {tuples} tuples",
                    crate::base::text::q(&f.name)
                )
            },
            tuples as u128 * f.components as u128,
            8,
        )?;
        match assoc {
            Association::Point => {
                if let Some(a) = &self.input.added {
                    a.extend_values(&mut f.values, f.components);
                }
                if let Some(r) = &self.reordering {
                    f.values = reorder::gather(&f.values, f.components, &r.point_old_of_new);
                }
            }
            Association::Cell => {
                if let Some(map) = &self.cell_of_tet {
                    f.values = reorder::gather(&f.values, f.components, map);
                }
                if let Some(r) = &self.reordering {
                    f.values = reorder::gather(&f.values, f.components, &r.tet_old_of_new);
                }
            }
        }
        Ok((f, report))
    }

    /// The number of points and cells of the input this mesh was built from (what
    /// [`Mesh::set_input_fields`] expects), and the points the split added.
    pub fn input_counts(&self) -> InputCounts {
        InputCounts {
            points: self.input.n_points,
            cells: self.input.n_cells,
            added_points: self.input.added.as_ref().map_or(0, |a| a.len()),
        }
    }

    /// The structure of type `T` derived from this mesh's topology, built by `build` the
    /// first time it is asked for (see [`Derived`]).
    pub fn derived<T: std::any::Any + Send + Sync>(
        &self,
        build: impl FnOnce(&Mesh) -> T,
    ) -> Arc<T> {
        let mut slots = match self.derived.slots.lock() {
            Ok(s) => s,
            Err(p) => p.into_inner(),
        };
        if let Some(found) = slots.iter().find_map(|s| s.clone().downcast::<T>().ok()) {
            return found;
        }
        let made = Arc::new(build(self));
        slots.push(made.clone());
        made
    }

    /// The Morton reordering the mesh is stored in, if any: input ids of points and tets.
    pub fn reordering(&self) -> Option<&Reordering> {
        self.reordering.as_deref()
    }

    /// The input's id of tet `t`: its position in the input's cell list (through the
    /// reordering and the cell decomposition, if any).
    pub fn input_cell(&self, t: u32) -> u32 {
        let t = self
            .reordering
            .as_ref()
            .map_or(t, |r| r.tet_old_of_new[t as usize]);
        self.cell_of_tet.as_ref().map_or(t, |c| c[t as usize])
    }

    /// The input's id of point `p` (through the reordering, if any).
    pub fn input_point(&self, p: u32) -> u32 {
        self.reordering
            .as_ref()
            .map_or(p, |r| r.point_old_of_new[p as usize])
    }

    /// Add many fields of one association at once (a reader's), in linear time: a later
    /// field of the same name replaces an earlier one, as [`Mesh::add_point_field`] does.
    /// `input_order` gives, per field, the non-finite report in input ids (after a
    /// reordering); without it the report is taken from the values given.
    pub(crate) fn add_fields(
        &mut self,
        fields: Vec<raw::RawField>,
        assoc: Association,
        input_order: Option<Vec<Option<NonFinite>>>,
    ) -> Result<()> {
        let count = match assoc {
            Association::Point => self.points.len(),
            Association::Cell => self.tets.len(),
        };
        let mut index: std::collections::HashMap<String, usize> = self
            .fields
            .iter()
            .enumerate()
            .filter(|(_, f)| f.association == assoc)
            .map(|(i, f)| (f.name.clone(), i))
            .collect();
        let mut reports = input_order.map(|v| v.into_iter());
        for f in fields {
            let mut non_finite =
                field::check_values(&f.name, assoc, count, f.components, &f.values)?;
            if let Some(r) = reports.as_mut() {
                non_finite = r.next().flatten();
            }
            let new = Field {
                name: f.name,
                association: assoc,
                components: f.components,
                values: f.values,
                non_finite,
            };
            match index.get(&new.name) {
                Some(&i) => self.fields[i] = new,
                None => {
                    index.insert(new.name.clone(), self.fields.len());
                    self.fields.push(new);
                }
            }
        }
        Ok(())
    }

    fn build(points: Vec<DVec3>, tets: Vec<[u32; 4]>) -> Result<Mesh> {
        let t0 = Instant::now();
        Self::check_input(&points, &tets)?;
        Self::build_checked(points, tets, t0, None)
    }

    /// The checks that need no topology, with input ids in the messages: counts, finite and
    /// exactly representable coordinates, vertex ids in range and not repeated in a tet.
    pub(crate) fn check_input(points: &[DVec3], tets: &[[u32; 4]]) -> Result<()> {
        if tets.is_empty() {
            return Err(Error::Mesh("the mesh has no tetrahedra".into()));
        }
        if points.len() > u32::MAX as usize - 1 {
            return Err(Error::Mesh(format!(
                "{} points: at most {} are supported",
                points.len(),
                u32::MAX - 1
            )));
        }
        if tets.len() >= 1 << 30 {
            return Err(Error::Mesh(format!(
                "{} tets: at most 2^30 - 1 are supported",
                tets.len()
            )));
        }
        // Orientation, volumes, adjacency sort keys, neighbours, boundary, BVH and the
        // reordering's copies: about 120 bytes per tet and 64 per point at the peak.
        crate::base::budget::check(
            || format!("a mesh of {} tets and {} points", tets.len(), points.len()),
            tets.len() as u128 * 120 + points.len() as u128 * 64,
        )?;
        let bad_pts: Vec<usize> = (0..points.len())
            .filter(|&i| !points[i].is_finite())
            .collect();
        if let Some(&i) = bad_pts.first() {
            return Err(Error::Mesh(format!(
                "{} points have NaN or infinite coordinates, first point {i} = ({}, {}, {})",
                bad_pts.len(),
                num(points[i].x),
                num(points[i].y),
                num(points[i].z)
            )));
        }
        let extreme: Vec<usize> = (0..points.len())
            .filter(|&i| !geometry::in_exact_range(points[i]))
            .collect();
        if let Some(&i) = extreme.first() {
            return Err(Error::Mesh(format!(
                "{} points have coordinates outside the supported range (0, or magnitudes from \
                 {:e} to {:e}, where the orientation tests are exact), first point {i} = ({}, {}, {})",
                extreme.len(),
                geometry::COORD_MIN,
                geometry::COORD_MAX,
                num(points[i].x),
                num(points[i].y),
                num(points[i].z)
            )));
        }
        let np = points.len() as u32;
        let out_of_range: Vec<usize> = (0..tets.len())
            .filter(|&t| tets[t].iter().any(|&v| v >= np))
            .collect();
        if let Some(&t) = out_of_range.first() {
            return Err(Error::Mesh(format!(
                "{} tets have vertex ids out of range (mesh has {np} points, valid ids 0..{}), first tet {t} = {:?}",
                out_of_range.len(),
                np.saturating_sub(1),
                tets[t]
            )));
        }
        let repeated: Vec<usize> = (0..tets.len())
            .filter(|&t| {
                let v = tets[t];
                (0..4).any(|i| (i + 1..4).any(|j| v[i] == v[j]))
            })
            .collect();
        if let Some(&t) = repeated.first() {
            return Err(Error::Mesh(format!(
                "{} tets repeat a vertex id, first tet {t} = {:?}",
                repeated.len(),
                tets[t]
            )));
        }
        Ok(())
    }

    /// Orientation, volumes and adjacency of arrays that passed [`Self::check_input`].
    /// `ids` maps tet and point ids back to input ids (`tet_old_of_new`, `point_old_of_new`)
    /// when the arrays were permuted, so that messages and the report name input ids.
    pub(crate) fn build_checked(
        points: Vec<DVec3>,
        mut tets: Vec<[u32; 4]>,
        t0: Instant,
        ids: Option<(&[u32], &[u32])>,
    ) -> Result<Mesh> {
        let tet_id = |t: usize| ids.map_or(t as u32, |(m, _)| m[t]);
        let point_id = |p: u32| ids.map_or(p, |(_, m)| m[p as usize]);
        let (n_points_built, n_tets_built) = (points.len(), tets.len());
        // Orientation, exactly.
        let (orient, vols): (Vec<i8>, Vec<f64>) = tets
            .par_iter()
            .map(|t| {
                let p = t.map(|v| points[v as usize]);
                (geometry::orientation(p), geometry::volume6(p).abs() / 6.0)
            })
            .unzip();
        let mut report = MeshReport::default();
        for (t, o) in tets.iter_mut().zip(&orient) {
            if *o < 0 {
                t.swap(2, 3);
                report.inverted_fixed += 1;
            }
        }
        let total: f64 = vols.iter().sum();
        let mean = total / tets.len() as f64;
        report.total_volume = total;
        report.volume_range = vols
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        for (t, (&o, &v)) in orient.iter().zip(&vols).enumerate() {
            let zero = o == 0;
            let near = !zero && v < NEAR_ZERO_REL * mean;
            if zero {
                report.zero_volume += 1;
            }
            if near {
                report.near_zero_volume += 1;
            }
            if zero || near {
                // The smallest input id (the first in file order).
                let id = tet_id(t);
                report.first_degenerate = Some(report.first_degenerate.map_or(id, |f| f.min(id)));
            }
        }
        let mut used = vec![false; points.len()];
        for t in &tets {
            for &v in t {
                used[v as usize] = true;
            }
        }
        report.unused_points = used.iter().filter(|u| !**u).count();
        report.validate_s = t0.elapsed().as_secs_f64();

        let t1 = Instant::now();
        let mut adjacency = topology::build_adjacency(&tets).map_err(|nm| {
            // In input ids, the smallest face (what the unpermuted build reports first).
            let (face, first) = nm
                .all
                .iter()
                .map(|(f, around)| {
                    let mut face = f.map(point_id);
                    face.sort_unstable();
                    let mut t: Vec<u32> = around.iter().map(|&t| tet_id(t as usize)).collect();
                    t.sort_unstable();
                    t.truncate(8);
                    (face, t)
                })
                .min()
                .unwrap_or((nm.first_face, nm.first_tets.clone()));
            Error::Mesh(format!(
                "{} faces are shared by three or more tets, first face (vertices {:?}) shared by tets {:?}",
                nm.faces, face, first
            ))
        })?;
        if report.zero_volume > 0 {
            orient_flat_tets(&mut tets, &mut adjacency, &orient);
        }
        report.inconsistent_faces = count_inconsistent(&tets, &adjacency);
        report.adjacency_s = t1.elapsed().as_secs_f64();

        let bounds = geometry::bounds(&points);
        let tc = Instant::now();
        report.nonconforming_faces =
            conformity::nonconforming_faces(&points, &tets, &adjacency.boundary).len();
        report.conformity_s = tc.elapsed().as_secs_f64();
        let t2 = Instant::now();
        // Exactly flat tets have no geometric orientation: the one given to them (from their
        // neighbours, in an order that depends on the storage order) decides which way their
        // boundary faces point, so the convexity test would depend on it. Such meshes, and
        // folded ones, take the general entry search (found by the fuzzer comparing plain and
        // Morton-ordered builds). Boundary faces inside the mesh (non-conforming faces) make
        // rays leave and re-enter: not convex, whatever its outer surface.
        let convex = report.zero_volume == 0
            && report.nonconforming_faces == 0
            && report.inconsistent_faces == 0
            && convexity::is_convex(&points, &tets, &adjacency);
        report.convexity_s = t2.elapsed().as_secs_f64();
        Ok(Mesh {
            points,
            tets,
            adjacency,
            fields: Vec::new(),
            report,
            bounds,
            convex,
            reordering: None,
            cell_of_tet: None,
            input: split::InputMap::of_tets(n_points_built, n_tets_built),
            active_scalars: None,
            derived: Arc::default(),
        })
    }

    /// The name of the field the input file declared as its active scalars (VTK's
    /// `Scalars=` attribute of `<PointData>` / `<CellData>`, a legacy file's `SCALARS`,
    /// PyVista's `active_scalars_name`), `None` when it declared none. When both the point
    /// and the cell data declare one, the point data's is kept (ParaView colours by point
    /// data first). The name is not checked against [`Mesh::fields`]: a field may have been
    /// replaced or dropped since.
    pub fn active_scalars(&self) -> Option<&str> {
        self.active_scalars.as_deref()
    }

    /// Set or clear the name [`Mesh::active_scalars`] gives (not checked against the
    /// fields).
    pub fn set_active_scalars(&mut self, name: Option<String>) {
        self.active_scalars = name;
    }

    /// Vertex positions (world units).
    pub fn points(&self) -> &[DVec3] {
        &self.points
    }
    /// Tets as 4 vertex ids, positively oriented (`det[p1-p0,p2-p0,p3-p0] >= 0`). The
    /// vertex order may differ from the input's (re-oriented tets), and on a reordered mesh
    /// or one built from other cells so do the ids ([`Mesh::input_cell`] maps them back).
    pub fn tets(&self) -> &[[u32; 4]] {
        &self.tets
    }
    /// Face adjacency and boundary faces.
    pub fn adjacency(&self) -> &Adjacency {
        &self.adjacency
    }
    /// What validation found (inverted, degenerate tets, …) and setup times.
    pub fn report(&self) -> &MeshReport {
        &self.report
    }
    /// Axis-aligned bounds (min, max) of all points.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.bounds
    }
    /// All fields.
    pub fn fields(&self) -> &[Field] {
        &self.fields
    }
    /// The number of tets.
    pub fn num_tets(&self) -> usize {
        self.tets.len()
    }
    /// True when the mesh is exactly convex (no exactly flat or folded tets, one component,
    /// one locally convex closed
    /// boundary surface): rays enter it at most once.
    pub fn is_convex(&self) -> bool {
        self.convex
    }
    /// The boundary faces that lie against another boundary face, in the order of
    /// [`Adjacency::boundary`]: interior faces split differently by the cells on their two
    /// sides (see [`conformity`] for the convention and tolerances). Recomputed on each call
    /// (`O(n log n)` in the boundary faces); [`MeshReport::nonconforming_faces`] has their
    /// number.
    pub fn nonconforming_faces(&self) -> Vec<FaceRef> {
        conformity::nonconforming_faces(&self.points, &self.tets, &self.adjacency.boundary)
    }
    /// The number of connected components (through shared faces).
    pub fn num_components(&self) -> usize {
        topology::count_components(&self.adjacency.neighbors)
    }
    /// Positions of the 4 vertices of tet `t`.
    #[inline]
    pub fn tet_points(&self, t: u32) -> [DVec3; 4] {
        self.tets[t as usize].map(|v| self.points[v as usize])
    }

    /// Find a field by name; a point field is preferred when both exist.
    pub fn field(&self, name: &str) -> Result<&Field> {
        self.fields
            .iter()
            .find(|f| f.name == name && f.association == Association::Point)
            .or_else(|| self.fields.iter().find(|f| f.name == name))
            .ok_or_else(|| {
                let name = crate::base::text::one_line(name);
                let names: Vec<String> = self
                    .fields
                    .iter()
                    .map(|f| {
                        let n = crate::base::text::one_line(&f.name);
                        format!("{n} ({}, {} comp.)", f.association, f.components)
                    })
                    .collect();
                Error::Field(format!(
                    "no field named '{name}'; the mesh has {}",
                    if names.is_empty() {
                        "no fields".to_string()
                    } else {
                        names.join(", ")
                    }
                ))
            })
    }

    /// Add (or replace) a point field: `values.len() == points * components`.
    pub fn add_point_field<R: Real>(
        &mut self,
        name: &str,
        components: usize,
        values: &[R],
    ) -> Result<()> {
        self.put_field(name, Association::Point, components, values)
    }
    /// Add (or replace) a cell field: `values.len() == tets * components`, in input tet order.
    pub fn add_cell_field<R: Real>(
        &mut self,
        name: &str,
        components: usize,
        values: &[R],
    ) -> Result<()> {
        self.put_field(name, Association::Cell, components, values)
    }
    /// Replace the values of an existing field (same association and component count), e.g.
    /// each time step of a simulation. Topology and acceleration structures are kept.
    pub fn replace_field_values<R: Real>(&mut self, name: &str, values: &[R]) -> Result<()> {
        let f = self.field(name)?;
        let (assoc, comps) = (f.association, f.components);
        self.put_field(name, assoc, comps, values)
    }

    fn put_field<R: Real>(
        &mut self,
        name: &str,
        assoc: Association,
        components: usize,
        values: &[R],
    ) -> Result<()> {
        let count = match assoc {
            Association::Point => self.points.len(),
            Association::Cell => self.tets.len(),
        };
        let vals: Vec<f64> = values.iter().map(|v| v.to_f64()).collect();
        let non_finite = field::check_values(name, assoc, count, components, &vals)?;
        let f = Field {
            name: name.to_string(),
            association: assoc,
            components,
            values: vals,
            non_finite,
        };
        match self
            .fields
            .iter_mut()
            .find(|g| g.name == name && g.association == assoc)
        {
            Some(g) => *g = f,
            None => self.fields.push(f),
        }
        Ok(())
    }

    /// Check every topological invariant: symmetric neighbour links, shared faces with the
    /// same vertices and opposite induced orientation, the boundary list equal to the faces
    /// without neighbour, a closed boundary surface (every boundary edge used by an even
    /// number of boundary faces), non-negative orientation of every tet.
    pub fn sanity_check(&self) -> std::result::Result<(), String> {
        sanity::check(self)
    }
}

/// The oriented vertex ids of face `f` of `tet` (outward normal for a positive tet).
#[inline]
pub fn face_vertices(tet: &[u32; 4], f: usize) -> [u32; 3] {
    let l = FACE_VERTS[f];
    [tet[l[0]], tet[l[1]], tet[l[2]]]
}

/// True when the two oriented triangles have the same cyclic order.
fn same_cycle(a: [u32; 3], b: [u32; 3]) -> bool {
    a == b || a == [b[1], b[2], b[0]] || a == [b[2], b[0], b[1]]
}

/// Orient zero-volume tets consistently with their neighbours (the shared face must be
/// induced with opposite orientations), propagating from tets of known orientation.
fn orient_flat_tets(tets: &mut [[u32; 4]], adj: &mut Adjacency, orient: &[i8]) {
    let n = tets.len();
    let mut known: Vec<bool> = orient.iter().map(|&o| o != 0).collect();
    let mut frontier: Vec<usize> = (0..n).filter(|&t| !known[t]).collect();
    // Iterate until no flat tet can be decided any more (bounded by the number of flat tets).
    for _ in 0..frontier.len().max(1) {
        let mut progressed = false;
        let mut rest = Vec::new();
        for &t in &frontier {
            let mut decided = None;
            for f in 0..4 {
                let nb = adj.neighbors[t][f];
                if nb == BOUNDARY {
                    continue;
                }
                let (u, g) = (FaceRef(nb).tet() as usize, FaceRef(nb).face());
                if known[u] {
                    decided = Some(same_cycle(
                        face_vertices(&tets[t], f),
                        face_vertices(&tets[u], g),
                    ));
                    break;
                }
            }
            match decided {
                Some(flip) => {
                    if flip {
                        flip_tet(tets, adj, t);
                    }
                    known[t] = true;
                    progressed = true;
                }
                None => rest.push(t),
            }
        }
        frontier = rest;
        if !progressed || frontier.is_empty() {
            break;
        }
    }
}

/// Swap vertices 2 and 3 of tet `t`, keeping the adjacency consistent.
fn flip_tet(tets: &mut [[u32; 4]], adj: &mut Adjacency, t: usize) {
    tets[t].swap(2, 3);
    adj.neighbors[t].swap(2, 3);
    for f in [2usize, 3] {
        let nb = adj.neighbors[t][f];
        if nb != BOUNDARY {
            let (u, g) = (FaceRef(nb).tet() as usize, FaceRef(nb).face());
            adj.neighbors[u][g] = FaceRef::new(t as u32, f).0;
        }
    }
    for b in adj.boundary.iter_mut() {
        if b.tet() as usize == t && (b.face() == 2 || b.face() == 3) {
            *b = FaceRef::new(t as u32, 5 - b.face());
        }
    }
    adj.boundary.sort_unstable();
}

fn count_inconsistent(tets: &[[u32; 4]], adj: &Adjacency) -> usize {
    let mut n = 0;
    for (t, nbs) in adj.neighbors.iter().enumerate() {
        for (f, &nb) in nbs.iter().enumerate() {
            if nb != BOUNDARY {
                let (u, g) = (FaceRef(nb).tet() as usize, FaceRef(nb).face());
                if t < u && same_cycle(face_vertices(&tets[t], f), face_vertices(&tets[u], g)) {
                    n += 1;
                }
            }
        }
    }
    n
}
