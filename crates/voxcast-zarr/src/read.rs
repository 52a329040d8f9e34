//! Reading voxels from a level: any box of it (chunk by chunk, in parallel, missing chunks as
//! the fill value), a whole level as a [`Volume`], and whether a chunk is stored at all.
//! Every decoding error names the store, the level and the chunk.

use rayon::prelude::*;
use voxcast::volume::{IntoVoxelData, Voxel, MAX_VOXELS};
use voxcast::{Grid, Result, Volume, VoxelData, Voxels};
use zarrs::array::{ArraySubset, ElementOwned};

use crate::store::{err, Level, Store};

/// Calls `$body` with `$t` the Rust type of voxel type `$vt`.
#[macro_export]
macro_rules! with_type {
    ($vt:expr, $t:ident, $body:expr) => {
        match $vt {
            voxcast::VoxelType::U8 => {
                type $t = u8;
                $body
            }
            voxcast::VoxelType::I8 => {
                type $t = i8;
                $body
            }
            voxcast::VoxelType::U16 => {
                type $t = u16;
                $body
            }
            voxcast::VoxelType::I16 => {
                type $t = i16;
                $body
            }
            voxcast::VoxelType::U32 => {
                type $t = u32;
                $body
            }
            voxcast::VoxelType::I32 => {
                type $t = i32;
                $body
            }
            voxcast::VoxelType::F32 => {
                type $t = f32;
                $body
            }
            voxcast::VoxelType::F64 => {
                type $t = f64;
                $body
            }
        }
    };
}

/// A voxel type zarrs can decode into and encode from.
pub trait StoreVoxel: Voxel + ElementOwned + zarrs::array::Element + Default {
    /// `x` in this type: rounded half away from zero and saturated for integers (NaN → 0).
    fn from_f64(x: f64) -> Self;
}

macro_rules! store_voxel {
    ($($t:ty => $integer:expr),*) => {
        $(impl StoreVoxel for $t {
            #[inline]
            fn from_f64(x: f64) -> Self {
                if $integer { x.round() as $t } else { x as $t }
            }
        })*
    };
}
store_voxel!(u8 => true, i8 => true, u16 => true, i16 => true, u32 => true, i32 => true,
             f32 => false, f64 => false);

impl Level {
    /// The chunk indices in array order for chunk (x, y, z) of this level.
    pub(crate) fn array_indices(&self, c: [u64; 3]) -> Vec<u64> {
        let mut idx = vec![0u64; self.ndim];
        for a in 0..3 {
            idx[self.spatial[a]] = c[a];
        }
        if let Some(ch) = self.channel_axis {
            idx[ch.axis] = ch.index / ch.chunk;
        }
        idx
    }

    /// The subset in array order of the box `[lo, hi)` (x, y, z) within a chunk: the level's
    /// channel on a channel axis, index 0 on other axes.
    pub(crate) fn array_subset(&self, lo: [u64; 3], hi: [u64; 3]) -> ArraySubset {
        let mut ranges = vec![0..1u64; self.ndim];
        for a in 0..3 {
            ranges[self.spatial[a]] = lo[a]..hi[a];
        }
        // Within the chunk (what the callers read a chunk's part with).
        if let Some(ch) = self.channel_axis {
            let at = ch.index % ch.chunk;
            ranges[ch.axis] = at..at + 1;
        }
        ArraySubset::new_with_ranges(&ranges)
    }

    /// The store key of chunk (x, y, z) (for messages and existence checks).
    pub fn chunk_key(&self, c: [u64; 3]) -> String {
        self.array
            .chunk_key(&self.array_indices(c))
            .as_str()
            .to_string()
    }

    /// Is storage chunk (x, y, z) stored? (A missing chunk is all fill value.)
    pub fn chunk_stored(&self, c: [u64; 3]) -> bool {
        self.store.join(self.chunk_key(c)).exists()
    }

    /// An error about chunk `c` of this level.
    pub(crate) fn chunk_error(&self, c: [u64; 3], e: impl std::fmt::Display) -> voxcast::Error {
        err(
            &self.store,
            format!(
                "chunk '{}' (level '{}', chunk {:?} in x, y, z): {e}",
                self.chunk_key(c),
                self.path,
                c
            ),
        )
    }

    /// Reads the box `[lo, hi)` (x, y, z grid points) as voxels x fastest: chunk by chunk,
    /// z-rows of chunks in parallel, missing chunks as the fill value.
    pub fn read_region<T: StoreVoxel>(&self, lo: [u64; 3], hi: [u64; 3]) -> Result<Vec<T>> {
        let total = self.box_voxels(lo, hi)?;
        let mut out = vec![T::default(); total];
        self.read_region_into(lo, hi, &mut out)?;
        Ok(out)
    }

    /// The voxels in the box `[lo, hi)`, checked to lie inside the level.
    fn box_voxels(&self, lo: [u64; 3], hi: [u64; 3]) -> Result<usize> {
        if (0..3).any(|a| lo[a] >= hi[a] || hi[a] > self.dims[a]) {
            return Err(err(
                &self.store,
                format!(
                    "box {lo:?}..{hi:?} is empty or outside level '{}' ({:?})",
                    self.path, self.dims
                ),
            ));
        }
        let total: u64 = (0..3).map(|a| hi[a] - lo[a]).product();
        if total > MAX_VOXELS {
            return Err(err(
                &self.store,
                format!("box of {total} voxels is more than voxcast reads at once"),
            ));
        }
        Ok(total as usize)
    }

