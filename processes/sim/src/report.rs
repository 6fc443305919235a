//! What a run leaves behind: the report JSON, the SVG picture and the trace.

use crate::referee::{Outcome, Referee};
use crate::world::SimWorld;
use pico_world::geometry::Vec2;
use pico_world::{Pose2, Scenario, footprint};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

pub use pico_world::report::{Latency, Report, Swap};

/// The report of a run judged by `referee`.
#[allow(clippy::too_many_arguments)]
pub fn build(
    scenario: &Scenario,
    referee: &Referee,
    ticks: u64,
    dt: f64,
    late_ticks: u64,
    wall_time_s: f64,
    start: Pose2,
    end: Pose2,
) -> Report {
    let (outcome, reason) = referee
        .outcome()
        .map(|(o, r)| (*o, r.clone()))
        .unwrap_or_else(|| {
            (
                Outcome::Aborted,
                "the run was stopped before it ended".into(),
            )
        });
    let loc = referee.localisation();
    Report {
        scenario: scenario.name.clone(),
        seed: scenario.seed,
        outcome,
        reason,
        sim_time_s: ticks as f64 * dt,
        wall_time_s,
        ticks,
        late_ticks,
        bumps: referee.bumps.len(),
        bump_list: referee.bumps.clone(),
        max_standstill_s: referee.max_standstill_s,
        cabinets_ordered: referee.ordered().to_vec(),
        cabinets_visited: referee.visited.clone(),
        cabinet_claims: referee.claims.clone(),
        escaped: referee.escaped,
        localisation_rms_m: loc.map(|l| l.0),
        localisation_max_m: loc.map(|l| l.1),
        restarts: BTreeMap::new(),
        swaps: referee.swaps(),
        swap_attempts: Vec::new(),
        mission_log: referee.heard.clone(),
        command_latency_us: None,
        start: [start.p.x, start.p.y, start.yaw],
        end: [end.p.x, end.p.y, end.yaw],
        alerts: Vec::new(),
        chaos: Vec::new(),
        recording: None,
        drawn: scenario.drawn.clone(),
    }
}

/// One line of the trace (`--trace FILE`): the ground truth of a tick.
#[derive(Debug, Clone, Serialize)]
pub struct TraceLine<'a> {
    /// Tick.
    pub tick: u64,
    /// Sim time.
    pub t_s: f64,
    /// True x.
    pub x_m: f64,
    /// True y.
    pub y_m: f64,
    /// True heading.
    pub yaw_rad: f64,
    /// People's positions.
    pub people: &'a [[f64; 2]],
    /// The movers' poses `[x, y, yaw]` (the key only when the scenario has movers).
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    pub movers: &'a [[f64; 3]],
}

