//! The ROS 2 side of a link over DDS, as ROS 2's default middlewares
//! (rmw_cyclonedds, rmw_fastrtps) speak it: a ROS 2 node on `ros2-client`
//! (RustDDS, pure Rust). Topic `/pico/laser` is the DDS topic
//! `rt/pico/laser` of type `sensor_msgs::msg::dds_::LaserScan_`, in plain
//! CDR; the node announces itself on `ros_discovery_info`, so `ros2 node
//! list` shows it.
//!
//! QoS is ROS 2's own profiles: what this node publishes goes out with the
//! sensor-data profile for the laser and odometry (best effort, keep last
//! 5) and the default profile for commands and speech (reliable, keep last
//! 10); it subscribes the laser and odometry best effort (which matches a
//! reliable publisher as well as a best-effort one) and commands and speech
//! reliably (a command or a cabinet announced is not to be lost).
//!
//! DDS has no master: the other side is *there* when another participant
//! has a writer on every subscribed topic (as discovery sees it), and *gone*
//! when one has none left (its participant said goodbye or its lease ran
//! out), which the loop hears as [`Event::Up`] and [`Event::Down`] as it
//! would hear a ROS 1 master come and go. Other writers on a topic this
//! node publishes (a second commander) are counted, not named: DDS
//! discovery knows writers, not nodes.

use super::{
    Change, Event, Kind, Message, PROBE_EVERY, Presence, Request, Tell, WRITE_GRACE, Wiring,
    ros2_msgs as m2,
};
use ros2_client::dds::rustdds::{DomainParticipant, GUID, RTPSEntity};
use ros2_client::dds::{Context, ContextOptions, Node, Publisher, Subscription};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use serde::de::DeserializeOwned;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc as amc;
use tokio::task::JoinHandle;

/// How long a reliable publish may wait for room in the send window before
/// the message is dropped (a command is stale after one tick).
const SEND_WAIT: Duration = Duration::from_millis(30);

/// The ROS 2 type of a kind of message.
fn type_name(kind: Kind) -> MessageTypeName {
    let (package, name) = match kind {
        Kind::Laser => ("sensor_msgs", "LaserScan"),
        Kind::Odometry => ("nav_msgs", "Odometry"),
        Kind::Twist => ("geometry_msgs", "Twist"),
        Kind::Speech => ("std_msgs", "String"),
    };
    MessageTypeName::new(package, name)
}

/// Whether a kind of message is sensor data (ROS 2's sensor-data QoS).
fn sensor_data(kind: Kind) -> bool {
    matches!(kind, Kind::Laser | Kind::Odometry)
}

/// ROS 2's QoS profile for publishing or subscribing `kind`.
fn qos(kind: Kind) -> QosProfile {
    let base = QosProfile::publisher_default().durability(Durability::Volatile);
    if sensor_data(kind) {
        base.reliability_best_effort()
            .history(History::KeepLast { depth: 5 })
    } else {
        base.reliability_reliable(WhenFull::Wait(SEND_WAIT))
            .history(History::KeepLast { depth: 10 })
    }
}

/// A topic as an absolute ROS name: a relative one is taken in the root
/// namespace (the bridge's node has no namespace of its own).
fn absolute(topic: &str) -> String {
    if topic.starts_with('/') {
        topic.to_owned()
    } else {
        format!("/{topic}")
    }
}

/// A ROS name (`/pico/laser`, `cmd_vel`) as ros2-client's name.
fn ros_name(topic: &str) -> Result<Name, String> {
    Name::parse(&absolute(topic)).map_err(|e| format!("topic {topic:?} is no ROS 2 name: {e:?}"))
}

/// The DDS topic of a ROS 2 topic: `rt` before its absolute name.
fn dds_topic(topic: &str) -> String {
    format!("rt{}", absolute(topic))
}

