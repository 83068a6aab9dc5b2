//! Series on the command line: output name patterns (`frames/f_%04d.png`) and step
//! selections (`--steps 3:10`).

use std::path::{Path, PathBuf};

/// Whether `p` holds a printf-style index (`%d`, `%4d`, `%04d`).
pub(crate) fn has_pattern(p: &Path) -> bool {
    p.to_str()
        .is_some_and(|s| expand(s, 0).is_ok_and(|e| e != s.replace("%%", "%")))
}

/// `pattern` with every `%d` / `%Nd` / `%0Nd` replaced by `index` and `%%` by `%`; an
/// error for any other `%` sequence.
pub(crate) fn expand(pattern: &str, index: usize) -> Result<String, String> {
    let mut out = String::new();
    let mut chars = pattern.chars().peekable();
    while let Some(c) = chars.next() {
        if c != '%' {
            out.push(c);
            continue;
        }
        if chars.peek() == Some(&'%') {
            chars.next();
            out.push('%');
            continue;
        }
        let zero = chars.peek() == Some(&'0');
        if zero {
            chars.next();
        }
        let mut width = String::new();
        while let Some(d) = chars.peek().filter(|d| d.is_ascii_digit()) {
            width.push(*d);
            chars.next();
        }
        if chars.next() != Some('d') {
            return Err(format!(
                "{}: only %d, %Nd and %0Nd (and %% for a percent sign) may appear in an output name",
                tetcast::text::q(pattern)
            ));
        }
        let w = pattern_width(&width).ok_or_else(|| {
            format!(
                "{}: the width of %{}{}d is more than {MAX_WIDTH}",
                tetcast::text::q(pattern),
                if zero { "0" } else { "" },
                tetcast::text::short(&width),
            )
        })?;
        if zero {
            out.push_str(&format!("{index:0w$}"));
        } else {
            out.push_str(&format!("{index:w$}"));
        }
    }
    Ok(out)
}

/// Widest field a `%Nd` in an output name may ask for.
const MAX_WIDTH: usize = 32;

/// The width of a `%Nd` from its digits (0 when there are none); `None` above
/// [`MAX_WIDTH`], however many digits.
fn pattern_width(digits: &str) -> Option<usize> {
    if digits.is_empty() {
        return Some(0);
    }
    digits.parse::<usize>().ok().filter(|&w| w <= MAX_WIDTH)
}

/// The path of frame `index` for an output given as `p`.
pub(crate) fn frame_path(p: &Path, index: usize) -> tetcast::Result<PathBuf> {
    match p.to_str() {
        Some(s) => expand(s, index)
            .map(PathBuf::from)
            .map_err(tetcast::Error::Unsupported),
        None => Ok(p.to_path_buf()),
    }
}

/// `--steps`: a Python-style slice of the series' positions, `START:STOP[:STRIDE]` (STOP
/// excluded, either end may be left out or negative, counted from the end), or one
/// position `N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct StepRange {
    start: Option<i64>,
    stop: Option<i64>,
    stride: i64,
    single: bool,
}

pub(crate) fn parse_steps(s: &str) -> Result<StepRange, String> {
    let bad = || {
        format!(
            "'{}': expected START:STOP[:STRIDE] (0-based, STOP excluded) or one step number",
            tetcast::text::short(s)
        )
    };
    let parts: Vec<&str> = s.trim().split(':').collect();
    let num = |t: &str| -> Result<Option<i64>, String> {
        let t = t.trim();
        if t.is_empty() {
            Ok(None)
        } else {
            t.parse().map(Some).map_err(|_| bad())
        }
    };
    match parts.as_slice() {
        [one] => {
            let n = num(one)?.ok_or_else(bad)?;
            Ok(StepRange {
                start: Some(n),
                stop: None,
                stride: 1,
                single: true,
            })
        }
        [a, b] | [a, b, _] => {
            let stride = match parts.get(2) {
                Some(c) => num(c)?.unwrap_or(1),
                None => 1,
            };
            if stride <= 0 {
                return Err(format!("{}: the stride must be positive", bad()));
            }
            Ok(StepRange {
                start: num(a)?,
                stop: num(b)?,
                stride,
                single: false,
            })
        }
        _ => Err(bad()),
    }
}

impl StepRange {
    /// The positions selected among `len` steps; an error when none is.
    pub(crate) fn select(&self, len: usize) -> Result<Vec<usize>, String> {
        let n = len as i64;
        let at = |v: i64| if v < 0 { v + n } else { v };
        if self.single {
            let i = at(self.start.unwrap_or(0));
            if !(0..n).contains(&i) {
                return Err(format!(
                    "step {} asked for, but the series has {len} (0..{})",
                    self.start.unwrap_or(0),
                    len.saturating_sub(1)
                ));
            }
            return Ok(vec![i as usize]);
        }
        let a = at(self.start.unwrap_or(0)).clamp(0, n);
        let b = at(self.stop.unwrap_or(n)).clamp(0, n);
        let out: Vec<usize> = (a..b)
            .step_by(self.stride as usize)
            .map(|i| i as usize)
            .collect();
        if out.is_empty() {
            return Err(format!(
                "--steps selects no step of the {len} in the series (positions 0..{})",
                len.saturating_sub(1)
            ));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns() {
        assert_eq!(expand("f_%04d.png", 7).unwrap(), "f_0007.png");
        assert_eq!(expand("f_%d_%3d.png", 12).unwrap(), "f_12_ 12.png");
        assert_eq!(expand("100%%_%d", 1).unwrap(), "100%_1");
        assert!(expand("f_%s.png", 1).is_err());
        assert_eq!(expand("f_%032d", 1).unwrap().len(), 2 + 32);
        for wide in [
            "f_%33d.png",
            "f_%099999999999999999999d.png",
            "f_%99999999999999999999d",
        ] {
            let e = expand(wide, 1).unwrap_err();
            assert!(e.contains("more than 32"), "{e}");
        }
        assert!(has_pattern(Path::new("a/f_%04d.png")));
        assert!(!has_pattern(Path::new("a/f.png")));
        assert!(!has_pattern(Path::new("a/100%%.png")));
    }

    #[test]
    fn steps() {
        let s = |t: &str, n: usize| parse_steps(t).unwrap().select(n);
        assert_eq!(s("3:6", 10).unwrap(), [3, 4, 5]);
        assert_eq!(s(":", 3).unwrap(), [0, 1, 2]);
        assert_eq!(s("::2", 5).unwrap(), [0, 2, 4]);
        assert_eq!(s("-2:", 5).unwrap(), [3, 4]);
        assert_eq!(s("4", 5).unwrap(), [4]);
        assert_eq!(s("-1", 5).unwrap(), [4]);
        assert!(s("5", 5).is_err());
        assert!(s("7:9", 5).is_err());
        assert!(parse_steps("1:2:0").is_err());
        assert!(parse_steps("a:b").is_err());
        assert!(parse_steps("1:2:3:4").is_err());
    }
}
