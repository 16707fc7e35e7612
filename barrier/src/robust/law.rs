//! A defender's law for a sampled, delayed loop: the nominal [`GuardLaw`] plus a timing
//! [`Budget`], with every condition of the theorem of robust-control.md section 5 checked
//! once, at construction.

use serde::{Deserialize, Serialize};

use super::{bounds, Budget, RobustError};
use crate::law::{Barriers, GuardLaw};
use crate::params::{finite, DefenderParams, IntruderLimits};
use crate::{Segment, Vec2};

/// A defender bound to a stretch, for an agent that commands at most every `Δt`, holds the
/// command in between, and computes it from an intruder sample at most `τ` old and a pose
/// estimate at most `e` off (the [`Budget`]).
///
/// If the true state starts in `C` (which [`RobustGuardLaw::certifies`] checks from the
/// sample), the commands of [`RobustGuardLaw::command`] keep the TRUE barriers (59)/(60)
/// non-negative at every instant, and so, by Proposition 3, the intruder is intercepted
/// (robust-control.md section 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobustGuardLaw {
    nominal: GuardLaw,
    budget: Budget,
    tightening: f64,
}

impl RobustGuardLaw {
    /// Binds `defender` to `segment` under `budget`. Checks (64) (`2s <= ℓ < ℓ*`), the budget
    /// (R6) `τ + e/v_D + Δt <= δ_max(ℓ)`, and the gain window (R4)-(R5)
    /// `2/((23) - 2ρ) <= γ <= 1/Δt`. `gamma = None` takes the lower end of the window.
    pub fn new(
        segment: Segment,
        defender: DefenderParams,
        limits: IntruderLimits,
        budget: Budget,
        gamma: Option<f64>,
    ) -> Result<Self, RobustError> {
        let length = segment.length();
        defender.check_length(length, &limits)?;
        let (v_d, s, v_a, eps) = (defender.v_d(), defender.s(), limits.v_a(), limits.epsilon());
        let tolerance = bounds::budget_tolerance(length, s, v_d, v_a, eps);
        let total = budget.total(v_d);
        let tightening = budget.tightening(v_d);
        let bound = bounds::robust_gain_lower_bound(length, s, v_d, v_a, eps, tightening);
        // (R6); the second test only catches rounding at an absurdly small period.
        if total > tolerance || !(bound.is_finite() && bound > 0.0) {
            return Err(RobustError::BudgetExceeded { budget: total, tolerance });
        }
        let gamma = match gamma {
            None => bound,
            Some(g) if finite("gamma", g)? < bound => {
                return Err(RobustError::GainTooSmall { gamma: g, bound });
            }
            Some(g) => g,
        };
        if !bounds::period_admissible(gamma, budget.period()) {
            let period = budget.period();
            return Err(RobustError::PeriodTooLong { gamma, period, product: gamma * period });
        }
        // The robust bound is at least (63), so this validation only repeats (64) and finiteness.
        let nominal = GuardLaw::new(segment, defender, limits, Some(gamma))?;
        Ok(Self { nominal, budget, tightening })
    }

    /// The nominal law with the same segment, defender, limits and gain.
    pub fn nominal(&self) -> &GuardLaw {
        &self.nominal
    }

    pub fn budget(&self) -> &Budget {
        &self.budget
    }

    /// The gain `γ` in use, inside the window (R4)-(R5).
    pub fn gamma(&self) -> f64 {
        self.nominal.gamma()
    }

    /// The tightening `ρ = τ + e / v_D` (R1).
    pub fn tightening(&self) -> f64 {
        self.tightening
    }

    /// `δ_max(ℓ) = (23)/2` (R14): the largest budget this stretch tolerates.
    pub fn max_budget(&self) -> f64 {
        let (d, lim) = (self.nominal.defender(), self.nominal.limits());
        bounds::budget_tolerance(self.nominal.length(), d.s(), d.v_d(), lim.v_a(), lim.epsilon())
    }

    /// What is left of the tolerance after the budget, `δ_max - (ρ + Δt) >= 0`, in seconds.
    pub fn slack(&self) -> f64 {
        self.max_budget() - self.budget.total(self.nominal.defender().v_d())
    }

    /// The tightened barriers `h̃ = ĥ - ρ` (R2), from the agent's own position estimate
    /// `x_d_estimate` and the intruder sample `x_a_sample`.
    pub fn tightened_barriers(&self, x_d_estimate: &Vec2, x_a_sample: &Vec2) -> Barriers {
        bounds::tightened_barriers(self.nominal.barriers(x_d_estimate, x_a_sample), self.tightening)
    }

    /// The robust law (R3): (67) on the tightened barriers, saturated at `[-v_D, v_D]`.
    pub fn control(&self, tightened: &Barriers) -> f64 {
        self.nominal.control(tightened)
    }

    /// The command to hold until the next one: (R3) on (R2).
    pub fn command(&self, x_d_estimate: &Vec2, x_a_sample: &Vec2) -> f64 {
        self.control(&self.tightened_barriers(x_d_estimate, x_a_sample))
    }

