//! `pico tap foxglove`: a Foxglove WebSocket server attached to a running
//! set like every tap — it subscribes, publishes nothing into the set and
//! cannot slow it — serving [`super::channels`]'s channels live to
//! Foxglove or Lichtblick (`ws://HOST:PORT`).

use super::TapError;
use super::channels::Channels;
use super::record::{Out, follow};
use foxglove::{Context, WebSocketServer};
use pico_world::Scenario;
use std::sync::Arc;

/// What `pico tap foxglove` was asked.
#[derive(Debug, Clone)]
pub struct LiveRequest {
    /// The address to serve on (default 127.0.0.1: this machine only).
    pub bind: String,
    /// The port (0: any free one, printed).
    pub port: u16,
}

struct Live {
    channels: Channels,
}

impl Out for Live {
    fn take(&mut self, _: usize, service: &str, _: u64, bytes: &[u8]) -> Result<(), TapError> {
        self.channels.take(service, bytes);
        Ok(())
    }
    fn flush(&mut self) -> Result<(), TapError> {
        Ok(())
    }
}

/// Serves the set in `instance` until Ctrl-C, SIGTERM or the set's end.
pub fn serve(instance: Option<&str>, req: &LiveRequest) -> Result<(), TapError> {
    let instance = crate::client::pick_instance(instance)?;
    let about = crate::about::About::read(&instance);
    let world = about.as_ref().and_then(|a| {
        let path = a.scenario.as_deref()?;
        Scenario::load(path, a.seed)
            .inspect_err(|e| tracing::warn!("the map is not served: {e}"))
            .ok()
    });
    if req.bind != "127.0.0.1" && req.bind != "localhost" && req.bind != "::1" {
        tracing::warn!(
            bind = req.bind,
            "serving on an address other machines may reach: anyone who can connect sees the robot"
        );
    }
    let ctx: Arc<Context> = Context::new();
    let server = WebSocketServer::new()
        .name(format!("pico {}", instance.name()))
        .bind(req.bind.clone(), req.port)
        .context(&ctx)
        .start_blocking()
        .map_err(|e| {
            TapError::BadInput(format!("cannot serve on {}:{}: {e}", req.bind, req.port))
        })?;
    let port = server.port();
    crate::say!(
        "pico tap foxglove: serving instance `{}` on ws://{}:{port} (open it in Foxglove or Lichtblick)",
        instance.name(),
        req.bind
    );
    use std::io::Write;
    let _ = std::io::stdout().flush();
    let mut live = Live {
        channels: Channels::new(&ctx, world.as_ref()),
    };
    let followed = follow(&instance, &[], None, &mut live, false);
    server.stop().wait_blocking();
    followed.map(|_| ())
}
