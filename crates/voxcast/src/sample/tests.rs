use glam::{Vec3A, Vec4};

use super::*;

const DIMS: [usize; 3] = [7, 6, 5];

/// A linear field a·i + b·j + c·k + d on the grid.
fn linear(dims: [usize; 3]) -> Vec<f32> {
    let mut v = Vec::new();
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                v.push(0.5 * i as f32 - 1.25 * j as f32 + 2.0 * k as f32 + 3.0);
            }
        }
    }
    v
}

fn lin_at(p: Vec3A) -> f32 {
    0.5 * p.x - 1.25 * p.y + 2.0 * p.z + 3.0
}

/// Deterministic pseudo-random positions inside `lo..hi` per axis.
fn positions(lo: f32, hi: [f32; 3], n: usize) -> Vec<Vec3A> {
    let mut s = 0x9e3779b97f4a7c15u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n)
        .map(|_| {
            Vec3A::new(
                lo + next() * (hi[0] - lo),
                lo + next() * (hi[1] - lo),
                lo + next() * (hi[2] - lo),
            )
        })
        .collect()
}

fn noise(dims: [usize; 3]) -> Vec<f32> {
    let n = dims.iter().product::<usize>();
    (0..n)
        .map(|i| ((i as f32 * 12.9898).sin() * 43758.547).fract())
        .collect()
}

#[test]
fn trilinear_reproduces_a_linear_field_exactly() {
    let v = linear(DIMS);
    let f = Trilinear::new(&v, DIMS);
    for p in positions(0.0, [6.0, 5.0, 4.0], 2000) {
        assert!(
            (f.value(p) - lin_at(p)).abs() < 1e-4,
            "at {p}: {} vs {}",
            f.value(p),
            lin_at(p)
        );
    }
}

#[test]
fn nearest_returns_the_closest_voxel() {
    let v = noise(DIMS);
    let f = Nearest::new(&v, DIMS);
    assert_eq!(f.value(Vec3A::new(2.4, 3.6, 1.49)), v[2 + 7 * (4 + 6 * 1)]);
    assert_eq!(f.value(Vec3A::new(-3.0, 9.0, 0.51)), v[0 + 7 * (5 + 6 * 1)]);
}

fn check_interpolates_grid_and_linear<F: Field>(f: &F, values: &[f32], linear_field: bool) {
    for k in 0..DIMS[2] {
        for j in 0..DIMS[1] {
            for i in 0..DIMS[0] {
                let want = values[i + DIMS[0] * (j + DIMS[1] * k)];
                let got = f.value(Vec3A::new(i as f32, j as f32, k as f32));
                assert!(
                    (got - want).abs() < 1e-4,
                    "grid point ({i},{j},{k}): {got} vs {want}"
                );
            }
        }
    }
    if linear_field {
        // Mirrored borders bend a linear field in the outermost cell: check the interior.
        for p in positions(1.0, [5.0, 4.0, 3.0], 2000) {
            assert!(
                (f.value(p) - lin_at(p)).abs() < 2e-4,
                "at {p}: {} vs {}",
                f.value(p),
                lin_at(p)
            );
        }
    }
}

#[test]
fn catmull_rom_interpolates_and_reproduces_linear_fields() {
    let v = noise(DIMS);
    check_interpolates_grid_and_linear(&Cubic::<f32, CatmullRomKernel>::new(&v, DIMS), &v, false);
    let l = linear(DIMS);
    check_interpolates_grid_and_linear(&Cubic::<f32, CatmullRomKernel>::new(&l, DIMS), &l, true);
}

#[test]
fn prefiltered_bspline_interpolates_and_reproduces_linear_fields() {
    let v = noise(DIMS);
    let c = prefilter_bspline(&v, DIMS);
    check_interpolates_grid_and_linear(&Cubic::<f32, BSplineKernel>::new(&c, DIMS), &v, false);
    // The recursive filter carries the mirrored border's kink inwards, decaying like
    // |√3 − 2|^d (0.27^d): linear fields are reproduced once d voxels from the border.
    let dims = [24, 24, 24];
    let l = linear(dims);
    let c = prefilter_bspline(&l, dims);
    let f = Cubic::<f32, BSplineKernel>::new(&c, dims);
    for p in positions(8.0, [15.0; 3], 2000) {
        assert!(
            (f.value(p) - lin_at(p)).abs() < 5e-4,
            "at {p}: {} vs {}",
            f.value(p),
            lin_at(p)
        );
    }
}

