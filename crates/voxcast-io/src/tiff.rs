//! Multi-page TIFF: page k is slice k (grey, 8/16/32/64-bit integer or 16/32/64-bit float;
//! float16 becomes float32; 8/16-bit grey+alpha, RGB, RGBA as [`crate::colour`] says). No spacing is read from the file: it comes from
//! [`ReadOptions::spacing`] (default 1); not oriented.
//!
//! An ImageJ hyperstack (`ImageDescription` with `channels=C`, pages in ImageJ's order:
//! channel fastest, then slice, then frame) is read as C channels (see `voxcast::channel`);
//! of a time series (`frames=T`) the first time point is read, with a warning.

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

/// The layout an ImageJ hyperstack's `ImageDescription` gives: channels, slices, frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Hyperstack {
    /// Channels (pages cycle through them fastest).
    pub channels: usize,
    /// Slices per channel and frame.
    pub slices: usize,
    /// Time points.
    pub frames: usize,
}

impl Hyperstack {
    /// The layout from an ImageJ description (`ImageJ=…\nchannels=2\nslices=30\n…`), or
    /// `None` when it describes no channels (one channel, or not ImageJ's).
    fn parse(description: &str) -> Option<Hyperstack> {
        if !description.starts_with("ImageJ=") {
            return None;
        }
        let field = |key: &str| {
            description.lines().find_map(|l| {
                let (k, v) = l.split_once('=')?;
                (k.trim() == key).then(|| v.trim().parse::<usize>().ok())?
            })
        };
        let channels = field("channels").unwrap_or(1);
        (channels > 1).then(|| Hyperstack {
            channels,
            slices: field("slices").unwrap_or(1).max(1),
            frames: field("frames").unwrap_or(1).max(1),
        })
    }
}

/// Decodes every page of a TIFF into `st`; returns the stored scalar type.
pub(crate) fn pages(path: &Path, st: &mut Slices) -> Result<Scalar> {
    pages_of(path, st, false).map(|(stored, _)| stored)
}

/// Decodes the pages of a TIFF into `st` — with `hyperstacks`, only the first frame's of
/// an ImageJ hyperstack; returns the stored scalar type and the hyperstack layout, if any.
fn pages_of(
    path: &Path,
    st: &mut Slices,
    hyperstacks: bool,
) -> Result<(Scalar, Option<Hyperstack>)> {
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
    let hyperstack = match hyperstacks {
        false => None,
        true => d
            .get_tag_ascii_string(tiff::tags::Tag::ImageDescription)
            .ok()
            .and_then(|text| Hyperstack::parse(&text)),
    };
    let limit = match hyperstack {
        Some(h) => {
            crate::channels::check_count(h.channels, path, "ImageDescription channels")?;
            if h.frames > 1 {
                st.note(Some(format!(
                    "ImageJ hyperstack of {} time points: the first is read",
                    h.frames
                )));
            }
            h.channels * h.slices
        }
        None => usize::MAX,
    };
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
        if page + 1 >= limit || !d.more_images() {
            break;
        }
        d.next_image().map_err(e)?;
    }
    Ok((stored, hyperstack))
}

/// Reads a (multi-page) TIFF as a volume (of channels, for an ImageJ hyperstack).
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Loaded> {
    let mut st = Slices::new();
    let (stored, hyperstack) = pages_of(path, &mut st, true)?;
    match hyperstack {
        None => st.finish(path, opts, stored),
        Some(h) => st.finish_channels(path, opts, stored, h.channels),
    }
}

#[cfg(test)]
mod tests {
    use super::Hyperstack;

    #[test]
    fn imagej_descriptions_give_the_hyperstack_layout() {
        let d = "ImageJ=1.54f\nimages=120\nchannels=2\nslices=30\nframes=2\nhyperstack=true\nspacing=0.5\n";
        let want = Hyperstack {
            channels: 2,
            slices: 30,
            frames: 2,
        };
        assert_eq!(Hyperstack::parse(d), Some(want));
        assert_eq!(
            Hyperstack::parse("ImageJ=1.54f\nimages=30\nslices=30\n"),
            None
        );
        assert_eq!(
            Hyperstack::parse("channels=2\nslices=3"),
            None,
            "not ImageJ's"
        );
    }
}
