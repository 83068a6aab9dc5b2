//! TetGen `.node` + `.ele` reader and writer.
//!
//! `#` starts a comment anywhere on a line; blank lines are ignored.
//!
//! * `.node`: header `<#points> <dimension = 3> [<#attributes> [<#boundary markers 0|1>]]`,
//!   then one line `index x y z [attributes…] [marker]` per point. The index base (0 or 1) is
//!   that of the first point line and indices must be consecutive from it. Boundary markers
//!   are ignored.
//! * `.ele`: header `<#tets> <nodes per tet = 4> [<#region attributes>]`, then one line
//!   `index n1 n2 n3 n4 [attributes…]` per tet, node ids in the `.node` index base (tet indices
//!   are consecutive from 0 or 1). 10-node (quadratic) tets give an error.
//!
//! Point attributes become scalar point fields named `attr0`, `attr1`, … — unless a comment
//! line before the `.node` header names the columns: the last such comment containing the
//! words `x y z` followed by exactly `#attributes` names gives the field names (a name starts
//! with a letter or `_` and contains letters, digits, `_`, `.`, `-`; the list ends at the first
//! other word, so `# sphere_10k: x y z f   (0-based)` names the one attribute `f`). Names must
//! be distinct. Region attributes become cell fields `region`, `region1`, `region2`, …
//!
//! Every line and count is checked: wrong numbers of values, indices that are not
//! consecutive, node ids out of range and data after the last declared entry are errors.

use std::path::{Path, PathBuf};

use super::binary::{fmt_f64, read_companion};
use super::text::check_utf8;
use super::{RawField, RawMesh};
use crate::{Error, Location, Result};

/// The `.node` and `.ele` paths for `path`, which may name either file or their base name
/// (`mesh` or `mesh.1` give `mesh.node`/`mesh.ele` and `mesh.1.node`/`mesh.1.ele`).
pub fn tetgen_paths(path: &Path) -> (PathBuf, PathBuf) {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("node") | Some("ele") => {
            let upper = path.extension().is_some_and(|e| e == "NODE" || e == "ELE");
            let (n, e) = if upper {
                ("NODE", "ELE")
            } else {
                ("node", "ele")
            };
            (path.with_extension(n), path.with_extension(e))
        }
        _ => (append_ext(path, "node"), append_ext(path, "ele")),
    }
}

fn append_ext(path: &Path, ext: &str) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// Reads a TetGen mesh given `foo.node`, `foo.ele` or `foo`. See [`parse_tetgen`].
pub fn read_tetgen(path: &Path) -> Result<RawMesh> {
    let (node_path, ele_path) = tetgen_paths(path);
    // Two files are needed, so neither can be a pipe: both must be regular files.
    let node = read_companion(&node_path)?;
    let ele = read_companion(&ele_path)?;
    parse_tetgen(&node, &ele, &node_path, &ele_path)
}

/// The non-blank lines of a text, comments removed: (1-based line number, tokens).
struct Lines<'a> {
    inner: std::iter::Enumerate<std::str::Lines<'a>>,
    last: usize,
    /// Comment texts seen so far (for the column names).
    comments: Vec<&'a str>,
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        Lines {
            inner: text.lines().enumerate(),
            last: 0,
            comments: Vec::new(),
        }
    }
}

