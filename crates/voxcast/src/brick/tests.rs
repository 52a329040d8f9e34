//! Bricked rendering against the in-memory renderer, and the cache's budget and reads.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use super::*;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::render::Renderer;
use crate::sample::Interpolation;
use crate::scene::{ImageSpec, Mode, RenderSpec, Scene, TransferFunctionSpec, VolumeSpec};
use crate::synthetic::Generator;
use crate::transfer::{Classification, TfSpace};
use crate::volume::{Grid, ValueRange, Volume, VoxelType};

/// Marschner–Lobb on a grid whose axes are not whole bricks (16-cell bricks cut at the faces).
fn volume() -> Arc<Volume> {
    Arc::new(
        Generator::MarschnerLobb
            .generate([41, 34, 47], VoxelType::U16)
            .unwrap(),
    )
}

fn scene(render: RenderSpec) -> Scene {
    let ml = crate::transfer::preset("marschner-lobb").unwrap();
    Scene {
        volume: VolumeSpec {
            source: "marschner-lobb".into(),
            size: Some([41, 34, 47]),
            dtype: None,
            fetch: None,
            spacing: None,
            origin: None,
        },
        transfer_function: TransferFunctionSpec {
            preset: None,
            space: Some(TfSpace::Normalized),
            opacity: Some(ml.opacity),
            color: Some(ml.color),
            unit_distance: Some(0.5),
            gradient_opacity: None,
            materials: None,
            preset_file: None,
            colormap: None,
            two_d: None,
        },
        camera: Default::default(),
        image: ImageSpec {
            width: 40,
            height: 36,
            ..Default::default()
        },
        render,
        labels: None,
        channels: None,
        base_dir: None,
    }
}

/// The scene's frame in memory and from bricks of 16 cells (budget `budget`).
fn both(s: &Scene, volume: &Arc<Volume>, budget: u64) -> (Image, Result<Image>) {
    let memory = Renderer::new(s, volume.clone(), 2)
        .unwrap()
        .render(None)
        .image;
    let source = Arc::new(VolumeSource::new(volume.clone(), 8).unwrap());
    let bricked = BrickCache::new(source, 16, s.render.interpolation, budget)
        .and_then(|cache| Renderer::new_bricked(s, Arc::new(cache), 2))
        .and_then(|r| r.render_bricked(None, None))
        .map(|f| f.expect("not cancelled").image);
    (memory, bricked)
}

/// (largest channel difference, pixels not bit-identical).
fn compare(a: &Image, b: &Image) -> (f32, usize) {
    let mut worst = 0.0f32;
    let mut differ = 0;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        worst = worst.max((*p - *q).abs().max_element());
        differ += (p.to_array().map(f32::to_bits) != q.to_array().map(f32::to_bits)) as usize;
    }
    (worst, differ)
}

/// The modes of the bar: composite unshaded and shaded, MIP, MinIP, average, isosurface.
fn modes() -> Vec<(&'static str, RenderSpec)> {
    let base = RenderSpec {
        step: 0.7,
        ..Default::default()
    };
    let mut shaded = base.clone();
    shaded.shading.enabled = true;
    let with = |mode| RenderSpec {
        mode,
        ..base.clone()
    };
    let mut iso = with(Mode::Isosurface);
    iso.iso_value = Some(0.5);
    iso.shading.enabled = true;
    vec![
        ("composite", base.clone()),
        ("composite-shaded", shaded),
        ("mip", with(Mode::Mip)),
        ("minip", with(Mode::Minip)),
        ("average", with(Mode::Average)),
        ("isosurface", iso),
    ]
}

