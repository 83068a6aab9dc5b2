//! The figure overlay: the colour legend (scalar bar), the axes triad and the title, drawn
//! on a finished image ([`apply`]) from the scene's [`Figure`] settings.
//!
//! Everything is composited *over* the image in its own premultiplied RGBA, before the
//! background: a drawn pixel of straight colour `c` and coverage `k` gives
//! `P' = k·(c, 1) + (1 − k)·P`. Colours are written as the volume's are (values in [0, 1]
//! stored as they are, no transfer curve applied), so a bar pixel of the transfer
//! function's colour `rgb` is stored as `round(255·rgb)` in an 8-bit PNG.
//!
//! **Sizes** scale with the image: the text size is `em = clamp(min(W, H)/30, 7, 48)`
//! pixels. Nothing is drawn outside the image; a part that does not fit is left out
//! ([`notes`] says which): the legend below [`LEGEND_MIN_SIDE`] pixels, the axes below
//! [`AXES_MIN_SIDE`], the title below [`TITLE_MIN_SIDE`].
//!
//! **The legend** is a bar along the transfer function's scalar range (its first to last
//! control point), split lengthwise: one half the transfer function's colour (opaque), the
//! other that colour with the transfer function's opacity over a grey checkerboard, so that
//! opacity shows. Ticks stand at "nice" numbers (1, 2 or 5 × 10ᵏ apart; Heckbert, "Nice
//! numbers for graph labels", Graphics Gems, 1990), labelled in the legend's format; the
//! title is the legend's, or the field's name and component. Text and frame are white over
//! a dark background and black over a light one ([`contrast_color`]).
//!
//! **The axes triad** shows the world X (red), Y (green) and Z (blue) directions as the
//! camera sees them, in the bottom-left corner (bottom-right when the legend is at the left
//! or the bottom), labelled; arms pointing away from the viewer are drawn first.
//!
//! Text is rasterised by `ab_glyph` with DejaVu Sans (a subset committed in `fonts/`,
//! Bitstream Vera licence).

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use glam::{DVec2, DVec3};

use crate::base::image::Image;
use crate::base::transfer::{ColorScale, TransferFunction};
use crate::scene::figure::{contrast_color, Figure, LegendPosition};
use crate::scene::Scene;

/// The committed font (DejaVu Sans, subset; `fonts/LICENSE-DejaVu.txt`).
static FONT_BYTES: &[u8] = include_bytes!("fonts/DejaVuSans-subset.ttf");

/// Smallest image side (pixels) with a legend.
pub const LEGEND_MIN_SIDE: u32 = 96;
/// Smallest image side (pixels) with an axes triad.
pub const AXES_MIN_SIDE: u32 = 48;
/// Smallest image side (pixels) with a title.
pub const TITLE_MIN_SIDE: u32 = 32;
/// Default number of legend ticks asked for.
pub const DEFAULT_TICKS: u32 = 5;

/// The text size of an image, pixels: `clamp(min(W, H)/30, 7, 48)`.
pub fn em(width: u32, height: u32) -> f64 {
    (width.min(height) as f64 / 30.0).clamp(7.0, 48.0)
}

/// A rectangle of pixels, `x0 ≤ x < x1`, `y0 ≤ y < y1` (column, row; row 0 at the top).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelRect {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// One past the last column.
    pub x1: u32,
    /// One past the last row.
    pub y1: u32,
}

impl PixelRect {
    fn contains(&self, x: u32, y: u32) -> bool {
        (self.x0..self.x1).contains(&x) && (self.y0..self.y1).contains(&y)
    }
}

/// One tick of the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// Its scalar value.
    pub value: f64,
    /// Where it is along the bar, in pixel coordinates: the row (vertical bar) or column
    /// (horizontal bar) coordinate, continuous (pixel `i` spans `[i, i + 1)`): the centre
    /// of the bar pixel nearest the value's place on the bar's scale, linear or log (that
    /// pixel shows the value's colour exactly, see [`LegendLayout::scalar_at`]).
    pub at: f64,
    /// Its label.
    pub label: String,
}

