//! Shared machinery of the readers: scalar types as files store them, typed buffers, and
//! loading a voxel payload (raw, gzip, zlib, bzip2, ascii) with every claimed size checked
//! against what the file really holds before anything large is allocated.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::marker::PhantomData;
use std::path::Path;
use std::sync::Arc;

use voxcast::volume::IntoVoxelData;
use voxcast::{Error, Result, VoxelData, VoxelType, Voxels};

pub use crate::buffer::Endian;
pub(crate) use crate::buffer::{each_buf, Buf, Scalar};

/// How a payload is encoded in its file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Codec {
    Raw,
    Gzip,
    Zlib,
    Bzip2,
    Ascii,
}

impl Codec {
    fn name(self) -> &'static str {
        match self {
            Codec::Raw => "raw",
            Codec::Gzip => "gzip",
            Codec::Zlib => "zlib",
            Codec::Bzip2 => "bzip2",
            Codec::Ascii => "ascii",
        }
    }
}

/// Where a reader's voxels are and how they are stored.
pub(crate) struct Payload<'a> {
    /// The file holding the voxels.
    pub path: &'a Path,
    /// Byte offset of the payload in the file (of the compressed stream when compressed).
    pub offset: u64,
    pub codec: Codec,
    pub scalar: Scalar,
    pub endian: Endian,
    /// Number of voxels expected.
    pub count: usize,
    /// The header field that claims the size, named in errors (e.g. "sizes", "dim").
    pub field: &'a str,
    /// Whether uncompressed native-order data may be memory-mapped.
    pub mmap: bool,
}

/// Deflate cannot expand by more than about 1032:1, so a gzip/zlib stream that claims more is
/// lying or truncated: then memory grows only as data really arrive.
const DEFLATE_MAX_RATIO: u64 = 1100;
/// Below this, reading is cheaper than setting up a map.
const MMAP_MIN_BYTES: usize = 1 << 20;

/// Bytes the payload must hold, or an error naming the field when that overflows.
pub(crate) fn payload_bytes(p: &Payload) -> Result<usize> {
    p.count
        .checked_mul(p.scalar.size())
        .filter(|&n| n as u64 <= voxcast::volume::MAX_VOXELS * 8)
        .ok_or_else(|| {
            Error::file(
                p.path,
                format!(
                    "{}: {} voxels of {} is too large",
                    p.field,
                    p.count,
                    p.scalar.name()
                ),
            )
        })
}

/// Loads a payload into voxel storage.
pub(crate) fn load(p: &Payload, warnings: &mut Vec<String>) -> Result<VoxelData> {
    Ok(load_buf(p)?.finish(warnings))
}

/// Loads a payload, memory-mapping it where the bytes can be used as they are.
pub(crate) fn load_data(p: &Payload, warnings: &mut Vec<String>) -> Result<VoxelData> {
    if let Some(d) = try_map(p)? {
        return Ok(d);
    }
    load(p, warnings)
}

fn file_len(path: &Path) -> Result<u64> {
    Ok(std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len())
}

fn open_at(path: &Path, offset: u64) -> Result<File> {
    let mut f = File::open(path).map_err(|e| Error::io(path, e))?;
    f.seek(SeekFrom::Start(offset))
        .map_err(|e| Error::io(path, e))?;
    Ok(f)
}

/// Checks that `offset + need` lies within the file, naming the field that claims the size.
pub(crate) fn check_fits(p: &Payload, need: usize) -> Result<u64> {
    let len = file_len(p.path)?;
    let have = len.saturating_sub(p.offset);
    if p.offset > len || (need as u64) > have {
        return Err(Error::file(
            p.path,
            format!(
                "{}: {} voxels of {} need {} bytes at offset {}, but the file holds only {} bytes there (truncated or wrong header)",
                p.field,
                p.count,
                p.scalar.name(),
                need,
                p.offset,
                have
            ),
        ));
    }
    Ok(have)
}

/// A memory map viewed as typed voxels.
struct Mapped<T> {
    map: memmap2::Mmap,
    start: usize,
    len: usize,
    _t: PhantomData<T>,
}

impl<T: bytemuck::Pod> AsRef<[T]> for Mapped<T> {
    fn as_ref(&self) -> &[T] {
        // alignment and length were checked when the map was made
        bytemuck::cast_slice(
            &self.map[self.start..self.start + self.len * std::mem::size_of::<T>()],
        )
    }
}

