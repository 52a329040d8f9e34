//! First-hit (and later-hit) isosurfaces: each crossing of the iso value between two samples
//! is refined, coloured by the transfer function at the iso value, shaded, and composited
//! front to back with the transfer function's (uncorrected) opacity there.

use std::ops::ControlFlow;

use glam::Vec4;

use super::{Integrator, Lattice, RayInput};
use crate::interval::{Interval, IntervalIterator};
use crate::sample::Field;
use crate::scene::Refinement;

/// Refinement iterations: bisection halves the bracket 12 times (1/4096 of a step); the
/// secant (regula falsi) converges faster on smooth fields.
const BISECTION_STEPS: u32 = 12;
const SECANT_STEPS: u32 = 6;

impl Integrator<'_> {
    /// Where between `ta` (value `va`) and `tb` (value `vb`) the field crosses the iso value.
    pub(super) fn refine<F: Field>(
        &self,
        field: &F,
        input: &RayInput,
        (mut ta, mut va): (f32, f32),
        (mut tb, mut vb): (f32, f32),
    ) -> f32 {
        let iso = self.iso_value;
        let steps = match self.refinement {
            Refinement::Bisection => BISECTION_STEPS,
            Refinement::Secant => SECANT_STEPS,
        };
        for _ in 0..steps {
            let tm = match self.refinement {
                Refinement::Bisection => 0.5 * (ta + tb),
                Refinement::Secant => {
                    let d = vb - va;
                    if d == 0.0 {
                        0.5 * (ta + tb)
                    } else {
                        (ta + (iso - va) / d * (tb - ta)).clamp(ta.min(tb), ta.max(tb))
                    }
                }
            };
            let vm = field.value(input.ray.at(tm));
            if vm == iso {
                return tm;
            }
            if (va - iso) * (vm - iso) < 0.0 {
                (tb, vb) = (tm, vm);
            } else {
                (ta, va) = (tm, vm);
            }
        }
        let d = vb - va;
        if d == 0.0 {
            0.5 * (ta + tb)
        } else {
            ta + (iso - va) / d * (tb - ta)
        }
    }

    /// Every crossing's distance, front to back, passed to `hit`; stops when it breaks.
    pub(super) fn crossings<F: Field, I: IntervalIterator>(
        &self,
        field: &F,
        intervals: &I,
        input: &RayInput,
        lattice: &Lattice,
        span: Interval,
        samples: &mut u64,
        mut hit: impl FnMut(f32) -> ControlFlow<()>,
    ) {
        let iso = self.iso_value;
        // The entry point itself brackets the first sample; in a portion, the sample before
        // the box does (what the whole ray's bracket there would be).
        let start = if input.portion_entry > 0.0 {
            let first = lattice.segments(Interval {
                t0: input.portion_entry,
                t1: input.length,
            });
            first
                .start
                .checked_sub(1)
                .map_or(0.0, |k| lattice.sample(k).0)
        } else {
            0.0
        };
        let mut prev = (start, field.value(input.ray.at(start)));
        let _ = intervals.walk(&input.ray, span, |iv| {
            for k in lattice.segments(iv) {
                let (t, _) = lattice.sample(k);
                let v = field.value(input.ray.at(t));
                *samples += 1;
                let (da, db) = (prev.1 - iso, v - iso);
                if da == 0.0 {
                    // Landed exactly on the surface at the previous sample: counted there.
                } else if db == 0.0 || (da < 0.0) != (db < 0.0) {
                    let th = if db == 0.0 {
                        t
                    } else {
                        self.refine(field, input, prev, (t, v))
                    };
                    hit(th)?;
                }
                prev = (t, v);
            }
            ControlFlow::Continue(())
        });
    }

    pub(super) fn isosurface<F: Field, I: IntervalIterator>(
        &self,
        field: &F,
        intervals: &I,
        input: &RayInput,
        lattice: &Lattice,
        span: Interval,
        samples: &mut u64,
    ) -> Vec4 {
        let base = self.display_lut.lookup(self.iso_value);
        if !(base.w > 0.0) {
            return Vec4::ZERO;
        }
        let mut acc = Vec4::ZERO;
        let shader = self.shader.map(|s| s.along(input.view));
        self.crossings(field, intervals, input, lattice, span, samples, |t| {
            let p = input.ray.at(t);
            let c = match &shader {
                Some(shader) => shader.shade(
                    base,
                    field.gradient(p, self.inv_two_spacing),
                    self.min_gradient,
                ),
                None => base,
            };
            acc += c * (1.0 - acc.w);
            if acc.w >= self.termination {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
        acc
    }

    /// The distance of the ray's first crossing of the iso value, if any (for picking and
    /// tests).
    pub fn first_hit<F: Field, I: IntervalIterator>(
        &self,
        field: &F,
        intervals: &I,
        input: &RayInput,
    ) -> Option<f32> {
        let lattice = Lattice::new(input.length, self.step, input.offset);
        let span = Interval {
            t0: 0.0,
            t1: input.length,
        };
        let mut first = None;
        let mut samples = 0;
        self.crossings(field, intervals, input, &lattice, span, &mut samples, |t| {
            first = Some(t);
            ControlFlow::Break(())
        });
        first
    }
}
