//! Progressive refinement: which passes a request gets and how coarse the first one is.
//!
//! While input moves, the first pass keeps full resolution and lengthens the step (with
//! jittered starts so the larger step shows as fine noise, not banding) by as much as the
//! frame budget needs; only when a 4× step is not enough does it halve the resolution. The
//! estimate of a full-quality frame's cost is learned from every frame rendered (as VTK's
//! `AutoAdjustSampleDistances` does from the last frame time), so the coarse pass tracks
//! the scene, the view and the machine.

use std::time::{Duration, Instant};

/// The coarse passes a request may get, as (resolution divisor, step multiplier), in the order
/// they are tried: full resolution with a longer step first, half resolution only beyond a 4×
/// step. Few, so the tables are rebuilt only when the needed reduction changes class, not on
/// every frame.
const CLASSES: [(u32, f64); 9] = [
    (1, 1.5),
    (1, 2.0),
    (1, 3.0),
    (1, 4.0),
    (2, 1.0),
    (2, 1.5),
    (2, 2.0),
    (2, 3.0),
    (2, 4.0),
];

/// How long a class's own measured time stands for it: the view and the transfer function
/// change what a frame costs, so an older measurement gives way to the full-frame estimate.
const FRESH: Duration = Duration::from_secs(2);

/// A class's measured render time.
#[derive(Clone, Copy, Debug)]
struct Measured {
    ms: f64,
    at: Instant,
}

/// How one pass renders.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pass {
    /// The scene's step times this.
    pub step_factor: f64,
    /// Image size divided by this (1 or 2).
    pub scale: u32,
    /// Jittered ray starts (coarse passes only).
    pub jitter: bool,
    /// The full-quality frame: the scene as given, sent lossless.
    pub full: bool,
    /// Wait this long for newer input before starting (the refinement after a drag).
    pub wait_ms: u64,
}

impl Pass {
    /// The full-quality pass.
    pub const FULL: Pass = Pass {
        step_factor: 1.0,
        scale: 1,
        jitter: false,
        full: true,
        wait_ms: 0,
    };

    /// How many times cheaper than the full frame this pass is expected to be.
    pub fn reduction(&self) -> f64 {
        self.step_factor * (self.scale * self.scale) as f64
    }
}

/// The frame-time budget and what frames were learned to cost: a full-quality frame (from
/// every pass, scaled by its reduction, as VTK's `AutoAdjustSampleDistances` learns from the
/// last frame time), and each coarse class on its own, because a class's cost is not the full
/// frame's divided by its reduction (a half-resolution frame keeps its per-ray overheads; a
/// longer step skips differently).
#[derive(Clone, Debug)]
pub struct Budget {
    /// Milliseconds a coarse pass should take to render.
    pub target_ms: f64,
    /// Milliseconds to wait after interactive input before refining.
    pub settle_ms: u64,
    /// Estimated milliseconds of a full-quality frame at the current view (`None` until a
    /// frame was timed).
    full_ms: Option<f64>,
    /// The last measured time of each of [`CLASSES`].
    classes: [Option<Measured>; CLASSES.len()],
}

impl Budget {
    /// A budget of `target_ms` per coarse frame.
    pub fn new(target_ms: f64, settle_ms: u64) -> Budget {
        Budget {
            target_ms,
            settle_ms,
            full_ms: None,
            classes: [None; CLASSES.len()],
        }
    }

    /// The estimate of a full-quality frame, ms.
    pub fn full_ms(&self) -> Option<f64> {
        self.full_ms
    }

    /// Learns from a pass that took `ms` to render.
    pub fn observe(&mut self, pass: &Pass, ms: f64) {
        self.observe_at(pass, ms, Instant::now());
    }

    /// [`Budget::observe`] at a given time.
    fn observe_at(&mut self, pass: &Pass, ms: f64, now: Instant) {
        let smooth = |old: f64| 0.5 * old + 0.5 * ms;
        let full = ms * pass.reduction();
        self.full_ms = Some(match self.full_ms {
            // Smoothed, but quick to follow: a rotation changes the cost frame by frame.
            Some(old) => 0.5 * old + 0.5 * full,
            None => full,
        });
        let class = CLASSES
            .iter()
            .position(|&(scale, step)| scale == pass.scale && step == pass.step_factor);
        if let Some(i) = class {
            let old = self.classes[i].filter(|m| now.duration_since(m.at) < FRESH);
            self.classes[i] = Some(Measured {
                ms: old.map_or(ms, |m| smooth(m.ms)),
                at: now,
            });
        }
    }

    /// The coarse pass that fits the budget, or `None` when the full frame already does.
    pub fn coarse(&self) -> Option<Pass> {
        self.coarse_at(Instant::now())
    }

