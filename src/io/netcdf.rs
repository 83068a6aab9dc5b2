//! netCDF-3 files (CDF-1 "classic" and CDF-2 "64-bit offset") for the Exodus II reader,
//! decoded by the `netcdf3` crate after a header check of our own.
//!
//! The crate trusts its input: it reserves memory for every count the header claims (a
//! 100-byte file can claim 2³¹ dimensions) and multiplies dimension lengths without
//! checking. [`check_header`] therefore walks the whole header first, following the netCDF
//! classic format specification (Unidata, "NetCDF File Format Specifications"): every count
//! against the bytes left in the file, every name (UTF-8, zero padding), type, dimension id
//! and offset, and every variable's data against the length of the file, in checked
//! arithmetic. Only a header that passes is handed to the crate, so its allocations are
//! bounded by the header's real size and its products by the file's length, and a bad
//! header gets a message with its byte offset. Reads are checked against the memory budget
//! before the crate allocates.
//!
//! netCDF-4 (HDF5) and CDF-5 files are recognised by their signature and refused with a
//! conversion hint. The crate parses the header again from the start for every 1 KiB it
//! reads, so opening a file costs about (header size)² / 1 KiB byte steps: 1.2 s for a
//! 1.2 MB header (20 000 variables), nothing for the usual headers of a few kB.

use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use netcdf3::{DataType, DataVector, FileReader};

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
    size: u64,
    name: String,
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
    fn attributes(&mut self, whose: &str) -> std::result::Result<(), HeaderError> {
        let n = self.list(0x0C, &format!("{whose}attribute"), 12)?;
        for i in 0..n {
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
            self.take(bytes as usize, &what)?;
            self.padding(bytes, &what)?;
        }
        Ok(())
    }
}

