//! The light's transmittance `T` for self-shadowing ([`crate::integrate::shadow`]) on a tet
//! mesh: secondary walks toward the light through every part of the mesh, exact optical
//! depth per piece of the transfer function.
//!
//! **Secondary rays.** `T(x)` is the transmittance of the path from `x` toward the light.
//! The walk traces that path from the light's side: the ray starts at
//! `q = x − R·d̂` (`d̂` the direction the light travels, `R` large enough that `q` lies
//! outside the mesh's bounding sphere), travels along `d̂` and ends at `t_max = R`, i.e. at
//! `x`. Optical depth does not depend on the direction a path is walked, and a ray that
//! starts outside the mesh finds every entry (re-entries of non-convex meshes, several
//! components) through the boundary BVH, so a point on a vertex, edge or face of the mesh is
//! no degenerate start: it is where the ray ends. Rays through vertices and along edges and
//! faces on the way are resolved by the walk's symbolic perturbation. With clipping, only
//! the part of the path in the kept region counts (clipped-away material casts no shadow).
//!
//! **Vertex method.** `T` at every vertex (one secondary walk each, in parallel), linear in
//! each tet ([`VertexShadowField`]). The values depend on the light direction, the transfer
//! function, the scalar values and the clipping, not on the camera: the mesh keeps the last
//! set in its derived slot ([`vertex_transmittance`]), so an orbit or repeated frames build
//! once, and a change of any of those (a field swap, a series step) rebuilds.
//!
//! **Exact method.** `T` by a secondary walk from each sample point ([`ExactShadowField`]).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use glam::DVec3;
use rayon::prelude::*;

use crate::base::clip::Clipping;
use crate::base::error::Result;
use crate::base::ray::Ray;
use crate::base::transfer::TransferFunction;
use crate::integrate::iso::IsoSurface;
use crate::integrate::shadow::{OpticalDepth, ShadowField, ShadowMethod, SurfaceOcclusion};
use crate::mesh::Mesh;
use crate::traverse::{Scalars, TraceScratch, TraceStats, Tracer};

/// The distance `R` of a secondary ray's start from its end point `p`: beyond the mesh's
/// bounding sphere in every direction.
fn reach(mesh: &Mesh, p: DVec3) -> f64 {
    let (lo, hi) = mesh.bounds();
    let c = 0.5 * (lo + hi);
    let diag = (hi - lo).length();
    (p - c).length() + 1.01 * diag
}

/// How far a sample point is moved toward the centroid of its tet, relative to their
/// distance (see [`transmittance_to_light`]).
pub const NUDGE: f64 = 1e-10;

/// `T` at `p` for light travelling along `direction` (normalised here): the optical depth
/// of `tracer`'s scalars through `tf` on the path from `p` toward the light, through every
/// part of the mesh, restricted to `clip`'s kept region (see the module documentation).
///
/// `p` on the mesh's boundary with the path running inside a boundary face's plane (a
/// vertex or face of an axis-aligned grid lit along an axis) has two limits, inside and
/// outside the mesh; the value wanted is the one seen from inside `cell`, the tet `p` is
/// used in. So `p` is first moved toward `cell`'s centroid by [`NUDGE`] of their distance:
/// the path ends strictly inside `cell` (T changes by about `NUDGE·κ·h`, h the tet's size).
#[allow(clippy::too_many_arguments)]
pub fn transmittance_to_light(
    tracer: &Tracer,
    tf: &TransferFunction,
    clip: &Clipping,
    direction: DVec3,
    p: DVec3,
    cell: Option<u32>,
    scratch: &mut TraceScratch,
    stats: &mut TraceStats,
) -> f64 {
    let Some(path) = path_to_light(tracer.mesh(), clip, direction, p, cell) else {
        return 1.0;
    };
    let mut sink = OpticalDepth::new(tf, path.t_lo, path.t_hi);
    tracer.trace(&path.ray, &mut sink, scratch, stats);
    sink.transmittance()
}

/// A secondary ray from the light's side to a point (see the module documentation).
struct LightPath {
    /// Starts outside the mesh, ends (`t_max`) at the point.
    ray: Ray,
    /// The kept range of the clipping on it.
    t_lo: f64,
    t_hi: f64,
    /// The size of the point's tet (its largest distance from the centroid; 0 without one).
    cell_size: f64,
}

