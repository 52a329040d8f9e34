//! The server end to end over real sockets: who may connect (token, Host, Origin), what a
//! bad or excessive message gets, latest-wins cancellation, disconnects, several pages, and
//! the saved scene rendering to the very bytes of the final frame.

use std::sync::Arc;
use std::time::{Duration, Instant};

use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::Message;
use voxcast::{Renderer, Scene};
use voxcast_view::protocol::split_binary;
use voxcast_view::{Viewer, ViewerConfig};

type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// A small demo-like scene: Marschner–Lobb 32³, shaded, 96² pixels.
fn scene() -> Scene {
    let mut s = Scene::demo();
    s.volume.size = Some([32; 3]);
    s.image.width = 96;
    s.image.height = 96;
    s
}

async fn start() -> Viewer {
    let scene = scene();
    let volume = Arc::new(scene.load_volume(&|_| unreachable!("synthetic")).unwrap());
    let mut config = ViewerConfig::new(scene, volume);
    config.threads = 2;
    Viewer::start(config).await.unwrap()
}

/// A raw HTTP GET: the status code and the body.
async fn get(viewer: &Viewer, host: &str, target: &str) -> (u16, String) {
    let mut s = tokio::net::TcpStream::connect(viewer.addr()).await.unwrap();
    let req = format!("GET {target} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n");
    s.write_all(req.as_bytes()).await.unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).await.unwrap();
    let code = out[9..12].parse().unwrap();
    let body = out.split_once("\r\n\r\n").map_or("", |b| b.1).to_string();
    (code, body)
}

fn host(viewer: &Viewer) -> String {
    format!("127.0.0.1:{}", viewer.addr().port())
}

/// Opens the WebSocket with the given token and Origin; the HTTP status on refusal.
async fn connect(viewer: &Viewer, token: &str, origin: Option<&str>) -> Result<Socket, u16> {
    let url = format!("ws://{}/ws?token={token}", host(viewer));
    let mut req = url.into_client_request().unwrap();
    if let Some(o) = origin {
        req.headers_mut().insert("Origin", o.parse().unwrap());
    }
    match tokio_tungstenite::connect_async(req).await {
        Ok((s, _)) => Ok(s),
        Err(tokio_tungstenite::tungstenite::Error::Http(r)) => Err(r.status().as_u16()),
        Err(e) => panic!("{e}"),
    }
}

async fn page_socket(viewer: &Viewer) -> Socket {
    let origin = format!("http://{}", host(viewer));
    let mut s = connect(viewer, viewer.token(), Some(&origin))
        .await
        .unwrap();
    let hello = next_text(&mut s).await;
    assert_eq!(hello["type"], "hello");
    s
}

enum In {
    Text(Value),
    Binary(Value, Vec<u8>),
}

async fn next(s: &mut Socket) -> In {
    loop {
        let m = tokio::time::timeout(Duration::from_secs(30), s.next())
            .await
            .expect("a message within 30 s")
            .expect("the socket is open")
            .unwrap();
        match m {
            Message::Text(t) => return In::Text(serde_json::from_str(&t).unwrap()),
            Message::Binary(b) => {
                let (h, p) = split_binary(&b).unwrap();
                return In::Binary(h, p.to_vec());
            }
            _ => continue,
        }
    }
}

async fn next_text(s: &mut Socket) -> Value {
    loop {
        if let In::Text(v) = next(s).await {
            return v;
        }
    }
}

/// Frames until the final one of request `id`; the frames of other ids are returned too.
async fn final_frame(s: &mut Socket, id: u64) -> (Value, Vec<u8>, Vec<Value>) {
    let mut seen = Vec::new();
    loop {
        match next(s).await {
            In::Binary(h, p) if h["type"] == "frame" => {
                if h["id"] == id && h["final"] == true {
                    return (h, p, seen);
                }
                seen.push(h);
            }
            In::Text(v) if v["type"] == "error" => panic!("error: {v}"),
            _ => {}
        }
    }
}

/// The page's view state of `scene` (everything but the volume).
fn view(scene: &Scene) -> Value {
    json!({
        "transfer_function": scene.transfer_function, "camera": scene.camera,
        "image": scene.image, "render": scene.render,
    })
}

async fn send(s: &mut Socket, v: Value) {
    s.send(Message::Text(v.to_string().into())).await.unwrap();
}

