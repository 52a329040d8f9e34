//! The label-map flags (`--labels`, `--label-mode`, `--label-interpolation`) end to end: they
//! draw the labels as the scene key does, the volume alone can be the label map, and bad
//! values and files fail naming the flag, the key or the file.

mod common;
use common::read_png;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use voxcast::{Grid, Volume};

const N: usize = 24;

fn voxcast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(args)
        .output()
        .expect("voxcast runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-labels-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Two balls: label 1 at x = 7, label 2 at x = 17; the image is 100 inside either.
fn write_balls(dir: &Path) -> (PathBuf, PathBuf) {
    let mut ids = vec![0u8; N * N * N];
    for z in 0..N {
        for y in 0..N {
            for x in 0..N {
                let d = |cx: i32| {
                    (x as i32 - cx).pow(2) + (y as i32 - 12).pow(2) + (z as i32 - 12).pow(2)
                };
                let at = x + N * (y + N * z);
                if d(7) <= 25 {
                    ids[at] = 1;
                } else if d(17) <= 25 {
                    ids[at] = 2;
                }
            }
        }
    }
    let image: Vec<u8> = ids.iter().map(|&i| if i > 0 { 100 } else { 0 }).collect();
    let grid = Grid::new([N; 3], [1.0; 3], [0.0; 3]).unwrap();
    let (img, seg) = (dir.join("image.nrrd"), dir.join("seg.nrrd"));
    let opts = voxcast_io::WriteOptions::default();
    voxcast_io::write(&img, &Volume::from_vec(grid, image).unwrap(), &opts).unwrap();
    voxcast_io::write(&seg, &Volume::from_vec(grid, ids).unwrap(), &opts).unwrap();
    (img, seg)
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "voxcast failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn stderr(out: &Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The orthographic view along z (the scene key's camera), 48² pixels.
const VIEW: &[&str] = &[
    "--size",
    "48x48",
    "--projection",
    "orthographic",
    "--threads",
    "1",
];

fn render(args: &[&str], out: &Path) -> Vec<u8> {
    let mut a = vec!["render"];
    a.extend_from_slice(args);
    a.extend_from_slice(VIEW);
    a.extend_from_slice(&["-o", out.to_str().unwrap()]);
    ok(&voxcast(&a));
    read_png(out).3
}

#[test]
fn the_flags_draw_the_labels_as_the_scene_key_does() {
    let dir = scratch("flags");
    let (img, seg) = write_balls(&dir);
    let scene = dir.join("scene.json");
    let by_flags = render(
        &[
            img.to_str().unwrap(),
            "--labels",
            seg.to_str().unwrap(),
            "--label-mode",
            "labels",
            "--save-scene",
            scene.to_str().unwrap(),
        ],
        &dir.join("flags.png"),
    );
    // Both palette colours appear: the two balls, each its own colour.
    let colours: std::collections::BTreeSet<[u8; 3]> = by_flags
        .chunks_exact(4)
        .filter(|p| p[3] > 250)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    assert!(colours.len() >= 2, "two labels, two colours: {colours:?}");

    // The flags became the scene's `labels` key, which renders the same image.
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&scene).unwrap()).unwrap();
    let labels = &saved["labels"];
    assert_eq!(labels["mode"], "labels");
    assert!(
        labels["source"].as_str().unwrap().ends_with("seg.nrrd"),
        "{labels}"
    );
    let by_key = render(&[scene.to_str().unwrap()], &dir.join("key.png"));
    assert_eq!(by_flags, by_key, "flags and scene key give the same image");

    let nearest = render(
        &[
            img.to_str().unwrap(),
            "--labels",
            seg.to_str().unwrap(),
            "--label-mode",
            "labels",
            "--label-interpolation",
            "nearest",
        ],
        &dir.join("nearest.png"),
    );
    assert_ne!(
        by_flags, nearest,
        "nearest boundaries are staircases, smooth ones round"
    );
}

#[test]
fn a_label_file_alone_is_drawn_as_its_labels() {
    let dir = scratch("alone");
    let (img, seg) = write_balls(&dir);
    let alone = render(
        &[seg.to_str().unwrap(), "--label-mode", "labels"],
        &dir.join("alone.png"),
    );
    let over = render(
        &[
            img.to_str().unwrap(),
            "--labels",
            seg.to_str().unwrap(),
            "--label-mode",
            "labels",
        ],
        &dir.join("over.png"),
    );
    assert_eq!(
        alone, over,
        "the labels alone do not depend on an image under them"
    );
    // Colorize draws the image's opacity: a different picture.
    let colorize = render(
        &[
            img.to_str().unwrap(),
            "--labels",
            seg.to_str().unwrap(),
            "--label-mode",
            "colorize",
        ],
        &dir.join("colorize.png"),
    );
    assert_ne!(alone, colorize);
}

#[test]
fn bad_label_flags_and_files_are_named() {
    let dir = scratch("errors");
    let (img, seg) = write_balls(&dir);
    let out = dir.join("x.png");
    // A label map on another grid, and ids that are not whole numbers.
    let (small, frac) = (dir.join("small.nrrd"), dir.join("fractions.nrrd"));
    let write = |path: &Path, volume: Volume| {
        voxcast_io::write(path, &volume, &Default::default()).unwrap()
    };
    let grid = |z: usize| Grid::new([N, N, z], [1.0; 3], [0.0; 3]).unwrap();
    write(
        &small,
        Volume::from_vec(grid(N - 1), vec![1u8; N * N * (N - 1)]).unwrap(),
    );
    write(
        &frac,
        Volume::from_vec(grid(N), vec![0.5f32; N * N * N]).unwrap(),
    );
    let (img, seg) = (img.to_str().unwrap(), seg.to_str().unwrap());
    let missing = dir.join("missing.nrrd");
    let cases: [(&[&str], &str); 5] = [
        (
            &["--labels", seg, "--label-mode", "paint"],
            "--label-mode paint",
        ),
        (
            &["--labels", seg, "--label-interpolation", "cubic"],
            "--label-interpolation cubic",
        ),
        (&["--labels", missing.to_str().unwrap()], "missing.nrrd"),
        (&["--labels", small.to_str().unwrap()], "labels.source"),
        (&["--labels", frac.to_str().unwrap()], "labels.source"),
    ];
    for (flags, named) in cases {
        let mut args = vec!["render", img];
        args.extend_from_slice(flags);
        args.extend_from_slice(&["-o", out.to_str().unwrap()]);
        let e = stderr(&voxcast(&args));
        assert!(e.contains(named), "{flags:?}: {e}");
    }
    assert!(!out.exists(), "no image written on a failure");
}