#[test]
fn bricked_frames_equal_in_memory_frames_for_every_mode_and_filter() {
    let v = volume();
    for filter in Interpolation::ALL {
        for (name, mut render) in modes() {
            render.interpolation = filter;
            let s = scene(render);
            let (memory, bricked) = both(&s, &v, 1 << 30);
            let bricked = bricked.unwrap();
            let (worst, differ) = compare(&memory, &bricked);
            let opaque = memory.pixels.iter().filter(|p| p.w > 0.01).count();
            // (MinIP and the average map to faint values under this preset.)
            if matches!(
                name,
                "composite" | "composite-shaded" | "mip" | "isosurface"
            ) {
                assert!(
                    opaque > 100,
                    "{name}/{}: the view shows something",
                    filter.name()
                );
            }
            assert!(
                worst <= 1.0 / 255.0,
                "{name}/{}: differs by {worst}",
                filter.name()
            );
            // Bit for bit, but tricubic, whose bricks are prefiltered over a margin.
            if filter != Interpolation::Tricubic {
                assert_eq!(
                    differ,
                    0,
                    "{name}/{}: {differ} pixels not bit-identical (worst {worst})",
                    filter.name()
                );
            }
        }
    }
}

#[test]
fn bricked_frames_are_bit_identical_under_pre_classification_preintegration_and_roulette() {
    let v = volume();
    let mut cases = Vec::new();
    for c in [Classification::Pre, Classification::Preintegrated] {
        cases.push(RenderSpec {
            classification: c,
            step: 0.7,
            ..Default::default()
        });
    }
    let mut back = RenderSpec {
        compositing: crate::scene::Compositing::BackToFront,
        ..Default::default()
    };
    back.shading.enabled = true;
    cases.push(back);
    let mut rr = RenderSpec {
        jitter: true,
        ..Default::default()
    };
    rr.acceleration.rr = true;
    rr.shading.enabled = true;
    cases.push(rr);
    for render in cases {
        let s = scene(render.clone());
        let (memory, bricked) = both(&s, &v, 1 << 30);
        let (worst, differ) = compare(&memory, &bricked.unwrap());
        assert_eq!(differ, 0, "{render:?}: worst {worst}");
    }
}

#[test]
fn a_budget_below_one_frame_says_so() {
    let v = volume();
    let s = scene(RenderSpec::default());
    let layout = BrickLayout::new([41, 34, 47], 16, Interpolation::Trilinear).unwrap();
    // The tables and a brick per thread fit; the frame's bricks do not.
    let budget =
        (layout.count() * 17 + rayon::current_num_threads() * layout.brick_bytes()) as u64 + 1000;
    let err = both(&s, &v, budget).1.unwrap_err().to_string();
    assert!(err.contains("memory budget"), "{err}");
    assert!(err.contains("bricks of volume in memory"), "{err}");
    // A budget that cannot hold even the tables is refused up front.
    let source = Arc::new(VolumeSource::new(v.clone(), 8).unwrap());
    let err = BrickCache::new(source, 16, Interpolation::Trilinear, 1000)
        .err()
        .expect("refused")
        .to_string();
    assert!(err.contains("render.memory_budget"), "{err}");
}

/// A source that counts the boxes read and can fail on one of them.
struct Counting {
    inner: VolumeSource,
    reads: Mutex<Vec<([usize; 3], [usize; 3])>>,
    fail_at: Option<[usize; 3]>,
    calls: AtomicUsize,
}

impl BrickSource for Counting {
    fn grid(&self) -> Grid {
        self.inner.grid()
    }
    fn voxel_type(&self) -> VoxelType {
        self.inner.voxel_type()
    }
    fn value_range(&self) -> Result<ValueRange> {
        self.inner.value_range()
    }
    fn read_box(&self, lo: [usize; 3], hi: [usize; 3], out: &mut [f32]) -> Result<()> {
        self.calls.fetch_add(1, Ordering::Relaxed);
        if self.fail_at == Some(lo) {
            return Err(Error::file(
                "test.zarr",
                format!("chunk at {lo:?} is corrupt"),
            ));
        }
        self.reads.lock().unwrap().push((lo, hi));
        self.inner.read_box(lo, hi, out)
    }
    fn bounds(&self, lo: [usize; 3], hi: [usize; 3]) -> Option<[f32; 2]> {
        self.inner.bounds(lo, hi)
    }
    fn describe(&self) -> String {
        "test source".into()
    }
}

/// A sphere of value 1000 at one corner of an otherwise zero 65³ volume.
fn sparse() -> Arc<Volume> {
    let n = 65;
    let mut v = vec![0u16; n * n * n];
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let d = ((x as f64 - 12.0).powi(2)
                    + (y as f64 - 12.0).powi(2)
                    + (z as f64 - 12.0).powi(2))
                .sqrt();
                if d < 9.0 {
                    v[x + n * (y + n * z)] = 1000;
                }
            }
        }
    }
    let grid = Grid::new([n; 3], [1.0; 3], [0.0; 3]).unwrap();
    Arc::new(Volume::from_vec(grid, v).unwrap())
}

