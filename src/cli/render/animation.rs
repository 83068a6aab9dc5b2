//! Animations of the frames (of `--orbit`, a scene's camera path, or a series' steps):
//! `.gif`, `.apng`, `.mp4` through ffmpeg; the frames kept for them.

use std::path::{Path, PathBuf};

use tetcast::text::{short, show_path};
use tetcast::{Error, Result};

/// The kinds of animation file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum AnimKind {
    /// Animated GIF (256 colours per frame).
    Gif,
    /// Animated PNG.
    Apng,
    /// MP4 through ffmpeg.
    Mp4,
}

impl AnimKind {
    /// The kind an output name asks for, by its extension.
    pub(super) fn of(p: &Path) -> Option<AnimKind> {
        let e = p.extension()?.to_str()?.to_ascii_lowercase();
        match e.as_str() {
            "gif" => Some(AnimKind::Gif),
            "apng" => Some(AnimKind::Apng),
            "mp4" => Some(AnimKind::Mp4),
            _ => None,
        }
    }
}

/// An animation to write: where, which kind, at which rate.
#[derive(Debug, Clone)]
pub(super) struct Animation {
    /// The output file.
    pub path: PathBuf,
    /// Its kind.
    pub kind: AnimKind,
    /// Frames per second.
    pub fps: f64,
}

/// An `.mp4` needs ffmpeg: refused before anything is read when it is not on the PATH.
pub(super) fn check_encoder(a: &Animation) -> Result<()> {
    if a.kind == AnimKind::Mp4 && find_ffmpeg().is_none() {
        return Err(Error::Unsupported(format!(
            "{}: writing .mp4 needs ffmpeg, which is not on the PATH (install it, or write .gif or .apng)",
            show_path(&a.path)
        )));
    }
    Ok(())
}

/// `ffmpeg` on the PATH, if there.
fn find_ffmpeg() -> Option<PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join("ffmpeg"))
        .find(|p| {
            std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        })
}

/// Check that `frames` frames of `width × height` RGBA8 fit the memory budget before any
/// is kept.
pub(super) fn check_frames_memory(frames: usize, width: u32, height: u32) -> Result<()> {
    tetcast::budget::check_items(
        || format!("{frames} animation frames of {width}x{height} RGBA"),
        frames as u128,
        width as u128 * height as u128 * 4,
    )
}

/// The frames of an animation, 8-bit straight RGBA over the background, all of one size.
pub(super) struct Frames {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// One RGBA8 buffer per frame, row 0 at the top.
    pub rgba: Vec<Vec<u8>>,
}

/// The frames kept for the animation (none without one), 8-bit over the background.
pub(super) struct Kept<'a> {
    animation: Option<&'a Animation>,
    /// The number of frames to keep.
    count: usize,
    frames: Option<Frames>,
}

