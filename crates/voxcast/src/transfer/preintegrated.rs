//! Pre-integrated classification [Erf07]: for a segment of one step whose value runs linearly
//! from `front` to `back`, the table holds the composited colour and opacity of that segment,
//! integrated finely, so coarse steps do not miss thin features of the transfer function.

use glam::Vec4;
use rayon::prelude::*;

use super::TransferFunction;
use crate::volume::ValueRange;

/// Values per table axis.
const N: usize = 256;

/// The (front value, back value) → (Rα, Gα, Bα, α) table for one step length.
#[derive(Clone, Debug)]
pub struct PreIntegrated {
    table: Vec<Vec4>,
    lo: f32,
    scale: f32,
}

impl PreIntegrated {
    /// Builds the table for segments `ratio` times the transfer function's unit distance.
    /// Each entry composites front to back over one sub-step per table cell the segment
    /// crosses (at least one), so it is exact for the piecewise-linear TF at table resolution.
    pub fn new(tf: &TransferFunction, range: ValueRange, ratio: f32) -> PreIntegrated {
        let span = range.max - range.min;
        let step = if span > 0.0 {
            span / (N - 1) as f64
        } else {
            1.0
        };
        // Extinction per reference length and colour at each table value.
        let base: Vec<(f32, [f32; 3])> = (0..N)
            .map(|i| {
                let v = range.min + i as f64 * step;
                let a = tf.opacity_at(v, range).min(1.0 - 1e-6);
                let c = tf.color_at(v, range);
                (
                    (-(1.0 - a).ln()) as f32,
                    [c[0] as f32, c[1] as f32, c[2] as f32],
                )
            })
            .collect();
        let at = |x: f32| -> (f32, [f32; 3]) {
            let i = (x as usize).min(N - 2);
            let f = x - i as f32;
            let (a, b) = (base[i], base[i + 1]);
            (
                a.0 + (b.0 - a.0) * f,
                std::array::from_fn(|c| a.1[c] + (b.1[c] - a.1[c]) * f),
            )
        };
        let mut table = vec![Vec4::ZERO; N * N];
        table
            .par_chunks_mut(N)
            .enumerate()
            .for_each(|(front, row)| {
                for (back, out) in row.iter_mut().enumerate() {
                    let steps = front.abs_diff(back).max(1);
                    let sub = ratio / steps as f32;
                    let mut acc = Vec4::ZERO;
                    for m in 0..steps {
                        let x = front as f32
                            + (back as f32 - front as f32) * (m as f32 + 0.5) / steps as f32;
                        let (tau, c) = at(x);
                        let a = 1.0 - (-tau * sub).exp();
                        let w = (1.0 - acc.w) * a;
                        acc += Vec4::new(c[0] * w, c[1] * w, c[2] * w, w);
                    }
                    *out = acc;
                }
            });
        PreIntegrated {
            table,
            lo: range.min as f32,
            scale: (1.0 / step) as f32,
        }
    }

    /// The segment's opacity-weighted colour for values `front` → `back`, bilinear in the table.
    /// Table edge length: the table is SIZE × SIZE entries, row = front value.
    pub const SIZE: usize = N;

    /// The raw entries, row-major over (front, back) (for GPU upload).
    pub fn entries(&self) -> &[Vec4] {
        &self.table
    }

    /// The value of row 0 and rows per value unit (as [`super::Lut::domain`]).
    pub fn domain(&self) -> (f32, f32) {
        (self.lo, self.scale)
    }

    #[inline]
    pub fn lookup(&self, front: f32, back: f32) -> Vec4 {
        let last = (N - 1) as f32;
        let x = ((front - self.lo) * self.scale).max(0.0).min(last);
        let y = ((back - self.lo) * self.scale).max(0.0).min(last);
        let (i, j) = ((x as usize).min(N - 2), (y as usize).min(N - 2));
        let (fx, fy) = (x - i as f32, y - j as f32);
        let t = &self.table;
        let r0 = t[i * N + j] + (t[i * N + j + 1] - t[i * N + j]) * fy;
        let r1 = t[(i + 1) * N + j] + (t[(i + 1) * N + j + 1] - t[(i + 1) * N + j]) * fy;
        r0 + (r1 - r0) * fx
    }
}
