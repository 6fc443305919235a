//! Unit tests of the corners localiser's Lost rule, on the 2019 map's own
//! corners (no simulator).
#![allow(clippy::unwrap_used)]

use super::*;
use std::path::Path;

fn map() -> Map {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps/hospital-2019.json");
    Map::load(&path).unwrap()
}

/// The map's corners within range, in the frame of `truth`.
fn seen_from(corners: &[Vec2], truth: Pose2) -> Vec<Vec2> {
    corners
        .iter()
        .map(|&c| truth.to_local(c))
        .filter(|c| c.norm() < 4.0)
        .collect()
}

#[test]
fn rejected_fixes_while_standing_still_never_make_it_lost_but_on_the_move_they_do() {
    // The estimate 0.22 m off the truth: every scan gives a fix just beyond
    // the 0.2 m a correction may jump, so every scan is rejected.
    let map = map();
    let corners = map_corners(&map);
    let mut loc = CornersLocaliser::new(CornersConfig::default(), &map, Vec2::new(5.0, 2.5));
    let mut truth = Pose2::new(5.0, 2.5, 0.3);
    loc.reset(Vec2::new(5.0, 2.72), Some(0.3));
    let mut odometry = Pose2::new(0.0, 0.0, 0.0);
    loc.set_odometry_origin(odometry);
    for scan in 0..300 {
        loc.odometry(odometry);
        let seen = seen_from(&corners, truth);
        let u = loc.update(Seen {
            corners: &seen,
            ..Seen::default()
        });
        assert!(matches!(u, Update::Rejected(_)), "scan {scan}: {u:?}");
        assert_eq!(loc.pose().1, LocaliserStatus::Tracking, "scan {scan}");
    }
    // The same on the move, 1 cm a scan: Lost after `lost-after` scans.
    let step = Pose2::new(0.01, 0.0, 0.0);
    let mut lost_at = None;
    for scan in 0..300 {
        odometry = odometry * step;
        truth = truth * step;
        loc.odometry(odometry);
        let seen = seen_from(&corners, truth);
        loc.update(Seen {
            corners: &seen,
            ..Seen::default()
        });
        if loc.pose().1 == LocaliserStatus::Lost {
            lost_at = Some(scan);
            break;
        }
    }
    let lost_after = CornersConfig::default().lost_after as usize;
    assert_eq!(lost_at, Some(lost_after - 1));
}
