//! The shader's uniform block: the frame's camera, grid and integration parameters, laid out
//! as `Params` in field.wgsl (every field a 16-byte vector, so no padding rules apply).

use bytemuck::{Pod, Zeroable};

/// `Params` of field.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub(crate) struct Params {
    pub eye: [f32; 4],
    pub forward: [f32; 4],
    pub right: [f32; 4],
    pub up: [f32; 4],
    pub extent: [f32; 4],
    pub inv_spacing: [f32; 4],
    pub inv_two_spacing: [f32; 4],
    pub dims: [f32; 4],
    pub brick_lo: [f32; 4],
    pub brick_hi: [f32; 4],
    pub tex_dims: [f32; 4],
    pub shade: [f32; 4],
    pub light: [f32; 4],
    pub roulette: [f32; 4],
    pub tex_origin: [i32; 4],
    pub image: [u32; 4],
    pub blocks: [u32; 4],
    /// x: clip half-spaces in use; y: cut-face reach (world, 0 = off).
    pub clip: [f32; 4],
    /// The clip's half-spaces: unit normal (xyz) and offset (w), relative to the low corner.
    pub clip_planes: [[f32; 4]; voxcast::clip::MAX_HALF_SPACES],
    /// The 2D transfer function's domain: value lo, columns per value, gradient lo, rows per
    /// gradient unit (see `two_d.rs`).
    pub two_d: [f32; 4],
    /// Its columns, rows, world gradient length to its unit, 0.
    pub two_d_shape: [f32; 4],
}
