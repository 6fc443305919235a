//! Commands: what the mission asks of drive, what drive asks of the base, and
//! what the mission says.

use crate::{Header, Invalid, Text, Validate, clamp, count_fits, finite, impl_header, wire_enum};
use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

wire_enum! {
    /// What drive is asked to do.
    DriveMode {
        /// Stand still (decelerate smoothly to zero).
        Idle = 0,
        /// Drive to the map-frame point (`x_m`, `y_m`), facing it; stop there.
        GoTo = 1,
        /// Rotate in place to the map-frame heading `yaw_rad`.
        Face = 2,
        /// Hold the robot-frame velocity (`vx_mps`, `vy_mps`, `wz_radps`).
        Velocity = 3,
        /// Stop at once (maximum deceleration).
        Halt = 4,
        /// Drive through the map-frame points of `path` in order, without
        /// stopping at them, then to (`x_m`, `y_m`), where PICO stops
        /// (facing `yaw_rad` there when `face_at_end` is 1).
        Follow = 5,
    }
}

/// How many route points ahead a [`DriveMode::Follow`] target carries
/// besides its end point.
pub const FOLLOW_POINTS: usize = 8;

/// A drive target (`drive/target`), published by the mission every tick.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v2.DriveTarget")]
pub struct DriveTarget {
    /// Common header.
    pub header: Header,
    /// Goal x in the map frame (`GoTo`).
    pub x_m: f64,
    /// Goal y in the map frame (`GoTo`).
    pub y_m: f64,
    /// Goal heading in the map frame (`Face`).
    pub yaw_rad: f64,
    /// Forward velocity (`Velocity`).
    pub vx_mps: f32,
    /// Leftward velocity (`Velocity`).
    pub vy_mps: f32,
    /// Rotation rate (`Velocity`).
    pub wz_radps: f32,
    /// Speed cap for this target; 0 means drive's default.
    pub max_speed_mps: f32,
    /// A raw [`DriveMode`]; read it with [`DriveTarget::mode`].
    pub mode_raw: u32,
    /// 1 to apply the potential field (obstacle repulsion), 0 to drive without it
    /// (e.g. the last centimetres to a cabinet). The footprint stop always applies.
    pub avoid: u32,
    /// `Follow`: the map-frame points (x, y) to drive through before the end
    /// point, next first; read them with [`DriveTarget::path`].
    pub path: [[f32; 2]; FOLLOW_POINTS],
    /// How many of `path` are used.
    pub path_count: u32,
    /// `Follow`: 1 to arrive at the end point facing `yaw_rad`, 0 to face
    /// where PICO goes.
    pub face_at_end: u32,
}

const _: () = assert!(core::mem::size_of::<DriveTarget>() == 152);

impl DriveTarget {
    /// A target with the given mode and zero everything else.
    pub fn with_mode(mode: DriveMode) -> Self {
        Self {
            mode_raw: mode.raw(),
            avoid: 1,
            ..Default::default()
        }
    }

    /// Drive to the map-frame point (`x_m`, `y_m`) at up to `max_speed_mps`
    /// (0: drive's default), with the potential field on.
    pub fn go_to(x_m: f64, y_m: f64, max_speed_mps: f32) -> Self {
        Self {
            x_m,
            y_m,
            max_speed_mps,
            ..Self::with_mode(DriveMode::GoTo)
        }
    }

    /// Drive through `path` (map frame, next first; at most
    /// [`FOLLOW_POINTS`] are kept) without stopping, then to `end`, where
    /// PICO stops, at up to `max_speed_mps` (0: drive's default), with the
    /// potential field on.
    pub fn follow(path: &[(f64, f64)], end: (f64, f64), max_speed_mps: f32) -> Self {
        let mut t = Self {
            x_m: end.0,
            y_m: end.1,
            max_speed_mps,
            ..Self::with_mode(DriveMode::Follow)
        };
        for (slot, p) in t.path.iter_mut().zip(path) {
            *slot = [p.0 as f32, p.1 as f32];
        }
        t.path_count = path.len().min(FOLLOW_POINTS) as u32;
        t
    }

    /// The same target, arriving at its end point facing `yaw_rad`.
    pub fn facing_at_end(self, yaw_rad: f64) -> Self {
        Self {
            yaw_rad,
            face_at_end: 1,
            ..self
        }
    }

    /// The points a `Follow` target drives through before its end point.
    pub fn path(&self) -> &[[f32; 2]] {
        &self.path[..clamp(self.path_count, FOLLOW_POINTS)]
    }

    /// Rotate in place to the map-frame heading `yaw_rad`.
    pub fn face(yaw_rad: f64) -> Self {
        Self {
            yaw_rad,
            ..Self::with_mode(DriveMode::Face)
        }
    }

