//! The histogram model of a volume's materials [Laidlaw, Fleischer & Barr 1998]: K pure
//! materials, each a Gaussian of its own mean and spread, and between each pair of materials
//! neighbouring in value a two-material mixture, the value distribution of a box-filtered
//! boundary: a uniform density between the two means (every fraction t ∈ [0, 1] equally
//! likely) convolved with the noise Gaussian. Fitted to the histogram by EM.
//!
//! Mixtures are what a plain Gaussian mixture lacks: there, a value halfway between bone and
//! tissue is explained by the tails of the two Gaussians (or by a spurious third class), and
//! its posterior is a *probability of being pure* bone or tissue, which snaps to 0 or 1 once the
//! noise is small. Here it is explained by the mixture basis function, and the fraction is
//! the expected t of that mixture given the value (see [`super::fractions`]).

use serde::{Deserialize, Serialize};

use super::normal::{cdf, cdf_integral, pdf};
use crate::error::{Error, Result};
use crate::volume::{Volume, Voxel};
use crate::with_voxels;

/// One pure material of the model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Mean value (data units).
    pub mean: f64,
    /// Standard deviation of the pure material's values (noise and texture), data units.
    pub sigma: f64,
    /// Share of the voxels that are this material alone (the pure component's weight).
    pub share: f64,
}

/// K pure materials sorted by mean and the K − 1 mixtures between neighbours.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaterialModel {
    /// The pure materials, by increasing mean.
    pub materials: Vec<Material>,
    /// `mixture_shares[j]`: the share of voxels mixing materials j and j + 1.
    pub mixture_shares: Vec<f64>,
}

/// How a fit starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Init {
    /// The K highest peaks of the smoothed histogram (gaps filled by quantiles).
    Auto,
    /// CT materials in Hounsfield units: air, lung, fat, soft tissue, bone (K ≤ 5 of them).
    Ct,
}

/// What a fit fits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Basis {
    /// Pure materials and neighbour mixtures (the material model).
    WithMixtures,
    /// Pure Gaussians only: the plain Gaussian mixture, a baseline.
    PureOnly,
}

/// A volume's finite values counted in equal bins; bins are whole numbers of integer steps for
/// integer data, so no bin holds one more integer than its neighbour.
#[derive(Clone, Debug, PartialEq)]
pub struct ValueBins {
    /// The lower edge of bin 0.
    pub start: f64,
    /// The width of every bin (data units).
    pub width: f64,
    /// Voxel counts per bin.
    pub counts: Vec<f64>,
}

/// Bins [`ValueBins::of`] aims for.
pub const TARGET_BINS: usize = 1024;

impl ValueBins {
    /// Counts `volume`'s finite values in about [`TARGET_BINS`] bins.
    pub fn of(volume: &Volume) -> ValueBins {
        let r = volume.range();
        let integer = !matches!(
            volume.data().voxel_type(),
            crate::VoxelType::F32 | crate::VoxelType::F64
        );
        let (start, width, n) = if integer {
            let values = (r.max - r.min) as usize + 1;
            let per_bin = values.div_ceil(TARGET_BINS).max(1);
            (r.min - 0.5, per_bin as f64, values.div_ceil(per_bin))
        } else {
            let span = (r.max - r.min).max(f64::MIN_POSITIVE);
            (r.min, span / TARGET_BINS as f64, TARGET_BINS)
        };
        let mut counts = vec![0.0f64; n];
        let scale = 1.0 / width;
        let last = n - 1;
        with_voxels!(volume.data(), |v| {
            for x in v {
                let x = Voxel::to_f64(*x);
                if x.is_finite() {
                    let b = ((x - start) * scale) as usize;
                    counts[b.min(last)] += 1.0;
                }
            }
        });
        ValueBins {
            start,
            width,
            counts,
        }
    }

    /// The centre of bin `i`.
    pub fn centre(&self, i: usize) -> f64 {
        self.start + (i as f64 + 0.5) * self.width
    }

