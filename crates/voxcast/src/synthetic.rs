//! Synthetic volumes: the Marschner–Lobb test signal and small analytic fields for tests.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::volume::{Grid, Volume, VoxelType};

/// A synthetic volume the engine can generate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Generator {
    /// Marschner–Lobb [ML94]: f_M = 6, α = 0.25 on [−1, 1]³, values in [0, 1].
    MarschnerLobb,
    /// A solid ball: value 1 − r/R over [−1, 1]³, so the isosurface 0.5 is a sphere of radius R/2
    /// (R = 1: the 0.5 isosurface has radius 0.5); values clamped to [0, 1].
    Sphere,
    /// A small ball: value 1 − r/0.2 inside r < 0.2, 0 elsewhere — 3% of the box, the rest empty
    /// (the sparse scene of the acceleration benchmarks).
    Blob,
    /// Constant 1 in every grid point: a homogeneous box for analytic opacity tests.
    Box,
    /// A linear ramp along x: value = (x + 1) / 2 over [−1, 1], exactly linear in the index.
    Ramp,
}

impl Generator {
    /// The scene names of every generator.
    pub const NAMES: [&'static str; 5] = ["marschner-lobb", "sphere", "blob", "box", "ramp"];

    /// Parses a scene's `volume.source` name; `None` for a file path.
    pub fn from_name(name: &str) -> Option<Generator> {
        Some(match name {
            "marschner-lobb" => Generator::MarschnerLobb,
            "sphere" => Generator::Sphere,
            "box" => Generator::Box,
            "blob" => Generator::Blob,
            "ramp" => Generator::Ramp,
            _ => return None,
        })
    }

    /// The continuous field at a point of [−1, 1]³.
    pub fn eval(self, x: f64, y: f64, z: f64) -> f64 {
        match self {
            Generator::MarschnerLobb => marschner_lobb(x, y, z),
            Generator::Sphere => (1.0 - (x * x + y * y + z * z).sqrt()).clamp(0.0, 1.0),
            Generator::Box => 1.0,
            Generator::Blob => (1.0 - (x * x + y * y + z * z).sqrt() / 0.2).max(0.0),
            Generator::Ramp => (x + 1.0) / 2.0,
        }
    }

    /// Samples the field on `size` grid points spanning [−1, 1]³ (spacing 2/(n − 1)), stored as
    /// `dtype`: float32 as is, uint8 as round(255 ρ), uint16 as round(65535 ρ) (as the VTK peer
    /// does, so that both render the same numbers).
    pub fn generate(self, size: [usize; 3], dtype: VoxelType) -> Result<Volume> {
        self.generate_region(size, dtype, [0; 3], size)
    }

    /// The grid points `[lo, hi)` of the `size`-point volume [`Generator::generate`] makes,
    /// placed where they sit in it, with the same values (a portion of it, made without the
    /// rest: distributed rendering).
    pub fn generate_region(
        self,
        size: [usize; 3],
        dtype: VoxelType,
        lo: [usize; 3],
        hi: [usize; 3],
    ) -> Result<Volume> {
        if size.iter().any(|&n| n < 2) {
            return Err(Error::invalid(
                "volume.size",
                format!("synthetic volumes need at least 2 points per axis, got {size:?}"),
            ));
        }
        if (0..3).any(|a| !(lo[a] < hi[a] && hi[a] <= size[a])) {
            return Err(Error::invalid(
                "volume",
                format!("region {lo:?}..{hi:?} is not inside the {size:?} grid"),
            ));
        }
        let spacing = [0, 1, 2].map(|a| 2.0 / (size[a] - 1) as f64);
        let region = [0, 1, 2].map(|a| hi[a] - lo[a]);
        let origin = [0, 1, 2].map(|a| -1.0 + lo[a] as f64 * spacing[a]);
        let grid = Grid::new(region, spacing, origin)?;
        let coord = |a: usize, i: usize| -1.0 + (lo[a] + i) as f64 * spacing[a];
        match dtype {
            VoxelType::F32 => Volume::from_vec(
                grid,
                parallel_map(region, |i, j, k| {
                    self.eval(coord(0, i), coord(1, j), coord(2, k)) as f32
                }),
            ),
            VoxelType::U8 => Volume::from_vec(
                grid,
                parallel_map(region, |i, j, k| {
                    (self.eval(coord(0, i), coord(1, j), coord(2, k)) * 255.0)
                        .round_ties_even()
                        .clamp(0.0, 255.0) as u8
                }),
            ),
            VoxelType::U16 => Volume::from_vec(
                grid,
                parallel_map(region, |i, j, k| {
                    (self.eval(coord(0, i), coord(1, j), coord(2, k)) * 65535.0)
                        .round_ties_even()
                        .clamp(0.0, 65535.0) as u16
                }),
            ),
            other => Err(Error::invalid(
                "volume.dtype",
                format!("synthetic volumes are float32, uint8 or uint16, not {other}"),
            )),
        }
    }
}

/// A generator evaluated exactly at every position (no reconstruction error): the reference
/// that reconstruction filters are measured against. Addressed in the grid indices of a
/// `size`-point volume over [−1, 1]³, like the generated volume it stands for.
pub struct AnalyticField {
    generator: Generator,
    dims: [usize; 3],
    scale: [f32; 3],
}

impl AnalyticField {
    /// The exact field of `generator` for a grid of `size` points (values as float32 data).
    pub fn new(generator: Generator, size: [usize; 3]) -> AnalyticField {
        AnalyticField {
            generator,
            dims: size,
            scale: [0, 1, 2].map(|a| 2.0 / (size[a] - 1) as f32),
        }
    }
}

impl crate::sample::Field for AnalyticField {
    fn dims(&self) -> [usize; 3] {
        self.dims
    }

