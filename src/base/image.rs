//! Float images and their encodings: PNG, JPEG, TIFF, OpenEXR and `.npy` bytes (writing
//! them to files is [`crate::io::image_files`], through the one output writer).
//!
//! Compositing over the scene's background (straight RGBA `bg`) in premultiplied form:
//! `C' = C + (1 − α)·bg.a·bg.rgb`, `α' = α + (1 − α)·bg.a`. The 8-bit formats with alpha (PNG,
//! TIFF) store straight colour, `C'/α'` (transparent pixels store 0), as those formats
//! define; JPEG has no alpha and stores `C'` (transparent parts over black); OpenEXR stores
//! `(C', α')` as 32-bit floats, premultiplied, as that format defines. With an opaque
//! background (`bg.a = 1`, the default) every format stores `C + (1 − α)·bg.rgb`.

use std::path::Path;

use crate::base::error::{Error, Result};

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

/// A float channel written beside R, G, B, A by [`Image::encode_exr_with`].
#[derive(Debug, Clone, Copy)]
pub struct ExrChannel<'a> {
    /// The channel's name ("Z" for depth, by the OpenEXR convention).
    pub name: &'a str,
    /// One value per pixel, row-major, row 0 at the top.
    pub values: &'a [f32],
}

/// An image file format, chosen from the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// `.png`: 8-bit straight RGBA.
    Png,
    /// `.png` with 16 bits per channel, straight RGBA (`--png16`).
    Png16,
    /// `.jpg`, `.jpeg`: 8-bit RGB, quality 92, composited over the background.
    Jpeg,
    /// `.tif`, `.tiff`: 8-bit straight RGBA.
    Tiff,
    /// `.exr`: 32-bit float premultiplied RGBA.
    Exr,
}

