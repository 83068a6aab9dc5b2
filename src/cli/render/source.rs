//! Where the frames come from: one step (or a grid, or this rank's share of a mesh) loaded
//! once and posed per frame, or the steps of a series read one by one.

use tetcast::distributed::Communicator;
use tetcast::io::series::{Series, StepBuild, StepMeshes};
use tetcast::io::RawMesh;
use tetcast::io::{LoadNote, LoadOptions};
use tetcast::render::{RenderOutput, WalkCacheUse};
use tetcast::scene::Scene;
use tetcast::text::{num, show_path};
use tetcast::{Error, Mesh, Result};

use super::plan::Plan;
use super::scene::{figure_notes, frame_scene, series_scene, titled, Framed, SeriesScene};
use crate::cli::note;

/// What a frame renders.
#[derive(Clone, Copy)]
pub(super) enum Data<'a> {
    Mesh(&'a Mesh),
    Grid(&'a tetcast::grid::Volume),
    /// This rank's cells of a mesh spread over MPI ranks, with the whole mesh's bounds and
    /// the scene field's range.
    Distributed {
        comm: &'a dyn Communicator,
        local: Option<&'a Mesh>,
        bounds: (glam::DVec3, glam::DVec3),
        range: Option<(f64, f64)>,
    },
}

impl Data<'_> {
    /// Whether this process writes the outputs (rank 0 of a distributed render).
    pub(super) fn is_root(&self) -> bool {
        match self {
            Data::Distributed { comm, .. } => comm.rank() == 0,
            _ => true,
        }
    }
}

/// The frames of a plan, one after the other.
pub(super) trait Source {
    /// The frames' size when it is known before the first frame is posed.
    fn size(&self) -> Option<(u32, u32)>;
    /// The data and the scene of frame `k`.
    fn frame(&mut self, k: usize) -> Result<(Data<'_>, Scene)>;
    /// Frame `k` was rendered to `out`.
    fn rendered(&mut self, k: usize, out: &RenderOutput);
    /// Every frame was rendered and written; `last` is the last frame's render.
    fn finish(&self, last: Option<&RenderOutput>);
}

/// The data of one step, loaded once.
enum Loaded<'w> {
    Mesh(Mesh),
    Grid(tetcast::grid::Volume),
    Distributed {
        comm: &'w dyn Communicator,
        local: Option<Mesh>,
        bounds: (glam::DVec3, glam::DVec3),
        range: Option<(f64, f64)>,
    },
}

impl Loaded<'_> {
    fn data(&self) -> Data<'_> {
        match self {
            Loaded::Mesh(m) => Data::Mesh(m),
            Loaded::Grid(v) => Data::Grid(v),
            Loaded::Distributed {
                comm,
                local,
                bounds,
                range,
            } => Data::Distributed {
                comm: *comm,
                local: local.as_ref(),
                bounds: *bounds,
                range: *range,
            },
        }
    }
}

/// One step (or a grid) in the plan's frames: one, or those of an orbit or a camera path
/// (frame k at azimuth k·360/n).
pub(super) struct Still<'p> {
    plan: &'p Plan<'p>,
    loaded: Loaded<'p>,
    framed: Framed,
    /// The time and position of the step, for the title.
    step: Option<(f64, usize)>,
    /// Seconds to read the data and make the scene.
    load_s: f64,
}

impl<'p> Still<'p> {
    /// Read the data (every rank its share under mpirun) and make its scene.
    pub(super) fn load(plan: &'p Plan<'p>, world: Option<&'p dyn Communicator>) -> Result<Self> {
        let a = plan.args;
        let t0 = std::time::Instant::now();
        let file_scene = plan.file_scene.as_ref();
        let mut step = None;
        let (loaded, framed) = if let Some(w) = world {
            let local = crate::cli::distributed::read_share(a, w)?;
            let summary = crate::cli::distributed::global_summary(w, local.as_ref())?;
            let framed = frame_scene(a, file_scene, &summary)?;
            let range = summary
                .fields
                .iter()
                .find(|f| f.name == framed.scene.field)
                .and_then(|f| f.range);
            let bounds = summary.bounds;
            let loaded = Loaded::Distributed {
                comm: w,
                local,
                bounds,
                range,
            };
            (loaded, framed)
        } else if tetcast::io::grids::is_grid_path(&a.mesh) {
            let g = tetcast::io::grids::read_grid(&a.mesh)?;
            let framed = frame_scene(
                a,
                file_scene,
                &tetcast::scene::auto::DataSummary::of_grid(&g),
            )?;
            let volume = g
                .volume(&framed.scene.field, framed.scene.component)
                .map_err(|e| match e {
                    Error::Field(m) => Error::Field(format!("{}: {m}", show_path(&a.mesh))),
                    other => other,
                })?;
            (Loaded::Grid(volume), framed)
        } else {
            let (mesh, s) = load_step(plan)?;
            step = s;
            let framed = frame_scene(
                a,
                file_scene,
                &tetcast::scene::auto::DataSummary::of_mesh(&mesh),
            )?;
            (Loaded::Mesh(mesh), framed)
        };
        let load_s = t0.elapsed().as_secs_f64();
        figure_notes(a, &framed.scene);
        Ok(Still {
            plan,
            loaded,
            framed,
            step,
            load_s,
        })
    }
}

