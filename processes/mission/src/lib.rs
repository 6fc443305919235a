//! The mission, the seed's Monitor block: the state charts that decide what
//! PICO does, announcing every change of state (from, to, why).
//!
//! [`escape::EscapeMission`] is the escape-room chart: it scans the room,
//! identifies the exit from the doorway gaps detection reports and drives out
//! through the corridor — the plan the seed team had no time for — and falls
//! back on the seed's wall follower when no exit is found.
//!
//! [`hospital::HospitalMission`] is the hospital chart: localise, then visit
//! the cabinets in order along the planner's routes, reporting blocked ways.

pub mod chart;
pub mod escape;
pub mod hospital;
pub mod io;
pub mod scan;
pub mod snapshot;
