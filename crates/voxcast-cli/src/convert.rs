//! `voxcast convert IN OUT`: rewrites a volume as NRRD, NIfTI or NumPy, keeping type and
//! geometry. The output is written atomically and may never be the input.

use std::path::PathBuf;

use anyhow::{Context, Result};

/// Arguments of `voxcast convert`.
#[derive(clap::Args)]
pub struct Args {
    /// The volume to read (any format voxcast reads).
    pub input: PathBuf,
    /// The file to write: .nrrd, .nii, .nii.gz or .npy.
    pub output: PathBuf,
    /// NRRD: gzip-compress the voxels.
    #[arg(long)]
    pub gzip: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let file = voxcast_io::read(&args.input, &voxcast_io::ReadOptions::default())?;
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