/// Where the legend's parts are in the image.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendLayout {
    /// The whole bar.
    pub bar: PixelRect,
    /// The half of the bar in the transfer function's colour (opaque).
    pub color_half: PixelRect,
    /// The half of the bar in the colour with its opacity over a checkerboard.
    pub opacity_half: PixelRect,
    /// Vertical bar (low values at the bottom) or horizontal (low values at the left).
    pub vertical: bool,
    /// The scalar range the bar spans, low to high.
    pub range: [f64; 2],
    /// The bar is on a log scale (the transfer function's [`ColorScale::Log`]): the
    /// position along it is linear in `log10` of the scalar, and the ticks are at decades
    /// (with 2 and 5 times a decade when the range spans less than two).
    pub log: bool,
    /// The ticks, low to high.
    pub ticks: Vec<Tick>,
    /// The title drawn over the bar.
    pub title: String,
    /// The text size, pixels.
    pub em: f64,
}

impl LegendLayout {
    /// The scalar shown at the centre of bar pixel (`col`, `row`) (`None` outside the bar):
    /// linear along the bar from the low end's edge to the high end's (in `log10` of the
    /// scalar when [`LegendLayout::log`]), except that each tick's pixel shows the tick's
    /// value exactly (piecewise linear, or piecewise geometric on a log scale, between the
    /// ticks' pixel centres; at most half a pixel from the map).
    pub fn scalar_at(&self, col: u32, row: u32) -> Option<f64> {
        if !self.bar.contains(col, row) {
            return None;
        }
        let [lo, hi] = self.range;
        // u: along the bar from its low end, pixels.
        let u = self.along(col as f64 + 0.5, row as f64 + 0.5);
        let len = self.length();
        let mut prev = [0.0, lo];
        let knots = self
            .ticks
            .iter()
            .map(|t| [self.along(t.at, t.at), t.value])
            .chain(std::iter::once([len, hi]));
        for k in knots {
            if u <= k[0] {
                let w = if k[0] > prev[0] {
                    (u - prev[0]) / (k[0] - prev[0])
                } else {
                    1.0
                };
                if self.log {
                    return Some(prev[1] * (k[1] / prev[1]).powf(w));
                }
                return Some(prev[1] + w * (k[1] - prev[1]));
            }
            if k[0] > prev[0] {
                prev = k;
            }
        }
        Some(hi)
    }

    /// The bar's length, pixels.
    fn length(&self) -> f64 {
        if self.vertical {
            (self.bar.y1 - self.bar.y0) as f64
        } else {
            (self.bar.x1 - self.bar.x0) as f64
        }
    }

    /// Distance from the bar's low end of the point at column coordinate `x`, row
    /// coordinate `y` (only the one along the bar counts).
    fn along(&self, x: f64, y: f64) -> f64 {
        if self.vertical {
            self.bar.y1 as f64 - y
        } else {
            x - self.bar.x0 as f64
        }
    }

    /// The straight RGB of a checkerboard cell at pixel (`col`, `row`) of the opacity half.
    pub fn checker_at(&self, col: u32, row: u32) -> [f64; 3] {
        let cell = checker_cell(&self.opacity_half, self.vertical);
        let (i, j) = (
            (col - self.opacity_half.x0.min(col)) / cell,
            (row - self.opacity_half.y0.min(row)) / cell,
        );
        if (i + j) % 2 == 0 {
            [CHECKER_LIGHT; 3]
        } else {
            [CHECKER_DARK; 3]
        }
    }
}

/// Grey levels of the checkerboard behind the bar's opacity half.
const CHECKER_LIGHT: f64 = 0.8;
const CHECKER_DARK: f64 = 0.5;

/// Two checker cells across the opacity half.
fn checker_cell(half: &PixelRect, vertical: bool) -> u32 {
    let across = if vertical {
        half.x1 - half.x0
    } else {
        half.y1 - half.y0
    };
    (across / 2).max(1)
}

/// The default legend title of a field: its name, with `[mag]` or `[i]` when it has
/// several components (`components`: `None` when unknown, then the index alone shows).
pub fn field_label(
    name: &str,
    component: crate::mesh::Component,
    components: Option<usize>,
) -> String {
    use crate::mesh::Component;
    let name = crate::base::text::short(name);
    match (component, components) {
        (_, Some(1)) => name,
        (Component::Magnitude, Some(_)) => format!("{name}[mag]"),
        (Component::Magnitude, None) => name,
        (Component::Index(i), _) => format!("{name}[{i}]"),
    }
}

