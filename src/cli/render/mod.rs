//! `tetcast render INPUT [--scene SCENE.json] -o OUT.png [--raw OUT.npy] …`
//!
//! INPUT is a mesh file, a regular grid, or a series (a `.pvd` collection, or a file with
//! time steps): with an output name holding `%d` / `%04d` (or `--steps`), every selected
//! step is rendered to its own files (the index is the step's 0-based position in the
//! series); each frame is written whole or not at all. Without `--scene`, the scene is
//! [`tetcast::scene::auto`]'s default for the data (`--field`, `--size`, `--view`,
//! `--colormap` choose). The camera options (`--eye`, `--azimuth`, `--orbit N`, …) are in
//! [`camera`], animations (`-o OUT.gif`) in [`animation`].
//!
//! The path through the command, in order: the arguments as clap parses them ([`args`]),
//! checked together into a [`plan::Plan`] (what is rendered, from which inputs, to which
//! outputs, all checked before anything is rendered), the frames' scenes ([`scene`]) and
//! data ([`source`]), the one frame loop ([`run`], one frame: [`frame`]), the writers
//! ([`write`]).

mod animation;
mod args;
mod camera;
mod frame;
mod plan;
mod run;
mod scene;
mod source;
mod write;

use tetcast::{Error, Result};

pub use args::RenderArgs;
pub(crate) use args::{parse_size, parse_tolerance};
pub(crate) use scene::{layered_scene, load_scene, sampling_override, FileScene, SceneChoices};

/// The number of ranks an MPI launcher started (1 when not started by one, or unknown).
fn mpi_ranks() -> u64 {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"]
        .iter()
        .find_map(|k| std::env::var(k).ok()?.parse().ok())
        .unwrap_or(1)
}

/// Run `render`; under mpirun with several ranks (the `mpi` feature), every rank takes part.
pub fn run(a: RenderArgs) -> Result<()> {
    super::use_threads(a.threads);
    // Under mpirun with more than one rank (the `mpi` feature): a distributed render.
    #[cfg(feature = "mpi")]
    let universe = super::distributed::init();
    #[cfg(feature = "mpi")]
    let mpi_world = universe
        .as_ref()
        .map(|u| tetcast::distributed::mpi::MpiComm::new(u.world()));
    #[cfg(feature = "mpi")]
    let world: Option<&dyn tetcast::distributed::Communicator> = mpi_world
        .as_ref()
        .filter(|c| tetcast::distributed::Communicator::size(*c) > 1)
        .map(|c| c as &dyn tetcast::distributed::Communicator);
    #[cfg(not(feature = "mpi"))]
    let world: Option<&dyn tetcast::distributed::Communicator> = None;
    if world.is_none() && super::distributed::launched_by_mpi() && mpi_ranks() > 1 {
        return Err(Error::Unsupported(
            "started by mpirun with several ranks, but this tetcast was built without the `mpi` feature (cargo build --release --features mpi); every rank would write the same outputs".into(),
        ));
    }
    if world.is_some_and(|w| w.rank() != 0) {
        super::distributed::set_not_root();
    }
    let r = run_in(a, world);
    if let (Some(w), Err(e)) = (world, &r) {
        // Printed before MPI is finalised (the ranks wait for each other there), so that
        // mpirun does not end rank 0 first; the other ranks print nothing.
        if w.rank() == 0 {
            super::note_error(e);
        }
        super::distributed::QUIET_ERRORS.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    r
}

/// Plan, then render the frames.
fn run_in(a: RenderArgs, world: Option<&dyn tetcast::distributed::Communicator>) -> Result<()> {
    let plan = plan::Plan::new(&a, world.is_some())?;
    run::run(&plan, world)
}
