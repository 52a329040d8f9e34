//! Cameras: perspective and orthographic, placed by the scene's orbit form or eye/target/up,
//! producing one ray per pixel centre (row 0 at the top).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// How rays leave the camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Projection {
    /// Rays from the eye through the image plane.
    #[default]
    Perspective,
    /// Parallel rays; the view's half height is distance × tan(fov_y / 2), the perspective
    /// view's window at the focal plane.
    Orthographic,
}

/// A world-space ray: `origin + t·direction`, direction of unit length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: DVec3,
    /// Unit direction.
    pub direction: DVec3,
}

/// A placed camera for an image of `width` × `height` pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position (perspective) or centre of the view plane (orthographic).
    pub eye: DVec3,
    /// Unit view direction.
    pub forward: DVec3,
    /// Unit vector to the image's right.
    pub right: DVec3,
    /// Unit vector to the image's top (orthogonal to `forward`).
    pub up: DVec3,
    /// Projection kind.
    pub projection: Projection,
    /// Half the view height at unit distance (perspective) or in world units (orthographic).
    pub half_height: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Camera {
    /// A camera at `eye` looking at `target`, `up` orthogonalised against the view direction.
    /// `fov_y_deg` is the vertical field of view; for orthographic views the window's half
    /// height is |target − eye| · tan(fov_y / 2).
    pub fn look_at(
        eye: DVec3,
        target: DVec3,
        up: DVec3,
        projection: Projection,
        fov_y_deg: f64,
        width: u32,
        height: u32,
    ) -> Result<Camera> {
        let view = target - eye;
        let dist = view.length();
        if !(dist.is_finite() && dist > 0.0) {
            return Err(Error::invalid(
                "camera",
                "the eye and the target coincide (or are not finite)",
            ));
        }
        if !(fov_y_deg.is_finite() && fov_y_deg > 0.0 && fov_y_deg < 180.0) {
            return Err(Error::invalid(
                "camera.fov_y_deg",
                format!("must be in (0, 180), got {fov_y_deg}"),
            ));
        }
        if width == 0 || height == 0 {
            return Err(Error::invalid(
                "image",
                format!("width and height must be positive, got {width}×{height}"),
            ));
        }
        let forward = view / dist;
        let right = forward.cross(up);
        if !(right.length() > 1e-9 * up.length().max(1e-300)) || !right.is_finite() {
            return Err(Error::invalid(
                "camera.up",
                "is parallel to the view direction (or zero)",
            ));
        }
        let right = right.normalize();
        let up = right.cross(forward);
        let tan = (fov_y_deg.to_radians() / 2.0).tan();
        let half_height = match projection {
            Projection::Perspective => tan,
            Projection::Orthographic => dist * tan,
        };
        Ok(Camera {
            eye,
            forward,
            right,
            up,
            projection,
            half_height,
            width,
            height,
        })
    }

    /// The ray through image position (`x`, `y`) in pixels; (x + 0.5, y + 0.5) is the centre of
    /// pixel (x, y), y downwards.
    #[inline]
    pub fn ray(&self, x: f64, y: f64) -> Ray {
        self.rays().ray(x, y)
    }

    /// The per-frame constants of [`Camera::ray`], for generating many rays.
    pub fn rays(&self) -> CameraRays {
        let aspect = self.width as f64 / self.height as f64;
        let half_width = aspect * self.half_height;
        CameraRays {
            eye: self.eye,
            forward: self.forward,
            right: self.right,
            up: self.up,
            projection: self.projection,
            u_per_pixel: 2.0 * half_width / self.width as f64,
            half_width,
            v_per_pixel: 2.0 * self.half_height / self.height as f64,
            half_height: self.half_height,
        }
    }
}

/// A camera's rays with the image-plane mapping worked out once, so a ray costs multiplies and
/// one normalization rather than divisions by the image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraRays {
    eye: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    projection: Projection,
    /// Image-plane units per pixel across, and half the plane's width.
    u_per_pixel: f64,
    half_width: f64,
    /// Image-plane units per pixel down, and half the plane's height.
    v_per_pixel: f64,
    half_height: f64,
}

impl CameraRays {
    /// The ray through image position (`x`, `y`) in pixels, as [`Camera::ray`].
    #[inline]
    pub fn ray(&self, x: f64, y: f64) -> Ray {
        let u = x * self.u_per_pixel - self.half_width;
        let v = self.half_height - y * self.v_per_pixel;
        match self.projection {
            Projection::Perspective => Ray {
                origin: self.eye,
                direction: (self.forward + self.right * u + self.up * v).normalize(),
            },
            Projection::Orthographic => Ray {
                origin: self.eye + self.right * u + self.up * v,
                direction: self.forward,
            },
        }
    }
}

