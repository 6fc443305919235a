//! The ROS 2 side of a link over rmw_zenoh (ROS 2's Zenoh middleware), on
//! the `zenoh` crate, speaking rmw_zenoh's conventions:
//!
//! - a topic's data travel on the key `<domain>/<name>/<DDS type>/<type hash>`
//!   (`0/pico/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45…`), as
//!   plain CDR with its 4-byte encapsulation header, each with the
//!   attachment rmw_zenoh sends (sequence number, source time, source GID);
//! - the node and each of its publishers and subscriptions are announced by
//!   liveliness tokens under `@ros2_lv/<domain>/…`, which is what `ros2
//!   node list` and `ros2 topic info` read on an rmw_zenoh machine;
//! - the session is a peer that connects to the Zenoh router (`rmw_zenohd`,
//!   default `tcp/localhost:7447`) and listens on loopback only, with
//!   multicast scouting off, as rmw_zenoh's default session is.
//!
//! A subscription takes only its type with its hash (as rmw_zenoh's do);
//! the other side is *there* when another session has a publisher of that
//! type on every subscribed topic, as the liveliness tokens say, and *gone*
//! when one has none left (its token deleted, or its router lost).

use super::rihs;
use super::{
    Change, Event, Kind, Message, PROBE_EVERY, Presence, Request, Tell, WRITE_GRACE, Wiring,
    ZenohEndpoint, ros2_msgs as m2,
};
use byteorder::{BigEndian, LittleEndian};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::collections::BTreeSet;
use std::sync::Arc;
use tokio::sync::mpsc as amc;
use tokio::task::JoinHandle;
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

/// rmw_zenoh's admin space of liveliness tokens.
const ADMIN: &str = "@ros2_lv";

/// A name as rmw_zenoh writes it in a liveliness token: `/` becomes `%`,
/// and an empty one is `%`.
fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".to_owned()
    } else {
        name.replace('/', "%")
    }
}

/// A topic as an absolute ROS name (`cmd_vel` is `/cmd_vel`).
fn absolute(topic: &str) -> String {
    format!("/{}", topic.trim_matches('/'))
}

/// The key a topic's data travel on.
fn data_key(domain: u16, topic: &str, kind: Kind, hash: &str) -> String {
    format!(
        "{domain}/{}/{}/{hash}",
        topic.trim_matches('/'),
        rihs::dds_type(kind)
    )
}

/// rmw_zenoh's QoS string of a kind's endpoints (only what differs from the
/// default profile is written, and the depth): sensor data best effort,
/// keep last 5; the rest reliable, keep last 10.
fn qos(kind: Kind) -> &'static str {
    match kind {
        Kind::Laser | Kind::Odometry => "2::,5:,:,:,,",
        Kind::Twist | Kind::Speech => "::,10:,:,:,,",
    }
}

/// A live token, as far as the link cares.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Token {
    /// The session that declared it.
    zid: String,
    /// The node, `/namespace/name` (`/` in the root namespace: `/name`).
    node: String,
    /// `MP` publisher, `MS` subscription, `NN` node, ….
    what: String,
    /// The topic (absolute), for a publisher or a subscription.
    topic: String,
    /// The DDS type and its hash.
    type_and_hash: (String, String),
}

/// Reads a liveliness key; `None` for one that is no rmw_zenoh entity.
fn parse(key: &str) -> Option<Token> {
    let p: Vec<&str> = key.split('/').collect();
    if p.len() < 9 || p[0] != ADMIN {
        return None;
    }
    let demangle = |s: &str| s.replace('%', "/");
    let ns = demangle(p[7]);
    let node = format!("{}/{}", ns.trim_end_matches('/'), p[8]);
    let (topic, type_and_hash) = if p.len() >= 12 {
        (demangle(p[9]), (p[10].to_owned(), p[11].to_owned()))
    } else {
        (String::new(), Default::default())
    };
    Some(Token {
        zid: p[2].to_owned(),
        node,
        what: p[5].to_owned(),
        topic,
        type_and_hash,
    })
}

