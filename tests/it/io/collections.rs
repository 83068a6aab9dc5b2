//! The error catalogue through the real binary, collections: `.pvtu` files whose pieces are
//! missing, broken, outside the directory or of the wrong kind, and `.pvd` series whose steps
//! are missing, broken, nested or absent. Every case goes through `tetcast info` and
//! `tetcast render`: exit code 2, one line naming the collection, the piece or step and the
//! file at fault; a failed render leaves no output. The machinery is in
//! `tests/common/catalogue.rs`.

use crate::common;

use common::catalogue::*;

fn pvtu(pieces: &[&str]) -> Vec<u8> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"0.1\">\n<PUnstructuredGrid GhostLevel=\"0\">\n<PPointData><PDataArray type=\"Float64\" Name=\"f\"/></PPointData>\n<PPoints><PDataArray type=\"Float64\" NumberOfComponents=\"3\"/></PPoints>\n",
    );
    for p in pieces {
        s += &format!("<Piece Source=\"{p}\"/>\n");
    }
    s += "</PUnstructuredGrid>\n</VTKFile>\n";
    s.into_bytes()
}

fn pvd(files: &[&str]) -> Vec<u8> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (k, f) in files.iter().enumerate() {
        s += &format!("<DataSet timestep=\"{k}\" part=\"0\" file=\"{f}\"/>\n");
    }
    s += "</Collection>\n</VTKFile>\n";
    s.into_bytes()
}

/// A `.pvd` of (timestep, file) entries.
fn pvd_parts(entries: &[(&str, &str)]) -> Vec<u8> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (k, (t, f)) in entries.iter().enumerate() {
        s += &format!("<DataSet timestep=\"{t}\" part=\"{k}\" file=\"{f}\"/>\n");
    }
    s += "</Collection>\n</VTKFile>\n";
    s.into_bytes()
}

