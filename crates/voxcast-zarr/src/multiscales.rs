//! OME-NGFF `multiscales` metadata (0.4 in a Zarr v2 group's `.zattrs`, 0.5 under `ome` in a
//! Zarr v3 group's `zarr.json` attributes): axes, the datasets (levels) and their
//! `coordinateTransformations`, and the `omero` display window. Parsed from JSON values
//! without touching any array, so it can be fuzzed on its own.

use serde_json::Value;

/// The most levels a multiscale image may list (each level halves at least one axis, so 64
/// covers any grid voxcast can address).
pub const MAX_LEVELS: usize = 64;

/// What one axis of the arrays is.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The axis name (`x`, `y`, `z`, `t`, `c`, …).
    pub name: String,
    /// `space`, `time`, `channel` or absent.
    pub kind: Option<String>,
    /// The physical unit (`micrometer`, `millimeter`, …), if given.
    pub unit: Option<String>,
}

/// One level of the pyramid: the array's path in the group and its transformation to
/// physical space, per array axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// The array's path relative to the group (`0`, `s1`, …).
    pub path: String,
    /// Physical size of one voxel per array axis (1 where the metadata gives none).
    pub scale: Vec<f64>,
    /// Physical position of voxel 0 per array axis (0 where the metadata gives none).
    pub translation: Vec<f64>,
}

/// The `omero` rendering hint of the first channel: the intensity window to display.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    /// Values at or below are black.
    pub start: f64,
    /// Values at or above are full intensity.
    pub end: f64,
}

/// A parsed `multiscales[0]` entry (the first image of the group) and the omero window.
#[derive(Clone, Debug, PartialEq)]
pub struct Multiscales {
    /// The NGFF version it declares (`0.4`, `0.5`).
    pub version: String,
    /// The image's name, if given.
    pub name: Option<String>,
    /// The axes, in array order (slowest first).
    pub axes: Vec<Axis>,
    /// The levels, finest first (as the spec orders them).
    pub datasets: Vec<Dataset>,
    /// The first channel's window, when `omero` gives one.
    pub window: Option<Window>,
}

/// The group attributes hold no `multiscales` (a plain group, or not OME-Zarr).
pub const NOT_OME: &str = "no OME-NGFF 'multiscales' in the group's attributes";

/// Parses the OME metadata from a group's attributes (the whole `.zattrs` object for v2, the
/// `attributes` of `zarr.json` for v3). `Ok(None)` when there is no `multiscales`; errors name
/// the key at fault.
pub fn parse(attrs: &Value) -> Result<Option<Multiscales>, String> {
    // NGFF 0.5 nests everything under "ome" (with the version there); 0.4 puts it at the top.
    let (root, outer_version) = match attrs.get("ome") {
        Some(ome) => (ome, ome.get("version").and_then(Value::as_str)),
        None => (attrs, None),
    };
    let Some(list) = root.get("multiscales") else {
        return Ok(None);
    };
    let list = list
        .as_array()
        .ok_or("multiscales: must be a list of images")?;
    let first = list.first().ok_or("multiscales: the list is empty")?;
    let version = first
        .get("version")
        .and_then(Value::as_str)
        .or(outer_version)
        .unwrap_or("0.4")
        .to_string();
    let name = first.get("name").and_then(Value::as_str).map(String::from);
    let axes = parse_axes(first.get("axes"))?;
    let n = axes.len();
    // Transformations for the whole image, applied after each dataset's own.
    let global = match first.get("coordinateTransformations") {
        None => (vec![1.0; n], vec![0.0; n]),
        Some(t) => transformations(t, n, "multiscales[0].coordinateTransformations")?,
    };
    let sets = first
        .get("datasets")
        .and_then(Value::as_array)
        .ok_or("multiscales[0].datasets: missing or not a list")?;
    if sets.is_empty() {
        return Err("multiscales[0].datasets: no levels".into());
    }
    if sets.len() > MAX_LEVELS {
        return Err(format!(
            "multiscales[0].datasets: {} levels (at most {MAX_LEVELS})",
            sets.len()
        ));
    }
    let mut datasets = Vec::with_capacity(sets.len());
    for (i, d) in sets.iter().enumerate() {
        let key = format!("multiscales[0].datasets[{i}]");
        let path = d
            .get("path")
            .and_then(Value::as_str)
            .ok_or_else(|| format!("{key}.path: missing or not a string"))?;
        if path.is_empty() || path.split('/').any(|p| p == ".." || p == ".") {
            return Err(format!(
                "{key}.path: '{path}' must name an array inside the group"
            ));
        }
        let (scale, translation) = match d.get("coordinateTransformations") {
            None => (vec![1.0; n], vec![0.0; n]),
            Some(t) => transformations(t, n, &format!("{key}.coordinateTransformations"))?,
        };
        // x_phys = global_s · (s · i + t) + global_t
        let scale: Vec<f64> = scale.iter().zip(&global.0).map(|(s, g)| s * g).collect();
        let translation: Vec<f64> = translation
            .iter()
            .zip(&global.0)
            .zip(&global.1)
            .map(|((t, gs), gt)| t * gs + gt)
            .collect();
        if let Some(s) = scale.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
            return Err(format!("{key}: scale {s} must be finite and positive"));
        }
        if translation.iter().any(|t| !t.is_finite()) {
            return Err(format!("{key}: translation must be finite"));
        }
        datasets.push(Dataset {
            path: path.to_string(),
            scale,
            translation,
        });
    }
    let omero = attrs.get("omero").or_else(|| root.get("omero"));
    Ok(Some(Multiscales {
        version,
        name,
        axes,
        datasets,
        window: omero.and_then(window),
    }))
}

