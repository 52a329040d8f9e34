//! The brick cache: bricks read on demand from a [`BrickSource`], held to a hard byte budget,
//! least recently used evicted first, loaded in parallel.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use super::layout::{BrickLayout, PREFILTER_MARGIN};
use super::source::BrickSource;
use crate::error::{Error, Result};
use crate::sample::{prefilter_bspline, Interpolation};

/// Bytes charged per resident brick beyond its voxels: the brick's header, its `Arc`, its
/// map entry and its slot in a frame's tables.
pub const BRICK_METADATA: usize = 160;

/// Bytes charged per brick of the layout, resident or not: its value bounds (8) and, per
/// frame, its page-table slot (4), its empty-brick value (4) and its request flag (1).
pub const TABLE_BYTES_PER_BRICK: usize = 17;

/// One resident brick: the grid points `[origin, origin + dims)` of the level as f32 (or, for
/// `tricubic`, their B-spline coefficients).
#[derive(Debug)]
pub struct Brick {
    /// The voxels, x fastest.
    pub data: Vec<f32>,
    /// Grid points per axis.
    pub dims: [usize; 3],
    /// The level's index of `data[0]`.
    pub origin: [usize; 3],
}

impl Brick {
    /// Bytes the brick is charged against the budget.
    pub fn bytes(&self) -> usize {
        self.data.len() * 4 + BRICK_METADATA
    }
}

/// What the cache has done (for reports and tests).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CacheStats {
    /// Bricks read from the source.
    pub reads: u64,
    /// Bricks evicted.
    pub evictions: u64,
    /// Bricks resident now.
    pub resident: usize,
    /// Bytes charged now (resident bricks and the tables).
    pub bytes: u64,
    /// Most bytes charged at any time.
    pub peak_bytes: u64,
}

/// The frame's view of the cache: the resident bricks it may sample, by slot.
pub struct Snapshot {
    /// The resident bricks.
    pub bricks: Vec<Arc<Brick>>,
    /// Per brick of the layout: its slot in `bricks`, or [`Snapshot::MISSING`].
    pub table: Vec<u32>,
}

impl Snapshot {
    /// A brick that is not resident.
    pub const MISSING: u32 = u32::MAX;
    /// A brick the frame need not read (nothing in it is visible): sampled as a constant.
    pub const EMPTY: u32 = u32::MAX - 1;
}

struct Entry {
    brick: Arc<Brick>,
    used: u64,
}

#[derive(Default)]
struct State {
    resident: HashMap<usize, Entry>,
    brick_bytes: u64,
    clock: u64,
    stats: CacheStats,
}

/// Bricks of one level, read on demand and held to `budget` bytes.
pub struct BrickCache {
    source: Arc<dyn BrickSource>,
    layout: BrickLayout,
    filter: Interpolation,
    budget: u64,
    /// Per brick: bounds of the field over its owned cells (the filter's footprint
    /// included), from the source's summary; NaN where unknown.
    bounds: Vec<[f32; 2]>,
    state: Mutex<State>,
}

impl BrickCache {
    /// A cache over `source` in bricks of `size` cells for `filter`, within `budget` bytes.
    /// Refused when the brick tables alone, or one brick per loading thread, leave no room.
    pub fn new(
        source: Arc<dyn BrickSource>,
        size: usize,
        filter: Interpolation,
        budget: u64,
    ) -> Result<BrickCache> {
        let dims = source.grid().dims;
        let layout = BrickLayout::new(dims, size, filter)?;
        let tables = (layout.count() * TABLE_BYTES_PER_BRICK) as u64;
        let floor = tables + (rayon::current_num_threads() * layout.brick_bytes()) as u64;
        if floor > budget {
            return Err(Error::invalid(
                "render.memory_budget",
                format!(
                    "{} MiB cannot hold the brick tables of {} ({} bricks of {size}³: {} MiB) and a brick per thread",
                    mib(budget),
                    source.describe(),
                    layout.count(),
                    mib(tables)
                ),
            ));
        }
        let reach = filter.footprint();
        let bounds = (0..layout.count())
            .into_par_iter()
            .map(|i| {
                let b = layout.coords(i);
                let (lo, hi) = layout.widened_box(b, reach);
                // The owned cells' far corners are one grid point beyond the owned cells.
                let hi = [0, 1, 2].map(|a| (hi[a] + 1).min(dims[a]));
                source.bounds(lo, hi).unwrap_or([f32::NAN, f32::NAN])
            })
            .collect();
        Ok(BrickCache {
            source,
            layout,
            filter,
            budget,
            bounds,
            state: Mutex::new(State::default()),
        })
    }

    /// The brick layout.
    pub fn layout(&self) -> &BrickLayout {
        &self.layout
    }

    /// The source the bricks come from.
    pub fn source(&self) -> &Arc<dyn BrickSource> {
        &self.source
    }

    /// The filter the bricks are prepared for.
    pub fn filter(&self) -> Interpolation {
        self.filter
    }

    /// The budget in bytes.
    pub fn budget(&self) -> u64 {
        self.budget
    }

    /// Per brick: bounds of the field over its owned cells (NaN where unknown).
    pub fn bounds(&self) -> &[[f32; 2]] {
        &self.bounds
    }

    /// Bytes charged for the tables, whatever is resident.
    pub fn table_bytes(&self) -> u64 {
        (self.layout.count() * TABLE_BYTES_PER_BRICK) as u64
    }

