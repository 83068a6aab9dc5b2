//! Context in the picture: the mesh's boundary surface and plane slices, drawn with the
//! volume in depth order (the per-ray work is `render::context`).
//!
//! - [`Boundary`]: the boundary faces of the tet mesh (faces with no neighbour) as a
//!   translucent surface: each boundary crossing of a ray adds one layer of opacity
//!   [`Boundary::opacity`], composited in ray order with the volume's segments;
//! - [`Slice`]: a plane cut through the mesh, an opaque surface coloured by the transfer
//!   function's colour of the field where the plane meets the ray (the ray ends there).

use glam::DVec3;

/// Most entries in a scene's `slices`.
pub const MAX_SLICES: usize = 6;

/// Largest `boundary.edge_width`, in pixels.
pub const MAX_EDGE_WIDTH: f64 = 16.0;

/// How the boundary surface is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BoundaryStyle {
    /// Translucent faces (default).
    #[default]
    Surface,
    /// Only the edges of the boundary triangles (every edge of every boundary face, as
    /// ParaView's "Wireframe" of the surface).
    Wireframe,
    /// Translucent faces with their edges drawn in [`Boundary::edge_color`] (ParaView's
    /// "Surface With Edges").
    SurfaceWithEdges,
}

/// The mesh's boundary surface as context: its look.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Boundary {
    /// Opacity of one layer (one crossing of the boundary), in `[0, 1]` (default 0.2, the CLI's `--boundary`;
    /// 0 draws nothing: the render is the one without a boundary, bit for bit).
    pub opacity: f64,
    /// Linear RGB of the faces, in `[0, 1]` (default light grey 0.8).
    pub color: [f64; 3],
    /// Faces, edges, or both.
    pub style: BoundaryStyle,
    /// Half the width of a drawn edge, in pixels at the crossing's distance: a crossing
    /// closer than this to an edge of its triangle is on the edge (default 1, so lines about
    /// 2 pixels wide; `(0, MAX_EDGE_WIDTH]`).
    pub edge_width: f64,
    /// Linear RGB of the edges of [`BoundaryStyle::SurfaceWithEdges`] (default
    /// `[0, 0, 0.5]`, ParaView's edge colour); the wireframe's edges have [`Boundary::color`].
    pub edge_color: [f64; 3],
}

impl Default for Boundary {
    fn default() -> Self {
        Boundary {
            opacity: 0.2,
            color: [0.8, 0.8, 0.8],
            style: BoundaryStyle::Surface,
            edge_width: 1.0,
            edge_color: [0.0, 0.0, 0.5],
        }
    }
}

/// Ambient part of a boundary layer's headlight shading: the colour is
/// `color · (BOUNDARY_AMBIENT + (1 − BOUNDARY_AMBIENT)·|n·d|)` for unit face normal `n` and
/// ray direction `d`.
pub const BOUNDARY_AMBIENT: f64 = 0.25;

impl Boundary {
    /// The premultiplied RGBA of one boundary layer with unit face normal `n` seen along unit
    /// direction `d`, `on_edge` when the crossing lies on an edge of its triangle; `None`
    /// when the style draws nothing there (the wireframe between edges).
    pub fn layer(&self, n: DVec3, d: DVec3, on_edge: bool) -> Option<[f64; 4]> {
        let c = match (self.style, on_edge) {
            (BoundaryStyle::Wireframe, false) => return None,
            (BoundaryStyle::SurfaceWithEdges, true) => self.edge_color,
            _ => self.color,
        };
        let f = BOUNDARY_AMBIENT + (1.0 - BOUNDARY_AMBIENT) * n.dot(d).abs().min(1.0);
        let a = self.opacity;
        Some([c[0] * f * a, c[1] * f * a, c[2] * f * a, a])
    }

    /// Whether the style looks at edges.
    pub fn draws_edges(&self) -> bool {
        self.style != BoundaryStyle::Surface
    }
}

/// A plane slice: the points `x` with `normal · (x − origin) = 0` inside the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slice {
    /// A point of the plane (world units).
    pub origin: DVec3,
    /// The plane's normal (finite, non-zero; its length does not matter). For cell fields a
    /// plane lying on tet faces shows the cell on the side this normal points away from.
    pub normal: DVec3,
}

/// The context a scene draws with the volume: none by default.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Context {
    /// The mesh's boundary surface (`None`: not drawn).
    pub boundary: Option<Boundary>,
    /// Plane slices (at most [`MAX_SLICES`]).
    pub slices: Vec<Slice>,
}

impl Context {
    /// No context.
    pub const NONE: Context = Context {
        boundary: None,
        slices: Vec::new(),
    };

    /// Whether nothing is drawn (the plain path: rays pay nothing for context).
    pub fn is_empty(&self) -> bool {
        self.boundary.is_none() && self.slices.is_empty()
    }
}
