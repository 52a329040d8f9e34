//! Eight trilinear reconstructions at once (AVX2, chosen at run time): the samples `k … k + 7`
//! of one ray's lattice in the eight lanes, corners fetched by gathers.
//!
//! Every lane repeats the scalar path's operations in its order (position `base + delta·k`,
//! the clamp and truncation of [`super::cells`], the seven lerps of `blend`), with no fused
//! multiply-add, so the values are bit-identical to [`super::Field::value`]: the SIMD path
//! changes no pixel, and images stay the same on machines without AVX2.

use glam::Vec3A;

use crate::volume::{Voxel, VoxelType};

/// Can [`trilinear8`] serve this voxel type over `len` voxels? It needs AVX2, a type it
/// knows how to gather and convert exactly, and indices that fit the gathers' 32 bits.
pub(crate) fn supported<T: Voxel>(len: usize) -> bool {
    let typed = matches!(
        T::TYPE,
        VoxelType::F32 | VoxelType::U16 | VoxelType::I16 | VoxelType::U8 | VoxelType::I8
    );
    // Below 2^31 − 2^16 so that index + sy + sz + 1 (and the u8 path's len − 4) never
    // overflows an i32 lane.
    typed && len >= 8 && len < (1 << 31) - (1 << 16) && detected() && enabled()
}

/// AVX2 present on this CPU (cached by the standard library after the first query).
pub(super) fn detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `VOXCAST_SIMD=off` turns the vector path off (to time it against the scalar one in one
/// binary); read once per process.
pub(super) fn enabled() -> bool {
    use std::sync::OnceLock;
    static ON: OnceLock<bool> = OnceLock::new();
    *ON.get_or_init(|| std::env::var_os("VOXCAST_SIMD").is_none_or(|v| v != "off"))
}

/// The grid a [`trilinear8`] call reads: voxels, strides, and the clamp limit of `cells`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Grid<'a, T> {
    /// The voxels, x fastest.
    pub data: &'a [T],
    /// Voxels per row (x extent).
    pub stride_y: usize,
    /// Voxels per slice.
    pub stride_z: usize,
    /// `cell_limit(dims)`: the largest position per axis whose cell index is n − 2.
    pub limit: Vec3A,
}

/// Trilinear values at `base + delta·(k + i)` for i = 0..8.
///
/// # Safety
/// The CPU must have AVX2 and `supported::<T>(grid.data.len())` must hold; `grid.stride_y`
/// and `grid.stride_z` must be the x and x·y extents of a grid of at least 2 points per axis
/// whose voxel count is `grid.data.len()`, and `limit` that grid's `cell_limit`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn trilinear8<T: Voxel>(
    grid: &Grid<'_, T>,
    base: Vec3A,
    delta: Vec3A,
    k: f32,
) -> [f32; 8] {
    use std::arch::x86_64::*;
    let lanes = _mm256_add_ps(
        _mm256_set1_ps(k),
        _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0),
    );
    // The scalar path's position, base + delta·k, per axis.
    let at =
        |b: f32, d: f32| _mm256_add_ps(_mm256_set1_ps(b), _mm256_mul_ps(_mm256_set1_ps(d), lanes));
    let v = trilinear_lanes(
        grid,
        [
            at(base.x, delta.x),
            at(base.y, delta.y),
            at(base.z, delta.z),
        ],
    );
    let mut out = [0.0f32; 8];
    _mm256_storeu_ps(out.as_mut_ptr(), v);
    out
}

