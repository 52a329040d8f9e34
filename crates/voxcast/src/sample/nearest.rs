//! Nearest-neighbour reconstruction (eq. 6): V(round(x), round(y), round(z)).

use glam::{Vec3A, Vec4};

use super::Field;
use crate::volume::Voxel;

/// The value of the closest grid point.
pub struct Nearest<'a, T: Voxel> {
    data: &'a [T],
    dims: [usize; 3],
}

impl<'a, T: Voxel> Nearest<'a, T> {
    /// A nearest-neighbour field over `data` (x fastest); `data.len()` must equal the product
    /// of `dims`.
    pub fn new(data: &'a [T], dims: [usize; 3]) -> Self {
        assert_eq!(
            data.len(),
            dims[0] * dims[1] * dims[2],
            "voxel count does not match dims"
        );
        Nearest { data, dims }
    }

    #[inline(always)]
    fn index(&self, p: Vec3A) -> usize {
        let r = |x: f32, n: usize| {
            let x = (x + 0.5).floor().clamp(0.0, (n - 1) as f32);
            if x.is_nan() {
                0
            } else {
                x as usize
            }
        };
        let [nx, ny, _] = self.dims;
        r(p.x, self.dims[0]) + nx * (r(p.y, self.dims[1]) + ny * r(p.z, self.dims[2]))
    }
}

impl<T: Voxel> Field for Nearest<'_, T> {
    fn dims(&self) -> [usize; 3] {
        self.dims
    }

    #[inline]
    fn value(&self, p: Vec3A) -> f32 {
        self.data[self.index(p)].to_f32()
    }

    #[inline]
    fn classified<C: Fn(f32) -> Vec4>(&self, p: Vec3A, classify: &C) -> Vec4 {
        classify(self.value(p))
    }
}
