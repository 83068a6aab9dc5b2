//! Decoding of VTK XML `DataArray` elements: `format="ascii"`, `"binary"` (base64, inline) and
//! `"appended"` (raw or base64 `AppendedData`), uncompressed or compressed in blocks by one of
//! VTK's three compressors: `vtkZLibDataCompressor` (zlib streams), `vtkLZ4DataCompressor` (LZ4
//! blocks without a frame, as `LZ4_compress_default` writes them) and `vtkLZMADataCompressor`
//! (one `.xz` stream per block, as `lzma_easy_encoder` writes them; meshio writes the same).
//! Every block is decoded into a buffer of exactly the size its header states, never more.

use std::borrow::Cow;
use std::path::Path;

use roxmltree::Node;

use super::binary::{self, B64Reader, Scalar};
use crate::{Error, Location, Result};

/// The `AppendedData` section of a file.
#[derive(Clone, Copy)]
pub(crate) enum Appended<'a> {
    /// The file has none.
    None,
    /// Raw bytes following the `_`.
    Raw(&'a [u8]),
    /// Base64 text following the `_`.
    Base64(&'a [u8]),
}

/// The `compressor` attribute of a `<VTKFile>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Compressor {
    /// No attribute (or an empty one): arrays are one header word and the bytes.
    None,
    /// `vtkZLibDataCompressor`: every block is a zlib stream.
    Zlib,
    /// `vtkLZ4DataCompressor`: every block is a raw LZ4 block (no frame header).
    Lz4,
    /// `vtkLZMADataCompressor`: every block is a complete `.xz` stream.
    Lzma,
}

impl Compressor {
    /// VTK's name of the compressor.
    fn name(self) -> &'static str {
        match self {
            Compressor::None => "none",
            Compressor::Zlib => "zlib",
            Compressor::Lz4 => "LZ4",
            Compressor::Lzma => "LZMA",
        }
    }

    /// The largest number of bytes one compressed byte can decode to, plus a constant: what
    /// the format can produce at best (deflate: 1032; LZ4: 255 per length byte; `.xz`: no hard
    /// limit, since a repeated 273-byte match costs a small fraction of a bit once the range
    /// coder has adapted; `xz -9` turns 1 GiB of zeros into about 150 KiB, 7000:1, so 32768
    /// leaves room). A header claiming more than this is refused before anything is decoded;
    /// what is then allocated is what the header claims, charged to the memory budget.
    fn max_ratio(self) -> u128 {
        match self {
            Compressor::None => 1,
            Compressor::Zlib => 1032,
            Compressor::Lz4 => 256,
            Compressor::Lzma => 32768,
        }
    }
}

/// File-wide settings needed to decode arrays, and the file-wide decoding budget.
///
/// Every binary array is charged before it is decoded: its decoded bytes against the file's
/// size times the compressor's largest expansion ([`Compressor::max_ratio`]; uncompressed data
/// cannot exceed the file), and the `f64` values it becomes against the memory budget, summed
/// over the whole file. Two arrays may not start at the same appended offset. So a small file whose arrays
/// all point at one zlib bomb fails at once instead of inflating it again and again.
pub(crate) struct Ctx<'a> {
    pub(crate) path: &'a Path,
    pub(crate) big_endian: bool,
    pub(crate) header_u64: bool,
    pub(crate) compressor: Compressor,
    pub(crate) appended: Appended<'a>,
    /// Most decoded bytes the whole file may yield.
    decode_limit: u128,
    /// Decoded bytes and `f64` bytes charged so far.
    charged: std::cell::Cell<(u128, u128)>,
    /// Appended offsets used so far.
    offsets: std::cell::RefCell<std::collections::HashSet<usize>>,
}

impl Ctx<'_> {
    /// Charge an array of `bytes` decoded bytes holding values of `ty` (see the type docs).
    fn charge(&self, bytes: usize, ty: Scalar) -> std::result::Result<(), String> {
        let (d, w) = self.charged.get();
        let d = d + bytes as u128;
        let w = w + (bytes / ty.size()) as u128 * 8;
        if d > self.decode_limit {
            return Err(format!(
                "the arrays of this file decode to more than {} bytes, more than its {} bytes can hold",
                self.decode_limit,
                (self.decode_limit - 65536) / self.compressor.max_ratio()
            ));
        }
        crate::base::budget::check(|| "the arrays of this file as 64-bit values".into(), w)
            .map_err(|e| e.to_string())?;
        self.charged.set((d, w));
        Ok(())
    }
}

