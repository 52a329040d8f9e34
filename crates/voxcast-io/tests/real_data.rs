//! The real data sets fetched by `scripts/fetch-data` into `$VOXCAST_DATA`, checked against
//! values recorded once from independent readers (nibabel 5.5, pynrrd 1.1, mrcfile 1.5,
//! VTK 9.7, pydicom 3.0 / SimpleITK 2.5; see `tests/reference/record*.py`). Each test skips (prints a
//! note and passes) when its data set is absent, so the suite also runs offline.

use std::path::PathBuf;

use voxcast::VoxelType;
use voxcast_io::{read, Format, ReadOptions, VolumeFile};

mod common;

fn data(rel: &str) -> Option<PathBuf> {
    let Some(root) = common::data_root() else {
        eprintln!("note: no data folder (VOXCAST_DATA unset, no ~/.cache/voxcast/data): skipping {rel} (run scripts/fetch-data)");
        return None;
    };
    let p = root.join(rel);
    if !p.exists() {
        eprintln!(
            "note: {} absent: skipping (run scripts/fetch-data)",
            p.display()
        );
        return None;
    }
    Some(p)
}

fn load(rel: &str) -> Option<VolumeFile> {
    let p = data(rel)?;
    Some(read(&p, &ReadOptions::default()).unwrap_or_else(|e| panic!("{rel}: {e}")))
}

fn at(f: &VolumeFile, p: [usize; 3]) -> f64 {
    let g = f.volume.grid();
    f.volume.data().get_f32(g.index(p[0], p[1], p[2])) as f64
}

fn assert_affine(f: &VolumeFile, want: [[f64; 4]; 3], tol: f64) {
    let a = f.affine_lps();
    for r in 0..3 {
        for c in 0..4 {
            assert!(
                (a[r][c] - want[r][c]).abs() < tol,
                "affine_lps[{r}][{c}] = {} expected {} (whole: {a:?})",
                a[r][c],
                want[r][c]
            );
        }
    }
}

/// Checks dims, type, a few voxels and the statistics.
fn check(
    f: &VolumeFile,
    dims: [usize; 3],
    t: VoxelType,
    values: &[([usize; 3], f64)],
    min: f64,
    max: f64,
    mean: f64,
) {
    assert_eq!(f.volume.grid().dims, dims);
    assert_eq!(f.volume.data().voxel_type(), t);
    for (p, v) in values {
        assert_eq!(at(f, *p), *v, "voxel {p:?}");
    }
    assert_eq!(f.volume.range().min, min);
    assert_eq!(f.volume.range().max, max);
    let m = voxcast::volume::mean(&f.volume);
    assert!(
        (m - mean).abs() < 1e-6 * mean.abs().max(1.0),
        "mean {m} expected {mean}"
    );
}

#[test]
fn ct_chest_nifti() {
    let Some(f) = load("ct-chest/example_ct.nii.gz") else {
        return;
    };
    assert_eq!(f.format, Format::Nifti1);
    check(
        &f,
        [233, 167, 191],
        VoxelType::I16,
        &[
            ([0, 0, 0], -1002.0),
            ([232, 166, 190], -919.0),
            ([116, 83, 95], 561.0),
            ([77, 111, 47], -499.0),
            ([232, 0, 95], -996.0),
        ],
        -1094.0,
        3343.0,
        -329.76638364284395,
    );
    // sform (code 2): RAS diag(-1.5, -1.5, 1.5) → LPS diag(1.5, 1.5, 1.5)
    assert_affine(
        &f,
        [
            [1.5, 0.0, 0.0, -179.658203125],
            [0.0, 1.5, 0.0, -275.158203125],
            [0.0, 0.0, 1.5, 540.2000122070312],
        ],
        1e-4,
    );
    assert_eq!(f.orientation(), "LPS, axial");
    assert!(f.rescale.is_none());
}

#[test]
fn mri_head_colin27() {
    let Some(f) = load("mri-head/ch2.nii.gz") else {
        return;
    };
    check(
        &f,
        [181, 217, 181],
        VoxelType::U8,
        &[
            ([0, 0, 0], 0.0),
            ([180, 216, 180], 0.0),
            ([90, 108, 90], 33.0),
            ([60, 144, 45], 78.0),
            ([180, 0, 90], 0.0),
        ],
        0.0,
        254.0,
        44.61177355282364,
    );
    assert_affine(
        &f,
        [
            [-1.0, 0.0, 0.0, 90.0],
            [0.0, -1.0, 0.0, 125.0],
            [0.0, 0.0, 1.0, -71.0],
        ],
        1e-5,
    );
    assert_eq!(f.orientation(), "RAS, axial");
}

