//! Named transfer functions for common data: a starting point a user can then edit.

use super::{TfSpace, TransferFunction};

/// The preset names, with what each is for.
pub const PRESETS: [(&str, &str); 5] = [
    (
        "grayscale",
        "linear grey ramp over the data range, opacity rising with value",
    ),
    (
        "ct-bone",
        "CT in Hounsfield units: bone and contrast-filled vessels, soft tissue hidden",
    ),
    (
        "ct-soft-tissue",
        "CT in Hounsfield units: translucent skin and muscle, opaque bone",
    ),
    (
        "mr-brain",
        "T1 MRI: faint skin, grey and white matter in warm tones",
    ),
    (
        "marschner-lobb",
        "the Marschner–Lobb benchmark's shells (normalized)",
    ),
];

/// The preset called `name`, or `None`.
pub fn preset(name: &str) -> Option<TransferFunction> {
    let tf = |space, opacity: &[(f64, f64)], color: &[(f64, [f64; 3])]| TransferFunction {
        space,
        opacity: opacity.to_vec(),
        color: color.to_vec(),
        unit_distance: 1.0,
        gradient_opacity: None,
    };
    Some(match name {
        "grayscale" => tf(
            TfSpace::Normalized,
            &[(0.0, 0.0), (1.0, 0.2)],
            &[(0.0, [0.0; 3]), (1.0, [1.0; 3])],
        ),
        "ct-bone" => tf(
            TfSpace::Data,
            &[
                (-1024.0, 0.0),
                (120.0, 0.0),
                (250.0, 0.08),
                (450.0, 0.45),
                (1200.0, 0.8),
                (3000.0, 0.9),
            ],
            &[
                (-1024.0, [0.0, 0.0, 0.0]),
                (120.0, [0.55, 0.2, 0.15]),
                (250.0, [0.9, 0.55, 0.4]),
                (450.0, [1.0, 0.92, 0.8]),
                (1200.0, [1.0, 1.0, 0.97]),
                (3000.0, [1.0, 1.0, 1.0]),
            ],
        ),
        "ct-soft-tissue" => tf(
            TfSpace::Data,
            &[
                (-1024.0, 0.0),
                (-500.0, 0.0),
                (-100.0, 0.01),
                (40.0, 0.03),
                (150.0, 0.03),
                (300.0, 0.4),
                (1500.0, 0.9),
            ],
            &[
                (-1024.0, [0.0, 0.0, 0.0]),
                (-500.0, [0.55, 0.25, 0.15]),
                (-100.0, [0.88, 0.6, 0.44]),
                (40.0, [0.8, 0.3, 0.25]),
                (150.0, [0.9, 0.55, 0.4]),
                (300.0, [1.0, 0.95, 0.85]),
                (1500.0, [1.0, 1.0, 1.0]),
            ],
        ),
        "mr-brain" => tf(
            TfSpace::Normalized,
            &[
                (0.0, 0.0),
                (0.12, 0.0),
                (0.25, 0.02),
                (0.45, 0.05),
                (0.7, 0.25),
                (1.0, 0.6),
            ],
            &[
                (0.0, [0.0, 0.0, 0.0]),
                (0.25, [0.6, 0.35, 0.3]),
                (0.45, [0.85, 0.6, 0.5]),
                (0.7, [1.0, 0.9, 0.8]),
                (1.0, [1.0, 1.0, 1.0]),
            ],
        ),
        "marschner-lobb" => tf(
            TfSpace::Normalized,
            &[
                (0.0, 0.0),
                (0.4, 0.0),
                (0.5, 0.25),
                (0.6, 0.0),
                (0.8, 0.0),
                (1.0, 0.02),
            ],
            &[
                (0.0, [0.0, 0.0, 0.0]),
                (0.4, [0.1, 0.3, 1.0]),
                (0.5, [1.0, 1.0, 0.85]),
                (0.6, [1.0, 0.55, 0.1]),
                (0.8, [0.9, 0.2, 0.1]),
                (1.0, [0.7, 0.05, 0.05]),
            ],
        ),
        _ => return None,
    })
}
