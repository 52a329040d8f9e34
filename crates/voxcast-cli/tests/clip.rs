//! The clipping flags and scene keys from the command line: they reach the scene, cut the
//! image, and bad values fail with the flag or key named.

mod common;
use common::read_png;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn voxcast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(args)
        .output()
        .expect("voxcast runs")
}

fn scene() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench/scenes/ml41-trilinear.json")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-clip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn render(extra: &[&str], out: &Path) -> Output {
    let scene = scene();
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "--size",
        "32x32",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    voxcast(&args)
}

#[test]
fn crop_and_plane_flags_reach_the_scene_and_cut_the_image() {
    let (plain, cut, saved) = (tmp("plain.png"), tmp("cut.png"), tmp("cut.json"));
    let o = render(&[], &plain);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = render(
        &[
            "--crop",
            "0,40,0,40,0,20",
            "--crop-space",
            "index",
            "--clip-plane",
            "1,0,0,0.2",
            "--clip-plane",
            "-0.5,-1,0,0.5",
            "--cut-faces",
            "--save-scene",
            saved.to_str().unwrap(),
        ],
        &cut,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    let clip = &s["render"]["clip"];
    assert_eq!(clip["crop"]["space"], "index");
    assert_eq!(clip["crop"]["bounds"][5], 20.0);
    assert_eq!(clip["planes"][1][0], -0.5);
    assert_eq!(clip["cut_faces"], true);
    // The saved scene renders the same image as the flags did.
    let again = tmp("again.png");
    let o = voxcast(&[
        "render",
        saved.to_str().unwrap(),
        "-o",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(read_png(&cut).3, read_png(&again).3);
    // Clipping removes light: no pixel gains opacity beyond early termination's 1 − 0.99
    // (a ray that starts later stops at a different sample), and some lose it.
    let (a, b) = (read_png(&plain), read_png(&cut));
    assert_eq!(a.2, 4);
    let alpha = |p: &Vec<u8>| p.chunks(4).map(|c| c[3]).collect::<Vec<_>>();
    let (aa, ba) = (alpha(&a.3), alpha(&b.3));
    assert!(aa.iter().zip(&ba).all(|(x, y)| *y as i32 <= *x as i32 + 3));
    assert!(aa.iter().zip(&ba).filter(|(x, y)| y < x).count() > 50);
}

#[test]
fn bad_clipping_flags_and_keys_are_named() {
    let out = tmp("bad.png");
    for (args, want) in [
        (vec!["--crop", "0,1,2"], "--crop 0,1,2: expected 6 numbers"),
        (vec!["--crop", "0,1,0,1,1,0"], "z0 = 1 must be below z1 = 0"),
        (vec!["--clip-plane", "0,0,0,1"], "render.clip.planes[0]"),
        (vec!["--clip-plane", "1,x,0,1"], "--clip-plane 1,x,0,1"),
        (vec!["--crop-space", "index"], "there is no crop box"),
        (
            vec!["--crop", "0,1,0,1,0,1", "--crop-space", "voxel"],
            "--crop-space voxel",
        ),
    ] {
        let o = render(&args, &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(
            err.contains(want) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
    let text = std::fs::read_to_string(scene()).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["render"]["clip"] = serde_json::json!({"planes": [[1, 0, 0, 0]], "cut_face": true});
    let path = tmp("bad-clip.json");
    std::fs::write(&path, v.to_string()).unwrap();
    let o = voxcast(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("render.clip") && err.contains("cut_face"),
        "{err}"
    );
}
