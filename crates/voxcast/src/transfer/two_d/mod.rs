//! Two-dimensional transfer functions over (value, gradient magnitude) [Kniss, Kindlmann &
//! Hansen 2002]: the scene's `transfer_function.two_d`, a list of primitives placed on the
//! joint histogram (`voxcast info --histogram2d`), tabulated once per classification into a
//! [`Table2d`] that the integrators look up with each sample's value and gradient.
//!
//! Coordinates: values are positions of the transfer function's `space` (normalized or data
//! units); gradient magnitudes are in that same value unit per voxel length (the shortest
//! spacing), so that a triangle's width over its height is a distance in voxels.

mod table;

use serde::{Deserialize, Serialize};

pub use table::Table2d;

use crate::error::{Error, Result};

/// The scene's `transfer_function.two_d`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TwoDSpec {
    /// The gradient-magnitude axis `[lo, hi]` of the table (default: 0 to the volume's
    /// largest central-difference magnitude, as `--histogram2d` plots it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gradient_range: Option<[f64; 2]>,
    /// Table entries along (value, gradient magnitude).
    #[serde(default = "default_resolution")]
    pub resolution: [usize; 2],
    /// What the table holds: their opacities combine by maximum, their colours weighted by
    /// opacity.
    pub primitives: Vec<Primitive>,
}

fn default_resolution() -> [usize; 2] {
    [256, 256]
}

/// Largest table along the value axis (the 1D table's length).
pub const MAX_VALUE_ENTRIES: usize = 4096;
/// Largest table along the gradient axis (the gradient-opacity table's length).
pub const MAX_GRADIENT_ENTRIES: usize = 1024;

/// One classification primitive of a 2D transfer function. Opacities hold per the transfer
/// function's `unit_distance`, as the 1D function's do.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Primitive {
    /// A material: constant `opacity` inside `value` × `gradient` (both `[lo, hi]`,
    /// inclusive), zero outside.
    Box {
        /// The value interval.
        value: [f64; 2],
        /// The gradient-magnitude interval (default: all of it).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        gradient: Option<[f64; 2]>,
        /// Linear RGB in [0, 1].
        color: [f64; 3],
        /// Opacity in [0, 1].
        opacity: f64,
    },
    /// A boundary [Levoy 1988; Kniss et al. 2002]: apex at (`value`, 0), widening linearly
    /// to `width` (full, value units) at `gradient[1]`; only rows within `gradient` hold it.
    /// Opacity falls linearly from `opacity` on the centre line to 0 on the edges:
    /// α = opacity · max(0, 1 − |v − value| / (g · r)), r = width / (2 · gradient[1]), which
    /// is Levoy's isovalue-contour function: samples within r voxels of the `value`
    /// isosurface.
    Triangle {
        /// The boundary's value (the apex).
        value: f64,
        /// Full width in value units at the top gradient.
        width: f64,
        /// The gradient-magnitude rows it covers, `[lo, hi]`; `hi` is the top.
        gradient: [f64; 2],
        /// Linear RGB in [0, 1].
        color: [f64; 3],
        /// Opacity in [0, 1] on the centre line.
        opacity: f64,
    },
    /// A separable Gaussian [Kniss et al. 2003]: α = opacity · exp(−½((v − c₀)²/σ₀² +
    /// (g − c₁)²/σ₁²)).
    Gaussian {
        /// Centre (value, gradient magnitude).
        center: [f64; 2],
        /// Standard deviations (value, gradient magnitude), both positive.
        sigma: [f64; 2],
        /// Linear RGB in [0, 1].
        color: [f64; 3],
        /// Peak opacity in [0, 1].
        opacity: f64,
    },
    /// The scene's 1D function with its gradient opacity, as the renderer applies them
    /// without `two_d` (the gradient factor scales the step-corrected opacity): a 2D table of
    /// this primitive alone reproduces the 1D rendering.
    OneD,
}

