//! Distributed rendering: a mesh partitioned across ranks, rendered exactly by sort-last
//! compositing of per-ray fragments.
//!
//! Every rank traces every ray of the image through its own cells
//! ([`render_fragments`]); each pass of a ray through them is integrated on its own into a
//! [`Fragment`] (`[t_in, t_out]` and the scheme's state). The image is split into bands of
//! rows, one per rank; each rank sends every other rank the fragments of its band
//! (direct-send, adjacent fragments of one rank merged first), composites the fragments of
//! its own band in `t` order ([`compose::composite`]), and rank 0 gathers the bands. Because
//! the integrals over disjoint intervals compose exactly, the image equals the single-process
//! image for any partition — non-convex pieces, pieces a ray crosses in interleaved order —
//! to rounding: the walk's decisions depend on the vertex coordinates only (the perturbation
//! is of the ray, `traverse::predicates`), so a ray is in the same tet on its rank as in the
//! whole mesh.
//!
//! What differs from a single process:
//! - **Early ray termination** is applied after compositing, per fragment: every rank
//!   integrates its whole part of the ray (no saving), and compositing stops after the
//!   fragment where the opacity reached the threshold. The image then differs from the
//!   single-process one by at most `1 − threshold` of what lies behind that point (with
//!   `"early_termination": 1`, none).
//! - **The depth image** is found in a second round: the band's owner knows, per pixel,
//!   which fragment's interval holds the threshold and the transmittance in front of it;
//!   the rank that made the fragment traces that ray again from there.
//! - **Smooth (vertex) gradients** at vertices on a piece boundary are completed with the
//!   other ranks' tets around them (their volume-weighted sums are exchanged, vertices
//!   matched by their coordinates bit for bit), so they are the whole mesh's to rounding.
//! - One ray per pixel, full sampling: `samples_per_pixel > 1` and adaptive sampling are
//!   refused.
//! - **Cancellation** ([`RenderOptions::cancel`]) is checked per row while tracing and at
//!   the points where the ranks agree anyway; a cancel on any rank makes every rank return
//!   [`Error::Cancelled`] ([`agree`]). **Progress** ([`RenderOptions::progress`]) is each
//!   rank's own: `(rows traced, rows of the image)`.
//!
//! The collectives are a trait ([`comm::Communicator`]), implemented for MPI (the `mpi`
//! feature) and for ranks as threads of one process ([`comm::LocalRanks`]).

pub(crate) mod comm;
pub mod compose;
pub mod fragment;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod partition;

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;

pub use comm::{min, Communicator, LocalRanks};
pub use fragment::{trace_fragments, Fragment, Payload, WIRE_WORDS};

use crate::base::error::{Error, Result};
use crate::base::image::Image;
use crate::mesh::Mesh;
use crate::render::{DepthImage, Frame, RenderOptions, RenderOutput};
use crate::scene::{Sampling, Scene};
use crate::traverse::{RaySource, TraceStats};

/// Bytes of one fragment in memory and on the wire.
pub const FRAGMENT_BYTES: u128 = (WIRE_WORDS * 8) as u128;

