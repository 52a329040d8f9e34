//! Multi-channel volumes end to end: a 4D NRRD renders with a colour per channel, its saved
//! scene renders the same bytes, channels in separate files render as the one file does,
//! `info` counts them, conversions keep them or refuse, and bad scenes name the key.

mod common;
use common::read_png;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

use voxcast::{Grid, Volume};

const N: usize = 20;

fn voxcast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(args)
        .output()
        .expect("voxcast runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-channels-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "voxcast failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn failed(out: &Output) -> String {
    assert!(
        !out.status.success(),
        "voxcast succeeded where it should fail"
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Two stains: a ball at x = 6 (channel 0) and one at x = 14 (channel 1), u16.
fn stains() -> (Volume, Volume) {
    let grid = Grid::new([N; 3], [0.5; 3], [0.0; 3]).unwrap();
    let ball = |cx: i32| -> Vec<u16> {
        (0..N * N * N)
            .map(|i| {
                let (x, y, z) = ((i % N) as i32, ((i / N) % N) as i32, (i / (N * N)) as i32);
                let d = (x - cx).pow(2) + (y - 10).pow(2) + (z - 10).pow(2);
                if d <= 16 {
                    1000
                } else {
                    20
                }
            })
            .collect()
    };
    (
        Volume::from_vec(grid, ball(6)).unwrap(),
        Volume::from_vec(grid, ball(14)).unwrap(),
    )
}

/// `stains()` as one two-channel NRRD, and as two single-channel ones.
fn write_stains(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let (a, b) = stains();
    let opts = voxcast_io::WriteOptions::default();
    let (both, first, second) = (
        dir.join("both.nrrd"),
        dir.join("a.nrrd"),
        dir.join("b.nrrd"),
    );
    voxcast_io::write(&first, &a, &opts).unwrap();
    voxcast_io::write(&second, &b, &opts).unwrap();
    let two = a.with_channels(vec![Arc::new(b)]).unwrap();
    voxcast_io::write(&both, &two, &opts).unwrap();
    (both, first, second)
}

fn render(args: &[&str], out: &Path) -> Vec<u8> {
    let mut all = vec!["render"];
    all.extend_from_slice(args);
    all.extend(["--size", "48x48", "-o", out.to_str().unwrap()]);
    ok(&voxcast(&all));
    read_png(out).3
}

#[test]
fn a_two_channel_file_renders_a_colour_per_channel_and_its_scene_the_same_bytes() {
    let dir = scratch("auto");
    let (both, _, _) = write_stains(&dir);
    let saved = dir.join("scene.json");
    let out = dir.join("auto.png");
    let mut args = vec![
        both.to_str().unwrap(),
        "--save-scene",
        saved.to_str().unwrap(),
    ];
    let first = render(&args, &out);
    let scene: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    let channels = scene["channels"]
        .as_array()
        .expect("the saved scene has channels");
    assert_eq!(channels.len(), 2);
    // Green and magenta both show: some pixels green over red, some red over green.
    let px: Vec<&[u8]> = first.chunks(4).collect();
    assert!(
        px.iter().any(|p| p[1] > 60 && p[1] > p[0] + 30),
        "a green ball"
    );
    assert!(
        px.iter().any(|p| p[0] > 60 && p[0] > p[1] + 30),
        "a magenta ball"
    );
    args = vec![saved.to_str().unwrap()];
    assert_eq!(render(&args, &dir.join("again.png")), first);
    let info = ok(&voxcast(&["info", both.to_str().unwrap()]));
    assert!(info.contains("channels:    2"), "{info}");
}

#[test]
fn channels_in_separate_files_render_as_one_file_does() {
    let dir = scratch("files");
    let (both, first, second) = write_stains(&dir);
    let tf = |rgb: &str| {
        format!(
            r#"{{"space": "data", "opacity": [[0, 0], [400, 0], [1000, 0.5]], "color": [[0, {rgb}]]}}"#
        )
    };
    let scene = |volume: &Path, second_source: Option<&Path>| {
        let source = second_source.map_or(String::new(), |p| {
            format!(r#""source": "{}", "#, p.display())
        });
        format!(
            r#"{{"volume": {{"source": "{}"}}, "image": {{"width": 48, "height": 48}},
               "channels": [{{"transfer_function": {}}}, {{{source}"transfer_function": {}}}]}}"#,
            volume.display(),
            tf("[0.1, 1, 0.2]"),
            tf("[1, 0.1, 0.9]")
        )
    };
    std::fs::write(dir.join("one.json"), scene(&both, None)).unwrap();
    std::fs::write(dir.join("two.json"), scene(&first, Some(&second))).unwrap();
    let one = render(
        &[dir.join("one.json").to_str().unwrap()],
        &dir.join("one.png"),
    );
    let two = render(
        &[dir.join("two.json").to_str().unwrap()],
        &dir.join("two.png"),
    );
    assert_eq!(one, two);
    assert!(one.chunks(4).any(|p| p[3] > 100), "something is drawn");
    // A channel the file does not have is named.
    let bad = scene(&first, None);
    std::fs::write(dir.join("bad.json"), bad).unwrap();
    let err = failed(&voxcast(&[
        "render",
        dir.join("bad.json").to_str().unwrap(),
        "-o",
        dir.join("x.png").to_str().unwrap(),
    ]));
    assert!(
        err.contains("channels[1].channel") && err.contains("which has 1"),
        "{err}"
    );
}

#[test]
fn conversions_keep_the_channels_or_refuse() {
    let dir = scratch("convert");
    let (both, _, _) = write_stains(&dir);
    let copy = dir.join("copy.nrrd");
    ok(&voxcast(&[
        "convert",
        both.to_str().unwrap(),
        copy.to_str().unwrap(),
    ]));
    let back = voxcast_io::read(&copy, &Default::default()).unwrap().volume;
    assert_eq!(back.channel_count(), 2);
    let nifti = dir.join("x.nii");
    let err = failed(&voxcast(&[
        "convert",
        both.to_str().unwrap(),
        nifti.to_str().unwrap(),
    ]));
    assert!(err.contains("2 channels") && err.contains(".nrrd"), "{err}");
    assert!(!nifti.exists(), "nothing is written on refusal");
}
