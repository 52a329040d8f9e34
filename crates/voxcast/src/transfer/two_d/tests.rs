//! The primitives against their formulas, the table against its primitives and the 1D
//! tables, and the spec's validation.

use glam::Vec4;

use super::*;
use crate::integrate::GradientOpacity;
use crate::transfer::{Lut, TfSpace, TransferFunction};
use crate::volume::ValueRange;

fn spec(json: &str) -> TwoDSpec {
    serde_json::from_str(json).unwrap()
}

fn grey() -> TransferFunction {
    TransferFunction {
        space: TfSpace::Normalized,
        opacity: vec![(0.0, 0.0), (1.0, 0.8)],
        color: vec![(0.0, [1.0, 0.5, 0.0]), (1.0, [0.0, 0.5, 1.0])],
        unit_distance: 1.0,
        gradient_opacity: Some(vec![(0.0, 0.2), (0.5, 1.0)]),
    }
}

#[test]
fn the_triangle_is_levoys_isovalue_contour() {
    let t: Primitive = serde_json::from_str(
        r#"{"kind": "triangle", "value": 0.5, "width": 0.4, "gradient": [0.1, 1.0],
            "color": [1, 0, 0], "opacity": 0.8}"#,
    )
    .unwrap();
    let a = |x: f64, g: f64| t.evaluate(x, g).unwrap().0;
    // Half-width 0.2 at the top, 0.1 at half the height: r = 0.2 voxels at every row.
    assert!((a(0.5, 1.0) - 0.8).abs() < 1e-12);
    assert!((a(0.6, 1.0) - 0.4).abs() < 1e-12);
    assert!((a(0.55, 0.5) - 0.4).abs() < 1e-12);
    assert_eq!(a(0.61, 0.5), 0.0);
    // Outside its rows.
    assert_eq!(a(0.5, 0.05), 0.0);
    assert_eq!(a(0.5, 1.01), 0.0);
}

#[test]
fn box_and_gaussian_follow_their_formulas() {
    let b: Primitive = serde_json::from_str(
        r#"{"kind": "box", "value": [0.2, 0.4], "color": [0, 1, 0], "opacity": 0.3}"#,
    )
    .unwrap();
    assert_eq!(b.evaluate(0.3, 123.0).unwrap().0, 0.3);
    assert_eq!(b.evaluate(0.41, 0.0).unwrap().0, 0.0);
    let g: Primitive = serde_json::from_str(
        r#"{"kind": "gaussian", "center": [0.5, 0.2], "sigma": [0.1, 0.05],
            "color": [0, 0, 1], "opacity": 0.6}"#,
    )
    .unwrap();
    assert!((g.evaluate(0.5, 0.2).unwrap().0 - 0.6).abs() < 1e-12);
    let one_sigma = g.evaluate(0.6, 0.2).unwrap().0;
    assert!((one_sigma - 0.6 * (-0.5f64).exp()).abs() < 1e-12);
    let both = g.evaluate(0.6, 0.25).unwrap().0;
    assert!((both - 0.6 * (-1.0f64).exp()).abs() < 1e-12);
}

/// Overlapping primitives: opacity is the larger, colour the opacity-weighted mean.
#[test]
fn primitives_combine_by_maximum_opacity_and_weighted_colour() {
    let s = spec(
        r#"{"resolution": [2, 2], "gradient_range": [0, 1], "primitives": [
            {"kind": "box", "value": [0, 1], "color": [1, 0, 0], "opacity": 0.6},
            {"kind": "box", "value": [0, 1], "color": [0, 0, 1], "opacity": 0.2}]}"#,
    );
    let range = ValueRange { min: 0.0, max: 1.0 };
    let t = Table2d::new(&s, &grey(), range, 1.0, 1.0, || unreachable!());
    let e = t.lookup(0.5, 0.5);
    let want = Vec4::new(0.75 * 0.6, 0.0, 0.25 * 0.6, 0.6);
    assert!((e - want).abs().max_element() < 1e-6, "{e:?}");
    // Step correction applies per primitive: α' = 1 − (1 − α)^2 for two unit distances.
    let t = Table2d::new(&s, &grey(), range, 1.0, 2.0, || unreachable!());
    assert!((t.lookup(0.5, 0.5).w - 0.84).abs() < 1e-6);
}

