//! LZ4 and LZMA compressed VTK XML files: files written by VTK 9.7's own writers (and meshio)
//! decode to exactly what the uncompressed ASCII file of the same data holds, and compressed
//! arrays whose headers lie (sizes too small, too large, impossible ratios, corrupt blocks,
//! bombs) give one-line errors without decoding more than the header claims.
//! The fixtures are in `tests/data/vtu/`, written by `tools/vtk_fixtures.py`.

use crate::common;

use std::io::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use common::readers::*;
use tetcast::io::{read_mesh, vti, vtu};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/vtu")
        .join(name)
}

#[test]
fn vtk_written_lz4_and_lzma_equal_the_ascii_file() {
    let ascii = vtu::read_vtu(&data("mixed_ascii.vtu")).unwrap();
    assert_eq!(ascii.points.len(), 36);
    assert_eq!(ascii.cells.len(), 32);
    assert_eq!(ascii.point_fields.len(), 2);
    assert_eq!(ascii.cell_fields.len(), 1);
    for f in [
        "mixed_lz4.vtu",
        "mixed_lz4_binary.vtu",
        "mixed_lzma.vtu",
        "mixed_lzma_binary.vtu",
    ] {
        let bytes = std::fs::read(data(f)).unwrap();
        assert!(
            bytes.windows(14).any(|w| w == b"DataCompressor"),
            "{f} is not compressed"
        );
        let m = vtu::read_vtu(&data(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_same(&ascii, &m);
    }
}

#[test]
fn meshio_lzma_equals_the_ascii_file_up_to_cell_order() {
    // meshio groups cells by type; the cell field `cid` says where each came from.
    let ascii = vtu::read_vtu(&data("mixed_ascii.vtu")).unwrap();
    let m = vtu::read_vtu(&data("mixed_lzma_meshio.vtu")).unwrap();
    assert_eq!(m.points, ascii.points);
    for f in &ascii.point_fields {
        let g = m.point_fields.iter().find(|g| g.name == f.name).unwrap();
        assert_eq!(g.values, f.values, "{}", f.name);
    }
    let cid = &m
        .cell_fields
        .iter()
        .find(|g| g.name == "cid")
        .unwrap()
        .values;
    assert_eq!(m.cells.len(), ascii.cells.len());
    let mut seen = vec![false; cid.len()];
    for (i, &c) in cid.iter().enumerate() {
        let c = c as usize;
        assert!(!seen[c], "cid {c} twice");
        seen[c] = true;
        assert_eq!(m.cells.get(i), ascii.cells.get(c), "cell {i}");
    }
}

#[test]
fn compressed_files_build_the_same_mesh() {
    let a = read_mesh(&data("mixed_ascii.vtu")).unwrap();
    for f in ["mixed_lz4.vtu", "mixed_lzma.vtu", "mixed_lzma_meshio.vtu"] {
        let b = read_mesh(&data(f)).unwrap();
        let ma = tetcast::Mesh::from_raw(a.clone()).unwrap();
        let mb = tetcast::Mesh::from_raw(b).unwrap();
        assert_eq!(ma.num_tets(), mb.num_tets(), "{f}");
        // 4 hexahedra x 5 or 6 + 8 wedges x 3 + 20 tets.
        assert!((64..=68).contains(&ma.num_tets()), "{}", ma.num_tets());
        let vol = |m: &tetcast::Mesh| {
            (0..m.num_tets() as u32)
                .map(|t| tetcast::mesh::geometry::volume6(m.tet_points(t)) / 6.0)
                .sum::<f64>()
        };
        assert!((vol(&ma) - 12.0).abs() < 1e-12, "volume {}", vol(&ma));
        assert!((vol(&mb) - 12.0).abs() < 1e-12, "{f}: volume {}", vol(&mb));
    }
}

#[test]
fn vtk_written_compressed_images_equal_the_ascii_file() {
    let ascii = vti::read_vti(&data("wavelet_ascii.vti")).unwrap();
    assert_eq!(ascii.arrays[0].values.len(), 6 * 5 * 4);
    for f in ["wavelet_lz4.vti", "wavelet_lzma.vti"] {
        let g = vti::read_vti(&data(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(g, ascii, "{f}");
    }
}

// ------------------------------------------------------------ hand-made compressed arrays

#[derive(Clone, Copy, PartialEq)]
enum Comp {
    Lz4,
    Lzma,
}

impl Comp {
    fn attr(self) -> &'static str {
        match self {
            Comp::Lz4 => "vtkLZ4DataCompressor",
            Comp::Lzma => "vtkLZMADataCompressor",
        }
    }
    fn name(self) -> &'static str {
        match self {
            Comp::Lz4 => "LZ4",
            Comp::Lzma => "LZMA",
        }
    }
    fn compress(self, data: &[u8]) -> Vec<u8> {
        match self {
            Comp::Lz4 => lz4_flex::block::compress(data),
            Comp::Lzma => {
                let mut w =
                    lzma_rust2::XzWriter::new(Vec::new(), lzma_rust2::XzOptions::with_preset(6))
                        .unwrap();
                w.write_all(data).unwrap();
                w.finish().unwrap()
            }
        }
    }
}

/// The header words (UInt32) and blocks of a compressed array.
struct Blocks {
    header: Vec<u32>,
    payload: Vec<u8>,
}

/// `data` in blocks of `block` bytes, each compressed, with a truthful header.
fn blocks(comp: Comp, data: &[u8], block: usize) -> Blocks {
    let chunks: Vec<&[u8]> = data.chunks(block).collect();
    let last = chunks.last().map_or(0, |c| c.len());
    let mut header = vec![chunks.len() as u32, block as u32, last as u32];
    let mut payload = Vec::new();
    for c in &chunks {
        let z = comp.compress(c);
        header.push(z.len() as u32);
        payload.extend_from_slice(&z);
    }
    Blocks { header, payload }
}

/// One tetrahedron whose point coordinates come from `points` (inline binary).
fn file(comp: Comp, points: &Blocks) -> Vec<u8> {
    let b64 = base64::engine::general_purpose::STANDARD;
    let mut raw: Vec<u8> = points.header.iter().flat_map(|w| w.to_le_bytes()).collect();
    raw.extend_from_slice(&points.payload);
    format!(
        r#"<VTKFile type="UnstructuredGrid" byte_order="LittleEndian" compressor="{}"><UnstructuredGrid><Piece NumberOfPoints="4" NumberOfCells="1"><Points><DataArray type="Float64" NumberOfComponents="3" format="binary">{}</DataArray></Points><Cells><DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3</DataArray><DataArray type="Int32" Name="offsets" format="ascii">4</DataArray><DataArray type="UInt8" Name="types" format="ascii">10</DataArray></Cells></Piece></UnstructuredGrid></VTKFile>"#,
        comp.attr(),
        b64.encode(raw)
    )
    .into_bytes()
}

const TET: [f64; 12] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];

fn tet_bytes() -> Vec<u8> {
    TET.iter().flat_map(|v| v.to_le_bytes()).collect()
}

#[test]
fn hand_made_blocks_of_every_size_decode() {
    for comp in [Comp::Lz4, Comp::Lzma] {
        for block in [1, 7, 8, 24, 95, 96, 1000] {
            let m = pv(&file(comp, &blocks(comp, &tet_bytes(), block)))
                .unwrap_or_else(|e| panic!("{} block {block}: {e}", comp.name()));
            let flat: Vec<f64> = m.points.iter().flatten().copied().collect();
            assert_eq!(flat, TET, "{} block {block}", comp.name());
        }
    }
}

#[test]
fn lying_headers_are_one_line_errors() {
    for comp in [Comp::Lz4, Comp::Lzma] {
        let n = comp.name();
        let good = blocks(comp, &tet_bytes(), 40);
        assert_eq!(good.header[..3], [3, 40, 16]);

        // Last block said to be shorter than it decodes: the decoder stops at the claim.
        let mut b = blocks(comp, &tet_bytes(), 40);
        b.header[2] = 8;
        let m = msg(pv(&file(comp, &b)));
        assert_contains(&m, &["Piece 0 / Points", "holds 11 values, expected 12"]);
        let mut b = blocks(comp, &tet_bytes(), 32);
        // 3 blocks of 32 = 96 bytes, but the first is claimed to hold 24 and the rest 36.
        b.header[1] = 24;
        b.header[2] = 48;
        let m = msg(pv(&file(comp, &b)));
        assert_contains(&m, &[&format!("{n} block 0"), "Piece 0 / Points"]);
        assert!(!m.contains('\n'), "{m}");

        // A block that decodes to less than its claim.
        let mut b = blocks(comp, &tet_bytes()[..88], 88);
        b.header = vec![1, 96, 96, b.payload.len() as u32];
        let m = msg(pv(&file(comp, &b)));
        assert_contains(&m, &[&format!("{n} block 0")]);

        // Corrupt compressed bytes.
        let mut b = blocks(comp, &tet_bytes(), 96);
        let k = b.payload.len() / 2;
        for x in &mut b.payload[k..] {
            *x ^= 0x5a;
        }
        let m = msg(pv(&file(comp, &b)));
        assert_contains(&m, &[&format!("{n} block 0")]);
        assert!(!m.contains('\n') && !m.contains("panicked"), "{m}");

        // Compressed sizes that run past the data.
        let mut b = blocks(comp, &tet_bytes(), 96);
        b.header[3] += 1000;
        let m = msg(pv(&file(comp, &b)));
        assert_contains(&m, &[&format!("the {n} blocks need")]);

        // A claim no compressor can reach from so few bytes (96 from none).
        let mut b = blocks(comp, &tet_bytes(), 96);
        b.header = vec![1, 96, 96, 0];
        b.payload.clear();
        let m = msg(pv(&file(comp, &b)));
        assert_contains(&m, &[&format!("more than {n} can produce")]);
    }
}

#[test]
fn a_bomb_is_not_decoded_past_its_claim() {
    // 16 MiB of zeros compress to about 64 KiB (LZ4) or 3 KiB (xz). The header says the block
    // holds 96 bytes: decoding stops there, with an error, in a 96-byte buffer.
    for comp in [Comp::Lz4, Comp::Lzma] {
        let zeros = vec![0u8; 16 << 20];
        let z = comp.compress(&zeros);
        assert!(z.len() < 300_000, "{}", z.len());
        let b = Blocks {
            header: vec![1, 96, 96, z.len() as u32],
            payload: z,
        };
        let m = msg(pv(&file(comp, &b)));
        assert_contains(&m, &[&format!("{} block 0", comp.name())]);
    }
}
