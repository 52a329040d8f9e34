//! Chunked, multi-resolution volumes for voxcast: OME-Zarr multiscale images (NGFF 0.4 on
//! Zarr v2, NGFF 0.5 on Zarr v3 with the sharding codec; blosc, zstd and gzip chunks) and
//! plain Zarr arrays, read and written through the `zarrs` crate.
//!
//! [`Store::open`] reads only metadata, checking every level (shape, chunk size, type and
//! agreement between levels) before anything is decoded; [`Level::read_region`] reads any
//! box chunk by chunk, missing chunks as the fill value, and every error names the store and
//! the chunk. [`StoreWriter`] writes a pyramid in bounded memory (mean or label-mode
//! downsampling by 2), [`generate`] writes test volumes of any size, and [`Summary`] keeps
//! the per-brick min/max of each level so that empty bricks are known without decoding.
//! See `docs/formats.md` (OME-Zarr) for the conventions.

mod bricks;
mod chunk_cache;
mod downsample;
mod ingest;
pub mod metadata;
pub mod multiscales;
mod read;
mod signal;
mod store;
mod summary;
mod write;

pub use bricks::LevelSource;
pub use downsample::{downsample, Reduction};
pub use ingest::{write_volume, Written};
pub use read::StoreVoxel;
pub use signal::{generate, Generated, Signal};
pub use store::{is_store, Level, Store, StoreKind};
pub use summary::{min_max, Summary};
pub use write::{level_dims, Compression, Levels, Ngff, StoreWriter, WriteOptions};

/// Parses a store's metadata documents as [`Store::open`] does, without any file: the group
/// attributes (`.zattrs`, or `zarr.json`'s `attributes`) and one array document. For the fuzz
/// harness: any input gives `Ok` or an error, never a panic.
pub fn parse_metadata(attrs: &[u8], array: &[u8]) -> Result<(), String> {
    if let Ok(v) = serde_json::from_slice::<serde_json::Value>(attrs) {
        multiscales::parse(&v)?;
    }
    if let Ok(v) = serde_json::from_slice::<serde_json::Value>(array) {
        let info = metadata::parse_array(&v)?;
        store::zarrs_metadata(&info).map_err(|e| e.to_string())?;
    }
    Ok(())
}
