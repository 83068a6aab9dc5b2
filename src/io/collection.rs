//! Files that name other files: ParaView's parallel `.pvtu` (the pieces of one mesh, as
//! parallel solvers write them) and `.pvd` collections (time series, each step one or more
//! parts).
//!
//! **`.pvtu`.** Every `<Piece Source=…>` is read as a `.vtu` (any of its encodings), in
//! order. Points exactly equal across pieces (the same coordinates, bit for bit) are one
//! point; the first piece's values win there. Ghost cells are dropped by the `.vtu` reader
//! ([`super::ghosts`]), and the `vtkGhostType` arrays are not fields. The arrays the
//! `<PPointData>` / `<PCellData>` sections declare must be in every piece with the
//! declared number of components (an error names the piece and the array otherwise);
//! without declarations, the first piece's arrays are the reference.
//!
//! **`.pvd`.** `<DataSet timestep=… part=… file=…/>` entries: the steps are the distinct
//! timesteps in file order (entries of the same timestep are parts of one mesh, merged like
//! pieces); a `file` may be any mesh format tetcast reads.
//!
//! Referenced files are resolved against the referencing file's directory and must lie in
//! it or below it (as NRRD's detached data), be regular files, and be at most
//! [`MAX_PIECES`] per file. A file named twice as a piece of one `.pvtu`, or as a part of
//! one `.pvd` step, is an error naming both places (the same file compared by its
//! canonical path): merged, its cells would be there twice. Different steps of a `.pvd`
//! may name the same file (a mesh that does not change).

use std::collections::hash_map::Entry;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use roxmltree::Node;

use super::{RawField, RawMesh};
use crate::base::text::q;
use crate::mesh::raw::Cells;
use crate::{Error, Location, Result};

/// Most pieces a `.pvtu` (or parts a `.pvd` step, or steps a `.pvd`) may name.
pub const MAX_PIECES: usize = 1 << 20;

/// `name`, given in `path`, as a path: relative to `path`'s directory, inside it, a
/// regular file. `loc` places the reference in `path` for messages.
pub(crate) fn referenced_file(path: &Path, name: &str, loc: &Location) -> Result<PathBuf> {
    resolve(path, name, loc, &mut None).map(|r| r.path)
}

/// A file another file names: the path to open and its canonical path (for telling
/// whether two names are the same file).
pub(crate) struct Referenced {
    pub(crate) path: PathBuf,
    pub(crate) real: PathBuf,
}

/// [`referenced_file`] with the canonical path; `real_dir` keeps the canonical directory
/// of `path` from one call to the next (`None` at first), so that a file naming many
/// files has its directory resolved once.
pub(crate) fn resolve(
    path: &Path,
    name: &str,
    loc: &Location,
    real_dir: &mut Option<PathBuf>,
) -> Result<Referenced> {
    let perr = |m: String| Error::parse(path, loc.clone(), m);
    if name.is_empty() {
        return Err(perr("an empty file name".into()));
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let outside = || {
        perr(format!(
            "{} lies outside the directory of {}; referenced files must be in it or below it",
            q(name),
            crate::base::text::show_path(path)
        ))
    };
    // An absolute name, or one whose `..` climb above the directory, is outside whether or
    // not it exists (symbolic links are caught below, on the canonical paths).
    let mut depth = 0i64;
    for c in Path::new(name).components() {
        match c {
            std::path::Component::Normal(_) => depth += 1,
            std::path::Component::ParentDir => depth -= 1,
            std::path::Component::CurDir => {}
            std::path::Component::RootDir | std::path::Component::Prefix(_) => depth = -1,
        }
        if depth < 0 {
            return Err(outside());
        }
    }
    let p = dir.join(name);
    let known_dir = match real_dir.take() {
        Some(d) => Ok(d),
        None => dir.canonicalize(),
    };
    let (real, real_dir) = match (p.canonicalize(), known_dir) {
        (Ok(r), Ok(d)) => (r, real_dir.insert(d)),
        (Err(e), _) | (_, Err(e)) => {
            return Err(perr(format!(
                "{} ({}): {}",
                q(name),
                crate::base::text::show_path(&p),
                crate::base::text::one_line(&e.to_string())
            )))
        }
    };
    if !real.starts_with(&*real_dir) {
        return Err(outside());
    }
    match std::fs::metadata(&real) {
        Ok(m) if m.is_file() => Ok(Referenced { path: p, real }),
        Ok(_) => Err(perr(format!("{} is not a regular file", q(name)))),
        Err(e) => Err(Error::Io { path: p, source: e }),
    }
}

pub(crate) fn parse_root<'i>(
    head: &'i str,
    path: &Path,
    want: &str,
) -> Result<roxmltree::Document<'i>> {
    let doc = super::xml::parse(head, path)?;
    let root = doc.root_element();
    let el = Location::Element("VTKFile".into());
    if root.tag_name().name() != "VTKFile" {
        return Err(Error::parse(
            path,
            Location::Element(root.tag_name().name().to_string()),
            format!(
                "the root element is <{}>, expected <VTKFile>",
                root.tag_name().name()
            ),
        ));
    }
    match root.attribute("type") {
        Some(t) if t == want => Ok(doc),
        Some(t) => Err(Error::parse(
            path,
            el,
            format!("type is {}, expected {want:?}", q(t)),
        )),
        None => Err(Error::parse(
            path,
            el,
            format!("no type attribute; expected type={want:?}"),
        )),
    }
}

pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes = super::binary::read_input(path, &super::sniff::VTK_XML)?;
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(Error::parse(path, Location::None, "empty file"));
    }
    Ok(super::text::check_utf8(&bytes, 0, path)?.to_string())
}

/// The files already named by the pieces of a `.pvtu` (or the parts of a `.pvd` step):
/// a second mention of one is an error naming both.
#[derive(Default)]
struct Distinct {
    /// Canonical path → the 0-based position of the entry that named it first.
    first: HashMap<PathBuf, usize>,
}

impl Distinct {
    /// Records entry `i` naming `file`; `what` (`"piece"`, `"part"`) and `src` (the name
    /// as written) are for the message.
    fn add(
        &mut self,
        file: &Referenced,
        i: usize,
        what: &str,
        src: &str,
        path: &Path,
        loc: &Location,
    ) -> Result<()> {
        super::work::step();
        match self.first.entry(file.real.clone()) {
            Entry::Vacant(v) => {
                v.insert(i);
                Ok(())
            }
            Entry::Occupied(o) => Err(Error::parse(
                path,
                loc.clone(),
                format!(
                    "{what} {i} names {}, the file of {what} {} already; each {what} must be a file of its own (merged, its cells would be there twice)",
                    q(src),
                    o.get()
                ),
            )),
        }
    }
}

/// The arrays a `<PPointData>` / `<PCellData>` section declares: name and components.
struct Declared {
    name: String,
    components: usize,
}

fn declared(grid: Node, section: &str) -> Option<Vec<Declared>> {
    let sec = grid.children().find(|c| c.has_tag_name(section))?;
    Some(
        sec.children()
            .filter(|c| c.has_tag_name("PDataArray"))
            .filter(|c| {
                // String and bit arrays are not fields (the .vtu reader skips them too).
                !matches!(c.attribute("type"), Some("String") | Some("Bit"))
            })
            .map(|c| Declared {
                name: c.attribute("Name").unwrap_or("").to_string(),
                components: c
                    .attribute("NumberOfComponents")
                    .and_then(|v| v.trim().parse().ok())
                    .unwrap_or(1),
            })
            .filter(|d| d.name != super::ghosts::GHOST_ARRAY)
            .collect(),
    )
}

/// Reads a `.pvtu` file and its pieces into one mesh (see the module documentation).
pub fn read_pvtu(path: &Path) -> Result<RawMesh> {
    read_pvtu_pieces(path, |_| true)
}

/// One `<Piece>` of a `.pvtu` file: its file and the cell count its header declares.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PvtuPiece {
    /// The piece's `.vtu` file (resolved against the `.pvtu`'s directory).
    pub file: PathBuf,
    /// `NumberOfCells` of the piece's `<Piece>` element (0 when the header does not say
    /// within its first 64 KiB).
    pub cells: u64,
}

