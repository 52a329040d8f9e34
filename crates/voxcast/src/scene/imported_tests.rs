//! The scene keys of imported presets: paths relative to the scene file, the preset's
//! lighting where the scene gives none, colour maps, and errors that name the key.

use std::path::{Path, PathBuf};

use super::super::Scene;
use crate::sample::Interpolation;
use crate::transfer::TfSpace;

/// A folder with a Slicer-format and a ParaView-format file, values made up for the test.
fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-imported-{}-{name}", std::process::id()));
    std::fs::create_dir_all(dir.join("presets")).unwrap();
    std::fs::write(
        dir.join("presets/mine.xml"),
        r#"<MRML><VolumeProperty name="Mine" scalarOpacity="4 0 0 100 0.5"
            colorTransfer="8 0 0 0 0 100 1 1 1" shade="1" ambient="0.3" diffuse="0.6"
            specular="0.1" specularPower="5" interpolation="0"/></MRML>"#,
    )
    .unwrap();
    std::fs::write(
        dir.join("presets/maps.json"),
        r#"[{"Name": "Two", "RGBPoints": [0, 1, 0, 0, 1, 0, 0, 1]}]"#,
    )
    .unwrap();
    dir
}

fn scene(dir: &Path, tf: &str, render: &str) -> crate::Result<Scene> {
    let text = format!(
        r#"{{"volume": {{"source": "ramp", "size": [8, 8, 8]}},
            "transfer_function": {tf}, "render": {render}}}"#
    );
    Scene::from_json(&text, &dir.join("scene.json"))
}

#[test]
fn a_preset_file_is_found_next_to_the_scene_and_brings_its_lighting() {
    let dir = folder("lighting");
    let s = scene(
        &dir,
        r#"{"preset_file": "presets/mine.xml", "preset": "Mine"}"#,
        "{}",
    )
    .unwrap();
    let tf = s.resolve_transfer_function().unwrap();
    assert_eq!(tf.space, TfSpace::Data);
    assert_eq!(tf.opacity, vec![(0.0, 0.0), (100.0, 0.5)]);
    let sh = &s.render.shading;
    assert!(sh.enabled);
    assert_eq!(
        (sh.ambient, sh.diffuse, sh.specular, sh.shininess),
        (0.3, 0.6, 0.1, 5.0)
    );
    assert_eq!(s.render.interpolation, Interpolation::Nearest);
    // The scene's own shading and interpolation win over the preset's.
    let s = scene(
        &dir,
        r#"{"preset_file": "presets/mine.xml", "preset": "Mine"}"#,
        r#"{"shading": {"enabled": false}, "interpolation": "catmull-rom"}"#,
    )
    .unwrap();
    assert!(!s.render.shading.enabled);
    assert_eq!(
        s.render.shading.ambient, 0.2,
        "the schema default, not the preset's"
    );
    assert_eq!(s.render.interpolation, Interpolation::CatmullRom);
    // Explicit keys replace the preset's parts, as for built-in presets.
    let s = scene(
        &dir,
        r#"{"preset_file": "presets/mine.xml", "preset": "Mine", "opacity": [[0, 0.9]]}"#,
        "{}",
    )
    .unwrap();
    let tf = s.resolve_transfer_function().unwrap();
    assert_eq!((tf.opacity.len(), tf.color.len()), (1, 2));
    // It round-trips as the reference, not as points.
    let again = Scene::from_json(&s.to_json(), &dir.join("scene.json")).unwrap();
    assert_eq!(again.transfer_function, s.transfer_function);
}

