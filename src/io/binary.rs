//! Helpers shared by the binary parts of the readers and writers: scalar types and their
//! decoding, a streaming base64 decoder, bounded zlib inflation and atomic file writes.

use std::io::{Read, Write};
use std::path::Path;

use crate::{Error, Result};

/// A numeric element type of a binary array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Scalar {
    /// Size of one value in bytes.
    pub(crate) fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }

    /// The type named by a VTK XML `type=` attribute (`Int8` … `Float64`).
    pub(crate) fn from_vtk_xml(name: &str) -> Option<Scalar> {
        Some(match name {
            "Int8" | "Char" => Scalar::I8,
            "UInt8" | "UChar" => Scalar::U8,
            "Int16" => Scalar::I16,
            "UInt16" => Scalar::U16,
            "Int32" => Scalar::I32,
            "UInt32" => Scalar::U32,
            "Int64" => Scalar::I64,
            "UInt64" => Scalar::U64,
            "Float32" => Scalar::F32,
            "Float64" => Scalar::F64,
            _ => return None,
        })
    }

    /// The type named in a legacy VTK file (`float`, `unsigned_char`, `vtktypeint64`, …;
    /// case-insensitive). `long`/`unsigned_long` are 8 bytes (VTK's writer on 64-bit
    /// Linux); `vtkIdType` is 4 bytes, as VTK's legacy writer stores it (it converts ids to
    /// `int`).
    pub(crate) fn from_vtk_legacy(name: &str) -> Option<Scalar> {
        Some(match name.to_ascii_lowercase().as_str() {
            "char" | "vtktypeint8" | "signed_char" => Scalar::I8,
            "unsigned_char" | "vtktypeuint8" => Scalar::U8,
            "short" | "vtktypeint16" => Scalar::I16,
            "unsigned_short" | "vtktypeuint16" => Scalar::U16,
            "int" | "vtktypeint32" | "vtkidtype" => Scalar::I32,
            "unsigned_int" | "vtktypeuint32" => Scalar::U32,
            "long" | "vtktypeint64" | "long_long" => Scalar::I64,
            "unsigned_long" | "vtktypeuint64" | "unsigned_long_long" => Scalar::U64,
            "float" | "vtktypefloat32" => Scalar::F32,
            "double" | "vtktypefloat64" => Scalar::F64,
            _ => return None,
        })
    }

    /// The type named in a NRRD header (`int8` … `double`, and every C spelling: `signed
    /// char`, `uchar`, `short int`, `unsigned long long`, …; case-insensitive).
    pub(crate) fn from_nrrd(t: &str) -> Option<Scalar> {
        let t = t.trim().to_ascii_lowercase();
        Some(match t.as_str() {
            "signed char" | "int8" | "int8_t" => Scalar::I8,
            "uchar" | "unsigned char" | "uint8" | "uint8_t" => Scalar::U8,
            "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
                Scalar::I16
            }
            "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => {
                Scalar::U16
            }
            "int" | "signed int" | "int32" | "int32_t" => Scalar::I32,
            "uint" | "unsigned int" | "uint32" | "uint32_t" => Scalar::U32,
            "longlong"
            | "long long"
            | "long long int"
            | "signed long long"
            | "signed long long int"
            | "int64"
            | "int64_t" => Scalar::I64,
            "ulonglong"
            | "unsigned long long"
            | "unsigned long long int"
            | "uint64"
            | "uint64_t" => Scalar::U64,
            "float" => Scalar::F32,
            "double" => Scalar::F64,
            _ => return None,
        })
    }

    /// Whether this is a floating-point type.
    pub(crate) fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }
}

/// Reads the first `N` bytes of `b` as an array (callers pass slices of length `N`).
fn arr<const N: usize>(b: &[u8]) -> [u8; N] {
    let mut a = [0u8; N];
    for (d, s) in a.iter_mut().zip(b) {
        *d = *s;
    }
    a
}

