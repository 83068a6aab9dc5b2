//! Isosurfaces: exact roots of the linear scalar inside each segment.
//!
//! A surface at value `v` is crossed in a segment when `v` lies in the closed range of its
//! endpoint scalars; a crossing exactly at a shared endpoint is reported once (the
//! integrator remembers the last crossing distance per surface). A touch (the field reaches
//! `v` and turns back) counts.

use glam::DVec3;

use super::Segment;

/// Most isosurfaces in one scene.
pub const MAX_ISOSURFACES: usize = 16;

/// One isosurface with its own colour and opacity.
#[derive(Debug, Clone, PartialEq)]
pub struct IsoSurface {
    /// The isovalue.
    pub value: f64,
    /// Linear RGB in [0, 1] (where [`IsoSurface::color_by`] gives no colour: the render
    /// has no source for it).
    pub color: [f64; 3],
    /// Opacity in [0, 1] (1: opaque first hit).
    pub opacity: f64,
    /// Colour the surface by another field's value where the ray hits it, instead of
    /// `color`.
    pub color_by: Option<ColorBy>,
}

/// An isosurface coloured by another field: at each hit the field's value there (linear
/// interpolation in the tet for a point field, the cell's value for a cell field; the
/// magnitude of a vector field) is placed on the transfer function's colour range as the
/// position it has in `range` (on the transfer function's scale, linear or log), and the
/// colour there is the surface's.
#[derive(Debug, Clone, PartialEq)]
pub struct ColorBy {
    /// The field's name.
    pub field: String,
    /// The field values spread over the colour range; `None`: the field's data range
    /// (finite values).
    pub range: Option<[f64; 2]>,
}

/// Colours of the isosurfaces that are coloured by another field ([`ColorBy`]), made by the
/// render for the data (the integrators know nothing of meshes).
pub trait IsoColors: Sync + std::fmt::Debug {
    /// The colour of isosurface `iso` (its index in the scene's list) at world point `x` in
    /// cell `cell`; `None`: the surface's own colour.
    fn color(&self, iso: usize, cell: u32, x: DVec3) -> Option<[f64; 3]>;
}

/// The ray distance where `seg` reaches `v`, if it does (exact root of the linear scalar;
/// the endpoints themselves when `v` equals an endpoint value).
#[inline]
pub fn crossing(seg: &Segment, v: f64) -> Option<f64> {
    let (s0, s1) = (seg.s0, seg.s1);
    if s0 == v {
        return Some(seg.t0);
    }
    if s1 == v {
        return Some(seg.t1);
    }
    if (s0 < v) == (s1 < v) {
        return None;
    }
    let x = (v - s0) / (s1 - s0);
    Some((seg.t0 + x * (seg.t1 - seg.t0)).clamp(seg.t0, seg.t1))
}
