//! `pico-base-ros`: the set's base on a real robot. [`Bridge`] is the whole
//! algorithm — ticks from scans, the odometry of each tick, capped commands,
//! the watchdogs — as a plain state machine of its inputs and the time;
//! [`run`] wires it to the set's ports and the robot's ROS topics.

use crate::RunError;
use crate::clock::RobotClock;
use crate::convert::{self, ScanFit};
use crate::link::{Endpoint, Event, Kind, Link, Message, Wiring};
use crate::msgs::{geometry_msgs, nav_msgs, sensor_msgs};
use crate::profile::Profile;
use pico_harness::{ClockMode, Flow, Node, NodeArgs, StopReason};
use pico_ipc_types::{
    BaseCommand, Header, MissionEvent, MissionState, Odometry, RawScan, WorkerHealth, topics,
};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// How many odometry messages are kept to find each scan's.
const ODOMETRY_KEPT: usize = 64;

/// When an odometry message arrived, and what it says.
#[derive(Debug, Clone, Copy)]
struct Heard {
    /// Its header's stamp (ns since the epoch), when set.
    stamp_ns: Option<u64>,
    at: Instant,
    odometry: Odometry,
}

/// Where a restarted bridge goes on from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Resume {
    /// The first tick.
    pub tick: u64,
    /// Its time, ns.
    pub ns: u64,
}

/// What the bridge has to do after an input.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Send this to the robot.
    Twist(geometry_msgs::Twist),
    /// Nothing.
    None,
}

/// The bridge's state.
#[derive(Debug)]
pub struct Bridge {
    profile: Profile,
    /// The next scan's tick.
    tick: u64,
    /// The ticks' times.
    clock: RobotClock,
    /// Odometry messages refused (no rotation in their orientation).
    refused_odometry: u64,
    odometry: VecDeque<Heard>,
    /// When drive's last command was passed on.
    last_command: Option<Instant>,
    /// When zero velocity was last sent because drive was silent.
    last_zero: Option<Instant>,
    /// No command is passed on before this (after the master came back).
    hold_until: Option<Instant>,
    master_up: bool,
    fit: Option<ScanFit>,
    /// The process whose commands are passed on.
    drive_pid: Option<u32>,
}

impl Bridge {
    /// A bridge for the robot of `profile`, not yet connected.
    pub fn new(profile: Profile) -> Self {
        Self::resuming(profile, Resume::default())
    }

    /// A bridge that goes on where a bridge before it stopped: its first
    /// tick is `from.tick` at `from.ns` (a restarted bridge of a robot set,
    /// whose other workers keep running and keep the ticks they have seen).
    pub fn resuming(profile: Profile, from: Resume) -> Self {
        Self {
            profile,
            tick: from.tick,
            clock: RobotClock::new(from.ns),
            refused_odometry: 0,
            odometry: VecDeque::with_capacity(ODOMETRY_KEPT),
            last_command: None,
            last_zero: None,
            hold_until: None,
            master_up: false,
            fit: None,
            drive_pid: None,
        }
    }

    /// Whether the ROS master is reachable.
    pub fn master_up(&self) -> bool {
        self.master_up
    }

    /// Keeps an odometry message for the scans to come; one whose
    /// orientation is no rotation (zero, or not finite) is refused with a
    /// warning now and then.
    pub fn on_odometry(&mut self, msg: &nav_msgs::Odometry, now: Instant) {
        let Some(odometry) = convert::odometry_of(msg) else {
            if self.refused_odometry.is_power_of_two() || self.refused_odometry == 0 {
                tracing::warn!(
                    refused = self.refused_odometry + 1,
                    "an odometry message whose orientation is no rotation (zero or not finite): refused"
                );
            }
            self.refused_odometry += 1;
            return;
        };
        if self.odometry.len() == ODOMETRY_KEPT {
            self.odometry.pop_front();
        }
        self.odometry.push_back(Heard {
            stamp_ns: convert::stamp_ns(&msg.header.stamp),
            at: now,
            odometry,
        });
    }