/// The two voxels in each 32-bit lane of `d` (an integer vector gathered at voxel `o` of a
/// grid of `T`: voxel o in the low bits, o + 1 above it) as two float vectors, sign- or
/// zero-extended as `T` is. For the 8- and 16-bit types only. (A macro, not a function: the
/// gathers' callers must stay straight-line code, and helpers around intrinsics are not always
/// inlined.)
#[cfg(target_arch = "x86_64")]
macro_rules! pair_values {
    ($d:expr, $t:ty) => {{
        let d: __m256i = $d;
        let (lo, hi) = match <$t>::TYPE {
            VoxelType::I16 => (
                _mm256_srai_epi32::<16>(_mm256_slli_epi32::<16>(d)),
                _mm256_srai_epi32::<16>(d),
            ),
            VoxelType::U16 => (
                _mm256_srli_epi32::<16>(_mm256_slli_epi32::<16>(d)),
                _mm256_srli_epi32::<16>(d),
            ),
            VoxelType::I8 => (
                _mm256_srai_epi32::<24>(_mm256_slli_epi32::<24>(d)),
                _mm256_srai_epi32::<24>(_mm256_slli_epi32::<16>(d)),
            ),
            _ => {
                let m = _mm256_set1_epi32(0xff);
                (
                    _mm256_and_si256(d, m),
                    _mm256_and_si256(_mm256_srli_epi32::<8>(d), m),
                )
            }
        };
        (_mm256_cvtepi32_ps(lo), _mm256_cvtepi32_ps(hi))
    }};
}

/// Eight positions' cells, as [`trilinear_lanes`] and [`gradient_lanes`] both need them:
/// what the value's reconstruction found is handed on to the gradient, which then gathers
/// only the 24 voxels of its stencil beyond the cell.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct LaneCells {
    /// Cell indices per axis (clamped onto the grid, as [`super::cells`]).
    cell: [std::arch::x86_64::__m256i; 3],
    /// Fractions within the cell per axis.
    frac: [std::arch::x86_64::__m256; 3],
    /// The first corner's voxel index.
    index: std::arch::x86_64::__m256i,
    /// The eight corner values, x fastest: `corners[0..4]` on the k plane, `[4..8]` on k + 1.
    corners: [std::arch::x86_64::__m256; 8],
}

