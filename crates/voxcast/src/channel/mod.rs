//! Multi-channel volumes (fluorescence microscopy: one stack per stain): up to four scalar
//! channels on one grid, each classified by its own transfer function, integrated together.
//!
//! **The model.** Each channel is a species of emitting, absorbing particles: at a sample,
//! channel c's transfer function gives its opacity α_c over one step (so its extinction
//! τ_c = −ln(1 − α_c)) and its colour k_c (shaded with the channel's own gradient). The
//! species share the step, so extinctions add and emission mixes in proportion to them:
//!
//! τ = Σ τ_c,   α = 1 − e^(−τ) = 1 − Π (1 − α_c),   colour = Σ (τ_c / τ) k_c,
//!
//! which is the emission–absorption integral over the step for constant coefficients.
//! With one channel visible at a sample it is exactly that channel's classification (a
//! one-channel scene renders bit for bit as the scene without `channels`); a channel
//! hidden or transparent there changes nothing. The steps then composite front to back as
//! any other (eq. 4). Empty-space skipping marks a block when any visible channel is
//! visible in it (the union of the channels' occupancies), so it stays lossless.
//!
//! [`spec`] is the scene key; the renderer resolves it in `render/channels.rs` and
//! [`crate::integrate`] mixes the samples; `load` attaches the channel files.

pub mod load;
pub mod spec;

use std::sync::Arc;

pub use spec::ChannelSpec;

use crate::accel::Macrocells;
use crate::error::{Error, Result};
use crate::integrate::GradientOpacity;
use crate::sample::Interpolation;
use crate::scene::{Compositing, Mode, Scene, TransferFunctionSpec};
use crate::transfer::{Classification, Lut, TransferFunction};
use crate::volume::Volume;

/// The most channels a scene may have (the GPU path packs them into one RGBA texel).
pub const MAX_CHANNELS: usize = 4;

/// One channel's classification, resolved for the renderer's step.
#[derive(Clone, Debug)]
pub struct ChannelClass {
    /// The transfer function for one step (opacity corrected), over this channel's range.
    pub lut: Lut,
    /// The transfer function uncorrected (what the skipping structures read).
    pub display_lut: Lut,
    /// Gradient-magnitude opacity, when this channel's transfer function has it.
    pub gradient_opacity: Option<GradientOpacity>,
    /// Gradients below this length count as vanishing (scaled to this channel's values).
    pub min_gradient: f32,
}

/// A renderer's channels, resolved: their voxels, transfer functions and tables.
#[derive(Clone, Debug)]
pub struct ChannelState {
    /// Every channel's volume, in the scene's order (channel 0 is the renderer's volume).
    pub volumes: Vec<Arc<Volume>>,
    /// Every channel's transfer function.
    pub transfer_functions: Vec<TransferFunction>,
    /// Every channel's tables.
    pub classes: Vec<ChannelClass>,
    /// The visible channels' indices.
    pub shown: Vec<usize>,
    /// Every channel's block bounds, when the scene skips empty space.
    pub cells: Vec<Macrocells>,
}

impl ChannelState {
    /// The per-frame view the integrator reads.
    pub fn rays(&self) -> ChannelRays<'_> {
        ChannelRays {
            classes: &self.classes,
            shown: &self.shown,
        }
    }

    /// Bytes of channels 1..'s voxels (channel 0's are the renderer's volume).
    pub fn voxel_bytes(&self) -> usize {
        self.volumes.iter().skip(1).map(|v| v.bytes()).sum()
    }

    /// Bytes of the channels' tables (LUTs, gradient opacity).
    pub fn table_bytes(&self) -> usize {
        self.classes
            .iter()
            .map(|c| {
                (c.lut.len() + c.display_lut.len()) * 16
                    + c.gradient_opacity.as_ref().map_or(0, |_| 1024 * 4)
            })
            .sum()
    }

    /// Bytes of the channels' block bounds.
    pub fn cell_bytes(&self) -> usize {
        self.cells.iter().map(Macrocells::bytes).sum()
    }
}

/// What an integrator needs of the channels for one frame.
#[derive(Clone, Copy, Debug)]
pub struct ChannelRays<'a> {
    /// Every channel's tables (indexed like the fields handed to the integrator).
    pub classes: &'a [ChannelClass],
    /// The channels to sample.
    pub shown: &'a [usize],
}

/// Checks the scene's `channels` and the settings they need.
pub(crate) fn validate_scene(scene: &Scene) -> Result<()> {
    let Some(channels) = &scene.channels else {
        return Ok(());
    };
    if channels.is_empty() || channels.len() > MAX_CHANNELS {
        return Err(Error::invalid(
            "channels",
            format!(
                "{} entries: give 1 to {MAX_CHANNELS} channels, or leave the key out",
                channels.len()
            ),
        ));
    }
    for (i, c) in channels.iter().enumerate() {
        c.validate(&format!("channels[{i}]"))?;
    }
    if scene.transfer_function != TransferFunctionSpec::default() {
        return Err(Error::invalid(
            "transfer_function",
            "a multi-channel scene classifies each channel by its channels[i].transfer_function: leave the scene's out",
        ));
    }
    if scene.labels.is_some() {
        return Err(Error::invalid(
            "labels",
            "label maps and channels cannot be combined in one scene",
        ));
    }
    let r = &scene.render;
    let refuse = |key: &str, what: String| Err(Error::invalid(key, what));
    if r.mode != Mode::Composite {
        return refuse(
            "render.mode",
            format!("channels render in composite mode, not {:?}", r.mode),
        );
    }
    if r.compositing != Compositing::FrontToBack {
        return refuse(
            "render.compositing",
            "channels composite front to back".into(),
        );
    }
    if r.classification != Classification::Post {
        return refuse(
            "render.classification",
            "channels classify each sample (post)".into(),
        );
    }
    if r.interpolation == Interpolation::Tricubic {
        return refuse(
            "render.interpolation",
            "tricubic (prefiltered) reconstruction is for single-channel scenes; use bspline or catmull-rom".into(),
        );
    }
    if r.acceleration.lossy() {
        return refuse(
            "render.acceleration",
            "the lossy pyramid techniques (presence, homogeneity, beta) are for single-channel scenes".into(),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests;
