//! Writes the seed corpus: small valid inputs for every fuzz target, made with tetcast's own
//! writers (every `.vtu` encoding, legacy `.vtk` ASCII and binary, TetGen) and by hand (Gmsh
//! 2.2 / 4.1, scenes, `mesh_build` byte strings).
//!
//! ```sh
//! cargo run --manifest-path fuzz/Cargo.toml --example seeds -- fuzz/seeds
//! ```
//!
//! writes `fuzz/seeds/<target>/seed-*`. The committed corpus (`fuzz/corpus/<target>/`) was
//! grown from these by fuzzing and minimised with `cargo fuzz cmin`; see `fuzz/README.md`.

use std::path::{Path, PathBuf};

use tetcast::io::vtu::{to_vtu_bytes_with, VtuEncoding, VtuWriteOptions};
use tetcast::io::{RawField, RawMesh};

fn field(name: &str, components: usize, values: Vec<f64>) -> RawField {
    RawField {
        name: name.into(),
        components,
        values,
    }
}

/// A unit cube split into 5 tets, with scalar, vector and cell fields.
fn cube() -> RawMesh {
    let points = (0..8u32)
        .map(|i| [0, 1, 2].map(|k| f64::from((i >> k) & 1)))
        .collect();
    RawMesh {
        points,
        cells: tetcast::io::Cells::from_tets(vec![
            [0, 1, 2, 4],
            [1, 3, 2, 7],
            [1, 4, 5, 7],
            [2, 4, 6, 7],
            [1, 2, 4, 7],
        ]),
        point_fields: vec![
            field("f", 1, (0..8).map(|i| f64::from(i) / 7.0).collect()),
            field("v", 3, (0..24).map(|i| f64::from(i) * 0.25 - 2.0).collect()),
        ],
        cell_fields: vec![field("region", 1, vec![1.0, 2.0, 3.0, 4.0, 5.0])],
        ..Default::default()
    }
}

/// One tetrahedron with one point field.
fn one_tet() -> RawMesh {
    RawMesh {
        points: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        cells: tetcast::io::Cells::from_tets(vec![[0, 1, 2, 3]]),
        point_fields: vec![field("f", 1, vec![0.0, 1.0, 0.5, -0.25])],
        cell_fields: vec![],
        ..Default::default()
    }
}

struct Out {
    root: PathBuf,
    count: usize,
}

impl Out {
    fn put(&mut self, target: &str, name: &str, bytes: &[u8]) {
        let dir = self.root.join(target);
        std::fs::create_dir_all(&dir).expect("create the seed directory");
        std::fs::write(dir.join(format!("seed-{name}")), bytes).expect("write a seed");
        self.count += 1;
    }
}

fn vtu_seeds(o: &mut Out) {
    let encodings = [
        ("ascii", VtuEncoding::Ascii),
        ("binary", VtuEncoding::Binary { zlib: false }),
        ("binary-zlib", VtuEncoding::Binary { zlib: true }),
        ("appended-raw", VtuEncoding::AppendedRaw { zlib: false }),
        ("appended-raw-zlib", VtuEncoding::AppendedRaw { zlib: true }),
        ("appended-b64", VtuEncoding::AppendedBase64 { zlib: false }),
        (
            "appended-b64-zlib",
            VtuEncoding::AppendedBase64 { zlib: true },
        ),
    ];
    for (name, enc) in encodings {
        let mut opts = VtuWriteOptions::new(enc);
        o.put(
            "vtu",
            &format!("cube-{name}.vtu"),
            &to_vtu_bytes_with(&cube(), &opts),
        );
        // Big-endian, 32-bit headers, small zlib blocks (several blocks per array).
        opts.big_endian = true;
        opts.header_uint64 = false;
        opts.zlib_block_size = 40;
        o.put(
            "vtu",
            &format!("tet-{name}-be32.vtu"),
            &to_vtu_bytes_with(&one_tet(), &opts),
        );
    }
    let two_pieces = r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="0.1">
 <UnstructuredGrid>
  <Piece NumberOfPoints="4" NumberOfCells="1">
   <PointData><DataArray type="Float32" Name="f">0 1 2 3</DataArray></PointData>
   <Points><DataArray type="Float32" NumberOfComponents="3">0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>
   <Cells>
    <DataArray type="Int32" Name="connectivity">0 1 2 3</DataArray>
    <DataArray type="Int32" Name="offsets">4</DataArray>
    <DataArray type="UInt8" Name="types">10</DataArray>
   </Cells>
  </Piece>
  <Piece NumberOfPoints="4" NumberOfCells="1">
   <PointData><DataArray type="Float32" Name="f">4 5 6 7</DataArray></PointData>
   <Points><DataArray type="Float64" NumberOfComponents="3">2 0 0 3 0 0 2 1 0 2 0 1</DataArray></Points>
   <Cells>
    <DataArray type="Int64" Name="connectivity">0 1 2 3</DataArray>
    <DataArray type="Int64" Name="offsets">0 4</DataArray>
    <DataArray type="Int8" Name="types">10</DataArray>
   </Cells>
  </Piece>
 </UnstructuredGrid>
</VTKFile>
"#;
    o.put("vtu", "two-pieces.vtu", two_pieces.as_bytes());
}

