//! Occluders: what is opaque in front of the volume's far end — opaque surfaces, another
//! renderer's depth image. A driver asks [`Occluders::first_hit`] for each ray, limits the
//! ray there (`Ray::with_t_max`), shades the volume in front, and composites the occluder's
//! colour behind it ([`composite_behind`]).
//!
//! - **Surfaces** (the scene's `surfaces`): the nearest triangle hit of all surfaces; its
//!   colour is the surface's flat colour (`"lighting": "none"`) or Blinn–Phong with the
//!   scene's `shading` (default shading when the scene has none) and the surface normal
//!   turned towards the viewer (`"shaded"`), clamped to [0, 1]; opaque.
//! - **A depth image** ([`DepthImage`], `RenderOptions::depth_in`, the CLI's `--depth-in`):
//!   per pixel a ray distance where the ray ends (NaN or +∞: it does not). It ends the ray
//!   transparently (`rgba` zero): the image is the volume in front, premultiplied, to be
//!   composited over the other renderer's opaque image.
//!
//! - **The outline** ([`OutlineLines`], the scene's `"outline"`): the 12 edges of the
//!   data's bounding box as lines of a constant width in pixels. The ray through image
//!   point `p` (pixel coordinates) meets a line when `p` is within half the width of the
//!   edge's projection (the edge cut at the near plane first); it meets it at the ray
//!   distance of the edge point that projects nearest `p` (perspective-correct), as an
//!   opaque occluder of the line's colour. The volume in front is composited over it.
//!
//! Whichever is nearer ends the ray (a surface exactly at the depth image's distance wins).

use glam::{DVec2, DVec3};

use crate::base::camera::{Camera, Projection};
use crate::base::error::{Error, Location, Result};
use crate::base::ray::Ray;
use crate::integrate::shading::Shading;
use crate::scene::SceneSurface;
use crate::surface::{Lighting, DEFAULT_COLOR};

/// Where something opaque ends a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Occlusion {
    /// Ray distance of the hit (world units, `> 0`).
    pub t: f64,
    /// Colour seen there, premultiplied RGBA (opaque occluders have alpha 1).
    pub rgba: [f64; 4],
    /// Which occluder: the surface's index in the scene, or [`Occlusion::DEPTH_IMAGE`].
    pub id: u32,
}

impl Occlusion {
    /// The `id` of a hit given by a depth image.
    pub const DEPTH_IMAGE: u32 = u32::MAX - 1;
    /// The `id` of the cap of a clipped volume (the cut face), in a [`super::RayProbe`].
    pub const CAP: u32 = u32::MAX - 2;
    /// The `id` of a hit on the outline ([`OutlineLines`]).
    pub const OUTLINE: u32 = u32::MAX - 3;
}

/// An axis-aligned box, world units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundingBox {
    /// Smallest corner.
    pub min: DVec3,
    /// Largest corner.
    pub max: DVec3,
}

/// One box edge as one camera sees it: the part in front of the near plane, in world and in
/// pixel coordinates, with its view depths (perspective-correct interpolation).
#[derive(Debug, Clone, Copy)]
struct ProjectedEdge {
    a: DVec3,
    b: DVec3,
    pa: DVec2,
    pb: DVec2,
    za: f64,
    zb: f64,
}

/// The outline of a box for one camera: its 12 edges as opaque lines `width` pixels wide.
#[derive(Debug, Clone)]
pub struct OutlineLines {
    edges: Vec<ProjectedEdge>,
    rgba: [f64; 4],
    half_width: f64,
    perspective: bool,
}

impl OutlineLines {
    /// The edges of `bounds` seen by `camera`, in straight colour `rgb` (opaque), `width`
    /// pixels wide. Edges are cut at the near plane (view depth `1e-9` of the scene's size
    /// in front of a perspective eye, the image plane of an orthographic camera); edges
    /// wholly behind it are dropped.
    pub fn new(bounds: &BoundingBox, camera: &Camera, rgb: [f64; 3], width: f64) -> OutlineLines {
        let (lo, hi) = (bounds.min, bounds.max);
        let corner = |i: usize| {
            DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        };
        let perspective = matches!(camera.projection(), Projection::Perspective { .. });
        let size = (hi - lo).length() + (0.5 * (lo + hi) - camera.eye()).length();
        let near = if perspective { 1e-9 * size } else { 0.0 };
        let depth = |p: DVec3| (p - camera.eye()).dot(camera.forward());
        let mut edges = Vec::with_capacity(12);
        for i in 0..8usize {
            for bit in [1usize, 2, 4] {
                if i & bit != 0 {
                    continue;
                }
                let (mut a, mut b) = (corner(i), corner(i | bit));
                let (za, zb) = (depth(a), depth(b));
                if za < near && zb < near {
                    continue;
                }
                // Cut at the near plane.
                if za < near {
                    a = a + (b - a) * ((near - za) / (zb - za));
                } else if zb < near {
                    b = b + (a - b) * ((near - zb) / (za - zb));
                }
                let (Some(pa), Some(pb)) = (project(camera, a), project(camera, b)) else {
                    continue;
                };
                edges.push(ProjectedEdge {
                    a,
                    b,
                    pa,
                    pb,
                    za: depth(a).max(near),
                    zb: depth(b).max(near),
                });
            }
        }
        OutlineLines {
            edges,
            rgba: [rgb[0], rgb[1], rgb[2], 1.0],
            half_width: 0.5 * width,
            perspective,
        }
    }

