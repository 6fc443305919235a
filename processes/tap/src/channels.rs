//! The samples of a set as Foxglove channels, with the well-known
//! `foxglove.*` schemas a viewer (Foxglove, Lichtblick) draws without help:
//! one mapping for the MCAP export, `pico tap record OUT.mcap` and the live
//! server (`pico tap foxglove`). Every message is stamped with the robot time
//! of the sample it comes from.
//!
//! Frames: `map` (the map's), `odom` (the odometry's) and `pico` (the robot,
//! placed by the localiser's estimate: `/tf` carries map → pico and
//! map → odom).

use super::seen::{Seen, mission_line, seen};
use foxglove::messages::{
    Color, CylinderPrimitive, FrameTransform, FrameTransforms, LaserScan, LinePrimitive, Log,
    Point3, Pose as FoxPose, PoseInFrame, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    Timestamp, Vector3, line_primitive, log,
};
use foxglove::{Channel, Context, Encode};
use pico_ipc_types::*;
use pico_world::{Pose2, Scenario, Segment, Vec2};
use std::collections::BTreeMap;
use std::sync::Arc;

/// The map frame.
pub const MAP_FRAME: &str = "map";
/// The odometry frame.
pub const ODOM_FRAME: &str = "odom";
/// The robot frame.
pub const ROBOT_FRAME: &str = "pico";
/// How often (robot time) the map is sent again, so that a viewer that
/// seeks or connects late still draws it.
const MAP_EVERY_NS: u64 = 1_000_000_000;

/// Every channel, its schema and the service it comes from (`None`: from
/// the scenario).
pub const CHANNELS: &[(&str, &str, Option<&str>)] = &[
    ("/sensors/scan", "foxglove.LaserScan", Some("sensors/scan")),
    (
        "/perception/scan",
        "foxglove.LaserScan",
        Some("perception/scan"),
    ),
    (
        "/sensors/odometry",
        "foxglove.PoseInFrame",
        Some("sensors/odometry"),
    ),
    ("/sim/truth", "foxglove.PoseInFrame", Some("sim/truth")),
    ("/sim/people", "foxglove.SceneUpdate", Some("sim/truth")),
    ("/world/pose", "foxglove.PoseInFrame", Some("world/pose")),
    ("/tf", "foxglove.FrameTransforms", Some("world/pose")),
    (
        "/detection/features",
        "foxglove.SceneUpdate",
        Some("detection/features"),
    ),
    (
        "/perception/tracks",
        "foxglove.SceneUpdate",
        Some("perception/tracks"),
    ),
    ("/world/route", "foxglove.SceneUpdate", Some("world/route")),
    (
        "/drive/target",
        "foxglove.PoseInFrame",
        Some("drive/target"),
    ),
    ("/mission/log", "foxglove.Log", Some("mission/state")),
    ("/sim/referee", "foxglove.Log", Some("sim/referee")),
    (
        "/supervisor/alert",
        "foxglove.Log",
        Some("supervisor/alert"),
    ),
    ("/map", "foxglove.SceneUpdate", None),
];

/// The channels of one context, and what they have carried.
pub struct Channels {
    scan: Channel<LaserScan>,
    conditioned: Channel<LaserScan>,
    odometry: Channel<PoseInFrame>,
    truth: Channel<PoseInFrame>,
    people: Channel<SceneUpdate>,
    pose: Channel<PoseInFrame>,
    tf: Channel<FrameTransforms>,
    features: Channel<SceneUpdate>,
    tracks: Channel<SceneUpdate>,
    route: Channel<SceneUpdate>,
    target: Channel<PoseInFrame>,
    mission: Channel<Log>,
    referee: Channel<Log>,
    alert: Channel<Log>,
    map: Channel<SceneUpdate>,
    world: Option<SceneUpdate>,
    map_sent_ns: Option<u64>,
    generation: u32,
    counts: BTreeMap<String, u64>,
}

fn channel<T: Encode>(ctx: &Arc<Context>, topic: &str) -> Channel<T> {
    ctx.channel_builder(topic).build::<T>()
}

