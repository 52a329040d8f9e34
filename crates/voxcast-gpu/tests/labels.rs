//! Label maps on the GPU path against the CPU renderer: labelled spheres in every label mode
//! and both label interpolations, shaded, with skipping on and off, and cut into bricks.
//!
//! Needs an adapter (CI: Mesa's llvmpipe); without one the test says so and passes, unless
//! `VOXCAST_GPU_TESTS=require`.

use std::path::Path;
use std::sync::Arc;

use voxcast::image::psnr;
use voxcast::label::LabelMap;
use voxcast::scene::{Acceleration, Scene};
use voxcast::{Grid, Image, Renderer, Volume};
use voxcast_gpu::{GpuContext, GpuOptions, GpuRenderer};

fn context(options: GpuOptions) -> Option<Arc<GpuContext>> {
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

/// Three overlapping labelled balls (u16 ids, one above 255) over a smooth intensity.
fn volume() -> Arc<Volume> {
    let n = 40;
    let balls = [
        ([14.0, 16.0, 20.0], 9.0, 1u16),
        ([25.0, 22.0, 18.0], 8.0, 300),
        ([20.0, 28.0, 24.0], 7.0, 2),
    ];
    let mut ids = vec![0u16; n * n * n];
    let mut values = vec![0.0f32; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let at = i + n * (j + n * k);
                let p = [i as f32, j as f32, k as f32];
                let r =
                    ((p[0] - 20.0).powi(2) + (p[1] - 20.0).powi(2) + (p[2] - 20.0).powi(2)).sqrt();
                values[at] = (200.0 - 12.0 * r).max(0.0);
                for &(c, radius, id) in &balls {
                    let d2: f32 = (0..3).map(|a| (p[a] - c[a]).powi(2)).sum();
                    if d2 <= radius * radius {
                        ids[at] = id;
                    }
                }
            }
        }
    }
    let grid = Grid::new([n; 3], [1.0, 1.0, 1.2], [0.0; 3]).unwrap();
    let data = voxcast::VoxelData::U16(voxcast::Voxels::from_vec(ids));
    let map = LabelMap::from_voxels(&data, [n; 3], "labels").unwrap();
    Arc::new(
        Volume::from_vec(grid, values)
            .unwrap()
            .with_labels(Arc::new(map))
            .unwrap(),
    )
}

fn scene(mode: &str, interpolation: &str) -> Scene {
    let text = format!(
        r#"{{
          "volume": {{"source": "spheres"}},
          "transfer_function": {{"space": "data", "opacity": [[0, 0], [40, 0], [120, 0.3]],
                                 "color": [[0, [0.2, 0.2, 1]], [200, [1, 1, 1]]]}},
          "image": {{"width": 64, "height": 64}},
          "render": {{"step": 0.5, "shading": {{"enabled": true, "shininess": 12}}}},
          "labels": {{"mode": "{mode}", "interpolation": "{interpolation}",
                      "entries": {{"1": {{"color": [1, 0.2, 0.1], "opacity": 0.6}},
                                   "2": {{"visible": false}},
                                   "300": {{"color": [0.1, 0.9, 0.3]}}}}}}
        }}"#
    );
    Scene::from_json(&text, Path::new("labels.json")).expect("scene")
}

/// (PSNR, share of pixels more than 8/255 apart on some channel).
fn compare(gpu: &Image, cpu: &Image) -> (f64, f64) {
    let off = gpu
        .pixels
        .iter()
        .zip(&cpu.pixels)
        .filter(|(a, b)| (**a - **b).abs().max_element() > 8.0 / 255.0)
        .count();
    (psnr(gpu, cpu), off as f64 / cpu.pixels.len() as f64)
}

#[test]
fn every_label_mode_matches_the_cpu() {
    let Some(ctx) = context(GpuOptions::default()) else {
        return;
    };
    let volume = volume();
    for mode in ["labels", "colorize", "outline"] {
        for interpolation in ["smooth", "nearest"] {
            for skipping in [true, false] {
                let mut s = scene(mode, interpolation);
                if !skipping {
                    s.render.acceleration = Acceleration::NONE;
                }
                let cpu = Renderer::new(&s, volume.clone(), 0)
                    .unwrap()
                    .render(None)
                    .image;
                let mut gpu = GpuRenderer::new(ctx.clone(), &s, volume.clone()).expect("gpu");
                let gpu = gpu.render().expect("frame").image;
                let (p, off) = compare(&gpu, &cpu);
                eprintln!(
                    "{mode} {interpolation} skipping {skipping}: PSNR {p:.1} dB, {:.2}% off",
                    off * 100.0
                );
                assert!(cpu.pixels.iter().any(|c| c.w > 0.2), "{mode}: empty");
                assert!(
                    p >= 40.0 && off < 0.01,
                    "{mode} {interpolation}: PSNR {p:.1}, {off}"
                );
            }
        }
    }
}

