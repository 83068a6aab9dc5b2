//! Files written by VTK 9.7 itself (`tests/data/legacy/`, `tests/data/pvtu/`; see the
//! README there), and `.pvtu` / `.pvd` collections made here: legacy files with `METADATA`
//! blocks and string arrays, multi-array `STRUCTURED_POINTS`, a `.pvtu` of 3 pieces with a
//! ghost layer written by `vtkXMLPUnstructuredGridWriter` (read as the whole mesh: ghosts
//! dropped, shared points welded), hand-made pieces with ghosts that must render like the
//! unsplit mesh, the errors of collections, and `.pvd` steps (field swaps when the
//! topology repeats).

use crate::common;

use std::path::{Path, PathBuf};

use common::bin::Scratch;
use common::readers::{assert_contains, field, grid, msg};
use tetcast::io::collection::{read_pvd, read_pvtu};
use tetcast::io::series::{Series, StepBuild, StepMeshes};
use tetcast::io::vtu::{to_vtu_bytes, VtuEncoding};
use tetcast::io::{read_mesh, read_mesh_with, RawField, RawMesh, ReadOptions};
use tetcast::Mesh;

fn data(dir: &str, name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(dir)
        .join(name)
}

fn get<'a>(fields: &'a [RawField], name: &str) -> &'a RawField {
    fields
        .iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no field {name}"))
}

#[test]
fn legacy_files_with_metadata_and_string_arrays() {
    let a = read_mesh(&data("legacy", "ug_ascii.vtk")).unwrap();
    let b = read_mesh(&data("legacy", "ug_binary.vtk")).unwrap();
    for m in [&a, &b] {
        let names: Vec<&str> = m.point_fields.iter().map(|f| f.name.as_str()).collect();
        // The string array `labels` is skipped; `vel` (followed by METADATA) is read.
        assert_eq!(names, ["RTData", "vel"]);
        assert_eq!(get(&m.point_fields, "vel").components, 3);
        let cid = &get(&m.cell_fields, "cid").values;
        assert_eq!(*cid, (0..90).map(f64::from).collect::<Vec<_>>());
        assert_eq!(m.points.len(), 48);
        assert_eq!(m.cells.len(), 90);
    }
    // ASCII prints fewer digits than binary stores.
    for (x, y) in get(&a.point_fields, "vel")
        .values
        .iter()
        .zip(&get(&b.point_fields, "vel").values)
    {
        assert!((x - y).abs() < 1e-9, "{x} {y}");
    }
    for name in ["long_ascii.vtk", "long_binary.vtk"] {
        let m = read_mesh(&data("legacy", name)).unwrap();
        let names: Vec<&str> = m.point_fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["RTData"], "{name}");
    }
}

#[test]
fn legacy_structured_points_with_several_arrays() {
    for name in ["sp_ascii.vtk", "sp_binary.vtk"] {
        let g = tetcast::io::grids::read_grid(&data("legacy", name)).unwrap();
        let names: Vec<(&str, usize)> = g
            .arrays
            .iter()
            .map(|a| (a.name.as_str(), a.components))
            .collect();
        assert_eq!(names, [("twox", 1), ("RTData", 1), ("v3", 3)], "{name}");
        assert_eq!(g.geometry.dims(), [4, 4, 3]);
        // twox = 2x at every point (x is the first index: spacing 1, origin 0).
        let twox = &g.arrays[0].values;
        for k in 0..3 {
            for j in 0..4 {
                for i in 0..4 {
                    let v = twox[i + 4 * (j + 4 * k)];
                    assert_eq!(v, 2.0 * i as f32, "{name} ({i}, {j}, {k})");
                }
            }
        }
    }
}

