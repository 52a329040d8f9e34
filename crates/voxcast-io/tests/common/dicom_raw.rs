//! DICOM data sets written element by element, in any encoding (explicit/implicit VR, either
//! byte order) and with any pixel layout: the shapes the hostile-file and pixel tests need,
//! which a well-formed writer cannot make.

/// How [`dicom_raw`] encodes a data set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Enc {
    ExplicitLe,
    ExplicitBe,
    ImplicitLe,
}

/// One data element of a data set written by hand (bytes exactly as given): `value` is in
/// the file's byte order already; `None` writes an undefined length (0xFFFFFFFF) and no value.
pub fn dicom_el(enc: Enc, tag: (u16, u16), vr: &[u8; 2], value: Option<&[u8]>) -> Vec<u8> {
    let big = enc == Enc::ExplicitBe;
    let w16 = |x: u16| {
        if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        }
    };
    let w32 = |x: u32| {
        if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        }
    };
    let mut b = Vec::new();
    b.extend_from_slice(&w16(tag.0));
    b.extend_from_slice(&w16(tag.1));
    let len = value.map_or(u32::MAX, |v| v.len() as u32);
    let long = matches!(
        vr,
        b"OB"
            | b"OD"
            | b"OF"
            | b"OL"
            | b"OV"
            | b"OW"
            | b"SQ"
            | b"SV"
            | b"UC"
            | b"UN"
            | b"UR"
            | b"UT"
            | b"UV"
    );
    match enc {
        Enc::ImplicitLe => b.extend_from_slice(&w32(len)),
        _ if long || value.is_none() => {
            b.extend_from_slice(vr);
            b.extend_from_slice(&[0, 0]);
            b.extend_from_slice(&w32(len));
        }
        _ => {
            b.extend_from_slice(vr);
            b.extend_from_slice(&w16(len as u16));
        }
    }
    if let Some(v) = value {
        b.extend_from_slice(v);
    }
    b
}

/// A text value padded to even length (with a space, or a NUL for UIDs).
pub fn dicom_text(s: &str, uid: bool) -> Vec<u8> {
    let mut v = s.as_bytes().to_vec();
    if v.len() % 2 == 1 {
        v.push(if uid { 0 } else { b' ' });
    }
    v
}

/// A DICOM file written by hand: preamble, "DICM", a file meta group (explicit VR little
/// endian) naming transfer syntax `ts`, then `body` as it is (so that a data set may be
/// encoded otherwise than its meta header says, as some exporters do).
pub fn dicom_raw(ts: &str, body: &[u8]) -> Vec<u8> {
    let mut meta = dicom_el(Enc::ExplicitLe, (0x0002, 0x0001), b"OB", Some(&[0, 1]));
    meta.extend(dicom_el(
        Enc::ExplicitLe,
        (0x0002, 0x0002),
        b"UI",
        Some(&dicom_text("1.2.840.10008.5.1.4.1.1.7", true)),
    ));
    meta.extend(dicom_el(
        Enc::ExplicitLe,
        (0x0002, 0x0003),
        b"UI",
        Some(&dicom_text("1.2.3.4.5", true)),
    ));
    meta.extend(dicom_el(
        Enc::ExplicitLe,
        (0x0002, 0x0010),
        b"UI",
        Some(&dicom_text(ts, true)),
    ));
    let mut b = vec![0u8; 128];
    b.extend_from_slice(b"DICM");
    b.extend(dicom_el(
        Enc::ExplicitLe,
        (0x0002, 0x0000),
        b"UL",
        Some(&(meta.len() as u32).to_le_bytes()),
    ));
    b.extend(meta);
    b.extend_from_slice(body);
    b
}

/// What [`dicom_raw_image`] writes.
pub struct RawImage<'a> {
    pub enc: Enc,
    pub rows: u16,
    pub cols: u16,
    pub frames: u32,
    pub bits: u16,
    pub signed: bool,
    pub photometric: &'a str,
    /// Series and position (one frame); `None` for neither.
    pub series: Option<(&'a str, f64)>,
    /// Elements inserted before the image elements (already encoded).
    pub extra: Vec<u8>,
    /// VR of the pixel data (OB or OW).
    pub pixel_vr: &'a [u8; 2],
    /// The pixel data as stored, or `None` for encapsulated `fragments`.
    pub pixels: Option<Vec<u8>>,
    /// Encapsulated pixel data: one fragment per frame.
    pub fragments: Vec<Vec<u8>>,
}

