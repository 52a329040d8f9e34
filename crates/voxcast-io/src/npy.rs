//! NumPy `.npy` (format versions 1–3).
//!
//! Axis convention: a C-order array of shape `(nz, ny, nx)` is indexed `a[z, y, x]` and maps
//! onto voxcast's x-fastest layout without a copy. A Fortran-order array means the same logical
//! array `a[z, y, x]` (as `np.asfortranarray` saves it), so it is transposed on load. 2-D
//! arrays `(ny, nx)` load as one slice. `.npy` has no geometry: spacing and origin come from
//! [`ReadOptions`] (default 1 and 0). Boolean arrays load as uint8; 64-bit integers as int32
//! (when they fit) or float64.

use std::io::Write;
use std::path::Path;

use voxcast::{Error, Result, Volume, VoxelType};

use crate::decode::{self, Buf, Codec, Endian, Payload, Scalar};
use crate::write_util::{le_bytes, werr};
use crate::{Loaded, ReadOptions};

fn descr(d: &str, path: &Path) -> Result<(Scalar, Endian)> {
    let bad = || {
        Error::file(
            path,
            format!(
                "descr: '{}' is not a scalar dtype voxcast reads",
                d.chars().take(40).collect::<String>()
            ),
        )
    };
    let (e, t) = d.split_at(d.char_indices().nth(1).map_or(0, |(i, _)| i).min(d.len()));
    let endian = match e {
        "<" | "|" | "=" => Endian::Little,
        ">" => Endian::Big,
        _ => return Err(bad()),
    };
    let s = match t {
        "u1" | "b1" => Scalar::U8,
        "i1" => Scalar::I8,
        "u2" => Scalar::U16,
        "i2" => Scalar::I16,
        "u4" => Scalar::U32,
        "i4" => Scalar::I32,
        "i8" => Scalar::I64,
        "u8" => Scalar::U64,
        "f4" => Scalar::F32,
        "f8" => Scalar::F64,
        _ => return Err(bad()),
    };
    Ok((s, endian))
}

/// The value of `'key':` in the header dict, up to the next top-level comma.
fn dict_value<'a>(h: &'a str, key: &str) -> Option<&'a str> {
    let k = h
        .find(&format!("'{key}'"))
        .or_else(|| h.find(&format!("\"{key}\"")))?;
    let rest = h[k + key.len() + 2..]
        .trim_start()
        .strip_prefix(':')?
        .trim_start();
    if rest.starts_with('(') {
        let e = rest.find(')')?;
        Some(&rest[..=e])
    } else {
        let e = rest.find([',', '}']).unwrap_or(rest.len());
        Some(rest[..e].trim())
    }
}

/// Reads a `.npy` file.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Loaded> {
    let head = decode::read_head(path, 1 << 16)?;
    if head.len() < 10 || !head.starts_with(b"\x93NUMPY") {
        return Err(crate::sniff::not_format(
            path,
            "NumPy .npy",
            "no \\x93NUMPY magic at the start",
            &head,
        ));
    }
    let (hlen, start) = match head[6] {
        1 => (u16::from_le_bytes([head[8], head[9]]) as usize, 10),
        2 | 3 if head.len() >= 12 => (
            u32::from_le_bytes([head[8], head[9], head[10], head[11]]) as usize,
            12,
        ),
        v => {
            return Err(Error::file(
                path,
                format!("version: {v} is not a .npy version voxcast reads"),
            ))
        }
    };
    let h = head
        .get(start..start + hlen)
        .ok_or_else(|| Error::file(path, format!("header_len: {hlen} bytes run past the file")))?;
    let h = String::from_utf8_lossy(h);
    let d = dict_value(&h, "descr")
        .ok_or_else(|| Error::file(path, "descr: missing from the header"))?;
    let (sc, endian) = descr(d.trim_matches(|c| c == '\'' || c == '"'), path)?;
    let fortran = match dict_value(&h, "fortran_order") {
        Some("True") => true,
        Some("False") => false,
        other => {
            return Err(Error::file(
                path,
                format!("fortran_order: {other:?} is not True or False"),
            ))
        }
    };
    let shape = dict_value(&h, "shape")
        .ok_or_else(|| Error::file(path, "shape: missing from the header"))?;
    let shape: Vec<usize> = shape
        .trim_matches(|c| c == '(' || c == ')')
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| crate::geom::size(s, path, "shape"))
        .collect::<Result<_>>()?;
    // drop leading axes of length 1 (a (1, nz, ny, nx) array is still one volume)
    let mut sh: &[usize] = &shape;
    while sh.len() > 3 && sh[0] == 1 {
        sh = &sh[1..];
    }
    let dims = match *sh {
        [nz, ny, nx] => [nx, ny, nz],
        [ny, nx] => [nx, ny, 1],
        [nx] => [nx, 1, 1],
        _ => {
            return Err(Error::file(
                path,
                format!("shape: {shape:?}; voxcast reads 1-, 2- and 3-D arrays"),
            ))
        }
    };
    let count = decode::voxel_count(&dims, path, "shape")?;
    let p = Payload {
        path,
        offset: (start + hlen) as u64,
        codec: Codec::Raw,
        scalar: sc,
        endian,
        count,
        field: "shape",
        mmap: opts.memory_map,
    };
    let mut warnings = Vec::new();
    let data = if fortran && dims.iter().filter(|&&d| d > 1).count() > 1 {
        let b = decode::load_buf(&p)?;
        transpose(b, dims, path)?.finish(&mut warnings)
    } else {
        decode::load_data(&p, &mut warnings)?
    };
    let grid = crate::geom::plain_grid(
        dims,
        opts.spacing.unwrap_or([1.0; 3]),
        opts.origin.unwrap_or([0.0; 3]),
        path,
        "spacing",
    )?;
    let volume = crate::make_volume(grid, data, path)?;
    Ok(Loaded::plain(volume, false, sc.name(), warnings))
}

