//! Blinn-Phong for the eight samples of a chunk at once (AVX2, chosen at run time): the same
//! operations as [`RayShader::shade`] lane by lane, in its order and with no fused
//! multiply-add, so the colours are bit-identical to shading the samples one by one.

use glam::Vec4;

use crate::shade::RayShader;

/// Can [`shade8`] stand in for `shader.shade` on this CPU? It needs AVX2 and an integral
/// shininess (a fractional one goes through `powf`, which has no exact vector twin).
pub(super) fn available(shader: &RayShader) -> bool {
    shader.integral_shininess().is_some() && crate::sample::simd_enabled()
}

/// Shades `c[i]` with gradient `(gx[i], gy[i], gz[i])` for every lane, as
/// `shader.shade(c[i], g, min_gradient)` would (a zero gradient leaves a colour as it is).
///
/// # Safety
/// The CPU must have AVX2 and `available(shader)` must hold.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn shade8(
    shader: &RayShader,
    c: &mut [Vec4; 8],
    g: &[[f32; 8]; 3],
    min_gradient: f32,
) {
    use std::arch::x86_64::*;
    let ld = |a: &[f32; 8]| _mm256_loadu_ps(a.as_ptr());
    // Colour channels, lane per sample.
    let mut ch = [[0.0f32; 8]; 4];
    for (i, ci) in c.iter().enumerate() {
        for (a, v) in ci.to_array().into_iter().enumerate() {
            ch[a][i] = v;
        }
    }
    let lanes = Lanes::splat(shader);
    let rgb = lanes.shade(
        [ld(&ch[0]), ld(&ch[1]), ld(&ch[2]), ld(&ch[3])],
        [ld(&g[0]), ld(&g[1]), ld(&g[2])],
        min_gradient,
    );
    for (a, v) in rgb.into_iter().enumerate() {
        _mm256_storeu_ps(ch[a].as_mut_ptr(), v);
    }
    for (i, ci) in c.iter_mut().enumerate() {
        *ci = Vec4::new(ch[0][i], ch[1][i], ch[2][i], ci.w);
    }
}

/// Eight rays' shading set-ups side by side: lane i of each vector is ray i's (the eight
/// samples of one ray share one set-up, splat across the lanes).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(super) struct Lanes<'a> {
    /// The coefficients and shininess (the same for every ray of a frame).
    shader: &'a RayShader,
    to_eye: [std::arch::x86_64::__m256; 3],
    light: [std::arch::x86_64::__m256; 3],
    half: [std::arch::x86_64::__m256; 3],
}

