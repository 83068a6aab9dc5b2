//! The error catalogue through the real binary, collections: `.pvtu` files whose pieces are
//! missing, broken, outside the directory or of the wrong kind, and `.pvd` series whose steps
//! are missing, broken, nested or absent. Every case goes through `tetcast info` and
//! `tetcast render`: exit code 2, one line naming the collection, the piece or step and the
//! file at fault; a failed render leaves no output. The machinery is in
//! `tests/common/catalogue.rs`.

mod common;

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