/// The cells of eight positions given per axis (lane i of `p[a]` is coordinate a of
/// position i) and their corner values, each as the scalar path finds them.
///
/// # Safety
/// As [`trilinear8`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn lane_cells<T: Voxel>(
    grid: &Grid<'_, T>,
    p: [std::arch::x86_64::__m256; 3],
) -> LaneCells {
    use std::arch::x86_64::*;
    let zero = _mm256_setzero_ps();
    // One axis: clamp onto [0, limit] (max first, so NaN lands on 0), truncate.
    let axis = |p: __m256, limit: f32| {
        let q = _mm256_min_ps(_mm256_max_ps(p, zero), _mm256_set1_ps(limit));
        let i = _mm256_cvttps_epi32(q);
        (i, _mm256_sub_ps(q, _mm256_cvtepi32_ps(i)))
    };
    let (ix, fx) = axis(p[0], grid.limit.x);
    let (iy, fy) = axis(p[1], grid.limit.y);
    let (iz, fz) = axis(p[2], grid.limit.z);
    let (sy, sz) = (grid.stride_y as i32, grid.stride_z as i32);
    let index = _mm256_add_epi32(
        ix,
        _mm256_add_epi32(
            _mm256_mullo_epi32(iy, _mm256_set1_epi32(sy)),
            _mm256_mullo_epi32(iz, _mm256_set1_epi32(sz)),
        ),
    );
    let at = |o: i32| _mm256_add_epi32(index, _mm256_set1_epi32(o));
    let ptr = grid.data.as_ptr();
    // SAFETY (all gathers): the clamp keeps every lane's cell index at most n − 2 per axis, so
    // index + 1 + sy + sz is at most the last voxel; the caller guarantees the strides and
    // length describe the grid. Pair reads (two 16-bit voxels in one dword) start at a
    // corner with x ≤ nx − 2, so both halves are voxels; the 8-bit path moves any read that
    // would pass the end back inside and shifts the wanted bytes down.
    let corners: [__m256; 8] = match T::TYPE {
        VoxelType::F32 => {
            let p = ptr as *const f32;
            // The offset in the base address, not added to every index: the gather's
            // addressing takes it for free (a constant) or from one register.
            let g = |o: i32| _mm256_i32gather_ps::<4>(p.wrapping_offset(o as isize), index);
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
        VoxelType::U16 | VoxelType::I16 => {
            // Voxel `o` as the gathers' base: index i then reads voxels o + i, o + i + 1.
            let voxel = |o: i32| (ptr as *const u8).wrapping_offset(2 * o as isize) as *const i32;
            // A dword at voxel `o` holds voxels o (low half) and o + 1 (high half).
            let pair = |o: i32| pair_values!(_mm256_i32gather_epi32::<2>(voxel(o), index), T);
            let (a, b) = pair(0);
            let (c2, d) = pair(sy);
            let (e, f) = pair(sz);
            let (g, h) = pair(sz + sy);
            [a, b, c2, d, e, f, g, h]
        }
        VoxelType::U8 | VoxelType::I8 => {
            let p = ptr as *const i32;
            let last = _mm256_set1_epi32(grid.data.len() as i32 - 4);
            let pair = |o: i32| {
                let want = at(o);
                let from = _mm256_min_epi32(want, last);
                let shift = _mm256_slli_epi32::<3>(_mm256_sub_epi32(want, from));
                pair_values!(
                    _mm256_srlv_epi32(_mm256_i32gather_epi32::<1>(p, from), shift),
                    T
                )
            };
            let (a, b) = pair(0);
            let (c2, d) = pair(sy);
            let (e, f) = pair(sz);
            let (g, h) = pair(sz + sy);
            [a, b, c2, d, e, f, g, h]
        }
        // `supported` admits no other type.
        _ => unreachable!("lane_cells called for {:?}", T::TYPE),
    };
    LaneCells {
        cell: [ix, iy, iz],
        frac: [fx, fy, fz],
        index,
        corners,
    }
}

/// `blend`'s lerps lane-wide: z first, then y, then x, each as lo + (hi − lo)·f, on corner
/// values `c` (x fastest) at fractions `f`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn blend_lanes(
    c: [std::arch::x86_64::__m256; 8],
    f: [std::arch::x86_64::__m256; 3],
) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let lerp =
        |a: __m256, b: __m256, f: __m256| _mm256_add_ps(a, _mm256_mul_ps(_mm256_sub_ps(b, a), f));
    let m0 = lerp(c[0], c[4], f[2]);
    let m1 = lerp(c[1], c[5], f[2]);
    let m2 = lerp(c[2], c[6], f[2]);
    let m3 = lerp(c[3], c[7], f[2]);
    let n0 = lerp(m0, m2, f[1]);
    let n1 = lerp(m1, m3, f[1]);
    lerp(n0, n1, f[0])
}

/// The trilinear values of [`lane_cells`]' cells.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn cell_values(cells: &LaneCells) -> std::arch::x86_64::__m256 {
    blend_lanes(cells.corners, cells.frac)
}

/// Trilinear values at eight positions given per axis (lane i of `p[a]` is coordinate a of
/// position i), each bit for bit [`super::Field::value`] there.
///
/// # Safety
/// As [`trilinear8`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn trilinear_lanes<T: Voxel>(
    grid: &Grid<'_, T>,
    p: [std::arch::x86_64::__m256; 3],
) -> std::arch::x86_64::__m256 {
    cell_values(&lane_cells(grid, p))
}

