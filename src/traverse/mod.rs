//! Ray traversal of the tet mesh (Garrity's walk).
//!
//! - [`ray`]: rays and the per-ray projection frame;
//! - [`predicates`]: the exact, symbolically perturbed orientation test all decisions use;
//! - [`bvh`]: entry location (BVH over boundary faces);
//! - [`walk`]: the walk through face adjacency, producing [`crate::integrate::Segment`]s.
//!
//! How consistency is guaranteed: every vertex is projected onto the plane perpendicular to
//! the ray (coordinates computed the same way wherever the vertex is met). The ray is the
//! origin of that plane, perturbed symbolically by `(ε, ε²)`. Whether the ray crosses a face
//! depends only on the signs of the three edge orientations (exact predicates, plus the
//! perturbation when one is exactly zero), so both tets sharing a face agree on it. For any
//! four projected points, a generic point lies in exactly 0 or 2 of the 4 triangles, so every
//! tet the ray enters has exactly one other crossed face: the walk cannot leak or branch,
//! it visits each tet at most once per ray, and it ends on a boundary face.

pub mod bvh;
pub mod predicates;
pub mod raster;
pub mod ray;
pub mod walk;

pub use ray::Ray;
pub use walk::{Scalars, TraceScratch, TraceStats, Tracer};

use crate::integrate::SegmentSink;

/// Anything that turns a ray into segments pushed front to back into a sink: the tet walker
/// ([`Tracer`]) and the uniform-grid marcher. The renderer and the integrators are shared.
pub trait RaySource: Sync {
    /// Per-thread scratch memory.
    type Scratch: Default + Send;
    /// Push the segments of `ray` (with `t >= 0`) into `sink` until it says stop.
    fn trace_ray<S: SegmentSink>(
        &self,
        ray: &Ray,
        sink: &mut S,
        scratch: &mut Self::Scratch,
        stats: &mut TraceStats,
    );
}

impl RaySource for Tracer<'_> {
    type Scratch = TraceScratch;
    fn trace_ray<S: SegmentSink>(
        &self,
        ray: &Ray,
        sink: &mut S,
        scratch: &mut TraceScratch,
        stats: &mut TraceStats,
    ) {
        self.trace(ray, sink, scratch, stats)
    }
}
