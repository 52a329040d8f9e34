//! Pixel data into the volume: sizes checked against the bytes present, native samples read
//! straight from the file (any BitsAllocated, either byte order, bit-packed), compressed
//! frames decoded (RLE here, the others by the dicom-rs codecs, 12-bit JPEG by libjpeg-turbo).

use std::path::Path;

use dicom_core::value::Value as DicomValue;
use dicom_dictionary_std::tags;
use dicom_encoding::adapters::{PixelDataObject, PixelDataReader};
use dicom_encoding::transfer_syntax::{Codec, TransferSyntaxIndex};
use dicom_object::{FileDicomObject, InMemDicomObject};
use dicom_transfer_syntax_registry::TransferSyntaxRegistry;
use rayon::prelude::*;
use voxcast::{Error, Result};

use super::{codec, source, Header};
use crate::decode::Buf;

/// A compressed series may decode to at most this many bytes per byte of compressed data
/// present (beyond, it is taken for a corrupt or hostile "decompression bomb")…
const MAX_RATIO: u64 = 1024;
/// …or to this many bytes in all, whatever the ratio (a blank 4096² float frame).
const FREE_BYTES: u64 = 64 << 20;
/// The smallest tile of a JPEG 2000 codestream: its SOT and SOD markers.
const J2K_TILE_BYTES: u64 = 14;

/// Bytes of native pixel data that `frames` frames of `pixels` samples of `bits` bits
/// occupy (bit-packed when `bits` is 1: frames need not start on a byte).
pub(super) fn native_bytes(pixels: usize, frames: usize, bits: u16) -> u64 {
    let n = (pixels as u64).saturating_mul(frames as u64);
    if bits == 1 {
        n.div_ceil(8)
    } else {
        n.saturating_mul(bits as u64 / 8)
    }
}

/// Checks what the headers claim (frames × rows × columns × bytes) against the pixel data the
/// files really hold, as the pre-flight walk measured them: native pixel data must hold every
/// frame, an encapsulated one a fragment per frame at least, and the compressed files of the
/// series may not decode to more than [`MAX_RATIO`] times their bytes (or [`FREE_BYTES`]).
pub(super) fn check_sizes(hs: &[Header], frame_bytes: usize, path: &Path) -> Result<()> {
    let (mut need_c, mut have_c, mut frames_c) = (0u64, 0u64, 0u64);
    for h in hs {
        let need = (frame_bytes as u64).saturating_mul(h.frames as u64);
        match h.plan.pixels {
            Some(px) if !px.encapsulated => {
                let stored = native_bytes(h.rows * h.cols, h.frames, h.bits);
                if px.bytes < stored {
                    return Err(Error::file(
                        &h.path,
                        format!(
                            "PixelData: {} bytes, but {} frames of {}×{} at {} bits need {stored}",
                            px.bytes, h.frames, h.cols, h.rows, h.bits
                        ),
                    ));
                }
            }
            Some(px) => {
                if px.fragments < h.frames as u64 {
                    return Err(Error::file(
                        &h.path,
                        format!(
                            "NumberOfFrames: {}, but the encapsulated PixelData holds {} fragments (a frame needs one at least)",
                            h.frames, px.fragments
                        ),
                    ));
                }
                need_c = need_c.saturating_add(need);
                have_c = have_c.saturating_add(px.bytes);
                frames_c += h.frames as u64;
            }
            // not located by the walk: bounded by the whole file
            None => {
                need_c = need_c.saturating_add(need);
                have_c = have_c.saturating_add(h.file_len);
                frames_c += h.frames as u64;
            }
        }
    }
    if need_c > FREE_BYTES.max(have_c.saturating_mul(MAX_RATIO)) {
        return Err(Error::file(
            path,
            format!(
                "PixelData: {frames_c} compressed frames of {}×{} would decode to {need_c} bytes from {have_c} bytes of compressed data (more than {MAX_RATIO}:1): corrupt or hostile file",
                hs[0].cols, hs[0].rows
            ),
        ));
    }
    Ok(())
}

