//! The Medit reader (`.mesh` / `.meshb` with `.sol` / `.solb`): a hand-written ASCII mix of
//! tetrahedra, prisms, pyramids and hexahedra (volume, orientation, conformity, refs,
//! skipped lower-dimensional cells), the quirks of the files MMG, Gmsh and meshio write,
//! binary round trips in versions 1–4 and big-endian, solution fields (ASCII and binary),
//! a catalogue of broken inputs (each an `Error::Parse` naming the line or byte offset),
//! truncations, random byte mutations, and a mesh of hexahedra and pyramids that renders
//! like the same volume split into tets (brute-force oracle).
//!
//! The error catalogue through the real binary, Medit `.mesh` / `.meshb` files and the
//! `.sol` beside them: truncated (ASCII and binary), wrong counts, vertex ids out of range,
//! NaN coordinates, 2-D meshes, unsupported cells, empty meshes, huge claims, files that
//! are not Medit files, bad binary versions and solutions that do not fit the mesh. Every
//! case goes through `tetcast info` and `tetcast render`: exit code 2, exactly one line on
//! stderr starting with `tetcast: error:`, naming the file and the place (line or byte
//! offset) and saying what was expected; "panicked" nowhere; a failed render leaves no
//! output file. The shared machinery is in `tests/common/catalogue.rs`.

use std::path::Path;

use crate::common;
use common::bin::Scratch;
use common::catalogue::*;
use common::readers::*;
use common::{kuhn_grid_at, scene_json, test_tf};
use glam::{DMat3, DVec3};
use tetcast::io::medit::{self, SolInput};
use tetcast::io::{read_mesh, CellKind, Cells, RawField, RawMesh};
use tetcast::mesh::cells::vtk;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::{Location, Mesh};

const M: &str = "m.mesh";
const S: &str = "m.sol";

fn pm(b: &[u8]) -> tetcast::Result<RawMesh> {
    medit::parse_medit(b, Path::new(M))
}

fn pms(mesh: &[u8], sol: &[u8]) -> tetcast::Result<RawMesh> {
    medit::parse_medit_with_sol(
        mesh,
        Path::new(M),
        Some(SolInput {
            bytes: sol,
            path: Path::new(S),
        }),
    )
}

fn pmb(b: &[u8]) -> tetcast::Result<RawMesh> {
    medit::parse_medit(b, Path::new("m.meshb"))
}

/// A hexahedron (x in [0, 1]), two prisms filling x in [1, 2] (in Gmsh's / meshio's
/// orientation), a pyramid on top of the hexahedron and a tetrahedron on the pyramid's
/// front face, with every kind of lower-dimensional or skipped keyword, comments, mixed
/// case and a keyword this reader does not know.
const HAND: &str = "# written by hand
MeshVersionFormatted 2

Dimension 3
Vertices
14
0 0 0 1
1 0 0 1
1 1 0 1
0 1 0 1
0 0 1 2
1 0 1 2
1 1 1 2
0 1 1 2
2 0 0 3
2 1 0 3
2 0 1 3
2 1 1 3
0.5 0.5 1.5 4
0.5 -0.5 1.25 5
# the tet first: cells keep the file's order
tetrahedra
1
5 6 13 14 40
Hexahedra 1
1 2 3 4 5 6 7 8 10
Prisms
2
2 9 10 6 11 12 20
2 10 3 6 12 7 21
Pyramids
1
5 6 7 8 13 30
Triangles
2
1 2 3 7
1 3 4 7
Quadrilaterals
1
2 9 10 3 8
Edges
3
1 2 0
2 3 0
3 4 0
Corners
2
1
9
RequiredVertices
1
1
Ridges
1
1
Normals
2
0 0 1
0 0 -1
NormalAtVertices
2
1 1
2 2
Tangents
1
1 0 0
TangentAtVertices
1
1 1
MyExtension 3
1 2 3
End
";

/// The volume of [`HAND`]: 1 + 1 + 1/6 + 1/16.
const HAND_VOLUME: f64 = 2.0 + 1.0 / 6.0 + 0.0625;

/// The cells of [`HAND`] as the reader gives them (VTK order, 0-based; prisms reversed).
fn hand_cells() -> Vec<(CellKind, Vec<u32>)> {
    vec![
        (CellKind::Tetra, vec![4, 5, 12, 13]),
        (CellKind::Vtk(vtk::HEXAHEDRON), vec![0, 1, 2, 3, 4, 5, 6, 7]),
        (CellKind::Vtk(vtk::WEDGE), vec![1, 9, 8, 5, 11, 10]),
        (CellKind::Vtk(vtk::WEDGE), vec![1, 2, 9, 5, 6, 11]),
        (CellKind::Vtk(vtk::PYRAMID), vec![4, 5, 6, 7, 12]),
    ]
}

fn get_field<'a>(fields: &'a [RawField], name: &str) -> &'a RawField {
    fields
        .iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no field {name}"))
}

#[test]
fn a_hand_written_mix_of_cells_reads_with_its_volume_and_refs() {
    let raw = pm(HAND.as_bytes()).unwrap();
    assert_eq!(raw.points.len(), 14);
    assert_eq!(raw.points[13], [0.5, -0.5, 1.25]);
    let cells: Vec<(CellKind, Vec<u32>)> =
        raw.cells.iter().map(|(k, ids)| (k, ids.to_vec())).collect();
    assert_eq!(cells, hand_cells());
    assert_eq!(
        get_field(&raw.point_fields, "medit:vertex_ref").values,
        [1., 1., 1., 1., 2., 2., 2., 2., 3., 3., 3., 3., 4., 5.]
    );
    let refs = &raw.cell_fields[0];
    assert_eq!((refs.name.as_str(), refs.components), ("medit:ref", 1));
    assert_eq!(refs.values, [40.0, 10.0, 20.0, 21.0, 30.0]);
    // Triangles + Quadrilaterals, Edges; Corners, Ridges, … are not cells.
    assert_eq!(raw.skipped.surfaces, 3);
    assert_eq!(raw.skipped.lines, 3);
    assert_eq!(raw.skipped.points, 0);
    assert!(raw.time_step.is_none());

    let mesh = Mesh::from_raw(raw).unwrap();
    mesh.sanity_check().unwrap();
    let r = mesh.report();
    assert!(
        (r.total_volume - HAND_VOLUME).abs() < 1e-12,
        "volume {}",
        r.total_volume
    );
    // Every cell is in VTK's orientation: no tet needed re-orienting.
    assert_eq!(r.inverted_fixed, 0);
    assert_eq!(r.inconsistent_faces, 0);
    assert_eq!(r.zero_volume, 0);
    // Conforming: 24 boundary triangles (see the construction), one component.
    assert_eq!(mesh.adjacency().boundary.len(), 24);
    assert_eq!(mesh.num_components(), 1);
    assert_eq!(mesh.num_tets(), 1 + 6 + 3 + 3 + 2);
}

