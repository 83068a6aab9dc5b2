//! `render`'s camera options: absolute overrides (`--eye --target --up --fov`), moves
//! relative to the scene's camera (`--azimuth --elevation --zoom`, see
//! [`tetcast::orbit`]), `--orbit N` frames about the view-up axis, `--print-camera`;
//! `--animate` and `--fps` (animations of the frames, see [`super::animation`]).

use std::path::PathBuf;

use clap::Args;
use glam::DVec3;
use tetcast::camera::Projection;
use tetcast::orbit::LookAt;
use tetcast::scene::auto::View;
use tetcast::text::{num, short};
use tetcast::{Error, Result};

/// Most frames of `--orbit`.
pub(crate) const MAX_ORBIT_FRAMES: usize = 100_000;

/// The camera options of `render` (flattened into its arguments).
#[derive(Debug, Args)]
pub struct CameraArgs {
    /// Camera eye position X,Y,Z (world units), replacing the scene's.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, allow_hyphen_values = true)]
    eye: Option<DVec3>,
    /// The point the camera looks at, X,Y,Z (the centre of --azimuth, --elevation, --zoom
    /// and --orbit), replacing the scene's.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, allow_hyphen_values = true)]
    target: Option<DVec3>,
    /// The view-up vector X,Y,Z (not zero, not along the view), replacing the scene's.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_up, allow_hyphen_values = true)]
    up: Option<DVec3>,
    /// Perspective vertical field of view in degrees, in (0, 180).
    #[arg(long, value_name = "DEG", value_parser = parse_fov, allow_hyphen_values = true)]
    fov: Option<f64>,
    /// Rotate the eye about the view-up axis through the target by DEG degrees (ParaView's
    /// Azimuth; positive: towards the camera's right). May be repeated (applied in turn).
    #[arg(long, value_name = "DEG", value_parser = parse_angle, allow_hyphen_values = true)]
    azimuth: Vec<f64>,
    /// Rotate the eye about the camera's right axis through the target by DEG degrees
    /// (ParaView's Elevation; positive: up); the view may not reach the up vector
    /// (±89.999° from the plane orthogonal to up). May be repeated.
    #[arg(long, value_name = "DEG", value_parser = parse_angle, allow_hyphen_values = true)]
    elevation: Vec<f64>,
    /// Zoom by F > 0: the distance to the target divided by F (perspective), or the
    /// orthographic height divided by F. May be repeated.
    #[arg(long, value_name = "F", value_parser = parse_zoom, allow_hyphen_values = true)]
    zoom: Vec<f64>,
    /// Render N frames (1 to 100000) about the view-up axis through the target, frame k at
    /// azimuth k·360/N (added to --azimuth); -o needs %d or %04d (frames/f_%04d.png)
    /// or an animation (.gif, .apng, .mp4).
    #[arg(long, value_name = "N", value_parser = parse_orbit, allow_hyphen_values = true)]
    pub(super) orbit: Option<usize>,
    /// Also encode the frames (of --orbit, or of a series' steps) into this animation:
    /// .gif, .apng, or .mp4 (through ffmpeg on the PATH).
    #[arg(long, value_name = "OUT")]
    pub(super) animate: Option<PathBuf>,
    /// Frames per second of an animation (default 24; GIF stores delays in hundredths of
    /// a second).
    #[arg(long, value_parser = parse_fps, allow_hyphen_values = true)]
    pub(super) fps: Option<f64>,
    /// Print the camera of every frame, after the options, as the scene file's "camera"
    /// object (one line each), on standard output.
    #[arg(long)]
    print_camera: bool,
}

fn finite_list(s: &str, what: &str) -> std::result::Result<DVec3, String> {
    let parts: Vec<&str> = s.split(',').collect();
    let bad = || format!("'{}': expected {what} as three numbers X,Y,Z", short(s));
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut v = [0.0f64; 3];
    for (x, p) in v.iter_mut().zip(&parts) {
        *x = p.trim().parse().map_err(|_| bad())?;
        if !x.is_finite() {
            return Err(format!(
                "'{}': coordinates must be finite numbers",
                short(s)
            ));
        }
    }
    Ok(DVec3::from_array(v))
}

