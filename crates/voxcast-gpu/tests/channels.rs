//! Multi-channel volumes on the GPU path against the CPU renderer: two to four channels with
//! their own transfer functions over u8, u16 and f32 voxels, shaded and not, every filter,
//! cut into bricks, with a hidden channel, restyled in place, through cut faces and after
//! the camera moved.
//!
//! Needs an adapter (CI: Mesa's llvmpipe); without one the test says so and passes, unless
//! `VOXCAST_GPU_TESTS=require`.

use std::path::Path;
use std::sync::Arc;

use serde_json::{json, Value};
use voxcast::channel::ChannelSpec;
use voxcast::image::psnr;
use voxcast::scene::{Acceleration, CameraSpec, Scene};
use voxcast::{Grid, Image, Renderer, Volume, VoxelType};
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

const N: usize = 40;

/// Channel c's value at grid point p, before scaling: two balls, a modulated ball and a
/// shell, overlapping, each with its own range.
fn field(c: usize, p: [f32; 3]) -> f32 {
    let d = |q: [f32; 3]| {
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
    };
    match c {
        0 => (1.0 - d([14.0, 16.0, 20.0]) / 12.0).max(0.0),
        1 => (1.0 - d([25.0, 22.0, 18.0]) / 10.0).max(0.0),
        2 => {
            let wave = 0.5 + 0.5 * (p[0] * 0.45).sin() * (p[1] * 0.35).cos();
            wave * (1.0 - d([20.0, 26.0, 24.0]) / 13.0).max(0.0)
        }
        _ => (1.0 - (d([20.0, 20.0, 20.0]) - 14.0).abs() / 3.0).max(0.0),
    }
}

/// A `count`-channel volume of `dtype` voxels (channel c's values span about (c + 1) units of
/// the type's scale, so every channel has its own range).
fn volume(count: usize, dtype: VoxelType) -> Arc<Volume> {
    let grid = Grid::new([N; 3], [1.0, 1.0, 1.2], [0.0; 3]).unwrap();
    let channel = |c: usize| -> Volume {
        let values: Vec<f32> = (0..N * N * N)
            .map(|at| {
                let p = [
                    (at % N) as f32,
                    ((at / N) % N) as f32,
                    (at / (N * N)) as f32,
                ];
                field(c, p)
            })
            .collect();
        let span = (c + 1) as f32 / 4.0;
        match dtype {
            VoxelType::U8 => {
                let v = values
                    .iter()
                    .map(|x| (x * span * 255.0).round() as u8)
                    .collect();
                Volume::from_vec(grid, v)
            }
            VoxelType::U16 => {
                let v = values
                    .iter()
                    .map(|x| (x * span * 60000.0).round() as u16)
                    .collect();
                Volume::from_vec(grid, v)
            }
            _ => Volume::from_vec(
                grid,
                values.iter().map(|x| x * span * 500.0 - 20.0).collect(),
            ),
        }
        .unwrap()
    };
    let rest = (1..count).map(|c| Arc::new(channel(c))).collect();
    Arc::new(channel(0).with_channels(rest).unwrap())
}

/// Channel c's transfer function (normalized over its own range); `gradient_opacity` puts
/// gradient-magnitude opacity on channel 2.
fn tf(c: usize, gradient_opacity: bool) -> Value {
    let (opacity, colour) = match c {
        0 => (
            json!([[0, 0], [0.3, 0], [0.7, 0.5], [1, 0.8]]),
            [1.0, 0.3, 0.2],
        ),
        1 => (
            json!([[0, 0], [0.4, 0], [0.6, 0.3], [1, 0.3]]),
            [0.2, 1.0, 0.3],
        ),
        2 => (json!([[0, 0], [0.35, 0], [1, 0.4]]), [0.2, 0.4, 1.0]),
        _ => (json!([[0, 0], [0.3, 0.02], [1, 0.25]]), [1.0, 0.9, 0.2]),
    };
    let mut t = json!({
        "space": "normalized",
        "opacity": opacity,
        "color": [[0, [colour[0] * 0.5, colour[1] * 0.5, colour[2] * 0.5]], [1, colour]],
    });
    if gradient_opacity && c == 2 {
        t["gradient_opacity"] = json!([[0, 0.1], [0.03, 1]]);
    }
    t
}

fn specs(count: usize, gradient_opacity: bool) -> Vec<Value> {
    (0..count)
        .map(|c| json!({"name": format!("c{c}"), "transfer_function": tf(c, gradient_opacity)}))
        .collect()
}

fn scene(channels: Vec<Value>, shaded: bool) -> Scene {
    let text = json!({
        "volume": {"source": "in-memory"},
        "image": {"width": 64, "height": 64},
        "render": {"step": 0.5, "shading": {"enabled": shaded, "shininess": 12}},
        "channels": channels,
    })
    .to_string();
    Scene::from_json(&text, Path::new("channels.json")).expect("scene")
}