/// Fortran order stores `a[z, y, x]` with z fastest: reorder to x fastest.
fn transpose(b: Buf, dims: [usize; 3], path: &Path) -> Result<Buf> {
    let [nx, ny, nz] = dims;
    let mut out = match &b {
        Buf::U8(_) => Buf::zeroed(Scalar::U8, b.len(), path)?,
        Buf::I8(_) => Buf::zeroed(Scalar::I8, b.len(), path)?,
        Buf::U16(_) => Buf::zeroed(Scalar::U16, b.len(), path)?,
        Buf::I16(_) => Buf::zeroed(Scalar::I16, b.len(), path)?,
        Buf::U32(_) => Buf::zeroed(Scalar::U32, b.len(), path)?,
        Buf::I32(_) => Buf::zeroed(Scalar::I32, b.len(), path)?,
        Buf::I64(_) => Buf::zeroed(Scalar::I64, b.len(), path)?,
        Buf::U64(_) => Buf::zeroed(Scalar::U64, b.len(), path)?,
        Buf::F32(_) => Buf::zeroed(Scalar::F32, b.len(), path)?,
        Buf::F64(_) => Buf::zeroed(Scalar::F64, b.len(), path)?,
    };
    macro_rules! tr {
        ($src:expr, $dst:expr) => {
            for z in 0..nz {
                for y in 0..ny {
                    for x in 0..nx {
                        // Fortran index of a[z, y, x]: z + nz*(y + ny*x)
                        $dst[x + nx * (y + ny * z)] = $src[z + nz * (y + ny * x)];
                    }
                }
            }
        };
    }
    match (&b, &mut out) {
        (Buf::U8(s), Buf::U8(d)) => tr!(s, d),
        (Buf::I8(s), Buf::I8(d)) => tr!(s, d),
        (Buf::U16(s), Buf::U16(d)) => tr!(s, d),
        (Buf::I16(s), Buf::I16(d)) => tr!(s, d),
        (Buf::U32(s), Buf::U32(d)) => tr!(s, d),
        (Buf::I32(s), Buf::I32(d)) => tr!(s, d),
        (Buf::I64(s), Buf::I64(d)) => tr!(s, d),
        (Buf::U64(s), Buf::U64(d)) => tr!(s, d),
        (Buf::F32(s), Buf::F32(d)) => tr!(s, d),
        (Buf::F64(s), Buf::F64(d)) => tr!(s, d),
        _ => {}
    }
    Ok(out)
}

/// Writes a version-1 `.npy`: C order, shape `(nz, ny, nx)`, little-endian.
pub(crate) fn write(w: &mut dyn Write, v: &Volume) -> Result<()> {
    let g = v.grid();
    let d = match v.data().voxel_type() {
        VoxelType::U8 => "|u1",
        VoxelType::I8 => "|i1",
        VoxelType::U16 => "<u2",
        VoxelType::I16 => "<i2",
        VoxelType::U32 => "<u4",
        VoxelType::I32 => "<i4",
        VoxelType::F32 => "<f4",
        VoxelType::F64 => "<f8",
    };
    let mut h = format!(
        "{{'descr': '{d}', 'fortran_order': False, 'shape': ({}, {}, {}), }}",
        g.dims[2], g.dims[1], g.dims[0]
    );
    // pad so that the data start on a 64-byte boundary, as numpy does
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    w.write_all(b"\x93NUMPY\x01\x00").map_err(werr)?;
    w.write_all(&(h.len() as u16).to_le_bytes()).map_err(werr)?;
    w.write_all(h.as_bytes()).map_err(werr)?;
    w.write_all(&le_bytes(v)).map_err(werr)?;
    Ok(())
}
