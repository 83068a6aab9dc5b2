//! netCDF-3 files (CDF-1 "classic" and CDF-2 "64-bit offset") for the Exodus II reader.
//!
//! The header walk (`parse_header`) goes through the whole header once, following the netCDF classic format
//! specification (Unidata, "NetCDF File Format Specifications"): every count against the
//! bytes left in the file, every name (UTF-8, zero padding, unique among the dimensions,
//! the variables and each variable's attributes), type, dimension id and offset, and every
//! variable's data against the length of the file, in checked arithmetic; a bad header
//! gets a message with its byte offset. The walk keeps the dimensions and variables it
//! found, looked up by name in hash maps, and [`NcFile`] reads the data from their offsets
//! (big-endian values; a record variable's records `rec_size` bytes apart, `rec_size`
//! being the sum of the record variables' padded record sizes). Opening a file reads its
//! header in prefixes growing four-fold (64 KiB first), so it costs a few passes over the
//! header whatever its size; reads are checked against the memory budget before anything
//! is allocated.
//!
//! netCDF-4 (HDF5) and CDF-5 files are recognised by their signature and refused with a
//! conversion hint.

use std::collections::HashMap;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use crate::base::text::{q, short};
use crate::{Error, Location, Result};

/// The HDF5 signature, which netCDF-4 files start with (or carry at 512, 1024, 2048, … after
/// a user block).
const HDF5_SIGNATURE: &[u8; 8] = b"\x89HDF\r\n\x1a\n";

/// The most dimensions a variable may have (`NC_MAX_VAR_DIMS`).
const MAX_VAR_DIMS: usize = 1024;

/// Why a header prefix could not be checked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum HeaderError {
    /// The prefix ends inside the header but the file is longer: read more.
    NeedMore,
    /// The header is malformed at byte `at`.
    Bad {
        /// Byte offset in the file.
        at: u64,
        /// One line.
        message: String,
    },
}

/// What the header check found out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct HeaderSummary {
    /// Length of the header in bytes.
    pub(crate) header_len: usize,
    /// Number of records (time steps in Exodus II).
    pub(crate) num_records: u64,
}

/// The size in bytes of one value of netCDF type `t` (1..=6), `None` for other numbers.
fn type_size(t: u32) -> Option<u64> {
    match t {
        1 | 2 => Some(1),
        3 => Some(2),
        4 | 5 => Some(4),
        6 => Some(8),
        _ => None,
    }
}

fn pad4(n: u64) -> u64 {
    n.div_ceil(4) * 4
}

/// A dimension of the header.
struct Dim {
    /// The length; 0 for the unlimited (record) dimension.
    size: u64,
    name: String,
}

/// An attribute of a variable: its name, type and where its values lie in the header.
struct Attr {
    name: String,
    ty: u32,
    start: usize,
    len: usize,
}

/// A variable of the header.
struct Var {
    name: String,
    /// Offset of its entry in the header (for messages).
    at: usize,
    /// Its dimension ids, the record dimension first for a record variable.
    dims: Vec<usize>,
    ty: u32,
    record: bool,
    /// Bytes of data (of one record for a record variable), without padding.
    bytes: u64,
    /// Offset of its data (of its first record) in the file.
    begin: u64,
    attrs: Vec<Attr>,
}

/// What the header walk found: the summary and the dimensions and variables.
struct Header {
    summary: HeaderSummary,
    dims: Vec<Dim>,
    vars: Vec<Var>,
    /// Bytes from one record to the next.
    rec_size: u64,
}

/// The first two entries of a list with the same name, if any.
fn repeated_name<'n>(names: impl Iterator<Item = &'n str>) -> Option<(usize, usize)> {
    let mut m: HashMap<&str, usize> = HashMap::new();
    for (i, n) in names.enumerate() {
        super::work::step();
        if let Some(&j) = m.get(n) {
            return Some((j, i));
        }
        m.insert(n, i);
    }
    None
}

/// A walk through a header prefix `b` of a file of `file_len` bytes.
struct Scan<'a> {
    b: &'a [u8],
    pos: usize,
    file_len: u64,
}

