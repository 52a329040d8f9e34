//! The value histogram of a volume: equal bins over its finite range, with the percentiles and
//! the background/foreground split that automatic transfer functions and window/level need.
//!
//! One pass over the voxels, no copy of them: a 512³ volume costs its bins (a few KiB), not a
//! sorted copy of 128 M values. Percentiles are therefore exact to one bin, which is what
//! windowing needs (4096 bins: 1/4096 of the range).

use crate::volume::{ValueRange, Volume, Voxel};
use crate::with_voxels;

/// Bins used by [`Histogram::of`] (fine enough for percentiles to within 1/4096 of the range).
pub const DEFAULT_BINS: usize = 4096;

/// Counts of a volume's finite values in equal bins over `range`.
#[derive(Clone, Debug, PartialEq)]
pub struct Histogram {
    /// The finite value range the bins cover (bin `i` starts at `min + i × width`).
    pub range: ValueRange,
    /// Voxel counts per bin.
    pub counts: Vec<u64>,
}

impl Histogram {
    /// The histogram of `volume` in [`DEFAULT_BINS`] bins over its value range.
    pub fn of(volume: &Volume) -> Histogram {
        Histogram::with_bins(volume, DEFAULT_BINS)
    }

    /// The histogram of `volume` in `bins` equal bins (at least one) over its value range.
    /// Non-finite voxels are not counted.
    pub fn with_bins(volume: &Volume, bins: usize) -> Histogram {
        let bins = bins.max(1);
        let range = volume.range();
        let mut counts = vec![0u64; bins];
        let span = range.max - range.min;
        // A constant volume puts everything in bin 0.
        let scale = if span > 0.0 { bins as f64 / span } else { 0.0 };
        let last = bins - 1;
        with_voxels!(volume.data(), |v| {
            for x in v {
                let x = Voxel::to_f64(*x);
                if x.is_finite() {
                    // `as usize` saturates, so values at max (and rounding above it) land in
                    // the last bin.
                    let b = ((x - range.min) * scale) as usize;
                    counts[b.min(last)] += 1;
                }
            }
        });
        Histogram { range, counts }
    }

    /// The number of values counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The width of one bin in data units.
    pub fn bin_width(&self) -> f64 {
        (self.range.max - self.range.min) / self.counts.len() as f64
    }

    /// The data value at the start of bin `i`.
    pub fn bin_start(&self, i: usize) -> f64 {
        self.range.min + i as f64 * self.bin_width()
    }

    /// The value below which a fraction `q` (0..1) of the counted values lie, interpolated
    /// within its bin (so exact to one bin width). The range's min for an empty histogram.
    pub fn percentile(&self, q: f64) -> f64 {
        self.percentile_above(q, 0)
    }

    /// Like [`percentile`](Self::percentile), over the values in bins `first..` only (to take
    /// percentiles of the foreground above a threshold).
    pub fn percentile_above(&self, q: f64, first: usize) -> f64 {
        let counts = &self.counts[first.min(self.counts.len())..];
        let total: u64 = counts.iter().sum();
        if total == 0 {
            return self.bin_start(first.min(self.counts.len()));
        }
        let target = q.clamp(0.0, 1.0) * total as f64;
        let mut below = 0.0;
        for (i, &c) in counts.iter().enumerate() {
            let c = c as f64;
            if c > 0.0 && below + c >= target {
                let within = ((target - below) / c).clamp(0.0, 1.0);
                return self.bin_start(first + i) + within * self.bin_width();
            }
            below += c;
        }
        self.range.max
    }

    /// The bin at which Otsu's method splits the values into two classes (background below,
    /// foreground from it on): the split that maximizes the between-class variance.
    /// `None` when the values do not form two classes (fewer than two occupied bins).
    pub fn otsu_bin(&self) -> Option<usize> {
        let total = self.total() as f64;
        let weighted: f64 = self
            .counts
            .iter()
            .enumerate()
            .map(|(i, &c)| i as f64 * c as f64)
            .sum();
        let (mut w0, mut sum0) = (0.0, 0.0);
        let mut best: Option<(usize, f64)> = None;
        for (i, &c) in self.counts.iter().enumerate().take(self.counts.len() - 1) {
            w0 += c as f64;
            sum0 += i as f64 * c as f64;
            let w1 = total - w0;
            if w0 == 0.0 || w1 == 0.0 {
                continue;
            }
            let (m0, m1) = (sum0 / w0, (weighted - sum0) / w1);
            let between = w0 * w1 * (m0 - m1) * (m0 - m1);
            if best.is_none_or(|(_, b)| between > b) {
                best = Some((i + 1, between));
            }
        }
        best.map(|(bin, _)| bin)
    }

