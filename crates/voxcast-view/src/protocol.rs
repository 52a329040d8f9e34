//! The WebSocket protocol between the page and the server: what each side may send, and the
//! checks every client message passes before anything acts on it.
//!
//! Client messages are JSON text. Server messages are JSON text (`hello`, `error`, `probe`,
//! `scene`) or binary: a little-endian `u32` header length, the JSON header, then the image
//! bytes (`frame`, `slice`).

use serde::{Deserialize, Serialize};
use voxcast::scene::{CameraSpec, ImageSpec, RenderSpec, TransferFunctionSpec};

/// Bounds on what one client may ask of the server.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Largest client message, bytes (larger ones get an error and are dropped).
    pub max_message_bytes: usize,
    /// Messages per second a client may send on average...
    pub messages_per_second: f64,
    /// ...and in a burst.
    pub message_burst: f64,
    /// Largest image side a client may ask for (screenshots at a chosen size included).
    pub max_image_side: u32,
    /// Largest image a client may ask for, pixels.
    pub max_image_pixels: u64,
    /// Smallest step a client may ask for, voxels (smaller ones would make frames take
    /// minutes).
    pub min_step: f64,
    /// Most transfer-function points (opacity, colour or gradient opacity, each).
    pub max_tf_points: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_message_bytes: 64 * 1024,
            messages_per_second: 120.0,
            message_burst: 240.0,
            max_image_side: 4096,
            max_image_pixels: 4096 * 4096,
            min_step: 0.05,
            max_tf_points: 256,
        }
    }
}

/// The part of a scene the page controls: everything but the volume, which stays the one
/// the server was started with (no paths come from the client).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewState {
    /// Classification.
    pub transfer_function: TransferFunctionSpec,
    /// The view.
    pub camera: CameraSpec,
    /// Image size and background.
    pub image: ImageSpec,
    /// Integration settings (`backend` is ignored: the server's is used).
    pub render: RenderSpec,
    /// The labels' styles, when the viewer draws a label map (the file stays the server's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub labels: Option<voxcast::label::LabelsSpec>,
    /// The channels' styles, when the volume has several (their files stay the server's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channels: Option<Vec<voxcast::channel::ChannelSpec>>,
}

/// A message from the page.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum ClientMessage {
    /// Render this state; `interactive` while the person is dragging (coarse frames first,
    /// the full-quality one once input stops).
    Render {
        /// Echoed in the frames' headers.
        id: u64,
        /// The state to render.
        view: ViewState,
        /// Input is still moving.
        #[serde(default)]
        interactive: bool,
        /// JPEG quality of the coarse frames, 10..=100 (default 85).
        #[serde(default)]
        quality: Option<u8>,
    },
    /// The three orthogonal slices through a voxel.
    Slices {
        /// Echoed in the slices' headers.
        id: u64,
        /// The crosshair, grid indices (i, j, k).
        point: [u32; 3],
        /// Window (lower, upper) in data units for the grey levels.
        window: [f64; 2],
    },
    /// The value and patient position of a voxel.
    Probe {
        /// Echoed in the answer.
        id: u64,
        /// Grid indices (i, j, k).
        point: [u32; 3],
    },
    /// The value × gradient-magnitude histogram (the 2D transfer-function editor's
    /// backdrop).
    Histogram2d {
        /// Echoed in the answer.
        id: u64,
    },
    /// The scene JSON of this state (what "save scene" downloads).
    Save {
        /// Echoed in the answer.
        id: u64,
        /// The state to save.
        view: ViewState,
    },
}

/// Parses and checks one client message: size, JSON shape, then the values against `limits`
/// (scene validation proper happens when the state is combined with the volume).
pub fn parse(text: &str, limits: &Limits) -> Result<ClientMessage, String> {
    if text.len() > limits.max_message_bytes {
        return Err(format!(
            "message of {} bytes is over the limit of {} bytes",
            text.len(),
            limits.max_message_bytes
        ));
    }
    let message: ClientMessage =
        serde_json::from_str(text).map_err(|e| format!("bad message: {e}"))?;
    match &message {
        ClientMessage::Render { view, .. } | ClientMessage::Save { view, .. } => {
            check_view(view, limits)?
        }
        ClientMessage::Slices { window, .. } => {
            if !(window[0].is_finite() && window[1].is_finite() && window[0] < window[1]) {
                return Err(format!(
                    "slices.window: needs finite lower < upper, got {window:?}"
                ));
            }
        }
        ClientMessage::Probe { .. } | ClientMessage::Histogram2d { .. } => {}
    }
    Ok(message)
}

