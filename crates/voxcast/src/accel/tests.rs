//! Skipping must change no pixel, and must skip.

use std::sync::Arc;

use crate::scene::{Acceleration, Mode, Scene};
use crate::transfer::Classification;
use crate::Renderer;

fn load(text: &str) -> Scene {
    let mut s = Scene::from_json(text, std::path::Path::new("test.json")).unwrap();
    s.image.width = 64;
    s.image.height = 64;
    s
}

fn render(s: &Scene, accel: Acceleration) -> crate::render::Frame {
    let mut s = s.clone();
    s.render.acceleration = accel;
    let volume = s.load_volume(&|_| unreachable!()).unwrap();
    Renderer::new(&s, Arc::new(volume), 2).unwrap().render(None)
}

const ML: &str = include_str!("../../../../bench/scenes/ml256-composite.json");
const SPARSE: &str = include_str!("../../../../bench/scenes/sparse-blob.json");
const ISO: &str = include_str!("../../../../bench/scenes/ml41-iso.json");

const ESS_ONLY: Acceleration = Acceleration {
    ert: false,
    ess: true,
    rr: false,
    proximity: false,
    ..Acceleration::NONE
};

#[test]
fn skipping_changes_no_pixel() {
    let mut ml = load(ML);
    ml.volume.size = Some([65; 3]);
    let mut cases = vec![
        ("ml", ml.clone()),
        ("sparse", load(SPARSE)),
        ("iso", load(ISO)),
    ];
    for interpolation in ["nearest", "catmull-rom", "tricubic", "bspline"] {
        let mut s = ml.clone();
        s.render.interpolation = serde_json::from_value(interpolation.into()).unwrap();
        cases.push((interpolation, s));
    }
    for c in [Classification::Pre, Classification::Preintegrated] {
        let mut s = ml.clone();
        s.render.classification = c;
        s.render.step = 1.5;
        cases.push(("classification", s));
    }
    let mut shaded = ml.clone();
    shaded.render.shading.enabled = true;
    shaded.render.jitter = true;
    cases.push(("shaded+jitter", shaded));
    let mut iso_cubic = load(ISO);
    iso_cubic.render.interpolation = crate::sample::Interpolation::CatmullRom;
    cases.push(("iso catmull-rom", iso_cubic));
    for (name, s) in cases {
        let plain = render(&s, Acceleration::NONE);
        let clouds = render(
            &s,
            Acceleration {
                proximity: true,
                ..ESS_ONLY
            },
        );
        let skipped = render(&s, ESS_ONLY);
        assert_eq!(
            clouds.image, skipped.image,
            "{name}: proximity clouds hand out the same stretches"
        );
        assert_eq!(clouds.samples, skipped.samples, "{name}");
        let worst = plain
            .image
            .pixels
            .iter()
            .zip(&skipped.image.pixels)
            .map(|(a, b)| (*a - *b).abs().max_element())
            .fold(0.0f32, f32::max);
        assert!(
            worst <= 1.0 / 255.0,
            "{name}: skipping moved a pixel by {worst}"
        );
        if s.render.mode == Mode::Composite && s.render.classification == Classification::Post {
            assert_eq!(
                plain.image, skipped.image,
                "{name}: zero-opacity samples add exactly nothing"
            );
        }
        assert!(
            skipped.samples <= plain.samples,
            "{name}: {} vs {}",
            skipped.samples,
            plain.samples
        );
    }
}

#[test]
fn the_sparse_scene_skips_most_samples() {
    let s = load(SPARSE);
    let plain = render(&s, Acceleration::NONE);
    let skipped = render(&s, ESS_ONLY);
    assert!(
        skipped.samples * 5 < plain.samples,
        "{} samples with skipping vs {} without",
        skipped.samples,
        plain.samples
    );
    assert!(
        plain.image.pixels.iter().any(|p| p.w > 0.5),
        "the blob is visible"
    );
}

#[test]
fn a_transparent_transfer_function_occupies_nothing() {
    let mut s = load(SPARSE);
    s.transfer_function.opacity = Some(vec![(0.0, 0.0), (1.0, 0.0)]);
    let volume = Arc::new(s.load_volume(&|_| unreachable!()).unwrap());
    let r = Renderer::new(&s, volume, 1).unwrap();
    assert_eq!(r.occupancy_fill(), Some(0.0));
    let f = r.render(None);
    assert_eq!(f.samples, 0);
    assert!(f.image.pixels.iter().all(|p| p.w == 0.0));
}

