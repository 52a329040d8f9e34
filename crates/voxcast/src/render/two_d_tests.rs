//! The 2D transfer function through the renderer: a table of the 1D function with its
//! gradient opacity reproduces the 1D images, skipping stays lossless under a table, and a
//! boundary triangle puts the opacity at a two-material interface where no 1D function can.

use std::sync::Arc;

use super::*;
use crate::clip::ClipSpec;
use crate::image::Image;
use crate::material::phantom::PlanarInterface;
use crate::scene::Acceleration;
use crate::transfer::two_d::{Primitive, TwoDSpec};
use crate::transfer::Classification;

fn load(text: &str, px: u32) -> Scene {
    let mut s = Scene::from_json(text, std::path::Path::new("test.json")).unwrap();
    s.image.width = px;
    s.image.height = px;
    s
}

fn render(s: &Scene, volume: &Arc<Volume>) -> Frame {
    Renderer::new(s, volume.clone(), 2).unwrap().render(None)
}

/// The largest difference between two images over RGBA, in 8-bit steps.
fn max_steps(a: &Image, b: &Image) -> f32 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0f32, f32::max)
        * 255.0
}

fn with_table(s: &Scene, spec: TwoDSpec) -> Scene {
    let mut t = s.clone();
    t.transfer_function.two_d = Some(spec);
    t
}

const ML: &str = include_str!("../../../../bench/scenes/ml256-composite.json");
const SHADED: &str = include_str!("../../../../bench/scenes/ml256-shaded.json");
const SPARSE: &str = include_str!("../../../../bench/scenes/sparse-blob.json");
const TRILINEAR: &str = include_str!("../../../../bench/scenes/ml41-trilinear.json");
const TRICUBIC: &str = include_str!("../../../../bench/scenes/ml41-tricubic.json");

/// The composite bench scenes (the chest CT's needs its data set; MIP and isosurface take
/// no 2D function), the 256³ ones at 65³, at 64 × 64 pixels.
fn bench_scenes() -> Vec<(&'static str, Scene)> {
    let mut out = Vec::new();
    for (name, text) in [
        ("ml256-composite", ML),
        ("ml256-shaded", SHADED),
        ("sparse-blob", SPARSE),
        ("ml41-trilinear", TRILINEAR),
        ("ml41-tricubic", TRICUBIC),
    ] {
        let mut s = load(text, 64);
        if s.volume.size == Some([256; 3]) {
            s.volume.size = Some([65; 3]);
        }
        out.push((name, s));
    }
    out
}

/// A table of the one-d primitive alone against the 1D renderer, on every composite bench
/// scene, with and without a gradient opacity: at most 1/255 apart, at the default 256 × 256
/// and at the 1D tables' resolution (4096 × 1024); the counts are printed.
#[test]
fn a_table_of_the_1d_function_reproduces_its_images() {
    // Knots in normalized magnitude; the table's gradient axis ends on the last one, beyond
    // which both are constant.
    let knots = vec![(0.0, 0.1), (0.02, 0.5), (0.06, 1.0)];
    for (name, base) in bench_scenes() {
        let volume = Arc::new(base.load_volume(&|_| unreachable!()).unwrap());
        for gradient in [None, Some(knots.clone())] {
            let mut s = base.clone();
            s.transfer_function.gradient_opacity = gradient.clone();
            let top = gradient.as_ref().map(|k| k[k.len() - 1].0);
            let reference = render(&s, &volume);
            for resolution in [[256, 256], [4096, 1024]] {
                let table = with_table(
                    &s,
                    TwoDSpec {
                        gradient_range: top.map(|t| [0.0, t]),
                        resolution,
                        primitives: vec![Primitive::OneD],
                    },
                );
                let image = render(&table, &volume).image;
                let steps = max_steps(&image, &reference.image);
                let differing = image
                    .to_rgba8()
                    .iter()
                    .zip(reference.image.to_rgba8())
                    .filter(|(a, b)| *a != b)
                    .count();
                println!(
                    "{name} gradient opacity {}: {resolution:?} max {steps:.3}/255, \
                     {differing} of {} 8-bit channels differ",
                    gradient.is_some(),
                    image.pixels.len() * 4
                );
                assert!(steps <= 1.0, "{name} {resolution:?}: {steps}/255");
            }
        }
    }
}