impl<'a> Ctx<'a> {
    /// The decoding context a `<VTKFile>` root declares (byte order, header type, compressor,
    /// appended data), shared by the `.vtu` and `.vti` readers. `appended` is the raw tail of
    /// the file after `<AppendedData ...>_`, split off before XML parsing.
    pub(crate) fn from_root(
        path: &'a Path,
        root: Node,
        appended: Option<&'a [u8]>,
        file_len: usize,
    ) -> Result<Ctx<'a>> {
        let vtk_err = |m: String| Error::parse(path, Location::Element("VTKFile".into()), m);
        let big_endian = match root.attribute("byte_order") {
            None | Some("LittleEndian") => false,
            Some("BigEndian") => true,
            Some(o) => {
                return Err(vtk_err(format!(
                    "byte_order {}; expected LittleEndian or BigEndian",
                    crate::base::text::q(o)
                )))
            }
        };
        let header_u64 = match root.attribute("header_type") {
            None | Some("UInt32") => false,
            Some("UInt64") => true,
            Some(h) => {
                return Err(vtk_err(format!(
                    "header_type {}; expected UInt32 or UInt64",
                    crate::base::text::q(h)
                )))
            }
        };
        let compressor = match root.attribute("compressor") {
            None | Some("") => Compressor::None,
            Some("vtkZLibDataCompressor") => Compressor::Zlib,
            Some("vtkLZ4DataCompressor") => Compressor::Lz4,
            Some("vtkLZMADataCompressor") => Compressor::Lzma,
            Some(c) => {
                return Err(vtk_err(format!(
                    "compressor {} is not supported; expected vtkZLibDataCompressor, vtkLZ4DataCompressor or vtkLZMADataCompressor (or none)",
                    crate::base::text::q(c)
                )))
            }
        };
        let appended = match appended {
            None => Appended::None,
            Some(data) => {
                let node = root.children().find(|n| n.has_tag_name("AppendedData"));
                match node.and_then(|n| n.attribute("encoding")).unwrap_or("raw") {
                    "raw" => Appended::Raw(data),
                    "base64" => {
                        let end = super::text::find(data, b"</AppendedData>").unwrap_or(data.len());
                        Appended::Base64(data.get(..end).unwrap_or(data))
                    }
                    e => {
                        return Err(Error::parse(
                            path,
                            Location::Element("AppendedData".into()),
                            format!(
                                "encoding {}; expected raw or base64",
                                crate::base::text::q(e)
                            ),
                        ))
                    }
                }
            }
        };
        Ok(Ctx {
            path,
            big_endian,
            header_u64,
            compressor,
            appended,
            decode_limit: file_len as u128 * compressor.max_ratio() + 65536,
            charged: std::cell::Cell::new((0, 0)),
            offsets: std::cell::RefCell::new(std::collections::HashSet::new()),
        })
    }
}

/// What an array must hold: one of `counts` values; `desc` explains it in messages.
pub(crate) struct Expect<'s> {
    pub(crate) counts: &'s [usize],
    pub(crate) desc: &'s str,
}

impl Expect<'_> {
    fn check(&self, n: usize) -> std::result::Result<(), String> {
        // No counts: any length.
        if self.counts.is_empty() || self.counts.contains(&n) {
            Ok(())
        } else {
            Err(format!("holds {n} values, expected {}", self.desc))
        }
    }
}

/// The element type of an array, `None` for types that are not numeric (String, Bit, …).
pub(crate) fn array_type(node: Node) -> Option<Scalar> {
    node.attribute("type").and_then(Scalar::from_vtk_xml)
}

