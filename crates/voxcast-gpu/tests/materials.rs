//! A per-material transfer function (`transfer_function.materials`) on the GPU path against
//! the CPU renderer, on the nested-sphere phantom of the material classification.
//!
//! Needs an adapter (CI: Mesa's llvmpipe); without one the test says so and passes, unless
//! `VOXCAST_GPU_TESTS=require`.

use std::path::Path;
use std::sync::Arc;

use voxcast::image::psnr;
use voxcast::material::phantom::NestedSpheres;
use voxcast::scene::Scene;
use voxcast::Renderer;
use voxcast_gpu::{GpuContext, GpuOptions, GpuRenderer};

#[test]
fn per_material_transfer_function_matches_the_cpu() {
    let ctx = match GpuContext::new(&GpuOptions::default()) {
        Ok(c) => Arc::new(c),
        Err(e) => {
            if std::env::var("VOXCAST_GPU_TESTS").as_deref() == Ok("require") {
                panic!("VOXCAST_GPU_TESTS=require but {e}");
            }
            eprintln!("skipping GPU test: {e}");
            return;
        }
    };
    let phantom = NestedSpheres {
        size: 40,
        radii: [15.0, 8.0],
        values: [0.0, 100.0, 200.0],
        noise: 4.0,
        seed: 5,
    }
    .build()
    .expect("phantom");
    let volume = Arc::new(phantom.volume);
    let scene = Scene::from_json(
        r#"{
          "volume": {"source": "phantom.nrrd"},
          "transfer_function": {"materials": {"materials": [
            {"mean": 0, "sigma": 4, "color": [0, 0, 0], "opacity": 0},
            {"mean": 100, "sigma": 4, "color": [0.9, 0.3, 0.2], "opacity": 0.08},
            {"mean": 200, "sigma": 4, "color": [1, 1, 0.9], "opacity": 0.6}]}},
          "image": {"width": 96, "height": 96},
          "render": {"step": 0.5}
        }"#,
        Path::new("."),
    )
    .expect("scene");
    let cpu = Renderer::new(&scene, volume.clone(), 0)
        .expect("cpu renderer")
        .render(None)
        .image;
    let mut gpu = GpuRenderer::new(ctx, &scene, volume).expect("gpu renderer");
    let gpu = gpu.render().expect("gpu frame").image;
    let max = gpu
        .pixels
        .iter()
        .zip(&cpu.pixels)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0f32, f32::max)
        * 255.0;
    let p = psnr(&gpu, &cpu);
    eprintln!("materials: PSNR {p:.1} dB, max difference {max:.1}/255");
    assert!(p >= 40.0 && max <= 48.0, "PSNR {p:.1} dB, max {max:.1}/255");
    // Something was drawn: the core shows through the shell.
    let centre = cpu.pixels[48 * 96 + 48];
    assert!(centre.w > 0.5, "{centre:?}");
}
