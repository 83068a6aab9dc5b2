//! NRRD reader: `.nrrd` (attached header) and `.nhdr` (detached header, `data file:`).
//!
//! Supported (format definition: teem.sourceforge.net/nrrd/format.html):
//! - magics `NRRD0001` … `NRRD0005`; `# comments`; `key:=value` pairs (ignored);
//! - `dimension: 3` (a scalar volume) or `4` with axis 0 holding the components of each
//!   sample (`kinds` of that axis e.g. `vector`, `3-vector`, `list`; its `space directions`
//!   entry is `none`);
//! - `type`: int8, uint8, int16, uint16, int32, uint32, int64, uint64, float, double and
//!   all their C spellings (`signed char`, `uchar`, `short int`, `unsigned long long`, …);
//! - `encoding`: raw, gzip (`gz`), ascii (`text`, `txt`), hex; `endian: little|big`;
//! - `data file:` one file, relative to the header's directory; `line skip`, `byte skip`
//!   (`-1` with raw data: the data are the last bytes of the file). Line skip applies to the
//!   file; byte skip to the file for raw, ascii and hex, to the decompressed stream for gzip;
//! - geometry, in this order of precedence:
//!   1. `space directions` (one vector per spatial axis: the world step of one sample) with
//!      `space origin` (the centre of the first sample, default 0). Centering plays no part:
//!      the format defines `space origin` as the position of the first sample itself;
//!   2. otherwise per-axis `spacings` (default 1) and `axis mins` (default 0, with
//!      `axis maxs` giving the spacing when `spacings` is absent: `(max − min)/(n − 1)`
//!      for node centering, `(max − min)/n` for cell). Here centering matters: with
//!      `centers` (or `centerings`) `cell`, sample `i` lies at `min + (i + ½)·spacing`, i.e.
//!      the origin is shifted by half a spacing; `node` (and unknown) puts it at
//!      `min + i·spacing`. The grid is axis-aligned.
//!
//!   `space` names such as `right-anterior-superior` are taken at face value: the world
//!   coordinates are those of the named space, with no conversion between RAS and LPS.
//!
//! Field naming: a NRRD file holds one array and has no array names. The array is named by
//! the `content` field (or the file's stem) for display, and **any** field name in a scene
//! selects it ([`GridData::any_name`]): `content` is free text, so matching it would reject
//! valid files.

use std::io::Read;
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};

use super::binary::{decode_f32, Scalar};
use crate::grid::volume::{GridArray, GridData, GridGeometry, MAX_GRID_POINTS};
use crate::{Error, Location, Result};