impl Scan<'_> {
    fn bad(&self, at: usize, message: impl Into<String>) -> HeaderError {
        HeaderError::Bad {
            at: at as u64,
            message: message.into(),
        }
    }

    /// The next `n` bytes.
    fn take(&mut self, n: usize, what: &str) -> std::result::Result<&[u8], HeaderError> {
        let end = self.pos.checked_add(n);
        match end.filter(|&e| e <= self.b.len()) {
            Some(e) => {
                let s = &self.b[self.pos..e];
                super::work::add(n as u64);
                self.pos = e;
                Ok(s)
            }
            None if (self.b.len() as u64) < self.file_len => Err(HeaderError::NeedMore),
            None => Err(self.bad(
                self.pos,
                format!(
                    "the file ends inside the netCDF header (reading {what}; the file has {} bytes)",
                    self.file_len
                ),
            )),
        }
    }

    fn u32(&mut self, what: &str) -> std::result::Result<u32, HeaderError> {
        let s = self.take(4, what)?;
        Ok(u32::from_be_bytes([s[0], s[1], s[2], s[3]]))
    }

    /// A non-negative 32-bit count of items of at least `min_each` bytes each, which must fit
    /// the bytes left in the file.
    fn count(&mut self, what: &str, min_each: u64) -> std::result::Result<usize, HeaderError> {
        let at = self.pos;
        let n = self.u32(what)?;
        if n > i32::MAX as u32 {
            return Err(self.bad(
                at,
                format!("{what} is {}; expected a non-negative count", n as i32),
            ));
        }
        let left = self.file_len.saturating_sub(self.pos as u64);
        if u64::from(n) * min_each > left {
            return Err(self.bad(
                at,
                format!(
                    "{what} is {n}, more than the {left} bytes left in the file can hold (a truncated file or a corrupt header)"
                ),
            ));
        }
        Ok(n as usize)
    }

    /// Zero padding after `n` bytes of data.
    fn padding(&mut self, n: u64, what: &str) -> std::result::Result<(), HeaderError> {
        let at = self.pos;
        let p = (pad4(n) - n) as usize;
        let s = self.take(p, what)?;
        if s.iter().any(|&x| x != 0) {
            return Err(self.bad(at, format!("the padding after {what} is not zero bytes")));
        }
        Ok(())
    }

    /// A name: length, UTF-8 bytes, zero padding.
    fn name(&mut self, what: &str) -> std::result::Result<String, HeaderError> {
        let n = self.count(&format!("the length of {what}"), 1)?;
        let at = self.pos;
        let s = self.take(n, what)?;
        let name = match std::str::from_utf8(s) {
            Ok(t) if !t.is_empty() => t.to_string(),
            Ok(_) => return Err(self.bad(at, format!("{what} is empty"))),
            Err(_) => return Err(self.bad(at, format!("{what} is not UTF-8"))),
        };
        self.padding(n as u64, what)?;
        Ok(name)
    }

    /// A list tag: `tag nelems` or ABSENT (two zero words); the count of items of at least
    /// `min_each` bytes.
    fn list(
        &mut self,
        tag: u32,
        what: &str,
        min_each: u64,
    ) -> std::result::Result<usize, HeaderError> {
        let at = self.pos;
        let t = self.u32(what)?;
        if t == 0 {
            let n = self.u32(what)?;
            if n != 0 {
                return Err(self.bad(
                    at,
                    format!("the {what} list is marked absent but claims {n} items"),
                ));
            }
            return Ok(0);
        }
        if t != tag {
            return Err(self.bad(
                at,
                format!(
                    "expected the {what} list (tag {tag:#x}, or zero when absent), found {t:#x}"
                ),
            ));
        }
        self.count(&format!("the number of {what}s"), min_each)
    }

    /// An attribute list.
    fn attributes(&mut self, whose: &str) -> std::result::Result<Vec<Attr>, HeaderError> {
        let n = self.list(0x0C, &format!("{whose}attribute"), 12)?;
        let mut out = Vec::with_capacity(n);
        let mut names: HashMap<String, usize> = HashMap::with_capacity(n);
        for i in 0..n {
            let name_at = self.pos;
            let name = self.name(&format!("the name of {whose}attribute {i}"))?;
            let what = format!("{whose}attribute {}", q(&name));
            let at = self.pos;
            let t = self.u32(&what)?;
            let size = type_size(t).ok_or_else(|| {
                self.bad(
                    at,
                    format!("{what} has type {t}; expected 1 to 6 (netCDF-3 types)"),
                )
            })?;
            let k = self.count(&format!("the number of values of {what}"), size)?;
            let bytes = k as u64 * size;
            let start = self.pos;
            self.take(bytes as usize, &what)?;
            self.padding(bytes, &what)?;
            super::work::step();
            if let Some(j) = names.insert(name.clone(), i) {
                return Err(self.bad(
                    name_at,
                    format!("{what} appears twice (attributes {j} and {i})"),
                ));
            }
            out.push(Attr {
                name,
                ty: t,
                start,
                len: bytes as usize,
            });
        }
        Ok(out)
    }
}

