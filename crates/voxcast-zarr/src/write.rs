//! Writing an OME-Zarr multiscale store: NGFF 0.4 on Zarr v2 or NGFF 0.5 on Zarr v3, zstd,
//! blosc or no compression, level 0 chunk by chunk from a source, the coarser levels by
//! downsampling the level above (mean by 2, or the most frequent value for label maps), the
//! per-brick summary of every level beside them. Memory stays bounded: chunks are encoded in
//! parallel, each coarser chunk reads only the 2×2×2 chunks above it, and chunks that hold
//! only the fill value are neither stored nor read. The store appears atomically: written
//! into a temporary folder beside the target, then renamed.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;
use serde_json::{json, Value};
use voxcast::{Error, Result, VoxelType};
use zarrs::filesystem::FilesystemStore;

use crate::downsample::{downsample, Reduction};
use crate::metadata::{self, MAX_CHUNK_VOXELS};
use crate::read::StoreVoxel;
use crate::store::{err, make_level, Level};
use crate::summary::{min_max, summary_path, Summary, SUMMARY_GROUP};
use crate::with_type;

/// Chunk compression.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compression {
    /// Zstandard, level 3.
    Zstd,
    /// Blosc with zstd inside, byte shuffle.
    Blosc,
    /// Raw bytes.
    None,
}

impl Compression {
    /// Parses `zstd`, `blosc` or `none`.
    pub fn from_name(s: &str) -> Option<Compression> {
        Some(match s {
            "zstd" => Compression::Zstd,
            "blosc" => Compression::Blosc,
            "none" | "raw" => Compression::None,
            _ => return None,
        })
    }
}

/// Which flavour of OME-Zarr to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ngff {
    /// NGFF 0.4 on Zarr v2 (read by every OME-Zarr tool).
    V04,
    /// NGFF 0.5 on Zarr v3.
    V05,
}

/// How many levels to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Levels {
    /// Halve until the whole volume fits one chunk (or an axis would drop below 2).
    Auto,
    /// Exactly this many (fewer when the volume cannot be halved that often).
    Count(usize),
}

/// Options of [`StoreWriter::create`].
#[derive(Clone, Debug)]
pub struct WriteOptions {
    /// Chunk edge in voxels (the same on every axis).
    pub chunk: u64,
    /// Number of levels.
    pub levels: Levels,
    /// Chunk compression.
    pub compression: Compression,
    /// NGFF 0.4/Zarr v2 or NGFF 0.5/Zarr v3.
    pub ngff: Ngff,
    /// Label map: coarser levels take the most frequent value instead of the mean.
    pub labels: bool,
    /// The image name written into the metadata.
    pub name: String,
    /// The physical unit of the axes (`millimeter`), if known.
    pub unit: Option<String>,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            chunk: 64,
            levels: Levels::Auto,
            compression: Compression::Zstd,
            ngff: Ngff::V04,
            labels: false,
            name: "image".into(),
            unit: None,
        }
    }
}

/// The dims of every level: level 0, then each halved (rounding up) while the volume is
/// larger than one chunk and every axis keeps at least 2 grid points.
pub fn level_dims(dims: [u64; 3], chunk: u64, levels: Levels) -> Vec<[u64; 3]> {
    let mut out = vec![dims];
    loop {
        let last = *out.last().expect("level 0");
        let more = match levels {
            Levels::Auto => last.iter().any(|&d| d > chunk),
            Levels::Count(n) => out.len() < n,
        };
        if !more || last.iter().any(|&d| d < 4) || out.len() >= crate::multiscales::MAX_LEVELS {
            return out;
        }
        out.push(last.map(|d| d.div_ceil(2)));
    }
}

/// A store being written: the levels' arrays exist (metadata only) in a temporary folder.
pub struct StoreWriter {
    target: PathBuf,
    tmp: PathBuf,
    opts: WriteOptions,
    levels: Vec<Level>,
    summaries: Vec<Summary>,
    finished: bool,
}

