//! Adaptive image sampling (Levoy 1990, "Volume rendering by adaptive refinement", The
//! Visual Computer 6(1)): trace a coarse lattice of rays, triangulate the samples (Delaunay,
//! with `spade`, in tiles of [`TILE_SIDE`] pixels triangulated in parallel), refine the
//! triangles whose corners differ, and fill the remaining pixels by barycentric
//! interpolation of premultiplied colour (values and depth too; where a corner has none, a
//! NaN value or depth, the nearest corner's).
//!
//! **Refinement.** A triangle of samples is refined while its corners differ by more than τ
//! in any premultiplied RGBA channel, or differ in what the rays met ([`RayProbe`]): the
//! number of passes through the mesh (0 is a miss: silhouettes; more than one: holes and
//! components behind each other), the occluder that ended the ray (a surface's outline),
//! whether the integrator received any segment (the edge of what a transfer function with
//! transparent ranges shows), the region (connected component) of the first cell it
//! received, or that segment's distance by more than [`DEPTH_JUMP`] relative. Refining
//! samples the pixel at the midpoint of each edge whose ends differ and that spans two
//! pixels or more (Levoy splits cells in four; splitting only the edges that differ traces
//! about a third fewer rays for the same error); where none is new, the pixel nearest the
//! centroid, and where that is not new either, every pixel left inside the triangle. After
//! the last round every face is checked once more. Samples are pixel centres, so every
//! traced pixel is exactly the full render's, and refinement ends at one pixel.
//!
//! **The last level** (a triangle to refine whose edges span two pixels or less) is traced
//! without triangulating it ([`SamplerLevers::leaf_last_level`]): where every pixel left
//! inside is the exact midpoint of one of its edges, the midpoints of the edges whose ends
//! differ are traced as *leaves* (never inserted) and, once traced, each is compared with
//! the corner opposite its edge; where they differ, or where the triangle has any other
//! pixel left, every pixel left inside is traced. A leaf that a larger triangle asks for in
//! the same round is inserted. Only the fill sees the leaves, as traced pixels.
//!
//! **τ = 0** traces every pixel, in lattices of halving spacing (coarse first, so with a
//! refinement callback it is a progressive full render; no triangulation): the image is the
//! full render's, bit for bit.
//!
//! **Limits.** A feature that falls entirely between the first lattice's rays (smaller than
//! `initial_spacing` pixels and missed by all of them) is not found; a smaller spacing finds
//! smaller features. The figure's outline is the exception: its pixels are known
//! ([`super::OutlineLines::pixels`]) and traced in the first round.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use spade::handles::FixedVertexHandle;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

use super::frame::{Frame, PixelOut};
use super::shade::{shade_pixel, RayProbe};
use super::{RenderOptions, RenderOutput};
use crate::base::error::{Error, Result};
use crate::base::image::Image;
use crate::scene::AdaptiveSampling;
use crate::traverse::{RaySource, TraceStats};

/// Relative difference of first-segment distances, `|t_a − t_b| > DEPTH_JUMP · max(t_a,
/// t_b)`, that makes two neighbouring samples differ (a silhouette in front of the volume).
pub const DEPTH_JUMP: f64 = 0.05;

/// Peak bytes per pixel of an adaptive render when every pixel ends up traced: the pixel's
/// sample index and leaf flag, the sample, the triangulation's vertex, edges and face, and
/// the image, values and depth (checked against the memory budget before the first ray).
pub const ADAPTIVE_BYTES_PER_PIXEL: u128 = 4 + 1 + 48 + 200 + super::BYTES_PER_PIXEL;

/// Rays traced per parallel work item.
const CHUNK: usize = 64;

/// Marks a pixel in the sample index: not traced, or queued for the next round.
const NONE: u32 = u32::MAX;
const QUEUED: u32 = u32::MAX - 1;

/// One traced pixel.
#[derive(Debug, Clone, Copy)]
struct Sample {
    row: u32,
    col: u32,
    out: PixelOut,
    probe: RayProbe,
    /// Region of the first cell met (`u32::MAX`: none).
    region: u32,
}

impl Sample {
    /// Pixel `p`'s sample: its value and probe, and the region (of the frame's `regions`)
    /// of the first cell the probe met.
    fn new(
        p: Pixel,
        px: crate::integrate::compositing::PixelValue,
        probe: RayProbe,
        regions: Option<&[u32]>,
    ) -> Sample {
        let region = match regions {
            Some(r) if probe.first_cell != u32::MAX => r
                .get(probe.first_cell as usize)
                .copied()
                .unwrap_or(u32::MAX),
            _ => u32::MAX,
        };
        Sample {
            row: p.row,
            col: p.col,
            out: PixelOut::from(px),
            probe,
            region,
        }
    }
}

/// A triangulation vertex: a sample's pixel centre (x = column, y = row) and its index.
#[derive(Debug, Clone, Copy)]
struct Vertex {
    pos: Point2<f64>,
    sample: u32,
}

impl HasPosition for Vertex {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.pos
    }
}

/// A pixel position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Pixel {
    row: u32,
    col: u32,
}

/// A refinement round's view of the image, given to [`RenderOptions::refined`].
#[derive(Debug)]
pub struct Refinement<'a> {
    /// Round number, from 0 (the first lattice).
    pub round: u32,
    /// Rays traced so far.
    pub rays: u64,
    /// The image so far: traced pixels and the interpolation between them (premultiplied
    /// RGBA, before the background).
    pub image: &'a Image,
    /// Whether this is the finished image.
    pub last: bool,
}

