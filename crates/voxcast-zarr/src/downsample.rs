//! Halving a box of voxels for the next pyramid level: the mean of each 2×2×2 block
//! (intensities) or its most frequent value (label maps). At an odd edge the block repeats
//! its last voxel (edge replication), so the last coarse voxel averages what there is.

use crate::read::StoreVoxel;

/// How a 2×2×2 block becomes one voxel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reduction {
    /// The mean, rounded half away from zero for integer types.
    Mean,
    /// The most frequent value (ties: the smallest), for label maps.
    Mode,
}

/// `f64` → `T`, rounding half away from zero and saturating for integer types.
pub fn from_f64<T: StoreVoxel>(x: f64) -> T {
    T::from_f64(x)
}

/// Halves `src` (`sw` voxels per axis, x fastest) into `dw` voxels per axis, where
/// `dw[a] = ceil(sw[a] / 2)`.
pub fn downsample<T: StoreVoxel>(
    src: &[T],
    sw: [usize; 3],
    dw: [usize; 3],
    how: Reduction,
) -> Vec<T> {
    debug_assert_eq!(src.len(), sw[0] * sw[1] * sw[2]);
    debug_assert!((0..3).all(|a| dw[a] == sw[a].div_ceil(2)));
    let at = |x: usize, y: usize, z: usize| src[x + sw[0] * (y + sw[1] * z)];
    let mut out = Vec::with_capacity(dw[0] * dw[1] * dw[2]);
    let pair = |i: usize, n: usize| [2 * i, (2 * i + 1).min(n - 1)];
    for z in 0..dw[2] {
        let zs = pair(z, sw[2]);
        for y in 0..dw[1] {
            let ys = pair(y, sw[1]);
            for x in 0..dw[0] {
                let xs = pair(x, sw[0]);
                let mut block = [T::default(); 8];
                let mut i = 0;
                for &zz in &zs {
                    for &yy in &ys {
                        for &xx in &xs {
                            block[i] = at(xx, yy, zz);
                            i += 1;
                        }
                    }
                }
                out.push(match how {
                    Reduction::Mean => mean(&block),
                    Reduction::Mode => mode(&mut block),
                });
            }
        }
    }
    out
}

/// The mean of eight values (non-finite ones left out; all non-finite gives the first).
fn mean<T: StoreVoxel>(b: &[T; 8]) -> T {
    let (mut sum, mut n) = (0.0f64, 0u32);
    for v in b {
        if v.is_finite() {
            sum += v.to_f64();
            n += 1;
        }
    }
    if n == 0 {
        b[0]
    } else {
        from_f64(sum / n as f64)
    }
}

/// The most frequent of eight values; ties go to the smallest.
fn mode<T: StoreVoxel>(b: &mut [T; 8]) -> T {
    b.sort_by(|x, y| x.partial_cmp(y).unwrap_or(std::cmp::Ordering::Equal));
    let (mut best, mut best_n) = (b[0], 0);
    let mut i = 0;
    while i < 8 {
        let mut j = i;
        while j < 8 && b[j] == b[i] {
            j += 1;
        }
        if j - i > best_n {
            (best, best_n) = (b[i], j - i);
        }
        i = j.max(i + 1);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_of_blocks_with_an_odd_edge() {
        // 3×2×2: x = 0,1 form one block, x = 2 repeats itself.
        let src: Vec<u16> = vec![1, 2, 10, 3, 4, 10, 5, 6, 10, 7, 8, 11];
        let out = downsample(&src, [3, 2, 2], [2, 1, 1], Reduction::Mean);
        // (1+2+3+4+5+6+7+8)/8 = 4.5 → 5 (half away from zero); (10+10+10+11)·2/8 = 10.25 → 10.
        assert_eq!(out, vec![5, 10]);
        let f: Vec<f32> = vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, f32::NAN];
        assert_eq!(
            downsample(&f, [2, 2, 2], [1, 1, 1], Reduction::Mean),
            vec![3.0]
        );
        let s: Vec<i16> = vec![-1, -2, -1, -2, -1, -2, -1, -2];
        assert_eq!(
            downsample(&s, [2, 2, 2], [1, 1, 1], Reduction::Mean),
            vec![-2]
        );
    }

    #[test]
    fn mode_keeps_labels_and_breaks_ties_low() {
        let src: Vec<u8> = vec![3, 3, 3, 7, 7, 7, 1, 0];
        assert_eq!(
            downsample(&src, [2, 2, 2], [1, 1, 1], Reduction::Mode),
            vec![3]
        );
        let src: Vec<u8> = vec![5, 5, 5, 9, 9, 9, 9, 5];
        assert_eq!(
            downsample(&src, [2, 2, 2], [1, 1, 1], Reduction::Mode),
            vec![5]
        );
        let src: Vec<u8> = vec![2, 4, 4, 4, 4, 2, 2, 2];
        assert_eq!(
            downsample(&src, [2, 2, 2], [1, 1, 1], Reduction::Mode),
            vec![2]
        );
    }
}