#[test]
fn acceleration_names_parse() {
    assert_eq!(Acceleration::parse("none").unwrap(), Acceleration::NONE);
    assert_eq!(
        Acceleration::parse("default").unwrap(),
        Acceleration::DEFAULT
    );
    assert_eq!(Acceleration::parse("ess").unwrap(), ESS_ONLY);
    assert_eq!(
        Acceleration::parse("ess, ert, proximity").unwrap(),
        Acceleration::DEFAULT
    );
    assert!(Acceleration::parse("ess,warp")
        .unwrap_err()
        .to_string()
        .contains("warp"));
    let s: crate::scene::RenderSpec = serde_json::from_str(r#"{"acceleration": ["ert"]}"#).unwrap();
    assert_eq!(
        s.acceleration,
        Acceleration {
            ert: true,
            ess: false,
            rr: false,
            proximity: false,
            ..Acceleration::NONE
        }
    );
}

#[test]
fn russian_roulette_is_unbiased() {
    // The mean of n roulette renders (different seeds, same sample positions) converges to the
    // render without termination, its error falling like 1/√n.
    let mut s = load(include_str!("../../../../bench/scenes/ml41-trilinear.json"));
    s.image.width = 24;
    s.image.height = 24;
    s.render.step = 0.5;
    s.render.roulette_threshold = 0.5;
    s.render.roulette_survival = 0.5;
    let reference = render(&s, Acceleration::NONE);
    let rr = Acceleration {
        ert: false,
        ess: false,
        rr: true,
        proximity: false,
        ..Acceleration::NONE
    };
    let mut sum = vec![glam::Vec4::ZERO; reference.image.pixels.len()];
    let mut errors = Vec::new();
    let mut samples = 0;
    for n in 1..=256u64 {
        let mut si = s.clone();
        si.render.seed = n;
        let f = render(&si, rr);
        samples += f.samples;
        for (acc, p) in sum.iter_mut().zip(&f.image.pixels) {
            *acc += *p;
        }
        if n.is_power_of_two() && n >= 4 {
            let mse: f64 = sum
                .iter()
                .zip(&reference.image.pixels)
                .map(|(a, r)| ((*a / n as f32 - *r).length_squared()) as f64)
                .sum::<f64>()
                / sum.len() as f64;
            errors.push((n, mse.sqrt()));
        }
    }
    assert!(
        samples / 256 < reference.samples * 9 / 10,
        "roulette saves samples: {} vs {}",
        samples / 256,
        reference.samples
    );
    let (first, last) = (errors[0], errors[errors.len() - 1]);
    // 4 → 256 renders: 1/√n predicts a factor 8; allow noise down to a factor 4.
    assert!(
        last.1 < first.1 / 4.0,
        "error should fall like 1/√n: {errors:?}"
    );
    assert!(
        errors.windows(2).all(|w| w[1].1 < w[0].1 * 1.1),
        "error keeps falling: {errors:?}"
    );
}

#[test]
fn the_distance_map_is_the_chebyshev_distance() {
    use crate::accel::Occupancy;
    let blocks = [7, 5, 6];
    let n = 7 * 5 * 6;
    let flags: Vec<u8> = (0..n).map(|i| ((i * 37 + 11) % 23 == 0) as u8).collect();
    let o = Occupancy {
        blocks,
        flags: flags.clone(),
        distances: Vec::new(),
        masks: Vec::new(),
        cell_mask: None,
    }
    .with_distances();
    let at = |i: usize| [i % 7, (i / 7) % 5, i / 35];
    for i in 0..n {
        let p = at(i);
        let want = (0..n)
            .filter(|&q| flags[q] != 0)
            .map(|q| {
                let q = at(q);
                (0..3).map(|a| p[a].abs_diff(q[a])).max().unwrap()
            })
            .min()
            .unwrap_or(255)
            .min(255) as u8;
        assert_eq!(o.distances[i], want, "block {p:?}");
    }
}

/// Every position the cell mask calls invisible reconstructs to a value of zero opacity
/// (so dropping it is lossless), the map is not all ones (so it skips), and the eight-lane
/// test agrees with the one-position one.
#[test]
fn the_cell_mask_drops_only_transparent_samples() {
    use crate::sample::{Field, Trilinear};
    use crate::volume::VoxelData;
    let mut cases = vec![load(ML), load(SPARSE)];
    cases[0].volume.size = Some([37, 41, 29]);
    for s in cases {
        let s = {
            let mut s = s;
            s.render.acceleration = Acceleration::DEFAULT;
            s
        };
        let volume = s.load_volume(&|_| unreachable!()).unwrap();
        let dims = volume.grid().dims;
        let r = Renderer::new(&s, Arc::new(volume.clone()), 2).unwrap();
        let mask = r
            .skipping()
            .and_then(|(_, o)| o.cell_mask.as_ref())
            .expect("skipping builds the cell mask");
        let lut = r.integrator().lut;
        let mut state = 0x2545_f491u32;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as f32 / u32::MAX as f32
        };
        let (mut dropped, mut total) = (0, 0);
        let mut check = |values: &dyn Fn(glam::Vec3A) -> f32| {
            for _ in 0..20_000 {
                let p = glam::Vec3A::new(next(), next(), next()) * 1.1 - 0.05;
                let p = p * glam::Vec3A::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
                total += 1;
                if !mask.visible(p) {
                    dropped += 1;
                    let v = values(p);
                    assert_eq!(lut.lookup(v).w, 0.0, "dropped {p} has value {v}");
                }
            }
        };
        match volume.data() {
            VoxelData::F32(v) => {
                let f = Trilinear::new(v.as_slice(), dims);
                check(&|p| f.value(p));
            }
            VoxelData::U8(v) => {
                let f = Trilinear::new(v.as_slice(), dims);
                check(&|p| f.value(p));
            }
            other => panic!("unexpected {:?}", other.voxel_type()),
        }
        assert!(dropped > total / 20, "the mask skips: {dropped} of {total}");
        #[cfg(target_arch = "x86_64")]
        if crate::sample::simd_enabled() {
            use std::arch::x86_64::*;
            for n in 0..2000 {
                let ps: [glam::Vec3A; 8] = std::array::from_fn(|i| {
                    glam::Vec3A::new(
                        n as f32 * 0.37 % 40.0,
                        i as f32 * 4.1,
                        (n * i) as f32 % 31.0,
                    ) - 1.0
                });
                let axis = |a: usize| std::array::from_fn::<f32, 8, _>(|i| ps[i][a]);
                let (x, y, z) = (axis(0), axis(1), axis(2));
                // SAFETY: AVX2 was detected.
                let got = unsafe {
                    mask.lanes([
                        _mm256_loadu_ps(x.as_ptr()),
                        _mm256_loadu_ps(y.as_ptr()),
                        _mm256_loadu_ps(z.as_ptr()),
                    ])
                };
                let want = (0..8)
                    .filter(|&i| mask.visible(ps[i]))
                    .fold(0, |m, i| m | 1 << i);
                assert_eq!(got, want, "positions {ps:?}");
            }
        }
    }
}