/// The axes list: NGFF 0.3 wrote bare names, 0.4 and later objects.
fn parse_axes(v: Option<&Value>) -> Result<Vec<Axis>, String> {
    let list = v
        .and_then(Value::as_array)
        .ok_or("multiscales[0].axes: missing or not a list")?;
    if list.is_empty() || list.len() > 5 {
        return Err(format!(
            "multiscales[0].axes: {} axes (NGFF allows 2 to 5)",
            list.len()
        ));
    }
    let mut axes = Vec::with_capacity(list.len());
    for (i, a) in list.iter().enumerate() {
        let axis = match a {
            Value::String(name) => Axis {
                name: name.clone(),
                kind: None,
                unit: None,
            },
            Value::Object(o) => Axis {
                name: o
                    .get("name")
                    .and_then(Value::as_str)
                    .ok_or_else(|| format!("multiscales[0].axes[{i}].name: missing"))?
                    .to_string(),
                kind: o.get("type").and_then(Value::as_str).map(String::from),
                unit: o.get("unit").and_then(Value::as_str).map(String::from),
            },
            _ => return Err(format!("multiscales[0].axes[{i}]: not an axis")),
        };
        if axes.iter().any(|b: &Axis| b.name == axis.name) {
            return Err(format!(
                "multiscales[0].axes: '{}' appears twice",
                axis.name
            ));
        }
        axes.push(axis);
    }
    Ok(axes)
}

/// A `coordinateTransformations` list: one `scale`, then at most one `translation` (and
/// `identity`, which changes nothing).
fn transformations(v: &Value, n: usize, key: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    let list = v.as_array().ok_or_else(|| format!("{key}: not a list"))?;
    let (mut scale, mut translation) = (vec![1.0; n], vec![0.0; n]);
    for (i, t) in list.iter().enumerate() {
        let kind = t
            .get("type")
            .and_then(Value::as_str)
            .ok_or_else(|| format!("{key}[{i}].type: missing"))?;
        let values = |name: &str| -> Result<Vec<f64>, String> {
            if t.get("path").is_some() {
                return Err(format!(
                    "{key}[{i}]: transformations stored in arrays ('path') are not supported"
                ));
            }
            let list = t
                .get(name)
                .and_then(Value::as_array)
                .ok_or_else(|| format!("{key}[{i}].{name}: missing or not a list"))?;
            if list.len() != n {
                return Err(format!(
                    "{key}[{i}].{name}: {} values for {n} axes",
                    list.len()
                ));
            }
            list.iter()
                .map(|x| {
                    x.as_f64()
                        .ok_or_else(|| format!("{key}[{i}].{name}: not a number"))
                })
                .collect()
        };
        match kind {
            "scale" => scale = values("scale")?,
            "translation" => translation = values("translation")?,
            "identity" => {}
            other => {
                return Err(format!(
                    "{key}[{i}].type: '{other}' is not supported (scale, translation)"
                ))
            }
        }
    }
    Ok((scale, translation))
}

