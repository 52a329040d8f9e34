//! A transfer function given per material: each material's colour and opacity, a sample's
//! being the fraction-weighted mix under the material model, opacity-weighted [WMG98]:
//! α = Σ fₖ αₖ and colour = Σ fₖ αₖ cₖ / α, so a transparent material adds no colour to a
//! boundary it shares with an opaque one.
//!
//! The fractions are those of the sample's reconstructed value (the model's fraction function,
//! with every mixture allowed), so the result is an ordinary 1D transfer function in data
//! units: it is tabulated at [`SAMPLES`] points over the materials' span and every renderer
//! (CPU and GPU, every classification mode, the skipping structures) takes it unchanged.

use serde::{Deserialize, Serialize};

use super::fractions::fractions_at;
use super::model::{Material, MaterialModel};
use crate::error::{Error, Result};
use crate::transfer::{TfSpace, TransferFunction};

/// Points the tabulated transfer function has.
pub const SAMPLES: usize = 1024;

/// Fractions below this are dropped from the mix (see [`MaterialsSpec::transfer_function`]).
pub const FRACTION_FLOOR: f64 = 1e-3;

/// One material of a scene's per-material transfer function.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialStyle {
    /// Optional name (for people; not used).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Mean value, data units (from `voxcast classify --report`).
    pub mean: f64,
    /// Spread (standard deviation), data units.
    pub sigma: f64,
    /// Share of voxels purely of this material (default: equal shares).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub share: Option<f64>,
    /// Linear RGB in 0..1.
    pub color: [f64; 3],
    /// Opacity per `unit_distance`, 0..1.
    pub opacity: f64,
}

/// The scene's `transfer_function.materials`: the material model and each material's style.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialsSpec {
    /// The materials by increasing mean.
    pub materials: Vec<MaterialStyle>,
    /// Shares of the K − 1 mixtures of neighbours (default: 0.2 / (K − 1) each).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mixture_shares: Option<Vec<f64>>,
}

impl MaterialsSpec {
    /// The material model this spec names, checked.
    pub fn model(&self) -> Result<MaterialModel> {
        let key = "transfer_function.materials";
        let k = self.materials.len();
        if k == 0 || k > 16 {
            return Err(Error::invalid(
                key,
                format!("give 1..=16 materials, not {k}"),
            ));
        }
        for (i, m) in self.materials.iter().enumerate() {
            let at = format!("{key}.materials[{i}]");
            if !m.mean.is_finite() || !(m.sigma.is_finite() && m.sigma > 0.0) {
                return Err(Error::invalid(at, "mean must be finite and sigma positive"));
            }
            if i > 0 && m.mean <= self.materials[i - 1].mean {
                return Err(Error::invalid(
                    at,
                    "materials must be sorted by increasing mean",
                ));
            }
            if !(0.0..=1.0).contains(&m.opacity) || m.color.iter().any(|c| !(0.0..=1.0).contains(c))
            {
                return Err(Error::invalid(
                    at,
                    "opacity and colour components must be in 0..1",
                ));
            }
            if m.share.is_some_and(|s| !(s.is_finite() && s >= 0.0)) {
                return Err(Error::invalid(at, "share must be ≥ 0"));
            }
        }
        let mixtures = match &self.mixture_shares {
            Some(m) if m.len() != k - 1 => {
                return Err(Error::invalid(
                    format!("{key}.mixture_shares"),
                    format!(
                        "needs {} values (one per neighbouring pair), got {}",
                        k - 1,
                        m.len()
                    ),
                ))
            }
            Some(m) if m.iter().any(|s| !(s.is_finite() && *s >= 0.0)) => {
                return Err(Error::invalid(
                    format!("{key}.mixture_shares"),
                    "must be ≥ 0",
                ))
            }
            Some(m) => m.clone(),
            None => vec![if k > 1 { 0.2 / (k - 1) as f64 } else { 0.0 }; k - 1],
        };
        let default_share = 0.8 / k as f64;
        Ok(MaterialModel {
            materials: self
                .materials
                .iter()
                .map(|m| Material {
                    mean: m.mean,
                    sigma: m.sigma,
                    share: m.share.unwrap_or(default_share),
                })
                .collect(),
            mixture_shares: mixtures,
        })
    }

    /// The 1D transfer function (data units) of the fraction-weighted, opacity-weighted mix.
    pub fn transfer_function(&self, unit_distance: f64) -> Result<TransferFunction> {
        let model = self.model()?;
        let k = model.k();
        let first = &model.materials[0];
        let last = &model.materials[k - 1];
        let lo = first.mean - 4.0 * first.sigma;
        let hi = last.mean + 4.0 * last.sigma;
        let mut opacity = Vec::with_capacity(SAMPLES);
        let mut color = Vec::with_capacity(SAMPLES);
        let mut f = vec![0.0f64; k];
        let all = if k > 1 { (1u32 << (k - 1)) - 1 } else { 0 };
        for i in 0..SAMPLES {
            let v = lo + (hi - lo) * i as f64 / (SAMPLES - 1) as f64;
            fractions_at(&model, v, all, &mut f);
            // Fractions under 0.1 % count as none (the rest renormalized), so a transparent
            // material's own values are exactly transparent and empty-space skipping can
            // skip them; a mixture's tail would otherwise leave them at α ≈ 1e-4.
            f.iter_mut().for_each(|x| {
                if *x < FRACTION_FLOOR {
                    *x = 0.0
                }
            });
            let sum: f64 = f.iter().sum();
            f.iter_mut().for_each(|x| *x /= sum);
            let (a, c) = mix(&self.materials, &f);
            opacity.push((v, a));
            color.push((v, c));
        }
        let tf = TransferFunction {
            space: TfSpace::Data,
            opacity,
            color,
            unit_distance,
            gradient_opacity: None,
        };
        tf.validate()?;
        Ok(tf)
    }
}

/// The opacity-weighted mix of `styles` in `fractions`: (α, colour).
pub fn mix(styles: &[MaterialStyle], fractions: &[f64]) -> (f64, [f64; 3]) {
    let mut alpha = 0.0;
    let mut weighted = [0.0f64; 3];
    let mut plain = [0.0f64; 3];
    for (s, &f) in styles.iter().zip(fractions) {
        alpha += f * s.opacity;
        for c in 0..3 {
            weighted[c] += f * s.opacity * s.color[c];
            plain[c] += f * s.color[c];
        }
    }
    let colour = if alpha > 1e-12 {
        weighted.map(|w| (w / alpha).clamp(0.0, 1.0))
    } else {
        plain.map(|p| p.clamp(0.0, 1.0))
    };
    (alpha.clamp(0.0, 1.0), colour)
}

impl crate::scene::TransferFunctionSpec {
    /// The transfer function of `transfer_function.materials`; the point keys it replaces
    /// must be absent (`unit_distance` and `gradient_opacity` still apply).
    pub(crate) fn resolve_materials(&self, m: &MaterialsSpec) -> Result<TransferFunction> {
        for (key, given) in [
            ("preset", self.preset.is_some()),
            ("opacity", self.opacity.is_some()),
            ("color", self.color.is_some()),
            ("space", self.space.is_some()),
        ] {
            if given {
                return Err(Error::invalid(
                    format!("transfer_function.{key}"),
                    "cannot be combined with materials (which give colour and opacity per material, in data units)",
                ));
            }
        }
        let mut tf = m.transfer_function(self.unit_distance.unwrap_or(1.0))?;
        tf.gradient_opacity = self.gradient_opacity.clone();
        tf.validate()?;
        Ok(tf)
    }
}
