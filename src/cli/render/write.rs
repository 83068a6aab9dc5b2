//! Writing the plan's outputs. Every set of outputs is checked the same way, against the
//! plan's inputs and `--force` ([`Plan::outputs`]): all the frames' up front
//! ([`prepare`]), each frame's when it is written (image, `--raw`, `--values`, `--depth`,
//! all or none), the rounds of `--progressive`, the animation.

use std::path::Path;
use std::sync::Mutex;

use tetcast::image::ImageFormat;
use tetcast::io::output::{MadeDirs, OutputId, Outputs};
use tetcast::render::{Refinement, RenderOutput};
use tetcast::scene::Scene;
use tetcast::{Error, Result};

use super::animation::{self, Animation, Frames};
use super::plan::{FramePaths, Plan, What};
use crate::cli::frames::has_pattern;

impl Plan<'_> {
    /// An empty set of outputs, none of which may be an input of the plan.
    pub(super) fn outputs(&self) -> Outputs {
        let mut outs = Outputs::new(self.args.force);
        for p in &self.inputs {
            outs.input(p);
        }
        outs
    }

    /// Write one file on its own (checked as every output is; `bytes` made once it is).
    fn write_one(&self, path: &Path, bytes: impl FnOnce() -> Result<Vec<u8>>) -> Result<()> {
        let mut outs = self.outputs();
        let id = outs.add(path)?;
        outs.write(id, &bytes()?)?;
        outs.commit()
    }
}

/// Make the directories of the frames' outputs when the plan says so (they go again, while
/// empty, unless the run succeeds: [`MadeDirs::keep`]), then check every output of every
/// frame and the animation now: not inputs, not each other (on rank 0, which writes them).
pub(super) fn prepare(plan: &Plan, root: bool) -> Result<MadeDirs> {
    let anim = plan.animation.as_ref().map(|x| x.path.as_path());
    let all = || plan.frames.iter().flat_map(FramePaths::all).chain(anim);
    let dirs = if plan.make_dirs {
        tetcast::io::output::make_parent_dirs(all())?
    } else {
        MadeDirs::default()
    };
    if root {
        let mut outs = plan.outputs();
        for p in all() {
            outs.add(p).map_err(|e| one_file_error(plan, e))?;
        }
        drop(outs); // nothing written: the temporary files go
    }
    Ok(dirs)
}

/// An output refused when the steps of a series would all go to one file: say that.
fn one_file_error(plan: &Plan, e: Error) -> Error {
    let a = plan.args;
    match &plan.what {
        What::Series { steps, .. }
            if steps.len() > 1 && !has_pattern(&a.output) && !plan.output_is_animation =>
        {
            Error::Unsupported(format!(
                "{} steps would all be written to {}: give an output name with %d or %04d (frames/f_%04d.png), an animation (.gif, .apng, .mp4), or --time-step N for one step",
                steps.len(),
                tetcast::text::show_path(&a.output)
            ))
        }
        _ => e,
    }
}

/// One frame's outputs, planned (checked, their temporary files made) before it is rendered.
pub(super) struct FrameOutputs {
    outs: Outputs,
    image: Option<OutputId>,
    raw: Option<OutputId>,
    values: Option<OutputId>,
    depth: Option<OutputId>,
    st: Option<OutputId>,
}

impl FrameOutputs {
    /// Plan the outputs `paths` of a frame.
    pub(super) fn stage(plan: &Plan, paths: &FramePaths) -> Result<FrameOutputs> {
        let mut outs = plan.outputs();
        let mut add =
            |p: &Option<std::path::PathBuf>| p.as_deref().map(|p| outs.add(p)).transpose();
        let image = add(&paths.image)?;
        let raw = add(&paths.raw)?;
        let values = add(&paths.values)?;
        let depth = add(&paths.depth)?;
        let st = add(&paths.st)?;
        Ok(FrameOutputs {
            outs,
            image,
            raw,
            values,
            depth,
            st,
        })
    }

