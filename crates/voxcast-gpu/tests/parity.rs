//! The GPU path against the CPU renderer, image for image: every bench scene, every mode,
//! filter and classification, lossless skipping, and the bricked path.
//!
//! Needs an adapter; CI installs Mesa's software Vulkan driver (llvmpipe). Without one the
//! tests say so and pass, unless `VOXCAST_GPU_TESTS=require` (set by `scripts/test`), when
//! a missing adapter fails them.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use voxcast::image::psnr;
use voxcast::sample::Interpolation;
use voxcast::scene::{Acceleration, Compositing, Mode, Scene};
use voxcast::transfer::Classification;
use voxcast::{Image, Renderer, Volume};
use voxcast_gpu::{GpuContext, GpuOptions, GpuRenderer};

/// The shared context (or one with a capped texture size); `None` when no adapter exists
/// and the tests may skip.
fn context(max_texture_size: Option<u32>) -> Option<Arc<GpuContext>> {
    static SHARED: OnceLock<Option<Arc<GpuContext>>> = OnceLock::new();
    match max_texture_size {
        None => SHARED.get_or_init(|| open(GpuOptions::default())).clone(),
        Some(m) => open(GpuOptions {
            max_texture_size: Some(m),
            ..Default::default()
        }),
    }
}

fn open(options: GpuOptions) -> Option<Arc<GpuContext>> {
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

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench/scenes")
}

fn read_file(path: &Path) -> voxcast::Result<Volume> {
    voxcast_io::read(path, &voxcast_io::ReadOptions::default())
        .map(|f| f.volume)
        .map_err(|e| voxcast::Error::file(path, e.to_string()))
}

/// Max difference in 8-bit steps over RGBA, and PSNR (RGB).
fn compare(gpu: &Image, cpu: &Image) -> (f32, f64) {
    let max = gpu
        .pixels
        .iter()
        .zip(&cpu.pixels)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0f32, f32::max);
    (max * 255.0, psnr(gpu, cpu))
}

fn render_both(ctx: &Arc<GpuContext>, scene: &Scene, volume: &Arc<Volume>) -> (Image, Image) {
    let cpu = Renderer::new(scene, volume.clone(), 0)
        .expect("cpu renderer")
        .render(None);
    let mut gpu = GpuRenderer::new(ctx.clone(), scene, volume.clone()).expect("gpu renderer");
    let frame = gpu.render().expect("gpu frame");
    (frame.image, cpu.image)
}

fn assert_agrees(what: &str, gpu: &Image, cpu: &Image, min_psnr: f64, max_steps: f32) {
    let (max, p) = compare(gpu, cpu);
    eprintln!("{what}: PSNR {p:.1} dB, max difference {max:.1}/255");
    assert!(p >= min_psnr, "{what}: PSNR {p:.1} dB < {min_psnr}");
    assert!(
        max <= max_steps,
        "{what}: max difference {max:.1}/255 > {max_steps}"
    );
}

fn small(scene: &mut Scene, size: u32) {
    scene.image.width = size;
    scene.image.height = size;
}

#[test]
fn every_bench_scene_matches_the_cpu() {
    let Some(ctx) = context(None) else { return };
    eprintln!("adapter: {}", ctx.adapter_name());
    let mut checked = 0;
    let mut entries: Vec<_> = std::fs::read_dir(scenes_dir())
        .expect("bench/scenes")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    entries.sort();
    for path in entries {
        let mut scene = Scene::load(&path).expect("bench scene");
        small(&mut scene, 96);
        let volume = match scene.load_volume(&read_file) {
            Ok(v) => Arc::new(v),
            Err(e) if scene.volume.fetch.is_some() => {
                eprintln!("skipping {}: {e}", path.display());
                continue;
            }
            Err(e) => panic!("{}: {e}", path.display()),
        };
        let (gpu, cpu) = render_both(&ctx, &scene, &volume);
        assert_agrees(&path.display().to_string(), &gpu, &cpu, 40.0, 48.0);
        checked += 1;
    }
    assert!(checked >= 7, "only {checked} scenes rendered");
}