/// Central differences of an interior cell's eight corners along x, y and z, as (corners
/// 0–3, corners 4–7) per axis in `blend`'s corner order: lane c of axis a holds
/// `v(c + e_a) − v(c − e_a)`, the scalar gradient's differences bit for bit, from twelve row
/// loads (SSE2, part of x86_64) instead of 48 scalar reads.
///
/// # Safety
/// `base` must be the first corner of a cell whose every index is at least 1 and at most
/// n − 3 on its axis, in a grid of `data.len()` voxels with strides `sy` (x extent) and `sz`
/// (x·y extent).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) unsafe fn corner_differences<T: Voxel>(
    data: &[T],
    base: usize,
    sy: usize,
    sz: usize,
) -> [(glam::Vec4, glam::Vec4); 3] {
    use std::arch::x86_64::*;
    // SAFETY (every read): with 1 ≤ i ≤ nx − 3 the four voxels x − 1 … x + 2 of a row lie in
    // that row, and with 1 ≤ j ≤ ny − 3, 1 ≤ k ≤ nz − 3 the rows y − 1 … y + 2 and
    // z − 1 … z + 2 exist: every offset below stays inside `data`.
    let p = data.as_ptr().add(base);
    // Four voxels from x − 1 (lanes: x − 1, x, x + 1, x + 2) of the row at offset `o`.
    let row4 = |o: isize| -> __m128 {
        let q = p.offset(o - 1);
        match T::TYPE {
            VoxelType::F32 => _mm_loadu_ps(q as *const f32),
            VoxelType::I16 => {
                let w = _mm_loadl_epi64(q as *const __m128i);
                _mm_cvtepi32_ps(_mm_srai_epi32::<16>(_mm_unpacklo_epi16(w, w)))
            }
            VoxelType::U16 => {
                let w = _mm_loadl_epi64(q as *const __m128i);
                _mm_cvtepi32_ps(_mm_unpacklo_epi16(w, _mm_setzero_si128()))
            }
            _ => _mm_setr_ps(
                (*q).to_f32(),
                (*q.add(1)).to_f32(),
                (*q.add(2)).to_f32(),
                (*q.add(3)).to_f32(),
            ),
        }
    };
    // Two voxels from x (lanes 0, 1; lanes 2, 3 unused) of the row at offset `o`.
    let row2 = |o: isize| -> __m128 {
        let q = p.offset(o);
        match T::TYPE {
            VoxelType::F32 => _mm_castpd_ps(_mm_load_sd(q as *const f64)),
            _ => _mm_setr_ps((*q).to_f32(), (*q.add(1)).to_f32(), 0.0, 0.0),
        }
    };
    let (sy, sz) = (sy as isize, sz as isize);
    // Centre rows r[y][z] and the rows beyond the cell in y (ym, y2) and z (zm, z2).
    let (r00, r10, r01, r11) = (row4(0), row4(sy), row4(sz), row4(sy + sz));
    let (ym0, ym1, y20, y21) = (row2(-sy), row2(sz - sy), row2(2 * sy), row2(2 * sy + sz));
    let (zm0, zm1, z20, z21) = (row2(-sz), row2(sy - sz), row2(2 * sz), row2(sy + 2 * sz));
    // _MM_SHUFFLE(d, c, b, a): lanes (a, b) from the first operand, (c, d) from the second.
    const X_PLUS: i32 = 0b11_10_11_10; // (2, 3 | 2, 3): voxels x + 1 at x = 0, 1
    const X_MINUS: i32 = 0b01_00_01_00; // (0, 1 | 0, 1): voxels x − 1
    const CENTRE: i32 = 0b10_01_10_01; // (1, 2 | 1, 2): voxels x = 0, 1 of two centre rows
    const CENTRE_PAIR: i32 = 0b01_00_10_01; // (1, 2 | 0, 1): centre row, then an outer pair
    const PAIR_CENTRE: i32 = 0b10_01_01_00; // (0, 1 | 1, 2): outer pair, then a centre row
    let sub = |a: __m128, b: __m128| glam::Vec4::from(_mm_sub_ps(a, b));
    let x = (
        sub(
            _mm_shuffle_ps::<X_PLUS>(r00, r10),
            _mm_shuffle_ps::<X_MINUS>(r00, r10),
        ),
        sub(
            _mm_shuffle_ps::<X_PLUS>(r01, r11),
            _mm_shuffle_ps::<X_MINUS>(r01, r11),
        ),
    );
    // y: corner (x, 0, z) is r1z[x] − ym_z[x]; corner (x, 1, z) is y2_z[x] − r0z[x].
    let y = (
        sub(
            _mm_shuffle_ps::<CENTRE_PAIR>(r10, y20),
            _mm_shuffle_ps::<PAIR_CENTRE>(ym0, r00),
        ),
        sub(
            _mm_shuffle_ps::<CENTRE_PAIR>(r11, y21),
            _mm_shuffle_ps::<PAIR_CENTRE>(ym1, r01),
        ),
    );
    // z: corner (x, y, 0) is r_y1[x] − zm_y[x]; corner (x, y, 1) is z2_y[x] − r_y0[x].
    let z = (
        sub(
            _mm_shuffle_ps::<CENTRE>(r01, r11),
            _mm_shuffle_ps::<X_MINUS>(zm0, zm1),
        ),
        sub(
            _mm_shuffle_ps::<X_MINUS>(z20, z21),
            _mm_shuffle_ps::<CENTRE>(r00, r10),
        ),
    );
    [x, y, z]
}

