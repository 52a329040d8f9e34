//! Command-line flags that override a scene's settings. Enumerated values take the scene
//! schema's names (parsed by the same deserializer), so flags and files never disagree.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use serde::de::DeserializeOwned;
use voxcast::Scene;

/// Overrides shared by `render` and `bench`.
#[derive(Args, Debug, Default, Clone)]
pub struct Overrides {
    /// Image size, WIDTHxHEIGHT (or one number for a square).
    #[arg(long, value_name = "WxH")]
    pub size: Option<String>,
    /// Sample step in voxels.
    #[arg(long)]
    pub step: Option<f64>,
    /// composite | mip | minip | average | isosurface.
    #[arg(long)]
    pub mode: Option<String>,
    /// nearest | trilinear | tricubic | catmull-rom | bspline.
    #[arg(long)]
    pub interpolation: Option<String>,
    /// post | pre | preintegrated.
    #[arg(long)]
    pub classification: Option<String>,
    /// front-to-back | back-to-front.
    #[arg(long)]
    pub compositing: Option<String>,
    /// Shading on or off.
    #[arg(long, value_name = "on|off")]
    pub shading: Option<String>,
    /// headlight | directional (with --light-direction X,Y,Z).
    #[arg(long)]
    pub light: Option<String>,
    /// Direction towards a directional light, along the grid axes.
    #[arg(long, value_name = "X,Y,Z")]
    pub light_direction: Option<String>,
    /// Orbit the camera about its up axis, degrees.
    #[arg(long, allow_negative_numbers = true)]
    pub azimuth: Option<f64>,
    /// Orbit the camera towards its up axis, degrees.
    #[arg(long, allow_negative_numbers = true)]
    pub elevation: Option<f64>,
    /// perspective | orthographic.
    #[arg(long)]
    pub projection: Option<String>,
    /// A patient-space view for oriented files: anterior | posterior | left | right |
    /// superior | inferior.
    #[arg(long)]
    pub view: Option<String>,
    /// Early ray termination threshold (1 = off).
    #[arg(long)]
    pub ert: Option<f64>,
    /// Jitter ray starts (per pixel, deterministic for --seed).
    #[arg(long)]
    pub jitter: bool,
    /// Jitter seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Isosurface value, in the transfer function's space.
    #[arg(long)]
    pub iso: Option<f64>,
    /// bisection | secant.
    #[arg(long)]
    pub refinement: Option<String>,
    /// Replace the transfer function with a preset (built in, or an entry of --preset-file).
    #[arg(long)]
    pub preset: Option<String>,
    /// A 3D Slicer presets.xml or a ParaView colour-map JSON that --preset names an entry of
    /// (repeatable): a Slicer preset replaces the transfer function, shading and
    /// interpolation; a colour map recolours the transfer function.
    #[arg(long, value_name = "FILE")]
    pub preset_file: Vec<PathBuf>,
    /// Set by `voxcast view`, where --preset-file without --preset fills the page's lists.
    #[arg(skip)]
    pub preset_files_for_list: bool,
    /// Background colour R,G,B in 0..1.
    #[arg(long, value_name = "R,G,B")]
    pub background: Option<String>,
    /// Composite over the background and write opaque RGB.
    #[arg(long)]
    pub opaque: bool,
    /// Acceleration techniques: default | none | a list such as ess,ert.
    #[arg(long, value_name = "LIST")]
    pub accel: Option<String>,
    /// cpu | gpu | auto (GPU when a hardware adapter is found, else CPU).
    #[arg(long)]
    pub backend: Option<String>,
    /// Presence acceleration threshold on pyramid maximum opacity (with --accel presence).
    #[arg(long, value_name = "ALPHA")]
    pub presence_threshold: Option<f64>,
    /// Homogeneity acceleration threshold on pyramid RGBα range (with --accel homogeneity).
    #[arg(long, value_name = "RANGE")]
    pub homogeneity_threshold: Option<f64>,
    /// β-acceleration: transmittance below which rays sample coarser levels (with --accel beta).
    #[arg(long, value_name = "T")]
    pub beta_threshold: Option<f64>,
    /// Clipping: crop box and planes.
    #[command(flatten)]
    pub clip: crate::clip_flags::ClipFlags,
    /// Label maps.
    #[command(flatten)]
    pub labels: crate::label_flags::LabelFlags,
}

/// Parses a scene-schema name (`"mip"`) into the engine's enum, naming the flag on error.
fn schema_value<T: DeserializeOwned>(flag: &str, s: &str) -> Result<T> {
    serde_json::from_value(serde_json::Value::String(s.to_string()))
        .with_context(|| format!("--{flag} {s}"))
}

fn triple(flag: &str, s: &str) -> Result<[f64; 3]> {
    let parts: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--{flag} {s}: expected three numbers X,Y,Z"))?;
    match parts.as_slice() {
        [a, b, c] => Ok([*a, *b, *c]),
        _ => bail!("--{flag} {s}: expected three numbers X,Y,Z"),
    }
}

