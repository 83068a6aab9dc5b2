//! VTK XML ImageData (`.vti`) reader and writer. (Legacy `.vtk` `STRUCTURED_POINTS` files
//! are read by [`crate::io::vtk_points`].)
//!
//! Reads `VTKFile type="ImageData"` of any `version`, `byte_order` LittleEndian or BigEndian,
//! `header_type` UInt32 or UInt64, no compressor or any of VTK's three (zlib, LZ4, LZMA), DataArrays in
//! `ascii`, `binary` (inline base64) and `appended` (raw or base64) format, decoded by the
//! `.vtu` reader's DataArray code. `ImageData` attributes: `WholeExtent="x0 x1 y0 y1 z0 z1"`
//! (required), `Origin` (default 0 0 0), `Spacing` (default 1 1 1) and `Direction` (9 numbers,
//! row-major, default identity). Point `(i, j, k)` of the extent lies at
//! `Origin + Direction · (Spacing ⊙ (i, j, k))`, so a grid whose extent starts at `x0 ≠ 0`
//! has its first point at `Origin + Direction · (Spacing ⊙ (x0, y0, z0))`. Every `Piece`
//! (with its `Extent` inside the whole extent) contributes its `PointData` arrays; points no
//! piece covers are masked. A point array named `vtkValidPointMask` (as ParaView's resampling
//! filters write it) becomes the validity mask (0 = not valid). `CellData` is ignored.
//!
//! The writer stores one Float32 array (masked points as NaN) and `vtkValidPointMask`
//! (UInt8), in one piece, with the encodings of the `.vtu` writer ([`VtuWriteOptions`]).

use std::fmt::Write as _;
use std::path::Path;

use base64::Engine as _;
use glam::{DMat3, DVec3};
use roxmltree::Node;

use super::binary::{self, deflate, fmt_f64, write_atomic};
use super::vtu::{VtuEncoding, VtuWriteOptions};
use super::vtu_data::{array_type, read_f64, Ctx, Expect};
use crate::grid::volume::{checked_points, GridArray, GridData, GridGeometry, Volume};
use crate::{Error, Location, Result};

/// Name of the validity-mask point array (ParaView's convention).
pub const MASK_NAME: &str = "vtkValidPointMask";

/// Read a `.vti` file. See the module docs.
pub fn read_vti(path: &Path) -> Result<GridData> {
    let bytes = binary::read_input(path, &super::sniff::VTK_XML)?;
    parse_vti(&bytes, path)
}

fn el(s: &str) -> Location {
    Location::Element(s.to_string())
}

pub(crate) fn numbers<const N: usize>(
    node: Node,
    attr: &str,
    path: &Path,
    loc: &str,
) -> Result<Option<[f64; N]>> {
    let Some(text) = node.attribute(attr) else {
        return Ok(None);
    };
    let v: Vec<f64> = text
        .split_ascii_whitespace()
        .map(|t| t.parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| {
            Error::parse(
                path,
                el(loc),
                format!("{attr}=\"{text}\" is not a list of numbers"),
            )
        })?;
    let arr: [f64; N] = v.as_slice().try_into().map_err(|_| {
        Error::parse(
            path,
            el(loc),
            format!("{attr}=\"{text}\" has {} numbers, expected {N}", v.len()),
        )
    })?;
    if arr.iter().any(|x| !x.is_finite()) {
        return Err(Error::parse(
            path,
            el(loc),
            format!("{attr}=\"{text}\" is not finite"),
        ));
    }
    Ok(Some(arr))
}

pub(crate) fn extent(node: Node, attr: &str, path: &Path, loc: &str) -> Result<[i64; 6]> {
    let text = node.attribute(attr).ok_or_else(|| {
        Error::parse(
            path,
            el(loc),
            format!("no {attr} attribute (\"x0 x1 y0 y1 z0 z1\")"),
        )
    })?;
    let v: Vec<i64> = text
        .split_ascii_whitespace()
        .map(|t| t.parse::<i64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| {
            Error::parse(
                path,
                el(loc),
                format!("{attr}=\"{text}\" is not 6 integers"),
            )
        })?;
    let e: [i64; 6] = v.as_slice().try_into().map_err(|_| {
        Error::parse(
            path,
            el(loc),
            format!("{attr}=\"{text}\" is not 6 integers"),
        )
    })?;
    for a in 0..3 {
        let len = e[2 * a + 1].checked_sub(e[2 * a]);
        if !len.is_some_and(|l| (0..1 << 32).contains(&l)) {
            return Err(Error::parse(
                path,
                el(loc),
                format!(
                    "{attr}=\"{text}\": axis {a} runs from {} to {}, expected a non-empty range",
                    e[2 * a],
                    e[2 * a + 1]
                ),
            ));
        }
    }
    Ok(e)
}

