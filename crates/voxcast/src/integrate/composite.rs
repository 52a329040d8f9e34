//! Emission–absorption compositing: front to back (eq. 4, with early termination) or back to
//! front (eq. 5), under post-, pre- or pre-integrated classification.

use std::ops::ControlFlow;

use glam::{Vec3A, Vec4};

use super::runs::Carry;
use super::{uniform, Integrator, Lattice, RayInput, Scratch};
use crate::interval::{Interval, IntervalIterator};
use crate::sample::Field;
use crate::scene::Compositing;
use crate::shade::RayShader;
use crate::transfer::Classification;

impl Integrator<'_> {
    /// Composites one sample's colour `c` front to back (eq. 4 in transmittance form) into
    /// `(colour, transmittance)`, then applies the two ways a ray stops: early termination
    /// at `floor`, and Russian roulette [DH92] past its threshold (a survivor carries 1/p of
    /// the light from here on, so the expectation is the full integral; `draws` counts the
    /// ray's draws from its seed `random`). True when the ray stops.
    #[inline(always)]
    pub(super) fn composite_sample(
        &self,
        c: Vec4,
        (colour, transmittance): (&mut Vec4, &mut f32),
        floor: f32,
        random: u64,
        draws: &mut u64,
    ) -> bool {
        *colour += c * *transmittance;
        *transmittance *= 1.0 - c.w;
        if *transmittance <= floor {
            return true;
        }
        if let Some((below, survival)) = self.roulette {
            if *transmittance < below {
                *draws += 1;
                if uniform(random, *draws) >= survival {
                    return true;
                }
                *transmittance /= survival;
            }
        }
        false
    }

    /// The classified, shaded, step-corrected colour of the segment of length `len` sampled
    /// at distance `t`, position `p` (zero when transparent). `cache` remembers the last
    /// segment end point (pre-integration reuses it as the next segment's front).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn segment<F: Field>(
        &self,
        field: &F,
        input: &RayInput,
        shader: Option<&RayShader>,
        lattice: &Lattice,
        t: f32,
        len: f32,
        p: Vec3A,
        cache: &mut (f32, f32),
    ) -> Vec4 {
        if let Some(table) = self.two_d {
            return self.segment_two_d(table, field, input, shader, lattice, t, len, p);
        }
        let mut c = match self.classification {
            Classification::Post => self.lut.lookup(field.value(p)),
            Classification::Pre => field.classified(p, &|v| self.lut.lookup(v)),
            Classification::Preintegrated => {
                let table = self
                    .preintegrated
                    .expect("pre-integrated table built for this classification");
                let (ta, tb) = (t - 0.5 * len, t + 0.5 * len);
                let front = if cache.0 == ta {
                    cache.1
                } else {
                    field.value(input.ray.at(ta))
                };
                let back = field.value(input.ray.at(tb));
                *cache = (tb, back);
                table.lookup(front, back)
            }
        };
        if len != lattice.step && c.w > 0.0 {
            // The shortened last segment: α = 1 − (1 − α_step)^(len/step), colour alike.
            let a = 1.0 - (1.0 - c.w.min(1.0)).powf(len / lattice.step);
            c *= a / c.w;
        }
        // Only visible samples pay for a gradient; unshaded ones stay branch-free, since
        // zero-opacity samples composite to nothing anyway.
        if (self.shader.is_some() || self.gradient_opacity.is_some()) && c.w > 0.0 {
            let g = field.gradient(p, self.inv_two_spacing);
            if let Some(go) = self.gradient_opacity {
                c *= go.factor(g.length());
            }
            if let Some(shader) = shader {
                c = shader.shade(
                    c,
                    crate::clip::shading_gradient(input.cut_face, t, g),
                    self.min_gradient,
                );
            }
        }
        c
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
        let shader = self.shader.map(|s| s.along(input.view));
        match self.compositing {
            Compositing::FrontToBack => {
                // Eq. 4 carried as transmittance T = 1 − α: C += T·αₛcₛ; T ·= (1 − αₛ). The same
                // sums, but the loop-carried chain is one multiply instead of three operations.
                let mut colour = Vec4::ZERO;
                let mut transmittance = 1.0f32;
                let mut draws = 0u64;
                // Post-classified without roulette: the eight-at-a-time loops of `runs`.
                // (Rays entering through a shaded cut face take `segment`, which shades it.)
                let fast = self.classification == Classification::Post
                    && self.two_d.is_none()
                    && self.roulette.is_none()
                    && input.cut_face.is_none();
                let plain = fast && shader.is_none() && self.gradient_opacity.is_none();
                let floor = 1.0 - self.termination;
                let step = lattice.step;
                // Full segments sit at base + k·Δp: one multiply-add per sample, exact in k.
                let base = input.ray.at(lattice.offset * step);
                let delta = input.ray.direction * step;
                let _ = intervals.walk(&input.ray, span, |iv| {
                    let range = lattice.segments(iv);
                    let full_end = range.end.min(lattice.full);
                    let mut kf = range.start as f32;
                    if fast {
                        let mut carry = Carry {
                            colour,
                            transmittance,
                        };
                        let (ks, ke) = (range.start, full_end);
                        let end = if plain {
                            self.plain_run(field, base, delta, ks, ke, &mut carry, floor)
                        } else {
                            let s = shader.as_ref();
                            self.lit_run(field, s, base, delta, ks, ke, &mut carry, floor)
                        };
                        (colour, transmittance) = (carry.colour, carry.transmittance);
                        if let Some(k) = end {
                            *samples += (k - range.start + 1) as u64;
                            return ControlFlow::Break(());
                        }
                    }
                    let start = if fast { full_end } else { range.start };
                    for k in start..full_end {
                        let p = base + delta * kf;
                        let c = self.segment(
                            field,
                            input,
                            shader.as_ref(),
                            lattice,
                            (kf + lattice.offset) * step,
                            step,
                            p,
                            &mut cache,
                        );
                        kf += 1.0;
                        let carry = (&mut colour, &mut transmittance);
                        if self.composite_sample(c, carry, floor, input.random, &mut draws) {
                            *samples += (k - range.start + 1) as u64;
                            return ControlFlow::Break(());
                        }
                    }
                    // The shortened last segment, when the span reaches it (a span that starts
                    // past it has an empty range that still ends beyond the full segments).
                    if range.contains(&lattice.full) {
                        let (t, len) = lattice.sample(lattice.full);
                        let c = self.segment(
                            field,
                            input,
                            shader.as_ref(),
                            lattice,
                            t,
                            len,
                            input.ray.at(t),
                            &mut cache,
                        );
                        colour += c * transmittance;
                        transmittance *= 1.0 - c.w;
                    }
                    *samples += range.len() as u64;
                    if transmittance <= floor {
                        ControlFlow::Break(())
                    } else {
                        ControlFlow::Continue(())
                    }
                });
                // colour.w = Σ T·αₛ is 1 − T without roulette, and with it the unbiased estimate
                // of the opacity (1 − T_true would be biased low for rays that stopped).
                acc = colour;
            }
            Compositing::BackToFront => {
                scratch.intervals.clear();
                let _ = intervals.walk(&input.ray, span, |iv| {
                    scratch.intervals.push(iv);
                    ControlFlow::Continue(())
                });
                let step = lattice.step;
                let base = input.ray.at(lattice.offset * step);
                let delta = input.ray.direction * step;
                for iv in scratch.intervals.iter().rev() {
                    for k in lattice.segments(*iv).rev() {
                        *samples += 1;
                        let (t, len) = lattice.sample(k);
                        // The same positions as front to back, so the two orders agree.
                        let p = if k < lattice.full {
                            base + delta * k as f32
                        } else {
                            input.ray.at(t)
                        };
                        let c = self.segment(
                            field,
                            input,
                            shader.as_ref(),
                            lattice,
                            t,
                            len,
                            p,
                            &mut cache,
                        );
                        // Eq. 5: C = C(1 − αₛ) + αₛcₛ; α = α(1 − αₛ) + αₛ.
                        acc = acc * (1.0 - c.w) + c;
                    }
                }
            }
        }
        acc
    }
}