impl<'a> Iterator for Lines<'a> {
    type Item = (usize, Vec<&'a str>);
    fn next(&mut self) -> Option<Self::Item> {
        for (i, line) in self.inner.by_ref() {
            self.last = i + 1;
            let (data, comment) = match line.split_once('#') {
                Some((d, c)) => (d, Some(c)),
                None => (line, None),
            };
            if let Some(c) = comment {
                self.comments.push(c);
            }
            let toks: Vec<&str> = data.split_ascii_whitespace().collect();
            if !toks.is_empty() {
                return Some((i + 1, toks));
            }
        }
        None
    }
}

fn num<T: std::str::FromStr>(
    tok: Option<&&str>,
    what: &str,
    path: &Path,
    line: usize,
) -> Result<T> {
    let t = tok.copied().unwrap_or("");
    t.parse().map_err(|_| {
        Error::parse(
            path,
            Location::Line(line),
            format!("expected {what}, found {}", crate::base::text::q(t)),
        )
    })
}

fn is_name(t: &str) -> bool {
    let mut cs = t.chars();
    cs.next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && cs.all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-'))
}

/// Column names from comments `… x y z NAME…` with exactly `n` names (see the module docs).
fn column_names(comments: &[&str], n: usize) -> Option<Vec<String>> {
    comments.iter().rev().find_map(|c| {
        let toks: Vec<&str> = c.split_ascii_whitespace().collect();
        let at = toks
            .windows(3)
            .position(|w| w == ["x", "y", "z"] || w == ["X", "Y", "Z"])?;
        let names: Vec<String> = toks
            .get(at + 3..)?
            .iter()
            .take_while(|t| is_name(t))
            .map(|t| t.to_string())
            .collect();
        if names.len() != n {
            return None;
        }
        let mut seen = std::collections::HashSet::with_capacity(n);
        names
            .iter()
            .all(|a| seen.insert(a.as_str()))
            .then_some(names)
    })
}

/// Parses the bytes of a `.node` and an `.ele` file; the paths are only used in messages.
pub fn parse_tetgen(node: &[u8], ele: &[u8], node_path: &Path, ele_path: &Path) -> Result<RawMesh> {
    let mut mesh = RawMesh::default();
    let base = parse_node(check_utf8(node, 0, node_path)?, node_path, &mut mesh)?;
    parse_ele(check_utf8(ele, 0, ele_path)?, ele_path, base, &mut mesh)?;
    Ok(mesh)
}

/// Reads the points and attributes; returns the index base.
fn parse_node(text: &str, path: &Path, mesh: &mut RawMesh) -> Result<i64> {
    let err = |line: usize, m: String| Error::parse(path, Location::Line(line), m);
    let mut lines = Lines::new(text);
    let Some((hl, h)) = lines.next() else {
        return Err(Error::parse(
            path,
            Location::None,
            "empty .node file: no header line",
        ));
    };
    let n: usize = num(h.first(), "the number of points", path, hl)?;
    let dim: usize = num(h.get(1), "the dimension (3)", path, hl)?;
    if dim != 3 {
        return Err(err(
            hl,
            format!("dimension is {dim}; only 3-D meshes are supported"),
        ));
    }
    let nattr: usize = if h.len() > 2 {
        num(h.get(2), "the number of attributes", path, hl)?
    } else {
        0
    };
    let nmark: usize = if h.len() > 3 {
        num(
            h.get(3),
            "the number of boundary markers (0 or 1)",
            path,
            hl,
        )?
    } else {
        0
    };
    if nmark > 1 || h.len() > 4 {
        return Err(err(
            hl,
            "expected a header `<#points> 3 <#attributes> <0|1>`".into(),
        ));
    }
    let width = nattr.saturating_add(4 + nmark);
    if n.saturating_mul(width) > text.len() / 2 + 1 || nattr > text.len() {
        return Err(err(
            hl,
            format!(
                "the header claims {n} points with {nattr} attributes, more than the file can hold"
            ),
        ));
    }
    let names = column_names(&lines.comments, nattr)
        .unwrap_or_else(|| (0..nattr).map(|i| format!("attr{i}")).collect());
    let mut attrs: Vec<Vec<f64>> = (0..nattr).map(|_| Vec::with_capacity(n)).collect();
    mesh.points.reserve(n);
    let layout = format!("index, x, y, z, {nattr} attributes, {nmark} boundary markers");
    let kind = Kind {
        one: "point",
        many: "points",
        layout: &layout,
    };
    let base = records(&mut lines, n, width, &kind, path, |l, t| {
        let mut p = [0.0; 3];
        for (k, c) in p.iter_mut().enumerate() {
            *c = num(t.get(1 + k), "a coordinate", path, l)?;
        }
        mesh.points.push(p);
        for (k, a) in attrs.iter_mut().enumerate() {
            a.push(num(t.get(4 + k), "an attribute value", path, l)?);
        }
        Ok(())
    })?;
    mesh.point_fields = names
        .into_iter()
        .zip(attrs)
        .map(|(name, values)| RawField {
            name,
            components: 1,
            values,
        })
        .collect();
    Ok(base)
}

/// What the records of a `.node` or `.ele` file are, for messages.
struct Kind<'a> {
    one: &'a str,
    many: &'a str,
    /// The columns of a record line.
    layout: &'a str,
}

