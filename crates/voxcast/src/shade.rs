//! Shading (paper §2.4): Blinn-Phong with the gradient as normal, one white light.

use glam::{Vec3A, Vec4};
use serde::{Deserialize, Serialize};

/// Which light shades the volume.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LightKind {
    /// A directional light at the eye, shining along the view direction.
    #[default]
    Headlight,
    /// A directional light fixed in the volume's frame (`light_direction` points to it).
    Directional,
}

/// Phong coefficients and the light, resolved for rendering.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shader {
    /// Ambient coefficient.
    pub ambient: f32,
    /// Diffuse coefficient.
    pub diffuse: f32,
    /// Specular coefficient.
    pub specular: f32,
    /// Specular exponent.
    pub shininess: f32,
    /// Unit vector towards the light along the grid axes, or `None` for a headlight (the light is
    /// then the direction back towards the eye, per ray).
    pub light: Option<Vec3A>,
}

/// Gradients shorter than this (per world unit, relative to the data's value span) are
/// treated as vanishing: no normal, no shading.
pub const MIN_GRADIENT: f32 = 1e-6;

impl Shader {
    /// Shades an opacity-weighted colour `c` = (Rα, Gα, Bα, α) at a sample with gradient
    /// `gradient` (∇f, not normalised), seen along unit `view` (from the eye into the volume).
    /// Two-sided: the normal −∇f is flipped to face the viewer, as VTK's default lighting.
    /// Where the gradient vanishes the colour is returned unshaded.
    #[inline]
    pub fn shade(&self, c: Vec4, gradient: Vec3A, view: Vec3A, min_gradient: f32) -> Vec4 {
        self.along(view).shade(c, gradient, min_gradient)
    }

    /// The per-ray part of shading: light and half vector for rays along `view`.
    #[inline]
    pub fn along(&self, view: Vec3A) -> RayShader {
        let to_eye = -view;
        let light = self.light.unwrap_or(to_eye);
        let half = (light + to_eye).normalize_or_zero();
        let shininess = self.shininess;
        let integral = shininess.fract() == 0.0 && (0.0..=256.0).contains(&shininess);
        RayShader {
            shader: *self,
            to_eye,
            light,
            half,
            integral_shininess: integral.then_some(shininess as u32),
        }
    }
}

/// A [`Shader`] with its per-ray vectors resolved, so each sample pays only for its normal.
#[derive(Clone, Copy, Debug)]
pub struct RayShader {
    shader: Shader,
    to_eye: Vec3A,
    light: Vec3A,
    half: Vec3A,
    integral_shininess: Option<u32>,
}

/// x^n by repeated squaring (exact for the integral exponents scenes use; powf costs ~10×).
#[inline]
fn powi(mut x: f32, mut n: u32) -> f32 {
    let mut r = 1.0;
    while n > 0 {
        if n & 1 == 1 {
            r *= x;
        }
        x *= x;
        n >>= 1;
    }
    r
}

impl RayShader {
    /// Towards the eye, towards the light, and the half vector (grid axes, unit).
    pub fn vectors(&self) -> (Vec3A, Vec3A, Vec3A) {
        (self.to_eye, self.light, self.half)
    }

    /// The coefficients and light this ray shades with.
    pub fn coefficients(&self) -> &Shader {
        &self.shader
    }

    /// The shininess when it is a whole number up to 256 (taken by repeated squaring).
    pub fn integral_shininess(&self) -> Option<u32> {
        self.integral_shininess
    }

    /// See [`Shader::shade`].
    #[inline]
    pub fn shade(&self, c: Vec4, gradient: Vec3A, min_gradient: f32) -> Vec4 {
        let len_sq = gradient.length_squared();
        if !(len_sq > min_gradient * min_gradient) {
            return c;
        }
        let n = gradient * -len_sq.sqrt().recip();
        // Two-sided: flip n to face the eye. Negating a dot product is exact, so flipping the
        // two products' signs equals flipping n, without a branch the data makes random.
        let flip = ((n.dot(self.to_eye) < 0.0) as u32) << 31;
        let facing = |d: f32| f32::from_bits(d.to_bits() ^ flip);
        let s = &self.shader;
        let n_dot_l = facing(n.dot(self.light)).max(0.0);
        let spec = if s.specular > 0.0 && n_dot_l > 0.0 {
            let n_dot_h = facing(n.dot(self.half)).max(0.0);
            s.specular
                * match self.integral_shininess {
                    Some(e) => powi(n_dot_h, e),
                    None => n_dot_h.powf(s.shininess),
                }
        } else {
            0.0
        };
        let k = s.ambient + s.diffuse * n_dot_l;
        let a = c.w;
        // Straight colour c/α shaded is c·k + spec, clamped to 1; in weighted form ×α.
        let rgb = (Vec3A::from(c.truncate()) * k + Vec3A::splat(spec * a)).min(Vec3A::splat(a));
        rgb.extend(a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PHONG: Shader = Shader {
        ambient: 0.2,
        diffuse: 0.7,
        specular: 0.3,
        shininess: 10.0,
        light: None,
    };

    #[test]
    fn headlight_facing_surface_gets_full_light() {
        // Surface facing the eye: value increases away from the eye (∇f along the view).
        let c = Vec4::new(0.5, 0.25, 0.0, 0.5);
        let s = PHONG.shade(c, Vec3A::new(0.0, 0.0, 2.0), Vec3A::Z, MIN_GRADIENT);
        // k = 0.2 + 0.7 = 0.9, spec = 0.3 (n·h = 1): rgb = c·0.9 + 0.3·0.5, clamped to α.
        assert!(
            (s - Vec4::new(0.5, 0.375, 0.15, 0.5)).abs().max_element() < 1e-6,
            "{s}"
        );
        // Two-sided: the opposite gradient lights the same.
        assert_eq!(
            PHONG.shade(c, Vec3A::new(0.0, 0.0, -2.0), Vec3A::Z, MIN_GRADIENT),
            s
        );
    }

    #[test]
    fn vanishing_gradient_leaves_colour_unshaded() {
        let c = Vec4::new(0.1, 0.2, 0.3, 0.4);
        assert_eq!(PHONG.shade(c, Vec3A::ZERO, Vec3A::Z, MIN_GRADIENT), c);
        assert_eq!(
            PHONG.shade(c, Vec3A::splat(f32::NAN), Vec3A::Z, MIN_GRADIENT),
            c
        );
    }

    #[test]
    fn integral_and_fractional_shininess_agree() {
        let mut s = PHONG;
        let c = Vec4::new(0.5, 0.5, 0.5, 1.0);
        let g = Vec3A::new(0.3, 0.2, 1.0);
        let a = s.shade(c, g, Vec3A::Z, MIN_GRADIENT);
        s.shininess = 10.0 + 1e-4;
        let b = s.shade(c, g, Vec3A::Z, MIN_GRADIENT);
        assert!((a - b).abs().max_element() < 1e-4, "{a} vs {b}");
    }

    #[test]
    fn grazing_light_gives_ambient_only() {
        let c = Vec4::new(0.4, 0.4, 0.4, 0.4);
        let s = PHONG.shade(c, Vec3A::X, Vec3A::Z, MIN_GRADIENT);
        assert!((s.x - 0.4 * 0.2).abs() < 1e-6);
    }
}