impl Channels {
    /// The channels on `ctx`; `world` (the scenario the set runs, if known)
    /// gives the map, the closed doors and the obstacles.
    pub fn new(ctx: &Arc<Context>, world: Option<&Scenario>) -> Self {
        let [scan, conditioned] = ["/sensors/scan", "/perception/scan"].map(|t| channel(ctx, t));
        Self {
            scan,
            conditioned,
            odometry: channel(ctx, "/sensors/odometry"),
            truth: channel(ctx, "/sim/truth"),
            people: channel(ctx, "/sim/people"),
            pose: channel(ctx, "/world/pose"),
            tf: channel(ctx, "/tf"),
            features: channel(ctx, "/detection/features"),
            tracks: channel(ctx, "/perception/tracks"),
            route: channel(ctx, "/world/route"),
            target: channel(ctx, "/drive/target"),
            mission: channel(ctx, "/mission/log"),
            referee: channel(ctx, "/sim/referee"),
            alert: channel(ctx, "/supervisor/alert"),
            map: channel(ctx, "/map"),
            world: world.map(world_scene),
            map_sent_ns: None,
            generation: 0,
            counts: BTreeMap::new(),
        }
    }

    /// Messages logged so far, per channel topic.
    pub fn counts(&self) -> &BTreeMap<String, u64> {
        &self.counts
    }

    /// Logs `m` on `c` at robot time `ns`, counted under the channel's topic.
    fn log<T: Encode>(counts: &mut BTreeMap<String, u64>, c: &Channel<T>, m: &T, ns: u64) {
        c.log_with_time(m, ns);
        match counts.get_mut(c.topic()) {
            Some(n) => *n += 1,
            None => {
                counts.insert(c.topic().to_owned(), 1);
            }
        }
    }

    /// Logs what one sample of `service` shows, at its robot time.
    pub fn take(&mut self, service: &str, bytes: &[u8]) {
        let Some(seen) = seen(service, bytes) else {
            return;
        };
        let ns = seen.header().stamp_ns;
        let at = Some(stamp(ns));
        self.map_if_due(ns);
        let n = &mut self.counts;
        match seen {
            Seen::Scan(s) => Self::log(n, &self.scan, &raw_scan(&s), ns),
            Seen::Conditioned(c) => Self::log(n, &self.conditioned, &conditioned_scan(&c), ns),
            Seen::Odometry(o) => {
                let m = pose_in(ODOM_FRAME, at, Pose2::new(o.x_m, o.y_m, o.yaw_rad));
                Self::log(n, &self.odometry, &m, ns)
            }
            Seen::Truth(t) => {
                let m = pose_in(MAP_FRAME, at, Pose2::new(t.x_m, t.y_m, t.yaw_rad));
                Self::log(n, &self.truth, &m, ns);
                Self::log(n, &self.people, &people(&t, at), ns);
            }
            Seen::Pose(p) => {
                let est = Pose2::new(p.x_m, p.y_m, p.yaw_rad);
                Self::log(n, &self.pose, &pose_in(MAP_FRAME, at, est), ns);
                // Only the newest localiser generation places the robot.
                if p.generation < self.generation {
                    return;
                }
                self.generation = p.generation;
                let odom = Pose2::new(p.odom_x_m, p.odom_y_m, p.odom_yaw_rad);
                let tf = FrameTransforms {
                    transforms: vec![
                        transform(MAP_FRAME, ROBOT_FRAME, at, est),
                        transform(MAP_FRAME, ODOM_FRAME, at, est * odom.inverse()),
                    ],
                };
                Self::log(n, &self.tf, &tf, ns)
            }
            Seen::Features(f) => Self::log(n, &self.features, &features(&f, at), ns),
            Seen::Tracks(t) => Self::log(n, &self.tracks, &tracks(&t, at), ns),
            Seen::Route(r) => Self::log(n, &self.route, &route(&r, at), ns),
            Seen::Target(t) => {
                let m = pose_in(MAP_FRAME, at, Pose2::new(t.x_m, t.y_m, t.yaw_rad));
                Self::log(n, &self.target, &m, ns)
            }
            Seen::Mission(m) => {
                let line = text_log(at, log::Level::Info, "mission", &mission_line(&m));
                Self::log(n, &self.mission, &line, ns)
            }
            Seen::Referee(r) => {
                let level = match r.kind() {
                    Ok(RefereeKind::Bump | RefereeKind::StandstillViolation) => log::Level::Error,
                    _ => log::Level::Info,
                };
                let line = text_log(at, level, "referee", r.text.as_str());
                Self::log(n, &self.referee, &line, ns)
            }
            Seen::Alert(a) => {
                let line = text_log(at, log::Level::Warning, "supervisor", a.text.as_str());
                Self::log(n, &self.alert, &line, ns)
            }
        }
    }

