//! Spatio-temporal contours: how much the volume seen through each pixel changes between two
//! steps of a series, and contour lines of that change drawn over a frame.
//!
//! After S. Frey, "Spatio-Temporal Contours from Deep Volume Raycasting", EuroVis 2018: each
//! ray's *sample set* is the distribution of the field values it meets, weighted by their
//! contribution to the pixel, and the change between two steps is the 1-D Wasserstein
//! (earth mover's) distance between the two distributions.
//!
//! - **Weights.** Along a ray the contribution density of the point at distance `t` is
//!   `κ(t)·T(t)`, `T(t) = exp(−∫₀ᵗ κ)` (the emission–absorption weight of DVR), normalised to
//!   total mass 1 by the ray's opacity `1 − T(∞)`. On each linear piece between
//!   transfer-function knots the mass between the piece start and `x ∈ [0, 1]` is exactly
//!   `T_start·(1 − e^{−E(x)})`, `E(x) = a x + b x²` (the optical depth of
//!   [`crate::integrate::dvr`]), so the mass is inverted in closed form.
//! - **Atoms.** A ray's distribution is represented by `n` equal-mass atoms: the `k`-th is the
//!   value at the point where the accumulated mass reaches `(k + ½)/n` of the total (the
//!   midpoint rule in the mass coordinate), the atoms then sorted by value.
//! - **Distance.** Between two rays' atom sets `A`, `B` (sorted), `W₁ = (1/n) Σ |A_k − B_k|`,
//!   the Wasserstein distance of the two equal-weight empirical distributions; it converges
//!   to the distance of the exact distributions as `n` grows, with error at most the
//!   values' range divided by `n`.
//!
//! Two properties hold exactly (to rounding), whatever `n`: a field that does not change
//! gives distance 0; with an extinction that does not depend on the value, a field shifted
//! by `δ` everywhere gives distance `|δ|` on every pixel the volume covers (the atoms sit at
//! the same ray distances in both steps). Where the volume covers a pixel in neither step
//! the distance is NaN; where it covers it in one step only, `+∞`.
//!
//! Segments with a NaN scalar (drawn with the transfer function's NaN colour) absorb but
//! carry no value: their mass is left out of the distribution. Clipping is honoured; opaque
//! surfaces, the depth input and the outline are not (the sample set is the volume's).

use rayon::prelude::*;

use crate::base::budget;
use crate::base::image::Image;
use crate::integrate::dvr::{expm1_neg, for_each_piece};
use crate::integrate::{Flow, Segment, SegmentSink};
use crate::mesh::Mesh;
use crate::scene::Scene;
use crate::traverse::TraceStats;
use crate::{Error, Result};

pub use crate::scene::{
    ContourStyle, DEFAULT_ST_SAMPLES as DEFAULT_SAMPLES, MAX_ST_SAMPLES as MAX_SAMPLES,
};

/// Every ray's value distribution of one step, as sorted equal-mass atoms.
#[derive(Debug, Clone, PartialEq)]
pub struct ValueDistributions {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Atoms per ray.
    pub samples: u32,
    /// `samples` sorted values per pixel, row-major (row 0 at the top); a pixel the volume
    /// does not cover has NaN atoms.
    pub atoms: Vec<f32>,
    /// Traversal counters over all rays.
    pub stats: TraceStats,
}

impl ValueDistributions {
    /// The atoms of pixel (`row`, `col`); NaN when the volume does not cover it.
    pub fn pixel(&self, row: u32, col: u32) -> &[f32] {
        let n = self.samples as usize;
        let i = (row as usize * self.width as usize + col as usize) * n;
        &self.atoms[i..i + n]
    }
}

/// One linear piece of a ray's contribution: the transmittance in front of it, its optical
/// depth `E(x) = a x + b x²` over `x ∈ [0, 1]`, and the scalar at its two ends.
#[derive(Debug, Clone, Copy)]
struct MassPiece {
    /// Transmittance in front of the piece.
    t_front: f64,
    /// Mass of the piece: `t_front·(1 − e^{−(a + b)})`.
    mass: f64,
    a: f64,
    b: f64,
    s0: f64,
    s1: f64,
}

