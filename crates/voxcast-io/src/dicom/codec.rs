//! What a compressed frame's own header says about its size, read before its decoder runs.
//!
//! The decoders (OpenJPEG, CharLS, jpeg-decoder) allocate what their stream's header claims:
//! a few hundred bytes of JPEG 2000 whose SIZ marker says 60000 × 60000 (or a million
//! one-pixel tiles) make OpenJPEG allocate gigabytes. Each frame is therefore checked here
//! against the DICOM header (Rows, Columns, SamplesPerPixel, BitsAllocated), whose total the
//! reader has already bounded by the bytes present in the file.

/// Image size and sample layout declared by a codestream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Declared {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Components (samples per pixel).
    pub components: u32,
    /// Bits per sample.
    pub precision: u32,
    /// Tiles (JPEG 2000), 1 otherwise.
    pub tiles: u64,
    /// JPEG: the SOF marker's second byte (C0 baseline, C1 extended, C3 lossless …); 0 for
    /// JPEG 2000.
    pub marker: u8,
}

/// Whether JPEG frame marker `m` is a DCT (lossy) process: SOF0–2 (Huffman; arithmetic
/// coding is refused by the decoders).
pub(crate) fn is_dct(m: u8) -> bool {
    matches!(m, 0xC0..=0xC2)
}

/// The codec family of a transfer syntax whose header can be read here, if any.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Family {
    /// JPEG (baseline, extended, lossless) and JPEG-LS: SOFn marker.
    Jpeg,
    /// JPEG 2000 and High-Throughput JPEG 2000: SIZ marker.
    Jpeg2000,
}

/// The RLE Lossless transfer syntax, whose frames carry the segment table [`rle_header`] checks.
pub(crate) const RLE_LOSSLESS: &str = "1.2.840.10008.1.2.5";

/// Checks an RLE Lossless frame's header (PS3.5 G.5): sixteen little-endian u32, the number
/// of segments (at least `segments`, one per byte of each sample, at most 15), then their
/// offsets, the first just past the header, in order and inside the frame. dicom-rs 0.10
/// allocates as many offsets as the count claims before looking at the frame's length (6 GB
/// from a fuzzed 48 KB file) and indexes past a short frame.
pub(crate) fn rle_header(b: &[u8], segments: u32) -> Result<(), String> {
    if b.len() < 64 {
        return Err(format!(
            "an RLE frame of {} bytes, shorter than its 64-byte header",
            b.len()
        ));
    }
    let le = |p: usize| u32::from_le_bytes([b[p], b[p + 1], b[p + 2], b[p + 3]]);
    let n = le(0);
    if n < segments || n > 15 {
        return Err(format!(
            "the RLE header declares {n} segments; {segments} expected (one per byte of each sample, 15 at most)"
        ));
    }
    let mut previous = 64;
    for i in 0..n as usize {
        let offset = le(4 + 4 * i);
        if (i == 0 && offset != 64) || offset < previous || offset as usize > b.len() {
            return Err(format!(
                "RLE segment {i} starts at byte {offset}: out of order or outside the frame of {} bytes",
                b.len()
            ));
        }
        previous = offset;
    }
    Ok(())
}

