//! The HTTP side: binds the address, checks every request (guard), serves the one embedded
//! page and upgrades `/ws` to a session. Nothing else is reachable: no file browsing, no
//! paths from the client.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;

use anyhow::{Context, Result};
use axum::extract::ws::WebSocketUpgrade;
use axum::extract::{Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use serde_json::json;
use voxcast::{Scene, Volume};

use voxcast::transfer::import::PresetFile;

use crate::engine::BackendChoice;
use crate::guard::{self, Token};
use crate::protocol::{Limits, ViewState};
use crate::{assets, histogram, slices};

/// What a viewer is started with.
pub struct ViewerConfig {
    /// The starting scene (its volume is the one served; its view the page's first).
    pub scene: Scene,
    /// The scene's volume, loaded (with `bricks`: a coarse level standing in for it, for
    /// the histogram, the slices and the probe).
    pub volume: Arc<Volume>,
    /// A store's levels as bricks within a memory budget: the 3D view renders from them on
    /// the CPU instead of from `volume`.
    pub bricks: Option<Arc<voxcast::brick::BrickCache>>,
    /// The address to listen on (port 0: any free port).
    pub bind: SocketAddr,
    /// Where frames render.
    pub backend: BackendChoice,
    /// CPU render threads per session (0 = one per core).
    pub threads: usize,
    /// Client limits.
    pub limits: Limits,
    /// Milliseconds a coarse frame should take to render.
    pub target_ms: f64,
    /// Milliseconds without input before the full-quality frame.
    pub settle_ms: u64,
    /// Preset files (3D Slicer, ParaView) whose entries join the page's preset and
    /// colour-map lists.
    pub preset_files: Vec<PresetFile>,
}

impl ViewerConfig {
    /// A configuration with the defaults: 127.0.0.1 on a free port, the CPU, a 35 ms coarse
    /// frame budget (leaving room for encoding and transfer in 50 ms), 120 ms settling.
    pub fn new(scene: Scene, volume: Arc<Volume>) -> ViewerConfig {
        ViewerConfig {
            scene,
            volume,
            bricks: None,
            bind: SocketAddr::from(([127, 0, 0, 1], 0)),
            backend: BackendChoice::Cpu,
            threads: 0,
            limits: Limits::default(),
            target_ms: 35.0,
            settle_ms: 120,
            preset_files: Vec::new(),
        }
    }
}

/// What every connection shares.
pub(crate) struct Shared {
    pub scene: Scene,
    pub volume: Arc<Volume>,
    pub bricks: Option<Arc<voxcast::brick::BrickCache>>,
    pub hello: String,
    pub limits: Limits,
    pub backend: BackendChoice,
    pub threads: usize,
    pub target_ms: f64,
    pub settle_ms: u64,
    /// The 2D editor's joint histogram, made on first request.
    pub joint_histogram: crate::joint_histogram::JointHistogramCache,
    token: Token,
    hosts: Vec<String>,
    page: String,
    sessions: AtomicUsize,
    cancelled: AtomicU64,
}

/// Counts a session's worker while it lives.
pub(crate) struct Live<'a>(&'a AtomicUsize);

impl Drop for Live<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

impl Shared {
    /// What the sessions of `config` share: its scene with an absolute volume path and an
    /// explicit transfer function, the hello, a fresh token; `hosts` and `page` for HTTP.
    pub fn prepare(config: ViewerConfig, hosts: Vec<String>, page: String) -> Result<Shared> {
        let token = Token::generate()?;
        let mut scene = config.scene;
        absolute_volume_path(&mut scene);
        crate::imported::explicit_transfer_function(&mut scene)?;
        let mut hello = hello(&scene, &config.volume, &config.limits);
        crate::imported::add_to_hello(&mut hello, &config.preset_files);
        let hello = hello.to_string();
        Ok(Shared {
            hosts,
            page,
            scene,
            volume: config.volume,
            bricks: config.bricks,
            hello,
            limits: config.limits,
            backend: config.backend,
            threads: config.threads,
            target_ms: config.target_ms,
            settle_ms: config.settle_ms,
            joint_histogram: Default::default(),
            token,
            sessions: AtomicUsize::new(0),
            cancelled: AtomicU64::new(0),
        })
    }

