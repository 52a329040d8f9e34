//! The importers on hand-written files in each program's format (good and hostile), and on
//! the real files when `scripts/fetch-data slicer-presets paraview-colormaps` has run.

use std::path::{Path, PathBuf};

use super::*;
use crate::transfer::TfSpace;

fn parse(text: &str) -> Result<PresetFile> {
    PresetFile::parse(text, Path::new("test-presets"))
}

fn volume<'a>(f: &'a PresetFile, name: &str) -> &'a VolumePreset {
    f.volume(name, "test").unwrap()
}

fn reason<'a>(f: &'a PresetFile, name: &str) -> &'a str {
    match &f.entry(name, "test").unwrap().kind {
        PresetKind::Unusable { reason } => reason,
        k => panic!("{name} parsed as {k:?}"),
    }
}

/// A file in Slicer's layout, with values made up for the test.
const SLICER: &str = r#"<?xml version="1.0" encoding="utf-8"?>
<MRML>
  <VolumeProperty name="Test-Bone" scalarOpacity="6 -1000 0 200 0.1 2000 0.8"
    colorTransfer="8 -1000 0 0 0 2000 1 0.9 0.8" gradientOpacity="4 0 1 255 1"
    shade="1" ambient="0.15" diffuse="0.8" specular="0.25" specularPower="12"
    interpolation="1" id="n1"/>
  <VolumeProperty name="Test-Flat" scalarOpacity="4 0 0.2 10 0.2"
    colorTransfer="4 0 0.5 0.5 0.5" gradientOpacity="4 0 0.5 100 0.5"/>
  <VolumeProperty name="Test-Edges" scalarOpacity="4 0 0 100 1"
    colorTransfer="4 0 1 1 1" gradientOpacity="4 0 0 50 1"/>
</MRML>
"#;

#[test]
fn slicer_presets_become_data_space_functions_with_their_lighting() {
    let f = parse(SLICER).unwrap();
    assert_eq!(f.format, PresetFormat::Slicer);
    assert_eq!(f.entries.len(), 3);
    let bone = volume(&f, "Test-Bone");
    assert_eq!(bone.tf.space, TfSpace::Data);
    assert_eq!(
        bone.tf.opacity,
        vec![(-1000.0, 0.0), (200.0, 0.1), (2000.0, 0.8)]
    );
    assert_eq!(
        bone.tf.color,
        vec![(-1000.0, [0.0; 3]), (2000.0, [1.0, 0.9, 0.8])]
    );
    assert_eq!(
        bone.tf.gradient_opacity, None,
        "1 everywhere is no modulation"
    );
    assert_eq!(
        bone.shading,
        PresetShading {
            enabled: true,
            ambient: 0.15,
            diffuse: 0.8,
            specular: 0.25,
            shininess: 12.0
        }
    );
    assert_eq!(bone.interpolation, Interpolation::Trilinear);
    assert!(bone.notes.is_empty());
    // Left-out attributes take vtkVolumeProperty's defaults.
    let flat = volume(&f, "Test-Flat");
    assert!(!flat.shading.enabled);
    assert_eq!(flat.shading.diffuse, 0.7);
    assert_eq!(flat.interpolation, Interpolation::Nearest);
    assert_eq!(flat.tf.gradient_opacity, Some(vec![(0.0, 0.5)]));
    // A varying gradient opacity is rescaled (1 mm voxels, range = the opacity points' span).
    let edges = volume(&f, "Test-Edges");
    assert_eq!(
        edges.tf.gradient_opacity,
        Some(vec![(0.0, 0.0), (0.5, 1.0)])
    );
    assert_eq!(edges.notes.len(), 1, "{:?}", edges.notes);
}

#[test]
fn slicer_points_are_ordered_as_vtk_orders_them() {
    let f = parse(
        r#"<MRML><VolumeProperty name="p" scalarOpacity="8 50 0.5 0 0 50 0.7 100 1"
            colorTransfer="4 0 1 0 0"/></MRML>"#,
    )
    .unwrap();
    // Sorted by position; the later of two points at 50 wins (vtkPiecewiseFunction::AddPoint).
    assert_eq!(
        volume(&f, "p").tf.opacity,
        vec![(0.0, 0.0), (50.0, 0.7), (100.0, 1.0)]
    );
}