/// (PSNR, share of pixels more than 8/255 apart on some channel, largest difference in
/// 8-bit steps).
fn compare(gpu: &Image, cpu: &Image) -> (f64, f64, f32) {
    let diff = |(a, b): (&glam::Vec4, &glam::Vec4)| (*a - *b).abs().max_element();
    let off = gpu
        .pixels
        .iter()
        .zip(&cpu.pixels)
        .filter(|p| diff(*p) > 8.0 / 255.0)
        .count();
    let max = gpu
        .pixels
        .iter()
        .zip(&cpu.pixels)
        .map(diff)
        .fold(0.0, f32::max);
    (
        psnr(gpu, cpu),
        off as f64 / cpu.pixels.len() as f64,
        max * 255.0,
    )
}

fn cpu_image(s: &Scene, volume: &Arc<Volume>) -> Image {
    Renderer::new(s, volume.clone(), 0)
        .unwrap()
        .render(None)
        .image
}

/// Renders `s` on both paths and checks the GPU image against the CPU's.
fn check(ctx: &Arc<GpuContext>, s: &Scene, volume: &Arc<Volume>, what: &str) -> GpuRenderer {
    let cpu = cpu_image(s, volume);
    assert!(cpu.pixels.iter().any(|c| c.w > 0.2), "{what}: empty");
    let mut gpu = GpuRenderer::new(ctx.clone(), s, volume.clone()).expect("gpu");
    let image = gpu.render().expect("frame").image;
    let (p, off, max) = compare(&image, &cpu);
    eprintln!(
        "{what}: PSNR {p:.1} dB, {:.2}% off, max {max:.1}/255",
        off * 100.0
    );
    assert!(p >= 40.0 && off < 0.01, "{what}: PSNR {p:.1}, {off}");
    gpu
}

#[test]
fn several_channels_match_the_cpu() {
    let Some(ctx) = context(GpuOptions::default()) else {
        return;
    };
    // (dtype, channels, shaded, skipping): each voxel kind, two to four channels (RG and
    // RGBA texels), shaded and not, and one scene walked without skipping. Each case is a
    // pipeline, seconds on llvmpipe: a few that cover the combinations, not their product.
    let cases = [
        (VoxelType::U8, 2, true, true),
        (VoxelType::U16, 3, false, true),
        (VoxelType::F32, 3, true, true),
        (VoxelType::U8, 4, true, true),
        (VoxelType::F32, 4, false, false),
    ];
    for (dtype, count, shaded, skipping) in cases {
        let volume = volume(count, dtype);
        let mut s = scene(specs(count, shaded), shaded);
        if !skipping {
            s.render.acceleration = Acceleration::NONE;
        }
        let what = format!("{count} {dtype} channels, shaded {shaded}, skipping {skipping}");
        check(&ctx, &s, &volume, &what);
    }
}

#[test]
fn every_filter_matches_the_cpu() {
    let Some(ctx) = context(GpuOptions::default()) else {
        return;
    };
    for (dtype, filter) in [
        (VoxelType::U8, "bspline"),
        (VoxelType::F32, "nearest"),
        (VoxelType::F32, "catmull-rom"),
    ] {
        let volume = volume(3, dtype);
        let mut s = scene(specs(3, true), true);
        s.render.interpolation = serde_json::from_value(json!(filter)).unwrap();
        check(&ctx, &s, &volume, &format!("3 {dtype} channels, {filter}"));
    }
}

#[test]
fn channels_render_across_bricks() {
    let Some(ctx) = context(GpuOptions {
        max_texture_size: Some(24),
        ..Default::default()
    }) else {
        return;
    };
    for (dtype, filter) in [
        (VoxelType::U8, "trilinear"),
        (VoxelType::F32, "catmull-rom"),
    ] {
        let volume = volume(3, dtype);
        let mut s = scene(specs(3, true), true);
        s.render.interpolation = serde_json::from_value(json!(filter)).unwrap();
        let what = format!("bricked 3 {dtype} channels, {filter}");
        let gpu = check(&ctx, &s, &volume, &what);
        assert!(gpu.bricks().is_bricked());
    }
}