    /// A scan becomes the next tick: fills `out` and returns the tick's
    /// odometry (the newest at the scan's time; `None` before any arrived)
    /// and, the first time a scan's geometry differs from the contract's
    /// or changes, how it was fitted.
    pub fn on_scan(
        &mut self,
        msg: &sensor_msgs::LaserScan,
        now: Instant,
        out: &mut RawScan,
    ) -> (Option<Odometry>, Option<ScanFit>) {
        let stamp = convert::stamp_ns(&msg.header.stamp);
        let (stamp_ns, refused) = self.clock.time_of(stamp, now);
        // A refused stamp cannot pick the odometry either: arrival does.
        let stamp = stamp.filter(|_| refused.is_none());
        let fit = convert::scan_into(msg, &self.profile.laser, out);
        out.header = Header::at(self.tick, stamp_ns);
        let odometry = self.odometry_at(stamp, now).map(|mut o| {
            o.header = Header::at(self.tick, stamp_ns);
            o
        });
        self.tick += 1;
        let news = (self.fit != Some(fit)).then_some(fit);
        self.fit = Some(fit);
        (odometry, news)
    }

    /// The newest odometry at a scan stamped `stamp` that arrived `now`:
    /// by the stamps when both have them, else by arrival. When all kept are
    /// newer, the oldest of them.
    fn odometry_at(&self, stamp: Option<u64>, now: Instant) -> Option<Odometry> {
        let not_after = |h: &Heard| match (h.stamp_ns, stamp) {
            (Some(o), Some(s)) => o <= s,
            _ => h.at <= now,
        };
        self.odometry
            .iter()
            .rev()
            .find(|h| not_after(h))
            .or_else(|| self.odometry.front())
            .map(|h| h.odometry)
    }

    /// Drive's command: passed on capped, unless the bridge holds the robot.
    /// The first command of another drive process (the one before died and
    /// the supervisor started a new one) is answered with zero velocity
    /// instead: a drive that died stops the robot however fast its
    /// successor is up.
    pub fn on_command(&mut self, cmd: &BaseCommand, now: Instant) -> Action {
        if !self.master_up || self.hold_until.is_some_and(|t| now < t) {
            return Action::None;
        }
        self.last_command = Some(now);
        self.last_zero = None;
        let before = self.drive_pid.replace(cmd.header.pid);
        if before.is_some_and(|p| p != cmd.header.pid) {
            return Action::Twist(convert::zero_twist());
        }
        Action::Twist(convert::twist_of(cmd, &self.profile.caps))
    }

    /// The link came up or went down.
    pub fn on_link(&mut self, event: &Event, now: Instant) -> Action {
        match event {
            Event::Up => {
                self.master_up = true;
                // Zero at once, and only zero for a while: the robot starts
                // again slowly, from a standstill, on fresh data.
                self.hold_until = Some(now + self.profile.safety.resume_after());
                self.last_command = None;
                self.last_zero = Some(now);
                Action::Twist(convert::zero_twist())
            }
            Event::Down(_) => {
                // The link has already sent zero on the connections it had.
                self.master_up = false;
                self.last_command = None;
                Action::None
            }
            Event::Heard(_) | Event::Rivals { .. } => Action::None,
        }
    }

    /// The watchdog: zero velocity when drive has been silent for the
    /// profile's timeout (again every timeout while it stays silent).
    /// Returns the action and when to look again.
    pub fn on_time(&mut self, now: Instant) -> (Action, Duration) {
        let timeout = self.profile.safety.command_timeout();
        if !self.master_up {
            return (Action::None, timeout);
        }
        let silent_since = self.last_command.max(self.last_zero);
        match silent_since {
            Some(t) if now.saturating_duration_since(t) < timeout => {
                (Action::None, timeout - now.saturating_duration_since(t))
            }
            _ => {
                self.last_zero = Some(now);
                (Action::Twist(convert::zero_twist()), timeout)
            }
        }
    }

    /// What of the mission's announcements the robot says aloud.
    pub fn speech(state: &MissionState) -> Option<String> {
        match state.event() {
            Ok(MissionEvent::Transition) | Err(_) => None,
            Ok(_) => Some(state.text.as_str().to_owned()).filter(|t| !t.is_empty()),
        }
    }
}

