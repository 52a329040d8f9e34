//! The ray-casting shader specialized to a scene: constants prepended to field.wgsl and
//! raycast.wgsl, so a pipeline carries only the mode, filter and options its scene uses.

use std::fmt::Write;

/// What a pipeline is specialized on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct ShaderConfig {
    /// 0 composite, 1 mip, 2 minip, 3 average, 4 isosurface.
    pub mode: u32,
    /// 0 nearest, 1 trilinear, 2 cubic B-spline (of the data or its coefficients),
    /// 3 Catmull-Rom.
    pub filter: u32,
    /// Whether the texture is filtered in hardware.
    pub hw_filter: bool,
    /// 0 post, 1 pre, 2 pre-integrated.
    pub classification: u32,
    pub back_to_front: bool,
    pub shading: bool,
    pub gradient_opacity: bool,
    pub skipping: bool,
    pub roulette: bool,
    pub jitter: bool,
    pub bricked: bool,
    pub orthographic: bool,
    pub directional: bool,
    pub integral_shininess: bool,
    pub bisection: bool,
    /// Label maps: 0 none, 1 labels, 2 colorize, 3 outline.
    pub labels: u32,
    /// Labels by nearest grid point (else the largest interpolated indicator).
    pub label_nearest: bool,
    /// A 2D transfer function classifies composite samples (two_d.wgsl).
    pub two_d: bool,
    /// Channels of a multi-channel volume, one per texel component (channels.wgsl); 0 none.
    pub channels: u32,
}

/// Parameters, bindings, reconstruction, classification and shading.
const FIELD: &str = include_str!("shaders/field.wgsl");
/// Rays, the sample lattice, the integrators and the entry point.
const RAYCAST: &str = include_str!("shaders/raycast.wgsl");
/// Label maps: classification by label and its shading.
const LABELS: &str = include_str!("shaders/labels.wgsl");
/// Classification by a 2D transfer function.
const TWO_D: &str = include_str!("shaders/two_d.wgsl");
/// Multi-channel volumes: every channel classified, shaded and mixed per sample.
const CHANNELS: &str = include_str!("shaders/channels.wgsl");

impl ShaderConfig {
    /// The full WGSL source.
    pub fn source(&self) -> String {
        let mut s = String::new();
        let mut u = |name: &str, v: u32| {
            let _ = writeln!(s, "const {name}: u32 = {v}u;");
        };
        u("MODE", self.mode);
        u("FILTER", self.filter);
        u("CLASSIFICATION", self.classification);
        u("LABELS", self.labels);
        u("CHANNELS", self.channels);
        let flags = [
            ("HW_FILTER", self.hw_filter),
            ("BACK_TO_FRONT", self.back_to_front),
            ("SHADING", self.shading),
            ("GRADIENT_OPACITY_ON", self.gradient_opacity),
            ("SKIPPING", self.skipping),
            ("ROULETTE", self.roulette),
            ("JITTER", self.jitter),
            ("BRICKED", self.bricked),
            ("ORTHOGRAPHIC", self.orthographic),
            ("DIRECTIONAL", self.directional),
            ("INTEGRAL_SHININESS", self.integral_shininess),
            ("REFINE_BISECTION", self.bisection),
            ("LABEL_NEAREST", self.label_nearest),
            ("TWO_D_ON", self.two_d),
        ];
        for (name, on) in flags {
            let _ = writeln!(s, "const {name}: bool = {on};");
        }
        s.push_str(FIELD);
        s.push_str(LABELS);
        s.push_str(RAYCAST);
        s.push_str(TWO_D);
        s.push_str(CHANNELS);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn validate(c: &ShaderConfig) {
        let module = naga::front::wgsl::parse_str(&c.source())
            .unwrap_or_else(|e| panic!("{c:?}: {}", e.emit_to_string(&c.source())));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{c:?}: {e:?}"));
    }

    /// The multi-channel specializations: composite, post-classified, front to back (the
    /// only ones a multi-channel scene validates to), every filter and option.
    #[test]
    fn every_channel_specialization_validates() {
        for channels in 1..=4 {
            for filter in 0..4 {
                for bits in 0..64u32 {
                    validate(&ShaderConfig {
                        mode: 0,
                        filter,
                        hw_filter: bits & 1 != 0,
                        classification: 0,
                        back_to_front: false,
                        shading: bits & 2 != 0,
                        gradient_opacity: bits & 4 != 0,
                        skipping: bits & 8 != 0,
                        roulette: bits & 16 != 0,
                        jitter: bits & 1 != 0,
                        bricked: bits & 32 != 0,
                        orthographic: bits & 8 != 0,
                        directional: bits & 16 != 0,
                        integral_shininess: bits & 32 != 0,
                        bisection: false,
                        labels: 0,
                        label_nearest: false,
                        two_d: false,
                        channels,
                    });
                }
            }
        }
    }

    /// Every specialization the renderer can ask for parses and validates (naga), so no
    /// scene meets a shader compile error at run time.
    #[test]
    fn every_specialization_validates() {
        let mut checked = 0;
        for mode in 0..5 {
            for filter in 0..4 {
                for classification in 0..3 {
                    for bits in 0..16u32 {
                        let c = ShaderConfig {
                            mode,
                            filter,
                            hw_filter: bits & 1 != 0,
                            classification,
                            back_to_front: bits & 2 != 0,
                            shading: bits & 4 != 0,
                            gradient_opacity: bits & 8 != 0,
                            skipping: bits & 4 != 0,
                            roulette: bits & 8 != 0,
                            jitter: bits & 1 != 0,
                            bricked: bits & 2 != 0,
                            orthographic: bits & 8 != 0,
                            directional: bits & 2 != 0,
                            integral_shininess: bits & 1 != 0,
                            bisection: bits & 4 != 0,
                            // Label modes only composite; each one with both ways to classify.
                            labels: if mode == 0 { bits % 4 } else { 0 },
                            label_nearest: bits & 8 != 0,
                            two_d: bits & 8 != 0,
                            channels: 0,
                        };
                        validate(&c);
                        checked += 1;
                    }
                }
            }
        }
        assert_eq!(checked, 5 * 4 * 3 * 16);
    }
}
