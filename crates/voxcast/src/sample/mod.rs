//! Reconstruction: the continuous field between grid points (paper §2.2), and its gradient.
//!
//! Positions are continuous grid indices (x = i, y = j, z = k); a position outside the grid
//! is clamped onto it. Every filter is a [`Field`], monomorphized into the integrators, so the
//! inner loop has no dynamic dispatch.

mod cubic;
mod nearest;
mod prefilter;
mod simd;
mod trilinear;

use glam::{Vec3A, Vec4};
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
    pub const ALL: [Interpolation; 5] = [
        Interpolation::Nearest,
        Interpolation::Trilinear,
        Interpolation::Tricubic,
        Interpolation::CatmullRom,
        Interpolation::Bspline,
    ];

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
    fn value(&self, p: Vec3A) -> f32;

    /// Pre-classification: `classify` maps a grid value to opacity-weighted colour
    /// (Rα, Gα, Bα, α); the result is this filter's interpolation of those grid colours.
    fn classified<C: Fn(f32) -> Vec4>(&self, p: Vec3A, classify: &C) -> Vec4;

    /// The values at the lattice positions `base + delta·(k + i)`, of which the first `n`
    /// (1 ≤ n ≤ 8) are wanted; the others may hold anything. Each wanted value is bit for
    /// bit `value(base + delta·(k + i))`: a filter may compute all eight at once (trilinear
    /// does, with AVX2), and positions past the ray are clamped onto the grid like any other.
    #[inline]
    fn values8(&self, base: Vec3A, delta: Vec3A, k: f32, n: usize) -> [f32; 8] {
        let mut out = [0.0; 8];
        for (i, v) in out.iter_mut().enumerate().take(n) {
            *v = self.value(base + delta * (k + i as f32));
        }
        out
    }

    /// Does [`Field::values_lanes`] reconstruct eight positions in one vector pass here
    /// (trilinear with AVX2)? Integrators that trace eight rays at once ask.
    fn vector_lanes(&self) -> bool {
        false
    }

    /// The values at eight positions (lane i of `p[a]` is coordinate a of position i), each
    /// bit for bit `value` there. By default one at a time.
    ///
    /// # Safety
    /// The CPU must have AVX2; a filter that answers `vector_lanes` may ask more of it.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn values_lanes(&self, p: [std::arch::x86_64::__m256; 3]) -> std::arch::x86_64::__m256 {
        let v = lane_positions(p).map(|q| self.value(q));
        std::arch::x86_64::_mm256_loadu_ps(v.as_ptr())
    }

    /// The gradients ([`Field::gradient`]) at the positions of the lanes set in `want`
    /// (lane i of `p[a]` is coordinate a of position i), each bit for bit `gradient` there;
    /// zero in the other lanes. By default one at a time.
    ///
    /// # Safety
    /// The CPU must have AVX2; a filter that answers `vector_lanes` may ask more of it.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn gradient_lanes(
        &self,
        p: [std::arch::x86_64::__m256; 3],
        want: u32,
        inv_two_spacing: Vec3A,
    ) -> [std::arch::x86_64::__m256; 3] {
        let zero = std::arch::x86_64::_mm256_setzero_ps();
        gradients_where(self, p, want, inv_two_spacing, [zero; 3])
    }

    /// The values at eight positions (as [`Field::values_lanes`]) with what the filter keeps
    /// of their reconstruction for [`Field::sample_gradients`] (trilinear: the cells and their
    /// corners, so the gradient gathers only the stencil beyond them).
    ///
    /// # Safety
    /// The CPU must have AVX2; a filter that answers `vector_lanes` may ask more of it.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn sample_lanes(&self, p: [std::arch::x86_64::__m256; 3]) -> LaneSample {
        LaneSample::new(p, self.values_lanes(p))
    }

    /// The gradients at a [`LaneSample`]'s positions for the lanes set in `want`, as
    /// [`Field::gradient_lanes`] there (zero in the other lanes).
    ///
    /// # Safety
    /// As [`Field::sample_lanes`], and `sample` must come from this field's `sample_lanes`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn sample_gradients(
        &self,
        sample: &LaneSample,
        want: u32,
        inv_two_spacing: Vec3A,
    ) -> [std::arch::x86_64::__m256; 3] {
        self.gradient_lanes(sample.positions, want, inv_two_spacing)
    }

    /// The gradient ∇f at `p` by central differences of the reconstruction one voxel either
    /// side (eq. 10 up to its sign), per world unit: component a is divided by 2·spacing[a].
    /// For trilinear reconstruction this equals the trilinear interpolation of eq. 10 at the
    /// grid points. The shading normal is −∇f (eq. 10's orientation).
    #[inline]
    fn gradient(&self, p: Vec3A, inv_two_spacing: Vec3A) -> Vec3A {
        let gx = self.value(p + Vec3A::X) - self.value(p - Vec3A::X);
        let gy = self.value(p + Vec3A::Y) - self.value(p - Vec3A::Y);
        let gz = self.value(p + Vec3A::Z) - self.value(p - Vec3A::Z);
        Vec3A::new(gx, gy, gz) * inv_two_spacing
    }
}

/// Eight positions' reconstruction between their values and their gradients
/// ([`Field::sample_lanes`], [`Field::sample_gradients`]).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub struct LaneSample {
    /// The positions (lane i of `positions[a]` is coordinate a of position i).
    pub positions: [std::arch::x86_64::__m256; 3],
    /// The reconstructed values.
    pub values: std::arch::x86_64::__m256,
    /// Trilinear's cells and corners, handed on to its gradient.
    cells: Option<simd::LaneCells>,
}