/// Which of the adaptive sampler's cost savings are on ([`with_sampler_levers`]); all are
/// on by default ([`SamplerLevers::ALL`]). Each keeps the error bounds; turning one off
/// is for measuring what it saves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SamplerLevers {
    /// The last level is traced without triangulating it: a triangle to refine whose edges
    /// span two pixels or less has every pixel inside traced at once, and those samples are
    /// not inserted into the triangulation (nothing is left to interpolate there; off: the
    /// midpoints of its edges whose ends differ are traced and inserted, and the new
    /// triangles checked again).
    pub leaf_last_level: bool,
    /// Each chunk of a round's rays (pixel centres with nothing but the volume drawn) is
    /// traced together, in the tet walker's SIMD lanes, as the tile driver traces a tile
    /// (off: one by one; the samples are the same bit for bit).
    pub lanes: bool,
}

impl SamplerLevers {
    /// Every saving on (the default).
    pub const ALL: SamplerLevers = SamplerLevers {
        leaf_last_level: true,
        lanes: true,
    };
    /// Every saving off: the sampler as first built.
    pub const NONE: SamplerLevers = SamplerLevers {
        leaf_last_level: false,
        lanes: false,
    };
}

impl Default for SamplerLevers {
    fn default() -> SamplerLevers {
        SamplerLevers::ALL
    }
}

thread_local! {
    static LEVERS: std::cell::Cell<SamplerLevers> = const { std::cell::Cell::new(SamplerLevers::ALL) };
}

/// Run `f` with the adaptive sampler's cost savings set to `levers` for the renders it
/// starts on this thread (other threads keep theirs; restored when `f` returns or
/// unwinds). For measuring what each saving buys: the error bounds hold either way.
pub fn with_sampler_levers<R>(levers: SamplerLevers, f: impl FnOnce() -> R) -> R {
    struct Restore(SamplerLevers);
    impl Drop for Restore {
        fn drop(&mut self) {
            LEVERS.with(|l| l.set(self.0));
        }
    }
    let _restore = Restore(LEVERS.with(|l| l.replace(levers)));
    f()
}

/// Where an adaptive render's wall-clock time went, in seconds (each phase runs on all
/// threads; the phases follow each other, so they add up to about the render's time).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SamplerTimes {
    /// Tracing the rays (every round's, and the pixels no triangle covered).
    pub trace_s: f64,
    /// Building the triangulations (inserting samples) and checking their faces.
    pub triangulate_s: f64,
    /// The serial steps between rounds: ordering the queue, storing the samples, handing
    /// them to the tiles, queueing the next round's pixels.
    pub serial_s: f64,
    /// Filling the image from the samples (the final image and each round's).
    pub fill_s: f64,
    /// Rounds of tracing (the first lattice is round 0).
    pub rounds: u32,
    /// Vertices inserted into the triangulations (a sample on a tile border counts once per
    /// tile).
    pub insertions: u64,
    /// Rays traced together in batches ([`SamplerLevers::lanes`]; the others one by one).
    pub batched_rays: u64,
}

impl SamplerTimes {
    /// Everything but tracing: the sampler's own cost.
    pub fn sampler_s(&self) -> f64 {
        self.triangulate_s + self.serial_s + self.fill_s
    }
}

/// Whether two samples differ enough to refine between them.
#[inline]
fn differ(a: &Sample, b: &Sample, tolerance: f32) -> bool {
    let (pa, pb) = (&a.probe, &b.probe);
    if pa.passes != pb.passes || pa.occluder != pb.occluder {
        return true; // a silhouette, a hole, a surface's edge
    }
    let (va, vb) = (pa.first_cell != u32::MAX, pb.first_cell != u32::MAX);
    if va != vb {
        return true; // the edge of what the integrator sees
    }
    if va
        && (a.region != b.region
            || (pa.first_t - pb.first_t).abs() > DEPTH_JUMP * pa.first_t.max(pb.first_t))
    {
        return true;
    }
    (0..4).any(|k| (a.out.rgba[k] - b.out.rgba[k]).abs() > tolerance)
}

/// Side of a triangulation tile in pixels (rounded up to a multiple of the first lattice's
/// spacing, so tile borders are lattice lines).
pub const TILE_SIDE: u32 = 64;

/// The samples so far: per pixel the sample index ([`NONE`], [`QUEUED`]), and the samples;
/// per pixel whether it is a leaf (traced, never inserted: [`SamplerLevers::leaf_last_level`]).
struct Samples {
    w: u32,
    h: u32,
    index: Vec<u32>,
    list: Vec<Sample>,
    leaf: Vec<bool>,
}

impl Samples {
    #[inline]
    fn at(&self, p: Pixel) -> u32 {
        self.index[p.row as usize * self.w as usize + p.col as usize]
    }
    #[inline]
    fn pixel(&self, i: u32) -> Pixel {
        let s = &self.list[i as usize];
        Pixel {
            row: s.row,
            col: s.col,
        }
    }
    /// Queue `p` if it is neither traced nor queued (queued as a leaf, it is inserted after
    /// all: a triangle that is not of the last level needs it).
    #[inline]
    fn enqueue(&mut self, p: Pixel, queue: &mut Vec<Pixel>) {
        let k = p.row as usize * self.w as usize + p.col as usize;
        if self.index[k] == NONE {
            self.index[k] = QUEUED;
            queue.push(p);
        } else if self.index[k] == QUEUED {
            self.leaf[k] = false;
        }
    }
    /// Queue `p` as a leaf if it is neither traced nor queued.
    #[inline]
    fn enqueue_leaf(&mut self, p: Pixel, queue: &mut Vec<Pixel>) {
        let k = p.row as usize * self.w as usize + p.col as usize;
        if self.index[k] == NONE {
            self.index[k] = QUEUED;
            self.leaf[k] = true;
            queue.push(p);
        }
    }
    #[inline]
    fn is_leaf(&self, p: Pixel) -> bool {
        self.leaf[p.row as usize * self.w as usize + p.col as usize]
    }
}