/// Every ray's fragments through one rank's cells: pixel `i`'s are
/// `fragments[offsets[i]..offsets[i + 1]]`, in increasing `t`.
#[derive(Debug, Clone, Default)]
pub struct FragmentImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height + 1` offsets into `fragments` (row-major pixels, row 0 at the top).
    pub offsets: Vec<usize>,
    /// The fragments.
    pub fragments: Vec<Fragment>,
    /// Traversal counters of this rank.
    pub stats: TraceStats,
}

impl FragmentImage {
    /// The fragments of pixel `i` (row-major).
    pub fn pixel(&self, i: usize) -> &[Fragment] {
        &self.fragments[self.offsets[i]..self.offsets[i + 1]]
    }
}

/// Options of [`render_fragments`] besides the scene.
#[derive(Debug, Clone, Copy, Default)]
pub struct FragmentOptions<'a> {
    /// Append each ray's occluder (surface, depth input) as an end fragment (exactly one
    /// rank does, since all ranks see the same occluders).
    pub report_end: bool,
    /// The largest gradient magnitude over all ranks (for gradient-modulated shading);
    /// `None`: this rank's.
    pub max_grad: Option<f64>,
    /// The depth input (see [`RenderOptions::depth_in`]).
    pub depth_in: Option<&'a DepthImage>,
}

/// The fragments of every pixel-centre ray of `scene` through `mesh` (one rank's cells).
/// The scene's transfer function should be fitted already (to the range over all ranks);
/// a scene still to be fitted is fitted to this mesh's range. Each ray's fragments are
/// merged where they touch ([`compose::merge_adjacent`]). The number of fragments is
/// checked against the memory budget as they are made.
pub fn render_fragments(
    mesh: &Mesh,
    scene: &Scene,
    opts: &FragmentOptions,
) -> Result<FragmentImage> {
    check_supported(scene)?;
    let s = crate::render::scene_scalars(mesh, scene)?;
    let tracer = crate::render::frame_tracer(mesh, s.scalars(), &scene.camera)?;
    let ro = RenderOptions {
        depth_in: opts.depth_in,
        ..Default::default()
    };
    let over = crate::render::FrameOverrides {
        max_grad: opts.max_grad,
        ..Default::default()
    };
    crate::render::prepare_frame(&tracer, scene, &ro, &over, |frame, _| {
        fragments_of(frame, opts.report_end, &ro)
    })
}

/// The scene options a distributed render supports.
fn check_supported(scene: &Scene) -> Result<()> {
    if let Some(key) = crate::render::context_key(&scene.context) {
        return Err(Error::scene(
            key,
            "a distributed render does not draw the boundary surface or slices: render the mesh on one process",
        ));
    }
    if scene.shadows.is_some() {
        return Err(Error::scene(
            "shadows",
            "a distributed render does not cast shadows (the light's path crosses other ranks' cells): render the mesh on one process",
        ));
    }
    if scene.samples_per_pixel > 1 {
        return Err(Error::Unsupported(
            "a distributed render traces one ray per pixel: set \"samples_per_pixel\" to 1".into(),
        ));
    }
    if !matches!(scene.sampling, Sampling::Full) {
        return Err(Error::Unsupported(
            "a distributed render samples every pixel: adaptive sampling is not supported".into(),
        ));
    }
    Ok(())
}

/// [`Error::Cancelled`] when `opts.cancel` is set.
fn check_cancel(opts: &RenderOptions) -> Result<()> {
    match opts.cancel {
        Some(c) if c.load(Ordering::Relaxed) => Err(Error::Cancelled),
        _ => Ok(()),
    }
}

/// The fragments of every pixel of `frame`, rows in parallel. `opts.cancel` is checked
/// before each row, and once all are done (a cancel while tracing is
/// [`Error::Cancelled`], however far the rows got); `opts.progress` is called after each
/// row with `(rows done, rows)`.
fn fragments_of<Src: RaySource>(
    frame: &Frame<'_, Src>,
    report_end: bool,
    opts: &RenderOptions,
) -> Result<FragmentImage> {
    let (w, h) = (frame.camera.width(), frame.camera.height());
    crate::render::check_image_memory(w, h)?;
    let mut setup = *frame.setup;
    setup.depth_threshold = None;
    let budget = crate::base::budget::max_memory() as u128 / FRAGMENT_BYTES;
    let made = AtomicU64::new(0);
    let done = AtomicU64::new(0);
    let rows: Vec<Result<RowFragments>> = (0..h)
        .into_par_iter()
        .map_init(Src::Scratch::default, |scratch, r| {
            check_cancel(opts)?;
            let mut stats = TraceStats::default();
            let mut counts = Vec::with_capacity(w as usize);
            let mut frags = Vec::new();
            let mut ray = Vec::new();
            for c in 0..w {
                ray.clear();
                trace_fragments(
                    frame.src,
                    frame.camera,
                    &setup,
                    frame.occluders,
                    r,
                    c,
                    report_end,
                    scratch,
                    &mut stats,
                    &mut ray,
                );
                let n = compose::merge_adjacent(&mut ray);
                frags.extend_from_slice(&ray[..n]);
                counts.push(n);
            }
            stats.pixels += w as u64;
            let total = made.fetch_add(frags.len() as u64, Ordering::Relaxed)
                + frags.len() as u64;
            if total as u128 > budget {
                return Err(Error::TooLarge(format!(
                    "more than {total} fragments ({} bytes each) for a {w}x{h} image: over the memory budget of {}",
                    FRAGMENT_BYTES,
                    crate::base::budget::human(crate::base::budget::max_memory())
                )));
            }
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(cb) = opts.progress {
                cb(d, h as u64);
            }
            Ok(RowFragments {
                counts,
                frags,
                stats,
            })
        })
        .collect();
    check_cancel(opts)?;
    let mut out = FragmentImage {
        width: w,
        height: h,
        offsets: Vec::with_capacity(w as usize * h as usize + 1),
        ..Default::default()
    };
    out.offsets.push(0);
    for row in rows {
        let RowFragments {
            counts,
            frags,
            stats,
        } = row?;
        for n in counts {
            let last = out.offsets[out.offsets.len() - 1];
            out.offsets.push(last + n);
        }
        out.fragments.extend(frags);
        out.stats.merge(&stats);
    }
    Ok(out)
}

/// One row's fragments: each pixel's count, the fragments, the counters.
struct RowFragments {
    counts: Vec<usize>,
    frags: Vec<Fragment>,
    stats: TraceStats,
}

/// What a distributed render measured on this rank.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RankTimes {
    /// Seconds tracing this rank's fragments.
    pub trace_s: f64,
    /// Seconds exchanging fragments (all-to-all).
    pub exchange_s: f64,
    /// Seconds compositing this rank's band.
    pub composite_s: f64,
    /// Seconds of the depth round (0 without depth).
    pub depth_s: f64,
    /// Seconds gathering the bands to rank 0.
    pub gather_s: f64,
    /// Fragments this rank made (after merging).
    pub fragments: u64,
    /// Fragment bytes this rank sent to other ranks.
    pub bytes_sent: u64,
}

impl RankTimes {
    fn to_words(self) -> Vec<f64> {
        vec![
            self.trace_s,
            self.exchange_s,
            self.composite_s,
            self.depth_s,
            self.gather_s,
            self.fragments as f64,
            self.bytes_sent as f64,
        ]
    }
    fn from_words(w: &[f64]) -> RankTimes {
        let g = |i: usize| w.get(i).copied().unwrap_or(f64::NAN);
        RankTimes {
            trace_s: g(0),
            exchange_s: g(1),
            composite_s: g(2),
            depth_s: g(3),
            gather_s: g(4),
            fragments: g(5) as u64,
            bytes_sent: g(6) as u64,
        }
    }
}

/// The result of a distributed render on one rank: the image on rank 0 (`None` on the
/// others) and this rank's figures.
#[derive(Debug, Clone)]
pub struct DistributedOutput {
    /// The render, on rank 0. Its stats are every rank's counters summed (the tracing and
    /// the depth round): `rays` counts each rank's trace of a pixel's ray through its cells
    /// (a pixel's ray is traced by every rank with cells), `pixels` is the image's.
    pub output: Option<RenderOutput>,
    /// This rank's times and counts.
    pub times: RankTimes,
    /// Every rank's, by rank, on rank 0 (empty on the others).
    pub ranks: Vec<RankTimes>,
}

/// A mesh spread over the ranks of a communicator, for [`crate::render::render`]: each rank
/// passes its own part, and every rank of `comm` calls `render` with the same scene, which
/// renders collectively, with the same `opts.depth_in` (ranks that disagree on
/// `opts.depth` all fail). Rank 0 gets the image; the result equals [`crate::render::render`] of the whole mesh (see the module documentation for
/// what differs). A scene still to be fitted is fitted to the field's range over all ranks.
/// An error on any rank is an error on every rank (rank 0's names the rank and its
/// message), so no rank is left waiting.
///
/// `opts` as for a single process, each rank its own:
/// - `cancel` is checked before the render, before each row this rank traces, after its
///   tracing and after the exchange; once it is set on any rank, every rank returns
///   [`Error::Cancelled`] at the next point where the ranks agree (no rank is left waiting);
/// - `progress` is called from this rank's worker threads with `(rows traced, rows of the
///   image)` as it traces its cells (a rank without cells: once, with both the row count);
/// - `refined` is called on rank 0 once, with the finished image (as the tile driver calls
///   it for a full render; adaptive sampling is refused);
/// - `depth` and `depth_in` as for [`crate::render::render`].
///
/// ```
/// use tetcast::distributed::{Distributed, LocalRanks};
/// use tetcast::render::{render, RenderOptions};
/// # let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes");
/// # let mesh = tetcast::io::load_mesh(dir.join("sphere_5k.vtu"), &Default::default())?;
/// # let mut scene = tetcast::scene::Scene::from_file(&dir.join("sphere_5k.scene.json"))?;
/// # scene.camera = scene.camera.with_size(64, 64)?;
/// use tetcast::distributed::{partition, Communicator};
/// // Two ranks as threads of this process, each with the cells of two slabs along x.
/// let owners = partition::slab_owners(&mesh, 0, 4, 2);
/// let parts = partition::split_by_owner(&mesh, &owners, 2)?;
/// let outputs = LocalRanks::run(2, |comm| {
///     let part = Distributed { comm, local: parts[comm.rank()].as_ref() };
///     render(&part, &scene, &RenderOptions::default()).map(|d| d.output)
/// });
/// let whole = render(&mesh, &scene, &RenderOptions::default())?;
/// let image = outputs[0].as_ref().unwrap().as_ref().unwrap().image.clone(); // on rank 0
/// assert!(outputs[1].as_ref().unwrap().is_none());
/// let worst = image.pixels.iter().zip(&whole.image.pixels)
///     .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
///     .fold(0.0f32, f32::max);
/// assert!(worst < 1e-5, "differs from the single-process image by {worst}");
/// # Ok::<(), tetcast::Error>(())
/// ```
#[derive(Debug, Clone, Copy)]
pub struct Distributed<'a, C: ?Sized> {
    /// The ranks rendering together.
    pub comm: &'a C,
    /// This rank's cells, ghost cells excluded (`None`: none).
    pub local: Option<&'a Mesh>,
}

