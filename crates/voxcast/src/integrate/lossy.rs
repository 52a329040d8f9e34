//! The lossy pyramid techniques of [DH92] in front-to-back compositing: presence and
//! homogeneity acceleration (one sample of a coarser mean level across a pyramid cell that is
//! nearly transparent or nearly uniform) and β-acceleration (coarser levels and longer steps
//! as transmittance falls). A ray takes this path only when one of them is on (the choice is
//! made once per ray, in [`Integrator::integrate`]), so the plain loop is untouched.
//!
//! Every sample still stands for whole segments of the ray's [`Lattice`]: a coarse sample
//! replaces n consecutive segments and its opacity is corrected for their length,
//! α = 1 − (1 − α_step)ⁿ, so the optical depth of the distance covered is kept. Where no
//! cell qualifies, the samples are exactly the plain path's, so thresholds of 0 reproduce its
//! image bit for bit.

use std::ops::ControlFlow;

use glam::{Vec3A, Vec4};

use super::{Integrator, Lattice, RayInput};
use crate::accel::{Pyramid, PyramidClass};
use crate::interval::{Interval, IntervalIterator};
use crate::sample::Field;
use crate::shade::RayShader;

/// The pyramids and thresholds of the lossy techniques, resolved per frame.
#[derive(Clone, Copy, Debug)]
pub struct Lossy<'a> {
    /// Mean, min and max levels of the volume.
    pub pyramid: &'a Pyramid,
    /// Per-cell maximum opacity and RGBα range under the current transfer function.
    pub class: &'a PyramidClass,
    /// Presence acceleration: cells with max α below this take one coarse sample (0 = off).
    pub presence: f32,
    /// Homogeneity acceleration: cells with RGBα range below this take one coarse sample.
    pub homogeneity: f32,
    /// β-acceleration: transmittance below which rays use level 1 (halving per level; 0 = off).
    pub beta: f32,
}

impl Lossy<'_> {
    /// The coarsest level (0 = none) whose cell around `p` (at distance `t`) passes presence
    /// or homogeneity, and where the ray leaves that cell (for 0: the failing level-1 cell).
    /// Both criteria only grow with the level (a parent's bounds hold its children's), so the
    /// climb stops at the first failure.
    #[inline]
    fn region(&self, p: Vec3A, input: &RayInput, t: f32, inv: Vec3A) -> (usize, f32) {
        let mut level = 0;
        let mut cell = self.pyramid.level(1).cell_of(p);
        while level < self.pyramid.len() {
            let l = self.pyramid.level(level + 1);
            let c = l.cell_of(p);
            let i = l.index(c[0], c[1], c[2]);
            let ok = self.class.max_alpha[level][i] < self.presence
                || self.class.range[level][i] < self.homogeneity;
            if !ok {
                break;
            }
            cell = c;
            level += 1;
        }
        let (lo, hi) = self.pyramid.level(level.max(1)).cell_box(cell);
        (level, box_exit(input, t, lo, hi, inv))
    }

    /// The β level for transmittance `t`: 1 below `beta`, one more at each halving.
    #[inline]
    fn beta_level(&self, transmittance: f32) -> usize {
        let mut level = 0;
        let mut below = self.beta;
        while level < self.pyramid.len() && transmittance < below {
            level += 1;
            below *= 0.5;
        }
        level
    }
}

/// Where the ray (inverse index-space direction `inv`) leaves the closed box `[lo, hi]` it
/// is inside at `t`.
#[inline]
fn box_exit(input: &RayInput, t: f32, lo: Vec3A, hi: Vec3A, inv: Vec3A) -> f32 {
    let p = input.ray.at(t);
    let d = input.ray.direction;
    let mut exit = f32::INFINITY;
    for a in 0..3 {
        if d[a] > 0.0 {
            exit = exit.min(t + (hi[a] - p[a]) * inv[a]);
        } else if d[a] < 0.0 {
            exit = exit.min(t + (lo[a] - p[a]) * inv[a]);
        }
    }
    exit
}

