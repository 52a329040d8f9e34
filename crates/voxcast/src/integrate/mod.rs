//! Integration: how the samples along one ray become a pixel (the modes of the paper's §2.1).
//!
//! Every integrator samples the ray on one fixed lattice ([`Lattice`]) over the stretches an
//! [`IntervalIterator`] hands it, so skipping empty space moves no sample. Colours are
//! opacity-weighted (premultiplied) RGBA throughout.

mod channels;
mod composite;
mod isosurface;
mod label;
mod lossy;
mod packet;
mod projection;
mod runs;
mod shade8;
mod two_d;

pub use lossy::Lossy;
pub use packet::LANES;
pub use projection::Projected;

use glam::{Vec3A, Vec4};

use crate::accel::{CellMask, ExtremeBounds};
use crate::interval::{IndexRay, Interval, IntervalIterator};
use crate::sample::Field;
use crate::scene::{Compositing, Mode, Refinement};
use crate::shade::Shader;
use crate::transfer::{Classification, Lut, PreIntegrated, Table2d};

/// The fixed sample positions of one ray: segments of one step from its entry (t = 0), the
/// last one shortened to end at the exit; each segment is sampled at `offset` (0.5 = its
/// midpoint, or a jittered fraction) of its length.
#[derive(Clone, Copy, Debug)]
pub struct Lattice {
    /// World distance between samples.
    pub step: f32,
    /// Where in each segment the sample sits, in [0, 1).
    pub offset: f32,
    /// Full segments inside the ray's span.
    pub full: u32,
    /// Length of the shortened last segment (0 when the span is a whole number of steps).
    pub last: f32,
}

impl Lattice {
    /// The lattice of a ray whose span inside the volume is `[0, length]`.
    #[inline]
    pub fn new(length: f32, step: f32, offset: f32) -> Lattice {
        let n = (length / step).floor();
        let full = n as u32;
        let last = (length - n * step).max(0.0);
        // Drop slivers: a last segment under a thousandth of a step carries nothing visible.
        let last = if last > step * 1e-3 { last } else { 0.0 };
        Lattice {
            step,
            offset,
            full,
            last,
        }
    }

    /// Number of segments (samples).
    #[inline]
    pub fn count(&self) -> u32 {
        self.full + (self.last > 0.0) as u32
    }

    /// Distance and length of segment `k`'s sample.
    #[inline(always)]
    pub fn sample(&self, k: u32) -> (f32, f32) {
        if k < self.full {
            ((k as f32 + self.offset) * self.step, self.step)
        } else {
            (
                self.full as f32 * self.step + self.offset * self.last,
                self.last,
            )
        }
    }

    /// The segments whose samples fall inside `iv`.
    #[inline]
    pub fn segments(&self, iv: Interval) -> std::ops::Range<u32> {
        let first = ceil_u32(iv.t0 / self.step - self.offset).min(self.count());
        let mut end = floor_u32_plus_one(iv.t1 / self.step - self.offset).min(self.full);
        // The shortened last segment's sample is off the step lattice: decide it directly.
        if self.last > 0.0 && end == self.full {
            let t = self.sample(self.full).0;
            if t >= iv.t0 && t <= iv.t1 {
                end = self.full + 1;
            }
        }
        first..end.max(first)
    }
}

/// `x.ceil().max(0.0) as u32` without the libm call that `ceil` is on baseline x86_64 (no
/// SSE4.1): truncate, then round up a fraction. NaN gives 0, as before.
#[inline(always)]
fn ceil_u32(x: f32) -> u32 {
    if !(x > 0.0) {
        return 0;
    }
    let t = x as u32; // saturating
    if (t as f32) < x {
        t.saturating_add(1)
    } else {
        t
    }
}

/// `(x.floor() + 1.0).max(0.0) as u32` likewise (equal for |x| < 2^24, all a lattice holds).
#[inline(always)]
fn floor_u32_plus_one(x: f32) -> u32 {
    if x >= 0.0 {
        (x as u32).saturating_add(1)
    } else {
        0
    }
}