/// The pieces of a `.pvtu` file, in order, with their cell counts read from each piece's
/// header only (for balancing pieces across ranks without reading them).
pub fn pvtu_pieces(path: &Path) -> Result<Vec<PvtuPiece>> {
    let text = read_text(path)?;
    let doc = parse_root(&text, path, "PUnstructuredGrid")?;
    let Some(grid) = doc
        .root_element()
        .children()
        .find(|c| c.has_tag_name("PUnstructuredGrid"))
    else {
        return Err(Error::parse(
            path,
            Location::Element("VTKFile".into()),
            "no <PUnstructuredGrid> element",
        ));
    };
    let mut out = Vec::new();
    let mut distinct = Distinct::default();
    let mut real_dir = None;
    for (i, node) in grid
        .children()
        .filter(|c| c.has_tag_name("Piece"))
        .enumerate()
    {
        if i >= MAX_PIECES {
            return Err(Error::parse(
                path,
                Location::Element("PUnstructuredGrid".into()),
                format!("more than {MAX_PIECES} pieces"),
            ));
        }
        let loc = Location::Element(format!("Piece {i}"));
        let src = node.attribute("Source").ok_or_else(|| {
            Error::parse(path, loc.clone(), "a <Piece> without a Source attribute")
        })?;
        let file = resolve(path, src, &loc, &mut real_dir)?;
        distinct.add(&file, i, "piece", src, path, &loc)?;
        let cells = header_cells(&file.path);
        out.push(PvtuPiece {
            file: file.path,
            cells,
        });
    }
    Ok(out)
}

/// `NumberOfCells="N"` from the first 64 KiB of a `.vtu` file (0 when not found there).
fn header_cells(file: &Path) -> u64 {
    use std::io::Read;
    let mut head = Vec::new();
    if let Ok(f) = std::fs::File::open(file) {
        let _ = f.take(64 * 1024).read_to_end(&mut head);
    }
    let text = String::from_utf8_lossy(&head);
    text.find("NumberOfCells=")
        .and_then(|i| {
            let rest = &text[i + "NumberOfCells=".len()..];
            let rest = rest.strip_prefix(['"', '\'']).unwrap_or(rest);
            let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
            digits.parse().ok()
        })
        .unwrap_or(0)
}

/// Reads the pieces `keep(i)` selects of a `.pvtu` file into one mesh (all of them:
/// [`read_pvtu`]); an empty selection is an error.
pub fn read_pvtu_pieces(path: &Path, keep: impl Fn(usize) -> bool) -> Result<RawMesh> {
    let text = read_text(path)?;
    let doc = parse_root(&text, path, "PUnstructuredGrid")?;
    let grid = doc
        .root_element()
        .children()
        .find(|c| c.has_tag_name("PUnstructuredGrid"))
        .ok_or_else(|| {
            Error::parse(
                path,
                Location::Element("VTKFile".into()),
                "no <PUnstructuredGrid> element",
            )
        })?;
    let sources: Vec<(usize, Node)> = grid
        .children()
        .filter(|c| c.has_tag_name("Piece"))
        .enumerate()
        .collect();
    if sources.len() > MAX_PIECES {
        return Err(Error::parse(
            path,
            Location::Element("PUnstructuredGrid".into()),
            format!("{} pieces, more than {MAX_PIECES}", sources.len()),
        ));
    }
    if sources.is_empty() {
        return Err(Error::parse(
            path,
            Location::Element("PUnstructuredGrid".into()),
            "no <Piece> elements",
        ));
    }
    let point_decl = declared(grid, "PPointData");
    let cell_decl = declared(grid, "PCellData");
    let mut merger = Merger::default();
    let mut distinct = Distinct::default();
    let mut real_dir = None;
    for (i, node) in sources {
        let loc = Location::Element(format!("Piece {i}"));
        let src = node.attribute("Source").ok_or_else(|| {
            Error::parse(path, loc.clone(), "a <Piece> without a Source attribute")
        })?;
        // Every piece is checked (not only the kept ones), so that every rank of a
        // distributed read sees the same error.
        let file = resolve(path, src, &loc, &mut real_dir)?;
        distinct.add(&file, i, "piece", src, path, &loc)?;
        if !keep(i) {
            continue;
        }
        let file = file.path;
        // Ghost cells are dropped by the reader.
        let piece = super::vtu::read_vtu(&file)?;
        check_arrays(path, &loc, &file, &piece, &point_decl, &cell_decl)?;
        merger.add(piece, &file)?;
    }
    let mut out = merger.finish();
    // The .pvtu's own declaration (`<PPointData Scalars=…>`) wins over the first piece's.
    if let Some(a) = super::vtu::declared_active(grid, "PPointData", "PCellData", &out) {
        out.active_scalars = Some(a);
    }
    Ok(out)
}

