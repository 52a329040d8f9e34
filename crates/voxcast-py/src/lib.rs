//! `voxcast._voxcast`: the native half of the `voxcast` Python package.
//!
//! Deliberately small: it wraps numpy arrays as engine volumes without copying, parses and
//! validates scenes with the engine's own code, renders with [`voxcast::Renderer`] with the GIL
//! released, and writes PNGs with the same encoder settings as the CLI. The Python-facing API
//! (`Volume`, `TransferFunction`, `Camera`, `Scene`, …) lives in `python/voxcast/`.

mod classify;
mod cli;
mod preset_files;
mod renderer;
mod view;
mod zarr;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use numpy::{Element, PyArray1, PyArray3, PyArrayMethods, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use voxcast::scene::{ImageSpec, RenderSpec, TransferFunctionSpec, VolumeSpec};
use voxcast::transfer::PRESETS;
use voxcast::volume::{IntoVoxelData, Voxel};
use voxcast::{Error, Grid, Scene, Volume, Voxels};

/// Maps an engine error onto the Python exception the package documents: bad values and
/// scenes → `ValueError`, files → `OSError` (with errno, so `FileNotFoundError` & co. appear).
pub(crate) fn to_py(e: Error) -> PyErr {
    match e {
        Error::Invalid { .. } | Error::Scene { .. } | Error::Unsupported(_) => {
            PyValueError::new_err(e.to_string())
        }
        Error::File { .. } => PyOSError::new_err(e.to_string()),
        Error::Io { path, source } => match source.raw_os_error() {
            Some(errno) => {
                PyOSError::new_err((errno, source.to_string(), path.display().to_string()))
            }
            None => PyOSError::new_err(format!("{}: {source}", path.display())),
        },
    }
}

/// A numpy array's buffer seen as a voxel slice; keeps the array alive.
///
/// Safety: `ptr`/`len` describe the array's C-contiguous, aligned data, which numpy keeps
/// in place while a reference exists (`ndarray.resize` refuses arrays that are referenced).
struct ArrayBuffer<T> {
    ptr: *const T,
    len: usize,
    _owner: Py<PyAny>,
}

// SAFETY: the buffer is only read; the owner is a `Py` (Send + Sync) that keeps it alive.
unsafe impl<T: Sync> Send for ArrayBuffer<T> {}
// SAFETY: as above — shared reads of plain numbers.
unsafe impl<T: Sync> Sync for ArrayBuffer<T> {}

impl<T> AsRef<[T]> for ArrayBuffer<T> {
    fn as_ref(&self) -> &[T] {
        // SAFETY: checked non-null, aligned, contiguous and `len` elements long in `view_array`.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

/// Wraps a typed 3-D array (checked C-contiguous and aligned) without copying.
fn view_typed<T>(
    array: &Bound<'_, PyArray3<T>>,
) -> PyResult<(voxcast::VoxelData, usize, [usize; 3])>
where
    T: Element + Voxel,
    Voxels<T>: IntoVoxelData,
{
    let shape = array.shape();
    let shape = [shape[0], shape[1], shape[2]];
    if shape.contains(&0) {
        return Err(PyValueError::new_err(format!("volume: the array is empty (shape {shape:?}); every axis needs at least one grid point")));
    }
    if !array.is_c_contiguous() {
        return Err(PyValueError::new_err(
            "volume: the array must be C-contiguous (voxcast.Volume copies other layouts)",
        ));
    }
    let ptr = array.data() as *const T;
    if ptr.is_null() || (ptr as usize) % std::mem::align_of::<T>() != 0 {
        return Err(PyValueError::new_err("volume: the array's data is not aligned for its type (voxcast.Volume copies such arrays)"));
    }
    let len = array.len();
    let buffer = ArrayBuffer {
        ptr,
        len,
        _owner: array.clone().into_any().unbind(),
    };
    Ok((
        Voxels::from_shared(Arc::new(buffer)).into_voxel_data(),
        ptr as usize,
        shape,
    ))
}

/// Tries each voxel type in turn; the array must be 3-D with a native-endian supported dtype.
fn view_array(array: &Bound<'_, PyAny>) -> PyResult<(voxcast::VoxelData, usize, [usize; 3])> {
    macro_rules! try_types {
        ($($t:ty),*) => {
            $(
                if let Ok(a) = array.cast::<PyArray3<$t>>() {
                    return view_typed(a);
                }
            )*
        };
    }
    try_types!(u8, i8, u16, i16, u32, i32, f32, f64);
    Err(PyValueError::new_err(
        "volume: expected a 3-D numpy array of uint8, int8, uint16, int16, uint32, int32, float32 or float64 in native byte order",
    ))
}

/// An engine volume: voxels (a numpy array's buffer, or engine-owned) and their grid.
#[pyclass(frozen, module = "voxcast._voxcast")]
pub(crate) struct NativeVolume {
    pub(crate) volume: Arc<Volume>,
    data_ptr: usize,
    is_view: bool,
}

impl NativeVolume {
    /// Wraps an engine-owned volume.
    pub(crate) fn owned(volume: Volume) -> NativeVolume {
        let data_ptr = voxcast::with_voxels!(volume.data(), |v| v.as_ptr() as usize);
        NativeVolume {
            volume: Arc::new(volume),
            data_ptr,
            is_view: false,
        }
    }
}

#[pymethods]
impl NativeVolume {
    /// Wraps a C-contiguous 3-D array indexed [z, y, x] without copying; spacing/origin (x, y, z).
    #[staticmethod]
    fn from_array(
        py: Python<'_>,
        array: &Bound<'_, PyAny>,
        spacing: [f64; 3],
        origin: [f64; 3],
    ) -> PyResult<NativeVolume> {
        let (data, data_ptr, shape) = view_array(array)?;
        let grid = Grid::new([shape[2], shape[1], shape[0]], spacing, origin).map_err(to_py)?;
        let volume = py.detach(move || Volume::new(grid, data)).map_err(to_py)?;
        Ok(NativeVolume {
            volume: Arc::new(volume),
            data_ptr,
            is_view: true,
        })
    }

    /// The same voxels with another spacing and origin (x, y, z) and, when given, direction
    /// (`direction[a]`: the LPS unit vector of grid axis a); shares the storage.
    #[pyo3(signature = (spacing, origin, direction=None))]
    fn with_geometry(
        &self,
        spacing: [f64; 3],
        origin: [f64; 3],
        direction: Option<[[f64; 3]; 3]>,
    ) -> PyResult<NativeVolume> {
        let mut grid = *self.volume.grid();
        grid.spacing = spacing;
        grid.origin = origin;
        if let Some(d) = direction {
            for (a, axis) in d.iter().enumerate() {
                let n = axis.iter().map(|x| x * x).sum::<f64>().sqrt();
                if !(n.is_finite() && (n - 1.0).abs() < 1e-6) {
                    return Err(PyValueError::new_err(format!(
                        "direction: axis {a} {axis:?} is not a finite unit vector (length {n})"
                    )));
                }
            }
            grid.direction = d;
        }
        let volume = (*self.volume).clone().with_geometry(grid).map_err(to_py)?;
        Ok(NativeVolume {
            volume: Arc::new(volume),
            data_ptr: self.data_ptr,
            is_view: self.is_view,
        })
    }

    /// The same voxels with a label map: a C-contiguous 3-D integer array [z, y, x] of the
    /// volume's shape (uint8/uint16 shared without a copy; other integer types converted).
    fn with_labels(&self, py: Python<'_>, array: &Bound<'_, PyAny>) -> PyResult<NativeVolume> {
        let (data, _, shape) = view_array(array).map_err(|_| {
            PyValueError::new_err(
                "labels: expected a 3-D numpy array of integer label ids (uint8 or uint16, or any integer type holding 0..65535)",
            )
        })?;
        let dims = [shape[2], shape[1], shape[0]];
        let volume = (*self.volume).clone();
        let volume = py
            .detach(move || {
                let map = voxcast::label::LabelMap::from_voxels(&data, dims, "labels")?;
                volume.with_labels(Arc::new(map))
            })
            .map_err(to_py)?;
        Ok(NativeVolume {
            volume: Arc::new(volume),
            data_ptr: self.data_ptr,
            is_view: self.is_view,
        })
    }

    /// This volume as channel 0 with `others` as channels 1.. (each on this grid, of this
    /// type; every channel's storage shared, not copied).
    fn with_channels(&self, others: Vec<PyRef<'_, NativeVolume>>) -> PyResult<NativeVolume> {
        let channels = others.iter().map(|o| o.volume.clone()).collect();
        let volume = (*self.volume)
            .clone()
            .without_channels()
            .with_channels(channels)
            .map_err(to_py)?;
        Ok(NativeVolume {
            volume: Arc::new(volume),
            data_ptr: self.data_ptr,
            is_view: self.is_view,
        })
    }

    /// How many channels the volume has (1 for a scalar volume).
    #[getter]
    fn channel_count(&self) -> usize {
        self.volume.channel_count()
    }

    /// Channel `index` as a single-channel volume (its storage shared).
    fn channel(&self, index: usize) -> PyResult<NativeVolume> {
        let volume = match index {
            0 => Arc::new((*self.volume).clone().without_channels()),
            i => self
                .volume
                .extra_channels()
                .get(i - 1)
                .cloned()
                .ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "channel {i}: the volume has {} (counted from 0)",
                        self.volume.channel_count()
                    ))
                })?,
        };
        let data_ptr = voxcast::with_voxels!(volume.data(), |v| v.as_ptr() as usize);
        Ok(NativeVolume {
            volume,
            data_ptr,
            is_view: self.is_view,
        })
    }

    /// `direction[a]`: the world (LPS) unit vector of grid axis a (i, j, k).
    #[getter]
    fn direction(&self) -> [[f64; 3]; 3] {
        self.volume.grid().direction
    }

    /// Grid points per axis (x, y, z).
    #[getter]
    fn dims(&self) -> [usize; 3] {
        self.volume.grid().dims
    }

    /// Spacing per axis (x, y, z).
    #[getter]
    fn spacing(&self) -> [f64; 3] {
        self.volume.grid().spacing
    }

    /// World position of grid point (0, 0, 0), (x, y, z).
    #[getter]
    fn origin(&self) -> [f64; 3] {
        self.volume.grid().origin
    }

    /// The numpy name of the voxel type.
    #[getter]
    fn dtype(&self) -> &'static str {
        self.volume.data().voxel_type().numpy_name()
    }

    /// (min, max) of the finite voxel values, as computed when the volume was made.
    #[getter]
    fn range(&self) -> (f64, f64) {
        let r = self.volume.range();
        (r.min, r.max)
    }

    /// Number of NaN or infinite voxels.
    #[getter]
    fn non_finite_count(&self) -> usize {
        self.volume.non_finite_count()
    }

    /// Bytes of voxel storage.
    #[getter]
    fn nbytes(&self) -> usize {
        self.volume.bytes()
    }

    /// Address of the first voxel the engine reads (to show zero-copy wrapping).
    #[getter]
    fn data_ptr(&self) -> usize {
        self.data_ptr
    }

    /// True when the engine reads a numpy array's own buffer.
    #[getter]
    fn is_view(&self) -> bool {
        self.is_view
    }

    /// A new numpy array [z, y, x] holding a copy of the voxels.
    fn to_numpy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let [x, y, z] = self.volume.grid().dims;
        voxcast::with_voxels!(self.volume.data(), |v| PyArray1::from_slice(py, v)
            .reshape([z, y, x])
            .map(|a| a.into_any()))
    }

    fn __repr__(&self) -> String {
        format!("{:?}", self.volume)
    }
}

