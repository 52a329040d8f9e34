//! Acceleration structures (paper §3): what lets a ray skip what cannot be seen.
//!
//! [`Macrocells`] hold each block's value range (per volume and filter); [`Occupancy`] marks
//! the blocks the current transfer function makes visible (per transfer function, rebuilt in
//! milliseconds); [`SkipIntervals`] walks the block grid with a 3D DDA and hands the
//! integrators only the occupied stretches, on the same sample lattice, so skipping changes
//! no pixel.

mod dda;
mod macrocell;
mod occupancy;

pub use dda::SkipIntervals;
pub use macrocell::{Macrocells, BLOCK, SUB};
pub use occupancy::{Occupancy, Visibility};

#[cfg(test)]
mod tests;