/// Decodes an RLE Lossless frame (PS3.5 G.3, PackBits segments) of `pixels` samples of
/// `size` bytes each into `dst` as little-endian samples: segment `s` holds byte `s` of every
/// sample, the most significant first. Any sample size (dicom-rs 0.10 decodes 8 and 16 bits
/// only, and indexes out of bounds on some corrupt frames); output never exceeds `dst`.
pub(crate) fn rle_decode(
    b: &[u8],
    size: usize,
    pixels: usize,
    dst: &mut [u8],
) -> Result<(), String> {
    rle_header(b, size as u32)?;
    let n = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
    if n != size {
        return Err(format!(
            "the RLE header declares {n} segments; one sample of {size} bytes needs {size} (SamplesPerPixel 1)"
        ));
    }
    if dst.len() < pixels * size {
        return Err(format!(
            "{} bytes for {pixels} samples of {size}",
            dst.len()
        ));
    }
    let offset = |i: usize| {
        u32::from_le_bytes([b[4 + 4 * i], b[5 + 4 * i], b[6 + 4 * i], b[7 + 4 * i]]) as usize
    };
    for s in 0..n {
        let seg = &b[offset(s)..if s + 1 < n { offset(s + 1) } else { b.len() }];
        let byte = size - 1 - s; // little endian: the first segment is the last byte
        let (mut i, mut j) = (0usize, 0usize); // in the segment, in the samples
        while j < pixels && i < seg.len() {
            let c = seg[i] as i8;
            i += 1;
            if c >= 0 {
                let run = c as usize + 1;
                let lit = seg.get(i..i + run).ok_or_else(|| {
                    format!("RLE segment {s}: a literal run of {run} bytes past its end")
                })?;
                for &v in lit.iter().take(pixels - j) {
                    dst[j * size + byte] = v;
                    j += 1;
                }
                i += run;
            } else if c != -128 {
                let run = 1 - c as isize;
                let v = *seg
                    .get(i)
                    .ok_or_else(|| format!("RLE segment {s}: a replicate run past its end"))?;
                i += 1;
                for _ in 0..(run as usize).min(pixels - j) {
                    dst[j * size + byte] = v;
                    j += 1;
                }
            }
        }
        if j < pixels {
            return Err(format!(
                "RLE segment {s} decodes to {j} bytes; {pixels} samples need {pixels}"
            ));
        }
    }
    Ok(())
}

/// The family of transfer syntax `ts` (a UID), or `None` for the others (RLE, deflate, …).
pub(crate) fn family(ts: &str) -> Option<Family> {
    match ts {
        "1.2.840.10008.1.2.4.50"
        | "1.2.840.10008.1.2.4.51"
        | "1.2.840.10008.1.2.4.57"
        | "1.2.840.10008.1.2.4.70"
        | "1.2.840.10008.1.2.4.80"
        | "1.2.840.10008.1.2.4.81" => Some(Family::Jpeg),
        "1.2.840.10008.1.2.4.90"
        | "1.2.840.10008.1.2.4.91"
        | "1.2.840.10008.1.2.4.92"
        | "1.2.840.10008.1.2.4.93"
        | "1.2.840.10008.1.2.4.201"
        | "1.2.840.10008.1.2.4.202"
        | "1.2.840.10008.1.2.4.203" => Some(Family::Jpeg2000),
        _ => None,
    }
}

/// Reads the frame header of `b` (one frame's bytes) for `family`; `Err` says what is wrong.
pub(crate) fn declared(family: Family, b: &[u8]) -> Result<Declared, String> {
    match family {
        Family::Jpeg => jpeg(b),
        Family::Jpeg2000 => j2k(b),
    }
}

fn be16(b: &[u8], p: usize) -> Option<u32> {
    Some(u16::from_be_bytes([*b.get(p)?, *b.get(p + 1)?]) as u32)
}
fn be32(b: &[u8], p: usize) -> Option<u32> {
    Some(u32::from_be_bytes([
        *b.get(p)?,
        *b.get(p + 1)?,
        *b.get(p + 2)?,
        *b.get(p + 3)?,
    ]))
}