/// A rectangle of the image with its own triangulation of the samples in it (its closed
/// rectangle: samples on a border belong to both tiles). The tile's corners are samples,
/// so its triangulation covers it, and a border's samples are the same in both tiles, so
/// the interpolation along a border (linear between consecutive samples) is the same on
/// both sides.
struct Tile {
    /// First and last column and row (inclusive).
    x0: u32,
    x1: u32,
    y0: u32,
    y1: u32,
    tri: DelaunayTriangulation<Vertex>,
    /// Samples to insert next.
    incoming: Vec<u32>,
    /// The stamp of the last [`Tile::insert`] that looked at each face.
    seen: Vec<u32>,
    stamp: u32,
}

impl Tile {
    /// Insert the incoming samples; the corner samples of the faces around them.
    fn insert(&mut self, samples: &Samples, first: bool) -> Result<Vec<[u32; 3]>> {
        let vertex = |i: u32| {
            let p = samples.pixel(i);
            Vertex {
                pos: Point2::new(p.col as f64, p.row as f64),
                sample: i,
            }
        };
        let incoming = std::mem::take(&mut self.incoming);
        let corners =
            |f: spade::handles::FaceHandle<'_, spade::handles::InnerTag, Vertex, (), (), ()>| {
                f.vertices().map(|v| v.data().sample)
            };
        if first {
            self.tri =
                DelaunayTriangulation::bulk_load(incoming.iter().map(|&i| vertex(i)).collect())
                    .map_err(|e| Error::Unsupported(format!("adaptive sampling: {e}")))?;
            return Ok(self.tri.inner_faces().map(corners).collect());
        }
        let mut handles: Vec<FixedVertexHandle> = Vec::with_capacity(incoming.len());
        for i in incoming {
            handles.push(
                self.tri
                    .insert(vertex(i))
                    .map_err(|e| Error::Unsupported(format!("adaptive sampling: {e}")))?,
            );
        }
        // A stamp per call: faces around several new vertices are listed once.
        self.stamp += 1;
        self.seen.resize(self.tri.num_all_faces(), 0);
        let mut faces = Vec::new();
        for hv in handles {
            for e in self.tri.vertex(hv).out_edges() {
                if let Some(f) = e.face().as_inner() {
                    let k = f.fix().index();
                    if self.seen[k] != self.stamp {
                        self.seen[k] = self.stamp;
                        faces.push(corners(f));
                    }
                }
            }
        }
        Ok(faces)
    }

    /// Every face's corner samples.
    fn all_faces(&self) -> Vec<[u32; 3]> {
        self.tri
            .inner_faces()
            .map(|f| f.vertices().map(|v| v.data().sample))
            .collect()
    }
}

/// Pixels to trace next: samples to insert, and leaves (traced only).
#[derive(Default)]
struct Candidates {
    insert: Vec<Pixel>,
    leaves: Vec<Pixel>,
    checks: Vec<LeafCheck>,
}

/// A last-level triangle refined by a leaf at the midpoint of one of its edges: once the
/// leaf is traced it is compared with the corner opposite that edge, and where they differ
/// every pixel left inside the triangle is traced (as leaves) — what inserting the leaf and
/// refining the new edge to that corner would have found.
#[derive(Debug, Clone, Copy)]
struct LeafCheck {
    leaf: Pixel,
    opposite: Pixel,
    corners: [Pixel; 3],
}

/// The leaves that the checks call for (every sample of a check traced).
fn run_checks(samples: &Samples, checks: &[LeafCheck], tolerance: f32) -> Vec<Pixel> {
    let mut out = Vec::new();
    for c in checks {
        let (l, o) = (samples.at(c.leaf), samples.at(c.opposite));
        if l >= QUEUED || o >= QUEUED {
            continue;
        }
        if differ(
            &samples.list[l as usize],
            &samples.list[o as usize],
            tolerance,
        ) {
            let pos = c.corners.map(|p| [p.col as f64, p.row as f64]);
            out.extend(
                pixels_inside(&pos, samples.w, samples.h)
                    .map(|(p, _)| p)
                    .filter(|&p| samples.at(p) == NONE),
            );
        }
    }
    out
}

/// The pixels to trace for the faces (corner samples) whose corners differ; with `leaves`,
/// the midpoints of edges two pixels long are leaves.
fn refine_faces(samples: &Samples, faces: &[[u32; 3]], tolerance: f32, leaves: bool) -> Candidates {
    let mut out = Candidates::default();
    for c in faces {
        let s = |k: usize| &samples.list[c[k] as usize];
        let d = [
            differ(s(0), s(1), tolerance),
            differ(s(1), s(2), tolerance),
            differ(s(2), s(0), tolerance),
        ];
        if d.iter().any(|&x| x) {
            refine(samples, c.map(|i| samples.pixel(i)), d, leaves, &mut out);
        }
    }
    out
}