    fn map_if_due(&mut self, ns: u64) {
        let Some(world) = &self.world else {
            return;
        };
        if self
            .map_sent_ns
            .is_some_and(|t| ns < t.saturating_add(MAP_EVERY_NS))
        {
            return;
        }
        self.map_sent_ns = Some(ns);
        let mut m = world.clone();
        for e in &mut m.entities {
            e.timestamp = Some(stamp(ns));
        }
        Self::log(&mut self.counts, &self.map, &m, ns);
    }
}

fn text_log(at: Option<Timestamp>, level: log::Level, name: &str, text: &str) -> Log {
    Log {
        timestamp: at,
        level: level as i32,
        message: text.to_owned(),
        name: name.to_owned(),
        ..Default::default()
    }
}

/// A robot time in ns as a Foxglove timestamp.
pub fn stamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn foxpose(p: Pose2) -> FoxPose {
    let (s, c) = (0.5 * p.yaw).sin_cos();
    FoxPose {
        position: Some(Vector3 {
            x: p.p.x,
            y: p.p.y,
            z: 0.0,
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }),
    }
}

fn pose_in(frame: &str, at: Option<Timestamp>, p: Pose2) -> PoseInFrame {
    PoseInFrame {
        timestamp: at,
        frame_id: frame.into(),
        pose: Some(foxpose(p)),
    }
}

fn transform(parent: &str, child: &str, at: Option<Timestamp>, p: Pose2) -> FrameTransform {
    let pose = foxpose(p);
    FrameTransform {
        timestamp: at,
        parent_frame_id: parent.into(),
        child_frame_id: child.into(),
        translation: pose.position,
        rotation: pose.orientation,
    }
}

/// A scan in the robot frame: `ranges` at `angle_min + k · increment`.
fn laser(stamp_ns: u64, angle_min: f32, increment: f32, ranges: Vec<f64>) -> LaserScan {
    let span = increment as f64 * ranges.len().saturating_sub(1) as f64;
    LaserScan {
        timestamp: Some(stamp(stamp_ns)),
        frame_id: ROBOT_FRAME.into(),
        pose: Some(foxpose(Pose2::default())),
        start_angle: angle_min as f64,
        end_angle: angle_min as f64 + span,
        ranges,
        intensities: Vec::new(),
    }
}

fn raw_scan(s: &RawScan) -> LaserScan {
    let n = (s.count as usize).min(SCAN_BEAMS);
    let ranges = s.ranges_m[..n].iter().map(|&r| r as f64).collect();
    laser(
        s.header.stamp_ns,
        s.angle_min_rad,
        s.angle_increment_rad,
        ranges,
    )
}

