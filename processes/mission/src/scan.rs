//! Reading distances off the conditioned scan in given directions.

use pico_ipc_types::{Beam, ConditionedScan};

/// The shortest range seen within `half` rad of `angle` (robot frame), or
/// `f32::INFINITY` when nothing returns there.
pub fn range_towards(scan: &ConditionedScan, angle: f32, half: f32) -> f32 {
    scan.beams()
        .iter()
        .filter(|b| {
            let a = scan.angle_min_rad + b.index as f32 * scan.angle_increment_rad;
            (a - angle).abs() <= half
        })
        .map(|b| b.range_m)
        .fold(f32::INFINITY, f32::min)
}

/// The room beside PICO: from its footprint's sides to the nearest point
/// seen beside them (level with the footprint), at most `within` (m).
pub fn room_beside(scan: &ConditionedScan, within: f32) -> f32 {
    let (hx, hy) = (
        (pico_world::FOOTPRINT_DEPTH_M / 2.0) as f32,
        (pico_world::FOOTPRINT_WIDTH_M / 2.0) as f32,
    );
    scan.beams()
        .iter()
        .filter(|b| b.x_m.abs() <= hx)
        .map(|b| (b.y_m.abs() - hy).max(0.0))
        .fold(within, f32::min)
}

/// How far ahead the laser sees something straight in front: the median
/// forward distance of the points ahead within `half_width` of PICO's axis,
/// or `None` when fewer than three are.
pub fn range_ahead(scan: &ConditionedScan, half_width: f32) -> Option<f32> {
    let mut ahead: Vec<f32> = scan
        .beams()
        .iter()
        .filter(|b| b.x_m > 0.0 && b.y_m.abs() <= half_width)
        .map(|b| b.x_m)
        .collect();
    if ahead.len() < 3 {
        return None;
    }
    let mid = ahead.len() / 2;
    Some(*ahead.select_nth_unstable_by(mid, f32::total_cmp).1)
}

/// The point seen along the beam nearest `angle` (robot frame).
pub fn point_towards(scan: &ConditionedScan, angle: f32) -> Option<(f32, f32)> {
    scan.beams()
        .iter()
        .min_by(|a, b| {
            let da = (scan.angle_min_rad + a.index as f32 * scan.angle_increment_rad - angle).abs();
            let db = (scan.angle_min_rad + b.index as f32 * scan.angle_increment_rad - angle).abs();
            da.total_cmp(&db)
        })
        .filter(|b| {
            (scan.angle_min_rad + b.index as f32 * scan.angle_increment_rad - angle).abs() < 0.05
        })
        .map(|b| (b.x_m, b.y_m))
}

/// The nearest thing seen on the straight way to the robot-frame point
/// (`gx`, `gy`), as (distance ahead, distance off the line): a point farther
/// ahead than `from_m` and nearer than both the goal and `look_m`, within
/// `half_width_m` of the line.
pub fn obstructed(
    scan: &ConditionedScan,
    goal: (f32, f32),
    from_m: f32,
    look_m: f32,
    half_width_m: f32,
) -> Option<(f32, f32)> {
    obstructed_among(scan.beams().iter(), goal, from_m, look_m, half_width_m)
}

/// [`obstructed`] among some of a scan's points.
pub fn obstructed_among<'a>(
    beams: impl Iterator<Item = &'a Beam>,
    (gx, gy): (f32, f32),
    from_m: f32,
    look_m: f32,
    half_width_m: f32,
) -> Option<(f32, f32)> {
    let dist = gx.hypot(gy);
    if dist < 1e-3 {
        return None;
    }
    let (ux, uy) = (gx / dist, gy / dist);
    let reach = look_m.min(dist - 0.05);
    beams
        .map(|b| (b.x_m * ux + b.y_m * uy, (b.y_m * ux - b.x_m * uy).abs()))
        .filter(|&(along, across)| along > from_m && along < reach && across < half_width_m)
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// The bearing (robot frame, rad) of the most open of 20 sectors over the
/// LRF's ±2 rad: the one whose nearest return is farthest, a sector without
/// returns being open; among equals the one nearest straight ahead.
pub fn most_open_bearing(scan: &ConditionedScan) -> f64 {
    const SECTORS: usize = 20;
    const HALF_FOV: f64 = 2.0;
    let mut nearest = [f32::INFINITY; SECTORS];
    for b in scan.beams() {
        let a = f64::from(b.y_m).atan2(f64::from(b.x_m));
        let k = ((a + HALF_FOV) / (2.0 * HALF_FOV) * SECTORS as f64).floor();
        if (0.0..SECTORS as f64).contains(&k) {
            nearest[k as usize] = nearest[k as usize].min(b.range_m);
        }
    }
    (0..SECTORS)
        .map(|k| {
            (
                k,
                -HALF_FOV + (k as f64 + 0.5) * 2.0 * HALF_FOV / SECTORS as f64,
            )
        })
        .max_by(|a, b| {
            nearest[a.0]
                .total_cmp(&nearest[b.0])
                .then(b.1.abs().total_cmp(&a.1.abs()))
        })
        .map_or(0.0, |(_, angle)| angle)
}

#[cfg(test)]
mod tests {
    use super::*;
    use pico_ipc_types::{Beam, Header};

    /// Returns at `range(bearing)` every 0.01 rad over ±2 rad.
    fn scan(range: impl Fn(f32) -> Option<f32>) -> Box<ConditionedScan> {
        let mut s = Box::new(ConditionedScan::new(Header::default()));
        for k in 0..400u32 {
            let a = -2.0 + k as f32 * 0.01;
            if let Some(r) = range(a) {
                s.push(Beam {
                    x_m: r * a.cos(),
                    y_m: r * a.sin(),
                    range_m: r,
                    index: k,
                });
            }
        }
        s
    }

    #[test]
    fn the_most_open_bearing_is_the_sector_whose_nearest_return_is_farthest() {
        // A wall at 0.5 m all round but for 2 m at 1.0-1.2 rad (to the left).
        let s = scan(|a| Some(if (1.0..1.2).contains(&a) { 2.0 } else { 0.5 }));
        assert!(
            (most_open_bearing(&s) - 1.1).abs() < 1e-9,
            "{}",
            most_open_bearing(&s)
        );
        // A sector without returns is the most open.
        let s = scan(|a| (!(-1.6..-1.4).contains(&a)).then_some(3.0));
        assert!((most_open_bearing(&s) + 1.5).abs() < 1e-9);
        // All alike: straight ahead (the two sectors beside 0, the right one first).
        let s = scan(|_| Some(1.0));
        assert!(most_open_bearing(&s).abs() <= 0.1 + 1e-9);
    }
}
