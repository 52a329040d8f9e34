//! `voxcast bench`: frame times of a scene after a warm-up, and the time to the first image.
//!
//! The last line printed is read by scripts; keep its form:
//! `voxcast median_ms=… min_ms=… frames=N Msamples_per_s=…`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;

use crate::backend::{self, AnyRenderer};
use crate::overrides::Overrides;

/// Arguments of `voxcast bench`.
#[derive(clap::Args)]
pub struct Args {
    /// A scene file (JSON), or a volume file or folder (with the defaults `render` chooses).
    pub scene: Option<PathBuf>,
    /// Benchmark the built-in demo.
    #[arg(long)]
    pub demo: bool,
    /// Timed frames.
    #[arg(long, default_value_t = 7)]
    pub frames: usize,
    /// Untimed frames first.
    #[arg(long, default_value_t = 2)]
    pub warmup: usize,
    /// Render threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Write the results as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Also write the last frame as a PNG (composited over the background).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub overrides: Overrides,
    #[command(flatten)]
    pub bricks: crate::bricked::BrickArgs,
}

#[derive(Serialize)]
struct Report {
    scene: String,
    width: u32,
    height: u32,
    threads: usize,
    frames: usize,
    warmup: usize,
    first_image_ms: f64,
    load_ms: f64,
    prepare_ms: f64,
    median_ms: f64,
    min_ms: f64,
    max_ms: f64,
    times_ms: Vec<f64>,
    samples_per_frame: u64,
    msamples_per_s: f64,
    backend: String,
    /// The CPU's model name (CPUID brand string on x86-64, /proc/cpuinfo elsewhere).
    cpu_model: String,
    /// The SIMD extensions detected at run time (`voxcast::render::cpu_features`).
    cpu_features: Vec<&'static str>,
    /// The CPU inner loop the frames ran (`scalar`, `runs-avx2`, `packets-avx2`); for the
    /// GPU backend, the one its CPU side would run.
    kernel: &'static str,
    volume_bytes: usize,
    extra_bytes: usize,
    /// Bytes per structure beyond the volume (`Renderer::memory`).
    memory: std::collections::BTreeMap<&'static str, usize>,
    /// PARC's per-frame depth-bound pass alone, median over `frames` (with `parc`).
    parc_ms: Option<f64>,
    acceleration: Vec<&'static str>,
    occupancy_fill: Option<f64>,
    effective_scene: serde_json::Value,
    /// Peak resident set size of the process (getrusage), bytes.
    peak_rss_bytes: u64,
    /// The brick cache after the frames, for a store rendered from bricks.
    bricks: Option<BrickReport>,
}

/// What a bricked render's cache did.
#[derive(Serialize)]
struct BrickReport {
    budget_bytes: u64,
    brick_size: usize,
    bricks: usize,
    reads: u64,
    read_bytes: u64,
    evictions: u64,
    resident: usize,
    charged_bytes: u64,
    peak_charged_bytes: u64,
    decoded_reserved_bytes: u64,
    chunk_decodes: u64,
    chunk_hits: u64,
    /// Per level: the bricks of the base level drawn from it this frame (`render.lod`).
    lod_bricks: Vec<usize>,
}

