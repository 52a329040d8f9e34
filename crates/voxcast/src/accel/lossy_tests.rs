//! Pyramids against brute force; the lossy techniques against the plain render; PARC changes
//! no pixel; the memory report adds up.

use std::sync::Arc;

use glam::Vec4;

use super::{Pyramid, PyramidClass, RangeTable};
use crate::image::Image;
use crate::scene::{Acceleration, Scene};
use crate::Renderer;

fn load(text: &str) -> Scene {
    let mut s = Scene::from_json(text, std::path::Path::new("test.json")).unwrap();
    s.image.width = 64;
    s.image.height = 64;
    s
}

/// A renderer tracing one ray at a time: the lossy techniques run only there, and the tests
/// compare sample counts with their lossless twins (packets count samples differently).
fn renderer(s: &Scene, accel: Acceleration) -> Renderer {
    let mut s = s.clone();
    s.render.acceleration = accel;
    let volume = s.load_volume(&|_| unreachable!()).unwrap();
    let mut r = Renderer::new(&s, Arc::new(volume), 2).unwrap();
    r.set_packets(false);
    r
}

fn render(s: &Scene, accel: Acceleration) -> crate::render::Frame {
    renderer(s, accel).render(None)
}

fn worst(a: &Image, b: &Image) -> f32 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max)
}

fn rmse(a: &Image, b: &Image) -> f64 {
    let sum: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).length_squared() as f64)
        .sum();
    (sum / a.pixels.len() as f64).sqrt()
}

const ML: &str = include_str!("../../../../bench/scenes/ml256-composite.json");
const SHADED: &str = include_str!("../../../../bench/scenes/ml256-shaded.json");
const SPARSE: &str = include_str!("../../../../bench/scenes/sparse-blob.json");
const ISO: &str = include_str!("../../../../bench/scenes/ml41-iso.json");

fn small(text: &str) -> Scene {
    let mut s = load(text);
    s.volume.size = Some([65; 3]);
    s
}

const LOSSLESS: Acceleration = Acceleration::DEFAULT;
const ALL_LOSSY: Acceleration = Acceleration {
    presence: true,
    homogeneity: true,
    beta: true,
    ..Acceleration::DEFAULT
};

#[test]
fn pyramid_levels_match_brute_force() {
    let dims = [13, 10, 7];
    let n = dims[0] * dims[1] * dims[2];
    let data: Vec<f32> = (0..n)
        .map(|i| ((i * 7919 + 13) % 101) as f32 * 0.37 - 5.0)
        .collect();
    let at = |i: usize, j: usize, k: usize| data[i + dims[0] * (j + dims[1] * k)];
    let p = Pyramid::build(&data, dims);
    // 13×10×7 → 7×5×4 → 4×3×2 → 2×2×1 stops: two levels with two cells per axis.
    assert_eq!(p.len(), 2);
    for (l, level) in p.levels.iter().enumerate() {
        let s = 1 << (l + 1);
        assert_eq!(level.scale, s);
        assert_eq!(level.dims, dims.map(|d| d.div_ceil(s)));
        for c in 0..level.mean.len() {
            let cc = [
                c % level.dims[0],
                (c / level.dims[0]) % level.dims[1],
                c / (level.dims[0] * level.dims[1]),
            ];
            let (mut sum, mut count) = (0.0f64, 0);
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            for k in cc[2] * s..=((cc[2] + 1) * s).min(dims[2] - 1) {
                for j in cc[1] * s..=((cc[1] + 1) * s).min(dims[1] - 1) {
                    for i in cc[0] * s..=((cc[0] + 1) * s).min(dims[0] - 1) {
                        let v = at(i, j, k);
                        lo = lo.min(v);
                        hi = hi.max(v);
                        if i < (cc[0] + 1) * s && j < (cc[1] + 1) * s && k < (cc[2] + 1) * s {
                            sum += v as f64;
                            count += 1;
                        }
                    }
                }
            }
            let mean = (sum / count as f64) as f32;
            assert!(
                (level.mean[c] - mean).abs() < 1e-4,
                "level {} cell {cc:?}: mean {} vs {mean}",
                l + 1,
                level.mean[c]
            );
            assert_eq!(
                (level.min[c], level.max[c]),
                (lo, hi),
                "level {} {cc:?}",
                l + 1
            );
        }
    }
    // A constant volume's levels interpolate to the constant everywhere.
    let flat = Pyramid::build(&vec![3.5f32; 17 * 17 * 17], [17; 3]);
    for level in &flat.levels {
        for p in [
            glam::Vec3A::ZERO,
            glam::Vec3A::splat(7.3),
            glam::Vec3A::splat(16.0),
        ] {
            assert!((level.value(p) - 3.5).abs() < 1e-6);
        }
    }
}

