//! The classification tables a renderer builds from its scene and transfer function: the
//! one-step and display LUTs, pre-integration, gradient opacity and the 2D table.

use crate::integrate::GradientOpacity;
use crate::scene::{Mode, Scene};
use crate::transfer::{Classification, Lut, PreIntegrated, Table2d, TransferFunction};
use crate::volume::Volume;

/// The classification tables for a scene: one-step LUT, display LUT, pre-integration,
/// gradient opacity.
pub(super) fn tables(
    scene: &Scene,
    volume: &Volume,
    tf: &TransferFunction,
) -> (Lut, Lut, Option<PreIntegrated>, Option<GradientOpacity>) {
    let r = &scene.render;
    let range = volume.range();
    // Opacity holds per unit_distance voxels; a step of `step` voxels takes α' = 1 − (1 − α)^ratio.
    let ratio = (r.step / tf.unit_distance) as f32;
    let lut = Lut::new(tf, range, ratio);
    let display_lut = Lut::new(tf, range, 1.0);
    let preintegrated = (r.mode == Mode::Composite
        && r.classification == Classification::Preintegrated)
        .then(|| PreIntegrated::new(tf, range, ratio));
    let gradient_opacity = tf.gradient_opacity.as_ref().map(|points| {
        let max = points.last().map_or(1.0, |p| p.0);
        let h = volume.grid().voxel_length();
        GradientOpacity::new(|m| tf.gradient_factor(m), max, (h / range.span()) as f32)
    });
    (lut, display_lut, preintegrated, gradient_opacity)
}

/// The 2D transfer function's table and its value-axis projection, when the scene has one
/// (at the one-step ratio of [`tables`]).
pub(super) fn two_d_tables(
    scene: &Scene,
    volume: &Volume,
    tf: &TransferFunction,
) -> Option<(Table2d, Lut)> {
    let spec = scene.transfer_function.two_d.as_ref()?;
    let range = volume.range();
    let ratio = (scene.render.step / tf.unit_distance) as f32;
    let h = volume.grid().voxel_length();
    let table = Table2d::new(spec, tf, range, h, ratio, || {
        crate::histogram2d::largest_gradient(volume)
    });
    let projection = table.projection(range);
    Some((table, projection))
}
