//! The `voxcast` command line as a library: [`run_from_args`] is the whole program, so the
//! binary (`src/main.rs`) and the Python package's `voxcast` script run the same code.

mod backend;
mod bench;
mod bricked;
mod classify;
mod clip_flags;
mod convert;
mod distributed;
mod generate;
mod histogram2d;
mod info;
mod input;
mod label_flags;
mod overrides;
mod presets;
mod progress;
mod render;
mod slice;
mod store;
mod view;

use std::ffi::OsString;
use std::path::Path;
use std::sync::Arc;

use anyhow::Result;
use clap::{Parser, Subcommand};
use voxcast::{Scene, Volume};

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
    /// Look at a volume live in the browser: a local server for an interactive page.
    View(view::Args),
    /// Write a test volume of any size as an OME-Zarr store.
    Generate(generate::Args),
    /// Fit materials and their mixtures to a volume's histogram; write each voxel's fractions.
    Classify(classify::Args),
    /// List the entries of a 3D Slicer presets.xml or a ParaView colour-map JSON.
    Presets(presets::Args),
}

/// Runs the command line on `args` (the program name first, as `std::env::args_os` gives it):
/// parses, runs the subcommand, prints its error; returns the process exit status (0 success,
/// 1 a failed command, 2 a usage error, as clap reports it). `--help` and `--version` print
/// and return 0. Signals are the caller's: the binary restores SIGPIPE's default first.
pub fn run_from_args<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // What `Cli::parse()` does, without ending the process: help and version to
            // stdout, usage errors to stderr, then clap's exit status.
            let _ = e.print();
            return u8::try_from(e.exit_code()).unwrap_or(2);
        }
    };
    let result = match cli.command {
        Command::Render(a) => render::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Info(a) => info::run(a),
        Command::Convert(a) => convert::run(a),
        Command::View(a) => view::run(a),
        Command::Generate(a) => generate::run(a),
        Command::Classify(a) => classify::run(a),
        Command::Presets(a) => presets::run(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("voxcast: error: {e:#}");
            1
        }
    }
}

/// Builds or reads the scene's volume.
pub(crate) fn load_volume(scene: &Scene) -> Result<Arc<Volume>> {
    let volume = scene.load_volume(&read_volume_file)?;
    Ok(Arc::new(volume))
}

/// Reads a store's full-resolution level into memory (within the default memory budget).
pub(crate) fn load_store_level(path: &Path) -> voxcast::Result<Volume> {
    let budget =
        store::memory_budget(None).map_err(|e| voxcast::Error::file(path, e.to_string()))?;
    store::read_level(path, 0, budget)
}

/// Reads a volume file (every format of `voxcast-io`), printing its warnings.
pub(crate) fn read_volume_file(path: &Path) -> voxcast::Result<Volume> {
    if voxcast_zarr::is_store(path) {
        return load_store_level(path);
    }
    let file = voxcast_io::read(path, &voxcast_io::ReadOptions::default())?;
    for w in &file.warnings {
        eprintln!("voxcast: warning: {}: {w}", path.display());
    }
    Ok(file.volume)
}
