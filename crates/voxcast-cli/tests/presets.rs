//! Imported presets on the command line: `voxcast presets list`, `--preset-file FILE
//! --preset NAME`, and 3D Slicer's CT presets on the chest CT against golden images (when
//! `scripts/fetch-data ct-chest slicer-presets` has run; skipped with a note otherwise).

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

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn err(o: &Output) -> String {
    assert!(
        !o.status.success(),
        "succeeded: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-presets-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A Slicer-format file and a ParaView-format file, values made up for the test (the demo
/// volume's values are 0..1).
fn files(dir: &Path) -> (PathBuf, PathBuf) {
    let xml = dir.join("mine.xml");
    std::fs::write(
        &xml,
        r#"<?xml version="1.0"?>
<MRML>
  <VolumeProperty name="Shells" scalarOpacity="8 0 0 0.45 0 0.5 0.8 0.55 0"
    colorTransfer="8 0 0.2 0.4 1 1 1 0.6 0.2" shade="1" ambient="0.3" diffuse="0.6"
    specular="0.4" specularPower="20" interpolation="1"/>
  <VolumeProperty name="Broken" scalarOpacity="4 0 0" colorTransfer="4 0 1 1 1"/>
</MRML>"#,
    )
    .unwrap();
    let json = dir.join("maps.json");
    std::fs::write(
        &json,
        r#"[{"Name": "Red Blue", "ColorSpace": "Lab", "RGBPoints": [-1, 1, 0, 0, 1, 0, 0, 1]},
            {"Name": "Labels", "IndexedColors": [1, 0, 0]}]"#,
    )
    .unwrap();
    (xml, json)
}

#[test]
fn presets_list_names_each_entry_with_its_kind_and_range() {
    let dir = folder("list");
    let (xml, json) = files(&dir);
    let out = ok(&voxcast(&["presets", "list", xml.to_str().unwrap()]));
    assert!(
        out.contains("3D Slicer volume-rendering presets, 2 entries"),
        "{out}"
    );
    let shells = out.lines().find(|l| l.starts_with("Shells")).unwrap();
    assert!(
        shells.contains("volume") && shells.contains("0 .. 0.55") && shells.contains("shaded"),
        "{shells}"
    );
    let broken = out.lines().find(|l| l.starts_with("Broken")).unwrap();
    assert!(
        broken.contains("unusable") && broken.contains("says 4 values but holds 2"),
        "{broken}"
    );
    let out = ok(&voxcast(&[
        "presets",
        "list",
        json.to_str().unwrap(),
        "--json",
    ]));
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["format"], "paraview");
    assert_eq!(doc["entries"][0]["kind"], "colormap");
    assert_eq!(
        doc["entries"][0]["value_range"],
        serde_json::json!([-1.0, 1.0])
    );
    assert_eq!(doc["entries"][0]["color_space"], "lab");
    assert_eq!(doc["entries"][1]["kind"], "unusable");
    let e = err(&voxcast(&[
        "presets",
        "list",
        dir.join("none.xml").to_str().unwrap(),
    ]));
    assert!(e.contains("none.xml"), "{e}");
}

