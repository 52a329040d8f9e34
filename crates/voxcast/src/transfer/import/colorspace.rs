//! The colour spaces ParaView interpolates colour maps in, as `vtkColorTransferFunction`
//! does: RGB, HSV (shortest way round the hue circle), CIE L*a*b* and Moreland's diverging
//! Msh space [Moreland 2009, "Diverging Color Maps for Scientific Visualization"].

use serde::Serialize;

/// How a colour map interpolates between its points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ColorSpace {
    /// Linear in RGB.
    Rgb,
    /// Linear in hue, saturation, value; hue the short way round.
    Hsv,
    /// Linear in CIE L*a*b* (D65, the RGB values taken as sRGB).
    Lab,
    /// Moreland's Msh space, white inserted between distinct saturated end colours.
    Diverging,
    /// Piecewise constant: each point's colour holds up to the next point.
    Step,
}

impl ColorSpace {
    /// ParaView's spelling (`ColorSpace`), `None` for one voxcast does not know. `Lab/CIEDE2000`
    /// is read as `Lab` (see docs/transfer.md).
    pub fn from_paraview(name: &str) -> Option<ColorSpace> {
        Some(match name {
            "RGB" => ColorSpace::Rgb,
            "HSV" => ColorSpace::Hsv,
            "Lab" | "CIELAB" | "Lab/CIEDE2000" => ColorSpace::Lab,
            "Diverging" => ColorSpace::Diverging,
            "Step" => ColorSpace::Step,
            _ => return None,
        })
    }

    /// The colour a fraction `t` in [0, 1] of the way from `a` to `b`.
    pub fn mix(self, a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
        match self {
            ColorSpace::Rgb => lerp(a, b, t),
            ColorSpace::Step => a,
            ColorSpace::Hsv => {
                let (mut ha, hb) = (rgb_to_hsv(a), rgb_to_hsv(b));
                // The short way round: unwrap the first hue towards the second.
                if hb[0] - ha[0] > 0.5 {
                    ha[0] += 1.0;
                } else if ha[0] - hb[0] > 0.5 {
                    ha[0] -= 1.0;
                }
                let mut h = lerp(ha, hb, t);
                h[0] = h[0].rem_euclid(1.0);
                hsv_to_rgb(h)
            }
            ColorSpace::Lab => lab_to_rgb(lerp(rgb_to_lab(a), rgb_to_lab(b), t)),
            ColorSpace::Diverging => diverging(a, b, t),
        }
    }
}

fn lerp(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * t)
}

fn rgb_to_hsv([r, g, b]: [f64; 3]) -> [f64; 3] {
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let s = if max > 0.0 { d / max } else { 0.0 };
    let h = if d <= 0.0 {
        0.0
    } else if max == r {
        ((g - b) / d).rem_euclid(6.0) / 6.0
    } else if max == g {
        ((b - r) / d + 2.0) / 6.0
    } else {
        ((r - g) / d + 4.0) / 6.0
    };
    [h, s, max]
}

fn hsv_to_rgb([h, s, v]: [f64; 3]) -> [f64; 3] {
    // rem_euclid can round up to exactly 1.0 for a tiny negative hue: that is hue 0.
    let h6 = h.rem_euclid(1.0) * 6.0;
    let h6 = if h6 >= 6.0 { 0.0 } else { h6 };
    let sector = h6.floor();
    let f = h6 - sector;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
    match sector as u8 {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    }
}

/// D65 reference white (VTK's).
const WHITE: [f64; 3] = [0.9505, 1.0, 1.089];