/// Narrow primitives on a coarse table, so that the projection's margins matter, and the
/// scene's own 1D function (so that every bench scene shows something).
fn narrow_primitives() -> TwoDSpec {
    serde_json::from_str(
        r#"{"resolution": [64, 32], "primitives": [
            {"kind": "box", "value": [0.70, 0.705], "color": [1, 0.5, 0.2], "opacity": 0.6},
            {"kind": "triangle", "value": 0.5, "width": 0.2, "gradient": [0.01, 0.1],
             "color": [0.9, 0.9, 1], "opacity": 0.8},
            {"kind": "gaussian", "center": [0.3, 0.04], "sigma": [0.01, 0.02],
             "color": [0.2, 1, 0.3], "opacity": 0.5},
            {"kind": "one-d"}]}"#,
    )
    .unwrap()
}

const ESS_ONLY: Acceleration = Acceleration {
    ess: true,
    ..Acceleration::NONE
};

/// Empty-space skipping, proximity clouds and PARC under a 2D table change no bit and skip.
#[test]
fn skipping_is_lossless_under_a_two_d_table() {
    let mut cases = Vec::new();
    for (name, s) in bench_scenes().into_iter().take(3) {
        cases.push((name, with_table(&s, narrow_primitives())));
    }
    let mut jittered = cases[1].1.clone();
    jittered.render.jitter = true;
    cases.push(("shaded+jitter", jittered));
    for (name, s) in cases {
        let volume = Arc::new(s.load_volume(&|_| unreachable!()).unwrap());
        let at = |accel: Acceleration| {
            let mut t = s.clone();
            t.render.acceleration = accel;
            render(&t, &volume)
        };
        let plain = at(Acceleration::NONE);
        assert!(
            plain.image.pixels.iter().any(|p| p.w > 0.05),
            "{name}: the table shows something"
        );
        for (what, accel) in [
            ("ess", ESS_ONLY),
            (
                "proximity",
                Acceleration {
                    proximity: true,
                    ..ESS_ONLY
                },
            ),
            (
                "parc",
                Acceleration {
                    parc: true,
                    ..ESS_ONLY
                },
            ),
        ] {
            let skipped = at(accel);
            assert_eq!(plain.image, skipped.image, "{name} {what}");
            assert!(skipped.samples < plain.samples, "{name} {what} skips");
        }
    }
}

/// The projection the skipping structures read is at least every opacity the table gives
/// a value, wherever a bilinear lookup lands.
#[test]
fn the_projection_bounds_every_lookup() {
    let s = with_table(&bench_scenes()[0].1, narrow_primitives());
    let volume = Arc::new(s.load_volume(&|_| unreachable!()).unwrap());
    let r = Renderer::new(&s, volume.clone(), 1).unwrap();
    let (table, projection) = r.two_d.as_ref().unwrap();
    let range = volume.range();
    let top = table.gradient_range()[1] as f32 / table.domain().normalize;
    let mut visible = 0;
    for i in 0..20_000 {
        let v = range.min as f32 + (range.max - range.min) as f32 * (i as f32 / 19_999.0);
        for k in 0..40 {
            let g = top * 1.1 * k as f32 / 39.0;
            let a = table.lookup(v, g).w;
            if a > 0.0 {
                visible += 1;
                assert!(projection.lookup(v).w >= a, "v {v} g {g}: {a}");
            }
        }
    }
    assert!(visible > 100, "{visible}");
}

/// Combinations a table cannot take are refused, naming the keys.
#[test]
fn a_table_refuses_what_it_cannot_classify() {
    let s = with_table(&bench_scenes()[0].1, narrow_primitives());
    let refuse = |t: Scene, words: &[&str]| {
        let e = t.validate().unwrap_err().to_string();
        for w in words {
            assert!(e.contains(w), "{e} lacks {w}");
        }
    };
    let mut t = s.clone();
    t.render.mode = Mode::Mip;
    refuse(t, &["transfer_function.two_d", "render.mode", "mip"]);
    let mut t = s.clone();
    t.render.classification = Classification::Preintegrated;
    refuse(t, &["render.classification", "preintegrated"]);
    let mut t = s.clone();
    t.render.acceleration.beta = true;
    refuse(t, &["lossy", "beta"]);
    let mut t = s.clone();
    t.transfer_function.opacity = None;
    t.transfer_function.color = None;
    let primitives = &mut t.transfer_function.two_d.as_mut().unwrap().primitives;
    primitives.retain(|p| *p != Primitive::OneD);
    assert!(t.validate().is_ok(), "primitives need no 1D function");
    t.transfer_function.two_d.as_mut().unwrap().primitives = vec![Primitive::OneD];
    refuse(t, &["one-d", "transfer_function.opacity"]);
}