/// A 40³ Marschner–Lobb volume of the given type, with a scene that sees some of it.
fn ml_scene(dtype: &str) -> (Scene, Arc<Volume>) {
    let text = format!(
        r#"{{"volume": {{"source": "marschner-lobb", "size": [40, 36, 44], "dtype": "{dtype}"}},
            "transfer_function": {{"preset": "marschner-lobb"}},
            "camera": {{"direction": [1, -0.7, 0.5], "up": [0, 0, 1]}},
            "image": {{"width": 64, "height": 56}},
            "render": {{"step": 0.5}}}}"#
    );
    let scene = Scene::from_json(&text, Path::new("ml.json")).expect("scene");
    let volume = Arc::new(scene.load_volume(&read_file).expect("volume"));
    (scene, volume)
}

#[test]
fn every_mode_filter_and_classification_matches_the_cpu() {
    let Some(ctx) = context(None) else { return };
    let (base, volume) = ml_scene("float32");
    for mode in [
        Mode::Composite,
        Mode::Mip,
        Mode::Minip,
        Mode::Average,
        Mode::Isosurface,
    ] {
        for filter in Interpolation::ALL {
            let classifications: &[Classification] = if mode == Mode::Composite {
                &[
                    Classification::Post,
                    Classification::Pre,
                    Classification::Preintegrated,
                ]
            } else {
                &[Classification::Post]
            };
            for &classification in classifications {
                if filter == Interpolation::Tricubic && classification == Classification::Pre {
                    continue; // refused by the engine: it would need a prefiltered colour volume
                }
                for shading in [false, true] {
                    if shading && !matches!(mode, Mode::Composite | Mode::Isosurface) {
                        continue;
                    }
                    let mut s = base.clone();
                    s.render.mode = mode;
                    s.render.interpolation = filter;
                    s.render.classification = classification;
                    s.render.shading.enabled = shading;
                    if mode == Mode::Isosurface {
                        s.render.iso_value = Some(0.5);
                    }
                    let (gpu, cpu) = render_both(&ctx, &s, &volume);
                    let what = format!(
                        "{mode:?} {} {classification:?} shading={shading}",
                        filter.name()
                    );
                    assert_agrees(&what, &gpu, &cpu, 40.0, 64.0);
                }
            }
        }
    }
}

#[test]
fn compositing_orders_jitter_and_projections_match_the_cpu() {
    let Some(ctx) = context(None) else { return };
    let (base, volume) = ml_scene("float32");
    let mut cases: Vec<(&str, Scene)> = Vec::new();
    let mut s = base.clone();
    s.render.compositing = Compositing::BackToFront;
    s.render.shading.enabled = true;
    cases.push(("back to front, shaded", s));
    let mut s = base.clone();
    s.render.jitter = true;
    s.render.seed = 7;
    cases.push(("jittered", s));
    let mut s = base.clone();
    s.camera.projection = voxcast::camera::Projection::Orthographic;
    cases.push(("orthographic", s));
    let mut s = base.clone();
    s.render.acceleration = Acceleration::NONE;
    cases.push(("no acceleration", s));
    let mut s = base.clone();
    s.render.step = 1.7;
    s.render.classification = Classification::Preintegrated;
    cases.push(("coarse pre-integrated", s));
    for (what, s) in cases {
        let (gpu, cpu) = render_both(&ctx, &s, &volume);
        assert_agrees(what, &gpu, &cpu, 40.0, 64.0);
    }
}

/// The float volume's [0, 1] values spread over `T`'s range.
fn converted<T: voxcast::volume::Voxel>(
    v: &Volume,
    lo: f64,
    hi: f64,
    cast: fn(f64) -> T,
) -> Arc<Volume>
where
    voxcast::Voxels<T>: voxcast::volume::IntoVoxelData,
{
    let data: Vec<T> = (0..v.data().len())
        .map(|i| cast(lo + v.data().get_f32(i) as f64 * (hi - lo)))
        .collect();
    Arc::new(Volume::from_vec(v.grid().clone(), data).expect("converted volume"))
}

