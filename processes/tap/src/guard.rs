//! The door of `pico tap foxglove`: every connection's HTTP upgrade request
//! is read and judged before it reaches the Foxglove server, which listens on
//! a loopback port of its own. A browser lets any page it shows open a
//! WebSocket to 127.0.0.1, and says which page asked in `Origin`; a DNS
//! rebinding page reaches a loopback port under a name of its own, which
//! `Host` gives away. So a request is passed on only when its `Host` names
//! this machine's loopback (or the address served on) and its `Origin`, if it
//! has one, is a loopback page or one of the allowed origins
//! (`--allow-origin`). Everything else gets `403 Forbidden`, and each refused
//! client is logged once.

use std::collections::BTreeSet;
use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The longest request head read.
const MAX_HEAD: usize = 16 * 1024;
/// How long a client may take to send its request head.
const HEAD_TIMEOUT: Duration = Duration::from_secs(5);

/// Who may connect.
#[derive(Debug, Clone, Default)]
pub struct Allowed {
    /// Origins allowed besides loopback pages (`https://app.foxglove.dev`).
    pub origins: Vec<String>,
    /// The address served on (a `Host` naming it is this machine).
    pub bind: String,
}

/// Why a request is refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// No `Host`, or one that is not this machine.
    Host(String),
    /// An `Origin` that is neither loopback nor allowed.
    Origin(String),
    /// Not an HTTP request head within the limits.
    Malformed,
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Host(h) => write!(f, "Host `{h}` is not this machine"),
            Self::Origin(o) => write!(
                f,
                "Origin `{o}` is not a loopback page nor allowed (--allow-origin)"
            ),
            Self::Malformed => write!(f, "not an HTTP request within {MAX_HEAD} bytes"),
        }
    }
}

/// The host part of `authority` (`host[:port]`, `[v6][:port]`), lowercase.
fn host_of(authority: &str) -> String {
    let a = authority.trim().to_ascii_lowercase();
    if let Some(rest) = a.strip_prefix('[') {
        return rest.split(']').next().unwrap_or_default().to_owned();
    }
    a.rsplit_once(':')
        .filter(|(_, port)| port.bytes().all(|b| b.is_ascii_digit()))
        .map_or(a.clone(), |(h, _)| h.to_owned())
}