    /// The number of values counted.
    pub fn total(&self) -> f64 {
        self.counts.iter().sum()
    }
}

/// One basis function of the model: component `c` is pure material `c / 2` when `c` is even
/// and the mixture of materials `c / 2` and `c / 2 + 1` when odd (so components are ordered by
/// value).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Component {
    Pure { mean: f64, sigma: f64 },
    Mixture { low: f64, high: f64, sigma: f64 },
}

impl Component {
    /// The probability density at `v`.
    pub(crate) fn density(self, v: f64) -> f64 {
        match self {
            Component::Pure { mean, sigma } => pdf((v - mean) / sigma) / sigma,
            Component::Mixture { low, high, sigma } => {
                (cdf((v - low) / sigma) - cdf((v - high) / sigma)) / (high - low)
            }
        }
    }

    /// The probability of `[lo, hi]` (exact: Gaussians by their CDF, mixtures by the CDF's
    /// integral), so spreads near a bin's width are fitted without bias.
    fn mass(self, lo: f64, hi: f64) -> f64 {
        match self {
            Component::Pure { mean, sigma } => cdf((hi - mean) / sigma) - cdf((lo - mean) / sigma),
            Component::Mixture { low, high, sigma } => {
                let g = |x: f64| cdf_integral(x / sigma);
                let m = sigma / (high - low)
                    * ((g(hi - low) - g(lo - low)) - (g(hi - high) - g(lo - high)));
                m.max(0.0)
            }
        }
    }
}

impl MaterialModel {
    /// The number of pure materials.
    pub fn k(&self) -> usize {
        self.materials.len()
    }

    /// The noise spread of the mixture of materials j and j + 1: the RMS of theirs.
    pub fn mixture_sigma(&self, j: usize) -> f64 {
        let (a, b) = (self.materials[j].sigma, self.materials[j + 1].sigma);
        ((a * a + b * b) / 2.0).sqrt()
    }

    /// The 2K − 1 basis functions with their weights, ordered by value.
    pub(crate) fn components(&self) -> Vec<(f64, Component)> {
        let mut out = Vec::with_capacity(2 * self.k());
        for (k, m) in self.materials.iter().enumerate() {
            out.push((
                m.share,
                Component::Pure {
                    mean: m.mean,
                    sigma: m.sigma,
                },
            ));
            if k + 1 < self.k() {
                out.push((
                    self.mixture_shares[k],
                    Component::Mixture {
                        low: m.mean,
                        high: self.materials[k + 1].mean,
                        sigma: self.mixture_sigma(k),
                    },
                ));
            }
        }
        out
    }

    /// The model's density at `v`, and each component's weighted share of it.
    pub fn density(&self, v: f64) -> f64 {
        self.components()
            .iter()
            .map(|(w, c)| w * c.density(v))
            .sum()
    }

    /// Share of the volume each material occupies: its pure share plus, for each mixture it
    /// takes part in, half that mixture's share (fractions are uniform over a boundary).
    pub fn volume_shares(&self) -> Vec<f64> {
        (0..self.k())
            .map(|k| {
                let mut s = self.materials[k].share;
                if k > 0 {
                    s += 0.5 * self.mixture_shares[k - 1];
                }
                if k + 1 < self.k() {
                    s += 0.5 * self.mixture_shares[k];
                }
                s
            })
            .collect()
    }