/// Everything an integrator needs besides the field and the ray, resolved per frame.
pub struct Integrator<'a> {
    /// The mode.
    pub mode: Mode,
    /// Compositing order for `Composite`.
    pub compositing: Compositing,
    /// Classification for `Composite`.
    pub classification: Classification,
    /// Early termination threshold on accumulated opacity (1 = off).
    pub termination: f32,
    /// Sample distance, world units.
    pub step: f32,
    /// The transfer function for one step (opacity corrected).
    pub lut: &'a Lut,
    /// The transfer function uncorrected (MIP, MinIP, average, isosurface colour).
    pub display_lut: &'a Lut,
    /// Pre-integrated table, when classification is `Preintegrated`.
    pub preintegrated: Option<&'a PreIntegrated>,
    /// Shading, when enabled.
    pub shader: Option<Shader>,
    /// Gradient-opacity factors over normalized gradient magnitude, when enabled.
    pub gradient_opacity: Option<&'a GradientOpacity>,
    /// The 2D transfer function, when the scene has one: it classifies composite samples
    /// instead of `lut` and `gradient_opacity`.
    pub two_d: Option<&'a Table2d>,
    /// 1 / (2 · spacing) per axis: turns index-space central differences into world gradients.
    pub inv_two_spacing: Vec3A,
    /// Gradients below this length count as vanishing (scaled to the data's values).
    pub min_gradient: f32,
    /// Isosurface value, data units.
    pub iso_value: f32,
    /// Isosurface refinement.
    pub refinement: Refinement,
    /// Russian roulette: (transmittance below which rays play, survival probability).
    pub roulette: Option<(f32, f32)>,
    /// The lossy pyramid techniques (presence, homogeneity, β), when any is on.
    pub lossy: Option<Lossy<'a>>,
    /// Sub-block visibility under `lut`: packets drop each step none of whose eight samples
    /// lies in a visible sub-block (lossless); `None` without empty-space skipping.
    pub cell_mask: Option<&'a CellMask>,
    /// MIP / MinIP block thresholds under `display_lut`: projections pass over the blocks
    /// that cannot change the pixel (lossless); `None` without empty-space skipping.
    pub extremes: Option<&'a ExtremeBounds>,
    /// The label map and its styles, when the scene draws one (composite front to back).
    pub labels: Option<crate::label::LabelRays<'a>>,
    /// The channels' tables, when the volume has several (composite front to back; the
    /// fields come with each ray, see [`Integrator::composite_channels`]).
    pub channels: Option<crate::channel::ChannelRays<'a>>,
}

