//! VTK XML PolyData (`.vtp`) surfaces: the `Polys` (fan-triangulated) and `Strips` (each
//! triangle of a strip, orientation alternating as VTK defines) of every `Piece`, with the
//! point normals when `PointData` names a `Normals` array (3 components). `Verts` and `Lines`
//! are ignored. Decoding (byte order, header type, compressors, inline/appended, ascii) is
//! the `.vtu` reader's (`io::vtu_data`).

use std::path::Path;

use glam::DVec3;
use roxmltree::Node;

use super::vtu_data::{read_f64, read_i64, read_offsets, Ctx, Expect};
use crate::base::error::{Error, Location, Result};
use crate::surface::{TriangleMesh, BYTES_PER_TRIANGLE};

/// Read a `.vtp` file.
pub fn read_vtp(path: &Path) -> Result<TriangleMesh> {
    let bytes = super::binary::read_companion(path)?;
    parse_vtp(&bytes, path)
}

/// Parse the bytes of a `.vtp` file (`path` names it in errors).
pub fn parse_vtp(bytes: &[u8], path: &Path) -> Result<TriangleMesh> {
    let el = |s: &str| Location::Element(s.to_string());
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(Error::parse(path, Location::None, "empty file"));
    }
    let (head, appended) = super::xml::split_appended(bytes, path)?;
    let doc = super::xml::parse(&head, path)?;
    let root = doc.root_element();
    if root.tag_name().name() != "VTKFile" {
        return Err(Error::parse(
            path,
            el(root.tag_name().name()),
            "the root element is not <VTKFile>",
        ));
    }
    if root.attribute("type") != Some("PolyData") {
        return Err(Error::parse(
            path,
            el("VTKFile"),
            format!(
                "type is {}; a surface file must be PolyData (.vtp)",
                root.attribute("type")
                    .map_or("missing".to_string(), crate::base::text::q)
            ),
        ));
    }
    let ctx = Ctx::from_root(path, root, appended, bytes.len())?;
    let poly = child(root, "PolyData")
        .ok_or_else(|| Error::parse(path, el("VTKFile"), "no <PolyData> element"))?;
    let mut m = TriangleMesh::default();
    let mut normals: Vec<DVec3> = Vec::new();
    let mut any_normals = false;
    for (p, piece) in poly
        .children()
        .filter(|n| n.has_tag_name("Piece"))
        .enumerate()
    {
        read_piece(&ctx, piece, p, &mut m, &mut normals, &mut any_normals)?;
    }
    if any_normals {
        m.normals = Some(normals);
    }
    m.validate()
        .map_err(|msg| Error::parse(path, Location::None, msg))?;
    Ok(m)
}

fn child<'a, 'i>(n: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(name))
}

fn count(ctx: &Ctx, node: Node, loc: &str, name: &str) -> Result<usize> {
    match node.attribute(name) {
        None => Ok(0),
        Some(v) => v.trim().parse().map_err(|_| {
            Error::parse(
                ctx.path,
                Location::Element(loc.to_string()),
                format!(
                    "{name} is {}, expected a non-negative integer",
                    crate::base::text::q(v)
                ),
            )
        }),
    }
}

