//! Clipping: a crop box and up to six arbitrary planes that cut into the volume.
//!
//! Clipping restricts each ray's stretch (its span) and never moves a sample: the ray keeps
//! its entry into the volume's box as t = 0 and its sample lattice, and only the samples
//! whose positions lie inside the kept region are taken. The kept region is convex (the
//! intersection of half-spaces), so each ray keeps one interval. Skipping structures and
//! PARC's depth bounds only narrow that interval further, so they stay lossless.
//!
//! A plane `[nx, ny, nz, d]` keeps the points `p` with `n·p + d ≥ 0` (OpenGL's
//! `glClipPlane` convention), in the scene's world frame (that of `camera.eye`: the grid
//! axes in physical units). A crop box keeps `x0 ≤ x ≤ x1` and so on, in world units or in
//! grid indices.
//!
//! Clips that do not cut the volume's box (the whole box on their kept side, or a crop
//! face at or beyond the box's face) are dropped when the renderer resolves them, so a crop
//! equal to the box renders bit-identically to none.
//!
//! Cut faces: with `cut_faces` on, the samples of a ray whose distance to the face it
//! entered through is under `cut_face_width` voxels are shaded with that face's outward
//! normal instead of the data's gradient (VTK leaves them lit by the gradient, which on a
//! cut through homogeneous material is noise). Only the entry face counts (the exit face
//! is behind what the ray shows); gradient opacity still reads the data's gradient (it is
//! classification, not shading).

use glam::{DVec3, Vec3A};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::volume::Grid;

/// The most clipping planes a scene may hold (VTK's and OpenGL's limit).
pub const MAX_PLANES: usize = 6;

/// The most half-spaces a resolved clip holds: six crop faces and six planes.
pub const MAX_HALF_SPACES: usize = 6 + MAX_PLANES;

/// Which coordinates a crop box is given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CropSpace {
    /// The scene's world frame (physical units, that of `camera.eye`).
    #[default]
    World,
    /// Continuous grid indices: 0 is the first grid point, `dims − 1` the last.
    Index,
}

/// The scene's `render.clip.crop`: an axis-aligned box to keep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CropSpec {
    /// `world` (default) or `index`.
    #[serde(default)]
    pub space: CropSpace,
    /// `[x0, x1, y0, y1, z0, z1]`, each low bound below its high one (VTK's cropping planes).
    pub bounds: [f64; 6],
}

/// The scene's `render.clip`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClipSpec {
    /// A box to keep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crop: Option<CropSpec>,
    /// Up to six planes `[nx, ny, nz, d]`, each keeping `n·p + d ≥ 0` (world frame).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub planes: Vec<[f64; 4]>,
    /// Shade the samples next to a cut face with its normal (composite mode).
    pub cut_faces: bool,
    /// How far from a cut face its normal shades, in voxels (the smallest spacing).
    pub cut_face_width: f64,
}

impl Default for ClipSpec {
    fn default() -> Self {
        ClipSpec {
            crop: None,
            planes: Vec::new(),
            cut_faces: false,
            cut_face_width: 1.0,
        }
    }
}

