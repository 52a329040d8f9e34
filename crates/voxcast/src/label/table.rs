//! The resolved per-label table: every id's colour, opacity and whether its colour is the
//! transfer function's. Built once on the CPU side; the CPU integrator and the GPU shader read
//! the same values.

use glam::Vec4;

use super::map::LabelMap;
use super::spec::{LabelInterpolation, LabelMode, LabelsSpec};
use crate::error::Result;

/// Colours for ids without one, in turn from id 1 (distinct hues, after 3D Slicer's
/// generic anatomy colours).
pub const PALETTE: [[f64; 3]; 12] = [
    [0.50, 0.68, 0.50],
    [0.95, 0.84, 0.57],
    [0.69, 0.48, 0.39],
    [0.44, 0.72, 0.82],
    [0.86, 0.38, 0.32],
    [0.91, 0.71, 0.40],
    [0.56, 0.44, 0.75],
    [0.35, 0.52, 0.75],
    [0.86, 0.66, 0.78],
    [0.47, 0.79, 0.35],
    [0.98, 0.98, 0.88],
    [0.71, 0.36, 0.56],
];

/// Every id's style, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelTable {
    /// How the labels are drawn.
    pub mode: LabelMode,
    /// How the label between grid points is found.
    pub interpolation: LabelInterpolation,
    /// Per id: straight linear RGB and opacity (0 for a hidden label); ids past the end
    /// are hidden.
    pub styles: Vec<Vec4>,
    /// Per id: the colour is the transfer function's (`colorize` without a colour given).
    pub tf_colour: Vec<bool>,
    /// The segment length (voxels) the opacities hold for (`labels`, `outline`).
    pub unit_distance: f64,
}

impl LabelTable {
    /// The table of `spec` over the ids of `map` and of the spec's entries.
    pub fn new(spec: &LabelsSpec, map: &LabelMap) -> Result<LabelTable> {
        spec.validate()?;
        let entries = spec.entries_by_id()?;
        let top = entries
            .keys()
            .next_back()
            .copied()
            .unwrap_or(0)
            .max(map.max_id()) as usize;
        let mut styles = Vec::with_capacity(top + 1);
        let mut tf_colour = Vec::with_capacity(top + 1);
        for id in 0..=top {
            let entry = entries.get(&(id as u16));
            let pick = |f: &dyn Fn(&super::spec::LabelStyle) -> Option<f64>| {
                entry.and_then(|e| f(e)).or_else(|| {
                    // Label 0 (no structure) takes nothing from `default`.
                    (id != 0).then(|| f(&spec.default)).flatten()
                })
            };
            let visible = entry
                .and_then(|e| e.visible)
                .or_else(|| (id != 0).then_some(spec.default.visible).flatten())
                .unwrap_or(id != 0);
            let opacity = pick(&|s| s.opacity).unwrap_or(1.0);
            let colour = entry
                .and_then(|e| e.color)
                .or_else(|| (id != 0).then_some(spec.default.color).flatten());
            let from_tf = colour.is_none() && spec.mode == LabelMode::Colorize;
            let rgb = colour.unwrap_or_else(|| palette(id));
            let alpha = if visible { opacity } else { 0.0 };
            styles.push(Vec4::new(
                rgb[0] as f32,
                rgb[1] as f32,
                rgb[2] as f32,
                alpha as f32,
            ));
            tf_colour.push(from_tf);
        }
        Ok(LabelTable {
            mode: spec.mode,
            interpolation: spec.interpolation,
            styles,
            tf_colour,
            unit_distance: spec.unit_distance,
        })
    }

    /// Is id drawn (visible with opacity above 0)?
    #[inline(always)]
    pub fn visible(&self, id: usize) -> bool {
        self.styles.get(id).is_some_and(|s| s.w > 0.0)
    }

    /// Per id, visible or not (for occupancy).
    pub fn visibility(&self) -> Vec<bool> {
        (0..self.styles.len()).map(|i| self.visible(i)).collect()
    }

    /// Per id, the opacity-weighted colour of one step of `ratio` unit distances
    /// (α' = 1 − (1 − α)^ratio): what `labels` and `outline` composite.
    pub fn step_colours(&self, ratio: f32) -> Vec<Vec4> {
        self.styles
            .iter()
            .map(|s| {
                let a = 1.0 - (1.0 - s.w.clamp(0.0, 1.0)).powf(ratio);
                (s.truncate() * a).extend(a)
            })
            .collect()
    }
}

/// The palette colour of `id` (id 0 takes the first too; it is hidden by default).
pub fn palette(id: usize) -> [f64; 3] {
    PALETTE[id.saturating_sub(1) % PALETTE.len()]
}