/// The path from the light to `p` (moved toward `cell`'s centroid by [`NUDGE`]); `None`
/// when the clipping removes all of it.
fn path_to_light(
    mesh: &Mesh,
    clip: &Clipping,
    direction: DVec3,
    p: DVec3,
    cell: Option<u32>,
) -> Option<LightPath> {
    let direction = direction.normalize();
    let (p, cell_size) = match cell {
        Some(c) if (c as usize) < mesh.num_tets() => {
            let q = mesh.tet_points(c);
            let centroid = 0.25 * (q[0] + q[1] + q[2] + q[3]);
            let size = q
                .iter()
                .map(|v| (*v - centroid).length())
                .fold(0.0, f64::max);
            (p + NUDGE * (centroid - p), size)
        }
        _ => (p, 0.0),
    };
    let r = reach(mesh, p);
    let ray = Ray {
        origin: p - r * direction,
        dir: direction,
        t_max: r,
    };
    let (t_lo, t_hi) = if clip.is_empty() {
        (0.0, r)
    } else {
        let k = clip.kept(&ray)?;
        (k.t0, k.t1)
    };
    Some(LightPath {
        ray,
        t_lo,
        t_hi,
        cell_size,
    })
}

/// How far before its end a secondary ray to an isosurface hit ignores crossings, relative
/// to the size of the hit's tet: the hit's own surface (the end point is moved by
/// [`NUDGE`] of that size, far less than this).
pub const SURFACE_END_GAP: f64 = 1e-6;

/// `T` at an isosurface hit `p` in `cell` for light travelling along `direction`: the
/// volume's optical depth of `tf` (when `tf` is given: the volume is drawn) and
/// `1 − opacity` of every isosurface of `isos` crossed on the path toward the light, within
/// `clip`'s kept region ([`SurfaceOcclusion`]). Crossings within [`SURFACE_END_GAP`] of the
/// tet's size before `p` are `p`'s own surface.
#[allow(clippy::too_many_arguments)]
pub fn surface_transmittance_to_light(
    tracer: &Tracer,
    tf: Option<&TransferFunction>,
    isos: &[IsoSurface],
    clip: &Clipping,
    direction: DVec3,
    p: DVec3,
    cell: u32,
    scratch: &mut TraceScratch,
    stats: &mut TraceStats,
) -> f64 {
    let Some(path) = path_to_light(tracer.mesh(), clip, direction, p, Some(cell)) else {
        return 1.0;
    };
    let gap = SURFACE_END_GAP * path.cell_size;
    let mut sink = SurfaceOcclusion::new(tf, isos, path.t_lo, path.t_hi, gap);
    tracer.trace(&path.ray, &mut sink, scratch, stats);
    sink.transmittance()
}

/// What one set of vertex transmittances depends on.
#[derive(Debug, Clone, PartialEq)]
struct VertexKey {
    direction: [u64; 3],
    tf: TransferFunction,
    clip: Clipping,
    cell_scalars: bool,
    values: usize,
    values_hash: u64,
}

/// How many sets of vertex transmittances a mesh keeps: one per directional light a
/// shading may have, so that a scene lit by several lights rebuilds none between frames.
pub const CACHED_SETS: usize = crate::integrate::shading::MAX_LIGHTS;

/// The mesh's last sets of vertex transmittances (kept in [`Mesh::derived`], at most
/// [`CACHED_SETS`], the least recently used dropped first) and how many sets were built
/// for it.
#[derive(Debug, Default)]
struct VertexCache {
    last: Mutex<Vec<(VertexKey, Arc<VertexTransmittance>)>>,
    builds: AtomicU64,
}

/// `T` at every vertex of a mesh for one light direction, transfer function, field and
/// clipping, with the secondary walks' counters.
#[derive(Debug, Clone)]
pub struct VertexTransmittance {
    /// `T` per mesh point, in [0, 1].
    pub values: Vec<f64>,
    /// The counters of the secondary walks (`lost_rays` is 0 on a valid mesh).
    pub stats: TraceStats,
    /// Wall-clock seconds the build took.
    pub seconds: f64,
}

/// How many vertex-transmittance sets [`vertex_transmittance`] built for `mesh` (and its
/// clones): a frame that reuses the cached set does not count.
pub fn vertex_transmittance_builds(mesh: &Mesh) -> u64 {
    mesh.derived(|_| VertexCache::default())
        .builds
        .load(Ordering::Relaxed)
}