fn read_piece(
    ctx: &Ctx,
    piece: Node,
    p: usize,
    m: &mut TriangleMesh,
    normals: &mut Vec<DVec3>,
    any_normals: &mut bool,
) -> Result<()> {
    let ploc = format!("Piece {p}");
    let err = |loc: &str, msg: String| Error::parse(ctx.path, Location::Element(loc.into()), msg);
    let n_points = count(ctx, piece, &ploc, "NumberOfPoints")?;
    let base = m.positions.len();
    if base.saturating_add(n_points) > u32::MAX as usize {
        return Err(err(&ploc, "more than 2^32 - 1 points".into()));
    }
    if n_points > 0 {
        let node = child(piece, "Points")
            .and_then(|n| n.children().find(|c| c.has_tag_name("DataArray")))
            .ok_or_else(|| err(&ploc, "no <Points> DataArray".into()))?;
        let loc = format!("{ploc} / Points");
        let v = super::vtu_data::read_points(ctx, node, &loc, n_points)?;
        m.positions
            .extend(v.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])));
    }
    // Point normals, when the PointData names them.
    let pd = child(piece, "PointData");
    let nname = pd.and_then(|n| n.attribute("Normals"));
    let nnode = pd.and_then(|n| {
        n.children().find(|c| {
            c.has_tag_name("DataArray") && c.attribute("Name") == nname && nname.is_some()
        })
    });
    match nnode {
        Some(node) if n_points > 0 => {
            let loc = format!("{ploc} / PointData / Normals");
            let n = super::mul(n_points, 3, "NumberOfPoints").map_err(|e| err(&loc, e))?;
            let desc = format!("{n} (NumberOfPoints {n_points} × 3)");
            let v = read_f64(
                ctx,
                node,
                &loc,
                &Expect {
                    counts: &[n],
                    desc: &desc,
                },
            )?;
            normals.extend(v.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])));
            *any_normals = true;
        }
        _ => normals.extend(std::iter::repeat_n(DVec3::ZERO, n_points)),
    }
    for (section, count_name, strips) in [
        ("Polys", "NumberOfPolys", false),
        ("Strips", "NumberOfStrips", true),
    ] {
        let n_cells = count(ctx, piece, &ploc, count_name)?;
        if n_cells == 0 {
            continue;
        }
        let loc = format!("{ploc} / {section}");
        let sec =
            child(piece, section).ok_or_else(|| err(&ploc, format!("no <{section}> element")))?;
        let named = |name: &str| {
            sec.children()
                .find(|a| a.has_tag_name("DataArray") && a.attribute("Name") == Some(name))
                .ok_or_else(|| err(&loc, format!("no DataArray {name:?}")))
        };
        let offsets = read_offsets(ctx, named("offsets")?, &loc, n_cells, count_name)?;
        let total = offsets.last().copied().unwrap_or(0);
        let n_conn = usize::try_from(total).map_err(|_| {
            err(
                &loc,
                format!("the last offset is {total}, not a connectivity size"),
            )
        })?;
        let desc = format!("{n_conn} (the last offset)");
        let conn = read_i64(
            ctx,
            named("connectivity")?,
            &loc,
            &Expect {
                counts: &[n_conn],
                desc: &desc,
            },
        )?;
        crate::base::budget::check_items(
            || {
                format!(
                    "the triangles of {}",
                    crate::base::text::show_path(ctx.path)
                )
            },
            n_conn as u128,
            BYTES_PER_TRIANGLE,
        )?;
        let mut start = 0usize;
        for (c, &end) in offsets.iter().enumerate() {
            let end = usize::try_from(end).ok().filter(|&e| e >= start && e <= conn.len()).ok_or_else(|| {
                err(&loc, format!("offset {c} is {end}, not between the previous one ({start}) and the connectivity size {}", conn.len()))
            })?;
            let ids = &conn[start..end];
            start = end;
            let mut vid = Vec::with_capacity(ids.len());
            for &i in ids {
                let i = usize::try_from(i)
                    .ok()
                    .filter(|&i| i < n_points)
                    .ok_or_else(|| {
                        err(&loc, format!("cell {c} refers to point {i} of {n_points}"))
                    })?;
                vid.push((base + i) as u32);
            }
            for k in 2..vid.len() {
                m.triangles.push(if !strips {
                    [vid[0], vid[k - 1], vid[k]]
                } else if k % 2 == 0 {
                    [vid[k - 2], vid[k - 1], vid[k]]
                } else {
                    [vid[k - 1], vid[k - 2], vid[k]]
                });
            }
        }
    }
    Ok(())
}