#[tokio::test]
async fn the_page_needs_the_token_and_a_local_host() {
    let v = start().await;
    let ok = format!("/?token={}", v.token());
    let (code, body) = get(&v, &host(&v), &ok).await;
    assert_eq!(code, 200);
    assert!(
        body.contains("<canvas id=\"view\""),
        "the page with its script"
    );
    assert!(body.contains("connect()"));
    assert_eq!(
        get(&v, &format!("localhost:{}", v.addr().port()), &ok)
            .await
            .0,
        200
    );
    assert_eq!(get(&v, &host(&v), "/").await.0, 403);
    let wrong: String = v.token().chars().rev().collect();
    assert_eq!(get(&v, &host(&v), &format!("/?token={wrong}")).await.0, 403);
    // DNS rebinding: a page of another name resolving to 127.0.0.1.
    let rebound = format!("evil.example:{}", v.addr().port());
    assert_eq!(get(&v, &rebound, &ok).await.0, 421);
    // Nothing but the page: no files, even with the token.
    let file = format!("/../../etc/passwd?token={}", v.token());
    assert_eq!(get(&v, &host(&v), &file).await.0, 404);
    v.stop().await;
}

#[tokio::test]
async fn the_socket_needs_the_token_and_the_pages_origin() {
    let v = start().await;
    let own = format!("http://{}", host(&v));
    assert_eq!(connect(&v, "0123", Some(&own)).await.err(), Some(403));
    assert_eq!(
        connect(&v, v.token(), Some("http://evil.example"))
            .await
            .err(),
        Some(403)
    );
    assert_eq!(connect(&v, v.token(), None).await.err(), Some(403));
    let mut s = connect(&v, v.token(), Some(&own)).await.unwrap();
    let hello = next_text(&mut s).await;
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["volume"]["dims"], json!([32, 32, 32]));
    assert_eq!(hello["histogram"]["counts"].as_array().unwrap().len(), 256);
    v.stop().await;
}

#[tokio::test]
async fn bad_messages_get_an_error_and_the_connection_stays() {
    let v = start().await;
    let mut s = page_socket(&v).await;
    s.send(Message::Text("{nonsense".into())).await.unwrap();
    let e = next_text(&mut s).await;
    assert_eq!(e["type"], "error");
    assert!(e["message"].as_str().unwrap().contains("bad message"));
    let mut bad = view(&scene());
    bad["render"]["step"] = json!(-1.0);
    send(&mut s, json!({"type": "render", "id": 5, "view": bad})).await;
    let e = next_text(&mut s).await;
    assert_eq!(e["type"], "error");
    assert!(
        e["message"].as_str().unwrap().contains("render.step"),
        "{e}"
    );
    let mut bad = view(&scene());
    bad["transfer_function"] = json!({"preset": "no-such-preset"});
    send(&mut s, json!({"type": "render", "id": 6, "view": bad})).await;
    let e = next_text(&mut s).await;
    assert_eq!(e["id"], 6);
    assert!(
        e["message"].as_str().unwrap().contains("unknown preset"),
        "{e}"
    );
    // An oversized message (under the socket's hard cap): refused, socket open.
    let big = " ".repeat(100 * 1024);
    s.send(Message::Text(big.into())).await.unwrap();
    let e = next_text(&mut s).await;
    assert!(e["message"].as_str().unwrap().contains("over the limit"));
    // Still serving.
    send(
        &mut s,
        json!({"type": "render", "id": 7, "view": view(&scene())}),
    )
    .await;
    let (h, png, _) = final_frame(&mut s, 7).await;
    assert_eq!(h["format"], "png");
    assert_eq!(&png[1..4], b"PNG");
    v.stop().await;
}

#[tokio::test]
async fn a_flood_of_messages_is_rate_limited_and_the_connection_stays() {
    let v = start().await;
    let mut s = page_socket(&v).await;
    let probe = json!({"type": "probe", "id": 1, "point": [1, 2, 3]}).to_string();
    for _ in 0..400 {
        s.send(Message::Text(probe.clone().into())).await.unwrap();
    }
    let (mut answers, mut refused) = (0, 0);
    while answers + refused < 400 {
        let m = next_text(&mut s).await;
        match m["type"].as_str() {
            Some("probe") => answers += 1,
            Some("error") => {
                assert!(m["message"].as_str().unwrap().contains("too many"));
                refused += 1
            }
            t => panic!("{t:?}"),
        }
    }
    assert!(
        refused > 0,
        "some of 400 messages at once are over the rate"
    );
    assert!(answers >= 240, "the burst is answered: {answers}");
    send(
        &mut s,
        json!({"type": "render", "id": 9, "view": view(&scene())}),
    )
    .await;
    final_frame(&mut s, 9).await;
    v.stop().await;
}

