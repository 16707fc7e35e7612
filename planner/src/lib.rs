//! What a site is and how its fleet is placed, as plain Rust: the scenario file and the
//! planner. No networking, no clocks; the only I/O is reading a scenario file's text.
//!
//! These change for their own reasons (the contract's file format, the paper's design
//! equations (64)-(69)), apart from the services that use them: the coordinator plans with
//! it at run time, the simulators and `perimeter plan` before.
//!
//! # Layout
//! - [`scenario`]: the scenario file (TOML) of the interface contract, parsed and validated
//!   into a [`Scenario`] with one-line errors that name the offending field.
//! - [`plan`]: the planner: fleet + polygon (+ explicit placements) -> [`Plan`] (exact search
//!   for small fleets, a heuristic with a reported bound for large ones), and the contract's
//!   JSON report of it.

pub mod plan;
pub mod scenario;

pub use plan::{Assignment, Plan, PlanError, Uncovered};
pub use scenario::{
    DefenderSpec, Layering, MotionSpec, PincerEnd, Placement, Scenario, ScenarioError, SimSettings,
    TrackPoint,
};
