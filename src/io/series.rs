//! Time series: the steps of a `.pvd` collection, or of a file holding several time steps
//! (Gmsh views, Exodus II), read one at a time; [`StepMeshes`] builds the mesh of each step
//! and, when a step has the same points and cells as the one before, only swaps the fields
//! ([`Mesh::set_input_fields`]), keeping the topology and what was derived from it.

use std::path::{Path, PathBuf};

use super::collection::{self, CollectionStep};
use super::{RawMesh, ReadOptions};
use crate::mesh::raw::Cells;
use crate::{Mesh, Result};

/// Where the steps come from.
#[derive(Debug, Clone)]
enum Source {
    /// A `.pvd`: one entry (one or more part files) per step.
    Collection(Vec<CollectionStep>),
    /// One file; `steps` time steps inside it (1 when it has none).
    File(PathBuf),
}

/// The steps of a series (see the module documentation).
#[derive(Debug, Clone)]
pub struct Series {
    source: Source,
    times: Vec<f64>,
    /// Whether the file has time steps of its own (else one step, time 0).
    stepped: bool,
}

impl Series {
    /// Open `path`: a `.pvd` lists its steps (their files are checked to exist); any
    /// other mesh file is read once to learn its time steps (one step when it has none).
    pub fn open(path: &Path) -> Result<Series> {
        if collection::is_pvd(path) {
            let steps = collection::read_pvd(path)?;
            let times = steps.iter().map(|s| s.time).collect();
            return Ok(Series {
                source: Source::Collection(steps),
                times,
                stepped: true,
            });
        }
        let raw = super::read_mesh(path)?;
        let (times, stepped) = match raw.time_step {
            Some(s) => (s.times, true),
            None => (vec![0.0], false),
        };
        Ok(Series {
            source: Source::File(path.to_path_buf()),
            times,
            stepped,
        })
    }

    /// The number of steps (at least 1).
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Never empty; for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// The time of each step (the collection's `timestep`, the file's step times; the
    /// position when none is given).
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The files of step `i` (for messages and input protection).
    pub fn files(&self, i: usize) -> Vec<PathBuf> {
        match &self.source {
            Source::Collection(s) => s.get(i).map(|s| s.files.clone()).unwrap_or_default(),
            Source::File(p) => vec![p.clone()],
        }
    }

    /// Reads step `i` (0-based position).
    pub fn read(&self, i: usize) -> Result<RawMesh> {
        match &self.source {
            Source::Collection(steps) => {
                let step = steps.get(i).ok_or_else(|| self.out_of_range(i))?;
                let mut raw = collection::read_step(step, &ReadOptions::default())?;
                raw.time_step = Some(crate::mesh::raw::StepInfo {
                    index: i,
                    times: self.times.clone(),
                });
                Ok(raw)
            }
            Source::File(p) => {
                if i >= self.times.len() {
                    return Err(self.out_of_range(i));
                }
                let opts = ReadOptions {
                    time_step: self.stepped.then_some(i),
                };
                super::read_mesh_with(p, &opts)
            }
        }
    }

    fn out_of_range(&self, i: usize) -> crate::Error {
        crate::Error::Unsupported(format!(
            "step {i} asked for, but the series has {} (0..{})",
            self.len(),
            self.len().saturating_sub(1)
        ))
    }
}

/// How [`StepMeshes::next`] made a step's mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepBuild {
    /// Built from scratch (the first step, or new points or cells).
    Built,
    /// The previous step's mesh with this step's fields.
    FieldsSwapped,
}

/// The meshes of consecutive steps, reusing the topology while points and cells stay the
/// same (compared exactly).
pub struct StepMeshes<B> {
    build: B,
    last: Option<Last>,
}

struct Last {
    points: Vec<[f64; 3]>,
    cells: Cells,
    mesh: Mesh,
}

impl<B: FnMut(RawMesh) -> Result<Mesh>> StepMeshes<B> {
    /// `build` makes a mesh from a raw mesh (e.g. [`Mesh::from_raw`], or with a reordering).
    pub fn new(build: B) -> Self {
        StepMeshes { build, last: None }
    }

    /// Forget the previous step: the next one is built from scratch.
    pub fn forget(&mut self) {
        self.last = None;
    }

    /// The mesh of the next step and how it was made.
    pub fn next(&mut self, raw: RawMesh) -> Result<(&Mesh, StepBuild)> {
        let same = self
            .last
            .as_ref()
            .is_some_and(|l| l.points == raw.points && l.cells == raw.cells);
        if same {
            let RawMesh {
                point_fields,
                cell_fields,
                active_scalars,
                ..
            } = raw;
            let last = self
                .last
                .as_mut()
                .ok_or_else(|| crate::Error::Unsupported("no previous step".into()))?;
            last.mesh.set_input_fields(point_fields, cell_fields)?;
            last.mesh.set_active_scalars(active_scalars);
            return Ok((&last.mesh, StepBuild::FieldsSwapped));
        }
        let points = raw.points.clone();
        let cells = raw.cells.clone();
        self.last = None;
        let mesh = (self.build)(raw)?;
        let last = self.last.insert(Last {
            points,
            cells,
            mesh,
        });
        Ok((&last.mesh, StepBuild::Built))
    }
}