    /// [`Level::read_region`] into `out` (exactly the box's voxels, x fastest).
    pub fn read_region_into<T: StoreVoxel>(
        &self,
        lo: [u64; 3],
        hi: [u64; 3],
        out: &mut [T],
    ) -> Result<()> {
        if T::TYPE != self.voxel_type {
            return Err(err(
                &self.store,
                format!(
                    "level '{}' is {}, asked for {}",
                    self.path,
                    self.voxel_type,
                    T::TYPE
                ),
            ));
        }
        let total = self.box_voxels(lo, hi)?;
        if out.len() != total {
            return Err(err(
                &self.store,
                format!("{} voxels of room for a box of {total}", out.len()),
            ));
        }
        let n = [0, 1, 2].map(|a| (hi[a] - lo[a]) as usize);
        let plane = n[0] * n[1];
        let c = self.chunk;
        let first = [0, 1, 2].map(|a| lo[a] / c[a]);
        let last = [0, 1, 2].map(|a| (hi[a] - 1) / c[a]);
        // One slab of the output per z-row of chunks: disjoint, so filled in parallel.
        let mut slabs: Vec<(u64, &mut [T])> = Vec::new();
        let mut rest = out;
        for cz in first[2]..=last[2] {
            let z0 = (cz * c[2]).max(lo[2]);
            let z1 = ((cz + 1) * c[2]).min(hi[2]);
            let (slab, tail) = rest.split_at_mut((z1 - z0) as usize * plane);
            slabs.push((cz, slab));
            rest = tail;
        }
        slabs.into_par_iter().try_for_each(|(cz, slab)| {
            for cy in first[1]..=last[1] {
                for cx in first[0]..=last[0] {
                    let chunk = [cx, cy, cz];
                    let origin = [0, 1, 2].map(|a| chunk[a] * c[a]);
                    let b0 = [0, 1, 2].map(|a| origin[a].max(lo[a]));
                    let b1 = [0, 1, 2].map(|a| ((chunk[a] + 1) * c[a]).min(hi[a]));
                    let local = self.array_subset(
                        [0, 1, 2].map(|a| b0[a] - origin[a]),
                        [0, 1, 2].map(|a| b1[a] - origin[a]),
                    );
                    let data: Vec<T> = self
                        .array
                        .retrieve_chunk_subset(&self.array_indices(chunk), &local)
                        .map_err(|e| self.chunk_error(chunk, e))?;
                    let w = [0, 1, 2].map(|a| (b1[a] - b0[a]) as usize);
                    if data.len() != w[0] * w[1] * w[2] {
                        return Err(self.chunk_error(chunk, "decoded to the wrong size"));
                    }
                    let z_base = (cz * c[2]).max(lo[2]);
                    for z in 0..w[2] {
                        for y in 0..w[1] {
                            let src = &data[(z * w[1] + y) * w[0]..][..w[0]];
                            let oz = (b0[2] - z_base) as usize + z;
                            let oy = (b0[1] - lo[1]) as usize + y;
                            let ox = (b0[0] - lo[0]) as usize;
                            slab[oz * plane + oy * n[0] + ox..][..w[0]].copy_from_slice(src);
                        }
                    }
                }
            }
            Ok(())
        })
    }

    /// The whole level as a volume (of channels, with a channel axis), refusing levels over
    /// `budget` bytes (before reading).
    pub fn read_volume(&self, budget: u64) -> Result<Volume> {
        let channels = self.channel_count();
        if channels > 1 {
            let share = budget / channels as u64;
            let first = self.channel(0)?.read_channel(share)?;
            let rest = (1..channels)
                .map(|c| {
                    self.channel(c)?
                        .read_channel(share)
                        .map(std::sync::Arc::new)
                })
                .collect::<Result<Vec<_>>>()?;
            return first.with_channels(rest);
        }
        self.read_channel(budget)
    }

    /// The level's current channel alone as a volume, refused over `budget` bytes.
    fn read_channel(&self, budget: u64) -> Result<Volume> {
        if self.bytes() > budget as u128 {
            return Err(err(
                &self.store,
                format!(
                    "level '{}' is {} voxels ({:.1} MiB), more than the {:.1} MiB it may take in memory; pick a coarser level",
                    self.path,
                    self.voxel_count(),
                    self.bytes() as f64 / (1u64 << 20) as f64,
                    budget as f64 / (1u64 << 20) as f64
                ),
            ));
        }
        if self.dims.iter().any(|&d| d > usize::MAX as u64)
            || self.voxel_count() > MAX_VOXELS as u128
        {
            return Err(err(
                &self.store,
                format!(
                    "level '{}': {:?} is more voxels than voxcast holds in memory",
                    self.path, self.dims
                ),
            ));
        }
        let dims = self.dims.map(|d| d as usize);
        let grid = Grid::new(dims, self.spacing, self.origin)
            .map_err(|e| err(&self.store, format!("level '{}': {e}", self.path)))?;
        let data: VoxelData = with_type!(self.voxel_type, T, {
            let count = self.voxel_count() as usize;
            let mut v = voxcast::huge_pages::vec_with_capacity::<T>(count);
            v.resize(count, T::default());
            self.read_region_into::<T>([0; 3], self.dims, &mut v)?;
            Voxels::from_vec(v).into_voxel_data()
        });
        Volume::new(grid, data).map_err(|e| err(&self.store, format!("level '{}': {e}", self.path)))
    }
}

impl Store {
    /// Level `index` as an in-memory volume (at most `budget` bytes of voxels).
    pub fn read_level(&self, index: usize, budget: u64) -> Result<Volume> {
        self.level(index)?.read_volume(budget)
    }
}
