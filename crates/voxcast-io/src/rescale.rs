//! Applying a stored-value rescale (value = stored × slope + intercept, as NIfTI's
//! `scl_slope`/`scl_inter` and DICOM's RescaleSlope/RescaleIntercept) into a suitable type.
//!
//! Policy: integer data with an integer slope and intercept stay integer, in the stored type
//! when the rescaled range fits it, else int16, else int32 (so 12-bit CT stored as uint16
//! with intercept −1024 becomes int16 Hounsfield units). Anything else becomes float32
//! (float64 for float64 or 32-bit integer input, whose values float32 would round).

use voxcast::volume::{IntoVoxelData, Voxel};
use voxcast::{with_voxels, VoxelData, VoxelType, Voxels};

use crate::Rescale;

fn is_int(x: f64) -> bool {
    x.fract() == 0.0 && x.abs() < 2f64.powi(31)
}

fn int_range(t: VoxelType) -> Option<(f64, f64)> {
    Some(match t {
        VoxelType::U8 => (0.0, 255.0),
        VoxelType::I8 => (-128.0, 127.0),
        VoxelType::U16 => (0.0, 65535.0),
        VoxelType::I16 => (-32768.0, 32767.0),
        VoxelType::U32 => (0.0, u32::MAX as f64),
        VoxelType::I32 => (i32::MIN as f64, i32::MAX as f64),
        _ => return None,
    })
}

fn map<T: Voxel, U: Copy + Send + Sync + 'static>(v: &[T], f: impl Fn(f64) -> U + Sync) -> Vec<U> {
    let mut out = voxcast::huge_pages::vec_with_capacity(v.len());
    out.extend(v.iter().map(|x| f(x.to_f64())));
    out
}

/// Applies `slope`/`intercept` to the data. Returns the data unchanged (and `None`) for the
/// identity, or when slope is 0 or not finite (both formats define that as "no scaling").
pub fn apply(data: VoxelData, slope: f64, intercept: f64) -> (VoxelData, Option<Rescale>) {
    if !slope.is_finite()
        || slope == 0.0
        || !intercept.is_finite()
        || (slope == 1.0 && intercept == 0.0)
    {
        return (data, None);
    }
    let stored = data.voxel_type();
    let (lo, hi) = with_voxels!(&data, |v| {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for x in v {
            let x = x.to_f64();
            if x.is_finite() {
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
        (lo, hi)
    });
    let (a, b) = (lo * slope + intercept, hi * slope + intercept);
    let (rlo, rhi) = (a.min(b), a.max(b));
    let target = if int_range(stored).is_some() && is_int(slope) && is_int(intercept) {
        [stored, VoxelType::I16, VoxelType::I32]
            .into_iter()
            .find(|&t| int_range(t).is_some_and(|(tl, th)| rlo >= tl && rhi <= th))
            .unwrap_or(VoxelType::F64)
    } else if matches!(stored, VoxelType::F64 | VoxelType::I32 | VoxelType::U32) {
        VoxelType::F64
    } else {
        VoxelType::F32
    };
    let f = move |x: f64| x * slope + intercept;
    let out = with_voxels!(&data, |v| match target {
        VoxelType::U8 => Voxels::from_vec(map(v, |x| f(x) as u8)).into_voxel_data(),
        VoxelType::I8 => Voxels::from_vec(map(v, |x| f(x) as i8)).into_voxel_data(),
        VoxelType::U16 => Voxels::from_vec(map(v, |x| f(x) as u16)).into_voxel_data(),
        VoxelType::I16 => Voxels::from_vec(map(v, |x| f(x) as i16)).into_voxel_data(),
        VoxelType::U32 => Voxels::from_vec(map(v, |x| f(x) as u32)).into_voxel_data(),
        VoxelType::I32 => Voxels::from_vec(map(v, |x| f(x) as i32)).into_voxel_data(),
        VoxelType::F32 => Voxels::from_vec(map(v, |x| f(x) as f32)).into_voxel_data(),
        VoxelType::F64 => Voxels::from_vec(map(v, f)).into_voxel_data(),
    });
    (
        out,
        Some(Rescale {
            slope,
            intercept,
            stored,
            result: target,
        }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_rescale_stays_integer_and_fractional_goes_float() {
        let d = Voxels::from_vec(vec![0u16, 1000, 4095]).into_voxel_data();
        let (out, r) = apply(d, 1.0, -1024.0);
        assert_eq!(r.unwrap().result, VoxelType::I16);
        assert_eq!(out.get_f32(0), -1024.0);
        assert_eq!(out.get_f32(2), 3071.0);
        let d = Voxels::from_vec(vec![-5i16, 7]).into_voxel_data();
        let (out, r) = apply(d, 0.5, 0.25);
        assert_eq!(r.unwrap().result, VoxelType::F32);
        assert_eq!(out.get_f32(0), -2.25);
        let d = Voxels::from_vec(vec![30000i16]).into_voxel_data();
        let (out, r) = apply(d, 2.0, 0.0);
        assert_eq!(r.unwrap().result, VoxelType::I32);
        assert_eq!(out.get_f32(0), 60000.0);
        let d = Voxels::from_vec(vec![3u8]).into_voxel_data();
        assert!(apply(d, 0.0, 5.0).1.is_none());
    }
}
