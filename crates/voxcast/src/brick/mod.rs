//! Bricked volumes: data beyond memory. A level's voxels are cut into bricks of B³ owned
//! cells with an apron of ghost voxels ([`BrickLayout`]), read on demand from a
//! [`BrickSource`] (a store level, or an in-memory volume) into a [`BrickCache`] held to a
//! hard byte budget, and sampled through a [`BrickedField`]: a [`crate::sample::Field`] over
//! the frame's resident bricks that reconstructs every sample from the brick owning its cell,
//! bit for bit as the in-memory field does (see `field.rs` for the arithmetic).

mod cache;
mod field;
mod intervals;
mod layout;
mod lod_field;
mod source;

pub use cache::{BrickCache, BrickKey, CacheStats, Snapshot};
pub use field::BrickedField;
pub use intervals::BrickIntervals;
pub use layout::{BrickLayout, PREFILTER_MARGIN};
pub use lod_field::{LevelMap, LodField};
pub use source::{BrickSource, DecodeStats, VolumeSource};

#[cfg(test)]
mod tests;
