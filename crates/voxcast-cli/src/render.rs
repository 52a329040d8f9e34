//! `voxcast render`: one frame of a scene to a PNG.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};

use crate::backend::{self, AnyRenderer};
use crate::overrides::Overrides;
use crate::progress::TileProgress;

/// Arguments of `voxcast render`.
#[derive(clap::Args)]
pub struct Args {
    /// A volume file or DICOM/slice folder (rendered with defaults chosen from its data), or a
    /// scene file (JSON).
    pub scene: Option<PathBuf>,
    /// Render the built-in Marschner–Lobb demo.
    #[arg(long)]
    pub demo: bool,
    /// Output PNG (default: <input name>.png in the current directory).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Render threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Write the effective scene (after overrides) as JSON.
    #[arg(long, value_name = "FILE")]
    pub save_scene: Option<PathBuf>,
    #[command(flatten)]
    pub overrides: Overrides,
    #[command(flatten)]
    pub bricks: crate::bricked::BrickArgs,
    #[command(flatten)]
    pub distributed: crate::distributed::DistributedArgs,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| crate::input::default_output(args.scene.as_deref()));
    if args.distributed.distributed {
        return crate::distributed::render(&args, &output);
    }
    let path = args.scene.as_deref();
    let (scene, mut renderer) =
        match crate::bricked::open(path, &args.bricks, &args.overrides, args.threads)? {
            Some(b) => (b.scene, AnyRenderer::Cpu(b.renderer)),
            None => {
                let opened = crate::input::open(path, args.demo, &args.overrides)?;
                let (scene, volume) = (opened.scene, opened.volume);
                if opened.kind == crate::input::Kind::Volume
                    && crate::slice::is_single_slice(&volume)
                {
                    return crate::slice::write(&volume, &output);
                }
                let renderer = backend::open(&scene, volume, args.threads)?;
                (scene, renderer)
            }
        };
    let bar = TileProgress::new("rendering");
    let frame = renderer.render(Some(&|done, total| bar.update(done, total)))?;
    bar.finish();
    let background = scene
        .image
        .composite_background
        .then(|| scene.image.background.map(|c| c as f32));
    frame
        .image
        .write_png(&output, background)
        .with_context(|| format!("writing {}", output.display()))?;
    if let Some(path) = &args.save_scene {
        let json = scene.to_json();
        voxcast::image::write_atomically(path, |w| w.write_all(json.as_bytes()))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    eprintln!(
        "voxcast: wrote {} ({}×{}, {} samples, {:.0} ms)",
        output.display(),
        frame.image.width,
        frame.image.height,
        frame.samples,
        start.elapsed().as_secs_f64() * 1e3
    );
    Ok(())
}