fn mapped<T: bytemuck::Pod + voxcast::volume::Voxel>(
    map: memmap2::Mmap,
    start: usize,
    len: usize,
) -> Option<VoxelData>
where
    Voxels<T>: IntoVoxelData,
{
    let bytes = map.get(start..start + len * std::mem::size_of::<T>())?;
    bytemuck::try_cast_slice::<u8, T>(bytes).ok()?;
    let m: Mapped<T> = Mapped {
        map,
        start,
        len,
        _t: PhantomData,
    };
    Some(Voxels::<T>::from_shared(Arc::new(m)).into_voxel_data())
}

/// Memory-maps raw native-order data of a voxel type when it is large and aligned; `None`
/// when it must be read instead. (A file truncated by another process while mapped would
/// fault: voxcast never writes to its inputs, and documents this.)
fn try_map(p: &Payload) -> Result<Option<VoxelData>> {
    let need = payload_bytes(p)?;
    let Some(vt) = p.scalar.voxel() else {
        return Ok(None);
    };
    if !p.mmap || p.codec != Codec::Raw || p.endian != Endian::native() || need < MMAP_MIN_BYTES {
        return Ok(None);
    }
    check_fits(p, need)?;
    if p.offset % vt.size() as u64 != 0 {
        return Ok(None);
    }
    let f = File::open(p.path).map_err(|e| Error::io(p.path, e))?;
    // SAFETY: the map is read-only; voxcast never modifies its inputs (see the docs on
    // concurrent truncation by other programs).
    let Ok(map) = (unsafe { memmap2::MmapOptions::new().map(&f) }) else {
        return Ok(None);
    };
    let start = p.offset as usize;
    let n = p.count;
    Ok(match vt {
        VoxelType::U8 => mapped::<u8>(map, start, n),
        VoxelType::I8 => mapped::<i8>(map, start, n),
        VoxelType::U16 => mapped::<u16>(map, start, n),
        VoxelType::I16 => mapped::<i16>(map, start, n),
        VoxelType::U32 => mapped::<u32>(map, start, n),
        VoxelType::I32 => mapped::<i32>(map, start, n),
        VoxelType::F32 => mapped::<f32>(map, start, n),
        VoxelType::F64 => mapped::<f64>(map, start, n),
    })
}

/// Loads a payload into an owned buffer in native byte order.
pub(crate) fn load_buf(p: &Payload) -> Result<Buf> {
    let need = payload_bytes(p)?;
    match p.codec {
        Codec::Raw => {
            check_fits(p, need)?;
            let mut f = open_at(p.path, p.offset)?;
            let mut b = Buf::zeroed(p.scalar, p.count, p.path)?;
            f.read_exact(b.bytes_mut()).map_err(|e| {
                Error::file(
                    p.path,
                    format!("{}: reading {} bytes: {}", p.field, need, e),
                )
            })?;
            b.to_native(p.endian);
            Ok(b)
        }
        Codec::Gzip | Codec::Zlib | Codec::Bzip2 => {
            let have = file_len(p.path)?.saturating_sub(p.offset);
            let f = std::io::BufReader::with_capacity(1 << 16, open_at(p.path, p.offset)?);
            match p.codec {
                Codec::Gzip => {
                    read_stream(flate2::read::MultiGzDecoder::new(f), p, need, Some(have))
                }
                Codec::Zlib => read_stream(flate2::read::ZlibDecoder::new(f), p, need, Some(have)),
                _ => read_stream(bzip2::read::MultiBzDecoder::new(f), p, need, None),
            }
        }
        Codec::Ascii => {
            let have = file_len(p.path)?.saturating_sub(p.offset);
            // each number takes at least one character and one separator
            if p.count as u64 > have / 2 + 1 {
                return Err(Error::file(
                    p.path,
                    format!(
                        "{}: {} ascii values cannot fit in {} bytes",
                        p.field, p.count, have
                    ),
                ));
            }
            let mut text = Vec::new();
            open_at(p.path, p.offset)?
                .read_to_end(&mut text)
                .map_err(|e| Error::io(p.path, e))?;
            parse_ascii(&text, p.scalar, p.count, p.path, p.field)
        }
    }
}

