//! Every reader on hand-built files: dims, type, values, spacing, origin and direction; the
//! writers round-trip; hostile sizes are refused before allocation.

mod common;

use std::path::Path;

use common::*;
use voxcast::{Grid, VoxelType};
use voxcast_io::{read, write, Endian, Format, RawOptions, ReadOptions, WriteOptions};

fn check_values(v: &voxcast::Volume, scale: f64, offset: f64) {
    let g = v.grid();
    assert_eq!(g.dims, DIMS);
    for k in 0..DIMS[2] {
        for j in 0..DIMS[1] {
            for i in 0..DIMS[0] {
                let got = v.data().get_f32(g.index(i, j, k)) as f64;
                assert_eq!(
                    got,
                    value(i, j, k) as f64 * scale + offset,
                    "voxel ({i},{j},{k})"
                );
            }
        }
    }
}

fn close(a: [f64; 3], b: [f64; 3]) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() < 1e-6)
}

fn open(dir: &Path, name: &str, bytes: &[u8]) -> voxcast_io::VolumeFile {
    let p = save(dir, name, bytes);
    read(&p, &ReadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn nrrd_all_encodings_and_endians() {
    let d = tmpdir("nrrd");
    for (name, enc, big) in [
        ("a.nrrd", "raw", false),
        ("b.nrrd", "raw", true),
        ("c.nrrd", "gzip", false),
        ("d.nrrd", "bzip2", true),
        ("e.nrrd", "ascii", false),
    ] {
        let f = open(&d, name, &nrrd(enc, big));
        assert_eq!(f.format, Format::Nrrd);
        assert_eq!(f.volume.data().voxel_type(), VoxelType::I16, "{name}");
        check_values(&f.volume, 1.0, 0.0);
        let g = f.volume.grid();
        assert!(close(g.spacing, [0.5, 0.75, 2.0]), "{name} {:?}", g.spacing);
        assert!(close(g.origin, [10.0, 20.0, 30.0]));
        assert!(close(g.direction[0], [-1.0, 0.0, 0.0]));
        assert!(f.oriented);
        assert_eq!(f.orientation(), "RPS, axial");
        assert_eq!(f.affine_lps()[0], [-0.5, 0.0, 0.0, 10.0]);
    }
}

#[test]
fn nrrd_detached_ras_and_vector_axis() {
    let d = tmpdir("nhdr");
    std::fs::write(d.join("data.raw"), i16_le(&values(DIMS))).unwrap();
    let h = "NRRD0004\ntype: int16\ndimension: 3\nspace: RAS\nsizes: 4 3 2\nspace directions: (1,0,0) (0,1,0) (0,0,1)\nendian: little\nencoding: raw\nspace origin: (1,2,3)\ndata file: data.raw\n";
    let f = open(&d, "x.nhdr", h.as_bytes());
    check_values(&f.volume, 1.0, 0.0);
    let g = f.volume.grid();
    assert!(close(g.origin, [-1.0, -2.0, 3.0]));
    assert_eq!(f.orientation(), "RAS, axial");
    // a leading vector axis of up to four components is read as channels, de-interleaved
    let header = |c: usize| {
        format!("NRRD0004\ntype: float\ndimension: 4\nsizes: {c} 4 3 2\nkinds: vector domain domain domain\nendian: little\nencoding: raw\n\n")
    };
    let mut bytes = header(3).into_bytes();
    for i in 0..4 * 3 * 2 {
        for c in 0..3 {
            bytes.extend((100.0 * c as f32 + i as f32).to_le_bytes());
        }
    }
    let f = read(&save(&d, "v.nrrd", &bytes), &ReadOptions::default()).unwrap();
    assert_eq!(f.volume.channel_count(), 3);
    assert_eq!(f.volume.grid().dims, [4, 3, 2]);
    assert_eq!(f.volume.data().get_f32(5), 5.0);
    assert_eq!(f.volume.extra_channels()[1].data().get_f32(5), 205.0);
    // more are refused with a message that says so
    let p = save(&d, "v5.nrrd", header(5).as_bytes());
    let e = read(&p, &ReadOptions::default()).unwrap_err().to_string();
    assert!(
        e.contains("non-spatial") && e.contains("up to 4") && e.contains("v5.nrrd"),
        "{e}"
    );
}

#[test]
fn nifti_sform_rescale_endians_gzip() {
    let d = tmpdir("nifti");
    for (name, bytes) in [
        ("le.nii", nifti(false)),
        ("be.nii", nifti(true)),
        ("gz.nii.gz", gzip(&nifti(false))),
    ] {
        let f = open(&d, name, &bytes);
        assert_eq!(f.format, Format::Nifti1);
        // integer slope 2, intercept -5 on int16 whose result fits: stays int16
        assert_eq!(f.volume.data().voxel_type(), VoxelType::I16, "{name}");
        check_values(&f.volume, 2.0, -5.0);
        let r = f.rescale.expect("rescale applied");
        assert_eq!((r.slope, r.intercept), (2.0, -5.0));
        let g = f.volume.grid();
        assert!(close(g.spacing, [2.0, 3.0, 4.0]));
        // RAS (-1,-2,-3) is LPS (1,2,-3); the RAS +x axis points to patient left's opposite
        assert!(close(g.origin, [1.0, 2.0, -3.0]), "{:?}", g.origin);
        assert!(close(g.direction[0], [-1.0, 0.0, 0.0]));
        assert!(close(g.direction[1], [0.0, -1.0, 0.0]));
        assert_eq!(f.orientation(), "RAS, axial");
    }
}

#[test]
fn nifti2_and_hdr_img_pair() {
    let d = tmpdir("nifti2");
    let f = open(&d, "two.nii", &nifti2());
    assert_eq!(f.format, Format::Nifti2);
    assert_eq!(f.volume.data().voxel_type(), VoxelType::F32);
    check_values(&f.volume, 1.0, 0.0);
    assert!(close(f.volume.grid().origin, [-3.0, -4.0, 5.0]));
    assert!(close(f.volume.grid().spacing, [0.5, 0.5, 1.5]));
    // the NIfTI-1 fixture as an 'ni1' pair: header in .hdr, voxels at offset 0 of .img
    let mut one = nifti(true);
    one[344..348].copy_from_slice(b"ni1\0");
    one[108..112].copy_from_slice(&0f32.to_be_bytes());
    std::fs::write(d.join("pair.hdr"), &one[..348]).unwrap();
    std::fs::write(d.join("pair.img"), &one[352..]).unwrap();
    for name in ["pair.hdr", "pair.img"] {
        let f =
            read(&d.join(name), &ReadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        check_values(&f.volume, 2.0, -5.0);
    }
}

#[test]
fn npy_c_and_fortran_agree() {
    let d = tmpdir("npy");
    for (name, fortran) in [("c.npy", false), ("f.npy", true)] {
        let f = open(&d, name, &npy(fortran));
        assert_eq!(f.volume.data().voxel_type(), VoxelType::I16);
        check_values(&f.volume, 1.0, 0.0);
        assert!(!f.oriented);
    }
    let p = save(&d, "s.npy", &npy(false));
    let f = read(
        &p,
        &ReadOptions {
            spacing: Some([0.5, 0.5, 3.0]),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(f.volume.grid().spacing, [0.5, 0.5, 3.0]);
}

#[test]
fn metaimage_transform_matrix_raw_and_zlib() {
    let d = tmpdir("mha");
    for (name, c) in [("r.mha", false), ("z.mha", true)] {
        let f = open(&d, name, &mha(c));
        check_values(&f.volume, 1.0, 0.0);
        let g = f.volume.grid();
        // TransformMatrix lists axis i's direction first: i runs along +y (P), j along -x (R)
        assert!(close(g.direction[0], [0.0, 1.0, 0.0]));
        assert!(close(g.direction[1], [-1.0, 0.0, 0.0]));
        assert!(close(g.spacing, [1.0, 2.0, 3.0]));
        assert!(close(g.origin, [5.0, 6.0, 7.0]));
        // index (1, 0, 0) is one step along +y from the origin (as SimpleITK computes it)
        let a = f.affine_lps();
        assert_eq!(
            [a[0][0] + a[0][3], a[1][0] + a[1][3], a[2][0] + a[2][3]],
            [5.0, 7.0, 7.0]
        );
        assert_eq!(f.orientation(), "PRS, axial");
        assert_eq!(f.modality, None, "no Modality field");
    }
    // `Modality = MET_MOD_CT` names the modality as DICOM spells it.
    let mut bytes = mha(false);
    let at = bytes.windows(10).position(|w| w == b"NDims = 3\n").unwrap() + 10;
    bytes.splice(at..at, b"Modality = MET_MOD_CT\n".iter().copied());
    assert_eq!(open(&d, "ct.mha", &bytes).modality.as_deref(), Some("CT"));
}

#[test]
fn vti_every_encoding_int64_to_int32() {
    let d = tmpdir("vti");
    for k in [
        "ascii",
        "binary",
        "binary-zlib",
        "appended",
        "appended-zlib",
    ] {
        let f = open(&d, &format!("{k}.vti"), &vti(k));
        assert_eq!(f.format, Format::VtkXml);
        assert_eq!(f.stored_type, "int64");
        assert_eq!(f.volume.data().voxel_type(), VoxelType::I32, "{k}");
        check_values(&f.volume, 1.0, 0.0);
        assert!(close(f.volume.grid().spacing, [0.5, 0.25, 2.0]));
        assert!(close(f.volume.grid().origin, [1.0, 2.0, 3.0]));
        assert!(f.warnings.iter().any(|w| w.contains("int32")));
    }
}

#[test]
fn vtk_legacy_binary_big_endian_and_ascii() {
    let d = tmpdir("vtk");
    for (name, b) in [("b.vtk", true), ("a.vtk", false)] {
        let f = open(&d, name, &vtk_legacy(b));
        assert_eq!(f.volume.data().voxel_type(), VoxelType::F32);
        check_values(&f.volume, 1.0, 0.0);
        assert!(close(f.volume.grid().origin, [-1.0, -2.0, -3.0]));
        assert!(close(f.volume.grid().spacing, [1.0, 2.0, 3.0]));
    }
}

#[test]
fn mrc_axis_mapping_start_and_extended_header() {
    let d = tmpdir("mrc");
    let f = open(&d, "m.mrc", &mrc());
    assert_eq!(f.format, Format::Mrc);
    check_values(&f.volume, 1.0, 0.0);
    let g = f.volume.grid();
    assert!(close(g.spacing, [0.5, 1.5, 2.0]), "{:?}", g.spacing);
    // nystart (rows = X) 2 × 0.5, nxstart (columns = Y) 1 × 1.5, nzstart 3 × 2
    assert!(close(g.origin, [1.0, 1.5, 6.0]), "{:?}", g.origin);
}

#[test]
fn mrc_compressed_whole_with_gzip_or_bzip2() {
    let d = tmpdir("mrc-z");
    let plain = mrc();
    for (name, bytes) in [("m.map.gz", gzip(&plain)), ("m.mrc.bz2", bzip2(&plain))] {
        let f = open(&d, name, &bytes);
        assert_eq!(f.format, Format::Mrc, "{name}");
        check_values(&f.volume, 1.0, 0.0);
        assert!(close(f.volume.grid().origin, [1.0, 1.5, 6.0]), "{name}");
    }
    // a compressed header claiming 1000³ voxels over a few bytes: refused, not allocated
    let mut big = plain.clone();
    for w in 0..3 {
        big[4 * w..4 * w + 4].copy_from_slice(&1000i32.to_le_bytes());
    }
    big[16 * 4..16 * 4 + 12].copy_from_slice(&[1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0]);
    let p = save(&d, "big.map.gz", &gzip(&big));
    let e = read(&p, &ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("nx/ny/nz"), "{e}");
    // truncated stream
    let z = gzip(&plain);
    let p = save(&d, "cut.map.gz", &z[..z.len() / 2]);
    assert!(read(&p, &ReadOptions::default()).is_err());
}

#[test]
fn raw_with_options_and_offset() {
    let d = tmpdir("raw");
    let mut b = vec![7u8; 16];
    b.extend(i16_be(&values(DIMS)));
    let p = save(&d, "x.bin", &b);
    let opts = ReadOptions {
        raw: Some(RawOptions {
            dims: DIMS,
            voxel_type: VoxelType::I16,
            endian: Endian::Big,
            header_offset: 16,
        }),
        spacing: Some([1.0, 1.0, 2.5]),
        ..Default::default()
    };
    let f = read(&p, &opts).unwrap();
    check_values(&f.volume, 1.0, 0.0);
    assert_eq!(f.volume.grid().spacing[2], 2.5);
    let mut short = opts.clone();
    short.raw.as_mut().unwrap().dims = [4, 3, 3];
    let e = read(&p, &short).unwrap_err().to_string();
    assert!(
        e.contains("raw dims") && e.contains("needs") || e.contains("need"),
        "{e}"
    );
}

#[test]
fn tiff_imagej_hyperstack_reads_its_channels_and_first_frame() {
    // ImageJ's page order: channel fastest, then slice, then frame; 2 × 3 × 2 pages of 4×3.
    let d = tmpdir("hyperstack");
    let p = d.join("cells.tif");
    let pixel = |c: usize, z: usize, t: usize, n: usize| (1000 * t + 100 * c + 10 * z + n) as u16;
    {
        let mut t = tiff::encoder::TiffEncoder::new(std::fs::File::create(&p).unwrap()).unwrap();
        let mut first = true;
        for frame in 0..2 {
            for z in 0..3 {
                for c in 0..2 {
                    let page: Vec<u16> = (0..12).map(|n| pixel(c, z, frame, n)).collect();
                    let mut image = t
                        .new_image::<tiff::encoder::colortype::Gray16>(4, 3)
                        .unwrap();
                    if first {
                        let text = "ImageJ=1.54f\nimages=12\nchannels=2\nslices=3\nframes=2\nhyperstack=true\n";
                        image
                            .encoder()
                            .write_tag(tiff::tags::Tag::ImageDescription, text)
                            .unwrap();
                        first = false;
                    }
                    image.write_data(&page).unwrap();
                }
            }
        }
    }
    let f = read(&p, &ReadOptions::default()).unwrap();
    assert_eq!(f.volume.grid().dims, [4, 3, 3]);
    assert_eq!(f.volume.channel_count(), 2);
    let c1 = &f.volume.extra_channels()[0];
    for z in 0..3 {
        for n in 0..12 {
            assert_eq!(
                f.volume.data().get_f32(z * 12 + n),
                pixel(0, z, 0, n) as f32
            );
            assert_eq!(c1.data().get_f32(z * 12 + n), pixel(1, z, 0, n) as f32);
        }
    }
    assert!(
        f.warnings
            .iter()
            .any(|w| w.contains("2 time points: the first is read")),
        "{:?}",
        f.warnings
    );
}

#[test]
fn multi_channel_nrrd_round_trips_and_other_outputs_refuse() {
    let d = tmpdir("channels");
    let grid = voxcast::Grid::new([4, 3, 2], [0.5, 1.0, 2.0], [1.0, 2.0, 3.0]).unwrap();
    let channel = |k: u16| {
        voxcast::Volume::from_vec(grid, (0..24).map(|i| i * 3 + k).collect::<Vec<u16>>()).unwrap()
    };
    let v = channel(0)
        .with_channels(vec![
            std::sync::Arc::new(channel(1)),
            std::sync::Arc::new(channel(2)),
        ])
        .unwrap();
    let out = d.join("three.nrrd");
    voxcast_io::write(&out, &v, &Default::default()).unwrap();
    let back = read(&out, &ReadOptions::default()).unwrap().volume;
    assert_eq!(back.channel_count(), 3);
    assert_eq!(back.grid().spacing, [0.5, 1.0, 2.0]);
    for c in 0..3usize {
        let got = if c == 0 {
            &back
        } else {
            &*back.extra_channels()[c - 1]
        };
        let want = channel(c as u16);
        assert!(
            (0..24).all(|i| got.data().get_f32(i) == want.data().get_f32(i)),
            "channel {c}"
        );
    }
    for name in ["three.nii", "three.npy"] {
        let err = voxcast_io::write(&d.join(name), &v, &Default::default()).unwrap_err();
        assert!(err.to_string().contains("3 channels"), "{err}");
        assert!(!d.join(name).exists());
    }
}

#[test]
fn tiff_multipage_and_png_folder() {
    let d = tmpdir("tiff");
    let p = d.join("stack.tif");
    {
        let mut t = tiff::encoder::TiffEncoder::new(std::fs::File::create(&p).unwrap()).unwrap();
        for k in 0..DIMS[2] {
            let page: Vec<u16> = (0..12).map(|n| value(n % 4, n / 4, k) as u16).collect();
            t.write_image::<tiff::encoder::colortype::Gray16>(4, 3, &page)
                .unwrap();
        }
    }
    let f = read(&p, &ReadOptions::default()).unwrap();
    assert_eq!(f.format, Format::Tiff);
    assert_eq!(f.volume.data().voxel_type(), VoxelType::U16);
    check_values(&f.volume, 1.0, 0.0);

    let s = d.join("slices");
    std::fs::create_dir_all(&s).unwrap();
    // names sort wrongly as text (10 before 2): numeric order must win
    let ks = [(0usize, "img_2.png"), (1, "img_10.png")];
    for (k, name) in ks {
        let w = std::io::BufWriter::new(std::fs::File::create(s.join(name)).unwrap());
        let mut e = png::Encoder::new(w, 4, 3);
        e.set_color(png::ColorType::Grayscale);
        e.set_depth(png::BitDepth::Sixteen);
        let mut wr = e.write_header().unwrap();
        let px: Vec<u8> = (0..12)
            .flat_map(|n| (value(n % 4, n / 4, k) as u16).to_be_bytes())
            .collect();
        wr.write_image_data(&px).unwrap();
    }
    let f = read(
        &s,
        &ReadOptions {
            spacing: Some([0.1, 0.1, 0.5]),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(f.format, Format::SliceStack);
    check_values(&f.volume, 1.0, 0.0);
    assert_eq!(f.volume.grid().spacing, [0.1, 0.1, 0.5]);
}

fn oblique_volume(t: VoxelType) -> voxcast::Volume {
    let (c, s) = (0.6f64, 0.8f64);
    let grid = Grid {
        dims: DIMS,
        spacing: [0.5, 0.7, 1.25],
        origin: [-3.0, 4.5, 12.0],
        direction: [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, -1.0]],
    };
    let v = values(DIMS);
    match t {
        VoxelType::U8 => voxcast::Volume::from_vec(grid, v.iter().map(|&x| x as u8).collect()),
        VoxelType::I16 => voxcast::Volume::from_vec(grid, v.iter().map(|&x| x as i16).collect()),
        VoxelType::U16 => voxcast::Volume::from_vec(grid, v.iter().map(|&x| x as u16).collect()),
        VoxelType::F32 => voxcast::Volume::from_vec(grid, v.iter().map(|&x| x as f32).collect()),
        VoxelType::F64 => voxcast::Volume::from_vec(grid, v.iter().map(|&x| x as f64).collect()),
        _ => voxcast::Volume::from_vec(grid, v.iter().map(|&x| x as i32).collect()),
    }
    .unwrap()
}

#[test]
fn writers_round_trip_type_and_geometry() {
    let d = tmpdir("write");
    for t in [
        VoxelType::U8,
        VoxelType::I16,
        VoxelType::U16,
        VoxelType::I32,
        VoxelType::F32,
        VoxelType::F64,
    ] {
        let v = oblique_volume(t);
        for (name, compress) in [
            ("a.nrrd", false),
            ("b.nrrd", true),
            ("c.nii", false),
            ("d.nii.gz", false),
            ("e.npy", false),
        ] {
            let p = d.join(name);
            write(
                &p,
                &v,
                &WriteOptions {
                    compress,
                    ..Default::default()
                },
            )
            .unwrap();
            let f = read(&p, &ReadOptions::default()).unwrap();
            assert_eq!(f.volume.data().voxel_type(), t, "{name} {t}");
            check_values(&f.volume, 1.0, 0.0);
            if name.ends_with(".npy") {
                continue; // .npy carries no geometry
            }
            let (a, b) = (v.grid(), f.volume.grid());
            let tol = if name.contains(".nii") { 1e-5 } else { 1e-12 }; // NIfTI-1 stores float32
            for ax in 0..3 {
                assert!(
                    (a.spacing[ax] - b.spacing[ax]).abs() < tol,
                    "{name} spacing"
                );
                assert!(
                    (a.origin[ax] - b.origin[ax]).abs() < tol * 20.0,
                    "{name} origin {:?} {:?}",
                    a.origin,
                    b.origin
                );
                for r in 0..3 {
                    assert!(
                        (a.direction[ax][r] - b.direction[ax][r]).abs() < tol,
                        "{name} direction {:?} vs {:?}",
                        a.direction,
                        b.direction
                    );
                }
            }
        }
    }
    // the qform alone (sform_code cleared) gives the same geometry
    let v = oblique_volume(VoxelType::I16);
    let p = d.join("q.nii");
    write(&p, &v, &WriteOptions::default()).unwrap();
    let mut b = std::fs::read(&p).unwrap();
    b[254..256].copy_from_slice(&0i16.to_le_bytes());
    std::fs::write(&p, &b).unwrap();
    let f = read(&p, &ReadOptions::default()).unwrap();
    for ax in 0..3 {
        for r in 0..3 {
            assert!(
                (v.grid().direction[ax][r] - f.volume.grid().direction[ax][r]).abs() < 1e-5,
                "qform {:?}",
                f.volume.grid().direction
            );
        }
    }
}

#[test]
fn write_refuses_inputs_and_is_atomic() {
    let d = tmpdir("guard");
    let p = save(&d, "in.nrrd", &nrrd("raw", false));
    let f = read(&p, &ReadOptions::default()).unwrap();
    let e = voxcast_io::write(
        &p,
        &f.volume,
        &WriteOptions {
            inputs: vec![p.clone()],
            ..Default::default()
        },
    );
    assert!(e.is_err());
    assert_eq!(
        std::fs::read(&p).unwrap(),
        nrrd("raw", false),
        "input untouched"
    );
    assert!(voxcast_io::write(&d.join("x.unknown"), &f.volume, &WriteOptions::default()).is_err());
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "no temporary files left: {left:?}");
}

#[test]
fn huge_claims_are_refused_at_once() {
    let d = tmpdir("huge");
    let t = std::time::Instant::now();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("a.nrrd", b"NRRD0004\ntype: short\ndimension: 3\nsizes: 100000 100000 100000\nendian: little\nencoding: raw\n\n\0\0".to_vec()),
        ("b.nrrd", b"NRRD0004\ntype: short\ndimension: 3\nsizes: 4000 4000 4000\nendian: little\nencoding: gzip\n\n\x1f\x8b".to_vec()),
        ("c.nrrd", b"NRRD0004\ntype: short\ndimension: 3\nsizes: 4000 4000 4000\nendian: little\nencoding: bzip2\n\nBZh9".to_vec()),
        ("d.nrrd", b"NRRD0004\ntype: short\ndimension: 3\nsizes: 4000 4000 4000\nendian: little\nencoding: raw\n\n\0\0".to_vec()),
    ];
    for (name, b) in cases {
        let p = save(&d, name, &b);
        let e = read(&p, &ReadOptions::default()).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains("sizes"), "{e}");
    }
    let mut n = nifti(false);
    for (i, x) in [3i16, 30000, 30000, 30000].iter().enumerate() {
        n[40 + 2 * i..42 + 2 * i].copy_from_slice(&x.to_le_bytes());
    }
    let p = save(&d, "h.nii", &n);
    let e = read(&p, &ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("dim"), "{e}");
    let p = save(&d, "h.nii.gz", &gzip(&n));
    assert!(read(&p, &ReadOptions::default()).is_err());
    assert!(
        t.elapsed().as_secs_f64() < 2.0,
        "refusals took {:?}",
        t.elapsed()
    );
}

#[test]
fn large_raw_data_are_memory_mapped_and_equal_to_read() {
    let d = tmpdir("mmap");
    let dims = [64, 64, 130];
    let n = dims.iter().product::<usize>();
    let v: Vec<i16> = (0..n).map(|i| (i % 30011) as i16 - 15000).collect();
    let grid = Grid::new(dims, [1.0; 3], [0.0; 3]).unwrap();
    let vol = voxcast::Volume::from_vec(grid, v.clone()).unwrap();
    for name in ["m.nrrd", "m.nii", "m.npy"] {
        let p = d.join(name);
        write(&p, &vol, &WriteOptions::default()).unwrap();
        let a = read(&p, &ReadOptions::default()).unwrap();
        let b = read(
            &p,
            &ReadOptions {
                memory_map: false,
                ..Default::default()
            },
        )
        .unwrap();
        let (voxcast::VoxelData::I16(x), voxcast::VoxelData::I16(y)) =
            (a.volume.data(), b.volume.data())
        else {
            panic!("type")
        };
        assert_eq!(x.as_slice(), &v[..], "{name}");
        assert_eq!(y.as_slice(), &v[..], "{name}");
    }
}

#[test]
fn nrrd_writer_aligns_raw_voxels_for_memory_mapping() {
    let d = tmpdir("align");
    let v = oblique_volume(VoxelType::F64);
    let p = d.join("a.nrrd");
    write(&p, &v, &WriteOptions::default()).unwrap();
    let b = std::fs::read(&p).unwrap();
    let data = b.len() - v.bytes();
    assert_eq!(data % 64, 0, "voxels start at {data}");
    assert_eq!(&b[data - 2..data], b"\n\n");
}
