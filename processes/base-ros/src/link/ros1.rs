//! The ROS 1 side of a link: a ROS 1 node (roslibrust) that registers with
//! the master with backoff, watches it, and when the master goes away first
//! publishes the wiring's `on_loss` messages on the connections still open
//! (the bridge's zero velocity), then registers anew once it is back.

use super::{BACKOFF, Event, Kind, Message, PROBE_EVERY, Request, Tell, WRITE_GRACE, Wiring};
use crate::msgs::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs};
use roslibrust::ros1::{NodeHandle, Publisher};
use std::time::Duration;
use tokio::sync::mpsc as amc;
use tokio::task::JoinHandle;

/// How long a master may take to answer.
const MASTER_TIMEOUT: Duration = Duration::from_secs(2);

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

async fn wire(w: &Wiring, master: &str, tell: &std::sync::Arc<Tell>) -> Result<Wired, String> {
    let node = tokio::time::timeout(MASTER_TIMEOUT, NodeHandle::new(master, &w.node))
        .await
        .map_err(|_| format!("no answer from the master at {master} within {MASTER_TIMEOUT:?}"))?
        .map_err(|e| format!("the master at {master}: {e}"))?;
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
pub(super) async fn serve(
    w: Wiring,
    master: String,
    mut requests: amc::UnboundedReceiver<Request>,
    tell: Tell,
) {
    let tell = std::sync::Arc::new(tell);
    let http = reqwest::Client::new();
    let mut backoff = BACKOFF.0;
    let mut last_down: Option<String> = None;
    loop {
        let wired = match wire(&w, &master, &tell).await {
            Ok(wired) => wired,
            Err(why) => {
                if last_down.as_deref() != Some(why.as_str()) {
                    tell.event(Event::Down(why.clone()));
                    last_down = Some(why);
                }
                // Nothing can be published meanwhile.
                if !super::wait_out(&mut requests, backoff).await {
                    return;
                }
                backoff = (backoff * 2).min(BACKOFF.1);
                continue;
            }
        };
        backoff = BACKOFF.0;
        tracing::info!(%master, node = %w.node, "registered with the ROS master");
        tell.event(Event::Up);
        let mut rivals: std::collections::BTreeMap<String, Vec<String>> = Default::default();
        let mut probe = tokio::time::interval(PROBE_EVERY);
        probe.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tokio::select! {
                r = requests.recv() => match super::take(r).await {
                    super::Asked::Closed => return,
                    super::Asked::Send(m) => wired.publish(&m).await,
                    super::Asked::Flushed => {}
                },
                _ = probe.tick() => {
                    let answer = tokio::time::timeout(MASTER_TIMEOUT, publishers(&http, &master, &w.node)).await;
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
                        Ok(Err(e)) => format!("the master at {master} stopped answering: {e}"),
                        Err(_) => format!("the master at {master} gave no answer within {MASTER_TIMEOUT:?}"),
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