pub(crate) fn ext_dims(e: &[i64; 6]) -> [usize; 3] {
    [0, 1, 2].map(|a| (e[2 * a + 1] - e[2 * a] + 1) as usize)
}

/// Parse the bytes of a `.vti` file; `path` is only used in messages.
pub fn parse_vti(bytes: &[u8], path: &Path) -> Result<GridData> {
    let (head, appended) = super::xml::split_appended(bytes, path)?;
    let doc = super::xml::parse(&head, path)?;
    let root = doc.root_element();
    let vtk_err = |m: String| Error::parse(path, el("VTKFile"), m);
    if root.tag_name().name() != "VTKFile" {
        return Err(vtk_err(format!(
            "the root element is <{}>, expected <VTKFile>",
            root.tag_name().name()
        )));
    }
    match root.attribute("type") {
        Some("ImageData") => {}
        t => {
            return Err(vtk_err(format!(
                "type is {}; expected \"ImageData\" (.vti)",
                t.map_or("missing".to_string(), crate::base::text::q)
            )))
        }
    }
    let ctx = Ctx::from_root(path, root, appended, bytes.len())?;
    let img = root
        .children()
        .find(|n| n.has_tag_name("ImageData"))
        .ok_or_else(|| vtk_err("no <ImageData> element".into()))?;
    let whole = extent(img, "WholeExtent", path, "ImageData")?;
    let dims = ext_dims(&whole);
    let npts = checked_points(dims)
        .map_err(|m| Error::parse(path, el("ImageData"), format!("WholeExtent: {m}")))?;
    let origin =
        DVec3::from_array(numbers::<3>(img, "Origin", path, "ImageData")?.unwrap_or([0.0; 3]));
    let spacing =
        DVec3::from_array(numbers::<3>(img, "Spacing", path, "ImageData")?.unwrap_or([1.0; 3]));
    let direction = match numbers::<9>(img, "Direction", path, "ImageData")? {
        None => DMat3::IDENTITY,
        Some(d) => DMat3::from_cols_array(&d).transpose(), // row-major in the file
    };
    let first = DVec3::new(whole[0] as f64, whole[2] as f64, whole[4] as f64);
    let origin = origin + direction * (spacing * first);
    let geometry = GridGeometry::try_new(dims, origin, spacing, direction)
        .map_err(|m| Error::parse(path, el("ImageData"), m))?;

    // Decode every piece first (sizes checked against the data), then assemble.
    let mut pieces: Vec<Piece> = Vec::new();
    let mut covered = 0usize;
    for (p, piece) in img
        .children()
        .filter(|n| n.has_tag_name("Piece"))
        .enumerate()
    {
        let loc = format!("Piece {p}");
        let e = extent(piece, "Extent", path, &loc)?;
        if (0..3).any(|a| e[2 * a] < whole[2 * a] || e[2 * a + 1] > whole[2 * a + 1]) {
            return Err(Error::parse(
                path,
                el(&loc),
                format!("Extent {e:?} is not inside WholeExtent {whole:?}"),
            ));
        }
        let pd = ext_dims(&e);
        let n = pd[0] * pd[1] * pd[2];
        covered += n;
        let mut arrays = Vec::new();
        if let Some(data) = piece.children().find(|c| c.has_tag_name("PointData")) {
            for (k, a) in data
                .children()
                .filter(|c| c.has_tag_name("DataArray"))
                .enumerate()
            {
                if array_type(a).is_none() && a.attribute("type").is_some() {
                    continue; // String, Bit, …: not numeric
                }
                let name = a
                    .attribute("Name")
                    .map_or_else(|| format!("unnamed{k}"), str::to_string);
                let loc = format!("Piece {p} / PointData / DataArray \"{name}\"");
                let nc: usize = match a.attribute("NumberOfComponents") {
                    None => 1,
                    Some(t) => t
                        .trim()
                        .parse()
                        .ok()
                        .filter(|&c| (1..=64).contains(&c))
                        .ok_or_else(|| {
                            Error::parse(
                                path,
                                el(&loc),
                                format!(
                                    "NumberOfComponents=\"{t}\": expected an integer in 1..=64"
                                ),
                            )
                        })?,
                };
                let want = [n * nc];
                let desc = format!("{n} points x {nc} components = {}", n * nc);
                let v = read_f64(
                    &ctx,
                    a,
                    &loc,
                    &Expect {
                        counts: &want,
                        desc: &desc,
                    },
                )?;
                arrays.push((name, nc, v));
            }
        }
        pieces.push((e, arrays));
    }
    if pieces.is_empty() {
        return Err(Error::parse(path, el("ImageData"), "no <Piece> element"));
    }
    if covered < npts {
        return Err(Error::parse(
            path,
            el("ImageData"),
            format!("the pieces hold {covered} points, fewer than the {npts} of WholeExtent"),
        ));
    }
    assemble(geometry, &whole, pieces)
}