#[test]
fn t1_small_coronal() {
    let Some(f) = load("t1-small/KmeansTest_T1UCharRaw.nii.gz") else {
        return;
    };
    check(
        &f,
        [128, 128, 62],
        VoxelType::I16,
        &[
            ([0, 0, 0], 0.0),
            ([127, 127, 61], 0.0),
            ([64, 64, 31], 97.0),
            ([42, 85, 15], 38.0),
            ([127, 0, 31], 0.0),
        ],
        0.0,
        255.0,
        19.229813114289314,
    );
    // sform: j runs superior, k anterior (slices are coronal)
    assert_affine(
        &f,
        [
            [2.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, -3.0, 254.0],
            [0.0, 2.0, 0.0, 0.0],
        ],
        1e-5,
    );
    assert_eq!(f.orientation(), "LSA, coronal");
}

#[test]
fn mr_nrrd_brain_and_breast() {
    if let Some(f) = load("mr-nrrd/brain1_image.nrrd") {
        check(
            &f,
            [256, 256, 25],
            VoxelType::I16,
            &[
                ([0, 0, 0], 0.0),
                ([255, 255, 24], 0.0),
                ([128, 128, 12], 526.0),
                ([85, 170, 6], 417.0),
                ([255, 0, 12], 0.0),
            ],
            0.0,
            3057.0,
            385.6564080810547,
        );
        // LPS with a negative j axis (pynrrd's space directions and origin)
        assert_affine(
            &f,
            [
                [0.78125, 0.0, 0.0, -99.609375],
                [0.0, -0.78125, 0.0, 99.609375],
                [0.0, 0.0, 6.5, -78.0],
            ],
            1e-9,
        );
        assert_eq!(f.orientation(), "LAS, axial");
    }
    if let Some(f) = load("mr-nrrd/breast1_image.nrrd") {
        check(
            &f,
            [45, 120, 21],
            VoxelType::I16,
            &[
                ([0, 0, 0], 86.0),
                ([44, 119, 20], 49.0),
                ([22, 60, 10], 61.0),
                ([15, 80, 5], 60.0),
                ([44, 0, 10], 71.0),
            ],
            6.0,
            248.0,
            63.380440917107585,
        );
        assert_affine(
            &f,
            [
                [0.664062, 0.0, 0.0, -116.54304],
                [0.0, 0.664062, 0.0, -48.144654],
                [0.0, 0.0, 2.1, 9.45],
            ],
            1e-9,
        );
    }
}

#[test]
fn cryo_em_map() {
    let Some(f) = load("cryo-em/EMD-3197.map") else {
        return;
    };
    assert_eq!(f.format, Format::Mrc);
    check(
        &f,
        [20, 20, 20],
        VoxelType::F32,
        &[
            ([0, 0, 0], -1.8013091087341309),
            ([10, 10, 10], 0.12517012655735016),
            ([19, 19, 19], 1.3078573942184448),
            ([11, 7, 3], 4.0759453773498535),
        ],
        -4.1337456703186035,
        5.576736927032471,
        0.7836120336436434,
    );
    let g = f.volume.grid();
    assert!((g.spacing[0] - 11.4).abs() < 1e-5);
    // origin field is 0, nxstart = -2: origin x = -2 × 11.4 Å (the ChimeraX rule)
    assert!(
        (g.origin[0] + 22.8).abs() < 1e-4 && g.origin[1] == 0.0 && g.origin[2] == 0.0,
        "{:?}",
        g.origin
    );
}

/// The values pydicom (with pylibjpeg for JPEG 2000) gives for MR_small in every syntax.
const MR_SMALL: [([usize; 3], f64); 5] = [
    ([0, 0, 0], 905.0),
    ([63, 63, 0], 862.0),
    ([32, 32, 0], 182.0),
    ([21, 42, 0], 230.0),
    ([63, 0, 0], 328.0),
];
const EMRI: [([usize; 3], f64); 5] = [
    ([0, 0, 0], 31.0),
    ([63, 63, 9], 147.0),
    ([32, 32, 5], 66.0),
    ([21, 42, 2], 192.0),
    ([63, 0, 5], 12.0),
];

