//! NIfTI-1 and NIfTI-2 (`.nii`, `.nii.gz`, `.hdr`/`.img` pairs, either endian).
//!
//! The index → world affine is the sform when `sform_code > 0`, else the qform when
//! `qform_code > 0` (quaternion, `pixdim[0]` = qfac), else `diag(pixdim)` without orientation
//! (NIfTI's "method 1"). NIfTI's world is RAS: x and y are negated into LPS. Voxels stay in
//! file order (a qfac = −1 file is not flipped). `scl_slope`/`scl_inter` are applied by
//! [`crate::rescale::apply`]. Of a 4-D file the first volume is read, with a warning.

use std::io::Read;
use std::path::{Path, PathBuf};

use voxcast::{Error, Result};

use crate::decode::{self, Buf, Codec, Endian, Payload, Scalar};
use crate::geom::{self, flip_xy};
use crate::{Format, Loaded, ReadOptions};

mod write;
pub(crate) use write::write;

/// The header fields voxcast uses, from either version.
struct Header {
    version: u8,
    endian: Endian,
    dims: Vec<i64>,
    datatype: i16,
    pixdim: [f64; 8],
    vox_offset: f64,
    slope: f64,
    inter: f64,
    qform_code: i32,
    sform_code: i32,
    quatern: [f64; 6],
    srow: [[f64; 4]; 3],
    single_file: bool,
}

fn gz(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gz"))
}

/// The first `n` bytes of the (possibly gzip-compressed) file.
fn head_bytes(path: &Path, n: usize) -> Result<Vec<u8>> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut v = Vec::with_capacity(n);
    let r: Box<dyn Read> = if gz(path) {
        Box::new(flate2::read::MultiGzDecoder::new(f))
    } else {
        Box::new(f)
    };
    r.take(n as u64)
        .read_to_end(&mut v)
        .map_err(|e| Error::file(path, format!("reading the header: {e}")))?;
    Ok(v)
}

/// Tells NIfTI-1 from NIfTI-2 by `sizeof_hdr` (348 or 540, in either byte order).
pub(crate) fn version(path: &Path) -> Result<Format> {
    let hpath = header_path(path);
    let h = head_bytes(&hpath, 64)?;
    if h.len() < 4 {
        return Err(not_nifti(&hpath, &h));
    }
    let b = [h[0], h[1], h[2], h[3]];
    match (i32::from_le_bytes(b), i32::from_be_bytes(b)) {
        (348, _) | (_, 348) => Ok(Format::Nifti1),
        (540, _) | (_, 540) => Ok(Format::Nifti2),
        _ => Err(not_nifti(&hpath, &h)),
    }
}

/// The error for a file whose first bytes (`head`, decompressed for `.gz`) are no NIfTI
/// `sizeof_hdr`: it says first that the file is not NIfTI, then what it seems to be (text,
/// gzip data, another format's magic).
fn not_nifti(path: &Path, head: &[u8]) -> Error {
    let size = match head.get(..4) {
        Some(b) => format!(
            "sizeof_hdr (its first 4 bytes) is {}, not 348 (NIfTI-1) or 540 (NIfTI-2)",
            i32::from_le_bytes([b[0], b[1], b[2], b[3]])
        ),
        None => format!("{} bytes, too short for a NIfTI header", head.len()),
    };
    let seems = crate::sniff::describe(head)
        .map(|w| format!("; it looks like {w}"))
        .unwrap_or_default();
    Error::file(path, format!("not a NIfTI file: {size}{seems}"))
}

/// For a `.img` given, its `.hdr` partner; otherwise the path itself.
fn header_path(path: &Path) -> PathBuf {
    let s = path.to_string_lossy();
    for (img, hdr) in [(".img", ".hdr"), (".img.gz", ".hdr.gz"), (".IMG", ".HDR")] {
        if let Some(stem) = s.strip_suffix(img) {
            return PathBuf::from(format!("{stem}{hdr}"));
        }
    }
    path.to_path_buf()
}

