//! Stores larger than memory on the command line: `--memory-budget`, `--bricked`, and the rule
//! that renders a store level from bricks read on demand instead of reading it whole.
//!
//! The rule: a store's full-resolution level is read into memory when its voxels take at most
//! half the memory budget (the other half is the renderer's structures and the image);
//! otherwise, or with `--bricked`, it is rendered from bricks held to the budget. The GPU
//! path needs the volume in memory and says so.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use voxcast::brick::BrickCache;
use voxcast::scene::{Backend, VolumeFacts};
use voxcast::{Renderer, Scene};
use voxcast_zarr::{LevelSource, Store};

use crate::overrides::Overrides;

/// The bricking options of `render` and `bench`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct BrickArgs {
    /// Memory budget (2GiB, 512MiB): a store level over half of it renders from bricks read
    /// on demand, within it. Default: three quarters of the RAM.
    #[arg(long, value_name = "SIZE")]
    pub memory_budget: Option<String>,
    /// Render a store from bricks even when its level would fit in memory.
    #[arg(long)]
    pub bricked: bool,
    /// Brick edge in cells, a power of two (default: the store's chunk edge when it is one
    /// between 16 and 256, else 64).
    #[arg(long, value_name = "CELLS")]
    pub brick_size: Option<usize>,
}

/// A store opened for bricked rendering.
pub struct Bricked {
    /// The scene, overrides applied.
    pub scene: Scene,
    /// The renderer over the store's bricks.
    pub renderer: Renderer,
    /// Time spent opening the store (metadata, summary, and the level the automatic scene
    /// was chosen from).
    pub load: Duration,
}

/// The store `path` names directly, or that the scene file `path` names as its volume.
fn store_of(path: &Path) -> Result<Option<(PathBuf, Option<Scene>)>> {
    if voxcast_zarr::is_store(path) {
        return Ok(Some((path.to_path_buf(), None)));
    }
    if crate::input::kind(Some(path), false)? != crate::input::Kind::Scene {
        return Ok(None);
    }
    let scene = Scene::load(path)?;
    Ok(scene
        .volume_path()
        .filter(|p| voxcast_zarr::is_store(p))
        .map(|p| (p, Some(scene))))
}

/// Opens `path` for bricked rendering when it is a store (or a scene naming one) that the
/// rule sends to bricks; `None` when it renders the ordinary way.
pub fn open(
    path: Option<&Path>,
    args: &BrickArgs,
    overrides: &Overrides,
    threads: usize,
) -> Result<Option<Bricked>> {
    let Some(path) = path else {
        return Ok(None);
    };
    let Some((store_path, scene)) = store_of(path)? else {
        if args.bricked {
            bail!(
                "--bricked: {} is not an OME-Zarr or Zarr store (nor a scene naming one)",
                path.display()
            );
        }
        return Ok(None);
    };
    let budget = crate::store::memory_budget(args.memory_budget.as_deref())?;
    let t = Instant::now();
    let store = Store::open(&store_path)?;
    for w in &store.warnings {
        eprintln!("voxcast: warning: {}: {w}", store_path.display());
    }
    let level = store.level(0)?.clone();
    if !args.bricked && level.bytes() <= budget as u128 / 2 {
        return Ok(None);
    }
    let mut scene = match scene {
        Some(s) => s,
        None => automatic_scene(&store, &store_path, budget)?,
    };
    overrides.apply(&mut scene)?;
    scene
        .validate()
        .context("after the command-line overrides")?;
    match scene.render.backend {
        Backend::Gpu => bail!(
            "render.backend gpu: level 0 of {} is {:.1} GiB, more than half the {:.1} GiB memory budget, and the GPU path needs the volume in memory; render on the CPU (--backend cpu), which streams bricks, or raise --memory-budget",
            store_path.display(),
            level.bytes() as f64 / (1u64 << 30) as f64,
            budget as f64 / (1u64 << 30) as f64
        ),
        Backend::Auto => eprintln!(
            "voxcast: note: rendering {} from bricks on the CPU (the GPU path needs the volume in memory)",
            store_path.display()
        ),
        Backend::Cpu => {}
    }
    let size = args.brick_size.unwrap_or_else(|| {
        let c = level.chunk;
        let edge = c[0];
        if c.iter().all(|&e| e == edge) && edge.is_power_of_two() && (16..=256).contains(&edge) {
            edge as usize
        } else {
            64
        }
    });
    let source = Arc::new(LevelSource::new(level)?);
    let cache = BrickCache::new(source, size, scene.render.interpolation, budget)
        .context("--memory-budget")?;
    eprintln!(
        "voxcast: {} level 0 from bricks of {size}³ cells ({} bricks) within {:.0} MiB",
        store_path.display(),
        cache.layout().count(),
        budget as f64 / (1u64 << 20) as f64
    );
    let renderer = Renderer::new_bricked(&scene, Arc::new(cache), threads)?;
    Ok(Some(Bricked {
        scene,
        renderer,
        load: t.elapsed(),
    }))
}

/// The automatic scene of a store, chosen from the finest level that takes at most an eighth
/// of the budget (and 256 MiB): its histogram stands for level 0's.
fn automatic_scene(store: &Store, path: &Path, budget: u64) -> Result<Scene> {
    let cap = (budget / 8).min(256 << 20) as u128;
    let k = (0..store.levels.len())
        .find(|&k| store.levels[k].bytes() <= cap)
        .with_context(|| {
            format!(
                "{}: no level fits {} MiB to choose the transfer function from; give a scene file",
                path.display(),
                cap >> 20
            )
        })?;
    let proxy = store.read_level(k, budget)?;
    let source = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    let automatic = Scene::automatic(&source, &proxy, &VolumeFacts::default(), None);
    for note in &automatic.notes {
        eprintln!("voxcast: {note}");
    }
    if k > 0 {
        eprintln!("voxcast: (the transfer function was chosen from level {k}'s histogram)");
    }
    Ok(automatic.scene)
}

/// Peak resident set size of this process so far (getrusage), in bytes.
pub fn peak_rss() -> u64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let ok = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) } == 0;
    // Linux reports ru_maxrss in KiB.
    if ok {
        usage.ru_maxrss.max(0) as u64 * 1024
    } else {
        0
    }
}
