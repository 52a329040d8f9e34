//! The cubic B-spline prefilter: turns grid values into B-spline coefficients so that the
//! B-spline through them interpolates the values (Unser's recursive filter, pole √3 − 2,
//! causal then anticausal pass, mirror boundaries).

use rayon::prelude::*;

use crate::volume::Voxel;

/// The pole of the cubic B-spline's inverse filter.
const POLE: f64 = -0.267_949_192_431_122_7; // √3 − 2

/// Prefilters one line in place (double precision, exact mirror-boundary initialisation).
pub fn prefilter_line(c: &mut [f64]) {
    let n = c.len();
    if n < 2 {
        return;
    }
    let z = POLE;
    let gain = (1.0 - z) * (1.0 - 1.0 / z); // = 6
    for v in c.iter_mut() {
        *v *= gain;
    }
    // Causal initialisation for the mirror-symmetric extension (period 2n − 2): the exact sum
    // when the line is short, the truncated one once z^k is negligible.
    let horizon = (f64::EPSILON.ln() / z.abs().ln()).ceil() as usize;
    if horizon < n {
        let mut zk = z;
        let mut sum = c[0];
        for &v in &c[1..horizon] {
            sum += zk * v;
            zk *= z;
        }
        c[0] = sum;
    } else {
        let zn = z.powi(n as i32 - 1);
        let iz = 1.0 / z;
        let mut z1 = z;
        let mut z2 = zn * zn * iz;
        let mut sum = c[0] + zn * c[n - 1];
        for &v in &c[1..n - 1] {
            sum += (z1 + z2) * v;
            z1 *= z;
            z2 *= iz;
        }
        c[0] = sum / (1.0 - zn * zn);
    }
    for k in 1..n {
        c[k] += z * c[k - 1];
    }
    c[n - 1] = (z / (z * z - 1.0)) * (c[n - 1] + z * c[n - 2]);
    for k in (0..n - 1).rev() {
        c[k] = z * (c[k + 1] - c[k]);
    }
}

/// Prefilters a whole volume along x, y and z: the returned coefficients (f32, x fastest) are
/// what [`super::Cubic`] with [`super::BSplineKernel`] evaluates to interpolate `data`.
/// Costs one `f32` per voxel beyond the volume.
pub fn prefilter_bspline<T: Voxel>(data: &[T], dims: [usize; 3]) -> Vec<f32> {
    let [nx, ny, nz] = dims;
    let mut out: Vec<f32> = data.iter().map(|v| v.to_f32()).collect();
    // x lines are contiguous; y and z lines are gathered into a scratch line per task.
    out.par_chunks_mut(nx).for_each_init(
        || vec![0f64; nx],
        |line, row| {
            for (l, v) in line.iter_mut().zip(row.iter()) {
                *l = *v as f64;
            }
            prefilter_line(line);
            for (v, l) in row.iter_mut().zip(line.iter()) {
                *v = *l as f32;
            }
        },
    );
    let slab = nx * ny;
    out.par_chunks_mut(slab).for_each_init(
        || vec![0f64; ny],
        |line, plane| {
            for i in 0..nx {
                for j in 0..ny {
                    line[j] = plane[i + nx * j] as f64;
                }
                prefilter_line(line);
                for j in 0..ny {
                    plane[i + nx * j] = line[j] as f32;
                }
            }
        },
    );
    // z lines: columns are strided by a whole slab; tasks own disjoint column ranges and
    // write in place, so no second copy of the volume is needed.
    struct Columns(*mut f32);
    // SAFETY: each task below touches only the columns start..start + width of every slab,
    // and the ranges of different tasks do not overlap.
    unsafe impl Sync for Columns {}
    let base = Columns(out.as_mut_ptr());
    let base = &base;
    (0..slab).into_par_iter().step_by(64).for_each_init(
        || vec![0f64; nz * 64],
        |lines, start| {
            let width = 64.min(slab - start);
            for k in 0..nz {
                for c in 0..width {
                    // SAFETY: start + c + slab·k < nx·ny·nz = out.len(); disjoint per task.
                    lines[c * nz + k] = unsafe { *base.0.add(start + c + slab * k) } as f64;
                }
            }
            for c in 0..width {
                prefilter_line(&mut lines[c * nz..(c + 1) * nz]);
            }
            for k in 0..nz {
                for c in 0..width {
                    // SAFETY: as above.
                    unsafe { *base.0.add(start + c + slab * k) = lines[c * nz + k] as f32 };
                }
            }
        },
    );
    out
}
