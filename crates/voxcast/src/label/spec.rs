//! The scene's `labels` key: where the label map comes from, how it is drawn (mode and
//! interpolation), and each label's colour, opacity and visibility.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// How a label map is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LabelMode {
    /// The labels alone, as coloured surfaces: each label's opacity holds per
    /// `unit_distance`, shaded with the normal of its indicator (the intensity is not drawn).
    #[default]
    Labels,
    /// The intensity under its transfer function, coloured by the label at each sample:
    /// opacity from the transfer function times the label's opacity, colour from the label.
    Colorize,
    /// The intensity under its transfer function, with each visible label's boundary shell
    /// (the cells its region shares with another label) drawn in the label's colour.
    Outline,
}

impl LabelMode {
    /// The scene-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            LabelMode::Labels => "labels",
            LabelMode::Colorize => "colorize",
            LabelMode::Outline => "outline",
        }
    }
}

/// How the label at a point between grid points is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LabelInterpolation {
    /// Each label's indicator (one-hot) interpolated trilinearly, the largest winning: the
    /// trilinear weights of the eight surrounding grid points summed per label.
    #[default]
    Smooth,
    /// The label of the nearest grid point.
    Nearest,
}

/// One label's style; every key optional (the `default` style, then built-ins, fill in).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelStyle {
    /// A name for people (the structure); not used in rendering.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Linear RGB in 0..1. Absent: a built-in palette colour (`labels`, `outline`) or the
    /// transfer function's colour (`colorize`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub color: Option<[f64; 3]>,
    /// 0..1: opacity per `unit_distance` (`labels`, `outline`), or the factor on the transfer
    /// function's opacity (`colorize`). Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opacity: Option<f64>,
    /// Drawn at all (default: true, except label 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub visible: Option<bool>,
}

/// The scene's `labels`: a label map (uint8/uint16 ids on the volume's grid) and its styles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelsSpec {
    /// The label file (relative to the scene file, or inside the fetched data set when
    /// `fetch` is given). Absent: the scene's volume is itself the label map.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// A named real data set; `source` is then a file inside `$VOXCAST_DATA/<fetch>/`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fetch: Option<String>,
    /// labels | colorize | outline.
    #[serde(default)]
    pub mode: LabelMode,
    /// smooth | nearest.
    #[serde(default)]
    pub interpolation: LabelInterpolation,
    /// The segment length (voxels) the labels' opacities hold for (`labels`, `outline`).
    #[serde(default = "one")]
    pub unit_distance: f64,
    /// Styles by label id (keys are the ids as strings, "1", "2", …).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub entries: BTreeMap<String, LabelStyle>,
    /// The style of every id above 0 that `entries` does not give (key by key).
    #[serde(default, skip_serializing_if = "is_default_style")]
    pub default: LabelStyle,
}

fn one() -> f64 {
    1.0
}

fn is_default_style(s: &LabelStyle) -> bool {
    *s == LabelStyle::default()
}

impl LabelsSpec {
    /// Labels of `source` drawn in `mode`, every other key at its default.
    pub fn new(source: Option<String>, mode: LabelMode) -> LabelsSpec {
        LabelsSpec {
            source,
            fetch: None,
            mode,
            interpolation: LabelInterpolation::Smooth,
            unit_distance: 1.0,
            entries: BTreeMap::new(),
            default: LabelStyle::default(),
        }
    }

    /// Checks every value, naming its key.
    pub fn validate(&self) -> Result<()> {
        if !(self.unit_distance.is_finite() && self.unit_distance > 0.0) {
            return Err(Error::invalid(
                "labels.unit_distance",
                format!("must be positive, got {}", self.unit_distance),
            ));
        }
        if self.fetch.is_some() && self.source.is_none() {
            return Err(Error::invalid(
                "labels.fetch",
                "names a data set but labels.source gives no file in it",
            ));
        }
        check_style("labels.default", &self.default)?;
        for (key, style) in &self.entries {
            let at = format!("labels.entries.\"{key}\"");
            parse_id(key).map_err(|m| Error::invalid(&at, m))?;
            check_style(&at, style)?;
        }
        Ok(())
    }

    /// The entries by numeric id (keys checked by [`LabelsSpec::validate`]).
    pub fn entries_by_id(&self) -> Result<BTreeMap<u16, &LabelStyle>> {
        self.entries
            .iter()
            .map(|(k, s)| {
                parse_id(k)
                    .map(|id| (id, s))
                    .map_err(|m| Error::invalid(format!("labels.entries.\"{k}\""), m))
            })
            .collect()
    }
}

/// A label id from its key: a whole number 0..=65535.
fn parse_id(key: &str) -> std::result::Result<u16, String> {
    key.trim()
        .parse::<u16>()
        .map_err(|_| format!("'{key}' is not a label id (a whole number 0..=65535)"))
}

fn check_style(at: &str, s: &LabelStyle) -> Result<()> {
    if let Some(c) = s.color {
        if c.iter().any(|x| !(0.0..=1.0).contains(x)) {
            return Err(Error::invalid(
                format!("{at}.color"),
                format!("components must be in 0..1, got {c:?}"),
            ));
        }
    }
    if let Some(o) = s.opacity {
        if !(0.0..=1.0).contains(&o) {
            return Err(Error::invalid(
                format!("{at}.opacity"),
                format!("must be in 0..1, got {o}"),
            ));
        }
    }
    Ok(())
}
