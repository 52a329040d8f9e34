//! The value × gradient-magnitude histogram the page's 2D transfer-function editor draws its
//! primitives over: computed once per viewer, on the first page that asks, and sent as a
//! grey PNG (log counts, row 0 the largest gradient) with its axes.

use std::sync::OnceLock;

use serde_json::json;
use voxcast::histogram2d::JointHistogram;
use voxcast::Volume;

/// Bins along the value axis.
const VALUE_BINS: usize = 256;
/// Bins along the gradient-magnitude axis.
const GRADIENT_BINS: usize = 128;

/// The histogram's header fields and PNG, made once.
#[derive(Default)]
pub struct JointHistogramCache(OnceLock<(serde_json::Value, Vec<u8>)>);

impl JointHistogramCache {
    /// The header (`value_range` in data units, `max_gradient` in data units per world
    /// unit, the volume's `min_spacing`, the image size) and the PNG, computed on first use.
    pub fn get(&self, volume: &Volume) -> &(serde_json::Value, Vec<u8>) {
        self.0.get_or_init(|| {
            let h = JointHistogram::of(volume, VALUE_BINS, GRADIENT_BINS);
            let png =
                crate::slices::encode_grey(VALUE_BINS as u32, GRADIENT_BINS as u32, &h.log_image());
            let spacing = volume.grid().spacing;
            let header = json!({
                "value_range": [h.values.min, h.values.max],
                "max_gradient": h.max_gradient,
                "min_spacing": spacing.iter().copied().fold(f64::INFINITY, f64::min),
                "width": VALUE_BINS, "height": GRADIENT_BINS,
            });
            (header, png)
        })
    }
}
