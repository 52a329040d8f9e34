//! Rendering tests against analytic answers and invariants.

use std::sync::Arc;

use glam::Vec4;

use super::*;
use crate::camera::Projection;
use crate::image::psnr;
use crate::scene::{Compositing, ImageSpec, RenderSpec, TransferFunctionSpec, VolumeSpec};
use crate::synthetic::{AnalyticField, Generator};
use crate::transfer::TfSpace;
use crate::volume::{VoxelData, VoxelType};

fn scene(
    source: &str,
    size: usize,
    tf: TransferFunctionSpec,
    render: RenderSpec,
    px: u32,
) -> Scene {
    Scene {
        volume: VolumeSpec {
            source: source.into(),
            size: Some([size; 3]),
            dtype: None,
            fetch: None,
            spacing: None,
            origin: None,
        },
        transfer_function: tf,
        camera: Default::default(),
        image: ImageSpec {
            width: px,
            height: px,
            ..Default::default()
        },
        render,
        labels: None,
        channels: None,
        base_dir: None,
    }
}

fn tf(
    space: TfSpace,
    opacity: Vec<(f64, f64)>,
    color: Vec<(f64, [f64; 3])>,
    unit: f64,
) -> TransferFunctionSpec {
    TransferFunctionSpec {
        preset: None,
        space: Some(space),
        opacity: Some(opacity),
        color: Some(color),
        unit_distance: Some(unit),
        gradient_opacity: None,
        materials: None,
        preset_file: None,
        colormap: None,
        two_d: None,
    }
}

fn renderer(s: &Scene, threads: usize) -> Renderer {
    let volume = s
        .load_volume(&|_| unreachable!("synthetic volumes only"))
        .unwrap();
    Renderer::new(s, Arc::new(volume), threads).unwrap()
}

/// An orthographic view straight down −x (eye on +x), so rays run along the grid's x axis.
fn along_x(s: &mut Scene) {
    s.camera.projection = Projection::Orthographic;
    s.camera.direction = [1.0, 0.0, 0.0];
    s.camera.up = [0.0, 0.0, 1.0];
}

fn centre(r: &Renderer, img: &crate::image::Image) -> Vec4 {
    let (w, h) = (r.camera().width, r.camera().height);
    img.pixels[(h / 2 * w + w / 2) as usize]
}

fn max_diff(a: &crate::image::Image, b: &crate::image::Image) -> f32 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max)
}

#[test]
fn homogeneous_slab_opacity_is_one_minus_exp_mu_l() {
    // 17 points over [−1, 1]: spacing 0.125, so a ray along x crosses L = 16 voxels.
    let alpha0 = 0.1f64;
    let mu = -(1.0 - alpha0).ln(); // per voxel (unit_distance = 1)
    let want = 1.0 - (-mu * 16.0).exp();
    for step in [0.05, 0.1, 0.37, 1.0, 2.5] {
        let render = RenderSpec {
            step,
            early_termination: 1.0,
            ..Default::default()
        };
        let mut s = scene(
            "box",
            17,
            tf(
                TfSpace::Data,
                vec![(0.0, alpha0)],
                vec![(0.0, [1.0, 1.0, 1.0])],
                1.0,
            ),
            render,
            9,
        );
        along_x(&mut s);
        let r = renderer(&s, 1);
        let got = centre(&r, &r.render(None).image).w as f64;
        assert!(
            (got - want).abs() < 1e-3,
            "step {step}: α = {got}, want {want}"
        );
    }
}

#[test]
fn front_to_back_equals_back_to_front() {
    let ml = crate::transfer::preset("marschner-lobb").unwrap();
    let spec = tf(TfSpace::Normalized, ml.opacity, ml.color, 0.5);
    for shading in [false, true] {
        let mut render = RenderSpec {
            early_termination: 1.0,
            ..Default::default()
        };
        render.shading.enabled = shading;
        let s = scene("marschner-lobb", 41, spec.clone(), render.clone(), 64);
        let mut front = renderer(&s, 2);
        let packed = front.render(None);
        // One ray at a time, front to back takes the very samples back to front takes.
        front.set_packets(false);
        let a = front.render(None);
        assert_eq!(packed.image, a.image, "packets and single rays agree");
        let mut s2 = s.clone();
        s2.render.compositing = Compositing::BackToFront;
        let b = renderer(&s2, 2).render(None);
        assert_eq!(a.samples, b.samples);
        let d = max_diff(&a.image, &b.image);
        assert!(d < 1.0 / 255.0, "shading {shading}: max difference {d}");
        assert!(
            a.image.pixels.iter().any(|p| p.w > 0.5),
            "the scene is not empty"
        );
    }
}

