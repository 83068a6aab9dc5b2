//! Legacy VTK `.vtk` files with `DATASET STRUCTURED_POINTS` (ASCII, or BINARY big-endian as
//! the format prescribes).
//!
//! Header: `DIMENSIONS nx ny nz`, `ORIGIN x y z` (default 0), `SPACING sx sy sz` (or its old
//! name `ASPECT_RATIO`; default 1), in any order; the grid is axis-aligned. `POINT_DATA n`
//! must equal `nx·ny·nz`. Point attributes `SCALARS name type [components]` (followed by
//! `LOOKUP_TABLE name`), `VECTORS`, `NORMALS` (3 components), `TENSORS` (9) and `FIELD name k`
//! arrays (`name components tuples type`) become arrays; `CELL_DATA` sections are read and
//! dropped; `METADATA` blocks (after any array, also inside `FIELD`) and string arrays are
//! skipped. Types: `char`, `unsigned_char`, `short`,
//! `unsigned_short`, `int`, `unsigned_int`, `long`, `unsigned_long` (8 bytes, as VTK writes
//! them on 64-bit Linux), `vtktypeint64`, `vtktypeuint64`, `vtkIdType` (4 bytes, as VTK writes it), `float`,
//! `double`.

use std::path::Path;

use glam::{DMat3, DVec3};

use super::binary::Scalar;
use super::text::Cursor;
use crate::grid::volume::{checked_points, GridArray, GridData, GridGeometry};
use crate::{Error, Location, Result};

/// True when `bytes` look like a legacy VTK file with `DATASET STRUCTURED_POINTS` (the
/// first 4 lines are inspected).
pub fn is_structured_points(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(4096)];
    let text = String::from_utf8_lossy(head);
    text.starts_with("# vtk DataFile")
        && text.lines().take(5).any(|l| {
            let mut w = l.split_ascii_whitespace();
            w.next().is_some_and(|k| k.eq_ignore_ascii_case("DATASET"))
                && w.next()
                    .is_some_and(|k| k.eq_ignore_ascii_case("STRUCTURED_POINTS"))
        })
}

/// Read a legacy `.vtk` `STRUCTURED_POINTS` file.
pub fn read_structured_points(path: &Path) -> Result<GridData> {
    let bytes = crate::io::binary::read_input(path, &crate::io::sniff::VTK_LEGACY)?;
    parse_structured_points(&bytes, path)
}

struct Reader<'a> {
    c: Cursor<'a>,
    binary: bool,
}

impl Reader<'_> {
    /// `n` values of type `ty`, checked against the data present before allocating.
    fn values(&mut self, n: usize, ty: &str, what: &str) -> Result<Vec<f64>> {
        let scalar = Scalar::from_vtk_legacy(ty).ok_or_else(|| {
            self.c.err(format!(
                "{what}: unknown data type {}; expected char, unsigned_char, short, \
                 unsigned_short, int, unsigned_int, long, unsigned_long, float or double",
                crate::base::text::q(ty)
            ))
        })?;
        if !self.binary {
            if n > self.c.rest().len() / 2 + 1 {
                return Err(self.c.err_here(format!(
                    "{what}: {n} values claimed but the rest of the file has only {} bytes",
                    self.c.rest().len()
                )));
            }
            return self.c.numbers::<f64>(n, what);
        }
        self.c.end_line();
        let bytes = n
            .checked_mul(scalar.size())
            .ok_or_else(|| self.c.err(format!("{what}: {n} values is too many")))?;
        let b = self.c.take(bytes, what)?;
        Ok(super::binary::decode_f64(b, scalar, true))
    }

    fn count(&mut self, what: &str) -> Result<usize> {
        self.c.parse::<usize>(what)
    }
}

