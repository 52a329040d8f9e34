//! Level of detail over a store's pyramid (the engine's multi-level brick cache over one
//! `LevelSource` per level): `render.lod` 0 is today's bricked image bit for bit, a fixed
//! coarse level is that level's array rendered in memory, `auto` on a far camera reads
//! fewer bytes within a stated PSNR of the level-0 image, and a progressive frame from a
//! cold cache has no holes while the final frame equals the one rendered without it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use voxcast::brick::{BrickCache, BrickSource};
use voxcast::image::psnr;
use voxcast::{Image, Renderer, Scene, VoxelType};
use voxcast_zarr::{generate, LevelSource, Signal, Store, WriteOptions};

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("voxcast-lod-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 96³ Marschner–Lobb store in chunks of 16: levels of 96, 48, 24 and 12 points per axis.
fn ml_store(dir: &Path) -> PathBuf {
    let out = dir.join("ml.ome.zarr");
    let opts = WriteOptions {
        chunk: 16,
        ..WriteOptions::default()
    };
    generate(
        Signal::MarschnerLobb,
        [96, 96, 96],
        VoxelType::U16,
        &out,
        opts,
    )
    .unwrap();
    out
}

fn scene(store: &Path, size: u32, distance: f64, lod: &str) -> Scene {
    let text = format!(
        r#"{{"volume": {{"source": "{}"}},
            "transfer_function": {{"preset": "marschner-lobb"}},
            "camera": {{"distance_factor": {distance}}},
            "image": {{"width": {size}, "height": {size}}},
            "render": {{"lod": {lod}, "shading": {{"enabled": true}}}}}}"#,
        store.display()
    );
    Scene::from_json(&text, Path::new(".")).unwrap()
}

fn cache(store: &Store, levels: usize, s: &Scene) -> Arc<BrickCache> {
    let sources = store.levels[..levels]
        .iter()
        .map(|l| Arc::new(LevelSource::new(l.clone()).unwrap()) as Arc<dyn BrickSource>)
        .collect();
    Arc::new(BrickCache::new_levels(sources, 16, s.render.interpolation, 1 << 30).unwrap())
}

fn final_frame(r: &Renderer) -> Image {
    r.render_bricked(None, None)
        .unwrap()
        .expect("not cancelled")
        .image
}

fn assert_bit_identical(a: &Image, b: &Image, what: &str) {
    assert_eq!(a.pixels.len(), b.pixels.len());
    for (i, (p, q)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        assert_eq!(
            p.to_array().map(f32::to_bits),
            q.to_array().map(f32::to_bits),
            "{what}: pixel {i}: {p} != {q}"
        );
    }
}

fn coverage(a: &Image) -> usize {
    a.pixels.iter().filter(|p| p.w > 0.05).count()
}

