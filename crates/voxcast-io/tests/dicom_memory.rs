//! No DICOM input may cost memory or time out of proportion to its size: small files shaped
//! like pydicom's `UN_sequence.dcm` (674 bytes, a private sequence of VR UN and undefined
//! length, that once drove the reader to 3.6 GB and 5–8 s), and their relatives (nested
//! undefined-length items, deep nesting, a megabyte of tiny elements). Every allocation of
//! the process is counted (a counting global allocator), so the bound is exact whatever the
//! operating system does with untouched pages; the tests of this file run one at a time.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use common::{dicom_el, dicom_raw, dicom_raw_image, Enc, RawImage};
use voxcast_io::{read_as, Format, ReadOptions, VolumeFile};

struct Counting;
static NOW: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn grew(by: usize) {
    let n = NOW.fetch_add(by, Ordering::SeqCst) + by;
    PEAK.fetch_max(n, Ordering::SeqCst);
}

// SAFETY: forwards to the system allocator, counting sizes
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            grew(l.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(l) };
        if !p.is_null() {
            grew(l.size());
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        NOW.fetch_sub(l.size(), Ordering::SeqCst);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, size: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, l, size) };
        if !q.is_null() {
            NOW.fetch_sub(l.size(), Ordering::SeqCst);
            grew(size);
        }
        q
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

const EXPLICIT_LE: &str = "1.2.840.10008.1.2.1";
const JPEG_LOSSLESS: &str = "1.2.840.10008.1.2.4.70";

/// Reads `bytes` as one DICOM file; the result, the most bytes allocated at once above what
/// was allocated before, and the time taken.
fn measured(tag: &str, bytes: &[u8]) -> (Result<VolumeFile, String>, usize, Duration) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let d = common::tmpdir(tag);
    let p = d.join(format!("{tag}.dcm"));
    std::fs::write(&p, bytes).unwrap();
    // VOXCAST_WRITE_REGRESSIONS=1 (re)writes the small ones into tests/regressions/ (which
    // seed the fuzz corpus)
    if std::env::var_os("VOXCAST_WRITE_REGRESSIONS").is_some() && bytes.len() < 16 << 10 {
        let r = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/regressions")
            .join(format!("dicom-{tag}.dcm"));
        std::fs::write(r, bytes).unwrap();
    }
    let base = NOW.load(Ordering::SeqCst);
    PEAK.store(base, Ordering::SeqCst);
    let t = Instant::now();
    let r = read_as(&p, Format::Dicom, &ReadOptions::default()).map_err(|e| e.to_string());
    let took = t.elapsed();
    let peak = PEAK.load(Ordering::SeqCst).saturating_sub(base);
    (r, peak, took)
}

/// Asserts the cost of reading `bytes` is in proportion to its size: at most 1 MiB plus 64
/// bytes per byte of the file (the exact check), and 3 s of wall time (each takes
/// milliseconds; the margin is for a loaded 2-core machine: the old reader took 5–8 s).
fn in_proportion(tag: &str, bytes: &[u8]) -> Result<VolumeFile, String> {
    let (r, peak, took) = measured(tag, bytes);
    let bound = (1 << 20) + 64 * bytes.len();
    assert!(
        peak <= bound,
        "{tag}: {} bytes allocated at once for a file of {} bytes (bound {bound}): {:?}",
        peak,
        bytes.len(),
        r.as_ref().map(|f| f.volume.grid().dims)
    );
    assert!(took < Duration::from_secs(3), "{tag}: {took:?}");
    r
}

