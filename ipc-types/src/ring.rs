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

/// What is wrong with a set's graph.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Problem {
    /// Two processes write one service.
    #[error("{topic} has {count} publishers: {}", by.join(", "))]
    TwoPublishers {
        /// The service.
        topic: &'static str,
        /// How many write it.
        count: usize,
        /// Who.
        by: Vec<&'static str>,
    },
    /// An input nobody writes.
    #[error("{stage} reads {topic}, which nothing in the set writes")]
    Unfed {
        /// The reader.
        stage: &'static str,
        /// The service.
        topic: &'static str,
    },
    /// A process other than the base reads the ground truth.
    #[error("{stage} reads {}: only the base and the tap may", topics::TRUTH.name)]
    ReadsTruth {
        /// The reader.
        stage: &'static str,
    },
    /// Tick k waits on itself: a cycle of gating edges with no declared
    /// backward edge.
    #[error("the ring has a cycle without a backward edge: {}", path.join(" -> "))]
    Cycle {
        /// The processes round it.
        path: Vec<&'static str>,
    },
    /// No base (simulator, bridge or replay), or more than one.
    #[error("a set needs exactly one base; this one has {0}")]
    Bases(usize),
}

/// Checks a set's processes (the supervisor is added): exactly one base;
/// every service written by one process at most, every required input fed;
/// `sim/truth` read by nobody but the base; the gating edges acyclic.
pub fn check(set: &[&'static Spec]) -> Vec<Problem> {
    let mut all: Vec<&'static Spec> = set.to_vec();
    all.push(supervisor());
    let mut problems = Vec::new();
    let bases = all.iter().filter(|s| s.base).count();
    if bases != 1 {
        problems.push(Problem::Bases(bases));
    }
    let writers = |topic: &str| -> Vec<&'static str> {
        all.iter()
            .filter(|s| s.outputs.contains(&topic))
            .map(|s| s.name)
            .collect()
    };
    let mut topics_written: Vec<&'static str> =
        all.iter().flat_map(|s| s.outputs.iter().copied()).collect();
    topics_written.sort_unstable();
    topics_written.dedup();
    for topic in topics_written {
        let by = writers(topic);
        if by.len() > 1 {
            problems.push(Problem::TwoPublishers {
                topic,
                count: by.len(),
                by,
            });
        }
    }
    for s in &all {
        for i in s.inputs {
            if i.topic == topics::TRUTH.name && !s.base {
                problems.push(Problem::ReadsTruth { stage: s.name });
            }
            if !i.optional && writers(i.topic).is_empty() {
                problems.push(Problem::Unfed {
                    stage: s.name,
                    topic: i.topic,
                });
            }
        }
    }
    if let Some(path) = cycle(&all) {
        problems.push(Problem::Cycle { path });
    }
    problems
}

