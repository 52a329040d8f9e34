//! The per-brick value summary of a level: the minimum and maximum of every chunk, so that
//! empty-space skipping (and the pyramid builder) can tell empty bricks without decoding
//! them. `convert` and `generate` store it inside the store (the Zarr array
//! `voxcast_summary/<level path>`, float64 `[z, y, x, 2]`); for other stores it is computed
//! on open, one chunk at a time.

use rayon::prelude::*;
use voxcast::Result;

use crate::read::StoreVoxel;
use crate::store::{err, Level};
use crate::with_type;

/// The most bricks a summary may hold (2^27: 2 GiB of min/max would be absurd metadata).
pub const MAX_BRICKS: u64 = 1 << 27;

/// The group holding the stored summaries.
pub const SUMMARY_GROUP: &str = "voxcast_summary";

/// Minimum and maximum per brick (a brick is one chunk of the level).
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Brick size per axis (x, y, z): the level's chunk.
    pub brick: [u64; 3],
    /// Bricks per axis (x, y, z).
    pub grid: [u64; 3],
    /// (min, max) per brick, x fastest; a brick with no finite value holds (NaN, NaN).
    pub ranges: Vec<[f64; 2]>,
    /// The level's fill value: a brick whose min and max equal it is empty.
    pub fill: f64,
}

impl Summary {
    /// An all-empty summary of `level` (every brick the fill value).
    pub fn empty(level: &Level) -> Result<Summary> {
        let grid = level.chunk_grid();
        let n = grid.iter().try_fold(1u64, |a, &g| a.checked_mul(g));
        let n = match n {
            Some(n) if n <= MAX_BRICKS => n as usize,
            _ => {
                return Err(err(
                    &level.store,
                    format!(
                        "level '{}': {:?} chunks is more than the {MAX_BRICKS} bricks voxcast summarises",
                        level.path, grid
                    ),
                ))
            }
        };
        Ok(Summary {
            brick: level.chunk,
            grid,
            ranges: vec![[level.fill, level.fill]; n],
            fill: level.fill,
        })
    }

    /// Linear index of brick (x, y, z).
    pub fn index(&self, c: [u64; 3]) -> usize {
        (c[0] + self.grid[0] * (c[1] + self.grid[1] * c[2])) as usize
    }

    /// (min, max) of brick (x, y, z).
    pub fn range(&self, c: [u64; 3]) -> [f64; 2] {
        self.ranges[self.index(c)]
    }

    /// Does brick (x, y, z) hold only the fill value (or was never stored)?
    pub fn is_empty(&self, c: [u64; 3]) -> bool {
        let [lo, hi] = self.range(c);
        (lo == self.fill && hi == self.fill) || (lo.is_nan() && hi.is_nan())
    }

    /// Are all bricks that intersect the box `[lo, hi)` (grid points) empty?
    pub fn box_empty(&self, lo: [u64; 3], hi: [u64; 3]) -> bool {
        let first = [0, 1, 2].map(|a| lo[a] / self.brick[a]);
        let last = [0, 1, 2].map(|a| ((hi[a] - 1) / self.brick[a]).min(self.grid[a] - 1));
        (first[2]..=last[2]).all(|z| {
            (first[1]..=last[1]).all(|y| (first[0]..=last[0]).all(|x| self.is_empty([x, y, z])))
        })
    }

    /// The value range over all bricks (fill included where bricks are empty).
    pub fn value_range(&self) -> Option<[f64; 2]> {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for r in &self.ranges {
            if r[0].is_finite() {
                lo = lo.min(r[0]);
                hi = hi.max(r[1]);
            }
        }
        (lo <= hi).then_some([lo, hi])
    }

    /// Bricks holding something other than the fill value.
    pub fn occupied(&self) -> usize {
        (0..self.ranges.len())
            .filter(|&i| {
                let [lo, hi] = self.ranges[i];
                !((lo == self.fill && hi == self.fill) || (lo.is_nan() && hi.is_nan()))
            })
            .count()
    }

    /// Bytes the summary takes in memory.
    pub fn bytes(&self) -> usize {
        self.ranges.len() * 16
    }

