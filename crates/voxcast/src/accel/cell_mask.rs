//! The finest level of empty-space skipping: one bit per 4³ sub-block, tested per sample.
//!
//! The DDA ([`super::SkipIntervals`]) pays per block it visits; a packet of eight rays
//! (`integrate::packet`) walks each of its rays only between the first and last occupied
//! blocks the DDA finds and leaves the empty space between to this map: before
//! reconstructing a step, it asks which of its rays' positions lie in a sub-block whose
//! bounds are visible under the transfer function. A sample in an invisible sub-block
//! classifies to zero opacity and zero (opacity-weighted) colour, and compositing it is an
//! exact no-op, so a step none of whose samples is visible is dropped without changing a
//! pixel. Each position is judged by the cell it is reconstructed from (the same clamp and
//! truncation), whose voxels the sub-block's bounds cover. The map is 1 bit per 64 cells
//! (32 KiB for a 256³ volume), small enough to stay in the first-level cache.

use glam::Vec3A;

use super::{Occupancy, BLOCK, SUB};

/// Visibility of every sub-block, one bit each, x fastest.
#[derive(Clone, Debug)]
pub struct CellMask {
    /// Sub-blocks per axis (twice the blocks; the last may lie past the grid's cells).
    pub subs: [u32; 3],
    /// Bit `i & 31` of word `i >> 5` for sub-block `i = sx + subs[0]·(sy + subs[1]·sz)`.
    pub bits: Vec<u32>,
    /// The largest position per axis whose cell index is n − 2 (the reconstruction's clamp,
    /// `cell_limit`), so a sample is looked up in the cell it is reconstructed from.
    pub limit: Vec3A,
    /// The eight-lane test may run (AVX2, not turned off, sub-block indices within i32).
    vector: bool,
}

impl CellMask {
    /// The sub-block bits of `occupancy` (a block without a sub-block level lends its flag
    /// to all eight of its sub-blocks) for a grid of `dims` points.
    pub fn build(occupancy: &Occupancy, dims: [usize; 3]) -> CellMask {
        let blocks = occupancy.blocks;
        let subs = blocks.map(|b| (b * (BLOCK / SUB)) as u32);
        let count = subs.iter().map(|&s| s as usize).product::<usize>();
        let mut bits = vec![0u32; count.div_ceil(32)];
        for bk in 0..blocks[2] {
            for bj in 0..blocks[1] {
                for bi in 0..blocks[0] {
                    if !occupancy.get(bi, bj, bk) {
                        continue;
                    }
                    let mask = occupancy.mask(bi, bj, bk);
                    for s in (0..8).filter(|s| mask >> s & 1 != 0) {
                        let (sx, sy, sz) =
                            (2 * bi + (s & 1), 2 * bj + (s >> 1 & 1), 2 * bk + (s >> 2));
                        let i = sx + subs[0] as usize * (sy + subs[1] as usize * sz);
                        bits[i >> 5] |= 1 << (i & 31);
                    }
                }
            }
        }
        CellMask {
            subs,
            bits,
            limit: crate::sample::cell_limit(dims),
            vector: count < i32::MAX as usize && crate::sample::simd_enabled(),
        }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.bits.len() * 4
    }

    /// Is the sub-block of the cell holding position `p` visible?
    #[inline(always)]
    pub fn visible(&self, p: Vec3A) -> bool {
        let ([i, j, k], _) = crate::sample::cells(p, self.limit);
        let sub = |c: u32| (c as usize) / SUB;
        let [nx, ny, _] = self.subs.map(|s| s as usize);
        // `cells` clamps every index onto the grid, whose sub-blocks `subs` covers.
        let index = sub(i) + nx * (sub(j) + ny * sub(k));
        self.bits[index >> 5] >> (index & 31) & 1 != 0
    }

    /// Which of eight positions (lane i of `p[a]` is coordinate a of position i) lie in a
    /// visible sub-block: bit i set for position i.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) unsafe fn lanes(&self, p: [std::arch::x86_64::__m256; 3]) -> u32 {
        use std::arch::x86_64::*;
        if !self.vector {
            return self.lanes_one_at_a_time(p);
        }
        let zero = _mm256_setzero_ps();
        // As the reconstruction: clamp (max first, so NaN lands on 0), truncate; then the
        // sub-block of the cell.
        let axis = |p: __m256, limit: f32| {
            let q = _mm256_min_ps(_mm256_max_ps(p, zero), _mm256_set1_ps(limit));
            _mm256_srli_epi32::<2>(_mm256_cvttps_epi32(q))
        };
        const _: () = assert!(SUB == 4, "`lanes` shifts by log2(SUB) = 2");
        let sx = axis(p[0], self.limit.x);
        let sy = axis(p[1], self.limit.y);
        let sz = axis(p[2], self.limit.z);
        let index = _mm256_add_epi32(
            sx,
            _mm256_mullo_epi32(
                _mm256_set1_epi32(self.subs[0] as i32),
                _mm256_add_epi32(
                    sy,
                    _mm256_mullo_epi32(_mm256_set1_epi32(self.subs[1] as i32), sz),
                ),
            ),
        );
        // SAFETY: the clamp keeps every index inside the grid's sub-blocks, whose bits `bits`
        // holds (`build` sized it from `subs`).
        let words = _mm256_i32gather_epi32::<4>(
            self.bits.as_ptr() as *const i32,
            _mm256_srli_epi32::<5>(index),
        );
        let bit = _mm256_srlv_epi32(words, _mm256_and_si256(index, _mm256_set1_epi32(31)));
        _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_slli_epi32::<31>(bit))) as u32
    }

    /// [`CellMask::lanes`] position by position: sub-block indices past i32, or the vector
    /// path turned off. Kept out of line so that `lanes` stays small enough to inline.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[cold]
    #[inline(never)]
    unsafe fn lanes_one_at_a_time(&self, p: [std::arch::x86_64::__m256; 3]) -> u32 {
        let at = crate::sample::lane_positions(p);
        (0..8)
            .filter(|&i| self.visible(at[i]))
            .fold(0, |m, i| m | 1 << i)
    }
}
