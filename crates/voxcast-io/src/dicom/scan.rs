//! A pre-flight walk over a DICOM file's elements that refuses any element claiming more bytes
//! than the file has left. dicom-rs allocates a value's claimed length before reading it, so a
//! 600-byte file whose lengths were corrupted could make it allocate gigabytes; this walk
//! costs one pass over the element headers (values are skipped, not read). It also records
//! how many bytes of pixel data the file really holds ([`Pixels`]), so that the reader can
//! check what the header claims (frames × rows × columns) before it allocates or decodes.

use std::path::Path;

use voxcast::{Error, Result};

/// VRs with a 2-byte reserved field and a 4-byte length in explicit VR.
const LONG: [&[u8; 2]; 13] = [
    b"OB", b"OD", b"OF", b"OL", b"OV", b"OW", b"SQ", b"SV", b"UC", b"UN", b"UR", b"UT", b"UV",
];
/// VRs with a 2-byte length.
const SHORT: [&[u8; 2]; 21] = [
    b"AE", b"AS", b"AT", b"CS", b"DA", b"DS", b"DT", b"FL", b"FD", b"IS", b"LO", b"LT", b"PN",
    b"SH", b"SL", b"SS", b"ST", b"TM", b"UI", b"UL", b"US",
];
const UNDEFINED: u32 = 0xFFFF_FFFF;

/// Bytes per value of the binary VRs. dicom-rs reads `length / size` values and steps over
/// `length` in its count but not in the file, so a length that is no multiple (a corrupted
/// VR or length) puts its reading out of step with the file, and what it then takes for the
/// next element's length can be anything (a fuzzed SL of 6 bytes made it allocate 1.4 GB).
fn unit(vr: &[u8; 2]) -> u32 {
    match vr {
        b"SS" | b"US" | b"OW" => 2,
        b"AT" | b"FL" | b"OF" | b"SL" | b"UL" | b"OL" => 4,
        b"FD" | b"OD" | b"SV" | b"UV" | b"OV" => 8,
        _ => 1,
    }
}

/// The VR dicom-rs gives element `tag` in implicit VR: the standard dictionary's (relaxed: US
/// for US-or-SS, OW for OB-or-OW), OW for pixel and overlay data, UN for unknown tags.
fn implicit_vr(tag: (u16, u16)) -> [u8; 2] {
    use dicom_core::dictionary::{DataDictionary, DataDictionaryEntry};
    if tag == PIXEL_DATA || (tag.0 >> 8 == 0x60 && tag.1 == 0x3000) {
        return *b"OW";
    }
    dicom_dictionary_std::StandardDataDictionary
        .by_tag(dicom_core::Tag(tag.0, tag.1))
        .map(|e| {
            let s = e.vr().relaxed().to_string();
            let b = s.as_bytes();
            [b[0], b[1]]
        })
        .unwrap_or(*b"UN")
}
const PIXEL_DATA: (u16, u16) = (0x7FE0, 0x0010);

/// The pixel data a file really holds (its last PixelData element: icon images in sequences
/// come before the image's own).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Pixels {
    /// Encapsulated (compressed fragments) rather than native.
    pub encapsulated: bool,
    /// Native: the value's length. Encapsulated: the fragments' bytes (no offset table).
    pub bytes: u64,
    /// Encapsulated: the number of fragments after the basic offset table.
    pub fragments: u64,
}

/// What the walk found.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Scan {
    /// No DICM magic: not a DICOM file (dicom-rs would not open it either).
    NotDicom,
    /// Every element fits in the file; the pixel data, if there are any.
    Walked(Option<Pixels>),
}

