//! MRC / CCP4 maps (`.mrc`, `.map`, `.ccp4`, `.mrcs`), MRC2014 with the older variants.
//!
//! The file stores columns, rows and sections; `mapc`/`mapr`/`maps` say which of X, Y, Z each
//! is. voxcast reorders the voxels so that grid axis i = X, j = Y, k = Z. Voxel size =
//! `cella / (mx, my, mz)` in Å (1 where the header gives 0). The origin is the MRC2000
//! `origin` field when it is non-zero, else `nxstart/nystart/nzstart` × voxel size (the
//! ChimeraX rule). The extended header (`nsymbt` bytes) is skipped. Modes: 0 int8 (MRC2014;
//! mrcfile reads it so), 1 int16, 2 float32, 6 uint16, 12 float16 (→ float32); complex and
//! 4-bit modes are refused. The world is Å, not a patient frame: not oriented. A map
//! compressed whole with gzip or bzip2 (`.map.gz`, `.mrc.bz2`, as the EMDB distributes them
//! and mrcfile reads them) is decompressed as it is read.

use std::io::Read;
use std::path::Path;

use voxcast::{Error, Result};

use crate::decode::{self, Buf, Codec, Endian, Payload, Scalar};
use crate::{Loaded, ReadOptions};

/// The error for a file without the MRC stamp whose header is no MRC header (`detail` says
/// which field is wrong): "not an MRC/CCP4 file" first, then what it looks like.
fn not_mrc(path: &Path, head: &[u8], detail: &str) -> Error {
    let seems = crate::sniff::describe(head)
        .map(|w| format!("; it looks like {w}"))
        .unwrap_or_default();
    let rec = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("rec"));
    let parrec = if rec {
        " (a Philips PAR/REC .REC file holds bare voxels described by its .PAR text file; \
         voxcast does not read PAR/REC: convert it to NIfTI, e.g. with dcm2niix or nibabel's \
         parrec2nii)"
    } else {
        ""
    };
    Error::file(
        path,
        format!(
            "not an MRC/CCP4 file: no 'MAP ' stamp at byte 208, and the header is not an MRC \
             header ({detail}){seems}{parrec}"
        ),
    )
}

/// How the whole file is compressed, by its first bytes.
fn compression(path: &Path) -> Result<Codec> {
    let m = decode::read_head(path, 3)?;
    Ok(if m.starts_with(b"\x1f\x8b") {
        Codec::Gzip
    } else if m.starts_with(b"BZh") {
        Codec::Bzip2
    } else {
        Codec::Raw
    })
}

/// The decompressed file from its start (a reader over the whole stream).
fn stream(path: &Path, codec: Codec) -> Result<Box<dyn Read>> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let f = std::io::BufReader::with_capacity(1 << 16, f);
    Ok(match codec {
        Codec::Gzip => Box::new(flate2::read::MultiGzDecoder::new(f)),
        Codec::Bzip2 => Box::new(bzip2::read::MultiBzDecoder::new(f)),
        _ => Box::new(f),
    })
}

/// The first `n` bytes of the decompressed file.
fn head(path: &Path, codec: Codec, n: usize) -> Result<Vec<u8>> {
    if codec == Codec::Raw {
        return decode::read_head(path, n);
    }
    let mut v = Vec::with_capacity(n);
    stream(path, codec)?
        .take(n as u64)
        .read_to_end(&mut v)
        .map_err(|e| {
            Error::file(
                path,
                format!("header: corrupt {} data: {e}", codec_name(codec)),
            )
        })?;
    Ok(v)
}

fn codec_name(c: Codec) -> &'static str {
    if c == Codec::Bzip2 {
        "bzip2"
    } else {
        "gzip"
    }
}

/// The voxels of a compressed map: the stream past its header and extended header, read with
/// the buffer bounded by what the compressed bytes can hold (gzip) or grown as data arrive.
fn compressed_voxels(p: &Payload, codec: Codec) -> Result<Buf> {
    let mut z = stream(p.path, codec)?;
    let skipped =
        std::io::copy(&mut (&mut z).take(p.offset), &mut std::io::sink()).map_err(|e| {
            Error::file(
                p.path,
                format!("nsymbt: corrupt data before the voxels: {e}"),
            )
        })?;
    if skipped < p.offset {
        return Err(Error::file(
            p.path,
            format!(
                "nsymbt: the voxels start at byte {} but the decompressed file ends at {skipped}",
                p.offset
            ),
        ));
    }
    let need = decode::payload_bytes(p)?;
    let clen = std::fs::metadata(p.path)
        .map_err(|e| Error::io(p.path, e))?
        .len();
    let bound = (codec == Codec::Gzip).then_some(clen);
    decode::read_stream(z, &Payload { codec, ..*p }, need, bound)
}

