//! Boxes that wake (`[[movers]]`): still until PICO's centre comes within the
//! trigger radius, then moving along their path once, or back and forth.
//! Like a walker, a mover never drives into PICO: it waits instead.

use pico_world::scenario::Mover as MoverSpec;
use pico_world::{Pose2, Rect, Segment, Vec2};

/// How far a mover keeps from PICO's footprint.
const CLEARANCE_M: f64 = 0.1;

/// A mover in the simulated world.
#[derive(Debug, Clone)]
pub struct Mover {
    spec: MoverSpec,
    /// The path's length.
    total: f64,
    /// Arc position along the path.
    s: f64,
    /// +1 towards the path's end, -1 back.
    dir: f64,
    /// Whether PICO has come near.
    pub woken: bool,
}

impl Mover {
    /// A mover standing at the start of its path.
    pub fn new(spec: &MoverSpec) -> Self {
        let total = spec
            .path
            .windows(2)
            .map(|w| w[0].metric_distance(&w[1]))
            .sum();
        Self {
            spec: spec.clone(),
            total,
            s: 0.0,
            dir: 1.0,
            woken: false,
        }
    }

    /// Its pose at arc position `s`: the point on the path, heading along
    /// the stretch it is on.
    fn pose_at(&self, s: f64) -> Pose2 {
        let mut left = s.clamp(0.0, self.total);
        for w in self.spec.path.windows(2) {
            let len = w[0].metric_distance(&w[1]);
            if left <= len && len > 0.0 {
                let d = w[1] - w[0];
                let p = w[0] + d * (left / len);
                return Pose2 {
                    p,
                    yaw: d.y.atan2(d.x),
                };
            }
            left -= len;
        }
        let n = self.spec.path.len();
        let d = self.spec.path[n - 1] - self.spec.path[n - 2];
        Pose2 {
            p: self.spec.path[n - 1],
            yaw: d.y.atan2(d.x),
        }
    }

    fn rect_at(&self, s: f64) -> Rect {
        Rect {
            pose: self.pose_at(s),
            half_x: self.spec.length_m / 2.0,
            half_y: self.spec.width_m / 2.0,
        }
    }

    /// Where it is now.
    pub fn rect(&self) -> Rect {
        self.rect_at(self.s)
    }

    /// Its pose now.
    pub fn pose(&self) -> Pose2 {
        self.pose_at(self.s)
    }

    /// Its four sides now.
    pub fn sides(&self) -> [Segment; 4] {
        sides(&self.rect())
    }

    /// Whether it touches `rect`.
    pub fn touches(&self, rect: &Rect) -> bool {
        rect.touches_any(&self.sides()) || self.rect().contains(rect.pose.p)
    }

    /// Moves on by `dt` with PICO's footprint at `robot`: wakes when PICO
    /// is within the trigger radius; never comes closer than the clearance.
    pub fn step(&mut self, dt: f64, robot: &Rect) {
        if !self.woken {
            self.woken = robot.pose.p.metric_distance(&self.pose().p) <= self.spec.trigger_radius_m;
            if !self.woken {
                return;
            }
        }
        if self.total <= 0.0 {
            return;
        }
        let mut next = self.s + self.dir * self.spec.speed_mps * dt;
        if next >= self.total || next <= 0.0 {
            if !self.spec.repeat {
                if next >= self.total {
                    next = self.total;
                } else {
                    next = 0.0;
                }
            } else {
                self.dir = -self.dir;
                next = next.clamp(0.0, self.total);
            }
        }
        let robot_sides = sides(robot);
        let gap = |r: &Rect| {
            if r.contains(robot.pose.p) || robot.contains(r.pose.p) {
                return 0.0;
            }
            sides(r)
                .iter()
                .flat_map(|a| robot_sides.iter().map(|b| a.distance_to(b)))
                .fold(f64::INFINITY, f64::min)
        };
        let (now, then) = (gap(&self.rect()), gap(&self.rect_at(next)));
        if then >= CLEARANCE_M || then >= now {
            self.s = next;
        }
    }

    /// Where it stands before it wakes (for the picture).
    pub fn start_rect(&self) -> Rect {
        self.rect_at(0.0)
    }

    /// Its path (for the picture).
    pub fn path(&self) -> &[Vec2] {
        &self.spec.path
    }
}

/// The four sides of a rectangle.
fn sides(r: &Rect) -> [Segment; 4] {
    let c = r.corners();
    [0, 1, 2, 3].map(|i| Segment::new(c[i], c[(i + 1) % 4]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use pico_world::footprint;

    fn spec(repeat: bool) -> MoverSpec {
        MoverSpec {
            length_m: 0.6,
            width_m: 0.4,
            speed_mps: 0.5,
            trigger_radius_m: 1.5,
            repeat,
            path: vec![Vec2::new(0.0, 0.0), Vec2::new(0.0, 2.0)],
        }
    }

    #[test]
    fn a_mover_wakes_at_its_radius_and_moves_its_path_once() {
        let mut m = Mover::new(&spec(false));
        let dt = 1.0 / 30.0;
        // PICO 1.6 m away: asleep.
        let far = footprint(Pose2::new(1.6, 0.0, 0.0));
        for _ in 0..60 {
            m.step(dt, &far);
        }
        assert!(!m.woken);
        assert_eq!(m.pose().p, Vec2::new(0.0, 0.0));
        // 1.4 m away: it wakes and goes.
        let near = footprint(Pose2::new(1.4, 0.0, 0.0));
        m.step(dt, &near);
        assert!(m.woken);
        for _ in 0..300 {
            m.step(dt, &far);
        }
        // Once: it stays at the end.
        assert!((m.pose().p.y - 2.0).abs() < 1e-9, "{:?}", m.pose());
    }

    #[test]
    fn a_repeating_mover_comes_back_and_none_drives_into_pico() {
        let mut m = Mover::new(&spec(true));
        let dt = 1.0 / 30.0;
        let wake = footprint(Pose2::new(1.0, 0.0, 0.0));
        m.step(dt, &wake);
        let far = footprint(Pose2::new(5.0, 0.0, 0.0));
        for _ in 0..150 {
            m.step(dt, &far);
        }
        // 5 s at 0.5 m/s on a 2 m path: up and half way back.
        assert!((m.pose().p.y - 1.5).abs() < 0.05, "{:?}", m.pose());
        // PICO standing on the path: the mover stops short of it.
        let block = footprint(Pose2::new(0.0, 0.6, 0.0));
        for _ in 0..300 {
            m.step(dt, &block);
            assert!(!m.touches(&block));
        }
    }
}
