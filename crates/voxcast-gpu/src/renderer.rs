//! The GPU renderer: a scene resolved by the engine (tables, coefficients, occupancy,
//! camera), uploaded once, then rendered frame by frame with one dispatch per brick.

use std::sync::Arc;

use glam::{DVec3, Vec4};
use wgpu::util::DeviceExt;

use voxcast::camera::Projection;
use voxcast::sample::Interpolation;
use voxcast::scene::{CameraSpec, Compositing, Mode, Refinement, Scene};
use voxcast::transfer::{Classification, PreIntegrated};
use voxcast::volume::Volume;
use voxcast::{Frame, Image, Renderer};

use crate::bricks::{encode_f32, encode_row, plan_bricks, BrickPlan, TexelFormat};
use crate::context::GpuContext;
use crate::error::{GpuError, Result};
use crate::params::Params;
use crate::pipeline::{bind_group_layout, create_pipeline};
use crate::shader::ShaderConfig;

/// Workgroup edge (8 × 8 rays), as `@workgroup_size` in raycast.wgsl.
const GROUP: u32 = 8;
/// Offsets into the tables buffer, in vec4 entries (as the shader's constants).
const LUT_ENTRIES: usize = 4096;
const PREINT_ENTRIES: usize = PreIntegrated::SIZE * PreIntegrated::SIZE;
const GRADIENT_OPACITY_ENTRIES: usize = 1024;
/// Upload slabs of at most this many bytes, so a large volume never needs a second full copy
/// in host memory.
const UPLOAD_SLAB: usize = 16 << 20;

/// Buffers that depend on the image size.
struct Frames {
    width: u32,
    height: u32,
    /// Held for the bind groups (the shader reads and writes them; the host never does).
    _offsets: wgpu::Buffer,
    colour: wgpu::Buffer,
    _aux: wgpu::Buffer,
    counts: wgpu::Buffer,
    colour_readback: wgpu::Buffer,
    counts_readback: wgpu::Buffer,
    bind_groups: Vec<wgpu::BindGroup>,
}

/// A scene ready to render on the GPU.
pub struct GpuRenderer {
    ctx: Arc<GpuContext>,
    cpu: Renderer,
    plan: BrickPlan,
    texel: TexelFormat,
    textures: Vec<wgpu::TextureView>,
    sampler: wgpu::Sampler,
    tables: wgpu::Buffer,
    occupancy: wgpu::Buffer,
    labels: crate::labels::LabelUpload,
    uniforms: Vec<wgpu::Buffer>,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
    config: ShaderConfig,
    frames: Option<Frames>,
    device_bytes: usize,
}