    /// Fits K materials to `bins` by EM, starting from `init` (see [`initial_means`]).
    ///
    /// The weights of all 2K − 1 components are updated by EM proper; means and spreads are
    /// updated from the responsibilities of the pure components only (a generalized EM: the
    /// mixtures' dependence on the means they span is left out of the M-step, which keeps the
    /// update closed-form; the mixtures still shape every step through the E-step).
    pub fn fit(bins: &ValueBins, k: usize, init: Init, basis: Basis) -> Result<MaterialModel> {
        if k == 0 || k > 16 {
            return Err(Error::invalid(
                "materials",
                format!("must be 1..=16, got {k}"),
            ));
        }
        let total = bins.total();
        if total <= 0.0 {
            return Err(Error::invalid(
                "materials",
                "the volume has no finite value",
            ));
        }
        let means = initial_means(bins, k, init)?;
        let lo = bins.start;
        let hi = bins.start + bins.width * bins.counts.len() as f64;
        let min_gap = means
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(hi - lo, f64::min);
        // Each material starts as narrow as its nearest neighbour asks (an eighth of the gap)
        // and may not spread past half of it: a wider "material" would swallow its neighbour
        // or the boundary between them, which the mixtures are there to explain.
        let gap = |m: &[f64], i: usize| {
            let left = if i > 0 {
                m[i] - m[i - 1]
            } else {
                f64::INFINITY
            };
            let right = if i + 1 < m.len() {
                m[i + 1] - m[i]
            } else {
                f64::INFINITY
            };
            let g = left.min(right);
            if g.is_finite() {
                g
            } else {
                min_gap
            }
        };
        let sigma_floor = 0.3 * bins.width;
        let mix_share = match basis {
            Basis::WithMixtures if k > 1 => 0.2 / (k - 1) as f64,
            _ => 0.0,
        };
        let pure_share = (1.0 - mix_share * (k.saturating_sub(1)) as f64) / k as f64;
        let mut model = MaterialModel {
            materials: (0..k)
                .map(|i| Material {
                    mean: means[i],
                    sigma: (gap(&means, i) / 8.0).max(bins.width),
                    share: pure_share,
                })
                .collect(),
            mixture_shares: vec![mix_share; k - 1],
        };
        let occupied: Vec<(f64, f64, f64, f64)> = bins
            .counts
            .iter()
            .enumerate()
            .filter(|(_, &c)| c > 0.0)
            .map(|(i, &c)| {
                let a = bins.start + i as f64 * bins.width;
                (a, a + bins.width, bins.centre(i), c)
            })
            .collect();
        let mut last_ll = f64::NEG_INFINITY;
        let n_comp = 2 * k - 1;
        for _ in 0..2000 {
            let comps = model.components();
            let mut weight = vec![0.0f64; n_comp];
            let mut s1 = vec![0.0f64; k];
            let mut s2 = vec![0.0f64; k];
            let mut ll = 0.0;
            let mut mass = vec![0.0f64; n_comp];
            for &(a, b, x, c) in &occupied {
                let mut sum = 0.0;
                for (ci, (w, comp)) in comps.iter().enumerate() {
                    mass[ci] = if *w > 0.0 { w * comp.mass(a, b) } else { 0.0 };
                    sum += mass[ci];
                }
                if sum <= 1e-300 {
                    continue;
                }
                ll += c * sum.ln();
                for ci in 0..n_comp {
                    let r = c * mass[ci] / sum;
                    weight[ci] += r;
                    if ci % 2 == 0 {
                        s1[ci / 2] += r * x;
                        s2[ci / 2] += r * x * x;
                    }
                }
            }
            let explained: f64 = weight.iter().sum();
            if explained <= 0.0 {
                return Err(Error::invalid(
                    "materials",
                    "the fit lost every voxel (the histogram is too spread for the start)",
                ));
            }
            for kk in 0..k {
                let n = weight[2 * kk];
                let m = &mut model.materials[kk];
                m.share = n / explained;
                if n > 1e-9 * total {
                    m.mean = s1[kk] / n;
                    let var = s2[kk] / n - m.mean * m.mean - bins.width * bins.width / 12.0;
                    m.sigma = var.max(0.0).sqrt().max(sigma_floor);
                }
            }
            for j in 0..k.saturating_sub(1) {
                model.mixture_shares[j] = weight[2 * j + 1] / explained;
            }
            // Means stay ordered and apart, or the mixtures between them degenerate.
            for kk in 1..k {
                let floor = model.materials[kk - 1].mean + bins.width;
                if model.materials[kk].mean < floor {
                    model.materials[kk].mean = floor;
                }
            }
            let now: Vec<f64> = model.materials.iter().map(|m| m.mean).collect();
            for (kk, m) in model.materials.iter_mut().enumerate() {
                m.sigma = m.sigma.min((gap(&now, kk) / 2.0).max(sigma_floor));
            }
            if (ll - last_ll).abs() <= 1e-10 * ll.abs().max(1.0) {
                break;
            }
            last_ll = ll;
        }
        Ok(model)
    }
}