/// What [`apply`] leaves out of the scene's figure at its image size, one line each.
pub fn notes(scene: &Scene) -> Vec<String> {
    let (w, h) = (scene.width(), scene.height());
    let side = w.min(h);
    let f = &scene.figure;
    let mut out = Vec::new();
    let mut skip = |on: bool, min: u32, what: &str| {
        if on && side < min {
            out.push(format!(
                "the {what} is left out: the image is {w}x{h}, it needs at least {min} pixels per side"
            ));
        }
    };
    skip(f.legend.is_some(), LEGEND_MIN_SIDE, "legend");
    skip(f.axes, AXES_MIN_SIDE, "axes triad");
    skip(f.title.is_some(), TITLE_MIN_SIDE, "title");
    out
}

/// The font, parsed.
fn font() -> Option<FontRef<'static>> {
    FontRef::try_from_slice(FONT_BYTES).ok()
}

/// Width in pixels of `text` at size `px`.
fn text_width(font: &FontRef, text: &str, px: f64) -> f64 {
    let sf = font.as_scaled(PxScale::from(px as f32));
    let mut w = 0.0f32;
    let mut prev = None;
    for c in text.chars() {
        let id = sf.glyph_id(c);
        if let Some(p) = prev {
            w += sf.kern(p, id);
        }
        w += sf.h_advance(id);
        prev = Some(id);
    }
    w as f64
}

/// The pixels one overlay draws into: bounds-checked, premultiplied "over".
struct Canvas<'a> {
    img: &'a mut Image,
}

impl Canvas<'_> {
    /// Composite straight colour `rgb` with coverage `k` over pixel (`x`, `y`); outside the
    /// image nothing happens.
    #[inline]
    fn over(&mut self, x: i64, y: i64, rgb: [f64; 3], k: f64) {
        let (w, h) = (self.img.width as i64, self.img.height as i64);
        if x < 0 || y < 0 || x >= w || y >= h || k.is_nan() || k <= 0.0 {
            return;
        }
        let k = k.min(1.0);
        let i = y as usize * w as usize + x as usize;
        if let Some(p) = self.img.pixels.get_mut(i) {
            for c in 0..3 {
                p[c] = (k * rgb[c] + (1.0 - k) * p[c] as f64) as f32;
            }
            p[3] = (k + (1.0 - k) * p[3] as f64) as f32;
        }
    }

    /// An opaque pixel of straight colour `rgb` (replacing what was there).
    #[inline]
    fn set(&mut self, x: u32, y: u32, rgb: [f64; 3]) {
        self.over(x as i64, y as i64, rgb, 1.0);
    }

    /// Text with its baseline starting at (`x`, `y`), size `px`, colour `rgb`.
    fn text(&mut self, font: &FontRef, text: &str, x: f64, y: f64, px: f64, rgb: [f64; 3]) {
        let scale = PxScale::from(px as f32);
        let sf = font.as_scaled(scale);
        let mut pen = x as f32;
        let mut prev = None;
        for c in text.chars() {
            let c = if c.is_control() { ' ' } else { c };
            let id = sf.glyph_id(c);
            if let Some(p) = prev {
                pen += sf.kern(p, id);
            }
            let g = id.with_scale_and_position(scale, ab_glyph::point(pen, y as f32));
            if let Some(og) = font.outline_glyph(g) {
                let b = og.px_bounds();
                let (bx, by) = (b.min.x as i64, b.min.y as i64);
                og.draw(|gx, gy, cov| {
                    self.over(bx + gx as i64, by + gy as i64, rgb, cov as f64);
                });
            }
            pen += sf.h_advance(id);
            prev = Some(id);
        }
    }

    /// An anti-aliased line from `a` to `b` (pixel coordinates, continuous), `width`
    /// pixels wide: coverage `clamp(width/2 + ½ − d, 0, 1)` at distance `d` of a pixel
    /// centre from the segment.
    fn line(&mut self, a: DVec2, b: DVec2, width: f64, rgb: [f64; 3]) {
        let r = 0.5 * width + 0.5;
        let (w, h) = (self.img.width as f64, self.img.height as f64);
        let x0 = (a.x.min(b.x) - r).floor().max(0.0) as i64;
        let x1 = (a.x.max(b.x) + r).ceil().min(w) as i64;
        let y0 = (a.y.min(b.y) - r).floor().max(0.0) as i64;
        let y1 = (a.y.max(b.y) + r).ceil().min(h) as i64;
        for y in y0..y1 {
            for x in x0..x1 {
                let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                let d = distance_to_segment(p, a, b);
                self.over(x, y, rgb, (r - d).clamp(0.0, 1.0));
            }
        }
    }

    /// A rectangle's 1-pixel border just outside `r`.
    fn frame(&mut self, r: &PixelRect, rgb: [f64; 3]) {
        let (x0, y0, x1, y1) = (r.x0 as i64 - 1, r.y0 as i64 - 1, r.x1 as i64, r.y1 as i64);
        for x in x0..=x1 {
            self.over(x, y0, rgb, 1.0);
            self.over(x, y1, rgb, 1.0);
        }
        for y in y0 + 1..y1 {
            self.over(x0, y, rgb, 1.0);
            self.over(x1, y, rgb, 1.0);
        }
    }
}

