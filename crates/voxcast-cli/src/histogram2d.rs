//! `voxcast info --histogram2d OUT.png`: the value × gradient-magnitude histogram on a log
//! scale, the plot 2D transfer-function primitives are placed on.

use std::path::Path;

use anyhow::{Context, Result};
use voxcast::histogram2d::JointHistogram;
use voxcast::scene::Scene;
use voxcast::transfer::Table2d;
use voxcast::Volume;

/// Bins per axis of the plot (the resolution of a 2D transfer function's table).
pub const BINS: usize = 256;

/// Writes `volume`'s joint histogram to `out` as a grey PNG (value across, gradient
/// magnitude up, ln(1 + count) scaled to the largest), atomically; returns the histogram.
/// With a scene whose transfer function has `two_d`, its table is drawn over the plot in
/// colour (RGB PNG).
pub fn write(volume: &Volume, out: &Path, scene: Option<&Scene>) -> Result<JointHistogram> {
    let hist = JointHistogram::of(volume, BINS, BINS);
    let spec = scene.and_then(|s| s.transfer_function.two_d.as_ref().map(|t| (s, t)));
    let written = match spec {
        Some((scene, spec)) => {
            let tf = scene.transfer_function.resolve()?;
            let h = volume.grid().voxel_length();
            // Opacity per unit distance: the table as the scene states it, uncorrected.
            let table = Table2d::new(spec, &tf, volume.range(), h, 1.0, || hist.max_gradient);
            hist.write_overlay_png(out, &table)
        }
        None => hist.write_png(out),
    };
    written.with_context(|| format!("--histogram2d {}", out.display()))?;
    Ok(hist)
}