/// What the liveliness tokens say of the ROS graph.
#[derive(Debug, Default)]
struct Graph {
    live: BTreeSet<String>,
}

impl Graph {
    fn apply(&mut self, s: &Sample) {
        let key = s.key_expr().as_str().to_owned();
        match s.kind() {
            SampleKind::Put => self.live.insert(key),
            SampleKind::Delete => self.live.remove(&key),
        };
    }

    /// The nodes of other sessions publishing `topic` with `type_and_hash`
    /// (any type: `None`).
    fn publishers(
        &self,
        me: &str,
        topic: &str,
        type_and_hash: Option<&(String, String)>,
    ) -> Vec<String> {
        let mut nodes: Vec<String> = self
            .live
            .iter()
            .filter_map(|k| parse(k))
            .filter(|t| {
                t.what == "MP"
                    && t.zid != me
                    && t.topic == topic
                    && type_and_hash.is_none_or(|th| *th == t.type_and_hash)
            })
            .map(|t| t.node)
            .collect();
        nodes.sort();
        nodes.dedup();
        nodes
    }
}

/// A publisher with what rmw_zenoh's attachment needs.
struct Pub {
    kind: Kind,
    publisher: zenoh::pubsub::Publisher<'static>,
    gid: [u8; 16],
    seq: i64,
}

/// rmw_zenoh's GID of an entity: the XXH3-128 of its liveliness key.
fn gid(key: &str) -> [u8; 16] {
    xxhash_rust::xxh3::xxh3_128(key.as_bytes()).to_le_bytes()
}

/// rmw_zenoh's attachment: sequence number and source time (i64, little
/// endian), then the GID with its length (16) before it, 33 bytes.
fn attachment(seq: i64, stamp_ns: i64, gid: &[u8; 16]) -> Vec<u8> {
    let mut a = Vec::with_capacity(33);
    a.extend_from_slice(&seq.to_le_bytes());
    a.extend_from_slice(&stamp_ns.to_le_bytes());
    a.push(16);
    a.extend_from_slice(gid);
    a
}

/// `msg` in CDR (little endian) behind its encapsulation header.
fn cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>, String> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(msg).map_err(|e| e.to_string())?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// A CDR payload (either byte order, as its header says) as a `T`.
fn from_cdr<T: DeserializeOwned>(payload: &[u8]) -> Result<T, String> {
    match payload {
        [0, 1, _, _, body @ ..] => cdr_encoding::from_bytes::<T, LittleEndian>(body)
            .map(|(m, _)| m)
            .map_err(|e| e.to_string()),
        [0, 0, _, _, body @ ..] => cdr_encoding::from_bytes::<T, BigEndian>(body)
            .map(|(m, _)| m)
            .map_err(|e| e.to_string()),
        _ => Err("not plain CDR (no CDR_LE or CDR_BE header)".to_owned()),
    }
}

impl Pub {
    async fn publish(&mut self, msg: &Message) {
        let bytes = match msg {
            Message::Laser(m) => cdr(&m2::LaserScan::from(m)),
            Message::Odometry(m) => cdr(&m2::Odometry::from(&**m)),
            Message::Twist(m) => cdr(m),
            Message::Speech(s) => cdr(&m2::Speech { data: s.clone() }),
        };
        let bytes = match bytes {
            Ok(b) => b,
            Err(e) => return tracing::warn!(error = %e, "a message could not be written as CDR"),
        };
        self.seq += 1;
        let put = self.publisher.put(bytes).attachment(attachment(
            self.seq,
            i64::try_from(crate::robot::wall_ns()).unwrap_or(i64::MAX),
            &self.gid,
        ));
        if let Err(e) = put.await {
            tracing::warn!(error = %e, "a ROS 2 publish over Zenoh failed");
        }
    }
}