impl GpuRenderer {
    /// Resolves `scene` against `volume` (on the CPU, as the engine does) and uploads the
    /// volume, tables and occupancy to `ctx`'s device.
    pub fn new(ctx: Arc<GpuContext>, scene: &Scene, volume: Arc<Volume>) -> Result<GpuRenderer> {
        let cpu = Renderer::new(scene, volume, 0)?;
        let r = &cpu.scene().render;
        let grid = cpu.volume().grid();
        let dims = grid.dims;
        // Each brick holds its owned box plus the reach of a sample: the cubic stencil and a
        // gradient (3 voxels), one step (pre-integration and refinement look back that far).
        let pad = r.step.ceil() as usize + 4;
        let plan = plan_bricks(dims, ctx.max_texture_size, pad)?;
        let tricubic = r.interpolation == Interpolation::Tricubic;
        let mut texel = if tricubic {
            TexelFormat::float(ctx.float_filterable())
        } else {
            TexelFormat::for_data(cpu.volume().data(), ctx.norm16(), ctx.float_filterable())
        };
        if let Some(state) = cpu.channels() {
            texel = crate::channels::packed(texel, state.volumes.len())?;
        }
        texel.filterable &= !ctx.manual_filtering;
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut textures = Vec::with_capacity(plan.bricks.len());
        let mut device_bytes = 0;
        for brick in &plan.bricks {
            let (view, bytes) = upload_brick(&ctx, &cpu, brick, texel)?;
            textures.push(view);
            device_bytes += bytes;
        }
        let filter = if texel.filterable {
            wgpu::FilterMode::Linear
        } else {
            wgpu::FilterMode::Nearest
        };
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("volume"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: filter,
            min_filter: filter,
            ..Default::default()
        });
        let tables = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("tables"),
            contents: bytemuck::cast_slice(&table_entries(&cpu)),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        });
        let occupancy = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("occupancy"),
            contents: bytemuck::cast_slice(&occupancy_words(&cpu)),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        });
        let labels = crate::labels::upload(&ctx, &cpu, &plan);
        device_bytes += tables.size() as usize + occupancy.size() as usize + labels.bytes;
        let uniforms = plan
            .bricks
            .iter()
            .map(|_| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("params"),
                    size: std::mem::size_of::<Params>() as u64,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            })
            .collect();
        let config = shader_config(&cpu, &plan, texel);
        let layout = bind_group_layout(device, texel.filterable);
        let pipeline = create_pipeline(device, &layout, &config);
        ctx.check(
            pollster::block_on(validation.pop()),
            "preparing the GPU pipeline",
        )?;
        ctx.check(pollster::block_on(scope.pop()), "uploading the volume")?;
        Ok(GpuRenderer {
            ctx,
            cpu,
            plan,
            texel,
            textures,
            sampler,
            tables,
            occupancy,
            labels,
            uniforms,
            layout,
            pipeline,
            config,
            frames: None,
            device_bytes,
        })
    }

    /// The scene's acceleration techniques this path does not implement: PARC (lossless, so
    /// the image is the same without it) and the lossy pyramid techniques (the GPU renders
    /// those scenes exactly instead).
    pub fn unsupported_techniques(&self) -> Vec<&'static str> {
        let a = self.cpu.scene().render.acceleration;
        [
            ("parc", a.parc),
            ("presence", a.presence),
            ("homogeneity", a.homogeneity),
            ("beta", a.beta),
        ]
        .into_iter()
        .filter_map(|(name, on)| on.then_some(name))
        .collect()
    }

    /// The engine renderer holding the scene-side state (scene, camera, tables).
    pub fn cpu(&self) -> &Renderer {
        &self.cpu
    }

    /// The device this renders on.
    pub fn context(&self) -> &Arc<GpuContext> {
        &self.ctx
    }

    /// Bytes this renderer holds on the device (volume textures and tables; frame buffers
    /// not counted).
    pub fn device_bytes(&self) -> usize {
        self.device_bytes
    }

    /// How the volume was cut into bricks (one brick when it fits the texture limit).
    pub fn bricks(&self) -> &BrickPlan {
        &self.plan
    }

    /// Moves the camera or resizes the image; no per-volume work is redone.
    pub fn set_view(&mut self, camera: CameraSpec, width: u32, height: u32) -> Result<()> {
        self.cpu.set_view(camera, width, height)?;
        let config = shader_config(&self.cpu, &self.plan, self.texel);
        if config != self.config {
            self.pipeline = create_pipeline(&self.ctx.device, &self.layout, &config);
            self.config = config;
        }
        Ok(())
    }

    /// Replaces the transfer function: the engine rebuilds its tables and the occupancy, and
    /// only those are uploaded again (the volume textures stay).
    pub fn set_transfer_function(
        &mut self,
        spec: voxcast::scene::TransferFunctionSpec,
    ) -> Result<()> {
        self.cpu.set_transfer_function(spec)?;
        self.upload_classification("uploading the transfer function")
    }

    /// Restyles the labels (the engine rebuilds their table and the occupancy; the ids on
    /// the device stay).
    pub fn set_labels(&mut self, spec: voxcast::label::LabelsSpec) -> Result<()> {
        self.cpu.set_labels(spec)?;
        self.upload_classification("uploading the labels")
    }

    /// Restyles the channels (transfer functions, visibility): the engine rebuilds their
    /// tables and the occupancy, and only those are uploaded again (the voxels stay).
    pub fn set_channels(&mut self, specs: Vec<voxcast::channel::ChannelSpec>) -> Result<()> {
        self.cpu.set_channels(specs)?;
        self.upload_classification("uploading the channels")
    }

    /// Uploads what the engine's classification made (tables, occupancy, the label table)
    /// and switches the pipeline when the shader's configuration changed.
    fn upload_classification(&mut self, what: &str) -> Result<()> {
        let entries = table_entries(&self.cpu);
        let bytes: &[u8] = bytemuck::cast_slice(&entries);
        if bytes.len() as u64 != self.tables.size() {
            // A 2D table came, went or changed size: a new buffer, and new bind groups.
            self.tables = self
                .ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("tables"),
                    contents: bytes,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                });
            self.frames = None;
        }
        let queue = &self.ctx.queue;
        queue.write_buffer(&self.tables, 0, bytes);
        queue.write_buffer(
            &self.occupancy,
            0,
            bytemuck::cast_slice(&occupancy_words(&self.cpu)),
        );
        queue.write_buffer(
            &self.labels.table,
            0,
            bytemuck::cast_slice(&crate::labels::table_entries(&self.cpu)),
        );
        let config = shader_config(&self.cpu, &self.plan, self.texel);
        if config != self.config {
            self.pipeline = create_pipeline(&self.ctx.device, &self.layout, &config);
            self.config = config;
        }
        self.ctx.check(None, what)
    }

    /// Renders one frame.
    pub fn render(&mut self) -> Result<Frame> {
        let (width, height) = (self.cpu.camera().width, self.cpu.camera().height);
        if self
            .frames
            .as_ref()
            .is_none_or(|f| f.width != width || f.height != height)
        {
            self.frames = None;
            self.frames = Some(self.frame_buffers(width, height)?);
        }
        let device = &self.ctx.device;
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let order = self.visibility_order();
        let base = self.base_params();
        for (pass, &b) in order.iter().enumerate() {
            let brick = &self.plan.bricks[b];
            let mut p = base;
            p.brick_lo[..3].copy_from_slice(&brick.owned_lo);
            p.brick_hi[..3].copy_from_slice(&brick.owned_hi);
            p.tex_origin = [
                brick.origin[0] as i32,
                brick.origin[1] as i32,
                brick.origin[2] as i32,
                0,
            ];
            p.tex_dims[..3].copy_from_slice(&brick.dims.map(|n| n as f32));
            p.image[2] = pass as u32;
            p.image[3] = (pass + 1 == order.len()) as u32;
            self.ctx
                .queue
                .write_buffer(&self.uniforms[b], 0, bytemuck::bytes_of(&p));
        }
        let frames = self.frames.as_ref().expect("frame buffers were just made");
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.clear_buffer(&frames.counts, 0, None);
        for &b in &order {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("raycast"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &frames.bind_groups[b], &[]);
            pass.dispatch_workgroups(width.div_ceil(GROUP), height.div_ceil(GROUP), 1);
        }
        encoder.copy_buffer_to_buffer(&frames.colour, 0, &frames.colour_readback, 0, None);
        encoder.copy_buffer_to_buffer(&frames.counts, 0, &frames.counts_readback, 0, None);
        self.ctx.queue.submit([encoder.finish()]);
        let colour = frames.colour_readback.slice(..);
        let counts = frames.counts_readback.slice(..);
        colour.map_async(wgpu::MapMode::Read, |_| {});
        counts.map_async(wgpu::MapMode::Read, |_| {});
        let polled = device.poll(wgpu::PollType::wait_indefinitely());
        self.ctx
            .check(pollster::block_on(memory.pop()), "rendering")?;
        self.ctx
            .check(pollster::block_on(validation.pop()), "rendering")?;
        polled.map_err(|e| GpuError::Render {
            adapter: self.ctx.info.name.clone(),
            message: format!("waiting for the frame: {e}"),
        })?;
        let mapped = |e: wgpu::MapRangeError| GpuError::Render {
            adapter: self.ctx.info.name.clone(),
            message: format!("reading the frame back: {e}"),
        };
        let mut image = Image::new(width, height);
        {
            let bytes = colour.get_mapped_range().map_err(mapped)?;
            let texels: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
            for (out, t) in image.pixels.iter_mut().zip(texels) {
                *out = Vec4::from_array(*t);
            }
        }
        let samples = {
            let bytes = counts.get_mapped_range().map_err(mapped)?;
            let words: &[u32] = bytemuck::cast_slice(&bytes);
            words.iter().map(|&w| w as u64).sum()
        };
        frames.colour_readback.unmap();
        frames.counts_readback.unmap();
        Ok(Frame { image, samples })
    }

    /// Brick indices front to back along every ray (back to front for eq. 5): a key that
    /// grows by one at each brick a ray enters, so one order serves all rays.
    fn visibility_order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.plan.bricks.len()).collect();
        if order.len() == 1 {
            return order;
        }
        let cam = self.cpu.camera();
        let grid = self.cpu.volume().grid();
        let (lo, _) = grid.bounds();
        let spacing = DVec3::from(grid.spacing);
        let key = |b: usize| -> i64 {
            let idx = self.plan.bricks[b].index;
            match cam.projection {
                // Parallel rays: along each axis they all move the same way.
                Projection::Orthographic => (0..3)
                    .map(|a| idx[a] as i64 * (cam.forward[a].signum() as i64))
                    .sum(),
                // Rays from the eye: each axis's brick index moves away from the eye's.
                Projection::Perspective => {
                    let eye = (cam.eye - lo) / spacing;
                    (0..3)
                        .map(|a| {
                            let e = self.eye_brick(eye[a], a);
                            (idx[a] as i64 - e).abs()
                        })
                        .sum()
                }
            }
        };
        order.sort_by_key(|&b| key(b));
        if self.cpu.scene().render.mode == Mode::Composite
            && self.cpu.scene().render.compositing == Compositing::BackToFront
        {
            order.reverse();
        }
        order
    }

    /// The brick index (possibly outside the grid) holding index coordinate `x` on `axis`.
    fn eye_brick(&self, x: f64, axis: usize) -> i64 {
        let bricks: Vec<_> = self
            .plan
            .bricks
            .iter()
            .filter(|b| (0..3).all(|a| a == axis || b.index[a] == 0))
            .collect();
        if x < 0.0 {
            return -1;
        }
        for b in &bricks {
            if (x as f32) < b.owned_hi[axis] {
                return b.index[axis] as i64;
            }
        }
        bricks.len() as i64
    }

    /// The frame's parameters common to every brick.
    fn base_params(&self) -> Params {
        let cpu = &self.cpu;
        let cam = cpu.camera();
        let grid = cpu.volume().grid();
        let (lo, hi) = grid.bounds();
        let spacing = DVec3::from(grid.spacing);
        let integ = cpu.integrator();
        let (lut_lo, lut_scale) = integ.lut.domain();
        let (pre_lo, pre_scale) = integ.preintegrated.map_or((0.0, 1.0), |p| p.domain());
        let v4 = |v: DVec3, w: f32| [v.x as f32, v.y as f32, v.z as f32, w];
        let shader = integ.shader;
        let light = shader.and_then(|s| s.light).unwrap_or_default();
        let go = integ
            .gradient_opacity
            .map_or(0.0, |g| g.normalize * g.table().1);
        let mut roulette = integ.roulette.unwrap_or((0.0, 1.0));
        let mut blocks = cpu.skipping().map_or([1, 1, 1], |(_, o)| o.blocks);
        if let Some(e) = integ.extremes {
            // Projections: their walk's blocks, and (in roulette's place) the extreme at
            // which a ray stops and the walked block's edge.
            blocks = e.blocks;
            roulette = (
                if integ.mode == Mode::Mip {
                    e.top
                } else {
                    e.bottom
                },
                e.edge(),
            );
        }
        let r = &cpu.scene().render;
        let mut params = Params {
            eye: v4(cam.eye - lo, cam.half_height as f32),
            forward: v4(cam.forward, cam.width as f32 / cam.height as f32),
            right: v4(cam.right, integ.step),
            up: v4(cam.up, 1.0 - integ.termination),
            extent: v4(hi - lo, integ.min_gradient),
            inv_spacing: v4(spacing.recip(), integ.iso_value),
            inv_two_spacing: [
                integ.inv_two_spacing.x,
                integ.inv_two_spacing.y,
                integ.inv_two_spacing.z,
                self.texel.scale,
            ],
            dims: [
                grid.dims[0] as f32,
                grid.dims[1] as f32,
                grid.dims[2] as f32,
                self.texel.offset,
            ],
            brick_lo: [0.0, 0.0, 0.0, lut_lo],
            brick_hi: [0.0, 0.0, 0.0, lut_scale],
            tex_dims: [0.0, 0.0, 0.0, pre_lo],
            shade: shader.map_or([0.0; 4], |s| {
                [s.ambient, s.diffuse, s.specular, s.shininess]
            }),
            light: [light.x, light.y, light.z, pre_scale],
            roulette: [roulette.0, roulette.1, go, integ.step],
            tex_origin: [0; 4],
            image: [cam.width, cam.height, 0, 0],
            blocks: [
                blocks[0] as u32,
                blocks[1] as u32,
                blocks[2] as u32,
                (r.seed ^ (r.seed >> 32)) as u32,
            ],
            ..crate::clip::clip_params(cpu)
        };
        crate::two_d::write_params(cpu, &mut params);
        params
    }

    /// Allocates the per-image buffers and bind groups.
    fn frame_buffers(&self, width: u32, height: u32) -> Result<Frames> {
        let device = &self.ctx.device;
        let pixels = width as u64 * height as u64;
        let state_bytes = pixels * 16;
        let limit = self.ctx.limits.max_storage_buffer_binding_size as u64;
        if state_bytes > limit || state_bytes > self.ctx.limits.max_buffer_size {
            return Err(GpuError::Limit(format!(
                "a {width}×{height} image needs {state_bytes} bytes of per-pixel state, over the \
                 adapter's storage buffer limit of {limit} bytes"
            )));
        }
        let groups = (width.div_ceil(GROUP) as u64) * (height.div_ceil(GROUP) as u64);
        let storage = |label, size: u64, extra| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(16),
                usage: wgpu::BufferUsages::STORAGE | extra,
                mapped_at_creation: false,
            })
        };
        let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let offsets = if self.config.jitter {
            let data: Vec<f32> = (0..height)
                .flat_map(|y| (0..width).map(move |x| (x, y)))
                .map(|(x, y)| self.cpu.sample_offset(x, y))
                .collect();
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("offsets"),
                contents: bytemuck::cast_slice(&data),
                usage: wgpu::BufferUsages::STORAGE,
            })
        } else {
            storage("offsets", 16, wgpu::BufferUsages::empty())
        };
        let colour = storage("colour", state_bytes, wgpu::BufferUsages::COPY_SRC);
        let aux = storage("aux", state_bytes, wgpu::BufferUsages::empty());
        let counts = storage(
            "counts",
            groups * 4,
            wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        );
        let readback = |label, size: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(16),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let colour_readback = readback("colour readback", state_bytes);
        let counts_readback = readback("counts readback", groups * 4);
        let bind_groups = (0..self.plan.bricks.len())
            .map(|b| {
                let entries = [
                    self.uniforms[b].as_entire_binding(),
                    wgpu::BindingResource::TextureView(&self.textures[b]),
                    wgpu::BindingResource::Sampler(&self.sampler),
                    self.tables.as_entire_binding(),
                    self.occupancy.as_entire_binding(),
                    offsets.as_entire_binding(),
                    colour.as_entire_binding(),
                    aux.as_entire_binding(),
                    counts.as_entire_binding(),
                    wgpu::BindingResource::TextureView(&self.labels.textures[b]),
                    self.labels.table.as_entire_binding(),
                ];
                let entries: Vec<wgpu::BindGroupEntry> = entries
                    .into_iter()
                    .enumerate()
                    .map(|(i, resource)| wgpu::BindGroupEntry {
                        binding: i as u32,
                        resource,
                    })
                    .collect();
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("raycast"),
                    layout: &self.layout,
                    entries: &entries,
                })
            })
            .collect();
        self.ctx.check(
            pollster::block_on(scope.pop()),
            "allocating the frame buffers",
        )?;
        Ok(Frames {
            width,
            height,
            _offsets: offsets,
            colour,
            _aux: aux,
            counts,
            colour_readback,
            counts_readback,
            bind_groups,
        })
    }
}