fn rgb_to_lab(rgb: [f64; 3]) -> [f64; 3] {
    let lin = rgb.map(|c| {
        if c > 0.04045 {
            ((c + 0.055) / 1.055).powf(2.4)
        } else {
            c / 12.92
        }
    });
    let xyz = [
        0.4124 * lin[0] + 0.3576 * lin[1] + 0.1805 * lin[2],
        0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2],
        0.0193 * lin[0] + 0.1192 * lin[1] + 0.9505 * lin[2],
    ];
    let f = |t: f64| {
        if t > 0.008856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let [fx, fy, fz] = [0, 1, 2].map(|i| f(xyz[i] / WHITE[i]));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

fn lab_to_rgb([l, a, b]: [f64; 3]) -> [f64; 3] {
    let fy = (l + 16.0) / 116.0;
    let fx = a / 500.0 + fy;
    let fz = fy - b / 200.0;
    let inv = |f: f64| {
        let cube = f * f * f;
        if cube > 0.008856 {
            cube
        } else {
            (f - 16.0 / 116.0) / 7.787
        }
    };
    let xyz = [inv(fx) * WHITE[0], inv(fy) * WHITE[1], inv(fz) * WHITE[2]];
    let lin = [
        3.2406 * xyz[0] - 1.5372 * xyz[1] - 0.4986 * xyz[2],
        -0.9689 * xyz[0] + 1.8758 * xyz[1] + 0.0415 * xyz[2],
        0.0557 * xyz[0] - 0.2040 * xyz[1] + 1.0570 * xyz[2],
    ];
    lin.map(|c| {
        let s = if c > 0.0031308 {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        } else {
            12.92 * c
        };
        s.clamp(0.0, 1.0)
    })
}

fn lab_to_msh([l, a, b]: [f64; 3]) -> [f64; 3] {
    let m = (l * l + a * a + b * b).sqrt();
    let s = if m > 0.001 {
        (l / m).clamp(-1.0, 1.0).acos()
    } else {
        0.0
    };
    let h = if s > 0.001 { b.atan2(a) } else { 0.0 };
    [m, s, h]
}

fn msh_to_lab([m, s, h]: [f64; 3]) -> [f64; 3] {
    [m * s.cos(), m * s.sin() * h.cos(), m * s.sin() * h.sin()]
}

fn angle_between(a: f64, b: f64) -> f64 {
    let d = (a - b).abs().rem_euclid(2.0 * std::f64::consts::PI);
    if d > std::f64::consts::PI {
        2.0 * std::f64::consts::PI - d
    } else {
        d
    }
}

/// The hue an unsaturated colour of magnitude `m` takes next to the saturated `msh`, so
/// that the interpolation spins the hue as Moreland's paper prescribes.
fn adjust_hue(msh: [f64; 3], m: f64) -> f64 {
    if msh[0] >= m - 0.1 {
        return msh[2];
    }
    let spin = msh[1] * (m * m - msh[0] * msh[0]).sqrt() / (msh[0] * msh[1].sin());
    if msh[2] > -0.3 * std::f64::consts::PI {
        msh[2] + spin
    } else {
        msh[2] - spin
    }
}

fn diverging(a: [f64; 3], b: [f64; 3], mut t: f64) -> [f64; 3] {
    let mut m1 = lab_to_msh(rgb_to_lab(a));
    let mut m2 = lab_to_msh(rgb_to_lab(b));
    // Distinct saturated ends: white in the middle.
    if m1[1] > 0.05 && m2[1] > 0.05 && angle_between(m1[2], m2[2]) > std::f64::consts::PI / 3.0 {
        let mid = m1[0].max(m2[0]).max(88.0);
        if t < 0.5 {
            m2 = [mid, 0.0, 0.0];
            t *= 2.0;
        } else {
            m1 = [mid, 0.0, 0.0];
            t = 2.0 * t - 1.0;
        }
    }
    // An unsaturated end has no meaningful hue: borrow the other's, spun.
    if m1[1] < 0.05 && m2[1] > 0.05 {
        m1[2] = adjust_hue(m2, m1[0]);
    } else if m2[1] < 0.05 && m1[1] > 0.05 {
        m2[2] = adjust_hue(m1, m2[0]);
    }
    lab_to_rgb(msh_to_lab(lerp(m1, m2, t)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= tol)
    }

    #[test]
    fn every_space_reproduces_its_end_points() {
        let (a, b) = ([0.23, 0.3, 0.75], [0.71, 0.016, 0.15]);
        for s in [
            ColorSpace::Rgb,
            ColorSpace::Hsv,
            ColorSpace::Lab,
            ColorSpace::Diverging,
        ] {
            assert!(
                close(s.mix(a, b, 0.0), a, 2e-3),
                "{s:?} at 0: {:?}",
                s.mix(a, b, 0.0)
            );
            assert!(
                close(s.mix(a, b, 1.0), b, 2e-3),
                "{s:?} at 1: {:?}",
                s.mix(a, b, 1.0)
            );
        }
    }

    #[test]
    fn lab_round_trips_and_hits_known_values() {
        for c in [
            [0.0, 0.0, 0.0],
            [1.0, 1.0, 1.0],
            [0.2, 0.5, 0.9],
            [1.0, 0.0, 0.0],
        ] {
            assert!(close(lab_to_rgb(rgb_to_lab(c)), c, 1e-3), "{c:?}");
        }
        // sRGB white is L* = 100, a* = b* = 0; pure red L* ≈ 53.2, a* ≈ 80.1, b* ≈ 67.2.
        assert!(close(rgb_to_lab([1.0; 3]), [100.0, 0.0, 0.0], 0.05));
        assert!(close(
            rgb_to_lab([1.0, 0.0, 0.0]),
            [53.24, 80.09, 67.2],
            0.2
        ));
    }

    #[test]
    fn the_cool_to_warm_map_passes_through_white_grey_in_the_middle() {
        // ParaView's "Cool to Warm" with only its ends: the midpoint is the unsaturated
        // Msh white (M = 88 ≈ L* 88), not the muddy RGB average.
        let mid = ColorSpace::Diverging.mix([0.23, 0.299, 0.754], [0.706, 0.016, 0.150], 0.5);
        let lab = rgb_to_lab(mid);
        assert!(
            (lab[0] - 88.0).abs() < 1.0 && lab[1].abs() < 1.0 && lab[2].abs() < 1.0,
            "{lab:?}"
        );
        let rgb_mid = ColorSpace::Rgb.mix([0.23, 0.299, 0.754], [0.706, 0.016, 0.150], 0.5);
        assert!(rgb_to_lab(rgb_mid)[0] < 50.0);
    }

    #[test]
    fn hsv_goes_the_short_way_round() {
        // Red (h = 0) to magenta (h = 5/6): through h = 11/12, not through green.
        let m = ColorSpace::Hsv.mix([1.0, 0.0, 0.0], [1.0, 0.0, 1.0], 0.5);
        assert!(close(m, [1.0, 0.0, 0.5], 1e-9), "{m:?}");
        assert_eq!(ColorSpace::Step.mix([0.1; 3], [0.9; 3], 0.99), [0.1; 3]);
    }
}