fn counting(volume: &Arc<Volume>, fail_at: Option<[usize; 3]>) -> Arc<Counting> {
    Arc::new(Counting {
        inner: VolumeSource::new(volume.clone(), 16).unwrap(),
        reads: Mutex::new(Vec::new()),
        fail_at,
        calls: AtomicUsize::new(0),
    })
}

fn sparse_scene() -> Scene {
    let mut s = scene(RenderSpec::default());
    s.volume.source = "sparse".into();
    s.transfer_function.space = Some(TfSpace::Data);
    s.transfer_function.opacity = Some(vec![(0.0, 0.0), (400.0, 0.0), (1000.0, 0.8)]);
    s.transfer_function.color = Some(vec![(0.0, [1.0, 1.0, 1.0])]);
    s
}

#[test]
fn bricks_the_transfer_function_hides_are_never_read() {
    let v = sparse();
    let s = sparse_scene();
    let source = counting(&v, None);
    let cache =
        Arc::new(BrickCache::new(source.clone(), 16, Interpolation::Trilinear, 1 << 30).unwrap());
    let r = Renderer::new_bricked(&s, cache.clone(), 2).unwrap();
    let image = r.render_bricked(None, None).unwrap().unwrap().image;
    let memory = Renderer::new(&s, v.clone(), 2).unwrap().render(None).image;
    assert_eq!(compare(&memory, &image), (0.0, 0));
    assert!(
        memory.pixels.iter().any(|p| p.w > 0.5),
        "the sphere is seen"
    );
    let reads = source.reads.lock().unwrap().clone();
    // The sphere (centre 12, radius 9) lies in the cells below 22: only bricks starting at 0
    // or 16 on every axis hold it; no other brick may be read.
    assert!(!reads.is_empty());
    for (lo, _) in &reads {
        assert!(lo.iter().all(|&c| c < 22), "read an empty brick at {lo:?}");
    }
    assert!(reads.len() <= 8, "{} bricks read", reads.len());
    // A second frame reads nothing: the bricks are resident.
    let before = source.calls.load(Ordering::Relaxed);
    let again = r.render_bricked(None, None).unwrap().unwrap().image;
    assert_eq!(compare(&image, &again), (0.0, 0));
    assert_eq!(source.calls.load(Ordering::Relaxed), before);
    assert_eq!(cache.stats().reads as usize, reads.len());
}

#[test]
fn a_brick_that_cannot_be_read_fails_the_frame_with_the_sources_message() {
    let v = sparse();
    let s = sparse_scene();
    let source = counting(&v, Some([0, 0, 0]));
    let cache = Arc::new(BrickCache::new(source, 16, Interpolation::Trilinear, 1 << 30).unwrap());
    let r = Renderer::new_bricked(&s, cache, 2).unwrap();
    let err = r.render_bricked(None, None).unwrap_err().to_string();
    assert!(
        err.contains("test.zarr") && err.contains("corrupt"),
        "{err}"
    );
    // The infallible entry point leaves a blank frame and the reason.
    let blank = r.render(None).image;
    assert!(blank.pixels.iter().all(|p| p.w == 0.0));
    assert!(r.brick_failure().is_some_and(|f| f.contains("corrupt")));
}

