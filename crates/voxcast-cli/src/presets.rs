//! `voxcast presets list FILE`: the entries of a 3D Slicer `presets.xml` or a ParaView
//! colour-map JSON, with what each would give (`--preset-file FILE --preset NAME` uses one).

use std::path::PathBuf;

use anyhow::Result;
use serde_json::json;
use voxcast::transfer::import::{PresetFile, PresetFormat, PresetKind};

/// Arguments of `voxcast presets`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    action: Action,
}

#[derive(clap::Subcommand)]
enum Action {
    /// List a preset file's entries: name, kind, value range, shading or colour space.
    List {
        /// A 3D Slicer presets.xml or a ParaView colour-map JSON.
        file: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let Action::List { file, json } = args.action;
    let presets = PresetFile::read(&file)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&to_json(&presets))?);
        return Ok(());
    }
    let what = match presets.format {
        PresetFormat::Slicer => "3D Slicer volume-rendering presets",
        PresetFormat::Paraview => "ParaView colour maps",
    };
    println!(
        "{}: {what}, {} entries",
        file.display(),
        presets.entries.len()
    );
    println!("{:<34} {:<9} {:<22} DETAILS", "NAME", "KIND", "VALUE RANGE");
    for e in &presets.entries {
        let (kind, range, details) = match &e.kind {
            PresetKind::Volume(v) => {
                let (lo, hi) = (v.tf.opacity[0].0, v.tf.opacity[v.tf.opacity.len() - 1].0);
                let s = &v.shading;
                let shading = if s.enabled {
                    format!(
                        "shaded (ambient {}, diffuse {}, specular {}, power {})",
                        s.ambient, s.diffuse, s.specular, s.shininess
                    )
                } else {
                    "unshaded".to_string()
                };
                let notes = if v.notes.is_empty() {
                    String::new()
                } else {
                    format!("; {}", v.notes.join("; "))
                };
                (
                    "volume",
                    format!("{lo} .. {hi}"),
                    format!("{shading}{notes}"),
                )
            }
            PresetKind::Colormap(c) => (
                "colormap",
                format!("{} .. {}", c.source_range[0], c.source_range[1]),
                format!("{:?} space, {} points", c.color_space, c.points.len()).to_lowercase(),
            ),
            PresetKind::Unusable { reason } => ("unusable", String::new(), reason.clone()),
        };
        println!("{:<34} {kind:<9} {range:<22} {details}", e.name);
    }
    Ok(())
}

/// A summary per entry (the points themselves are left out).
fn to_json(presets: &PresetFile) -> serde_json::Value {
    let entries: Vec<serde_json::Value> = presets
        .entries
        .iter()
        .map(|e| match &e.kind {
            PresetKind::Volume(v) => json!({
                "name": e.name, "kind": "volume",
                "value_range": [v.tf.opacity[0].0, v.tf.opacity[v.tf.opacity.len() - 1].0],
                "shading": v.shading, "interpolation": v.interpolation, "notes": v.notes,
            }),
            PresetKind::Colormap(c) => json!({
                "name": e.name, "kind": "colormap", "value_range": c.source_range,
                "color_space": c.color_space, "points": c.points.len(),
            }),
            PresetKind::Unusable { reason } => json!({
                "name": e.name, "kind": "unusable", "reason": reason,
            }),
        })
        .collect();
    json!({"file": presets.path, "format": presets.format, "entries": entries})
}
