//! Skipping for maximum and minimum intensity projections: per block, the ray's running
//! maximum (minimum) past which nothing in the block can change the pixel, and a DDA that
//! hands the projection the blocks a ray crosses so that it can pass over those.
//!
//! A projection shows `lut[index(extreme)]`, so what matters of a value is the run of equal
//! table entries its index falls in: a block whose largest value lies in the running
//! maximum's run, or below it, cannot change the pixel. The thresholds are exact f32 values
//! (found by bisection on the table's own index arithmetic), so the test is one comparison
//! and skipping is lossless; once the maximum reaches the table's last run the ray stops.

use std::ops::ControlFlow;

use super::dda::{WalkRay, Walker};
use super::Macrocells;
use crate::interval::{IndexRay, Interval};
use crate::transfer::Lut;

/// Per-block skip thresholds for MIP and MinIP under one display table.
#[derive(Clone, Debug)]
pub struct ExtremeBounds {
    /// Blocks per axis: the macrocells' sub-blocks (or their blocks, without a sub-block
    /// level).
    pub blocks: [usize; 3],
    /// Macrocell blocks per walked block edge, inverted: 2 for sub-blocks, 1 for blocks (the
    /// walk scales the ray by it, exactly, and steps over blocks of `BLOCK` cells).
    scale: f32,
    /// MIP: a ray whose maximum is at least this skips the block.
    pub above: Vec<f32>,
    /// MinIP: a ray whose minimum is at most this skips the block.
    pub below: Vec<f32>,
    /// MIP: a maximum at least this is in the table's last run; the ray may stop.
    pub top: f32,
    /// MinIP: a minimum at most this is in the table's first run; the ray may stop.
    pub bottom: f32,
}

impl ExtremeBounds {
    /// The thresholds of `cells` under `lut` (the display table: colour × opacity, no step
    /// correction), per sub-block where the macrocells have them (a ray's line through a
    /// 4³ sub-block reaches its largest value far more often than through an 8³ block).
    pub fn build(cells: &Macrocells, lut: &Lut) -> ExtremeBounds {
        let runs = Runs::of(lut);
        let [bx, by, bz] = cells.blocks;
        let (blocks, scale, bounds): ([usize; 3], f32, Vec<(f32, f32)>) = if cells.sub.is_empty() {
            let bounds = cells.min.iter().zip(&cells.max).map(|(&a, &b)| (a, b));
            (cells.blocks, 1.0, bounds.collect())
        } else {
            // Sub-blocks with cells: the last one along an axis is empty when the block grid
            // overhangs the cells by a sub-block.
            let last = [bx - 1, bx * (by - 1), bx * by * (bz - 1)];
            let n = [0, 1, 2].map(|a| {
                2 * cells.blocks[a] - cells.sub_bounds(last[a], 1 << a).is_none() as usize
            });
            let bounds = (0..n[0] * n[1] * n[2])
                .map(|i| {
                    let c = [i % n[0], (i / n[0]) % n[1], i / (n[0] * n[1])];
                    let b = c[0] / 2 + bx * (c[1] / 2 + by * (c[2] / 2));
                    let s = (c[0] & 1) + 2 * (c[1] & 1) + 4 * (c[2] & 1);
                    // Every counted sub-block has cells; `None` would only come from a
                    // malformed structure, and (−∞, +∞) never skips.
                    cells
                        .sub_bounds(b, s)
                        .unwrap_or((f32::NEG_INFINITY, f32::INFINITY))
                })
                .collect();
            (n, 2.0, bounds)
        };
        let above = bounds
            .iter()
            .map(|&(_, hi)| runs.at_least[runs.start[lut.index_of(hi)] as usize])
            .collect();
        let below = bounds
            .iter()
            .map(|&(lo, _)| runs.at_most(runs.end[lut.index_of(lo)] as usize))
            .collect();
        let last = lut.len() - 1;
        ExtremeBounds {
            blocks,
            scale,
            above,
            below,
            top: runs.at_least[runs.start[last] as usize],
            bottom: runs.at_most(runs.end[0] as usize),
        }
    }

    /// Edge of a walked block in cells (4 for sub-blocks, 8 for blocks): what a GPU walk of
    /// `blocks` steps by.
    pub fn edge(&self) -> f32 {
        super::BLOCK as f32 / self.scale
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        (self.above.len() + self.below.len()) * 4
    }

    /// Hands `visit` each (sub-)block `ray` crosses within `span`, in order, as (its stretch of
    /// the ray, its index). The stretches partition `span`; a ray that leaves the block grid
    /// early (rounding at the far face) has its last block reach to the span's end.
    #[inline]
    pub fn walk<V: FnMut(Interval, usize) -> ControlFlow<()>>(
        &self,
        ray: &IndexRay,
        span: Interval,
        mut visit: V,
    ) -> ControlFlow<()> {
        let blocks = self.blocks;
        let scaled = IndexRay {
            origin: ray.origin * self.scale,
            direction: ray.direction * self.scale,
        };
        let walk = WalkRay::new(&scaled);
        let mut w = Walker::at(&walk, span.t0, blocks);
        let mut t = span.t0;
        loop {
            let axis = if w.t_max[0] <= w.t_max[1] && w.t_max[0] <= w.t_max[2] {
                0
            } else if w.t_max[1] <= w.t_max[2] {
                1
            } else {
                2
            };
            let [i, j, k] = w.cell.map(|c| c as usize);
            let b = i + blocks[0] * (j + blocks[1] * k);
            let next = w.cell[axis] + w.step[axis];
            let last = w.t_max[axis] >= span.t1 || next < 0 || next >= blocks[axis] as i64;
            let t1 = if last { span.t1 } else { w.t_max[axis] };
            visit(Interval { t0: t, t1 }, b)?;
            if last {
                return ControlFlow::Continue(());
            }
            w.cell[axis] = next;
            t = t1;
            w.t_max[axis] += w.t_delta[axis];
        }
    }
}