type Piece = ([i64; 6], Vec<(String, usize, Vec<f64>)>);

/// Place each piece's arrays into whole-extent arrays. Arrays missing from a piece (or with
/// other component counts) are dropped; points no piece covers are masked.
fn assemble(geometry: GridGeometry, whole: &[i64; 6], pieces: Vec<Piece>) -> Result<GridData> {
    let npts = geometry.num_points();
    let names: Vec<(String, usize)> = pieces[0]
        .1
        .iter()
        .filter(|(n, c, _)| {
            pieces
                .iter()
                .all(|p| p.1.iter().any(|(m, k, _)| m == n && k == c))
        })
        .map(|(n, c, _)| (n.clone(), *c))
        .collect();
    let mut covered = vec![false; npts];
    let mut arrays: Vec<GridArray> = names
        .iter()
        .map(|(n, c)| GridArray {
            name: n.clone(),
            components: *c,
            values: vec![f32::NAN; npts * c],
        })
        .collect();
    for (e, parr) in &pieces {
        let pd = ext_dims(e);
        let off = [0, 1, 2].map(|a| (e[2 * a] - whole[2 * a]) as usize);
        for (arr, (name, nc)) in arrays.iter_mut().zip(&names) {
            let Some((_, _, v)) = parr.iter().find(|(m, k, _)| m == name && k == nc) else {
                continue;
            };
            for k in 0..pd[2] {
                for j in 0..pd[1] {
                    for i in 0..pd[0] {
                        let src = i + pd[0] * (j + pd[1] * k);
                        let dst = geometry.linear(i + off[0], j + off[1], k + off[2]);
                        for c in 0..*nc {
                            arr.values[dst * nc + c] = v[src * nc + c] as f32;
                        }
                    }
                }
            }
        }
        for k in 0..pd[2] {
            for j in 0..pd[1] {
                let row = geometry.linear(off[0], j + off[1], k + off[2]);
                covered[row..row + pd[0]].iter_mut().for_each(|c| *c = true);
            }
        }
    }
    let mut valid = if covered.iter().all(|&c| c) {
        None
    } else {
        Some(covered.clone())
    };
    if let Some(pos) = arrays
        .iter()
        .position(|a| a.name == MASK_NAME && a.components == 1)
    {
        let m = arrays.remove(pos);
        let mask: Vec<bool> = m
            .values
            .iter()
            .zip(&covered)
            .map(|(&x, &c)| c && x != 0.0 && !x.is_nan())
            .collect();
        valid = Some(mask);
    }
    Ok(GridData {
        geometry,
        arrays,
        valid,
        any_name: false,
    })
}

/// Write `vol` as a `.vti` file (through a temporary file, renamed when complete).
pub fn write_vti(path: &Path, vol: &Volume, opts: &VtuWriteOptions) -> Result<()> {
    write_atomic(path, &to_vti_bytes(vol, opts))
}

fn put_uint(out: &mut Vec<u8>, v: usize, o: &VtuWriteOptions) {
    match (o.header_uint64, o.big_endian) {
        (true, true) => out.extend((v as u64).to_be_bytes()),
        (true, false) => out.extend((v as u64).to_le_bytes()),
        (false, true) => out.extend((v as u32).to_be_bytes()),
        (false, false) => out.extend((v as u32).to_le_bytes()),
    }
}