#[test]
fn the_range_table_answers_every_range() {
    let entries: Vec<Vec4> = (0..37)
        .map(|i| {
            let f = |m: usize| ((i * m + 5) % 17) as f32 / 17.0;
            Vec4::new(f(3), f(7), f(11), f(13))
        })
        .collect();
    let t = RangeTable::new(&entries);
    for a in 0..entries.len() {
        for b in a..entries.len() {
            let (mn, mx) = t.query(a, b);
            let bmin = entries[a..=b]
                .iter()
                .fold(Vec4::splat(f32::MAX), |m, e| m.min(*e));
            let bmax = entries[a..=b]
                .iter()
                .fold(Vec4::splat(f32::MIN), |m, e| m.max(*e));
            assert_eq!((mn, mx), (bmin, bmax), "{a}..={b}");
        }
    }
}

#[test]
fn pyramid_classes_bound_the_cells() {
    // Every fine sample inside a cell classifies within the cell's max α and range.
    let s = small(ML);
    let volume = s.load_volume(&|_| unreachable!()).unwrap();
    let tf = s.transfer_function.resolve().unwrap();
    let lut = crate::transfer::Lut::new(&tf, volume.range(), 1.0);
    let dims = volume.grid().dims;
    let data: Vec<f32> = (0..volume.data().len())
        .map(|i| volume.data().get_f32(i))
        .collect();
    let p = Pyramid::build(&data, dims);
    let class = PyramidClass::build(&p, &lut);
    let field = crate::sample::Trilinear::new(&data, dims);
    use crate::sample::Field;
    for (l, level) in p.levels.iter().enumerate() {
        for c in (0..level.mean.len()).step_by(7) {
            let d = level.dims;
            let (lo, _) = level.cell_box([c % d[0], (c / d[0]) % d[1], c / (d[0] * d[1])]);
            for q in [0.0, 0.3, 0.77, 1.0] {
                let x = lo + glam::Vec3A::splat(q * level.scale as f32);
                if x.max_element() > 64.0 {
                    continue;
                }
                let e = lut.lookup(field.value(x));
                assert!(e.w <= class.max_alpha[l][c] + 1e-6);
            }
        }
    }
}

#[test]
fn lossy_thresholds_at_zero_reproduce_the_plain_image() {
    let mut jittered = small(SHADED);
    jittered.render.jitter = true;
    let mut pre = small(ML);
    pre.render.classification = crate::transfer::Classification::Preintegrated;
    for (name, mut s) in [
        ("ml", small(ML)),
        ("shaded+jitter", jittered),
        ("preintegrated", pre),
        ("sparse", load(SPARSE)),
    ] {
        let plain = render(&s, LOSSLESS);
        s.render.presence_threshold = 0.0;
        s.render.homogeneity_threshold = 0.0;
        s.render.beta_threshold = 0.0;
        let lossy = render(&s, ALL_LOSSY);
        assert_eq!(plain.image, lossy.image, "{name}");
        assert_eq!(plain.samples, lossy.samples, "{name}");
    }
}

#[test]
fn lossy_error_grows_with_the_threshold_and_samples_drop() {
    let none = Acceleration {
        ert: true,
        ..Acceleration::NONE
    };
    for text in [ML, SHADED] {
        let mut s = small(text);
        let reference = render(&s, none);
        type Set = fn(&mut Scene, f64);
        let cases: [(&str, Acceleration, Set, [f64; 4]); 3] = [
            (
                "presence",
                Acceleration {
                    presence: true,
                    ..none
                },
                |s, v| s.render.presence_threshold = v,
                [0.0, 0.005, 0.02, 0.08],
            ),
            (
                "homogeneity",
                Acceleration {
                    homogeneity: true,
                    ..none
                },
                |s, v| s.render.homogeneity_threshold = v,
                [0.0, 0.005, 0.02, 0.08],
            ),
            (
                "beta",
                Acceleration { beta: true, ..none },
                |s, v| s.render.beta_threshold = v,
                [0.0, 0.05, 0.2, 0.6],
            ),
        ];
        for (name, accel, set, thresholds) in cases {
            let mut last = (0.0, u64::MAX);
            for (i, &v) in thresholds.iter().enumerate() {
                set(&mut s, v);
                let f = render(&s, accel);
                let e = rmse(&f.image, &reference.image);
                if i == 0 {
                    assert_eq!(f.image, reference.image, "{name} at 0");
                } else {
                    assert!(
                        e >= last.0 * 0.98,
                        "{name}: error at {v} ({e}) below the last ({})",
                        last.0
                    );
                    assert!(f.samples <= last.1, "{name}: samples grew at {v}");
                }
                last = (e, f.samples);
            }
            assert!(last.0 > 0.0, "{name} changed nothing");
            assert!(
                last.1 < reference.samples * 9 / 10,
                "{name}: {} samples vs {}",
                last.1,
                reference.samples
            );
        }
        set_defaults(&mut s);
    }
}