/// The pixels that refine the triangle with corners `px`: the midpoint of each edge whose
/// ends differ (`differs[e]` for the edge from corner `e` to `e + 1`) and that spans two
/// pixels or more; if none is new, the pixel nearest the centroid; if that is not new (or
/// not inside), every untraced pixel inside. With `leaves`, a triangle of the last level
/// ([`small`]) has every untraced pixel inside traced as a leaf instead: nothing is left
/// to interpolate in it, so its samples need not be inserted.
fn refine(
    samples: &Samples,
    px: [Pixel; 3],
    differs: [bool; 3],
    leaves: bool,
    out: &mut Candidates,
) {
    if corners_only(&px) {
        return;
    }
    if leaves && small(&px) {
        // The midpoints of its two-pixel edges whose ends differ, as leaves, each checked
        // against the opposite corner once traced — where every other pixel left inside is
        // the exact midpoint of an edge whose ends agree; otherwise every pixel left inside.
        let pos = px.map(|p| [p.col as f64, p.row as f64]);
        let edges = [(px[0], px[1]), (px[1], px[2]), (px[2], px[0])];
        let midpoint = |e: usize| {
            let (a, b) = edges[e];
            ((a.row + b.row) % 2 == 0 && (a.col + b.col) % 2 == 0 && span(a, b) == 2).then_some(
                Pixel {
                    row: (a.row + b.row) / 2,
                    col: (a.col + b.col) / 2,
                },
            )
        };
        let mids = [midpoint(0), midpoint(1), midpoint(2)];
        let regular = pixels_inside(&pos, samples.w, samples.h)
            .map(|(p, _)| p)
            .filter(|&p| samples.at(p) == NONE)
            .all(|p| mids.contains(&Some(p)));
        let mut found = false;
        if regular {
            for e in 0..3 {
                if let (Some(m), true) = (mids[e], differs[e]) {
                    if samples.at(m) == NONE {
                        out.leaves.push(m);
                    }
                    out.checks.push(LeafCheck {
                        leaf: m,
                        opposite: px[(e + 2) % 3],
                        corners: px,
                    });
                    found = true;
                }
            }
        }
        if !found {
            out.leaves.extend(
                pixels_inside(&pos, samples.w, samples.h)
                    .map(|(p, _)| p)
                    .filter(|&p| samples.at(p) == NONE),
            );
        }
        return;
    }
    let mut added = false;
    for (e, (a, b)) in [(px[0], px[1]), (px[1], px[2]), (px[2], px[0])]
        .into_iter()
        .enumerate()
    {
        if span(a, b) >= 2 && differs[e] {
            let m = Pixel {
                row: ((a.row as u64 + b.row as u64) / 2) as u32,
                col: ((a.col as u64 + b.col as u64) / 2) as u32,
            };
            if samples.at(m) == NONE {
                out.insert.push(m);
                added = true;
            }
        }
    }
    if added {
        return;
    }
    let pos = px.map(|p| [p.col as f64, p.row as f64]);
    let centroid = Pixel {
        row: ((pos[0][1] + pos[1][1] + pos[2][1]) / 3.0).round() as u32,
        col: ((pos[0][0] + pos[1][0] + pos[2][0]) / 3.0).round() as u32,
    };
    if barycentric(&pos, centroid.col as f64, centroid.row as f64).is_some()
        && samples.at(centroid) == NONE
    {
        out.insert.push(centroid);
        return;
    }
    out.insert.extend(
        pixels_inside(&pos, samples.w, samples.h)
            .map(|(p, _)| p)
            .filter(|&p| samples.at(p) == NONE),
    );
}

/// Barycentric weights of `(x, y)` in the triangle `pos`, if it is inside (boundary
/// included, with a tolerance far below a pixel) and the triangle is not degenerate.
#[inline]
fn barycentric(pos: &[[f64; 2]; 3], x: f64, y: f64) -> Option<[f64; 3]> {
    let [a, b, c] = *pos;
    let det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
    if det == 0.0 {
        return None;
    }
    let l1 = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (y - a[1])) / det;
    let l2 = ((b[0] - a[0]) * (y - a[1]) - (x - a[0]) * (b[1] - a[1])) / det;
    let l0 = 1.0 - l1 - l2;
    const EPS: f64 = -1e-9;
    (l0 >= EPS && l1 >= EPS && l2 >= EPS).then_some([l0, l1, l2])
}

/// Pixels apart along the longer axis (the Chebyshev distance).
#[inline]
fn span(a: Pixel, b: Pixel) -> u32 {
    a.row.abs_diff(b.row).max(a.col.abs_diff(b.col))
}

/// Whether the triangle is of the last level: no edge spans more than two pixels (a
/// refinement would leave only triangles of neighbouring corners, or of two-pixel edges
/// whose midpoints are the only pixels left).
#[inline]
fn small(px: &[Pixel; 3]) -> bool {
    span(px[0], px[1]) <= 2 && span(px[1], px[2]) <= 2 && span(px[2], px[0]) <= 2
}

/// Whether the triangle's corners are neighbouring pixels: no pixel inside but them.
#[inline]
fn corners_only(px: &[Pixel; 3]) -> bool {
    span(px[0], px[1]) <= 1 && span(px[1], px[2]) <= 1 && span(px[2], px[0]) <= 1
}

/// The pixels of the image whose centres are inside the triangle `pos` (pixel units), with
/// their barycentric weights.
fn pixels_inside(
    pos: &[[f64; 2]; 3],
    w: u32,
    h: u32,
) -> impl Iterator<Item = (Pixel, [f64; 3])> + '_ {
    let lo_x = pos
        .iter()
        .map(|p| p[0])
        .fold(f64::INFINITY, f64::min)
        .max(0.0) as u32;
    let hi_x = (pos.iter().map(|p| p[0]).fold(0.0, f64::max) as u32).min(w - 1);
    let lo_y = pos
        .iter()
        .map(|p| p[1])
        .fold(f64::INFINITY, f64::min)
        .max(0.0) as u32;
    let hi_y = (pos.iter().map(|p| p[1]).fold(0.0, f64::max) as u32).min(h - 1);
    (lo_y..=hi_y).flat_map(move |row| {
        (lo_x..=hi_x).filter_map(move |col| {
            barycentric(pos, col as f64, row as f64).map(|l| (Pixel { row, col }, l))
        })
    })
}

