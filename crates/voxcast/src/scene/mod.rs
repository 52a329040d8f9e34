//! The scene: one serializable value describing a rendering completely — volume, transfer
//! function, camera, light, image and render settings. The CLI, the Python package, the
//! viewer and the benchmarks all read and write this one value (schema:
//! `bench/scenes/SCHEMA.md`; voxcast's own keys are documented in `docs/scene.md`).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::camera::Projection;
use crate::error::{Error, Result};
use crate::sample::Interpolation;
use crate::shade::LightKind;
use crate::synthetic::Generator;
use crate::transfer::{preset, Classification, TfSpace, TransferFunction, PRESETS};
use crate::volume::{Volume, VoxelType};

mod acceleration;
mod automatic;
mod imported;
mod streaming;
mod validate;

pub use acceleration::Acceleration;
pub use automatic::{AutomaticScene, VolumeFacts};
pub use imported::ColormapSpec;
pub use streaming::{ByteSize, Lod};

/// A complete scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Where the voxels come from.
    pub volume: VolumeSpec,
    /// Classification (may be left out of a `labels`-mode scene, which draws no intensity).
    #[serde(default)]
    pub transfer_function: TransferFunctionSpec,
    /// The view.
    #[serde(default)]
    pub camera: CameraSpec,
    /// The output image.
    #[serde(default)]
    pub image: ImageSpec,
    /// How rays are integrated.
    #[serde(default)]
    pub render: RenderSpec,
    /// A label map drawn with colours per label (see [`crate::label`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub labels: Option<crate::label::LabelsSpec>,
    /// The channels of a multi-channel volume, each with its transfer function (see
    /// [`crate::channel`]); the scene's `transfer_function` is then left out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channels: Option<Vec<crate::channel::ChannelSpec>>,
    /// The directory relative file paths resolve against (the scene file's own).
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

/// The scene's `volume`: a synthetic generator or a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VolumeSpec {
    /// A generator name (`marschner-lobb`, `sphere`, `blob`, `box`, `ramp`) or a file path (relative
    /// to the scene file, or inside the fetched data set when `fetch` is given).
    pub source: String,
    /// Synthetic only: grid points per axis (x, y, z).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<[usize; 3]>,
    /// Synthetic only: float32 | uint8 | uint16.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dtype: Option<String>,
    /// A named real data set; `source` is then a file inside `$VOXCAST_DATA/<fetch>/`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fetch: Option<String>,
    /// Overrides the spacing read from the file (or the generator's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing: Option<[f64; 3]>,
    /// Overrides the world position of grid point (0, 0, 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f64; 3]>,
}

/// The scene's `transfer_function`: a preset, explicit points, or a preset with overrides.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransferFunctionSpec {
    /// A named preset (see [`PRESETS`]), or an entry of `preset_file`; explicit keys below
    /// replace its parts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// A 3D Slicer `presets.xml` (relative to the scene file) that `preset` names an entry of.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset_file: Option<String>,
    /// A ParaView colour map as the colour points (replaces `color`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colormap: Option<ColormapSpec>,
    /// `normalized` (positions in [0, 1] over min..max) or `data` (data units).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub space: Option<TfSpace>,
    /// (position, opacity) points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opacity: Option<Vec<(f64, f64)>>,
    /// (position, [r, g, b]) points, linear RGB in 0..1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub color: Option<Vec<(f64, [f64; 3])>>,
    /// The segment length (voxels) the opacities hold for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit_distance: Option<f64>,
    /// [Lev88] gradient-magnitude opacity modulation: (magnitude, factor) points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gradient_opacity: Option<Vec<(f64, f64)>>,
    /// Per-material colour and opacity under a material model (see [`crate::material::transfer`]);
    /// replaces `preset`, `opacity` and `color`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub materials: Option<crate::material::MaterialsSpec>,
    /// A 2D transfer function over (value, gradient magnitude) that classifies instead of
    /// the 1D one (see [`crate::transfer::two_d`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub two_d: Option<crate::transfer::TwoDSpec>,
}

