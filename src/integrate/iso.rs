//! Isosurfaces: exact roots of the linear scalar inside each segment.
//!
//! A surface at value `v` is crossed in a segment when `v` lies in the closed range of its
//! endpoint scalars; a crossing exactly at a shared endpoint is reported once (the
//! integrator remembers the last crossing distance per surface). A touch (the field reaches
//! `v` and turns back) counts.

use super::Segment;

/// Most isosurfaces in one scene.
pub const MAX_ISOSURFACES: usize = 16;

/// One isosurface with its own colour and opacity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsoSurface {
    /// The isovalue.
    pub value: f64,
    /// Linear RGB in [0, 1].
    pub color: [f64; 3],
    /// Opacity in [0, 1] (1: opaque first hit).
    pub opacity: f64,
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
