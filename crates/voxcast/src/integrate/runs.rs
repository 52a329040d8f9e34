//! The post-classified front-to-back loops over a run of full segments, eight samples at a
//! time: the field reconstructs eight lattice positions in one call ([`Field::values8`],
//! vectorized for trilinear), the table turns them into colours, and the samples are then
//! composited one by one, in order, exactly as the general loop does (the same sums in the
//! same order, so the image is bit-identical and early termination stops at the same
//! sample). Values computed past a terminating sample are simply dropped.

use glam::{Vec3A, Vec4};

use super::{shade8, Integrator};
use crate::sample::Field;
use crate::shade::RayShader;

/// The colour and transmittance carried along a ray (eq. 4 in transmittance form).
#[derive(Clone, Copy, Debug)]
pub(super) struct Carry {
    /// Σ T·αₛcₛ so far (opacity-weighted).
    pub colour: Vec4,
    /// T = Π (1 − αₛ) so far.
    pub transmittance: f32,
}

/// Compiles a run loop twice, portable and for AVX2, and picks one at run time. Under AVX2
/// the eight-lane reconstruction and the cell mask inline into the loop instead of meeting
/// it at calls (which pass the lanes through memory); the arithmetic is the same IEEE
/// operations in the same order (nothing is contracted into fused multiply-adds), so the
/// two builds composite bit-identical colours.
macro_rules! dispatch {
    ($(#[$doc:meta])* fn $name:ident / $avx2:ident / $body:ident ($($arg:ident: $ty:ty),*)) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        #[inline(always)]
        pub(super) fn $name<F: Field>(&self, field: &F, $($arg: $ty),*) -> Option<u32> {
            #[cfg(target_arch = "x86_64")]
            if crate::sample::simd_enabled() {
                // SAFETY: AVX2 was detected at run time.
                return unsafe { self.$avx2(field, $($arg),*) };
            }
            self.$body(field, $($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $avx2<F: Field>(&self, field: &F, $($arg: $ty),*) -> Option<u32> {
            self.$body(field, $($arg),*)
        }
    };
}

impl Integrator<'_> {
    dispatch! {
        /// Composites segments `ks..ke` (all full) at `base + delta·k`, unshaded; returns the
        /// segment at which the transmittance fell to `floor`, if it did.
        fn plain_run / plain_run_avx2 / plain_run_body
            (base: Vec3A, delta: Vec3A, ks: u32, ke: u32, carry: &mut Carry, floor: f32)
    }

    dispatch! {
        /// As [`Integrator::plain_run`], with gradient-opacity modulation and shading (either
        /// optional) of every visible sample, as `segment` does for a full segment.
        fn lit_run / lit_run_avx2 / lit_run_body
            (shader: Option<&RayShader>, base: Vec3A, delta: Vec3A, ks: u32, ke: u32,
             carry: &mut Carry, floor: f32)
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn plain_run_body<F: Field>(
        &self,
        field: &F,
        base: Vec3A,
        delta: Vec3A,
        ks: u32,
        ke: u32,
        carry: &mut Carry,
        floor: f32,
    ) -> Option<u32> {
        // Locals, not the caller's memory: the loop keeps them in registers.
        let (mut colour, mut transmittance) = (carry.colour, carry.transmittance);
        let mut k = ks;
        let end = 'run: loop {
            if k >= ke {
                break None;
            }
            let n = ((ke - k) as usize).min(8);
            let index = self.lut.indices8(&field.values8(base, delta, k as f32, n));
            for (i, &e) in index.iter().enumerate().take(n) {
                let c = self.lut.entry(e);
                colour += c * transmittance;
                transmittance *= 1.0 - c.w;
                if transmittance <= floor {
                    break 'run Some(k + i as u32);
                }
            }
            k += n as u32;
        };
        *carry = Carry {
            colour,
            transmittance,
        };
        end
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn lit_run_body<F: Field>(
        &self,
        field: &F,
        shader: Option<&RayShader>,
        base: Vec3A,
        delta: Vec3A,
        ks: u32,
        ke: u32,
        carry: &mut Carry,
        floor: f32,
    ) -> Option<u32> {
        let (mut colour, mut transmittance) = (carry.colour, carry.transmittance);
        // Shade the chunk's visible samples together where the CPU allows (see shade8).
        let vector = shader.filter(|s| shade8::available(s));
        let mut k = ks;
        let end = 'run: loop {
            if k >= ke {
                break None;
            }
            let n = ((ke - k) as usize).min(8);
            let index = self.lut.indices8(&field.values8(base, delta, k as f32, n));
            let mut cs = index.map(|e| self.lut.entry(e));
            if let Some(shader) = vector {
                // Gradients of the visible samples; the others keep a zero one, which
                // leaves them as they are.
                let mut g = [[0.0f32; 8]; 3];
                let mut any = false;
                for (i, c) in cs.iter_mut().enumerate().take(n) {
                    if c.w > 0.0 {
                        let p = base + delta * (k + i as u32) as f32;
                        let gi = field.gradient(p, self.inv_two_spacing);
                        if let Some(go) = self.gradient_opacity {
                            *c *= go.factor(gi.length());
                        }
                        (g[0][i], g[1][i], g[2][i]) = (gi.x, gi.y, gi.z);
                        any = true;
                    }
                }
                #[cfg(target_arch = "x86_64")]
                if any {
                    // SAFETY: `vector` is set only where `shade8::available` found AVX2 and
                    // an integral shininess.
                    unsafe { shade8::shade8(shader, &mut cs, &g, self.min_gradient) };
                }
            }
            for (i, &c0) in cs.iter().enumerate().take(n) {
                let mut c = c0;
                // Only visible samples pay for a gradient.
                if vector.is_none() && c.w > 0.0 {
                    let p = base + delta * (k + i as u32) as f32;
                    let g = field.gradient(p, self.inv_two_spacing);
                    if let Some(go) = self.gradient_opacity {
                        c *= go.factor(g.length());
                    }
                    if let Some(shader) = shader {
                        c = shader.shade(c, g, self.min_gradient);
                    }
                }
                colour += c * transmittance;
                transmittance *= 1.0 - c.w;
                if transmittance <= floor {
                    break 'run Some(k + i as u32);
                }
            }
            k += n as u32;
        };
        *carry = Carry {
            colour,
            transmittance,
        };
        end
    }
}