/// Read a `.nrrd` or `.nhdr` file (the data file of a detached header is read too).
pub fn read_nrrd(path: &Path) -> Result<GridData> {
    let bytes = super::binary::read_input(path, &super::sniff::NRRD)?;
    parse_nrrd(&bytes, path)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Encoding {
    Raw,
    Gzip,
    Ascii,
    Hex,
}

/// The header fields that matter, each with the line it came from.
#[derive(Default)]
struct Header {
    fields: Vec<(String, String, usize)>,
    /// Byte offset where attached data start (after the blank line), if any.
    data_start: Option<usize>,
}

impl Header {
    fn get(&self, key: &str) -> Option<(&str, usize)> {
        self.fields
            .iter()
            .rev()
            .find(|(k, _, _)| k == key)
            .map(|(_, v, l)| (v.as_str(), *l))
    }
    fn get_any(&self, keys: &[&str]) -> Option<(&str, usize)> {
        keys.iter().find_map(|k| self.get(k))
    }
}

fn parse_header(bytes: &[u8], path: &Path) -> Result<Header> {
    let mut h = Header::default();
    let mut pos = 0;
    let mut line_no = 0;
    while pos < bytes.len() {
        line_no += 1;
        let end = bytes[pos..]
            .iter()
            .position(|&c| c == b'\n')
            .map_or(bytes.len(), |i| pos + i);
        let raw = &bytes[pos..end];
        pos = (end + 1).min(bytes.len());
        let line = std::str::from_utf8(raw)
            .map_err(|_| {
                Error::parse(
                    path,
                    Location::Line(line_no),
                    "header line is not valid UTF-8",
                )
            })?
            .trim_end_matches('\r');
        if line_no == 1 {
            let ok = line.len() == 8
                && line.starts_with("NRRD000")
                && matches!(line.as_bytes()[7], b'1'..=b'5');
            if !ok {
                return Err(Error::parse(
                    path,
                    Location::Line(1),
                    format!(
                        "expected the magic NRRD0001 … NRRD0005, found {:?}",
                        line.chars().take(20).collect::<String>()
                    ),
                ));
            }
            continue;
        }
        if line.trim().is_empty() {
            h.data_start = Some(pos);
            return Ok(h);
        }
        if line.starts_with('#') || line.contains(":=") {
            continue;
        }
        let Some((k, v)) = line.split_once(": ") else {
            return Err(Error::parse(
                path,
                Location::Line(line_no),
                format!(
                    "expected `field: description`, found {}",
                    crate::base::text::q(line)
                ),
            ));
        };
        h.fields
            .push((k.trim().to_ascii_lowercase(), v.trim().to_string(), line_no));
    }
    Ok(h)
}

/// Parse the bytes of a NRRD file; `path` is used in messages and to find detached data.
pub fn parse_nrrd(bytes: &[u8], path: &Path) -> Result<GridData> {
    let h = parse_header(bytes, path)?;
    let perr = |line: usize, m: String| Error::parse(path, Location::Line(line), m);
    let need = |key: &str| {
        h.get(key).ok_or_else(|| {
            Error::parse(
                path,
                Location::None,
                format!("the header has no `{key}:` field"),
            )
        })
    };
    let (t, tl) = need("type")?;
    let ty = Scalar::from_nrrd(t).ok_or_else(|| {
        perr(tl, format!("type {} is not supported; expected int8, uint8, int16, uint16, int32, uint32, int64, uint64, float or double", crate::base::text::q(t)))
    })?;
    let (d, dl) = need("dimension")?;
    let dim: usize = d.parse().map_err(|_| {
        perr(
            dl,
            format!("dimension {} is not an integer", crate::base::text::q(d)),
        )
    })?;
    if dim != 3 && dim != 4 {
        return Err(perr(
            dl,
            format!("dimension {dim}: expected 3 (a scalar volume) or 4 (axis 0 holds components)"),
        ));
    }
    let (s, sl) = need("sizes")?;
    let sizes: Vec<u64> = s
        .split_ascii_whitespace()
        .map(|x| x.parse::<u64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| {
            perr(
                sl,
                format!("sizes {} are not integers", crate::base::text::q(s)),
            )
        })?;
    if sizes.len() != dim || sizes.contains(&0) {
        return Err(perr(
            sl,
            format!(
                "sizes {}: expected {dim} positive integers",
                crate::base::text::q(s)
            ),
        ));
    }
    let sp = dim - 3; // first spatial axis
    let comps = if dim == 4 { sizes[0] } else { 1 };
    if comps > 64 {
        return Err(perr(
            sl,
            format!("{comps} components per sample (axis 0); at most 64 are supported"),
        ));
    }
    let npts = sizes[sp..].iter().try_fold(1u64, |a, &n| a.checked_mul(n));
    let total = match npts {
        Some(n) if n <= MAX_GRID_POINTS && sizes[sp..].iter().all(|&n| n >= 2) => n * comps,
        _ => {
            return Err(perr(sl, format!("sizes {}: a volume needs 2 to 2^31 samples in all, at least 2 along each spatial axis", crate::base::text::q(s))))
        }
    } as usize;
    let enc = match h.get("encoding") {
        None => {
            return Err(Error::parse(
                path,
                Location::None,
                "the header has no `encoding:` field",
            ))
        }
        Some((e, l)) => match e.to_ascii_lowercase().as_str() {
            "raw" => Encoding::Raw,
            "gzip" | "gz" => Encoding::Gzip,
            "ascii" | "text" | "txt" => Encoding::Ascii,
            "hex" => Encoding::Hex,
            other => {
                return Err(perr(
                    l,
                    format!(
                        "encoding {} is not supported; expected raw, gzip, ascii or hex",
                        crate::base::text::q(other)
                    ),
                ))
            }
        },
    };
    let big =
        match h.get("endian") {
            Some((e, _)) if e.eq_ignore_ascii_case("big") => true,
            Some((e, _)) if e.eq_ignore_ascii_case("little") => false,
            Some((e, l)) => {
                return Err(perr(
                    l,
                    format!("endian {}; expected little or big", crate::base::text::q(e)),
                ))
            }
            None if ty.size() > 1 && enc != Encoding::Ascii => return Err(Error::parse(
                path,
                Location::None,
                "the header has no `endian:` field, needed for multi-byte raw, gzip or hex data",
            )),
            None => false,
        };
    let geometry = geometry(&h, path, &sizes[sp..], dim)?;
    let need = DataNeed {
        enc,
        bytes: (total as u64).saturating_mul(ty.size() as u64),
        values: total as u64,
    };
    crate::base::budget::check_items(
        || {
            format!(
                "{}: a NRRD volume of {total} values",
                crate::base::text::show_path(path)
            )
        },
        total as u128,
        4 + ty.size() as u128,
    )?;
    let (file_bytes, data_path, base) = data_source(&h, bytes, path, need)?;
    let values = decode(
        &h,
        &file_bytes[base..],
        &data_path,
        base,
        enc,
        ty,
        big,
        total,
    )?;
    let name = h
        .get("content")
        .map(|(c, _)| c.to_string())
        .or_else(|| path.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_default();
    Ok(GridData {
        geometry,
        arrays: vec![GridArray {
            name,
            components: comps as usize,
            values,
        }],
        valid: None,
        any_name: true,
    })
}

/// The detached data file named by the header (`data file:`), checked: one file, relative
/// to the header's directory and inside it (after resolving `..` and symbolic links), a
/// regular file. `None` for attached data.
fn detached_path(h: &Header, path: &Path) -> Result<Option<PathBuf>> {
    let Some((f, l)) = h.get_any(&["data file", "datafile"]) else {
        return Ok(None);
    };
    let perr = |m: String| Error::parse(path, Location::Line(l), m);
    let q = crate::base::text::q(f);
    if f.eq_ignore_ascii_case("LIST") || f.split_ascii_whitespace().count() > 1 {
        return Err(perr(format!(
            "data file {q}: only a single data file is supported"
        )));
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let dp = dir.join(f);
    let (real, real_dir) = match (dp.canonicalize(), dir.canonicalize()) {
        (Ok(r), Ok(d)) => (r, d),
        (Err(e), _) | (_, Err(e)) => {
            return Err(Error::Io {
                path: dp,
                source: e,
            })
        }
    };
    if !real.starts_with(&real_dir) {
        return Err(perr(format!(
            "data file {q} lies outside the header's directory; detached data must be in the header's directory or below it"
        )));
    }
    match std::fs::metadata(&real) {
        Ok(m) if m.is_file() => Ok(Some(dp)),
        Ok(_) => Err(perr(format!("data file {q} is not a regular file"))),
        Err(e) => Err(Error::Io {
            path: dp,
            source: e,
        }),
    }
}

/// The detached data file a `.nhdr` names, if any (for callers that must know every file a
/// read opens). Errors and attached data give `None`.
pub fn detached_data_file(path: &Path) -> Option<PathBuf> {
    use std::io::Read as _;
    let mut head = Vec::new();
    std::fs::File::open(path)
        .ok()?
        .take(1 << 20)
        .read_to_end(&mut head)
        .ok()?;
    let h = parse_header(&head, path).ok()?;
    detached_path(&h, path).ok().flatten()
}

/// The data bytes: the attached data after the header, or the detached file (checked by
/// [`detached_path`], its size against what the header needs before it is read). Returns
/// the bytes, the path they come from (for messages) and the offset of the data in them.
fn data_source<'a>(
    h: &Header,
    bytes: &'a [u8],
    path: &Path,
    need: DataNeed,
) -> Result<(std::borrow::Cow<'a, [u8]>, PathBuf, usize)> {
    let Some(dp) = detached_path(h, path)? else {
        let start = h.data_start.ok_or_else(|| {
            Error::parse(path, Location::None, "no data: the header neither ends with a blank line followed by data nor names a `data file:`")
        })?;
        need.check(bytes.len().saturating_sub(start) as u64, path)?;
        return Ok((std::borrow::Cow::Borrowed(bytes), path.to_path_buf(), start));
    };
    let size = std::fs::metadata(&dp).map(|m| m.len()).unwrap_or(0);
    need.check(size, &dp)?;
    crate::base::budget::check(
        || format!("the NRRD data file of {} bytes", size),
        size as u128,
    )?;
    super::output::note_read(&dp);
    let data = std::fs::read(&dp).map_err(|e| Error::Io {
        path: dp.clone(),
        source: e,
    })?;
    Ok((std::borrow::Cow::Owned(data), dp, 0))
}

/// The least a data source must hold for the header's sizes: `bytes` of raw data, at most
/// 1032 times less when gzip-compressed (deflate's largest ratio), about two characters per
/// value as text.
#[derive(Debug, Clone, Copy)]
struct DataNeed {
    enc: Encoding,
    bytes: u64,
    values: u64,
}

impl DataNeed {
    fn check(&self, have: u64, path: &Path) -> Result<()> {
        let (least, how) = match self.enc {
            Encoding::Raw => (self.bytes, "raw"),
            Encoding::Gzip => (self.bytes.saturating_sub(64) / 1032, "gzip-compressed"),
            Encoding::Hex => (self.bytes.saturating_mul(2), "hex"),
            Encoding::Ascii => (self.values, "ASCII"),
        };
        if have < least {
            return Err(Error::parse(
                path,
                Location::None,
                format!(
                    "truncated data: the header's sizes need {} bytes ({} values), which {how} data of {have} bytes cannot hold",
                    self.bytes, self.values
                ),
            ));
        }
        Ok(())
    }
}

/// Per-axis values of `key` (exactly `dim` of them), parsed by `f`.
fn per_axis<T>(
    h: &Header,
    keys: &[&str],
    dim: usize,
    path: &Path,
    f: impl Fn(&str) -> Option<T>,
) -> Result<Option<Vec<T>>> {
    let Some((v, l)) = h.get_any(keys) else {
        return Ok(None);
    };
    let parts = split_axes(v);
    let out: Option<Vec<T>> = parts.iter().map(|p| f(p)).collect();
    match out {
        Some(o) if o.len() == dim => Ok(Some(o)),
        _ => Err(Error::parse(
            path,
            Location::Line(l),
            format!(
                "{}: {} is not {dim} valid per-axis values",
                keys[0],
                crate::base::text::q(v)
            ),
        )),
    }
}

/// Split a per-axis field: whitespace-separated, with `(…)` vectors kept whole.
fn split_axes(v: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut depth = 0;
    for c in v.chars() {
        match c {
            '(' => {
                depth += 1;
                cur.push(c)
            }
            ')' => {
                depth -= 1;
                cur.push(c)
            }
            c if c.is_whitespace() && depth == 0 => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur))
                }
            }
            c if c.is_whitespace() => {}
            c => cur.push(c),
        }
    }
    if !cur.is_empty() {
        out.push(cur)
    }
    out
}