impl ImageFormat {
    /// The format named by `path`'s extension (case-insensitive); PNG for a path without
    /// one (`/dev/stdout`, a pipe); an error naming the supported ones for any other.
    pub fn from_path(path: &Path) -> Result<ImageFormat> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            None | Some("png") => Ok(ImageFormat::Png),
            Some("jpg" | "jpeg") => Ok(ImageFormat::Jpeg),
            Some("tif" | "tiff") => Ok(ImageFormat::Tiff),
            Some("exr") => Ok(ImageFormat::Exr),
            _ => Err(Error::Output {
                path: path.to_path_buf(),
                message:
                    "unknown image type; the extension must be .png, .jpg/.jpeg, .tif/.tiff or .exr"
                        .into(),
            }),
        }
    }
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

    /// Premultiplied `(C', α')` of every pixel composited over `background` (straight RGBA).
    pub fn composited(&self, background: [f64; 4]) -> Vec<[f64; 4]> {
        let bg = background;
        self.pixels
            .iter()
            .map(|p| {
                let a = p[3] as f64;
                let k = (1.0 - a) * bg[3];
                [
                    p[0] as f64 + k * bg[0],
                    p[1] as f64 + k * bg[1],
                    p[2] as f64 + k * bg[2],
                    a + k,
                ]
            })
            .collect()
    }

    /// 8-bit straight RGBA composited over a straight-alpha background (see the module
    /// documentation), rounded, no gamma.
    pub fn to_rgba8(&self, background: [f64; 4]) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.pixels.len() * 4);
        self.straight(background, |x| out.push(to8(x)));
        out
    }

    /// [`Image::to_rgba8`] with 16 bits per channel (`round(x · 65535)`), native-endian.
    pub fn to_rgba16(&self, background: [f64; 4]) -> Vec<u16> {
        let mut out = Vec::with_capacity(self.pixels.len() * 4);
        self.straight(background, |x| {
            out.push((x.clamp(0.0, 1.0) * 65535.0).round() as u16)
        });
        out
    }

    /// Every pixel composited over `background`, as straight R, G, B, A values in [0, 1]
    /// (unclamped), pixel by pixel, handed to `put`.
    fn straight(&self, background: [f64; 4], mut put: impl FnMut(f64)) {
        let opaque = background[3] == 1.0;
        for p in &self.pixels {
            let a = p[3] as f64;
            if opaque {
                for k in 0..3 {
                    put(p[k] as f64 + (1.0 - a) * background[k]);
                }
                put(a + (1.0 - a) * background[3]);
                continue;
            }
            let k = (1.0 - a) * background[3];
            let a2 = a + k;
            for c in 0..3 {
                let premul = p[c] as f64 + k * background[c];
                put(if a2 > 0.0 { premul / a2 } else { 0.0 });
            }
            put(a2);
        }
    }

    /// The file bytes of this image in `format`, composited over `background`.
    pub fn encode(&self, format: ImageFormat, background: [f64; 4]) -> Result<Vec<u8>> {
        use image::ImageEncoder;
        let mut buf = Vec::new();
        let (w, h) = (self.width, self.height);
        let fail = |e: image::ImageError| {
            Error::Unsupported(format!(
                "{format:?} encoding of a {w}x{h} image failed: {e}"
            ))
        };
        match format {
            ImageFormat::Png => image::codecs::png::PngEncoder::new(&mut buf)
                .write_image(
                    &self.to_rgba8(background),
                    w,
                    h,
                    image::ExtendedColorType::Rgba8,
                )
                .map_err(fail)?,
            ImageFormat::Png16 => {
                let px = self.to_rgba16(background);
                let bytes: Vec<u8> = px.iter().flat_map(|v| v.to_ne_bytes()).collect();
                image::codecs::png::PngEncoder::new(&mut buf)
                    .write_image(&bytes, w, h, image::ExtendedColorType::Rgba16)
                    .map_err(fail)?
            }
            ImageFormat::Tiff => {
                image::codecs::tiff::TiffEncoder::new(std::io::Cursor::new(&mut buf))
                    .write_image(
                        &self.to_rgba8(background),
                        w,
                        h,
                        image::ExtendedColorType::Rgba8,
                    )
                    .map_err(fail)?
            }
            ImageFormat::Jpeg => {
                if w > 65535 || h > 65535 {
                    return Err(Error::TooLarge(format!(
                        "JPEG holds at most 65535 pixels per side, the image is {w}x{h}"
                    )));
                }
                let rgb: Vec<u8> = self
                    .composited(background)
                    .iter()
                    .flat_map(|p| [to8(p[0]), to8(p[1]), to8(p[2])])
                    .collect();
                image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, 92)
                    .write_image(&rgb, w, h, image::ExtendedColorType::Rgb8)
                    .map_err(fail)?
            }
            ImageFormat::Exr => {
                let f: Vec<u8> = self
                    .composited(background)
                    .iter()
                    .flat_map(|p| p.map(|x| x as f32))
                    .flat_map(f32::to_le_bytes)
                    .collect();
                image::codecs::openexr::OpenExrEncoder::new(std::io::Cursor::new(&mut buf))
                    .write_image(&f, w, h, image::ExtendedColorType::Rgba32F)
                    .map_err(fail)?
            }
        }
        Ok(buf)
    }

    /// OpenEXR bytes of the image as [`ImageFormat::Exr`] writes it (float R, G, B, A over
    /// `background`) with `extra` float channels beside them (one value per pixel, row 0 at
    /// the top, NaN kept): the mode's values, the depth. A channel of the wrong length is an
    /// error.
    pub fn encode_exr_with(&self, background: [f64; 4], extra: &[ExrChannel]) -> Result<Vec<u8>> {
        use exr::prelude::{
            AnyChannel, AnyChannels, Encoding, FlatSamples, Layer, LayerAttributes, SmallVec,
            WritableImage,
        };
        let n = self.pixels.len();
        if let Some(c) = extra.iter().find(|c| c.values.len() != n) {
            return Err(Error::Unsupported(format!(
                "the EXR channel {} has {} values for {n} pixels",
                c.name,
                c.values.len()
            )));
        }
        let comp = self.composited(background);
        let mut channels: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
        for (k, name) in ["R", "G", "B", "A"].iter().enumerate() {
            let v: Vec<f32> = comp.iter().map(|p| p[k] as f32).collect();
            channels.push(AnyChannel::new(*name, FlatSamples::F32(v)));
        }
        for c in extra {
            channels.push(AnyChannel::new(c.name, FlatSamples::F32(c.values.to_vec())));
        }
        let size = (self.width as usize, self.height as usize);
        let layer = Layer::new(
            size,
            LayerAttributes::default(),
            Encoding::FAST_LOSSLESS,
            AnyChannels::sort(channels),
        );
        let mut buf = Vec::new();
        exr::prelude::Image::from_layer(layer)
            .write()
            .to_buffered(std::io::Cursor::new(&mut buf))
            .map_err(|e| Error::Unsupported(format!("encoding the EXR image: {e}")))?;
        Ok(buf)
    }

    /// The `.npy` bytes of the image: float32, shape (H, W, 4), premultiplied RGBA before
    /// the background.
    pub fn npy_bytes(&self) -> Vec<u8> {
        let flat: Vec<f32> = self.pixels.iter().flatten().copied().collect();
        npy_bytes_f32(&[self.height as usize, self.width as usize, 4], &flat)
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
