//! The DICOM series policy on series written here (explicit VR little endian, uint16 with
//! RescaleIntercept −1024, SliceThickness 5 that must never become the spacing).

mod common;

use std::path::PathBuf;

use common::{dicom_slice, tmpdir, DicomSlice};
use voxcast::VoxelType;
use voxcast_io::{read, Format, ReadOptions};

const ROWS: u16 = 3;
const COLS: u16 = 4;

fn px(k: usize) -> Vec<u16> {
    (0..(ROWS * COLS) as usize)
        .map(|n| (1000 + n + 100 * k) as u16)
        .collect()
}

/// Writes slices with positions `ipps`, in a shuffled file order; returns the folder.
fn series(tag: &str, uid: &str, iop: [f64; 6], ipps: &[[f64; 3]]) -> PathBuf {
    let d = tmpdir(tag);
    add(&d, uid, iop, ipps);
    d
}

fn add(d: &std::path::Path, uid: &str, iop: [f64; 6], ipps: &[[f64; 3]]) {
    for (k, ipp) in ipps.iter().enumerate() {
        let s = DicomSlice {
            series: uid,
            iop,
            ipp: *ipp,
            spacing: [0.8, 0.5],
            rows: ROWS,
            cols: COLS,
            instance: k as i32 + 1,
            pixels: px(k),
        };
        // file names in reverse order of position: order must come from the positions
        let name = format!("{uid}-{:03}.dcm", 900 - k);
        std::fs::write(d.join(name), dicom_slice(&s)).unwrap();
    }
}

const AXIAL: [f64; 6] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0];

#[test]
fn axial_series_orders_by_position_and_spaces_by_position() {
    let d = series(
        "dcm-axial",
        "1.2.3.1",
        AXIAL,
        &[
            [-10.0, -20.0, 30.0],
            [-10.0, -20.0, 32.5],
            [-10.0, -20.0, 35.0],
            [-10.0, -20.0, 37.5],
        ],
    );
    let f = read(&d, &ReadOptions::default()).unwrap();
    assert_eq!(f.format, Format::Dicom);
    let g = f.volume.grid();
    assert_eq!(g.dims, [4, 3, 4]);
    // PixelSpacing is (row spacing = j, column spacing = i)
    assert_eq!(g.spacing, [0.5, 0.8, 2.5]);
    assert_eq!(g.origin, [-10.0, -20.0, 30.0]);
    assert_eq!(f.volume.data().voxel_type(), VoxelType::I16);
    for k in 0..4 {
        for n in 0..12 {
            let want = (1000 + n + 100 * k) as f32 - 1024.0;
            assert_eq!(f.volume.data().get_f32(g.index(n % 4, n / 4, k)), want);
        }
    }
    assert_eq!(f.orientation(), "LPS, axial");
    assert!(f.warnings.is_empty(), "{:?}", f.warnings);
}

#[test]
fn oblique_tilted_series_keeps_a_sheared_affine() {
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let iop = [c, s, 0.0, -s, c, 0.0];
    // steps of 2 mm along the normal (z) plus 0.3 mm sideways along y: a gantry tilt
    let ipps: Vec<[f64; 3]> = (0..5)
        .map(|k| [1.0, 2.0 + 0.3 * k as f64, 3.0 + 2.0 * k as f64])
        .collect();
    let d = series("dcm-tilt", "1.2.3.2", iop, &ipps);
    let f = read(&d, &ReadOptions::default()).unwrap();
    let a = f.affine_lps();
    for r in 0..3 {
        assert!((a[r][0] - [c, s, 0.0][r] * 0.5).abs() < 1e-9);
        assert!((a[r][1] - [-s, c, 0.0][r] * 0.8).abs() < 1e-9);
        assert!(
            (a[r][2] - [0.0, 0.3, 2.0][r]).abs() < 1e-9,
            "k column {:?}",
            a
        );
    }
    assert!(
        f.warnings.iter().any(|w| w.contains("sheared")),
        "{:?}",
        f.warnings
    );
    assert!(f.orientation().starts_with("LPS"));
}

#[test]
fn gaps_within_two_percent_load_beyond_are_refused() {
    let z = [0.0, 2.0, 4.03, 6.0, 8.0];
    let ipps: Vec<[f64; 3]> = z.iter().map(|&z| [0.0, 0.0, z]).collect();
    let f = read(
        &series("dcm-jitter", "1.2.3.3", AXIAL, &ipps),
        &ReadOptions::default(),
    )
    .unwrap();
    assert!((f.volume.grid().spacing[2] - 2.0).abs() < 1e-12);
    assert!(f.warnings.iter().any(|w| w.contains("gaps vary")));
    let z = [0.0, 2.0, 4.0, 8.0, 10.0];
    let ipps: Vec<[f64; 3]> = z.iter().map(|&z| [0.0, 0.0, z]).collect();
    let e = read(
        &series("dcm-gap", "1.2.3.4", AXIAL, &ipps),
        &ReadOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("irregular slice spacing") && e.contains("1.2.3.4-"),
        "{e}"
    );
    let ipps = [[0.0, 0.0, 0.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0]];
    let e = read(
        &series("dcm-dup", "1.2.3.5", AXIAL, &ipps),
        &ReadOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("same position"), "{e}");
}

