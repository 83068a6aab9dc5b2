//! One frame's work, as every image driver receives it: what to trace, how each pixel is
//! shaded, what occludes the volume, and which outputs to keep.

use super::occlusion::Occluders;
use crate::base::camera::Camera;
use crate::integrate::compositing::{PixelSetup, PixelValue};

/// What an image driver ([`super::render_tiles`], [`super::render_adaptive`]) shades.
pub struct Frame<'a, Src> {
    /// The ray source (tet walker or grid marcher).
    pub src: &'a Src,
    /// The camera, with the image size.
    pub camera: &'a Camera,
    /// The per-ray integrator's setup (scheme, transfer function, gradients, depth threshold).
    pub setup: &'a PixelSetup<'a>,
    /// Opaque surfaces and depth input ending rays early.
    pub occluders: &'a Occluders<'a>,
    /// The region (connected component) of each cell of the ray source, for samplers that
    /// refine where neighbouring rays first meet different regions; `None`: one region.
    pub regions: Option<&'a [u32]>,
    /// Keep the value image (the scheme's quantity per pixel).
    pub values: bool,
    /// Secondary rays (shadows) lost so far, added to the frame's `lost_rays` when it is
    /// done; `None`: no secondary rays.
    pub secondary_lost: Option<&'a (dyn Fn() -> u64 + Sync)>,
}

/// One pixel's results, as stored in the outputs: premultiplied RGBA, the mode's value,
/// the depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PixelOut {
    pub rgba: [f32; 4],
    pub value: f32,
    pub depth: f32,
}

impl From<PixelValue> for PixelOut {
    #[inline]
    fn from(p: PixelValue) -> Self {
        PixelOut {
            rgba: p.rgba.map(|x| x as f32),
            value: p.value as f32,
            depth: p.depth as f32,
        }
    }
}