impl<'a> Kept<'a> {
    /// Keep `count` frames for `animation`, if any.
    pub(super) fn new(animation: Option<&'a Animation>, count: usize) -> Kept<'a> {
        Kept {
            animation,
            count,
            frames: None,
        }
    }

    /// The frames are `width × height`: check that all of them fit the memory budget (once,
    /// when the size is first known, before any is kept).
    pub(super) fn start(&mut self, width: u32, height: u32) -> Result<()> {
        if self.animation.is_none() || self.frames.is_some() {
            return Ok(());
        }
        check_frames_memory(self.count, width, height)?;
        self.frames = Some(Frames {
            width,
            height,
            rgba: Vec::new(),
        });
        Ok(())
    }

    /// Keep a rendered frame.
    pub(super) fn push(&mut self, image: &tetcast::image::Image, background: [f64; 4]) {
        if let Some(f) = self.frames.as_mut() {
            f.rgba.push(image.to_rgba8(background));
        }
    }

    /// The animation and its frames, once all are rendered.
    pub(super) fn finish(self) -> Option<(&'a Animation, Frames)> {
        Some((self.animation?, self.frames?))
    }
}

/// The bytes of the animation file (the frames are consumed as they are encoded).
pub(super) fn encode(anim: &Animation, frames: Frames) -> Result<Vec<u8>> {
    let fail = |e: String| {
        Error::Unsupported(format!(
            "{}: cannot encode the animation: {e}",
            show_path(&anim.path)
        ))
    };
    match anim.kind {
        AnimKind::Gif => encode_gif(frames, anim.fps).map_err(fail),
        AnimKind::Apng => encode_apng(frames, anim.fps).map_err(fail),
        AnimKind::Mp4 => encode_mp4(frames, anim.fps).map_err(fail),
    }
}

/// An animated GIF: each frame with its own palette ([`tetcast::palette::quantize`]),
/// so that a colour only a few pixels have (a field's maximum) is kept.
fn encode_gif(frames: Frames, fps: f64) -> std::result::Result<Vec<u8>, String> {
    let (w, h) = (
        u16::try_from(frames.width).map_err(|_| "GIF frames are at most 65535 pixels wide")?,
        u16::try_from(frames.height).map_err(|_| "GIF frames are at most 65535 pixels high")?,
    );
    let mut buf = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut buf, w, h, &[]).map_err(|e| e.to_string())?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(|e| e.to_string())?;
        // GIF delays are whole hundredths of a second (at least 1).
        let delay = (100.0 / fps).round().clamp(1.0, u16::MAX as f64) as u16;
        for f in frames.rgba {
            if f.len() != frames.width as usize * frames.height as usize * 4 {
                return Err("a frame of the wrong size".into());
            }
            let p = tetcast::palette::quantize(&f, 256);
            let frame = gif::Frame {
                width: w,
                height: h,
                delay,
                dispose: gif::DisposalMethod::Background,
                transparent: p.transparent,
                palette: Some(p.colors.iter().flatten().copied().collect()),
                buffer: std::borrow::Cow::Owned(p.indices),
                ..gif::Frame::default()
            };
            enc.write_frame(&frame).map_err(|e| e.to_string())?;
        }
    }
    Ok(buf)
}

fn encode_apng(frames: Frames, fps: f64) -> std::result::Result<Vec<u8>, String> {
    let mut buf = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut buf, frames.width, frames.height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_animated(frames.rgba.len() as u32, 0)
            .map_err(|e| e.to_string())?;
        // The delay 1/fps s as NUM / round(NUM · fps) with the largest NUM of 1000, 100,
        // 10, 1 whose denominator fits 16 bits.
        let (num, den) = [1000u16, 100, 10, 1]
            .into_iter()
            .map(|n| (n, (fps * n as f64).round()))
            .find(|&(_, d)| d <= u16::MAX as f64)
            .unwrap_or((1, u16::MAX as f64));
        enc.set_frame_delay(num, den.max(1.0) as u16)
            .map_err(|e| e.to_string())?;
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        for f in &frames.rgba {
            w.write_image_data(f).map_err(|e| e.to_string())?;
        }
        w.finish().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

fn encode_mp4(frames: Frames, fps: f64) -> std::result::Result<Vec<u8>, String> {
    let ffmpeg = find_ffmpeg().ok_or("ffmpeg is not on the PATH")?;
    // Registered for the signal cleanup: an interrupted encode leaves no frame behind.
    let dir = tetcast::io::output::TempDir::new("tetcast-frames").map_err(|e| e.to_string())?;
    for (k, f) in frames.rgba.into_iter().enumerate() {
        let img = image::RgbaImage::from_raw(frames.width, frames.height, f)
            .ok_or("a frame of the wrong size")?;
        img.save_with_format(
            dir.path().join(format!("f_{k:06}.png")),
            image::ImageFormat::Png,
        )
        .map_err(|e| e.to_string())?;
    }
    let out = dir.path().join("out.mp4");
    let res = std::process::Command::new(ffmpeg)
        .arg("-nostdin")
        .args(["-loglevel", "error", "-y", "-framerate"])
        .arg(format!("{fps}"))
        .arg("-i")
        .arg(dir.path().join("f_%06d.png"))
        // yuv420p (what players expect) needs even sides.
        .args([
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-pix_fmt",
            "yuv420p",
        ])
        .arg(&out)
        .stdin(std::process::Stdio::null())
        .output()
        .map_err(|e| format!("cannot run ffmpeg ({e})"))?;
    if !out_ok(&res) {
        let msg = String::from_utf8_lossy(&res.stderr);
        return Err(format!(
            "ffmpeg failed ({}): {}",
            res.status,
            short(msg.lines().next().unwrap_or(""))
        ));
    }
    std::fs::read(&out).map_err(|e| format!("cannot read ffmpeg's output ({e})"))
}

fn out_ok(o: &std::process::Output) -> bool {
    o.status.success()
}