/// Distance from `p` to the segment `a`–`b` (a point when they coincide).
pub(crate) fn distance_to_segment(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let u = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * u - p).length()
}

/// "Nice" numbers (Heckbert 1990): the 1, 2, 5 or 10 × 10ᵏ nearest `x`.
fn nice(x: f64) -> f64 {
    let e = x.log10().floor();
    let p = 10f64.powf(e);
    let f = x / p;
    let n = if f < 1.5 {
        1.0
    } else if f < 3.0 {
        2.0
    } else if f < 7.0 {
        5.0
    } else {
        10.0
    };
    n * p
}

/// Tick values of a log scale over `[lo, hi]` (`0 < lo < hi`): the powers of ten inside it;
/// with fewer than two, also 2 and 5 times the powers of ten; with fewer than two still,
/// [`nice_ticks`]' values (at most 64 values, the lowest decades dropped beyond that).
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let tol = 1e-9;
    let inside = |v: f64| v >= lo * (1.0 - tol) && v <= hi * (1.0 + tol);
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let k0 = k0.max(k1 - 64);
    let decades: Vec<f64> = (k0..=k1)
        .map(|k| 10f64.powi(k))
        .filter(|&v| inside(v))
        .collect();
    if decades.len() >= 2 {
        return decades;
    }
    let more: Vec<f64> = (k0..=k1)
        .flat_map(|k| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(k)))
        .filter(|&v| inside(v))
        .collect();
    if more.len() >= 2 {
        return more;
    }
    nice_ticks(lo, hi, DEFAULT_TICKS).0
}

/// Tick values at nice numbers inside `[lo, hi]`, about `n` of them, and their spacing
/// (0 when `lo == hi`: one tick).
pub fn nice_ticks(lo: f64, hi: f64, n: u32) -> (Vec<f64>, f64) {
    if hi.is_nan() || lo.is_nan() || hi <= lo || !(hi - lo).is_finite() {
        return (vec![lo], 0.0);
    }
    let n = n.max(2);
    let step = nice((hi - lo) / (n - 1) as f64);
    let first = (lo / step).ceil();
    let last = (hi / step).floor();
    let tol = 1e-9;
    let mut out = Vec::new();
    // Snap values within rounding of the ends onto them.
    let (mut k, mut guard) = (first, 0);
    if ((first - 1.0) * step - lo).abs() <= tol * step {
        k = first - 1.0;
    }
    let end = if ((last + 1.0) * step - hi).abs() <= tol * step {
        last + 1.0
    } else {
        last
    };
    while k <= end && guard < 64 {
        let v = k * step;
        out.push(if v.abs() < tol * step { 0.0 } else { v });
        k += 1.0;
        guard += 1;
    }
    if out.is_empty() {
        out.push(lo);
    }
    (out, step)
}

