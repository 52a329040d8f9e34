//! Opening a store: an OME-Zarr multiscale group (NGFF 0.4 on Zarr v2, 0.5 on Zarr v3) or a
//! plain Zarr array, as a list of [`Level`]s with their geometry, read through `zarrs`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde_json::Value;
use voxcast::{Error, Result, VoxelType};
use zarrs::array::{Array, ArrayMetadata, ArrayMetadataV2, ArrayMetadataV3};
use zarrs::filesystem::FilesystemStore;

use crate::metadata::{self, ArrayInfo, MAX_METADATA_BYTES};
use crate::multiscales::{self, Multiscales, Window};

/// What kind of store was opened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StoreKind {
    /// An OME-Zarr multiscale image (NGFF version in [`Store::ngff_version`]).
    OmeZarr,
    /// A single Zarr array (one level, unit spacing).
    PlainArray,
}

/// One resolution level of a store: an array and where its voxels sit in space.
#[derive(Clone)]
pub struct Level {
    /// The array's path inside the store (`0`, `s1`; empty for a plain array).
    pub path: String,
    /// Grid points per axis (x, y, z).
    pub dims: [u64; 3],
    /// The storage chunk per axis (x, y, z): the shard when sharded.
    pub chunk: [u64; 3],
    /// The decoding unit per axis (x, y, z): the inner chunk of a shard, else the chunk.
    pub inner_chunk: [u64; 3],
    /// The voxel type.
    pub voxel_type: VoxelType,
    /// Physical distance between grid points (x, y, z).
    pub spacing: [f64; 3],
    /// Physical position of grid point (0, 0, 0).
    pub origin: [f64; 3],
    /// The value of voxels in chunks that are not stored.
    pub fill: f64,
    /// The Zarr format of the array (2 or 3).
    pub zarr_format: u8,
    /// The codecs, in words ("blosc/lz4", "sharded zstd").
    pub codecs: String,
    /// Array axis of x, y and z.
    pub(crate) spatial: [usize; 3],
    /// The array's number of dimensions (3 plus the fixed non-spatial axes).
    pub(crate) ndim: usize,
    /// An OME-Zarr channel axis (`c`, type `channel`) of 2 to 4 entries, and the entry this
    /// level reads (0 unless [`Level::channel`] picked another); `None`: index 0 of every
    /// non-spatial axis.
    pub(crate) channel_axis: Option<ChannelAxis>,
    /// The store's folder (for messages and chunk files).
    pub(crate) store: PathBuf,
    pub(crate) array: Arc<Array<FilesystemStore>>,
}

/// A level's channel axis: where it is in the array and which entry is read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ChannelAxis {
    /// The array axis.
    pub axis: usize,
    /// Entries along it (the channels).
    pub count: u64,
    /// The storage chunk along it.
    pub chunk: u64,
    /// The entry this level reads.
    pub index: u64,
}

impl Level {
    /// How many channels the level holds (1 without a channel axis).
    pub fn channel_count(&self) -> usize {
        self.channel_axis.map_or(1, |c| c.count as usize)
    }

    /// This level reading channel `index` (shares the array).
    pub fn channel(&self, index: usize) -> Result<Level> {
        let count = self.channel_count();
        match self.channel_axis {
            Some(c) if index < count => Ok(Level {
                channel_axis: Some(ChannelAxis {
                    index: index as u64,
                    ..c
                }),
                ..self.clone()
            }),
            _ if index == 0 => Ok(self.clone()),
            _ => Err(err(
                &self.store,
                format!("channel {index}: level '{}' has {count}", self.path),
            )),
        }
    }
}

impl std::fmt::Debug for Level {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Level")
            .field("path", &self.path)
            .field("dims", &self.dims)
            .field("chunk", &self.chunk)
            .field("voxel_type", &self.voxel_type)
            .field("spacing", &self.spacing)
            .field("origin", &self.origin)
            .finish()
    }
}

impl Level {
    /// Chunks per axis (x, y, z).
    pub fn chunk_grid(&self) -> [u64; 3] {
        [0, 1, 2].map(|a| self.dims[a].div_ceil(self.chunk[a]))
    }

    /// Total grid points.
    pub fn voxel_count(&self) -> u128 {
        self.dims.iter().map(|&d| d as u128).product()
    }

    /// Bytes the level's voxels take in memory.
    pub fn bytes(&self) -> u128 {
        self.voxel_count() * self.voxel_type.size() as u128
    }
}