impl StoreWriter {
    /// Creates the group and every level's array (metadata only) for a volume of `dims`
    /// grid points of `voxel_type`, with level 0's `spacing` and `origin` (x, y, z).
    pub fn create(
        target: &Path,
        dims: [u64; 3],
        voxel_type: VoxelType,
        spacing: [f64; 3],
        origin: [f64; 3],
        opts: WriteOptions,
    ) -> Result<StoreWriter> {
        if !(2..=1024).contains(&opts.chunk) {
            return Err(err(
                target,
                format!("chunk {} must be 2 to 1024 voxels", opts.chunk),
            ));
        }
        if opts.chunk.pow(3) > MAX_CHUNK_VOXELS {
            return Err(err(target, format!("chunk {} is too large", opts.chunk)));
        }
        if dims.iter().any(|&d| d < 2 || d > metadata::MAX_AXIS) {
            return Err(err(
                target,
                format!("dims {dims:?}: every axis needs 2 to 2^31 grid points"),
            ));
        }
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| err(target, "no file name"))?;
        let parent = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        }
        std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        let fs = Arc::new(
            FilesystemStore::new(&tmp).map_err(|e| err(&tmp, format!("cannot create: {e}")))?,
        );
        let all = level_dims(dims, opts.chunk, opts.levels);
        let mut levels = Vec::with_capacity(all.len());
        let mut datasets = Vec::new();
        for (k, d) in all.iter().enumerate() {
            let f = (1u64 << k) as f64;
            let s = spacing.map(|s| s * f);
            // A coarse voxel is the mean of 2^k fine ones: its centre sits (2^k − 1)/2 fine
            // voxels in.
            let o = [0, 1, 2].map(|a| origin[a] + spacing[a] * (f - 1.0) / 2.0);
            let path = k.to_string();
            let doc = array_document(&opts, [d[2], d[1], d[0]], [opts.chunk; 3], voxel_type);
            write_node(&tmp, &path, &doc, opts.ngff)?;
            let info = metadata::parse_array(&doc).map_err(|e| err(&tmp, e))?;
            levels.push(make_level(&tmp, &fs, &path, info, [2, 1, 0], s, o)?);
            datasets.push(json!({"path": path, "coordinateTransformations": [
                {"type": "scale", "scale": [s[2], s[1], s[0]]},
                {"type": "translation", "translation": [o[2], o[1], o[0]]}]}));
        }
        let unit = opts.unit.as_ref();
        let axes: Vec<Value> = ["z", "y", "x"]
            .iter()
            .map(|n| match unit {
                Some(u) => json!({"name": n, "type": "space", "unit": u}),
                None => json!({"name": n, "type": "space"}),
            })
            .collect();
        let method = if opts.labels { "mode" } else { "mean" };
        let mut image = json!({
            "name": opts.name,
            "axes": axes,
            "datasets": datasets,
            "type": method,
            "metadata": {"description": format!("voxcast: {method} of 2×2×2 voxels per level"),
                         "voxcast_summary": SUMMARY_GROUP},
        });
        let attrs = match opts.ngff {
            Ngff::V04 => {
                image["version"] = json!("0.4");
                json!({"multiscales": [image]})
            }
            Ngff::V05 => json!({"ome": {"version": "0.5", "multiscales": [image]}}),
        };
        write_group(&tmp, "", attrs, opts.ngff)?;
        write_group(&tmp, SUMMARY_GROUP, json!({}), opts.ngff)?;
        let summaries = levels
            .iter()
            .map(Summary::empty)
            .collect::<Result<Vec<_>>>()?;
        Ok(StoreWriter {
            target: target.to_path_buf(),
            tmp,
            opts,
            levels,
            summaries,
            finished: false,
        })
    }

    /// The levels being written (level 0 first).
    pub fn levels(&self) -> &[Level] {
        &self.levels
    }

    /// Writes chunk `c` (x, y, z) of level 0 from `fill(lo, hi, out)`, which puts the box's
    /// voxels (x fastest) into `out`. Chunks that come out all fill value are not stored.
    pub fn write_chunk<T: StoreVoxel>(
        &self,
        c: [u64; 3],
        fill: impl FnOnce([u64; 3], [u64; 3], &mut [T]) -> Result<()>,
    ) -> Result<[f64; 2]> {
        let level = &self.levels[0];
        let lo = [0, 1, 2].map(|a| c[a] * level.chunk[a]);
        let hi = [0, 1, 2].map(|a| (lo[a] + level.chunk[a]).min(level.dims[a]));
        let w = [0, 1, 2].map(|a| (hi[a] - lo[a]) as usize);
        let mut part = vec![T::default(); w[0] * w[1] * w[2]];
        fill(lo, hi, &mut part)?;
        store_chunk(level, c, &part, w)
    }

    /// Records level 0's summary entries (what [`StoreWriter::write_chunk`] returned).
    pub fn record(&mut self, c: [u64; 3], range: [f64; 2]) {
        let s = &mut self.summaries[0];
        let i = s.index(c);
        s.ranges[i] = range;
    }

    /// Every chunk index (x, y, z) of level `k`, x fastest.
    pub fn chunks(&self, k: usize) -> Vec<[u64; 3]> {
        let g = self.levels[k].chunk_grid();
        let mut out = Vec::with_capacity((g[0] * g[1] * g[2]) as usize);
        for z in 0..g[2] {
            for y in 0..g[1] {
                for x in 0..g[0] {
                    out.push([x, y, z]);
                }
            }
        }
        out
    }

    /// Builds every coarser level from the one above it, then writes the summaries and moves
    /// the store into place (replacing an older store there).
    pub fn finish(mut self) -> Result<PathBuf> {
        for k in 1..self.levels.len() {
            let summary = self.build_level(k)?;
            self.summaries[k] = summary;
        }
        for (k, s) in self.summaries.iter().enumerate() {
            write_summary(&self.tmp, &self.levels[k].path, s, &self.opts)?;
        }
        let old = self.target.with_file_name(format!(
            ".{}.old-{}",
            self.target
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            std::process::id()
        ));
        let had_old = self.target.exists();
        if had_old {
            std::fs::rename(&self.target, &old).map_err(|e| Error::io(&self.target, e))?;
        }
        std::fs::rename(&self.tmp, &self.target).map_err(|e| Error::io(&self.target, e))?;
        if had_old {
            std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
        }
        self.finished = true;
        Ok(self.target.clone())
    }

    /// Level `k` from level `k − 1`: every chunk in parallel, each from the box of 2×2×2
    /// chunks above it, skipped (not stored) when the summary says that box is empty.
    fn build_level(&self, k: usize) -> Result<Summary> {
        let (fine, coarse) = (&self.levels[k - 1], &self.levels[k]);
        let fine_summary = &self.summaries[k - 1];
        let reduction = if self.opts.labels {
            Reduction::Mode
        } else {
            Reduction::Mean
        };
        let mut summary = Summary::empty(coarse)?;
        let results: Vec<(usize, [f64; 2])> = self
            .chunks(k)
            .into_par_iter()
            .map(|c| -> Result<Option<(usize, [f64; 2])>> {
                let lo = [0, 1, 2].map(|a| c[a] * coarse.chunk[a]);
                let hi = [0, 1, 2].map(|a| (lo[a] + coarse.chunk[a]).min(coarse.dims[a]));
                let flo = lo.map(|x| 2 * x);
                let fhi = [0, 1, 2].map(|a| (2 * hi[a]).min(fine.dims[a]));
                if fine_summary.box_empty(flo, fhi) {
                    return Ok(None);
                }
                let w = [0, 1, 2].map(|a| (hi[a] - lo[a]) as usize);
                let range = with_type!(coarse.voxel_type, T, {
                    let src = fine.read_region::<T>(flo, fhi)?;
                    let fw = [0, 1, 2].map(|a| (fhi[a] - flo[a]) as usize);
                    let out: Vec<T> = downsample(&src, fw, w, reduction);
                    store_chunk(coarse, c, &out, w)?
                });
                Ok(Some((summary.index(c), range)))
            })
            .filter_map(|r| r.transpose())
            .collect::<Result<_>>()?;
        for (i, r) in results {
            summary.ranges[i] = r;
        }
        Ok(summary)
    }
}

