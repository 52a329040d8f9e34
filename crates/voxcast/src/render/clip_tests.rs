//! Clipping against analytic answers and invariants: a crop equal to the box changes no bit,
//! a cut homogeneous cube gives α = 1 − e^(−μL) with L from the clipped geometry, skipping
//! and PARC stay lossless under a clip, and cut faces shade with the plane's normal.

use std::sync::Arc;

use glam::DVec3;

use super::*;
use crate::camera::Projection;
use crate::clip::{ClipSpec, CropSpace, CropSpec};
use crate::scene::{Acceleration, ImageSpec, RenderSpec, TransferFunctionSpec, VolumeSpec};
use crate::transfer::TfSpace;

fn scene(source: &str, size: usize, tf: TransferFunctionSpec, px: u32) -> Scene {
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
        render: RenderSpec::default(),
        labels: None,
        channels: None,
        base_dir: None,
    }
}

fn ml_tf() -> TransferFunctionSpec {
    let ml = crate::transfer::preset("marschner-lobb").unwrap();
    TransferFunctionSpec {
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
    }
}

/// Constant opacity `alpha0` per voxel, white: every sample of the "box" volume alike.
fn constant_tf(alpha0: f64) -> TransferFunctionSpec {
    TransferFunctionSpec {
        preset: None,
        space: Some(TfSpace::Data),
        opacity: Some(vec![(0.0, alpha0)]),
        color: Some(vec![(0.0, [1.0, 1.0, 1.0])]),
        unit_distance: Some(1.0),
        gradient_opacity: None,
        materials: None,
        preset_file: None,
        colormap: None,
        two_d: None,
    }
}

fn renderer(s: &Scene) -> Renderer {
    let volume = s.load_volume(&|_| unreachable!("synthetic only")).unwrap();
    Renderer::new(s, Arc::new(volume), 2).unwrap()
}

fn render(s: &Scene) -> crate::image::Image {
    renderer(s).render(None).image
}

fn crop(space: CropSpace, bounds: [f64; 6]) -> Option<ClipSpec> {
    Some(ClipSpec {
        crop: Some(CropSpec { space, bounds }),
        ..ClipSpec::default()
    })
}

#[test]
fn a_crop_equal_to_the_whole_box_is_bit_identical_to_none() {
    let mut s = scene("marschner-lobb", 41, ml_tf(), 48);
    s.render.shading.enabled = true;
    s.render.jitter = true;
    for accel in [Acceleration::NONE, Acceleration::DEFAULT] {
        s.render.acceleration = accel;
        s.render.clip = None;
        let plain = render(&s);
        // Index bounds of the grid, world bounds beyond it, and a plane with the box on its
        // kept side: none cuts, so nothing may change.
        for clip in [
            crop(CropSpace::Index, [0.0, 40.0, 0.0, 40.0, 0.0, 40.0]),
            crop(CropSpace::World, [-1.0, 1.0, -1.0, 1.0, -1.0, 1.0]),
            crop(CropSpace::World, [-5.0, 5.0, -5.0, 5.0, -5.0, 5.0]),
            Some(ClipSpec {
                planes: vec![[1.0, 1.0, 0.0, 2.0]],
                cut_faces: true,
                ..ClipSpec::default()
            }),
        ] {
            s.render.clip = clip.clone();
            let clipped = render(&s);
            assert!(
                plain.pixels == clipped.pixels,
                "{accel:?} {clip:?} changed the image"
            );
        }
    }
}

/// Renders the homogeneous "box" (17 points over [−1, 1], spacing 1/8) along −x,
/// orthographic, and checks each pixel's α against 1 − (1 − α₀)^L with `length(o)` the
/// kept length (voxels) of the ray from `o` along −x: the lattice takes whole steps, so L
/// is met to within one step either way.
fn check_cut_cube(clip: ClipSpec, accel: Acceleration, length: impl Fn(DVec3) -> f64) {
    let alpha0 = 0.1f64;
    let mut s = scene("box", 17, constant_tf(alpha0), 24);
    s.camera.projection = Projection::Orthographic;
    s.camera.direction = [1.0, 0.0, 0.0];
    s.camera.up = [0.0, 0.0, 1.0];
    s.render.early_termination = 1.0;
    s.render.step = 0.1;
    s.render.acceleration = Acceleration {
        ert: false,
        ..accel
    };
    s.render.clip = Some(clip);
    let r = renderer(&s);
    let img = r.render(None).image;
    let mu = -(1.0 - alpha0).ln();
    let alpha = |l: f64| 1.0 - (-mu * l.max(0.0)).exp();
    let (mut cut, mut empty) = (0, 0);
    for y in 0..24 {
        for x in 0..24 {
            let ray = r.camera().ray(x as f64 + 0.5, y as f64 + 0.5);
            let inside = ray.origin.y.abs() < 1.0 && ray.origin.z.abs() < 1.0;
            let l = if inside { length(ray.origin) } else { 0.0 };
            let got = img.pixels[(y * 24 + x) as usize].w as f64;
            let (lo, hi) = (alpha(l - s.render.step), alpha(l + s.render.step));
            assert!(
                got >= lo - 1e-5 && got <= hi + 1e-5,
                "pixel ({x}, {y}) at {:?}: α = {got}, want 1 − e^(−μ·{l}) ∈ [{lo}, {hi}]",
                ray.origin
            );
            if inside && l > 0.5 && l < 15.5 {
                cut += 1;
            }
            if inside && l <= 0.0 {
                empty += 1;
            }
        }
    }
    assert!(
        cut > 50 && empty > 5,
        "the plane must cut the image: {cut} cut, {empty} empty"
    );
}