fn grey_ramp() -> TransferFunctionSpec {
    tf(
        TfSpace::Normalized,
        vec![(0.0, 1.0), (1.0, 1.0)],
        vec![(0.0, [0.0; 3]), (1.0, [1.0; 3])],
        1.0,
    )
}

#[test]
fn projections_of_a_ramp_give_their_known_values() {
    // The ramp runs along x: a ray along x sees 0 → 1 (max 1, min 0, mean 1/2).
    for (mode, want) in [(Mode::Mip, 1.0), (Mode::Minip, 0.0), (Mode::Average, 0.5)] {
        let render = RenderSpec {
            mode,
            step: 0.25,
            ..Default::default()
        };
        let mut s = scene("ramp", 33, grey_ramp(), render, 9);
        along_x(&mut s);
        let r = renderer(&s, 1);
        let c = centre(&r, &r.render(None).image);
        // Samples sit mid-segment: the extremes are half a step (1/8 voxel = 1/256 of the
        // ramp) inside the ends; the mean of a linear ramp is exact. The display table adds
        // at most half an entry (1/8190).
        let lut = 0.5 / 4095.0;
        let tolerance = if mode == Mode::Average {
            lut + 1e-5
        } else {
            0.5 * 0.25 / 32.0 + lut
        };
        assert!(
            (c.x - want).abs() < tolerance,
            "{mode:?}: grey {}, want {want}",
            c.x
        );
        assert_eq!(c.w, 1.0);
    }
    // Looking along y, each ray sees one value: x at its pixel, the same in all three modes.
    for mode in [Mode::Mip, Mode::Minip, Mode::Average] {
        let render = RenderSpec {
            mode,
            step: 0.25,
            ..Default::default()
        };
        let mut s = scene("ramp", 33, grey_ramp(), render, 33);
        s.camera.projection = Projection::Orthographic;
        s.camera.direction = [0.0, -1.0, 0.0];
        let r = renderer(&s, 1);
        let img = r.render(None).image;
        let row = (r.camera().height / 2 * r.camera().width) as usize;
        let greys: Vec<f32> = (0..33).map(|x| img.pixels[row + x].x).collect();
        let hit: Vec<f32> = (0..33)
            .filter(|&x| img.pixels[row + x].w > 0.0)
            .map(|x| greys[x])
            .collect();
        // Left to right, x grows (eye on −y, up z: image right is +x).
        assert!(
            hit.len() > 10 && hit.windows(2).all(|w| w[1] > w[0]),
            "{mode:?}: {greys:?}"
        );
        for (x, g) in greys
            .iter()
            .enumerate()
            .filter(|(x, _)| img.pixels[row + x].w > 0.0)
        {
            let ray = r.camera().ray(x as f64 + 0.5, 16.5);
            let want = ((ray.origin.x + 1.0) / 2.0) as f32;
            if (0.02..0.98).contains(&want) {
                assert!((g - want).abs() < 2e-3, "{mode:?} pixel {x}: {g} vs {want}");
            }
        }
    }
}

