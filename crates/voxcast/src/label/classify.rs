//! The label at a point between grid points, never by interpolating ids: `nearest` takes
//! the nearest grid point's; `smooth` interpolates each label's indicator (one-hot) field
//! trilinearly and takes the largest — the trilinear weights of the eight surrounding grid
//! points summed per label (at most eight distinct labels, so eight sums). Between two
//! labels the boundary is where both weights are 0.5, the 0.5-isosurface of either
//! indicator; ties go to the lower id. The winner's indicator gradient is the shading normal.

use glam::Vec3A;

use super::map::LabelId;
use super::spec::LabelInterpolation;

/// What a point's classification gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelSample {
    /// The winning label.
    pub id: usize,
    /// The interpolated indicator of the winner (1 inside a cell of one label).
    pub weight: f32,
    /// Do the eight grid points around the point carry more than one label?
    pub boundary: bool,
}

/// The eight grid points around `p` (index space, clamped onto the grid): their flat
/// indices, the fraction within the cell.
#[inline(always)]
fn corners(p: Vec3A, dims: [usize; 3]) -> ([usize; 8], Vec3A) {
    let (i, fx) = crate::sample::cell(p.x, dims[0]);
    let (j, fy) = crate::sample::cell(p.y, dims[1]);
    let (k, fz) = crate::sample::cell(p.z, dims[2]);
    let (sx, sy) = (1, dims[0]);
    let sz = dims[0] * dims[1];
    let base = i + sy * j + sz * k;
    let at = std::array::from_fn(|c| {
        base + if c & 1 != 0 { sx } else { 0 }
            + if c & 2 != 0 { sy } else { 0 }
            + if c & 4 != 0 { sz } else { 0 }
    });
    (at, Vec3A::new(fx, fy, fz))
}

/// The trilinear weight of corner `c` (bit 0 = +x, 1 = +y, 2 = +z) at fraction `f`.
#[inline(always)]
fn weight(c: usize, f: Vec3A) -> f32 {
    let w = |bit: usize, x: f32| if c & bit != 0 { x } else { 1.0 - x };
    w(1, f.x) * w(2, f.y) * w(4, f.z)
}

/// The label at `p` (index space) of the map `ids` on a grid of `dims`.
#[inline]
pub fn classify<T: LabelId>(
    ids: &[T],
    dims: [usize; 3],
    p: Vec3A,
    interpolation: LabelInterpolation,
) -> LabelSample {
    let (at, f) = corners(p, dims);
    let labels: [usize; 8] = at.map(|a| ids[a].index());
    let boundary = labels.iter().any(|&l| l != labels[0]);
    if !boundary {
        return LabelSample {
            id: labels[0],
            weight: 1.0,
            boundary,
        };
    }
    match interpolation {
        LabelInterpolation::Nearest => {
            let c =
                (f.x >= 0.5) as usize | ((f.y >= 0.5) as usize) << 1 | ((f.z >= 0.5) as usize) << 2;
            let id = labels[c];
            LabelSample {
                id,
                weight: indicator(&labels, f, id),
                boundary,
            }
        }
        LabelInterpolation::Smooth => {
            let (mut best, mut best_w) = (usize::MAX, -1.0f32);
            for c in 0..8 {
                let l = labels[c];
                // Each label is summed once, at its first corner.
                if labels[..c].contains(&l) {
                    continue;
                }
                let w = indicator(&labels, f, l);
                if w > best_w || (w == best_w && l < best) {
                    (best, best_w) = (l, w);
                }
            }
            LabelSample {
                id: best,
                weight: best_w,
                boundary,
            }
        }
    }
}

/// Label `id`'s interpolated indicator over corners `labels` at fraction `f`.
#[inline(always)]
fn indicator(labels: &[usize; 8], f: Vec3A, id: usize) -> f32 {
    (0..8)
        .filter(|&c| labels[c] == id)
        .map(|c| weight(c, f))
        .sum()
}

/// The gradient of label `id`'s trilinear indicator at `p`, per index unit (exact: the
/// derivative of the trilinear weights). Zero inside a cell of one label.
#[inline]
pub fn indicator_gradient<T: LabelId>(ids: &[T], dims: [usize; 3], p: Vec3A, id: usize) -> Vec3A {
    let (at, f) = corners(p, dims);
    let mut g = Vec3A::ZERO;
    for (c, &a) in at.iter().enumerate() {
        if ids[a].index() != id {
            continue;
        }
        let (x, y, z) = (c & 1 != 0, c & 2 != 0, c & 4 != 0);
        let wx = if x { f.x } else { 1.0 - f.x };
        let wy = if y { f.y } else { 1.0 - f.y };
        let wz = if z { f.z } else { 1.0 - f.z };
        let s = |b: bool| if b { 1.0 } else { -1.0 };
        g += Vec3A::new(s(x) * wy * wz, s(y) * wx * wz, s(z) * wx * wy);
    }
    g
}
