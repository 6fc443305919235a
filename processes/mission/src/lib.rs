//! The mission, the seed's Monitor block: the state charts that decide what
//! PICO does, announcing every change of state (from, to, why).
//!
//! [`escape::EscapeMission`] is the escape-room chart: it scans the room,
//! identifies the exit from the doorway gaps detection reports and drives out
//! through the corridor — the plan the seed team had no time for — and falls
//! back on the seed's wall follower when no exit is found.

pub mod chart;
pub mod escape;
pub mod io;
pub mod scan;