/// The runs of bitwise-equal entries of a table, and the exact values where each begins.
struct Runs {
    /// First entry of the run holding entry i.
    start: Vec<u32>,
    /// Last entry of the run holding entry i.
    end: Vec<u32>,
    /// The smallest f32 whose index is at least i (−∞ for 0).
    at_least: Vec<f32>,
}

impl Runs {
    fn of(lut: &Lut) -> Runs {
        let e = lut.entries();
        let n = e.len();
        let same = |a: usize, b: usize| {
            e[a].to_array().map(f32::to_bits) == e[b].to_array().map(f32::to_bits)
        };
        let mut start = vec![0u32; n];
        for i in 1..n {
            start[i] = if same(i, i - 1) {
                start[i - 1]
            } else {
                i as u32
            };
        }
        let mut end = vec![(n - 1) as u32; n];
        for i in (0..n - 1).rev() {
            end[i] = if same(i, i + 1) { end[i + 1] } else { i as u32 };
        }
        let at_least = (0..n).map(|i| smallest_with_index(lut, i)).collect();
        Runs {
            start,
            end,
            at_least,
        }
    }

    /// The largest f32 whose index is at most `e` (+∞ for the last entry).
    fn at_most(&self, e: usize) -> f32 {
        match self.at_least.get(e + 1) {
            Some(&v) => from_key(to_key(v) - 1),
            None => f32::INFINITY,
        }
    }
}

/// The smallest non-NaN f32 `v` with `lut.index_of(v) >= i`, by bisection over the floats in
/// order: `index_of` is monotone (a subtraction, a multiply, a clamp and a rounding, each
/// non-decreasing), and +∞ reaches the last entry.
fn smallest_with_index(lut: &Lut, i: usize) -> f32 {
    let (mut lo, mut hi) = (to_key(f32::NEG_INFINITY), to_key(f32::INFINITY));
    if lut.index_of(f32::NEG_INFINITY) >= i {
        return f32::NEG_INFINITY;
    }
    // Invariant: index(lo) < i <= index(hi).
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if lut.index_of(from_key(mid)) >= i {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    from_key(hi)
}

/// A key whose unsigned order is the order of the non-NaN floats (−0 just below +0).
fn to_key(v: f32) -> u32 {
    let b = v.to_bits();
    if b >> 31 == 1 {
        !b
    } else {
        b | 1 << 31
    }
}

fn from_key(k: u32) -> f32 {
    f32::from_bits(if k >> 31 == 1 { k & !(1 << 31) } else { !k })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transfer::TransferFunction;
    use crate::volume::ValueRange;

    fn ramp_with_flat_top() -> Lut {
        // Opacity rises over the first half of the range and holds at 1 over the second, with
        // a white colour: the table's upper half is one run.
        let tf: TransferFunction = serde_json::from_str(
            r#"{"opacity": [[0.0, 0.0], [0.5, 1.0], [1.0, 1.0]],
                "color": [[0.0, [1, 1, 1]], [1.0, [1, 1, 1]]]}"#,
        )
        .unwrap();
        Lut::new(
            &tf,
            ValueRange {
                min: 0.0,
                max: 10.0,
            },
            1.0,
        )
    }

    #[test]
    fn the_thresholds_are_exact_run_starts() {
        let lut = ramp_with_flat_top();
        let runs = Runs::of(&lut);
        for i in [1, 7, 100, 2047, 2048, 3000, 4095] {
            let v = runs.at_least[i];
            assert!(lut.index_of(v) >= i, "entry {i}");
            assert!(lut.index_of(from_key(to_key(v) - 1)) < i, "entry {i}");
        }
        assert_eq!(runs.at_least[0], f32::NEG_INFINITY);
        assert_eq!(
            runs.start[4095], runs.start[3000],
            "the flat top is one run"
        );
        assert!(runs.start[4095] <= 2048);
        // The key order is the float order.
        let xs = [
            f32::NEG_INFINITY,
            -3.0,
            -1e-30,
            -0.0,
            0.0,
            1e-30,
            2.0,
            f32::INFINITY,
        ];
        for w in xs.windows(2) {
            assert!(to_key(w[0]) < to_key(w[1]), "{w:?}");
            assert_eq!(from_key(to_key(w[0])).to_bits(), w[0].to_bits());
        }
    }

    #[test]
    fn a_block_below_the_running_maximum_holds_nothing_that_shows() {
        let lut = ramp_with_flat_top();
        let data: Vec<f32> = (0..17 * 17 * 17).map(|i| (i % 11) as f32 * 0.9).collect();
        let cells = Macrocells::build(&data, [17; 3], crate::sample::Interpolation::Trilinear);
        let bounds = ExtremeBounds::build(&cells, &lut);
        for b in 0..cells.len() {
            // Any maximum past the threshold shows the same entry as one raised by the block's
            // own largest value; just below it, the block's largest value would show.
            let (hi, thr) = (cells.max[b], bounds.above[b]);
            assert!(thr <= hi);
            for m in [thr, thr + 0.5, 9.9] {
                if m >= thr {
                    assert_eq!(lut.lookup(m.max(hi)), lut.lookup(m), "block {b}, max {m}");
                }
            }
            let (lo, thr) = (cells.min[b], bounds.below[b]);
            for m in [thr, thr - 0.5, 0.0] {
                if m <= thr {
                    assert_eq!(lut.lookup(m.min(lo)), lut.lookup(m), "block {b}, min {m}");
                }
            }
        }
        assert!(lut.lookup(bounds.top) == lut.lookup(10.0) && bounds.top <= 5.01);
    }
}
