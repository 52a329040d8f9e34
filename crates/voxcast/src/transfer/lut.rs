//! The classification table: the transfer function sampled over the data range, with opacity
//! corrected for the sample step, stored opacity-weighted (Rα, Gα, Bα, α).

use glam::Vec4;

use super::{correct_opacity, TransferFunction};
use crate::volume::{ValueRange, VoxelType};

/// Entries of a table over a float or wide-integer range.
const ENTRIES: usize = 4096;

/// A lookup table from data value to opacity-weighted colour, linearly interpolated.
#[derive(Clone, Debug)]
pub struct Lut {
    table: Vec<Vec4>,
    lo: f32,
    scale: f32,
    last: f32,
}

impl Lut {
    /// Samples `tf` over `range` with opacity corrected for segments `ratio` times the
    /// transfer function's unit distance (ratio = 1: uncorrected, as MIP shows it). Integer
    /// data with at most 4096 distinct values gets one entry per value, so the table is exact
    /// at every voxel value.
    pub fn new(tf: &TransferFunction, range: ValueRange, voxel_type: VoxelType, ratio: f32) -> Lut {
        let integer = !matches!(voxel_type, VoxelType::F32 | VoxelType::F64);
        let span = range.max - range.min;
        let n = if integer && span < ENTRIES as f64 { span as usize + 1 } else { ENTRIES };
        let n = n.max(2);
        let step = if span > 0.0 { span / (n - 1) as f64 } else { 1.0 };
        let table = (0..n)
            .map(|i| {
                let v = range.min + i as f64 * step;
                let a = correct_opacity(tf.opacity_at(v, range) as f32, ratio);
                let c = tf.color_at(v, range);
                Vec4::new(c[0] as f32 * a, c[1] as f32 * a, c[2] as f32 * a, a)
            })
            .collect();
        Lut { table, lo: range.min as f32, scale: (1.0 / step) as f32, last: (n - 1) as f32 }
    }

    /// The opacity-weighted colour at data value `v` (NaN reads as the range's minimum).
    #[inline(always)]
    pub fn lookup(&self, v: f32) -> Vec4 {
        // max/min drop NaN, so a NaN value lands on entry 0.
        let x = ((v - self.lo) * self.scale).max(0.0).min(self.last);
        // SAFETY: x is finite and in [0, len − 1] after max/min, so truncation is defined.
        let i = (unsafe { x.to_int_unchecked::<u32>() } as usize).min(self.table.len() - 2);
        let f = x - i as f32;
        // SAFETY: i ≤ len − 2, so i and i + 1 are in range.
        let (a, b) = unsafe { (*self.table.get_unchecked(i), *self.table.get_unchecked(i + 1)) };
        a + (b - a) * f
    }

    /// Entries of the table.
    pub fn len(&self) -> usize {
        self.table.len()
    }

    /// Always false: a table has at least two entries.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The raw entries (for GPU upload and acceleration structures).
    pub fn entries(&self) -> &[Vec4] {
        &self.table
    }

    /// Data value of entry `i`.
    pub fn value_of(&self, i: usize) -> f32 {
        self.lo + i as f32 / self.scale
    }
}
