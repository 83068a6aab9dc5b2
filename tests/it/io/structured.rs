//! Structured VTK inputs (`.vts`, `.vtr`, `.vti` inside a `.vtm`, `.vtm` multi-blocks) read
//! as hexahedra, and the file's active scalars (`Scalars=` / legacy `SCALARS`). The files in
//! `tests/data/structured/` and `tests/data/active/` were written by VTK 9.7.2 and PyVista
//! 0.49.3 (`tools/structured_fixtures.py`): the same 3 x 2 x 2 grid of hexahedra as a `.vtu`
//! of VTK_HEXAHEDRON, a `.vts` (ascii, zlib appended), a `.vtr` (LZ4 binary) and a `.vtm`
//! of two halves (a `.vts` and, in a nested block, a `.vtr`) plus a surface block.

use std::path::{Path, PathBuf};

use crate::common;
use common::bin::Scratch;
use common::images::assert_same_image;
use common::readers::parse_err;
use tetcast::io::structured::{self, StructuredKind};
use tetcast::io::{read_mesh, read_mesh_with, Cells, RawField, RawMesh, ReadOptions};
use tetcast::render::{render, RenderOptions};
use tetcast::scene::Scene;
use tetcast::{Error, Mesh};

fn data(dir: &str, name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(dir)
        .join(name)
}

fn grid(name: &str) -> PathBuf {
    data("structured", name)
}

fn active(name: &str) -> PathBuf {
    data("active", name)
}

/// `m` with its points sorted by (z, y, x), its cells renumbered and sorted by their vertex
/// ids, its fields permuted alike and sorted by name: two readings of the same data compare
/// equal whatever order their files list points, cells and arrays in.
fn canonical(m: &RawMesh) -> RawMesh {
    let n = m.points.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        let (p, q) = (m.points[a], m.points[b]);
        (p[2], p[1], p[0]).partial_cmp(&(q[2], q[1], q[0])).unwrap()
    });
    let mut new_id = vec![0u32; n];
    for (new, &old) in order.iter().enumerate() {
        new_id[old] = new as u32;
    }
    let mut cells: Vec<(Vec<u32>, tetcast::io::CellKind, usize)> = m
        .cells
        .iter()
        .enumerate()
        .map(|(i, (k, ids))| (ids.iter().map(|&v| new_id[v as usize]).collect(), k, i))
        .collect();
    cells.sort_by(|a, b| a.0.cmp(&b.0));
    let mut out = Cells::default();
    for (ids, k, _) in &cells {
        out.push(*k, ids);
    }
    let permute = |fields: &[RawField], idx: &[usize]| {
        let mut v: Vec<RawField> = fields
            .iter()
            .map(|f| RawField {
                name: f.name.clone(),
                components: f.components,
                values: idx
                    .iter()
                    .flat_map(|&i| f.values[i * f.components..(i + 1) * f.components].to_vec())
                    .collect(),
            })
            .collect();
        v.sort_by(|a, b| a.name.cmp(&b.name));
        v
    };
    let cell_order: Vec<usize> = cells.iter().map(|c| c.2).collect();
    RawMesh {
        points: order.iter().map(|&i| m.points[i]).collect(),
        cells: out,
        point_fields: permute(&m.point_fields, &order),
        cell_fields: permute(&m.cell_fields, &cell_order),
        ..RawMesh::default()
    }
}

/// The tets of `m` as sorted corner coordinates (bit patterns), sorted: equal for equal
/// tetrahedralisations whatever the numbering.
fn tet_set(m: &Mesh) -> Vec<[[u64; 3]; 4]> {
    let mut v: Vec<[[u64; 3]; 4]> = (0..m.num_tets() as u32)
        .map(|t| {
            let mut c = m.tet_points(t).map(|p| p.to_array().map(f64::to_bits));
            c.sort();
            c
        })
        .collect();
    v.sort();
    v
}