/// Gradients at the positions of `cells` (from [`lane_cells`]) for the lanes set in `want`
/// whose cell is interior (every index at least 1 and at most n − 3), as
/// [`super::Field::gradient`] computes them there before the spacing: eq. 10 at the cell's
/// eight corners (differences in the same order) blended with `blend`'s lerps. The corners
/// come from `cells`; only the 24 voxels one beyond them are gathered. Returns the three
/// axes' unscaled sums and the lanes it filled; the others (not wanted, or touching the
/// border) hold zero.
///
/// # Safety
/// As [`trilinear8`], and `cells` must come from `lane_cells` on this grid, whose extents
/// are `dims`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn gradient_lanes<T: Voxel>(
    grid: &Grid<'_, T>,
    cells: &LaneCells,
    want: u32,
    dims: [usize; 3],
) -> ([std::arch::x86_64::__m256; 3], u32) {
    use std::arch::x86_64::*;
    let zero = _mm256_setzero_ps();
    // 1 ≤ i ≤ n − 3, i.e. 0 < i < n − 2.
    let inside = |i: __m256i, n: usize| {
        _mm256_and_si256(
            _mm256_cmpgt_epi32(i, _mm256_setzero_si256()),
            _mm256_cmpgt_epi32(_mm256_set1_epi32(n as i32 - 2), i),
        )
    };
    let interior = _mm256_and_si256(
        _mm256_and_si256(
            inside(cells.cell[0], dims[0]),
            inside(cells.cell[1], dims[1]),
        ),
        inside(cells.cell[2], dims[2]),
    );
    let lanes = want & _mm256_movemask_ps(_mm256_castsi256_ps(interior)) as u32;
    if lanes == 0 {
        return ([zero; 3], 0);
    }
    // Lane i gathers only where bit i of `lanes` is set.
    let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    let gate = _mm256_cmpeq_epi32(
        _mm256_and_si256(_mm256_set1_epi32(lanes as i32), bits),
        bits,
    );
    let (sy, sz) = (grid.stride_y as i32, grid.stride_z as i32);
    let index = cells.index;
    let ptr = grid.data.as_ptr();
    // SAFETY (every gather): only interior lanes read, and for an interior cell every voxel
    // of the stencil (at most one beyond the cell's corners per axis) is inside the grid;
    // a 16-bit read takes the voxel after it too, and an 8-bit one the three after it,
    // which for the stencil's last voxels lie in the next row, also inside the grid.
    // Voxels `o` and `o + 1` for the 8- and 16-bit types: one gather, whose 32-bit elements
    // hold both. (Macros, not closures: the gathers must inline into the stencil's
    // straight-line code, and closures around them are not always inlined.)
    macro_rules! int_pair {
        ($o:expr) => {{
            let o: i32 = $o;
            let wide = T::TYPE == VoxelType::U16 || T::TYPE == VoxelType::I16;
            // Voxel `o` as the base address (the gathers' addressing adds it for free).
            let bytes = if wide { 2 * o } else { o };
            let base = (ptr as *const u8).wrapping_offset(bytes as isize) as *const i32;
            let zero = _mm256_setzero_si256();
            let d = match wide {
                true => _mm256_mask_i32gather_epi32::<2>(zero, base, index, gate),
                false => _mm256_mask_i32gather_epi32::<1>(zero, base, index, gate),
            };
            pair_values!(d, T)
        }};
    }
    // Voxel `o` of the stencil.
    macro_rules! fetch {
        ($o:expr) => {{
            let o: i32 = $o;
            match T::TYPE {
                // Voxel `o` as the base address (the gathers' addressing adds it for free).
                VoxelType::F32 => _mm256_mask_i32gather_ps::<4>(
                    zero,
                    (ptr as *const f32).wrapping_offset(o as isize),
                    index,
                    _mm256_castsi256_ps(gate),
                ),
                VoxelType::U16 | VoxelType::I16 | VoxelType::U8 | VoxelType::I8 => int_pair!(o).0,
                // `supported` admits no other type.
                _ => unreachable!("gradient_lanes called for {:?}", T::TYPE),
            }
        }};
    }
    let c = &cells.corners;
    // Corner offsets in `blend`'s order (bit 0: x + 1, bit 1: y + 1, bit 2: z + 1).
    let offset = |corner: usize| {
        (corner & 1) as i32 + ((corner >> 1) & 1) as i32 * sy + (corner >> 2) as i32 * sz
    };
    // Voxels `o` and `o + 1` (x-neighbours): one gather for the 8- and 16-bit types, two for
    // float32.
    macro_rules! fetch_pair {
        ($o:expr) => {{
            let o: i32 = $o;
            match T::TYPE {
                VoxelType::F32 => (fetch!(o), fetch!(o + 1)),
                _ => int_pair!(o),
            }
        }};
    }
    // `blend` of eq. 10 along an axis at the eight corners, from each corner's difference
    // v(c + e) − v(c − e): of the two voxels one is the neighbouring corner, the other one
    // step outside the cell, `outer[corner]`. (A macro, like `fetch`.)
    macro_rules! along {
        ($bit:expr, $outer:expr) => {{
            let (bit, outer): (usize, [__m256; 8]) = ($bit, $outer);
            let diffs: [__m256; 8] = std::array::from_fn(|corner| match corner & bit {
                0 => _mm256_sub_ps(c[corner | bit], outer[corner]),
                _ => _mm256_sub_ps(outer[corner], c[corner & !bit]),
            });
            blend_lanes(diffs, cells.frac)
        }};
    }
    // x: v(x − 1) beside the x = 0 corners, v(x + 2) beside the x = 1 ones; not neighbours.
    let x = {
        let o = |corner: usize| match corner & 1 {
            0 => offset(corner) - 1,
            _ => offset(corner) + 1,
        };
        let outer = [
            fetch!(o(0)),
            fetch!(o(1)),
            fetch!(o(2)),
            fetch!(o(3)),
            fetch!(o(4)),
            fetch!(o(5)),
            fetch!(o(6)),
            fetch!(o(7)),
        ];
        along!(1, outer)
    };
    // y and z: the outer voxels of corners c and c + 1 (x = 0, 1) are x-neighbours.
    let beyond = |bit: usize, step: i32| {
        // Corner pairs (c, c + 1) with c's x bit clear; outside below (− step) or above.
        let pair = |corner: usize| match corner & bit {
            0 => offset(corner) - step,
            _ => offset(corner) + step,
        };
        let (a0, a1) = fetch_pair!(pair(0));
        let (b0, b1) = fetch_pair!(pair(2));
        let (c0, c1) = fetch_pair!(pair(4));
        let (d0, d1) = fetch_pair!(pair(6));
        [a0, a1, b0, b1, c0, c1, d0, d1]
    };
    let y = along!(2, beyond(2, sy));
    let z = along!(4, beyond(4, sz));
    // Lanes not filled: the corners are real voxels there, so clear them.
    let keep = |v: __m256| _mm256_and_ps(v, _mm256_castsi256_ps(gate));
    ([keep(x), keep(y), keep(z)], lanes)
}