fn check_view(view: &ViewState, limits: &Limits) -> Result<(), String> {
    let im = &view.image;
    if im.width == 0
        || im.height == 0
        || im.width > limits.max_image_side
        || im.height > limits.max_image_side
        || im.width as u64 * im.height as u64 > limits.max_image_pixels
    {
        return Err(format!(
            "image: {}×{} is outside 1..={} per side and {} pixels",
            im.width, im.height, limits.max_image_side, limits.max_image_pixels
        ));
    }
    let step = view.render.step;
    if !(step.is_finite() && step >= limits.min_step) {
        return Err(format!(
            "render.step: {step} is below the viewer's smallest step {}",
            limits.min_step
        ));
    }
    check_tf(&view.transfer_function, "transfer_function", limits)?;
    if let Some(channels) = &view.channels {
        if channels.len() > voxcast::channel::MAX_CHANNELS {
            return Err(format!("channels: {} entries", channels.len()));
        }
        for (i, c) in channels.iter().enumerate() {
            check_tf(
                &c.transfer_function,
                &format!("channels[{i}].transfer_function"),
                limits,
            )?;
        }
    }
    if view
        .labels
        .as_ref()
        .is_some_and(|l| l.entries.len() > crate::labels::MAX_ENTRIES)
    {
        return Err(format!(
            "labels.entries: more than {} entries",
            crate::labels::MAX_ENTRIES
        ));
    }
    Ok(())
}

/// A page's transfer function `key`: points only (no files), within the point limit.
fn check_tf(tf: &TransferFunctionSpec, key: &str, limits: &Limits) -> Result<(), String> {
    if tf.preset_file.is_some() || tf.colormap.is_some() {
        return Err(format!(
            "{key}: the page sends points, not files (preset_file, colormap): \
             give preset files to `voxcast view --preset-file`"
        ));
    }
    let counts = [
        tf.opacity.as_ref().map_or(0, Vec::len),
        tf.color.as_ref().map_or(0, Vec::len),
        tf.gradient_opacity.as_ref().map_or(0, Vec::len),
    ];
    if counts.iter().any(|&n| n > limits.max_tf_points) {
        return Err(format!("{key}: more than {} points", limits.max_tf_points));
    }
    Ok(())
}

/// A token bucket: `rate` messages per second on average, bursts up to `burst`.
#[derive(Debug)]
pub struct RateLimit {
    rate: f64,
    burst: f64,
    tokens: f64,
    last: std::time::Instant,
}

impl RateLimit {
    /// A full bucket.
    pub fn new(rate: f64, burst: f64) -> RateLimit {
        RateLimit {
            rate,
            burst,
            tokens: burst,
            last: std::time::Instant::now(),
        }
    }

