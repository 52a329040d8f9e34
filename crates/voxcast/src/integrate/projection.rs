//! Projections: maximum, minimum and average intensity along the ray. The result is shown as
//! the transfer function's colour × opacity of that value (no step correction), as VTK does.

use std::ops::ControlFlow;

use glam::Vec4;

use super::{Integrator, Lattice, RayInput};
use crate::interval::{Interval, IntervalIterator};
use crate::sample::Field;
use crate::scene::Mode;

impl Integrator<'_> {
    pub(super) fn project<F: Field, I: IntervalIterator>(
        &self,
        field: &F,
        intervals: &I,
        input: &RayInput,
        lattice: &Lattice,
        span: Interval,
        samples: &mut u64,
    ) -> Vec4 {
        let mut max = f32::NEG_INFINITY;
        let mut min = f32::INFINITY;
        let (mut sum, mut length) = (0.0f64, 0.0f64);
        let mut taken = 0u64;
        let _ = intervals.walk(&input.ray, span, |iv| {
            for k in lattice.segments(iv) {
                let (t, len) = lattice.sample(k);
                let v = field.value(input.ray.at(t));
                taken += 1;
                if v.is_nan() {
                    continue;
                }
                max = max.max(v);
                min = min.min(v);
                sum += v as f64 * len as f64;
                length += len as f64;
            }
            ControlFlow::Continue(())
        });
        *samples += taken;
        if length == 0.0 {
            return Vec4::ZERO;
        }
        let value = match self.mode {
            Mode::Mip => max,
            Mode::Minip => min,
            _ => (sum / length) as f32,
        };
        self.display_lut.lookup(value)
    }
}
