//! What a session says to its page, independent of what carries it (the WebSocket of `voxcast
//! view`, a Jupyter widget's comm): JSON text or a binary frame or slice.

/// One server message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outbound {
    /// JSON text (`hello`, `error`, `probe`, `scene`).
    Text(String),
    /// A binary message: `u32` LE header length, JSON header, image bytes (`frame`, `slice`).
    Binary(Vec<u8>),
}

/// Where a session's worker threads put their messages. `send` may block while the
/// transport is full (back-pressure on the renderer) and returns `false` once the page is
/// gone, which ends the sender.
pub trait Outlet: Send + Sync + 'static {
    /// Hands one message on; `false` when nobody will read it any more.
    fn send(&self, message: Outbound) -> bool;
}

/// A bounded standard channel (the embedded [`crate::Session`]).
impl Outlet for std::sync::mpsc::SyncSender<Outbound> {
    fn send(&self, message: Outbound) -> bool {
        std::sync::mpsc::SyncSender::send(self, message).is_ok()
    }
}

/// Tokio's bounded channel to the WebSocket writer; called from the worker threads only
/// (never from the async reader, where `blocking_send` would panic).
impl Outlet for tokio::sync::mpsc::Sender<Outbound> {
    fn send(&self, message: Outbound) -> bool {
        self.blocking_send(message).is_ok()
    }
}

/// A JSON text message.
pub(crate) fn text(v: serde_json::Value) -> Outbound {
    Outbound::Text(v.to_string())
}

/// An `error` message, with the request id it answers when there is one.
pub(crate) fn error(id: Option<u64>, message: &str) -> Outbound {
    text(serde_json::json!({"type": "error", "id": id, "message": message}))
}