/// The element's text (all text children, concatenated).
fn text_of<'a>(node: Node<'a, '_>) -> Cow<'a, str> {
    let mut parts = node
        .children()
        .filter(|c| c.is_text())
        .filter_map(|c| c.text());
    let first = parts.next().unwrap_or("");
    match parts.next() {
        None => Cow::Borrowed(first),
        Some(second) => {
            let mut s = String::from(first);
            s.push_str(second);
            parts.for_each(|p| s.push_str(p));
            Cow::Owned(s)
        }
    }
}

/// Reads a numeric array as `f64`.
pub(crate) fn read_f64(ctx: &Ctx, node: Node, loc: &str, exp: &Expect) -> Result<Vec<f64>> {
    let e = |m: String| Error::parse(ctx.path, Location::Element(loc.to_string()), m);
    let ty = numeric_type(node).map_err(e)?;
    if is_ascii(node) {
        let text = text_of(node);
        let mut v = Vec::new();
        for (i, t) in text.split_ascii_whitespace().enumerate() {
            v.push(t.parse::<f64>().map_err(|_| {
                e(format!(
                    "value {i} is {}, not a number",
                    crate::base::text::q(t)
                ))
            })?);
        }
        exp.check(v.len()).map_err(e)?;
        Ok(v)
    } else {
        let b = payload(ctx, node, ty, exp).map_err(e)?;
        Ok(binary::decode_f64(&b, ty, ctx.big_endian))
    }
}

/// Reads an integer array as `i64`.
pub(crate) fn read_i64(ctx: &Ctx, node: Node, loc: &str, exp: &Expect) -> Result<Vec<i64>> {
    let e = |m: String| Error::parse(ctx.path, Location::Element(loc.to_string()), m);
    let ty = numeric_type(node).map_err(e)?;
    if ty.is_float() {
        return Err(e(format!(
            "type {} is not an integer type",
            crate::base::text::q(node.attribute("type").unwrap_or(""))
        )));
    }
    if is_ascii(node) {
        let text = text_of(node);
        let mut v = Vec::new();
        for (i, t) in text.split_ascii_whitespace().enumerate() {
            v.push(t.parse::<i64>().map_err(|_| {
                e(format!(
                    "value {i} is {}, not an integer",
                    crate::base::text::q(t)
                ))
            })?);
        }
        exp.check(v.len()).map_err(e)?;
        Ok(v)
    } else {
        let b = payload(ctx, node, ty, exp).map_err(e)?;
        binary::decode_i64(&b, ty, ctx.big_endian).map_err(|i| {
            e(format!(
                "value {i} is larger than the largest 64-bit signed integer"
            ))
        })
    }
}

/// Reads an integer array of any length (its length is checked by the caller against other
/// arrays; the decoded bytes are charged to the file's budget as always).
/// A `<Points>` array: `n_points` × 3 coordinates, flat.
pub(crate) fn read_points(ctx: &Ctx, node: Node, loc: &str, n_points: usize) -> Result<Vec<f64>> {
    let n = super::mul(n_points, 3, "NumberOfPoints")
        .map_err(|m| Error::parse(ctx.path, Location::Element(loc.to_string()), m))?;
    let desc = format!("{n} (NumberOfPoints {n_points} × 3)");
    read_f64(
        ctx,
        node,
        loc,
        &Expect {
            counts: &[n],
            desc: &desc,
        },
    )
}

/// A cell list's `offsets`: `n_cells` ends, or `n_cells + 1` starting with 0 (VTK 9's
/// `vtkCellArray`, whose leading 0 is dropped here); `count_name` is the attribute giving
/// `n_cells` (for the message).
pub(crate) fn read_offsets(
    ctx: &Ctx,
    node: Node,
    loc: &str,
    n_cells: usize,
    count_name: &str,
) -> Result<Vec<i64>> {
    let n1 = n_cells.saturating_add(1);
    let desc = format!("{n_cells} ({count_name}) or {n1}");
    let mut offsets = read_i64(
        ctx,
        node,
        loc,
        &Expect {
            counts: &[n_cells, n1],
            desc: &desc,
        },
    )?;
    if offsets.len() > n_cells {
        if offsets.first() != Some(&0) {
            return Err(Error::parse(
                ctx.path,
                Location::Element(loc.to_string()),
                format!("{} offsets given but the first is not 0", offsets.len()),
            ));
        }
        offsets.remove(0);
    }
    Ok(offsets)
}

