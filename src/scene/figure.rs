//! What a figure adds to the volume: a colour legend (scalar bar), the bounding-box
//! outline, an axes triad and a title. These are the scene's settings only; the outline is
//! drawn by the ray caster as an opaque occluder (the renderer's `occlusion`), the rest
//! by its `overlay` on the finished image. With [`Figure::default`] (nothing
//! on) images are exactly those of a scene without these keys.
//!
//! ```json
//! "legend": {"position": "right", "title": "pressure [Pa]", "ticks": 5, "format": "%.2f"},
//! "outline": {"color": [1, 1, 1], "width": 2},
//! "axes": true,
//! "title": "t = {time}"
//! ```

use crate::base::error::{Error, Result};
use crate::base::text::num;

/// Most characters of a title or a legend title.
pub const MAX_TITLE_CHARS: usize = 200;
/// Fewest and most tick labels a legend may ask for.
pub const TICKS_RANGE: std::ops::RangeInclusive<u32> = 2..=20;
/// Widest outline, in pixels.
pub const MAX_OUTLINE_WIDTH: f64 = 64.0;
/// Most digits a tick format may ask for (`%.Nf`, `%.Ne`, `%.Ng`).
pub const MAX_FORMAT_DIGITS: u8 = 12;

/// Everything a figure adds (all off by default).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Figure {
    /// The colour legend; `None`: none.
    pub legend: Option<Legend>,
    /// The bounding-box outline; `None`: none.
    pub outline: Option<Outline>,
    /// Draw the axes triad (X red, Y green, Z blue) in a corner.
    pub axes: bool,
    /// A line of text at the top of the image; `None`: none. `{time}`, `{step}` and
    /// `{frame}` are replaced by a series' time and step or an orbit's frame
    /// ([`substitute`]); the library draws the text as it is.
    pub title: Option<String>,
}

impl Figure {
    /// Whether anything is drawn on the finished image (legend, axes or title).
    pub fn has_overlay(&self) -> bool {
        self.legend.is_some() || self.axes || self.title.is_some()
    }
}

/// Where the legend stands: a vertical bar at the right or left edge, a horizontal one at
/// the top or bottom edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPosition {
    /// Vertical, at the right edge (default); labels right of the bar.
    #[default]
    Right,
    /// Vertical, at the left edge; labels right of the bar.
    Left,
    /// Horizontal, along the top edge (below the title); labels under the bar.
    Top,
    /// Horizontal, along the bottom edge; labels under the bar.
    Bottom,
}

/// How tick labels are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TickFormat {
    /// As many decimals as the tick spacing needs; exponent notation for magnitudes from
    /// 1e5 or spacings below 1e-4 (default).
    #[default]
    Auto,
    /// `%.Nf`: N decimals.
    Fixed(u8),
    /// `%.Ne`: exponent notation with N decimals (`1.50e3`).
    Exponent(u8),
    /// `%.Ng`: N significant digits, exponent notation when the exponent is below −4 or
    /// from N (as C's `printf`), trailing zeros removed.
    General(u8),
}

impl TickFormat {
    /// Parse `"auto"`, `"%.Nf"`, `"%.Ne"` or `"%.Ng"` (N from 0 to [`MAX_FORMAT_DIGITS`]).
    pub fn parse(s: &str) -> std::result::Result<TickFormat, String> {
        if s == "auto" {
            return Ok(TickFormat::Auto);
        }
        let bad = || {
            format!(
                "'{}': expected \"auto\", \"%.Nf\", \"%.Ne\" or \"%.Ng\" (N from 0 to {MAX_FORMAT_DIGITS})",
                crate::base::text::short(s)
            )
        };
        let rest = s.strip_prefix("%.").ok_or_else(bad)?;
        let kind = rest.chars().last().ok_or_else(bad)?;
        let digits: u8 = rest[..rest.len() - kind.len_utf8()]
            .parse()
            .map_err(|_| bad())?;
        if digits > MAX_FORMAT_DIGITS {
            return Err(bad());
        }
        match kind {
            'f' => Ok(TickFormat::Fixed(digits)),
            'e' => Ok(TickFormat::Exponent(digits)),
            'g' => Ok(TickFormat::General(digits.max(1))),
            _ => Err(bad()),
        }
    }

