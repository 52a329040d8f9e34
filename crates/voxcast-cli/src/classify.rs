//! `voxcast classify IN --materials K`: fits K materials and their neighbour mixtures to the
//! volume's histogram and writes each voxel's fractions (float32 `[z, y, x, K]` `.npy`), the
//! fitted model as JSON, optionally the most likely material per voxel and a plot of the fit.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use serde_json::json;
use voxcast::material::{self, Basis, Init, MaterialModel, Method, ValueBins};
use voxcast::Volume;

/// Arguments of `voxcast classify`.
#[derive(clap::Args)]
pub struct Args {
    /// The volume to classify (any format voxcast reads).
    pub input: PathBuf,
    /// How many pure materials to fit (1..=16).
    #[arg(long)]
    pub materials: usize,
    /// Where the fit starts: `auto` (the histogram's peaks) or `ct` (air, lung, fat, soft
    /// tissue, bone in Hounsfield units; K ≤ 5).
    #[arg(long, default_value = "auto")]
    pub init: String,
    /// The fractions to write: float32 `[z, y, x, K]`, C order, each voxel summing to 1
    /// (K × 4 bytes per voxel).
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Also write the fitted model (as printed) to this JSON file.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Also write the most likely material (0..K−1, uint8) per voxel as NRRD.
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Also draw the histogram with the fitted model as a PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// How fractions are read off the model: `model` (mixtures gated by the 3×3×3
    /// neighbourhood, the default), `value-only`, `gmm` (a plain Gaussian mixture's posterior,
    /// fitted without mixtures) or `threshold` (all of the nearest material): the last two
    /// are baselines.
    #[arg(long, default_value = "model")]
    pub method: String,
}

/// Runs `voxcast classify`.
pub fn run(a: Args) -> Result<()> {
    let init = match a.init.as_str() {
        "auto" => Init::Auto,
        "ct" => Init::Ct,
        other => bail!("--init: unknown start '{other}' (auto or ct)"),
    };
    let (method, basis) = match a.method.as_str() {
        "model" => (Method::Model, Basis::WithMixtures),
        "value-only" => (Method::ModelValueOnly, Basis::WithMixtures),
        "gmm" => (Method::PurePosterior, Basis::PureOnly),
        "threshold" => (Method::HardThreshold, Basis::WithMixtures),
        other => bail!("--method: unknown method '{other}' (model, value-only, gmm, threshold)"),
    };
    let inputs = [a.input.clone()];
    for out in [
        Some(&a.output),
        a.report.as_ref(),
        a.labels.as_ref(),
        a.plot.as_ref(),
    ]
    .into_iter()
    .flatten()
    {
        if std::fs::canonicalize(out)
            .is_ok_and(|o| std::fs::canonicalize(&a.input).is_ok_and(|i| i == o))
        {
            bail!("{}: refusing to overwrite the input", out.display());
        }
    }
    if a.materials == 0 || a.materials > 16 {
        bail!("--materials: must be 1..=16, got {}", a.materials);
    }
    let file = voxcast_io::read(&a.input, &voxcast_io::ReadOptions::default())?;
    for w in &file.warnings {
        eprintln!("voxcast: warning: {}: {w}", a.input.display());
    }
    let volume = file.volume;
    let voxels = volume.grid().voxel_count();
    let bytes = voxels as u128 * a.materials as u128 * 4;
    eprintln!(
        "classify: {} voxels, fractions {:.1} MiB ({} materials × 4 bytes per voxel)",
        voxels,
        bytes as f64 / (1u64 << 20) as f64,
        a.materials
    );
    let bytes = usize::try_from(bytes).context("the fractions do not fit in memory")?;
    let bins = ValueBins::of(&volume);
    let model = MaterialModel::fit(&bins, a.materials, init, basis)
        .with_context(|| format!("fitting {} materials to {}", a.materials, a.input.display()))?;
    let report = report_json(&a, &model, &volume);
    let text = serde_json::to_string_pretty(&report)?;
    println!("{text}");
    if let Some(p) = &a.report {
        voxcast::image::write_atomically(p, |w| writeln!(w, "{text}"))?;
    }
    let fractions = material::classify(&volume, &model, method);
    debug_assert_eq!(fractions.len() * 4, bytes);
    let [nx, ny, nz] = volume.grid().dims;
    voxcast::image::write_atomically(&a.output, |w| {
        write_npy_f32(w, &[nz, ny, nx, a.materials], &fractions)
    })?;
    if let Some(p) = &a.labels {
        let labels = material::labels(&fractions, a.materials);
        let v = Volume::from_vec(*volume.grid(), labels)?;
        let opts = voxcast_io::WriteOptions {
            compress: true,
            inputs: inputs.to_vec(),
        };
        voxcast_io::write(p, &v, &opts)?;
    }
    if let Some(p) = &a.plot {
        material::plot::plot(&bins, &model, 900, 360).write_png(p, None)?;
    }
    Ok(())
}

/// The fitted model as the report prints it: per material its mean, spread, pure share and
/// share of the volume; the mixtures' shares (`materials` and `mixture_shares` are the keys a
/// scene's `transfer_function.materials` takes).
fn report_json(a: &Args, model: &MaterialModel, volume: &Volume) -> serde_json::Value {
    let shares = model.volume_shares();
    json!({
        "input": a.input.display().to_string(),
        "dims": volume.grid().dims,
        "init": a.init,
        "method": a.method,
        "materials": model.materials.iter().zip(&shares).map(|(m, v)| json!({
            "mean": m.mean,
            "sigma": m.sigma,
            "share": m.share,
            "volume_share": v,
        })).collect::<Vec<_>>(),
        "mixture_shares": model.mixture_shares,
        "fractions": {
            "path": a.output.display().to_string(),
            "shape": [volume.grid().dims[2], volume.grid().dims[1], volume.grid().dims[0], model.k()],
            "dtype": "float32",
        },
    })
}

/// Writes a float32 NumPy array (format 1.0, little-endian, C order).
fn write_npy_f32(w: &mut dyn Write, shape: &[usize], values: &[f32]) -> std::io::Result<()> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let mut header = format!(
        "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}), }}",
        if dims.len() == 1 {
            format!("{},", dims[0])
        } else {
            dims.join(", ")
        }
    );
    // Magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    w.write_all(b"\x93NUMPY\x01\x00")?;
    w.write_all(&(header.len() as u16).to_le_bytes())?;
    w.write_all(header.as_bytes())?;
    let mut buf = Vec::with_capacity(1 << 20);
    for chunk in values.chunks(1 << 18) {
        buf.clear();
        for v in chunk {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        w.write_all(&buf)?;
    }
    Ok(())
}
