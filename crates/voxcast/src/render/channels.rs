//! A renderer's channels (see [`crate::channel`]): their tables, their skipping, their
//! frames, and restyling them in place (what a per-channel transfer function editor calls).

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use glam::Vec4;

use super::tables::tables;
use super::tiles::TileTracer;
use super::{Frame, Progress, Renderer};
use crate::accel::{DepthBounds, Macrocells, Occupancy, SkipIntervals, Visibility};
use crate::channel::{ChannelClass, ChannelRays, ChannelSpec, ChannelState};
use crate::error::{Error, Result};
use crate::integrate::{Integrator, RayInput, Scratch};
use crate::interval::{IntervalIterator, WholeRay};
use crate::sample::{
    BSplineKernel, CatmullRomKernel, Cubic, Field, Interpolation, Nearest, Trilinear,
};
use crate::scene::Scene;
use crate::shade::MIN_GRADIENT;
use crate::volume::{Volume, Voxel};
use crate::with_voxels;

/// Evaluates `$body` with `$fields` bound to a `Vec` of the scene's reconstruction filter
/// over each channel's voxels (all of channel 0's type): one monomorphized copy of the
/// channel integrator per (filter, type).
macro_rules! with_channel_fields {
    ($r:expr, $state:expr, |$fields:ident| $body:expr) => {{
        let dims = $r.volume.grid().dims;
        let volumes = &$state.volumes;
        match $r.scene.render.interpolation {
            Interpolation::Nearest => with_voxels!($r.volume.data(), |v| {
                let $fields: Vec<_> = typed(v, volumes).map(|c| Nearest::new(c, dims)).collect();
                $body
            }),
            // Tricubic is refused for channels (scene validation); trilinear stands in.
            Interpolation::Trilinear | Interpolation::Tricubic => {
                with_voxels!($r.volume.data(), |v| {
                    let $fields: Vec<_> =
                        typed(v, volumes).map(|c| Trilinear::new(c, dims)).collect();
                    $body
                })
            }
            Interpolation::CatmullRom => with_voxels!($r.volume.data(), |v| {
                let $fields: Vec<_> = typed(v, volumes)
                    .map(|c| Cubic::<_, CatmullRomKernel>::new(c, dims))
                    .collect();
                $body
            }),
            Interpolation::Bspline => with_voxels!($r.volume.data(), |v| {
                let $fields: Vec<_> = typed(v, volumes)
                    .map(|c| Cubic::<_, BSplineKernel>::new(c, dims))
                    .collect();
                $body
            }),
        }
    }};
}

/// Every channel's voxels as `&[T]`, `T` being channel 0's type (`like` is its voxels).
fn typed<'a, T: Voxel>(
    like: &'a [T],
    volumes: &'a [Arc<Volume>],
) -> impl Iterator<Item = &'a [T]> + 'a {
    volumes.iter().enumerate().map(move |(i, v)| match i {
        0 => like,
        // `Volume::with_channels` admits only channels of channel 0's type.
        _ => v
            .data()
            .typed::<T>()
            .expect("channels share channel 0's voxel type"),
    })
}

impl ChannelState {
    /// The channels of `scene` on `volume` (which carries them: [`Scene::load_volume`]
    /// attaches them), or `None` for a single-channel scene.
    pub(super) fn resolve(scene: &Scene, volume: &Arc<Volume>) -> Result<Option<ChannelState>> {
        let Some(specs) = &scene.channels else {
            return Ok(None);
        };
        if volume.channel_count() != specs.len() {
            return Err(Error::invalid(
                "channels",
                format!(
                    "the scene has {} channels, the volume {} (open it with Scene::load_volume, which picks the scene's channels)",
                    specs.len(),
                    volume.channel_count()
                ),
            ));
        }
        let mut volumes = vec![volume.clone()];
        volumes.extend(volume.extra_channels().iter().cloned());
        let mut state = ChannelState {
            volumes,
            transfer_functions: Vec::new(),
            classes: Vec::new(),
            shown: Vec::new(),
            cells: Vec::new(),
        };
        state.restyle(scene, specs)?;
        Ok(Some(state))
    }

    /// Resolves `specs` (one per channel) into the transfer functions and tables.
    fn restyle(&mut self, scene: &Scene, specs: &[ChannelSpec]) -> Result<()> {
        let mut tfs = Vec::with_capacity(specs.len());
        for (i, spec) in specs.iter().enumerate() {
            let tf = spec
                .transfer_function
                .resolve_in(scene.base_dir.as_deref())
                .map_err(|e| e.under(&format!("channels[{i}]")))?;
            tfs.push(tf);
        }
        self.transfer_functions = tfs;
        self.retable(scene);
        self.shown = (0..specs.len()).filter(|&i| specs[i].visible).collect();
        Ok(())
    }

    /// Rebuilds the tables for the scene's step.
    fn retable(&mut self, scene: &Scene) {
        let h = self.volumes[0].grid().voxel_length();
        self.classes = self
            .volumes
            .iter()
            .zip(&self.transfer_functions)
            .map(|(volume, tf)| {
                let (lut, display_lut, _, gradient_opacity) = tables(scene, volume, tf);
                ChannelClass {
                    lut,
                    display_lut,
                    gradient_opacity,
                    min_gradient: MIN_GRADIENT * (volume.range().span() / h) as f32,
                }
            })
            .collect();
    }
}

impl Renderer {
    /// The channels and their resolved tables, for a multi-channel scene (what the GPU path
    /// uploads).
    pub fn channels(&self) -> Option<&ChannelState> {
        self.channels.as_ref()
    }

