//! The robot's belief about the world: pose, route, goals.

use crate::{Header, Invalid, Validate, clamp, count_fits, finite, impl_header, wire_enum};
use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// Capacity of [`Route::points`].
pub const MAX_ROUTE_POINTS: usize = 64;
/// Capacity of [`MissionGoal::blocked`].
pub const MAX_BLOCKED: usize = 32;

wire_enum! {
    /// What a localiser knows of its pose.
    LocaliserStatus {
        /// Still converging; the pose is not to be trusted yet.
        Initialising = 0,
        /// The pose is tracked.
        Tracking = 1,
        /// The pose is lost; consumers must not drive on it.
        Lost = 2,
    }
}

/// The robot's pose in the map frame (`world/pose`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Pose")]
pub struct Pose {
    /// Common header.
    pub header: Header,
    /// x in the map frame.
    pub x_m: f64,
    /// y in the map frame.
    pub y_m: f64,
    /// Heading in the map frame, wrapped to (-π, π].
    pub yaw_rad: f64,
    /// One-sigma position uncertainty.
    pub xy_std_m: f32,
    /// One-sigma heading uncertainty.
    pub yaw_std_rad: f32,
    /// Which localiser variant published this ([`LocaliserVariant::id`]).
    pub localiser_id: u32,
    /// Hot-swap generation; consumers follow the newest live generation.
    pub generation: u32,
    /// A raw [`LocaliserStatus`]; read it with [`Pose::status`].
    pub status_raw: u32,
    _pad: u32,
    /// The odometry pose (odometry frame) this estimate was carried to: a
    /// localiser seeded from this pose carries it on by the odometry since.
    pub odom_x_m: f64,
    /// See `odom_x_m`.
    pub odom_y_m: f64,
    /// See `odom_x_m`.
    pub odom_yaw_rad: f64,
}

const _: () = assert!(core::mem::size_of::<Pose>() == 104);

impl Pose {
    /// A pose with the given values; the harness stamps the header.
    pub fn new(x_m: f64, y_m: f64, yaw_rad: f64, status: LocaliserStatus) -> Self {
        Self {
            x_m,
            y_m,
            yaw_rad,
            status_raw: status.raw(),
            ..Default::default()
        }
    }

    /// The localiser's status, or `BadEnum`.
    pub fn status(&self) -> Result<LocaliserStatus, Invalid> {
        LocaliserStatus::from_raw(self.status_raw).ok_or(Invalid::BadEnum("pose status"))
    }
}

impl Validate for Pose {
    fn validate(&self) -> Result<(), Invalid> {
        finite(
            "pose",
            &[
                self.x_m,
                self.y_m,
                self.yaw_rad,
                self.xy_std_m as f64,
                self.yaw_std_rad as f64,
            ],
        )?;
        self.status().map(|_| ())
    }
    impl_header!();
}

/// A generation's pose stream is dead when another generation's pose is
/// this many ticks newer than its last.
pub const GENERATION_STALE_TICKS: u64 = 3;

/// Which localiser generation a pose consumer follows: during a hot swap two
/// localisers publish `world/pose`; consumers follow the newest generation
/// once it tracks within [`GENERATION_STALE_TICKS`] of the newest pose seen,
/// and fall back to an older one whose poses keep coming if
/// the newest goes silent (a replacement that died).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LiveGeneration {
    current: Option<(u32, u64)>,
}

impl LiveGeneration {
    /// Follows nothing yet.
    pub const fn new() -> Self {
        Self { current: None }
    }

    /// The generation followed, if any.
    pub fn generation(&self) -> Option<u32> {
        self.current.map(|(g, _)| g)
    }

    /// Whether to use `p`, updating the generation followed.
    pub fn follow(&mut self, p: &Pose) -> bool {
        let tick = p.header.tick;
        let Some((cur, last)) = self.current else {
            self.current = Some((p.generation, tick));
            return true;
        };
        let stale = tick > last + GENERATION_STALE_TICKS;
        // A replacement's first tracking pose may come from a few ticks
        // back (its step took longer than the set's); it is followed if it is
        // within the stale window, and the newest tick seen stays the
        // reference, so the old stream, a few ticks ahead, is not mistaken
        // for the live one and followed back.
        let current = tick + GENERATION_STALE_TICKS >= last;
        let take = if p.generation == cur {
            true
        } else if p.generation > cur {
            (p.status() == Ok(LocaliserStatus::Tracking) && current) || stale
        } else {
            stale
        };
        if take {
            self.current = Some((p.generation, tick.max(last)));
        }
        take
    }
}

/// A localiser variant: its id on the wire ([`Pose::localiser_id`]) and
/// its name (`--variant`, `pico swap localiser`, reports).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum LocaliserVariant {
    /// Dead reckoning in the odometry frame.
    Odometry = 1,
    /// The seed's corner matching on the map.
    Corners = 2,
    /// Monte Carlo localisation on the map.
    Particles = 3,
}

impl LocaliserVariant {
    /// Every variant, in id order.
    pub const ALL: [Self; 3] = [Self::Odometry, Self::Corners, Self::Particles];

