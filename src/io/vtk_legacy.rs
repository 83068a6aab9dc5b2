//! Legacy VTK (`.vtk`) reader and writer.
//!
//! Reads `# vtk DataFile Version 2.0` … `5.1` files, `ASCII` or `BINARY` (big-endian, data
//! starting after the newline of its keyword line), `DATASET UNSTRUCTURED_GRID` only, with
//! `POINTS`, `CELLS` in the classic layout (`count id…` per cell) and in the 5.1 layout
//! (`OFFSETS` + `CONNECTIVITY`), `CELL_TYPES` (every volume cell type; points, lines and
//! surface cells are skipped with their cell data), and in `POINT_DATA` /
//! `CELL_DATA`: `SCALARS` (with optional `LOOKUP_TABLE`), `COLOR_SCALARS`, `VECTORS`,
//! `NORMALS`, `TEXTURE_COORDINATES`, `TENSORS` (9 components), `TENSORS6`, `GLOBAL_IDS`,
//! `PEDIGREE_IDS` and `FIELD` arrays, which all become fields; `LOOKUP_TABLE` data, dataset-level
//! `FIELD` data, string arrays and `METADATA` blocks (after any array, also inside `FIELD`)
//! are skipped. Names are %-decoded (`%20` is a space). Ghost cells (a `vtkGhostType` cell
//! array) are dropped ([`super::ghosts`]).
//! Types: `char`, `unsigned_char`, `short`, `unsigned_short`, `int`, `unsigned_int`, `long`,
//! `unsigned_long` (8 bytes), `float`, `double`, `vtkIdType` (4 bytes in binary files) and
//! `vtktype(u)int8/16/32/64`, `vtktypefloat32/64`; `bit` and string types give an error.
//! Places are line numbers in ASCII files and byte offsets in BINARY files.

use std::fmt::Write as _;
use std::path::Path;

use super::binary::{self, fmt_f64, read_input, write_atomic, Scalar};
use super::text::{check_utf8, Cursor};
use super::{mul, triples, RawField, RawMesh};
use crate::{Error, Location, Result};

/// Reads a legacy `.vtk` file. See [`parse_vtk`].
pub fn read_vtk(path: &Path) -> Result<RawMesh> {
    parse_vtk(&read_input(path, &super::sniff::VTK_LEGACY)?, path)
}

/// Decodes `%XX` escapes in names.
fn decode_name(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while let Some(&c) = b.get(i) {
        let hex = b
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok());
        match hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
            Some(v) if c == b'%' => {
                out.push(v);
                i += 3;
            }
            _ => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

struct Reader<'a> {
    c: Cursor<'a>,
    binary: bool,
}

/// Attribute data being read: points or cells, with the tuple count.
#[derive(Clone, Copy, PartialEq)]
enum Target {
    None,
    Points(usize),
    Cells(usize),
}

impl<'a> Reader<'a> {
    /// A keyword line: the keyword and the rest of its line, split.
    fn keyword(&mut self) -> Result<Option<(&'a str, Vec<&'a str>, Location)>> {
        let Some(kw) = self.c.token()? else {
            return Ok(None);
        };
        let loc = self.c.tok_loc();
        let args = self
            .c
            .line()?
            .unwrap_or("")
            .split_ascii_whitespace()
            .collect();
        Ok(Some((kw, args, loc)))
    }

    fn ty(&self, name: Option<&&str>, loc: &Location) -> Result<Scalar> {
        let name = name.copied().unwrap_or("");
        Scalar::from_vtk_legacy(name).ok_or_else(|| {
            Error::parse(
                self.c.path,
                loc.clone(),
                format!(
                    "unknown or unsupported data type {}; expected char, unsigned_char, \
                 short, unsigned_short, int, unsigned_int, long, unsigned_long, float, double, \
                 vtkIdType or vtktype*",
                    crate::base::text::q(name)
                ),
            )
        })
    }

    fn count(&self, arg: Option<&&str>, what: &str, loc: &Location) -> Result<usize> {
        let t = arg.copied().unwrap_or("");
        t.parse().map_err(|_| {
            Error::parse(
                self.c.path,
                loc.clone(),
                format!("expected {what}, found {}", crate::base::text::q(t)),
            )
        })
    }