/// Parses a scene from JSON text (errors name the key path) and validates it.
pub(crate) fn parse_scene(text: &str) -> PyResult<Scene> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let scene: Scene = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = json_message(&e.into_inner());
        PyValueError::new_err(if path == "." {
            inner
        } else {
            format!("{path}: {inner}")
        })
    })?;
    scene.validate().map_err(to_py)?;
    Ok(scene)
}

/// A serde_json error's message without " at line 1 column 380" (the text was built by Python).
fn json_message(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    text.strip_suffix(&suffix)
        .map(str::to_owned)
        .unwrap_or(text)
}

/// Places the scene's camera around the volume, raising what rendering would (the eye on the
/// target, an up along the view): lets Python report a bad camera when it is set.
#[pyfunction]
fn check_camera(scene_json: &str, volume: &NativeVolume) -> PyResult<()> {
    let scene = parse_scene(scene_json)?;
    voxcast::render::place_camera(&scene, &volume.volume)
        .map(|_| ())
        .map_err(to_py)
}

/// Parses and validates a scene (JSON text); returns it normalized, every default filled in.
#[pyfunction]
fn normalize_scene(text: &str) -> PyResult<String> {
    Ok(parse_scene(text)?.to_json())
}

/// Reads a scene file as the CLI does; returns (normalized JSON, volume file path or None).
#[pyfunction]
fn load_scene(path: PathBuf) -> PyResult<(String, Option<PathBuf>)> {
    let mut scene = Scene::load(&path).map_err(to_py)?;
    absolute_channel_sources(&mut scene);
    Ok((scene.to_json(), scene.volume_path()))
}