#[test]
fn pvtu_written_by_vtk_reads_as_the_whole_mesh() {
    let m = read_mesh(&data("pvtu", "box.pvtu")).unwrap();
    // The whole grid: 7 x 5 x 4 points, 6 x 4 x 3 voxels of 5 tets each; VTK's own reader
    // gives 272 points and 630 cells (ghosts and shared points repeated).
    assert_eq!(m.points.len(), 140);
    assert_eq!(m.cells.len(), 360);
    let names: Vec<&str> = m.point_fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["RTData", "f"]);
    assert!(m.cell_fields.is_empty(), "vtkGhostType is not a field");
    for (p, v) in m.points.iter().zip(&get(&m.point_fields, "f").values) {
        assert!((v - (p[0] + 2.0 * p[1] + 3.0 * p[2])).abs() < 1e-9);
    }
    let mesh = Mesh::from_raw(m).unwrap();
    assert!((mesh.report().total_volume - 72.0).abs() < 1e-9);
    // vtkDataSetTriangleFilter splits each piece's voxels on its own: the diagonals of
    // one piece interface disagree, which leaves a crack (two components) that rays cross
    // as boundaries. A fact about the file, kept here so that a change is noticed.
    assert_eq!(mesh.num_components(), 2);
    mesh.sanity_check().unwrap();
}

/// A Kuhn grid cut into `n` slabs along x, each with the next slab's first layer of tets
/// as ghosts (vtkGhostType 1), written as `.vtu` pieces and a `.pvtu`.
fn write_pieces(dir: &Path, whole: &RawMesh, n: usize, declare: &str) -> PathBuf {
    let tets = whole.cells.tets().unwrap();
    let centre_x = |t: &[u32; 4]| t.iter().map(|&v| whole.points[v as usize][0]).sum::<f64>() / 4.0;
    let lo = whole
        .points
        .iter()
        .map(|p| p[0])
        .fold(f64::INFINITY, f64::min);
    let hi = whole
        .points
        .iter()
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let h = (hi - lo) / n as f64;
    let mut sources = String::new();
    for k in 0..n {
        let (a, b) = (lo + k as f64 * h, lo + (k + 1) as f64 * h);
        let ghost_to = if k + 1 < n { b + h / 4.0 } else { b };
        let mut cells = Vec::new();
        let mut ghost = Vec::new();
        let mut cid = Vec::new();
        for (i, t) in tets.iter().enumerate() {
            let x = centre_x(t);
            if x >= a && (x < b || k + 1 == n) {
                cells.push(*t);
                ghost.push(0.0);
                cid.push(i as f64);
            } else if x >= b && x < ghost_to {
                cells.push(*t);
                ghost.push(1.0);
                cid.push(i as f64);
            }
        }
        // Local points: the ones the piece uses, in order.
        let mut used: Vec<u32> = cells.iter().flatten().copied().collect();
        used.sort_unstable();
        used.dedup();
        let local = |v: u32| used.binary_search(&v).unwrap() as u32;
        let piece = RawMesh {
            points: used.iter().map(|&v| whole.points[v as usize]).collect(),
            cells: tetcast::io::Cells::from_tets(cells.iter().map(|t| t.map(local)).collect()),
            point_fields: whole
                .point_fields
                .iter()
                .map(|f| RawField {
                    values: used
                        .iter()
                        .flat_map(|&v| {
                            f.values[v as usize * f.components..(v as usize + 1) * f.components]
                                .to_vec()
                        })
                        .collect(),
                    ..f.clone()
                })
                .collect(),
            cell_fields: vec![field("cid", 1, cid), field("vtkGhostType", 1, ghost)],
            ..Default::default()
        };
        let name = format!("piece_{k}.vtu");
        std::fs::write(
            dir.join("pieces").join(&name),
            to_vtu_bytes(&piece, VtuEncoding::AppendedRaw { zlib: k % 2 == 1 }),
        )
        .unwrap();
        sources += &format!("    <Piece Source=\"pieces/{name}\"/>\n");
    }
    let p = dir.join("mesh.pvtu");
    std::fs::write(
        &p,
        format!(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\">\n  <PUnstructuredGrid GhostLevel=\"1\">\n{declare}    <PPoints><PDataArray type=\"Float64\" NumberOfComponents=\"3\"/></PPoints>\n{sources}  </PUnstructuredGrid>\n</VTKFile>\n"
        ),
    )
    .unwrap();
    p
}

const DECLARED: &str = "    <PPointData><PDataArray type=\"Float64\" Name=\"f\"/></PPointData>\n    <PCellData><PDataArray type=\"Float64\" Name=\"cid\"/><PDataArray type=\"UInt8\" Name=\"vtkGhostType\"/></PCellData>\n";

