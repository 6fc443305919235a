//! Moving things from the laser: clusters of points small enough to be a
//! person (or a box), followed from scan to scan in the odometry frame, each
//! with a constant-velocity Kalman filter.
//!
//! - **Clusters**: consecutive returns closer than [`JOIN_M`] to each other,
//!   their ranges within [`SPLIT_RANGE_M`], form one; a cluster between [`MIN_POINTS`] points and [`MAX_EXTENT_M`]
//!   across is a candidate (walls are longer). Its centre is the mean of its
//!   points pushed away from the sensor by a quarter of its extent (the laser
//!   sees the near side of a round thing). A cluster whose edge is hidden
//!   behind something nearer is left out: what is seen of it is not its
//!   shape (the shadow of a person walking past a wall is no thing), unless
//!   it bulges towards the sensor like a round thing ([`ROUND_M`]: a person
//!   seen past the corner of a box).
//! - **Association**: nearest neighbour within [`GATE_M`] of a track's
//!   predicted position and within [`SHAPE_GATE_M`] of its size, closest
//!   pairs first, each cluster and track once.
//! - **Filter**: per axis, a position-velocity Kalman filter with white
//!   acceleration noise ([`ACCEL_NOISE`]) and measurement noise
//!   ([`MEASURE_NOISE_M`]); in the odometry frame, where what stands still
//!   stands still whatever PICO does.
//! - **Moving**: a track seen [`MIN_HITS_MOVING`] times that has come
//!   [`MOVED_M`] from where it was first seen while going faster than
//!   [`MOVING_MPS`] (a box seen from a new side
//!   shifts its centre a little; it does not walk away) is a moving thing
//!   from then on, also while it stands (a person waiting); its velocity
//!   says whether it goes on.
//!   Unseen for [`FORGET_S`], a track is dropped.

use pico_ipc_types::{Beam, Header, MAX_TRACKS, Track, Tracks};
use pico_world::{Pose2, Vec2};

/// Consecutive returns closer than this belong to one cluster, m.
pub const JOIN_M: f32 = 0.12;
/// Consecutive returns whose ranges differ by more than this belong to two
/// clusters (a person standing just in front of a wall), m.
pub const SPLIT_RANGE_M: f32 = 0.08;
/// A candidate cluster has at least this many points.
pub const MIN_POINTS: usize = 3;
/// A candidate cluster is at most this far across (first to last point), m.
pub const MAX_EXTENT_M: f32 = 0.7;
/// A cluster farther than this from a track's prediction is another thing, m.
pub const GATE_M: f64 = 0.3;
/// White acceleration noise of the constant-velocity model, (m/s²)²·s.
pub const ACCEL_NOISE: f64 = 1.0;
/// Standard deviation of a cluster's centre, m.
pub const MEASURE_NOISE_M: f64 = 0.05;
/// A moving track has come this far from where it was first seen, m.
pub const MOVED_M: f64 = 0.5;
/// A moving track goes at least this fast, m/s.
pub const MOVING_MPS: f64 = 0.15;
/// A cluster whose radius differs from a track's by more than this is
/// another thing, m.
pub const SHAPE_GATE_M: f64 = 0.12;
/// A track is judged moving only once it has been seen this often.
pub const MIN_HITS_MOVING: u32 = 15;
/// A track unseen this long is dropped, s.
pub const FORGET_S: f64 = 0.5;

/// One axis of the constant-velocity filter: position, velocity and their
/// covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Axis {
    p: f64,
    v: f64,
    /// Covariance [[pp, pv], [pv, vv]].
    c: [f64; 3],
}

impl Axis {
    fn new(p: f64) -> Self {
        Self {
            p,
            v: 0.0,
            // Unknown speed: up to about a walking pace.
            c: [MEASURE_NOISE_M * MEASURE_NOISE_M, 0.0, 0.5 * 0.5],
        }
    }

    fn predict(&mut self, dt: f64) {
        let [pp, pv, vv] = self.c;
        let q = ACCEL_NOISE;
        self.p += self.v * dt;
        self.c = [
            pp + 2.0 * dt * pv + dt * dt * vv + q * dt.powi(3) / 3.0,
            pv + dt * vv + q * dt * dt / 2.0,
            vv + q * dt,
        ];
    }

    fn correct(&mut self, z: f64) {
        let [pp, pv, vv] = self.c;
        let s = pp + MEASURE_NOISE_M * MEASURE_NOISE_M;
        let (kp, kv) = (pp / s, pv / s);
        let y = z - self.p;
        self.p += kp * y;
        self.v += kv * y;
        self.c = [(1.0 - kp) * pp, (1.0 - kp) * pv, vv - kv * pv];
    }
}