/// Where the legend goes in a `width × height` image (`None` when the image is too small,
/// see [`notes`]). `label` is the default title (the field's); `title_band` the pixels the
/// figure title takes at the top.
pub fn legend_layout(scene: &Scene, label: &str) -> Option<LegendLayout> {
    let legend = scene.figure.legend.as_ref()?;
    let font = font()?;
    let (w, h) = (scene.width(), scene.height());
    if w.min(h) < LEGEND_MIN_SIDE {
        return None;
    }
    let tf = &scene.transfer_function;
    let (lo, hi) = tf.range();
    let log = tf.scale() == ColorScale::Log && lo > 0.0 && hi > lo && (hi / lo).is_finite();
    let n_ticks = legend.ticks.unwrap_or(DEFAULT_TICKS);
    let (values, step) = if log {
        (log_ticks(lo, hi), 0.0)
    } else {
        nice_ticks(lo, hi, n_ticks)
    };
    let labels: Vec<String> = values
        .iter()
        .map(|&v| {
            // On a log scale each label's decimals follow its own decade.
            let step = if log {
                10f64.powf(v.log10().floor())
            } else {
                step
            };
            legend.format.write(v, step)
        })
        .collect();
    let em = em(w, h);
    let m = (0.8 * em).round();
    let bar_across = (1.2 * em).round().max(4.0);
    let tick_len = (0.35 * em).round().max(2.0);
    let gap = (0.3 * em).round().max(1.0);
    let label_w = labels
        .iter()
        .map(|l| text_width(&font, l, em))
        .fold(0.0, f64::max);
    let title = legend.title.clone().unwrap_or_else(|| label.to_string());
    let (wf, hf) = (w as f64, h as f64);
    let title_band = title_band(&scene.figure, em);
    let vertical = matches!(
        legend.position,
        LegendPosition::Right | LegendPosition::Left
    );
    let bar = if vertical {
        let top = title_band + m + 1.4 * em; // the legend title's line
        let bottom = hf - m - 0.5 * em;
        let len = (0.6 * hf).min(bottom - top);
        if len < 3.0 * em {
            return None;
        }
        let y0 = (top + 0.5 * (bottom - top - len)).round();
        let y1 = y0 + len.round();
        let x0 = match legend.position {
            LegendPosition::Left => m,
            _ => (wf - m - label_w - gap - tick_len - bar_across).round(),
        };
        rect(x0, y0, x0 + bar_across, y1, w, h)?
    } else {
        let len = (0.6 * wf).round();
        let x0 = (0.5 * (wf - len)).round();
        let labels_h = 1.2 * em;
        let (y0, y1) = match legend.position {
            LegendPosition::Top => {
                let y0 = (title_band + m + 1.4 * em).round();
                (y0, y0 + bar_across)
            }
            _ => {
                let y1 = (hf - m - labels_h - tick_len).round();
                (y1 - bar_across, y1)
            }
        };
        rect(x0, y0, x0 + len, y1, w, h)?
    };
    let (color_half, opacity_half) = if vertical {
        let xm = bar.x0 + (bar.x1 - bar.x0) / 2;
        (PixelRect { x1: xm, ..bar }, PixelRect { x0: xm, ..bar })
    } else {
        let ym = bar.y0 + (bar.y1 - bar.y0) / 2;
        (PixelRect { y1: ym, ..bar }, PixelRect { y0: ym, ..bar })
    };
    let ticks = values
        .iter()
        .zip(labels)
        .map(|(&v, label)| {
            let f = if log {
                (v / lo).ln() / (hi / lo).ln()
            } else if hi > lo {
                (v - lo) / (hi - lo)
            } else {
                0.5
            };
            // The centre of the pixel the value falls in on the linear scale.
            let centre = |a: u32, b: u32, pos: f64| {
                (pos.floor() + 0.5).clamp(a as f64 + 0.5, b as f64 - 0.5)
            };
            let at = if vertical {
                centre(bar.y0, bar.y1, bar.y1 as f64 - f * (bar.y1 - bar.y0) as f64)
            } else {
                centre(bar.x0, bar.x1, bar.x0 as f64 + f * (bar.x1 - bar.x0) as f64)
            };
            Tick {
                value: v,
                at,
                label,
            }
        })
        .collect();
    Some(LegendLayout {
        bar,
        color_half,
        opacity_half,
        vertical,
        range: [lo, hi],
        log,
        ticks,
        title,
        em,
    })
}

