//! The crate's error type. Every failure that can come from input data (files, scenes,
//! in-memory arrays) is an [`Error`] value with enough context to find the problem:
//! the file, the place in it ([`Location`]) and what was expected.

use std::fmt;
use std::path::PathBuf;

/// Where in an input a problem was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// Nothing more precise than the file.
    None,
    /// 1-based line number in a text file.
    Line(usize),
    /// 0-based byte offset in a (binary) file.
    Byte(u64),
    /// A JSON path such as `camera.fov_y_deg` or `transfer_function.points[2]`.
    JsonPath(String),
    /// A description such as `Piece 0 / PointData / DataArray "f"`.
    Element(String),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::None => Ok(()),
            Location::Line(l) => write!(f, "line {l}"),
            Location::Byte(b) => write!(f, "byte {b}"),
            Location::JsonPath(p) => write!(f, "at {p}"),
            Location::Element(e) => write!(f, "{e}"),
        }
    }
}

/// All errors of the library. `Display` gives a one-line message naming the file (if any),
/// the place and what was expected.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The operating system refused to read or write a file.
    #[error("{}: {source}", crate::base::text::show_path(path))]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// A file (mesh, grid, scene) is malformed.
    #[error(
        "{}{}: {message}",
        crate::base::text::show_path(path),
        fmt_loc(location)
    )]
    Parse {
        /// The file.
        path: PathBuf,
        /// The place in it.
        location: Location,
        /// What was expected (one line).
        message: String,
    },
    /// The mesh data itself is invalid (out-of-range indices, NaN coordinates, faces shared
    /// by three or more tets, …). The message names the count and the first offending ids.
    #[error("invalid mesh: {0}")]
    Mesh(String),
    /// A scene (camera, transfer function, options) is invalid. `location` is a JSON path.
    #[error("{}scene{}: {message}", fmt_path(path), fmt_loc(location))]
    Scene {
        /// The scene file, when the scene came from one.
        path: Option<PathBuf>,
        /// The JSON path.
        location: Location,
        /// What was expected (one line).
        message: String,
    },
    /// A regular grid given in memory is invalid (dimensions, spacing, box, values). Grid
    /// files get [`Error::Parse`] with their place instead.
    #[error("invalid grid: {0}")]
    Grid(String),
    /// A named field does not exist or does not fit the request.
    #[error("{0}")]
    Field(String),
    /// The operation was cancelled through the cancellation flag.
    #[error("cancelled")]
    Cancelled,
    /// The request is valid but not supported (yet).
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// A size that an input controls (image, grid, decoded data, …) does not fit the memory
    /// budget ([`crate::base::budget`]), or exceeds a fixed limit. Nothing was allocated.
    #[error("too large: {0}")]
    TooLarge(String),
    /// Another rank of a distributed render failed, as a rank that did not fail itself
    /// reports it (rank 0 with the failing rank's message; the others with the failing
    /// rank only). A rank that failed reports its own error.
    #[error("rank {rank}: {message}")]
    Rank {
        /// The rank that failed first.
        rank: usize,
        /// Its error (one line).
        message: String,
    },
    /// An output was refused before anything was written: it is an input, another output,
    /// a directory or device, or read-only without `force`.
    #[error("{}: {message}", crate::base::text::show_path(path))]
    Output {
        /// The output path as given.
        path: PathBuf,
        /// Why it was refused (one line).
        message: String,
    },
}

fn fmt_loc(l: &Location) -> String {
    match l {
        Location::None => String::new(),
        other => format!(": {other}"),
    }
}

fn fmt_path(p: &Option<PathBuf>) -> String {
    match p {
        Some(p) => format!("{}: ", crate::base::text::show_path(p)),
        None => String::new(),
    }
}

impl Error {
    /// A parse error at a place in a file.
    pub fn parse(path: impl Into<PathBuf>, location: Location, message: impl Into<String>) -> Self {
        Error::Parse {
            path: path.into(),
            location,
            message: message.into(),
        }
    }
    /// A scene error at a JSON path.
    pub fn scene(json_path: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Scene {
            path: None,
            location: Location::JsonPath(json_path.into()),
            message: message.into(),
        }
    }
    /// Attach a file path to a scene error that has none.
    pub fn with_scene_path(self, p: impl Into<PathBuf>) -> Self {
        match self {
            Error::Scene {
                path: None,
                location,
                message,
            } => Error::Scene {
                path: Some(p.into()),
                location,
                message,
            },
            e => e,
        }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
