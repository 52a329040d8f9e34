//! Measures each reconstruction filter against the exact Marschner–Lobb signal on a scene
//! (default `bench/scenes/ml41-trilinear.json`): PSNR of the rendered image against the image
//! of the analytic field, same camera and transfer function.
//!
//!     cargo run --release --example filters [SCENE.json]

use std::path::PathBuf;
use std::sync::Arc;

use voxcast::image::psnr;
use voxcast::sample::Interpolation;
use voxcast::synthetic::{AnalyticField, Generator};
use voxcast::{Renderer, Scene};

fn main() -> voxcast::Result<()> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../bench/scenes/ml41-trilinear.json"
            ))
        });
    let scene = Scene::load(&path)?;
    let size = scene.volume.size.unwrap_or([41; 3]);
    let volume =
        Arc::new(scene.load_volume(&|p| Err(voxcast::Error::file(p, "synthetic scenes only")))?);
    let reference = Renderer::new(&scene, volume.clone(), 0)?
        .render_field(&AnalyticField::new(Generator::MarschnerLobb, size))
        .image;
    println!(
        "{}: PSNR against the analytic signal ({}x{})",
        path.display(),
        scene.image.width,
        scene.image.height
    );
    for f in [
        Interpolation::Nearest,
        Interpolation::Trilinear,
        Interpolation::CatmullRom,
        Interpolation::Tricubic,
        Interpolation::Bspline,
    ] {
        let mut s = scene.clone();
        s.render.interpolation = f;
        let img = Renderer::new(&s, volume.clone(), 0)?.render(None).image;
        println!("  {:12} {:5.1} dB", f.name(), psnr(&img, &reference));
    }
    Ok(())
}
