//! A store level as the engine's [`BrickSource`]: boxes read chunk by chunk, and value bounds
//! from the level's per-chunk [`Summary`], so that bricks the transfer function hides are
//! known without decoding them.

use voxcast::brick::BrickSource;
use voxcast::{Grid, Result, ValueRange, VoxelType};

use crate::store::{err, Level};
use crate::summary::Summary;
use crate::with_type;

/// One level of a store, read brick by brick.
pub struct LevelSource {
    level: Level,
    summary: Summary,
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
        Ok(LevelSource { level, summary })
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
        with_type!(self.level.voxel_type, T, {
            let mut typed = vec![T::default(); out.len()];
            self.level.read_region_into::<T>(lo, hi, &mut typed)?;
            for (o, v) in out.iter_mut().zip(typed) {
                *o = voxcast::volume::Voxel::to_f32(v);
            }
        });
        Ok(())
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
