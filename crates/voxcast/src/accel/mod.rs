//! Acceleration structures (paper §3): what lets a ray skip what cannot be seen.
//!
//! [`Macrocells`] hold each block's value range (per volume and filter); [`Occupancy`] marks
//! the blocks the current transfer function makes visible (per transfer function, rebuilt in
//! milliseconds); [`SkipIntervals`] walks the block grid with a 3D DDA and hands the
//! integrators only the occupied stretches, on the same sample lattice, so skipping changes
//! no pixel. [`ParcBoxes`] and [`DepthBounds`] are PARC's per-pixel first and last depths of
//! the visible blocks (per frame). [`Pyramid`] and [`PyramidClass`] are the mean/min/max
//! pyramids and their classification, for the lossy techniques of [DH92]. [`ExtremeBounds`]
//! lets MIP and MinIP pass over the blocks that cannot change a ray's pixel.

mod cell_mask;
mod dda;
mod extremes;
mod macrocell;
mod occupancy;
mod parc;
mod pyramid;

pub use cell_mask::CellMask;
pub use dda::SkipIntervals;
pub use extremes::ExtremeBounds;
pub use macrocell::{Macrocells, BLOCK, SUB};
pub use occupancy::{Occupancy, Visibility};
pub use parc::{DepthBounds, ParcBoxes};
pub use pyramid::{Level, Pyramid, PyramidClass, RangeTable, MAX_LEVELS};

#[cfg(test)]
mod lossy_tests;
#[cfg(test)]
mod tests;