/// Rewrites the channels' files as absolute paths: the JSON handed back has no base folder.
fn absolute_channel_sources(scene: &mut Scene) {
    let paths: Vec<_> = (0..scene.channels.as_ref().map_or(0, Vec::len))
        .map(|i| scene.channel_path(i))
        .collect();
    if let Some(channels) = scene.channels.as_mut() {
        for (c, p) in channels.iter_mut().zip(paths) {
            let generator = c
                .source
                .as_deref()
                .is_some_and(|s| voxcast::synthetic::Generator::from_name(s).is_some());
            match p {
                // A generator's name stays one (unless a file of that name is there).
                Some(p) if !(generator && !p.exists()) => {
                    c.source = Some(p.to_string_lossy().into_owned())
                }
                _ => {}
            }
        }
    }
}

/// `volume` (as read from the scene's `volume.source`) arranged into the scene's channels,
/// those with their own file read from it (`channels[i].source`, absolute).
#[pyfunction]
fn attach_channels(
    py: Python<'_>,
    scene_json: &str,
    volume: PyRef<'_, NativeVolume>,
) -> PyResult<NativeVolume> {
    let scene = parse_scene(scene_json)?;
    let volume = (*volume.volume).clone();
    let volume = py
        .detach(move || {
            scene.attach_channels(volume, &|p: &Path| {
                voxcast_io::read(p, &voxcast_io::ReadOptions::default()).map(|f| f.volume)
            })
        })
        .map_err(to_py)?;
    Ok(NativeVolume::owned(volume))
}

