//! The VTK XML `.vtu` reader and writer: round trips through every encoding, byte order and
//! header type, files on disk, base64 header and data as one stream, hand-written files
//! (two pieces, skipped arrays, self-closing and empty pieces) and a catalogue of broken
//! inputs (each must give `Err(Error::Parse)` naming the place, never a panic): non-tet
//! cells, bad attributes and arrays, invalid UTF-8, base64 and zlib, truncations, huge
//! claims, appended offsets, and random byte mutations.

use crate::common;

use std::time::{Duration, Instant};

use base64::Engine as _;
use common::bin::Scratch;
use common::readers::*;
use tetcast::io::vtu::{self, VtuEncoding, VtuWriteOptions};
use tetcast::io::{read_mesh, RawMesh};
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
    let t = Instant::now();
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
    assert!(
        t.elapsed() < Duration::from_secs(2),
        "took {:?}",
        t.elapsed()
    );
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
