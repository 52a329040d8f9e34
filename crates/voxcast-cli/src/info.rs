//! `voxcast info`: what a volume is — dims, spacing, type, orientation, value range, a coarse
//! histogram, memory — for a volume file or a scene's volume.

use std::path::{Path, PathBuf};

use anyhow::Result;
use serde_json::json;
use voxcast::{with_voxels, Volume};

use crate::overrides::Overrides;

/// Arguments of `voxcast info`.
#[derive(clap::Args)]
pub struct Args {
    /// A volume file, or a scene file (`.json`).
    pub path: Option<PathBuf>,
    /// Describe the demo scene's volume.
    #[arg(long)]
    pub demo: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Also write the value × gradient-magnitude histogram (log scale, 256²) to this PNG.
    #[arg(long, value_name = "OUT.png")]
    pub histogram2d: Option<PathBuf>,
}

/// Counts of the finite values in `bins` equal bins over the value range.
fn histogram(volume: &Volume, bins: usize) -> Vec<u64> {
    let r = volume.range();
    let span = r.span();
    let mut counts = vec![0u64; bins];
    with_voxels!(volume.data(), |v| {
        for x in v {
            let x = voxcast::volume::Voxel::to_f64(*x);
            if x.is_finite() {
                let b = (((x - r.min) / span) * bins as f64) as usize;
                counts[b.min(bins - 1)] += 1;
            }
        }
    });
    counts
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    if let Some(p) = args.path.as_deref().filter(|p| voxcast_zarr::is_store(p)) {
        if args.histogram2d.is_some() {
            anyhow::bail!("--histogram2d reads a volume file or a scene, not an OME-Zarr store (convert a level first)");
        }
        return crate::store::info(p, args.json);
    }
    let kind = crate::input::kind(args.path.as_deref(), args.demo)?;
    // A scene's 2D transfer function is drawn over its --histogram2d.
    let mut scene_for_plot = None;
    let (volume, source, format, orientation, affine, warnings, modality) = if kind
        != crate::input::Kind::Volume
    {
        let opened = crate::input::open(args.path.as_deref(), args.demo, &Overrides::default())?;
        let (scene, volume) = (opened.scene, opened.volume);
        scene_for_plot = Some(scene.clone());
        let g = *volume.grid();
        let affine = voxcast_io::affine_lps(&g);
        let orientation = voxcast_io::orientation_words(&g);
        (
            volume,
            scene.volume.source.clone(),
            "scene".to_string(),
            orientation,
            affine,
            Vec::new(),
            None,
        )
    } else {
        let path: &Path = args
            .path
            .as_deref()
            .ok_or_else(|| anyhow::anyhow!("give a volume file, a scene file, or --demo"))?;
        let file = voxcast_io::read(path, &voxcast_io::ReadOptions::default())?;
        let (orientation, affine) = (file.orientation(), file.affine_lps());
        (
            std::sync::Arc::new(file.volume),
            path.display().to_string(),
            file.format.name().to_string(),
            orientation,
            affine,
            file.warnings,
            file.modality,
        )
    };
    let g = volume.grid();
    let r = volume.range();
    let mean = voxcast::volume::mean(&volume);
    let hist = histogram(&volume, 16);
    let joint = match &args.histogram2d {
        Some(out) => Some(crate::histogram2d::write(
            &volume,
            out,
            scene_for_plot.as_ref(),
        )?),
        None => None,
    };
    if let (Some(j), false) = (&joint, args.json) {
        println!(
            "histogram2d: {}×{} bins, value {}..{} across, gradient magnitude 0..{} up \
             (data units per world unit; 0..{} in normalized units per voxel, \
             transfer_function.two_d's for space normalized)",
            j.value_bins,
            j.gradient_bins,
            j.values.min,
            j.values.max,
            j.max_gradient,
            j.max_gradient * g.voxel_length() / r.span()
        );
    }
    // Channels 1.. of a multi-channel file: each one's range (the histogram is channel 0's).
    let channels: Vec<_> = volume
        .extra_channels()
        .iter()
        .map(|c| json!({"min": c.range().min, "max": c.range().max, "bytes": c.bytes()}))
        .collect();
    if args.json {
        let doc = json!({
            "source": source,
            "format": format,
            "modality": modality,
            "dims": g.dims,
            "spacing": g.spacing,
            "origin": g.origin,
            "dtype": volume.data().voxel_type().numpy_name(),
            "affine_lps": affine,
            "orientation": orientation,
            "min": r.min,
            "max": r.max,
            "mean": mean,
            "histogram": hist,
            "histogram2d_max_gradient": joint.as_ref().map(|j| j.max_gradient),
            "bytes": volume.bytes(),
            "channels": channels,
            "non_finite": volume.non_finite_count(),
            "warnings": warnings,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!("source:      {source} ({format})");
    println!("dims:        {} × {} × {}", g.dims[0], g.dims[1], g.dims[2]);
    println!(
        "spacing:     {} × {} × {}",
        g.spacing[0], g.spacing[1], g.spacing[2]
    );
    println!("origin:      {:?} (LPS)", g.origin);
    println!("orientation: {orientation}");
    if let Some(m) = &modality {
        println!("modality:    {m}");
    }
    println!("type:        {}", volume.data().voxel_type());
    println!("range:       {} .. {} (mean {mean:.6})", r.min, r.max);
    if volume.channel_count() > 1 {
        println!(
            "channels:    {} (the range and histogram are channel 0's)",
            volume.channel_count()
        );
        for (i, c) in volume.extra_channels().iter().enumerate() {
            println!(
                "  channel {}: {} .. {}",
                i + 1,
                c.range().min,
                c.range().max
            );
        }
    }
    if volume.non_finite_count() > 0 {
        println!("non-finite:  {} voxels", volume.non_finite_count());
    }
    let bytes = volume.bytes() * volume.channel_count();
    println!(
        "memory:      {bytes} bytes ({:.1} MiB, {} per voxel)",
        bytes as f64 / (1 << 20) as f64,
        volume.data().voxel_type().size() * volume.channel_count()
    );
    let peak = *hist.iter().max().unwrap_or(&1).max(&1);
    println!("histogram:");
    for (i, c) in hist.iter().enumerate() {
        let lo = r.min + r.span() * i as f64 / hist.len() as f64;
        println!(
            "  {lo:>12.4} {:<40} {c}",
            "#".repeat((c * 40 / peak) as usize)
        );
    }
    for w in warnings {
        println!("warning:     {w}");
    }
    Ok(())
}
