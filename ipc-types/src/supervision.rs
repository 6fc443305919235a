//! The supervisor's control service: requests from `pico status`, `pico stop`,
//! `pico restart`, `pico swap`, and the supervisor's replies.

use crate::{Text, wire_enum};
use iceoryx2::prelude::ZeroCopySend;

/// The request-response service of a running supervisor.
pub const CONTROL_SERVICE: &str = "supervisor/control";

wire_enum! {
    /// What a control request asks.
    ControlKind {
        /// A table of workers.
        Status = 0,
        /// Stop the set and exit.
        Stop = 1,
        /// Restart the worker `name`.
        Restart = 2,
        /// Hot-swap the worker `name` to `variant`.
        Swap = 3,
        /// The status as one JSON object (`pico status --json`).
        StatusJson = 4,
    }
}

/// A control request.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[derive(ZeroCopySend)]
#[repr(C)]
#[type_name("pico.v1.ControlRequest")]
pub struct ControlRequest {
    /// A raw [`ControlKind`].
    pub kind_raw: u32,
    /// The worker concerned.
    pub name: Text<32>,
    /// The variant (swap).
    pub variant: Text<32>,
}

const _: () = assert!(core::mem::size_of::<ControlRequest>() == 76);

impl ControlRequest {
    /// A request of `kind` about worker `name`.
    pub fn new(kind: ControlKind, name: &str, variant: &str) -> Self {
        Self {
            kind_raw: kind.raw(),
            name: Text::new(name),
            variant: Text::new(variant),
        }
    }

    /// The kind, if valid.
    pub fn kind(&self) -> Option<ControlKind> {
        ControlKind::from_raw(self.kind_raw)
    }
}

/// The supervisor's reply: whether it did what was asked, and text for the user.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[derive(ZeroCopySend)]
#[repr(C)]
#[type_name("pico.v1.ControlReply")]
pub struct ControlReply {
    /// 1 when the request was carried out.
    pub ok: u32,
    /// The answer (the status table, or why not).
    pub text: Text<4000>,
}

const _: () = assert!(core::mem::size_of::<ControlReply>() == 4008);

impl ControlReply {
    /// A reply.
    pub fn new(ok: bool, text: &str) -> Self {
        Self {
            ok: ok as u32,
            text: Text::new(text),
        }
    }
}
