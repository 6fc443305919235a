//! Keeping clear of moving things the tracker follows
//! (`perception/tracks`): how fast PICO may go along its way so that over
//! [`HORIZON_S`] it comes no nearer to one than it may, and where it steps
//! when it stands on someone's way.

use crate::follow::free_along;
use pico_ipc_types::{Beam, Track};

/// How far ahead a moving thing's motion is foreseen, s.
pub const HORIZON_S: f64 = 2.0;
/// How close PICO's centre may come to a moving thing's edge, m: half the
/// footprint's diagonal and a margin.
const MOVER_ROOM_M: f64 = 0.27 + 0.15;
/// Moving things slower than this are standing (they are in the scan and
/// the footprint stop sees them), m/s.
const STANDING_MPS: f64 = 0.08;

/// The fastest of `speed` and the shares below it at which PICO, going
/// along (ux, uy), keeps clear of every moving thing over [`HORIZON_S`]:
/// a motion that would bring PICO nearer than [`MOVER_ROOM_M`] to one (and
/// nearer than it is now) is refused. Things standing or moving away do not
/// hold PICO back.
pub fn clear_of_movers(speed: f64, (ux, uy): (f64, f64), movers: &[Track]) -> f64 {
    const SHARES: [f64; 8] = [1.0, 0.8, 0.6, 0.45, 0.3, 0.2, 0.1, 0.0];
    let moving = walking(movers);
    if moving.is_empty() {
        return speed;
    }
    SHARES
        .iter()
        .map(|f| speed * f)
        .find(|&v| keeps_clear(&moving, (ux * v, uy * v)))
        .unwrap_or(0.0)
}

/// The things of `movers` going at least [`STANDING_MPS`].
fn walking(movers: &[Track]) -> Vec<&Track> {
    movers
        .iter()
        .filter(|t| f64::from(t.vx_mps).hypot(f64::from(t.vy_mps)) >= STANDING_MPS)
        .collect()
}

/// Whether PICO moving at (vx, vy) over [`HORIZON_S`] keeps clear of every
/// thing in `moving`: never nearer than [`MOVER_ROOM_M`] to one's edge, or
/// at least not nearer than it is now.
fn keeps_clear(moving: &[&Track], (vx, vy): (f64, f64)) -> bool {
    moving.iter().all(|t| {
        let (px, py) = (f64::from(t.x_m), f64::from(t.y_m));
        let (tx, ty) = (f64::from(t.vx_mps), f64::from(t.vy_mps));
        let room = MOVER_ROOM_M + f64::from(t.radius_m);
        let now = px.hypot(py);
        (1..=10).all(|k| {
            let s = HORIZON_S * f64::from(k) / 10.0;
            let d = (px + tx * s - vx * s).hypot(py + ty * s - vy * s);
            d >= room || d >= now - 0.02
        })
    })
}

/// A person who stood still for less than this after walking towards PICO
/// is taken to be waiting for it to make way, s.
const INTENT_S: f64 = 3.0;
/// ... if they stand this close to PICO's centre, m.
const INTENT_WITHIN_M: f64 = 1.2;

/// What the movers were last seen doing while they walked: a person who
/// stops in front of PICO, having walked towards it, waits for it to make
/// way, and goes on the way they went once it has. Their walk is foreseen
/// as it was (for [`INTENT_S`]), so that PICO lets them by (it steps aside
/// when it stands on their way) instead of taking them for a thing that
/// stands. Velocities are kept in the map frame, so that PICO turning in
/// the meantime does not turn them.
#[derive(Debug, Clone, Default)]
pub struct Intents {
    /// Track id, velocity over the ground (map frame), when last walking.
    walks: Vec<(u32, (f64, f64), f64)>,
}

impl Intents {
    /// Takes in this scan's moving tracks (robot frame, PICO heading `yaw`
    /// in the map frame) at `t_s`, and returns them with the walk of each
    /// one standing near PICO that walked towards it a moment ago.
    pub fn foresee(&mut self, movers: &[Track], yaw: f64, t_s: f64) -> Vec<Track> {
        let (s, c) = yaw.sin_cos();
        self.walks
            .retain(|&(id, _, t)| t_s - t <= INTENT_S && movers.iter().any(|m| m.id == id));
        let mut out = movers.to_vec();
        for m in &mut out {
            let (vx, vy) = (f64::from(m.vx_mps), f64::from(m.vy_mps));
            if vx.hypot(vy) >= STANDING_MPS {
                let world = (c * vx - s * vy, s * vx + c * vy);
                self.walks.retain(|w| w.0 != m.id);
                self.walks.push((m.id, world, t_s));
                continue;
            }
            let (px, py) = (f64::from(m.x_m), f64::from(m.y_m));
            let Some(&(_, (wx, wy), _)) = self.walks.iter().find(|w| w.0 == m.id) else {
                continue;
            };
            let (rx, ry) = (c * wx + s * wy, -s * wx + c * wy);
            // Towards PICO: their walk would have taken them nearer.
            if px.hypot(py) <= INTENT_WITHIN_M && rx * px + ry * py < 0.0 {
                (m.vx_mps, m.vy_mps) = (rx as f32, ry as f32);
            }
        }
        out
    }
}