/// Draws the run: map, doors, obstacles, people's paths, start area, finish
/// line, trajectory, bumps, visits and the final pose.
pub fn svg(
    scenario: &Scenario,
    world: &SimWorld,
    referee: &Referee,
    trajectory: &[Pose2],
) -> String {
    let (mut lo, mut hi) = scenario.map.bounds();
    if let Some(f) = scenario.finish {
        for p in [f.a, f.b] {
            lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
    }
    let scale = 100.0;
    let canvas = pico_world::svg::Canvas::new(lo, hi, 0.3, scale);
    let (w, h) = canvas.size();
    let px = |p: Vec2| canvas.px(p);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{:.0}" viewBox="0 0 {w:.0} {:.0}" font-family="sans-serif" font-size="12">"#,
        h + 40.0,
        h + 40.0
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let line = |s: &mut String, a: Vec2, b: Vec2, style: &str| canvas.line(s, a, b, style);
    // The `points` attribute of a polygon or polyline.
    let points = |pts: &mut dyn Iterator<Item = Vec2>| {
        pts.map(|v| {
            let (x, y) = px(v);
            format!("{x:.1},{y:.1}")
        })
        .collect::<Vec<_>>()
        .join(" ")
    };
    let poly = |s: &mut String, pts: &[Vec2], style: &str| {
        let _ = writeln!(
            s,
            r#"<polygon points="{}" {style}/>"#,
            points(&mut pts.iter().copied())
        );
    };
    let map = &scenario.map;
    if !map.start_area.is_empty() {
        poly(
            &mut s,
            &map.start_area,
            r##"fill="#eef6ff" stroke="#88a" stroke-dasharray="4 3""##,
        );
    }
    for w in &map.walls {
        line(&mut s, w.a, w.b, r#"stroke="black" stroke-width="3""#);
    }
    for (i, c) in map.cabinets.iter().enumerate() {
        let pts: Vec<Vec2> = c.sides.iter().map(|e| e.a).collect();
        poly(&mut s, &pts, r##"fill="#d9b38c" stroke="#7a5230""##);
        line(
            &mut s,
            c.front().a,
            c.front().b,
            r##"stroke="#c0392b" stroke-width="4""##,
        );
        let (x, y) = px(c.centre());
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{i}</text>"#,
            y + 4.0
        );
    }
    for (i, d) in map.doors.iter().enumerate() {
        if scenario.closed_doors.contains(&i) {
            line(&mut s, d.a, d.b, r##"stroke="#e67e22" stroke-width="6""##);
        } else {
            line(
                &mut s,
                d.a,
                d.b,
                r##"stroke="#bbb" stroke-width="1" stroke-dasharray="3 3""##,
            );
        }
    }
    for o in &world.obstacles {
        poly(&mut s, o, r##"fill="#999" stroke="#555""##);
    }
    for m in &world.movers {
        let mut pts = m.path().to_vec();
        let _ = writeln!(
            s,
            r##"<polyline points="{}" fill="none" stroke="#8e44ad" stroke-dasharray="5 3"/>"##,
            points(&mut pts.drain(..))
        );
        poly(
            &mut s,
            &m.start_rect().corners(),
            r##"fill="#d7bde2" stroke="#8e44ad" stroke-dasharray="3 2""##,
        );
        poly(
            &mut s,
            &m.rect().corners(),
            r##"fill="#af7ac5" stroke="#6c3483""##,
        );
    }
    for wk in &world.walkers {
        let mut pts = wk.path.clone();
        if pts.len() > 1 {
            pts.push(pts[0]);
            let _ = writeln!(
                s,
                r##"<polyline points="{}" fill="none" stroke="#3498db" stroke-dasharray="2 4"/>"##,
                points(&mut pts.iter().copied())
            );
        }
        let (x, y) = px(wk.position());
        let _ = writeln!(
            s,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" fill="#3498db" fill-opacity="0.5"/>"##,
            wk.radius_m * scale
        );
    }
    if let Some(f) = scenario.finish {
        line(
            &mut s,
            f.a,
            f.b,
            r##"stroke="#27ae60" stroke-width="3" stroke-dasharray="6 3""##,
        );
    }
    if !trajectory.is_empty() {
        let mut path = trajectory
            .iter()
            .step_by(3)
            .chain(trajectory.last())
            .map(|v| v.p);
        let _ = writeln!(
            s,
            r##"<polyline points="{}" fill="none" stroke="#16a085" stroke-width="2"/>"##,
            points(&mut path)
        );
    }
    for b in &referee.bumps {
        let (x, y) = px(Vec2::new(b.x_m, b.y_m));
        let _ = writeln!(
            s,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="9" fill="none" stroke="red" stroke-width="3"/>"##
        );
    }
    for c in referee.claims.iter() {
        if let Some(cab) = map.cabinets.get(c.cabinet as usize) {
            let (x, y) = px(cab.front_point(pico_world::CABINET_REGION_DEPTH_M));
            let colour = if c.accepted { "#27ae60" } else { "red" };
            let mark = if c.accepted { "✓" } else { "✗" };
            let _ = writeln!(
                s,
                r#"<text x="{x:.1}" y="{y:.1}" fill="{colour}" font-size="18" text-anchor="middle">{mark}</text>"#
            );
        }
    }
    if let Some(end) = trajectory.last() {
        poly(
            &mut s,
            &footprint(*end).corners(),
            r##"fill="#16a085" fill-opacity="0.4" stroke="#0e6655""##,
        );
        let nose = end.to_world(Vec2::new(0.25, 0.0));
        line(
            &mut s,
            end.p,
            nose,
            r##"stroke="#0e6655" stroke-width="2""##,
        );
    }
    let (outcome, reason) = referee
        .outcome()
        .map(|(o, r)| (o.word(), r.as_str()))
        .unwrap_or(("aborted", "stopped"));
    let _ = writeln!(
        s,
        r#"<text x="8" y="{:.0}">{} seed {} — {outcome}: {} — bumps {} — visited {:?}</text>"#,
        h + 25.0,
        xml(&scenario.name),
        scenario.seed,
        xml(reason),
        referee.bumps.len(),
        referee.visited
    );
    s.push_str("</svg>\n");
    s
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
