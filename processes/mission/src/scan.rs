//! Reading distances off the conditioned scan in given directions.

use pico_ipc_types::ConditionedScan;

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
    scan.beams()
        .iter()
        .map(|b| (b.x_m * ux + b.y_m * uy, (b.y_m * ux - b.x_m * uy).abs()))
        .filter(|&(along, across)| along > from_m && along < reach && across < half_width_m)
        .min_by(|a, b| a.0.total_cmp(&b.0))
}
