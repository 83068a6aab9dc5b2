//! The VTK XML `.vtu` reader and writer: round trips through every encoding, byte order and
//! header type, files on disk, base64 header and data as one stream, hand-written files
//! (two pieces, skipped arrays, self-closing and empty pieces) and a catalogue of broken
//! inputs (each must give `Err(Error::Parse)` naming the place, never a panic): non-tet
//! cells, bad attributes and arrays, invalid UTF-8, base64 and zlib, truncations, huge
//! claims, appended offsets, and random byte mutations.
//!
//! The error catalogue through the real binary, VTK XML `.vtu` files: truncated (in text,
//! inside a tag, in appended binary data), wrong counts, ids out of range, NaN and infinite
//! values, empty meshes, non-tet cells, invalid UTF-8, the wrong file type, and a claim of
//! 10^12 points that must fail at once. Every case goes through `tetcast info` and
//! `tetcast render`: exit code 2, exactly one line on stderr starting with
//! `tetcast: error:`, naming the file and the place (line, byte offset or XML element) and
//! saying what was expected; "panicked" nowhere; a failed render leaves no output file.
//! The shared machinery and the base files are in `tests/common/catalogue.rs`.
//!
//! LZ4 and LZMA compressed VTK XML files: files written by VTK 9.7's own writers (and meshio)
//! decode to exactly what the uncompressed ASCII file of the same data holds, and compressed
//! arrays whose headers lie (sizes too small, too large, impossible ratios, corrupt blocks,
//! bombs) give one-line errors without decoding more than the header claims.
//! The fixtures are in `tests/data/vtu/`, written by `tools/vtk_fixtures.py`.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::common;
use base64::Engine as _;
use common::bin::{run, Scratch};
use common::catalogue::*;
use common::readers::*;
use tetcast::io::vtu::{self, to_vtu_bytes, VtuEncoding, VtuWriteOptions};
use tetcast::io::{read_mesh, vti, RawMesh};
use tetcast::{Error, Location};

// ---------------------------------------------------------------- VTU round trips

#[test]
fn vtu_round_trip_every_encoding_byte_order_and_header_type() {
    for mesh in [cube(), grid(6)] {
        for enc in all_encodings() {
            for big_endian in [false, true] {
                for header_uint64 in [false, true] {
                    let o = VtuWriteOptions {
                        encoding: enc,
                        big_endian,
                        header_uint64,
                        zlib_block_size: 1000,
                    };
                    let bytes = vtu::to_vtu_bytes_with(&mesh, &o);
                    let back = pv(&bytes).unwrap_or_else(|e| panic!("{o:?}: {e}"));
                    assert_same(&mesh, &back);
                }
            }
        }
    }
}

#[test]
fn vtu_header_attributes_are_honoured() {
    let o = VtuWriteOptions {
        encoding: VtuEncoding::Binary { zlib: true },
        big_endian: true,
        header_uint64: false,
        zlib_block_size: 64,
    };
    let s = String::from_utf8(vtu::to_vtu_bytes_with(&cube(), &o)).unwrap();
    assert_contains(
        &s,
        &[
            "byte_order=\"BigEndian\"",
            "header_type=\"UInt32\"",
            "vtkZLibDataCompressor",
        ],
    );
    // The same data read as little-endian must not give the same mesh.
    let wrong = s.replace("BigEndian", "LittleEndian");
    assert!(pv(wrong.as_bytes()).is_err());
}

#[test]
fn vtu_write_and_read_files() {
    let scratch = Scratch::new("io-vtu");
    let d = &scratch.0;
    let mesh = grid(3);
    for (i, enc) in all_encodings().into_iter().enumerate() {
        let p = d.join(format!("m{i}.vtu"));
        vtu::write_vtu(&p, &mesh, enc).unwrap();
        assert_same(&mesh, &read_mesh(&p).unwrap());
        assert!(!d.join(format!("m{i}.vtu.tmp")).exists());
    }
    // Writing into a missing folder is refused before anything is written.
    let bad = d.join("missing").join("x.vtu");
    assert!(matches!(
        vtu::write_vtu(&bad, &mesh, VtuEncoding::Ascii),
        Err(Error::Output { .. })
    ));
}