pub(crate) fn read_i64_any(ctx: &Ctx, node: Node, loc: &str, _what: &str) -> Result<Vec<i64>> {
    read_i64(
        ctx,
        node,
        loc,
        &Expect {
            counts: &[],
            desc: "any number",
        },
    )
}

fn numeric_type(node: Node) -> std::result::Result<Scalar, String> {
    match node.attribute("type") {
        None => Err("DataArray has no type attribute".into()),
        Some(t) => Scalar::from_vtk_xml(t).ok_or_else(|| {
            format!(
                "unknown data type {}; expected Int8, UInt8, Int16, UInt16, Int32, UInt32, \
                 Int64, UInt64, Float32 or Float64",
                crate::base::text::q(t)
            )
        }),
    }
}

fn is_ascii(node: Node) -> bool {
    !matches!(node.attribute("format"), Some(f) if f != "ascii")
}

/// Where the bytes of a binary array come from.
enum Source<'a> {
    Raw(&'a [u8]),
    B64(B64Reader<'a>),
}

impl<'a> Source<'a> {
    fn max_remaining(&self) -> usize {
        match self {
            Source::Raw(b) => b.len(),
            Source::B64(r) => r.max_remaining(),
        }
    }

    fn take(&mut self, n: usize) -> std::result::Result<Cow<'a, [u8]>, String> {
        match self {
            Source::Raw(b) => match (b.get(..n), b.get(n..)) {
                (Some(head), Some(tail)) => {
                    *b = tail;
                    Ok(Cow::Borrowed(head))
                }
                _ => Err(format!(
                    "needs {n} more bytes but only {} are present",
                    b.len()
                )),
            },
            Source::B64(r) => r.take(n).map(Cow::Owned),
        }
    }
}

/// The decoded bytes of a `binary` or `appended` array, checked against `exp`.
/// Raw appended data comes back borrowed from the file; everything decoded, owned.
fn payload<'c>(
    ctx: &Ctx<'c>,
    node: Node,
    ty: Scalar,
    exp: &Expect,
) -> std::result::Result<Cow<'c, [u8]>, String> {
    let format = node.attribute("format").unwrap_or("ascii");
    let mut src = match format {
        "binary" => {
            let text = text_of(node);
            let mut src = Source::B64(B64Reader::new(text.as_bytes()));
            return decode_blocks(&mut src, ctx, ty, exp).map(|c| Cow::Owned(c.into_owned()));
        }
        "appended" => {
            let off = node
                .attribute("offset")
                .ok_or("format=\"appended\" but no offset attribute")?;
            let off: usize = off.trim().parse().map_err(|_| {
                format!(
                    "offset {} is not a non-negative integer",
                    crate::base::text::q(off)
                )
            })?;
            {
                let mut used = ctx.offsets.borrow_mut();
                super::work::step();
                if !used.insert(off) {
                    return Err(format!(
                        "offset {off} is used by another array too; every array needs its own data"
                    ));
                }
            }
            let (data, enc) = match ctx.appended {
                Appended::None => {
                    return Err("format=\"appended\" but the file has no AppendedData".into())
                }
                Appended::Raw(d) => (d, "raw"),
                Appended::Base64(d) => (d, "base64"),
            };
            let Some(tail) = data.get(off..) else {
                return Err(format!(
                    "offset {off} is past the end of the AppendedData ({} bytes)",
                    data.len()
                ));
            };
            if enc == "raw" {
                Source::Raw(tail)
            } else {
                Source::B64(B64Reader::new(tail))
            }
        }
        other => {
            return Err(format!(
                "unknown format {}; expected ascii, binary or appended",
                crate::base::text::q(other)
            ))
        }
    };
    decode_blocks(&mut src, ctx, ty, exp)
}