impl Drop for StoreWriter {
    fn drop(&mut self) {
        if !self.finished {
            // An unfinished store never appears: the temporary folder goes.
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

/// Stores chunk `c` of `level` from the box's voxels `part` (`w` per axis, x fastest),
/// padding an edge chunk to the full chunk shape; returns the box's (min, max).
fn store_chunk<T: StoreVoxel>(
    level: &Level,
    c: [u64; 3],
    part: &[T],
    w: [usize; 3],
) -> Result<[f64; 2]> {
    let range = min_max(part);
    let cs = level.chunk.map(|x| x as usize);
    let data: std::borrow::Cow<[T]> = if w == cs {
        std::borrow::Cow::Borrowed(part)
    } else {
        let fill = fill_as::<T>(level.fill);
        let mut full = vec![fill; cs[0] * cs[1] * cs[2]];
        for z in 0..w[2] {
            for y in 0..w[1] {
                full[(z * cs[1] + y) * cs[0]..][..w[0]]
                    .copy_from_slice(&part[(z * w[1] + y) * w[0]..][..w[0]]);
            }
        }
        std::borrow::Cow::Owned(full)
    };
    level
        .array
        .store_chunk(&level.array_indices(c), &data[..])
        .map_err(|e| level.chunk_error(c, e))?;
    Ok(range)
}

/// The fill value in type `T` (0 for the stores voxcast writes).
fn fill_as<T: StoreVoxel>(fill: f64) -> T {
    crate::downsample::from_f64(fill)
}

/// The array's metadata document for a `shape` (array order, z y x) of `chunk`.
fn array_document(opts: &WriteOptions, shape: [u64; 3], chunk: [u64; 3], t: VoxelType) -> Value {
    array_document_nd(opts, &shape, &chunk, t, &["z", "y", "x"])
}

fn array_document_nd(
    opts: &WriteOptions,
    shape: &[u64],
    chunk: &[u64],
    t: VoxelType,
    names: &[&str],
) -> Value {
    let size = t.size();
    match opts.ngff {
        Ngff::V04 => {
            let compressor = match opts.compression {
                Compression::Zstd => json!({"id": "zstd", "level": 3}),
                Compression::Blosc => json!({"id": "blosc", "cname": "zstd", "clevel": 5,
                                             "shuffle": 1, "blocksize": 0}),
                Compression::None => Value::Null,
            };
            let code = match t {
                VoxelType::U8 => "|u1",
                VoxelType::I8 => "|i1",
                VoxelType::U16 => "<u2",
                VoxelType::I16 => "<i2",
                VoxelType::U32 => "<u4",
                VoxelType::I32 => "<i4",
                VoxelType::F32 => "<f4",
                VoxelType::F64 => "<f8",
            };
            json!({"zarr_format": 2, "shape": shape, "chunks": chunk, "dtype": code,
                   "compressor": compressor, "fill_value": 0, "order": "C", "filters": null,
                   "dimension_separator": "/"})
        }
        Ngff::V05 => {
            let mut codecs = vec![json!({"name": "bytes", "configuration": {"endian": "little"}})];
            match opts.compression {
                Compression::Zstd => codecs.push(json!({"name": "zstd",
                    "configuration": {"level": 3, "checksum": false}})),
                Compression::Blosc => codecs.push(json!({"name": "blosc", "configuration": {
                    "cname": "zstd", "clevel": 5, "shuffle": "shuffle", "typesize": size,
                    "blocksize": 0}})),
                Compression::None => {}
            }
            json!({"zarr_format": 3, "node_type": "array", "shape": shape,
                   "data_type": t.numpy_name(),
                   "chunk_grid": {"name": "regular", "configuration": {"chunk_shape": chunk}},
                   "chunk_key_encoding": {"name": "default", "configuration": {"separator": "/"}},
                   "fill_value": 0, "codecs": codecs, "attributes": {},
                   "dimension_names": names})
        }
    }
}

/// Writes an array's metadata file at `path` inside the store.
fn write_node(root: &Path, path: &str, doc: &Value, ngff: Ngff) -> Result<()> {
    let dir = root.join(path);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let file = dir.join(match ngff {
        Ngff::V04 => ".zarray",
        Ngff::V05 => "zarr.json",
    });
    let text = serde_json::to_vec_pretty(doc).expect("JSON values serialize");
    std::fs::write(&file, text).map_err(|e| Error::io(&file, e))
}

/// Writes a group's metadata (and attributes) at `path` inside the store.
fn write_group(root: &Path, path: &str, attrs: Value, ngff: Ngff) -> Result<()> {
    let dir = root.join(path);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let pretty = |v: &Value| serde_json::to_vec_pretty(v).expect("JSON values serialize");
    let files: Vec<(PathBuf, Vec<u8>)> = match ngff {
        Ngff::V04 => vec![
            (dir.join(".zgroup"), pretty(&json!({"zarr_format": 2}))),
            (dir.join(".zattrs"), pretty(&attrs)),
        ],
        Ngff::V05 => vec![(
            dir.join("zarr.json"),
            pretty(&json!({"zarr_format": 3, "node_type": "group", "attributes": attrs})),
        )],
    };
    for (file, text) in files {
        std::fs::write(&file, text).map_err(|e| Error::io(&file, e))?;
    }
    Ok(())
}

/// Stores a level's summary as the float64 array `voxcast_summary/<level>` `[z, y, x, 2]`.
fn write_summary(root: &Path, level_path: &str, s: &Summary, opts: &WriteOptions) -> Result<()> {
    let node = summary_path(level_path);
    let g = s.grid;
    let shape = [g[2], g[1], g[0], 2];
    let chunk = [g[2].min(64), g[1].min(64), g[0].min(64), 2];
    let mut o = opts.clone();
    o.compression = Compression::Zstd;
    let doc = array_document_nd(
        &o,
        &shape,
        &chunk,
        VoxelType::F64,
        &["z", "y", "x", "range"],
    );
    write_node(root, &node, &doc, opts.ngff)?;
    let fs = Arc::new(FilesystemStore::new(root).map_err(|e| err(root, e.to_string()))?);
    let info = metadata::parse_array(&doc).map_err(|e| err(root, e))?;
    let level = make_level(root, &fs, &node, info, [2, 1, 0], [1.0; 3], [0.0; 3])?;
    let flat: Vec<f64> = s.ranges.iter().flat_map(|r| [r[0], r[1]]).collect();
    let subset = zarrs::array::ArraySubset::new_with_ranges(&[0..g[2], 0..g[1], 0..g[0], 0..2]);
    level
        .array
        .store_array_subset(&subset, &flat[..])
        .map_err(|e| err(root, format!("{node}: {e}")))
}