fn check_arrays(
    path: &Path,
    loc: &Location,
    file: &Path,
    piece: &RawMesh,
    point_decl: &Option<Vec<Declared>>,
    cell_decl: &Option<Vec<Declared>>,
) -> Result<()> {
    for (decl, fields, what) in [
        (point_decl, &piece.point_fields, "point"),
        (cell_decl, &piece.cell_fields, "cell"),
    ] {
        let Some(decl) = decl else { continue };
        let by_name = first_by_name(fields);
        for d in decl {
            super::work::step();
            match by_name.get(d.name.as_str()).copied() {
                Some(f) if f.components == d.components => {}
                Some(f) => {
                    return Err(Error::parse(
                        path,
                        loc.clone(),
                        format!(
                            "{what} array {} has {} components in {}, the .pvtu declares {}",
                            q(&d.name),
                            f.components,
                            crate::base::text::show_path(file),
                            d.components
                        ),
                    ))
                }
                None => {
                    return Err(Error::parse(
                        path,
                        loc.clone(),
                        format!(
                            "{what} array {} declared by the .pvtu is not in {}",
                            q(&d.name),
                            crate::base::text::show_path(file)
                        ),
                    ))
                }
            }
        }
    }
    Ok(())
}

/// The first field of each name.
fn first_by_name(fields: &[RawField]) -> HashMap<&str, &RawField> {
    let mut m = HashMap::with_capacity(fields.len());
    for f in fields {
        super::work::step();
        m.entry(f.name.as_str()).or_insert(f);
    }
    m
}

/// Merges pieces: exactly equal points become one, cells are renumbered, fields kept when
/// every piece has them with the same components (the first piece's arrays, in order).
#[derive(Default)]
pub(crate) struct Merger {
    out: RawMesh,
    index: HashMap<[u64; 3], u32>,
    pieces: usize,
    /// Every (point data?, name) some piece gave, for counting the fields dropped
    /// ([`crate::mesh::raw::Skipped::partial_fields`]).
    offered: std::collections::HashSet<(bool, String)>,
}

impl Merger {
    /// Add one piece; `file` names it in messages.
    pub(crate) fn add(&mut self, piece: RawMesh, file: &Path) -> Result<()> {
        let RawMesh {
            points,
            cells,
            point_fields,
            cell_fields,
            skipped,
            active_scalars,
            ..
        } = piece;
        for (point, fields) in [(true, &point_fields), (false, &cell_fields)] {
            for f in fields {
                super::work::step();
                if !self.offered.contains(&(point, f.name.clone())) {
                    self.offered.insert((point, f.name.clone()));
                }
            }
        }
        if self.pieces == 0 {
            // The first piece's active scalars (checked against the merged fields in
            // `finish`).
            self.out.active_scalars = active_scalars;
        }
        crate::base::budget::check_items(
            || {
                format!(
                    "{} points of the pieces",
                    self.out.points.len() + points.len()
                )
            },
            (self.out.points.len() + points.len()) as u128,
            24 + 24,
        )?;
        // Map every point of the piece to a merged point.
        let mut map = Vec::with_capacity(points.len());
        let mut fresh = Vec::new();
        for (i, p) in points.iter().enumerate() {
            let key = p.map(|c| if c == 0.0 { 0 } else { c.to_bits() });
            let next = self.out.points.len() as u32;
            let id = *self.index.entry(key).or_insert_with(|| {
                fresh.push(i);
                next + fresh.len() as u32 - 1
            });
            map.push(id);
        }
        let first = self.pieces == 0;
        self.pieces += 1;
        self.out.points.extend(fresh.iter().map(|&i| points[i]));
        // Fields: the first piece's set; later pieces must have each with the same
        // components, else the field is dropped.
        merge_fields(
            &mut self.out.point_fields,
            point_fields,
            first,
            |vals, c| {
                fresh
                    .iter()
                    .flat_map(|&i| vals[i * c..(i + 1) * c].to_vec())
                    .collect()
            },
        );
        merge_fields(&mut self.out.cell_fields, cell_fields, first, |vals, _| {
            vals.to_vec()
        });
        append_cells(&mut self.out.cells, &cells, &map)
            .map_err(|m| Error::parse(file, Location::None, m))?;
        self.out.skipped.merge(&skipped);
        Ok(())
    }

