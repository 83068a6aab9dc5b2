//! `read_mesh` on the repository's committed meshes: the `.vtu` files written by meshio
//! (their exact contents, and rewriting them in every encoding), the TetGen twins of the
//! `.vtu` meshes (the same data), the peer's real TetGen files (ignored unless asked for:
//! they are outside the repository), and the dispatch by file extension (unknown extensions
//! and missing files).

use crate::common;

use std::path::{Path, PathBuf};

use common::bin::root;
use common::readers::*;
use tetcast::io::read_mesh;
use tetcast::io::vtu::{self, VtuEncoding};
use tetcast::{Error, Location};

/// A file of the repository's `meshes/` folder (the peer's meshio files are kept there byte
/// for byte).
fn data(name: &str) -> PathBuf {
    root().join("meshes").join(name)
}

fn range(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

#[test]
fn meshio_sphere_10k() {
    let m = read_mesh(&data("sphere_10k.vtu")).unwrap();
    assert_eq!(m.points.len(), 1927);
    assert_eq!(m.cells.len(), 9751);
    assert_eq!(m.cells.tets().unwrap()[0], [949, 1056, 660, 1045]);
    assert_eq!(m.cells.tets().unwrap()[1], [600, 599, 980, 1694]);
    assert_eq!(
        *m.cells.tets().unwrap().last().unwrap(),
        [1310, 1528, 894, 880]
    );
    assert_eq!(m.points[0], [-0.5257311121191336, 0.85065080835204, 0.0]);
    assert_eq!(m.point_fields.len(), 1);
    assert!(m.cell_fields.is_empty());
    let f = &m.point_fields[0];
    assert_eq!(
        (f.name.as_str(), f.components, f.values.len()),
        ("f", 1, 1927)
    );
    assert_eq!(range(&f.values), (0.06812712798546694, 1.1179484455927033));
}

#[test]
fn meshio_torus_tw() {
    let m = read_mesh(&data("torus_tw.vtu")).unwrap();
    assert_eq!((m.points.len(), m.cells.len()), (1918, 5924));
    assert_eq!(m.cells.tets().unwrap()[0], [1435, 1146, 1087, 1103]);
    assert_eq!(m.cells.tets().unwrap()[1], [429, 497, 481, 406]);
    assert_eq!(
        *m.cells.tets().unwrap().last().unwrap(),
        [1917, 373, 403, 324]
    );
    assert_eq!(m.points[0], [-1.4, 1.7145055188062944e-16, 0.0]);
    assert_eq!(
        range(&m.point_fields[0].values),
        (0.010108124480755461, 1.0452337780887677)
    );
}

#[test]
fn meshio_file_survives_rewriting_in_every_encoding() {
    let m = read_mesh(&data("torus_tw.vtu")).unwrap();
    for enc in all_encodings() {
        assert_same(&m, &pv(&vtu::to_vtu_bytes(&m, enc)).unwrap());
    }
}

/// The repository's TetGen meshes hold the same data as their `.vtu` twins (written by
/// meshio): the attribute names come from the `.node` header comment.
#[test]
fn repository_tetgen_meshes_match_their_vtu() {
    for name in ["cavity", "two_spheres"] {
        let v = read_mesh(&data(&format!("{name}.vtu"))).unwrap();
        let t = read_mesh(&data(&format!("{name}.node"))).unwrap();
        assert!(v.cells.len() > 1000, "{name}");
        assert_eq!(t.points, v.points, "{name}");
        assert_eq!(t.cells, v.cells, "{name}");
        assert_eq!(t.point_fields, v.point_fields, "{name}: f and lin");
        let names: Vec<_> = v.point_fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["f", "lin"]);
        // The one tet attribute is the vtu's cellid_mod7, named `region` by the TetGen rule.
        assert_eq!(t.cell_fields.len(), 1);
        assert_eq!(t.cell_fields[0].name, "region");
        assert_eq!(v.cell_fields[0].name, "cellid_mod7");
        assert_eq!(t.cell_fields[0].values, v.cell_fields[0].values);
    }
}

/// Every `.vtu` of the repository reads, and re-reads the same after writing it again.
#[test]
fn every_repository_vtu_reads() {
    let mut n = 0;
    for entry in std::fs::read_dir(data("")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "vtu") {
            let m = read_mesh(&p).unwrap_or_else(|e| panic!("{e}"));
            assert!(!m.cells.is_empty(), "{}", p.display());
            let again = vtu::to_vtu_bytes(&m, VtuEncoding::AppendedRaw { zlib: true });
            assert_same(&m, &pv(&again).unwrap());
            n += 1;
        }
    }
    assert!(n >= 2);
}

/// The real TetGen files live in the peer data folder beside the repository (or where
/// `TETCAST_PEER_MESHES` points): 690 kB that are not the repository's, so the test is
/// ignored by default; with `--ignored` a missing file is a failure.
#[test]
#[ignore = "needs ../shared/peer: the VTK peer's TetGen files (or TETCAST_PEER_MESHES)"]
fn real_tetgen_files_match_the_vtu() {
    let dir = std::env::var_os("TETCAST_PEER_MESHES")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("..").join("shared").join("peer").join("meshes"));
    for name in ["sphere_10k", "torus_tw"] {
        let base = dir.join(name);
        assert!(
            base.with_extension("node").is_file(),
            "no {}",
            base.with_extension("node").display()
        );
        let t = read_mesh(&base.with_extension("ele")).unwrap();
        let v = read_mesh(&data(&format!("{name}.vtu"))).unwrap();
        assert_eq!(t.points, v.points);
        assert_eq!(t.cells.len(), v.cells.len());
        assert_eq!(t.cells, v.cells);
        assert_eq!(
            t.point_fields, v.point_fields,
            "the attribute is named f by the header comment"
        );
        assert_eq!(read_mesh(&base).unwrap(), t);
    }
}

// ---------------------------------------------------------------- read_mesh

#[test]
fn read_mesh_rejects_unknown_extensions() {
    let (loc, m) = parse_err(read_mesh(Path::new("model.stl")));
    assert_eq!(loc, Location::None);
    assert_eq!(
        m,
        "model.stl: unknown mesh file type; supported: .vtu (VTK XML UnstructuredGrid), \
         .pvtu (its parallel pieces), .vts (VTK XML StructuredGrid), \
         .vtr (VTK XML RectilinearGrid), .vtm (VTK multi-block), \
         .pvd (ParaView collection), .vtk (legacy VTK), \
         .node/.ele (TetGen, or their base name without extension), .msh (Gmsh 2.2, 4.0, 4.1), \
         .mesh/.meshb (Medit), .e/.exo/.ex2 (Exodus II)"
    );
    assert!(matches!(
        read_mesh(Path::new("no/such/file.vtu")),
        Err(Error::Io { .. })
    ));
}