/// Walks the file meta group and the data set; `Err` names the element whose length lies.
pub(crate) fn check(b: &[u8], path: &Path) -> Result<Scan> {
    let mut p = if b.len() >= 132 && &b[128..132] == b"DICM" {
        132
    } else if b.starts_with(b"DICM") {
        4
    } else {
        return Ok(Scan::NotDicom);
    };
    let u16le = |p: usize| u16::from_le_bytes([b[p], b[p + 1]]);
    let u32le = |p: usize| u32::from_le_bytes([b[p], b[p + 1], b[p + 2], b[p + 3]]);
    let lie = |tag: (u16, u16), len: u64, left: usize| {
        Error::file(path, format!("DICOM element ({:04X},{:04X}) claims {len} bytes, only {left} follow (corrupt or hostile file)", tag.0, tag.1))
    };
    // File meta group: always explicit VR little endian. dicom-rs reads elements (of any
    // group) until their bytes reach the group length (0002,0000), so the last one may run
    // past it: the data set starts where that element ends, and the walk must start there
    // too (a fuzzed file whose meta element overshot its group length by 8 bytes had dicom-rs
    // parse text as a 1.4 GB element the walk never saw).
    let group_length = if p + 12 <= b.len()
        && u16le(p) == 0x0002
        && u16le(p + 2) == 0x0000
        && &b[p + 4..p + 6] == b"UL"
    {
        let gl = u32le(p + 8) as u64;
        if gl > (b.len() - (p + 12)) as u64 {
            return Err(lie((0x0002, 0x0000), gl, b.len() - (p + 12)));
        }
        p += 12;
        Some(gl)
    } else {
        None
    };
    let mut ts = String::new();
    let mut read = 0u64;
    while p + 8 <= b.len()
        && match group_length {
            Some(gl) => read < gl,
            // without a group length dicom-rs refuses the file; walk group 2 all the same
            None => u16le(p) == 0x0002,
        }
    {
        let tag = (u16le(p), u16le(p + 2));
        let vr = [b[p + 4], b[p + 5]];
        let (len, hdr) = if SHORT.contains(&&vr) {
            (u16le(p + 6) as u64, 8)
        } else if p + 12 <= b.len() {
            (u32le(p + 8) as u64, 12)
        } else {
            break;
        };
        let start = p + hdr;
        if len > b.len().saturating_sub(start) as u64 {
            return Err(lie(tag, len, b.len().saturating_sub(start)));
        }
        if tag == (0x0002, 0x0010) {
            ts = String::from_utf8_lossy(&b[start..start + len as usize])
                .trim_end_matches(['\0', ' '])
                .to_string();
        }
        p = start + len as usize;
        read += hdr as u64 + len;
    }
    let (explicit, big) = match ts.as_str() {
        "1.2.840.10008.1.2" => (false, false),
        "1.2.840.10008.1.2.2" => (true, true),
        "1.2.840.10008.1.2.1.99" => {
            // deflated: walk the inflated data set (bounded: deflate expands ≤ ~1032:1)
            let mut inflated = Vec::new();
            let limit = (b.len() - p) as u64 * 1100 + 4096;
            let mut z = std::io::Read::take(flate2::read::DeflateDecoder::new(&b[p..]), limit);
            std::io::Read::read_to_end(&mut z, &mut inflated)
                .map_err(|e| Error::file(path, format!("DICOM deflated data set: {e}")))?;
            return walk(&inflated, 0, true, false, path).map(Scan::Walked);
        }
        _ => (true, false),
    };
    walk(b, p, explicit, big, path).map(Scan::Walked)
}