impl ClipSpec {
    /// Checks the values the schema cannot: finite numbers, ordered bounds, non-zero
    /// normals, at most [`MAX_PLANES`] planes, a positive cut-face width.
    pub fn validate(&self) -> Result<()> {
        if let Some(crop) = &self.crop {
            let b = crop.bounds;
            if b.iter().any(|v| !v.is_finite()) {
                return Err(Error::invalid(
                    "render.clip.crop.bounds",
                    format!("must be finite, got {b:?}"),
                ));
            }
            for (axis, name) in ["x", "y", "z"].iter().enumerate() {
                let (lo, hi) = (b[2 * axis], b[2 * axis + 1]);
                if !(lo < hi) {
                    return Err(Error::invalid(
                        "render.clip.crop.bounds",
                        format!("{name}0 = {lo} must be below {name}1 = {hi} (the order is x0, x1, y0, y1, z0, z1)"),
                    ));
                }
            }
        }
        if self.planes.len() > MAX_PLANES {
            return Err(Error::invalid(
                "render.clip.planes",
                format!(
                    "holds {} planes; at most {MAX_PLANES} are supported",
                    self.planes.len()
                ),
            ));
        }
        for (i, p) in self.planes.iter().enumerate() {
            if p.iter().any(|v| !v.is_finite()) {
                return Err(Error::invalid(
                    format!("render.clip.planes[{i}]"),
                    format!("must be finite, got {p:?}"),
                ));
            }
            if DVec3::new(p[0], p[1], p[2]).length() < 1e-12 {
                return Err(Error::invalid(
                    format!("render.clip.planes[{i}]"),
                    "the normal (the first three numbers) is zero",
                ));
            }
        }
        if !(self.cut_face_width.is_finite() && self.cut_face_width > 0.0) {
            return Err(Error::invalid(
                "render.clip.cut_face_width",
                format!("must be positive, got {}", self.cut_face_width),
            ));
        }
        Ok(())
    }

    /// Resolves the clip against `grid`: unit-normal half-spaces relative to the box's low
    /// corner, without those that do not cut the box. `None` when nothing cuts.
    pub fn resolve(&self, grid: &Grid) -> Option<Clip> {
        let (lo, hi) = grid.bounds();
        let extent = hi - lo;
        let spacing = DVec3::from(grid.spacing);
        let mut planes = [HalfSpace::default(); MAX_HALF_SPACES];
        let mut count = 0;
        let mut push = |h: HalfSpace| {
            planes[count] = h;
            count += 1;
        };
        if let Some(crop) = &self.crop {
            let b = crop.bounds;
            for axis in 0..3 {
                let (mut c0, mut c1) = (b[2 * axis], b[2 * axis + 1]);
                if crop.space == CropSpace::Index {
                    c0 *= spacing[axis];
                    c1 *= spacing[axis];
                } else {
                    c0 -= lo[axis];
                    c1 -= lo[axis];
                }
                let mut e = DVec3::ZERO;
                e[axis] = 1.0;
                // Faces at or beyond the box's own cut nothing.
                if c0 > 0.0 {
                    push(HalfSpace {
                        normal: e,
                        offset: -c0,
                    });
                }
                if c1 < extent[axis] {
                    push(HalfSpace {
                        normal: -e,
                        offset: c1,
                    });
                }
            }
        }
        for p in &self.planes {
            let n = DVec3::new(p[0], p[1], p[2]);
            let len = n.length();
            // n·(lo + x) + d ≥ 0, normalised: n̂·x + (d + n·lo)/|n| ≥ 0.
            let h = HalfSpace {
                normal: n / len,
                offset: (p[3] + n.dot(lo)) / len,
            };
            let corners_kept = (0..8).all(|i| {
                let c = DVec3::new(
                    if i & 1 == 0 { 0.0 } else { extent.x },
                    if i & 2 == 0 { 0.0 } else { extent.y },
                    if i & 4 == 0 { 0.0 } else { extent.z },
                );
                h.distance(c) >= 0.0
            });
            if !corners_kept {
                push(h);
            }
        }
        if count == 0 {
            return None;
        }
        Some(Clip {
            planes,
            count,
            cut_face_width: self
                .cut_faces
                .then(|| self.cut_face_width * grid.voxel_length()),
        })
    }
}

/// One kept half-space `normal·x + offset ≥ 0`, `x` relative to the volume box's low
/// corner, `normal` of unit length.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct HalfSpace {
    /// Unit normal, pointing into the kept side.
    pub normal: DVec3,
    /// Signed distance of the box's low corner from the plane.
    pub offset: f64,
}

impl HalfSpace {
    /// Signed distance of `x` (relative to the low corner) from the plane, positive inside.
    #[inline]
    pub fn distance(&self, x: DVec3) -> f64 {
        self.normal.dot(x) + self.offset
    }
}

