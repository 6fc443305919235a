//! The ROS side of a process: a ROS 1 node (roslibrust, on a tokio runtime
//! in a thread of its own) that subscribes and advertises what a [`Wiring`]
//! lists, hands what it hears to the process's harness loop (waking it), and
//! publishes what the loop gives it. It connects to the master with backoff,
//! watches it, and when the master goes away it first publishes the wiring's
//! `on_loss` messages on the connections still open (the bridge's zero
//! velocity), then registers anew once the master is back. The harness
//! loop stays synchronous; tokio never leaves this module.

use crate::msgs::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs};
use pico_harness::Waker;
use roslibrust::ros1::{NodeHandle, Publisher};
use std::sync::mpsc;
use std::time::Duration;
use tokio::sync::mpsc as amc;
use tokio::task::JoinHandle;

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
    fn kind(&self) -> Kind {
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
    /// Registered with the master; every topic wired.
    Up,
    /// The master cannot be reached (why); retrying.
    Down(String),
    /// The nodes besides this one the master lists as publishing on one of
    /// this node's topics changed (empty: none any more).
    Rivals {
        /// The topic.
        topic: String,
        /// The other nodes publishing on it.
        nodes: Vec<String>,
    },
}

/// What a node subscribes and advertises, and where.
#[derive(Debug, Clone)]
pub struct Wiring {
    /// The master's URI.
    pub master: String,
    /// The node's name.
    pub node: String,
    /// Topics to subscribe.
    pub subscribe: Vec<(Kind, String)>,
    /// Topics to advertise.
    pub publish: Vec<(Kind, String)>,
    /// Published on the connections still open the moment the master is
    /// found gone.
    pub on_loss: Vec<Message>,
}

/// Why the link could not start.
#[derive(Debug, thiserror::Error)]
#[error("cannot start the ROS link: {0}")]
pub struct LinkError(String);

enum Request {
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

/// How often the master is asked whether it is still there.
const PROBE_EVERY: Duration = Duration::from_millis(500);
/// How long a master may take to answer.
const MASTER_TIMEOUT: Duration = Duration::from_secs(2);
/// Retry delays after a failed connection: from the first, doubling, to the last.
const BACKOFF: (Duration, Duration) = (Duration::from_millis(250), Duration::from_secs(4));
/// What a connection is given to write what was published before a flush
/// or a shutdown.
const WRITE_GRACE: Duration = Duration::from_millis(60);

impl Link {
    /// Starts the link's thread; `waker` wakes the loop for every event.
    pub fn start(wiring: Wiring, waker: Waker) -> Result<Self, LinkError> {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| LinkError(e.to_string()))?;
        let (requests, rx) = amc::unbounded_channel();
        let (tx, events) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("ros".to_owned())
            .spawn(move || {
                runtime.block_on(serve(wiring, rx, Tell { tx, waker }));
            })
            .map_err(|e| LinkError(e.to_string()))?;
        Ok(Self {
            requests,
            events,
            thread: Some(thread),
        })
    }

    /// Publishes `msg` (dropped while the master is away).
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

struct Tell {
    tx: mpsc::Sender<Event>,
    waker: Waker,
}

impl Tell {
    fn event(&self, e: Event) {
        if self.tx.send(e).is_ok() {
            self.waker.wake();
        }
    }
}

enum Pub {
    Laser(Publisher<sensor_msgs::LaserScan>),
    Odometry(Publisher<nav_msgs::Odometry>),
    Twist(Publisher<geometry_msgs::Twist>),
    Speech(Publisher<std_msgs::String>),
}

impl Pub {
    async fn publish(&self, msg: &Message) -> Result<(), String> {
        let r = match (self, msg) {
            (Pub::Laser(p), Message::Laser(m)) => p.publish(m).await,
            (Pub::Odometry(p), Message::Odometry(m)) => p.publish(&**m).await,
            (Pub::Twist(p), Message::Twist(m)) => p.publish(m).await,
            (Pub::Speech(p), Message::Speech(s)) => {
                p.publish(&std_msgs::String { data: s.clone() }).await
            }
            _ => return Ok(()),
        };
        r.map_err(|e| e.to_string())
    }
}

/// One registration with the master: its publishers and the tasks that
/// forward its subscriptions. Dropping it closes the node.
struct Wired {
    node: NodeHandle,
    pubs: Vec<(Kind, Pub)>,
    tasks: Vec<JoinHandle<()>>,
}

impl Wired {
    async fn publish(&self, msg: &Message) {
        for (kind, p) in &self.pubs {
            if *kind == msg.kind()
                && let Err(e) = p.publish(msg).await
            {
                tracing::warn!(error = %e, "a ROS publish failed");
            }
        }
    }
}

impl Drop for Wired {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
    }
}