/// Decodes one value of type `ty` from `b` (`b.len() == ty.size()`) as `f64`.
pub(crate) fn value_f64(b: &[u8], ty: Scalar, big: bool) -> f64 {
    macro_rules! conv {
        ($t:ty, $n:literal) => {{
            let a = arr::<$n>(b);
            (if big {
                <$t>::from_be_bytes(a)
            } else {
                <$t>::from_le_bytes(a)
            }) as f64
        }};
    }
    match ty {
        Scalar::I8 => conv!(i8, 1),
        Scalar::U8 => conv!(u8, 1),
        Scalar::I16 => conv!(i16, 2),
        Scalar::U16 => conv!(u16, 2),
        Scalar::I32 => conv!(i32, 4),
        Scalar::U32 => conv!(u32, 4),
        Scalar::I64 => conv!(i64, 8),
        Scalar::U64 => conv!(u64, 8),
        Scalar::F32 => conv!(f32, 4),
        Scalar::F64 => conv!(f64, 8),
    }
}

/// Arrays of at least this many bytes are decoded in parallel.
const PARALLEL_BYTES: usize = 1 << 20;

/// `f` applied to every `N`-byte value of `bytes` (a trailing partial value is ignored), in
/// parallel for large buffers; one loop per element type and byte order, so the conversion
/// is not matched per value.
fn map_values<const N: usize, T: Send>(bytes: &[u8], f: impl Fn([u8; N]) -> T + Sync) -> Vec<T> {
    use rayon::prelude::*;
    if bytes.len() >= PARALLEL_BYTES {
        bytes
            .par_chunks_exact(N)
            .with_min_len(1 << 14)
            .map(|c| f(arr::<N>(c)))
            .collect()
    } else {
        bytes.chunks_exact(N).map(|c| f(arr::<N>(c))).collect()
    }
}

/// Every value of `bytes` (of type `ty`, byte order `big`) converted by `$conv` from the
/// native value (`$v` bound to it).
macro_rules! decode_all {
    ($bytes:expr, $ty:expr, $big:expr, |$v:ident| $conv:expr) => {{
        macro_rules! one {
            ($t:ty, $n:literal) => {
                if $big {
                    map_values::<$n, _>($bytes, |a| {
                        let $v = <$t>::from_be_bytes(a);
                        $conv
                    })
                } else {
                    map_values::<$n, _>($bytes, |a| {
                        let $v = <$t>::from_le_bytes(a);
                        $conv
                    })
                }
            };
        }
        match $ty {
            Scalar::I8 => one!(i8, 1),
            Scalar::U8 => one!(u8, 1),
            Scalar::I16 => one!(i16, 2),
            Scalar::U16 => one!(u16, 2),
            Scalar::I32 => one!(i32, 4),
            Scalar::U32 => one!(u32, 4),
            Scalar::I64 => one!(i64, 8),
            Scalar::U64 => one!(u64, 8),
            Scalar::F32 => one!(f32, 4),
            Scalar::F64 => one!(f64, 8),
        }
    }};
}

/// Decodes a whole buffer of values as `f64` (a trailing partial value is ignored; callers
/// check the length first).
pub(crate) fn decode_f64(bytes: &[u8], ty: Scalar, big: bool) -> Vec<f64> {
    decode_all!(bytes, ty, big, |v| v as f64)
}

/// Decodes a whole buffer of values as `f32` (each value decoded to `f64` exactly, then
/// rounded once).
pub(crate) fn decode_f32(bytes: &[u8], ty: Scalar, big: bool) -> Vec<f32> {
    decode_all!(bytes, ty, big, |v| v as f64 as f32)
}

/// Decodes a whole buffer of integer values. `Err(i)` gives the index of the first value that
/// is not an integer representable as `i64` (a float type: value 0).
pub(crate) fn decode_i64(
    bytes: &[u8],
    ty: Scalar,
    big: bool,
) -> std::result::Result<Vec<i64>, usize> {
    match ty {
        Scalar::F32 | Scalar::F64 => {
            if bytes.len() >= ty.size() {
                Err(0)
            } else {
                Ok(Vec::new())
            }
        }
        Scalar::U64 => {
            // The one type with values that do not fit: -1 marks them, then the first is
            // found (a real -1 cannot come from an unsigned value).
            let v: Vec<i64> = if big {
                map_values::<8, _>(bytes, |a| {
                    i64::try_from(u64::from_be_bytes(a)).unwrap_or(-1)
                })
            } else {
                map_values::<8, _>(bytes, |a| {
                    i64::try_from(u64::from_le_bytes(a)).unwrap_or(-1)
                })
            };
            match v.iter().position(|&x| x < 0) {
                Some(i) => Err(i),
                None => Ok(v),
            }
        }
        _ => Ok(decode_all!(bytes, ty, big, |x| x as i64)),
    }
}

