//! Eight rays at once: post-classified front-to-back compositing with each ray in one lane
//! of an AVX2 register (the packets of OSPRay's and Open VKL's vector paths).
//!
//! Along one ray, compositing is a chain — every sample waits for the transmittance the one
//! before left — so a ray at a time runs at the latency of that chain however wide the
//! reconstruction is. Across neighbouring rays there is no chain: the packet steps eight
//! rays one sample each, and their reconstructions, table lookups and compositing are each
//! one vector operation. Each lane does exactly the scalar loop's operations in its order
//! (the position `base + delta·k`, the trilinear lerps, the nearest table entry,
//! `C += c·T; T ·= 1 − α`, termination after the sample that crosses the threshold), so a
//! ray's colour is bit-identical to the one-ray loop's. Neighbouring rays also read
//! neighbouring voxels, so the packet's gathers share cache lines.
//!
//! Shaded, a step is two chains of gathers: the values and their table entries, then (for the
//! visible lanes) the gradient's stencil. The first depends on no compositing, so it is taken
//! one step ahead ([`Field::sample_lanes`], keeping the cells for [`Field::sample_gradients`]),
//! and the processor overlaps the next step's value gathers with this step's gradient.
//!
//! Empty space: a step at which no live lane lies in a visible sub-block ([`CellMask`]) is
//! not reconstructed; the lanes' samples there classify to nothing, so dropping them moves
//! no pixel.

use glam::Vec4;

use super::{Integrator, Lattice, RayInput};
use crate::accel::CellMask;
use crate::sample::Field;
use crate::scene::{Compositing, Mode};
use crate::transfer::Classification;

/// Rays per packet.
pub const LANES: usize = 8;