/// Reads the `n` record lines after a header: each must hold `width` values, the first an
/// index counting up from 0 or 1; calls `f(line number, values)` for each, then checks that
/// nothing follows. Returns the index base (0 or 1).
fn records<'a>(
    lines: &mut Lines<'a>,
    n: usize,
    width: usize,
    kind: &Kind,
    path: &Path,
    mut f: impl FnMut(usize, &[&'a str]) -> Result<()>,
) -> Result<i64> {
    let err = |line: usize, m: String| Error::parse(path, Location::Line(line), m);
    let (one, many) = (kind.one, kind.many);
    let mut base = 0;
    for i in 0..n {
        let Some((l, t)) = lines.next() else {
            return Err(err(
                lines.last,
                format!("expected {n} {many}, the file ends after {i}"),
            ));
        };
        if t.len() != width {
            return Err(err(
                l,
                format!(
                    "{one} line has {} values, expected {width} ({})",
                    t.len(),
                    kind.layout
                ),
            ));
        }
        let idx: i64 = num(t.first(), &format!("a {one} index"), path, l)?;
        if i == 0 {
            if idx != 0 && idx != 1 {
                return Err(err(
                    l,
                    format!("the first {one} index is {idx}; expected 0 or 1"),
                ));
            }
            base = idx;
        } else if idx != base + i as i64 {
            return Err(err(
                l,
                format!(
                    "{one} index {idx}, expected {} (indices must be consecutive from {base})",
                    base + i as i64
                ),
            ));
        }
        f(l, &t)?;
    }
    if let Some((l, _)) = lines.next() {
        return Err(err(
            l,
            format!("unexpected data after the {n} {many} declared in the header"),
        ));
    }
    Ok(base)
}

fn parse_ele(text: &str, path: &Path, base: i64, mesh: &mut RawMesh) -> Result<()> {
    let err = |line: usize, m: String| Error::parse(path, Location::Line(line), m);
    let mut lines = Lines::new(text);
    let Some((hl, h)) = lines.next() else {
        return Err(Error::parse(
            path,
            Location::None,
            "empty .ele file: no header line",
        ));
    };
    let n: usize = num(h.first(), "the number of tetrahedra", path, hl)?;
    let npt: usize = num(
        h.get(1),
        "the number of nodes per tetrahedron (4)",
        path,
        hl,
    )?;
    match npt {
        4 => {}
        10 => {
            return Err(err(
                hl,
                "10-node (quadratic) tetrahedra are not supported; expected 4 nodes per tet".into(),
            ))
        }
        k => return Err(err(hl, format!("{k} nodes per tetrahedron; expected 4"))),
    }
    let nreg: usize = if h.len() > 2 {
        num(h.get(2), "the number of region attributes", path, hl)?
    } else {
        0
    };
    if h.len() > 3 {
        return Err(err(
            hl,
            "expected a header `<#tets> 4 <#region attributes>`".into(),
        ));
    }
    let width = nreg.saturating_add(5);
    if n.saturating_mul(width) > text.len() / 2 + 1 || nreg > text.len() {
        return Err(err(hl, format!("the header claims {n} tetrahedra with {nreg} attributes, more than the file can hold")));
    }
    let n_points = mesh.points.len() as i64;
    let mut regs: Vec<Vec<f64>> = (0..nreg).map(|_| Vec::with_capacity(n)).collect();
    let mut tets = Vec::with_capacity(n);
    let layout = format!("index, 4 node ids, {nreg} region attributes");
    let kind = Kind {
        one: "tetrahedron",
        many: "tetrahedra",
        layout: &layout,
    };
    records(&mut lines, n, width, &kind, path, |l, t| {
        let idx: i64 = num(t.first(), "a tetrahedron index", path, l)?;
        let mut tet = [0u32; 4];
        for (k, v) in tet.iter_mut().enumerate() {
            let id: i64 = num(t.get(1 + k), "a node id", path, l)?;
            let local = id.checked_sub(base).filter(|&x| (0..n_points).contains(&x));
            *v = local.and_then(|x| u32::try_from(x).ok()).ok_or_else(|| {
                let have = if n_points == 0 {
                    "no nodes".to_string()
                } else {
                    format!("nodes {base}..={}", base + n_points - 1)
                };
                err(
                    l,
                    format!(
                        "tetrahedron {idx}: node {id} does not exist (the .node file has {have})"
                    ),
                )
            })?;
        }
        tets.push(tet);
        for (k, r) in regs.iter_mut().enumerate() {
            r.push(num(t.get(5 + k), "a region attribute", path, l)?);
        }
        Ok(())
    })?;
    mesh.cells = tets.into();
    mesh.cell_fields = regs
        .into_iter()
        .enumerate()
        .map(|(k, values)| RawField {
            name: if k == 0 {
                "region".into()
            } else {
                format!("region{k}")
            },
            components: 1,
            values,
        })
        .collect();
    Ok(())
}

/// The `.node` and `.ele` bytes for `mesh` (0-based). Point fields are written as attribute
/// columns (a field of `c > 1` components as `c` columns named `<name>_<k>`), named in a
/// header comment (see the module docs; characters other than letters, digits, `_`, `.` and
/// `-` become `_`; no comment if two columns get the same name), so scalar fields with plain
/// names read back with their names. Cell fields become region attributes (read back as `region`,
/// `region1`, …). Numbers are printed so that they read back exactly.
pub fn to_tetgen_bytes(mesh: &RawMesh) -> (Vec<u8>, Vec<u8>) {
    use std::fmt::Write as _;
    let n = mesh.points.len();
    let mut cols: Vec<(String, &RawField, usize)> = Vec::new();
    for f in &mesh.point_fields {
        let mut base: String = f
            .name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-') {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if !is_name(&base) {
            base.insert(0, '_');
        }
        for k in 0..f.components {
            let name = if f.components == 1 {
                base.clone()
            } else {
                format!("{base}_{k}")
            };
            cols.push((name, f, k));
        }
    }
    let mut s = String::new();
    let distinct = cols
        .iter()
        .enumerate()
        .all(|(i, a)| !cols.iter().skip(i + 1).any(|b| b.0 == a.0));
    if distinct {
        s.push_str("# written by tetcast: x y z");
        cols.iter().for_each(|(name, _, _)| {
            s.push(' ');
            s.push_str(name);
        });
        s.push_str("   (0-based)\n");
    }
    let _ = writeln!(s, "{n} 3 {} 0", cols.len());
    let value = |f: &RawField, i: usize, k: usize| {
        f.values
            .get(i * f.components + k)
            .copied()
            .unwrap_or(f64::NAN)
    };
    for (i, p) in mesh.points.iter().enumerate() {
        let _ = write!(
            s,
            "{i} {} {} {}",
            fmt_f64(p[0]),
            fmt_f64(p[1]),
            fmt_f64(p[2])
        );
        for (_, f, k) in &cols {
            let _ = write!(s, " {}", fmt_f64(value(f, i, *k)));
        }
        s.push('\n');
    }
    let mut e = String::from("# written by tetcast: 4 node indices per tet, 0-based\n");
    let ncols: usize = mesh.cell_fields.iter().map(|f| f.components).sum();
    // TetGen holds tets only: other cells are left out.
    let tets: Vec<(usize, &[u32])> = mesh
        .cells
        .iter()
        .enumerate()
        .filter(|(_, (k, ids))| *k == crate::mesh::raw::CellKind::Tetra && ids.len() == 4)
        .map(|(i, (_, ids))| (i, ids))
        .collect();
    let _ = writeln!(e, "{} 4 {ncols}", tets.len());
    for (j, &(i, t)) in tets.iter().enumerate() {
        let _ = write!(e, "{j} {} {} {} {}", t[0], t[1], t[2], t[3]);
        for f in &mesh.cell_fields {
            for k in 0..f.components {
                let _ = write!(e, " {}", fmt_f64(value(f, i, k)));
            }
        }
        e.push('\n');
    }
    (s.into_bytes(), e.into_bytes())
}

/// Writes `<base>.node` and `<base>.ele` (each through a `.tmp` file). See [`to_tetgen_bytes`].
pub fn write_tetgen(base: &Path, mesh: &RawMesh) -> Result<()> {
    let (node, ele) = to_tetgen_bytes(mesh);
    super::output::write_files(&[
        (&append_ext(base, "node"), &node),
        (&append_ext(base, "ele"), &ele),
    ])
}
