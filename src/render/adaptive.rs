//! Adaptive image sampling (Levoy 1990, "Volume rendering by adaptive refinement", The
//! Visual Computer 6(1)): trace a coarse lattice of rays, triangulate the samples (Delaunay,
//! with `spade`), refine the triangles whose corners differ, and fill the remaining pixels by
//! barycentric interpolation of premultiplied colour.
//!
//! **Refinement.** A triangle of samples is refined while its corners differ by more than τ
//! in any premultiplied RGBA channel, or differ in what the rays met ([`RayProbe`]): volume
//! hit or miss, the number of passes through the mesh (holes), the region (connected
//! component) of the first cell, the occluder that ended the ray, or the distance of the
//! first segment by more than [`DEPTH_JUMP`] relative. Refining samples the pixel at the
//! midpoint of each edge spanning two pixels or more; where none is new, the pixel nearest
//! the centroid, and where that is not new either, every pixel left inside the triangle.
//! Samples are pixel centres, so every traced pixel is exactly the full render's, and
//! refinement ends at one pixel.
//!
//! **τ = 0** refines every triangle that still contains an untraced pixel: every pixel is
//! traced (coarse first, so with a refinement callback it is a progressive full render) and
//! the image is the full render's, bit for bit.
//!
//! **Limits.** A feature that falls entirely between the first lattice's rays (smaller than
//! `initial_spacing` pixels and missed by all of them) is not found; a smaller spacing finds
//! smaller features.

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
/// sample index, the sample, the triangulation's vertex, edges and face, and the image,
/// values and depth (checked against the memory budget before the first ray).
pub const ADAPTIVE_BYTES_PER_PIXEL: u128 = 4 + 48 + 200 + super::BYTES_PER_PIXEL;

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

/// Whether two samples differ enough to refine between them.
#[inline]
fn differ(a: &Sample, b: &Sample, tolerance: f32) -> bool {
    let (pa, pb) = (&a.probe, &b.probe);
    if pa.first_cell == u32::MAX || pb.first_cell == u32::MAX {
        if (pa.first_cell == u32::MAX) != (pb.first_cell == u32::MAX) {
            return true;
        }
    } else if a.region != b.region
        || (pa.first_t - pb.first_t).abs() > DEPTH_JUMP * pa.first_t.max(pb.first_t)
    {
        return true;
    }
    if pa.passes != pb.passes || pa.occluder != pb.occluder {
        return true;
    }
    (0..4).any(|k| (a.out.rgba[k] - b.out.rgba[k]).abs() > tolerance)
}

/// The sampler's state between rounds.
struct State {
    w: u32,
    h: u32,
    /// Per pixel: the sample index, [`NONE`] or [`QUEUED`].
    index: Vec<u32>,
    samples: Vec<Sample>,
    /// Faces already refined this round (by face index), to look at each once.
    seen: Vec<u32>,
    /// Pixels queued for the next round.
    queue: Vec<Pixel>,
}

impl State {
    #[inline]
    fn at(&self, p: Pixel) -> u32 {
        self.index[p.row as usize * self.w as usize + p.col as usize]
    }
    /// Queue `p` if it is neither traced nor queued; whether it was queued now.
    #[inline]
    fn enqueue(&mut self, p: Pixel) -> bool {
        let k = p.row as usize * self.w as usize + p.col as usize;
        if self.index[k] == NONE {
            self.index[k] = QUEUED;
            self.queue.push(p);
            true
        } else {
            false
        }
    }

