//! Multi-channel volumes on the GPU (the model: `voxcast::channel`). All channels share one
//! grid and channel 0's voxel type, so each brick is one texture whose component c is
//! channel c (R, RG or RGBA of the format one channel would take): one filtered fetch reads
//! every channel's value. Each channel's step LUT and gradient-opacity factors go into the
//! tables buffer after the single-channel tables, behind a small header (layout below, as
//! shaders/channels.wgsl indexes it).

use voxcast::channel::ChannelState;
use voxcast::Renderer;

use crate::bricks::{encode_row as encode_scalar_row, TexelFormat};
use crate::error::{GpuError, Result};

/// Where the channels' header starts in the tables buffer, in vec4 entries: where a 2D
/// table would (a multi-channel scene has none), as channels.wgsl's `CHANNEL_HEADER`.
pub(crate) const HEADER: usize = crate::two_d::OFFSET;
/// Header entries: the visible mask, then one (LUT lo, LUT scale, gradient-opacity scale or
/// −1 without, min gradient) per channel slot, padded to 8.
const HEADER_ENTRIES: usize = 8;
/// Entries per channel after the header: its 4096-entry LUT and 1024 factors packed 4 a texel.
const STRIDE: usize = LUT_ENTRIES + GRADIENT_OPACITY_ENTRIES / 4;
const LUT_ENTRIES: usize = 4096;
const GRADIENT_OPACITY_ENTRIES: usize = 1024;

/// The texel format holding `count` channels of `single` (one channel's format): R, RG or
/// RGBA of it, so values and the mapping back to data stay exactly those of one channel.
pub(crate) fn packed(single: TexelFormat, count: usize) -> Result<TexelFormat> {
    use wgpu::TextureFormat as F;
    let components = match count {
        1 => 1,
        2 => 2,
        3 | 4 => 4,
        n => {
            return Err(GpuError::Limit(format!(
                "{n} channels: the GPU path packs 1 to 4 channels into one texel"
            )))
        }
    };
    let format = match (single.format, components) {
        (f, 1) => f,
        (F::R8Unorm, 2) => F::Rg8Unorm,
        (F::R8Unorm, _) => F::Rgba8Unorm,
        (F::R16Unorm, 2) => F::Rg16Unorm,
        (F::R16Unorm, _) => F::Rgba16Unorm,
        (F::R32Float, 2) => F::Rg32Float,
        (F::R32Float, _) => F::Rgba32Float,
        (f, _) => {
            return Err(GpuError::Limit(format!(
                "multi-channel volumes stored as {f:?}: no packed format for them"
            )))
        }
    };
    Ok(TexelFormat {
        format,
        bytes: single.bytes * components,
        ..single
    })
}

/// One channel's format within `packed`, and the components a texel has.
fn scalar(packed: TexelFormat) -> (TexelFormat, usize) {
    use wgpu::TextureFormat as F;
    let (format, components) = match packed.format {
        F::Rg8Unorm => (F::R8Unorm, 2),
        F::Rgba8Unorm => (F::R8Unorm, 4),
        F::Rg16Unorm => (F::R16Unorm, 2),
        F::Rgba16Unorm => (F::R16Unorm, 4),
        F::Rg32Float => (F::R32Float, 2),
        F::Rgba32Float => (F::R32Float, 4),
        f => (f, 1),
    };
    let single = TexelFormat {
        format,
        bytes: packed.bytes / components,
        ..packed
    };
    (single, components)
}

/// Appends the packed texels of the grid points at `range` (one x-run) of every channel;
/// `scratch` holds the channels' runs before they are interleaved (reused across rows, so a
/// slab needs no copy of the volume beyond itself).
pub(crate) fn encode_row(
    state: &ChannelState,
    range: std::ops::Range<usize>,
    packed: TexelFormat,
    scratch: &mut Vec<u8>,
    out: &mut Vec<u8>,
) {
    let (single, components) = scalar(packed);
    let n = range.len();
    scratch.clear();
    for v in &state.volumes {
        encode_scalar_row(v.data(), range.clone(), single, scratch);
    }
    let b = single.bytes;
    let count = state.volumes.len();
    for x in 0..n {
        for c in 0..components {
            if c < count {
                let at = (c * n + x) * b;
                out.extend_from_slice(&scratch[at..at + b]);
            } else {
                // An unused component (three channels in RGBA): never read.
                out.extend(std::iter::repeat_n(0u8, b));
            }
        }
    }
}

/// The shader's `CHANNELS`: how many channels the scene has (0 without `channels`).
pub(crate) fn count(cpu: &Renderer) -> u32 {
    cpu.channels().map_or(0, |s| s.volumes.len() as u32)
}

/// Whether some channel's transfer function has gradient opacity.
pub(crate) fn gradient_opacity(state: &ChannelState) -> bool {
    state.classes.iter().any(|c| c.gradient_opacity.is_some())
}

/// Appends the header and every channel's tables, when the scene has channels (`t` then
/// holds exactly the single-channel tables, [`HEADER`] entries).
pub(crate) fn append_entries(cpu: &Renderer, t: &mut Vec<[f32; 4]>) {
    let Some(state) = cpu.channels() else {
        return;
    };
    debug_assert_eq!(t.len(), HEADER);
    let mut mask = [0.0f32; 4];
    for &i in &state.shown {
        if let Some(m) = mask.get_mut(i) {
            *m = 1.0;
        }
    }
    t.push(mask);
    let mut slots = [[0.0f32; 4]; HEADER_ENTRIES - 1];
    for (slot, class) in slots.iter_mut().zip(&state.classes) {
        let (lo, scale) = class.lut.domain();
        let go = class
            .gradient_opacity
            .as_ref()
            .map_or(-1.0, |g| g.normalize * g.table().1);
        *slot = [lo, scale, go, class.min_gradient];
    }
    t.extend_from_slice(&slots);
    for class in &state.classes {
        debug_assert_eq!(class.lut.len(), LUT_ENTRIES);
        t.extend(class.lut.entries().iter().map(|e| e.to_array()));
        let mut factors = vec![1.0f32; GRADIENT_OPACITY_ENTRIES];
        if let Some(g) = &class.gradient_opacity {
            factors.copy_from_slice(&g.table().0[..GRADIENT_OPACITY_ENTRIES]);
        }
        t.extend(factors.chunks(4).map(|c| [c[0], c[1], c[2], c[3]]));
    }
    debug_assert_eq!(
        t.len(),
        HEADER + HEADER_ENTRIES + state.classes.len() * STRIDE
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_formats_unpack_to_one_channel() {
        let single = TexelFormat::float(true);
        for (n, components) in [(1, 1), (2, 2), (3, 4), (4, 4)] {
            let p = packed(single, n).unwrap();
            assert_eq!(p.bytes, 4 * components);
            assert_eq!(scalar(p), (single, components));
        }
        assert!(packed(single, 5).is_err());
    }
}