/// The session with the node's tokens, publishers and forwarding tasks.
struct Wired {
    session: Session,
    zid: String,
    pubs: Vec<Pub>,
    tasks: Vec<JoinHandle<()>>,
    /// Kept: dropping a token takes the entity out of the graph.
    _tokens: Vec<LivelinessToken>,
    graph_sub: Subscriber<FifoChannelHandler<Sample>>,
    graph: Graph,
}

impl Wired {
    async fn publish(&mut self, msg: &Message) {
        for p in self.pubs.iter_mut().filter(|p| p.kind == msg.kind()) {
            p.publish(msg).await;
        }
    }

    async fn close(self) {
        for t in self.tasks {
            t.abort();
            let _ = t.await;
        }
        drop(self._tokens);
        drop(self.pubs);
        if let Err(e) = self.session.close().await {
            tracing::debug!(error = %e, "the Zenoh session did not close cleanly");
        }
    }
}

/// The session's configuration: rmw_zenoh's default peer, connecting to
/// `router`, listening on loopback, no multicast scouting.
fn config(router: &str) -> Result<zenoh::Config, String> {
    let mut c = zenoh::Config::default();
    let router = serde_json::to_string(&[router]).map_err(|e| e.to_string())?;
    for (key, value) in [
        ("mode", "\"peer\""),
        ("connect/endpoints", router.as_str()),
        ("listen/endpoints", "[\"tcp/127.0.0.1:0\"]"),
        ("scouting/multicast/enabled", "false"),
    ] {
        c.insert_json5(key, value)
            .map_err(|e| format!("Zenoh configuration {key} = {value}: {e}"))?;
    }
    Ok(c)
}

async fn token(session: &Session, key: String) -> Result<LivelinessToken, String> {
    session
        .liveliness()
        .declare_token(key.clone())
        .await
        .map_err(|e| format!("cannot announce {key}: {e}"))
}

/// Subscribes `topic` and forwards every message as `wrap(msg, seq)`.
async fn forward<T: DeserializeOwned + Send + 'static>(
    session: &Session,
    key: String,
    tell: &Arc<Tell>,
    wrap: fn(T, u32) -> Message,
) -> Result<JoinHandle<()>, String> {
    let sub = session
        .declare_subscriber(key.clone())
        .await
        .map_err(|e| format!("subscribe {key}: {e}"))?;
    let tell = Arc::clone(tell);
    Ok(tokio::spawn(async move {
        let mut seq = 0u32;
        while let Ok(s) = sub.recv_async().await {
            match from_cdr::<T>(&s.payload().to_bytes()) {
                Ok(m) => {
                    tell.event(Event::Heard(wrap(m, seq)));
                    seq = seq.wrapping_add(1);
                }
                Err(e) => tracing::warn!(%key, error = %e, "a ROS 2 message could not be read"),
            }
        }
    }))
}