/// The conditioned scan on the raw scan's beams, NaN where a beam was
/// filtered out.
fn conditioned_scan(c: &ConditionedScan) -> LaserScan {
    let kept = (c.count as usize).min(SCAN_BEAMS);
    let n = (kept + c.filtered as usize).min(SCAN_BEAMS);
    let mut ranges = vec![f64::NAN; n];
    for b in &c.beams[..kept] {
        if let Some(r) = ranges.get_mut(b.index as usize) {
            *r = b.range_m as f64;
        }
    }
    laser(
        c.header.stamp_ns,
        c.angle_min_rad,
        c.angle_increment_rad,
        ranges,
    )
}

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}
const WALL: Color = rgba(0.85, 0.85, 0.85, 1.0);
const CABINET: Color = rgba(0.3, 0.6, 1.0, 1.0);
const OPEN_DOOR: Color = rgba(0.4, 0.8, 0.4, 0.8);
const CLOSED_DOOR: Color = rgba(1.0, 0.3, 0.2, 1.0);
const OBSTACLE: Color = rgba(1.0, 0.6, 0.1, 1.0);
const START: Color = rgba(0.6, 0.6, 0.6, 0.6);
const DETECTED: Color = rgba(1.0, 0.9, 0.1, 1.0);
const GAP: Color = rgba(0.2, 1.0, 1.0, 1.0);
const ROUTE: Color = rgba(0.8, 0.3, 1.0, 1.0);
const PERSON: Color = rgba(1.0, 0.4, 0.7, 0.9);
const TRACK: Color = rgba(0.6, 0.6, 0.6, 0.6);

fn point(v: Vec2) -> Point3 {
    Point3 {
        x: v.x,
        y: v.y,
        z: 0.0,
    }
}

fn lines(
    kind: line_primitive::Type,
    points: Vec<Point3>,
    color: Color,
    thickness: f64,
) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: Some(foxpose(Pose2::default())),
        thickness,
        scale_invariant: false,
        points,
        color: Some(color),
        ..Default::default()
    }
}

fn segments(
    segs: impl IntoIterator<Item = Segment>,
    color: Color,
    thickness: f64,
) -> LinePrimitive {
    let points = segs
        .into_iter()
        .flat_map(|s| [point(s.a), point(s.b)])
        .collect();
    lines(line_primitive::Type::LineList, points, color, thickness)
}

fn entity(id: &str, frame: &str, at: Option<Timestamp>) -> SceneEntity {
    SceneEntity {
        timestamp: at,
        frame_id: frame.into(),
        id: id.into(),
        ..Default::default()
    }
}

/// The map's walls, cabinets, doors (closed ones red), obstacles and start
/// area, in the map frame.
fn world_scene(s: &Scenario) -> SceneUpdate {
    let m = &s.map;
    let mut walls = entity("walls", MAP_FRAME, None);
    walls
        .lines
        .push(segments(m.walls.iter().copied(), WALL, 0.05));
    let mut cabinets = entity("cabinets", MAP_FRAME, None);
    cabinets.lines.push(segments(
        m.cabinets.iter().flat_map(|c| c.sides),
        CABINET,
        0.04,
    ));
    let mut doors = entity("doors", MAP_FRAME, None);
    let (closed, open): (Vec<_>, Vec<_>) = m
        .doors
        .iter()
        .enumerate()
        .partition(|(i, _)| s.closed_doors.contains(i));
    doors
        .lines
        .push(segments(open.into_iter().map(|(_, d)| *d), OPEN_DOOR, 0.03));
    doors.lines.push(segments(
        closed.into_iter().map(|(_, d)| *d),
        CLOSED_DOOR,
        0.06,
    ));
    let mut obstacles = entity("obstacles", MAP_FRAME, None);
    for o in &s.obstacles {
        let pts = o.polygon.iter().map(|&p| point(p)).collect();
        obstacles
            .lines
            .push(lines(line_primitive::Type::LineLoop, pts, OBSTACLE, 0.04));
    }
    let mut start = entity("start-area", MAP_FRAME, None);
    if !m.start_area.is_empty() {
        let pts = m.start_area.iter().map(|&p| point(p)).collect();
        start
            .lines
            .push(lines(line_primitive::Type::LineLoop, pts, START, 0.02));
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![walls, cabinets, doors, obstacles, start],
    }
}

