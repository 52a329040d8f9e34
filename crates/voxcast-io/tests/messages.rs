//! Files that are not what their name says, header-only pairs, colour slices: the reader says
//! plainly what is wrong (the format first, then the field) and what to do, or reads the file
//! sensibly and says how.

mod common;

use std::path::Path;

use common::*;
use voxcast::VoxelType;
use voxcast_io::{read, Format, ReadOptions};

fn error(path: &Path) -> String {
    match read(path, &ReadOptions::default()) {
        Ok(f) => panic!(
            "{}: read as {:?}, expected an error",
            path.display(),
            f.format
        ),
        Err(e) => e.to_string(),
    }
}

#[test]
fn header_of_a_pair_without_its_image_names_the_missing_file() {
    let d = tmpdir("msg-pair");
    // NIfTI-2 header of a pair ('ni2'), its .img not there
    let mut two = nifti2();
    two[4..8].copy_from_slice(b"ni2\0");
    std::fs::write(d.join("two.hdr"), &two[..540]).unwrap();
    let e = error(&d.join("two.hdr"));
    assert!(e.contains("the image file two.img is missing"), "{e}");
    assert!(e.contains("'ni2'") && !e.contains("'ni1'"), "{e}");
    // NIfTI-1 likewise
    let mut one = nifti(false);
    one[344..348].copy_from_slice(b"ni1\0");
    std::fs::write(d.join("one.hdr"), &one[..348]).unwrap();
    let e = error(&d.join("one.hdr"));
    assert!(
        e.contains("the image file one.img is missing") && e.contains("'ni1'"),
        "{e}"
    );
}

/// A text file under each reader's name: "not a … file" first, then that it is text.
#[test]
fn a_text_file_under_a_format_name_is_called_not_that_format() {
    let d = tmpdir("msg-text");
    let text = "test data, not a volume\n".repeat(60); // > 1024 bytes: past header-size checks
    for (name, says) in [
        ("a.nii", "not a NIfTI file"),
        ("a.hdr", "not a NIfTI file"),
        ("a.nrrd", "not a NRRD file"),
        ("a.npy", "not a NumPy .npy file"),
        ("a.mha", "not a MetaImage file"),
        ("a.vtk", "not a legacy VTK file"),
        ("a.vti", "not a VTK XML file"),
        ("a.tif", "not a TIFF file"),
        ("a.mrc", "not an MRC/CCP4 file"),
        ("a.unknown", "unknown file format"),
    ] {
        let e = error(&save(&d, name, text.as_bytes()));
        assert!(e.contains(says), "{name}: {e}");
        assert!(
            e.contains("looks like text (\"test data, not a volume test"),
            "{name}: {e}"
        );
        assert!(!e.contains("1936287860"), "{name}: {e}");
    }
    // short text: the header-size check already says "not …"
    let e = error(&save(&d, "short.mrc", b"hello\n"));
    assert!(
        e.contains("not an MRC/CCP4 file") && e.contains("6 bytes"),
        "{e}"
    );
    let e = error(&save(&d, "short.nii", b"hi"));
    assert!(e.contains("not a NIfTI file"), "{e}");
    // gzip text named .nii.gz: the decompressed bytes are described
    let e = error(&save(&d, "t.nii.gz", &gzip(text.as_bytes())));
    assert!(
        e.contains("not a NIfTI file") && e.contains("looks like text"),
        "{e}"
    );
    // gzip data named .nii: says it is compressed
    let e = error(&save(&d, "z.nii", &gzip(&nifti(false))));
    assert!(
        e.contains("not a NIfTI file") && e.contains("gzip-compressed"),
        "{e}"
    );
}

#[test]
fn a_philips_rec_file_is_not_taken_for_mrc() {
    let d = tmpdir("msg-rec");
    // PAR/REC voxels: bare little-endian int16, no header at all
    let rec: Vec<u8> = (0..4096u32)
        .flat_map(|i| ((i * 7 % 3000) as i16).to_le_bytes())
        .collect();
    let e = error(&save(&d, "scan.REC", &rec));
    assert!(e.contains("not an MRC/CCP4 file"), "{e}");
    assert!(e.contains("PAR/REC") && e.contains("NIfTI"), "{e}");
    // a real MRC file under .rec (IMOD's name for tomograms) still reads
    let f = read(&save(&d, "tomo.rec", &mrc()), &ReadOptions::default()).unwrap();
    assert_eq!(f.format, Format::Mrc);
}

