//! The error catalogue through the real binary, Gmsh `.msh` files: truncated, wrong
//! counts, node tags that do not exist, non-tet elements, NaN values, empty meshes, huge
//! claims, invalid UTF-8 and unsupported versions. Every case goes through `tetcast info`
//! and `tetcast render`: exit code 2, exactly one line on stderr starting with
//! `tetcast: error:`, naming the file and the place (line or byte offset) and saying what
//! was expected; "panicked" nowhere; a failed render leaves no output file. The shared
//! machinery and the base files are in `tests/common/catalogue.rs`.

use crate::common;

use common::catalogue::*;

#[test]
fn msh_errors() {
    let b = TET_MSH;
    let cases = vec![
        case(
            "truncated",
            "truncated.msh",
            first_lines(b, 7),
            &["line 5", "the number of nodes is 4"],
        ),
        case(
            "truncated-after-nodes",
            "cut.msh",
            first_lines(b, 12),
            &[
                "line 12",
                "the number of elements is 1, more than the file can hold",
            ],
        ),
        case(
            "wrong-count",
            "count.msh",
            edit(b, "$Elements\n1\n", "$Elements\n2\n"),
            &["line 14", "expected an element tag, found \"$EndElements\""],
        ),
        case(
            "index-out-of-range",
            "range.msh",
            edit(b, "1 4 2 0 1 1 2 3 4", "1 4 2 0 1 1 2 3 5"),
            &["line 13", "element 1", "node tag 5, which is not in $Nodes"],
        ),
        case(
            "negative-index",
            "negative.msh",
            edit(b, "1 4 2 0 1 1 2 3 4", "1 4 2 0 1 1 2 -3 4"),
            &["element 1", "node tag -3"],
        ),
        case(
            "hexahedron",
            "hex.msh",
            edit(b, "1 4 2 0 1 1 2 3 4", "1 5 2 0 1 1 2 3 4 1 2 3 9"),
            &[
                "line 13",
                "element 1 uses node tag 9, which is not in $Nodes",
            ],
        ),
        case(
            "nan-coordinate",
            "nan.msh",
            edit(b, "3 0 1 0", "3 0 nan 0"),
            &["first point 2", "NaN"],
        ),
        nan_case(case(
            "nan-field",
            "nanfield.msh",
            edit(b, "3 0.5", "3 nan"),
            &["point field 'f'", "first at point 2"],
        )),
        case(
            "negative-count",
            "negcount.msh",
            edit(b, "$Nodes\n4\n", "$Nodes\n-4\n"),
            &[
                "line 5",
                "the number of nodes is -4; expected a non-negative count",
            ],
        ),
        case(
            "zero-nodes",
            "zero.msh",
            edit(
                b,
                "$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n",
                "$Nodes\n0\n",
            ),
            &[
                "line 9",
                "element 1 uses node tag 1, which is not in $Nodes",
            ],
        ),
        case(
            "empty-mesh",
            "empty.msh",
            edit(b, "1 4 2 0 1 1 2 3 4", "1 2 2 0 1 1 2 3"),
            &["no volume cells", "skipped 1 surface cell"],
        ),
        case(
            "huge-claim",
            "huge.msh",
            edit(b, "$Nodes\n4\n", "$Nodes\n1000000000000\n"),
            &["line 5", "1000000000000, more than the file can hold"],
        ),
        case(
            "invalid-utf8",
            "utf8.msh",
            [&b.as_bytes()[..45], b"\xff", &b.as_bytes()[45..]].concat(),
            &["byte 45", "UTF-8"],
        ),
        case(
            "version",
            "v3.msh",
            edit(b, "2.2 0 8", "3.0 0 8"),
            &["line 2", "MSH version 3.0 is not supported"],
        ),
    ];
    assert_no_failures(run_mesh_cases("msh", cases));
}

/// `TET_MSH` (one view "f") followed by `views` more `$NodeData` sections named "f", all
/// of time step 0: every one starts a view of its own ("f (2)", "f (3)", …).
fn many_views(views: usize) -> String {
    let mut s = TET_MSH.to_string();
    for k in 0..views {
        s += &format!(
            "$NodeData\n1\n\"f\"\n1\n0.0\n3\n0\n1\n4\n1 {k}\n2 1.0\n3 0.5\n4 0.25\n$EndNodeData\n"
        );
    }
    s
}

/// The work (lookups and bytes read, `tetcast::io::work`) of parsing `text`.
fn msh_work(text: &str) -> (tetcast::io::RawMesh, u64) {
    let (m, w) = tetcast::io::work::measure(|| {
        tetcast::io::gmsh::parse_msh(text.as_bytes(), std::path::Path::new("v.msh"))
    });
    (m.unwrap(), w)
}

#[test]
fn views_of_one_name_cost_linear_work() {
    // Grouping sections into views looked through every view, and naming the k-th
    // "f (k)" tried every suffix against every view: cubic in the number of sections. Now
    // each section is a few hash probes: twice the views, about twice the work (quadratic
    // would be 4 times, cubic 8).
    let (small, w1) = msh_work(&many_views(1000));
    let (large, w2) = msh_work(&many_views(2000));
    assert_eq!(small.point_fields.len(), 1001);
    assert_eq!(large.point_fields.len(), 2001);
    let names: Vec<&str> = large.point_fields[..3]
        .iter()
        .map(|f| f.name.as_str())
        .collect();
    assert_eq!(names, ["f", "f (2)", "f (3)"]);
    assert_eq!(large.point_fields[2000].name, "f (2001)");
    assert_eq!(large.point_fields[2000].values[0], 1999.0);
    let ratio = w2 as f64 / w1 as f64;
    assert!(ratio <= 2.2, "work {w1} then {w2}: ratio {ratio:.2}");
}

#[test]
fn eight_thousand_views_finish() {
    // 8000 views took 100 s or more before (4000: 25 s); the watchdog of `run` bounds it.
    let s = common::bin::Scratch::new("msh-many-views");
    std::fs::write(s.path("v.msh"), many_views(8000)).unwrap();
    let out = common::bin::run(&["info", &s.arg("v.msh")]);
    common::bin::expect_ok(&out);
    assert!(common::bin::stdout(&out).contains("field       f (8001) (point, 1 comp.)"));
}