enum Pub {
    Laser(Publisher<m2::LaserScan>),
    Odometry(Publisher<m2::Odometry>),
    Twist(Publisher<m2::Twist>),
    Speech(Publisher<m2::Speech>),
}

impl Pub {
    async fn publish(&self, msg: &Message) -> Result<(), String> {
        match (self, msg) {
            (Pub::Laser(p), Message::Laser(m)) => {
                p.async_publish(m2::LaserScan::from(m)).await.map_err(text)
            }
            (Pub::Odometry(p), Message::Odometry(m)) => p
                .async_publish(m2::Odometry::from(&**m))
                .await
                .map_err(text),
            (Pub::Twist(p), Message::Twist(m)) => p.async_publish(m.clone()).await.map_err(text),
            (Pub::Speech(p), Message::Speech(s)) => p
                .async_publish(m2::Speech { data: s.clone() })
                .await
                .map_err(text),
            _ => Ok(()),
        }
    }
}

/// A failed write, said (without the message it gives back).
fn text<M>(e: ros2_client::WriteError<M>) -> String {
    e.to_string()
}

/// The node with its publishers, its subscriptions and the tasks that
/// forward them. Dropping it leaves the domain.
struct Wired {
    /// The tasks forwarding the subscriptions (which they own).
    tasks: Vec<JoinHandle<()>>,
    /// The node's discovery task, which ends when the node goes.
    spinner: JoinHandle<()>,
    pubs: Vec<(Kind, Pub)>,
    /// The node: kept, for it announces itself on `ros_discovery_info`.
    _node: Node,
    participant: DomainParticipant,
}

impl Wired {
    async fn publish(&self, msg: &Message) {
        for (kind, p) in &self.pubs {
            if *kind == msg.kind()
                && let Err(e) = p.publish(msg).await
            {
                tracing::warn!(error = %e, "a ROS 2 publish failed");
            }
        }
    }

    /// The writers of other participants discovery knows on `topic`.
    fn writers(&self, topic: &str) -> BTreeSet<GUID> {
        let (name, me) = (dds_topic(topic), self.participant.guid().prefix);
        self.participant
            .discovered_writers()
            .iter()
            .filter(|w| {
                w.publication_topic_data.topic_name == name
                    && w.writer_proxy.remote_writer_guid.prefix != me
            })
            .map(|w| w.writer_proxy.remote_writer_guid)
            .collect()
    }

    /// How many writers of other participants discovery knows on `topic`.
    fn others_writing(&self, topic: &str) -> usize {
        self.writers(topic).len()
    }

    /// The first of `topics` no other participant writes.
    fn unpublished<'a>(&self, topics: &'a [(Kind, String)]) -> Option<&'a str> {
        topics
            .iter()
            .find(|(_, t)| self.others_writing(t) == 0)
            .map(|(_, t)| t.as_str())
    }

    /// Leaves the domain in the order RustDDS needs: the subscriptions and
    /// publishers, then the node (which stops its discovery task), then the
    /// participant.
    async fn close(self) {
        let Wired {
            tasks,
            spinner,
            pubs,
            _node,
            participant,
        } = self;
        for t in tasks {
            t.abort();
            let _ = t.await;
        }
        drop(pubs);
        drop(_node);
        let _ = tokio::time::timeout(WRITE_GRACE, spinner).await;
        drop(participant);
    }
}

/// Subscribes `topic` and forwards every message as `wrap(msg, seq)`,
/// numbering them (ROS 2 messages carry no sequence number).
fn forward<T>(
    node: &mut Node,
    topic: &str,
    kind: Kind,
    tell: &Arc<Tell>,
    wrap: fn(T, u32) -> Message,
) -> Result<JoinHandle<()>, String>
where
    T: DeserializeOwned + Send + Sync + 'static,
{
    let t = node
        .create_topic(&ros_name(topic)?, type_name(kind), &qos(kind))
        .map_err(|e| format!("topic {topic}: {e}"))?;
    let s: Subscription<T> = node
        .create_subscription(&t, None)
        .map_err(|e| format!("subscribe {topic}: {e}"))?;
    let (tell, topic) = (Arc::clone(tell), topic.to_owned());
    Ok(tokio::spawn(async move {
        let mut seq = 0u32;
        loop {
            match s.async_take().await {
                Ok((m, _)) => {
                    tell.event(Event::Heard(wrap(m, seq)));
                    seq = seq.wrapping_add(1);
                }
                Err(e) => tracing::warn!(%topic, error = %e, "a ROS 2 message could not be read"),
            }
        }
    }))
}