    /// `x` written in this format; `step` is the spacing of the ticks (for
    /// [`TickFormat::Auto`]). A minus sign is U+2212 (the typographic minus).
    pub fn write(&self, x: f64, step: f64) -> String {
        let x = if x == 0.0 { 0.0 } else { x }; // no "-0"
        let s = match *self {
            TickFormat::Fixed(d) => format!("{x:.*}", d as usize),
            TickFormat::Exponent(d) => format!("{x:.*e}", d as usize),
            TickFormat::General(d) => general(x, d),
            TickFormat::Auto => {
                let big = x.abs().max(step.abs());
                if big >= 1e5 || (step != 0.0 && step.abs() < 1e-4) {
                    // Enough significant digits to tell neighbouring ticks apart.
                    let digits = if step != 0.0 && big > 0.0 {
                        ((big / step.abs()).log10().ceil() as i32).clamp(0, 12)
                    } else {
                        2
                    };
                    trim_exponent(&format!("{x:.*e}", digits as usize))
                } else {
                    let decimals = if step > 0.0 {
                        (-(step.log10().floor()) as i32).clamp(0, 12)
                    } else {
                        3
                    };
                    format!("{x:.*}", decimals as usize)
                }
            }
        };
        s.replace('-', "\u{2212}")
    }
}

/// `%.Ng` of C's printf: N significant digits, exponent notation when the exponent is below
/// −4 or from N, trailing zeros (and a trailing point) removed.
fn general(x: f64, digits: u8) -> String {
    let p = digits.max(1) as i32;
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if e < -4 || e >= p {
        trim_exponent(&format!("{x:.*e}", (p - 1) as usize))
    } else {
        let s = format!("{x:.*}", (p - 1 - e).max(0) as usize);
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

/// Rust's `1.500e3` as `1.5e3` (trailing zeros of the mantissa removed).
fn trim_exponent(s: &str) -> String {
    match s.split_once('e') {
        Some((m, e)) if m.contains('.') => {
            format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
        }
        _ => s.to_string(),
    }
}

/// The colour legend (scalar bar) of the transfer function.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Legend {
    /// Which edge it stands at.
    pub position: LegendPosition,
    /// The title over the bar; `None`: the field's name and component (`velocity[mag]`).
    pub title: Option<String>,
    /// About how many tick labels (at "nice" numbers: 1, 2 or 5 × 10ᵏ apart); `None`: 5.
    pub ticks: Option<u32>,
    /// How the tick labels are written.
    pub format: TickFormat,
}

/// The mesh's bounding box drawn as 12 lines, depth-correct against the volume.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outline {
    /// Linear RGB in [0, 1]; `None`: white over a dark background, black over a light one
    /// (see [`contrast_color`]).
    pub color: Option<[f64; 3]>,
    /// Line width in pixels, (0, [`MAX_OUTLINE_WIDTH`]]; `None`: `max(1, min(W, H)/400)`.
    pub width: Option<f64>,
}

/// The colour of text and lines drawn over `background` (straight RGBA): white where the
/// background, composited over white paper (a transparent background is taken to end up
/// on a white page), has a Rec. 709 luma below 0.5, else black.
pub fn contrast_color(background: [f64; 4]) -> [f64; 3] {
    let b = background;
    let luma = 0.2126 * b[0] + 0.7152 * b[1] + 0.0722 * b[2];
    let seen = b[3] * luma + (1.0 - b[3]);
    if seen < 0.5 {
        [1.0; 3]
    } else {
        [0.0; 3]
    }
}

/// `template` with `{time}` (the series' time, 6 significant digits; `{time:.N}` for N
/// decimals), `{step}` (the step's 0-based position) and `{frame}` (an orbit's frame
/// number) replaced; a placeholder whose value is `None` is left as it is.
pub fn substitute(
    template: &str,
    time: Option<f64>,
    step: Option<usize>,
    frame: Option<usize>,
) -> String {
    let mut out = String::with_capacity(template.len());
    let mut rest = template;
    while let Some(i) = rest.find('{') {
        out.push_str(&rest[..i]);
        let tail = &rest[i..];
        let Some(j) = tail.find('}') else {
            out.push_str(tail);
            return out;
        };
        let key = &tail[1..j];
        let value = match key {
            "step" => step.map(|s| s.to_string()),
            "frame" => frame.map(|f| f.to_string()),
            "time" => time.map(|t| general(t, 6)),
            _ => match (key.strip_prefix("time:."), time) {
                (Some(d), Some(t)) => d
                    .parse::<usize>()
                    .ok()
                    .filter(|&d| d <= MAX_FORMAT_DIGITS as usize)
                    .map(|d| format!("{t:.d$}")),
                _ => None,
            },
        };
        match value {
            Some(v) => out.push_str(&v),
            None => out.push_str(&tail[..=j]),
        }
        rest = &tail[j + 1..];
    }
    out.push_str(rest);
    out
}

