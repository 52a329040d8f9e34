//! What the first bytes of a file look like, for messages about files that are not of the
//! format their name says (a text file named `.nii`, a gzip file without `.gz`, a MINC file):
//! the reader says "not a NIfTI file" first, then what the file seems to be.

use std::path::Path;

use voxcast::Error;

/// The error for a file that is plainly not of the format its reader was chosen for: "not a
/// `what` file" first, then `detail` (what is wrong), then what `head` (its first bytes)
/// looks like.
pub(crate) fn not_format(path: &Path, what: &str, detail: &str, head: &[u8]) -> Error {
    let seems = describe(head)
        .map(|w| format!("; it looks like {w}"))
        .unwrap_or_default();
    Error::file(path, format!("not a {what} file ({detail}){seems}"))
}

/// A few words on what `head` (the file's first bytes) is, when it is recognisable.
pub(crate) fn describe(head: &[u8]) -> Option<String> {
    let starts = |m: &[u8]| head.starts_with(m);
    let known = if starts(b"\x1f\x8b") {
        "gzip-compressed data (of compressed files voxcast opens .nii.gz itself; gunzip \
         others first)"
    } else if starts(b"BZh") {
        "bzip2-compressed data (decompress it first)"
    } else if starts(b"PK\x03\x04") {
        "a ZIP archive (unpack it first)"
    } else if starts(b"\x28\xb5\x2f\xfd") {
        "zstd-compressed data (decompress it first)"
    } else if head.len() >= 132 && &head[128..132] == b"DICM" {
        "a DICOM file"
    } else if starts(b"NRRD") {
        "a NRRD file"
    } else if starts(b"\x93NUMPY") {
        "a NumPy .npy file"
    } else if starts(b"II*\0") || starts(b"MM\0*") || starts(b"II+\0") || starts(b"MM\0+") {
        "a TIFF file"
    } else if starts(b"\x89PNG") {
        "a PNG image"
    } else if starts(b"\x89HDF") {
        "an HDF5 file (MINC 2 is HDF5; voxcast does not read it)"
    } else if starts(b"CDF\x01") || starts(b"CDF\x02") {
        "a NetCDF file (MINC 1 is NetCDF; voxcast does not read it)"
    } else if starts(b"# vtk DataFile") {
        "a legacy VTK file"
    } else if starts(b"<?xml") || starts(b"<VTKFile") {
        "an XML file"
    } else if head.len() >= 212 && &head[208..212] == b"MAP " {
        "an MRC/CCP4 map"
    } else {
        return text(head).map(|t| format!("text (\"{t}\")"));
    };
    Some(known.to_string())
}

/// The first words of `head` when it is printable text (UTF-8, no control characters but
/// white space), else None.
fn text(head: &[u8]) -> Option<String> {
    if head.is_empty() {
        return None;
    }
    // a multi-byte character cut at the end of the head is still text
    let s = match std::str::from_utf8(head) {
        Ok(s) => s,
        Err(e) if e.error_len().is_none() => std::str::from_utf8(&head[..e.valid_up_to()]).ok()?,
        Err(_) => return None,
    };
    if s.chars()
        .any(|c| c.is_control() && !matches!(c, '\n' | '\r' | '\t'))
    {
        return None;
    }
    let words: String = s.split_whitespace().collect::<Vec<_>>().join(" ");
    let mut t: String = words.chars().take(40).collect();
    if words.chars().count() > 40 {
        t.push('…');
    }
    Some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tells_text_compressed_and_other_formats() {
        assert_eq!(
            describe(b"test file\nsecond line").as_deref(),
            Some("text (\"test file second line\")")
        );
        assert!(describe(b"\x1f\x8b\x08\0").unwrap().starts_with("gzip"));
        assert!(describe(b"\x89HDF\r\n").unwrap().contains("MINC 2"));
        assert_eq!(describe(&[0, 1, 2, 3, 200, 17]), None);
        assert_eq!(describe(b""), None);
        let long = "word ".repeat(20);
        assert!(describe(long.as_bytes()).unwrap().ends_with("…\")"));
    }
}
