//! A pre-flight walk over a DICOM file's elements, in step with how dicom-rs will parse them,
//! that bounds what dicom-rs may be asked to do by the bytes present.
//!
//! dicom-rs allocates a value's claimed length before reading it, so a 600-byte file whose
//! lengths were corrupted could make it allocate gigabytes. The walk costs one pass over the
//! element headers (values are skipped, not read; each step moves on 8 bytes at least, so its
//! work is linear in the file's size) and refuses any element claiming more bytes than the file
//! has left, and nesting deeper than [`MAX_DEPTH`]. It also plans what dicom-rs is given to
//! read ([`Plan`]):
//! * an element of VR UN and undefined length in an explicit-VR data set holds an
//!   implicit-VR sequence (PS3.5 6.2.2); dicom-rs parses it as explicit VR and reads item
//!   headers as 3.7 GB lengths (pydicom's `UN_sequence.dcm`, 674 bytes). The walk follows it as
//!   implicit VR to its delimiter and hides it from dicom-rs (voxcast reads nothing private);
//! * a data set whose meta header says explicit VR but whose elements are implicit (or the
//!   reverse) is given to dicom-rs with the transfer syntax it really has, as pydicom does;
//! * zero padding after the last element is cut off;
//! * the pixel data's place and size, so that the reader can check what the header claims
//!   (frames × rows × columns) before it allocates or decodes, and read native pixel data
//!   straight from the file.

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
const PIXEL_DATA: (u16, u16) = (0x7FE0, 0x0010);
const SERIES_INSTANCE_UID: (u16, u16) = (0x0020, 0x000E);
/// The most sequences and items open at once. Real files nest a few levels (structured
/// reports some tens); dicom-rs builds nested objects recursively, so a file of a million
/// nested empty sequences would overflow its stack.
pub(crate) const MAX_DEPTH: usize = 128;

/// Implicit VR little endian, the transfer syntax of a data set found implicit.
pub(crate) const IMPLICIT_LE: &str = "1.2.840.10008.1.2";
/// Explicit VR little endian.
pub(crate) const EXPLICIT_LE: &str = "1.2.840.10008.1.2.1";
const EXPLICIT_BE: &str = "1.2.840.10008.1.2.2";
const DEFLATED: &str = "1.2.840.10008.1.2.1.99";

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

/// The pixel data a file really holds (its top-level PixelData element).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Pixels {
    /// Encapsulated (compressed fragments) rather than native.
    pub encapsulated: bool,
    /// Native: the value's length. Encapsulated: the fragments' bytes (no offset table).
    pub bytes: u64,
    /// Encapsulated: the number of fragments after the basic offset table.
    pub fragments: u64,
    /// Native: where the value starts in the file (`None` in a deflated data set).
    pub offset: Option<usize>,
    /// Native: VR OW (16-bit words, swapped as words in big endian) rather than OB.
    pub words: bool,
}

/// What dicom-rs is to read of a file, and what the walk found.
#[derive(Debug, Default, PartialEq, Eq)]
pub(crate) struct Plan {
    /// The top-level pixel data, if any.
    pub pixels: Option<Pixels>,
    /// Where the data set starts (after the file meta group).
    pub data_start: usize,
    /// Where dicom-rs stops reading (before trailing zero padding).
    pub data_end: usize,
    /// Ranges of the data set hidden from dicom-rs (undefined-length UN elements).
    pub hidden: Vec<(usize, usize)>,
    /// The transfer syntax the meta header declares.
    pub declared_ts: String,
    /// The transfer syntax the data set really has, where it differs from the declared one
    /// (explicit and implicit VR mixed up): dicom-rs is given a meta header saying it.
    pub actual_ts: Option<&'static str>,
    /// Explicit VR big endian.
    pub big_endian: bool,
    /// A deflated data set (the walk saw it inflated; dicom-rs reads the file as it is).
    pub deflated: bool,
    /// Things the reader should warn about, one line each.
    pub notes: Vec<String>,
    /// SeriesInstanceUID, when the walk saw it at the top level.
    pub series: Option<String>,
}

/// What the walk found.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Scan {
    /// No DICM magic: not a DICOM file (dicom-rs would not open it either).
    NotDicom,
    /// Every element fits in the file.
    Walked(Plan),
}

fn lie(path: &Path, tag: (u16, u16), len: u64, left: usize) -> Error {
    Error::file(
        path,
        format!(
            "DICOM element ({:04X},{:04X}) claims {len} bytes, only {left} follow (corrupt or hostile file)",
            tag.0, tag.1
        ),
    )
}