    /// The merged mesh.
    pub(crate) fn finish(self) -> RawMesh {
        let mut out = self.out;
        let np = out.points.len();
        let nc = out.cells.len();
        out.point_fields
            .retain(|f| f.values.len() == np * f.components);
        out.cell_fields
            .retain(|f| f.values.len() == nc * f.components);
        let kept = out.point_fields.len() + out.cell_fields.len();
        out.skipped.partial_fields += self.offered.len().saturating_sub(kept);
        super::settle_active_scalars(&mut out);
        out
    }
}

/// Append `new` fields' values (transformed by `take`) to `have`; on the first piece take
/// the set; later, a field missing or with other components poisons (drops) the merged one.
fn merge_fields(
    have: &mut Vec<RawField>,
    new: Vec<RawField>,
    first: bool,
    take: impl Fn(&[f64], usize) -> Vec<f64>,
) {
    if first {
        for f in new {
            let values = take(&f.values, f.components);
            have.push(RawField { values, ..f });
        }
        return;
    }
    let mut by_key: HashMap<(&str, usize), &RawField> = HashMap::with_capacity(new.len());
    for f in &new {
        super::work::step();
        by_key.entry((f.name.as_str(), f.components)).or_insert(f);
    }
    for h in have.iter_mut() {
        super::work::step();
        match by_key.get(&(h.name.as_str(), h.components)).copied() {
            Some(f) => {
                let v = take(&f.values, f.components);
                h.values.extend(v);
            }
            None => h.components = usize::MAX, // dropped in `finish`
        }
    }
    have.retain(|h| h.components != usize::MAX);
}

/// Append `cells` to `out` with vertex ids mapped through `map` (polyhedron face streams
/// keep their counts).
fn append_cells(out: &mut Cells, cells: &Cells, map: &[u32]) -> std::result::Result<(), String> {
    let m = |v: u32| {
        map.get(v as usize).copied().ok_or_else(|| {
            format!(
                "a cell uses point {v}, outside the piece's {} points",
                map.len()
            )
        })
    };
    if let (Some(_), Some(b)) = (out.tets(), cells.tets()) {
        let mut mapped = Vec::with_capacity(b.len());
        for t in b {
            mapped.push([m(t[0])?, m(t[1])?, m(t[2])?, m(t[3])?]);
        }
        if let Some(t) = out.tets_mut() {
            t.extend(mapped);
            return Ok(());
        }
    }
    let mut ids = Vec::new();
    for (kind, cell) in cells.iter() {
        ids.clear();
        if kind.vtk_type() == crate::mesh::cells::vtk::POLYHEDRON {
            // n_faces, (n, ids…)…
            ids.push(*cell.first().unwrap_or(&0));
            let mut i = 1;
            while i < cell.len() {
                let n = cell[i] as usize;
                ids.push(cell[i]);
                for &v in cell.iter().skip(i + 1).take(n) {
                    ids.push(m(v)?);
                }
                i += n + 1;
            }
        } else {
            for &v in cell {
                ids.push(m(v)?);
            }
        }
        out.push(kind, &ids);
    }
    Ok(())
}

/// Whether `p` names a `.pvd` collection.
pub fn is_pvd(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("pvd"))
}

/// One step of a `.pvd` collection.
#[derive(Debug, Clone, PartialEq)]
pub struct CollectionStep {
    /// The `timestep` attribute (the step's position when absent).
    pub time: f64,
    /// The files of its parts, in file order.
    pub files: Vec<PathBuf>,
}