#[test]
fn a_preset_file_entry_renders_and_flags_still_win() {
    let dir = folder("render");
    let (xml, json) = files(&dir);
    let render = |extra: &[&str], out: &str| {
        let out = dir.join(out);
        let mut args = vec!["render", "--demo", "--size", "48", "--threads", "2", "-o"];
        args.push(out.to_str().unwrap());
        args.extend_from_slice(extra);
        (voxcast(&args), out)
    };
    let (o, plain) = render(&[], "plain.png");
    ok(&o);
    let x = xml.to_str().unwrap();
    let (o, shells) = render(
        &[
            "--preset-file",
            x,
            "--preset",
            "Shells",
            "--save-scene",
            dir.join("s.json").to_str().unwrap(),
        ],
        "shells.png",
    );
    ok(&o);
    assert_ne!(
        read_png(&plain).3,
        read_png(&shells).3,
        "the preset changed the image"
    );
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("s.json")).unwrap()).unwrap();
    assert_eq!(saved["transfer_function"]["preset"], "Shells");
    assert!(saved["transfer_function"]["preset_file"]
        .as_str()
        .unwrap()
        .ends_with("mine.xml"));
    assert_eq!(
        saved["render"]["shading"]["ambient"], 0.3,
        "the preset's lighting"
    );
    // --shading off is applied after the preset's lighting.
    let (o, unshaded) = render(
        &["--preset-file", x, "--preset", "Shells", "--shading", "off"],
        "unshaded.png",
    );
    ok(&o);
    assert_ne!(read_png(&shells).3, read_png(&unshaded).3);
    // A colour map recolours the demo's own function.
    let (o, recoloured) = render(
        &[
            "--preset-file",
            json.to_str().unwrap(),
            "--preset",
            "Red Blue",
        ],
        "rb.png",
    );
    ok(&o);
    assert_ne!(read_png(&plain).3, read_png(&recoloured).3);
    // A built-in name still works with a file given.
    ok(&render(&["--preset-file", x, "--preset", "grayscale"], "g.png").0);
    for (extra, why) in [
        (
            vec!["--preset-file", x],
            "name one of its entries with --preset",
        ),
        (
            vec!["--preset-file", x, "--preset", "Nope"],
            "no entry of that name",
        ),
        (
            vec!["--preset-file", x, "--preset", "Broken"],
            "says 4 values but holds 2",
        ),
        (
            vec!["--preset-file", "/nonexistent.xml", "--preset", "Shells"],
            "/nonexistent.xml",
        ),
        (
            vec![
                "--preset-file",
                json.to_str().unwrap(),
                "--preset",
                "Labels",
            ],
            "categorical",
        ),
    ] {
        let e = err(&render(&extra, "bad.png").0);
        assert!(e.contains(why), "{extra:?}: {e}");
    }
}

/// `(rendered, golden)` pixel differences: (largest, mean).
fn difference(a: &[u8], b: &[u8]) -> (i32, f64) {
    assert_eq!(a.len(), b.len());
    let d: Vec<i32> = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x as i32 - *y as i32).abs())
        .collect();
    (
        *d.iter().max().unwrap(),
        d.iter().sum::<i32>() as f64 / d.len() as f64,
    )
}

/// Renders the chest CT with a Slicer preset from a scene file: 128², anterior view.
fn render_ct(dir: &Path, presets: &Path, name: &str) -> (u32, u32, usize, Vec<u8>) {
    let scene = dir.join(format!("{name}.json"));
    let text = serde_json::json!({
        "volume": {"fetch": "ct-chest", "source": "example_ct.nii.gz"},
        "transfer_function": {"preset_file": presets, "preset": name},
        "camera": {"view": "anterior", "distance_factor": 1.6},
        "image": {"width": 128, "height": 128, "background": [0, 0, 0], "composite_background": true},
        "render": {"step": 0.5}
    });
    std::fs::write(&scene, text.to_string()).unwrap();
    let out = dir.join(format!("{name}.png"));
    ok(&voxcast(&[
        "render",
        scene.to_str().unwrap(),
        "--threads",
        "2",
        "-o",
        out.to_str().unwrap(),
    ]));
    read_png(&out)
}

fn chest_ct_and_presets() -> Option<PathBuf> {
    let data = voxcast::scene::data_dir();
    let presets = data.join("slicer-presets/presets.xml");
    for p in [&presets, &data.join("ct-chest/example_ct.nii.gz")] {
        if !p.exists() {
            eprintln!(
                "skipped: {} is missing (scripts/fetch-data ct-chest slicer-presets)",
                p.display()
            );
            return None;
        }
    }
    Some(presets)
}

const CT_PRESETS: [&str; 4] = [
    "CT-Bone",
    "CT-Soft-Tissue",
    "CT-Chest-Contrast-Enhanced",
    "CT-Muscle",
];

