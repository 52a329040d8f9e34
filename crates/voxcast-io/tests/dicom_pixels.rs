//! DICOM pixel data as the files store it, written byte by byte here: every BitsAllocated
//! (1 bit-packed, 8, 16, 32) in each byte order, signed and unsigned, native and RLE; data
//! sets encoded otherwise than their meta header says; padding after the last element;
//! slices skipped from a series; 12-bit lossy JPEG; photometric interpretations that are not
//! grey levels. The values expected are those pydicom reads from files of the same shape
//! (its test files `rtdose_expb.dcm`, `liver_expb.dcm`, `rtdose_rle.dcm`, `SC_rgb_jpeg.dcm`,
//! `JPGExtended.dcm`, …; see docs/formats.md).

mod common;

use common::{dicom_el, dicom_raw, dicom_raw_image, dicom_text, rle_encode, tmpdir, Enc, RawImage};
use voxcast::VoxelType;
use voxcast_io::{read, ReadOptions, VolumeFile};

const EXPLICIT_LE: &str = "1.2.840.10008.1.2.1";
const EXPLICIT_BE: &str = "1.2.840.10008.1.2.2";
const IMPLICIT_LE: &str = "1.2.840.10008.1.2";
const RLE: &str = "1.2.840.10008.1.2.5";

const ROWS: u16 = 3;
const COLS: u16 = 5;
const FRAMES: u32 = 3;

fn ts_of(enc: Enc) -> &'static str {
    match enc {
        Enc::ExplicitLe => EXPLICIT_LE,
        Enc::ExplicitBe => EXPLICIT_BE,
        Enc::ImplicitLe => IMPLICIT_LE,
    }
}

/// Sample values for `bits`, exact in f32, covering the extremes (and the issue's
/// 0x00130EE8).
fn samples(bits: u16, signed: bool, n: usize) -> Vec<i64> {
    let pool: Vec<i64> = match (bits, signed) {
        (1, _) => vec![0, 1, 1, 0, 1, 0, 0, 1],
        (8, false) => vec![0, 1, 127, 128, 200, 255],
        (8, true) => vec![0, 1, -1, 127, -128, -5],
        (16, false) => vec![0, 1, 255, 256, 0x1234, 0xFFFF, 0x8000],
        (16, true) => vec![0, 1, -1, 0x1234, -0x8000, 0x7FFF, -300],
        (32, false) => vec![0, 1, 0x0013_0EE8, 0xFFFF_FF00, 0x8000_0000, 16_777_215],
        _ => vec![
            0,
            -2,
            0x0013_0EE8,
            -16_777_216,
            i32::MIN as i64,
            0x7F00_0000,
        ],
    };
    (0..n).map(|i| pool[(i * 7 + i / 3) % pool.len()]).collect()
}

/// `vals` stored as native pixel data of `bits` bits in `enc`'s byte order (`words`: VR OW,
/// which big endian swaps as 16-bit words).
fn stored(vals: &[i64], bits: u16, enc: Enc, words: bool) -> Vec<u8> {
    let big = enc == Enc::ExplicitBe;
    let mut b: Vec<u8> = match bits {
        1 => {
            let mut b = vec![0u8; vals.len().div_ceil(8)];
            for (i, v) in vals.iter().enumerate() {
                b[i / 8] |= (*v as u8 & 1) << (i % 8);
            }
            b
        }
        8 => vals.iter().map(|&v| v as u8).collect(),
        16 => vals
            .iter()
            .flat_map(|&v| {
                if big {
                    (v as u16).to_be_bytes()
                } else {
                    (v as u16).to_le_bytes()
                }
            })
            .collect(),
        _ => vals
            .iter()
            .flat_map(|&v| {
                if big {
                    (v as u32).to_be_bytes()
                } else {
                    (v as u32).to_le_bytes()
                }
            })
            .collect(),
    };
    if b.len() % 2 == 1 {
        b.push(0);
    }
    if big && words && bits <= 8 {
        for w in b.chunks_exact_mut(2) {
            w.swap(0, 1);
        }
    }
    b
}

fn save(tag: &str, bytes: &[u8]) -> std::path::PathBuf {
    let d = tmpdir(tag);
    let p = d.join("image.dcm");
    std::fs::write(&p, bytes).unwrap();
    p
}

