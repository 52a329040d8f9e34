//! PARC, geometry-based skipping [SA95]: per frame, the first and last depth at which each
//! pixel's ray meets a non-empty macrocell (the paper's two depth buffers), so rays start
//! and stop at the data.
//!
//! The CPU version here rasterizes boxes instead of polygons: per transfer function it keeps
//! the *surface* blocks (visible blocks with an empty or outside face neighbour; a ray can
//! only enter or leave the visible set through one of them), and per frame it projects each
//! surface block's box to its pixel rectangle and, for every pixel in it, intersects the
//! pixel's own ray with the box exactly. The nearest entry and farthest exit over the boxes
//! are the depth bounds. Work per frame: the projected area of the surface blocks, in bands
//! of rows over the thread pool; memory: 4 bytes per pixel (two 16-bit depths) and 12 per surface block.

use glam::{DVec3, Vec3A};
use rayon::prelude::*;

use super::{Occupancy, BLOCK};
use crate::camera::{Camera, Projection};
use crate::interval::{IndexRay, Interval};

/// Rows per band of the per-frame pass (one task each).
const BAND: u32 = 16;

/// The boxes PARC rasterizes: the surface blocks of an occupancy (per transfer function).
#[derive(Clone, Debug)]
pub struct ParcBoxes {
    /// Block coordinates of the surface blocks.
    pub blocks: Vec<[u32; 3]>,
}

impl ParcBoxes {
    /// The visible blocks of `occupancy` with at least one face neighbour that is empty or
    /// outside the grid. A ray that first meets the visible set does so on a face of one of
    /// these (an interior block's faces all touch visible blocks, which the ray met first or
    /// at the same distance, boxes being closed), and likewise where it last leaves it.
    pub fn build(occupancy: &Occupancy) -> ParcBoxes {
        let [bx, by, bz] = occupancy.blocks;
        let visible = |i: i64, j: i64, k: i64| {
            i >= 0
                && j >= 0
                && k >= 0
                && i < bx as i64
                && j < by as i64
                && k < bz as i64
                && occupancy.get(i as usize, j as usize, k as usize)
        };
        let blocks = (0..bx * by * bz)
            .into_par_iter()
            .filter_map(|b| {
                let (i, j, k) = (
                    (b % bx) as i64,
                    ((b / bx) % by) as i64,
                    (b / (bx * by)) as i64,
                );
                let surface = visible(i, j, k)
                    && !(visible(i - 1, j, k)
                        && visible(i + 1, j, k)
                        && visible(i, j - 1, k)
                        && visible(i, j + 1, k)
                        && visible(i, j, k - 1)
                        && visible(i, j, k + 1));
                surface.then_some([i as u32, j as u32, k as u32])
            })
            .collect();
        ParcBoxes { blocks }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.blocks.len() * 12
    }
}

/// The two depth buffers of one frame: per pixel, the stretch of its ray (distances from
/// the volume entry, as [`crate::integrate::RayInput::span`]) that may meet visible data.
/// An empty stretch has `t0 > t1`.
#[derive(Clone, Debug)]
pub struct DepthBounds {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Per pixel, row by row: the first and last depth as 16-bit fractions of the pixel's
    /// ray length, rounded outward (`[1, 0]`: the ray meets no visible block). Half the bytes
    /// of two f32 buffers, and the stretch decoded still contains the true one.
    pub spans: Vec<[u16; 2]>,
}

/// The largest depth code: the ray's full length.
const DEPTH_CODES: f32 = 65535.0;

/// The code of a pixel whose ray meets no visible block.
const MISSED: [u16; 2] = [1, 0];

/// `[t0, t1]` on a ray of length `len` as codes that contain it: a code is 1/65535 of the
/// ray, and each end moves one more code outward than rounding needs, so the f32 error of
/// decoding (~1e-7 of `len`) never narrows the stretch.
fn encode(t0: f32, t1: f32, len: f32) -> [u16; 2] {
    if !(t0 < t1) || !(len > 0.0) {
        return MISSED;
    }
    let scale = DEPTH_CODES / len;
    let q0 = ((t0 * scale).floor() - 1.0).clamp(0.0, DEPTH_CODES);
    let q1 = ((t1 * scale).ceil() + 1.0).clamp(0.0, DEPTH_CODES);
    [q0 as u16, q1 as u16]
}