impl Overrides {
    /// Applies every given flag to `scene`.
    pub fn apply(&self, scene: &mut Scene) -> Result<()> {
        if let Some(s) = &self.size {
            let (w, h) = match s.split_once(['x', 'X']) {
                Some((w, h)) => (w.parse::<u32>(), h.parse::<u32>()),
                None => (s.parse::<u32>(), s.parse::<u32>()),
            };
            match (w, h) {
                (Ok(w), Ok(h)) => {
                    scene.image.width = w;
                    scene.image.height = h;
                }
                _ => bail!("--size {s}: expected WIDTHxHEIGHT, e.g. 512x512"),
            }
        }
        // Before the render flags, so that --shading and --interpolation win over a preset's.
        let preset_done = self.apply_preset_files(scene)?;
        let r = &mut scene.render;
        if let Some(v) = self.step {
            r.step = v;
        }
        if let Some(v) = &self.mode {
            r.mode = schema_value("mode", v)?;
        }
        if let Some(v) = &self.interpolation {
            r.interpolation = schema_value("interpolation", v)?;
        }
        if let Some(v) = &self.classification {
            r.classification = schema_value("classification", v)?;
        }
        if let Some(v) = &self.compositing {
            r.compositing = schema_value("compositing", v)?;
        }
        if let Some(v) = &self.backend {
            r.backend = schema_value("backend", v)?;
        }
        if let Some(v) = &self.shading {
            r.shading.enabled = match v.as_str() {
                "on" | "true" | "1" => true,
                "off" | "false" | "0" => false,
                _ => bail!("--shading {v}: expected on or off"),
            };
        }
        if let Some(v) = &self.light {
            r.shading.light = schema_value("light", v)?;
        }
        if let Some(v) = &self.light_direction {
            r.shading.light_direction = Some(triple("light-direction", v)?);
        }
        if let Some(v) = self.ert {
            r.early_termination = v;
        }
        if self.jitter {
            r.jitter = true;
        }
        if let Some(v) = self.seed {
            r.seed = v;
        }
        if let Some(v) = self.iso {
            r.iso_value = Some(v);
        }
        if let Some(v) = self.presence_threshold {
            r.presence_threshold = v;
        }
        if let Some(v) = self.homogeneity_threshold {
            r.homogeneity_threshold = v;
        }
        if let Some(v) = self.beta_threshold {
            r.beta_threshold = v;
        }
        if let Some(v) = &self.refinement {
            r.refinement = schema_value("refinement", v)?;
        }
        let c = &mut scene.camera;
        if let Some(v) = self.azimuth {
            c.azimuth = v;
        }
        if let Some(v) = self.elevation {
            c.elevation = v;
        }
        if let Some(v) = &self.projection {
            c.projection = schema_value("projection", v)?;
        }
        if let Some(v) = &self.view {
            c.view = Some(schema_value("view", v)?);
        }
        if let (Some(p), false) = (&self.preset, preset_done) {
            scene.transfer_function = voxcast::scene::TransferFunctionSpec {
                preset: Some(p.clone()),
                ..Default::default()
            };
        }
        if let Some(v) = &self.background {
            scene.image.background = triple("background", v)?;
        }
        if self.opaque {
            scene.image.composite_background = true;
        }
        if let Some(a) = &self.accel {
            scene.render.acceleration =
                voxcast::scene::Acceleration::parse(a).with_context(|| format!("--accel {a}"))?;
        }
        self.clip.apply(scene)?;
        self.labels.apply(scene)?;
        Ok(())
    }

    /// `--preset NAME` from the first `--preset-file` that has it (else the built-in preset
    /// of that name); `true` when a file's entry was used.
    fn apply_preset_files(&self, scene: &mut Scene) -> Result<bool> {
        if self.preset_file.is_empty() {
            return Ok(false);
        }
        let Some(name) = &self.preset else {
            if self.preset_files_for_list {
                return Ok(false);
            }
            bail!("--preset-file: name one of its entries with --preset (`voxcast presets list FILE` lists them)");
        };
        for f in &self.preset_file {
            let path = std::fs::canonicalize(f)
                .with_context(|| format!("--preset-file {}", f.display()))?;
            let file = voxcast::transfer::import::PresetFile::read(&path)?;
            if file.entries.iter().any(|e| &e.name == name) {
                scene.use_preset_file(&path, name)?;
                return Ok(true);
            }
        }
        if voxcast::transfer::preset(name).is_some() {
            return Ok(false);
        }
        let files: Vec<String> = self
            .preset_file
            .iter()
            .map(|f| f.display().to_string())
            .collect();
        bail!(
            "--preset {name}: no entry of that name in {} nor among the built-in presets (`voxcast presets list FILE` lists a file's entries)",
            files.join(", ")
        )
    }
}
