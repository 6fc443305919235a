//! Drawing the world as SVG: the frame every picture of a map uses (the
//! run picture, the snapshots at the cabinets), map frame with y up.

use crate::geometry::Vec2;
use std::fmt::Write as _;

/// A drawing area over the map-frame rectangle `lo`..`hi` with a margin, at
/// a scale in pixels per metre.
#[derive(Debug, Clone, Copy)]
pub struct Canvas {
    lo: Vec2,
    hi: Vec2,
    margin: f64,
    scale: f64,
}

impl Canvas {
    /// A canvas over `lo`..`hi` (metres) with `margin` metres around, at `scale` px/m.
    pub fn new(lo: Vec2, hi: Vec2, margin: f64, scale: f64) -> Self {
        Self {
            lo,
            hi,
            margin,
            scale,
        }
    }

    /// Width and height of the map area in pixels.
    pub fn size(&self) -> (f64, f64) {
        (
            (self.hi.x - self.lo.x + 2.0 * self.margin) * self.scale,
            (self.hi.y - self.lo.y + 2.0 * self.margin) * self.scale,
        )
    }

    /// Where the map-frame point `p` lands on the page.
    pub fn px(&self, p: Vec2) -> (f64, f64) {
        (
            (p.x - self.lo.x + self.margin) * self.scale,
            (self.hi.y - p.y + self.margin) * self.scale,
        )
    }

    /// Appends a line from `a` to `b` with the SVG attributes `style`.
    pub fn line(&self, s: &mut String, a: Vec2, b: Vec2, style: &str) {
        let (a, b) = (self.px(a), self.px(b));
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" {style}/>"#,
            a.0, a.1, b.0, b.1
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_map_frame_is_drawn_with_y_up() {
        let c = Canvas::new(Vec2::new(0.0, 0.0), Vec2::new(2.0, 1.0), 0.5, 100.0);
        assert_eq!(c.size(), (300.0, 200.0));
        assert_eq!(c.px(Vec2::new(0.0, 0.0)), (50.0, 150.0));
        assert_eq!(c.px(Vec2::new(2.0, 1.0)), (250.0, 50.0));
    }
}