#[cfg(target_arch = "x86_64")]
impl<'a> Lanes<'a> {
    /// One ray's set-up in every lane.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) unsafe fn splat(shader: &'a RayShader) -> Lanes<'a> {
        use std::arch::x86_64::*;
        let (to_eye, light, half) = shader.vectors();
        let v = |v: glam::Vec3A| {
            [
                _mm256_set1_ps(v.x),
                _mm256_set1_ps(v.y),
                _mm256_set1_ps(v.z),
            ]
        };
        Lanes {
            shader,
            to_eye: v(to_eye),
            light: v(light),
            half: v(half),
        }
    }

    /// Ray i's set-up in lane i (`rays[i]`; every one from the same [`crate::shade::Shader`],
    /// so `rays[0]`'s coefficients hold for all).
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) unsafe fn gather(rays: &'a [RayShader; 8]) -> Lanes<'a> {
        use std::arch::x86_64::*;
        let mut v = [[[0.0f32; 8]; 3]; 3];
        for (i, ray) in rays.iter().enumerate() {
            let (to_eye, light, half) = ray.vectors();
            for (which, u) in [to_eye, light, half].into_iter().enumerate() {
                for a in 0..3 {
                    v[which][a][i] = u[a];
                }
            }
        }
        let ld = |a: &[[f32; 8]; 3]| [0, 1, 2].map(|i| _mm256_loadu_ps(a[i].as_ptr()));
        Lanes {
            shader: &rays[0],
            to_eye: ld(&v[0]),
            light: ld(&v[1]),
            half: ld(&v[2]),
        }
    }

    /// The shaded (Rα, Gα, Bα) of colours `c` (four channel vectors) with gradients `g`, lane
    /// by lane as [`RayShader::shade`] computes them (α is unchanged).
    ///
    /// # Safety
    /// The CPU must have AVX2, and the shader an integral shininess (see [`available`]).
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) unsafe fn shade(
        &self,
        c: [std::arch::x86_64::__m256; 4],
        g: [std::arch::x86_64::__m256; 3],
        min_gradient: f32,
    ) -> [std::arch::x86_64::__m256; 3] {
        use std::arch::x86_64::*;
        let s = self.shader.coefficients();
        let exponent = self.shader.integral_shininess().unwrap_or(1);
        let [gx, gy, gz] = g;
        let [r, gr, b, alpha] = c;
        let zero = _mm256_setzero_ps();
        let splat = _mm256_set1_ps;
        // (x·x' + y·y') + z·z', glam's order.
        let dot = |x: __m256, y: __m256, z: __m256, v: [__m256; 3]| {
            _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(x, v[0]), _mm256_mul_ps(y, v[1])),
                _mm256_mul_ps(z, v[2]),
            )
        };
        let len_sq = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(gx, gx), _mm256_mul_ps(gy, gy)),
            _mm256_mul_ps(gz, gz),
        );
        let lit = _mm256_cmp_ps::<_CMP_GT_OQ>(len_sq, splat(min_gradient * min_gradient));
        // n = g · −(1/√|g|²)
        let scale = _mm256_xor_ps(
            _mm256_div_ps(splat(1.0), _mm256_sqrt_ps(len_sq)),
            splat(-0.0),
        );
        let (nx, ny, nz) = (
            _mm256_mul_ps(gx, scale),
            _mm256_mul_ps(gy, scale),
            _mm256_mul_ps(gz, scale),
        );
        // Two-sided: negate the products where n faces away from the eye.
        let flip = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_LT_OQ>(dot(nx, ny, nz, self.to_eye), zero),
            splat(-0.0),
        );
        let n_dot_l = _mm256_max_ps(_mm256_xor_ps(dot(nx, ny, nz, self.light), flip), zero);
        let spec = if s.specular > 0.0 {
            let mut x = _mm256_max_ps(_mm256_xor_ps(dot(nx, ny, nz, self.half), flip), zero);
            let (mut p, mut e) = (splat(1.0), exponent);
            while e > 0 {
                if e & 1 == 1 {
                    p = _mm256_mul_ps(p, x);
                }
                x = _mm256_mul_ps(x, x);
                e >>= 1;
            }
            let on = _mm256_cmp_ps::<_CMP_GT_OQ>(n_dot_l, zero);
            _mm256_and_ps(_mm256_mul_ps(splat(s.specular), p), on)
        } else {
            zero
        };
        let k = _mm256_add_ps(splat(s.ambient), _mm256_mul_ps(splat(s.diffuse), n_dot_l));
        let sa = _mm256_mul_ps(spec, alpha);
        let channel = |v: __m256| {
            let shaded = _mm256_min_ps(_mm256_add_ps(_mm256_mul_ps(v, k), sa), alpha);
            _mm256_blendv_ps(v, shaded, lit)
        };
        [channel(r), channel(gr), channel(b)]
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use glam::{Vec3A, Vec4};

    use super::*;
    use crate::shade::{Shader, MIN_GRADIENT};

    /// A small deterministic generator (xorshift), so a failure names a reproducible case.
    fn uniform(state: &mut u32) -> f32 {
        *state ^= *state << 13;
        *state ^= *state >> 17;
        *state ^= *state << 5;
        (*state >> 8) as f32 / (1u32 << 24) as f32
    }

    #[test]
    fn eight_shaded_samples_equal_the_scalar_shader_bit_for_bit() {
        let mut state = 0x9e37_79b9;
        let mut checked = 0;
        for (specular, shininess, light) in [
            (0.3, 10.0, None),
            (0.0, 10.0, None),
            (0.5, 1.0, Some(Vec3A::new(0.3, -0.8, 0.52).normalize())),
            (0.9, 64.0, Some(Vec3A::Z)),
            (0.2, 0.0, None),
        ] {
            let shader = Shader {
                ambient: 0.15,
                diffuse: 0.75,
                specular,
                shininess,
                light,
            };
            for _ in 0..200 {
                let view = Vec3A::new(
                    uniform(&mut state) - 0.5,
                    uniform(&mut state) - 0.5,
                    uniform(&mut state) - 0.5,
                )
                .normalize_or(Vec3A::Z);
                let ray = shader.along(view);
                if !available(&ray) {
                    eprintln!("no AVX2 here: the eight-sample shader is not used");
                    return;
                }
                let mut c = [Vec4::ZERO; 8];
                let mut g = [[0.0f32; 8]; 3];
                for i in 0..8 {
                    let a = uniform(&mut state);
                    c[i] = Vec4::new(
                        uniform(&mut state) * a,
                        uniform(&mut state) * a,
                        uniform(&mut state) * a,
                        a,
                    );
                    let scale = [0.0, 1e-7, 1.0, 300.0][(uniform(&mut state) * 4.0) as usize];
                    for axis in &mut g {
                        axis[i] = (uniform(&mut state) - 0.5) * scale;
                    }
                }
                g[0][3] = f32::NAN;
                let want: Vec<Vec4> = (0..8)
                    .map(|i| {
                        let gi = Vec3A::new(g[0][i], g[1][i], g[2][i]);
                        ray.shade(c[i], gi, MIN_GRADIENT)
                    })
                    .collect();
                let mut got = c;
                // SAFETY: `available` found AVX2 and an integral shininess.
                unsafe { shade8(&ray, &mut got, &g, MIN_GRADIENT) };
                for i in 0..8 {
                    assert_eq!(
                        got[i].to_array().map(f32::to_bits),
                        want[i].to_array().map(f32::to_bits),
                        "lane {i}: {} vs {} (colour {}, gradient {:?})",
                        got[i],
                        want[i],
                        c[i],
                        [g[0][i], g[1][i], g[2][i]]
                    );
                }
                checked += 8;
            }
        }
        assert_eq!(checked, 5 * 200 * 8);
    }
}