/// Checks the netCDF-3 header at the start of `b`, a prefix of a file of `file_len` bytes
/// (see the module documentation). [`HeaderError::NeedMore`] when `b` ends inside the
/// header and the file is longer.
pub(crate) fn check_header(
    b: &[u8],
    file_len: u64,
) -> std::result::Result<HeaderSummary, HeaderError> {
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
    s.attributes("global ")?;
    // Variables: (name, offset of its entry, record?, bytes per record or in all, begin).
    let n_vars = s.list(0x0B, "variable", 28)?;
    struct Var {
        name: String,
        at: usize,
        record: bool,
        bytes: u64,
        begin: u64,
    }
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
            if ids.contains(&id) {
                return Err(s.bad(id_at, format!("{what} uses dimension {} twice", q(&d.name))));
            }
            ids.push(id);
        }
        s.attributes(&format!("{what}'s "))?;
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
            record,
            bytes,
            begin,
        });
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
    Ok(HeaderSummary {
        header_len,
        num_records,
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

/// A netCDF-3 file whose header passed [`check_header`].
pub(crate) struct NcFile {
    reader: FileReader,
    path: PathBuf,
    num_records: usize,
}

/// A numeric array read from a variable, in the file's type.
pub(crate) enum Numbers {
    /// NC_BYTE, NC_SHORT, NC_INT.
    Ints(Vec<i64>),
    /// NC_FLOAT, NC_DOUBLE.
    Floats(Vec<f64>),
}

impl NcFile {
    /// Opens `path`: reads as much of the file as the header takes, checks it, then hands
    /// the file to the crate.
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
            match Self::check(&head, len, path) {
                Ok(Some(sum)) => {
                    let reader = FileReader::open(path).map_err(|e| crate_error(path, &e))?;
                    return Self::new(reader, path, sum);
                }
                Ok(None) => want = len.min(want.saturating_mul(4)),
                Err(e) => return Err(e),
            }
        }
    }

    /// A netCDF-3 file held in memory (`path` names it in messages).
    pub(crate) fn from_bytes(bytes: &[u8], path: &Path) -> Result<NcFile> {
        let len = bytes.len() as u64;
        match Self::check(bytes, len, path)? {
            Some(sum) => {
                let name = path.to_string_lossy();
                let cursor = std::io::Cursor::new(bytes.to_vec());
                let reader = FileReader::open_seek_read(&name, Box::new(cursor))
                    .map_err(|e| crate_error(path, &e))?;
                Self::new(reader, path, sum)
            }
            None => Err(Error::parse(
                path,
                Location::Byte(len),
                "the file ends inside the netCDF header",
            )),
        }
    }

    /// Signature and header check of a prefix; `None`: read more.
    fn check(head: &[u8], len: u64, path: &Path) -> Result<Option<HeaderSummary>> {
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
        match check_header(head, len) {
            Ok(s) => Ok(Some(s)),
            Err(HeaderError::NeedMore) => Ok(None),
            Err(HeaderError::Bad { at, message }) => {
                Err(Error::parse(path, Location::Byte(at), message))
            }
        }
    }

    fn new(reader: FileReader, path: &Path, sum: HeaderSummary) -> Result<NcFile> {
        let num_records = reader.data_set().num_records().unwrap_or(0);
        if num_records as u64 != sum.num_records {
            return Err(Error::parse(
                path,
                Location::None,
                format!(
                    "the netCDF reader counts {num_records} records, the header check {}",
                    sum.num_records
                ),
            ));
        }
        Ok(NcFile {
            reader,
            path: path.to_path_buf(),
            num_records,
        })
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

    /// The length of dimension `name` (the number of records for the unlimited one).
    pub(crate) fn dim(&self, name: &str) -> Option<usize> {
        self.reader.data_set().dim_size(name)
    }

    /// True when `name` is the unlimited (record) dimension.
    pub(crate) fn is_unlimited(&self, name: &str) -> bool {
        self.reader
            .data_set()
            .get_dim(name)
            .is_some_and(|d| d.is_unlimited())
    }

    /// The number of records.
    pub(crate) fn num_records(&self) -> usize {
        self.num_records
    }

    /// The names of all dimensions.
    pub(crate) fn dim_names(&self) -> Vec<String> {
        self.reader.data_set().dim_names()
    }

    /// The names of all variables.
    pub(crate) fn var_names(&self) -> Vec<String> {
        self.reader.data_set().get_var_names()
    }

    /// True when variable `name` exists.
    pub(crate) fn has_var(&self, name: &str) -> bool {
        self.reader.data_set().has_var(name)
    }

    /// The dimension lengths of variable `name` without the record dimension, and whether
    /// it is a record variable; `None` when there is no such variable.
    pub(crate) fn shape(&self, name: &str) -> Option<(Vec<usize>, bool)> {
        let v = self.reader.data_set().get_var(name)?;
        let record = v.is_record_var();
        let dims = v
            .get_dims()
            .iter()
            .skip(usize::from(record))
            .map(|d| d.size())
            .collect();
        Some((dims, record))
    }

    /// The text of the character attribute `attr` of variable `var`, cut at the first NUL
    /// and trimmed; `None` when it is missing or not text.
    pub(crate) fn attr_text(&self, var: &str, attr: &str) -> Option<String> {
        let a = self.reader.data_set().get_var_attr(var, attr)?;
        a.get_u8().map(fixed_text)
    }

    /// Checks that reading `count` values of variable `name` fits the memory budget.
    fn budget(&self, name: &str, count: usize) -> Result<()> {
        crate::base::budget::check_items(
            || format!("variable {} ({count} values)", short(name)),
            count as u128,
            16,
        )
    }

    fn var_type(&self, name: &str) -> Result<DataType> {
        self.reader
            .data_set()
            .var_data_type(name)
            .ok_or_else(|| self.err(name, "is missing"))
    }

    /// Every value of variable `name` (all records of a record variable).
    pub(crate) fn read(&mut self, name: &str) -> Result<Numbers> {
        self.var_type(name)?;
        let count = self.reader.data_set().var_len(name).unwrap_or(0);
        self.budget(name, count)?;
        let v = self
            .reader
            .read_var(name)
            .map_err(|e| self.read_error(name, &e))?;
        self.numbers(name, v)
    }

    /// Record `rec` of record variable `name`.
    pub(crate) fn read_record(&mut self, name: &str, rec: usize) -> Result<Numbers> {
        self.var_type(name)?;
        let count = self
            .reader
            .data_set()
            .get_var(name)
            .map_or(0, |v| v.chunk_len());
        self.budget(name, count)?;
        let v = self
            .reader
            .read_record(name, rec)
            .map_err(|e| self.read_error(name, &e))?;
        self.numbers(name, v)
    }

    /// The bytes of character variable `name`.
    pub(crate) fn read_chars(&mut self, name: &str) -> Result<Vec<u8>> {
        if self.var_type(name)? != DataType::U8 {
            return Err(self.err(name, "is not a character variable"));
        }
        let count = self.reader.data_set().var_len(name).unwrap_or(0);
        self.budget(name, count)?;
        self.reader
            .read_var_u8(name)
            .map_err(|e| self.read_error(name, &e))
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
        self.reader.data_set().var_len(name).unwrap_or(0)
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

    fn numbers(&self, name: &str, v: DataVector) -> Result<Numbers> {
        let f = |x: Vec<f64>| Ok(Numbers::Floats(x));
        let i = |x: Vec<i64>| Ok(Numbers::Ints(x));
        match v {
            DataVector::I8(x) => i(x.into_iter().map(i64::from).collect()),
            DataVector::I16(x) => i(x.into_iter().map(i64::from).collect()),
            DataVector::I32(x) => i(x.into_iter().map(i64::from).collect()),
            DataVector::F32(x) => f(x.into_iter().map(f64::from).collect()),
            DataVector::F64(x) => f(x),
            DataVector::U8(_) => Err(self.err(name, "holds characters; expected numbers")),
        }
    }

    fn read_error(&self, name: &str, e: &netcdf3::ReadError) -> Error {
        match e {
            netcdf3::ReadError::IOErrorKind(k) => self.err(
                name,
                format!(
                    "could not be read ({}); the file may be truncated",
                    std::io::Error::from(*k)
                ),
            ),
            other => self.err(
                name,
                format!("could not be read: {}", short(&format!("{other:?}"))),
            ),
        }
    }
}

/// A netCDF error the header check did not foresee.
fn crate_error(path: &Path, e: &netcdf3::ReadError) -> Error {
    Error::parse(
        path,
        Location::None,
        format!(
            "the netCDF-3 reader refuses the header: {}",
            short(&format!("{e:?}"))
        ),
    )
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