#[test]
fn pieces_with_ghost_cells_merge_into_the_unsplit_mesh() {
    let scratch = Scratch::new("pvtu-ghosts");
    std::fs::create_dir_all(scratch.path("pieces")).unwrap();
    let whole = grid(4);
    let p = write_pieces(&scratch.0, &whole, 3, DECLARED);
    let m = read_pvtu(&p).unwrap();
    assert_eq!(m.points.len(), whole.points.len());
    assert_eq!(m.cells.len(), whole.cells.len());
    // Every tet once (the ghosts dropped), with its data.
    let cid = &get(&m.cell_fields, "cid").values;
    let mut seen: Vec<usize> = cid.iter().map(|&c| c as usize).collect();
    seen.sort_unstable();
    assert_eq!(seen, (0..whole.cells.len()).collect::<Vec<_>>());
    let tets = m.cells.tets().unwrap();
    let wt = whole.cells.tets().unwrap();
    for (t, &c) in tets.iter().zip(cid) {
        let p: Vec<[f64; 3]> = t.iter().map(|&v| m.points[v as usize]).collect();
        let q: Vec<[f64; 3]> = wt[c as usize]
            .iter()
            .map(|&v| whole.points[v as usize])
            .collect();
        assert_eq!(p, q);
    }
    // The point field follows its points.
    let f = &get(&m.point_fields, "f").values;
    let wf = &get(&whole.point_fields, "f").values;
    for (i, pt) in m.points.iter().enumerate() {
        let j = whole.points.iter().position(|q| q == pt).unwrap();
        assert_eq!(f[i], wf[j]);
    }
    let mesh = Mesh::from_raw(m).unwrap();
    assert_eq!(mesh.num_components(), 1);
    mesh.sanity_check().unwrap();
    // Same image as the unsplit mesh.
    let unsplit = Mesh::from_raw(whole.clone()).unwrap();
    let tf = common::test_tf();
    let cam = r#"{"projection":"perspective","eye":[1.9,-1.9,2.1],"target":[0.2,1.0,0.6],"up":[0,0,1],"fov_y_deg":40}"#;
    let scene =
        tetcast::scene::Scene::from_json_str(&common::scene_json(24, 18, cam, "f", &tf, ""))
            .unwrap();
    let shown = common::images::assert_same_image(&mesh, &unsplit, &scene, "pvtu");
    assert!(shown > 0.1, "the scene shows little: max alpha {shown}");
}

#[test]
fn collection_errors_name_the_piece() {
    let scratch = Scratch::new("pvtu-errors");
    std::fs::create_dir_all(scratch.path("pieces")).unwrap();
    let whole = grid(3);
    // A declared array missing from the pieces.
    let decl = DECLARED.replace("Name=\"f\"", "Name=\"pressure\"");
    let p = write_pieces(&scratch.0, &whole, 2, &decl);
    assert_contains(
        &msg(read_pvtu(&p)),
        &[
            "mesh.pvtu: Piece 0:",
            "point array \"pressure\" declared by the .pvtu is not in",
            "piece_0.vtu",
        ],
    );
    // Declared with other components.
    let decl = DECLARED.replace("Name=\"f\"", "Name=\"f\" NumberOfComponents=\"3\"");
    let p = write_pieces(&scratch.0, &whole, 2, &decl);
    assert_contains(
        &msg(read_pvtu(&p)),
        &[
            "point array \"f\" has 1 components in",
            "the .pvtu declares 3",
        ],
    );
    // A piece outside the directory, a missing piece, no pieces.
    let p = write_pieces(&scratch.0, &whole, 2, DECLARED);
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, text.replace("pieces/piece_1.vtu", "../outside.vtu")).unwrap();
    std::fs::write(scratch.0.parent().unwrap().join("outside.vtu"), b"x").unwrap();
    assert_contains(
        &msg(read_pvtu(&p)),
        &["Piece 1", "\"../outside.vtu\" lies outside the directory"],
    );
    std::fs::write(&p, text.replace("pieces/piece_1.vtu", "pieces/missing.vtu")).unwrap();
    assert_contains(
        &msg(read_pvtu(&p)),
        &["mesh.pvtu: Piece 1: \"pieces/missing.vtu\"", "No such file"],
    );
    std::fs::write(
        &p,
        "<VTKFile type=\"PUnstructuredGrid\"><PUnstructuredGrid></PUnstructuredGrid></VTKFile>",
    )
    .unwrap();
    assert_contains(&msg(read_pvtu(&p)), &["no <Piece> elements"]);
    std::fs::write(&p, "<VTKFile type=\"UnstructuredGrid\"></VTKFile>").unwrap();
    assert_contains(
        &msg(read_pvtu(&p)),
        &["type is \"UnstructuredGrid\", expected \"PUnstructuredGrid\""],
    );
    // A collection naming a collection is refused (no recursion).
    let pvd = scratch.path("s.pvd");
    std::fs::write(
        &pvd,
        "<VTKFile type=\"Collection\"><Collection><DataSet timestep=\"0\" file=\"s.pvd\"/></Collection></VTKFile>",
    )
    .unwrap();
    assert_contains(
        &msg(read_mesh(&pvd)),
        &["\"s.pvd\": a collection inside a collection is not supported"],
    );
    assert!(tetcast::io::input_files(&pvd).len() <= 2);
    std::fs::write(
        &pvd,
        "<VTKFile type=\"Collection\"><Collection><DataSet timestep=\"x\" file=\"mesh.pvtu\"/></Collection></VTKFile>",
    )
    .unwrap();
    assert_contains(
        &msg(read_mesh(&pvd)),
        &["timestep \"x\" is not a finite number"],
    );
}

