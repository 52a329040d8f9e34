//! `voxcast view`: the interactive viewer — a local server for one page that renders the
//! volume live (see the `voxcast-view` crate).

use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use voxcast::scene::Backend;
use voxcast::transfer::import::PresetFile;
use voxcast_view::{BackendChoice, Viewer, ViewerConfig};

use crate::bricked::BrickArgs;
use crate::overrides::Overrides;

/// Arguments of `voxcast view`.
#[derive(clap::Args)]
pub struct Args {
    /// A scene file (JSON), a volume file or a DICOM folder.
    pub input: Option<PathBuf>,
    /// View the built-in Marschner–Lobb demo.
    #[arg(long)]
    pub demo: bool,
    /// Port to listen on (0 = any free port).
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// Listen on this address instead of 127.0.0.1. Anyone who can reach it and has the
    /// printed URL can see the volume: use only on a network you trust.
    #[arg(long, value_name = "ADDR")]
    pub bind: Option<IpAddr>,
    /// Open the URL in the default browser.
    #[arg(long)]
    pub open: bool,
    /// Render threads per page (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[command(flatten)]
    pub overrides: Overrides,
    #[command(flatten)]
    pub bricks: BrickArgs,
}

/// Runs the command: serves until the process is stopped.
pub fn run(args: Args) -> Result<()> {
    // A store over the memory rule (as for `render`) is viewed from bricks of every level
    // (coarse passes draw from the coarser ones); its voxels at hand are a coarse level's.
    let mut overrides = args.overrides.clone();
    overrides.preset_files_for_list = true;
    let bricked = match args.demo {
        true => None,
        false => crate::bricked::open_cache(args.input.as_deref(), &args.bricks, &overrides, true)?,
    };
    let (scene, volume, bricks) = match bricked {
        Some(b) => {
            let (k, proxy) = crate::bricked::proxy_level(&b.store, &b.path, b.budget)?;
            eprintln!(
                "voxcast: the 3D view renders {} from bricks on the CPU; the histogram, slices and probe show level {k} ({:?})",
                b.path.display(),
                proxy.grid().dims
            );
            (b.scene, Arc::new(proxy), Some(b.cache))
        }
        None => {
            let opened = crate::input::open(args.input.as_deref(), args.demo, &overrides)?;
            (opened.scene, opened.volume, None)
        }
    };
    let ip = args.bind.unwrap_or(IpAddr::from([127, 0, 0, 1]));
    if ip.is_unspecified() {
        bail!("--bind {ip}: give the one address to listen on, not every address");
    }
    if !ip.is_loopback() {
        eprintln!(
            "voxcast: warning: listening on {ip}, not only this machine: anyone who can reach it \
             and has the URL (its token) can see this volume"
        );
    }
    let bricked = bricks.is_some();
    let mut config = ViewerConfig::new(scene.clone(), volume);
    config.bricks = bricks;
    config.bind = SocketAddr::new(ip, args.port);
    config.threads = args.threads;
    config.preset_files = overrides
        .preset_file
        .iter()
        .map(|f| PresetFile::read(f).with_context(|| format!("--preset-file {}", f.display())))
        .collect::<Result<_>>()?;
    config.backend = match scene.render.backend {
        _ if bricked => BackendChoice::Cpu,
        Backend::Cpu => BackendChoice::Cpu,
        Backend::Gpu => BackendChoice::Gpu,
        Backend::Auto => BackendChoice::Auto,
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the server's runtime")?;
    runtime.block_on(async {
        let viewer = Viewer::start(config).await?;
        let url = viewer.url();
        println!("{url}");
        eprintln!("voxcast: viewer at {url} (Ctrl-C stops it)");
        if args.open {
            open(&url);
        }
        viewer.wait().await;
        Ok(())
    })
}

/// Opens `url` in the desktop's browser, warning when there is none.
fn open(url: &str) {
    let opener = if cfg!(target_os = "macos") {
        "open"
    } else if cfg!(windows) {
        "explorer"
    } else {
        "xdg-open"
    };
    if let Err(e) = std::process::Command::new(opener).arg(url).spawn() {
        eprintln!("voxcast: warning: cannot open a browser ({opener}: {e}); open the URL yourself");
    }
}