/// Reads the entries of a `.pvd` collection (the files are checked to exist, not read).
pub fn read_pvd(path: &Path) -> Result<Vec<CollectionStep>> {
    let text = read_text(path)?;
    let doc = parse_root(&text, path, "Collection")?;
    let coll = doc
        .root_element()
        .children()
        .find(|c| c.has_tag_name("Collection"))
        .ok_or_else(|| {
            Error::parse(
                path,
                Location::Element("VTKFile".into()),
                "no <Collection> element",
            )
        })?;
    let mut steps: Vec<CollectionStep> = Vec::new();
    // The step of each (non-empty) timestep text, and the files of each step.
    let mut step_of: HashMap<String, usize> = HashMap::new();
    let mut parts: Vec<Distinct> = Vec::new();
    let mut real_dir = None;
    for (i, ds) in coll
        .children()
        .filter(|c| c.has_tag_name("DataSet"))
        .enumerate()
    {
        if i >= MAX_PIECES {
            return Err(Error::parse(
                path,
                Location::Element("Collection".into()),
                format!("more than {MAX_PIECES} data sets"),
            ));
        }
        let loc = Location::Element(format!("Collection / DataSet {i}"));
        let src = ds.attribute("file").ok_or_else(|| {
            Error::parse(path, loc.clone(), "a <DataSet> without a file attribute")
        })?;
        if is_pvd(Path::new(src)) {
            return Err(Error::parse(
                path,
                loc,
                format!(
                    "{}: a collection inside a collection is not supported",
                    q(src)
                ),
            ));
        }
        let file = resolve(path, src, &loc, &mut real_dir)?;
        let key = ds.attribute("timestep").unwrap_or("").trim().to_string();
        let time = if key.is_empty() {
            steps.len() as f64
        } else {
            key.parse::<f64>()
                .ok()
                .filter(|t| t.is_finite())
                .ok_or_else(|| {
                    Error::parse(
                        path,
                        loc.clone(),
                        format!("timestep {} is not a finite number", q(&key)),
                    )
                })?
        };
        super::work::step();
        let known = if key.is_empty() {
            None
        } else {
            step_of.get(&key).copied()
        };
        let s = match known {
            Some(s) => s,
            None => {
                let s = steps.len();
                if !key.is_empty() {
                    step_of.insert(key, s);
                }
                steps.push(CollectionStep {
                    time,
                    files: Vec::new(),
                });
                parts.push(Distinct::default());
                s
            }
        };
        let part = steps[s].files.len();
        parts[s].add(&file, part, "part", src, path, &loc)?;
        steps[s].files.push(file.path);
    }
    if steps.is_empty() {
        return Err(Error::parse(
            path,
            Location::Element("Collection".into()),
            "no <DataSet> entries",
        ));
    }
    Ok(steps)
}

/// Reads the parts of one collection step into one mesh (merged like `.pvtu` pieces).
pub fn read_step(step: &CollectionStep, opts: &super::ReadOptions) -> Result<RawMesh> {
    if let [one] = step.files.as_slice() {
        return super::read_mesh_with(one, opts);
    }
    let mut merger = Merger::default();
    for f in &step.files {
        let part = super::read_mesh_with(f, opts)?;
        merger.add(part, f)?;
    }
    Ok(merger.finish())
}

/// Every file a `.pvtu` or `.pvd` names (and, for a `.pvd`, what those name), for callers
/// that must not write over an input; files that cannot be resolved are left out.
pub fn referenced_files(path: &Path) -> Vec<PathBuf> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let Ok(text) = read_text(path) else {
        return Vec::new();
    };
    let Ok(doc) = super::xml::parse(&text, path) else {
        return Vec::new();
    };
    let (tag, attr) = if ext.as_deref() == Some("pvd") {
        ("DataSet", "file")
    } else {
        ("Piece", "Source")
    };
    let mut out = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for n in doc
        .descendants()
        .filter(|n| n.has_tag_name(tag))
        .take(MAX_PIECES)
    {
        let Some(f) = n.attribute(attr) else { continue };
        super::work::step();
        if !seen.insert(f) {
            continue; // the same name again (a step's mesh reused): listed already
        }
        if let Ok(p) = referenced_file(path, f, &Location::None) {
            if is_pvd(&p) {
                continue; // refused by the reader; never followed (no cycles)
            }
            out.extend(super::input_files(&p));
        }
    }
    out
}