impl Primitive {
    /// The primitive's name in the scene.
    pub fn kind(&self) -> &'static str {
        match self {
            Primitive::Box { .. } => "box",
            Primitive::Triangle { .. } => "triangle",
            Primitive::Gaussian { .. } => "gaussian",
            Primitive::OneD => "one-d",
        }
    }

    /// (opacity, colour) at value position `x` and gradient magnitude `g` (both in the
    /// transfer function's units), uncorrected; `None` for [`Primitive::OneD`], which the
    /// table evaluates from the 1D function.
    pub fn evaluate(&self, x: f64, g: f64) -> Option<(f64, [f64; 3])> {
        let inside = |r: [f64; 2], t: f64| r[0] <= t && t <= r[1];
        match *self {
            Primitive::Box {
                value,
                gradient,
                color,
                opacity,
            } => {
                let gradient = gradient.unwrap_or([0.0, f64::INFINITY]);
                let a = if inside(value, x) && inside(gradient, g) {
                    opacity
                } else {
                    0.0
                };
                Some((a, color))
            }
            Primitive::Triangle {
                value,
                width,
                gradient,
                color,
                opacity,
            } => {
                let half = 0.5 * width * g / gradient[1];
                // At g = 0 the triangle is its apex alone: a set of measure zero.
                let a = if inside(gradient, g) && half > 0.0 {
                    opacity * (1.0 - (x - value).abs() / half).max(0.0)
                } else {
                    0.0
                };
                Some((a, color))
            }
            Primitive::Gaussian {
                center,
                sigma,
                color,
                opacity,
            } => {
                let (dv, dg) = ((x - center[0]) / sigma[0], (g - center[1]) / sigma[1]);
                Some((opacity * (-0.5 * (dv * dv + dg * dg)).exp(), color))
            }
            Primitive::OneD => None,
        }
    }

    /// Checks the numbers; `key` names the primitive in errors.
    fn validate(&self, key: &str) -> Result<()> {
        let finite = |name: &str, v: &[f64]| -> Result<()> {
            match v.iter().find(|x| !x.is_finite()) {
                Some(x) => Err(Error::invalid(
                    format!("{key}.{name}"),
                    format!("{x} is not finite"),
                )),
                None => Ok(()),
            }
        };
        let interval = |name: &str, r: [f64; 2]| -> Result<()> {
            if !(r[0].is_finite() && r[1].is_finite()) {
                return Err(Error::invalid(
                    format!("{key}.{name}"),
                    format!("{r:?} must be finite"),
                ));
            }
            if r[0] > r[1] {
                return Err(Error::invalid(
                    format!("{key}.{name}"),
                    format!("{r:?}: the low end is above the high end"),
                ));
            }
            Ok(())
        };
        let look = |color: [f64; 3], opacity: f64| -> Result<()> {
            if color.iter().any(|c| !(0.0..=1.0).contains(c)) {
                return Err(Error::invalid(
                    format!("{key}.color"),
                    format!("{color:?} has a component outside [0, 1]"),
                ));
            }
            if !(0.0..=1.0).contains(&opacity) {
                return Err(Error::invalid(
                    format!("{key}.opacity"),
                    format!("{opacity} is outside [0, 1]"),
                ));
            }
            Ok(())
        };
        let non_negative = |name: &str, r: [f64; 2]| -> Result<()> {
            if r[0] < 0.0 {
                return Err(Error::invalid(
                    format!("{key}.{name}"),
                    format!("{r:?}: gradient magnitudes are ≥ 0"),
                ));
            }
            Ok(())
        };
        match *self {
            Primitive::Box {
                value,
                gradient,
                color,
                opacity,
            } => {
                interval("value", value)?;
                if let Some(gradient) = gradient {
                    interval("gradient", gradient)?;
                    non_negative("gradient", gradient)?;
                }
                look(color, opacity)
            }
            Primitive::Triangle {
                value,
                width,
                gradient,
                color,
                opacity,
            } => {
                finite("value", &[value])?;
                if !(width.is_finite() && width > 0.0) {
                    return Err(Error::invalid(
                        format!("{key}.width"),
                        format!("must be positive, got {width}"),
                    ));
                }
                interval("gradient", gradient)?;
                non_negative("gradient", gradient)?;
                if gradient[1] <= 0.0 {
                    return Err(Error::invalid(
                        format!("{key}.gradient"),
                        format!("{gradient:?}: the top must be above 0"),
                    ));
                }
                look(color, opacity)
            }
            Primitive::Gaussian {
                center,
                sigma,
                color,
                opacity,
            } => {
                finite("center", &center)?;
                if sigma.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
                    return Err(Error::invalid(
                        format!("{key}.sigma"),
                        format!("{sigma:?}: both must be positive"),
                    ));
                }
                look(color, opacity)
            }
            Primitive::OneD => Ok(()),
        }
    }
}