/// Checks the netCDF-3 header at the start of `b`, a prefix of a file of `file_len` bytes
/// (see the module documentation). [`HeaderError::NeedMore`] when `b` ends inside the
/// header and the file is longer.
#[cfg(test)]
pub(crate) fn check_header(
    b: &[u8],
    file_len: u64,
) -> std::result::Result<HeaderSummary, HeaderError> {
    parse_header(b, file_len).map(|h| h.summary)
}

/// Checks the header as `check_header` does, keeping the dimensions and variables.
fn parse_header(b: &[u8], file_len: u64) -> std::result::Result<Header, HeaderError> {
    let mut s = Scan {
        b,
        pos: 0,
        file_len,
    };
    let magic = s.take(4, "the signature")?;
    let version = match magic {
        [b'C', b'D', b'F', v @ (1 | 2)] => *v,
        _ => {
            return Err(s.bad(
                0,
                "not a netCDF-3 file (expected the signature CDF\\x01 or CDF\\x02)",
            ))
        }
    };
    let at = s.pos;
    let numrecs = s.u32("the number of records")?;
    let streaming = numrecs == u32::MAX;
    if !streaming && numrecs > i32::MAX as u32 {
        return Err(s.bad(
            at,
            format!(
                "the number of records is {}; expected a non-negative count",
                numrecs as i32
            ),
        ));
    }
    // Dimensions.
    let n_dims = s.list(0x0A, "dimension", 8)?;
    let mut dims: Vec<Dim> = Vec::with_capacity(n_dims);
    for i in 0..n_dims {
        let name = s.name(&format!("the name of dimension {i}"))?;
        let at = s.pos;
        let size = s.u32("a dimension length")?;
        if size > i32::MAX as u32 {
            return Err(s.bad(
                at,
                format!(
                    "dimension {} has length {}; expected a non-negative length",
                    q(&name),
                    size as i32
                ),
            ));
        }
        if size == 0 {
            if let Some(u) = dims.iter().find(|d| d.size == 0) {
                return Err(s.bad(
                    at,
                    format!(
                        "dimensions {} and {} are both unlimited (length 0); netCDF-3 allows one",
                        q(&u.name),
                        q(&name)
                    ),
                ));
            }
        }
        dims.push(Dim {
            size: u64::from(size),
            name,
        });
    }
    if let Some((j, i)) = repeated_name(dims.iter().map(|d| d.name.as_str())) {
        return Err(s.bad(
            8,
            format!("dimensions {j} and {i} are both named {}", q(&dims[i].name)),
        ));
    }
    s.attributes("global ")?;
    let n_vars = s.list(0x0B, "variable", 28)?;
    let mut vars: Vec<Var> = Vec::with_capacity(n_vars);
    for i in 0..n_vars {
        let at = s.pos;
        let name = s.name(&format!("the name of variable {i}"))?;
        let what = format!("variable {}", q(&name));
        let nd_at = s.pos;
        let nd = s.count(&format!("the number of dimensions of {what}"), 4)?;
        if nd > MAX_VAR_DIMS {
            return Err(s.bad(
                nd_at,
                format!("{what} has {nd} dimensions; netCDF allows {MAX_VAR_DIMS}"),
            ));
        }
        let mut ids = Vec::with_capacity(nd);
        let mut used = std::collections::HashSet::with_capacity(nd);
        for k in 0..nd {
            let id_at = s.pos;
            let id = s.u32("a dimension id")? as usize;
            let Some(d) = dims.get(id) else {
                return Err(s.bad(
                    id_at,
                    format!(
                    "{what}: dimension id {id} does not exist (the file has {n_dims} dimensions)"
                ),
                ));
            };
            if d.size == 0 && k > 0 {
                return Err(s.bad(
                    id_at,
                    format!(
                        "{what}: the unlimited dimension {} must be its first",
                        q(&d.name)
                    ),
                ));
            }
            super::work::step();
            if !used.insert(id) {
                return Err(s.bad(id_at, format!("{what} uses dimension {} twice", q(&d.name))));
            }
            ids.push(id);
        }
        let attrs = s.attributes(&format!("{what}'s "))?;
        let t_at = s.pos;
        let t = s.u32("a variable type")?;
        let size = type_size(t).ok_or_else(|| {
            s.bad(
                t_at,
                format!("{what} has type {t}; expected 1 to 6 (netCDF-3 types)"),
            )
        })?;
        let vs_at = s.pos;
        let vsize = s.u32("a variable size")?;
        if vsize > i32::MAX as u32 && vsize != u32::MAX {
            return Err(s.bad(
                vs_at,
                format!(
                    "{what} has size {}; expected a non-negative size",
                    vsize as i32
                ),
            ));
        }
        let b_at = s.pos;
        let begin = if version == 1 {
            i64::from(s.u32("a variable offset")? as i32)
        } else {
            let hi = s.u32("a variable offset")?;
            let lo = s.u32("a variable offset")?;
            ((u64::from(hi) << 32) | u64::from(lo)) as i64
        };
        let record = ids.first().is_some_and(|&d| dims[d].size == 0);
        // Checked against the file's length with the data, after the header (without
        // records, a record variable's offset may lie past the end).
        let begin = u64::try_from(begin)
            .map_err(|_| s.bad(b_at, format!("{what} starts at byte {begin}")))?;
        let mut bytes = Some(size);
        for &d in ids.iter().skip(usize::from(record)) {
            bytes = bytes.and_then(|b| b.checked_mul(dims[d].size));
        }
        let bytes = bytes.filter(|&b| b <= file_len).ok_or_else(|| {
            s.bad(
                at,
                format!(
                    "{what} claims more bytes{} than the file's {file_len}",
                    if record { " per record" } else { "" }
                ),
            )
        })?;
        vars.push(Var {
            name,
            at,
            dims: ids,
            ty: t,
            record,
            bytes,
            begin,
            attrs,
        });
    }
    if let Some((j, i)) = repeated_name(vars.iter().map(|v| v.name.as_str())) {
        return Err(s.bad(
            vars[i].at,
            format!("variables {j} and {i} are both named {}", q(&vars[i].name)),
        ));
    }
    let header_len = s.pos;
    // Data extents.
    let rec_size: u64 = vars
        .iter()
        .filter(|v| v.record)
        .map(|v| pad4(v.bytes))
        .sum();
    let num_records = if streaming {
        match vars.iter().filter(|v| v.record).min_by_key(|v| v.begin) {
            None => 0,
            Some(v) if v.begin > file_len => {
                return Err(s.bad(v.at, format!(
                    "variable {} starts at byte {}, past the end of the file ({file_len} bytes): the file is truncated",
                    q(&v.name),
                    v.begin
                )))
            }
            Some(v) => {
                let first = v.begin;
                let left = file_len - first;
                if rec_size == 0 || !left.is_multiple_of(rec_size) {
                    return Err(s.bad(4, format!(
                        "the number of records is left open (streaming), but the {left} bytes after the first record are not a whole number of {rec_size}-byte records"
                    )));
                }
                left / rec_size
            }
        }
    } else {
        u64::from(numrecs)
    };
    for v in &vars {
        let end = if !v.record {
            v.begin.checked_add(v.bytes)
        } else if num_records == 0 {
            Some(0)
        } else {
            (num_records - 1)
                .checked_mul(rec_size)
                .and_then(|x| x.checked_add(v.begin))
                .and_then(|x| x.checked_add(v.bytes))
        };
        if end.is_none_or(|e| e > file_len) {
            let what = if v.record {
                format!(
                    "{num_records} records of {} bytes from byte {}",
                    v.bytes, v.begin
                )
            } else {
                format!("{} bytes from byte {}", v.bytes, v.begin)
            };
            return Err(s.bad(v.at, format!(
                "the data of variable {} ({what}) goes past the end of the file ({file_len} bytes): the file is truncated",
                q(&v.name)
            )));
        }
    }
    Ok(Header {
        summary: HeaderSummary {
            header_len,
            num_records,
        },
        dims,
        vars,
        rec_size,
    })
}

