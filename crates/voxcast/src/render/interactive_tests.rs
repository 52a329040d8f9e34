//! The renderer as an interactive view uses it: frames cancelled mid-flight, and render
//! settings changed on a prepared renderer (`set_render`) against a renderer built afresh.

use std::sync::Arc;

use super::*;
use crate::scene::RenderSpec;
use crate::transfer::Classification;

/// The demo at 64², with its shells and shading: the scene these tests edit.
fn demo_small() -> (Scene, Arc<Volume>) {
    let mut scene = Scene::demo();
    scene.volume.size = Some([48; 3]);
    scene.image.width = 64;
    scene.image.height = 64;
    let volume = Arc::new(
        scene
            .load_volume(&|_| unreachable!("synthetic volumes only"))
            .unwrap(),
    );
    (scene, volume)
}

/// A cancel flag that is never set changes nothing; one set before the frame, or by the
/// progress of its third tile, ends it with no image.
#[test]
fn cancelled_frames_end_and_others_are_bit_identical() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let (scene, volume) = demo_small();
    let r = Renderer::new(&scene, volume, 2).unwrap();
    let plain = r.render(None);
    let flag = AtomicBool::new(false);
    let kept = r.render_cancellable(None, &flag).expect("not cancelled");
    assert_eq!(kept.image.pixels, plain.image.pixels);
    assert_eq!(kept.samples, plain.samples);
    flag.store(true, Ordering::Relaxed);
    assert!(r.render_cancellable(None, &flag).is_none());
    let flag = AtomicBool::new(false);
    let tiles = std::sync::atomic::AtomicUsize::new(0);
    let progress = |done: usize, _total: usize| {
        tiles.fetch_max(done, Ordering::Relaxed);
        if done == 1 {
            flag.store(true, Ordering::Relaxed);
        }
    };
    assert!(r.render_cancellable(Some(&progress), &flag).is_none());
    // 64² is four 32-pixel tiles: each thread finishes at most the tile it holds.
    assert!(
        tiles.load(Ordering::Relaxed) <= 3,
        "the frame stopped early"
    );
}

/// `set_render` to each kind of setting gives the image of a renderer built for it afresh,
/// and going back gives the first image again.
#[test]
fn set_render_matches_a_fresh_renderer() {
    let (scene, volume) = demo_small();
    let mut r = Renderer::new(&scene, volume.clone(), 2).unwrap();
    let first = r.render(None);
    let edits: Vec<Box<dyn Fn(&mut RenderSpec)>> = vec![
        Box::new(|r| r.step = 1.5),
        Box::new(|r| {
            r.jitter = true;
            r.seed = 7
        }),
        Box::new(|r| r.shading.enabled = false),
        Box::new(|r| r.classification = Classification::Preintegrated),
        Box::new(|r| r.interpolation = Interpolation::Tricubic),
        Box::new(|r| r.mode = Mode::Mip),
        Box::new(|r| {
            r.mode = Mode::Isosurface;
            r.iso_value = Some(0.5)
        }),
        Box::new(|r| r.acceleration = crate::scene::Acceleration::parse("none").unwrap()),
        Box::new(|r| r.acceleration = crate::scene::Acceleration::parse("default,parc").unwrap()),
    ];
    for (i, edit) in edits.iter().enumerate() {
        let mut edited = scene.clone();
        edit(&mut edited.render);
        r.set_render(edited.render.clone()).unwrap();
        let fresh = Renderer::new(&edited, volume.clone(), 2).unwrap();
        let (a, b) = (r.render(None), fresh.render(None));
        assert_eq!(a.image.pixels, b.image.pixels, "edit {i}");
        assert_eq!(a.samples, b.samples, "edit {i}");
        assert_eq!(r.memory(), fresh.memory(), "edit {i}");
    }
    r.set_render(scene.render.clone()).unwrap();
    assert_eq!(r.render(None).image.pixels, first.image.pixels);
    // A bad setting is refused and leaves the renderer as it was.
    let mut bad = scene.render.clone();
    bad.step = -1.0;
    assert!(r.set_render(bad).is_err());
    assert_eq!(r.render(None).image.pixels, first.image.pixels);
}