/// At its grid points the one-d table is the 1D table times the gradient factor.
#[test]
fn the_one_d_table_is_the_1d_table_times_the_gradient_factor() {
    let tf = grey();
    let range = ValueRange {
        min: -2.0,
        max: 6.0,
    };
    let ratio = 0.5;
    let h = 0.8;
    let s = TwoDSpec {
        gradient_range: Some([0.0, 0.5]),
        resolution: [MAX_VALUE_ENTRIES, 64],
        primitives: vec![Primitive::OneD],
    };
    let t = Table2d::new(&s, &tf, range, h, ratio, || unreachable!());
    let lut = Lut::new(&tf, range, ratio);
    let normalize = (h / range.span()) as f32;
    let go = GradientOpacity::new(|m| tf.gradient_factor(m), 0.5, normalize);
    for i in (0..MAX_VALUE_ENTRIES).step_by(37) {
        let v = (range.min + i as f64 * Lut::step_for(range)) as f32;
        for j in 0..64 {
            // World gradient length of row j: g_normalized / normalize.
            let g = (0.5 * j as f64 / 63.0) as f32 / normalize;
            let want = lut.lookup(v) * go.factor(g);
            let got = t.lookup(v, g);
            assert!(
                (got - want).abs().max_element() < 2e-5,
                "{i} {j}: {got:?} {want:?}"
            );
        }
    }
}

/// The default gradient axis is the volume's largest magnitude in the function's unit.
#[test]
fn the_default_gradient_axis_comes_from_the_volume() {
    let s = spec(r#"{"primitives": [{"kind": "one-d"}]}"#);
    let range = ValueRange { min: 0.0, max: 4.0 };
    // 2 data units per world unit at voxel length 0.5: 1 data unit per voxel, 1/4 normalized.
    let t = Table2d::new(&s, &grey(), range, 0.5, 1.0, || 2.0);
    assert_eq!(t.gradient_range(), [0.0, 0.25]);
    let mut data = grey();
    data.space = TfSpace::Data;
    let t = Table2d::new(&s, &data, range, 0.5, 1.0, || 2.0);
    assert_eq!(t.gradient_range(), [0.0, 1.0]);
}

#[test]
fn bad_specs_are_refused_naming_the_key() {
    let err = |json: &str| spec(json).validate().unwrap_err().to_string();
    let e = err(r#"{"primitives": []}"#);
    assert!(e.contains("two_d.primitives") && e.contains("empty"), "{e}");
    let e = err(r#"{"resolution": [1, 256], "primitives": [{"kind": "one-d"}]}"#);
    assert!(e.contains("two_d.resolution"), "{e}");
    let e = err(r#"{"gradient_range": [0.5, 0.1], "primitives": [{"kind": "one-d"}]}"#);
    assert!(e.contains("two_d.gradient_range"), "{e}");
    let e = err(
        r#"{"primitives": [{"kind": "one-d"}, {"kind": "triangle", "value": 0.5,
            "width": 0, "gradient": [0, 1], "color": [1, 1, 1], "opacity": 1}]}"#,
    );
    assert!(e.contains("primitives[1].width"), "{e}");
    let e = err(
        r#"{"primitives": [{"kind": "box", "value": [0, 1], "color": [2, 1, 1],
            "opacity": 1}]}"#,
    );
    assert!(e.contains("primitives[0].color"), "{e}");
    let e = err(
        r#"{"primitives": [{"kind": "gaussian", "center": [0, 1], "sigma": [0.1, -1],
            "color": [1, 1, 1], "opacity": 1}]}"#,
    );
    assert!(e.contains("primitives[0].sigma"), "{e}");
    // Unknown keys and kinds are the parser's to refuse.
    assert!(serde_json::from_str::<TwoDSpec>(
        r#"{"primitives": [{"kind": "box", "value": [0, 1], "colour": [1, 1, 1],
            "opacity": 1}]}"#
    )
    .is_err());
    assert!(serde_json::from_str::<TwoDSpec>(r#"{"primitives": [{"kind": "disc"}]}"#).is_err());
}

/// The spec survives a round trip through JSON (the scene is one serializable value).
#[test]
fn a_spec_round_trips() {
    let s = spec(
        r#"{"gradient_range": [0, 2], "resolution": [128, 64], "primitives": [
            {"kind": "box", "value": [0, 1], "color": [1, 1, 1], "opacity": 1},
            {"kind": "box", "value": [0, 1], "gradient": [0.5, 1], "color": [1, 1, 1],
             "opacity": 1},
            {"kind": "one-d"}]}"#,
    );
    let text = serde_json::to_string(&s).unwrap();
    assert_eq!(serde_json::from_str::<TwoDSpec>(&text).unwrap(), s);
}
