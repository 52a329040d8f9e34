//! The embedded session (the Jupyter widget's, without the web server): the hello, bad
//! messages answered with errors, a render request's final frame byte for byte the CLI's
//! PNG with the camera it was placed with, slices, the joint histogram, latest-wins
//! cancellation, and a close that ends the worker and the queue.

use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use voxcast::{Renderer, Scene};
use voxcast_view::protocol::split_binary;
use voxcast_view::{Outbound, Session, ViewerConfig};

/// A small demo-like scene: Marschner–Lobb 32³, shaded, 96² pixels.
fn scene() -> Scene {
    let mut s = Scene::demo();
    s.volume.size = Some([32; 3]);
    s.image.width = 96;
    s.image.height = 96;
    s
}

fn start() -> Session {
    let scene = scene();
    let volume = Arc::new(scene.load_volume(&|_| unreachable!("synthetic")).unwrap());
    let mut config = ViewerConfig::new(scene, volume);
    config.threads = 2;
    Session::start(config).unwrap()
}

fn view(scene: &Scene) -> Value {
    json!({
        "transfer_function": scene.transfer_function, "camera": scene.camera,
        "image": scene.image, "render": scene.render,
    })
}

fn reply(session: &Session, v: Value) -> Option<Value> {
    match session.receive(&v.to_string())? {
        Outbound::Text(t) => Some(serde_json::from_str(&t).unwrap()),
        Outbound::Binary(_) => panic!("a direct reply is text"),
    }
}

/// The binary messages up to the final frame of request `id` (its header and bytes).
fn final_frame(session: &Session, id: u64) -> (Value, Vec<u8>) {
    let end = Instant::now() + Duration::from_secs(60);
    while Instant::now() < end {
        if let Some(Outbound::Binary(b)) = session.next(Duration::from_millis(200)) {
            let (h, payload) = split_binary(&b).unwrap();
            if h["type"] == "frame" && h["id"] == id && h["final"] == true {
                return (h, payload.to_vec());
            }
        }
    }
    panic!("no final frame for request {id}");
}

#[test]
fn the_hello_describes_the_scene_and_volume() {
    let s = start();
    let hello: Value = serde_json::from_str(s.hello()).unwrap();
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["volume"]["dims"], json!([32, 32, 32]));
    assert_eq!(hello["scene"]["image"]["width"], 96);
}

