//! VTK XML multi-block files (`.vtm`, `type="vtkMultiBlockDataSet"`), as ParaView, VTK's
//! `vtkXMLMultiBlockDataWriter` and OpenFOAM's `foamToVTK` write them: a tree of `<Block>`
//! (and `<Piece>`) elements whose leaves are `<DataSet file=…>` entries naming one file
//! each.
//!
//! Every leaf is read, in document order, and the blocks are merged into one mesh as the
//! pieces of a `.pvtu` are ([`super::collection`]: points equal bit for bit are one point,
//! fields are kept when every block has them with the same components, the others are
//! dropped and counted in [`crate::mesh::raw::Skipped::partial_fields`]). A leaf may be a
//! `.vtu`, a structured `.vts` / `.vtr` / `.vti` (read as hexahedra, [`super::structured`])
//! or another `.vtm` (followed, at most [`MAX_VTM_DEPTH`] files deep; a file that names
//! itself, directly or through others, is an error naming it). Blocks without volume cells
//! (`.vtp` surfaces such as OpenFOAM's boundary patches, 2-D structured grids, a `.vtu` of
//! surface cells) are left out and counted in [`crate::mesh::raw::Skipped::blocks`]; a
//! `<DataSet>` without a `file` (an empty block) is passed over. Any other file type is an
//! error naming it.
//!
//! File names follow the rules of the `.pvtu` reader: relative to the naming file's
//! directory, in it or below it, regular files, and one file named by two leaves is an
//! error (merged, its cells would be there twice). At most
//! [`super::collection::MAX_PIECES`] leaves in all. The active scalars are those of the
//! first block read ([`RawMesh::active_scalars`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use roxmltree::Node;

use super::collection::{self, Merger, MAX_PIECES};
use super::structured::{self, StructuredData};
use super::RawMesh;
use crate::base::text::{q, show_path};
use crate::{Error, Location, Result};

/// Most `.vtm` files nested inside one another (the outer file counts as 1).
pub const MAX_VTM_DEPTH: usize = 8;

/// Reads a `.vtm` file and every block it names into one mesh (see the module docs).
pub fn read_vtm(path: &Path) -> Result<RawMesh> {
    let mut walk = Walk::default();
    walk.file(path)?;
    if walk.volumes == 0 {
        return Err(Error::parse(
            path,
            Location::None,
            format!(
                "no block with volume cells ({} block{} without: surfaces, 2-D grids)",
                walk.skipped_blocks,
                if walk.skipped_blocks == 1 { "" } else { "s" }
            ),
        ));
    }
    let mut out = walk.merger.finish();
    out.skipped.blocks += walk.skipped_blocks;
    Ok(out)
}

/// Every file a `.vtm` names, through nested `.vtm` files (for callers that must not write
/// over an input); what cannot be resolved or read is left out.
pub fn referenced_files(path: &Path) -> Vec<PathBuf> {
    let mut walk = Walk {
        list_only: true,
        ..Walk::default()
    };
    let _ = walk.file(path);
    walk.listed
}

#[derive(Default)]
struct Walk {
    merger: Merger,
    /// The canonical paths of the `.vtm` files being read, outermost first.
    chain: Vec<PathBuf>,
    /// Canonical path of each leaf file read → where it was named, for the message on a
    /// second mention.
    seen: HashMap<PathBuf, String>,
    leaves: usize,
    volumes: usize,
    skipped_blocks: usize,
    /// Only list the files ([`referenced_files`]), reading none but the `.vtm` files.
    list_only: bool,
    listed: Vec<PathBuf>,
}