#[test]
fn a_homogeneous_cube_cut_by_a_plane_gives_one_minus_exp_mu_l() {
    // Keep x + z − 0.25 ≥ 0 (normal not unit, as users write it): along −x from x = 1 the
    // ray keeps x ≥ 0.25 − z, clamped to the box, so L = (1 − max(−1, 0.25 − z)) · 8 voxels.
    let clip = ClipSpec {
        planes: vec![[2.0, 0.0, 2.0, -0.5]],
        ..ClipSpec::default()
    };
    let length = |o: DVec3| (1.0 - (0.25 - o.z).max(-1.0)).clamp(0.0, 2.0) * 8.0;
    for accel in [Acceleration::NONE, Acceleration::DEFAULT] {
        check_cut_cube(clip.clone(), accel, length);
    }
}

#[test]
fn a_crop_box_and_two_planes_clip_to_their_intersection() {
    // Crop x to [−0.5, 0.75] (index 4..14), keep y ≤ 0.3 (−y + 0.3 ≥ 0) and x ≥ z (x − z ≥ 0).
    let clip = ClipSpec {
        crop: Some(CropSpec {
            space: CropSpace::Index,
            bounds: [4.0, 14.0, 0.0, 16.0, 0.0, 16.0],
        }),
        planes: vec![[0.0, -1.0, 0.0, 0.3], [1.0, 0.0, -1.0, 0.0]],
        ..ClipSpec::default()
    };
    let length = |o: DVec3| {
        if o.y > 0.3 {
            return 0.0;
        }
        let (x0, x1) = ((-0.5f64).max(o.z), 0.75);
        (x1 - x0).max(0.0) * 8.0
    };
    check_cut_cube(clip, Acceleration::DEFAULT, length);
}

#[test]
fn skipping_and_parc_change_no_pixel_under_a_clip() {
    let mut s = scene("marschner-lobb", 49, ml_tf(), 48);
    s.render.shading.enabled = true;
    s.render.clip = Some(ClipSpec {
        crop: Some(CropSpec {
            space: CropSpace::Index,
            bounds: [3.0, 44.0, 0.0, 30.5, 2.0, 48.0],
        }),
        planes: vec![[1.0, 0.3, -0.4, 0.1]],
        ..ClipSpec::default()
    });
    let with = |accel: Acceleration| {
        let mut s = s.clone();
        s.render.acceleration = accel;
        render(&s)
    };
    let plain = with(Acceleration {
        ert: true,
        ..Acceleration::NONE
    });
    for accel in [
        Acceleration::DEFAULT,
        Acceleration {
            parc: true,
            ..Acceleration::DEFAULT
        },
        Acceleration {
            ert: true,
            parc: true,
            ..Acceleration::NONE
        },
    ] {
        assert!(
            with(accel).pixels == plain.pixels,
            "{accel:?} changed a pixel"
        );
    }
    // And the clip did cut: it differs from the unclipped image.
    let mut unclipped = s.clone();
    unclipped.render.clip = None;
    assert!(render(&unclipped).pixels != plain.pixels);
}

#[test]
fn cut_faces_shade_with_the_plane_normal() {
    // A homogeneous cube has no gradient: unshaded samples keep their colour. Cut by a plane
    // facing the eye (keep x ≤ 0.5, normal −x, outward +x towards the eye on +x), with a
    // headlight, ambient 0.2 and diffuse 0.7 (no specular): the samples within the cut
    // face's reach shade to 0.9 of their colour, the rest stay.
    let alpha0 = 0.1f64;
    let mut s = scene("box", 17, constant_tf(alpha0), 8);
    s.camera.projection = Projection::Orthographic;
    s.camera.direction = [1.0, 0.0, 0.0];
    s.camera.up = [0.0, 0.0, 1.0];
    s.render.early_termination = 1.0;
    s.render.step = 0.25;
    s.render.shading.enabled = true;
    s.render.shading.ambient = 0.2;
    s.render.shading.diffuse = 0.7;
    s.render.shading.specular = 0.0;
    let clip = ClipSpec {
        planes: vec![[-1.0, 0.0, 0.0, 0.5]],
        cut_faces: false,
        cut_face_width: 1.0,
        ..ClipSpec::default()
    };
    s.render.clip = Some(clip.clone());
    let gradient_lit = render(&s);
    s.render.clip = Some(ClipSpec {
        cut_faces: true,
        ..clip
    });
    let face_lit = render(&s);
    let c = (4 * 8 + 4) as usize;
    let (g, f) = (gradient_lit.pixels[c], face_lit.pixels[c]);
    // Opacity is classification: unchanged.
    assert_eq!(g.w, f.w);
    // Without cut faces, nothing is shaded: colour = α (white).
    assert!((g.x - g.w).abs() < 1e-6, "{g}");
    // The face reaches 1 voxel = 4 samples of step 0.25 (a₁ = 1 − 0.9^0.25 each); those
    // darken to 0.9, the rest stay: C = α − 0.1 · (1 − (1 − a₁)⁴).
    let a1 = 1.0 - 0.9f32.powf(0.25);
    let first = 1.0 - (1.0 - a1).powi(4);
    let want = g.x - 0.1 * first;
    assert!((f.x - want).abs() < 1e-5, "{f} want {want}");
    // Cut faces trace one ray at a time (the packets have no per-lane face).
    assert!(!renderer(&s).packets_active());
}