/// Copies frame `f` of native pixel data `src` (as stored: big-endian or not, OW words or
/// bytes) into `dst` as little-endian samples of `bits` bits; bit-packed samples (`bits` 1,
/// least significant bit first, PS3.5 8.1.1) become one byte each, 0 or 1.
pub(super) fn native_frame(
    src: &[u8],
    f: usize,
    bits: u16,
    big: bool,
    words: bool,
    dst: &mut [u8],
) -> std::result::Result<(), String> {
    let short = || format!("frame {f}: the pixel data end before it does");
    // big endian OW holds 16-bit words: bytes (and bits) of 8- and 1-bit data come swapped
    // in pairs
    let swap = usize::from(big && words);
    match bits {
        1 => {
            let start = f * dst.len();
            for (i, d) in dst.iter_mut().enumerate() {
                let bit = start + i;
                let byte = *src.get((bit / 8) ^ swap).ok_or_else(short)?;
                *d = (byte >> (bit % 8)) & 1;
            }
        }
        8 => {
            let start = f * dst.len();
            let part = src.get(start..start + dst.len()).ok_or_else(short)?;
            if swap == 1 {
                for (i, d) in dst.iter_mut().enumerate() {
                    *d = *src.get((start + i) ^ 1).ok_or_else(short)?;
                }
            } else {
                dst.copy_from_slice(part);
            }
        }
        _ => {
            let size = bits as usize / 8;
            let start = f * dst.len();
            let part = src.get(start..start + dst.len()).ok_or_else(short)?;
            if big {
                for (d, s) in dst.chunks_exact_mut(size).zip(part.chunks_exact(size)) {
                    for k in 0..size {
                        d[k] = s[size - 1 - k];
                    }
                }
            } else {
                dst.copy_from_slice(part);
            }
        }
    }
    Ok(())
}

/// Decodes the frames `frames` (frame number, place in the volume) of one file into their
/// places, as little-endian bytes.
pub(super) fn decode_file(h: &Header, mut frames: Vec<(usize, &mut [u8])>) -> Result<()> {
    let e = |m: String| Error::file(&h.path, m);
    let f = std::fs::File::open(&h.path).map_err(|x| Error::io(&h.path, x))?;
    // SAFETY: a read-only map of a file voxcast never writes to; the file changing under it
    // is the case `ReadOptions::memory_map` documents
    let m = unsafe { memmap2::Mmap::map(&f) }.map_err(|x| Error::io(&h.path, x))?;
    if (m.len() as u64) < h.file_len {
        return Err(e(format!(
            "shorter ({} bytes) than when its header was read ({})",
            m.len(),
            h.file_len
        )));
    }
    if let Some(px) = h.plan.pixels.filter(|p| !p.encapsulated) {
        if let Some(offset) = px.offset {
            // native pixel data straight from the file
            let src = &m[offset..offset + px.bytes as usize];
            return frames.into_iter().try_for_each(|(f, dst)| {
                native_frame(src, f, h.bits, h.plan.big_endian, px.words, dst)
                    .map_err(|x| e(format!("PixelData: {x}")))
            });
        }
    }
    let obj = source::open(&m, &h.path, &h.plan, None).map_err(e)?;
    let uid = source::codec_ts(&h.plan).to_string();
    let px = obj
        .element_opt(tags::PIXEL_DATA)
        .ok()
        .flatten()
        .ok_or_else(|| e("PixelData: missing".into()))?;
    match px.value() {
        DicomValue::Primitive(v) => {
            // native, in a deflated data set (inflated by dicom-rs: little endian)
            let data = v.to_bytes();
            let words = h.plan.pixels.is_some_and(|p| p.words);
            frames.into_iter().try_for_each(|(f, dst)| {
                native_frame(&data, f, h.bits, false, words, dst)
                    .map_err(|x| e(format!("PixelData: {x}")))
            })
        }
        DicomValue::PixelSequence(seq) => {
            if h.bits == 1 {
                return Err(e(format!(
                    "BitsAllocated 1 in compressed pixel data ({uid}): not supported"
                )));
            }
            if seq.fragments().len() < h.frames {
                return Err(e(format!(
                    "NumberOfFrames: {}, but the encapsulated PixelData holds {} fragments",
                    h.frames,
                    seq.fragments().len()
                )));
            }
            let reader = codec_reader(&uid).map_err(e)?;
            let family = codec::family(&uid);
            frames
                .par_iter_mut()
                .try_for_each(|(f, dst)| decode_frame(&obj, reader, family, *f, dst, h, &uid))
        }
        DicomValue::Sequence(_) => Err(e("PixelData: a sequence, not pixel data".into())),
    }
}