impl TransferFunctionSpec {
    /// The transfer function this spec describes, validated (files relative to the current
    /// directory; [`Scene::resolve_transfer_function`] resolves them against the scene's).
    pub fn resolve(&self) -> Result<TransferFunction> {
        self.resolve_in(None)
    }

    /// The transfer function this spec describes, validated, with relative file keys
    /// resolved against `base_dir`.
    pub fn resolve_in(&self, base_dir: Option<&Path>) -> Result<TransferFunction> {
        if let Some(two_d) = &self.two_d {
            two_d.validate()?;
        }
        if let Some(m) = &self.materials {
            return self.resolve_materials(m);
        }
        let imported = self.imported_preset(base_dir)?;
        let mut tf = match (&self.preset, imported) {
            (_, Some(p)) => p.tf,
            (Some(name), None) => preset(name).ok_or_else(|| {
                let names: Vec<&str> = PRESETS.iter().map(|p| p.0).collect();
                Error::invalid(
                    "transfer_function.preset",
                    format!("unknown preset '{name}' (known: {})", names.join(", ")),
                )
            })?,
            // A 2D function needs no 1D one (unless a one-d primitive reads it: validate_scene).
            (None, None)
                if self.two_d.is_some() && self.opacity.is_none() && self.color.is_none() =>
            {
                TransferFunction {
                    space: TfSpace::Normalized,
                    opacity: vec![(0.0, 0.0)],
                    color: vec![(0.0, [1.0; 3])],
                    unit_distance: 1.0,
                    gradient_opacity: None,
                }
            }
            (None, None) => {
                let missing = |k: &str| {
                    Error::invalid(
                        format!("transfer_function.{k}"),
                        "is missing (give points or a preset)",
                    )
                };
                TransferFunction {
                    space: TfSpace::Normalized,
                    opacity: self.opacity.clone().ok_or_else(|| missing("opacity"))?,
                    color: match (&self.color, &self.colormap) {
                        (Some(c), _) => c.clone(),
                        (None, Some(_)) => Vec::new(), // filled from the colour map below
                        (None, None) => return Err(missing("color")),
                    },
                    unit_distance: 1.0,
                    gradient_opacity: None,
                }
            }
        };
        if let Some(s) = self.space {
            tf.space = s;
        }
        if let Some(o) = &self.opacity {
            tf.opacity = o.clone();
        }
        if let Some(c) = &self.color {
            tf.color = c.clone();
        }
        if let Some(u) = self.unit_distance {
            tf.unit_distance = u;
        }
        if self.gradient_opacity.is_some() {
            tf.gradient_opacity = self.gradient_opacity.clone();
        }
        if let Some(c) = &self.colormap {
            tf.color = self.colormap_points(c, &tf, base_dir)?;
        }
        tf.validate()?;
        Ok(tf)
    }
}

/// The scene's `camera`, in the orbit form (direction, distance) or explicit eye/target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSpec {
    /// perspective | orthographic.
    pub projection: Projection,
    /// Vertical field of view in degrees (orthographic: sets the window, see [`Projection`]).
    pub fov_y_deg: f64,
    /// From the volume's centre towards the eye, along the grid axes.
    pub direction: [f64; 3],
    /// Eye distance = factor × the diagonal of the volume's bounds.
    pub distance_factor: f64,
    /// The image's up direction, along the grid axes.
    pub up: [f64; 3],
    /// Explicit eye position in world units (replaces direction and distance_factor).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eye: Option<[f64; 3]>,
    /// Explicit target (default: the volume's centre).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<[f64; 3]>,
    /// Orbit: degrees about `up`, applied to `direction`.
    pub azimuth: f64,
    /// Orbit: degrees towards `up`, applied after the azimuth.
    pub elevation: f64,
    /// A named view in patient space (replaces `direction` and `up`): the camera sits on that
    /// side of the patient, using the volume's orientation (its direction matrix, LPS).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub view: Option<PatientView>,
}

/// Where the camera looks from, in the patient's frame (radiological naming).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PatientView {
    /// From the front (the patient's face towards the viewer), head up.
    Anterior,
    /// From the back, head up.
    Posterior,
    /// From the patient's left side, head up.
    Left,
    /// From the patient's right side, head up.
    Right,
    /// From above the head, anterior up.
    Superior,
    /// From below the feet, anterior up.
    Inferior,
}