impl<C: Communicator + ?Sized> crate::render::Renderable for Distributed<'_, C> {
    type Output = DistributedOutput;
    fn render_checked(&self, scene: &Scene, opts: &RenderOptions) -> Result<DistributedOutput> {
        crate::render::require_cpu(scene, "a mesh spread over ranks")?;
        render_distributed(self.comm, self.local, scene, opts)
    }
}

/// The distributed render of [`Distributed`] (its documentation says what each rank does).
pub(crate) fn render_distributed<C: Communicator + ?Sized>(
    comm: &C,
    local: Option<&Mesh>,
    scene: &Scene,
    opts: &RenderOptions,
) -> Result<DistributedOutput> {
    let start = Instant::now();
    agree(
        comm,
        check_supported(scene).and_then(|()| check_cancel(opts)),
    )?;
    // The depth round is collective: every rank asks for the depth, or none does.
    let d = if opts.depth { 1.0 } else { 0.0 };
    let asked = comm.max(&[d, -d])?;
    if asked[0] != -asked[1] {
        return Err(Error::Unsupported(
            "the ranks of a distributed render disagree on the depth output: every rank must ask for it, or none".into(),
        ));
    }
    // The transfer function fitted to the range over all ranks.
    let local_range = local.and_then(|m| {
        m.field(&scene.field)
            .ok()
            .and_then(|f| f.range(scene.component))
    });
    let (lo, hi) = local_range.unwrap_or((f64::INFINITY, f64::NEG_INFINITY));
    let r = comm.max(&[-lo, hi])?;
    let range = (-r[0] <= r[1]).then_some((-r[0], r[1]));
    let scene = agree(comm, scene.fitted(range).map(|s| s.into_owned()))?;
    // The gradients, once: smooth (vertex) gradients on piece boundaries get the other
    // ranks' tets around each boundary vertex, so that they are the whole mesh's; the
    // largest magnitude is taken over all ranks (gradient-modulated shading).
    let compositing = scene.compositing();
    let grads = if compositing.needs_gradients() {
        let mine = match local {
            Some(m) => local_gradients(m, &scene),
            None => Ok(None),
        };
        let mut mine = agree(comm, mine)?;
        if compositing.smooth_gradients() {
            let words = match (local, &mine) {
                (Some(m), Some(p)) => boundary_words(m, &p.sums),
                _ => Vec::new(),
            };
            let got = comm.exchange(vec![words; comm.size()])?;
            if let (Some(m), Some(p)) = (local, mine.as_mut()) {
                p.added = matching_sums(m, &got, comm.rank());
            }
        }
        let g = mine.map(|p| {
            let smooth = compositing.smooth_gradients();
            crate::mesh::gradient::Gradients::from_sums(p.cells, smooth.then_some(p.sums), &p.added)
        });
        let local_max = match (local, &g) {
            (Some(m), Some(g)) => {
                use crate::integrate::composite::GradientField;
                crate::mesh::gradient::MeshGradients::new(m, g).max_magnitude()
            }
            _ => 0.0,
        };
        let max = comm.max(&[local_max])?[0];
        Some((g, max))
    } else {
        None
    };
    let max_grad = grads.as_ref().map(|(_, m)| *m);
    // The rank that reports occluders: the first one with cells.
    let reporter = lowest_rank_with_cells(comm, local.is_some())?;
    let job = Job {
        scene: &scene,
        report_end: comm.rank() == reporter,
        opts,
        start,
    };
    // The local frame lives through the whole exchange (the depth round traces again).
    let Some(m) = local else {
        agree(comm, Ok(()))?;
        return protocol::<C, crate::traverse::Tracer>(comm, None, &job);
    };
    let mut entered = false;
    let r = (|| {
        let s = crate::render::scene_scalars(m, &scene)?;
        let tracer = crate::render::frame_tracer(m, s.scalars(), &scene.camera)?;
        let over = crate::render::FrameOverrides {
            max_grad,
            gradients: grads.as_ref().and_then(|(g, _)| g.as_ref()),
            ..Default::default()
        };
        crate::render::prepare_frame(&tracer, &scene, opts, &over, |frame, _| {
            entered = true;
            agree(comm, Ok(()))?;
            protocol(comm, Some(frame), &job)
        })
    })();
    match r {
        Err(e) if !entered => agree(comm, Err(e)),
        r => r,
    }
}

