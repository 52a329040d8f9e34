//! Imported presets on the page: the entries of `--preset-file` files (3D Slicer volume
//! presets, ParaView colour maps) join the page's lists as explicit points, so the page
//! never sends a path back (the protocol refuses file keys from the client).

use anyhow::{Context, Result};
use serde_json::{json, Value};
use voxcast::scene::TransferFunctionSpec;
use voxcast::transfer::import::{PresetFile, PresetKind};
use voxcast::Scene;

/// Replaces a starting scene's file-based transfer function (`preset_file`, `colormap`) by
/// its points, which the page edits.
pub(crate) fn explicit_transfer_function(scene: &mut Scene) -> Result<()> {
    let spec = &scene.transfer_function;
    if spec.preset_file.is_none() && spec.colormap.is_none() {
        return Ok(());
    }
    let tf = scene
        .resolve_transfer_function()
        .context("the scene's transfer function")?;
    scene.transfer_function = TransferFunctionSpec {
        space: Some(tf.space),
        opacity: Some(tf.opacity),
        color: Some(tf.color),
        unit_distance: Some(tf.unit_distance),
        gradient_opacity: tf.gradient_opacity,
        ..Default::default()
    };
    Ok(())
}

/// Appends each file's usable entries to the hello message's `presets` (Slicer presets,
/// with their shading and interpolation) and `colormaps` (ParaView maps over [0, 1]); a
/// name already listed keeps its first meaning.
pub(crate) fn add_to_hello(hello: &mut Value, files: &[PresetFile]) {
    let mut presets = hello["presets"].as_array().cloned().unwrap_or_default();
    let mut colormaps = Vec::new();
    let taken = |list: &[Value], name: &str| list.iter().any(|p| p["name"] == name);
    for file in files {
        let source = file
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        for e in &file.entries {
            match &e.kind {
                PresetKind::Volume(v) if !taken(&presets, &e.name) => presets.push(json!({
                    "name": e.name,
                    "description": format!("3D Slicer preset ({source})"),
                    "tf": v.tf,
                    "shading": v.shading,
                    "interpolation": v.interpolation,
                    "source": source,
                })),
                PresetKind::Colormap(c) if !taken(&colormaps, &e.name) => colormaps.push(json!({
                    "name": e.name,
                    "points": c.points,
                    "source": source,
                })),
                _ => {}
            }
        }
    }
    hello["presets"] = Value::Array(presets);
    hello["colormaps"] = Value::Array(colormaps);
}
