//! The potential field, as the seed built it: repulsion only, from every
//! conditioned LRF point inside an avoidance region around the footprint.
//! Symmetric surroundings cancel (a corridor's walls), an obstacle on one side
//! pushes PICO to the other.

use pico_ipc_types::Beam;

/// Half of PICO's depth (along x) and width (along y), m.
pub const HALF_DEPTH_M: f32 = 0.175;
/// Half of PICO's width, m.
pub const HALF_WIDTH_M: f32 = 0.205;

/// Half the footprint's diagonal, rounded up: a point farther than `d` plus
/// this from PICO's centre is farther than `d` from the footprint.
pub const HALF_DIAGONAL_M: f32 = 0.27;

/// The points that can be within `reach` of the footprint (a cheap test that
/// leaves out only points that cannot be, so that minima over the rest are
/// the same as over all).
pub fn within(beams: &[Beam], reach: f32) -> impl Iterator<Item = &Beam> + Clone {
    let r = reach.max(0.0) + HALF_DIAGONAL_M + 1e-3;
    let r2 = r * r;
    beams
        .iter()
        .filter(move |b| b.x_m * b.x_m + b.y_m * b.y_m <= r2)
}

/// Distance from the footprint rectangle (robot frame) to a point; 0 inside.
pub fn footprint_distance(x: f32, y: f32) -> f32 {
    let dx = (x.abs() - HALF_DEPTH_M).max(0.0);
    let dy = (y.abs() - HALF_WIDTH_M).max(0.0);
    dx.hypot(dy)
}

/// The unit vector from the footprint's nearest point to a point (robot
/// frame); for a point inside the footprint, from the centre.
pub fn away_from_footprint(x: f32, y: f32) -> (f32, f32) {
    let (cx, cy) = (
        x.clamp(-HALF_DEPTH_M, HALF_DEPTH_M),
        y.clamp(-HALF_WIDTH_M, HALF_WIDTH_M),
    );
    let (ux, uy) = if (x - cx).abs() + (y - cy).abs() > 1e-6 {
        (x - cx, y - cy)
    } else {
        (x, y)
    };
    let len = ux.hypot(uy).max(1e-6);
    (ux / len, uy / len)
}

/// The repulsion vector (robot frame, m/s) from the points within `region_m`
/// of the footprint: each pushes away along the line from it to the
/// footprint with weight `((R − d)/R)²` (1 at contact, 0 at the region's
/// edge); the weighted directions are averaged over the points in the region
/// and scaled by `gain`, capped at `max_mps`. Averaging makes the field a
/// balance: equal walls on both sides cancel, a nearer one wins.
pub fn repulsion(beams: &[Beam], region_m: f32, gain: f32, max_mps: f32) -> (f32, f32) {
    let (mut fx, mut fy, mut n) = (0.0f32, 0.0f32, 0u32);
    for b in within(beams, region_m) {
        let d = footprint_distance(b.x_m, b.y_m);
        if d >= region_m {
            continue;
        }
        // Away from the obstacle point (a point inside the footprint pushes
        // no way in particular).
        let (ax, ay) = if d > 0.0 {
            away_from_footprint(b.x_m, b.y_m)
        } else {
            (0.0, 0.0)
        };
        let w = ((region_m - d) / region_m).powi(2);
        fx -= ax * w;
        fy -= ay * w;
        n += 1;
    }
    if n == 0 {
        return (0.0, 0.0);
    }
    let (fx, fy) = (fx / n as f32 * gain, fy / n as f32 * gain);
    let m = fx.hypot(fy);
    if m > max_mps {
        (fx / m * max_mps, fy / m * max_mps)
    } else {
        (fx, fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// `within` leaves out only points that cannot be within reach: the
        /// nearest point it keeps is the nearest of all whenever that one is
        /// within reach.
        #[test]
        fn within_keeps_every_point_that_can_be_in_reach(
            pts in proptest::collection::vec((-3.0f32..3.0, -3.0f32..3.0), 1..200),
            reach in 0.0f32..1.0,
        ) {
            let beams: Vec<Beam> = pts
                .iter()
                .map(|&(x, y)| Beam { x_m: x, y_m: y, range_m: x.hypot(y), index: 0 })
                .collect();
            let min = |it: &mut dyn Iterator<Item = &Beam>| {
                it.map(|b| footprint_distance(b.x_m, b.y_m)).fold(f32::INFINITY, f32::min)
            };
            let all = min(&mut beams.iter());
            let kept = min(&mut within(&beams, reach));
            if all < reach {
                prop_assert_eq!(kept, all);
            } else {
                prop_assert!(kept >= reach);
            }
        }
    }

    fn wall_at_y(y: f32, x0: f32, x1: f32) -> Vec<Beam> {
        (0..=100)
            .map(|i| {
                let x = x0 + (x1 - x0) * i as f32 / 100.0;
                Beam {
                    x_m: x,
                    y_m: y,
                    range_m: x.hypot(y),
                    index: i,
                }
            })
            .collect()
    }

    #[test]
    fn a_symmetric_corridor_cancels() {
        let mut beams = wall_at_y(0.45, -1.0, 1.0);
        beams.extend(wall_at_y(-0.45, -1.0, 1.0));
        let (fx, fy) = repulsion(&beams, 0.4, 0.5, 0.3);
        assert!(fx.abs() < 1e-4 && fy.abs() < 1e-4, "{fx} {fy}");
    }

    #[test]
    fn an_off_centre_corridor_pushes_to_the_middle() {
        let mut beams = wall_at_y(0.35, -1.0, 1.0);
        beams.extend(wall_at_y(-0.6, -1.0, 1.0));
        let (_, fy) = repulsion(&beams, 0.4, 0.5, 0.3);
        assert!(
            fy < -0.01,
            "pushed to the right, away from the near left wall: {fy}"
        );
    }

    #[test]
    fn a_single_obstacle_pushes_away() {
        let beams = [Beam {
            x_m: 0.45,
            y_m: 0.0,
            range_m: 0.45,
            index: 0,
        }];
        let (fx, fy) = repulsion(&beams, 0.4, 0.5, 0.3);
        assert!(fx < 0.0 && fy.abs() < 1e-6);
        let far = [Beam {
            x_m: 2.0,
            y_m: 0.0,
            range_m: 2.0,
            index: 0,
        }];
        assert_eq!(repulsion(&far, 0.4, 0.5, 0.3), (0.0, 0.0));
    }
}