    fn f64s(&mut self, n: usize, ty: Scalar, what: &str) -> Result<Vec<f64>> {
        if self.binary {
            let nb = mul(n, ty.size(), what).map_err(|m| self.c.err_here(m))?;
            let b = self.c.take(nb, what)?;
            Ok(binary::decode_f64(b, ty, true))
        } else {
            self.c.numbers(n, what)
        }
    }

    fn i64s(&mut self, n: usize, ty: Scalar, what: &str) -> Result<Vec<i64>> {
        if ty.is_float() {
            return Err(self.c.err(format!(
                "{what}: a floating-point type is given, expected an integer type"
            )));
        }
        if self.binary {
            let start = self.c.pos();
            let nb = mul(n, ty.size(), what).map_err(|m| self.c.err_here(m))?;
            let b = self.c.take(nb, what)?;
            binary::decode_i64(b, ty, true).map_err(|i| {
                Error::parse(
                    self.c.path,
                    Location::Byte((start + i * ty.size()) as u64),
                    format!("{what}: value {i} is too large"),
                )
            })
        } else {
            self.c.numbers(n, what)
        }
    }

    /// Consumes an optional `LOOKUP_TABLE name` line after `SCALARS`.
    fn optional_lookup_table(&mut self) -> Result<()> {
        if self.binary {
            if self.c.starts_with_ci("LOOKUP_TABLE") {
                self.keyword()?;
            }
        } else {
            let save = self.c.clone();
            match self.c.token()? {
                Some(t) if t.eq_ignore_ascii_case("LOOKUP_TABLE") => {
                    self.c.line()?;
                }
                _ => self.c = save,
            }
        }
        Ok(())
    }
}

