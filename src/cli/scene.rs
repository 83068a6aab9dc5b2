//! `tetcast scene INPUT [--field F] [--size WxH] [--view V] [--colormap NAME] [-o scene.json]`

use std::path::PathBuf;

use clap::Args;
use tetcast::io::output::Outputs;
use tetcast::scene::auto::View;

#[derive(Debug, Args)]
pub struct SceneArgs {
    /// Mesh, series or regular grid (as `render` takes).
    mesh: PathBuf,
    /// The field (default: the first point field, else the first cell field).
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
}

pub fn run(a: SceneArgs) -> tetcast::Result<()> {
    let data = if tetcast::io::grids::is_grid_path(&a.mesh) {
        tetcast::scene::auto::DataSummary::of_grid(&tetcast::io::grids::read_grid(&a.mesh)?)
    } else {
        let opts = tetcast::io::LoadOptions {
            time_step: a.time_step,
            ..Default::default()
        };
        tetcast::scene::auto::DataSummary::of_mesh(&tetcast::io::load_mesh(&a.mesh, &opts)?)
    };
    let opts = tetcast::scene::auto::AutoOptions {
        field: a.field.clone(),
        size: a.size,
        view: a.view.unwrap_or_default(),
        colormap: a
            .colormap
            .as_deref()
            .map(tetcast::scene::auto::ColormapChoice::parse),
    };
    let json = tetcast::scene::auto::default_scene_json(&data, &opts).map_err(|e| match e {
        tetcast::Error::Field(m) => {
            tetcast::Error::Field(format!("{}: {m}", tetcast::text::show_path(&a.mesh)))
        }
        other => other,
    })?;
    // What is printed must load as a scene.
    tetcast::scene::Scene::from_json_str(&json)?;
    match &a.output {
        None => outln!("{json}"),
        Some(p) => {
            let mut outs = Outputs::new(a.force);
            for f in tetcast::io::input_files(&a.mesh) {
                outs.input(&f);
            }
            let id = outs.add(p)?;
            outs.write(id, format!("{json}\n").as_bytes())?;
            outs.commit()?;
        }
    }
    Ok(())
}
