//! voxcast's GPU path: the engine's scenes ray cast by one WGSL compute shader through wgpu,
//! headless, image for image with the CPU renderer.
//!
//! The scene-side work (transfer-function tables, pre-integration, prefiltered coefficients,
//! macrocell occupancy, the camera) is the engine's own [`voxcast::Renderer`]; this crate only
//! uploads it and integrates on the device. Volumes beyond the adapter's 3D texture limit are
//! split into bricks rendered in visibility order, compositing through per-pixel state.

mod backend;
mod bricks;
mod channels;
mod clip;
mod context;
mod error;
mod labels;
mod params;
mod pipeline;
mod renderer;
mod shader;
mod two_d;

pub use backend::AnyRenderer;
pub use bricks::{plan_bricks, BrickPlan};
pub use context::{AdapterChoice, GpuContext, GpuOptions};
pub use error::{GpuError, Result};
pub use renderer::GpuRenderer;
