//! Trilinear reconstruction: linear in x, then y, then z (eqs. 7–9).

use glam::{Vec3A, Vec4, Vec4Swizzles};

use super::{cell_limit, cells, Field};
use crate::volume::Voxel;

/// Trilinear interpolation of the eight grid points around a position.
pub struct Trilinear<'a, T: Voxel> {
    data: &'a [T],
    dims: [usize; 3],
    stride_y: usize,
    stride_z: usize,
    limit: Vec3A,
    /// Eight samples at a time through AVX2 (decided once, at construction).
    simd: bool,
}

impl<'a, T: Voxel> Trilinear<'a, T> {
    /// A trilinear field over `data` (x fastest). Every axis needs at least two points.
    pub fn new(data: &'a [T], dims: [usize; 3]) -> Self {
        assert_eq!(
            data.len(),
            dims[0] * dims[1] * dims[2],
            "voxel count does not match dims"
        );
        assert!(
            dims.iter().all(|&n| n >= 2),
            "trilinear needs two grid points per axis"
        );
        Trilinear {
            data,
            dims,
            stride_y: dims[0],
            stride_z: dims[0] * dims[1],
            limit: cell_limit(dims),
            simd: super::simd::supported::<T>(data.len()),
        }
    }

    /// The same field with the vector path off: what a CPU without AVX2 computes (for tests
    /// that compare the two).
    pub fn scalar(mut self) -> Self {
        self.simd = false;
        self
    }

    /// The grid as the vector kernels read it.
    fn grid(&self) -> super::simd::Grid<'_, T> {
        super::simd::Grid {
            data: self.data,
            stride_y: self.stride_y,
            stride_z: self.stride_z,
            limit: self.limit,
        }
    }

    /// [`Field::gradient_lanes`] at `cells` (found by `lane_cells` at `p`): interior cells
    /// from the vector stencil, cells at the border as [`Trilinear::border_gradients`].
    ///
    /// # Safety
    /// The CPU must have AVX2, `simd` must hold, and `cells` must be `lane_cells` of this
    /// grid at `p`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn cell_gradients(
        &self,
        grid: &super::simd::Grid<'_, T>,
        cells: &super::simd::LaneCells,
        p: [std::arch::x86_64::__m256; 3],
        want: u32,
        inv_two_spacing: Vec3A,
    ) -> [std::arch::x86_64::__m256; 3] {
        use std::arch::x86_64::*;
        let (g, done) = super::simd::gradient_lanes(grid, cells, want, self.dims);
        let scale = |v: __m256, s: f32| _mm256_mul_ps(v, _mm256_set1_ps(s));
        let g = [
            scale(g[0], inv_two_spacing.x),
            scale(g[1], inv_two_spacing.y),
            scale(g[2], inv_two_spacing.z),
        ];
        match want & !done {
            0 => g,
            border => self.border_gradients(grid, p, border, inv_two_spacing, g),
        }
    }

    /// `g` with lane i replaced, for each bit i of `lanes`, by what [`Field::gradient`] gives
    /// at a cell touching the border: the central differences of the reconstructed field one
    /// voxel either side (positions clamped onto the grid). A lane's six positions share one
    /// eight-lane reconstruction, bit for bit [`Field::value`] at each, and the whole stays in
    /// registers (scalar stores read back as vectors would stall on store forwarding).
    ///
    /// # Safety
    /// The CPU must have AVX2 and `simd` must hold; `grid` must be this field's.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn border_gradients(
        &self,
        grid: &super::simd::Grid<'_, T>,
        p: [std::arch::x86_64::__m256; 3],
        lanes: u32,
        inv_two_spacing: Vec3A,
        mut g: [std::arch::x86_64::__m256; 3],
    ) -> [std::arch::x86_64::__m256; 3] {
        use std::arch::x86_64::*;
        // Lanes 2a and 2a + 1 of the reconstruction: p + e_a and p − e_a, formed as the scalar
        // gradient forms them (every coordinate plus or minus e_a's, 0 off axis a).
        let step = |axis: usize| {
            let one = |lane: usize| if lane / 2 == axis { 1.0 } else { 0.0 };
            _mm256_setr_ps(one(0), one(1), one(2), one(3), one(4), one(5), 0.0, 0.0)
        };
        let steps = [step(0), step(1), step(2)];
        // Even lanes add the step, odd lanes subtract it (blend mask: bits of the odd lanes).
        const MINUS: i32 = 0b1010_1010;
        // Lane 2a holds axis a's difference after this; scaled as `Vec3A * inv_two_spacing`.
        let scale = _mm256_setr_ps(
            inv_two_spacing.x,
            1.0,
            inv_two_spacing.y,
            1.0,
            inv_two_spacing.z,
            1.0,
            1.0,
            1.0,
        );
        let next = _mm256_setr_epi32(1, 0, 3, 2, 5, 4, 7, 6);
        for i in (0..8).filter(|i| lanes >> i & 1 != 0) {
            let lane = _mm256_set1_epi32(i);
            let q: [__m256; 3] = std::array::from_fn(|a| {
                let c = _mm256_permutevar8x32_ps(p[a], lane);
                _mm256_blend_ps::<MINUS>(_mm256_add_ps(c, steps[a]), _mm256_sub_ps(c, steps[a]))
            });
            let v = super::simd::trilinear_lanes(grid, q);
            let d = _mm256_mul_ps(_mm256_sub_ps(v, _mm256_permutevar8x32_ps(v, next)), scale);
            let here = _mm256_castsi256_ps(_mm256_cmpeq_epi32(
                _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
                lane,
            ));
            for (a, axis) in g.iter_mut().enumerate() {
                let component = _mm256_permutevar8x32_ps(d, _mm256_set1_epi32(2 * a as i32));
                *axis = _mm256_blendv_ps(*axis, component, here);
            }
        }
        g
    }

    /// Base index of the cell and the fractions within it.
    #[inline(always)]
    fn locate(&self, p: Vec3A) -> (usize, Vec3A) {
        let ([i, j, k], f) = cells(p, self.limit);
        (
            i as usize + self.stride_y * j as usize + self.stride_z * k as usize,
            f,
        )
    }

    /// The eight corner values of the cell at `base`.
    #[inline(always)]
    fn corners(&self, base: usize) -> [f32; 8] {
        let (sy, sz) = (self.stride_y, self.stride_z);
        debug_assert!(base + 1 + sy + sz < self.data.len());
        // SAFETY: `cells` keeps i ≤ nx − 2, j ≤ ny − 2, k ≤ nz − 2, so base + 1 + sy + sz is at
        // most the last index of `data`, whose length `new` checked against dims.
        unsafe {
            let d = self.data;
            let g = |o: usize| d.get_unchecked(base + o).to_f32();
            [
                g(0),
                g(1),
                g(sy),
                g(sy + 1),
                g(sz),
                g(sz + 1),
                g(sz + sy),
                g(sz + sy + 1),
            ]
        }
    }
}

