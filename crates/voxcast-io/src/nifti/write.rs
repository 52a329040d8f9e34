//! Writing NIfTI-1 (`n+1`, little-endian), geometry from LPS converted to RAS.

use std::io::Write;

use voxcast::{Error, Result, Volume, VoxelType};

use crate::geom::{self, flip_xy};
use crate::write_util::{le_bytes, werr};

fn datatype(t: VoxelType) -> (i16, i16) {
    match t {
        VoxelType::U8 => (2, 8),
        VoxelType::I16 => (4, 16),
        VoxelType::I32 => (8, 32),
        VoxelType::F32 => (16, 32),
        VoxelType::F64 => (64, 64),
        VoxelType::I8 => (256, 8),
        VoxelType::U16 => (512, 16),
        VoxelType::U32 => (768, 32),
    }
}

/// The qform quaternion (b, c, d) and qfac of an orthonormal direction matrix whose columns
/// are `cols` (RAS), following the NIfTI reference `mat44_to_quatern`.
fn quatern(cols: [[f64; 3]; 3]) -> ([f64; 3], f64) {
    let mut r = [[0.0; 3]; 3];
    for (c, col) in cols.iter().enumerate() {
        for row in 0..3 {
            r[row][c] = col[row];
        }
    }
    let det = geom::det3(r);
    let qfac = if det < 0.0 { -1.0 } else { 1.0 };
    if qfac < 0.0 {
        for row in r.iter_mut() {
            row[2] = -row[2];
        }
    }
    let a = r[0][0] + r[1][1] + r[2][2] + 1.0;
    let (a, b, c, d) = if a > 0.5 {
        let a = 0.5 * a.sqrt();
        (
            a,
            0.25 * (r[2][1] - r[1][2]) / a,
            0.25 * (r[0][2] - r[2][0]) / a,
            0.25 * (r[1][0] - r[0][1]) / a,
        )
    } else {
        let xd = 1.0 + r[0][0] - (r[1][1] + r[2][2]);
        let yd = 1.0 + r[1][1] - (r[0][0] + r[2][2]);
        let zd = 1.0 + r[2][2] - (r[0][0] + r[1][1]);
        if xd > 1.0 {
            let b = 0.5 * xd.sqrt();
            (
                0.25 * (r[2][1] - r[1][2]) / b,
                b,
                0.25 * (r[0][1] + r[1][0]) / b,
                0.25 * (r[0][2] + r[2][0]) / b,
            )
        } else if yd > 1.0 {
            let c = 0.5 * yd.sqrt();
            (
                0.25 * (r[0][2] - r[2][0]) / c,
                0.25 * (r[0][1] + r[1][0]) / c,
                c,
                0.25 * (r[1][2] + r[2][1]) / c,
            )
        } else {
            let d = 0.5 * zd.sqrt();
            (
                0.25 * (r[1][0] - r[0][1]) / d,
                0.25 * (r[0][2] + r[2][0]) / d,
                0.25 * (r[1][2] + r[2][1]) / d,
                d,
            )
        }
    };
    let s = if a < 0.0 { -1.0 } else { 1.0 };
    ([b * s, c * s, d * s], qfac)
}

/// Writes a single-file NIfTI-1 (`n+1`), little-endian, sform and qform (code 1, scanner)
/// from the LPS geometry converted to RAS, no rescale; gzip-compressed when `gzip`.
pub(crate) fn write(w: &mut dyn Write, v: &Volume, gzip: bool) -> Result<()> {
    let g = v.grid();
    let mut h = vec![0u8; 352];
    let put = |h: &mut Vec<u8>, o: usize, b: &[u8]| h[o..o + b.len()].copy_from_slice(b);
    put(&mut h, 0, &348i32.to_le_bytes());
    let dims = [
        3i16,
        g.dims[0] as i16,
        g.dims[1] as i16,
        g.dims[2] as i16,
        1,
        1,
        1,
        1,
    ];
    if g.dims.iter().any(|&d| d > i16::MAX as usize) {
        return Err(Error::Unsupported(format!(
            "NIfTI-1 holds at most 32767 points per axis, the volume has {:?}",
            g.dims
        )));
    }
    for (i, d) in dims.iter().enumerate() {
        put(&mut h, 40 + 2 * i, &d.to_le_bytes());
    }
    let (dt, bitpix) = datatype(v.data().voxel_type());
    put(&mut h, 70, &dt.to_le_bytes());
    put(&mut h, 72, &bitpix.to_le_bytes());
    let cols = [0, 1, 2].map(|a| flip_xy(g.direction[a]));
    let (q, qfac) = quatern(cols);
    let pixdim = [
        qfac,
        g.spacing[0],
        g.spacing[1],
        g.spacing[2],
        1.0,
        1.0,
        1.0,
        1.0,
    ];
    for (i, p) in pixdim.iter().enumerate() {
        put(&mut h, 76 + 4 * i, &(*p as f32).to_le_bytes());
    }
    put(&mut h, 108, &352f32.to_le_bytes());
    put(&mut h, 112, &0f32.to_le_bytes()); // scl_slope 0: no scaling
    h[123] = 2; // xyzt_units: millimetres
    put(&mut h, 148, b"voxcast");
    put(&mut h, 252, &1i16.to_le_bytes());
    put(&mut h, 254, &1i16.to_le_bytes());
    let o = flip_xy(g.origin);
    for (i, x) in [q[0], q[1], q[2], o[0], o[1], o[2]].iter().enumerate() {
        put(&mut h, 256 + 4 * i, &(*x as f32).to_le_bytes());
    }
    for row in 0..3 {
        let vals = [
            cols[0][row] * g.spacing[0],
            cols[1][row] * g.spacing[1],
            cols[2][row] * g.spacing[2],
            o[row],
        ];
        for (c, x) in vals.iter().enumerate() {
            put(&mut h, 280 + 16 * row + 4 * c, &(*x as f32).to_le_bytes());
        }
    }
    put(&mut h, 344, b"n+1\0");
    let bytes = le_bytes(v);
    if gzip {
        let mut z = flate2::write::GzEncoder::new(w, flate2::Compression::new(4));
        z.write_all(&h).map_err(werr)?;
        z.write_all(&bytes).map_err(werr)?;
        z.finish().map_err(werr)?;
    } else {
        w.write_all(&h).map_err(werr)?;
        w.write_all(&bytes).map_err(werr)?;
    }
    Ok(())
}
