//! The ring's own tests: the table, the checks, the drawing.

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
