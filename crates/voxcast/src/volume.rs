//! The volume: a regular grid of scalar samples, its geometry, and typed voxel storage.
//!
//! Voxels stay in their native type (8-bit data stays 8-bit in memory); the renderer
//! converts to `f32` per fetch. Storage is shared (`Arc`) and may be owned by something
//! other than a `Vec` (a memory map, a numpy array), so a volume is never copied to render it.

use std::fmt;
use std::sync::Arc;

use glam::DVec3;

use crate::error::{Error, Result};

/// The largest number of voxels voxcast accepts in one volume (2^36, 64 Gi voxels): anything
/// claiming more is a broken or hostile header, not data.
pub const MAX_VOXELS: u64 = 1 << 36;

/// The scalar type of the stored voxels, named as numpy names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VoxelType {
    /// Unsigned 8-bit.
    U8,
    /// Signed 8-bit.
    I8,
    /// Unsigned 16-bit.
    U16,
    /// Signed 16-bit (CT Hounsfield units).
    I16,
    /// Unsigned 32-bit.
    U32,
    /// Signed 32-bit.
    I32,
    /// 32-bit float.
    F32,
    /// 64-bit float.
    F64,
}

impl VoxelType {
    /// Bytes one voxel of this type takes.
    pub fn size(self) -> usize {
        match self {
            VoxelType::U8 | VoxelType::I8 => 1,
            VoxelType::U16 | VoxelType::I16 => 2,
            VoxelType::U32 | VoxelType::I32 | VoxelType::F32 => 4,
            VoxelType::F64 => 8,
        }
    }

    /// The numpy dtype name ("uint8", "int16", "float32", ...).
    pub fn numpy_name(self) -> &'static str {
        match self {
            VoxelType::U8 => "uint8",
            VoxelType::I8 => "int8",
            VoxelType::U16 => "uint16",
            VoxelType::I16 => "int16",
            VoxelType::U32 => "uint32",
            VoxelType::I32 => "int32",
            VoxelType::F32 => "float32",
            VoxelType::F64 => "float64",
        }
    }

    /// Parses a numpy dtype name; `None` when it is not one voxcast stores.
    pub fn from_numpy_name(name: &str) -> Option<Self> {
        Some(match name {
            "uint8" | "u8" => VoxelType::U8,
            "int8" | "i8" => VoxelType::I8,
            "uint16" | "u16" => VoxelType::U16,
            "int16" | "i16" => VoxelType::I16,
            "uint32" | "u32" => VoxelType::U32,
            "int32" | "i32" => VoxelType::I32,
            "float32" | "f32" => VoxelType::F32,
            "float64" | "f64" => VoxelType::F64,
            _ => return None,
        })
    }
}

impl fmt::Display for VoxelType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.numpy_name())
    }
}

/// A scalar type voxels can be stored in; converts to `f32` for reconstruction.
pub trait Voxel: Copy + PartialOrd + Send + Sync + 'static {
    /// The tag of this type.
    const TYPE: VoxelType;
    /// False for NaN and infinities (always true for integers).
    fn is_finite(self) -> bool;
    /// The value as `f32` (exact for 8/16-bit integers).
    fn to_f32(self) -> f32;
    /// The value as `f64`, for statistics.
    fn to_f64(self) -> f64;
}

