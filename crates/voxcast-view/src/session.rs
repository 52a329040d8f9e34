//! One page's WebSocket: the reader hands each text message to the page's
//! [`Conversation`] and writes its direct replies; the worker's frames and the slices reach
//! the socket's writer through a bounded channel.

use std::sync::Arc;

use axum::extract::ws::{Message, WebSocket};
use futures_util::{SinkExt, StreamExt};
use tokio::sync::mpsc;

use crate::conversation::Conversation;
use crate::outbound::Outbound;
use crate::server::Shared;

/// Serves one WebSocket until the page goes away.
pub(crate) async fn run(socket: WebSocket, shared: Arc<Shared>) {
    let (mut sink, mut stream) = socket.split();
    let (tx, mut rx) = mpsc::channel::<Outbound>(8);
    let writer = tokio::spawn(async move {
        while let Some(m) = rx.recv().await {
            let m = match m {
                Outbound::Text(t) => Message::Text(t.into()),
                Outbound::Binary(b) => Message::Binary(b.into()),
            };
            if sink.send(m).await.is_err() {
                break;
            }
        }
    });
    let (mut conversation, failed) = Conversation::start(shared, Arc::new(tx.clone()));
    if let Some(e) = failed {
        let _ = tx.send(e).await;
    }
    let _ = tx.send(conversation.hello()).await;
    while let Some(Ok(message)) = stream.next().await {
        let reply = match message {
            Message::Text(t) => conversation.receive(&t),
            Message::Close(_) => break,
            Message::Binary(_) => Some(Conversation::refuse_binary()),
            _ => continue,
        };
        if let Some(r) = reply {
            if tx.send(r).await.is_err() {
                break;
            }
        }
    }
    conversation.close();
    drop(conversation);
    drop(tx);
    let _ = writer.await;
}