#[test]
fn vtu_base64_header_and_data_as_one_stream() {
    // Re-encode every inline array of a binary file as one base64 stream (header + data).
    let b64 = base64::engine::general_purpose::STANDARD;
    for zlib in [false, true] {
        let o = VtuWriteOptions {
            encoding: VtuEncoding::Binary { zlib },
            big_endian: false,
            header_uint64: false,
            zlib_block_size: 500,
        };
        let s = String::from_utf8(vtu::to_vtu_bytes_with(&grid(2), &o)).unwrap();
        let mut out = String::new();
        let mut rest = s.as_str();
        let mut changed = 0;
        while let Some(i) = rest.find("format=\"binary\">") {
            let (head, tail) = rest.split_at(i + "format=\"binary\">".len());
            out.push_str(head);
            let end = tail.find("</DataArray>").unwrap();
            let text = tail[..end].trim();
            // Split after the first padding (the header stream), decode both parts, join.
            let split = text
                .find('=')
                .map(|p| p + text[p..].chars().take_while(|&c| c == '=').count());
            let bytes = match split {
                Some(p) if p < text.len() => {
                    changed += 1;
                    let mut v = b64.decode(&text[..p]).unwrap();
                    v.extend(b64.decode(&text[p..]).unwrap());
                    v
                }
                _ => b64.decode(text).unwrap(),
            };
            out.push_str(&b64.encode(bytes));
            rest = &tail[end..];
        }
        out.push_str(rest);
        assert!(changed > 0, "the writer should pad the header stream");
        assert_same(&grid(2), &pv(out.as_bytes()).unwrap());
    }
}

// ---------------------------------------------------------------- hand-written VTU

/// Two pieces: the second piece's ids are offset; offsets with a leading 0; a String array
/// that is skipped; an Int32 field; an InformationKey (as VTK 9 writes) inside the points.
const HAND_VTU: &str = r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">
  <!-- hand written -->
  <UnstructuredGrid>
    <Piece NumberOfPoints="5" NumberOfCells="2">
      <Points>
        <DataArray type="Float32" NumberOfComponents="3" format="ascii">
          0 0 0  1 0 0  0 1 0
          <InformationKey name="L2_NORM_RANGE" location="vtkDataArray" length="2">
            <Value index="0">0</Value><Value index="1">1.7</Value>
          </InformationKey>
          0 0 1  1 1 1
        </DataArray>
      </Points>
      <Cells>
        <DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3  1 2 3 4</DataArray>
        <DataArray type="Int32" Name="offsets" format="ascii">0 4 8</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">10 10</DataArray>
      </Cells>
      <PointData>
        <DataArray type="String" Name="label" format="ascii">97 0 98 0</DataArray>
        <DataArray type="Int32" Name="f" format="ascii">10 11 12 13 14</DataArray>
      </PointData>
      <CellData>
        <DataArray type="Float64" Name="g" NumberOfComponents="2" format="ascii">1.5 2.5 -3e2 4</DataArray>
      </CellData>
    </Piece>
    <Piece NumberOfPoints="4" NumberOfCells="1">
      <Points>
        <DataArray type="Float64" NumberOfComponents="3" format="ascii">5 5 5 6 5 5 5 6 5 5 5 6</DataArray>
      </Points>
      <Cells>
        <DataArray type="Int64" Name="connectivity" format="ascii">3 2 1 0</DataArray>
        <DataArray type="Int64" Name="offsets" format="ascii">4</DataArray>
        <DataArray type="Int64" Name="types" format="ascii">10</DataArray>
      </Cells>
      <PointData>
        <DataArray type="Int8" Name="f" format="ascii">-1 -2 -3 -4</DataArray>
      </PointData>
      <CellData>
        <DataArray type="Float64" Name="g" NumberOfComponents="2" format="ascii">7 8</DataArray>
      </CellData>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
"#;

#[test]
fn vtu_hand_written_ascii_with_two_pieces() {
    let m = pv(HAND_VTU.as_bytes()).unwrap();
    assert_eq!(m.points.len(), 9);
    assert_eq!(m.points[4], [1.0, 1.0, 1.0]);
    assert_eq!(m.points[8], [5.0, 5.0, 6.0]);
    assert_eq!(
        m.cells.tets().unwrap(),
        [[0, 1, 2, 3], [1, 2, 3, 4], [8, 7, 6, 5]]
    );
    assert_eq!(
        m.point_fields,
        vec![field(
            "f",
            1,
            vec![10.0, 11.0, 12.0, 13.0, 14.0, -1.0, -2.0, -3.0, -4.0]
        )]
    );
    assert_eq!(
        m.cell_fields,
        vec![field("g", 2, vec![1.5, 2.5, -300.0, 4.0, 7.0, 8.0])]
    );
}

#[test]
fn vtu_field_missing_from_a_piece_is_dropped() {
    let s = HAND_VTU.replacen(
        r#"<DataArray type="Int8" Name="f" format="ascii">-1 -2 -3 -4</DataArray>"#,
        "",
        1,
    );
    let m = pv(s.as_bytes()).unwrap();
    assert!(m.point_fields.is_empty());
    assert_eq!(m.cell_fields.len(), 1);
}