/// Runs the bridge until stopped; on every way out it sends the robot zero
/// velocity and waits (briefly) for it to be written.
pub fn run(
    args: &NodeArgs,
    profile: Profile,
    endpoint: Endpoint,
    from: Resume,
) -> Result<StopReason, RunError> {
    if args.clock == ClockMode::Lockstep && !args.check {
        return Err(RunError::Lockstep);
    }
    let mut node = Node::new(args, topics::roles::SIM)?;
    let mut commands = node.subscribe(&topics::BASE_COMMAND)?;
    let mut states = node.subscribe(&topics::MISSION_STATE)?;
    let mut scan_out = node.publisher(&topics::SCAN)?;
    let mut odometry_out = node.publisher(&topics::ODOMETRY)?;
    let health = node.health();
    let mut publish = vec![(Kind::Twist, profile.topics.command.clone())];
    if !profile.topics.speech.is_empty() {
        publish.push((Kind::Speech, profile.topics.speech.clone()));
    }
    let wiring = Wiring {
        endpoint: endpoint.clone(),
        node: profile.node.clone(),
        subscribe: vec![
            (Kind::Laser, profile.topics.laser.clone()),
            (Kind::Odometry, profile.topics.odometry.clone()),
        ],
        publish,
        on_loss: vec![Message::Twist(convert::zero_twist())],
    };
    tracing::info!(robot = %profile.name, ros = %endpoint, laser = %profile.topics.laser, command = %profile.topics.command, "the bridge starts");
    let link = Link::start(wiring, node.waker()?)?;
    if from != Resume::default() {
        tracing::info!(
            tick = from.tick,
            "a restarted bridge: the ticks go on from where the last one stopped"
        );
    }
    let mut bridge = Bridge::resuming(profile, from);
    let mut warned_odometry = false;
    let result = node.run(|wake| -> Result<Flow, RunError> {
        let now = wake.now;
        let send = |a: Action| {
            if let Action::Twist(t) = a {
                link.send(Message::Twist(t));
            }
        };
        while let Some(event) = link.next_event() {
            match event {
                Event::Heard(Message::Odometry(o)) => bridge.on_odometry(&o, now),
                Event::Heard(Message::Laser(l)) => {
                    let mut scan = scan_out.loan()?;
                    let (odometry, fit) = bridge.on_scan(&l, now, &mut scan);
                    if let Some(f) = fit.filter(|f| f.step > 1 || f.beams_in != pico_ipc_types::SCAN_BEAMS) {
                        tracing::info!(beams = f.beams_in, carried = f.beams_out, every = f.step, "the robot's laser differs from the contract's 1000 beams: carried as it is, decimated where it has more");
                    }
                    // The tick's odometry before its scan, the trigger.
                    match odometry {
                        Some(o) => {
                            odometry_out.publish(o)?;
                        }
                        None if !warned_odometry => {
                            warned_odometry = true;
                            tracing::warn!("scans arrive but no odometry yet: the set waits for it");
                        }
                        None => {}
                    }
                    scan.send()?;
                }
                Event::Heard(_) => {}
                Event::Rivals { topic, nodes } if nodes.is_empty() => {
                    tracing::info!(%topic, "no other node publishes on it any more");
                    if bridge.master_up() {
                        health.set(WorkerHealth::Running);
                    }
                }
                Event::Rivals { topic, nodes } => {
                    tracing::warn!(%topic, others = %nodes.join(", "), "another node publishes on the robot's command topic: the robot obeys it too");
                    health.set(WorkerHealth::Degraded);
                }
                Event::Up => {
                    health.set(WorkerHealth::Running);
                    send(bridge.on_link(&Event::Up, now));
                }
                Event::Down(why) => {
                    if bridge.master_up() {
                        tracing::error!("{why}: the robot is sent zero velocity and held until it is back");
                    } else {
                        tracing::warn!("{why}; retrying");
                    }
                    health.set(WorkerHealth::Degraded);
                    send(bridge.on_link(&Event::Down(why), now));
                }
            }
        }
        while let Some(cmd) = commands.receive()? {
            send(bridge.on_command(&cmd, now));
        }
        while let Some(state) = states.receive()? {
            if let Some(text) = Bridge::speech(&state) {
                link.send(Message::Speech(text));
            }
        }
        let (action, next) = bridge.on_time(now);
        send(action);
        Ok(Flow::WaitAtMost(next))
    });
    link.close(
        Some(Message::Twist(convert::zero_twist())),
        Duration::from_millis(300),
    );
    tracing::info!("the bridge stopped; the robot was sent zero velocity");
    result
}