impl PatientView {
    /// (from the centre towards the eye, image up), in LPS patient coordinates.
    pub fn lps(self) -> ([f64; 3], [f64; 3]) {
        const S: [f64; 3] = [0.0, 0.0, 1.0];
        const A: [f64; 3] = [0.0, -1.0, 0.0];
        match self {
            PatientView::Anterior => (A, S),
            PatientView::Posterior => ([0.0, 1.0, 0.0], S),
            PatientView::Left => ([1.0, 0.0, 0.0], S),
            PatientView::Right => ([-1.0, 0.0, 0.0], S),
            PatientView::Superior => (S, A),
            PatientView::Inferior => ([0.0, 0.0, -1.0], A),
        }
    }
}

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec {
            projection: Projection::Perspective,
            fov_y_deg: 30.0,
            direction: [1.0, -0.75, 0.55],
            distance_factor: 2.0,
            up: [0.0, 0.0, 1.0],
            eye: None,
            target: None,
            azimuth: 0.0,
            elevation: 0.0,
            view: None,
        }
    }
}

/// The scene's `image`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImageSpec {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Background colour (linear RGB 0..1), composited only when `composite_background`.
    pub background: [f64; 3],
    /// Composite over the background and write opaque RGB (else straight-alpha RGBA).
    pub composite_background: bool,
}

impl Default for ImageSpec {
    fn default() -> Self {
        ImageSpec {
            width: 512,
            height: 512,
            background: [0.0; 3],
            composite_background: false,
        }
    }
}

/// How samples along a ray become a pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Emission–absorption compositing (eqs. 3–5).
    #[default]
    Composite,
    /// Maximum intensity projection.
    Mip,
    /// Minimum intensity projection.
    Minip,
    /// Mean value along the ray (X-ray-like).
    Average,
    /// Crossings of `iso_value`, refined and shaded.
    Isosurface,
}

/// The compositing order of `composite` mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Compositing {
    /// Eq. 4; allows early ray termination.
    #[default]
    FrontToBack,
    /// Eq. 5; never terminates early.
    BackToFront,
}

/// Which processor renders the scene (scene key `render.backend`, flag `--backend`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Backend {
    /// The CPU ray caster (the reference).
    #[default]
    Cpu,
    /// The GPU ray caster (wgpu compute shaders); an error when no adapter is found.
    Gpu,
    /// The GPU when an adapter is found, else the CPU (with a warning).
    Auto,
}

impl Backend {
    /// The scene-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Cpu => "cpu",
            Backend::Gpu => "gpu",
            Backend::Auto => "auto",
        }
    }
}

/// How an isosurface crossing is refined between two samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Refinement {
    /// Interval halving (robust; 12 steps).
    Bisection,
    /// Regula falsi on the bracketing interval (fast convergence on smooth fields).
    #[default]
    Secant,
}

/// The scene's `render.shading`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShadingSpec {
    /// Shade samples with Blinn-Phong.
    pub enabled: bool,
    /// Ambient coefficient.
    pub ambient: f64,
    /// Diffuse coefficient.
    pub diffuse: f64,
    /// Specular coefficient.
    pub specular: f64,
    /// Specular exponent.
    pub shininess: f64,
    /// headlight | directional.
    pub light: LightKind,
    /// Directional light: from the volume towards the light, along the grid axes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub light_direction: Option<[f64; 3]>,
}

impl Default for ShadingSpec {
    fn default() -> Self {
        ShadingSpec {
            enabled: false,
            ambient: 0.2,
            diffuse: 0.7,
            specular: 0.3,
            shininess: 10.0,
            light: LightKind::Headlight,
            light_direction: None,
        }
    }
}

