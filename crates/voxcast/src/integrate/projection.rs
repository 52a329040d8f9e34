//! Projections: maximum, minimum and average intensity along the ray. The result is shown as
//! the transfer function's colour × opacity of that value (no step correction), as VTK does.
//! With [`ExtremeBounds`], MIP and MinIP walk the blocks a ray crosses and sample only those
//! that can still change the pixel (lossless: see `accel/extremes.rs`).

use std::ops::ControlFlow;

use glam::Vec4;

use super::{Integrator, Lattice, RayInput, Scratch};
use crate::accel::ExtremeBounds;
use crate::interval::{Interval, IntervalIterator};
use crate::sample::Field;
use crate::scene::Mode;

/// A projection ray's values before they are shown: the extremes and the length-weighted sum
/// of its finite samples (a portion's partial pixel, see [`crate::portion`]).
#[derive(Clone, Copy, Debug)]
pub struct Projected {
    /// Largest finite sample (−∞ without one).
    pub max: f32,
    /// Smallest finite sample (+∞ without one).
    pub min: f32,
    /// Σ value × segment length (average mode only).
    pub sum: f64,
    /// Σ segment length over the finite samples (average mode); otherwise 1 when a finite
    /// sample was seen and 0 when none was.
    pub length: f64,
}

impl Projected {
    /// As a partial pixel: (max, min, sum, length).
    pub fn to_vec4(self) -> Vec4 {
        Vec4::new(self.max, self.min, self.sum as f32, self.length as f32)
    }
}

impl Integrator<'_> {
    pub(super) fn project<F: Field, I: IntervalIterator>(
        &self,
        field: &F,
        intervals: &I,
        input: &RayInput,
        lattice: &Lattice,
        span: Interval,
        scratch: &mut Scratch,
        samples: &mut u64,
    ) -> Vec4 {
        let p = self.project_values(field, intervals, input, lattice, span, scratch, samples);
        if p.length == 0.0 {
            return Vec4::ZERO;
        }
        self.display_lut.lookup(match self.mode {
            Mode::Mip => p.max,
            Mode::Minip => p.min,
            _ => (p.sum / p.length) as f32,
        })
    }

    /// How a projection's (max, min, sum, length) partial pixel looks: the transfer
    /// function's colour × opacity at its value, transparent without a finite sample.
    pub fn show_projection(&self, p: Vec4) -> Vec4 {
        if !(p.w > 0.0) {
            return Vec4::ZERO;
        }
        self.display_lut.lookup(match self.mode {
            Mode::Mip => p.x,
            Mode::Minip => p.y,
            _ => p.z / p.w,
        })
    }

    /// One projection ray's values, not yet shown (see [`Projected`]).
    pub fn projection<F: Field, I: IntervalIterator>(
        &self,
        field: &F,
        intervals: &I,
        input: &RayInput,
        scratch: &mut Scratch,
        samples: &mut u64,
    ) -> Projected {
        let lattice = Lattice::new(input.length, self.step, input.offset);
        self.project_values(
            field, intervals, input, &lattice, input.span, scratch, samples,
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn project_values<F: Field, I: IntervalIterator>(
        &self,
        field: &F,
        intervals: &I,
        input: &RayInput,
        lattice: &Lattice,
        span: Interval,
        scratch: &mut Scratch,
        samples: &mut u64,
    ) -> Projected {
        if let (Some(bounds), Mode::Mip | Mode::Minip) = (self.extremes, self.mode) {
            let blocks = &mut scratch.blocks;
            return self.project_skipping(field, bounds, input, lattice, span, blocks, samples);
        }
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
        Projected {
            max,
            min,
            sum,
            length,
        }
    }

    /// MIP / MinIP over the blocks that can still change the pixel: a block is passed over
    /// once the running extreme has reached its threshold (nothing in it can move the table
    /// entry shown), and the ray ends once the extreme is in the table's last (first) run.
    /// The block with the most promising bound is sampled first, so that the running extreme
    /// starts high (an extreme does not depend on the order its samples come in); then the
    /// others in order. Each sampled block's stretch is widened by a quarter step either
    /// way, so a sample that rounding puts on the far side of a face is still taken.
    #[allow(clippy::too_many_arguments)]
    fn project_skipping<F: Field>(
        &self,
        field: &F,
        bounds: &ExtremeBounds,
        input: &RayInput,
        lattice: &Lattice,
        span: Interval,
        blocks: &mut Vec<(Interval, u32)>,
        samples: &mut u64,
    ) -> Projected {
        let mip = self.mode == Mode::Mip;
        let margin = 0.25 * self.step;
        // Larger keys first: MIP's thresholds, MinIP's negated.
        let (keys, top) = if mip {
            (&bounds.above, bounds.top)
        } else {
            (&bounds.below, bounds.bottom)
        };
        let key = |b: u32| {
            if mip {
                keys[b as usize]
            } else {
                -keys[b as usize]
            }
        };
        blocks.clear();
        let _ = bounds.walk(&input.ray, span, |iv, b| {
            blocks.push((iv, b as u32));
            ControlFlow::Continue(())
        });
        let mut best = 0;
        for (i, &(_, b)) in blocks.iter().enumerate() {
            if key(b) > key(blocks[best].1) {
                best = i;
            }
        }
        let (mut max, mut min) = (f32::NEG_INFINITY, f32::INFINITY);
        // Until a value is seen, nothing may be skipped: an all-NaN ray shows nothing.
        let mut seen = false;
        let mut taken = 0u64;
        let mut take = |ks: std::ops::Range<u32>, max: &mut f32, min: &mut f32, seen: &mut bool| {
            for k in ks {
                let (t, _) = lattice.sample(k);
                let v = field.value(input.ray.at(t));
                taken += 1;
                if v.is_nan() {
                    continue;
                }
                *seen = true;
                *max = max.max(v);
                *min = min.min(v);
            }
        };
        let widened = |iv: Interval| {
            lattice.segments(Interval {
                t0: (iv.t0 - margin).max(span.t0),
                t1: (iv.t1 + margin).min(span.t1),
            })
        };
        let extreme = |max: f32, min: f32| if mip { max } else { -min };
        if let Some(&(iv, _)) = blocks.get(best) {
            take(widened(iv), &mut max, &mut min, &mut seen);
        }
        let mut next = 0u32;
        for (i, &(iv, b)) in blocks.iter().enumerate() {
            if seen && extreme(max, min) >= key(b) {
                continue;
            }
            let ks = widened(iv);
            if i != best {
                take(ks.start.max(next)..ks.end, &mut max, &mut min, &mut seen);
            }
            next = next.max(ks.end);
            if seen && extreme(max, min) >= if mip { top } else { -top } {
                break;
            }
        }
        *samples += taken;
        Projected {
            max,
            min,
            sum: 0.0,
            length: if seen { 1.0 } else { 0.0 },
        }
    }
}