impl Integrator<'_> {
    /// One classified, opacity-corrected, shaded sample of mean level `level` standing for
    /// the stretch `[t0, t0 + len]` (post-classified: the level holds values, not colours).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn coarse_segment(
        &self,
        pyramid: &Pyramid,
        level: usize,
        input: &RayInput,
        shader: Option<&RayShader>,
        t0: f32,
        len: f32,
    ) -> Vec4 {
        let l = pyramid.level(level);
        let p = input.ray.at(t0 + 0.5 * len);
        let mut c = self.lut.lookup(l.value(p));
        if c.w > 0.0 {
            let n = len / self.step;
            // Whole segments (all but a ray's last stretch): repeated squaring, not powf.
            let keep = if n == n.round() {
                (1.0 - c.w.min(1.0)).powi(n as i32)
            } else {
                (1.0 - c.w.min(1.0)).powf(n)
            };
            let a = 1.0 - keep;
            c *= a / c.w;
            if self.shader.is_some() || self.gradient_opacity.is_some() {
                let g = l.gradient(p, self.inv_two_spacing);
                if let Some(go) = self.gradient_opacity {
                    c *= go.factor(g.length());
                }
                if let Some(shader) = shader {
                    let g = crate::clip::shading_gradient(input.cut_face, t0 + 0.5 * len, g);
                    c = shader.shade(c, g, self.min_gradient);
                }
            }
        }
        c
    }

    /// Front-to-back compositing with the lossy techniques of `self.lossy`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn composite_lossy<F: Field, I: IntervalIterator>(
        &self,
        lossy: &Lossy,
        field: &F,
        intervals: &I,
        input: &RayInput,
        lattice: &Lattice,
        span: Interval,
        samples: &mut u64,
    ) -> Vec4 {
        let shader = self.shader.map(|s| s.along(input.view));
        let mut cache = (f32::NAN, 0.0);
        let mut colour = Vec4::ZERO;
        let mut transmittance = 1.0f32;
        let mut draws = 0u64;
        let floor = 1.0 - self.termination;
        let step = lattice.step;
        let base = input.ray.at(lattice.offset * step);
        let delta = input.ray.direction * step;
        let regions = lossy.presence > 0.0 || lossy.homogeneity > 0.0;
        let plain = self.classification == crate::transfer::Classification::Post
            && shader.is_none()
            && self.gradient_opacity.is_none();
        let inv = input.ray.direction.recip();
        let _ = intervals.walk(&input.ray, span, |iv| {
            let range = lattice.segments(iv);
            let mut k = range.start;
            while k < range.end {
                let (t, _) = lattice.sample(k);
                let p = if k < lattice.full {
                    base + delta * k as f32
                } else {
                    input.ray.at(t)
                };
                let beta = if lossy.beta > 0.0 {
                    lossy.beta_level(transmittance)
                } else {
                    0
                };
                let (region, exit) = if regions {
                    lossy.region(p, input, t, inv)
                } else {
                    (0, f32::INFINITY)
                };
                // How many segments the next sample stands for, and at which level; a region
                // that fails at level 1 is sampled finely up to its exit (one check per cell).
                let (n, level) = if region > 0 && region >= beta {
                    let end = lattice.segments(Interval { t0: t, t1: exit }).end;
                    (end.saturating_sub(k).max(1), region)
                } else if beta > 0 {
                    (1u32 << beta, beta)
                } else {
                    let end = lattice.segments(Interval { t0: t, t1: exit }).end;
                    (end.saturating_sub(k).max(1), 0)
                };
                let n = n.min(range.end - k);
                if level > 0 && n > 1 {
                    let t0 = k as f32 * step;
                    let len = if k + n <= lattice.full {
                        n as f32 * step
                    } else {
                        (lattice.full - k) as f32 * step + lattice.last
                    };
                    let c =
                        self.coarse_segment(lossy.pyramid, level, input, shader.as_ref(), t0, len);
                    k += n;
                    *samples += 1;
                    let carry = (&mut colour, &mut transmittance);
                    if self.composite_sample(c, carry, floor, input.random, &mut draws) {
                        return ControlFlow::Break(());
                    }
                    continue;
                }
                // Fine samples, exactly the plain path's, until the run ends or β would
                // coarsen (a lone segment gains nothing from a coarse value).
                let end = k + n;
                let mut kf = k as f32;
                while k < end {
                    let c = if plain && k < lattice.full {
                        self.lut.lookup(field.value(base + delta * kf))
                    } else {
                        let (t, len) = lattice.sample(k);
                        let p = if k < lattice.full {
                            base + delta * kf
                        } else {
                            input.ray.at(t)
                        };
                        self.segment(
                            field,
                            input,
                            shader.as_ref(),
                            lattice,
                            t,
                            len,
                            p,
                            &mut cache,
                        )
                    };
                    k += 1;
                    kf += 1.0;
                    *samples += 1;
                    let carry = (&mut colour, &mut transmittance);
                    if self.composite_sample(c, carry, floor, input.random, &mut draws) {
                        return ControlFlow::Break(());
                    }
                    if transmittance < lossy.beta {
                        break;
                    }
                }
            }
            ControlFlow::Continue(())
        });
        colour
    }
}