    /// What the cache has done so far.
    pub fn stats(&self) -> CacheStats {
        self.lock().stats
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // A poisoned lock means a loading thread panicked; the state itself stays consistent
        // (it is only changed after the loads return).
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The resident bricks, with `skip` (per brick: nothing visible in it) marked empty.
    pub fn snapshot(&self, skip: &[bool]) -> Snapshot {
        let st = self.lock();
        let mut bricks = Vec::with_capacity(st.resident.len());
        let mut table = vec![Snapshot::MISSING; self.layout.count()];
        for (i, s) in skip.iter().enumerate() {
            if *s {
                table[i] = Snapshot::EMPTY;
            }
        }
        for (&i, e) in &st.resident {
            if table[i] == Snapshot::MISSING {
                table[i] = bricks.len() as u32;
                bricks.push(e.brick.clone());
            }
        }
        Snapshot { bricks, table }
    }

    /// Makes every brick of `wanted` resident: evicts the least recently used bricks not
    /// wanted, then reads the missing ones in parallel (on the caller's rayon pool). Refused,
    /// reading nothing, when the wanted bricks alone do not fit the budget.
    pub fn ensure(&self, wanted: &[usize]) -> Result<()> {
        let size = |i: usize| {
            let (lo, hi) = self.layout.voxel_box(self.layout.coords(i));
            ((0..3).map(|a| hi[a] - lo[a]).product::<usize>() * 4 + BRICK_METADATA) as u64
        };
        let need: u64 = wanted.iter().map(|&i| size(i)).sum();
        let tables = self.table_bytes();
        if need + tables > self.budget {
            return Err(Error::Unsupported(format!(
                "the frame needs {} bricks of {} ({} MiB with their aprons, plus {} MiB of brick tables) but the memory budget is {} MiB: raise render.memory_budget (--memory-budget) or render a coarser level",
                wanted.len(),
                self.source.describe(),
                mib(need),
                mib(tables),
                mib(self.budget)
            )));
        }
        let missing: Vec<usize> = {
            let mut st = self.lock();
            st.clock += 1;
            let clock = st.clock;
            let mut missing = Vec::new();
            for &i in wanted {
                match st.resident.get_mut(&i) {
                    Some(e) => e.used = clock,
                    None => missing.push(i),
                }
            }
            let add: u64 = missing.iter().map(|&i| size(i)).sum();
            // Evict the least recently used of the bricks not wanted now until the new ones fit.
            if st.brick_bytes + add + tables > self.budget {
                let mut old: Vec<(u64, usize)> = st
                    .resident
                    .iter()
                    .filter(|(_, e)| e.used < clock)
                    .map(|(&i, e)| (e.used, i))
                    .collect();
                old.sort_unstable();
                for (_, i) in old {
                    if st.brick_bytes + add + tables <= self.budget {
                        break;
                    }
                    if let Some(e) = st.resident.remove(&i) {
                        st.brick_bytes -= e.brick.bytes() as u64;
                        st.stats.evictions += 1;
                    }
                }
            }
            missing
        };
        let loaded: Vec<(usize, Brick)> = missing
            .par_iter()
            .map(|&i| self.load(i).map(|b| (i, b)))
            .collect::<Result<_>>()?;
        let mut st = self.lock();
        let clock = st.clock;
        for (i, b) in loaded {
            st.brick_bytes += b.bytes() as u64;
            st.stats.reads += 1;
            st.resident.insert(
                i,
                Entry {
                    brick: Arc::new(b),
                    used: clock,
                },
            );
        }
        st.stats.resident = st.resident.len();
        st.stats.bytes = st.brick_bytes + tables;
        st.stats.peak_bytes = st.stats.peak_bytes.max(st.stats.bytes);
        Ok(())
    }

    /// Reads brick `i` (and, for `tricubic`, prefilters it over a margin).
    fn load(&self, i: usize) -> Result<Brick> {
        let b = self.layout.coords(i);
        let (lo, hi) = self.layout.voxel_box(b);
        let dims = [0, 1, 2].map(|a| hi[a] - lo[a]);
        if self.filter != Interpolation::Tricubic {
            let mut data = vec![0.0f32; dims.iter().product()];
            self.source.read_box(lo, hi, &mut data)?;
            return Ok(Brick {
                data,
                dims,
                origin: lo,
            });
        }
        let (wlo, whi) = self
            .layout
            .widened_box(b, self.layout.apron + PREFILTER_MARGIN);
        let wdims = [0, 1, 2].map(|a| whi[a] - wlo[a]);
        let mut wide = vec![0.0f32; wdims.iter().product()];
        self.source.read_box(wlo, whi, &mut wide)?;
        let coefficients = prefilter_bspline(&wide, wdims);
        drop(wide);
        let mut data = Vec::with_capacity(dims.iter().product());
        for z in lo[2]..hi[2] {
            for y in lo[1]..hi[1] {
                let row = ((z - wlo[2]) * wdims[1] + (y - wlo[1])) * wdims[0];
                let x0 = row + lo[0] - wlo[0];
                data.extend_from_slice(&coefficients[x0..x0 + dims[0]]);
            }
        }
        Ok(Brick {
            data,
            dims,
            origin: lo,
        })
    }
}

/// Bytes in MiB, rounded up, for messages.
fn mib(bytes: u64) -> u64 {
    bytes.div_ceil(1 << 20)
}
