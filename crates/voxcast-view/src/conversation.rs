//! One page's conversation with the viewer, whatever carries it: every message is checked
//! (rate, size, shape, values) before anything acts on it; render requests go to the
//! session's worker thread, slices to a thread of their own, and the rest is answered at
//! once. The WebSocket of `voxcast view` and the embedded [`crate::Session`] are thin
//! adapters around it.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

use serde_json::json;

use crate::outbound::{error, text, Outbound, Outlet};
use crate::protocol::{self, ClientMessage, RateLimit};
use crate::server::Shared;
use crate::slices;
use crate::worker::{self, Job, Slot};

/// A live conversation: its worker runs until [`Conversation::close`] (or drop).
pub(crate) struct Conversation {
    shared: Arc<Shared>,
    slot: Arc<Slot>,
    outlet: Arc<dyn Outlet>,
    rate: RateLimit,
}

impl Conversation {
    /// Starts the worker; its frames, and the slices, go to `outlet`. Returns the
    /// conversation and, when the worker could not start, the error to send the page.
    pub fn start(shared: Arc<Shared>, outlet: Arc<dyn Outlet>) -> (Conversation, Option<Outbound>) {
        let slot = Arc::new(Slot::default());
        let started = {
            let (slot, shared, outlet) = (slot.clone(), shared.clone(), outlet.clone());
            std::thread::Builder::new()
                .name("voxcast-view-session".into())
                .spawn(move || worker::worker(&slot, &shared, &*outlet))
        };
        let failed = started
            .is_err()
            .then(|| error(None, "the server cannot start a render thread"));
        let limits = shared.limits;
        let conversation = Conversation {
            shared,
            slot,
            outlet,
            rate: RateLimit::new(limits.messages_per_second, limits.message_burst),
        };
        (conversation, failed)
    }

    /// The first message of every session: the scene, the volume, the presets.
    pub fn hello(&self) -> Outbound {
        Outbound::Text(self.shared.hello.clone())
    }

    /// Acts on one client text message; returns the direct reply (an error, a probe, a
    /// saved scene), if any. Frames and slices follow through the outlet.
    pub fn receive(&mut self, text: &str) -> Option<Outbound> {
        if !self.rate.allow(Instant::now()) {
            return Some(error(None, "too many messages: this one was dropped"));
        }
        match protocol::parse(text, &self.shared.limits) {
            Err(e) => Some(error(None, &e)),
            Ok(m) => self.handle(m),
        }
    }

    /// The reply to a binary client message, which the protocol has none of.
    pub fn refuse_binary() -> Outbound {
        error(None, "binary messages are not accepted")
    }

    /// Ends the conversation: the worker stops, the frame in flight is cancelled.
    pub fn close(&self) {
        self.slot.close();
    }

    fn handle(&self, message: ClientMessage) -> Option<Outbound> {
        let shared = &self.shared;
        match message {
            ClientMessage::Render {
                id,
                view,
                interactive,
                quality,
            } => match shared.scene_for(&view) {
                Err(e) => Some(error(Some(id), &e)),
                Ok(scene) => {
                    self.slot.submit(Job {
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
                Ok(mut scene) => {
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
                let (shared, outlet) = (shared.clone(), self.outlet.clone());
                let spawned = std::thread::Builder::new()
                    .name("voxcast-view-histogram2d".into())
                    .spawn(move || {
                        let (fields, png) = shared.joint_histogram.get(&shared.volume);
                        let mut header = fields.clone();
                        header["type"] = json!("histogram2d");
                        header["id"] = json!(id);
                        outlet.send(Outbound::Binary(protocol::binary(&header, png)));
                    });
                spawned
                    .is_err()
                    .then(|| error(Some(id), "the server cannot start a histogram thread"))
            }
            ClientMessage::Slices { id, point, window } => {
                let (volume, outlet) = (shared.volume.clone(), self.outlet.clone());
                let spawned = std::thread::Builder::new()
                    .name("voxcast-view-slices".into())
                    .spawn(move || {
                        for plane in slices::Plane::ALL {
                            let s = slices::slice(&volume, plane, point, window);
                            let header = json!({
                                "type": "slice", "id": id, "plane": plane.name(), "axis": s.axis,
                                "axes": [s.axes.0, s.axes.1], "width": s.width, "height": s.height,
                                "point": point,
                            });
                            let bytes = protocol::binary(&header, &slices::encode_png(&s));
                            if !outlet.send(Outbound::Binary(bytes)) {
                                return;
                            }
                        }
                    });
                spawned
                    .is_err()
                    .then(|| error(Some(id), "the server cannot start a slice thread"))
            }
        }
    }
}

impl Drop for Conversation {
    fn drop(&mut self) {
        self.slot.close();
    }
}
