//! The backend a scene renders on (`render.backend`): the CPU ray caster or the GPU one behind
//! one small interface, shared by the command line and the Python package.

use std::sync::Arc;

use voxcast::render::Progress;
use voxcast::scene::Backend;
use voxcast::{Frame, Renderer, Scene, Volume};

use crate::{AdapterChoice, GpuContext, GpuError, GpuOptions, GpuRenderer, Result};

/// A renderer on either backend.
pub enum AnyRenderer {
    /// The CPU ray caster.
    Cpu(Renderer),
    /// The GPU ray caster.
    Gpu(Box<GpuRenderer>),
}

impl AnyRenderer {
    /// Opens the scene's backend; `auto` falls back to the CPU. What a user should know about
    /// the choice (the adapter, techniques the GPU path lacks, a fallback and why) goes to
    /// `note`: the command line prints it, Python turns it into a warning.
    pub fn open(
        scene: &Scene,
        volume: Arc<Volume>,
        threads: usize,
        note: &mut dyn FnMut(String),
    ) -> Result<AnyRenderer> {
        let mut gpu = |choice| -> Result<AnyRenderer> {
            let ctx = GpuContext::new(&GpuOptions {
                adapter: choice,
                ..Default::default()
            })?;
            let name = ctx.adapter_name();
            let r =
                GpuRenderer::new(Arc::new(ctx), scene, volume.clone()).map_err(|e| match e {
                    GpuError::Limit(m) => GpuError::Limit(format!("on the GPU {name}: {m}")),
                    other => other,
                })?;
            note(format!("rendering on the GPU: {name}"));
            let skipped = r.unsupported_techniques();
            if !skipped.is_empty() {
                note(format!(
                    "note: the GPU path has no {}; it renders without (parc is lossless, the others then give the exact image)",
                    skipped.join(", ")
                ));
            }
            Ok(AnyRenderer::Gpu(Box::new(r)))
        };
        match scene.render.backend {
            Backend::Cpu => Ok(AnyRenderer::Cpu(Renderer::new(scene, volume, threads)?)),
            Backend::Gpu => gpu(AdapterChoice::Any),
            Backend::Auto => match gpu(AdapterChoice::Hardware) {
                Ok(r) => Ok(r),
                Err(e) => {
                    note(format!("warning: {e}; rendering on the CPU"));
                    Ok(AnyRenderer::Cpu(Renderer::new(scene, volume, threads)?))
                }
            },
        }
    }

    /// Renders one frame (`progress` is called on the CPU path only).
    pub fn render(&mut self, progress: Option<Progress>) -> Result<Frame> {
        match self {
            AnyRenderer::Cpu(r) => {
                let frame = r.render(progress);
                // A bricked renderer returns a blank frame and says why here.
                match r.brick_failure() {
                    Some(e) => Err(GpuError::Frame(e)),
                    None => Ok(frame),
                }
            }
            AnyRenderer::Gpu(r) => r.render(),
        }
    }

    /// The engine renderer (scene-side state; on the GPU path, the one it was resolved by).
    pub fn engine(&self) -> &Renderer {
        match self {
            AnyRenderer::Cpu(r) => r,
            AnyRenderer::Gpu(r) => r.cpu(),
        }
    }

    /// The CPU renderer, on the CPU path only.
    pub fn cpu(&self) -> Option<&Renderer> {
        match self {
            AnyRenderer::Cpu(r) => Some(r),
            AnyRenderer::Gpu(_) => None,
        }
    }

    /// Bytes held beyond the volume in host memory (the engine's structures).
    pub fn extra_bytes(&self) -> usize {
        self.engine().extra_bytes()
    }

    /// Named byte counts beyond the volume: the engine's structures, and on the GPU path
    /// `gpu_device` (volume textures and tables on the device).
    pub fn memory(&self) -> Vec<(&'static str, usize)> {
        let mut m = self.engine().memory();
        if let AnyRenderer::Gpu(r) = self {
            m.push(("gpu_device", r.device_bytes()));
        }
        m
    }

    /// "cpu" or "gpu:" and the adapter's name.
    pub fn describe(&self) -> String {
        match self {
            AnyRenderer::Cpu(_) => "cpu".into(),
            AnyRenderer::Gpu(r) => format!("gpu:{}", r.context().adapter_name()),
        }
    }
}