/// A sink collecting a ray's mass pieces within the kept range `[t_min, ∞)` (the far end is
/// the ray's own limit).
struct Collector<'a> {
    tf: &'a crate::base::transfer::TransferFunction,
    t_min: f64,
    transmittance: f64,
    pieces: Vec<MassPiece>,
}

impl SegmentSink for Collector<'_> {
    fn segment(&mut self, seg: &Segment) -> Flow {
        if seg.t1 <= self.t_min {
            return Flow::Continue;
        }
        let seg = if seg.t0 < self.t_min {
            Segment {
                t0: self.t_min,
                s0: seg.scalar_at(self.t_min),
                ..*seg
            }
        } else {
            *seg
        };
        // The scalar along the segment, linear in t (the pieces' ends).
        let slope = if seg.t1 > seg.t0 {
            (seg.s1 - seg.s0) / (seg.t1 - seg.t0)
        } else {
            0.0
        };
        let (t0, s0) = (seg.t0, seg.s0);
        for_each_piece(self.tf, &seg, |p| {
            let a = p.ka * p.h;
            let b = 0.5 * (p.kb - p.ka) * p.h;
            let opacity = -expm1_neg(a + b);
            let t_front = self.transmittance;
            self.transmittance *= 1.0 - opacity;
            let sa = s0 + slope * (p.t - t0);
            let sb = s0 + slope * (p.t + p.h - t0);
            if opacity > 0.0 && sa.is_finite() && sb.is_finite() {
                self.pieces.push(MassPiece {
                    t_front,
                    mass: t_front * opacity,
                    a,
                    b,
                    s0: sa,
                    s1: sb,
                });
            }
            true
        });
        // A ray whose transmittance is below 1e-300 gains nothing more.
        if self.transmittance < 1e-300 {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// The `n` sorted equal-mass atoms of a ray's pieces into `out` (NaN when the mass is 0).
fn atoms_of(pieces: &[MassPiece], out: &mut [f32]) {
    let total: f64 = pieces.iter().map(|p| p.mass).sum();
    if total.is_nan() || total <= 0.0 {
        out.iter_mut().for_each(|a| *a = f32::NAN);
        return;
    }
    let n = out.len();
    let mut i = 0usize;
    let mut before = 0.0f64; // mass of pieces[..i]
    for (k, slot) in out.iter_mut().enumerate() {
        let target = (k as f64 + 0.5) / n as f64 * total;
        while i + 1 < pieces.len() && before + pieces[i].mass <= target {
            before += pieces[i].mass;
            i += 1;
        }
        let p = &pieces[i];
        // Fraction of the front transmittance used inside the piece: 1 − e^{−E(x)} = r.
        let r = ((target - before) / p.t_front).clamp(0.0, 1.0);
        let e = -(-r).ln_1p();
        let x = if e.is_finite() {
            solve_depth(p.a, p.b, e)
        } else {
            1.0
        };
        *slot = (p.s0 + (p.s1 - p.s0) * x) as f32;
    }
    out.sort_unstable_by(f32::total_cmp);
}

/// The `x ∈ [0, 1]` where `a x + b x² = e` (`a ≥ 0`, `a + 2b ≥ 0`: the optical depth is
/// non-decreasing), in the form without cancellation.
fn solve_depth(a: f64, b: f64, e: f64) -> f64 {
    let d = a * a + 4.0 * b * e;
    let den = a + d.max(0.0).sqrt();
    let x = if den > 0.0 { 2.0 * e / den } else { 1.0 };
    x.clamp(0.0, 1.0)
}

/// The value distributions of every pixel centre's ray of `scene` on `mesh`, with `samples`
/// atoms per ray (1 to [`MAX_SAMPLES`]). The scene's transfer function gives the weights
/// (fitted to the field's range when the scene asks for it); its camera, field and clipping
/// are used, its mode is not (the weights are DVR's). Rays run in parallel (rayon).
pub fn value_distributions(mesh: &Mesh, scene: &Scene, samples: u32) -> Result<ValueDistributions> {
    scene.check()?;
    if samples == 0 || samples > MAX_SAMPLES {
        return Err(Error::scene(
            "st_contours.samples",
            format!("must be 1 to {MAX_SAMPLES}, not {samples}"),
        ));
    }
    let (w, h) = (scene.width(), scene.height());
    budget::check_items(
        || format!("spatio-temporal distributions of {w}x{h} pixels x {samples} atoms"),
        w as u128 * h as u128 * samples as u128,
        4,
    )?;
    let range = mesh
        .field(&scene.field)
        .ok()
        .and_then(|f| f.range(scene.component));
    let scene = scene.fitted(range)?;
    let scalars = super::scene_scalars(mesh, &scene)?;
    let tracer = super::frame_tracer(mesh, scalars.scalars(), &scene.camera)?;
    let n = samples as usize;
    let mut atoms = vec![0.0f32; w as usize * h as usize * n];
    let stats = atoms
        .par_chunks_mut(w as usize * n)
        .enumerate()
        .map(|(row, line)| {
            // The row's kept rays, traced together (the tet walker's SIMD lanes).
            let mut scratch = Default::default();
            let mut stats = TraceStats::default();
            let mut rays = Vec::with_capacity(w as usize);
            let mut sinks = Vec::with_capacity(w as usize);
            let mut cols = Vec::with_capacity(w as usize);
            for col in 0..w {
                let mut ray = scene.camera.ray_at(row as u32, col, 0.5, 0.5);
                let mut t_min = 0.0;
                if !scene.clipping.is_empty() {
                    match scene.clipping.kept(&ray) {
                        None => continue,
                        Some(k) => {
                            ray.t_max = k.t1;
                            t_min = k.t0;
                        }
                    }
                }
                rays.push(ray);
                cols.push(col as usize);
                sinks.push(Collector {
                    tf: &scene.transfer_function,
                    t_min,
                    transmittance: 1.0,
                    pieces: Vec::new(),
                });
            }
            tracer.trace_batch(&rays, &mut sinks, &mut scratch, &mut stats);
            line.iter_mut().for_each(|a| *a = f32::NAN);
            for (sink, &col) in sinks.iter().zip(&cols) {
                atoms_of(&sink.pieces, &mut line[col * n..(col + 1) * n]);
            }
            stats
        })
        .reduce(TraceStats::default, |mut a, b| {
            a.merge(&b);
            a
        });
    Ok(ValueDistributions {
        width: w,
        height: h,
        samples,
        atoms,
        stats,
    })
}

/// The Wasserstein distance of every pixel's two distributions (H×W, row 0 at the top; see
/// the module docs): NaN where neither covers the pixel, `+∞` where one does. The two must
/// be of the same size and atom count.
pub fn st_distance(a: &ValueDistributions, b: &ValueDistributions) -> Result<Vec<f32>> {
    if (a.width, a.height, a.samples) != (b.width, b.height, b.samples) {
        return Err(Error::Unsupported(format!(
            "spatio-temporal distance of {}x{} pixels x {} atoms and {}x{} x {}: the steps must be rendered at one size",
            a.width, a.height, a.samples, b.width, b.height, b.samples
        )));
    }
    let n = a.samples as usize;
    Ok(a.atoms
        .chunks(n)
        .zip(b.atoms.chunks(n))
        .map(|(x, y)| match (x[0].is_nan(), y[0].is_nan()) {
            (true, true) => f32::NAN,
            (true, false) | (false, true) => f32::INFINITY,
            (false, false) => {
                let s: f64 = x
                    .iter()
                    .zip(y)
                    .map(|(&p, &q)| (p as f64 - q as f64).abs())
                    .sum();
                (s / n as f64) as f32
            }
        })
        .collect())
}

/// Draw the contour lines of `distance` (H×W, as [`st_distance`] gives) at `style.levels`
/// over `image` (premultiplied RGBA, the same size): marching squares between pixel centres,
/// each crossing placed by linear interpolation; a square with a non-finite corner has no
/// line. Lines are anti-aliased (coverage falls off over one pixel at the line's edge) and
/// composited over the image.
pub fn draw_contours(image: &mut Image, distance: &[f32], style: &ContourStyle) -> Result<()> {
    let (w, h) = (image.width as usize, image.height as usize);
    if distance.len() != w * h {
        return Err(Error::Unsupported(format!(
            "contours of a distance image of {} values on a {w}x{h} image",
            distance.len()
        )));
    }
    let mut cover = vec![0.0f32; w * h];
    let half = 0.5 * style.width.max(0.0);
    let mut stroke = |p: [f64; 2], q: [f64; 2]| line_cover(&mut cover, w, h, p, q, half);
    for &level in &style.levels {
        for r in 0..h.saturating_sub(1) {
            for c in 0..w.saturating_sub(1) {
                let v = [
                    distance[r * w + c] as f64,
                    distance[r * w + c + 1] as f64,
                    distance[(r + 1) * w + c + 1] as f64,
                    distance[(r + 1) * w + c] as f64,
                ];
                if v.iter().any(|x| !x.is_finite()) {
                    continue;
                }
                // Corners in pixel-centre coordinates (x right, y down), counter-clockwise
                // from the top left; an edge is crossed where one end is below the level and
                // the other is not.
                let at = [
                    [c as f64 + 0.5, r as f64 + 0.5],
                    [c as f64 + 1.5, r as f64 + 0.5],
                    [c as f64 + 1.5, r as f64 + 1.5],
                    [c as f64 + 0.5, r as f64 + 1.5],
                ];
                let mut cross = [[0.0f64; 2]; 4];
                let mut m = 0;
                for e in 0..4 {
                    let (i, j) = (e, (e + 1) % 4);
                    if (v[i] < level) != (v[j] < level) {
                        let f = (level - v[i]) / (v[j] - v[i]);
                        cross[m] = [
                            at[i][0] + f * (at[j][0] - at[i][0]),
                            at[i][1] + f * (at[j][1] - at[i][1]),
                        ];
                        m += 1;
                    }
                }
                match m {
                    2 => stroke(cross[0], cross[1]),
                    4 => {
                        // A saddle: pair the crossings by the centre's side.
                        let centre = 0.25 * (v[0] + v[1] + v[2] + v[3]);
                        if (centre < level) == (v[0] < level) {
                            stroke(cross[0], cross[3]);
                            stroke(cross[1], cross[2]);
                        } else {
                            stroke(cross[0], cross[1]);
                            stroke(cross[2], cross[3]);
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    let col = style.color.map(|c| c as f32);
    for (px, &k) in image.pixels.iter_mut().zip(&cover) {
        if k > 0.0 {
            for ch in 0..3 {
                px[ch] = col[ch] * k + px[ch] * (1.0 - k);
            }
            px[3] = k + px[3] * (1.0 - k);
        }
    }
    Ok(())
}

/// Raise `cover` (per pixel, the largest coverage so far) by the segment `p`–`q` of half
/// width `half` pixels (coordinates in pixels, pixel centres at +0.5).
fn line_cover(cover: &mut [f32], w: usize, h: usize, p: [f64; 2], q: [f64; 2], half: f64) {
    let reach = half + 1.0;
    let x0 = (p[0].min(q[0]) - reach).floor().max(0.0) as usize;
    let x1 = ((p[0].max(q[0]) + reach).ceil() as usize).min(w);
    let y0 = (p[1].min(q[1]) - reach).floor().max(0.0) as usize;
    let y1 = ((p[1].max(q[1]) + reach).ceil() as usize).min(h);
    let d = [q[0] - p[0], q[1] - p[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    for y in y0..y1 {
        for x in x0..x1 {
            let c = [x as f64 + 0.5, y as f64 + 0.5];
            let u = if len2 > 0.0 {
                (((c[0] - p[0]) * d[0] + (c[1] - p[1]) * d[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let e = [c[0] - p[0] - u * d[0], c[1] - p[1] - u * d[1]];
            let dist = (e[0] * e[0] + e[1] * e[1]).sqrt();
            let k = (half + 0.5 - dist).clamp(0.0, 1.0) as f32;
            let slot = &mut cover[y * w + x];
            if k > *slot {
                *slot = k;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn piece(t_front: f64, a: f64, b: f64, s0: f64, s1: f64) -> MassPiece {
        MassPiece {
            t_front,
            mass: t_front * -(-(a + b)).exp_m1(),
            a,
            b,
            s0,
            s1,
        }
    }

    #[test]
    fn depth_solution_inverts_the_optical_depth() {
        for &(a, b) in &[(1.0, 0.0), (0.3, 0.7), (2.0, -0.9), (0.0, 1.5), (1e-9, 0.0)] {
            for k in 0..=10 {
                let x = k as f64 / 10.0;
                let e = a * x + b * x * x;
                let got = solve_depth(a, b, e);
                assert!(
                    (got - x).abs() < 1e-9 || e == 0.0,
                    "a {a} b {b} x {x} got {got}"
                );
            }
        }
    }

    #[test]
    fn atoms_of_one_constant_piece_are_its_quantiles() {
        // Constant extinction over a linear ramp 0 → 1: the mass to x is 1 − e^{−τx}, so
        // the value at mass fraction u of the total is x(u) = −ln(1 − u(1 − e^{−τ}))/τ.
        let tau = 2.0f64;
        let p = piece(1.0, tau, 0.0, 0.0, 1.0);
        let mut out = [0.0f32; 16];
        atoms_of(&[p], &mut out);
        for (k, &v) in out.iter().enumerate() {
            let u = (k as f64 + 0.5) / 16.0;
            let x = -(1.0 - u * (1.0 - (-tau).exp())).ln() / tau;
            assert!((v as f64 - x).abs() < 1e-6, "atom {k}: {v} vs {x}");
        }
    }

    #[test]
    fn distance_of_shifted_atoms_is_the_shift() {
        let p = [
            piece(1.0, 0.5, 0.2, 0.0, 2.0),
            piece(0.5, 0.1, 0.0, 2.0, -1.0),
        ];
        let q = p.map(|x| MassPiece {
            s0: x.s0 + 0.25,
            s1: x.s1 + 0.25,
            ..x
        });
        let mut a = ValueDistributions {
            width: 1,
            height: 1,
            samples: 32,
            atoms: vec![0.0; 32],
            stats: TraceStats::default(),
        };
        let mut b = a.clone();
        atoms_of(&p, &mut a.atoms);
        atoms_of(&q, &mut b.atoms);
        let d = st_distance(&a, &b).unwrap();
        assert!((d[0] - 0.25).abs() < 1e-6, "{}", d[0]);
        assert_eq!(st_distance(&a, &a).unwrap()[0], 0.0);
    }

    #[test]
    fn a_line_is_drawn_where_the_level_is_crossed() {
        // distance = column index: the level 2.5 lies midway between columns 2 and 3, i.e.
        // at x = 3.0 in pixel coordinates.
        let (w, h) = (8u32, 6u32);
        let dist: Vec<f32> = (0..h * w).map(|i| (i % w) as f32).collect();
        let mut img = Image::new(w, h);
        let style = ContourStyle {
            levels: vec![2.5],
            color: [1.0, 0.0, 0.0],
            width: 1.0,
        };
        draw_contours(&mut img, &dist, &style).unwrap();
        for r in 1..h - 1 {
            let row: Vec<f32> = (0..w).map(|c| img.get(r, c)[3]).collect();
            // Pixel centres 2.5 and 3.5 are half a pixel from the line: coverage 0.5 each.
            assert!(
                (row[2] - 0.5).abs() < 1e-6 && (row[3] - 0.5).abs() < 1e-6,
                "row {r}: {row:?}"
            );
            assert_eq!(row[1], 0.0);
            assert_eq!(row[4], 0.0);
        }
    }
}
