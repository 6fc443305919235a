//! `pico-ros-robot`: a simulated PICO served on a robot's ROS topics, as
//! the course's simulator serves it. It sits in the simulator's own set:
//! the simulator's scans and odometry go out as `LaserScan` and `Odometry`
//! (stamped with the wall clock, as a driver stamps them), the robot's
//! `Twist`s come back as the simulator's commands, and what the robot says
//! reaches the simulator's referee, which hears "I arrived at cabinet N"
//! as the course's judges did. The referee still judges from the
//! simulator's side.

use crate::RunError;
use crate::convert;
use crate::link::{Endpoint, Event, Kind, Link, Message, Wiring};
use crate::profile::Profile;
use pico_harness::{Flow, Node, NodeArgs, StopReason};
use pico_ipc_types::{
    Header, MissionEvent, MissionState, Odometry, RawScan, parse_arrival, topics,
};
use std::time::Duration;

/// What the robot's listener makes of a sentence: the referee's announcement.
pub fn heard(sentence: &str) -> MissionState {
    match parse_arrival(sentence) {
        Some(c) => MissionState::announce(MissionEvent::ArrivedAtCabinet, c, sentence),
        None => MissionState::announce(MissionEvent::Say, 0, sentence),
    }
}

/// The pair of one tick, ready to go out once both are in.
#[derive(Default)]
struct Pending {
    scan: Option<Box<RawScan>>,
    odometry: Option<Odometry>,
    sent: Option<u64>,
}

impl Pending {
    /// The tick whose scan and odometry are both in and not yet sent.
    fn ready(&self) -> Option<u64> {
        let (s, o) = (self.scan.as_ref()?, self.odometry.as_ref()?);
        let t = s.header.tick;
        (o.header.tick == t && self.sent.is_none_or(|sent| t > sent)).then_some(t)
    }
}

#[allow(clippy::disallowed_methods)] // ROS stamps are the wall clock, by ROS's definition
pub(crate) fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Serves the set's simulated PICO on `profile`'s topics until stopped.
pub fn run(args: &NodeArgs, profile: Profile, endpoint: Endpoint) -> Result<StopReason, RunError> {
    let mut node = Node::new(args, topics::roles::OTHER)?;
    let mut scans = node.subscribe(&topics::SCAN)?;
    let mut odometry = node.subscribe(&topics::ODOMETRY)?;
    let mut commands = node.publisher(&topics::BASE_COMMAND)?;
    let mut said = node.publisher(&topics::MISSION_STATE)?;
    let mut subscribe = vec![(Kind::Twist, profile.topics.command.clone())];
    if !profile.topics.speech.is_empty() {
        subscribe.push((Kind::Speech, profile.topics.speech.clone()));
    }
    let wiring = Wiring {
        endpoint: endpoint.clone(),
        node: format!("{}_simulated_robot", profile.name),
        subscribe,
        publish: vec![
            (Kind::Odometry, profile.topics.odometry.clone()),
            (Kind::Laser, profile.topics.laser.clone()),
        ],
        on_loss: Vec::new(),
    };
    tracing::info!(robot = %profile.name, ros = %endpoint, "serving the simulated robot on ROS");
    let link = Link::start(wiring, node.waker()?)?;
    let mut pending = Pending::default();
    let mut seq = 0u32;
    let result = node.run(|_wake| -> Result<Flow, RunError> {
        while let Some(s) = scans.receive()? {
            pending.scan = Some(Box::new(*s));
        }
        while let Some(o) = odometry.receive()? {
            pending.odometry = Some(*o);
        }
        if let (Some(tick), Some(scan), Some(odo)) = (
            pending.ready(),
            pending.scan.as_deref(),
            pending.odometry.as_ref(),
        ) {
            // Odometry first, with the scan's stamp: a base publishes it
            // faster than the laser, so the bridge has it when the scan comes.
            let stamp = wall_ns();
            link.send(Message::Odometry(Box::new(convert::ros_odometry_of(
                odo, stamp, seq,
            ))));
            link.send(Message::Laser(convert::laser_of(scan, stamp, seq, 30.0)));
            seq = seq.wrapping_add(1);
            pending.sent = Some(tick);
        }
        while let Some(event) = link.next_event() {
            match event {
                Event::Heard(Message::Twist(t)) => {
                    let mut c = convert::command_of(&t);
                    c.header = Header::at(pending.sent.unwrap_or(0), 0);
                    commands.publish(c)?;
                }
                Event::Heard(Message::Speech(s)) => {
                    tracing::info!("the robot says: {s}");
                    let mut m = heard(&s);
                    m.header = Header::at(pending.sent.unwrap_or(0), 0);
                    said.publish(m)?;
                }
                Event::Heard(_) => {}
                Event::Up => {}
                Event::Down(why) => tracing::warn!("{why}; retrying"),
                Event::Rivals { .. } => {}
            }
        }
        Ok(Flow::Wait)
    });
    link.close(None, Duration::from_millis(100));
    result
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn the_listener_hears_arrivals_and_everything_else_as_speech() {
        let m = heard("I arrived at cabinet 3");
        assert_eq!(m.event().unwrap(), MissionEvent::ArrivedAtCabinet);
        assert_eq!(m.cabinet, 3);
        let m = heard("the way to point 5 is blocked");
        assert_eq!(m.event().unwrap(), MissionEvent::Say);
        assert_eq!(
            heard("I arrived at cabinet x").event().unwrap(),
            MissionEvent::Say
        );
        assert_eq!(
            parse_arrival(&pico_ipc_types::arrival_sentence(12)),
            Some(12)
        );
    }

    #[test]
    fn a_tick_goes_out_once_its_scan_and_odometry_are_both_in() {
        let mut p = Pending::default();
        let mut s = RawScan::new(Header::at(4, 0));
        p.scan = Some(Box::new(s));
        assert_eq!(p.ready(), None);
        p.odometry = Some(Odometry {
            header: Header::at(3, 0),
            ..Default::default()
        });
        assert_eq!(p.ready(), None, "odometry of the tick before");
        p.odometry.as_mut().unwrap().header.tick = 4;
        assert_eq!(p.ready(), Some(4));
        p.sent = Some(4);
        assert_eq!(p.ready(), None, "sent once");
        s.header.tick = 5;
        p.scan = Some(Box::new(s));
        p.odometry.as_mut().unwrap().header.tick = 5;
        assert_eq!(p.ready(), Some(5));
    }
}
