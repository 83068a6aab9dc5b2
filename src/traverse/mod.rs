//! Ray traversal of the tet mesh (Garrity's walk): a ray → front-to-back
//! [`Segment`](crate::integrate::Segment)s pushed into any
//! [`SegmentSink`].
//!
//! - [`frame`]: the per-ray projection frame;
//! - [`predicates`]: the exact, symbolically perturbed orientation test all decisions use;
//! - [`crossing`]: the ray–face crossing test, shared by the entry search and the walk;
//! - [`bvh`]: the boundary-face BVH (the entry aggregate), built once per mesh;
//! - [`raster`]: boundary faces binned per image tile, once per frame;
//! - [`tracer`]: the entry strategies and the driver that walks a ray's passes;
//! - [`walk`]: the walk of one pass through face adjacency.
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
pub mod crossing;
pub mod frame;
pub mod predicates;
pub mod raster;
pub mod tracer;
pub mod walk;

pub use crate::base::ray::Ray;
pub use tracer::{EntryStrategy, Scalars, TraceScratch, TraceStats, Tracer};

use crate::base::transfer::TransparentRange;
use crate::integrate::skip::TransparentCells;
use crate::integrate::SegmentSink;

/// Anything that turns a ray into segments pushed front to back into a sink: the tet walker
/// ([`Tracer`]) and the uniform-grid marcher. Both honour the ray's far limit `t_max`. The
/// renderer and the integrators are shared.
pub trait RaySource: Sync {
    /// Per-thread scratch memory.
    type Scratch: Default + Send;
    /// Push the segments of `ray` (with `0 ≤ t ≤ ray.t_max`) into `sink` until it says stop.
    fn trace_ray<S: SegmentSink>(
        &self,
        ray: &Ray,
        sink: &mut S,
        scratch: &mut Self::Scratch,
        stats: &mut TraceStats,
    );
    /// The cells (numbered as in this source's segments) whose whole scalar range lies in
    /// one of `ranges`, for the exact integrator to skip; `None` when there are none or the
    /// source does not know its cells' ranges (the default).
    fn transparent_cells(&self, ranges: &[TransparentRange]) -> Option<TransparentCells> {
        let _ = ranges;
        None
    }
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
    fn transparent_cells(&self, ranges: &[TransparentRange]) -> Option<TransparentCells> {
        let mesh = self.mesh();
        let tets = mesh.tets();
        match self.scalars() {
            Scalars::Point(s) => TransparentCells::build(tets.len(), ranges, |c| {
                let v = tets[c].map(|i| s[i as usize]);
                if v.iter().any(|x| x.is_nan()) {
                    return (f64::NAN, f64::NAN);
                }
                (
                    v[0].min(v[1]).min(v[2].min(v[3])),
                    v[0].max(v[1]).max(v[2].max(v[3])),
                )
            }),
            Scalars::Cell(s) => TransparentCells::build(tets.len(), ranges, |c| (s[c], s[c])),
        }
    }
}