/// JPEG and JPEG-LS: the first SOFn (C0–C3, C5–C7, C9–CB, CD–CF) or SOF55 (F7) segment.
fn jpeg(b: &[u8]) -> Result<Declared, String> {
    if !b.starts_with(&[0xFF, 0xD8]) {
        return Err("no JPEG start-of-image marker (FFD8)".into());
    }
    let mut p = 2;
    loop {
        // markers may be preceded by fill bytes (FF)
        while b.get(p) == Some(&0xFF) && b.get(p + 1) == Some(&0xFF) {
            p += 1;
        }
        let (Some(&0xFF), Some(&m)) = (b.get(p), b.get(p + 1)) else {
            return Err(format!("no JPEG frame header (SOF) before byte {p}"));
        };
        p += 2;
        if m == 0x01 || (0xD0..=0xD8).contains(&m) {
            continue; // markers without a length
        }
        let len = be16(b, p).ok_or("JPEG segment cut short")? as usize;
        if len < 2 || p + len > b.len() {
            return Err(format!(
                "JPEG segment FF{m:02X} claims {len} bytes, {} follow",
                b.len().saturating_sub(p)
            ));
        }
        let sof = matches!(m, 0xC0..=0xC3 | 0xC5..=0xC7 | 0xC9..=0xCB | 0xCD..=0xCF | 0xF7);
        if sof {
            if len < 8 {
                return Err("JPEG frame header (SOF) cut short".into());
            }
            return Ok(Declared {
                precision: b[p + 2] as u32,
                height: be16(b, p + 3).unwrap_or(0),
                width: be16(b, p + 5).unwrap_or(0),
                components: b[p + 7] as u32,
                tiles: 1,
                marker: m,
            });
        }
        if m == 0xDA || m == 0xD9 {
            return Err("JPEG scan before any frame header (SOF)".into());
        }
        p += len;
    }
}

/// JPEG 2000: the SIZ segment of the codestream (inside the `jp2c` box of a JP2 file).
fn j2k(b: &[u8]) -> Result<Declared, String> {
    let cs = if b.starts_with(&[0xFF, 0x4F]) {
        b
    } else if b.get(4..8) == Some(b"jP  ") {
        jp2_codestream(b)?
    } else {
        return Err("no JPEG 2000 codestream (SOC marker FF4F) or JP2 signature".into());
    };
    if cs.get(2..4) != Some(&[0xFF, 0x51]) {
        return Err("JPEG 2000: the SIZ marker (FF51) does not follow SOC".into());
    }
    let short = || "JPEG 2000 SIZ segment cut short".to_string();
    let r = |o: usize| be32(cs, 4 + o).ok_or_else(short);
    // Lsiz(2) Rsiz(2) Xsiz Ysiz XOsiz YOsiz XTsiz YTsiz XTOsiz YTOsiz (4 each) Csiz(2) Ssiz…
    let (x, y, xo, yo) = (r(4)?, r(8)?, r(12)?, r(16)?);
    let (xt, yt, xto, yto) = (r(20)?, r(24)?, r(28)?, r(32)?);
    let c = be16(cs, 4 + 36).ok_or_else(short)?;
    if x <= xo || y <= yo || xt == 0 || yt == 0 || xto > xo || yto > yo {
        return Err(format!(
            "JPEG 2000 SIZ: image {x}×{y} at offset {xo},{yo}, tiles {xt}×{yt} at {xto},{yto} is no valid grid"
        ));
    }
    let tiles = ((x - xto).div_ceil(xt) as u64) * ((y - yto).div_ceil(yt) as u64);
    let ssiz = *cs.get(4 + 38).ok_or_else(short)?;
    Ok(Declared {
        width: x - xo,
        height: y - yo,
        components: c,
        precision: (ssiz & 0x7F) as u32 + 1,
        tiles,
        marker: 0,
    })
}