/// Rotates `direction` about `up` by `azimuth_deg`, then towards `up` by `elevation_deg` (the
/// orbit angles of the command line, as VTK's Azimuth/Elevation).
pub fn orbit(direction: DVec3, up: DVec3, azimuth_deg: f64, elevation_deg: f64) -> DVec3 {
    let rotate = |v: DVec3, axis: DVec3, deg: f64| {
        let (s, c) = deg.to_radians().sin_cos();
        let k = axis.normalize();
        v * c + k.cross(v) * s + k * k.dot(v) * (1.0 - c)
    };
    let d = rotate(direction, up, azimuth_deg);
    let right = up.cross(d);
    if right.length() < 1e-12 {
        return d;
    }
    rotate(d, right, -elevation_deg)
}

/// Where a ray meets an axis-aligned box: the entry and exit distances, `None` if it misses.
/// The entry is clamped to 0 for a ray starting inside.
#[inline]
pub fn intersect_box(ray: &Ray, lo: DVec3, hi: DVec3) -> Option<(f64, f64)> {
    let inv = ray.direction.recip();
    let t_a = (lo - ray.origin) * inv;
    let t_b = (hi - ray.origin) * inv;
    // NaN (0 · ∞ on a face) is dropped by min/max, which is the right answer for the slab.
    let t_near = t_a.min(t_b).max_element().max(0.0);
    let t_far = t_a.max(t_b).min_element();
    (t_far > t_near).then_some((t_near, t_far))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_pixel_looks_at_the_target_and_row_zero_is_up() {
        let cam = Camera::look_at(
            DVec3::new(0.0, 0.0, 10.0),
            DVec3::ZERO,
            DVec3::Y,
            Projection::Perspective,
            30.0,
            64,
            32,
        )
        .unwrap();
        let r = cam.ray(32.0, 16.0);
        assert!((r.direction - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
        let top = cam.ray(32.0, 0.0);
        assert!(top.direction.y > 0.0);
        // The top edge is fov/2 above the axis.
        assert!((top.direction.y.atan2(-top.direction.z).to_degrees() - 15.0).abs() < 1e-9);
        let left = cam.ray(0.0, 16.0);
        assert!(left.direction.x < 0.0);
    }

    #[test]
    fn orthographic_window_matches_the_perspective_focal_plane() {
        let ortho = Camera::look_at(
            DVec3::new(0.0, 0.0, 4.0),
            DVec3::ZERO,
            DVec3::Y,
            Projection::Orthographic,
            30.0,
            10,
            10,
        )
        .unwrap();
        let r = ortho.ray(5.0, 0.0);
        assert!((r.origin.y - 4.0 * 15f64.to_radians().tan()).abs() < 1e-12);
        assert_eq!(r.direction, DVec3::new(0.0, 0.0, -1.0));
    }

    #[test]
    fn bad_cameras_are_errors() {
        assert!(Camera::look_at(
            DVec3::Z,
            DVec3::ZERO,
            DVec3::Z,
            Projection::Perspective,
            30.0,
            8,
            8
        )
        .is_err());
        assert!(Camera::look_at(
            DVec3::Z,
            DVec3::Z,
            DVec3::Y,
            Projection::Perspective,
            30.0,
            8,
            8
        )
        .is_err());
        assert!(Camera::look_at(
            DVec3::Z,
            DVec3::ZERO,
            DVec3::Y,
            Projection::Perspective,
            30.0,
            0,
            8
        )
        .is_err());
    }

    #[test]
    fn box_intersection() {
        let ray = Ray {
            origin: DVec3::new(-5.0, 0.5, 0.5),
            direction: DVec3::X,
        };
        assert_eq!(
            intersect_box(&ray, DVec3::ZERO, DVec3::ONE),
            Some((5.0, 6.0))
        );
        let miss = Ray {
            origin: DVec3::new(-5.0, 2.0, 0.5),
            direction: DVec3::X,
        };
        assert_eq!(intersect_box(&miss, DVec3::ZERO, DVec3::ONE), None);
        let inside = Ray {
            origin: DVec3::splat(0.5),
            direction: DVec3::Y,
        };
        assert_eq!(
            intersect_box(&inside, DVec3::ZERO, DVec3::ONE),
            Some((0.0, 0.5))
        );
    }

    #[test]
    fn orbit_rotates_about_up() {
        let d = orbit(DVec3::X, DVec3::Z, 90.0, 0.0);
        assert!((d - DVec3::Y).length() < 1e-12);
        let e = orbit(DVec3::X, DVec3::Z, 0.0, 90.0);
        assert!((e - DVec3::Z).length() < 1e-12, "{e}");
    }
}
