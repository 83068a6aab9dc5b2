//! Splitting a mesh into pieces by a per-tet owner: what a solver's decomposition gives, for
//! tests and tools (interleaved slabs, any labelling).

use crate::base::error::{Error, Result};
use crate::mesh::field::Association;
use crate::mesh::Mesh;

/// The cells of `mesh` owned by each of `parts` ranks (`owner[t]` for tet `t`, `< parts`),
/// as separate meshes with the mesh's fields (`None` for a part that owns no tet). Each
/// piece keeps the vertices it uses, in the mesh's order, with their coordinates bit for
/// bit, so a ray meets the same tets in the pieces as in the mesh.
pub fn split_by_owner(mesh: &Mesh, owner: &[u32], parts: u32) -> Result<Vec<Option<Mesh>>> {
    if owner.len() != mesh.num_tets() {
        return Err(Error::Mesh(format!(
            "{} owners for {} tets",
            owner.len(),
            mesh.num_tets()
        )));
    }
    if let Some(t) = owner.iter().position(|&o| o >= parts) {
        return Err(Error::Mesh(format!(
            "tet {t} has owner {}, not below {parts}",
            owner[t]
        )));
    }
    let pts = mesh.points();
    let mut out = Vec::with_capacity(parts as usize);
    for part in 0..parts {
        let tets: Vec<u32> = (0..mesh.num_tets() as u32)
            .filter(|&t| owner[t as usize] == part)
            .collect();
        if tets.is_empty() {
            out.push(None);
            continue;
        }
        let mut local = vec![u32::MAX; pts.len()];
        for &t in &tets {
            for v in mesh.tets()[t as usize] {
                local[v as usize] = 0;
            }
        }
        let mut used = Vec::new();
        for (v, l) in local.iter_mut().enumerate() {
            if *l == 0 {
                *l = used.len() as u32;
                used.push(v);
            }
        }
        let points: Vec<[f64; 3]> = used.iter().map(|&v| pts[v].to_array()).collect();
        let cells: Vec<[u32; 4]> = tets
            .iter()
            .map(|&t| mesh.tets()[t as usize].map(|v| local[v as usize]))
            .collect();
        let mut piece = Mesh::from_arrays(&points, &cells)?;
        for f in mesh.fields() {
            let c = f.components;
            let values: Vec<f64> = match f.association {
                Association::Point => used
                    .iter()
                    .flat_map(|&v| f.values[v * c..(v + 1) * c].iter().copied())
                    .collect(),
                Association::Cell => tets
                    .iter()
                    .flat_map(|&t| {
                        f.values[t as usize * c..(t as usize + 1) * c]
                            .iter()
                            .copied()
                    })
                    .collect(),
            };
            piece.set_input_field(&f.name, f.association, c, &values)?;
        }
        out.push(Some(piece));
    }
    Ok(out)
}

/// Owners by slabs: tet `t` goes to `slab % parts`, where `slab` is which of `slabs` equal
/// slabs along `axis` (0, 1, 2) holds its centroid. With `slabs > parts` a ray along the
/// axis crosses the parts in interleaved order (0, 1, …, 0, 1, …).
pub fn slab_owners(mesh: &Mesh, axis: usize, slabs: u32, parts: u32) -> Vec<u32> {
    let (lo, hi) = mesh.bounds();
    let a = axis.min(2);
    let (l, h) = (lo[a], hi[a]);
    let n = slabs.max(1);
    (0..mesh.num_tets() as u32)
        .map(|t| {
            let c = mesh.tet_points(t).iter().map(|p| p[a]).sum::<f64>() / 4.0;
            let k = if h > l {
                (((c - l) / (h - l)) * n as f64).floor() as i64
            } else {
                0
            };
            (k.clamp(0, n as i64 - 1) as u32) % parts.max(1)
        })
        .collect()
}

/// `mesh` as a reader's output: its points, tets and fields in the mesh's order (what
/// [`crate::io::vtu_write`] writes).
pub fn to_raw(mesh: &Mesh) -> crate::mesh::raw::RawMesh {
    let mut raw = crate::mesh::raw::RawMesh::from_tets(
        mesh.points().iter().map(|p| p.to_array()).collect(),
        mesh.tets().to_vec(),
    );
    for f in mesh.fields() {
        let rf = crate::mesh::raw::RawField {
            name: f.name.clone(),
            components: f.components,
            values: f.values.clone(),
        };
        match f.association {
            Association::Point => raw.point_fields.push(rf),
            Association::Cell => raw.cell_fields.push(rf),
        }
    }
    raw
}

/// One file of a `.pvtu` collection: where it goes and its bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedFile {
    /// The file's path.
    pub path: std::path::PathBuf,
    /// Its contents.
    pub bytes: Vec<u8>,
}

/// `pieces` as the files of a `.pvtu` collection at `path`: one `.vtu` per piece beside it
/// (`<stem>_<k>.vtu`, raw appended binary, zlib-compressed), then the `.pvtu` itself
/// declaring the first piece's fields. The caller writes them (the CLI through its output
/// rules; [`write_pvtu`] directly).
pub fn pvtu_files(path: &std::path::Path, pieces: &[&Mesh]) -> Result<Vec<NamedFile>> {
    use crate::io::vtu_write::{to_vtu_bytes, VtuEncoding};
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "piece".into());
    let dir = path.parent().unwrap_or(std::path::Path::new(""));
    let Some(first) = pieces.first() else {
        return Err(Error::Unsupported(
            "a .pvtu needs at least one piece".into(),
        ));
    };
    let mut files = Vec::with_capacity(pieces.len() + 1);
    let mut sources = String::new();
    for (k, p) in pieces.iter().enumerate() {
        let name = format!("{stem}_{k}.vtu");
        files.push(NamedFile {
            path: dir.join(&name),
            bytes: to_vtu_bytes(&to_raw(p), VtuEncoding::AppendedRaw { zlib: true }),
        });
        sources.push_str(&format!("    <Piece Source=\"{}\"/>\n", xml_escape(&name)));
    }
    let declare = |assoc: Association| -> String {
        first
            .fields()
            .iter()
            .filter(|f| f.association == assoc)
            .map(|f| {
                format!(
                    "      <PDataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{}\"/>\n",
                    xml_escape(&f.name),
                    f.components
                )
            })
            .collect()
    };
    let text = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\">\n  <PUnstructuredGrid GhostLevel=\"0\">\n    <PPointData>\n{}    </PPointData>\n    <PCellData>\n{}    </PCellData>\n    <PPoints><PDataArray type=\"Float64\" NumberOfComponents=\"3\"/></PPoints>\n{sources}  </PUnstructuredGrid>\n</VTKFile>\n",
        declare(Association::Point),
        declare(Association::Cell),
    );
    files.push(NamedFile {
        path: path.to_path_buf(),
        bytes: text.into_bytes(),
    });
    Ok(files)
}

/// Write the files of [`pvtu_files`] (plain writes, replacing what is there: for tests and
/// tools; the CLI's `tetcast generate --pieces` applies its output rules).
pub fn write_pvtu(path: &std::path::Path, pieces: &[&Mesh]) -> Result<()> {
    for f in pvtu_files(path, pieces)? {
        std::fs::write(&f.path, &f.bytes).map_err(|e| Error::Io {
            path: f.path.clone(),
            source: e,
        })?;
    }
    Ok(())
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
