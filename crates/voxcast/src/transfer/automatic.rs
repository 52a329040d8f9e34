//! A transfer function chosen from the data, for a volume given without a scene: CT in
//! Hounsfield units gets the CT preset; anything else a ramp placed by its histogram, the way
//! viewers auto-window (the background below the histogram's valley hidden, the foreground's percentiles
//! spanning the ramp).

use super::{TfSpace, TransferFunction};
use crate::histogram::Histogram;

/// The preset used for CT in Hounsfield units (bone and contrast, soft tissue hidden: what a
/// first look at a CT is expected to show).
pub const CT_PRESET: &str = "ct-bone";

/// What [`choose`] picked, and why (to tell the user).
#[derive(Clone, Debug, PartialEq)]
pub enum Choice {
    /// A named preset.
    Preset(&'static str),
    /// A function built from the histogram, in data units.
    Function(TransferFunction),
}

/// The automatic transfer function and a sentence saying how it was chosen.
#[derive(Clone, Debug, PartialEq)]
pub struct Automatic {
    /// The transfer function.
    pub choice: Choice,
    /// How it was chosen ("CT (the file's Modality) in Hounsfield units: preset ct-bone").
    pub reason: String,
}

/// Whether the values look like CT in Hounsfield units: air at about −1000 (or the scanner's
/// padding value below it) and dense values above a few hundred.
pub fn looks_like_hounsfield(hist: &Histogram) -> bool {
    let r = hist.range;
    // Padding outside the scan circle is −1024, −2000, −2048 or −3024 on common scanners.
    let air_or_padding = (-3100.0..=-900.0).contains(&r.min);
    // Anything denser than soft tissue (bone, contrast, metal) and not beyond 16-bit range.
    let dense = (300.0..=40000.0).contains(&r.max);
    // Most voxels of a CT lie between air and bone.
    let body = hist.percentile(0.5);
    air_or_padding && dense && (-1100.0..=1000.0).contains(&body)
}

/// Whether a file that says CT holds Hounsfield units: negative values (anything below
/// water) within the scanners' range. A cropped CT need not reach air, but stored values
/// without their rescale (0..4095) are not HU.
fn in_hounsfield_range(hist: &Histogram) -> bool {
    let r = hist.range;
    (-3100.0..0.0).contains(&r.min) && r.max <= 40000.0
}

/// Chooses a transfer function for a volume with histogram `hist` whose file names the
/// modality `modality` (DICOM's spelling: `CT`, `MR`, …; `None` if the format says nothing).
pub fn choose(hist: &Histogram, modality: Option<&str>) -> Automatic {
    let hu = looks_like_hounsfield(hist);
    match (modality, hu) {
        (Some("CT"), _) if in_hounsfield_range(hist) => {
            return Automatic {
                choice: Choice::Preset(CT_PRESET),
                reason: format!("CT (the file's modality) in Hounsfield units: preset {CT_PRESET}"),
            };
        }
        (None, true) => {
            return Automatic {
                choice: Choice::Preset(CT_PRESET),
                reason: format!(
                    "no modality in the file; values {:.0}..{:.0} look like CT in Hounsfield units: preset {CT_PRESET}",
                    hist.range.min, hist.range.max
                ),
            };
        }
        _ => {}
    }
    let (tf, window) = from_histogram(hist);
    let what = match modality {
        Some("CT") => "CT whose values are not Hounsfield units".to_string(),
        Some(m) => format!("modality {m}"),
        None => "no modality in the file".to_string(),
    };
    Automatic {
        choice: Choice::Function(tf),
        reason: format!(
            "{what}: opacity ramp from the histogram over {:.4}..{:.4} (background below the histogram's valley hidden; up to the foreground's 99.5th percentile)",
            window.0, window.1
        ),
    }
}

/// A ramp over the foreground: transparent below the background (Otsu's split moved down to
/// the histogram's valley, [`Histogram::background_bin`]), rising
/// through the foreground's median to its 99.5th percentile, in a warm grey-to-white map.
/// Returns the function and the (low, high) window it spans.
pub fn from_histogram(hist: &Histogram) -> (TransferFunction, (f64, f64)) {
    let (min, max) = (hist.range.min, hist.range.max);
    let split = hist.background_bin().unwrap_or(0);
    let mut low = hist.bin_start(split);
    let mut high = hist.percentile_above(0.995, split);
    let mid_value = hist.percentile_above(0.5, split);
    if !(high > low) {
        // A foreground of one value (a mask): ramp across the whole range instead.
        low = min;
        high = max;
    }
    if !(high > low) {
        // A constant volume: everything faintly visible.
        return (
            TransferFunction {
                space: TfSpace::Normalized,
                opacity: vec![(0.0, 0.05), (1.0, 0.05)],
                color: vec![(0.0, [1.0; 3]), (1.0, [1.0; 3])],
                unit_distance: 1.0,
                gradient_opacity: None,
            },
            (min, max),
        );
    }
    let mid = if mid_value > low && mid_value < high {
        mid_value
    } else {
        0.5 * (low + high)
    };
    let mut opacity = vec![(low, 0.0), (mid, 0.03), (high, 0.3)];
    let mut color = vec![
        (low, [0.35, 0.2, 0.15]),
        (mid, [0.8, 0.62, 0.52]),
        (high, [1.0, 0.98, 0.94]),
    ];
    // Extend to the data range so the table covers every value.
    if min < low {
        opacity.insert(0, (min, 0.0));
        color.insert(0, (min, [0.35, 0.2, 0.15]));
    }
    if max > high {
        opacity.push((max, 0.3));
        color.push((max, [1.0, 0.98, 0.94]));
    }
    (
        TransferFunction {
            space: TfSpace::Data,
            opacity,
            color,
            unit_distance: 1.0,
            gradient_opacity: None,
        },
        (low, high),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::{Grid, Volume};

    fn histogram(values: Vec<f32>) -> Histogram {
        let grid = Grid::new([values.len(), 1, 1], [1.0; 3], [0.0; 3]).unwrap();
        Histogram::of(&Volume::from_vec(grid, values).unwrap())
    }

    /// A CT-like histogram: air at −1000, fat and soft tissue around 0…60, some bone to 1500,
    /// scanner padding at −1024 (or `padding`).
    fn ct_like(padding: f32) -> Vec<f32> {
        let mut v = vec![padding; 500];
        v.extend((0..3000).map(|i| -1000.0 + (i % 20) as f32));
        v.extend((0..5000).map(|i| -100.0 + (i % 160) as f32));
        v.extend((0..500).map(|i| 300.0 + (i % 1200) as f32));
        v
    }

    #[test]
    fn ct_in_hounsfield_units_gets_the_ct_preset() {
        for padding in [-1024.0, -2048.0, -3024.0] {
            let h = histogram(ct_like(padding));
            assert!(looks_like_hounsfield(&h), "padding {padding}");
            assert_eq!(choose(&h, Some("CT")).choice, Choice::Preset(CT_PRESET));
            let unnamed = choose(&h, None);
            assert_eq!(unnamed.choice, Choice::Preset(CT_PRESET));
            assert!(
                unnamed.reason.contains("look like CT"),
                "{}",
                unnamed.reason
            );
        }
    }

    #[test]
    fn a_cropped_ct_is_hounsfield_when_the_file_says_ct() {
        // Cropped to the body: no air, fat at −100 the lowest value.
        let v: Vec<f32> = (0..5000).map(|i| -100.0 + (i % 1600) as f32).collect();
        let h = histogram(v);
        assert!(
            !looks_like_hounsfield(&h),
            "no air: not taken for CT unnamed"
        );
        assert_eq!(choose(&h, Some("CT")).choice, Choice::Preset(CT_PRESET));
        assert!(matches!(choose(&h, None).choice, Choice::Function(_)));
    }

    #[test]
    fn mr_and_unsigned_data_are_not_taken_for_ct() {
        // An MR: background near 0, tissue 200…900.
        let mut v: Vec<f32> = (0..6000).map(|i| (i % 30) as f32).collect();
        v.extend((0..4000).map(|i| 200.0 + (i % 700) as f32));
        let h = histogram(v);
        assert!(!looks_like_hounsfield(&h));
        // Even when a file says CT, values that are not HU get the histogram ramp.
        for modality in [Some("MR"), Some("CT"), None] {
            let a = choose(&h, modality);
            assert!(matches!(a.choice, Choice::Function(_)), "{modality:?}");
        }
    }

    #[test]
    fn the_histogram_ramp_hides_the_background_and_spans_the_foreground() {
        let mut v: Vec<f32> = (0..6000).map(|i| (i % 30) as f32).collect();
        v.extend((0..4000).map(|i| 200.0 + (i % 700) as f32));
        let h = histogram(v);
        let (tf, (low, high)) = from_histogram(&h);
        tf.validate().expect("a valid transfer function");
        // The split lies between the clusters; the top is the foreground's 99.5th percentile.
        assert!(low > 29.0 && low <= 200.0, "low {low}");
        assert!((890.0..=900.0).contains(&high), "high {high}");
        let opacity_at = |x: f64| tf.opacity_at(x, h.range);
        assert_eq!(opacity_at(10.0), 0.0, "background hidden");
        assert!(opacity_at(500.0) > 0.0, "foreground visible");
        assert!(opacity_at(899.0) > opacity_at(500.0), "rising");
    }

    #[test]
    fn degenerate_volumes_still_get_a_valid_function() {
        for v in [vec![5.0f32; 64], vec![0.0, 1.0], {
            let mut m = vec![0.0f32; 60];
            m.extend([1.0; 4]);
            m
        }] {
            let (tf, _) = from_histogram(&histogram(v.clone()));
            tf.validate().unwrap_or_else(|e| panic!("{v:?}: {e}"));
        }
    }
}
