//! Grid readers and writer: `.vti` round trips in every encoding, NRRD variants, legacy
//! `STRUCTURED_POINTS`, and clear errors for bad headers and data.

use crate::common;

use std::io::Write;
use std::path::Path;

use common::bin::Scratch;
use glam::{DMat3, DVec3};
use tetcast::grid::{GridData, GridGeometry, Volume};
use tetcast::io::grids::read_grid;
use tetcast::io::nrrd::{parse_nrrd, read_nrrd};
use tetcast::io::vti::{parse_vti, to_vti_bytes};
use tetcast::io::vtk_points::parse_structured_points;
use tetcast::io::vtu::{VtuEncoding, VtuWriteOptions};
use tetcast::mesh::Component;
use tetcast::{Error, Location};

fn rotated_volume() -> Volume {
    let (c, s) = (0.6f64, 0.8f64);
    let dir = DMat3::from_cols(DVec3::new(c, s, 0.0), DVec3::new(-s, c, 0.0), DVec3::Z);
    let geo = GridGeometry::new(
        [4, 3, 5],
        DVec3::new(0.5, -1.25, 2.0),
        DVec3::new(0.1, 0.2, 0.3),
        dir,
    )
    .unwrap();
    let vals: Vec<f32> = (0..geo.num_points())
        .map(|i| (i as f32 * 0.37).sin() * 100.0)
        .collect();
    let valid: Vec<bool> = (0..geo.num_points()).map(|i| i % 7 != 3).collect();
    Volume::new(geo, "density & co", vals, Some(&valid)).unwrap()
}

fn same_volume(a: &Volume, b: &Volume) {
    let (ga, gb) = (a.geometry(), b.geometry());
    assert_eq!(ga.dims(), gb.dims());
    assert!(
        (ga.origin() - gb.origin()).length() < 1e-12,
        "{} vs {}",
        ga.origin(),
        gb.origin()
    );
    assert!(
        ga.axes().abs_diff_eq(gb.axes(), 1e-12),
        "{:?} vs {:?}",
        ga.axes(),
        gb.axes()
    );
    assert_eq!(a.name(), b.name());
    for (x, y) in a.values().iter().zip(b.values()) {
        assert!(
            x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()),
            "{x} vs {y}"
        );
    }
}

fn parse_err(r: tetcast::Result<GridData>) -> (Location, String) {
    match r {
        Err(Error::Parse {
            location, message, ..
        }) => (location, message),
        Err(e) => panic!("expected a parse error, got {e}"),
        Ok(_) => panic!("expected a parse error, got a grid"),
    }
}

#[test]
fn vti_round_trip_every_encoding() {
    let scratch = Scratch::new("grid-io-vti");
    let vol = rotated_volume();
    let mut encs = vec![VtuEncoding::Ascii];
    for zlib in [false, true] {
        encs.extend([
            VtuEncoding::Binary { zlib },
            VtuEncoding::AppendedRaw { zlib },
            VtuEncoding::AppendedBase64 { zlib },
        ]);
    }
    for enc in encs {
        for (big, h64, block) in [(false, true, 32768), (true, false, 100), (false, false, 7)] {
            let o = VtuWriteOptions {
                encoding: enc,
                big_endian: big,
                header_uint64: h64,
                zlib_block_size: block,
            };
            let bytes = to_vti_bytes(&vol, &o);
            let g =
                parse_vti(&bytes, Path::new("mem.vti")).unwrap_or_else(|e| panic!("{enc:?}: {e}"));
            assert!(g.valid.is_some(), "vtkValidPointMask becomes the mask");
            assert_eq!(g.arrays.len(), 1);
            let back = g.volume("density & co", Component::Magnitude).unwrap();
            same_volume(&vol, &back);
            assert_eq!(back.num_valid(), vol.num_valid());
        }
    }
    // And through a file with read_grid.
    let p = scratch.path("rot.vti");
    tetcast::io::vti::write_vti(
        &p,
        &vol,
        &VtuWriteOptions::new(VtuEncoding::Binary { zlib: true }),
    )
    .unwrap();
    same_volume(
        &vol,
        &read_grid(&p)
            .unwrap()
            .volume("density & co", Component::Magnitude)
            .unwrap(),
    );
}