#[test]
fn slicers_ct_presets_render_the_chest_ct_as_their_golden_images() {
    let Some(presets) = chest_ct_and_presets() else {
        return;
    };
    let dir = folder("golden");
    let goldens = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    for name in CT_PRESETS {
        let (w, h, channels, pixels) = render_ct(&dir, &presets, name);
        assert_eq!((w, h, channels), (128, 128, 3));
        let golden = goldens.join(format!("slicer-{}-128.png", name.to_lowercase()));
        if std::env::var_os("VOXCAST_BLESS").is_some() {
            std::fs::copy(dir.join(format!("{name}.png")), &golden).unwrap();
        }
        let (_, _, _, want) = read_png(&golden);
        let (max, mean) = difference(&pixels, &want);
        assert!(
            max <= 8 && mean < 0.5,
            "{name} differs from {}: max {max}, mean {mean:.3} (VOXCAST_BLESS=1 to update)",
            golden.display()
        );
    }
}

/// Mean of the pixels' RGB means where `mask` holds.
fn mean_where(pixels: &[u8], mask: &[bool]) -> f64 {
    let (sum, n) = pixels
        .chunks(3)
        .zip(mask)
        .filter(|(_, &m)| m)
        .fold((0.0, 0usize), |(s, n), (p, _)| {
            (s + (p[0] as f64 + p[1] as f64 + p[2] as f64) / 3.0, n + 1)
        });
    assert!(n > 100, "{n} pixels in the mask");
    sum / n as f64
}

#[test]
fn the_bone_presets_show_the_bones_through_the_soft_tissue_and_soft_tissue_does_not() {
    let Some(presets) = chest_ct_and_presets() else {
        return;
    };
    let dir = folder("anatomy");
    // Which rays cross bone: a step at 300 HU, opaque white above it.
    let scene = dir.join("bone-rays.json");
    let text = serde_json::json!({
        "volume": {"fetch": "ct-chest", "source": "example_ct.nii.gz"},
        "transfer_function": {"space": "data", "opacity": [[299, 0], [300, 1]], "color": [[0, [1, 1, 1]]]},
        "camera": {"view": "anterior", "distance_factor": 1.6},
        "image": {"width": 128, "height": 128, "background": [0, 0, 0], "composite_background": true},
        "render": {"step": 0.5}
    });
    std::fs::write(&scene, text.to_string()).unwrap();
    let out = dir.join("bone-rays.png");
    ok(&voxcast(&[
        "render",
        scene.to_str().unwrap(),
        "--threads",
        "2",
        "-o",
        out.to_str().unwrap(),
    ]));
    let bone: Vec<bool> = read_png(&out).3.chunks(3).map(|p| p[0] > 128).collect();
    let soft = render_ct(&dir, &presets, "CT-Soft-Tissue").3;
    // The body: where CT-Soft-Tissue's opaque skin is.
    let body: Vec<bool> = soft.chunks(3).map(|p| p.iter().any(|&c| c > 8)).collect();
    let inside =
        |b: bool| -> Vec<bool> { body.iter().zip(&bone).map(|(&m, &k)| m && k == b).collect() };
    let (over_bone, beside_bone) = (inside(true), inside(false));
    // How much brighter the image is over the bones than over the rest of the body.
    let contrast = |px: &[u8]| mean_where(px, &over_bone) / mean_where(px, &beside_bone);
    let soft_contrast = contrast(&soft);
    for name in ["CT-Bone", "CT-Chest-Contrast-Enhanced"] {
        let c = contrast(&render_ct(&dir, &presets, name).3);
        assert!(
            c > 1.5 && c > 1.3 * soft_contrast,
            "{name}: bone/tissue brightness {c:.2} (CT-Soft-Tissue {soft_contrast:.2}): the bones should show through"
        );
    }
    assert!(
        soft_contrast < 1.4,
        "CT-Soft-Tissue: bone/tissue brightness {soft_contrast:.2}: an opaque skin should hide the bones"
    );
}
