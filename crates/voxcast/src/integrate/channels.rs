//! Compositing a multi-channel volume (see [`crate::channel`] for the model): front to back
//! on the ray's fixed lattice, each sample the extinction-weighted mix of the visible
//! channels' classified, shaded samples.

use std::ops::ControlFlow;

use glam::{Vec3A, Vec4};

use super::{Integrator, Lattice, RayInput};
use crate::channel::ChannelRays;
use crate::interval::IntervalIterator;
use crate::sample::Field;
use crate::shade::RayShader;

/// A single channel's one-step opacity is held below 1 by this much before its extinction
/// is taken (−ln 0 is infinite; an opaque step stays opaque to within 2⁻²⁴).
const MAX_OPACITY: f32 = 1.0 - 1.0 / (1u32 << 24) as f32;

impl Integrator<'_> {
    /// Integrates one ray through the channels, `fields[c]` reconstructing channel c;
    /// returns opacity-weighted RGBA and adds the samples taken (one per lattice position,
    /// however many channels it reads).
    pub fn composite_channels<F: Field, I: IntervalIterator>(
        &self,
        channels: &ChannelRays,
        fields: &[F],
        intervals: &I,
        input: &RayInput,
        samples: &mut u64,
    ) -> Vec4 {
        let lattice = Lattice::new(input.length, self.step, input.offset);
        let shader = self.shader.map(|s| s.along(input.view));
        let mut colour = Vec4::ZERO;
        let mut transmittance = 1.0f32;
        let mut draws = 0u64;
        let floor = 1.0 - self.termination;
        let step = lattice.step;
        let base = input.ray.at(lattice.offset * step);
        let delta = input.ray.direction * step;
        let _ = intervals.walk(&input.ray, input.span, |iv| {
            let range = lattice.segments(iv);
            for k in range.clone() {
                let (t, len) = lattice.sample(k);
                let p = if k < lattice.full {
                    base + delta * k as f32
                } else {
                    input.ray.at(t)
                };
                let at = SamplePoint { p, t, len, step };
                let c = self.channel_sample(channels, fields, input, shader.as_ref(), &at);
                let carry = (&mut colour, &mut transmittance);
                if self.composite_sample(c, carry, floor, input.random, &mut draws) {
                    *samples += (k - range.start + 1) as u64;
                    return ControlFlow::Break(());
                }
            }
            *samples += range.len() as u64;
            ControlFlow::Continue(())
        });
        colour
    }

    /// The mixed, step-corrected colour of one lattice sample.
    #[inline]
    fn channel_sample<F: Field>(
        &self,
        channels: &ChannelRays,
        fields: &[F],
        input: &RayInput,
        shader: Option<&RayShader>,
        at: &SamplePoint,
    ) -> Vec4 {
        let mut drawn = 0u32;
        let mut first = Vec4::ZERO;
        let mut extinction = 0.0f32;
        let mut emission = Vec3A::ZERO;
        for &i in channels.shown {
            let (Some(class), Some(field)) = (channels.classes.get(i), fields.get(i)) else {
                continue;
            };
            // As a single-channel segment (post-classified), so that one channel alone is
            // bit for bit the scene without channels.
            let mut c = class.lut.lookup(field.value(at.p));
            if c.w <= 0.0 {
                continue;
            }
            if at.len != at.step {
                let a = 1.0 - (1.0 - c.w.min(1.0)).powf(at.len / at.step);
                c *= a / c.w;
            }
            if shader.is_some() || class.gradient_opacity.is_some() {
                let g = field.gradient(at.p, self.inv_two_spacing);
                if let Some(go) = &class.gradient_opacity {
                    c *= go.factor(g.length());
                }
                if let Some(shader) = shader {
                    let g = crate::clip::shading_gradient(input.cut_face, at.t, g);
                    c = shader.shade(c, g, class.min_gradient);
                }
            }
            if !(c.w > 0.0) {
                continue;
            }
            drawn += 1;
            first = c;
            // τ_c / α_c, the weight of this channel's (premultiplied) colour in the mix.
            let a = c.w.min(MAX_OPACITY);
            let tau = -(-a).ln_1p();
            extinction += tau;
            emission += Vec3A::from(c.truncate()) * (tau / a);
        }
        match drawn {
            0 => Vec4::ZERO,
            1 => first,
            _ => {
                let alpha = -(-extinction).exp_m1();
                (emission * (alpha / extinction)).extend(alpha)
            }
        }
    }
}

/// Where one lattice sample is: index-space position, distance along the ray, segment
/// length and the full step.
struct SamplePoint {
    p: Vec3A,
    t: f32,
    len: f32,
    step: f32,
}