#[cfg(test)]
mod tests {
    // Tests make their own instants: any start will do.
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::disallowed_methods)]
    use super::*;
    use crate::profile::{Caps, Mount, Safety, Topics};

    fn profile() -> Profile {
        Profile {
            name: "pico".into(),
            middleware: crate::profile::Middleware::Ros1,
            domain_id: 0,
            zenoh_router: "tcp/localhost:7447".into(),
            distro: crate::profile::Distro::Jazzy,
            master_uri: "http://localhost:11311".into(),
            node: "pico_base".into(),
            topics: Topics {
                laser: "/pico/laser".into(),
                odometry: "/pico/odom".into(),
                command: "/pico/cmd_vel".into(),
                speech: "/pico/speak".into(),
            },
            caps: Caps {
                vx_mps: 0.5,
                vy_mps: 0.5,
                wz_radps: 1.2,
            },
            laser: Mount::default(),
            safety: Safety::default(),
        }
    }

    fn ms(t0: Instant, n: u64) -> Instant {
        t0 + Duration::from_millis(n)
    }

    fn cmd(vx: f64) -> BaseCommand {
        BaseCommand {
            vx_mps: vx,
            ..Default::default()
        }
    }

    fn twist_x(a: &Action) -> Option<f64> {
        match a {
            Action::Twist(t) => Some(t.linear.x),
            Action::None => None,
        }
    }

    fn up(b: &mut Bridge, t0: Instant) {
        assert_eq!(twist_x(&b.on_link(&Event::Up, t0)), Some(0.0));
    }

    #[test]
    fn commands_pass_capped_once_the_hold_after_connecting_is_over() {
        let t0 = Instant::now();
        let mut b = Bridge::new(profile());
        assert_eq!(b.on_command(&cmd(0.3), t0), Action::None, "no master yet");
        up(&mut b, t0);
        assert_eq!(b.on_command(&cmd(0.3), ms(t0, 500)), Action::None, "held");
        assert_eq!(twist_x(&b.on_command(&cmd(0.9), ms(t0, 1000))), Some(0.5));
    }

    #[test]
    fn a_silent_drive_gets_the_robot_zero_velocity_after_the_timeout_and_again_after_each() {
        let t0 = Instant::now();
        let mut b = Bridge::new(profile());
        up(&mut b, t0);
        b.on_command(&cmd(0.3), ms(t0, 1000));
        assert_eq!(b.on_time(ms(t0, 1100)).0, Action::None);
        let (a, next) = b.on_time(ms(t0, 1150));
        assert_eq!(a, Action::None);
        assert_eq!(next, Duration::from_millis(50));
        assert_eq!(twist_x(&b.on_time(ms(t0, 1200)).0), Some(0.0));
        assert_eq!(b.on_time(ms(t0, 1300)).0, Action::None);
        assert_eq!(twist_x(&b.on_time(ms(t0, 1400)).0), Some(0.0));
        // Drive is back.
        assert_eq!(twist_x(&b.on_command(&cmd(0.2), ms(t0, 1450))), Some(0.2));
        assert_eq!(b.on_time(ms(t0, 1500)).0, Action::None);
    }

    #[test]
    fn a_new_drive_process_starts_with_zero_velocity() {
        let t0 = Instant::now();
        let mut b = Bridge::new(profile());
        up(&mut b, t0);
        let mut c = cmd(0.3);
        c.header.pid = 10;
        assert_eq!(twist_x(&b.on_command(&c, ms(t0, 1000))), Some(0.3));
        assert_eq!(twist_x(&b.on_command(&c, ms(t0, 1033))), Some(0.3));
        c.header.pid = 11;
        assert_eq!(twist_x(&b.on_command(&c, ms(t0, 1100))), Some(0.0));
        assert_eq!(twist_x(&b.on_command(&c, ms(t0, 1133))), Some(0.3));
    }

    #[test]
    fn a_lost_master_holds_the_robot_and_its_return_starts_with_zero() {
        let t0 = Instant::now();
        let mut b = Bridge::new(profile());
        up(&mut b, t0);
        b.on_command(&cmd(0.3), ms(t0, 1000));
        assert_eq!(
            b.on_link(&Event::Down("gone".into()), ms(t0, 1010)),
            Action::None
        );
        assert_eq!(b.on_command(&cmd(0.3), ms(t0, 1020)), Action::None);
        assert_eq!(
            b.on_time(ms(t0, 5000)).0,
            Action::None,
            "nothing can be sent"
        );
        up(&mut b, ms(t0, 6000));
        assert_eq!(b.on_command(&cmd(0.3), ms(t0, 6500)), Action::None);
        assert_eq!(
            twist_x(&b.on_time(ms(t0, 6500)).0),
            Some(0.0),
            "zeros while held"
        );
        assert_eq!(twist_x(&b.on_command(&cmd(0.3), ms(t0, 7000))), Some(0.3));
    }

    fn odom(x: f64, stamp_ns: u64) -> nav_msgs::Odometry {
        let mut o = convert::ros_odometry_of(
            &Odometry {
                x_m: x,
                ..Default::default()
            },
            stamp_ns,
            0,
        );
        if stamp_ns == 0 {
            o.header.stamp = Default::default();
        }
        o
    }

    fn laser(stamp_ns: u64) -> sensor_msgs::LaserScan {
        let mut raw = RawScan::new(Header::default());
        raw.count = 3;
        raw.angle_increment_rad = 0.1;
        raw.range_max_m = 10.0;
        let mut l = convert::laser_of(&raw, stamp_ns, 0, 30.0);
        if stamp_ns == 0 {
            l.header.stamp = Default::default();
        }
        l
    }

    #[test]
    fn ticks_count_scans_and_each_takes_the_newest_odometry_at_its_stamp() {
        let t0 = Instant::now();
        let mut b = Bridge::new(profile());
        let mut out = RawScan::new(Header::default());
        let base = 1_700_000_000_000_000_000;
        let (o, fit) = b.on_scan(&laser(base), t0, &mut out);
        assert!(o.is_none(), "no odometry yet");
        assert_eq!(fit.map(|f| f.beams_in), Some(3));
        assert_eq!((out.header.tick, out.header.stamp_ns), (0, 0));
        for k in 0..10u64 {
            b.on_odometry(&odom(k as f64, base + k * 5_000_000), ms(t0, k * 5));
        }
        // A scan stamped 33 ms after the first: the odometry of 30 ms.
        let (o, fit) = b.on_scan(&laser(base + 33_000_000), ms(t0, 50), &mut out);
        assert_eq!(fit, None, "the same geometry is said once");
        let o = o.unwrap();
        assert_eq!(o.x_m, 6.0);
        assert_eq!((o.header.tick, o.header.stamp_ns), (1, 33_000_000));
        assert_eq!(out.header, o.header);
        // A scan stamped back in time: refused, so its time and its
        // odometry are those of its arrival.
        let (o, _) = b.on_scan(&laser(base - 1), ms(t0, 60), &mut out);
        let o = o.unwrap();
        assert_eq!(o.x_m, 9.0);
        assert_eq!((o.header.tick, o.header.stamp_ns), (2, 60_000_000));
    }

    #[test]
    fn unstamped_messages_are_matched_by_arrival() {
        let t0 = Instant::now();
        let mut b = Bridge::new(profile());
        let mut out = RawScan::new(Header::default());
        b.on_odometry(&odom(1.0, 0), ms(t0, 0));
        b.on_odometry(&odom(2.0, 0), ms(t0, 20));
        b.on_odometry(&odom(3.0, 0), ms(t0, 40));
        let (o, _) = b.on_scan(&laser(0), ms(t0, 30), &mut out);
        assert_eq!(o.unwrap().x_m, 2.0);
        let (_, _) = b.on_scan(&laser(0), ms(t0, 63), &mut out);
        assert_eq!(out.header.stamp_ns, 33_000_000);
    }

    #[test]
    fn the_robot_says_what_the_mission_says_but_not_its_transitions() {
        let say =
            MissionState::announce(MissionEvent::ArrivedAtCabinet, 2, "I arrived at cabinet 2");
        assert_eq!(
            Bridge::speech(&say).as_deref(),
            Some("I arrived at cabinet 2")
        );
        let t = MissionState::announce(MissionEvent::Transition, 0, "");
        assert_eq!(Bridge::speech(&t), None);
    }
}