#[test]
fn images_do_not_depend_on_the_thread_count_and_jitter_is_seeded() {
    let ml = crate::transfer::preset("marschner-lobb").unwrap();
    let spec = tf(TfSpace::Normalized, ml.opacity, ml.color, 1.0);
    let mut render = RenderSpec::default();
    render.shading.enabled = true;
    let s = scene("marschner-lobb", 41, spec, render, 48);
    let one = renderer(&s, 1).render(None).image;
    let two = renderer(&s, 2).render(None).image;
    let three = renderer(&s, 3).render(None).image;
    assert!(
        one == two && two == three,
        "bit-identical across thread counts"
    );
    assert_eq!(
        renderer(&s, 2).render(None).image,
        one,
        "deterministic without jitter"
    );
    let mut j = s.clone();
    j.render.jitter = true;
    j.render.seed = 7;
    let a = renderer(&j, 1).render(None).image;
    let b = renderer(&j, 2).render(None).image;
    assert_eq!(a, b, "jitter is deterministic for a seed");
    assert_ne!(a, one, "jitter moves samples");
    j.render.seed = 8;
    assert_ne!(
        renderer(&j, 2).render(None).image,
        a,
        "another seed, another pattern"
    );
}

#[test]
fn isosurface_of_a_sphere_lies_at_its_radius() {
    // value = 1 − r, so the 0.5 isosurface is the sphere r = 0.5.
    for refinement in [
        crate::scene::Refinement::Bisection,
        crate::scene::Refinement::Secant,
    ] {
        let mut render = RenderSpec {
            mode: Mode::Isosurface,
            iso_value: Some(0.5),
            step: 1.0,
            refinement,
            ..Default::default()
        };
        render.shading.enabled = true;
        let s = scene(
            "sphere",
            64,
            tf(TfSpace::Data, vec![(0.0, 1.0)], vec![(0.0, [1.0; 3])], 1.0),
            render,
            48,
        );
        let r = renderer(&s, 1);
        let voxel = 2.0 / 63.0;
        let mut hits = 0;
        for y in 0..48 {
            for x in 0..48 {
                if let Some(t) = r.first_hit(x, y) {
                    let ray = r.camera().ray(x as f64 + 0.5, y as f64 + 0.5);
                    let radius = (ray.origin + ray.direction * t).length();
                    assert!(
                        (radius - 0.5).abs() < 0.05 * voxel,
                        "{refinement:?} pixel ({x},{y}): radius {radius}"
                    );
                    hits += 1;
                }
            }
        }
        assert!(hits > 100, "the sphere is hit ({hits} rays)");
        let img = r.render(None).image;
        assert!(
            img.pixels.iter().filter(|p| p.w == 1.0).count() == hits,
            "every hit ray is opaque"
        );
    }
}

#[test]
fn every_mode_filter_and_classification_renders() {
    use crate::sample::Interpolation;
    use crate::transfer::Classification;
    let ml = crate::transfer::preset("marschner-lobb").unwrap();
    let spec = tf(TfSpace::Normalized, ml.opacity, ml.color, 1.0);
    for interpolation in Interpolation::ALL {
        for classification in [
            Classification::Post,
            Classification::Pre,
            Classification::Preintegrated,
        ] {
            if classification == Classification::Pre && interpolation == Interpolation::Tricubic {
                continue;
            }
            for dtype in ["float32", "uint8", "uint16"] {
                let render = RenderSpec {
                    interpolation,
                    classification,
                    ..Default::default()
                };
                let mut s = scene("marschner-lobb", 21, spec.clone(), render, 24);
                s.volume.dtype = Some(dtype.into());
                let f = renderer(&s, 2).render(None);
                let visible = f.image.pixels.iter().filter(|p| p.w > 0.05).count();
                assert!(
                    visible > 50,
                    "{interpolation:?} {classification:?} {dtype}: {visible} visible pixels"
                );
                assert!(f.image.pixels.iter().all(|p| p.is_finite()
                    && p.w <= 1.0 + 1e-5
                    && p.truncate().max_element() <= p.w + 1e-5));
            }
        }
    }
}

#[test]
fn classifications_agree_on_a_smooth_field_at_a_fine_step() {
    use crate::transfer::Classification;
    let spec = tf(
        TfSpace::Normalized,
        vec![(0.0, 0.0), (1.0, 0.3)],
        vec![(0.0, [1.0, 0.0, 0.0]), (1.0, [0.0, 0.0, 1.0])],
        1.0,
    );
    let render = RenderSpec {
        step: 0.25,
        early_termination: 1.0,
        ..Default::default()
    };
    let base = scene("sphere", 33, spec, render, 32);
    let post = renderer(&base, 2).render(None).image;
    for classification in [Classification::Pre, Classification::Preintegrated] {
        let mut s = base.clone();
        s.render.classification = classification;
        let img = renderer(&s, 2).render(None).image;
        let d = max_diff(&post, &img);
        assert!(d < 0.03, "{classification:?} differs from post by {d}");
    }
}