/// Each writer's habits: Gmsh's leading spaces and `Dimension` on its own line, MMG's
/// blank lines and version on the next line, meshio's comments, CRLF line ends, upper
/// case, the old spelling `Hexaedra`, a Fortran exponent, trailing text after `End`.
#[test]
fn the_quirks_of_mmg_gmsh_and_meshio_files_are_read() {
    let gmsh = " MeshVersionFormatted 2\n Dimension\n 3\n Vertices\n 4\n   0   0   0    1\n   1   0   0    1\n   0   1   0    1\n   0   0   1    1\n Tetrahedra\n 1\n 1 2 3 4 7\n End\n";
    let mmg = "MeshVersionFormatted\n 2\n\n\nDimension 3\n \n\nVertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\n\n\nTetrahedra\n1\n1 2 3 4 7\n\n\nEnd\n";
    let meshio = "MeshVersionFormatted 1\n# Created by meshio\nDimension 3\n\nVertices\n4\n0.0e+00 0.0e+00 0.0e+00 1\n1.0e+00 0.0e+00 0.0e+00 1\n0.0e+00 1.0e+00 0.0e+00 1\n0.0e+00 0.0e+00 1.0e+00 1\n\nTetrahedra\n1\n1 2 3 4 7\n\nEnd\n";
    let crlf = meshio.replace('\n', "\r\n");
    let upper = "MESHVERSIONFORMATTED 3\r\nDIMENSION 3\r\nVERTICES 4\r\n0 0 0 1 1D0 0 0 1 0 1.0d+00 0 1 0 0 1 1\r\nTETRAHEDRA 1 1 2 3 4 7 # one tet\r\nEND\r\ntrailing text is ignored";
    for (name, text) in [
        ("gmsh", gmsh.to_string()),
        ("mmg", mmg.to_string()),
        ("meshio", meshio.to_string()),
        ("crlf", crlf),
        ("upper", upper.to_string()),
    ] {
        let raw = pm(text.as_bytes()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(raw.points[1], [1.0, 0.0, 0.0], "{name}");
        assert_eq!(raw.points[2], [0.0, 1.0, 0.0], "{name}");
        assert_eq!(raw.cells.tets(), Some(&[[0, 1, 2, 3]][..]), "{name}");
        assert_eq!(raw.cell_fields[0].values, [7.0], "{name}");
    }
    // Comments are lines of text, which may hold keywords.
    let comments = gmsh.replace(
        " Vertices\n",
        " Comments\n 2\nThe End is not near\nVertices follow\n Vertices\n",
    );
    assert_eq!(pm(comments.as_bytes()).unwrap().cells.len(), 1);
    let old = "MeshVersionFormatted 1\nDimension 3\nVertices\n8\n0 0 0 0\n1 0 0 0\n1 1 0 0\n0 1 0 0\n0 0 1 0\n1 0 1 0\n1 1 1 0\n0 1 1 0\nHexaedra\n1\n1 2 3 4 5 6 7 8 1\nEnd\n";
    let raw = pm(old.as_bytes()).unwrap();
    assert_eq!(
        raw.cells.get(0).map(|(k, _)| k),
        Some(CellKind::Vtk(vtk::HEXAHEDRON))
    );
    // The file type comes from the content: a binary file named .mesh is read as binary.
    let b = medit::to_meshb_bytes(&pm(gmsh.as_bytes()).unwrap(), 2);
    assert_eq!(pm(&b).unwrap().points.len(), 4);
}

/// Gmsh's `TetrahedraP2`: mid-edge nodes on 0-1, 1-2, 2-0, 0-3, 1-3, 2-3 (VTK's order).
#[test]
fn p2_tetrahedra_become_ten_node_tets() {
    let text = " MeshVersionFormatted 2\n Dimension\n 3\n Vertices\n 10\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\n0.5 0 0 1\n0.5 0.5 0 1\n0 0.5 0 1\n0 0 0.5 1\n0 0.5 0.5 1\n0.5 0 0.5 1\n TetrahedraP2\n 1\n 1 2 3 4 5 6 7 8 10 9 1\n End\n";
    let raw = pm(text.as_bytes()).unwrap();
    let (kind, ids) = raw.cells.get(0).unwrap();
    assert_eq!(kind, CellKind::Vtk(vtk::QUADRATIC_TETRA));
    for (m, (a, b)) in [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]
        .into_iter()
        .enumerate()
    {
        let p = |i: u32| DVec3::from_array(raw.points[i as usize]);
        let mid = (p(ids[a]) + p(ids[b])) * 0.5;
        assert_eq!(p(ids[4 + m]), mid, "mid-edge node {m}");
    }
    let mesh = Mesh::from_raw(raw).unwrap();
    assert_eq!(mesh.num_tets(), 8);
    assert!((mesh.report().total_volume - 1.0 / 6.0).abs() < 1e-15);
}

// ---------------------------------------------------------------------------------------
// Binary files

/// [`HAND`]'s cells as a raw mesh, grouped by kind (the binary writer groups them), with
/// refs; coordinates are exact in 32 bits.
fn mix() -> RawMesh {
    let raw = pm(HAND.as_bytes()).unwrap();
    let mut cells = Cells::default();
    let mut refs = Vec::new();
    for kind in [
        CellKind::Tetra,
        CellKind::Vtk(vtk::WEDGE),
        CellKind::Vtk(vtk::PYRAMID),
        CellKind::Vtk(vtk::HEXAHEDRON),
    ] {
        for (i, (k, ids)) in raw.cells.iter().enumerate() {
            if k == kind {
                cells.push(k, ids);
                refs.push(raw.cell_fields[0].values[i]);
            }
        }
    }
    RawMesh {
        points: raw.points.clone(),
        cells,
        point_fields: raw.point_fields.clone(),
        cell_fields: vec![field("medit:ref", 1, refs)],
        skipped: Default::default(),
        time_step: None,
        active_scalars: None,
    }
}

#[test]
fn binary_files_of_every_version_round_trip() {
    let m = mix();
    let mut sizes = Vec::new();
    for ver in 1..=4 {
        let b = medit::to_meshb_bytes(&m, ver);
        sizes.push(b.len());
        let back = pmb(&b).unwrap_or_else(|e| panic!("version {ver}: {e}"));
        assert_same(&m, &back);
        assert_eq!(back.skipped.total(), 0);
    }
    // Header 8 bytes; Dimension: code, position, 4 bytes; End: code and position. Version 1:
    // 4-byte reals, ints and positions; 2: 8-byte reals; 3: 8-byte positions; 4: 8-byte ints.
    let ints = 1 + 5 + 1 + 2 * 7 + 1 + 6 + 1 + 9; // counts, ids and refs of the cells
    let bytes = |r: usize, i: usize, p: usize| {
        8 + (4 + p + 4) + (4 + p + i + 14 * (3 * r + i)) + 4 * (4 + p) + ints * i + (4 + p)
    };
    assert_eq!(
        sizes,
        [
            bytes(4, 4, 4),
            bytes(8, 4, 4),
            bytes(8, 4, 8),
            bytes(8, 8, 8)
        ]
    );
    // The mesh renders as the ASCII file does.
    let a = Mesh::from_raw(pm(HAND.as_bytes()).unwrap()).unwrap();
    let b = Mesh::from_raw(pmb(&medit::to_meshb_bytes(&m, 3)).unwrap()).unwrap();
    // (Summed in another order.)
    assert!((a.report().total_volume - b.report().total_volume).abs() < 1e-12);
}

/// A binary Medit writer for the tests: any byte order, any keyword.
struct W {
    out: Vec<u8>,
    big: bool,
    ver: u32,
}

impl W {
    fn new(big: bool, ver: u32) -> W {
        let mut w = W {
            out: Vec::new(),
            big,
            ver,
        };
        w.i32(1);
        w.i32(ver as i32);
        w
    }
    fn i32(&mut self, v: i32) {
        let b = if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        self.out.extend_from_slice(&b);
    }
    fn i64(&mut self, v: i64) {
        let b = if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        self.out.extend_from_slice(&b);
    }
    fn int(&mut self, v: i64) {
        if self.ver >= 4 {
            self.i64(v)
        } else {
            self.i32(v as i32)
        }
    }
    fn pos(&mut self, v: i64) {
        if self.ver >= 3 {
            self.i64(v)
        } else {
            self.i32(v as i32)
        }
    }
    fn real(&mut self, v: f64) {
        if self.ver == 1 {
            let b = if self.big {
                (v as f32).to_be_bytes()
            } else {
                (v as f32).to_le_bytes()
            };
            self.out.extend_from_slice(&b);
        } else {
            let b = if self.big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            };
            self.out.extend_from_slice(&b);
        }
    }
    /// A keyword whose next-keyword position is right after `body`.
    fn kw(&mut self, code: i32, body: impl FnOnce(&mut W)) -> &mut W {
        self.i32(code);
        let at = self.out.len();
        self.pos(0);
        body(self);
        let end = self.out.len() as i64;
        let n = if self.ver >= 3 { 8 } else { 4 };
        let b: Vec<u8> = match (n, self.big) {
            (8, true) => end.to_be_bytes().to_vec(),
            (8, false) => end.to_le_bytes().to_vec(),
            (_, true) => (end as i32).to_be_bytes().to_vec(),
            (_, false) => (end as i32).to_le_bytes().to_vec(),
        };
        self.out[at..at + n].copy_from_slice(&b);
        self
    }
    fn end(&mut self) -> Vec<u8> {
        self.i32(54);
        self.pos(0);
        std::mem::take(&mut self.out)
    }
    fn dim(&mut self) -> &mut W {
        self.kw(3, |w| w.i32(3))
    }
    fn one_tet(&mut self) -> &mut W {
        self.dim();
        self.kw(4, |w| {
            w.int(4);
            for p in [[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]] {
                for x in p {
                    w.real(x);
                }
                w.int(3);
            }
        });
        self.kw(8, |w| {
            w.int(1);
            for v in [1, 2, 3, 4, 9] {
                w.int(v);
            }
        })
    }
}

