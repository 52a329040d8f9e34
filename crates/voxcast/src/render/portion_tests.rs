//! Portions against the whole: the partial images of any split of the volume into boxes,
//! combined in visibility order, are the single renderer's image, to the rounding of sample
//! positions (a portion's index origin is the whole's minus its offset, so its positions
//! round at other magnitudes: within an ulp of the index). That moves a smooth filter's
//! values by ~10⁻⁷, which can still cross one of the classification table's entries (up to
//! ~6·10⁻⁴ in a pixel here, a sixth of 1/255), and flips a nearest-neighbour sample that lies
//! within an ulp of a voxel boundary. With early termination on, the portions also stay
//! within its threshold.

use std::sync::Arc;

use glam::DVec3;

use super::*;
use crate::camera::Projection;
use crate::portion::{apron, held, Combine, Portion};
use crate::scene::{Acceleration, Compositing, ImageSpec, RenderSpec, TransferFunctionSpec};
use crate::scene::{Mode, VolumeSpec};
use crate::transfer::{Classification, TfSpace};

fn scene(source: &str, size: usize, render: RenderSpec) -> Scene {
    let ml = crate::transfer::preset("marschner-lobb").unwrap();
    Scene {
        volume: VolumeSpec {
            source: source.into(),
            size: Some([size; 3]),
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

/// `dims` cut into `cuts[a]` boxes along each axis at integer grid points (uneven on purpose:
/// the cuts sit at 3/7, 5/7, … of the axis), as `[lo, hi]` boxes with their grid-cell index.
fn boxes(dims: [usize; 3], cuts: [usize; 3]) -> Vec<([[usize; 3]; 2], [usize; 3])> {
    let faces = |a: usize| -> Vec<usize> {
        let n = cuts[a];
        let last = dims[a] - 1;
        let mut f: Vec<usize> = (0..=n)
            .map(|i| {
                let x = i as f64 / n as f64;
                (last as f64 * (x + 0.15 * (std::f64::consts::PI * x).sin())).round() as usize
            })
            .collect();
        f[0] = 0;
        f[n] = last;
        f
    };
    let (fx, fy, fz) = (faces(0), faces(1), faces(2));
    let mut out = Vec::new();
    for k in 0..cuts[2] {
        for j in 0..cuts[1] {
            for i in 0..cuts[0] {
                out.push((
                    [[fx[i], fy[j], fz[k]], [fx[i + 1], fy[j + 1], fz[k + 1]]],
                    [i, j, k],
                ));
            }
        }
    }
    out
}

/// Front-to-back order of a grid of boxes for an eye at `eye` (grid indices): the grid is a
/// k-d tree split along x, then y, then z, so its traversal is lexicographic in each axis's
/// distance from the eye's slab.
fn visibility_key(b: &[[usize; 3]; 2], eye: DVec3) -> [u64; 3] {
    [0, 1, 2].map(|a| {
        let (lo, hi) = (b[0][a] as f64, b[1][a] as f64);
        let d = if eye[a] < lo {
            lo - eye[a]
        } else if eye[a] > hi {
            eye[a] - hi
        } else {
            0.0
        };
        (d * 1e6) as u64
    })
}

/// The renderer of the box `owned` of `volume`, holding only its block of grid points.
fn portion_renderer(s: &Scene, volume: &Volume, owned: [[usize; 3]; 2]) -> Renderer {
    let grid = volume.grid();
    let apron = apron(s, grid.spacing);
    let portion = Portion::new(
        grid.clone(),
        volume.data().voxel_type(),
        volume.range(),
        owned,
        apron,
    )
    .unwrap();
    let (lo, hi) = held(owned, grid.dims, apron);
    let local = Arc::new(volume.region(lo, hi).unwrap());
    Renderer::new_portion(s, local, portion, 1).unwrap()
}

/// The whole renderer's image and the portions' combined image of `cuts`.
fn whole_and_portions(s: &Scene, volume: Volume, cuts: [usize; 3]) -> (Image, Image) {
    let volume = Arc::new(volume);
    let whole = Renderer::new(s, volume.clone(), 1).unwrap();
    let expected = whole.render(None).image;
    let grid = volume.grid().clone();
    let camera = whole.camera();
    // The eye in grid indices; an orthographic eye far behind the image plane.
    let eye = match camera.projection {
        Projection::Perspective => camera.eye,
        Projection::Orthographic => camera.eye - camera.forward * 1e6,
    };
    let eye = (eye - DVec3::from(grid.origin)) / DVec3::from(grid.spacing);
    let mut parts: Vec<_> = boxes(grid.dims, cuts)
        .into_iter()
        .map(|(owned, _)| {
            (
                visibility_key(&owned, eye),
                portion_renderer(s, &volume, owned),
            )
        })
        .collect();
    parts.sort_by_key(|(key, _)| *key);
    let combine = Combine::of(s.render.mode);
    let mut acc = vec![combine.empty(); expected.pixels.len()];
    for (_, r) in &parts {
        let partial = r.render_partial(None);
        assert_eq!(partial.combine, combine);
        combine.over(&mut acc, &partial.pixels);
    }
    let mut partial = parts[0].1.render_partial(None);
    partial.pixels = acc;
    (expected, parts[0].1.finish_partial(partial))
}

fn max_diff(a: &Image, b: &Image) -> f32 {
    assert_eq!((a.width, a.height), (b.width, b.height));
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max)
}

fn generated(s: &Scene) -> Volume {
    s.load_volume(&|_| unreachable!("synthetic volumes only"))
        .unwrap()
}

fn render(mode: Mode, acceleration: Acceleration) -> RenderSpec {
    RenderSpec {
        mode,
        acceleration,
        ..RenderSpec::default()
    }
}

const SPLITS: [[usize; 3]; 5] = [[2, 1, 1], [3, 1, 1], [1, 2, 3], [2, 2, 2], [1, 1, 5]];

#[test]
fn composite_portions_match_the_whole_image() {
    let mut r = render(Mode::Composite, Acceleration::DEFAULT);
    r.acceleration.ert = false;
    let s = scene("marschner-lobb", 33, r);
    for cuts in SPLITS {
        let (whole, parts) = whole_and_portions(&s, generated(&s), cuts);
        let d = max_diff(&whole, &parts);
        assert!(d < 1e-3, "{cuts:?}: {d}");
        assert!(
            whole.pixels.iter().any(|p| p.w > 0.1),
            "an empty image proves nothing"
        );
    }
}

#[test]
fn early_termination_stays_within_its_threshold() {
    // Each portion stops its own rays at the threshold: the combined image takes in light the
    // single renderer's stopped ray left out, at most 1 − threshold of it.
    let s = scene(
        "marschner-lobb",
        33,
        render(Mode::Composite, Acceleration::DEFAULT),
    );
    let mut exact = s.clone();
    exact.render.acceleration.ert = false;
    let (reference, _) = whole_and_portions(&exact, generated(&s), [1, 1, 1]);
    for cuts in [[2, 1, 1], [2, 2, 2]] {
        let (whole, parts) = whole_and_portions(&s, generated(&s), cuts);
        let bound = (1.0 - s.render.early_termination) as f32 + 1e-3;
        let d = max_diff(&whole, &parts);
        assert!(d <= bound, "{cuts:?}: {d} over {bound}");
        assert!(max_diff(&parts, &reference) <= bound);
    }
}

#[test]
fn every_filter_classification_and_compositing_matches() {
    use crate::sample::Interpolation::*;
    let mut cases = Vec::new();
    for interpolation in [Nearest, Trilinear, CatmullRom, Tricubic] {
        cases.push((
            interpolation,
            Classification::Post,
            Compositing::FrontToBack,
        ));
    }
    cases.push((Trilinear, Classification::Pre, Compositing::FrontToBack));
    cases.push((
        Trilinear,
        Classification::Preintegrated,
        Compositing::FrontToBack,
    ));
    cases.push((Trilinear, Classification::Post, Compositing::BackToFront));
    for (interpolation, classification, compositing) in cases {
        let mut r = render(Mode::Composite, Acceleration::NONE);
        r.interpolation = interpolation;
        r.classification = classification;
        r.compositing = compositing;
        r.jitter = true;
        r.seed = 7;
        let s = scene("marschner-lobb", 29, r);
        let (whole, parts) = whole_and_portions(&s, generated(&s), [2, 2, 1]);
        let case = format!("{interpolation:?} {classification:?} {compositing:?}");
        if interpolation == Nearest {
            // A sample within an ulp of a voxel boundary may take the neighbour: rare pixels.
            let off = whole
                .pixels
                .iter()
                .zip(&parts.pixels)
                .filter(|(p, q)| (**p - **q).abs().max_element() > 1.0 / 255.0)
                .count();
            assert!(off * 100 <= whole.pixels.len(), "{case}: {off} pixels off");
        } else {
            // Tricubic's prefilter runs over each portion's block: its apron keeps it close.
            let d = max_diff(&whole, &parts);
            assert!(d < 1e-3, "{case}: {d}");
        }
    }
}

#[test]
fn projections_match_on_negative_data() {
    // Values −1..0: a "nothing seen" pixel must not read as a maximum of 0.
    let s0 = scene("marschner-lobb", 31, RenderSpec::default());
    let base = generated(&s0);
    let values: Vec<f32> = (0..base.data().len())
        .map(|i| base.data().get_f32(i) / 255.0 - 1.0)
        .collect();
    let volume = Volume::from_vec(base.grid().clone(), values).unwrap();
    for mode in [Mode::Mip, Mode::Minip, Mode::Average] {
        for acceleration in [Acceleration::DEFAULT, Acceleration::NONE] {
            let mut s = scene("marschner-lobb", 31, render(mode, acceleration));
            s.transfer_function.space = Some(TfSpace::Normalized);
            s.camera.projection = Projection::Orthographic;
            let (whole, parts) = whole_and_portions(&s, volume.clone(), [3, 1, 2]);
            let d = max_diff(&whole, &parts);
            assert!(d < 1e-3, "{mode:?}: {d}");
            assert!(
                whole.pixels.iter().any(|p| p.w > 0.0),
                "{mode:?}: nothing drawn"
            );
        }
    }
}

#[test]
fn isosurface_crossings_between_boxes_are_kept() {
    for ess in [false, true] {
        let mut r = render(Mode::Isosurface, Acceleration::DEFAULT);
        r.acceleration.ess = ess;
        r.iso_value = Some(0.5);
        let mut s = scene("sphere", 27, r);
        s.transfer_function.opacity = Some(vec![(0.0, 1.0), (1.0, 1.0)]);
        // Cuts through the sphere at many places: a crossing near every face.
        for cuts in [[2, 1, 1], [3, 3, 1], [2, 2, 2]] {
            let (whole, parts) = whole_and_portions(&s, generated(&s), cuts);
            let hits = |i: &Image| i.pixels.iter().filter(|p| p.w > 0.5).count();
            assert!(hits(&whole) > 50, "the sphere covers the image's middle");
            assert_eq!(
                hits(&whole),
                hits(&parts),
                "{cuts:?} ess {ess}: a crossing was lost"
            );
            let d = max_diff(&whole, &parts);
            assert!(d < 1e-3, "{cuts:?} ess {ess}: {d}");
        }
    }
}

#[test]
fn clip_and_portions_compose() {
    let mut r = render(Mode::Composite, Acceleration::DEFAULT);
    r.acceleration.ert = false;
    r.clip = Some(
        serde_json::from_value(serde_json::json!({
            "planes": [[1.0, 0.3, 0.0, 0.1]],
            "cut_faces": true
        }))
        .unwrap(),
    );
    let s = scene("marschner-lobb", 33, r);
    let (whole, parts) = whole_and_portions(&s, generated(&s), [2, 2, 1]);
    let d = max_diff(&whole, &parts);
    assert!(d < 1e-3, "{d}");
}

#[test]
fn a_portion_says_what_it_cannot_draw_or_hold() {
    let mut s = scene("marschner-lobb", 17, RenderSpec::default());
    let volume = generated(&s);
    let grid = volume.grid().clone();
    let portion = |apron| {
        Portion::new(
            grid.clone(),
            volume.data().voxel_type(),
            volume.range(),
            [[0, 0, 0], [8, 16, 16]],
            apron,
        )
        .unwrap()
    };
    // The wrong block of voxels for the box.
    let wrong = Arc::new(volume.region([0, 0, 0], [9, 17, 17]).unwrap());
    let err = Renderer::new_portion(&s, wrong, portion(2), 1)
        .err()
        .unwrap();
    assert!(err.to_string().contains("apron"), "{err}");
    // Russian roulette cannot continue a ray's random stream in a box.
    s.render.acceleration.rr = true;
    let (lo, hi) = held([[0, 0, 0], [8, 16, 16]], grid.dims, 2);
    let local = Arc::new(volume.region(lo, hi).unwrap());
    let err = Renderer::new_portion(&s, local, portion(2), 1)
        .err()
        .unwrap();
    assert!(err.to_string().contains("render.acceleration.rr"), "{err}");
    // A box outside the grid.
    let err = Portion::new(
        grid.clone(),
        volume.data().voxel_type(),
        volume.range(),
        [[0, 0, 0], [8, 17, 16]],
        2,
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("not inside"), "{err}");
}

#[test]
fn a_region_keeps_its_place_and_values() {
    let s = scene("ramp", 9, RenderSpec::default());
    let volume = generated(&s);
    let part = volume.region([2, 1, 3], [6, 4, 9]).unwrap();
    assert_eq!(part.grid().dims, [4, 3, 6]);
    let g = volume.grid();
    for a in 0..3 {
        let lo = [2, 1, 3][a] as f64;
        assert!((part.grid().origin[a] - (g.origin[a] + lo * g.spacing[a])).abs() < 1e-12);
    }
    let pg = part.grid();
    assert_eq!(
        part.data().get_f32(pg.index(1, 2, 3)),
        volume.data().get_f32(g.index(3, 3, 6))
    );
    assert!(volume.region([0, 0, 0], [10, 1, 1]).is_err());
}

#[test]
fn every_sample_is_taken_by_exactly_one_portion() {
    let mut r = render(Mode::Composite, Acceleration::NONE);
    r.jitter = true;
    let s = scene("marschner-lobb", 33, r);
    let volume = Arc::new(generated(&s));
    let grid = volume.grid().clone();
    let whole = Renderer::new(&s, volume.clone(), 1).unwrap();
    for cuts in SPLITS {
        let renderers: Vec<_> = boxes(grid.dims, cuts)
            .into_iter()
            .map(|(owned, _)| portion_renderer(&s, &volume, owned))
            .collect();
        for y in 0..36 {
            for x in 0..40 {
                let Some(w) = whole.ray_input(x, y) else {
                    continue;
                };
                let lattice =
                    crate::integrate::Lattice::new(w.length, whole.integrator().step, w.offset);
                let n = lattice.segments(w.span).len();
                let taken: usize = renderers
                    .iter()
                    .filter_map(|r| r.ray_input(x, y))
                    .map(|i| lattice.segments(i.span).len())
                    .sum();
                assert_eq!(taken, n, "{cuts:?} pixel ({x}, {y})");
            }
        }
    }
}
