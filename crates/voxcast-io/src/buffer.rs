//! Scalar types as files store them and the typed buffers readers fill.

use std::path::Path;

use voxcast::volume::IntoVoxelData;
use voxcast::{Error, Result, VoxelData, VoxelType, Voxels};

/// Byte order of multi-byte voxels in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Endian {
    /// Least significant byte first (x86, ARM; most files).
    #[default]
    Little,
    /// Most significant byte first (old SGI/Sun files, legacy VTK binary).
    Big,
}

impl Endian {
    /// The byte order of this machine.
    pub fn native() -> Endian {
        if cfg!(target_endian = "little") {
            Endian::Little
        } else {
            Endian::Big
        }
    }
}

/// A scalar type as a file stores it: the voxel types plus 64-bit integers, which voxcast
/// converts on load (to int32 when every value fits, else float64).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Scalar {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    I64,
    U64,
    F32,
    F64,
}

impl Scalar {
    pub(crate) fn size(self) -> usize {
        match self {
            Scalar::U8 | Scalar::I8 => 1,
            Scalar::U16 | Scalar::I16 => 2,
            Scalar::U32 | Scalar::I32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }

    pub(crate) fn name(self) -> &'static str {
        match self {
            Scalar::I64 => "int64",
            Scalar::U64 => "uint64",
            s => s.voxel().map_or("?", |v| v.numpy_name()),
        }
    }

    /// The voxel type stored without conversion, if any.
    pub(crate) fn voxel(self) -> Option<VoxelType> {
        Some(match self {
            Scalar::U8 => VoxelType::U8,
            Scalar::I8 => VoxelType::I8,
            Scalar::U16 => VoxelType::U16,
            Scalar::I16 => VoxelType::I16,
            Scalar::U32 => VoxelType::U32,
            Scalar::I32 => VoxelType::I32,
            Scalar::F32 => VoxelType::F32,
            Scalar::F64 => VoxelType::F64,
            Scalar::I64 | Scalar::U64 => return None,
        })
    }

    pub(crate) fn from_voxel(v: VoxelType) -> Scalar {
        match v {
            VoxelType::U8 => Scalar::U8,
            VoxelType::I8 => Scalar::I8,
            VoxelType::U16 => Scalar::U16,
            VoxelType::I16 => Scalar::I16,
            VoxelType::U32 => Scalar::U32,
            VoxelType::I32 => Scalar::I32,
            VoxelType::F32 => Scalar::F32,
            VoxelType::F64 => Scalar::F64,
        }
    }
}

/// A typed, owned voxel buffer being filled by a reader.
pub(crate) enum Buf {
    U8(Vec<u8>),
    I8(Vec<i8>),
    U16(Vec<u16>),
    I16(Vec<i16>),
    U32(Vec<u32>),
    I32(Vec<i32>),
    I64(Vec<i64>),
    U64(Vec<u64>),
    F32(Vec<f32>),
    F64(Vec<f64>),
}

macro_rules! each_buf {
    ($b:expr, |$v:ident| $body:expr) => {
        match $b {
            Buf::U8($v) => $body,
            Buf::I8($v) => $body,
            Buf::U16($v) => $body,
            Buf::I16($v) => $body,
            Buf::U32($v) => $body,
            Buf::I32($v) => $body,
            Buf::I64($v) => $body,
            Buf::U64($v) => $body,
            Buf::F32($v) => $body,
            Buf::F64($v) => $body,
        }
    };
}
pub(crate) use each_buf;

/// A zero-filled vector that reports allocation failure instead of aborting. `alloc_zeroed`
/// hands out lazily-zeroed pages for large sizes, so an over-claimed size costs nothing until
/// the data really arrive.
fn try_zeroed<T: bytemuck::Zeroable>(n: usize) -> Option<Vec<T>> {
    let layout = std::alloc::Layout::array::<T>(n).ok()?;
    if layout.size() == 0 {
        return Some(Vec::new());
    }
    // SAFETY: the layout is non-zero-sized; a non-null result points to `n` zeroed `T`s
    // (all-zero is a valid `T` by `Zeroable`), allocated by the global allocator with exactly
    // the layout `Vec` uses for capacity `n`.
    unsafe {
        let p = std::alloc::alloc_zeroed(layout) as *mut T;
        if p.is_null() {
            None
        } else {
            let mut v = Vec::from_raw_parts(p, n, n);
            // Before the data arrive, while the zeroed pages are still untouched: reading
            // 150 MB into 4 KiB pages spends about half its time in page faults.
            voxcast::huge_pages::advise_huge_pages(&mut v);
            Some(v)
        }
    }
}

