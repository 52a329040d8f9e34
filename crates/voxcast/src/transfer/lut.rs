//! The classification table: the transfer function sampled over the data range, with opacity
//! corrected for the sample step, stored opacity-weighted (Rα, Gα, Bα, α).
//!
//! Lookups take the nearest of 4096 entries: the value error is at most half an entry
//! (1/8190 of the data range), below what an 8-bit image shows, and it saves the
//! interpolation that otherwise costs a sixth of the renderer's inner loop.

use glam::Vec4;

use super::{correct_opacity, TransferFunction};
use crate::volume::ValueRange;

/// Entries of a table (64 KiB of `Vec4`: it stays in the first-level cache's reach).
const ENTRIES: usize = 4096;

/// An entry of a [`Lut`] (of any: all have the same length), as [`Lut::indices8`] finds it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LutIndex(u32);

/// A lookup table from data value to opacity-weighted colour (nearest entry).
#[derive(Clone, Debug)]
pub struct Lut {
    table: Vec<Vec4>,
    lo: f32,
    scale: f32,
    last: f32,
}

impl Lut {
    /// Samples `tf` over `range` with opacity corrected for segments `ratio` times the
    /// transfer function's unit distance (ratio = 1: uncorrected, as MIP shows it).
    pub fn new(tf: &TransferFunction, range: ValueRange, ratio: f32) -> Lut {
        Lut::from_fn(range, |v| {
            let a = correct_opacity(tf.opacity_at(v, range) as f32, ratio);
            let c = tf.color_at(v, range);
            Vec4::new(c[0] as f32 * a, c[1] as f32 * a, c[2] as f32 * a, a)
        })
    }

    /// A table over `range` whose entry at data value `v` is `entry(v)` (opacity-weighted
    /// colour), at the values every table samples.
    pub fn from_fn(range: ValueRange, entry: impl Fn(f64) -> Vec4) -> Lut {
        let n = ENTRIES;
        let step = Lut::step_for(range);
        let table = (0..n).map(|i| entry(range.min + i as f64 * step)).collect();
        Lut {
            table,
            lo: range.min as f32,
            scale: (1.0 / step) as f32,
            last: (n - 1) as f32,
        }
    }

    /// The data-value distance between neighbouring entries of a table over `range`.
    pub fn step_for(range: ValueRange) -> f64 {
        let span = range.max - range.min;
        if span > 0.0 {
            span / (ENTRIES - 1) as f64
        } else {
            1.0
        }
    }

    /// The opacity-weighted colour at data value `v` (NaN reads as the range's minimum).
    #[inline(always)]
    pub fn lookup(&self, v: f32) -> Vec4 {
        // clamp_fast maps NaN to 0, so a NaN value lands on entry 0.
        let x = crate::sample::clamp_fast((v - self.lo) * self.scale, 0.0, self.last);
        // SAFETY: x is finite and in [0, len − 1], so x + 0.5 truncates (rounds x) to an index
        // in [0, len − 1]: the conversion is defined and the read in bounds.
        unsafe {
            let i = (x + 0.5).to_int_unchecked::<u32>() as usize;
            *self.table.get_unchecked(i)
        }
    }

    /// The entries `lookup` reads for eight values (SSE2 on x86_64, the same arithmetic).
    #[inline(always)]
    pub fn indices8(&self, v: &[f32; 8]) -> [LutIndex; 8] {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::*;
            // SAFETY: SSE2 is part of x86_64; the loads and the store are unaligned ones on
            // eight-float arrays. max(x, 0) gives 0 for NaN, as clamp_fast does, so every lane
            // is finite in [0, last] before the truncation.
            unsafe {
                let (lo, scale) = (_mm_set1_ps(self.lo), _mm_set1_ps(self.scale));
                let (last, half) = (_mm_set1_ps(self.last), _mm_set1_ps(0.5));
                let one = |p: *const f32| {
                    let x = _mm_mul_ps(_mm_sub_ps(_mm_loadu_ps(p), lo), scale);
                    let x = _mm_min_ps(_mm_max_ps(x, _mm_setzero_ps()), last);
                    _mm_cvttps_epi32(_mm_add_ps(x, half))
                };
                let mut out = [0u32; 8];
                let o = out.as_mut_ptr() as *mut __m128i;
                _mm_storeu_si128(o, one(v.as_ptr()));
                _mm_storeu_si128(o.add(1), one(v.as_ptr().add(4)));
                out.map(LutIndex)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            v.map(|x| LutIndex(self.index_of(x) as u32))
        }
    }

