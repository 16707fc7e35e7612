//! The scenario file of the interface contract (`shared/design.md`, Part B), parsed and
//! validated.

use barrier::{DefenderParams, IntruderLimits, Polygon, Segment, Vec2};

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