fn write_vtu(p: &Path, m: &RawMesh) {
    std::fs::write(p, to_vtu_bytes(m, VtuEncoding::Binary { zlib: false })).unwrap();
}

#[test]
fn pvd_steps_swap_fields_when_the_topology_repeats() {
    let scratch = Scratch::new("pvd-steps");
    let mut a = grid(3);
    write_vtu(&scratch.path("s0.vtu"), &a);
    for f in a.point_fields.iter_mut() {
        f.values.iter_mut().for_each(|v| *v *= 2.0);
    }
    write_vtu(&scratch.path("s1.vtu"), &a);
    let b = grid(2);
    write_vtu(&scratch.path("s2.vtu"), &b);
    let pvd = scratch.path("series.pvd");
    std::fs::write(
        &pvd,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n\
         <DataSet timestep=\"0\" part=\"0\" file=\"s0.vtu\"/>\n\
         <DataSet timestep=\"0.25\" part=\"0\" file=\"s1.vtu\"/>\n\
         <DataSet timestep=\"1.5\" part=\"0\" file=\"s2.vtu\"/>\n</Collection>\n</VTKFile>\n",
    )
    .unwrap();
    let steps = read_pvd(&pvd).unwrap();
    assert_eq!(
        steps.iter().map(|s| s.time).collect::<Vec<_>>(),
        [0.0, 0.25, 1.5]
    );
    // read_mesh: the last step; --time-step picks.
    let last = read_mesh(&pvd).unwrap();
    assert_eq!(last.points, b.points);
    assert_eq!(last.time_step.as_ref().map(|s| s.index), Some(2));
    let one = read_mesh_with(&pvd, &ReadOptions { time_step: Some(1) }).unwrap();
    assert_eq!(one.point_fields, a.point_fields);
    let series = Series::open(&pvd).unwrap();
    assert_eq!(series.len(), 3);
    let mut meshes = StepMeshes::new(|r: RawMesh| Mesh::from_raw_reordered(r).map(|x| x.0));
    let mut how = Vec::new();
    for i in 0..3 {
        let raw = series.read(i).unwrap();
        let want = raw.clone();
        let (mesh, h) = meshes.next(raw).unwrap();
        how.push(h);
        // The swapped fields equal a fresh build's.
        let fresh = Mesh::from_raw_reordered(want).unwrap().0;
        assert_eq!(mesh.fields(), fresh.fields(), "step {i}");
        assert_eq!(mesh.points(), fresh.points(), "step {i}");
    }
    assert_eq!(
        how,
        [StepBuild::Built, StepBuild::FieldsSwapped, StepBuild::Built]
    );
    assert!(series.read(3).is_err());
}