/// Parse the bytes of a legacy `STRUCTURED_POINTS` file; `path` is used in messages.
pub fn parse_structured_points(bytes: &[u8], path: &Path) -> Result<GridData> {
    let mut c = Cursor::new(bytes, path);
    let first = c.line()?.unwrap_or("");
    if !first.starts_with("# vtk DataFile") {
        return Err(Error::parse(
            path,
            Location::Line(1),
            "expected `# vtk DataFile Version x.y`",
        ));
    }
    c.line()?; // title
    let enc = c.expect("ASCII or BINARY")?;
    let binary = if enc.eq_ignore_ascii_case("BINARY") {
        true
    } else if enc.eq_ignore_ascii_case("ASCII") {
        false
    } else {
        return Err(c.err(format!(
            "expected ASCII or BINARY, found {}",
            crate::base::text::q(enc)
        )));
    };
    let kw = c.expect("DATASET")?;
    let ds = c.expect("the dataset type")?;
    if !kw.eq_ignore_ascii_case("DATASET") || !ds.eq_ignore_ascii_case("STRUCTURED_POINTS") {
        return Err(c.err(format!(
            "expected `DATASET STRUCTURED_POINTS`, found `{kw} {ds}`"
        )));
    }
    c.byte_locs = binary;
    let mut r = Reader { c, binary };
    let (mut dims, mut origin, mut spacing) = (None, DVec3::ZERO, DVec3::ONE);
    let mut arrays: Vec<GridArray> = Vec::new();
    let mut section: Option<(bool, usize)> = None; // (point data?, count)
    while let Some(tok) = r.c.token()? {
        let kw = tok.to_ascii_uppercase();
        let vec3 = |r: &mut Reader, what: &str| -> Result<DVec3> {
            let v = r.c.numbers::<f64>(3, what)?;
            Ok(DVec3::new(v[0], v[1], v[2]))
        };
        match kw.as_str() {
            "DIMENSIONS" => {
                let v = r.c.numbers::<usize>(3, "DIMENSIONS")?;
                let d = [v[0], v[1], v[2]];
                checked_points(d).map_err(|m| r.c.err(format!("DIMENSIONS: {m}")))?;
                dims = Some(d);
            }
            "ORIGIN" => origin = vec3(&mut r, "ORIGIN")?,
            "SPACING" | "ASPECT_RATIO" => spacing = vec3(&mut r, &kw)?,
            "POINT_DATA" | "CELL_DATA" => {
                let n = r.count(&kw)?;
                let d = dims.ok_or_else(|| r.c.err(format!("{kw} before DIMENSIONS")))?;
                let point = kw == "POINT_DATA";
                let want = if point {
                    d[0] * d[1] * d[2]
                } else {
                    (d[0] - 1) * (d[1] - 1) * (d[2] - 1)
                };
                if n != want {
                    return Err(r.c.err(format!(
                        "{kw} {n}, but DIMENSIONS {}x{}x{} has {want}",
                        d[0], d[1], d[2]
                    )));
                }
                section = Some((point, n));
            }
            "METADATA" => {
                // Skip up to the next empty line.
                r.c.end_line();
                while let Some(l) = r.c.line()? {
                    if l.trim().is_empty() {
                        break;
                    }
                }
            }
            "SCALARS" | "VECTORS" | "NORMALS" | "TENSORS" | "FIELD" => {
                let (point, n) = section.ok_or_else(|| {
                    r.c.err(format!("{kw} outside a POINT_DATA or CELL_DATA section"))
                })?;
                let found = record(&mut r, &kw, n)?;
                if point {
                    arrays.extend(found);
                }
            }
            _ => {
                return Err(r.c.err(format!(
                    "unexpected keyword {}; expected DIMENSIONS, ORIGIN, SPACING, POINT_DATA, \
                     CELL_DATA, SCALARS, VECTORS, NORMALS, TENSORS or FIELD",
                    crate::base::text::q(tok)
                )))
            }
        }
    }
    let d = dims.ok_or_else(|| Error::parse(path, Location::None, "no DIMENSIONS line"))?;
    let geometry = GridGeometry::try_new(d, origin, spacing, DMat3::IDENTITY)
        .map_err(|m| Error::parse(path, Location::None, m))?;
    Ok(GridData {
        geometry,
        arrays,
        valid: None,
        any_name: false,
    })
}

/// One attribute record (after its keyword) with `n` tuples.
fn record(r: &mut Reader, kw: &str, n: usize) -> Result<Vec<GridArray>> {
    let mk = |name: &str, components: usize, v: Vec<f64>| GridArray {
        name: name.to_string(),
        components,
        values: v.into_iter().map(|x| x as f32).collect(),
    };
    let total = |r: &Reader, k: usize| {
        n.checked_mul(k)
            .ok_or_else(|| r.c.err(format!("{kw}: {n} x {k} values is too many")))
    };
    match kw {
        "SCALARS" => {
            let name = r.c.expect("the array name")?.to_string();
            let ty = r.c.expect("the data type")?.to_string();
            // Optional component count, then LOOKUP_TABLE.
            let mut comps = 1usize;
            let mut t = r.c.expect("LOOKUP_TABLE")?;
            if let Ok(k) = t.parse::<usize>() {
                if !(1..=4).contains(&k) {
                    return Err(r
                        .c
                        .err(format!("SCALARS {name}: {k} components (expected 1 to 4)")));
                }
                comps = k;
                t = r.c.expect("LOOKUP_TABLE")?;
            }
            if !t.eq_ignore_ascii_case("LOOKUP_TABLE") {
                return Err(r.c.err(format!(
                    "SCALARS {name}: expected LOOKUP_TABLE, found {}",
                    crate::base::text::q(t)
                )));
            }
            r.c.expect("the lookup table name")?;
            let k = total(r, comps)?;
            let v = r.values(k, &ty, &format!("SCALARS {name}"))?;
            Ok(vec![mk(&name, comps, v)])
        }
        "VECTORS" | "NORMALS" | "TENSORS" => {
            let name = r.c.expect("the array name")?.to_string();
            let ty = r.c.expect("the data type")?.to_string();
            let comps = if kw == "TENSORS" { 9 } else { 3 };
            let k = total(r, comps)?;
            let v = r.values(k, &ty, &format!("{kw} {name}"))?;
            Ok(vec![mk(&name, comps, v)])
        }
        _ => {
            r.c.expect("the field name")?;
            let count = r.count("the number of arrays")?;
            let mut out = Vec::new();
            for _ in 0..count {
                super::text::skip_legacy_metadata(&mut r.c)?;
                let name = r.c.expect("the array name")?.to_string();
                let comps = r.count("the number of components")?;
                let tuples = r.count("the number of tuples")?;
                let ty = r.c.expect("the data type")?.to_string();
                if super::text::is_legacy_string_type(&ty) {
                    let k = comps
                        .checked_mul(tuples)
                        .ok_or_else(|| r.c.err(format!("FIELD array {name}: too many strings")))?;
                    let binary = r.binary;
                    r.c.end_line();
                    super::text::skip_legacy_strings(
                        &mut r.c,
                        k,
                        binary,
                        &format!("FIELD array {name}"),
                    )?;
                    continue;
                }
                if tuples != n || comps == 0 || comps > 64 {
                    return Err(r.c.err(format!(
                        "FIELD array {name}: {comps} components x {tuples} tuples; expected {n} tuples and 1 to 64 components"
                    )));
                }
                let k = total(r, comps)?;
                let v = r.values(k, &ty, &format!("FIELD array {name}"))?;
                out.push(mk(&name, comps, v));
            }
            Ok(out)
        }
    }
}
