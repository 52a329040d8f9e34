//! Where bricks come from: the [`BrickSource`] trait (a box of one level's voxels, and what is
//! known of its values without reading them), and its in-memory implementation.

use std::sync::Arc;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::volume::{Grid, ValueRange, Volume, VoxelType};
use crate::with_voxels;

/// One level of a volume that can be read box by box: a chunked store's level, or a volume
/// in memory. Implementations must be safe to call from several threads at once (the cache
/// loads bricks in parallel).
pub trait BrickSource: Send + Sync {
    /// Grid geometry of the level (dims, spacing, origin, direction).
    fn grid(&self) -> Grid;

    /// The voxels' type as stored (bricks hold them as f32, converted as the in-memory
    /// filters convert them).
    fn voxel_type(&self) -> VoxelType;

    /// Smallest and largest finite value of the whole level (what the transfer function's
    /// domain is normalised to); from metadata, never from a full read.
    fn value_range(&self) -> Result<ValueRange>;

    /// The voxels of the box `[lo, hi)` (x, y, z grid points), x fastest, as f32, into `out`
    /// (exactly the box's length). Errors name the source and the part that failed.
    fn read_box(&self, lo: [usize; 3], hi: [usize; 3], out: &mut [f32]) -> Result<()>;

    /// Bounds (min, max) that every finite voxel of the box `[lo, hi)` lies within, if known
    /// without reading voxels (a store's per-chunk summary); `None` when unknown. A box with
    /// no finite voxel may answer (NaN, NaN).
    fn bounds(&self, lo: [usize; 3], hi: [usize; 3]) -> Option<[f32; 2]>;

    /// The source in words, for messages ("ct.ome.zarr level '0'").
    fn describe(&self) -> String;

    /// Lets the source keep up to `bytes` of decoded data between reads (store chunks that
    /// neighbouring bricks share), returning the most it will hold: the brick cache charges
    /// that against its budget. Default: keeps nothing.
    fn reserve_decoded(&self, _bytes: u64) -> u64 {
        0
    }

    /// What the source's cache of decoded data has done (zero for sources without one).
    fn decode_stats(&self) -> DecodeStats {
        DecodeStats::default()
    }
}

/// What a source's cache of decoded store data has done (for reports and tests).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DecodeStats {
    /// Chunks decoded.
    pub decodes: u64,
    /// Chunk reads answered from the cache.
    pub hits: u64,
    /// Chunks evicted.
    pub evictions: u64,
    /// Bytes of decoded chunks held now.
    pub held_bytes: u64,
}

/// A volume in memory as a brick source (tests, and the reference a store is compared to).
/// Its per-block bounds are computed once, in blocks of `block` cells.
pub struct VolumeSource {
    volume: Arc<Volume>,
    block: usize,
    blocks: [usize; 3],
    /// (min, max) of the grid points of each block's cells (corners included), x fastest.
    ranges: Vec<[f32; 2]>,
}

impl VolumeSource {
    /// Wraps `volume`, summarising it in blocks of `block` cells (a power of two).
    pub fn new(volume: Arc<Volume>, block: usize) -> Result<VolumeSource> {
        if !block.is_power_of_two() {
            return Err(Error::invalid(
                "block",
                format!("{block} is not a power of two"),
            ));
        }
        let dims = volume.grid().dims;
        let blocks = dims.map(|n| (n.max(2) - 1).div_ceil(block));
        let count = blocks.iter().product::<usize>();
        let ranges = with_voxels!(volume.data(), |v| (0..count)
            .into_par_iter()
            .map(|i| {
                let b = [
                    i % blocks[0],
                    (i / blocks[0]) % blocks[1],
                    i / (blocks[0] * blocks[1]),
                ];
                let lo = b.map(|c| c * block);
                let hi = [0, 1, 2].map(|a| ((b[a] + 1) * block + 1).min(dims[a]));
                let (mut mn, mut mx) = (f32::INFINITY, f32::NEG_INFINITY);
                for z in lo[2]..hi[2] {
                    for y in lo[1]..hi[1] {
                        let row = (z * dims[1] + y) * dims[0];
                        for &x in &v[row + lo[0]..row + hi[0]] {
                            let x = crate::volume::Voxel::to_f32(x);
                            if x.is_finite() {
                                mn = mn.min(x);
                                mx = mx.max(x);
                            }
                        }
                    }
                }
                if mn <= mx {
                    [mn, mx]
                } else {
                    [f32::NAN, f32::NAN]
                }
            })
            .collect());
        Ok(VolumeSource {
            volume,
            block,
            blocks,
            ranges,
        })
    }
}

impl BrickSource for VolumeSource {
    fn grid(&self) -> Grid {
        self.volume.grid().clone()
    }

    fn voxel_type(&self) -> VoxelType {
        self.volume.data().voxel_type()
    }

    fn value_range(&self) -> Result<ValueRange> {
        Ok(self.volume.range())
    }

    fn read_box(&self, lo: [usize; 3], hi: [usize; 3], out: &mut [f32]) -> Result<()> {
        let dims = self.volume.grid().dims;
        let n: usize = (0..3).map(|a| hi[a].saturating_sub(lo[a])).product();
        if (0..3).any(|a| lo[a] >= hi[a] || hi[a] > dims[a]) || out.len() != n {
            return Err(Error::invalid(
                "brick",
                format!("box {lo:?}..{hi:?} is empty or outside the volume {dims:?}"),
            ));
        }
        let w = hi[0] - lo[0];
        with_voxels!(self.volume.data(), |v| {
            let mut rows = out.chunks_mut(w);
            for z in lo[2]..hi[2] {
                for y in lo[1]..hi[1] {
                    let row = (z * dims[1] + y) * dims[0];
                    let dst = rows.next().expect("one output row per source row");
                    for (d, &s) in dst.iter_mut().zip(&v[row + lo[0]..row + hi[0]]) {
                        *d = crate::volume::Voxel::to_f32(s);
                    }
                }
            }
        });
        Ok(())
    }

    fn bounds(&self, lo: [usize; 3], hi: [usize; 3]) -> Option<[f32; 2]> {
        // Block b's range covers the grid points [b·block, (b + 1)·block], so grid point g
        // is in block g / block (the last block takes the level's last point).
        let first = [0, 1, 2].map(|a| (lo[a] / self.block).min(self.blocks[a] - 1));
        let last = [0, 1, 2].map(|a| ((hi[a] - 1) / self.block).min(self.blocks[a] - 1));
        let (mut mn, mut mx) = (f32::INFINITY, f32::NEG_INFINITY);
        for z in first[2]..=last[2] {
            for y in first[1]..=last[1] {
                for x in first[0]..=last[0] {
                    let [a, b] = self.ranges[x + self.blocks[0] * (y + self.blocks[1] * z)];
                    if a <= b {
                        mn = mn.min(a);
                        mx = mx.max(b);
                    }
                }
            }
        }
        Some(if mn <= mx {
            [mn, mx]
        } else {
            [f32::NAN, f32::NAN]
        })
    }

    fn describe(&self) -> String {
        format!("volume in memory {:?}", self.volume.grid().dims)
    }
}