#[test]
fn vtu_self_closing_and_empty_pieces() {
    let s = r#"<VTKFile type="UnstructuredGrid"><UnstructuredGrid><Piece NumberOfPoints="0" NumberOfCells="0"/></UnstructuredGrid></VTKFile>"#;
    assert_eq!(pv(s.as_bytes()).unwrap(), RawMesh::default());
    // An empty mesh survives every encoding.
    for enc in all_encodings() {
        assert_same(
            &RawMesh::default(),
            &pv(&vtu::to_vtu_bytes(&RawMesh::default(), enc)).unwrap(),
        );
    }
}

// ---------------------------------------------------------------- broken VTU

fn hand(from: &str, to: &str) -> Vec<u8> {
    assert!(HAND_VTU.contains(from), "{from}");
    HAND_VTU.replacen(from, to, 1).into_bytes()
}

#[test]
fn vtu_cells_of_the_wrong_size_are_named() {
    let mut m = grid(2);
    m.cells.tets_mut().unwrap().truncate(20);
    let mut s = String::from_utf8(vtu::to_vtu_bytes(&m, VtuEncoding::Ascii)).unwrap();
    // Make cells 17, 18 and 19 hexahedra (types 12) by editing the ascii types array: the
    // offsets still give them 4 vertices, and all cells the same size, so `types` is blamed.
    let types: String = (0..20)
        .map(|i| if i >= 17 { "12 " } else { "10 " })
        .collect();
    s = s.replace(&"10 ".repeat(20), &types);
    let (loc, message) = parse_err(pv(s.as_bytes()));
    assert_eq!(
        loc,
        Location::Element("Piece 0 / Cells / DataArray \"types\"".into())
    );
    assert_eq!(
        message,
        "mesh.vtu: Piece 0 / Cells / DataArray \"types\": cell 17 has 4 vertices (offsets 68..72), \
         but VTK type 12 (hexahedron) has 8"
    );
    let one = hand(">10 10<", ">10 24<");
    assert_contains(
        &msg(pv(&one)),
        &[
            "cell 1 has 4 vertices",
            "VTK type 24 (quadratic tetra) has 10",
        ],
    );
    // Unknown types are refused by number; the offsets are blamed when the sizes vary.
    assert_contains(
        &msg(pv(&hand(">10 10<", ">10 99<"))),
        &["cell 1 has unknown VTK type 99"],
    );
    let (loc, message) = parse_err(pv(&hand(">0 4 8<", ">0 3 8<")));
    assert_eq!(
        loc,
        Location::Element("Piece 0 / Cells / DataArray \"offsets\"".into())
    );
    assert_contains(&message, &["cell 0 has 3 vertices (offsets 0..3)"]);
}

