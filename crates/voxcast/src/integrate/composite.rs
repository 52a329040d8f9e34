//! Emission–absorption compositing: front to back (eq. 4, with early termination) or back to
//! front (eq. 5), under post-, pre- or pre-integrated classification.

use std::ops::ControlFlow;

use glam::Vec4;

use super::{Integrator, Lattice, RayInput, Scratch};
use crate::interval::{Interval, IntervalIterator};
use crate::sample::Field;
use crate::scene::Compositing;
use crate::transfer::Classification;

impl Integrator<'_> {
    /// The classified, shaded, step-corrected colour of segment `k`, or `None` when it is
    /// transparent. `cache` remembers the last segment end point (pre-integration reuses it
    /// as the next segment's front).
    #[inline(always)]
    fn segment<F: Field>(&self, field: &F, input: &RayInput, lattice: &Lattice, k: u32, cache: &mut (f32, f32)) -> Option<Vec4> {
        let (t, len) = lattice.sample(k);
        let p = input.ray.at(t);
        let mut c = match self.classification {
            Classification::Post => self.lut.lookup(field.value(p)),
            Classification::Pre => field.classified(p, &|v| self.lut.lookup(v)),
            Classification::Preintegrated => {
                let table = self.preintegrated.expect("pre-integrated table built for this classification");
                let (ta, tb) = (t - 0.5 * len, t + 0.5 * len);
                let front = if cache.0 == ta { cache.1 } else { field.value(input.ray.at(ta)) };
                let back = field.value(input.ray.at(tb));
                *cache = (tb, back);
                table.lookup(front, back)
            }
        };
        if !(c.w > 0.0) {
            return None;
        }
        if len != lattice.step {
            // The shortened last segment: α = 1 − (1 − α_step)^(len/step), colour alike.
            let a = 1.0 - (1.0 - c.w.min(1.0)).powf(len / lattice.step);
            c *= a / c.w;
        }
        if self.shader.is_some() || self.gradient_opacity.is_some() {
            let g = field.gradient(p, self.inv_two_spacing);
            if let Some(go) = self.gradient_opacity {
                c *= go.factor(g.length());
            }
            if let Some(shader) = &self.shader {
                c = shader.shade(c, g, input.view, self.min_gradient);
            }
        }
        Some(c)
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn composite<F: Field, I: IntervalIterator>(
        &self,
        field: &F,
        intervals: &I,
        input: &RayInput,
        lattice: &Lattice,
        span: Interval,
        scratch: &mut Scratch,
        samples: &mut u64,
    ) -> Vec4 {
        let mut cache = (f32::NAN, 0.0);
        let mut acc = Vec4::ZERO;
        match self.compositing {
            Compositing::FrontToBack => {
                let termination = self.termination;
                let _ = intervals.walk(&input.ray, span, |iv| {
                    for k in lattice.segments(iv) {
                        *samples += 1;
                        if let Some(c) = self.segment(field, input, lattice, k, &mut cache) {
                            // Eq. 4: C += (1 − α)·αₛcₛ; α += (1 − α)·αₛ.
                            acc += c * (1.0 - acc.w);
                            if acc.w >= termination {
                                return ControlFlow::Break(());
                            }
                        }
                    }
                    ControlFlow::Continue(())
                });
            }
            Compositing::BackToFront => {
                scratch.intervals.clear();
                let _ = intervals.walk(&input.ray, span, |iv| {
                    scratch.intervals.push(iv);
                    ControlFlow::Continue(())
                });
                for iv in scratch.intervals.iter().rev() {
                    for k in lattice.segments(*iv).rev() {
                        *samples += 1;
                        if let Some(c) = self.segment(field, input, lattice, k, &mut cache) {
                            // Eq. 5: C = C(1 − αₛ) + αₛcₛ; α = α(1 − αₛ) + αₛ.
                            acc = acc * (1.0 - c.w) + c;
                        }
                    }
                }
            }
        }
        acc
    }
}
