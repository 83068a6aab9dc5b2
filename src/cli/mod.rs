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

/// Notes and warnings for stderr, printed when the command succeeds (an error is one line
/// on stderr and nothing else).
static NOTES: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

/// Queue a note line (printed after the command succeeds); a line already queued is not
/// repeated (the frames of an orbit or a series often warn alike).
pub(crate) fn note(line: String) {
    if distributed::not_root() {
        return; // under mpirun, rank 0 speaks for all
    }
    if let Ok(mut n) = NOTES.lock() {
        if n.len() < 10_000 && !n.contains(&line) {
            n.push(line);
        }
    }
}

fn flush_notes() {
    if let Ok(mut n) = NOTES.lock() {
        for l in n.drain(..) {
            errln!("{}", printable(&l));
        }
    }
}

mod bench;
mod compare;
mod distributed;
mod frames;
mod generate;
mod info;
mod render;
mod scene;
mod scene_flags;
mod view;

use clap::{Parser, Subcommand};
use tetcast::text::show_path;

/// Direct volume rendering of tetrahedral meshes by ray casting.
#[derive(Debug, Parser)]
#[command(name = "tetcast", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Memory budget for everything an input's sizes drive (image, grids, decoded arrays,
    /// generated meshes), e.g. 4G or 512M (default: the memory available).
    #[arg(long, global = true, value_name = "SIZE", value_parser = tetcast::budget::parse_size)]
    max_memory: Option<u64>,
}

/// Most worker threads accepted by `--threads`.
pub(crate) const MAX_THREADS: usize = 1024;

/// `--threads N`: 1 to [`MAX_THREADS`].
pub(crate) fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("'{}' is not a number of threads", tetcast::text::short(s)))?;
    if n == 0 || n > MAX_THREADS {
        return Err(format!("{n} threads: give 1 to {MAX_THREADS}"));
    }
    Ok(n)
}

/// `--field NAME`: any name but the empty one.
pub(crate) fn parse_field(s: &str) -> Result<String, String> {
    if s.is_empty() {
        return Err("the field name is empty: give the name of a field of the data".into());
    }
    Ok(s.to_string())
}

/// `--colormap NAME`: a ParaView colour-map `.json` (read later) or a preset's name; an
/// unknown preset suggests the nearest one.
pub(crate) fn parse_colormap(s: &str) -> Result<String, String> {
    match tetcast::scene::auto::ColormapChoice::parse(s) {
        tetcast::scene::auto::ColormapChoice::Preset(p)
            if tetcast::colormap::preset(&p).is_none() =>
        {
            Err(tetcast::colormap::unknown_preset_message(&p))
        }
        _ => Ok(s.to_string()),
    }
}

/// Use `threads` worker threads (all cores when `None`). The pool is built once.
pub(crate) fn use_threads(threads: Option<usize>) {
    if let Some(t) = threads {
        // Only fails if a global pool exists already; then the existing one is used.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(t.clamp(1, MAX_THREADS))
            .build_global();
    }
}

/// Set while `view` serves: a signal then ends the process with code 0.
pub(crate) static VIEWING: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(false);

/// On SIGINT, SIGTERM or SIGHUP (while `view` serves: exit 0 with a one-line note): remove the temporary files of outputs not yet in place,
/// then exit with 128 + the signal number (what a shell reports for a killed process).
fn install_signal_cleanup() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    if let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) {
        std::thread::spawn(move || {
            if let Some(sig) = signals.forever().next() {
                if VIEWING.load(std::sync::atomic::Ordering::Relaxed) {
                    // `view` serves until stopped: a stop is its normal end.
                    errln!("tetcast: view: stopped (signal {sig})");
                    std::process::exit(0);
                }
                tetcast::io::output::remove_staged_files();
                std::process::exit(128 + sig);
            }
        });
    }
}

/// A clap error as one line: the message with the argument names and any "did you mean"
/// tip, without the usage block.
fn clap_one_line(text: &str) -> String {
    let mut parts: Vec<String> = Vec::new();
    for line in text.lines() {
        let l = line.trim();
        if l.starts_with("Usage:") || l.starts_with("For more information") {
            break;
        }
        if l.is_empty() {
            continue;
        }
        let l = l.trim_start_matches("error: ");
        match parts.last_mut() {
            Some(prev) if !prev.ends_with(':') => {
                prev.push_str("; ");
                prev.push_str(l);
            }
            Some(prev) => {
                prev.push(' ');
                prev.push_str(l);
            }
            None => parts.push(l.to_string()),
        }
    }
    let joined = parts.join(" ");
    if joined.is_empty() {
        "invalid arguments".into()
    } else {
        joined
    }
}

/// An error message as it is printed: one line, at most about 2000 characters.
fn printable(msg: &str) -> String {
    let s = tetcast::text::one_line(msg);
    if s.chars().count() <= 2000 {
        return s;
    }
    let head: String = s.chars().take(2000).collect();
    format!("{head}…")
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Render a mesh with a scene to a PNG (and optionally float RGBA .npy).
    Render(Box<render::RenderArgs>),
    /// Print counts, bounds, fields, boundary, components and quality warnings of a mesh
    /// (the steps of a series, the geometry and arrays of a regular grid).
    Info(info::InfoArgs),
    /// Write the default scene for a mesh or grid (what `render` uses without --scene) as
    /// JSON, a starting point for editing.
    Scene(scene::SceneArgs),
    /// Benchmark: setup times, frame time, rays/s, ns per tet crossing, bytes per tet.
    Bench(bench::BenchArgs),
    /// Write a jittered structured tet grid of any size with analytic fields (no Python).
    Generate(generate::GenerateArgs),
    /// Explore a mesh or a series in a web browser: serve a page on this machine (printed as
    /// http://HOST:PORT/) with the exact renderer behind it, until Ctrl-C.
    View(view::ViewArgs),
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
            let line = printable(&clap_one_line(&e.to_string()));
            errln!("tetcast: error: {line} (see tetcast --help)");
            return 2;
        }
    };
    tetcast::budget::set_max_memory(cli.max_memory);
    install_signal_cleanup();
    // Every file a command reads is an input that none of its outputs may replace.
    tetcast::io::output::record_reads();
    let res = match cli.command {
        Command::Render(a) => render::run(*a),
        Command::Info(a) => info::run(a),
        Command::Scene(a) => scene::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Generate(a) => generate::run(a),
        Command::Compare(a) => compare::run(a),
        Command::View(a) => view::run(a),
    };
    match res {
        Ok(()) => {
            flush_notes();
            0
        }
        Err(e) => {
            // Under mpirun, rank 0 has printed what failed on any rank.
            if !distributed::QUIET_ERRORS.load(std::sync::atomic::Ordering::Relaxed) {
                note_error(&e);
            }
            2
        }
    }
}

/// Print `e` as the command's one-line error.
pub(crate) fn note_error(e: &tetcast::Error) {
    errln!("tetcast: error: {}", printable(&e.to_string()));
}

/// The command line's line for a note of [`tetcast::io::load_mesh`] on `path`.
pub(crate) fn print_load_note(path: &std::path::Path, n: &tetcast::io::LoadNote<'_>) {
    note(format!("tetcast: {}: {n}", show_path(path)));
}