#[test]
fn vti_extent_offset_pieces_and_direction() {
    // Extent starting at (1, 0, 2), two pieces sharing the plane x = 2, a 90° direction.
    let text = r#"<?xml version="1.0"?>
<VTKFile type="ImageData" version="0.1" byte_order="LittleEndian">
  <ImageData WholeExtent="1 3 0 1 2 3" Origin="10 20 30" Spacing="0.5 2 4" Direction="0 -1 0 1 0 0 0 0 1">
    <Piece Extent="1 2 0 1 2 3"><PointData>
      <DataArray type="Float64" Name="v" format="ascii">0 1 10 11 100 101 110 111</DataArray>
      <DataArray type="Int32" Name="w" NumberOfComponents="2" format="ascii">1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16</DataArray>
    </PointData></Piece>
    <Piece Extent="2 3 0 1 2 3"><PointData>
      <DataArray type="Float32" Name="v" format="ascii">1 2 11 12 101 102 111 112</DataArray>
    </PointData></Piece>
  </ImageData>
</VTKFile>"#;
    let g = parse_vti(text.as_bytes(), Path::new("p.vti")).unwrap();
    assert_eq!(g.arrays.len(), 1, "'w' is not in every piece: dropped");
    let v = g.volume("v", Component::Magnitude).unwrap();
    let geo = v.geometry();
    assert_eq!(geo.dims(), [3, 2, 2]);
    // Point (0,0,0) of the grid is extent index (1, 0, 2): Origin + D·(0.5, 0, 8).
    let d = DMat3::from_cols(
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(-1.0, 0.0, 0.0),
        DVec3::Z,
    );
    assert!(
        (geo.origin() - (DVec3::new(10.0, 20.0, 30.0) + d * DVec3::new(0.5, 0.0, 8.0))).length()
            < 1e-12
    );
    assert!((geo.point(1, 0, 0) - geo.origin() - DVec3::new(0.0, 0.5, 0.0)).length() < 1e-12);
    let want = [
        0.0, 1.0, 2.0, 10.0, 11.0, 12.0, 100.0, 101.0, 102.0, 110.0, 111.0, 112.0,
    ];
    assert_eq!(v.values(), &want.map(|x| x as f32));
    let e = g
        .volume("nope", Component::Magnitude)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no point array named 'nope'") && e.contains("v (1 comp.)"),
        "{e}"
    );
}

