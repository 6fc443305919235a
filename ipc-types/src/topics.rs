//! Service names and their payload types.
//!
//! A [`Topic`] ties a service name to its payload type and to the capacities
//! every process opens it with, so that all openers agree (iceoryx2 checks only
//! the options a process sets, and rejects a capacity smaller than requested).

use crate::*;
use core::marker::PhantomData;

/// A typed publish-subscribe service with its capacities.
#[derive(Debug)]
pub struct Topic<T> {
    /// The service name inside an instance.
    pub name: &'static str,
    /// How many publishers may exist at once (hot swap and restarts need room).
    pub max_publishers: usize,
    /// How many samples a late subscriber receives on connecting.
    pub history: usize,
    /// Each subscriber's queue; on overflow the subscriber loses its oldest
    /// sample, never blocking the publisher.
    pub buffer: usize,
    /// Whether publishing also notifies listeners (wakes blocked subscribers).
    pub wakes: bool,
    /// The deepest queue any subscriber may ask for (a tap's): every
    /// publisher's shared memory holds this many samples per subscriber.
    pub max_buffer: usize,
    _payload: PhantomData<fn() -> T>,
}

impl<T> Clone for Topic<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Topic<T> {}

impl<T> Topic<T> {
    /// A topic with the default capacities: 4 publishers, history 1, buffer 4, wakes.
    pub const fn new(name: &'static str) -> Self {
        Self {
            name,
            max_publishers: 4,
            history: 1,
            buffer: 4,
            wakes: true,
            max_buffer: TAP_BUFFER,
            _payload: PhantomData,
        }
    }

    /// The same topic with room for `n` publishers.
    pub const fn publishers(mut self, n: usize) -> Self {
        self.max_publishers = n;
        self
    }

    /// The same topic with a subscriber queue of `n`.
    pub const fn buffer(mut self, n: usize) -> Self {
        self.buffer = n;
        self
    }

    /// The same topic with room for subscriber queues of at most `n` samples
    /// (default [`TAP_BUFFER`]), for large samples: a publisher's shared
    /// memory holds `n` of them per subscriber.
    pub const fn max_buffer(mut self, n: usize) -> Self {
        self.max_buffer = n;
        self
    }

    /// The same topic without wake-ups (subscribers poll it on their own period).
    pub const fn quiet(mut self) -> Self {
        self.wakes = false;
        self
    }
}

/// How many subscribers any topic admits: every robot consumer, the supervisor
/// and several taps at once.
pub const MAX_SUBSCRIBERS: usize = 16;
/// The queue a tap subscribes with (every topic admits it): deep enough that a
/// recorder keeps up with a lockstep run going many times faster than real
/// time. The robot's own subscribers use their topic's `buffer`.
pub const TAP_BUFFER: usize = 256;
/// How many nodes may open any service (processes, restarts in flight, taps).
pub const MAX_NODES: usize = 48;

/// Raw laser scans from the base.
pub const SCAN: Topic<RawScan> = Topic::new("sensors/scan");
/// Raw odometry from the base.
pub const ODOMETRY: Topic<Odometry> = Topic::new("sensors/odometry");
/// Ground truth (referee, tap and tests only).
pub const TRUTH: Topic<SimTruth> = Topic::new("sim/truth");
/// Referee events.
pub const REFEREE: Topic<RefereeEvent> = Topic::new("sim/referee").buffer(32);
/// Conditioned laser scan.
pub const PERCEPTION_SCAN: Topic<ConditionedScan> = Topic::new("perception/scan");
/// Conditioned odometry.
pub const PERCEPTION_ODOMETRY: Topic<ConditionedOdometry> = Topic::new("perception/odometry");
/// Tracked objects small enough to be people and boxes, per scan.
pub const TRACKS: Topic<Tracks> = Topic::new("perception/tracks");
/// Walls, corners and gaps.
pub const FEATURES: Topic<Features> = Topic::new("detection/features");
/// The localiser's pose.
pub const POSE: Topic<Pose> = Topic::new("world/pose").buffer(8);
/// A pose to (re)initialise the localiser from.
pub const INITIAL_POSE: Topic<InitialPose> = Topic::new("mission/initial-pose");
/// The planner's route.
pub const ROUTE: Topic<Route> = Topic::new("world/route");
/// The mission's goal for the planner.
pub const GOAL: Topic<MissionGoal> = Topic::new("mission/goal").buffer(8);
/// The mission's target for drive.
pub const DRIVE_TARGET: Topic<DriveTarget> = Topic::new("drive/target");
/// What the mission says.
pub const MISSION_STATE: Topic<MissionState> = Topic::new("mission/state").buffer(64);
/// Velocity commands for the base.
pub const BASE_COMMAND: Topic<BaseCommand> = Topic::new("base/command");
/// Liveness beats of every process.
pub const HEARTBEAT: Topic<Heartbeat> = Topic::new("health/heartbeat")
    .publishers(64)
    .buffer(8)
    .quiet();
/// How far a run's recorder has got (`header.tick`: the newest tick it
/// wrote). A lockstep simulator started with `--await-recorder` stays within
/// [`RECORDER_LAG_TICKS`] of it, so that the recorder loses nothing.
pub const RECORDER_PROGRESS: Topic<Heartbeat> = Topic::new("tap/progress");
/// How many ticks a lockstep simulator may run ahead of its recorder: well
/// inside the recorder's [`TAP_BUFFER`] queues.
pub const RECORDER_LAG_TICKS: u64 = 64;
/// Supervisor alerts.
pub const ALERT: Topic<SupervisorAlert> = Topic::new("supervisor/alert").buffer(16);

/// The name the supervisor's heartbeats carry on [`HEARTBEAT`]: workers
/// watch for it (a supervisor that falls silent leaves the robot unwatched).
pub const SUPERVISOR_NAME: &str = "pico-supervisor";

/// Publisher roles carried in [`Header::source`].
pub mod roles {
    /// A role not listed here (tests, tools).
    pub const OTHER: u32 = 0;
    /// The simulator / hardware bridge.
    pub const SIM: u32 = 1;
    /// Perception.
    pub const PERCEPTION: u32 = 2;
    /// Detection.
    pub const DETECTION: u32 = 3;
    /// A localiser.
    pub const LOCALISER: u32 = 4;
    /// The planner.
    pub const PLANNER: u32 = 5;
    /// The mission.
    pub const MISSION: u32 = 6;
    /// Drive.
    pub const DRIVE: u32 = 7;
    /// The supervisor.
    pub const SUPERVISOR: u32 = 8;
    /// The tap's replay.
    pub const REPLAY: u32 = 9;
}