/// The planar two-material phantom of the boundary figure: value 0 below x = 23.7 and a
/// material above it whose value drifts from `top − bias/2` to `top + bias/2` along y, noise
/// σ, seen along x.
fn interface_scene(tf: &str, noise: f64, top: f64, bias: f64) -> (Scene, Arc<Volume>) {
    let volume = PlanarInterface {
        size: [48, 24, 24],
        at: INTERFACE,
        values: [0.0, top],
        bias,
        noise,
        seed: 7,
    }
    .build()
    .unwrap();
    let text = format!(
        r#"{{"volume": {{"source": "phantom.nrrd"}}, "transfer_function": {tf},
            "camera": {{"projection": "orthographic", "direction": [-1, 0, 0], "up": [0, 0, 1]}},
            "image": {{"width": 24, "height": 24}},
            "render": {{"step": 0.5, "acceleration": "none"}}}}"#
    );
    (load(&text, 24), Arc::new(volume))
}

const INTERFACE: f64 = 23.7;

/// The fraction of the image's accumulated opacity that samples within `d` voxels of the
/// interface contribute: per ray (1 − α_before) · α_slab of the renders clipped to before
/// the slab and to the slab (clipping moves no sample), over the whole ray's α.
fn fraction_near(s: &Scene, volume: &Arc<Volume>, d: f64) -> f64 {
    let clipped = |planes: Vec<[f64; 4]>| {
        let mut t = s.clone();
        t.render.clip = Some(ClipSpec {
            planes,
            ..Default::default()
        });
        render(&t, volume).image
    };
    let (lo, hi) = (INTERFACE - d, INTERFACE + d);
    let before = clipped(vec![[-1.0, 0.0, 0.0, lo]]);
    let slab = clipped(vec![[1.0, 0.0, 0.0, -lo], [-1.0, 0.0, 0.0, hi]]);
    let whole = render(s, volume).image;
    let near: f64 = (before.pixels.iter().zip(&slab.pixels))
        .map(|(b, s)| ((1.0 - b.w) * s.w) as f64)
        .sum();
    let all: f64 = whole.pixels.iter().map(|p| p.w as f64).sum();
    near / all
}

/// A boundary triangle at value `v0` selecting within `r` voxels of its isosurface, above
/// gradient `g0`.
fn triangle(v0: f64, r: f64, g0: f64) -> String {
    let top = 0.8;
    format!(
        r#"{{"space": "data", "two_d": {{"gradient_range": [0, {top}], "primitives": [
            {{"kind": "triangle", "value": {v0}, "width": {}, "gradient": [{g0}, {top}],
             "color": [1, 1, 1], "opacity": 0.5}}]}}}}"#,
        2.0 * r * top
    )
}

/// A 1D tent of peak opacity 0.5 at `c`, half-width `w`.
fn tent(c: f64, w: f64) -> String {
    format!(
        r#"{{"space": "data", "opacity": [[{}, 0], [{c}, 0.5], [{}, 0]],
            "color": [[0, [1, 1, 1]]]}}"#,
        c - w,
        c + w
    )
}

/// (fraction within 1 voxel, within 2, mean α) of a transfer function on a phantom.
fn score(tf: &str, phantom: (f64, f64, f64)) -> (f64, f64, f64) {
    let (s, volume) = interface_scene(tf, phantom.0, phantom.1, phantom.2);
    let alpha: f64 = render(&s, &volume)
        .image
        .pixels
        .iter()
        .map(|p| p.w as f64)
        .sum();
    (
        fraction_near(&s, &volume, 1.0),
        fraction_near(&s, &volume, 2.0),
        alpha / 576.0,
    )
}