/// The dicom-rs decoder of transfer syntax `uid` (`None` for RLE, decoded here).
fn codec_reader(
    uid: &str,
) -> std::result::Result<Option<&'static (dyn PixelDataReader + Send + Sync)>, String> {
    if uid == codec::RLE_LOSSLESS {
        return Ok(None);
    }
    let ts = TransferSyntaxRegistry
        .get(uid)
        .ok_or_else(|| format!("TransferSyntaxUID: {uid} is not known"))?;
    match ts.codec() {
        Codec::EncapsulatedPixelData(Some(reader), _) => Ok(Some(&**reader)),
        _ if uid.starts_with("1.2.840.10008.1.2.4.80")
            || uid.starts_with("1.2.840.10008.1.2.4.81") =>
        {
            Err("TransferSyntaxUID: JPEG-LS, and this build of voxcast-io has no JPEG-LS decoder (its `jpeg-ls` feature, CharLS, needs CMake and a C++ compiler); convert the series, e.g. with gdcmconv --raw".into())
        }
        _ => Err(format!(
            "TransferSyntaxUID: {uid} ({}): no decoder for its pixel data",
            ts.name()
        )),
    }
}

/// Decodes frame `f` of `obj` into `dst` after checking its codestream's header against the
/// DICOM header.
fn decode_frame(
    obj: &FileDicomObject<InMemDicomObject>,
    reader: Option<&(dyn PixelDataReader + Send + Sync)>,
    family: Option<codec::Family>,
    f: usize,
    dst: &mut [u8],
    h: &Header,
    uid: &str,
) -> Result<()> {
    let e = |m: String| Error::file(&h.path, format!("PixelData ({uid}) frame {f}: {m}"));
    let Some(reader) = reader else {
        // RLE Lossless
        let bytes = obj
            .frame_pixel_data(f as u32)
            .ok_or_else(|| e("not found among the fragments".into()))?;
        let size = h.bits as usize / 8;
        return codec::rle_decode(&bytes, size, dst.len() / size, dst).map_err(e);
    };
    if let Some(family) = family {
        let bytes = obj
            .frame_pixel_data(f as u32)
            .ok_or_else(|| e("not found among the fragments (basic offset table?)".into()))?;
        let d = codec::declared(family, &bytes).map_err(e)?;
        if (d.width as usize, d.height as usize, d.components) != (h.cols, h.rows, 1)
            || d.precision > h.bits as u32
        {
            return Err(e(format!(
                "the codestream says {}×{}, {} component(s) of {} bits; Columns/Rows/SamplesPerPixel/BitsAllocated say {}×{}, 1 of {}",
                d.width, d.height, d.components, d.precision, h.cols, h.rows, h.bits
            )));
        }
        if d.tiles > (bytes.len() as u64 / J2K_TILE_BYTES).max(1) {
            return Err(e(format!(
                "the codestream claims {} tiles in {} bytes",
                d.tiles,
                bytes.len()
            )));
        }
        if family == codec::Family::Jpeg && d.precision == 12 && codec::is_dct(d.marker) {
            // jpeg-decoder (dicom-rs's JPEG codec) decodes 8-bit DCT only
            return super::jpeg12::decode(&bytes, h.cols, h.rows, dst).map_err(e);
        }
    }
    let mut out = Vec::new();
    // the decoders are third-party code (some of it C) on hostile bytes: a panic is a
    // corrupt file
    let done = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        reader.decode_frame(obj, f as u32, &mut out)
    }));
    match done {
        Ok(Ok(())) => {}
        Ok(Err(x)) => return Err(e(x.to_string())),
        Err(_) => return Err(e("corrupt compressed data (the decoder failed)".into())),
    }
    if out.len() < dst.len() {
        return Err(e(format!(
            "{} bytes decoded, {}×{} need {}",
            out.len(),
            h.cols,
            h.rows,
            dst.len()
        )));
    }
    dst.copy_from_slice(&out[..dst.len()]);
    Ok(())
}