    /// Write the rendered frame `out` of `scene` to every output, all or none; `st`: the
    /// spatio-temporal distance of the previous step and this one.
    pub(super) fn write(
        mut self,
        plan: &Plan,
        scene: &Scene,
        out: &RenderOutput,
        st: Option<&[f32]>,
    ) -> Result<()> {
        let depth = depth_as_written(plan.args.depth_view_z, scene, out);
        if let (Some(id), Some(format)) = (self.image, plan.format) {
            let bytes = encode_image(plan.exr_extra, format, scene, out, depth.as_deref())?;
            self.outs.write(id, &bytes)?;
        }
        if let Some(id) = self.raw {
            self.outs.write(id, &out.image.npy_bytes())?;
        }
        let shape = [scene.height() as usize, scene.width() as usize];
        if let (Some(id), Some(v)) = (self.values, &out.values) {
            self.outs
                .write(id, &tetcast::image::npy_bytes_f32(&shape, v))?;
        }
        if let (Some(id), Some(d)) = (self.depth, &depth) {
            self.outs
                .write(id, &tetcast::image::npy_bytes_f32(&shape, d))?;
        }
        if let (Some(id), Some(d)) = (self.st, st) {
            self.outs
                .write(id, &tetcast::image::npy_bytes_f32(&shape, d))?;
        }
        self.outs.commit()
    }
}

/// The depth as written: ray distances, or view-space depth with --depth-view-z.
fn depth_as_written(view_z: bool, scene: &Scene, out: &RenderOutput) -> Option<Vec<f32>> {
    out.depth.as_ref().map(|d| {
        let mut d = d.clone();
        if view_z {
            let cam = &scene.camera;
            for r in 0..scene.height() {
                for c in 0..scene.width() {
                    let k = (r * scene.width() + c) as usize;
                    d[k] *= cam.ray(r, c).dir.dot(cam.forward()) as f32;
                }
            }
        }
        d
    })
}

/// The image file's bytes: with `exr_extra`, an `.exr` with the depth (channel "Z") and
/// the mode's values (channel "values").
fn encode_image(
    exr_extra: bool,
    format: ImageFormat,
    scene: &Scene,
    out: &RenderOutput,
    depth: Option<&[f32]>,
) -> Result<Vec<u8>> {
    if !exr_extra {
        return out.image.encode(format, scene.background);
    }
    let mut ch = Vec::new();
    if let Some(d) = depth {
        ch.push(tetcast::image::ExrChannel {
            name: "Z",
            values: d,
        });
    }
    if let Some(v) = &out.values {
        ch.push(tetcast::image::ExrChannel {
            name: "values",
            values: v,
        });
    }
    out.image.encode_exr_with(scene.background, &ch)
}

/// `--progressive`: each refinement round's image written on its own (the same checks as
/// every output), before the frame's final set of outputs; the first error is kept.
pub(super) struct Rounds<'a> {
    plan: &'a Plan<'a>,
    image: Option<&'a Path>,
    background: [f64; 4],
    error: Mutex<Option<Error>>,
}

impl<'a> Rounds<'a> {
    /// The rounds of a frame of `scene` whose image goes to `paths.image`.
    pub(super) fn new(plan: &'a Plan<'a>, paths: &'a FramePaths, scene: &Scene) -> Rounds<'a> {
        Rounds {
            plan,
            image: paths.image.as_deref(),
            background: scene.background,
            error: Mutex::new(None),
        }
    }

    /// Write round `r` (all but the last, which is the frame's image).
    pub(super) fn write(&self, r: &Refinement) {
        let (Some(image), Some(format)) = (self.image, self.plan.format) else {
            return;
        };
        if r.last {
            return;
        }
        let mut e = self.error.lock().unwrap_or_else(|p| p.into_inner());
        if e.is_none() {
            let bytes = || r.image.encode(format, self.background);
            if let Err(err) = self.plan.write_one(image, bytes) {
                *e = Some(err);
            }
        }
    }

    /// The error of a round, if one failed.
    pub(super) fn finish(self) -> Result<()> {
        match self.error.into_inner().unwrap_or_else(|p| p.into_inner()) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// Encode the kept frames and write the animation (checked with the other outputs before
/// anything was rendered; checked again now, as every output is).
pub(super) fn write_animation(plan: &Plan, anim: &Animation, frames: Frames) -> Result<()> {
    let bytes = animation::encode(anim, frames)?;
    plan.write_one(&anim.path, || Ok(bytes))
}
