//! The backend a command renders on (`render.backend`, `--backend`): the engine's
//! [`AnyRenderer`], with its notes printed.

use std::sync::Arc;

use anyhow::{Context, Result};
use voxcast::scene::Backend;
use voxcast::{Scene, Volume};
pub use voxcast_gpu::AnyRenderer;

/// Opens the scene's backend, printing what the choice has to say (adapter, fallback).
pub fn open(scene: &Scene, volume: Arc<Volume>, threads: usize) -> Result<AnyRenderer> {
    let opened = AnyRenderer::open(scene, volume, threads, &mut |note| {
        eprintln!("voxcast: {note}")
    });
    if scene.render.backend == Backend::Gpu {
        opened.context("render.backend gpu")
    } else {
        Ok(opened?)
    }
}