    /// Its id on the wire.
    pub const fn id(self) -> u32 {
        self as u32
    }

    /// Its name.
    pub const fn word(self) -> &'static str {
        match self {
            Self::Odometry => "odometry",
            Self::Corners => "corners",
            Self::Particles => "particles",
        }
    }

    /// The variant of a wire id.
    pub fn from_id(id: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.id() == id)
    }

    /// The variant of a name.
    pub fn from_word(word: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.word() == word)
    }

    /// The variant of a name, or an error naming the variants there are
    /// (for the caller to prefix with where the name came from).
    pub fn parse(word: &str) -> Result<Self, String> {
        Self::from_word(word)
            .ok_or_else(|| format!("expected one of {}", LOCALISER_VARIANTS.join(", ")))
    }
}

/// The localiser variants, by name.
pub const LOCALISER_VARIANTS: [&str; 3] = [
    LocaliserVariant::ALL[0].word(),
    LocaliserVariant::ALL[1].word(),
    LocaliserVariant::ALL[2].word(),
];

/// The name of a localiser variant id ([`Pose::localiser_id`]); `unknown`
/// for an id no variant has.
pub fn localiser_name(id: u32) -> &'static str {
    LocaliserVariant::from_id(id).map_or("unknown", LocaliserVariant::word)
}

/// A pose to start or re-seed a localiser from (`mission/initial-pose`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.InitialPose")]
pub struct InitialPose {
    /// Common header.
    pub header: Header,
    /// x in the map frame.
    pub x_m: f64,
    /// y in the map frame.
    pub y_m: f64,
    /// Heading in the map frame (ignored unless `yaw_known` is 1).
    pub yaw_rad: f64,
    /// One-sigma position uncertainty.
    pub xy_std_m: f32,
    /// 1 when `yaw_rad` is known, 0 when the heading is unknown.
    pub yaw_known: u32,
}

const _: () = assert!(core::mem::size_of::<InitialPose>() == 64);

impl Validate for InitialPose {
    fn validate(&self) -> Result<(), Invalid> {
        finite(
            "initial pose",
            &[self.x_m, self.y_m, self.yaw_rad, self.xy_std_m as f64],
        )
    }
    impl_header!();
}

/// One point of a route: a point-map id and its position in the map frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.RoutePoint")]
pub struct RoutePoint {
    /// Point-map id.
    pub id: u32,
    /// x in the map frame.
    pub x_m: f32,
    /// y in the map frame.
    pub y_m: f32,
}

wire_enum! {
    /// Whether a route was found.
    RouteStatus {
        /// No goal has been requested.
        Idle = 0,
        /// `points` is the shortest route to the goal.
        Found = 1,
        /// The goal cannot be reached with the paths not reported blocked.
        Unreachable = 2,
    }
}

/// The planner's route (`world/route`): point-map points from the robot's
/// nearest point to the goal.
#[derive(Debug, Clone, Copy)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Route")]
pub struct Route {
    /// Common header.
    pub header: Header,
    /// The goal's point-map id.
    pub goal: u32,
    /// A raw [`RouteStatus`]; read it with [`Route::status`].
    pub status_raw: u32,
    /// Total weight of the route (metres for the seed's point map).
    pub length_m: f32,
    /// Number of valid entries in `points`.
    pub count: u32,
    /// The [`MissionGoal::request`] this route answers.
    pub request: u64,
    /// The route's points, first to last.
    pub points: [RoutePoint; MAX_ROUTE_POINTS],
}

const _: () = assert!(core::mem::size_of::<Route>() == 824);

impl Route {
    /// An idle route.
    pub const fn new(header: Header) -> Self {
        Self {
            header,
            goal: 0,
            status_raw: 0,
            length_m: 0.0,
            count: 0,
            request: 0,
            points: [RoutePoint {
                id: 0,
                x_m: 0.0,
                y_m: 0.0,
            }; MAX_ROUTE_POINTS],
        }
    }

    /// The route's points; the count is clamped to the capacity.
    pub fn points(&self) -> &[RoutePoint] {
        &self.points[..clamp(self.count, MAX_ROUTE_POINTS)]
    }

    /// The route's status, or `BadEnum`.
    pub fn status(&self) -> Result<RouteStatus, Invalid> {
        RouteStatus::from_raw(self.status_raw).ok_or(Invalid::BadEnum("route status"))
    }
}

impl Validate for Route {
    fn validate(&self) -> Result<(), Invalid> {
        count_fits("count", self.count, MAX_ROUTE_POINTS)?;
        self.status()?;
        finite("route length", &[self.length_m as f64])?;
        for p in self.points() {
            finite("route point", &[p.x_m as f64, p.y_m as f64])?;
        }
        Ok(())
    }
    impl_header!();
}