/// How fast PICO steps aside, fastest first, m/s.
const ASIDE_MPS: [f64; 3] = [0.3, 0.2, 0.12];
/// A way aside needs this much room before the footprint touches
/// anything, m.
const ASIDE_ROOM_M: f32 = 0.15;

/// When standing still would not keep PICO clear of someone coming towards
/// it (it stands on their way), a motion across its own way (square to it,
/// or 30° forward of square; the side away from them first) that does, with
/// room for it, and within `view_rad` of PICO's heading: the laser does not
/// look behind PICO, where another may have walked up and stopped; `None`
/// when standing is safe or nothing is.
pub fn step_aside(
    (ux, uy): (f64, f64),
    beams: &[Beam],
    movers: &[Track],
    view_rad: f64,
) -> Option<(f64, f64)> {
    let moving = walking(movers);
    if keeps_clear(&moving, (0.0, 0.0)) {
        return None;
    }
    // Away from the nearest of them first.
    let nearest = moving
        .iter()
        .min_by(|a, b| a.x_m.hypot(a.y_m).total_cmp(&b.x_m.hypot(b.y_m)))?;
    // Which side of PICO's way they are on (left positive).
    let side = f64::from(nearest.y_m) * ux - f64::from(nearest.x_m) * uy;
    let mut ways: Vec<(f64, f64)> = [90.0f64, -90.0, 60.0, -60.0]
        .iter()
        .map(|deg| {
            let (s, c) = deg.to_radians().sin_cos();
            (c * ux - s * uy, s * ux + c * uy)
        })
        .collect();
    // The side away from them first, square before slanted (a stable sort).
    ways.sort_by_key(|&(x, y)| (y * ux - x * uy) * side > 0.0);
    let ways: Vec<(f64, f64)> = ways
        .into_iter()
        .filter(|&(x, y)| {
            y.atan2(x).abs() <= view_rad && free_along(beams, x as f32, y as f32) > ASIDE_ROOM_M
        })
        .collect();
    let clear = ways.iter().find_map(|&(x, y)| {
        ASIDE_MPS
            .iter()
            .map(|v| (x * v, y * v))
            .find(|&w| keeps_clear(&moving, w))
    });
    // Too close for any way to keep clear (they stopped right in front of
    // PICO, waiting): the way that keeps farthest from them, at the top
    // step speed, if it is clearly better than standing.
    clear.or_else(|| {
        let standing = closest(&moving, (0.0, 0.0));
        ways.iter()
            .map(|&(x, y)| (x * ASIDE_MPS[0], y * ASIDE_MPS[0]))
            .map(|w| (w, closest(&moving, w)))
            .filter(|&(_, d)| d > standing + ASIDE_GAIN_M)
            .reduce(|a, b| if b.1 > a.1 { b } else { a })
            .map(|(w, _)| w)
    })
}

/// A way aside that keeps no mover clear must keep this much farther from
/// them than standing does, m.
const ASIDE_GAIN_M: f64 = 0.05;

/// The least distance, over [`HORIZON_S`], between PICO moving at
/// (vx, vy) and the edge of any of `moving`, less the room kept, m.
fn closest(moving: &[&Track], (vx, vy): (f64, f64)) -> f64 {
    moving
        .iter()
        .flat_map(|t| {
            let (px, py) = (f64::from(t.x_m), f64::from(t.y_m));
            let (tx, ty) = (f64::from(t.vx_mps), f64::from(t.vy_mps));
            let room = MOVER_ROOM_M + f64::from(t.radius_m);
            (1..=10).map(move |k| {
                let s = HORIZON_S * f64::from(k) / 10.0;
                (px + tx * s - vx * s).hypot(py + ty * s - vy * s) - room
            })
        })
        .fold(f64::INFINITY, f64::min)
}