/// CT materials in Hounsfield units by K: the typical values the `ct` start uses.
fn ct_means(k: usize) -> Option<Vec<f64>> {
    Some(match k {
        1 => vec![40.0],
        2 => vec![-1000.0, 40.0],
        3 => vec![-1000.0, 40.0, 700.0],
        4 => vec![-1000.0, -100.0, 40.0, 700.0],
        5 => vec![-1000.0, -850.0, -100.0, 40.0, 700.0],
        _ => return None,
    })
}

/// The means a fit starts from.
///
/// `auto`: the local maxima of the histogram smoothed over ±2 bins (Gaussian), highest first,
/// each at least 2 % of the range from those taken; when fewer than K stand out, the widest
/// gaps between them are split at the quantiles of the values in them.
pub fn initial_means(bins: &ValueBins, k: usize, init: Init) -> Result<Vec<f64>> {
    if init == Init::Ct {
        return ct_means(k).ok_or_else(|| {
            Error::invalid(
                "init",
                format!("the ct start knows 1..=5 materials, not {k}: use auto"),
            )
        });
    }
    let n = bins.counts.len();
    let smooth: Vec<f64> = (0..n)
        .map(|i| {
            let mut s = 0.0;
            for d in -4i64..=4 {
                let j = i as i64 + d;
                if (0..n as i64).contains(&j) {
                    s += bins.counts[j as usize] * (-(d * d) as f64 / 8.0).exp();
                }
            }
            s
        })
        .collect();
    let mut peaks: Vec<usize> = (0..n)
        .filter(|&i| {
            smooth[i] > 0.0
                && (i == 0 || smooth[i] >= smooth[i - 1])
                && (i + 1 == n || smooth[i] > smooth[i + 1])
        })
        .collect();
    peaks.sort_by(|&a, &b| smooth[b].total_cmp(&smooth[a]));
    let min_sep = (n / 50).max(1);
    let mut chosen: Vec<usize> = Vec::new();
    for p in peaks {
        if chosen.len() == k {
            break;
        }
        if chosen.iter().all(|&c| c.abs_diff(p) >= min_sep) {
            chosen.push(p);
        }
    }
    chosen.sort_unstable();
    // Too few peaks: split the widest stretch (between chosen peaks or to the ends of the
    // occupied range) at its middle bin, until there are K.
    let first = bins.counts.iter().position(|&c| c > 0.0).unwrap_or(0);
    let last = bins.counts.iter().rposition(|&c| c > 0.0).unwrap_or(n - 1);
    while chosen.len() < k {
        let mut edges = vec![first];
        edges.extend(chosen.iter().copied());
        edges.push(last);
        let (at, _) = edges
            .windows(2)
            .enumerate()
            .map(|(i, w)| (i, w[1] - w[0]))
            .max_by_key(|&(_, gap)| gap)
            .unwrap_or((0, 0));
        let mid = (edges[at] + edges[at + 1]) / 2;
        if chosen.contains(&mid) {
            return Err(Error::invalid(
                "materials",
                format!("the histogram has too few distinct values for {k} materials"),
            ));
        }
        chosen.push(mid);
        chosen.sort_unstable();
    }
    Ok(chosen.iter().map(|&i| bins.centre(i)).collect())
}
