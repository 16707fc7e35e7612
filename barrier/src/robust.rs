//! The paper's guarantee for a deployed agent: sampled control, stale data.
//!
//! The paper proves forward invariance of `C` (33)/(61) in continuous time, with the defender
//! reacting instantly to the exact intruder position. A real agent acts at instants at most
//! `Δt` apart, holds its command in between (zero-order hold), and computes it from an
//! intruder sample that is up to `τ` old and from an estimate of its own position that may be
//! off by `e` (paper-notes 7). This module carries the guarantee over to that setting; the
//! derivation is `docs/robust-control.md`, whose section numbers the doc comments cite.
//!
//! The result, in one line: evaluate the barriers on the sample and the pose estimate,
//! subtract the tightening `ρ = τ + e / v_D`, apply the law (67) with a gain in the window
//! `2 / ((23) - 2ρ) <= γ <= 1 / Δt`, and the TRUE barriers never go negative. The window is
//! non-empty exactly when the budget `ρ + Δt` is at most `δ_max = (23) / 2`, the largest
//! budget a stretch tolerates; its inverse is the robust capacity `ℓ*(v_D, s, δ)`.
//!
//! # Layout
//! - [`bounds`]: one function per derived equation or condition, on plain numbers (like
//!   [`crate::equations`], they do not validate).
//! - [`Budget`]: the validated timing budget (`τ`, `Δt`, `e`) of one agent.
//! - [`law`]: [`RobustGuardLaw`], a [`crate::GuardLaw`] with a budget: tightened barriers and
//!   the clamped robust control, with every condition of the theorem checked at construction.

pub mod bounds;
pub mod law;

pub use law::RobustGuardLaw;

use serde::{Deserialize, Serialize};

use crate::params::{finite, positive, ParamError};

/// Why a timing budget or a robust law cannot be used with the robust guarantee.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobustError {
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("{name} must be non-negative, got {value}")]
    Negative { name: &'static str, value: f64 },
    #[error(
        "timing budget latency + pose error / v_D + period = {budget} s exceeds the tolerance \
         delta_max = (23)/2 = {tolerance} s of this stretch (robust-control.md section 8)"
    )]
    BudgetExceeded { budget: f64, tolerance: f64 },
    #[error("gain gamma = {gamma} is below the robust bound 2/((23) - 2 rho) = {bound} (robust-control.md section 4)")]
    GainTooSmall { gamma: f64, bound: f64 },
    #[error(
        "gain gamma = {gamma} with period {period} s gives gamma * period = {product} > 1 \
         (robust-control.md section 4: the held command would overshoot)"
    )]
    PeriodTooLong { gamma: f64, period: f64, product: f64 },
}

fn non_negative(name: &'static str, value: f64) -> Result<f64, RobustError> {
    if finite(name, value)? < 0.0 {
        return Err(RobustError::Negative { name, value });
    }
    Ok(value)
}

/// The timing budget of one agent (robust-control.md section 1):
/// - `latency` `τ`: the largest age of the intruder sample at the instant a command computed
///   from it takes effect (transport, queueing, computation and actuation delay included,
///   measured on a clock common with the sample's timestamp, or with the clock offset added);
/// - `period` `Δt`: the largest time between two commands (zero-order hold in between);
/// - `pose_error` `e`: the largest distance along the line between the defender's true
///   position when a command takes effect and the position the agent used (0 when it knows
///   its position exactly; a pose `b` seconds old that is not dead-reckoned gives `e = v_D b`);
/// - `intruder_error` `e_A`: the tracker's accuracy, the largest distance between a sample's
///   position and where the intruder was when it was taken (section 13: it costs `e_A / v_A`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Budget {
    latency: f64,
    period: f64,
    pose_error: f64,
    intruder_error: f64,
    /// `e_A / v_A`, s: the tracker's accuracy as time, what it adds to the tightening.
    intruder_lag: f64,
}