/// The shader specialization for the renderer's scene.
fn shader_config(cpu: &Renderer, plan: &BrickPlan, texel: TexelFormat) -> ShaderConfig {
    let r = &cpu.scene().render;
    let integ = cpu.integrator();
    let mode = match r.mode {
        Mode::Composite => 0,
        Mode::Mip => 1,
        Mode::Minip => 2,
        Mode::Average => 3,
        Mode::Isosurface => 4,
    };
    let filter = match r.interpolation {
        Interpolation::Nearest => 0,
        Interpolation::Trilinear => 1,
        Interpolation::Tricubic | Interpolation::Bspline => 2,
        Interpolation::CatmullRom => 3,
    };
    let shininess = integ.shader.map_or(0.0, |s| s.shininess);
    let composite = r.mode == Mode::Composite;
    let (labels, label_nearest) = crate::labels::label_config(cpu);
    ShaderConfig {
        labels,
        label_nearest,
        mode,
        filter,
        hw_filter: texel.filterable,
        classification: if composite {
            match r.classification {
                Classification::Post => 0,
                Classification::Pre => 1,
                Classification::Preintegrated => 2,
            }
        } else {
            0
        },
        back_to_front: composite && r.compositing == Compositing::BackToFront,
        shading: integ.shader.is_some(),
        gradient_opacity: composite
            && cpu
                .channels()
                .map_or(integ.gradient_opacity.is_some(), |s| {
                    crate::channels::gradient_opacity(s)
                }),
        // Bricked isosurfaces walk every sample: a crossing's refinement then never reaches
        // back further than one step, which the bricks' overlap covers.
        skipping: r.acceleration.ess
            && (cpu.skipping().is_some() || integ.extremes.is_some())
            && !(plan.is_bricked() && r.mode == Mode::Isosurface),
        roulette: composite && integ.roulette.is_some(),
        jitter: r.jitter,
        bricked: plan.is_bricked(),
        orthographic: cpu.camera().projection == Projection::Orthographic,
        directional: integ.shader.is_some_and(|s| s.light.is_some()),
        integral_shininess: shininess.fract() == 0.0 && (0.0..=256.0).contains(&shininess),
        bisection: r.refinement == Refinement::Bisection,
        two_d: composite && integ.two_d.is_some(),
        channels: crate::channels::count(cpu),
    }
}