#[test]
fn a_budget_for_one_view_evicts_the_last_views_bricks_and_stays_exact() {
    let v = volume();
    let mut s = scene(RenderSpec::default());
    s.image.width = 24;
    s.image.height = 24;
    // Zoomed in on one corner, then the opposite one: each view sees part of the volume.
    s.camera.distance_factor = 0.5;
    let (lo, hi) = v.grid().bounds();
    let at = |f: f64| Some((lo + (hi - lo) * glam::DVec3::new(f, f, 0.5)).to_array());
    let source = Arc::new(VolumeSource::new(v.clone(), 8).unwrap());
    let view = |corner: f64| {
        let mut camera = s.camera.clone();
        camera.target = at(corner);
        camera
    };
    // What each view needs on its own, and both together.
    let needs = |corners: &[f64]| {
        let cache = BrickCache::new(source.clone(), 16, Interpolation::Trilinear, 1 << 30);
        let cache = Arc::new(cache.unwrap());
        let mut r = Renderer::new_bricked(&s, cache.clone(), 2).unwrap();
        for &c in corners {
            r.set_view(view(c), 24, 24).unwrap();
            r.render_bricked(None, None).unwrap();
        }
        cache.stats().bytes
    };
    let budget = needs(&[0.1]).max(needs(&[0.9]));
    assert!(needs(&[0.1, 0.9]) > budget, "the views share every brick");
    let cache = Arc::new(BrickCache::new(source, 16, Interpolation::Trilinear, budget).unwrap());
    let mut r = Renderer::new_bricked(&s, cache.clone(), 2).unwrap();
    for corner in [0.1, 0.9, 0.1] {
        let camera = view(corner);
        r.set_view(camera.clone(), 24, 24).unwrap();
        let mut sm = s.clone();
        sm.camera = camera;
        let memory = Renderer::new(&sm, v.clone(), 2).unwrap().render(None).image;
        let image = r.render_bricked(None, None).unwrap().unwrap().image;
        assert_eq!(compare(&memory, &image).1, 0, "corner {corner}");
        let st = cache.stats();
        assert!(
            st.bytes <= budget && st.peak_bytes <= budget,
            "{st:?} over {budget}"
        );
    }
    assert!(cache.stats().evictions > 0, "{:?}", cache.stats());
}

#[test]
fn levels_share_one_budget_and_one_least_recently_used_order() {
    let fine = volume();
    let coarse = Arc::new(
        Generator::MarschnerLobb
            .generate([21, 17, 24], VoxelType::U16)
            .unwrap(),
    );
    let sources = || -> Vec<Arc<dyn BrickSource>> {
        vec![
            Arc::new(VolumeSource::new(fine.clone(), 8).unwrap()),
            Arc::new(VolumeSource::new(coarse.clone(), 8).unwrap()),
        ]
    };
    let all = |cache: &BrickCache, level: usize| -> Vec<BrickKey> {
        (0..cache.layout_of(level).count())
            .map(|i| (level, i))
            .collect()
    };
    // The budget that holds level 0 whole (and both levels' tables), not level 1 besides.
    let roomy = BrickCache::new_levels(sources(), 16, Interpolation::Trilinear, 1 << 30).unwrap();
    assert_eq!(roomy.levels(), 2);
    roomy.ensure_keys(&all(&roomy, 0)).unwrap();
    let budget = roomy.stats().bytes;
    let cache = BrickCache::new_levels(sources(), 16, Interpolation::Trilinear, budget).unwrap();
    cache.ensure_keys(&all(&cache, 0)).unwrap();
    assert_eq!(cache.stats().evictions, 0);
    cache.ensure_keys(&all(&cache, 1)).unwrap();
    let st = cache.stats();
    assert!(
        st.evictions > 0,
        "level 1 fits only by evicting level 0: {st:?}"
    );
    assert!(
        st.bytes <= budget && st.peak_bytes <= budget,
        "{st:?} over {budget}"
    );
    let none = vec![false; cache.layout_of(1).count()];
    assert_eq!(
        cache.snapshot_of(1, &none).bricks.len(),
        cache.layout_of(1).count()
    );
    let none = vec![false; cache.layout_of(0).count()];
    let left = cache.snapshot_of(0, &none).bricks.len();
    assert!(
        left < cache.layout_of(0).count(),
        "{left} level-0 bricks left"
    );
    // Every brick read is counted, of both levels: level 0 as in the roomy cache, plus
    // level 1's voxels (with their aprons) and metadata.
    let l1 = cache.layout_of(1);
    let level1: u64 = (0..l1.count())
        .map(|i| {
            let (lo, hi) = l1.voxel_box(l1.coords(i));
            ((0..3).map(|a| hi[a] - lo[a]).product::<usize>() * 4 + 160) as u64
        })
        .sum();
    assert_eq!(st.read_bytes, roomy.stats().read_bytes + level1);
}