    /// [`Budget::coarse`] at a given time: the first class whose expected time (its own
    /// fresh measurement, else the full frame's divided by its reduction) fits the target;
    /// the coarsest when none does.
    fn coarse_at(&self, now: Instant) -> Option<Pass> {
        let full = self.full_ms?;
        if full <= self.target_ms {
            return None;
        }
        let expected = |i: usize| {
            let (scale, step) = CLASSES[i];
            self.classes[i]
                .filter(|m| now.duration_since(m.at) < FRESH)
                .map_or(full / (step * (scale * scale) as f64), |m| m.ms)
        };
        let i = (0..CLASSES.len())
            .find(|&i| expected(i) <= self.target_ms)
            .unwrap_or(CLASSES.len() - 1);
        let (scale, step_factor) = CLASSES[i];
        Some(Pass {
            step_factor,
            scale,
            jitter: true,
            full: false,
            wait_ms: 0,
        })
    }

    /// The passes of a request: a coarse one first when the full frame would miss the
    /// budget, then the full-quality frame (after `settle_ms` without newer input when the
    /// input is still moving). `repeat` is a request whose view equals the one before (input
    /// has stopped on the last coarse frame): straight to the full frame.
    pub fn passes(&self, interactive: bool, repeat: bool) -> Vec<Pass> {
        let mut passes = Vec::with_capacity(2);
        if !repeat {
            passes.extend(self.coarse());
        }
        let wait_ms = if interactive && !passes.is_empty() {
            self.settle_ms
        } else {
            0
        };
        passes.push(Pass {
            wait_ms,
            ..Pass::FULL
        });
        passes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_frame_is_full_quality_and_teaches_the_budget() {
        let mut b = Budget::new(40.0, 150);
        assert_eq!(b.passes(true, false), vec![Pass::FULL]);
        b.observe(&Pass::FULL, 100.0);
        let p = b.passes(true, false);
        assert_eq!(p.len(), 2);
        assert_eq!((p[0].step_factor, p[0].scale, p[0].jitter), (3.0, 1, true));
        assert_eq!(
            p[1],
            Pass {
                wait_ms: 150,
                ..Pass::FULL
            }
        );
        // Input stopped on the same view: no second coarse frame.
        assert_eq!(b.passes(false, true), vec![Pass::FULL]);
        // A one-off edit refines at once.
        assert_eq!(b.passes(false, false)[1].wait_ms, 0);
    }

    #[test]
    fn resolution_halves_only_beyond_a_four_times_step() {
        let mut b = Budget::new(40.0, 150);
        b.observe(&Pass::FULL, 150.0);
        assert_eq!(b.coarse().map(|p| (p.step_factor, p.scale)), Some((4.0, 1)));
        let mut b = Budget::new(40.0, 150);
        b.observe(&Pass::FULL, 400.0);
        assert_eq!(b.coarse().map(|p| (p.step_factor, p.scale)), Some((3.0, 2)));
        let mut b = Budget::new(40.0, 150);
        b.observe(&Pass::FULL, 30.0);
        assert_eq!(b.coarse(), None);
    }

    #[test]
    fn a_class_measured_slower_than_its_share_gives_way_to_a_coarser_one_while_fresh() {
        let t0 = Instant::now();
        let mut b = Budget::new(40.0, 150);
        b.observe_at(&Pass::FULL, 100.0, t0);
        let three = b.coarse_at(t0).unwrap();
        assert_eq!((three.step_factor, three.scale), (3.0, 1));
        // It took 45 ms, not 33: the next frame takes the 4x step (expected 117.5 / 4).
        b.observe_at(&three, 45.0, t0);
        assert_eq!(b.full_ms(), Some(117.5));
        let four = b.coarse_at(t0).unwrap();
        assert_eq!((four.step_factor, four.scale), (4.0, 1));
        // Its own 50 ms rules the 4x step out as well: half resolution next (158.75 / 4).
        b.observe_at(&four, 50.0, t0);
        let next = b.coarse_at(t0).unwrap();
        assert_eq!((next.step_factor, next.scale), (1.0, 2));
        // Measurements go stale: two seconds on, the classes are expected from the full
        // estimate again.
        let later = t0 + FRESH;
        let full = b.full_ms().unwrap();
        let first = CLASSES
            .iter()
            .find(|&&(sc, st)| full / (st * (sc * sc) as f64) <= 40.0)
            .unwrap();
        let p = b.coarse_at(later).unwrap();
        assert_eq!((p.scale, p.step_factor), *first);
    }

    #[test]
    fn coarse_frame_times_update_the_full_estimate() {
        let mut b = Budget::new(40.0, 150);
        b.observe(&Pass::FULL, 100.0);
        let coarse = b.coarse().unwrap();
        b.observe(&coarse, 20.0); // cheaper than expected: 60 ms full
        assert_eq!(b.full_ms(), Some(80.0));
    }
}
