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

/// The part of the budget left after the tables and a brick per thread that the source may
/// keep as decoded store chunks (one over this many): with bricks loaded in Morton order
/// it holds the chunks that neighbouring bricks share, so that each is decoded about once.
pub const DECODED_SHARE: u64 = 8;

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
    /// Bytes of the bricks read (their voxels and metadata, as charged).
    pub read_bytes: u64,
    /// Bricks evicted.
    pub evictions: u64,
    /// Bricks resident now.
    pub resident: usize,
    /// Bytes charged now (resident bricks and the tables).
    pub bytes: u64,
    /// Most bytes charged at any time.
    pub peak_bytes: u64,
    /// Bytes reserved (and charged) for the source's decoded-chunk cache.
    pub decoded_reserved: u64,
    /// Store chunks decoded by the sources.
    pub decodes: u64,
    /// Chunk reads answered by the source's decoded-chunk cache.
    pub decode_hits: u64,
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

/// A brick of the cache: (level, brick index in that level's layout).
pub type BrickKey = (usize, usize);

#[derive(Default)]
struct State {
    resident: HashMap<BrickKey, Entry>,
    brick_bytes: u64,
    clock: u64,
    stats: CacheStats,
}

/// One level's bricks: where they come from, where they lie, what they hold.
struct LevelBricks {
    source: Arc<dyn BrickSource>,
    layout: BrickLayout,
    /// Per brick: bounds of the field over its owned cells (the filter's footprint
    /// included), from the source's summary; NaN where unknown.
    bounds: Vec<[f32; 2]>,
}

