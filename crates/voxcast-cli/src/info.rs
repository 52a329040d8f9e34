//! `voxcast info`: what a scene's volume is — dims, spacing, type, value range, memory.

use std::path::PathBuf;

use anyhow::Result;
use serde_json::json;

use crate::overrides::Overrides;

/// Arguments of `voxcast info`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene file (JSON).
    pub scene: Option<PathBuf>,
    /// Describe the demo scene's volume.
    #[arg(long)]
    pub demo: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let scene = crate::load_scene(args.scene.as_deref(), args.demo, &Overrides::default())?;
    let volume = crate::load_volume(&scene)?;
    let g = volume.grid();
    let r = volume.range();
    let mean = voxcast::volume::mean(&volume);
    let (lo, hi) = g.bounds();
    if args.json {
        let doc = json!({
            "dims": g.dims,
            "spacing": g.spacing,
            "origin": g.origin,
            "dtype": volume.data().voxel_type().numpy_name(),
            "min": r.min,
            "max": r.max,
            "mean": mean,
            "bytes": volume.bytes(),
            "non_finite": volume.non_finite_count(),
            "bounds": [lo.to_array(), hi.to_array()],
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("source:   {}", scene.volume.source);
        println!("dims:     {} × {} × {}", g.dims[0], g.dims[1], g.dims[2]);
        println!(
            "spacing:  {} × {} × {}",
            g.spacing[0], g.spacing[1], g.spacing[2]
        );
        println!("origin:   {:?}", g.origin);
        println!("bounds:   {:?} .. {:?}", lo.to_array(), hi.to_array());
        println!("type:     {}", volume.data().voxel_type());
        println!("range:    {} .. {} (mean {mean:.6})", r.min, r.max);
        if volume.non_finite_count() > 0 {
            println!("non-finite voxels: {}", volume.non_finite_count());
        }
        println!(
            "memory:   {} bytes ({:.1} MiB, {} per voxel)",
            volume.bytes(),
            volume.bytes() as f64 / (1 << 20) as f64,
            volume.data().voxel_type().size()
        );
    }
    Ok(())
}
