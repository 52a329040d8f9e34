//! A volume one voxel thick (a single DICOM slice, one TIFF page) cannot be ray cast — there is
//! no second sample along any ray through it — so `render` writes it as what it is: a greyscale
//! picture of the slice at its own resolution, auto-windowed from its histogram the way
//! viewers open an image (0.5th to 99.5th percentile).

use std::path::Path;

use anyhow::{Context, Result};
use voxcast::histogram::Histogram;
use voxcast::{Image, Volume};

/// The window (low, high) of a slice picture: its values' 0.5th and 99.5th percentiles.
pub fn auto_window(volume: &Volume) -> (f64, f64) {
    let h = Histogram::of(volume);
    let (low, high) = (h.percentile(0.005), h.percentile(0.995));
    if high > low {
        (low, high)
    } else {
        (h.range.min, h.range.min + h.range.span())
    }
}

/// Whether `volume` is one voxel thick along some axis (and at least two along the others).
pub fn is_single_slice(volume: &Volume) -> bool {
    let d = volume.grid().dims;
    d.iter().filter(|&&n| n == 1).count() == 1 && d.iter().all(|&n| n >= 1)
}

/// The slice as an opaque greyscale image: a flat z axis gives rows along y (row 0 at j = 0,
/// as DICOM stores rows); a flat x or y axis gives rows along z, the top row at the last k.
pub fn picture(volume: &Volume) -> Image {
    let [nx, ny, nz] = volume.grid().dims;
    let (low, high) = auto_window(volume);
    let scale = 1.0 / (high - low);
    let (width, height, index): (usize, usize, Box<dyn Fn(usize, usize) -> usize>) = if nz == 1 {
        (nx, ny, Box::new(move |c, r| c + nx * r))
    } else if ny == 1 {
        (nx, nz, Box::new(move |c, r| c + nx * ny * (nz - 1 - r)))
    } else {
        (ny, nz, Box::new(move |c, r| nx * (c + ny * (nz - 1 - r))))
    };
    let mut image = Image::new(width as u32, height as u32);
    let data = volume.data();
    for r in 0..height {
        for c in 0..width {
            let v = data.get_f32(index(c, r)) as f64;
            let g = if v.is_finite() {
                ((v - low) * scale).clamp(0.0, 1.0) as f32
            } else {
                0.0
            };
            image.pixels[c + width * r] = glam::Vec4::new(g, g, g, 1.0);
        }
    }
    image
}

/// Writes the slice picture of `volume` to `output`, saying so.
pub fn write(volume: &Volume, output: &Path) -> Result<()> {
    let image = picture(volume);
    let (low, high) = auto_window(volume);
    image
        .write_png(output, Some([0.0; 3]))
        .with_context(|| format!("writing {}", output.display()))?;
    let d = volume.grid().dims;
    eprintln!(
        "voxcast: a single slice ({}×{}×{}) cannot be volume rendered: wrote it as a {}×{} greyscale picture, window {low:.6}..{high:.6} (0.5th..99.5th percentile), to {}",
        d[0],
        d[1],
        d[2],
        image.width,
        image.height,
        output.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxcast::Grid;

    #[test]
    fn a_flat_z_slice_keeps_its_rows_and_window() {
        // A 4×3 ramp: value = column + 10 × row.
        let grid = Grid::new([4, 3, 1], [1.0; 3], [0.0; 3]).unwrap();
        let v: Vec<f32> = (0..3)
            .flat_map(|r| (0..4).map(move |c| (c + 10 * r) as f32))
            .collect();
        let volume = Volume::from_vec(grid, v).unwrap();
        assert!(is_single_slice(&volume));
        let image = picture(&volume);
        assert_eq!((image.width, image.height), (4, 3));
        // Brightness grows along the row and down the rows, as the values do.
        let g = |c: usize, r: usize| image.pixels[c + 4 * r].x;
        assert!(g(0, 0) < g(3, 0) && g(3, 0) < g(0, 1) && g(0, 1) < g(3, 2));
        assert_eq!(g(0, 0), 0.0);
        assert_eq!(g(3, 2), 1.0);
    }

    #[test]
    fn a_flat_y_slice_puts_the_last_k_on_top() {
        let grid = Grid::new([2, 1, 3], [1.0; 3], [0.0; 3]).unwrap();
        let volume = Volume::from_vec(grid, vec![0.0f32, 0.0, 1.0, 1.0, 2.0, 2.0]).unwrap();
        let image = picture(&volume);
        assert_eq!((image.width, image.height), (2, 3));
        assert!(
            image.pixels[0].x > image.pixels[4].x,
            "k = 2 on the top row"
        );
    }

    #[test]
    fn volumes_are_not_slices() {
        let grid = Grid::new([2, 2, 2], [1.0; 3], [0.0; 3]).unwrap();
        assert!(!is_single_slice(
            &Volume::from_vec(grid, vec![0u8; 8]).unwrap()
        ));
    }
}
