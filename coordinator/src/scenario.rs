//! The scenario file of the interface contract (`shared/design.md`, Part B), parsed and
//! validated.
//!
//! Parsing is in two steps so that each error can say exactly what is wrong: [`raw`] reads
//! the TOML into structs that mirror the file (unknown keys, missing fields, wrong types and
//! syntax errors come out with their line and column), then [`validate`] turns those into a
//! [`Scenario`] (non-finite numbers, the paper's assumptions, geometry), naming the field and
//! the defender at fault.
//!
//! Placements are checked with the contract's absolute tolerance of 1e-3
//! ([`COORDINATE_TOLERANCE`]): both points of a `segment` must be that close to one side;
//! they are then projected onto it, snapped to a vertex that is that close, and ordered like
//! the side. A `position` must be that close to its segment and is projected onto it.

mod raw;
mod validate;

use std::path::Path;

use barrier::robust::Budget;
use barrier::{DefenderParams, IntruderLimits, Polygon, Segment, Vec2};

/// The absolute tolerance of the contract for coordinates that must lie on a side or on a
/// segment.
pub const COORDINATE_TOLERANCE: f64 = 1e-3;

impl Scenario {
    /// Parses and validates a scenario file's text. `origin` (a path, or any name) starts
    /// every error message.
    pub fn parse(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        let in_origin = |message: String| ScenarioError::Invalid(format!("{origin}: {message}"));
        let raw = raw::from_toml(text).map_err(in_origin)?;
        validate::scenario(raw).map_err(in_origin)
    }

    /// Reads and parses the scenario file at `path`.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::Invalid(format!("cannot read {}: {e}", path.display())))?;
        Self::parse(&text, &path.display().to_string())
    }
}

impl MotionSpec {
    /// Where the intruder is at `t = 0`: for a Lissajous curve
    /// `center + (a_x cos(f_x θ0), a_y sin(f_y θ0))`, else the first waypoint or the position.
    ///
    /// # Panics
    /// On a `Waypoints` motion without points, which [`Scenario::parse`] never produces.
    pub fn initial_position(&self) -> Vec2 {
        match self {
            MotionSpec::Lissajous { amplitude, frequency, center, theta0, .. } => {
                center
                    + Vec2::new(
                        amplitude[0] * (frequency[0] * theta0).cos(),
                        amplitude[1] * (frequency[1] * theta0).sin(),
                    )
            }
            MotionSpec::Waypoints { points, .. } => {
                *points.first().expect("a waypoints motion has at least one point (validated)")
            }
            MotionSpec::Still { position } => *position,
        }
    }
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: Option<String>,
    pub limits: IntruderLimits,
    /// The intruder's motion, for the simulators; `None` when the file has none.
    pub motion: Option<MotionSpec>,
    pub polygon: Polygon,
    pub defenders: Vec<DefenderSpec>,
    pub sim: SimSettings,
    /// `[control]`: the agents' control period `Δt` and the largest intruder-sample age `τ`
    /// they are planned for (`docs/robust-control.md`; the pose is taken as exact). `None`:
    /// the paper's continuous-time law, planned with the nominal capacity (25).
    pub control: Option<Budget>,
}

/// One defender of the fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct DefenderSpec {
    pub id: String,
    pub params: DefenderParams,
    /// The explicit subsegment, when the file gives one; otherwise the planner places it.
    pub placement: Option<Placement>,
}

/// An explicit subsegment, projected onto its side and oriented like the side (from vertex
/// `side` towards vertex `side + 1`), so that `l̂` is the side's direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub side: usize,
    pub segment: Segment,
    /// The initial position, projected onto the segment; `None` lets the planner choose it.
    pub position: Option<Vec2>,
}

/// The intruder motions of the contract.
#[derive(Debug, Clone, PartialEq)]
pub enum MotionSpec {
    /// `x = center + (a_x cos(f_x θ), a_y sin(f_y θ))`, with `θ̇` such that the speed is
    /// constant (ERRATA 3).
    Lissajous { amplitude: [f64; 2], frequency: [f64; 2], center: Vec2, theta0: f64, speed: f64 },
    /// Straight lines through the points at constant speed; optionally back to the first.
    /// `points` is never empty (validated).
    Waypoints { points: Vec<Vec2>, speed: f64, repeat: bool },
    /// The intruder stands still.
    Still { position: Vec2 },
}

/// `[sim]`: duration and integration step (also the control period), in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    pub duration: f64,
    pub dt: f64,
}

/// Why a scenario file cannot be used. Each message is one sentence naming what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error("{0}")]
    Invalid(String),
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod control_tests;