/// Pixel position of world point `p` (x right, y down, pixel centres at +0.5), or `None`
/// behind the eye.
fn project(camera: &Camera, p: DVec3) -> Option<(f64, f64)> {
    let d = p - camera.eye;
    let (u, v) = match camera.projection {
        Projection::Perspective => {
            let z = d.dot(camera.forward);
            if z <= 1e-9 {
                return None;
            }
            (d.dot(camera.right) / z, d.dot(camera.up) / z)
        }
        Projection::Orthographic => (d.dot(camera.right), d.dot(camera.up)),
    };
    let (w, h) = (camera.width as f64, camera.height as f64);
    let aspect = w / h;
    let x = (u / (aspect * camera.half_height) + 1.0) * 0.5 * w;
    let y = (1.0 - v / camera.half_height) * 0.5 * h;
    Some((x, y))
}

impl DepthBounds {
    /// The depth bounds of the frame `camera` sees, from the surface blocks `boxes` of a
    /// grid whose point (0, 0, 0) is at world `lo` with `spacing`; each stretch is widened
    /// by `margin` (one step, as the skipping DDA does) and clipped to the ray's length.
    /// `rays` gives each pixel's ray and its length (`None` when it misses the volume); no
    /// ray may start inside the volume (the caller leaves such views unclipped). Runs on the
    /// current rayon pool.
    pub fn build<R>(
        boxes: &ParcBoxes,
        camera: &Camera,
        lo: DVec3,
        spacing: DVec3,
        margin: f32,
        rays: R,
    ) -> DepthBounds
    where
        R: Fn(u32, u32) -> Option<(IndexRay, f32)> + Sync,
    {
        let (w, h) = (camera.width, camera.height);
        let b = BLOCK as f32;
        // Each box's pixel rectangle, padded by a pixel against rounding; a box reaching
        // behind the eye covers the whole image.
        let rects: Vec<[i64; 4]> = boxes
            .blocks
            .par_iter()
            .map(|c| {
                let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
                for corner in 0..8 {
                    let idx = DVec3::new(
                        (c[0] + (corner & 1)) as f64,
                        (c[1] + ((corner >> 1) & 1)) as f64,
                        (c[2] + ((corner >> 2) & 1)) as f64,
                    ) * BLOCK as f64;
                    match project(camera, lo + idx * spacing) {
                        Some((x, y)) => {
                            x0 = x0.min(x);
                            y0 = y0.min(y);
                            x1 = x1.max(x);
                            y1 = y1.max(y);
                        }
                        None => return [0, 0, w as i64 - 1, h as i64 - 1],
                    }
                }
                [
                    (x0.floor() as i64 - 1).max(0),
                    (y0.floor() as i64 - 1).max(0),
                    (x1.ceil() as i64 + 1).min(w as i64 - 1),
                    (y1.ceil() as i64 + 1).min(h as i64 - 1),
                ]
            })
            .collect();
        let bands = h.div_ceil(BAND);
        // Boxes widened a little, so that a ray grazing a face (or lying in its plane, where
        // the slab arithmetic gives NaN) still counts as meeting it.
        let eps = 1e-3;
        let spans: Vec<Vec<[u16; 2]>> = (0..bands)
            .into_par_iter()
            .map(|band| {
                let (r0, r1) = (band * BAND, ((band + 1) * BAND).min(h));
                let n = ((r1 - r0) * w) as usize;
                // Structure of arrays: origin, inverse direction, length (−1: misses).
                let (mut o, mut inv, mut len) =
                    (vec![[0f32; 3]; n], vec![[0f32; 3]; n], vec![-1f32; n]);
                // Only pixels under some box need their ray: the others see no data.
                let mut covered = vec![false; n];
                for rect in &rects {
                    if rect[3] < r0 as i64 || rect[1] >= r1 as i64 || rect[0] > rect[2] {
                        continue;
                    }
                    for y in rect[1].max(r0 as i64)..=rect[3].min(r1 as i64 - 1) {
                        let row = ((y as u32 - r0) * w) as usize;
                        covered[row + rect[0] as usize..=row + rect[2] as usize].fill(true);
                    }
                }
                for y in r0..r1 {
                    for x in 0..w {
                        let i = ((y - r0) * w + x) as usize;
                        if !covered[i] {
                            continue;
                        }
                        if let Some((ray, length)) = rays(x, y) {
                            o[i] = ray.origin.to_array();
                            inv[i] = ray.direction.recip().to_array();
                            len[i] = length;
                        }
                    }
                }
                let (mut near, mut far) = (vec![f32::INFINITY; n], vec![f32::NEG_INFINITY; n]);
                for (c, rect) in boxes.blocks.iter().zip(&rects) {
                    if rect[3] < r0 as i64 || rect[1] >= r1 as i64 || rect[0] > rect[2] {
                        continue;
                    }
                    let lo = (Vec3A::new(c[0] as f32, c[1] as f32, c[2] as f32) * b
                        - Vec3A::splat(eps))
                    .to_array();
                    let hi = (Vec3A::from(lo) + Vec3A::splat(b + 2.0 * eps)).to_array();
                    for y in rect[1].max(r0 as i64)..=rect[3].min(r1 as i64 - 1) {
                        let row = ((y as u32 - r0) * w) as usize;
                        let (x0, x1) = (row + rect[0] as usize, row + rect[2] as usize + 1);
                        for i in x0..x1 {
                            // The slab test; min/max drop the NaN of 0·∞.
                            let (mut t0, mut t1) = (f32::NEG_INFINITY, f32::INFINITY);
                            for a in 0..3 {
                                let ta = (lo[a] - o[i][a]) * inv[i][a];
                                let tb = (hi[a] - o[i][a]) * inv[i][a];
                                t0 = t0.max(ta.min(tb));
                                t1 = t1.min(ta.max(tb));
                            }
                            if t0 <= t1 {
                                near[i] = near[i].min(t0);
                                far[i] = far[i].max(t1);
                            }
                        }
                    }
                }
                (0..n)
                    .map(|i| {
                        if len[i] < 0.0 {
                            MISSED
                        } else {
                            let t0 = (near[i] - margin).max(0.0);
                            let t1 = (far[i] + margin).min(len[i]);
                            encode(t0, t1, len[i])
                        }
                    })
                    .collect()
            })
            .collect();
        DepthBounds {
            width: w,
            height: h,
            spans: spans.into_iter().flatten().collect(),
        }
    }

