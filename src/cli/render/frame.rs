//! One frame: its outputs planned, the render (the tet walk, the grid marcher, or the
//! distributed render), its outputs written (all or none).

use tetcast::render::{render, DepthImage, Refinement, RenderOptions, RenderOutput, WalkCaching};
use tetcast::scene::Scene;
use tetcast::{Error, Result};

use super::plan::{FramePaths, Plan, What};
use super::source::Data;
use super::write::{FrameOutputs, Rounds};
use super::RenderArgs;

/// The fewest steps of a series for which recording the first step's walks pays: on
/// sphere_100k at 512² the recording step took 2.1× a walked step and each replayed step
/// 0.58× (docs/performance.md), so 3 steps cost 2.1 + 2 × 0.58 = 3.3 walked steps, 4 cost
/// 3.8 against 4.
const RECORD_FROM_STEPS: usize = 4;

/// The previous step's value distributions, for spatio-temporal contours (`--st-contours`,
/// the scene's `st_contours`).
#[derive(Default)]
pub(super) struct StTracker {
    previous: Option<tetcast::render::st_contours::ValueDistributions>,
}

impl StTracker {
    /// The distance of the previous step's distributions and this step's (`None` on the
    /// first step); this step's are kept for the next.
    fn step(&mut self, mesh: &tetcast::Mesh, scene: &Scene) -> Result<Option<Vec<f32>>> {
        use tetcast::render::st_contours::{st_distance, value_distributions, DEFAULT_SAMPLES};
        let samples = scene
            .st_contours
            .as_ref()
            .map_or(DEFAULT_SAMPLES, |c| c.samples);
        let current = value_distributions(mesh, scene, samples)?;
        let d = self
            .previous
            .as_ref()
            .map(|p| st_distance(p, &current))
            .transpose()?;
        self.previous = Some(current);
        Ok(d)
    }
}

/// A frame as rendered, with what the empty-image diagnosis needs: the data's bounds and
/// the field's range.
struct Traced {
    out: RenderOutput,
    bounds: (glam::DVec3, glam::DVec3),
    range: Option<(f64, f64)>,
}

/// Render one frame of `scene` and write its outputs `paths` (all or none). Under mpirun,
/// rank 0 writes the outputs; the other ranks take part in the render and get an empty
/// output.
pub(super) fn render_frame(
    plan: &Plan,
    data: Data,
    scene: &Scene,
    paths: &FramePaths,
    tiles: Option<&(dyn Fn(u64, u64) + Sync)>,
    st: Option<&mut StTracker>,
) -> Result<RenderOutput> {
    let a = plan.args;
    let root = data.is_root();
    let outputs = root.then(|| FrameOutputs::stage(plan, paths)).transpose()?;
    if root {
        tetcast::render::check_image_memory(scene.width(), scene.height())?;
    }
    let rounds = Rounds::new(plan, paths, scene);
    let write_round = |r: &Refinement| rounds.write(r);
    let depth_in = read_depth_in(a, root.then_some(scene))?;
    let opts = RenderOptions {
        progress: tiles,
        cancel: None,
        depth: paths.depth.is_some() || plan.exr_extra,
        refined: a
            .progressive
            .then_some(&write_round as &(dyn Fn(&Refinement) + Sync)),
        depth_in: depth_in.as_ref(),
        // A series of at least `RECORD_FROM_STEPS` steps under a fixed camera records its
        // first step's walks; a shorter one walks every step; other runs of frames record
        // from the second frame of a camera on.
        walk_cache: match plan.what {
            What::Series { .. } if plan.orbit.is_none() => {
                if plan.frames.len() >= RECORD_FROM_STEPS {
                    WalkCaching::Always
                } else {
                    WalkCaching::Off
                }
            }
            _ => WalkCaching::Auto,
        },
        ..Default::default()
    };
    let st_distance = match (st, data) {
        (Some(tracker), Data::Mesh(m)) => tracker.step(m, scene)?,
        (Some(_), _) => {
            return Err(Error::Unsupported(
                "spatio-temporal contours need a tet mesh on one process (not a grid or a distributed render)".into(),
            ))
        }
        (None, _) => None,
    };
    let (Some(mut t), Some(outputs)) = (trace(a, data, scene, &opts)?, outputs) else {
        return Ok(RenderOutput {
            image: tetcast::image::Image::new(0, 0),
            values: None,
            depth: None,
            stats: Default::default(),
            seconds: 0.0,
            sampler: None,
            walk_cache: Default::default(),
        });
    };
    rounds.finish()?;
    if !a.quiet {
        if let Some(w) = tetcast::render::empty_image_diagnosis(&t.out, scene, t.bounds, t.range) {
            crate::cli::note(format!("tetcast: warning: {w}"));
        }
    }
    if let (Some(d), Some(c)) = (&st_distance, &scene.st_contours) {
        if !c.style.levels.is_empty() {
            tetcast::render::st_contours::draw_contours(&mut t.out.image, d, &c.style)?;
        }
    }
    outputs.write(plan, scene, &t.out, st_distance.as_deref())?;
    Ok(t.out)
}