/// A uniform number in [0, 1) from a ray's stream: splitmix64 of (seed, draw).
#[inline]
pub fn uniform(seed: u64, draw: u64) -> f32 {
    let mut z = seed.wrapping_add(draw.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

/// Gradient-magnitude opacity modulation [Lev88] as a table over normalized magnitude.
#[derive(Clone, Debug)]
pub struct GradientOpacity {
    table: Vec<f32>,
    scale: f32,
    /// Multiplies a world gradient's length into normalized units (value span 1 per voxel).
    pub normalize: f32,
}

impl GradientOpacity {
    /// Tabulates `factor(m)` for m in [0, max_magnitude]; beyond it the last value holds.
    pub fn new(factor: impl Fn(f64) -> f64, max_magnitude: f64, normalize: f32) -> GradientOpacity {
        let n = 1024;
        let max = if max_magnitude > 0.0 {
            max_magnitude
        } else {
            1.0
        };
        let table = (0..n)
            .map(|i| factor(i as f64 * max / (n - 1) as f64) as f32)
            .collect();
        GradientOpacity {
            table,
            scale: ((n - 1) as f64 / max) as f32,
            normalize,
        }
    }

    /// The tabulated factors and the table entries per normalized magnitude unit (for GPU
    /// upload: factor(m) interpolates table[m · scale]).
    pub fn table(&self) -> (&[f32], f32) {
        (&self.table, self.scale)
    }

    /// The factor for a world-space gradient length.
    #[inline]
    pub fn factor(&self, gradient_length: f32) -> f32 {
        let x = (gradient_length * self.normalize * self.scale)
            .max(0.0)
            .min((self.table.len() - 1) as f32);
        let i = (x as usize).min(self.table.len() - 2);
        let f = x - i as f32;
        self.table[i] + (self.table[i + 1] - self.table[i]) * f
    }
}

/// Per-ray inputs: the ray from its entry point, its length inside the volume, the view
/// direction (world, unit) and the sample offset.
#[derive(Clone, Copy, Debug)]
pub struct RayInput {
    /// The ray in index space, t = 0 at the volume's entry.
    pub ray: IndexRay,
    /// Distance from entry to exit.
    pub length: f32,
    /// Unit view direction along the grid axes (for shading).
    pub view: Vec3A,
    /// Sample offset within each segment, [0, 1).
    pub offset: f32,
    /// Seed of this ray's random stream (Russian roulette), fixed per (scene seed, pixel).
    pub random: u64,
    /// The stretch to sample, within `[0, length]`: all of it, unless the scene's clip or
    /// PARC narrowed it. The lattice still runs from 0, so clipping moves no sample.
    pub span: Interval,
    /// Cut-face shading: the outward normal of the clip face the ray entered through, and
    /// the distance up to which samples shade with it instead of the gradient (see
    /// [`crate::clip`]).
    pub cut_face: Option<(Vec3A, f32)>,
    /// Where a portion's box begins along the ray (0 for the whole volume, see
    /// [`crate::portion`]): an isosurface's first bracket then starts at the lattice sample
    /// before it, as it would have in the whole ray, so no crossing between the boxes is lost.
    pub portion_entry: f32,
}

/// Reusable per-thread storage, so no ray allocates.
#[derive(Default)]
pub struct Scratch {
    intervals: Vec<Interval>,
    /// The blocks a projection ray crosses: (stretch, block).
    blocks: Vec<(Interval, u32)>,
}

impl Integrator<'_> {
    /// Integrates one ray; returns opacity-weighted RGBA and adds the samples taken.
    #[inline]
    pub fn integrate<F: Field, I: IntervalIterator>(
        &self,
        field: &F,
        intervals: &I,
        input: &RayInput,
        scratch: &mut Scratch,
        samples: &mut u64,
    ) -> Vec4 {
        let lattice = Lattice::new(input.length, self.step, input.offset);
        let span = input.span;
        if let Some(labels) = &self.labels {
            return self.composite_labels(labels, field, intervals, input, &lattice, span, samples);
        }
        match self.mode {
            Mode::Composite => match (&self.lossy, self.compositing) {
                // Decided once per ray: the plain loop never sees the lossy techniques.
                (Some(lossy), Compositing::FrontToBack) => {
                    self.composite_lossy(lossy, field, intervals, input, &lattice, span, samples)
                }
                _ => self.composite(field, intervals, input, &lattice, span, scratch, samples),
            },
            Mode::Mip | Mode::Minip | Mode::Average => {
                self.project(field, intervals, input, &lattice, span, scratch, samples)
            }
            Mode::Isosurface => self.isosurface(field, intervals, input, &lattice, span, samples),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_covers_the_span_exactly_once() {
        let l = Lattice::new(1.05, 0.1, 0.5);
        assert_eq!(l.full, 10);
        assert!((l.last - 0.05).abs() < 1e-5);
        let total: f32 = (0..l.count()).map(|k| l.sample(k).1).sum();
        assert!((total - 1.05).abs() < 1e-5);
        assert_eq!(l.segments(Interval { t0: 0.0, t1: 1.05 }), 0..11);
        // Two stretches that partition the span hand out each sample once.
        let a = l.segments(Interval { t0: 0.0, t1: 0.42 });
        let b = l.segments(Interval { t0: 0.42, t1: 1.05 });
        assert_eq!((a.start, a.end, b.start, b.end), (0, 4, 4, 11));
        assert_eq!(l.segments(Interval { t0: 1.0, t1: 1.02 }), 10..10);
    }

    #[test]
    fn the_rounding_helpers_equal_ceil_and_floor() {
        let mut xs = vec![
            f32::NAN,
            -0.0,
            0.0,
            -1.0,
            -0.5,
            -1.5,
            -3e9,
            3e9,
            1e7,
            16777215.0,
        ];
        xs.extend((-400..400).map(|i| i as f32 * 0.37));
        xs.extend((0..50).map(|i| i as f32));
        for x in xs {
            assert_eq!(ceil_u32(x), x.ceil().max(0.0) as u32, "ceil {x}");
            if x.abs() < 16777216.0 {
                let want = (x.floor() + 1.0).max(0.0) as u32;
                assert_eq!(floor_u32_plus_one(x), want, "floor {x}");
            }
        }
    }
}
