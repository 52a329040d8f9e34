//! A picture of the fitted histogram model: the histogram (grey bars), each basis function
//! weighted by its share (pure materials in their colour, mixtures dashed in the blend of
//! their two), and the model's total (black), on a logarithmic density axis so the low
//! plateaus of the mixtures show beside the pure peaks. Drawn with the engine's [`Image`].

use glam::Vec4;

use super::model::{MaterialModel, ValueBins};
use crate::image::Image;

/// Colours of materials 0, 1, 2, … in the plot (cycled).
const PALETTE: [[f32; 3]; 6] = [
    [0.12, 0.47, 0.71],
    [1.0, 0.5, 0.05],
    [0.17, 0.63, 0.17],
    [0.84, 0.15, 0.16],
    [0.58, 0.4, 0.74],
    [0.55, 0.34, 0.29],
];

/// Decades of density shown below the histogram's highest bar.
const DECADES: f64 = 5.0;

/// Draws `model` over `bins` into a `width` × `height` image (opaque, white background).
/// The x axis spans the occupied bins; the y axis is log10 density, `DECADES` decades.
pub fn plot(bins: &ValueBins, model: &MaterialModel, width: u32, height: u32) -> Image {
    let (w, h) = (width as usize, height as usize);
    let mut img = Image::new(width, height);
    img.pixels.fill(Vec4::ONE);
    let total = bins.total().max(1.0);
    let first = bins.counts.iter().position(|&c| c > 0.0).unwrap_or(0);
    let last = bins
        .counts
        .iter()
        .rposition(|&c| c > 0.0)
        .unwrap_or(bins.counts.len() - 1);
    let x0 = bins.start + first as f64 * bins.width;
    let x1 = bins.start + (last + 1) as f64 * bins.width;
    let density = |c: f64| c / (total * bins.width);
    let top = bins
        .counts
        .iter()
        .map(|&c| density(c))
        .fold(0.0, f64::max)
        .log10()
        + 0.2;
    let row = |d: f64| -> Option<usize> {
        if d <= 0.0 {
            return None;
        }
        let y = (top - d.log10()) / DECADES;
        (y < 1.0).then(|| ((y.max(0.0)) * (h - 1) as f64) as usize)
    };
    let value_at = |px: usize| x0 + (px as f64 + 0.5) / w as f64 * (x1 - x0);
    let mut set = |x: usize, y: usize, c: [f32; 3]| {
        if x < w && y < h {
            img.pixels[y * w + x] = Vec4::new(c[0], c[1], c[2], 1.0);
        }
    };
    // The histogram, one bar per column.
    for px in 0..w {
        let v = value_at(px);
        let b = (((v - bins.start) / bins.width) as usize).min(bins.counts.len() - 1);
        if let Some(y) = row(density(bins.counts[b])) {
            for yy in y..h {
                set(px, yy, [0.8, 0.8, 0.8]);
            }
        }
    }
    // Decade grid lines.
    for d in 0..DECADES as usize {
        let y = ((top.fract() + d as f64) / DECADES * (h - 1) as f64) as usize;
        for px in (0..w).step_by(4) {
            set(px, y, [0.6, 0.6, 0.6]);
        }
    }
    let comps = model.components();
    let mut curve = |f: &dyn Fn(f64) -> f64, colour: [f32; 3], dashed: bool| {
        let mut prev: Option<usize> = None;
        for px in 0..w {
            let y = row(f(value_at(px)));
            if let (Some(y), true) = (y, !dashed || (px / 6) % 2 == 0) {
                let (a, b) = match prev {
                    Some(p) => (p.min(y), p.max(y)),
                    None => (y, y),
                };
                for yy in a..=b {
                    set(px, yy, colour);
                    set(px, yy + 1, colour);
                }
            }
            prev = y;
        }
    };
    for (ci, (share, c)) in comps.iter().enumerate() {
        let k = ci / 2;
        let colour = if ci % 2 == 0 {
            PALETTE[k % PALETTE.len()]
        } else {
            let (a, b) = (PALETTE[k % PALETTE.len()], PALETTE[(k + 1) % PALETTE.len()]);
            [
                (a[0] + b[0]) / 2.0,
                (a[1] + b[1]) / 2.0,
                (a[2] + b[2]) / 2.0,
            ]
        };
        curve(&|v| share * c.density(v), colour, ci % 2 == 1);
    }
    curve(&|v| model.density(v), [0.0, 0.0, 0.0], false);
    img
}