fn parse_point(s: &str) -> std::result::Result<DVec3, String> {
    let v = finite_list(s, "a point")?;
    let m = v.abs().max_element();
    if m > tetcast::ray::COORD_MAX {
        return Err(format!(
            "coordinate {} is outside the supported range ±{:.3e}",
            num(m),
            tetcast::ray::COORD_MAX
        ));
    }
    Ok(v)
}

fn parse_up(s: &str) -> std::result::Result<DVec3, String> {
    let v = finite_list(s, "a vector")?;
    if v == DVec3::ZERO {
        return Err("the up vector is zero".into());
    }
    Ok(v)
}

fn number(s: &str, what: &str) -> std::result::Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{}' is not {what}", short(s)))?;
    if !v.is_finite() {
        return Err(format!("{}: give a finite number", num(v)));
    }
    Ok(v)
}

fn parse_angle(s: &str) -> std::result::Result<f64, String> {
    number(s, "an angle in degrees")
}

fn parse_fov(s: &str) -> std::result::Result<f64, String> {
    let v = number(s, "an angle in degrees")?;
    if !(v > 0.0 && v < 180.0) {
        return Err(format!(
            "field of view {} must be in (0, 180) degrees",
            num(v)
        ));
    }
    Ok(v)
}

fn parse_zoom(s: &str) -> std::result::Result<f64, String> {
    let v = number(s, "a zoom factor")?;
    if v <= 0.0 {
        return Err(format!("zoom {}: give a factor greater than 0", num(v)));
    }
    Ok(v)
}

fn parse_orbit(s: &str) -> std::result::Result<usize, String> {
    let v: u64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{}' is not a number of frames", short(s)))?;
    if v == 0 || v > MAX_ORBIT_FRAMES as u64 {
        return Err(format!("{v} frames: give 1 to {MAX_ORBIT_FRAMES}"));
    }
    Ok(v as usize)
}

fn parse_fps(s: &str) -> std::result::Result<f64, String> {
    let v = number(s, "a frame rate")?;
    if !(v > 0.0 && v <= 1000.0) {
        return Err(format!(
            "{} frames per second: give more than 0, at most 1000",
            num(v)
        ));
    }
    Ok(v)
}

impl CameraArgs {
    /// Whether any option changes the camera (`--orbit` aside).
    pub(crate) fn changes(&self) -> bool {
        self.eye.is_some()
            || self.target.is_some()
            || self.up.is_some()
            || self.fov.is_some()
            || !self.azimuth.is_empty()
            || !self.elevation.is_empty()
            || !self.zoom.is_empty()
    }

    /// Whether the camera is printed.
    pub(crate) fn print(&self) -> bool {
        self.print_camera
    }

    /// `base` with the options applied, in this order: `--target`, then `--view` (when
    /// `view` is given: the direction, keeping the target and the distance), `--eye`,
    /// `--up`, `--fov`, every `--azimuth`, `extra_azimuth` (an orbit frame's), every
    /// `--elevation`, every `--zoom`.
    pub(crate) fn apply(
        &self,
        base: LookAt,
        view: Option<View>,
        extra_azimuth: f64,
    ) -> Result<LookAt> {
        let mut l = base;
        if let Some(t) = self.target {
            l.target = t;
        }
        if let Some(v) = view {
            let axes = view_axes(v)?;
            l = l
                .looking(axes.direction, axes.up)
                .map_err(|m| flag_error("--view", m))?;
        }
        if let Some(e) = self.eye {
            l.eye = e;
        }
        if let Some(u) = self.up {
            l.up = u;
        }
        if let Some(f) = self.fov {
            if let Projection::Orthographic { .. } = l.projection {
                return Err(Error::Unsupported(
                    "--fov is for perspective cameras; the scene's camera is orthographic".into(),
                ));
            }
            l.projection = Projection::Perspective { fov_y_deg: f };
        }
        let moved = !(self.azimuth.is_empty() && self.elevation.is_empty() && self.zoom.is_empty())
            || extra_azimuth != 0.0;
        if self.eye.is_some() || self.target.is_some() || self.up.is_some() || moved {
            // The frame must be sound before it is moved: name what made it.
            l.elevation_deg()
                .map_err(|m| Error::Unsupported(format!("the camera {}: {m}", self.what_set())))?;
        }
        for &d in &self.azimuth {
            l = l
                .azimuth(d)
                .map_err(|m| flag_error(&format!("--azimuth {}", num(d)), m))?;
        }
        if extra_azimuth != 0.0 {
            l = l
                .azimuth(extra_azimuth)
                .map_err(|m| flag_error("--orbit", m))?;
        }
        for &d in &self.elevation {
            l = l
                .elevation(d)
                .map_err(|m| flag_error(&format!("--elevation {}", num(d)), m))?;
        }
        for &f in &self.zoom {
            l = l
                .zoom(f)
                .map_err(|m| flag_error(&format!("--zoom {}", num(f)), m))?;
        }
        // The checks of a scene file's camera (e.g. a zoom that puts the eye out of range).
        l.camera().map_err(|e| match e {
            Error::Scene { message, .. } => {
                Error::Unsupported(format!("the camera {}: {message}", self.what_set()))
            }
            other => other,
        })?;
        Ok(l)
    }