#[test]
fn plain_bspline_smooths_grid_values() {
    // The approximating B-spline at a grid point is (v[i−1] + 4 v[i] + v[i+1]) / 6 per axis.
    let dims = [5, 2, 2];
    let mut v = vec![0f32; 20];
    for j in 0..2 {
        for k in 0..2 {
            v[2 + 5 * (j + 2 * k)] = 6.0;
        }
    }
    let f = Cubic::<f32, BSplineKernel>::new(&v, dims);
    // y and z: constant along those axes pairs only after mirroring, so check x alone.
    let got = f.value(Vec3A::new(2.0, 0.0, 0.0));
    // Along y and z the mirror of a 2-point axis gives weights (1/6 + 1/6, 4/6) on equal values.
    assert!((got - 4.0).abs() < 1e-5, "{got}");
    assert!((f.value(Vec3A::new(1.0, 0.0, 0.0)) - 1.0).abs() < 1e-5);
}

#[test]
fn prefilter_agrees_with_a_direct_solve() {
    // Interpolation condition with mirror borders: s[k] = (c[k−1] + 4 c[k] + c[k+1]) / 6,
    // c[−1] = c[1], c[n] = c[n − 2]. Solve it densely (Gaussian elimination) and compare.
    for n in [2usize, 3, 5, 17, 40] {
        let s: Vec<f64> = (0..n)
            .map(|k| ((k as f64) * 1.7).sin() + 0.1 * k as f64)
            .collect();
        let mut a = vec![vec![0f64; n + 1]; n];
        for k in 0..n {
            let mirror = |m: isize| -> usize {
                let last = n as isize - 1;
                let m = if m < 0 { -m } else { m };
                (if m > last { 2 * last - m } else { m }) as usize
            };
            a[k][mirror(k as isize - 1)] += 1.0 / 6.0;
            a[k][k] += 4.0 / 6.0;
            a[k][mirror(k as isize + 1)] += 1.0 / 6.0;
            a[k][n] = s[k];
        }
        for col in 0..n {
            let piv = (col..n)
                .max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))
                .unwrap();
            a.swap(col, piv);
            for r in 0..n {
                if r != col {
                    let f = a[r][col] / a[col][col];
                    for c in col..=n {
                        a[r][c] -= f * a[col][c];
                    }
                }
            }
        }
        let direct: Vec<f64> = (0..n).map(|k| a[k][n] / a[k][k]).collect();
        let mut c = s.clone();
        prefilter_line(&mut c);
        for k in 0..n {
            assert!(
                (c[k] - direct[k]).abs() < 1e-9,
                "n={n} k={k}: {} vs {}",
                c[k],
                direct[k]
            );
        }
    }
}

#[test]
fn central_difference_gradient_of_a_ramp_is_exact() {
    let v = linear(DIMS);
    let f = Trilinear::new(&v, DIMS);
    let spacing = Vec3A::new(0.5, 2.0, 1.0);
    let inv = 0.5 / spacing;
    for p in positions(1.0, [5.0, 4.0, 3.0], 500) {
        let g = f.gradient(p, inv);
        let want = Vec3A::new(0.5, -1.25, 2.0) / spacing;
        assert!(
            (g - want).abs().max_element() < 1e-4,
            "at {p}: {g} vs {want}"
        );
    }
}

#[test]
fn preclassified_trilinear_interpolates_grid_colours() {
    let v = linear(DIMS);
    let f = Trilinear::new(&v, DIMS);
    let classify = |x: f32| Vec4::new(x, 2.0 * x, 0.0, 1.0);
    let p = Vec3A::new(2.3, 1.7, 3.1);
    let c = f.classified(p, &classify);
    assert!((c - classify(lin_at(p))).abs().max_element() < 1e-4);
}

#[test]
fn trilinear_gradient_matches_six_shifted_reconstructions() {
    let dims = [9, 8, 7];
    let v = noise(dims);
    let f = Trilinear::new(&v, dims);
    let inv = Vec3A::new(0.5, 0.25, 1.0);
    for p in positions(-0.5, [8.5, 7.5, 6.5], 3000) {
        let g = |a: Vec3A| f.value(p + a) - f.value(p - a);
        let want = Vec3A::new(g(Vec3A::X), g(Vec3A::Y), g(Vec3A::Z)) * inv;
        let got = f.gradient(p, inv);
        assert!(
            (got - want).abs().max_element() < 1e-5,
            "at {p}: {got} vs {want}"
        );
    }
}