/// A private element of VR UN and undefined length holding, as implicit VR, `depth` nested
/// sequences of undefined length (each in an item of undefined length), then an element.
fn un_sequence(depth: usize) -> Vec<u8> {
    let mut d = dicom_el(Enc::ExplicitLe, (0x4453, 0x100C), b"UN", None);
    for k in 0..depth {
        d.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]);
        // an implicit sequence: tag, undefined length (explicit VR would read "ff ff" as a
        // VR and the item header after it as a 3.7 GB length)
        let t: u16 = if k % 2 == 0 { 0x1115 } else { 0x1199 };
        d.extend_from_slice(&[0x08, 0x00]);
        d.extend_from_slice(&t.to_le_bytes());
        d.extend_from_slice(&[0xFF, 0xFF, 0xFF, 0xFF]);
    }
    d.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]);
    d.extend(dicom_el(
        Enc::ImplicitLe,
        (0x0008, 0x1150),
        b"UI",
        Some(b"1.2.840.10008.5.1.4.1.1.2\0"),
    ));
    for _ in 0..=depth {
        d.extend_from_slice(&[0xFE, 0xFF, 0x0D, 0xE0, 0, 0, 0, 0]);
        d.extend_from_slice(&[0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
    }
    d
}

/// A 2×3 16-bit image after `extra`.
fn image_after(extra: Vec<u8>) -> Vec<u8> {
    let vals: Vec<u8> = (0..6u16).flat_map(|v| (1000 + v).to_le_bytes()).collect();
    dicom_raw(
        EXPLICIT_LE,
        &dicom_raw_image(&RawImage {
            rows: 2,
            cols: 3,
            extra,
            pixels: Some(vals),
            ..RawImage::default()
        }),
    )
}

fn values(f: &VolumeFile) -> Vec<f32> {
    let d = f.volume.data();
    (0..d.len()).map(|i| d.get_f32(i)).collect()
}

#[test]
fn a_private_un_sequence_of_undefined_length_costs_nothing() {
    // pydicom's UN_sequence.dcm in shape: the meta group, then only the private UN element
    let b = dicom_raw(JPEG_LOSSLESS, &un_sequence(2));
    assert!(b.len() < 700, "{}", b.len());
    let e = in_proportion("un-sequence", &b).unwrap_err();
    assert!(e.contains("Rows: missing (not an image)"), "{e}");
    // the same element before an image: the image reads, the element is skipped (warned)
    let f = in_proportion("un-sequence-then-image", &image_after(un_sequence(2))).unwrap();
    assert_eq!(values(&f), [1000., 1001., 1002., 1003., 1004., 1005.]);
    assert!(
        f.warnings
            .iter()
            .any(|w| w.contains("VR UN and undefined length")),
        "{:?}",
        f.warnings
    );
}

#[test]
fn a_un_element_of_defined_length_hiding_a_sequence_is_bytes() {
    // its items (implicit VR, with a 3.7 GB-looking word inside) are never parsed
    let mut inner = un_sequence(3);
    inner.drain(..12);
    let extra = dicom_el(Enc::ExplicitLe, (0x0009, 0x1010), b"UN", Some(&inner));
    let f = in_proportion("un-defined-length", &image_after(extra)).unwrap();
    assert_eq!(values(&f)[4], 1004.0);
}

#[test]
fn nested_undefined_length_items_inside_un() {
    let f = in_proportion("un-nested-40", &image_after(un_sequence(40))).unwrap();
    assert_eq!(values(&f)[5], 1005.0);
    let e = in_proportion("un-nested-100", &image_after(un_sequence(100))).unwrap_err();
    assert!(e.contains("nested more than 128 levels"), "{e}");
    // cut short inside the UN element: hidden to the end, no image
    let mut b = dicom_raw(EXPLICIT_LE, &un_sequence(30));
    b.truncate(b.len() - 100);
    let e = in_proportion("un-cut-short", &b).unwrap_err();
    assert!(e.contains("Rows: missing"), "{e}");
    // an element inside the UN element whose length runs past the end
    let mut d = dicom_el(Enc::ExplicitLe, (0x0009, 0x1010), b"UN", None);
    d.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]);
    d.extend_from_slice(&[0x09, 0x00, 0x20, 0x10, 0xF0, 0xFF, 0xFF, 0x7F, 1, 2]);
    let e = in_proportion("un-lying-inside", &dicom_raw(EXPLICIT_LE, &d)).unwrap_err();
    assert!(e.contains("(0009,1020) claims 2147483632 bytes"), "{e}");
}

/// `depth` explicit sequences of undefined length, each in an item.
fn nested_sq(depth: usize) -> Vec<u8> {
    let mut d = Vec::new();
    for _ in 0..depth {
        d.extend(dicom_el(Enc::ExplicitLe, (0x0040, 0xA730), b"SQ", None));
        d.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]);
    }
    d.extend(dicom_el(
        Enc::ExplicitLe,
        (0x0040, 0xA010),
        b"CS",
        Some(b"CONTAINS"),
    ));
    for _ in 0..depth {
        d.extend_from_slice(&[0xFE, 0xFF, 0x0D, 0xE0, 0, 0, 0, 0]);
        d.extend_from_slice(&[0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
    }
    d
}

#[test]
fn deep_nesting_is_bounded_before_the_parser_recurses() {
    // 60 levels (120 sequences and items open) parse (on a rayon thread's stack) and the
    // image after them reads
    let f = in_proportion("nested-60", &image_after(nested_sq(60))).unwrap();
    assert_eq!(values(&f)[0], 1000.0);
    // 50 000 levels in 1 MB would overflow the parser's stack: refused by the walk
    let e = in_proportion("nested-50000", &image_after(nested_sq(50_000))).unwrap_err();
    assert!(e.contains("nested more than 128 levels"), "{e}");
}

#[test]
fn a_megabyte_of_tiny_elements_costs_in_proportion() {
    // 65 536 empty private elements (16 bytes each) before the image
    let mut d = Vec::new();
    for k in 0..65_536u32 {
        d.extend(dicom_el(
            Enc::ExplicitLe,
            (0x0009, 0x1000 + (k % 0xEFFF) as u16),
            b"OB",
            Some(&[]),
        ));
    }
    let f = in_proportion("tiny-elements", &image_after(d)).unwrap();
    assert_eq!(values(&f)[2], 1002.0);
}

#[test]
fn a_megabyte_of_zero_padding_costs_nothing() {
    let mut b = image_after(Vec::new());
    b.extend(vec![0u8; 1 << 20]);
    let f = in_proportion("zero-padding", &b).unwrap();
    assert_eq!(values(&f)[1], 1001.0);
    assert!(
        f.warnings.iter().any(|w| w.contains("zero padding")),
        "{:?}",
        f.warnings
    );
}
