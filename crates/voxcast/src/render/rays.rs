//! The rays of a frame: each pixel's camera ray clipped to the volume's box and carried into
//! index space, with what stays fixed over the frame (the image plane, the box, the spacing)
//! worked out once.

use glam::DVec3;

use super::Renderer;
use crate::camera::{intersect_box, CameraRays, Ray};
use crate::clip::Clip;
use crate::integrate::RayInput;
use crate::interval::{IndexRay, Interval};

/// A frame's per-pixel [`RayInput`]s: every ray meets the same box, in the same grid.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PixelRays {
    camera: CameraRays,
    /// The grid's first point (the box's low corner) in world space.
    lo: DVec3,
    /// The box's extent, last grid point minus first.
    extent: DVec3,
    /// Index units per world unit, per axis.
    inv_spacing: DVec3,
    /// Per-pixel sample offsets, or the fixed 0.5.
    jitter: bool,
    /// The scene's seed, from which the jitter and each ray's random stream are drawn.
    seed: u64,
    /// The scene's clip, when any of it cuts the box.
    clip: Option<Clip>,
    /// A portion's box, relative to the low corner (world units), when the renderer draws
    /// only part of the volume; the rays, their entry and their lattice stay the whole's.
    owned: Option<(DVec3, DVec3)>,
    /// The whole-grid index of the renderer's first grid point (zero for the whole volume).
    offset: DVec3,
}

impl PixelRays {
    /// The rays of `renderer`'s current view.
    pub(crate) fn new(renderer: &Renderer) -> PixelRays {
        let grid = renderer.camera_volume().grid();
        let (lo, hi) = grid.bounds();
        let r = &renderer.scene.render;
        let spacing = DVec3::from(grid.spacing);
        // The whole box's own faces exactly (the far one as `hi − lo`), so that a ray leaves
        // the portion on the whole volume's far face at the very distance it leaves the
        // whole, and neighbouring portions' shared faces are the same planes.
        let owned = renderer.portion.as_ref().map(|p| {
            let [a, b] = p.owned().map(|i| DVec3::from(i.map(|n| n as f64)));
            let far = DVec3::from(grid.dims.map(|n| (n - 1) as f64));
            let face = |i: DVec3| DVec3::select(i.cmpeq(far), hi - lo, i * spacing);
            (face(a), face(b))
        });
        let offset = renderer
            .portion
            .as_ref()
            .map_or(DVec3::ZERO, |p| DVec3::from(p.offset().map(|n| n as f64)));
        PixelRays {
            owned,
            offset,
            camera: renderer.camera.rays(),
            lo,
            extent: hi - lo,
            inv_spacing: DVec3::from(grid.spacing).recip(),
            jitter: r.jitter,
            seed: r.seed,
            clip: r.clip.as_ref().and_then(|c| c.resolve(grid)),
        }
    }

    /// Pixel (x, y)'s ray input, and the world distance from the eye to its entry; `None`
    /// when the ray misses the volume.
    #[inline(always)]
    pub(crate) fn input(&self, x: u32, y: u32) -> Option<(RayInput, f64)> {
        let ray = self.camera.ray(x as f64 + 0.5, y as f64 + 0.5);
        // The slab test relative to the low corner, so the box is [0, extent].
        let from_lo = ray.origin - self.lo;
        let relative = Ray {
            origin: from_lo,
            direction: ray.direction,
        };
        let (t0, t1) = intersect_box(&relative, DVec3::ZERO, self.extent)?;
        let entry = from_lo + ray.direction * t0;
        let length = (t1 - t0) as f32;
        // Clipping narrows the span; the entry, the length and so the lattice stay.
        let (span, cut_face) = match &self.clip {
            None => (
                Interval {
                    t0: 0.0,
                    t1: length,
                },
                None,
            ),
            Some(clip) => {
                let kept = clip.span(entry, ray.direction, t1 - t0)?;
                let span = Interval {
                    t0: kept.t0 as f32,
                    t1: (kept.t1 as f32).min(length),
                };
                if !(span.t0 < span.t1) {
                    return None;
                }
                (span, kept.cut_face)
            }
        };
        let (span, portion_entry) = match self.owned {
            None => (span, 0.0),
            Some((a, b)) => {
                // Samples at the box's near face are its; at its far face, the next box's
                // (unless that is the whole volume's far face, which the lattice closes).
                let (p0, p1) = intersect_box(&relative, a, b)?;
                let (s0, s1) = ((p0 - t0) as f32, (p1 - t0) as f32);
                let s1 = if s1 < length { s1.next_down() } else { s1 };
                let kept = Interval {
                    t0: span.t0.max(s0),
                    t1: span.t1.min(s1),
                };
                if !(kept.t0 <= kept.t1) {
                    return None;
                }
                (kept, s0)
            }
        };
        let input = RayInput {
            ray: IndexRay {
                // The whole grid's f32 index, then the offset: an exact subtraction, so a portion's
                // positions round as the whole renderer's do.
                origin: (entry * self.inv_spacing).as_vec3a() - self.offset.as_vec3a(),
                direction: (ray.direction * self.inv_spacing).as_vec3a(),
            },
            length,
            span,
            cut_face,
            portion_entry,
            view: ray.direction.as_vec3a(),
            offset: super::sample_offset(self.jitter, self.seed, x, y),
            random: self.seed ^ ((x as u64) << 32 | y as u64).wrapping_mul(0xd1b5_4a32_d192_ed03),
        };
        Some((input, t0))
    }
}