/// The kind of file a signature says.
fn sniff(head: &[u8]) -> Option<&'static str> {
    let hdf5 = [0usize, 512, 1024, 2048]
        .iter()
        .any(|&o| head.get(o..o + 8) == Some(&HDF5_SIGNATURE[..]));
    if hdf5 {
        Some("netCDF-4 (HDF5)")
    } else if head.starts_with(b"CDF\x05") {
        Some("CDF-5 (64-bit data) netCDF")
    } else {
        None
    }
}

/// Where a netCDF file's bytes come from.
enum Source {
    File(std::fs::File),
    Bytes(Vec<u8>),
}

/// A netCDF-3 file whose header passed the header walk (`parse_header`).
pub(crate) struct NcFile {
    source: Source,
    path: PathBuf,
    /// The header's bytes (attribute values are read from here).
    head: Vec<u8>,
    header: Header,
    dim_index: HashMap<String, usize>,
    var_index: HashMap<String, usize>,
}

/// A numeric array read from a variable, in the file's type.
pub(crate) enum Numbers {
    /// NC_BYTE, NC_SHORT, NC_INT.
    Ints(Vec<i64>),
    /// NC_FLOAT, NC_DOUBLE.
    Floats(Vec<f64>),
}

/// netCDF's character type (`NC_CHAR`).
const NC_CHAR: u32 = 2;