#[test]
fn two_series_largest_by_default_or_the_one_asked_for() {
    let d = series(
        "dcm-two",
        "1.2.3.6",
        AXIAL,
        &[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 2.0]],
    );
    add(&d, "1.2.3.7", AXIAL, &[[0.0, 0.0, 0.0], [0.0, 0.0, 3.0]]);
    std::fs::write(d.join("notes.txt"), "not dicom").unwrap();
    let f = read(&d, &ReadOptions::default()).unwrap();
    assert_eq!(f.volume.grid().dims[2], 3);
    assert!(
        f.warnings.iter().any(|w| w.contains("1.2.3.7")),
        "{:?}",
        f.warnings
    );
    let f = read(
        &d,
        &ReadOptions {
            series: Some("1.2.3.7".into()),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(f.volume.grid().dims[2], 2);
    assert_eq!(f.volume.grid().spacing[2], 3.0);
    assert!(read(
        &d,
        &ReadOptions {
            series: Some("9.9".into()),
            ..Default::default()
        }
    )
    .is_err());
}

#[test]
fn single_slice_file_reads_alone() {
    let d = series("dcm-one", "1.2.3.8", AXIAL, &[[5.0, 6.0, 7.0]]);
    let file = std::fs::read_dir(&d)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let f = read(&file, &ReadOptions::default()).unwrap();
    assert_eq!(f.volume.grid().dims, [4, 3, 1]);
    assert_eq!(f.volume.grid().origin, [5.0, 6.0, 7.0]);
}

/// JPEG-LS frames of `vals` (frames of `w`×`h` uint16), encoded by CharLS through the
/// transfer syntax's own writer at `quality` (100: lossless).
#[cfg(feature = "jpeg-ls")]
fn jpeg_ls_frames(ts: &str, vals: &[u16], w: usize, h: usize, quality: u8) -> Vec<Vec<u8>> {
    use dicom_encoding::adapters::EncodeOptions;
    use dicom_encoding::transfer_syntax::{Codec, TransferSyntaxIndex};
    let n = vals.len() / (w * h);
    let native: Vec<u8> = vals.iter().flat_map(|v| v.to_le_bytes()).collect();
    // one folder per call: two tests encode at quality 100 at the same time
    let d = tmpdir(&format!("dcm-jls-src-{quality}-{w}x{h}"));
    let p = d.join("native.dcm");
    std::fs::write(
        &p,
        common::dicom_image(
            "1.2.840.10008.1.2.1",
            h as u16,
            w as u16,
            n as u32,
            16,
            common::Px::Native(native),
        ),
    )
    .unwrap();
    let obj = dicom_object::open_file(&p).unwrap();
    let reg = dicom_transfer_syntax_registry::TransferSyntaxRegistry;
    let Codec::EncapsulatedPixelData(_, Some(writer)) = reg.get(ts).unwrap().codec() else {
        panic!("no JPEG-LS writer");
    };
    (0..n)
        .map(|k| {
            let mut out = Vec::new();
            let mut opts = EncodeOptions::default();
            opts.quality = Some(quality);
            writer.encode_frame(&obj, k as u32, opts, &mut out).unwrap();
            out
        })
        .collect()
}

#[cfg(feature = "jpeg-ls")]
#[test]
fn jpeg_ls_lossless_and_near_lossless_multiframe() {
    // an odd width (row strides), 3 frames, values over the full 16 bits
    let (w, h, n) = (37usize, 23usize, 3usize);
    let vals: Vec<u16> = (0..w * h * n)
        .map(|i| ((i * 2654435761) >> 7) as u16 ^ ((i % w) as u16 * 300))
        .collect();
    for (ts, quality, tolerance) in [
        ("1.2.840.10008.1.2.4.80", 100, 0),
        // quality 99 of 16 stored bits: NEAR = 4096 × 1 / 100 = 40
        ("1.2.840.10008.1.2.4.81", 99, 40),
    ] {
        let frames = jpeg_ls_frames(ts, &vals, w, h, quality);
        let d = tmpdir(&format!("dcm-jls-{quality}"));
        let p = d.join("jls.dcm");
        let b = common::dicom_image(
            ts,
            h as u16,
            w as u16,
            n as u32,
            16,
            common::Px::Fragments(frames),
        );
        std::fs::write(&p, &b).unwrap();
        let f = read(&p, &ReadOptions::default()).unwrap_or_else(|e| panic!("{ts}: {e}"));
        assert_eq!(f.volume.grid().dims, [w, h, n]);
        assert_eq!(f.volume.data().voxel_type(), VoxelType::U16);
        let mut worst = 0f32;
        for (i, &v) in vals.iter().enumerate() {
            worst = worst.max((f.volume.data().get_f32(i) - v as f32).abs());
        }
        assert!(worst <= tolerance as f32, "{ts}: off by {worst}");
        if tolerance > 0 {
            assert!(worst > 0.0, "{ts}: lossy quality gave an exact result");
        }
    }
}

#[cfg(feature = "jpeg-ls")]
#[test]
fn jpeg_ls_frame_larger_than_rows_columns_is_refused() {
    let vals: Vec<u16> = (0..64 * 64).map(|i| i as u16).collect();
    let frames = jpeg_ls_frames("1.2.840.10008.1.2.4.80", &vals, 64, 64, 100);
    let d = tmpdir("dcm-jls-lie");
    let p = d.join("lie.dcm");
    // the header says 32×32: CharLS would decode (allocate) the 64×64 it finds
    let b = common::dicom_image(
        "1.2.840.10008.1.2.4.80",
        32,
        32,
        1,
        16,
        common::Px::Fragments(frames),
    );
    std::fs::write(&p, &b).unwrap();
    let e = read(&p, &ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("the codestream says 64×64"), "{e}");
}
