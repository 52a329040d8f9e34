//! The 2D transfer function on the GPU against the CPU renderer: primitives and the one-d
//! table, shaded or not, skipping on and off, front to back and back to front, and a
//! transfer-function edit that brings a table in (the tables buffer grows).
//!
//! Needs an adapter, as parity.rs: without one the tests say so and pass, unless
//! `VOXCAST_GPU_TESTS=require`.

use std::path::Path;
use std::sync::Arc;

use voxcast::image::psnr;
use voxcast::scene::{Acceleration, Compositing, Scene};
use voxcast::{Image, Renderer, Volume};
use voxcast_gpu::{GpuContext, GpuOptions, GpuRenderer};

fn context() -> Option<Arc<GpuContext>> {
    match GpuContext::new(&GpuOptions::default()) {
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

/// A 41³ Marschner–Lobb volume under three primitives.
fn scene() -> (Scene, Arc<Volume>) {
    let text = r#"{"volume": {"source": "marschner-lobb", "size": [41, 41, 41], "dtype": "float32"},
        "transfer_function": {"preset": "marschner-lobb", "two_d": {"primitives": [
            {"kind": "triangle", "value": 0.5, "width": 0.3, "gradient": [0.01, 0.12],
             "color": [1, 0.9, 0.7], "opacity": 0.7},
            {"kind": "box", "value": [0.75, 0.9], "gradient": [0, 0.05],
             "color": [0.9, 0.3, 0.1], "opacity": 0.3},
            {"kind": "gaussian", "center": [0.3, 0.03], "sigma": [0.04, 0.02],
             "color": [0.2, 0.4, 1], "opacity": 0.4}]}},
        "camera": {"direction": [1, -0.7, 0.5], "up": [0, 0, 1]},
        "image": {"width": 64, "height": 56},
        "render": {"step": 0.5}}"#;
    let scene = Scene::from_json(text, Path::new("two_d.json")).expect("scene");
    let volume = Arc::new(scene.load_volume(&|_| unreachable!()).expect("volume"));
    (scene, volume)
}

fn compare(what: &str, gpu: &Image, cpu: &Image) {
    let max = gpu
        .pixels
        .iter()
        .zip(&cpu.pixels)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0f32, f32::max)
        * 255.0;
    let p = psnr(gpu, cpu);
    eprintln!("{what}: PSNR {p:.1} dB, max difference {max:.1}/255");
    assert!(p >= 40.0, "{what}: PSNR {p:.1} dB < 40");
    assert!(max <= 64.0, "{what}: max difference {max:.1}/255");
    assert!(
        cpu.pixels.iter().any(|p| p.w > 0.1),
        "{what}: something shows"
    );
}

#[test]
fn a_two_d_table_renders_as_on_the_cpu() {
    let Some(ctx) = context() else { return };
    let (base, volume) = scene();
    let mut cases = vec![("primitives", base.clone())];
    let mut s = base.clone();
    s.render.shading.enabled = true;
    cases.push(("shaded", s.clone()));
    let mut b = s.clone();
    b.render.compositing = Compositing::BackToFront;
    cases.push(("back to front", b));
    let mut n = s.clone();
    n.render.acceleration = Acceleration::NONE;
    cases.push(("no skipping", n));
    let mut one_d = base.clone();
    one_d.transfer_function.gradient_opacity = Some(vec![(0.0, 0.2), (0.05, 1.0)]);
    one_d.transfer_function.two_d =
        serde_json::from_str(r#"{"gradient_range": [0, 0.05], "primitives": [{"kind": "one-d"}]}"#)
            .unwrap();
    cases.push(("one-d", one_d));
    for (what, s) in cases {
        let cpu = Renderer::new(&s, volume.clone(), 0)
            .expect("cpu")
            .render(None);
        let mut gpu = GpuRenderer::new(ctx.clone(), &s, volume.clone()).expect("gpu");
        compare(what, &gpu.render().expect("frame").image, &cpu.image);
    }
}

/// An edit from the 1D function to a 2D one re-uploads a larger tables buffer.
#[test]
fn an_edit_brings_a_table_in() {
    let Some(ctx) = context() else { return };
    let (with_table, volume) = scene();
    let mut plain = with_table.clone();
    plain.transfer_function.two_d = None;
    let mut gpu = GpuRenderer::new(ctx.clone(), &plain, volume.clone()).expect("gpu");
    let before = gpu.render().expect("frame").image;
    gpu.set_transfer_function(with_table.transfer_function.clone())
        .expect("edit");
    let after = gpu.render().expect("frame").image;
    let cpu = Renderer::new(&with_table, volume, 0)
        .expect("cpu")
        .render(None);
    compare("after the edit", &after, &cpu.image);
    assert!(psnr(&before, &after) < 40.0, "the edit changed the image");
}