/// The lowest rank for which `has_cells` is true (collective); an error on every rank when
/// no rank has cells.
pub fn lowest_rank_with_cells<C: Communicator + ?Sized>(
    comm: &C,
    has_cells: bool,
) -> Result<usize> {
    let first = comm.max(&[if has_cells {
        -(comm.rank() as f64)
    } else {
        f64::NEG_INFINITY
    }])?[0];
    if first == f64::NEG_INFINITY {
        return Err(Error::Unsupported(
            "no rank holds any cells: nothing to render".into(),
        ));
    }
    Ok((-first) as usize)
}

/// What every rank's part of the protocol needs.
struct Job<'a, 'o> {
    scene: &'a Scene,
    report_end: bool,
    /// Depth, cancellation, progress, refinement callback.
    opts: &'a RenderOptions<'o>,
    start: Instant,
}

/// A received fragment and the rank that made it.
#[derive(Debug, Clone, Copy)]
struct Tagged {
    fragment: Fragment,
    rank: usize,
}

/// Trace, exchange, composite, find the depth, gather: every rank, `frame` its cells'
/// (`None`: it has none).
fn protocol<C: Communicator + ?Sized, Src: RaySource>(
    comm: &C,
    frame: Option<&Frame<'_, Src>>,
    job: &Job,
) -> Result<DistributedOutput> {
    let mut times = RankTimes::default();
    let depth = job.opts.depth;
    let scene = job.scene;
    let compositing = scene.compositing();
    let (w, h) = (scene.width(), scene.height());
    let n = comm.size();
    let t0 = Instant::now();
    let frags = match frame {
        Some(f) => fragments_of(f, job.report_end, job.opts),
        None => {
            // Nothing to trace: done at once.
            if let Some(cb) = job.opts.progress {
                cb(h as u64, h as u64);
            }
            check_cancel(job.opts).map(|()| FragmentImage {
                width: w,
                height: h,
                offsets: vec![0; w as usize * h as usize + 1],
                ..Default::default()
            })
        }
    };
    let frags = agree(comm, frags)?;
    times.trace_s = t0.elapsed().as_secs_f64();
    times.fragments = frags.fragments.len() as u64;
    // Direct-send: each band's fragments to the band's owner.
    let t1 = Instant::now();
    let send: Vec<Vec<f64>> = (0..n)
        .map(|q| {
            let rows = band(h, n, q);
            pack(&frags, rows.start * w as usize..rows.end * w as usize)
        })
        .collect();
    times.bytes_sent = send
        .iter()
        .enumerate()
        .filter(|(q, _)| *q != comm.rank())
        .map(|(_, v)| v.len() as u64 * 8)
        .sum();
    let got = comm.exchange(send)?;
    times.exchange_s = t1.elapsed().as_secs_f64();
    // Composite the band.
    let t2 = Instant::now();
    let rows = band(h, n, comm.rank());
    let first_px = rows.start * w as usize;
    let px = rows.len() * w as usize;
    let lists = agree(
        comm,
        unpack(&got, px).and_then(|l| check_cancel(job.opts).map(|()| l)),
    )?;
    drop(got);
    let tf = &scene.transfer_function;
    let composed: Vec<(crate::integrate::PixelValue, Vec<Tagged>)> = lists
        .into_par_iter()
        .map(|mut l| {
            l.sort_by(|a, b| {
                a.fragment
                    .t_in
                    .total_cmp(&b.fragment.t_in)
                    .then(a.fragment.t_out.total_cmp(&b.fragment.t_out))
            });
            let f: Vec<Fragment> = l.iter().map(|t| t.fragment).collect();
            (compose::composite(&compositing, tf, &f), l)
        })
        .collect();
    times.composite_s = t2.elapsed().as_secs_f64();
    let mut pixels: Vec<crate::integrate::PixelValue> = Vec::with_capacity(px);
    let mut depth_asks: Vec<Vec<f64>> = vec![Vec::new(); n];
    // Pixels whose depth lies inside a fragment: (band pixel, the fragment's rank).
    let mut asked: Vec<(usize, usize)> = Vec::new();
    let threshold = scene.depth_threshold;
    for (i, (mut p, l)) in composed.into_iter().enumerate() {
        if depth {
            match depth_search(&l, threshold) {
                DepthSearch::At(t) => p.depth = t,
                DepthSearch::Ask { rank, span } => {
                    depth_asks[rank].extend_from_slice(&[
                        (first_px + i) as f64,
                        span.t_in,
                        span.t_out,
                        span.transmittance_before,
                    ]);
                    asked.push((i, rank));
                }
                DepthSearch::Nowhere => {}
            }
        }
        pixels.push(p);
    }
    // This rank's counters: its tracing, and its part of the depth round.
    let mut local_stats = frags.stats;
    // The depth round: each fragment's rank finds the depth inside it; the answers come
    // back in the order asked.
    if depth {
        let t3 = Instant::now();
        let asks = comm.exchange(depth_asks)?;
        let answers: Vec<Vec<f64>> = asks
            .iter()
            .map(|words| match frame {
                Some(f) => {
                    let (d, st) = answer_depths(f, words);
                    local_stats.merge(&st);
                    d
                }
                None => vec![f64::NAN; words.len() / 4],
            })
            .collect();
        let answers = comm.exchange(answers)?;
        let mut next = vec![0usize; n];
        for &(i, rank) in &asked {
            if let Some(&d) = answers[rank].get(next[rank]) {
                pixels[i].depth = d;
            }
            next[rank] += 1;
        }
        times.depth_s = t3.elapsed().as_secs_f64();
    }
    // Gather the bands.
    let t4 = Instant::now();
    let mut words = Vec::with_capacity(px * 6);
    for p in &pixels {
        words.extend_from_slice(&p.rgba);
        words.push(p.value);
        words.push(p.depth);
    }
    let bands = comm.gather(words)?;
    let counts = comm.sum(&stats_to_words(&local_stats))?;
    times.gather_s = t4.elapsed().as_secs_f64();
    let all_times = comm.gather(times.to_words())?;
    if comm.rank() != 0 {
        return Ok(DistributedOutput {
            output: None,
            times,
            ranks: Vec::new(),
        });
    }
    let n_px = w as usize * h as usize;
    let mut image = Image::new(w, h);
    let mut values = compositing.has_values().then(|| vec![f32::NAN; n_px]);
    let mut depth = depth.then(|| vec![f32::NAN; n_px]);
    for (i, p) in bands
        .iter()
        .flat_map(|b| b.chunks_exact(6))
        .take(n_px)
        .enumerate()
    {
        image.pixels[i] = [p[0] as f32, p[1] as f32, p[2] as f32, p[3] as f32];
        if let Some(v) = values.as_mut() {
            v[i] = p[4] as f32;
        }
        if let Some(d) = depth.as_mut() {
            d[i] = p[5] as f32;
        }
    }
    let mut stats = stats_from_words(&counts);
    // The image driver's count (each rank's is the pixels it traced for).
    stats.pixels = n_px as u64;
    if let Some(cb) = job.opts.refined {
        cb(&crate::render::Refinement {
            round: 0,
            rays: stats.rays,
            image: &image,
            last: true,
        });
    }
    Ok(DistributedOutput {
        output: Some(RenderOutput {
            image,
            values,
            depth,
            stats,
            seconds: job.start.elapsed().as_secs_f64(),
            sampler: None,
            walk_cache: Default::default(),
        }),
        times,
        ranks: all_times.iter().map(|w| RankTimes::from_words(w)).collect(),
    })
}

