//! `voxcast convert IN OUT`: rewrites a volume as NRRD, NIfTI or NumPy, keeping type and
//! geometry; a Zarr/OME-Zarr store as input exports one level (`--level`), and an output
//! ending in `.zarr` writes an OME-Zarr pyramid. Outputs are written atomically and may never
//! be the input.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use voxcast_io::Format;

use crate::store::PyramidArgs;

/// Arguments of `voxcast convert`.
#[derive(clap::Args)]
pub struct Args {
    /// The volume to read (any format voxcast reads, or a Zarr / OME-Zarr store).
    pub input: PathBuf,
    /// The file to write: .nrrd, .nii, .nii.gz, .npy, or an OME-Zarr store (.zarr).
    pub output: PathBuf,
    /// NRRD: gzip-compress the voxels.
    #[arg(long)]
    pub gzip: bool,
    /// A store input: the level to export (0 = full resolution).
    #[arg(long, default_value_t = 0)]
    pub level: usize,
    /// The most memory the voxels may take (e.g. 2GiB; default three quarters of the RAM).
    /// Inputs that cannot be read by ranges are refused above it.
    #[arg(long)]
    pub memory_budget: Option<String>,
    #[command(flatten)]
    pub pyramid: PyramidArgs,
}

/// Is `path` an OME-Zarr / Zarr output (by its name)?
fn is_zarr_name(path: &Path) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    name.ends_with(".zarr") || name.ends_with(".zarr/")
}

/// Can voxcast-io memory-map this input (so it streams through the page cache instead of
/// taking memory)? Raw, NRRD with raw encoding, uncompressed NIfTI and `.npy` in native
/// byte order; the reader decides the details and reads the others into memory.
fn streams(path: &Path, format: Format) -> bool {
    let name = path.to_string_lossy().to_lowercase();
    match format {
        Format::Raw | Format::Npy => true,
        Format::Nifti1 | Format::Nifti2 => !name.ends_with(".gz"),
        Format::Nrrd | Format::MetaImage => true,
        _ => false,
    }
}

/// Bytes of a file or, for a folder (DICOM, slices), of the files in it.
fn input_bytes(path: &Path) -> u64 {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => std::fs::read_dir(path)
            .map(|d| {
                d.filter_map(|e| e.ok()?.metadata().ok())
                    .filter(|m| m.is_file())
                    .map(|m| m.len())
                    .sum()
            })
            .unwrap_or(0),
        Ok(m) => m.len(),
        Err(_) => 0,
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let budget = crate::store::memory_budget(args.memory_budget.as_deref())?;
    if voxcast_zarr::is_store(&args.input) {
        if is_zarr_name(&args.output) {
            bail!("store to store: convert a level to a file first, or render the store directly");
        }
        let volume = crate::store::read_level(&args.input, args.level, budget)?;
        let opts = voxcast_io::WriteOptions {
            compress: args.gzip,
            inputs: vec![args.input.clone()],
        };
        voxcast_io::write(&args.output, &volume, &opts)
            .with_context(|| format!("writing {}", args.output.display()))?;
        let g = volume.grid();
        eprintln!(
            "voxcast: wrote {} ({} {}×{}×{}, level {} of the store)",
            args.output.display(),
            volume.data().voxel_type(),
            g.dims[0],
            g.dims[1],
            g.dims[2],
            args.level
        );
        return Ok(());
    }
    if args.level != 0 {
        bail!(
            "--level applies to a Zarr store input; {} is not one",
            args.input.display()
        );
    }
    let read_opts = voxcast_io::ReadOptions::default();
    if is_zarr_name(&args.output) {
        let format = voxcast_io::detect(&args.input, &read_opts)?;
        let size = input_bytes(&args.input);
        if !streams(&args.input, format) && size > budget {
            bail!(
                "{}: {} input is read whole into memory ({} bytes on disk, more once decoded) and the budget is {budget} bytes; \
                 convert it to NRRD, uncompressed NIfTI or .npy first (those stream by ranges), or raise --memory-budget",
                args.input.display(),
                format.name(),
                size
            );
        }
        let file = voxcast_io::read(&args.input, &read_opts)?;
        for w in &file.warnings {
            eprintln!("voxcast: warning: {}: {w}", args.input.display());
        }
        if file.volume.channel_count() > 1 {
            bail!(
                "{}: {} channels; voxcast writes single-channel OME-Zarr stores: convert to .nrrd to keep the channels",
                args.input.display(),
                file.volume.channel_count()
            );
        }
        if !is_identity(&file.volume.grid().direction) {
            eprintln!(
                "voxcast: warning: {}: OME-NGFF has no rotation: the grid axes are written as x, y, z and the direction is dropped",
                args.input.display()
            );
        }
        let name = args
            .input
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "image".into());
        let unit = file.oriented.then(|| "millimeter".to_string());
        let opts = args.pyramid.options(&name, unit)?;
        let start = std::time::Instant::now();
        let w = voxcast_zarr::write_volume(&file.volume, &args.output, opts)
            .with_context(|| format!("writing {}", args.output.display()))?;
        let g = file.volume.grid();
        let secs = start.elapsed().as_secs_f64();
        eprintln!(
            "voxcast: wrote {} ({} {}×{}×{}, {} levels, {} of {} level-0 chunks stored, from {}) in {secs:.1} s ({:.0} MB/s)",
            w.path.display(),
            file.volume.data().voxel_type(),
            g.dims[0],
            g.dims[1],
            g.dims[2],
            w.levels,
            w.stored,
            w.chunks,
            file.format_name(),
            file.volume.bytes() as f64 / 1e6 / secs.max(1e-9)
        );
        return Ok(());
    }
    let file = voxcast_io::read(&args.input, &read_opts)?;
    for w in &file.warnings {
        eprintln!("voxcast: warning: {}: {w}", args.input.display());
    }
    let opts = voxcast_io::WriteOptions {
        compress: args.gzip,
        inputs: vec![args.input.clone()],
    };
    voxcast_io::write(&args.output, &file.volume, &opts)
        .with_context(|| format!("writing {}", args.output.display()))?;
    let g = file.volume.grid();
    eprintln!(
        "voxcast: wrote {} ({} {}×{}×{}, from {})",
        args.output.display(),
        file.volume.data().voxel_type(),
        g.dims[0],
        g.dims[1],
        g.dims[2],
        file.format_name()
    );
    Ok(())
}

/// Is a direction matrix the identity?
fn is_identity(d: &[[f64; 3]; 3]) -> bool {
    (0..3).all(|i| (0..3).all(|j| (d[i][j] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-9))
}
