//! The live view: a recording's channels served over the Foxglove WebSocket protocol, so
//! Foxglove connects to a running robot (`graspline run --view`).
//!
//! The same [`RecordingWriter`](crate::RecordingWriter) messages, schemas and times as a
//! file, through the `foxglove` crate's WebSocket server (its `live_visualization`
//! feature: tokio, on threads of its own, under the recorder's idle priority). The server
//! binds to a loopback address only: a robot's camera stream is not for the network it is
//! on, and a remote viewer reaches it through an SSH tunnel. A message is encoded only when
//! a client subscribes to its channel, so the view costs nearly nothing until one does.

use std::net::SocketAddr;
use std::sync::Arc;

use foxglove::{
    ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer,
    WebSocketServerHandle,
};

use crate::RecordingError;

pub(crate) struct LiveTarget {
    ctx: Arc<Context>,
    server: Option<WebSocketServerHandle>,
    channels: Vec<Arc<RawChannel>>,
    addr: SocketAddr,
}

impl LiveTarget {
    /// Serves on `addr` (loopback only; port 0 picks a free one).
    pub fn start(addr: SocketAddr) -> Result<Self, RecordingError> {
        if !addr.ip().is_loopback() {
            return Err(RecordingError::Live(format!(
                "{addr}: the live view serves on a loopback address only (127.0.0.1 or ::1; reach it from elsewhere through an SSH tunnel)"
            )));
        }
        let ctx = Context::new();
        let server = WebSocketServer::new()
            .name("graspline")
            .bind(addr.ip().to_string(), addr.port())
            .context(&ctx)
            .start_blocking()
            .map_err(|e| RecordingError::Live(format!("{addr}: {e}")))?;
        let addr = SocketAddr::new(addr.ip(), server.port());
        Ok(Self {
            ctx,
            server: Some(server),
            channels: Vec::new(),
            addr,
        })
    }

    /// Where it listens (the port chosen when 0 was asked).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    pub fn add_channel(
        &mut self,
        topic: &str,
        schema: Schema,
        message_encoding: &str,
    ) -> Result<u16, RecordingError> {
        let ch = ChannelBuilder::new(topic)
            .message_encoding(message_encoding)
            .schema(schema)
            .context(&self.ctx)
            .build_raw()
            .map_err(|e| RecordingError::Live(format!("channel {topic}: {e}")))?;
        self.channels.push(ch);
        Ok((self.channels.len() - 1) as u16)
    }

    /// Whether a client subscribes to the channel (otherwise nothing need be encoded).
    pub fn wanted(&self, channel: u16) -> bool {
        self.channels
            .get(channel as usize)
            .is_some_and(|c| c.has_sinks())
    }

    pub fn write(&self, channel: u16, log_time_ns: u64, msg: &[u8]) {
        if let Some(c) = self.channels.get(channel as usize) {
            c.log_with_meta(
                msg,
                PartialMetadata {
                    log_time: Some(log_time_ns),
                },
            );
        }
    }

    /// Closes the clients' connections and stops the server.
    pub fn stop(&mut self) {
        if let Some(s) = self.server.take() {
            s.stop().wait_blocking();
        }
    }
}

impl Drop for LiveTarget {
    fn drop(&mut self) {
        self.stop();
    }
}