/// The first lattice: every `s`-th row and column, and the last row and column, so the
/// samples' convex hull is the whole image.
fn lattice(w: u32, h: u32, s: u32) -> Vec<Pixel> {
    let axis = |n: u32| -> Vec<u32> {
        let mut v: Vec<u32> = (0..n).step_by(s as usize).collect();
        if *v.last().unwrap_or(&0) != n - 1 {
            v.push(n - 1);
        }
        v
    };
    let (rows, cols) = (axis(h), axis(w));
    rows.iter()
        .flat_map(|&row| cols.iter().map(move |&col| Pixel { row, col }))
        .collect()
}

/// Sort pixels so that a chunk of them is a compact patch of the image (coherent rays, and
/// insertion near the last inserted vertex).
fn sort_coherent(p: &mut [Pixel]) {
    const B: u32 = 16;
    p.sort_unstable_by_key(|q| (q.row / B, q.col / B, q.row, q.col));
}

/// Render the frame with adaptive refinement. `opts.progress` is called with (rays traced,
/// pixels) after each chunk of rays; `opts.refined` after each round with the image so far.
/// The cost savings used are the calling thread's [`with_sampler_levers`] (all by default);
/// the output's [`RenderOutput::sampler`] says where the time went.
pub fn render_adaptive<Src: RaySource>(
    frame: &Frame<Src>,
    params: &AdaptiveSampling,
    opts: &RenderOptions,
) -> Result<RenderOutput> {
    let start = Instant::now();
    let (w, h) = (frame.camera.width(), frame.camera.height());
    if w < 2 || h < 2 {
        return super::render_tiles(frame, opts); // a line of pixels: nothing to interpolate
    }
    let n = w as usize * h as usize;
    crate::base::budget::check_items(
        || format!("adaptive sampling of an image of {w}x{h} pixels"),
        n as u128,
        ADAPTIVE_BYTES_PER_PIXEL,
    )?;
    let spacing = params.initial_spacing.max(1);
    let traced = AtomicU64::new(0);
    let cancelled = AtomicBool::new(false);
    let batched = AtomicU64::new(0);
    let levers = LEVERS.with(|l| l.get());
    let mut tracing = Tracing {
        opts,
        probe: true,
        traced: &traced,
        cancelled: &cancelled,
        total: n as u64,
        batch: levers.lanes && super::shade::batch_applies(frame.setup, frame.occluders),
        batched: &batched,
    };
    if params.tolerance == 0.0 {
        tracing.probe = false;
        return progressive_full(frame, spacing, &tracing, start);
    }
    let tolerance = params.tolerance as f32;
    let mut samples = Samples {
        w,
        h,
        index: vec![NONE; n],
        list: Vec::new(),
        leaf: vec![false; n],
    };
    let side = TILE_SIDE.div_ceil(spacing) * spacing;
    let (tiles_x, tiles_y) = ((w - 1).div_ceil(side), (h - 1).div_ceil(side));
    let mut tiles = Vec::with_capacity((tiles_x * tiles_y) as usize);
    for ty in 0..tiles_y {
        for tx in 0..tiles_x {
            let (x0, y0) = (tx * side, ty * side);
            tiles.push(Tile {
                x0,
                x1: (x0 + side).min(w - 1),
                y0,
                y1: (y0 + side).min(h - 1),
                tri: DelaunayTriangulation::new(),
                incoming: Vec::new(),
                seen: Vec::new(),
                stamp: 0,
            });
        }
    }
    let mut queue = Vec::new();
    for p in lattice(w, h, spacing) {
        samples.enqueue(p, &mut queue);
    }
    // The outline's lines are thinner than the lattice: every pixel they can touch is
    // traced from the start (their geometry is known), so none is interpolated away.
    if let Some(o) = frame.occluders.outline() {
        for [col, row] in o.pixels(w, h) {
            samples.enqueue(Pixel { row, col }, &mut queue);
        }
    }
    let mut stats = TraceStats::default();
    let mut times = SamplerTimes::default();
    let mut round = 0u32;
    let mut checked_all = false;
    // Leaf checks whose samples are traced once the queue is.
    let mut checks: Vec<LeafCheck> = Vec::new();
    let checks_of = |samples: &Samples, checks: &[LeafCheck]| -> Candidates {
        let leaves: Vec<Vec<Pixel>> = checks
            .par_chunks(1024)
            .map(|c| run_checks(samples, c, tolerance))
            .collect();
        Candidates {
            leaves: leaves.concat(),
            ..Candidates::default()
        }
    };
    loop {
        let candidates: Vec<Candidates> = if queue.is_empty() && !checks.is_empty() {
            let t = Instant::now();
            let c = vec![checks_of(&samples, &checks)];
            checks.clear();
            times.triangulate_s += t.elapsed().as_secs_f64();
            c
        } else if queue.is_empty() {
            let t = Instant::now();
            // Nothing new: every face is looked at once more (a refined face that its new
            // samples did not replace, a rounded midpoint outside its circumcircle, is found
            // here); done when that finds nothing either.
            if checked_all {
                break;
            }
            checked_all = true;
            let c = tiles
                .par_iter()
                .map(|t| refine_faces(&samples, &t.all_faces(), tolerance, levers.leaf_last_level))
                .collect();
            times.triangulate_s += t.elapsed().as_secs_f64();
            c
        } else {
            checked_all = false;
            let t = Instant::now();
            sort_coherent(&mut queue);
            times.serial_s += t.elapsed().as_secs_f64();
            let first = samples.list.len() as u32;
            let t = Instant::now();
            let traced = trace(frame, &queue, &tracing)?;
            times.trace_s += t.elapsed().as_secs_f64();
            times.rounds += 1;
            let t = Instant::now();
            for (chunk, st) in traced {
                stats.merge(&st);
                for x in chunk {
                    let i = samples.list.len() as u32;
                    samples.index[x.row as usize * w as usize + x.col as usize] = i;
                    samples.list.push(x);
                }
            }
            queue.clear();
            // Each new sample goes to every tile whose closed rectangle holds it.
            for i in first..samples.list.len() as u32 {
                let p = samples.pixel(i);
                if samples.is_leaf(p) {
                    continue;
                }
                let (tx, ty) = (
                    (p.col / side).min(tiles_x - 1),
                    (p.row / side).min(tiles_y - 1),
                );
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    if tx < dx || ty < dy {
                        continue;
                    }
                    let t = &mut tiles[((ty - dy) * tiles_x + tx - dx) as usize];
                    if (t.x0..=t.x1).contains(&p.col) && (t.y0..=t.y1).contains(&p.row) {
                        t.incoming.push(i);
                        times.insertions += 1;
                    }
                }
            }
            times.serial_s += t.elapsed().as_secs_f64();
            let first_round = round == 0;
            let t = Instant::now();
            let pending = checks_of(&samples, &checks);
            checks.clear();
            let mut c: Vec<Candidates> = tiles
                .par_iter_mut()
                .filter(|t| !t.incoming.is_empty())
                .map(|t| {
                    t.insert(&samples, first_round).map(|faces| {
                        refine_faces(&samples, &faces, tolerance, levers.leaf_last_level)
                    })
                })
                .collect::<Result<_>>()?;
            c.push(pending);
            times.triangulate_s += t.elapsed().as_secs_f64();
            c
        };
        let t = Instant::now();
        for c in candidates {
            for p in c.insert {
                samples.enqueue(p, &mut queue);
            }
            for p in c.leaves {
                samples.enqueue_leaf(p, &mut queue);
            }
            checks.extend(c.checks);
        }
        times.serial_s += t.elapsed().as_secs_f64();
        if let Some(cb) = opts.refined {
            if !queue.is_empty() && !checked_all {
                let t = Instant::now();
                let f = fill(&samples, &tiles, tiles_x, frame.values, false);
                times.fill_s += t.elapsed().as_secs_f64();
                cb(&Refinement {
                    round,
                    rays: stats.rays,
                    image: &f.image,
                    last: false,
                });
            }
        }
        round += 1;
    }
    let t = Instant::now();
    let mut filled = fill(&samples, &tiles, tiles_x, frame.values, opts.depth);
    times.fill_s += t.elapsed().as_secs_f64();
    // Pixels no triangle covered (none are expected: the tiles' corners are samples) are
    // traced rather than left empty.
    let left: Vec<Pixel> = (0..n)
        .filter(|&k| !filled.covered[k])
        .map(|k| Pixel {
            row: (k / w as usize) as u32,
            col: (k % w as usize) as u32,
        })
        .collect();
    let t = Instant::now();
    let traced = trace(frame, &left, &tracing)?;
    times.trace_s += t.elapsed().as_secs_f64();
    for (chunk, st) in traced {
        stats.merge(&st);
        for x in chunk {
            filled.put(x.row as usize * w as usize + x.col as usize, &x.out);
        }
    }
    stats.pixels = n as u64;
    if let Some(cb) = opts.refined {
        cb(&Refinement {
            round,
            rays: stats.rays,
            image: &filled.image,
            last: true,
        });
    }
    Ok(RenderOutput {
        image: filled.image,
        values: filled.values,
        depth: filled.depth,
        stats,
        seconds: start.elapsed().as_secs_f64(),
        sampler: Some(SamplerTimes {
            batched_rays: batched.load(Ordering::Relaxed),
            ..times
        }),
        walk_cache: Default::default(),
    })
}

