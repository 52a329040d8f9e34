//! Clipping on the GPU against the CPU renderer: crop boxes and planes in every mode,
//! cut-face shading, skipping on and off, and the bricked path.
//!
//! Needs an adapter, as parity.rs: without one the tests say so and pass, unless
//! `VOXCAST_GPU_TESTS=require`.

use std::path::Path;
use std::sync::Arc;

use voxcast::clip::{ClipSpec, CropSpace, CropSpec};
use voxcast::image::psnr;
use voxcast::scene::{Acceleration, Compositing, Mode, Scene};
use voxcast::{Image, Renderer, Volume};
use voxcast_gpu::{GpuContext, GpuOptions, GpuRenderer};

fn context(max_texture_size: Option<u32>) -> Option<Arc<GpuContext>> {
    let options = GpuOptions {
        max_texture_size,
        ..Default::default()
    };
    match GpuContext::new(&options) {
        Ok(c) => Some(Arc::new(c)),
        Err(e) => {
            if std::env::var("VOXCAST_GPU_TESTS").as_deref() == Ok("require") {
                panic!("VOXCAST_GPU_TESTS=require but {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

/// A 40×36×44 Marschner–Lobb volume cut by a crop box (index) and two oblique planes.
fn clipped_scene() -> (Scene, Arc<Volume>) {
    let text = r#"{"volume": {"source": "marschner-lobb", "size": [40, 36, 44], "dtype": "float32"},
        "transfer_function": {"preset": "marschner-lobb"},
        "camera": {"direction": [1, -0.7, 0.5], "up": [0, 0, 1]},
        "image": {"width": 64, "height": 56},
        "render": {"step": 0.5, "clip": {
            "crop": {"space": "index", "bounds": [2, 37, 0, 30, 4, 43]},
            "planes": [[1, 0.4, -0.2, 0.3], [-0.3, -1, 0.2, 0.5]]}}}"#;
    let scene = Scene::from_json(text, Path::new("clip.json")).expect("scene");
    let volume = Arc::new(
        scene
            .load_volume(&|_| unreachable!("synthetic"))
            .expect("volume"),
    );
    (scene, volume)
}

fn render_both(ctx: &Arc<GpuContext>, scene: &Scene, volume: &Arc<Volume>) -> (Image, Image) {
    let cpu = Renderer::new(scene, volume.clone(), 0)
        .expect("cpu renderer")
        .render(None);
    let mut gpu = GpuRenderer::new(ctx.clone(), scene, volume.clone()).expect("gpu renderer");
    (gpu.render().expect("gpu frame").image, cpu.image)
}

/// Asserts the GPU image agrees with the CPU's (the bounds of parity.rs) and that the clip
/// did cut (the unclipped CPU image differs).
fn assert_agrees(what: &str, ctx: &Arc<GpuContext>, scene: &Scene, volume: &Arc<Volume>) {
    let (gpu, cpu) = render_both(ctx, scene, volume);
    let max = gpu
        .pixels
        .iter()
        .zip(&cpu.pixels)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0f32, f32::max)
        * 255.0;
    let p = psnr(&gpu, &cpu);
    eprintln!("{what}: PSNR {p:.1} dB, max difference {max:.1}/255");
    assert!(p >= 40.0, "{what}: PSNR {p:.1} dB < 40");
    assert!(max <= 64.0, "{what}: max difference {max:.1}/255");
    let mut unclipped = scene.clone();
    unclipped.render.clip = None;
    let plain = Renderer::new(&unclipped, volume.clone(), 0)
        .expect("cpu renderer")
        .render(None)
        .image;
    assert!(
        psnr(&plain, &cpu) < 40.0,
        "{what}: the clip did not change the image"
    );
}

fn cases(base: &Scene) -> Vec<(&'static str, Scene)> {
    let mut cases = vec![("composite", base.clone())];
    let mut s = base.clone();
    s.render.shading.enabled = true;
    cases.push(("shaded", s.clone()));
    let mut c = s.clone();
    if let Some(clip) = &mut c.render.clip {
        clip.cut_faces = true;
        clip.cut_face_width = 2.0;
    }
    cases.push(("shaded, cut faces", c));
    let mut b = s.clone();
    b.render.compositing = Compositing::BackToFront;
    cases.push(("back to front", b));
    let mut n = s.clone();
    n.render.acceleration = Acceleration::NONE;
    cases.push(("no skipping", n));
    for (what, mode) in [("mip", Mode::Mip), ("average", Mode::Average)] {
        let mut m = base.clone();
        m.render.mode = mode;
        cases.push((what, m));
    }
    let mut i = s.clone();
    i.render.mode = Mode::Isosurface;
    i.render.iso_value = Some(0.5);
    cases.push(("isosurface", i));
    let mut w = base.clone();
    w.render.clip = Some(ClipSpec {
        crop: Some(CropSpec {
            space: CropSpace::World,
            bounds: [-0.6, 0.9, -1.0, 0.4, -0.8, 0.7],
        }),
        ..ClipSpec::default()
    });
    cases.push(("world crop only", w));
    cases
}

#[test]
fn clipped_scenes_match_the_cpu() {
    let Some(ctx) = context(None) else { return };
    let (base, volume) = clipped_scene();
    for (what, s) in cases(&base) {
        assert_agrees(what, &ctx, &s, &volume);
    }
}

#[test]
fn clipped_scenes_match_the_cpu_when_bricked() {
    let Some(ctx) = context(Some(24)) else { return };
    let (base, volume) = clipped_scene();
    for (what, s) in cases(&base) {
        assert_agrees(&format!("bricked, {what}"), &ctx, &s, &volume);
    }
}
