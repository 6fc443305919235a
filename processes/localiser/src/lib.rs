//! Localisers publish where PICO is (`world/pose`), with their variant id, a
//! hot-swap generation and a status.
//!
//! Variant `odometry`: dead reckoning from the conditioned odometry, in the
//! odometry frame (the start pose is the origin). It is what the escape room
//! needs — there is no map to localise against — and a baseline for the map
//! localisers of the hospital.
//!
//! Variant `corners` ([`corners`]): the seed's position estimation on a known
//! map — corner matching, the orientation sweep of lowest error variance and
//! odometry between corrections.

pub mod corners;
pub mod io;
pub mod particles;
pub mod seed;
pub mod walls;

use pico_ipc_types::{
    ConditionedOdometry, ConditionedScan, Features, LocaliserStatus, LocaliserVariant, Pose,
};
use pico_world::{Pose2, Vec2};

/// What a map localiser knows of where PICO is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The pose, map frame.
    pub pose: Pose2,
    /// How far it is to be trusted.
    pub status: LocaliserStatus,
    /// One-sigma position uncertainty, m.
    pub xy_std_m: f64,
    /// One-sigma heading uncertainty, rad.
    pub yaw_std_rad: f64,
}

/// A localiser on a known map, as the process loop drives it: odometry and
/// one scan's features and points per tick.
pub trait MapLocaliser {
    /// The variant.
    fn variant(&self) -> LocaliserVariant;
    /// Carries the estimate by the odometry pose (in its own frame).
    fn odometry(&mut self, odometry: Pose2);
    /// Corrects the estimate with one scan: its features and its points.
    fn observe(&mut self, features: &Features, scan: &ConditionedScan);
    /// Re-seeds the estimate: a known heading tracks at once.
    fn reset(&mut self, p: Vec2, yaw: Option<f64>);
    /// Takes `odometry` as the odometry pose the estimate stands at now (a
    /// seed from another localiser's pose): the next odometry moves it on.
    fn odometry_origin(&mut self, odometry: Pose2);
    /// Starts tracking from `pose` (a pose another localiser tracked), which
    /// held at the odometry pose `odometry` if that is known: the next
    /// odometry carries it on from there.
    fn seed(&mut self, pose: Pose2, odometry: Option<Pose2>) {
        self.reset(pose.p, Some(pose.yaw));
        if let Some(o) = odometry {
            self.odometry_origin(o);
        }
    }
    /// The estimate, its status and its one-sigma uncertainties.
    fn estimate(&self) -> Estimate;
}

impl MapLocaliser for corners::CornersLocaliser {
    fn variant(&self) -> LocaliserVariant {
        LocaliserVariant::Corners
    }
    fn odometry(&mut self, odometry: Pose2) {
        corners::CornersLocaliser::odometry(self, odometry);
    }
    fn observe(&mut self, features: &Features, scan: &ConditionedScan) {
        let f64v = |x: f32, y: f32| Vec2::new(f64::from(x), f64::from(y));
        let seen: Vec<Vec2> = features
            .corners()
            .iter()
            .map(|c| f64v(c.x_m, c.y_m))
            .collect();
        let walls: Vec<(Vec2, Vec2)> = features
            .segments()
            .iter()
            .map(|s| (f64v(s.x0_m, s.y0_m), f64v(s.x1_m, s.y1_m)))
            .collect();
        let beams: Vec<Vec2> = scan.beams().iter().map(|b| f64v(b.x_m, b.y_m)).collect();
        self.update(corners::Seen {
            corners: &seen,
            walls: &walls,
            beams: &beams,
        });
    }
    fn reset(&mut self, p: Vec2, yaw: Option<f64>) {
        corners::CornersLocaliser::reset(self, p, yaw);
    }
    fn odometry_origin(&mut self, odometry: Pose2) {
        self.set_odometry_origin(odometry);
    }
    fn estimate(&self) -> Estimate {
        let (pose, status) = self.pose();
        Estimate {
            pose,
            status,
            xy_std_m: self.xy_std_m(),
            yaw_std_rad: self.yaw_std_rad(),
        }
    }
}

impl MapLocaliser for particles::ParticlesLocaliser {
    fn variant(&self) -> LocaliserVariant {
        LocaliserVariant::Particles
    }
    fn odometry(&mut self, odometry: Pose2) {
        particles::ParticlesLocaliser::odometry(self, odometry);
    }
    fn observe(&mut self, _features: &Features, scan: &ConditionedScan) {
        let points: Vec<Vec2> = scan
            .beams()
            .iter()
            .map(|b| Vec2::new(f64::from(b.x_m), f64::from(b.y_m)))
            .collect();
        self.scan(&points);
    }
    fn reset(&mut self, p: Vec2, yaw: Option<f64>) {
        particles::ParticlesLocaliser::reset(self, p, yaw);
    }
    fn odometry_origin(&mut self, odometry: Pose2) {
        self.set_odometry_origin(odometry);
    }
    fn estimate(&self) -> Estimate {
        let (pose, status) = self.pose();
        let (xy_std_m, yaw_std_rad) = self.spread();
        Estimate {
            pose,
            status,
            xy_std_m,
            yaw_std_rad,
        }
    }
}

/// The `odometry` variant: the pose is the odometry.
pub fn odometry_pose(odo: &ConditionedOdometry, generation: u32) -> Pose {
    let yaw = odo.yaw_rad.sin().atan2(odo.yaw_rad.cos());
    let mut p = Pose::new(odo.x_m, odo.y_m, yaw, LocaliserStatus::Tracking);
    p.header = odo.header;
    p.localiser_id = LocaliserVariant::Odometry.id();
    p.generation = generation;
    (p.odom_x_m, p.odom_y_m, p.odom_yaw_rad) = (odo.x_m, odo.y_m, odo.yaw_rad);
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_odometry_pose_wraps_the_unwrapped_heading() {
        let odo = ConditionedOdometry {
            x_m: 1.0,
            y_m: 2.0,
            yaw_rad: 7.0,
            ..Default::default()
        };
        let p = odometry_pose(&odo, 3);
        assert!((p.yaw_rad - (7.0 - std::f64::consts::TAU)).abs() < 1e-12);
        assert_eq!(
            (p.x_m, p.y_m, p.generation, p.localiser_id),
            (1.0, 2.0, 3, LocaliserVariant::Odometry.id())
        );
        assert_eq!(p.status(), Ok(LocaliserStatus::Tracking));
    }
}
