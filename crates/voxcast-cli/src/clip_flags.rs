//! The clipping flags (`--crop`, `--crop-space`, `--clip-plane`, `--cut-faces`): they fill
//! the scene's `render.clip`, which validates them.

use anyhow::{bail, Context, Result};
use clap::Args;
use voxcast::clip::{ClipSpec, CropSpec};
use voxcast::Scene;

/// Clipping overrides shared by every command that renders.
#[derive(Args, Debug, Default, Clone)]
pub struct ClipFlags {
    /// Keep only the box x0 ≤ x ≤ x1, y0 ≤ y ≤ y1, z0 ≤ z ≤ z1 (world units, or grid indices
    /// with --crop-space index).
    #[arg(long, value_name = "X0,X1,Y0,Y1,Z0,Z1", allow_hyphen_values = true)]
    pub crop: Option<String>,
    /// world | index: the coordinates of --crop.
    #[arg(long, value_name = "SPACE")]
    pub crop_space: Option<String>,
    /// Keep the half-space nx·x + ny·y + nz·z + d ≥ 0 (world frame); repeat for up to six.
    #[arg(long, value_name = "NX,NY,NZ,D", allow_hyphen_values = true)]
    pub clip_plane: Vec<String>,
    /// Shade the samples next to a cut face with its normal instead of the data's gradient.
    #[arg(long)]
    pub cut_faces: bool,
}

/// `n` comma-separated numbers from `--flag value`.
fn numbers<const N: usize>(flag: &str, value: &str, what: &str) -> Result<[f64; N]> {
    let parts: Vec<f64> = value
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--{flag} {value}: expected {N} numbers {what}"))?;
    match <[f64; N]>::try_from(parts) {
        Ok(a) => Ok(a),
        Err(p) => bail!(
            "--{flag} {value}: expected {N} numbers {what}, got {}",
            p.len()
        ),
    }
}

impl ClipFlags {
    /// Applies the given flags to `scene.render.clip` (creating it when needed).
    pub fn apply(&self, scene: &mut Scene) -> Result<()> {
        if self.crop.is_none()
            && self.crop_space.is_none()
            && self.clip_plane.is_empty()
            && !self.cut_faces
        {
            return Ok(());
        }
        let clip = scene.render.clip.get_or_insert_with(ClipSpec::default);
        if let Some(c) = &self.crop {
            let bounds = numbers::<6>("crop", c, "X0,X1,Y0,Y1,Z0,Z1")?;
            clip.crop = Some(CropSpec {
                space: clip.crop.as_ref().map(|c| c.space).unwrap_or_default(),
                bounds,
            });
        }
        if let Some(s) = &self.crop_space {
            let space = serde_json::from_value(serde_json::Value::String(s.clone()))
                .with_context(|| format!("--crop-space {s}: expected world or index"))?;
            match &mut clip.crop {
                Some(crop) => crop.space = space,
                None => bail!("--crop-space {s}: there is no crop box (give --crop)"),
            }
        }
        if !self.clip_plane.is_empty() {
            clip.planes = self
                .clip_plane
                .iter()
                .map(|p| numbers::<4>("clip-plane", p, "NX,NY,NZ,D"))
                .collect::<Result<_>>()?;
        }
        if self.cut_faces {
            clip.cut_faces = true;
        }
        clip.validate().context("the clipping flags")?;
        Ok(())
    }
}