#[test]
fn vtu_catalogue_of_broken_files() {
    let cases: Vec<(Vec<u8>, &[&str])> = vec![
        (
            hand("UnstructuredGrid\" version", "PolyData\" version"),
            &["VTKFile", "\"PolyData\"", "only UnstructuredGrid"],
        ),
        (
            hand(
                "byte_order=\"LittleEndian\"",
                "compressor=\"vtkBZip2DataCompressor\"",
            ),
            &[
                "compressor \"vtkBZip2DataCompressor\" is not supported",
                "expected vtkZLibDataCompressor, vtkLZ4DataCompressor or vtkLZMADataCompressor",
            ],
        ),
        (
            hand("byte_order=\"LittleEndian\"", "byte_order=\"Middle\""),
            &["byte_order"],
        ),
        (
            hand("version=\"0.1\"", "header_type=\"UInt16\""),
            &["header_type \"UInt16\""],
        ),
        (
            hand("NumberOfPoints=\"5\"", "NumberOfPoints=\"6\""),
            &[
                "Piece 0 / Points / DataArray",
                "holds 15 values, expected 18",
            ],
        ),
        (
            hand("NumberOfPoints=\"5\"", "NumberOfPoints=\"-5\""),
            &["Piece 0: NumberOfPoints is \"-5\""],
        ),
        (
            hand("NumberOfCells=\"2\"", "NumberOfCells=\"3\""),
            &["DataArray \"types\": holds 2 values, expected 3"],
        ),
        (
            hand("0 1 2 3  1 2 3 4", "0 1 2 3  1 2 3 5"),
            &[
                "DataArray \"connectivity\"",
                "cell 1 vertex 3 has id 5, outside 0..5",
            ],
        ),
        (
            hand("0 1 2 3  1 2 3 4", "0 1 -2 3  1 2 3 4"),
            &["cell 0 vertex 2 has id -2"],
        ),
        (
            hand("0 1 2 3  1 2 3 4", "0 1 2 3  1 2 3"),
            &["connectivity\": holds 7 values, expected 8"],
        ),
        (
            hand(">0 4 8<", ">0 4 9<"),
            &["DataArray \"offsets\"", "cell 1 has 5 vertices"],
        ),
        (hand(">0 4 8<", ">1 4 8<"), &["first is not 0"]),
        (hand("\"Int32\" Name=\"f\"", "\"Float16\" Name=\"f\""), &[]),
        (
            hand(
                "\"Float32\" NumberOfComponents",
                "\"Float16\" NumberOfComponents",
            ),
            &["Points / DataArray: unknown data type \"Float16\""],
        ),
        (
            hand(
                "type=\"Int32\" Name=\"offsets\"",
                "type=\"Float32\" Name=\"offsets\"",
            ),
            &["not an integer type"],
        ),
        (
            hand("NumberOfComponents=\"3\"", "NumberOfComponents=\"2\""),
            &["NumberOfComponents is 2, expected 3"],
        ),
        (
            hand("NumberOfComponents=\"2\"", "NumberOfComponents=\"0\""),
            &["CellData / DataArray \"g\": NumberOfComponents is 0"],
        ),
        (
            hand("10 11 12 13 14", "10 11 x 13 14"),
            &["PointData / DataArray \"f\": value 2 is \"x\", not a number"],
        ),
        (hand("<Cells>", "<Cellz>"), &["malformed XML"]),
        (
            HAND_VTU.replacen("Cells>", "Cellz>", 2).into_bytes(),
            &["Piece 0: no <Cells> element"],
        ),
        (
            hand("Name=\"types\"", "Name=\"typos\""),
            &["Piece 0 / Cells: no DataArray \"types\""],
        ),
        (
            hand("<VTKFile", "<VTKFilf")
                .into_iter()
                .collect::<Vec<u8>>(),
            &[],
        ),
        (
            hand("format=\"ascii\">10 11", "format=\"binary\">*0 11"),
            &[
                "PointData / DataArray \"f\"",
                "invalid base64 character '*'",
            ],
        ),
        (
            hand(
                "format=\"ascii\">10 11",
                "format=\"appended\" offset=\"0\">10 11",
            ),
            &["no AppendedData"],
        ),
        (
            hand("format=\"ascii\">10 11", "format=\"zip\">10 11"),
            &["unknown format \"zip\""],
        ),
        (b"".to_vec(), &["mesh.vtu: empty file"]),
        (b" \n".to_vec(), &["mesh.vtu: empty file"]),
        (
            b"<?xml version=\"1.0\"?><!DOCTYPE x [<!ENTITY a \"aaaa\">]><VTKFile/>".to_vec(),
            &["malformed XML"],
        ),
        (
            b"<?xml version=\"1.0\"?>\n<Foo/>".to_vec(),
            &["root element is <Foo>"],
        ),
    ];
    for (bytes, parts) in &cases {
        let r = pv(bytes);
        if parts.is_empty() {
            // Skipped arrays or XML errors: only require no panic (and an error for a bad root).
            continue;
        }
        let m = msg(r);
        assert!(m.starts_with("mesh.vtu"), "{m}");
        assert_contains(&m, parts);
    }
    // The unknown type of a PointData array makes it skipped, not an error.
    let m = pv(&hand("\"Int32\" Name=\"f\"", "\"Float16\" Name=\"f\"")).unwrap();
    assert!(m.point_fields.is_empty());
    assert!(pv(&hand("<VTKFile", "<VTKFilf")).is_err());
}

#[test]
fn vtu_invalid_utf8_names_its_byte_offset() {
    let mut b = HAND_VTU.as_bytes().to_vec();
    let at = HAND_VTU.find("hand written").unwrap();
    b[at] = 0xff;
    let (loc, m) = parse_err(pv(&b));
    assert_eq!(loc, Location::Byte(at as u64));
    assert_contains(&m, &["UTF-8"]);
}

#[test]
fn vtu_invalid_base64_and_corrupt_zlib() {
    let o = VtuWriteOptions {
        encoding: VtuEncoding::Binary { zlib: true },
        big_endian: false,
        header_uint64: false,
        zlib_block_size: 256,
    };
    let s = String::from_utf8(vtu::to_vtu_bytes_with(&grid(2), &o)).unwrap();
    let at = s.find("Name=\"Points\"").unwrap();
    let data_at = at + s[at..].find('>').unwrap() + 40;
    let mut b = s.clone().into_bytes();
    b[data_at] = b'!';
    assert_contains(
        &msg(pv(&b)),
        &[
            "Points / DataArray \"Points\"",
            "invalid base64 character '!'",
        ],
    );
    // Flip a character inside the compressed data: the zlib stream (or its checksum) breaks.
    let mut b = s.clone().into_bytes();
    let c = b[data_at + 200];
    b[data_at + 200] = if c == b'A' { b'B' } else { b'A' };
    assert_contains(&msg(pv(&b)), &["Points / DataArray \"Points\"", "zlib"]);
}