impl NcFile {
    /// Opens `path`: reads as much of the file as the header takes (prefixes growing
    /// four-fold) and checks it.
    pub(crate) fn open(path: &Path) -> Result<NcFile> {
        let io = |source| Error::Io {
            path: path.to_path_buf(),
            source,
        };
        // Checked before opening: a FIFO without a writer would block the open.
        let meta = std::fs::metadata(path).map_err(io)?;
        if !meta.is_dir() && !meta.is_file() {
            return Err(Error::parse(
                path,
                Location::None,
                "is not a regular file; netCDF files are read by seeking, save it to a file first",
            ));
        }
        let mut f = std::fs::File::open(path).map_err(io)?;
        let meta = f.metadata().map_err(io)?;
        super::output::note_read_meta(path, &meta);
        if meta.is_dir() {
            return Err(Error::parse(
                path,
                Location::None,
                "is a directory, not a file",
            ));
        }
        if !meta.is_file() {
            return Err(Error::parse(
                path,
                Location::None,
                "is not a regular file; netCDF files are read by seeking, save it to a file first",
            ));
        }
        let len = meta.len();
        let mut want = len.min(64 << 10);
        loop {
            crate::base::budget::check(
                || {
                    format!(
                        "the netCDF header of {}",
                        crate::base::text::show_path(path)
                    )
                },
                u128::from(want),
            )?;
            let mut head = vec![0u8; want as usize];
            f.seek(SeekFrom::Start(0)).map_err(io)?;
            f.read_exact(&mut head).map_err(io)?;
            super::work::add(want);
            match Self::check(&head, len, path)? {
                Some(header) => {
                    head.truncate(header.summary.header_len);
                    return Ok(Self::new(Source::File(f), path, head, header));
                }
                None => want = len.min(want.saturating_mul(4)),
            }
        }
    }

    /// A netCDF-3 file held in memory (`path` names it in messages).
    pub(crate) fn from_bytes(bytes: &[u8], path: &Path) -> Result<NcFile> {
        let len = bytes.len() as u64;
        match Self::check(bytes, len, path)? {
            Some(header) => {
                let head = bytes[..header.summary.header_len].to_vec();
                Ok(Self::new(Source::Bytes(bytes.to_vec()), path, head, header))
            }
            None => Err(Error::parse(
                path,
                Location::Byte(len),
                "the file ends inside the netCDF header",
            )),
        }
    }

