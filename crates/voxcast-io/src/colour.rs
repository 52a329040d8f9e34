//! Colour slices (PNG, TIFF) made grey when that loses nothing: grey+alpha keeps its grey
//! channel (the alpha is ignored), RGB and RGBA whose red, green and blue are equal at every
//! pixel (grey images saved as colour, as many exporters do) keep one of them. Slices in real
//! colour are refused with a message that says what to do.

use std::path::Path;

use voxcast::{Error, Result};

use crate::decode::Buf;

/// The interleaved samples of one slice, as a decoder gives them.
pub(crate) enum Samples {
    U8(Vec<u8>),
    U16(Vec<u16>),
}

/// Grey samples from `channels`-interleaved ones (1 grey, 2 grey+alpha, 3 RGB, 4 RGBA), and
/// the note to give when colour was dropped; `width` (pixels per row) places a coloured pixel
/// in messages, `kind` names the colour type.
pub(crate) fn to_grey(
    s: Samples,
    channels: usize,
    width: usize,
    kind: &str,
    src: &Path,
) -> Result<(Buf, Option<String>)> {
    match s {
        Samples::U8(v) => grey(v, channels, width, kind, src).map(|(v, n)| (Buf::U8(v), n)),
        Samples::U16(v) => grey(v, channels, width, kind, src).map(|(v, n)| (Buf::U16(v), n)),
    }
}

fn grey<T: Copy + PartialEq>(
    v: Vec<T>,
    channels: usize,
    width: usize,
    kind: &str,
    src: &Path,
) -> Result<(Vec<T>, Option<String>)> {
    match channels {
        1 => Ok((v, None)),
        2 => Ok((
            v.chunks_exact(2).map(|p| p[0]).collect(),
            Some(format!(
                "{kind} slices: the grey channel is read, the alpha channel ignored"
            )),
        )),
        3 | 4 => {
            if let Some(i) = v
                .chunks_exact(channels)
                .position(|p| p[0] != p[1] || p[1] != p[2])
            {
                return Err(Error::file(
                    src,
                    format!(
                        "{kind} slices in colour (red, green and blue differ, first at pixel \
                         ({}, {})); voxcast reads scalar slices: convert them to greyscale first \
                         (e.g. ImageMagick `mogrify -colorspace Gray *.png`) or save the one \
                         channel that holds the data",
                        i % width.max(1),
                        i / width.max(1)
                    ),
                ));
            }
            let alpha = if channels == 4 {
                ", the alpha channel ignored"
            } else {
                ""
            };
            Ok((
                v.chunks_exact(channels).map(|p| p[0]).collect(),
                Some(format!(
                    "{kind} slices with equal red, green and blue: read as grey{alpha}"
                )),
            ))
        }
        _ => Err(Error::file(
            src,
            format!("{kind}: {channels} samples per pixel; voxcast reads grey slices"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_channels_become_grey_and_colour_is_refused() {
        let p = Path::new("x.png");
        let rgba = vec![7u8, 7, 7, 255, 9, 9, 9, 0];
        let (b, note) = to_grey(Samples::U8(rgba), 4, 2, "PNG RGBA", p).unwrap();
        assert!(matches!(b, Buf::U8(ref v) if v == &[7, 9]));
        assert!(note.unwrap().contains("alpha channel ignored"));
        let ga = vec![300u16, 1, 400, 2];
        let (b, _) = to_grey(Samples::U16(ga), 2, 2, "PNG grey+alpha", p).unwrap();
        assert!(matches!(b, Buf::U16(ref v) if v == &[300, 400]));
        let rgb = vec![1u8, 1, 1, 1, 1, 1, 1, 2, 1];
        let Err(e) = to_grey(Samples::U8(rgb), 3, 2, "PNG RGB", p) else {
            panic!("colour accepted");
        };
        let e = e.to_string();
        assert!(
            e.contains("first at pixel (0, 1)") && e.contains("convert them to greyscale"),
            "{e}"
        );
    }
}