#[test]
fn vtu_truncated_files_fail_cleanly() {
    for enc in all_encodings() {
        let o = VtuWriteOptions {
            encoding: enc,
            big_endian: false,
            header_uint64: true,
            zlib_block_size: 300,
        };
        let b = vtu::to_vtu_bytes_with(&grid(3), &o);
        // Every cut before the end of the data fails (the end tags of appended data are not
        // needed).
        let tail = match enc {
            VtuEncoding::AppendedRaw { .. } | VtuEncoding::AppendedBase64 { .. } => {
                "\n  </AppendedData>\n</VTKFile>\n"
            }
            _ => "\n",
        };
        assert!(truncations(&b, b.len() - tail.len(), pv) > 700);
    }
    // Cuts inside the appended zlib blocks: close the XML again so that only the data is short.
    let b = vtu::to_vtu_bytes(&grid(3), VtuEncoding::AppendedRaw { zlib: true });
    let start = b.windows(5).position(|w| w == b"\n   _").unwrap() + 5;
    let end = b.len() - "\n  </AppendedData>\n</VTKFile>\n".len();
    for cut in (start..end).step_by(97) {
        let mut t = b[..cut].to_vec();
        t.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
        let m = msg(pv(&t));
        assert_contains(&m, &["mesh.vtu: Piece 0 /"]);
    }
}

#[test]
fn vtu_huge_claims_fail_fast() {
    // 10^12 points in ascii.
    let m = msg(pv(&hand(
        "NumberOfPoints=\"5\"",
        "NumberOfPoints=\"1000000000000\"",
    )));
    assert_contains(&m, &["holds 15 values, expected 3000000000000"]);
    // Uncompressed binary whose header claims 24 TB, matching NumberOfPoints.
    let b64 = base64::engine::general_purpose::STANDARD;
    let head = |header: &[u64], compressor: &str, payload: &[u8]| {
        let mut h: Vec<u8> = header.iter().flat_map(|v| v.to_le_bytes()).collect();
        h.extend_from_slice(payload);
        format!(
            r#"<VTKFile type="UnstructuredGrid" header_type="UInt64" {compressor}><UnstructuredGrid><Piece NumberOfPoints="1000000000000" NumberOfCells="0"><Points><DataArray type="Float64" NumberOfComponents="3" format="binary">{}</DataArray></Points></Piece></UnstructuredGrid></VTKFile>"#,
            b64.encode(h)
        )
    };
    let claim = 24_000_000_000_000u64;
    let m = msg(pv(head(&[claim], "", &[0; 48]).as_bytes()));
    assert_contains(&m, &["claims 24000000000000 bytes but at most"]);
    // zlib: one block claiming 24 TB from 10 compressed bytes.
    let m = msg(pv(head(
        &[1, claim, claim, 10],
        "compressor=\"vtkZLibDataCompressor\"",
        &[0; 10],
    )
    .as_bytes()));
    assert_contains(&m, &["more than zlib can produce"]);
    // zlib: 10^15 blocks.
    let m = msg(pv(head(
        &[1_000_000_000_000_000, 8, 8],
        "compressor=\"vtkZLibDataCompressor\"",
        &[0; 10],
    )
    .as_bytes()));
    assert_contains(&m, &["1000000000000000 zlib blocks"]);
}

#[test]
fn vtu_appended_offsets_are_checked() {
    let b = vtu::to_vtu_bytes(&cube(), VtuEncoding::AppendedRaw { zlib: false });
    let s = String::from_utf8_lossy(&b).into_owned();
    let i = s.find("offset=\"0\"").unwrap();
    let mut t = b.clone();
    t.splice(i..i + 10, b"offset=\"9999999\"".iter().copied());
    assert_contains(
        &msg(pv(&t)),
        &["offset 9999999 is past the end of the AppendedData"],
    );
    let i = b.windows(5).position(|w| w == b"\n   _").unwrap();
    let mut t = b.clone();
    t[i + 4] = b'x';
    assert_contains(&msg(pv(&t)), &["must start with '_'"]);
}

// ---------------------------------------------------------------- random mutations

mod mutations {
    use super::*;
    use proptest::prelude::*;

    fn vtu_files() -> Vec<Vec<u8>> {
        all_encodings()
            .into_iter()
            .map(|encoding| {
                let o = VtuWriteOptions {
                    encoding,
                    big_endian: false,
                    header_uint64: false,
                    zlib_block_size: 200,
                };
                vtu::to_vtu_bytes_with(&grid(1), &o)
            })
            .chain([HAND_VTU.as_bytes().to_vec()])
            .collect()
    }