/// Walks data set elements from `p` to the end of `b`.
fn walk(b: &[u8], mut p: usize, explicit: bool, big: bool, path: &Path) -> Result<Option<Pixels>> {
    let lie = |tag: (u16, u16), len: u64, left: usize| {
        Error::file(
            path,
            format!(
                "DICOM element ({:04X},{:04X}) claims {len} bytes, only {left} follow (corrupt or hostile file)",
                tag.0, tag.1
            ),
        )
    };
    let u16le = |p: usize| u16::from_le_bytes([b[p], b[p + 1]]);
    let u32le = |p: usize| u32::from_le_bytes([b[p], b[p + 1], b[p + 2], b[p + 3]]);
    let r16 = |p: usize| {
        if big {
            u16::from_be_bytes([b[p], b[p + 1]])
        } else {
            u16le(p)
        }
    };
    let r32 = |p: usize| {
        if big {
            u32::from_be_bytes([b[p], b[p + 1], b[p + 2], b[p + 3]])
        } else {
            u32le(p)
        }
    };
    let mut fragments = false; // inside encapsulated pixel data: items hold bytes, not elements
    let mut pixels: Option<Pixels> = None;
    // inside the PixelData's fragments: Some(items seen so far, the offset table included)
    let mut in_pixels: Option<u64> = None;
    while p + 8 <= b.len() {
        let tag = (r16(p), r16(p + 2));
        if tag.0 == 0xFFFE {
            let len = r32(p + 4);
            p += 8;
            match tag.1 {
                0xE000 if fragments && len != UNDEFINED => {
                    if len as usize > b.len() - p {
                        return Err(lie(tag, len as u64, b.len() - p));
                    }
                    p += len as usize;
                    if let (Some(n), Some(px)) = (in_pixels.as_mut(), pixels.as_mut()) {
                        if *n > 0 {
                            px.fragments += 1;
                            px.bytes += len as u64;
                        }
                        *n += 1;
                    }
                }
                0xE0DD => {
                    fragments = false;
                    in_pixels = None;
                }
                _ => {} // an item of a sequence: its elements follow
            }
            continue;
        }
        let (vr, len, hdr) = if explicit {
            let vr = [b[p + 4], b[p + 5]];
            if SHORT.contains(&&vr) {
                (Some(vr), r16(p + 6) as u32, 8)
            } else if p + 12 <= b.len() {
                // long VRs, and unknown ones, which dicom-rs also reads with a 4-byte length
                (Some(vr), r32(p + 8), 12)
            } else {
                return Err(lie(tag, 0, b.len() - p));
            }
        } else {
            (None, r32(p + 4), 8)
        };
        // the VR dicom-rs will read it with
        let read_vr = vr.unwrap_or_else(|| implicit_vr(tag));
        p += hdr;
        if len == UNDEFINED {
            // as dicom-rs: undefined length is encapsulated pixel data for PixelData, and a
            // sequence for any other element, whatever its VR
            let is_seq = tag != PIXEL_DATA;
            if is_seq && vr.is_some_and(|v| &v == b"UN") {
                // an implicit-VR sequence inside explicit data: stop walking (the pixel data,
                // if any follow, are not known)
                return Ok(None);
            }
            if !is_seq {
                fragments = true;
                if tag == PIXEL_DATA {
                    pixels = Some(Pixels {
                        encapsulated: true,
                        ..Pixels::default()
                    });
                    in_pixels = Some(0);
                }
            }
            continue;
        }
        if &read_vr == b"SQ" {
            continue; // a defined-length sequence: walk into its items
        }
        if len % unit(&read_vr) != 0 {
            return Err(Error::file(
                path,
                format!(
                    "DICOM element ({:04X},{:04X}): VR {} with a length of {len} bytes, not a multiple of {} (corrupt or hostile file)",
                    tag.0,
                    tag.1,
                    String::from_utf8_lossy(&read_vr),
                    unit(&read_vr)
                ),
            ));
        }
        if vr.is_some_and(|v| !LONG.contains(&&v) && !SHORT.contains(&&v))
            && len as usize > b.len() - p
        {
            return Err(lie(tag, len as u64, b.len() - p));
        }
        if len as usize > b.len() - p {
            return Err(lie(tag, len as u64, b.len() - p));
        }
        if tag == PIXEL_DATA {
            pixels = Some(Pixels {
                encapsulated: false,
                bytes: len as u64,
                fragments: 0,
            });
        }
        p += len as usize;
    }
    Ok(pixels)
}
