//! The ring, declared: which process reads which service, how, and what it
//! writes. A tick goes round it — the base's scan and odometry, perception,
//! detection, the localiser, the mission, drive, and the base's command,
//! which closes the tick — with the planner beside the mission.
//!
//! This table is the one place the graph is written down. It is checked
//! three ways: each stage's unit test builds the stage on an in-memory bus
//! and compares what it declared with its [`Spec`]; every [`crate`] user's
//! node refuses, at run time, a service its role does not declare (see
//! `pico_harness::Node`); and [`check`] verifies a process set as a whole
//! (one publisher per service, every input fed, no cycle without a
//! declared backward edge, `sim/truth` read by the base only).
//! `pico tap graph` prints it.

use crate::topics::{self, roles};

/// How a process reads a service (the stage declarations of
/// `pico_harness::stage`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Read {
    /// Its samples start the stage's ticks.
    Trigger,
    /// The newest sample; tick k waits for the sample of tick k.
    Latest,
    /// Every sample, in order; tick k waits for the sample of tick k.
    InOrder,
    /// Every sample, in order; it never holds a tick back.
    Following,
    /// The sample of a tick before: a **backward edge** of the ring (tick k
    /// waits, if at all, for tick k − 1).
    Previous,
    /// Every sample once, as it comes; it never holds a tick back.
    Queue,
    /// The samples stamped some ticks before, once; it never holds a tick
    /// back.
    Stamped,
}

impl Read {
    /// Whether tick k of the reader waits for tick k of the service: the
    /// edges that must not form a cycle.
    pub fn gates(self) -> bool {
        matches!(self, Read::Trigger | Read::Latest | Read::InOrder)
    }

    /// The name `pico tap graph` prints.
    pub fn name(self) -> &'static str {
        match self {
            Read::Trigger => "trigger",
            Read::Latest => "latest",
            Read::InOrder => "in order",
            Read::Following => "following",
            Read::Previous => "previous tick",
            Read::Queue => "queue",
            Read::Stamped => "stamped",
        }
    }
}

/// One service a process reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Input {
    /// The service.
    pub topic: &'static str,
    /// How.
    pub read: Read,
    /// Whether a set may leave it without a publisher (re-seeds an operator
    /// sends, a recorder that may not run).
    pub optional: bool,
}

const fn input(topic: &'static str, read: Read) -> Input {
    Input {
        topic,
        read,
        optional: false,
    }
}

const fn optional(topic: &'static str, read: Read) -> Input {
    Input {
        topic,
        read,
        optional: true,
    }
}

/// One kind of process of the ring.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Spec {
    /// Its name in the graph.
    pub name: &'static str,
    /// Its role ([`topics::roles`]).
    pub role: u32,
    /// The binary.
    pub binary: &'static str,
    /// The arguments, in a row, that select this spec when the binary has
    /// several (`--chart hospital`; empty: any).
    pub when: &'static [&'static str],
    /// Whether it is the set's base (the simulator, a bridge, a replay).
    pub base: bool,
    /// What it reads.
    pub inputs: &'static [Input],
    /// What it writes.
    pub outputs: &'static [&'static str],
}

impl Spec {
    /// Whether this spec is the one of `binary` started with `args`.
    pub fn matches(&self, binary: &str, args: &[String]) -> bool {
        self.binary == binary
            && (self.when.is_empty() || args.windows(self.when.len()).any(|w| w == self.when))
    }
}

impl Spec {
    /// Compares what a stage declared (the services it reads and how, those
    /// it writes: `pico_harness::MemoryBus::declared`) with this spec: `Err`
    /// says what differs.
    pub fn compare(&self, read: &[(&str, Read)], written: &[&str]) -> Result<(), String> {
        let mut wrong = Vec::new();
        for (t, r) in read {
            if !self.inputs.iter().any(|i| i.topic == *t && i.read == *r) {
                wrong.push(format!("reads {t} as {}, undeclared", r.name()));
            }
        }
        for i in self.inputs {
            if !read.iter().any(|(t, r)| *t == i.topic && *r == i.read) {
                wrong.push(format!("does not read {} as {}", i.topic, i.read.name()));
            }
        }
        for t in written {
            if !self.outputs.contains(t) {
                wrong.push(format!("writes {t}, undeclared"));
            }
        }
        for t in self.outputs {
            if !written.contains(t) {
                wrong.push(format!("does not write {t}"));
            }
        }
        if wrong.is_empty() {
            Ok(())
        } else {
            Err(format!("{}: {}", self.name, wrong.join("; ")))
        }
    }
}

