//! Progressive refinement: which passes a request gets and how coarse the first one is.
//!
//! While input moves, the first pass keeps full resolution and lengthens the step (with
//! jittered starts so the larger step shows as fine noise, not banding) by as much as the
//! frame budget needs; only when a 4× step is not enough does it halve the resolution. The
//! estimate of a full-quality frame's cost is learned from every frame rendered (as VTK's
//! `AutoAdjustSampleDistances` does from the last frame time), so the coarse pass tracks
//! the scene, the view and the machine.

/// The step multipliers a coarse pass uses (few, so the tables are rebuilt only when the
/// needed reduction changes class, not on every frame).
const STEP_FACTORS: [f64; 5] = [1.0, 1.5, 2.0, 3.0, 4.0];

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

/// The frame-time budget and the learned cost of a full-quality frame.
#[derive(Clone, Debug)]
pub struct Budget {
    /// Milliseconds a coarse pass should take to render.
    pub target_ms: f64,
    /// Milliseconds to wait after interactive input before refining.
    pub settle_ms: u64,
    /// Estimated milliseconds of a full-quality frame at the current view (`None` until a
    /// frame was timed).
    full_ms: Option<f64>,
}

impl Budget {
    /// A budget of `target_ms` per coarse frame.
    pub fn new(target_ms: f64, settle_ms: u64) -> Budget {
        Budget {
            target_ms,
            settle_ms,
            full_ms: None,
        }
    }

    /// The estimate of a full-quality frame, ms.
    pub fn full_ms(&self) -> Option<f64> {
        self.full_ms
    }

    /// Learns from a pass that took `ms` to render.
    pub fn observe(&mut self, pass: &Pass, ms: f64) {
        let full = ms * pass.reduction();
        self.full_ms = Some(match self.full_ms {
            // Smoothed, but quick to follow: a rotation changes the cost frame by frame.
            Some(old) => 0.5 * old + 0.5 * full,
            None => full,
        });
    }

    /// The coarse pass that fits the budget, or `None` when the full frame already does.
    pub fn coarse(&self) -> Option<Pass> {
        let full = self.full_ms?;
        let need = full / self.target_ms;
        if need <= 1.0 {
            return None;
        }
        let max = STEP_FACTORS[STEP_FACTORS.len() - 1];
        let (scale, need) = if need <= max {
            (1, need)
        } else {
            (2, need / 4.0)
        };
        let step_factor = STEP_FACTORS
            .iter()
            .copied()
            .find(|&f| f >= need)
            .unwrap_or(max);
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
    fn coarse_frame_times_update_the_full_estimate() {
        let mut b = Budget::new(40.0, 150);
        b.observe(&Pass::FULL, 100.0);
        let coarse = b.coarse().unwrap();
        b.observe(&coarse, 20.0); // cheaper than expected: 60 ms full
        assert_eq!(b.full_ms(), Some(80.0));
    }
}