fn values(f: &VolumeFile) -> Vec<i64> {
    let d = f.volume.data();
    (0..d.len()).map(|i| d.get_f32(i) as i64).collect()
}

#[test]
fn every_bits_allocated_in_each_byte_order_signed_and_unsigned() {
    let n = (ROWS as usize) * (COLS as usize) * FRAMES as usize;
    let mut checked = 0;
    for enc in [Enc::ExplicitLe, Enc::ExplicitBe, Enc::ImplicitLe] {
        for bits in [1u16, 8, 16, 32] {
            for signed in [false, true] {
                if bits == 1 && signed {
                    continue;
                }
                for words in [false, true] {
                    if enc == Enc::ImplicitLe && !words {
                        continue; // implicit VR pixel data is OW
                    }
                    let vals = samples(bits, signed, n);
                    let tag = format!("dcm-bits-{enc:?}-{bits}-{signed}-{words}");
                    let p = save(
                        &tag,
                        &dicom_raw(
                            ts_of(enc),
                            &dicom_raw_image(&RawImage {
                                enc,
                                rows: ROWS,
                                cols: COLS,
                                frames: FRAMES,
                                bits,
                                signed,
                                pixel_vr: if words { b"OW" } else { b"OB" },
                                pixels: Some(stored(&vals, bits, enc, words)),
                                ..RawImage::default()
                            }),
                        ),
                    );
                    let f =
                        read(&p, &ReadOptions::default()).unwrap_or_else(|e| panic!("{tag}: {e}"));
                    assert_eq!(
                        f.volume.grid().dims,
                        [COLS as usize, ROWS as usize, FRAMES as usize],
                        "{tag}"
                    );
                    let want_type = match (bits, signed) {
                        (1, _) | (8, false) => VoxelType::U8,
                        (8, true) => VoxelType::I8,
                        (16, false) => VoxelType::U16,
                        (16, true) => VoxelType::I16,
                        (32, false) => VoxelType::U32,
                        _ => VoxelType::I32,
                    };
                    assert_eq!(f.volume.data().voxel_type(), want_type, "{tag}");
                    assert_eq!(values(&f), vals, "{tag}");
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 7 * 2 + 7 * 2 + 7);
}

#[test]
fn rle_of_every_sample_size_reads_as_its_native_twin() {
    let n = (ROWS as usize) * (COLS as usize) * 2;
    for bits in [8u16, 16, 32] {
        for signed in [false, true] {
            let mut vals = samples(bits, signed, n);
            let first = vals[0];
            vals[3..9].fill(first); // a replicate run
            let native = stored(&vals, bits, Enc::ExplicitLe, true);
            let size = bits as usize / 8;
            let frame = (ROWS as usize) * (COLS as usize) * size;
            let frames: Vec<Vec<u8>> = native
                .chunks(frame)
                .take(2)
                .map(|f| rle_encode(f, size))
                .collect();
            let tag = format!("dcm-rle-{bits}-{signed}");
            let p = save(
                &tag,
                &dicom_raw(
                    RLE,
                    &dicom_raw_image(&RawImage {
                        rows: ROWS,
                        cols: COLS,
                        frames: 2,
                        bits,
                        signed,
                        pixels: None,
                        fragments: frames,
                        ..RawImage::default()
                    }),
                ),
            );
            let f = read(&p, &ReadOptions::default()).unwrap_or_else(|e| panic!("{tag}: {e}"));
            assert_eq!(values(&f), vals, "{tag}");
        }
    }
}

#[test]
fn a_data_set_encoded_otherwise_than_its_meta_header_says() {
    let vals: Vec<u8> = (0..6u16).flat_map(|v| (500 + v).to_le_bytes()).collect();
    let image = |enc| {
        dicom_raw_image(&RawImage {
            enc,
            rows: 2,
            cols: 3,
            pixels: Some(vals.clone()),
            ..RawImage::default()
        })
    };
    // implicit VR under "explicit VR little endian" (pydicom warns and reads it; voxcast
    // once refused it as a 1.2 GB claim)
    let p = save(
        "dcm-implicit-as-explicit",
        &dicom_raw(EXPLICIT_LE, &image(Enc::ImplicitLe)),
    );
    let f = read(&p, &ReadOptions::default()).unwrap();
    assert_eq!(values(&f), [500, 501, 502, 503, 504, 505]);
    assert!(
        f.warnings
            .iter()
            .any(|w| w.contains("implicit VR although")),
        "{:?}",
        f.warnings
    );
    // and explicit VR under "implicit VR little endian"
    let p = save(
        "dcm-explicit-as-implicit",
        &dicom_raw(IMPLICIT_LE, &image(Enc::ExplicitLe)),
    );
    let f = read(&p, &ReadOptions::default()).unwrap();
    assert_eq!(values(&f), [500, 501, 502, 503, 504, 505]);
    assert!(f
        .warnings
        .iter()
        .any(|w| w.contains("explicit VR although")));
    // implicit VR under a compressed transfer syntax keeps its codec (RLE here)
    let rle = rle_encode(&vals, 2);
    let p = save(
        "dcm-implicit-rle",
        &dicom_raw(
            RLE,
            &dicom_raw_image(&RawImage {
                enc: Enc::ImplicitLe,
                rows: 2,
                cols: 3,
                pixels: None,
                fragments: vec![rle],
                ..RawImage::default()
            }),
        ),
    );
    let f = read(&p, &ReadOptions::default()).unwrap();
    assert_eq!(values(&f), [500, 501, 502, 503, 504, 505]);
}

/// Slice `k` of series `uid` at z = `k`: 2×3 values 100 k + i.
fn slice(uid: &str, k: usize) -> Vec<u8> {
    let vals: Vec<u8> = (0..6u16)
        .flat_map(|v| (100 * k as u16 + v).to_le_bytes())
        .collect();
    dicom_raw(
        EXPLICIT_LE,
        &dicom_raw_image(&RawImage {
            rows: 2,
            cols: 3,
            series: Some((uid, k as f64)),
            pixels: Some(vals),
            ..RawImage::default()
        }),
    )
}

#[test]
fn zero_padding_after_the_last_element_keeps_the_slice() {
    let d = tmpdir("dcm-padded-series");
    for k in 0..3 {
        let mut b = slice("1.2.77", k);
        if k == 1 {
            b.extend(vec![0u8; 300]); // as some exporters write
        }
        std::fs::write(d.join(format!("s{k}.dcm")), b).unwrap();
    }
    let f = read(&d, &ReadOptions::default()).unwrap();
    assert_eq!(f.volume.grid().dims, [3, 2, 3]);
    assert_eq!(values(&f)[6..12], [100, 101, 102, 103, 104, 105]);
    assert!(
        f.warnings
            .iter()
            .any(|w| w.contains("s1.dcm") && w.contains("zero padding")),
        "{:?}",
        f.warnings
    );
    assert!(!f.warnings.iter().any(|w| w.contains("incomplete")));
}

#[test]
fn a_slice_skipped_from_the_series_is_named_in_a_warning() {
    let d = tmpdir("dcm-skipped-slice");
    for k in 0..4 {
        let mut b = slice("1.2.78", k);
        if k == 3 {
            // the pixel data's length now runs past the end of the file
            let n = b.len();
            b.truncate(n - 4);
        }
        std::fs::write(d.join(format!("s{k}.dcm")), b).unwrap();
    }
    // a broken file of no known series, and a non-image object of the same series (no
    // slice of it)
    std::fs::write(d.join("other.dcm"), b"DICM but no more").unwrap();
    let report = dicom_el(
        Enc::ExplicitLe,
        (0x0020, 0x000E),
        b"UI",
        Some(&dicom_text("1.2.78", true)),
    );
    std::fs::write(d.join("report.dcm"), dicom_raw(EXPLICIT_LE, &report)).unwrap();
    let f = read(&d, &ReadOptions::default()).unwrap();
    assert_eq!(f.volume.grid().dims, [3, 2, 3]);
    let w: Vec<&String> = f
        .warnings
        .iter()
        .filter(|w| w.contains("series 1.2.78 is incomplete"))
        .collect();
    assert_eq!(w.len(), 1, "{:?}", f.warnings);
    assert!(
        w[0].contains("s3.dcm") && w[0].contains("(7FE0,0010) claims"),
        "{}",
        w[0]
    );
}

#[test]
fn monochrome1_and_palette_colour_keep_their_stored_values_with_a_warning() {
    for (pi, says) in [
        ("MONOCHROME1", "values kept as stored"),
        ("PALETTE COLOR", "palette indices"),
    ] {
        let p = save(
            &format!("dcm-{}", pi.replace(' ', "-")),
            &dicom_raw(
                EXPLICIT_LE,
                &dicom_raw_image(&RawImage {
                    rows: 1,
                    cols: 2,
                    bits: 8,
                    photometric: pi,
                    pixel_vr: b"OB",
                    pixels: Some(vec![7, 250]),
                    ..RawImage::default()
                }),
            ),
        );
        let f = read(&p, &ReadOptions::default()).unwrap();
        assert_eq!(values(&f), [7, 250], "{pi}");
        assert!(
            f.warnings
                .iter()
                .any(|w| w.contains(pi) && w.contains(says)),
            "{pi}: {:?}",
            f.warnings
        );
    }
}

#[test]
fn standard_elements_written_as_un_are_read_by_their_dictionary_vr() {
    // as pydicom's explicit_VR-UN.dcm: PixelRepresentation and RescaleIntercept as UN
    let mut extra = dicom_el(
        Enc::ExplicitLe,
        (0x0028, 0x1052),
        b"UN",
        Some(&dicom_text("-1024", false)),
    );
    extra.extend(dicom_el(
        Enc::ExplicitLe,
        (0x0028, 0x1053),
        b"UN",
        Some(&dicom_text("2", false)),
    ));
    let vals: Vec<u8> = [0i16, 1, -1, 600]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let p = save(
        "dcm-un-standard",
        &dicom_raw(
            EXPLICIT_LE,
            &dicom_raw_image(&RawImage {
                rows: 2,
                cols: 2,
                signed: true,
                extra,
                pixels: Some(vals),
                ..RawImage::default()
            }),
        ),
    );
    let f = read(&p, &ReadOptions::default()).unwrap();
    assert_eq!(values(&f), [-1024, -1022, -1026, 176]);
}

#[cfg(feature = "jpeg12")]
#[test]
fn twelve_bit_lossy_jpeg_decodes() {
    use std::ffi::c_int;
    use turbojpeg_sys as tj;
    let (w, h) = (37usize, 21usize);
    let src: Vec<i16> = (0..w * h)
        .map(|i| (((i % w) * 97 + (i / w) * 53) % 4096) as i16)
        .map(|v| (v / 64) * 64) // smooth enough for a lossy codec
        .collect();
    // SAFETY: FFI on a handle owned here, with the lengths of live buffers
    let jpeg = unsafe {
        let c = tj::tj3Init(tj::TJINIT_TJINIT_COMPRESS as c_int);
        assert!(!c.is_null());
        tj::tj3Set(c, tj::TJPARAM_TJPARAM_QUALITY as c_int, 100);
        tj::tj3Set(
            c,
            tj::TJPARAM_TJPARAM_SUBSAMP as c_int,
            tj::TJSAMP_TJSAMP_GRAY as c_int,
        );
        tj::tj3Set(c, tj::TJPARAM_TJPARAM_PRECISION as c_int, 12);
        let mut out: *mut u8 = std::ptr::null_mut();
        let mut size = 0 as _;
        let r = tj::tj3Compress12(
            c,
            src.as_ptr(),
            w as c_int,
            0,
            h as c_int,
            tj::TJPF_TJPF_GRAY as c_int,
            &mut out,
            &mut size,
        );
        assert_eq!(r, 0);
        let v = std::slice::from_raw_parts(out, size as usize).to_vec();
        tj::tj3Free(out.cast());
        tj::tj3Destroy(c);
        v
    };
    // an extended (SOF1) frame of 12-bit samples
    let sof = jpeg.windows(2).position(|m| m == [0xFF, 0xC1]).unwrap();
    assert_eq!(jpeg[sof + 4], 12);
    let p = save(
        "dcm-jpeg12",
        &dicom_raw(
            "1.2.840.10008.1.2.4.51",
            &dicom_raw_image(&RawImage {
                rows: h as u16,
                cols: w as u16,
                bits: 16,
                pixels: None,
                fragments: vec![jpeg],
                ..RawImage::default()
            }),
        ),
    );
    let f = read(&p, &ReadOptions::default()).unwrap();
    let worst = values(&f)
        .iter()
        .zip(&src)
        .map(|(a, b)| (a - *b as i64).abs())
        .max()
        .unwrap();
    assert!(worst <= 16, "off by {worst}");
}