#[test]
fn big_endian_files_and_skipped_binary_keywords_are_read() {
    for ver in 1..=4 {
        for big in [false, true] {
            let mut w = W::new(big, ver);
            w.one_tet();
            // Keywords to skip: an unknown code, Corners, Triangles (counted), Normals.
            w.kw(999, |w| w.out.extend_from_slice(&[7; 13]));
            w.kw(13, |w| {
                w.int(1);
                w.int(1);
            });
            w.kw(6, |w| {
                w.int(2);
                for v in [1, 2, 3, 0, 1, 3, 4, 0] {
                    w.int(v);
                }
            });
            w.kw(60, |w| {
                w.int(1);
                for x in [0., 0., 1.] {
                    w.real(x);
                }
            });
            let b = w.end();
            let raw = pmb(&b).unwrap_or_else(|e| panic!("version {ver} big {big}: {e}"));
            assert_eq!(raw.points[3], [0.0, 0.0, 1.0]);
            assert_eq!(raw.cells.tets(), Some(&[[0, 1, 2, 3]][..]));
            assert_eq!(raw.point_fields[0].values, [3.0; 4]);
            assert_eq!(raw.cell_fields[0].values, [9.0]);
            assert_eq!(raw.skipped.surfaces, 2);
        }
    }
    // meshio writes End's position as 0 and so does libMeshb; a file that stops right after
    // End's code is also accepted, trailing bytes after End ignored.
    let mut w = W::new(false, 2);
    w.one_tet();
    w.i32(54);
    let mut b = w.out.clone();
    assert!(pmb(&b).is_ok());
    b.extend_from_slice(b"garbage");
    assert!(pmb(&b).is_ok());
}

// ---------------------------------------------------------------------------------------
// Solutions

/// A solution for [`HAND`]: scalar, vector and symmetric tensor at the vertices; values on
/// the tetrahedron, the hexahedron and the prisms (none on the pyramid).
fn hand_sol() -> String {
    let mut s = String::from(
        "MeshVersionFormatted 2\n# a comment\nDimension 3\n\nSolAtVertices\n14\n3 1 2 3\n",
    );
    for i in 0..14 {
        let i = i as f64;
        s += &format!(
            "{} {} {} {} {} {} {} {} {} {}\n",
            i,
            10.0 + i,
            20.0 + i,
            30.0 + i,
            100.0 + i,
            101.0 + i,
            102.0 + i,
            103.0 + i,
            104.0 + i,
            105.0 + i
        );
    }
    s += "SolAtHexahedra\n1\n1 1\n-1\nSolAtPrisms\n2\n1 1\n-2\n-3\nSolAtTetrahedra\n1\n2 1 2\n-4 7 8 9\nEnd\n";
    s
}