    /// The full scene of a page's state: the server's volume with the page's view, checked
    /// as a scene file would be.
    pub fn scene_for(&self, view: &ViewState) -> Result<Scene, String> {
        let mut scene = self.scene.clone();
        scene.transfer_function = view.transfer_function.clone();
        scene.camera = view.camera.clone();
        scene.image = view.image.clone();
        scene.render = view.render.clone();
        scene.render.backend = self.scene.render.backend;
        scene.labels = crate::labels::for_view(self.scene.labels.as_ref(), view.labels.as_ref())?;
        scene.channels =
            crate::channels::for_view(self.scene.channels.as_deref(), view.channels.as_deref())?;
        scene.validate().map_err(|e| e.to_string())?;
        match &scene.channels {
            None => scene.resolve_transfer_function().map(drop),
            Some(channels) => channels.iter().enumerate().try_for_each(|(i, c)| {
                c.transfer_function
                    .resolve_in(scene.base_dir.as_deref())
                    .map(drop)
                    .map_err(|e| e.under(&format!("channels[{i}]")))
            }),
        }
        .map_err(|e| e.to_string())?;
        Ok(scene)
    }

    pub fn session_started(&self) -> Live<'_> {
        self.sessions.fetch_add(1, Ordering::SeqCst);
        Live(&self.sessions)
    }

    pub fn note_cancelled(&self) {
        self.cancelled.fetch_add(1, Ordering::Relaxed);
    }
}

/// A running viewer.
pub struct Viewer {
    addr: SocketAddr,
    shared: Arc<Shared>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    task: tokio::task::JoinHandle<()>,
}

