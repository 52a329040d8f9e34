//! Reconstruction: the continuous field between grid points (paper §2.2), and its gradient.
//!
//! Positions are continuous grid indices (x = i, y = j, z = k); a position outside the grid
//! is clamped onto it. Every filter is a [`Field`], monomorphized into the integrators, so the
//! inner loop has no dynamic dispatch.

mod cubic;
mod nearest;
mod prefilter;
mod trilinear;

use glam::{Vec3, Vec4};
use serde::{Deserialize, Serialize};

pub use cubic::{BSplineKernel, CatmullRomKernel, Cubic, CubicKernel};
pub use nearest::Nearest;
pub use prefilter::{prefilter_bspline, prefilter_line};
pub use trilinear::Trilinear;

/// The reconstruction filter, as named in scenes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Interpolation {
    /// Nearest neighbour (eq. 6).
    Nearest,
    /// Trilinear: seven linear interpolations (eqs. 7–9).
    Trilinear,
    /// The interpolating cubic B-spline: the volume prefiltered once, then B-spline evaluation.
    Tricubic,
    /// The Catmull-Rom cubic (interpolating, C¹).
    CatmullRom,
    /// The approximating cubic B-spline on the raw values (C², blurs).
    Bspline,
}

impl Interpolation {
    /// Every filter, in the order of the docs.
    pub const ALL: [Interpolation; 5] =
        [Interpolation::Nearest, Interpolation::Trilinear, Interpolation::Tricubic, Interpolation::CatmullRom, Interpolation::Bspline];

    /// The scene name of the filter.
    pub fn name(self) -> &'static str {
        match self {
            Interpolation::Nearest => "nearest",
            Interpolation::Trilinear => "trilinear",
            Interpolation::Tricubic => "tricubic",
            Interpolation::CatmullRom => "catmull-rom",
            Interpolation::Bspline => "bspline",
        }
    }

    /// Half-width of the filter's support in voxels beyond the cell (0 for nearest and
    /// trilinear, 1 for the cubics): what a min/max block must cover to bound the field.
    pub fn footprint(self) -> usize {
        match self {
            Interpolation::Nearest | Interpolation::Trilinear => 0,
            _ => 1,
        }
    }
}

/// A reconstructed scalar field over a grid, addressed in continuous index coordinates.
pub trait Field: Sync {
    /// Grid points per axis.
    fn dims(&self) -> [usize; 3];

    /// The reconstructed value at `p`.
    fn value(&self, p: Vec3) -> f32;

    /// Pre-classification: `classify` maps a grid value to opacity-weighted colour
    /// (Rα, Gα, Bα, α); the result is this filter's interpolation of those grid colours.
    fn classified<C: Fn(f32) -> Vec4>(&self, p: Vec3, classify: &C) -> Vec4;

    /// The gradient ∇f at `p` by central differences of the reconstruction one voxel either
    /// side (eq. 10 up to its sign), per world unit: component a is divided by 2·spacing[a].
    /// For trilinear reconstruction this equals the trilinear interpolation of eq. 10 at the
    /// grid points. The shading normal is −∇f (eq. 10's orientation).
    #[inline]
    fn gradient(&self, p: Vec3, inv_two_spacing: Vec3) -> Vec3 {
        let gx = self.value(p + Vec3::X) - self.value(p - Vec3::X);
        let gy = self.value(p + Vec3::Y) - self.value(p - Vec3::Y);
        let gz = self.value(p + Vec3::Z) - self.value(p - Vec3::Z);
        Vec3::new(gx, gy, gz) * inv_two_spacing
    }
}

/// Splits a continuous coordinate into a cell index `i` in `[0, n − 2]` and a fraction in
/// `[0, 1]`, clamping onto the grid (NaN lands on 0).
#[inline(always)]
pub(crate) fn cell(x: f32, n: usize) -> (usize, f32) {
    let max = (n - 1) as f32;
    let x = x.clamp(0.0, max);
    let x = if x.is_nan() { 0.0 } else { x };
    let i = (x as usize).min(n - 2);
    (i, x - i as f32)
}

#[cfg(test)]
mod tests;
