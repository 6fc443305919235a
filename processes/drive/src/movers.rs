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

/// How fast PICO steps aside, fastest first, m/s.
const ASIDE_MPS: [f64; 3] = [0.3, 0.2, 0.12];
/// A way aside needs this much room before the footprint touches
/// anything, m.
const ASIDE_ROOM_M: f32 = 0.15;

/// When standing still would not keep PICO clear of someone coming towards
/// it (it stands on their way), a motion across its own way (square to it,
/// or 30° forward of square; the side away from them first) that does, with
/// room for it; `None` when standing is safe or nothing is.
pub fn step_aside((ux, uy): (f64, f64), beams: &[Beam], movers: &[Track]) -> Option<(f64, f64)> {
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
    ways.into_iter()
        .filter(|&(x, y)| free_along(beams, x as f32, y as f32) > ASIDE_ROOM_M)
        .find_map(|(x, y)| {
            ASIDE_MPS
                .iter()
                .map(|v| (x * v, y * v))
                .find(|&w| keeps_clear(&moving, w))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn person(x: f32, y: f32, vx: f32, vy: f32) -> Track {
        Track {
            x_m: x,
            y_m: y,
            vx_mps: vx,
            vy_mps: vy,
            radius_m: 0.2,
            age: 30,
            moving: 1,
            id: 1,
        }
    }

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
}