#[test]
fn hostile_slicer_entries_are_unusable_with_a_reason_and_the_rest_still_load() {
    let bad = [
        (
            r#"scalarOpacity="6 0 0 1 1" colorTransfer="4 0 1 1 1""#,
            "says 6 values but holds 4",
        ),
        (
            r#"scalarOpacity="2 0 0 1 1" colorTransfer="4 0 1 1 1""#,
            "holds more",
        ),
        (
            r#"scalarOpacity="3 0 0 1" colorTransfer="4 0 1 1 1""#,
            "whole points",
        ),
        (
            r#"scalarOpacity="0" colorTransfer="4 0 1 1 1""#,
            "whole points",
        ),
        (r#"scalarOpacity="" colorTransfer="4 0 1 1 1""#, "empty"),
        (
            r#"scalarOpacity="-2 0 0" colorTransfer="4 0 1 1 1""#,
            "whole number",
        ),
        (
            r#"scalarOpacity="99999999999999999999999 0 0" colorTransfer="4 0 1 1 1""#,
            "whole number",
        ),
        (
            r#"scalarOpacity="400000 0 0" colorTransfer="4 0 1 1 1""#,
            "over the limit",
        ),
        (
            r#"scalarOpacity="2 NaN 0" colorTransfer="4 0 1 1 1""#,
            "finite",
        ),
        (
            r#"scalarOpacity="2 0 inf" colorTransfer="4 0 1 1 1""#,
            "finite",
        ),
        (
            r#"scalarOpacity="2 1e999 0" colorTransfer="4 0 1 1 1""#,
            "finite",
        ),
        (
            r#"scalarOpacity="2 0 zero" colorTransfer="4 0 1 1 1""#,
            "not a number",
        ),
        (
            r#"colorTransfer="4 0 1 1 1""#,
            "scalarOpacity attribute is missing",
        ),
        (
            r#"scalarOpacity="2 0 0""#,
            "colorTransfer attribute is missing",
        ),
        (
            r#"scalarOpacity="2 0 0" colorTransfer="4 0 1 1 1" interpolation="3""#,
            "interpolation",
        ),
        (
            r#"scalarOpacity="2 0 0" colorTransfer="4 0 1 1 1" shade="yes""#,
            "shade",
        ),
        (
            r#"scalarOpacity="2 0 0" colorTransfer="4 0 1 1 1" ambient="NaN""#,
            "ambient",
        ),
        (
            r#"scalarOpacity="2 0 0" colorTransfer="4 0 1 1 1" specularPower="-1""#,
            "specularPower",
        ),
        (
            r#"scalarOpacity="2 0 0" colorTransfer="4 0 1 1 1" gradientOpacity="4 0 1""#,
            "gradientOpacity",
        ),
    ];
    for (attrs, why) in bad {
        let text = format!(
            r#"<MRML><VolumeProperty name="bad" {attrs}/>
               <VolumeProperty name="good" scalarOpacity="2 0 1" colorTransfer="4 0 1 1 1"/></MRML>"#
        );
        let f = parse(&text).unwrap();
        let r = reason(&f, "bad");
        assert!(r.contains(why), "{attrs}: {r}");
        let e = f
            .volume("bad", "transfer_function.preset")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("transfer_function.preset: 'bad'") && e.contains(why),
            "{e}"
        );
        assert_eq!(volume(&f, "good").tf.opacity, vec![(0.0, 1.0)]);
    }
    // Out-of-range values are clamped as VTK's mappers clamp them, and said so.
    let f = parse(r#"<MRML><VolumeProperty name="c" scalarOpacity="2 0 1.5" colorTransfer="4 0 -1 2 0.5"/></MRML>"#).unwrap();
    let c = volume(&f, "c");
    assert_eq!((c.tf.opacity[0].1, c.tf.color[0].1), (1.0, [0.0, 1.0, 0.5]));
    assert!(c.notes.iter().any(|n| n.contains("clamped")));
    // A nameless node gets a name from its place.
    let f =
        parse(r#"<MRML><VolumeProperty scalarOpacity="2 0 1" colorTransfer="4 0 1 1 1"/></MRML>"#)
            .unwrap();
    assert_eq!(f.entries[0].name, "VolumeProperty #1");
}

#[test]
fn hostile_files_are_errors_not_panics() {
    let cases = [
        ("", "neither XML"),
        ("   \n", "neither XML"),
        ("hello", "neither XML"),
        ("<MRML><VolumeProperty name='x'", "well-formed"),
        ("<MRML></MRML>", "no VolumeProperty"),
        // Entity expansion (a "billion laughs" file) is refused: no DTDs.
        (
            r#"<?xml version="1.0"?><!DOCTYPE l [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]><MRML><VolumeProperty name="&b;"/></MRML>"#,
            "well-formed",
        ),
        ("[1, 2", "valid JSON"),
        ("[]", "no colour maps"),
        ("{\"Name\": ", "valid JSON"),
        (
            &format!("{}1{}", "[".repeat(5000), "]".repeat(5000)),
            "valid JSON",
        ),
    ];
    for (text, why) in cases {
        let e = parse(text).unwrap_err().to_string();
        assert!(
            e.starts_with("test-presets: ") && e.contains(why),
            "{:.60}: {e}",
            text
        );
    }
    let deep = format!(
        "<MRML>{}{}</MRML>",
        "<a>".repeat(300_000),
        "</a>".repeat(300_000)
    );
    assert!(parse(&deep).is_err(), "node limit");
}

#[test]
fn an_oversized_file_is_refused_before_it_is_parsed() {
    let path = std::env::temp_dir().join(format!("voxcast-big-preset-{}.json", std::process::id()));
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(MAX_FILE_BYTES + 10).unwrap();
    let e = PresetFile::read(&path).unwrap_err().to_string();
    std::fs::remove_file(&path).unwrap();
    assert!(e.contains("over 16 MiB"), "{e}");
    let e = PresetFile::read(Path::new("/nonexistent/presets.xml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/presets.xml"), "{e}");
}

/// Maps in ParaView's layout, with values made up for the test.
const PARAVIEW: &str = r#"[
  {"Name": "Test RGB", "ColorSpace": "RGB", "NanColor": [1, 1, 0],
   "RGBPoints": [-1, 0, 0, 1,  0, 0, 1, 0,  1, 1, 0, 0]},
  {"Name": "Test Diverging", "ColorSpace": "Diverging",
   "RGBPoints": [0, 0.23, 0.299, 0.754,  1, 0.706, 0.016, 0.150]},
  {"Name": "Test Default Space", "RGBPoints": [5, 0.2, 0.2, 0.2,  7, 0.4, 0.4, 0.4]},
  {"Name": "Test One Point", "RGBPoints": [3, 0.1, 0.2, 0.3]},
  {"Name": "Test Step", "ColorSpace": "Step", "RGBPoints": [0, 0, 0, 0,  1, 1, 1, 1,  2, 0.5, 0.5, 0.5]},
  {"Name": "Test Categories", "IndexedColors": [1, 0, 0, 0, 1, 0]},
  {"Name": "Test Odd", "RGBPoints": [0, 1, 1]},
  {"Name": "Test Strings", "RGBPoints": ["0", 1, 1, 1]},
  {"Name": "Test Space", "ColorSpace": "CMYK", "RGBPoints": [0, 1, 1, 1]},
  {"Name": "Test Space Type", "ColorSpace": 3, "RGBPoints": [0, 1, 1, 1]},
  {"Name": "Test Not Array", "RGBPoints": {"x": 1}},
  "not a map",
  {"RGBPoints": [0, 1, 1, 1]}
]"#;

#[test]
fn paraview_maps_become_ramps_over_normalized_positions() {
    let f = parse(PARAVIEW).unwrap();
    assert_eq!(f.format, PresetFormat::Paraview);
    let rgb = f.colormap("Test RGB", "test").unwrap();
    assert_eq!(
        rgb.points,
        vec![
            (0.0, [0.0, 0.0, 1.0]),
            (0.5, [0.0, 1.0, 0.0]),
            (1.0, [1.0, 0.0, 0.0])
        ]
    );
    assert_eq!(rgb.source_range, [-1.0, 1.0]);
    assert_eq!(rgb.nan_color, Some([1.0, 1.0, 0.0]));
    assert_eq!(
        rgb.spread(100.0, 300.0)[1],
        (200.0, [0.0, 1.0, 0.0]),
        "spread over a range"
    );
    let div = f.colormap("Test Diverging", "test").unwrap();
    assert_eq!(div.color_space, ColorSpace::Diverging);
    assert!(div.points.len() > 2 && div.points.len() <= MAX_RAMP_POINTS);
    let mid = div
        .points
        .iter()
        .find(|p| (p.0 - 0.5).abs() < 1e-9)
        .unwrap()
        .1;
    // Moreland's white-ish midpoint (ParaView writes its "Cool to Warm" midpoint as 0.865).
    assert!(mid.iter().all(|c| (c - 0.865).abs() < 0.01), "{mid:?}");
    assert_eq!(
        f.colormap("Test Default Space", "test")
            .unwrap()
            .color_space,
        ColorSpace::Rgb
    );
    assert_eq!(
        f.colormap("Test One Point", "test").unwrap().points,
        vec![(0.0, [0.1, 0.2, 0.3]), (1.0, [0.1, 0.2, 0.3])]
    );
    let step = f.colormap("Test Step", "test").unwrap();
    let tf = crate::transfer::TransferFunction {
        space: TfSpace::Normalized,
        opacity: vec![(0.0, 1.0)],
        color: step.points.clone(),
        unit_distance: 1.0,
        gradient_opacity: None,
    };
    tf.validate().unwrap();
    let r = crate::volume::ValueRange { min: 0.0, max: 1.0 };
    assert_eq!(
        tf.color_at(0.49, r),
        [0.0; 3],
        "constant up to the next point"
    );
    assert_eq!(tf.color_at(0.51, r), [1.0; 3]);
    for (name, why) in [
        ("Test Categories", "categorical"),
        ("Test Odd", "whole points"),
        ("Test Strings", "RGBPoints[0]"),
        ("Test Space", "CMYK"),
        ("Test Space Type", "not a string"),
        ("Test Not Array", "not an array"),
        ("colour map #12", "not a JSON object"),
    ] {
        assert!(
            reason(&f, name).contains(why),
            "{name}: {}",
            reason(&f, name)
        );
    }
    assert!(f.colormap("colour map #13", "test").is_ok());
    let e = f
        .volume("Test RGB", "transfer_function.preset")
        .unwrap_err()
        .to_string();
    assert!(e.contains("transfer_function.colormap"), "{e}");
    let e = f
        .colormap("Nope", "transfer_function.colormap.name")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("transfer_function.colormap.name: no entry 'Nope'") && e.contains("Test RGB"),
        "{e}"
    );
}

