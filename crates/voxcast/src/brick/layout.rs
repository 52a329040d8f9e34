//! Where the bricks lie: the brick grid over a level's cells, each brick's owned cells and
//! the voxel box (owned cells plus apron) it holds.

use crate::error::{Error, Result};
use crate::sample::Interpolation;

/// Extra voxels read beyond the apron for `tricubic`, whose B-spline coefficients come from a
/// recursive (IIR) prefilter over the whole line: the filter's pole is z = √3 − 2, so a
/// brick prefiltered over its box widened by 12 voxels has coefficients within
/// |z|¹² ≈ 1.4·10⁻⁷ of the whole-volume ones (relative to the data's range).
pub const PREFILTER_MARGIN: usize = 12;

/// A brick grid: bricks of `size`³ cells over a level of `dims` grid points.
///
/// Brick b along an axis owns the cells `[b·size, (b+1)·size)` (a cell is the interval
/// between grid points i and i + 1; there are n − 1 of them) and holds the grid points
/// `[b·size − apron, (b+1)·size + apron)`, cut at the level's faces. A sample belongs to the
/// brick owning its (clamped) cell, so every brick is sampled only where its apron covers the
/// filter's footprint and the gradient's one-voxel reach: apron 2 for nearest and trilinear
/// (cells c − 1 ..= c + 2), 3 for the cubic filters (c − 2 ..= c + 3).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BrickLayout {
    /// Grid points per axis of the level.
    pub dims: [usize; 3],
    /// Owned cells per brick edge (a power of two).
    pub size: usize,
    /// log2(size).
    pub shift: u32,
    /// Ghost voxels on each side.
    pub apron: usize,
    /// Bricks per axis.
    pub grid: [usize; 3],
}

impl BrickLayout {
    /// The layout of a level of `dims` in bricks of `size` cells for `filter`.
    pub fn new(dims: [usize; 3], size: usize, filter: Interpolation) -> Result<BrickLayout> {
        if !size.is_power_of_two() || !(8..=512).contains(&size) {
            return Err(Error::invalid(
                "brick size",
                format!("{size} is not a power of two between 8 and 512"),
            ));
        }
        if dims.iter().any(|&n| n < 2 || n > 1 << 24) {
            return Err(Error::invalid(
                "volume",
                format!("{dims:?}: every axis needs 2 to 2^24 grid points"),
            ));
        }
        let grid = dims.map(|n| (n - 1).div_ceil(size));
        if grid.iter().map(|&g| g as u128).product::<u128>() > u32::MAX as u128 / 2 {
            return Err(Error::invalid(
                "brick size",
                format!("{grid:?} bricks of {size}³ is more than a frame can index"),
            ));
        }
        Ok(BrickLayout {
            dims,
            size,
            shift: size.trailing_zeros(),
            apron: apron(filter),
            grid,
        })
    }

    /// Number of bricks.
    pub fn count(&self) -> usize {
        self.grid.iter().product()
    }

    /// Linear index of brick (x, y, z).
    #[inline(always)]
    pub fn index(&self, b: [usize; 3]) -> usize {
        b[0] + self.grid[0] * (b[1] + self.grid[1] * b[2])
    }

    /// Brick (x, y, z) of linear index `i`.
    pub fn coords(&self, i: usize) -> [usize; 3] {
        let (gx, gy) = (self.grid[0], self.grid[1]);
        [i % gx, (i / gx) % gy, i / (gx * gy)]
    }

    /// The grid points `[lo, hi)` that brick `b` holds: its owned cells' corners plus the
    /// apron, cut at the level's faces.
    pub fn voxel_box(&self, b: [usize; 3]) -> ([usize; 3], [usize; 3]) {
        self.widened_box(b, self.apron)
    }

    /// The grid points of brick `b` widened by `margin` instead of the apron.
    pub fn widened_box(&self, b: [usize; 3], margin: usize) -> ([usize; 3], [usize; 3]) {
        let lo = [0, 1, 2].map(|a| (b[a] << self.shift).saturating_sub(margin));
        let hi = [0, 1, 2].map(|a| (((b[a] + 1) << self.shift) + margin).min(self.dims[a]));
        (lo, hi)
    }

    /// Bytes of one full brick's voxels (f32) — the largest a brick can take.
    pub fn brick_bytes(&self) -> usize {
        (self.size + 2 * self.apron).pow(3) * 4
    }
}

/// The apron a filter needs (see [`BrickLayout`]).
pub fn apron(filter: Interpolation) -> usize {
    2 + filter.footprint()
}
