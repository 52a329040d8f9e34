//! A session's render worker: it waits on a one-deep inbox (a newer request replaces a waiting
//! one and cancels the frame in flight: latest wins, no queue behind a fast mouse) and renders
//! each request's progressive passes on the session's own prepared renderer.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use serde_json::json;
use voxcast::{Frame, Scene};

use crate::engine::Engine;
use crate::outbound::{error, Outbound, Outlet};
use crate::progressive::{Budget, Pass};
use crate::protocol;
use crate::server::Shared;

/// One render request.
pub(crate) struct Job {
    pub id: u64,
    pub scene: Scene,
    pub interactive: bool,
    pub quality: u8,
    pub cancel: Arc<AtomicBool>,
}

/// The worker's inbox: at most one waiting request.
#[derive(Default)]
struct Inbox {
    job: Option<Job>,
    closed: bool,
    /// The cancel flag of the newest request (waiting or in flight).
    newest: Option<Arc<AtomicBool>>,
}

/// The inbox and the worker's wake-up.
#[derive(Default)]
pub(crate) struct Slot {
    inbox: Mutex<Inbox>,
    wake: Condvar,
}

impl Slot {
    fn lock(&self) -> std::sync::MutexGuard<'_, Inbox> {
        // A poisoned inbox only means the worker panicked; the data is still consistent.
        self.inbox.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Replaces any waiting request with `job` and cancels the one in flight.
    pub fn submit(&self, job: Job) {
        let mut inbox = self.lock();
        if let Some(old) = inbox.newest.replace(job.cancel.clone()) {
            old.store(true, Ordering::Relaxed);
        }
        inbox.job = Some(job);
        self.wake.notify_all();
    }

    /// Ends the session: the worker stops, the frame in flight is cancelled.
    pub fn close(&self) {
        let mut inbox = self.lock();
        inbox.closed = true;
        if let Some(c) = inbox.newest.take() {
            c.store(true, Ordering::Relaxed);
        }
        self.wake.notify_all();
    }
}