/// What a ray keeps of its stretch under a [`Clip`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClippedSpan {
    /// The kept stretch, world distance from the ray's entry into the volume box.
    pub t0: f64,
    /// Its end.
    pub t1: f64,
    /// When the ray entered the kept region through a cut face and cut faces are shaded:
    /// the face's outward normal (towards the ray's origin side) and the distance along the
    /// ray up to which samples take it as their normal.
    pub cut_face: Option<(Vec3A, f32)>,
}

/// A scene's clip resolved against its volume (see the module documentation); fixed-size,
/// so a frame's rays carry it by value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clip {
    /// The half-spaces that cut the box (crop faces first, then the planes): the first
    /// `count` entries.
    planes: [HalfSpace; MAX_HALF_SPACES],
    count: usize,
    /// Cut-face shading's reach in world units (perpendicular to the face), when on.
    pub cut_face_width: Option<f64>,
}

impl Clip {
    /// A clip keeping the intersection of `planes` (at most [`MAX_HALF_SPACES`]).
    pub fn new(planes: &[HalfSpace], cut_face_width: Option<f64>) -> Clip {
        let mut all = [HalfSpace::default(); MAX_HALF_SPACES];
        all[..planes.len()].copy_from_slice(planes);
        Clip {
            planes: all,
            count: planes.len(),
            cut_face_width,
        }
    }

    /// The half-spaces that cut the box.
    pub fn planes(&self) -> &[HalfSpace] {
        &self.planes[..self.count]
    }

    /// Clips the stretch `[0, length]` of the ray from `entry` (relative to the low corner)
    /// along unit `direction`; `None` when nothing of it is kept.
    #[inline]
    pub fn span(&self, entry: DVec3, direction: DVec3, length: f64) -> Option<ClippedSpan> {
        let (mut t0, mut t1) = (0.0f64, length);
        let mut entered: Option<usize> = None;
        for (i, h) in self.planes().iter().enumerate() {
            let along = h.normal.dot(direction);
            let dist = h.distance(entry);
            if along == 0.0 {
                if dist < 0.0 {
                    return None;
                }
                continue;
            }
            // The ray crosses the plane at t = −dist / along.
            let t = -dist / along;
            if along > 0.0 {
                if t > t0 {
                    t0 = t;
                    entered = Some(i);
                }
            } else if t < t1 {
                t1 = t;
            }
        }
        if !(t1 > t0) {
            return None;
        }
        let cut_face = match (self.cut_face_width, entered) {
            (Some(width), Some(i)) => {
                let h = &self.planes[i];
                let reach = width / h.normal.dot(direction);
                Some(((-h.normal).as_vec3a(), (t0 + reach) as f32))
            }
            _ => None,
        };
        Some(ClippedSpan { t0, t1, cut_face })
    }
}