/// Rays that graze the faces, edges and corners of the grid and run off it: the eight-at-
/// once path must read only inside the voxels and give bit for bit the scalar values.
fn grazing_rays(dims: [usize; 3]) -> Vec<(Vec3A, Vec3A)> {
    let top = Vec3A::new(
        (dims[0] - 1) as f32,
        (dims[1] - 1) as f32,
        (dims[2] - 1) as f32,
    );
    let mut rays = Vec::new();
    // From every corner, edge midpoint and face centre, along many directions (some along
    // the axes, some leaving the grid at once), with tiny and large steps.
    for cx in [0.0, 0.5, 1.0] {
        for cy in [0.0, 0.5, 1.0] {
            for cz in [0.0, 0.5, 1.0] {
                let start = Vec3A::new(cx, cy, cz) * top;
                for d in [
                    Vec3A::X,
                    -Vec3A::Y,
                    Vec3A::Z,
                    Vec3A::new(0.7, -0.3, 0.2),
                    Vec3A::new(-1.0, -1.0, -1.0),
                    Vec3A::new(1.0, 1.0, 1.0),
                    Vec3A::new(1e-7, 0.0, -1e-7),
                ] {
                    for step in [0.37, 1.0, 3.5] {
                        rays.push((start, d * step));
                    }
                }
            }
        }
    }
    rays.push((Vec3A::splat(f32::NAN), Vec3A::X));
    rays.push((Vec3A::splat(-1e30), Vec3A::splat(1e29)));
    rays.push((top + 0.999, Vec3A::splat(1e-3)));
    rays
}

fn values8_match_scalar<T: crate::volume::Voxel>(data: &[T], dims: [usize; 3]) {
    let fast = Trilinear::new(data, dims);
    let slow = Trilinear::new(data, dims).scalar();
    for (base, delta) in grazing_rays(dims) {
        for k in [0.0, 1.0, 5.0, 100.0] {
            let got = fast.values8(base, delta, k, 8);
            let want = slow.values8(base, delta, k, 8);
            for i in 0..8 {
                let scalar = slow.value(base + delta * (k + i as f32));
                let same = |a: f32, b: f32| a.to_bits() == b.to_bits() || a.is_nan() && b.is_nan();
                assert!(same(want[i], scalar));
                assert!(
                    same(got[i], want[i]),
                    "{:?} {dims:?}: ray {base} + {delta}·{k}, lane {i}: {} vs {}",
                    T::TYPE,
                    got[i],
                    want[i]
                );
            }
        }
    }
}

#[test]
fn eight_trilinear_values_at_once_equal_the_scalar_ones_at_the_edges() {
    // Grids as small as the renderer accepts, odd sizes, and a byte volume whose last voxel
    // ends the allocation (the 8-bit gather must not read past it).
    for dims in [[2, 2, 2], [3, 5, 7], [9, 2, 4], [17, 16, 3]] {
        let n: usize = dims.iter().product();
        let f: Vec<f32> = noise(dims);
        values8_match_scalar(&f, dims);
        let u16s: Vec<u16> = f.iter().map(|&x| (x * 65535.0) as u16).collect();
        values8_match_scalar(&u16s, dims);
        let i16s: Vec<i16> = f.iter().map(|&x| (x * 65535.0 - 32768.0) as i16).collect();
        values8_match_scalar(&i16s, dims);
        let u8s: Vec<u8> = f.iter().map(|&x| (x * 255.0) as u8).collect();
        values8_match_scalar(&u8s, dims);
        let i8s: Vec<i8> = f.iter().map(|&x| (x * 255.0 - 128.0) as i8).collect();
        values8_match_scalar(&i8s, dims);
        // A boxed slice of exactly n voxels, so reading one byte past it would leave the
        // allocation (caught under Miri or a sanitizer, and by valgrind).
        let exact: Box<[u8]> = u8s.clone().into_boxed_slice();
        assert_eq!(exact.len(), n);
        values8_match_scalar(&exact, dims);
    }
    let mut nan = noise([4, 4, 4]);
    nan[21] = f32::NAN;
    values8_match_scalar(&nan, [4, 4, 4]);
}