/// Walks the file meta group and the data set; `Err` names the element whose length lies.
/// `series` gets the SeriesInstanceUID as soon as the walk passes it (also when it fails
/// later), so that a skipped file can be named in its series' warning.
pub(crate) fn check(b: &[u8], path: &Path, series: &mut Option<String>) -> Result<Scan> {
    let mut p = if b.len() >= 132 && &b[128..132] == b"DICM" {
        132
    } else if b.starts_with(b"DICM") {
        4
    } else {
        return Ok(Scan::NotDicom);
    };
    let u16le = |p: usize| u16::from_le_bytes([b[p], b[p + 1]]);
    let u32le = |p: usize| u32::from_le_bytes([b[p], b[p + 1], b[p + 2], b[p + 3]]);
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
            return Err(lie(path, (0x0002, 0x0000), gl, b.len() - (p + 12)));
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
            return Err(lie(path, tag, len, b.len().saturating_sub(start)));
        }
        if tag == (0x0002, 0x0010) {
            ts = String::from_utf8_lossy(&b[start..start + len as usize])
                .trim_end_matches(['\0', ' '])
                .to_string();
        }
        p = start + len as usize;
        read += hdr as u64 + len;
    }
    let mut plan = Plan {
        data_start: p,
        data_end: b.len(),
        declared_ts: ts.clone(),
        ..Plan::default()
    };
    if ts == DEFLATED {
        // walk the inflated data set (bounded: deflate expands ≤ ~1032:1); dicom-rs inflates
        // the file itself, so nothing can be hidden from it
        let mut inflated = Vec::new();
        let limit = (b.len() - p) as u64 * 1100 + 4096;
        let mut z = std::io::Read::take(flate2::read::DeflateDecoder::new(&b[p..]), limit);
        std::io::Read::read_to_end(&mut z, &mut inflated)
            .map_err(|e| Error::file(path, format!("DICOM deflated data set: {e}")))?;
        let mut inner = Plan::default();
        walk(&inflated, 0, true, false, path, &mut inner, series)?;
        if !inner.hidden.is_empty() {
            let (s, _) = inner.hidden[0];
            return Err(Error::file(
                path,
                format!("DICOM deflated data set: an element of VR UN and undefined length at byte {s} of the inflated data, which voxcast's DICOM parser would misread; re-encode the file uncompressed (e.g. dcmconv +te)"),
            ));
        }
        plan.pixels = inner.pixels.map(|px| Pixels { offset: None, ..px });
        plan.deflated = true;
        plan.notes = inner.notes;
        plan.series = series.clone();
        return Ok(Scan::Walked(plan));
    }
    let big = ts == EXPLICIT_BE;
    plan.big_endian = big;
    let mut implicit = ts == IMPLICIT_LE;
    // explicit and implicit VR mixed up (pydicom warns and reads what is there): the first
    // element's VR bytes say which it is
    if !big && p + 8 <= b.len() {
        let vr = [b[p + 4], b[p + 5]];
        let looks_explicit = vr.iter().all(u8::is_ascii_uppercase);
        let implicit_len = u32le(p + 4);
        let fits_implicit = implicit_len == UNDEFINED || implicit_len as usize <= b.len() - (p + 8);
        if !implicit && !looks_explicit && fits_implicit {
            implicit = true;
            plan.actual_ts = Some(IMPLICIT_LE);
            plan.notes.push(format!(
                "the data set is implicit VR although the transfer syntax {ts} says explicit: read as implicit VR"
            ));
        } else if implicit && (LONG.contains(&&vr) || SHORT.contains(&&vr)) && !fits_implicit {
            implicit = false;
            plan.actual_ts = Some(EXPLICIT_LE);
            plan.notes.push(
                "the data set is explicit VR although the transfer syntax says implicit: read as explicit VR"
                    .to_string(),
            );
        }
    }
    walk(b, p, !implicit, big, path, &mut plan, series)?;
    plan.series = series.clone();
    Ok(Scan::Walked(plan))
}

/// A sequence, an item or encapsulated pixel data open at some point of the walk.
struct Level {
    /// A sequence (or pixel data fragments) rather than an item.
    seq: bool,
    /// Encapsulated pixel data: its items are fragments, not data sets.
    fragments: bool,
    /// Where a defined-length sequence or item ends.
    end: Option<usize>,
    /// Its elements are implicit VR (inside a hidden UN element).
    implicit: bool,
    /// A hidden UN element starting there (its end is where this level closes).
    hide_from: Option<usize>,
}

