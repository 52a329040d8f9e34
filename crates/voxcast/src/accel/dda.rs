//! The skipping interval iterator: a 3D DDA [Amanatides–Woo] over the macrocell grid that
//! hands out the runs of occupied blocks a ray crosses; with proximity clouds [CS94] it jumps
//! across empty space in one step per distance-map entry instead of one per block.

use std::ops::ControlFlow;

use super::{Occupancy, BLOCK, SUB};
use crate::interval::{IndexRay, Interval, IntervalIterator};

/// Occupied stretches of a ray, each widened by `margin` (one step) at both ends so that
/// pre-integrated segments and isosurface brackets reaching over a block face are kept.
/// Stretches that the widening makes touch are merged, so no sample is handed out twice.
#[derive(Clone, Copy, Debug)]
pub struct SkipIntervals<'a> {
    /// Visible blocks (and, for proximity clouds, their distance map).
    pub occupancy: &'a Occupancy,
    /// World distance added before and after each occupied run.
    pub margin: f32,
}

/// A ray as the walk uses it: with each axis's reciprocal direction worked out once, so
/// crossing a face costs a multiply, not a division. An axis the ray runs parallel to (or
/// nearly: a reciprocal past f32's range) has no faces to cross.
pub(super) struct WalkRay<'a> {
    pub(super) ray: &'a IndexRay,
    /// 1 / direction per axis, 0 where the ray never crosses that axis's faces.
    pub(super) inv: [f32; 3],
}