/// The DDA's bounds for a packet hold every stretch its walk hands out.
#[test]
fn dda_bounds_hold_every_stretch() {
    use crate::interval::{Interval, IntervalIterator};
    for text in [ML, SPARSE] {
        let mut s = load(text);
        s.volume.size = Some([45, 39, 33]);
        s.render.acceleration = Acceleration::DEFAULT;
        let volume = s.load_volume(&|_| unreachable!()).unwrap();
        let r = Renderer::new(&s, Arc::new(volume), 2).unwrap();
        let (_, occupancy) = r.skipping().unwrap();
        let skip = crate::accel::SkipIntervals {
            occupancy,
            margin: r.integrator().step,
        };
        let (mut rays, mut clipped) = (0, 0);
        for y in 0..64 {
            for x in 0..64 {
                let Some(input) = r.ray_input(x, y) else {
                    continue;
                };
                let mut stretches: Vec<Interval> = Vec::new();
                let _ = skip.walk(&input.ray, input.span, |iv| {
                    stretches.push(iv);
                    std::ops::ControlFlow::Continue(())
                });
                let bounds = skip.bounds(&input.ray, input.span);
                match (stretches.first(), stretches.last(), bounds) {
                    (None, None, None) => {}
                    (Some(first), Some(last), Some(b)) => {
                        assert!(
                            b.t0 <= first.t0 && b.t1 >= last.t1,
                            "{b:?} vs {stretches:?}"
                        );
                        assert!(b.t0 >= input.span.t0 && b.t1 <= input.span.t1);
                        clipped += (b.t1 - b.t0 < 0.99 * (input.span.t1 - input.span.t0)) as usize;
                    }
                    other => panic!("walk and bounds disagree: {other:?}"),
                }
                rays += 1;
            }
        }
        assert!(rays > 1000 && clipped > 0, "{rays} rays, {clipped} clipped");
    }
}

