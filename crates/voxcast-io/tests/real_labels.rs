//! The mr-nrrd data set's label maps (`brain1_label.nrrd`: int32, `breast1_label.nrrd`:
//! int16, from pyradiomics) rendered over their images: the ids are kept as uint8, the label
//! colour shows where the label is, hiding it removes it, and skipping changes no pixel.
//! Skips (prints a note and passes) when the data set is absent (`scripts/fetch-data mr-nrrd`).

use std::path::Path;
use std::sync::Arc;

use voxcast::scene::Acceleration;
use voxcast::{Renderer, Scene, Volume};

mod common;

fn read(path: &Path) -> voxcast::Result<Volume> {
    voxcast_io::read(path, &voxcast_io::ReadOptions::default()).map(|f| f.volume)
}

/// The example scene of `name` with its labels attached, at 128², or `None` without the data.
fn example(image: &str, label: &str) -> Option<(Scene, Arc<Volume>)> {
    let root = common::data_root()?;
    if !root.join("mr-nrrd").join(label).exists() {
        eprintln!("note: mr-nrrd/{label} absent: skipping (run scripts/fetch-data mr-nrrd)");
        return None;
    }
    let mut scene = Scene::from_json(
        include_str!("../../../examples/mr-brain-labels.json"),
        Path::new("mr-brain-labels.json"),
    )
    .unwrap();
    scene.volume.source = image.into();
    scene.labels.as_mut().unwrap().source = Some(label.into());
    scene.image.width = 128;
    scene.image.height = 128;
    scene.image.composite_background = false;
    if image.starts_with("breast") {
        // The breast MR's values span 6..248: the brain's ramp (from 250) would hide it all.
        scene.transfer_function.opacity =
            Some(vec![(0.0, 0.0), (40.0, 0.0), (120.0, 0.1), (248.0, 0.3)]);
    }
    let volume = scene.load_volume(&read).unwrap();
    Some((scene, Arc::new(volume)))
}

fn render(scene: &Scene, volume: &Arc<Volume>) -> voxcast::Image {
    Renderer::new(scene, volume.clone(), 2)
        .unwrap()
        .render(None)
        .image
}

#[test]
fn mr_label_maps_render_over_their_images() {
    for (image, label) in [
        ("brain1_image.nrrd", "brain1_label.nrrd"),
        ("breast1_image.nrrd", "breast1_label.nrrd"),
    ] {
        let Some((scene, volume)) = example(image, label) else {
            return;
        };
        let map = volume.labels().expect("labels attached");
        assert_eq!(map.bytes_per_id(), 1, "{label}: small ids stored as uint8");
        assert_eq!(map.max_id(), 1, "{label}: one structure");
        // Colorize (the example): the lesion's orange shows; hidden, it is gone.
        let colorized = render(&scene, &volume);
        let orange = |[r, g, b, a]: [f32; 4]| a > 0.05 && r > 1.5 * b + 0.02 && r > g;
        let shown = colorized
            .pixels
            .iter()
            .filter(|c| orange(c.to_array()))
            .count();
        let mut hidden = scene.clone();
        let l = hidden.labels.as_mut().unwrap();
        l.entries.get_mut("1").unwrap().visible = Some(false);
        let without = render(&hidden, &volume);
        let left = without
            .pixels
            .iter()
            .filter(|c| orange(c.to_array()))
            .count();
        eprintln!("{label}: {shown} orange pixels colorized, {left} with the label hidden");
        assert!(shown > 20 && left == 0, "{label}: {shown} then {left}");
        // The labels alone, and skipping on and off, in every mode.
        use voxcast::label::LabelMode;
        for mode in [LabelMode::Labels, LabelMode::Colorize, LabelMode::Outline] {
            let mut s = scene.clone();
            s.labels.as_mut().unwrap().mode = mode;
            let on = Renderer::new(&s, volume.clone(), 2).unwrap();
            let fill = on.occupancy_fill().unwrap();
            let a = on.render(None).image;
            s.render.acceleration = Acceleration::NONE;
            s.render.acceleration.ert = true;
            let b = render(&s, &volume);
            assert_eq!(
                a.pixels, b.pixels,
                "{label} {mode:?}: skipping moved a pixel"
            );
            assert!(
                a.pixels.iter().any(|c| c.w > 0.1),
                "{label} {mode:?}: empty"
            );
            eprintln!("{label} {mode:?}: occupancy {:.1}%", 100.0 * fill);
        }
    }
}