impl Walk {
    fn file(&mut self, path: &Path) -> Result<()> {
        let real = path.canonicalize().map_err(|e| Error::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        if let Some(outer) = self.chain.last() {
            if self.chain.contains(&real) {
                return Err(Error::parse(
                    path,
                    Location::None,
                    format!(
                        "the multi-block file names itself (through {}): a cycle",
                        show_path(outer)
                    ),
                ));
            }
        }
        if self.chain.len() >= MAX_VTM_DEPTH {
            return Err(Error::parse(
                path,
                Location::None,
                format!(
                    "multi-block files nested more than {MAX_VTM_DEPTH} deep (inside {})",
                    show_path(&self.chain[0])
                ),
            ));
        }
        let text = collection::read_text(path)?;
        let doc = collection::parse_root(&text, path, "vtkMultiBlockDataSet")?;
        let top = doc
            .root_element()
            .children()
            .find(|c| c.has_tag_name("vtkMultiBlockDataSet"))
            .ok_or_else(|| {
                Error::parse(
                    path,
                    Location::Element("VTKFile".into()),
                    "no <vtkMultiBlockDataSet> element",
                )
            })?;
        self.chain.push(real);
        let mut real_dir = None;
        let r = self.children(path, top, "vtkMultiBlockDataSet", &mut real_dir);
        self.chain.pop();
        r
    }

    /// The blocks under `node` (`at` names it in messages); the XML nesting is bounded by
    /// the parser ([`super::xml::MAX_XML_DEPTH`]).
    fn children(
        &mut self,
        path: &Path,
        node: Node,
        at: &str,
        real_dir: &mut Option<PathBuf>,
    ) -> Result<()> {
        for (i, c) in node.children().filter(|c| c.is_element()).enumerate() {
            super::work::step();
            let name = c.tag_name().name();
            let here = format!(
                "{at} / {name} {}",
                c.attribute("index").unwrap_or(&i.to_string())
            );
            match name {
                "Block" | "Piece" => self.children(path, c, &here, real_dir)?,
                "DataSet" => self.leaf(path, c, &here, real_dir)?,
                _ => {} // FieldData and the like: not blocks
            }
        }
        Ok(())
    }

    fn leaf(
        &mut self,
        path: &Path,
        ds: Node,
        at: &str,
        real_dir: &mut Option<PathBuf>,
    ) -> Result<()> {
        let Some(src) = ds.attribute("file") else {
            return Ok(()); // an empty block
        };
        let loc = Location::Element(at.to_string());
        self.leaves += 1;
        if self.leaves > MAX_PIECES {
            return Err(Error::parse(
                path,
                loc,
                format!("more than {MAX_PIECES} data sets"),
            ));
        }
        let file = collection::resolve(path, src, &loc, real_dir)?;
        let ext = file
            .path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        if ext.as_deref() == Some("vtm") {
            if self.list_only {
                self.listed.push(file.path.clone());
            }
            return self.file(&file.path);
        }
        let where_ = format!("{} ({at})", show_path(path));
        if let Some(first) = self.seen.get(&file.real) {
            return Err(Error::parse(
                path,
                loc,
                format!(
                    "{} is named again, after {first}; each block must be a file of its own (merged, its cells would be there twice)",
                    q(src)
                ),
            ));
        }
        self.seen.insert(file.real.clone(), where_);
        if self.list_only {
            self.listed.push(file.path);
            return Ok(());
        }
        let raw = match ext.as_deref() {
            Some("vtu") => super::vtu::read_vtu(&file.path)?,
            Some("vts" | "vtr" | "vti") => match structured::read_structured(&file.path)? {
                StructuredData::Volume(m) => m,
                StructuredData::Flat(_) => {
                    self.skipped_blocks += 1;
                    return Ok(());
                }
            },
            Some("vtp") => {
                self.skipped_blocks += 1;
                return Ok(());
            }
            _ => {
                return Err(Error::parse(
                    path,
                    loc,
                    format!(
                        "{}: a block of this file type is not read; blocks are .vtu, .vts, .vtr, .vti, .vtp or .vtm files",
                        q(src)
                    ),
                ))
            }
        };
        if raw.cells.is_empty() {
            self.skipped_blocks += 1;
            return Ok(());
        }
        self.volumes += 1;
        self.merger.add(raw, &file.path)
    }
}
