//! What a renderer holds beyond its volume, structure by structure (what `bench` reports and
//! the viewer's status line shows).

use super::Renderer;
use crate::accel::{DepthBounds, ParcBoxes};

impl Renderer {
    /// Bytes held beyond the volume itself: the sum of [`Renderer::memory`].
    pub fn extra_bytes(&self) -> usize {
        self.memory().iter().map(|m| m.1).sum()
    }

    /// Bytes held beyond the volume, per structure (zero for those not built):
    /// `coefficients` (tricubic prefilter), `tables` (classification, pre-integration,
    /// gradient opacity), `macrocells`, `occupancy`, `distances` (proximity clouds),
    /// `parc_boxes` (surface blocks) and `parc_buffers` (the two per-pixel depth buffers,
    /// allocated per frame), `pyramid` (mean/min/max levels) and `pyramid_class` (per-cell
    /// max α and RGBα range), and `channels` (the voxels of a multi-channel volume's channels
    /// 1..). The first five after `tables` and the PARC ones are the lossless structures.
    pub fn memory(&self) -> Vec<(&'static str, usize)> {
        let (cells, occupancy, distances) = self.skipping.as_ref().map_or((0, 0, 0), |(c, o)| {
            (
                c.bytes(),
                o.flags.len() + o.masks.len() + o.cell_mask.as_ref().map_or(0, |m| m.bytes()),
                o.distances.len(),
            )
        });
        let tables = (self.lut.len() + self.display_lut.len()) * 16
            + self.preintegrated.as_ref().map_or(0, |_| 256 * 256 * 16)
            + self.gradient_opacity.as_ref().map_or(0, |_| 1024 * 4)
            + self.labels.as_ref().map_or(0, |l| l.table_bytes())
            + self.channels.as_ref().map_or(0, |c| c.table_bytes())
            + self
                .two_d
                .as_ref()
                .map_or(0, |t| t.0.bytes() + t.1.len() * 16);
        let (w, h) = (self.camera.width as usize, self.camera.height as usize);
        vec![
            (
                "coefficients",
                self.coefficients.as_ref().map_or(0, |c| c.len() * 4),
            ),
            ("tables", tables),
            (
                "macrocells",
                cells
                    + self.extremes.as_ref().map_or(0, |e| e.0.bytes())
                    + self.channels.as_ref().map_or(0, |c| c.cell_bytes()),
            ),
            (
                "extreme_bounds",
                self.extremes.as_ref().map_or(0, |e| e.1.bytes()),
            ),
            ("occupancy", occupancy),
            ("distances", distances),
            ("parc_boxes", self.parc.as_ref().map_or(0, ParcBoxes::bytes)),
            (
                "parc_buffers",
                self.parc
                    .as_ref()
                    .map_or(0, |_| DepthBounds::bytes_for(w as u32, h as u32)),
            ),
            ("pyramid", self.pyramid.as_ref().map_or(0, |p| p.0.bytes())),
            (
                "pyramid_class",
                self.pyramid.as_ref().map_or(0, |p| p.1.bytes()),
            ),
            (
                "channels",
                self.channels.as_ref().map_or(0, |c| c.voxel_bytes()),
            ),
        ]
    }
}