/// `--depth-in`, read; on rank 0 (`scene` given), of the image's size.
fn read_depth_in(a: &RenderArgs, scene: Option<&Scene>) -> Result<Option<DepthImage>> {
    let depth_in = a.depth_in.as_deref().map(DepthImage::read).transpose()?;
    if let (Some(d), Some(p), Some(scene)) = (&depth_in, &a.depth_in, scene) {
        if (d.width, d.height) != (scene.width(), scene.height()) {
            return Err(Error::parse(
                p,
                tetcast::Location::None,
                format!(
                    "--depth-in is {}x{} (width x height), the image is {}x{}",
                    d.width,
                    d.height,
                    scene.width(),
                    scene.height()
                ),
            ));
        }
    }
    Ok(depth_in)
}

/// Render the frame; `None` on the ranks other than 0 of a distributed render.
fn trace(
    a: &RenderArgs,
    data: Data,
    scene: &Scene,
    opts: &RenderOptions,
) -> Result<Option<Traced>> {
    let t = match data {
        Data::Grid(v) => Traced {
            out: render(v, scene, opts)?,
            bounds: v.geometry().bounds(),
            range: v.range(),
        },
        Data::Mesh(m) => Traced {
            out: render(m, scene, opts).map_err(|e| match e {
                // A field the mesh lacks (or of the wrong kind) is the scene's `field` key.
                Error::Field(msg) => Error::Scene {
                    path: a.scene.clone(),
                    location: tetcast::Location::JsonPath("field".into()),
                    message: format!("{}: {msg}", tetcast::text::show_path(&a.mesh)),
                },
                other => other,
            })?,
            bounds: m.bounds(),
            range: m
                .field(&scene.field)
                .ok()
                .and_then(|f| f.range(scene.component)),
        },
        Data::Distributed {
            comm,
            local,
            bounds,
            range,
        } => {
            let part = tetcast::distributed::Distributed { comm, local };
            let d = render(&part, scene, opts)?;
            if comm.rank() != 0 {
                return Ok(None);
            }
            Traced {
                out: distributed_output(a, scene, d, range)?,
                bounds,
                range,
            }
        }
    };
    Ok(Some(t))
}

/// Rank 0's image of a distributed render: the ranks' times printed with --stats; the
/// legend, axes and title drawn on it (of the transfer function fitted as the ranks fitted
/// it); the outline is not an occluder of the fragments.
fn distributed_output(
    a: &RenderArgs,
    scene: &Scene,
    d: tetcast::distributed::DistributedOutput,
    range: Option<(f64, f64)>,
) -> Result<RenderOutput> {
    if a.stats {
        let px = scene.width() as f64 * scene.height() as f64;
        for (r, t) in d.ranks.iter().enumerate() {
            outln!(
                "rank {r}: trace {:.3} s, exchange {:.3} s, composite {:.3} s, depth {:.3} s, gather {:.3} s, {} fragments ({:.1} bytes per pixel), {:.2} MB sent",
                t.trace_s,
                t.exchange_s,
                t.composite_s,
                t.depth_s,
                t.gather_s,
                t.fragments,
                t.fragments as f64 * tetcast::distributed::FRAGMENT_BYTES as f64 / px,
                t.bytes_sent as f64 / 1e6
            );
        }
    }
    let mut out = d.output.ok_or_else(|| {
        Error::Unsupported("rank 0 received no image from the distributed render".into())
    })?;
    if scene.figure.has_overlay() {
        let fitted = scene.fitted(range)?;
        let label = tetcast::render::overlay::field_label(&scene.field, scene.component, None);
        tetcast::render::overlay::apply(&mut out.image, &fitted, &label);
    }
    if scene.figure.outline.is_some() && !a.quiet {
        crate::cli::note("tetcast: note: a distributed render does not draw the outline".into());
    }
    Ok(out)
}
