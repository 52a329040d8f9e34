//! Tricubic reconstruction over the 4×4×4 neighbourhood [ML94]: Catmull-Rom and the cubic
//! B-spline, separable, with mirrored borders (index −1 reads index 1, n reads n − 2).

use std::marker::PhantomData;

use glam::{Vec3A, Vec4};

use super::{cell, Field};
use crate::volume::Voxel;

/// A cubic kernel: the four weights for the points i − 1 … i + 2 at fraction t of cell i.
pub trait CubicKernel: Sync + Send + 'static {
    /// The weights, summing to one.
    fn weights(t: f32) -> [f32; 4];
}

/// Catmull-Rom: interpolating, reproduces quadratics, overshoots a little at edges.
pub struct CatmullRomKernel;

impl CubicKernel for CatmullRomKernel {
    #[inline(always)]
    fn weights(t: f32) -> [f32; 4] {
        let t2 = t * t;
        let t3 = t2 * t;
        [
            0.5 * (-t3 + 2.0 * t2 - t),
            0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
            0.5 * (-3.0 * t3 + 4.0 * t2 + t),
            0.5 * (t3 - t2),
        ]
    }
}

/// The uniform cubic B-spline: approximating (C², never overshoots); interpolating when
/// evaluated on prefiltered coefficients.
pub struct BSplineKernel;

impl CubicKernel for BSplineKernel {
    #[inline(always)]
    fn weights(t: f32) -> [f32; 4] {
        let s = 1.0 - t;
        let t2 = t * t;
        let t3 = t2 * t;
        const SIXTH: f32 = 1.0 / 6.0;
        [
            s * s * s * SIXTH,
            (3.0 * t3 - 6.0 * t2 + 4.0) * SIXTH,
            (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) * SIXTH,
            t3 * SIXTH,
        ]
    }
}

/// A separable tricubic field with kernel `K` over values (or B-spline coefficients) `data`.
pub struct Cubic<'a, T: Voxel, K: CubicKernel> {
    data: &'a [T],
    dims: [usize; 3],
    kernel: PhantomData<K>,
}

impl<'a, T: Voxel, K: CubicKernel> Cubic<'a, T, K> {
    /// A cubic field over `data` (x fastest). Every axis needs at least two points.
    pub fn new(data: &'a [T], dims: [usize; 3]) -> Self {
        assert_eq!(
            data.len(),
            dims[0] * dims[1] * dims[2],
            "voxel count does not match dims"
        );
        assert!(
            dims.iter().all(|&n| n >= 2),
            "cubic filters need two grid points per axis"
        );
        Cubic {
            data,
            dims,
            kernel: PhantomData,
        }
    }

    /// Per axis: the four (mirrored) offsets of the neighbourhood, scaled by the axis stride,
    /// and the four kernel weights.
    #[inline(always)]
    fn stencil(&self, p: Vec3A) -> ([[usize; 4]; 3], [[f32; 4]; 3]) {
        let strides = [1, self.dims[0], self.dims[0] * self.dims[1]];
        let mut offsets = [[0usize; 4]; 3];
        let mut weights = [[0f32; 4]; 3];
        for a in 0..3 {
            let n = self.dims[a];
            let (i, t) = cell(p[a], n);
            weights[a] = K::weights(t);
            let last = n as isize - 1;
            for (o, slot) in offsets[a].iter_mut().enumerate() {
                let mut m = i as isize - 1 + o as isize;
                if m < 0 {
                    m = -m;
                }
                if m > last {
                    m = 2 * last - m;
                }
                // n ≥ 2 keeps one reflection inside [0, n − 1]; the clamp guards n = 2.
                *slot = m.clamp(0, last) as usize * strides[a];
            }
        }
        (offsets, weights)
    }
}

impl<T: Voxel, K: CubicKernel> Field for Cubic<'_, T, K> {
    fn dims(&self) -> [usize; 3] {
        self.dims
    }

    #[inline]
    fn value(&self, p: Vec3A) -> f32 {
        let (o, w) = self.stencil(p);
        let d = self.data;
        let mut sum = 0.0f32;
        for z in 0..4 {
            let mut sy = 0.0f32;
            for y in 0..4 {
                let row = o[2][z] + o[1][y];
                // SAFETY: every offset is an in-range index along its axis times its stride,
                // so row + o[0][x] < nx·ny·nz = data.len() (checked in `new`).
                let v = unsafe {
                    [
                        d.get_unchecked(row + o[0][0]).to_f32(),
                        d.get_unchecked(row + o[0][1]).to_f32(),
                        d.get_unchecked(row + o[0][2]).to_f32(),
                        d.get_unchecked(row + o[0][3]).to_f32(),
                    ]
                };
                let sx = w[0][0] * v[0] + w[0][1] * v[1] + w[0][2] * v[2] + w[0][3] * v[3];
                sy += w[1][y] * sx;
            }
            sum += w[2][z] * sy;
        }
        sum
    }

    fn classified<C: Fn(f32) -> Vec4>(&self, p: Vec3A, classify: &C) -> Vec4 {
        let (o, w) = self.stencil(p);
        let mut sum = Vec4::ZERO;
        for z in 0..4 {
            for y in 0..4 {
                for x in 0..4 {
                    let v = self.data[o[2][z] + o[1][y] + o[0][x]].to_f32();
                    sum += classify(v) * (w[2][z] * w[1][y] * w[0][x]);
                }
            }
        }
        // Cubic weights go negative: keep opacity in [0, 1] and colour within opacity.
        let a = sum.w.clamp(0.0, 1.0);
        Vec4::new(
            sum.x.clamp(0.0, a),
            sum.y.clamp(0.0, a),
            sum.z.clamp(0.0, a),
            a,
        )
    }
}
