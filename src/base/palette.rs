//! A palette of at most 256 colours for one 8-bit RGBA image (animated GIF frames), with
//! a stated bound on every pixel's error.
//!
//! The distinct opaque colours of the image are cut into boxes of RGB space, median-cut
//! style (Heckbert, "Color image quantization for frame buffer display", SIGGRAPH 1982),
//! with one change that bounds the worst pixel rather than the average: the box cut next
//! is always the one with the widest channel range, and it is cut at the middle of that
//! range (not at the median pixel). A rare colour far from the others (the few pixels at a
//! field's maximum) therefore gets a box of its own before the common colours are refined.
//! Each box becomes the pixel-weighted mean of its colours, so a pixel is off by at most
//! its box's widest range on any channel ([`Palette::max_error`]). An image of at most 256
//! distinct colours (255 when some pixels are transparent) is kept exactly.
//!
//! Transparency: a pixel with alpha 0 maps to a reserved transparent index; every other
//! pixel is drawn opaque with its colour (GIF has one bit of alpha).

use std::collections::HashMap;

/// A palette and each pixel's index into it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Palette {
    /// The colours, RGB, at most 256 (including the transparent entry, if any).
    pub colors: Vec<[u8; 3]>,
    /// The index of the transparent entry, when some pixel has alpha 0.
    pub transparent: Option<u8>,
    /// One index per pixel, in the image's order.
    pub indices: Vec<u8>,
    /// The largest difference between a pixel's colour and its palette colour, over the
    /// pixels and the three channels, in 8-bit steps (0 when the palette is exact).
    pub max_error: u8,
}

/// A box of distinct colours: `colors[start..end]` of the working list.
#[derive(Debug, Clone, Copy)]
struct ColorBox {
    start: usize,
    end: usize,
    /// The widest channel (0 = R, 1 = G, 2 = B) and its range, max − min.
    axis: usize,
    range: u8,
}

/// A distinct colour and how many pixels have it.
#[derive(Debug, Clone, Copy)]
struct Count {
    rgb: [u8; 3],
    pixels: u64,
}

impl ColorBox {
    fn of(colors: &[Count], start: usize, end: usize) -> ColorBox {
        let mut lo = [u8::MAX; 3];
        let mut hi = [0u8; 3];
        for c in &colors[start..end] {
            for k in 0..3 {
                lo[k] = lo[k].min(c.rgb[k]);
                hi[k] = hi[k].max(c.rgb[k]);
            }
        }
        let ranges = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let axis = (0..3).max_by_key(|&k| (ranges[k], 3 - k)).unwrap_or(0);
        ColorBox {
            start,
            end,
            axis,
            range: ranges[axis],
        }
    }
}

/// The palette of `rgba` (8-bit straight RGBA, 4 bytes a pixel; a trailing partial pixel
/// is ignored) with at most `max_colors` entries (clamped to 2..=256).
pub fn quantize(rgba: &[u8], max_colors: usize) -> Palette {
    let max_colors = max_colors.clamp(2, 256);
    let pixels = rgba.chunks_exact(4);
    let transparent = pixels.clone().any(|p| p[3] == 0);
    let budget = max_colors - usize::from(transparent);
    let mut counts: HashMap<[u8; 3], u64> = HashMap::new();
    for p in pixels.clone().filter(|p| p[3] != 0) {
        *counts.entry([p[0], p[1], p[2]]).or_insert(0) += 1;
    }
    let mut colors: Vec<Count> = counts
        .into_iter()
        .map(|(rgb, pixels)| Count { rgb, pixels })
        .collect();
    // A fixed order, so that the palette does not depend on the hash map's.
    colors.sort_unstable_by_key(|c| c.rgb);
    let boxes = cut(&mut colors, budget);
    let mut palette = Vec::with_capacity(boxes.len() + 1);
    let mut index_of: HashMap<[u8; 3], u8> = HashMap::with_capacity(colors.len());
    let mut max_error = 0u8;
    for b in &boxes {
        let members = &colors[b.start..b.end];
        let total: u64 = members.iter().map(|c| c.pixels).sum::<u64>().max(1);
        let mean: [u8; 3] = std::array::from_fn(|k| {
            let s: u64 = members.iter().map(|c| c.rgb[k] as u64 * c.pixels).sum();
            ((s + total / 2) / total) as u8
        });
        let i = palette.len() as u8;
        for c in members {
            index_of.insert(c.rgb, i);
            for (v, m) in c.rgb.iter().zip(&mean) {
                max_error = max_error.max(v.abs_diff(*m));
            }
        }
        palette.push(mean);
    }
    let transparent = transparent.then(|| {
        palette.push([0, 0, 0]);
        (palette.len() - 1) as u8
    });
    let indices = pixels
        .map(|p| match transparent {
            Some(t) if p[3] == 0 => t,
            _ => index_of.get(&[p[0], p[1], p[2]]).copied().unwrap_or(0),
        })
        .collect();
    if palette.is_empty() {
        palette.push([0, 0, 0]);
    }
    Palette {
        colors: palette,
        transparent,
        indices,
        max_error,
    }
}