    /// The pixels (column, row) of a `width × height` image whose centre is within half the
    /// line width plus one pixel of an edge's projection: every pixel any of whose rays
    /// (centre, sub-pixel or tent-warped) can meet a line. Samplers that do not trace
    /// every pixel trace these.
    pub fn pixels(&self, width: u32, height: u32) -> Vec<[u32; 2]> {
        let r = self.half_width + 1.0;
        let mut seen = std::collections::HashSet::new();
        let mut out = Vec::new();
        for e in &self.edges {
            let lo = e.pa.min(e.pb) - DVec2::splat(r);
            let hi = e.pa.max(e.pb) + DVec2::splat(r);
            let x0 = lo.x.floor().max(0.0) as u32;
            let y0 = lo.y.floor().max(0.0) as u32;
            let x1 = hi.x.ceil().min(width as f64).max(0.0) as u32;
            let y1 = hi.y.ceil().min(height as f64).max(0.0) as u32;
            let ab = e.pb - e.pa;
            let l2 = ab.length_squared();
            for y in y0..y1 {
                for x in x0..x1 {
                    let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                    let u = if l2 > 0.0 {
                        ((p - e.pa).dot(ab) / l2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    if (e.pa + ab * u - p).length() <= r && seen.insert((x, y)) {
                        out.push([x, y]);
                    }
                }
            }
        }
        out
    }

    /// The nearest line the ray `ray` through image point (`x`, `y`) (pixel coordinates:
    /// column + fraction, row + fraction) meets, at `t > 0`.
    pub fn hit(&self, ray: &Ray, x: f64, y: f64) -> Option<Occlusion> {
        let p = DVec2::new(x, y);
        let mut best: Option<Occlusion> = None;
        for e in &self.edges {
            let ab = e.pb - e.pa;
            let l2 = ab.length_squared();
            let u = if l2 > 0.0 {
                ((p - e.pa).dot(ab) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            if (e.pa + ab * u - p).length() > self.half_width {
                continue;
            }
            // The edge point that projects to screen parameter u: 1/z is linear on screen.
            let s = if self.perspective {
                let inv = (1.0 - u) / e.za + u / e.zb;
                if inv > 0.0 {
                    (u / e.zb / inv).clamp(0.0, 1.0)
                } else {
                    u
                }
            } else {
                u
            };
            let q = e.a + (e.b - e.a) * s;
            let t = (q - ray.origin).dot(ray.dir);
            if t.is_nan() || t <= 0.0 || best.is_some_and(|b| b.t <= t) {
                continue;
            }
            best = Some(Occlusion {
                t,
                rgba: self.rgba,
                id: Occlusion::OUTLINE,
            });
        }
        best
    }
}

/// The pixel coordinates (column, row, continuous; pixel centres at `i + ½`) of `p`, which
/// must be in front of a perspective camera; `None` when it projects to no finite point.
pub fn project(camera: &Camera, p: DVec3) -> Option<DVec2> {
    let v = p - camera.eye();
    let (w, h) = (camera.width() as f64, camera.height() as f64);
    let aspect = w / h;
    let (x, y) = match camera.projection() {
        Projection::Perspective { fov_y_deg } => {
            let z = v.dot(camera.forward());
            let th = (fov_y_deg.to_radians() * 0.5).tan();
            (
                v.dot(camera.right()) / (z * th * aspect),
                v.dot(camera.up()) / (z * th),
            )
        }
        Projection::Orthographic { height } => {
            let hh = 0.5 * height;
            (
                v.dot(camera.right()) / (hh * aspect),
                v.dot(camera.up()) / hh,
            )
        }
    };
    let q = DVec2::new(0.5 * (x + 1.0) * w, 0.5 * (1.0 - y) * h);
    q.is_finite().then_some(q)
}

/// Per-pixel ray distances where rays end (H×W, row 0 at the top, world units along each
/// ray from its origin); NaN or +∞: the ray is not limited there.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `height × width` distances, row-major.
    pub t: Vec<f32>,
}

impl DepthImage {
    /// A depth image from distances; every value must be NaN, +∞ or a number `> 0` (the
    /// message names the first pixel that is not).
    pub fn new(width: u32, height: u32, t: Vec<f32>) -> std::result::Result<DepthImage, String> {
        if t.len() as u64 != width as u64 * height as u64 {
            return Err(format!("{} values for a {width}x{height} image", t.len()));
        }
        if let Some(i) = t.iter().position(|&x| !(x.is_nan() || x > 0.0)) {
            let w = width.max(1) as usize;
            return Err(format!(
                "depth {} at row {}, column {}: distances must be > 0 (NaN or inf: no limit)",
                t[i],
                i / w,
                i % w
            ));
        }
        Ok(DepthImage { width, height, t })
    }

    /// Parse a `.npy` file's bytes: float32 (`<f4`), C order, shape (H, W). `path` names
    /// the file in errors.
    pub fn from_npy(bytes: &[u8], path: &std::path::Path) -> Result<DepthImage> {
        let err = |loc: Location, m: String| Error::parse(path, loc, m);
        if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
            return Err(err(
                Location::Byte(0),
                "not a .npy file (expected the \\x93NUMPY magic)".into(),
            ));
        }
        let (hlen, start): (usize, usize) = match bytes[6] {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
            2 | 3 if bytes.len() >= 12 => (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            ),
            v => {
                return Err(err(
                    Location::Byte(6),
                    format!("unsupported .npy version {v}"),
                ))
            }
        };
        let header = bytes
            .get(start..start.saturating_add(hlen))
            .ok_or_else(|| {
                err(
                    Location::Byte(8),
                    format!(
                        "the header claims {hlen} bytes, the file has {}",
                        bytes.len()
                    ),
                )
            })?;
        let header = std::str::from_utf8(header).map_err(|_| {
            err(
                Location::Byte(start as u64),
                "the header is not text".into(),
            )
        })?;
        let field = |key: &str| -> Option<&str> {
            let i = header.find(&format!("'{key}'"))?;
            let rest = header[i + key.len() + 2..].trim_start().strip_prefix(':')?;
            Some(rest.trim_start())
        };
        let hdr = Location::Element("header".into());
        let descr = field("descr")
            .and_then(|r| r.strip_prefix('\''))
            .and_then(|r| r.split('\'').next())
            .ok_or_else(|| err(hdr.clone(), "no 'descr' in the header".into()))?;
        if descr != "<f4" && descr != "=f4" {
            return Err(err(
                hdr,
                format!(
                    "dtype '{}': a depth image must be float32 ('<f4')",
                    crate::base::text::short(descr)
                ),
            ));
        }
        if field("fortran_order").is_some_and(|r| r.starts_with("True")) {
            return Err(err(hdr, "Fortran-order arrays are not supported".into()));
        }
        let shape = field("shape")
            .and_then(|r| r.strip_prefix('('))
            .and_then(|r| r.split(')').next())
            .ok_or_else(|| err(hdr.clone(), "no 'shape' in the header".into()))?;
        let dims: Vec<&str> = shape
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .collect();
        let parsed: Option<Vec<u32>> = dims.iter().map(|d| d.parse().ok()).collect();
        let (h, w) = match parsed.as_deref() {
            Some([h, w]) => (*h, *w),
            _ => {
                return Err(err(
                    hdr,
                    format!(
                        "shape ({}): a depth image is (height, width)",
                        crate::base::text::short(shape)
                    ),
                ))
            }
        };
        let data = &bytes[start + hlen..];
        let need = w as u64 * h as u64 * 4;
        if data.len() as u64 != need {
            return Err(err(
                Location::Byte((start + hlen) as u64),
                format!(
                    "shape ({h}, {w}) needs {need} bytes of data, the file has {}",
                    data.len()
                ),
            ));
        }
        let t = data
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        DepthImage::new(w, h, t).map_err(|m| err(Location::None, m))
    }

    /// Read a `.npy` depth image (see [`DepthImage::from_npy`]).
    pub fn read(path: &std::path::Path) -> Result<DepthImage> {
        let bytes = crate::io::binary::read_companion(path)?;
        DepthImage::from_npy(&bytes, path)
    }

    /// The distance at pixel (`row`, `col`) when it limits the ray.
    #[inline]
    pub fn at(&self, row: u32, col: u32) -> Option<f64> {
        let t = *self
            .t
            .get(row as usize * self.width as usize + col as usize)?;
        (t > 0.0 && t.is_finite()).then_some(t as f64)
    }
}

/// The occluders of one frame: the scene's surfaces and an optional depth image.
#[derive(Debug, Clone, Copy, Default)]
pub struct Occluders<'a> {
    surfaces: &'a [SceneSurface],
    shading: Option<&'a Shading>,
    depth: Option<&'a DepthImage>,
    outline: Option<&'a OutlineLines>,
}

impl<'a> Occluders<'a> {
    /// No occluders: every ray runs to its far end.
    pub fn none() -> Self {
        Self::default()
    }
    /// The scene's `surfaces` (shaded ones with `shading`) and a depth image. The depth
    /// image must have the camera's size (checked by the caller, [`super::render_source`]).
    pub fn new(
        surfaces: &'a [SceneSurface],
        shading: &'a Shading,
        depth: Option<&'a DepthImage>,
    ) -> Self {
        Occluders {
            surfaces,
            shading: Some(shading),
            depth,
            outline: None,
        }
    }
    /// These occluders and the outline `lines`.
    pub fn with_outline(self, lines: Option<&'a OutlineLines>) -> Self {
        Occluders {
            outline: lines,
            ..self
        }
    }
    /// Whether there is nothing to test (besides the outline).
    pub fn is_empty(&self) -> bool {
        self.surfaces.is_empty() && self.depth.is_none()
    }
    /// The outline, if any.
    pub fn outline(&self) -> Option<&'a OutlineLines> {
        self.outline
    }
    /// The outline's first line along `ray`, the ray through image point (`x`, `y`)
    /// (pixel coordinates; see [`OutlineLines::hit`]), whatever the clipping.
    #[inline]
    pub fn outline_hit(&self, ray: &Ray, x: f64, y: f64) -> Option<Occlusion> {
        self.outline.and_then(|o| o.hit(ray, x, y))
    }
    /// The first occluder along `ray`, the ray through pixel (`row`, `col`).
    #[inline]
    pub fn first_hit(&self, ray: &Ray, row: u32, col: u32) -> Option<Occlusion> {
        self.first_hit_from(ray, row, col, 0.0)
    }