fn set_defaults(s: &mut Scene) {
    let d = crate::scene::RenderSpec::default();
    s.render.presence_threshold = d.presence_threshold;
    s.render.homogeneity_threshold = d.homogeneity_threshold;
    s.render.beta_threshold = d.beta_threshold;
}

#[test]
fn parc_changes_no_pixel_and_clips_rays() {
    let mut ortho = small(ML);
    ortho.camera.projection = crate::camera::Projection::Orthographic;
    let mut inside = small(ML);
    inside.camera.eye = Some([0.1, -0.2, 0.05]);
    inside.camera.target = Some([1.0, 1.0, 0.5]);
    let mut cubic = small(SHADED);
    cubic.render.interpolation = crate::sample::Interpolation::CatmullRom;
    let mut pre = small(ML);
    pre.render.classification = crate::transfer::Classification::Preintegrated;
    pre.render.step = 1.5;
    let ert = Acceleration {
        ert: true,
        ..Acceleration::NONE
    };
    for (name, s) in [
        ("sparse", load(SPARSE)),
        ("ml", small(ML)),
        ("shaded catmull-rom", cubic),
        ("preintegrated", pre),
        ("orthographic", ortho),
        ("eye inside", inside),
        ("iso", load(ISO)),
    ] {
        for base in [ert, Acceleration::DEFAULT] {
            let plain = render(&s, base);
            let parc = Acceleration { parc: true, ..base };
            let clipped = render(&s, parc);
            let w = worst(&plain.image, &clipped.image);
            assert!(
                w <= 1.0 / 255.0,
                "{name} {base:?}: PARC moved a pixel by {w}"
            );
            assert!(clipped.samples <= plain.samples, "{name}");
        }
    }
    // Without DDA skipping, PARC alone removes most of the sparse scene's samples.
    let s = load(SPARSE);
    let plain = render(&s, ert);
    let r = renderer(&s, Acceleration { parc: true, ..ert });
    let clipped = r.render(None);
    assert!(
        clipped.samples * 4 < plain.samples,
        "{} vs {}",
        clipped.samples,
        plain.samples
    );
    let bounds = r.depth_bounds().unwrap();
    assert!(bounds.empty_pixels() > 0 && bounds.empty_pixels() < 64 * 64);
}

#[test]
fn the_memory_report_adds_up() {
    let mut s = load(SPARSE);
    s.image.width = 512;
    s.image.height = 512;
    let all = Acceleration {
        parc: true,
        ..ALL_LOSSY
    };
    let r = renderer(&s, all);
    let memory = r.memory();
    let get = |n: &str| memory.iter().find(|m| m.0 == n).unwrap().1;
    assert_eq!(memory.iter().map(|m| m.1).sum::<usize>(), r.extra_bytes());
    for name in [
        "macrocells",
        "occupancy",
        "distances",
        "parc_buffers",
        "pyramid",
    ] {
        assert!(get(name) > 0, "{name}");
    }
    let lossless = get("macrocells")
        + get("occupancy")
        + get("distances")
        + get("parc_boxes")
        + get("parc_buffers");
    let volume = r.volume().bytes();
    assert!(
        lossless * 100 <= volume * 15,
        "lossless structures {lossless} B over 15% of the volume's {volume} B"
    );
    // 256³ voxels: levels 1–5 hold 128³ + 64³ + … + 8³ cells of 12 bytes.
    let cells: usize = (1..=5).map(|l| (256usize >> l).pow(3)).sum();
    assert_eq!(get("pyramid"), cells * 12);
    assert_eq!(get("pyramid_class"), cells * 8);
}
