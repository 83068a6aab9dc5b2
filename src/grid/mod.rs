//! The uniform-grid path: regular volumes, resampling tet meshes onto them, and a ray
//! marcher that feeds the same integrators as the tet walker (for cross-validation and for
//! rendering native regular volumes).
//!
//! - [`volume`]: grid geometry (dimensions, origin, spacing, direction) and point scalars with
//!   a validity mask;
//! - [`mod@resample`]: tet mesh → grid (scan conversion, barycentric interpolation, masking);
//! - [`march`]: the marcher ([`crate::traverse::RaySource`]), with empty-space skipping over
//!   [`macrocell`]s;
//! - [`GridGradients`]: central-difference gradients for shading;
//! - [`compare`]: image difference metrics and convergence orders;
//! - readers live in [`crate::io`]: [`crate::io::vti`], [`crate::io::nrrd`],
//!   [`crate::io::vtk_points`] (legacy `STRUCTURED_POINTS`), [`crate::io::grids`] (by file
//!   name); a volume renders with [`crate::render::render`] (it is [`crate::render::Renderable`]).

pub mod compare;
pub(crate) mod gradient;
pub mod macrocell;
pub mod march;
pub mod resample;
pub mod volume;

pub use gradient::GridGradients;
pub use march::{MarchOptions, Marcher};
pub use resample::{resample, resample_field, ResampleOptions, ResampleReport, Resolution};
pub use volume::{GridArray, GridData, GridGeometry, Interpolation, Volume};
