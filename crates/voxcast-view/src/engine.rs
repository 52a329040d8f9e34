//! The renderer a session holds: the engine's CPU renderer or the GPU one, prepared once for
//! the volume and brought to each requested scene by redoing only what changed (the camera:
//! nothing per volume; the transfer function: its tables and occupancy; render settings:
//! what they select).

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::{Context, Result};
use voxcast::scene::Backend;
use voxcast::{Frame, Renderer, Scene, Volume};
use voxcast_gpu::{AdapterChoice, GpuContext, GpuOptions, GpuRenderer};

/// A prepared renderer on either backend.
pub enum Engine {
    /// The CPU ray caster.
    Cpu(Renderer),
    /// The GPU ray caster (its scene-side state is an engine [`Renderer`] too).
    Gpu(Box<GpuRenderer>),
}

/// Which backends the viewer may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendChoice {
    /// The CPU.
    Cpu,
    /// The GPU (an error without one).
    Gpu,
    /// The GPU when a hardware adapter is found, else the CPU.
    Auto,
}

impl BackendChoice {
    /// Parses `cpu`, `gpu` or `auto`.
    pub fn parse(s: &str) -> Result<BackendChoice> {
        match s {
            "cpu" => Ok(BackendChoice::Cpu),
            "gpu" => Ok(BackendChoice::Gpu),
            "auto" => Ok(BackendChoice::Auto),
            _ => anyhow::bail!("--backend {s}: expected cpu, gpu or auto"),
        }
    }
}

impl Engine {
    /// Prepares `scene` against `volume` on the chosen backend (`threads` for the CPU, 0 =
    /// one per core).
    pub fn open(
        scene: &Scene,
        volume: Arc<Volume>,
        backend: BackendChoice,
        threads: usize,
    ) -> Result<Engine> {
        let mut scene = scene.clone();
        scene.render.backend = Backend::Cpu;
        let gpu = |choice| -> Result<Engine> {
            let ctx = GpuContext::new(&GpuOptions {
                adapter: choice,
                ..Default::default()
            })?;
            Ok(Engine::Gpu(Box::new(GpuRenderer::new(
                Arc::new(ctx),
                &scene,
                volume.clone(),
            )?)))
        };
        match backend {
            BackendChoice::Cpu => Ok(Engine::Cpu(Renderer::new(&scene, volume, threads)?)),
            BackendChoice::Gpu => gpu(AdapterChoice::Any).context("--backend gpu"),
            BackendChoice::Auto => gpu(AdapterChoice::Hardware).or_else(|e| {
                eprintln!("voxcast: warning: {e:#}; rendering on the CPU");
                Ok(Engine::Cpu(Renderer::new(&scene, volume.clone(), threads)?))
            }),
        }
    }

    /// Prepares `scene` over a store's bricks (the CPU: the GPU path needs the volume in
    /// memory), sharing `cache` and its budget with every other session.
    pub fn open_bricked(
        scene: &Scene,
        cache: Arc<voxcast::brick::BrickCache>,
        threads: usize,
    ) -> Result<Engine> {
        let mut scene = scene.clone();
        scene.render.backend = Backend::Cpu;
        Ok(Engine::Cpu(Renderer::new_bricked(&scene, cache, threads)?))
    }

    /// The engine renderer holding the scene-side state.
    pub fn renderer(&self) -> &Renderer {
        match self {
            Engine::Cpu(r) => r,
            Engine::Gpu(r) => r.cpu(),
        }
    }

    /// "cpu" or "gpu:<adapter>".
    pub fn describe(&self) -> String {
        match self {
            Engine::Cpu(_) => "cpu".into(),
            Engine::Gpu(r) => format!("gpu:{}", r.context().adapter_name()),
        }
    }

    /// Brings the renderer to `scene` (same volume), redoing only what differs from its
    /// current scene. On the GPU, changed render settings rebuild the renderer.
    pub fn apply(&mut self, scene: &Scene) -> Result<()> {
        let current = self.renderer().scene().clone();
        let mut scene = scene.clone();
        scene.render.backend = Backend::Cpu;
        if scene.render != current.render {
            match self {
                Engine::Cpu(r) => r.set_render(scene.render.clone())?,
                Engine::Gpu(r) => {
                    let ctx = r.context().clone();
                    let volume = r.cpu().volume().clone();
                    **r = GpuRenderer::new(ctx, &scene, volume)?;
                    return Ok(());
                }
            }
        }
        if scene.transfer_function != current.transfer_function {
            match self {
                Engine::Cpu(r) => r.set_transfer_function(scene.transfer_function.clone())?,
                Engine::Gpu(r) => r.set_transfer_function(scene.transfer_function.clone())?,
            }
        }
        if scene.labels != current.labels {
            if let Some(spec) = scene.labels.clone() {
                match self {
                    Engine::Cpu(r) => r.set_labels(spec)?,
                    Engine::Gpu(r) => r.set_labels(spec)?,
                }
            }
        }
        if scene.channels != current.channels {
            if let Some(specs) = scene.channels.clone() {
                match self {
                    Engine::Cpu(r) => r.set_channels(specs)?,
                    Engine::Gpu(r) => r.set_channels(specs)?,
                }
            }
        }
        let size = |s: &Scene| (s.image.width, s.image.height);
        if scene.camera != current.camera || size(&scene) != size(&current) {
            let (w, h) = (scene.image.width, scene.image.height);
            match self {
                // Background and compositing are read when the frame is encoded, from the
                // requested scene; the renderer needs only the size.
                Engine::Cpu(r) => r.set_view(scene.camera.clone(), w, h)?,
                Engine::Gpu(r) => r.set_view(scene.camera.clone(), w, h)?,
            }
        }
        Ok(())
    }

    /// Renders the current scene; `None` when `cancel` was set before the frame was done
    /// (the GPU path looks at it only before it starts). From bricks, a coarse pass (`full`
    /// false) is a progressive frame: bricks not resident are drawn from coarser resident
    /// levels, and only the coarsest level's missing bricks are read.
    pub fn render(&mut self, cancel: &AtomicBool, full: bool) -> Result<Option<Frame>> {
        match self {
            // From bricks: a frame whose bricks exceed the budget, or a corrupt chunk, is
            // the page's error rather than a blank frame.
            Engine::Cpu(r) if r.brick_cache().is_some() => Ok(if full {
                r.render_bricked(None, Some(cancel))?
            } else {
                r.render_progressive(Some(cancel))?
            }),
            Engine::Cpu(r) => Ok(r.render_cancellable(None, cancel)),
            Engine::Gpu(r) => {
                if cancel.load(std::sync::atomic::Ordering::Relaxed) {
                    return Ok(None);
                }
                Ok(Some(r.render()?))
            }
        }
    }

    /// Bytes the renderer holds beyond the volume (host structures, and device memory on
    /// the GPU).
    pub fn memory_bytes(&self) -> usize {
        let host = self.renderer().extra_bytes();
        match self {
            Engine::Cpu(_) => host,
            Engine::Gpu(r) => host + r.device_bytes(),
        }
    }
}
