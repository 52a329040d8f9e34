//! Zarr / OME-Zarr stores on the command line: the memory budget, reading a level as a
//! volume, `info` of a store (every level), and the pyramid options of `convert`/`generate`.

use std::path::Path;

use anyhow::{bail, Context, Result};
use serde_json::json;
use voxcast::Volume;
use voxcast_zarr::{Compression, Levels, Ngff, Store, Summary, WriteOptions};

/// The pyramid options shared by `convert … OUT.ome.zarr` and `generate`.
#[derive(clap::Args, Clone, Debug)]
pub struct PyramidArgs {
    /// Chunk edge in voxels (the same on every axis).
    #[arg(long, default_value_t = 64)]
    pub chunk: u64,
    /// Levels: a number, or `auto` (halve until the volume fits one chunk).
    #[arg(long, default_value = "auto")]
    pub levels: String,
    /// Chunk compression: zstd, blosc or none.
    #[arg(long, default_value = "zstd")]
    pub codec: String,
    /// OME-NGFF version: 0.4 (Zarr v2) or 0.5 (Zarr v3).
    #[arg(long, default_value = "0.4")]
    pub ngff: String,
    /// A label map: coarser levels keep the most frequent value instead of the mean.
    #[arg(long)]
    pub labels: bool,
}

impl PyramidArgs {
    /// The writer's options.
    pub fn options(&self, name: &str, unit: Option<String>) -> Result<WriteOptions> {
        let levels =
            match self.levels.as_str() {
                "auto" => Levels::Auto,
                n => Levels::Count(n.parse::<usize>().ok().filter(|&n| n >= 1).with_context(
                    || format!("--levels: '{n}' is neither a positive number nor auto"),
                )?),
            };
        let compression = Compression::from_name(&self.codec)
            .with_context(|| format!("--codec: '{}' is not zstd, blosc or none", self.codec))?;
        let ngff = match self.ngff.as_str() {
            "0.4" => Ngff::V04,
            "0.5" => Ngff::V05,
            other => bail!("--ngff: '{other}' is not 0.4 or 0.5"),
        };
        Ok(WriteOptions {
            chunk: self.chunk,
            levels,
            compression,
            ngff,
            labels: self.labels,
            name: name.to_string(),
            unit,
        })
    }
}

/// Parses a byte count: `2GiB`, `512MiB`, `1.5G`, `800M`, `4096` (binary units either way),
/// as the scene's `render.memory_budget` is parsed.
pub fn parse_bytes(s: &str) -> Result<u64> {
    voxcast::scene::ByteSize::parse(s)
        .map(|b| b.0)
        .map_err(anyhow::Error::msg)
}

/// The memory budget: `--memory-budget` when given, else three quarters of the RAM.
pub fn memory_budget(arg: Option<&str>) -> Result<u64> {
    match arg {
        Some(s) => parse_bytes(s).context("--memory-budget"),
        None => Ok(total_memory() / 4 * 3),
    }
}

/// The machine's RAM (MemTotal), or 8 GiB when it cannot be read.
fn total_memory() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|m| {
            m.lines()
                .find(|l| l.starts_with("MemTotal:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map_or(8 << 30, |kb| kb * 1024)
}

/// Reads level `level` of a store as a volume (refused above `budget` bytes), printing the
/// store's warnings.
pub fn read_level(path: &Path, level: usize, budget: u64) -> voxcast::Result<Volume> {
    let store = Store::open(path)?;
    for w in &store.warnings {
        eprintln!("voxcast: warning: {}: {w}", path.display());
    }
    store.read_level(level, budget)
}

/// `voxcast info STORE`: the store and every level, without reading voxels beyond what the
/// per-brick summary needs (stored summaries are read; others are computed chunk by chunk).
pub fn info(path: &Path, as_json: bool) -> Result<()> {
    let store = Store::open(path)?;
    let kind = match (&store.kind, &store.ngff_version) {
        (voxcast_zarr::StoreKind::OmeZarr, Some(v)) => format!("OME-Zarr (NGFF {v})"),
        _ => "Zarr array".to_string(),
    };
    let mut levels = Vec::new();
    for (i, l) in store.levels.iter().enumerate() {
        let summary = Summary::load(l)?;
        let range = summary.value_range();
        levels.push(json!({
            "level": i,
            "path": l.path,
            "dims": l.dims,
            "chunk": l.chunk,
            "inner_chunk": l.inner_chunk,
            "chunks": l.chunk_grid(),
            "dtype": l.voxel_type.numpy_name(),
            "spacing": l.spacing,
            "origin": l.origin,
            "fill_value": l.fill,
            "zarr_format": l.zarr_format,
            "codecs": l.codecs,
            "bytes": l.bytes() as f64,
            "occupied_chunks": summary.occupied(),
            "min": range.map(|r| r[0]),
            "max": range.map(|r| r[1]),
            "summary": if Summary::stored(l)?.is_some() { "stored" } else { "computed" },
        }));
    }
    if as_json {
        let doc = json!({
            "source": path.display().to_string(),
            "format": kind,
            "name": store.name,
            "unit": store.unit,
            "window": store.window.map(|w| [w.start, w.end]),
            "levels": levels,
            "warnings": store.warnings,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!("source:      {} ({kind})", path.display());
    if let Some(n) = &store.name {
        println!("name:        {n}");
    }
    if let Some(u) = &store.unit {
        println!("unit:        {u}");
    }
    if let Some(w) = store.window {
        println!("window:      {} .. {} (omero)", w.start, w.end);
    }
    for (l, d) in store.levels.iter().zip(&levels) {
        let g = l.chunk_grid();
        println!(
            "level {}:     {} × {} × {} {} ('{}'), spacing {:?}, origin {:?}",
            d["level"], l.dims[0], l.dims[1], l.dims[2], l.voxel_type, l.path, l.spacing, l.origin
        );
        println!(
            "             chunks {:?} ({} × {} × {}, {} occupied), {}, Zarr v{}, fill {}, {:.1} MiB, range {} .. {} ({})",
            l.chunk,
            g[0],
            g[1],
            g[2],
            d["occupied_chunks"],
            l.codecs,
            l.zarr_format,
            l.fill,
            l.bytes() as f64 / (1u64 << 20) as f64,
            d["min"],
            d["max"],
            d["summary"].as_str().unwrap_or("")
        );
    }
    for w in &store.warnings {
        println!("warning:     {w}");
    }
    Ok(())
}