fn vtk_seeds(o: &mut Out) {
    o.put(
        "vtk",
        "cube-ascii.vtk",
        &tetcast::io::vtk_legacy::to_vtk_bytes(&cube(), false),
    );
    o.put(
        "vtk",
        "cube-binary.vtk",
        &tetcast::io::vtk_legacy::to_vtk_bytes(&cube(), true),
    );
    o.put(
        "vtk",
        "tet-binary.vtk",
        &tetcast::io::vtk_legacy::to_vtk_bytes(&one_tet(), true),
    );
    let v51 = "# vtk DataFile Version 5.1
tet in the 5.1 layout
ASCII
DATASET UNSTRUCTURED_GRID
POINTS 4 float
0 0 0 1 0 0 0 1 0 0 0 1
CELLS 2 4
OFFSETS vtktypeint64
0 4
CONNECTIVITY vtktypeint64
0 1 2 3
CELL_TYPES 1
10
POINT_DATA 4
SCALARS f float 1
LOOKUP_TABLE default
0 1 2 3
COLOR_SCALARS rgb 3
0 0 0 1 0 0 0 1 0 0 0 1
CELL_DATA 1
FIELD FieldData 2
pressure 1 1 double
0.5
tensor%20six 6 1 float
1 2 3 4 5 6
TENSORS6 sym double
1 2 3 4 5 6
";
    o.put("vtk", "tet-v51.vtk", v51.as_bytes());
}

fn tetgen_seeds(o: &mut Out) {
    for (name, mesh) in [("cube", cube()), ("tet", one_tet())] {
        let (node, ele) = tetcast::io::tetgen::to_tetgen_bytes(&mesh);
        let mut b = node;
        b.push(0);
        b.extend(ele);
        o.put("tetgen", name, &b);
    }
    let one_based =
        "# x y z temp\n4 3 1 1\n1 0 0 0 10 1\n2 1 0 0 20 1\n3 0 1 0 30 0\n4 0 0 1 40 1\n\
                     @@ele\n1 4 1 # region\n1 1 2 3 4 7\n";
    o.put("tetgen", "one-based-marker", one_based.as_bytes());
}

