//! What a sample of a service is to someone looking at the robot: the one
//! decoding that `pico tap view`, the MCAP export and the Foxglove server
//! share. A sample that is not a valid one of its service's type is never
//! shown.

use pico_ipc_types::*;
use zerocopy::FromBytes;

/// A decoded sample of a service a viewer draws.
#[derive(Debug, Clone)]
pub enum Seen {
    /// `sensors/scan`: the laser as the base gave it.
    Scan(Box<RawScan>),
    /// `sensors/odometry`: the odometry pose.
    Odometry(Odometry),
    /// `sim/truth`: where PICO and the people really are (simulation only).
    Truth(SimTruth),
    /// `perception/scan`: the conditioned scan.
    Conditioned(Box<ConditionedScan>),
    /// `detection/features`: walls, corners and gaps in the robot frame.
    Features(Box<Features>),
    /// `perception/tracks`: what the tracker follows, in the robot frame.
    Tracks(Box<Tracks>),
    /// `world/pose`: the localiser's estimate.
    Pose(Pose),
    /// `world/route`: the planner's route.
    Route(Box<Route>),
    /// `drive/target`: where the mission sends PICO.
    Target(DriveTarget),
    /// `mission/state`: a state change or something said.
    Mission(MissionState),
    /// `sim/referee`: a bump, a visit, the end of the run (simulation only).
    Referee(RefereeEvent),
    /// `supervisor/alert`: a standstill warning, a restart.
    Alert(SupervisorAlert),
}

impl Seen {
    /// The sample's header.
    pub fn header(&self) -> &Header {
        match self {
            Seen::Scan(s) => &s.header,
            Seen::Odometry(o) => &o.header,
            Seen::Truth(t) => &t.header,
            Seen::Conditioned(c) => &c.header,
            Seen::Features(f) => &f.header,
            Seen::Tracks(t) => &t.header,
            Seen::Pose(p) => &p.header,
            Seen::Route(r) => &r.header,
            Seen::Target(t) => &t.header,
            Seen::Mission(m) => &m.header,
            Seen::Referee(r) => &r.header,
            Seen::Alert(a) => &a.header,
        }
    }
}

fn read<T: FromBytes + Validate>(bytes: &[u8]) -> Option<T> {
    T::read_from_bytes(bytes)
        .ok()
        .filter(|s| s.validate().is_ok())
}

/// The sample `bytes` of `service` holds, if it is a valid one of a service
/// a viewer draws.
pub fn seen(service: &str, bytes: &[u8]) -> Option<Seen> {
    Some(match service {
        s if s == topics::SCAN.name => Seen::Scan(Box::new(read(bytes)?)),
        s if s == topics::ODOMETRY.name => Seen::Odometry(read(bytes)?),
        s if s == topics::TRUTH.name => Seen::Truth(read(bytes)?),
        s if s == topics::PERCEPTION_SCAN.name => Seen::Conditioned(Box::new(read(bytes)?)),
        s if s == topics::FEATURES.name => Seen::Features(Box::new(read(bytes)?)),
        s if s == topics::TRACKS.name => Seen::Tracks(Box::new(read(bytes)?)),
        s if s == topics::POSE.name => Seen::Pose(read(bytes)?),
        s if s == topics::ROUTE.name => Seen::Route(Box::new(read(bytes)?)),
        s if s == topics::DRIVE_TARGET.name => Seen::Target(read(bytes)?),
        s if s == topics::MISSION_STATE.name => Seen::Mission(read(bytes)?),
        s if s == topics::REFEREE.name => Seen::Referee(read(bytes)?),
        s if s == topics::ALERT.name => Seen::Alert(read(bytes)?),
        _ => return None,
    })
}

/// A mission sample as one line: "from → to: reason" or "said: …".
pub fn mission_line(m: &MissionState) -> String {
    match m.event() {
        Ok(MissionEvent::Transition) => format!("{} → {}: {}", m.from, m.to, m.text),
        _ => format!("said: {}", m.text),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use zerocopy::IntoBytes;

    #[test]
    fn a_valid_sample_is_seen_and_garbage_or_another_service_is_not() {
        let mut pose = Pose::new(1.0, 2.0, 0.5, LocaliserStatus::Tracking);
        pose.header.tick = 7;
        match seen(topics::POSE.name, pose.as_bytes()) {
            Some(Seen::Pose(p)) => assert_eq!((p.x_m, p.header.tick), (1.0, 7)),
            other => panic!("{other:?}"),
        }
        assert!(seen(topics::HEARTBEAT.name, pose.as_bytes()).is_none());
        assert!(seen(topics::POSE.name, &pose.as_bytes()[..10]).is_none());
        pose.x_m = f64::NAN;
        assert!(seen(topics::POSE.name, pose.as_bytes()).is_none());
    }
}
