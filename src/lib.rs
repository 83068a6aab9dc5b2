//! # tetcast — direct volume rendering of tetrahedral meshes by ray casting
//!
//! A ray finds the boundary face where it enters the mesh (a BVH over boundary faces), then
//! walks from tet to tet through face adjacency (Garrity's method). The exit face of each tet
//! is chosen with exact orientation predicates on the vertices projected onto the plane
//! perpendicular to the ray, with a symbolic perturbation (simulation of simplicity), so the
//! decision for a face is the same from both tets that share it: rays through vertices, along
//! edges and inside face planes never leak, double count or loop. Each tet segment is
//! integrated exactly under the emission–absorption model.
//!
//! The modules, each depending only on those before it (the map: `docs/architecture.md`):
//! `base` (errors, budget, rays, cameras, transfer functions, images; its modules are at the
//! root: [`camera`], [`transfer`], [`image`], …) → [`mesh`] (raw data,
//! cells, the validated mesh) and [`integrate`] (segments and the per-ray integrators) →
//! [`traverse`] (the walk) → [`grid`] (regular volumes); [`surface`] (opaque triangle
//! surfaces: BVH, watertight ray–triangle test) → [`io`] (readers and writers) →
//! [`scene`] → [`render`] (`shade_ray` and the drivers). The command line (`src/cli/`) is a
//! client of this API, behind the default `cli` feature.
//!
//! Conventions used throughout:
//! - world coordinates are `f64`, in the mesh's own units; ray parameter `t` is a distance in
//!   those units along a unit direction, starting at the ray origin (`t ≥ 0`);
//! - images are row-major with row 0 at the top, pixels sampled at their centres;
//! - colours are linear (no gamma); accumulated colour is premultiplied by opacity.
//!
//! ```
//! use tetcast::{Mesh, scene::Scene, render::{render, RenderOptions}};
//! let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
//! let tets = [[0u32, 1, 2, 3]];
//! let mut mesh = Mesh::from_arrays(&points, &tets).unwrap();
//! mesh.add_point_field("f", 1, &[0.0, 1.0, 0.5, 0.2]).unwrap();
//! let scene = Scene::from_json_str(r#"{"image":{"width":32,"height":32},
//!   "camera":{"projection":"perspective","eye":[2,2,2],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":40},
//!   "field":"f","transfer_function":{"points":[[0,0,0,1,0],[1,1,0,0,0.8]]}}"#).unwrap();
//! let out = render(&mesh, &scene, &RenderOptions::default()).unwrap();
//! assert_eq!(out.image.width, 32);
//! ```

#![warn(missing_docs)]
// No unsafe code but one call: the lane walk's runtime dispatch to its AVX2 build, after
// the CPU was checked for it (`traverse::lanes`).
#![deny(unsafe_code)]
#![deny(rustdoc::broken_intra_doc_links)]

mod base;
pub mod distributed;
pub mod grid;
pub mod integrate;
pub mod io;
pub mod mesh;
pub mod render;
pub mod scene;
pub mod surface;
pub mod traverse;
pub mod view;

pub use base::error::{Error, Location, Result};
pub use base::{budget, camera, colormap, context, image, orbit, palette, ray, text, transfer};
/// The vector types of the API (`DVec3` points and directions), re-exported so that callers
/// use the same version.
pub use glam;
pub use mesh::Mesh;