fn wire(w: &Wiring, domain: u16, tell: &Arc<Tell>) -> Result<Wired, String> {
    let context = Context::with_options(ContextOptions::new().domain_id(domain))
        .map_err(|e| format!("cannot join ROS 2 domain {domain}: {e}"))?;
    let name = NodeName::new("/", &w.node).map_err(|e| format!("node name {:?}: {e:?}", w.node))?;
    let mut node = context
        .new_node(name, NodeOptions::new().enable_rosout(false))
        .map_err(|e| format!("cannot start the ROS 2 node {}: {e}", w.node))?;
    let spinner = node.spinner().map_err(|e| e.to_string())?;
    let spinner = tokio::spawn(async move {
        if let Err(e) = spinner.spin().await {
            tracing::warn!(error = %e, "the ROS 2 node's discovery stopped");
        }
    });
    let mut tasks = Vec::new();
    let mut pubs = Vec::new();
    for &(kind, ref topic) in &w.publish {
        let t = node
            .create_topic(&ros_name(topic)?, type_name(kind), &qos(kind))
            .map_err(|e| format!("topic {topic}: {e}"))?;
        let err = |e: ros2_client::CreateError| format!("advertise {topic}: {e}");
        let p = match kind {
            Kind::Laser => Pub::Laser(node.create_publisher(&t, None).map_err(err)?),
            Kind::Odometry => Pub::Odometry(node.create_publisher(&t, None).map_err(err)?),
            Kind::Twist => Pub::Twist(node.create_publisher(&t, None).map_err(err)?),
            Kind::Speech => Pub::Speech(node.create_publisher(&t, None).map_err(err)?),
        };
        pubs.push((kind, p));
    }
    for &(kind, ref topic) in &w.subscribe {
        let n = &mut node;
        tasks.push(match kind {
            Kind::Laser => forward(n, topic, kind, tell, |m: m2::LaserScan, seq| {
                Message::Laser(m.into_ros1(seq))
            })?,
            Kind::Odometry => forward(n, topic, kind, tell, |m: m2::Odometry, seq| {
                Message::Odometry(Box::new(m.into_ros1(seq)))
            })?,
            Kind::Twist => forward(n, topic, kind, tell, |m: m2::Twist, _| Message::Twist(m))?,
            Kind::Speech => forward(n, topic, kind, tell, |m: m2::Speech, _| {
                Message::Speech(m.data)
            })?,
        });
    }
    Ok(Wired {
        tasks,
        spinner,
        pubs,
        _node: node,
        participant: context.domain_participant(),
    })
}

/// What the other writers on a topic are called: DDS gives a count.
fn writers(n: usize) -> Vec<String> {
    match n {
        0 => Vec::new(),
        1 => vec!["1 other DDS writer".to_owned()],
        n => vec![format!("{n} other DDS writers")],
    }
}

