use super::fractions::{fractions_at, mixture_fraction};
use super::phantom::{score, NestedSpheres, Phantom};
use super::*;

fn phantom(noise: f64, values: [f64; 3]) -> Phantom {
    NestedSpheres {
        size: 48,
        radii: [18.0, 9.5],
        values,
        noise,
        seed: 7,
    }
    .build()
    .unwrap()
}

/// The issue's bar: σ at 4 % of the step between neighbouring material values.
#[test]
fn boundary_fraction_error_meets_the_bar_where_threshold_and_gmm_do_not() {
    let p = phantom(4.0, [0.0, 100.0, 200.0]);
    let bins = ValueBins::of(&p.volume);
    let model = MaterialModel::fit(&bins, 3, Init::Auto, Basis::WithMixtures).unwrap();
    for (m, truth) in model.materials.iter().zip([0.0, 100.0, 200.0]) {
        assert!((m.mean - truth).abs() < 1.0, "{model:?}");
        assert!((m.sigma - 4.0).abs() < 0.4, "{model:?}");
    }
    let ours = score(&classify(&p.volume, &model, Method::Model), &p.fractions, 3);
    assert!(ours.boundary_voxels > 5000);
    assert!(ours.boundary_error <= 0.06, "{ours:?}");
    for (c, v) in ours.volume.iter().enumerate() {
        let rel = (v - p.analytic_volume[c]).abs() / p.analytic_volume[c];
        assert!(rel < 0.01, "material {c}: {v} vs {}", p.analytic_volume[c]);
    }
    let hard = score(
        &classify(&p.volume, &model, Method::HardThreshold),
        &p.fractions,
        3,
    );
    assert!(hard.boundary_error > 0.15, "{hard:?}");
    let gmm = MaterialModel::fit(&bins, 3, Init::Auto, Basis::PureOnly).unwrap();
    assert!(gmm.mixture_shares.iter().all(|&s| s == 0.0));
    let plain = score(
        &classify(&p.volume, &gmm, Method::PurePosterior),
        &p.fractions,
        3,
    );
    assert!(plain.boundary_error > 0.15, "{plain:?}");
}

#[test]
fn error_grows_with_noise_and_stays_below_the_threshold_baseline() {
    let mut last = 0.0;
    for noise in [2.0, 8.0, 15.0] {
        let p = phantom(noise, [0.0, 100.0, 200.0]);
        let model = MaterialModel::fit(
            &ValueBins::of(&p.volume),
            3,
            Init::Auto,
            Basis::WithMixtures,
        )
        .unwrap();
        let e = score(&classify(&p.volume, &model, Method::Model), &p.fractions, 3);
        let hard = score(
            &classify(&p.volume, &model, Method::HardThreshold),
            &p.fractions,
            3,
        );
        assert!(e.boundary_error > last, "{noise}: {e:?}");
        assert!(e.boundary_error < hard.boundary_error, "{noise}: {e:?}");
        last = e.boundary_error;
    }
}

#[test]
fn neighbourhood_gate_keeps_noise_in_pure_regions_pure() {
    let p = phantom(15.0, [0.0, 100.0, 200.0]);
    let model = MaterialModel::fit(
        &ValueBins::of(&p.volume),
        3,
        Init::Auto,
        Basis::WithMixtures,
    )
    .unwrap();
    let gated = score(&classify(&p.volume, &model, Method::Model), &p.fractions, 3);
    let value_only = score(
        &classify(&p.volume, &model, Method::ModelValueOnly),
        &p.fractions,
        3,
    );
    assert!(
        gated.overall_error < 0.8 * value_only.overall_error,
        "{gated:?} vs {value_only:?}"
    );
    assert!(gated.boundary_error <= value_only.boundary_error + 0.005);
}

#[test]
fn fractions_are_a_partition_and_the_table_matches_the_model() {
    let p = phantom(4.0, [-1000.0, 40.0, 700.0]);
    let model =
        MaterialModel::fit(&ValueBins::of(&p.volume), 3, Init::Ct, Basis::WithMixtures).unwrap();
    for (m, truth) in model.materials.iter().zip([-1000.0, 40.0, 700.0]) {
        assert!((m.mean - truth).abs() < 2.0, "{model:?}");
    }
    let f = classify(&p.volume, &model, Method::ModelValueOnly);
    let data = p.volume.data();
    let mut exact = [0.0f64; 3];
    for (i, v) in f.chunks(3).enumerate() {
        let sum: f32 = v.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5 && v.iter().all(|&x| (0.0..=1.0).contains(&x)));
        if i % 97 == 0 {
            fractions_at(&model, data.get_f32(i) as f64, 0b11, &mut exact);
            for c in 0..3 {
                assert!((v[c] as f64 - exact[c]).abs() < 2e-3, "voxel {i}");
            }
        }
    }
    let l = labels(&f, 3);
    assert_eq!(l.len(), f.len() / 3);
    // A voxel deep in the core is material 2, one in a corner material 0.
    let n = 48;
    assert_eq!(l[(24 * n + 24) * n + 24], 2);
    assert_eq!(l[0], 0);
}