    /// Signature and header check of a prefix; `None`: read more.
    fn check(head: &[u8], len: u64, path: &Path) -> Result<Option<Header>> {
        if let Some(kind) = sniff(head) {
            let p = crate::base::text::show_path(path);
            return Err(Error::parse(
                path,
                Location::None,
                format!(
                    "this is a {kind} file; only netCDF-3 (classic or 64-bit offset) Exodus II files are read: convert it with `nccopy -k classic {p} out.exo`"
                ),
            ));
        }
        match parse_header(head, len) {
            Ok(h) => Ok(Some(h)),
            Err(HeaderError::NeedMore) => Ok(None),
            Err(HeaderError::Bad { at, message }) => {
                Err(Error::parse(path, Location::Byte(at), message))
            }
        }
    }

    fn new(source: Source, path: &Path, head: Vec<u8>, header: Header) -> NcFile {
        // Names are unique (checked by the header walk).
        let dim_index = header
            .dims
            .iter()
            .enumerate()
            .map(|(i, d)| (d.name.clone(), i))
            .collect();
        let var_index = header
            .vars
            .iter()
            .enumerate()
            .map(|(i, v)| (v.name.clone(), i))
            .collect();
        NcFile {
            source,
            path: path.to_path_buf(),
            head,
            header,
            dim_index,
            var_index,
        }
    }