#[test]
fn ct_chest_dicom_series_jpeg2000() {
    let Some(f) = load("ct-chest/example_ct_dicom") else {
        return;
    };
    assert_eq!(f.format, Format::Dicom);
    assert_eq!(f.modality.as_deref(), Some("CT"), "(0008,0060) Modality");
    // uint16 stored, intercept -1024: int16 Hounsfield units
    check(
        &f,
        [512, 512, 20],
        VoxelType::I16,
        &[
            ([0, 0, 0], -1024.0),
            ([511, 511, 19], -1024.0),
            ([256, 256, 10], -47.0),
            ([170, 341, 5], 68.0),
            ([511, 0, 10], -1024.0),
        ],
        -1024.0,
        1839.0,
        -624.1259267807006,
    );
    // spacing from the positions (2 mm), not SliceThickness (3 mm); SimpleITK's affine
    assert_affine(
        &f,
        [
            [0.9765625, 0.0, 0.0, -249.51171875],
            [0.0, 0.9765625, 0.0, -437.51171875],
            [0.0, 0.0, 2.0, -804.5],
        ],
        1e-9,
    );
    assert_eq!(f.orientation(), "LPS, axial");
    let r = f.rescale.unwrap();
    assert_eq!(
        (r.slope, r.intercept, r.stored, r.result),
        (1.0, -1024.0, VoxelType::U16, VoxelType::I16)
    );
}

