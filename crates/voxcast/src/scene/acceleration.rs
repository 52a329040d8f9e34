//! The acceleration options of a scene (`render.acceleration`, flag `--accel`): which of the
//! techniques of the paper's §3 a render uses.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The acceleration techniques a render uses (scene key `render.acceleration`, flag
/// `--accel`). Written as `"default"`, `"none"`, a comma-separated string or a list of names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Acceleration {
    /// `ert`: early ray termination at `render.early_termination` (lossless within 1 − threshold).
    pub ert: bool,
    /// `ess`: content-based empty-space skipping over macrocells with a 3D DDA (lossless).
    pub ess: bool,
    /// `rr`: Russian roulette termination [DH92] (unbiased: noisy per frame, exact on average).
    pub rr: bool,
    /// `proximity`: proximity clouds [CS94], a distance map that lets skipping rays jump
    /// across empty space (needs `ess`; lossless).
    pub proximity: bool,
    /// `parc`: PARC [SA95], per-pixel first and last depths of the non-empty macrocells, so
    /// rays start and stop at the data (lossless; composes with `ess`).
    pub parc: bool,
    /// `presence`: presence acceleration [DH92], one coarse-mean sample across pyramid cells
    /// whose maximum opacity is below `render.presence_threshold` (lossy).
    pub presence: bool,
    /// `homogeneity`: homogeneity acceleration [DH92], one coarse-mean sample across pyramid
    /// cells whose RGBα range is below `render.homogeneity_threshold` (lossy).
    pub homogeneity: bool,
    /// `beta`: β-acceleration [DH92], coarser mean levels and longer steps once transmittance
    /// falls below `render.beta_threshold` (lossy).
    pub beta: bool,
}

impl Acceleration {
    /// The defaults: every lossless technique.
    pub const DEFAULT: Acceleration = Acceleration {
        ert: true,
        ess: true,
        rr: false,
        proximity: true,
        parc: false,
        presence: false,
        homogeneity: false,
        beta: false,
    };
    /// The plain ray caster: no skipping, no termination.
    pub const NONE: Acceleration = Acceleration {
        ert: false,
        ess: false,
        rr: false,
        proximity: false,
        parc: false,
        presence: false,
        homogeneity: false,
        beta: false,
    };
    /// Technique names, with what each does.
    pub const TECHNIQUES: [(&'static str, &'static str); 8] = [
        ("ert", "early ray termination at render.early_termination"),
        (
            "ess",
            "empty-space skipping: macrocell occupancy walked by a 3D DDA",
        ),
        (
            "rr",
            "Russian roulette past render.roulette_threshold, survival render.roulette_survival",
        ),
        ("proximity", "proximity clouds: a distance map over the macrocells lets rays jump empty space (with ess)"),
        (
            "parc",
            "PARC: per-pixel first/last depth of non-empty macrocells clips each ray",
        ),
        (
            "presence",
            "presence acceleration: one coarse sample where pyramid max opacity < render.presence_threshold (lossy)",
        ),
        (
            "homogeneity",
            "homogeneity acceleration: one coarse sample where pyramid RGBα range < render.homogeneity_threshold (lossy)",
        ),
        (
            "beta",
            "β-acceleration: coarser levels once transmittance < render.beta_threshold (lossy)",
        ),
    ];

    /// Parses `"default"`, `"none"` or names separated by commas (`"ess,ert"`).
    pub fn parse(text: &str) -> Result<Acceleration> {
        match text.trim() {
            "default" => return Ok(Acceleration::DEFAULT),
            "none" | "" => return Ok(Acceleration::NONE),
            _ => {}
        }
        Acceleration::from_names(text.split(',').map(str::trim))
    }

    fn from_names<'a>(names: impl Iterator<Item = &'a str>) -> Result<Acceleration> {
        let mut a = Acceleration::NONE;
        for name in names {
            match name {
                "ert" => a.ert = true,
                "ess" => a.ess = true,
                "rr" => a.rr = true,
                "proximity" => a.proximity = true,
                "parc" => a.parc = true,
                "presence" => a.presence = true,
                "homogeneity" => a.homogeneity = true,
                "beta" => a.beta = true,
                "default" => {
                    a.ert = true;
                    a.ess = true;
                    a.proximity = true;
                }
                other => {
                    let known: Vec<&str> = Acceleration::TECHNIQUES.iter().map(|t| t.0).collect();
                    return Err(Error::invalid(
                        "render.acceleration",
                        format!(
                            "unknown technique '{other}' (known: {}, or default / none)",
                            known.join(", ")
                        ),
                    ));
                }
            }
        }
        Ok(a)
    }

    /// The names of the techniques that are on.
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.ert {
            v.push("ert");
        }
        if self.ess {
            v.push("ess");
        }
        if self.rr {
            v.push("rr");
        }
        if self.proximity {
            v.push("proximity");
        }
        if self.parc {
            v.push("parc");
        }
        if self.presence {
            v.push("presence");
        }
        if self.homogeneity {
            v.push("homogeneity");
        }
        if self.beta {
            v.push("beta");
        }
        v
    }

    /// True when a lossy pyramid technique (presence, homogeneity, β) is on.
    pub fn lossy(&self) -> bool {
        self.presence || self.homogeneity || self.beta
    }
}

impl Default for Acceleration {
    fn default() -> Self {
        Acceleration::DEFAULT
    }
}

impl Serialize for Acceleration {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.names().serialize(s)
    }
}

impl<'de> Deserialize<'de> for Acceleration {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Form {
            Text(String),
            List(Vec<String>),
        }
        let form = Form::deserialize(d).map_err(|_| {
            serde::de::Error::custom(
                "expected \"default\", \"none\", \"ess,ert\" or a list of technique names",
            )
        })?;
        match form {
            Form::Text(t) => Acceleration::parse(&t),
            Form::List(l) => Acceleration::from_names(l.iter().map(String::as_str)),
        }
        .map_err(|e| {
            serde::de::Error::custom(match e {
                Error::Invalid { message, .. } => message,
                other => other.to_string(),
            })
        })
    }
}