    proptest! {
        #![proptest_config(mutation_config())]

        #[test]
        fn vtu_parser_never_panics(which in 0usize..8, e in edits()) {
            let files = vtu_files();
            let b = mutate(&files[which % files.len()], &e);
            let _ = pv(&b);
        }
    }
}

// ---------------------------------------------------------------- ghost cells

/// Piece `k` of `whole` (a grid cut at x = 0.21 into two slabs): the cells of its slab, and
/// as ghosts (`vtkGhostType` 1) the other slab's cells within 0.1 of the cut; its points
/// renumbered, those only ghosts use flagged as duplicate points.
fn ghost_piece(whole: &RawMesh, k: usize) -> RawMesh {
    let cut = 0.21;
    let tets = whole.cells.tets().unwrap();
    let cx = |t: &[u32; 4]| t.iter().map(|&v| whole.points[v as usize][0]).sum::<f64>() / 4.0;
    let mut cells = Vec::new(); // (global cell, ghost)
    for (c, t) in tets.iter().enumerate() {
        let x = cx(t);
        let own = (x < cut) == (k == 0);
        if own {
            cells.push((c, false));
        } else if (x - cut).abs() < 0.1 {
            cells.push((c, true));
        }
    }
    let mut local = vec![u32::MAX; whole.points.len()];
    let mut owned_point = Vec::new();
    let mut piece = RawMesh::default();
    let (mut f, mut cid, mut ghost) = (Vec::new(), Vec::new(), Vec::new());
    let wf = &whole.point_fields[0].values;
    for &(c, g) in &cells {
        let mut t = [0u32; 4];
        for (slot, &v) in t.iter_mut().zip(&tets[c]) {
            if local[v as usize] == u32::MAX {
                local[v as usize] = piece.points.len() as u32;
                piece.points.push(whole.points[v as usize]);
                f.push(wf[v as usize]);
                owned_point.push(false);
            }
            *slot = local[v as usize];
            if !g {
                owned_point[*slot as usize] = true;
            }
        }
        piece.cells.push(tetcast::io::CellKind::Tetra, &t);
        cid.push(c as f64);
        ghost.push(if g { 1.0 } else { 0.0 });
    }
    let point_ghost = owned_point
        .iter()
        .map(|&o| if o { 0.0 } else { 1.0 })
        .collect();
    piece.point_fields = vec![field("f", 1, f), field("vtkGhostType", 1, point_ghost)];
    piece.cell_fields = vec![field("cid", 1, cid), field("vtkGhostType", 1, ghost)];
    piece
}

/// The `<Piece>…</Piece>` element of an ASCII `.vtu`.
fn piece_element(vtu: &str) -> &str {
    let a = vtu.find("<Piece").unwrap();
    let b = vtu.find("</Piece>").unwrap() + "</Piece>".len();
    &vtu[a..b]
}

/// Points used by the cells of `m` that are not ghosts, and those cells.
fn owned_counts(m: &RawMesh) -> (usize, usize) {
    let ghost = &m.cell_fields[1].values;
    let mut used = vec![false; m.points.len()];
    let mut cells = 0;
    for (t, &g) in m.cells.tets().unwrap().iter().zip(ghost) {
        if g == 0.0 {
            cells += 1;
            t.iter().for_each(|&v| used[v as usize] = true);
        }
    }
    (used.iter().filter(|&&u| u).count(), cells)
}