fn png(path: &Path, colour: png::ColorType, depth: png::BitDepth, px: &[u8]) {
    let w = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut e = png::Encoder::new(w, 4, 3);
    e.set_color(colour);
    e.set_depth(depth);
    e.write_header().unwrap().write_image_data(px).unwrap();
}

/// Slice k of the test volume as `channels` equal 8-bit samples (+ alpha 255 when `alpha`).
fn grey_as_colour(k: usize, channels: usize, alpha: bool) -> Vec<u8> {
    (0..12)
        .flat_map(|n| {
            let v = value(n % 4, n / 4, k) as u8;
            let mut p = vec![v; channels];
            if alpha {
                p.push(255);
            }
            p
        })
        .collect()
}

fn check_grey(f: &voxcast_io::VolumeFile) {
    let g = f.volume.grid();
    assert_eq!(g.dims, [4, 3, DIMS[2]]);
    for k in 0..DIMS[2] {
        for n in 0..12 {
            let got = f.volume.data().get_f32(g.index(n % 4, n / 4, k));
            assert_eq!(
                got,
                value(n % 4, n / 4, k) as u8 as f32,
                "pixel {n} of slice {k}"
            );
        }
    }
}

#[test]
fn colour_slices_with_equal_channels_read_as_grey_with_a_note() {
    let d = tmpdir("msg-rgba");
    for (tag, colour, channels, alpha) in [
        ("rgba", png::ColorType::Rgba, 3, true),
        ("rgb", png::ColorType::Rgb, 3, false),
        ("ga", png::ColorType::GrayscaleAlpha, 1, true),
    ] {
        let s = d.join(tag);
        std::fs::create_dir_all(&s).unwrap();
        for k in 0..DIMS[2] {
            let px = grey_as_colour(k, channels, alpha);
            png(
                &s.join(format!("s{k}.png")),
                colour,
                png::BitDepth::Eight,
                &px,
            );
        }
        let f = read(&s, &ReadOptions::default()).unwrap_or_else(|e| panic!("{tag}: {e}"));
        assert_eq!(f.format, Format::SliceStack);
        assert_eq!(f.volume.data().voxel_type(), VoxelType::U8);
        check_grey(&f);
        let notes: Vec<&String> = f.warnings.iter().filter(|w| w.contains("PNG")).collect();
        assert_eq!(
            notes.len(),
            1,
            "{tag}: one note for all slices: {:?}",
            f.warnings
        );
        let want = if channels == 3 {
            "read as grey"
        } else {
            "grey channel is read"
        };
        assert!(notes[0].contains(want), "{tag}: {}", notes[0]);
        assert_eq!(
            notes[0].contains("alpha channel ignored"),
            alpha,
            "{tag}: {}",
            notes[0]
        );
    }
    // a multi-page RGB TIFF of grey pages
    let p = d.join("rgb.tif");
    {
        let mut t = tiff::encoder::TiffEncoder::new(std::fs::File::create(&p).unwrap()).unwrap();
        for k in 0..DIMS[2] {
            t.write_image::<tiff::encoder::colortype::RGB8>(4, 3, &grey_as_colour(k, 3, false))
                .unwrap();
        }
    }
    let f = read(&p, &ReadOptions::default()).unwrap();
    check_grey(&f);
    assert!(f
        .warnings
        .iter()
        .any(|w| w.contains("TIFF RGB slices with equal red, green and blue")));
}

#[test]
fn colour_slices_in_real_colour_say_what_to_do() {
    let d = tmpdir("msg-colour");
    let s = d.join("colour");
    std::fs::create_dir_all(&s).unwrap();
    let mut px = grey_as_colour(0, 3, true);
    px[4 * 5 + 1] ^= 0x40; // pixel 5 = (1, 1): green differs
    png(
        &s.join("s0.png"),
        png::ColorType::Rgba,
        png::BitDepth::Eight,
        &px,
    );
    let e = error(&s);
    assert!(e.contains("PNG RGBA slices in colour"), "{e}");
    assert!(e.contains("first at pixel (1, 1)"), "{e}");
    assert!(e.contains("convert them to greyscale"), "{e}");
    assert!(!e.contains("slices must be greyscale"), "{e}");
}