#[test]
fn dicom_gap_policy_on_the_ct_series() {
    let Some(src) = data("ct-chest/example_ct_dicom") else {
        return;
    };
    let mut files: Vec<_> = std::fs::read_dir(&src)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let tmp = std::env::temp_dir().join(format!("voxcast-gap-{}", std::process::id()));
    // one slice missing: a 4 mm gap among 2 mm ones is refused, naming the files
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    for (i, f) in files.iter().enumerate() {
        if i != 7 {
            std::fs::copy(f, tmp.join(f.file_name().unwrap())).unwrap();
        }
    }
    let e = read(&tmp, &ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("irregular") && e.contains("4.0000 mm"), "{e}");
    // positions jittered by ±0.02 mm (1 %): loads at the mean spacing with a warning
    use dicom_core::{DataElement, PrimitiveValue, VR};
    for (i, f) in files.iter().enumerate() {
        let mut o = dicom_object::open_file(f).unwrap();
        let p = o
            .element(dicom_dictionary_std::tags::IMAGE_POSITION_PATIENT)
            .unwrap()
            .to_multi_float64()
            .unwrap();
        let jitter = if i % 2 == 0 { 0.02 } else { -0.02 };
        let v = format!(
            "{}\\{}\\{}",
            p[0],
            p[1],
            p[2] + if i == 0 || i == files.len() - 1 {
                0.0
            } else {
                jitter
            }
        );
        o.put(DataElement::new(
            dicom_dictionary_std::tags::IMAGE_POSITION_PATIENT,
            VR::DS,
            PrimitiveValue::from(v),
        ));
        o.write_to_file(tmp.join(f.file_name().unwrap())).unwrap();
    }
    let f = read(&tmp, &ReadOptions::default()).unwrap();
    assert_eq!(f.volume.grid().dims[2], 20);
    assert!((f.volume.grid().spacing[2] - 2.0).abs() < 1e-9);
    assert!(
        f.warnings.iter().any(|w| w.contains("gaps vary")),
        "{:?}",
        f.warnings
    );
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn dicom_small_single_files_every_syntax() {
    for name in [
        "MR_small.dcm",
        "MR_small_RLE.dcm",
        "MR_small_jp2klossless.dcm",
        "MR_small_bigendian.dcm",
    ] {
        let Some(f) = load(&format!("dicom-small/{name}")) else {
            return;
        };
        check(
            &f,
            [64, 64, 1],
            VoxelType::I16,
            &MR_SMALL,
            127.0,
            2145.0,
            518.88134765625,
        );
        let g = f.volume.grid();
        assert_eq!(g.spacing[0], 0.3125, "{name}");
        assert_eq!(g.origin, [-83.9063, -91.2, 6.6406], "{name}");
    }
    let Some(f) = load("dicom-small/CT_small.dcm") else {
        return;
    };
    check(
        &f,
        [128, 128, 1],
        VoxelType::I16,
        &[
            ([0, 0, 0], -849.0),
            ([127, 127, 0], -115.0),
            ([64, 64, 0], 904.0),
            ([42, 85, 0], 47.0),
            ([127, 0, 0], -808.0),
        ],
        -896.0,
        1167.0,
        -119.0738525390625,
    );
    assert!((f.volume.grid().spacing[0] - 0.661468).abs() < 1e-9);
}

#[test]
fn dicom_small_multiframe_every_syntax() {
    for name in [
        "emri_small.dcm",
        "emri_small_RLE.dcm",
        "emri_small_big_endian.dcm",
        "emri_small_jpeg_2k_lossless.dcm",
        "emri_small_jpeg_ls_lossless.dcm",
    ] {
        let Some(f) = load(&format!("dicom-small/{name}")) else {
            return;
        };
        check(
            &f,
            [64, 64, 10],
            VoxelType::U16,
            &EMRI,
            0.0,
            467.0,
            109.69912109375,
        );
        // no positions or pixel spacing in these files: SpacingBetweenSlices 1.2 along k
        assert!((f.volume.grid().spacing[2] - 1.2).abs() < 1e-9, "{name}");
        assert!(!f.oriented);
    }
}

#[test]
fn dicomdir_folder_picks_the_largest_series() {
    let Some(f) = load("dicom-small/dicomdirtests") else {
        return;
    };
    assert_eq!(f.format, Format::Dicom);
    assert!(
        f.warnings.iter().any(|w| w.contains("series")),
        "{:?}",
        f.warnings
    );
    // the 5-slice CT "SmartScore" series at 2.5 mm (the 7-file MR series mixes orientations
    // and the 4-slice CT2 series has a 200 mm gap)
    assert_eq!(f.volume.grid().dims[2], 5);
    assert!(
        (f.volume.grid().spacing[2] - 2.5).abs() < 1e-6,
        "{:?}",
        f.volume.grid()
    );
}

#[test]
fn geology_vti_int64_cell_data() {
    let Some(f) = load("geology-vti/channels.vti") else {
        return;
    };
    assert_eq!(f.format, Format::VtkXml);
    assert_eq!(f.stored_type, "int64");
    // facies 0..4 fit int32; VTK's cell array, indexed x fastest
    check(
        &f,
        [250, 250, 100],
        VoxelType::I32,
        &[
            ([0, 0, 0], 2.0),
            ([249, 249, 99], 0.0),
            ([125, 125, 50], 0.0),
            ([83, 166, 25], 0.0),
            ([249, 0, 50], 0.0),
            ([17, 201, 63], 1.0),
        ],
        0.0,
        4.0,
        0.27347072,
    );
    assert_eq!(f.volume.grid().origin, [0.5, 0.5, 0.5]);
    assert!(f.warnings.iter().any(|w| w.contains("cell")));
}

/// MIP and MinIP skipping on real data: the CT (i16, 233×167×191) renders bit-identically
/// with and without it, in both modes, with fewer samples for MIP.
#[test]
fn ct_projection_skipping_changes_no_pixel() {
    let Some(f) = load("ct-chest/example_ct.nii.gz") else {
        return;
    };
    let volume = std::sync::Arc::new(f.volume);
    let text = include_str!("../../../bench/scenes/ct-chest-bone.json");
    let mut scene =
        voxcast::Scene::from_json(text, std::path::Path::new("ct-chest-bone.json")).unwrap();
    scene.image.width = 96;
    scene.image.height = 96;
    // MinIP under the bone transfer function would show air, which it makes transparent: it
    // gets the MIP scene's grey ramp (opaque everywhere) instead.
    let ramp = voxcast::Scene::from_json(
        include_str!("../../../bench/scenes/ml256-mip.json"),
        std::path::Path::new("ml256-mip.json"),
    )
    .unwrap()
    .transfer_function;
    for mode in [voxcast::scene::Mode::Mip, voxcast::scene::Mode::Minip] {
        scene.render.mode = mode;
        if mode == voxcast::scene::Mode::Minip {
            scene.transfer_function = ramp.clone();
        }
        let frame = |ess: bool| {
            let mut s = scene.clone();
            s.render.acceleration.ess = ess;
            voxcast::Renderer::new(&s, volume.clone(), 2)
                .unwrap()
                .render(None)
        };
        let (plain, skipped) = (frame(false), frame(true));
        assert!(plain.image.pixels.iter().any(|p| p.w > 0.0), "{mode:?}");
        assert_eq!(
            plain.image, skipped.image,
            "{mode:?}: skipping moved a pixel"
        );
        eprintln!(
            "{mode:?}: {:.1}% of the samples",
            100.0 * skipped.samples as f64 / plain.samples as f64
        );
        if mode == voxcast::scene::Mode::Mip {
            assert!(skipped.samples < plain.samples);
        }
    }
}