#[test]
fn reconstruction_filters_rank_against_the_analytic_signal() {
    // ml41-trilinear.json at 128²: each filter's image against the exact Marschner–Lobb field.
    use crate::sample::Interpolation;
    let text = include_str!("../../../../bench/scenes/ml41-trilinear.json");
    let mut s = Scene::from_json(text, std::path::Path::new("ml41-trilinear.json")).unwrap();
    s.image.width = 128;
    s.image.height = 128;
    let r = renderer(&s, 2);
    let reference = r
        .render_field(&AnalyticField::new(Generator::MarschnerLobb, [41; 3]))
        .image;
    let mut db = std::collections::HashMap::new();
    for f in [
        Interpolation::Trilinear,
        Interpolation::CatmullRom,
        Interpolation::Tricubic,
        Interpolation::Bspline,
    ] {
        let mut s2 = s.clone();
        s2.render.interpolation = f;
        db.insert(f, psnr(&renderer(&s2, 2).render(None).image, &reference));
    }
    let (tri, cr, pre, bs) = (
        db[&Interpolation::Trilinear],
        db[&Interpolation::CatmullRom],
        db[&Interpolation::Tricubic],
        db[&Interpolation::Bspline],
    );
    assert!(
        pre > cr && cr > tri && tri > bs,
        "prefiltered {pre:.1} > Catmull-Rom {cr:.1} > trilinear {tri:.1} > B-spline {bs:.1} dB"
    );
    assert!(
        pre - tri > 2.0,
        "the prefiltered B-spline gains over trilinear: {pre:.1} vs {tri:.1} dB"
    );
    let _ = VoxelType::F32;
}

#[test]
fn gradient_opacity_hides_homogeneous_regions() {
    // A box is constant inside: |∇f| = 0 there, so [Lev88] modulation with factor 0 at zero
    // gradient makes its interior transparent while an unmodulated box is opaque.
    let mut spec = tf(TfSpace::Data, vec![(0.0, 0.5)], vec![(0.0, [1.0; 3])], 1.0);
    let render = RenderSpec {
        step: 0.5,
        ..Default::default()
    };
    let mut s = scene("box", 17, spec.clone(), render.clone(), 9);
    along_x(&mut s);
    let plain = centre(&renderer(&s, 1), &renderer(&s, 1).render(None).image).w;
    assert!(plain > 0.99, "{plain}");
    spec.gradient_opacity = Some(vec![(0.0, 0.0), (0.01, 1.0)]);
    let mut s = scene("box", 17, spec.clone(), render.clone(), 9);
    along_x(&mut s);
    let r = renderer(&s, 1);
    let modulated = centre(&r, &r.render(None).image).w;
    assert!(modulated < 1e-6, "{modulated}");
    // On a ramp the gradient is 1/(n−1) of the range per voxel everywhere: factor 1 above
    // 0.01, so the modulated ramp matches the unmodulated one.
    let ramp_tf = |g: Option<Vec<(f64, f64)>>| TransferFunctionSpec {
        gradient_opacity: g,
        ..tf(
            TfSpace::Normalized,
            vec![(0.0, 0.2)],
            vec![(0.0, [1.0; 3])],
            1.0,
        )
    };
    let a = renderer(&scene("ramp", 33, ramp_tf(None), render.clone(), 16), 1)
        .render(None)
        .image;
    let b = renderer(
        &scene(
            "ramp",
            33,
            ramp_tf(Some(vec![(0.0, 0.0), (0.01, 1.0)])),
            render,
            16,
        ),
        1,
    )
    .render(None)
    .image;
    assert!(max_diff(&a, &b) < 1e-5);
}