/// Parses scene JSON text whose relative paths resolve against `base` (a would-be file path).
#[pyfunction]
fn parse_scene_text(text: &str, base: PathBuf) -> PyResult<(String, Option<PathBuf>)> {
    let mut scene = Scene::from_json(text, &base).map_err(to_py)?;
    absolute_channel_sources(&mut scene);
    Ok((scene.to_json(), scene.volume_path()))
}

/// Builds the synthetic volume a `volume` spec (JSON) names, as `voxcast render` would.
#[pyfunction]
fn synthetic_volume(py: Python<'_>, volume_spec_json: &str) -> PyResult<NativeVolume> {
    let de = &mut serde_json::Deserializer::from_str(volume_spec_json);
    let spec: VolumeSpec = serde_path_to_error::deserialize(de).map_err(|e| {
        PyValueError::new_err(format!("volume.{}: {}", e.path(), json_message(e.inner())))
    })?;
    if voxcast::synthetic::Generator::from_name(&spec.source).is_none() || spec.fetch.is_some() {
        return Err(PyValueError::new_err(format!(
            "volume.source: '{}' is not a synthetic generator (such as marschner-lobb, sphere, box, ramp)",
            spec.source
        )));
    }
    let scene = Scene {
        volume: spec,
        transfer_function: TransferFunctionSpec {
            preset: Some("grayscale".into()),
            ..Default::default()
        },
        camera: Default::default(),
        image: ImageSpec::default(),
        render: RenderSpec::default(),
        labels: None,
        channels: None,
        base_dir: None,
    };
    scene.validate().map_err(to_py)?;
    let volume = py
        .detach(|| {
            scene.load_volume(&|p: &Path| Err(Error::file(p, "synthetic_volume reads no files")))
        })
        .map_err(to_py)?;
    Ok(NativeVolume::owned(volume))
}

/// Reads a volume file with the engine's formats (`voxcast-io`: NRRD, NIfTI, MetaImage,
/// DICOM series, VTK, TIFF stacks, MRC, raw). `format` is the caller's guess, for messages.
#[pyfunction]
fn read_volume(py: Python<'_>, path: PathBuf, format: &str) -> PyResult<NativeVolume> {
    let _ = format;
    let file = py
        .detach(|| voxcast_io::read(&path, &voxcast_io::ReadOptions::default()))
        .map_err(to_py)?;
    Ok(NativeVolume::owned(file.volume))
}

/// The scene JSON of the built-in demo (Marschner–Lobb 128³, shaded shells).
#[pyfunction]
fn demo_scene() -> String {
    Scene::demo().to_json()
}

/// The transfer-function presets: (name, description) pairs.
#[pyfunction]
fn presets() -> Vec<(&'static str, &'static str)> {
    PRESETS.to_vec()
}