macro_rules! impl_voxel {
    ($t:ty, $tag:ident, $finite:expr) => {
        impl Voxel for $t {
            const TYPE: VoxelType = VoxelType::$tag;
            #[inline(always)]
            fn is_finite(self) -> bool {
                let finite: fn($t) -> bool = $finite;
                finite(self)
            }
            #[inline(always)]
            fn to_f32(self) -> f32 {
                self as f32
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
        }
    };
}
impl_voxel!(u8, U8, |_| true);
impl_voxel!(i8, I8, |_| true);
impl_voxel!(u16, U16, |_| true);
impl_voxel!(i16, I16, |_| true);
impl_voxel!(u32, U32, |_| true);
impl_voxel!(i32, I32, |_| true);
impl_voxel!(f32, F32, f32::is_finite);
impl_voxel!(f64, F64, f64::is_finite);

/// Shared, immutable voxel storage: a `Vec`, a memory map or a foreign buffer.
#[derive(Clone)]
pub struct Voxels<T: Voxel> {
    owner: Arc<dyn AsRef<[T]> + Send + Sync>,
}

impl<T: Voxel> Voxels<T> {
    /// Takes ownership of a vector (allocate large ones with
    /// [`crate::huge_pages::vec_with_capacity`] so that gathers from them miss the TLB less).
    pub fn from_vec(v: Vec<T>) -> Self {
        Voxels { owner: Arc::new(v) }
    }

    /// Wraps storage owned elsewhere (a memory map, a numpy array kept alive by `owner`).
    pub fn from_shared(owner: Arc<dyn AsRef<[T]> + Send + Sync>) -> Self {
        Voxels { owner }
    }

    /// The voxels, x fastest, then y, then z.
    #[inline]
    pub fn as_slice(&self) -> &[T] {
        (*self.owner).as_ref()
    }
}

/// Typed voxel storage of one volume.
#[derive(Clone)]
pub enum VoxelData {
    /// Unsigned 8-bit voxels.
    U8(Voxels<u8>),
    /// Signed 8-bit voxels.
    I8(Voxels<i8>),
    /// Unsigned 16-bit voxels.
    U16(Voxels<u16>),
    /// Signed 16-bit voxels.
    I16(Voxels<i16>),
    /// Unsigned 32-bit voxels.
    U32(Voxels<u32>),
    /// Signed 32-bit voxels.
    I32(Voxels<i32>),
    /// 32-bit float voxels.
    F32(Voxels<f32>),
    /// 64-bit float voxels.
    F64(Voxels<f64>),
}

/// Calls `$body` with `$v` bound to the typed `&[T]` of a `VoxelData`.
#[macro_export]
macro_rules! with_voxels {
    ($data:expr, |$v:ident| $body:expr) => {
        match $data {
            $crate::volume::VoxelData::U8(x) => {
                let $v = x.as_slice();
                $body
            }
            $crate::volume::VoxelData::I8(x) => {
                let $v = x.as_slice();
                $body
            }
            $crate::volume::VoxelData::U16(x) => {
                let $v = x.as_slice();
                $body
            }
            $crate::volume::VoxelData::I16(x) => {
                let $v = x.as_slice();
                $body
            }
            $crate::volume::VoxelData::U32(x) => {
                let $v = x.as_slice();
                $body
            }
            $crate::volume::VoxelData::I32(x) => {
                let $v = x.as_slice();
                $body
            }
            $crate::volume::VoxelData::F32(x) => {
                let $v = x.as_slice();
                $body
            }
            $crate::volume::VoxelData::F64(x) => {
                let $v = x.as_slice();
                $body
            }
        }
    };
}

impl VoxelData {
    /// The stored scalar type.
    pub fn voxel_type(&self) -> VoxelType {
        match self {
            VoxelData::U8(_) => VoxelType::U8,
            VoxelData::I8(_) => VoxelType::I8,
            VoxelData::U16(_) => VoxelType::U16,
            VoxelData::I16(_) => VoxelType::I16,
            VoxelData::U32(_) => VoxelType::U32,
            VoxelData::I32(_) => VoxelType::I32,
            VoxelData::F32(_) => VoxelType::F32,
            VoxelData::F64(_) => VoxelType::F64,
        }
    }

    /// Number of voxels stored.
    pub fn len(&self) -> usize {
        with_voxels!(self, |v| v.len())
    }

    /// True when no voxel is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The voxel at linear index `i` as `f32`.
    pub fn get_f32(&self, i: usize) -> f32 {
        with_voxels!(self, |v| v[i].to_f32())
    }

    /// The voxels as `&[T]` when `T` is the stored type.
    pub fn typed<T: Voxel>(&self) -> Option<&[T]> {
        fn cast<T: Voxel, U: Voxel>(x: &Voxels<U>) -> Option<&[T]> {
            (x as &dyn std::any::Any)
                .downcast_ref::<Voxels<T>>()
                .map(Voxels::as_slice)
        }
        match self {
            VoxelData::U8(x) => cast(x),
            VoxelData::I8(x) => cast(x),
            VoxelData::U16(x) => cast(x),
            VoxelData::I16(x) => cast(x),
            VoxelData::U32(x) => cast(x),
            VoxelData::I32(x) => cast(x),
            VoxelData::F32(x) => cast(x),
            VoxelData::F64(x) => cast(x),
        }
    }
}

/// Geometry of a regular grid: grid points, spacing and the index → world map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// Grid points per axis (x, y, z).
    pub dims: [usize; 3],
    /// Distance between neighbouring grid points per axis, world units (mm for medical data).
    pub spacing: [f64; 3],
    /// World position of grid point (0, 0, 0).
    pub origin: [f64; 3],
    /// `direction[a]` is the world (LPS) unit vector of grid axis a (i, j, k); identity for
    /// synthetic data. Rendering works along the grid axes (see the scene schema); this is
    /// kept for orientation-aware views and for writing files back.
    pub direction: [[f64; 3]; 3],
}