    /// Takes one message's token at `now`; `false` when the client is over its rate.
    pub fn allow(&mut self, now: std::time::Instant) -> bool {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        self.last = now;
        self.tokens = (self.tokens + dt * self.rate).min(self.burst);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

/// A binary server message: `u32` LE header length, the JSON header, the payload.
pub fn binary(header: &serde_json::Value, payload: &[u8]) -> Vec<u8> {
    let head = header.to_string();
    let mut out = Vec::with_capacity(4 + head.len() + payload.len());
    out.extend_from_slice(&(head.len() as u32).to_le_bytes());
    out.extend_from_slice(head.as_bytes());
    out.extend_from_slice(payload);
    out
}

/// Splits a binary server message into its header and payload (for tests and tools).
pub fn split_binary(bytes: &[u8]) -> Option<(serde_json::Value, &[u8])> {
    let len = u32::from_le_bytes(bytes.get(..4)?.try_into().ok()?) as usize;
    let head = bytes.get(4..4 + len)?;
    let header = serde_json::from_slice(head).ok()?;
    Some((header, &bytes[4 + len..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view_json(width: u32, step: f64) -> String {
        format!(
            r#"{{"type":"render","id":1,"interactive":true,"view":{{
            "transfer_function":{{"preset":"grayscale"}},"camera":{{}},
            "image":{{"width":{width},"height":64}},"render":{{"step":{step}}}}}}}"#
        )
    }

    #[test]
    fn a_render_message_parses_with_schema_defaults() {
        match parse(&view_json(64, 0.5), &Limits::default()).unwrap() {
            ClientMessage::Render {
                id,
                view,
                interactive,
                ..
            } => {
                assert_eq!(id, 1);
                assert!(interactive);
                assert_eq!(view.image.width, 64);
                assert_eq!(view.render.step, 0.5);
                assert_eq!(view.camera, CameraSpec::default());
            }
            m => panic!("parsed as {m:?}"),
        }
    }

    #[test]
    fn bad_messages_are_refused_with_a_reason() {
        let l = Limits::default();
        let cases = [
            ("not json", "bad message"),
            (r#"{"type":"format-disk"}"#, "unknown variant"),
            (r#"{"type":"probe","id":1}"#, "missing field"),
            (&view_json(0, 0.5), "image"),
            (&view_json(5000, 0.5), "image"),
            (&view_json(64, 0.001), "render.step"),
            (
                r#"{"type":"slices","id":1,"point":[0,0,0],"window":[5,1]}"#,
                "window",
            ),
            (
                &view_json(64, 0.5).replace(r#""camera":{}"#, r#""camera":{"zoom":2}"#),
                "unknown field",
            ),
            (
                &view_json(64, 0.5).replace(
                    r#"{"preset":"grayscale"}"#,
                    r#"{"preset":"CT-Bone","preset_file":"/etc/passwd"}"#,
                ),
                "not files",
            ),
            (
                &view_json(64, 0.5).replace(
                    r#"{"preset":"grayscale"}"#,
                    r#"{"preset":"grayscale","colormap":{"file":"/etc/passwd","name":"x"}}"#,
                ),
                "not files",
            ),
        ];
        for (text, reason) in cases {
            let e = parse(text, &l).expect_err(text);
            assert!(e.contains(reason), "{text}: {e}");
        }
        let big = format!("{}{}", view_json(64, 0.5), " ".repeat(l.max_message_bytes));
        assert!(parse(&big, &l).unwrap_err().contains("over the limit"));
        let points: Vec<String> = (0..300)
            .map(|i| format!("[{},0.5]", i as f64 / 300.0))
            .collect();
        let many = view_json(64, 0.5).replace(
            r#"{"preset":"grayscale"}"#,
            &format!(
                r#"{{"preset":"grayscale","opacity":[{}]}}"#,
                points.join(",")
            ),
        );
        assert!(parse(&many, &l).unwrap_err().contains("points"));
    }

    #[test]
    fn the_rate_limit_allows_a_burst_then_the_rate() {
        let mut r = RateLimit::new(10.0, 5.0);
        let t0 = std::time::Instant::now();
        let allowed = (0..20).filter(|_| r.allow(t0)).count();
        assert_eq!(allowed, 5);
        // One second later, ten more (not more than the burst).
        let t1 = t0 + std::time::Duration::from_secs(1);
        assert_eq!((0..20).filter(|_| r.allow(t1)).count(), 5);
        let t2 = t1 + std::time::Duration::from_millis(200);
        assert_eq!((0..20).filter(|_| r.allow(t2)).count(), 2);
    }

    #[test]
    fn binary_messages_split_back() {
        let h = serde_json::json!({"type": "frame", "id": 3});
        let b = binary(&h, b"abc");
        let (h2, p) = split_binary(&b).unwrap();
        assert_eq!(h2, h);
        assert_eq!(p, b"abc");
        assert!(split_binary(&b[..3]).is_none());
    }
}

/// The camera a frame was rendered with, as its header carries it: the page projects its
/// clipping widgets with the very camera the engine placed (eye, unit forward/right/up,
/// projection, half the view height at unit distance or in world units, the frame's size).
pub fn placed_camera(c: &voxcast::camera::Camera) -> serde_json::Value {
    serde_json::json!({
        "eye": c.eye.to_array(), "forward": c.forward.to_array(), "right": c.right.to_array(),
        "up": c.up.to_array(), "half_height": c.half_height, "projection": c.projection,
        "width": c.width, "height": c.height,
    })
}
