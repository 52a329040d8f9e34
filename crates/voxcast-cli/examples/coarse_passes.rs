//! How good is each kind of coarse pass per millisecond? Renders a scene at full quality,
//! then at each candidate reduction (longer step, jitter, pre-integration, half resolution)
//! on the same prepared renderer as the viewer does, and prints the render time (median of
//! a few frames) and the PSNR against the full frame (half-resolution frames upscaled
//! bilinearly, as the page draws them).
//!
//!     cargo run --release -p voxcast-cli --example coarse_passes -- bench/scenes/ct-chest-bone.json

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use voxcast::image::{psnr, Image};
use voxcast::transfer::Classification;
use voxcast::{Renderer, Scene};

fn main() -> anyhow::Result<()> {
    let path = std::env::args()
        .nth(1)
        .ok_or_else(|| anyhow::anyhow!("usage: coarse_passes SCENE.json [threads]"))?;
    let threads: usize = std::env::args().nth(2).map_or(Ok(2), |t| t.parse())?;
    let scene = Scene::load(Path::new(&path))?;
    let volume =
        Arc::new(scene.load_volume(&|p| {
            Ok(voxcast_io::read(p, &voxcast_io::ReadOptions::default())?.volume)
        })?);
    let mut renderer = Renderer::new(&scene, volume, threads)?;
    let frames = 5;
    let time = |r: &mut Renderer| -> (f64, Image) {
        let mut times = Vec::new();
        let mut image = None;
        for _ in 0..frames {
            let t = Instant::now();
            let f = r.render(None);
            times.push(t.elapsed().as_secs_f64() * 1e3);
            image = Some(f.image);
        }
        times.sort_by(f64::total_cmp);
        (times[frames / 2], image.expect("frames > 0"))
    };
    let (full_ms, full) = time(&mut renderer);
    println!("full {full_ms:.1} ms");
    let base = scene.render.clone();
    for scale in [1u32, 2] {
        for classification in [Classification::Post, Classification::Preintegrated] {
            for step_factor in [1.0, 1.5, 2.0, 3.0, 4.0, 6.0] {
                for jitter in [false, true] {
                    let mut render = base.clone();
                    render.step *= step_factor;
                    render.classification = classification;
                    render.jitter = jitter;
                    render.seed = 7;
                    renderer.set_render(render)?;
                    let (w, h) = (
                        scene.image.width.div_ceil(scale),
                        scene.image.height.div_ceil(scale),
                    );
                    renderer.set_view(scene.camera.clone(), w, h)?;
                    let t = Instant::now();
                    renderer.set_render(base.clone())?;
                    let mut render = base.clone();
                    render.step *= step_factor;
                    render.classification = classification;
                    render.jitter = jitter;
                    render.seed = 7;
                    renderer.set_render(render)?;
                    let switch_ms = t.elapsed().as_secs_f64() * 1e3 / 2.0;
                    let (ms, image) = time(&mut renderer);
                    let shown = if scale == 1 {
                        image
                    } else {
                        upscale(&image, full.width, full.height)
                    };
                    println!(
                        "scale {scale} {classification:?} step x{step_factor} jitter {jitter}: {ms:.1} ms ({:.2}x cheaper), switch {switch_ms:.1} ms, psnr {:.1} dB",
                        full_ms / ms,
                        psnr(&full, &shown)
                    );
                }
            }
        }
    }
    Ok(())
}

/// Bilinear upscaling of a premultiplied image (pixel centres aligned, as a canvas draws it).
fn upscale(small: &Image, width: u32, height: u32) -> Image {
    let mut out = Image::new(width, height);
    let (sw, sh) = (small.width as f32, small.height as f32);
    let at = |x: i64, y: i64| {
        let x = x.clamp(0, small.width as i64 - 1) as usize;
        let y = y.clamp(0, small.height as i64 - 1) as usize;
        small.pixels[y * small.width as usize + x]
    };
    for y in 0..height {
        for x in 0..width {
            let fx = (x as f32 + 0.5) * sw / width as f32 - 0.5;
            let fy = (y as f32 + 0.5) * sh / height as f32 - 0.5;
            let (x0, y0) = (fx.floor(), fy.floor());
            let (tx, ty) = (fx - x0, fy - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let top = at(x0, y0) * (1.0 - tx) + at(x0 + 1, y0) * tx;
            let bottom = at(x0, y0 + 1) * (1.0 - tx) + at(x0 + 1, y0 + 1) * tx;
            out.pixels[(y * width + x) as usize] = top * (1.0 - ty) + bottom * ty;
        }
    }
    out
}