impl Grid {
    /// A grid with identity direction.
    pub fn new(dims: [usize; 3], spacing: [f64; 3], origin: [f64; 3]) -> Result<Grid> {
        let grid = Grid {
            dims,
            spacing,
            origin,
            direction: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        };
        grid.validate()?;
        Ok(grid)
    }

    /// Checks dims and spacing are usable: every axis at least one point, the total within
    /// [`MAX_VOXELS`], spacing finite and positive.
    pub fn validate(&self) -> Result<()> {
        if self.dims.iter().any(|&d| d == 0) {
            return Err(Error::invalid(
                "volume.dims",
                format!(
                    "every axis needs at least one grid point, got {:?}",
                    self.dims
                ),
            ));
        }
        let total = self
            .dims
            .iter()
            .try_fold(1u64, |acc, &d| acc.checked_mul(d as u64));
        match total {
            Some(n) if n <= MAX_VOXELS => {}
            _ => {
                return Err(Error::invalid(
                    "volume.dims",
                    format!(
                        "{:?} is more than the {} voxels voxcast accepts",
                        self.dims, MAX_VOXELS
                    ),
                ))
            }
        }
        if self.spacing.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::invalid(
                "volume.spacing",
                format!("must be finite and positive, got {:?}", self.spacing),
            ));
        }
        if self.origin.iter().any(|o| !o.is_finite()) {
            return Err(Error::invalid(
                "volume.origin",
                format!("must be finite, got {:?}", self.origin),
            ));
        }
        Ok(())
    }

    /// Total number of grid points.
    pub fn voxel_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// One voxel length: the smallest spacing component (the unit of steps in scenes).
    pub fn voxel_length(&self) -> f64 {
        self.spacing[0].min(self.spacing[1]).min(self.spacing[2])
    }

    /// The world-space box from the first grid point to the last (not half a voxel beyond).
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let lo = DVec3::from(self.origin);
        let ext = DVec3::new(
            (self.dims[0] - 1) as f64 * self.spacing[0],
            (self.dims[1] - 1) as f64 * self.spacing[1],
            (self.dims[2] - 1) as f64 * self.spacing[2],
        );
        (lo, lo + ext)
    }

    /// Linear index of grid point (i, j, k), x fastest.
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }
}

/// Minimum and maximum of the finite voxel values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueRange {
    /// Smallest finite value.
    pub min: f64,
    /// Largest finite value.
    pub max: f64,
}

impl ValueRange {
    /// `max - min`, or 1 for a constant volume so that normalising never divides by zero.
    pub fn span(&self) -> f64 {
        let s = self.max - self.min;
        if s > 0.0 {
            s
        } else {
            1.0
        }
    }
}

/// A volume: grid geometry, typed voxels and their value range.
#[derive(Clone)]
pub struct Volume {
    grid: Grid,
    data: VoxelData,
    range: ValueRange,
    non_finite: usize,
    /// The label map on this grid, when the scene gives one (see [`crate::label`]).
    labels: Option<Arc<crate::label::LabelMap>>,
    /// Channels 1.. of a multi-channel volume on this grid, of this voxel type (this volume's
    /// own voxels are channel 0; see [`crate::channel`]).
    channels: Vec<Arc<Volume>>,
}

