//! A phantom whose every voxel's material fractions are known: nested spheres of three
//! materials, each voxel's fractions measured at 8× resolution (8³ sub-samples, i.e. a box
//! filter over the voxel), its value the fraction-weighted mean of the material values plus
//! Gaussian noise.

use crate::volume::{Grid, Volume};
use crate::Result;

/// Sub-samples per axis per voxel.
pub const SUPERSAMPLE: usize = 8;

/// Nested spheres: material 0 outside, 1 in the shell, 2 in the core.
#[derive(Clone, Debug, PartialEq)]
pub struct NestedSpheres {
    /// Grid points per axis (a cube).
    pub size: usize,
    /// Outer and inner radius, voxels.
    pub radii: [f64; 2],
    /// The value of each pure material.
    pub values: [f64; 3],
    /// Standard deviation of the added noise (data units).
    pub noise: f64,
    /// Seed of the noise.
    pub seed: u64,
}

/// A phantom volume with its true fractions (`[z, y, x, 3]`, C order).
pub struct Phantom {
    /// The noisy volume (float32).
    pub volume: Volume,
    /// The true fractions.
    pub fractions: Vec<f32>,
    /// The analytic volume of each material, voxels³ (spheres of the given radii).
    pub analytic_volume: [f64; 3],
}

impl NestedSpheres {
    /// Builds the phantom.
    pub fn build(&self) -> Result<Phantom> {
        let n = self.size;
        // Off the grid's symmetry, so boundary voxels take every fraction.
        let c = (n as f64 - 1.0) / 2.0 + 0.17;
        let [ro, ri] = self.radii;
        let mut fractions = vec![0.0f32; n * n * n * 3];
        let mut values = vec![0.0f32; n * n * n];
        let mut rng = SplitMix(self.seed);
        let s = SUPERSAMPLE;
        let half_diag = 3f64.sqrt() / 2.0;
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    let i = (z * n + y) * n + x;
                    let (dx, dy, dz) = (x as f64 - c, y as f64 - c, z as f64 - c);
                    let r = (dx * dx + dy * dy + dz * dz).sqrt();
                    let mut f = [0.0f64; 3];
                    let near = (r - ro).abs() < half_diag || (r - ri).abs() < half_diag;
                    if near {
                        for a in 0..s {
                            for b in 0..s {
                                for d in 0..s {
                                    let o = |q: usize| (q as f64 + 0.5) / s as f64 - 0.5;
                                    let (px, py, pz) = (dx + o(a), dy + o(b), dz + o(d));
                                    let rr = (px * px + py * py + pz * pz).sqrt();
                                    let m = if rr < ri {
                                        2
                                    } else if rr < ro {
                                        1
                                    } else {
                                        0
                                    };
                                    f[m] += 1.0;
                                }
                            }
                        }
                        let total = (s * s * s) as f64;
                        f.iter_mut().for_each(|v| *v /= total);
                    } else {
                        let m = if r < ri {
                            2
                        } else if r < ro {
                            1
                        } else {
                            0
                        };
                        f[m] = 1.0;
                    }
                    let clean: f64 = (0..3).map(|m| f[m] * self.values[m]).sum();
                    values[i] = (clean + self.noise * rng.gaussian()) as f32;
                    for m in 0..3 {
                        fractions[i * 3 + m] = f[m] as f32;
                    }
                }
            }
        }
        let sphere = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let total = (n * n * n) as f64;
        let analytic_volume = [total - sphere(ro), sphere(ro) - sphere(ri), sphere(ri)];
        let grid = Grid::new([n, n, n], [1.0; 3], [0.0; 3])?;
        Ok(Phantom {
            volume: Volume::from_vec(grid, values)?,
            fractions,
            analytic_volume,
        })
    }
}

/// Two materials meeting at the plane x = `at` (grid units): each voxel's value is the
/// box-filtered mix of the two (the fraction of the voxel [x − ½, x + ½] beyond the plane,
/// exact for a plane) plus Gaussian noise. The second material may drift smoothly along y
/// (a bias field, as MR images have), so that its values cover the interface's.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarInterface {
    /// Grid points per axis.
    pub size: [usize; 3],
    /// Where the interface lies along x, grid units.
    pub at: f64,
    /// The value below and above the interface (the latter at the middle of y).
    pub values: [f64; 2],
    /// How much the value above the interface rises from y = 0 to the last y.
    pub bias: f64,
    /// Standard deviation of the added noise (data units).
    pub noise: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl PlanarInterface {
    /// Builds the phantom (unit spacing).
    pub fn build(&self) -> Result<Volume> {
        let [nx, ny, nz] = self.size;
        let mut rng = SplitMix(self.seed);
        let [a, b] = self.values;
        let mut values = Vec::with_capacity(nx * ny * nz);
        for row in 0..ny * nz {
            let t = (row % ny) as f64 / (ny.max(2) - 1) as f64 - 0.5;
            let b = b + self.bias * t;
            for x in 0..nx {
                let beyond = (x as f64 + 0.5 - self.at).clamp(0.0, 1.0);
                let v = a + (b - a) * beyond + self.noise * rng.gaussian();
                values.push(v as f32);
            }
        }
        let grid = Grid::new(self.size, [1.0; 3], [0.0; 3])?;
        Volume::from_vec(grid, values)
    }
}

/// SplitMix64 with Box–Muller: reproducible noise without a dependency.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn uniform(&mut self) -> f64 {
        ((self.next() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn gaussian(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// Scores of estimated fractions against the truth.
#[derive(Clone, Debug, PartialEq)]
pub struct FractionError {
    /// Mean over boundary voxels (true fractions not all 0/1) of half the L1 distance.
    pub boundary_error: f64,
    /// Boundary voxels counted.
    pub boundary_voxels: usize,
    /// Mean of half the L1 distance over all voxels.
    pub overall_error: f64,
    /// Σ of each material's estimated fractions (voxels³).
    pub volume: Vec<f64>,
}

/// Compares `estimate` with `truth` (both `[.., k]`).
pub fn score(estimate: &[f32], truth: &[f32], k: usize) -> FractionError {
    let (mut be, mut bn, mut all) = (0.0f64, 0usize, 0.0f64);
    let mut volume = vec![0.0f64; k];
    for (e, t) in estimate.chunks(k).zip(truth.chunks(k)) {
        let d: f64 = e
            .iter()
            .zip(t)
            .map(|(a, b)| (*a as f64 - *b as f64).abs())
            .sum::<f64>()
            / 2.0;
        all += d;
        if t.iter().all(|&f| f < 1.0) {
            be += d;
            bn += 1;
        }
        for c in 0..k {
            volume[c] += e[c] as f64;
        }
    }
    let n = (truth.len() / k).max(1) as f64;
    FractionError {
        boundary_error: be / bn.max(1) as f64,
        boundary_voxels: bn,
        overall_error: all / n,
        volume,
    }
}
