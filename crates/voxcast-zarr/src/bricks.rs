//! A store level as the engine's [`BrickSource`]: boxes read chunk by chunk, and value bounds
//! from the level's per-chunk [`Summary`], so that bricks the transfer function hides are
//! known without decoding them.

use std::sync::Arc;

use voxcast::brick::{BrickSource, DecodeStats};
use voxcast::{Grid, Result, ValueRange, VoxelType};

use crate::chunk_cache::{ChunkCache, Decoded};
use crate::read::StoreVoxel;
use crate::store::{err, Level};
use crate::summary::Summary;
use crate::with_type;

/// One level of a store, read brick by brick.
pub struct LevelSource {
    level: Level,
    summary: Summary,
    chunks: ChunkCache,
}

impl LevelSource {
    /// The source of `level`, with its summary (stored, or computed chunk by chunk now).
    pub fn new(level: Level) -> Result<LevelSource> {
        if level.dims.iter().any(|&d| d > 1 << 24) {
            return Err(err(
                &level.store,
                format!(
                    "level '{}': {:?} has an axis over 2^24 grid points",
                    level.path, level.dims
                ),
            ));
        }
        let summary = Summary::load(&level)?;
        Ok(LevelSource {
            level,
            summary,
            chunks: ChunkCache::default(),
        })
    }

    /// The level.
    pub fn level(&self) -> &Level {
        &self.level
    }
}

impl BrickSource for LevelSource {
    fn grid(&self) -> Grid {
        Grid {
            dims: self.level.dims.map(|d| d as usize),
            spacing: self.level.spacing,
            origin: self.level.origin,
            ..Grid::new([2, 2, 2], [1.0; 3], [0.0; 3]).expect("a 2³ unit grid is valid")
        }
    }

    fn voxel_type(&self) -> VoxelType {
        self.level.voxel_type
    }

    fn value_range(&self) -> Result<ValueRange> {
        let [min, max] = self.summary.value_range().ok_or_else(|| {
            err(
                &self.level.store,
                format!("level '{}' holds no finite value", self.level.path),
            )
        })?;
        Ok(ValueRange { min, max })
    }

    fn read_box(&self, lo: [usize; 3], hi: [usize; 3], out: &mut [f32]) -> Result<()> {
        let (lo, hi) = (lo.map(|c| c as u64), hi.map(|c| c as u64));
        let dims = self.level.dims;
        let n: u64 = (0..3).map(|a| hi[a].saturating_sub(lo[a])).product();
        if (0..3).any(|a| lo[a] >= hi[a] || hi[a] > dims[a]) || out.len() as u64 != n {
            return Err(err(
                &self.level.store,
                format!(
                    "box {lo:?}..{hi:?} is empty or outside level '{}' ({dims:?})",
                    self.level.path
                ),
            ));
        }
        with_type!(self.level.voxel_type, T, self.read_box_as::<T>(lo, hi, out))
    }

    fn reserve_decoded(&self, bytes: u64) -> u64 {
        // Never more than the level's whole decoded size.
        let held = bytes.min(self.level.bytes().min(u64::MAX as u128) as u64);
        self.chunks.set_capacity(held);
        held
    }

    fn decode_stats(&self) -> DecodeStats {
        self.chunks.stats()
    }

    fn bounds(&self, lo: [usize; 3], hi: [usize; 3]) -> Option<[f32; 2]> {
        let s = &self.summary;
        let first = [0, 1, 2].map(|a| (lo[a] as u64 / s.brick[a]).min(s.grid[a] - 1));
        let last = [0, 1, 2].map(|a| ((hi[a] as u64 - 1) / s.brick[a]).min(s.grid[a] - 1));
        let (mut mn, mut mx) = (f64::INFINITY, f64::NEG_INFINITY);
        for z in first[2]..=last[2] {
            for y in first[1]..=last[1] {
                for x in first[0]..=last[0] {
                    let [a, b] = s.range([x, y, z]);
                    if a <= b {
                        mn = mn.min(a);
                        mx = mx.max(b);
                    }
                }
            }
        }
        // Rounded outwards to f32, so that the bounds still hold every voxel.
        Some(if mn <= mx {
            [down(mn), up(mx)]
        } else {
            [f32::NAN, f32::NAN]
        })
    }

    fn describe(&self) -> String {
        format!("{} level '{}'", self.level.store.display(), self.level.path)
    }
}

impl LevelSource {
    /// [`BrickSource::read_box`] for voxels of type `T`: chunk by chunk, sequentially (the
    /// brick cache loads bricks in parallel), each chunk decoded whole once and kept in the
    /// decoded-chunk cache for the neighbouring bricks that share it.
    fn read_box_as<T: StoreVoxel>(
        &self,
        lo: [u64; 3],
        hi: [u64; 3],
        out: &mut [f32],
    ) -> Result<()> {
        let level = &self.level;
        let c = level.chunk;
        let n = [0, 1, 2].map(|a| (hi[a] - lo[a]) as usize);
        let first = [0, 1, 2].map(|a| lo[a] / c[a]);
        let last = [0, 1, 2].map(|a| (hi[a] - 1) / c[a]);
        for cz in first[2]..=last[2] {
            for cy in first[1]..=last[1] {
                for cx in first[0]..=last[0] {
                    let chunk = [cx, cy, cz];
                    let origin = [0, 1, 2].map(|a| chunk[a] * c[a]);
                    // The chunk's box inside the level (edge chunks are cut at the faces).
                    let end = [0, 1, 2].map(|a| (origin[a] + c[a]).min(level.dims[a]));
                    let w = [0, 1, 2].map(|a| (end[a] - origin[a]) as usize);
                    let decoded = self.chunks.get_or_decode(chunk, || {
                        let local = level.array_subset([0; 3], w.map(|e| e as u64));
                        let data: Vec<T> = level
                            .array
                            .retrieve_chunk_subset(&level.array_indices(chunk), &local)
                            .map_err(|e| level.chunk_error(chunk, e))?;
                        if data.len() != w[0] * w[1] * w[2] {
                            return Err(level.chunk_error(chunk, "decoded to the wrong size"));
                        }
                        let bytes = (data.len() * std::mem::size_of::<T>()) as u64;
                        Ok((Arc::new(data) as Decoded, bytes))
                    })?;
                    let data = decoded
                        .downcast_ref::<Vec<T>>()
                        .ok_or_else(|| level.chunk_error(chunk, "cached as another type"))?;
                    // The part of the chunk inside the box.
                    let b0 = [0, 1, 2].map(|a| origin[a].max(lo[a]));
                    let b1 = [0, 1, 2].map(|a| end[a].min(hi[a]));
                    let run = (b1[0] - b0[0]) as usize;
                    for z in b0[2]..b1[2] {
                        for y in b0[1]..b1[1] {
                            let src = ((z - origin[2]) as usize * w[1] + (y - origin[1]) as usize)
                                * w[0]
                                + (b0[0] - origin[0]) as usize;
                            let dst = ((z - lo[2]) as usize * n[1] + (y - lo[1]) as usize) * n[0]
                                + (b0[0] - lo[0]) as usize;
                            for (o, &v) in out[dst..dst + run].iter_mut().zip(&data[src..src + run])
                            {
                                *o = voxcast::volume::Voxel::to_f32(v);
                            }
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

/// The largest f32 at or below `x`.
fn down(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x {
        f.next_down()
    } else {
        f
    }
}

/// The smallest f32 at or above `x`.
fn up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x {
        f.next_up()
    } else {
        f
    }
}