fn hash_values(v: &[f64]) -> u64 {
    // FNV-1a over the bit patterns, 8 bytes at a time.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for x in v {
        h ^= x.to_bits();
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
        h ^= h >> 29;
    }
    h
}

/// `T` at every vertex of `tracer`'s mesh for light travelling along `direction` (unit),
/// `tf` and `clip`: a set the mesh keeps when it was built for the same direction,
/// transfer function, scalar values and clipping, else built now (one secondary walk per
/// vertex, in parallel; an array of one `f64` per vertex, charged to the memory budget
/// first) and kept (see [`CACHED_SETS`]).
pub fn vertex_transmittance(
    tracer: &Tracer,
    tf: &TransferFunction,
    direction: DVec3,
    clip: &Clipping,
) -> Result<Arc<VertexTransmittance>> {
    let mesh = tracer.mesh();
    let (cell_scalars, values) = match tracer.scalars() {
        Scalars::Point(v) => (false, v),
        Scalars::Cell(v) => (true, v),
    };
    let d = direction;
    let key = VertexKey {
        direction: [d.x.to_bits(), d.y.to_bits(), d.z.to_bits()],
        tf: tf.clone(),
        clip: clip.clone(),
        cell_scalars,
        values: values.len(),
        values_hash: hash_values(values),
    };
    let cache = mesh.derived(|_| VertexCache::default());
    let mut last = match cache.last.lock() {
        Ok(l) => l,
        Err(p) => p.into_inner(),
    };
    if let Some(i) = last.iter().position(|(k, _)| *k == key) {
        let hit = last.remove(i);
        let v = hit.1.clone();
        last.push(hit);
        return Ok(v);
    }
    let n = mesh.points().len();
    // One f64 (T) and one u32 (a tet holding the vertex) per point, beside the sets kept.
    crate::base::budget::check_items(
        || format!("the shadows' vertex transmittances of {n} points"),
        n as u128,
        12 + 8 * last.len().min(CACHED_SETS - 1) as u128,
    )?;
    let start = std::time::Instant::now();
    let mut out = vec![1.0; n];
    let points = mesh.points();
    // The lowest tet holding each vertex (u32::MAX: none; such a point is never drawn).
    let mut tet_of = vec![u32::MAX; n];
    for (t, tet) in mesh.tets().iter().enumerate() {
        for &v in tet {
            let slot = &mut tet_of[v as usize];
            if *slot == u32::MAX {
                *slot = t as u32;
            }
        }
    }
    const CHUNK: usize = 256;
    let stats = out
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(ci, chunk)| {
            let mut scratch = TraceScratch::default();
            let mut stats = TraceStats::default();
            for (k, t) in chunk.iter_mut().enumerate() {
                let i = ci * CHUNK + k;
                if tet_of[i] == u32::MAX {
                    continue;
                }
                *t = transmittance_to_light(
                    tracer,
                    tf,
                    clip,
                    d,
                    points[i],
                    Some(tet_of[i]),
                    &mut scratch,
                    &mut stats,
                );
            }
            stats
        })
        .reduce(TraceStats::default, |mut a, b| {
            a.merge(&b);
            a
        });
    let built = Arc::new(VertexTransmittance {
        values: out,
        stats,
        seconds: start.elapsed().as_secs_f64(),
    });
    cache.builds.fetch_add(1, Ordering::Relaxed);
    if last.len() >= CACHED_SETS {
        last.remove(0);
    }
    last.push((key, built.clone()));
    Ok(built)
}

/// `T` interpolated linearly in each tet from vertex values ([`ShadowMethod::Vertex`]).
#[derive(Debug, Clone, Copy)]
pub struct VertexShadowField<'a> {
    mesh: &'a Mesh,
    values: &'a [f64],
}

impl<'a> VertexShadowField<'a> {
    /// The field of `values` (one per point of `mesh`).
    pub fn new(mesh: &'a Mesh, values: &'a [f64]) -> Self {
        VertexShadowField { mesh, values }
    }
}

impl ShadowField for VertexShadowField<'_> {
    fn subdivisions(&self) -> usize {
        1
    }
    fn transmittance(&self, cell: u32, p: DVec3) -> f64 {
        let tet = self.mesh.tets()[cell as usize];
        let v = tet.map(|i| self.values[i as usize]);
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
                (l.min(x), h.max(x))
            });
        match crate::mesh::gradient::barycentric(self.mesh.tet_points(cell), p) {
            Some(l) => (l[0] * v[0] + l[1] * v[1] + l[2] * v[2] + l[3] * v[3]).clamp(lo, hi),
            None => 0.25 * (v[0] + v[1] + v[2] + v[3]),
        }
    }
}