/// For a header of a pair, the image file next to it; `magic` names the header's kind.
fn image_path(hdr: &Path, magic: &str) -> Result<PathBuf> {
    let s = hdr.to_string_lossy();
    for (h, i) in [
        (".hdr.gz", ".img.gz"),
        (".hdr", ".img"),
        (".HDR", ".IMG"),
        (".hdr", ".img.gz"),
    ] {
        if let Some(stem) = s.strip_suffix(h) {
            let p = PathBuf::from(format!("{stem}{i}"));
            if p.exists() {
                return Ok(p);
            }
        }
    }
    let file = hdr
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    let name = [(".hdr.gz", ".img.gz"), (".HDR", ".IMG"), (".hdr", ".img")]
        .iter()
        .find_map(|(h, i)| file.strip_suffix(h).map(|stem| format!("{stem}{i}")))
        .unwrap_or_else(|| format!("{file}.img"));
    Err(Error::file(
        hdr,
        format!(
            "the image file {name} is missing: this is the header of a NIfTI header/image \
             pair (magic '{magic}'), whose voxels are in a .img file beside it"
        ),
    ))
}

struct Rd<'a> {
    b: &'a [u8],
    e: Endian,
}

impl Rd<'_> {
    fn arr<const N: usize>(&self, o: usize) -> [u8; N] {
        let mut a = [0u8; N];
        a.copy_from_slice(&self.b[o..o + N]);
        if self.e == Endian::Big {
            a.reverse();
        }
        a
    }
    fn i16(&self, o: usize) -> i16 {
        i16::from_le_bytes(self.arr(o))
    }
    fn i32(&self, o: usize) -> i32 {
        i32::from_le_bytes(self.arr(o))
    }
    fn i64(&self, o: usize) -> i64 {
        i64::from_le_bytes(self.arr(o))
    }
    fn f32(&self, o: usize) -> f64 {
        f32::from_le_bytes(self.arr(o)) as f64
    }
    fn f64(&self, o: usize) -> f64 {
        f64::from_le_bytes(self.arr(o))
    }
}

fn parse_header(b: &[u8], path: &Path) -> Result<Header> {
    if b.len() < 4 {
        return Err(not_nifti(path, b));
    }
    let first = [b[0], b[1], b[2], b[3]];
    let (size, endian) = match (i32::from_le_bytes(first), i32::from_be_bytes(first)) {
        (s @ (348 | 540), _) => (s, Endian::Little),
        (_, s @ (348 | 540)) => (s, Endian::Big),
        _ => return Err(not_nifti(path, b)),
    };
    if b.len() < size as usize {
        return Err(Error::file(
            path,
            format!("header: {} bytes, sizeof_hdr says {size}", b.len()),
        ));
    }
    let r = Rd { b, e: endian };
    let mut pixdim = [0.0; 8];
    let mut srow = [[0.0; 4]; 3];
    let mut quatern = [0.0; 6];
    let h = if size == 348 {
        let magic = &b[344..348];
        let single_file = match magic {
            b"n+1\0" => true,
            b"ni1\0" => false,
            _ => {
                return Err(Error::file(
                    path,
                    format!(
                        "magic: {magic:?} is not NIfTI-1 ('n+1' or 'ni1'; ANALYZE 7.5 is not read)"
                    ),
                ))
            }
        };
        let dims = (0..8).map(|i| r.i16(40 + 2 * i) as i64).collect();
        for (i, p) in pixdim.iter_mut().enumerate() {
            *p = r.f32(76 + 4 * i);
        }
        for (i, q) in quatern.iter_mut().enumerate() {
            *q = r.f32(256 + 4 * i);
        }
        for (row, s) in srow.iter_mut().enumerate() {
            for (c, x) in s.iter_mut().enumerate() {
                *x = r.f32(280 + 16 * row + 4 * c);
            }
        }
        Header {
            version: 1,
            endian,
            dims,
            datatype: r.i16(70),
            pixdim,
            vox_offset: r.f32(108),
            slope: r.f32(112),
            inter: r.f32(116),
            qform_code: r.i16(252) as i32,
            sform_code: r.i16(254) as i32,
            quatern,
            srow,
            single_file,
        }
    } else {
        let magic = &b[4..12];
        let single_file = match &magic[..4] {
            b"n+2\0" => true,
            b"ni2\0" => false,
            _ => {
                return Err(Error::file(
                    path,
                    format!("magic: {magic:?} is not NIfTI-2"),
                ))
            }
        };
        let dims = (0..8).map(|i| r.i64(16 + 8 * i)).collect();
        for (i, p) in pixdim.iter_mut().enumerate() {
            *p = r.f64(104 + 8 * i);
        }
        for (i, q) in quatern.iter_mut().enumerate() {
            *q = r.f64(352 + 8 * i);
        }
        for (row, s) in srow.iter_mut().enumerate() {
            for (c, x) in s.iter_mut().enumerate() {
                *x = r.f64(400 + 32 * row + 8 * c);
            }
        }
        Header {
            version: 2,
            endian,
            dims,
            datatype: r.i16(12),
            pixdim,
            vox_offset: r.i64(168) as f64,
            slope: r.f64(176),
            inter: r.f64(184),
            qform_code: r.i32(344),
            sform_code: r.i32(348),
            quatern,
            srow,
            single_file,
        }
    };
    Ok(h)
}