fn check_hand_sol(raw: &RawMesh) {
    let names: Vec<(&str, usize)> = raw
        .point_fields
        .iter()
        .map(|f| (f.name.as_str(), f.components))
        .collect();
    assert_eq!(
        names,
        [
            ("medit:vertex_ref", 1),
            ("sol0", 1),
            ("sol1", 3),
            ("sol2", 6)
        ]
    );
    let s0 = get_field(&raw.point_fields, "sol0");
    assert_eq!(s0.values, (0..14).map(f64::from).collect::<Vec<_>>());
    let s1 = get_field(&raw.point_fields, "sol1");
    assert_eq!(&s1.values[3..6], [11.0, 21.0, 31.0]);
    let s2 = get_field(&raw.point_fields, "sol2");
    assert_eq!(&s2.values[6..12], [101., 102., 103., 104., 105., 106.]);
    let cells: Vec<(&str, usize)> = raw
        .cell_fields
        .iter()
        .map(|f| (f.name.as_str(), f.components))
        .collect();
    // The first solution of each cell keyword is one field; the tets' second another.
    assert_eq!(cells, [("medit:ref", 1), ("sol3", 1), ("sol4", 3)]);
    // Cells: tet, hex, prism, prism, pyramid (no values: NaN).
    let c = &get_field(&raw.cell_fields, "sol3").values;
    assert_eq!(&c[..4], [-4.0, -1.0, -2.0, -3.0]);
    assert!(c[4].is_nan());
    let v = &get_field(&raw.cell_fields, "sol4").values;
    assert_eq!(&v[..3], [7.0, 8.0, 9.0]);
    assert!(v[3..].iter().all(|x| x.is_nan()));
}

/// The same solution as a binary file.
fn hand_solb(big: bool, ver: u32) -> Vec<u8> {
    let mut w = W::new(big, ver);
    w.dim();
    w.kw(62, |w| {
        w.int(14);
        w.i32(3);
        for t in [1, 2, 3] {
            w.i32(t);
        }
        for i in 0..14 {
            let i = i as f64;
            for x in [i, 10.0 + i, 20.0 + i, 30.0 + i] {
                w.real(x);
            }
            for k in 0..6 {
                w.real(100.0 + i + k as f64);
            }
        }
    });
    w.kw(68, |w| {
        w.int(1);
        w.i32(1);
        w.i32(1);
        w.real(-1.0);
    });
    w.kw(67, |w| {
        w.int(2);
        w.i32(1);
        w.i32(1);
        w.real(-2.0);
        w.real(-3.0);
    });
    w.kw(66, |w| {
        w.int(1);
        w.i32(2);
        w.i32(1);
        w.i32(2);
        for x in [-4.0, 7.0, 8.0, 9.0] {
            w.real(x);
        }
    });
    // Skipped: values on triangles, the time.
    w.kw(64, |w| {
        w.int(1);
        w.i32(1);
        w.i32(1);
        w.real(5.0);
    });
    w.kw(78, |w| w.real(0.5));
    w.end()
}

#[test]
fn solution_files_give_point_and_cell_fields() {
    check_hand_sol(&pms(HAND.as_bytes(), hand_sol().as_bytes()).unwrap());
    for ver in 1..=4 {
        for big in [false, true] {
            let raw = pms(HAND.as_bytes(), &hand_solb(big, ver))
                .unwrap_or_else(|e| panic!("version {ver} big {big}: {e}"));
            check_hand_sol(&raw);
        }
    }
    // A binary mesh with an ASCII solution: the cell order of the binary file is grouped.
    let b = medit::to_meshb_bytes(&mix(), 2);
    let raw = pms(&b, hand_sol().as_bytes()).unwrap();
    // mix(): tet, prism, prism, pyramid, hexahedron.
    let c = &get_field(&raw.cell_fields, "sol3").values;
    assert_eq!(&c[..3], [-4.0, -2.0, -3.0]);
    assert!(c[3].is_nan());
    assert_eq!(c[4], -1.0);
    // Both render: the NaN cells are only a problem when that field is drawn.
    let mesh = Mesh::from_raw(raw).unwrap();
    assert!(mesh.field("sol0").is_ok());
}

/// MMG's binary solutions: a newline byte after every line, which the next-keyword position
/// does not count, and `End` without a position (as `MMG3D_saveSol` writes them).
#[test]
fn mmg_binary_solutions_with_a_newline_after_each_line_are_read() {
    for (ver, types) in [(2, vec![1]), (1, vec![3]), (3, vec![1, 2])] {
        let comps: usize = types.iter().map(|t| [0, 1, 3, 6][*t as usize]).sum();
        let mut w = W::new(false, ver);
        w.dim();
        w.i32(62);
        let at = w.out.len();
        w.pos(0);
        w.int(14);
        w.i32(types.len() as i32);
        for &t in &types {
            w.i32(t);
        }
        let start = w.out.len();
        for i in 0..14 {
            for k in 0..comps {
                w.real(i as f64 * 0.5 + k as f64);
            }
            w.out.push(b'\n');
        }
        let rs = if ver == 1 { 4 } else { 8 };
        let next = (start + 14 * comps * rs) as i64;
        let b: Vec<u8> = if ver >= 3 {
            next.to_le_bytes().to_vec()
        } else {
            (next as i32).to_le_bytes().to_vec()
        };
        w.out[at..at + b.len()].copy_from_slice(&b);
        w.i32(54);
        let raw = pms(HAND.as_bytes(), &w.out).unwrap_or_else(|e| panic!("version {ver}: {e}"));
        let f = get_field(&raw.point_fields, "sol0");
        assert_eq!(f.components, [0, 1, 3, 6][types[0] as usize]);
        let first: Vec<f64> = (0..14).map(|i| f.values[i * f.components]).collect();
        assert_eq!(first, (0..14).map(|i| i as f64 * 0.5).collect::<Vec<_>>());
        if types.len() == 2 {
            let g = get_field(&raw.point_fields, "sol1");
            assert_eq!(&g.values[3..6], [1.5, 2.5, 3.5]);
        }
    }
}