/// `T` by a secondary walk from every sample point ([`ShadowMethod::Exact`]).
pub struct ExactShadowField<'a> {
    tracer: &'a Tracer<'a>,
    tf: &'a TransferFunction,
    clip: &'a Clipping,
    direction: DVec3,
    lost: AtomicU64,
}

impl<'a> ExactShadowField<'a> {
    /// Secondary walks through `tracer` with `tf`, `clip` and the light direction.
    pub fn new(
        tracer: &'a Tracer<'a>,
        tf: &'a TransferFunction,
        clip: &'a Clipping,
        direction: DVec3,
    ) -> Self {
        ExactShadowField {
            tracer,
            tf,
            clip,
            direction,
            lost: AtomicU64::new(0),
        }
    }
    /// Secondary rays lost so far (0 on a valid mesh).
    pub fn lost_rays(&self) -> u64 {
        self.lost.load(Ordering::Relaxed)
    }
}

impl ShadowField for ExactShadowField<'_> {
    fn subdivisions(&self) -> usize {
        crate::integrate::shadow::EXACT_SUBDIVISIONS
    }
    fn transmittance(&self, cell: u32, p: DVec3) -> f64 {
        let mut scratch = TraceScratch::default();
        let mut stats = TraceStats::default();
        let t = transmittance_to_light(
            self.tracer,
            self.tf,
            self.clip,
            self.direction,
            p,
            Some(cell),
            &mut scratch,
            &mut stats,
        );
        if stats.lost_rays > 0 {
            self.lost.fetch_add(stats.lost_rays, Ordering::Relaxed);
        }
        t
    }
}

/// The method's name in messages.
pub fn method_name(m: ShadowMethod) -> &'static str {
    match m {
        ShadowMethod::Vertex => "vertex",
        ShadowMethod::Exact => "exact",
    }
}

/// `T` at isosurface hits by a secondary walk from each ([`surface_transmittance_to_light`]).
pub struct SurfaceShadowField<'a> {
    tracer: &'a Tracer<'a>,
    /// The volume's transfer function when the volume is drawn.
    tf: Option<&'a TransferFunction>,
    isos: &'a [IsoSurface],
    clip: &'a Clipping,
    direction: DVec3,
    lost: AtomicU64,
}

impl<'a> SurfaceShadowField<'a> {
    /// Secondary walks through `tracer` for light along `direction`: the volume of `tf`
    /// (when drawn) and `isos` shadow, within `clip`'s kept region.
    pub fn new(
        tracer: &'a Tracer<'a>,
        tf: Option<&'a TransferFunction>,
        isos: &'a [IsoSurface],
        clip: &'a Clipping,
        direction: DVec3,
    ) -> Self {
        SurfaceShadowField {
            tracer,
            tf,
            isos,
            clip,
            direction,
            lost: AtomicU64::new(0),
        }
    }
    /// Secondary rays lost so far (0 on a valid mesh).
    pub fn lost_rays(&self) -> u64 {
        self.lost.load(Ordering::Relaxed)
    }
}

impl ShadowField for SurfaceShadowField<'_> {
    fn subdivisions(&self) -> usize {
        1
    }
    fn transmittance(&self, cell: u32, p: DVec3) -> f64 {
        let mut scratch = TraceScratch::default();
        let mut stats = TraceStats::default();
        let t = surface_transmittance_to_light(
            self.tracer,
            self.tf,
            self.isos,
            self.clip,
            self.direction,
            p,
            cell,
            &mut scratch,
            &mut stats,
        );
        if stats.lost_rays > 0 {
            self.lost.fetch_add(stats.lost_rays, Ordering::Relaxed);
        }
        t
    }
}

/// One light's source of `T` for the volume: a kept vertex set or secondary walks.
pub(crate) enum VolumeLight<'a> {
    Vertex {
        mesh: &'a Mesh,
        set: Arc<VertexTransmittance>,
    },
    Exact(ExactShadowField<'a>),
}