/// Subscribes `topic` as `T` and forwards every message as `wrap(msg)`.
async fn forward<T>(
    node: &NodeHandle,
    topic: &str,
    tell: &std::sync::Arc<Tell>,
    wrap: fn(T) -> Message,
) -> Result<JoinHandle<()>, String>
where
    T: roslibrust::RosMessageType + 'static,
{
    let mut sub = node
        .subscribe::<T>(topic, 8)
        .await
        .map_err(|e| format!("subscribe {topic}: {e}"))?;
    let tell = std::sync::Arc::clone(tell);
    let topic = topic.to_owned();
    Ok(tokio::spawn(async move {
        while let Some(m) = sub.next().await {
            match m {
                Ok(m) => tell.event(Event::Heard(wrap(m))),
                Err(e) => {
                    tracing::warn!(topic = %topic, error = %e, "a ROS message could not be read")
                }
            }
        }
    }))
}

async fn wire(w: &Wiring, tell: &std::sync::Arc<Tell>) -> Result<Wired, String> {
    let node = tokio::time::timeout(MASTER_TIMEOUT, NodeHandle::new(&w.master, &w.node))
        .await
        .map_err(|_| {
            format!(
                "no answer from the master at {} within {MASTER_TIMEOUT:?}",
                w.master
            )
        })?
        .map_err(|e| format!("the master at {}: {e}", w.master))?;
    let mut wired = Wired {
        node,
        pubs: Vec::new(),
        tasks: Vec::new(),
    };
    for (kind, topic) in &w.publish {
        let n = &wired.node;
        let err = |e: roslibrust::ros1::NodeError| format!("advertise {topic}: {e}");
        let p = match kind {
            Kind::Laser => Pub::Laser(n.advertise(topic, 4, false).await.map_err(err)?),
            Kind::Odometry => Pub::Odometry(n.advertise(topic, 8, false).await.map_err(err)?),
            Kind::Twist => Pub::Twist(n.advertise(topic, 4, false).await.map_err(err)?),
            Kind::Speech => Pub::Speech(n.advertise(topic, 8, false).await.map_err(err)?),
        };
        wired.pubs.push((*kind, p));
    }
    for (kind, topic) in &w.subscribe {
        let n = &wired.node;
        let task = match kind {
            Kind::Laser => forward(n, topic, tell, Message::Laser).await?,
            Kind::Odometry => {
                forward(n, topic, tell, |o: nav_msgs::Odometry| {
                    Message::Odometry(Box::new(o))
                })
                .await?
            }
            Kind::Twist => forward(n, topic, tell, Message::Twist).await?,
            Kind::Speech => {
                forward(n, topic, tell, |s: std_msgs::String| {
                    Message::Speech(s.data)
                })
                .await?
            }
        };
        wired.tasks.push(task);
    }
    Ok(wired)
}

/// Every topic the master knows publishers of, with those publishers
/// (`getSystemState`, as `rosnode info` asks it); an error when the master
/// does not answer or answers with a failure.
async fn publishers(
    http: &reqwest::Client,
    master: &str,
    caller: &str,
) -> Result<Vec<(String, Vec<String>)>, String> {
    let body = serde_xmlrpc::request_to_string("getSystemState", vec![caller.into()])
        .map_err(|e| e.to_string())?;
    let text = http
        .post(master)
        .body(body)
        .send()
        .await
        .map_err(|e| e.to_string())?
        .text()
        .await
        .map_err(|e| e.to_string())?;
    type State = Vec<Vec<(String, Vec<String>)>>;
    let (code, msg, state) = serde_xmlrpc::response_from_str::<(i32, String, State)>(&text)
        .map_err(|e| e.to_string())?;
    if code != 1 {
        return Err(msg);
    }
    Ok(state.into_iter().next().unwrap_or_default())
}

