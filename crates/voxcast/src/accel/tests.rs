//! Skipping must change no pixel, and must skip.

use std::sync::Arc;

use crate::scene::{Acceleration, Mode, Scene};
use crate::transfer::Classification;
use crate::Renderer;

fn load(text: &str) -> Scene {
    let mut s = Scene::from_json(text, std::path::Path::new("test.json")).unwrap();
    s.image.width = 64;
    s.image.height = 64;
    s
}

fn render(s: &Scene, accel: Acceleration) -> crate::render::Frame {
    let mut s = s.clone();
    s.render.acceleration = accel;
    let volume = s.load_volume(&|_| unreachable!()).unwrap();
    Renderer::new(&s, Arc::new(volume), 2).unwrap().render(None)
}

const ML: &str = include_str!("../../../../bench/scenes/ml256-composite.json");
const SPARSE: &str = include_str!("../../../../bench/scenes/sparse-blob.json");
const ISO: &str = include_str!("../../../../bench/scenes/ml41-iso.json");

const ESS_ONLY: Acceleration = Acceleration {
    ert: false,
    ess: true,
};

#[test]
fn skipping_changes_no_pixel() {
    let mut ml = load(ML);
    ml.volume.size = Some([65; 3]);
    let mut cases = vec![
        ("ml", ml.clone()),
        ("sparse", load(SPARSE)),
        ("iso", load(ISO)),
    ];
    for interpolation in ["nearest", "catmull-rom", "tricubic", "bspline"] {
        let mut s = ml.clone();
        s.render.interpolation = serde_json::from_value(interpolation.into()).unwrap();
        cases.push((interpolation, s));
    }
    for c in [Classification::Pre, Classification::Preintegrated] {
        let mut s = ml.clone();
        s.render.classification = c;
        s.render.step = 1.5;
        cases.push(("classification", s));
    }
    let mut shaded = ml.clone();
    shaded.render.shading.enabled = true;
    shaded.render.jitter = true;
    cases.push(("shaded+jitter", shaded));
    let mut iso_cubic = load(ISO);
    iso_cubic.render.interpolation = crate::sample::Interpolation::CatmullRom;
    cases.push(("iso catmull-rom", iso_cubic));
    for (name, s) in cases {
        let plain = render(&s, Acceleration::NONE);
        let skipped = render(&s, ESS_ONLY);
        let worst = plain
            .image
            .pixels
            .iter()
            .zip(&skipped.image.pixels)
            .map(|(a, b)| (*a - *b).abs().max_element())
            .fold(0.0f32, f32::max);
        assert!(
            worst <= 1.0 / 255.0,
            "{name}: skipping moved a pixel by {worst}"
        );
        if s.render.mode == Mode::Composite && s.render.classification == Classification::Post {
            assert_eq!(
                plain.image, skipped.image,
                "{name}: zero-opacity samples add exactly nothing"
            );
        }
        assert!(
            skipped.samples <= plain.samples,
            "{name}: {} vs {}",
            skipped.samples,
            plain.samples
        );
    }
}

#[test]
fn the_sparse_scene_skips_most_samples() {
    let s = load(SPARSE);
    let plain = render(&s, Acceleration::NONE);
    let skipped = render(&s, ESS_ONLY);
    assert!(
        skipped.samples * 5 < plain.samples,
        "{} samples with skipping vs {} without",
        skipped.samples,
        plain.samples
    );
    assert!(
        plain.image.pixels.iter().any(|p| p.w > 0.5),
        "the blob is visible"
    );
}

#[test]
fn a_transparent_transfer_function_occupies_nothing() {
    let mut s = load(SPARSE);
    s.transfer_function.opacity = Some(vec![(0.0, 0.0), (1.0, 0.0)]);
    let volume = Arc::new(s.load_volume(&|_| unreachable!()).unwrap());
    let r = Renderer::new(&s, volume, 1).unwrap();
    assert_eq!(r.occupancy_fill(), Some(0.0));
    let f = r.render(None);
    assert_eq!(f.samples, 0);
    assert!(f.image.pixels.iter().all(|p| p.w == 0.0));
}

#[test]
fn acceleration_names_parse() {
    assert_eq!(Acceleration::parse("none").unwrap(), Acceleration::NONE);
    assert_eq!(
        Acceleration::parse("default").unwrap(),
        Acceleration::DEFAULT
    );
    assert_eq!(Acceleration::parse("ess").unwrap(), ESS_ONLY);
    assert_eq!(
        Acceleration::parse("ess, ert").unwrap(),
        Acceleration::DEFAULT
    );
    assert!(Acceleration::parse("ess,warp")
        .unwrap_err()
        .to_string()
        .contains("warp"));
    let s: crate::scene::RenderSpec = serde_json::from_str(r#"{"acceleration": ["ert"]}"#).unwrap();
    assert_eq!(
        s.acceleration,
        Acceleration {
            ert: true,
            ess: false
        }
    );
}