/// τ = 0: every pixel traced, in rounds of lattices of halving spacing (coarse first); the
/// images between rounds repeat each traced pixel over the block it stands for.
fn progressive_full<Src: RaySource>(
    frame: &Frame<Src>,
    spacing: u32,
    tracing: &Tracing,
    start: Instant,
) -> Result<RenderOutput> {
    let (w, h) = (frame.camera.width(), frame.camera.height());
    let n = w as usize * h as usize;
    let mut f = Filled::new(w, h, frame.values, tracing.opts.depth);
    let mut stats = TraceStats::default();
    let mut s = spacing.next_power_of_two();
    let mut round = 0u32;
    loop {
        let coarse = s * 2;
        let pixels: Vec<Pixel> = (0..h)
            .step_by(s as usize)
            .flat_map(|row| {
                (0..w)
                    .step_by(s as usize)
                    .map(move |col| Pixel { row, col })
            })
            .filter(|p| round == 0 || p.row % coarse != 0 || p.col % coarse != 0)
            .collect();
        for (chunk, st) in trace(frame, &pixels, tracing)? {
            stats.merge(&st);
            for x in chunk {
                f.put(x.row as usize * w as usize + x.col as usize, &x.out);
            }
        }
        if s == 1 {
            break;
        }
        if let Some(cb) = tracing.opts.refined {
            let mut img = f.image.clone();
            for k in 0..n {
                let (row, col) = ((k / w as usize) as u32, (k % w as usize) as u32);
                let src = (row - row % s) as usize * w as usize + (col - col % s) as usize;
                img.pixels[k] = f.image.pixels[src];
            }
            cb(&Refinement {
                round,
                rays: stats.rays,
                image: &img,
                last: false,
            });
        }
        s /= 2;
        round += 1;
    }
    stats.pixels = n as u64;
    if let Some(cb) = tracing.opts.refined {
        cb(&Refinement {
            round,
            rays: stats.rays,
            image: &f.image,
            last: true,
        });
    }
    Ok(RenderOutput {
        image: f.image,
        values: f.values,
        depth: f.depth,
        stats,
        seconds: start.elapsed().as_secs_f64(),
        sampler: None,
        walk_cache: Default::default(),
    })
}