/// Clears bits above BitsStored (unsigned) or sign-extends from it (signed).
pub(super) fn mask_bits(b: &mut Buf, stored: u16, alloc: u16) {
    if stored >= alloc {
        return;
    }
    let sh = alloc - stored;
    match b {
        Buf::U8(v) => v.iter_mut().for_each(|x| *x &= (1u8 << stored) - 1),
        Buf::I8(v) => v.iter_mut().for_each(|x| *x = (*x << sh) >> sh),
        Buf::U16(v) => v.iter_mut().for_each(|x| *x &= (1u16 << stored) - 1),
        Buf::I16(v) => v.iter_mut().for_each(|x| *x = (*x << sh) >> sh),
        Buf::U32(v) => v.iter_mut().for_each(|x| *x &= (1u32 << stored) - 1),
        Buf::I32(v) => v.iter_mut().for_each(|x| *x = (*x << sh) >> sh),
        _ => {}
    }
}

/// Each slice rescaled by its own file's RescaleSlope/Intercept, into float32.
pub(super) fn per_slice_rescale(
    data: voxcast::VoxelData,
    slices: &[(usize, usize, Option<[f64; 3]>)],
    hs: &[Header],
    per: usize,
) -> (voxcast::VoxelData, Option<crate::Rescale>) {
    let mut out = vec![0f32; data.len()];
    voxcast::huge_pages::advise_huge_pages(&mut out);
    for (k, (hi, _, _)) in slices.iter().enumerate() {
        let (m, b) = (hs[*hi].slope, hs[*hi].inter);
        for i in k * per..(k + 1) * per {
            out[i] = (data.get_f32(i) as f64 * m + b) as f32;
        }
    }
    (
        voxcast::volume::IntoVoxelData::into_voxel_data(voxcast::Voxels::from_vec(out)),
        None,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn native_samples_of_every_width_and_order() {
        // 32 bits: bytes 00 13 0e e8 are 0x00130EE8 in big endian
        let be = [0x00, 0x13, 0x0E, 0xE8, 0xFF, 0xFF, 0xFF, 0xFE];
        let mut d = [0u8; 4];
        native_frame(&be, 0, 32, true, true, &mut d).unwrap();
        assert_eq!(u32::from_le_bytes(d), 0x0013_0EE8);
        native_frame(&be, 1, 32, true, false, &mut d).unwrap();
        assert_eq!(i32::from_le_bytes(d), -2);
        native_frame(&be, 0, 32, false, true, &mut d).unwrap();
        assert_eq!(u32::from_le_bytes(d), 0xE80E_1300);
        // 16 bits
        let mut d = [0u8; 2];
        native_frame(&[0x12, 0x34, 0x56, 0x78], 1, 16, true, true, &mut d).unwrap();
        assert_eq!(u16::from_le_bytes(d), 0x5678);
        // 8 bits as big-endian OW words: swapped in pairs; as OB: as they are
        let mut d = [0u8; 3];
        native_frame(&[2, 1, 0, 3], 0, 8, true, true, &mut d).unwrap();
        assert_eq!(d, [1, 2, 3]);
        native_frame(&[2, 1, 0, 3], 0, 8, true, false, &mut d).unwrap();
        assert_eq!(d, [2, 1, 0]);
        // 1 bit, least significant first; the second frame of 5 pixels starts at bit 5
        let mut d = [0u8; 5];
        native_frame(&[0b1010_0001, 0b0000_0011], 0, 1, false, false, &mut d).unwrap();
        assert_eq!(d, [1, 0, 0, 0, 0]);
        native_frame(&[0b1010_0001, 0b0000_0011], 1, 1, false, false, &mut d).unwrap();
        assert_eq!(d, [1, 0, 1, 1, 1]);
        // too short
        assert!(native_frame(&[0; 3], 1, 16, false, false, &mut [0; 2]).is_err());
        assert!(native_frame(&[0; 1], 1, 1, false, false, &mut [0; 5]).is_err());
    }
}