/// Header and payload of one binary array (`[nbytes]`, or `[nblocks, block, last, sizes…]`).
fn blocks(data: &[u8], o: &VtuWriteOptions, zlib: bool) -> (Vec<u8>, Vec<u8>) {
    let mut h = Vec::new();
    if !zlib {
        put_uint(&mut h, data.len(), o);
        return (h, data.to_vec());
    }
    let bs = o.zlib_block_size.max(1);
    let parts: Vec<Vec<u8>> = data.chunks(bs).map(deflate).collect();
    put_uint(&mut h, parts.len(), o);
    put_uint(&mut h, bs, o);
    put_uint(
        &mut h,
        if data.len().is_multiple_of(bs) && !data.is_empty() {
            bs
        } else {
            data.len() % bs
        },
        o,
    );
    parts.iter().for_each(|p| put_uint(&mut h, p.len(), o));
    (h, parts.concat())
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The bytes of a `.vti` file for `vol`. See [`write_vti`].
pub fn to_vti_bytes(vol: &Volume, o: &VtuWriteOptions) -> Vec<u8> {
    let g = vol.geometry();
    let d = g.dims();
    let (s, dir, org) = (g.spacing(), g.direction(), g.origin());
    let (format, zlib) = match o.encoding {
        VtuEncoding::Ascii => ("ascii", false),
        VtuEncoding::Binary { zlib } => ("binary", zlib),
        VtuEncoding::AppendedRaw { zlib } | VtuEncoding::AppendedBase64 { zlib } => {
            ("appended", zlib)
        }
    };
    let f = |v: f64| fmt_f64(v);
    let mut x = String::from("<?xml version=\"1.0\"?>\n");
    let _ = writeln!(
        x,
        "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"{}\" header_type=\"{}\"{}>",
        if o.big_endian {
            "BigEndian"
        } else {
            "LittleEndian"
        },
        if o.header_uint64 { "UInt64" } else { "UInt32" },
        if zlib {
            " compressor=\"vtkZLibDataCompressor\""
        } else {
            ""
        }
    );
    let ext = format!("0 {} 0 {} 0 {}", d[0] - 1, d[1] - 1, d[2] - 1);
    let rows = dir.transpose().to_cols_array().map(f).join(" ");
    let _ = writeln!(
        x,
        "  <ImageData WholeExtent=\"{ext}\" Origin=\"{} {} {}\" Spacing=\"{} {} {}\" Direction=\"{rows}\">",
        f(org.x), f(org.y), f(org.z), f(s.x), f(s.y), f(s.z)
    );
    let _ = writeln!(
        x,
        "    <Piece Extent=\"{ext}\">\n      <PointData Scalars=\"{}\">",
        escape(vol.name())
    );
    let b64 = base64::engine::general_purpose::STANDARD;
    let mut appended = Vec::new();
    let vals = vol.values();
    let mask: Vec<u8> = vals.iter().map(|v| u8::from(!v.is_nan())).collect();
    let arrays: [(&str, &str, Vec<u8>, String); 2] = [
        (
            vol.name(),
            "Float32",
            vals.iter()
                .flat_map(|v| {
                    if o.big_endian {
                        v.to_be_bytes()
                    } else {
                        v.to_le_bytes()
                    }
                })
                .collect(),
            if format == "ascii" {
                vals.iter()
                    .map(|v| v.to_string())
                    .collect::<Vec<_>>()
                    .join(" ")
            } else {
                String::new()
            },
        ),
        (
            MASK_NAME,
            "UInt8",
            mask.clone(),
            if format == "ascii" {
                mask.iter()
                    .map(|m| m.to_string())
                    .collect::<Vec<_>>()
                    .join(" ")
            } else {
                String::new()
            },
        ),
    ];
    for (name, ty, bytes, ascii) in &arrays {
        let _ = write!(x, "        <DataArray type=\"{ty}\" Name=\"{}\" NumberOfComponents=\"1\" format=\"{format}\"", escape(name));
        if format == "appended" {
            let _ = writeln!(x, " offset=\"{}\"/>", appended.len());
            let (h, p) = blocks(bytes, o, zlib);
            if matches!(o.encoding, VtuEncoding::AppendedRaw { .. }) {
                appended.extend(h);
                appended.extend(p);
            } else {
                appended.extend(b64.encode(&h).into_bytes());
                appended.extend(b64.encode(&p).into_bytes());
            }
            continue;
        }
        x.push_str(">\n          ");
        if format == "ascii" {
            x.push_str(ascii);
        } else {
            let (h, p) = blocks(bytes, o, zlib);
            x.push_str(&b64.encode(&h));
            x.push_str(&b64.encode(&p));
        }
        x.push_str("\n        </DataArray>\n");
    }
    x.push_str(
        "      </PointData>\n      <CellData>\n      </CellData>\n    </Piece>\n  </ImageData>\n",
    );
    let mut out = x.into_bytes();
    if format == "appended" {
        let enc = if matches!(o.encoding, VtuEncoding::AppendedRaw { .. }) {
            "raw"
        } else {
            "base64"
        };
        out.extend(format!("  <AppendedData encoding=\"{enc}\">\n   _").into_bytes());
        out.extend(appended);
        out.extend(b"\n  </AppendedData>\n");
    }
    out.extend(b"</VTKFile>\n");
    out
}
