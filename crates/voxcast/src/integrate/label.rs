//! Compositing under a label map (see [`crate::label`]): front to back on the ray's fixed
//! lattice, each sample classified by its label — the label's colour alone (`labels`), the
//! transfer function's opacity with the label's colour (`colorize`), or the transfer
//! function's sample except in a visible label's boundary shell (`outline`).

use std::ops::ControlFlow;

use glam::{Vec3A, Vec4};

use super::{Integrator, Lattice, RayInput};
use crate::interval::{Interval, IntervalIterator};
use crate::label::{classify, indicator_gradient, LabelId, LabelMode, LabelRays};
use crate::sample::Field;
use crate::shade::RayShader;
use crate::with_label_ids;

/// Indicator gradients (per world unit) shorter than this leave a sample unshaded.
const MIN_INDICATOR_GRADIENT: f32 = 1e-6;

impl Integrator<'_> {
    /// Integrates one ray under `labels`; returns opacity-weighted RGBA.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn composite_labels<F: Field, I: IntervalIterator>(
        &self,
        labels: &LabelRays,
        field: &F,
        intervals: &I,
        input: &RayInput,
        lattice: &Lattice,
        span: Interval,
        samples: &mut u64,
    ) -> Vec4 {
        with_label_ids!(labels.map, |ids| self
            .label_ray(labels, ids, field, intervals, input, lattice, span, samples))
    }

    #[allow(clippy::too_many_arguments)]
    fn label_ray<T: LabelId, F: Field, I: IntervalIterator>(
        &self,
        labels: &LabelRays,
        ids: &[T],
        field: &F,
        intervals: &I,
        input: &RayInput,
        lattice: &Lattice,
        span: Interval,
        samples: &mut u64,
    ) -> Vec4 {
        let shader = self.shader.map(|s| s.along(input.view));
        let mut colour = Vec4::ZERO;
        let mut transmittance = 1.0f32;
        let mut draws = 0u64;
        let floor = 1.0 - self.termination;
        let step = lattice.step;
        let base = input.ray.at(lattice.offset * step);
        let delta = input.ray.direction * step;
        let _ = intervals.walk(&input.ray, span, |iv| {
            let range = lattice.segments(iv);
            for k in range.clone() {
                let (t, len) = lattice.sample(k);
                let p = if k < lattice.full {
                    base + delta * k as f32
                } else {
                    input.ray.at(t)
                };
                let shading = Shading {
                    shader: shader.as_ref(),
                    cut_face: input.cut_face,
                    t,
                };
                let mut c = self.label_sample(labels, ids, field, &shading, p);
                if len != step && c.w > 0.0 {
                    // The shortened last segment: α = 1 − (1 − α_step)^(len/step).
                    let a = 1.0 - (1.0 - c.w.min(1.0)).powf(len / step);
                    c *= a / c.w;
                }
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

    /// One step's opacity-weighted, shaded colour at `p` (index space).
    #[inline]
    fn label_sample<T: LabelId, F: Field>(
        &self,
        labels: &LabelRays,
        ids: &[T],
        field: &F,
        shading: &Shading,
        p: Vec3A,
    ) -> Vec4 {
        let table = labels.table;
        let dims = labels.map.dims();
        match table.mode {
            LabelMode::Labels => {
                let s = classify(ids, dims, p, table.interpolation);
                let c = labels.step_colours.get(s.id).copied().unwrap_or(Vec4::ZERO);
                if c.w <= 0.0 {
                    return Vec4::ZERO;
                }
                self.shade_label(labels, ids, shading, p, s.id, c)
            }
            LabelMode::Colorize => {
                let v = field.value(p);
                let base = self.lut.lookup(v);
                if base.w <= 0.0 {
                    return Vec4::ZERO;
                }
                let s = classify(ids, dims, p, table.interpolation);
                let Some(&style) = table.styles.get(s.id) else {
                    return Vec4::ZERO;
                };
                if style.w <= 0.0 {
                    return Vec4::ZERO;
                }
                let a = if style.w >= 1.0 {
                    base.w
                } else {
                    let a1 = self.display_lut.lookup(v).w;
                    1.0 - (1.0 - style.w * a1).powf(labels.tf_ratio)
                };
                let rgb = if table.tf_colour[s.id] {
                    Vec3A::from(base.truncate()) / base.w
                } else {
                    Vec3A::from(style.truncate())
                };
                self.shade_intensity(field, shading, p, (rgb * a).extend(a))
            }
            LabelMode::Outline => {
                let s = classify(ids, dims, p, table.interpolation);
                let c = labels.step_colours.get(s.id).copied().unwrap_or(Vec4::ZERO);
                if s.boundary && c.w > 0.0 {
                    return self.shade_label(labels, ids, shading, p, s.id, c);
                }
                let base = self.lut.lookup(field.value(p));
                if base.w <= 0.0 {
                    return Vec4::ZERO;
                }
                self.shade_intensity(field, shading, p, base)
            }
        }
    }

    /// `c` shaded with the normal of label `id`'s indicator at `p` (within a cut face's
    /// reach, the face's).
    #[inline]
    fn shade_label<T: LabelId>(
        &self,
        labels: &LabelRays,
        ids: &[T],
        shading: &Shading,
        p: Vec3A,
        id: usize,
        c: Vec4,
    ) -> Vec4 {
        match shading.shader {
            None => c,
            Some(shader) => {
                let g = indicator_gradient(ids, labels.map.dims(), p, id) * labels.inv_spacing;
                shader.shade(c, shading.gradient(g), MIN_INDICATOR_GRADIENT)
            }
        }
    }

    /// `c` with the intensity's gradient opacity and shading at `p`, as plain compositing.
    #[inline]
    fn shade_intensity<F: Field>(
        &self,
        field: &F,
        shading: &Shading,
        p: Vec3A,
        mut c: Vec4,
    ) -> Vec4 {
        if self.shader.is_none() && self.gradient_opacity.is_none() {
            return c;
        }
        let g = field.gradient(p, self.inv_two_spacing);
        if let Some(go) = self.gradient_opacity {
            c *= go.factor(g.length());
        }
        if let Some(shader) = shading.shader {
            c = shader.shade(c, shading.gradient(g), self.min_gradient);
        }
        c
    }
}

/// How one sample is shaded: the ray's shader, and the cut face it entered through with the
/// sample's distance along it (samples within the face's reach take its normal).
struct Shading<'a> {
    shader: Option<&'a RayShader>,
    cut_face: Option<(Vec3A, f32)>,
    t: f32,
}

impl Shading<'_> {
    /// The gradient that shades this sample in place of `g` (see [`crate::clip::shading_gradient`]).
    #[inline(always)]
    fn gradient(&self, g: Vec3A) -> Vec3A {
        crate::clip::shading_gradient(self.cut_face, self.t, g)
    }
}