/// LUT, display LUT, pre-integration table and gradient-opacity factors, as the shader
/// indexes them.
fn table_entries(cpu: &Renderer) -> Vec<[f32; 4]> {
    let integ = cpu.integrator();
    let mut t = Vec::with_capacity(2 * LUT_ENTRIES + PREINT_ENTRIES + GRADIENT_OPACITY_ENTRIES / 4);
    let lut = |l: &voxcast::transfer::Lut, t: &mut Vec<[f32; 4]>| {
        debug_assert_eq!(l.len(), LUT_ENTRIES);
        t.extend(l.entries().iter().map(|e| e.to_array()));
    };
    lut(integ.lut, &mut t);
    lut(integ.display_lut, &mut t);
    match integ.preintegrated {
        Some(p) => t.extend(p.entries().iter().map(|e| e.to_array())),
        None => t.extend(std::iter::repeat_n([0.0; 4], PREINT_ENTRIES)),
    }
    let mut factors = vec![1.0f32; GRADIENT_OPACITY_ENTRIES];
    if let Some(g) = integ.gradient_opacity {
        factors.copy_from_slice(&g.table().0[..GRADIENT_OPACITY_ENTRIES]);
    }
    t.extend(factors.chunks(4).map(|c| [c[0], c[1], c[2], c[3]]));
    debug_assert_eq!(t.len(), crate::two_d::OFFSET);
    crate::two_d::append_entries(cpu, &mut t);
    crate::channels::append_entries(cpu, &mut t);
    t
}

