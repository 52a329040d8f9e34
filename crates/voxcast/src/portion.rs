//! A portion of a volume: the box of it that one renderer draws when several share a frame
//! (sort-last distributed rendering, `voxcast-mpi`). The camera, each pixel's ray, the sample
//! lattice along it and the classification stay the whole volume's; a portion only takes the
//! samples that lie in its box. The portions' partial images, composited in visibility order,
//! are then the whole volume's image, whatever the boxes.
//!
//! A portion's renderer holds the box's voxels plus an apron (what its filter and gradients
//! reach beyond the box), never the rest of the volume.

use std::sync::Arc;

use glam::Vec4;

use crate::error::{Error, Result};
use crate::sample::Interpolation;
use crate::scene::{Mode, Scene};
use crate::volume::{Grid, ValueRange, Volume, VoxelType};

/// The box of a whole volume that one renderer draws, and where its voxels sit in the whole.
#[derive(Clone, Debug)]
pub struct Portion {
    /// The whole volume's geometry and value range, without voxels: the camera is placed,
    /// the rays enter and the transfer function is scaled by it.
    whole: Arc<Volume>,
    /// The owned box in whole-grid index coordinates, `[lo, hi]` per axis: samples at
    /// positions `lo ≤ p < hi` are this portion's (`p ≤ hi` on the whole volume's far faces).
    owned: [[usize; 3]; 2],
    /// The whole-grid index of the local volume's first grid point.
    offset: [usize; 3],
    /// Grid points held beyond the box on each side (where the whole volume has them).
    apron: usize,
}

impl Portion {
    /// The portion owning `owned` (`[lo, hi]` whole-grid indices per axis) of a volume with
    /// geometry `whole` and value range `range`, whose renderer will hold the grid points
    /// [`Portion::held`] names.
    pub fn new(
        whole: Grid,
        voxel_type: VoxelType,
        range: ValueRange,
        owned: [[usize; 3]; 2],
        apron: usize,
    ) -> Result<Portion> {
        let dims = whole.dims;
        for a in 0..3 {
            if !(owned[0][a] < owned[1][a] && owned[1][a] < dims[a]) {
                return Err(Error::invalid(
                    "portion",
                    format!(
                        "box {:?}..{:?} is not inside the {:?} grid (lo < hi ≤ dims − 1 per axis)",
                        owned[0], owned[1], dims
                    ),
                ));
            }
        }
        let (offset, _) = held(owned, dims, apron);
        Ok(Portion {
            whole: Arc::new(Volume::without_voxels(whole, voxel_type, range)?),
            owned,
            offset,
            apron,
        })
    }

    /// The whole volume's geometry and range (no voxels).
    pub fn whole(&self) -> &Arc<Volume> {
        &self.whole
    }

    /// The owned box, `[lo, hi]` whole-grid indices per axis.
    pub fn owned(&self) -> [[usize; 3]; 2] {
        self.owned
    }

    /// The whole-grid index of the local volume's first grid point.
    pub fn offset(&self) -> [usize; 3] {
        self.offset
    }

    /// The grid points held beyond the box on each side.
    pub fn apron(&self) -> usize {
        self.apron
    }

    /// Checks that `local` is the block of grid points this portion holds.
    pub(crate) fn check_local(&self, local: &Volume) -> Result<()> {
        let apron = self.apron;
        let (lo, hi) = held(self.owned, self.whole.grid().dims, apron);
        let want = [0, 1, 2].map(|a| hi[a] - lo[a]);
        if local.grid().dims != want || lo != self.offset {
            return Err(Error::invalid(
                "portion",
                format!(
                    "the portion's volume is {:?} grid points; its box with a {apron}-point apron needs {want:?} from {lo:?}",
                    local.grid().dims
                ),
            ));
        }
        let (l, w) = (local.grid(), self.whole.grid());
        if l.spacing != w.spacing {
            return Err(Error::invalid(
                "portion",
                format!(
                    "spacing {:?} differs from the whole volume's {:?}",
                    l.spacing, w.spacing
                ),
            ));
        }
        Ok(())
    }
}

