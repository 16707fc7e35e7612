//! The wire messages, grouped by who sends them. Units are SI: metres, seconds, m/s; times on
//! the run's clock are in seconds; points are `[x, y]`.
//!
//! | sender | messages |
//! |---|---|
//! | tracker, robot driver or sim bridge ([`from_sensors`]) | [`IntruderSample`], [`Pose`], [`Lateness`] |
//! | agent ([`from_agent`]) | [`Announce`], [`LeaseAck`], [`Command`], [`AgentState`], [`AgentAlarms`] |
//! | coordinator ([`from_coordinator`], [`status`], [`departed`]) | [`Lease`] (with [`Grant`] and [`Epoch`]), [`PlanAnnouncement`], [`Alarms`] (of [`Alarm`]s), [`StatusReport`] (with [`Departed`]), [`Forgotten`] |
//! | sim bridge ([`from_sim`]) | [`World`], [`SimClock`], [`SimReportMsg`] |
//!
//! Each message has a `validate()` that refuses numbers a receiver must not act on (NaN,
//! infinities, non-positive speeds); `codec::decode` calls it. The field order of every type
//! is part of the wire format: reordering fields changes the bytes (the golden tests catch
//! it) and needs a new `codec::PROTOCOL_VERSION`.

mod checks;
pub mod departed;
pub mod from_agent;
pub mod from_coordinator;
pub mod from_sensors;
pub mod from_sim;
pub mod status;

pub use checks::InvalidMessage;
pub use departed::{Departed, DepartureReason, Forgotten};
pub use from_agent::{AgentAlarms, AgentState, Announce, Command, LeaseAck, RaisedAlarm};
pub use from_coordinator::{
    Alarm, AlarmReason, Alarms, Epoch, Grant, LayerFollowing, Lease, PlanAnnouncement, PlannedStretch,
    StretchMsg, Tolerance,
};
pub use from_sensors::{IntruderSample, Lateness, Pose};
pub use from_sim::{SimClock, SimReportMsg, World};
pub use status::{DefenderStatus, LeaseSummary, StatusReport};
