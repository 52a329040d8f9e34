//! The viewer without its web server, for a host that carries the messages itself (the
//! Jupyter widget): the same checks, worker, progressive passes, slices and probes as a
//! page's WebSocket, behind a blocking API callable from any thread.

use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::Result;

use crate::conversation::Conversation;
use crate::outbound::Outbound;
use crate::server::{Shared, ViewerConfig};

/// Frames and slices a session holds for its reader before its worker waits (as the
/// WebSocket's writer channel does).
const QUEUE: usize = 8;

/// One page's session, embedded: client messages in through [`Session::receive`], server
/// messages out through [`Session::next`]. It is started from a [`ViewerConfig`] whose `bind`
/// is unused.
pub struct Session {
    conversation: Mutex<Conversation>,
    hello: String,
    queue: Mutex<Option<Receiver<Outbound>>>,
    /// The session's own end of the queue: `next` waits out its timeout (rather than
    /// returning at once) while no worker or slice thread holds a sender.
    _sender: SyncSender<Outbound>,
}

impl Session {
    /// Prepares the scene (explicit transfer function, histogram, presets) and starts the
    /// session's worker. The hello is [`Session::hello`], not queued.
    pub fn start(config: ViewerConfig) -> Result<Session> {
        let shared = Arc::new(Shared::prepare(config, Vec::new(), String::new())?);
        let hello = shared.hello.clone();
        let (sender, receiver) = sync_channel(QUEUE);
        let (conversation, failed) = Conversation::start(shared, Arc::new(sender.clone()));
        if let Some(Outbound::Text(e)) = failed {
            anyhow::bail!("{e}");
        }
        Ok(Session {
            hello,
            conversation: Mutex::new(conversation),
            queue: Mutex::new(Some(receiver)),
            _sender: sender,
        })
    }

    /// The first message a page needs: the scene, the volume's geometry and histogram, the
    /// presets and views (JSON text).
    pub fn hello(&self) -> &str {
        &self.hello
    }

    /// Acts on one client message (JSON text); returns the direct reply (an error, a probe,
    /// a saved scene), if any. Bad messages get an `error` reply, never a panic.
    pub fn receive(&self, text: &str) -> Option<Outbound> {
        let mut c = self.conversation.lock().unwrap_or_else(|p| p.into_inner());
        c.receive(text)
    }

    /// The next frame or slice, waiting at most `timeout`; `None` on timeout or once the
    /// session is closed.
    pub fn next(&self, timeout: Duration) -> Option<Outbound> {
        let queue = self.queue.lock().unwrap_or_else(|p| p.into_inner());
        match queue.as_ref()?.recv_timeout(timeout) {
            Ok(m) => Some(m),
            Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => None,
        }
    }

    /// Ends the session: the frame in flight is cancelled, the worker stops and drops its
    /// renderer, queued messages are dropped. Idempotent.
    pub fn close(&self) {
        self.conversation
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .close();
        // Dropping the receiver unblocks a worker waiting to queue a frame.
        self.queue.lock().unwrap_or_else(|p| p.into_inner()).take();
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        self.close();
    }
}