    /// Builds every channel's block bounds when the scene skips empty space (again after
    /// the filter changed: its footprint widens the bounds), or drops them.
    pub(super) fn build_channel_cells(&mut self) {
        let r = &self.scene.render;
        let wanted = r.acceleration.ess || r.acceleration.parc;
        let interpolation = r.interpolation;
        let pool = &self.pool;
        let Some(state) = self.channels.as_mut() else {
            return;
        };
        state.cells = match wanted {
            false => Vec::new(),
            true => state
                .volumes
                .iter()
                .map(|v| {
                    let dims = v.grid().dims;
                    pool.install(|| {
                        with_voxels!(v.data(), |x| Macrocells::build(x, dims, interpolation))
                    })
                })
                .collect(),
        };
    }

    /// The union of the visible channels' occupancies on the block grid of `like` (channel
    /// 0's macrocells): a block is sampled when any visible channel is visible in it.
    pub(super) fn channel_occupancy(&self, like: &Macrocells) -> Option<Occupancy> {
        let state = self.channels.as_ref()?;
        let mut union: Option<Occupancy> = None;
        for &i in &state.shown {
            let (Some(cells), Some(class)) = (state.cells.get(i), state.classes.get(i)) else {
                continue;
            };
            let lut = Visibility::Opacity(&class.display_lut);
            let o = self.pool.install(|| Occupancy::build(cells, lut));
            union = Some(match union {
                None => o,
                Some(u) => union_of(u, &o),
            });
        }
        // Nothing visible: every block empty.
        Some(union.unwrap_or_else(|| {
            let none = crate::transfer::Lut::from_fn(self.volume.range(), |_| Vec4::ZERO);
            self.pool
                .install(|| Occupancy::build(like, Visibility::Opacity(&none)))
        }))
    }

    /// Restyles the channels (transfer functions and visibility) over the same voxels: the
    /// tables and the occupancy are rebuilt, the voxels stay. The channels' files cannot
    /// change here, nor their number: new files mean a new renderer.
    pub fn set_channels(&mut self, specs: Vec<ChannelSpec>) -> Result<()> {
        let Some(current) = self.scene.channels.as_ref() else {
            return Err(Error::invalid(
                "channels",
                "this renderer was prepared for a single-channel volume: open the scene with channels",
            ));
        };
        if specs.len() != current.len() {
            return Err(Error::invalid(
                "channels",
                format!(
                    "{} channels given, the renderer has {}",
                    specs.len(),
                    current.len()
                ),
            ));
        }
        for (i, (a, b)) in specs.iter().zip(current).enumerate() {
            if a.source != b.source || a.file_channel(i) != b.file_channel(i) {
                return Err(Error::invalid(
                    format!("channels[{i}].source"),
                    "a channel's voxels must stay those the renderer was prepared with",
                ));
            }
        }
        let mut scene = self.scene.clone();
        scene.channels = Some(specs);
        scene.validate()?;
        let tf = scene.render_transfer_function()?;
        if let (Some(state), Some(specs)) = (self.channels.as_mut(), scene.channels.as_ref()) {
            state.restyle(&scene, specs)?;
        }
        self.tf = tf;
        self.scene = scene;
        self.reclassify();
        Ok(())
    }

    /// Rebuilds the channels' tables after the step changed.
    pub(super) fn retable_channels(&mut self) {
        if let Some(state) = self.channels.as_mut() {
            state.retable(&self.scene);
        }
    }

    /// A frame of the channels, skipping empty space where the scene does.
    pub(super) fn render_channels(
        &self,
        state: &ChannelState,
        bounds: Option<&DepthBounds>,
        progress: Option<Progress>,
        cancel: Option<&AtomicBool>,
    ) -> Option<Frame> {
        let integrator = self.integrator();
        let channels = state.rays();
        match &self.skipping {
            Some((_, occupancy)) if self.scene.render.acceleration.ess => {
                let intervals = SkipIntervals {
                    occupancy,
                    margin: integrator.step,
                };
                with_channel_fields!(self, state, |fields| {
                    let tracer = ChannelTracer {
                        integrator: &integrator,
                        channels,
                        fields: &fields,
                        intervals: &intervals,
                    };
                    self.render_tiles(&tracer, bounds, progress, cancel)
                })
            }
            _ => with_channel_fields!(self, state, |fields| {
                let tracer = ChannelTracer {
                    integrator: &integrator,
                    channels,
                    fields: &fields,
                    intervals: &WholeRay,
                };
                self.render_tiles(&tracer, bounds, progress, cancel)
            }),
        }
    }
}

/// `a` with every block and sub-block visible in `b` marked too (same block grid).
fn union_of(mut a: Occupancy, b: &Occupancy) -> Occupancy {
    let [bx, by, _] = a.blocks;
    let mask = |o: &Occupancy, i: usize| {
        if o.flags[i] == 0 {
            0
        } else {
            o.mask(i % bx, (i / bx) % by, i / (bx * by))
        }
    };
    let masks: Vec<u8> = (0..a.flags.len())
        .map(|i| mask(&a, i) | mask(b, i))
        .collect();
    a.flags = masks.iter().map(|&m| (m != 0) as u8).collect();
    a.masks = masks;
    a.distances = Vec::new();
    a.cell_mask = None;
    a
}

/// Rays through the channels, one at a time.
struct ChannelTracer<'a, F, I> {
    integrator: &'a Integrator<'a>,
    channels: ChannelRays<'a>,
    fields: &'a [F],
    intervals: &'a I,
}

impl<F: Field, I: IntervalIterator> TileTracer for ChannelTracer<'_, F, I> {
    fn ray(&self, input: &RayInput, _scratch: &mut Scratch, samples: &mut u64) -> Vec4 {
        let (channels, fields) = (&self.channels, self.fields);
        self.integrator
            .composite_channels(channels, fields, self.intervals, input, samples)
    }
}