/// The worker: waits for requests and renders their passes until the session closes. Its
/// renderer (and everything it holds) is dropped when it returns.
pub(crate) fn worker(slot: &Slot, shared: &Shared, tx: &dyn Outlet) {
    let _live = shared.session_started();
    let mut engine: Option<Engine> = None;
    let mut budget = Budget::new(shared.target_ms, shared.settle_ms);
    let mut last: Option<Scene> = None;
    let mut last_full: Option<(Scene, serde_json::Value, Vec<u8>)> = None;
    loop {
        let job = {
            let mut inbox = slot.lock();
            loop {
                if inbox.closed {
                    return;
                }
                if let Some(job) = inbox.job.take() {
                    break job;
                }
                inbox = slot.wake.wait(inbox).unwrap_or_else(|p| p.into_inner());
            }
        };
        // The full frame of this very scene was sent last: send it again under the new id
        // (input stopped on a view already refined), without rendering.
        if let Some((scene, header, bytes)) = &last_full {
            if *scene == job.scene {
                let mut header = header.clone();
                header["id"] = json!(job.id);
                header["repeated"] = json!(true);
                if !tx.send(Outbound::Binary(protocol::binary(&header, bytes))) {
                    return;
                }
                continue;
            }
        }
        let repeat = last.as_ref() == Some(&job.scene);
        let mut passes = budget.passes(job.interactive, repeat);
        if matches!(engine, Some(Engine::Gpu(_))) {
            // A changed step rebuilds the GPU renderer (a volume upload): its coarse passes
            // lower only the resolution, which its `set_view` takes without rebuilding.
            for p in passes.iter_mut().filter(|p| !p.full) {
                *p = Pass {
                    step_factor: 1.0,
                    scale: 2,
                    jitter: false,
                    ..*p
                };
            }
        }
        let levels = passes.len();
        for (level, pass) in passes.iter().enumerate() {
            if pass.wait_ms > 0 {
                let inbox = slot.lock();
                let (inbox, _) = slot
                    .wake
                    .wait_timeout_while(inbox, Duration::from_millis(pass.wait_ms), |i| {
                        i.job.is_none() && !i.closed
                    })
                    .unwrap_or_else(|p| p.into_inner());
                if inbox.job.is_some() || inbox.closed {
                    break;
                }
            }
            if job.cancel.load(Ordering::Relaxed) {
                shared.note_cancelled();
                break;
            }
            let scene = pass_scene(&job.scene, pass, job.id);
            let start = Instant::now();
            let prepared = match engine.as_mut() {
                Some(e) => e.apply(&scene),
                None => match &shared.bricks {
                    Some(cache) => Engine::open_bricked(&scene, cache.clone(), shared.threads),
                    None => Engine::open(
                        &scene,
                        shared.volume.clone(),
                        shared.backend,
                        shared.threads,
                    ),
                }
                .map(|e| {
                    engine = Some(e);
                }),
            };
            if let Err(e) = prepared {
                let _ = tx.send(error(Some(job.id), &format!("{e:#}")));
                break;
            }
            let Some(e) = engine.as_mut() else { break };
            let prepare_ms = ms(start);
            let start = Instant::now();
            let frame = match e.render(&job.cancel, pass.full) {
                Ok(Some(f)) => f,
                Ok(None) => {
                    shared.note_cancelled();
                    break;
                }
                Err(err) => {
                    let _ = tx.send(error(Some(job.id), &format!("{err:#}")));
                    break;
                }
            };
            let render_ms = ms(start);
            budget.observe(pass, render_ms);
            let start = Instant::now();
            let (format, bytes) = encode(&frame, &scene, pass.full, job.quality);
            let header = json!({
                "type": "frame", "id": job.id, "level": level, "levels": levels,
                "final": pass.full, "format": format,
                "width": frame.image.width, "height": frame.image.height,
                "step_factor": pass.step_factor, "scale": pass.scale,
                "prepare_ms": prepare_ms, "render_ms": render_ms, "encode_ms": ms(start),
                "samples": frame.samples, "memory_bytes": e.memory_bytes(),
                "backend": e.describe(),
                "camera": protocol::placed_camera(e.renderer().camera()),
            });
            if !tx.send(Outbound::Binary(protocol::binary(&header, &bytes))) {
                return;
            }
            if pass.full {
                last_full = Some((job.scene.clone(), header, bytes));
            }
        }
        last = Some(job.scene);
    }
}

/// The scene of one pass: the request's own for the full frame; a longer step, jittered,
/// and for `scale` 2 half the size, for a coarse one.
fn pass_scene(scene: &Scene, pass: &Pass, id: u64) -> Scene {
    let mut s = scene.clone();
    if !pass.full {
        s.render.step *= pass.step_factor;
        if pass.jitter && !s.render.jitter {
            s.render.jitter = true;
            s.render.seed = id;
        }
        s.image.width = s.image.width.div_ceil(pass.scale);
        s.image.height = s.image.height.div_ceil(pass.scale);
    }
    s
}

/// The frame's bytes: PNG exactly as `voxcast render` writes it for the full frame, JPEG
/// over the background colour for coarse ones.
fn encode(frame: &Frame, scene: &Scene, full: bool, quality: u8) -> (&'static str, Vec<u8>) {
    let bg = scene.image.background.map(|c| c as f32);
    let mut out = Vec::new();
    if full {
        let background = scene.image.composite_background.then_some(bg);
        // Encoding into memory fails only for sizes PNG refuses, which validated images
        // (at most 4096 per side) never have.
        let _ = frame.image.encode_png(&mut out, background);
        return ("png", out);
    }
    let rgb = frame.image.to_rgb8_over(bg);
    let enc = jpeg_encoder::Encoder::new(&mut out, quality);
    let (w, h) = (frame.image.width as u16, frame.image.height as u16);
    let _ = enc.encode(&rgb, w, h, jpeg_encoder::ColorType::Rgb);
    ("jpeg", out)
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}
