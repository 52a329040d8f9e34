//! The standard normal distribution's density, CDF and the CDF's integral: the pieces the
//! pure-material (Gaussian) and mixture (uniform ⊛ Gaussian) basis functions are made of.

/// 1 / √(2π).
const INV_SQRT_2PI: f64 = 0.398_942_280_401_432_7;

/// The complementary error function, erfc(x) (Numerical Recipes' Chebyshev fit `erfcc`,
/// fractional error below 1.2e-7 everywhere, so tails stay accurate where 1 − erf would not).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// The standard normal density φ(x).
pub fn pdf(x: f64) -> f64 {
    INV_SQRT_2PI * (-0.5 * x * x).exp()
}

/// The standard normal CDF Φ(x).
pub fn cdf(x: f64) -> f64 {
    0.5 * erfc(-x * std::f64::consts::FRAC_1_SQRT_2)
}

/// ∫₋∞ˣ Φ(u) du = x Φ(x) + φ(x): integrates the mixture basis function over a bin exactly.
pub fn cdf_integral(x: f64) -> f64 {
    x * cdf(x) + pdf(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        assert!((cdf(0.0) - 0.5).abs() < 1e-7);
        assert!((cdf(1.959_963_985) - 0.975).abs() < 1e-7);
        assert!((cdf(-3.0) - 0.001_349_898).abs() < 1e-9);
        assert!((erfc(0.5) - 0.479_500_122).abs() < 1e-7);
        // d/dx of cdf_integral is cdf.
        let h = 1e-5;
        for x in [-2.0, -0.3, 0.0, 0.7, 3.0] {
            let d = (cdf_integral(x + h) - cdf_integral(x - h)) / (2.0 * h);
            assert!((d - cdf(x)).abs() < 1e-6, "{x}: {d} vs {}", cdf(x));
        }
    }
}