/// A pixel rectangle from rounded coordinates, `None` unless it is inside a `w × h` image
/// and at least 2 pixels each way.
fn rect(x0: f64, y0: f64, x1: f64, y1: f64, w: u32, h: u32) -> Option<PixelRect> {
    let ok = x0 >= 0.0 && y0 >= 0.0 && x1 <= w as f64 && y1 <= h as f64;
    if !ok || x1 - x0 < 2.0 || y1 - y0 < 2.0 {
        return None;
    }
    Some(PixelRect {
        x0: x0 as u32,
        y0: y0 as u32,
        x1: x1 as u32,
        y1: y1 as u32,
    })
}

/// The figure title's text size: `1.2 em`.
fn title_px(em: f64) -> f64 {
    1.2 * em
}

/// The pixels the figure title takes at the top of the image (0 without one).
fn title_band(f: &Figure, em: f64) -> f64 {
    if f.title.is_some() {
        1.6 * title_px(em)
    } else {
        0.0
    }
}

/// Draw the scene's legend, axes triad and title over `image` (the scene's size), in this
/// order; `label` is the legend's default title (the field's, [`field_label`]). Parts that
/// do not fit the image are left out ([`notes`]). Nothing is drawn, and the image is
/// unchanged, when the figure has none of them.
pub fn apply(image: &mut Image, scene: &Scene, label: &str) {
    let f = &scene.figure;
    if !f.has_overlay() || image.width != scene.width() || image.height != scene.height() {
        return;
    }
    let Some(font) = font() else {
        return;
    };
    let ink = contrast_color(scene.background);
    let em = em(image.width, image.height);
    let side = image.width.min(image.height);
    if let Some(layout) = legend_layout(scene, label) {
        draw_legend(
            &mut Canvas { img: image },
            &font,
            &layout,
            &scene.transfer_function,
            scene
                .figure
                .legend
                .as_ref()
                .map_or(LegendPosition::Right, |l| l.position),
            ink,
        );
    }
    if f.axes && side >= AXES_MIN_SIDE {
        let corner_right = matches!(
            f.legend.as_ref().map(|l| l.position),
            Some(LegendPosition::Left | LegendPosition::Bottom)
        );
        draw_axes(
            &mut Canvas { img: image },
            &font,
            &scene.camera,
            em,
            corner_right,
        );
    }
    if let (Some(t), true) = (&f.title, side >= TITLE_MIN_SIDE) {
        draw_title(&mut Canvas { img: image }, &font, t, em, ink);
    }
}

fn draw_legend(
    cv: &mut Canvas,
    font: &FontRef,
    l: &LegendLayout,
    tf: &TransferFunction,
    position: LegendPosition,
    ink: [f64; 3],
) {
    let bar = l.bar;
    for y in bar.y0..bar.y1 {
        for x in bar.x0..bar.x1 {
            let Some(s) = l.scalar_at(x, y) else {
                continue;
            };
            let (rgb, a) = tf.color_opacity(s);
            if l.color_half.contains(x, y) {
                cv.set(x, y, rgb);
            } else {
                let c = l.checker_at(x, y);
                cv.set(x, y, [0, 1, 2].map(|k| a * rgb[k] + (1.0 - a) * c[k]));
            }
        }
    }
    cv.frame(&bar, ink);
    let em = l.em;
    let tick_len = (0.35 * em).round().max(2.0);
    let gap = (0.3 * em).round().max(1.0);
    let tick_w = (em / 12.0).max(1.0);
    let cap = 0.72 * em; // the height of digits, about
    for t in &l.ticks {
        if l.vertical {
            let x = bar.x1 as f64 + 1.0;
            let a = DVec2::new(x, t.at);
            cv.line(a, a + DVec2::new(tick_len, 0.0), tick_w, ink);
            let tx = x + tick_len + gap;
            cv.text(font, &t.label, tx, t.at + 0.5 * cap, em, ink);
        } else {
            let y = bar.y1 as f64 + 1.0;
            let a = DVec2::new(t.at, y);
            cv.line(a, a + DVec2::new(0.0, tick_len), tick_w, ink);
            let tw = text_width(font, &t.label, em);
            let tx = (t.at - 0.5 * tw).max(0.0).min(cv.img.width as f64 - tw);
            cv.text(font, &t.label, tx, y + tick_len + gap + cap, em, ink);
        }
    }
    // The title over the bar: left-aligned with a vertical bar, centred over a horizontal
    // one; kept inside the image.
    let tw = text_width(font, &l.title, em);
    let wf = cv.img.width as f64;
    let x = match position {
        LegendPosition::Left | LegendPosition::Right => bar.x0 as f64,
        _ => 0.5 * (bar.x0 + bar.x1) as f64 - 0.5 * tw,
    };
    let x = x.min(wf - tw).max(0.0);
    cv.text(font, &l.title, x, bar.y0 as f64 - 0.5 * em, em, ink);
}