/// `(x,y,z)` → vector; `none` → None inside Some.
fn vector(p: &str) -> Option<Option<DVec3>> {
    if p.eq_ignore_ascii_case("none") {
        return Some(None);
    }
    let inner = p.strip_prefix('(')?.strip_suffix(')')?;
    let v: Vec<f64> = inner
        .split(',')
        .map(|x| x.trim().parse().ok())
        .collect::<Option<_>>()?;
    (v.len() == 3 && v.iter().all(|x| x.is_finite())).then(|| Some(DVec3::new(v[0], v[1], v[2])))
}

fn geometry(h: &Header, path: &Path, sizes: &[u64], dim: usize) -> Result<GridGeometry> {
    let sp = dim - 3;
    let n = [0, 1, 2].map(|a| sizes[a] as usize);
    let err = |m: String| Error::parse(path, Location::None, m);
    if let Some((sd, l)) = h.get("space dimension") {
        if sd.trim() != "3" {
            return Err(Error::parse(
                path,
                Location::Line(l),
                format!("space dimension {sd}: only 3 is supported"),
            ));
        }
    }
    if let Some(dirs) = per_axis(h, &["space directions"], dim, path, vector)? {
        let (_, l) = h.get("space directions").unwrap_or(("", 0));
        if sp == 1 && dirs[0].is_some() {
            return Err(Error::parse(
                path,
                Location::Line(l),
                "space directions: axis 0 holds components and must be `none`",
            ));
        }
        let v: Vec<DVec3> = dirs[sp..].iter().flatten().copied().collect();
        if v.len() != 3 {
            return Err(Error::parse(
                path,
                Location::Line(l),
                "space directions: the 3 spatial axes need vectors, not `none`",
            ));
        }
        let origin = match h.get("space origin") {
            None => DVec3::ZERO,
            Some((o, l)) => vector(o).flatten().ok_or_else(|| {
                Error::parse(
                    path,
                    Location::Line(l),
                    format!(
                        "space origin {} is not a vector (x,y,z)",
                        crate::base::text::q(o)
                    ),
                )
            })?,
        };
        return GridGeometry::try_from_axes(n, origin, DMat3::from_cols(v[0], v[1], v[2]))
            .map_err(|m| Error::parse(path, Location::Line(l), format!("space directions: {m}")));
    }
    let num = |p: &str| {
        if p.eq_ignore_ascii_case("nan") {
            Some(f64::NAN)
        } else {
            p.parse::<f64>().ok()
        }
    };
    let spacings = per_axis(h, &["spacings"], dim, path, num)?;
    let mins = per_axis(h, &["axis mins", "axismins"], dim, path, num)?;
    let maxs = per_axis(h, &["axis maxs", "axismaxs"], dim, path, num)?;
    let centers = per_axis(h, &["centers", "centerings"], dim, path, |p| {
        Some(p.eq_ignore_ascii_case("cell"))
    })?;
    let mut origin = DVec3::ZERO;
    let mut spacing = DVec3::ONE;
    for a in 0..3 {
        let ax = a + sp;
        let cell = centers.as_ref().is_some_and(|c| c[ax]);
        let min = mins.as_ref().map(|m| m[ax]).filter(|x| x.is_finite());
        let s = match (
            spacings.as_ref().map(|s| s[ax]),
            min,
            maxs.as_ref().map(|m| m[ax]),
        ) {
            (Some(s), _, _) if s.is_finite() => s,
            (_, Some(lo), Some(hi)) if hi.is_finite() => {
                (hi - lo) / if cell { n[a] as f64 } else { (n[a] - 1) as f64 }
            }
            _ => 1.0,
        };
        if !(s > 0.0 && s.is_finite()) {
            return Err(err(format!("axis {ax}: spacing {s} must be positive (negative spacings are not supported; use space directions)")));
        }
        spacing[a] = s;
        origin[a] = min.map_or(0.0, |m| if cell { m + 0.5 * s } else { m });
    }
    GridGeometry::try_new(n, origin, spacing, DMat3::IDENTITY).map_err(err)
}