    /// The bin where the background ends: Otsu's split moved down to the deepest point of the
    /// valley between the background's peak and it. Otsu alone cuts into a foreground that is
    /// broad (a uniform spread of tissue values) because that raises the between-class
    /// variance; the valley of the smoothed histogram is where the classes really part.
    /// `None` as for [`otsu_bin`](Self::otsu_bin).
    pub fn background_bin(&self) -> Option<usize> {
        let split = self.otsu_bin()?;
        let peak = (0..split).max_by_key(|&i| self.counts[i]).unwrap_or(0);
        // A box filter 1/128 of the range wide keeps noise from making false valleys.
        let half = (self.counts.len() / 256).max(1);
        let smoothed = |i: usize| -> u64 {
            let (lo, hi) = (
                i.saturating_sub(half),
                (i + half).min(self.counts.len() - 1),
            );
            self.counts[lo..=hi].iter().sum()
        };
        // The last lowest point (the valley's foreground side: the background's tail stays
        // hidden).
        let mut best = (split, smoothed(split));
        for i in (peak + 1..split).rev() {
            let s = smoothed(i);
            if s < best.1 {
                best = (i, s);
            }
        }
        Some(best.0)
    }

    /// The histogram merged down to `bins` bins (each the sum of consecutive fine bins), for
    /// plots and for sending to a viewer.
    pub fn coarsened(&self, bins: usize) -> Vec<u64> {
        let bins = bins.clamp(1, self.counts.len());
        let mut out = vec![0u64; bins];
        for (i, &c) in self.counts.iter().enumerate() {
            out[i * bins / self.counts.len()] += c;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::{Grid, Volume};

    fn volume(values: Vec<f32>) -> Volume {
        let grid = Grid::new([values.len(), 1, 1], [1.0; 3], [0.0; 3]).unwrap();
        Volume::from_vec(grid, values).unwrap()
    }

    #[test]
    fn percentiles_of_a_uniform_ramp_are_its_quantiles() {
        // 0, 1, …, 9999: the q-quantile is q × 9999 to within a bin (9999 / 4096 ≈ 2.4).
        let h = Histogram::of(&volume((0..10_000).map(|i| i as f32).collect()));
        assert_eq!(h.total(), 10_000);
        for q in [0.0, 0.01, 0.25, 0.5, 0.9, 0.995, 1.0] {
            let p = h.percentile(q);
            assert!((p - q * 9999.0).abs() <= h.bin_width() + 1e-9, "q {q}: {p}");
        }
    }

    #[test]
    fn non_finite_values_are_not_counted() {
        let h = Histogram::with_bins(&volume(vec![0.0, f32::NAN, 1.0, f32::INFINITY, 2.0]), 4);
        assert_eq!(h.total(), 3);
        assert_eq!(h.range.min, 0.0);
        assert_eq!(h.range.max, 2.0);
        assert_eq!(h.counts, vec![1, 0, 1, 1]);
    }

    #[test]
    fn otsu_splits_two_clusters_between_them() {
        // Background at 0..10 (90 %), foreground at 100..120 (10 %).
        let mut v: Vec<f32> = (0..9000).map(|i| (i % 10) as f32).collect();
        v.extend((0..1000).map(|i| 100.0 + (i % 20) as f32));
        let h = Histogram::with_bins(&volume(v), 256);
        let split = h.bin_start(h.otsu_bin().expect("two classes"));
        assert!(split > 9.0 && split <= 100.0, "split at {split}");
        // The foreground's percentiles lie in the foreground.
        let p50 = h.percentile_above(0.5, h.otsu_bin().unwrap());
        assert!((100.0..=120.0).contains(&p50), "{p50}");
    }

    #[test]
    fn the_background_ends_in_the_valley_not_inside_a_broad_foreground() {
        // Background 0..30 (60 %), a broad uniform foreground 200..900 (40 %): Otsu's split
        // falls inside the foreground; the valley is below it.
        let mut v: Vec<f32> = (0..6000).map(|i| (i % 30) as f32).collect();
        v.extend((0..4000).map(|i| 200.0 + (i % 700) as f32));
        let h = Histogram::of(&volume(v));
        let otsu = h.bin_start(h.otsu_bin().unwrap());
        let background = h.bin_start(h.background_bin().unwrap());
        assert!(otsu > 200.0, "Otsu alone cuts the foreground at {otsu}");
        assert!(
            (30.0..=200.0).contains(&background),
            "valley at {background}"
        );
    }

    #[test]
    fn a_constant_volume_has_no_split() {
        let h = Histogram::with_bins(&volume(vec![3.0; 100]), 16);
        assert_eq!(h.counts[0], 100);
        assert_eq!(h.otsu_bin(), None);
        assert_eq!(h.percentile(0.5), 3.0);
    }

    #[test]
    fn coarsening_keeps_the_total() {
        let h = Histogram::of(&volume((0..1000).map(|i| (i * i) as f32).collect()));
        let c = h.coarsened(64);
        assert_eq!(c.len(), 64);
        assert_eq!(c.iter().sum::<u64>(), 1000);
    }
}
