//! `tetcast scene INPUT [--scene PARTIAL.json] [scene flags] [-o scene.json]`: the complete
//! scene a `render` with the same arguments renders (the automatic scene, the partial scene
//! file over it, the flags over that).

use std::path::PathBuf;

use clap::Args;
use tetcast::io::output::Outputs;
use tetcast::scene::auto::View;

#[derive(Debug, Args)]
pub struct SceneArgs {
    /// Mesh, series or regular grid (as `render` takes).
    mesh: PathBuf,
    /// A partial (or complete) scene file: its keys replace the automatic scene's.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// The field (default: the file's active scalars, else the first point field that
    /// varies and is not a tag such as a partition id).
    #[arg(long, value_parser = super::parse_field)]
    field: Option<String>,
    /// Image size, e.g. 1024x768 (default 512x512).
    #[arg(long, value_parser = super::render::parse_size)]
    size: Option<(u32, u32)>,
    /// iso (three-quarter, the default), +x, -x, +y, -y, +z, -z.
    #[arg(long, value_parser = View::parse, allow_hyphen_values = true)]
    view: Option<View>,
    /// Colour map: a preset name or a ParaView colour-map .json.
    #[arg(long, value_parser = super::parse_colormap)]
    colormap: Option<String>,
    /// For files with several time steps: the step whose range is used (default the last).
    #[arg(long, value_name = "N")]
    time_step: Option<usize>,
    /// Write the scene to this file instead of standard output.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Replace the output even when it is a read-only file.
    #[arg(long)]
    force: bool,
    /// No notes.
    #[arg(short, long)]
    quiet: bool,
    #[command(flatten)]
    flags: super::scene_flags::SceneFlags,
}

pub fn run(a: SceneArgs) -> tetcast::Result<()> {
    // The data itself is kept to check the scene's field as a render would.
    let (data, grid, mesh) = if tetcast::io::grids::is_grid_path(&a.mesh) {
        let g = tetcast::io::grids::read_grid(&a.mesh)?;
        (
            tetcast::scene::auto::DataSummary::of_grid(&g),
            Some(g),
            None,
        )
    } else {
        let opts = tetcast::io::LoadOptions {
            time_step: a.time_step,
            ..Default::default()
        };
        let m = tetcast::io::load_mesh(&a.mesh, &opts)?;
        (
            tetcast::scene::auto::DataSummary::of_mesh(&m),
            None,
            Some(m),
        )
    };
    let file = a
        .scene
        .as_deref()
        .map(super::render::FileScene::read)
        .transpose()?;
    let choices = super::render::SceneChoices {
        flags: &a.flags,
        field: a.field.as_deref(),
        size: a.size,
        view: a.view,
        colormap: a.colormap.as_deref(),
    };
    // What is printed loads as a scene: it is the scene `render` renders.
    let (_, _, v) = super::render::layered_scene(file.as_ref(), &choices, &data, a.quiet).map_err(
        |e| match e {
            tetcast::Error::Field(m) => {
                tetcast::Error::Field(format!("{}: {m}", tetcast::text::show_path(&a.mesh)))
            }
            other => other,
        },
    )?;
    // A field the data lacks: the error `render` gives.
    let field = v.get("field").and_then(|f| f.as_str()).unwrap_or_default();
    let checked = match (&mesh, &grid) {
        (Some(m), _) if field != tetcast::mesh::CONSTANT_FIELD => m.field(field).map(|_| ()),
        (_, Some(g))
            if !(g.arrays.iter().any(|x| x.name == field)
                || (g.any_name && g.arrays.len() == 1)) =>
        {
            g.volume(field, tetcast::mesh::Component::Magnitude)
                .map(|_| ())
        }
        _ => Ok(()),
    };
    checked.map_err(|e| match e {
        tetcast::Error::Field(m) => tetcast::Error::Scene {
            path: file.as_ref().map(|f| f.path.clone()),
            location: tetcast::Location::JsonPath("field".into()),
            message: format!("{}: {m}", tetcast::text::show_path(&a.mesh)),
        },
        other => other,
    })?;
    let json = serde_json::to_string_pretty(&v)
        .map_err(|e| tetcast::Error::Unsupported(format!("cannot write the scene: {e}")))?;
    match &a.output {
        None => outln!("{json}"),
        Some(p) => {
            let mut outs = Outputs::new(a.force);
            for f in tetcast::io::input_files(&a.mesh) {
                outs.input(&f);
            }
            if let Some(f) = &file {
                outs.input(&f.path);
            }
            let id = outs.add(p)?;
            outs.write(id, format!("{json}\n").as_bytes())?;
            outs.commit()?;
        }
    }
    Ok(())
}