    /// Hold a robot-frame velocity.
    pub fn velocity(vx_mps: f32, vy_mps: f32, wz_radps: f32) -> Self {
        Self {
            vx_mps,
            vy_mps,
            wz_radps,
            ..Self::with_mode(DriveMode::Velocity)
        }
    }

    /// The mode, or `BadEnum`.
    pub fn mode(&self) -> Result<DriveMode, Invalid> {
        DriveMode::from_raw(self.mode_raw).ok_or(Invalid::BadEnum("drive mode"))
    }
}

impl Validate for DriveTarget {
    fn validate(&self) -> Result<(), Invalid> {
        finite(
            "drive target",
            &[
                self.x_m,
                self.y_m,
                self.yaw_rad,
                self.vx_mps as f64,
                self.vy_mps as f64,
                self.wz_radps as f64,
                self.max_speed_mps as f64,
            ],
        )?;
        count_fits("path_count", self.path_count, FOLLOW_POINTS)?;
        if self.path().iter().flatten().any(|v| !v.is_finite()) {
            return Err(Invalid::NonFinite("drive target path"));
        }
        self.mode().map(|_| ())
    }
    impl_header!();
}

/// A velocity command for the holonomic base (`base/command`), robot frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.BaseCommand")]
pub struct BaseCommand {
    /// Common header; `tick` is the scan tick this command answers.
    pub header: Header,
    /// Forward velocity.
    pub vx_mps: f64,
    /// Leftward velocity.
    pub vy_mps: f64,
    /// Rotation rate, counter-clockwise.
    pub wz_radps: f64,
}

const _: () = assert!(core::mem::size_of::<BaseCommand>() == 56);

impl Validate for BaseCommand {
    fn validate(&self) -> Result<(), Invalid> {
        finite("base command", &[self.vx_mps, self.vy_mps, self.wz_radps])
    }
    impl_header!();
}

wire_enum! {
    /// What a mission-state sample announces.
    MissionEvent {
        /// A state change: `from` → `to`, because `text`.
        Transition = 0,
        /// Something PICO says (`text`).
        Say = 1,
        /// PICO announces it has arrived at cabinet `cabinet`.
        ArrivedAtCabinet = 2,
        /// The mission is complete.
        Finished = 3,
        /// The mission gave up (`text` says why).
        GaveUp = 4,
    }
}

/// What the mission says (`mission/state`): state changes with their reason, and
/// announcements. The seed requires the software to say when it changes state,
/// why, and to what.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.MissionState")]
pub struct MissionState {
    /// Common header.
    pub header: Header,
    /// A raw [`MissionEvent`]; read it with [`MissionState::event`].
    pub event_raw: u32,
    /// The cabinet of an `ArrivedAtCabinet` event.
    pub cabinet: u32,
    /// The state left.
    pub from: Text<32>,
    /// The state entered.
    pub to: Text<32>,
    /// The reason of a transition, or what is said.
    pub text: Text<120>,
    /// Explicit padding (zero), so that the sample has no uninitialised bytes.
    pub _pad: [u8; 4],
}

const _: () = assert!(core::mem::size_of::<MissionState>() == 240);

impl MissionState {
    /// A transition `from` → `to` because of `reason`.
    pub fn transition(from: &str, to: &str, reason: &str) -> Self {
        Self {
            event_raw: MissionEvent::Transition.raw(),
            from: Text::new(from),
            to: Text::new(to),
            text: Text::new(reason),
            ..Default::default()
        }
    }

    /// An announcement of `event` with `text`.
    pub fn announce(event: MissionEvent, cabinet: u32, text: &str) -> Self {
        Self {
            event_raw: event.raw(),
            cabinet,
            text: Text::new(text),
            ..Default::default()
        }
    }

    /// The event, or `BadEnum`.
    pub fn event(&self) -> Result<MissionEvent, Invalid> {
        MissionEvent::from_raw(self.event_raw).ok_or(Invalid::BadEnum("mission event"))
    }
}

/// What PICO says when it arrives at cabinet `cabinet` (the hospital
/// mission's [`MissionEvent::ArrivedAtCabinet`]); a robot's listener reads
/// it back with [`parse_arrival`].
pub fn arrival_sentence(cabinet: u32) -> String {
    format!("{ARRIVAL} {cabinet}")
}

/// The cabinet an [`arrival_sentence`] names, or `None` for any other.
pub fn parse_arrival(sentence: &str) -> Option<u32> {
    sentence.trim().strip_prefix(ARRIVAL)?.trim().parse().ok()
}

const ARRIVAL: &str = "I arrived at cabinet";

impl Validate for MissionState {
    fn validate(&self) -> Result<(), Invalid> {
        self.event().map(|_| ())
    }
    impl_header!();
}