fn msh_seeds(o: &mut Out) {
    let v22 = "$MeshFormat
2.2 0 8
$EndMeshFormat
$PhysicalNames
1
3 1 \"volume\"
$EndPhysicalNames
$Nodes
5
1 0 0 0
2 1 0 0
3 0 1 0
4 0 0 1
9 1 1 1
$EndNodes
$Elements
4
1 15 2 0 1 1
2 2 2 0 2 1 2 3
3 4 2 1 1 1 2 3 4
4 4 2 1 1 2 3 4 9
$EndElements
$NodeData
1
\"u\"
1
0.0
3
0
1
5
1 0.1
2 0.2
3 0.3
4 0.4
9 0.9
$EndNodeData
$ElementData
1
\"rho\"
1
0.0
3
0
1
2
3 1.5
4 2.5
$EndElementData
";
    o.put("msh", "v22-ascii.msh", v22.as_bytes());
    let v41 = "$MeshFormat
4.1 0 8
$EndMeshFormat
$Entities
0 0 0 1
1 0 0 0 1 1 1 0 0
$EndEntities
$Nodes
1 5 1 5
3 1 0 5
1
2
3
4
5
0 0 0
1 0 0
0 1 0
0 0 1
1 1 1
$EndNodes
$Elements
1 2 1 2
3 1 4 2
1 1 2 3 4
2 2 3 4 5
$EndElements
$NodeData
1
\"u\"
1
0.0
3
0
1
5
1 1
2 2
3 3
4 4
5 5
$EndNodeData
";
    o.put("msh", "v41-ascii.msh", v41.as_bytes());

    // The same mesh in binary MSH 2.2 (little-endian) and 4.1 (8-byte size_t).
    let pts = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let i32b = |b: &mut Vec<u8>, v: &[i32]| v.iter().for_each(|x| b.extend(x.to_le_bytes()));
    let f64b = |b: &mut Vec<u8>, v: &[f64]| v.iter().for_each(|x| b.extend(x.to_le_bytes()));
    let mut b = b"$MeshFormat\n2.2 1 8\n".to_vec();
    i32b(&mut b, &[1]);
    b.extend(b"\n$EndMeshFormat\n$Nodes\n4\n");
    for (i, p) in pts.iter().enumerate() {
        i32b(&mut b, &[i as i32 + 1]);
        f64b(&mut b, p);
    }
    b.extend(b"\n$EndNodes\n$Elements\n1\n");
    // type 4, 1 element, 2 tags; tag 1, tags 0 0, nodes 1..4
    i32b(&mut b, &[4, 1, 2, 1, 0, 0, 1, 2, 3, 4]);
    b.extend(b"\n$EndElements\n");
    o.put("msh", "v22-binary.msh", &b);

    let u64b = |b: &mut Vec<u8>, v: &[u64]| v.iter().for_each(|x| b.extend(x.to_le_bytes()));
    let mut b = b"$MeshFormat\n4.1 1 8\n".to_vec();
    i32b(&mut b, &[1]);
    b.extend(b"\n$EndMeshFormat\n$Nodes\n");
    u64b(&mut b, &[1, 4, 1, 4]);
    i32b(&mut b, &[3, 1, 0]);
    u64b(&mut b, &[4, 1, 2, 3, 4]);
    pts.iter().for_each(|p| f64b(&mut b, p));
    b.extend(b"\n$EndNodes\n$Elements\n");
    u64b(&mut b, &[1, 1, 1, 1]);
    i32b(&mut b, &[3, 1, 4]);
    u64b(&mut b, &[1, 1, 1, 2, 3, 4]);
    b.extend(b"\n$EndElements\n");
    o.put("msh", "v41-binary.msh", &b);
}

fn scene_seeds(o: &mut Out, repo: &Path) {
    if let Ok(dir) = std::fs::read_dir(repo.join("meshes")) {
        let mut names: Vec<PathBuf> = dir.filter_map(|e| e.ok().map(|e| e.path())).collect();
        names.sort();
        for p in names {
            let n = p
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or("")
                .to_string();
            if n.ends_with(".scene.json") {
                if let Ok(b) = std::fs::read(&p) {
                    o.put("scene", &n, &b);
                }
            }
        }
    }
    let head = r#""image": {"width": 8, "height": 6}, "field": "f""#;
    let persp = r#""camera": {"projection": "perspective", "eye": [2, 1, 1], "target": [0, 0, 0], "up": [0, 0, 1], "fov_y_deg": 35}"#;
    let ortho = r#""camera": {"projection": "orthographic", "eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "height": 2.5}"#;
    let tf = r#""transfer_function": {"points": [[0, 0.1, 0.2, 0.9, 0], [1, 1, 0.2, 0.1, 0.9]], "unit_distance": 0.1}"#;
    let scenes = [
        ("dvr", format!("{{{head}, {persp}, {tf}}}")),
        ("ortho-mip", format!("{{{head}, {ortho}, {tf}, \"mode\": \"mip\", \"component\": 1}}")),
        ("average", format!("{{{head}, {persp}, {tf}, \"mode\": \"average\", \"background\": [1, 1, 1]}}")),
        ("xray", format!("{{{head}, {ortho}, {tf}, \"mode\": \"xray\", \"component\": \"magnitude\"}}")),
        ("iso", format!("{{{head}, {persp}, {tf}, \"mode\": \"iso\", \"isovalue\": 0.5}}")),
        (
            "dvr-isosurfaces-shaded",
            format!(
                "{{{head}, {persp}, {tf}, \"isosurfaces\": [{{\"value\": 0.2, \"color\": [1, 0, 0], \"opacity\": 0.5}}, {{\"value\": 0.7}}], \
                 \"shading\": {{\"ambient\": 0.1, \"diffuse\": 0.7, \"specular\": 0.2, \"shininess\": 16, \"gradient\": \"smooth\", \
                 \"gradient_modulation\": true, \"lights\": [{{\"direction\": [1, 1, -1], \"intensity\": 0.8}}, {{}}]}}}}"
            ),
        ),
        (
            "riemann-back-to-front",
            format!(
                "{{{head}, {persp}, \"transfer_function\": {{\"color\": [[0, 1, 0, 0], [1, 0, 0, 1]], \"opacity\": [[0, 0], [1, 1]], \
                 \"opacity_model\": \"attenuation\"}}, \"integrator\": \"riemann\", \"step\": 0.01, \"order\": \"back_to_front\", \
                 \"early_termination\": 1.0, \"depth_threshold\": 0.25, \"interpolation\": \"nearest\"}}"
            ),
        ),
    ];
    for (name, s) in scenes {
        o.put("scene", &format!("{name}.json"), s.as_bytes());
    }
}

