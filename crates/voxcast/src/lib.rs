//! voxcast: direct volume rendering by ray casting under the emission–absorption model.
//!
//! The pipeline reads like the rendering integral: [`volume`] (data) → [`sample`]
//! (reconstruction) → [`transfer`] (classification) → [`shade`] → [`integrate`] (compositing),
//! driven per pixel by [`render`] with rays from [`camera`] over the stretches that
//! [`interval`] hands out. [`scene`] is the one serializable value that describes a rendering.

pub mod accel;
pub mod brick;
pub mod camera;
pub mod channel;
pub mod clip;
pub mod error;
pub mod histogram;
pub mod histogram2d;
pub mod huge_pages;
pub mod image;
pub mod integrate;
pub mod interval;
pub mod label;
pub mod material;
pub mod portion;
pub mod render;
pub mod sample;
pub mod scene;
pub mod shade;
pub mod synthetic;
pub mod transfer;
pub mod volume;

pub use error::{Error, Result};
pub use image::Image;
pub use render::{Frame, Renderer};
pub use scene::Scene;
pub use volume::{Grid, ValueRange, Volume, VoxelData, VoxelType, Voxels};