#[test]
fn lod_zero_over_a_pyramid_is_the_single_level_bricked_image() {
    let d = tmpdir("zero");
    let path = ml_store(&d);
    let store = Store::open(&path).unwrap();
    assert_eq!(store.levels.len(), 4);
    let s = scene(&path, 48, 2.0, "0");
    let single = final_frame(&Renderer::new_bricked(&s, cache(&store, 1, &s), 2).unwrap());
    let pyramid = final_frame(&Renderer::new_bricked(&s, cache(&store, 4, &s), 2).unwrap());
    assert!(coverage(&single) > 300);
    assert_bit_identical(&single, &pyramid, "lod 0 over four levels");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_fixed_coarse_level_is_that_level_rendered_in_memory() {
    let d = tmpdir("fixed");
    let path = ml_store(&d);
    let store = Store::open(&path).unwrap();
    for level in [1usize, 2] {
        let s = scene(&path, 40, 2.0, &level.to_string());
        let r = Renderer::new_bricked(&s, cache(&store, 4, &s), 2).unwrap();
        assert_eq!(
            r.volume().grid().dims,
            store.levels[level].dims.map(|n| n as usize)
        );
        let bricked = final_frame(&r);
        let volume = Arc::new(store.read_level(level, 1 << 30).unwrap());
        let memory = Renderer::new(&s, volume, 2).unwrap().render(None).image;
        assert!(coverage(&memory) > 200, "level {level}");
        assert_bit_identical(&memory, &bricked, &format!("level {level}"));
    }
    // A level the store does not have is refused, naming the key.
    let s = scene(&path, 40, 2.0, "7");
    let err = Renderer::new_bricked(&s, cache(&store, 4, &s), 2)
        .err()
        .expect("level 7 of 4")
        .to_string();
    assert!(
        err.contains("render.lod") && err.contains("4 levels"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// The PSNR `auto` keeps against the level-0 image in this test (dB): the 96³ store seen
/// at 48² from distance 4 is drawn from level 2, a 24³ grid (26.5 dB measured; the 512³
/// figures in docs/bricks.md are 33–35 dB).
const AUTO_PSNR_DB: f64 = 25.0;

#[test]
fn auto_on_a_far_camera_reads_less_and_stays_close_to_level_zero() {
    let d = tmpdir("auto");
    let path = ml_store(&d);
    let store = Store::open(&path).unwrap();
    let s0 = scene(&path, 48, 4.0, "0");
    let r0 = Renderer::new_bricked(&s0, cache(&store, 4, &s0), 2).unwrap();
    let fine = final_frame(&r0);
    let fine_bytes = r0.brick_cache().unwrap().stats().read_bytes;
    let sa = scene(&path, 48, 4.0, "\"auto\"");
    let ra = Renderer::new_bricked(&sa, cache(&store, 4, &sa), 2).unwrap();
    let levels = ra.lod_levels().unwrap();
    assert!(
        levels.iter().all(|&l| l >= 1),
        "a far camera picks coarser levels: {levels:?}"
    );
    let coarse = final_frame(&ra);
    let st = ra.brick_cache().unwrap().stats();
    assert!(
        st.read_bytes * 4 < fine_bytes,
        "auto read {} bytes of bricks, level 0 {fine_bytes}",
        st.read_bytes
    );
    let db = psnr(&fine, &coarse);
    assert!(db >= AUTO_PSNR_DB, "PSNR {db:.1} dB");
    assert!(db.is_finite(), "auto drew the same image as level 0");
    // Nearer, the bricks facing the camera are finer than the far ones.
    let near = scene(&path, 48, 1.2, "\"auto\"");
    let rn = Renderer::new_bricked(&near, cache(&store, 4, &near), 2).unwrap();
    let levels = rn.lod_levels().unwrap();
    let (lo, hi) = (levels.iter().min().unwrap(), levels.iter().max().unwrap());
    assert!(lo < hi, "one level for the whole near view: {lo}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_progressive_frame_has_no_holes_and_the_final_frame_waits_for_its_bricks() {
    let d = tmpdir("progressive");
    let path = ml_store(&d);
    let store = Store::open(&path).unwrap();
    let s = scene(&path, 48, 2.0, "0");
    let reference = final_frame(&Renderer::new_bricked(&s, cache(&store, 4, &s), 2).unwrap());
    let r = Renderer::new_bricked(&s, cache(&store, 4, &s), 2).unwrap();
    let c = r.brick_cache().unwrap().clone();
    let quick = r
        .render_progressive(None)
        .unwrap()
        .expect("not cancelled")
        .image;
    // From a cold cache only the coarsest level's bricks were read (a 12³ level: one brick).
    let st = c.stats();
    assert_eq!(st.reads as usize, c.layout_of(3).count(), "{st:?}");
    // No holes: the coarse image covers what the final one covers, and is close to it.
    let (a, b) = (coverage(&reference), coverage(&quick));
    assert!(b * 10 >= a * 9 && b <= a * 11 / 10, "coverage {b} vs {a}");
    let db = psnr(&reference, &quick);
    assert!(db > 20.0, "progressive PSNR {db:.1} dB");
    // The final frame reads what it needs and is the image rendered without a progressive one.
    let full = final_frame(&r);
    assert_bit_identical(&reference, &full, "final after progressive");
    assert!(c.stats().reads > st.reads);
    std::fs::remove_dir_all(&d).unwrap();
}