/// The step of a mesh file (`--time-step`, default the last), with the step's time and
/// position when the file has steps; the notes on it and on the mesh (unless --quiet).
fn load_step(plan: &Plan) -> Result<(Mesh, Option<(f64, usize)>)> {
    let a = plan.args;
    let step = std::sync::Mutex::new(None);
    let on_note = |n: &LoadNote<'_>| {
        if let LoadNote::TimeStep(s) = n {
            let time = s.times.get(s.index).copied().unwrap_or(0.0);
            *step.lock().unwrap_or_else(|e| e.into_inner()) = Some((time, s.index));
        }
        if !a.quiet {
            crate::cli::print_load_note(&a.mesh, n);
        }
    };
    let opts = LoadOptions {
        time_step: a.time_step,
        weld: a.weld,
        on_note: Some(&on_note),
        ..Default::default()
    };
    let mesh = tetcast::io::load_mesh(&a.mesh, &opts)?;
    let step = step.into_inner().unwrap_or_else(|e| e.into_inner());
    if a.quiet {
        return Ok((mesh, step));
    }
    let path = show_path(&a.mesh);
    for w in mesh.report().warnings() {
        note(format!("tetcast: warning: {path}: {w}"));
    }
    for n in mesh.report().notes() {
        note(format!("tetcast: note: {path}: {n}"));
    }
    Ok((mesh, step))
}

impl Source for Still<'_> {
    fn size(&self) -> Option<(u32, u32)> {
        Some((self.framed.scene.width(), self.framed.scene.height()))
    }

    fn frame(&mut self, k: usize) -> Result<(Data<'_>, Scene)> {
        let (a, orbit) = (self.plan.args, self.plan.orbit);
        let n = self.plan.frames.len();
        let posed = self.framed.still_frame(a, k, n, orbit.is_some())?;
        let (time, step) = (self.step.map(|s| s.0), self.step.map(|s| s.1));
        let scene = titled(posed, time, step, orbit.map(|_| k));
        Ok((self.loaded.data(), scene))
    }

    fn rendered(&mut self, _k: usize, _out: &RenderOutput) {}

    fn finish(&self, last: Option<&RenderOutput>) {
        if let (true, true, Some(out)) = (self.plan.args.stats, self.loaded.data().is_root(), last)
        {
            print_stats(self.load_s, out);
        }
    }
}

fn print_stats(load_s: f64, out: &RenderOutput) {
    let s = &out.stats;
    outln!(
        "load {:.3} s, render {:.3} s, {} pixels, {} rays ({} hit), {} crossings, {} passes ({} re-entries), {} boundary faces tested, {} degenerate cases resolved, {} lost rays",
        load_s, out.seconds, s.pixels, s.rays, s.rays_hit, s.crossings, s.passes, s.reentries, s.faces_tested, s.degenerate_resolved, s.lost_rays
    );
}

/// A step's mesh from its raw mesh.
type BuildStep<'p> = Box<dyn FnMut(RawMesh) -> Result<Mesh> + 'p>;

/// The selected steps of a series, one frame each, read in turn (a step whose points are
/// the previous one's only swaps the fields).
pub(super) struct Steps<'p> {
    plan: &'p Plan<'p>,
    series: &'p Series,
    steps: &'p [usize],
    meshes: StepMeshes<BuildStep<'p>>,
    /// The scene of every frame, fixed by step 0.
    scene: Option<SeriesScene>,
    /// The frame being rendered: its read and setup seconds, how its mesh was made.
    current: (f64, f64, StepBuild),
    /// Seconds over all frames: read, setup, render.
    total: (f64, f64, f64),
    built: usize,
    swapped: usize,
    /// The walk cache's fallback was noted.
    over_budget_noted: bool,
}

