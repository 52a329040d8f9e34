//! `voxcast render --distributed` under `mpirun`: one frame over MPI's ranks, each holding
//! only its box of the volume, composited sort-last (see docs/distributed.md).

use std::path::Path;

use anyhow::Result;

/// The distributed flags of `voxcast render` (and `bench`).
#[derive(clap::Args, Clone, Debug)]
pub struct DistributedArgs {
    /// Render across the ranks of an MPI job (`mpirun -np N voxcast render SCENE
    /// --distributed`); needs a voxcast built with `--features mpi`.
    #[arg(long)]
    pub distributed: bool,
    /// Compositing: radix-k (groups of up to 8), binary-swap (a power of two of ranks), or
    /// direct-send.
    #[arg(long, default_value = "radix-k", value_parser = ["radix-k", "binary-swap", "direct-send"])]
    pub schedule: String,
    /// Seconds a rank waits on another before it stops the job.
    #[arg(long, default_value_t = 300.0)]
    pub mpi_timeout: f64,
}

#[cfg_attr(not(feature = "mpi"), allow(dead_code))]
impl DistributedArgs {
    /// The compositing schedule named by `--schedule`.
    pub fn schedule(&self) -> voxcast_mpi::Schedule {
        match self.schedule.as_str() {
            "binary-swap" => voxcast_mpi::Schedule::BinarySwap,
            "direct-send" => voxcast_mpi::Schedule::DirectSend,
            _ => voxcast_mpi::Schedule::RadixK(8),
        }
    }
}

#[cfg_attr(not(feature = "mpi"), allow(dead_code))]
/// The scene and where each rank reads its box from: a generator generates only the box; a
/// file is read whole, then cut to the box (see docs/distributed.md).
pub fn open(
    path: Option<&Path>,
    demo: bool,
    overrides: &crate::overrides::Overrides,
) -> Result<(voxcast::Scene, Box<dyn voxcast_mpi::Source + Sync>)> {
    use crate::input::Kind;
    let kind = crate::input::kind(path, demo)?;
    let scene = match (kind, path) {
        (Kind::Scene, Some(p)) => Some(voxcast::Scene::load(p)?),
        (Kind::Demo, _) => Some(voxcast::Scene::demo()),
        _ => None,
    };
    if let Some(mut scene) = scene {
        let v = &scene.volume;
        let generator = voxcast::synthetic::Generator::from_name(&v.source);
        if let (Some(generator), None, None) = (generator, v.spacing, v.origin) {
            let dtype = match &v.dtype {
                None => voxcast::VoxelType::F32,
                Some(d) => voxcast::VoxelType::from_numpy_name(d)
                    .ok_or_else(|| anyhow::anyhow!("volume.dtype: unknown type '{d}'"))?,
            };
            let size = v.size.unwrap_or([41, 41, 41]);
            overrides.apply(&mut scene)?;
            scene.validate()?;
            let source = voxcast_mpi::frame::Generated {
                generator,
                size,
                dtype,
            };
            return Ok((scene, Box::new(source)));
        }
    }
    let opened = crate::input::open(path, demo, overrides)?;
    Ok((
        opened.scene,
        Box::new(voxcast_mpi::frame::InMemory(opened.volume)),
    ))
}

/// Renders the frame across the job's ranks; rank 0 writes `output`.
#[cfg(feature = "mpi")]
pub fn render(args: &crate::render::Args, output: &Path) -> Result<()> {
    use anyhow::Context;
    use std::time::Duration;
    let d = &args.distributed;
    let comm =
        voxcast_mpi::mpi_comm::MpiComm::init(Duration::from_secs_f64(d.mpi_timeout.max(1.0)))?;
    // Every rank opens the scene alike, so all fail alike.
    let (scene, source) = match open(args.scene.as_deref(), args.demo, &args.overrides) {
        Ok(v) => v,
        Err(e) => fail_together(comm, e),
    };
    match voxcast_mpi::render(&comm, &scene, source.as_ref(), d.schedule(), args.threads) {
        Ok(Some((image, stats))) => {
            let background = scene
                .image
                .composite_background
                .then(|| scene.image.background.map(|c| c as f32));
            image
                .write_png(output, background)
                .with_context(|| format!("writing {}", output.display()))?;
            let slowest = stats.iter().map(|s| s.render_ms).fold(0.0, f64::max);
            let composite = stats.iter().map(|s| s.composite_ms).fold(0.0, f64::max);
            let sent: u64 = stats.iter().map(|s| s.traffic.bytes).sum();
            eprintln!(
                "voxcast: wrote {} ({}×{}) on {} ranks: render {:.0} ms (slowest rank), composite {:.1} ms, {} bytes sent",
                output.display(),
                image.width,
                image.height,
                stats.len(),
                slowest,
                composite,
                sent
            );
            Ok(())
        }
        Ok(None) => Ok(()),
        Err(e) => fail_together(comm, e.into()),
    }
}

/// Ends every rank on an error they all share: rank 0 says it, then tells the others to exit
/// (had they exited first, `mpirun` would have ended rank 0 before it spoke).
#[cfg(feature = "mpi")]
fn fail_together(comm: voxcast_mpi::mpi_comm::MpiComm, e: anyhow::Error) -> ! {
    use voxcast_mpi::Comm;
    if comm.rank() == 0 {
        eprintln!("voxcast: error: {e:#}");
    }
    let _ = comm.broadcast(&[]);
    // MPI_Finalize: no rank leaves before the others are done with MPI.
    drop(comm);
    std::process::exit(1)
}

/// Without MPI there are no ranks to render across.
#[cfg(not(feature = "mpi"))]
pub fn render(_args: &crate::render::Args, _output: &Path) -> Result<()> {
    anyhow::bail!(
        "--distributed needs a voxcast built with MPI: cargo build --release -p voxcast-cli --features mpi, then mpirun -np N target/release/voxcast render SCENE --distributed"
    )
}