/// Parses the bytes of a legacy `.vtk` file; `path` is only used in error messages.
pub fn parse_vtk(bytes: &[u8], path: &Path) -> Result<RawMesh> {
    let mut r = Reader {
        c: Cursor::new(bytes, path),
        binary: false,
    };
    let line1 =
        r.c.line()?
            .ok_or_else(|| Error::parse(path, Location::None, "empty file"))?;
    if !line1
        .trim()
        .to_ascii_lowercase()
        .starts_with("# vtk datafile version")
    {
        return Err(Error::parse(
            path,
            Location::Line(1),
            "not a legacy VTK file: the first line must be `# vtk DataFile Version x.y`",
        ));
    }
    r.c.line()?
        .ok_or_else(|| Error::parse(path, Location::Line(2), "expected a title line"))?;
    let fmt = r.c.line()?.unwrap_or("").trim();
    if fmt.eq_ignore_ascii_case("BINARY") {
        r.binary = true;
        r.c.byte_locs = true;
    } else if fmt.eq_ignore_ascii_case("ASCII") {
        check_utf8(r.c.rest(), r.c.pos(), path)?;
    } else {
        return Err(Error::parse(
            path,
            Location::Line(3),
            format!(
                "expected ASCII or BINARY, found {}",
                crate::base::text::q(fmt)
            ),
        ));
    }
    match r.keyword()? {
        Some((kw, args, loc)) if kw.eq_ignore_ascii_case("DATASET") => {
            let t = args.first().copied().unwrap_or("");
            if !t.eq_ignore_ascii_case("UNSTRUCTURED_GRID") {
                return Err(Error::parse(
                    path,
                    loc,
                    format!(
                        "DATASET is {}; only UNSTRUCTURED_GRID is supported",
                        crate::base::text::q(t)
                    ),
                ));
            }
        }
        _ => return Err(r.c.err("expected `DATASET UNSTRUCTURED_GRID`")),
    }

    let mut points: Option<Vec<[f64; 3]>> = None;
    // Cells as (offsets with a leading 0, connectivity, place of the CELLS line).
    let mut cells: Option<(Vec<i64>, Vec<i64>, Location)> = None;
    let mut types: Option<(Vec<i64>, Location)> = None;
    let mut target = Target::None;
    let mut mesh = RawMesh::default();
    // The first SCALARS (or COLOR_SCALARS) of POINT_DATA and of CELL_DATA: VTK's legacy
    // reader makes these the active scalars and later ones plain arrays.
    let mut active_point: Option<String> = None;
    let mut active_cell: Option<String> = None;

    while let Some((kw, args, loc)) = r.keyword()? {
        let e = |m: String| Error::parse(path, loc.clone(), m);
        let kwu = kw.to_ascii_uppercase();
        let name = || decode_name(args.first().copied().unwrap_or(""));
        // (name, components, type, scale) of an attribute array that follows.
        let mut attr: Option<(String, usize, Scalar, f64)> = None;
        match kwu.as_str() {
            "POINTS" => {
                let n = r.count(args.first(), "the number of points", &loc)?;
                let ty = r.ty(args.get(1), &loc)?;
                let n3 = mul(n, 3, "POINTS").map_err(e)?;
                points = Some(triples(&r.f64s(n3, ty, "POINTS")?));
            }
            "CELLS" => {
                let a = r.count(args.first(), "the number of cells", &loc)?;
                let b = r.count(args.get(1), "the size of the cell list", &loc)?;
                let modern = if r.binary {
                    r.c.starts_with_ci("OFFSETS")
                } else {
                    let save = r.c.clone();
                    let t = r.c.token()?;
                    r.c = save;
                    t.is_some_and(|t| t.eq_ignore_ascii_case("OFFSETS"))
                };
                cells = Some(if modern {
                    let (_, oargs, oloc) =
                        r.keyword()?.ok_or_else(|| e("expected OFFSETS".into()))?;
                    let ty = r.ty(oargs.first(), &oloc)?;
                    let offsets = r.i64s(a, ty, "OFFSETS")?;
                    match r.keyword()? {
                        Some((k, cargs, cloc)) if k.eq_ignore_ascii_case("CONNECTIVITY") => {
                            let ty = r.ty(cargs.first(), &cloc)?;
                            let conn = r.i64s(b, ty, "CONNECTIVITY")?;
                            let ok = offsets.first().is_none_or(|&o| o == 0)
                                && offsets.windows(2).all(|w| w.first() <= w.get(1))
                                && offsets.last().is_none_or(|&o| o == b as i64);
                            if !ok {
                                let m = format!(
                                    "OFFSETS must start at 0, not decrease and end at {b} \
                                     (the CONNECTIVITY size)"
                                );
                                return Err(Error::parse(path, oloc, m));
                            }
                            let offsets = if offsets.is_empty() { vec![0] } else { offsets };
                            (offsets, conn, loc.clone())
                        }
                        _ => return Err(r.c.err("expected CONNECTIVITY after the OFFSETS data")),
                    }
                } else {
                    let list = r.i64s(b, Scalar::I32, "CELLS")?;
                    let mut offsets = Vec::with_capacity(a.min(b).saturating_add(1));
                    offsets.push(0i64);
                    let mut conn = Vec::with_capacity(b);
                    let mut pos = 0usize;
                    for i in 0..a {
                        let cnt = list.get(pos).copied().unwrap_or(-1);
                        let ids = usize::try_from(cnt)
                            .ok()
                            .and_then(|k| list.get(pos + 1..(pos + 1).checked_add(k)?));
                        let Some(ids) = ids else {
                            return Err(e(format!(
                                "cell {i} has vertex count {cnt}, which does not fit in the \
                                 {b} values of the cell list"
                            )));
                        };
                        conn.extend_from_slice(ids);
                        offsets.push(conn.len() as i64);
                        pos += 1 + ids.len();
                    }
                    if pos != b {
                        return Err(e(format!(
                            "the {a} cells use {pos} values but CELLS says {b}"
                        )));
                    }
                    (offsets, conn, loc.clone())
                });
            }
            "CELL_TYPES" => {
                let n = r.count(args.first(), "the number of cell types", &loc)?;
                let t = r.i64s(n, Scalar::I32, "CELL_TYPES")?;
                types = Some((t, loc.clone()));
            }
            "POINT_DATA" | "CELL_DATA" => {
                let n = r.count(args.first(), "a number of tuples", &loc)?;
                let (have, what) = if kwu == "POINT_DATA" {
                    (points.as_ref().map_or(0, Vec::len), "points")
                } else {
                    (
                        cells.as_ref().map_or(0, |c| c.0.len().saturating_sub(1)),
                        "cells",
                    )
                };
                if n != have {
                    return Err(e(format!("{kwu} {n}, but the file has {have} {what}")));
                }
                target = if kwu == "POINT_DATA" {
                    Target::Points(n)
                } else {
                    Target::Cells(n)
                };
            }
            "SCALARS" => {
                let ty = r.ty(args.get(1), &loc)?;
                let nc = if args.len() > 2 {
                    r.count(args.get(2), "a number of components", &loc)?
                } else {
                    1
                };
                r.optional_lookup_table()?;
                note_active(&target, name(), &mut active_point, &mut active_cell);
                attr = Some((name(), nc, ty, 1.0));
            }
            "COLOR_SCALARS" => {
                let nc = r.count(args.get(1), "a number of components", &loc)?;
                let (ty, scale) = if r.binary {
                    (Scalar::U8, 1.0 / 255.0)
                } else {
                    (Scalar::F64, 1.0)
                };
                note_active(&target, name(), &mut active_point, &mut active_cell);
                attr = Some((name(), nc, ty, scale));
            }
            "VECTORS" | "NORMALS" => attr = Some((name(), 3, r.ty(args.get(1), &loc)?, 1.0)),
            "TENSORS" => attr = Some((name(), 9, r.ty(args.get(1), &loc)?, 1.0)),
            "TENSORS6" => attr = Some((name(), 6, r.ty(args.get(1), &loc)?, 1.0)),
            "GLOBAL_IDS" | "PEDIGREE_IDS" => {
                attr = Some((name(), 1, r.ty(args.get(1), &loc)?, 1.0))
            }
            "TEXTURE_COORDINATES" => {
                let nc = r.count(args.get(1), "a dimension", &loc)?;
                attr = Some((name(), nc, r.ty(args.get(2), &loc)?, 1.0));
            }
            "LOOKUP_TABLE" => {
                let n = r.count(args.get(1), "a table size", &loc)?;
                let n4 = mul(n, 4, "LOOKUP_TABLE").map_err(e)?;
                let ty = if r.binary { Scalar::U8 } else { Scalar::F64 };
                r.f64s(n4, ty, "LOOKUP_TABLE")?;
            }
            "FIELD" => {
                let k = r.count(args.get(1), "a number of arrays", &loc)?;
                for _ in 0..k {
                    super::text::skip_legacy_metadata(&mut r.c)?;
                    let (aname, aargs, aloc) = r
                        .keyword()?
                        .ok_or_else(|| r.c.err_here("expected a FIELD array"))?;
                    if aname.eq_ignore_ascii_case("NULL_ARRAY") {
                        continue;
                    }
                    let nc = r.count(aargs.first(), "a number of components", &aloc)?;
                    let nt = r.count(aargs.get(1), "a number of tuples", &aloc)?;
                    if aargs
                        .get(2)
                        .is_some_and(|t| super::text::is_legacy_string_type(t))
                    {
                        let n = mul(nc, nt, "FIELD array").map_err(e)?;
                        // The header line is consumed: the strings start here.
                        let what = format!("FIELD array {}", crate::base::text::q(aname));
                        super::text::skip_legacy_strings(&mut r.c, n, r.binary, &what)?;
                        continue;
                    }
                    let ty = r.ty(aargs.get(2), &aloc)?;
                    let n = mul(nc, nt, "FIELD array").map_err(e)?;
                    let values = r.f64s(
                        n,
                        ty,
                        &format!("FIELD array {}", crate::base::text::q(aname)),
                    )?;
                    let field = RawField {
                        name: decode_name(aname),
                        components: nc,
                        values,
                    };
                    match target {
                        Target::None => {}
                        Target::Points(m) | Target::Cells(m) if m != nt => {
                            return Err(Error::parse(
                                path,
                                aloc,
                                format!(
                                    "array {} has {nt} tuples, expected {m}",
                                    crate::base::text::q(aname)
                                ),
                            ));
                        }
                        Target::Points(_) => mesh.point_fields.push(field),
                        Target::Cells(_) => mesh.cell_fields.push(field),
                    }
                }
            }
            "METADATA" => {
                while let Some(l) = r.c.line()? {
                    if l.trim().is_empty() {
                        break;
                    }
                }
            }
            _ => return Err(e(format!("unknown keyword {}", crate::base::text::q(kw)))),
        }
        if let Some((name, nc, ty, scale)) = attr {
            let n = match target {
                Target::Points(n) | Target::Cells(n) => n,
                Target::None => return Err(e(format!("{kwu} outside POINT_DATA or CELL_DATA"))),
            };
            if nc == 0 {
                return Err(e("0 components".into()));
            }
            let total = mul(n, nc, &kwu).map_err(e)?;
            let mut values = r.f64s(total, ty, &kwu)?;
            if scale != 1.0 {
                values.iter_mut().for_each(|v| *v *= scale);
            }
            let field = RawField {
                name,
                components: nc,
                values,
            };
            match target {
                Target::Points(_) => mesh.point_fields.push(field),
                _ => mesh.cell_fields.push(field),
            }
        }
    }

    mesh.points = points.ok_or_else(|| Error::parse(path, Location::None, "no POINTS section"))?;
    match (cells, types) {
        (None, None) => {}
        (Some((_, _, loc)), None) => {
            return Err(Error::parse(path, loc, "CELLS without CELL_TYPES"))
        }
        (None, Some((_, loc))) => return Err(Error::parse(path, loc, "CELL_TYPES without CELLS")),
        (Some((offsets, conn, loc)), Some((t, tloc))) => {
            let nc = offsets.len().saturating_sub(1);
            if t.len() != nc {
                return Err(Error::parse(
                    path,
                    tloc,
                    format!(
                        "CELL_TYPES has {} entries but CELLS has {nc} cells",
                        t.len()
                    ),
                ));
            }
            if t.contains(&(crate::mesh::cells::vtk::POLYHEDRON as i64)) {
                return Err(Error::parse(
                    path,
                    tloc,
                    "polyhedron cells (type 42) in legacy .vtk files are not supported; write the mesh as .vtu",
                ));
            }
            let c = super::vtk_cells(
                &t,
                offsets.get(1..).unwrap_or(&[]),
                &conn,
                None,
                mesh.points.len(),
                0,
            )
            .map_err(|e| {
                let at = if e.array == super::CellArray::Types {
                    tloc
                } else {
                    loc
                };
                Error::parse(path, at, e.message)
            })?;
            mesh.cells = c.cells;
            mesh.skipped = c.skipped;
            if let Some(k) = &c.kept {
                for f in mesh.cell_fields.iter_mut() {
                    f.values = super::keep_cells(&f.values, f.components, k);
                }
            }
        }
    }
    super::ghosts::drop_ghosts(&mut mesh);
    // The point data's active scalars first (ParaView colours by them first).
    mesh.active_scalars = active_point
        .filter(|a| mesh.point_fields.iter().any(|f| &f.name == a))
        .or(active_cell.filter(|a| mesh.cell_fields.iter().any(|f| &f.name == a)));
    Ok(mesh)
}