    /// The entry an index from [`Lut::indices8`] names: `entry(indices8(v)[i])` is
    /// `lookup(v[i])`.
    #[inline(always)]
    pub fn entry(&self, i: LutIndex) -> Vec4 {
        debug_assert!((i.0 as usize) < self.table.len());
        // SAFETY: a LutIndex is made only by `indices8`, in [0, ENTRIES − 1], and every
        // table has ENTRIES entries.
        unsafe { *self.table.get_unchecked(i.0 as usize) }
    }

    /// The entries `lookup` reads for eight values in the lanes of `v`, as four lanes of
    /// (Rα, Gα, Bα, α): [`Lut::indices8`]'s arithmetic, then one load per lane and a transpose.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) unsafe fn lookup_lanes(
        &self,
        v: std::arch::x86_64::__m256,
    ) -> [std::arch::x86_64::__m256; 4] {
        use std::arch::x86_64::*;
        let x = _mm256_mul_ps(
            _mm256_sub_ps(v, _mm256_set1_ps(self.lo)),
            _mm256_set1_ps(self.scale),
        );
        let x = _mm256_min_ps(
            _mm256_max_ps(x, _mm256_setzero_ps()),
            _mm256_set1_ps(self.last),
        );
        let i = _mm256_cvttps_epi32(_mm256_add_ps(x, _mm256_set1_ps(0.5)));
        let mut at = [0u32; 8];
        _mm256_storeu_si256(at.as_mut_ptr() as *mut __m256i, i);
        // Each lane's whole entry in one load, then a transpose: fewer loads and micro-ops
        // than four gathers of one channel each.
        let p = self.table.as_ptr() as *const f32;
        // SAFETY: the clamp keeps every index in [0, len − 1], so each entry read (four
        // floats from 4i) is inside the table.
        let entry = |lane: usize| _mm_loadu_ps(p.add(4 * at[lane] as usize));
        // Lanes (j, j + 4) side by side: [R G B A | R G B A].
        let pair = |j: usize| _mm256_set_m128(entry(j + 4), entry(j));
        let (e0, e1, e2, e3) = (pair(0), pair(1), pair(2), pair(3));
        // A 4×4 transpose in each half.
        let t0 = _mm256_unpacklo_ps(e0, e1); // R0 R1 G0 G1 | R4 R5 G4 G5
        let t1 = _mm256_unpackhi_ps(e0, e1); // B0 B1 A0 A1 | B4 B5 A4 A5
        let t2 = _mm256_unpacklo_ps(e2, e3); // R2 R3 G2 G3 | R6 R7 G6 G7
        let t3 = _mm256_unpackhi_ps(e2, e3); // B2 B3 A2 A3 | B6 B7 A6 A7
        const LOW: i32 = 0b01_00_01_00; // (0, 1 | 0, 1)
        const HIGH: i32 = 0b11_10_11_10; // (2, 3 | 2, 3)
        [
            _mm256_shuffle_ps::<LOW>(t0, t2),
            _mm256_shuffle_ps::<HIGH>(t0, t2),
            _mm256_shuffle_ps::<LOW>(t1, t3),
            _mm256_shuffle_ps::<HIGH>(t1, t3),
        ]
    }

    /// The entry `lookup(v)` reads (for range queries over the table).
    #[inline]
    pub fn index_of(&self, v: f32) -> usize {
        let x = crate::sample::clamp_fast((v - self.lo) * self.scale, 0.0, self.last);
        (x + 0.5) as usize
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

    /// The value of entry 0 and entries per value unit: entry i holds value lo + i / scale
    /// (what a GPU shader needs to index the same table).
    pub fn domain(&self) -> (f32, f32) {
        (self.lo, self.scale)
    }
}