impl<'a> WalkRay<'a> {
    pub(super) fn new(ray: &'a IndexRay) -> WalkRay<'a> {
        let inv = [0, 1, 2].map(|a| {
            let r = 1.0 / ray.direction[a];
            if r.is_finite() {
                r
            } else {
                0.0
            }
        });
        WalkRay { ray, inv }
    }

    /// The walk along the opposite direction (the reciprocals negate exactly).
    fn reversed(&self, ray: &'a IndexRay) -> WalkRay<'a> {
        WalkRay {
            ray,
            inv: self.inv.map(|r| -r),
        }
    }

    /// The distance from `t` (where the ray is at `p[axis]`) to the plane `axis = bound`.
    #[inline(always)]
    fn to_plane(&self, t: f32, p: f32, axis: usize, bound: f32) -> f32 {
        t + (bound - p) * self.inv[axis]
    }
}

/// The DDA's state at one block: its coordinates and the distances to the next face per axis.
pub(super) struct Walker {
    pub(super) cell: [i64; 3],
    pub(super) step: [i64; 3],
    pub(super) t_max: [f32; 3],
    pub(super) t_delta: [f32; 3],
}

impl Walker {
    /// Starts the walk at distance `t` along `ray`.
    pub(super) fn at(ray: &WalkRay, t: f32, blocks: [usize; 3]) -> Walker {
        let b = BLOCK as f32;
        let p = ray.ray.at(t);
        let mut w = Walker {
            cell: [0; 3],
            step: [0; 3],
            t_max: [f32::INFINITY; 3],
            t_delta: [f32::INFINITY; 3],
        };
        for a in 0..3 {
            // Truncation, not floor (a libm call without SSE4.1): they differ only below 0,
            // which the clamp sends to block 0 either way.
            let c = ((p[a] * (1.0 / b)) as i64).clamp(0, blocks[a] as i64 - 1);
            w.cell[a] = c;
            let r = ray.inv[a];
            if r > 0.0 {
                w.step[a] = 1;
                w.t_delta[a] = b * r;
                w.t_max[a] = ray.to_plane(t, p[a], a, (c + 1) as f32 * b);
            } else if r < 0.0 {
                w.step[a] = -1;
                w.t_delta[a] = -b * r;
                w.t_max[a] = ray.to_plane(t, p[a], a, c as f32 * b);
            }
        }
        w
    }

    /// Where the ray leaves the cube of blocks within `radius` (Chebyshev) of the current one.
    fn cube_exit(&self, ray: &WalkRay, t: f32, radius: i64) -> f32 {
        let b = BLOCK as f32;
        let p = ray.ray.at(t);
        let mut exit = f32::INFINITY;
        for a in 0..3 {
            let r = ray.inv[a];
            let bound = if r > 0.0 {
                (self.cell[a] + radius + 1) as f32 * b
            } else if r < 0.0 {
                (self.cell[a] - radius) as f32 * b
            } else {
                continue;
            };
            exit = exit.min(ray.to_plane(t, p[a], a, bound));
        }
        exit
    }
}

impl IntervalIterator for SkipIntervals<'_> {
    /// The first stretch's start from a walk forward, the last one's end from a walk back
    /// from the exit: each stops at the first visible block it meets (with proximity clouds,
    /// in a few steps through empty space), so the occupied middle is never walked. The
    /// reversed walk rounds its block faces differently from the forward one by a few ulps,
    /// which a hundredth of the margin covers.
    fn bounds(&self, ray: &IndexRay, span: Interval) -> Option<Interval> {
        let first = |ray: &WalkRay, span: Interval| {
            let mut t0 = None;
            let _ = self.runs(ray, span, true, |iv| {
                t0 = Some(iv.t0);
                ControlFlow::Break(())
            });
            t0
        };
        let forward = WalkRay::new(ray);
        let t0 = first(&forward, span)?;
        let back = IndexRay {
            origin: ray.at(span.t1),
            direction: -ray.direction,
        };
        let back = forward.reversed(&back);
        let length = span.t1 - span.t0;
        // A hundredth of the margin more covers the reversed walk's rounding, so the bounds
        // hold every stretch exactly as the forward walk hands it out.
        let slack = 0.01 * self.margin;
        let t1 = first(
            &back,
            Interval {
                t0: 0.0,
                t1: length,
            },
        )
        .map_or(span.t1, |t| span.t1 - t + slack)
        .min(span.t1);
        (t0 < t1).then_some(Interval { t0, t1 })
    }

    fn walk<V: FnMut(Interval) -> ControlFlow<()>>(
        &self,
        ray: &IndexRay,
        span: Interval,
        visit: V,
    ) -> ControlFlow<()> {
        self.runs(&WalkRay::new(ray), span, false, visit)
    }
}

impl SkipIntervals<'_> {
    /// The walk: hands `visit` each occupied stretch, widened and merged; with `first_only`,
    /// only the first one's start (the stretch `[start, start]`) as soon as the walk meets
    /// it, and stops.
    #[inline]
    fn runs<V: FnMut(Interval) -> ControlFlow<()>>(
        &self,
        walk: &WalkRay,
        span: Interval,
        first_only: bool,
        mut visit: V,
    ) -> ControlFlow<()> {
        let blocks = self.occupancy.blocks;
        let margin = self.margin;
        let mut pending: Option<Interval> = None;
        let mut emit = |iv: Interval, pending: &mut Option<Interval>| -> ControlFlow<()> {
            let iv = Interval {
                t0: (iv.t0 - margin).max(span.t0),
                t1: (iv.t1 + margin).min(span.t1),
            };
            if first_only {
                return visit(iv);
            }
            match pending {
                Some(p) if iv.t0 <= p.t1 => {
                    p.t1 = p.t1.max(iv.t1);
                    ControlFlow::Continue(())
                }
                _ => match pending.replace(iv) {
                    Some(p) => visit(p),
                    None => ControlFlow::Continue(()),
                },
            }
        };
        let ray = walk.ray;
        let mut t = span.t0;
        let mut w = Walker::at(walk, t, blocks);
        let mut run: Option<f32> = None;
        // A stretch from `t` on is (in)visible: open or close the current run.
        let mut mark =
            |visible: bool, t: f32, run: &mut Option<f32>, pending: &mut Option<Interval>| {
                match (visible, *run) {
                    (true, None) if first_only => {
                        return emit(Interval { t0: t, t1: t }, pending);
                    }
                    (true, None) => *run = Some(t),
                    (false, Some(start)) => {
                        *run = None;
                        return emit(Interval { t0: start, t1: t }, pending);
                    }
                    _ => {}
                }
                ControlFlow::Continue(())
            };
        loop {
            let [i, j, k] = w.cell.map(|c| c as usize);
            let occupied = self.occupancy.get(i, j, k);
            let mask = if occupied {
                self.occupancy.mask(i, j, k)
            } else {
                0
            };
            if mask == 0xff || !occupied {
                mark(occupied, t, &mut run, &mut pending)?;
            } else {
                // Part of the block is visible: walk its 2×2×2 sub-blocks up to its exit.
                let exit = w.t_max[0].min(w.t_max[1]).min(w.t_max[2]).min(span.t1);
                let p = ray.at(t);
                let sub = SUB as f32;
                let mut s = [0usize; 3];
                let mut cross = [f32::INFINITY; 3];
                for a in 0..3 {
                    let mid = (2 * w.cell[a] + 1) as f32 * sub;
                    s[a] = (p[a] >= mid) as usize;
                    let r = walk.inv[a];
                    if (s[a] == 0 && r > 0.0) || (s[a] == 1 && r < 0.0) {
                        cross[a] = walk.to_plane(t, p[a], a, mid);
                    }
                }
                let mut ts = t;
                loop {
                    let bit = s[0] + 2 * s[1] + 4 * s[2];
                    mark(mask >> bit & 1 != 0, ts, &mut run, &mut pending)?;
                    let a = if cross[0] <= cross[1] && cross[0] <= cross[2] {
                        0
                    } else if cross[1] <= cross[2] {
                        1
                    } else {
                        2
                    };
                    if !(cross[a] < exit) {
                        break;
                    }
                    ts = cross[a].max(ts);
                    s[a] ^= 1;
                    cross[a] = f32::INFINITY;
                }
            }
            if !occupied {
                let distance = self.occupancy.distance(i, j, k);
                if distance >= 2 {
                    // Proximity cloud: every block within distance − 1 is empty, so the ray
                    // may leave that whole cube at once.
                    let exit = w.cube_exit(walk, t, distance as i64 - 1);
                    if exit >= span.t1 {
                        break;
                    }
                    if exit > t {
                        t = exit;
                        w = Walker::at(walk, t, blocks);
                        continue;
                    }
                }
            }
            let axis = if w.t_max[0] <= w.t_max[1] && w.t_max[0] <= w.t_max[2] {
                0
            } else if w.t_max[1] <= w.t_max[2] {
                1
            } else {
                2
            };
            let t_exit = w.t_max[axis].min(span.t1);
            if t_exit >= span.t1 {
                break;
            }
            w.cell[axis] += w.step[axis];
            if w.cell[axis] < 0 || w.cell[axis] >= blocks[axis] as i64 {
                break;
            }
            t = t_exit;
            w.t_max[axis] += w.t_delta[axis];
        }
        if let Some(start) = run {
            emit(
                Interval {
                    t0: start,
                    t1: span.t1,
                },
                &mut pending,
            )?;
        }
        match pending {
            Some(p) => visit(p),
            None => ControlFlow::Continue(()),
        }
    }
}