    /// The first occluder along `ray` at `t ≥ t_min` (surfaces clipped away in front of
    /// `t_min` do not count; a depth-image distance is kept as it is, even before
    /// `t_min`).
    #[inline]
    pub fn first_hit_from(&self, ray: &Ray, row: u32, col: u32, t_min: f64) -> Option<Occlusion> {
        // Surfaces are searched along the part of the ray from `t_min` on.
        let shifted;
        let (query, offset) = if t_min > 0.0 {
            shifted = Ray {
                origin: ray.at(t_min),
                dir: ray.dir,
                t_max: ray.t_max - t_min,
            };
            (&shifted, t_min)
        } else {
            (ray, 0.0)
        };
        let ray = query;
        let mut best = self.depth.and_then(|d| d.at(row, col)).map(|t| Occlusion {
            t,
            rgba: [0.0; 4],
            id: Occlusion::DEPTH_IMAGE,
        });
        for (i, s) in self.surfaces.iter().enumerate() {
            let limit = best.map_or(f64::INFINITY, |b| b.t - offset);
            let Some(mut h) = s.geometry.first_hit(ray, limit) else {
                continue;
            };
            h.t += offset;
            // Another surface at exactly the same distance: the first one listed.
            if best.is_some_and(|b| b.id != Occlusion::DEPTH_IMAGE && h.t >= b.t) {
                continue;
            }
            let base = s
                .color
                .or_else(|| {
                    s.geometry
                        .mesh()
                        .colors
                        .as_ref()
                        .map(|c| c[h.triangle as usize])
                })
                .unwrap_or(DEFAULT_COLOR);
            let rgb = match (s.lighting, self.shading) {
                (Lighting::Shaded, Some(sh)) => {
                    let (f, sp) = sh.factors(s.geometry.normal_at(&h), ray.dir);
                    base.map(|c| (c * f + sp).clamp(0.0, 1.0))
                }
                _ => base,
            };
            best = Some(Occlusion {
                t: h.t,
                rgba: [rgb[0], rgb[1], rgb[2], 1.0],
                id: i as u32,
            });
        }
        best
    }
}

/// `front` (premultiplied, the volume in front of the occluder) over `back` (premultiplied).
#[inline]
pub fn composite_behind(front: [f64; 4], back: [f64; 4]) -> [f64; 4] {
    let k = 1.0 - front[3];
    [
        front[0] + k * back[0],
        front[1] + k * back[1],
        front[2] + k * back[2],
        front[3] + k * back[3],
    ]
}