/// Reads an MRC/CCP4 map.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Loaded> {
    let codec = compression(path)?;
    let h = head(path, codec, 1024)?;
    let stamped = h.len() >= 212 && &h[208..212] == b"MAP ";
    // an unstamped file whose header makes no sense is plainly no MRC file: say that first
    let fault = |detail: String| {
        if stamped {
            Error::file(path, detail)
        } else {
            not_mrc(path, &h, &detail)
        }
    };
    if h.len() < 1024 {
        return Err(fault(format!(
            "header: {} bytes, an MRC header has 1024",
            h.len()
        )));
    }
    // machine stamp: 0x44 0x41/0x44 little-endian, 0x11 0x11 big-endian; old files have none,
    // then the byte order that gives a sane mode wins
    let endian = match h[212] {
        0x44 | 0x41 => Endian::Little,
        0x11 => Endian::Big,
        _ => {
            let m = i32::from_le_bytes([h[12], h[13], h[14], h[15]]);
            if (0..=16).contains(&m) {
                Endian::Little
            } else {
                Endian::Big
            }
        }
    };
    let word = |i: usize| {
        let b = [h[4 * i], h[4 * i + 1], h[4 * i + 2], h[4 * i + 3]];
        if endian == Endian::Little {
            b
        } else {
            [b[3], b[2], b[1], b[0]]
        }
    };
    let int = |i: usize| i32::from_le_bytes(word(i));
    let real = |i: usize| f32::from_le_bytes(word(i)) as f64;
    let n = [int(0), int(1), int(2)];
    if n.iter().any(|&d| d < 1) {
        return Err(fault(format!("nx/ny/nz: {n:?}, each must be at least 1")));
    }
    let mode = int(3);
    let (sc, half) = match mode {
        0 => (Scalar::I8, false),
        1 => (Scalar::I16, false),
        2 => (Scalar::F32, false),
        6 => (Scalar::U16, false),
        12 => (Scalar::U16, true),
        3 | 4 => {
            return Err(Error::file(
                path,
                format!("mode: {mode} is complex; voxcast renders real maps"),
            ))
        }
        _ => {
            return Err(fault(format!(
                "mode: {mode} is not an MRC mode voxcast reads (0, 1, 2, 6, 12)"
            )))
        }
    };
    let mut warnings = Vec::new();
    let mut map = [int(16), int(17), int(18)];
    let mut sorted = map;
    sorted.sort();
    if sorted != [1, 2, 3] {
        if map == [0, 0, 0] {
            warnings.push("mapc/mapr/maps are 0: taken as 1 2 3".to_string());
            map = [1, 2, 3];
        } else {
            return Err(fault(format!(
                "mapc/mapr/maps: {map:?} is not a permutation of 1 2 3"
            )));
        }
    }
    let file_dims = [n[0] as usize, n[1] as usize, n[2] as usize];
    let count = decode::voxel_count(&file_dims, path, "nx/ny/nz")?;
    let nsymbt = int(23);
    if nsymbt < 0 {
        return Err(Error::file(
            path,
            format!("nsymbt: {nsymbt}, the extended header length cannot be negative"),
        ));
    }
    let p = Payload {
        path,
        offset: 1024 + nsymbt as u64,
        codec: Codec::Raw,
        scalar: sc,
        endian,
        count,
        field: "nx/ny/nz",
        mmap: opts.memory_map,
    };
    // world axis (0 = X) of file axis a (0 = columns)
    let axis = [
        map[0] as usize - 1,
        map[1] as usize - 1,
        map[2] as usize - 1,
    ];
    let mut dims = [0usize; 3];
    for a in 0..3 {
        dims[axis[a]] = file_dims[a];
    }
    let data = if axis == [0, 1, 2] && !half && codec == Codec::Raw {
        decode::load_data(&p, &mut warnings)?
    } else {
        let b = if codec == Codec::Raw {
            decode::load_buf(&p)?
        } else {
            compressed_voxels(&p, codec)?
        };
        let b = if half { half_to_f32(b, path)? } else { b };
        permute(b, file_dims, axis, dims, path)?.finish(&mut warnings)
    };
    let sampling = [int(7), int(8), int(9)];
    let cell = [real(10), real(11), real(12)];
    let mut voxel = [1.0; 3];
    for w in 0..3 {
        if sampling[w] > 0 && cell[w].is_finite() && cell[w] > 0.0 {
            voxel[w] = cell[w] / sampling[w] as f64;
        }
    }
    if voxel == [1.0; 3] && cell.iter().all(|&c| c == 0.0) {
        warnings.push("cella is 0: voxel size 1 Å assumed".to_string());
    }
    let start = [int(4), int(5), int(6)];
    let field_origin = [real(49), real(50), real(51)];
    let origin = if field_origin.iter().any(|&o| o != 0.0 && o.is_finite()) {
        field_origin
    } else {
        let mut o = [0.0; 3];
        for a in 0..3 {
            o[axis[a]] = start[a] as f64 * voxel[axis[a]];
        }
        o
    };
    let grid = crate::geom::plain_grid(dims, voxel, origin, path, "cella/origin")?;
    let stored = if half { "float16" } else { sc.name() };
    Ok(Loaded::plain(
        crate::make_volume(grid, data, path)?,
        false,
        stored,
        warnings,
    ))
}