/// Check a figure (errors name the scene file's JSON path).
pub fn check(f: &Figure) -> Result<()> {
    let title = |t: &str, path: &str| -> Result<()> {
        let n = t.chars().count();
        if n > MAX_TITLE_CHARS {
            return Err(Error::scene(
                path,
                format!("{n} characters; at most {MAX_TITLE_CHARS}"),
            ));
        }
        Ok(())
    };
    if let Some(t) = &f.title {
        title(t, "title")?;
    }
    if let Some(l) = &f.legend {
        if let Some(t) = &l.title {
            title(t, "legend.title")?;
        }
        if let Some(n) = l.ticks {
            if !TICKS_RANGE.contains(&n) {
                return Err(Error::scene(
                    "legend.ticks",
                    format!(
                        "{n}: give {} to {} ticks",
                        TICKS_RANGE.start(),
                        TICKS_RANGE.end()
                    ),
                ));
            }
        }
    }
    if let Some(o) = &f.outline {
        for (k, x) in o.color.iter().flatten().enumerate() {
            if !(0.0..=1.0).contains(x) {
                return Err(Error::scene(
                    format!("outline.color[{k}]"),
                    format!("{} is outside [0, 1]", num(*x)),
                ));
            }
        }
        if let Some(w) = o.width {
            if !(w > 0.0 && w <= MAX_OUTLINE_WIDTH) {
                return Err(Error::scene(
                    "outline.width",
                    format!("{} must be in (0, {MAX_OUTLINE_WIDTH}] pixels", num(w)),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats() {
        assert_eq!(TickFormat::parse("%.2f"), Ok(TickFormat::Fixed(2)));
        assert_eq!(TickFormat::parse("%.3e"), Ok(TickFormat::Exponent(3)));
        assert_eq!(TickFormat::parse("%.4g"), Ok(TickFormat::General(4)));
        assert!(TickFormat::parse("%d").is_err());
        assert!(TickFormat::parse("%.99f").is_err());
        assert!(TickFormat::parse("%.").is_err());
        assert_eq!(TickFormat::Fixed(2).write(1.5, 0.5), "1.50");
        assert_eq!(TickFormat::Fixed(1).write(-0.25, 0.5), "\u{2212}0.2");
        assert_eq!(TickFormat::Exponent(1).write(1500.0, 1.0), "1.5e3");
        assert_eq!(
            TickFormat::General(3).write(0.000012345, 1.0),
            "1.23e\u{2212}5"
        );
        assert_eq!(TickFormat::General(3).write(12.5, 1.0), "12.5");
        assert_eq!(TickFormat::General(3).write(2.0, 1.0), "2");
        assert_eq!(TickFormat::Auto.write(0.4, 0.2), "0.4");
        assert_eq!(TickFormat::Auto.write(20.0, 5.0), "20");
        assert_eq!(TickFormat::Auto.write(0.0, 0.2), "0.0");
        assert_eq!(TickFormat::Auto.write(200000.0, 50000.0), "2e5");
        assert_eq!(TickFormat::Auto.write(-0.0, 1.0), "0");
    }

    #[test]
    fn substitution() {
        let s = substitute(
            "t = {time}, step {step} {frame} {x}",
            Some(0.25),
            Some(3),
            None,
        );
        assert_eq!(s, "t = 0.25, step 3 {frame} {x}");
        assert_eq!(
            substitute("{time:.3} s {", Some(1.0 / 3.0), None, None),
            "0.333 s {"
        );
        assert_eq!(substitute("{time}", None, None, Some(2)), "{time}");
    }

    #[test]
    fn contrast() {
        assert_eq!(contrast_color([0.0, 0.0, 0.0, 1.0]), [1.0; 3]);
        assert_eq!(contrast_color([1.0, 1.0, 1.0, 1.0]), [0.0; 3]);
        assert_eq!(contrast_color([0.0, 0.0, 0.0, 0.0]), [0.0; 3]);
    }
}
