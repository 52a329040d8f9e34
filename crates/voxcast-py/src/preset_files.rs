//! Preset files from Python (`TransferFunction.from_preset_file`): the entries of a 3D Slicer
//! `presets.xml` or a ParaView colour-map JSON, as `voxcast presets list FILE` shows them.

use std::path::PathBuf;

use pyo3::prelude::*;
use voxcast::transfer::import::{PresetFile, PresetKind};

use crate::to_py;

/// The file's entries: `{"name", "kind"}` with kind `volume`, `colormap` or `unusable`
/// (then `reason` too).
#[pyfunction]
pub(crate) fn preset_file_entries(
    py: Python<'_>,
    path: PathBuf,
) -> PyResult<Vec<std::collections::BTreeMap<&'static str, String>>> {
    let file = py.detach(|| PresetFile::read(&path)).map_err(to_py)?;
    Ok(file
        .entries
        .iter()
        .map(|e| {
            let mut m = std::collections::BTreeMap::new();
            m.insert("name", e.name.clone());
            let kind = match &e.kind {
                PresetKind::Volume(_) => "volume",
                PresetKind::Colormap(_) => "colormap",
                PresetKind::Unusable { reason } => {
                    m.insert("reason", reason.clone());
                    "unusable"
                }
            };
            m.insert("kind", kind.to_string());
            m
        })
        .collect())
}
