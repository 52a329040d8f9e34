//! The joint histogram of value × gradient magnitude [Kindlmann & Durkin 1998; Kniss,
//! Kindlmann & Hansen 2002]: where a volume's materials (blobs at low gradient) and the
//! boundaries between them (arches from one material's value to the other's) lie, the
//! plot a 2D transfer function's primitives are placed on.
//!
//! The gradient is the central difference at each grid point (one-sided on the volume's
//! faces), in data units per world unit, as the renderer's gradients are. One pass over the
//! voxels for the largest magnitude, one for the counts; nothing but the bins is allocated.

use glam::DVec3;

use crate::volume::{ValueRange, Volume, Voxel};
use crate::with_voxels;

/// Counts of (value, gradient magnitude) pairs in `values` × `gradients` equal bins.
#[derive(Clone, Debug, PartialEq)]
pub struct JointHistogram {
    /// The value range of the value axis (bin `i` starts at `min + i × width`).
    pub values: ValueRange,
    /// The largest gradient magnitude counted (the gradient axis covers `[0, max]`).
    pub max_gradient: f64,
    /// Bins along the value axis.
    pub value_bins: usize,
    /// Bins along the gradient axis.
    pub gradient_bins: usize,
    /// Counts, gradient-major: `counts[g * value_bins + v]`.
    pub counts: Vec<u64>,
}

/// Visits every grid point's value and gradient magnitude (grid points whose value or
/// neighbours are not finite are skipped).
fn each_point<T: Voxel>(
    v: &[T],
    dims: [usize; 3],
    spacing: DVec3,
    mut visit: impl FnMut(f64, f64),
) {
    let [nx, ny, nz] = dims;
    let at = |x: usize, y: usize, z: usize| v[x + nx * (y + ny * z)].to_f64();
    // Central where both neighbours exist, one-sided on a face, zero on a flat axis.
    let diff = |lo: f64, hi: f64, steps: usize, h: f64| {
        if steps == 0 {
            0.0
        } else {
            (hi - lo) / (steps as f64 * h)
        }
    };
    for z in 0..nz {
        let (z0, z1) = (z.saturating_sub(1), (z + 1).min(nz - 1));
        for y in 0..ny {
            let (y0, y1) = (y.saturating_sub(1), (y + 1).min(ny - 1));
            for x in 0..nx {
                let (x0, x1) = (x.saturating_sub(1), (x + 1).min(nx - 1));
                let value = at(x, y, z);
                let g = DVec3::new(
                    diff(at(x0, y, z), at(x1, y, z), x1 - x0, spacing.x),
                    diff(at(x, y0, z), at(x, y1, z), y1 - y0, spacing.y),
                    diff(at(x, y, z0), at(x, y, z1), z1 - z0, spacing.z),
                );
                let m = g.length();
                if value.is_finite() && m.is_finite() {
                    visit(value, m);
                }
            }
        }
    }
}

/// The largest central-difference gradient magnitude of `volume`'s grid points (data units
/// per world unit): the top of [`JointHistogram`]'s gradient axis.
pub fn largest_gradient(volume: &Volume) -> f64 {
    let grid = volume.grid();
    let spacing = DVec3::from(grid.spacing);
    let mut top = 0.0f64;
    with_voxels!(volume.data(), |v| each_point(
        v,
        grid.dims,
        spacing,
        |_, m| { top = top.max(m) }
    ));
    top
}

impl JointHistogram {
    /// The joint histogram of `volume` in `value_bins` × `gradient_bins` bins (each at
    /// least one) over its value range and `[0, largest gradient magnitude]`.
    pub fn of(volume: &Volume, value_bins: usize, gradient_bins: usize) -> JointHistogram {
        let (value_bins, gradient_bins) = (value_bins.max(1), gradient_bins.max(1));
        let grid = volume.grid();
        let spacing = DVec3::from(grid.spacing);
        let values = volume.range();
        let max_gradient = largest_gradient(volume);
        let mut counts = vec![0u64; value_bins * gradient_bins];
        let span = values.max - values.min;
        let v_scale = if span > 0.0 {
            value_bins as f64 / span
        } else {
            0.0
        };
        let g_scale = if max_gradient > 0.0 {
            gradient_bins as f64 / max_gradient
        } else {
            0.0
        };
        with_voxels!(volume.data(), |v| each_point(
            v,
            grid.dims,
            spacing,
            |x, m| {
                // `as usize` saturates below 0; the maxima land in the last bins.
                let i = (((x - values.min) * v_scale) as usize).min(value_bins - 1);
                let j = ((m * g_scale) as usize).min(gradient_bins - 1);
                counts[j * value_bins + i] += 1;
            }
        ));
        JointHistogram {
            values,
            max_gradient,
            value_bins,
            gradient_bins,
            counts,
        }
    }