/// An opened store: its levels, finest first.
#[derive(Clone, Debug)]
pub struct Store {
    /// The store's folder.
    pub path: PathBuf,
    /// OME-Zarr or a plain array.
    pub kind: StoreKind,
    /// NGFF version of an OME-Zarr store ("0.4", "0.5").
    pub ngff_version: Option<String>,
    /// The image's name, if the metadata gives one.
    pub name: Option<String>,
    /// The physical unit of the spatial axes, if given.
    pub unit: Option<String>,
    /// The omero display window of the first channel, if given.
    pub window: Option<Window>,
    /// The levels, finest first.
    pub levels: Vec<Level>,
    /// Things the user should know (a non-singleton time or channel axis read at index 0).
    pub warnings: Vec<String>,
}

/// Is `path` a Zarr store voxcast should open (a folder with Zarr metadata at its top)?
pub fn is_store(path: &Path) -> bool {
    path.is_dir()
        && [".zarray", ".zgroup", ".zattrs", "zarr.json"]
            .iter()
            .any(|f| path.join(f).is_file())
}

/// Reads a JSON metadata document, refusing oversized ones; `None` when it does not exist.
fn read_json(store: &Path, file: &Path) -> Result<Option<Value>> {
    let meta = match std::fs::metadata(file) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(file, e)),
    };
    if meta.len() > MAX_METADATA_BYTES {
        return Err(err(
            store,
            format!(
                "{}: {} bytes of metadata (at most {MAX_METADATA_BYTES})",
                file.display(),
                meta.len()
            ),
        ));
    }
    let bytes = std::fs::read(file).map_err(|e| Error::io(file, e))?;
    serde_json::from_slice(&bytes)
        .map(Some)
        .map_err(|e| err(store, format!("{}: not JSON: {e}", file.display())))
}

/// A store-level error.
pub(crate) fn err(store: &Path, message: impl Into<String>) -> Error {
    Error::file(store, message.into())
}

impl Store {
    /// Opens a store: an OME-Zarr group (v2 `.zattrs` or v3 `zarr.json` with `multiscales`)
    /// or a plain array. Reads only metadata; every level is checked (shape, chunks, type,
    /// agreement with level 0) before anything is decoded.
    pub fn open(path: &Path) -> Result<Store> {
        if !path.is_dir() {
            return Err(err(path, "not a Zarr store (not a folder)"));
        }
        let fs = Arc::new(
            FilesystemStore::new(path).map_err(|e| err(path, format!("cannot open: {e}")))?,
        );
        // The root: an array, or a group whose attributes hold the multiscales.
        let v3 = read_json(path, &path.join("zarr.json"))?;
        let (root_array, attrs) = match &v3 {
            Some(doc) => match doc.get("node_type").and_then(Value::as_str) {
                Some("array") => (Some(doc.clone()), None),
                Some("group") => (None, doc.get("attributes").cloned()),
                _ => {
                    return Err(err(
                        path,
                        "zarr.json: node_type is neither 'array' nor 'group'",
                    ))
                }
            },
            None => (
                read_json(path, &path.join(".zarray"))?,
                read_json(path, &path.join(".zattrs"))?,
            ),
        };
        if let Some(doc) = root_array {
            let info = metadata::parse_array(&doc)
                .map_err(|e| err(path, format!("array metadata: {e}")))?;
            let level = plain_level(path, &fs, info)?;
            return Ok(Store {
                path: path.to_path_buf(),
                kind: StoreKind::PlainArray,
                ngff_version: None,
                name: None,
                unit: None,
                window: None,
                levels: vec![level],
                warnings: Vec::new(),
            });
        }
        let attrs = attrs.unwrap_or(Value::Null);
        let ms = multiscales::parse(&attrs)
            .map_err(|e| err(path, e))?
            .ok_or_else(|| err(path, multiscales::NOT_OME))?;
        Store::from_multiscales(path, &fs, ms, v3.is_some())
    }