fn scalar(dt: i16, path: &Path) -> Result<Scalar> {
    Ok(match dt {
        2 => Scalar::U8,
        4 => Scalar::I16,
        8 => Scalar::I32,
        16 => Scalar::F32,
        64 => Scalar::F64,
        256 => Scalar::I8,
        512 => Scalar::U16,
        768 => Scalar::U32,
        1024 => Scalar::I64,
        1280 => Scalar::U64,
        32 | 1792 | 2048 => {
            return Err(Error::file(
                path,
                format!("datatype: {dt} is complex; voxcast renders real scalars"),
            ))
        }
        128 | 2304 => {
            return Err(Error::file(
                path,
                format!("datatype: {dt} is RGB colour; voxcast renders scalar volumes"),
            ))
        }
        _ => {
            return Err(Error::file(
                path,
                format!("datatype: {dt} is not a NIfTI scalar type voxcast reads"),
            ))
        }
    })
}

/// The affine rows (RAS) the header defines, and whether it carries orientation.
fn ras_affine(h: &Header, path: &Path) -> Result<([[f64; 4]; 3], bool)> {
    let pd = |i: usize| {
        if h.pixdim[i].is_finite() && h.pixdim[i] != 0.0 {
            h.pixdim[i].abs()
        } else {
            1.0
        }
    };
    if h.sform_code > 0 {
        if h.srow.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Error::file(
                path,
                "srow_x/y/z: sform has a non-finite entry",
            ));
        }
        return Ok((h.srow, true));
    }
    if h.qform_code > 0 {
        let [b, c, d, qx, qy, qz] = h.quatern;
        if [b, c, d, qx, qy, qz].iter().any(|x| !x.is_finite()) {
            return Err(Error::file(
                path,
                "quatern_b/c/d, qoffset: qform has a non-finite entry",
            ));
        }
        let a2 = 1.0 - (b * b + c * c + d * d);
        // rounding makes a slightly negative a²: a = 0 then, as the NIfTI reference code does
        let (a, b, c, d) = if a2 < 1e-7 {
            let n = (b * b + c * c + d * d).sqrt();
            (0.0, b / n, c / n, d / n)
        } else {
            (a2.sqrt(), b, c, d)
        };
        let r = [
            [
                a * a + b * b - c * c - d * d,
                2.0 * (b * c - a * d),
                2.0 * (b * d + a * c),
            ],
            [
                2.0 * (b * c + a * d),
                a * a + c * c - b * b - d * d,
                2.0 * (c * d - a * b),
            ],
            [
                2.0 * (b * d - a * c),
                2.0 * (c * d + a * b),
                a * a + d * d - c * c - b * b,
            ],
        ];
        let qfac = if h.pixdim[0] < 0.0 { -1.0 } else { 1.0 };
        let s = [pd(1), pd(2), pd(3) * qfac];
        let mut m = [[0.0; 4]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = r[i][j] * s[j];
            }
        }
        m[0][3] = qx;
        m[1][3] = qy;
        m[2][3] = qz;
        return Ok((m, true));
    }
    Ok((
        [
            [pd(1), 0.0, 0.0, 0.0],
            [0.0, pd(2), 0.0, 0.0],
            [0.0, 0.0, pd(3), 0.0],
        ],
        false,
    ))
}