#[test]
fn labels_render_across_bricks() {
    let Some(ctx) = context(GpuOptions {
        max_texture_size: Some(24),
        ..Default::default()
    }) else {
        return;
    };
    let volume = volume();
    let s = scene("labels", "smooth");
    let cpu = Renderer::new(&s, volume.clone(), 0)
        .unwrap()
        .render(None)
        .image;
    let mut gpu = GpuRenderer::new(ctx, &s, volume).expect("gpu");
    assert!(gpu.bricks().is_bricked());
    let gpu = gpu.render().expect("frame").image;
    let (p, off) = compare(&gpu, &cpu);
    eprintln!("bricked labels: PSNR {p:.1} dB, {:.2}% off", off * 100.0);
    assert!(p >= 40.0 && off < 0.01, "PSNR {p:.1}, {off}");
}

#[test]
fn cut_faces_on_labels_match_the_cpu() {
    let Some(ctx) = context(GpuOptions::default()) else {
        return;
    };
    let volume = volume();
    for mode in ["labels", "colorize", "outline"] {
        let mut s = scene(mode, "smooth");
        // Through the middle of the balls (z = 20 voxels of 1.2), facing the default eye.
        let mut cut = s.clone();
        cut.render.clip = Some(voxcast::clip::ClipSpec {
            planes: vec![[0.0, 0.0, -1.0, 24.0], [1.0, 0.0, 0.0, -18.0]],
            cut_faces: true,
            ..Default::default()
        });
        s.render.clip = Some(voxcast::clip::ClipSpec {
            cut_faces: false,
            ..cut.render.clip.clone().unwrap()
        });
        let render_cpu = |s: &Scene| {
            Renderer::new(s, volume.clone(), 0)
                .unwrap()
                .render(None)
                .image
        };
        let (plain, faced) = (render_cpu(&s), render_cpu(&cut));
        assert!(
            plain.pixels != faced.pixels,
            "{mode}: the cut faces shade differently"
        );
        let mut gpu = GpuRenderer::new(ctx.clone(), &cut, volume.clone()).expect("gpu");
        let gpu = gpu.render().expect("frame").image;
        let (p, off) = compare(&gpu, &faced);
        eprintln!(
            "{mode} with cut faces: PSNR {p:.1} dB, {:.2}% off",
            off * 100.0
        );
        assert!(p >= 40.0 && off < 0.01, "{mode}: PSNR {p:.1}, {off}");
    }
}

#[test]
fn restyled_labels_match_a_fresh_renderer() {
    let Some(ctx) = context(GpuOptions::default()) else {
        return;
    };
    let volume = volume();
    let mut gpu = GpuRenderer::new(ctx, &scene("colorize", "smooth"), volume.clone()).expect("gpu");
    let mut cpu = Renderer::new(&scene("colorize", "smooth"), volume.clone(), 0).unwrap();
    for (mode, interpolation) in [("labels", "nearest"), ("outline", "smooth")] {
        let mut target = scene(mode, interpolation);
        let labels = target.labels.as_mut().unwrap();
        labels.entries.get_mut("1").unwrap().color = Some([0.1, 0.3, 1.0]);
        labels.entries.get_mut("2").unwrap().visible = Some(true);
        gpu.set_labels(labels.clone()).expect("restyle on the GPU");
        cpu.set_labels(labels.clone()).expect("restyle on the CPU");
        let fresh = Renderer::new(&target, volume.clone(), 0)
            .unwrap()
            .render(None)
            .image;
        let restyled = cpu.render(None).image;
        assert!(
            restyled.pixels == fresh.pixels,
            "{mode}: CPU restyle is a fresh render"
        );
        let (p, off) = compare(&gpu.render().expect("frame").image, &fresh);
        eprintln!(
            "restyled to {mode} {interpolation}: PSNR {p:.1} dB, {:.2}% off",
            off * 100.0
        );
        assert!(p >= 40.0 && off < 0.01, "{mode}: PSNR {p:.1}, {off}");
    }
    // The file cannot change, and labels cannot appear on a renderer made without them.
    let mut other = scene("labels", "smooth").labels.unwrap();
    other.source = Some("elsewhere.nrrd".into());
    assert!(cpu.set_labels(other).is_err());
}
