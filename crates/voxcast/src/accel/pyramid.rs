//! Volume pyramids [DH92]: mean, minimum and maximum of the data over cells of 2ˡ voxels per
//! edge, level by level (each level a 2× reduction of the one below; level 0 is the data
//! itself and is not copied). Built once per volume; what the transfer function makes of
//! each cell (its largest opacity, its RGBα range) is [`PyramidClass`], rebuilt per transfer
//! function in O(1) per cell through [`RangeTable`].
//!
//! Bytes: three f32 per cell of every coarser level, 12 · (1/8 + 1/64 + …) ≈ 1.71 bytes per
//! voxel (43% of a float32 volume, 171% of a uint8 one); the per-transfer-function tables add
//! two f32 per cell (≈ 1.14 bytes per voxel).

use glam::{Vec3A, Vec4};
use rayon::prelude::*;

use crate::transfer::Lut;
use crate::volume::Voxel;

/// Most levels above the data: level 5 cells are 32³ voxels, beyond which a coarse sample
/// stands for more than any of the lossy techniques gains from.
pub const MAX_LEVELS: usize = 5;

/// One level of the pyramid: per cell of `scale`³ voxels, the mean of its voxels and the
/// minimum and maximum over them and the next voxel up each axis (so the bounds hold the
/// trilinear field over the closed cell, as the macrocells do).
#[derive(Clone, Debug)]
pub struct Level {
    /// Cells per axis.
    pub dims: [usize; 3],
    /// Voxels per cell edge (2ˡ).
    pub scale: usize,
    /// Mean of the voxels in each cell, x fastest.
    pub mean: Vec<f32>,
    /// Minimum over each cell's voxels and its upper neighbours (NaN ignored).
    pub min: Vec<f32>,
    /// Maximum over the same voxels.
    pub max: Vec<f32>,
    /// n − 1 per axis nudged down, for clamped trilinear lookups.
    limit: Vec3A,
}

impl Level {
    /// Linear index of cell (i, j, k).
    #[inline(always)]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// The cell holding fine grid position `p` (clamped onto the level), as coordinates.
    #[inline(always)]
    pub fn cell_of(&self, p: Vec3A) -> [usize; 3] {
        // 1/scale is exact (a power of two), so this is the division, without dividing.
        let s = 1.0 / self.scale as f32;
        let c = |x: f32, n: usize| ((x * s).max(0.0) as usize).min(n - 1);
        [
            c(p.x, self.dims[0]),
            c(p.y, self.dims[1]),
            c(p.z, self.dims[2]),
        ]
    }

    /// The closed box of cell `c` in fine grid indices, lower and upper corner.
    #[inline(always)]
    pub fn cell_box(&self, c: [usize; 3]) -> (Vec3A, Vec3A) {
        let c = Vec3A::new(c[0] as f32, c[1] as f32, c[2] as f32);
        let s = self.scale as f32;
        (c * s, (c + 1.0) * s)
    }

    /// The trilinear interpolation of the mean level at fine grid position `p`: cell means sit
    /// at their cells' centres, (c + ½)·scale − ½ in fine indices.
    #[inline]
    pub fn value(&self, p: Vec3A) -> f32 {
        let s = self.scale as f32;
        let q = (p - Vec3A::splat(0.5 * (s - 1.0))) / s;
        let ([i, j, k], f) = crate::sample::cells(q, self.limit);
        let (i, j, k) = (i as usize, j as usize, k as usize);
        let (sy, sz) = (self.dims[0], self.dims[0] * self.dims[1]);
        let b = self.index(i, j, k);
        let m = &self.mean;
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let x00 = lerp(m[b], m[b + 1], f.x);
        let x10 = lerp(m[b + sy], m[b + sy + 1], f.x);
        let x01 = lerp(m[b + sz], m[b + sz + 1], f.x);
        let x11 = lerp(m[b + sy + sz], m[b + sy + sz + 1], f.x);
        lerp(lerp(x00, x10, f.y), lerp(x01, x11, f.y), f.z)
    }

    /// The gradient of the mean level at `p` by central differences one cell either side, per
    /// world unit (`inv_two_spacing` as for [`crate::sample::Field::gradient`]).
    #[inline]
    pub fn gradient(&self, p: Vec3A, inv_two_spacing: Vec3A) -> Vec3A {
        let s = self.scale as f32;
        let d = |e: Vec3A| self.value(p + e * s) - self.value(p - e * s);
        Vec3A::new(d(Vec3A::X), d(Vec3A::Y), d(Vec3A::Z)) * inv_two_spacing / s
    }

