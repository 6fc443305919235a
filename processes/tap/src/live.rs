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
    /// Web page origins allowed besides loopback pages ([`super::guard`]).
    pub allow_origins: Vec<String>,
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
    let instance = pico_supervisor::client::pick_instance(instance)?;
    let about = pico_supervisor::about::About::read(&instance);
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
    // The door on the address asked for; the server behind it on loopback.
    let door = std::net::TcpListener::bind((req.bind.as_str(), req.port)).map_err(|e| {
        TapError::BadInput(format!("cannot serve on {}:{}: {e}", req.bind, req.port))
    })?;
    let port = door
        .local_addr()
        .map_err(|e| TapError::BadInput(format!("cannot serve on {}: {e}", req.bind)))?
        .port();
    let ctx: Arc<Context> = Context::new();
    let server = WebSocketServer::new()
        .name(format!("pico {}", instance.name()))
        .bind("127.0.0.1", 0)
        .context(&ctx)
        .start_blocking()
        .map_err(|e| TapError::BadInput(format!("cannot start the live server: {e}")))?;
    let inner = std::net::SocketAddr::from(([127, 0, 0, 1], server.port()));
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let allowed = super::guard::Allowed {
        origins: req.allow_origins.clone(),
        bind: req.bind.clone(),
    };
    let guard = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || super::guard::serve(door, inner, allowed, stop))
    };
    pico_supervisor::say!(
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
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = guard.join();
    server.stop().wait_blocking();
    followed.map(|_| ())
}