/// Reads an unsigned header integer of 4 or 8 bytes.
pub(crate) fn read_uint(b: &[u8], big: bool) -> u64 {
    if b.len() == 8 {
        let a = arr::<8>(b);
        if big {
            u64::from_be_bytes(a)
        } else {
            u64::from_le_bytes(a)
        }
    } else {
        let a = arr::<4>(b);
        u64::from(if big {
            u32::from_be_bytes(a)
        } else {
            u32::from_le_bytes(a)
        })
    }
}

const fn b64_value(c: u8) -> Option<u8> {
    match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    }
}

/// The characters of the base64 alphabet (no padding, no whitespace).
const B64_PLAIN: [bool; 256] = {
    let mut t = [false; 256];
    let mut c = 0;
    while c < 256 {
        t[c] = b64_value(c as u8).is_some();
        c += 1;
    }
    t
};

/// A base64 decoder that hands out bytes on demand. Padding (`=`) ends a group, after which
/// decoding goes on with a fresh group: this reads both one stream and a concatenation of
/// separately encoded streams (VTK and meshio encode the block header and the data apart).
/// ASCII whitespace is skipped.
pub(crate) struct B64Reader<'a> {
    text: &'a [u8],
    pos: usize,
    pending: [u8; 3],
    pend_start: usize,
    pend_end: usize,
}

impl<'a> B64Reader<'a> {
    pub(crate) fn new(text: &'a [u8]) -> Self {
        B64Reader {
            text,
            pos: 0,
            pending: [0; 3],
            pend_start: 0,
            pend_end: 0,
        }
    }

    /// An upper bound on the number of bytes still obtainable.
    pub(crate) fn max_remaining(&self) -> usize {
        (self.text.len() - self.pos.min(self.text.len())) / 4 * 3
            + 3
            + (self.pend_end - self.pend_start)
    }

    /// Decodes the next group of 4 characters into `pending`.
    fn next_group(&mut self) -> std::result::Result<(), String> {
        let mut vals = [0u8; 4];
        let mut n = 0;
        let mut pad = 0;
        while n < 4 {
            let Some(&c) = self.text.get(self.pos) else {
                return Err(if n == 0 {
                    "base64 data ends too early".to_string()
                } else {
                    format!(
                        "base64 data ends inside a group of 4 characters at character {}",
                        self.pos
                    )
                });
            };
            if c.is_ascii_whitespace() {
                self.pos += 1;
                continue;
            }
            if c == b'=' {
                if n < 2 {
                    return Err(format!(
                        "misplaced base64 padding '=' at character {}",
                        self.pos
                    ));
                }
                pad += 1;
            } else if pad > 0 {
                return Err(format!(
                    "base64 character after padding at character {}",
                    self.pos
                ));
            } else if let Some(v) = b64_value(c) {
                if let Some(slot) = vals.get_mut(n) {
                    *slot = v;
                }
            } else {
                return Err(format!(
                    "invalid base64 character {:?} at character {}",
                    char::from(c),
                    self.pos
                ));
            }
            n += 1;
            self.pos += 1;
        }
        let w = (u32::from(vals[0]) << 18)
            | (u32::from(vals[1]) << 12)
            | (u32::from(vals[2]) << 6)
            | u32::from(vals[3]);
        self.pending = [(w >> 16) as u8, (w >> 8) as u8, w as u8];
        self.pend_start = 0;
        self.pend_end = 3 - pad;
        Ok(())
    }

    /// Fast path: decodes the longest run of whole 4-character groups without whitespace or
    /// padding (at most `want` bytes) straight into `out` with the `base64` crate. Returns
    /// false when there is no such run or it does not decode (then the group-by-group path
    /// runs and reports the position of the fault).
    fn bulk(&mut self, want: usize, out: &mut Vec<u8>) -> bool {
        use base64::Engine;
        let rest = self.text.get(self.pos..).unwrap_or(&[]);
        let lim = rest.len().min(want / 3 * 4);
        let run = rest[..lim]
            .iter()
            .position(|&c| !B64_PLAIN[c as usize])
            .unwrap_or(lim)
            / 4
            * 4;
        if run == 0 {
            return false;
        }
        let start = out.len();
        out.resize(start + run / 4 * 3, 0);
        match base64::engine::general_purpose::STANDARD
            .decode_slice(&rest[..run], &mut out[start..])
        {
            Ok(k) if k == run / 4 * 3 => {
                self.pos += run;
                true
            }
            _ => {
                out.truncate(start);
                false
            }
        }
    }