/// Words of [`stats_to_words`].
const STATS_WORDS: usize = TraceStats::COUNTERS;

/// Every counter of `s` as a word, for [`Communicator::sum`] (exact below 2⁵³).
fn stats_to_words(s: &TraceStats) -> [f64; STATS_WORDS] {
    s.counters().map(|x| x as f64)
}

/// The counters [`stats_to_words`] wrote (a missing word is 0).
fn stats_from_words(w: &[f64]) -> TraceStats {
    TraceStats::from_counters(std::array::from_fn(|i| {
        w.get(i).copied().unwrap_or(0.0) as u64
    }))
}

/// Where a pixel's depth is, from its sorted fragments.
enum DepthSearch {
    /// Known here: an end (surface, depth input, cap) in front of any fragment that
    /// reaches the threshold.
    At(f64),
    /// Inside this fragment of that rank.
    Ask {
        rank: usize,
        span: fragment::DepthSpan,
    },
    /// The threshold is never reached.
    Nowhere,
}

fn depth_search(l: &[Tagged], threshold: f64) -> DepthSearch {
    let mut t_acc = 1.0f64;
    for x in l {
        match x.fragment.payload {
            Payload::Colour { transmittance, .. } => {
                if 1.0 - t_acc * transmittance >= threshold {
                    return DepthSearch::Ask {
                        rank: x.rank,
                        span: fragment::DepthSpan {
                            t_in: x.fragment.t_in,
                            t_out: x.fragment.t_out,
                            transmittance_before: t_acc,
                        },
                    };
                }
                t_acc *= transmittance;
            }
            Payload::End { .. } => return DepthSearch::At(x.fragment.t_in),
            // The single-value schemes have no depth.
            Payload::Max { .. } | Payload::Mean { .. } | Payload::OpticalDepth { .. } => {
                return DepthSearch::Nowhere
            }
        }
    }
    DepthSearch::Nowhere
}