/// Record `name` as the active scalars of the section `target` when it has none yet.
fn note_active(
    target: &Target,
    name: String,
    point: &mut Option<String>,
    cell: &mut Option<String>,
) {
    let slot = match target {
        Target::Points(_) => point,
        Target::Cells(_) => cell,
        Target::None => return,
    };
    if slot.is_none() {
        *slot = Some(name);
    }
}

fn encode_name(s: &str) -> String {
    if s.is_empty() {
        return "unnamed".into();
    }
    let mut o = String::new();
    for b in s.bytes() {
        if b.is_ascii_graphic() && b != b'%' {
            o.push(char::from(b));
        } else {
            let _ = write!(o, "%{b:02X}");
        }
    }
    o
}

/// The bytes of a legacy VTK file (version 3.0 layout; 5.1 `OFFSETS`/`CONNECTIVITY` when the
/// mesh has more than 2³¹−1 points) for `mesh`. Points and fields are written as `double`
/// (binary: big-endian), so they read back exactly; 1-, 3- and 9-component fields as
/// `SCALARS`, `VECTORS` and `TENSORS`, others as `FIELD` arrays. Names are %-encoded.
pub fn to_vtk_bytes(mesh: &RawMesh, binary: bool) -> Vec<u8> {
    let mut out: Vec<u8> = Vec::new();
    let modern = mesh.points.len() > i32::MAX as usize;
    let head = format!(
        "# vtk DataFile Version {}\nwritten by tetcast\n{}\nDATASET UNSTRUCTURED_GRID\n",
        if modern { "5.1" } else { "3.0" },
        if binary { "BINARY" } else { "ASCII" }
    );
    out.extend(head.into_bytes());
    let f64s = |out: &mut Vec<u8>, v: &mut dyn Iterator<Item = f64>, per_line: usize| {
        if binary {
            v.for_each(|x| out.extend(x.to_be_bytes()));
        } else {
            let mut s = String::new();
            for (i, x) in v.enumerate() {
                s.push_str(&fmt_f64(x));
                s.push(if (i + 1) % per_line.max(1) == 0 {
                    '\n'
                } else {
                    ' '
                });
            }
            out.extend(s.trim_end().as_bytes());
        }
        out.push(b'\n');
    };
    let ints =
        |out: &mut Vec<u8>, v: &mut dyn Iterator<Item = i64>, per_line: usize, wide: bool| {
            if binary {
                v.for_each(|x| {
                    if wide {
                        out.extend(x.to_be_bytes())
                    } else {
                        out.extend((x as i32).to_be_bytes())
                    }
                });
            } else {
                let mut s = String::new();
                for (i, x) in v.enumerate() {
                    let _ = write!(
                        s,
                        "{x}{}",
                        if (i + 1) % per_line.max(1) == 0 {
                            '\n'
                        } else {
                            ' '
                        }
                    );
                }
                out.extend(s.trim_end().as_bytes());
            }
            out.push(b'\n');
        };
    let (np, nt) = (mesh.points.len(), mesh.cells.len());
    let nids: usize = mesh.cells.iter().map(|(_, ids)| ids.len()).sum();
    out.extend(format!("POINTS {np} double\n").into_bytes());
    f64s(&mut out, &mut mesh.points.iter().flatten().copied(), 3);
    let ids = || {
        mesh.cells
            .iter()
            .flat_map(|(_, ids)| ids.iter().map(|&i| i64::from(i)))
    };
    if modern {
        out.extend(format!("CELLS {} {nids}\nOFFSETS vtktypeint64\n", nt + 1).into_bytes());
        let offsets = std::iter::once(0).chain(mesh.cells.iter().scan(0i64, |o, (_, c)| {
            *o += c.len() as i64;
            Some(*o)
        }));
        ints(&mut out, &mut offsets.into_iter(), 1, true);
        out.extend(b"CONNECTIVITY vtktypeint64\n");
        ints(&mut out, &mut ids(), 4, true);
    } else {
        out.extend(format!("CELLS {nt} {}\n", nt + nids).into_bytes());
        let list = mesh.cells.iter().flat_map(|(_, c)| {
            std::iter::once(c.len() as i64).chain(c.iter().map(|&i| i64::from(i)))
        });
        ints(&mut out, &mut list.into_iter(), 5, false);
    }
    out.extend(format!("CELL_TYPES {nt}\n").into_bytes());
    ints(
        &mut out,
        &mut mesh.cells.iter().map(|(k, _)| i64::from(k.vtk_type())),
        1,
        false,
    );
    for (kw, n, fields) in [
        ("POINT_DATA", np, &mesh.point_fields),
        ("CELL_DATA", nt, &mesh.cell_fields),
    ] {
        if fields.is_empty() {
            continue;
        }
        out.extend(format!("{kw} {n}\n").into_bytes());
        for f in fields {
            let name = encode_name(&f.name);
            let line = match f.components {
                1 => format!("SCALARS {name} double 1\nLOOKUP_TABLE default\n"),
                3 => format!("VECTORS {name} double\n"),
                9 => format!("TENSORS {name} double\n"),
                c => format!(
                    "FIELD FieldData 1\n{name} {c} {} double\n",
                    f.values.len() / c.max(1)
                ),
            };
            out.extend(line.into_bytes());
            f64s(&mut out, &mut f.values.iter().copied(), f.components);
        }
    }
    out
}

/// Writes `mesh` as a legacy `.vtk` file (through `<path>.tmp`). See [`to_vtk_bytes`].
pub fn write_vtk(path: &Path, mesh: &RawMesh, binary: bool) -> Result<()> {
    write_atomic(path, &to_vtk_bytes(mesh, binary))
}
