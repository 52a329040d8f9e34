//! Test volumes of any size, written straight into a store chunk by chunk (in parallel,
//! memory bounded by a few chunks per thread): the Marschner–Lobb signal, a spherical shell,
//! and sparse blobs in an empty box (chunks no blob reaches are never computed nor stored,
//! so an 8192³ volume takes a few GB on disk).

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use voxcast::{Error, Result, VoxelType};

use crate::read::StoreVoxel;
use crate::with_type;
use crate::write::{StoreWriter, WriteOptions};

/// A generated signal, over [−1, 1]³ like the engine's generators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    /// Marschner–Lobb (f_M = 6, α = 0.25): dense, every chunk stored.
    MarschnerLobb,
    /// A shell of radius 0.6 and half-thickness 0.1 (a tent profile), zero elsewhere.
    SphereShell,
    /// Eight balls of radius 0.04 (value 1 − r/R) at fixed places, zero elsewhere.
    SparseBlobs,
}

/// Radius of each sparse blob, in [−1, 1]³ units.
const BLOB_RADIUS: f64 = 0.04;
/// Shell radius and half-thickness.
const SHELL: (f64, f64) = (0.6, 0.1);

impl Signal {
    /// The command-line names.
    pub const NAMES: [&'static str; 3] = ["marschner-lobb", "sphere-shell", "sparse-blobs"];

    /// Parses a name of [`Signal::NAMES`].
    pub fn from_name(name: &str) -> Option<Signal> {
        Some(match name {
            "marschner-lobb" => Signal::MarschnerLobb,
            "sphere-shell" => Signal::SphereShell,
            "sparse-blobs" => Signal::SparseBlobs,
            _ => return None,
        })
    }

    /// The blob centres: fixed, spread by a hash over [−0.8, 0.8]³.
    fn blobs() -> [[f64; 3]; 8] {
        std::array::from_fn(|i| {
            std::array::from_fn(|a| {
                let draw = voxcast::integrate::uniform(0x5eed_b10b, (i * 3 + a) as u64) as f64;
                -0.8 + 1.6 * draw
            })
        })
    }

    /// The value in [0, 1] at a point of [−1, 1]³.
    pub fn eval(self, p: [f64; 3]) -> f64 {
        match self {
            Signal::MarschnerLobb => voxcast::synthetic::marschner_lobb(p[0], p[1], p[2]),
            Signal::SphereShell => {
                let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                (1.0 - (r - SHELL.0).abs() / SHELL.1).max(0.0)
            }
            Signal::SparseBlobs => Signal::blobs()
                .iter()
                .map(|c| {
                    let d = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2))
                        .sqrt();
                    (1.0 - d / BLOB_RADIUS).max(0.0)
                })
                .fold(0.0, f64::max),
        }
    }

    /// Can the box `[lo, hi]` (in [−1, 1]³ units) hold a nonzero value?
    fn may_touch(self, lo: [f64; 3], hi: [f64; 3]) -> bool {
        // Distance from a point to the box, and the farthest corner.
        let near = |c: [f64; 3]| -> f64 {
            (0..3)
                .map(|a| (lo[a] - c[a]).max(c[a] - hi[a]).max(0.0).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let far = |c: [f64; 3]| -> f64 {
            (0..3)
                .map(|a| (c[a] - lo[a]).abs().max((hi[a] - c[a]).abs()).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        match self {
            Signal::MarschnerLobb => true,
            Signal::SphereShell => {
                near([0.0; 3]) < SHELL.0 + SHELL.1 && far([0.0; 3]) > SHELL.0 - SHELL.1
            }
            Signal::SparseBlobs => Signal::blobs().iter().any(|&c| near(c) < BLOB_RADIUS),
        }
    }
}

/// What [`generate`] wrote.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The store.
    pub path: PathBuf,
    /// Level 0's chunks in all.
    pub chunks: usize,
    /// Level 0's chunks stored (the others are empty).
    pub stored: usize,
    /// The levels written.
    pub levels: usize,
}

/// Writes `signal` on `dims` grid points spanning [−1, 1]³ as `voxel_type` (float32 as is,
/// uint8 as round(255 ρ), uint16 as round(65535 ρ), as the engine's generators do) into the
/// OME-Zarr store `out`, with its pyramid.
pub fn generate(
    signal: Signal,
    dims: [u64; 3],
    voxel_type: VoxelType,
    out: &Path,
    opts: WriteOptions,
) -> Result<Generated> {
    let scale = match voxel_type {
        VoxelType::F32 | VoxelType::F64 => 1.0,
        VoxelType::U8 => 255.0,
        VoxelType::U16 => 65535.0,
        other => {
            return Err(Error::invalid(
                "dtype",
                format!("generated volumes are float32, float64, uint8 or uint16, not {other}"),
            ))
        }
    };
    let spacing = [0, 1, 2].map(|a| 2.0 / (dims[a].max(2) - 1) as f64);
    let mut writer = StoreWriter::create(out, dims, voxel_type, spacing, [-1.0; 3], opts)?;
    let chunks = writer.chunks(0);
    let chunk = writer.levels()[0].chunk;
    let coord = |a: usize, i: u64| -1.0 + i as f64 * spacing[a];
    let ranges: Vec<([u64; 3], [f64; 2])> = with_type!(voxel_type, T, {
        let w = &writer;
        chunks
            .par_iter()
            .filter(|c| {
                let lo = [0, 1, 2].map(|a| coord(a, c[a] * chunk[a]));
                let hi = [0, 1, 2].map(|a| coord(a, ((c[a] + 1) * chunk[a]).min(dims[a]) - 1));
                signal.may_touch(lo, hi)
            })
            .map(|&c| {
                let range = w.write_chunk::<T>(c, |lo, hi, out| {
                    fill_box::<T>(signal, lo, hi, out, &coord, scale);
                    Ok(())
                })?;
                Ok((c, range))
            })
            .collect::<Result<_>>()?
    });
    let stored = ranges
        .iter()
        .filter(|(_, r)| !(r[0] == 0.0 && r[1] == 0.0))
        .count();
    for (c, r) in ranges {
        writer.record(c, r);
    }
    let levels = writer.levels().len();
    let path = writer.finish()?;
    Ok(Generated {
        path,
        chunks: chunks.len(),
        stored,
        levels,
    })
}

/// Fills `out` (x fastest) with the signal on the box `[lo, hi)` of grid points.
fn fill_box<T: StoreVoxel>(
    signal: Signal,
    lo: [u64; 3],
    hi: [u64; 3],
    out: &mut [T],
    coord: &(dyn Fn(usize, u64) -> f64 + Sync),
    scale: f64,
) {
    let mut i = 0;
    for k in lo[2]..hi[2] {
        for j in lo[1]..hi[1] {
            for x in lo[0]..hi[0] {
                let v = signal.eval([coord(0, x), coord(1, j), coord(2, k)]) * scale;
                // Ties to even, clamped: what the engine's generators store.
                let v = if scale > 1.0 {
                    v.round_ties_even().clamp(0.0, scale)
                } else {
                    v
                };
                out[i] = T::from_f64(v);
                i += 1;
            }
        }
    }
}
