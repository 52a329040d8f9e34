//! The label-map flags (`--labels`, `--label-mode`, `--label-interpolation`): they fill the
//! scene's `labels`, which validates them; a label file named here is read after the scene's
//! volume (see [`crate::input::open`]).

use anyhow::{Context, Result};
use clap::Args;
use voxcast::label::LabelsSpec;
use voxcast::Scene;

/// Label-map overrides shared by every command that renders.
#[derive(Args, Debug, Default, Clone)]
pub struct LabelFlags {
    /// A label map (uint8/uint16 ids on the volume's grid) drawn over or instead of the volume.
    #[arg(long, value_name = "FILE")]
    pub labels: Option<std::path::PathBuf>,
    /// labels | colorize | outline (with --labels, or a scene's labels; alone: the volume is
    /// the label map).
    #[arg(long, value_name = "MODE")]
    pub label_mode: Option<String>,
    /// smooth | nearest: how the label between grid points is found.
    #[arg(long, value_name = "HOW")]
    pub label_interpolation: Option<String>,
}

impl LabelFlags {
    /// Applies the flags to `scene`.
    pub fn apply(&self, scene: &mut Scene) -> Result<()> {
        if self.labels.is_none() && self.label_mode.is_none() && self.label_interpolation.is_none()
        {
            return Ok(());
        }
        let spec = scene
            .labels
            .get_or_insert_with(|| LabelsSpec::new(None, Default::default()));
        if let Some(path) = &self.labels {
            // Absolute, so the scene (and a saved copy) finds it from anywhere.
            let path = std::fs::canonicalize(path).unwrap_or_else(|_| path.clone());
            spec.source = Some(path.to_string_lossy().into_owned());
            spec.fetch = None;
        }
        if let Some(m) = &self.label_mode {
            spec.mode = serde_json::from_value(serde_json::Value::String(m.clone())).with_context(
                || format!("--label-mode {m}: expected labels, colorize or outline"),
            )?;
        }
        if let Some(i) = &self.label_interpolation {
            spec.interpolation = serde_json::from_value(serde_json::Value::String(i.clone()))
                .with_context(|| {
                    format!("--label-interpolation {i}: expected smooth or nearest")
                })?;
        }
        Ok(())
    }

    /// Does a label file given here still need reading?
    pub fn reads_file(&self) -> bool {
        self.labels.is_some()
    }
}
