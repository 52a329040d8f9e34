//! 3D Slicer's volume-rendering presets (`presets.xml`): MRML `VolumeProperty` elements whose
//! attributes hold VTK's transfer functions as number strings ("N v1 … vN").

use roxmltree::{Document, Node, ParsingOptions};

use super::{PresetEntry, PresetKind, PresetShading, VolumePreset, MAX_POINTS};
use crate::sample::Interpolation;
use crate::transfer::{TfSpace, TransferFunction};

/// The most XML nodes a presets file may have (Slicer's own has ~70).
const MAX_NODES: u32 = 200_000;

/// Every `VolumeProperty` of the document, each parsed on its own.
pub(super) fn parse(text: &str) -> Result<Vec<PresetEntry>, String> {
    let options = ParsingOptions {
        nodes_limit: MAX_NODES,
        ..ParsingOptions::default()
    };
    let doc = Document::parse_with_options(text, options)
        .map_err(|e| format!("not a well-formed XML file: {e}"))?;
    let entries: Vec<PresetEntry> = doc
        .descendants()
        .filter(|n| n.has_tag_name("VolumeProperty"))
        .enumerate()
        .map(|(i, node)| {
            let name = match node.attribute("name") {
                Some(n) if !n.trim().is_empty() => n.to_string(),
                _ => format!("VolumeProperty #{}", i + 1),
            };
            let kind = match volume_preset(node) {
                Ok(v) => PresetKind::Volume(v),
                Err(reason) => PresetKind::Unusable { reason },
            };
            PresetEntry { name, kind }
        })
        .collect();
    if entries.is_empty() {
        return Err("no VolumeProperty elements: not a 3D Slicer presets file".into());
    }
    Ok(entries)
}

/// One `VolumeProperty` as a data-space transfer function and its lighting.
fn volume_preset(node: Node) -> Result<VolumePreset, String> {
    let mut notes = Vec::new();
    let required = |attr: &str| {
        node.attribute(attr)
            .ok_or_else(|| format!("the {attr} attribute is missing"))
    };
    let opacity_points = points::<2>(required("scalarOpacity")?, "scalarOpacity")?;
    let color_points = points::<4>(required("colorTransfer")?, "colorTransfer")?;
    let mut clamped = false;
    let mut unit = |v: f64| {
        clamped |= !(0.0..=1.0).contains(&v);
        v.clamp(0.0, 1.0)
    };
    let opacity: Vec<(f64, f64)> = opacity_points.iter().map(|p| (p[0], unit(p[1]))).collect();
    let color: Vec<(f64, [f64; 3])> = color_points
        .iter()
        .map(|p| (p[0], [unit(p[1]), unit(p[2]), unit(p[3])]))
        .collect();
    let gradient_opacity = match node.attribute("gradientOpacity") {
        None => None,
        Some(text) => {
            let g = points::<2>(text, "gradientOpacity")?;
            let factors: Vec<(f64, f64)> = g.iter().map(|p| (p[0], unit(p[1]))).collect();
            gradient_opacity(&factors, &opacity, &mut notes)
        }
    };
    if clamped {
        notes.push("values outside [0, 1] were clamped to it (as VTK's mappers do)".into());
    }
    let tf = TransferFunction {
        space: TfSpace::Data,
        opacity,
        color,
        unit_distance: 1.0,
        gradient_opacity,
    };
    tf.validate().map_err(|e| e.to_string())?;
    // vtkVolumeProperty's defaults for what a node leaves out.
    let shading = PresetShading {
        enabled: flag(node, "shade", false)?,
        ambient: number(node, "ambient", 0.1, 0.0..=1.0)?,
        diffuse: number(node, "diffuse", 0.7, 0.0..=1.0)?,
        specular: number(node, "specular", 0.2, 0.0..=1.0)?,
        shininess: number(node, "specularPower", 10.0, 0.0..=128.0)?,
    };
    let interpolation = match node.attribute("interpolation").map(str::trim) {
        None | Some("0") => Interpolation::Nearest,
        Some("1") => Interpolation::Trilinear,
        Some(v) => {
            return Err(format!(
                "interpolation '{v}' is neither 0 (nearest) nor 1 (linear)"
            ))
        }
    };
    Ok(VolumePreset {
        tf,
        shading,
        interpolation,
        notes,
    })
}