/// Walks data set elements from `p` to the end of `b`, filling `plan`.
fn walk(
    b: &[u8],
    mut p: usize,
    explicit: bool,
    big: bool,
    path: &Path,
    plan: &mut Plan,
    series: &mut Option<String>,
) -> Result<()> {
    // inside a hidden UN element the data are implicit VR little endian, whatever the file's
    // byte order (PS3.5 6.2.2)
    let r16 = |p: usize, big: bool| {
        if big {
            u16::from_be_bytes([b[p], b[p + 1]])
        } else {
            u16::from_le_bytes([b[p], b[p + 1]])
        }
    };
    let r32 = |p: usize, big: bool| {
        if big {
            u32::from_be_bytes([b[p], b[p + 1], b[p + 2], b[p + 3]])
        } else {
            u32::from_le_bytes([b[p], b[p + 1], b[p + 2], b[p + 3]])
        }
    };
    // everything from here on is zero: padding, when at the top level
    let zeros_from = b.iter().rposition(|&x| x != 0).map_or(0, |i| i + 1);
    let mut stack: Vec<Level> = Vec::new();
    let mut offset_table_seen = false;
    // closes `level` at `p`: a hidden element ends here
    let close = |level: Level, p: usize, hidden: &mut Vec<(usize, usize)>| {
        if let Some(s) = level.hide_from {
            hidden.push((s, p));
        }
    };
    loop {
        // defined-length sequences and items end where their length says
        while let Some(l) = stack.last() {
            match l.end {
                Some(e) if e <= p => {
                    let l = stack.pop().expect("a level");
                    close(l, p, &mut plan.hidden);
                }
                _ => break,
            }
        }
        if stack.is_empty() && p >= zeros_from {
            if p < b.len() {
                plan.data_end = p;
                plan.notes
                    .push("zero padding after the last element ignored".to_string());
            }
            break;
        }
        if p + 8 > b.len() {
            if stack.is_empty() {
                // a few stray bytes at the end: no element; dicom-rs is not shown them
                plan.data_end = p;
            }
            break;
        }
        if stack.len() > MAX_DEPTH {
            return Err(Error::file(
                path,
                format!("DICOM: sequences nested more than {MAX_DEPTH} levels deep at byte {p} (corrupt or hostile file)"),
            ));
        }
        let top_implicit = stack.last().is_some_and(|l| l.implicit);
        let in_fragments = stack.last().is_some_and(|l| l.fragments);
        let be = big && !top_implicit;
        let tag = (r16(p, be), r16(p + 2, be));
        if tag.0 == 0xFFFE {
            let len = r32(p + 4, be);
            // delimiters have no value (PS3.5 7.5); dicom-rs reads one inside an item (where
            // it takes a sequence delimiter for a plain element) and allocates its length
            // first: a fuzzed 351-byte file had it allocate 4 GB
            if tag.1 != 0xE000 && len != 0 {
                return Err(Error::file(
                    path,
                    format!(
                        "DICOM: ({:04X},{:04X}) at byte {p} with a length of {len} (a delimiter has none: corrupt or hostile file)",
                        tag.0, tag.1
                    ),
                ));
            }
            p += 8;
            match tag.1 {
                0xE000 if in_fragments => {
                    if len == UNDEFINED {
                        return Err(Error::file(
                            path,
                            format!("DICOM PixelData: a fragment of undefined length at byte {} (corrupt file)", p - 8),
                        ));
                    }
                    if len as usize > b.len() - p {
                        return Err(lie(path, tag, len as u64, b.len() - p));
                    }
                    p += len as usize;
                    // the first item is the basic offset table
                    if let Some(px) = plan.pixels.as_mut().filter(|_| stack.len() == 1) {
                        if offset_table_seen {
                            px.fragments += 1;
                            px.bytes += len as u64;
                        }
                        offset_table_seen = true;
                    }
                }
                0xE000 => {
                    if len != UNDEFINED && len as usize > b.len() - p {
                        return Err(lie(path, tag, len as u64, b.len() - p));
                    }
                    if top_implicit && len != UNDEFINED {
                        p += len as usize; // inside a hidden element: nothing to look at
                    } else {
                        stack.push(Level {
                            seq: false,
                            fragments: false,
                            end: (len != UNDEFINED).then(|| p + len as usize),
                            implicit: top_implicit,
                            hide_from: None,
                        });
                    }
                }
                0xE00D => {
                    if stack.iter().any(|l| !l.seq) {
                        while let Some(l) = stack.pop() {
                            let item = !l.seq;
                            close(l, p, &mut plan.hidden);
                            if item {
                                break;
                            }
                        }
                    }
                }
                0xE0DD => {
                    if stack.iter().any(|l| l.seq) {
                        while let Some(l) = stack.pop() {
                            let seq = l.seq;
                            close(l, p, &mut plan.hidden);
                            if seq {
                                break;
                            }
                        }
                    }
                }
                _ => {}
            }
            continue;
        }
        if in_fragments {
            return Err(Error::file(
                path,
                format!(
                    "DICOM PixelData: element ({:04X},{:04X}) among the fragments at byte {p} (corrupt file)",
                    tag.0, tag.1
                ),
            ));
        }
        let element_start = p;
        let explicit_here = explicit && !top_implicit;
        let (vr, len, hdr) = if explicit_here {
            let vr = [b[p + 4], b[p + 5]];
            if SHORT.contains(&&vr) {
                (Some(vr), r16(p + 6, be) as u32, 8)
            } else if p + 12 <= b.len() {
                // long VRs, and unknown ones, which dicom-rs also reads with a 4-byte length
                (Some(vr), r32(p + 8, be), 12)
            } else {
                return Err(lie(path, tag, 0, b.len() - p));
            }
        } else {
            (None, r32(p + 4, be), 8)
        };
        p += hdr;
        if len == UNDEFINED {
            if tag == PIXEL_DATA && !top_implicit {
                // as dicom-rs: undefined length is encapsulated pixel data for PixelData
                if stack.is_empty() {
                    plan.pixels = Some(Pixels {
                        encapsulated: true,
                        ..Pixels::default()
                    });
                    offset_table_seen = false;
                }
                stack.push(Level {
                    seq: true,
                    fragments: true,
                    end: None,
                    implicit: false,
                    hide_from: None,
                });
            } else if vr.is_some_and(|v| &v == b"UN") {
                // an implicit-VR sequence inside explicit data (PS3.5 6.2.2), which
                // dicom-rs would parse as explicit VR: walked as implicit, hidden from it
                stack.push(Level {
                    seq: true,
                    fragments: false,
                    end: None,
                    implicit: true,
                    hide_from: Some(element_start),
                });
            } else {
                // and a sequence for any other element, whatever its VR
                stack.push(Level {
                    seq: true,
                    fragments: false,
                    end: None,
                    implicit: top_implicit,
                    hide_from: None,
                });
            }
            continue;
        }
        if len as usize > b.len() - p {
            return Err(lie(path, tag, len as u64, b.len() - p));
        }
        if top_implicit {
            p += len as usize; // inside a hidden element: dicom-rs reads none of it
            continue;
        }
        // the VR dicom-rs will read it with
        let read_vr = vr.unwrap_or_else(|| implicit_vr(tag));
        if &read_vr == b"SQ" {
            // a defined-length sequence: walk into its items
            stack.push(Level {
                seq: true,
                fragments: false,
                end: Some(p + len as usize),
                implicit: false,
                hide_from: None,
            });
            continue;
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
        if stack.is_empty() {
            if tag == PIXEL_DATA {
                plan.pixels = Some(Pixels {
                    encapsulated: false,
                    bytes: len as u64,
                    fragments: 0,
                    offset: Some(p),
                    words: &read_vr == b"OW",
                });
            } else if tag == SERIES_INSTANCE_UID && len <= 64 {
                *series = Some(
                    String::from_utf8_lossy(&b[p..p + len as usize])
                        .trim_end_matches(['\0', ' '])
                        .to_string(),
                );
            }
        }
        p += len as usize;
    }
    // an element hidden from dicom-rs that the file ends inside
    while let Some(l) = stack.pop() {
        close(l, b.len(), &mut plan.hidden);
    }
    plan.hidden.sort_unstable();
    if !plan.hidden.is_empty() {
        plan.notes.push(
            "elements of VR UN and undefined length (sequences in implicit VR) skipped".to_string(),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An explicit VR little endian file: preamble, meta group with transfer syntax `ts`, then
    /// `data`.
    pub(crate) fn file(ts: &str, data: &[u8]) -> Vec<u8> {
        let mut uid = ts.as_bytes().to_vec();
        if uid.len() % 2 == 1 {
            uid.push(0);
        }
        let mut meta = Vec::new();
        meta.extend_from_slice(&[2, 0, 0x10, 0, b'U', b'I']);
        meta.extend_from_slice(&(uid.len() as u16).to_le_bytes());
        meta.extend_from_slice(&uid);
        let mut b = vec![0u8; 128];
        b.extend_from_slice(b"DICM");
        b.extend_from_slice(&[2, 0, 0, 0, b'U', b'L', 4, 0]);
        b.extend_from_slice(&(meta.len() as u32).to_le_bytes());
        b.extend_from_slice(&meta);
        b.extend_from_slice(data);
        b
    }

    fn plan(b: &[u8]) -> Result<Plan> {
        let mut s = None;
        match check(b, Path::new("t.dcm"), &mut s)? {
            Scan::Walked(p) => Ok(p),
            Scan::NotDicom => panic!("not DICOM"),
        }
    }

    /// pydicom's UN_sequence.dcm in shape: a private element of VR UN and undefined length
    /// whose items hold implicit-VR sequences of undefined length.
    fn un_sequence() -> Vec<u8> {
        let mut d = Vec::new();
        d.extend_from_slice(&[
            0x53, 0x44, 0x0C, 0x10, b'U', b'N', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF,
        ]);
        for _ in 0..2 {
            d.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]); // item
            d.extend_from_slice(&[0x08, 0x00, 0x15, 0x11, 0xFF, 0xFF, 0xFF, 0xFF]);
            // SQ
        }
        d.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]);
        d.extend_from_slice(&[0x08, 0x00, 0x50, 0x11, 4, 0, 0, 0, b'1', b'.', b'2', 0]);
        for _ in 0..3 {
            d.extend_from_slice(&[0xFE, 0xFF, 0x0D, 0xE0, 0, 0, 0, 0]);
            d.extend_from_slice(&[0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
        }
        d
    }

    #[test]
    fn an_undefined_length_un_element_is_walked_as_implicit_and_hidden() {
        let un = un_sequence();
        let mut data = un.clone();
        // then an ordinary element that dicom-rs must still see
        data.extend_from_slice(&[
            0x20, 0x00, 0x0E, 0x00, b'U', b'I', 4, 0, b'1', b'.', b'5', 0,
        ]);
        let b = file(EXPLICIT_LE, &data);
        let p = plan(&b).unwrap();
        let start = b.len() - data.len();
        assert_eq!(p.hidden, vec![(start, start + un.len())]);
        assert_eq!(p.series.as_deref(), Some("1.5"));
        assert_eq!(p.data_end, b.len());
        // cut short inside the UN element: hidden to the end
        let b = file(EXPLICIT_LE, &un[..un.len() - 24]);
        let p = plan(&b).unwrap();
        assert_eq!(p.hidden, vec![(start, b.len())]);
    }

    #[test]
    fn nesting_is_bounded() {
        let mut d = Vec::new();
        for _ in 0..MAX_DEPTH {
            d.extend_from_slice(&[
                0x08, 0x00, 0x15, 0x11, b'S', b'Q', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF,
            ]);
            d.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]);
        }
        let e = plan(&file(EXPLICIT_LE, &d)).unwrap_err().to_string();
        assert!(e.contains("nested more than 128 levels"), "{e}");
        // half as deep walks
        let half = &d[..d.len() / 2];
        assert!(plan(&file(EXPLICIT_LE, half)).is_ok());
    }

    #[test]
    fn trailing_zeros_are_cut_and_implicit_data_is_found() {
        let el = [
            0x20, 0x00, 0x0E, 0x00, b'U', b'I', 4, 0, b'1', b'.', b'5', 0,
        ];
        let mut d = el.to_vec();
        d.extend_from_slice(&[0u8; 100]);
        let b = file(EXPLICIT_LE, &d);
        let p = plan(&b).unwrap();
        assert_eq!(p.data_end, b.len() - 100);
        assert!(p.notes[0].contains("zero padding"), "{:?}", p.notes);
        // the same element in implicit VR, under a meta header saying explicit
        let imp = [0x20, 0x00, 0x0E, 0x00, 4, 0, 0, 0, b'1', b'.', b'5', 0];
        let p = plan(&file(EXPLICIT_LE, &imp)).unwrap();
        assert_eq!(p.actual_ts, Some(IMPLICIT_LE));
        assert_eq!(p.series.as_deref(), Some("1.5"));
        // and explicit data under a meta header saying implicit
        let p = plan(&file(IMPLICIT_LE, &el)).unwrap();
        assert_eq!(p.actual_ts, Some(EXPLICIT_LE));
        assert_eq!(p.series.as_deref(), Some("1.5"));
        let p = plan(&file(EXPLICIT_LE, &el)).unwrap();
        assert_eq!(p.actual_ts, None);
    }
}