#[test]
fn vti_bad_files_give_clear_errors() {
    let base = |img: &str, data: &str| {
        format!(
            r#"<VTKFile type="ImageData" version="1.0"><ImageData {img}><Piece Extent="0 1 0 1 0 1"><PointData>{data}</PointData></Piece></ImageData></VTKFile>"#
        )
    };
    let ok_data =
        r#"<DataArray type="Float32" Name="v" format="ascii">1 2 3 4 5 6 7 8</DataArray>"#;
    let cases: Vec<(String, &str)> = vec![
        (
            base(r#"WholeExtent="0 1 0 1 0""#, ok_data),
            "is not 6 integers",
        ),
        (
            base(r#"WholeExtent="0 1 0 1 1 0""#, ok_data),
            "expected a non-empty range",
        ),
        (
            base(r#"WholeExtent="0 1 0 1 0 0""#, ok_data),
            "at least 2 points",
        ),
        (
            base(r#"WholeExtent="0 99999 0 99999 0 99999""#, ok_data),
            "more than 2147483648 points",
        ),
        (
            base(r#"WholeExtent="0 1 0 1 0 1" Spacing="1 0 1""#, ok_data),
            "spacing",
        ),
        (
            base(
                r#"WholeExtent="0 1 0 1 0 1" Direction="1 0 0 1 0 0 0 0 1""#,
                ok_data,
            ),
            "not invertible",
        ),
        (
            base(
                r#"WholeExtent="0 1 0 1 0 1""#,
                r#"<DataArray type="Float32" Name="v" format="ascii">1 2 3</DataArray>"#,
            ),
            "holds 3 values",
        ),
        (
            base(
                r#"WholeExtent="0 1 0 1 0 1""#,
                r#"<DataArray Name="v" format="ascii">1</DataArray>"#,
            ),
            "no type attribute",
        ),
        (
            base(r#"WholeExtent="0 2 0 1 0 1""#, ok_data),
            "fewer than the 12",
        ),
        (
            r#"<VTKFile type="UnstructuredGrid"></VTKFile>"#.into(),
            "expected \"ImageData\"",
        ),
    ];
    for (text, want) in cases {
        let r = parse_vti(text.as_bytes(), Path::new("bad.vti"));
        assert!(r.is_err(), "{want}: parsed");
        let (loc, msg) = parse_err(r);
        assert!(msg.contains(want), "{msg:?} should contain {want:?}");
        assert!(
            matches!(loc, Location::Element(_) | Location::Line(_)),
            "{loc:?}"
        );
    }
    // Non-numeric arrays are skipped: asking for one names what there is.
    let text = base(
        r#"WholeExtent="0 1 0 1 0 1""#,
        r#"<DataArray type="String" Name="v" format="ascii">a</DataArray>"#,
    );
    let g = parse_vti(text.as_bytes(), Path::new("s.vti")).unwrap();
    let e = g.volume("v", Component::Magnitude).unwrap_err().to_string();
    assert!(e.contains("no point arrays"), "{e}");
    // Truncated binary data.
    let vol = rotated_volume();
    let bytes = to_vti_bytes(
        &vol,
        &VtuWriteOptions::new(VtuEncoding::AppendedRaw { zlib: false }),
    );
    let cut = &bytes[..bytes.len() - 300];
    let (_, msg) = parse_err(parse_vti(cut, Path::new("cut.vti")));
    assert!(msg.contains("bytes"), "{msg}");
    let e = parse_vti(cut, Path::new("cut.vti"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("cut.vti: ") && !e.contains('\n'),
        "one line naming the file: {e}"
    );
}

/// A NRRD header for a 3x2x2 grid with the given type/encoding lines and extra fields.
fn nrrd_header(ty: &str, enc: &str, extra: &str) -> String {
    format!(
        "NRRD0005\n# a comment\ntype: {ty}\ndimension: 3\nsizes: 3 2 2\nencoding: {enc}\n{extra}"
    )
}

const VALUES: [f64; 12] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0];

fn raw_bytes(ty: &str, big: bool) -> Vec<u8> {
    let mut out = Vec::new();
    for &v in &VALUES {
        macro_rules! put {
            ($t:ty) => {{
                let x = v as $t;
                out.extend(if big {
                    x.to_be_bytes().to_vec()
                } else {
                    x.to_le_bytes().to_vec()
                })
            }};
        }
        match ty {
            "int8" => put!(i8),
            "uint8" => put!(u8),
            "int16" => put!(i16),
            "uint16" => put!(u16),
            "int32" => put!(i32),
            "uint32" => put!(u32),
            "int64" => put!(i64),
            "uint64" => put!(u64),
            "float" => put!(f32),
            _ => put!(f64),
        }
    }
    out
}

fn gzip(b: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(b).unwrap();
    e.finish().unwrap()
}

fn check_values(g: &GridData) {
    let v = g.volume("anything at all", Component::Magnitude).unwrap();
    assert_eq!(v.values(), &VALUES.map(|x| x as f32));
}

#[test]
fn nrrd_types_endianness_raw_and_gzip_attached() {
    for ty in [
        "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "float", "double",
    ] {
        for big in [false, true] {
            for gz in [false, true] {
                let endian = if big { "big" } else { "little" };
                let h = nrrd_header(
                    ty,
                    if gz { "gzip" } else { "raw" },
                    &format!("endian: {endian}\n\n"),
                );
                let data = raw_bytes(ty, big);
                let mut f = h.into_bytes();
                f.extend(if gz { gzip(&data) } else { data });
                let g = parse_nrrd(&f, Path::new("t.nrrd"))
                    .unwrap_or_else(|e| panic!("{ty} {endian} gz={gz}: {e}"));
                check_values(&g);
                assert!(g.any_name, "NRRD arrays match any field name");
            }
        }
    }
    // C spellings of the types.
    for ty in [
        "unsigned short int",
        "signed char",
        "long long int",
        "uchar",
    ] {
        let h = nrrd_header(ty, "raw", "endian: little\n\n");
        let canon = match ty {
            "unsigned short int" => "uint16",
            "signed char" => "int8",
            "long long int" => "int64",
            _ => "uint8",
        };
        let mut f = h.into_bytes();
        f.extend(raw_bytes(canon, false));
        check_values(&parse_nrrd(&f, Path::new("c.nrrd")).unwrap());
    }
}

#[test]
fn nrrd_detached_ascii_hex_skips_and_geometry() {
    let scratch = Scratch::new("grid-io-nrrd-detached");
    // Detached header + gzip data file, with space directions and origin.
    let data = scratch.path("vol.raw.gz");
    std::fs::write(&data, gzip(&raw_bytes("float", true))).unwrap();
    let hdr = scratch.path("vol.nhdr");
    std::fs::write(
        &hdr,
        nrrd_header("float", "gzip", "endian: big\nspace dimension: 3\nspace directions: (0,0.5,0) (-2, 0, 0) (0,0,3)\nspace origin: (1,2,3)\ndata file: vol.raw.gz\n"),
    )
    .unwrap();
    let g = read_nrrd(&hdr).unwrap();
    check_values(&g);
    let geo = g.geometry;
    assert!((geo.origin() - DVec3::new(1.0, 2.0, 3.0)).length() < 1e-12);
    assert!((geo.point(1, 1, 1) - DVec3::new(1.0 - 2.0, 2.0 + 0.5, 6.0)).length() < 1e-12);
    assert_eq!(
        g.arrays[0].name, "vol",
        "named after the file when there is no content"
    );
    // Raw data file with a byte skip of -1 (the data are the last bytes) and a line skip.
    let rawp = scratch.path("skip.raw");
    let mut b = b"junk line\n".to_vec();
    b.extend(b"more junk ");
    b.extend(raw_bytes("int16", false));
    std::fs::write(&rawp, &b).unwrap();
    let h2 = scratch.path("skip.nhdr");
    std::fs::write(
        &h2,
        nrrd_header(
            "short",
            "raw",
            "endian: little\nline skip: 1\nbyte skip: -1\ncontent: my field\ndatafile: skip.raw\n",
        ),
    )
    .unwrap();
    let g = read_nrrd(&h2).unwrap();
    check_values(&g);
    assert_eq!(g.arrays[0].name, "my field");
    // ASCII and hex, attached.
    let asc = format!(
        "{}\n{}\n",
        nrrd_header("double", "ascii", ""),
        VALUES.map(|v| v.to_string()).join(" ")
    );
    check_values(&parse_nrrd(asc.as_bytes(), Path::new("a.nrrd")).unwrap());
    let hex: String = raw_bytes("uint16", true)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let hx = format!("{}endian: big\n\n{hex}\n", nrrd_header("uint16", "hex", ""));
    check_values(&parse_nrrd(hx.as_bytes(), Path::new("h.nrrd")).unwrap());
    // Spacings with cell centering and axis mins: the origin moves by half a spacing.
    let cc = format!(
        "{}spacings: 2 0.5 1\naxis mins: 10 20 30\ncenters: cell node cell\n\n{}",
        nrrd_header("double", "ascii", ""),
        VALUES.map(|v| v.to_string()).join(" ")
    );
    let g = parse_nrrd(cc.as_bytes(), Path::new("cc.nrrd")).unwrap();
    assert!(
        (g.geometry.origin() - DVec3::new(11.0, 20.0, 30.5)).length() < 1e-12,
        "{}",
        g.geometry.origin()
    );
    assert!((g.geometry.spacing() - DVec3::new(2.0, 0.5, 1.0)).length() < 1e-12);
    // A 4-D file whose axis 0 holds 2 components.
    let v4 = format!(
        "NRRD0004\ntype: double\ndimension: 4\nsizes: 2 3 2 2\nkinds: vector space space space\nencoding: ascii\nspace directions: none (1,0,0) (0,1,0) (0,0,1)\n\n{}",
        (0..24).map(|i| i.to_string()).collect::<Vec<_>>().join(" ")
    );
    let g = parse_nrrd(v4.as_bytes(), Path::new("v.nrrd")).unwrap();
    assert_eq!(g.arrays[0].components, 2);
    let c1 = g.volume("x", Component::Index(1)).unwrap();
    assert_eq!(c1.values()[..3], [1.0, 3.0, 5.0]);
}

#[test]
fn nrrd_bad_headers_give_clear_errors() {
    let scratch = Scratch::new("grid-io-nrrd-bad");
    let tail = "endian: little\n\n";
    let full = |h: String, data: &[u8]| {
        let mut f = h.into_bytes();
        f.extend_from_slice(data);
        f
    };
    let d = raw_bytes("float", false);
    let cases: Vec<(Vec<u8>, &str, bool)> = vec![
        (b"NRRD0009\ntype: float\n".to_vec(), "magic", true),
        (full(nrrd_header("complex", "raw", tail), &d), "type \"complex\" is not supported", true),
        (full(nrrd_header("float", "bzip2", tail), &d), "encoding \"bzip2\" is not supported", true),
        (full(nrrd_header("float", "raw", "\n"), &d), "no `endian:` field", false),
        (full(nrrd_header("float", "raw", tail), &d[..40]), "truncated data", false),
        (full(nrrd_header("float", "gzip", tail), &gzip(&d[..30])), "truncated data", false),
        (full(nrrd_header("float", "gzip", tail), b"not gzip at all"), "corrupt gzip", false),
        (full("NRRD0004\ntype: float\ndimension: 0\nsizes: 3\nencoding: raw\n\n".into(), &d), "dimension 0", true),
        (full("NRRD0004\ntype: float\ndimension: 2\nsizes: 3 4\nencoding: raw\n\n".into(), &d), "dimension 2", true),
        (full("NRRD0004\ntype: float\ndimension: 3\nsizes: 3 0 2\nencoding: raw\nendian: little\n\n".into(), &d), "positive integers", true),
        (full("NRRD0004\ntype: float\ndimension: 3\nsizes: 100000 100000 100000\nencoding: raw\nendian: little\n\n".into(), &d), "2^31", true),
        (full("NRRD0004\ntype: float\ndimension: 3\nsizes: 3 2\nencoding: raw\n\n".into(), &d), "expected 3 positive integers", true),
        (full(nrrd_header("float", "raw", "endian: little\nspace directions: (1,0,0) (2,0,0) (0,0,1)\n\n"), &d), "parallel", true),
        (full(nrrd_header("float", "raw", "endian: little\nspace directions: (1,0,0) (0,1)\n\n"), &d), "space directions", true),
        (full(nrrd_header("float", "raw", "endian: little\nthis line has no colon\n\n"), &d), "expected `field: description`", true),
    ];
    for (bytes, want, line) in cases {
        let (loc, msg) = parse_err(parse_nrrd(&bytes, Path::new("bad.nrrd")));
        assert!(msg.contains(want), "{msg:?} should contain {want:?}");
        if line {
            assert!(matches!(loc, Location::Line(_)), "{want}: {loc:?}");
        }
    }
    // A missing detached data file is an I/O error naming it.
    let h = scratch.path("missing.nhdr");
    std::fs::write(
        &h,
        nrrd_header("float", "raw", "endian: little\ndata file: nowhere.raw\n"),
    )
    .unwrap();
    let e = read_nrrd(&h).unwrap_err().to_string();
    assert!(e.contains("nowhere.raw"), "{e}");
}

#[test]
fn legacy_structured_points_ascii_and_binary() {
    let scratch = Scratch::new("grid-io-structured-points");
    let ascii = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 2 2\nSPACING 1 2 3\nORIGIN -1 0 1\nPOINT_DATA 12\nSCALARS s float 1\nLOOKUP_TABLE default\n0 1 2 3 4 5 6 7 8 9 10 11\nVECTORS v double\n";
    let mut a = ascii.to_string();
    a.push_str(&(0..36).map(|i| i.to_string()).collect::<Vec<_>>().join(" "));
    let g = parse_structured_points(a.as_bytes(), Path::new("a.vtk")).unwrap();
    assert_eq!(g.arrays.len(), 2);
    assert_eq!(
        g.volume("s", Component::Magnitude).unwrap().values(),
        &VALUES.map(|x| x as f32)
    );
    assert_eq!(g.volume("v", Component::Index(2)).unwrap().values()[1], 5.0);
    assert!((g.geometry.point(1, 1, 1) - DVec3::new(0.0, 2.0, 4.0)).length() < 1e-12);
    // Binary, big-endian float, through read_grid's sniffing of .vtk.
    let mut b = b"# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 2 2\nORIGIN 0 0 0\nSPACING 1 1 1\nPOINT_DATA 12\nSCALARS s float\nLOOKUP_TABLE default\n".to_vec();
    b.extend(raw_bytes("float", true));
    b.push(b'\n');
    let p = scratch.path("b.vtk");
    std::fs::write(&p, &b).unwrap();
    assert!(tetcast::io::grids::is_grid_path(&p));
    check_values_named(&read_grid(&p).unwrap(), "s");
    // Errors.
    let bad = ascii.replace("POINT_DATA 12", "POINT_DATA 13");
    let (loc, msg) = parse_err(parse_structured_points(bad.as_bytes(), Path::new("x.vtk")));
    assert!(
        msg.contains("POINT_DATA 13") && matches!(loc, Location::Line(8)),
        "{loc:?} {msg}"
    );
    let (_, msg) = parse_err(parse_structured_points(
        &b[..b.len() - 10],
        Path::new("x.vtk"),
    ));
    assert!(msg.contains("needs 48 bytes"), "{msg}");
    let dims0 = ascii.replace("DIMENSIONS 3 2 2", "DIMENSIONS 3 0 2");
    let (_, msg) = parse_err(parse_structured_points(
        dims0.as_bytes(),
        Path::new("x.vtk"),
    ));
    assert!(msg.contains("at least 2 points"), "{msg}");
}

fn check_values_named(g: &GridData, name: &str) {
    assert_eq!(
        g.volume(name, Component::Magnitude).unwrap().values(),
        &VALUES.map(|x| x as f32)
    );
}

#[test]
fn in_memory_grid_errors_are_grid_errors() {
    use glam::{DMat3, DVec3};
    use tetcast::grid::resample::grid_for_box;
    use tetcast::grid::{GridGeometry, Resolution};
    let cases = [
        GridGeometry::new([1, 4, 4], DVec3::ZERO, DVec3::ONE, DMat3::IDENTITY).map(|_| ()),
        GridGeometry::new(
            [4, 4, 4],
            DVec3::ZERO,
            DVec3::new(1.0, -1.0, 1.0),
            DMat3::IDENTITY,
        )
        .map(|_| ()),
        grid_for_box(
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 1.0),
            Resolution::Longest(8),
        )
        .map(|_| ()),
        grid_for_box(DVec3::ZERO, DVec3::ONE, Resolution::Longest(1)).map(|_| ()),
        grid_for_box(DVec3::ZERO, DVec3::ONE, Resolution::Spacing(f64::NAN)).map(|_| ()),
    ];
    for r in cases {
        let e = r.unwrap_err();
        assert!(matches!(e, tetcast::Error::Grid(_)), "{e:?}");
        let m = e.to_string();
        assert!(
            m.starts_with("invalid grid: ") && !m.contains("unsupported"),
            "{m}"
        );
    }
}
