//! The 2D classification table: a [`TwoDSpec`]'s primitives sampled on a value × gradient
//! grid, opacity corrected for the sample step, stored opacity-weighted (Rα, Gα, Bα, α) and
//! looked up bilinearly (as a GPU's filtered texture would be).

use glam::Vec4;

use super::TwoDSpec;
use crate::transfer::{correct_opacity, Lut, TfSpace, TransferFunction};
use crate::volume::ValueRange;

/// A table from (data value, gradient length) to opacity-weighted colour.
#[derive(Clone, Debug)]
pub struct Table2d {
    /// Gradient-major: entry (i, j) at `entries[j * values + i]`.
    entries: Vec<Vec4>,
    values: usize,
    gradients: usize,
    lo: f32,
    value_scale: f32,
    gradient_lo: f32,
    gradient_scale: f32,
    normalize: f32,
    /// The gradient axis, in the transfer function's gradient unit.
    gradient_range: [f64; 2],
}

/// The GPU's view of a table: where entry (i, j) sits for value v and world gradient length g.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table2dDomain {
    /// Entries along (value, gradient).
    pub shape: [u32; 2],
    /// Column of value v: (v − value_lo) · value_scale.
    pub value_lo: f32,
    /// Columns per data unit.
    pub value_scale: f32,
    /// Row of world gradient length g: (g · normalize − gradient_lo) · gradient_scale.
    pub gradient_lo: f32,
    /// Rows per gradient unit.
    pub gradient_scale: f32,
    /// World gradient length to the transfer function's gradient unit.
    pub normalize: f32,
}

impl Table2d {
    /// Tabulates `spec` for `tf` over the volume's `range` with opacity corrected for
    /// segments `ratio` times the unit distance. `voxel_length` (world) sets the gradient
    /// unit; `largest_gradient` (data units per world unit) is asked for only when the spec
    /// leaves the gradient range to the volume.
    pub fn new(
        spec: &TwoDSpec,
        tf: &TransferFunction,
        range: ValueRange,
        voxel_length: f64,
        ratio: f32,
        largest_gradient: impl FnOnce() -> f64,
    ) -> Table2d {
        // The value unit of the function's space, in data units.
        let unit = match tf.space {
            TfSpace::Normalized => range.span(),
            TfSpace::Data => 1.0,
        };
        let normalize = voxel_length / unit;
        let gradient_range = spec.gradient_range.unwrap_or_else(|| {
            let top = largest_gradient() * normalize;
            [
                0.0,
                if top > 0.0 && top.is_finite() {
                    top
                } else {
                    1.0
                },
            ]
        });
        let [values, gradients] = spec.resolution;
        let span = range.max - range.min;
        let value_step = if span > 0.0 {
            span / (values - 1) as f64
        } else {
            1.0
        };
        let gradient_step = (gradient_range[1] - gradient_range[0]) / (gradients - 1) as f64;
        let mut entries = Vec::with_capacity(values * gradients);
        for j in 0..gradients {
            let g = gradient_range[0] + j as f64 * gradient_step;
            // The gradient-opacity table's unit: value range 1 per voxel length.
            let g_normalized = g * unit / range.span();
            for i in 0..values {
                let v = range.min + i as f64 * value_step;
                entries.push(entry(spec, tf, range, ratio, v, g, g_normalized));
            }
        }
        Table2d {
            entries,
            values,
            gradients,
            lo: range.min as f32,
            value_scale: (1.0 / value_step) as f32,
            gradient_lo: gradient_range[0] as f32,
            gradient_scale: (1.0 / gradient_step) as f32,
            normalize: normalize as f32,
            gradient_range,
        }
    }