    /// The file's path.
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }

    /// A parse error about variable `var`.
    pub(crate) fn err(&self, var: &str, message: impl Into<String>) -> Error {
        Error::parse(
            &self.path,
            Location::Element(format!("variable {}", short(var))),
            message,
        )
    }

    fn get_dim(&self, name: &str) -> Option<&Dim> {
        super::work::step();
        self.dim_index.get(name).map(|&i| &self.header.dims[i])
    }

    fn get_var(&self, name: &str) -> Option<&Var> {
        super::work::step();
        self.var_index.get(name).map(|&i| &self.header.vars[i])
    }

    /// The length of dimension `name` (the number of records for the unlimited one).
    pub(crate) fn dim(&self, name: &str) -> Option<usize> {
        self.get_dim(name).map(|d| {
            if d.size == 0 {
                self.num_records()
            } else {
                d.size as usize
            }
        })
    }

    /// True when `name` is the unlimited (record) dimension.
    pub(crate) fn is_unlimited(&self, name: &str) -> bool {
        self.get_dim(name).is_some_and(|d| d.size == 0)
    }

    /// The number of records.
    pub(crate) fn num_records(&self) -> usize {
        self.header.summary.num_records as usize
    }

    /// The names of all dimensions.
    pub(crate) fn dim_names(&self) -> Vec<String> {
        self.header.dims.iter().map(|d| d.name.clone()).collect()
    }

    /// The names of all variables.
    pub(crate) fn var_names(&self) -> Vec<String> {
        self.header.vars.iter().map(|v| v.name.clone()).collect()
    }

    /// The number of variables.
    pub(crate) fn num_vars(&self) -> usize {
        self.header.vars.len()
    }

    /// True when variable `name` exists.
    pub(crate) fn has_var(&self, name: &str) -> bool {
        self.get_var(name).is_some()
    }

    /// The dimension lengths of variable `name` without the record dimension, and whether
    /// it is a record variable; `None` when there is no such variable.
    pub(crate) fn shape(&self, name: &str) -> Option<(Vec<usize>, bool)> {
        let v = self.get_var(name)?;
        let dims = v
            .dims
            .iter()
            .skip(usize::from(v.record))
            .map(|&d| self.header.dims[d].size as usize)
            .collect();
        Some((dims, v.record))
    }

    /// The text of the character attribute `attr` of variable `var`, cut at the first NUL
    /// and trimmed; `None` when it is missing or not text.
    pub(crate) fn attr_text(&self, var: &str, attr: &str) -> Option<String> {
        let a = self.get_var(var)?.attrs.iter().find(|a| a.name == attr)?;
        if a.ty != NC_CHAR {
            return None;
        }
        self.head.get(a.start..a.start + a.len).map(fixed_text)
    }

    /// Checks that reading `count` values of variable `name` fits the memory budget.
    fn budget(&self, name: &str, count: usize) -> Result<()> {
        crate::base::budget::check_items(
            || format!("variable {} ({count} values)", short(name)),
            count as u128,
            16,
        )
    }

    fn var(&self, name: &str) -> Result<&Var> {
        self.get_var(name)
            .ok_or_else(|| self.err(name, "is missing"))
    }

    /// `len` bytes from byte `at` of the file.
    fn bytes_at(&mut self, name: &str, at: u64, len: usize) -> Result<Vec<u8>> {
        let short_read = |e: String| {
            Error::parse(
                &self.path,
                Location::Element(format!("variable {}", short(name))),
                format!("could not be read ({e}); the file may be truncated"),
            )
        };
        super::work::add(len as u64);
        match &mut self.source {
            Source::File(f) => {
                let mut b = vec![0u8; len];
                f.seek(SeekFrom::Start(at))
                    .and_then(|_| f.read_exact(&mut b))
                    .map_err(|e| short_read(e.to_string()))?;
                Ok(b)
            }
            Source::Bytes(all) => usize::try_from(at)
                .ok()
                .and_then(|a| all.get(a..a.checked_add(len)?))
                .map(<[u8]>::to_vec)
                .ok_or_else(|| short_read("the data ends early".into())),
        }
    }

    /// The raw bytes of variable `name`: all its records, or record `rec` only.
    fn raw(&mut self, name: &str, rec: Option<usize>) -> Result<(u32, Vec<u8>)> {
        let v = self.var(name)?;
        let (ty, record, bytes, begin) = (v.ty, v.record, v.bytes, v.begin);
        let size = type_size(ty).unwrap_or(1);
        let step = self.header.rec_size;
        let n_rec = self.num_records();
        if !record {
            self.budget(name, (bytes / size) as usize)?;
            return Ok((ty, self.bytes_at(name, begin, bytes as usize)?));
        }
        let records = match rec {
            Some(r) if r < n_rec => r..r + 1,
            Some(r) => {
                return Err(self.err(
                    name,
                    format!("record {r} asked for, but the file has {n_rec}"),
                ))
            }
            None => 0..n_rec,
        };
        let count = (bytes / size) as u128 * records.len() as u128;
        self.budget(name, usize::try_from(count).unwrap_or(usize::MAX))?;
        let mut out = Vec::with_capacity(bytes as usize * records.len());
        for r in records {
            let at = begin + r as u64 * step;
            out.extend(self.bytes_at(name, at, bytes as usize)?);
        }
        Ok((ty, out))
    }

    /// Every value of variable `name` (all records of a record variable).
    pub(crate) fn read(&mut self, name: &str) -> Result<Numbers> {
        let (ty, b) = self.raw(name, None)?;
        self.numbers(name, ty, &b)
    }

    /// Record `rec` of record variable `name`.
    pub(crate) fn read_record(&mut self, name: &str, rec: usize) -> Result<Numbers> {
        let (ty, b) = self.raw(name, Some(rec))?;
        self.numbers(name, ty, &b)
    }

    /// The bytes of character variable `name`.
    pub(crate) fn read_chars(&mut self, name: &str) -> Result<Vec<u8>> {
        if self.var(name)?.ty != NC_CHAR {
            return Err(self.err(name, "is not a character variable"));
        }
        Ok(self.raw(name, None)?.1)
    }

    /// Every value of numeric variable `name` as `f64`.
    pub(crate) fn read_f64(&mut self, name: &str) -> Result<Vec<f64>> {
        Ok(match self.read(name)? {
            Numbers::Ints(v) => v.into_iter().map(|x| x as f64).collect(),
            Numbers::Floats(v) => v,
        })
    }

    /// Record `rec` of numeric record variable `name` as `f64`.
    pub(crate) fn read_record_f64(&mut self, name: &str, rec: usize) -> Result<Vec<f64>> {
        Ok(match self.read_record(name, rec)? {
            Numbers::Ints(v) => v.into_iter().map(|x| x as f64).collect(),
            Numbers::Floats(v) => v,
        })
    }

    /// The number of values of variable `name` (all records), 0 when it is missing.
    pub(crate) fn count(&self, name: &str) -> usize {
        let Some(v) = self.get_var(name) else {
            return 0;
        };
        let each = (v.bytes / type_size(v.ty).unwrap_or(1)) as usize;
        if v.record {
            each.saturating_mul(self.num_records())
        } else {
            each
        }
    }

    /// Every value of integer variable `name`.
    pub(crate) fn read_ints(&mut self, name: &str) -> Result<Vec<i64>> {
        match self.read(name)? {
            Numbers::Ints(v) => Ok(v),
            Numbers::Floats(_) => {
                Err(self.err(name, "holds floating-point values; expected integers"))
            }
        }
    }

    /// Big-endian values of netCDF type `ty`.
    fn numbers(&self, name: &str, ty: u32, b: &[u8]) -> Result<Numbers> {
        fn be<const N: usize>(b: &[u8]) -> impl Iterator<Item = [u8; N]> + '_ {
            b.chunks_exact(N)
                .map(|c| <[u8; N]>::try_from(c).unwrap_or([0; N]))
        }
        Ok(match ty {
            1 => Numbers::Ints(b.iter().map(|&x| i64::from(x as i8)).collect()),
            3 => Numbers::Ints(
                be::<2>(b)
                    .map(|x| i64::from(i16::from_be_bytes(x)))
                    .collect(),
            ),
            4 => Numbers::Ints(
                be::<4>(b)
                    .map(|x| i64::from(i32::from_be_bytes(x)))
                    .collect(),
            ),
            5 => Numbers::Floats(
                be::<4>(b)
                    .map(|x| f64::from(f32::from_be_bytes(x)))
                    .collect(),
            ),
            6 => Numbers::Floats(be::<8>(b).map(f64::from_be_bytes).collect()),
            _ => return Err(self.err(name, "holds characters; expected numbers")),
        })
    }
}