/// The grid points a portion owning `owned` must hold, `[lo, hi)` per axis: its box and an
/// `apron` of points either side, within the `dims` grid.
pub fn held(owned: [[usize; 3]; 2], dims: [usize; 3], apron: usize) -> ([usize; 3], [usize; 3]) {
    let lo = [0, 1, 2].map(|a| owned[0][a].saturating_sub(apron));
    let hi = [0, 1, 2].map(|a| (owned[1][a] + apron + 1).min(dims[a]));
    (lo, hi)
}

/// The grid points a portion's renderer needs beyond its box for `scene`: the filter's reach
/// (one point for nearest and trilinear, two for the cubic kernels), one more for the central
/// differences of gradients, the step before the box that an isosurface's first bracket starts
/// at, and for `tricubic` twelve points over which its global prefilter's influence decays
/// below 2·10⁻⁷ (pole −0.268: 0.268¹² ≈ 1.4·10⁻⁷), so its coefficients match the whole
/// volume's to that.
pub fn apron(scene: &Scene, spacing: [f64; 3]) -> usize {
    let r = &scene.render;
    let filter = match r.interpolation {
        Interpolation::Nearest | Interpolation::Trilinear => 1,
        Interpolation::CatmullRom | Interpolation::Bspline => 2,
        Interpolation::Tricubic => 2 + 12,
    };
    let min_spacing = spacing.iter().copied().fold(f64::INFINITY, f64::min);
    let h = spacing.iter().sum::<f64>() / 3.0;
    // A step (and pre-integration's half step either side) in grid points along any axis.
    let step = (r.step * h / min_spacing).ceil() as usize;
    filter + 1 + step
}

/// Why `scene` cannot be drawn in portions, if it cannot: the scene key and the reason.
pub fn unsupported(scene: &Scene) -> Option<(&'static str, &'static str)> {
    let r = &scene.render;
    if r.acceleration.rr {
        return Some((
            "render.acceleration.rr",
            "Russian roulette draws one random stream along each whole ray, which a box of it cannot continue; turn rr off",
        ));
    }
    if r.acceleration.lossy() {
        return Some((
            "render.acceleration",
            "the lossy techniques (presence, homogeneity, beta) classify pyramids of the whole volume; turn them off",
        ));
    }
    if scene.labels.is_some() {
        return Some(("labels", "label maps are not drawn in portions yet"));
    }
    if scene.channels.as_ref().is_some_and(|c| !c.is_empty()) {
        return Some((
            "channels",
            "multi-channel scenes are not drawn in portions yet",
        ));
    }
    None
}

/// How the portions' partial pixels combine into the whole's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Combine {
    /// Opacity-weighted colours, front over back: C = C_f + (1 − α_f)·C_b (composite and
    /// isosurface modes). Order matters: visibility order.
    Over,
    /// Projection values (max, min, value × length, length) per pixel: maxima, minima and
    /// sums combine in any order (MIP, MinIP, average).
    Projection,
}

impl Combine {
    /// How `mode`'s partial pixels combine.
    pub fn of(mode: Mode) -> Combine {
        match mode {
            Mode::Composite | Mode::Isosurface => Combine::Over,
            Mode::Mip | Mode::Minip | Mode::Average => Combine::Projection,
        }
    }

    /// A pixel that changes nothing it is combined with.
    pub fn empty(self) -> Vec4 {
        match self {
            Combine::Over => Vec4::ZERO,
            Combine::Projection => Vec4::new(f32::NEG_INFINITY, f32::INFINITY, 0.0, 0.0),
        }
    }

    /// `back` combined behind `front`, pixel by pixel, into `front`.
    pub fn over(self, front: &mut [Vec4], back: &[Vec4]) {
        match self {
            Combine::Over => {
                for (f, b) in front.iter_mut().zip(back) {
                    *f += (1.0 - f.w) * *b;
                }
            }
            Combine::Projection => {
                for (f, b) in front.iter_mut().zip(back) {
                    *f = projection_sum(*f, *b);
                }
            }
        }
    }
}

#[inline]
fn projection_sum(a: Vec4, b: Vec4) -> Vec4 {
    Vec4::new(a.x.max(b.x), a.y.min(b.y), a.z + b.z, a.w + b.w)
}

/// A portion's pixels before they are combined with the others' (see [`Combine`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PartialImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// How these pixels combine.
    pub combine: Combine,
    /// Pixels, row-major: opacity-weighted RGBA, or projection values.
    pub pixels: Vec<Vec4>,
    /// Samples taken.
    pub samples: u64,
}
