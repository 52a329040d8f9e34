//! Classification (paper §2.3): transfer functions from data values to colour and opacity.
//!
//! A [`TransferFunction`] is the user's piecewise-linear description; [`Lut`] is its
//! step-corrected table for the renderer; [`PreIntegrated`] the 2D table of pre-integrated
//! classification; [`Table2d`] the value × gradient-magnitude table of a 2D function.

pub mod automatic;
pub mod import;
mod lut;
mod preintegrated;
mod presets;
pub mod two_d;

use serde::{Deserialize, Serialize};

pub use lut::{Lut, LutIndex};
pub use preintegrated::PreIntegrated;
pub use presets::{preset, PRESETS};
pub use two_d::{Table2d, TwoDSpec};

use crate::error::{Error, Result};
use crate::volume::ValueRange;

/// Where transfer-function positions live.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TfSpace {
    /// Positions in [0, 1] over the data's min..max.
    #[default]
    Normalized,
    /// Positions in data units (Hounsfield units, say).
    Data,
}

/// When the transfer function is applied relative to interpolation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Classification {
    /// Interpolate the value, then classify (sharper; the default).
    #[default]
    Post,
    /// Classify grid points, then interpolate opacity-weighted colour (Rα, Gα, Bα, α) [WMG98].
    Pre,
    /// Pre-integrated: a table over (front, back) values of the integral across one step.
    Preintegrated,
}

/// A piecewise-linear transfer function: colour and opacity points over data values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransferFunction {
    /// How positions are measured.
    #[serde(default)]
    pub space: TfSpace,
    /// (position, opacity) points, opacity in [0, 1] per `unit_distance`.
    pub opacity: Vec<(f64, f64)>,
    /// (position, linear RGB) points, components in [0, 1].
    pub color: Vec<(f64, [f64; 3])>,
    /// The length (voxels) over which `opacity` holds.
    #[serde(default = "default_unit_distance")]
    pub unit_distance: f64,
    /// Optional [Lev88] modulation: (gradient magnitude, factor) points; the magnitude is in
    /// normalized value units (value range = 1) per voxel length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gradient_opacity: Option<Vec<(f64, f64)>>,
}

fn default_unit_distance() -> f64 {
    1.0
}

/// Evaluates a piecewise-linear function of sorted points, constant beyond the ends.
fn piecewise<const N: usize>(points: &[(f64, [f64; N])], x: f64) -> [f64; N] {
    let first = points[0];
    if x <= first.0 {
        return first.1;
    }
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        if x <= b.0 {
            let span = b.0 - a.0;
            let t = if span > 0.0 { (x - a.0) / span } else { 1.0 };
            return std::array::from_fn(|c| a.1[c] + (b.1[c] - a.1[c]) * t);
        }
    }
    points[points.len() - 1].1
}

impl TransferFunction {
    /// Checks the points: non-empty, finite, positions non-decreasing, values in [0, 1].
    pub fn validate(&self) -> Result<()> {
        let key = "transfer_function";
        if self.opacity.is_empty() {
            return Err(Error::invalid(
                format!("{key}.opacity"),
                "is empty: give at least one (position, opacity) point",
            ));
        }
        if self.color.is_empty() {
            return Err(Error::invalid(
                format!("{key}.color"),
                "is empty: give at least one (position, [r, g, b]) point",
            ));
        }
        let check_positions = |name: &str, pos: &mut dyn Iterator<Item = f64>| -> Result<()> {
            let mut last = f64::NEG_INFINITY;
            for (i, p) in pos.enumerate() {
                if !p.is_finite() {
                    return Err(Error::invalid(
                        format!("{key}.{name}[{i}]"),
                        format!("position {p} is not finite"),
                    ));
                }
                if p < last {
                    return Err(Error::invalid(format!("{key}.{name}[{i}]"), format!("position {p} is before the previous one ({last}): points must be sorted")));
                }
                last = p;
            }
            Ok(())
        };
        check_positions("opacity", &mut self.opacity.iter().map(|p| p.0))?;
        check_positions("color", &mut self.color.iter().map(|p| p.0))?;
        for (i, &(_, a)) in self.opacity.iter().enumerate() {
            if !(0.0..=1.0).contains(&a) {
                return Err(Error::invalid(
                    format!("{key}.opacity[{i}]"),
                    format!("opacity {a} is outside [0, 1]"),
                ));
            }
        }
        for (i, (_, c)) in self.color.iter().enumerate() {
            if c.iter().any(|v| !(0.0..=1.0).contains(v)) {
                return Err(Error::invalid(
                    format!("{key}.color[{i}]"),
                    format!("colour {c:?} has a component outside [0, 1]"),
                ));
            }
        }
        if !(self.unit_distance.is_finite() && self.unit_distance > 0.0) {
            return Err(Error::invalid(
                format!("{key}.unit_distance"),
                format!("must be positive, got {}", self.unit_distance),
            ));
        }
        if let Some(g) = &self.gradient_opacity {
            if g.is_empty() {
                return Err(Error::invalid(
                    format!("{key}.gradient_opacity"),
                    "is empty: omit it or give points",
                ));
            }
            check_positions("gradient_opacity", &mut g.iter().map(|p| p.0))?;
            if let Some((i, _)) = g
                .iter()
                .enumerate()
                .find(|(_, p)| !(p.1.is_finite() && p.1 >= 0.0))
            {
                return Err(Error::invalid(
                    format!("{key}.gradient_opacity[{i}]"),
                    "factor must be finite and ≥ 0",
                ));
            }
        }
        Ok(())
    }

    /// Maps a position of this function's space to a data value.
    pub fn to_data(&self, position: f64, range: ValueRange) -> f64 {
        match self.space {
            TfSpace::Normalized => range.min + position * (range.max - range.min),
            TfSpace::Data => position,
        }
    }

    /// Maps a data value to this function's position space.
    pub fn to_position(&self, value: f64, range: ValueRange) -> f64 {
        match self.space {
            TfSpace::Normalized => (value - range.min) / range.span(),
            TfSpace::Data => value,
        }
    }

    /// Opacity (per `unit_distance`, uncorrected) at data value `v`.
    pub fn opacity_at(&self, v: f64, range: ValueRange) -> f64 {
        let x = self.to_position(v, range);
        let pts: Vec<(f64, [f64; 1])> = self.opacity.iter().map(|&(p, a)| (p, [a])).collect();
        piecewise(&pts, x)[0]
    }

    /// Emitted colour at data value `v`.
    pub fn color_at(&self, v: f64, range: ValueRange) -> [f64; 3] {
        piecewise(&self.color, self.to_position(v, range))
    }

    /// Gradient-opacity factor at a normalized gradient magnitude (1 without modulation).
    pub fn gradient_factor(&self, magnitude: f64) -> f64 {
        match &self.gradient_opacity {
            None => 1.0,
            Some(points) => {
                let pts: Vec<(f64, [f64; 1])> = points.iter().map(|&(p, a)| (p, [a])).collect();
                piecewise(&pts, magnitude)[0]
            }
        }
    }
}

/// Opacity of a segment `ratio` times the reference length: α' = 1 − (1 − α)^ratio.
#[inline]
pub fn correct_opacity(alpha: f32, ratio: f32) -> f32 {
    if alpha >= 1.0 {
        1.0
    } else {
        1.0 - (1.0 - alpha).powf(ratio)
    }
}

#[cfg(test)]
mod tests;
