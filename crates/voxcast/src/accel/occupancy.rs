//! Occupancy: which macrocells the current classification makes visible. Rebuilt whenever
//! the transfer function changes, in O(1) per block through a prefix count over the table.

use rayon::prelude::*;

use super::{CellMask, Macrocells};
use crate::transfer::Lut;

/// One flag per macrocell: may anything in this block have non-zero opacity?
#[derive(Clone, Debug)]
pub struct Occupancy {
    /// Blocks per axis.
    pub blocks: [usize; 3],
    /// 1 for a visible block, 0 for an empty one, x fastest.
    pub flags: Vec<u8>,
    /// Proximity clouds [CS94]: per block, the Chebyshev distance (in blocks, capped at 255)
    /// to the nearest visible block; empty without proximity clouds.
    pub distances: Vec<u8>,
    /// Per block, bit sx + 2·sy + 4·sz set when that sub-block is visible (see
    /// [`super::SUB`]); empty: no sub-block level (every sub-block of a visible block counts).
    pub masks: Vec<u8>,
    /// The sub-block bits packets test at each step (see [`CellMask`]);
    /// `None` until [`Occupancy::with_cell_mask`].
    pub cell_mask: Option<CellMask>,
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
        // prefix[i] = number of entries below i with non-zero opacity: a value range [lo, hi]
        // is empty iff no entry between their table indices is visible.
        let prefix: Vec<u32> = match visibility {
            Visibility::Opacity(lut) => std::iter::once(0)
                .chain(lut.entries().iter().scan(0u32, |n, e| {
                    *n += (e.w > 0.0) as u32;
                    Some(*n)
                }))
                .collect(),
            Visibility::Iso(_) => Vec::new(),
        };
        let visible = |lo: f32, hi: f32| -> bool {
            match visibility {
                Visibility::Opacity(lut) => {
                    if !(lo <= hi) {
                        return false; // no finite value at all
                    }
                    let (a, b) = (lut.index_of(lo), lut.index_of(hi));
                    prefix[b + 1] - prefix[a] > 0
                }
                Visibility::Iso(iso) => lo <= iso && iso <= hi,
            }
        };
        let (flags, masks): (Vec<u8>, Vec<u8>) = (0..cells.len())
            .into_par_iter()
            .map(|b| {
                if !visible(cells.min[b], cells.max[b]) {
                    return (0, 0);
                }
                if cells.sub.is_empty() {
                    return (1, 0xff);
                }
                let mask = (0..8)
                    .filter(|&s| {
                        cells
                            .sub_bounds(b, s)
                            .is_some_and(|(lo, hi)| visible(lo, hi))
                    })
                    .fold(0u8, |m, s| m | 1 << s);
                ((mask != 0) as u8, mask)
            })
            .unzip();
        Occupancy {
            blocks: cells.blocks,
            flags,
            distances: Vec::new(),
            masks: if cells.sub.is_empty() {
                Vec::new()
            } else {
                masks
            },
            cell_mask: None,
        }
    }

    /// Adds the sub-block bits of [`CellMask`] for a grid of `dims` points.
    pub fn with_cell_mask(mut self, dims: [usize; 3]) -> Occupancy {
        self.cell_mask = Some(CellMask::build(&self, dims));
        self
    }

    /// Adds the distance map of proximity clouds: a chessboard distance transform over the
    /// block grid (two raster passes of a 3×3×3 unit chamfer, exact for L∞).
    pub fn with_distances(mut self) -> Occupancy {
        let [bx, by, bz] = self.blocks;
        let mut d: Vec<u8> = self
            .flags
            .iter()
            .map(|&f| if f != 0 { 0 } else { 255 })
            .collect();
        let idx = |i: usize, j: usize, k: usize| i + bx * (j + by * k);
        let pass = |d: &mut Vec<u8>, forward: bool| {
            for kk in 0..bz {
                for jj in 0..by {
                    for ii in 0..bx {
                        let (i, j, k) = if forward {
                            (ii, jj, kk)
                        } else {
                            (bx - 1 - ii, by - 1 - jj, bz - 1 - kk)
                        };
                        let mut best = d[idx(i, j, k)];
                        if best == 0 {
                            continue;
                        }
                        for dk in -1i64..=1 {
                            for dj in -1i64..=1 {
                                for di in -1i64..=1 {
                                    let (ni, nj, nk) =
                                        (i as i64 + di, j as i64 + dj, k as i64 + dk);
                                    if ni < 0
                                        || nj < 0
                                        || nk < 0
                                        || ni >= bx as i64
                                        || nj >= by as i64
                                        || nk >= bz as i64
                                    {
                                        continue;
                                    }
                                    best = best.min(
                                        d[idx(ni as usize, nj as usize, nk as usize)]
                                            .saturating_add(1),
                                    );
                                }
                            }
                        }
                        d[idx(i, j, k)] = best;
                    }
                }
            }
        };
        pass(&mut d, true);
        pass(&mut d, false);
        self.distances = d;
        self
    }

    /// The proximity-cloud distance of block (i, j, k): 0 when visible, 1 without a map.
    #[inline(always)]
    pub fn distance(&self, i: usize, j: usize, k: usize) -> u8 {
        if self.distances.is_empty() {
            1
        } else {
            self.distances[i + self.blocks[0] * (j + self.blocks[1] * k)]
        }
    }

    /// The visible sub-blocks of block (i, j, k) (bit sx + 2·sy + 4·sz); all eight without a
    /// sub-block level.
    #[inline(always)]
    pub fn mask(&self, i: usize, j: usize, k: usize) -> u8 {
        if self.masks.is_empty() {
            0xff
        } else {
            self.masks[i + self.blocks[0] * (j + self.blocks[1] * k)]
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