impl ShadowField for VolumeLight<'_> {
    fn subdivisions(&self) -> usize {
        match self {
            VolumeLight::Vertex { mesh, set } => {
                VertexShadowField::new(mesh, &set.values).subdivisions()
            }
            VolumeLight::Exact(f) => f.subdivisions(),
        }
    }
    fn transmittance(&self, cell: u32, p: DVec3) -> f64 {
        match self {
            VolumeLight::Vertex { mesh, set } => {
                VertexShadowField::new(mesh, &set.values).transmittance(cell, p)
            }
            VolumeLight::Exact(f) => f.transmittance(cell, p),
        }
    }
}

/// The shadow sources of one frame of a tet mesh: per light (the shading's lights in their
/// order, `None` for the headlight; or the one `shadows.direction` light of an unshaded
/// scene), the volume's and the isosurfaces'.
pub(crate) struct FrameShadows<'a> {
    volume: Vec<Option<VolumeLight<'a>>>,
    surface: Vec<Option<SurfaceShadowField<'a>>>,
    /// The unshaded scene's ambient fraction (`None`: shaded).
    ambient: Option<f64>,
}

/// What a frame's shadows are cast for.
pub(crate) struct ShadowScene<'a> {
    pub shadows: &'a crate::integrate::shadow::Shadows,
    pub tf: &'a TransferFunction,
    pub clip: &'a Clipping,
    /// The shading's lights (`None`: unshaded).
    pub lights: Option<&'a [crate::integrate::shading::Light]>,
    /// The volume is drawn (DVR).
    pub volume: bool,
    pub isosurfaces: &'a [IsoSurface],
}

impl<'a> FrameShadows<'a> {
    /// Build (or take from the mesh's cache) every light's sources.
    pub(crate) fn new(tracer: &'a Tracer<'a>, sc: ShadowScene<'a>) -> Result<Self> {
        use crate::integrate::shading::Light;
        let directions: Vec<Option<DVec3>> = match sc.lights {
            Some(ls) => ls
                .iter()
                .map(|l| match *l {
                    Light::Headlight { .. } => None,
                    Light::Directional { direction, .. } => Some(direction),
                })
                .collect(),
            None => vec![sc.shadows.direction],
        };
        let mut volume = Vec::with_capacity(directions.len());
        let mut surface = Vec::with_capacity(directions.len());
        for d in &directions {
            let Some(d) = *d else {
                volume.push(None);
                surface.push(None);
                continue;
            };
            volume.push(if sc.volume {
                Some(match sc.shadows.method {
                    ShadowMethod::Vertex => VolumeLight::Vertex {
                        mesh: tracer.mesh(),
                        set: vertex_transmittance(tracer, sc.tf, d, sc.clip)?,
                    },
                    ShadowMethod::Exact => {
                        VolumeLight::Exact(ExactShadowField::new(tracer, sc.tf, sc.clip, d))
                    }
                })
            } else {
                None
            });
            surface.push((!sc.isosurfaces.is_empty()).then(|| {
                SurfaceShadowField::new(
                    tracer,
                    sc.volume.then_some(sc.tf),
                    sc.isosurfaces,
                    sc.clip,
                    d,
                )
            }));
        }
        Ok(FrameShadows {
            volume,
            surface,
            ambient: sc.lights.is_none().then_some(sc.shadows.ambient),
        })
    }

    /// The sources as the integrators take them.
    pub(crate) fn lights(&self) -> Vec<Option<crate::integrate::shadow::LightShadow<'_>>> {
        self.volume
            .iter()
            .zip(&self.surface)
            .map(|(v, s)| {
                if v.is_none() && s.is_none() {
                    return None;
                }
                Some(crate::integrate::shadow::LightShadow {
                    volume: v.as_ref().map(|f| f as &dyn ShadowField),
                    surface: s.as_ref().map(|f| f as &dyn ShadowField),
                })
            })
            .collect()
    }

    /// The unshaded scene's ambient fraction (`None`: shaded).
    pub(crate) fn ambient(&self) -> Option<f64> {
        self.ambient
    }

    /// Secondary rays lost so far: by the walks per sample point and per isosurface hit,
    /// and by the builds of the vertex sets in use (0 on a valid mesh).
    pub(crate) fn lost_rays(&self) -> u64 {
        let volume: u64 = self
            .volume
            .iter()
            .flatten()
            .map(|f| match f {
                VolumeLight::Vertex { set, .. } => set.stats.lost_rays,
                VolumeLight::Exact(e) => e.lost_rays(),
            })
            .sum();
        let surface: u64 = self.surface.iter().flatten().map(|f| f.lost_rays()).sum();
        volume + surface
    }
}