#[test]
fn a_directional_light_lights_the_side_it_faces() {
    use crate::shade::LightKind;
    // The sphere seen from +x: a light from +y brightens the image's +y half (its right, with
    // up = z and the eye on +x looking at −x, +y points to the image's right).
    let mut render = RenderSpec {
        mode: Mode::Isosurface,
        iso_value: Some(0.5),
        ..Default::default()
    };
    render.shading = crate::scene::ShadingSpec {
        enabled: true,
        ambient: 0.1,
        diffuse: 0.9,
        specular: 0.0,
        light: LightKind::Directional,
        light_direction: Some([0.0, 1.0, 0.0]),
        ..Default::default()
    };
    let mut s = scene(
        "sphere",
        33,
        tf(TfSpace::Data, vec![(0.0, 1.0)], vec![(0.0, [1.0; 3])], 1.0),
        render,
        32,
    );
    s.camera.direction = [1.0, 0.0, 0.0];
    let r = renderer(&s, 1);
    let img = r.render(None).image;
    let right = r.camera().right;
    assert!(right.y.abs() > 0.99, "image right is ±y: {right}");
    let (mut lit_pos, mut lit_neg) = (0.0, 0.0);
    for y in 0..32 {
        for x in 0..32 {
            let p = img.pixels[y * 32 + x];
            if x >= 16 {
                lit_pos += p.x
            } else {
                lit_neg += p.x
            }
        }
    }
    let (toward, away) = if right.y > 0.0 {
        (lit_pos, lit_neg)
    } else {
        (lit_neg, lit_pos)
    };
    assert!(toward > 2.0 * away, "lit side {toward} vs dark side {away}");
}

#[test]
fn preintegration_removes_slab_artifacts_at_coarse_steps() {
    use crate::transfer::Classification;
    // A thin opacity spike in the transfer function: a coarse post-classified step misses it
    // between samples; pre-integration integrates across it and stays near the fine image.
    let spec = tf(
        TfSpace::Normalized,
        vec![(0.0, 0.0), (0.48, 0.0), (0.5, 0.8), (0.52, 0.0)],
        vec![(0.0, [1.0, 0.8, 0.6])],
        1.0,
    );
    let fine = scene(
        "sphere",
        33,
        spec.clone(),
        RenderSpec {
            step: 0.05,
            early_termination: 1.0,
            ..Default::default()
        },
        40,
    );
    let reference = renderer(&fine, 2).render(None).image;
    let coarse = |classification| {
        let s = scene(
            "sphere",
            33,
            spec.clone(),
            RenderSpec {
                step: 2.0,
                early_termination: 1.0,
                classification,
                ..Default::default()
            },
            40,
        );
        renderer(&s, 2).render(None).image
    };
    let post = psnr(&coarse(Classification::Post), &reference);
    let pre = psnr(&coarse(Classification::Preintegrated), &reference);
    assert!(
        pre > post + 6.0,
        "pre-integrated {pre:.1} dB vs post {post:.1} dB against the fine render"
    );
}

#[test]
fn patient_views_follow_the_volume_orientation() {
    use crate::scene::PatientView;
    let mut s = scene("sphere", 9, grey_ramp(), RenderSpec::default(), 16);
    s.camera.view = Some(PatientView::Anterior);
    let volume = s.load_volume(&|_| unreachable!()).unwrap();
    // Identity orientation: anterior is −y (LPS), head (+z) up.
    let r = Renderer::new(&s, Arc::new(volume.clone()), 1).unwrap();
    assert!(
        r.camera().eye.y < -1.0 && r.camera().eye.x.abs() < 1e-9,
        "{:?}",
        r.camera().eye
    );
    assert!((r.camera().up - DVec3::Z).length() < 1e-9);
    // A grid whose i and j axes point right and anterior (RAS-like): anterior is +j.
    let mut grid = *volume.grid();
    grid.direction = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]];
    let flipped = volume.with_geometry(grid).unwrap();
    let r = Renderer::new(&s, Arc::new(flipped.clone()), 1).unwrap();
    assert!(r.camera().eye.y > 1.0, "{:?}", r.camera().eye);
    // Superior: from above the head, anterior (+j here) up the image.
    s.camera.view = Some(PatientView::Superior);
    let r = Renderer::new(&s, Arc::new(flipped), 1).unwrap();
    assert!(
        r.camera().eye.z > 1.0 && (r.camera().up - DVec3::Y).length() < 1e-9,
        "{:?} {:?}",
        r.camera().eye,
        r.camera().up
    );
}

