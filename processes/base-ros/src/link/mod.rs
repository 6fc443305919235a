//! The ROS side of a process: a ROS node (on a tokio runtime in a thread of
//! its own) that subscribes and advertises what a [`Wiring`] lists, hands
//! what it hears to the process's harness loop (waking it), and publishes
//! what the loop gives it. The middleware is the wiring's [`Endpoint`]: ROS 1
//! through a master (`ros1`), ROS 2 over DDS (`dds`), or ROS 2 over
//! rmw_zenoh (`zenoh`, with the cargo feature of that name). Either way the
//! loop hears [`Event::Up`] when the other side is there and
//! [`Event::Down`] when it goes, and the wiring's `on_loss` messages are
//! published the moment it goes. The harness loop stays synchronous; tokio
//! never leaves this module.

#[cfg(feature = "dds")]
mod dds;
#[cfg(feature = "zenoh")]
mod rihs;
mod ros1;
pub mod ros2_msgs;
#[cfg(feature = "zenoh")]
mod zenoh;

use crate::msgs::{geometry_msgs, nav_msgs, sensor_msgs};
use pico_harness::Waker;
use std::sync::mpsc;
use std::time::Duration;
use tokio::sync::mpsc as amc;

/// The kinds of message a pico ROS node speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `sensor_msgs/LaserScan`.
    Laser,
    /// `nav_msgs/Odometry`.
    Odometry,
    /// `geometry_msgs/Twist`.
    Twist,
    /// `std_msgs/String`.
    Speech,
}

/// A message of one of the [`Kind`]s.
#[derive(Debug, Clone)]
pub enum Message {
    /// A scan.
    Laser(sensor_msgs::LaserScan),
    /// Odometry (boxed: its covariances make it the largest by far).
    Odometry(Box<nav_msgs::Odometry>),
    /// A velocity command.
    Twist(geometry_msgs::Twist),
    /// A sentence.
    Speech(String),
}

impl Message {
    pub(crate) fn kind(&self) -> Kind {
        match self {
            Message::Laser(_) => Kind::Laser,
            Message::Odometry(_) => Kind::Odometry,
            Message::Twist(_) => Kind::Twist,
            Message::Speech(_) => Kind::Speech,
        }
    }
}

/// What the link tells the loop.
#[derive(Debug, Clone)]
pub enum Event {
    /// A message arrived on a subscribed topic.
    Heard(Message),
    /// Every topic wired, and the other side there (ROS 1: registered with
    /// the master; ROS 2: every subscribed topic has a publisher).
    Up,
    /// The other side cannot be reached or has gone (why); retrying.
    Down(String),
    /// The nodes besides this one publishing on one of this node's topics
    /// changed (empty: none any more).
    Rivals {
        /// The topic.
        topic: String,
        /// The other nodes publishing on it.
        nodes: Vec<String>,
    },
}

/// Where a node's topics live: the middleware and how it is reached.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Endpoint {
    /// ROS 1: the master's URI.
    Ros1 {
        /// The master's URI.
        master: String,
    },
    /// ROS 2 over DDS (as rmw_cyclonedds and rmw_fastrtps speak it): the
    /// domain.
    Ros2Dds {
        /// The ROS 2 domain id.
        domain: u16,
    },
    /// ROS 2 over rmw_zenoh: the domain, the router, the distribution.
    Ros2Zenoh(ZenohEndpoint),
}

/// Where rmw_zenoh's topics are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ZenohEndpoint {
    /// The ROS 2 domain id (the first chunk of every key).
    pub domain: u16,
    /// The Zenoh router's locator (`tcp/localhost:7447`).
    pub router: String,
    /// The ROS 2 distribution (Humble's rmw_zenoh has no type hashes).
    pub distro: crate::profile::Distro,
}

/// Whether this build speaks ROS 2 over DDS (the cargo feature `dds`, on by
/// default).
pub const DDS: bool = cfg!(feature = "dds");
/// Whether this build speaks rmw_zenoh (the cargo feature `zenoh`).
pub const ZENOH: bool = cfg!(feature = "zenoh");

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Endpoint::Ros1 { master } => write!(f, "the ROS master at {master}"),
            Endpoint::Ros2Dds { domain } => write!(f, "ROS 2 domain {domain} over DDS"),
            Endpoint::Ros2Zenoh(z) => write!(
                f,
                "ROS 2 domain {} over rmw_zenoh (router {})",
                z.domain, z.router
            ),
        }
    }
}

