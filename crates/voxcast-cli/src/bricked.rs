//! Stores larger than memory on the command line: `--memory-budget`, `--bricked`, and the rule
//! that renders a store level from bricks read on demand instead of reading it whole.
//!
//! The rule: a store's full-resolution level is read into memory when its voxels take at most
//! half the memory budget (the other half is the renderer's structures and the image);
//! otherwise, or with `--bricked`, or with a level of detail other than level 0
//! (`render.lod`, `--lod`), it is rendered from bricks held to the budget. The budget is
//! `--memory-budget`, else the scene's `render.memory_budget`, else three quarters of the
//! RAM. The GPU path needs the volume in memory and says so.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use voxcast::brick::{BrickCache, BrickSource};
use voxcast::scene::{Backend, ByteSize, Lod, VolumeFacts};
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
    /// Level of detail: auto (per brick, the coarsest level whose voxels cover about a
    /// pixel) or a level, 0 the finest (overrides the scene's render.lod).
    #[arg(long, value_name = "auto|LEVEL")]
    pub lod: Option<String>,
}

impl BrickArgs {
    /// `--memory-budget` parsed, if given.
    fn budget(&self) -> Result<Option<u64>> {
        self.memory_budget
            .as_deref()
            .map(|s| crate::store::parse_bytes(s).context("--memory-budget"))
            .transpose()
    }

    /// `--lod` parsed (as the scene key is), if given.
    fn lod(&self) -> Result<Option<Lod>> {
        self.lod
            .as_deref()
            .map(|s| {
                serde_json::from_value::<Lod>(serde_json::Value::String(s.to_string()))
                    .map_err(|e| anyhow::anyhow!("--lod: {e}"))
            })
            .transpose()
    }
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

/// A store's levels opened as bricks, before any renderer.
pub struct StoreBricks {
    /// The scene, overrides applied.
    pub scene: Scene,
    /// The bricks of the levels it renders from, within the budget.
    pub cache: Arc<BrickCache>,
    /// The store.
    pub store: Store,
    /// Where it is.
    pub path: PathBuf,
    /// The memory budget, bytes.
    pub budget: u64,
    /// Time spent opening it.
    pub load: Duration,
}

/// Opens `path` for bricked rendering when it is a store (or a scene naming one) that the
/// rule sends to bricks; `None` when it renders the ordinary way.
pub fn open(
    path: Option<&Path>,
    args: &BrickArgs,
    overrides: &Overrides,
    threads: usize,
) -> Result<Option<Bricked>> {
    let Some(StoreBricks {
        scene,
        cache,
        path: store_path,
        store,
        budget,
        load,
    }) = open_cache(path, args, overrides, false)?
    else {
        return Ok(None);
    };
    let level = &store.levels[0];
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
    let t = Instant::now();
    let renderer = Renderer::new_bricked(&scene, cache, threads)?;
    Ok(Some(Bricked {
        scene,
        renderer,
        load: load + t.elapsed(),
    }))
}

/// [`open`] without the renderer: the scene and the bricks of a store the rule sends to
/// bricks (`None` otherwise). With `all_levels`, every level of the store is in the cache
/// (progressive frames draw missing bricks from coarser ones); else level 0 alone for
/// `render.lod` 0.
pub fn open_cache(
    path: Option<&Path>,
    args: &BrickArgs,
    overrides: &Overrides,
    all_levels: bool,
) -> Result<Option<StoreBricks>> {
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
    let flag = args.budget()?;
    let budget = match flag.or(scene
        .as_ref()
        .and_then(|s| s.render.memory_budget.map(|b| b.0)))
    {
        Some(b) => b,
        None => crate::store::memory_budget(None)?,
    };
    let lod = match args.lod()? {
        Some(l) => l,
        None => scene.as_ref().map_or(Lod::default(), |s| s.render.lod),
    };
    let t = Instant::now();
    let store = Store::open(&store_path)?;
    for w in &store.warnings {
        eprintln!("voxcast: warning: {}: {w}", store_path.display());
    }
    let level = store.level(0)?.clone();
    if !args.bricked && lod.is_finest() && level.bytes() <= budget as u128 / 2 {
        return Ok(None);
    }
    let mut scene = match scene {
        Some(s) => s,
        None => automatic_scene(&store, &store_path, budget)?,
    };
    overrides.apply(&mut scene)?;
    scene.render.lod = lod;
    if let Some(b) = flag {
        scene.render.memory_budget = Some(ByteSize(b));
    }
    scene
        .validate()
        .context("after the command-line overrides")?;
    let size = args.brick_size.unwrap_or_else(|| {
        let c = level.chunk;
        let edge = c[0];
        if c.iter().all(|&e| e == edge) && edge.is_power_of_two() && (16..=256).contains(&edge) {
            edge as usize
        } else {
            64
        }
    });
    // Level 0 alone, or, for another level of detail, every level (a fixed coarse level
    // draws a progressive frame's missing bricks from the coarser ones).
    let count = if lod.is_finest() && !all_levels {
        1
    } else {
        store.levels.len()
    };
    if let Some(l) = lod.fixed().filter(|&l| l >= store.levels.len()) {
        bail!(
            "render.lod: level {l}, but {} has {} levels (0 = the finest)",
            store_path.display(),
            store.levels.len()
        );
    }
    let sources = store.levels[..count]
        .iter()
        .map(|l| Ok(Arc::new(LevelSource::new(l.clone())?) as Arc<dyn BrickSource>))
        .collect::<Result<Vec<_>>>()?;
    let cache = BrickCache::new_levels(sources, size, scene.render.interpolation, budget)
        .context("--memory-budget")?;
    let levels = match lod.fixed() {
        Some(l) => format!("level {l}"),
        None => format!("levels 0–{} (lod auto)", count - 1),
    };
    eprintln!(
        "voxcast: {} {levels} from bricks of {size}³ cells ({} bricks) within {:.0} MiB",
        store_path.display(),
        (0..count)
            .map(|l| cache.layout_of(l).count())
            .sum::<usize>(),
        budget as f64 / (1u64 << 20) as f64
    );
    Ok(Some(StoreBricks {
        scene,
        cache: Arc::new(cache),
        store,
        path: store_path,
        budget,
        load: t.elapsed(),
    }))
}

/// The finest level of a store that takes at most an eighth of the budget (and 256 MiB),
/// read into memory: it stands for level 0 where voxels must be at hand (the automatic
/// scene's histogram, the viewer's slices).
pub fn proxy_level(store: &Store, path: &Path, budget: u64) -> Result<(usize, voxcast::Volume)> {
    let cap = (budget / 8).min(256 << 20) as u128;
    let k = (0..store.levels.len())
        .find(|&k| store.levels[k].bytes() <= cap)
        .with_context(|| {
            format!(
                "{}: no level fits {} MiB to stand in for level 0; give a scene file",
                path.display(),
                cap >> 20
            )
        })?;
    Ok((k, store.read_level(k, budget)?))
}

/// The automatic scene of a store, chosen from [`proxy_level`]: its histogram stands for
/// level 0's.
fn automatic_scene(store: &Store, path: &Path, budget: u64) -> Result<Scene> {
    let (k, proxy) = proxy_level(store, path, budget)?;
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
