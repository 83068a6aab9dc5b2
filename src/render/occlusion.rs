//! Occluders: what is opaque in front of the volume's far end — opaque surfaces, another
//! renderer's depth image. A driver asks [`Occluders::first_hit`] for each ray, limits the
//! ray there (`Ray::with_t_max`), shades the volume in front, and composites the occluder's
//! colour behind it ([`composite_behind`]).

use std::marker::PhantomData;

use crate::base::ray::Ray;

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
}

/// The occluders of one frame (none yet: surfaces and depth input plug in here).
#[derive(Debug, Clone, Copy, Default)]
pub struct Occluders<'a> {
    _frame: PhantomData<&'a ()>,
}

impl Occluders<'_> {
    /// No occluders: every ray runs to its far end.
    pub fn none() -> Self {
        Self::default()
    }
    /// Whether there is nothing to test.
    pub fn is_empty(&self) -> bool {
        true
    }
    /// The first occluder along `ray`, the ray through pixel (`row`, `col`).
    #[inline]
    pub fn first_hit(&self, _ray: &Ray, _row: u32, _col: u32) -> Option<Occlusion> {
        None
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