    /// Decodes exactly `n` more bytes.
    pub(crate) fn take(&mut self, n: usize) -> std::result::Result<Vec<u8>, String> {
        if n > self.max_remaining() {
            return Err(format!(
                "needs {n} bytes but the base64 data can hold at most {}",
                self.max_remaining()
            ));
        }
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            if self.pend_start == self.pend_end && self.bulk(n - out.len(), &mut out) {
                continue;
            }
            if self.pend_start == self.pend_end {
                self.next_group()?;
            }
            let want = n - out.len();
            let have = self.pend_end - self.pend_start;
            let k = want.min(have);
            out.extend_from_slice(
                self.pending
                    .get(self.pend_start..self.pend_start + k)
                    .unwrap_or(&[]),
            );
            self.pend_start += k;
        }
        Ok(out)
    }
}

/// Fills `out` from `r`; the number of bytes read (less than `out.len()` at the end of the
/// stream), then whether the stream had more.
fn read_exactly(mut r: impl Read, out: &mut [u8]) -> std::io::Result<(usize, bool)> {
    let mut n = 0;
    while n < out.len() {
        match r.read(&mut out[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    let mut one = [0u8; 1];
    let more = loop {
        match r.read(&mut one) {
            Ok(k) => break k > 0,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    };
    Ok((n, more))
}

/// The message for a block that decoded to `n` bytes (`more`: and had more) where the header
/// says `out_len`.
fn size_mismatch(what: &str, n: usize, more: bool, out_len: usize) -> Option<String> {
    if n < out_len {
        Some(format!(
            "{what} data decodes to {n} bytes, the header says {out_len}"
        ))
    } else if more {
        Some(format!(
            "{what} data decodes to more than {out_len} bytes, the header says {out_len}"
        ))
    } else {
        None
    }
}

/// Decodes one zlib stream that must fill `out` exactly (one block of
/// `vtkZLibDataCompressor`); the decoder never writes past `out` and stops one byte after it.
pub(crate) fn inflate_into(data: &[u8], out: &mut [u8]) -> std::result::Result<(), String> {
    let (n, more) = read_exactly(flate2::read::ZlibDecoder::new(data), out)
        .map_err(|e| format!("corrupt zlib data ({e})"))?;
    size_mismatch("zlib", n, more, out.len()).map_or(Ok(()), Err)
}

/// Decodes one raw LZ4 block (the block format, no frame: what `LZ4_compress_default` writes,
/// one per block of `vtkLZ4DataCompressor`) that must fill `out` exactly; the decoder never
/// writes past `out`.
pub(crate) fn lz4_into(data: &[u8], out: &mut [u8]) -> std::result::Result<(), String> {
    let n = lz4_flex::block::decompress_into(data, out)
        .map_err(|e| format!("corrupt LZ4 data ({e})"))?;
    size_mismatch("LZ4", n, false, out.len()).map_or(Ok(()), Err)
}

/// Most memory, in KiB, the `.xz` decoder may take for one block's LZMA2 dictionary: 256 MiB,
/// four times what `xz -9` (64 MiB dictionary) needs.
const XZ_MEM_LIMIT_KIB: u32 = 256 * 1024;

/// Decodes one `.xz` stream (one block of `vtkLZMADataCompressor`, or of meshio's
/// `compression="lzma"`) that must fill `out` exactly. Reading stops one byte after `out`,
/// so a stream that decodes to more is refused without decoding the rest; a dictionary
/// larger than 256 MiB is refused before it is allocated.
pub(crate) fn xz_into(data: &[u8], out: &mut [u8]) -> std::result::Result<(), String> {
    let dec = lzma_rust2::XzReader::new_mem_limit(data, false, XZ_MEM_LIMIT_KIB);
    let (n, more) = read_exactly(dec, out).map_err(|e| {
        format!(
            "corrupt LZMA (.xz) data ({})",
            crate::base::text::one_line(&e.to_string())
        )
    })?;
    size_mismatch("LZMA", n, more, out.len()).map_or(Ok(()), Err)
}

/// Compresses `data` as one zlib stream.
pub(crate) fn deflate(data: &[u8]) -> Vec<u8> {
    let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    // Writing into a Vec cannot fail.
    let _ = enc.write_all(data);
    enc.finish().unwrap_or_default()
}

/// Writes `bytes` to `path` through [`super::output::write_file`] (a temporary file with a
/// random name beside it, renamed when complete).
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    super::output::write_file(path, bytes)
}

/// Most bytes read from an input that is not a regular file (a pipe, a device): its size is
/// unknown before it is read.
pub const MAX_STREAM_INPUT: u64 = 2 << 30;

/// Reads a whole input named by the user (the mesh, grid or scene of a command line), of
/// format `format`: a regular file after checking its size against the memory budget;
/// anything else (a pipe, `/dev/stdin`, a device) only when its first
/// [`super::sniff::SNIFF_BYTES`] look like `format`, then up to [`MAX_STREAM_INPUT`] bytes or
/// the budget, whichever is smaller (so `/dev/zero` fails at once instead of filling
/// memory).
pub(crate) fn read_input(path: &Path, format: &super::sniff::Format) -> Result<Vec<u8>> {
    let f = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    let meta = f.metadata().map_err(|e| io_error(path, e))?;
    super::output::note_read_meta(path, &meta);
    if meta.is_dir() {
        return Err(not_a_file(path, "is a directory, not a file"));
    }
    if meta.is_file() {
        return read_regular(path, &f, meta.len());
    }
    let cap = MAX_STREAM_INPUT.min(crate::base::budget::max_memory());
    let mut v = Vec::new();
    (&f).take(super::sniff::SNIFF_BYTES as u64)
        .read_to_end(&mut v)
        .map_err(|e| io_error(path, e))?;
    if !v.is_empty() && !(format.looks)(&v) {
        return Err(not_a_file(
            path,
            &format!(
                "does not start like {} (expected {}); it is a {}, so only its first {} bytes were read",
                format.name,
                format.expected,
                file_kind(&meta),
                v.len()
            ),
        ));
    }
    (&f).take(cap + 1 - v.len() as u64)
        .read_to_end(&mut v)
        .map_err(|e| io_error(path, e))?;
    if v.len() as u64 > cap {
        return Err(Error::TooLarge(format!(
            "{} is not a regular file and holds more than {} bytes; save it to a file first",
            crate::base::text::show_path(path),
            cap
        )));
    }
    Ok(v)
}

/// Reads a whole file that another input names or implies (the other file of a TetGen
/// pair, a Medit `.sol`, an OBJ `mtllib`, a scene's surfaces, a depth image): it must be a
/// regular file, which is checked before it is opened (opening a FIFO without a writer
/// would wait for ever, a device would never end), and fit the memory budget.
pub(crate) fn read_companion(path: &Path) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| io_error(path, e))?;
    if !meta.is_file() {
        return Err(not_a_file(
            path,
            &format!(
                "is a {}, not a regular file (files named by another input must be regular files)",
                file_kind(&meta)
            ),
        ));
    }
    let f = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    let meta = f.metadata().map_err(|e| io_error(path, e))?;
    if !meta.is_file() {
        return Err(not_a_file(path, "was replaced while it was opened"));
    }
    super::output::note_read_meta(path, &meta);
    read_regular(path, &f, meta.len())
}

/// Reads the open regular file `f` of `len` bytes after checking `len` against the budget.
fn read_regular(path: &Path, mut f: &std::fs::File, len: u64) -> Result<Vec<u8>> {
    crate::base::budget::check(
        || {
            format!(
                "reading {} ({len} bytes)",
                crate::base::text::show_path(path)
            )
        },
        len as u128,
    )?;
    let mut v = Vec::with_capacity(len as usize);
    f.read_to_end(&mut v).map_err(|e| io_error(path, e))?;
    super::work::add(v.len() as u64);
    Ok(v)
}

fn io_error(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn not_a_file(path: &Path, message: &str) -> Error {
    Error::parse(path, crate::Location::None, message)
}

/// What a file that is not a regular file is, for messages.
fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "directory"
    } else if t.is_fifo() {
        "FIFO (pipe)"
    } else if t.is_char_device() {
        "character device"
    } else if t.is_block_device() {
        "block device"
    } else if t.is_socket() {
        "socket"
    } else {
        "special file"
    }
}

/// Formats an `f64` so that parsing it back gives the same bits (shortest round trip).
pub(crate) fn fmt_f64(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-5..1e16).contains(&a) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}