#[test]
fn the_solution_beside_the_mesh_is_read_and_listed_as_an_input() {
    let scratch = Scratch::new("io-medit");
    let mesh = scratch.path("hand.mesh");
    std::fs::write(&mesh, HAND).unwrap();
    assert_eq!(read_mesh(&mesh).unwrap().point_fields.len(), 1);
    assert_eq!(tetcast::io::input_files(&mesh), vec![mesh.clone()]);
    std::fs::write(scratch.path("hand.solb"), hand_solb(false, 2)).unwrap();
    check_hand_sol(&read_mesh(&mesh).unwrap());
    assert_eq!(
        tetcast::io::input_files(&mesh),
        vec![mesh.clone(), scratch.path("hand.solb")]
    );
    // `.sol` is preferred to `.solb`.
    std::fs::write(scratch.path("hand.sol"), hand_sol()).unwrap();
    assert_eq!(medit::solution_file(&mesh), Some(scratch.path("hand.sol")));
    check_hand_sol(&read_mesh(&mesh).unwrap());
    // A binary mesh beside them.
    let meshb = scratch.path("hand.meshb");
    std::fs::write(&meshb, medit::to_meshb_bytes(&mix(), 4)).unwrap();
    assert_eq!(read_mesh(&meshb).unwrap().point_fields.len(), 4);
    // A solution that does not fit: the error names both files.
    std::fs::write(
        scratch.path("hand.sol"),
        "MeshVersionFormatted 2\nDimension 3\nSolAtVertices\n3\n1 1\n1\n2\n3\nEnd\n",
    )
    .unwrap();
    let m = msg(read_mesh(&mesh));
    assert_contains(
        &m,
        &[
            "hand.sol: line 3",
            "SolAtVertices has 3 lines, but the mesh",
            "hand.mesh has 14 vertices",
        ],
    );
}

#[test]
fn solutions_that_do_not_fit_the_mesh_are_refused() {
    let h = HAND.as_bytes();
    let sol = |body: &str| format!("MeshVersionFormatted 2\nDimension 3\n{body}End\n");
    let cases: Vec<(String, Location, Vec<&str>)> = vec![
        (
            sol("SolAtTetrahedra\n2\n1 1\n1 2\n"),
            Location::Line(3),
            vec![
                "m.sol",
                "SolAtTetrahedra has 2 lines, but the mesh m.mesh has 1 tetrahedra",
            ],
        ),
        (
            sol("SolAtPyramids\n1\n1 7\n1\n"),
            Location::Line(5),
            vec!["solution 1 has type 7; expected 1 (scalar)"],
        ),
        (
            sol("SolAtHexahedra\n1\n1 1\n1\nSolAtPrisms\n2\n1 2\n1 2 3\n4 5 6\n"),
            Location::Line(7),
            vec![
                "SolAtPrisms: solution 1 has 3 components, but solution 1 of SolAtHexahedra has 1",
            ],
        ),
        (
            sol("SolAtVertices\n5\n1 1\n1 2 3 4\n"),
            Location::Line(7),
            vec!["SolAtVertices: line 5: expected a real, found \"End\""],
        ),
        (
            sol("SolAtVertices\n1000000\n2 1 1\n"),
            Location::Line(5),
            vec!["SolAtVertices: 1000000 lines of 2 reals cannot fit in the"],
        ),
        (
            sol("SolAtVertices\n14\n99999 1\n"),
            Location::Line(5),
            vec!["99999 solutions per line"],
        ),
        (
            "MeshVersionFormatted 2\nDimension 2\nEnd\n".into(),
            Location::Line(2),
            vec!["Dimension 2: this is a 2-D mesh"],
        ),
        (
            "MeshVersionFormatted 2\nDimension 3\nSolAtVertices\n0\n1 1\n".into(),
            Location::Line(6),
            vec!["the file ends without End"],
        ),
        (
            sol("SolAtTetrahedra\n1\n1 1\n1\nSolAtTetrahedra\n1\n1 1\n1\n"),
            Location::Line(7),
            vec!["a second SolAtTetrahedra keyword"],
        ),
    ];
    for (text, loc, parts) in cases {
        let (l, m) = parse_err(pms(h, text.as_bytes()));
        assert_contains(&m, &parts);
        assert!(m.starts_with("m.sol"), "{m}");
        assert_eq!(l, loc, "{m}");
    }
}

// ---------------------------------------------------------------------------------------
// Broken files