/// What a node subscribes and advertises, and where.
#[derive(Debug, Clone)]
pub struct Wiring {
    /// Where the topics are.
    pub endpoint: Endpoint,
    /// The node's name.
    pub node: String,
    /// Topics to subscribe.
    pub subscribe: Vec<(Kind, String)>,
    /// Topics to advertise.
    pub publish: Vec<(Kind, String)>,
    /// Published on the connections still open the moment the other side
    /// is found gone.
    pub on_loss: Vec<Message>,
}

/// Why the link could not start.
#[derive(Debug, thiserror::Error)]
#[error("cannot start the ROS link: {0}")]
pub struct LinkError(String);

pub(crate) enum Request {
    Send(Message),
    /// Answer once everything sent before has been handed to the
    /// connections (and a little time to write it has passed).
    Flush(mpsc::Sender<()>),
}

/// A running link: the loop's handle on its ROS node.
pub struct Link {
    requests: amc::UnboundedSender<Request>,
    events: mpsc::Receiver<Event>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// How often the other side is asked whether it is still there.
pub(crate) const PROBE_EVERY: Duration = Duration::from_millis(500);
/// Retry delays after a failed connection: from the first, doubling, to the last.
pub(crate) const BACKOFF: (Duration, Duration) =
    (Duration::from_millis(250), Duration::from_secs(4));
/// What a connection is given to write what was published before a flush
/// or a shutdown.
pub(crate) const WRITE_GRACE: Duration = Duration::from_millis(60);

impl Link {
    /// Starts the link's thread; `waker` wakes the loop for every event.
    pub fn start(wiring: Wiring, waker: Waker) -> Result<Self, LinkError> {
        // Zenoh's runtime wants tokio's multi-thread scheduler (one worker
        // is enough); the others run on this thread alone.
        let runtime = match wiring.endpoint {
            #[cfg(feature = "zenoh")]
            Endpoint::Ros2Zenoh(_) => tokio::runtime::Builder::new_multi_thread()
                .worker_threads(1)
                .enable_all()
                .build(),
            _ => tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build(),
        }
        .map_err(|e| LinkError(e.to_string()))?;
        let (requests, rx) = amc::unbounded_channel();
        let (tx, events) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("ros".to_owned())
            .spawn(move || {
                let tell = Tell { tx, waker };
                match wiring.endpoint.clone() {
                    Endpoint::Ros1 { master } => {
                        runtime.block_on(ros1::serve(wiring, master, rx, tell));
                    }
                    #[cfg(feature = "dds")]
                    Endpoint::Ros2Dds { domain } => {
                        runtime.block_on(dds::serve(wiring, domain, rx, tell));
                    }
                    #[cfg(feature = "zenoh")]
                    Endpoint::Ros2Zenoh(z) => {
                        runtime.block_on(zenoh::serve(wiring, z, rx, tell));
                    }
                    // Refused before the link starts (`cli`): this build
                    // lacks the middleware.
                    #[cfg(not(feature = "dds"))]
                    Endpoint::Ros2Dds { .. } => tell.event(Event::Down(
                        "this build speaks no ROS 2 over DDS (cargo feature `dds`)".to_owned(),
                    )),
                    #[cfg(not(feature = "zenoh"))]
                    Endpoint::Ros2Zenoh(_) => tell.event(Event::Down(
                        "this build speaks no rmw_zenoh (cargo feature `zenoh`)".to_owned(),
                    )),
                }
            })
            .map_err(|e| LinkError(e.to_string()))?;
        Ok(Self {
            requests,
            events,
            thread: Some(thread),
        })
    }

    /// Publishes `msg` (dropped while the other side is away).
    pub fn send(&self, msg: Message) {
        let _ = self.requests.send(Request::Send(msg));
    }

    /// The next event, if one is waiting.
    pub fn next_event(&self) -> Option<Event> {
        self.events.try_recv().ok()
    }

    /// Publishes `last` (e.g. zero velocity), waits up to `wait` for it to
    /// be written, then closes the node.
    pub fn close(mut self, last: Option<Message>, wait: Duration) {
        if let Some(m) = last {
            self.send(m);
        }
        let (ack, done) = mpsc::channel();
        if self.requests.send(Request::Flush(ack)).is_ok() {
            let _ = done.recv_timeout(wait);
        }
        self.shutdown();
    }