    /// Bytes held (mean, min, max).
    pub fn bytes(&self) -> usize {
        self.mean.len() * 12
    }
}

/// Mean, minimum and maximum pyramids of one volume, levels 1 … [`MAX_LEVELS`] (level 0 is
/// the data).
#[derive(Clone, Debug)]
pub struct Pyramid {
    /// Levels 1, 2, …: `levels[l − 1]` is level l.
    pub levels: Vec<Level>,
}

/// Voxels of cell `c` along an axis of `n` voxels at `scale`.
fn count(c: usize, scale: usize, n: usize) -> usize {
    ((c + 1) * scale).min(n) - c * scale
}

impl Pyramid {
    /// Builds the levels over `data` (grid `dims`, x fastest) while every axis keeps at least
    /// two cells (so that levels interpolate trilinearly), at most [`MAX_LEVELS`].
    pub fn build<T: Voxel>(data: &[T], dims: [usize; 3]) -> Pyramid {
        let mut levels: Vec<Level> = Vec::new();
        for l in 1..=MAX_LEVELS {
            let scale = 1usize << l;
            let ldims = dims.map(|n| n.div_ceil(scale));
            if ldims.iter().any(|&n| n < 2) {
                break;
            }
            let level = match levels.last() {
                None => from_voxels(data, dims, ldims),
                Some(below) => from_level(below, dims, ldims),
            };
            levels.push(level);
        }
        Pyramid { levels }
    }

    /// Number of levels above the data.
    pub fn len(&self) -> usize {
        self.levels.len()
    }

    /// True when the volume is too small for any coarser level.
    pub fn is_empty(&self) -> bool {
        self.levels.is_empty()
    }

    /// Level `l` ≥ 1.
    #[inline(always)]
    pub fn level(&self, l: usize) -> &Level {
        &self.levels[l - 1]
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.levels.iter().map(Level::bytes).sum()
    }
}

fn finish(dims: [usize; 3], scale: usize, cells: Vec<(f32, f32, f32)>) -> Level {
    let mut mean = Vec::with_capacity(cells.len());
    let mut min = Vec::with_capacity(cells.len());
    let mut max = Vec::with_capacity(cells.len());
    for (a, lo, hi) in cells {
        mean.push(a);
        min.push(lo);
        max.push(hi);
    }
    Level {
        dims,
        scale,
        mean,
        min,
        max,
        limit: crate::sample::cell_limit(dims),
    }
}

/// Level 1 from the voxels: the mean of each 2³ cell, bounds over 3³ (the cell and its upper
/// neighbours, clamped to the grid).
fn from_voxels<T: Voxel>(data: &[T], dims: [usize; 3], ldims: [usize; 3]) -> Level {
    let [lx, ly, lz] = ldims;
    let idx = |i: usize, j: usize, k: usize| i + dims[0] * (j + dims[1] * k);
    let cells: Vec<(f32, f32, f32)> = (0..lx * ly * lz)
        .into_par_iter()
        .map(|c| {
            let cc = [c % lx, (c / lx) % ly, c / (lx * ly)];
            let (mut sum, mut n) = (0.0f64, 0usize);
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            let r = |a: usize| 2 * cc[a]..=(2 * cc[a] + 2).min(dims[a] - 1);
            for k in r(2) {
                for j in r(1) {
                    for i in r(0) {
                        let v = data[idx(i, j, k)].to_f32();
                        lo = lo.min(v);
                        hi = hi.max(v);
                        if i < 2 * cc[0] + 2 && j < 2 * cc[1] + 2 && k < 2 * cc[2] + 2 {
                            sum += v as f64;
                            n += 1;
                        }
                    }
                }
            }
            ((sum / n as f64) as f32, lo, hi)
        })
        .collect();
    finish(ldims, 2, cells)
}