async fn wire(w: &Wiring, z: &ZenohEndpoint, tell: &Arc<Tell>) -> Result<Wired, String> {
    let session = zenoh::open(config(&z.router)?)
        .await
        .map_err(|e| format!("cannot open a Zenoh session towards {}: {e}", z.router))?;
    let zid = session.zid().to_string();
    let d = z.domain;
    let graph_sub = session
        .liveliness()
        .declare_subscriber(format!("{ADMIN}/{d}/**"))
        .history(true)
        .await
        .map_err(|e| format!("cannot follow the ROS graph: {e}"))?;
    let node = mangle(&w.node);
    let entity = |id: usize, what: &str, topic: &str, kind: Kind| {
        format!(
            "{ADMIN}/{d}/{zid}/0/{id}/{what}/%/%/{node}/{}/{}/{}/{}",
            mangle(&absolute(topic)),
            rihs::dds_type(kind),
            rihs::type_hash(kind, z.distro),
            qos(kind)
        )
    };
    let mut tokens = vec![token(&session, format!("{ADMIN}/{d}/{zid}/0/0/NN/%/%/{node}")).await?];
    let mut pubs = Vec::new();
    let mut id = 0;
    for &(kind, ref topic) in &w.publish {
        id += 1;
        let key = data_key(d, topic, kind, &rihs::type_hash(kind, z.distro));
        let publisher = session
            .declare_publisher(key.clone())
            .await
            .map_err(|e| format!("advertise {key}: {e}"))?;
        let lv = entity(id, "MP", topic, kind);
        pubs.push(Pub {
            kind,
            publisher,
            gid: gid(&lv),
            seq: 0,
        });
        tokens.push(token(&session, lv).await?);
    }
    let mut tasks = Vec::new();
    for &(kind, ref topic) in &w.subscribe {
        id += 1;
        let key = data_key(d, topic, kind, &rihs::type_hash(kind, z.distro));
        let s = &session;
        tasks.push(match kind {
            Kind::Laser => {
                forward(s, key, tell, |m: m2::LaserScan, seq| {
                    Message::Laser(m.into_ros1(seq))
                })
                .await?
            }
            Kind::Odometry => {
                forward(s, key, tell, |m: m2::Odometry, seq| {
                    Message::Odometry(Box::new(m.into_ros1(seq)))
                })
                .await?
            }
            Kind::Twist => forward(s, key, tell, |m: m2::Twist, _| Message::Twist(m)).await?,
            Kind::Speech => {
                forward(s, key, tell, |m: m2::Speech, _| Message::Speech(m.data)).await?
            }
        });
        tokens.push(token(&session, entity(id, "MS", topic, kind)).await?);
    }
    Ok(Wired {
        session,
        zid,
        pubs,
        tasks,
        _tokens: tokens,
        graph_sub,
        graph: Graph::default(),
    })
}

/// The link's life over rmw_zenoh: open the session, serve, notice the other
/// side come and go. Opening fails only for a bad configuration or want of
/// a loopback; it is tried again with backoff.
pub(super) async fn serve(
    w: Wiring,
    z: ZenohEndpoint,
    mut requests: amc::UnboundedReceiver<Request>,
    tell: Tell,
) {
    let tell = Arc::new(tell);
    let mut backoff = super::BACKOFF.0;
    let mut wired = loop {
        match wire(&w, &z, &tell).await {
            Ok(wired) => break wired,
            Err(why) => {
                tell.event(Event::Down(why));
                if !super::wait_out(&mut requests, backoff).await {
                    return;
                }
                backoff = (backoff * 2).min(super::BACKOFF.1);
            }
        }
    };
    tracing::info!(domain = z.domain, router = %z.router, node = %w.node, "joined ROS 2 over rmw_zenoh");
    let wanted: Vec<(String, (String, String))> = w
        .subscribe
        .iter()
        .map(|(kind, topic)| {
            (
                absolute(topic),
                (rihs::dds_type(*kind), rihs::type_hash(*kind, z.distro)),
            )
        })
        .collect();
    let mut watch = Watch {
        presence: Presence::default(),
        // None at first: only a change is told.
        rivals: w
            .publish
            .iter()
            .map(|(_, t)| (t.clone(), Vec::new()))
            .collect(),
    };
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
            s = wired.graph_sub.recv_async() => {
                if let Ok(s) = s {
                    wired.graph.apply(&s);
                    // A publisher withdrawn is looked at before a new one
                    // can hide the gap (a driver restarted in a moment).
                    if s.kind() == SampleKind::Delete {
                        watch.look(&mut wired, &w, &z, &wanted, &tell).await;
                    }
                }
            }
            _ = probe.tick() => watch.look(&mut wired, &w, &z, &wanted, &tell).await,
        }
    }
}