fn loopback(host: &str) -> bool {
    host == "localhost"
        || host.ends_with(".localhost")
        || host == "::1"
        || host
            .parse::<std::net::Ipv4Addr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// Judges a request head: `Ok` to pass it on.
pub fn judge(head: &str, allowed: &Allowed) -> Result<(), Refusal> {
    let mut lines = head.split("\r\n");
    if !lines.next().is_some_and(|l| l.starts_with("GET ")) {
        return Err(Refusal::Malformed);
    }
    let (mut host, mut origin) = (None, None);
    for l in lines {
        if let Some((k, v)) = l.split_once(':') {
            match k.trim().to_ascii_lowercase().as_str() {
                "host" => host = Some(v.trim().to_owned()),
                "origin" => origin = Some(v.trim().to_owned()),
                _ => {}
            }
        }
    }
    let host = host.ok_or_else(|| Refusal::Host(String::new()))?;
    let h = host_of(&host);
    if !(loopback(&h) || h == host_of(&allowed.bind)) {
        return Err(Refusal::Host(host));
    }
    if let Some(o) = origin {
        let lower = o.to_ascii_lowercase();
        let listed = allowed
            .origins
            .iter()
            .any(|a| a.trim_end_matches('/').eq_ignore_ascii_case(&lower));
        let page = lower
            .split_once("://")
            .map(|(scheme, rest)| (scheme, host_of(rest.split('/').next().unwrap_or_default())));
        let local =
            page.is_some_and(|(scheme, h)| (scheme == "http" || scheme == "https") && loopback(&h));
        if !(listed || local) {
            return Err(Refusal::Origin(o));
        }
    }
    Ok(())
}

/// What a viewer may send the server within [`CLIENT_WINDOW`]: its
/// subscriptions and requests are a few hundred bytes each; a flood (one
/// frame of 200,000 subscriptions is 7.5 MB) would only make the server log
/// an error per item.
const CLIENT_BUDGET: usize = 1 << 20;
/// The window [`CLIENT_BUDGET`] is counted over.
const CLIENT_WINDOW: Duration = Duration::from_secs(10);

/// Copies what the viewer sends to the server until either side closes;
/// `Err(bytes)` when the viewer sends more than [`CLIENT_BUDGET`] within a
/// window.
fn pass_bounded(from: &mut TcpStream, to: &mut TcpStream) -> Result<(), usize> {
    let mut buf = vec![0u8; 16 * 1024];
    let mut sent = 0usize;
    #[allow(clippy::disallowed_methods)] // a tool's rate limit, not robot time
    let mut window = std::time::Instant::now();
    loop {
        let n = match from.read(&mut buf) {
            Ok(0) | Err(_) => return Ok(()),
            Ok(n) => n,
        };
        if window.elapsed() > CLIENT_WINDOW {
            #[allow(clippy::disallowed_methods)]
            {
                window = std::time::Instant::now();
            }
            sent = 0;
        }
        sent += n;
        if sent > CLIENT_BUDGET {
            return Err(sent);
        }
        if to.write_all(&buf[..n]).is_err() {
            return Ok(());
        }
    }
}

/// Reads a request head (through the blank line) from `s`.
fn read_head(s: &mut TcpStream) -> Option<Vec<u8>> {
    s.set_read_timeout(Some(HEAD_TIMEOUT)).ok()?;
    let mut head = Vec::with_capacity(1024);
    let mut buf = [0u8; 1024];
    while !head.windows(4).any(|w| w == b"\r\n\r\n") {
        let n = s.read(&mut buf).ok()?;
        if n == 0 || head.len() + n > MAX_HEAD {
            return None;
        }
        head.extend_from_slice(&buf[..n]);
    }
    s.set_read_timeout(None).ok()?;
    Some(head)
}

/// Serves the door on `listener` until `stop`, passing allowed connections
/// to the server at `inner`.
pub fn serve(listener: TcpListener, inner: SocketAddr, allowed: Allowed, stop: Arc<AtomicBool>) {
    let refused: Arc<Mutex<BTreeSet<std::net::IpAddr>>> = Arc::default();
    let _ = listener.set_nonblocking(true);
    while !stop.load(Ordering::Relaxed) {
        let (client, addr) = match listener.accept() {
            Ok(c) => c,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
            Err(e) => {
                tracing::warn!("the live server cannot accept: {e}");
                std::thread::sleep(Duration::from_millis(200));
                continue;
            }
        };
        let (allowed, refused) = (allowed.clone(), Arc::clone(&refused));
        std::thread::spawn(move || pass(client, addr, inner, &allowed, &refused));
    }
}

/// One connection: judged, then refused or joined to the server.
fn pass(
    mut client: TcpStream,
    addr: SocketAddr,
    inner: SocketAddr,
    allowed: &Allowed,
    refused: &Mutex<BTreeSet<std::net::IpAddr>>,
) {
    let _ = client.set_nonblocking(false);
    let head = read_head(&mut client);
    let verdict = head
        .as_deref()
        .map(String::from_utf8_lossy)
        .map_or(Err(Refusal::Malformed), |h| judge(&h, allowed));
    if let Err(why) = verdict {
        let first = refused.lock().is_ok_and(|mut r| r.insert(addr.ip()));
        if first {
            tracing::warn!(client = %addr, "a connection to the live server refused: {why}");
        }
        let body = format!("refused: {why}\n");
        let _ = write!(
            client,
            "HTTP/1.1 403 Forbidden\r\nContent-Type: text/plain\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        );
        let _ = client.shutdown(Shutdown::Both);
        return;
    }
    let Ok(mut server) = TcpStream::connect(inner) else {
        return;
    };
    let _ = server.set_nodelay(true);
    let _ = client.set_nodelay(true);
    if head.is_some_and(|h| server.write_all(&h).is_err()) {
        return;
    }
    let (Ok(mut c2), Ok(mut s2)) = (client.try_clone(), server.try_clone()) else {
        return;
    };
    let up = std::thread::spawn(move || {
        if let Err(sent) = pass_bounded(&mut c2, &mut s2) {
            tracing::warn!(client = %addr, "a viewer sent {sent} bytes within {CLIENT_WINDOW:?}, more than the {CLIENT_BUDGET} a viewer's requests take: disconnected");
            let _ = c2.shutdown(Shutdown::Both);
        }
        let _ = s2.shutdown(Shutdown::Write);
    });
    let _ = std::io::copy(&mut server, &mut client);
    let _ = client.shutdown(Shutdown::Both);
    let _ = up.join();
}

#[cfg(test)]
mod tests {
    use super::*;

    fn head(host: &str, origin: Option<&str>) -> String {
        let mut h = format!("GET / HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\n");
        if let Some(o) = origin {
            h.push_str(&format!("Origin: {o}\r\n"));
        }
        h + "\r\n"
    }

    #[test]
    fn loopback_pages_and_allowed_origins_pass_and_the_rest_are_refused() {
        let allowed = Allowed {
            origins: vec!["https://app.foxglove.dev".into()],
            bind: "127.0.0.1".into(),
        };
        for ok in [
            head("127.0.0.1:8765", None),
            head("localhost:8765", Some("http://localhost:3000")),
            head("[::1]:8765", Some("http://127.0.0.1:8080")),
            head("127.0.0.1:8765", Some("https://app.foxglove.dev")),
        ] {
            assert_eq!(judge(&ok, &allowed), Ok(()), "{ok}");
        }
        assert!(matches!(
            judge(
                &head("127.0.0.1:8765", Some("http://evil.example")),
                &allowed
            ),
            Err(Refusal::Origin(_))
        ));
        // DNS rebinding: a page of evil.example reaching 127.0.0.1 by name.
        assert!(matches!(
            judge(
                &head("evil.example:8765", Some("http://evil.example:8765")),
                &allowed
            ),
            Err(Refusal::Host(_))
        ));
        assert!(matches!(
            judge(&head("127.0.0.1.evil.example", None), &allowed),
            Err(Refusal::Host(_))
        ));
        assert_eq!(
            judge("POST / HTTP/1.1\r\n\r\n", &allowed),
            Err(Refusal::Malformed)
        );
    }
}