impl Viewer {
    /// Binds, prepares the page's data (histogram, presets, views) and starts serving.
    pub async fn start(config: ViewerConfig) -> Result<Viewer> {
        let listener = tokio::net::TcpListener::bind(config.bind)
            .await
            .with_context(|| format!("cannot listen on {}", config.bind))?;
        let addr = listener.local_addr()?;
        let shared = Arc::new(Shared::prepare(
            config,
            guard::allowed_hosts(addr),
            assets::page(),
        )?);
        let app = Router::new()
            .route("/", get(page))
            .route("/ws", get(socket))
            .fallback(not_found)
            .layer(middleware::from_fn_with_state(shared.clone(), check))
            .with_state(shared.clone());
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let task = tokio::spawn(async move {
            let _ = axum::serve(listener, app)
                .with_graceful_shutdown(async {
                    let _ = stopped.await;
                })
                .await;
        });
        Ok(Viewer {
            addr,
            shared,
            stop: Some(stop),
            task,
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The access token.
    pub fn token(&self) -> &str {
        self.shared.token.as_str()
    }

    /// The URL to open (with the token).
    pub fn url(&self) -> String {
        let host = &self.shared.hosts[0];
        format!("http://{host}/?token={}", self.token())
    }

    /// Sessions whose worker (and renderer) is alive.
    pub fn live_sessions(&self) -> usize {
        self.shared.sessions.load(Ordering::SeqCst)
    }

    /// Frames or passes ended early by a newer request or a disconnect.
    pub fn cancelled_frames(&self) -> u64 {
        self.shared.cancelled.load(Ordering::Relaxed)
    }

    /// Serves until the task ends (for the command line: until the process is stopped).
    pub async fn wait(mut self) {
        let _ = (&mut self.task).await;
    }

    /// Stops accepting connections and ends the server.
    pub async fn stop(mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        let _ = (&mut self.task).await;
    }
}

/// Makes a file volume's path absolute, so a saved scene renders from any directory.
fn absolute_volume_path(scene: &mut Scene) {
    if scene.volume.fetch.is_some() {
        return;
    }
    if let Some(p) = scene.volume_path() {
        if let Ok(abs) = std::fs::canonicalize(&p) {
            scene.volume.source = abs.to_string_lossy().into_owned();
        }
    }
}

/// The first message of every session: the starting scene, the volume's geometry and
/// histogram, the presets and the six anatomical views in grid axes.
fn hello(scene: &Scene, volume: &Volume, limits: &Limits) -> serde_json::Value {
    let g = volume.grid();
    let (lo, hi) = g.bounds();
    let range = volume.range();
    let (hmin, hmax, counts) = histogram::histogram(volume);
    let presets: Vec<serde_json::Value> = voxcast::transfer::PRESETS
        .iter()
        .filter_map(|(name, about)| {
            let tf = voxcast::transfer::preset(name)?;
            Some(json!({"name": name, "description": about, "tf": tf}))
        })
        .collect();
    use voxcast::scene::PatientView::*;
    let views: serde_json::Map<String, serde_json::Value> =
        [Anterior, Posterior, Left, Right, Superior, Inferior]
            .into_iter()
            .map(|v| {
                let (d, u) = v.lps();
                let to_grid = |w: [f64; 3]| -> [f64; 3] {
                    std::array::from_fn(|a| (0..3).map(|c| g.direction[a][c] * w[c]).sum())
                };
                let name = serde_json::to_value(v)
                    .ok()
                    .and_then(|n| n.as_str().map(str::to_owned))
                    .unwrap_or_default();
                (name, json!({"direction": to_grid(d), "up": to_grid(u)}))
            })
            .collect();
    json!({
        "type": "hello",
        "scene": {
            "transfer_function": scene.transfer_function,
            "camera": scene.camera,
            "image": scene.image,
            "render": scene.render,
            "labels": scene.labels,
            "channels": scene.channels,
        },
        "labels": crate::labels::hello(scene, volume),
        "channels": crate::channels::hello(scene, volume),
        "volume": {
            "source": scene.volume.source,
            "dims": g.dims, "spacing": g.spacing, "origin": g.origin, "direction": g.direction,
            "bounds": [lo.to_array(), hi.to_array()],
            "range": [range.min, range.max],
            "dtype": volume.data().voxel_type().numpy_name(),
            "bytes": volume.bytes(),
            "plane_axes": slices::plane_axes(volume),
        },
        "histogram": {"min": hmin, "max": hmax, "counts": counts},
        "presets": presets,
        "views": views,
        "limits": {
            "max_message_bytes": limits.max_message_bytes,
            "messages_per_second": limits.messages_per_second,
            "max_image_side": limits.max_image_side,
            "min_step": limits.min_step,
        },
    })
}

/// Every request passes here first: Host, token, and for `/ws` the Origin.
async fn check(State(shared): State<Arc<Shared>>, request: Request, next: Next) -> Response {
    let headers = request.headers();
    let host = headers.get(header::HOST).and_then(|h| h.to_str().ok());
    let origin = (request.uri().path() == "/ws")
        .then(|| headers.get(header::ORIGIN).and_then(|h| h.to_str().ok()));
    match guard::check(
        &shared.hosts,
        &shared.token,
        host,
        request.uri().query(),
        origin,
    ) {
        Ok(()) => next.run(request).await,
        Err(refusal) => {
            let status = match refusal {
                guard::Refusal::Host => StatusCode::MISDIRECTED_REQUEST,
                _ => StatusCode::FORBIDDEN,
            };
            (status, refusal.message()).into_response()
        }
    }
}

async fn page(State(shared): State<Arc<Shared>>) -> Response {
    let mut r = shared.page.clone().into_response();
    let h = r.headers_mut();
    let set = |h: &mut axum::http::HeaderMap, k: header::HeaderName, v: &'static str| {
        h.insert(k, HeaderValue::from_static(v));
    };
    set(h, header::CONTENT_TYPE, "text/html; charset=utf-8");
    set(h, header::CACHE_CONTROL, "no-store");
    // The token is in the URL: never send it on as a referrer.
    set(h, header::REFERRER_POLICY, "no-referrer");
    set(h, header::X_CONTENT_TYPE_OPTIONS, "nosniff");
    set(
        h,
        header::CONTENT_SECURITY_POLICY,
        "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; \
         img-src blob: data:; connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; \
         form-action 'none'",
    );
    r
}

async fn socket(State(shared): State<Arc<Shared>>, ws: WebSocketUpgrade) -> Response {
    // The hard cap; messages under it but over the limit get an error and the socket stays.
    let cap = shared.limits.max_message_bytes * 4;
    ws.max_message_size(cap)
        .max_frame_size(cap)
        .on_upgrade(move |s| crate::session::run(s, shared))
}

async fn not_found() -> Response {
    (
        StatusCode::NOT_FOUND,
        "not found: the viewer serves only its page",
    )
        .into_response()
}