fn half_to_f32(b: Buf, path: &Path) -> Result<Buf> {
    let Buf::U16(v) = b else {
        return Err(Error::file(path, "mode 12: internal type mismatch"));
    };
    Ok(Buf::F32(v.into_iter().map(f16_to_f32).collect()))
}

/// IEEE half → single (exact).
fn f16_to_f32(h: u16) -> f32 {
    let s = ((h >> 15) as u32) << 31;
    let e = ((h >> 10) & 0x1f) as i32;
    let m = (h & 0x3ff) as u32;
    let bits = match (e, m) {
        (0, 0) => s,
        (0, m) => {
            return if s != 0 {
                -(m as f32) * 2f32.powi(-24)
            } else {
                m as f32 * 2f32.powi(-24)
            }
        }
        (31, 0) => s | 0x7f80_0000,
        (31, m) => s | 0x7f80_0000 | (m << 13),
        (e, m) => s | (((e - 15 + 127) as u32) << 23) | (m << 13),
    };
    f32::from_bits(bits)
}

/// Reorders file order (columns fastest) into X fastest.
fn permute(b: Buf, fd: [usize; 3], axis: [usize; 3], dims: [usize; 3], path: &Path) -> Result<Buf> {
    if axis == [0, 1, 2] {
        return Ok(b);
    }
    macro_rules! go {
        ($v:expr, $variant:ident, $sc:ident) => {{
            let mut out = match Buf::zeroed(Scalar::$sc, $v.len(), path)? {
                Buf::$variant(o) => o,
                _ => unreachable!("zeroed returns the variant asked for"),
            };
            let mut idx = [0usize; 3];
            let mut src = 0;
            for s in 0..fd[2] {
                idx[axis[2]] = s;
                for r in 0..fd[1] {
                    idx[axis[1]] = r;
                    for c in 0..fd[0] {
                        idx[axis[0]] = c;
                        out[idx[0] + dims[0] * (idx[1] + dims[1] * idx[2])] = $v[src];
                        src += 1;
                    }
                }
            }
            Buf::$variant(out)
        }};
    }
    Ok(match b {
        Buf::I8(v) => go!(v, I8, I8),
        Buf::I16(v) => go!(v, I16, I16),
        Buf::U16(v) => go!(v, U16, U16),
        Buf::F32(v) => go!(v, F32, F32),
        other => other,
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn half_floats_convert_exactly() {
        assert_eq!(super::f16_to_f32(0x3c00), 1.0);
        assert_eq!(super::f16_to_f32(0xc000), -2.0);
        assert_eq!(super::f16_to_f32(0x0001), 2f32.powi(-24));
        assert!(super::f16_to_f32(0x7e00).is_nan());
    }
}