/// The gradient a sample at distance `t` shades with: the data's `gradient`, or within a
/// ray's `cut_face` reach one along the face's inward normal (the shader's normal is −∇f,
/// so the face's outward normal), long enough (10^18) never to count as vanishing.
#[inline(always)]
pub fn shading_gradient(cut_face: Option<(Vec3A, f32)>, t: f32, gradient: Vec3A) -> Vec3A {
    match cut_face {
        Some((outward, until)) if t < until => -outward * 1e18,
        _ => gradient,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid::new([11, 21, 31], [1.0, 0.5, 2.0], [-3.0, 1.0, 2.0]).unwrap()
    }

    #[test]
    fn a_crop_equal_to_or_beyond_the_box_resolves_to_nothing() {
        let g = grid();
        let whole = ClipSpec {
            crop: Some(CropSpec {
                space: CropSpace::Index,
                bounds: [0.0, 10.0, 0.0, 20.0, -5.0, 40.0],
            }),
            ..ClipSpec::default()
        };
        assert_eq!(whole.resolve(&g), None);
        let world = ClipSpec {
            crop: Some(CropSpec {
                space: CropSpace::World,
                bounds: [-3.0, 7.0, 1.0, 11.0, 2.0, 62.0],
            }),
            ..ClipSpec::default()
        };
        assert_eq!(world.resolve(&g), None);
        // A plane with the whole box on its kept side cuts nothing either.
        let plane = ClipSpec {
            planes: vec![[1.0, 0.0, 0.0, 3.0]],
            ..ClipSpec::default()
        };
        assert_eq!(plane.resolve(&g), None);
    }

    #[test]
    fn index_and_world_crops_agree() {
        let g = grid();
        let index = ClipSpec {
            crop: Some(CropSpec {
                space: CropSpace::Index,
                bounds: [2.0, 8.0, 4.0, 20.0, 0.0, 10.0],
            }),
            ..ClipSpec::default()
        };
        let world = ClipSpec {
            crop: Some(CropSpec {
                space: CropSpace::World,
                bounds: [-1.0, 5.0, 3.0, 11.0, 2.0, 22.0],
            }),
            ..ClipSpec::default()
        };
        let (a, b) = (index.resolve(&g).unwrap(), world.resolve(&g).unwrap());
        assert_eq!(a.planes().len(), 4, "{a:?}");
        for (p, q) in a.planes().iter().zip(b.planes()) {
            assert_eq!(p.normal, q.normal);
            assert!((p.offset - q.offset).abs() < 1e-12, "{p:?} {q:?}");
        }
    }

    #[test]
    fn a_ray_keeps_the_stretch_inside_every_half_space() {
        let clip = Clip::new(
            &[
                HalfSpace {
                    normal: DVec3::X,
                    offset: -2.0,
                },
                HalfSpace {
                    normal: -DVec3::X,
                    offset: 5.0,
                },
            ],
            Some(0.5),
        );
        let s = clip.span(DVec3::ZERO, DVec3::X, 10.0).unwrap();
        assert_eq!((s.t0, s.t1), (2.0, 5.0));
        let (n, until) = s.cut_face.unwrap();
        assert_eq!(n, -Vec3A::X);
        assert_eq!(until, 2.5);
        // At 60° to the face the reach along the ray doubles.
        let d = DVec3::new(0.5, 0.75f64.sqrt(), 0.0);
        let s = clip.span(DVec3::ZERO, d, 20.0).unwrap();
        assert!((s.t0 - 4.0).abs() < 1e-12 && (s.t1 - 10.0).abs() < 1e-12);
        assert!((s.cut_face.unwrap().1 - 5.0).abs() < 1e-6);
        // Entering through the box's own face: no cut face.
        let inside = clip
            .span(DVec3::new(3.0, 0.0, 0.0), DVec3::X, 10.0)
            .unwrap();
        assert_eq!((inside.t0, inside.t1, inside.cut_face), (0.0, 2.0, None));
        // Parallel to a plane, outside it: nothing kept.
        assert_eq!(clip.span(DVec3::new(1.0, 0.0, 0.0), DVec3::Y, 10.0), None);
        // Wholly beyond a plane.
        assert_eq!(clip.span(DVec3::new(6.0, 0.0, 0.0), DVec3::X, 10.0), None);
    }

    #[test]
    fn bad_clips_are_errors_naming_their_key() {
        let bad = |c: ClipSpec, key: &str| {
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains(key), "{e}");
        };
        bad(
            ClipSpec {
                crop: Some(CropSpec {
                    space: CropSpace::World,
                    bounds: [0.0, 1.0, 2.0, 1.0, 0.0, 1.0],
                }),
                ..ClipSpec::default()
            },
            "y0 = 2 must be below y1 = 1",
        );
        bad(
            ClipSpec {
                planes: vec![[0.0, 0.0, 0.0, 1.0]],
                ..ClipSpec::default()
            },
            "render.clip.planes[0]",
        );
        bad(
            ClipSpec {
                planes: vec![[1.0, 0.0, 0.0, 0.0]; 7],
                ..ClipSpec::default()
            },
            "at most 6",
        );
        bad(
            ClipSpec {
                planes: vec![[1.0, f64::NAN, 0.0, 0.0]],
                ..ClipSpec::default()
            },
            "finite",
        );
        bad(
            ClipSpec {
                cut_face_width: 0.0,
                ..ClipSpec::default()
            },
            "render.clip.cut_face_width",
        );
    }
}
