//! `tetcast view MESH_OR_SERIES [--scene S] [--steps …] [--port N] [--host H] [--open]`:
//! the arguments, then [`tetcast::view`] serves until a signal stops the process.

use std::io::Write as _;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;

use clap::Args;
use tetcast::text::show_path;
use tetcast::{Error, Result};

use crate::cli::frames::{parse_steps, StepRange};

#[derive(Debug, Args)]
pub struct ViewArgs {
    /// Mesh file (as `render` takes) or a series (.pvd, or a file with time steps with
    /// --steps).
    mesh: PathBuf,
    /// Scene JSON (complete or partial) to start from, as `render --scene` takes it.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// For a series: the steps offered, START:STOP[:STRIDE] (0-based, STOP excluded) or one
    /// step N; default all.
    #[arg(long, value_parser = parse_steps)]
    steps: Option<StepRange>,
    /// The port to listen on (0: any free port, the default).
    #[arg(long, default_value_t = 0)]
    port: u16,
    /// The address to listen on (default 127.0.0.1, this machine only). Another address
    /// lets other machines in: a warning says so.
    #[arg(long, value_parser = parse_host)]
    host: Option<IpAddr>,
    /// Open the page in the desktop's browser (xdg-open, or open on macOS).
    #[arg(long)]
    open: bool,
    /// Threads of each frame's render, 1 to 1024 (default: all cores).
    #[arg(long, value_parser = crate::cli::parse_threads)]
    threads: Option<usize>,
}

/// `--host`: an IP address, or `localhost`.
fn parse_host(s: &str) -> std::result::Result<IpAddr, String> {
    if s.eq_ignore_ascii_case("localhost") {
        return Ok(IpAddr::V4(Ipv4Addr::LOCALHOST));
    }
    s.trim().parse().map_err(|_| {
        format!(
            "'{}' is not an IP address (127.0.0.1, ::1, 0.0.0.0, …)",
            tetcast::text::short(s)
        )
    })
}

pub fn run(a: ViewArgs) -> Result<()> {
    super::use_threads(a.threads); // loading; each frame renders on threads of its own
    let select = |n: usize| match &a.steps {
        Some(r) => r.select(n),
        None => Ok((0..n).collect()),
    };
    let on_note = |n: &tetcast::io::LoadNote<'_>| {
        errln!("tetcast: {}: {n}", show_path(&a.mesh));
    };
    let opts = tetcast::view::ViewerOptions {
        input: a.mesh.clone(),
        scene: a.scene.clone(),
        steps: a
            .steps
            .is_some()
            .then_some(&select as tetcast::view::StepSelect<'_>),
        on_note: Some(&on_note),
        threads: a.threads,
    };
    let viewer = std::sync::Arc::new(tetcast::view::Viewer::open(&opts)?);
    let host = a.host.unwrap_or(IpAddr::V4(Ipv4Addr::LOCALHOST));
    let listener = std::net::TcpListener::bind(SocketAddr::new(host, a.port)).map_err(|e| {
        Error::Unsupported(format!(
            "cannot listen on {}: {e}",
            SocketAddr::new(host, a.port)
        ))
    })?;
    let bound = listener
        .local_addr()
        .map_err(|e| Error::Unsupported(format!("cannot listen: {e}")))?;
    if !host.is_loopback() {
        errln!(
            "tetcast: warning: listening on {host}: other machines that reach it on port {} can use the viewer (only requests naming {host}, localhost or 127.0.0.1 in their Host header are answered)",
            bound.port()
        );
    }
    let url = format!("http://{bound}/");
    {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{url}");
        let _ = out.flush();
    }
    if a.open {
        open_browser(&url);
    }
    super::VIEWING.store(true, std::sync::atomic::Ordering::Relaxed);
    tetcast::view::serve(viewer, listener, tetcast::view::http::Limits::default())
        .map_err(|e| Error::Unsupported(format!("the viewer stopped serving: {e}")))
}

/// Ask the desktop to open `url`; a note when it cannot.
fn open_browser(url: &str) {
    let program = if cfg!(target_os = "macos") {
        "open"
    } else {
        "xdg-open"
    };
    let started = std::process::Command::new(program)
        .arg(url)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn();
    if started.is_err() {
        errln!("tetcast: note: could not run {program}: open {url} in a browser");
    }
}
