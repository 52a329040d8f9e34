//! Slices and the probe: the three orthogonal planes through the crosshair as grey images
//! under a window, and a voxel's value with its position in patient millimetres (LPS).

use voxcast::Volume;

/// One of the three slice planes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plane {
    /// Normal along superior–inferior.
    Axial,
    /// Normal along anterior–posterior.
    Coronal,
    /// Normal along left–right.
    Sagittal,
}

impl Plane {
    /// All three, in display order.
    pub const ALL: [Plane; 3] = [Plane::Axial, Plane::Coronal, Plane::Sagittal];

    /// The name the page uses.
    pub fn name(self) -> &'static str {
        match self {
            Plane::Axial => "axial",
            Plane::Coronal => "coronal",
            Plane::Sagittal => "sagittal",
        }
    }

    /// The plane's normal in LPS.
    fn normal(self) -> [f64; 3] {
        match self {
            Plane::Axial => [0.0, 0.0, 1.0],
            Plane::Coronal => [0.0, 1.0, 0.0],
            Plane::Sagittal => [1.0, 0.0, 0.0],
        }
    }
}

/// The grid axis most nearly along each plane's normal, from the direction matrix: (axial,
/// coronal, sagittal) → grid axes, a permutation of 0, 1, 2 (for an oblique matrix, the
/// closest axis-aligned reading).
pub fn plane_axes(volume: &Volume) -> [usize; 3] {
    let dir = volume.grid().direction;
    let mut taken = [false; 3];
    let mut out = [0; 3];
    for (p, plane) in Plane::ALL.iter().enumerate() {
        let n = plane.normal();
        let best = (0..3)
            .filter(|&a| !taken[a])
            .max_by(|&a, &b| {
                let d = |a: usize| (0..3).map(|c| dir[a][c] * n[c]).sum::<f64>().abs();
                d(a).total_cmp(&d(b))
            })
            .expect("three planes take three axes");
        taken[best] = true;
        out[p] = best;
    }
    out
}

/// A slice image: 8-bit grey, `width` along the lower of the two in-plane grid axes.
pub struct Slice {
    /// The plane.
    pub plane: Plane,
    /// The grid axis the slice is taken across.
    pub axis: usize,
    /// The in-plane grid axes (columns, rows).
    pub axes: (usize, usize),
    /// Width in pixels (grid points along `axes.0`).
    pub width: usize,
    /// Height in pixels (grid points along `axes.1`).
    pub height: usize,
    /// Grey levels, row-major; rows along `axes.1` increasing.
    pub pixels: Vec<u8>,
}

/// The slice of `plane` through `point` (grid indices, clamped into the grid), grey levels
/// `(v − lower) / (upper − lower)` clamped to 0..255.
pub fn slice(volume: &Volume, plane: Plane, point: [u32; 3], window: [f64; 2]) -> Slice {
    let grid = volume.grid();
    let dims = grid.dims;
    let axis = plane_axes(volume)[Plane::ALL.iter().position(|&p| p == plane).unwrap_or(0)];
    let (c, r) = match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let at = (point[axis] as usize).min(dims[axis] - 1);
    let scale = 255.0 / (window[1] - window[0]);
    let data = volume.data();
    let mut pixels = Vec::with_capacity(dims[c] * dims[r]);
    for row in 0..dims[r] {
        for col in 0..dims[c] {
            let mut ijk = [0usize; 3];
            ijk[axis] = at;
            ijk[c] = col;
            ijk[r] = row;
            let v = data.get_f32(grid.index(ijk[0], ijk[1], ijk[2])) as f64;
            let g = ((v - window[0]) * scale).clamp(0.0, 255.0);
            pixels.push(if g.is_finite() { g.round() as u8 } else { 0 });
        }
    }
    Slice {
        plane,
        axis,
        axes: (c, r),
        width: dims[c],
        height: dims[r],
        pixels,
    }
}

/// A probed voxel.
#[derive(Debug, PartialEq)]
pub struct Probe {
    /// Grid indices, clamped into the grid.
    pub index: [usize; 3],
    /// The voxel's value (data units).
    pub value: f64,
    /// Its position in patient space, millimetres (LPS): origin + Σ index·spacing·direction.
    pub lps: [f64; 3],
}

/// The voxel at `point` (clamped into the grid).
pub fn probe(volume: &Volume, point: [u32; 3]) -> Probe {
    let g = volume.grid();
    let index: [usize; 3] = std::array::from_fn(|a| (point[a] as usize).min(g.dims[a] - 1));
    let value = volume.data().get_f32(g.index(index[0], index[1], index[2])) as f64;
    let lps = std::array::from_fn(|c| {
        g.origin[c]
            + (0..3)
                .map(|a| index[a] as f64 * g.spacing[a] * g.direction[a][c])
                .sum::<f64>()
    });
    Probe { index, value, lps }
}

/// Encodes a slice as an 8-bit grey PNG.
pub fn encode_png(s: &Slice) -> Vec<u8> {
    encode_grey(s.width as u32, s.height as u32, &s.pixels)
}

/// A grey 8-bit PNG of `pixels` (row by row), fast compression.
pub fn encode_grey(width: u32, height: u32, pixels: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, width, height);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    // Writing to memory cannot fail but for a size the encoder refuses, which a grid's
    // in-plane dimensions (each below 2^24) and the histograms' sizes never are.
    if let Ok(mut w) = enc.write_header() {
        let _ = w.write_image_data(pixels);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxcast::{Grid, Volume};

    /// v = i + 10 j + 100 k on a 5×6×7 grid with a known orientation.
    fn volume() -> Volume {
        let dims = [5, 6, 7];
        let mut v = Vec::new();
        for k in 0..7 {
            for j in 0..6 {
                for i in 0..5 {
                    v.push((i + 10 * j + 100 * k) as f32);
                }
            }
        }
        let mut grid = Grid::new(dims, [0.5, 2.0, 3.0], [10.0, 20.0, 30.0]).unwrap();
        // i → −L (towards the right), j → P, k → S.
        grid.direction = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        Volume::from_vec(grid, v).unwrap()
    }

    #[test]
    fn the_probe_gives_the_voxel_and_its_patient_position() {
        let p = probe(&volume(), [2, 3, 4]);
        assert_eq!(p.index, [2, 3, 4]);
        assert_eq!(p.value, 432.0);
        assert_eq!(p.lps, [10.0 - 1.0, 20.0 + 6.0, 30.0 + 12.0]);
        // Out-of-grid indices clamp to the last voxel.
        assert_eq!(probe(&volume(), [99, 0, 0]).value, 4.0);
    }

    #[test]
    fn slices_cut_across_the_axis_of_their_anatomical_normal() {
        let v = volume();
        assert_eq!(plane_axes(&v), [2, 1, 0]);
        let s = slice(&v, Plane::Axial, [1, 2, 3], [0.0, 1000.0]);
        assert_eq!((s.axis, s.axes, s.width, s.height), (2, (0, 1), 5, 6));
        // Column i = 4, row j = 5 of slice k = 3: 4 + 50 + 300.
        let g = s.pixels[5 * 5 + 4];
        assert_eq!(g, (354.0f64 * 255.0 / 1000.0).round() as u8);
        let s = slice(&v, Plane::Sagittal, [1, 2, 3], [0.0, 1000.0]);
        assert_eq!((s.axis, s.width, s.height), (0, 6, 7));
        assert_eq!(s.pixels[0], (1.0f64 * 0.255).round() as u8);
        let png = encode_png(&s);
        assert_eq!(&png[1..4], b"PNG");
    }
}
