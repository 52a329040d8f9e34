//! Each voxel's material fractions from the fitted [`MaterialModel`].
//!
//! The fraction comes from the voxel's value: the posterior over the model's components
//! (pure materials and neighbour mixtures) given the value, with a mixture contributing the
//! expected fraction t of its upper material given the value — the mean of t ∈ [0, 1] under
//! N(v; μⱼ + t (μⱼ₊₁ − μⱼ), σ²), a truncated normal. So a voxel halfway between tissue and
//! bone gets ≈ 50 % of each, where a plain Gaussian mixture's posterior says "pure tissue" or
//! "pure bone".
//!
//! The neighbourhood decides which mixtures are possible: a mixture of materials j and j + 1
//! is allowed only where the voxel's 3×3×3 neighbourhood holds values on both sides of the
//! midpoint between their means (a boundary passes near it). This is a far cheaper stand-in for
//! Laidlaw's per-voxel local histograms: it stops noise in pure regions from reading as
//! partial volume, without blurring the value the fraction is read from (a neighbourhood mean
//! would move the fractions of every voxel next to a boundary).

use rayon::prelude::*;

use super::model::{Component, MaterialModel};
use super::normal::{cdf, pdf};
use crate::volume::Volume;

/// The expected fraction of the upper material of a mixture of means `low < high` with
/// noise `sigma`, given the value `v`.
pub fn mixture_fraction(low: f64, high: f64, sigma: f64, v: f64) -> f64 {
    let span = high - low;
    let t0 = (v - low) / span;
    let st = sigma / span;
    let (a, b) = (-t0 / st, (1.0 - t0) / st);
    let z = cdf(b) - cdf(a);
    let t = if z > 1e-300 {
        t0 + st * (pdf(a) - pdf(b)) / z
    } else {
        t0
    };
    t.clamp(0.0, 1.0)
}

/// The fractions (K values summing to 1) of a voxel of value `v` under `model`, with the
/// mixtures whose bit is clear in `allowed` left out (bit j: the mixture of j and j + 1).
pub fn fractions_at(model: &MaterialModel, v: f64, allowed: u32, out: &mut [f64]) {
    let k = model.k();
    out[..k].fill(0.0);
    let comps = model.components();
    let mut post = [0.0f64; 32];
    let mut sum = 0.0;
    for (ci, (w, c)) in comps.iter().enumerate() {
        let on = ci % 2 == 0 || allowed & (1 << (ci / 2)) != 0;
        post[ci] = if on { w * c.density(v) } else { 0.0 };
        sum += post[ci];
    }
    if !(sum > 1e-300) {
        // Beyond every component's reach: the material of the nearest mean.
        out[nearest_material(model, v)] = 1.0;
        return;
    }
    for (ci, (_, c)) in comps.iter().enumerate() {
        let p = post[ci] / sum;
        match *c {
            Component::Pure { .. } => out[ci / 2] += p,
            Component::Mixture { low, high, sigma } => {
                let t = mixture_fraction(low, high, sigma, v);
                out[ci / 2] += p * (1.0 - t);
                out[ci / 2 + 1] += p * t;
            }
        }
    }
}

/// The material whose mean is nearest `v` (the hard-threshold classification).
pub fn nearest_material(model: &MaterialModel, v: f64) -> usize {
    let mut best = 0;
    for (k, m) in model.materials.iter().enumerate() {
        if (v - m.mean).abs() < (v - model.materials[best].mean).abs() {
            best = k;
        }
    }
    best
}

/// How [`classify`] turns values into fractions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The material model with the 3×3×3 neighbourhood gate on mixtures (the default).
    Model,
    /// The material model from the value alone (every mixture always allowed).
    ModelValueOnly,
    /// The model's posterior over pure materials only: what a plain Gaussian mixture gives
    /// (fit the model with [`super::Basis::PureOnly`] for the true baseline).
    PurePosterior,
    /// All of the nearest material (thresholds at the midpoints between means).
    HardThreshold,
}

/// Entries of the per-value tables (linear interpolation between them).
const TABLE: usize = 16384;

/// Fractions as a function of value, tabulated over the volume's range for one set of
/// allowed mixtures.
struct FractionTable {
    start: f64,
    step: f64,
    k: usize,
    values: Vec<f32>,
}

