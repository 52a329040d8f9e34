//! The volume's value histogram, drawn (log scale) behind the transfer-function editor.

use voxcast::histogram::Histogram;
use voxcast::Volume;

/// Bins of the histogram.
pub const BINS: usize = 256;

/// Counts of the finite values in `BINS` equal bins over the volume's range, with the range
/// (the engine's [`Histogram`], one pass over the voxels).
pub fn histogram(volume: &Volume) -> (f64, f64, Vec<u64>) {
    let h = Histogram::with_bins(volume, BINS);
    (h.range.min, h.range.max, h.counts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxcast::{Grid, Volume};

    #[test]
    fn a_ramp_fills_the_bins_evenly_and_the_ends_land_in_the_end_bins() {
        let dims = [256, 2, 2];
        let values: Vec<f32> = (0..256 * 4).map(|i| (i % 256) as f32).collect();
        let grid = Grid::new(dims, [1.0; 3], [0.0; 3]).unwrap();
        let v = Volume::from_vec(grid, values).unwrap();
        let (lo, hi, counts) = histogram(&v);
        assert_eq!((lo, hi), (0.0, 255.0));
        assert_eq!(counts.iter().sum::<u64>(), 1024);
        assert!(counts.iter().all(|&c| c == 4), "{counts:?}");
    }
}