/// A cycle of gating edges (writer → reader), if any.
fn cycle(all: &[&'static Spec]) -> Option<Vec<&'static str>> {
    let next = |k: usize| -> Vec<usize> {
        (0..all.len())
            .filter(|&j| {
                all[j]
                    .inputs
                    .iter()
                    .any(|i| i.read.gates() && all[k].outputs.contains(&i.topic) && !i.optional)
            })
            .collect()
    };
    // Depth-first, colouring: 0 unseen, 1 on the path, 2 done.
    fn visit(
        k: usize,
        next: &dyn Fn(usize) -> Vec<usize>,
        colour: &mut [u8],
        path: &mut Vec<usize>,
    ) -> Option<Vec<usize>> {
        colour[k] = 1;
        path.push(k);
        for j in next(k) {
            if colour[j] == 1 {
                let from = path.iter().position(|&p| p == j).unwrap_or(0);
                let mut c = path[from..].to_vec();
                c.push(j);
                return Some(c);
            }
            if colour[j] == 0
                && let Some(c) = visit(j, next, colour, path)
            {
                return Some(c);
            }
        }
        path.pop();
        colour[k] = 2;
        None
    }
    let mut colour = vec![0u8; all.len()];
    for k in 0..all.len() {
        if colour[k] == 0
            && let Some(c) = visit(k, &next, &mut colour, &mut Vec::new())
        {
            return Some(c.into_iter().map(|k| all[k].name).collect());
        }
    }
    None
}

/// The edges of a set's graph (the supervisor added): writer, reader,
/// service, how it is read.
pub fn edges(set: &[&'static Spec]) -> Vec<(&'static str, &'static str, &'static str, Read)> {
    let mut all: Vec<&'static Spec> = set.to_vec();
    all.push(supervisor());
    let mut out = Vec::new();
    for r in &all {
        for i in r.inputs {
            for w in all.iter().filter(|w| w.outputs.contains(&i.topic)) {
                out.push((w.name, r.name, i.topic, i.read));
            }
        }
    }
    out
}

/// The graph as Graphviz DOT: gating edges solid, backward edges dashed,
/// the others dotted.
pub fn dot(name: &str, set: &[&'static Spec]) -> String {
    let mut s = format!("digraph \"{name}\" {{\n  rankdir=LR;\n  node [shape=box];\n");
    for (w, r, topic, read) in edges(set) {
        let style = match read {
            Previous => "dashed",
            _ if read.gates() => "solid",
            _ => "dotted",
        };
        s.push_str(&format!(
            "  \"{w}\" -> \"{r}\" [label=\"{topic}\\n{}\", style={style}];\n",
            read.name()
        ));
    }
    s.push_str("}\n");
    s
}

/// The graph as text: one line per edge.
pub fn text(set: &[&'static Spec]) -> String {
    let edges = edges(set);
    let wide = |f: fn(&(&str, &str, &str, Read)) -> usize| edges.iter().map(f).max().unwrap_or(0);
    let (ww, rw, tw) = (
        wide(|e| e.0.len()),
        wide(|e| e.1.len()),
        wide(|e| e.2.len()),
    );
    edges
        .iter()
        .map(|(w, r, t, read)| format!("{w:<ww$} -> {r:<rw$}  {t:<tw$}  {}\n", read.name()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn named(name: &str) -> &'static Spec {
        super::named(name).expect("a spec")
    }

    fn hospital() -> Vec<&'static Spec> {
        [
            "sim",
            "perception",
            "detection",
            "localiser (map)",
            "planner",
            "mission (hospital)",
            "drive",
        ]
        .into_iter()
        .map(named)
        .collect()
    }

    #[test]
    fn the_hospital_ring_checks() {
        assert_eq!(check(&hospital()), vec![]);
    }

    #[test]
    fn a_second_publisher_of_a_service_is_found() {
        let mut set = hospital();
        set.push(named("localiser (odometry)"));
        let p = check(&set);
        assert!(
            p.iter().any(|p| matches!(p, Problem::TwoPublishers { topic, count: 2, .. } if *topic == topics::POSE.name)),
            "{p:?}"
        );
    }

    #[test]
    fn an_unfed_input_is_found() {
        let set: Vec<_> = hospital()
            .into_iter()
            .filter(|s| s.name != "planner")
            .collect();
        assert_eq!(
            check(&set),
            vec![Problem::Unfed {
                stage: "mission (hospital)",
                topic: topics::ROUTE.name
            }]
        );
    }

    #[test]
    fn a_stage_reading_the_truth_is_found() {
        static CHEAT: Spec = Spec {
            name: "cheat",
            role: roles::LOCALISER,
            binary: "pico-cheat",
            when: &[],
            base: false,
            inputs: &[input(topics::TRUTH.name, Queue)],
            outputs: &[],
        };
        let mut set = hospital();
        set.push(&CHEAT);
        assert_eq!(check(&set), vec![Problem::ReadsTruth { stage: "cheat" }]);
    }

    #[test]
    fn a_cycle_without_a_backward_edge_is_found() {
        // The planner reading the mission's goal of this tick, not the one
        // before: the mission waits for the route, the route for the goal.
        static PLANNER: Spec = Spec {
            name: "eager planner",
            role: roles::PLANNER,
            binary: "pico-planner",
            when: &[],
            base: false,
            inputs: &[
                input(topics::POSE.name, Trigger),
                input(topics::GOAL.name, Latest),
            ],
            outputs: &[topics::ROUTE.name],
        };
        static MISSION: Spec = Spec {
            name: "eager mission",
            role: roles::MISSION,
            binary: "pico-mission",
            when: &[],
            base: false,
            inputs: &[
                input(topics::POSE.name, Trigger),
                input(topics::ROUTE.name, Latest),
            ],
            outputs: &[topics::GOAL.name, topics::DRIVE_TARGET.name],
        };
        let set: Vec<_> = hospital()
            .into_iter()
            .filter(|s| s.role != roles::PLANNER && s.role != roles::MISSION)
            .chain([&PLANNER, &MISSION])
            .collect();
        let p = check(&set);
        assert!(
            p.iter().any(|p| matches!(p, Problem::Cycle { path } if path.contains(&"eager planner") && path.contains(&"eager mission"))),
            "{p:?}"
        );
    }

    #[test]
    fn specs_are_found_by_binary_and_argument() {
        let args = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(
            spec_for("pico-mission", &args(&["--chart", "escape"])).map(|s| s.name),
            Some("mission (escape)")
        );
        assert_eq!(
            spec_for("pico-localiser", &args(&["--variant", "odometry"])).map(|s| s.name),
            Some("localiser (odometry)")
        );
        assert_eq!(
            spec_for("pico-localiser", &args(&["--variant", "corners"])).map(|s| s.name),
            Some("localiser (map)")
        );
        assert!(may_read(
            roles::DRIVE,
            topics::TRACKS.name,
            Some(Read::Latest)
        ));
        assert!(!may_read(roles::DRIVE, topics::TRUTH.name, None));
        assert!(may_write(roles::DRIVE, topics::HEARTBEAT.name));
        assert!(!binds(roles::OTHER) && binds(roles::PLANNER));
        assert!(!may_write(roles::DRIVE, topics::POSE.name));
    }

    #[test]
    fn a_stage_wired_otherwise_than_declared_is_told() {
        let planner = named("planner");
        let ok = [(topics::POSE.name, Trigger), (topics::GOAL.name, Previous)];
        assert_eq!(planner.compare(&ok, &[topics::ROUTE.name]), Ok(()));
        // The goal read as latest (a forward edge), the route not written,
        // the truth written.
        let err = planner
            .compare(
                &[(topics::POSE.name, Trigger), (topics::GOAL.name, Latest)],
                &[topics::TRUTH.name],
            )
            .unwrap_err();
        for said in [
            "reads mission/goal as latest, undeclared",
            "does not read mission/goal as previous tick",
            "writes sim/truth, undeclared",
            "does not write world/route",
        ] {
            assert!(err.contains(said), "{err}");
        }
    }

    #[test]
    fn the_dot_has_every_edge() {
        let d = dot("hospital", &hospital());
        assert!(d.starts_with("digraph \"hospital\""));
        assert_eq!(d.matches(" -> ").count(), edges(&hospital()).len());
        assert!(d.contains("\"planner\" -> \"mission (hospital)\" [label=\"world/route\\nprevious tick\", style=dashed]"));
    }
}