#[test]
fn mixture_fraction_inverts_a_noiseless_mix() {
    for t in [0.0, 0.1, 0.5, 0.9, 1.0] {
        let v = 100.0 + 100.0 * t;
        let got = mixture_fraction(100.0, 200.0, 0.01, v);
        assert!((got - t).abs() < 1e-3, "{t}: {got}");
    }
    // Symmetric about the midpoint, and shrunk toward it under noise.
    let a = mixture_fraction(0.0, 1.0, 0.1, 0.2);
    let b = mixture_fraction(0.0, 1.0, 0.1, 0.8);
    assert!((a + b - 1.0).abs() < 1e-9);
    assert!(mixture_fraction(0.0, 1.0, 0.1, -0.5) < 0.05);
}

#[test]
fn bad_material_counts_are_refused() {
    let p = phantom(4.0, [0.0, 100.0, 200.0]);
    let bins = ValueBins::of(&p.volume);
    assert!(MaterialModel::fit(&bins, 0, Init::Auto, Basis::WithMixtures).is_err());
    assert!(MaterialModel::fit(&bins, 6, Init::Ct, Basis::WithMixtures).is_err());
    assert!(MaterialModel::fit(&bins, 17, Init::Auto, Basis::WithMixtures).is_err());
}

fn styles() -> MaterialsSpec {
    serde_json::from_str(
        r#"{"materials": [
            {"mean": 0, "sigma": 4, "color": [0, 0, 1], "opacity": 0},
            {"mean": 100, "sigma": 4, "color": [1, 0, 0], "opacity": 0.2},
            {"mean": 200, "sigma": 4, "color": [1, 1, 1], "opacity": 0.8}]}"#,
    )
    .unwrap()
}

#[test]
fn per_material_transfer_function_is_the_opacity_weighted_mix() {
    let tf = styles().transfer_function(1.0).unwrap();
    let range = crate::ValueRange {
        min: 0.0,
        max: 200.0,
    };
    // Pure materials give their own colour and opacity.
    assert!(tf.opacity_at(0.0, range) < 1e-3);
    assert!((tf.opacity_at(100.0, range) - 0.2).abs() < 5e-3);
    let c = tf.color_at(100.0, range);
    assert!(
        (c[0] - 1.0).abs() < 1e-3 && c[1] < 0.01 && c[2] < 0.01,
        "{c:?}"
    );
    assert!((tf.opacity_at(200.0, range) - 0.8).abs() < 5e-3);
    // Halfway between the transparent and the red material: half the red opacity, and red
    // (the transparent material adds no colour) — not the plain average, purple.
    let c = tf.color_at(50.0, range);
    assert!((tf.opacity_at(50.0, range) - 0.1).abs() < 0.01);
    assert!(c[0] > 0.99 && c[2] < 0.01, "{c:?}");
    // Halfway red–white: α = 0.5, colour (0.2·red + 0.8·white) / 1.0.
    let c = tf.color_at(150.0, range);
    assert!((tf.opacity_at(150.0, range) - 0.5).abs() < 0.01);
    assert!(
        (c[1] - 0.8).abs() < 0.02 && (c[0] - 1.0).abs() < 1e-3,
        "{c:?}"
    );
}

#[test]
fn scene_takes_materials_and_refuses_mixed_keys() {
    let spec: crate::scene::TransferFunctionSpec = serde_json::from_str(&format!(
        r#"{{"materials": {}}}"#,
        serde_json::to_string(&styles()).unwrap()
    ))
    .unwrap();
    let tf = spec.resolve().unwrap();
    assert_eq!(tf.space, crate::transfer::TfSpace::Data);
    let mut mixed = spec.clone();
    mixed.preset = Some("ct-bone".into());
    let e = mixed.resolve().unwrap_err().to_string();
    assert!(e.contains("transfer_function.preset"), "{e}");
    let mut unsorted = styles();
    unsorted.materials.swap(0, 1);
    let e = unsorted.model().unwrap_err().to_string();
    assert!(e.contains("materials[1]"), "{e}");
    let mut wrong = styles();
    wrong.mixture_shares = Some(vec![0.1]);
    assert!(wrong.model().is_err());
}