fn volume(m: &Mesh) -> f64 {
    (0..m.num_tets() as u32)
        .map(|t| tetcast::mesh::geometry::volume6(m.tet_points(t)) / 6.0)
        .sum()
}

fn scene(field: &str) -> Scene {
    Scene::from_json_str(&format!(
        r#"{{"image":{{"width":40,"height":32}},"camera":{{"projection":"perspective","eye":[7.5,-6.0,5.0],"target":[1.5,1.0,0.75],"up":[0,0,1],"fov_y_deg":30}},"field":"{field}","transfer_function":{{"points":[[0,0,0,1,0],[1.5,0,1,0,0.4],[4,1,0,0,0.9]],"unit_distance":0.5}}}}"#
    ))
    .unwrap()
}

// ------------------------------------------------------------ the same data, four formats

#[test]
fn structured_files_written_by_vtk_read_as_their_vtu_of_hexahedra() {
    let vtu = read_mesh(&grid("grid_hex.vtu")).unwrap();
    assert_eq!(vtu.points.len(), 36);
    assert_eq!(vtu.cells.len(), 12);
    let names = |f: &[RawField]| f.iter().map(|f| f.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&vtu.point_fields), ["lin", "temp", "vel"]);
    assert_eq!(names(&vtu.cell_fields), ["cid"]);
    // A single structured piece lists points and cells as VTK's hexahedra of the same grid:
    // bit for bit, in the same order.
    for f in ["grid_ascii.vts", "grid_zlib.vts", "grid_lz4.vtr"] {
        let m = read_mesh(&grid(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(m.points, vtu.points, "{f}");
        assert_eq!(m.cells, vtu.cells, "{f}");
        assert_eq!(m.point_fields, vtu.point_fields, "{f}");
        assert_eq!(m.cell_fields, vtu.cell_fields, "{f}");
        assert_eq!(m.active_scalars.as_deref(), Some("temp"), "{f}");
        assert_eq!(m.skipped, Default::default(), "{f}");
    }
    // The multi-block: two halves (Extent 0..2 and 2..3 along x) welded on their shared
    // face, the surface block left out.
    let vtm = read_mesh(&grid("grid.vtm")).unwrap();
    assert_eq!(
        vtm.points.len(),
        36,
        "the 9 points of the shared face welded"
    );
    assert_eq!(vtm.skipped.blocks, 1, "the .vtp surface block");
    assert!(vtm
        .skipped
        .describe()
        .unwrap()
        .contains("1 block without volume cells"));
    assert_eq!(vtm.active_scalars.as_deref(), Some("temp"));
    let (a, b) = (canonical(&vtu), canonical(&vtm));
    assert_eq!(a.points, b.points);
    assert_eq!(a.cells, b.cells);
    assert_eq!(a.point_fields, b.point_fields);
    assert_eq!(a.cell_fields, b.cell_fields);
}

#[test]
fn structured_files_build_the_same_tets_and_render_the_same() {
    let vtu = read_mesh(&grid("grid_hex.vtu")).unwrap();
    let reference = Mesh::from_raw(vtu.clone()).unwrap();
    assert!(
        (volume(&reference) - 9.0).abs() < 1e-12,
        "{}",
        volume(&reference)
    );
    assert!(reference.nonconforming_faces().is_empty());
    assert_eq!(reference.active_scalars(), Some("temp"));
    for f in ["grid_ascii.vts", "grid_zlib.vts", "grid_lz4.vtr"] {
        let m = Mesh::from_raw(read_mesh(&grid(f)).unwrap()).unwrap();
        assert_eq!(tet_set(&m), tet_set(&reference), "{f}");
        assert_eq!(m.active_scalars(), Some("temp"), "{f}");
        for field in ["temp", "cid"] {
            assert!(assert_same_image(&reference, &m, &scene(field), f) > 0.1);
        }
    }
    // The .vtm numbers its points block by block, so its hexahedra may be split along
    // other diagonals; numbered as the .vtu (canonical order of both), the tets are the same
    // and the images equal.
    let vtm = read_mesh(&grid("grid.vtm")).unwrap();
    let a = Mesh::from_raw(canonical(&vtu)).unwrap();
    let b = Mesh::from_raw(canonical(&vtm)).unwrap();
    assert_eq!(tet_set(&a), tet_set(&b));
    for field in ["temp", "cid", "lin"] {
        assert!(assert_same_image(&a, &b, &scene(field), "grid.vtm") > 0.1);
    }
    // As read, its split still conforms and tiles the grid; the linear field renders the
    // same up to rounding whatever the split.
    let m = Mesh::from_raw(vtm).unwrap();
    assert!(m.nonconforming_faces().is_empty());
    assert!((volume(&m) - 9.0).abs() < 1e-12, "{}", volume(&m));
    let ia = render(&reference, &scene("lin"), &RenderOptions::default()).unwrap();
    let ib = render(&m, &scene("lin"), &RenderOptions::default()).unwrap();
    let d = common::images::max_channel_diff(&ia.image, &ib.image);
    assert!(d <= 1e-5, "the linear field's images differ by {d}");
}

#[test]
fn image_data_in_a_multi_block_reads_as_its_structured_grid() {
    let vts = read_mesh(&grid("image.vts")).unwrap();
    let vtm = read_mesh(&grid("image.vtm")).unwrap();
    assert_eq!(vts.points.len(), 36);
    assert_eq!(vts.cells.len(), 12);
    assert_eq!(
        vtm.points, vts.points,
        "origin + spacing * index, bit for bit"
    );
    assert_eq!(vtm.cells, vts.cells);
    assert_eq!(vtm.point_fields, vts.point_fields);
    assert_eq!(vts.points[35], [2.5, 4.0, 7.0]);
    // The .vti itself is a grid, not a mesh: read_mesh does not take it.
    assert!(read_mesh(&grid("image.vti")).is_err());
}

// ------------------------------------------------------------------------ active scalars

#[test]
fn active_scalars_follow_the_files_declarations() {
    for (f, want, first) in [
        ("point_second.vtu", "temp", "lin"),
        ("cell_only.vtu", "rank", "lin"),
        ("legacy_point.vtk", "temp", ""),
        ("legacy_cell.vtk", "rank", ""),
        ("pyvista.vtu", "temp", "lin"),
        ("pyvista.vts", "temp", "lin"),
    ] {
        let raw = read_mesh(&active(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(raw.active_scalars.as_deref(), Some(want), "{f}");
        if !first.is_empty() {
            assert_eq!(
                raw.point_fields[0].name, first,
                "{f}: the active array is not the first"
            );
        }
        let m = Mesh::from_raw(raw).unwrap();
        assert_eq!(m.active_scalars(), Some(want), "{f}: kept by the mesh");
    }
    // The point declaration wins over the cell one; a name that matches no array is passed
    // over (the cell declaration then), and none at all leaves no active scalars.
    let text = std::fs::read_to_string(active("point_second.vtu")).unwrap();
    assert!(text.contains("<CellData Scalars=\"cid\">"));
    let parse = |t: &str| tetcast::io::vtu::parse_vtu(t.as_bytes(), Path::new("a.vtu")).unwrap();
    let t = text.replace("Scalars=\"temp\"", "Scalars=\"nosuch\"");
    assert_eq!(parse(&t).active_scalars.as_deref(), Some("cid"));
    let t = t.replace("Scalars=\"cid\"", "Scalars=\"lin\"");
    assert_eq!(
        parse(&t).active_scalars,
        None,
        "lin is a point array, not a cell one"
    );
    let t = text.replace("Scalars=\"temp\"", "");
    assert_eq!(parse(&t).active_scalars.as_deref(), Some("cid"));
}

#[test]
fn active_scalars_of_pieces_and_steps() {
    let s = Scratch::new("active-pieces");
    for f in ["point_second.vtu", "cell_only.vtu"] {
        std::fs::copy(active(f), s.path(f)).unwrap();
    }
    let pvtu = |decl: &str| {
        format!(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"0.1\">\n<PUnstructuredGrid GhostLevel=\"0\">\n<PPointData{decl}><PDataArray type=\"Float64\" Name=\"lin\"/><PDataArray type=\"Float64\" Name=\"temp\"/></PPointData>\n<Piece Source=\"point_second.vtu\"/>\n</PUnstructuredGrid>\n</VTKFile>\n"
        )
    };
    std::fs::write(s.path("first.pvtu"), pvtu("")).unwrap();
    std::fs::write(s.path("own.pvtu"), pvtu(" Scalars=\"lin\"")).unwrap();
    let first = read_mesh(&s.path("first.pvtu")).unwrap();
    assert_eq!(
        first.active_scalars.as_deref(),
        Some("temp"),
        "the first piece's"
    );
    let own = read_mesh(&s.path("own.pvtu")).unwrap();
    assert_eq!(
        own.active_scalars.as_deref(),
        Some("lin"),
        "the .pvtu's own wins"
    );
    std::fs::write(
        s.path("steps.pvd"),
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n<DataSet timestep=\"0\" file=\"point_second.vtu\"/>\n<DataSet timestep=\"1\" file=\"cell_only.vtu\"/>\n</Collection>\n</VTKFile>\n",
    )
    .unwrap();
    let step = |i| {
        read_mesh_with(&s.path("steps.pvd"), &ReadOptions { time_step: Some(i) })
            .unwrap()
            .active_scalars
    };
    assert_eq!(step(0).as_deref(), Some("temp"));
    assert_eq!(step(1).as_deref(), Some("rank"));
}

// ----------------------------------------------------------------------- malformed input

fn vts_text() -> String {
    std::fs::read_to_string(grid("grid_ascii.vts")).unwrap()
}

fn parse_vts(t: &str) -> tetcast::Result<RawMesh> {
    match structured::parse_structured(
        t.as_bytes(),
        Path::new("bad.vts"),
        Some(StructuredKind::Structured),
    )? {
        structured::StructuredData::Volume(m) => Ok(m),
        structured::StructuredData::Flat(e) => panic!("flat {e:?}"),
    }
}

#[test]
fn structured_extents_that_do_not_match_the_arrays_are_errors() {
    let t = vts_text();
    assert!(t.contains("WholeExtent=\"0 3 0 2 0 2\"") && t.contains("Extent=\"0 3 0 2 0 2\""));
    // One more point along x: the points array is too short.
    let wider = t.replace("Extent=\"0 3 0 2 0 2\"", "Extent=\"0 4 0 2 0 2\"");
    let (_, m) = parse_err(parse_vts(&wider));
    assert!(
        m.contains("Points") && m.contains("holds 108 values, expected 135"),
        "{m}"
    );
    // A piece outside the whole extent.
    let out = t.replace(
        "<Piece Extent=\"0 3 0 2 0 2\"",
        "<Piece Extent=\"1 4 0 2 0 2\"",
    );
    let (_, m) = parse_err(parse_vts(&out));
    assert!(m.contains("not inside WholeExtent"), "{m}");
    // A reversed (negative) range.
    let neg = t.replace("Extent=\"0 3 0 2 0 2\"", "Extent=\"0 3 0 -2 0 2\"");
    let (_, m) = parse_err(parse_vts(&neg));
    assert!(m.contains("expected a non-empty range"), "{m}");
    // A cell array of the wrong length.
    let cells = t.replacen(
        "</CellData>",
        "<DataArray type=\"Float64\" Name=\"short\" format=\"ascii\">1 2 3</DataArray></CellData>",
        1,
    );
    let (_, m) = parse_err(parse_vts(&cells));
    assert!(m.contains("short") && m.contains("holds 3 values"), "{m}");
    // The rectilinear coordinates must match the extent.
    let r = std::fs::read(grid("grid_lz4.vtr")).unwrap();
    let r = String::from_utf8(r)
        .unwrap()
        .replace("Extent=\"0 3 0 2 0 2\"", "Extent=\"0 3 0 2 0 3\"");
    let e = structured::parse_structured(
        r.as_bytes(),
        Path::new("bad.vtr"),
        Some(StructuredKind::Rectilinear),
    );
    let msg = e.unwrap_err().to_string();
    assert!(
        msg.contains("Coordinates") && msg.contains("along z"),
        "{msg}"
    );
    // A file of the other structured kind.
    let e = structured::parse_structured(
        t.as_bytes(),
        Path::new("x.vtr"),
        Some(StructuredKind::Rectilinear),
    );
    assert!(e
        .unwrap_err()
        .to_string()
        .contains("expected \"RectilinearGrid\""));
}

#[test]
fn huge_and_flat_extents_fail_cleanly() {
    let t = vts_text();
    let huge = t.replace(
        "Extent=\"0 3 0 2 0 2\"",
        "Extent=\"0 3000000000 0 3000000000 0 3000000000\"",
    );
    let e = parse_vts(&huge).unwrap_err().to_string();
    assert!(!e.contains('\n') && e.contains("Extent"), "{e}");
    assert!(
        matches!(
            parse_vts(&huge),
            Err(Error::TooLarge(_)) | Err(Error::Parse { .. })
        ),
        "{e}"
    );
    // A flat extent (one layer of points along z): no volume cells, an error of its own.
    let s = Scratch::new("structured-flat");
    let flat = t.replace("Extent=\"0 3 0 2 0 2\"", "Extent=\"0 3 0 2 0 0\"");
    std::fs::write(s.path("flat.vts"), &flat).unwrap();
    let (_, m) = parse_err(read_mesh(&s.path("flat.vts")));
    assert!(m.contains("is flat"), "{m}");
    // In a multi-block it is a block left out.
    std::fs::copy(grid("grid_ascii.vts"), s.path("g.vts")).unwrap();
    std::fs::write(s.path("m.vtm"), vtm(&["flat.vts", "g.vts"])).unwrap();
    let m = read_mesh(&s.path("m.vtm")).unwrap();
    assert_eq!((m.cells.len(), m.skipped.blocks), (12, 1));
    std::fs::write(s.path("only.vtm"), vtm(&["flat.vts"])).unwrap();
    let (_, m) = parse_err(read_mesh(&s.path("only.vtm")));
    assert!(m.contains("no block with volume cells"), "{m}");
}

#[test]
fn ghost_cells_and_blanked_points_of_structured_grids_are_dropped() {
    let t = vts_text();
    // Cell 0 hidden by the cell vtkGhostType (HIDDENCELL = 32).
    let mut flags = ["0"; 12];
    flags[0] = "32";
    let ghost = format!(
        "<DataArray type=\"UInt8\" Name=\"vtkGhostType\" format=\"ascii\">{}</DataArray>\n</CellData>",
        flags.join(" ")
    );
    let g = t.replacen("</CellData>", &ghost, 1);
    let m = parse_vts(&g).unwrap();
    assert_eq!(m.cells.len(), 11);
    assert!(m.cell_fields.iter().all(|f| f.name != "vtkGhostType"));
    let cid = &m
        .cell_fields
        .iter()
        .find(|f| f.name == "cid")
        .unwrap()
        .values;
    assert_eq!(cid[0], 1.0, "cell 0 dropped, with its values");
    // Point 0 blanked (HIDDENPOINT = 2): the one cell using it goes.
    let mut pflags = vec!["0"; 36];
    pflags[0] = "2";
    let pghost = format!(
        "<DataArray type=\"UInt8\" Name=\"vtkGhostType\" format=\"ascii\">{}</DataArray>\n</PointData>",
        pflags.join(" ")
    );
    let p = t.replacen("</PointData>", &pghost, 1);
    let m = parse_vts(&p).unwrap();
    assert_eq!(m.cells.len(), 11);
}

fn vtm(files: &[&str]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"vtkMultiBlockDataSet\" version=\"1.0\">\n<vtkMultiBlockDataSet>\n",
    );
    for (i, f) in files.iter().enumerate() {
        s += &format!("<DataSet index=\"{i}\" file=\"{f}\"/>\n");
    }
    s += "</vtkMultiBlockDataSet>\n</VTKFile>\n";
    s
}

#[test]
fn broken_multi_blocks_are_one_line_errors() {
    let s = Scratch::new("structured-vtm");
    std::fs::copy(grid("grid_ascii.vts"), s.path("g.vts")).unwrap();
    std::fs::write(s.path("x.stl"), "solid x\nendsolid x\n").unwrap();
    let case = |name: &str, text: String| {
        std::fs::write(s.path(name), text).unwrap();
        let r = read_mesh(&s.path(name));
        let e = r.expect_err(name).to_string();
        assert!(!e.contains('\n'), "{name}: {e}");
        e
    };
    let e = case("missing.vtm", vtm(&["g.vts", "nope.vts"]));
    assert!(e.contains("missing.vtm") && e.contains("nope.vts"), "{e}");
    let e = case("escape.vtm", vtm(&["../g.vts"]));
    assert!(e.contains("outside the directory"), "{e}");
    let e = case("self.vtm", vtm(&["g.vts", "self.vtm"]));
    assert!(e.contains("self.vtm") && e.contains("names itself"), "{e}");
    let e = case("twice.vtm", vtm(&["g.vts", "g.vts"]));
    assert!(e.contains("named again"), "{e}");
    let e = case("stl.vtm", vtm(&["x.stl"]));
    assert!(e.contains("x.stl") && e.contains("not read"), "{e}");
    // A chain of .vtm files, each naming the next: refused past the depth limit.
    for i in 0..12 {
        let next = format!("chain{}.vtm", i + 1);
        let inner = if i == 11 { "g.vts".to_string() } else { next };
        std::fs::write(s.path(&format!("chain{i}.vtm")), vtm(&[&inner])).unwrap();
    }
    let e = read_mesh(&s.path("chain0.vtm")).unwrap_err().to_string();
    assert!(e.contains("nested more than 8"), "{e}");
    let ok = read_mesh(&s.path("chain5.vtm")).unwrap();
    assert_eq!(ok.cells.len(), 12, "7 files deep is read");
    // Blocks nested thousands deep in one file: the XML depth limit.
    let deep = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"vtkMultiBlockDataSet\" version=\"1.0\">\n<vtkMultiBlockDataSet>\n{}<DataSet index=\"0\" file=\"g.vts\"/>{}</vtkMultiBlockDataSet>\n</VTKFile>\n",
        "<Block>".repeat(5000),
        "</Block>".repeat(5000)
    );
    let e = case("deep.vtm", deep);
    assert!(e.contains("deep.vtm"), "{e}");
    // Nested blocks within the limit are read.
    let nested = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"vtkMultiBlockDataSet\" version=\"1.0\">\n<vtkMultiBlockDataSet>\n{}<DataSet index=\"0\" file=\"g.vts\"/>{}<DataSet index=\"1\"/></vtkMultiBlockDataSet>\n</VTKFile>\n",
        "<Block index=\"0\">".repeat(20),
        "</Block>".repeat(20)
    );
    std::fs::write(s.path("nested.vtm"), nested).unwrap();
    assert_eq!(read_mesh(&s.path("nested.vtm")).unwrap().cells.len(), 12);
    // The files a .vtm opens are listed for callers that must not write over them.
    let files = tetcast::io::input_files(&s.path("chain10.vtm"));
    assert_eq!(files.len(), 3, "{files:?}");
    assert!(files[2].ends_with("g.vts"));
}
