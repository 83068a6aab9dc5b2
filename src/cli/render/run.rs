//! The one frame loop: every frame of the plan posed by its source, rendered, written; the
//! frames kept for the animation written last.

use std::io::IsTerminal;
use std::sync::Mutex;

use tetcast::distributed::Communicator;
use tetcast::Result;

use super::animation::Kept;
use super::frame::{render_frame, StTracker};
use super::plan::{Counting, Plan, What};
use super::source::{Source, Steps, Still};

/// Render and write every frame of `plan` (`world`: the ranks of a distributed render).
pub(super) fn run(plan: &Plan, world: Option<&dyn Communicator>) -> Result<()> {
    let root = world.is_none_or(|w| w.rank() == 0);
    let dirs = super::write::prepare(plan, root)?;
    match &plan.what {
        What::Still => render_frames(plan, &mut Still::load(plan, world)?)?,
        What::Series { series, steps } => {
            render_frames(plan, &mut Steps::new(plan, series, steps)?)?
        }
    }
    dirs.keep();
    Ok(())
}

/// Every frame of `source`, in turn; then the animation.
fn render_frames(plan: &Plan, source: &mut impl Source) -> Result<()> {
    let n = plan.frames.len();
    let progress = Progress::new(plan.args.quiet);
    let tiles = |done: u64, total: u64| progress.set(done, total, "tiles");
    let tiles = (plan.counting == Counting::Tiles).then_some(&tiles as &(dyn Fn(u64, u64) + Sync));
    let mut kept = Kept::new(plan.animation.as_ref(), n);
    if let Some((w, h)) = source.size() {
        kept.start(w, h)?;
    }
    let mut last = None;
    let series = matches!(plan.what, What::Series { .. });
    let mut st: Option<StTracker> = None;
    for (k, paths) in plan.frames.iter().enumerate() {
        if let Some(unit) = plan.counting.unit() {
            progress.set(k as u64, n as u64, unit);
        }
        let (data, scene) = source.frame(k)?;
        kept.start(scene.width(), scene.height())?;
        if k == 0 && scene.st_contours.is_some() && !series && !plan.args.quiet {
            crate::cli::note(
                "tetcast: note: the scene's st_contours compares the steps of a series; one step is rendered here, so no contours are drawn".into(),
            );
        }
        if st.is_none()
            && series
            && (plan.args.st_contours.is_some() || scene.st_contours.is_some())
        {
            st = Some(StTracker::default());
        }
        let out = render_frame(plan, data, &scene, paths, tiles, st.as_mut())?;
        kept.push(&out.image, scene.background);
        source.rendered(k, &out);
        last = Some(out);
    }
    progress.finish();
    if let Some((anim, frames)) = kept.finish() {
        super::write::write_animation(plan, anim, frames)?;
    }
    source.finish(last.as_ref());
    Ok(())
}

/// The progress bar over tiles (one frame), frames or steps, on a terminal only.
struct Progress {
    bar: Mutex<Option<indicatif::ProgressBar>>,
    show: bool,
}

impl Progress {
    fn new(quiet: bool) -> Progress {
        Progress {
            bar: Mutex::new(None),
            show: !quiet && std::io::stderr().is_terminal(),
        }
    }
    fn set(&self, done: u64, total: u64, what: &str) {
        if !self.show {
            return;
        }
        if let Ok(mut b) = self.bar.lock() {
            let pb = b.get_or_insert_with(|| {
                let pb = indicatif::ProgressBar::new(total);
                let t = format!("{{bar:40}} {{pos}}/{{len}} {what} {{elapsed}}/{{duration}}");
                pb.set_style(
                    indicatif::ProgressStyle::with_template(&t)
                        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                pb
            });
            pb.set_position(done);
        }
    }
    fn finish(&self) {
        if let Ok(mut b) = self.bar.lock() {
            if let Some(pb) = b.take() {
                pb.finish_and_clear();
            }
        }
    }
}
