//! The picture PICO saves at a cabinet: the map, the scan as PICO saw it from
//! where it believed it was, that pose and the route.

use pico_ipc_types::{ConditionedScan, Pose};
use pico_world::{Map, Pose2, Vec2};
use std::fmt::Write as _;

/// Draws the snapshot as SVG (100 px/m, map frame, y up).
pub fn draw(map: &Map, scan: &ConditionedScan, pose: &Pose, route: &[Vec2], title: &str) -> String {
    let (lo, hi) = map.bounds();
    let canvas = pico_world::svg::Canvas::new(lo, hi, 0.3, 100.0);
    let (w, h) = canvas.size();
    let px = |p: Vec2| canvas.px(p);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{:.0}" font-family="sans-serif" font-size="14">"#,
        h + 30.0
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let mut line = |a: Vec2, b: Vec2, style: &str| canvas.line(&mut s, a, b, style);
    for wall in &map.walls {
        line(wall.a, wall.b, r#"stroke="black" stroke-width="3""#);
    }
    for c in &map.cabinets {
        for side in &c.sides {
            line(side.a, side.b, r##"stroke="#7a5230" stroke-width="3""##);
        }
        line(
            c.front().a,
            c.front().b,
            r##"stroke="#c0392b" stroke-width="4""##,
        );
    }
    for pair in route.windows(2) {
        line(
            pair[0],
            pair[1],
            r##"stroke="#3498db" stroke-width="2" stroke-dasharray="6 4""##,
        );
    }
    let at = Pose2::new(pose.x_m, pose.y_m, pose.yaw_rad);
    for b in scan.beams() {
        let (x, y) = px(at.to_world(Vec2::new(b.x_m.into(), b.y_m.into())));
        let _ = writeln!(
            s,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="1.5" fill="#27ae60"/>"##
        );
    }
    let nose = at.to_world(Vec2::new(0.3, 0.0));
    let (c, n) = (px(at.p), px(nose));
    let _ = writeln!(
        s,
        r##"<circle cx="{:.1}" cy="{:.1}" r="8" fill="none" stroke="#8e44ad" stroke-width="3"/><line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#8e44ad" stroke-width="3"/>"##,
        c.0, c.1, c.0, c.1, n.0, n.1
    );
    let _ = writeln!(
        s,
        r#"<text x="10" y="{:.0}">{title} — pose ({:.2}, {:.2}) m, {:.2} rad</text>"#,
        h + 20.0,
        pose.x_m,
        pose.y_m,
        pose.yaw_rad
    );
    s.push_str("</svg>\n");
    s
}