/// Trilinear interpolation of a cell's eight corner values (x fastest, then y, then z) at
/// fractions `f`: z first on four lanes (the (x, y) corners of the two planes), then y, then
/// x — the seven lerps of eqs. 7–9, three of them vector-wide.
#[inline(always)]
fn blend(c: [f32; 8], f: Vec3A) -> f32 {
    let lo = Vec4::new(c[0], c[1], c[2], c[3]);
    let hi = Vec4::new(c[4], c[5], c[6], c[7]);
    blend_halves(lo, hi, f)
}

/// [`blend`] with the corners given as the k plane (`lo`) and the k + 1 plane (`hi`).
#[inline(always)]
fn blend_halves(lo: Vec4, hi: Vec4, f: Vec3A) -> f32 {
    let m = lo + (hi - lo) * f.z;
    let (a, b) = (m.xy(), m.zw());
    let n = a + (b - a) * f.y;
    n.x + (n.y - n.x) * f.x
}

impl<T: Voxel> Field for Trilinear<'_, T> {
    fn dims(&self) -> [usize; 3] {
        self.dims
    }

    #[inline(always)]
    fn value(&self, p: Vec3A) -> f32 {
        let (base, f) = self.locate(p);
        blend(self.corners(base), f)
    }

    /// Eq. 10 at the eight corners of the cell, interpolated trilinearly: the same value as
    /// the default's six shifted reconstructions (a one-voxel shift keeps the weights), from
    /// 32 voxel reads and one cell lookup instead of 48 reads and six. Cells touching the
    /// border take the default, which clamps.
    #[inline]
    fn gradient(&self, p: Vec3A, inv_two_spacing: Vec3A) -> Vec3A {
        let ([i, j, k], f) = cells(p, self.limit);
        let interior = |c: u32, n: usize| c >= 1 && (c as usize) + 2 < n;
        if !(interior(i, self.dims[0]) && interior(j, self.dims[1]) && interior(k, self.dims[2])) {
            let g = |a: Vec3A| self.value(p + a) - self.value(p - a);
            return Vec3A::new(g(Vec3A::X), g(Vec3A::Y), g(Vec3A::Z)) * inv_two_spacing;
        }
        #[cfg(target_arch = "x86_64")]
        {
            let base = i as usize + self.stride_y * j as usize + self.stride_z * k as usize;
            // SAFETY: the cell is interior on every axis (checked above) and the strides are
            // this grid's, whose length `new` checked against dims.
            let [x, y, z] = unsafe {
                super::simd::corner_differences(self.data, base, self.stride_y, self.stride_z)
            };
            let g = |(lo, hi)| blend_halves(lo, hi, f);
            Vec3A::new(g(x), g(y), g(z)) * inv_two_spacing
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let (sy, sz) = (self.stride_y as isize, self.stride_z as isize);
            let base =
                (i as usize + self.stride_y * j as usize + self.stride_z * k as usize) as isize;
            let d = self.data;
            // SAFETY: the cell is interior (1 ≤ i ≤ n − 3 per axis), so every offset below, at most
            // one voxel outside the cell's corners, stays inside the grid.
            let v = |o: isize| unsafe { d.get_unchecked((base + o) as usize).to_f32() };
            let corners = [0, 1, sy, sy + 1, sz, sz + 1, sz + sy, sz + sy + 1];
            let diff = |axis: isize| corners.map(|c| v(c + axis) - v(c - axis));
            let (gx, gy, gz) = (diff(1), diff(sy), diff(sz));
            Vec3A::new(blend(gx, f), blend(gy, f), blend(gz, f)) * inv_two_spacing
        }
    }

    fn vector_lanes(&self) -> bool {
        self.simd
    }

    /// # Safety
    /// The CPU must have AVX2 and `vector_lanes` must hold.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn values_lanes(&self, p: [std::arch::x86_64::__m256; 3]) -> std::arch::x86_64::__m256 {
        let grid = self.grid();
        // SAFETY: `vector_lanes` (`simd`) holds only where `supported` found AVX2 and this
        // voxel type and length; the strides and limit are this grid's.
        super::simd::trilinear_lanes(&grid, p)
    }

    /// # Safety
    /// The CPU must have AVX2 and `vector_lanes` must hold.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn gradient_lanes(
        &self,
        p: [std::arch::x86_64::__m256; 3],
        want: u32,
        inv_two_spacing: Vec3A,
    ) -> [std::arch::x86_64::__m256; 3] {
        let grid = self.grid();
        // SAFETY: as `values_lanes`.
        let cells = super::simd::lane_cells(&grid, p);
        self.cell_gradients(&grid, &cells, p, want, inv_two_spacing)
    }

    /// # Safety
    /// The CPU must have AVX2 and `vector_lanes` must hold.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn sample_lanes(&self, p: [std::arch::x86_64::__m256; 3]) -> super::LaneSample {
        let grid = self.grid();
        // SAFETY: as `values_lanes`.
        let cells = super::simd::lane_cells(&grid, p);
        super::LaneSample {
            positions: p,
            values: super::simd::cell_values(&cells),
            cells: Some(cells),
        }
    }

    /// # Safety
    /// The CPU must have AVX2 and `vector_lanes` must hold; `sample` must come from this
    /// field's `sample_lanes`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn sample_gradients(
        &self,
        sample: &super::LaneSample,
        want: u32,
        inv_two_spacing: Vec3A,
    ) -> [std::arch::x86_64::__m256; 3] {
        let grid = self.grid();
        // SAFETY: as `values_lanes`; the cells are this grid's, found at these positions.
        let cells = match &sample.cells {
            Some(cells) => *cells,
            None => super::simd::lane_cells(&grid, sample.positions),
        };
        self.cell_gradients(&grid, &cells, sample.positions, want, inv_two_spacing)
    }

    #[inline]
    fn values8(&self, base: Vec3A, delta: Vec3A, k: f32, n: usize) -> [f32; 8] {
        #[cfg(target_arch = "x86_64")]
        if self.simd {
            let grid = self.grid();
            // SAFETY: `simd` is set only where `supported` found AVX2 and this voxel type
            // and length; the strides and limit are this grid's, checked in `new`.
            return unsafe { super::simd::trilinear8(&grid, base, delta, k) };
        }
        let mut out = [0.0; 8];
        for (i, v) in out.iter_mut().enumerate().take(n) {
            *v = self.value(base + delta * (k + i as f32));
        }
        out
    }

    #[inline]
    fn classified<C: Fn(f32) -> Vec4>(&self, p: Vec3A, classify: &C) -> Vec4 {
        let (base, f) = self.locate(p);
        let c = self.corners(base).map(classify);
        let l = |a: Vec4, b: Vec4, t: f32| a + (b - a) * t;
        let x00 = l(c[0], c[1], f.x);
        let x10 = l(c[2], c[3], f.x);
        let x01 = l(c[4], c[5], f.x);
        let x11 = l(c[6], c[7], f.x);
        l(l(x00, x10, f.y), l(x01, x11, f.y), f.z)
    }
}