/// The contents of the first `jp2c` box of a JP2 file.
fn jp2_codestream(b: &[u8]) -> Result<&[u8], String> {
    let mut p = 0usize;
    while p + 8 <= b.len() {
        let len = be32(b, p).unwrap_or(0) as u64;
        let kind = &b[p + 4..p + 8];
        let (head, len) = match len {
            0 => (8, (b.len() - p) as u64),
            1 => {
                let hi = be32(b, p + 8).ok_or("JP2 box cut short")? as u64;
                let lo = be32(b, p + 12).ok_or("JP2 box cut short")? as u64;
                (16, (hi << 32) | lo)
            }
            n => (8, n),
        };
        if len < head as u64 || len > (b.len() - p) as u64 {
            return Err(format!(
                "JP2 box {:?} claims {len} bytes, {} follow",
                String::from_utf8_lossy(kind),
                b.len() - p
            ));
        }
        if kind == b"jp2c" {
            return Ok(&b[p + head..p + len as usize]);
        }
        p += len as usize;
    }
    Err("JP2 file without a codestream box (jp2c)".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn siz(x: u32, y: u32, xt: u32, yt: u32, prec: u8) -> Vec<u8> {
        let mut v = vec![0xFF, 0x4F, 0xFF, 0x51, 0, 41, 0, 0];
        for w in [x, y, 0, 0, xt, yt, 0, 0] {
            v.extend_from_slice(&w.to_be_bytes());
        }
        v.extend_from_slice(&1u16.to_be_bytes());
        v.extend_from_slice(&[prec - 1, 1, 1]);
        v
    }

    #[test]
    fn j2k_siz_is_read() {
        let d = declared(Family::Jpeg2000, &siz(512, 256, 512, 256, 16)).unwrap();
        assert_eq!(
            (d.width, d.height, d.components, d.precision, d.tiles),
            (512, 256, 1, 16, 1)
        );
        let d = declared(Family::Jpeg2000, &siz(512, 512, 1, 1, 12)).unwrap();
        assert_eq!(d.tiles, 512 * 512);
        assert!(declared(Family::Jpeg2000, &siz(512, 512, 0, 1, 12)).is_err());
        assert!(declared(Family::Jpeg2000, &siz(512, 512, 64, 64, 12)[..30]).is_err());
        assert!(declared(Family::Jpeg2000, b"not j2k at all").is_err());
        // inside a JP2 box
        let cs = siz(64, 32, 64, 32, 8);
        let mut jp2 = vec![0, 0, 0, 12, b'j', b'P', b' ', b' ', 13, 10, 0x87, 10];
        jp2.extend_from_slice(&((cs.len() + 8) as u32).to_be_bytes());
        jp2.extend_from_slice(b"jp2c");
        jp2.extend_from_slice(&cs);
        assert_eq!(declared(Family::Jpeg2000, &jp2).unwrap().width, 64);
    }

    #[test]
    fn rle_headers_are_checked_before_the_decoder() {
        let header = |n: u32, offsets: &[u32], len: usize| {
            let mut b = vec![0u8; len.max(64)];
            b[..4].copy_from_slice(&n.to_le_bytes());
            for (i, o) in offsets.iter().enumerate() {
                b[4 + 4 * i..8 + 4 * i].copy_from_slice(&o.to_le_bytes());
            }
            b.truncate(len);
            b
        };
        assert_eq!(rle_header(&header(2, &[64, 100], 200), 2), Ok(()));
        assert_eq!(rle_header(&header(1, &[64], 64), 1), Ok(()));
        // the fuzzed count (≈ 1.5 billion segments)
        let e = rle_header(&header(1_549_074_434, &[64], 200), 2).unwrap_err();
        assert!(e.contains("1549074434 segments"), "{e}");
        assert!(
            rle_header(&header(1, &[64], 200), 2).is_err(),
            "too few for 16 bits"
        );
        assert!(
            rle_header(&header(2, &[64, 300], 200), 2).is_err(),
            "past the frame"
        );
        assert!(
            rle_header(&header(2, &[64, 63], 200), 2).is_err(),
            "out of order"
        );
        assert!(
            rle_header(&header(1, &[0], 200), 1).is_err(),
            "inside the header"
        );
        assert!(
            rle_header(&header(1, &[64], 40), 1).is_err(),
            "shorter than the header"
        );
    }

    #[test]
    fn jpeg_sof_is_read() {
        // SOI, APP0 (4 bytes), SOF3 lossless 16-bit 300×200, 1 component
        let b = [
            0xFF, 0xD8, 0xFF, 0xE0, 0, 4, 1, 2, 0xFF, 0xC3, 0, 11, 16, 0, 200, 1, 44, 1, 1, 0x11, 0,
        ];
        let d = declared(Family::Jpeg, &b).unwrap();
        assert_eq!(
            (d.width, d.height, d.components, d.precision),
            (300, 200, 1, 16)
        );
        assert!(declared(Family::Jpeg, &b[..10]).is_err());
        assert!(declared(Family::Jpeg, &[0xFF, 0xD8, 0xFF, 0xDA, 0, 2]).is_err());
        assert!(declared(Family::Jpeg, &[1, 2, 3]).is_err());
    }
}