#[test]
fn ghost_cells_are_dropped_from_every_vtk_file() {
    let scratch = Scratch::new("vtu-ghosts");
    let whole = grid(4);
    let pieces = [ghost_piece(&whole, 0), ghost_piece(&whole, 1)];
    let ghosts: usize = pieces
        .iter()
        .map(|p| {
            p.cell_fields[1]
                .values
                .iter()
                .filter(|&&g| g != 0.0)
                .count()
        })
        .sum();
    assert!(ghosts > 20, "{ghosts} ghosts");
    let texts: Vec<String> = pieces
        .iter()
        .map(|p| String::from_utf8(vtu::to_vtu_bytes(p, VtuEncoding::Ascii)).unwrap())
        .collect();
    let first = &texts[0];
    let two = format!(
        "{}{}\n{}{}",
        &first[..first.find("<Piece").unwrap()],
        piece_element(&texts[0]),
        piece_element(&texts[1]),
        &first[first.find("</Piece>").unwrap() + "</Piece>".len()..]
    );
    std::fs::write(scratch.path("two.vtu"), &two).unwrap();

    // Two pieces with a ghost layer: every cell once, shared points welded.
    let m = read_mesh(&scratch.path("two.vtu")).unwrap();
    assert_eq!(m.points.len(), whole.points.len());
    assert_eq!(m.cells.len(), whole.cells.len());
    assert_eq!(m.skipped.ghosts, ghosts);
    assert!(m.cell_fields.iter().all(|f| f.name != "vtkGhostType"));
    assert!(m.point_fields.iter().all(|f| f.name != "vtkGhostType"));
    let mut cid: Vec<usize> = m.cell_fields[0]
        .values
        .iter()
        .map(|&c| c as usize)
        .collect();
    cid.sort_unstable();
    assert_eq!(cid, (0..whole.cells.len()).collect::<Vec<_>>());
    let mesh = tetcast::Mesh::from_raw(m).unwrap();
    assert_eq!(mesh.num_components(), 1);
    // Same image as the one-piece mesh (max channel difference ≤ 1e-6).
    let unsplit = tetcast::Mesh::from_raw(whole.clone()).unwrap();
    let tf = common::test_tf();
    let cam = r#"{"projection":"perspective","eye":[1.9,-1.9,2.1],"target":[0.2,1.0,0.6],"up":[0,0,1],"fov_y_deg":40}"#;
    let scene =
        tetcast::scene::Scene::from_json_str(&common::scene_json(24, 18, cam, "f", &tf, ""))
            .unwrap();
    let shown = common::images::assert_same_image(&mesh, &unsplit, &scene, "two pieces");
    assert!(shown > 0.1, "the scene shows little: max alpha {shown}");

    // One piece alone (.vtu, legacy .vtk): its ghosts and the points only they use go.
    let (points, cells) = owned_counts(&pieces[0]);
    std::fs::write(scratch.path("one.vtu"), &texts[0]).unwrap();
    let vtk = tetcast::io::vtk_legacy::to_vtk_bytes(&pieces[0], false);
    std::fs::write(scratch.path("one.vtk"), vtk).unwrap();
    for name in ["one.vtu", "one.vtk"] {
        let m = read_mesh(&scratch.path(name)).unwrap();
        assert_eq!((m.points.len(), m.cells.len()), (points, cells), "{name}");
        assert!(points < pieces[0].points.len(), "{name}");
        assert_eq!(m.skipped.ghosts, pieces[0].cells.len() - cells, "{name}");
        assert_eq!(m.cell_fields.len(), 1, "{name}");
        // The point field follows its points.
        for (p, v) in m.points.iter().zip(&m.point_fields[0].values) {
            let j = whole.points.iter().position(|q| q == p).unwrap();
            assert_eq!(*v, whole.point_fields[0].values[j], "{name}");
        }
        tetcast::Mesh::from_raw(m).unwrap().sanity_check().unwrap();
    }

    // `info` says how many were dropped.
    let out = common::bin::run(&["info", &scratch.arg("two.vtu")]);
    common::bin::expect_ok(&out);
    let text = common::bin::stdout(&out);
    assert!(
        text.contains(&format!("dropped {ghosts} ghost cells (vtkGhostType)")),
        "{text}"
    );
}

// --------------------------------------------- the error catalogue through the real binary

