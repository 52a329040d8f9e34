//! Multi-page TIFF: page k is slice k (grey, 8/16/32/64-bit integer or 16/32/64-bit float;
//! float16 becomes float32; 8/16-bit grey+alpha, RGB, RGBA as [`crate::colour`] says). No spacing is read from the file: it comes from
//! [`ReadOptions::spacing`] (default 1); not oriented.

use std::path::Path;

use tiff::decoder::{Decoder, DecodingResult};
use voxcast::{Error, Result};

use crate::colour::{to_grey, Samples};
use crate::decode::{Buf, Scalar};
use crate::stack::Slices;
use crate::{Loaded, ReadOptions};

fn buf(r: DecodingResult) -> (Buf, Scalar) {
    match r {
        DecodingResult::U8(v) => (Buf::U8(v), Scalar::U8),
        DecodingResult::U16(v) => (Buf::U16(v), Scalar::U16),
        DecodingResult::U32(v) => (Buf::U32(v), Scalar::U32),
        DecodingResult::U64(v) => (Buf::U64(v), Scalar::U64),
        DecodingResult::F16(v) => (
            Buf::F32(v.into_iter().map(|x| x.to_f32()).collect()),
            Scalar::F32,
        ),
        DecodingResult::F32(v) => (Buf::F32(v), Scalar::F32),
        DecodingResult::F64(v) => (Buf::F64(v), Scalar::F64),
        DecodingResult::I8(v) => (Buf::I8(v), Scalar::I8),
        DecodingResult::I16(v) => (Buf::I16(v), Scalar::I16),
        DecodingResult::I32(v) => (Buf::I32(v), Scalar::I32),
        DecodingResult::I64(v) => (Buf::I64(v), Scalar::I64),
    }
}

/// Decodes every page of a TIFF into `st`; returns the stored scalar type.
pub(crate) fn pages(path: &Path, st: &mut Slices) -> Result<Scalar> {
    let head = crate::decode::read_head(path, 256)?;
    if ![b"II*\0", b"MM\0*", b"II+\0", b"MM\0+"]
        .iter()
        .any(|m| head.starts_with(*m))
    {
        return Err(crate::sniff::not_format(
            path,
            "TIFF",
            "no II*/MM* signature at the start",
            &head,
        ));
    }
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let e = |e: tiff::TiffError| Error::file(path, format!("TIFF: {e}"));
    let mut d = Decoder::new(std::io::BufReader::new(f)).map_err(e)?;
    let mut stored = Scalar::U8;
    for page in 0usize.. {
        let ct = d.colortype().map_err(e)?;
        let (channels, kind) = match ct {
            tiff::ColorType::Gray(_) => (1, "TIFF grey"),
            tiff::ColorType::GrayA(_) => (2, "TIFF grey+alpha"),
            tiff::ColorType::RGB(_) => (3, "TIFF RGB"),
            tiff::ColorType::RGBA(_) => (4, "TIFF RGBA"),
            _ => {
                return Err(Error::file(
                    path,
                    format!(
                        "TIFF page {page}: colour type {ct:?}; voxcast reads grey slices \
                         (convert them to greyscale first)"
                    ),
                ))
            }
        };
        let (w, h) = d.dimensions().map_err(e)?;
        let (b, s) = match (channels, d.read_image().map_err(e)?) {
            (1, r) => buf(r),
            (_, DecodingResult::U8(v)) => {
                let (b, note) = to_grey(Samples::U8(v), channels, w as usize, kind, path)?;
                st.note(note);
                (b, Scalar::U8)
            }
            (_, DecodingResult::U16(v)) => {
                let (b, note) = to_grey(Samples::U16(v), channels, w as usize, kind, path)?;
                st.note(note);
                (b, Scalar::U16)
            }
            _ => {
                return Err(Error::file(
                    path,
                    format!(
                        "TIFF page {page}: colour type {ct:?}; voxcast reads grey slices \
                         (convert them to greyscale first)"
                    ),
                ))
            }
        };
        stored = s;
        st.push(w as usize, h as usize, b, path)?;
        if !d.more_images() {
            break;
        }
        d.next_image().map_err(e)?;
    }
    Ok(stored)
}

/// Reads a (multi-page) TIFF as a volume.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Loaded> {
    let mut st = Slices::new();
    let stored = pages(path, &mut st)?;
    st.finish(path, opts, stored)
}