#[test]
fn a_map_with_more_points_than_a_ramp_holds_is_resampled_evenly() {
    let n = 1000;
    let pts: Vec<String> = (0..n)
        .map(|i| {
            let t = i as f64 / (n - 1) as f64;
            format!("{t}, {t}, 0, {}", 1.0 - t)
        })
        .collect();
    let f = parse(&format!(
        r#"{{"Name": "m", "RGBPoints": [{}]}}"#,
        pts.join(", ")
    ))
    .unwrap();
    let m = f.colormap("m", "t").unwrap();
    assert_eq!(m.points.len(), MAX_RAMP_POINTS);
    for (t, c) in &m.points {
        assert!((c[0] - t).abs() < 1e-9 && (c[2] - (1.0 - t)).abs() < 1e-9);
    }
    let too_many = format!(
        r#"{{"Name": "m", "RGBPoints": [{}]}}"#,
        vec!["0, 0, 0, 0"; 5000].join(", ")
    );
    assert!(reason(&parse(&too_many).unwrap(), "m").contains("over the limit"));
}

fn fetched(set: &str, file: &str) -> Option<PathBuf> {
    let p = crate::scene::data_dir().join(set).join(file);
    if p.exists() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} is missing (scripts/fetch-data {set})",
            p.display()
        );
        None
    }
}