#[test]
fn broken_ascii_files_give_one_line_with_the_line_number() {
    let base = "MeshVersionFormatted 2\nDimension 3\nVertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\nTetrahedra\n1\n1 2 3 4 0\nEnd\n";
    let ed = |from: &str, to: &str| {
        assert!(base.contains(from), "{from}");
        base.replacen(from, to, 1)
    };
    let cases: Vec<(String, Location, &str)> = vec![
        (String::new(), Location::Line(1), "empty file"),
        ("solid x\n".into(), Location::Line(1), "not a Medit file: expected MeshVersionFormatted first, found \"solid\""),
        (ed("Version", "Versio"), Location::Line(1), "not a Medit file"),
        (ed("Formatted 2", "Formatted 7"), Location::Line(1), "MeshVersionFormatted 7; expected 1, 2, 3 or 4"),
        (ed("Dimension 3", "Dimension 2"), Location::Line(2), "Dimension 2: this is a 2-D mesh; only 3-D meshes"),
        (ed("Dimension 3", "Dimension x"), Location::Line(2), "Dimension: expected the dimension (3), found \"x\""),
        (ed("Dimension 3\n", ""), Location::Line(2), "Vertices before Dimension"),
        (ed("End\n", ""), Location::Line(12), "the file ends without End"),
        (ed("\n4\n0 0 0 0", "\n5\n0 0 0 0"), Location::Line(9), "Vertices: vertex 5: expected x, found \"Tetrahedra\""),
        (ed("\n4\n0 0 0 0", "\n3\n0 0 0 0"), Location::Line(8), "expected a keyword, found \"0\" (is a count too small?)"),
        (ed("\n4\n0 0 0 0", "\n-4\n0 0 0 0"), Location::Line(4), "Vertices: the number of lines is -4"),
        (ed("\n4\n0 0 0 0", "\n1000000000000\n0 0 0 0"), Location::Line(4), "Vertices: 1000000000000 lines of 3 reals and 1 integer cannot fit in the"),
        (ed("0 1 0 0", "0 abc 0 0"), Location::Line(7), "Vertices: vertex 3: expected y, found \"abc\""),
        (ed("0 1 0 0", "0 1 0 0.5"), Location::Line(7), "Vertices: vertex 3: expected its ref (an integer), found \"0.5\""),
        (ed("1 2 3 4 0", "1 2 3 9 0"), Location::Line(11), "Tetrahedra: tetrahedron 1 has vertex id 9, outside 1..=4 (the file's vertices)"),
        (ed("1 2 3 4 0", "1 0 3 4 0"), Location::Line(11), "Tetrahedra: tetrahedron 1 has vertex id 0, outside 1..=4"),
        (ed("1 2 3 4 0", "1 2 3 x 0"), Location::Line(11), "Tetrahedra: tetrahedron 1: expected vertex id 4 of 4, found \"x\""),
        (ed("Tetrahedra\n1", "Tetrahedra\n1000000000"), Location::Line(10), "Tetrahedra: 1000000000 lines of 5 integers cannot fit in the"),
        (ed("Tetrahedra\n1\n1 2 3 4 0", "HexahedraQ2\n0"), Location::Line(9), "HexahedraQ2 are not supported"),
        (ed("Tetrahedra\n1\n1 2 3 4 0", "Polyhedra\n0"), Location::Line(9), "Polyhedra are not supported"),
        (ed("Tetrahedra", "TetrahedraP2Ordering\n0\nTetrahedra"), Location::Line(9), "TetrahedraP2Ordering: custom node orderings"),
        (ed("Tetrahedra", "Vertices\n0\nTetrahedra"), Location::Line(9), "a second Vertices keyword"),
        (ed("Tetrahedra", "Dimension 3\nTetrahedra"), Location::Line(9), "a second Dimension keyword"),
        (ed("Tetrahedra", "Corners\n2\n1 x\nTetrahedra"), Location::Line(11), "Corners: expected a number, found \"x\""),
        (ed("Tetrahedra", "Normals\n99\n1 0 0\nTetrahedra"), Location::Line(10), "Normals: 99 lines of 3 reals cannot fit"),
        // Cells before the vertices: checked at the end, at the cells' keyword.
        ("MeshVersionFormatted 2\nDimension 3\nTetrahedra\n1\n1 2 3 5 0\nVertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\nEnd\n".into(), Location::Line(3), "tetrahedron 1 of the block here has vertex id 5, outside 1..=4"),
        ("MeshVersionFormatted 2\nDimension 3\nEnd\n".into(), Location::None, "no Vertices keyword"),
        // Control characters from the file are escaped.
        (ed("Dimension 3", "Dimension \u{1b}[31m"), Location::Line(2), "found \"\\u{1b}[31m\""),
    ];
    for (text, loc, part) in cases {
        let (l, m) = parse_err(pm(text.as_bytes()));
        assert!(m.starts_with("m.mesh"), "{m}");
        assert_contains(&m, &[part]);
        assert_eq!(l, loc, "{m}");
    }
    // The cells before the vertices are fine when their ids are.
    let ok = "MeshVersionFormatted 2\nDimension 3\nTetrahedra\n1\n1 2 3 4 0\nVertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\nEnd\n";
    assert_eq!(pm(ok.as_bytes()).unwrap().cells.len(), 1);
    // Invalid UTF-8 in a comment is fine, in a token it is quoted.
    let latin1 = [b"# cr\xe9\xe9\n".as_slice(), base.as_bytes()].concat();
    assert!(pm(&latin1).is_ok());
    let bad = base.as_bytes().to_vec();
    let at = base.find("Dimension 3").unwrap() + 11;
    let bad = [&bad[..at], b"\xff", &bad[at..]].concat();
    let (_, m) = parse_err(pm(&bad));
    assert_contains(&m, &["expected the dimension (3), found \"3\u{fffd}\""]);
    // A 2-D mesh and a .meshb that is not binary.
    let m = msg(pmb(base.as_bytes()));
    assert_contains(&m, &["m.meshb: byte 0", "not a binary Medit file"]);
}

#[test]
fn broken_binary_files_give_one_line_with_the_byte_offset() {
    // Version 2: 4-byte ints and positions, 8-byte reals. Layout of `good`: header 0..8,
    // Dimension 8..20, Vertices 20..144 (position at 24, count at 28), Tetrahedra
    // 144..176 (count at 152, ids at 156), End 176..184.
    let good = W::new(false, 2).one_tet().end();
    assert_eq!(good.len(), 184);
    assert!(pmb(&good).is_ok());
    let at = |i: usize, v: i32| {
        let mut b = good.clone();
        b[i..i + 4].copy_from_slice(&v.to_le_bytes());
        b
    };
    let cases: Vec<(Vec<u8>, Location, &str)> = vec![
        (
            good[..2].to_vec(),
            Location::Byte(0),
            "not a binary Medit file",
        ),
        (
            good[..6].to_vec(),
            Location::Byte(4),
            "the file ends before the version",
        ),
        (
            at(4, 9),
            Location::Byte(4),
            "binary version 9; expected 1, 2, 3 or 4",
        ),
        (
            at(16, 2),
            Location::Byte(16),
            "Dimension 2: this is a 2-D mesh",
        ),
        (
            at(12, 5000),
            Location::Byte(12),
            "Dimension: the next keyword's position 5000 is outside 16..=184",
        ),
        (
            at(12, -1),
            Location::Byte(12),
            "the next keyword's position -1 is outside",
        ),
        (
            at(28, 1_000_000),
            Location::Byte(28),
            "Vertices: 1000000 lines of 3 reals and 1 integer cannot fit in the 112 bytes left",
        ),
        (
            at(28, -2),
            Location::Byte(28),
            "Vertices: the number of lines is -2",
        ),
        (
            at(152, 3),
            Location::Byte(152),
            "Tetrahedra: 3 lines of 5 integers cannot fit in the 20 bytes left",
        ),
        (
            at(156, 7),
            Location::Byte(156),
            "Tetrahedra: tetrahedron 1 has vertex id 7, outside 1..=4",
        ),
        (
            at(156, -7),
            Location::Byte(156),
            "tetrahedron 1 has vertex id -7",
        ),
        (
            at(144, 33),
            Location::Byte(144),
            "HexahedraQ2 are not supported",
        ),
        // The Vertices' data runs past the position of the next keyword.
        (
            at(24, 100),
            Location::Byte(28),
            "Vertices: 4 lines of 3 reals and 1 integer cannot fit in the 68 bytes left",
        ),
        (
            good[..176].to_vec(),
            Location::Byte(176),
            "the file ends without End",
        ),
        (
            good[..178].to_vec(),
            Location::Byte(176),
            "2 stray bytes where a keyword code (4 bytes) was expected",
        ),
        (good[..146].to_vec(), Location::Byte(144), "2 stray bytes"),
        (
            good[..150].to_vec(),
            Location::Byte(148),
            "Tetrahedra: the file ends before the position of the next keyword (4 bytes)",
        ),
    ];
    for (b, loc, part) in cases {
        let (l, m) = parse_err(pmb(&b));
        assert!(m.starts_with("m.meshb"), "{m}");
        assert_contains(&m, &[part]);
        assert_eq!(l, loc, "{m}");
    }
    // A keyword without a next position can be skipped only when its layout is known.
    let mut w = W::new(false, 2);
    w.one_tet();
    w.i32(999);
    w.pos(0);
    let m = msg(pmb(&w.end()));
    assert_contains(
        &m,
        &[
            "byte 176",
            "keyword code 999 gives no position of the next keyword (0)",
        ],
    );
    let mut w = W::new(false, 2);
    w.one_tet();
    w.i32(13); // Corners
    w.pos(0);
    w.int(1);
    w.int(2);
    let raw = pmb(&w.end()).unwrap();
    assert_eq!(raw.cells.len(), 1);
}