impl Buf {
    /// A zeroed buffer of `n` voxels.
    pub(crate) fn zeroed(s: Scalar, n: usize, path: &Path) -> Result<Buf> {
        let fail = || {
            Error::file(
                path,
                format!(
                    "cannot allocate {} bytes for {} {} voxels",
                    n.saturating_mul(s.size()),
                    n,
                    s.name()
                ),
            )
        };
        Ok(match s {
            Scalar::U8 => Buf::U8(try_zeroed(n).ok_or_else(fail)?),
            Scalar::I8 => Buf::I8(try_zeroed(n).ok_or_else(fail)?),
            Scalar::U16 => Buf::U16(try_zeroed(n).ok_or_else(fail)?),
            Scalar::I16 => Buf::I16(try_zeroed(n).ok_or_else(fail)?),
            Scalar::U32 => Buf::U32(try_zeroed(n).ok_or_else(fail)?),
            Scalar::I32 => Buf::I32(try_zeroed(n).ok_or_else(fail)?),
            Scalar::I64 => Buf::I64(try_zeroed(n).ok_or_else(fail)?),
            Scalar::U64 => Buf::U64(try_zeroed(n).ok_or_else(fail)?),
            Scalar::F32 => Buf::F32(try_zeroed(n).ok_or_else(fail)?),
            Scalar::F64 => Buf::F64(try_zeroed(n).ok_or_else(fail)?),
        })
    }

    /// Copies `bytes` (exactly `n * size` of them) into a new buffer, swapping to native order.
    pub(crate) fn from_bytes(s: Scalar, bytes: &[u8], endian: Endian, path: &Path) -> Result<Buf> {
        let n = bytes.len() / s.size();
        let mut b = Buf::zeroed(s, n, path)?;
        b.bytes_mut().copy_from_slice(&bytes[..n * s.size()]);
        b.to_native(endian);
        Ok(b)
    }

    pub(crate) fn len(&self) -> usize {
        each_buf!(self, |v| v.len())
    }

    pub(crate) fn bytes_mut(&mut self) -> &mut [u8] {
        each_buf!(self, |v| bytemuck::cast_slice_mut(v.as_mut_slice()))
    }

    /// Swaps every voxel's bytes when the file's order is not this machine's.
    pub(crate) fn to_native(&mut self, endian: Endian) {
        if endian == Endian::native() {
            return;
        }
        match self {
            Buf::U8(_) | Buf::I8(_) => {}
            Buf::U16(v) => v.iter_mut().for_each(|x| *x = x.swap_bytes()),
            Buf::I16(v) => v.iter_mut().for_each(|x| *x = x.swap_bytes()),
            Buf::U32(v) => v.iter_mut().for_each(|x| *x = x.swap_bytes()),
            Buf::I32(v) => v.iter_mut().for_each(|x| *x = x.swap_bytes()),
            Buf::I64(v) => v.iter_mut().for_each(|x| *x = x.swap_bytes()),
            Buf::U64(v) => v.iter_mut().for_each(|x| *x = x.swap_bytes()),
            Buf::F32(v) => v
                .iter_mut()
                .for_each(|x| *x = f32::from_bits(x.to_bits().swap_bytes())),
            Buf::F64(v) => v
                .iter_mut()
                .for_each(|x| *x = f64::from_bits(x.to_bits().swap_bytes())),
        }
    }

    /// The buffer as voxel storage. 64-bit integers have no voxel type: they become int32
    /// when every value fits (label maps, categories), else float64, with a warning.
    pub(crate) fn finish(self, warnings: &mut Vec<String>) -> VoxelData {
        fn wide<T: Copy + Into<i128>>(
            v: Vec<T>,
            name: &str,
            warnings: &mut Vec<String>,
        ) -> VoxelData {
            let fits = v.iter().all(|&x| {
                let x: i128 = x.into();
                x >= i32::MIN as i128 && x <= i32::MAX as i128
            });
            if fits {
                warnings.push(format!(
                    "{name} voxels converted to int32 (every value fits)"
                ));
                Voxels::from_vec(
                    v.into_iter()
                        .map(|x| Into::<i128>::into(x) as i32)
                        .collect::<Vec<i32>>(),
                )
                .into_voxel_data()
            } else {
                warnings.push(format!("{name} voxels converted to float64 (values beyond int32; above 2^53 they round)"));
                Voxels::from_vec(
                    v.into_iter()
                        .map(|x| Into::<i128>::into(x) as f64)
                        .collect::<Vec<f64>>(),
                )
                .into_voxel_data()
            }
        }
        match self {
            Buf::U8(v) => Voxels::from_vec(v).into_voxel_data(),
            Buf::I8(v) => Voxels::from_vec(v).into_voxel_data(),
            Buf::U16(v) => Voxels::from_vec(v).into_voxel_data(),
            Buf::I16(v) => Voxels::from_vec(v).into_voxel_data(),
            Buf::U32(v) => Voxels::from_vec(v).into_voxel_data(),
            Buf::I32(v) => Voxels::from_vec(v).into_voxel_data(),
            Buf::F32(v) => Voxels::from_vec(v).into_voxel_data(),
            Buf::F64(v) => Voxels::from_vec(v).into_voxel_data(),
            Buf::I64(v) => wide(v, "int64", warnings),
            Buf::U64(v) => wide(v, "uint64", warnings),
        }
    }
}
