//! STL surfaces, binary and ASCII. A file that starts with `solid` is ASCII unless its size
//! is exactly that of a binary file with the triangle count in its header (some binary
//! writers start the 80-byte header with `solid`). Facet normals are ignored (the triangle's
//! own normal is used); every triangle has its own three vertices.

use std::path::Path;

use glam::DVec3;

use super::text::Cursor;
use crate::base::error::{Error, Location, Result};
use crate::base::text::short;
use crate::surface::{TriangleMesh, BYTES_PER_TRIANGLE, BYTES_PER_VERTEX};

/// Read an STL file.
pub fn read_stl(path: &Path) -> Result<TriangleMesh> {
    let bytes = super::binary::read_companion(path)?;
    parse_stl(&bytes, path)
}

/// Parse STL bytes (`path` names the file in errors).
pub fn parse_stl(bytes: &[u8], path: &Path) -> Result<TriangleMesh> {
    let binary_count = bytes
        .get(80..84)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64);
    let is_binary_size = binary_count.is_some_and(|n| 84 + 50 * n == bytes.len() as u64);
    let starts_solid = bytes
        .get(..5)
        .is_some_and(|b| b.eq_ignore_ascii_case(b"solid"));
    if starts_solid && !is_binary_size {
        return parse_ascii(bytes, path);
    }
    let Some(n) = binary_count else {
        return Err(Error::parse(
            path,
            Location::Byte(bytes.len() as u64),
            format!(
                "a binary STL file has an 84-byte header, this file has {} bytes (an ASCII STL file starts with 'solid')",
                bytes.len()
            ),
        ));
    };
    if !is_binary_size {
        return Err(Error::parse(
            path,
            Location::Byte(80),
            format!(
                "the header claims {n} triangles ({} bytes), the file has {} bytes",
                84 + 50 * n,
                bytes.len()
            ),
        ));
    }
    check(path, n)?;
    let mut m = TriangleMesh::default();
    m.positions.reserve(3 * n as usize);
    m.triangles.reserve(n as usize);
    for (i, rec) in bytes[84..].chunks_exact(50).enumerate() {
        let f = |k: usize| {
            let b = &rec[12 + 4 * k..16 + 4 * k];
            f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64
        };
        for v in 0..3 {
            m.positions
                .push(DVec3::new(f(3 * v), f(3 * v + 1), f(3 * v + 2)));
        }
        let b = 3 * i as u32;
        m.triangles.push([b, b + 1, b + 2]);
    }
    finish(m, path)
}

fn check(path: &Path, n: u64) -> Result<()> {
    crate::base::budget::check_items(
        || format!("{n} triangles of {}", crate::base::text::show_path(path)),
        n as u128,
        BYTES_PER_TRIANGLE + 3 * BYTES_PER_VERTEX,
    )
}

fn finish(m: TriangleMesh, path: &Path) -> Result<TriangleMesh> {
    if let Some(i) = m.positions.iter().position(|p| !p.is_finite()) {
        return Err(Error::parse(
            path,
            Location::Element(format!("triangle {}", i / 3)),
            "a vertex coordinate is not finite",
        ));
    }
    m.validate()
        .map_err(|msg| Error::parse(path, Location::None, msg))?;
    Ok(m)
}

fn parse_ascii(bytes: &[u8], path: &Path) -> Result<TriangleMesh> {
    // A facet takes at least ~100 bytes of text; the bound keeps the reservation honest.
    check(path, bytes.len() as u64 / 60 + 1)?;
    let mut c = Cursor::new(bytes, path);
    let mut m = TriangleMesh::default();
    let mut solids = 0;
    loop {
        match c.token()? {
            None if solids > 0 => break,
            None => return Err(c.err_here("expected 'solid', found the end of the file")),
            Some(t) if t.eq_ignore_ascii_case("solid") => {
                c.end_line(); // the solid's name
                solids += 1;
            }
            Some(t) => {
                return Err(c.err(format!("expected 'solid', found \"{}\"", short(t))));
            }
        }
        loop {
            let t = c.expect("'facet' or 'endsolid'")?;
            if t.eq_ignore_ascii_case("endsolid") {
                c.end_line();
                break;
            }
            if !t.eq_ignore_ascii_case("facet") {
                return Err(c.err(format!(
                    "expected 'facet' or 'endsolid', found \"{}\"",
                    short(t)
                )));
            }
            word(&mut c, "normal")?;
            c.numbers::<f64>(3, "facet normal")?;
            word(&mut c, "outer")?;
            word(&mut c, "loop")?;
            for _ in 0..3 {
                word(&mut c, "vertex")?;
                let v = c.numbers::<f64>(3, "vertex")?;
                if !v.iter().all(|x| x.is_finite()) {
                    return Err(c.err("vertex coordinates must be finite"));
                }
                m.positions.push(DVec3::new(v[0], v[1], v[2]));
            }
            word(&mut c, "endloop")?;
            word(&mut c, "endfacet")?;
            let b = m.positions.len() as u32 - 3;
            m.triangles.push([b, b + 1, b + 2]);
        }
    }
    finish(m, path)
}

fn word(c: &mut Cursor, w: &str) -> Result<()> {
    let t = c.expect(&format!("'{w}'"))?;
    if t.eq_ignore_ascii_case(w) {
        Ok(())
    } else {
        Err(c.err(format!("expected '{w}', found \"{}\"", short(t))))
    }
}
