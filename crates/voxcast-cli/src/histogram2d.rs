//! `voxcast info --histogram2d OUT.png`: the value × gradient-magnitude histogram on a log
//! scale, the plot 2D transfer-function primitives are placed on.

use std::path::Path;

use anyhow::{Context, Result};
use voxcast::histogram2d::JointHistogram;
use voxcast::Volume;

/// Bins per axis of the plot (the resolution of a 2D transfer function's table).
pub const BINS: usize = 256;

/// Writes `volume`'s joint histogram to `out` as a grey PNG (value across, gradient
/// magnitude up, ln(1 + count) scaled to the largest), atomically; returns the histogram.
pub fn write(volume: &Volume, out: &Path) -> Result<JointHistogram> {
    let hist = JointHistogram::of(volume, BINS, BINS);
    hist.write_png(out)
        .with_context(|| format!("--histogram2d {}", out.display()))?;
    Ok(hist)
}
