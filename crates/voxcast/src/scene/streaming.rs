//! The scene keys of volumes streamed from bricks: `render.memory_budget` (how many bytes
//! the bricks may take) and `render.lod` (which level of a multiscale store each brick is
//! drawn from).

use serde::{Deserialize, Serialize};

/// A byte count written as `"2GiB"`, `"512MiB"`, `"1.5G"`, `"800M"` or a number of bytes
/// (binary units either way), for `render.memory_budget`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ByteSize(pub u64);

impl ByteSize {
    /// Parses `s` as a byte count; the error says what is wrong with it.
    pub fn parse(s: &str) -> Result<ByteSize, String> {
        let t = s.trim();
        let split = t
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(t.len());
        let (num, unit) = t.split_at(split);
        let n: f64 = num
            .parse()
            .ok()
            .filter(|n: &f64| n.is_finite() && *n > 0.0)
            .ok_or_else(|| format!("'{s}' is not a size such as 2GiB or 512MiB"))?;
        let scale = match unit.trim().to_ascii_lowercase().as_str() {
            "" | "b" => 1u64,
            "k" | "kb" | "kib" => 1 << 10,
            "m" | "mb" | "mib" => 1 << 20,
            "g" | "gb" | "gib" => 1 << 30,
            "t" | "tb" | "tib" => 1 << 40,
            other => {
                return Err(format!(
                    "'{s}': unknown unit '{other}' (use KiB, MiB, GiB or TiB)"
                ))
            }
        };
        let bytes = n * scale as f64;
        if bytes < 1.0 || bytes >= u64::MAX as f64 {
            return Err(format!("'{s}' is not a usable number of bytes"));
        }
        Ok(ByteSize(bytes as u64))
    }
}

impl Serialize for ByteSize {
    /// The largest binary unit that divides it exactly (`"2GiB"`), else the bytes.
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let units = [(40, "TiB"), (30, "GiB"), (20, "MiB"), (10, "KiB")];
        match units
            .iter()
            .find(|(shift, _)| self.0 % (1u64 << shift) == 0)
        {
            Some((shift, unit)) => format!("{}{unit}", self.0 >> shift).serialize(s),
            None => self.0.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for ByteSize {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Form {
            Bytes(u64),
            Text(String),
        }
        let form = Form::deserialize(d).map_err(|_| {
            serde::de::Error::custom(
                "expected a size such as \"2GiB\", \"512MiB\" or a number of bytes",
            )
        })?;
        match form {
            Form::Bytes(0) => Err(serde::de::Error::custom("0 bytes is not a memory budget")),
            Form::Bytes(b) => Ok(ByteSize(b)),
            Form::Text(t) => ByteSize::parse(&t).map_err(serde::de::Error::custom),
        }
    }
}

/// Which level of a multiscale volume each brick is drawn from (`render.lod`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lod {
    /// One level for the whole volume (0 = the finest, the default).
    Level(u32),
    /// Per brick, the coarsest level whose voxels project to at most about a pixel.
    Auto,
}

impl Default for Lod {
    fn default() -> Self {
        Lod::Level(0)
    }
}

impl Lod {
    /// The fixed level, or `None` for `auto`.
    pub fn fixed(self) -> Option<usize> {
        match self {
            Lod::Level(l) => Some(l as usize),
            Lod::Auto => None,
        }
    }

    /// Is this the default (level 0)?
    pub fn is_finest(&self) -> bool {
        self.fixed() == Some(0)
    }
}

impl Serialize for Lod {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self.fixed() {
            Some(l) => (l as u64).serialize(s),
            None => "auto".serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Lod {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Form {
            Level(u32),
            Text(String),
        }
        let form = Form::deserialize(d).map_err(|_| {
            serde::de::Error::custom("expected \"auto\" or a level number (0 = the finest)")
        })?;
        match form {
            Form::Level(l) => Ok(Lod::Level(l)),
            Form::Text(t) => match t.trim() {
                "auto" => Ok(Lod::Auto),
                other => other.parse::<u32>().map(Lod::Level).map_err(|_| {
                    serde::de::Error::custom(format!(
                        "'{other}' is not \"auto\" or a level number (0 = the finest)"
                    ))
                }),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_round_trip() {
        assert_eq!(ByteSize::parse("2GiB"), Ok(ByteSize(2 << 30)));
        assert_eq!(ByteSize::parse("512MiB"), Ok(ByteSize(512 << 20)));
        assert_eq!(ByteSize::parse("1.5g"), Ok(ByteSize(3 << 29)));
        assert_eq!(ByteSize::parse("4096"), Ok(ByteSize(4096)));
        for bad in ["", "0", "-1GiB", "2 parsecs", "GiB", "1e400"] {
            assert!(ByteSize::parse(bad).is_err(), "{bad}");
        }
        let json = serde_json::to_string(&ByteSize(2 << 30)).unwrap();
        assert_eq!(json, "\"2GiB\"");
        assert_eq!(serde_json::to_string(&ByteSize(1000)).unwrap(), "1000");
        let back: ByteSize = serde_json::from_str(&json).unwrap();
        assert_eq!(back, ByteSize(2 << 30));
        assert_eq!(
            serde_json::from_str::<ByteSize>("1000").unwrap(),
            ByteSize(1000)
        );
        assert!(serde_json::from_str::<ByteSize>("0").is_err());
        assert!(serde_json::from_str::<ByteSize>("true").is_err());
    }

    #[test]
    fn scene_errors_name_the_key() {
        let scene = |render: &str| {
            let text = format!(
                r#"{{"volume": {{"source": "marschner-lobb"}}, "transfer_function": {{"preset": "grayscale"}}, "render": {render}}}"#
            );
            crate::scene::Scene::from_json(&text, std::path::Path::new("."))
        };
        let s = scene(r#"{"memory_budget": "512MiB", "lod": "auto"}"#).unwrap();
        assert_eq!(s.render.memory_budget, Some(ByteSize(512 << 20)));
        assert_eq!(s.render.lod, Lod::Auto);
        let s = scene("{}").unwrap();
        assert_eq!(
            (s.render.memory_budget, s.render.lod),
            (None, Lod::Level(0))
        );
        let e = scene(r#"{"memory_budget": "2 parsecs"}"#)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("render.memory_budget") && e.contains("parsecs"),
            "{e}"
        );
        let e = scene(r#"{"lod": "finest"}"#).unwrap_err().to_string();
        assert!(e.contains("render.lod") && e.contains("finest"), "{e}");
    }

    #[test]
    fn lod_parses_auto_and_levels() {
        assert_eq!(serde_json::from_str::<Lod>("\"auto\"").unwrap(), Lod::Auto);
        assert_eq!(serde_json::from_str::<Lod>("2").unwrap().fixed(), Some(2));
        assert_eq!(
            serde_json::from_str::<Lod>("\"1\"").unwrap().fixed(),
            Some(1)
        );
        assert!(serde_json::from_str::<Lod>("\"coarse\"").is_err());
        assert!(serde_json::from_str::<Lod>("-1").is_err());
        assert_eq!(serde_json::to_string(&Lod::Auto).unwrap(), "\"auto\"");
        assert_eq!(serde_json::to_string(&Lod::Level(3)).unwrap(), "3");
        assert!(Lod::default().is_finest() && Lod::Level(0).is_finest());
    }
}
