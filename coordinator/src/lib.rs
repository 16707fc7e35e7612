//! Everything the coordinator decides, as plain Rust: no I/O beyond reading a scenario file's
//! text, no networking, no clocks.
//!
//! # Layout
//! - [`scenario`]: the scenario file (TOML) of the interface contract, parsed and validated
//!   into a [`Scenario`] with one-line errors that name the offending field.
//! - [`plan`]: the planner: fleet + polygon (+ explicit placements) -> [`Plan`], and the
//!   contract's JSON report of it.
//! - [`service`]: the coordinator's state machine: roster events in, leases and plan
//!   announcements out.

pub mod plan;
pub mod scenario;
pub mod service;

pub use plan::{Assignment, Plan, PlanError, Stretch};
pub use scenario::{DefenderSpec, MotionSpec, Placement, Scenario, ScenarioError, SimSettings, TrackPoint};