/// The scene's `render`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSpec {
    /// composite | mip | minip | average | isosurface.
    pub mode: Mode,
    /// Sample distance along the ray, in voxels (the smallest spacing).
    pub step: f64,
    /// Reconstruction filter.
    pub interpolation: Interpolation,
    /// Isosurface value, in the transfer function's space.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iso_value: Option<f64>,
    /// Shading.
    pub shading: ShadingSpec,
    /// post | pre | preintegrated.
    pub classification: Classification,
    /// front-to-back | back-to-front.
    pub compositing: Compositing,
    /// cpu | gpu | auto: which processor renders (the image is the same up to rounding).
    pub backend: Backend,
    /// Early ray termination once accumulated opacity reaches this (1 = off).
    pub early_termination: f64,
    /// Jitter each ray's first sample (per pixel, deterministic for a seed).
    pub jitter: bool,
    /// The jitter seed.
    pub seed: u64,
    /// Isosurface refinement between samples.
    pub refinement: Refinement,
    /// Which acceleration techniques are on (`"default"`, `"none"`, or a list).
    pub acceleration: Acceleration,
    /// Russian roulette (`rr`): once accumulated opacity passes this, rays play roulette.
    pub roulette_threshold: f64,
    /// Russian roulette: the probability a ray survives each roulette (its later light is
    /// divided by it, so the expected image is unchanged).
    pub roulette_survival: f64,
    /// Presence acceleration (`presence`): pyramid cells whose largest opacity (per
    /// `unit_distance`) is below this are crossed with one coarse sample (0 = never).
    pub presence_threshold: f64,
    /// Homogeneity acceleration (`homogeneity`): pyramid cells whose classified RGBα range
    /// (largest channel's max − min) is below this are crossed with one coarse sample.
    pub homogeneity_threshold: f64,
    /// β-acceleration (`beta`): once a ray's transmittance falls below this it samples mean
    /// level 1 at twice the step, one level coarser at each further halving (0 = never).
    pub beta_threshold: f64,
    /// Clipping: a crop box and planes (see [`crate::clip`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clip: Option<crate::clip::ClipSpec>,
    /// Bytes a store's bricks may take ("2GiB"; absent: three quarters of the RAM).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub memory_budget: Option<ByteSize>,
    /// Level of detail of a multiscale store: a level (0 = finest) or `auto`, per brick.
    #[serde(skip_serializing_if = "Lod::is_finest")]
    pub lod: Lod,
}

impl Default for RenderSpec {
    fn default() -> Self {
        RenderSpec {
            mode: Mode::Composite,
            step: 0.5,
            interpolation: Interpolation::Trilinear,
            iso_value: None,
            shading: ShadingSpec::default(),
            classification: Classification::Post,
            compositing: Compositing::FrontToBack,
            backend: Backend::Cpu,
            early_termination: 0.99,
            jitter: false,
            seed: 0,
            refinement: Refinement::Secant,
            acceleration: Acceleration::DEFAULT,
            roulette_threshold: 0.9,
            roulette_survival: 0.5,
            presence_threshold: 0.01,
            homogeneity_threshold: 0.01,
            beta_threshold: 0.1,
            clip: None,
            memory_budget: None,
            lod: Lod::Level(0),
        }
    }
}