/// The depths other ranks asked this one for (`[pixel, t_in, t_out, T_before]` each), in
/// the order asked, and the counters of tracing them.
fn answer_depths<Src: RaySource>(frame: &Frame<'_, Src>, words: &[f64]) -> (Vec<f64>, TraceStats) {
    let w = frame.camera.width() as usize;
    let n_px = w * frame.camera.height() as usize;
    let answers: Vec<(f64, TraceStats)> = words
        .par_chunks_exact(4)
        .map_init(Src::Scratch::default, |scratch, a| {
            let mut stats = TraceStats::default();
            let i = a[0];
            if !(i >= 0.0 && (i as usize) < n_px) {
                return (f64::NAN, stats);
            }
            let i = i as usize;
            let d = fragment::depth_in_fragment(
                frame.src,
                frame.camera,
                frame.setup,
                frame.occluders,
                (i / w) as u32,
                (i % w) as u32,
                fragment::DepthSpan {
                    t_in: a[1],
                    t_out: a[2],
                    transmittance_before: a[3],
                },
                scratch,
                &mut stats,
            );
            (d, stats)
        })
        .collect();
    let mut stats = TraceStats::default();
    let depths = answers
        .into_iter()
        .map(|(d, st)| {
            stats.merge(&st);
            d
        })
        .collect();
    (depths, stats)
}

/// Words per boundary-vertex record: `x, y, z, Σ|V|∇s (3), Σ|V|`.
const SUM_WORDS: usize = 7;

/// A rank's gradients before the boundary exchange: per tet, the vertices' sums, and what
/// the other ranks add.
struct LocalGradients {
    cells: Vec<glam::DVec3>,
    sums: Vec<crate::mesh::gradient::VertexSum>,
    added: Vec<crate::mesh::gradient::AddedSum>,
}

/// This rank's per-tet gradients and vertex sums of the scene's field (`None` for a cell
/// field: the frame then reports that shading needs a point field).
fn local_gradients(mesh: &Mesh, scene: &Scene) -> Result<Option<LocalGradients>> {
    use crate::mesh::gradient::Gradients;
    let s = crate::render::scene_scalars(mesh, scene)?;
    let crate::traverse::Scalars::Point(v) = s.scalars() else {
        return Ok(None);
    };
    let cells = Gradients::cells(mesh, v);
    let sums = if scene.compositing().smooth_gradients() {
        Gradients::vertex_sums(mesh, &cells)
    } else {
        Vec::new()
    };
    Ok(Some(LocalGradients {
        cells,
        sums,
        added: Vec::new(),
    }))
}

/// The sums at the vertices of this rank's boundary faces, as words (see [`SUM_WORDS`]).
fn boundary_words(mesh: &Mesh, sums: &[crate::mesh::gradient::VertexSum]) -> Vec<f64> {
    let mut on_boundary = vec![false; mesh.points().len()];
    for f in &mesh.adjacency().boundary {
        let t = mesh.tets()[f.tet() as usize];
        for k in crate::mesh::topology::FACE_VERTS[f.face()] {
            on_boundary[t[k] as usize] = true;
        }
    }
    let mut out = Vec::new();
    for (i, b) in on_boundary.iter().enumerate() {
        if let (true, Some(x)) = (*b, sums.get(i)) {
            let p = mesh.points()[i];
            out.extend_from_slice(&[
                p.x,
                p.y,
                p.z,
                x.weighted.x,
                x.weighted.y,
                x.weighted.z,
                x.weight,
            ]);
        }
    }
    out
}

/// The other ranks' sums at this rank's boundary vertices (matched by their coordinates,
/// bit for bit: the pieces of a decomposition share their interface vertices).
fn matching_sums(mesh: &Mesh, got: &[Vec<f64>], me: usize) -> Vec<crate::mesh::gradient::AddedSum> {
    use std::collections::HashMap;
    let mut index: HashMap<[u64; 3], u32> = HashMap::new();
    for f in &mesh.adjacency().boundary {
        let t = mesh.tets()[f.tet() as usize];
        for k in crate::mesh::topology::FACE_VERTS[f.face()] {
            let p = mesh.points()[t[k] as usize];
            index.insert([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()], t[k]);
        }
    }
    let mut out = Vec::new();
    for (rank, words) in got.iter().enumerate() {
        if rank == me {
            continue;
        }
        for r in words.chunks_exact(SUM_WORDS) {
            if let Some(&v) = index.get(&[r[0].to_bits(), r[1].to_bits(), r[2].to_bits()]) {
                out.push(crate::mesh::gradient::AddedSum {
                    vertex: v,
                    sum: crate::mesh::gradient::VertexSum {
                        weighted: glam::DVec3::new(r[3], r[4], r[5]),
                        weight: r[6],
                    },
                });
            }
        }
    }
    out
}

/// Rows `[start, end)` of band `q` of `n` over `h` rows (as even as integers allow).
pub fn band(h: u32, n: usize, q: usize) -> std::ops::Range<usize> {
    let h = h as usize;
    (q * h / n)..((q + 1) * h / n)
}

/// Pixels `px` of `img` as words: the count of each pixel's fragments, then the fragments.
fn pack(img: &FragmentImage, px: std::ops::Range<usize>) -> Vec<f64> {
    let (a, b) = (img.offsets[px.start], img.offsets[px.end]);
    let mut out = Vec::with_capacity(px.len() + (b - a) * WIRE_WORDS);
    for i in px.clone() {
        out.push((img.offsets[i + 1] - img.offsets[i]) as f64);
    }
    for f in &img.fragments[a..b] {
        f.to_words(&mut out);
    }
    out
}

/// Every rank's words for this band (see [`pack`]) as each pixel's fragment list.
fn unpack(got: &[Vec<f64>], px: usize) -> Result<Vec<Vec<Tagged>>> {
    let mut lists: Vec<Vec<Tagged>> = vec![Vec::new(); px];
    for (from, words) in got.iter().enumerate() {
        let bad = || Error::Rank {
            rank: from,
            message: "sent a malformed fragment list".into(),
        };
        if words.len() < px {
            return Err(bad());
        }
        let (counts, rest) = words.split_at(px);
        let mut chunks = rest.chunks_exact(WIRE_WORDS);
        if !chunks.remainder().is_empty() {
            return Err(bad());
        }
        for (list, &c) in lists.iter_mut().zip(counts) {
            if !(c >= 0.0 && c.fract() == 0.0) {
                return Err(bad());
            }
            for _ in 0..c as usize {
                let w: &[f64; WIRE_WORDS] = chunks
                    .next()
                    .and_then(|c| c.try_into().ok())
                    .ok_or_else(bad)?;
                list.push(Tagged {
                    fragment: Fragment::from_words(w).ok_or_else(bad)?,
                    rank: from,
                });
            }
        }
    }
    Ok(lists)
}