#[test]
fn slicers_own_presets_file_loads_whole() {
    let Some(path) = fetched("slicer-presets", "presets.xml") else {
        return;
    };
    let f = PresetFile::read(&path).unwrap();
    assert_eq!(f.format, PresetFormat::Slicer);
    assert!(f.entries.len() >= 25, "{} entries", f.entries.len());
    for e in &f.entries {
        assert!(
            matches!(e.kind, PresetKind::Volume(_)),
            "{}: {:?}",
            e.name,
            e.kind
        );
    }
    for name in [
        "CT-Bone",
        "CT-Soft-Tissue",
        "CT-Chest-Contrast-Enhanced",
        "MR-Default",
    ] {
        let v = volume(&f, name);
        assert!(v.tf.opacity.len() >= 4 && v.tf.color.len() >= 4, "{name}");
    }
    // CT-Bone is shaded and hides everything below water.
    let bone = volume(&f, "CT-Bone");
    assert!(bone.shading.enabled);
    assert_eq!(
        bone.tf.opacity_at(
            -500.0,
            crate::volume::ValueRange {
                min: -3024.0,
                max: 3071.0
            }
        ),
        0.0
    );
}

#[test]
fn paraviews_own_colour_maps_load() {
    let Some(path) = fetched("paraview-colormaps", "ColorMaps.json") else {
        return;
    };
    let f = PresetFile::read(&path).unwrap();
    assert_eq!(f.format, PresetFormat::Paraview);
    let ramps = f
        .entries
        .iter()
        .filter(|e| matches!(e.kind, PresetKind::Colormap(_)))
        .count();
    assert!(ramps >= 100, "{ramps} ramps");
    let viridis = f.colormap("Viridis (matplotlib)", "t").unwrap();
    let first = viridis.points[0].1;
    assert!(
        (first[0] - 0.267).abs() < 0.01 && (first[2] - 0.329).abs() < 0.01,
        "{first:?}"
    );
    let ctw = f.colormap("Cool to Warm", "t").unwrap();
    assert_eq!(ctw.color_space, ColorSpace::Diverging);
    let mid = ctw
        .points
        .iter()
        .find(|p| (p.0 - 0.5).abs() < 1e-9)
        .unwrap()
        .1;
    assert!(mid.iter().all(|c| (c - 0.865).abs() < 0.01), "{mid:?}");
}
