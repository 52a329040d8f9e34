//! The label map: one id per grid point, kept as 8- or 16-bit integers (never as floats, and
//! shared with the volume it came from when that already stores them so).

use crate::error::{Error, Result};
use crate::volume::{Voxel, VoxelData, Voxels};
use crate::with_voxels;

/// The stored ids.
#[derive(Clone)]
pub enum LabelIds {
    /// Ids 0..=255.
    U8(Voxels<u8>),
    /// Ids 0..=65535.
    U16(Voxels<u16>),
}

/// A label id type: u8 or u16.
pub trait LabelId: Copy + Send + Sync + 'static {
    /// The id as a table index.
    fn index(self) -> usize;
}

impl LabelId for u8 {
    #[inline(always)]
    fn index(self) -> usize {
        self as usize
    }
}

impl LabelId for u16 {
    #[inline(always)]
    fn index(self) -> usize {
        self as usize
    }
}

/// Calls `$body` with `$v` bound to the typed id slice of a [`LabelMap`].
#[macro_export]
macro_rules! with_label_ids {
    ($map:expr, |$v:ident| $body:expr) => {
        match $map.ids() {
            $crate::label::LabelIds::U8(x) => {
                let $v = x.as_slice();
                $body
            }
            $crate::label::LabelIds::U16(x) => {
                let $v = x.as_slice();
                $body
            }
        }
    };
}

/// A grid of label ids, x fastest.
#[derive(Clone)]
pub struct LabelMap {
    dims: [usize; 3],
    ids: LabelIds,
    max_id: u16,
}

impl std::fmt::Debug for LabelMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LabelMap")
            .field("dims", &self.dims)
            .field("bytes_per_id", &self.bytes_per_id())
            .field("max_id", &self.max_id)
            .finish()
    }
}

impl LabelMap {
    /// The label map of `data` on a grid of `dims`: 8- and 16-bit unsigned voxels are shared
    /// as they are; any other type must hold whole numbers in 0..=65535 only, which are
    /// stored as u8 (all ≤ 255) or u16. `key` names the source in errors.
    pub fn from_voxels(data: &VoxelData, dims: [usize; 3], key: &str) -> Result<LabelMap> {
        let count = dims[0] * dims[1] * dims[2];
        if data.len() != count {
            return Err(Error::invalid(
                key,
                format!("{} ids stored for a {dims:?} grid", data.len()),
            ));
        }
        let ids = match data {
            VoxelData::U8(v) => LabelIds::U8(v.clone()),
            VoxelData::U16(v) => LabelIds::U16(v.clone()),
            other => with_voxels!(other, |v| convert(v, key)?),
        };
        let max_id = match &ids {
            LabelIds::U8(v) => v.as_slice().iter().copied().max().unwrap_or(0) as u16,
            LabelIds::U16(v) => v.as_slice().iter().copied().max().unwrap_or(0),
        };
        Ok(LabelMap { dims, ids, max_id })
    }

    /// A label map from u8 ids, x fastest (tests, generated maps).
    pub fn from_u8(dims: [usize; 3], ids: Vec<u8>) -> Result<LabelMap> {
        LabelMap::from_voxels(&VoxelData::U8(Voxels::from_vec(ids)), dims, "labels")
    }

    /// Grid points per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The stored ids.
    pub fn ids(&self) -> &LabelIds {
        &self.ids
    }

    /// The largest id present.
    pub fn max_id(&self) -> u16 {
        self.max_id
    }

    /// Bytes one id takes (1 or 2).
    pub fn bytes_per_id(&self) -> usize {
        match self.ids {
            LabelIds::U8(_) => 1,
            LabelIds::U16(_) => 2,
        }
    }

    /// Bytes the ids take in memory.
    pub fn bytes(&self) -> usize {
        self.dims.iter().product::<usize>() * self.bytes_per_id()
    }

    /// The ids present, each with its number of grid points, by increasing id.
    pub fn counts(&self) -> Vec<(u16, u64)> {
        let mut counts = vec![0u64; self.max_id as usize + 1];
        match &self.ids {
            LabelIds::U8(v) => v.as_slice().iter().for_each(|&i| counts[i as usize] += 1),
            LabelIds::U16(v) => v.as_slice().iter().for_each(|&i| counts[i as usize] += 1),
        }
        (0..=self.max_id)
            .zip(counts)
            .filter(|&(_, n)| n > 0)
            .collect()
    }

    /// The id at grid point (i, j, k).
    pub fn get(&self, i: usize, j: usize, k: usize) -> u16 {
        let at = i + self.dims[0] * (j + self.dims[1] * k);
        match &self.ids {
            LabelIds::U8(v) => v.as_slice()[at] as u16,
            LabelIds::U16(v) => v.as_slice()[at],
        }
    }
}

/// Ids of another voxel type, checked to be whole numbers in 0..=65535.
fn convert<T: Voxel>(v: &[T], key: &str) -> Result<LabelIds> {
    let mut max = 0.0f64;
    for (i, x) in v.iter().enumerate() {
        let x = x.to_f64();
        if !(x >= 0.0 && x <= 65535.0 && x.fract() == 0.0) {
            return Err(Error::invalid(
                key,
                format!(
                    "voxel {i} holds {x}: label ids must be whole numbers in 0..=65535 (stored as {})",
                    T::TYPE
                ),
            ));
        }
        max = max.max(x);
    }
    Ok(if max <= 255.0 {
        LabelIds::U8(Voxels::from_vec(
            v.iter().map(|x| x.to_f64() as u8).collect(),
        ))
    } else {
        LabelIds::U16(Voxels::from_vec(
            v.iter().map(|x| x.to_f64() as u16).collect(),
        ))
    })
}