#[test]
fn vtu_errors() {
    let b = TET_VTU;
    let appended = to_vtu_bytes(&one_tet(), VtuEncoding::AppendedRaw { zlib: false });
    let tail = "\n  </AppendedData>\n</VTKFile>\n".len();
    let mut short = appended[..appended.len() - tail - 5].to_vec();
    short.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
    let cases = vec![
        case(
            "truncated",
            "truncated.vtu",
            first_lines(b, 9),
            &["line 9", "malformed XML"],
        ),
        case(
            "truncated-in-tag",
            "cut.vtu",
            b.as_bytes()[..b.find("NumberOfComponents").unwrap_or(0)].to_vec(),
            &["line 9", "malformed XML"],
        ),
        case(
            "truncated-binary",
            "short.vtu",
            short,
            &[
                "Piece 0 / Cells / DataArray \"types\"",
                "expected 1 (NumberOfCells)",
            ],
        ),
        case(
            "wrong-count",
            "count.vtu",
            edit(b, "NumberOfCells=\"1\"", "NumberOfCells=\"2\""),
            &[
                "Piece 0 / Cells / DataArray \"types\"",
                "holds 1 values, expected 2",
            ],
        ),
        case(
            "index-out-of-range",
            "range.vtu",
            edit(b, ">0 1 2 3<", ">0 1 2 7<"),
            &[
                "Piece 0 / Cells / DataArray \"connectivity\"",
                "id 7, outside 0..4",
            ],
        ),
        case(
            "negative-index",
            "negative.vtu",
            edit(b, ">0 1 2 3<", ">0 1 -2 3<"),
            &[
                "Piece 0 / Cells / DataArray \"connectivity\"",
                "id -2, outside 0..4",
            ],
        ),
        case(
            "nan-coordinate",
            "nan.vtu",
            edit(b, "0 0 0 1 0 0 0 1 0", "0 0 0 1 0 0 0 NaN 0"),
            &["first point 2", "NaN"],
        ),
        case(
            "inf-coordinate",
            "inf.vtu",
            edit(b, "0 0 0 1 0 0 0 1 0", "0 0 0 1 0 0 0 inf 0"),
            &["first point 2", "infinite"],
        ),
        nan_case(case(
            "nan-field",
            "nanfield.vtu",
            edit(b, "0 1 0.5 0.25", "0 nan 0.5 0.25"),
            &["point field 'f'", "first at point 1", "NaN", "nan_color"],
        )),
        case(
            "empty-mesh",
            "empty.vtu",
            edit(b, "NumberOfCells=\"1\"", "NumberOfCells=\"0\""),
            &["no tetrahedra"],
        ),
        case(
            "negative-count",
            "negcount.vtu",
            edit(b, "NumberOfPoints=\"4\"", "NumberOfPoints=\"-4\""),
            &["Piece 0", "NumberOfPoints", "non-negative integer"],
        ),
        case(
            "hexahedron",
            "hex.vtu",
            edit(b, ">10<", ">12<"),
            &[
                "Piece 0 / Cells / DataArray \"types\"",
                "cell 0 has 4 vertices",
                "VTK type 12 (hexahedron) has 8",
            ],
        ),
        case(
            "invalid-utf8",
            "utf8.vtu",
            [&b.as_bytes()[..60], b"\xff\xfe", &b.as_bytes()[60..]].concat(),
            &["byte 60", "UTF-8"],
        ),
        case(
            "wrong-type",
            "type.vtu",
            edit(b, "type=\"UnstructuredGrid\"", "type=\"ImageData\""),
            &["VTKFile", "UnstructuredGrid"],
        ),
        case(
            "lz4-corrupt",
            "lz4.vtu",
            corrupt_appended("mixed_lz4.vtu"),
            &["DataArray \"lin\"", "LZ4 block 0"],
        ),
        case(
            "lzma-corrupt",
            "lzma.vtu",
            corrupt_appended("mixed_lzma.vtu"),
            &["DataArray \"lin\"", "LZMA block 0"],
        ),
    ];
    assert_no_failures(run_mesh_cases("vtu", cases));
}

/// A file of `tests/data/vtu/` (written by VTK, appended raw data, 256-byte blocks) with bytes
/// 24..60 of its appended data flipped: inside the first compressed block of the first array
/// (`lin`, 288 bytes in 2 blocks, so a 20-byte header).
fn corrupt_appended(name: &str) -> Vec<u8> {
    let mut b = std::fs::read(data(name)).unwrap();
    let start = b.windows(15).position(|w| w == b"<AppendedData e").unwrap();
    let us = start + b[start..].iter().position(|&c| c == b'_').unwrap() + 1;
    for x in &mut b[us + 24..us + 60] {
        *x ^= 0xa5;
    }
    b
}

/// A `.vtu` claiming 10^12 points fails at once (no allocation of the claimed size), in
/// ASCII and in binary encoding.
#[test]
fn vtu_claiming_a_trillion_points_fails_fast() {
    let scratch = Scratch::new("catalogue-huge");
    let dir = scratch.dir("huge");
    let ascii = edit(
        TET_VTU,
        "NumberOfPoints=\"4\"",
        "NumberOfPoints=\"1000000000000\"",
    );
    let binary = String::from_utf8(to_vtu_bytes(&one_tet(), VtuEncoding::Binary { zlib: true }))
        .expect("the binary .vtu is UTF-8 (base64)")
        .replacen(
            "NumberOfPoints=\"4\"",
            "NumberOfPoints=\"1000000000000\"",
            1,
        );
    let mut failures = Vec::new();
    for (name, bytes) in [("huge.vtu", ascii), ("huge-zlib.vtu", binary.into_bytes())] {
        let p = dir.join(name);
        std::fs::write(&p, bytes).expect("write the file");
        let out = run(&["info", p.to_str().unwrap_or("")]);
        if let Err(e) = check_error(
            &out,
            &[name, "Piece 0 / Points", "NumberOfPoints 1000000000000"],
        ) {
            failures.push(format!("{name}: {e}"));
        }
    }
    assert_no_failures(failures);
}

// ----------------------------------------------------------- LZ4 and LZMA compressed files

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
