//! Scene validation: every rule the schema's types cannot express, each error naming its key.

use super::{Mode, Scene};
use crate::error::{Error, Result};
use crate::sample::Interpolation;
use crate::shade::LightKind;
use crate::synthetic::Generator;
use crate::transfer::Classification;
use crate::volume::VoxelType;

impl Scene {
    /// Checks every value the schema cannot: ranges, required combinations, names.
    pub fn validate(&self) -> Result<()> {
        let r = &self.render;
        crate::label::validate_scene(self)?;
        crate::channel::validate_scene(self)?;
        crate::transfer::two_d::validate_scene(self)?;
        if let Some(clip) = &r.clip {
            clip.validate()?;
        }
        if !(r.step.is_finite() && r.step > 0.0) {
            return Err(Error::invalid(
                "render.step",
                format!("must be positive, got {}", r.step),
            ));
        }
        if r.step < 1e-3 {
            return Err(Error::invalid(
                "render.step",
                format!(
                    "{} voxels is below the smallest supported step (0.001)",
                    r.step
                ),
            ));
        }
        if !(r.early_termination > 0.0 && r.early_termination <= 1.0) {
            return Err(Error::invalid(
                "render.early_termination",
                format!("must be in (0, 1] (1 = off), got {}", r.early_termination),
            ));
        }
        if !(r.roulette_threshold > 0.0 && r.roulette_threshold < 1.0) {
            return Err(Error::invalid(
                "render.roulette_threshold",
                format!("must be in (0, 1), got {}", r.roulette_threshold),
            ));
        }
        if !(r.roulette_survival > 0.0 && r.roulette_survival <= 1.0) {
            return Err(Error::invalid(
                "render.roulette_survival",
                format!("must be in (0, 1], got {}", r.roulette_survival),
            ));
        }
        for (key, v) in [
            ("presence_threshold", r.presence_threshold),
            ("homogeneity_threshold", r.homogeneity_threshold),
            ("beta_threshold", r.beta_threshold),
        ] {
            if !(0.0..1.0).contains(&v) {
                return Err(Error::invalid(
                    format!("render.{key}"),
                    format!("must be in [0, 1) (0 = lossless), got {v}"),
                ));
            }
        }
        if r.mode == Mode::Isosurface {
            match r.iso_value {
                None => {
                    return Err(Error::invalid(
                        "render.iso_value",
                        "is required in isosurface mode",
                    ))
                }
                Some(v) if !v.is_finite() => {
                    return Err(Error::invalid("render.iso_value", "must be finite"))
                }
                _ => {}
            }
        }
        if r.classification == Classification::Pre && r.interpolation == Interpolation::Tricubic {
            return Err(Error::invalid(
                "render.classification",
                "pre-classification interpolates classified colours; the prefiltered B-spline ('tricubic') would need a prefiltered colour volume — use catmull-rom or bspline",
            ));
        }
        let s = &r.shading;
        for (k, v) in [
            ("ambient", s.ambient),
            ("diffuse", s.diffuse),
            ("specular", s.specular),
            ("shininess", s.shininess),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(
                    format!("render.shading.{k}"),
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        if s.light == LightKind::Directional {
            match s.light_direction {
                Some(d) if d.iter().all(|x| x.is_finite()) && d.iter().any(|&x| x != 0.0) => {}
                _ => {
                    return Err(Error::invalid(
                        "render.shading.light_direction",
                        "a directional light needs a finite, non-zero direction",
                    ))
                }
            }
        }
        let im = &self.image;
        if im.width == 0 || im.height == 0 {
            return Err(Error::invalid(
                "image",
                format!(
                    "width and height must be positive, got {}×{}",
                    im.width, im.height
                ),
            ));
        }
        if (im.width as u64) * (im.height as u64) > 1 << 28 {
            return Err(Error::invalid(
                "image",
                format!(
                    "{}×{} is more pixels than voxcast renders at once (2^28)",
                    im.width, im.height
                ),
            ));
        }
        if im.background.iter().any(|c| !(0.0..=1.0).contains(c)) {
            return Err(Error::invalid(
                "image.background",
                format!("components must be in [0, 1], got {:?}", im.background),
            ));
        }
        let c = &self.camera;
        if !(c.distance_factor.is_finite() && c.distance_factor > 0.0) {
            return Err(Error::invalid(
                "camera.distance_factor",
                format!("must be positive, got {}", c.distance_factor),
            ));
        }
        if !(c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0) {
            return Err(Error::invalid(
                "camera.fov_y_deg",
                format!("must be in (0, 180), got {}", c.fov_y_deg),
            ));
        }
        if c.direction.iter().all(|&x| x == 0.0) || c.direction.iter().any(|x| !x.is_finite()) {
            return Err(Error::invalid(
                "camera.direction",
                "must be finite and non-zero",
            ));
        }
        if c.up.iter().all(|&x| x == 0.0) || c.up.iter().any(|x| !x.is_finite()) {
            return Err(Error::invalid(
                "camera.up",
                format!(
                    "must be finite and non-zero (the image's up direction), got {:?}",
                    c.up
                ),
            ));
        }
        for (key, point) in [("camera.eye", c.eye), ("camera.target", c.target)] {
            if let Some(p) = point {
                if p.iter().any(|x| !x.is_finite()) {
                    return Err(Error::invalid(key, format!("must be finite, got {p:?}")));
                }
            }
        }
        if c.eye.is_none() && c.view.is_none() {
            let (d, u) = (glam::DVec3::from(c.direction), glam::DVec3::from(c.up));
            if d.normalize().cross(u.normalize()).length() < 1e-9 {
                return Err(Error::invalid(
                    "camera.up",
                    format!(
                        "{:?} is parallel to camera.direction {:?}: the orbit needs an up that is not the view direction",
                        c.up, c.direction
                    ),
                ));
            }
        }
        if !(c.azimuth.is_finite() && c.elevation.is_finite()) {
            return Err(Error::invalid(
                "camera",
                "azimuth and elevation must be finite",
            ));
        }
        self.render_transfer_function()?;
        let v = &self.volume;
        if v.source.is_empty() {
            return Err(Error::invalid(
                "volume.source",
                "is empty: name a generator or a file",
            ));
        }
        if let Some(sp) = v.spacing {
            if sp.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
                return Err(Error::invalid(
                    "volume.spacing",
                    format!("must be positive, got {sp:?}"),
                ));
            }
        }
        if v.fetch.is_none() && Generator::from_name(&v.source).is_some() {
            if let Some(size) = v.size {
                if size.iter().any(|&n| n < 2) {
                    return Err(Error::invalid(
                        "volume.size",
                        format!("needs at least 2 points per axis, got {size:?}"),
                    ));
                }
            }
            if let Some(d) = &v.dtype {
                match VoxelType::from_numpy_name(d) {
                    Some(VoxelType::F32 | VoxelType::U8 | VoxelType::U16) => {}
                    _ => {
                        return Err(Error::invalid(
                            "volume.dtype",
                            format!("synthetic volumes are float32, uint8 or uint16, not '{d}'"),
                        ))
                    }
                }
            }
        }
        Ok(())
    }
}