fn skip_lines(data: &[u8], lines: usize) -> Option<usize> {
    let mut pos = 0;
    for _ in 0..lines {
        pos += data.get(pos..)?.iter().position(|&c| c == b'\n')? + 1;
    }
    Some(pos)
}

#[allow(clippy::too_many_arguments)]
fn decode(
    h: &Header,
    data: &[u8],
    dpath: &Path,
    base: usize,
    enc: Encoding,
    ty: Scalar,
    big: bool,
    total: usize,
) -> Result<Vec<f32>> {
    let perr = |at: usize, m: String| Error::parse(dpath, Location::Byte((base + at) as u64), m);
    let int = |keys: &[&str]| -> Result<i64> {
        match h.get_any(keys) {
            None => Ok(0),
            Some((v, l)) => v
                .trim()
                .parse::<i64>()
                .ok()
                .filter(|&x| x >= -1)
                .ok_or_else(|| {
                    Error::parse(
                        dpath,
                        Location::Line(l),
                        format!(
                            "{}: {} is not an integer >= -1",
                            keys[0],
                            crate::base::text::q(v)
                        ),
                    )
                }),
        }
    };
    let ls = int(&["line skip", "lineskip"])?.max(0) as usize;
    let bs = int(&["byte skip", "byteskip"])?;
    let start = skip_lines(data, ls).ok_or_else(|| {
        perr(
            data.len(),
            format!("line skip {ls}: the data have fewer lines"),
        )
    })?;
    let data = &data[start..];
    let nbytes = total
        .checked_mul(ty.size())
        .ok_or_else(|| perr(0, "the data size overflows".into()))?;
    let to_f32 = |b: &[u8]| decode_f32(b, ty, big);
    match enc {
        Encoding::Raw => {
            let off = if bs == -1 {
                data.len().checked_sub(nbytes)
            } else {
                Some(bs as usize)
            };
            let b = off.and_then(|o| data.get(o..o.checked_add(nbytes)?)).ok_or_else(|| {
                perr(start, format!("truncated data: {total} values of {} bytes need {nbytes} bytes (after byte skip {bs}), the data have {}", ty.size(), data.len()))
            })?;
            Ok(to_f32(b))
        }
        Encoding::Gzip => {
            if bs < 0 {
                return Err(perr(
                    start,
                    "byte skip -1 is only allowed with raw encoding".into(),
                ));
            }
            let want = nbytes
                .checked_add(bs as usize)
                .ok_or_else(|| perr(start, "the data size overflows".into()))?;
            if want as u128 > data.len() as u128 * 1032 + 64 {
                return Err(perr(
                    start,
                    format!("the header needs {want} bytes after decompression, more than {} bytes of gzip data can hold", data.len()),
                ));
            }
            let mut out = Vec::with_capacity(want);
            flate2::read::MultiGzDecoder::new(data)
                .take(want as u64)
                .read_to_end(&mut out)
                .map_err(|e| perr(start, format!("corrupt gzip data ({e})")))?;
            let b = out.get(bs as usize..want).ok_or_else(|| {
                perr(start, format!("truncated data: {total} values need {nbytes} bytes after decompression (byte skip {bs}), the gzip stream holds {}", out.len()))
            })?;
            Ok(to_f32(b))
        }
        Encoding::Ascii | Encoding::Hex => {
            if bs < 0 {
                return Err(perr(
                    start,
                    "byte skip -1 is only allowed with raw encoding".into(),
                ));
            }
            let text = data.get(bs as usize..).unwrap_or(&[]);
            let text = std::str::from_utf8(text).map_err(|e| {
                perr(
                    start + bs as usize + e.valid_up_to(),
                    "data are not ASCII text".into(),
                )
            })?;
            if enc == Encoding::Hex {
                let digits: Vec<u8> = text.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
                if digits.len() < 2 * nbytes {
                    return Err(perr(
                        start,
                        format!(
                            "truncated data: {nbytes} bytes need {} hex digits, found {}",
                            2 * nbytes,
                            digits.len()
                        ),
                    ));
                }
                let mut b = Vec::with_capacity(nbytes);
                for (i, p) in digits[..2 * nbytes].chunks_exact(2).enumerate() {
                    let s = std::str::from_utf8(p)
                        .ok()
                        .and_then(|s| u8::from_str_radix(s, 16).ok());
                    b.push(s.ok_or_else(|| {
                        perr(start, format!("hex byte {i} is not two hex digits"))
                    })?);
                }
                return Ok(to_f32(&b));
            }
            if total > text.len() / 2 + 1 {
                return Err(perr(
                    start,
                    format!(
                        "truncated data: {total} ASCII values claimed, the data have {} bytes",
                        text.len()
                    ),
                ));
            }
            let mut v = Vec::with_capacity(total);
            for (i, tok) in text
                .split(|c: char| c.is_whitespace() || c == ',')
                .filter(|t| !t.is_empty())
                .take(total)
                .enumerate()
            {
                let x: f64 = tok.parse().map_err(|_| {
                    perr(
                        start,
                        format!(
                            "ASCII value {i} is {}, not a number",
                            crate::base::text::q(tok)
                        ),
                    )
                })?;
                v.push(x as f32);
            }
            if v.len() < total {
                return Err(perr(
                    start,
                    format!(
                        "truncated data: {total} ASCII values claimed, found {}",
                        v.len()
                    ),
                ));
            }
            Ok(v)
        }
    }
}
