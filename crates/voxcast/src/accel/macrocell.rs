//! Macrocells: a coarse grid of blocks, each holding the minimum and maximum value the
//! reconstruction can take inside it (content-based empty-space skipping [KW03]).

use rayon::prelude::*;

use crate::sample::Interpolation;
use crate::volume::Voxel;

/// Cells per block edge. 8³ cells: 2 floats per 512 voxels (< 0.4% of a float volume).
pub const BLOCK: usize = 8;

/// Cells per sub-block edge: each block splits into 2×2×2 sub-blocks of 4³ cells, whose bounds
/// (two 16-bit codes each, 4 bytes per 64 voxels: 6.25% of an 8-bit volume) let a ray skip the
/// empty parts of a visible block without the DDA steps of a uniformly finer grid.
pub const SUB: usize = BLOCK / 2;

/// Per-block value bounds of a reconstructed field.
#[derive(Clone, Debug)]
pub struct Macrocells {
    /// Blocks per axis.
    pub blocks: [usize; 3],
    /// Lower bound of the field per block, x fastest.
    pub min: Vec<f32>,
    /// Upper bound of the field per block.
    pub max: Vec<f32>,
    /// Sub-block bounds, eight per block (sub-block sx + 2·sy + 4·sz of block b at 8b + s),
    /// coded onto 16 bits outward (see [`Macrocells::sub_bounds`]); `lo > hi` marks a sub-block
    /// with no cells (past the grid's end). Empty: no sub-block level.
    pub sub: Vec<[u16; 2]>,
    /// The value interval `[offset, offset + 65535·unit]` the sub-block codes span.
    pub sub_code: (f64, f64),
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
        // Bounds of each sub-block's voxels (reaching `reach` beyond its cells); a block's
        // voxels are the union of its sub-blocks', so its bounds are theirs combined.
        let subs: Vec<[(f32, f32); 8]> = (0..bx * by * bz)
            .into_par_iter()
            .map(|b| {
                let c = [b % bx, (b / bx) % by, b / (bx * by)];
                std::array::from_fn(|s| {
                    let sc = [s & 1, (s >> 1) & 1, s >> 2];
                    let first = |a: usize| c[a] * BLOCK + sc[a] * SUB;
                    if (0..3).any(|a| first(a) >= cells[a]) {
                        return (f32::INFINITY, f32::NEG_INFINITY); // past the grid
                    }
                    let range = |a: usize| {
                        let lo = first(a).saturating_sub(reach);
                        let hi = (first(a) + SUB + reach).min(dims[a] - 1);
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
                    widen(interpolation, lo, hi)
                })
            })
            .collect();
        let (min, max) = subs
            .iter()
            .map(|s| {
                s.iter()
                    .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &(a, b)| {
                        (lo.min(a), hi.max(b))
                    })
            })
            .unzip();
        // Code the sub-block bounds onto 16 bits over the finite range they span, rounding
        // outward: decoded bounds contain the true ones, so skipping stays lossless.
        let finite = subs.iter().flatten().filter(|(lo, hi)| lo <= hi);
        let lo = finite
            .clone()
            .map(|b| b.0)
            .filter(|v| v.is_finite())
            .fold(f64::INFINITY, |m, v| m.min(v as f64));
        let hi = finite
            .map(|b| b.1)
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, |m, v| m.max(v as f64));
        let (offset, unit) = if lo <= hi {
            (lo, ((hi - lo) / 65535.0).max(f64::MIN_POSITIVE))
        } else {
            (0.0, 1.0)
        };
        let code = |v: f32, up: bool| -> u16 {
            let x = (v as f64 - offset) / unit;
            let x = if up { x.ceil() } else { x.floor() };
            x.clamp(0.0, 65535.0) as u16 // NaN never reaches here; ±∞ clamp to the ends
        };
        let sub = subs
            .iter()
            .flatten()
            .map(|&(lo, hi)| {
                if lo <= hi {
                    [code(lo, false), code(hi, true)]
                } else {
                    [u16::MAX, 0]
                }
            })
            .collect();
        Macrocells {
            blocks,
            min,
            max,
            sub,
            sub_code: (offset, unit),
        }
    }

    /// Decoded bounds of sub-block `s` of block `b`, containing the true ones; `None` for a
    /// sub-block with no cells.
    #[inline]
    pub fn sub_bounds(&self, b: usize, s: usize) -> Option<(f32, f32)> {
        let [lo, hi] = self.sub[8 * b + s];
        if lo > hi {
            return None;
        }
        let (offset, unit) = self.sub_code;
        // Widen by a few ulps of f32 so the rounding to f32 cannot move a bound inward.
        let decode = |c: u16, dir: f64| {
            let v = offset + c as f64 * unit;
            (v + dir * (v.abs() * 1e-6 + unit * 1e-3)) as f32
        };
        let lo = if lo == 0 {
            f32::NEG_INFINITY
        } else {
            decode(lo, -1.0)
        };
        let hi = if hi == u16::MAX {
            f32::INFINITY
        } else {
            decode(hi, 1.0)
        };
        Some((lo, hi))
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
        self.len() * 8 + self.sub.len() * 4
    }
}

/// Bounds of the field over voxels spanning `[lo, hi]`: Catmull-Rom's negative weights can
/// overshoot by (1.25³ − 1)/2 of the span either side; the other filters stay inside.
fn widen(interpolation: Interpolation, lo: f32, hi: f32) -> (f32, f32) {
    if interpolation == Interpolation::CatmullRom && hi > lo {
        let over = 0.5 * (1.25f32.powi(3) - 1.0) * (hi - lo);
        (lo - over, hi + over)
    } else {
        (lo, hi)
    }
}