fn decode_blocks<'a>(
    src: &mut Source<'a>,
    ctx: &Ctx,
    ty: Scalar,
    exp: &Expect,
) -> std::result::Result<Cow<'a, [u8]>, String> {
    let hs = if ctx.header_u64 { 8 } else { 4 };
    let header = |src: &mut Source, what: &str| -> std::result::Result<usize, String> {
        let b = src
            .take(hs)
            .map_err(|e| format!("reading the {what} in the header: {e}"))?;
        usize::try_from(binary::read_uint(&b, ctx.big_endian))
            .map_err(|_| format!("the {what} in the header is too large"))
    };
    let check_bytes = |nbytes: usize| -> std::result::Result<(), String> {
        if !nbytes.is_multiple_of(ty.size()) {
            return Err(format!(
                "holds {nbytes} bytes, not a whole number of {}-byte values",
                ty.size()
            ));
        }
        exp.check(nbytes / ty.size())
    };
    let comp = ctx.compressor;
    let name = comp.name();
    if comp == Compressor::None {
        let n = header(src, "byte count")?;
        check_bytes(n)?;
        if n > src.max_remaining() {
            return Err(format!(
                "the header claims {n} bytes but at most {} are present",
                src.max_remaining()
            ));
        }
        ctx.charge(n, ty)?;
        // Raw appended data is borrowed from the file, not copied.
        return src.take(n);
    }
    let nblocks = header(src, "number of blocks")?;
    let block = header(src, "block size")?;
    let last = header(src, "last block size")?;
    if nblocks.saturating_mul(hs) > src.max_remaining() {
        return Err(format!(
            "the header claims {nblocks} {name} blocks, more than the data can hold"
        ));
    }
    let mut csizes = Vec::with_capacity(nblocks);
    for _ in 0..nblocks {
        csizes.push(header(src, "compressed block size")?);
    }
    let last_size = if last == 0 { block } else { last };
    let total_u = match nblocks {
        0 => Some(0),
        n => (n - 1)
            .checked_mul(block)
            .and_then(|s| s.checked_add(last_size)),
    }
    .ok_or("the uncompressed size in the header is too large")?;
    check_bytes(total_u)?;
    let total_c = csizes
        .iter()
        .try_fold(0usize, |a, &c| a.checked_add(c))
        .ok_or("the compressed sizes in the header are too large")?;
    if total_c > src.max_remaining() {
        return Err(format!(
            "the {name} blocks need {total_c} bytes but at most {} are present",
            src.max_remaining()
        ));
    }
    if total_u as u128 > total_c as u128 * comp.max_ratio() + 64 * nblocks as u128 {
        return Err(format!(
            "the header claims {total_u} uncompressed bytes from {total_c} compressed bytes, more than {name} can produce"
        ));
    }
    ctx.charge(total_u, ty)?;
    // The blocks are independent: their compressed bytes are gathered in order, then
    // decoded in parallel, each into its own part of the output (exactly the size the header
    // gives it). The first failing block in file order is the one reported.
    let mut cdata = Vec::with_capacity(nblocks);
    for (i, &cs) in csizes.iter().enumerate() {
        cdata.push(src.take(cs).map_err(|e| format!("{name} block {i}: {e}"))?);
    }
    let mut out = vec![0u8; total_u];
    let mut parts: Vec<&mut [u8]> = Vec::with_capacity(nblocks);
    let mut rest: &mut [u8] = &mut out;
    for i in 0..nblocks {
        let n = if i + 1 == nblocks { last_size } else { block };
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(n);
        parts.push(head);
        rest = tail;
    }
    let decode = |c: &[u8], o: &mut [u8]| match comp {
        Compressor::Lz4 => binary::lz4_into(c, o),
        Compressor::Lzma => binary::xz_into(c, o),
        Compressor::Zlib | Compressor::None => binary::inflate_into(c, o),
    };
    use rayon::prelude::*;
    let results: Vec<std::result::Result<(), String>> = parts
        .into_par_iter()
        .zip(cdata.par_iter())
        .map(|(o, c)| decode(c, o))
        .collect();
    if let Some((i, e)) = results
        .into_iter()
        .enumerate()
        .find_map(|(i, r)| r.err().map(|e| (i, e)))
    {
        return Err(format!("{name} block {i}: {e}"));
    }
    Ok(Cow::Owned(out))
}