    fn value(&self, p: glam::Vec3A) -> f32 {
        let w =
            |a: usize| (-1.0 + p[a].clamp(0.0, (self.dims[a] - 1) as f32) * self.scale[a]) as f64;
        self.generator.eval(w(0), w(1), w(2)) as f32
    }

    fn classified<C: Fn(f32) -> glam::Vec4>(&self, p: glam::Vec3A, classify: &C) -> glam::Vec4 {
        classify(self.value(p))
    }
}

/// Fills a grid of `size` points with `f(i, j, k)`, one z-slice per task (the trigonometry of
/// a 512³ volume takes seconds on one core).
fn parallel_map<T: Send + Default + Clone>(
    size: [usize; 3],
    f: impl Fn(usize, usize, usize) -> T + Sync,
) -> Vec<T> {
    let slab = size[0] * size[1];
    // For the zero defaults of voxel types `vec!` hands out untouched pages, so the advice
    // lands before the slices fill them.
    let mut out = vec![T::default(); slab * size[2]];
    crate::huge_pages::advise_huge_pages(&mut out);
    out.par_chunks_mut(slab).enumerate().for_each(|(k, slice)| {
        for j in 0..size[1] {
            for i in 0..size[0] {
                slice[i + size[0] * j] = f(i, j, k);
            }
        }
    });
    out
}

/// The Marschner–Lobb signal ρ(x, y, z) with f_M = 6, α = 0.25.
pub fn marschner_lobb(x: f64, y: f64, z: f64) -> f64 {
    use std::f64::consts::PI;
    const F_M: f64 = 6.0;
    const ALPHA: f64 = 0.25;
    let r = (x * x + y * y).sqrt();
    let rho_r = (2.0 * PI * F_M * (PI * r / 2.0).cos()).cos();
    (1.0 - (PI * z / 2.0).sin() + ALPHA * (1.0 + rho_r)) / (2.0 * (1.0 + ALPHA))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses() {
        for name in Generator::NAMES {
            assert!(Generator::from_name(name).is_some(), "{name}");
        }
    }

    #[test]
    fn marschner_lobb_has_its_known_values_and_range() {
        // At the origin: (1 - 0 + 0.25 (1 + cos(12π))) / 2.5 = 1.5 / 2.5.
        assert!((marschner_lobb(0.0, 0.0, 0.0) - 0.6).abs() < 1e-12);
        let v = Generator::MarschnerLobb
            .generate([41, 41, 41], VoxelType::F32)
            .unwrap();
        let r = v.range();
        assert!(r.min >= 0.0 && r.max <= 1.0 && r.max - r.min > 0.9, "{r:?}");
        assert_eq!(v.grid().spacing, [0.05; 3]);
    }

    #[test]
    fn integer_types_round_like_the_peer() {
        let v = Generator::Ramp.generate([3, 2, 2], VoxelType::U8).unwrap();
        let vals: Vec<f32> = (0..3).map(|i| v.data().get_f32(i)).collect();
        assert_eq!(vals, vec![0.0, 128.0, 255.0]);
    }
}