/// What the link last told the loop of the other side.
struct Watch {
    /// Whether every subscribed topic had a publisher, as told.
    presence: Presence,
    /// The other nodes publishing on each published topic.
    rivals: std::collections::BTreeMap<String, Vec<String>>,
}

impl Watch {
    /// Tells the loop what changed in the graph: the other side there or
    /// gone (publishing the wiring's `on_loss` first), rival publishers.
    async fn look(
        &mut self,
        wired: &mut Wired,
        w: &Wiring,
        z: &ZenohEndpoint,
        wanted: &[(String, (String, String))],
        tell: &Tell,
    ) {
        let missing = wanted
            .iter()
            .find(|(t, th)| wired.graph.publishers(&wired.zid, t, Some(th)).is_empty())
            .map(|(t, _)| t.clone());
        let d = z.domain;
        match self.presence.see(missing.is_none()) {
            Some(Change::There) => tell.event(Event::Up),
            Some(Change::Gone) => {
                for m in &w.on_loss {
                    wired.publish(m).await;
                }
                tokio::time::sleep(WRITE_GRACE).await;
                tell.event(Event::Down(format!(
                    "no ROS 2 node publishes {} on domain {d} over Zenoh any more",
                    missing.unwrap_or_default()
                )));
            }
            Some(Change::NotYet) => tell.event(Event::Down(format!(
                "no ROS 2 node publishes {} on domain {d} over Zenoh yet (router {})",
                missing.unwrap_or_default(),
                z.router
            ))),
            None => {}
        }
        for (_, topic) in &w.publish {
            let others = wired.graph.publishers(&wired.zid, &absolute(topic), None);
            if self.rivals.get(topic) != Some(&others) {
                self.rivals.insert(topic.clone(), others.clone());
                tell.event(Event::Rivals {
                    topic: topic.clone(),
                    nodes: others,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::profile::Distro;

    #[test]
    fn keys_and_tokens_are_rmw_zenoh_s() {
        let h = rihs::type_hash(Kind::Twist, Distro::Jazzy);
        assert_eq!(
            data_key(0, "/pico/cmd_vel", Kind::Twist, &h),
            "0/pico/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
        );
        assert_eq!(mangle("/pico/laser"), "%pico%laser");
        assert_eq!(mangle(""), "%");
        let t = parse("@ros2_lv/3/aa11/0/4/MP/%/%/robot/%pico%laser/sensor_msgs::msg::dds_::LaserScan_/RIHS01_x/2::,5:,:,:,,").unwrap();
        assert_eq!(
            (
                t.zid.as_str(),
                t.node.as_str(),
                t.what.as_str(),
                t.topic.as_str()
            ),
            ("aa11", "/robot", "MP", "/pico/laser")
        );
        let n = parse("@ros2_lv/0/bb/0/0/NN/%/%robots%one/base").unwrap();
        assert_eq!(
            (n.node.as_str(), n.what.as_str()),
            ("/robots/one/base", "NN")
        );
        assert!(parse("0/pico/laser/x/y").is_none());
    }

    #[test]
    fn messages_go_out_as_cdr_with_rmw_zenoh_s_attachment() {
        let tw = m2::Twist {
            linear: crate::msgs::geometry_msgs::Vector3 {
                x: 0.5,
                y: 0.0,
                z: 0.0,
            },
            angular: crate::msgs::geometry_msgs::Vector3 {
                x: 0.0,
                y: 0.0,
                z: -1.0,
            },
        };
        let b = cdr(&tw).unwrap();
        assert_eq!((b.len(), &b[..4]), (4 + 48, &[0u8, 1, 0, 0][..]));
        assert_eq!(from_cdr::<m2::Twist>(&b).unwrap(), tw);
        assert!(from_cdr::<m2::Twist>(&[1, 2]).is_err());
        let a = attachment(7, 9, &[3; 16]);
        assert_eq!((a.len(), a[0], a[8], a[16], a[17]), (33, 7, 9, 16, 3));
    }
}
