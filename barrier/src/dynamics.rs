//! Robots that cannot change their speed at once: the acceleration-limited defender of
//! docs/robust-control.md sections 13-18.
//!
//! The paper's law reverses at full speed in an instant; a robot of acceleration `a` needs
//! `2 v / a` to do that, and falls behind, however short its stretch. The barriers here carry
//! the robot's own velocity: `h^a = h - κ(v)`, where `κ` is the time the robot loses getting
//! up to speed towards an end (D2). Their sum is at least `(23) - 2 v_c / a` whatever the
//! velocity, so the paper's law (67) on them, at a cruise speed `v_c <= v_D` and a gain
//! `2/((23) - 2v_c/a - 2ρ) <= γ <= 1/(2Δt)`, keeps them non-negative through a rate-limited
//! actuator. In one line: an acceleration limit costs a budget of `v_c / a`, and the period
//! counts twice.
//!
//! # Layout
//! - [`bounds`]: one function per equation (D1)-(D13), on plain numbers.
//! - [`law`]: [`AccelGuardLaw`], the validated law.
//! - [`estimate`]: [`VelocityEstimate`], what a defender knows of its velocity from its poses
//!   and its own setpoints, and the follow check that its robot keeps to the declared
//!   dynamics.

pub mod bounds;
pub mod estimate;
pub mod law;

pub use estimate::{FollowCheck, VelocityBounds, VelocityEstimate};
pub use law::AccelGuardLaw;

use crate::params::ParamError;

/// Why an acceleration-limited law cannot be used with its guarantee.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AccelError {
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("cruise speed {cruise} must be positive and at most the top speed {top_speed}")]
    Cruise { cruise: f64, top_speed: f64 },
    #[error(
        "stretch length {length} leaves m_a/2 = {tolerance} s at this cruise speed and acceleration, \
         below the budget rho + 2 period = {budget} s (robust-control.md (D9))"
    )]
    BudgetExceeded { length: f64, budget: f64, tolerance: f64 },
    #[error("gain gamma = {gamma} is below the bound 2/(m_a - 2 rho) = {bound} (robust-control.md (D8))")]
    GainTooSmall { gamma: f64, bound: f64 },
    #[error(
        "gain gamma = {gamma} with period {period} s exceeds 1/(2 period) (robust-control.md (D8): within a \
         held command the actuator may accelerate the wrong way for the whole period)"
    )]
    PeriodTooLong { gamma: f64, period: f64 },
}