// ---------------------------------------------------------------------------------------
// Truncations and mutations

#[test]
fn truncated_files_never_panic_and_fail_until_end() {
    let hand = HAND.as_bytes();
    let end = HAND.rfind("End").unwrap() + 3;
    let errs = truncations(hand, end, pm);
    assert!(errs >= end, "{errs} cuts failed");
    for ver in 1..=4 {
        let b = medit::to_meshb_bytes(&mix(), ver);
        let psz = if ver >= 3 { 8 } else { 4 };
        truncations(&b, b.len() - psz, pmb);
        let sol = hand_solb(ver % 2 == 0, ver);
        truncations(&sol, sol.len() - psz, |s| pms(hand, s));
    }
    let sol = hand_sol();
    let end = sol.rfind("End").unwrap() + 3;
    truncations(sol.as_bytes(), end, |s| pms(hand, s));
}

mod mutations {
    use super::*;
    use proptest::prelude::*;

    fn files() -> Vec<Vec<u8>> {
        vec![
            HAND.as_bytes().to_vec(),
            medit::to_meshb_bytes(&mix(), 1),
            medit::to_meshb_bytes(&mix(), 3),
            medit::to_meshb_bytes(&mix(), 4),
            hand_solb(true, 2),
        ]
    }

    proptest! {
        #![proptest_config(mutation_config())]

        #[test]
        fn medit_parser_never_panics(which in 0usize..5, e in edits()) {
            let files = files();
            let m = mutate(&files[which], &e);
            if which == 4 {
                let _ = pms(HAND.as_bytes(), &m);
            } else {
                let _ = pm(&m);
            }
        }

        #[test]
        fn ascii_solutions_never_panic(e in edits()) {
            let _ = pms(HAND.as_bytes(), &mutate(hand_sol().as_bytes(), &e));
        }
    }
}

// ---------------------------------------------------------------------------------------
// Rendering

/// An affine map of the unit box: faces stay planar, so any split is the same volume.
fn affine(p: DVec3) -> DVec3 {
    let m = DMat3::from_cols(
        DVec3::new(1.1, 0.15, -0.05),
        DVec3::new(-0.1, 0.9, 0.2),
        DVec3::new(0.05, -0.2, 1.0),
    );
    m * p + DVec3::new(-0.5, -0.4, -0.45)
}

const N: usize = 3;

/// The 1-based Medit id of grid point (i, j, k), scrambled so that the smallest id of a
/// cell is anywhere.
fn gid(i: usize, j: usize, k: usize) -> usize {
    let lin = i + (N + 1) * (j + (N + 1) * k);
    (lin * 37 + 11) % ((N + 1) * (N + 1) * (N + 1)) + 1
}

fn lin(p: DVec3) -> f64 {
    1.2 + 1.5 * p.x - 1.0 * p.y + 0.8 * p.z
}

/// The N³ grid of the affine box as a Medit file: hexahedra, and cubes of six pyramids
/// around a centre vertex in a checkerboard; the linear field `lin` in a solution.
fn grid_files() -> (String, String) {
    let np = (N + 1).pow(3);
    let mut pts = vec![DVec3::ZERO; np];
    for k in 0..=N {
        for j in 0..=N {
            for i in 0..=N {
                let x = DVec3::new(i as f64, j as f64, k as f64) / N as f64;
                pts[gid(i, j, k) - 1] = affine(x);
            }
        }
    }
    let mut hexes = Vec::new();
    let mut pyramids = Vec::new();
    for k in 0..N {
        for j in 0..N {
            for i in 0..N {
                let c = |d: usize| gid(i + (d & 1), j + ((d >> 1) & 1), k + ((d >> 2) & 1));
                // Bottom 0-1-3-2 counter-clockwise, top above (VTK order).
                let h = [c(0), c(1), c(3), c(2), c(4), c(5), c(7), c(6)];
                if (i + j + k) % 2 == 0 {
                    hexes.push(h);
                } else {
                    let centre = h.iter().map(|&v| pts[v - 1]).sum::<DVec3>() / 8.0;
                    pts.push(centre);
                    let apex = pts.len();
                    // Each face turning counter-clockwise seen from the centre (VTK's
                    // positive pyramid).
                    for f in [
                        [0, 1, 2, 3],
                        [4, 7, 6, 5],
                        [0, 4, 5, 1],
                        [1, 5, 6, 2],
                        [2, 6, 7, 3],
                        [3, 7, 4, 0],
                    ] {
                        pyramids.push([h[f[0]], h[f[1]], h[f[2]], h[f[3]], apex]);
                    }
                }
            }
        }
    }
    let mut mesh = format!(
        "MeshVersionFormatted 2\nDimension 3\nVertices\n{}\n",
        pts.len()
    );
    for p in &pts {
        mesh += &format!("{:?} {:?} {:?} 0\n", p.x, p.y, p.z);
    }
    mesh += &format!("Hexahedra\n{}\n", hexes.len());
    for h in &hexes {
        for v in h {
            mesh += &format!("{v} ");
        }
        mesh += "1\n";
    }
    mesh += &format!("Pyramids\n{}\n", pyramids.len());
    for p in &pyramids {
        for v in p {
            mesh += &format!("{v} ");
        }
        mesh += "2\n";
    }
    mesh += "End\n";
    let mut sol = format!(
        "MeshVersionFormatted 2\nDimension 3\nSolAtVertices\n{}\n1 1\n",
        pts.len()
    );
    for p in &pts {
        sol += &format!("{:?}\n", lin(*p));
    }
    sol += "End\n";
    (mesh, sol)
}