/// Occupancy flags with proximity distances, one word per macrocell (flag | distance << 8);
/// for MIP / MinIP, each walked block's threshold (`ExtremeBounds`), as f32 bits.
fn occupancy_words(cpu: &Renderer) -> Vec<u32> {
    let integ = cpu.integrator();
    if let Some(e) = integ.extremes {
        let t = if integ.mode == Mode::Mip {
            &e.above
        } else {
            &e.below
        };
        return t.iter().map(|v| v.to_bits()).collect();
    }
    match cpu.skipping() {
        Some((_, o)) => {
            let [bx, by, bz] = o.blocks;
            let mut words = Vec::with_capacity(bx * by * bz);
            for k in 0..bz {
                for j in 0..by {
                    for i in 0..bx {
                        words.push(o.get(i, j, k) as u32 | (o.distance(i, j, k) as u32) << 8);
                    }
                }
            }
            words
        }
        None => vec![1 | 1 << 8],
    }
}

/// Uploads one brick's voxels (or prefiltered coefficients) as a 3D texture, in slabs.
fn upload_brick(
    ctx: &GpuContext,
    cpu: &Renderer,
    brick: &crate::bricks::Brick,
    texel: TexelFormat,
) -> Result<(wgpu::TextureView, usize)> {
    let [w, h, d] = brick.dims;
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("volume brick"),
        size: wgpu::Extent3d {
            width: w as u32,
            height: h as u32,
            depth_or_array_layers: d as u32,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: texel.format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let dims = cpu.volume().grid().dims;
    let slab = (UPLOAD_SLAB / (w * h * texel.bytes)).max(1);
    let mut bytes = Vec::with_capacity(slab.min(d) * w * h * texel.bytes);
    let mut scratch = Vec::new();
    let mut z0 = 0;
    while z0 < d {
        let z1 = (z0 + slab).min(d);
        bytes.clear();
        for z in z0..z1 {
            for y in 0..h {
                let (gz, gy, gx) = (brick.origin[2] + z, brick.origin[1] + y, brick.origin[0]);
                let start = gx + dims[0] * (gy + dims[1] * gz);
                let run = start..start + w;
                match (cpu.coefficients(), cpu.channels()) {
                    (Some(c), _) => encode_f32(&c[run], &mut bytes),
                    (None, Some(state)) => {
                        crate::channels::encode_row(state, run, texel, &mut scratch, &mut bytes)
                    }
                    (None, None) => encode_row(cpu.volume().data(), run, texel, &mut bytes),
                }
            }
        }
        ctx.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d {
                    x: 0,
                    y: 0,
                    z: z0 as u32,
                },
                aspect: wgpu::TextureAspect::All,
            },
            &bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some((w * texel.bytes) as u32),
                rows_per_image: Some(h as u32),
            },
            wgpu::Extent3d {
                width: w as u32,
                height: h as u32,
                depth_or_array_layers: (z1 - z0) as u32,
            },
        );
        z0 = z1;
    }
    let view = texture.create_view(&Default::default());
    Ok((view, w * h * d * texel.bytes))
}
