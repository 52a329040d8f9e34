//! A person's first commands: a volume file or folder given straight to `render`, `bench` and
//! `info`, without a scene; what a file that is neither gets told.

mod common;
use common::read_png;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn voxcast_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("voxcast runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh folder for one test.
fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-first-use-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// An attached NRRD in LPS millimetres: int16 CT-like values (air −1000 outside a cylinder
/// of soft tissue, 40, around a bony core, 1200), `dims` grid points.
fn write_ct_nrrd(path: &Path, dims: [usize; 3]) {
    let [nx, ny, nz] = dims;
    let mut bytes = format!(
        "NRRD0004\ntype: int16\ndimension: 3\nsizes: {nx} {ny} {nz}\nendian: little\nencoding: raw\nspace: left-posterior-superior\nspace directions: (0.8,0,0) (0,0.8,0) (0,0,1.5)\nspace origin: (-10,-10,0)\n\n"
    )
    .into_bytes();
    let (cx, cy) = ((nx as f32 - 1.0) / 2.0, (ny as f32 - 1.0) / 2.0);
    for _k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let r = ((i as f32 - cx).powi(2) + (j as f32 - cy).powi(2)).sqrt() / cx;
                let v: i16 = if r < 0.3 {
                    1200
                } else if r < 0.8 {
                    40
                } else {
                    -1000
                };
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn a_volume_file_renders_as_a_first_command() {
    let dir = folder("ct");
    write_ct_nrrd(&dir.join("ct.nrrd"), [24, 24, 16]);
    let o = voxcast_in(&dir, &["render", "ct.nrrd", "--threads", "2"]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    // CT in Hounsfield units (by its values: NRRD names no modality) gets the CT preset, the
    // oriented file an anterior view, and the picture is named after the input.
    assert!(
        err.contains("look like CT in Hounsfield units: preset ct-bone"),
        "{err}"
    );
    assert!(err.contains("anterior"), "{err}");
    let (w, h, channels, pixels) = read_png(&dir.join("ct.png"));
    assert_eq!((w, h, channels), (512, 512, 3), "512², opaque");
    let lit = pixels
        .chunks(3)
        .filter(|p| p.iter().any(|&c| c > 60))
        .count();
    assert!(lit > 512 * 512 / 50, "the bone shows ({lit} lit pixels)");
}

#[test]
fn flags_apply_on_top_of_the_automatic_scene() {
    let dir = folder("flags");
    write_ct_nrrd(&dir.join("ct.nrrd"), [24, 24, 16]);
    let o = voxcast_in(
        &dir,
        &[
            "render",
            "ct.nrrd",
            "--preset",
            "grayscale",
            "--size",
            "64x48",
            "--mode",
            "mip",
            "-o",
            "out.png",
            "--save-scene",
            "saved.json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h, _, _) = read_png(&dir.join("out.png"));
    assert_eq!((w, h), (64, 48));
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("saved.json")).unwrap()).unwrap();
    assert_eq!(saved["transfer_function"]["preset"], "grayscale");
    assert_eq!(saved["render"]["mode"], "mip");
    assert_eq!(saved["camera"]["view"], "anterior");
    // The saved scene names the volume absolutely and renders the same picture from
    // anywhere.
    let source = saved["volume"]["source"].as_str().unwrap();
    assert!(Path::new(source).is_absolute(), "{source}");
    let elsewhere = folder("flags-elsewhere");
    std::fs::copy(dir.join("saved.json"), elsewhere.join("saved.json")).unwrap();
    let o = voxcast_in(&elsewhere, &["render", "saved.json", "-o", "again.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        read_png(&elsewhere.join("again.png")),
        read_png(&dir.join("out.png")),
        "the saved scene reproduces the render"
    );
}

#[test]
fn bench_and_info_take_a_volume_file_too() {
    let dir = folder("bench");
    write_ct_nrrd(&dir.join("ct.nrrd"), [16, 16, 8]);
    let o = voxcast_in(
        &dir,
        &[
            "bench", "ct.nrrd", "--frames", "1", "--warmup", "0", "--size", "32",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("median_ms="));
    let o = voxcast_in(&dir, &["info", "ct.nrrd"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("16 × 16 × 8"));
}

#[test]
fn a_scene_is_known_by_its_content_whatever_its_name() {
    let dir = folder("scene-name");
    let scene = r#"{"volume": {"source": "sphere", "size": [16, 16, 16]},
                    "transfer_function": {"preset": "grayscale"},
                    "image": {"width": 32, "height": 32}}"#;
    std::fs::write(dir.join("view.scene"), scene).unwrap();
    let o = voxcast_in(&dir, &["render", "view.scene"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_png(&dir.join("view.png")).0, 32);
}

#[test]
fn a_file_that_is_neither_scene_nor_volume_is_told_so() {
    let dir = folder("neither");
    std::fs::write(dir.join("notes.txt"), "shopping list: milk, eggs\n").unwrap();
    let o = voxcast_in(&dir, &["render", "notes.txt"]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("notes.txt is neither a scene (JSON) nor a volume voxcast reads"),
        "{err}"
    );
    assert!(!err.contains("UTF-8"), "{err}");
    assert!(!dir.join("notes.png").exists(), "nothing written");
    let o = voxcast_in(&dir, &["render", "missing.nii.gz"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("missing.nii.gz"), "{}", stderr(&o));
}

#[test]
fn a_single_slice_is_written_as_a_windowed_picture() {
    let dir = folder("slice");
    write_ct_nrrd(&dir.join("slice.nrrd"), [20, 12, 1]);
    let o = voxcast_in(&dir, &["render", "slice.nrrd"]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("single slice"), "{err}");
    let (w, h, channels, pixels) = read_png(&dir.join("slice.png"));
    assert_eq!(
        (w, h, channels),
        (20, 12, 3),
        "the slice at its own resolution"
    );
    // Air black, bone white, tissue between.
    let at = |i: usize, j: usize| pixels[3 * (i + 20 * j)];
    assert_eq!(at(0, 0), 0);
    assert_eq!(at(10, 6), 255);
    assert!(at(10, 9) > 0 && at(10, 9) < 255, "{}", at(10, 9));
}

/// The fetched data sets (scripts/fetch-data), each a first command; skipped when absent.
#[test]
fn every_fetched_data_set_renders_as_a_first_command() {
    let data = voxcast::scene::data_dir();
    let inputs = [
        "ct-chest/example_ct.nii.gz",
        "ct-chest/example_ct_dicom",
        "mri-head/ch2.nii.gz",
        "t1-small/KmeansTest_T1UCharRaw.nii.gz",
        "mr-nrrd/brain1_image.nrrd",
        "cryo-em/EMD-3197.map",
        "geology-vti/channels.vti",
        "dicom-small/CT_small.dcm",
        "dicom-small/emri_small.dcm",
    ];
    let present: Vec<&str> = inputs
        .iter()
        .copied()
        .filter(|p| data.join(p).exists())
        .collect();
    if present.is_empty() {
        eprintln!(
            "skipped: no fetched data sets in {} (scripts/fetch-data)",
            data.display()
        );
        return;
    }
    let dir = folder("fetched");
    for input in present {
        let path = data.join(input);
        let o = voxcast_in(
            &dir,
            &[
                "render",
                path.to_str().unwrap(),
                "--size",
                "96",
                "--threads",
                "2",
            ],
        );
        assert!(o.status.success(), "{input}: {}", stderr(&o));
        let png = dir.join(format!(
            "{}.png",
            voxcast_png_stem(path.file_name().unwrap().to_str().unwrap())
        ));
        let (_, _, _, pixels) = read_png(&png);
        assert!(pixels.iter().any(|&c| c > 40), "{input}: blank picture");
        let o = voxcast_in(&dir, &["info", path.to_str().unwrap()]);
        assert!(o.status.success(), "info {input}: {}", stderr(&o));
    }
}

/// The output name `render` gives an input file name.
fn voxcast_png_stem(name: &str) -> String {
    for ext in [".nii.gz", ".nrrd", ".map", ".vti", ".dcm"] {
        if let Some(s) = name.strip_suffix(ext) {
            return s.to_string();
        }
    }
    name.to_string()
}

#[test]
fn view_takes_a_volume_file_with_the_same_automatic_scene() {
    use std::io::BufRead;
    let dir = folder("view");
    write_ct_nrrd(&dir.join("ct.nrrd"), [16, 16, 8]);
    let log = std::fs::File::create(dir.join("stderr.txt")).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(["view", "ct.nrrd", "--size", "32", "--threads", "1"])
        .current_dir(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(log)
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    child.kill().unwrap();
    let _ = child.wait();
    let err = std::fs::read_to_string(dir.join("stderr.txt")).unwrap();
    assert!(line.starts_with("http://127.0.0.1:"), "{line:?}; {err}");
    assert!(err.contains("preset ct-bone"), "{err}");
}