/// What [`trace`] reports to and checks: options, rays traced so far, cancellation.
struct Tracing<'a> {
    opts: &'a RenderOptions<'a>,
    /// Fill each sample's [`RayProbe`] (refinement needs it; the full progressive render
    /// does not).
    probe: bool,
    traced: &'a AtomicU64,
    cancelled: &'a AtomicBool,
    total: u64,
    /// Trace each chunk's rays as one batch ([`SamplerLevers::lanes`], where
    /// [`super::shade::batch_applies`]).
    batch: bool,
    /// Rays traced in batches so far.
    batched: &'a AtomicU64,
}

/// Trace `pixels` in parallel chunks (each chunk's rays together when `tracing.batch`);
/// each chunk's samples and counters.
fn trace<Src: RaySource>(
    frame: &Frame<Src>,
    pixels: &[Pixel],
    tracing: &Tracing,
) -> Result<Vec<(Vec<Sample>, TraceStats)>> {
    let out: Vec<(Vec<Sample>, TraceStats)> = pixels
        .par_chunks(CHUNK)
        .map_init(Src::Scratch::default, |scratch, chunk| {
            let mut stats = TraceStats::default();
            let mut v = Vec::with_capacity(chunk.len());
            if tracing
                .opts
                .cancel
                .is_some_and(|c| c.load(Ordering::Relaxed))
            {
                tracing.cancelled.store(true, Ordering::Relaxed);
                return (v, stats);
            }
            if tracing.batch {
                trace_batch(frame, chunk, tracing, scratch, &mut stats, &mut v);
            } else {
                for p in chunk {
                    let mut probe = RayProbe::default();
                    let px = shade_pixel(
                        frame.src,
                        frame.camera,
                        frame.setup,
                        frame.occluders,
                        p.row,
                        p.col,
                        scratch,
                        &mut stats,
                        tracing.probe.then_some(&mut probe),
                    );
                    v.push(Sample::new(*p, px, probe, frame.regions));
                }
            }
            let d = tracing
                .traced
                .fetch_add(chunk.len() as u64, Ordering::Relaxed)
                + chunk.len() as u64;
            if let Some(cb) = tracing.opts.progress {
                cb(d.min(tracing.total), tracing.total);
            }
            (v, stats)
        })
        .collect();
    if tracing.cancelled.load(Ordering::Relaxed) {
        return Err(Error::Cancelled);
    }
    Ok(out)
}

/// `chunk`'s pixel centres traced together into `out` ([`super::shade::shade_batch_probed`]):
/// the samples [`trace`] makes one by one, bit for bit.
fn trace_batch<Src: RaySource>(
    frame: &Frame<Src>,
    chunk: &[Pixel],
    tracing: &Tracing,
    scratch: &mut Src::Scratch,
    stats: &mut TraceStats,
    out: &mut Vec<Sample>,
) {
    let rays: Vec<_> = chunk
        .iter()
        .map(|p| frame.camera.ray_at(p.row, p.col, 0.5, 0.5))
        .collect();
    let (mut values, mut probes) = (Vec::with_capacity(chunk.len()), Vec::new());
    super::shade::shade_batch_probed(
        frame.src,
        &rays,
        frame.setup,
        scratch,
        stats,
        &mut values,
        &mut probes,
    );
    tracing
        .batched
        .fetch_add(chunk.len() as u64, Ordering::Relaxed);
    for ((p, px), probe) in chunk.iter().zip(values).zip(probes) {
        let probe = if tracing.probe {
            probe
        } else {
            RayProbe::default()
        };
        out.push(Sample::new(*p, px, probe, frame.regions));
    }
}

/// The image filled from the samples and the tiles' triangulations.
struct Filled {
    image: Image,
    values: Option<Vec<f32>>,
    depth: Option<Vec<f32>>,
    covered: Vec<bool>,
}

impl Filled {
    fn new(w: u32, h: u32, values: bool, depth: bool) -> Filled {
        let n = w as usize * h as usize;
        Filled {
            image: Image::new(w, h),
            values: values.then(|| vec![f32::NAN; n]),
            depth: depth.then(|| vec![f32::NAN; n]),
            covered: vec![false; n],
        }
    }
    #[inline]
    fn put(&mut self, k: usize, o: &PixelOut) {
        self.image.pixels[k] = o.rgba;
        if let Some(v) = self.values.as_mut() {
            v[k] = o.value;
        }
        if let Some(d) = self.depth.as_mut() {
            d[k] = o.depth;
        }
        self.covered[k] = true;
    }
}

/// Interpolate `x` at barycentric weights `l`: linear where the three corners are finite,
/// the value of the nearest corner (largest weight) otherwise (a ray that missed).
#[inline]
fn interpolate(x: [f32; 3], l: [f64; 3]) -> f32 {
    if x.iter().all(|v| v.is_finite()) {
        (x[0] as f64 * l[0] + x[1] as f64 * l[1] + x[2] as f64 * l[2]) as f32
    } else {
        let k = if l[0] >= l[1] && l[0] >= l[2] {
            0
        } else if l[1] >= l[2] {
            1
        } else {
            2
        };
        x[k]
    }
}