impl Scene {
    /// Parses a scene from JSON; errors give the key path (`render.mode: unknown variant …`).
    pub fn from_json(text: &str, origin: &Path) -> Result<Scene> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let mut scene: Scene = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            let message = if path == "." {
                inner.to_string()
            } else {
                format!("{path}: {inner}")
            };
            Error::Scene {
                path: origin.to_path_buf(),
                message,
            }
        })?;
        scene.base_dir = origin.parent().map(Path::to_path_buf);
        scene
            .apply_file_preset_lighting(text)
            .map_err(|e| Error::Scene {
                path: origin.to_path_buf(),
                message: e.to_string(),
            })?;
        scene.validate().map_err(|e| Error::Scene {
            path: origin.to_path_buf(),
            message: e.to_string(),
        })?;
        Ok(scene)
    }

    /// Reads and parses a scene file.
    pub fn load(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Scene::from_json(&text, path)
    }

    /// The scene as pretty JSON (the same schema it was read from).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a scene always serializes")
    }

    /// The built-in demo: Marschner–Lobb 128³, two thin shells of its signal, shaded.
    pub fn demo() -> Scene {
        let mut s = Scene {
            volume: VolumeSpec {
                source: "marschner-lobb".into(),
                size: Some([128; 3]),
                dtype: Some("float32".into()),
                fetch: None,
                spacing: None,
                origin: None,
            },
            transfer_function: TransferFunctionSpec {
                preset: None,
                space: Some(TfSpace::Normalized),
                opacity: Some(vec![
                    (0.0, 0.0),
                    (0.44, 0.0),
                    (0.5, 0.7),
                    (0.56, 0.0),
                    (0.78, 0.0),
                    (0.84, 0.5),
                    (0.9, 0.0),
                ]),
                color: Some(vec![
                    (0.0, [0.1, 0.3, 1.0]),
                    (0.44, [0.2, 0.45, 1.0]),
                    (0.5, [1.0, 0.95, 0.8]),
                    (0.56, [1.0, 0.6, 0.2]),
                    (0.84, [0.9, 0.25, 0.1]),
                    (1.0, [0.7, 0.05, 0.05]),
                ]),
                unit_distance: Some(1.0),
                gradient_opacity: None,
                materials: None,
                preset_file: None,
                colormap: None,
                two_d: None,
            },
            camera: CameraSpec {
                distance_factor: 1.9,
                ..Default::default()
            },
            image: ImageSpec {
                background: [0.02, 0.02, 0.05],
                composite_background: true,
                ..Default::default()
            },
            render: RenderSpec::default(),
            labels: None,
            channels: None,
            base_dir: None,
        };
        s.render.shading = ShadingSpec {
            enabled: true,
            ambient: 0.25,
            diffuse: 0.7,
            specular: 0.4,
            shininess: 24.0,
            ..Default::default()
        };
        s
    }

    /// Where the volume's file is: inside the data directory for `fetch`, else relative to
    /// the scene file. `None` for a synthetic source.
    pub fn volume_path(&self) -> Option<PathBuf> {
        let v = &self.volume;
        if let Some(name) = &v.fetch {
            return Some(data_dir().join(name).join(&v.source));
        }
        if Generator::from_name(&v.source).is_some() {
            return None;
        }
        let p = PathBuf::from(&v.source);
        Some(match (&self.base_dir, p.is_absolute()) {
            (Some(dir), false) => dir.join(p),
            _ => p,
        })
    }

    /// Builds or reads the volume: generators here, files through `read_file` (the file
    /// formats live in the `voxcast-io` crate). Applies the `spacing` override.
    pub fn load_volume(&self, read_file: &dyn Fn(&Path) -> Result<Volume>) -> Result<Volume> {
        let v = &self.volume;
        let volume = match self.volume_path() {
            None => {
                let generator = Generator::from_name(&v.source)
                    .expect("volume_path is None only for generators");
                let dtype = match &v.dtype {
                    None => VoxelType::F32,
                    Some(d) => VoxelType::from_numpy_name(d).ok_or_else(|| {
                        Error::invalid("volume.dtype", format!("unknown type '{d}'"))
                    })?,
                };
                generator.generate(v.size.unwrap_or([41, 41, 41]), dtype)?
            }
            Some(path) => {
                if !path.exists() {
                    let hint = match &v.fetch {
                        Some(name) => format!(" (data set '{name}': run `scripts/fetch-data {name}`, or set VOXCAST_DATA)"),
                        None => String::new(),
                    };
                    return Err(Error::file(
                        &path,
                        format!("volume.source: the file does not exist{hint}"),
                    ));
                }
                read_file(&path)?
            }
        };
        // Against the file's own geometry, before the overrides (which the channels and the
        // labels follow).
        let volume = self.attach_channels(volume, read_file)?;
        let volume = self.attach_labels(volume, read_file)?;
        if v.spacing.is_none() && v.origin.is_none() {
            return Ok(volume);
        }
        let mut grid = *volume.grid();
        grid.spacing = v.spacing.unwrap_or(grid.spacing);
        grid.origin = v.origin.unwrap_or(grid.origin);
        volume.with_geometry(grid)
    }
}

/// The data directory: `$VOXCAST_DATA`, else `$XDG_CACHE_HOME/voxcast/data`, else
/// `~/.cache/voxcast/data`.
pub fn data_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("VOXCAST_DATA") {
        return PathBuf::from(d);
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(|| PathBuf::from(".cache"));
    cache.join("voxcast").join("data")
}