    /// The stretch of pixel (x, y)'s ray, of length `len` (the one `build` was given), to
    /// sample; empty (`t0 > t1`) where the ray meets no visible block.
    #[inline]
    pub fn span(&self, x: u32, y: u32, len: f32) -> Interval {
        let [q0, q1] = self.spans[(y * self.width + x) as usize];
        if q0 > q1 {
            return Interval { t0: 1.0, t1: 0.0 };
        }
        let unit = len / DEPTH_CODES;
        let t1 = if q1 == u16::MAX {
            len
        } else {
            q1 as f32 * unit
        };
        Interval {
            t0: q0 as f32 * unit,
            t1,
        }
    }

    /// Bytes held (the two 16-bit depth buffers).
    pub fn bytes(&self) -> usize {
        self.spans.len() * 4
    }

    /// Bytes the depth buffers of a `width` × `height` frame take.
    pub fn bytes_for(width: u32, height: u32) -> usize {
        width as usize * height as usize * 4
    }

    /// Pixels whose rays meet no visible data.
    pub fn empty_pixels(&self) -> usize {
        self.spans.iter().filter(|s| s[0] > s[1]).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coded_depths_contain_the_true_stretch() {
        let mut checked = 0;
        for len in [1e-3f32, 0.7, 13.0, 443.4, 1e5] {
            for i in 0..=200 {
                for j in i..=200 {
                    let (t0, t1) = (len * i as f32 / 200.0, len * j as f32 / 200.0);
                    let bounds = DepthBounds {
                        width: 1,
                        height: 1,
                        spans: vec![encode(t0, t1, len)],
                    };
                    let s = bounds.span(0, 0, len);
                    if t0 < t1 {
                        assert!(s.t0 <= t0 && s.t1 >= t1, "{t0}..{t1} of {len}: {s:?}");
                        // Outward by at most three codes.
                        assert!(t0 - s.t0 <= 3.0 * len / DEPTH_CODES, "{t0} {s:?}");
                        assert!(s.t1 - t1 <= 3.0 * len / DEPTH_CODES, "{t1} {s:?}");
                        assert!(s.t1 <= len);
                    } else {
                        assert!(s.t0 > s.t1, "an empty stretch stays empty: {s:?}");
                    }
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 5 * 201 * 202 / 2);
        assert_eq!(encode(f32::INFINITY, f32::NEG_INFINITY, 10.0), MISSED);
        assert_eq!(encode(1.0, 2.0, f32::NAN), MISSED);
    }
}
