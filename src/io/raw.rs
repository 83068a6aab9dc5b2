//! The format-neutral result of every mesh reader.

/// A field as read from a file, before validation. `values.len() == n * components`
/// where `n` is the number of points (point data) or cells (cell data); values are stored
/// tuple by tuple (x0 y0 z0 x1 y1 z1 …).
#[derive(Debug, Clone, PartialEq)]
pub struct RawField {
    /// The name as given in the file (TetGen attributes: see the TetGen reader).
    pub name: String,
    /// Number of components per tuple (1 for scalars, 3 for vectors, …).
    pub components: usize,
    /// The values, `n * components` of them.
    pub values: Vec<f64>,
}

/// A tetrahedral mesh as read from a file: positions, tets (0-based vertex ids, in file
/// order, not yet re-oriented) and fields. Readers check the structure of the file (counts,
/// encodings, cell types) but not the geometry; `Mesh::from_raw` validates the rest.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawMesh {
    /// Vertex positions in world units.
    pub points: Vec<[f64; 3]>,
    /// Tetrahedra, 4 vertex ids each (0-based).
    pub tets: Vec<[u32; 4]>,
    /// Fields defined on points (linear inside each tet).
    pub point_fields: Vec<RawField>,
    /// Fields defined on cells (constant per tet).
    pub cell_fields: Vec<RawField>,
}