impl TwoDSpec {
    /// Checks the table's shape and every primitive, errors naming the key.
    pub fn validate(&self) -> Result<()> {
        let key = "transfer_function.two_d";
        let [nv, ng] = self.resolution;
        if !(2..=MAX_VALUE_ENTRIES).contains(&nv) || !(2..=MAX_GRADIENT_ENTRIES).contains(&ng) {
            return Err(Error::invalid(
                format!("{key}.resolution"),
                format!(
                    "{:?}: give 2..={MAX_VALUE_ENTRIES} value entries and \
                     2..={MAX_GRADIENT_ENTRIES} gradient entries",
                    self.resolution
                ),
            ));
        }
        if let Some(r) = self.gradient_range {
            if !(r[0].is_finite() && r[1].is_finite() && 0.0 <= r[0] && r[0] < r[1]) {
                return Err(Error::invalid(
                    format!("{key}.gradient_range"),
                    format!("{r:?}: give finite [lo, hi] with 0 ≤ lo < hi"),
                ));
            }
        }
        if self.primitives.is_empty() {
            return Err(Error::invalid(
                format!("{key}.primitives"),
                "is empty: give at least one primitive (box, triangle, gaussian, one-d)",
            ));
        }
        for (i, p) in self.primitives.iter().enumerate() {
            p.validate(&format!("{key}.primitives[{i}]"))?;
        }
        Ok(())
    }

    /// True when a primitive reads the 1D function.
    pub fn uses_one_d(&self) -> bool {
        self.primitives.iter().any(|p| *p == Primitive::OneD)
    }
}

/// Checks the combinations a 2D transfer function cannot take, naming the keys: it
/// classifies composite rendering by post-classification, without the lossy pyramid
/// techniques (whose per-block classes are of the 1D function).
pub fn validate_scene(scene: &crate::scene::Scene) -> Result<()> {
    let Some(two_d) = &scene.transfer_function.two_d else {
        return Ok(());
    };
    two_d.validate()?;
    let r = &scene.render;
    let key = "transfer_function.two_d";
    if r.mode != crate::scene::Mode::Composite {
        return Err(Error::invalid(
            key,
            format!(
                "classifies composite rendering only; render.mode is {} (drop two_d or \
                 set render.mode to composite)",
                format!("{:?}", r.mode).to_lowercase()
            ),
        ));
    }
    if r.classification != super::Classification::Post {
        return Err(Error::invalid(
            key,
            format!(
                "takes render.classification post only, got {} (pre-classification and \
                 pre-integration tabulate the 1D function)",
                format!("{:?}", r.classification).to_lowercase()
            ),
        ));
    }
    if r.acceleration.lossy() {
        return Err(Error::invalid(
            key,
            "cannot be combined with the lossy render.acceleration techniques (presence, \
             homogeneity, beta), which classify by the 1D function",
        ));
    }
    let t = &scene.transfer_function;
    if two_d.uses_one_d() && t.opacity.is_none() && t.preset.is_none() && t.materials.is_none() {
        return Err(Error::invalid(
            format!("{key}.primitives"),
            "a one-d primitive needs the 1D function: give transfer_function.opacity and \
             color, a preset or materials",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests;
