use super::*;

fn ramp_tf() -> TransferFunction {
    TransferFunction {
        space: TfSpace::Normalized,
        opacity: vec![(0.0, 0.0), (1.0, 0.5)],
        color: vec![(0.0, [1.0, 0.0, 0.0]), (1.0, [0.0, 0.0, 1.0])],
        unit_distance: 1.0,
        gradient_opacity: None,
    }
}

const RANGE: ValueRange = ValueRange {
    min: 10.0,
    max: 20.0,
};

#[test]
fn piecewise_linear_evaluation_and_clamping() {
    let tf = ramp_tf();
    assert!((tf.opacity_at(15.0, RANGE) - 0.25).abs() < 1e-12);
    assert_eq!(tf.opacity_at(0.0, RANGE), 0.0);
    assert_eq!(tf.opacity_at(99.0, RANGE), 0.5);
    assert_eq!(tf.color_at(12.5, RANGE), [0.75, 0.0, 0.25]);
}

#[test]
fn lut_matches_the_function_and_corrects_opacity() {
    let tf = ramp_tf();
    let lut = Lut::new(&tf, RANGE, 0.5);
    for v in [10.0f32, 11.3, 15.0, 19.99, 20.0] {
        let a = tf.opacity_at(v as f64, RANGE) as f32;
        let want = 1.0 - (1.0 - a).powf(0.5);
        let got = lut.lookup(v);
        assert!((got.w - want).abs() < 1e-4, "{v}: {} vs {want}", got.w);
        let c = tf.color_at(v as f64, RANGE);
        assert!((got.x - c[0] as f32 * got.w).abs() < 1e-4);
    }
    assert_eq!(lut.lookup(f32::NAN), lut.lookup(10.0));
}

#[test]
fn lut_error_is_at_most_half_an_entry() {
    let tf = ramp_tf();
    let lut = Lut::new(&tf, RANGE, 1.0);
    let half_entry = 0.5 * (RANGE.max - RANGE.min) / (lut.len() - 1) as f64;
    // The opacity ramp rises 0.5 over the range: its worst error is the slope × half an entry.
    let bound = 0.5 / (RANGE.max - RANGE.min) * half_entry;
    for i in 0..1000 {
        let v = RANGE.min + (RANGE.max - RANGE.min) * i as f64 / 999.0;
        let err = (lut.lookup(v as f32).w as f64 - tf.opacity_at(v, RANGE)).abs();
        assert!(err <= bound + 1e-6, "{v}: error {err} over {bound}");
    }
}

#[test]
fn validation_names_the_key() {
    let mut tf = ramp_tf();
    tf.opacity.clear();
    assert!(tf
        .validate()
        .unwrap_err()
        .to_string()
        .contains("transfer_function.opacity"));
    let mut tf = ramp_tf();
    tf.color[1].0 = -1.0;
    assert!(tf
        .validate()
        .unwrap_err()
        .to_string()
        .contains("transfer_function.color[1]"));
    let mut tf = ramp_tf();
    tf.opacity[0].1 = f64::NAN;
    assert!(tf.validate().is_err());
    for (name, _) in PRESETS {
        preset(name).unwrap().validate().unwrap();
    }
}

#[test]
fn preintegration_of_a_constant_segment_is_the_corrected_opacity() {
    let tf = ramp_tf();
    let pre = PreIntegrated::new(&tf, RANGE, 0.5);
    let lut = Lut::new(&tf, RANGE, 0.5);
    for v in [12.0f32, 17.0] {
        let a = pre.lookup(v, v);
        let b = lut.lookup(v);
        assert!((a - b).abs().max_element() < 2e-3, "{a} vs {b}");
    }
    // A segment sweeping 10 → 20 integrates the ramp: opacity 1 − exp(−∫τ), τ = −ln(1 − α(s)).
    let n = 10000;
    let mut tau = 0.0;
    for m in 0..n {
        let s = (m as f64 + 0.5) / n as f64;
        tau += -(1.0 - 0.5 * s).ln() / n as f64;
    }
    let want = 1.0 - (-tau * 0.5).exp();
    let got = pre.lookup(10.0, 20.0).w as f64;
    assert!((got - want).abs() < 1e-3, "{got} vs {want}");
}
