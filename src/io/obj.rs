//! Wavefront OBJ surfaces (read with the `tobj` crate) and their MTL materials' diffuse
//! colour (`Kd`, read here, so that every MTL error names its line).
//!
//! Faces are fan-triangulated; points and lines are ignored; positions, normals and
//! texture coordinates with separate indices are made into one index per vertex. Every
//! object's triangles go into one [`TriangleMesh`]; an object with a material that has a
//! `Kd` colour gives its triangles that colour (the others get
//! [`crate::surface::DEFAULT_COLOR`]) when any object has one.

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;

use crate::base::error::{Error, Location, Result};
use crate::base::text::{q, short};
use crate::surface::{TriangleMesh, BYTES_PER_TRIANGLE, DEFAULT_COLOR};

/// Bytes of memory per input byte the OBJ decoding may need at most (the crate's models
/// before they are merged): checked against the budget before parsing.
const BYTES_PER_INPUT_BYTE: u128 = 48;

/// Read an OBJ file (its `mtllib` files relative to it).
pub fn read_obj(path: &Path) -> Result<TriangleMesh> {
    let bytes = super::binary::read_companion(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    parse_obj(&bytes, path, &|name: &str| {
        let p = dir.join(name);
        let b = super::binary::read_companion(&p)?;
        Ok((b, p))
    })
}

/// A material library by the name an OBJ file gives: its bytes and its path (for errors).
pub type MtlLoader<'a> = dyn Fn(&str) -> Result<(Vec<u8>, std::path::PathBuf)> + 'a;

/// Parse OBJ bytes (`path` names the file in errors); `mtl` reads the material libraries.
pub fn parse_obj(bytes: &[u8], path: &Path, mtl: &MtlLoader) -> Result<TriangleMesh> {
    crate::base::budget::check_items(
        || format!("decoding {}", crate::base::text::show_path(path)),
        bytes.len() as u128,
        BYTES_PER_INPUT_BYTE,
    )?;
    if let Err(e) = std::str::from_utf8(bytes) {
        return Err(Error::parse(
            path,
            Location::Byte(e.valid_up_to() as u64),
            "OBJ files are text: invalid UTF-8",
        ));
    }
    let opts = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let mtl_error: RefCell<Option<Error>> = RefCell::new(None);
    let loader = |p: &Path| -> tobj::MTLLoadResult {
        let name = p.to_string_lossy();
        match mtl(&name).and_then(|(b, mp)| parse_mtl(&b, &mp)) {
            Ok(mats) => {
                let mut index = HashMap::new();
                let mut out = Vec::new();
                for (i, (n, kd)) in mats.into_iter().enumerate() {
                    index.insert(n.clone(), i);
                    out.push(tobj::Material {
                        name: n,
                        diffuse: kd,
                        ..Default::default()
                    });
                }
                Ok((out, index))
            }
            Err(e) => {
                mtl_error.borrow_mut().get_or_insert(e);
                Err(tobj::LoadError::GenericFailure)
            }
        }
    };
    let mut reader = bytes;
    let result = tobj::load_obj_buf(&mut reader, &opts, loader);
    if let Some(e) = mtl_error.into_inner() {
        return Err(e);
    }
    let (models, materials) = result
        .map_err(|e| Error::parse(path, Location::None, format!("not a valid OBJ file: {e}")))?;
    let materials = materials.unwrap_or_default();
    let mut m = TriangleMesh::default();
    let mut normals: Vec<DVec3> = Vec::new();
    let mut any_normals = false;
    let mut colors: Vec<Option<[f64; 3]>> = Vec::new();
    let total: usize = models.iter().map(|x| x.mesh.indices.len() / 3).sum();
    crate::base::budget::check_items(
        || {
            format!(
                "{} triangles of {}",
                total,
                crate::base::text::show_path(path)
            )
        },
        total as u128,
        BYTES_PER_TRIANGLE,
    )?;
    for model in &models {
        let mesh = &model.mesh;
        let base = m.positions.len();
        let nv = mesh.positions.len() / 3;
        if base + nv > u32::MAX as usize {
            return Err(Error::parse(
                path,
                Location::None,
                "more than 2^32 - 1 vertices",
            ));
        }
        m.positions.extend(
            mesh.positions
                .chunks_exact(3)
                .map(|p| DVec3::new(p[0], p[1], p[2])),
        );
        if mesh.normals.len() == mesh.positions.len() && nv > 0 {
            any_normals = true;
            normals.extend(
                mesh.normals
                    .chunks_exact(3)
                    .map(|p| DVec3::new(p[0], p[1], p[2])),
            );
        } else {
            normals.extend(std::iter::repeat_n(DVec3::ZERO, nv));
        }
        let kd = mesh
            .material_id
            .and_then(|i| materials.get(i))
            .and_then(|mat| mat.diffuse);
        for t in mesh.indices.chunks_exact(3) {
            if let Some(&bad) = t.iter().find(|&&i| i as usize >= nv) {
                return Err(Error::parse(
                    path,
                    Location::Element(format!("object {}", q(&model.name))),
                    format!("face vertex {bad} of {nv}"),
                ));
            }
            m.triangles
                .push([0, 1, 2].map(|k| (base + t[k] as usize) as u32));
            colors.push(kd);
        }
    }
    if any_normals {
        m.normals = Some(normals);
    }
    if colors.iter().any(|c| c.is_some()) {
        m.colors = Some(
            colors
                .into_iter()
                .map(|c| c.unwrap_or(DEFAULT_COLOR))
                .collect(),
        );
    }
    m.validate()
        .map_err(|msg| Error::parse(path, Location::None, msg))?;
    Ok(m)
}

/// The materials of an MTL file: each `newmtl` name with its `Kd` colour (if any).
pub fn parse_mtl(bytes: &[u8], path: &Path) -> Result<Vec<(String, Option<[f64; 3]>)>> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        Error::parse(
            path,
            Location::Byte(e.valid_up_to() as u64),
            "MTL files are text: invalid UTF-8",
        )
    })?;
    let mut out: Vec<(String, Option<[f64; 3]>)> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let at = Location::Line(i + 1);
        let line = line.split('#').next().unwrap_or("").trim();
        let mut toks = line.split_whitespace();
        match toks.next() {
            Some("newmtl") => {
                let name = line["newmtl".len()..].trim();
                if name.is_empty() {
                    return Err(Error::parse(path, at, "'newmtl' needs a material name"));
                }
                out.push((name.to_string(), None));
            }
            Some("Kd") => {
                let vals: Vec<&str> = toks.collect();
                let Some(cur) = out.last_mut() else {
                    return Err(Error::parse(path, at, "'Kd' before any 'newmtl'"));
                };
                if vals.first() == Some(&"spectral") || vals.first() == Some(&"xyz") {
                    continue; // other colour forms: no colour from this file
                }
                let mut c = [0.0; 3];
                if vals.len() != 3 && vals.len() != 1 {
                    return Err(Error::parse(
                        path,
                        at,
                        format!("'Kd' needs 3 numbers (r g b), found {}", vals.len()),
                    ));
                }
                for k in 0..3 {
                    let s = vals[k.min(vals.len() - 1)];
                    let x: f64 = s.parse().map_err(|_| {
                        Error::parse(
                            path,
                            at.clone(),
                            format!("'Kd': \"{}\" is not a number", short(s)),
                        )
                    })?;
                    if !(0.0..=1.0).contains(&x) {
                        return Err(Error::parse(
                            path,
                            at,
                            format!("'Kd' value {} is outside [0, 1]", crate::base::text::num(x)),
                        ));
                    }
                    c[k] = x;
                }
                cur.1 = Some(c);
            }
            _ => {}
        }
    }
    Ok(out)
}
