//! The error catalogue through the real binary, Exodus II files (written in the test by
//! tests/common/exodus.rs): truncated data and headers, missing coordinates, node ids out of
//! range, unknown or mismatched element types, netCDF-4/HDF5 and CDF-5 files, files that are
//! not netCDF, huge claims, and a hole in the truth table
//! (NaN values: `info` reports them, `render` of that field fails). Every case goes through
//! `tetcast info` and `tetcast render`: exit code 2, exactly one line on stderr starting with
//! `tetcast: error:`, naming the file and the place (variable or byte offset) and saying what
//! was expected; "panicked" nowhere; a failed render leaves no output file. A good file
//! renders.

use crate::common;

use common::bin::{expect_ok, run, Scratch};
use common::catalogue::*;
use common::exodus::*;

/// The sample model without its quad block (`render` would warn about it on stderr) and
/// with an element variable "f" that the hex block lacks, so the tests' scene (field "f")
/// picks it.
fn with_f_hole() -> Vec<u8> {
    let mut e = sample();
    e.blocks.remove(1);
    e.elem = vec![ElemVar {
        name: "f".into(),
        per_block: vec![Some(vec![vec![1.0, 2.0], vec![3.0, 4.0]]), None],
    }];
    e.bytes()
}

#[test]
fn exodus_errors() {
    let good = sample().bytes();
    let last = good
        .windows(17)
        .position(|w| w == b"vals_elem_var2eb2")
        .unwrap();
    let at_nodes = good.windows(9).position(|w| w == b"num_nodes").unwrap();
    let mut huge = good.clone();
    huge[at_nodes + 12..at_nodes + 16].copy_from_slice(&0x7fff_ffffu32.to_be_bytes());
    let mut many_dims = good.clone();
    many_dims[12..16].copy_from_slice(&0x7fff_ffffu32.to_be_bytes());
    let mut no_y = sample().to_nc();
    no_y.remove_var("coordy");
    let mut bad_id = sample();
    bad_id.blocks[2].conn[5] = 10;
    let mut foo = sample();
    foo.blocks[0].elem_type = "FOO".into();
    let mut hex8 = sample();
    hex8.blocks[2].elem_type = "HEX20".into();
    let mut hdf5 = b"\x89HDF\r\n\x1a\n".to_vec();
    hdf5.resize(4096, 0);
    let mut cdf5 = good.clone();
    cdf5[3] = 5;
    let cases = vec![
        case(
            "truncated-data",
            "cut.exo",
            good[..good.len() - 8].to_vec(),
            &["byte ", "goes past the end of the file", "the file is truncated"],
        ),
        case(
            "truncated-header",
            "cuthead.exo",
            good[..last + 50].to_vec(),
            &[
                Box::leak(format!("byte {}", last + 48).into_boxed_str()),
                "the file ends inside the netCDF header",
            ],
        ),
        case(
            "missing-coordinates",
            "noy.exo",
            no_y.to_bytes(),
            &["missing coordinates: no variable coordy (num_dim is 3)"],
        ),
        case(
            "node-id-out-of-range",
            "id.exo",
            bad_id.bytes(),
            &["variable connect3: element 1 node 6 has id 10; node ids go from 1 to 9 (num_nodes)"],
        ),
        case(
            "unknown-element-type",
            "foo.exo",
            foo.bytes(),
            &["variable connect1: elem_type \"FOO\" is not an element type this reader knows"],
        ),
        case(
            "element-type-node-count",
            "hex.exo",
            hex8.bytes(),
            &["variable connect3: elem_type \"HEX20\" does not match its 8 nodes per element"],
        ),
        case(
            "netcdf4-hdf5",
            "h5.exo",
            hdf5,
            &["netCDF-4 (HDF5)", "nccopy -k classic"],
        ),
        case("cdf5", "cdf5.exo", cdf5, &["CDF-5", "nccopy -k classic"]),
        case(
            "not-netcdf",
            "text.e",
            TET_MSH.as_bytes().to_vec(),
            &["byte 0", "not a netCDF-3 file"],
        ),
        case(
            "huge-dimension",
            "huge.ex2",
            huge,
            &["variable \"coordx\" claims more bytes than the file's"],
        ),
        case(
            "huge-count",
            "count.exo",
            many_dims,
            &["byte 12", "the number of dimensions is 2147483647, more than the"],
        ),
        nan_case(case(
            "truth-table-hole",
            "hole.exo",
            with_f_hole(),
            &["cell field 'f'"],
        )),
    ];
    assert_no_failures(run_mesh_cases("exodus", cases));
}

#[test]
fn a_good_exodus_file_renders() {
    let s = Scratch::new("catalogue-exodus-good");
    let mut e = sample();
    e.nodal[0].0 = "f".into();
    std::fs::write(s.path("good.exo"), e.bytes()).unwrap();
    std::fs::write(s.path("scene.json"), SCENE).unwrap();
    let out = run(&["info", &s.arg("good.exo")]);
    expect_ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("cells       2 tetra, 1 hexahedron; skipped 1 surface cell"),
        "{text}"
    );
    assert!(
        text.contains("field       exodus:block (cell, 1 comp.)"),
        "{text}"
    );
    let out = run(&[
        "render",
        &s.arg("good.exo"),
        "--scene",
        &s.arg("scene.json"),
        "-o",
        &s.arg("out.png"),
    ]);
    expect_ok(&out);
    assert!(s.path("out.png").is_file());
}

/// The sample model with a text attribute of `bytes` bytes on `coordx` (a long header).
fn with_long_attribute(bytes: usize) -> Vec<u8> {
    let mut nc = sample().to_nc();
    nc.var_mut("coordx")
        .attrs
        .push(("note".into(), "x".repeat(bytes)));
    nc.to_bytes()
}

#[test]
fn a_long_header_costs_linear_work() {
    // The header is walked once and its variables looked up in hash maps: twice the
    // header, about twice the work (bytes walked and read, lookups). The netCDF reader used
    // before parsed the header again for every 1 KiB (quadratic: 52 s for 4 MB).
    let read = |b: &[u8]| {
        let (m, w) = tetcast::io::work::measure(|| {
            tetcast::io::exodus::parse_exodus(
                b,
                std::path::Path::new("long.exo"),
                &Default::default(),
            )
        });
        (m.unwrap(), w)
    };
    let (small, w1) = read(&with_long_attribute(200_000));
    let (large, w2) = read(&with_long_attribute(400_000));
    assert_eq!(small.points.len(), 9);
    assert_eq!(large.cells.len(), small.cells.len());
    let ratio = w2 as f64 / w1 as f64;
    assert!(ratio <= 2.2, "work {w1} then {w2}: ratio {ratio:.2}");
}

#[test]
fn an_eight_megabyte_attribute_finishes() {
    // 52 s for a 4 MB attribute before (quadratic; 8 MB: about 200 s); the watchdog of
    // `run` bounds it.
    let s = Scratch::new("catalogue-exodus-long");
    std::fs::write(s.path("long.exo"), with_long_attribute(8 << 20)).unwrap();
    let out = run(&["info", &s.arg("long.exo")]);
    expect_ok(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("field       temp (point, 1 comp.)"));
}