#[test]
fn hexahedra_and_pyramids_read_from_a_mesh_file_render_like_their_volume() {
    let (mesh_text, sol_text) = grid_files();
    let raw = pms(mesh_text.as_bytes(), sol_text.as_bytes()).unwrap();
    let kinds = raw.cells.kind_counts();
    assert_eq!(kinds[0].count, 14);
    assert_eq!(kinds[1].count, 13 * 6);
    let mesh = Mesh::from_raw(raw).unwrap();
    mesh.sanity_check().unwrap();
    let r = mesh.report();
    assert_eq!(r.inverted_fixed, 0);
    assert_eq!(r.inconsistent_faces, 0);
    assert_eq!(mesh.adjacency().boundary.len(), 2 * 6 * N * N);
    assert_eq!(mesh.num_components(), 1);
    // The affine map's determinant is the volume.
    let det = DMat3::from_cols(
        DVec3::new(1.1, 0.15, -0.05),
        DVec3::new(-0.1, 0.9, 0.2),
        DVec3::new(0.05, -0.2, 1.0),
    )
    .determinant();
    assert!((r.total_volume - det).abs() < 1e-12, "{}", r.total_volume);

    let (kp, kt) = kuhn_grid_at(
        (N, N, N),
        |i, j, k| affine(DVec3::new(i as f64, j as f64, k as f64) / N as f64).to_array(),
        |_, _, _| true,
    );
    let ks: Vec<f64> = kp.iter().map(|p| lin(DVec3::from_array(*p))).collect();
    let tf = test_tf();
    for cam in [
        r#"{"projection":"perspective","eye":[2.1,-1.7,1.4],"target":[0.05,0.02,0.0],"up":[0,0,1],"fov_y_deg":38}"#,
        r#"{"projection":"orthographic","eye":[0.0,-2.5,0.3],"target":[0.0,0.0,0.0],"up":[0,0,1],"height":2.2}"#,
        r#"{"projection":"perspective","eye":[0.05,0.0,0.02],"target":[1,0.3,0.2],"up":[0,0,1],"fov_y_deg":80}"#,
    ] {
        let scene = Scene::from_json_str(&scene_json(14, 11, cam, "sol0", &tf, "")).unwrap();
        let out = render(&mesh, &scene, &RenderOptions::default()).unwrap();
        assert_eq!(out.stats.lost_rays, 0);
        let worst = common::max_oracle_diff(&out.image, &scene, &kp, &kt, &ks, &tf);
        assert!(worst < 1e-3, "{cam}: max difference {worst}");
    }
}

// --------------------------------------------- the error catalogue through the real binary

/// One tetrahedron; line numbers in the cases refer to this text.
const TET_MESH: &str = "MeshVersionFormatted 2
Dimension 3
Vertices
4
0 0 0 0
1 0 0 0
0 1 0 0
0 0 1 0
Tetrahedra
1
1 2 3 4 1
End
";

#[test]
fn medit_errors() {
    let b = TET_MESH;
    let raw = tetcast::io::medit::parse_medit(b.as_bytes(), "t.mesh".as_ref()).unwrap();
    // Version 2: Dimension 8..20, Vertices 20..144 (position at 24), Tetrahedra 144..176.
    let binary = tetcast::io::medit::to_meshb_bytes(&raw, 2);
    assert_eq!(binary.len(), 184);
    let mut bad_version = binary.clone();
    bad_version[4] = 7;
    let bad_sol = "MeshVersionFormatted 2\nDimension 3\nSolAtVertices\n3\n1 1\n0\n1\n2\nEnd\n";
    let cases = vec![
        case(
            "truncated",
            "truncated.mesh",
            first_lines(b, 8),
            &["line 9", "the file ends without End"],
        ),
        case(
            "truncated-binary",
            "truncated.meshb",
            binary[..100].to_vec(),
            &[
                "byte 24",
                "Vertices: the next keyword's position 144 is outside 28..=100",
            ],
        ),
        case(
            "wrong-count",
            "count.mesh",
            edit(b, "Vertices\n4\n", "Vertices\n5\n"),
            &[
                "line 9",
                "Vertices: vertex 5: expected x, found \"Tetrahedra\"",
            ],
        ),
        case(
            "count-too-small",
            "small.mesh",
            edit(b, "Vertices\n4\n", "Vertices\n3\n"),
            &["line 8", "expected a keyword, found \"0\""],
        ),
        case(
            "index-out-of-range",
            "range.mesh",
            edit(b, "1 2 3 4 1", "1 2 3 9 1"),
            &["line 11", "tetrahedron 1 has vertex id 9, outside 1..=4"],
        ),
        case(
            "negative-index",
            "negative.mesh",
            edit(b, "1 2 3 4 1", "1 -2 3 4 1"),
            &["line 11", "tetrahedron 1 has vertex id -2"],
        ),
        case(
            "nan-coordinate",
            "nan.mesh",
            edit(b, "\n0 1 0 0\n", "\n0 nan 0 0\n"),
            &["first point 2", "NaN"],
        ),
        case(
            "two-dimensional",
            "flat.mesh",
            edit(b, "Dimension 3", "Dimension 2"),
            &["line 2", "Dimension 2: this is a 2-D mesh"],
        ),
        case(
            "high-order-hexahedra",
            "q2.mesh",
            edit(b, "Tetrahedra\n1\n1 2 3 4 1", "HexahedraQ2\n0"),
            &["line 9", "HexahedraQ2 are not supported"],
        ),
        case(
            "empty-mesh",
            "empty.mesh",
            edit(b, "Tetrahedra\n1\n1 2 3 4 1", "Tetrahedra\n0"),
            &["no tetrahedra"],
        ),
        case(
            "huge-claim",
            "huge.mesh",
            edit(b, "Vertices\n4\n", "Vertices\n1000000000000\n"),
            &[
                "line 4",
                "1000000000000 lines of 3 reals and 1 integer cannot fit",
            ],
        ),
        case(
            "huge-claim-binary",
            "huge.meshb",
            {
                let mut x = binary.clone();
                x[28..32].copy_from_slice(&2_000_000_000i32.to_le_bytes());
                x
            },
            &[
                "byte 28",
                "2000000000 lines of 3 reals and 1 integer cannot fit",
            ],
        ),
        case(
            "not-medit",
            "other.mesh",
            b"solid cube\nfacet normal 0 0 1\n".to_vec(),
            &["line 1", "not a Medit file: expected MeshVersionFormatted"],
        ),
        case(
            "not-binary",
            "text.meshb",
            b.as_bytes().to_vec(),
            &["byte 0", "not a binary Medit file"],
        ),
        case(
            "bad-binary-version",
            "version.meshb",
            bad_version,
            &["byte 4", "binary version 7; expected 1, 2, 3 or 4"],
        ),
        MeshCase {
            name: "solution-count",
            files: vec![
                ("t.mesh", b.as_bytes().to_vec()),
                ("t.sol", bad_sol.as_bytes().to_vec()),
            ],
            arg: "t.mesh",
            expect: vec![
                "t.sol: line 3",
                "SolAtVertices has 3 lines, but the mesh",
                "t.mesh has 4 vertices",
            ],
            info_ok: false,
        },
    ];
    assert_no_failures(run_mesh_cases("medit", cases));
}
