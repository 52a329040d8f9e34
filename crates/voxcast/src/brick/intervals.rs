//! Skipping empty bricks: the stretches of a ray through bricks that are not empty, walked
//! brick by brick (a 3-D DDA over the brick grid), so that a sparse volume costs its occupied
//! bricks, not its extent.

use std::ops::ControlFlow;

use super::layout::BrickLayout;
use crate::interval::{IndexRay, Interval, IntervalIterator};

/// Hands a ray the stretches through bricks not marked empty, each widened by `margin` (a
/// step) so that no sample owned by such a brick is lost to rounding at brick faces;
/// overlapping stretches are merged, so no sample is handed out twice. Samples that the
/// widening takes in an empty brick reconstruct as its stand-in value, which adds nothing
/// (see `render/bricked.rs`).
pub struct BrickIntervals<'a> {
    layout: &'a BrickLayout,
    empty: &'a [bool],
    margin: f32,
}

impl<'a> BrickIntervals<'a> {
    /// The stretches through the bricks of `layout` not marked in `empty`.
    pub fn new(layout: &'a BrickLayout, empty: &'a [bool], margin: f32) -> Self {
        BrickIntervals {
            layout,
            empty,
            margin,
        }
    }
}

impl IntervalIterator for BrickIntervals<'_> {
    fn walk<V: FnMut(Interval) -> ControlFlow<()>>(
        &self,
        ray: &IndexRay,
        span: Interval,
        mut visit: V,
    ) -> ControlFlow<()> {
        if !(span.t0 < span.t1) {
            return ControlFlow::Continue(());
        }
        let size = self.layout.size as f32;
        let grid = self.layout.grid.map(|g| g as i64);
        let mut t = span.t0;
        let p = ray.at(t);
        let mut cell = [0i64; 3];
        let mut step = [0i64; 3];
        let mut t_max = [f32::INFINITY; 3];
        let mut t_delta = [f32::INFINITY; 3];
        for a in 0..3 {
            let c = ((p[a].max(0.0) / size) as i64).clamp(0, grid[a] - 1);
            cell[a] = c;
            let d = ray.direction[a];
            if d > 0.0 {
                step[a] = 1;
                t_max[a] = t + ((c + 1) as f32 * size - p[a]) / d;
                t_delta[a] = size / d;
            } else if d < 0.0 {
                step[a] = -1;
                t_max[a] = t + (c as f32 * size - p[a]) / d;
                t_delta[a] = -size / d;
            }
        }
        // The stretch being built, emitted once the next one cannot overlap it.
        let mut pending: Option<Interval> = None;
        let mut open: Option<f32> = None;
        let mut emit = |iv: Interval, pending: &mut Option<Interval>| -> ControlFlow<()> {
            match pending {
                Some(p) if iv.t0 <= p.t1 => {
                    p.t1 = p.t1.max(iv.t1);
                    ControlFlow::Continue(())
                }
                _ => match pending.replace(iv) {
                    Some(done) => visit(done),
                    None => ControlFlow::Continue(()),
                },
            }
        };
        loop {
            let b = self
                .layout
                .index([cell[0] as usize, cell[1] as usize, cell[2] as usize]);
            let full = !self.empty[b];
            if full && open.is_none() {
                open = Some(t);
            } else if !full {
                if let Some(s) = open.take() {
                    let iv = Interval {
                        t0: (s - self.margin).max(span.t0),
                        t1: (t + self.margin).min(span.t1),
                    };
                    emit(iv, &mut pending)?;
                }
            }
            let a = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
                0
            } else if t_max[1] <= t_max[2] {
                1
            } else {
                2
            };
            if !(t_max[a] < span.t1) {
                break;
            }
            t = t_max[a];
            cell[a] += step[a];
            t_max[a] += t_delta[a];
            if cell[a] < 0 || cell[a] >= grid[a] {
                break;
            }
        }
        if let Some(s) = open {
            let iv = Interval {
                t0: (s - self.margin).max(span.t0),
                t1: span.t1,
            };
            emit(iv, &mut pending)?;
        }
        match pending {
            Some(p) => visit(p),
            None => ControlFlow::Continue(()),
        }
    }
}