/// Bricks of one or more levels of a volume (level 0 the finest), read on demand and held
/// together to `budget` bytes: one budget, one least-recently-used order across levels.
pub struct BrickCache {
    levels: Vec<LevelBricks>,
    filter: Interpolation,
    budget: u64,
    /// Bytes of the budget the sources keep as decoded chunks.
    decoded: u64,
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
        BrickCache::new_levels(vec![source], size, filter, budget)
    }

    /// A cache over the levels `sources` (finest first) of one volume, each in bricks of
    /// `size` cells, within one `budget`.
    pub fn new_levels(
        sources: Vec<Arc<dyn BrickSource>>,
        size: usize,
        filter: Interpolation,
        budget: u64,
    ) -> Result<BrickCache> {
        if sources.is_empty() {
            return Err(Error::invalid("volume", "a brick cache needs a level"));
        }
        let layouts = sources
            .iter()
            .map(|s| BrickLayout::new(s.grid().dims, size, filter))
            .collect::<Result<Vec<_>>>()?;
        let tables = layouts
            .iter()
            .map(|l| (l.count() * TABLE_BYTES_PER_BRICK) as u64)
            .sum::<u64>();
        let floor = tables + (rayon::current_num_threads() * layouts[0].brick_bytes()) as u64;
        if floor > budget {
            return Err(Error::invalid(
                "render.memory_budget",
                format!(
                    "{} MiB cannot hold the brick tables of {} ({} bricks of {size}³: {} MiB) and a brick per thread",
                    mib(budget),
                    sources[0].describe(),
                    layouts.iter().map(|l| l.count()).sum::<usize>(),
                    mib(tables)
                ),
            ));
        }
        // The decoded-chunk share, coarsest level first: each takes at most its own size,
        // so the small levels are held whole and the rest goes to the finer ones.
        let mut share = (budget - floor) / DECODED_SHARE;
        let mut decoded = 0;
        for (k, s) in sources.iter().enumerate().rev() {
            let held = s.reserve_decoded(share / (k as u64 + 1)).min(share);
            share -= held;
            decoded += held;
        }
        let reach = filter.footprint();
        let levels = sources
            .into_iter()
            .zip(layouts)
            .map(|(source, layout)| {
                let dims = layout.dims;
                let bounds = (0..layout.count())
                    .into_par_iter()
                    .map(|i| {
                        let b = layout.coords(i);
                        let (lo, hi) = layout.widened_box(b, reach);
                        // The owned cells' far corners are one grid point beyond them.
                        let hi = [0, 1, 2].map(|a| (hi[a] + 1).min(dims[a]));
                        source.bounds(lo, hi).unwrap_or([f32::NAN, f32::NAN])
                    })
                    .collect();
                LevelBricks {
                    source,
                    layout,
                    bounds,
                }
            })
            .collect();
        Ok(BrickCache {
            levels,
            filter,
            budget,
            decoded,
            state: Mutex::new(State::default()),
        })
    }

    /// Number of levels (level 0 the finest).
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// The brick layout of level 0.
    pub fn layout(&self) -> &BrickLayout {
        &self.levels[0].layout
    }

    /// The brick layout of level `level` (< [`BrickCache::levels`]).
    pub fn layout_of(&self, level: usize) -> &BrickLayout {
        &self.levels[level].layout
    }

    /// The source level 0's bricks come from.
    pub fn source(&self) -> &Arc<dyn BrickSource> {
        &self.levels[0].source
    }

    /// The source of level `level`.
    pub fn source_of(&self, level: usize) -> &Arc<dyn BrickSource> {
        &self.levels[level].source
    }

    /// The filter the bricks are prepared for.
    pub fn filter(&self) -> Interpolation {
        self.filter
    }

    /// The budget in bytes.
    pub fn budget(&self) -> u64 {
        self.budget
    }

    /// Per brick of level 0: bounds of the field over its owned cells (NaN where unknown).
    pub fn bounds(&self) -> &[[f32; 2]] {
        &self.levels[0].bounds
    }

    /// [`BrickCache::bounds`] of level `level`.
    pub fn bounds_of(&self, level: usize) -> &[[f32; 2]] {
        &self.levels[level].bounds
    }

    /// Bytes charged for the tables and the decoded-chunk reservation, whatever is
    /// resident.
    pub fn table_bytes(&self) -> u64 {
        let tables: usize = self.levels.iter().map(|l| l.layout.count()).sum();
        (tables * TABLE_BYTES_PER_BRICK) as u64 + self.decoded
    }

    /// What the cache has done so far.
    pub fn stats(&self) -> CacheStats {
        let (mut decodes, mut hits) = (0, 0);
        for l in &self.levels {
            let d = l.source.decode_stats();
            decodes += d.decodes;
            hits += d.hits;
        }
        CacheStats {
            decoded_reserved: self.decoded,
            decodes,
            decode_hits: hits,
            ..self.lock().stats
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // A poisoned lock means a loading thread panicked; the state itself stays consistent
        // (it is only changed after the loads return).
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The resident bricks of level 0, with `skip` (per brick: nothing visible in it) marked
    /// empty.
    pub fn snapshot(&self, skip: &[bool]) -> Snapshot {
        self.snapshot_of(0, skip)
    }

    /// [`BrickCache::snapshot`] of level `level`.
    pub fn snapshot_of(&self, level: usize, skip: &[bool]) -> Snapshot {
        let st = self.lock();
        let mut bricks = Vec::new();
        let mut table = vec![Snapshot::MISSING; self.levels[level].layout.count()];
        for (i, s) in skip.iter().enumerate() {
            if *s {
                table[i] = Snapshot::EMPTY;
            }
        }
        for (&(l, i), e) in &st.resident {
            if l == level && table[i] == Snapshot::MISSING {
                table[i] = bricks.len() as u32;
                bricks.push(e.brick.clone());
            }
        }
        Snapshot { bricks, table }
    }

    /// Bytes brick `key` is charged when resident.
    fn charge(&self, (level, i): BrickKey) -> u64 {
        let layout = &self.levels[level].layout;
        let (lo, hi) = layout.voxel_box(layout.coords(i));
        ((0..3).map(|a| hi[a] - lo[a]).product::<usize>() * 4 + BRICK_METADATA) as u64
    }

    /// Makes every brick of level 0 in `wanted` resident (see [`BrickCache::ensure_keys`]).
    pub fn ensure(&self, wanted: &[usize]) -> Result<()> {
        let keys: Vec<BrickKey> = wanted.iter().map(|&i| (0, i)).collect();
        self.ensure_keys(&keys)
    }

    /// Makes every brick of `wanted` resident: evicts the least recently used bricks not
    /// wanted, then reads the missing ones in parallel (on the caller's rayon pool). Refused,
    /// reading nothing, when the wanted bricks alone do not fit the budget.
    pub fn ensure_keys(&self, wanted: &[BrickKey]) -> Result<()> {
        let need: u64 = wanted.iter().map(|&k| self.charge(k)).sum();
        let tables = self.table_bytes();
        if need + tables > self.budget {
            let finest = wanted.iter().map(|k| k.0).min().unwrap_or(0);
            return Err(Error::Unsupported(format!(
                "the frame needs {} bricks of {} ({} MiB with their aprons, plus {} MiB of brick tables and decoded chunks) but the memory budget is {} MiB: raise render.memory_budget (--memory-budget) or render a coarser level",
                wanted.len(),
                self.levels[finest].source.describe(),
                mib(need),
                mib(tables),
                mib(self.budget)
            )));
        }
        let mut missing: Vec<BrickKey> = {
            let mut st = self.lock();
            st.clock += 1;
            let clock = st.clock;
            let mut missing = Vec::new();
            for &k in wanted {
                match st.resident.get_mut(&k) {
                    Some(e) => e.used = clock,
                    None => missing.push(k),
                }
            }
            let add: u64 = missing.iter().map(|&k| self.charge(k)).sum();
            // Evict the least recently used of the bricks not wanted now until the new ones fit.
            if st.brick_bytes + add + tables > self.budget {
                let mut old: Vec<(u64, BrickKey)> = st
                    .resident
                    .iter()
                    .filter(|(_, e)| e.used < clock)
                    .map(|(&k, e)| (e.used, k))
                    .collect();
                old.sort_unstable();
                for (_, k) in old {
                    if st.brick_bytes + add + tables <= self.budget {
                        break;
                    }
                    if let Some(e) = st.resident.remove(&k) {
                        st.brick_bytes -= e.brick.bytes() as u64;
                        st.stats.evictions += 1;
                    }
                }
            }
            missing
        };
        // Level by level, each in Morton order, so that each loading thread's run of bricks
        // is a compact block whose shared store chunks the decoded-chunk cache still holds.
        missing.sort_by_key(|&(l, i)| (l, morton(self.levels[l].layout.coords(i))));
        let loaded: Vec<(BrickKey, Brick)> = missing
            .par_iter()
            .map(|&k| self.load(k).map(|b| (k, b)))
            .collect::<Result<_>>()?;
        let mut st = self.lock();
        let clock = st.clock;
        for (k, b) in loaded {
            st.brick_bytes += b.bytes() as u64;
            st.stats.reads += 1;
            st.stats.read_bytes += b.bytes() as u64;
            st.resident.insert(
                k,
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

    /// Reads brick `key` (and, for `tricubic`, prefilters it over a margin).
    fn load(&self, (level, i): BrickKey) -> Result<Brick> {
        let LevelBricks { source, layout, .. } = &self.levels[level];
        let b = layout.coords(i);
        let (lo, hi) = layout.voxel_box(b);
        let dims = [0, 1, 2].map(|a| hi[a] - lo[a]);
        if self.filter != Interpolation::Tricubic {
            let mut data = vec![0.0f32; dims.iter().product()];
            source.read_box(lo, hi, &mut data)?;
            return Ok(Brick {
                data,
                dims,
                origin: lo,
            });
        }
        let (wlo, whi) = layout.widened_box(b, layout.apron + PREFILTER_MARGIN);
        let wdims = [0, 1, 2].map(|a| whi[a] - wlo[a]);
        let mut wide = vec![0.0f32; wdims.iter().product()];
        source.read_box(wlo, whi, &mut wide)?;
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

/// The Morton (Z-order) code of brick coordinates: their bits interleaved (a layout has
/// fewer than 2^21 bricks per axis: 2^24 grid points over bricks of at least 8).
fn morton(b: [usize; 3]) -> u64 {
    let mut code = 0u64;
    for bit in 0..21 {
        for (a, &c) in b.iter().enumerate() {
            code |= (((c >> bit) & 1) as u64) << (3 * bit + a);
        }
    }
    code
}

/// Bytes in MiB, rounded up, for messages.
fn mib(bytes: u64) -> u64 {
    bytes.div_ceil(1 << 20)
}