/// The data set of a greyscale image (no meta group: see [`dicom_raw`]).
pub fn dicom_raw_image(im: &RawImage) -> Vec<u8> {
    let enc = im.enc;
    let big = enc == Enc::ExplicitBe;
    let us = |t: (u16, u16), v: u16| {
        dicom_el(
            enc,
            t,
            b"US",
            Some(&if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }),
        )
    };
    let mut b = Vec::new();
    b.extend(dicom_el(
        enc,
        (0x0008, 0x0016),
        b"UI",
        Some(&dicom_text("1.2.840.10008.5.1.4.1.1.7", true)),
    ));
    b.extend_from_slice(&im.extra);
    if let Some((uid, z)) = im.series {
        b.extend(dicom_el(
            enc,
            (0x0020, 0x000E),
            b"UI",
            Some(&dicom_text(uid, true)),
        ));
        b.extend(dicom_el(
            enc,
            (0x0020, 0x0032),
            b"DS",
            Some(&dicom_text(&format!("0\\0\\{z}"), false)),
        ));
        b.extend(dicom_el(
            enc,
            (0x0020, 0x0037),
            b"DS",
            Some(&dicom_text("1\\0\\0\\0\\1\\0", false)),
        ));
    }
    b.extend(us((0x0028, 0x0002), 1));
    b.extend(dicom_el(
        enc,
        (0x0028, 0x0004),
        b"CS",
        Some(&dicom_text(im.photometric, false)),
    ));
    if im.frames != 1 {
        b.extend(dicom_el(
            enc,
            (0x0028, 0x0008),
            b"IS",
            Some(&dicom_text(&im.frames.to_string(), false)),
        ));
    }
    b.extend(us((0x0028, 0x0010), im.rows));
    b.extend(us((0x0028, 0x0011), im.cols));
    b.extend(us((0x0028, 0x0100), im.bits));
    b.extend(us((0x0028, 0x0101), im.bits));
    b.extend(us((0x0028, 0x0102), im.bits - 1));
    b.extend(us((0x0028, 0x0103), u16::from(im.signed)));
    match &im.pixels {
        Some(px) => {
            let mut v = px.clone();
            if v.len() % 2 == 1 {
                v.push(0);
            }
            b.extend(dicom_el(enc, (0x7FE0, 0x0010), im.pixel_vr, Some(&v)));
        }
        None => {
            b.extend(dicom_el(enc, (0x7FE0, 0x0010), b"OB", None));
            let item = |b: &mut Vec<u8>, v: &[u8]| {
                b.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0]);
                b.extend_from_slice(&(v.len() as u32).to_le_bytes());
                b.extend_from_slice(v);
            };
            item(&mut b, &[]);
            for f in &im.fragments {
                let mut f = f.clone();
                if f.len() % 2 == 1 {
                    f.push(0);
                }
                item(&mut b, &f);
            }
            b.extend_from_slice(&[0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
        }
    }
    b
}

impl Default for RawImage<'_> {
    fn default() -> Self {
        RawImage {
            enc: Enc::ExplicitLe,
            rows: 1,
            cols: 1,
            frames: 1,
            bits: 16,
            signed: false,
            photometric: "MONOCHROME2",
            series: None,
            extra: Vec::new(),
            pixel_vr: b"OW",
            pixels: Some(vec![0, 0]),
            fragments: Vec::new(),
        }
    }
}

/// An RLE Lossless frame (PS3.5 G) of little-endian samples of `size` bytes: one segment per
/// byte, most significant first, each in literal runs of up to 128 bytes (and replicate runs
/// where 3 or more bytes repeat).
pub fn rle_encode(samples: &[u8], size: usize) -> Vec<u8> {
    let n = samples.len() / size;
    let mut segs = Vec::new();
    for s in 0..size {
        let plane: Vec<u8> = (0..n).map(|i| samples[i * size + size - 1 - s]).collect();
        let mut out = Vec::new();
        let mut i = 0;
        while i < plane.len() {
            let mut r = 1;
            while i + r < plane.len() && plane[i + r] == plane[i] && r < 128 {
                r += 1;
            }
            if r >= 3 {
                out.push((1i16 - r as i16) as i8 as u8);
                out.push(plane[i]);
                i += r;
                continue;
            }
            let start = i;
            while i < plane.len() && i - start < 128 {
                let mut r = 1;
                while i + r < plane.len() && plane[i + r] == plane[i] && r < 3 {
                    r += 1;
                }
                if r >= 3 {
                    break;
                }
                i += 1;
            }
            out.push((i - start - 1) as u8);
            out.extend_from_slice(&plane[start..i]);
        }
        if out.len() % 2 == 1 {
            out.push(0x80); // no-op
        }
        segs.push(out);
    }
    let mut f = vec![0u8; 64];
    f[0..4].copy_from_slice(&(size as u32).to_le_bytes());
    let mut off = 64u32;
    for (k, s) in segs.iter().enumerate() {
        f[4 + 4 * k..8 + 4 * k].copy_from_slice(&off.to_le_bytes());
        off += s.len() as u32;
    }
    for s in segs {
        f.extend(s);
    }
    f
}