impl FractionTable {
    fn new(model: &MaterialModel, lo: f64, hi: f64, allowed: u32, method: Method) -> Self {
        let k = model.k();
        let step = ((hi - lo) / (TABLE - 1) as f64).max(f64::MIN_POSITIVE);
        let mut values = vec![0.0f32; TABLE * k];
        let mut f = vec![0.0f64; k];
        for i in 0..TABLE {
            let v = lo + i as f64 * step;
            match method {
                Method::HardThreshold => {
                    f.fill(0.0);
                    f[nearest_material(model, v)] = 1.0;
                }
                Method::PurePosterior => fractions_at(model, v, 0, &mut f),
                _ => fractions_at(model, v, allowed, &mut f),
            }
            for c in 0..k {
                values[i * k + c] = f[c] as f32;
            }
        }
        FractionTable {
            start: lo,
            step,
            k,
            values,
        }
    }

    #[inline]
    fn lookup(&self, v: f64, out: &mut [f32]) {
        let x = ((v - self.start) / self.step).clamp(0.0, (TABLE - 1) as f64);
        let i = (x as usize).min(TABLE - 2);
        let t = (x - i as f64) as f32;
        let (a, b) = (&self.values[i * self.k..], &self.values[(i + 1) * self.k..]);
        for c in 0..self.k {
            out[c] = a[c] + (b[c] - a[c]) * t;
        }
    }
}

/// Every voxel's fractions: `[z, y, x, K]` in C order (x fastest, then the K fractions of
/// one voxel together), each voxel's summing to 1. Memory: K × 4 bytes per voxel, plus one
/// table of 16384 × K floats per combination of allowed mixtures (2^(K−1), K ≤ 16 kept to
/// the combinations that occur).
pub fn classify(volume: &Volume, model: &MaterialModel, method: Method) -> Vec<f32> {
    let k = model.k();
    let r = volume.range();
    let [nx, ny, nz] = volume.grid().dims;
    let data = volume.data();
    let gated = method == Method::Model && k > 1;
    let mids: Vec<f64> = model
        .materials
        .windows(2)
        .map(|w| 0.5 * (w[0].mean + w[1].mean))
        .collect();
    let all = if k > 1 { (1u32 << (k - 1)) - 1 } else { 0 };
    // One table per set of allowed mixtures, built when first needed.
    let tables: Vec<std::sync::OnceLock<FractionTable>> =
        (0..=all).map(|_| std::sync::OnceLock::new()).collect();
    let table = |allowed: u32| {
        tables[allowed as usize]
            .get_or_init(|| FractionTable::new(model, r.min, r.max, allowed, method))
    };
    let mut out = vec![0.0f32; nx * ny * nz * k];
    out.par_chunks_mut(nx * ny * k)
        .enumerate()
        .for_each(|(z, slab)| {
            let mut f = vec![0.0f32; k];
            for y in 0..ny {
                for x in 0..nx {
                    let i = (z * ny + y) * nx + x;
                    let v = data.get_f32(i) as f64;
                    let allowed = if gated {
                        let (lo, hi) = neighbourhood_range(data, [nx, ny, nz], [x, y, z]);
                        let mut bits = 0u32;
                        for (j, &m) in mids.iter().enumerate() {
                            if lo <= m && hi >= m {
                                bits |= 1 << j;
                            }
                        }
                        bits
                    } else {
                        all
                    };
                    let v = if v.is_finite() { v } else { r.min };
                    table(allowed).lookup(v, &mut f);
                    let o = (y * nx + x) * k;
                    slab[o..o + k].copy_from_slice(&f);
                }
            }
        });
    out
}

/// The smallest and largest finite value in the 3×3×3 block around `p` (clipped at the
/// volume's faces).
fn neighbourhood_range(
    data: &crate::VoxelData,
    [nx, ny, nz]: [usize; 3],
    [x, y, z]: [usize; 3],
) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for zz in z.saturating_sub(1)..(z + 2).min(nz) {
        for yy in y.saturating_sub(1)..(y + 2).min(ny) {
            let row = (zz * ny + yy) * nx;
            for xx in x.saturating_sub(1)..(x + 2).min(nx) {
                let v = data.get_f32(row + xx) as f64;
                if v.is_finite() {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
        }
    }
    (lo, hi)
}

/// The most likely material of each voxel (the largest fraction; ties to the lower index),
/// x fastest.
pub fn labels(fractions: &[f32], k: usize) -> Vec<u8> {
    fractions
        .par_chunks(k.max(1))
        .map(|f| {
            let mut best = 0;
            for c in 1..f.len() {
                if f[c] > f[best] {
                    best = c;
                }
            }
            best as u8
        })
        .collect()
}