#[tokio::test]
async fn the_probe_reads_the_volume() {
    let v = start().await;
    let mut s = page_socket(&v).await;
    send(
        &mut s,
        json!({"type": "probe", "id": 3, "point": [4, 5, 6]}),
    )
    .await;
    let p = next_text(&mut s).await;
    let scene = scene();
    let volume = scene.load_volume(&|_| unreachable!()).unwrap();
    let want = volume.data().get_f32(volume.grid().index(4, 5, 6)) as f64;
    // The voxel is an f32; JSON carries it as the f64 of that f32 (parsed back to within
    // an f64 ulp), which rounds back to it exactly.
    assert_eq!(p["value"].as_f64().unwrap() as f32, want as f32);
    assert_eq!(p["index"], json!([4, 5, 6]));
    v.stop().await;
}

#[tokio::test]
async fn the_saved_scene_renders_to_the_bytes_of_the_final_frame() {
    let v = start().await;
    let mut s = page_socket(&v).await;
    let mut state = view(&scene());
    state["camera"]["azimuth"] = json!(37.5);
    state["camera"]["elevation"] = json!(-12.25);
    state["transfer_function"]["opacity"][2] = json!([0.5, 0.9]);
    send(
        &mut s,
        json!({"type": "render", "id": 1, "view": state, "interactive": true}),
    )
    .await;
    let (_, frame, _) = final_frame(&mut s, 1).await;
    send(&mut s, json!({"type": "save", "id": 2, "view": state})).await;
    let saved = loop {
        let m = next_text(&mut s).await;
        if m["type"] == "scene" {
            break m["json"].as_str().unwrap().to_string();
        }
    };
    let dir = std::env::temp_dir();
    let scene = Scene::from_json(&saved, &dir.join("saved.json")).unwrap();
    assert_eq!(scene.camera.azimuth, 37.5);
    let volume = Arc::new(scene.load_volume(&|_| unreachable!()).unwrap());
    let cli = Renderer::new(&scene, volume, 1).unwrap().render(None);
    let mut png = Vec::new();
    let bg = scene.image.background.map(|c| c as f32);
    cli.image
        .encode_png(&mut png, scene.image.composite_background.then_some(bg))
        .unwrap();
    assert!(
        png == frame,
        "the final frame is the CLI's PNG, byte for byte"
    );
    v.stop().await;
}

/// A frame that would take minutes: 2048² pixels at a 0.05-voxel step.
fn slow_view() -> Value {
    let mut state = view(&scene());
    state["image"]["width"] = json!(2048);
    state["image"]["height"] = json!(2048);
    state["render"]["step"] = json!(0.05);
    state["render"]["acceleration"] = json!("none");
    state
}

#[tokio::test]
async fn a_newer_request_cancels_the_frame_in_flight() {
    let v = start().await;
    let mut s = page_socket(&v).await;
    send(
        &mut s,
        json!({"type": "render", "id": 1, "view": slow_view()}),
    )
    .await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    let t = Instant::now();
    send(
        &mut s,
        json!({"type": "render", "id": 2, "view": view(&scene())}),
    )
    .await;
    let (h, _, others) = final_frame(&mut s, 2).await;
    assert_eq!(h["id"], 2);
    assert!(
        others.iter().all(|f| f["id"] != 1),
        "nothing of the old frame"
    );
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
    assert!(v.cancelled_frames() >= 1);
    v.stop().await;
}

