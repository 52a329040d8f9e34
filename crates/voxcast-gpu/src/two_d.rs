//! The scene's 2D transfer function for the shader: the engine's table appended to the
//! tables buffer at [`OFFSET`] and its domain in `Params` (two_d.wgsl looks it up as the
//! CPU's `Table2d::lookup` does, bilinearly).

use voxcast::Renderer;

use crate::params::Params;

/// Where the 2D table starts in the tables buffer, in vec4 entries: after the two LUTs,
/// the pre-integration table and the gradient-opacity factors (as two_d.wgsl's constant).
pub(crate) const OFFSET: usize = 2 * 4096 + 256 * 256 + 1024 / 4;

/// Appends the 2D table's entries (gradient-major), when the scene has one.
pub(crate) fn append_entries(cpu: &Renderer, t: &mut Vec<[f32; 4]>) {
    if let Some(table) = cpu.integrator().two_d {
        t.extend(table.entries().iter().map(|e| e.to_array()));
    }
}

/// Sets `Params::two_d` and `two_d_shape` from the engine's table (zeros without one).
pub(crate) fn write_params(cpu: &Renderer, p: &mut Params) {
    if let Some(table) = cpu.integrator().two_d {
        let d = table.domain();
        p.two_d = [d.value_lo, d.value_scale, d.gradient_lo, d.gradient_scale];
        p.two_d_shape = [d.shape[0] as f32, d.shape[1] as f32, d.normalize, 0.0];
    }
}