/// A fixed-width name: the bytes up to the first NUL, trailing blanks removed, invalid UTF-8
/// replaced.
pub(crate) fn fixed_text(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).trim_end().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn word(v: u32) -> [u8; 4] {
        v.to_be_bytes()
    }

    /// A classic header: one dimension `n` of length `len`, one float variable over it at
    /// `begin`, and `extra` bytes of data.
    fn header(len: u32, begin: u32) -> Vec<u8> {
        let mut b = b"CDF\x01".to_vec();
        b.extend(word(0));
        b.extend(word(0x0A));
        b.extend(word(1));
        b.extend(word(1));
        b.extend(b"n\0\0\0");
        b.extend(word(len));
        b.extend([0; 8]);
        b.extend(word(0x0B));
        b.extend(word(1));
        b.extend(word(1));
        b.extend(b"v\0\0\0");
        b.extend(word(1));
        b.extend(word(0));
        b.extend([0; 8]);
        b.extend(word(5));
        b.extend(word(4u32.saturating_mul(len)));
        b.extend(word(begin));
        b
    }

    #[test]
    fn a_small_header_passes_and_its_length_is_known() {
        let mut b = header(2, 80);
        let h = b.len();
        b.resize(88, 0);
        let s = check_header(&b, b.len() as u64).unwrap();
        assert_eq!(
            s,
            HeaderSummary {
                header_len: h,
                num_records: 0
            }
        );
        // A prefix asks for more; the whole file cut short is truncated.
        assert_eq!(check_header(&b[..20], 88), Err(HeaderError::NeedMore));
        let e = check_header(&b[..87], 87).unwrap_err();
        assert!(
            matches!(e, HeaderError::Bad { ref message, .. } if message.contains("truncated")),
            "{e:?}"
        );
    }

    #[test]
    fn absurd_counts_and_sizes_are_refused_before_anything_is_reserved() {
        let mut b = header(2, 80);
        b[12..16].copy_from_slice(&word(i32::MAX as u32));
        let e = check_header(&b, 88).unwrap_err();
        assert_eq!(
            e,
            HeaderError::Bad {
                at: 12,
                message: "the number of dimensions is 2147483647, more than the 72 bytes left in the file can hold (a truncated file or a corrupt header)".into()
            }
        );
        let mut b = header(i32::MAX as u32, 80);
        b.resize(88, 0);
        let e = check_header(&b, 88).unwrap_err();
        assert!(
            matches!(e, HeaderError::Bad { at: 44, ref message } if message.contains("claims more bytes")),
            "{e:?}"
        );
        let mut b = header(2, 80);
        b.resize(88, 0);
        b[71] = 9;
        assert!(matches!(
            check_header(&b, 88),
            Err(HeaderError::Bad { at: 68, .. })
        ));
    }
}