/// The spec named `name` (a test's: `ring::named("drive")`).
pub fn named(name: &str) -> Option<&'static Spec> {
    SPECS.iter().find(|s| s.name == name)
}

use Read::*;

const BASE_OUT: &[&str] = &[topics::SCAN.name, topics::ODOMETRY.name];

/// The supervisor: beside every set.
pub const SUPERVISOR: Spec = Spec {
    name: "supervisor",
    role: roles::SUPERVISOR,
    binary: "pico",
    when: &[],
    base: false,
    // The 30-second rule on the odometry; the pose and what the mission
    // says for the swap and the status.
    inputs: &[
        input(topics::ODOMETRY.name, Queue),
        optional(topics::POSE.name, Queue),
        optional(topics::MISSION_STATE.name, Queue),
        optional(topics::REFEREE.name, Queue),
    ],
    outputs: &[topics::ALERT.name],
};

/// Every kind of process a set may hold, and the supervisor.
pub const SPECS: &[Spec] = &[
    Spec {
        name: "sim",
        role: roles::SIM,
        binary: "pico-sim",
        when: &[],
        base: true,
        inputs: &[
            // Tick k's command closes tick k; the scan of k + 1 follows.
            input(topics::BASE_COMMAND.name, Previous),
            // What the mission says and the pose, for the report.
            optional(topics::MISSION_STATE.name, Queue),
            optional(topics::POSE.name, Queue),
            optional(topics::RECORDER_PROGRESS.name, Queue),
        ],
        outputs: &[
            topics::SCAN.name,
            topics::ODOMETRY.name,
            topics::TRUTH.name,
            topics::REFEREE.name,
        ],
    },
    Spec {
        name: "base-ros",
        role: roles::SIM,
        binary: "pico-base-ros",
        when: &[],
        base: true,
        inputs: &[
            // Without a commander (a set that only perceives) the robot
            // stands: the bridge sends it zero.
            optional(topics::BASE_COMMAND.name, Previous),
            // What the mission says, for the robot's speech.
            optional(topics::MISSION_STATE.name, Queue),
        ],
        outputs: BASE_OUT,
    },
    Spec {
        name: "perception",
        role: roles::PERCEPTION,
        binary: "pico-perception",
        when: &[],
        base: false,
        inputs: &[
            input(topics::SCAN.name, Trigger),
            input(topics::ODOMETRY.name, Latest),
        ],
        outputs: &[
            topics::PERCEPTION_SCAN.name,
            topics::PERCEPTION_ODOMETRY.name,
            topics::TRACKS.name,
        ],
    },
    Spec {
        name: "detection",
        role: roles::DETECTION,
        binary: "pico-detection",
        when: &[],
        base: false,
        inputs: &[input(topics::PERCEPTION_SCAN.name, Trigger)],
        outputs: &[topics::FEATURES.name],
    },
    Spec {
        name: "localiser (odometry)",
        role: roles::LOCALISER,
        binary: "pico-localiser",
        when: &["--variant", "odometry"],
        base: false,
        inputs: &[input(topics::PERCEPTION_ODOMETRY.name, Trigger)],
        outputs: &[topics::POSE.name],
    },
    Spec {
        name: "localiser (map)",
        role: roles::LOCALISER,
        binary: "pico-localiser",
        when: &[],
        base: false,
        inputs: &[
            input(topics::FEATURES.name, Trigger),
            input(topics::PERCEPTION_SCAN.name, Latest),
            input(topics::PERCEPTION_ODOMETRY.name, InOrder),
            optional(topics::INITIAL_POSE.name, Queue),
            // A hot swap's replacement starts from the running one's pose.
            optional(topics::POSE.name, Queue),
        ],
        outputs: &[topics::POSE.name],
    },
    Spec {
        name: "planner",
        role: roles::PLANNER,
        binary: "pico-planner",
        when: &[],
        base: false,
        inputs: &[
            input(topics::POSE.name, Trigger),
            input(topics::GOAL.name, Previous),
        ],
        outputs: &[topics::ROUTE.name],
    },
    Spec {
        name: "mission (escape)",
        role: roles::MISSION,
        binary: "pico-mission",
        when: &["--chart", "escape"],
        base: false,
        inputs: &[
            input(topics::FEATURES.name, Trigger),
            input(topics::POSE.name, Latest),
            input(topics::PERCEPTION_SCAN.name, Latest),
        ],
        outputs: &[topics::DRIVE_TARGET.name, topics::MISSION_STATE.name],
    },
    Spec {
        name: "mission (hospital)",
        role: roles::MISSION,
        binary: "pico-mission",
        when: &["--chart", "hospital"],
        base: false,
        inputs: &[
            input(topics::POSE.name, Trigger),
            input(topics::PERCEPTION_SCAN.name, Latest),
            input(topics::TRACKS.name, Latest),
            input(topics::ROUTE.name, Previous),
            input(topics::ALERT.name, Stamped),
        ],
        outputs: &[
            topics::GOAL.name,
            topics::DRIVE_TARGET.name,
            topics::MISSION_STATE.name,
        ],
    },
    Spec {
        name: "drive",
        role: roles::DRIVE,
        binary: "pico-drive",
        when: &[],
        base: false,
        inputs: &[
            input(topics::DRIVE_TARGET.name, Trigger),
            input(topics::POSE.name, Latest),
            input(topics::PERCEPTION_SCAN.name, Latest),
            input(topics::TRACKS.name, Latest),
            input(topics::ODOMETRY.name, Following),
        ],
        outputs: &[topics::BASE_COMMAND.name],
    },
    Spec {
        name: "ros-robot",
        role: roles::OTHER,
        binary: "pico-ros-robot",
        when: &[],
        base: false,
        inputs: &[
            input(topics::SCAN.name, Queue),
            input(topics::ODOMETRY.name, Queue),
        ],
        outputs: &[topics::BASE_COMMAND.name, topics::MISSION_STATE.name],
    },
    Spec {
        name: "probe (drive)",
        role: roles::OTHER,
        binary: "pico-probe",
        when: &["drive"],
        base: false,
        inputs: &[input(topics::SCAN.name, Queue)],
        outputs: &[topics::BASE_COMMAND.name],
    },
    Spec {
        name: "probe (hold)",
        role: roles::OTHER,
        binary: "pico-probe",
        when: &["hold"],
        base: false,
        inputs: &[input(topics::PERCEPTION_SCAN.name, Queue)],
        outputs: &[topics::DRIVE_TARGET.name],
    },
    Spec {
        name: "replay",
        role: roles::REPLAY,
        binary: "pico",
        when: &["tap", "play"],
        base: true,
        // What it replays of a recording: the base's services (those the set
        // computes live, it records instead).
        inputs: &[],
        outputs: BASE_OUT,
    },
    SUPERVISOR,
];