/// `r` on every rank when no rank failed; [`Error::Cancelled`] on every rank when any rank
/// was cancelled (whatever else failed); else an error on every rank: a rank that failed
/// keeps its own error unchanged (a scene every rank refuses says why on every rank); a
/// rank that did not gets [`Error::Rank`] naming the first failing rank, with its message
/// on rank 0 (the one that reports). Collective: every rank calls it at the same point.
pub fn agree<C: Communicator + ?Sized, T>(comm: &C, r: Result<T>) -> Result<T> {
    let cancelled = matches!(r, Err(Error::Cancelled));
    let flags = comm.max(&[
        if r.is_err() { 1.0 } else { 0.0 },
        if cancelled { 1.0 } else { 0.0 },
    ])?;
    if flags[1] > 0.0 {
        return Err(Error::Cancelled);
    }
    if flags[0] <= 0.0 {
        return r;
    }
    let msg = match &r {
        Err(e) => e.to_string(),
        Ok(_) => String::new(),
    };
    let words: Vec<f64> = crate::base::text::one_line(&msg)
        .bytes()
        .take(4000)
        .map(|b| b as f64)
        .collect();
    let all = comm.gather(words)?;
    let first_failed = comm.max(&[if r.is_err() {
        -(comm.rank() as f64)
    } else {
        f64::NEG_INFINITY
    }])?[0];
    let rank = (-first_failed) as usize;
    match r {
        Err(e) => Err(e),
        Ok(_) => {
            let message = all
                .get(rank)
                .map(|w| {
                    String::from_utf8_lossy(&w.iter().map(|&b| b as u8).collect::<Vec<u8>>())
                        .into_owned()
                })
                .unwrap_or_else(|| "failed".into());
            Err(Error::Rank { rank, message })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicBool;
    use std::sync::Mutex;

    /// A jittered grid of about 700 tets and its scene (a small image).
    fn grid_and_scene() -> (Mesh, Scene) {
        let spec = crate::mesh::generate::GridSpec::with_tets(700);
        let raw = crate::mesh::generate::jittered_grid(&spec).unwrap_or_else(|e| panic!("{e}"));
        let mesh = Mesh::from_raw(raw).unwrap_or_else(|e| panic!("{e}"));
        let scene = Scene::from_json_str(
            r#"{"image": {"width": 24, "height": 17},
                "camera": {"projection": "perspective", "eye": [3.6, -3.0, 2.4],
                           "target": [0, 0, 0], "up": [0, 0, 1], "fov_y_deg": 40},
                "field": "f",
                "transfer_function": {"points": [[0, 0, 0, 1, 0], [1, 1, 0, 0, 0.8]]}}"#,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        (mesh, scene)
    }

    /// The grid in `parts` slabs for `ranks` ranks (ranks past `parts` hold no cells).
    fn pieces(mesh: &Mesh, parts: u32, ranks: usize) -> Vec<Option<Mesh>> {
        let owners = partition::slab_owners(mesh, 0, 2 * parts + 1, parts);
        let mut p =
            partition::split_by_owner(mesh, &owners, parts).unwrap_or_else(|e| panic!("{e}"));
        p.resize_with(ranks, || None);
        p
    }

    #[test]
    fn every_counter_is_summed_over_ranks() {
        let mine = |rank: usize| {
            let w: Vec<f64> = (0..STATS_WORDS)
                .map(|k| (1 + k + 100 * rank) as f64)
                .collect();
            stats_from_words(&w)
        };
        // Every field has its own word, both ways.
        let s = mine(0);
        assert_eq!(stats_from_words(&stats_to_words(&s)), s);
        let words = stats_to_words(&s);
        for (k, w) in words.iter().enumerate() {
            assert_eq!(*w, (1 + k) as f64);
        }
        let sums = LocalRanks::run(3, |c| {
            c.sum(&stats_to_words(&mine(c.rank())))
                .map(|w| stats_from_words(&w))
        });
        let mut want = TraceStats::default();
        for r in 0..3 {
            want.merge(&mine(r));
        }
        for got in sums {
            assert_eq!(got.ok(), Some(want));
        }
    }

    #[test]
    fn a_cancel_before_the_render_cancels_every_rank() {
        let (mesh, scene) = grid_and_scene();
        // Two ranks with cells and one without; the flag set on every rank, then on one.
        let p = pieces(&mesh, 2, 3);
        for set_on in [None, Some(0), Some(1), Some(2)] {
            let outs = LocalRanks::run(3, |c| {
                let cancel = AtomicBool::new(set_on.is_none_or(|r| r == c.rank()));
                let opts = RenderOptions {
                    cancel: Some(&cancel),
                    ..Default::default()
                };
                render_distributed(c, p[c.rank()].as_ref(), &scene, &opts).map(|_| ())
            });
            for (rank, o) in outs.iter().enumerate() {
                assert!(
                    matches!(o, Err(Error::Cancelled)),
                    "cancel on {set_on:?}: rank {rank} returned {o:?}"
                );
            }
        }
    }

    #[test]
    fn a_cancel_while_tracing_cancels_every_rank() {
        let (mesh, scene) = grid_and_scene();
        let p = pieces(&mesh, 2, 2);
        for depth in [false, true] {
            let outs = LocalRanks::run(2, |c| {
                let cancel = AtomicBool::new(false);
                // Rank 1 cancels after its first row.
                let on_row = |_: u64, _: u64| {
                    if c.rank() == 1 {
                        cancel.store(true, Ordering::Relaxed);
                    }
                };
                let opts = RenderOptions {
                    cancel: Some(&cancel),
                    progress: Some(&on_row),
                    depth,
                    ..Default::default()
                };
                render_distributed(c, p[c.rank()].as_ref(), &scene, &opts).map(|_| ())
            });
            for (rank, o) in outs.iter().enumerate() {
                assert!(
                    matches!(o, Err(Error::Cancelled)),
                    "rank {rank} returned {o:?}"
                );
            }
        }
    }

    #[test]
    fn ranks_that_disagree_on_the_depth_all_fail() {
        let (mesh, scene) = grid_and_scene();
        let p = pieces(&mesh, 2, 2);
        let outs = LocalRanks::run(2, |c| {
            let opts = RenderOptions {
                depth: c.rank() == 0,
                ..Default::default()
            };
            render_distributed(c, p[c.rank()].as_ref(), &scene, &opts).map(|_| ())
        });
        for (rank, o) in outs.iter().enumerate() {
            assert!(
                matches!(o, Err(Error::Unsupported(m)) if m.contains("depth")),
                "rank {rank} returned {o:?}"
            );
        }
    }

    #[test]
    fn progress_reaches_the_rows_on_every_rank_and_refined_gets_the_image() {
        let (mesh, scene) = grid_and_scene();
        let h = scene.height() as u64;
        let p = pieces(&mesh, 2, 3);
        let outs = LocalRanks::run(3, |c| {
            let calls = Mutex::new(Vec::new());
            let on_row =
                |d: u64, t: u64| calls.lock().unwrap_or_else(|e| e.into_inner()).push((d, t));
            let refined = Mutex::new(Vec::new());
            let on_refined = |r: &crate::render::Refinement| {
                refined.lock().unwrap_or_else(|e| e.into_inner()).push((
                    r.round,
                    r.last,
                    r.rays,
                    r.image.pixels.clone(),
                ));
            };
            let opts = RenderOptions {
                progress: Some(&on_row),
                refined: Some(&on_refined),
                ..Default::default()
            };
            let out = render_distributed(c, p[c.rank()].as_ref(), &scene, &opts);
            (
                out,
                calls.into_inner().unwrap_or_default(),
                refined.into_inner().unwrap_or_default(),
            )
        });
        for (rank, (out, mut calls, refined)) in outs.into_iter().enumerate() {
            let out = out.unwrap_or_else(|e| panic!("rank {rank}: {e}"));
            assert!(calls.iter().all(|&(_, t)| t == h), "rank {rank}: {calls:?}");
            calls.sort_unstable();
            let done: Vec<u64> = calls.iter().map(|c| c.0).collect();
            if rank < 2 {
                // One call per row, the counts 1 … h.
                assert_eq!(done, (1..=h).collect::<Vec<u64>>(), "rank {rank}");
            } else {
                // No cells: done at once.
                assert_eq!(done, vec![h], "rank {rank}");
            }
            match out.output {
                Some(o) => {
                    assert_eq!(rank, 0);
                    assert_eq!(refined.len(), 1, "once, with the finished image");
                    let (round, last, rays, pixels) = &refined[0];
                    assert_eq!((*round, *last, *rays), (0, true, o.stats.rays));
                    assert_eq!(pixels, &o.image.pixels);
                    let n = scene.width() as u64 * h;
                    assert_eq!(o.stats.pixels, n);
                    // Each of the two ranks with cells traces every pixel's ray once.
                    assert_eq!(o.stats.rays, 2 * n);
                    assert!(o.stats.crossings > 0 && o.stats.rays_hit > 0);
                }
                None => assert!(refined.is_empty(), "rank {rank}"),
            }
        }
    }

    #[test]
    fn a_rank_counts_each_pixel_ray_once() {
        let (mesh, scene) = grid_and_scene();
        let f = render_fragments(&mesh, &scene, &FragmentOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let n = scene.width() as u64 * scene.height() as u64;
        assert_eq!((f.stats.rays, f.stats.pixels), (n, n));
        let single = crate::render::render(&mesh, &scene, &RenderOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(f.stats.rays_hit, single.stats.rays_hit);
    }

    #[test]
    fn bands_cover_every_row_once() {
        for h in [1u32, 7, 64, 1000] {
            for n in 1..=9usize {
                let mut next = 0;
                for q in 0..n {
                    let b = band(h, n, q);
                    assert_eq!(b.start, next, "h {h}, n {n}, band {q}");
                    next = b.end;
                }
                assert_eq!(next, h as usize);
            }
        }
    }

    #[test]
    fn malformed_fragment_lists_are_errors() {
        let one = Fragment {
            t_in: 1.0,
            t_out: 2.0,
            payload: Payload::OpticalDepth { depth: 0.5 },
        };
        let mut good = vec![1.0, 0.0];
        one.to_words(&mut good);
        assert_eq!(unpack(&[good.clone()], 2).map(|l| l[0].len()).ok(), Some(1));
        let mut bad_kind = good.clone();
        bad_kind[4] = 9.0;
        for words in [
            vec![],                          // no counts
            vec![-1.0, 0.0],                 // a negative count
            vec![f64::NAN, 0.0],             // not a number
            vec![1e300, 0.0],                // more fragments than sent
            vec![0.5, 0.0],                  // not an integer
            good[..good.len() - 1].to_vec(), // a cut fragment
            bad_kind,                        // an unknown kind
        ] {
            let r = unpack(std::slice::from_ref(&words), 2);
            assert!(
                matches!(r, Err(Error::Rank { rank: 0, .. })),
                "{words:?} was accepted"
            );
        }
    }
}