#[test]
fn a_hidden_channel_matches_the_cpu() {
    let Some(ctx) = context(GpuOptions::default()) else {
        return;
    };
    // One voxel kind: the others are covered above (each case is a pipeline, seconds on llvmpipe).
    {
        let dtype = VoxelType::F32;
        let volume = volume(3, dtype);
        let all = scene(specs(3, true), true);
        let mut hidden = specs(3, true);
        hidden[0]["visible"] = json!(false);
        let hidden = scene(hidden, true);
        assert!(
            cpu_image(&all, &volume).pixels != cpu_image(&hidden, &volume).pixels,
            "hiding channel 0 changes the image"
        );
        check(
            &ctx,
            &hidden,
            &volume,
            &format!("3 {dtype} channels, channel 0 hidden"),
        );
        let mut none = specs(3, true);
        for c in none.iter_mut() {
            c["visible"] = json!(false);
        }
        let mut gpu =
            GpuRenderer::new(ctx.clone(), &scene(none, true), volume.clone()).expect("gpu");
        let image = gpu.render().expect("frame").image;
        assert!(
            image.pixels.iter().all(|p| p.w == 0.0),
            "every channel hidden: empty"
        );
    }
}

#[test]
fn restyled_channels_match_a_fresh_renderer() {
    let Some(ctx) = context(GpuOptions::default()) else {
        return;
    };
    let volume = volume(3, VoxelType::U8);
    let start = scene(specs(3, false), true);
    let mut gpu = GpuRenderer::new(ctx.clone(), &start, volume.clone()).expect("gpu");
    let first = gpu.render().expect("frame").image;
    // New transfer functions (gradient opacity on channel 2, swapped colours), channel 1
    // hidden.
    let mut restyle = specs(3, true);
    restyle[0]["transfer_function"] = tf(1, false);
    restyle[1]["visible"] = json!(false);
    let target = scene(restyle.clone(), true);
    let specs: Vec<ChannelSpec> = serde_json::from_value(Value::Array(restyle)).unwrap();
    gpu.set_channels(specs).expect("restyle on the GPU");
    let restyled = gpu.render().expect("frame").image;
    assert!(
        restyled.pixels != first.pixels,
        "the restyle changes the image"
    );
    let mut fresh = check(&ctx, &target, &volume, "restyled channels");
    let fresh = fresh.render().expect("frame").image;
    let (p, off, max) = compare(&restyled, &fresh);
    eprintln!(
        "restyled against a fresh GPU renderer: PSNR {p:.1} dB, {:.2}% off, max {max:.1}/255",
        off * 100.0
    );
    assert!(
        restyled.pixels == fresh.pixels,
        "restyled = fresh, bit for bit"
    );
    // The number of channels cannot change.
    let two: Vec<ChannelSpec> =
        serde_json::from_value(Value::Array(self::specs(2, false))).unwrap();
    assert!(gpu.set_channels(two).is_err());
}

#[test]
fn cut_faces_on_channels_match_the_cpu() {
    let Some(ctx) = context(GpuOptions::default()) else {
        return;
    };
    // One voxel kind: the others are covered above (each case is a pipeline, seconds on llvmpipe).
    {
        let dtype = VoxelType::F32;
        let volume = volume(3, dtype);
        let mut cut = scene(specs(3, true), true);
        // Through the middle of the balls (z = 20 voxels of 1.2), facing the default eye.
        cut.render.clip = Some(voxcast::clip::ClipSpec {
            planes: vec![[0.0, 0.0, -1.0, 24.0], [1.0, 0.0, 0.0, -18.0]],
            cut_faces: true,
            ..Default::default()
        });
        let mut plain = cut.clone();
        plain.render.clip.as_mut().unwrap().cut_faces = false;
        assert!(
            cpu_image(&plain, &volume).pixels != cpu_image(&cut, &volume).pixels,
            "the cut faces shade differently"
        );
        check(
            &ctx,
            &cut,
            &volume,
            &format!("3 {dtype} channels, cut faces"),
        );
    }
}

#[test]
fn a_moved_camera_matches_the_cpu() {
    let Some(ctx) = context(GpuOptions::default()) else {
        return;
    };
    let volume = volume(3, VoxelType::F32);
    let s = scene(specs(3, true), true);
    let mut gpu = GpuRenderer::new(ctx, &s, volume.clone()).expect("gpu");
    let camera = CameraSpec {
        direction: [0.3, -1.0, 0.4],
        ..s.camera.clone()
    };
    gpu.set_view(camera.clone(), 48, 40).expect("view");
    let mut cpu = Renderer::new(&s, volume, 0).unwrap();
    cpu.set_view(camera, 48, 40).unwrap();
    let want = cpu.render(None).image;
    let (p, off, max) = compare(&gpu.render().expect("frame").image, &want);
    eprintln!(
        "moved camera: PSNR {p:.1} dB, {:.2}% off, max {max:.1}/255",
        off * 100.0
    );
    assert!(want.pixels.iter().any(|c| c.w > 0.2), "empty");
    assert!(p >= 40.0 && off < 0.01, "PSNR {p:.1}, {off}");
}