/// The old scalar gradient of an interior cell: 48 reads, eq. 10 at the corners, blended.
fn reference_gradient<T: crate::volume::Voxel>(
    data: &[T],
    dims: [usize; 3],
    p: Vec3A,
    inv: Vec3A,
) -> Option<Vec3A> {
    let ([i, j, k], f) = cells(p, cell_limit(dims));
    let interior = |c: u32, n: usize| c >= 1 && (c as usize) + 2 < n;
    if !(interior(i, dims[0]) && interior(j, dims[1]) && interior(k, dims[2])) {
        return None;
    }
    let (sy, sz) = (dims[0] as isize, (dims[0] * dims[1]) as isize);
    let base = i as isize + sy * j as isize + sz * k as isize;
    let v = |o: isize| data[(base + o) as usize].to_f32();
    let corners = [0, 1, sy, sy + 1, sz, sz + 1, sz + sy, sz + sy + 1];
    let diff = |axis: isize| corners.map(|c| v(c + axis) - v(c - axis));
    let b = |c: [f32; 8]| {
        let lo = Vec4::new(c[0], c[1], c[2], c[3]);
        let hi = Vec4::new(c[4], c[5], c[6], c[7]);
        let m = lo + (hi - lo) * f.z;
        let (a, b) = (glam::Vec2::new(m.x, m.y), glam::Vec2::new(m.z, m.w));
        let n = a + (b - a) * f.y;
        n.x + (n.y - n.x) * f.x
    };
    Some(Vec3A::new(b(diff(1)), b(diff(sy)), b(diff(sz))) * inv)
}

fn gradient_matches_reference<T: crate::volume::Voxel>(data: &[T], dims: [usize; 3]) {
    let f = Trilinear::new(data, dims);
    let inv = Vec3A::new(0.5, 0.25, 1.0);
    let top = [
        (dims[0] - 1) as f32,
        (dims[1] - 1) as f32,
        (dims[2] - 1) as f32,
    ];
    // Random positions, plus the first and last interior cells' corners exactly.
    let mut ps = positions(0.0, top, 2000);
    for x in [1.0, top[0] - 2.0, top[0] - 1.0] {
        for y in [1.0, top[1] - 2.0, 1.5] {
            for z in [1.0, top[2] - 2.0, 2.999] {
                ps.push(Vec3A::new(x, y, z));
            }
        }
    }
    let mut checked = 0;
    for p in ps {
        if let Some(want) = reference_gradient(data, dims, p, inv) {
            let got = f.gradient(p, inv);
            assert_eq!(
                [got.x.to_bits(), got.y.to_bits(), got.z.to_bits()],
                [want.x.to_bits(), want.y.to_bits(), want.z.to_bits()],
                "{:?} at {p}: {got} vs {want}",
                T::TYPE
            );
            checked += 1;
        }
    }
    assert!(checked > 20, "{checked} interior positions");
}

#[test]
fn the_row_loaded_gradient_equals_the_scalar_one_bit_for_bit() {
    for dims in [[4, 4, 4], [9, 8, 7], [5, 12, 6]] {
        let f = noise(dims);
        gradient_matches_reference(&f, dims);
        let i16s: Vec<i16> = f.iter().map(|&x| (x * 65535.0 - 32768.0) as i16).collect();
        gradient_matches_reference(&i16s, dims);
        let u16s: Vec<u16> = f.iter().map(|&x| (x * 65535.0) as u16).collect();
        gradient_matches_reference(&u16s, dims);
        let u8s: Vec<u8> = f.iter().map(|&x| (x * 255.0) as u8).collect();
        gradient_matches_reference(&u8s.into_boxed_slice(), dims);
        let f64s: Vec<f64> = f.iter().map(|&x| x as f64 * 3.0).collect();
        gradient_matches_reference(&f64s, dims);
    }
}

