//! Geometry shared by the readers: index → LPS affine, orientation in words, and building a
//! [`Grid`] from per-axis world vectors.

use std::path::Path;

use voxcast::{Error, Grid, Result};

/// The 4×4 row-major affine from voxel index (i, j, k) to LPS millimetres:
/// `[direction · diag(spacing) | origin]`, last row `[0, 0, 0, 1]`.
pub fn affine_lps(g: &Grid) -> [[f64; 4]; 4] {
    let mut a = [[0.0; 4]; 4];
    for r in 0..3 {
        for (c, axis) in g.direction.iter().enumerate() {
            a[r][c] = axis[r] * g.spacing[c];
        }
        a[r][3] = g.origin[r];
    }
    a[3][3] = 1.0;
    a
}

/// The orientation in words, e.g. `"LPS, axial"`: for each grid axis the patient direction it
/// runs towards (L/R, P/A, S/I, from its largest LPS component), then the plane of the slices
/// (perpendicular to k): axial, coronal or sagittal, "oblique …" when k is more than 10° off
/// every patient axis.
pub fn orientation_words(g: &Grid) -> String {
    const POS: [char; 3] = ['L', 'P', 'S'];
    const NEG: [char; 3] = ['R', 'A', 'I'];
    let mut code = String::new();
    for axis in &g.direction {
        let m = dominant(axis);
        code.push(if axis[m] >= 0.0 { POS[m] } else { NEG[m] });
    }
    let k = &g.direction[2];
    let m = dominant(k);
    let norm = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
    let plane = ["sagittal", "coronal", "axial"][m];
    if norm > 0.0 && k[m].abs() / norm < (10f64).to_radians().cos() {
        format!("{code}, oblique (nearest {plane})")
    } else {
        format!("{code}, {plane}")
    }
}

fn dominant(v: &[f64; 3]) -> usize {
    let mut m = 0;
    for i in 1..3 {
        if v[i].abs() > v[m].abs() {
            m = i;
        }
    }
    m
}

/// Builds a grid from the world vector of one index step along each axis (spacing × direction)
/// and the origin, all in LPS. Errors name `field` when an axis vector is zero or not finite.
pub(crate) fn grid_from_axes(
    dims: [usize; 3],
    axes: [[f64; 3]; 3],
    origin: [f64; 3],
    path: &Path,
    field: &str,
) -> Result<Grid> {
    let mut spacing = [0.0; 3];
    let mut direction = [[0.0; 3]; 3];
    for a in 0..3 {
        let v = axes[a];
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if !(n.is_finite() && n > 0.0) {
            return Err(Error::file(
                path,
                format!("{field}: axis {a} has length {n} ({v:?}); it must be finite and non-zero"),
            ));
        }
        spacing[a] = n;
        direction[a] = [v[0] / n, v[1] / n, v[2] / n];
    }
    if origin.iter().any(|o| !o.is_finite()) {
        return Err(Error::file(
            path,
            format!("{field}: origin {origin:?} is not finite"),
        ));
    }
    let det = det3(direction);
    if !(det.abs() > 1e-6) {
        return Err(Error::file(
            path,
            format!("{field}: the axes {axes:?} are degenerate (parallel or coplanar)"),
        ));
    }
    let g = Grid {
        dims,
        spacing,
        origin,
        direction,
    };
    g.validate().map_err(|e| Error::file(path, e.to_string()))?;
    Ok(g)
}

/// A grid with identity direction, checked, errors naming the file.
pub(crate) fn plain_grid(
    dims: [usize; 3],
    spacing: [f64; 3],
    origin: [f64; 3],
    path: &Path,
    field: &str,
) -> Result<Grid> {
    if spacing.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(Error::file(
            path,
            format!("{field}: spacing {spacing:?} must be finite and positive"),
        ));
    }
    grid_from_axes(
        dims,
        [
            [spacing[0], 0.0, 0.0],
            [0.0, spacing[1], 0.0],
            [0.0, 0.0, spacing[2]],
        ],
        origin,
        path,
        field,
    )
}

/// Determinant of the matrix whose rows are `m[0..3]`.
pub(crate) fn det3(m: [[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// RAS ↔ LPS: negate x and y.
pub(crate) fn flip_xy(v: [f64; 3]) -> [f64; 3] {
    [-v[0], -v[1], v[2]]
}

/// Parses a finite f64 or names the field in the error.
pub(crate) fn num(s: &str, path: &Path, field: &str) -> Result<f64> {
    let s = s.trim();
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(Error::file(
            path,
            format!(
                "{field}: '{}' is not a finite number",
                s.chars().take(40).collect::<String>()
            ),
        )),
    }
}

/// Parses a whitespace-separated list of exactly `n` finite numbers.
pub(crate) fn nums(s: &str, n: usize, path: &Path, field: &str) -> Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split_whitespace()
        .map(|t| num(t, path, field))
        .collect::<Result<_>>()?;
    if v.len() != n {
        return Err(Error::file(
            path,
            format!("{field}: {} values given, {n} expected", v.len()),
        ));
    }
    Ok(v)
}

/// Parses a non-negative integer size or names the field.
pub(crate) fn size(s: &str, path: &Path, field: &str) -> Result<usize> {
    let s = s.trim();
    s.parse::<usize>().map_err(|_| {
        Error::file(
            path,
            format!(
                "{field}: '{}' is not a size (a whole number ≥ 0)",
                s.chars().take(40).collect::<String>()
            ),
        )
    })
}
