//! Small DICOM files that claim huge sizes (frames, rows × columns, codestream dimensions,
//! tiles): each must be refused quickly, with an error naming the problem, without allocating
//! what it claims. The fuzz target once peaked at 1.4 GB on such inputs.

mod common;

use std::time::{Duration, Instant};

use common::{dicom_image, Px};
use voxcast_io::{read_as, Format, ReadOptions};

const RLE: &str = "1.2.840.10008.1.2.5";
const J2K: &str = "1.2.840.10008.1.2.4.90";
const EXPLICIT_LE: &str = "1.2.840.10008.1.2.1";

/// Reads `bytes` as DICOM; returns the error, checking that it came fast and that the process
/// never held much memory.
fn refused(tag: &str, bytes: &[u8]) -> String {
    let d = common::tmpdir(tag);
    let p = d.join("hostile.dcm");
    std::fs::write(&p, bytes).unwrap();
    let t = Instant::now();
    let r = read_as(&p, Format::Dicom, &ReadOptions::default());
    let took = t.elapsed();
    let e = match r {
        Ok(f) => panic!("{tag}: read as {:?}", f.volume.grid().dims),
        Err(e) => e.to_string(),
    };
    assert!(took < Duration::from_secs(2), "{tag}: {took:?}");
    if let Some(rss) = common::peak_rss() {
        assert!(rss < 400 << 20, "{tag}: peak RSS {} MB", rss >> 20);
    }
    assert!(e.contains("hostile.dcm"), "{tag}: {e}");
    e
}

/// A minimal RLE frame: a header naming `segments` segments, each one replicate run.
fn rle_frame(segments: u32) -> Vec<u8> {
    let mut f = vec![0u8; 64];
    f[0..4].copy_from_slice(&segments.to_le_bytes());
    for s in 0..segments as usize {
        let off = 64 + 2 * s as u32;
        f[4 + 4 * s..8 + 4 * s].copy_from_slice(&off.to_le_bytes());
    }
    for _ in 0..segments {
        f.extend_from_slice(&[0x81, 0]); // 128 zero bytes
    }
    f
}

/// A JPEG 2000 main header (SOC, SIZ) for one component, then an end of codestream.
fn j2k_siz(x: u32, y: u32, tile: u32) -> Vec<u8> {
    let mut v = vec![0xFF, 0x4F, 0xFF, 0x51, 0, 41, 0, 0];
    for w in [x, y, 0, 0, tile, tile, 0, 0] {
        v.extend_from_slice(&w.to_be_bytes());
    }
    v.extend_from_slice(&[0, 1, 15, 1, 1]);
    v.extend_from_slice(&[0xFF, 0xD9]);
    v
}

#[test]
fn rle_frames_that_would_decode_to_gigabytes() {
    // 200 frames of 2048² 16-bit (8 MiB each, 1.6 GB in all) from 14 KB of fragments; each
    // frame is under dicom-rs's own guard (16 MiB), so only the total betrays the file
    let frames: Vec<Vec<u8>> = (0..200).map(|_| rle_frame(2)).collect();
    let b = dicom_image(RLE, 2048, 2048, 200, 16, Px::Fragments(frames));
    assert!(b.len() < 20_000);
    // VOXCAST_WRITE_REGRESSIONS=1 (re)writes it into tests/regressions/
    if std::env::var_os("VOXCAST_WRITE_REGRESSIONS").is_some() {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/regressions/dicom-rle-200-frames-1.6gb.dcm");
        std::fs::write(p, &b).unwrap();
    }
    let e = refused("bound-rle", &b);
    assert!(
        e.contains("200 compressed frames") && e.contains("1024:1"),
        "{e}"
    );
}

#[test]
fn more_frames_than_fragments() {
    let frames: Vec<Vec<u8>> = (0..2).map(|_| rle_frame(2)).collect();
    let b = dicom_image(RLE, 64, 64, 50_000, 16, Px::Fragments(frames));
    let e = refused("bound-frag", &b);
    assert!(
        e.contains("NumberOfFrames: 50000") && e.contains("2 fragments"),
        "{e}"
    );
}

#[test]
fn native_frames_beyond_the_pixel_data() {
    let b = dicom_image(
        EXPLICIT_LE,
        512,
        512,
        1000,
        16,
        Px::Native(vec![0; 512 * 512 * 2]),
    );
    let e = refused("bound-native", &b);
    assert!(
        e.contains("PixelData: 524288 bytes, but 1000 frames"),
        "{e}"
    );
}

#[test]
fn j2k_codestream_larger_than_rows_columns() {
    let b = dicom_image(
        J2K,
        64,
        64,
        1,
        16,
        Px::Fragments(vec![j2k_siz(60000, 60000, 60000)]),
    );
    let e = refused("bound-j2k-size", &b);
    assert!(e.contains("the codestream says 60000×60000"), "{e}");
}