/// The rows of the image one row of tiles fills, with its share of the outputs.
struct Band<'a> {
    /// First row.
    y0: u32,
    image: &'a mut [[f32; 4]],
    values: Option<&'a mut [f32]>,
    depth: Option<&'a mut [f32]>,
    covered: &'a mut [bool],
    /// The tiles of this row, left to right.
    tiles: &'a [Tile],
}

impl Band<'_> {
    /// Store `o` at `k`, the pixel's index in the band.
    #[inline]
    fn put(&mut self, k: usize, o: &PixelOut) {
        self.image[k] = o.rgba;
        if let Some(v) = self.values.as_deref_mut() {
            v[k] = o.value;
        }
        if let Some(d) = self.depth.as_deref_mut() {
            d[k] = o.depth;
        }
        self.covered[k] = true;
    }
}

/// Every traced pixel as traced; every other pixel by barycentric interpolation of the
/// corners of the triangle it is in (premultiplied RGBA, values, depth). Each row of tiles
/// fills its rows of the image in parallel, straight into the image (a tile owns its rectangle
/// without its right and bottom borders, the next tile's, except at the image's edge), traced
/// pixels first, then each tile's faces in order, a pixel taking the first
/// face that covers it.
fn fill(samples: &Samples, tiles: &[Tile], tiles_x: u32, values: bool, depth: bool) -> Filled {
    let (w, h) = (samples.w, samples.h);
    let mut f = Filled::new(w, h, values, depth);
    let mut bands = Vec::with_capacity(tiles.len() / tiles_x.max(1) as usize);
    {
        let mut image = f.image.pixels.as_mut_slice();
        let mut vals = f.values.as_deref_mut();
        let mut dep = f.depth.as_deref_mut();
        let mut covered = f.covered.as_mut_slice();
        for row in tiles.chunks(tiles_x as usize) {
            let y0 = row[0].y0;
            let rows = if row[0].y1 == h - 1 {
                h - y0
            } else {
                row[0].y1 - y0
            };
            let m = rows as usize * w as usize;
            let (a, rest) = std::mem::take(&mut image).split_at_mut(m);
            image = rest;
            let (c, rest) = std::mem::take(&mut covered).split_at_mut(m);
            covered = rest;
            let v = vals.take().map(|x| {
                let (a, rest) = x.split_at_mut(m);
                vals = Some(rest);
                a
            });
            let d = dep.take().map(|x| {
                let (a, rest) = x.split_at_mut(m);
                dep = Some(rest);
                a
            });
            bands.push(Band {
                y0,
                image: a,
                values: v,
                depth: d,
                covered: c,
                tiles: row,
            });
        }
    }
    bands.into_par_iter().for_each(|mut b| {
        let base = b.y0 as usize * w as usize;
        for k in 0..b.covered.len() {
            let i = samples.index[base + k];
            if i < QUEUED {
                b.put(k, &samples.list[i as usize].out);
            }
        }
        let rows = (b.covered.len() / w as usize) as u32;
        for t in b.tiles {
            let x_end = if t.x1 == w - 1 { w } else { t.x1 };
            for face in t.tri.inner_faces() {
                let c = face
                    .vertices()
                    .map(|v| &samples.list[v.data().sample as usize]);
                if corners_only(&c.map(|s| Pixel {
                    row: s.row,
                    col: s.col,
                })) {
                    continue;
                }
                let pos = c.map(|s| [s.col as f64, s.row as f64]);
                for (p, l) in pixels_inside(&pos, w, h) {
                    if p.col < t.x0 || p.col >= x_end || p.row < b.y0 || p.row >= b.y0 + rows {
                        continue;
                    }
                    let k = (p.row - b.y0) as usize * w as usize + p.col as usize;
                    if b.covered[k] {
                        continue;
                    }
                    let mut rgba = [0f32; 4];
                    for (ch, out) in rgba.iter_mut().enumerate() {
                        *out = (c[0].out.rgba[ch] as f64 * l[0]
                            + c[1].out.rgba[ch] as f64 * l[1]
                            + c[2].out.rgba[ch] as f64 * l[2])
                            as f32;
                    }
                    b.put(
                        k,
                        &PixelOut {
                            rgba,
                            value: interpolate(c.map(|s| s.out.value), l),
                            depth: interpolate(c.map(|s| s.out.depth), l),
                        },
                    );
                }
            }
        }
    });
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_covers_the_corners() {
        let l = lattice(10, 7, 4);
        for (r, c) in [(0, 0), (0, 9), (6, 0), (6, 9)] {
            assert!(l.contains(&Pixel { row: r, col: c }));
        }
        // rows 0, 4, 6 × cols 0, 4, 8, 9
        assert_eq!(l.len(), 3 * 4);
    }

    #[test]
    fn barycentric_inside_outside() {
        let t = [[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]];
        assert!(barycentric(&t, 1.0, 1.0).is_some());
        assert!(barycentric(&t, 2.0, 2.0).is_some(), "on the hypotenuse");
        assert!(barycentric(&t, 3.0, 2.0).is_none());
        let l = barycentric(&t, 1.0, 2.0).unwrap();
        assert!((l[0] - 0.25).abs() < 1e-12 && (l[1] - 0.25).abs() < 1e-12);
        assert!(barycentric(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], 1.0, 1.0).is_none());
    }

    #[test]
    fn pixels_inside_a_triangle() {
        let t = [[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]];
        assert_eq!(pixels_inside(&t, 10, 10).count(), 15);
    }
}
