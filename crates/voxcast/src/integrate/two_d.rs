//! Classification by a 2D transfer function: every sample pays for its gradient, whose
//! length is the table's second coordinate and whose direction shades it.

use glam::{Vec3A, Vec4};

use super::{Integrator, Lattice, RayInput};
use crate::sample::Field;
use crate::shade::RayShader;
use crate::transfer::Table2d;

impl Integrator<'_> {
    /// [`Integrator::segment`] under `table`: the classified, shaded, step-corrected colour
    /// of the segment of length `len` sampled at distance `t`, position `p`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn segment_two_d<F: Field>(
        &self,
        table: &Table2d,
        field: &F,
        input: &RayInput,
        shader: Option<&RayShader>,
        lattice: &Lattice,
        t: f32,
        len: f32,
        p: Vec3A,
    ) -> Vec4 {
        let g = field.gradient(p, self.inv_two_spacing);
        let mut c = table.lookup(field.value(p), g.length());
        if len != lattice.step && c.w > 0.0 {
            // The shortened last segment: α = 1 − (1 − α_step)^(len/step), colour alike.
            let a = 1.0 - (1.0 - c.w.min(1.0)).powf(len / lattice.step);
            c *= a / c.w;
        }
        if let Some(shader) = shader {
            if c.w > 0.0 {
                c = shader.shade(
                    c,
                    crate::clip::shading_gradient(input.cut_face, t, g),
                    self.min_gradient,
                );
            }
        }
        c
    }
}