#[test]
fn a_paraview_colour_map_colours_the_function_over_its_opacity_points() {
    let dir = folder("colormap");
    let s = scene(
        &dir,
        r#"{"space": "data", "opacity": [[10, 0], [30, 1]],
            "colormap": {"file": "presets/maps.json", "name": "Two"}}"#,
        "{}",
    )
    .unwrap();
    let tf = s.resolve_transfer_function().unwrap();
    assert_eq!(
        tf.color,
        vec![(10.0, [1.0, 0.0, 0.0]), (30.0, [0.0, 0.0, 1.0])]
    );
    let s = scene(
        &dir,
        r#"{"preset": "ct-bone", "colormap": {"file": "presets/maps.json", "name": "Two", "range": [-100, 100]}}"#,
        "{}",
    )
    .unwrap();
    let tf = s.resolve_transfer_function().unwrap();
    assert_eq!(tf.color[0].0, -100.0);
    assert_eq!(tf.color.last().unwrap().0, 100.0);
}

#[test]
fn mistakes_are_errors_that_name_the_key() {
    let dir = folder("errors");
    let cases = [
        (
            r#"{"preset_file": "presets/none.xml", "preset": "Mine"}"#,
            "transfer_function.preset_file",
            "none.xml",
        ),
        (
            r#"{"preset_file": "presets/mine.xml"}"#,
            "transfer_function.preset_file",
            "does not name",
        ),
        (
            r#"{"preset_file": "presets/mine.xml", "preset": "Yours"}"#,
            "transfer_function.preset",
            "no entry 'Yours'",
        ),
        (
            r#"{"preset_file": "presets/maps.json", "preset": "Two"}"#,
            "transfer_function.preset",
            "colour map",
        ),
        (
            r#"{"opacity": [[0, 1]], "colormap": {"file": "presets/maps.json", "name": "Three"}}"#,
            "transfer_function.colormap.name",
            "no entry 'Three'",
        ),
        (
            r#"{"opacity": [[0, 1]], "colormap": {"file": "presets/mine.xml", "name": "Mine"}}"#,
            "transfer_function.colormap.name",
            "volume preset",
        ),
        (
            r#"{"opacity": [[0, 1]], "colormap": {"file": "presets/x.json", "name": "Two"}}"#,
            "transfer_function.colormap.file",
            "x.json",
        ),
        (
            r#"{"opacity": [[0, 1]], "color": [[0, [1, 1, 1]]], "colormap": {"file": "presets/maps.json", "name": "Two"}}"#,
            "transfer_function.colormap",
            "give one",
        ),
        (
            r#"{"opacity": [[0, 1]], "colormap": {"file": "presets/maps.json", "name": "Two", "range": [1, 1]}}"#,
            "transfer_function.colormap.range",
            "lower < upper",
        ),
        (
            r#"{"opacity": [[0, 1]], "colormap": {"file": "presets/maps.json", "name": "Two", "gamma": 2}}"#,
            "transfer_function.colormap",
            "unknown field",
        ),
    ];
    for (tf, key, why) in cases {
        let e = scene(&dir, tf, "{}").unwrap_err().to_string();
        assert!(
            e.contains(&format!("{key}")) && e.contains(why),
            "{tf}: {e}"
        );
    }
}

#[test]
fn the_command_lines_preset_file_sets_the_function_or_the_colours() {
    let dir = folder("cli");
    let mut s = Scene::demo();
    s.use_preset_file(&dir.join("presets/mine.xml"), "Mine")
        .unwrap();
    assert_eq!(s.transfer_function.preset.as_deref(), Some("Mine"));
    assert!(s.render.shading.enabled && s.render.shading.ambient == 0.3);
    s.resolve_transfer_function().unwrap();
    let mut s = Scene::demo();
    s.use_preset_file(&dir.join("presets/maps.json"), "Two")
        .unwrap();
    let tf = s.resolve_transfer_function().unwrap();
    // The demo's opacity spans 0..0.9: the map goes there.
    assert_eq!(
        tf.color,
        vec![(0.0, [1.0, 0.0, 0.0]), (0.9, [0.0, 0.0, 1.0])]
    );
    let e = Scene::demo()
        .use_preset_file(&dir.join("presets/mine.xml"), "Nope")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("--preset: no entry 'Nope'") && e.contains("Mine"),
        "{e}"
    );
}