/// The link's life: join the domain, serve, notice the other side come and
/// go. Joining fails only for want of a network to join on; it is tried
/// again with backoff.
pub(super) async fn serve(
    w: Wiring,
    domain: u16,
    mut requests: amc::UnboundedReceiver<Request>,
    tell: Tell,
) {
    let tell = Arc::new(tell);
    let mut backoff = super::BACKOFF.0;
    let wired = loop {
        match wire(&w, domain, &tell) {
            Ok(wired) => break wired,
            Err(why) => {
                tell.event(Event::Down(why));
                // Nothing can be published meanwhile.
                if !super::wait_out(&mut requests, backoff).await {
                    return;
                }
                backoff = (backoff * 2).min(super::BACKOFF.1);
            }
        }
    };
    tracing::info!(domain, node = %w.node, "joined the ROS 2 domain over DDS");
    // Down until every subscribed topic has a publisher.
    let mut presence = Presence::default();
    // None at first: only a change is told.
    let mut rivals: BTreeMap<String, usize> =
        w.publish.iter().map(|(_, t)| (t.clone(), 0)).collect();
    // The writers each subscribed topic had at the last look.
    let mut last_writers: BTreeMap<String, BTreeSet<GUID>> = BTreeMap::new();
    let mut probe = tokio::time::interval(PROBE_EVERY / 5);
    probe.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            r = requests.recv() => match super::take(r).await {
                super::Asked::Closed => {
                    wired.close().await;
                    return;
                }
                super::Asked::Send(m) => wired.publish(&m).await,
                super::Asked::Flushed => {}
            },
            _ = probe.tick() => {
                // A robot node restarted between two looks: its writers
                // all replaced by new ones. It went and came back, and is
                // held as after any return.
                let mut replaced = None;
                for (_, topic) in &w.subscribe {
                    let now = wired.writers(topic);
                    let before = last_writers.insert(topic.clone(), now.clone());
                    if before.is_some_and(|b| !b.is_empty() && !now.is_empty() && b.is_disjoint(&now)) {
                        replaced = Some(topic.clone());
                    }
                }
                let missing = wired.unpublished(&w.subscribe).map(str::to_owned);
                let change = match replaced {
                    Some(topic) => presence.replaced().map(|c| (c, topic)),
                    None => presence
                        .see(missing.is_none())
                        .map(|c| (c, missing.clone().unwrap_or_default())),
                };
                match change {
                    Some((Change::There, _)) => tell.event(Event::Up),
                    Some((Change::Gone, topic)) => {
                        for m in &w.on_loss {
                            wired.publish(m).await;
                        }
                        tokio::time::sleep(WRITE_GRACE).await;
                        let why = if missing.is_some() { "no ROS 2 node publishes it any more" } else { "the ROS 2 node publishing it was replaced (restarted)" };
                        tell.event(Event::Down(format!("{topic} on domain {domain}: {why}")));
                    }
                    Some((Change::NotYet, topic)) => {
                        tell.event(Event::Down(format!("no ROS 2 node publishes {topic} on domain {domain} yet")));
                    }
                    None => {}
                }
                for (_, topic) in &w.publish {
                    let others = wired.others_writing(topic);
                    if rivals.get(topic) != Some(&others) {
                        rivals.insert(topic.clone(), others);
                        tell.event(Event::Rivals { topic: topic.clone(), nodes: writers(others) });
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn topics_become_ros2_names_and_the_types_their_dds_names() {
        let n = ros_name("/pico/cmd_vel").unwrap();
        assert_eq!(
            n.to_dds_name("rt", &NodeName::new("/", "x").unwrap(), ""),
            "rt/pico/cmd_vel"
        );
        let n = ros_name("cmd_vel").unwrap();
        assert_eq!(
            n.to_dds_name("rt", &NodeName::new("/", "x").unwrap(), ""),
            "rt/cmd_vel"
        );
        assert!(ros_name("/pico//laser").is_err());
        assert_eq!(dds_topic("/pico/laser"), "rt/pico/laser");
        assert_eq!(dds_topic("cmd_vel"), "rt/cmd_vel");
        assert_eq!(
            type_name(Kind::Laser).dds_msg_type(),
            "sensor_msgs::msg::dds_::LaserScan_"
        );
        assert_eq!(
            type_name(Kind::Twist).dds_msg_type(),
            "geometry_msgs::msg::dds_::Twist_"
        );
    }
}