/// The median of sorted, non-empty `v`.
fn median_of(v: &[f64]) -> f64 {
    if v.len() % 2 == 1 {
        v[v.len() / 2]
    } else {
        0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2])
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(args.frames >= 1, "--frames must be at least 1");
    let t0 = Instant::now();
    let path = args.scene.as_deref();
    let (scene, mut renderer, load_ms) =
        match crate::bricked::open(path, &args.bricks, &args.overrides, args.threads)? {
            Some(b) => (
                b.scene,
                AnyRenderer::Cpu(b.renderer),
                b.load.as_secs_f64() * 1e3,
            ),
            None => {
                let opened = crate::input::open(path, args.demo, &args.overrides)?;
                let load_ms = opened.load.as_secs_f64() * 1e3;
                let r = backend::open(&opened.scene, opened.volume, args.threads)?;
                (opened.scene, r, load_ms)
            }
        };
    let prepare_ms = t0.elapsed().as_secs_f64() * 1e3 - load_ms;
    let first = renderer.render(None)?;
    let first_image_ms = t0.elapsed().as_secs_f64() * 1e3;
    for _ in 1..args.warmup {
        renderer.render(None)?;
    }
    let mut times = Vec::with_capacity(args.frames);
    let mut last = first;
    for _ in 0..args.frames {
        let t = Instant::now();
        last = renderer.render(None)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let median = median_of(&sorted);
    // PARC's per-view work, timed on its own (it is also inside every frame above).
    let parc_ms = renderer.cpu().and_then(|cpu| cpu.depth_bounds()).map(|_| {
        let mut t: Vec<f64> = (0..args.frames)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(renderer.engine().depth_bounds());
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        t.sort_by(f64::total_cmp);
        median_of(&t)
    });
    let msamples = last.samples as f64 / (median / 1e3) / 1e6;
    let threads = if args.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        args.threads
    };
    let name = args
        .scene
        .as_ref()
        .map_or("demo".to_string(), |p| p.display().to_string());
    if let Some(out) = &args.out {
        let bg = scene.image.background.map(|c| c as f32);
        last.image
            .write_png(out, Some(bg))
            .with_context(|| format!("writing {}", out.display()))?;
    }
    let report = Report {
        scene: name.clone(),
        width: scene.image.width,
        height: scene.image.height,
        threads,
        frames: args.frames,
        warmup: args.warmup,
        first_image_ms,
        load_ms,
        prepare_ms,
        median_ms: median,
        min_ms: sorted[0],
        max_ms: sorted[sorted.len() - 1],
        times_ms: times,
        samples_per_frame: last.samples,
        msamples_per_s: msamples,
        backend: renderer.describe(),
        cpu_model: cpu_model(),
        cpu_features: voxcast::render::cpu_features(),
        kernel: renderer.engine().kernel().name(),
        volume_bytes: renderer.engine().volume().bytes(),
        extra_bytes: renderer.extra_bytes(),
        memory: renderer.memory().into_iter().collect(),
        parc_ms,
        acceleration: scene.render.acceleration.names(),
        occupancy_fill: renderer.engine().occupancy_fill(),
        effective_scene: serde_json::to_value(&scene)?,
        peak_rss_bytes: crate::bricked::peak_rss(),
        bricks: renderer.engine().brick_cache().map(|c| {
            let st = c.stats();
            BrickReport {
                budget_bytes: c.budget(),
                brick_size: c.layout().size,
                bricks: c.layout().count(),
                reads: st.reads,
                read_bytes: st.read_bytes,
                evictions: st.evictions,
                resident: st.resident,
                charged_bytes: st.bytes,
                peak_charged_bytes: st.peak_bytes,
                decoded_reserved_bytes: st.decoded_reserved,
                chunk_decodes: st.decodes,
                chunk_hits: st.decode_hits,
                lod_bricks: {
                    let mut n = vec![0; c.levels()];
                    for l in renderer.engine().lod_levels().unwrap_or_default() {
                        n[l as usize] += 1;
                    }
                    n
                },
            }
        }),
    };
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        voxcast::image::write_atomically(path, |w| w.write_all(text.as_bytes()))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    println!(
        "scene={name} backend={} size={}x{} threads={threads} accel={} samples_per_frame={} first_image_ms={first_image_ms:.1} (load {load_ms:.1}, prepare {prepare_ms:.1}) extra_bytes={}",
        report.backend,
        report.width,
        report.height,
        if report.acceleration.is_empty() { "none".to_string() } else { report.acceleration.join(",") },
        report.samples_per_frame,
        report.extra_bytes
    );
    let memory: Vec<String> = renderer
        .memory()
        .iter()
        .filter(|m| m.1 > 0)
        .map(|(name, bytes)| format!("{name}={bytes}"))
        .collect();
    println!(
        "cpu={:?} features={} kernel={}",
        report.cpu_model,
        report.cpu_features.join(","),
        report.kernel
    );
    println!(
        "memory_bytes volume={} {}{} peak_rss={}",
        report.volume_bytes,
        memory.join(" "),
        parc_ms.map_or(String::new(), |ms| format!(" parc_ms={ms:.2}")),
        report.peak_rss_bytes
    );
    if let Some(b) = &report.bricks {
        println!(
            "bricks budget={} size={} count={} reads={} read_bytes={} evictions={} resident={} charged={} peak_charged={} decoded_reserved={} chunk_decodes={} chunk_hits={} lod_bricks={:?}",
            b.budget_bytes, b.brick_size, b.bricks, b.reads, b.read_bytes, b.evictions, b.resident, b.charged_bytes, b.peak_charged_bytes,
            b.decoded_reserved_bytes, b.chunk_decodes, b.chunk_hits, b.lod_bricks
        );
    }
    println!(
        "voxcast median_ms={median:.1} min_ms={:.1} frames={} Msamples_per_s={msamples:.1}",
        report.min_ms, args.frames
    );
    Ok(())
}

/// The CPU's model name: the CPUID brand string on x86-64, else /proc/cpuinfo's `model name`
/// (or `Hardware` / `CPU part` lines on ARM), else `unknown`.
fn cpu_model() -> String {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::__cpuid;
        // Leaf 0x8000_0000 says which extended leaves are there before 0x8000_0002..4 (the
        // brand string) are read.
        let brand = {
            if __cpuid(0x8000_0000).eax >= 0x8000_0004 {
                let mut bytes = Vec::with_capacity(48);
                for leaf in 0x8000_0002u32..=0x8000_0004 {
                    let r = __cpuid(leaf);
                    for word in [r.eax, r.ebx, r.ecx, r.edx] {
                        bytes.extend_from_slice(&word.to_le_bytes());
                    }
                }
                Some(bytes)
            } else {
                None
            }
        };
        if let Some(bytes) = brand {
            let text = String::from_utf8_lossy(&bytes);
            let text = text.trim_matches(|c: char| c == '\0' || c.is_whitespace());
            if !text.is_empty() {
                return text.to_string();
            }
        }
    }
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            ["model name", "Hardware", "CPU part"]
                .iter()
                .find_map(|key| {
                    info.lines()
                        .find(|l| l.starts_with(key))
                        .and_then(|l| l.split_once(':'))
                        .map(|(_, v)| v.trim().to_string())
                })
        })
        .unwrap_or_else(|| "unknown".to_string())
}