/// Reads a NIfTI-1/2 file or header/image pair.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Loaded> {
    let hpath = header_path(path);
    let hb = head_bytes(&hpath, 540)?;
    let h = parse_header(&hb, &hpath)?;
    let sc = scalar(h.datatype, &hpath)?;
    let nd = h.dims[0];
    if !(1..=7).contains(&nd) {
        return Err(Error::file(
            &hpath,
            format!("dim[0]: {nd} dimensions, 1 to 7 allowed"),
        ));
    }
    let mut dims = [1usize; 3];
    let mut extra: u64 = 1;
    for i in 1..=nd as usize {
        let d = h.dims[i];
        if d < 1 {
            return Err(Error::file(
                &hpath,
                format!("dim[{i}]: {d}, every used dimension must be at least 1"),
            ));
        }
        if i <= 3 {
            dims[i - 1] = d as usize;
        } else {
            extra = extra.saturating_mul(d as u64);
        }
    }
    let mut warnings = Vec::new();
    if extra > 1 {
        warnings.push(format!(
            "{nd}-D file with {extra} volumes: the first is read"
        ));
    }
    let count = decode::voxel_count(&dims, &hpath, "dim")?;
    let (m, oriented) = ras_affine(&h, &hpath)?;
    let axes = [0, 1, 2].map(|c| flip_xy([m[0][c], m[1][c], m[2][c]]));
    let origin = flip_xy([m[0][3], m[1][3], m[2][3]]);
    let grid = geom::grid_from_axes(
        dims,
        axes,
        origin,
        &hpath,
        if h.sform_code > 0 {
            "srow_x/y/z"
        } else {
            "pixdim/qform"
        },
    )?;

    let min_off = if h.version == 1 { 352.0 } else { 544.0 };
    let (dpath, offset) = if h.single_file {
        if !(h.vox_offset.is_finite() && h.vox_offset >= min_off - 0.5 && h.vox_offset < 1e15) {
            return Err(Error::file(
                &hpath,
                format!(
                    "vox_offset: {} (must be at least {min_off} in a single-file NIfTI)",
                    h.vox_offset
                ),
            ));
        }
        (hpath.clone(), h.vox_offset as u64)
    } else {
        let off = if h.vox_offset.is_finite() && h.vox_offset >= 0.0 && h.vox_offset < 1e15 {
            h.vox_offset as u64
        } else {
            0
        };
        (
            image_path(&hpath, if h.version == 1 { "ni1" } else { "ni2" })?,
            off,
        )
    };
    let p = Payload {
        path: &dpath,
        offset,
        codec: Codec::Raw,
        scalar: sc,
        endian: h.endian,
        count,
        field: "dim",
        mmap: opts.memory_map,
    };
    let data = if gz(&dpath) {
        read_gz(&p)?.finish(&mut warnings)
    } else {
        decode::load_data(&p, &mut warnings)?
    };
    let (data, rescale) = crate::rescale::apply(data, h.slope, h.inter);
    let volume = crate::make_volume(grid, data, path)?;
    Ok(Loaded {
        volume,
        oriented,
        stored_type: sc.name().to_string(),
        rescale,
        warnings,
        modality: None,
    })
}

/// A gzip-compressed file: the offset is in the decompressed stream, so skip to it there.
fn read_gz(p: &Payload) -> Result<Buf> {
    let f = std::fs::File::open(p.path).map_err(|e| Error::io(p.path, e))?;
    let clen = f.metadata().map_err(|e| Error::io(p.path, e))?.len();
    let mut z = flate2::read::MultiGzDecoder::new(std::io::BufReader::with_capacity(1 << 16, f));
    let skipped =
        std::io::copy(&mut (&mut z).take(p.offset), &mut std::io::sink()).map_err(|e| {
            Error::file(
                p.path,
                format!("vox_offset: corrupt gzip data before the voxels: {e}"),
            )
        })?;
    if skipped < p.offset {
        return Err(Error::file(
            p.path,
            format!(
                "vox_offset: {} but the decompressed file ends at {skipped}",
                p.offset
            ),
        ));
    }
    let need = decode::payload_bytes(p)?;
    decode::read_stream(
        z,
        &Payload {
            codec: Codec::Gzip,
            ..*p
        },
        need,
        Some(clen),
    )
}
