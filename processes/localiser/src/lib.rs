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
pub mod walls;

use pico_ipc_types::{ConditionedOdometry, LocaliserStatus, Pose};

/// Stable ids of the localiser variants, carried in [`Pose::localiser_id`].
pub mod ids {
    /// Dead reckoning.
    pub const ODOMETRY: u32 = 1;
    /// The seed's corner matching.
    pub const CORNERS: u32 = 2;
}

/// The `odometry` variant: the pose is the odometry.
pub fn odometry_pose(odo: &ConditionedOdometry, generation: u32) -> Pose {
    let yaw = odo.yaw_rad.sin().atan2(odo.yaw_rad.cos());
    let mut p = Pose::new(odo.x_m, odo.y_m, yaw, LocaliserStatus::Tracking);
    p.header = odo.header;
    p.localiser_id = ids::ODOMETRY;
    p.generation = generation;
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
            (1.0, 2.0, 3, ids::ODOMETRY)
        );
        assert_eq!(p.status(), Ok(LocaliserStatus::Tracking));
    }
}