#[test]
fn j2k_a_million_tiles_in_a_few_bytes() {
    // OpenJPEG allocates its tile parameters for every tile the SIZ marker declares
    let b = dicom_image(
        J2K,
        1024,
        1024,
        1,
        16,
        Px::Fragments(vec![j2k_siz(1024, 1024, 1)]),
    );
    let e = refused("bound-j2k-tiles", &b);
    assert!(e.contains("1048576 tiles"), "{e}");
}

#[test]
fn jpeg_frame_header_larger_than_rows_columns() {
    // JPEG lossless, SOF3 claiming 40000×30000
    let jpeg = vec![
        0xFF, 0xD8, 0xFF, 0xC3, 0, 11, 16, 0x75, 0x30, 0x9C, 0x40, 1, 1, 0x11, 0, 0xFF, 0xD9,
    ];
    let b = dicom_image(
        "1.2.840.10008.1.2.4.70",
        32,
        32,
        1,
        16,
        Px::Fragments(vec![jpeg]),
    );
    let e = refused("bound-jpeg", &b);
    assert!(e.contains("the codestream says 40000×30000"), "{e}");
}

#[test]
fn the_crafted_regression_input_is_refused() {
    // tests/regressions/dicom-rle-200-frames-1.6gb.dcm is the first test's file
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/regressions/dicom-rle-200-frames-1.6gb.dcm");
    let b = std::fs::read(p).unwrap();
    let e = refused("bound-regression", &b);
    assert!(e.contains("1024:1"), "{e}");
}

#[test]
fn fuzzed_files_that_put_dicom_rs_out_of_step_with_the_walk() {
    // found by the dicom fuzz target (1.4 GB and 1 GB peaks): an SL element of 6 bytes, which
    // dicom-rs reads as one value and so misreads what follows; and an OW element of undefined
    // length that is not PixelData, which dicom-rs parses as a sequence of elements (its
    // fragments being JPEG 2000 codestreams)
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/regressions");
    for (name, want) in [
        (
            "dicom-sl-length-6-1.4gb.dcm",
            "(0018,9005): VR SL with a length of 6 bytes, not a multiple of 4",
        ),
        (
            "dicom-undefined-length-ow-as-sequence-1gb.dcm",
            "(4FFF,51FF) claims 1073741824 bytes",
        ),
    ] {
        let e = refused(name, &std::fs::read(dir.join(name)).unwrap());
        assert!(e.contains(want), "{name}: {e}");
    }
}

#[test]
fn a_fuzzed_rle_segment_count_is_refused_before_the_decoder_allocates_it() {
    // found by the dicom fuzz target: an RLE frame whose header claims 1.5 billion segments,
    // for which dicom-rs 0.10 allocates a 6 GB offset table before it checks the frame's size
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/regressions");
    let name = "dicom-rle-segment-count-6gb.dcm";
    let e = refused(name, &std::fs::read(dir.join(name)).unwrap());
    assert!(
        e.contains("the RLE header declares") && e.contains("segments"),
        "{name}: {e}"
    );
    // and a frame of the right layout but offsets past its end
    let mut frame = rle_frame(2);
    frame[8..12].copy_from_slice(&5000u32.to_le_bytes());
    let b = dicom_image(RLE, 16, 16, 1, 16, Px::Fragments(vec![frame]));
    let e = refused("rle-offset-past-frame", &b);
    assert!(e.contains("RLE segment 1 starts at byte 5000"), "{e}");
}

#[test]
fn a_meta_element_past_the_group_length_moves_the_walk_as_it_moves_dicom_rs() {
    // found by the dicom fuzz target (1.4 GB peak from 396 bytes): the last file meta element
    // runs 8 bytes past the group length; dicom-rs starts the data set where that element
    // ends, inside a text value, and read 'M_TE' as a length; the walk used to start at the
    // group length and saw a well-formed data set
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/regressions");
    let name = "dicom-meta-overshoots-group-length-1.4gb.dcm";
    let e = refused(name, &std::fs::read(dir.join(name)).unwrap());
    assert!(
        e.contains("claims") && e.contains("bytes, only"),
        "{name}: {e}"
    );
}

#[test]
fn a_delimiter_with_a_length_is_refused_before_dicom_rs_reads_it_as_a_value() {
    // found by the dicom fuzz target (4 GB from 351 bytes): a sequence delimiter inside an
    // item, whose length word dicom-rs takes for a value's length
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/regressions");
    let name = "dicom-delimiter-length-4gb.dcm";
    let e = refused(name, &std::fs::read(dir.join(name)).unwrap());
    assert!(
        e.contains("(FFFE,E0DD)") && e.contains("length of 4093640704"),
        "{name}: {e}"
    );
}