#[test]
fn a_new_transfer_function_renders_as_a_fresh_renderer_would() {
    let text = include_str!("../../../../bench/scenes/sparse-blob.json");
    let mut scene = Scene::from_json(text, std::path::Path::new("sparse-blob.json")).unwrap();
    scene.image.width = 64;
    scene.image.height = 64;
    let volume = Arc::new(
        scene
            .load_volume(&|_| unreachable!("synthetic volumes only"))
            .unwrap(),
    );
    let mut renderer = Renderer::new(&scene, volume.clone(), 2).unwrap();
    let mut edited = scene.clone();
    edited.transfer_function = serde_json::from_value(serde_json::json!({
        "space": "normalized",
        "opacity": [[0.0, 0.0], [0.2, 0.0], [0.3, 0.6], [1.0, 0.6]],
        "color": [[0.0, [1.0, 0.5, 0.0]], [1.0, [0.2, 0.4, 1.0]]]
    }))
    .unwrap();
    let fill_before = renderer.occupancy_fill();
    renderer
        .set_transfer_function(edited.transfer_function.clone())
        .unwrap();
    let fresh = Renderer::new(&edited, volume, 2).unwrap();
    let (a, b) = (renderer.render(None), fresh.render(None));
    assert_eq!(a.image.pixels, b.image.pixels);
    assert_eq!(a.samples, b.samples);
    assert_ne!(
        renderer.occupancy_fill(),
        fill_before,
        "occupancy was rebuilt"
    );
    // An empty opacity list is refused and leaves the renderer as it was.
    let bad =
        serde_json::from_value(serde_json::json!({"opacity": [], "color": [[0.0, [1, 1, 1]]]}));
    if let Ok(spec) = bad {
        assert!(renderer.set_transfer_function(spec).is_err());
        assert_eq!(renderer.render(None).image.pixels, b.image.pixels);
    }
}