    fn from_multiscales(
        path: &Path,
        fs: &Arc<FilesystemStore>,
        ms: Multiscales,
        v3: bool,
    ) -> Result<Store> {
        let mut warnings = Vec::new();
        // x, y, z among the axes, in the order z, y, x (the spec's C order).
        let find = |name: &str| ms.axes.iter().position(|a| a.name == name);
        let spatial = match (find("x"), find("y"), find("z")) {
            (Some(x), Some(y), Some(z)) if z < y && y < x => [x, y, z],
            (Some(_), Some(_), None) => {
                return Err(err(
                    path,
                    "multiscales: a 2-D image (no z axis); voxcast renders volumes",
                ))
            }
            (Some(_), Some(_), Some(_)) => {
                return Err(err(
                    path,
                    "multiscales.axes: the spatial axes must come in the order z, y, x",
                ))
            }
            _ => {
                return Err(err(
                    path,
                    "multiscales.axes: no x, y and z axes (names 'x', 'y', 'z')",
                ))
            }
        };
        let unit = ms.axes[spatial[0]].unit.clone();
        let mut levels: Vec<Level> = Vec::with_capacity(ms.datasets.len());
        for (i, d) in ms.datasets.iter().enumerate() {
            let array_dir = path.join(&d.path);
            let doc = if v3 {
                read_json(path, &array_dir.join("zarr.json"))?
            } else {
                read_json(path, &array_dir.join(".zarray"))?
            };
            let doc = doc.ok_or_else(|| {
                err(
                    path,
                    format!(
                        "level {i} ('{}'): no array metadata ({})",
                        d.path,
                        if v3 { "zarr.json" } else { ".zarray" }
                    ),
                )
            })?;
            let info = metadata::parse_array(&doc)
                .map_err(|e| err(path, format!("level {i} ('{}'): {e}", d.path)))?;
            if info.shape.len() != ms.axes.len() {
                return Err(err(
                    path,
                    format!(
                        "level {i} ('{}'): {} dimensions for {} axes",
                        d.path,
                        info.shape.len(),
                        ms.axes.len()
                    ),
                ));
            }
            // A channel axis of up to four entries is read as channels.
            let channel_axis = ms
                .axes
                .iter()
                .position(|a| a.kind.as_deref() == Some("channel") || a.name == "c")
                .filter(|&a| (2..=voxcast::channel::MAX_CHANNELS as u64).contains(&info.shape[a]))
                .map(|a| ChannelAxis {
                    axis: a,
                    count: info.shape[a],
                    chunk: info.chunk[a].max(1),
                    index: 0,
                });
            if i == 0 {
                for (a, axis) in ms.axes.iter().enumerate() {
                    if channel_axis.is_some_and(|c| c.axis == a) {
                        warnings.push(format!(
                            "axis '{}' holds {} channels: read as channels in memory; from bricks (beyond memory) channel 0 alone is rendered",
                            axis.name, info.shape[a]
                        ));
                        continue;
                    }
                    if !spatial.contains(&a) && info.shape[a] > 1 {
                        warnings.push(format!(
                            "axis '{}' has {} entries: only index 0 is read",
                            axis.name, info.shape[a]
                        ));
                    }
                }
            }
            let spacing = spatial.map(|a| d.scale[a]);
            let origin = spatial.map(|a| d.translation[a]);
            let mut level = make_level(path, fs, &d.path, info, spatial, spacing, origin)?;
            level.channel_axis = channel_axis;
            if let Some(prev) = levels.last() {
                check_agrees(path, i, prev, &level)?;
            }
            levels.push(level);
        }
        Ok(Store {
            path: path.to_path_buf(),
            kind: StoreKind::OmeZarr,
            ngff_version: Some(ms.version),
            name: ms.name,
            unit,
            window: ms.window,
            levels,
            warnings,
        })
    }

    /// The level at `index`, or an error naming the store's levels.
    pub fn level(&self, index: usize) -> Result<&Level> {
        self.levels.get(index).ok_or_else(|| {
            err(
                &self.path,
                format!(
                    "no level {index}: the store has {} (0 to {})",
                    self.levels.len(),
                    self.levels.len() - 1
                ),
            )
        })
    }
}

/// A coarser level must be the finer one's type, no larger on any axis, and have no finer
/// spacing: otherwise the levels are not one pyramid.
fn check_agrees(path: &Path, i: usize, fine: &Level, coarse: &Level) -> Result<()> {
    let problem = if coarse.voxel_type != fine.voxel_type {
        Some(format!(
            "is {} but level {} is {}",
            coarse.voxel_type,
            i - 1,
            fine.voxel_type
        ))
    } else if (0..3).any(|a| coarse.dims[a] > fine.dims[a]) {
        Some(format!(
            "dims {:?} are larger than level {}'s {:?}",
            coarse.dims,
            i - 1,
            fine.dims
        ))
    } else if (0..3).any(|a| coarse.spacing[a] < fine.spacing[a] * (1.0 - 1e-9)) {
        Some(format!(
            "spacing {:?} is finer than level {}'s {:?}",
            coarse.spacing,
            i - 1,
            fine.spacing
        ))
    } else {
        // The extents must match to within one coarse voxel.
        (0..3)
            .find(|&a| {
                let fine_extent = fine.dims[a] as f64 * fine.spacing[a];
                let coarse_extent = coarse.dims[a] as f64 * coarse.spacing[a];
                (fine_extent - coarse_extent).abs() > coarse.spacing[a] * 1.01 + 1e-9
            })
            .map(|a| {
                format!(
                    "covers {} along {} but level {} covers {} (dims × spacing)",
                    coarse.dims[a] as f64 * coarse.spacing[a],
                    ["x", "y", "z"][a],
                    i - 1,
                    fine.dims[a] as f64 * fine.spacing[a]
                )
            })
    };
    match problem {
        Some(p) => Err(err(
            path,
            format!(
                "level {i} ('{}') disagrees with the pyramid: {p}",
                coarse.path
            ),
        )),
        None => Ok(()),
    }
}

