//! The skipping interval iterator: a 3D DDA [Amanatides–Woo] over the macrocell grid that
//! hands out the runs of occupied blocks a ray crosses.

use std::ops::ControlFlow;

use super::{Occupancy, BLOCK};
use crate::interval::{IndexRay, Interval, IntervalIterator};

/// Occupied stretches of a ray, each widened by `margin` (one step) at both ends so that
/// pre-integrated segments and isosurface brackets reaching over a block face are kept.
/// Stretches that the widening makes touch are merged, so no sample is handed out twice.
#[derive(Clone, Copy, Debug)]
pub struct SkipIntervals<'a> {
    /// Visible blocks.
    pub occupancy: &'a Occupancy,
    /// World distance added before and after each occupied run.
    pub margin: f32,
}

impl IntervalIterator for SkipIntervals<'_> {
    fn walk<V: FnMut(Interval) -> ControlFlow<()>>(
        &self,
        ray: &IndexRay,
        span: Interval,
        mut visit: V,
    ) -> ControlFlow<()> {
        let blocks = self.occupancy.blocks;
        let b = BLOCK as f32;
        let p0 = ray.at(span.t0);
        let mut cell = [0i64; 3];
        let mut step = [0i64; 3];
        let mut t_max = [f32::INFINITY; 3];
        let mut t_delta = [f32::INFINITY; 3];
        for a in 0..3 {
            let c = ((p0[a] / b).floor() as i64).clamp(0, blocks[a] as i64 - 1);
            cell[a] = c;
            let d = ray.direction[a];
            if d > 0.0 {
                step[a] = 1;
                t_delta[a] = b / d;
                t_max[a] = span.t0 + ((c + 1) as f32 * b - p0[a]) / d;
            } else if d < 0.0 {
                step[a] = -1;
                t_delta[a] = -b / d;
                t_max[a] = span.t0 + (c as f32 * b - p0[a]) / d;
            }
        }
        let margin = self.margin;
        let mut pending: Option<Interval> = None;
        let mut emit = |iv: Interval, pending: &mut Option<Interval>| -> ControlFlow<()> {
            let iv = Interval {
                t0: (iv.t0 - margin).max(span.t0),
                t1: (iv.t1 + margin).min(span.t1),
            };
            match pending {
                Some(p) if iv.t0 <= p.t1 => {
                    p.t1 = p.t1.max(iv.t1);
                    ControlFlow::Continue(())
                }
                _ => {
                    let previous = pending.replace(iv);
                    match previous {
                        Some(p) => visit(p),
                        None => ControlFlow::Continue(()),
                    }
                }
            }
        };
        let mut t = span.t0;
        let mut run: Option<f32> = None;
        loop {
            let occupied = self
                .occupancy
                .get(cell[0] as usize, cell[1] as usize, cell[2] as usize);
            let axis = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
                0
            } else if t_max[1] <= t_max[2] {
                1
            } else {
                2
            };
            let t_exit = t_max[axis].min(span.t1);
            match (occupied, run) {
                (true, None) => run = Some(t),
                (false, Some(start)) => {
                    emit(Interval { t0: start, t1: t }, &mut pending)?;
                    run = None;
                }
                _ => {}
            }
            if t_exit >= span.t1 {
                break;
            }
            cell[axis] += step[axis];
            if cell[axis] < 0 || cell[axis] >= blocks[axis] as i64 {
                break;
            }
            t = t_exit;
            t_max[axis] += t_delta[axis];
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