/// Slicer's gradient opacity as voxcast's modulation: none when it is 1 everywhere (every
/// preset Slicer ships), a constant when it is constant, else its magnitudes rescaled on the
/// assumption of 1 mm voxels and a value range as wide as the scalar-opacity points.
fn gradient_opacity(
    factors: &[(f64, f64)],
    opacity: &[(f64, f64)],
    notes: &mut Vec<String>,
) -> Option<Vec<(f64, f64)>> {
    let first = factors[0].1;
    if factors.iter().all(|p| p.1 == first) {
        return (first != 1.0).then(|| vec![(0.0, first)]);
    }
    let span = opacity[opacity.len() - 1].0 - opacity[0].0;
    let span = if span > 0.0 { span } else { 1.0 };
    notes.push(format!(
        "gradient-opacity magnitudes converted from data units per mm to voxcast's normalized \
         units per voxel assuming 1 mm voxels and a value range of {span}"
    ));
    Some(factors.iter().map(|&(g, f)| (g / span, f)).collect())
}

/// Parses VTK's "N v1 … vN" string into points of `K` numbers (position first), checking
/// the count, the grouping and finiteness, and ordering them as VTK does: sorted by
/// position, a later point at the same position replacing the earlier one.
pub(super) fn points<const K: usize>(text: &str, attr: &str) -> Result<Vec<[f64; K]>, String> {
    let mut tokens = text.split_ascii_whitespace();
    let head = tokens.next().ok_or_else(|| format!("{attr} is empty"))?;
    let count: usize = head
        .parse()
        .map_err(|_| format!("{attr}: the count '{head}' is not a whole number"))?;
    if count == 0 || count % K != 0 {
        return Err(format!(
            "{attr}: {count} values do not make whole points of {K} numbers"
        ));
    }
    if count / K > MAX_POINTS {
        return Err(format!(
            "{attr}: {} points is over the limit of {MAX_POINTS}",
            count / K
        ));
    }
    let mut values = Vec::with_capacity(count);
    for t in tokens {
        if values.len() == count {
            return Err(format!("{attr} says {count} values but holds more"));
        }
        let v: f64 = t
            .parse()
            .map_err(|_| format!("{attr}: '{t}' is not a number"))?;
        if !v.is_finite() {
            return Err(format!("{attr}: '{t}' is not a finite number"));
        }
        values.push(v);
    }
    if values.len() != count {
        return Err(format!(
            "{attr} says {count} values but holds {}",
            values.len()
        ));
    }
    let mut pts: Vec<[f64; K]> = values
        .chunks_exact(K)
        .map(|c| std::array::from_fn(|i| c[i]))
        .collect();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]));
    // After the stable sort, equal positions keep file order: keep the last of each run.
    let mut out: Vec<[f64; K]> = Vec::with_capacity(pts.len());
    for p in pts {
        match out.last_mut() {
            Some(last) if last[0] == p[0] => *last = p,
            _ => out.push(p),
        }
    }
    Ok(out)
}

fn number(
    node: Node,
    attr: &str,
    default: f64,
    range: std::ops::RangeInclusive<f64>,
) -> Result<f64, String> {
    let Some(text) = node.attribute(attr) else {
        return Ok(default);
    };
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("{attr} '{text}' is not a number"))?;
    if !range.contains(&v) {
        return Err(format!(
            "{attr} {v} is outside [{}, {}]",
            range.start(),
            range.end()
        ));
    }
    Ok(v)
}

fn flag(node: Node, attr: &str, default: bool) -> Result<bool, String> {
    match node.attribute(attr).map(str::trim) {
        None => Ok(default),
        Some("1" | "true") => Ok(true),
        Some("0" | "false") => Ok(false),
        Some(v) => Err(format!("{attr} '{v}' is neither 0 nor 1")),
    }
}