#[test]
fn integer_volumes_keep_their_precision() {
    let Some(ctx) = context(None) else { return };
    let (base, float) = ml_scene("float32");
    let volumes = [
        ("uint8", converted(&float, 0.0, 255.0, |x| x.round() as u8)),
        (
            "int8",
            converted(&float, -128.0, 127.0, |x| x.round() as i8),
        ),
        (
            "uint16",
            converted(&float, 0.0, 65535.0, |x| x.round() as u16),
        ),
        (
            "int16",
            converted(&float, -1024.0, 3071.0, |x| x.round() as i16),
        ),
        (
            "int32",
            converted(&float, -70000.0, 70000.0, |x| x.round() as i32),
        ),
        ("float64", converted(&float, -1.0, 2.0, |x| x)),
    ];
    for (dtype, volume) in volumes {
        let mut s = base.clone();
        s.render.shading.enabled = true;
        let (gpu, cpu) = render_both(&ctx, &s, &volume);
        assert_agrees(dtype, &gpu, &cpu, 40.0, 64.0);
    }
}

#[test]
fn lossless_skipping_changes_no_pixel_on_the_gpu() {
    let Some(ctx) = context(None) else { return };
    let path = scenes_dir().join("sparse-blob.json");
    let mut scene = Scene::load(&path).expect("sparse scene");
    small(&mut scene, 96);
    let volume = Arc::new(scene.load_volume(&read_file).expect("volume"));
    let render = |accel: Acceleration| {
        let mut s = scene.clone();
        s.render.acceleration = accel;
        let mut gpu = GpuRenderer::new(ctx.clone(), &s, volume.clone()).expect("gpu");
        gpu.render().expect("frame")
    };
    let plain = render(Acceleration::parse("ert").expect("ert"));
    let skipping = render(Acceleration::DEFAULT);
    let (max, _) = compare(&skipping.image, &plain.image);
    assert!(max <= 1.0, "skipping moved a pixel by {max}/255");
    assert!(
        skipping.samples * 3 < plain.samples,
        "skipping took {} samples of {}",
        skipping.samples,
        plain.samples
    );
}

#[test]
fn a_volume_over_the_texture_limit_is_bricked_and_matches_the_cpu() {
    let Some(ctx) = context(Some(24)) else { return };
    let (base, volume) = ml_scene("uint16");
    let mut cases: Vec<(&str, Scene)> = Vec::new();
    let mut s = base.clone();
    s.render.shading.enabled = true;
    cases.push(("composite, shaded", s.clone()));
    s.render.compositing = Compositing::BackToFront;
    cases.push(("back to front", s));
    let mut s = base.clone();
    s.camera.projection = voxcast::camera::Projection::Orthographic;
    s.render.interpolation = Interpolation::CatmullRom;
    cases.push(("orthographic, Catmull-Rom", s));
    let mut s = base.clone();
    s.render.mode = Mode::Mip;
    cases.push(("mip", s));
    let mut s = base.clone();
    s.render.mode = Mode::Isosurface;
    s.render.iso_value = Some(0.5);
    s.render.shading.enabled = true;
    cases.push(("isosurface", s));
    let mut s = base.clone();
    s.render.classification = Classification::Preintegrated;
    s.camera.eye = Some([20.0, 18.0, 21.0]);
    s.camera.target = Some([60.0, 50.0, 40.0]);
    cases.push(("camera inside the volume, pre-integrated", s));
    for (what, s) in cases {
        let mut gpu = GpuRenderer::new(ctx.clone(), &s, volume.clone()).expect("gpu");
        assert!(
            gpu.bricks().bricks.len() >= 8,
            "{what}: {} bricks",
            gpu.bricks().bricks.len()
        );
        let frame = gpu.render().expect("frame");
        let cpu = Renderer::new(&s, volume.clone(), 0)
            .expect("cpu")
            .render(None);
        assert_agrees(what, &frame.image, &cpu.image, 40.0, 64.0);
    }
}

#[test]
fn moving_the_camera_reuses_the_upload() {
    let Some(ctx) = context(None) else { return };
    let (base, volume) = ml_scene("float32");
    let mut gpu = GpuRenderer::new(ctx.clone(), &base, volume.clone()).expect("gpu");
    let mut camera = base.camera.clone();
    camera.azimuth = 40.0;
    gpu.set_view(camera.clone(), 48, 40).expect("view");
    let frame = gpu.render().expect("frame");
    let mut s = base.clone();
    s.camera = camera;
    s.image.width = 48;
    s.image.height = 40;
    let cpu = Renderer::new(&s, volume, 0).expect("cpu").render(None);
    assert_agrees("moved camera", &frame.image, &cpu.image, 40.0, 64.0);
}