#[test]
fn bad_messages_get_an_error_reply_and_the_session_goes_on() {
    let s = start();
    for (text, reason) in [
        ("not json", "bad message"),
        (r#"{"type":"format-disk"}"#, "unknown variant"),
        (r#"{"type":"probe","id":1}"#, "missing field"),
    ] {
        match s.receive(text) {
            Some(Outbound::Text(t)) => assert!(t.contains(reason), "{text}: {t}"),
            other => panic!("{text}: {other:?}"),
        }
    }
    let mut state = view(&scene());
    state["render"]["step"] = json!(0.001);
    let e = reply(&s, json!({"type": "render", "id": 4, "view": state})).unwrap();
    assert_eq!(e["type"], "error");
    assert!(
        e["message"].as_str().unwrap().contains("render.step"),
        "{e}"
    );
    // A view the scene refuses (validated with the volume): the error names the request.
    let mut state = view(&scene());
    state["camera"]["up"] = json!([0.0, 0.0, 0.0]);
    let e = reply(&s, json!({"type": "render", "id": 7, "view": state})).unwrap();
    assert_eq!(
        (e["type"].as_str(), e["id"].as_u64()),
        (Some("error"), Some(7))
    );
    let p = reply(&s, json!({"type": "probe", "id": 5, "point": [16, 16, 16]})).unwrap();
    assert_eq!(p["type"], "probe");
    assert!(reply(
        &s,
        json!({"type": "render", "id": 6, "view": view(&scene())})
    )
    .is_none());
    final_frame(&s, 6);
}

#[test]
fn the_final_frame_is_the_clis_png_byte_for_byte() {
    let s = start();
    let mut state = view(&scene());
    state["camera"]["azimuth"] = json!(37.5);
    assert!(reply(&s, json!({"type": "render", "id": 1, "view": state})).is_none());
    let (header, frame) = final_frame(&s, 1);
    assert_eq!(header["format"], "png");
    let mut scene = scene();
    scene.camera.azimuth = 37.5;
    let volume = Arc::new(scene.load_volume(&|_| unreachable!()).unwrap());
    let cli = Renderer::new(&scene, volume, 1).unwrap().render(None);
    let mut png = Vec::new();
    let bg = scene.image.background.map(|c| c as f32);
    cli.image
        .encode_png(&mut png, scene.image.composite_background.then_some(bg))
        .unwrap();
    assert!(png == frame, "the final frame is the CLI's PNG");
}

#[test]
fn slices_come_through_the_queue() {
    let s = start();
    let m = json!({"type": "slices", "id": 2, "point": [16, 16, 16], "window": [0.0, 1.0]});
    assert!(reply(&s, m).is_none());
    let mut planes = Vec::new();
    let end = Instant::now() + Duration::from_secs(30);
    while planes.len() < 3 && Instant::now() < end {
        if let Some(Outbound::Binary(b)) = s.next(Duration::from_millis(200)) {
            let (h, _) = split_binary(&b).unwrap();
            planes.push(h["plane"].as_str().unwrap().to_string());
        }
    }
    planes.sort();
    assert_eq!(planes, ["axial", "coronal", "sagittal"]);
}

#[test]
fn the_joint_histogram_comes_with_its_axes() {
    let s = start();
    assert!(reply(&s, json!({"type": "histogram2d", "id": 3})).is_none());
    let end = Instant::now() + Duration::from_secs(30);
    while Instant::now() < end {
        if let Some(Outbound::Binary(b)) = s.next(Duration::from_millis(200)) {
            let (h, png) = split_binary(&b).unwrap();
            if h["type"] != "histogram2d" {
                continue;
            }
            assert_eq!(
                (h["id"].as_u64(), h["width"].as_u64()),
                (Some(3), Some(256))
            );
            assert_eq!(h["height"], 128);
            assert!(h["max_gradient"].as_f64().unwrap() > 0.0, "{h}");
            let range = h["value_range"].as_array().unwrap();
            assert!(range[0].as_f64() < range[1].as_f64(), "{h}");
            assert!(h["min_spacing"].as_f64().unwrap() > 0.0);
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
            return;
        }
    }
    panic!("no histogram2d answer");
}

#[test]
fn frames_carry_the_placed_camera() {
    let s = start();
    assert!(reply(
        &s,
        json!({"type": "render", "id": 8, "view": view(&scene())})
    )
    .is_none());
    let (h, _) = final_frame(&s, 8);
    let volume = Arc::new(scene().load_volume(&|_| unreachable!("synthetic")).unwrap());
    let placed = Renderer::new(&scene(), volume, 1).unwrap().camera().clone();
    let cam = &h["camera"];
    for (key, want) in [
        ("eye", placed.eye),
        ("forward", placed.forward),
        ("right", placed.right),
        ("up", placed.up),
    ] {
        let got: Vec<f64> = serde_json::from_value(cam[key].clone()).unwrap();
        assert!(
            (0..3).all(|i| (got[i] - want[i]).abs() < 1e-12),
            "{key}: {got:?} vs {want}"
        );
    }
    assert_eq!(cam["half_height"].as_f64(), Some(placed.half_height));
    assert_eq!(
        cam["projection"],
        serde_json::to_value(placed.projection).unwrap()
    );
    assert_eq!(
        (cam["width"].as_u64(), cam["height"].as_u64()),
        (Some(96), Some(96))
    );
}

#[test]
fn a_newer_request_wins_and_close_ends_the_session() {
    let s = start();
    let mut slow = view(&scene());
    slow["image"]["width"] = json!(2048);
    slow["image"]["height"] = json!(2048);
    slow["render"]["step"] = json!(0.05);
    slow["render"]["acceleration"] = json!("none");
    assert!(reply(&s, json!({"type": "render", "id": 1, "view": slow})).is_none());
    std::thread::sleep(Duration::from_millis(100));
    assert!(reply(
        &s,
        json!({"type": "render", "id": 2, "view": view(&scene())})
    )
    .is_none());
    let start = Instant::now();
    let (h, _) = final_frame(&s, 2);
    assert_eq!(h["id"], 2);
    assert!(
        start.elapsed() < Duration::from_secs(30),
        "the slow frame was cancelled"
    );
    assert!(reply(&s, json!({"type": "render", "id": 3, "view": slow})).is_none());
    s.close();
    s.close();
    assert!(
        s.next(Duration::from_millis(50)).is_none(),
        "nothing after close"
    );
}
