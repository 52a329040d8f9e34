//! Label maps on the GPU: the ids uploaded per brick as an integer texture (R8Uint or
//! R16Uint, as stored: read with textureLoad, never filtered) and the engine's per-label
//! table as a small storage buffer (layout in shaders/labels.wgsl). A scene without labels
//! binds a 1-texel texture and a header-only table.

use voxcast::label::{LabelIds, LabelMode};
use voxcast::Renderer;

use crate::bricks::{Brick, BrickPlan};
use crate::context::GpuContext;

/// The label bindings of a renderer.
pub(crate) struct LabelUpload {
    /// One texture per brick of the plan.
    pub textures: Vec<wgpu::TextureView>,
    /// Header, step colours, styles.
    pub table: wgpu::Buffer,
    /// Bytes on the device.
    pub bytes: usize,
}

/// The shader's `LABELS` and `LABEL_NEAREST` for `cpu`'s scene.
pub(crate) fn label_config(cpu: &Renderer) -> (u32, bool) {
    match cpu.integrator().labels {
        None => (0, false),
        Some(l) => (
            match l.table.mode {
                LabelMode::Labels => 1,
                LabelMode::Colorize => 2,
                LabelMode::Outline => 3,
            },
            l.table.interpolation == voxcast::label::LabelInterpolation::Nearest,
        ),
    }
}

/// The table as the shader indexes it.
pub(crate) fn table_entries(cpu: &Renderer) -> Vec<[f32; 4]> {
    let Some(l) = cpu.integrator().labels else {
        return vec![[1.0, 0.0, 0.0, 0.0]];
    };
    let n = l.table.styles.len();
    let mut t = Vec::with_capacity(1 + 2 * n);
    t.push([l.tf_ratio, n as f32, 0.0, 0.0]);
    t.extend(l.step_colours.iter().map(|c| c.to_array()));
    t.extend(
        l.table
            .styles
            .iter()
            .zip(&l.table.tf_colour)
            .map(|(s, &tf)| {
                let mut s = s.to_array();
                if tf {
                    s[0] = -1.0;
                }
                s
            }),
    );
    t
}

/// Uploads the ids brick by brick (or the placeholder) and the table.
pub(crate) fn upload(ctx: &GpuContext, cpu: &Renderer, plan: &BrickPlan) -> LabelUpload {
    use wgpu::util::DeviceExt;
    let entries = table_entries(cpu);
    let table = ctx
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("label table"),
            contents: bytemuck::cast_slice(&entries),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        });
    let mut bytes = table.size() as usize;
    let map = cpu.integrator().labels.map(|l| l.map.clone());
    let textures = plan
        .bricks
        .iter()
        .map(|brick| {
            let (view, b) = match &map {
                Some(m) => brick_texture(ctx, m, brick),
                None => texture(ctx, [1, 1, 1], wgpu::TextureFormat::R8Uint, &[0], 1),
            };
            bytes += b;
            view
        })
        .collect();
    LabelUpload {
        textures,
        table,
        bytes,
    }
}

/// One brick's ids.
fn brick_texture(
    ctx: &GpuContext,
    map: &voxcast::label::LabelMap,
    brick: &Brick,
) -> (wgpu::TextureView, usize) {
    let [w, h, d] = brick.dims;
    let dims = map.dims();
    let rows = |out: &mut Vec<u8>, row: &dyn Fn(usize, &mut Vec<u8>)| {
        for z in 0..d {
            for y in 0..h {
                let (gz, gy, gx) = (brick.origin[2] + z, brick.origin[1] + y, brick.origin[0]);
                row(gx + dims[0] * (gy + dims[1] * gz), out);
            }
        }
    };
    let mut bytes = Vec::with_capacity(w * h * d * map.bytes_per_id());
    match map.ids() {
        LabelIds::U8(v) => {
            let v = v.as_slice();
            rows(&mut bytes, &|start, out| {
                out.extend_from_slice(&v[start..start + w])
            });
            texture(ctx, brick.dims, wgpu::TextureFormat::R8Uint, &bytes, 1)
        }
        LabelIds::U16(v) => {
            let v = v.as_slice();
            rows(&mut bytes, &|start, out| {
                out.extend(v[start..start + w].iter().flat_map(|x| x.to_le_bytes()))
            });
            texture(ctx, brick.dims, wgpu::TextureFormat::R16Uint, &bytes, 2)
        }
    }
}

fn texture(
    ctx: &GpuContext,
    [w, h, d]: [usize; 3],
    format: wgpu::TextureFormat,
    data: &[u8],
    texel_bytes: usize,
) -> (wgpu::TextureView, usize) {
    let size = wgpu::Extent3d {
        width: w as u32,
        height: h as u32,
        depth_or_array_layers: d as u32,
    };
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("label ids"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    ctx.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: &texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        data,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some((w * texel_bytes) as u32),
            rows_per_image: Some(h as u32),
        },
        size,
    );
    (
        texture.create_view(&Default::default()),
        w * h * d * texel_bytes,
    )
}

/// The layout entries of bindings 9 (ids) and 10 (table).
pub(crate) fn layout_entries() -> [wgpu::BindGroupLayoutEntry; 2] {
    [
        wgpu::BindGroupLayoutEntry {
            binding: 9,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Uint,
                view_dimension: wgpu::TextureViewDimension::D3,
                multisampled: false,
            },
            count: None,
        },
        wgpu::BindGroupLayoutEntry {
            binding: 10,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        },
    ]
}
