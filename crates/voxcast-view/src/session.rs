//! One page's connection: a reader that checks every message and hands render requests to a
//! worker thread through a one-deep inbox (a newer request replaces a waiting one and
//! cancels the frame in flight: latest wins, no queue behind a fast mouse), and the worker
//! that renders each request's progressive passes on the session's own prepared renderer.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use axum::extract::ws::{Message, WebSocket};
use futures_util::{SinkExt, StreamExt};
use serde_json::json;
use tokio::sync::mpsc;
use voxcast::{Frame, Scene};

use crate::engine::Engine;
use crate::progressive::{Budget, Pass};
use crate::protocol::{self, ClientMessage, RateLimit};
use crate::server::Shared;
use crate::slices;

/// One render request.
struct Job {
    id: u64,
    scene: Scene,
    interactive: bool,
    quality: u8,
    cancel: Arc<AtomicBool>,
}

/// The worker's inbox: at most one waiting request.
#[derive(Default)]
struct Inbox {
    job: Option<Job>,
    closed: bool,
    /// The cancel flag of the newest request (waiting or in flight).
    newest: Option<Arc<AtomicBool>>,
}

#[derive(Default)]
struct Slot {
    inbox: Mutex<Inbox>,
    wake: Condvar,
}

impl Slot {
    fn lock(&self) -> std::sync::MutexGuard<'_, Inbox> {
        // A poisoned inbox only means the worker panicked; the data is still consistent.
        self.inbox.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Replaces any waiting request with `job` and cancels the one in flight.
    fn submit(&self, job: Job) {
        let mut inbox = self.lock();
        if let Some(old) = inbox.newest.replace(job.cancel.clone()) {
            old.store(true, Ordering::Relaxed);
        }
        inbox.job = Some(job);
        self.wake.notify_all();
    }

    /// Ends the session: the worker stops, the frame in flight is cancelled.
    fn close(&self) {
        let mut inbox = self.lock();
        inbox.closed = true;
        if let Some(c) = inbox.newest.take() {
            c.store(true, Ordering::Relaxed);
        }
        self.wake.notify_all();
    }
}

/// Serves one WebSocket until the page goes away.
pub(crate) async fn run(socket: WebSocket, shared: Arc<Shared>) {
    let (mut sink, mut stream) = socket.split();
    let (tx, mut rx) = mpsc::channel::<Message>(8);
    let writer = tokio::spawn(async move {
        while let Some(m) = rx.recv().await {
            if sink.send(m).await.is_err() {
                break;
            }
        }
    });
    let slot = Arc::new(Slot::default());
    let worker = {
        let (slot, shared, tx) = (slot.clone(), shared.clone(), tx.clone());
        std::thread::Builder::new()
            .name("voxcast-view-session".into())
            .spawn(move || worker(&slot, &shared, &tx))
    };
    if worker.is_err() {
        let _ = tx
            .send(error(None, "the server cannot start a render thread"))
            .await;
    }
    let _ = tx.send(Message::Text(shared.hello.clone().into())).await;
    let limits = shared.limits;
    let mut rate = RateLimit::new(limits.messages_per_second, limits.message_burst);
    while let Some(Ok(message)) = stream.next().await {
        let text = match message {
            Message::Text(t) => t,
            Message::Close(_) => break,
            Message::Binary(_) => {
                let _ = tx
                    .send(error(None, "binary messages are not accepted"))
                    .await;
                continue;
            }
            _ => continue,
        };
        if !rate.allow(Instant::now()) {
            let _ = tx
                .send(error(None, "too many messages: this one was dropped"))
                .await;
            continue;
        }
        let reply = match protocol::parse(&text, &limits) {
            Err(e) => Some(error(None, &e)),
            Ok(m) => handle(m, &shared, &slot, &tx).await,
        };
        if let Some(r) = reply {
            if tx.send(r).await.is_err() {
                break;
            }
        }
    }
    slot.close();
    drop(tx);
    let _ = writer.await;
}

/// Acts on one checked message; returns the direct reply, if any.
async fn handle(
    message: ClientMessage,
    shared: &Arc<Shared>,
    slot: &Slot,
    tx: &mpsc::Sender<Message>,
) -> Option<Message> {
    match message {
        ClientMessage::Render {
            id,
            view,
            interactive,
            quality,
        } => match shared.scene_for(&view) {
            Err(e) => Some(error(Some(id), &e)),
            Ok(scene) => {
                slot.submit(Job {
                    id,
                    scene,
                    interactive,
                    quality: quality.unwrap_or(85).clamp(10, 100),
                    cancel: Arc::new(AtomicBool::new(false)),
                });
                None
            }
        },
        ClientMessage::Save { id, view } => Some(match shared.scene_for(&view) {
            Err(e) => error(Some(id), &e),
            Ok(scene) => {
                let mut scene = scene;
                scene.render.backend = shared.scene.render.backend;
                text(json!({"type": "scene", "id": id, "json": scene.to_json()}))
            }
        }),
        ClientMessage::Probe { id, point } => {
            let p = slices::probe(&shared.volume, point);
            Some(text(json!({
                "type": "probe", "id": id, "index": p.index, "value": p.value, "lps": p.lps,
            })))
        }
        ClientMessage::Histogram2d { id } => {
            let (shared, tx) = (shared.clone(), tx.clone());
            tokio::task::spawn_blocking(move || {
                let (fields, png) = shared.joint_histogram.get(&shared.volume);
                let mut header = fields.clone();
                header["type"] = json!("histogram2d");
                header["id"] = json!(id);
                let _ = tx.blocking_send(Message::Binary(protocol::binary(&header, png).into()));
            });
            None
        }
        ClientMessage::Slices { id, point, window } => {
            let (volume, tx) = (shared.volume.clone(), tx.clone());
            tokio::task::spawn_blocking(move || {
                for plane in slices::Plane::ALL {
                    let s = slices::slice(&volume, plane, point, window);
                    let header = json!({
                        "type": "slice", "id": id, "plane": plane.name(), "axis": s.axis,
                        "axes": [s.axes.0, s.axes.1], "width": s.width, "height": s.height,
                        "point": point,
                    });
                    let bytes = protocol::binary(&header, &slices::encode_png(&s));
                    if tx.blocking_send(Message::Binary(bytes.into())).is_err() {
                        return;
                    }
                }
            });
            None
        }
    }
}

/// The worker: waits for requests and renders their passes until the session closes. Its
/// renderer (and everything it holds) is dropped when it returns.
fn worker(slot: &Slot, shared: &Shared, tx: &mpsc::Sender<Message>) {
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
                let m = Message::Binary(protocol::binary(&header, bytes).into());
                if tx.blocking_send(m).is_err() {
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
                let _ = tx.blocking_send(error(Some(job.id), &format!("{e:#}")));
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
                    let _ = tx.blocking_send(error(Some(job.id), &format!("{err:#}")));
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
            if tx
                .blocking_send(Message::Binary(protocol::binary(&header, &bytes).into()))
                .is_err()
            {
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

fn text(v: serde_json::Value) -> Message {
    Message::Text(v.to_string().into())
}

fn error(id: Option<u64>, message: &str) -> Message {
    text(json!({"type": "error", "id": id, "message": message}))
}
