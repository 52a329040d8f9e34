//! `voxcast classify` end to end: a nested-sphere phantom with known fractions written as
//! NRRD, classified by the binary; the fractions file, the report and the labels checked.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use voxcast::material::phantom::{score, NestedSpheres};

fn voxcast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(args)
        .output()
        .expect("run voxcast")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-classify-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Reads a float32 `.npy`: (shape, values).
fn read_npy_f32(path: &Path) -> (Vec<usize>, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!((10 + len) % 64, 0, "header aligned to 64 bytes");
    let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
    assert!(header.contains("'descr': '<f4'") && header.contains("'fortran_order': False"));
    let shape = header
        .split("'shape': (")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap();
    let shape: Vec<usize> = shape
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().unwrap())
        .collect();
    let values = bytes[10 + len..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    (shape, values)
}

#[test]
fn classify_writes_fractions_report_and_labels() {
    let dir = scratch("phantom");
    let p = NestedSpheres {
        size: 40,
        radii: [15.0, 8.0],
        values: [0.0, 100.0, 200.0],
        noise: 4.0,
        seed: 3,
    }
    .build()
    .unwrap();
    let input = dir.join("phantom.nrrd");
    voxcast_io::write(&input, &p.volume, &Default::default()).unwrap();
    let (out, report, labels, plot) = (
        dir.join("f.npy"),
        dir.join("r.json"),
        dir.join("l.nrrd"),
        dir.join("fit.png"),
    );
    let o = voxcast(&[
        "classify",
        input.to_str().unwrap(),
        "--materials",
        "3",
        "-o",
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--labels",
        labels.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (shape, f) = read_npy_f32(&out);
    assert_eq!(shape, vec![40, 40, 40, 3]);
    for v in f.chunks(3) {
        assert!((v.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    }
    let s = score(&f, &p.fractions, 3);
    assert!(s.boundary_error <= 0.06, "{s:?}");
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r, printed, "the report file is what was printed");
    let means: Vec<f64> = r["materials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["mean"].as_f64().unwrap())
        .collect();
    for (m, t) in means.iter().zip([0.0, 100.0, 200.0]) {
        assert!((m - t).abs() < 1.5, "{means:?}");
    }
    let l = voxcast_io::read(&labels, &Default::default())
        .unwrap()
        .volume;
    assert_eq!(l.grid().dims, [40, 40, 40]);
    assert_eq!(l.data().voxel_type(), voxcast::VoxelType::U8);
    assert_eq!(l.data().get_f32((20 * 40 + 20) * 40 + 20), 2.0);
    assert_eq!(&std::fs::read(&plot).unwrap()[1..4], b"PNG");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn classify_refuses_bad_arguments_clearly() {
    let dir = scratch("bad");
    let input = dir.join("v.nrrd");
    let v = NestedSpheres {
        size: 8,
        radii: [3.0, 1.5],
        values: [0.0, 1.0, 2.0],
        noise: 0.0,
        seed: 1,
    }
    .build()
    .unwrap()
    .volume;
    voxcast_io::write(&input, &v, &Default::default()).unwrap();
    let i = input.to_str().unwrap();
    let out = dir.join("f.npy");
    let o = out.to_str().unwrap();
    for (args, expect) in [
        (
            vec!["classify", i, "--materials", "0", "-o", o],
            "--materials",
        ),
        (
            vec!["classify", i, "--materials", "3", "--init", "mri", "-o", o],
            "--init",
        ),
        (
            vec!["classify", i, "--materials", "6", "--init", "ct", "-o", o],
            "ct start",
        ),
        (
            vec!["classify", i, "--materials", "3", "-o", i],
            "overwrite the input",
        ),
        (
            vec!["classify", "/nonexistent.nrrd", "--materials", "3", "-o", o],
            "nonexistent",
        ),
    ] {
        let r = voxcast(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            !r.status.success() && err.contains(expect),
            "{args:?}: {err}"
        );
    }
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