/// One tracked thing, in the odometry frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tracked {
    id: u32,
    x: Axis,
    y: Axis,
    first: Vec2,
    radius: f64,
    hits: u32,
    seen_s: f64,
    /// It has been seen moving (a person, even one standing now).
    moved: bool,
}

impl Tracked {
    fn at(&self) -> Vec2 {
        Vec2::new(self.x.p, self.y.p)
    }

    fn velocity(&self) -> Vec2 {
        Vec2::new(self.x.v, self.y.v)
    }

    fn moving(&self) -> bool {
        self.hits >= MIN_HITS_MOVING
            && self.at().metric_distance(&self.first) >= MOVED_M
            && self.velocity().norm() >= MOVING_MPS
    }
}

/// A cluster: its centre (robot frame) and radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cluster {
    /// Centre in the robot frame.
    pub centre: Vec2,
    /// Half its extent, m.
    pub radius: f64,
}

/// The candidate clusters of a scan (see the module's doc).
pub fn clusters(beams: &[Beam]) -> Vec<Cluster> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=beams.len() {
        let split = i == beams.len() || {
            let (a, b) = (&beams[i - 1], &beams[i]);
            (a.x_m - b.x_m).hypot(a.y_m - b.y_m) > JOIN_M
                || (a.range_m - b.range_m).abs() > SPLIT_RANGE_M
        };
        if !split {
            continue;
        }
        let part = &beams[start..i];
        let (before, after) = (start.checked_sub(1).map(|k| &beams[k]), beams.get(i));
        start = i;
        if part.len() < MIN_POINTS {
            continue;
        }
        // Partly hidden behind something nearer, a straight piece is not a
        // thing (the shadow of a person walking past a wall is no thing); a
        // round one is (a person seen past the corner of a box).
        let hidden = |edge: &Beam, next: Option<&Beam>| {
            next.is_some_and(|n| n.range_m < edge.range_m - JOIN_M)
        };
        if (hidden(&part[0], before) || hidden(&part[part.len() - 1], after))
            && bulge(part) < ROUND_M
        {
            continue;
        }
        let (first, last) = (&part[0], &part[part.len() - 1]);
        let extent = (first.x_m - last.x_m).hypot(first.y_m - last.y_m);
        if extent > MAX_EXTENT_M {
            continue;
        }
        let n = part.len() as f64;
        let mean = part.iter().fold(Vec2::zeros(), |s, b| {
            s + Vec2::new(f64::from(b.x_m), f64::from(b.y_m))
        }) / n;
        let out_dir = mean.try_normalize(1e-9).unwrap_or_else(Vec2::zeros);
        let radius = f64::from(extent) / 2.0;
        out.push(Cluster {
            centre: mean + out_dir * (f64::from(extent) / 4.0),
            radius,
        });
    }
    out
}

/// How far the points of a cluster bulge towards the sensor from the chord
/// between its first and last point, m (a round thing's arc does; a piece
/// of wall does not).
fn bulge(part: &[Beam]) -> f32 {
    let (a, b) = (&part[0], &part[part.len() - 1]);
    let (dx, dy) = (b.x_m - a.x_m, b.y_m - a.y_m);
    let len = dx.hypot(dy);
    if len < 1e-6 {
        return 0.0;
    }
    // The chord's normal towards the sensor (the origin).
    let (mut nx, mut ny) = (-dy / len, dx / len);
    if nx * -a.x_m + ny * -a.y_m < 0.0 {
        (nx, ny) = (-nx, -ny);
    }
    part.iter()
        .map(|p| (p.x_m - a.x_m) * nx + (p.y_m - a.y_m) * ny)
        .fold(0.0, f32::max)
}

/// A partly hidden cluster that bulges this much is a round thing, m (half
/// a person of 0.2 m radius seen bulges about 3 cm; the laser's noise is
/// about 1 cm).
pub const ROUND_M: f32 = 0.02;

/// The tracker's state.
#[derive(Debug, Clone, Default)]
pub struct Tracker {
    tracks: Vec<Tracked>,
    next_id: u32,
    last_s: Option<f64>,
}

