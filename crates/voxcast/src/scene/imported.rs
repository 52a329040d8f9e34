//! Scene keys for the presets people already have: `transfer_function.preset_file` (3D
//! Slicer's `presets.xml`, with `preset` naming an entry) and `transfer_function.colormap` (a
//! ParaView colour map as the colour points). Files are read when the transfer function is
//! resolved, relative to the scene file.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{Scene, TransferFunctionSpec};
use crate::error::{Error, Result};
use crate::transfer::import::{PresetFile, PresetKind, VolumePreset};
use crate::transfer::TransferFunction;

/// The scene's `transfer_function.colormap`: a ParaView colour map from a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColormapSpec {
    /// A ParaView colour-map JSON file (relative to the scene file).
    pub file: String,
    /// The map's `Name` in that file (`Viridis (matplotlib)`).
    pub name: String,
    /// Where the map's ends go, in the transfer function's space (default: its first and
    /// last opacity points).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<[f64; 2]>,
}

/// A file key's path: absolute as given, else relative to the scene file's directory.
fn resolve_path(base_dir: Option<&Path>, file: &str) -> PathBuf {
    let p = PathBuf::from(file);
    match base_dir {
        Some(dir) if p.is_relative() => dir.join(p),
        _ => p,
    }
}

fn read(base_dir: Option<&Path>, file: &str, key: &str) -> Result<PresetFile> {
    PresetFile::read(&resolve_path(base_dir, file)).map_err(|e| Error::invalid(key, e.to_string()))
}

impl TransferFunctionSpec {
    /// The Slicer preset `preset` of `preset_file`, when both are given.
    pub fn imported_preset(&self, base_dir: Option<&Path>) -> Result<Option<VolumePreset>> {
        let Some(file) = &self.preset_file else {
            return Ok(None);
        };
        let key = "transfer_function.preset_file";
        let Some(name) = &self.preset else {
            return Err(Error::invalid(
                key,
                "names a file but transfer_function.preset does not name one of its entries",
            ));
        };
        let presets = read(base_dir, file, key)?;
        Ok(Some(
            presets.volume(name, "transfer_function.preset")?.clone(),
        ))
    }

    /// The colour points of `colormap` spread over its range (default: `tf`'s opacity points).
    pub(super) fn colormap_points(
        &self,
        spec: &ColormapSpec,
        tf: &TransferFunction,
        base_dir: Option<&Path>,
    ) -> Result<Vec<(f64, [f64; 3])>> {
        if self.color.is_some() {
            return Err(Error::invalid(
                "transfer_function.colormap",
                "replaces transfer_function.color: give one of them",
            ));
        }
        let file = read(base_dir, &spec.file, "transfer_function.colormap.file")?;
        let map = file.colormap(&spec.name, "transfer_function.colormap.name")?;
        let [lo, hi] = match spec.range {
            Some(r) => r,
            None => match (tf.opacity.first(), tf.opacity.last()) {
                (Some(a), Some(b)) => [a.0, b.0],
                _ => [0.0, 1.0],
            },
        };
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(Error::invalid(
                "transfer_function.colormap.range",
                format!("needs finite lower < upper, got [{lo}, {hi}]"),
            ));
        }
        Ok(map.spread(lo, hi))
    }
}

impl Scene {
    /// The scene's transfer function, validated, with files resolved against the scene's
    /// directory.
    pub fn resolve_transfer_function(&self) -> Result<TransferFunction> {
        self.transfer_function.resolve_in(self.base_dir.as_deref())
    }

    /// Uses entry `name` of the preset file at `path`: a Slicer preset replaces the transfer
    /// function and sets shading and interpolation as the preset has them; a ParaView colour
    /// map replaces the transfer function's colours.
    pub fn use_preset_file(&mut self, path: &Path, name: &str) -> Result<()> {
        let file = PresetFile::read(path)?;
        let key = "--preset";
        let entry = file.entry(name, key)?;
        let shown = path.to_string_lossy().into_owned();
        match &entry.kind {
            PresetKind::Volume(v) => {
                self.transfer_function = TransferFunctionSpec {
                    preset: Some(name.to_string()),
                    preset_file: Some(shown),
                    ..Default::default()
                };
                self.apply_preset_lighting(v, true, true);
            }
            PresetKind::Colormap(_) => {
                self.transfer_function.color = None;
                self.transfer_function.colormap = Some(ColormapSpec {
                    file: shown,
                    name: name.to_string(),
                    range: None,
                });
            }
            PresetKind::Unusable { reason } => {
                return Err(Error::invalid(
                    key,
                    format!("'{name}' in {} cannot be used: {reason}", path.display()),
                ))
            }
        }
        Ok(())
    }

    /// A scene file's Slicer preset sets the shading and interpolation the file leaves out
    /// (`render.shading`, `render.interpolation`), as choosing it in Slicer does.
    pub(super) fn apply_file_preset_lighting(&mut self, text: &str) -> Result<()> {
        let Some(preset) = self
            .transfer_function
            .imported_preset(self.base_dir.as_deref())?
        else {
            return Ok(());
        };
        let json: serde_json::Value = serde_json::from_str(text).unwrap_or_default();
        let absent = |p: &str| json.pointer(p).is_none();
        let (shading, interpolation) = (absent("/render/shading"), absent("/render/interpolation"));
        self.apply_preset_lighting(&preset, shading, interpolation);
        Ok(())
    }

    fn apply_preset_lighting(&mut self, p: &VolumePreset, shading: bool, interpolation: bool) {
        if shading {
            let s = &mut self.render.shading;
            s.enabled = p.shading.enabled;
            s.ambient = p.shading.ambient;
            s.diffuse = p.shading.diffuse;
            s.specular = p.shading.specular;
            s.shininess = p.shading.shininess;
        }
        if interpolation {
            self.render.interpolation = p.interpolation;
        }
    }
}

#[cfg(test)]
#[path = "imported_tests.rs"]
mod tests;
