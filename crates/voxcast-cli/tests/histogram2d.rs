//! `voxcast info --histogram2d`: the joint histogram's PNG, and its refusals.

mod common;
use common::read_png;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A file in a folder of the test's own (`test`): one test checks that its folder holds no
/// temporary file afterwards, which another test writing beside it would break.
fn tmp(test: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-h2d-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn info_writes_the_joint_histogram_on_a_log_scale() {
    let scene =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench/scenes/ml41-trilinear.json");
    let out = tmp("log", "h2d.png");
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

/// A scene with a 2D transfer function: `info --histogram2d` draws its table over the plot
/// (RGB, tinted where the primitive lies, grey elsewhere), and `render` classifies with it
/// (the image differs from the 1D function's, and a bad primitive is refused naming its key).
#[test]
fn a_two_d_scene_is_drawn_over_the_histogram_and_rendered() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench/scenes/ml41-trilinear.json");
    let mut scene: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&base).unwrap()).unwrap();
    scene["transfer_function"]["two_d"] = serde_json::json!({"primitives": [
        {"kind": "box", "value": [0.6, 0.8], "color": [1, 0, 0], "opacity": 0.5}]});
    let path = tmp("two-d", "two_d.json");
    std::fs::write(&path, scene.to_string()).unwrap();
    let out = tmp("two-d", "h2d-two_d.png");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_voxcast"))
            .args(args)
            .output()
            .unwrap()
    };
    let o = run(&[
        "info",
        path.to_str().unwrap(),
        "--histogram2d",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, h, channels, pixels) = read_png(&out);
    assert_eq!((w, h, channels), (256, 256, 3));
    // Columns 0.6..0.8 of the value axis are red-tinted; column 0.1's bins stay grey.
    let px = |x: usize, y: usize| &pixels[3 * (y * 256 + x)..3 * (y * 256 + x) + 3];
    assert!((0..256).all(|y| px(179, y)[0] > px(179, y)[1]));
    assert!((0..256).all(|y| px(25, y)[0] == px(25, y)[1] && px(25, y)[1] == px(25, y)[2]));
    let two_d = tmp("two-d", "two_d.png");
    let plain = tmp("two-d", "plain.png");
    let o = run(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        two_d.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&[
        "render",
        base.to_str().unwrap(),
        "-o",
        plain.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_ne!(read_png(&two_d).3, read_png(&plain).3);
    scene["transfer_function"]["two_d"]["primitives"][0]["opacity"] = serde_json::json!(2.0);
    std::fs::write(&path, scene.to_string()).unwrap();
    let o = run(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        two_d.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("transfer_function.two_d.primitives[0].opacity"),
        "{err}"
    );
}