impl Budget {
    /// A budget with an exact own position: `latency >= 0` and `period > 0`, both finite.
    pub fn new(latency: f64, period: f64) -> Result<Self, RobustError> {
        Ok(Self {
            latency: non_negative("latency", latency)?,
            period: positive("control period", period)?,
            pose_error: 0.0,
            intruder_error: 0.0,
            intruder_lag: 0.0,
        })
    }

    /// The same budget with an own-position error bound `e >= 0` (a length).
    pub fn with_pose_error(self, pose_error: f64) -> Result<Self, RobustError> {
        Ok(Self { pose_error: non_negative("pose error", pose_error)?, ..self })
    }

    /// The same budget with the tracker's accuracy `e_A >= 0` (a length) against an intruder of
    /// top speed `v_a`: samples up to `e_A` from the intruder's true position.
    pub fn with_intruder_error(self, intruder_error: f64, v_a: f64) -> Result<Self, RobustError> {
        let intruder_error = non_negative("intruder position error", intruder_error)?;
        let v_a = positive("intruder max_speed", v_a)?;
        Ok(Self { intruder_error, intruder_lag: intruder_error / v_a, ..self })
    }

    /// `e_A`, the tracker's accuracy, m.
    pub fn intruder_error(&self) -> f64 {
        self.intruder_error
    }

    /// `τ`, the intruder sample's largest age.
    pub fn latency(&self) -> f64 {
        self.latency
    }

    /// `Δt`, the largest time between commands.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// `e`, the own-position error bound.
    pub fn pose_error(&self) -> f64 {
        self.pose_error
    }

    /// The tightening `ρ = τ + e / v_D + e_A / v_A` of the barriers (robust-control.md
    /// sections 2 and 13, (R1) and (D6)).
    pub fn tightening(&self, v_d: f64) -> f64 {
        bounds::tightening(self.latency, self.pose_error, v_d) + self.intruder_lag
    }

    /// The budget `δ = ρ + Δt` that must not exceed `δ_max` (robust-control.md section 4).
    pub fn total(&self, v_d: f64) -> f64 {
        bounds::total_budget(self.tightening(v_d), self.period)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_rejects_each_bad_field() {
        assert!(matches!(Budget::new(-1e-3, 1e-3), Err(RobustError::Negative { name: "latency", .. })));
        assert!(matches!(Budget::new(f64::NAN, 1e-3), Err(RobustError::Param(ParamError::NonFinite { .. }))));
        assert!(matches!(Budget::new(0.0, 0.0), Err(RobustError::Param(ParamError::NonPositive { .. }))));
        let b = Budget::new(0.0, 1e-3).unwrap();
        assert!(matches!(b.with_pose_error(-0.1), Err(RobustError::Negative { name: "pose error", .. })));
    }

    #[test]
    fn budget_adds_up_its_shares() {
        let b = Budget::new(0.004, 0.001).unwrap().with_pose_error(0.01).unwrap();
        assert!((b.tightening(5.0) - 0.006).abs() < 1e-15);
        assert!((b.total(5.0) - 0.007).abs() < 1e-15);
    }

    #[test]
    fn the_trackers_accuracy_tightens_by_its_time_at_the_intruders_speed() {
        let b = Budget::new(0.004, 0.001).unwrap().with_intruder_error(0.05, 10.0).unwrap();
        assert!((b.tightening(5.0) - 0.009).abs() < 1e-15, "4 ms + 5 cm at 10 m/s");
        assert!(matches!(
            Budget::new(0.0, 1e-3).unwrap().with_intruder_error(-0.1, 10.0),
            Err(RobustError::Negative { .. })
        ));
    }

    #[test]
    fn errors_are_one_line() {
        let e = RobustError::BudgetExceeded { budget: 0.01, tolerance: 0.005 };
        assert!(!e.to_string().contains('\n'), "{e}");
    }
}