    /// Queue the refinement of the triangle with corner samples `c`.
    fn refine(&mut self, c: [u32; 3]) {
        let px: [Pixel; 3] = c.map(|i| Pixel {
            row: self.samples[i as usize].row,
            col: self.samples[i as usize].col,
        });
        let span = |a: Pixel, b: Pixel| a.row.abs_diff(b.row).max(a.col.abs_diff(b.col));
        if span(px[0], px[1]) <= 1 && span(px[1], px[2]) <= 1 && span(px[2], px[0]) <= 1 {
            return; // no pixel inside but the corners
        }
        let mut added = false;
        for (a, b) in [(px[0], px[1]), (px[1], px[2]), (px[2], px[0])] {
            let span = span(a, b);
            if span >= 2 {
                let m = Pixel {
                    row: ((a.row as u64 + b.row as u64) / 2) as u32,
                    col: ((a.col as u64 + b.col as u64) / 2) as u32,
                };
                added |= self.enqueue(m);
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
            && self.enqueue(centroid)
        {
            return;
        }
        for p in pixels_inside(&pos, self.w, self.h) {
            if self.at(p) == NONE {
                self.enqueue(p);
            }
        }
    }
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

/// The pixels of the image whose centres are inside the triangle `pos` (pixel units).
fn pixels_inside(pos: &[[f64; 2]; 3], w: u32, h: u32) -> impl Iterator<Item = Pixel> + '_ {
    let lo_x = pos.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min).max(0.0) as u32;
    let hi_x = (pos.iter().map(|p| p[0]).fold(0.0, f64::max) as u32).min(w - 1);
    let lo_y = pos.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min).max(0.0) as u32;
    let hi_y = (pos.iter().map(|p| p[1]).fold(0.0, f64::max) as u32).min(h - 1);
    (lo_y..=hi_y).flat_map(move |row| {
        (lo_x..=hi_x).filter_map(move |col| {
            barycentric(pos, col as f64, row as f64).map(|_| Pixel { row, col })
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
pub fn render_adaptive<Src: RaySource>(
    frame: &Frame<Src>,
    params: &AdaptiveSampling,
    opts: &RenderOptions,
) -> Result<RenderOutput> {
    let start = Instant::now();
    let (w, h) = (frame.camera.width, frame.camera.height);
    let n = w as usize * h as usize;
    crate::base::budget::check_items(
        || format!("adaptive sampling of an image of {w}x{h} pixels"),
        n as u128,
        ADAPTIVE_BYTES_PER_PIXEL,
    )?;
    let tolerance = params.tolerance as f32;
    let refine_all = params.tolerance == 0.0;
    let mut st = State {
        w,
        h,
        index: vec![NONE; n],
        samples: Vec::new(),
        seen: Vec::new(),
        queue: lattice(w, h, params.initial_spacing.max(1)),
    };
    for p in std::mem::take(&mut st.queue) {
        st.enqueue(p);
    }
    let mut stats = TraceStats::default();
    let traced = AtomicU64::new(0);
    let cancelled = AtomicBool::new(false);
    let mut tri: DelaunayTriangulation<Vertex> = DelaunayTriangulation::new();
    let mut round = 0u32;
    // After a round queues nothing, every face is checked once more: a refined face that
    // its new samples did not replace (a rounded midpoint outside its circumcircle) is found
    // there.
    loop {
        if st.queue.is_empty() {
            let faces: Vec<[u32; 3]> = tri
                .inner_faces()
                .map(|f| f.vertices().map(|v| v.data().sample))
                .collect();
            refine_faces(&mut st, &faces, refine_all, tolerance);
            if st.queue.is_empty() {
                break;
            }
        }
        let mut queue = std::mem::take(&mut st.queue);
        sort_coherent(&mut queue);
        let t0 = Instant::now();
        let new = trace(frame, &queue, opts, &traced, &cancelled, n as u64)?;
        let t1 = Instant::now();
        let first = st.samples.len() as u32;
        for (s, sst) in new {
            stats.merge(&sst);
            for x in s {
                let i = st.samples.len() as u32;
                st.index[x.row as usize * w as usize + x.col as usize] = i;
                st.samples.push(x);
            }
        }
        let vertex = |i: u32, s: &Sample| Vertex {
            pos: Point2::new(s.col as f64, s.row as f64),
            sample: i,
        };
        let mut faces: Vec<[u32; 3]> = Vec::new();
        if round == 0 {
            let verts: Vec<Vertex> = st
                .samples
                .iter()
                .enumerate()
                .map(|(i, s)| vertex(i as u32, s))
                .collect();
            tri = DelaunayTriangulation::bulk_load(verts)
                .map_err(|e| Error::Unsupported(format!("adaptive sampling: {e}")))?;
            faces.extend(
                tri.inner_faces()
                    .map(|f| f.vertices().map(|v| v.data().sample)),
            );
        } else {
            let mut handles: Vec<FixedVertexHandle> = Vec::new();
            for i in first..st.samples.len() as u32 {
                let v = vertex(i, &st.samples[i as usize]);
                handles.push(
                    tri.insert(v)
                        .map_err(|e| Error::Unsupported(format!("adaptive sampling: {e}")))?,
                );
            }
            st.seen.resize(tri.num_all_faces(), u32::MAX);
            for hv in handles {
                for e in tri.vertex(hv).out_edges() {
                    if let Some(f) = e.face().as_inner() {
                        let k = f.fix().index();
                        if st.seen[k] != round {
                            st.seen[k] = round;
                            faces.push(f.vertices().map(|v| v.data().sample));
                        }
                    }
                }
            }
        }
        let t2 = Instant::now();
        refine_faces(&mut st, &faces, refine_all, tolerance);
        if std::env::var_os("TC_T").is_some() {
            eprintln!("round {round}: {} rays trace {:.3} tri {:.3} refine {:.3}", queue.len(), (t1-t0).as_secs_f64(), (t2-t1).as_secs_f64(), t2.elapsed().as_secs_f64());
        }
        if let Some(cb) = opts.refined {
            if !st.queue.is_empty() {
                let filled = fill(&st, &tri, frame.values, false);
                cb(&Refinement {
                    round,
                    rays: stats.rays,
                    image: &filled.image,
                    last: false,
                });
            }
        }
        round += 1;
    }
    let t3 = Instant::now();
    let mut filled = fill(&st, &tri, frame.values, opts.depth);
    if std::env::var_os("TC_T").is_some() {
        eprintln!("fill {:.3}", t3.elapsed().as_secs_f64());
    }
    // Pixels no triangle covered (none are expected: the samples' hull is the image) are
    // traced rather than left empty.
    let left: Vec<Pixel> = (0..n)
        .filter(|&k| !filled.covered[k])
        .map(|k| Pixel {
            row: (k / w as usize) as u32,
            col: (k % w as usize) as u32,
        })
        .collect();
    if !left.is_empty() {
        for (s, sst) in trace(frame, &left, opts, &traced, &cancelled, n as u64)? {
            stats.merge(&sst);
            for x in s {
                filled.put(x.row as usize * w as usize + x.col as usize, &x.out);
            }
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
    })
}

/// Queue the refinement of every face (corner samples) whose corners differ.
fn refine_faces(st: &mut State, faces: &[[u32; 3]], refine_all: bool, tolerance: f32) {
    for c in faces {
        let s = |k: usize| &st.samples[c[k] as usize];
        if refine_all
            || differ(s(0), s(1), tolerance)
            || differ(s(1), s(2), tolerance)
            || differ(s(2), s(0), tolerance)
        {
            st.refine(*c);
        }
    }
}

/// Trace `pixels` in parallel chunks; each chunk's samples and counters.
fn trace<Src: RaySource>(
    frame: &Frame<Src>,
    pixels: &[Pixel],
    opts: &RenderOptions,
    traced: &AtomicU64,
    cancelled: &AtomicBool,
    total: u64,
) -> Result<Vec<(Vec<Sample>, TraceStats)>> {
    let out: Vec<(Vec<Sample>, TraceStats)> = pixels
        .par_chunks(CHUNK)
        .map_init(Src::Scratch::default, |scratch, chunk| {
            let mut stats = TraceStats::default();
            let mut v = Vec::with_capacity(chunk.len());
            if opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                cancelled.store(true, Ordering::Relaxed);
                return (v, stats);
            }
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
                    Some(&mut probe),
                );
                let region = match frame.regions {
                    Some(r) if probe.first_cell != u32::MAX => {
                        r.get(probe.first_cell as usize).copied().unwrap_or(u32::MAX)
                    }
                    _ => u32::MAX,
                };
                v.push(Sample {
                    row: p.row,
                    col: p.col,
                    out: PixelOut::from(px),
                    probe,
                    region,
                });
            }
            let d = traced.fetch_add(chunk.len() as u64, Ordering::Relaxed) + chunk.len() as u64;
            if let Some(cb) = opts.progress {
                cb(d.min(total), total);
            }
            (v, stats)
        })
        .collect();
    if cancelled.load(Ordering::Relaxed) {
        return Err(Error::Cancelled);
    }
    Ok(out)
}

/// The image filled from the samples and the triangulation.
struct Filled {
    image: Image,
    values: Option<Vec<f32>>,
    depth: Option<Vec<f32>>,
    covered: Vec<bool>,
}

impl Filled {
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

/// Every traced pixel as traced; every other pixel inside a triangle by barycentric
/// interpolation of its corners (premultiplied RGBA, values, depth).
fn fill(st: &State, tri: &DelaunayTriangulation<Vertex>, values: bool, depth: bool) -> Filled {
    let (w, h) = (st.w, st.h);
    let n = w as usize * h as usize;
    let mut f = Filled {
        image: Image::new(w, h),
        values: values.then(|| vec![f32::NAN; n]),
        depth: depth.then(|| vec![f32::NAN; n]),
        covered: vec![false; n],
    };
    for s in &st.samples {
        f.put(s.row as usize * w as usize + s.col as usize, &s.out);
    }
    for face in tri.inner_faces() {
        let c = face.vertices().map(|v| &st.samples[v.data().sample as usize]);
        let pos = c.map(|s| [s.col as f64, s.row as f64]);
        // A triangle whose corners are adjacent pixels has no pixel of its own.
        let span = |a: &Sample, b: &Sample| a.row.abs_diff(b.row).max(a.col.abs_diff(b.col));
        if span(c[0], c[1]) <= 1 && span(c[1], c[2]) <= 1 && span(c[2], c[0]) <= 1 {
            continue;
        }
        for p in pixels_inside(&pos, w, h) {
            let k = p.row as usize * w as usize + p.col as usize;
            if f.covered[k] {
                continue;
            }
            let Some(l) = barycentric(&pos, p.col as f64, p.row as f64) else {
                continue;
            };
            let mut rgba = [0f32; 4];
            for (ch, out) in rgba.iter_mut().enumerate() {
                *out = (c[0].out.rgba[ch] as f64 * l[0]
                    + c[1].out.rgba[ch] as f64 * l[1]
                    + c[2].out.rgba[ch] as f64 * l[2]) as f32;
            }
            let o = PixelOut {
                rgba,
                value: interpolate(c.map(|s| s.out.value), l),
                depth: interpolate(c.map(|s| s.out.depth), l),
            };
            f.put(k, &o);
        }
    }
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