    /// Which options made the camera, for messages.
    fn what_set(&self) -> String {
        let mut v = Vec::new();
        for (on, name) in [
            (self.eye.is_some(), "--eye"),
            (self.target.is_some(), "--target"),
            (self.up.is_some(), "--up"),
            (!self.azimuth.is_empty(), "--azimuth"),
            (!self.elevation.is_empty(), "--elevation"),
            (!self.zoom.is_empty(), "--zoom"),
            (self.orbit.is_some(), "--orbit"),
        ] {
            if on {
                v.push(name);
            }
        }
        if v.is_empty() {
            "of the scene".into()
        } else {
            format!("after {}", v.join(", "))
        }
    }
}

fn flag_error(flag: &str, m: String) -> Error {
    Error::Unsupported(format!("{flag}: {m}"))
}

/// A view's direction and up vector.
struct ViewAxes {
    direction: DVec3,
    up: DVec3,
}

/// The direction and up of `view`, as the default scene has them (read from the default
/// scene of a unit box, so the two never disagree).
fn view_axes(view: View) -> Result<ViewAxes> {
    let data = tetcast::scene::auto::DataSummary {
        bounds: (DVec3::splat(-1.0), DVec3::splat(1.0)),
        fields: Vec::new(),
        active: None,
    };
    let opts = tetcast::scene::auto::AutoOptions {
        view,
        ..Default::default()
    };
    let json = tetcast::scene::auto::default_scene_json(&data, &opts)?;
    let l = look_at_of_json(&json, 1, 1, Projection::Perspective { fov_y_deg: 30.0 })?;
    Ok(ViewAxes {
        direction: l.target - l.eye,
        up: l.up,
    })
}

/// The eye, target and up of a scene's JSON text (already validated as a scene), with the
/// scene's projection and image size.
pub(crate) fn look_at_of_json(
    text: &str,
    width: u32,
    height: u32,
    projection: Projection,
) -> Result<LookAt> {
    let v: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| Error::Unsupported(format!("cannot read the scene's camera: {e}")))?;
    look_at_of_value(&v, width, height, projection)
}

/// [`look_at_of_json`] of a scene as a JSON value.
pub(crate) fn look_at_of_value(
    v: &serde_json::Value,
    width: u32,
    height: u32,
    projection: Projection,
) -> Result<LookAt> {
    let vec3 = |key: &str| -> Result<DVec3> {
        let a = v["camera"][key].as_array().filter(|a| a.len() == 3);
        let xs: Option<Vec<f64>> = a.map(|a| a.iter().filter_map(|x| x.as_f64()).collect());
        match xs {
            Some(x) if x.len() == 3 => Ok(DVec3::new(x[0], x[1], x[2])),
            _ => Err(Error::scene(
                format!("camera.{key}"),
                "expected three numbers",
            )),
        }
    };
    Ok(LookAt {
        eye: vec3("eye")?,
        target: vec3("target")?,
        up: vec3("up")?,
        projection,
        width,
        height,
    })
}

/// The scene file's `"camera"` object for `l` (one line; numbers written so they read back
/// exactly).
pub(crate) fn camera_json(l: &LookAt) -> String {
    let mut c = serde_json::json!({
        "eye": l.eye.to_array(),
        "target": l.target.to_array(),
        "up": l.up.to_array(),
    });
    match l.projection {
        Projection::Perspective { fov_y_deg } => {
            c["projection"] = "perspective".into();
            c["fov_y_deg"] = fov_y_deg.into();
        }
        Projection::Orthographic { height } => {
            c["projection"] = "orthographic".into();
            c["height"] = height.into();
        }
    }
    c.to_string()
}
