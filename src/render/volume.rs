//! Rendering a regular grid: the marcher with the options a scene implies, through the same
//! per-ray seam and tile driver as the tet walker.

use super::{RenderOptions, RenderOutput, Renderable, Skipping};
use crate::base::error::Result;
use crate::grid::macrocell::DEFAULT_BRICK;
use crate::grid::march::{default_step, MarchOptions, Marcher};
use crate::grid::{GridGradients, Volume};
use crate::integrate::composite::GradientField;
use crate::scene::{Integrator, Scene};

/// The marcher options a scene implies for `vol`: the scene's step or half the smallest
/// spacing, its interpolation, linear segments when it has isosurfaces.
pub fn march_options(vol: &Volume, scene: &Scene, skipping: bool) -> MarchOptions {
    MarchOptions {
        step: scene.step.unwrap_or_else(|| default_step(vol)),
        interpolation: scene.interpolation,
        skipping,
        brick: DEFAULT_BRICK,
        linear: !scene.isosurfaces.is_empty(),
    }
}

/// A regular grid renders with every mode of the tet path. The marcher's step is the
/// scene's `step` or half the smallest spacing; `interpolation` picks the reconstruction.
/// The DVR integrator is always the exact one on the marcher's constant steps, which *is*
/// the Riemann sum of the module docs of [`crate::grid::march`] (a scene's `"integrator":
/// "riemann"` would otherwise resample the steps a second time). Empty-space skipping
/// follows [`RenderOptions::skipping`] (same image either way; the transfer function
/// decides what is skipped only where the scheme allows it,
/// [`crate::integrate::Compositing::skips_transparent`]).
impl Renderable for Volume {
    type Output = RenderOutput;
    fn render_checked(&self, scene: &Scene, opts: &RenderOptions) -> Result<RenderOutput> {
        super::require_cpu(scene, "a regular grid")?;
        let vol = self;
        let mut sc = scene.fitted(vol.range())?.into_owned();
        sc.integrator = Integrator::Exact;
        let compositing = sc.compositing();
        // A cap needs the segment at the cut even where the transfer function is transparent.
        let tf =
            (compositing.skips_transparent() && !sc.clipping.cap).then_some(&sc.transfer_function);
        let skipping = opts.skipping == Skipping::On;
        let marcher = Marcher::new(vol, march_options(vol, &sc, skipping), tf)?;
        let grads = compositing
            .needs_gradients()
            .then(|| GridGradients::new(vol));
        let figure = super::FigureData {
            bounds: sc.figure.outline.map(|_| {
                let (min, max) = vol.geometry().bounds();
                super::BoundingBox { min, max }
            }),
            label: None,
        };
        let data = super::SourceData {
            gradients: grads.as_ref().map(|g| g as &dyn GradientField),
            regions: None,
            figure: Some(&figure),
        };
        super::render_source(&marcher, &data, &sc, opts)
    }
}
