//! The planner.

use barrier::{GuardLaw, IntruderLimits, Segment, Vec2};

/// The planner's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub feasible: bool,
    pub limits: IntruderLimits,
    pub assignments: Vec<Assignment>,
    pub uncovered: Vec<Stretch>,
    pub unused: Vec<String>,
}

/// One defender on one subsegment.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    pub defender: String,
    pub side: usize,
    /// The subsegment, the defender's parameters and the gain in use.
    pub law: GuardLaw,
    /// The initial position.
    pub position: Vec2,
    /// `ℓ*` (25), `None` when `v_D = v_A`.
    pub capacity: Option<f64>,
    /// Whether the scenario fixed this subsegment (rather than the planner).
    pub explicit: bool,
}

/// A stretch of a side that no defender covers with the guarantee.
#[derive(Debug, Clone, PartialEq)]
pub struct Stretch {
    pub side: usize,
    pub segment: Segment,
    /// The capacity that would be needed, beyond what is assigned, to cover it.
    pub shortfall: f64,
}

/// Why no plan can be made from the input (as opposed to an infeasible plan, which is a
/// [`Plan`] with `feasible == false`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("{0}")]
    Invalid(String),
}