/// The nodes other than `me` publishing on `topic`, by name.
fn others_on(publishers: &[(String, Vec<String>)], topic: &str, me: &str) -> Vec<String> {
    let name = |n: &str| n.trim_start_matches('/').to_owned();
    let mut nodes: Vec<String> = publishers
        .iter()
        .filter(|(t, _)| name(t) == name(topic))
        .flat_map(|(_, nodes)| nodes.iter())
        .filter(|n| name(n) != name(me))
        .cloned()
        .collect();
    nodes.sort();
    nodes.dedup();
    nodes
}

/// The link's life: connect, serve, notice the master gone, connect again.
async fn serve(w: Wiring, mut requests: amc::UnboundedReceiver<Request>, tell: Tell) {
    let tell = std::sync::Arc::new(tell);
    let http = reqwest::Client::new();
    let mut backoff = BACKOFF.0;
    let mut last_down: Option<String> = None;
    loop {
        let wired = match wire(&w, &tell).await {
            Ok(wired) => wired,
            Err(why) => {
                if last_down.as_deref() != Some(why.as_str()) {
                    tell.event(Event::Down(why.clone()));
                    last_down = Some(why);
                }
                // Wait out the backoff, answering requests (nothing can be
                // published without a master).
                let until = tokio::time::Instant::now() + backoff;
                loop {
                    tokio::select! {
                        r = requests.recv() => match r {
                            None => return,
                            Some(Request::Flush(ack)) => { let _ = ack.send(()); }
                            Some(Request::Send(_)) => {}
                        },
                        () = tokio::time::sleep_until(until) => break,
                    }
                }
                backoff = (backoff * 2).min(BACKOFF.1);
                continue;
            }
        };
        backoff = BACKOFF.0;
        tracing::info!(master = %w.master, node = %w.node, "registered with the ROS master");
        tell.event(Event::Up);
        let mut rivals: std::collections::BTreeMap<String, Vec<String>> = Default::default();
        let mut probe = tokio::time::interval(PROBE_EVERY);
        probe.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tokio::select! {
                r = requests.recv() => match r {
                    None => {
                        tokio::time::sleep(WRITE_GRACE).await;
                        return;
                    }
                    Some(Request::Send(m)) => wired.publish(&m).await,
                    Some(Request::Flush(ack)) => {
                        tokio::time::sleep(WRITE_GRACE).await;
                        let _ = ack.send(());
                    }
                },
                _ = probe.tick() => {
                    let answer = tokio::time::timeout(MASTER_TIMEOUT, publishers(&http, &w.master, &w.node)).await;
                    let why = match answer {
                        Ok(Ok(state)) => {
                            for (_, topic) in &w.publish {
                                let nodes = others_on(&state, topic, &w.node);
                                if rivals.get(topic) != Some(&nodes) {
                                    rivals.insert(topic.clone(), nodes.clone());
                                    tell.event(Event::Rivals { topic: topic.clone(), nodes });
                                }
                            }
                            continue;
                        }
                        Ok(Err(e)) => format!("the master at {} stopped answering: {e}", w.master),
                        Err(_) => format!("the master at {} gave no answer within {MASTER_TIMEOUT:?}", w.master),
                    };
                    for m in &w.on_loss {
                        wired.publish(m).await;
                    }
                    tokio::time::sleep(WRITE_GRACE).await;
                    tell.event(Event::Down(why.clone()));
                    last_down = Some(why);
                    break;
                }
            }
        }
        drop(wired);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn other_publishers_of_a_topic_are_named_and_this_node_is_not() {
        let state = vec![
            (
                "/pico/cmd_vel".to_owned(),
                vec!["/pico_base".to_owned(), "/teleop".to_owned()],
            ),
            ("/pico/laser".to_owned(), vec!["/robot".to_owned()]),
        ];
        assert_eq!(
            others_on(&state, "/pico/cmd_vel", "pico_base"),
            vec!["/teleop"]
        );
        assert!(others_on(&state, "/pico/speak", "pico_base").is_empty());
        assert!(others_on(&state[..1], "/pico/cmd_vel", "/teleop") == vec!["/pico_base"]);
    }
}