impl fmt::Debug for Volume {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Volume")
            .field("grid", &self.grid)
            .field("type", &self.data.voxel_type())
            .field("range", &self.range)
            .finish()
    }
}

impl Volume {
    /// Builds a volume, checking that the storage holds exactly one value per grid point and
    /// that at least one value is finite (an all-NaN volume has nothing to render).
    pub fn new(grid: Grid, data: VoxelData) -> Result<Volume> {
        grid.validate()?;
        if data.len() != grid.voxel_count() {
            return Err(Error::invalid(
                "volume",
                format!(
                    "{} voxels stored for a {:?} grid ({} grid points)",
                    data.len(),
                    grid.dims,
                    grid.voxel_count()
                ),
            ));
        }
        let (range, non_finite) = with_voxels!(&data, |v| value_range(v));
        let range = range.ok_or_else(|| {
            Error::invalid("volume", "no finite voxel value (all NaN or infinite)")
        })?;
        Ok(Volume {
            grid,
            data,
            range,
            non_finite,
            labels: None,
            channels: Vec::new(),
        })
    }

    /// The geometry and value range of a volume whose voxels stay elsewhere (bricks read on
    /// demand, `crate::brick`): `data()` is empty, of the stored type.
    pub fn without_voxels(grid: Grid, voxel_type: VoxelType, range: ValueRange) -> Result<Volume> {
        // Every check but the in-memory voxel limit, which bricked volumes exist to pass.
        let mut probe = grid.clone();
        probe.dims = [2, 2, 2];
        probe.validate()?;
        if grid.dims.iter().any(|&n| n == 0) {
            return Err(Error::invalid(
                "volume.dims",
                format!("{:?} has an empty axis", grid.dims),
            ));
        }
        if !(range.min <= range.max) {
            return Err(Error::invalid(
                "volume",
                "no finite voxel value (all NaN or infinite)",
            ));
        }
        let data = match voxel_type {
            VoxelType::U8 => VoxelData::U8(Voxels::from_vec(Vec::new())),
            VoxelType::I8 => VoxelData::I8(Voxels::from_vec(Vec::new())),
            VoxelType::U16 => VoxelData::U16(Voxels::from_vec(Vec::new())),
            VoxelType::I16 => VoxelData::I16(Voxels::from_vec(Vec::new())),
            VoxelType::U32 => VoxelData::U32(Voxels::from_vec(Vec::new())),
            VoxelType::I32 => VoxelData::I32(Voxels::from_vec(Vec::new())),
            VoxelType::F32 => VoxelData::F32(Voxels::from_vec(Vec::new())),
            VoxelType::F64 => VoxelData::F64(Voxels::from_vec(Vec::new())),
        };
        Ok(Volume {
            grid,
            data,
            range,
            non_finite: 0,
            labels: None,
            channels: Vec::new(),
        })
    }

    /// This volume with the value range `range` in place of its own, which `range` must
    /// contain: a part of a larger volume classifies over the whole's range
    /// ([`crate::portion`]).
    pub fn with_range(mut self, range: ValueRange) -> Result<Volume> {
        if !(range.min <= self.range.min && self.range.max <= range.max) {
            return Err(Error::invalid(
                "volume",
                format!(
                    "range {}..{} does not contain the voxels' {}..{}",
                    range.min, range.max, self.range.min, self.range.max
                ),
            ));
        }
        self.range = range;
        Ok(self)
    }

    /// A copy of the grid points `[lo, hi)` per axis, placed where they sit in this volume
    /// (its origin moved to point `lo`), with its own value range.
    pub fn region(&self, lo: [usize; 3], hi: [usize; 3]) -> Result<Volume> {
        let dims = self.grid.dims;
        if (0..3).any(|a| !(lo[a] < hi[a] && hi[a] <= dims[a])) {
            return Err(Error::invalid(
                "volume",
                format!("region {lo:?}..{hi:?} is not inside the {dims:?} grid"),
            ));
        }
        let size = [0, 1, 2].map(|a| hi[a] - lo[a]);
        let mut grid = self.grid.clone();
        grid.dims = size;
        for a in 0..3 {
            for (o, d) in grid.origin.iter_mut().zip(self.grid.direction[a]) {
                *o += d * lo[a] as f64 * self.grid.spacing[a];
            }
        }
        with_voxels!(&self.data, |v| {
            let mut out = Vec::with_capacity(size[0] * size[1] * size[2]);
            for k in lo[2]..hi[2] {
                for j in lo[1]..hi[1] {
                    let row = self.grid.index(lo[0], j, k);
                    out.extend_from_slice(&v[row..row + size[0]]);
                }
            }
            Volume::from_vec(grid, out)
        })
    }

