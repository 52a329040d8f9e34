//! Label maps (segmentations): one integer id per grid point, drawn with a colour, opacity
//! and visibility per label — the labels alone as coloured surfaces, the intensity coloured
//! by label (`colorize`), or the intensity with each label's boundary drawn (`outline`).
//!
//! Ids are never interpolated: [`classify`] finds the label at a point by nearest grid
//! point or by the largest interpolated indicator (smooth boundaries). [`spec`] is the
//! scene key, [`map`] the stored ids (u8/u16), [`table`] the resolved per-label styles that
//! the CPU integrator and the GPU shader both read, [`occupancy`] the skipping structure,
//! [`load`] how a scene's label map is read and attached to its volume.

pub mod classify;
pub mod load;
pub mod map;
pub mod occupancy;
pub mod spec;
pub mod table;

use std::sync::Arc;

use glam::{Vec3A, Vec4};

pub use classify::{classify, indicator_gradient, LabelSample};
pub use map::{LabelId, LabelIds, LabelMap};
pub use spec::{LabelInterpolation, LabelMode, LabelStyle, LabelsSpec};
pub use table::LabelTable;

use crate::error::{Error, Result};
use crate::scene::{Compositing, Mode, Scene};
use crate::transfer::{Classification, TfSpace, TransferFunction};
use crate::volume::Volume;

/// A renderer's labels, resolved: the map, its table, and the per-step colours.
#[derive(Clone, Debug)]
pub struct LabelState {
    /// The ids.
    pub map: Arc<LabelMap>,
    /// The styles.
    pub table: LabelTable,
    /// Per id, the opacity-weighted colour of one step (`labels`, `outline`).
    pub step_colours: Vec<Vec4>,
}

impl LabelState {
    /// The labels of `scene` on `volume`, or `None` when the scene has none. The volume must
    /// carry its label map ([`Scene::load_volume`] attaches it), unless the labels are the
    /// volume itself (no `labels.source`), whose u8/u16 voxels are then shared.
    pub fn resolve(scene: &Scene, volume: &Volume) -> Result<Option<LabelState>> {
        let Some(spec) = &scene.labels else {
            return Ok(None);
        };
        let map = match (volume.labels(), &spec.source) {
            (Some(m), _) => m.clone(),
            (None, None) => Arc::new(LabelMap::from_voxels(
                volume.data(),
                volume.grid().dims,
                "volume.source (the label map, as labels.source is absent)",
            )?),
            (None, Some(s)) => {
                return Err(Error::invalid(
                    "labels.source",
                    format!(
                        "'{s}' was not loaded with the volume (load it with Scene::load_volume)"
                    ),
                ))
            }
        };
        let table = LabelTable::new(spec, &map)?;
        let step_colours = table.step_colours((scene.render.step / table.unit_distance) as f32);
        Ok(Some(LabelState {
            map,
            table,
            step_colours,
        }))
    }

    /// Recomputes the per-step colours for a step of `step` voxels.
    pub fn restep(&mut self, step: f64) {
        self.step_colours = self
            .table
            .step_colours((step / self.table.unit_distance) as f32);
    }

    /// `intensity` (the transfer function's occupancy) combined with the labels' as the
    /// mode needs (see [`occupancy`]).
    pub fn occupancy(&self, intensity: crate::accel::Occupancy) -> crate::accel::Occupancy {
        let (_, masks) = occupancy::label_masks(&self.map, &self.table.visibility());
        occupancy::combine(intensity, &masks, self.table.mode)
    }

    /// The per-frame view the integrator reads.
    pub fn rays(&self, tf_ratio: f32, spacing: [f64; 3]) -> LabelRays<'_> {
        LabelRays {
            map: &self.map,
            table: &self.table,
            step_colours: &self.step_colours,
            tf_ratio,
            inv_spacing: Vec3A::new(
                (1.0 / spacing[0]) as f32,
                (1.0 / spacing[1]) as f32,
                (1.0 / spacing[2]) as f32,
            ),
        }
    }

    /// Bytes held beyond the ids (the tables).
    pub fn table_bytes(&self) -> usize {
        self.table.styles.len() * 17 + self.step_colours.len() * 16
    }
}

/// What an integrator needs of the labels for one frame.
#[derive(Clone, Copy, Debug)]
pub struct LabelRays<'a> {
    /// The ids.
    pub map: &'a LabelMap,
    /// The styles.
    pub table: &'a LabelTable,
    /// Per id, one step's opacity-weighted colour.
    pub step_colours: &'a [Vec4],
    /// Step ÷ the transfer function's unit distance (`colorize` corrects the product of the
    /// transfer function's and the label's opacity with it).
    pub tf_ratio: f32,
    /// 1 / spacing per axis: index-space indicator gradients into world ones.
    pub inv_spacing: Vec3A,
}

/// Checks the scene's `labels` and the render settings it needs.
pub(crate) fn validate_scene(scene: &Scene) -> Result<()> {
    let Some(spec) = &scene.labels else {
        return Ok(());
    };
    spec.validate()?;
    let r = &scene.render;
    if r.mode != Mode::Composite {
        return Err(Error::invalid(
            "labels",
            format!(
                "label maps render in composite mode, not render.mode {:?}",
                r.mode
            ),
        ));
    }
    if r.compositing != Compositing::FrontToBack {
        return Err(Error::invalid(
            "labels",
            "label maps composite front to back (render.compositing)",
        ));
    }
    if r.classification != Classification::Post {
        return Err(Error::invalid(
            "labels",
            "label maps classify each sample (render.classification post)",
        ));
    }
    Ok(())
}

impl Scene {
    /// The transfer function the renderer uses: the scene's, except that a `labels`-mode
    /// scene may leave `transfer_function` empty (the intensity is not drawn there) and a
    /// multi-channel scene uses its channel 0's.
    pub fn render_transfer_function(&self) -> Result<TransferFunction> {
        if let Some(first) = self.channels.as_ref().and_then(|c| c.first()) {
            return first.transfer_function.resolve_in(self.base_dir.as_deref());
        }
        let labels_alone = self
            .labels
            .as_ref()
            .is_some_and(|l| l.mode == LabelMode::Labels);
        if labels_alone && self.transfer_function == Default::default() {
            return Ok(TransferFunction {
                space: TfSpace::Normalized,
                opacity: vec![(0.0, 0.0), (1.0, 0.0)],
                color: vec![(0.0, [1.0; 3]), (1.0, [1.0; 3])],
                unit_distance: 1.0,
                gradient_opacity: None,
            });
        }
        self.resolve_transfer_function()
    }
}

#[cfg(test)]
mod tests;
