//! The real data sets fetched by `scripts/fetch-data` into `$VOXCAST_DATA`, checked against
//! values recorded once from independent readers (nibabel 5, pynrrd 1, mrcfile 1.5,
//! VTK 9, pydicom 3 / SimpleITK 2; see `tests/reference/record.py`). Each test skips (prints a
//! note and passes) when its data set is absent, so the suite also runs offline.

use std::path::PathBuf;

use voxcast::VoxelType;
use voxcast_io::{read, Format, ReadOptions, VolumeFile};

fn data(rel: &str) -> Option<PathBuf> {
    let Some(root) = std::env::var_os("VOXCAST_DATA") else {
        eprintln!("note: VOXCAST_DATA not set: skipping {rel} (run scripts/fetch-data)");
        return None;
    };
    let p = PathBuf::from(root).join(rel);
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