/// A plain array as the one level: its last three axes are z, y, x; any leading axes must
/// be of size 1.
fn plain_level(path: &Path, fs: &Arc<FilesystemStore>, info: ArrayInfo) -> Result<Level> {
    let n = info.shape.len();
    if n < 3 {
        return Err(err(
            path,
            format!("a {n}-dimensional array: voxcast reads volumes (3 axes, z y x)"),
        ));
    }
    if let Some(a) = (0..n - 3).find(|&a| info.shape[a] > 1) {
        return Err(err(
            path,
            format!(
                "shape {:?}: axis {a} has {} entries (only the last three may exceed 1)",
                info.shape, info.shape[a]
            ),
        ));
    }
    make_level(
        path,
        fs,
        "",
        info,
        [n - 1, n - 2, n - 3],
        [1.0; 3],
        [0.0; 3],
    )
}

pub(crate) fn make_level(
    path: &Path,
    fs: &Arc<FilesystemStore>,
    array_path: &str,
    info: ArrayInfo,
    spatial: [usize; 3],
    spacing: [f64; 3],
    origin: [f64; 3],
) -> Result<Level> {
    let node = format!("/{}", array_path.trim_matches('/'));
    let at = |what: String| {
        if array_path.is_empty() {
            err(path, what)
        } else {
            err(path, format!("array '{array_path}': {what}"))
        }
    };
    let metadata = zarrs_metadata(&info).map_err(|e| at(format!("array metadata: {e}")))?;
    let array = Array::new_with_metadata(fs.clone(), &node, metadata)
        .map_err(|e| at(format!("array metadata: {e}")))?;
    let fill = fill_value(&info.document).map_err(at)?;
    Ok(Level {
        path: array_path.to_string(),
        dims: spatial.map(|a| info.shape[a]),
        chunk: spatial.map(|a| info.chunk[a]),
        inner_chunk: spatial.map(|a| info.inner_chunk[a]),
        voxel_type: info.voxel_type,
        spacing,
        origin,
        fill,
        zarr_format: info.zarr_format,
        codecs: info.codecs,
        spatial,
        ndim: info.shape.len(),
        channel_axis: None,
        store: path.to_path_buf(),
        array: Arc::new(array),
    })
}

/// The document as zarrs's metadata type.
pub(crate) fn zarrs_metadata(info: &ArrayInfo) -> serde_json::Result<ArrayMetadata> {
    match info.zarr_format {
        2 => {
            serde_json::from_value::<ArrayMetadataV2>(info.document.clone()).map(ArrayMetadata::V2)
        }
        _ => {
            serde_json::from_value::<ArrayMetadataV3>(info.document.clone()).map(ArrayMetadata::V3)
        }
    }
}

/// The fill value as a number: v2 `fill_value` (null reads as 0), v3 likewise; "NaN" and the
/// infinities as their floats.
fn fill_value(doc: &Value) -> Result<f64, String> {
    match doc.get("fill_value") {
        None | Some(Value::Null) => Ok(0.0),
        Some(Value::Number(n)) => n.as_f64().ok_or_else(|| "fill_value: not a number".into()),
        Some(Value::String(s)) => match s.as_str() {
            "NaN" => Ok(f64::NAN),
            "Infinity" => Ok(f64::INFINITY),
            "-Infinity" => Ok(f64::NEG_INFINITY),
            other => Err(format!("fill_value: '{other}' is not a number")),
        },
        Some(Value::Bool(b)) => Ok(*b as u8 as f64),
        Some(other) => Err(format!("fill_value: {other} is not a number")),
    }
}
