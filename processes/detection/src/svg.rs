//! A picture of one scan: the points, the fitted walls, corners and gaps.

use pico_ipc_types::{ConditionedScan, CornerKind, Features};
use std::fmt::Write as _;

/// Draws `scan` and its `features` in the robot frame (x up, y left), 80 px/m.
pub fn draw(scan: &ConditionedScan, features: &Features) -> String {
    let (scale, half) = (80.0f32, 6.0f32);
    let size = 2.0 * half * scale;
    // Robot frame x forward → up on the page; y left → left on the page.
    let px = |x: f32, y: f32| ((half - y) * scale, (half - x) * scale);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{size}" height="{size}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    for b in scan.beams() {
        let (x, y) = px(b.x_m, b.y_m);
        let _ = writeln!(
            s,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="1.5" fill="#2ecc71"/>"##
        );
    }
    for g in features.gaps() {
        let (a, b) = (px(g.x0_m, g.y0_m), px(g.x1_m, g.y1_m));
        let _ = writeln!(
            s,
            r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#e67e22" stroke-width="4" stroke-dasharray="6 4"/>"##,
            a.0, a.1, b.0, b.1
        );
    }
    for seg in features.segments() {
        let (a, b) = (px(seg.x0_m, seg.y0_m), px(seg.x1_m, seg.y1_m));
        let _ = writeln!(
            s,
            r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#2c3e50" stroke-width="2"/>"##,
            a.0, a.1, b.0, b.1
        );
    }
    for c in features.corners() {
        let (x, y) = px(c.x_m, c.y_m);
        let colour = if c.kind() == Ok(CornerKind::Concave) {
            "#2980b9"
        } else {
            "#c0392b"
        };
        let _ = writeln!(
            s,
            r#"<circle cx="{x:.1}" cy="{y:.1}" r="5" fill="none" stroke="{colour}" stroke-width="2"/>"#
        );
    }
    let (x, y) = px(0.0, 0.0);
    let _ = writeln!(
        s,
        r##"<polygon points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="#8e44ad"/>"##,
        x,
        y - 12.0,
        x - 7.0,
        y + 6.0,
        x + 7.0,
        y + 6.0
    );
    let _ = writeln!(
        s,
        r#"<text x="8" y="16">tick {}: {} points, {} walls, {} corners (blue concave, red convex), {} gaps, {} dead spots</text>"#,
        scan.header.tick,
        scan.beams().len(),
        features.segments().len(),
        features.corners().len(),
        features.gaps().len(),
        features.dead_spots
    );
    s.push_str("</svg>\n");
    s
}
