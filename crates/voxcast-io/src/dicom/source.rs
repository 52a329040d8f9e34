//! What dicom-rs is given to parse: a file's bytes as the pre-flight walk planned them
//! ([`scan::Plan`]) — elements it would misread hidden, trailing padding cut, and a meta
//! header naming the transfer syntax the data set really has — read in place from a memory
//! map (no copy of the file).

use std::io::Read;
use std::path::Path;

use dicom_object::file::ReadPreamble;
use dicom_object::{FileDicomObject, InMemDicomObject, OpenFileOptions};

use super::scan::{self, Plan};

/// The pieces of a file in order, read one after the other.
struct Pieces<'a> {
    parts: Vec<&'a [u8]>,
    at: usize,
}

impl Read for Pieces<'_> {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        while let Some(part) = self.parts.get_mut(self.at) {
            if part.is_empty() {
                self.at += 1;
                continue;
            }
            let n = part.len().min(out.len());
            out[..n].copy_from_slice(&part[..n]);
            *part = &part[n..];
            return Ok(n);
        }
        Ok(0)
    }
}

/// The file meta group of `b` (explicit VR little endian, from `start` to `end`) with its
/// transfer syntax replaced by `ts` and its group length recomputed, after "DICM".
fn meta_with(b: &[u8], start: usize, end: usize, ts: &str) -> Vec<u8> {
    let mut elements: Vec<((u16, u16), Vec<u8>)> = Vec::new();
    let mut p = start;
    while p + 8 <= end {
        let tag = (
            u16::from_le_bytes([b[p], b[p + 1]]),
            u16::from_le_bytes([b[p + 2], b[p + 3]]),
        );
        let short = matches!(
            &[b[p + 4], b[p + 5]],
            b"AE"
                | b"AS"
                | b"AT"
                | b"CS"
                | b"DA"
                | b"DS"
                | b"DT"
                | b"FL"
                | b"FD"
                | b"IS"
                | b"LO"
                | b"LT"
                | b"PN"
                | b"SH"
                | b"SL"
                | b"SS"
                | b"ST"
                | b"TM"
                | b"UI"
                | b"UL"
                | b"US"
        );
        let (len, hdr) = if short {
            (u16::from_le_bytes([b[p + 6], b[p + 7]]) as usize, 8)
        } else if p + 12 <= end {
            (
                u32::from_le_bytes([b[p + 8], b[p + 9], b[p + 10], b[p + 11]]) as usize,
                12,
            )
        } else {
            break;
        };
        // the walk checked every length against the file
        let stop = (p + hdr + len).min(end);
        if tag != (0x0002, 0x0000) && tag != (0x0002, 0x0010) {
            elements.push((tag, b[p..stop].to_vec()));
        }
        p = stop;
    }
    let mut uid = ts.as_bytes().to_vec();
    if uid.len() % 2 == 1 {
        uid.push(0);
    }
    let mut tse = vec![0x02, 0x00, 0x10, 0x00, b'U', b'I'];
    tse.extend_from_slice(&(uid.len() as u16).to_le_bytes());
    tse.extend_from_slice(&uid);
    elements.push(((0x0002, 0x0010), tse));
    elements.sort_by_key(|e| e.0);
    let body: Vec<u8> = elements.into_iter().flat_map(|e| e.1).collect();
    let mut out = b"DICM".to_vec();
    out.extend_from_slice(&[0x02, 0x00, 0x00, 0x00, b'U', b'L', 4, 0]);
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend_from_slice(&body);
    out
}

/// Parses the file at `path` (its bytes `b`) with dicom-rs as `plan` says, up to the element
/// `until` (exclusive) or whole. A panic in dicom-rs (third-party code on hostile bytes)
/// becomes an error.
pub(crate) fn open(
    b: &[u8],
    path: &Path,
    plan: &Plan,
    until: Option<dicom_object::Tag>,
) -> Result<FileDicomObject<InMemDicomObject>, String> {
    let options = || {
        let o = OpenFileOptions::new();
        match until {
            Some(t) => o.read_until(t),
            None => o,
        }
    };
    let opened = std::panic::catch_unwind(|| {
        if plan.deflated {
            // dicom-rs inflates it; the walk found nothing to hide
            return options().open_file(path);
        }
        let preamble = b.len() >= 132 && &b[128..132] == b"DICM";
        let meta_start = if preamble { 132 } else { 4 };
        let meta;
        let mut parts: Vec<&[u8]> = Vec::new();
        match plan.actual_ts {
            Some(ts) => {
                meta = meta_with(b, meta_start, plan.data_start, ts);
                parts.push(&meta);
            }
            None => parts.push(&b[if preamble { 128 } else { 0 }..plan.data_start]),
        }
        let mut p = plan.data_start;
        for &(s, e) in &plan.hidden {
            parts.push(&b[p..s.max(p)]);
            p = e.max(p);
        }
        if p < plan.data_end {
            parts.push(&b[p..plan.data_end]);
        }
        options()
            .read_preamble(ReadPreamble::Never)
            .from_reader(Pieces { parts, at: 0 })
    });
    match opened {
        Ok(Ok(o)) => Ok(o),
        Ok(Err(e)) => Err(format!("DICOM: {e}")),
        Err(_) => Err("DICOM: corrupt file (the parser failed)".into()),
    }
}

/// The transfer syntax whose codec decodes the pixel data: the declared one (a data set
/// found implicit VR keeps its compression).
pub(crate) fn codec_ts(plan: &Plan) -> &str {
    if plan.declared_ts.is_empty() {
        scan::IMPLICIT_LE
    } else {
        &plan.declared_ts
    }
}