impl Tracker {
    /// Takes the scan seen from `odom` (the odometry pose of the scan's
    /// tick) at `t_s` and returns the tracks, in the robot frame of `odom`.
    pub fn update(&mut self, odom: Pose2, beams: &[Beam], t_s: f64, header: Header) -> Tracks {
        let dt = self.last_s.map_or(0.0, |l| (t_s - l).clamp(0.0, 1.0));
        self.last_s = Some(t_s);
        for t in &mut self.tracks {
            t.x.predict(dt);
            t.y.predict(dt);
        }
        let frame = odom.frame();
        let seen: Vec<(Vec2, f64)> = clusters(beams)
            .iter()
            .map(|c| (frame.to_world(c.centre), c.radius))
            .collect();
        // Closest pairs first, within the gate.
        let mut pairs: Vec<(f64, usize, usize)> = self
            .tracks
            .iter()
            .enumerate()
            .flat_map(|(ti, t)| {
                seen.iter()
                    .enumerate()
                    .filter(move |(_, c)| (c.1 - t.radius).abs() <= SHAPE_GATE_M)
                    .map(move |(ci, c)| (t.at().metric_distance(&c.0), ti, ci))
            })
            .filter(|p| p.0 < GATE_M)
            .collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut track_used, mut seen_used) =
            (vec![false; self.tracks.len()], vec![false; seen.len()]);
        for (_, ti, ci) in pairs {
            if track_used[ti] || seen_used[ci] {
                continue;
            }
            track_used[ti] = true;
            seen_used[ci] = true;
            let t = &mut self.tracks[ti];
            let (z, r) = seen[ci];
            t.x.correct(z.x);
            t.y.correct(z.y);
            t.radius = 0.8 * t.radius + 0.2 * r;
            t.hits += 1;
            t.seen_s = t_s;
            t.moved |= t.moving();
        }
        for (ci, &(z, r)) in seen.iter().enumerate() {
            if !seen_used[ci] {
                self.next_id = self.next_id.wrapping_add(1);
                self.tracks.push(Tracked {
                    id: self.next_id,
                    x: Axis::new(z.x),
                    y: Axis::new(z.y),
                    first: z,
                    radius: r,
                    hits: 1,
                    seen_s: t_s,
                    moved: false,
                });
            }
        }
        self.tracks.retain(|t| t_s - t.seen_s <= FORGET_S);
        self.sample(odom, header)
    }

    /// The tracks seen more than twice, in the robot frame of `odom`,
    /// moving ones first, then the nearest.
    fn sample(&self, odom: Pose2, header: Header) -> Tracks {
        let frame = odom.frame();
        let (s, c) = odom.yaw.sin_cos();
        let mut kept: Vec<&Tracked> = self.tracks.iter().filter(|t| t.hits >= 3).collect();
        kept.sort_by(|a, b| {
            b.moved.cmp(&a.moved).then(
                a.at()
                    .metric_distance(&odom.p)
                    .total_cmp(&b.at().metric_distance(&odom.p)),
            )
        });
        let mut out = Tracks::new(header);
        for (slot, t) in out.tracks.iter_mut().zip(kept.iter().take(MAX_TRACKS)) {
            let at = frame.to_local(t.at());
            let v = t.velocity();
            *slot = Track {
                x_m: at.x as f32,
                y_m: at.y as f32,
                vx_mps: (c * v.x + s * v.y) as f32,
                vy_mps: (-s * v.x + c * v.y) as f32,
                radius_m: t.radius as f32,
                age: t.hits,
                moving: u32::from(t.moved),
                id: t.id,
            };
        }
        out.count = kept.len().min(MAX_TRACKS) as u32;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The laser's returns from PICO at `pose` (map frame = odometry frame
    /// here): walls as segments, people as circles, 1000 beams over ±2 rad.
    fn scan(pose: Pose2, walls: &[(Vec2, Vec2)], people: &[(Vec2, f64)]) -> Vec<Beam> {
        let frame = pose.frame();
        (0..1000)
            .filter_map(|i| {
                let a = -2.0 + 4.0 * f64::from(i) / 999.0;
                let d = Vec2::new((pose.yaw + a).cos(), (pose.yaw + a).sin());
                let mut best = f64::INFINITY;
                for &(p, q) in walls {
                    let e = q - p;
                    let den = d.perp(&e);
                    if den.abs() < 1e-12 {
                        continue;
                    }
                    let w = p - pose.p;
                    let t = w.perp(&e) / den;
                    let u = w.perp(&d) / den;
                    if t > 0.0 && (0.0..=1.0).contains(&u) {
                        best = best.min(t);
                    }
                }
                for &(c, r) in people {
                    let w = pose.p - c;
                    let b = w.dot(&d);
                    let disc = b * b - (w.norm_squared() - r * r);
                    if disc >= 0.0 {
                        let t = -b - disc.sqrt();
                        if t > 0.0 {
                            best = best.min(t);
                        }
                    }
                }
                (best < 10.0).then(|| {
                    let l = frame.to_local(pose.p + d * best);
                    Beam {
                        x_m: l.x as f32,
                        y_m: l.y as f32,
                        range_m: best as f32,
                        index: i,
                    }
                })
            })
            .collect()
    }

    #[test]
    fn a_person_walking_across_is_one_moving_track_with_their_velocity_and_walls_none() {
        // A 2 m wide hallway along x; PICO stands at its west end looking
        // east; a person walks across 3 m ahead, from y = -0.8 to 0.8.
        let walls = [
            (Vec2::new(-1.0, 1.0), Vec2::new(8.0, 1.0)),
            (Vec2::new(-1.0, -1.0), Vec2::new(8.0, -1.0)),
            (Vec2::new(8.0, -1.0), Vec2::new(8.0, 1.0)),
        ];
        let pose = Pose2::new(0.0, 0.0, 0.0);
        let mut tracker = Tracker::default();
        let mut last = Tracks::new(Header::default());
        for k in 0..150 {
            let t = f64::from(k) / 30.0;
            let person = Vec2::new(3.0, -0.8 + 0.3 * t);
            if person.y > 0.7 {
                break;
            }
            last = tracker.update(
                pose,
                &scan(pose, &walls, &[(person, 0.2)]),
                t,
                Header::default(),
            );
            if k > 60 {
                let moving: Vec<&Track> = last.moving().collect();
                assert_eq!(moving.len(), 1, "tick {k}: {:?}", last.tracks());
                let m = moving[0];
                let at = Vec2::new(f64::from(m.x_m), f64::from(m.y_m));
                assert!(
                    at.metric_distance(&person) < 0.1,
                    "tick {k}: {at:?} vs {person:?}"
                );
                let v = Vec2::new(f64::from(m.vx_mps), f64::from(m.vy_mps));
                assert!(
                    v.metric_distance(&Vec2::new(0.0, 0.3)) < 0.1,
                    "tick {k}: {v:?}"
                );
            }
        }
        // Nothing but the person is ever tracked: the walls are too long.
        assert!(last.tracks().len() <= 1, "{:?}", last.tracks());
    }

    #[test]
    fn a_box_seen_while_pico_drives_past_it_is_not_moving() {
        let walls = [
            (Vec2::new(2.8, -0.6), Vec2::new(3.2, -0.6)),
            (Vec2::new(3.2, -0.6), Vec2::new(3.2, -0.2)),
            (Vec2::new(3.2, -0.2), Vec2::new(2.8, -0.2)),
            (Vec2::new(2.8, -0.2), Vec2::new(2.8, -0.6)),
        ];
        let mut tracker = Tracker::default();
        for k in 0..120 {
            let t = f64::from(k) / 30.0;
            // PICO drives east at 0.5 m/s, turning a little.
            let pose = Pose2::new(0.5 * t, 0.0, 0.1 * t.sin());
            let out = tracker.update(pose, &scan(pose, &walls, &[]), t, Header::default());
            assert_eq!(out.moving().count(), 0, "tick {k}: {:?}", out.tracks());
        }
    }

    #[test]
    fn a_person_seen_past_the_corner_of_a_nearer_box_is_tracked_and_its_shadow_on_a_wall_is_not() {
        // A 0.6 m passage between a wall (x = -0.3) and a box (x 0.3 to
        // 1.3) 0.5 m ahead; a person walks up the passage towards PICO, seen
        // past the box's corner (one edge hidden behind it).
        let walls = [
            (Vec2::new(-0.3, 0.0), Vec2::new(-0.3, -4.0)),
            (Vec2::new(0.3, -0.5), Vec2::new(1.3, -0.5)),
            (Vec2::new(0.3, -0.5), Vec2::new(0.3, -1.2)),
        ];
        let pose = Pose2::new(0.35, 0.0, -std::f64::consts::FRAC_PI_2);
        let mut tracker = Tracker::default();
        let mut tracked = 0;
        for k in 0..90 {
            let t = f64::from(k) / 30.0;
            let person = Vec2::new(0.0, -3.0 + 0.3 * t);
            let out = tracker.update(
                pose,
                &scan(pose, &walls, &[(person, 0.2)]),
                t,
                Header::default(),
            );
            if k > 45 {
                let moving: Vec<&Track> = out.moving().collect();
                assert!(moving.len() <= 1, "tick {k}: {:?}", out.tracks());
                tracked += moving.len();
            }
        }
        assert!(
            tracked >= 40,
            "the person was tracked {tracked} of 44 ticks"
        );
        // A straight piece of wall partly hidden is never a thing.
        let piece: Vec<Beam> = (0..8)
            .map(|i| {
                let y = -0.2 + 0.05 * i as f32;
                Beam {
                    x_m: 2.0,
                    y_m: y,
                    range_m: 2.0f32.hypot(y),
                    index: i + 1,
                }
            })
            .collect();
        let near = Beam {
            x_m: 1.0,
            y_m: -0.25,
            range_m: 1.0f32.hypot(0.25),
            index: 0,
        };
        let beams: Vec<Beam> = std::iter::once(near).chain(piece).collect();
        assert!(clusters(&beams).is_empty(), "{:?}", clusters(&beams));
    }
}