    /// Builds a volume from a vector of voxels, x fastest.
    pub fn from_vec<T: Voxel>(grid: Grid, v: Vec<T>) -> Result<Volume>
    where
        Voxels<T>: IntoVoxelData,
    {
        Volume::new(grid, Voxels::from_vec(v).into_voxel_data())
    }

    /// The grid geometry.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Replaces the geometry (spacing, origin, direction) keeping the voxels; dims must match.
    pub fn with_geometry(mut self, grid: Grid) -> Result<Volume> {
        grid.validate()?;
        if grid.dims != self.grid.dims {
            return Err(Error::invalid(
                "volume.dims",
                format!(
                    "{:?} does not match the data's {:?}",
                    grid.dims, self.grid.dims
                ),
            ));
        }
        // The channels share the grid: they move with it.
        self.channels = std::mem::take(&mut self.channels)
            .into_iter()
            .map(|c| Ok(Arc::new(Volume::clone(&c).with_geometry(grid)?)))
            .collect::<Result<_>>()?;
        self.grid = grid;
        Ok(self)
    }

    /// The volume with `labels` as its label map; the map's grid must be this one's.
    pub fn with_labels(mut self, labels: Arc<crate::label::LabelMap>) -> Result<Volume> {
        if labels.dims() != self.grid.dims {
            return Err(Error::invalid(
                "labels.source",
                format!(
                    "the label grid {:?} does not match the volume's {:?}",
                    labels.dims(),
                    self.grid.dims
                ),
            ));
        }
        self.labels = Some(labels);
        Ok(self)
    }

    /// The label map on this grid, if any.
    pub fn labels(&self) -> Option<&Arc<crate::label::LabelMap>> {
        self.labels.as_ref()
    }

    /// The volume with `channels` as its channels 1.. (this one is channel 0): each on this
    /// grid's points and of this voxel type, at most [`crate::channel::MAX_CHANNELS`] in all.
    pub fn with_channels(mut self, channels: Vec<Arc<Volume>>) -> Result<Volume> {
        let count = channels.len() + 1;
        if count > crate::channel::MAX_CHANNELS {
            return Err(Error::invalid(
                "channels",
                format!(
                    "{count} channels; voxcast renders at most {}",
                    crate::channel::MAX_CHANNELS
                ),
            ));
        }
        for (i, c) in channels.iter().enumerate() {
            let at = format!("channels[{}]", i + 1);
            if c.grid.dims != self.grid.dims {
                return Err(Error::invalid(
                    at,
                    format!(
                        "a {:?} grid, where channel 0's is {:?} (channels share one grid)",
                        c.grid.dims, self.grid.dims
                    ),
                ));
            }
            let (a, b) = (c.data.voxel_type(), self.data.voxel_type());
            if a != b {
                return Err(Error::invalid(
                    at,
                    format!(
                        "{a} voxels, where channel 0's are {b} (channels share one voxel type)"
                    ),
                ));
            }
            if !c.channels.is_empty() {
                return Err(Error::invalid(at, "a channel cannot itself hold channels"));
            }
        }
        self.channels = channels;
        Ok(self)
    }

    /// How many channels the volume has (1 for a scalar volume).
    pub fn channel_count(&self) -> usize {
        1 + self.channels.len()
    }

    /// Channels 1.. (channel 0 is this volume's own voxels).
    pub fn extra_channels(&self) -> &[Arc<Volume>] {
        &self.channels
    }

    /// The volume without its channels 1.. (what a single-channel scene renders).
    pub fn without_channels(mut self) -> Volume {
        self.channels.clear();
        self
    }

    /// The typed voxels.
    pub fn data(&self) -> &VoxelData {
        &self.data
    }

    /// Minimum and maximum finite value.
    pub fn range(&self) -> ValueRange {
        self.range
    }

