//! `voxcast info --histogram2d`: the joint histogram's PNG, and its refusals.

mod common;
use common::read_png;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-h2d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn info_writes_the_joint_histogram_on_a_log_scale() {
    let scene =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench/scenes/ml41-trilinear.json");
    let out = tmp("h2d.png");
    let o = Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args([
            "info",
            scene.to_str().unwrap(),
            "--histogram2d",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("histogram2d: 256×256 bins"), "{stdout}");
    let (w, h, channels, pixels) = read_png(&out);
    assert_eq!((w, h, channels), (256, 256, 1));
    // The fullest bin is white; Marschner–Lobb's values spread over many bins.
    assert_eq!(pixels.iter().copied().max(), Some(255));
    assert!(pixels.iter().filter(|&&p| p > 0).count() > 1000);
    // No temporary file is left beside the output.
    let left: Vec<_> = std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    let bad = Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(["info", "--demo", "--histogram2d", "/no/such/dir/h.png"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        !bad.status.success() && err.contains("--histogram2d /no/such/dir/h.png"),
        "{err}"
    );
}
