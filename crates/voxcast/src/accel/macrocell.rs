//! Macrocells: a coarse grid of blocks, each holding the minimum and maximum value the
//! reconstruction can take inside it (content-based empty-space skipping [KW03]).

use rayon::prelude::*;

use crate::sample::Interpolation;
use crate::volume::Voxel;

/// Cells per block edge. 8³ cells: 2 floats per 512 voxels (< 0.4% of a float volume).
pub const BLOCK: usize = 8;

/// Per-block value bounds of a reconstructed field.
#[derive(Clone, Debug)]
pub struct Macrocells {
    /// Blocks per axis.
    pub blocks: [usize; 3],
    /// Lower bound of the field per block, x fastest.
    pub min: Vec<f32>,
    /// Upper bound of the field per block.
    pub max: Vec<f32>,
}

impl Macrocells {
    /// Bounds of the field that `interpolation` reconstructs from `data` (grid `dims`), per
    /// block of `BLOCK`³ cells. A block's cells reach one voxel beyond them (trilinear) and
    /// one more either side for the cubics; Catmull-Rom's negative weights can overshoot the
    /// voxel range, by at most (1.25³ − 1)/2 of it either side, which the bounds include. For
    /// `tricubic`, pass the B-spline coefficients: its weights are non-negative, so their
    /// range bounds the field. NaN voxels are ignored (they reconstruct as NaN, which
    /// classifies as the range's minimum; see `Lut::lookup`), the minimum of the range of
    /// the volume included in each block that holds one.
    pub fn build<T: Voxel>(
        data: &[T],
        dims: [usize; 3],
        interpolation: Interpolation,
    ) -> Macrocells {
        let reach = interpolation.footprint();
        let cells = [0, 1, 2].map(|a| dims[a].saturating_sub(1).max(1));
        let blocks = [0, 1, 2].map(|a| cells[a].div_ceil(BLOCK));
        let [bx, by, bz] = blocks;
        let index = |i: usize, j: usize, k: usize| i + dims[0] * (j + dims[1] * k);
        let bounds: Vec<(f32, f32)> = (0..bx * by * bz)
            .into_par_iter()
            .map(|b| {
                let c = [b % bx, (b / bx) % by, b / (bx * by)];
                let range = |a: usize| {
                    let lo = (c[a] * BLOCK).saturating_sub(reach);
                    let hi = ((c[a] + 1) * BLOCK + reach).min(dims[a] - 1);
                    lo..=hi
                };
                let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
                let mut nan = false;
                for k in range(2) {
                    for j in range(1) {
                        let row = index(0, j, k);
                        for v in &data[row + *range(0).start()..=row + *range(0).end()] {
                            let v = v.to_f32();
                            if v.is_nan() {
                                nan = true;
                            } else {
                                lo = lo.min(v);
                                hi = hi.max(v);
                            }
                        }
                    }
                }
                if nan {
                    lo = f32::NEG_INFINITY;
                }
                if interpolation == Interpolation::CatmullRom && hi > lo {
                    let over = 0.5 * (1.25f32.powi(3) - 1.0) * (hi - lo);
                    (lo - over, hi + over)
                } else {
                    (lo, hi)
                }
            })
            .collect();
        let (min, max) = bounds.into_iter().unzip();
        Macrocells { blocks, min, max }
    }

    /// Number of blocks.
    pub fn len(&self) -> usize {
        self.min.len()
    }

    /// True when there are no blocks (never, for a valid volume).
    pub fn is_empty(&self) -> bool {
        self.min.is_empty()
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.len() * 8
    }
}
