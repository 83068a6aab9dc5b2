//! The error catalogue through the real binary, VTK XML `.vtu` files: truncated (in text,
//! inside a tag, in appended binary data), wrong counts, ids out of range, NaN and infinite
//! values, empty meshes, non-tet cells, invalid UTF-8, the wrong file type, and a claim of
//! 10^12 points that must fail at once. Every case goes through `tetcast info` and
//! `tetcast render`: exit code 2, exactly one line on stderr starting with
//! `tetcast: error:`, naming the file and the place (line, byte offset or XML element) and
//! saying what was expected; "panicked" nowhere; a failed render leaves no output file.
//! The shared machinery and the base files are in `tests/common/catalogue.rs`.

use crate::common;

use std::time::{Duration, Instant};

use common::bin::{run, Scratch};
use common::catalogue::*;
use tetcast::io::vtu::{to_vtu_bytes, VtuEncoding};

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
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/vtu")
        .join(name);
    let mut b = std::fs::read(path).unwrap();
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
        let t = Instant::now();
        let out = run(&["info", p.to_str().unwrap_or("")]);
        let took = t.elapsed();
        if let Err(e) = check_error(
            &out,
            &[name, "Piece 0 / Points", "NumberOfPoints 1000000000000"],
        ) {
            failures.push(format!("{name}: {e}"));
        }
        if took > Duration::from_secs(2) {
            failures.push(format!(
                "{name}: took {took:?}; a huge claim must fail fast"
            ));
        }
    }
    assert_no_failures(failures);
}