fn many(
    name: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    arg: &'static str,
    expect: &[&'static str],
) -> MeshCase {
    MeshCase {
        name,
        files,
        arg,
        expect: expect.to_vec(),
        info_ok: false,
    }
}

#[test]
fn collection_errors() {
    let tet = TET_VTU.as_bytes().to_vec();
    let broken = first_lines(TET_VTU, 9);
    let cases = vec![
        many(
            "pvtu-missing-piece",
            vec![
                ("m.pvtu", pvtu(&["a.vtu", "b.vtu"])),
                ("a.vtu", tet.clone()),
            ],
            "m.pvtu",
            &["m.pvtu", "Piece 1", "\"b.vtu\""],
        ),
        many(
            "pvtu-broken-piece",
            vec![
                ("m.pvtu", pvtu(&["a.vtu", "b.vtu"])),
                ("a.vtu", tet.clone()),
                ("b.vtu", broken.clone()),
            ],
            "m.pvtu",
            &["b.vtu", "line 9", "malformed XML"],
        ),
        many(
            "pvtu-outside",
            vec![
                ("m.pvtu", pvtu(&["a.vtu", "../x.vtu"])),
                ("a.vtu", tet.clone()),
            ],
            "m.pvtu",
            &["m.pvtu", "Piece 1", "lies outside the directory"],
        ),
        many(
            "pvtu-undeclared",
            vec![
                ("m.pvtu", pvtu(&["a.vtu"])),
                ("a.vtu", edit(TET_VTU, "Name=\"f\"", "Name=\"g\"")),
            ],
            "m.pvtu",
            &["m.pvtu", "Piece 0", "\"f\"", "declared"],
        ),
        many(
            "pvtu-no-pieces",
            vec![("m.pvtu", pvtu(&[]))],
            "m.pvtu",
            &["m.pvtu", "no <Piece> elements"],
        ),
        many(
            "pvd-missing-step",
            vec![("s.pvd", pvd(&["a.vtu", "b.vtu"])), ("a.vtu", tet.clone())],
            "s.pvd",
            &["s.pvd", "\"b.vtu\""],
        ),
        many(
            "pvd-broken-step",
            vec![("s.pvd", pvd(&["a.vtu"])), ("a.vtu", broken.clone())],
            "s.pvd",
            &["a.vtu", "line 9", "malformed XML"],
        ),
        many(
            "pvd-nested",
            vec![("s.pvd", pvd(&["s.pvd"]))],
            "s.pvd",
            &["s.pvd", "a collection inside a collection is not supported"],
        ),
        many(
            "pvtu-piece-twice",
            vec![
                ("m.pvtu", pvtu(&["a.vtu", "b.vtu", "./a.vtu"])),
                ("a.vtu", tet.clone()),
                ("b.vtu", tet.clone()),
            ],
            "m.pvtu",
            &[
                "m.pvtu",
                "Piece 2",
                "piece 2 names \"./a.vtu\", the file of piece 0 already",
            ],
        ),
        many(
            "pvd-part-twice",
            vec![
                (
                    "s.pvd",
                    pvd_parts(&[("0", "a.vtu"), ("1", "a.vtu"), ("1", "a.vtu")]),
                ),
                ("a.vtu", tet.clone()),
            ],
            "s.pvd",
            &[
                "s.pvd",
                "DataSet 2",
                "part 1 names \"a.vtu\", the file of part 0 already",
            ],
        ),
        many("pvd-empty", vec![("s.pvd", pvd(&[]))], "s.pvd", &["s.pvd"]),
        many(
            "pvd-not-a-collection",
            vec![("s.pvd", tet.clone())],
            "s.pvd",
            &["s.pvd", "Collection"],
        ),
    ];
    assert_no_failures(run_mesh_cases("collections", cases));
}

/// `steps` steps, all naming `a.vtu` (a mesh that does not change), at times 0.1 k.
fn steps_pvd(steps: usize) -> Vec<u8> {
    let times: Vec<String> = (0..steps).map(|k| format!("{}", k as f64 * 0.1)).collect();
    let entries: Vec<(&str, &str)> = times.iter().map(|t| (t.as_str(), "a.vtu")).collect();
    pvd_parts(&entries)
}

/// The work (`tetcast::io::work`) of listing the steps of `path`.
fn pvd_work(path: &std::path::Path) -> (Vec<tetcast::io::collection::CollectionStep>, u64) {
    let (steps, w) = tetcast::io::work::measure(|| tetcast::io::collection::read_pvd(path));
    (steps.unwrap(), w)
}

#[test]
fn pvd_steps_and_parts_cost_linear_work() {
    // Each entry's timestep was looked up among all steps so far (quadratic in the
    // steps); now one hash probe. Twice the steps, about twice the work (quadratic: 4).
    let s = common::bin::Scratch::new("pvd-linear");
    std::fs::write(s.path("a.vtu"), TET_VTU).unwrap();
    std::fs::write(s.path("s1.pvd"), steps_pvd(2000)).unwrap();
    std::fs::write(s.path("s2.pvd"), steps_pvd(4000)).unwrap();
    let (small, w1) = pvd_work(&s.path("s1.pvd"));
    let (large, w2) = pvd_work(&s.path("s2.pvd"));
    assert_eq!((small.len(), large.len()), (2000, 4000));
    assert_eq!(large[3].time, 0.30000000000000004);
    let ratio = w2 as f64 / w1 as f64;
    assert!(ratio <= 2.2, "steps: work {w1} then {w2}: ratio {ratio:.2}");
    // Parts of one step: each distinct file is read once, merged with hash lookups.
    let parts = |n: usize, name: &str| {
        let files: Vec<String> = (0..n).map(|k| format!("p{k}.vtu")).collect();
        let entries: Vec<(&str, &str)> = files.iter().map(|f| ("0", f.as_str())).collect();
        std::fs::write(s.path(name), pvd_parts(&entries)).unwrap();
        let (m, w) = tetcast::io::work::measure(|| tetcast::io::read_mesh(&s.path(name)));
        assert_eq!(m.unwrap().cells.len(), n);
        w
    };
    for k in 0..1000 {
        let moved = TET_VTU.replace("0 0 0 1 0 0", &format!("{k} 0 0 {} 0 0", k + 1));
        std::fs::write(s.path(&format!("p{k}.vtu")), moved).unwrap();
    }
    let (w1, w2) = (parts(500, "p1.pvd"), parts(1000, "p2.pvd"));
    let ratio = w2 as f64 / w1 as f64;
    assert!(ratio <= 2.2, "parts: work {w1} then {w2}: ratio {ratio:.2}");
}

#[test]
fn large_collections_finish_and_info_summarises_them() {
    let s = common::bin::Scratch::new("pvd-large");
    std::fs::write(s.path("a.vtu"), TET_VTU).unwrap();
    // 200 000 steps: 70 s for 100 000 before (quadratic); the watchdog of `run` bounds it.
    std::fs::write(s.path("s.pvd"), steps_pvd(200_000)).unwrap();
    let out = common::bin::run(&["info", &s.arg("s.pvd")]);
    common::bin::expect_ok(&out);
    let text = common::bin::stdout(&out);
    assert!(
        text.contains("series      200000 steps, 200000 files"),
        "{text}"
    );
    assert!(text.contains("  … and 199990 more steps"), "{text}");
    // Times read at f32-like precision: 3 × 0.1 is 0.3.
    assert!(text.contains("  step 3     t = 0.3 "), "{text}");
    assert!(!text.contains("0.30000000000000004"), "{text}");
    assert!(text.lines().count() < 40, "{} lines", text.lines().count());
    // A step of 1000 parts: its line names the first three and counts the rest.
    let files: Vec<String> = (0..1000).map(|k| format!("p{k}.vtu")).collect();
    for (k, f) in files.iter().enumerate() {
        let moved = TET_VTU.replace("0 0 0 1 0 0", &format!("{k} 0 0 {} 0 0", k + 1));
        std::fs::write(s.path(f), moved).unwrap();
    }
    let entries: Vec<(&str, &str)> = files.iter().map(|f| ("0.5", f.as_str())).collect();
    std::fs::write(s.path("parts.pvd"), pvd_parts(&entries)).unwrap();
    let out = common::bin::run(&["info", &s.arg("parts.pvd")]);
    common::bin::expect_ok(&out);
    let text = common::bin::stdout(&out);
    let longest = text.lines().map(|l| l.chars().count()).max().unwrap_or(0);
    assert!(longest < 1000, "a line of {longest} characters: {text}");
    assert!(
        text.contains("p2.vtu, … and 997 more (1000 parts)"),
        "{text}"
    );
    // A `.pvtu` naming one file a million times is refused at the second piece, without
    // reading the file again.
    let mut p = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\">\n<PUnstructuredGrid>\n",
    );
    for _ in 0..1_000_000 {
        p += "<Piece Source=\"a.vtu\"/>\n";
    }
    p += "</PUnstructuredGrid>\n</VTKFile>\n";
    std::fs::write(s.path("m.pvtu"), p).unwrap();
    common::bin::expect_error(
        &common::bin::run(&["info", &s.arg("m.pvtu")]),
        &[
            "m.pvtu",
            "Piece 1",
            "piece 1 names \"a.vtu\", the file of piece 0 already",
        ],
    );
}
