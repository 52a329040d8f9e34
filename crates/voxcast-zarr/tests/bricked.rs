//! Rendering a store level from bricks (the engine's brick cache over a `LevelSource`):
//! equal to rendering the level read whole, and a corrupt chunk named when a brick needs it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use voxcast::brick::BrickCache;
use voxcast::{Renderer, Scene, VoxelType};
use voxcast_zarr::{generate, LevelSource, Signal, Store, WriteOptions};

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("voxcast-bricked-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ml_store(dir: &Path) -> PathBuf {
    let out = dir.join("ml.ome.zarr");
    let opts = WriteOptions {
        chunk: 16,
        ..WriteOptions::default()
    };
    generate(
        Signal::MarschnerLobb,
        [45, 37, 41],
        VoxelType::U16,
        &out,
        opts,
    )
    .unwrap();
    out
}

fn scene(store: &Path, shaded: bool) -> Scene {
    let text = format!(
        r#"{{"volume": {{"source": "{}"}},
            "transfer_function": {{"preset": "marschner-lobb"}},
            "image": {{"width": 48, "height": 40}},
            "render": {{"shading": {{"enabled": {shaded}}}}}}}"#,
        store.display()
    );
    Scene::from_json(&text, Path::new(".")).unwrap()
}

fn bricked(s: &Scene, store: &Store) -> voxcast::Result<voxcast::Image> {
    let source = Arc::new(LevelSource::new(store.level(0)?.clone())?);
    let cache = BrickCache::new(source, 16, s.render.interpolation, 1 << 30)?;
    let r = Renderer::new_bricked(s, Arc::new(cache), 2)?;
    Ok(r.render_bricked(None, None)?.expect("not cancelled").image)
}

#[test]
fn a_store_rendered_from_bricks_equals_the_level_read_whole() {
    let d = tmpdir("equal");
    let path = ml_store(&d);
    let store = Store::open(&path).unwrap();
    for shaded in [false, true] {
        let s = scene(&path, shaded);
        let volume = Arc::new(store.read_level(0, 1 << 30).unwrap());
        let memory = Renderer::new(&s, volume, 2).unwrap().render(None).image;
        let image = bricked(&s, &store).unwrap();
        assert!(memory.pixels.iter().filter(|p| p.w > 0.1).count() > 200);
        for (i, (a, b)) in memory.pixels.iter().zip(&image.pixels).enumerate() {
            assert_eq!(
                a.to_array().map(f32::to_bits),
                b.to_array().map(f32::to_bits),
                "shaded {shaded}: pixel {i}: {a} != {b}"
            );
        }
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_corrupt_chunk_fails_the_bricked_frame_naming_store_and_chunk() {
    let d = tmpdir("corrupt");
    let path = ml_store(&d);
    let store = Store::open(&path).unwrap();
    let key = store.level(0).unwrap().chunk_key([1, 1, 1]);
    std::fs::write(path.join(&key), b"not zstd at all").unwrap();
    let err = bricked(&scene(&path, false), &store)
        .err()
        .expect("the corrupt chunk is read")
        .to_string();
    assert!(err.contains(&path.display().to_string()), "{err}");
    assert!(err.contains(&format!("chunk '{key}'")), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}