/// The best triangle against the best 1D tent, each searched over a grid by the fraction of
/// the accumulated opacity within 2 voxels of the interface, on the two-material phantom with
/// a bias field at three noise levels (docs/transfer.md's figure): the triangle keeps over
/// 95 % there, no tent reaches 75 %.
#[test]
fn a_boundary_triangle_puts_the_opacity_at_the_interface() {
    for noise in [0.05, 0.08, 0.12] {
        let phantom = (noise, 0.6, 0.8);
        let mut best_t = ((0.0, 0.0), (0.0, 0.0, 0.0));
        for v0 in [0.1, 0.2, 0.3, 0.5] {
            for g0 in [0.1, 0.2] {
                let f = score(&triangle(v0, 1.0, g0), phantom);
                if f.1 > best_t.1 .1 {
                    best_t = ((v0, g0), f);
                }
            }
        }
        let mut best_1 = ((0.0, 0.0), (0.0, 0.0, 0.0));
        for c in [0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8] {
            for w in [0.03, 0.05, 0.1, 0.2, 0.3] {
                let f = score(&tent(c, w), phantom);
                if f.1 > best_1.1 .1 {
                    best_1 = ((c, w), f);
                }
            }
        }
        let ((v0, g0), t) = best_t;
        let ((c, w), o) = best_1;
        println!(
            "| {noise} | triangle value {v0}, gradient from {g0}, r = 1 voxel | {:.3} | {:.3} | {:.3} |",
            t.0, t.1, t.2
        );
        println!(
            "| {noise} | 1D tent centre {c}, half-width {w} | {:.3} | {:.3} | {:.3} |",
            o.0, o.1, o.2
        );
        assert!(t.1 > 0.95, "σ {noise}: triangle {best_t:?}");
        assert!(o.1 < 0.75, "σ {noise}: 1D {best_1:?}");
        if noise == 0.08 {
            if let Ok(dir) = std::env::var("VOXCAST_FIGURES") {
                figures(
                    std::path::Path::new(&dir),
                    &tent(c, w),
                    &triangle(v0, 1.0, g0),
                );
            }
        }
    }
}

/// docs/transfer.md's figures: the phantom at σ = 0.08, larger, from an oblique view,
/// under the best 1D tent and under the best triangle side by side, and its joint histogram
/// with the triangle drawn over it.
fn figures(dir: &std::path::Path, tent: &str, triangle: &str) {
    let phantom = PlanarInterface {
        size: [64, 64, 64],
        at: 31.7,
        values: [0.0, 0.6],
        bias: 0.8,
        noise: 0.08,
        seed: 11,
    }
    .build()
    .unwrap();
    let volume = Arc::new(phantom);
    let shot = |tf: &str| {
        let text = format!(
            r#"{{"volume": {{"source": "phantom.nrrd"}}, "transfer_function": {tf},
                "camera": {{"direction": [-1, -0.8, 0.5], "up": [0, 0, 1]}},
                "image": {{"width": 320, "height": 320}},
                "render": {{"step": 0.5, "shading": {{"enabled": true}}}}}}"#
        );
        render(&load(&text, 320), &volume).image
    };
    let (a, b) = (shot(tent), shot(triangle));
    let mut both = Image::new(a.width * 2, a.height);
    for y in 0..a.height as usize {
        for x in 0..a.width as usize {
            let w = a.width as usize;
            both.pixels[y * 2 * w + x] = a.pixels[y * w + x];
            both.pixels[y * 2 * w + w + x] = b.pixels[y * w + x];
        }
    }
    both.write_png(&dir.join("transfer-2d-boundary.png"), Some([0.0; 3]))
        .unwrap();
    let s = load(
        &format!(r#"{{"volume": {{"source": "phantom.nrrd"}}, "transfer_function": {triangle}}}"#),
        8,
    );
    let tf = s.transfer_function.resolve().unwrap();
    let spec = s.transfer_function.two_d.as_ref().unwrap();
    let hist = crate::histogram2d::JointHistogram::of(&volume, 256, 256);
    let table =
        crate::transfer::Table2d::new(spec, &tf, volume.range(), 1.0, 1.0, || hist.max_gradient);
    hist.write_overlay_png(&dir.join("transfer-2d-histogram.png"), &table)
        .unwrap();
}