/// The figures of docs/materials.md: `cargo test -p voxcast --lib material_figures --
/// --ignored --nocapture` (set VOXCAST_FIGURES=DIR to also write the fit's plot there).
#[test]
#[ignore]
fn material_figures() {
    println!(
        "| σ / step | method | boundary error | all voxels | volume 0 / 1 / 2 (analytic {}) |",
        "…"
    );
    println!("|---|---|---|---|---|");
    for noise in [2.0, 4.0, 8.0, 15.0, 25.0] {
        let p = phantom(noise, [0.0, 100.0, 200.0]);
        let bins = ValueBins::of(&p.volume);
        let model = MaterialModel::fit(&bins, 3, Init::Auto, Basis::WithMixtures).unwrap();
        let gmm = MaterialModel::fit(&bins, 3, Init::Auto, Basis::PureOnly).unwrap();
        if noise == 4.0 {
            println!(
                "analytic volumes {:?}; model {model:?}; gmm {gmm:?}",
                p.analytic_volume
            );
            if let Ok(dir) = std::env::var("VOXCAST_FIGURES") {
                plot::plot(&bins, &model, 900, 360)
                    .write_png(
                        &std::path::Path::new(&dir).join("materials-phantom-fit.png"),
                        None,
                    )
                    .unwrap();
            }
        }
        for (name, m, method) in [
            ("model (gated)", &model, Method::Model),
            ("model, value only", &model, Method::ModelValueOnly),
            ("Gaussian mixture", &gmm, Method::PurePosterior),
            ("hard threshold", &model, Method::HardThreshold),
        ] {
            let s = score(&classify(&p.volume, m, method), &p.fractions, 3);
            println!(
                "| {:.0} % | {name} | {:.3} | {:.4} | {:.0} / {:.0} / {:.0} |",
                noise, s.boundary_error, s.overall_error, s.volume[0], s.volume[1], s.volume[2]
            );
        }
    }
}

/// The per-material function renders through the ordinary pipeline: empty-space skipping
/// (built from its opacity) changes no pixel, and every pixel's colour is a blend of the
/// visible materials' colours (red shell, white core: green = blue, both ≤ red).
#[test]
fn a_material_scene_renders_losslessly_with_skipping() {
    use crate::scene::{Acceleration, Scene};
    use std::sync::Arc;
    // Noiseless, so the air is exactly its mean and skippable.
    let p = phantom(0.0, [0.0, 100.0, 200.0]);
    let scene = Scene::from_json(
        r#"{
          "volume": {"source": "phantom.nrrd"},
          "transfer_function": {"materials": {"materials": [
            {"mean": 0, "sigma": 4, "color": [0, 0, 1], "opacity": 0},
            {"mean": 100, "sigma": 4, "color": [1, 0, 0], "opacity": 0.05},
            {"mean": 200, "sigma": 4, "color": [1, 1, 1], "opacity": 0.6}]}},
          "image": {"width": 64, "height": 64},
          "render": {"step": 0.5}
        }"#,
        std::path::Path::new("."),
    )
    .unwrap();
    let volume = Arc::new(p.volume);
    let render = |accel: Acceleration| {
        let mut s = scene.clone();
        s.render.acceleration = accel;
        crate::Renderer::new(&s, volume.clone(), 2)
            .unwrap()
            .render(None)
    };
    let plain = render(Acceleration::parse("ert").unwrap());
    let skipping = render(Acceleration::DEFAULT);
    let max = plain
        .image
        .pixels
        .iter()
        .zip(&skipping.image.pixels)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0f32, f32::max);
    assert!(
        max <= 1.0 / 255.0,
        "skipping moved a pixel by {}",
        max * 255.0
    );
    assert!(skipping.samples < plain.samples);
    let centre = plain.image.pixels[32 * 64 + 32];
    assert!(centre.w > 0.5, "{centre:?}");
    for px in &plain.image.pixels {
        // Premultiplied: a blend of red (1, 0, 0) and white (1, 1, 1) has g = b ≤ r; the
        // transparent air's blue never shows.
        assert!((px.y - px.z).abs() < 2e-3 && px.y <= px.x + 1e-4, "{px:?}");
    }
}

/// The chest CT's fit, for docs/materials.md: `VOXCAST_CT_NPY=ct.npy cargo test -p voxcast
/// --lib chest_ct_fit -- --ignored --nocapture` with `ct.npy` from `voxcast convert
/// example_ct.nii.gz ct.npy` (int16).
#[test]
#[ignore]
fn chest_ct_fit() {
    let Ok(path) = std::env::var("VOXCAST_CT_NPY") else {
        return;
    };
    let bytes = std::fs::read(&path).unwrap();
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let v: Vec<i16> = bytes[10 + len..]
        .chunks_exact(2)
        .map(|c| i16::from_le_bytes([c[0], c[1]]))
        .collect();
    let grid = crate::Grid::new([v.len(), 1, 1], [1.0; 3], [0.0; 3]).unwrap();
    let volume = crate::Volume::from_vec(grid, v).unwrap();
    let bins = ValueBins::of(&volume);
    for k in [4, 5] {
        let m = MaterialModel::fit(&bins, k, Init::Ct, Basis::WithMixtures).unwrap();
        println!("K = {k}: {m:?}");
    }
}