fn people(t: &SimTruth, at: Option<Timestamp>) -> SceneUpdate {
    let mut e = entity("people", MAP_FRAME, at);
    for p in &t.people[..(t.people_count as usize).min(MAX_PEOPLE)] {
        e.cylinders.push(CylinderPrimitive {
            pose: Some(foxpose(Pose2::new(p[0] as f64, p[1] as f64, 0.0))),
            size: Some(Vector3 {
                x: 0.4,
                y: 0.4,
                z: 1.7,
            }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(PERSON),
        });
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

/// The tracked things as cylinders in the robot frame: the moving ones in
/// the people's colour, the others grey.
fn tracks(t: &Tracks, at: Option<Timestamp>) -> SceneUpdate {
    let mut e = entity("tracks", ROBOT_FRAME, at);
    for k in t.tracks() {
        let d = f64::from(k.radius_m.max(0.05)) * 2.0;
        e.cylinders.push(CylinderPrimitive {
            pose: Some(foxpose(Pose2::new(f64::from(k.x_m), f64::from(k.y_m), 0.0))),
            size: Some(Vector3 { x: d, y: d, z: 0.3 }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(if k.moving != 0 { PERSON } else { TRACK }),
        });
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

fn features(f: &Features, at: Option<Timestamp>) -> SceneUpdate {
    let seg = |x0: f32, y0: f32, x1: f32, y1: f32| {
        Segment::new(
            Vec2::new(x0 as f64, y0 as f64),
            Vec2::new(x1 as f64, y1 as f64),
        )
    };
    let mut e = entity("features", ROBOT_FRAME, at);
    let walls = &f.segments[..(f.segment_count as usize).min(MAX_SEGMENTS)];
    e.lines.push(segments(
        walls.iter().map(|s| seg(s.x0_m, s.y0_m, s.x1_m, s.y1_m)),
        DETECTED,
        0.03,
    ));
    let gaps = &f.gaps[..(f.gap_count as usize).min(MAX_GAPS)];
    e.lines.push(segments(
        gaps.iter().map(|g| seg(g.x0_m, g.y0_m, g.x1_m, g.y1_m)),
        GAP,
        0.02,
    ));
    for c in &f.corners[..(f.corner_count as usize).min(MAX_CORNERS)] {
        e.spheres.push(SpherePrimitive {
            pose: Some(foxpose(Pose2::new(c.x_m as f64, c.y_m as f64, 0.0))),
            size: Some(Vector3 {
                x: 0.08,
                y: 0.08,
                z: 0.08,
            }),
            color: Some(DETECTED),
        });
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

fn route(r: &Route, at: Option<Timestamp>) -> SceneUpdate {
    let mut e = entity("route", MAP_FRAME, at);
    let pts = r.points[..(r.count as usize).min(MAX_ROUTE_POINTS)]
        .iter()
        .map(|p| point(Vec2::new(p.x_m as f64, p.y_m as f64)))
        .collect();
    e.lines
        .push(lines(line_primitive::Type::LineStrip, pts, ROUTE, 0.03));
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_channels_made_are_the_ones_listed_with_their_schemas() {
        let ctx = Context::new();
        let _channels = Channels::new(&ctx, None);
        for (topic, schema, _) in CHANNELS {
            let ch = ctx
                .get_channel_by_topic(topic)
                .unwrap_or_else(|| panic!("no channel {topic}"));
            assert_eq!(
                ch.schema().map(|s| s.name.as_str()),
                Some(*schema),
                "{topic}"
            );
        }
    }

    #[test]
    fn a_conditioned_scan_lies_on_the_raw_beams_with_nan_where_one_was_filtered() {
        let mut c = ConditionedScan::new(Header::default());
        c.angle_min_rad = -1.0;
        c.angle_increment_rad = 0.5;
        for (index, r) in [(0u32, 1.0f32), (2, 2.0), (4, 3.0)] {
            c.push(Beam {
                x_m: r,
                y_m: 0.0,
                range_m: r,
                index,
            });
        }
        c.filtered = 2;
        let l = conditioned_scan(&c);
        assert_eq!(l.ranges.len(), 5);
        assert_eq!((l.ranges[0], l.ranges[2], l.ranges[4]), (1.0, 2.0, 3.0));
        assert!(l.ranges[1].is_nan() && l.ranges[3].is_nan());
        assert_eq!((l.start_angle, l.end_angle), (-1.0, 1.0));
    }
}
