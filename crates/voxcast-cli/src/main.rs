//! `voxcast`: render, benchmark and inspect volume scenes from the command line.

mod backend;
mod bench;
mod convert;
mod generate;
mod info;
mod overrides;
mod progress;
mod render;
mod store;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use voxcast::{Scene, Volume};

use crate::overrides::Overrides;

/// Direct volume rendering by ray casting.
#[derive(Parser)]
#[command(name = "voxcast", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (or the built-in demo) to a PNG.
    Render(render::Args),
    /// Time frames of a scene after a warm-up.
    Bench(bench::Args),
    /// Describe a volume file or a scene's volume: dims, spacing, type, orientation, values.
    Info(info::Args),
    /// Convert a volume file to NRRD, NIfTI, NumPy or an OME-Zarr pyramid (chosen by the
    /// output's extension), or export a level of a Zarr store.
    Convert(convert::Args),
    /// Write a test volume of any size as an OME-Zarr store.
    Generate(generate::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(a) => render::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Info(a) => info::run(a),
        Command::Convert(a) => convert::run(a),
        Command::Generate(a) => generate::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("voxcast: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Reads a scene file, or the demo scene, and applies the command line's overrides.
pub(crate) fn load_scene(path: Option<&Path>, demo: bool, overrides: &Overrides) -> Result<Scene> {
    let mut scene = match (path, demo) {
        (Some(_), true) => anyhow::bail!("give either a scene file or --demo, not both"),
        (Some(p), false) => Scene::load(p)?,
        (None, true) => Scene::demo(),
        (None, false) => anyhow::bail!("no scene: give a scene file (see bench/scenes/) or --demo"),
    };
    overrides.apply(&mut scene)?;
    scene
        .validate()
        .context("after the command-line overrides")?;
    Ok(scene)
}

/// Builds or reads the scene's volume.
pub(crate) fn load_volume(scene: &Scene) -> Result<Arc<Volume>> {
    let volume = scene.load_volume(&read_volume_file)?;
    Ok(Arc::new(volume))
}

/// Reads a volume file (every format of `voxcast-io`), printing its warnings.
fn read_volume_file(path: &Path) -> voxcast::Result<Volume> {
    if voxcast_zarr::is_store(path) {
        // A store renders from its full-resolution level, held in memory.
        let budget =
            store::memory_budget(None).map_err(|e| voxcast::Error::file(path, e.to_string()))?;
        return store::read_level(path, 0, budget);
    }
    let file = voxcast_io::read(path, &voxcast_io::ReadOptions::default())?;
    for w in &file.warnings {
        eprintln!("voxcast: warning: {}: {w}", path.display());
    }
    Ok(file.volume)
}

/// A path for a default output next to nothing: `<scene stem>.png` in the current directory.
pub(crate) fn default_output(scene: Option<&Path>) -> PathBuf {
    let stem = scene
        .and_then(|p| p.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "demo".into());
    PathBuf::from(format!("{stem}.png"))
}