    /// The plot as 8-bit grey levels, `value_bins` wide and `gradient_bins` high, row 0 the
    /// highest gradient: ln(1 + count) / ln(1 + largest count), so both the materials' peaks
    /// and the sparse boundary arches show.
    pub fn log_image(&self) -> Vec<u8> {
        let top = self.counts.iter().copied().max().unwrap_or(0);
        let norm = if top > 0 {
            255.0 / (top as f64).ln_1p()
        } else {
            0.0
        };
        let mut out = Vec::with_capacity(self.counts.len());
        for row in (0..self.gradient_bins).rev() {
            let counts = &self.counts[row * self.value_bins..(row + 1) * self.value_bins];
            out.extend(
                counts
                    .iter()
                    .map(|&c| ((c as f64).ln_1p() * norm).round().min(255.0) as u8),
            );
        }
        out
    }
}

impl JointHistogram {
    /// Writes [`JointHistogram::log_image`] as a greyscale PNG, atomically.
    pub fn write_png(&self, path: &std::path::Path) -> crate::Result<()> {
        let pixels = self.log_image();
        crate::image::write_atomically(path, |w| {
            let mut enc = png::Encoder::new(w, self.value_bins as u32, self.gradient_bins as u32);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(std::io::Error::other)?;
            writer
                .write_image_data(&pixels)
                .map_err(std::io::Error::other)?;
            writer.finish().map_err(std::io::Error::other)
        })
    }
}

impl JointHistogram {
    /// The plot with a 2D transfer function's table over it, as RGB: each bin's grey level
    /// blended towards the table's colour at the bin's centre, by its opacity relative to the
    /// table's largest (so that weak primitives still show where they lie).
    pub fn overlay_image(&self, table: &crate::transfer::Table2d) -> Vec<u8> {
        let grey = self.log_image();
        let top = table.entries().iter().map(|e| e.w).fold(0.0f32, f32::max);
        let scale = if top > 0.0 { 1.0 / top } else { 0.0 };
        let width = (self.values.max - self.values.min) / self.value_bins as f64;
        let height = self.max_gradient / self.gradient_bins as f64;
        let mut out = Vec::with_capacity(grey.len() * 3);
        for (k, &g) in grey.iter().enumerate() {
            let (i, row) = (k % self.value_bins, k / self.value_bins);
            let j = self.gradient_bins - 1 - row;
            let v = self.values.min + (i as f64 + 0.5) * width;
            let m = (j as f64 + 0.5) * height;
            let e = table.lookup(v as f32, m as f32);
            let a = (e.w * scale).min(1.0) * 0.75;
            let base = g as f32 / 255.0;
            for c in [e.x, e.y, e.z] {
                let colour = if e.w > 0.0 { c / e.w } else { 0.0 };
                let x = base * (1.0 - a) + colour * a;
                out.push((x * 255.0).round().clamp(0.0, 255.0) as u8);
            }
        }
        out
    }