/// What the mission asks the planner for (`mission/goal`): a goal point and the
/// paths found blocked so far. It carries the whole blocked list every time, so
/// a restarted planner knows everything at once.
#[derive(Debug, Clone, Copy)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.MissionGoal")]
pub struct MissionGoal {
    /// Common header.
    pub header: Header,
    /// Numbers the mission's requests: a new number whenever the goal, the
    /// start point or the blocked paths change; the route echoes it.
    pub request: u64,
    /// 1 when a goal is requested, 0 when the mission wants no route.
    pub active: u32,
    /// The goal's point-map id.
    pub goal: u32,
    /// The point the route must start from (the robot's current point), or
    /// `u32::MAX` to let the planner pick the point nearest the pose.
    pub from: u32,
    /// Number of valid entries in `blocked`.
    pub blocked_count: u32,
    /// Paths reported blocked, as point-id pairs.
    pub blocked: [[u32; 2]; MAX_BLOCKED],
}

const _: () = assert!(core::mem::size_of::<MissionGoal>() == 312);

impl MissionGoal {
    /// No goal.
    pub const fn new(header: Header) -> Self {
        Self {
            header,
            request: 0,
            active: 0,
            goal: 0,
            from: u32::MAX,
            blocked_count: 0,
            blocked: [[0; 2]; MAX_BLOCKED],
        }
    }

    /// The blocked paths; the count is clamped to the capacity.
    pub fn blocked(&self) -> &[[u32; 2]] {
        &self.blocked[..clamp(self.blocked_count, MAX_BLOCKED)]
    }
}

impl Validate for MissionGoal {
    fn validate(&self) -> Result<(), Invalid> {
        count_fits("blocked_count", self.blocked_count, MAX_BLOCKED)
    }
    impl_header!();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_localiser_variant_is_one_id_and_one_name() {
        for v in LocaliserVariant::ALL {
            assert_eq!(LocaliserVariant::from_id(v.id()), Some(v));
            assert_eq!(LocaliserVariant::from_word(v.word()), Some(v));
            assert_eq!(localiser_name(v.id()), v.word());
        }
        // The ids on the wire are stable: recorded poses keep their meaning.
        assert_eq!(LocaliserVariant::ALL.map(LocaliserVariant::id), [1, 2, 3]);
        assert_eq!(LOCALISER_VARIANTS, ["odometry", "corners", "particles"]);
        assert_eq!(
            (LocaliserVariant::from_id(0), localiser_name(4)),
            (None, "unknown")
        );
        assert_eq!(LocaliserVariant::from_word("Corners"), None);
        assert_eq!(
            LocaliserVariant::parse("magic"),
            Err("expected one of odometry, corners, particles".into())
        );
    }

    fn pose(generation: u32, tick: u64, status: LocaliserStatus) -> Pose {
        let mut p = Pose::new(0.0, 0.0, 0.0, status);
        p.generation = generation;
        p.header.tick = tick;
        p
    }

    #[test]
    fn a_newer_generation_is_followed_once_it_tracks() {
        use LocaliserStatus::*;
        let mut live = LiveGeneration::new();
        assert!(live.follow(&pose(1, 10, Tracking)));
        assert!(!live.follow(&pose(2, 11, Initialising)));
        assert!(live.follow(&pose(1, 11, Tracking)));
        assert!(live.follow(&pose(2, 12, Tracking)));
        assert_eq!(live.generation(), Some(2));
        // The old one, still publishing, is ignored now.
        assert!(!live.follow(&pose(1, 12, Tracking)));
        assert!(live.follow(&pose(2, 13, Tracking)));
    }

    #[test]
    fn a_replacement_that_tracks_a_few_ticks_behind_is_followed_without_flipping_back() {
        use LocaliserStatus::*;
        let mut live = LiveGeneration::new();
        for t in 2177..=2183 {
            assert!(live.follow(&pose(1, t, Tracking)));
        }
        // Its first tracking step took 6 ms: the pose is of tick 2180.
        assert!(live.follow(&pose(2, 2180, Tracking)));
        // The old one's next pose is not a sign that generation 2 died.
        assert!(!live.follow(&pose(1, 2184, Tracking)));
        assert!(live.follow(&pose(2, 2184, Tracking)));
        assert_eq!(live.generation(), Some(2));
        // One too far behind waits until it has caught up.
        assert!(!live.follow(&pose(3, 2180, Tracking)));
        assert!(live.follow(&pose(3, 2183, Tracking)));
    }

    #[test]
    fn an_older_generation_is_followed_again_when_the_newest_goes_silent() {
        use LocaliserStatus::*;
        let mut live = LiveGeneration::new();
        assert!(live.follow(&pose(1, 10, Tracking)));
        assert!(live.follow(&pose(2, 11, Tracking)));
        assert!(!live.follow(&pose(1, 12, Tracking)));
        assert!(!live.follow(&pose(1, 14, Tracking)));
        assert!(live.follow(&pose(1, 15, Tracking)), "generation 2 is dead");
        assert_eq!(live.generation(), Some(1));
        // A restarted localiser that is still initialising is followed once the old is silent.
        assert!(!live.follow(&pose(3, 16, Initialising)));
        assert!(live.follow(&pose(3, 19, Initialising)));
    }
}