#[tokio::test]
async fn a_disconnect_mid_frame_frees_its_work() {
    let v = start().await;
    let mut s = page_socket(&v).await;
    send(
        &mut s,
        json!({"type": "render", "id": 1, "view": slow_view()}),
    )
    .await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert_eq!(v.live_sessions(), 1);
    drop(s);
    let t = Instant::now();
    while v.live_sessions() > 0 {
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "the session's worker still runs"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    v.stop().await;
}

#[tokio::test]
async fn several_pages_are_served_at_once() {
    let v = start().await;
    let mut a = page_socket(&v).await;
    let mut b = page_socket(&v).await;
    send(
        &mut a,
        json!({"type": "render", "id": 1, "view": view(&scene())}),
    )
    .await;
    let mut other = view(&scene());
    other["camera"]["azimuth"] = json!(90.0);
    send(&mut b, json!({"type": "render", "id": 1, "view": other})).await;
    let (_, fa, _) = final_frame(&mut a, 1).await;
    let (_, fb, _) = final_frame(&mut b, 1).await;
    assert_ne!(fa, fb, "each page its own view");
    assert_eq!(v.live_sessions(), 2);
    v.stop().await;
}

#[tokio::test]
async fn moving_input_gets_a_coarse_frame_then_the_full_one() {
    let v = start().await;
    let mut s = page_socket(&v).await;
    // The first frame teaches the budget; make it expensive enough to need coarse frames.
    let mut state = view(&scene());
    state["image"]["width"] = json!(512);
    state["image"]["height"] = json!(512);
    state["render"]["step"] = json!(0.1);
    send(&mut s, json!({"type": "render", "id": 1, "view": state})).await;
    let (h1, _, _) = final_frame(&mut s, 1).await;
    if h1["render_ms"].as_f64().unwrap() <= 35.0 {
        eprintln!("note: this machine renders the frame within the budget; no coarse pass");
        return;
    }
    state["camera"]["azimuth"] = json!(10.0);
    send(
        &mut s,
        json!({"type": "render", "id": 2, "view": state, "interactive": true}),
    )
    .await;
    let (h, png, before) = final_frame(&mut s, 2).await;
    let coarse: Vec<&Value> = before.iter().filter(|f| f["id"] == 2).collect();
    assert_eq!(coarse.len(), 1, "{before:?}");
    assert_eq!(coarse[0]["format"], "jpeg");
    let (factor, scale) = (
        coarse[0]["step_factor"].as_f64().unwrap(),
        coarse[0]["scale"].as_u64().unwrap(),
    );
    assert!(factor > 1.0);
    assert_eq!(coarse[0]["width"], 512 / scale, "{:?}", coarse[0]);
    // Full resolution first: half only when a 4× step cannot meet the budget.
    let need = h1["render_ms"].as_f64().unwrap() / 35.0;
    if need <= 3.0 {
        assert_eq!(scale, 1, "{need}× needed, {:?}", coarse[0]);
    }
    assert_eq!(h["levels"], 2);
    assert_eq!(&png[1..4], b"PNG");
    v.stop().await;
}

/// The GPU backend serves the same protocol: a camera change and a transfer-function edit
/// go through its own `set_view` and `set_transfer_function`, and its full frames agree with
/// the CPU's (to rounding). (A changed render setting rebuilds the GPU renderer through
/// `GpuRenderer::new`; not exercised here: each pipeline takes seconds on llvmpipe.) Skips without an adapter unless
/// `VOXCAST_GPU_TESTS=require`.
#[tokio::test]
async fn the_gpu_backend_serves_frames_like_the_cpu() {
    let probe = voxcast_gpu::GpuContext::new(&voxcast_gpu::GpuOptions::default());
    if let Err(e) = probe {
        if std::env::var("VOXCAST_GPU_TESTS").as_deref() == Ok("require") {
            panic!("VOXCAST_GPU_TESTS=require but {e}");
        }
        eprintln!("skipping GPU test: {e}");
        return;
    }
    let scene = scene();
    let volume = Arc::new(scene.load_volume(&|_| unreachable!()).unwrap());
    let mut config = ViewerConfig::new(scene.clone(), volume.clone());
    config.backend = voxcast_view::BackendChoice::Gpu;
    let v = Viewer::start(config).await.unwrap();
    let mut s = page_socket(&v).await;
    let mut state = view(&scene);
    let edits: [fn(&mut Value); 2] = [
        |s| s["camera"]["azimuth"] = json!(30.0),
        |s| s["transfer_function"]["opacity"][2] = json!([0.5, 0.3]),
    ];
    for (i, edit) in edits.iter().enumerate() {
        edit(&mut state);
        let id = i as u64 + 1;
        send(&mut s, json!({"type": "render", "id": id, "view": state})).await;
        let (h, png, _) = final_frame(&mut s, id).await;
        assert!(h["backend"].as_str().unwrap().starts_with("gpu"), "{h}");
        let gpu = decode(&png);
        let saved: Scene = {
            let mut sc = scene.clone();
            sc.transfer_function =
                serde_json::from_value(state["transfer_function"].clone()).unwrap();
            sc.camera = serde_json::from_value(state["camera"].clone()).unwrap();
            sc.render = serde_json::from_value(state["render"].clone()).unwrap();
            sc
        };
        let cpu = Renderer::new(&saved, volume.clone(), 2)
            .unwrap()
            .render(None);
        let bg = saved.image.background.map(|c| c as f32);
        let cpu = cpu.image.to_rgb8_over(bg);
        let worst = gpu
            .iter()
            .zip(&cpu)
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap();
        assert!(worst <= 8, "edit {i}: GPU and CPU differ by {worst} levels");
    }
    v.stop().await;
}

/// The 8-bit samples of a PNG.
fn decode(png: &[u8]) -> Vec<u8> {
    let mut r = png::Decoder::new(std::io::Cursor::new(png))
        .read_info()
        .unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    buf
}