    /// Whether the sample and the pose estimate prove the TRUE state is in `C` now
    /// (`h̃ >= 0`, robust-control.md section 2): the start condition of the theorem.
    pub fn certifies(&self, x_d_estimate: &Vec2, x_a_sample: &Vec2) -> bool {
        self.tightened_barriers(x_d_estimate, x_a_sample).in_safe_set()
    }

    /// The detection distance (R17) for the sample: any pose estimate on the stretch is
    /// certified once the sample is at least this far from both endpoints.
    pub fn detection_distance(&self) -> f64 {
        let (d, lim) = (self.nominal.defender(), self.nominal.limits());
        bounds::robust_detection_distance(
            self.nominal.length(),
            d.s(),
            d.v_d(),
            lim.v_a(),
            lim.epsilon(),
            self.tightening,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ParamError;

    fn parts(length: f64) -> (Segment, DefenderParams, IntruderLimits) {
        let limits = IntruderLimits::new(10.0, 0.001).unwrap();
        let defender = DefenderParams::new(8.5, 0.5, &limits).unwrap();
        (Segment::new(Vec2::new(0.0, 0.0), Vec2::new(length, 0.0)), defender, limits)
    }

    #[test]
    fn zero_budget_with_default_gain_is_the_nominal_law() {
        let (seg, d, lim) = parts(6.0);
        let budget = Budget::new(0.0, 1e-3).unwrap();
        let robust = RobustGuardLaw::new(seg, d, lim, budget, None).unwrap();
        let nominal = GuardLaw::new(seg, d, lim, None).unwrap();
        assert_eq!(robust.gamma(), nominal.gamma());
        let (x_d, x_a) = (Vec2::new(2.0, 0.0), Vec2::new(4.0, 3.0));
        assert_eq!(robust.tightened_barriers(&x_d, &x_a), nominal.barriers(&x_d, &x_a));
        assert_eq!(robust.command(&x_d, &x_a), nominal.control(&nominal.barriers(&x_d, &x_a)));
    }

    #[test]
    fn refuses_a_budget_over_the_tolerance() {
        let (seg, d, lim) = parts(6.0);
        // δ_max(6) is about 5.78 ms for robot 1 of Table I.
        let ok = Budget::new(0.004, 0.001).unwrap();
        let law = RobustGuardLaw::new(seg, d, lim, ok, None).unwrap();
        assert!(law.slack() >= 0.0 && law.slack() < 0.001, "{}", law.slack());
        let over = Budget::new(0.005, 0.001).unwrap();
        assert!(matches!(
            RobustGuardLaw::new(seg, d, lim, over, None),
            Err(RobustError::BudgetExceeded { .. })
        ));
        let pose = Budget::new(0.004, 0.001).unwrap().with_pose_error(0.01).unwrap();
        assert!(matches!(
            RobustGuardLaw::new(seg, d, lim, pose, None),
            Err(RobustError::BudgetExceeded { .. })
        ));
    }

    #[test]
    fn refuses_a_gain_outside_the_window() {
        let (seg, d, lim) = parts(6.0);
        let budget = Budget::new(0.002, 0.001).unwrap();
        let law = RobustGuardLaw::new(seg, d, lim, budget, None).unwrap();
        assert!(law.gamma() * 0.001 <= 1.0, "the default gain is inside the window");
        assert!(law.gamma() > GuardLaw::new(seg, d, lim, None).unwrap().gamma());
        assert!(matches!(
            RobustGuardLaw::new(seg, d, lim, budget, Some(law.gamma() * 0.99)),
            Err(RobustError::GainTooSmall { .. })
        ));
        assert!(matches!(
            RobustGuardLaw::new(seg, d, lim, budget, Some(1001.0)),
            Err(RobustError::PeriodTooLong { .. })
        ));
        assert!(RobustGuardLaw::new(seg, d, lim, budget, Some(1000.0)).is_ok());
        assert!(matches!(
            RobustGuardLaw::new(seg, d, lim, budget, Some(f64::NAN)),
            Err(RobustError::Param(ParamError::NonFinite { .. }))
        ));
    }

    #[test]
    fn refuses_a_stretch_over_the_nominal_capacity() {
        let (seg, d, lim) = parts(6.7);
        let budget = Budget::new(0.0, 1e-4).unwrap();
        assert!(matches!(
            RobustGuardLaw::new(seg, d, lim, budget, None),
            Err(RobustError::Param(ParamError::OverCapacity { .. }))
        ));
    }

    #[test]
    fn certifies_exactly_when_the_tightened_barriers_are_non_negative() {
        let (seg, d, lim) = parts(6.0);
        let law = RobustGuardLaw::new(seg, d, lim, Budget::new(0.003, 0.001).unwrap(), None).unwrap();
        let x_d = seg.midpoint();
        let far = Vec2::new(3.0, law.detection_distance() + 3.0);
        assert!(law.certifies(&x_d, &far));
        let near = Vec2::new(6.0, 0.0);
        let nominal = law.nominal().barriers(&x_d, &near);
        assert!(!law.certifies(&x_d, &near) && !nominal.in_safe_set());
        // Inside the tightened set the law needs no saturation (as Proposition 5).
        let h = law.tightened_barriers(&x_d, &far);
        assert!(law.nominal().control_unclamped(&h).abs() <= d.v_d());
    }
}