    /// Writes [`JointHistogram::overlay_image`] as an RGB PNG, atomically.
    pub fn write_overlay_png(
        &self,
        path: &std::path::Path,
        table: &crate::transfer::Table2d,
    ) -> crate::Result<()> {
        let pixels = self.overlay_image(table);
        crate::image::write_atomically(path, |w| {
            let mut enc = png::Encoder::new(w, self.value_bins as u32, self.gradient_bins as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(std::io::Error::other)?;
            writer
                .write_image_data(&pixels)
                .map_err(std::io::Error::other)?;
            writer.finish().map_err(std::io::Error::other)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::Grid;

    /// A ramp along x: value = x · spacing, so every gradient is (1, 0, 0) in data units per
    /// world unit, inside and (one-sided) on the faces.
    #[test]
    fn a_ramp_has_one_gradient_magnitude_and_a_flat_value_histogram() {
        let dims = [16, 3, 2];
        let h = 0.5;
        let data: Vec<f32> = (0..16 * 3 * 2).map(|i| (i % 16) as f32 * h).collect();
        let grid = Grid::new(dims, [h as f64, 1.0, 2.0], [0.0; 3]).unwrap();
        let volume = Volume::from_vec(grid, data).unwrap();
        let j = JointHistogram::of(&volume, 16, 4);
        assert!((j.max_gradient - 1.0).abs() < 1e-12, "{}", j.max_gradient);
        // All in the top gradient bin (the maximum), six per value bin.
        let top = &j.counts[3 * 16..];
        assert!(top.iter().all(|&c| c == 6), "{top:?}");
        assert_eq!(j.counts.iter().sum::<u64>(), 16 * 6);
        let img = j.log_image();
        assert_eq!(img.len(), 64);
        assert!(img[..16].iter().all(|&p| p == 255));
        assert!(img[16..].iter().all(|&p| p == 0));
    }

    /// Two materials meeting at a plane: low-gradient blobs at both values, and the
    /// boundary's voxels at higher gradient between them.
    #[test]
    fn a_step_puts_materials_at_low_gradient_and_the_boundary_above() {
        let dims = [8, 4, 4];
        let data: Vec<f32> = (0..8 * 16)
            .map(|i| if i % 8 < 4 { 0.0 } else { 1.0 })
            .collect();
        let volume = Volume::from_vec(Grid::new(dims, [1.0; 3], [0.0; 3]).unwrap(), data).unwrap();
        let j = JointHistogram::of(&volume, 2, 2);
        // Values 0 and 1 at gradient 0: x = 0..2 and 5..7 (3 columns × 16 each side).
        assert_eq!(j.counts[0], 48);
        assert_eq!(j.counts[1], 48);
        // x = 3 (value 0) and x = 4 (value 1) have the central difference 1/2: the top bin.
        assert!((j.max_gradient - 0.5).abs() < 1e-12);
        assert_eq!((j.counts[2], j.counts[3]), (16, 16));
    }

    /// The overlay tints the bins under a primitive with its colour and leaves the rest grey.
    #[test]
    fn the_overlay_tints_the_bins_under_a_primitive() {
        use crate::transfer::{Table2d, TfSpace, TransferFunction, TwoDSpec};
        let dims = [8, 4, 4];
        let data: Vec<f32> = (0..8 * 16).map(|i| (i % 8) as f32).collect();
        let volume = Volume::from_vec(Grid::new(dims, [1.0; 3], [0.0; 3]).unwrap(), data).unwrap();
        let j = JointHistogram::of(&volume, 8, 4);
        let spec: TwoDSpec = serde_json::from_str(
            r#"{"gradient_range": [0, 1], "primitives": [{"kind": "box", "value": [5, 7],
                "color": [1, 0, 0], "opacity": 0.5}]}"#,
        )
        .unwrap();
        let tf = TransferFunction {
            space: TfSpace::Data,
            opacity: vec![(0.0, 0.0)],
            color: vec![(0.0, [1.0; 3])],
            unit_distance: 1.0,
            gradient_opacity: None,
        };
        let table = Table2d::new(&spec, &tf, volume.range(), 1.0, 1.0, || unreachable!());
        let rgb = j.overlay_image(&table);
        let grey = j.log_image();
        assert_eq!(rgb.len(), grey.len() * 3);
        for (k, &g) in grey.iter().enumerate() {
            let px = &rgb[3 * k..3 * k + 3];
            if k % 8 >= 6 {
                assert!(px[0] > px[1] && px[1] == px[2], "bin {k}: {px:?}");
            } else if k % 8 <= 3 {
                assert_eq!(px, [g, g, g], "bin {k}");
            }
        }
    }
}
