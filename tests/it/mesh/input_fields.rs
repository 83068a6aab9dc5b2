//! Fields given in the caller's (input) order onto a mesh that was split and reordered:
//! `Mesh::set_input_field` and `Mesh::set_input_fields` give exactly the fields a fresh build
//! with those fields has, on a Gmsh file of 20-node hexahedra and 15-node prisms (split with
//! added points) stored in Morton order; lengths are checked against the input's counts and
//! non-finite values are reported in input ids.

use tetcast::io::{read_mesh, RawField, RawMesh};
use tetcast::mesh::Association;
use tetcast::Mesh;

fn raw() -> RawMesh {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/gmsh/serendipity_41_bin.msh");
    let mut r = read_mesh(&p).unwrap();
    r.point_fields.clear();
    r.cell_fields.clear();
    r
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn input_order_fields_equal_a_fresh_build() {
    let base = raw();
    let (n, c) = (base.points.len(), base.cells.len());
    let pv: Vec<f64> = (0..n)
        .map(|i| ((i * 7) % 13) as f64 - 0.5 * i as f64)
        .collect();
    let cv: Vec<f64> = (0..2 * c).map(|i| (i % 5) as f64 * 1.5).collect();
    let mut with = base.clone();
    with.point_fields = vec![RawField {
        name: "p".into(),
        components: 1,
        values: pv.clone(),
    }];
    with.cell_fields = vec![RawField {
        name: "c".into(),
        components: 2,
        values: cv.clone(),
    }];
    let (fresh, _) = Mesh::from_raw_reordered(with).unwrap();
    let (mut m, _) = Mesh::from_raw_reordered(base.clone()).unwrap();
    let counts = m.input_counts();
    assert_eq!((counts.points, counts.cells), (n, c));
    assert!(counts.added_points > 0, "the file should need added points");
    assert!(m.reordering().is_some());
    m.set_input_field("p", Association::Point, 1, &pv).unwrap();
    m.set_input_field("c", Association::Cell, 2, &cv).unwrap();
    for name in ["p", "c"] {
        assert_eq!(
            bits(&m.field(name).unwrap().values),
            bits(&fresh.field(name).unwrap().values),
            "{name}"
        );
    }
    // f32 input, and replacing a field keeps the others.
    let pf: Vec<f32> = pv.iter().map(|&v| v as f32).collect();
    m.set_input_field("p", Association::Point, 1, &pf).unwrap();
    assert_eq!(m.fields().len(), 2);
    assert_eq!(
        bits(&m.field("p").unwrap().values),
        bits(&fresh.field("p").unwrap().values)
    );
    // A swapped value moves where it should: input point 3 -> the mesh point that is 3.
    let mut pv2 = pv.clone();
    pv2[3] = 1234.5;
    m.set_input_field("p", Association::Point, 1, &pv2).unwrap();
    let q = (0..m.points().len() as u32)
        .find(|&q| m.input_point(q) == 3)
        .unwrap();
    assert_eq!(m.field("p").unwrap().values[q as usize], 1234.5);
}

#[test]
fn lengths_and_non_finite_values_speak_of_the_input() {
    let (mut m, _) = Mesh::from_raw_reordered(raw()).unwrap();
    let counts = m.input_counts();
    let e = m
        .set_input_field("p", Association::Point, 1, &vec![0.0; counts.points + 1])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&counts.points.to_string()) && e.contains(&(counts.points + 1).to_string()),
        "{e}"
    );
    let mut v = vec![1.0; counts.cells];
    v[counts.cells - 1] = f64::NAN;
    m.set_input_field("c", Association::Cell, 1, &v).unwrap();
    let nf = m.field("c").unwrap().non_finite.unwrap();
    assert_eq!(nf.count, 1);
    assert_eq!(nf.first_tuple, counts.cells - 1, "{nf:?}");
}