/// Resolves a `transfer_function` spec (JSON: preset and/or points) and validates it; returns
/// the resolved function as JSON (space, opacity, color, unit_distance, gradient_opacity).
#[pyfunction]
fn resolve_transfer_function(spec_json: &str) -> PyResult<String> {
    let de = &mut serde_json::Deserializer::from_str(spec_json);
    let spec: TransferFunctionSpec = serde_path_to_error::deserialize(de).map_err(|e| {
        PyValueError::new_err(format!(
            "transfer_function.{}: {}",
            e.path(),
            json_message(e.inner())
        ))
    })?;
    let tf = spec.resolve().map_err(to_py)?;
    serde_json::to_string(&tf).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The PNG colour type for an image with `channels` channels (1 grey … 4 RGBA).
fn color_type(channels: usize) -> PyResult<png::ColorType> {
    Ok(match channels {
        1 => png::ColorType::Grayscale,
        2 => png::ColorType::GrayscaleAlpha,
        3 => png::ColorType::Rgb,
        4 => png::ColorType::Rgba,
        n => {
            return Err(PyValueError::new_err(format!(
                "a PNG image has 1 to 4 channels, not {n}"
            )))
        }
    })
}

/// Encodes 8-bit pixels with exactly the settings of `voxcast::Image::write_png` (the CLI's).
fn encode(
    w: &mut dyn Write,
    width: u32,
    height: u32,
    color: png::ColorType,
    data: &[u8],
) -> std::io::Result<()> {
    let mut enc = png::Encoder::new(w, width, height);
    enc.set_color(color);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(std::io::Error::other)?;
    writer
        .write_image_data(data)
        .map_err(std::io::Error::other)?;
    writer.finish().map_err(std::io::Error::other)
}

/// (width, height, colour type, pixels) of a C-contiguous (H, W, C) uint8 array.
fn png_input<'a>(
    array: &'a PyReadonlyArray3<'_, u8>,
) -> PyResult<(u32, u32, png::ColorType, &'a [u8])> {
    let shape = array.shape();
    let (h, w) = (shape[0], shape[1]);
    if h == 0 || w == 0 || h > u32::MAX as usize || w > u32::MAX as usize {
        return Err(PyValueError::new_err(format!(
            "cannot write a {w}×{h} image as PNG"
        )));
    }
    let color = color_type(shape[2])?;
    let data = array
        .as_slice()
        .map_err(|_| PyValueError::new_err("the image array must be C-contiguous"))?;
    Ok((w as u32, h as u32, color, data))
}

/// PNG bytes of an (H, W, C) uint8 array, C = 1..4, encoded as the CLI encodes.
#[pyfunction]
fn encode_png<'py>(
    py: Python<'py>,
    array: PyReadonlyArray3<'py, u8>,
) -> PyResult<Bound<'py, PyBytes>> {
    let (w, h, color, data) = png_input(&array)?;
    let mut out = Vec::new();
    encode(&mut out, w, h, color, data).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(PyBytes::new(py, &out))
}

/// Writes an (H, W, C) uint8 array as a PNG file (atomically, as the CLI writes).
#[pyfunction]
fn write_png(path: PathBuf, array: PyReadonlyArray3<'_, u8>) -> PyResult<()> {
    let (w, h, color, data) = png_input(&array)?;
    voxcast::image::write_atomically(&path, |out| encode(out, w, h, color, data)).map_err(to_py)
}

/// The native module.
#[pymodule]
fn _voxcast(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeVolume>()?;
    m.add_class::<renderer::NativeRenderer>()?;
    m.add_function(wrap_pyfunction!(classify::classify_materials, m)?)?;
    m.add_function(wrap_pyfunction!(classify::plot_materials, m)?)?;
    m.add_function(wrap_pyfunction!(preset_files::preset_file_entries, m)?)?;
    m.add_function(wrap_pyfunction!(normalize_scene, m)?)?;
    m.add_function(wrap_pyfunction!(check_camera, m)?)?;
    m.add_function(wrap_pyfunction!(load_scene, m)?)?;
    m.add_function(wrap_pyfunction!(attach_channels, m)?)?;
    m.add_function(wrap_pyfunction!(parse_scene_text, m)?)?;
    m.add_function(wrap_pyfunction!(synthetic_volume, m)?)?;
    m.add_function(wrap_pyfunction!(read_volume, m)?)?;
    m.add_function(wrap_pyfunction!(demo_scene, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(resolve_transfer_function, m)?)?;
    m.add_function(wrap_pyfunction!(encode_png, m)?)?;
    m.add_function(wrap_pyfunction!(write_png, m)?)?;
    view::register(m)?;
    cli::register(m)?;
    zarr::register(m)?;
    m.add("ENGINE_VERSION", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
