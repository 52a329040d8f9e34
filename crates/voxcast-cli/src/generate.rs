//! `voxcast generate SIGNAL --dims X,Y,Z --dtype T -o OUT.ome.zarr`: test volumes of any size,
//! written chunk by chunk in parallel into an OME-Zarr store with its pyramid.

use std::path::PathBuf;

use anyhow::{Context, Result};
use voxcast::VoxelType;
use voxcast_zarr::Signal;

use crate::store::PyramidArgs;

/// Arguments of `voxcast generate`.
#[derive(clap::Args)]
pub struct Args {
    /// The signal: marschner-lobb, sphere-shell or sparse-blobs.
    pub signal: String,
    /// Grid points per axis, `X,Y,Z`.
    #[arg(long)]
    pub dims: String,
    /// Voxel type: uint8, uint16, float32 or float64.
    #[arg(long, default_value = "uint16")]
    pub dtype: String,
    /// The store to write (`.ome.zarr`).
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub pyramid: PyramidArgs,
}

/// Parses `X,Y,Z`.
fn parse_dims(s: &str) -> Result<[u64; 3]> {
    let parts: Vec<u64> = s
        .split([',', 'x'])
        .map(|p| p.trim().parse::<u64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--dims: '{s}' is not X,Y,Z"))?;
    parts
        .try_into()
        .map_err(|_| anyhow::anyhow!("--dims: '{s}' needs three sizes X,Y,Z"))
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let signal = Signal::from_name(&args.signal).with_context(|| {
        format!(
            "unknown signal '{}' (one of {})",
            args.signal,
            Signal::NAMES.join(", ")
        )
    })?;
    let dims = parse_dims(&args.dims)?;
    let dtype = VoxelType::from_numpy_name(&args.dtype)
        .with_context(|| format!("--dtype: unknown type '{}'", args.dtype))?;
    let opts = args.pyramid.options(&args.signal, None)?;
    let start = std::time::Instant::now();
    let g = voxcast_zarr::generate(signal, dims, dtype, &args.output, opts)
        .with_context(|| format!("writing {}", args.output.display()))?;
    eprintln!(
        "voxcast: wrote {} ({} {}×{}×{}, {} levels, {} of {} level-0 chunks stored) in {:.1} s",
        g.path.display(),
        dtype,
        dims[0],
        dims[1],
        dims[2],
        g.levels,
        g.stored,
        g.chunks,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