/// Decompresses exactly `need` bytes. With a bound on the stream's expansion the buffer is
/// allocated at once; otherwise (or when the claim exceeds the bound) it grows with the data.
pub(crate) fn read_stream<R: Read>(
    mut r: R,
    p: &Payload,
    need: usize,
    compressed: Option<u64>,
) -> Result<Buf> {
    let plausible = compressed.is_some_and(|c| {
        need as u64 <= c.saturating_mul(DEFLATE_MAX_RATIO).saturating_add(1 << 16)
    });
    let corrupt = |got: usize, e: std::io::Error| {
        Error::file(
            p.path,
            format!(
                "{}: corrupt {} data after {} of {} bytes: {}",
                p.field,
                p.codec.name(),
                got,
                need,
                e
            ),
        )
    };
    let short = |got: usize| {
        Error::file(
            p.path,
            format!(
                "{}: {} data end after {} bytes, but the header claims {} voxels of {} ({} bytes)",
                p.field,
                p.codec.name(),
                got,
                p.count,
                p.scalar.name(),
                need
            ),
        )
    };
    if plausible {
        let mut b = Buf::zeroed(p.scalar, p.count, p.path)?;
        let dst = b.bytes_mut();
        let mut got = 0;
        while got < need {
            match r.read(&mut dst[got..]) {
                Ok(0) => return Err(short(got)),
                Ok(k) => got += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(corrupt(got, e)),
            }
        }
        b.to_native(p.endian);
        Ok(b)
    } else {
        let mut bytes: Vec<u8> = Vec::new();
        let mut chunk = vec![0u8; 1 << 16];
        while bytes.len() < need {
            let want = chunk.len().min(need - bytes.len());
            match r.read(&mut chunk[..want]) {
                Ok(0) => return Err(short(bytes.len())),
                Ok(k) => bytes.extend_from_slice(&chunk[..k]),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(corrupt(bytes.len(), e)),
            }
        }
        Buf::from_bytes(p.scalar, &bytes, p.endian, p.path)
    }
}

/// Parses whitespace-separated numbers into a buffer of `count` voxels.
pub(crate) fn parse_ascii(
    text: &[u8],
    s: Scalar,
    count: usize,
    path: &Path,
    field: &str,
) -> Result<Buf> {
    let text = std::str::from_utf8(text)
        .map_err(|_| Error::file(path, format!("{field}: ascii data are not text")))?;
    if count > text.len() / 2 + 1 {
        return Err(Error::file(
            path,
            format!(
                "{field}: {count} ascii values cannot fit in {} bytes",
                text.len()
            ),
        ));
    }
    let mut b = Buf::zeroed(s, count, path)?;
    let mut it = text.split_ascii_whitespace();
    let bad = |i: usize, t: &str| {
        Error::file(
            path,
            format!(
                "{field}: ascii value #{i} '{}' is not a {}",
                t.chars().take(20).collect::<String>(),
                s.name()
            ),
        )
    };
    let short = |i: usize| {
        Error::file(
            path,
            format!("{field}: only {i} ascii values, {count} expected"),
        )
    };
    macro_rules! fill {
        ($v:expr) => {
            for (i, x) in $v.iter_mut().enumerate() {
                let t = it.next().ok_or_else(|| short(i))?;
                *x = t
                    .parse()
                    .or_else(|_| t.parse::<f64>().map(|f| f as _))
                    .map_err(|_| bad(i, t))?;
            }
        };
    }
    each_buf!(&mut b, |v| fill!(v));
    Ok(b)
}

/// Reads a whole small file (a header), refusing files beyond `max` bytes.
pub(crate) fn read_head(path: &Path, max: usize) -> Result<Vec<u8>> {
    let f = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut v = Vec::new();
    f.take(max as u64)
        .read_to_end(&mut v)
        .map_err(|e| Error::io(path, e))?;
    Ok(v)
}

/// The product of dims, refused when zero, overflowing or beyond [`voxcast::volume::MAX_VOXELS`].
pub(crate) fn voxel_count(dims: &[usize], path: &Path, field: &str) -> Result<usize> {
    let mut n: u64 = 1;
    for &d in dims {
        if d == 0 {
            return Err(Error::file(
                path,
                format!("{field}: every size must be at least 1, got {dims:?}"),
            ));
        }
        n = n
            .checked_mul(d as u64)
            .filter(|&n| n <= voxcast::volume::MAX_VOXELS)
            .ok_or_else(|| {
                Error::file(
                    path,
                    format!(
                        "{field}: {dims:?} is more than the {} voxels voxcast accepts",
                        voxcast::volume::MAX_VOXELS
                    ),
                )
            })?;
    }
    Ok(n as usize)
}