impl<'p> Steps<'p> {
    /// The steps `steps` of `series`. Step 0 of the series fixes the scene whichever steps
    /// are selected, so that a frame is the same in every selection (a re-render of some
    /// frames matches the others): it is read first when not selected first.
    pub(super) fn new(plan: &'p Plan<'p>, series: &'p Series, steps: &'p [usize]) -> Result<Self> {
        let a = plan.args;
        let build: BuildStep<'p> = Box::new(move |raw: RawMesh| {
            // Each step's skipped cells are noted; welding is not (it is the same each step).
            let on_note = |n: &LoadNote<'_>| {
                if matches!(n, LoadNote::Skipped(_)) && !a.quiet {
                    crate::cli::print_load_note(&a.mesh, n);
                }
            };
            let opts = LoadOptions {
                weld: a.weld,
                on_note: Some(&on_note),
                ..Default::default()
            };
            tetcast::io::mesh_from_raw(raw, &a.mesh, &opts)
        });
        let mut s = Steps {
            plan,
            series,
            steps,
            meshes: StepMeshes::new(build),
            scene: None,
            current: (0.0, 0.0, StepBuild::Built),
            total: (0.0, 0.0, 0.0),
            built: 0,
            swapped: 0,
            over_budget_noted: false,
        };
        if steps.first().is_some_and(|&i| i != 0) {
            let (mesh, _) = s.meshes.next(series.read(0)?)?;
            s.scene = Some(series_scene(a, plan.file_scene.as_ref(), mesh)?);
        }
        Ok(s)
    }
}

impl Source for Steps<'_> {
    fn size(&self) -> Option<(u32, u32)> {
        None
    }

    fn frame(&mut self, k: usize) -> Result<(Data<'_>, Scene)> {
        let a = self.plan.args;
        let i = self.steps[k];
        let t0 = std::time::Instant::now();
        let raw = self.series.read(i)?;
        let t1 = std::time::Instant::now();
        // With --weld the points change on load: always a full build.
        if a.weld.is_some() {
            self.meshes.forget();
        }
        let (mesh, how) = self.meshes.next(raw)?;
        match how {
            StepBuild::Built => self.built += 1,
            StepBuild::FieldsSwapped => self.swapped += 1,
        }
        let t2 = std::time::Instant::now();
        self.current = ((t1 - t0).as_secs_f64(), (t2 - t1).as_secs_f64(), how);
        if self.scene.is_none() {
            self.scene = Some(series_scene(a, self.plan.file_scene.as_ref(), mesh)?);
        }
        let turn = self.plan.orbit.map_or(0.0, |n| k as f64 * 360.0 / n as f64);
        let Some(scene) = &self.scene else {
            return Err(Error::Unsupported(
                "internal: no scene for the series".into(),
            ));
        };
        let sc = scene.at(a, turn)?;
        if k == 0 {
            figure_notes(a, &sc);
        }
        let sc = titled(sc, self.series.times().get(i).copied(), Some(i), None);
        Ok((Data::Mesh(mesh), sc))
    }

    fn rendered(&mut self, k: usize, out: &RenderOutput) {
        if let WalkCacheUse::OverBudget { limit } = out.walk_cache {
            if !self.over_budget_noted && !self.plan.args.quiet {
                self.over_budget_noted = true;
                note(format!(
                    "tetcast: note: the record of a step's walks would need more than {} (half the memory budget): every step walks its rays",
                    tetcast::budget::human(limit)
                ));
            }
        }
        let (read_s, setup_s, how) = self.current;
        self.total.0 += read_s;
        self.total.1 += setup_s;
        self.total.2 += out.seconds;
        if self.plan.args.stats {
            let i = self.steps[k];
            let walks = match out.walk_cache {
                WalkCacheUse::Recorded { bytes, .. } => {
                    format!(", walks recorded ({})", tetcast::budget::human(bytes))
                }
                WalkCacheUse::Replayed { .. } => ", walks replayed".to_string(),
                _ => String::new(),
            };
            outln!(
                "step {i} (t = {}): read {:.3} s, {} {:.3} s, render {:.3} s, {} crossings, {} lost rays{walks}",
                num(self.series.times()[i]),
                read_s,
                if how == StepBuild::Built { "build" } else { "field swap" },
                setup_s,
                out.seconds,
                out.stats.crossings,
                out.stats.lost_rays
            );
        }
    }

    fn finish(&self, _last: Option<&RenderOutput>) {
        let a = self.plan.args;
        if a.quiet {
            return;
        }
        let n = self.steps.len() as f64;
        let (read_s, setup_s, render_s) = self.total;
        note(format!(
            "tetcast: rendered {} steps of {} to {}: {built} meshes built, {swapped} field swaps; per step read {:.3} s, setup {:.3} s, render {:.3} s",
            self.steps.len(),
            show_path(&a.mesh),
            show_path(&a.output),
            read_s / n,
            setup_s / n,
            render_s / n,
            built = self.built,
            swapped = self.swapped,
        ));
    }
}