    /// How many voxels are NaN or infinite (they reconstruct as the range's minimum).
    pub fn non_finite_count(&self) -> usize {
        self.non_finite
    }

    /// Bytes the voxels take in memory.
    pub fn bytes(&self) -> usize {
        self.data.len() * self.data.voxel_type().size()
    }
}

/// Wraps typed storage into the `VoxelData` enum.
pub trait IntoVoxelData {
    /// The tagged storage.
    fn into_voxel_data(self) -> VoxelData;
}

macro_rules! impl_into {
    ($t:ty, $tag:ident) => {
        impl IntoVoxelData for Voxels<$t> {
            fn into_voxel_data(self) -> VoxelData {
                VoxelData::$tag(self)
            }
        }
    };
}
impl_into!(u8, U8);
impl_into!(i8, I8);
impl_into!(u16, U16);
impl_into!(i16, I16);
impl_into!(u32, U32);
impl_into!(i32, I32);
impl_into!(f32, F32);
impl_into!(f64, F64);

fn value_range<T: Voxel>(v: &[T]) -> (Option<ValueRange>, usize) {
    use rayon::prelude::*;
    // Chunks in parallel, compared in the native type: a 512×512×300 int16 volume scans in
    // milliseconds instead of converting every voxel to f64.
    let partial: Vec<(Option<(T, T)>, usize)> = v
        .par_chunks(1 << 16)
        .map(|chunk| {
            let mut range: Option<(T, T)> = None;
            let mut bad = 0usize;
            for &x in chunk {
                if !x.is_finite() {
                    bad += 1;
                    continue;
                }
                range = Some(match range {
                    None => (x, x),
                    Some((lo, hi)) => (if x < lo { x } else { lo }, if x > hi { x } else { hi }),
                });
            }
            (range, bad)
        })
        .collect();
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut bad = 0usize;
    for (range, b) in partial {
        bad += b;
        if let Some((l, h)) = range {
            lo = lo.min(l.to_f64());
            hi = hi.max(h.to_f64());
        }
    }
    if lo <= hi {
        (Some(ValueRange { min: lo, max: hi }), bad)
    } else {
        (None, bad)
    }
}

/// Mean of the finite values, summed in double precision.
pub fn mean(volume: &Volume) -> f64 {
    with_voxels!(volume.data(), |v| {
        let (mut sum, mut n) = (0.0f64, 0usize);
        for x in v {
            let x = x.to_f64();
            if x.is_finite() {
                sum += x;
                n += 1;
            }
        }
        if n == 0 {
            f64::NAN
        } else {
            sum / n as f64
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_mismatched_storage_and_absurd_dims() {
        let g = Grid::new([2, 2, 2], [1.0; 3], [0.0; 3]).unwrap();
        assert!(Volume::from_vec(g, vec![0u8; 7]).is_err());
        assert!(Grid::new([100_000, 100_000, 100_000], [1.0; 3], [0.0; 3]).is_err());
        assert!(Grid::new([0, 2, 2], [1.0; 3], [0.0; 3]).is_err());
        assert!(Grid::new([2, 2, 2], [1.0, -1.0, 1.0], [0.0; 3]).is_err());
    }

    #[test]
    fn range_ignores_nan_and_all_nan_is_an_error() {
        let g = Grid::new([2, 1, 1], [1.0; 3], [0.0; 3]).unwrap();
        let v = Volume::from_vec(g, vec![f32::NAN, 3.0]).unwrap();
        assert_eq!(v.range(), ValueRange { min: 3.0, max: 3.0 });
        assert_eq!(v.non_finite_count(), 1);
        assert!(Volume::from_vec(g, vec![f32::NAN, f32::NAN]).is_err());
    }

    #[test]
    fn bounds_run_from_first_to_last_grid_point() {
        let g = Grid::new([3, 5, 2], [0.5, 1.0, 2.0], [1.0, 0.0, -1.0]).unwrap();
        let (lo, hi) = g.bounds();
        assert_eq!(lo, DVec3::new(1.0, 0.0, -1.0));
        assert_eq!(hi, DVec3::new(2.0, 4.0, 1.0));
        assert_eq!(g.voxel_length(), 0.5);
    }
}