#[test]
fn filtering_in_the_shader_matches_the_cpu() {
    let Some(ctx) = open(GpuOptions {
        manual_filtering: true,
        ..Default::default()
    }) else {
        return;
    };
    let (base, volume) = ml_scene("uint16");
    for filter in Interpolation::ALL {
        for shading in [false, true] {
            let mut s = base.clone();
            s.render.interpolation = filter;
            s.render.shading.enabled = shading;
            let (gpu, cpu) = render_both(&ctx, &s, &volume);
            let what = format!("manual {} shading={shading}", filter.name());
            assert_agrees(&what, &gpu, &cpu, 40.0, 64.0);
        }
    }
}

#[test]
fn an_image_beyond_the_adapter_limits_is_a_clear_error() {
    let Some(ctx) = context(None) else { return };
    let (mut s, volume) = ml_scene("float32");
    s.image.width = 16384;
    s.image.height = 16384;
    let mut gpu = GpuRenderer::new(ctx.clone(), &s, volume).expect("gpu");
    match gpu.render() {
        Err(e) => {
            let text = e.to_string();
            eprintln!("{text}");
            assert!(
                text.contains("limit") || text.contains("out of memory"),
                "{text}"
            );
        }
        // An adapter with 4 GiB storage bindings can hold it: nothing to test there.
        Ok(frame) => assert_eq!(frame.image.width, 16384),
    }
}

#[test]
fn a_new_transfer_function_uploads_tables_and_occupancy_only() {
    let Some(ctx) = context(None) else { return };
    let path = scenes_dir().join("sparse-blob.json");
    let mut scene = Scene::load(&path).expect("sparse scene");
    small(&mut scene, 80);
    let volume = Arc::new(scene.load_volume(&read_file).expect("volume"));
    let mut gpu = GpuRenderer::new(ctx.clone(), &scene, volume.clone()).expect("gpu");
    let before = gpu.render().expect("frame");
    let mut edited = scene.clone();
    let tf = serde_json::json!({
        "space": "normalized",
        "opacity": [[0.0, 0.0], [0.2, 0.0], [0.3, 0.6], [1.0, 0.6]],
        "color": [[0.0, [1.0, 0.5, 0.0]], [1.0, [0.2, 0.4, 1.0]]]
    });
    edited.transfer_function = serde_json::from_value(tf).expect("tf");
    gpu.set_transfer_function(edited.transfer_function.clone())
        .expect("set tf");
    let after = gpu.render().expect("frame");
    let cpu = Renderer::new(&edited, volume, 0).expect("cpu").render(None);
    assert_agrees(
        "edited transfer function",
        &after.image,
        &cpu.image,
        40.0,
        64.0,
    );
    let (changed, _) = compare(&after.image, &before.image);
    assert!(changed > 10.0, "the edit changed nothing ({changed}/255)");
    // The occupancy followed the edit: skipping still samples what the new TF shows.
    assert_ne!(after.samples, before.samples);
}

#[test]
fn projection_skipping_changes_no_pixel_on_the_gpu() {
    let Some(ctx) = context(None) else { return };
    let path = scenes_dir().join("ml256-mip.json");
    let mut scene = Scene::load(&path).expect("mip scene");
    small(&mut scene, 96);
    scene.volume.size = Some([97; 3]);
    let volume = Arc::new(scene.load_volume(&read_file).expect("volume"));
    for mode in [Mode::Mip, Mode::Minip] {
        let render = |accel: Acceleration| {
            let mut s = scene.clone();
            s.render.mode = mode;
            s.render.acceleration = accel;
            let mut gpu = GpuRenderer::new(ctx.clone(), &s, volume.clone()).expect("gpu");
            gpu.render().expect("frame")
        };
        let plain = render(Acceleration::NONE);
        let skipping = render(Acceleration::DEFAULT);
        assert_eq!(
            skipping.image, plain.image,
            "{mode:?}: skipping moved a pixel on the GPU"
        );
        assert!(
            skipping.samples < plain.samples,
            "{mode:?}: skipping took {} samples of {}",
            skipping.samples,
            plain.samples
        );
        eprintln!(
            "{mode:?}: {} of {} samples",
            skipping.samples, plain.samples
        );
    }
}