#[cfg(target_arch = "x86_64")]
impl LaneSample {
    /// Values at positions with nothing kept for a gradient (which then starts afresh).
    pub fn new(
        positions: [std::arch::x86_64::__m256; 3],
        values: std::arch::x86_64::__m256,
    ) -> Self {
        LaneSample {
            positions,
            values,
            cells: None,
        }
    }
}

/// Splits a continuous coordinate into a cell index `i` in `[0, n − 2]` and a fraction in
/// `[0, 1]`, clamping onto the grid (NaN lands on 0).
#[inline(always)]
pub(crate) fn cell(x: f32, n: usize) -> (usize, f32) {
    // max/min (not clamp) so that NaN lands on 0 instead of propagating.
    let x = x.max(0.0).min((n - 1) as f32);
    // SAFETY: x is finite and in [0, n − 1] here, so the truncation is defined; the plain
    // `as` cast would add saturation branches to the hottest line of the renderer.
    let i = (unsafe { x.to_int_unchecked::<u32>() } as usize).min(n - 2);
    (i, x - i as f32)
}

/// The cells of three coordinates at once: `limit` holds n − 1 per axis, nudged down by a
/// few ulps so that the integer part never exceeds n − 2 (the fraction is then ≈1 at the
/// last grid point, which interpolates to its value to 1e-7 relative).
#[inline(always)]
pub(crate) fn cells(p: Vec3A, limit: Vec3A) -> ([u32; 3], Vec3A) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86_64. _mm_max_ps(p, 0) returns 0 for a NaN lane, so every
        // lane is finite and in [0, limit] before the truncating conversion.
        unsafe {
            let q = _mm_min_ps(_mm_max_ps(p.into(), _mm_setzero_ps()), limit.into());
            let i = _mm_cvttps_epi32(q);
            let f = _mm_sub_ps(q, _mm_cvtepi32_ps(i));
            let mut out = [0u32; 4];
            _mm_storeu_si128(out.as_mut_ptr() as *mut __m128i, i);
            ([out[0], out[1], out[2]], Vec3A::from(f))
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let q = p.max(Vec3A::ZERO).min(limit);
        let q = Vec3A::select(q.cmpeq(q), q, Vec3A::ZERO);
        let i = [q.x as u32, q.y as u32, q.z as u32];
        (i, q - Vec3A::new(i[0] as f32, i[1] as f32, i[2] as f32))
    }
}

/// `x` clamped to `[lo, hi]` in two instructions; a NaN `x` gives `lo`. (`f32::max`/`min`
/// add a NaN test and a blend per call, which shows in the inner loop.)
#[inline(always)]
pub fn clamp_fast(x: f32, lo: f32, hi: f32) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE is part of x86_64; _mm_max_ss(x, lo) returns lo when x is NaN.
        unsafe {
            _mm_cvtss_f32(_mm_min_ss(
                _mm_max_ss(_mm_set_ss(x), _mm_set_ss(lo)),
                _mm_set_ss(hi),
            ))
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        x.max(lo).min(hi)
    }
}

/// The eight positions held in the lanes of `p` (lane i of `p[a]` is coordinate a of
/// position i).
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn lane_positions(p: [std::arch::x86_64::__m256; 3]) -> [Vec3A; 8] {
    let mut axes = [[0.0f32; 8]; 3];
    for (lanes, v) in axes.iter_mut().zip(p) {
        std::arch::x86_64::_mm256_storeu_ps(lanes.as_mut_ptr(), v);
    }
    std::array::from_fn(|i| Vec3A::new(axes[0][i], axes[1][i], axes[2][i]))
}

/// `gradients` with lane i replaced by `field.gradient` at lane i's position for each bit i
/// of `lanes` (the one-at-a-time path of [`Field::gradient_lanes`]).
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn gradients_where<F: Field + ?Sized>(
    field: &F,
    p: [std::arch::x86_64::__m256; 3],
    lanes: u32,
    inv_two_spacing: Vec3A,
    gradients: [std::arch::x86_64::__m256; 3],
) -> [std::arch::x86_64::__m256; 3] {
    use std::arch::x86_64::*;
    let at = lane_positions(p);
    let mut g = [[0.0f32; 8]; 3];
    for (axis, v) in g.iter_mut().zip(gradients) {
        _mm256_storeu_ps(axis.as_mut_ptr(), v);
    }
    for i in (0..8).filter(|i| lanes >> i & 1 != 0) {
        let gi = field.gradient(at[i], inv_two_spacing);
        (g[0][i], g[1][i], g[2][i]) = (gi.x, gi.y, gi.z);
    }
    g.map(|axis| _mm256_loadu_ps(axis.as_ptr()))
}

/// Eight-lane AVX2 code may run: the CPU has AVX2 and `VOXCAST_SIMD=off` is not set.
pub(crate) fn simd_enabled() -> bool {
    simd::detected() && simd::enabled()
}

/// The `limit` argument of [`cells`] for a grid of `dims`.
pub(crate) fn cell_limit(dims: [usize; 3]) -> Vec3A {
    let l = |n: usize| {
        let top = (n - 1) as f32;
        // The largest f32 below n − 1 whose truncation is n − 2.
        f32::from_bits(top.to_bits() - 1).max((n - 2) as f32)
    };
    Vec3A::new(l(dims[0]), l(dims[1]), l(dims[2]))
}

#[cfg(test)]
mod tests;