    /// The opacity-weighted colour at data value `v` and world gradient length `g`
    /// (bilinear; clamped to the table's edges; NaN reads as the low edge).
    #[inline]
    pub fn lookup(&self, v: f32, g: f32) -> Vec4 {
        use crate::sample::clamp_fast;
        let x = clamp_fast(
            (v - self.lo) * self.value_scale,
            0.0,
            (self.values - 1) as f32,
        );
        let y = clamp_fast(
            (g * self.normalize - self.gradient_lo) * self.gradient_scale,
            0.0,
            (self.gradients - 1) as f32,
        );
        let i = (x as usize).min(self.values - 2);
        let j = (y as usize).min(self.gradients - 2);
        let (fx, fy) = (x - i as f32, y - j as f32);
        let at = j * self.values + i;
        let e = &self.entries;
        let below = e[at].lerp(e[at + 1], fx);
        let above = e[at + self.values].lerp(e[at + self.values + 1], fx);
        below.lerp(above, fy)
    }

    /// The value-axis projection for the skipping structures: a 1D table whose entry for
    /// value v has the largest opacity any gradient gives any value that rounds to it (and
    /// the columns a bilinear lookup there reads), so a block it calls empty is empty under
    /// the 2D table too. Colours are zero: only opacity decides visibility.
    pub fn projection(&self, range: ValueRange) -> Lut {
        let column_max: Vec<f32> = (0..self.values)
            .map(|i| {
                (0..self.gradients)
                    .map(|j| self.entries[j * self.values + i].w)
                    .fold(0.0, f32::max)
            })
            .collect();
        let half = 0.5 * Lut::step_for(range);
        let scale = self.value_scale as f64;
        let last = self.values - 1;
        Lut::from_fn(range, |v| {
            // One column of margin either side absorbs the f32 rounding of lookups.
            let column = |v: f64| (v - range.min) * scale;
            let a = ((column(v - half).floor() - 1.0).max(0.0) as usize).min(last);
            let b = ((column(v + half).ceil() + 1.0).max(0.0) as usize).min(last);
            let top = column_max[a..=b].iter().copied().fold(0.0, f32::max);
            Vec4::new(0.0, 0.0, 0.0, top)
        })
    }

    /// The raw entries, gradient-major (for GPU upload).
    pub fn entries(&self) -> &[Vec4] {
        &self.entries
    }

    /// Where the GPU finds entries (see [`Table2dDomain`]).
    pub fn domain(&self) -> Table2dDomain {
        Table2dDomain {
            shape: [self.values as u32, self.gradients as u32],
            value_lo: self.lo,
            value_scale: self.value_scale,
            gradient_lo: self.gradient_lo,
            gradient_scale: self.gradient_scale,
            normalize: self.normalize,
        }
    }

    /// The gradient axis `[lo, hi]`, in the transfer function's gradient unit.
    pub fn gradient_range(&self) -> [f64; 2] {
        self.gradient_range
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.entries.len() * std::mem::size_of::<Vec4>()
    }
}

/// One table entry: the primitives' step-corrected opacities combined by maximum, their
/// colours weighted by opacity, premultiplied.
fn entry(
    spec: &TwoDSpec,
    tf: &TransferFunction,
    range: ValueRange,
    ratio: f32,
    v: f64,
    g: f64,
    g_normalized: f64,
) -> Vec4 {
    let x = tf.to_position(v, range);
    let (mut top, mut weight, mut sum) = (0.0f32, 0.0f64, [0.0f64; 3]);
    for p in &spec.primitives {
        let (a, c) = match p.evaluate(x, g) {
            Some((a, c)) => (correct_opacity(a as f32, ratio), c),
            // As the 1D renderer: the factor scales the step-corrected opacity.
            None => (
                correct_opacity(tf.opacity_at(v, range) as f32, ratio)
                    * tf.gradient_factor(g_normalized) as f32,
                tf.color_at(v, range),
            ),
        };
        if a > 0.0 {
            top = top.max(a);
            weight += a as f64;
            for k in 0..3 {
                sum[k] += a as f64 * c[k];
            }
        }
    }
    if weight == 0.0 {
        return Vec4::ZERO;
    }
    let colour = sum.map(|s| (s / weight) as f32);
    Vec4::new(colour[0] * top, colour[1] * top, colour[2] * top, top)
}
