//! ParaView's colour-map JSON (the `ColorMaps.json` that ParaView and vtk.js ship, or one
//! exported from ParaView's colour-map editor): `Name`, `ColorSpace`, `RGBPoints`
//! (x r g b …), `NanColor`.

use serde_json::Value;

use super::{ColorSpace, Colormap, PresetEntry, PresetKind, MAX_POINTS, MAX_RAMP_POINTS};

/// Most segments one pair of points is split into when the map's colour space is not RGB.
const MAX_SUBDIVISIONS: usize = 32;

/// Every map of the file (an array of maps, or one map), each parsed on its own.
pub(super) fn parse(text: &str) -> Result<Vec<PresetEntry>, String> {
    let value: Value =
        serde_json::from_str(text).map_err(|e| format!("not a valid JSON file: {e}"))?;
    let maps = match value {
        Value::Array(a) => a,
        m @ Value::Object(_) => vec![m],
        _ => return Err("a ParaView colour-map file is a JSON array of maps (or one map)".into()),
    };
    if maps.is_empty() {
        return Err("holds no colour maps".into());
    }
    Ok(maps
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let name = m
                .get("Name")
                .and_then(Value::as_str)
                .filter(|s| !s.trim().is_empty())
                .map(str::to_string)
                .unwrap_or_else(|| format!("colour map #{}", i + 1));
            let kind = match colormap(m) {
                Ok(c) => PresetKind::Colormap(c),
                Err(reason) => PresetKind::Unusable { reason },
            };
            PresetEntry { name, kind }
        })
        .collect())
}

/// One map as a ramp over [0, 1], resampled from its colour space into RGB segments.
fn colormap(m: &Value) -> Result<Colormap, String> {
    let obj = m.as_object().ok_or("is not a JSON object")?;
    let Some(rgb) = obj.get("RGBPoints") else {
        return Err(if obj.contains_key("IndexedColors") {
            "a categorical map (IndexedColors): voxcast imports continuous ramps (RGBPoints)".into()
        } else {
            "has no RGBPoints".into()
        });
    };
    let arr = rgb.as_array().ok_or("RGBPoints is not an array")?;
    if arr.is_empty() || arr.len() % 4 != 0 {
        return Err(format!(
            "RGBPoints holds {} numbers, not whole points of 4 (x, r, g, b)",
            arr.len()
        ));
    }
    if arr.len() / 4 > MAX_POINTS {
        return Err(format!(
            "RGBPoints: {} points is over the limit of {MAX_POINTS}",
            arr.len() / 4
        ));
    }
    let values = arr
        .iter()
        .enumerate()
        .map(|(i, v)| {
            v.as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("RGBPoints[{i}] is not a finite number"))
        })
        .collect::<Result<Vec<f64>, String>>()?;
    let color_space = match obj.get("ColorSpace") {
        None => ColorSpace::Rgb,
        Some(Value::String(s)) => ColorSpace::from_paraview(s)
            .ok_or_else(|| format!("unknown ColorSpace '{s}' (RGB, HSV, Lab, Diverging, Step)"))?,
        Some(_) => return Err("ColorSpace is not a string".into()),
    };
    let nan_color = obj.get("NanColor").and_then(|v| {
        let a = v.as_array()?;
        let c: Vec<f64> = a.iter().filter_map(Value::as_f64).collect();
        (a.len() == 3 && c.len() == 3).then(|| [c[0], c[1], c[2]].map(|x| x.clamp(0.0, 1.0)))
    });
    let mut pts: Vec<(f64, [f64; 3])> = values
        .chunks_exact(4)
        .map(|c| (c[0], [c[1], c[2], c[3]].map(|x| x.clamp(0.0, 1.0))))
        .collect();
    // As vtkColorTransferFunction keeps them: sorted, a later point at a position replacing
    // an earlier one.
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut nodes: Vec<(f64, [f64; 3])> = Vec::with_capacity(pts.len());
    for p in pts {
        match nodes.last_mut() {
            Some(last) if last.0 == p.0 => *last = p,
            _ => nodes.push(p),
        }
    }
    let (x0, x1) = (nodes[0].0, nodes[nodes.len() - 1].0);
    if nodes.len() == 1 {
        let c = nodes[0].1;
        return Ok(Colormap {
            points: vec![(0.0, c), (1.0, c)],
            color_space,
            source_range: [x0, x1],
            nan_color,
        });
    }
    let t = |x: f64| (x - x0) / (x1 - x0);
    Ok(Colormap {
        points: resample(&nodes, color_space, t),
        color_space,
        source_range: [x0, x1],
        nan_color,
    })
}

/// The nodes as RGB-linear points over [0, 1]: each segment split into as many parts as fit
/// in [`MAX_RAMP_POINTS`] (at most [`MAX_SUBDIVISIONS`]) and each part's ends coloured in
/// the map's own space.
fn resample(
    nodes: &[(f64, [f64; 3])],
    space: ColorSpace,
    t: impl Fn(f64) -> f64,
) -> Vec<(f64, [f64; 3])> {
    let segments = nodes.len() - 1;
    let direct = if space == ColorSpace::Step {
        2 * segments + 1
    } else {
        segments + 1
    };
    if direct > MAX_RAMP_POINTS {
        // More nodes than a ramp holds: sample the map evenly instead.
        let (x0, x1) = (nodes[0].0, nodes[segments].0);
        return (0..MAX_RAMP_POINTS)
            .map(|i| {
                let x = x0 + (x1 - x0) * i as f64 / (MAX_RAMP_POINTS - 1) as f64;
                (t(x), evaluate(nodes, space, x))
            })
            .collect();
    }
    let parts = match space {
        ColorSpace::Rgb | ColorSpace::Step => 1,
        _ => ((MAX_RAMP_POINTS - 1) / segments).clamp(1, MAX_SUBDIVISIONS),
    };
    let mut out = Vec::with_capacity(segments * parts + 1);
    for w in nodes.windows(2) {
        let (a, b) = (w[0], w[1]);
        if space == ColorSpace::Step {
            out.push((t(a.0), a.1));
            out.push((t(b.0), a.1));
            continue;
        }
        for j in 0..parts {
            let f = j as f64 / parts as f64;
            out.push((t(a.0 + (b.0 - a.0) * f), space.mix(a.1, b.1, f)));
        }
    }
    let last = nodes[nodes.len() - 1];
    out.push((1.0, last.1));
    out
}

/// The map's colour at `x`, interpolated in its space between the two nodes around it.
fn evaluate(nodes: &[(f64, [f64; 3])], space: ColorSpace, x: f64) -> [f64; 3] {
    let i = nodes.partition_point(|n| n.0 <= x);
    if i == 0 {
        return nodes[0].1;
    }
    if i == nodes.len() {
        return nodes[i - 1].1;
    }
    let (a, b) = (nodes[i - 1], nodes[i]);
    space.mix(a.1, b.1, (x - a.0) / (b.0 - a.0))
}
