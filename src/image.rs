//! Float images, PNG and `.npy` output. Files are written to a temporary file beside the
//! target and renamed, so a failed run never leaves a truncated file or clobbers a good one.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Location, Result};

/// A float RGBA image, row-major, row 0 at the top, premultiplied colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` pixels of premultiplied `(r, g, b, a)`.
    pub pixels: Vec<[f32; 4]>,
}

impl Image {
    /// A transparent black image.
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            pixels: vec![[0.0; 4]; width as usize * height as usize],
        }
    }
    /// The pixel at (`row`, `col`).
    pub fn get(&self, row: u32, col: u32) -> [f32; 4] {
        self.pixels[row as usize * self.width as usize + col as usize]
    }

    /// 8-bit RGBA composited over a straight-alpha background:
    /// `rgb = C + (1 − α)·bg.rgb`, `alpha = α + (1 − α)·bg.a`, rounded, no gamma.
    pub fn to_rgba8(&self, background: [f64; 4]) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.pixels.len() * 4);
        for p in &self.pixels {
            let a = p[3] as f64;
            for k in 0..3 {
                out.push(to8(p[k] as f64 + (1.0 - a) * background[k]));
            }
            out.push(to8(a + (1.0 - a) * background[3]));
        }
        out
    }

    /// Write a PNG composited over `background`.
    pub fn write_png(&self, path: &Path, background: [f64; 4]) -> Result<()> {
        let data = self.to_rgba8(background);
        let mut buf = Vec::new();
        {
            let enc = image::codecs::png::PngEncoder::new(&mut buf);
            use image::ImageEncoder;
            enc.write_image(
                &data,
                self.width,
                self.height,
                image::ExtendedColorType::Rgba8,
            )
            .map_err(|e| Error::parse(path, Location::None, format!("PNG encoding failed: {e}")))?;
        }
        write_atomic(path, &buf)
    }

    /// Write float32 `.npy`, shape (H, W, 4), premultiplied RGBA before the background.
    pub fn write_npy(&self, path: &Path) -> Result<()> {
        let flat: Vec<f32> = self.pixels.iter().flatten().copied().collect();
        write_npy_f32(path, &[self.height as usize, self.width as usize, 4], &flat)
    }
}

fn to8(x: f64) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// The bytes of a little-endian float32 `.npy` (format 1.0) of the given shape.
pub fn npy_bytes_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_s = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape_s}, }}");
    // Magic (6) + version (2) + header length (2) + header, padded with spaces to a multiple
    // of 64 and ended by a newline.
    let total = 10 + header.len() + 1;
    let pad = (64 - total % 64) % 64;
    header.push_str(&" ".repeat(pad));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len() * 4);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Write a float32 `.npy` atomically.
pub fn write_npy_f32(path: &Path, shape: &[usize], data: &[f32]) -> Result<()> {
    write_atomic(path, &npy_bytes_f32(shape, data))
}

/// Write `bytes` to `path` through a temporary file in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io_err = |e| Error::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let res = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = res {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err(e));
    }
    Ok(())
}