/// Level l + 1 from level l: means weighted by the voxels each child holds (cells on the
/// upper faces may be partial), bounds over the children (whose bounds overlap by one voxel,
/// which is exactly the parent's upper neighbour).
fn from_level(below: &Level, dims: [usize; 3], ldims: [usize; 3]) -> Level {
    let [lx, ly, lz] = ldims;
    let cs = below.scale;
    let cells: Vec<(f32, f32, f32)> = (0..lx * ly * lz)
        .into_par_iter()
        .map(|c| {
            let cc = [c % lx, (c / lx) % ly, c / (lx * ly)];
            let (mut sum, mut n) = (0.0f64, 0usize);
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            let r = |a: usize| 2 * cc[a]..(2 * cc[a] + 2).min(below.dims[a]);
            for k in r(2) {
                for j in r(1) {
                    for i in r(0) {
                        let b = below.index(i, j, k);
                        let w =
                            count(i, cs, dims[0]) * count(j, cs, dims[1]) * count(k, cs, dims[2]);
                        sum += below.mean[b] as f64 * w as f64;
                        n += w;
                        lo = lo.min(below.min[b]);
                        hi = hi.max(below.max[b]);
                    }
                }
            }
            ((sum / n as f64) as f32, lo, hi)
        })
        .collect();
    finish(ldims, cs * 2, cells)
}

/// Range-minimum and range-maximum queries over a table's RGBα entries in O(1): a sparse
/// table of 2ᵏ-long windows per channel (log₂ n rows of n entries each, min and max).
#[derive(Clone, Debug)]
pub struct RangeTable {
    min: Vec<Vec<Vec4>>,
    max: Vec<Vec<Vec4>>,
}

impl RangeTable {
    /// The table over `entries` (non-empty).
    pub fn new(entries: &[Vec4]) -> RangeTable {
        let mut min = vec![entries.to_vec()];
        let mut max = vec![entries.to_vec()];
        let mut w = 1;
        while 2 * w <= entries.len() {
            let (pmin, pmax) = (&min[min.len() - 1], &max[max.len() - 1]);
            let n = entries.len() + 1 - 2 * w;
            let nmin: Vec<Vec4> = (0..n).map(|i| pmin[i].min(pmin[i + w])).collect();
            let nmax: Vec<Vec4> = (0..n).map(|i| pmax[i].max(pmax[i + w])).collect();
            min.push(nmin);
            max.push(nmax);
            w *= 2;
        }
        RangeTable { min, max }
    }

    /// Per-channel (min, max) over entries `a..=b` (a ≤ b).
    #[inline]
    pub fn query(&self, a: usize, b: usize) -> (Vec4, Vec4) {
        let len = b - a + 1;
        let k = (usize::BITS - 1 - len.leading_zeros()) as usize;
        let j = b + 1 - (1 << k);
        (
            self.min[k][a].min(self.min[k][j]),
            self.max[k][a].max(self.max[k][j]),
        )
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        16 * self
            .min
            .iter()
            .chain(&self.max)
            .map(Vec::len)
            .sum::<usize>()
    }
}

/// What one transfer function makes of each pyramid cell: the largest opacity and the RGBα
/// range (largest channel's max − min) over the cell's value bounds, both per
/// `unit_distance` (the uncorrected table), per level.
#[derive(Clone, Debug)]
pub struct PyramidClass {
    /// Per level (index l − 1), per cell: max α.
    pub max_alpha: Vec<Vec<f32>>,
    /// Per level, per cell: max over R α, G α, B α, α of (max − min).
    pub range: Vec<Vec<f32>>,
    /// Bytes of the range table used to build them (kept for the memory report).
    table_bytes: usize,
}

impl PyramidClass {
    /// Classifies every cell of `pyramid` under `lut` (the table at unit distance).
    pub fn build(pyramid: &Pyramid, lut: &Lut) -> PyramidClass {
        let table = RangeTable::new(lut.entries());
        let mut max_alpha = Vec::with_capacity(pyramid.len());
        let mut range = Vec::with_capacity(pyramid.len());
        for level in &pyramid.levels {
            let (a, r): (Vec<f32>, Vec<f32>) = level
                .min
                .par_iter()
                .zip(level.max.par_iter())
                .map(|(&lo, &hi)| {
                    if !(lo <= hi) {
                        // Only NaN voxels: they classify as the table's first entry.
                        return (lut.entries()[0].w, 0.0);
                    }
                    let (mn, mx) = table.query(lut.index_of(lo), lut.index_of(hi));
                    (mx.w, (mx - mn).max_element())
                })
                .unzip();
            max_alpha.push(a);
            range.push(r);
        }
        PyramidClass {
            max_alpha,
            range,
            table_bytes: table.bytes(),
        }
    }

    /// Bytes held (the range table is dropped after the build; see [`Self::table_bytes`]).
    pub fn bytes(&self) -> usize {
        4 * self
            .max_alpha
            .iter()
            .chain(&self.range)
            .map(Vec::len)
            .sum::<usize>()
    }

    /// Bytes the range table took while building (transient).
    pub fn table_bytes(&self) -> usize {
        self.table_bytes
    }
}