/// Where PICO, halted, steps to make way for someone coming towards it
/// whom standing would not let by: [`step_aside`], square to the way the
/// nearest of them walks (out of their line, not ahead of them along it),
/// within `view_rad` of PICO's heading.
pub fn make_way(beams: &[Beam], movers: &[Track], view_rad: f64) -> Option<(f64, f64)> {
    let nearest = walking(movers)
        .into_iter()
        .min_by(|a, b| a.x_m.hypot(a.y_m).total_cmp(&b.x_m.hypot(b.y_m)))?;
    let (vx, vy) = (f64::from(nearest.vx_mps), f64::from(nearest.vy_mps));
    let v = vx.hypot(vy);
    // The way towards where they come from.
    step_aside((-vx / v, -vy / v), beams, movers, view_rad)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    use crate::tests::tracked_person as person;

    #[test]
    fn behind_a_person_going_the_same_way_pico_goes_at_their_pace() {
        // A person 1 m ahead walking on at 0.3 m/s: PICO may not go at 0.5
        // m/s, but it may follow at their pace.
        let ahead = [person(1.0, 0.0, 0.3, 0.0)];
        let v = clear_of_movers(0.5, (1.0, 0.0), &ahead);
        assert!((0.2..0.45).contains(&v), "{v}");
        // The same person coming towards PICO: it stops and lets them pass.
        let towards = [person(1.2, 0.0, -0.3, 0.0)];
        assert_eq!(clear_of_movers(0.5, (1.0, 0.0), &towards), 0.0);
        // Walking away sideways, or standing: no reason to slow.
        let away = [person(1.0, 0.6, 0.0, 0.3)];
        assert_eq!(clear_of_movers(0.5, (1.0, 0.0), &away), 0.5);
        let standing = [person(1.0, 0.0, 0.0, 0.0)];
        assert_eq!(clear_of_movers(0.5, (1.0, 0.0), &standing), 0.5);
        // Crossing PICO's way ahead: it waits for them to cross.
        let crossing = [person(1.0, -0.8, 0.0, 0.4)];
        assert!(clear_of_movers(0.5, (1.0, 0.0), &crossing) < 0.2);
    }

    #[test]
    fn a_person_who_stopped_in_front_of_pico_is_foreseen_walking_on() {
        let mut intents = Intents::default();
        // Walking towards PICO (heading east in the map), then stopping
        // 0.5 m in front of it: their walk is foreseen as it was.
        let walking = [person(0.9, 0.0, -0.3, 0.0)];
        assert_eq!(intents.foresee(&walking, 0.0, 0.0)[0].vx_mps, -0.3);
        let stopped = [person(0.5, 0.0, 0.0, 0.0)];
        let seen = intents.foresee(&stopped, 0.0, 1.0);
        assert!((seen[0].vx_mps + 0.3).abs() < 1e-6, "{:?}", seen[0]);
        // PICO turned a quarter left meanwhile: the walk, westwards in the
        // map, is now along PICO's +y axis... seen from the person in front.
        let seen = intents.foresee(&[person(0.0, -0.5, 0.0, 0.0)], FRAC_PI_2, 1.5);
        assert!((seen[0].vy_mps - 0.3).abs() < 1e-6, "{:?}", seen[0]);
        assert!(seen[0].vx_mps.abs() < 1e-6, "{:?}", seen[0]);
        // Standing longer than INTENT_S: they stand.
        assert_eq!(intents.foresee(&stopped, 0.0, 4.1)[0].vx_mps, 0.0);
        // One who walked away and stopped is not foreseen walking into PICO.
        let mut intents = Intents::default();
        intents.foresee(&[person(0.9, 0.0, 0.3, 0.0)], 0.0, 0.0);
        assert_eq!(
            intents.foresee(&[person(1.0, 0.0, 0.0, 0.0)], 0.0, 1.0)[0].vx_mps,
            0.0
        );
    }

    #[test]
    fn halted_on_someones_way_pico_steps_aside() {
        // Someone 0.6 m ahead coming at 0.3 m/s: PICO steps square to their way.
        let (x, y) = make_way(&[], &[person(0.5, 0.0, -0.3, 0.0)], VIEW).expect("a way aside");
        assert!(x.abs() < 1e-9 && y.abs() > 0.1, "({x}, {y})");
        // Someone passing beside, or going away: PICO stands.
        assert_eq!(make_way(&[], &[person(0.6, 0.8, -0.3, 0.0)], VIEW), None);
        assert_eq!(make_way(&[], &[person(0.6, 0.0, 0.3, 0.0)], VIEW), None);
        assert_eq!(make_way(&[], &[], VIEW), None);
    }

    /// The laser's view as drive's default configuration takes it, rad.
    const VIEW: f64 = 1.75;

    #[test]
    fn pico_makes_way_only_where_the_laser_looks() {
        // Someone walking up from PICO's left side, across its heading: the
        // way square to their walk is ahead or behind; behind, the laser
        // does not see who may stand there.
        let from_left = [person(0.0, 0.5, 0.0, -0.3)];
        let (x, _) = make_way(&[], &from_left, VIEW).expect("a way aside");
        assert!(x > 0.0, "ahead, not back: {x}");
        // With a wall close ahead too, no way is left: PICO stands.
        let wall: Vec<Beam> = (0..20)
            .map(|i| {
                let y = -0.5 + 0.05 * i as f32;
                Beam {
                    x_m: 0.3,
                    y_m: y,
                    range_m: y.hypot(0.3),
                    index: i,
                }
            })
            .collect();
        assert_eq!(make_way(&wall, &from_left, VIEW), None);
    }
}