impl Integrator<'_> {
    /// May this frame's rays be traced eight at a time with `field`? Post-classified
    /// front-to-back compositing, shaded (with an integral shininess) or not, without
    /// gradient opacity, Russian roulette or the lossy techniques, on a CPU with AVX2, with a filter that reconstructs eight positions
    /// at once.
    pub fn packets<F: Field>(&self, field: &F) -> bool {
        self.mode == Mode::Composite
            && self.compositing == Compositing::FrontToBack
            && self.classification == Classification::Post
            && self.roulette.is_none()
            && self.lossy.is_none()
            && self.labels.is_none()
            && self.gradient_opacity.is_none()
            && self.two_d.is_none()
            // Shading through the vector Blinn-Phong, which takes integral exponents only.
            && self
                .shader
                .is_none_or(|s| super::shade8::available(&s.along(glam::Vec3A::Z)))
            && field.vector_lanes()
            && crate::sample::simd_enabled()
    }

    /// Integrates up to eight rays (`None`: no ray in that lane) as
    /// [`Integrator::integrate`] would one by one, through the whole of each one's span
    /// (skipping by the cell mask, not by intervals); returns their opacity-weighted colours
    /// and adds the samples taken. Only where [`Integrator::packets`] holds.
    pub fn integrate_packet<F: Field>(
        &self,
        field: &F,
        inputs: &[Option<RayInput>; LANES],
        samples: &mut u64,
    ) -> [Vec4; LANES] {
        // What safety needs is checked always; the rest of `packets` (the caller decided it
        // once per frame) only in debug builds.
        assert!(
            field.vector_lanes() && crate::sample::simd_enabled(),
            "integrate_packet needs AVX2 and a vector field"
        );
        debug_assert!(self.packets(field), "integrate_packet outside `packets`");
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: AVX2 was detected, and the field's `values_lanes` runs on it.
            unsafe {
                match self.shader.is_some() {
                    true => self.packet_avx2::<F, true>(field, inputs, samples),
                    false => self.packet_avx2::<F, false>(field, inputs, samples),
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            unreachable!("packets need AVX2")
        }
    }

    /// `integrate_packet`, shaded (`SHADED`, with `self.shader` set) or not.
    ///
    /// # Safety
    /// The CPU must have AVX2 and `field.vector_lanes()` must hold.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn packet_avx2<F: Field, const SHADED: bool>(
        &self,
        field: &F,
        inputs: &[Option<RayInput>; LANES],
        samples: &mut u64,
    ) -> [Vec4; LANES] {
        use std::arch::x86_64::*;
        let step = self.step;
        // Per lane: the lattice, the first full segment and the end of the full ones, and
        // the full segments' positions base + delta·k, exactly as `composite` sets them up.
        let mut lattices = [None::<Lattice>; LANES];
        // Does the lane's span end in the shortened last segment (sampled off the lattice)?
        let mut shortened = [false; LANES];
        let (mut first, mut end) = ([0.0f32; LANES], [0.0f32; LANES]);
        let mut base = [[0.0f32; LANES]; 3];
        let mut delta = [[0.0f32; LANES]; 3];
        for (i, input) in inputs.iter().enumerate() {
            let Some(input) = input else { continue };
            let lattice = Lattice::new(input.length, step, input.offset);
            let range = lattice.segments(input.span);
            (first[i], end[i]) = (range.start as f32, range.end.min(lattice.full) as f32);
            shortened[i] = range.contains(&lattice.full);
            let b = input.ray.at(lattice.offset * step);
            let d = input.ray.direction * step;
            for a in 0..3 {
                (base[a][i], delta[a][i]) = (b[a], d[a]);
            }
            lattices[i] = Some(lattice);
        }
        // Each ray's shading set-up (its view direction), lane by lane.
        let rays = self
            .shader
            .map(|s| inputs.map(|input| s.along(input.map_or(glam::Vec3A::Z, |i| i.view))));
        let shading = rays.as_ref().map(|r| super::shade8::Lanes::gather(r));
        let ld = |a: &[f32; LANES]| _mm256_loadu_ps(a.as_ptr());
        let (bx, by, bz) = (ld(&base[0]), ld(&base[1]), ld(&base[2]));
        let (dx, dy, dz) = (ld(&delta[0]), ld(&delta[1]), ld(&delta[2]));
        let end = ld(&end);
        // Segment indices stay exact in f32 (a lattice holds under 2^24 segments).
        let mut k = ld(&first);
        let one = _mm256_set1_ps(1.0);
        let floor = _mm256_set1_ps(1.0 - self.termination);
        let mut live = _mm256_cmp_ps::<_CMP_LT_OQ>(k, end);
        let mut stopped = _mm256_setzero_ps();
        let mut transmittance = one;
        let mut colour = [_mm256_setzero_ps(); 4];
        let mut taken = 0u64;
        let mask: Option<&CellMask> = self.cell_mask;
        // The front half of a step: the reconstruction and classification of the positions
        // base + delta·k for the lanes in `live`, or None where no such lane lies in a
        // visible sub-block. It depends on no compositing, so each step's front is taken
        // one step ahead, while the step before is shaded and composited: the two chains of
        // gathers overlap instead of waiting on each other.
        // (A macro, not a closure: called twice, a closure is not inlined.)
        macro_rules! front {
            ($k:expr, $live:expr) => {{
                let (k, live): (__m256, __m256) = ($k, $live);
                let lanes = _mm256_movemask_ps(live) as u32;
                let p = [
                    _mm256_add_ps(bx, _mm256_mul_ps(dx, k)),
                    _mm256_add_ps(by, _mm256_mul_ps(dy, k)),
                    _mm256_add_ps(bz, _mm256_mul_ps(dz, k)),
                ];
                if lanes == 0 || mask.is_some_and(|m| m.lanes(p) & lanes == 0) {
                    None
                } else {
                    let sample = match SHADED {
                        true => field.sample_lanes(p),
                        false => crate::sample::LaneSample::new(p, field.values_lanes(p)),
                    };
                    let c = self.lut.lookup_lanes(sample.values);
                    Some((sample, c))
                }
            }};
        }
        let mut ahead = if SHADED { front!(k, live) } else { None };
        loop {
            let lanes = _mm256_movemask_ps(live) as u32;
            if lanes == 0 {
                break;
            }
            let next = _mm256_add_ps(k, one);
            let this = if SHADED {
                // The next step's front for the lanes that reach it unless they terminate
                // now (a superset of those that will: the cell mask's test stays lossless).
                let next_live = _mm256_and_ps(live, _mm256_cmp_ps::<_CMP_LT_OQ>(next, end));
                std::mem::replace(&mut ahead, front!(next, next_live))
            } else {
                // Unshaded, a step's chain is short enough for the processor to overlap
                // steps by itself; carrying a front across costs more than it gains.
                front!(k, live)
            };
            if let Some((sample, c)) = this {
                taken += lanes.count_ones() as u64;
                // Lanes past their ray composite nothing: a zero colour and opacity leave
                // C and T exactly as they are.
                let mut c = c.map(|ch| _mm256_and_ps(ch, live));
                if SHADED {
                    if let Some(shading) = &shading {
                        // Only visible samples pay for a gradient; the others keep a zero
                        // one, which leaves them as they are.
                        let visible = _mm256_cmp_ps::<_CMP_GT_OQ>(c[3], _mm256_setzero_ps());
                        let visible = _mm256_movemask_ps(visible) as u32;
                        if visible != 0 {
                            let g = field.sample_gradients(&sample, visible, self.inv_two_spacing);
                            let [r, g, b] = shading.shade(c, g, self.min_gradient);
                            (c[0], c[1], c[2]) = (r, g, b);
                        }
                    }
                }
                for (sum, ch) in colour.iter_mut().zip(c) {
                    *sum = _mm256_add_ps(*sum, _mm256_mul_ps(ch, transmittance));
                }
                transmittance = _mm256_mul_ps(transmittance, _mm256_sub_ps(one, c[3]));
                // Early termination after the sample that reaches the threshold.
                let done = _mm256_and_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(transmittance, floor), live);
                stopped = _mm256_or_ps(stopped, done);
                live = _mm256_andnot_ps(done, live);
            }
            k = next;
            live = _mm256_and_ps(live, _mm256_cmp_ps::<_CMP_LT_OQ>(k, end));
        }
        *samples += taken;
        let mut out = [[0.0f32; LANES]; 4];
        for (o, ch) in out.iter_mut().zip(colour) {
            _mm256_storeu_ps(o.as_mut_ptr(), ch);
        }
        let mut t = [0.0f32; LANES];
        _mm256_storeu_ps(t.as_mut_ptr(), transmittance);
        let stopped = _mm256_movemask_ps(stopped) as u32;
        std::array::from_fn(|i| {
            let mut c = Vec4::new(out[0][i], out[1][i], out[2][i], out[3][i]);
            let (Some(input), Some(lattice)) = (&inputs[i], &lattices[i]) else {
                return Vec4::ZERO;
            };
            // The shortened last segment, off the step lattice: one scalar sample, as the
            // one-ray loop takes it.
            if stopped >> i & 1 == 0 && shortened[i] {
                let (t_last, len) = lattice.sample(lattice.full);
                let mut cache = (f32::NAN, 0.0);
                let shader = rays.as_ref().map(|r| &r[i]);
                let s = self.segment(
                    field,
                    input,
                    shader,
                    lattice,
                    t_last,
                    len,
                    input.ray.at(t_last),
                    &mut cache,
                );
                c += s * t[i];
                *samples += 1;
            }
            c
        })
    }
}