fn mesh_build_seeds(o: &mut Out) {
    // (points, tets, flags, then point / tet / value / ray bytes); see harness::arrays.
    let seeds: [(&str, Vec<u8>); 5] = [
        // Free mode, one tet on the coarse grid, default rays.
        (
            "free-one-tet",
            vec![
                0, 0, 8, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 16, 32, 48, 64,
            ],
        ),
        // Glue mode: 8 points, 8 tets, reflected apexes, snapped to the grid.
        (
            "glue-reflect",
            vec![
                4,
                7,
                64 | 3,
                0,
                0,
                0,
                8,
                0,
                0,
                0,
                8,
                0,
                0,
                0,
                8,
                0,
                64,
                1,
                64 | 4,
                2,
                64,
                3,
                64,
                0,
                64 | 8,
                4,
                1,
                5,
                0,
                6,
                64,
                1,
                2,
                3,
                4,
                5,
                6,
                7,
                8,
                9,
                10,
                11,
                12,
            ],
        ),
        // Glue mode on the coarse grid with existing apexes.
        (
            "glue-coarse",
            vec![
                6,
                9,
                64 | 8 | 3,
                0,
                0,
                0,
                2,
                0,
                0,
                0,
                2,
                0,
                0,
                0,
                2,
                0,
                2,
                1,
                3,
                2,
                2,
                2,
                0,
                3,
                1,
                4,
                1,
                5,
                3,
                0,
                7,
                0,
                1,
                2,
                3,
                4,
                5,
                6,
                7,
                8,
                9,
                0,
                3,
                1,
                2,
                3,
                1,
                0,
                5,
            ],
        ),
        // Cell field, f32 coordinates, explicit rays of every kind.
        (
            "cell-f32-rays",
            vec![
                0,
                0,
                32 | 16 | 3,
                0,
                0,
                0,
                8,
                0,
                0,
                0,
                8,
                0,
                0,
                0,
                8,
                0,
                1,
                2,
                3,
                40,
                0,
                0,
                1,
                1,
                6,
                0,
                3,
                2,
                0,
                0,
                0,
                3,
                200,
                10,
                20,
                5,
                3,
                1,
            ],
        ),
        // Invalid data allowed: repeated / out-of-range ids, NaN value.
        (
            "invalid",
            vec![
                0, 1, 128, 0, 0, 0, 4, 0, 0, 0, 4, 0, 0, 0, 4, 0, 1, 2, 3, 0, 1, 2, 4, 0x80, 1, 2,
                3,
            ],
        ),
    ];
    for (name, b) in seeds {
        o.put("mesh_build", name, &b);
    }
}

fn main() {
    let root = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "fuzz/seeds".into());
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut o = Out {
        root: PathBuf::from(root),
        count: 0,
    };
    vtu_seeds(&mut o);
    vtk_seeds(&mut o);
    tetgen_seeds(&mut o);
    msh_seeds(&mut o);
    scene_seeds(&mut o, &repo);
    mesh_build_seeds(&mut o);
    println!("wrote {} seeds under {}", o.count, o.root.display());
}
