//! `pico plan`: the planner's algorithm from the command line (issue 7, partly).
#![allow(clippy::unwrap_used)] // a failed unwrap here is a failed test

use pico_tests::{pico, workspace};

fn points() -> String {
    workspace()
        .join("maps/hospital-2019.points.json")
        .display()
        .to_string()
}

#[test]
fn pico_plan_prints_the_seed_routes() {
    let (code, out, err) = pico(&["plan", &points(), "4", "0"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(out.lines().next(), Some("4-6-7-8-9-11-12-13-0"));
    assert_eq!(out.lines().nth(1), Some("length 10.73"));
    let (code, out, _) = pico(&["plan", &points(), "0", "1", "--block", "14-15"]);
    assert_eq!(code, Some(0));
    let route = out.lines().next().unwrap();
    assert!(
        !route.contains("14-15") && route.contains("-8-") && route.contains("-18-"),
        "through the hallway: {route}"
    );
}

#[test]
fn pico_plan_refuses_bad_input_with_status_2() {
    let (code, _, err) = pico(&["plan", &points(), "0", "99"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("point 99 does not exist"), "{err}");
    let (code, _, err) = pico(&["plan", &points(), "0", "1", "--block", "14/15"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("expected two point ids as A-B"), "{err}");
    let (code, _, err) = pico(&["plan", "/nonexistent.points.json", "0", "1"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("/nonexistent.points.json"), "{err}");
}