    /// Computes the summary of `level` by reading it one chunk at a time (chunks in
    /// parallel; chunks that are not stored are empty without being read).
    pub fn compute(level: &Level) -> Result<Summary> {
        let mut s = Summary::empty(level)?;
        let grid = s.grid;
        let ranges: Result<Vec<[f64; 2]>> = (0..s.ranges.len())
            .into_par_iter()
            .map(|i| {
                let i = i as u64;
                let c = [
                    i % grid[0],
                    (i / grid[0]) % grid[1],
                    i / (grid[0] * grid[1]),
                ];
                // Sharded arrays store shards, not chunks: only unsharded ones can be
                // skipped by the file's absence.
                if level.chunk == level.inner_chunk && !level.chunk_stored(c) {
                    return Ok([level.fill, level.fill]);
                }
                let lo = [0, 1, 2].map(|a| c[a] * level.chunk[a]);
                let hi = [0, 1, 2].map(|a| ((c[a] + 1) * level.chunk[a]).min(level.dims[a]));
                with_type!(level.voxel_type, T, {
                    let v = level.read_region::<T>(lo, hi)?;
                    Ok(min_max(&v))
                })
            })
            .collect();
        s.ranges = ranges?;
        Ok(s)
    }

    /// Reads the stored summary of `level` (written by voxcast), or `None` when the store
    /// has none or it does not fit the level.
    pub fn stored(level: &Level) -> Result<Option<Summary>> {
        let node = summary_path(&level.path);
        let dir = level.store.join(&node);
        if !(dir.join(".zarray").is_file() || dir.join("zarr.json").is_file()) {
            return Ok(None);
        }
        let doc = if level.zarr_format == 2 {
            std::fs::read(dir.join(".zarray"))
        } else {
            std::fs::read(dir.join("zarr.json"))
        }
        .map_err(|e| voxcast::Error::io(&dir, e))?;
        let doc: serde_json::Value = serde_json::from_slice(&doc)
            .map_err(|e| err(&level.store, format!("{node}: not JSON: {e}")))?;
        let info = crate::metadata::parse_array(&doc)
            .map_err(|e| err(&level.store, format!("{node}: {e}")))?;
        let mut s = Summary::empty(level)?;
        let g = s.grid;
        if info.shape != [g[2], g[1], g[0], 2] || info.voxel_type != voxcast::VoxelType::F64 {
            return Ok(None);
        }
        let fs = level.array.storage();
        let arr = crate::store::make_level(
            &level.store,
            &fs,
            &node,
            info,
            [2, 1, 0],
            [1.0; 3],
            [0.0; 3],
        )?;
        // The summary array is 4-D: read it through zarrs directly.
        let subset = zarrs::array::ArraySubset::new_with_ranges(&[0..g[2], 0..g[1], 0..g[0], 0..2]);
        let flat: Vec<f64> = arr
            .array
            .retrieve_array_subset(&subset)
            .map_err(|e| err(&level.store, format!("{node}: {e}")))?;
        s.ranges = flat.chunks_exact(2).map(|p| [p[0], p[1]]).collect();
        Ok(Some(s))
    }

    /// The stored summary, else one computed now (never written into the input store).
    pub fn load(level: &Level) -> Result<Summary> {
        match Summary::stored(level)? {
            Some(s) => Ok(s),
            None => Summary::compute(level),
        }
    }
}

/// The node path of a level's stored summary.
pub fn summary_path(level_path: &str) -> String {
    format!(
        "{SUMMARY_GROUP}/{}",
        if level_path.is_empty() {
            "0"
        } else {
            level_path
        }
    )
}

/// (min, max) of the finite values; (NaN, NaN) when there is none.
pub fn min_max<T: StoreVoxel>(v: &[T]) -> [f64; 2] {
    let mut range: Option<(T, T)> = None;
    for &x in v {
        if !x.is_finite() {
            continue;
        }
        range = Some(match range {
            None => (x, x),
            Some((lo, hi)) => (if x < lo { x } else { lo }, if x > hi { x } else { hi }),
        });
    }
    match range {
        Some((lo, hi)) => [lo.to_f64(), hi.to_f64()],
        None => [f64::NAN, f64::NAN],
    }
}
