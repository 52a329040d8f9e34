//! Occupancy: which macrocells the current classification makes visible. Rebuilt whenever
//! the transfer function changes, in O(1) per block through a prefix count over the table.

use rayon::prelude::*;

use super::Macrocells;
use crate::transfer::Lut;

/// One flag per macrocell: may anything in this block have non-zero opacity?
#[derive(Clone, Debug)]
pub struct Occupancy {
    /// Blocks per axis.
    pub blocks: [usize; 3],
    /// 1 for a visible block, 0 for an empty one, x fastest.
    pub flags: Vec<u8>,
}

/// What makes a block worth sampling.
#[derive(Clone, Copy, Debug)]
pub enum Visibility<'a> {
    /// Some value in the block's range has non-zero opacity in this table.
    Opacity(&'a Lut),
    /// The block's range contains this iso value.
    Iso(f32),
}

impl Occupancy {
    /// Marks each block of `cells` visible or empty under `visibility`.
    pub fn build(cells: &Macrocells, visibility: Visibility) -> Occupancy {
        let flags = match visibility {
            Visibility::Opacity(lut) => {
                // prefix[i] = number of entries below i with non-zero opacity: a value range
                // [lo, hi] is empty iff no entry between their table indices is visible.
                let entries = lut.entries();
                let mut prefix = Vec::with_capacity(entries.len() + 1);
                prefix.push(0u32);
                for e in entries {
                    prefix.push(prefix[prefix.len() - 1] + (e.w > 0.0) as u32);
                }
                cells
                    .min
                    .par_iter()
                    .zip(cells.max.par_iter())
                    .map(|(&lo, &hi)| {
                        if !(lo <= hi) {
                            return 0; // no finite value at all
                        }
                        let (a, b) = (lut.index_of(lo), lut.index_of(hi));
                        (prefix[b + 1] - prefix[a] > 0) as u8
                    })
                    .collect()
            }
            Visibility::Iso(iso) => cells
                .min
                .par_iter()
                .zip(cells.max.par_iter())
                .map(|(&lo, &hi)| (lo <= iso && iso <= hi) as u8)
                .collect(),
        };
        Occupancy {
            blocks: cells.blocks,
            flags,
        }
    }

    /// Is block (i, j, k) visible?
    #[inline(always)]
    pub fn get(&self, i: usize, j: usize, k: usize) -> bool {
        self.flags[i + self.blocks[0] * (j + self.blocks[1] * k)] != 0
    }

    /// Fraction of blocks that are visible.
    pub fn fill(&self) -> f64 {
        self.flags.iter().filter(|&&f| f != 0).count() as f64 / self.flags.len().max(1) as f64
    }
}
