//! Presets people already have: 3D Slicer's volume-rendering `presets.xml` and ParaView's
//! colour-map JSON, read into voxcast's transfer functions and colour ramps.
//!
//! A file is read whole (up to [`MAX_FILE_BYTES`]) and every entry parsed on its own: an
//! entry that cannot be used is kept with the reason, so one broken entry does not hide the
//! others, and naming it gives that reason as the error. How each field maps, and what is
//! approximated, is in `docs/transfer.md`.

mod colorspace;
mod paraview;
mod slicer;

#[cfg(test)]
mod tests;

use std::io::Read;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::TransferFunction;
use crate::error::{Error, Result};
use crate::sample::Interpolation;

pub use colorspace::ColorSpace;

/// The largest preset file read (ParaView's full colour-map file is ~0.3 MB, Slicer's ~16 kB).
pub const MAX_FILE_BYTES: u64 = 16 << 20;
/// The most points one function (opacity, colour, gradient opacity) of a file may hold.
pub const MAX_POINTS: usize = 4096;
/// The most points an imported colour ramp gets after resampling its colour space (the
/// viewer takes 256 points per function).
pub const MAX_RAMP_POINTS: usize = 256;

/// Which program's format a preset file is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PresetFormat {
    /// 3D Slicer's `presets.xml` (MRML `VolumeProperty` nodes).
    Slicer,
    /// ParaView's colour-map JSON (an array of maps with `RGBPoints`).
    Paraview,
}

/// The lighting a Slicer preset asks for (VTK's `vtkVolumeProperty` names in brackets).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PresetShading {
    /// Shade the volume (`shade`).
    pub enabled: bool,
    /// Ambient coefficient (`ambient`).
    pub ambient: f64,
    /// Diffuse coefficient (`diffuse`).
    pub diffuse: f64,
    /// Specular coefficient (`specular`).
    pub specular: f64,
    /// Specular exponent (`specularPower`).
    pub shininess: f64,
}

/// A Slicer volume-rendering preset: a transfer function in data units plus its lighting.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VolumePreset {
    /// Opacity, colour and gradient opacity, in data space.
    pub tf: TransferFunction,
    /// The preset's lighting.
    pub shading: PresetShading,
    /// Nearest or trilinear (`interpolation` 0 or 1).
    pub interpolation: Interpolation,
    /// What the import approximated for this entry (empty when nothing was).
    pub notes: Vec<String>,
}

/// A ParaView colour map as a ramp over normalized positions [0, 1].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Colormap {
    /// (position in [0, 1], RGB in [0, 1]) points, piecewise linear in RGB.
    pub points: Vec<(f64, [f64; 3])>,
    /// The colour space the file interpolates in (the ramp is resampled from it).
    pub color_space: ColorSpace,
    /// The file's `RGBPoints` positions, first and last (the map's own value range).
    pub source_range: [f64; 2],
    /// The colour for NaN values (`NanColor`), when given.
    pub nan_color: Option<[f64; 3]>,
}

/// What one entry of a preset file turned into.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum PresetKind {
    /// A Slicer volume-rendering preset.
    Volume(VolumePreset),
    /// A ParaView colour ramp.
    Colormap(Colormap),
    /// An entry voxcast cannot use, with the reason (a categorical ParaView map, a malformed
    /// Slicer node).
    Unusable {
        /// Why it cannot be used.
        reason: String,
    },
}

/// One named entry of a preset file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PresetEntry {
    /// The entry's name as the file spells it (`CT-Bone`, `Viridis (matplotlib)`).
    pub name: String,
    /// What it is.
    #[serde(flatten)]
    pub kind: PresetKind,
}

/// A preset file, read and parsed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PresetFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// Slicer or ParaView.
    pub format: PresetFormat,
    /// Its entries, in file order.
    pub entries: Vec<PresetEntry>,
}

impl PresetFile {
    /// Reads and parses `path` (the format is told from its first character: `<` for
    /// Slicer's XML, `[` or `{` for ParaView's JSON).
    pub fn read(path: &Path) -> Result<PresetFile> {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let mut bytes = Vec::new();
        file.take(MAX_FILE_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| Error::io(path, e))?;
        if bytes.len() as u64 > MAX_FILE_BYTES {
            return Err(Error::file(
                path,
                format!(
                    "preset file is over {} MiB: not a preset file?",
                    MAX_FILE_BYTES >> 20
                ),
            ));
        }
        let text = String::from_utf8(bytes)
            .map_err(|e| Error::file(path, format!("preset file is not UTF-8 text: {e}")))?;
        PresetFile::parse(&text, path)
    }

    /// Parses a preset file's text; `path` only names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<PresetFile> {
        let body = text.trim_start_matches('\u{feff}').trim_start();
        let (format, parsed) = match body.chars().next() {
            Some('<') => (PresetFormat::Slicer, slicer::parse(body)),
            Some('[' | '{') => (PresetFormat::Paraview, paraview::parse(body)),
            _ => {
                return Err(Error::file(
                    path,
                    "neither XML (3D Slicer's presets.xml) nor JSON (ParaView colour maps)",
                ))
            }
        };
        let entries = parsed.map_err(|m| Error::file(path, m))?;
        Ok(PresetFile {
            path: path.to_path_buf(),
            format,
            entries,
        })
    }

    /// The entry called `name`, or an error listing the usable names.
    pub fn entry(&self, name: &str, key: &str) -> Result<&PresetEntry> {
        self.entries.iter().find(|e| e.name == name).ok_or_else(|| {
            let mut names: Vec<&str> = self
                .entries
                .iter()
                .filter(|e| !matches!(e.kind, PresetKind::Unusable { .. }))
                .map(|e| e.name.as_str())
                .collect();
            let more = names.len().saturating_sub(40);
            names.truncate(40);
            let tail = if more > 0 {
                format!(", … {more} more")
            } else {
                String::new()
            };
            Error::invalid(
                key,
                format!(
                    "no entry '{name}' in {} (entries: {}{tail})",
                    self.path.display(),
                    names.join(", ")
                ),
            )
        })
    }

    /// The Slicer volume preset called `name` (`key` names the scene key in errors).
    pub fn volume(&self, name: &str, key: &str) -> Result<&VolumePreset> {
        match &self.entry(name, key)?.kind {
            PresetKind::Volume(v) => Ok(v),
            PresetKind::Colormap(_) => Err(Error::invalid(
                key,
                format!("'{name}' is a ParaView colour map, not a volume preset: use it as transfer_function.colormap"),
            )),
            PresetKind::Unusable { reason } => Err(Error::invalid(
                key,
                format!("'{name}' in {} cannot be used: {reason}", self.path.display()),
            )),
        }
    }

    /// The colour map called `name` (`key` names the scene key in errors).
    pub fn colormap(&self, name: &str, key: &str) -> Result<&Colormap> {
        match &self.entry(name, key)?.kind {
            PresetKind::Colormap(c) => Ok(c),
            PresetKind::Volume(_) => Err(Error::invalid(
                key,
                format!("'{name}' is a volume preset, not a colour map: use it as transfer_function.preset"),
            )),
            PresetKind::Unusable { reason } => Err(Error::invalid(
                key,
                format!("'{name}' in {} cannot be used: {reason}", self.path.display()),
            )),
        }
    }
}

impl Colormap {
    /// The ramp's points spread over `[lo, hi]` (positions of a transfer function's space).
    pub fn spread(&self, lo: f64, hi: f64) -> Vec<(f64, [f64; 3])> {
        self.points
            .iter()
            .map(|&(t, c)| (lo + t * (hi - lo), c))
            .collect()
    }
}