/// Eight rays at a time (packets, with the cell mask and DDA bounds) and one at a time (the
/// DDA's stretches) give the same image, float for float, wherever packets run.
#[test]
fn packets_render_what_the_one_ray_loop_renders_bit_for_bit() {
    use crate::scene::Acceleration;
    let load = |text: &str| {
        let mut s = Scene::from_json(text, std::path::Path::new("test.json")).unwrap();
        s.image.width = 37; // not a multiple of the packet width
        s.image.height = 29;
        s.volume.size = Some([33, 30, 27]);
        s
    };
    let ml = load(include_str!(
        "../../../../bench/scenes/ml256-composite.json"
    ));
    let sparse = load(include_str!("../../../../bench/scenes/sparse-blob.json"));
    let mut cases: Vec<(String, Scene)> =
        vec![("ml".into(), ml.clone()), ("sparse".into(), sparse)];
    for dtype in ["uint8", "uint16"] {
        let mut s = ml.clone();
        s.volume.dtype = Some(dtype.into());
        cases.push((dtype.into(), s));
    }
    let mut shaded = ml.clone();
    shaded.render.shading.enabled = true;
    cases.push(("shaded".into(), shaded.clone()));
    let mut jitter = shaded.clone();
    jitter.render.jitter = true;
    jitter.volume.dtype = Some("uint16".into());
    cases.push(("shaded, jittered, uint16".into(), jitter));
    let mut light = shaded.clone();
    light.render.shading.light = crate::shade::LightKind::Directional;
    light.render.shading.light_direction = Some([0.3, -0.5, 0.8]);
    light.volume.spacing = Some([1.0, 0.7, 1.6]);
    cases.push(("directional, anisotropic".into(), light));
    let mut ortho = shaded.clone();
    ortho.camera.projection = Projection::Orthographic;
    cases.push(("orthographic".into(), ortho));
    let mut inside = ml.clone();
    inside.camera.distance_factor = 0.1; // the eye inside the volume
    cases.push(("eye inside".into(), inside));
    let accels = [
        ("default", Acceleration::DEFAULT),
        ("none", Acceleration::NONE),
        (
            "ess, no ert",
            Acceleration {
                ert: false,
                ..Acceleration::DEFAULT
            },
        ),
        (
            "parc",
            Acceleration {
                parc: true,
                ..Acceleration::DEFAULT
            },
        ),
    ];
    let (mut compared, mut active) = (0, 0);
    for (name, s) in &cases {
        for (accel_name, accel) in accels {
            let mut s = s.clone();
            s.render.acceleration = accel;
            let volume = s.load_volume(&|_| unreachable!()).unwrap();
            // The signed types the generators do not make: the same values, shifted.
            let volume = match (name.as_str(), volume.data()) {
                ("ml", VoxelData::F32(v)) if accel_name == "parc" => {
                    let shifted: Vec<i16> = v
                        .as_slice()
                        .iter()
                        .map(|&x| (x * 60000.0 - 30000.0) as i16)
                        .collect();
                    Volume::from_vec(*volume.grid(), shifted).unwrap()
                }
                ("ml", VoxelData::F32(v)) if accel_name == "none" => {
                    let shifted: Vec<i8> = v
                        .as_slice()
                        .iter()
                        .map(|&x| (x * 250.0 - 125.0) as i8)
                        .collect();
                    Volume::from_vec(*volume.grid(), shifted).unwrap()
                }
                _ => volume,
            };
            let mut r = Renderer::new(&s, Arc::new(volume), 2).unwrap();
            let packed = r.render(None);
            active += r.packets_active() as usize;
            r.set_packets(false);
            assert!(!r.packets_active());
            let single = r.render(None);
            let differing = packed
                .image
                .pixels
                .iter()
                .zip(&single.image.pixels)
                .filter(|(a, b)| a.to_array().map(f32::to_bits) != b.to_array().map(f32::to_bits))
                .count();
            assert_eq!(
                differing, 0,
                "{name}, {accel_name}: {differing} pixels differ"
            );
            assert!(
                single.image.pixels.iter().any(|p| p.w > 0.01),
                "{name}: empty image"
            );
            compared += 1;
        }
    }
    assert_eq!(compared, cases.len() * accels.len());
    if crate::sample::simd_enabled() {
        assert_eq!(active, compared, "every case runs in packets where AVX2 is");
    } else {
        eprintln!("no AVX2 here (or VOXCAST_SIMD=off): packets are not used");
    }
}

/// The kernel a renderer reports is the one its frames run: packets for the plain
/// composite scene where AVX2 is on, the one-sample loop for MIP and without AVX2.
#[test]
fn the_reported_kernel_follows_the_scene_and_the_cpu() {
    use crate::render::Kernel;
    let mut s = crate::Scene::from_json(
        include_str!("../../../../bench/scenes/ml256-composite.json"),
        std::path::Path::new("t.json"),
    )
    .unwrap();
    s.volume.size = Some([17; 3]);
    let kernel = |s: &crate::Scene| {
        let volume = s.load_volume(&|_| unreachable!()).unwrap();
        Renderer::new(s, std::sync::Arc::new(volume), 1)
            .unwrap()
            .kernel()
    };
    let vector = crate::sample::simd_enabled();
    let want = if vector {
        Kernel::PacketsAvx2
    } else {
        Kernel::Scalar
    };
    assert_eq!(kernel(&s), want);
    s.render.classification = crate::transfer::Classification::Preintegrated;
    assert_eq!(kernel(&s), Kernel::Scalar);
    s.render.classification = crate::transfer::Classification::Post;
    s.render.shading.enabled = true;
    s.render.shading.shininess = 10.5;
    let want = if vector {
        Kernel::RunsAvx2
    } else {
        Kernel::Scalar
    };
    assert_eq!(
        kernel(&s),
        want,
        "a fractional exponent: no packets, but the runs"
    );
    s.render.mode = crate::scene::Mode::Mip;
    assert_eq!(kernel(&s), Kernel::Scalar);
    let features = crate::render::cpu_features();
    if vector {
        assert!(features.contains(&"avx2"), "{features:?}");
    }
}