    fn shutdown(&mut self) {
        // Closing the request channel ends the thread.
        let (dead, _) = amc::unbounded_channel();
        drop(std::mem::replace(&mut self.requests, dead));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// What the loop asked of a running link.
pub(crate) enum Asked {
    /// Publish this.
    Send(Message),
    /// A flush, answered (after [`WRITE_GRACE`]).
    Flushed,
    /// The loop closed the link: end, after [`WRITE_GRACE`].
    Closed,
}

/// Takes the loop's request `r` (`None`: the link is closed): a flush is
/// answered here, once what was sent before it has had time to be written.
pub(crate) async fn take(r: Option<Request>) -> Asked {
    match r {
        None => {
            tokio::time::sleep(WRITE_GRACE).await;
            Asked::Closed
        }
        Some(Request::Send(m)) => Asked::Send(m),
        Some(Request::Flush(ack)) => {
            tokio::time::sleep(WRITE_GRACE).await;
            let _ = ack.send(());
            Asked::Flushed
        }
    }
}

/// Waits `backoff` before the next try at the other side, answering the
/// loop's requests meanwhile (a flush at once; a message is dropped);
/// `false` when the loop has closed the link.
pub(crate) async fn wait_out(
    requests: &mut amc::UnboundedReceiver<Request>,
    backoff: Duration,
) -> bool {
    let until = tokio::time::Instant::now() + backoff;
    loop {
        tokio::select! {
            r = requests.recv() => match r {
                None => return false,
                Some(Request::Flush(ack)) => { let _ = ack.send(()); }
                Some(Request::Send(_)) => {}
            },
            () = tokio::time::sleep_until(until) => return true,
        }
    }
}

/// Whether a ROS 2 link's other side is there, as last told the loop (a
/// ROS 1 link is told by its master instead).
#[cfg(any(feature = "dds", feature = "zenoh"))]
#[derive(Debug, Default)]
pub(crate) struct Presence(Option<bool>);

/// A change in the other side to tell the loop.
#[cfg(any(feature = "dds", feature = "zenoh"))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Change {
    /// Every subscribed topic has a publisher (again).
    There,
    /// A subscribed topic lost its last publisher: publish `on_loss`, then
    /// tell the loop.
    Gone,
    /// Not there yet, since the link started.
    NotYet,
}

#[cfg(any(feature = "dds", feature = "zenoh"))]
impl Presence {
    /// The change, if any, now that every subscribed topic has a publisher
    /// (`all`) or not.
    pub(crate) fn see(&mut self, all: bool) -> Option<Change> {
        let change = match (all, self.0) {
            (true, Some(true)) | (false, Some(false)) => return None,
            (true, _) => Change::There,
            (false, Some(true)) => Change::Gone,
            (false, None) => Change::NotYet,
        };
        self.0 = Some(all);
        Some(change)
    }

    /// The other side went and came back between two looks (a node
    /// restarted in a moment): gone, if it was there.
    pub(crate) fn replaced(&mut self) -> Option<Change> {
        (self.0 == Some(true)).then(|| {
            self.0 = Some(false);
            Change::Gone
        })
    }
}

pub(crate) struct Tell {
    tx: mpsc::Sender<Event>,
    waker: Waker,
}

impl Tell {
    pub(crate) fn event(&self, e: Event) {
        if self.tx.send(e).is_ok() {
            self.waker.wake();
        }
    }
}

#[cfg(all(test, any(feature = "dds", feature = "zenoh")))]
mod tests {
    use super::*;

    #[test]
    fn presence_tells_each_change_once() {
        let mut p = Presence::default();
        assert_eq!(p.see(false), Some(Change::NotYet));
        assert_eq!(p.see(false), None);
        assert_eq!(p.see(true), Some(Change::There));
        assert_eq!(p.see(true), None);
        assert_eq!(p.replaced(), Some(Change::Gone));
        assert_eq!(p.see(true), Some(Change::There));
        assert_eq!(p.see(false), Some(Change::Gone));
        assert_eq!(p.replaced(), None);
        assert_eq!(p.see(false), None);
    }
}
