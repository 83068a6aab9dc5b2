//! Command-line parsing (clap) and dispatch. Raw arguments are parsed here, then validated
//! into library objects; every error is printed as one line and exits with code 2.

/// `println!` that never panics: a closed stdout (`tetcast info x | head`) is not an error
/// worth a panic; the output is simply dropped.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `eprintln!` that never panics (stderr closed).
macro_rules! errln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

mod bench;
mod compare;
mod generate;
mod info;
mod render;

use clap::{Parser, Subcommand};

/// Direct volume rendering of tetrahedral meshes by ray casting.
#[derive(Debug, Parser)]
#[command(name = "tetcast", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Render a mesh with a scene to a PNG (and optionally float RGBA .npy).
    Render(render::RenderArgs),
    /// Print counts, bounds, fields, boundary, components and quality warnings of a mesh.
    Info(info::InfoArgs),
    /// Benchmark: setup times, frame time, rays/s, ns per tet crossing, bytes per tet.
    Bench(bench::BenchArgs),
    /// Write a jittered structured tet grid of any size with analytic fields (no Python).
    Generate(generate::GenerateArgs),
    /// Compare the tet path with resample-and-march on a regular grid (RMSE, max error, PSNR;
    /// difference image; convergence sweep).
    Compare(compare::CompareArgs),
}

/// Run the CLI; returns the process exit code (0 ok, 2 error).
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            if !e.use_stderr() {
                // --help, --version: clap's own output on stdout.
                let _ = e.print();
                return 0;
            }
            // Usage errors: one line, like every other error.
            let text = e.to_string();
            let first = text
                .lines()
                .next()
                .unwrap_or("invalid arguments")
                .trim_start_matches("error: ");
            errln!("tetcast: error: {first} (see tetcast --help)");
            return 2;
        }
    };
    let res = match cli.command {
        Command::Render(a) => render::run(a),
        Command::Info(a) => info::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Generate(a) => generate::run(a),
        Command::Compare(a) => compare::run(a),
    };
    match res {
        Ok(()) => 0,
        Err(e) => {
            errln!("tetcast: error: {e}");
            2
        }
    }
}

/// Load a mesh file through the library's readers, optionally welding vertices closer than
/// `weld` (a warning line reports what was merged unless `quiet`), in Morton order (for
/// rendering: the walk touches memory in order; images are the same, cell ids are permuted;
/// errors name input ids).
pub(crate) fn load_mesh_reordered(
    path: &std::path::Path,
    weld: Option<f64>,
    quiet: bool,
) -> tetcast::Result<tetcast::Mesh> {
    let raw = read_raw(path, weld, quiet)?;
    Ok(tetcast::Mesh::from_raw_reordered(raw)
        .map_err(|e| with_path(e, path))?
        .0)
}

fn read_raw(
    path: &std::path::Path,
    weld: Option<f64>,
    quiet: bool,
) -> tetcast::Result<tetcast::io::RawMesh> {
    let mut raw = tetcast::io::read_mesh(path)?;
    if let Some(eps) = weld {
        let w = tetcast::mesh::quality::weld(&mut raw, eps);
        if !quiet {
            errln!(
                "tetcast: {}: welded {} points (eps {eps}), dropped {} collapsed tets",
                path.display(),
                w.merged,
                w.dropped_tets
            );
        }
    }
    Ok(raw)
}

/// Prefix mesh and field errors with the file they came from.
pub(crate) fn with_path(e: tetcast::Error, path: &std::path::Path) -> tetcast::Error {
    match e {
        tetcast::Error::Mesh(m) => tetcast::Error::Mesh(format!("{}: {m}", path.display())),
        tetcast::Error::Field(m) => tetcast::Error::Field(format!("{}: {m}", path.display())),
        other => other,
    }
}