/// The first channel's `window.start`/`end`, when both are finite and ordered.
fn window(omero: &Value) -> Option<Window> {
    let w = omero.get("channels")?.as_array()?.first()?.get("window")?;
    let start = w.get("start")?.as_f64()?;
    let end = w.get("end")?.as_f64()?;
    (start.is_finite() && end.is_finite() && start < end).then_some(Window { start, end })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn reads_ngff_04_with_global_transformations_and_omero() {
        let attrs = json!({
            "multiscales": [{
                "version": "0.4",
                "axes": [{"name": "z", "type": "space"}, {"name": "y", "type": "space"},
                         {"name": "x", "type": "space", "unit": "micrometer"}],
                "datasets": [
                    {"path": "0", "coordinateTransformations": [
                        {"type": "scale", "scale": [2.0, 1.0, 0.5]},
                        {"type": "translation", "translation": [1.0, 2.0, 3.0]}]},
                    {"path": "1", "coordinateTransformations": [
                        {"type": "scale", "scale": [4.0, 2.0, 1.0]}]}],
                "coordinateTransformations": [{"type": "scale", "scale": [10.0, 10.0, 10.0]}]
            }],
            "omero": {"channels": [{"window": {"start": 5, "end": 50, "min": 0, "max": 255}}]}
        });
        let m = parse(&attrs).unwrap().unwrap();
        assert_eq!(m.version, "0.4");
        assert_eq!(m.axes[2].unit.as_deref(), Some("micrometer"));
        assert_eq!(m.datasets[0].scale, vec![20.0, 10.0, 5.0]);
        assert_eq!(m.datasets[0].translation, vec![10.0, 20.0, 30.0]);
        assert_eq!(m.datasets[1].translation, vec![0.0; 3]);
        assert_eq!(
            m.window,
            Some(Window {
                start: 5.0,
                end: 50.0
            })
        );
    }

    #[test]
    fn reads_ngff_05_under_ome() {
        let attrs = json!({"ome": {"version": "0.5", "multiscales": [{
            "axes": [{"name": "y"}, {"name": "x"}, {"name": "z"}],
            "datasets": [{"path": "s0"}]}]}});
        let m = parse(&attrs).unwrap().unwrap();
        assert_eq!(m.version, "0.5");
        assert_eq!(m.datasets[0].scale, vec![1.0; 3]);
        assert_eq!(m.window, None);
    }

    #[test]
    fn refuses_broken_metadata_naming_the_key() {
        let cases = [
            (json!({"multiscales": {}}), "multiscales"),
            (json!({"multiscales": []}), "empty"),
            (
                json!({"multiscales": [{"axes": ["x", "x"], "datasets": [{"path": "0"}]}]}),
                "twice",
            ),
            (
                json!({"multiscales": [{"axes": ["z", "y", "x"], "datasets": []}]}),
                "no levels",
            ),
            (
                json!({"multiscales": [{"axes": ["z", "y", "x"], "datasets": [{"path": "../etc"}]}]}),
                "inside the group",
            ),
            (
                json!({"multiscales": [{"axes": ["z", "y", "x"], "datasets": [{"path": "0",
                    "coordinateTransformations": [{"type": "scale", "scale": [1, 0, 1]}]}]}]}),
                "positive",
            ),
            (
                json!({"multiscales": [{"axes": ["z", "y", "x"], "datasets": [{"path": "0",
                    "coordinateTransformations": [{"type": "scale", "scale": [1, 1]}]}]}]}),
                "2 values for 3 axes",
            ),
            (
                json!({"multiscales": [{"axes": ["z", "y", "x"], "datasets": [{"path": "0",
                    "coordinateTransformations": [{"type": "affine"}]}]}]}),
                "not supported",
            ),
        ];
        for (attrs, want) in cases {
            let e = parse(&attrs).expect_err(&attrs.to_string());
            assert!(e.contains(want), "{e} (want {want})");
        }
        assert_eq!(parse(&json!({"other": 1})), Ok(None));
    }
}