/// The services every process may read and write besides its spec's: the
/// heartbeats each one sends and the supervisor's that each one watches.
pub const EVERYWHERE: &[&str] = &[topics::HEARTBEAT.name];

/// The supervisor's spec.
pub fn supervisor() -> &'static Spec {
    &SUPERVISOR
}

/// The spec of `binary` started with `args`, if the ring has one.
pub fn spec_for(binary: &str, args: &[String]) -> Option<&'static Spec> {
    SPECS.iter().find(|s| s.matches(binary, args))
}

/// Whether `role` may read `topic` as `read` (any way, with `None`).
pub fn may_read(role: u32, topic: &str, read: Option<Read>) -> bool {
    EVERYWHERE.contains(&topic)
        || SPECS.iter().filter(|s| s.role == role).any(|s| {
            s.inputs
                .iter()
                .any(|i| i.topic == topic && read.is_none_or(|r| r == i.read))
        })
}

/// Whether `role` may write `topic`.
pub fn may_write(role: u32, topic: &str) -> bool {
    EVERYWHERE.contains(&topic)
        || SPECS
            .iter()
            .filter(|s| s.role == role)
            .any(|s| s.outputs.contains(&topic))
}

/// The name of `role`'s first spec ("a process of role N" if none).
pub fn role_name(role: u32) -> &'static str {
    SPECS
        .iter()
        .find(|s| s.role == role)
        .map_or("a process of an unknown role", |s| s.name)
}

/// Whether `role` is bound by the table (tools and taps are not).
pub fn binds(role: u32) -> bool {
    role != roles::OTHER && role != roles::REPLAY && SPECS.iter().any(|s| s.role == role)
}

mod graph;
pub use graph::{Problem, check, dot, edges, text};

#[cfg(test)]
mod tests;