const MIP: &str = include_str!("../../../../bench/scenes/ml256-mip.json");

/// MIP and MinIP pass over blocks by their thresholds: the images stay bit-identical to the
/// ones without skipping, with fewer samples, for the bench scene as it is (256³, f32) and
/// for other filters, a transfer function with flat ends (the ray stops at the top), and a
/// volume with NaN voxels.
#[test]
fn projection_skipping_changes_no_pixel() {
    let full = load(MIP);
    let mut small = full.clone();
    small.volume.size = Some([65; 3]);
    let mut cases = vec![("ml256-mip", full.clone())];
    let mut minip = full;
    minip.render.mode = Mode::Minip;
    cases.push(("ml256-minip", minip));
    for interpolation in ["nearest", "catmull-rom", "tricubic"] {
        let mut s = small.clone();
        s.render.interpolation = serde_json::from_value(interpolation.into()).unwrap();
        cases.push((interpolation, s.clone()));
        s.render.mode = Mode::Minip;
        cases.push((interpolation, s));
    }
    // Opacity and colour constant over each end of the range: the first and last quarters
    // are one run each of the display table.
    let mut flat = small.clone();
    flat.transfer_function = serde_json::from_value(serde_json::json!({
        "space": "normalized",
        "opacity": [[0.25, 0.1], [0.75, 1.0]],
        "color": [[0.25, [0.2, 0.1, 0.0]], [0.75, [1, 1, 1]]]
    }))
    .unwrap();
    cases.push(("flat ends", flat.clone()));
    flat.render.mode = Mode::Minip;
    flat.render.jitter = true;
    cases.push(("flat ends minip jitter", flat));
    for (name, s) in cases {
        let plain = render(&s, Acceleration::NONE);
        let skipped = render(&s, ESS_ONLY);
        assert!(
            plain.image.pixels.iter().any(|p| p.w > 0.0),
            "{name}: blank"
        );
        assert_eq!(plain.image, skipped.image, "{name}: skipping moved a pixel");
        // Catmull-Rom's bounds are widened for its overshoot, past what most rays reach.
        let fewer = !name.starts_with("catmull");
        assert!(
            skipped.samples < plain.samples || !fewer && skipped.samples == plain.samples,
            "{name}: {} vs {} samples",
            skipped.samples,
            plain.samples
        );
        eprintln!(
            "{name}: {:.1}% of the samples",
            100.0 * skipped.samples as f64 / plain.samples as f64
        );
    }
}

/// NaN voxels are ignored by projections with and without skipping alike (a block holding
/// one is bounded below by −∞), and a ray through NaN only shows nothing.
#[test]
fn projection_skipping_ignores_nan_voxels() {
    use crate::volume::{Grid, Volume};
    let n = 40usize;
    let mut data = vec![0f32; n * n * n];
    for (i, v) in data.iter_mut().enumerate() {
        let (x, y, z) = (i % n, (i / n) % n, i / (n * n));
        *v = ((x * 7 + y * 3 + z * 5) % 23) as f32;
        if x < 12 || (z > 30 && y < 20) {
            *v = f32::NAN;
        }
    }
    let mut s = load(MIP);
    s.image.width = 48;
    s.image.height = 48;
    for mode in [Mode::Mip, Mode::Minip] {
        s.render.mode = mode;
        let frame = |accel: Acceleration| {
            let mut s = s.clone();
            s.render.acceleration = accel;
            let grid = Grid::new([n; 3], [1.0; 3], [0.0; 3]).unwrap();
            let volume = Volume::from_vec(grid, data.clone()).unwrap();
            Renderer::new(&s, Arc::new(volume), 2).unwrap().render(None)
        };
        let (plain, skipped) = (frame(Acceleration::NONE), frame(ESS_ONLY));
        assert_eq!(plain.image, skipped.image, "{mode:?}");
        // MIP skips; MinIP cannot pass over a block holding NaN (bounded below by −∞).
        if mode == Mode::Mip {
            assert!(skipped.samples < plain.samples, "{mode:?}");
        }
    }
}