/// `values_lanes` and `gradient_lanes` (the packets' reconstruction) at eight arbitrary
/// positions, against `value` and `gradient` one by one, bit for bit.
#[cfg(target_arch = "x86_64")]
fn lanes_match_scalar<T: crate::volume::Voxel>(data: &[T], dims: [usize; 3]) {
    use std::arch::x86_64::*;
    let f = Trilinear::new(data, dims);
    if !f.vector_lanes() {
        eprintln!("no AVX2 here: the lane reconstruction is not used");
        return;
    }
    let inv = Vec3A::new(0.5, 0.25, 1.0);
    let top = [
        (dims[0] - 1) as f32,
        (dims[1] - 1) as f32,
        (dims[2] - 1) as f32,
    ];
    // Positions over and beyond the grid (border cells take the clamping fallback), the
    // grazing rays' lattice points, and NaN.
    let mut ps = positions(-1.0, [top[0] + 1.0, top[1] + 1.0, top[2] + 1.0], 800);
    for (base, delta) in grazing_rays(dims) {
        ps.extend((0..4).map(|k| base + delta * k as f32));
    }
    ps.push(Vec3A::splat(f32::NAN));
    let same = |a: f32, b: f32| a.to_bits() == b.to_bits() || a.is_nan() && b.is_nan();
    for (n, chunk) in ps.chunks_exact(8).enumerate() {
        let axis = |a: usize| std::array::from_fn::<f32, 8, _>(|i| chunk[i][a]);
        let (x, y, z) = (axis(0), axis(1), axis(2));
        // A different subset of lanes each time, all of them every fourth.
        let want = if n % 4 == 0 {
            0xff
        } else {
            (n as u32 * 0x9e37) & 0xff
        };
        let mut v = [0.0f32; 8];
        let mut g = [[0.0f32; 8]; 3];
        // SAFETY: `vector_lanes` found AVX2.
        unsafe {
            let p = [
                _mm256_loadu_ps(x.as_ptr()),
                _mm256_loadu_ps(y.as_ptr()),
                _mm256_loadu_ps(z.as_ptr()),
            ];
            _mm256_storeu_ps(v.as_mut_ptr(), f.values_lanes(p));
            let gl = f.gradient_lanes(p, want, inv);
            for a in 0..3 {
                _mm256_storeu_ps(g[a].as_mut_ptr(), gl[a]);
            }
            // The packets' path: the values with their cells kept, then the gradients
            // from those cells; it must hand back exactly what the two calls give.
            let sample = f.sample_lanes(p);
            let (values, gl2) = (sample.values, f.sample_gradients(&sample, want, inv));
            // And from a sample that kept no cells (found afresh).
            let bare = crate::sample::LaneSample::new(p, values);
            let gl3 = f.sample_gradients(&bare, want, inv);
            for a in 0..3 {
                let (mut x, mut y) = ([0.0f32; 8], [0.0f32; 8]);
                _mm256_storeu_ps(x.as_mut_ptr(), gl3[a]);
                _mm256_storeu_ps(y.as_mut_ptr(), gl2[a]);
                assert!(x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()));
            }
            let mut v2 = [0.0f32; 8];
            _mm256_storeu_ps(v2.as_mut_ptr(), values);
            let mut g2 = [[0.0f32; 8]; 3];
            for a in 0..3 {
                _mm256_storeu_ps(g2[a].as_mut_ptr(), gl2[a]);
            }
            let bits = |x: &[f32]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&v2),
                bits(&v),
                "{:?} {dims:?}: shared-cell values",
                T::TYPE
            );
            for a in 0..3 {
                assert_eq!(
                    bits(&g2[a]),
                    bits(&g[a]),
                    "{:?} {dims:?}: shared-cell gradient, axis {a}",
                    T::TYPE
                );
            }
        }
        for (i, &p) in chunk.iter().enumerate() {
            let value = f.value(p);
            assert!(
                same(v[i], value),
                "{:?} {dims:?} at {p}: {} vs {value}",
                T::TYPE,
                v[i]
            );
            let grad = if want >> i & 1 != 0 {
                f.gradient(p, inv)
            } else {
                Vec3A::ZERO
            };
            for a in 0..3 {
                assert!(
                    same(g[a][i], grad[a]),
                    "{:?} {dims:?} at {p}, axis {a}: {} vs {}",
                    T::TYPE,
                    g[a][i],
                    grad[a]
                );
            }
        }
    }
}

#[test]
#[cfg(target_arch = "x86_64")]
fn eight_positions_at_once_reconstruct_as_one_at_a_time() {
    for dims in [[2, 2, 2], [4, 4, 4], [3, 5, 7], [9, 8, 7], [17, 16, 3]] {
        let f = noise(dims);
        lanes_match_scalar(&f, dims);
        let u16s: Vec<u16> = f.iter().map(|&x| (x * 65535.0) as u16).collect();
        lanes_match_scalar(&u16s, dims);
        let i16s: Vec<i16> = f.iter().map(|&x| (x * 65535.0 - 32768.0) as i16).collect();
        lanes_match_scalar(&i16s, dims);
        // Boxed to exactly n voxels: the 8- and 16-bit gathers must not read past the end.
        let u8s: Vec<u8> = f.iter().map(|&x| (x * 255.0) as u8).collect();
        lanes_match_scalar(&u8s.into_boxed_slice(), dims);
        let i8s: Vec<i8> = f.iter().map(|&x| (x * 255.0 - 128.0) as i8).collect();
        lanes_match_scalar(&i8s.into_boxed_slice(), dims);
    }
    let mut nan = noise([6, 6, 6]);
    nan[100] = f32::NAN;
    lanes_match_scalar(&nan, [6, 6, 6]);
}
