//! The scene's `channels` key: per channel, where its voxels are and how it is classified.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::scene::TransferFunctionSpec;

/// One channel of a multi-channel scene (a stain of a fluorescence stack, say).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelSpec {
    /// A name for legends and the viewer (the stain: `DAPI`, `GFP`, …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// A file holding this channel on the volume's grid (relative to the scene file), or a
    /// generator name (as `volume.source`); absent, the channel is one of `volume.source`'s
    /// own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Which channel of its file, from 0. Default: this entry's position in `channels` when
    /// `source` is absent (the file's channels in order), else 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channel: Option<usize>,
    /// Whether the channel is drawn: a hidden channel is neither sampled nor looked at by
    /// empty-space skipping, so hiding it costs nothing and changes no other channel.
    #[serde(default = "shown", skip_serializing_if = "is_shown")]
    pub visible: bool,
    /// This channel's classification, over this channel's own value range.
    #[serde(default)]
    pub transfer_function: TransferFunctionSpec,
}

fn shown() -> bool {
    true
}

fn is_shown(v: &bool) -> bool {
    *v
}

impl ChannelSpec {
    /// A visible channel of `volume.source` classified by `transfer_function`.
    pub fn new(transfer_function: TransferFunctionSpec) -> ChannelSpec {
        ChannelSpec {
            name: None,
            source: None,
            channel: None,
            visible: true,
            transfer_function,
        }
    }

    /// Which channel of its file this one is, when it is entry `index` of `channels`.
    pub fn file_channel(&self, index: usize) -> usize {
        match (&self.source, self.channel) {
            (_, Some(c)) => c,
            (None, None) => index,
            (Some(_), None) => 0,
        }
    }

    /// Checks what the types cannot say; `key` is this entry's (`channels[i]`).
    pub fn validate(&self, key: &str) -> Result<()> {
        let tf = &self.transfer_function;
        if tf == &TransferFunctionSpec::default() {
            return Err(Error::invalid(
                format!("{key}.transfer_function"),
                "missing: give each channel a preset, or opacity and color points",
            ));
        }
        if tf.two_d.is_some() {
            return Err(Error::invalid(
                format!("{key}.transfer_function.two_d"),
                "2D transfer functions classify single-channel scenes only",
            ));
        }
        if tf.materials.is_some() {
            return Err(Error::invalid(
                format!("{key}.transfer_function.materials"),
                "material classification applies to single-channel scenes only",
            ));
        }
        if let Some(source) = &self.source {
            if source.trim().is_empty() {
                return Err(Error::invalid(format!("{key}.source"), "is empty"));
            }
        }
        Ok(())
    }
}