/// World axis colours (X, Y, Z).
const AXIS_COLORS: [[f64; 3]; 3] = [[0.95, 0.25, 0.2], [0.3, 0.85, 0.3], [0.35, 0.5, 1.0]];

fn draw_axes(
    cv: &mut Canvas,
    font: &FontRef,
    cam: &crate::base::camera::Camera,
    em: f64,
    corner_right: bool,
) {
    let (w, h) = (cv.img.width as f64, cv.img.height as f64);
    let arm = (2.2 * em).max(8.0);
    let m = 0.8 * em + 0.8 * em; // margin and room for a label
    let o = DVec2::new(
        if corner_right { w - m - arm } else { m + arm },
        h - m - arm,
    );
    let width = (em / 7.0).max(1.5);
    let mut order = [0usize, 1, 2];
    let axis = |k: usize| {
        DVec3::new(
            (k == 0) as u8 as f64,
            (k == 1) as u8 as f64,
            (k == 2) as u8 as f64,
        )
    };
    // Farthest from the viewer first.
    order.sort_by(|&i, &j| {
        axis(j)
            .dot(cam.forward())
            .partial_cmp(&axis(i).dot(cam.forward()))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    for k in order {
        let e = axis(k);
        let d = DVec2::new(e.dot(cam.right()), -e.dot(cam.up()));
        let tip = o + d * arm;
        cv.line(o, tip, width, AXIS_COLORS[k]);
        let name = ["X", "Y", "Z"][k];
        let tw = text_width(font, name, em);
        let dir = if d.length() > 1e-6 {
            d.normalize()
        } else {
            DVec2::new(0.0, -1.0)
        };
        let c = tip + dir * (0.6 * em);
        cv.text(
            font,
            name,
            c.x - 0.5 * tw,
            c.y + 0.36 * em,
            em,
            AXIS_COLORS[k],
        );
    }
}

fn draw_title(cv: &mut Canvas, font: &FontRef, text: &str, em: f64, ink: [f64; 3]) {
    let w = cv.img.width as f64;
    let m = 0.8 * em;
    let mut px = title_px(em);
    let tw0 = text_width(font, text, px);
    if tw0 > w - 2.0 * m && tw0 > 0.0 {
        // Shrink to fit, down to 7 pixels; longer titles are cut at the image's edge.
        px = (px * (w - 2.0 * m) / tw0).max(7.0);
    }
    let tw = text_width(font, text, px);
    let x = (0.5 * (w - tw)).max(0.0);
    cv.text(font, text, x, m + 0.8 * px, px, ink);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice() {
        assert_eq!(
            nice_ticks(0.0, 1.0, 5).0,
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        let (t, s) = nice_ticks(-3.7, 12.2, 5);
        assert_eq!(s, 5.0);
        assert_eq!(t, vec![0.0, 5.0, 10.0]);
        let (t, s) = nice_ticks(0.03, 1.13, 5);
        assert_eq!(s, 0.2);
        assert_eq!(t.len(), 5);
        assert_eq!(nice_ticks(2.0, 2.0, 5).0, vec![2.0]);
        let (t, _) = nice_ticks(1e-9, 3e-9, 5);
        assert!(t.len() >= 3 && t.len() <= 8, "{t:?}");
    }

    #[test]
    fn font_loads() {
        let f = font().expect("the committed font parses");
        assert!(text_width(&f, "0.5", 20.0) > 10.0);
    }
}