/// Cut `colors` (reordered in place) into at most `budget` boxes, always cutting the box of
/// the widest channel range at the middle of that range.
fn cut(colors: &mut [Count], budget: usize) -> Vec<ColorBox> {
    if colors.is_empty() {
        return Vec::new();
    }
    let mut done: Vec<ColorBox> = Vec::new();
    // Boxes that may still be cut; the widest is taken by a linear scan (at most 256).
    let mut open = vec![ColorBox::of(colors, 0, colors.len())];
    while done.len() + open.len() < budget {
        let Some((w, _)) = open
            .iter()
            .enumerate()
            .max_by_key(|(i, b)| (b.range, std::cmp::Reverse(*i)))
        else {
            break;
        };
        let b = open.swap_remove(w);
        if b.range == 0 {
            // Every box left is a single colour.
            done.push(b);
            done.append(&mut open);
            return done;
        }
        let axis = b.axis;
        let part = &mut colors[b.start..b.end];
        part.sort_unstable_by_key(|c| c.rgb[axis]);
        let (lo, hi) = (part[0].rgb[axis], part[part.len() - 1].rgb[axis]);
        let mid = lo + (hi - lo) / 2;
        // Colours up to the middle go left; both sides are non-empty since lo < hi.
        let split = b.start + part.partition_point(|c| c.rgb[axis] <= mid);
        open.push(ColorBox::of(colors, b.start, split));
        open.push(ColorBox::of(colors, split, b.end));
    }
    done.append(&mut open);
    done
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(colors: &[([u8; 4], usize)]) -> Vec<u8> {
        colors
            .iter()
            .flat_map(|(c, n)| std::iter::repeat_n(*c, *n))
            .flatten()
            .collect()
    }

    fn worst(rgba: &[u8], p: &Palette) -> u8 {
        rgba.chunks_exact(4)
            .zip(&p.indices)
            .filter(|(px, _)| px[3] != 0)
            .map(|(px, &i)| {
                let c = p.colors[i as usize];
                (0..3).map(|k| px[k].abs_diff(c[k])).max().unwrap_or(0)
            })
            .max()
            .unwrap_or(0)
    }

    #[test]
    fn few_colours_are_kept_exactly() {
        let img = image(&[([10, 20, 30, 255], 5), ([200, 0, 0, 255], 1), ([0; 4], 3)]);
        let p = quantize(&img, 256);
        assert_eq!(p.max_error, 0);
        assert_eq!(p.colors.len(), 3);
        let t = p.transparent.expect("a transparent entry");
        assert!(p.indices[6..].iter().all(|&i| i == t));
        assert_eq!(worst(&img, &p), 0);
    }

    #[test]
    fn a_rare_distant_colour_keeps_its_own_entry() {
        // A smooth ramp of 4096 blue-green colours on 100 000 pixels, and 180 pixels of one
        // yellow: the yellow must come back exactly.
        let mut px: Vec<([u8; 4], usize)> = (0..4096u32)
            .map(|i| ([0, (i / 16) as u8, (i % 256) as u8, 255], 25))
            .collect();
        px.push(([255, 255, 0, 255], 180));
        let img = image(&px);
        let p = quantize(&img, 256);
        let yellow = p.indices[p.indices.len() - 1];
        assert_eq!(p.colors[yellow as usize], [255, 255, 0]);
        // The ramp spans 255 steps on two channels: 255 boxes cut it to ranges of at most
        // 255 / 8 per channel, so the error is at most 16.
        assert!(p.max_error <= 16, "max error {}", p.max_error);
        assert_eq!(worst(&img, &p), p.max_error);
    }

    #[test]
    fn the_stated_error_bounds_every_pixel() {
        // A pseudo-random image of many colours.
        let mut s = 12345u64;
        let img: Vec<u8> = (0..20_000)
            .flat_map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let b = s.to_le_bytes();
                [b[5], b[6], b[7], if b[4] < 8 { 0 } else { 255 }]
            })
            .collect();
        for n in [2, 16, 256] {
            let p = quantize(&img, n);
            assert!(p.colors.len() <= n);
            assert_eq!(worst(&img, &p), p.max_error);
            assert!(p.indices.iter().all(|&i| (i as usize) < p.colors.len()));
        }
    }
}
